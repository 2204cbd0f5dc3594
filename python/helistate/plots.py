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
from helistate._arrays import FloatArray
from helistate._io import atomic_binary
from helistate.allan import NoiseFit
from helistate.montecarlo import MonteCarlo
from helistate.replay import ReplayResult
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
    b.semilogy(t, dr, "C3", lw=1.0, label="dead reckoning")
    b.semilogy(t, err, "C0", lw=1.0, label="Kalman filter")
    if x.attitude_sigma is not None:
        bound = 3 * np.degrees(np.linalg.norm(x.attitude_sigma, axis=1))
        b.semilogy(t, bound, "C0:", lw=1.0, label=x.sigma_label)
    b.set_ylabel("attitude error [deg]")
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
            ax.semilogy(t, 3 * np.linalg.norm(sigma, axis=1), "C0:", lw=1.0, label=x.sigma_label)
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
    fig.suptitle("Position and velocity: filter vs dead reckoning")
    fig.tight_layout()
    _save(fig, path)


def baseline_figure(r: SimResult, path: str | os.PathLike[str], title: str | None = None) -> None:
    """Attitude and height against their (shaped) commands, and the four controls: the paper's
    Fig. 1 for the noise-free truth-feedback run; ``title`` names any other run."""
    t = r.t
    euler = np.degrees(r.truth.euler)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    a, h, c = axes
    for i, (name, color) in enumerate((("φ", "C0"), ("θ", "C1"), ("ψ", "C2"))):
        a.plot(t, euler[:, i], color, lw=1.5, label=name)
        a.plot(t, np.degrees(r.command[:, i]), color, ls=":", lw=1.0, label=f"{name} command")
    a.set_ylabel("attitude [deg]")
    a.legend(loc="best", fontsize=8, ncol=3)
    h.plot(t, -r.truth.position[:, 2], "k", lw=1.5, label="h")
    h.plot(t, r.command[:, 3], "k:", lw=1.0, label="h command")
    h.set_ylabel("height [m]")
    h.legend(loc="best", fontsize=8)
    for i, name in enumerate(("θ0 collective", "θ1s longitudinal", "θ1c lateral", "θ0T tail")):
        c.plot(t, np.degrees(r.controls[:, i]), lw=1.0, label=name)
    c.set_ylabel("controls [deg]")
    c.set_xlabel("time [s]")
    c.legend(loc="best", fontsize=8, ncol=2)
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
        ax.set_ylabel(f"{name} NEES ({mc.summary[name]['dof']} dof)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Filter consistency in the closed loop")
    fig.tight_layout()
    _save(fig, path)


def replay_attitude_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """Roll, pitch and yaw: ours beside the autopilot's (and the truth, if logged), against
    time since the log's first IMU sample (logs stamp in boot or UNIX time)."""
    est = r.attitude
    t0 = float(r.log.imu_t[0])
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ours = np.degrees(est.euler)
    refs = [(n, ref) for n, ref in (("autopilot", r.log.autopilot), ("truth", r.log.truth)) if ref]
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        for (label, ref), style in zip(refs, ("C3", "k:"), strict=False):
            ax.plot(
                ref.attitude_t - t0,
                np.degrees(rotations.to_euler(ref.quaternion)[:, i]),
                style,
                lw=1.0,
                label=label,
            )
        ax.plot(est.t - t0, ours[:, i], "C0", lw=1.0, label="helistate")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time since the log's first IMU sample [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}")
    fig.tight_layout()
    _save(fig, path)


def replay_position_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """NED position: ours, GPS and the autopilot's (origins aligned at our first sample),
    against time since the log's first IMU sample."""
    est = r.estimate
    assert est.position is not None
    t0 = float(r.log.imu_t[0])
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ref = r.log.autopilot
    offset = None
    if ref is not None and ref.position is not None and ref.position_t is not None:
        p0 = np.array([np.interp(est.t[0], ref.position_t, ref.position[:, i]) for i in range(3)])
        offset = est.position[0] - p0
    for i, (ax, name) in enumerate(zip(axes, ("north", "east", "down"), strict=True)):
        ax.plot(r.log.gps_t - t0, r.log.gps[:, i], ".", ms=3, color="0.6", label="GPS")
        if (
            offset is not None
            and ref is not None
            and ref.position is not None
            and ref.position_t is not None
        ):
            ax.plot(
                ref.position_t - t0, ref.position[:, i] + offset[i], "C3", lw=1.0, label="autopilot"
            )
        ax.plot(est.t - t0, est.position[:, i], "C0", lw=1.0, label="helistate")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time since the log's first IMU sample [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}, position")
    fig.tight_layout()
    _save(fig, path)


def allan_figure(
    curves: dict[str, tuple[FloatArray, FloatArray, NoiseFit]],
    unit: dict[str, str],
    path: str | os.PathLike[str],
) -> None:
    """Log-log Allan deviation per axis with the fitted three-term model (dashed)."""
    groups = sorted({k.split("_")[0] for k in curves})
    fig, axes = plt.subplots(1, len(groups), figsize=(6 * len(groups), 4.5), squeeze=False)
    for ax, g in zip(axes[0], groups, strict=True):
        for i, (name, (taus, adev, fit)) in enumerate(
            (k, v) for k, v in curves.items() if k.startswith(g)
        ):
            ax.loglog(taus, adev, f"C{i}", lw=1.2, label=name)
            ax.loglog(taus, fit.model(taus), f"C{i}--", lw=0.8)
        ax.set_xlabel("τ [s]")
        ax.set_ylabel(f"Allan deviation [{unit[g]}]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, title="dashed: fit N/√τ, B, K√(τ/3)", title_fontsize=7)
    fig.tight_layout()
    _save(fig, path)
