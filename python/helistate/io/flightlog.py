"""A real recording as read from a log: raw sensors in docs/DESIGN.md §3 frames and units, plus the
autopilot's own estimate (and ground truth, for simulator logs) to compare against."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from helistate._arrays import FloatArray


@dataclass(frozen=True)
class Instances:
    """Which sensor of each kind to read (0 is the first), ``None`` for the one the
    autopilot itself used where the log says so, else the first. ``topics`` names a ROS
    bag's topic of a kind ("imu", "gps", "mag", "reference") outright."""

    imu: int | None = None
    gps: int | None = None
    mag: int | None = None
    topics: dict[str, str] | None = None


@dataclass(frozen=True)
class Reference:
    """Another estimator's (or the simulator's) attitude and position."""

    attitude_t: FloatArray
    quaternion: FloatArray  # [x, y, z, w], body → NED
    position_t: FloatArray | None = None
    position: FloatArray | None = None  # NED [m], about that estimator's own origin
    #: Which estimator (or simulator) and which of its records, in words, for the report.
    name: str = ""


@dataclass(frozen=True)
class Barometer:
    """The static pressure [Pa] as logged, with the height [m] the autopilot computed from it
    and the sensor's temperature [°C] where the log has them; ``source`` names the record."""

    t: FloatArray
    pressure: FloatArray
    altitude: FloatArray | None
    temperature: FloatArray | None
    source: str


@dataclass(frozen=True)
class LoggedVibration:
    """The autopilot's own vibration and clipping record, as it logged it.

    ``metric`` is ArduPilot's ``VIBE`` (``VibeX``, ``VibeY``, ``VibeZ``: the standard deviation
    of the high-passed specific force, m/s², 3 columns) or PX4's ``vehicle_imu_status``
    ``accel_vibration_metric`` (m/s², 1 column); ``clips`` the accelerometer clip count the
    autopilot has accumulated by each sample, all axes together."""

    t: FloatArray
    metric: FloatArray
    clips: FloatArray
    source: str


@dataclass(frozen=True)
class FlightLog:
    """Sensors of one log. IMU in body FRD (gyro rad/s, specific force m/s²); magnetometer in
    body FRD, any unit (only its direction is used); GPS as NED about the first fix.
    ``firmware`` names the firmware family ("px4", "ardupilot", or "ros" for a ROS bag) and
    ``parameters`` holds the autopilot's parameters as logged (e.g. ``EKF2_GPS_DELAY``),
    empty if none were.
    ``origin`` is the first fix as (latitude [deg], longitude [deg], altitude [m]) and
    ``utc`` its UTC time as UNIX seconds, where the log has them (the magnetic model needs
    both)."""

    source: str
    imu_t: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag_t: FloatArray
    mag: FloatArray
    gps_t: FloatArray
    gps: FloatArray
    gps_velocity: FloatArray | None
    autopilot: Reference | None
    truth: Reference | None = None
    firmware: str = "px4"
    parameters: dict[str, float] = field(default_factory=dict)
    origin: tuple[float, float, float] | None = None
    utc: float | None = None
    #: What the reader had to repair or skip, one sentence each (e.g. corrupt bytes).
    warnings: tuple[str, ...] = ()
    #: Per IMU sample and body axis, whether the accelerometer clipped (PX4
    #: ``sensor_combined.accelerometer_clipping``); ``None`` where the log does not say.
    accel_clipped: NDArray[np.bool_] | None = None
    #: The autopilot's vibration metric and clip counter, where it logged them.
    vibration: LoggedVibration | None = None
    #: The barometer, where the log has one.
    baro: Barometer | None = None
    #: Whether the IMU rows are integrals over each logging period (delta angles and
    #: velocities covering it, :func:`covers_periods`) rather than one sample per period.
    imu_integrated: bool = False
    #: Which sensor instance of each kind ("imu", "gps", "mag") was read and why, in words,
    #: where the log holds several.
    sensors: dict[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Length of the IMU record [s]."""
        return float(self.imu_t[-1] - self.imu_t[0]) if len(self.imu_t) else 0.0


def sorted_by_time(t: FloatArray, *arrays: FloatArray) -> tuple[FloatArray, ...]:
    """Stable sort by time and drop exact duplicate timestamps (logs repeat samples)."""
    if len(t) < 2 or bool(np.all(t[1:] > t[:-1])):
        return (t, *arrays)  # the usual case: already in order, nothing to copy
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.flatnonzero(np.concatenate([[True], np.diff(t) > 0]))
    rows = order[keep]
    return (t[keep], *(a[rows] for a in arrays))


def covers_periods(t: FloatArray, dt: FloatArray) -> bool:
    """Whether integrated IMU records stamped ``t`` [s], each over ``dt`` [s], cover their
    logging periods (the median integral at least 90 % of the median period): then they keep
    the motion between records. Delta records subsampled for the log (PX4's ``vehicle_imu``
    at the default logging rate) do not."""
    if len(t) < 2 or len(dt) == 0:
        return False
    return bool(np.median(dt) >= 0.9 * np.median(np.diff(t)))
