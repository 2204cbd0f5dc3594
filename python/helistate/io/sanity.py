"""What a reader does with what it read before anyone estimates from it: single bad samples
dropped and counted, and stamps that jump far away (a corrupt time base) cut off, each with
one warning in ``FlightLog.warnings`` — never a refused log for one sample, never a silent
1e13 s duration.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from helistate._arrays import FloatArray
from helistate.config import EstimatorConfig
from helistate.io.flightlog import FlightLog, Reference

#: A sample beyond these is a corrupt value, not a reading: the estimator's default sensor
#: ranges (``max_gyro_rate``, ``max_specific_force``), and a GPS fix 1000 km from the first.
_DEFAULTS = EstimatorConfig.paper()
MAX_GYRO_RATE = _DEFAULTS.max_gyro_rate
MAX_SPECIFIC_FORCE = _DEFAULTS.max_specific_force
MAX_GPS_DISTANCE = 1e6
#: A magnetometer reading over 100× the median field strength is corrupt (the unit varies by
#: firmware, so the bound is relative).
MAX_FIELD_RATIO = 100.0
#: IMU stamps further apart than this [s], and than 1000 median steps, split the log: a
#: corrupt time base (the flipped-bytes px4log stamps a group at 1e13 s) or a logger restart.
MIN_SPLIT_GAP = 10.0
#: A logged attitude quaternion whose norm is further than this from 1 is corrupt: logged
#: float32 quaternions keep it to 1.5e-7 on every log of ../shared/data; a flipped byte in
#: the flipped-bytes px4log left one at 0.99957, 2.2° from its neighbours.
MAX_QUATERNION_NORM_ERROR = 1e-5
#: Static pressures a barometer can read [Pa].
MIN_PRESSURE = 100.0
MAX_PRESSURE = 110_000.0


def _finite_rows(*arrays: FloatArray) -> NDArray[np.bool_]:
    ok = np.ones(len(arrays[0]), bool)
    for a in arrays:
        finite = np.isfinite(a)
        ok &= finite.all(axis=tuple(range(1, a.ndim))) if a.ndim > 1 else finite
    return ok


def _segment(t: FloatArray) -> tuple[int, int, float]:
    """``[start, stop)`` of the longest run of IMU stamps without a split gap, and the largest
    gap outside it."""
    if len(t) < 2:
        return 0, len(t), 0.0
    dt = np.diff(t)
    step = float(np.median(dt))
    limit = max(MIN_SPLIT_GAP, 1000.0 * step)
    cuts = np.flatnonzero(dt > limit) + 1
    edges = np.concatenate([[0], cuts, [len(t)]])
    lengths = np.diff(edges)
    k = int(np.argmax(lengths))
    largest = float(dt[cuts - 1].max()) if len(cuts) else 0.0
    return int(edges[k]), int(edges[k + 1]), largest


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def sanitise(log: FlightLog) -> FlightLog:
    """``log`` with corrupt samples dropped and the IMU's longest continuous segment kept,
    every repair stated in its warnings."""
    notes: list[str] = []
    name = log.source.rsplit("/", 1)[-1]

    # A NaN compares false and an infinity exceeds the limit: one test each.
    imu_ok = np.abs(log.gyro).max(axis=1, initial=0.0) <= MAX_GYRO_RATE
    imu_ok &= np.abs(log.accel).max(axis=1, initial=0.0) <= MAX_SPECIFIC_FORCE
    imu_ok &= np.isfinite(log.imu_t)
    imu_t, gyro, accel, clipped = log.imu_t, log.gyro, log.accel, log.accel_clipped
    if not imu_ok.all():
        notes.append(
            f"{name}: dropped {_count(int((~imu_ok).sum()), 'IMU sample')} that were not "
            f"finite or beyond the sensor range (gyro {MAX_GYRO_RATE:g} rad/s, accelerometer "
            f"{MAX_SPECIFIC_FORCE:g} m/s²)"
        )
        imu_t, gyro, accel = imu_t[imu_ok], gyro[imu_ok], accel[imu_ok]
        clipped = None if clipped is None else clipped[imu_ok]

    start, stop, gap = _segment(imu_t)
    if stop - start < len(imu_t):
        dropped = len(imu_t) - (stop - start)
        notes.append(
            f"{name}: the IMU stamps jump by up to {gap:.3g} s (a corrupt or restarted time "
            f"base); kept the longest continuous part, {imu_t[start]:.3f}–{imu_t[stop - 1]:.3f} "
            f"s, and dropped {_count(dropped, 'IMU sample')} outside it"
        )
        imu_t, gyro, accel = imu_t[start:stop], gyro[start:stop], accel[start:stop]
        clipped = None if clipped is None else clipped[start:stop]
    lo, hi = (imu_t[0] - 1.0, imu_t[-1] + 1.0) if len(imu_t) else (np.inf, -np.inf)

    def window(t: FloatArray) -> NDArray[np.bool_]:
        out: NDArray[np.bool_] = (t >= lo) & (t <= hi)
        return out

    strength = np.linalg.norm(log.mag, axis=1)
    mag_ok = np.isfinite(strength) & np.isfinite(log.mag_t)
    if mag_ok.any():
        median = float(np.median(strength[mag_ok]))
        mag_ok &= strength <= MAX_FIELD_RATIO * max(median, 1e-12)
    bad_mag = int((~mag_ok).sum())
    mag_ok &= window(log.mag_t)
    if bad_mag:
        notes.append(f"{name}: dropped {_count(bad_mag, 'magnetometer sample')} (corrupt)")

    gps_ok = np.isfinite(log.gps_t) & _finite_rows(log.gps)
    if log.gps_velocity is not None:
        gps_ok &= _finite_rows(log.gps_velocity)
    gps_ok &= (
        np.linalg.norm(np.where(np.isfinite(log.gps), log.gps, 0.0), axis=1) <= MAX_GPS_DISTANCE
    )
    bad_gps = int((~gps_ok).sum())
    gps_ok &= window(log.gps_t)
    if bad_gps:
        notes.append(
            f"{name}: dropped {_count(bad_gps, 'GPS fix')} (not finite or over "
            f"{MAX_GPS_DISTANCE / 1e3:g} km from the first)"
        )

    def reference(r: Reference | None, who: str) -> Reference | None:
        if r is None:
            return None
        # A corrupt quaternion is no rotation: its norm leaves 1.
        unit = np.abs(np.linalg.norm(r.quaternion, axis=1) - 1.0) < MAX_QUATERNION_NORM_ERROR
        bad = int((~unit).sum())
        if bad:
            notes.append(
                f"{name}: dropped {_count(bad, f'{who} attitude sample')} (not a rotation)"
            )
        a_ok = np.isfinite(r.attitude_t) & unit & window(r.attitude_t)
        if r.position_t is None or r.position is None:
            return dataclasses.replace(
                r, attitude_t=r.attitude_t[a_ok], quaternion=r.quaternion[a_ok]
            )
        p_ok = np.isfinite(r.position_t) & _finite_rows(r.position) & window(r.position_t)
        return dataclasses.replace(
            r,
            attitude_t=r.attitude_t[a_ok],
            quaternion=r.quaternion[a_ok],
            position_t=r.position_t[p_ok],
            position=r.position[p_ok],
        )

    autopilot, truth = reference(log.autopilot, "autopilot"), reference(log.truth, "truth")
    baro = log.baro
    if baro is not None:
        # A static pressure outside 1–1100 hPa is no reading (sea level is 1013 hPa; 1 hPa is
        # 48 km up).
        b_ok = np.isfinite(baro.t) & np.isfinite(baro.pressure)
        b_ok &= (baro.pressure >= MIN_PRESSURE) & (baro.pressure <= MAX_PRESSURE)
        if not b_ok.all():
            notes.append(
                f"{name}: dropped {_count(int((~b_ok).sum()), 'barometer sample')} (not finite "
                f"or outside {MIN_PRESSURE:g}–{MAX_PRESSURE:g} Pa)"
            )
        b_ok &= window(baro.t)
        if not b_ok.all():
            keep = b_ok
            baro = dataclasses.replace(
                baro,
                t=baro.t[keep],
                pressure=baro.pressure[keep],
                altitude=None if baro.altitude is None else baro.altitude[keep],
                temperature=None if baro.temperature is None else baro.temperature[keep],
            )
    if not notes and window(log.mag_t).all() and window(log.gps_t).all() and baro is log.baro:
        return log
    return dataclasses.replace(
        log,
        imu_t=imu_t,
        gyro=gyro,
        accel=accel,
        accel_clipped=clipped,
        mag_t=log.mag_t[mag_ok],
        mag=log.mag[mag_ok],
        gps_t=log.gps_t[gps_ok],
        gps=log.gps[gps_ok],
        gps_velocity=None if log.gps_velocity is None else log.gps_velocity[gps_ok],
        autopilot=autopilot,
        truth=truth,
        baro=baro,
        warnings=(*log.warnings, *notes),
    )


def dead_magnetometer(log: FlightLog) -> str | None:
    """Why the log's magnetometer cannot give a heading — every reading zero, or one value
    throughout while the vehicle turned (a sensor that is absent, unpowered or stuck) — in one
    sentence naming what to do, or ``None`` if it changes as a field would."""
    if len(log.mag) == 0:
        return None
    which = log.sensors.get("mag", "the magnetometer")
    if not np.any(log.mag):
        return f"{which} reads all zeros"
    if len(log.mag) > 1 and float(np.ptp(log.mag, axis=0).max()) == 0.0 and _turned(log):
        return f"{which} reads one value throughout ({log.mag[0].tolist()}) while the IMU turns"
    return None


#: A rate [rad/s] held over a second that a still magnetometer cannot have missed: 6° of turn.
TURN_RATE = 0.1


def _turned(log: FlightLog) -> bool:
    """Whether the vehicle turned: a 1 s mean of the gyro above :data:`TURN_RATE` on some
    axis (vibration averages out of such a mean; a turn does not)."""
    if len(log.imu_t) < 2:
        return False
    n = max(1, round(1.0 / float(np.median(np.diff(log.imu_t)))))
    if len(log.gyro) < n:
        return False
    c = np.cumsum(np.vstack([np.zeros((1, 3)), log.gyro]), axis=0)
    means = (c[n:] - c[:-n]) / n
    return bool(np.abs(means).max() > TURN_RATE)
