"""Command line: ``helistate paper --out DIR`` and friends. Each command prints what it wrote."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from helistate import __version__
from helistate._io import atomic_text

if TYPE_CHECKING:
    from helistate.scenario import Scenario
    from helistate.simulate import SimResult


def _scenario(args: argparse.Namespace) -> Scenario:
    from helistate.scenario import Scenario

    path = getattr(args, "scenario", None)
    sc = Scenario.from_toml(path) if path else Scenario.paper(args.vehicle)
    if getattr(args, "duration", None) is not None:
        sc = sc.replace(duration=args.duration)
    return sc


def _write_results(
    out: Path,
    json_name: str,
    data: dict[str, object],
    sc: Scenario,
    title: str,
    figures: list[Path],
    command: str,
    sections: Sequence[tuple[str, str]] = (),
) -> list[Path]:
    """``json_name``, ``scenario.toml`` and ``report.html`` (with the scenario and any other
    ``sections``) in ``out``, each written atomically; returns their paths."""
    from helistate.report import write_report

    path = out / json_name
    with atomic_text(path) as f:
        json.dump(data, f, indent=2, sort_keys=True)
    scenario_path = out / "scenario.toml"
    sc.to_toml(scenario_path)
    report = out / "report.html"
    write_report(
        report,
        title,
        data,
        [str(p) for p in figures],
        command.format(scenario=scenario_path),
        sections=[*sections, ("Scenario", scenario_path.read_text(encoding="utf-8"))],
    )
    return [path, scenario_path, report]


def _resets(r: SimResult) -> tuple[list[float], list[str]]:
    return [float(t) for t in r.resets.t], list(r.resets.kind)


def _paper(args: argparse.Namespace) -> int:
    from helistate.paper import estimation_view, run_paper
    from helistate.plots import (
        baseline_figure,
        closed_loop_figure,
        position_velocity_figure,
        quaternion_figure,
    )

    sc = _scenario(args)
    out = Path(args.out)
    # Everything is computed before anything is written, and every file is written to a
    # temporary name and renamed: an interrupted run leaves no half-written file.
    x = run_paper(sc, args.seed, progress=lambda line: print(line, flush=True))
    print("writing figures, metrics and report ...", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    figures = [
        out / "fig1_baseline.png",
        out / "fig2_quaternion.png",
        out / "fig3_position_velocity.png",
        out / "fig4_closed_loop.png",
    ]
    from helistate.report import filter_events

    filt = x.runs["filter"]
    view = estimation_view(filt)
    baseline_figure(x.baseline, figures[0])
    quaternion_figure(view, figures[1])
    position_velocity_figure(view, figures[2])
    closed_loop_figure(x.baseline, x.runs, figures[3])
    written = _write_results(
        out,
        "metrics.json",
        {"version": __version__, **x.metrics},
        sc,
        f"helistate: the paper's experiments ({sc.vehicle}, seed {args.seed})",
        figures,
        f"helistate paper --out {args.out} --scenario {{scenario}} --seed {args.seed}",
        [
            filter_events(
                [{"t": float(t), "kind": k} for t, k in zip(*_resets(filt), strict=True)],
                filt.counters,
                filt.health,
            )
        ],
    )
    e = x.metrics["estimation"]
    for key, unit in [
        ("attitude_rms_deg", "deg"),
        ("position_rms_m", "m"),
        ("velocity_rms_mps", "m/s"),
    ]:
        print(
            f"{key:>18}: filter {e['filter'][key]:9.4f}  dead reckoning "
            f"{e['dead_reckoning'][key]:12.4f}  raw sensors {e['sensors'][key]:8.4f}  [{unit}]"
        )
    cl = x.metrics["closed_loop"]
    print(
        "closed loop, RMS deviation from the baseline θ/φ [deg]: "
        + ", ".join(f"{fb} {v['theta_rms_deg']:.3f}/{v['phi_rms_deg']:.3f}" for fb, v in cl.items())
    )
    for p in [*figures, *written]:
        print(f"wrote {p}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from helistate.paper import estimation_metrics, estimation_view, tracking_metrics
    from helistate.plots import baseline_figure, position_velocity_figure, quaternion_figure
    from helistate.simulate import simulate

    sc = _scenario(args)
    print(f"simulating {sc.duration:g} s of {sc.vehicle}, {args.feedback} feedback ...", flush=True)
    r = simulate(sc, args.feedback, args.seed, noise_free=args.noise_free)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    arrays = out / "simulation.npz"
    r.save_npz(arrays)
    figures = [out / "attitude_height_controls.png"]
    noise = "no sensor noise" if args.noise_free else f"sensor noise seed {args.seed}"
    title = f"{sc.vehicle}: SDRE fed by {args.feedback.replace('_', ' ')}, {noise}"
    baseline_figure(r, figures[0], title)
    if not args.noise_free:
        view = estimation_view(r)
        figures += [out / "quaternion.png", out / "position_velocity.png"]
        quaternion_figure(view, figures[1])
        position_velocity_figure(view, figures[2])
    horizon = r.fusion_error[np.all(np.isfinite(r.fusion_error), axis=1)]
    summary = {
        "version": __version__,
        "feedback": args.feedback,
        "seed": args.seed,
        "estimation": estimation_metrics(r),
        "fusion_horizon": {
            "lag_s": max(
                sc.estimator.gps_delay,
                sc.estimator.gps_velocity_delay,
                sc.estimator.compass_delay,
                sc.estimator.inclinometer_delay,
            ),
            "attitude_rms_deg": float(np.degrees(np.sqrt(np.mean(horizon[:, 0] ** 2)))),
            "position_rms_m": float(np.sqrt(np.mean(horizon[:, 1] ** 2))),
        },
        "filter": {
            "resets": [
                {"t": float(t), "kind": k} for t, k in zip(r.resets.t, r.resets.kind, strict=True)
            ],
            "counters": r.counters,
            "health": r.health,
        },
        "tracking": tracking_metrics(r),
        "riccati_fallbacks": r.riccati_fallbacks,
    }
    est = summary["estimation"]["filter"]
    print(
        f"filter position RMS {est['position_rms_m']:.3f} m now, "
        f"{summary['fusion_horizon']['position_rms_m']:.3f} m at the fusion horizon; "
        f"{len(r.resets)} resets, GPS {r.counters['gps']['accepted']} accepted, "
        f"{r.counters['gps']['rejected']} rejected",
        flush=True,
    )
    path = out / "summary.json"
    with atomic_text(path) as f:
        json.dump(summary, f, indent=2, sort_keys=True)
    for p in [arrays, *figures, path]:
        print(f"wrote {p}")
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from helistate.montecarlo import run_monte_carlo
    from helistate.plots import nees_figure

    sc = _scenario(args)
    print(f"{args.runs} runs of {sc.duration:g} s ({sc.vehicle}, {args.feedback} feedback)")
    mc = run_monte_carlo(
        sc,
        runs=args.runs,
        first_seed=args.seed,
        feedback=args.feedback,
        progress=lambda line: print(line, flush=True),
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig = out / "nees.png"
    nees_figure(mc, fig)
    written = _write_results(
        out,
        "montecarlo.json",
        {"version": __version__, **mc.summary},
        sc,
        f"Closed-loop filter consistency over {args.runs} runs",
        [fig],
        f"helistate montecarlo --scenario {{scenario}} --runs {args.runs} --seed {args.seed}",
    )
    for name in ("attitude", "position"):
        m = mc.summary[name]
        lo, hi = m["band"]
        print(
            f"{name:>8}: ANEES {m['anees']:.2f} ({m['dof']} dof), "
            f"{m['fraction_inside']:.1%} of samples inside [{lo:.2f}, {hi:.2f}]"
        )
    for p in (fig, *written):
        print(f"wrote {p}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from helistate.config import EstimatorConfig
    from helistate.io import PseudoConfig, read_log
    from helistate.plots import replay_attitude_figure, replay_position_figure
    from helistate.replay import replay
    from helistate.report import filter_events, write_report

    out = Path(args.out)
    print(f"[1/3] reading {args.log} ...", flush=True)
    log = read_log(args.log)
    cfg = EstimatorConfig.from_toml(args.config) if args.config else EstimatorConfig.replay()
    print(f"[2/3] estimating ({len(log.imu_t)} IMU samples, {log.duration:.1f} s) ...", flush=True)
    r = replay(
        log,
        cfg,
        PseudoConfig(declination_deg=args.declination),
        settle=args.settle,
        gps_delay=args.gps_delay,
    )
    d = r.metrics["delays"]
    print(f"      GPS delay {d['gps_s'] * 1e3:.0f} ms ({d['gps_source']})", flush=True)
    h = r.metrics["heading"]
    print(f"      declination {h['declination_deg']:.2f}° ({h['declination_source']})", flush=True)
    cal = h["calibration"]
    if cal is not None:
        print(f"      magnetometer calibration: {cal['reason']}", flush=True)
    field = h["field"]
    if field["compass_windows_dropped"]:
        print(
            f"      {field['compass_windows_dropped']} compass windows dropped: "
            "the magnetometer's dip left the Earth's field's",
            flush=True,
        )
    if field.get("dip_spread_deg", 0.0) > 3.0:
        print(
            f"      warning: the magnetometer's dip wanders by ±{field['dip_spread_deg']:.1f}° "
            "(the Earth's field's is fixed): headings from it are suspect",
            flush=True,
        )
    if field.get("consistent_with_model") is False:
        print(
            f"      warning: the magnetometer's dip ({field['dip_median_deg']:.1f}°) is "
            f"{field['dip_minus_model_deg']:+.1f}° off the Earth's field here "
            f"({field['model_inclination_deg']:.1f}°): headings from it are suspect",
            flush=True,
        )
    for reset in r.metrics["resets"]:
        print(f"      reset at {reset['t']:.2f} s: {reset['kind']}", flush=True)
    print("[3/3] figures and report ...", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    figures = [out / "replay_attitude.png"]
    replay_attitude_figure(r, figures[0])
    if r.estimate.position is not None:
        figures.append(out / "replay_position.png")
        replay_position_figure(r, figures[-1])
    path = out / "replay.json"
    with atomic_text(path) as f:
        json.dump(r.metrics, f, indent=2, sort_keys=True)
    report = out / "report.html"
    write_report(
        report,
        f"Replay of {Path(args.log).name}",
        r.metrics,
        [str(f) for f in figures],
        f"helistate replay {args.log} --out {args.out}",
        [filter_events(r.metrics["resets"], r.metrics["counters"], r.metrics["health"])],
    )
    if "vs_autopilot" in r.metrics:
        a = r.metrics["vs_autopilot"]["attitude_deg"]
        print("vs autopilot, RMS [deg]: " + ", ".join(f"{k} {v['rms']:.2f}" for k, v in a.items()))
    for p in [*figures, path, report]:
        print(f"wrote {p}")
    return 0


def _allan(args: argparse.Namespace) -> int:
    from helistate.allan import characterise, read_static_csv
    from helistate.io import read_log
    from helistate.plots import allan_figure

    src = Path(args.input)
    print(f"[1/3] reading {src} ...", flush=True)
    if src.suffix.lower() == ".csv":
        t, gyro, accel = read_static_csv(str(src))
    else:
        log = read_log(src)
        t, gyro, accel = log.imu_t, log.gyro, log.accel
    print(f"[2/3] Allan deviation of {len(t)} samples ...", flush=True)
    c = characterise(t, gyro, accel, src.name)
    print(f"      resampled at {c.rate_hz:.1f} Hz, {c.duration_s:.0f} s", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("[3/3] plot, results and estimator config ...", flush=True)
    fig = out / "allan.png"
    allan_figure(c.curves, {"gyro": "rad/s", "accel": "m/s²"}, fig)
    summary = {
        "source": str(src),
        "rate_hz": c.rate_hz,
        "duration_s": c.duration_s,
        "axes": c.axes_summary(),
    }
    path = out / "allan.json"
    with atomic_text(path) as f:
        json.dump(summary, f, indent=2, sort_keys=True)
    toml = out / "estimator.toml"
    c.config.to_toml(toml, c.notes)
    for n in c.notes:
        print(n)
    for p in (fig, path, toml):
        print(f"wrote {p}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``helistate`` command."""
    p = argparse.ArgumentParser(prog="helistate", description=__doc__)
    p.add_argument("--version", action="version", version=f"helistate {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    paper = sub.add_parser("paper", help="reproduce the paper's experiments into a folder")
    paper.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    paper.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    paper.add_argument("--vehicle", default="a109", choices=["a109", "xcell"])
    paper.add_argument("--scenario", help="scenario TOML (default: Scenario.paper(vehicle))")
    paper.add_argument("--duration", type=float, help="override the scenario's length [s]")
    paper.set_defaults(func=_paper)
    sim = sub.add_parser("simulate", help="one closed-loop run of a scenario, arrays and figures")
    sim.add_argument("scenario", help="scenario TOML (see helistate.Scenario)")
    sim.add_argument(
        "--feedback", default="filter", choices=["truth", "sensors", "dead_reckoning", "filter"]
    )
    sim.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    sim.add_argument("--noise-free", action="store_true", help="remove all sensor noise")
    sim.add_argument("--out", default="out/simulate", help="output folder (default out/simulate)")
    sim.add_argument("--duration", type=float, help="override the scenario's length [s]")
    sim.set_defaults(func=_simulate)
    mc = sub.add_parser("montecarlo", help="filter consistency (NEES) over many closed-loop runs")
    mc.add_argument("--scenario", help="scenario TOML (default: Scenario.paper(vehicle))")
    mc.add_argument("--vehicle", default="a109", choices=["a109", "xcell"])
    mc.add_argument("--runs", type=int, default=30, help="number of seeds (default 30)")
    mc.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    mc.add_argument(
        "--feedback", default="filter", choices=["truth", "sensors", "dead_reckoning", "filter"]
    )
    mc.add_argument("--duration", type=float, help="override the scenario's length [s]")
    mc.add_argument("--out", default="out/montecarlo", help="output folder")
    mc.set_defaults(func=_montecarlo)
    rp = sub.add_parser("replay", help="run the filters on a real flight log and compare")
    rp.add_argument("log", help="flight log (.ulg, .px4log)")
    rp.add_argument("--out", default="out/replay", help="output folder (default out/replay)")
    rp.add_argument("--config", help="estimator config TOML (default: EstimatorConfig.replay())")
    rp.add_argument(
        "--declination",
        type=float,
        help="magnetic declination [deg, east positive] (default: the log's own, e.g. "
        "EKF2_MAG_DECL or COMPASS_DEC, else the World Magnetic Model at the first fix)",
    )
    rp.add_argument("--settle", type=float, default=2.0, help="settling time excluded [s]")
    rp.add_argument(
        "--gps-delay",
        type=float,
        help="GPS delay [s] (default: the log's own, e.g. EKF2_GPS_DELAY or GPS_DELAY_MS)",
    )
    rp.set_defaults(func=_replay)
    al = sub.add_parser("allan", help="Allan deviation of a static IMU recording, fit, config")
    al.add_argument("input", help="static recording: log (.ulg, .px4log) or CSV")
    al.add_argument("--out", default="out/allan", help="output folder (default out/allan)")
    al.set_defaults(func=_allan)
    args = p.parse_args(argv)
    from helistate.simulate import SimulationError

    try:
        return int(args.func(args))
    except ValueError as e:
        print(f"helistate: error: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"helistate: the simulation diverged {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    raise SystemExit(main())
