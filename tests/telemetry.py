"""Test-only writers of one simulated flight in the telemetry and robotics formats: a MAVLink
``.tlog`` (pymavlink's own encoder), a ROS 2 bag and a bare MCAP file (rosbags' writers)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pymap3d

from helistate.io.flightlog import FlightLog

#: Boot clock → arrival clock: the UNIX time at boot, and the link's latency.
UNIX_AT_BOOT = 1_700_000_000.0
LATENCY = 0.05


def pressure(log: FlightLog) -> np.ndarray:
    """The standard atmosphere's static pressure [Pa] at the truth's height at each IMU sample
    (ICAO: p₀ (1 − 2.25577e-5 h)^5.25588)."""
    assert log.truth is not None and log.truth.position is not None and log.origin is not None
    down = np.interp(log.imu_t, log.truth.attitude_t, log.truth.position[:, 2])
    return 101_325.0 * (1.0 - 2.25577e-5 * (log.origin[2] - down)) ** 5.25588


def geodetic(log: FlightLog) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    assert log.origin is not None
    n, e, d = log.gps.T
    return pymap3d.ned2geodetic(n, e, d, *log.origin)


def write_tlog(path: Path, log: FlightLog) -> None:
    """HIGHRES_IMU at every IMU sample, GPS_RAW_INT stamped in UTC (as ArduPilot sends it),
    the truth as ATTITUDE_QUATERNION, the autopilot's parameters, heartbeats of the autopilot
    and of a ground station (system 255), each behind its arrival time."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    autopilot = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    records: list[tuple[float, bytes]] = []

    def put(boot: float, msg: object, mav: object = autopilot) -> None:
        records.append((UNIX_AT_BOOT + boot + LATENCY, msg.pack(mav)))  # type: ignore[attr-defined]

    put(0.0, autopilot.heartbeat_encode(2, 3, 0, 0, 4, 3))
    put(0.0, gcs.heartbeat_encode(6, 8, 0, 0, 0, 3), gcs)
    put(0.0, autopilot.system_time_encode(int(UNIX_AT_BOOT * 1e6), 0))
    for k, (name, value) in enumerate(sorted(log.parameters.items())):
        put(0.0, autopilot.param_value_encode(name.encode(), value, 9, len(log.parameters), k))
    for k, t in enumerate(log.imu_t):
        g, a, m = log.gyro[k], log.accel[k], log.mag[k]
        put(t, autopilot.highres_imu_encode(round(t * 1e6), *a, *g, *m, 0, 0, 0, 20.0, 0x1FF))
    static = pressure(log)
    for k in range(0, len(log.imu_t), 4):
        t = float(log.imu_t[k])
        put(t, autopilot.scaled_pressure_encode(round(t * 1e3), static[k] / 100.0, 0.0, 2000))
    lat, lon, alt = geodetic(log)
    for j, t in enumerate(log.gps_t):
        fix = autopilot.gps_raw_int_encode(
            round((UNIX_AT_BOOT + t) * 1e6),
            3,
            round(lat[j] * 1e7),
            round(lon[j] * 1e7),
            round(alt[j] * 1e3),
            80,
            120,
            0,
            0,
            12,
        )
        put(t, fix)
    assert log.truth is not None
    for k in range(0, len(log.truth.attitude_t), 5):
        x, y, z, w = log.truth.quaternion[k]
        t = float(log.truth.attitude_t[k])
        put(t, autopilot.attitude_quaternion_encode(round(t * 1e3), w, x, y, z, 0, 0, 0))
    records.sort(key=lambda r: r[0])
    with path.open("wb") as f:
        for arrival, packet in records:
            f.write(struct.pack(">Q", round(arrival * 1e6)) + packet)


def _enu_flu(q_ned_frd: np.ndarray) -> np.ndarray:
    """Body FLU → ENU quaternions [x, y, z, w] of body FRD → NED ones (REP 103's frames)."""
    from helistate.rotations import conjugate, multiply

    n = len(q_ned_frd)
    ned_from_enu = np.tile([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0], (n, 1))
    flu_from_frd = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return multiply(multiply(conjugate(ned_from_enu), q_ned_frd), conjugate(flu_from_frd))


def write_rosbag(
    path: Path, log: FlightLog, storage: str, imu_topic: str = "/imu/data_raw"
) -> None:
    """The flight as a ROS 2 bag (``storage``: "sqlite3" or "mcap"): sensor_msgs Imu (on
    ``imu_topic``), MagneticField and NavSatFix in REP 103's FLU body and the truth as nav_msgs
    Odometry in ENU, under topic names a robot would use."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Vector3, Quaternion = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    Point, Pose = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Pose"]
    flu = np.array([1.0, -1.0, -1.0])  # FRD ↔ FLU
    zeros = np.zeros(9)

    def header(t: float, frame: str) -> object:
        ns = round(t * 1e9)
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def v3(v: np.ndarray) -> object:
        return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        kinds = {
            imu_topic: "sensor_msgs/msg/Imu",
            "/imu/mag": "sensor_msgs/msg/MagneticField",
            "/gps/fix": "sensor_msgs/msg/NavSatFix",
            "/baro": "sensor_msgs/msg/FluidPressure",
            "/ground_truth/odom": "nav_msgs/msg/Odometry",
        }
        conn = {topic: w.add_connection(topic, kind, typestore=ts) for topic, kind in kinds.items()}
        records: list[tuple[float, str, object]] = []
        for k, t in enumerate(log.imu_t):
            imu = T["sensor_msgs/msg/Imu"](
                header=header(t, "base_link"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.array([-1.0, *zeros[1:]]),
                angular_velocity=v3(log.gyro[k] * flu),
                angular_velocity_covariance=zeros,
                linear_acceleration=v3(log.accel[k] * flu),
                linear_acceleration_covariance=zeros,
            )
            records.append((t, imu_topic, imu))
            field = T["sensor_msgs/msg/MagneticField"](
                header=header(t, "base_link"),
                magnetic_field=v3(log.mag[k] * flu * 1e-4),  # gauss → tesla
                magnetic_field_covariance=zeros,
            )
            records.append((t, "/imu/mag", field))
        static = pressure(log)
        for k in range(0, len(log.imu_t), 4):
            t = float(log.imu_t[k])
            baro = T["sensor_msgs/msg/FluidPressure"](
                header=header(t, "base_link"), fluid_pressure=float(static[k]), variance=0.0
            )
            records.append((t, "/baro", baro))
        lat, lon, alt = geodetic(log)
        for j, t in enumerate(log.gps_t):
            fix = T["sensor_msgs/msg/NavSatFix"](
                header=header(t, "gps"),
                status=T["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
                latitude=float(lat[j]),
                longitude=float(lon[j]),
                altitude=float(alt[j]),
                position_covariance=zeros,
                position_covariance_type=0,
            )
            records.append((t, "/gps/fix", fix))
        assert log.truth is not None and log.truth.position is not None
        q = _enu_flu(log.truth.quaternion)
        for k in range(0, len(log.truth.attitude_t), 5):
            t = float(log.truth.attitude_t[k])
            n, e, d = log.truth.position[k]
            pose = T["geometry_msgs/msg/PoseWithCovariance"](
                pose=Pose(
                    position=Point(x=float(e), y=float(n), z=float(-d)),
                    orientation=Quaternion(x=q[k, 0], y=q[k, 1], z=q[k, 2], w=q[k, 3]),
                ),
                covariance=np.zeros(36),
            )
            twist = T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=v3(np.zeros(3)), angular=v3(np.zeros(3))),
                covariance=np.zeros(36),
            )
            odom = T["nav_msgs/msg/Odometry"](
                header=header(t, "odom"), child_frame_id="base_link", pose=pose, twist=twist
            )
            records.append((t, "/ground_truth/odom", odom))
        records.sort(key=lambda r: r[0])
        for t, topic, msg in records:
            c = conn[topic]
            w.write(c, round(t * 1e9), ts.serialize_cdr(msg, c.msgtype))
