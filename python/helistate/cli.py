"""Command line: ``helistate paper --out DIR`` and friends. Each command prints what it wrote."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from helistate import __version__
from helistate._io import atomic_text


def _paper(args: argparse.Namespace) -> int:
    from helistate.experiments import run_estimation_experiment
    from helistate.plots import position_velocity_figure, quaternion_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(
        f"[1/3] both filters on a synthetic flight, seed {args.seed}, {args.duration:g} s ...",
        flush=True,
    )
    x = run_estimation_experiment(seed=args.seed, duration=args.duration)
    print("[2/3] figures ...", flush=True)
    written = [out / "fig2_quaternion.png", out / "fig3_position_velocity.png"]
    quaternion_figure(x, written[0])
    position_velocity_figure(x, written[1])
    print("[3/3] metrics ...", flush=True)
    metrics = {"version": __version__, **x.metrics}
    path = out / "metrics.json"
    with atomic_text(path) as f:
        json.dump(metrics, f, indent=2, sort_keys=True)
    from helistate.report import write_report

    report = out / "report.html"
    write_report(
        report,
        "helistate: the seed's estimation experiment (closed-loop figures pending)",
        metrics,
        [str(p) for p in written],
        f"helistate paper --out {args.out} --seed {args.seed} --duration {args.duration:g}",
    )
    written += [path, report]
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
    for p in written:
        print(f"wrote {p}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from helistate.config import EstimatorConfig
    from helistate.io import PseudoConfig, read_log
    from helistate.plots import replay_attitude_figure, replay_position_figure
    from helistate.replay import replay
    from helistate.report import write_report

    out = Path(args.out)
    print(f"[1/3] reading {args.log} ...", flush=True)
    log = read_log(args.log)
    cfg = EstimatorConfig.from_toml(args.config) if args.config else EstimatorConfig.replay()
    print(f"[2/3] estimating ({len(log.imu_t)} IMU samples, {log.duration:.1f} s) ...", flush=True)
    r = replay(log, cfg, PseudoConfig(declination_deg=args.declination), settle=args.settle)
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
    )
    if "vs_autopilot" in r.metrics:
        a = r.metrics["vs_autopilot"]["attitude_deg"]
        print("vs autopilot, RMS [deg]: " + ", ".join(f"{k} {v['rms']:.2f}" for k, v in a.items()))
    for p in [*figures, path, report]:
        print(f"wrote {p}")
    return 0


def _allan(args: argparse.Namespace) -> int:
    import numpy as np

    from helistate.allan import fit_noise, overlapping_adev, read_static_csv, resample_uniform
    from helistate.config import EstimatorConfig
    from helistate.io import read_log
    from helistate.plots import allan_figure

    src = Path(args.input)
    print(f"[1/3] reading {src} ...", flush=True)
    if src.suffix.lower() == ".csv":
        t, gyro, accel = read_static_csv(str(src))
    else:
        log = read_log(src)
        t, gyro, accel = log.imu_t, log.gyro, log.accel
    rate, samples = resample_uniform(t, np.hstack([gyro, accel]))
    duration = len(samples) / rate
    print(
        f"[2/3] Allan deviation of {len(samples)} samples at {rate:.1f} Hz ({duration:.0f} s) ...",
        flush=True,
    )
    curves = {}
    result: dict[str, dict[str, object]] = {}
    for j, name in enumerate(["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]):
        taus, adev = overlapping_adev(samples[:, j], rate)
        fit = fit_noise(taus, adev, duration, min_tau=10.0 / rate)
        curves[name] = (taus, adev, fit)
        result[name] = {
            "white_noise_density": fit.white,
            "bias_instability": fit.bias_instability,
            "random_walk_density": fit.random_walk,
            "identifiable": fit.identifiable,
            "relative_uncertainty": fit.relative_uncertainty,
        }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("[3/3] plot, results and estimator config ...", flush=True)
    fig = out / "allan.png"
    allan_figure(curves, {"gyro": "rad/s", "accel": "m/s²"}, fig)
    summary = {"source": str(src), "rate_hz": rate, "duration_s": duration, "axes": result}
    path = out / "allan.json"
    with atomic_text(path) as f:
        json.dump(summary, f, indent=2, sort_keys=True)

    def mean_of(group: str, term: str) -> tuple[float, bool]:
        fits = [curves[f"{group}_{a}"][2] for a in "xyz"]
        ok = all(fit.identifiable[term] for fit in fits)
        return float(np.mean([getattr(fit, term) for fit in fits])), ok

    notes, values = [], {}
    for key, group, term in [
        ("gyro_rate_noise_density", "gyro", "white"),
        ("gyro_rate_random_walk_density", "gyro", "random_walk"),
        ("accel_noise_density", "accel", "white"),
    ]:
        v, ok = mean_of(group, term)
        if ok and v > 0:
            values[key] = v
            notes.append(f"{key}: {v:.4g} from the Allan fit of {src.name}")
        else:
            notes.append(f"{key}: not identifiable from {duration:.0f} s; kept the default")
    cfg = EstimatorConfig.replay()
    cfg = EstimatorConfig.from_dict({**cfg.to_dict(), **values})
    toml = out / "estimator.toml"
    cfg.to_toml(toml, notes)
    for n in notes:
        print(n)
    for p in (fig, path, toml):
        print(f"wrote {p}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``helistate`` command."""
    p = argparse.ArgumentParser(prog="helistate", description=__doc__)
    p.add_argument("--version", action="version", version=f"helistate {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    paper = sub.add_parser("paper", help="reproduce the seed's experiments into a folder")
    paper.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    paper.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    paper.add_argument("--duration", type=float, default=120.0, help="length [s] (default 120)")
    paper.set_defaults(func=_paper)
    rp = sub.add_parser("replay", help="run the filters on a real flight log and compare")
    rp.add_argument("log", help="flight log (.ulg, .px4log)")
    rp.add_argument("--out", default="out/replay", help="output folder (default out/replay)")
    rp.add_argument("--config", help="estimator config TOML (default: EstimatorConfig.replay())")
    rp.add_argument("--declination", type=float, default=0.0, help="magnetic declination [deg]")
    rp.add_argument("--settle", type=float, default=2.0, help="settling time excluded [s]")
    rp.set_defaults(func=_replay)
    al = sub.add_parser("allan", help="Allan deviation of a static IMU recording, fit, config")
    al.add_argument("input", help="static recording: log (.ulg, .px4log) or CSV")
    al.add_argument("--out", default="out/allan", help="output folder (default out/allan)")
    al.set_defaults(func=_allan)
    args = p.parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as e:
        print(f"helistate: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
