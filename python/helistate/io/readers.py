"""Log readers: PX4 ULog (PX4's Rust parser ``px4-ulog``, in the native module), PX4's older
sdlog2 ``.px4log`` and ArduPilot DataFlash ``.bin`` (``pymavlink``).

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
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog, LoggedVibration, Reference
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
    if len(t) < 2 or bool(np.all(t[1:] > t[:-1])):
        return (t, *arrays)  # the usual case: already in order, nothing to copy
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.flatnonzero(np.concatenate([[True], np.diff(t) > 0]))
    rows = order[keep]
    return (t[keep], *(a[rows] for a in arrays))


# ---------------------------------------------------------------- ULog


#: The largest log read [bytes]: a day of logging at PX4's high rate (~1 MB/min), far below
#: what would exhaust memory; a device file such as /dev/zero is refused before reading.
MAX_LOG_BYTES = 4 << 30


def _check_log_file(path: str | os.PathLike[str]) -> None:
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{path}: not a regular file")
    size = p.stat().st_size
    if size > MAX_LOG_BYTES:
        raise LogError(f"{path}: {size} bytes, more than the {MAX_LOG_BYTES} a log may have")


def _xyz(name: str) -> list[str]:
    return [f"{name}[{i}]" for i in range(3)]


#: The ULog topics read, and their fields as pyulog flattens them.
_ULOG_TOPICS: dict[str, list[str]] = {
    "sensor_combined": [
        "timestamp",
        *_xyz("gyro_rad"),
        *_xyz("accelerometer_m_s2"),
        *_xyz("magnetometer_ga"),
        "accelerometer_clipping",
    ],
    "vehicle_imu_status": [
        "timestamp",
        "accel_vibration_metric",
        *[f"accel_clipping[{i}]" for i in range(3)],
    ],
    "vehicle_magnetometer": ["timestamp", *_xyz("magnetometer_ga")],
    **{
        gps: [
            "timestamp",
            "fix_type",
            "latitude_deg",
            "longitude_deg",
            "altitude_msl_m",
            "lat",
            "lon",
            "alt",
            "time_utc_usec",
            "vel_n_m_s",
            "vel_e_m_s",
            "vel_d_m_s",
            "vel_ned_valid",
        ]
        for gps in ("vehicle_gps_position", "sensor_gps")
    },
    **{
        att: ["timestamp", *[f"q[{i}]" for i in range(4)]]
        for att in ("vehicle_attitude", "vehicle_attitude_groundtruth")
    },
    **{
        pos: ["timestamp", "x", "y", "z"]
        for pos in ("vehicle_local_position", "vehicle_local_position_groundtruth")
    },
}


def _sane(
    reader: Callable[[str | os.PathLike[str]], FlightLog],
) -> Callable[[str | os.PathLike[str]], FlightLog]:
    """``reader`` on a regular file of bounded size, whose log has its corrupt samples and
    stamps repaired and stated (:func:`helistate.io.sanity.sanitise`), and whose missing
    field is a :class:`LogError`."""

    @functools.wraps(reader)
    def read(path: str | os.PathLike[str]) -> FlightLog:
        _check_log_file(path)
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
    ``vehicle_attitude``/``vehicle_local_position`` and, in SITL logs, the ground truth, with
    PX4's own parser (crate ``px4-ulog``, in the native module). A log cut inside a message
    (power lost while logging) is read up to the cut, with a warning."""
    from helistate import _native

    try:
        topics, parameters, problem, short = _native.read_ulog_topics(str(path), _ULOG_TOPICS)
    except ValueError as e:
        raise LogError(f"{path}: not a complete ULog file: {e}") from None
    notes: list[str] = []
    if problem:
        notes.append(f"{Path(path).name}: {problem}; read what precedes it")
    if short:
        notes.append(f"{Path(path).name}: {short} records shorter than their format skipped")
    if "sensor_combined" not in topics:
        raise LogError(f"{path}: needs topic sensor_combined (IMU); found {sorted(topics)}")
    sc = topics["sensor_combined"]
    t = sc["timestamp"] * _US
    gyro = np.column_stack([sc[f"gyro_rad[{i}]"] for i in range(3)])
    accel = np.column_stack([sc[f"accelerometer_m_s2[{i}]"] for i in range(3)])
    # PX4's bits: 1 x, 2 y, 4 z (sensor_combined.msg ACCELEROMETER_CLIPPING_*), body axes.
    bits = sc.get("accelerometer_clipping", np.zeros(len(t))).astype(np.int64)
    flags = np.column_stack([(bits >> i) & 1 for i in range(3)]).astype(np.float64)
    t, gyro, accel, flags = _sorted(t, gyro, accel, flags)
    clipped = flags > 0 if "accelerometer_clipping" in sc else None
    vibration = None
    if "vehicle_imu_status" in topics and "accel_vibration_metric" in topics["vehicle_imu_status"]:
        st = topics["vehicle_imu_status"]
        counts = sum(
            st.get(f"accel_clipping[{i}]", np.zeros(len(st["timestamp"]))) for i in range(3)
        )
        vt, metric, counts = _sorted(
            st["timestamp"] * _US, st["accel_vibration_metric"][:, None], np.asarray(counts)
        )
        vibration = LoggedVibration(vt, metric, counts, "PX4 vehicle_imu_status")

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
        parameters=dict(parameters),
        origin=origin,
        utc=utc,
        warnings=tuple(notes),
        accel_clipped=clipped,
        vibration=vibration,
    )


# ---------------------------------------------------------------- sdlog2 (.px4log)


def _truncation(path: str | os.PathLike[str], trailing: int) -> tuple[str, ...]:
    """The warning of a log cut inside its last message (power lost while logging): what
    precedes the cut is read, as the ULog reader does."""
    if not trailing:
        return ()
    return (
        f"{Path(path).name}: truncated inside its last message ({trailing} trailing bytes); "
        "read what precedes it",
    )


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
    notes = _truncation(path, getattr(m, "remaining", 0))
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
        warnings=notes,
    )


# ---------------------------------------------------------------- ArduPilot DataFlash (.bin)


def _euler_deg_to_xyzw(roll: FloatArray, pitch: FloatArray, yaw: FloatArray) -> FloatArray:
    from helistate.rotations import from_euler

    return from_euler(np.radians(np.column_stack([roll, pitch, yaw])))


@_sane
@_quiet
def read_dataflash(path: str | os.PathLike[str]) -> FlightLog:
    """Reads ArduPilot ``IMU`` (instance 0), ``MAG`` (instance 0), ``GPS`` (3-D fixes), the
    onboard ``ATT`` (roll, pitch, yaw in degrees), EKF3's ``XKF1`` (core 0: PN, PE, PD) and,
    in SITL logs, the simulator's ``SIM`` as the truth.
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
        # SITL's truth: attitude (Q1–Q4 where the firmware logs them) and geodetic position.
        "SIM": ("Roll", "Pitch", "Yaw", "Lat", "Lng", "Alt", "Q1", "Q2", "Q3", "Q4"),
    }
    rows: dict[str, list[tuple[float, ...]]] = {k: [] for k in wanted}
    vibe: list[tuple[float, ...]] = []
    seen: set[str] = set()
    params: dict[str, float] = {}
    try:
        while (msg := m.recv_match()) is not None:
            kind = msg.get_type()
            seen.add(kind)
            if kind == "PARM":
                params[str(msg.Name)] = float(msg.Value)
                continue
            if kind == "VIBE":
                # ArduPilot ≥ 4.1 logs one VIBE per IMU (field IMU) with one Clip counter;
                # older ones a single VIBE with Clip0..Clip2, one per IMU.
                if getattr(msg, "IMU", 0) != 0:
                    continue
                clips = getattr(msg, "Clip", getattr(msg, "Clip0", 0))
                vibe.append((msg.TimeUS * _US, msg.VibeX, msg.VibeY, msg.VibeZ, clips))
                continue
            if kind not in wanted:
                continue
            instance = getattr(msg, "I", getattr(msg, "C", 0))
            if instance != 0:
                continue
            fields = (getattr(msg, f, math.nan) for f in wanted[kind])
            rows[kind].append((msg.TimeUS * _US, *fields))
    except Exception as e:
        raise LogError(f"{path}: corrupt DataFlash log ({type(e).__name__}: {e})") from None
    notes = _truncation(path, getattr(m, "remaining", 0))
    missing = [k for k in ("IMU", "MAG") if not rows[k]]
    if missing:
        raise LogError(f"{path}: needs messages {missing}; found {sorted(seen)}")

    def table(kind: str) -> FloatArray:
        a = np.array(rows[kind], dtype=np.float64).reshape(-1, 1 + len(wanted[kind]))
        return a[np.argsort(a[:, 0], kind="stable")]

    imu, mag, gps, att, pos, sim = (table(k) for k in ("IMU", "MAG", "GPS", "ATT", "XKF1", "SIM"))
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
    truth = _sitl_truth(sim, origin)
    vibration = None
    if vibe:
        v = np.array(vibe, dtype=np.float64)
        vt, metric, clips = _sorted(v[:, 0], v[:, 1:4], v[:, 4])
        vibration = LoggedVibration(vt, metric, clips, "ArduPilot VIBE")
    return FlightLog(
        source=str(path),
        imu_t=imu_t,
        gyro=imu_v[:, 0:3],
        accel=imu_v[:, 3:6],
        vibration=vibration,
        mag_t=mag_t,
        mag=mag_v,
        gps_t=gps_t,
        gps=gps_ned,
        gps_velocity=None,
        autopilot=autopilot,
        truth=truth,
        firmware="ardupilot",
        parameters=params,
        origin=origin,
        warnings=notes,
    )


def _sitl_truth(sim: FloatArray, origin: tuple[float, float, float] | None) -> Reference | None:
    """ArduPilot SITL's ``SIM`` rows (time, Roll, Pitch, Yaw [deg], Lat, Lng, Alt, Q1–Q4) as
    the truth: the quaternion where logged (Q1 is its scalar part), else the Euler angles;
    position in the log's NED about the first GPS fix (``SIM2``'s is about the simulator's
    own home, another origin)."""
    if len(sim) == 0:
        return None
    q_wxyz = sim[:, 7:11]
    if np.all(np.isfinite(q_wxyz)) and np.all(np.abs(np.linalg.norm(q_wxyz, axis=1) - 1) < 1e-3):
        q = _wxyz_to_xyzw(q_wxyz)
    else:
        q = _euler_deg_to_xyzw(sim[:, 1], sim[:, 2], sim[:, 3])
    t, q = _sorted(sim[:, 0], q)
    if origin is None:
        return Reference(t, q)
    ned = geodetic_to_ned(sim[:, 4], sim[:, 5], sim[:, 6], origin)
    pt, pn = _sorted(sim[:, 0], ned)
    return Reference(t, q, pt, pn)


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
