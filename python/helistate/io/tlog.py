"""MAVLink telemetry logs (``.tlog``, what a ground station such as Mission Planner or
QGroundControl records) into a :class:`FlightLog`, through pymavlink.

A tlog is the telemetry stream as received: every MAVLink packet behind the 8-byte time of its
arrival [µs]. What it holds depends on the stream rates the ground station asked for — often
the IMU at 2–50 Hz, which the replay's rate check (:mod:`helistate.io.imu_rate`) then judges.

* IMU: ``HIGHRES_IMU`` (SI units: m/s², rad/s, gauss; its ``id`` the instance), else
  ``SCALED_IMU``/``SCALED_IMU2``/``SCALED_IMU3`` (mG, mrad/s, mgauss), else ``RAW_IMU``
  (ArduPilot fills it in the same units as ``SCALED_IMU``), each with its magnetometer;
* GPS: ``GPS_RAW_INT`` (instance 0) or ``GPS2_RAW`` (1), 3-D fixes;
* the autopilot's estimate: ``ATTITUDE_QUATERNION``, else ``ATTITUDE``, with
  ``GLOBAL_POSITION_INT`` as its position;
* the barometer: ``SCALED_PRESSURE``, else ``HIGHRES_IMU``'s pressure fields;
* parameters from ``PARAM_VALUE`` (where the ground station fetched them), UTC from
  ``SYSTEM_TIME``, the firmware from ``HEARTBEAT``.

Times are the autopilot's boot clock (``time_boot_ms``, or ``time_usec`` where it is boot
time); a message stamped otherwise (``GPS_RAW_INT``'s ``time_usec`` is UTC on ArduPilot) gets
its arrival time shifted onto the boot clock by the median offset between the two clocks
over the messages that carry both, which leaves the link's latency jitter (tens of ms) in it.
"""

from __future__ import annotations

import math
import os
from collections import Counter, defaultdict
from typing import Any

import numpy as np

from helistate._arrays import FloatArray
from helistate.io._pymavlink import close as close_connection
from helistate.io.flightlog import Barometer, FlightLog, Instances, Reference, sorted_by_time
from helistate.io.geodesy import geodetic_to_ned

#: MAV_AUTOPILOT values of the firmware families the other readers know.
_FIRMWARE = {3: "ardupilot", 12: "px4"}
_G = 9.80665

_IMU_MESSAGES = ("HIGHRES_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "RAW_IMU")
_WANTED = frozenset(
    {
        *_IMU_MESSAGES,
        *("GPS_RAW_INT", "GPS2_RAW", "ATTITUDE", "ATTITUDE_QUATERNION"),
        *("GLOBAL_POSITION_INT", "PARAM_VALUE", "SYSTEM_TIME", "HEARTBEAT", "SCALED_PRESSURE"),
    }
)


class TlogError(ValueError):
    """A telemetry log without what a replay needs (the message is the reason)."""


def _boot_time(msg: Any) -> float | None:
    """The message's stamp on the autopilot's boot clock [s], where it has one."""
    if hasattr(msg, "time_boot_ms"):
        return float(msg.time_boot_ms) * 1e-3
    return None


def read_tlog(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads a MAVLink telemetry log as the module docstring says."""
    from pymavlink import mavutil

    try:
        m = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    except Exception as e:
        raise TlogError(f"cannot open as a tlog ({type(e).__name__}: {e})") from None
    by_system: dict[int, list[Any]] = defaultdict(list)
    try:
        while (msg := m.recv_match()) is not None:
            kind = msg.get_type()
            if kind in _WANTED:
                by_system[msg.get_srcSystem()].append(msg)
    except Exception as e:
        raise TlogError(f"corrupt tlog ({type(e).__name__}: {e})") from None
    finally:
        close_connection(m)
    # The autopilot is the system that sends the IMU (a tlog also holds the ground station's
    # own heartbeats, and a companion computer's).
    imu_systems = Counter(
        {s: sum(x.get_type() in _IMU_MESSAGES for x in msgs) for s, msgs in by_system.items()}
    )
    if not imu_systems or imu_systems.most_common(1)[0][1] == 0:
        seen = sorted({x.get_type() for msgs in by_system.values() for x in msgs})
        raise TlogError(f"needs an IMU stream ({', '.join(_IMU_MESSAGES)}); found {seen}")
    system = imu_systems.most_common(1)[0][0]
    return _flight_log(str(path), by_system[system], sensors or Instances())


def _offset(messages: list[Any]) -> float:
    """Boot clock minus arrival clock [s]: the median over messages with both."""
    pairs = [
        b - float(x._timestamp) for x in messages if (b := _boot_time(x)) is not None and b > 0
    ]
    return float(np.median(pairs)) if pairs else 0.0


def _imu(messages: list[Any], n: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, str]:
    """Time, gyro [rad/s], specific force [m/s²] and field [gauss] of IMU ``n``."""
    hires = [x for x in messages if x.get_type() == "HIGHRES_IMU" and getattr(x, "id", 0) == n]
    if hires:
        rows = np.array(
            [
                (
                    x.time_usec * 1e-6,
                    *(x.xgyro, x.ygyro, x.zgyro),
                    *(x.xacc, x.yacc, x.zacc),
                    *(x.xmag, x.ymag, x.zmag),
                )
                for x in hires
            ],
            dtype=np.float64,
        )
        return rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], "HIGHRES_IMU"
    names = ["SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3"]
    kind = names[n] if n < len(names) else "none"
    scaled = [x for x in messages if x.get_type() == kind]
    if not scaled and n == 0:
        kind, scaled = "RAW_IMU", [x for x in messages if x.get_type() == "RAW_IMU"]
    if not scaled:
        have = sorted({x.get_type() for x in messages if x.get_type() in _IMU_MESSAGES})
        raise TlogError(f"IMU instance {n}: not in the log (IMU messages logged: {have})")

    def stamp(x: Any) -> float:
        b = _boot_time(x)
        return b if b is not None else float(x.time_usec) * 1e-6

    rows = np.array(
        [
            (
                stamp(x),
                *(x.xgyro, x.ygyro, x.zgyro),
                *(x.xacc, x.yacc, x.zacc),
                *(x.xmag, x.ymag, x.zmag),
            )
            for x in scaled
        ],
        dtype=np.float64,
    )
    # mrad/s, mG, mgauss.
    return rows[:, 0], rows[:, 1:4] * 1e-3, rows[:, 4:7] * 1e-3 * _G, rows[:, 7:10] * 1e-3, kind


def _gps(
    messages: list[Any], n: int, offset: float, boot_range: tuple[float, float]
) -> tuple[FloatArray, FloatArray, tuple[float, float, float] | None]:
    kind = "GPS_RAW_INT" if n == 0 else "GPS2_RAW" if n == 1 else None
    if n > 0 and not any(x.get_type() == kind for x in messages):
        have = [
            i
            for i, k in enumerate(("GPS_RAW_INT", "GPS2_RAW"))
            if any(x.get_type() == k for x in messages)
        ]
        raise TlogError(f"GPS instance {n}: not in the log (instances logged: {have})")
    fixes = [x for x in messages if x.get_type() == kind and x.fix_type >= 3]
    if not fixes:
        return np.zeros(0), np.zeros((0, 3)), None
    stamps = np.array([x.time_usec * 1e-6 for x in fixes])
    lo, hi = boot_range
    if not (np.all(stamps >= lo - 10.0) and np.all(stamps <= hi + 10.0)):
        # Not the boot clock (UTC on ArduPilot): the arrival time on the boot clock.
        stamps = np.array([float(x._timestamp) + offset for x in fixes])
    lat = np.array([x.lat * 1e-7 for x in fixes])
    lon = np.array([x.lon * 1e-7 for x in fixes])
    alt = np.array([x.alt * 1e-3 for x in fixes])
    origin = (float(lat[0]), float(lon[0]), float(alt[0]))
    t, ned = sorted_by_time(stamps, geodetic_to_ned(lat, lon, alt, origin))
    return t, ned, origin


def _reference(messages: list[Any], origin: tuple[float, float, float] | None) -> Reference | None:
    quats = [x for x in messages if x.get_type() == "ATTITUDE_QUATERNION"]
    if quats:
        t = np.array([x.time_boot_ms * 1e-3 for x in quats])
        q = np.array([(x.q2, x.q3, x.q4, x.q1) for x in quats], dtype=np.float64)
        name = "the autopilot's ATTITUDE_QUATERNION (telemetry)"
    else:
        att = [x for x in messages if x.get_type() == "ATTITUDE"]
        if not att:
            return None
        from helistate.rotations import from_euler

        t = np.array([x.time_boot_ms * 1e-3 for x in att])
        q = from_euler(np.array([(x.roll, x.pitch, x.yaw) for x in att], dtype=np.float64))
        name = "the autopilot's ATTITUDE (telemetry)"
    at, q = sorted_by_time(t, q)
    pos = [x for x in messages if x.get_type() == "GLOBAL_POSITION_INT"]
    if origin is None or not pos:
        return Reference(at, q, name=name)
    pt = np.array([x.time_boot_ms * 1e-3 for x in pos])
    ned = geodetic_to_ned(
        np.array([x.lat * 1e-7 for x in pos]),
        np.array([x.lon * 1e-7 for x in pos]),
        np.array([x.alt * 1e-3 for x in pos]),
        origin,
    )
    pt, ned = sorted_by_time(pt, ned)
    return Reference(at, q, pt, ned, name=f"{name}; position GLOBAL_POSITION_INT")


def _barometer(messages: list[Any]) -> Barometer | None:
    """``SCALED_PRESSURE`` (hPa, c°C), else ``HIGHRES_IMU``'s pressure fields (hPa, m, °C)."""
    scaled = [x for x in messages if x.get_type() == "SCALED_PRESSURE"]
    if scaled:
        rows = np.array(
            [
                (x.time_boot_ms * 1e-3, x.press_abs * 100.0, np.nan, x.temperature * 0.01)
                for x in scaled
            ]
        )
        source = "SCALED_PRESSURE"
    else:
        hires = [x for x in messages if x.get_type() == "HIGHRES_IMU" and x.fields_updated & 0x200]
        if not hires:
            return None
        rows = np.array(
            [
                (x.time_usec * 1e-6, x.abs_pressure * 100.0, x.pressure_alt, x.temperature)
                for x in hires
            ]
        )
        source = "HIGHRES_IMU"
    t, v = sorted_by_time(rows[:, 0], rows[:, 1:])
    return Barometer(t, v[:, 0], v[:, 1], v[:, 2], f"MAVLink {source}")


def _flight_log(path: str, messages: list[Any], choose: Instances) -> FlightLog:
    imu_n = choose.imu or 0
    why = "chosen" if choose.imu is not None else "the first"
    t, gyro, accel, mag, imu_kind = _imu(messages, imu_n)
    t, gyro, accel, mag = sorted_by_time(t, gyro, accel, mag)
    offset = _offset(messages)
    gps_t, gps, origin = _gps(messages, choose.gps or 0, offset, (float(t[0]), float(t[-1])))
    params = {
        str(x.param_id): float(x.param_value)
        for x in messages
        if x.get_type() == "PARAM_VALUE" and math.isfinite(x.param_value)
    }
    beats = [x.autopilot for x in messages if x.get_type() == "HEARTBEAT"]
    firmware = _FIRMWARE.get(Counter(beats).most_common(1)[0][0], "px4") if beats else "px4"
    utc = None
    for x in messages:
        if x.get_type() == "SYSTEM_TIME" and x.time_unix_usec > 0:
            utc = x.time_unix_usec * 1e-6 - x.time_boot_ms * 1e-3 + float(t[0])
            break
    return FlightLog(
        source=path,
        imu_t=t,
        gyro=gyro,
        accel=accel,
        mag_t=t,
        mag=mag,
        gps_t=gps_t,
        gps=gps,
        gps_velocity=None,
        autopilot=_reference(messages, origin),
        firmware=firmware,
        parameters=params,
        origin=origin,
        utc=utc,
        baro=_barometer(messages),
        sensors={"imu": f"{imu_kind}, instance {imu_n} ({why}; its magnetometer too)"},
    )
