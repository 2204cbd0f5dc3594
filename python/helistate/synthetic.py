"""Synthetic recordings with exact analytic truth, generated in Rust."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from helistate import _native
from helistate._arrays import FloatArray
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
    ``trajectory`` ("lively", the default; or accelerated flight: "turn_30", "turn_45",
    "accelerate_decelerate", "pull_up", "climb_out"), ``inclinometer_model`` ("gravity", the
    paper's ideal sensor; "specific_force", a physical one, level in a coordinated turn) and
    ``inclinometer_lag`` [s] (the native ``SyntheticScenario``'s fields; unknown ones are an
    error that lists them)."""
    return SyntheticRecording(**_native.synthetic_recording(seed, **overrides))


def synthetic_attitude(seed: int = 0, **overrides: Any) -> SyntheticRecording:
    """Alias of :func:`synthetic_recording` (the attitude streams are in ``.sensors``)."""
    return synthetic_recording(seed, **overrides)
