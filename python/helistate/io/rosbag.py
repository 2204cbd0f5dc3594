"""ROS bags (ROS 2 bag folders with sqlite3 or MCAP storage, bare ``.mcap`` files, ROS 1
``.bag``) into a :class:`FlightLog`, through ``rosbags`` (no ROS installation needed).

Topics, by kind (:data:`TYPES`): the IMU (``sensor_msgs/msg/Imu``), GPS
(``sensor_msgs/msg/NavSatFix``), magnetometer (``sensor_msgs/msg/MagneticField``), barometer
(``sensor_msgs/msg/FluidPressure``) and the
reference (``nav_msgs/msg/Odometry`` or ``geometry_msgs/msg/PoseStamped``). Each kind's topic
is the one named in ``Instances.topics`` (e.g. ``{"imu": "/mavros/imu/data_raw"}``), else the
``Instances``-th topic of its type in name order (default the first: a name with the kind in
it, such as ``/imu/data``, sorts first among equals).

Frames as REP 103 says ROS keeps them: body x forward, y left, z up (FLU), world east, north,
up (ENU); a frame whose id ends in ``_frd``/``_ned`` (REP 103's suffixes) is taken as it is.
Everything becomes docs/DESIGN.md §3's FRD body and NED world. Times are each message's
``header.stamp`` (its measurement time), the bag's record time where a stamp is zero.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from helistate._arrays import FloatArray
from helistate.io.flightlog import Barometer, FlightLog, Instances, Reference, sorted_by_time
from helistate.io.geodesy import geodetic_to_ned

#: The message types of each kind, ROS 2 names (ROS 1's are the same without ``msg/``).
TYPES: dict[str, tuple[str, ...]] = {
    "imu": ("sensor_msgs/msg/Imu",),
    "gps": ("sensor_msgs/msg/NavSatFix",),
    "mag": ("sensor_msgs/msg/MagneticField",),
    "baro": ("sensor_msgs/msg/FluidPressure",),
    "reference": ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"),
}

#: FLU → FRD and ENU → NED as quaternions [x, y, z, w]: 180° about x, and the swap of the
#: horizontal axes with the vertical flipped.
_FRD_FROM_FLU = np.array([1.0, 0.0, 0.0, 0.0])
_NED_FROM_ENU = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])


class RosbagError(ValueError):
    """A bag without what a replay needs (the message is the reason)."""


def _normal(msgtype: str) -> str:
    """A ROS 1 type name in ROS 2's form (``sensor_msgs/Imu`` → ``sensor_msgs/msg/Imu``)."""
    package, _, name = msgtype.partition("/")
    return msgtype if "/msg/" in msgtype else f"{package}/msg/{name}"


def _choose(connections: list[Any], kind: str, chosen: Instances) -> str | None:
    """The topic of ``kind``: named, else the n-th of its types in name order."""
    named = (chosen.topics or {}).get(kind)
    topics = sorted(
        {c.topic for c in connections if _normal(c.msgtype) in TYPES[kind]},
        key=lambda t: (kind not in t.lower(), t),
    )
    if named is not None:
        if named not in {c.topic for c in connections}:
            raise RosbagError(
                f"topic {named!r} ({kind}): not in the bag (topics of its types: {topics})"
            )
        return named
    n = getattr(chosen, kind, None) if kind != "reference" else None
    n = n or 0
    if not topics:
        return None
    if n >= len(topics):
        raise RosbagError(f"{kind} instance {n}: not in the bag (topics of its types: {topics})")
    return str(topics[n])


def _stamp(msg: Any, recorded_ns: int) -> float:
    s = msg.header.stamp
    t = float(s.sec) + float(s.nanosec) * 1e-9
    return t if t > 0 else recorded_ns * 1e-9


def _is_frd(frame_id: str) -> bool:
    return frame_id.lower().endswith(("_frd", "_ned"))


def _flu_to_frd(v: FloatArray, frames: list[str]) -> FloatArray:
    flip = np.array([0.0 if _is_frd(f) else 1.0 for f in frames])[:, None]
    out: FloatArray = v * (1.0 - 2.0 * flip * np.array([0.0, 1.0, 1.0]))
    return out


def _ned_quaternion(q: FloatArray, worlds: list[str], bodies: list[str]) -> FloatArray:
    """Body FRD → NED quaternions of body → world ones: ``q_ned_enu ⊗ q ⊗ q_flu_frd``, each
    factor left out where its frame is already NED (world) or FRD (body)."""
    from helistate.rotations import multiply

    n = len(q)
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    world = np.array([identity if _is_frd(f) else _NED_FROM_ENU for f in worlds]).reshape(n, 4)
    body = np.array([identity if _is_frd(f) else _FRD_FROM_FLU for f in bodies]).reshape(n, 4)
    out: FloatArray = multiply(multiply(world, q), body)
    return out


def read_rosbag(path: str | os.PathLike[str], sensors: Instances | None = None) -> FlightLog:
    """Reads a ROS bag as the module docstring says."""
    from rosbags.highlevel import AnyReader

    chosen = sensors or Instances()
    try:
        reader = AnyReader([Path(path)])
        reader.open()
    except Exception as e:
        raise RosbagError(f"cannot open as a ROS bag ({type(e).__name__}: {e})") from None
    try:
        conns = list(reader.connections)
        topic = {kind: _choose(conns, kind, chosen) for kind in TYPES}
        if topic["imu"] is None:
            found = sorted({f"{c.topic} ({c.msgtype})" for c in conns})
            raise RosbagError(f"needs a sensor_msgs/Imu topic; found {found}")
        rows: dict[str, list[tuple[Any, int]]] = {k: [] for k in TYPES}
        by_topic = {t: k for k, t in topic.items() if t is not None}
        wanted = [c for c in conns if c.topic in by_topic]
        for conn, recorded, raw in reader.messages(connections=wanted):
            rows[by_topic[conn.topic]].append((reader.deserialize(raw, conn.msgtype), recorded))
        types = {by_topic[c.topic]: _normal(c.msgtype) for c in wanted}
    except RosbagError:
        raise
    except Exception as e:
        raise RosbagError(f"corrupt ROS bag ({type(e).__name__}: {e})") from None
    finally:
        reader.close()
    return _flight_log(str(path), rows, topic, types)


def _flight_log(
    path: str,
    rows: dict[str, list[tuple[Any, int]]],
    topic: dict[str, str | None],
    types: dict[str, str],
) -> FlightLog:
    imu = rows["imu"]
    t = np.array([_stamp(m, r) for m, r in imu])
    frames = [m.header.frame_id for m, _ in imu]
    gyro = _flu_to_frd(
        np.array(
            [(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z) for m, _ in imu]
        ),
        frames,
    )
    accel = _flu_to_frd(
        np.array(
            [
                (m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z)
                for m, _ in imu
            ]
        ),
        frames,
    )
    t, gyro, accel = sorted_by_time(t, gyro, accel)
    mag_t, mag = np.zeros(0), np.zeros((0, 3))
    if rows["mag"]:
        mm = rows["mag"]
        mag_t = np.array([_stamp(m, r) for m, r in mm])
        mag = _flu_to_frd(
            np.array([(m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z) for m, _ in mm]),
            [m.header.frame_id for m, _ in mm],
        )
        mag_t, mag = sorted_by_time(mag_t, mag)
    gps_t, gps = np.zeros(0), np.zeros((0, 3))
    origin: tuple[float, float, float] | None = None
    fixes = [
        (m, r)
        for m, r in rows["gps"]
        if m.status.status >= 0 and math.isfinite(m.latitude) and math.isfinite(m.longitude)
    ]
    if fixes:
        lat = np.array([m.latitude for m, _ in fixes])
        lon = np.array([m.longitude for m, _ in fixes])
        alt = np.array([m.altitude for m, _ in fixes])
        origin = (float(lat[0]), float(lon[0]), float(alt[0]))
        gps_t, gps = sorted_by_time(
            np.array([_stamp(m, r) for m, r in fixes]), geodetic_to_ned(lat, lon, alt, origin)
        )
    baro = None
    if rows["baro"]:
        bt = np.array([_stamp(m, r) for m, r in rows["baro"]])
        bp = np.array([m.fluid_pressure for m, _ in rows["baro"]])
        bt, bp = sorted_by_time(bt, bp)
        baro = Barometer(bt, bp, None, None, f"ROS FluidPressure on {topic['baro']}")
    return FlightLog(
        source=path,
        baro=baro,
        imu_t=t,
        gyro=gyro,
        accel=accel,
        mag_t=mag_t,
        mag=mag,
        gps_t=gps_t,
        gps=gps,
        gps_velocity=None,
        autopilot=_reference(rows["reference"], topic["reference"], types.get("reference")),
        firmware="ros",
        origin=origin,
        sensors={k: f"{v} ({types.get(k, '?')})" for k, v in topic.items() if v is not None},
    )


def _reference(
    rows: list[tuple[Any, int]], topic: str | None, msgtype: str | None
) -> Reference | None:
    if not rows or topic is None:
        return None
    odometry = msgtype == "nav_msgs/msg/Odometry"
    poses = [m.pose.pose if odometry else m.pose for m, _ in rows]
    frames = [m.header.frame_id for m, _ in rows]
    bodies = [m.child_frame_id if odometry else "" for m, _ in rows]
    t = np.array([_stamp(m, r) for m, r in rows])
    q = np.array(
        [(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w) for p in poses]
    )
    q = _ned_quaternion(q, frames, bodies)
    p = np.array([(p.position.x, p.position.y, p.position.z) for p in poses])
    ned = np.where(
        np.array([_is_frd(f) for f in frames])[:, None], p, p[:, [1, 0, 2]] * [1.0, 1.0, -1.0]
    )
    at, q, ned = sorted_by_time(t, q, ned)
    return Reference(at, q, at, ned, name=f"{msgtype} on {topic}")
