"""The cost of cascading, measured (issue 14): the paper's cascade (attitude filter, then a
position filter that takes the attitude as given) against the coupled 15-state filter on the
same closed-loop cases and the same real logs, scored against the truth and the autopilot.
``helistate compare --out DIR`` writes ``compare.json``, ``compare.md`` and ``compare.png``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from helistate import _native
from helistate.config import EstimatorConfig, Structure
from helistate.estimate import estimate
from helistate.scenario import Faults, Scenario
from helistate.simulate import SimResult, SimulationError, simulate

STRUCTURES: tuple[Structure, ...] = ("cascade", "coupled")
#: Samples before this [s] are left out of ANEES and the in-band fraction (as campaigns).
SETTLE_S = 1.0
#: Probability of the per-sample NEES band whose in-band fraction is reported.
BAND = 0.95
#: Real logs of ``../shared/data`` replayed by both structures (each a different vehicle or
#: condition: SITL, a real VTOL, a helicopter at rest and one with its motors running).
LOGS = (
    "pyulog/sample.ulg",
    "pyulog/sample_px4_events.ulg",
    "pyulog/sample_logging_tagged_and_default_params.ulg",
    "pyulog/sample_log_small.ulg",
    "trex550_sysid_px4log/2016-08-09_11_35_37.px4log",
    "trex550_sysid_px4log/2016-09-08_10_32_26.px4log",
    "trex550_sysid_px4log/sess005_log001.px4log",
)


@dataclass(frozen=True)
class Case:
    """One closed-loop case of the study."""

    name: str
    description: str
    scenario: Scenario
    #: What the controller flies on.
    feedback: str = "filter"


def cases() -> list[Case]:
    """The study's cases: the paper's manoeuvre, a 20 s GPS outage, an aggressive manoeuvre
    and a 0.2 m/s² accelerometer bias."""
    a109 = Scenario.paper("a109")
    s = a109.sensors
    outage = a109.replace(
        duration=40.0,
        sensors=dataclasses.replace(
            s, gps=dataclasses.replace(s.gps, faults=Faults(dropouts=((10.0, 30.0),)))
        ),
    )
    # The A109 cannot hold 45° of bank (its flapping passes 20°); the X-Cell can, with 15° of
    # pitch, at up to 1.5 g.
    xcell = Scenario.paper("xcell")
    aggressive = xcell.replace(
        command=dataclasses.replace(
            xcell.command, phi_deg=-45.0, theta_deg=15.0, rate_limit_deg_s=30.0
        )
    )
    bias = a109.replace(
        sensors=dataclasses.replace(s, imu=dataclasses.replace(s.imu, accel_bias=(0.2, 0.0, 0.0)))
    )
    return [
        Case("paper", "A109, the paper's 15 s manoeuvre (φ −30°, θ 20°)", a109),
        # Flown on truth: with filter feedback the 8–10 m the estimate has drifted by the end
        # of the outage return in one fix, and the controller's reaction to that jump
        # overloads the rotor (flapping beyond 20°) on most seeds with either structure.
        Case(
            "gps_outage",
            "A109, 40 s, GPS lost from 10 to 30 s; the controller flies on truth",
            outage,
            "truth",
        ),
        Case("aggressive", "X-Cell, φ −45°, θ 15° at 30 °/s (up to 1.5 g)", aggressive),
        Case("accel_bias", "A109, accelerometer bias 0.2 m/s² on body x", bias),
    ]


def with_structure(sc: Scenario, structure: Structure) -> Scenario:
    """``sc`` with its estimator's structure set."""
    return sc.replace(estimator=dataclasses.replace(sc.estimator, structure=structure))


def _mean_se(x: list[float]) -> tuple[float, float]:
    a = np.asarray([v for v in x if math.isfinite(v)], dtype=float)
    if len(a) == 0:
        return math.nan, math.nan
    se = float(np.std(a, ddof=1) / math.sqrt(len(a))) if len(a) > 1 else math.nan
    return float(np.mean(a)), se


def _run_metrics(r: SimResult, sc: Scenario) -> dict[str, float]:
    """One run's scores: filter RMS errors, per-run ANEES and in-band fraction, tracking, the
    final accelerometer-bias estimate (x) and the peak specific force."""
    from helistate.paper import estimation_metrics, tracking_metrics

    out: dict[str, float] = dict(estimation_metrics(r)["filter"])
    keep = r.t >= SETTLE_S
    tail = (1.0 - BAND) / 2.0
    lo, hi = (_native.chi2_quantile(q, 6.0) for q in (tail, 1.0 - tail))
    for j, name in enumerate(("attitude", "position")):
        nees = r.nees[keep, j]
        nees = nees[np.isfinite(nees)]
        out[f"{name}_anees"] = float(np.mean(nees)) if len(nees) else math.nan
        out[f"{name}_in_band"] = float(np.mean((nees > lo) & (nees < hi))) if len(nees) else 0.0
    tracking = tracking_metrics(r)
    for key in ("phi_rms_deg", "theta_rms_deg", "psi_rms_deg", "height_rms_m"):
        out[f"tracking_{key}"] = float(tracking.get(key, math.nan))
    # The logged sensors replay through the same estimator to the run's own estimate.
    e = estimate(r.sensors, sc.estimator)
    out["accel_bias_x"] = math.nan if e.accel_bias is None else float(e.accel_bias[-1, 0])
    f = r.sensors.accel[1]
    out["peak_g"] = float(np.max(np.linalg.norm(f, axis=1)) / 9.80665)
    return out


def run_case(case: Case, structure: Structure, runs: int, first_seed: int = 0) -> dict[str, Any]:
    """``runs`` seeds of ``case`` (with its feedback): every score's mean over the runs (and
    the standard error of the ANEES), and how many runs lost the aircraft."""
    sc = with_structure(case.scenario, structure)
    per_run: list[dict[str, float]] = []
    lost = 0
    for seed in range(first_seed, first_seed + runs):
        try:
            r = simulate(sc, case.feedback, seed)  # type: ignore[arg-type]
        except SimulationError:
            lost += 1
            continue
        per_run.append(_run_metrics(r, sc))
    out: dict[str, Any] = {"runs": runs, "lost": lost}
    if not per_run:
        return out
    for key in per_run[0]:
        mean, se = _mean_se([m[key] for m in per_run])
        out[key] = mean
        if key.endswith("_anees"):
            out[f"{key}_se"] = se
    return out


def run_log(path: Path) -> dict[str, Any]:
    """A real log replayed by both structures, with the replay's default noise and with the
    noise matched to the log (``adapt_noise``: each sensor's mean NIS at its dof): roll and
    pitch RMS against the autopilot, horizontal position against it, the mean NIS per dof of
    each aiding sensor, and the coupled filter's final accelerometer bias."""
    from helistate.io import read_log
    from helistate.replay import MIN_NIS_SAMPLES, replay

    log = read_log(path)
    out: dict[str, Any] = {"duration_s": log.duration}
    for structure in STRUCTURES:
        cfg = dataclasses.replace(EstimatorConfig.replay(), structure=structure)
        for noise, adapt in (("default", False), ("matched", True)):
            r = replay(log, cfg, adapt_noise=adapt)
            m = r.metrics["vs_autopilot"]
            position = m.get("position")
            out.setdefault(structure, {})[noise] = {
                "roll_rms_deg": m["attitude_deg"]["roll"]["rms"],
                "pitch_rms_deg": m["attitude_deg"]["pitch"]["rms"],
                "horizontal_rms_m": None if position is None else position["horizontal_rms_m"],
                "nis_per_dof": {
                    k: v["nis_mean"] / v["dof"]
                    for k, v in r.metrics["nis"].items()
                    if v["with_nis"] >= MIN_NIS_SAMPLES
                },
                "accel_bias": None
                if r.estimate.accel_bias is None
                else [float(b) for b in r.estimate.accel_bias[-1]],
            }
    return out


def speed(duration: float = 120.0, repeats: int = 3) -> dict[str, float]:
    """ns per IMU sample of one whole :func:`helistate.estimate` call (the batch path,
    arrays in and out), per structure, on a synthetic recording of the peer benchmark's
    shape: 200 Hz IMU, inclinometers and compass at 50 Hz, GPS at 5 Hz. Best of
    ``repeats``, the structures alternating."""
    from helistate.synthetic import synthetic_recording

    rec = synthetic_recording(
        seed=0,
        duration=duration,
        gyro_rate=200.0,
        inclinometer_rate=50.0,
        compass_rate=50.0,
        gps_rate=5.0,
    )
    log = rec.sensor_log()
    best = dict.fromkeys(STRUCTURES, math.inf)
    for _ in range(repeats):
        for structure in STRUCTURES:
            cfg = EstimatorConfig(structure=structure)
            start = time.perf_counter()
            estimate(log, cfg)
            best[structure] = min(best[structure], time.perf_counter() - start)
    n = len(rec.gyro_t)
    return {s: best[s] / n * 1e9 for s in STRUCTURES}


def run_compare(
    runs: int = 20,
    data: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The whole study: every case by both structures, every log of :data:`LOGS` found under
    ``data``, and the speed."""
    say = progress or (lambda _line: None)
    result: dict[str, Any] = {"runs": runs, "cases": {}, "logs": {}, "skipped_logs": {}}
    for case in cases():
        result["cases"][case.name] = {"description": case.description}
        for structure in STRUCTURES:
            say(f"{case.name}: {structure}, {runs} seeds")
            result["cases"][case.name][structure] = run_case(case, structure, runs)
    if data is not None:
        for name in LOGS:
            path = data / name
            if not path.is_file():
                result["skipped_logs"][name] = "not found"
                continue
            say(f"replay {name}")
            try:
                result["logs"][name] = run_log(path)
            except ValueError as e:
                result["skipped_logs"][name] = str(e)
    say("speed")
    result["ns_per_imu_sample"] = speed()
    return result


def _f(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{round(x, digits) + 0.0:.{digits}f}"  # + 0.0: no "-0.000"


@dataclass(frozen=True)
class Table:
    """One table of the study, for the Markdown and the HTML report alike."""

    title: str
    caption: str
    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


def tables(result: dict[str, Any]) -> list[Table]:
    """The study's tables: the closed-loop cases, the real logs, the speed."""
    cases_rows = []
    for name, case in result["cases"].items():
        for s in STRUCTURES:
            c = case[s]
            cases_rows.append(
                (
                    name,
                    s,
                    _f(c.get("attitude_rms_deg")),
                    _f(c.get("position_rms_m")),
                    _f(c.get("velocity_rms_mps")),
                    f"{_f(c.get('attitude_anees'), 2)} ± {_f(c.get('attitude_anees_se'), 2)}",
                    f"{_f(c.get('position_anees'), 2)} ± {_f(c.get('position_anees_se'), 2)}",
                    f"{_f(c.get('attitude_in_band'), 2)}, {_f(c.get('position_in_band'), 2)}",
                    f"{_f(c.get('tracking_phi_rms_deg'))}, {_f(c.get('tracking_theta_rms_deg'))}",
                    _f(c.get("accel_bias_x")),
                    f"{c['lost']} of {c['runs']}",
                )
            )
    out = [
        Table(
            "Closed loop",
            f"{result['runs']} seeds per case: means over the runs (ANEES ± its "
            f"standard error; in band: the fraction of samples inside the 95 % χ²(6) band, "
            f"after {SETTLE_S:g} s; bias x: the final accelerometer-bias estimate, true 0.2 "
            "m/s² in accel_bias, 0 elsewhere)",
            (
                "case",
                "structure",
                "attitude RMS [°]",
                "position RMS [m]",
                "velocity RMS [m/s]",
                "attitude ANEES (6)",
                "position ANEES (6)",
                "in band (att, pos)",
                "φ, θ tracking RMS [°]",
                "bias x [m/s²]",
                "lost",
            ),
            tuple(cases_rows),
        )
    ]
    if result["logs"]:
        log_rows = []
        for name, log in result["logs"].items():
            row = [name, f"{log['duration_s']:.0f}"]
            for noise in ("default", "matched"):
                a, b = log["cascade"][noise], log["coupled"][noise]
                row += [
                    f"{_f(a['roll_rms_deg'])} / {_f(b['roll_rms_deg'])}",
                    f"{_f(a['pitch_rms_deg'])} / {_f(b['pitch_rms_deg'])}",
                ]
            a, b = log["cascade"]["default"], log["coupled"]["default"]
            bias = b["accel_bias"]
            row += [
                f"{_f(a['horizontal_rms_m'], 2)} / {_f(b['horizontal_rms_m'], 2)}",
                "–" if bias is None else ", ".join(_f(v) for v in bias),
            ]
            log_rows.append(tuple(row))
        out.append(
            Table(
                "Real logs",
                "replay against the autopilot, cascade / coupled, with EstimatorConfig.replay()'s "
                "cautious noise (default) and with the noise matched to each log (--adapt-noise: "
                "every sensor's mean NIS at its dof); horizontal position and bias with the "
                "default noise",
                (
                    "log",
                    "length [s]",
                    "roll RMS [°], default",
                    "pitch RMS [°], default",
                    "roll RMS [°], matched",
                    "pitch RMS [°], matched",
                    "horizontal [m]",
                    "coupled accel bias [m/s²]",
                ),
                tuple(log_rows),
            )
        )
    ns = result["ns_per_imu_sample"]
    out.append(
        Table(
            "Speed",
            "one helistate.estimate call (arrays in and out), 200 Hz IMU, 50 Hz "
            "inclinometers and compass, 5 Hz GPS; this machine, one run",
            ("structure", "ns per IMU sample", "× cascade"),
            tuple((s, f"{ns[s]:.0f}", f"{ns[s] / ns['cascade']:.2f}") for s in STRUCTURES),
        )
    )
    return out


def markdown(result: dict[str, Any]) -> str:
    """The study as Markdown: its tables, the cases and the logs it skipped."""
    lines = ["# Cascade against coupled", ""]
    for t in tables(result):
        lines += [f"## {t.title}", "", f"{t.caption[0].upper()}{t.caption[1:]}.", ""]
        lines.append("| " + " | ".join(t.headers) + " |")
        lines.append("|" + "---|" * len(t.headers))
        lines += ["| " + " | ".join(r) + " |" for r in t.rows]
        lines.append("")
    lines += ["Cases:", ""]
    lines += [f"- **{n}**: {c['description']}" for n, c in result["cases"].items()]
    lines += [f"- skipped {n}: {why}" for n, why in result["skipped_logs"].items()]
    return "\n".join(lines) + "\n"


def figure(result: dict[str, Any], path: str | Path) -> None:
    """Position RMS, attitude RMS and position ANEES per case, the structures side by side."""
    import matplotlib.pyplot as plt

    from helistate.plots import _save

    names = list(result["cases"])
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    panels = (
        ("position_rms_m", "position RMS [m]"),
        ("attitude_rms_deg", "attitude RMS [°]"),
        ("position_anees", "position ANEES (6 dof)"),
    )
    for ax, (key, label) in zip(axes, panels, strict=True):
        for i, s in enumerate(STRUCTURES):
            v = [result["cases"][n][s].get(key, math.nan) for n in names]
            ax.bar(x + (i - 0.5) * 0.38, v, 0.38, label=s)
        if key.endswith("anees"):
            ax.axhline(6.0, color="k", lw=0.8, ls="--")
        if key == "position_rms_m":
            # The outage drifts metres, the others centimetres.
            ax.set_yscale("log")
        ax.set_xticks(x, names, rotation=20)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"Cascade against coupled, closed loop, {result['runs']} seeds per case")
    fig.tight_layout()
    _save(fig, path)
