"""Synthetic recordings with exact analytic truth, generated in Rust."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from helistate import _native
from helistate._arrays import FloatArray


@dataclass(frozen=True)
class SyntheticAttitude:
    """A synthetic gyro/inclinometer/compass recording and its truth (SI units)."""

    gyro_t: FloatArray
    gyro: FloatArray
    inclinometer_t: FloatArray
    inclinometer: FloatArray
    compass_t: FloatArray
    compass: FloatArray
    truth_quaternion: FloatArray
    truth_gyro_bias: FloatArray

    @property
    def sensors(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Streams as ``(t, values)`` pairs, the form :func:`estimate_attitude` takes."""
        return {
            "gyro": (self.gyro_t, self.gyro),
            "inclinometer": (self.inclinometer_t, self.inclinometer),
            "compass": (self.compass_t, self.compass),
        }


def synthetic_attitude(seed: int = 0, **overrides: Any) -> SyntheticAttitude:
    """The seed's sensors (gyro 100 Hz, inclinometers and compass 10 Hz) along a 120 s
    manoeuvre with roll ±30°, pitch ±20°, yaw ±90°. Keyword overrides (SI): ``duration``,
    ``gyro_rate``, ``inclinometer_rate``, ``compass_rate``, ``rate_noise_density``,
    ``rate_random_walk_density``, ``inclinometer_sigma``, ``compass_sigma``,
    ``initial_bias`` (3 values), ``initial_bias_sigma``."""
    d = _native.synthetic_attitude(seed, **overrides)
    return SyntheticAttitude(**d)
