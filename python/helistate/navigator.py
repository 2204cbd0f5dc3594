"""Streaming, embedded-style use of both filters: one sample per call, in time order."""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from helistate import _native
from helistate._arrays import FloatArray, as_rows, as_triple
from helistate.config import EstimatorConfig


def _quat(field: str, q: ArrayLike) -> tuple[float, float, float, float]:
    import numpy as np

    a = np.asarray(q, dtype=np.float64).reshape(-1)
    if a.shape != (4,):
        raise ValueError(f"{field}: expected 4 values [x, y, z, w], got shape {np.shape(q)}")
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


class Navigator:
    """Both filters and dead reckoning, one sample per call, each stream in time order.

    Each aiding sample is fused at its time of validity (its stamp minus the sensor's delay
    in the configuration) once the fusion horizon, which trails the newest IMU sample by the
    largest delay, reaches it; ``update_*`` return the sample's index and ``events()`` tells
    what became of it (and of any reset). ``quaternion``, ``position`` and the rest are the
    current-time output at the newest IMU sample; the covariances describe the state at
    ``fusion_time``. Call ``flush()`` at the end of a recording."""

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig.paper()
        self._n = _native.Navigator(self.config.to_dict())

    def gyro(self, t: float, rate: ArrayLike) -> None:
        """Gyro sample [rad/s] at ``t`` [s]."""
        self._n.gyro(float(t), as_triple("gyro", rate))

    def accel(self, t: float, specific_force: ArrayLike) -> None:
        """Accelerometer sample (body specific force [m/s²]) at ``t``."""
        self._n.accel(float(t), as_triple("accel", specific_force))

    def update_inclinometers(self, t: float, roll: float, pitch: float) -> int:
        """Roll and pitch [rad] stamped ``t``; returns the sample's index in its stream."""
        return self._n.update_inclinometers(float(t), float(roll), float(pitch))

    def update_compass(self, t: float, yaw: float) -> int:
        """Heading [rad]; returns the sample's index."""
        return self._n.update_compass(float(t), float(yaw))

    def update_gps(self, t: float, ned: ArrayLike) -> int:
        """GPS position, NED [m]; returns the sample's index."""
        return self._n.update_gps(float(t), as_triple("gps", ned))

    def update_gps_velocity(self, t: float, velocity: ArrayLike) -> int:
        """GPS velocity, NED [m/s]; returns the sample's index."""
        return self._n.update_gps_velocity(float(t), as_triple("gps_velocity", velocity))

    def update_baro(self, t: float, height: float) -> int:
        """Barometric height [m] above the barometer's own zero; returns the sample's index."""
        return self._n.update_baro(float(t), float(height))

    def flush(self) -> None:
        """Fuses every sample still waiting for the horizon (the end of a recording)."""
        self._n.flush()

    def events(self) -> list[dict[str, Any]]:
        """What happened since the last call, oldest first: ``{"stream", "index", "t",
        "outcome", "nis"}`` per fused aiding sample (``outcome`` is "accepted", "rejected",
        "singular", "not_initialised", "reset", "too_old" or "not_used": a specific-force
        inclinometer reading the filter does not use by design), ``{"reset", "t"}`` per reset
        ("gps_rejected", "compass_rejected", "inclinometer_rejected", "tilt_inflated",
        "imu_gap", "following_attitude", "baro_rejected")."""
        return self._n.events()

    @property
    def fusion_time(self) -> float:
        """Time of the fusion horizon [s], which the covariances describe."""
        return self._n.fusion_time

    @property
    def health(self) -> dict[str, int]:
        """Forced releases (a buffer was full), lost events, resets and IMU gaps so far."""
        return self._n.health

    @property
    def quaternion(self) -> FloatArray | None:
        """Attitude ``[x, y, z, w]``."""
        return self._n.quaternion

    @property
    def euler(self) -> FloatArray | None:
        """``[roll, pitch, yaw]`` [rad]."""
        return self._n.euler

    @property
    def gyro_bias(self) -> FloatArray | None:
        """Gyro bias [rad/s]."""
        return self._n.gyro_bias

    @property
    def attitude_covariance(self) -> FloatArray:
        """6×6 covariance of ``[δθ, δb]``."""
        return self._n.attitude_covariance

    @property
    def position(self) -> FloatArray | None:
        """NED position [m]."""
        return self._n.position

    @property
    def velocity(self) -> FloatArray | None:
        """NED velocity [m/s]."""
        return self._n.velocity

    @property
    def accel_bias(self) -> FloatArray | None:
        """Accelerometer bias [m/s²] (zero without the bias state)."""
        return self._n.accel_bias

    @property
    def position_covariance(self) -> FloatArray:
        """Covariance of the error of ``[r, u, (b_a | c)]``: the filter's, with the vibration
        jitter added to the position and velocity blocks (``adaptive_accel_noise``)."""
        return self._n.position_covariance

    @property
    def vibration_jitter(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Measured vibration jitter: attitude [rad²] (body axes; zeros without
        ``adaptive_gyro_noise``), velocity [(m/s)²] and position [m²] (NED; zeros without
        ``adaptive_accel_noise``), 3×3 covariances."""
        return self._n.vibration_jitter

    @property
    def dead_reckoning_quaternion(self) -> FloatArray | None:
        """Gyro-only attitude."""
        return self._n.dead_reckoning_quaternion

    @property
    def dead_reckoning_position(self) -> FloatArray | None:
        """Position from accelerometers and dead-reckoning attitude, no GPS."""
        return self._n.dead_reckoning_position

    @property
    def counters(self) -> dict[str, dict[str, int]]:
        """Accepted / rejected / skipped / resets / too_old / late counts per aiding sensor
        (``late``: fused at the horizon, up to ``late_tolerance`` behind it)."""
        return self._n.counters


class PositionFilter:
    """The position/velocity filter alone, rotating accelerometer samples with an attitude you
    supply (e.g. from your own attitude estimator)."""

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig.paper()
        self._f = _native.PositionFilter(self.config.to_dict())

    def propagate(
        self,
        t: float,
        specific_force: ArrayLike,
        quaternion: ArrayLike,
        attitude_covariance: ArrayLike | None = None,
    ) -> None:
        """Accelerometer sample at ``t`` with the attitude ``[x, y, z, w]`` of that instant and,
        for the attitude coupling, its 3×3 local attitude-error covariance."""
        p = (
            None
            if attitude_covariance is None
            else as_rows("attitude_covariance", attitude_covariance, 3)
        )
        self._f.propagate(
            float(t), as_triple("accel", specific_force), _quat("quaternion", quaternion), p
        )

    def update_gps(self, t: float, ned: ArrayLike, quaternion: ArrayLike) -> str:
        """GPS position, NED [m]; returns the outcome."""
        return self._f.update_gps(float(t), as_triple("gps", ned), _quat("quaternion", quaternion))

    def update_gps_velocity(self, t: float, velocity: ArrayLike, quaternion: ArrayLike) -> str:
        """GPS velocity, NED [m/s]; returns the outcome."""
        return self._f.update_gps_velocity(
            float(t), as_triple("gps_velocity", velocity), _quat("quaternion", quaternion)
        )

    @property
    def initialised(self) -> bool:
        """Whether there is an estimate yet (after the first GPS fix)."""
        return self._f.initialised

    @property
    def position(self) -> FloatArray | None:
        """NED position [m]."""
        return self._f.position

    @property
    def velocity(self) -> FloatArray | None:
        """NED velocity [m/s]."""
        return self._f.velocity

    @property
    def covariance(self) -> FloatArray:
        """Error-state covariance, with the vibration jitter added to the position and
        velocity blocks (``adaptive_accel_noise``)."""
        return self._f.covariance

    @property
    def vibration_jitter(self) -> tuple[FloatArray, FloatArray]:
        """Measured vibration jitter of velocity [(m/s)²] and position [m²], NED 3×3
        covariances (zeros without ``adaptive_accel_noise``)."""
        return self._f.vibration_jitter

    @property
    def last_nis(self) -> float:
        """NIS of the latest update."""
        return self._f.last_nis

    @property
    def counters(self) -> dict[str, dict[str, int]]:
        """GPS counters."""
        return self._f.counters
