"""The attitude (gyro) filter from Python: a streaming class and a one-call batch run."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from helistate import _native
from helistate._arrays import FloatArray, as_rows, as_triple
from helistate.config import EstimatorConfig
from helistate.estimate import Estimate, estimate
from helistate.sensorlog import SensorLog


class AttitudeFilter:
    """Streaming error-state Kalman filter of attitude and gyro bias.

    Initialises itself from its first inclinometer and compass readings unless ``q0``
    (scalar-last ``[x, y, z, w]``, body → NED) is given; ``p0`` is then the 6×6 covariance of
    ``[δθ, δb]`` (default: the aiding sensors' variances and ``initial_bias_sigma``²).
    """

    def __init__(
        self,
        config: EstimatorConfig | None = None,
        *,
        q0: ArrayLike | None = None,
        p0: ArrayLike | None = None,
        t0: float = 0.0,
    ) -> None:
        self.config = config or EstimatorConfig.paper()
        q = None
        if q0 is not None:
            qa = np.asarray(q0, dtype=np.float64).reshape(-1)
            if qa.shape != (4,):
                raise ValueError(f"q0: expected 4 values [x, y, z, w], got shape {np.shape(q0)}")
            q = (float(qa[0]), float(qa[1]), float(qa[2]), float(qa[3]))
        p = None if p0 is None else as_rows("p0", p0, 6)
        self._f = _native.AttitudeFilter(self.config.to_dict(), q, p, float(t0))

    def propagate(self, t: float, gyro: ArrayLike) -> None:
        """Propagates with a gyro sample [rad/s] taken at time ``t`` [s]."""
        self._f.propagate(float(t), as_triple("gyro", gyro))

    def update_inclinometers(self, t: float, roll: float, pitch: float) -> str:
        """Roll and pitch [rad] at ``t``; returns "accepted", "rejected", "singular" or
        "not_initialised"."""
        return self._f.update_inclinometers(float(t), float(roll), float(pitch))

    def update_roll(self, t: float, roll: float) -> str:
        """Roll-only inclinometer reading [rad]."""
        return self._f.update_roll(float(t), float(roll))

    def update_pitch(self, t: float, pitch: float) -> str:
        """Pitch-only inclinometer reading [rad]."""
        return self._f.update_pitch(float(t), float(pitch))

    def update_compass(self, t: float, yaw: float) -> str:
        """Compass heading [rad] at ``t``."""
        return self._f.update_compass(float(t), float(yaw))

    @property
    def initialised(self) -> bool:
        """Whether there is an estimate yet."""
        return self._f.initialised

    @property
    def time(self) -> float | None:
        """Time of the estimate [s]."""
        return self._f.time

    @property
    def quaternion(self) -> FloatArray | None:
        """Estimated attitude ``[x, y, z, w]``, ``w >= 0``."""
        return self._f.quaternion

    @property
    def euler(self) -> FloatArray | None:
        """Estimated ``[roll, pitch, yaw]`` [rad] (3-2-1)."""
        return self._f.euler

    @property
    def gyro_bias(self) -> FloatArray | None:
        """Estimated gyro bias [rad/s]."""
        return self._f.gyro_bias

    @property
    def covariance(self) -> FloatArray:
        """6×6 covariance of ``[δθ, δb]`` (true minus estimate), with the vibration jitter
        added to the attitude block (``adaptive_gyro_noise``)."""
        return self._f.covariance

    @property
    def vibration_jitter(self) -> FloatArray:
        """Measured vibration jitter of the attitude [rad²], body axes, 3×3 (zeros without
        ``adaptive_gyro_noise``)."""
        return self._f.vibration_jitter

    @property
    def last_nis(self) -> float:
        """NIS of the most recent update (NaN if it was not computed)."""
        return self._f.last_nis

    @property
    def last_outcome(self) -> str:
        """Outcome of the most recent update."""
        return self._f.last_outcome

    @property
    def last_accepted(self) -> bool:
        """Whether the most recent update corrected the state."""
        return self._f.last_outcome == "accepted"

    @property
    def last_innovation(self) -> FloatArray:
        """Innovation of the most recent update."""
        return self._f.last_innovation

    @property
    def counters(self) -> dict[str, dict[str, int]]:
        """Accepted / rejected / skipped counts per aiding sensor."""
        return self._f.counters


def estimate_attitude(
    gyro: tuple[ArrayLike, ArrayLike],
    inclinometer: tuple[ArrayLike, ArrayLike],
    compass: tuple[ArrayLike, ArrayLike],
    config: EstimatorConfig | None = None,
    *,
    full_covariance: bool = False,
) -> Estimate:
    """The attitude filter and dead reckoning over gyro, inclinometer and compass streams, each
    ``(t, values)``: gyro ``(n,)``, ``(n, 3)`` [rad/s]; inclinometer ``(m,)``, ``(m, 2)`` roll
    and pitch [rad]; compass ``(k,)``, ``(k,)`` yaw [rad]. The result is an :class:`Estimate`
    without position; rows start at the first gyro sample after initialisation."""
    log = SensorLog(gyro=gyro, inclinometer=inclinometer, compass=compass)
    return estimate(log, config, full_covariance=full_covariance)
