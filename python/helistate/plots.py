"""Figures (matplotlib, Agg backend; files written atomically)."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from helistate import rotations
from helistate._arrays import FloatArray
from helistate._io import atomic_binary
from helistate.allan import NoiseFit
from helistate.experiments import EstimationExperiment
from helistate.replay import ReplayResult


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    with atomic_binary(path) as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


def quaternion_figure(x: EstimationExperiment, path: str | os.PathLike[str]) -> None:
    """The seed's Fig. 2: true, filtered, measured and dead-reckoning q4 (= w), and errors."""
    rec, est = x.recording, x.estimate
    t = est.t
    truth = rotations.canonical(rec.truth_quaternion[est.first_index :])
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    a.plot(t, truth[:, 3], "k", lw=2.0, label="true")
    measured = rotations.canonical(x.sensor_quaternion)[:, 3]
    a.plot(x.sensor_t, measured, ".", ms=2, color="0.6", label="measured (inclinometers + compass)")
    a.plot(t, est.dead_reckoning_quaternion[:, 3], "C3", lw=1.0, label="dead reckoning")
    a.plot(t, est.quaternion[:, 3], "C0--", lw=1.2, label="Kalman filter")
    a.set_ylabel("q4 = w")
    a.legend(loc="best", fontsize=8)
    a.grid(alpha=0.3)
    err = np.degrees(np.linalg.norm(rotations.attitude_error(truth, est.quaternion), axis=1))
    dr = np.degrees(
        np.linalg.norm(rotations.attitude_error(truth, est.dead_reckoning_quaternion), axis=1)
    )
    bound = 3 * np.degrees(np.linalg.norm(est.attitude_sigma, axis=1))
    b.semilogy(t, dr, "C3", lw=1.0, label="dead reckoning")
    b.semilogy(t, err, "C0", lw=1.0, label="Kalman filter")
    b.semilogy(t, bound, "C0:", lw=1.0, label="filter 3σ")
    b.set_ylabel("attitude error [deg]")
    b.set_xlabel("time [s]")
    b.legend(loc="best", fontsize=8)
    b.grid(alpha=0.3, which="both")
    fig.suptitle("Attitude: filter vs dead reckoning vs raw sensors")
    fig.tight_layout()
    _save(fig, path)


def position_velocity_figure(x: EstimationExperiment, path: str | os.PathLike[str]) -> None:
    """The seed's Fig. 3: position and velocity error, filter vs dead reckoning (and GPS)."""
    rec, est = x.recording, x.estimate
    assert est.position is not None and est.velocity is not None
    assert est.dead_reckoning_position is not None and est.dead_reckoning_velocity is not None
    assert est.position_sigma is not None and est.velocity_sigma is not None
    k0, t = est.first_index, est.t
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for ax, truth, f, dr, sigma, unit, label in [
        (
            a,
            rec.truth_position[k0:],
            est.position,
            est.dead_reckoning_position,
            est.position_sigma,
            "m",
            "position",
        ),
        (
            b,
            rec.truth_velocity[k0:],
            est.velocity,
            est.dead_reckoning_velocity,
            est.velocity_sigma,
            "m/s",
            "velocity",
        ),
    ]:
        ax.semilogy(t, np.linalg.norm(truth - dr, axis=1), "C3", lw=1.0, label="dead reckoning")
        ax.semilogy(t, np.linalg.norm(truth - f, axis=1), "C0", lw=1.0, label="Kalman filter")
        ax.semilogy(t, 3 * np.linalg.norm(sigma, axis=1), "C0:", lw=1.0, label="filter 3σ")
        ax.set_ylabel(f"{label} error [{unit}]")
        ax.set_ylim(bottom=1e-3)  # the run starts exactly at rest: keep the axis readable
        ax.grid(alpha=0.3, which="both")
    kg = np.searchsorted(rec.gyro_t, rec.gps_t)
    a.semilogy(
        rec.gps_t,
        np.linalg.norm(rec.truth_position[kg] - rec.gps, axis=1),
        ".",
        ms=2,
        color="0.6",
        label="GPS",
    )
    kv = np.searchsorted(rec.gyro_t, x.gps_velocity_t)
    b.semilogy(
        x.gps_velocity_t,
        np.linalg.norm(rec.truth_velocity[kv] - x.gps_velocity, axis=1),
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


def replay_attitude_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """Roll, pitch and yaw: ours beside the autopilot's (and the truth, if logged)."""
    est = r.attitude
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ours = np.degrees(est.euler)
    refs = [(n, ref) for n, ref in (("autopilot", r.log.autopilot), ("truth", r.log.truth)) if ref]
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        for (label, ref), style in zip(refs, ("C3", "k:"), strict=False):
            ax.plot(
                ref.attitude_t,
                np.degrees(rotations.to_euler(ref.quaternion)[:, i]),
                style,
                lw=1.0,
                label=label,
            )
        ax.plot(est.t, ours[:, i], "C0", lw=1.0, label="helistate")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Replay: {os.path.basename(r.log.source)}")
    fig.tight_layout()
    _save(fig, path)


def replay_position_figure(r: ReplayResult, path: str | os.PathLike[str]) -> None:
    """NED position: ours, GPS and the autopilot's (origins aligned at our first sample)."""
    est = r.estimate
    assert est.position is not None
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ref = r.log.autopilot
    offset = None
    if ref is not None and ref.position is not None and ref.position_t is not None:
        p0 = np.array([np.interp(est.t[0], ref.position_t, ref.position[:, i]) for i in range(3)])
        offset = est.position[0] - p0
    for i, (ax, name) in enumerate(zip(axes, ("north", "east", "down"), strict=True)):
        ax.plot(r.log.gps_t, r.log.gps[:, i], ".", ms=3, color="0.6", label="GPS")
        if offset is not None and ref is not None and ref.position is not None:
            ax.plot(ref.position_t, ref.position[:, i] + offset[i], "C3", lw=1.0, label="autopilot")
        ax.plot(est.t, est.position[:, i], "C0", lw=1.0, label="helistate")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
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
