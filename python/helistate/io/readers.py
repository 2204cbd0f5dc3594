"""Log readers: PX4 ULog (``pyulog``) and PX4's older sdlog2 ``.px4log`` (``pymavlink``).

Frames: PX4 logs sensors in body FRD and estimates in NED with Hamilton quaternions
``[w, x, y, z]`` body → NED — the conventions of docs/DESIGN.md §3 — so only the quaternion storage
order changes (to scalar-last) and GPS goes from geodetic to local NED about the first fix.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import io
import os
import struct
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog, Reference
from helistate.io.geodesy import geodetic_to_ned
from helistate.io.sanity import sanitise

_US = 1e-6


class LogError(ValueError):
    """A log that cannot be used: unreadable, truncated, or missing a needed topic."""


def _wxyz_to_xyzw(q: FloatArray) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(q[:, [1, 2, 3, 0]])
    return out


def _sorted(t: FloatArray, *arrays: FloatArray) -> tuple[FloatArray, ...]:
    """Stable sort by time and drop exact duplicate timestamps (logs repeat samples)."""
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
    return (t[keep], *(a[order][keep] for a in arrays))


# ---------------------------------------------------------------- ULog


#: Message types of a ULog's definitions section, and those that end it (ULog spec:
#: https://docs.px4.io/main/en/dev_log/ulog_file_format.html).
_ULOG_DEFINITIONS = frozenset(b"BFIMPQ")
_ULOG_DATA_START = frozenset(b"ALC")
#: The largest ULog read [bytes]: a day of logging at PX4's high rate (~1 MB/min), far below
#: what would exhaust memory; a device file such as /dev/zero is refused before reading.
MAX_LOG_BYTES = 4 << 30


def _read_log_bytes(path: str | os.PathLike[str]) -> bytes:
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{path}: not a regular file")
    size = p.stat().st_size
    if size > MAX_LOG_BYTES:
        raise LogError(f"{path}: {size} bytes, more than the {MAX_LOG_BYTES} a log may have")
    return p.read_bytes()


def _ulog_framing_problem(path: str | os.PathLike[str]) -> str | None:
    """Walks the ULog message framing (16-byte header, then ``uint16 size, uint8 type``
    headers) and says what is wrong, or None: a file cut inside a message does not end on a
    message boundary, and an unknown message type among the definitions is corruption that
    sends pyulog's recovery into an endless loop (``damaged/pyulog_mutated_hang.ulg``)."""
    data = _read_log_bytes(path)
    if len(data) < 16 or data[:7] != b"ULog\x01\x12\x35":
        return "not a ULog file (bad header)"
    pos, in_definitions = 16, True
    while pos + 3 <= len(data):
        (size,) = struct.unpack_from("<H", data, pos)
        kind = data[pos + 2]
        if in_definitions and kind in _ULOG_DATA_START:
            in_definitions = False
        elif in_definitions and kind not in _ULOG_DEFINITIONS:
            return f"corrupt definitions section (message type {kind:#04x} at byte {pos})"
        pos += 3 + size
    if pos != len(data):
        return "truncated inside a message"
    return None


def _sane(
    reader: Callable[[str | os.PathLike[str]], FlightLog],
) -> Callable[[str | os.PathLike[str]], FlightLog]:
    """``reader`` whose log has its corrupt samples and stamps repaired and stated
    (:func:`helistate.io.sanity.sanitise`), and whose missing field is a :class:`LogError`."""

    @functools.wraps(reader)
    def read(path: str | os.PathLike[str]) -> FlightLog:
        try:
            log = reader(path)
        except KeyError as e:  # a topic whose format lost a field we read
            raise LogError(f"{path}: corrupt or unsupported log: field {e} missing") from None
        return sanitise(log)

    return read


@_sane
def read_ulog(path: str | os.PathLike[str]) -> FlightLog:
    """Reads ``sensor_combined`` (IMU), ``vehicle_magnetometer`` (or the magnetometer fields of
    ``sensor_combined``), ``vehicle_gps_position``/``sensor_gps`` (3-D fixes only), EKF2's
    ``vehicle_attitude``/``vehicle_local_position`` and, in SITL logs, the ground truth."""
    from pyulog import ULog

    problem = _ulog_framing_problem(path)
    if problem is not None:
        raise LogError(f"{path}: not a complete ULog file: {problem}")
    try:
        ulog = ULog(str(path))
    except Exception as e:  # pyulog raises bare exceptions on corrupt input
        raise LogError(f"{path}: cannot parse as ULog ({type(e).__name__}: {e})") from None
    topics: dict[str, dict[str, Any]] = {}
    for d in ulog.data_list:
        if d.multi_id == 0:
            topics.setdefault(d.name, d.data)
    if "sensor_combined" not in topics:
        raise LogError(f"{path}: needs topic sensor_combined (IMU); found {sorted(topics)}")
    sc = topics["sensor_combined"]
    t = sc["timestamp"] * _US
    gyro = np.column_stack([sc[f"gyro_rad[{i}]"] for i in range(3)])
    accel = np.column_stack([sc[f"accelerometer_m_s2[{i}]"] for i in range(3)])
    t, gyro, accel = _sorted(t, gyro, accel)

    if "vehicle_magnetometer" in topics:
        vm = topics["vehicle_magnetometer"]
        mag_t = vm["timestamp"] * _US
        mag = np.column_stack([vm[f"magnetometer_ga[{i}]"] for i in range(3)])
    elif "magnetometer_ga[0]" in sc:
        mag_t = sc["timestamp"] * _US
        mag = np.column_stack([sc[f"magnetometer_ga[{i}]"] for i in range(3)])
    else:
        raise LogError(
            f"{path}: needs a magnetometer (vehicle_magnetometer or sensor_combined."
            f"magnetometer_ga); found {sorted(topics)}"
        )
    mag_t, mag = _sorted(mag_t, mag)

    gps_t, gps, gps_vel = np.zeros(0), np.zeros((0, 3)), None
    origin: tuple[float, float, float] | None = None
    utc: float | None = None
    g = topics.get("vehicle_gps_position") or topics.get("sensor_gps")
    if g is not None:
        ok = g["fix_type"] >= 3
        if np.any(ok):
            if "latitude_deg" in g:  # PX4 ≥ 1.14: degrees and metres as float64
                lat, lon = g["latitude_deg"][ok], g["longitude_deg"][ok]
                alt = g["altitude_msl_m"][ok]
            else:  # older: 1e-7 degrees and millimetres as integers
                lat, lon = g["lat"][ok] * 1e-7, g["lon"][ok] * 1e-7
                alt = g["alt"][ok] * 1e-3
            origin = (float(lat[0]), float(lon[0]), float(alt[0]))
            ned = geodetic_to_ned(lat, lon, alt, origin)
            utc_us = g.get("time_utc_usec")
            if utc_us is not None and utc_us[ok][0] > 0:
                utc = float(utc_us[ok][0]) * _US
            gps_t = g["timestamp"][ok] * _US
            vel = np.column_stack([g["vel_n_m_s"][ok], g["vel_e_m_s"][ok], g["vel_d_m_s"][ok]])
            gps_t, gps, vel = _sorted(gps_t, ned, vel)
            valid = g.get("vel_ned_valid")
            gps_vel = vel if valid is None or bool(np.all(valid[ok])) else None

    def reference(att: str, pos: str) -> Reference | None:
        if att not in topics:
            return None
        a = topics[att]
        q = _wxyz_to_xyzw(np.column_stack([a[f"q[{i}]"] for i in range(4)]))
        at, q = _sorted(a["timestamp"] * _US, q)
        if pos in topics:
            p = topics[pos]
            pt, pn = _sorted(p["timestamp"] * _US, np.column_stack([p["x"], p["y"], p["z"]]))
            return Reference(at, q, pt, pn)
        return Reference(at, q)

    return FlightLog(
        source=str(path),
        imu_t=t,
        gyro=gyro,
        accel=accel,
        mag_t=mag_t,
        mag=mag,
        gps_t=gps_t,
        gps=gps,
        gps_velocity=gps_vel,
        autopilot=reference("vehicle_attitude", "vehicle_local_position"),
        truth=reference("vehicle_attitude_groundtruth", "vehicle_local_position_groundtruth"),
        firmware="px4",
        parameters={k: float(v) for k, v in ulog.initial_parameters.items()},
        origin=origin,
        utc=utc,
    )


# ---------------------------------------------------------------- sdlog2 (.px4log)


@contextlib.contextmanager
def _captured_output() -> Iterator[io.StringIO]:
    """Everything written to stdout and stderr inside the block, file descriptors included:
    pymavlink's Cython indexer prints with C stdio, which ``redirect_stdout`` cannot catch."""
    out = io.StringIO()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with tempfile.TemporaryFile(mode="w+b") as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                    yield out
            finally:
                libc_flush()
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                sink.seek(0)
                out.write(sink.read().decode("utf-8", "replace"))
    finally:
        for fd in saved:
            os.close(fd)


def libc_flush() -> None:
    """Flushes C stdio's buffers (output of compiled extensions) before a descriptor moves."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


def _quiet(
    reader: Callable[[str | os.PathLike[str]], FlightLog],
) -> Callable[[str | os.PathLike[str]], FlightLog]:
    """``reader`` with pymavlink's prints (a "bad header" line per corrupt byte skipped)
    captured and summed up into one of the log's warnings."""

    @functools.wraps(reader)
    def read(path: str | os.PathLike[str]) -> FlightLog:
        with _captured_output() as chatter:
            log = reader(path)
        lines = chatter.getvalue().splitlines()
        skipped = sum(1 for line in lines if line.startswith("bad header"))
        if not skipped:
            return log
        note = f"{Path(path).name}: {skipped} corrupt bytes skipped (bad message headers)"
        return dataclasses.replace(log, warnings=(*log.warnings, note))

    return read


@_sane
@_quiet
def read_px4log(path: str | os.PathLike[str]) -> FlightLog:
    """Reads ``IMU`` (accelerometer, gyro, magnetometer), ``GPS`` (3-D fixes), and the onboard
    ``ATT``/``LPOS``. Time comes from the latest ``TIME.StartTime`` [µs] before each message,
    as sdlog2 stamps message groups rather than messages."""
    from pymavlink import mavutil

    try:
        m = mavutil.mavlink_connection(str(path))
    except Exception as e:
        raise LogError(f"{path}: cannot open as a px4log ({type(e).__name__}: {e})") from None
    rows: dict[str, list[tuple[float, tuple[float, ...]]]] = {
        k: [] for k in ("IMU", "GPS", "ATT", "LPOS")
    }
    fields = {
        "IMU": ("GyroX", "GyroY", "GyroZ", "AccX", "AccY", "AccZ", "MagX", "MagY", "MagZ"),
        "GPS": ("Fix", "Lat", "Lon", "Alt", "VelN", "VelE", "VelD", "GPSTime"),
        "ATT": ("qx", "qy", "qz", "qw"),
        "LPOS": ("X", "Y", "Z"),
    }
    now: float | None = None
    seen: set[str] = set()
    params: dict[str, float] = {}
    try:
        while (msg := m.recv_match()) is not None:
            kind = msg.get_type()
            seen.add(kind)
            if kind == "PARM":
                params[str(msg.Name)] = float(msg.Value)
            elif kind == "TIME":
                now = msg.StartTime * _US
            elif kind in rows and now is not None:
                rows[kind].append((now, tuple(getattr(msg, f) for f in fields[kind])))
    except Exception as e:
        raise LogError(f"{path}: corrupt px4log ({type(e).__name__}: {e})") from None
    if getattr(m, "remaining", 0):
        raise LogError(f"{path}: truncated px4log ({m.remaining} trailing bytes of a message)")
    if not rows["IMU"]:
        raise LogError(f"{path}: needs IMU and TIME messages; found {sorted(seen)}")

    def table(kind: str) -> tuple[FloatArray, FloatArray]:
        if not rows[kind]:
            return np.zeros(0), np.zeros((0, len(fields[kind])))
        t = np.array([r[0] for r in rows[kind]])
        v = np.array([r[1] for r in rows[kind]], dtype=np.float64)
        s = _sorted(t, v)
        return s[0], s[1]

    t, imu = table("IMU")
    gt, g = table("GPS")
    fix = g[:, 0] >= 3 if len(g) else np.zeros(0, bool)
    gps_t, gps, gps_vel = np.zeros(0), np.zeros((0, 3)), None
    origin: tuple[float, float, float] | None = None
    utc: float | None = None
    if np.any(fix):
        g, gt = g[fix], gt[fix]
        origin = (float(g[0, 1]), float(g[0, 2]), float(g[0, 3]))
        gps = geodetic_to_ned(g[:, 1], g[:, 2], g[:, 3], origin)
        gps_t, gps_vel = gt, g[:, 4:7]
        utc = float(g[0, 7]) * _US if g[0, 7] > 0 else None  # GPSTime: UTC [µs]
    at, att = table("ATT")
    pt, pos = table("LPOS")
    autopilot = (
        Reference(at, att, pt if len(pt) else None, pos if len(pt) else None) if len(at) else None
    )
    return FlightLog(
        source=str(path),
        imu_t=t,
        gyro=imu[:, 0:3],
        accel=imu[:, 3:6],
        mag_t=t,
        mag=imu[:, 6:9],
        gps_t=gps_t,
        gps=gps,
        gps_velocity=gps_vel,
        autopilot=autopilot,
        firmware="px4",
        parameters=params,
        origin=origin,
        utc=utc,
    )


# ---------------------------------------------------------------- ArduPilot DataFlash (.bin)


def _euler_deg_to_xyzw(roll: FloatArray, pitch: FloatArray, yaw: FloatArray) -> FloatArray:
    from helistate.rotations import from_euler

    return from_euler(np.radians(np.column_stack([roll, pitch, yaw])))


@_sane
@_quiet
def read_dataflash(path: str | os.PathLike[str]) -> FlightLog:
    """Reads ArduPilot ``IMU`` (instance 0), ``MAG`` (instance 0), ``GPS`` (3-D fixes), the
    onboard ``ATT`` (roll, pitch, yaw in degrees) and EKF3's ``XKF1`` (core 0: PN, PE, PD).
    Times from each message's ``TimeUS``. ArduPilot's body frame is FRD and its navigation
    frame NED, as docs/DESIGN.md §3."""
    from pymavlink import mavutil

    try:
        m = mavutil.mavlink_connection(str(path))
    except Exception as e:
        raise LogError(f"{path}: cannot open as DataFlash ({type(e).__name__}: {e})") from None
    wanted = {
        "IMU": ("GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ"),
        "MAG": ("MagX", "MagY", "MagZ"),
        "GPS": ("Status", "Lat", "Lng", "Alt"),
        "ATT": ("Roll", "Pitch", "Yaw"),
        "XKF1": ("PN", "PE", "PD"),
    }
    rows: dict[str, list[tuple[float, ...]]] = {k: [] for k in wanted}
    seen: set[str] = set()
    params: dict[str, float] = {}
    try:
        while (msg := m.recv_match()) is not None:
            kind = msg.get_type()
            seen.add(kind)
            if kind == "PARM":
                params[str(msg.Name)] = float(msg.Value)
                continue
            if kind not in wanted:
                continue
            instance = getattr(msg, "I", getattr(msg, "C", 0))
            if instance != 0:
                continue
            rows[kind].append((msg.TimeUS * _US, *(getattr(msg, f) for f in wanted[kind])))
    except Exception as e:
        raise LogError(f"{path}: corrupt DataFlash log ({type(e).__name__}: {e})") from None
    if getattr(m, "remaining", 0):
        raise LogError(f"{path}: truncated DataFlash log ({m.remaining} trailing bytes)")
    missing = [k for k in ("IMU", "MAG") if not rows[k]]
    if missing:
        raise LogError(f"{path}: needs messages {missing}; found {sorted(seen)}")

    def table(kind: str) -> FloatArray:
        a = np.array(rows[kind], dtype=np.float64).reshape(-1, 1 + len(wanted[kind]))
        return a[np.argsort(a[:, 0], kind="stable")]

    imu, mag, gps, att, pos = (table(k) for k in ("IMU", "MAG", "GPS", "ATT", "XKF1"))
    imu_t, imu_v = _sorted(imu[:, 0], imu[:, 1:])
    mag_t, mag_v = _sorted(mag[:, 0], mag[:, 1:])
    gps = gps[gps[:, 1] >= 3]
    gps_t, gps_ned = np.zeros(0), np.zeros((0, 3))
    origin: tuple[float, float, float] | None = None
    if len(gps):
        origin = (float(gps[0, 2]), float(gps[0, 3]), float(gps[0, 4]))
        ned = geodetic_to_ned(gps[:, 2], gps[:, 3], gps[:, 4], origin)
        gps_t, gps_ned = _sorted(gps[:, 0], ned)
    autopilot = None
    if len(att):
        at, q = _sorted(att[:, 0], _euler_deg_to_xyzw(att[:, 1], att[:, 2], att[:, 3]))
        pt, pn = _sorted(pos[:, 0], pos[:, 1:]) if len(pos) else (None, None)
        autopilot = Reference(at, q, pt, pn)
    return FlightLog(
        source=str(path),
        imu_t=imu_t,
        gyro=imu_v[:, 0:3],
        accel=imu_v[:, 3:6],
        mag_t=mag_t,
        mag=mag_v,
        gps_t=gps_t,
        gps=gps_ned,
        gps_velocity=None,
        autopilot=autopilot,
        firmware="ardupilot",
        parameters=params,
        origin=origin,
    )


_READERS: dict[str, Callable[[str | os.PathLike[str]], FlightLog]] = {
    ".ulg": read_ulog,
    ".px4log": read_px4log,
    ".bin": read_dataflash,
}


def read_log(path: str | os.PathLike[str]) -> FlightLog:
    """Reads a log by its extension (.ulg, .px4log, .bin)."""
    p = Path(path)
    if not p.exists():
        raise LogError(f"{path}: no such file")
    reader = _READERS.get(p.suffix.lower())
    if reader is None:
        raise LogError(f"{path}: unknown log type {p.suffix!r} (readable: {sorted(_READERS)})")
    return reader(p)
