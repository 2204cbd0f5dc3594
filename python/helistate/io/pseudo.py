"""Pseudo-measurements: the paper's inclinometers and compass derived from a real IMU and
magnetometer.

* Roll and pitch from the gravity direction: averaged over a window, the specific force of a
  vehicle that is not accelerating is ``f = Rᵀ(−g) = g [sin θ, −sin φ cos θ, −cos φ cos θ]``,
  so ``φ = atan2(−f_y, −f_z)`` and ``θ = atan2(f_x, √(f_y² + f_z²))``. Windows whose mean
  specific force departs from g by more than ``accel_gate`` (manoeuvres, vibration bursts) give
  no sample, and so does a window holding a sample the log flags as clipped (its mean is not
  the force, whatever its norm).
* Heading from the magnetometer, tilt-compensated with the same window's roll and pitch:
  ``m_level = R_y(θ) R_x(φ) m_body``, ``ψ = atan2(−m_level,y, m_level,x) + declination``,
  the declination given, else the one the log's autopilot used (:mod:`helistate.io.magnetic`),
  from the magnetometer calibrated against the log's own data where that fit is good
  (:mod:`helistate.io.magcal`).
Averaging over a window (default 0.1 s, i.e. 10 Hz, the paper's rate) also filters vibration.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from helistate import _native, rotations
from helistate._arrays import FloatArray
from helistate.io.baro import baro_height
from helistate.io.flightlog import FlightLog
from helistate.io.magcal import fit_calibration
from helistate.io.magnetic import (
    DIP_TOLERANCE_DEG,
    dip_deg,
    log_declination,
    log_year,
    model_field,
)
from helistate.rotations import wrap
from helistate.sensorlog import SensorLog

G = _native.STANDARD_GRAVITY


@dataclass(frozen=True)
class PseudoConfig:
    """How inclinometer and compass samples are derived from IMU and magnetometer."""

    rate_hz: float = 10.0
    accel_gate: float = 0.5  # m/s² allowed between |mean specific force| and g
    #: Magnetic declination [deg, east positive]; ``None``: the log's own
    #: (:func:`helistate.io.magnetic.log_declination`).
    declination_deg: float | None = None
    use_gps_velocity: bool = False
    #: Fuse the log's barometer (its static pressure as ISA height, :mod:`helistate.io.baro`).
    use_baro: bool = True
    #: Fit hard and soft iron to the log's magnetometer and use it where the fit is good
    #: (:func:`helistate.io.magcal.fit_calibration`).
    calibrate_magnetometer: bool = True
    #: Keep every unclipped window, whatever its force's norm: for an estimator that takes
    #: the readings as specific force (``inclinometer_model = "specific_force"``), which
    #: compensates them or applies ``accel_gate``'s rule itself.
    all_windows: bool = False

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and np.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz: value {self.rate_hz} is out of range (allowed: > 0)")
        if not (self.accel_gate > 0 and np.isfinite(self.accel_gate)):
            raise ValueError(f"accel_gate: value {self.accel_gate} is out of range (allowed: > 0)")
        if self.declination_deg is not None and not np.isfinite(self.declination_deg):
            raise ValueError(f"declination_deg: value {self.declination_deg} is not finite")


#: How far [windows] before a window's edge a stamp counts as on it: far above a double's
#: rounding of a stamp (1e-16 of it), far below a logger's clock resolution (1 µs is 1e-5 of
#: a 10 Hz window).
EDGE_TOLERANCE = 1e-9


def _window_means(
    t: FloatArray, x: FloatArray, t0: float, rate: float
) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """Per-window index (of each window present), mean time and mean values. A stamp on a
    window's edge belongs to the later window however its last bit was rounded (a log's
    microsecond stamps read back as 0.09999999999999999 or 0.1): the edge is moved
    :data:`EDGE_TOLERANCE` of a window earlier."""
    idx = np.floor((t - t0) * rate + EDGE_TOLERANCE).astype(np.int64)
    present, inverse, counts = np.unique(idx, return_inverse=True, return_counts=True)
    mean_t = np.bincount(inverse, weights=t) / counts
    mean_x = np.column_stack(
        [np.bincount(inverse, weights=x[:, i]) / counts for i in range(x.shape[1])]
    )
    return present, mean_t, mean_x


def tilt_from_specific_force(f: FloatArray) -> FloatArray:
    """``[roll, pitch]`` of the gravity direction in mean specific force ``f`` (rows)."""
    roll = np.arctan2(-f[:, 1], -f[:, 2])
    pitch = np.arctan2(f[:, 0], np.hypot(f[:, 1], f[:, 2]))
    out: FloatArray = np.column_stack([roll, pitch])
    return out


def heading_from_magnetometer(m: FloatArray, tilt: FloatArray, declination: float) -> FloatArray:
    """Tilt-compensated heading [rad] of body magnetometer rows ``m``."""
    sr, cr = np.sin(tilt[:, 0]), np.cos(tilt[:, 0])
    sp, cp = np.sin(tilt[:, 1]), np.cos(tilt[:, 1])
    # m_level = Ry(θ) Rx(φ) m
    my = cr * m[:, 1] - sr * m[:, 2]
    mz = sr * m[:, 1] + cr * m[:, 2]
    mx = cp * m[:, 0] + sp * mz
    return wrap(np.arctan2(-my, mx) + declination)


def tilt_at(attitude: tuple[FloatArray, FloatArray], t: FloatArray) -> FloatArray:
    """``[roll, pitch]`` [rad] of an attitude track ``(t, quaternions [x, y, z, w])`` at
    times ``t`` (linear in the unwrapped angles; held beyond its ends)."""
    ta, q = attitude
    e = rotations.to_euler(q)
    roll = np.interp(t, ta, np.unwrap(e[:, 0]))
    pitch = np.interp(t, ta, e[:, 1])
    out: FloatArray = np.column_stack([wrap(roll), pitch])
    return out


def specific_force_at_rest(tilt: FloatArray) -> FloatArray:
    """The unit specific force ``[sin θ, −sin φ cos θ, −cos φ cos θ]`` a vehicle at rest at
    roll and pitch ``tilt`` (rows) senses: what :func:`dip_deg` takes as the way up."""
    sr, cr = np.sin(tilt[:, 0]), np.cos(tilt[:, 0])
    sp, cp = np.sin(tilt[:, 1]), np.cos(tilt[:, 1])
    out: FloatArray = np.column_stack([sp, -sr * cp, -cr * cp])
    return out


def pseudo_measurements(log: FlightLog, config: PseudoConfig | None = None) -> SensorLog:
    """A :class:`SensorLog` with the log's IMU and GPS, and inclinometer and compass samples
    derived as the module docstring says."""
    return pseudo_measurements_reported(log, config)[0]


def pseudo_measurements_reported(
    log: FlightLog,
    config: PseudoConfig | None = None,
    attitude: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[SensorLog, dict[str, int]]:
    """:func:`pseudo_measurements` and how many compass windows it dropped as disturbed (and
    inclinometer windows as clipped). With ``attitude`` (an estimate's ``(t, quaternions)``),
    the compass's tilt compensation and dip check take its roll and pitch rather than the
    window's specific force, which in a turn or an acceleration is not the vertical.

    Where the log has a fix and its magnetometer's dip agrees with the magnetic model's
    inclination overall (within ``DIP_TOLERANCE_DEG``), a window whose dip departs from the
    model's by more than that is a magnetometer seeing more than the Earth's field there
    (motors, currents, iron nearby): it gives no compass sample and is counted. A log whose dip
    disagrees overall keeps its windows (dropping them all would leave no heading); the
    field check warns about it instead."""
    c = config or PseudoConfig()
    if c.calibrate_magnetometer and len(log.mag):
        log = dataclasses.replace(log, mag=fit_calibration(log.mag).apply(log.mag))
    declination = c.declination_deg
    if declination is None:
        declination = log_declination(log).degrees
    if len(log.imu_t) == 0:
        raise ValueError(f"{log.source}: no IMU samples")
    t0 = float(log.imu_t[0])
    win, wt, f = _window_means(log.imu_t, log.accel, t0, c.rate_hz)
    ok = np.abs(np.linalg.norm(f, axis=1) - G) < c.accel_gate
    if c.all_windows:
        ok = np.isfinite(f).all(axis=1)
    # A window with a clipped sample: its mean force is not the force, whatever its norm.
    clipped_windows = 0
    if log.accel_clipped is not None and log.accel_clipped.any():
        hit = np.floor((log.imu_t[log.accel_clipped.any(axis=1)] - t0) * c.rate_hz)
        bad = np.isin(win, hit.astype(np.int64))
        clipped_windows = int(np.sum(bad & ok))
        ok &= ~bad
    tilt = tilt_from_specific_force(f)
    incl_t, incl = wt[ok], tilt[ok]
    compass_t, compass = np.zeros(0), np.zeros(0)
    dropped = 0
    if len(log.mag_t):
        mwin, mt, m = _window_means(log.mag_t, log.mag, t0, c.rate_hz)
        if attitude is None:
            # The tilt of each window's specific force: only where it passed for gravity.
            _, ia, im = np.intersect1d(win[ok], mwin, return_indices=True)
            level, up, at = incl[ia], f[ok][ia], np.maximum(incl_t[ia], mt[im])
        else:
            # The estimate's tilt at every magnetometer window.
            im = np.arange(len(mwin))
            level = tilt_at(attitude, mt)
            up, at = specific_force_at_rest(level), mt
        if len(im):
            keep = np.ones(len(im), dtype=bool)
            if log.origin is not None:
                year = log_year(log)[0]
                inclination = model_field(*log.origin, year).inclination_deg
                off = np.abs(dip_deg(m[im], up) - inclination)
                if np.median(off) <= DIP_TOLERANCE_DEG:
                    keep = off <= DIP_TOLERANCE_DEG
                    dropped = int(np.sum(~keep))
            im, level, at = im[keep], level[keep], at[keep]
            yaw = heading_from_magnetometer(m[im], level, np.radians(declination))
            compass_t, compass = at, yaw
            order = np.argsort(compass_t, kind="stable")
            compass_t, compass = compass_t[order], compass[order]
    gps_vel = None
    if c.use_gps_velocity and log.gps_velocity is not None:
        gps_vel = (log.gps_t, log.gps_velocity)
    baro = baro_height(log.baro) if c.use_baro else None
    sensors = SensorLog(
        baro=baro,
        gyro=(log.imu_t, log.gyro),
        accel=(log.imu_t, log.accel),
        accel_clipped=log.accel_clipped,
        inclinometer=(incl_t, incl),
        compass=(compass_t, compass),
        gps=(log.gps_t, log.gps) if len(log.gps_t) else None,
        gps_velocity=gps_vel,
    )
    return sensors, {
        "compass_windows_dropped": dropped,
        "compass_windows": len(compass_t),
        "inclinometer_windows_clipped": clipped_windows,
    }
