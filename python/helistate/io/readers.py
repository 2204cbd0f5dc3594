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
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from helistate._arrays import FloatArray
from helistate.io._pymavlink import close as close_connection
from helistate.io.dataflash import (
    DataFlashError,
    flight_log,
    read_messages,
    read_messages_pymavlink,
)
from helistate.io.flightlog import (
    Barometer,
    FlightLog,
    Instances,
    LoggedVibration,
    Reference,
    covers_periods,
)
from helistate.io.flightlog import sorted_by_time as _sorted
from helistate.io.geodesy import geodetic_to_ned
from helistate.io.sanity import sanitise

_US = 1e-6


class LogError(ValueError):
    """A log that cannot be used: unreadable, truncated, or missing a needed topic."""


def _wxyz_to_xyzw(q: FloatArray) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(q[:, [1, 2, 3, 0]])
    return out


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
    "vehicle_air_data": ["timestamp", "baro_pressure_pa", "baro_alt_meter", "baro_temp_celcius"],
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


Reader = Callable[[str | os.PathLike[str], Instances | None], FlightLog]


#: The per-instance topics a chosen ULog instance is read from, and their fields.
_ULOG_INSTANCE_TOPICS: dict[str, list[str]] = {
    "vehicle_imu": [
        "timestamp",
        *_xyz("delta_angle"),
        *_xyz("delta_velocity"),
        "delta_angle_dt",
        "delta_velocity_dt",
    ],
    "sensor_mag": ["timestamp", "x", "y", "z"],
    "sensor_gps": _ULOG_TOPICS["sensor_gps"],
}
#: Instances of a kind a ULog may hold (PX4's uORB multi-instance limit is 4 for sensors).
_ULOG_MAX_INSTANCES = 4


def _ulog_request(sensors: Instances | None) -> dict[str, list[str]]:
    """The topics to read: the defaults and, for each chosen instance, every instance of its
    per-instance topic (to name what the log holds if the one chosen is absent)."""
    request = dict(_ULOG_TOPICS)
    if sensors is None:
        return request
    for kind, topic in (("imu", "vehicle_imu"), ("mag", "sensor_mag"), ("gps", "sensor_gps")):
        if getattr(sensors, kind) is not None:
            for n in range(_ULOG_MAX_INSTANCES):
                request[topic if n == 0 else f"{topic}/{n}"] = _ULOG_INSTANCE_TOPICS[topic]
    return request


def _ulog_instance(
    path: str | os.PathLike[str], topics: dict[str, Any], topic: str, n: int
) -> dict[str, FloatArray]:
    key = topic if n == 0 else f"{topic}/{n}"
    if key not in topics:
        have = sorted(int(k.partition("/")[2] or 0) for k in topics if k.partition("/")[0] == topic)
        raise LogError(f"{path}: {topic} instance {n}: not in the log (instances logged: {have})")
    out: dict[str, FloatArray] = topics[key]
    return out


def _sane(reader: Reader) -> Reader:
    """``reader`` on a regular file of bounded size, whose log has its corrupt samples and
    stamps repaired and stated (:func:`helistate.io.sanity.sanitise`), and whose missing
    field is a :class:`LogError`."""

    @functools.wraps(reader)
    def read(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
        _check_log_file(path)
        try:
            log = reader(path, sensors)
        except KeyError as e:  # a topic whose format lost a field we read
            raise LogError(f"{path}: corrupt or unsupported log: field {e} missing") from None
        return sanitise(log)

    return read


@_sane
def read_ulog(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads ``sensor_combined`` (IMU), ``vehicle_magnetometer`` (or the magnetometer fields of
    ``sensor_combined``), ``vehicle_gps_position``/``sensor_gps`` (3-D fixes only), EKF2's
    ``vehicle_attitude``/``vehicle_local_position`` and, in SITL logs, the ground truth, with
    PX4's own parser (crate ``px4-ulog``, in the native module). A log cut inside a message
    (power lost while logging) is read up to the cut, with a warning."""
    from helistate import _native

    try:
        topics, parameters, problem, short = _native.read_ulog_topics(
            str(path), _ulog_request(sensors)
        )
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
    chosen = sensors or Instances()
    sources = {
        "imu": "sensor_combined (PX4's selected IMU)",
        "mag": "vehicle_magnetometer (PX4's selected magnetometer, calibrated)",
        "gps": "vehicle_gps_position (PX4's selected or blended receiver)",
    }
    t = sc["timestamp"] * _US
    gyro = np.column_stack([sc[f"gyro_rad[{i}]"] for i in range(3)])
    accel = np.column_stack([sc[f"accelerometer_m_s2[{i}]"] for i in range(3)])
    # PX4's bits: 1 x, 2 y, 4 z (sensor_combined.msg ACCELEROMETER_CLIPPING_*), body axes.
    bits = sc.get("accelerometer_clipping", np.zeros(len(t))).astype(np.int64)
    has_clip_flags = "accelerometer_clipping" in sc
    integrated = False
    if chosen.imu is not None:
        vi = _ulog_instance(path, topics, "vehicle_imu", chosen.imu)
        # Delta angle and velocity over each interval [µs]: their mean rates, stamped at
        # the interval's middle.
        da, dv = vi["delta_angle_dt"] * _US, vi["delta_velocity_dt"] * _US
        ok = (da > 0) & (dv > 0)
        t = vi["timestamp"][ok] * _US - 0.5 * da[ok]
        gyro = np.column_stack([vi[f"delta_angle[{i}]"][ok] for i in range(3)]) / da[ok, None]
        accel = np.column_stack([vi[f"delta_velocity[{i}]"][ok] for i in range(3)]) / dv[ok, None]
        bits, has_clip_flags = np.zeros(len(t), np.int64), False
        integrated = covers_periods(t, da[ok])
        sources["imu"] = f"vehicle_imu instance {chosen.imu} (chosen; delta angles and velocities)"
    flags = np.column_stack([(bits >> i) & 1 for i in range(3)]).astype(np.float64)
    t, gyro, accel, flags = _sorted(t, gyro, accel, flags)
    clipped = flags > 0 if has_clip_flags else None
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

    if chosen.mag is not None:
        sm = _ulog_instance(path, topics, "sensor_mag", chosen.mag)
        mag_t = sm["timestamp"] * _US
        mag = np.column_stack([sm["x"], sm["y"], sm["z"]])
        sources["mag"] = f"sensor_mag instance {chosen.mag} (chosen; not calibrated by PX4)"
    elif "vehicle_magnetometer" in topics:
        vm = topics["vehicle_magnetometer"]
        mag_t = vm["timestamp"] * _US
        mag = np.column_stack([vm[f"magnetometer_ga[{i}]"] for i in range(3)])
    elif "magnetometer_ga[0]" in sc:
        sources["mag"] = "sensor_combined's magnetometer"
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
    if chosen.gps is not None:
        g = _ulog_instance(path, topics, "sensor_gps", chosen.gps)
        sources["gps"] = f"sensor_gps instance {chosen.gps} (chosen)"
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

    baro = None
    air = topics.get("vehicle_air_data")
    if air is not None and "baro_pressure_pa" in air:
        bt, bv = _sorted(
            air["timestamp"] * _US,
            np.column_stack(
                [
                    air["baro_pressure_pa"],
                    air.get("baro_alt_meter", air["baro_pressure_pa"] * np.nan),
                    air.get("baro_temp_celcius", air["baro_pressure_pa"] * np.nan),
                ]
            ),
        )
        baro = Barometer(bt, bv[:, 0], bv[:, 1], bv[:, 2], "PX4 vehicle_air_data")

    return FlightLog(
        source=str(path),
        baro=baro,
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
        sensors=sources,
        imu_integrated=integrated,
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


def _quiet(reader: Reader) -> Reader:
    """``reader`` with pymavlink's prints (a "bad header" line per corrupt byte skipped)
    captured and summed up into one of the log's warnings."""

    @functools.wraps(reader)
    def read(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
        with _captured_output() as chatter:
            log = reader(path, sensors)
        lines = chatter.getvalue().splitlines()
        skipped = sum(1 for line in lines if line.startswith("bad header"))
        if not skipped:
            return log
        note = f"{Path(path).name}: {skipped} corrupt bytes skipped (bad message headers)"
        return dataclasses.replace(log, warnings=(*log.warnings, note))

    return read


@_sane
@_quiet
def read_px4log(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads ``IMU`` (accelerometer, gyro, magnetometer), ``GPS`` (3-D fixes), and the onboard
    ``ATT``/``LPOS``. Time comes from the latest ``TIME.StartTime`` [µs] before each message,
    as sdlog2 stamps message groups rather than messages."""
    from pymavlink import mavutil

    try:
        m = mavutil.mavlink_connection(str(path))
    except Exception as e:
        raise LogError(f"{path}: cannot open as a px4log ({type(e).__name__}: {e})") from None
    imu_kind = _px4log_imu(sensors)
    rows: dict[str, list[tuple[float, tuple[float, ...]]]] = {
        k: [] for k in ("IMU", "GPS", "ATT", "LPOS", "SENS")
    }
    fields = {
        "IMU": ("GyroX", "GyroY", "GyroZ", "AccX", "AccY", "AccZ", "MagX", "MagY", "MagZ"),
        "GPS": ("Fix", "Lat", "Lon", "Alt", "VelN", "VelE", "VelD", "GPSTime"),
        "ATT": ("qx", "qy", "qz", "qw", "Roll", "Pitch", "Yaw"),
        "LPOS": ("X", "Y", "Z"),
        "SENS": ("BaroPres", "BaroAlt", "BaroTemp"),
    }
    instances: set[str] = set()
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
            elif kind.startswith("IMU") and kind[3:] in ("", "1", "2"):
                instances.add(kind)
                if kind == imu_kind and now is not None:
                    rows["IMU"].append((now, tuple(getattr(msg, f) for f in fields["IMU"])))
            elif kind in rows and now is not None:
                rows[kind].append((now, tuple(getattr(msg, f) for f in fields[kind])))
    except Exception as e:
        raise LogError(f"{path}: corrupt px4log ({type(e).__name__}: {e})") from None
    finally:
        close_connection(m)
    notes = _truncation(path, getattr(m, "remaining", 0))
    if not rows["IMU"]:
        if imu_kind not in instances and instances:
            have = sorted(int(k[3:] or 0) for k in instances)
            raise LogError(
                f"{path}: IMU instance {imu_kind[3:] or 0}: not in the log "
                f"(instances logged: {have})"
            )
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
    st, sens = table("SENS")
    # sdlog2's SENS: pressure in mbar.
    baro = (
        Barometer(st, sens[:, 0] * 100.0, sens[:, 1], sens[:, 2], "PX4 sdlog2 SENS")
        if len(st)
        else None
    )
    autopilot = None
    if len(at):
        q, how = att[:, 0:4], "ATT quaternion"
        if not np.any(np.linalg.norm(q, axis=1) > 0.5):
            # Early sdlog2 firmware logged ATT's quaternion fields as zeros and filled only
            # the Euler angles [rad].
            from helistate.rotations import from_euler

            q, how = from_euler(att[:, 4:7]), "ATT Euler angles; its quaternion fields are zero"
        autopilot = Reference(
            at,
            q,
            pt if len(pt) else None,
            pos if len(pt) else None,
            name=f"PX4 onboard estimator ({how}; position LPOS)",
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
        baro=baro,
        sensors={
            "imu": f"{imu_kind} ({'chosen' if _px4log_imu(sensors) != 'IMU' else 'the first'})"
        },
    )


def _px4log_imu(sensors: Instances | None) -> str:
    """sdlog2's message of IMU instance n: ``IMU``, ``IMU1``, ``IMU2``."""
    n = 0 if sensors is None or sensors.imu is None else sensors.imu
    return "IMU" if n == 0 else f"IMU{n}"


# ---------------------------------------------------------------- ArduPilot DataFlash (.bin)


@_sane
def read_dataflash(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads an ArduPilot DataFlash log of any generation (:mod:`helistate.io.dataflash`):
    the IMU (``IMT`` where logged, else ``IMU``), ``MAG``, ``GPS`` (3-D fixes) of the chosen
    ``sensors`` (default: the ones the autopilot used), the autopilot's estimate (the EKF it
    flew with) and, in SITL logs, the simulator's ``SIM`` as the truth."""
    try:
        messages, params, trailing, skipped = read_messages(path)
        log = flight_log(path, messages, params, sensors or Instances())
    except DataFlashError as e:
        raise LogError(f"{path}: {e}") from None
    notes = _truncation(path, trailing)
    if skipped:
        notes += (f"{Path(path).name}: {skipped} corrupt bytes skipped (no message started there)",)
    return dataclasses.replace(log, warnings=notes)


@_sane
def read_dataflash_text(
    path: str | os.PathLike[str], sensors: Instances | None = None
) -> FlightLog:
    """Reads an ArduPilot DataFlash log in its text form (``.log``, as Mission Planner writes
    it from a ``.bin``: one comma-separated line per message, values already scaled) through
    pymavlink's ``DFReader_text``, into the same messages as :func:`read_dataflash`."""
    with Path(path).open("rb") as f:
        head = f.read(64)
    if not head.lstrip().startswith(b"FMT,"):
        raise LogError(f"{path}: not a DataFlash text log (its first line is not a FMT message)")
    with _captured_output():
        try:
            messages, params, _ = read_messages_pymavlink(path)
            return flight_log(path, messages, params, sensors or Instances())
        except DataFlashError as e:
            raise LogError(f"{path}: {e}") from None


@_sane
def read_tlog(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads a MAVLink telemetry log (:mod:`helistate.io.tlog`)."""
    from helistate.io import tlog

    with _captured_output():  # pymavlink reports bad packets on stdout
        try:
            return tlog.read_tlog(path, sensors)
        except tlog.TlogError as e:
            raise LogError(f"{path}: {e}") from None


@_sane
def read_rosbag_file(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads a bare MCAP file or a ROS 1 bag (:mod:`helistate.io.rosbag`)."""
    return _rosbag(path, sensors)


def _rosbag(path: str | os.PathLike[str], sensors: Instances | None) -> FlightLog:
    from helistate.io import rosbag

    try:
        return rosbag.read_rosbag(path, sensors)
    except rosbag.RosbagError as e:
        raise LogError(f"{path}: {e}") from None


_READERS: dict[str, Reader] = {
    ".ulg": read_ulog,
    ".px4log": read_px4log,
    ".bin": read_dataflash,
    ".tlog": read_tlog,
    ".log": read_dataflash_text,
    ".mcap": read_rosbag_file,
    ".bag": read_rosbag_file,
}


def read_log(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads a log by its extension (.ulg, .px4log, .bin, .log, .tlog, .mcap, .bag) or, for a
    folder, as a ROS 2 bag; ``sensors`` chooses the IMU, GPS
    and magnetometer instance where the log holds several (default: the ones the autopilot
    used, where the log says so, else the first)."""
    p = Path(path)
    if not p.exists():
        raise LogError(f"{path}: no such file")
    if p.is_dir():
        # A ROS 2 bag is a folder: metadata.yaml beside its sqlite3 or MCAP storage.
        if not (p / "metadata.yaml").is_file():
            raise LogError(f"{path}: a folder, but not a ROS 2 bag (no metadata.yaml in it)")
        return sanitise(_rosbag(p, sensors))
    reader = _READERS.get(p.suffix.lower())
    if reader is None:
        raise LogError(f"{path}: unknown log type {p.suffix!r} (readable: {sorted(_READERS)})")
    return reader(p, sensors)
