"""Command line: ``helistate paper --out DIR`` and friends. Each command prints what it wrote."""

from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import numpy as np

from helistate import __version__
from helistate._io import atomic_text, write_json
from helistate._staging import staged_output
from helistate.io.imu_csv import CSV_PRESETS

if TYPE_CHECKING:
    from helistate.replay import ReplayResult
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
    figures: Sequence[tuple[Path, str]],
    command: str,
    sections: Sequence[str] = (),
    skip: Sequence[str] = (),
    shown: str | None = None,
) -> list[Path]:
    """``json_name``, ``scenario.toml`` and a self-contained ``report.html`` (figures, the
    metrics in tables, other ``sections``, the scenario in the footer) in ``out``, each
    written atomically; returns their paths. ``shown`` is the folder the user named, where
    the files will be once the staging folder ``out`` takes its place."""
    from helistate.report import embedded_figure, metrics_tables, section, write_report

    path = out / json_name
    write_json(path, data)
    scenario_path = out / "scenario.toml"
    sc.to_toml(scenario_path)
    report = out / "report.html"
    write_report(
        report,
        title,
        [
            *(embedded_figure(f, caption) for f, caption in figures),
            section("Metrics", metrics_tables(data, skip=skip)),
            *sections,
        ],
        command.format(scenario=Path(shown or out) / "scenario.toml"),
        configuration=[("Scenario (scenario.toml)", scenario_path.read_text(encoding="utf-8"))],
    )
    return [path, scenario_path, report]


def _announce(out: str, written: Sequence[Path]) -> None:
    """Names each file where it is now: in the folder the user gave, the staging folder it
    was written in having taken that folder's place."""
    for p in written:
        print(f"wrote {Path(out) / p.name}")


def _resets(r: SimResult) -> tuple[list[float], list[str]]:
    return [float(t) for t in r.resets.t], list(r.resets.kind)


def _paper(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _paper_into(args, out)
    _announce(args.out, written)
    return 0


def _paper_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.paper import estimation_view, run_paper
    from helistate.plots import (
        baseline_figure,
        closed_loop_figure,
        position_velocity_figure,
        quaternion_figure,
    )

    sc = _scenario(args)
    # Everything is computed before anything is written, and every file is written to a
    # temporary name and renamed: an interrupted run leaves no half-written file.
    x = run_paper(sc, args.seed, progress=lambda line: print(line, flush=True))
    print("writing figures, metrics and report ...", flush=True)
    figures = [
        out / "fig1_baseline.png",
        out / "fig2_quaternion.png",
        out / "fig3_position_velocity.png",
        out / "fig4_closed_loop.png",
    ]
    from helistate.report import filter_events, inclinometer_note

    filt = x.runs["filter"]
    view = estimation_view(filt)
    baseline_figure(x.baseline, figures[0])
    quaternion_figure(view, figures[1])
    position_velocity_figure(view, figures[2])
    closed_loop_figure(x.baseline, x.runs, figures[3])
    captions = [
        "Fig. 1: attitude and height against their commands, and the four controls "
        "(SDRE on the true state, no sensor noise)",
        "Fig. 2: the quaternion's scalar part, true, filtered, measured and dead-reckoned, "
        "and the attitude error with the filter's 3σ",
        "Fig. 3: position and velocity error, filter against dead reckoning and GPS",
        "Fig. 4: the closed loop with the controller fed by each state source",
    ]
    written = _write_results(
        out,
        "metrics.json",
        {"version": __version__, **x.metrics},
        sc,
        f"helistate: the paper's experiments ({sc.vehicle}, seed {args.seed})",
        list(zip(figures, captions, strict=True)),
        f"helistate paper --out {args.out} --scenario {{scenario}} --seed {args.seed}",
        [
            inclinometer_note(
                sc.sensors.inclinometer.model,
                sc.sensors.inclinometer.lag,
                sc.estimator.inclinometer_model,
            ),
            filter_events(
                [{"t": float(t), "kind": k} for t, k in zip(*_resets(filt), strict=True)],
                filt.counters,
                filt.health,
            ),
        ],
        shown=args.out,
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
    return [*figures, *written]


def _simulate(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _simulate_into(args, out)
    _announce(args.out, written)
    return 0


def _simulate_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.paper import estimation_metrics, estimation_view, tracking_metrics
    from helistate.plots import baseline_figure, position_velocity_figure, quaternion_figure
    from helistate.simulate import simulate

    sc = _scenario(args)
    print(f"simulating {sc.duration:g} s of {sc.vehicle}, {args.feedback} feedback ...", flush=True)
    r = simulate(sc, args.feedback, args.seed, noise_free=args.noise_free)
    arrays = out / "simulation.npz"
    r.save_npz(arrays)
    exported: list[Path] = []
    if args.export:
        target = out / ("timeseries.mcap" if args.export == "mcap" else "timeseries")
        exported = [Path(p) for p in r.export(target, args.export)]
        print(f"time series: {target.relative_to(out)} ({args.export}, docs/EXPORT.md)")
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
    from helistate.report import filter_events

    captions = [title, "attitude error, filter vs dead reckoning, with the filter's 3σ"]
    captions.append("position and velocity error, filter vs dead reckoning and GPS")
    written = _write_results(
        out,
        "summary.json",
        summary,
        sc,
        title,
        list(zip(figures, captions, strict=False)),
        f"helistate simulate {{scenario}} --feedback {args.feedback} --seed {args.seed}"
        + (" --noise-free" if args.noise_free else ""),
        [filter_events(summary["filter"]["resets"], r.counters, r.health)],
        skip=["filter"],
        shown=args.out,
    )
    return [arrays, *exported, *figures, *written]


#: The recorded logs beside the repository (../shared/data), found from the working folder.
_SHARED_DATA = Path("../shared/data")


def _compare(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _compare_into(args, out)
    _announce(args.out, written)
    return 0


def _compare_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.compare import figure, markdown, run_compare, tables
    from helistate.report import embedded_figure, section, table, write_report

    data: Path | None = args.data
    if data is not None and not data.is_dir():
        raise ValueError(f"--data: {data} is not a folder")
    if data is None and _SHARED_DATA.is_dir():
        data = _SHARED_DATA
    where = "no real logs (no ../shared/data; --data DIR gives one)" if data is None else data
    print(f"cascade against coupled: {args.runs} seeds per case; real logs from {where}")
    result = run_compare(args.runs, data, progress=lambda line: print(f"  {line}", flush=True))
    json_path, md_path, fig = out / "compare.json", out / "compare.md", out / "compare.png"
    write_json(json_path, {"version": __version__, **result})
    with atomic_text(md_path) as f:
        f.write(markdown(result))
    figure(result, fig)
    report = out / "report.html"
    command = f"helistate compare --out {args.out} --runs {args.runs}"
    if args.data is not None:
        command += f" --data {args.data}"
    write_report(
        report,
        "Cascade against coupled",
        [
            embedded_figure(fig, "position RMS, attitude RMS and position ANEES per case"),
            *(section(t.title, table(t.headers, t.rows, t.caption)) for t in tables(result)),
        ],
        command,
    )
    return [json_path, md_path, fig, report]


def _montecarlo(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _montecarlo_into(args, out)
    _announce(args.out, written)
    return 0


def _montecarlo_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.montecarlo import run_monte_carlo
    from helistate.plots import nees_figure
    from helistate.report import metrics_tables, section

    sc = _scenario(args)
    where = "in this process" if args.serial else (args.scheduler or "a local Dask cluster")
    print(
        f"{args.runs} runs of {sc.duration:g} s ({sc.vehicle}, {args.feedback} feedback), {where}"
    )
    mc = run_monte_carlo(
        sc,
        runs=args.runs,
        first_seed=args.seed,
        feedback=args.feedback,
        progress=lambda line: print(line, flush=True),
        serial=args.serial,
        scheduler=args.scheduler,
        workers=args.workers,
    )
    fig = out / "nees.png"
    nees_figure(mc, fig)
    written = _write_results(
        out,
        "montecarlo.json",
        {"version": __version__, **mc.summary},
        sc,
        f"Closed-loop filter consistency over {args.runs} runs",
        [(fig, "seed-averaged NEES of both filters against their χ² interval")],
        f"helistate montecarlo --scenario {{scenario}} --runs {args.runs} --seed {args.seed}"
        + f" --feedback {args.feedback}",
        [
            section(
                "Consistency",
                metrics_tables(
                    {
                        f"NEES from t = {mc.summary['settle_s']:g} s on": {
                            k: mc.summary[k] for k in ("attitude", "position")
                        }
                    }
                ),
            )
        ],
        skip=["attitude", "position"],
        shown=args.out,
    )
    for name in ("attitude", "position"):
        m = mc.summary[name]
        lo, hi = m["band"]
        print(
            f"{name:>8}: ANEES {m['anees']:.2f} ({m['dof']} dof), "
            f"{m['fraction_inside']:.1%} of samples inside [{lo:.2f}, {hi:.2f}] "
            f"(from t = {mc.summary['settle_s']:g} s on: the filters' start-up is left out)"
        )
    return [fig, *written]


def _notch(text: str) -> str:
    """``--notch`` checked at parse time (argparse reports the ValueError as usage)."""
    from helistate.io.notch import Notch

    try:
        Notch.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def _replay(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _replay_into(args, out)
    _announce(args.out, written)
    return 0


def _replay_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.config import EstimatorConfig
    from helistate.interactive import replay_plots
    from helistate.io import Instances, PseudoConfig, read_log
    from helistate.io.notch import Notch
    from helistate.plots import (
        replay_attitude_figure,
        replay_position_figure,
        replay_vibration_figure,
    )
    from helistate.replay import replay
    from helistate.report import (
        embedded_figure,
        filter_events,
        metrics_tables,
        replay_comparison,
        section,
        write_report,
    )

    print(f"[1/3] reading {args.log} ...", flush=True)
    topics = dict(args.topic) if args.topic else None
    log = read_log(args.log, Instances(imu=args.imu, gps=args.gps, mag=args.mag, topics=topics))
    cfg = EstimatorConfig.from_toml(args.config) if args.config else None
    print(f"[2/3] estimating ({len(log.imu_t)} IMU samples, {log.duration:.1f} s) ...", flush=True)
    for kind, which in log.sensors.items():
        print(f"      {kind}: {which}", flush=True)
    for who, ref in (("autopilot", log.autopilot), ("truth", log.truth)):
        if ref is not None and ref.name:
            print(f"      {who}: {ref.name}", flush=True)
    r = replay(
        log,
        cfg,
        PseudoConfig(declination_deg=args.declination),
        settle=args.settle,
        gps_delay=args.gps_delay,
        baro_delay=args.baro_delay,
        notch=Notch.parse(args.notch) if args.notch else None,
        adapt_noise=args.adapt_noise,
    )
    d = r.metrics["delays"]
    print(f"      filters: {r.metrics['configuration']['chosen']}", flush=True)
    print(f"      GPS delay {d['gps_s'] * 1e3:.0f} ms ({d['gps_source']})", flush=True)
    b = r.metrics["barometer"]
    if b is not None:
        print(
            f"      barometer ({b['source']}): {b['fused']} of {b['readings']} readings fused,"
            f" {b['not_used_in_ground_effect']} left out near the ground; delay"
            f" {b['delay_s'] * 1e3:.0f} ms ({b['delay_source']})",
            flush=True,
        )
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
    vib = r.metrics["vibration"]
    if vib is not None:
        axis, peak = max(vib["vibe_peak_m_s2"].items(), key=lambda kv: kv[1])
        clips = (
            f"{sum(vib['clipped_samples'].values())} clipped samples"
            if "clipped_samples" in vib
            else "clipping not flagged in this log"
        )
        print(
            f"      vibration: VIBE peak {peak:.2g} m/s² on {axis} ({vib['verdict']}), {clips}",
            flush=True,
        )
    adapted = r.metrics["adapted_noise"]
    if adapted is not None:
        changes = ", ".join(
            f"{k} {v['configured']:.3g} → {v['matched']:.3g}"
            for k, v in adapted["settings"].items()
        )
        print(
            f"      noise matched to the innovations in {adapted['runs']} runs: {changes}",
            flush=True,
        )
    for reset in r.metrics["resets"]:
        print(f"      reset at {reset['t']:.2f} s: {reset['kind']}", flush=True)
    for w in r.metrics["warnings"]:
        print(f"      warning: {w}", flush=True)
    print("[3/3] figures and report ...", flush=True)
    figures = [(out / "replay_attitude.png", "roll, pitch and yaw: helistate, autopilot, truth")]
    replay_attitude_figure(r, figures[0][0])
    if r.estimate.position is not None:
        figures.append((out / "replay_position.png", "NED position: helistate, GPS, autopilot"))
        replay_position_figure(r, figures[-1][0])
    if r.vibration is not None:
        figures.append(
            (out / "replay_vibration.png", "vibration and clipping of the raw IMU (ArduPilot VIBE)")
        )
        replay_vibration_figure(r, figures[-1][0])
    path = out / "replay.json"
    write_json(path, r.metrics)
    exported = _export_replay(r, out, args.export) if args.export else []
    report = out / "report.html"
    head, plots = replay_plots(r)
    write_report(
        report,
        f"Replay of {Path(args.log).name}",
        [
            section("Comparison", replay_comparison(r.metrics)),
            section("Time series (drag to pan, scroll to zoom, click a legend to hide)", plots),
            filter_events(r.metrics["resets"], r.metrics["counters"], r.metrics["health"]),
            section("Metrics", metrics_tables(r.metrics, skip=["resets", "counters", "health"])),
            *(embedded_figure(f, c) for f, c in figures),
        ],
        f"helistate replay {args.log} --out {args.out}"
        + (f" --config {args.config}" if args.config else "")
        + (f" --notch {args.notch}" if args.notch else "")
        + (" --adapt-noise" if args.adapt_noise else "")
        + (f" --export {args.export}" if args.export else ""),
        configuration=[("Estimator configuration", r.config.toml_text())],
        head=head,
        warnings=r.metrics["warnings"],
    )
    if "vs_autopilot" in r.metrics:
        a = r.metrics["vs_autopilot"]["attitude_deg"]
        print("vs autopilot, RMS [deg]: " + ", ".join(f"{k} {v['rms']:.2f}" for k, v in a.items()))
    return [*(f for f, _ in figures), path, *exported, report]


def _export_replay(r: ReplayResult, out: Path, fmt: str) -> list[Path]:
    """The replay's time series (helistate.export) into ``out``: ``timeseries/`` of Parquet
    or CSV files, or ``timeseries.mcap``."""
    target = out / ("timeseries.mcap" if fmt == "mcap" else "timeseries")
    written = [Path(p) for p in r.export(target, fmt)]
    print(f"      time series: {target.relative_to(out)} ({fmt}, docs/EXPORT.md)", flush=True)
    return written


def _allan(args: argparse.Namespace) -> int:
    with staged_output(args.out) as out:
        written = _allan_into(args, out)
    _announce(args.out, written)
    return 0


def _allan_into(args: argparse.Namespace, out: Path) -> list[Path]:
    from helistate.allan import characterise, motion_check, select_window
    from helistate.io import read_log
    from helistate.io.imu_csv import read_imu_csv
    from helistate.plots import allan_figure
    from helistate.report import embedded_figure, section, table, write_report

    src = Path(args.input)
    print(f"[1/3] reading {src} ...", flush=True)
    if src.suffix.lower() == ".csv":
        t, gyro, accel = read_imu_csv(
            src,
            args.preset,
            columns=tuple(args.columns.split(",")) if args.columns else None,
            gyro_unit=args.gyro_unit,
            accel_unit=args.accel_unit,
            time_unit=args.time_unit,
            frame=args.frame,
        )
    else:
        log = read_log(src)
        t, gyro, accel = log.imu_t, log.gyro, log.accel
    if args.window is not None:
        t, gyro, accel = select_window(t, gyro, accel, *args.window)
    moving = motion_check(t, gyro, accel)
    if moving is not None:
        print(f"      warning: {moving}", flush=True)
    print(f"[2/3] Allan deviation of {len(t)} samples ...", flush=True)
    c = characterise(t, gyro, accel, src.name)
    print(f"      resampled at {c.rate_hz:.1f} Hz, {c.duration_s:.0f} s", flush=True)
    print("[3/3] plot, results, estimator config and report ...", flush=True)
    fig = out / "allan.png"
    allan_figure(c, {"gyro": "rad/s", "accel": "m/s²"}, fig)
    summary = {
        "source": str(src),
        "rate_hz": c.rate_hz,
        "duration_s": c.duration_s,
        "fit_min_tau_s": c.min_tau_s,
        "axes": c.axes_summary(),
    }
    path = out / "allan.json"
    write_json(path, summary)
    toml = out / "estimator.toml"
    c.config.to_toml(toml, c.notes)
    rows = [
        [
            name,
            fit.white,
            fit.relative_uncertainty["white"],
            fit.bias_instability,
            fit.random_walk,
            fit.relative_uncertainty["random_walk"],
        ]
        for name, (_, _, fit) in c.curves.items()
    ]
    fits = table(
        ["axis", "N (white)", "± rel.", "B (instability)", "K (random walk)", "± rel."],
        rows,
        "Fitted noise terms (SI: rad/s/√Hz, rad/s, rad/s²/√Hz for gyros; m/s² for accelerometers)",
    )
    report = out / "report.html"
    write_report(
        report,
        f"Allan deviation of {src.name}",
        [
            embedded_figure(fig, "overlapping Allan deviation per axis with 1σ bars and the fit"),
            section("Fit", fits + "<ul>" + "".join(f"<li>{n}</li>" for n in c.notes) + "</ul>"),
        ],
        " ".join(["helistate allan", str(src), "--out", args.out, *_csv_options(args)]),
        configuration=[("Estimator configuration (estimator.toml)", c.config.toml_text(c.notes))],
        warnings=[*([moving] if moving else []), *(n for n in c.notes if "not identifiable" in n)],
    )
    for n in c.notes:
        print(n)
    return [fig, path, toml, report]


def _campaign(args: argparse.Namespace) -> int:
    from helistate.campaign import CampaignSpec, load_campaign, run_campaign
    from helistate.campaign_report import write_campaign_report

    spec = CampaignSpec.from_toml(args.campaign)
    runs = len(spec.runs())
    where = "in this process" if args.serial else (args.scheduler or "a local Dask cluster")
    print(
        f"{runs} runs: {len(spec.points())} points × {len(spec.feedback)} feedback × "
        f"{spec.seeds} seeds of {spec.base.duration:g} s, on {where}",
        flush=True,
    )
    out = Path(args.out)
    run_campaign(
        spec,
        out,
        scheduler=args.scheduler,
        serial=args.serial,
        workers=args.workers,
        batch_size=args.batch,
        progress=not args.quiet,
    )
    df = load_campaign(out)
    print(f"{len(df)} runs stored, {int(df['diverged'].sum())} diverged", flush=True)
    command = f"helistate campaign {args.campaign} --out {args.out}"
    for p in write_campaign_report(out, command):
        print(f"wrote {p}")
    print(f"results: {out / 'runs'} (helistate.load_campaign({str(out)!r}))")
    return 0


def _csv_options(args: argparse.Namespace) -> list[str]:
    opts = []
    for name in ("preset", "columns", "gyro_unit", "accel_unit", "time_unit", "frame"):
        v = getattr(args, name)
        if v is not None:
            opts += [f"--{name.replace('_', '-')}", v]
    if args.window is not None:
        opts += ["--window", f"{args.window[0]:g}:{args.window[1]:g}"]
    return opts


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, except where there is none to show."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.default in (None, False, argparse.SUPPRESS) or "%(default)" in text:
            return text
        return super()._get_help_string(action)


def _export_option(parser: argparse.ArgumentParser, tables: str) -> None:
    """``--export FORMAT``: the time series (helistate.export) beside the other outputs."""
    parser.add_argument(
        "--export",
        choices=["parquet", "csv", "mcap"],
        help=f"also write the time series ({tables}; docs/EXPORT.md): timeseries/*.parquet "
        "or *.csv, or timeseries.mcap",
    )


def _log_path(value: str) -> str:
    """An argparse type for a log: a regular file, or a ROS 2 bag's folder."""
    p = Path(value)
    if p.is_dir() and (p / "metadata.yaml").is_file():
        return value
    return _input_file("log")(value)


def _topic(value: str) -> tuple[str, str]:
    """``KIND=TOPIC`` of ``--topic``."""
    kind, sep, topic = value.partition("=")
    kinds = ("imu", "gps", "mag", "baro", "reference")
    if not sep or kind not in kinds or not topic:
        raise argparse.ArgumentTypeError(
            f"{value!r}: expected KIND=TOPIC with KIND one of {', '.join(kinds)}"
        )
    return kind, topic


def _input_file(kind: str) -> Callable[[str], str]:
    """An argparse type for a readable regular file, named ``kind`` in the error."""

    def check(value: str) -> str:
        p = Path(value)
        if not p.exists():
            raise argparse.ArgumentTypeError(f"{kind} {value}: no such file")
        if not p.is_file():
            raise argparse.ArgumentTypeError(f"{kind} {value}: not a regular file")
        return value

    return check


def _out_dir(value: str) -> str:
    p = Path(value)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: exists and is not a folder")
    return value


def _window(value: str) -> tuple[float, float]:
    try:
        start, end = (float(v) for v in value.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r}: expected START:END in seconds") from None
    if not (0.0 <= start < end and np.isfinite(end)):
        raise argparse.ArgumentTypeError(f"{value!r}: need 0 <= START < END")
    return start, end


def _int_at_least(low: int) -> Callable[[str], int]:
    def check(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid int value: {value!r}") from None
        if n < low:
            raise argparse.ArgumentTypeError(f"{n}: must be at least {low}")
        return n

    return check


def _non_negative(value: str) -> float:
    try:
        x = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid float value: {value!r}") from None
    if not (x >= 0.0 and np.isfinite(x)):
        raise argparse.ArgumentTypeError(f"{value}: must be a finite number >= 0")
    return x


def _positive(value: str) -> float:
    x = _non_negative(value)
    if x == 0.0:
        raise argparse.ArgumentTypeError(f"{value}: must be > 0")
    return x


FEEDBACKS = ["truth", "sensors", "dead_reckoning", "filter"]


class _Parser(argparse.ArgumentParser):
    """Usage errors in the one form every error of the command has."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        self.exit(2, f"helistate: error: {message}\n")


def _executor_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scheduler", help="address of a running Dask scheduler (default: a local cluster)"
    )
    p.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    p.add_argument(
        "--workers", type=_int_at_least(1), help="local cluster processes (default: one per core)"
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``helistate`` argument parser (one sub-command per job)."""
    p = _Parser(prog="helistate", description=__doc__, formatter_class=_Formatter)
    p.add_argument("--version", action="version", version=f"helistate {__version__}")
    p.add_argument("--debug", action="store_true", help="show the Python traceback of an error too")
    sub = p.add_subparsers(dest="command", required=True)

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, formatter_class=_Formatter)

    scenario_file = _input_file("scenario")
    paper = command("paper", "reproduce the paper's experiments into a folder")
    paper.add_argument("--out", type=_out_dir, default="out/paper", help="output folder")
    paper.add_argument("--seed", type=int, default=0, help="noise seed")
    paper.add_argument("--vehicle", default="a109", choices=["a109", "xcell"], help="vehicle")
    paper.add_argument(
        "--scenario", type=scenario_file, help="scenario TOML (default: Scenario.paper(vehicle))"
    )
    paper.add_argument(
        "--duration", type=_positive, help="override the scenario's length [s] (default: its own)"
    )
    paper.set_defaults(func=_paper)
    sim = command("simulate", "one closed-loop run of a scenario: arrays, figures, report")
    sim.add_argument("scenario", type=scenario_file, help="scenario TOML (see helistate.Scenario)")
    sim.add_argument(
        "--feedback", default="filter", choices=FEEDBACKS, help="state the controller is fed"
    )
    sim.add_argument("--seed", type=int, default=0, help="noise seed")
    sim.add_argument("--noise-free", action="store_true", help="remove all sensor noise")
    sim.add_argument("--out", type=_out_dir, default="out/simulate", help="output folder")
    _export_option(sim, "estimate, truth, resets, controls, NEES")
    sim.add_argument(
        "--duration", type=_positive, help="override the scenario's length [s] (default: its own)"
    )
    sim.set_defaults(func=_simulate)
    mc = command("montecarlo", "filter consistency (NEES) over many closed-loop runs")
    mc.add_argument(
        "--scenario", type=scenario_file, help="scenario TOML (default: Scenario.paper(vehicle))"
    )
    mc.add_argument("--vehicle", default="a109", choices=["a109", "xcell"], help="vehicle")
    mc.add_argument("--runs", type=_int_at_least(2), default=30, help="number of seeds (>= 2)")
    mc.add_argument("--seed", type=int, default=0, help="first seed")
    mc.add_argument(
        "--feedback", default="filter", choices=FEEDBACKS, help="state the controller is fed"
    )
    mc.add_argument(
        "--duration", type=_positive, help="override the scenario's length [s] (default: its own)"
    )
    mc.add_argument("--out", type=_out_dir, default="out/montecarlo", help="output folder")
    _executor_options(mc)
    mc.set_defaults(func=_montecarlo)
    cmp = command(
        "compare",
        "the paper's cascade against the coupled 15-state filter: closed-loop cases, real "
        "logs, speed",
    )
    cmp.add_argument("--out", type=_out_dir, default="out/compare", help="output folder")
    cmp.add_argument(
        "--runs", type=_int_at_least(2), default=20, help="seeds per case and structure (>= 2)"
    )
    cmp.add_argument(
        "--data",
        type=Path,
        help="folder of recorded logs (default: ../shared/data when it exists)",
    )
    cmp.set_defaults(func=_compare)
    rp = command("replay", "run the filters on a real flight log and compare")
    rp.add_argument(
        "log",
        type=_log_path,
        help="flight log: PX4 .ulg or .px4log, ArduPilot .bin or text .log, MAVLink .tlog, "
        "a ROS 2 bag (its folder), .mcap or ROS 1 .bag",
    )
    rp.add_argument("--out", type=_out_dir, default="out/replay", help="output folder")
    rp.add_argument(
        "--config",
        type=_input_file("config"),
        help="estimator config TOML (default: EstimatorConfig.replay(), with the "
        "specific-force model in the coupled filter for a log of accelerated flight with GPS)",
    )
    rp.add_argument(
        "--declination",
        type=float,
        help="magnetic declination [deg, east positive] (default: as the log's autopilot took "
        "it: its lookup at the first fix with COMPASS_AUTODEC or EKF2_DECL_TYPE, else "
        "COMPASS_DEC or EKF2_MAG_DECL; else the World Magnetic Model at the first fix)",
    )
    rp.add_argument("--settle", type=_non_negative, default=2.0, help="settling time excluded [s]")
    for kind, what in (("imu", "IMU"), ("gps", "GPS receiver"), ("mag", "magnetometer")):
        rp.add_argument(
            f"--{kind}",
            type=_int_at_least(0),
            metavar="N",
            help=f"which {what} of a log that holds several (0 is the first; default: the one "
            "the autopilot used, where the log says so)",
        )
    _export_option(rp, "estimate, aiding, resets, references")
    rp.add_argument(
        "--topic",
        type=_topic,
        action="append",
        metavar="KIND=TOPIC",
        help="a ROS bag's topic for KIND (imu, gps, mag, baro, reference), e.g. "
        "imu=/mavros/imu/data_raw (default: the first topic of its message type)",
    )
    rp.add_argument(
        "--gps-delay",
        type=_non_negative,
        help="GPS delay [s] (default: the log's own, e.g. EKF2_GPS_DELAY or GPS_DELAY_MS)",
    )
    rp.add_argument(
        "--baro-delay",
        type=_non_negative,
        help="barometer delay [s] (default: the log's own, EKF2_BARO_DELAY or EK3_HGT_DELAY)",
    )
    rp.add_argument(
        "--notch",
        type=_notch,
        metavar="HZ[:HARMONICS]",
        help="notch gyro and accelerometer at HZ and its harmonics before the filters "
        "(e.g. the rotor's 1/rev: 25:4 notches 25, 50, 75, 100 Hz, at their aliases)",
    )
    rp.add_argument(
        "--adapt-noise",
        action="store_true",
        help="match each filter's noise to its innovations (mean NIS to its dof) by rerunning, "
        "each gate kept where the configured noise put it "
        "(replay.json's adapted_noise gives the settings found)",
    )
    rp.set_defaults(func=_replay)
    al = command("allan", "Allan deviation of a static IMU recording, noise fit, config")
    al.add_argument(
        "input",
        type=_input_file("input"),
        help="static recording: a log (.ulg, .px4log, .bin) or a CSV",
    )
    al.add_argument("--out", type=_out_dir, default="out/allan", help="output folder")
    al.add_argument(
        "--preset",
        choices=sorted(CSV_PRESETS),
        help="CSV layout (default: recognised from the header)",
    )
    al.add_argument(
        "--columns",
        help="CSV columns t,gx,gy,gz,ax,ay,az by name (default: the preset's)",
    )
    al.add_argument("--gyro-unit", choices=["deg/s", "rad/s"], help="CSV gyro unit")
    al.add_argument("--accel-unit", choices=["g", "m/s2"], help="CSV accelerometer unit")
    al.add_argument("--time-unit", choices=["s", "ms", "us"], help="CSV time unit")
    al.add_argument(
        "--frame", choices=["frd", "flu"], help="CSV sensor axes (converted to body FRD)"
    )
    al.add_argument(
        "--window",
        type=_window,
        metavar="START:END",
        help="use only this static span [s since the record's start] (default: all of it)",
    )
    al.set_defaults(func=_allan)
    cp = command("campaign", "Monte Carlo runs over parameter sweeps, on Dask, into Parquet")
    cp.add_argument("campaign", type=_input_file("campaign"), help="campaign TOML")
    cp.add_argument("--out", type=_out_dir, default="out/campaign", help="results store folder")
    _executor_options(cp)
    cp.add_argument(
        "--batch",
        type=_int_at_least(1),
        help="runs per Dask task (default: about 25 tasks per worker, at most 64 runs)",
    )
    cp.add_argument("--quiet", action="store_true", help="no progress bar")
    cp.set_defaults(func=_campaign)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``helistate`` command: 0 on success, 2 for a user error (bad
    argument, missing or unreadable file, invalid value; one line on stderr, no traceback
    unless ``--debug``), 3 when a simulation diverged, 130 when interrupted (143 on
    SIGTERM): an interrupted command leaves its output folder as it was."""
    args = build_parser().parse_args(argv)
    from helistate.simulate import SimulationError

    # Only the main thread may set a handler (main() may be called from others, e.g. tests).
    here = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if here else None
    try:
        return int(args.func(args))
    except _Terminated:
        print("helistate: terminated; the output folder was left as it was", file=sys.stderr)
        return 143
    except SimulationError as e:
        if args.debug:
            raise
        print(f"helistate: the simulation diverged {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:
        # The reader of our output went away (``helistate paper | head``): nothing to say.
        sys.stderr.close()
        return 141
    except (ValueError, OSError) as e:
        if args.debug:
            raise
        print(f"helistate: error: {_describe(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("helistate: interrupted; the output folder was left as it was", file=sys.stderr)
        return 130
    finally:
        if here:
            signal.signal(signal.SIGTERM, previous)


class _Terminated(BaseException):
    """SIGTERM, raised where the process is so that every cleanup (``finally``) runs."""


def _terminated(signum: int, frame: object) -> None:
    raise _Terminated


def _describe(e: BaseException) -> str:
    """The error as one line: a parser's multi-line report (source excerpt, caret) is cut to
    its words."""
    if isinstance(e, OSError) and e.filename is not None:
        return f"{e.filename}: {e.strerror or e}"
    lines = [line.strip() for line in str(e).splitlines()]
    art = re.compile(r"^(\d+\s*)?\|.*$|^[\s^|~]*$")  # "1 | [command", "  |   ^"
    return " ".join(line for line in lines if not art.match(line))


if __name__ == "__main__":
    raise SystemExit(main())
