"""Synthetic recordings with exact analytic truth, generated in Rust."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from helistate import _native
from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog
from helistate.sensorlog import SensorLog


@dataclass(frozen=True)
class SyntheticRecording:
    """Every sensor of a synthetic flight and its truth (SI units, NED, body FRD)."""

    gyro_t: FloatArray
    gyro: FloatArray
    accel_t: FloatArray
    accel: FloatArray
    inclinometer_t: FloatArray
    inclinometer: FloatArray
    compass_t: FloatArray
    compass: FloatArray
    gps_t: FloatArray
    gps: FloatArray
    truth_quaternion: FloatArray
    truth_gyro_bias: FloatArray
    truth_position: FloatArray
    truth_velocity: FloatArray
    baro_t: FloatArray
    baro: FloatArray

    @property
    def sensors(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """The attitude sensors as ``(t, values)`` pairs, the form of
        :func:`helistate.estimate_attitude`."""
        return {
            "gyro": (self.gyro_t, self.gyro),
            "inclinometer": (self.inclinometer_t, self.inclinometer),
            "compass": (self.compass_t, self.compass),
        }

    def sensor_log(self) -> SensorLog:
        """Every sensor as a :class:`SensorLog`, the form of :func:`helistate.estimate`."""
        return SensorLog(
            gyro=(self.gyro_t, self.gyro),
            accel=(self.accel_t, self.accel),
            inclinometer=(self.inclinometer_t, self.inclinometer),
            compass=(self.compass_t, self.compass),
            gps=(self.gps_t, self.gps),
            baro=(self.baro_t, self.baro) if len(self.baro_t) else None,
        )


#: Older name, kept for the attitude-only demos.
SyntheticAttitude = SyntheticRecording


def synthetic_recording(seed: int = 0, **overrides: Any) -> SyntheticRecording:
    """The paper's sensors (gyro and accelerometers 100 Hz, inclinometers and compass 10 Hz,
    GPS 5 Hz) along a 120 s manoeuvre with roll ±30°, pitch ±20°, yaw ±90° and tens of metres of
    motion, starting at rest. Keyword overrides (SI): ``duration``, ``gyro_rate``,
    ``imu_jitter`` (fraction of the IMU period), ``inclinometer_rate``, ``compass_rate``,
    ``gps_rate``, ``gyro_rate_noise_density``, ``gyro_rate_random_walk_density``,
    ``initial_bias`` (3), ``initial_bias_sigma``, ``inclinometer_sigma``, ``compass_sigma``,
    ``accel_noise_density``, ``accel_bias`` (3), ``gps_sigma``, ``gps_vertical_sigma``;
    a barometer with ``baro_rate`` > 0 [Hz] (none by default, as in the paper's suite):
    ``baro_sigma``, ``baro_offset`` (its zero below the start), ``baro_drift_rate`` [m/s],
    ``baro_bias_random_walk`` [m/√s], ``baro_ground_effect`` (how low it reads at the ground
    in the downwash), ``baro_ground_effect_height`` (where that ends) and
    ``ground_clearance`` (the start's height above the ground);
    ``trajectory`` ("lively", the default; or accelerated flight: "turn_30", "turn_45",
    "accelerate_decelerate", "pull_up", "climb_out"; "manoeuvring", attitude swung at up to
    75°/s; "hover", a hover holding its spot), ``inclinometer_model`` ("gravity", the
    paper's ideal sensor; "specific_force", a physical one, level in a coordinated turn) and
    ``inclinometer_lag`` [s] (the native ``SyntheticScenario``'s fields; unknown ones are an
    error that lists them)."""
    return SyntheticRecording(**_native.synthetic_recording(seed, **overrides))


def synthetic_attitude(seed: int = 0, **overrides: Any) -> SyntheticRecording:
    """Alias of :func:`synthetic_recording` (the attitude streams are in ``.sensors``)."""
    return synthetic_recording(seed, **overrides)


#: The Earth's field the synthetic magnetometer measures [gauss, NED]: 63° dip, declination 0.
SYNTHETIC_FIELD_NED = (0.21, 0.0, 0.43)


def synthetic_flight_log(
    rec: SyntheticRecording,
    imu_rate: float | None = None,
    source: str = "synthetic",
    origin: tuple[float, float, float] | None = None,
) -> FlightLog:
    """``rec`` as a real log's reader would give it: IMU (gyro, specific force) and a
    magnetometer measuring :data:`SYNTHETIC_FIELD_NED` at the IMU's samples, GPS positions,
    and the truth as the reference beside them, with a declination of 0 in its parameters
    (ArduPilot's ``COMPASS_DEC``, no automatic lookup). ``imu_rate`` [Hz], below the
    recording's own, keeps one IMU sample per period of that rate — what a log that records
    the IMU at that rate holds (a sample, not an average over the period)."""
    from helistate import rotations
    from helistate.io.flightlog import Reference

    keep = slice(None)
    if imu_rate is not None:
        step = float(np.median(np.diff(rec.gyro_t)))
        stride = max(1, round(1.0 / (imu_rate * step)))
        keep = slice(None, None, stride)
    t, q = rec.gyro_t[keep], rec.truth_quaternion[keep]
    field = np.broadcast_to(np.asarray(SYNTHETIC_FIELD_NED), (len(t), 3))
    mag = rotations.rotate(rotations.conjugate(q), field)
    first_fix = rec.gps[0] if len(rec.gps) else np.zeros(3)
    return FlightLog(
        source=source,
        imu_t=t,
        gyro=rec.gyro[keep],
        accel=rec.accel[keep],
        mag_t=t,
        mag=mag,
        gps_t=rec.gps_t,
        gps=rec.gps - first_fix,
        gps_velocity=None,
        autopilot=None,
        truth=Reference(
            rec.gyro_t,
            rec.truth_quaternion,
            rec.gyro_t,
            rec.truth_position - first_fix,
            name="synthetic",
        ),
        firmware="ardupilot",
        parameters={"COMPASS_DEC": 0.0, "COMPASS_AUTODEC": 0.0},
        origin=origin,
    )
