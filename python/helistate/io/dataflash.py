"""ArduPilot DataFlash logs (``.bin``) of every generation into a :class:`FlightLog`.

Three things changed over ArduPilot's firmware generations, and a reader of the world's logs
has to follow each:

* **the time field**: ``TimeMS`` [ms] before 2015 (ArduCopter ≤ 3.2), ``TimeUS`` [µs] after.
  In the ``TimeMS`` era the ``GPS`` message's own ``TimeMS`` is the GPS time of week, another
  clock; its system time is the field ``T`` [ms];
* **sensor instances**: separate messages ``IMU``/``IMU2``/``IMU3``, ``MAG``/``MAG2``/``MAG3``,
  ``GPS``/``GPS2`` in old logs, one message with an instance field ``I`` in new ones;
* **the estimator**: the old EKF (``EKF1``), EKF2 (``NKF1``), EKF3 (``XKF1``, core field
  ``C``), or DCM alone (``ATT``, with ``AHR2`` the DCM beside an EKF). The reference is the
  estimator the autopilot flew with (``AHRS_EKF_TYPE``, or ``AHRS_EKF_USE`` in old logs)
  where the log holds it, else the best it holds, named in :attr:`Reference.name`.

The native reader (``helistate._native.read_dataflash_messages``) decodes the messages; it
frames and scales them exactly as pymavlink's ``DFReader``, the reference in the tests.

Where the log has integrated records (``IMT``: delta angles and velocities over each logging
period), the IMU is read from them: a period's mean rate is what the autopilot integrated,
where an ``IMU`` sample is one value per period. ArduPilot's body frame is FRD and its
navigation frame NED, as docs/DESIGN.md §3.
"""

from __future__ import annotations

import math
import os

import numpy as np

from helistate._arrays import FloatArray
from helistate.io._pymavlink import close as close_connection
from helistate.io.flightlog import (
    Barometer,
    FlightLog,
    Instances,
    LoggedVibration,
    Reference,
    covers_periods,
    sorted_by_time,
)
from helistate.io.geodesy import geodetic_to_ned

#: The messages a replay reads, by name (instances named apart in old logs included).
MESSAGES = frozenset(
    {
        *("IMU", "IMU2", "IMU3", "IMT", "MAG", "MAG2", "MAG3", "GPS", "GPS2"),
        *("ATT", "AHR2", "EKF1", "NKF1", "XKF1", "SIM", "VIBE", "BARO", "BAR2", "BAR3"),
    }
)

#: GPS time starts at 1980-01-06 00:00 UTC; GPS − UTC is 18 s since 2017 (IERS bulletin C),
#: which at the day resolution the magnetic model needs is immaterial for earlier logs.
GPS_EPOCH_UNIX = 315_964_800
GPS_MINUS_UTC_S = 18

Columns = dict[str, FloatArray]


class DataFlashError(ValueError):
    """A DataFlash log without what a replay needs (the message is the reason)."""


def read_messages(
    path: str | os.PathLike[str],
) -> tuple[dict[str, Columns], dict[str, float], int, int]:
    """The log's messages of :data:`MESSAGES` as columns (one float64 array per numeric
    field, each row in log order), its parameters (the last ``PARM`` value of each name), the
    number of bytes after its last whole message (a log cut while writing) and of bytes
    skipped where no message started (corruption), by the native reader, which frames and
    scales every value as pymavlink's ``DFReader`` does (:func:`read_messages_pymavlink`,
    its reference in the tests)."""
    from helistate import _native

    try:
        messages, params, trailing, skipped = _native.read_dataflash_messages(
            str(path), sorted(MESSAGES)
        )
    except OSError as e:
        raise DataFlashError(f"cannot read ({e})") from None
    return messages, params, trailing, skipped


def read_messages_pymavlink(
    path: str | os.PathLike[str],
) -> tuple[dict[str, Columns], dict[str, float], int]:
    """:func:`read_messages` through pymavlink's ``DFReader`` (130–290× slower): the
    reference the native reader is tested against. Returns the columns, the parameters and
    the trailing bytes."""
    from pymavlink import mavutil

    try:
        m = mavutil.mavlink_connection(str(path))
    except Exception as e:
        raise DataFlashError(f"cannot open as DataFlash ({type(e).__name__}: {e})") from None
    rows: dict[str, list[list[float]]] = {}
    names: dict[str, list[str]] = {}
    params: dict[str, float] = {}
    try:
        while (msg := m.recv_match()) is not None:
            kind = msg.get_type()
            if kind == "PARM":
                params[str(msg.Name)] = float(msg.Value)
                continue
            if kind not in MESSAGES:
                continue
            if kind not in names:
                names[kind] = [f for f in msg.get_fieldnames() if _numeric(getattr(msg, f))]
                rows[kind] = []
            rows[kind].append([float(getattr(msg, f)) for f in names[kind]])
    except Exception as e:
        raise DataFlashError(f"corrupt DataFlash log ({type(e).__name__}: {e})") from None
    finally:
        close_connection(m)
    columns: dict[str, Columns] = {}
    for kind, r in rows.items():
        table = np.array(r, dtype=np.float64).reshape(-1, len(names[kind]))
        columns[kind] = dict(zip(names[kind], table.T, strict=True))
    return columns, params, int(getattr(m, "remaining", 0))


def _numeric(value: object) -> bool:
    return isinstance(value, int | float)


def _time(c: Columns) -> FloatArray:
    """A message's system time [s]: ``TimeUS`` or, before 2015, ``TimeMS``."""
    if "TimeUS" in c:
        return c["TimeUS"] * 1e-6
    return c["TimeMS"] * 1e-3


def _gps_time(c: Columns) -> FloatArray:
    """A ``GPS`` message's system time [s]: in the ``TimeMS`` era ``TimeMS`` is the GPS time
    of week and ``T`` the system time."""
    if "TimeUS" in c:
        return c["TimeUS"] * 1e-6
    if "T" in c:
        return c["T"] * 1e-3
    raise DataFlashError("GPS messages have no system time (neither TimeUS nor T)")


def _rows(c: Columns, keep: np.ndarray) -> Columns:
    return {k: v[keep] for k, v in c.items()}


def _kinds(messages: dict[str, Columns], base: str) -> list[str]:
    return [k for k in (base, f"{base}2", f"{base}3") if k in messages]


def available(messages: dict[str, Columns], base: str) -> list[int]:
    """The instances of sensor ``base`` ("IMU", "MAG", "GPS") the log holds."""
    if base in messages and "I" in messages[base]:
        return sorted(int(i) for i in np.unique(messages[base]["I"]))
    return [int(k[len(base) :] or 1) - 1 for k in _kinds(messages, base)]


def instance(messages: dict[str, Columns], base: str, n: int) -> Columns:
    """The rows of instance ``n`` of sensor ``base``: message ``base`` with ``I == n`` in new
    logs, message ``base`` (n = 0) or ``base{n+1}`` in old ones."""
    have = available(messages, base)
    if n not in have:
        raise DataFlashError(
            f"{base} instance {n}: not in the log (instances logged: {have or 'none'})"
        )
    if base in messages and "I" in messages[base]:
        return _rows(messages[base], messages[base]["I"] == n)
    return messages[base if n == 0 else f"{base}{n + 1}"]


def default_instances(params: dict[str, float]) -> tuple[Instances, dict[str, str]]:
    """The sensors the autopilot used, by its parameters, and where each choice came from:
    the IMU of EKF3's (else EKF2's) primary core (``EK3_PRIMARY``-th set bit of
    ``EK3_IMU_MASK``), the compass ``COMPASS_PRIMARY``, the GPS ``GPS_PRIMARY`` where
    automatic switching is off; else the first of each."""
    imu, imu_why = 0, "the first"
    for ekf in ("EK3", "EK2"):
        mask, primary = params.get(f"{ekf}_IMU_MASK"), params.get(f"{ekf}_PRIMARY", 0.0)
        enabled = params.get(f"{ekf}_ENABLE", 1.0) > 0
        if mask is not None and enabled and int(mask) > 0:
            bits = [b for b in range(8) if int(mask) >> b & 1]
            core = int(primary)
            if 0 <= core < len(bits):
                imu, imu_why = bits[core], f"{ekf}_PRIMARY core of {ekf}_IMU_MASK"
                break
    mag, mag_why = int(params.get("COMPASS_PRIMARY", 0)), "COMPASS_PRIMARY"
    if "COMPASS_PRIMARY" not in params:
        mag_why = "the first"
    gps, gps_why = 0, "the first"
    if params.get("GPS_AUTO_SWITCH", 1.0) == 0 and "GPS_PRIMARY" in params:
        gps, gps_why = int(params["GPS_PRIMARY"]), "GPS_PRIMARY (automatic switching off)"
    return Instances(imu, gps, mag), {"imu": imu_why, "gps": gps_why, "mag": mag_why}


def _imu(
    messages: dict[str, Columns], n: int
) -> tuple[FloatArray, FloatArray, FloatArray, str, bool]:
    """Time, gyro [rad/s] and specific force [m/s²] of IMU ``n``, where they came from, and
    whether they are integrals covering each logging period: from ``IMT`` where logged (the
    mean over each period, stamped at its middle), else ``IMU``."""
    imt = messages.get("IMT")
    if imt is not None and "I" in imt and np.any(imt["I"] == n):
        c = _rows(imt, imt["I"] == n)
        ok = (c["DelaT"] > 0) & (c["DelvT"] > 0)
        c = _rows(c, ok)
        gyro = np.column_stack([c[f"DelA{a}"] for a in "XYZ"]) / c["DelaT"][:, None]
        accel = np.column_stack([c[f"DelV{a}"] for a in "XYZ"]) / c["DelvT"][:, None]
        t = _time(c) - 0.5 * c["DelaT"]
        return t, gyro, accel, "IMT (integrated)", covers_periods(t, c["DelaT"])
    c = instance(messages, "IMU", n)
    gyro = np.column_stack([c[f"Gyr{a}"] for a in "XYZ"])
    accel = np.column_stack([c[f"Acc{a}"] for a in "XYZ"])
    return _time(c), gyro, accel, "IMU (one sample per logging period)", False


def _utc(g: Columns) -> float | None:
    """UNIX time of the first fix with a GPS week: new logs ``GWk``/``GMS``, old ``Week`` and
    ``TimeMS`` (time of week)."""
    week = g.get("GWk", g.get("Week"))
    tow = g.get("GMS", g.get("TimeMS") if "TimeUS" not in g else None)
    if week is None or tow is None:
        return None
    ok = np.flatnonzero(week > 0)
    if not len(ok):
        return None
    # The log's most common week, against a corrupt one in a single fix.
    weeks, counts = np.unique(week[ok], return_counts=True)
    k = int(ok[np.flatnonzero(week[ok] == weeks[np.argmax(counts)])[0]])
    return GPS_EPOCH_UNIX + float(week[k]) * 604_800 + float(tow[k]) * 1e-3 - GPS_MINUS_UTC_S


#: The estimator messages, best first, with the ``AHRS_EKF_TYPE`` that selects each.
_ESTIMATORS = (("XKF1", 3, "EKF3"), ("NKF1", 2, "EKF2"), ("EKF1", None, "EKF (before EKF2)"))


def _core0(c: Columns) -> Columns:
    return _rows(c, c["C"] == 0) if "C" in c else c


def estimator_reference(messages: dict[str, Columns], params: dict[str, float]) -> Reference | None:
    """The autopilot's own estimate: of the EKF it flew with (``AHRS_EKF_TYPE`` 2 or 3, or
    ``AHRS_EKF_USE`` = 1 in old logs), else of the best EKF the log holds (EKF3, EKF2, the
    old EKF), core 0, with the attitude of ``ATT`` when ``ATT`` is that EKF's output (the
    attitude the autopilot flew with, at full float precision) and the EKF's own Euler
    angles otherwise; else DCM's ``ATT`` alone, without position."""
    ekf_type = params.get("AHRS_EKF_TYPE")
    if ekf_type is None and "AHRS_EKF_USE" in params:
        ekf_type = 1.0 if params["AHRS_EKF_USE"] > 0 else 0.0
    active = None
    for kind, selector, label in _ESTIMATORS:
        if kind in messages and (selector == ekf_type or (selector is None and ekf_type == 1)):
            active = (kind, label)
    present = [(k, label) for k, _, label in _ESTIMATORS if k in messages]
    att = messages.get("ATT")
    if active is None and not present:
        if att is None:
            return None
        t, q = _sorted_attitude(_time(att), att["Roll"], att["Pitch"], att["Yaw"])
        return Reference(t, q, name="ArduPilot DCM (ATT)")
    kind, label = active or present[0]
    c = _core0(messages[kind])
    pt, pn = _sorted_columns(_time(c), np.column_stack([c["PN"], c["PE"], c["PD"]]))
    if active is not None and att is not None:
        at, q = _sorted_attitude(_time(att), att["Roll"], att["Pitch"], att["Yaw"])
        name = f"ArduPilot {label} ({kind} core 0; attitude ATT, its output)"
    else:
        at, q = _sorted_attitude(_time(c), c["Roll"], c["Pitch"], c["Yaw"])
        flew = "" if active is not None else "; the autopilot flew with another estimator"
        name = f"ArduPilot {label} ({kind} core 0{flew})"
    return Reference(at, q, pt, pn, name=name)


def _sorted_columns(t: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
    s = sorted_by_time(t, v)
    return s[0], s[1]


def _sorted_attitude(
    t: FloatArray, roll: FloatArray, pitch: FloatArray, yaw: FloatArray
) -> tuple[FloatArray, FloatArray]:
    from helistate.rotations import from_euler

    return _sorted_columns(t, from_euler(np.radians(np.column_stack([roll, pitch, yaw]))))


def sitl_truth(
    messages: dict[str, Columns], origin: tuple[float, float, float] | None
) -> Reference | None:
    """ArduPilot SITL's ``SIM`` as the truth: the quaternion where logged (``Q1`` is its
    scalar part), else the Euler angles [deg]; position in the log's NED about the first GPS
    fix (``SIM2``'s is about the simulator's own home, another origin)."""
    sim = messages.get("SIM")
    if sim is None or not len(_time(sim)):
        return None
    t = _time(sim)
    q_wxyz = np.column_stack([sim.get(f"Q{i}", np.full(len(t), math.nan)) for i in range(1, 5)])
    if np.all(np.isfinite(q_wxyz)) and np.all(np.abs(np.linalg.norm(q_wxyz, axis=1) - 1) < 1e-3):
        at, q = _sorted_columns(t, np.ascontiguousarray(q_wxyz[:, [1, 2, 3, 0]]))
    else:
        at, q = _sorted_attitude(t, sim["Roll"], sim["Pitch"], sim["Yaw"])
    if origin is None:
        return Reference(at, q, name="ArduPilot SITL (SIM)")
    ned = geodetic_to_ned(sim["Lat"], sim["Lng"], sim["Alt"], origin)
    pt, pn = _sorted_columns(t, ned)
    return Reference(at, q, pt, pn, name="ArduPilot SITL (SIM)")


def _vibration(messages: dict[str, Columns], imu: int) -> LoggedVibration | None:
    """``VIBE`` of the IMU read: ArduPilot ≥ 4.1 logs one per IMU (field ``IMU``) with one
    ``Clip`` counter; older ones a single message with ``Clip0``..``Clip2``, one per IMU."""
    v = messages.get("VIBE")
    if v is None:
        return None
    if "IMU" in v:
        v = _rows(v, v["IMU"] == imu)
        clips = v.get("Clip", np.zeros(len(v["IMU"])))
    else:
        clips = v.get(f"Clip{imu}", np.zeros(len(_time(v))))
    if not len(clips):
        return None
    t, metric = _sorted_columns(_time(v), np.column_stack([v[f"Vibe{a}"] for a in "XYZ"]))
    _, c = _sorted_columns(_time(v), np.asarray(clips, dtype=np.float64)[:, None])
    return LoggedVibration(t, metric, c[:, 0], "ArduPilot VIBE")


def _barometer(messages: dict[str, Columns]) -> Barometer | None:
    """``BARO`` instance 0 (old logs: ``BARO``; new: field ``I``): pressure [Pa], the height
    the autopilot computed [m], temperature [°C]."""
    if not available(messages, "BARO"):
        return None
    c = instance(messages, "BARO", available(messages, "BARO")[0])
    if "Press" not in c:
        return None
    t, v = _sorted_columns(
        _time(c),
        np.column_stack(
            [c["Press"], c.get("Alt", c["Press"] * np.nan), c.get("Temp", c["Press"] * np.nan)]
        ),
    )
    return Barometer(t, v[:, 0], v[:, 1], v[:, 2], "ArduPilot BARO")


def flight_log(
    path: str | os.PathLike[str],
    messages: dict[str, Columns],
    params: dict[str, float],
    choose: Instances | None = None,
) -> FlightLog:
    """The :class:`FlightLog` of a DataFlash log's messages (:func:`read_messages`)."""
    choose = choose or Instances()
    defaults, why = default_instances(params)
    picked: dict[str, int] = {}
    for kind in ("imu", "gps", "mag"):
        chosen, default = getattr(choose, kind), getattr(defaults, kind)
        picked[kind] = int(chosen if chosen is not None else default)
    for kind, label in (("imu", "IMU"), ("mag", "MAG")):
        if not available(messages, label) and not (kind == "imu" and "IMT" in messages):
            raise DataFlashError(f"needs {label} messages; found {sorted(messages) or 'none'}")
    # A default that the log does not hold (a parameter naming an unlogged sensor) falls
    # back to the first logged; a choice the user made does not.
    for kind, label in (("imu", "IMU"), ("gps", "GPS"), ("mag", "MAG")):
        have = available(messages, label)
        if getattr(choose, kind) is None and have and picked[kind] not in have:
            picked[kind], why[kind] = have[0], "the first logged"
    imu_t, gyro, accel, imu_source, integrated = _imu(messages, picked["imu"])
    order = np.argsort(imu_t, kind="stable")
    imu_t, gyro, accel = imu_t[order], gyro[order], accel[order]
    mag_c = instance(messages, "MAG", picked["mag"])
    mag_t, mag = _sorted_columns(_time(mag_c), np.column_stack([mag_c[f"Mag{a}"] for a in "XYZ"]))

    gps_t, gps_ned = np.zeros(0), np.zeros((0, 3))
    gps_vel: FloatArray | None = None
    origin: tuple[float, float, float] | None = None
    utc: float | None = None
    if available(messages, "GPS"):
        g = instance(messages, "GPS", picked["gps"])
        fix = g["Status"] >= 3
        utc = _utc(_rows(g, fix))
        g = _rows(g, fix)
        if len(g["Status"]):
            origin = (float(g["Lat"][0]), float(g["Lng"][0]), float(g["Alt"][0]))
            ned = geodetic_to_ned(g["Lat"], g["Lng"], g["Alt"], origin)
            if all(k in g for k in ("Spd", "GCrs", "VZ")):
                # Ground speed [m/s] along the course over ground [deg], and the vertical
                # velocity, down positive (AP_GPS logs its NED velocity's z).
                course = np.radians(g["GCrs"])
                vel = np.column_stack(
                    [g["Spd"] * np.cos(course), g["Spd"] * np.sin(course), g["VZ"]]
                )
                gps_t, gps_ned, gps_vel = sorted_by_time(_gps_time(g), ned, vel)
            else:
                gps_t, gps_ned = _sorted_columns(_gps_time(g), ned)

    def source(kind: str, label: str) -> str:
        reason = why[kind] if getattr(choose, kind) is None else "chosen"
        logged = ", ".join(str(i) for i in available(messages, label))
        return f"{label} {picked[kind]} ({reason}; logged: {logged or 'none'})"

    sources = {
        "imu": f"{source('imu', 'IMU')}, from {imu_source}",
        "mag": source("mag", "MAG"),
        "gps": source("gps", "GPS"),
    }
    return FlightLog(
        source=str(path),
        imu_t=imu_t,
        gyro=gyro,
        accel=accel,
        vibration=_vibration(messages, picked["imu"]),
        mag_t=mag_t,
        mag=mag,
        gps_t=gps_t,
        gps=gps_ned,
        gps_velocity=gps_vel,
        autopilot=estimator_reference(messages, params),
        truth=sitl_truth(messages, origin),
        firmware="ardupilot",
        parameters=params,
        origin=origin,
        utc=utc,
        sensors=sources,
        imu_integrated=integrated,
        baro=_barometer(messages),
    )
