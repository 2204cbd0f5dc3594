"""``simulate``: one closed-loop run (dynamics, sensors, both filters, SDRE) in one native call."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Literal

import numpy as np

from helistate import _native, rotations
from helistate._arrays import BoolArray, FloatArray
from helistate._io import atomic_binary
from helistate.estimate import Resets
from helistate.scenario import Scenario
from helistate.sensorlog import SensorLog

Feedback = Literal["truth", "sensors", "dead_reckoning", "filter"]
FEEDBACKS: tuple[Feedback, ...] = ("truth", "sensors", "dead_reckoning", "filter")

#: Raised when a run diverges; the message names the simulation time.
SimulationError = _native.SimulationError


@dataclass(frozen=True)
class StateTrack:
    """One source's view of the vehicle, at the IMU rate. Rows where the source had no value
    yet (``valid`` false; e.g. before the first GPS fix) hold NaN."""

    valid: BoolArray
    position: FloatArray
    velocity: FloatArray
    quaternion: FloatArray
    rates: FloatArray

    @property
    def euler(self) -> FloatArray:
        """Roll, pitch, yaw [rad]."""
        return rotations.to_euler(self.quaternion)


@dataclass(frozen=True)
class SimResult:
    """A closed-loop run, sampled at the IMU rate (docs/DESIGN.md §6).

    ``estimate`` is the filters' current-time output (what the controller reads); ``nees``,
    ``sigma`` and ``fusion_error`` are at their fusion horizon (behind by the largest
    ``scenario.estimator`` delay), against the truth of that time.

    Attributes
    ----------
    scenario : Scenario
        What was flown.
    feedback : str
        The state the controller was fed: "truth", "sensors", "dead_reckoning" or "filter".
    seed : int
        The sensor-noise seed.
    t : (N,) array
        Time of each row [s] (the IMU samples).
    truth : StateTrack
        The true state.
    gyro_bias : (N, 3) array
        The true gyro bias [rad/s].
    estimate : StateTrack
        The two filters (rates: gyro minus estimated bias).
    dead_reckoning : StateTrack
        Unaided integration from the filters' first state.
    measured : StateTrack
        The raw sensors as the ``sensors`` feedback sees them: attitude from inclinometers
        and compass, position from GPS, velocity from GPS differences, held.
    controls : (N, 4) array
        ``[θ0, θ1s, θ1c, θ0T]`` [rad]: collective, longitudinal and lateral cyclic, tail.
    command : (N, 4) array
        The shaped command ``[φ, θ, ψ, h]`` [rad, rad, rad, m].
    nees : (N, 2) array
        NEES of the attitude filter (6 dof) and of the position filter's ``[δr, δu]`` (6 dof).
    fusion_error : (N, 2) array
        Attitude error angle [rad] and position error [m] at the fusion horizon.
    sigma : (N, 9) array
        The filters' 1σ: ``[δθ (3) rad, δr (3) m, δu (3) m/s]``.
    sensors : SensorLog
        What a flight log of this run would hold.
    imu_clipped : (M, 6) bool array
        Per IMU sample of ``sensors``, which axes clipped at the IMU's range: accelerometer
        x, y, z, then gyro x, y, z (``scenario.sensors.imu.accel_range``, ``gyro_range``).
    riccati_fallbacks : int
        Controller frames that kept the last good gain (failed CARE solve).
    control_frames : int
        Controller frames run.
    resets, counters, health
        What the filters did beyond fusing (as in :class:`Estimate`).
    """

    scenario: Scenario
    feedback: Feedback
    seed: int
    t: FloatArray
    truth: StateTrack
    gyro_bias: FloatArray
    estimate: StateTrack
    dead_reckoning: StateTrack
    measured: StateTrack
    controls: FloatArray
    command: FloatArray
    nees: FloatArray
    fusion_error: FloatArray
    sigma: FloatArray
    sensors: SensorLog
    imu_clipped: BoolArray
    riccati_fallbacks: int
    control_frames: int
    resets: Resets
    counters: dict[str, dict[str, int]]
    health: dict[str, int]

    def export(
        self, target: str | os.PathLike[str], fmt: str | None = None
    ) -> list[os.PathLike[str]]:
        """The run's time series — the filters' estimate with its σ, the truth, resets,
        controls, command, NEES — written to ``target`` (a folder of Parquet or CSV files, or a
        ``.mcap`` file; :mod:`helistate.export`, columns in docs/EXPORT.md)."""
        from helistate import __version__
        from helistate.export import export, simulation_tables

        run = f"{self.scenario.vehicle}, {self.feedback} feedback, seed {self.seed}"
        meta = {"helistate_version": __version__, "source": f"simulate {run}"}
        return list(export(simulation_tables(self), target, fmt, meta))

    def save_npz(self, path: str | os.PathLike[str]) -> None:
        """All arrays in one NumPy ``.npz`` (keys as the attribute paths, e.g.
        ``estimate.quaternion``, ``sensors.gyro_t``), written atomically."""
        arrays: dict[str, FloatArray | BoolArray] = {
            "t": self.t,
            "gyro_bias": self.gyro_bias,
            "controls": self.controls,
            "command": self.command,
            "nees": self.nees,
            "fusion_error": self.fusion_error,
            "sigma": self.sigma,
        }
        for name in ("truth", "estimate", "dead_reckoning", "measured"):
            track: StateTrack = getattr(self, name)
            for k in ("valid", "position", "velocity", "quaternion", "rates"):
                arrays[f"{name}.{k}"] = getattr(track, k)
        arrays["imu_clipped"] = self.imu_clipped
        for stream in ("gyro", "accel", "inclinometer", "compass", "gps", "baro"):
            t, v = getattr(self.sensors, stream)
            arrays[f"sensors.{stream}_t"] = t
            arrays[f"sensors.{stream}"] = v
        arrays["resets.t"] = self.resets.t
        arrays["resets.kind"] = np.asarray(self.resets.kind, dtype=str)
        with atomic_binary(path) as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]


def _track(d: dict[str, object], prefix: str) -> StateTrack:
    def a(k: str) -> FloatArray:
        return np.asarray(d[f"{prefix}.{k}"])

    return StateTrack(
        np.asarray(d[f"{prefix}.valid"], dtype=bool),
        a("position"),
        a("velocity"),
        a("quaternion"),
        a("rates"),
    )


def simulate(
    scenario: Scenario | None = None,
    feedback: Feedback = "filter",
    seed: int = 0,
    noise_free: bool = False,
) -> SimResult:
    """Runs ``scenario`` (default :meth:`Scenario.paper`) with the controller's state taken
    from ``feedback``; sensor noise drawn from ``seed`` (bit-for-bit reproducible).
    ``noise_free`` removes every sensor noise, bias and fault (the paper's baseline, with
    ``feedback="truth"``). Raises :class:`SimulationError` if the run diverges."""
    sc = scenario if scenario is not None else Scenario.paper()
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback: unknown value {feedback!r} (allowed: {list(FEEDBACKS)})")
    if not (isinstance(seed, int) and 0 <= seed < 2**64):
        raise ValueError(f"seed: value {seed!r} is out of range (allowed: integers in [0, 2**64))")
    d = _native.simulate_closed_loop(sc.to_dict(), feedback, seed, noise_free)
    n = len(d["t"])
    truth = StateTrack(
        np.ones(n, dtype=bool), d["position"], d["velocity"], d["quaternion"], d["rates"]
    )
    clipped = ((d["imu_clipped"][:, None] >> np.arange(6, dtype=np.uint8)) & 1).astype(bool)
    log = SensorLog(
        gyro=(d["imu_t"], d["gyro"]),
        accel=(d["imu_t"], d["accel"]),
        accel_clipped=clipped[:, :3] if clipped[:, :3].any() else None,
        inclinometer=(d["inclinometer_t"], d["inclinometer"]),
        compass=(d["compass_t"], d["compass"]),
        gps=(d["gps_t"], d["gps"]),
        baro=(d["baro_t"], d["baro"]) if len(d["baro_t"]) else None,
    )
    return SimResult(
        scenario=sc,
        feedback=feedback,
        seed=seed,
        t=d["t"],
        truth=truth,
        gyro_bias=d["gyro_bias"],
        estimate=_track(d, "filter"),
        dead_reckoning=_track(d, "dead_reckoning"),
        measured=_track(d, "sensors"),
        controls=d["controls"],
        command=d["command"],
        nees=d["nees"],
        fusion_error=d["fusion_error"],
        sigma=d["sigma"],
        sensors=log,
        imu_clipped=clipped,
        riccati_fallbacks=int(d["fallbacks"]),
        control_frames=int(d["frames"]),
        resets=Resets.from_native(d["resets"]),
        counters=d["counters"],
        health=d["health"],
    )
