"""Figures (matplotlib, Agg backend; files written atomically)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from helistate import rotations
from helistate._arrays import FloatArray, every_kth
from helistate._io import atomic_binary
from helistate.allan import BIAS_INSTABILITY_FACTOR, Characterisation, relative_uncertainty
from helistate.montecarlo import MonteCarlo
from helistate.replay import ReplayResult, aligned_reference_position, interpolate_quaternions
from helistate.simulate import SimResult


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    with atomic_binary(path) as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class EstimationView:
    """What Figs. 2 and 3 show, from any experiment: truth, filter and dead reckoning on one
    time base (``t``), the raw sensors on theirs, and the filter's 1σ (``None`` hides the 3σ
    lines)."""

    t: FloatArray
    truth_quaternion: FloatArray
    filter_quaternion: FloatArray
    dead_reckoning_quaternion: FloatArray
    sensor_t: FloatArray
    sensor_quaternion: FloatArray
    attitude_sigma: FloatArray | None
    truth_position: FloatArray
    truth_velocity: FloatArray
    filter_position: FloatArray
    filter_velocity: FloatArray
    dead_reckoning_position: FloatArray
    dead_reckoning_velocity: FloatArray
    position_sigma: FloatArray | None
    velocity_sigma: FloatArray | None
    gps_t: FloatArray
    gps_error: FloatArray
    gps_velocity_t: FloatArray
    gps_velocity_error: FloatArray
    #: Legend of the 3σ lines: the filter's covariance is that of its fusion horizon, which
    #: trails the current-time estimate by the largest sensor delay.
    sigma_label: str = "filter 3σ"


def quaternion_figure(x: EstimationView, path: str | os.PathLike[str]) -> None:
    """The paper's Fig. 2: true, filtered, measured and dead-reckoning q4 (= w), and errors."""
    t = x.t
    truth = rotations.canonical(x.truth_quaternion)
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    a.plot(t, truth[:, 3], "k", lw=2.0, label="true")
    measured = rotations.canonical(x.sensor_quaternion)[:, 3]
    a.plot(x.sensor_t, measured, ".", ms=2, color="0.6", label="measured (inclinometers + compass)")
    a.plot(
        t,
        rotations.canonical(x.dead_reckoning_quaternion)[:, 3],
        "C3",
        lw=1.0,
        label="dead reckoning",
    )
    a.plot(t, rotations.canonical(x.filter_quaternion)[:, 3], "C0--", lw=1.2, label="Kalman filter")
    a.set_ylabel("q4 = w")
    a.legend(loc="best", fontsize=8)
    a.grid(alpha=0.3)
    err = np.degrees(np.linalg.norm(rotations.attitude_error(truth, x.filter_quaternion), axis=1))
    dr = np.degrees(
        np.linalg.norm(rotations.attitude_error(truth, x.dead_reckoning_quaternion), axis=1)
    )
    truth_at_sensor = interpolate_quaternions(t, truth, x.sensor_t)
    raw = np.degrees(
        np.linalg.norm(rotations.attitude_error(truth_at_sensor, x.sensor_quaternion), axis=1)
    )
    b.semilogy(x.sensor_t, raw, ".", ms=2, color="0.6", label="raw sensors")
    b.semilogy(t, dr, "C3", lw=1.0, label="dead reckoning")
    b.semilogy(t, err, "C0", lw=1.0, label="Kalman filter")
    if x.attitude_sigma is not None:
        bound = 3 * np.degrees(np.linalg.norm(x.attitude_sigma, axis=1))
        b.semilogy(t, bound, "C0:", lw=1.0, label=f"{x.sigma_label}: 3·√tr P")
    b.set_ylabel("attitude error |δθ| [deg]")
    b.set_xlabel("time [s]")
    b.legend(loc="best", fontsize=8)
    b.grid(alpha=0.3, which="both")
    fig.suptitle("Attitude: filter vs dead reckoning vs raw sensors")
    fig.tight_layout()
    _save(fig, path)


def position_velocity_figure(x: EstimationView, path: str | os.PathLike[str]) -> None:
    """The paper's Fig. 3: position and velocity error, filter vs dead reckoning (and GPS)."""
    t = x.t
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for ax, truth, f, dr, sigma, unit, label in [
        (
            a,
            x.truth_position,
            x.filter_position,
            x.dead_reckoning_position,
            x.position_sigma,
            "m",
            "position",
        ),
        (
            b,
            x.truth_velocity,
            x.filter_velocity,
            x.dead_reckoning_velocity,
            x.velocity_sigma,
            "m/s",
            "velocity",
        ),
    ]:
        ax.semilogy(t, np.linalg.norm(truth - dr, axis=1), "C3", lw=1.0, label="dead reckoning")
        ax.semilogy(t, np.linalg.norm(truth - f, axis=1), "C0", lw=1.0, label="Kalman filter")
        if sigma is not None:
            ax.semilogy(
                t,
                3 * np.linalg.norm(sigma, axis=1),
                "C0:",
                lw=1.0,
                label=f"{x.sigma_label}: 3·√tr P",
            )
        ax.set_ylabel(f"{label} error [{unit}]")
        ax.set_ylim(bottom=1e-3)  # runs start exactly at rest: keep the axis readable
        ax.grid(alpha=0.3, which="both")
    a.semilogy(x.gps_t, np.linalg.norm(x.gps_error, axis=1), ".", ms=2, color="0.6", label="GPS")
    b.semilogy(
        x.gps_velocity_t,
        np.linalg.norm(x.gps_velocity_error, axis=1),
        ".",
        ms=2,
        color="0.6",
        label="GPS differences",
    )
    a.legend(loc="best", fontsize=8)
    b.legend(loc="best", fontsize=8)
    b.set_xlabel("time [s]")
    fig.suptitle("Position and velocity error: filter vs dead reckoning vs GPS")
    fig.tight_layout()
    _save(fig, path)


def baseline_figure(r: SimResult, path: str | os.PathLike[str], title: str | None = None) -> None:
    """Attitude and height against their (shaped) commands, and the four controls: the paper's
    Fig. 1 for the noise-free truth-feedback run; ``title`` names any other run."""
    t = r.t
    euler = np.degrees(r.truth.euler)
    fig, axes = plt.subplots(3, 1, figsize=(10.5, 8), sharex=True)
    a, h, c = axes
    for i, (name, color) in enumerate((("φ", "C0"), ("θ", "C1"), ("ψ", "C2"))):
        a.plot(t, euler[:, i], color, lw=1.5, label=name)
        a.plot(t, np.degrees(r.command[:, i]), color, ls=":", lw=1.0, label=f"{name} command")
    a.set_ylabel("attitude [deg]")
    outside = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 8}
    a.legend(**outside)  # beside the axes: inside, it hid the φ overshoot
    h.plot(t, -r.truth.position[:, 2], "k", lw=1.5, label="h")
    h.plot(t, r.command[:, 3], "k:", lw=1.0, label="h command")
    h.set_ylabel("height [m]")
    h.legend(**outside)
    for i, name in enumerate(("θ0 collective", "θ1s longitudinal", "θ1c lateral", "θ0T tail")):
        c.plot(t, np.degrees(r.controls[:, i]), lw=1.0, label=name)
    c.set_ylabel("controls [deg]")
    c.set_xlabel("time [s]")
    c.legend(**outside)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(
        title or f"Baseline: {r.scenario.vehicle}, SDRE on the true state, no sensor noise"
    )
    fig.tight_layout()
    _save(fig, path)


_FEEDBACK_LABELS = {
    "truth": "no noise, no filter",
    "sensors": "noise, no filter (raw sensors)",
    "filter": "noise, two Kalman filters",
    "dead_reckoning": "noise, dead reckoning",
}


def closed_loop_figure(
    baseline: SimResult, runs: dict[str, SimResult], path: str | os.PathLike[str]
) -> None:
    """The paper's Fig. 4: θ and φ with the controller fed by each state source."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    styles = {"sensors": ("0.55", 0.8), "dead_reckoning": ("C3", 1.0), "filter": ("C0", 1.2)}
    for i, (ax, name) in enumerate(zip(axes, ("φ", "θ"), strict=True)):
        ax.plot(
            baseline.t,
            np.degrees(baseline.truth.euler[:, i]),
            "k",
            lw=2.0,
            label=_FEEDBACK_LABELS["truth"],
        )
        for fb, r in runs.items():
            if fb == "truth":
                continue
            color, lw = styles[fb]
            ax.plot(
                r.t, np.degrees(r.truth.euler[:, i]), color=color, lw=lw, label=_FEEDBACK_LABELS[fb]
            )
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Closed loop: attitude with each state source")
    fig.tight_layout()
    _save(fig, path)


def nees_figure(mc: MonteCarlo, path: str | os.PathLike[str]) -> None:
    """Seed-averaged NEES of both filters against their χ² intervals."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    runs = mc.summary["runs"]
    for j, (ax, name) in enumerate(zip(axes, ("attitude", "position"), strict=True)):
        lo, hi = mc.band[j]
        ax.plot(mc.t, mc.anees[:, j], "C0", lw=1.0, label=f"NEES averaged over {runs} runs")
        ax.axhline(lo, color="k", ls=":", lw=1.0)
        ax.axhline(hi, color="k", ls=":", lw=1.0, label=f"{mc.summary['probability']:.0%} χ²")
        settle = mc.summary["settle_s"]
        ax.axvspan(mc.t[0], settle, color="0.85", alpha=0.6, label="start-up, left out of ANEES")
        ax.set_ylabel(f"{name} NEES ({mc.summary[name]['dof']} dof)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Filter consistency in the closed loop")
    fig.tight_layout()
    _save(fig, path)


#: Points per line at most in the replay figures (an hour at 250 Hz would be 900 000).
REPLAY_POINTS = 5000


def replay_attitude_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """Roll, pitch and yaw: ours beside the autopilot's (and the truth, if logged), against
    time since the log's first IMU sample (logs stamp in boot or UNIX time); quiet windows
    shaded, with the gravity direction's roll and pitch over their second half."""
    k = every_kth(len(r.attitude.t), REPLAY_POINTS)
    est = r.attitude
    t0 = float(r.log.imu_t[0])
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ours = np.degrees(est.euler[k])
    bound = 3 * np.degrees(est.attitude_sigma[k])  # small-angle: δθ's body axes ≈ roll, pitch, yaw
    refs = [(n, ref) for n, ref in (("autopilot", r.log.autopilot), ("truth", r.log.truth)) if ref]
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        for (label, ref), style in zip(refs, ("C3", "k:"), strict=False):
            j = every_kth(len(ref.attitude_t), REPLAY_POINTS)
            ax.plot(
                ref.attitude_t[j] - t0,
                np.degrees(rotations.to_euler(ref.quaternion[j])[:, i]),
                style,
                lw=1.0,
                label=label,
            )
        ax.plot(est.t[k] - t0, ours[:, i], "C0", lw=1.0, label="helistate")
        ax.fill_between(
            est.t[k] - t0,
            ours[:, i] - bound[:, i],
            ours[:, i] + bound[:, i],
            color="C0",
            alpha=0.2,
            lw=0,
            label="helistate ±3σ",
        )
        if i < 2:
            # Where the vehicle is still, the gravity direction is the tilt (helistate.io.quiet).
            for n_w, w in enumerate(r.metrics.get("quiet_windows", [])):
                ax.axvspan(w["from_s"], w["to_s"], color="0.85", lw=0, zorder=0)
                ax.hlines(
                    w["gravity_roll_pitch_deg"][i],
                    0.5 * (w["from_s"] + w["to_s"]),
                    w["to_s"],
                    colors="k",
                    lw=2.0,
                    label="gravity, vehicle still" if n_w == 0 else None,
                )
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
        # The axis fits the angles, not the band: a σ of tens of degrees (before the first
        # fix, after a reset) would otherwise squash every line into one.
        lines = [ours[:, i]] + [
            np.degrees(rotations.to_euler(ref.quaternion)[:, i]) for _, ref in refs
        ]
        low = min(float(np.nanmin(v)) for v in lines if len(v))
        high = max(float(np.nanmax(v)) for v in lines if len(v))
        margin = max(0.1 * (high - low), 1.0)
        ax.set_ylim(max(low - margin, -200.0), min(high + margin, 200.0))
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time since the log's first IMU sample [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}, attitude")
    fig.tight_layout()
    _save(fig, path)


def replay_position_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """NED position: ours with ±3σ, GPS, the autopilot's and the truth (if logged; origins
    aligned at our first sample), against time since the log's first IMU sample."""
    est = r.estimate
    assert est.position is not None and est.position_sigma is not None
    k = every_kth(len(est.t), REPLAY_POINTS)
    t0 = float(r.log.imu_t[0])
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    refs = {
        name: aligned
        for name, ref in (("autopilot", r.log.autopilot), ("truth", r.log.truth))
        if ref is not None
        and (aligned := aligned_reference_position(ref, est.t, est.position)) is not None
    }
    for i, (ax, name) in enumerate(zip(axes, ("north", "east", "down"), strict=True)):
        ax.plot(r.log.gps_t - t0, r.log.gps[:, i], ".", ms=3, color="0.6", label="GPS")
        for (label, p), style in zip(refs.items(), ("C3", "k--"), strict=False):
            ax.plot(est.t[k] - t0, p[k, i], style, lw=1.0, label=label)
        ax.plot(est.t[k] - t0, est.position[k, i], "C0", lw=1.0, label="helistate")
        bound = 3 * est.position_sigma[k, i]
        ax.fill_between(
            est.t[k] - t0,
            est.position[k, i] - bound,
            est.position[k, i] + bound,
            color="C0",
            alpha=0.2,
            lw=0,
            label="helistate ±3σ",
        )
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time since the log's first IMU sample [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}, position")
    fig.tight_layout()
    _save(fig, path)


def replay_vibration_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """ArduPilot-style VIBE per body axis of the raw IMU with the guide's 30 and 60 m/s²
    lines, and below it the clipped samples per axis (from the log's flags) or the
    autopilot's clip counter, against time since the log's first IMU sample."""
    from helistate.io.vibration import VIBE_FINE, VIBE_TROUBLE

    m = r.vibration
    assert m is not None
    t0 = float(r.log.imu_t[0])
    k = every_kth(len(m.t), REPLAY_POINTS)
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(9, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]}
    )
    for i, axis in enumerate("xyz"):
        top.plot(m.t[k] - t0, m.vibe[k, i], f"C{i}", lw=1.0, label=f"VIBE {axis}")
    peak = float(m.vibe.max())
    for level, color, words in (
        (VIBE_FINE, "C1", "fine below"),
        (VIBE_TROUBLE, "C3", "trouble above"),
    ):
        if peak > 0.3 * level:
            top.axhline(level, color=color, ls="--", lw=1.0, label=f"{words} {level:g} m/s²")
    if peak <= 0.3 * VIBE_FINE:
        top.set_title(
            f"peak {peak:.2g} m/s²: far below ArduPilot's guide's {VIBE_FINE:g} m/s² (fine) "
            f"and {VIBE_TROUBLE:g} m/s² (trouble)",
            fontsize=9,
        )
    top.set_ylabel("VIBE [m/s²]")
    top.set_ylim(bottom=0.0)
    top.grid(alpha=0.3)
    top.legend(loc="upper right", fontsize=8)
    clipped = r.log.accel_clipped
    logged = r.log.vibration

    def say(text: str) -> None:
        bottom.text(0.5, 0.5, text, ha="center", va="center", transform=bottom.transAxes)
        bottom.set_yticks([])

    if clipped is not None and clipped.any():
        for i, axis in enumerate("xyz"):
            bottom.plot(r.log.imu_t - t0, np.cumsum(clipped[:, i]), f"C{i}", lw=1.0, label=axis)
        bottom.set_ylabel("clipped samples\n(cumulative)")
        bottom.set_ylim(bottom=0.0)
        bottom.legend(loc="upper left", fontsize=8)
    elif logged is not None and len(logged.t) and logged.clips[-1] > logged.clips[0]:
        bottom.plot(logged.t - t0, logged.clips - logged.clips[0], "k", lw=1.0)
        bottom.set_ylabel(f"clips\n({logged.source})")
        bottom.set_ylim(bottom=0.0)
    elif clipped is not None or logged is not None:
        say("no clipping: the log flags or counts it, and it never happened")
    else:
        say("the log records no clipping")
    bottom.grid(alpha=0.3)
    bottom.set_xlabel("time since the log's first IMU sample [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}, vibration (raw IMU)")
    fig.tight_layout()
    _save(fig, path)


def allan_figure(c: Characterisation, unit: dict[str, str], path: str | os.PathLike[str]) -> None:
    """Log-log Allan deviation per axis with 1σ error bars (Lesage & Audoin), the fitted
    three-term model (dashed), the slope guides of its terms for the first axis of each
    sensor (N/√τ slope −½, B flat, K√(τ/3) slope +½; the fitted values in the legend) and
    the τ range left out of the fit shaded."""
    groups = sorted({k.split("_")[0] for k in c.curves})
    fig, axes = plt.subplots(1, len(groups), figsize=(6.5 * len(groups), 5), squeeze=False)
    for ax, g in zip(axes[0], groups, strict=True):
        members = [(k, v) for k, v in c.curves.items() if k.startswith(g)]
        for i, (name, (taus, adev, fit)) in enumerate(members):
            rel = relative_uncertainty(taus, c.duration_s)
            ax.errorbar(taus, adev, yerr=rel * adev, fmt="none", ecolor=f"C{i}", alpha=0.4, lw=0.8)
            ax.loglog(taus, adev, f"C{i}", lw=1.2, label=name)
            ax.loglog(taus, fit.model(taus), f"C{i}--", lw=0.8)
        taus, _, fit = members[0][1]
        u = unit[g]
        guides = [
            (fit.white / np.sqrt(taus), f"N = {fit.white:.3g} {u}/√Hz ({members[0][0]})"),
            (
                np.full_like(taus, np.sqrt(BIAS_INSTABILITY_FACTOR) * fit.bias_instability),
                f"B = {fit.bias_instability:.3g} {u}",
            ),
            (fit.random_walk * np.sqrt(taus / 3.0), f"K = {fit.random_walk:.3g} {u}·√Hz"),
        ]
        for (y, text), style in zip(guides, ("-.", ":", (0, (5, 2, 1, 2))), strict=True):
            if np.all(y > 0):
                ax.loglog(taus, y, color="0.35", ls=style, lw=0.9, label=text)
        ax.axvspan(taus[0], c.min_tau_s, color="0.85", alpha=0.6, label="left out of the fit")
        ax.set_xlabel("τ [s]")
        ax.set_ylabel(f"Allan deviation [{u}]")
        ax.set_title(f"{g}: overlapping ADEV ±1σ, fit dashed")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    _save(fig, path)
