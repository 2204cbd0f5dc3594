"""Figures (matplotlib, Agg backend; files written atomically)."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from helistate import rotations
from helistate._io import atomic_binary
from helistate.experiments import AttitudeExperiment


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    with atomic_binary(path) as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


def quaternion_figure(x: AttitudeExperiment, path: str | os.PathLike[str]) -> None:
    """The seed's Fig. 2: true, filtered, measured and dead-reckoning q4 (= w), and errors."""
    rec, est = x.recording, x.estimate
    t = est.t
    truth = rotations.canonical(rec.truth_quaternion[est.first_index :])
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    a.plot(t, truth[:, 3], "k", lw=2.0, label="true")
    a.plot(
        x.sensor_t,
        rotations.canonical(x.sensor_quaternion)[:, 3],
        ".",
        ms=2,
        color="0.6",
        label="measured (inclinometers + compass)",
    )
    a.plot(t, est.dead_reckoning_quaternion[:, 3], "C3", lw=1.0, label="dead reckoning")
    a.plot(t, est.quaternion[:, 3], "C0--", lw=1.2, label="Kalman filter")
    a.set_ylabel("q4 = w")
    a.legend(loc="best", fontsize=8)
    a.grid(alpha=0.3)
    err = np.degrees(np.linalg.norm(rotations.attitude_error(truth, est.quaternion), axis=1))
    dr = np.degrees(
        np.linalg.norm(rotations.attitude_error(truth, est.dead_reckoning_quaternion), axis=1)
    )
    b.semilogy(t, dr, "C3", lw=1.0, label="dead reckoning")
    b.semilogy(t, err, "C0", lw=1.0, label="Kalman filter")
    b.semilogy(
        t,
        3 * np.degrees(np.linalg.norm(est.attitude_sigma, axis=1)),
        "C0:",
        lw=1.0,
        label="filter 3σ",
    )
    b.set_ylabel("attitude error [deg]")
    b.set_xlabel("time [s]")
    b.legend(loc="best", fontsize=8)
    b.grid(alpha=0.3, which="both")
    fig.suptitle("Attitude: filter vs dead reckoning vs raw sensors")
    fig.tight_layout()
    _save(fig, path)
