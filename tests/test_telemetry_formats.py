"""One simulated flight written as a MAVLink telemetry log, a ROS 2 bag and a bare MCAP file
replays to the estimate of the same flight given to replay directly, within the formats'
round-off: the tlog's float32 IMU values and GPS in 1e-7 degrees and millimetres; the bags'
float64 values and nanosecond stamps. Bounds 2× what was measured."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from helistate import rotations
from helistate.io import FlightLog, Instances, LogError, PseudoConfig, read_log
from helistate.io.flightlog import Barometer
from helistate.replay import ReplayResult, replay
from helistate.synthetic import synthetic_flight_log, synthetic_recording

sys.path.insert(0, str(Path(__file__).parent))
from telemetry import pressure, write_rosbag, write_tlog

ORIGIN = (47.3977, 8.5456, 488.0)
NO_DECLINATION = PseudoConfig(declination_deg=0.0)


@pytest.fixture(scope="module")
def direct() -> tuple[object, ReplayResult]:
    rec = synthetic_recording(seed=4, duration=40.0, gyro_rate=400.0, trajectory="manoeuvring")
    # 40 Hz: four IMU samples to each 10 Hz compass window, whose mean stamp then falls
    # between two samples, and fixes between samples, as on a real vehicle. A sample stamped
    # on an IMU sample is fused there or a sample later as its last bit is rounded (the
    # formats keep nanoseconds or microseconds, not doubles), which moves the estimate by a
    # sample's motion: a tie, not a difference of the formats.
    log = synthetic_flight_log(rec, imu_rate=40.0, origin=ORIGIN)
    log = dataclasses.replace(log, gps_t=log.gps_t + 0.005)
    # The barometer the formats carry (every fourth IMU sample), so that both replays fuse it.
    baro = Barometer(log.imu_t[::4], pressure(log)[::4], None, None, "synthetic")
    log = dataclasses.replace(log, baro=baro)
    return log, replay(log)


def assert_barometer(got: FlightLog, flight: FlightLog, pa: float) -> None:
    assert got.baro is not None and len(got.baro.t) == len(flight.imu_t[::4])
    assert np.abs(got.baro.pressure - pressure(flight)[::4]).max() < pa


def assert_same_estimate(
    a: ReplayResult, b: ReplayResult, attitude_deg: float, position_m: float
) -> None:
    """The same estimate from 5 s on: float32 sensor values may move the filter's start by
    a sample (an inclinometer window's mean at the edge of its gate), not what follows."""
    ta, ia, ib = np.intersect1d(
        np.round(a.attitude.t, 6), np.round(b.attitude.t, 6), return_indices=True
    )
    late = ta >= 5.0
    assert late.sum() > 0.8 * np.sum(b.attitude.t >= 5.0)
    qa, qb = a.attitude.quaternion[ia[late]], b.attitude.quaternion[ib[late]]
    angle = np.degrees(np.linalg.norm(rotations.attitude_error(qa, qb), axis=1))
    assert angle.max() < attitude_deg, angle.max()
    assert a.estimate.position is not None and b.estimate.position is not None
    pa, pb = np.round(a.estimate.t, 6), np.round(b.estimate.t, 6)
    tp, ja, jb = np.intersect1d(pa, pb, return_indices=True)
    keep = tp >= 5.0
    off = np.abs(a.estimate.position[ja[keep]] - b.estimate.position[jb[keep]])
    assert off.max() < position_m, off.max()


def test_a_tlog_replays_to_the_flights_estimate(tmp_path: Path, direct: tuple) -> None:
    log, want = direct
    path = tmp_path / "flight.tlog"
    write_tlog(path, log)
    got_log = read_log(path)
    assert got_log.firmware == "ardupilot" and got_log.parameters["COMPASS_AUTODEC"] == 0.0
    assert got_log.sensors["imu"].startswith("HIGHRES_IMU, instance 0")
    # GPS stamped in UTC: put on the boot clock through the arrival times.
    assert np.allclose(got_log.gps_t, log.gps_t, atol=1e-6)
    assert got_log.autopilot is not None and "ATTITUDE_QUATERNION" in got_log.autopilot.name
    assert_barometer(got_log, log, pa=0.01)  # float32 hPa
    # float32 IMU values and GPS in 1e-7° and mm: measured 6.3e-7° and 5.8 mm.
    assert_same_estimate(replay(got_log), want, attitude_deg=1.3e-6, position_m=0.012)
    # A GPS instance the telemetry does not hold is said, not read as no GPS.
    with pytest.raises(
        LogError, match=r"GPS instance 1: not in the log \(instances logged: \[0\]\)"
    ):
        read_log(path, Instances(gps=1))


def test_a_ros2_bag_replays_to_the_flights_estimate(tmp_path: Path, direct: tuple) -> None:
    log, _ = direct
    bag = tmp_path / "flight"
    write_rosbag(bag, log, "sqlite3")
    got_log = read_log(bag)
    assert got_log.sensors["imu"] == "/imu/data_raw (sensor_msgs/msg/Imu)"
    assert_barometer(got_log, log, pa=1e-9)
    assert got_log.autopilot is not None
    assert got_log.autopilot.name == "nav_msgs/msg/Odometry on /ground_truth/odom"
    # REP 103's FLU body and ENU world back to FRD and NED.
    assert np.allclose(got_log.accel, log.accel, atol=1e-12)
    ref = got_log.autopilot
    angle = rotations.attitude_error(ref.quaternion, log.truth.quaternion[::5])
    assert np.abs(angle).max() < 1e-9
    # A bag holds no declination: the model's at the fix would be used, where the simulated
    # field has none; the flight's own 0 for the comparison.
    got = replay(got_log, pseudo=NO_DECLINATION)
    assert got.metrics["heading"]["declination_source"] == "given (--declination)"
    # NavSatFix is stamped at the fix: no delay, where the direct flight's log (ArduPilot's
    # parameters) assumed the u-blox driver's 120 ms; the same delay for the comparison.
    assert got.metrics["delays"]["gps_s"] == 0.0
    assert got.metrics["barometer"]["delay_s"] == 0.0
    # float64 throughout, stamps in nanoseconds: measured 9.5e-14° and 1.6e-9 m.
    same = replay(log, gps_delay=0.0, baro_delay=0.0)
    assert_same_estimate(got, same, attitude_deg=2e-13, position_m=4e-9)


def test_a_bare_mcap_file_replays_to_the_flights_estimate(tmp_path: Path, direct: tuple) -> None:
    log, want = direct
    write_rosbag(tmp_path / "bag", log, "mcap")
    (mcap,) = (tmp_path / "bag").glob("*.mcap")
    bare = tmp_path / "flight.mcap"
    mcap.rename(bare)
    got = read_log(bare)
    assert got.sensors["gps"] == "/gps/fix (sensor_msgs/msg/NavSatFix)"
    named = read_log(bare, Instances(topics={"imu": "/imu/data_raw"}))
    assert np.array_equal(named.gyro, got.gyro)
    with pytest.raises(LogError, match=r"topic '/nope' \(imu\): not in the bag"):
        read_log(bare, Instances(topics={"imu": "/nope"}))
    delay = want.metrics["delays"]["gps_s"]
    baro_delay = want.metrics["barometer"]["delay_s"]
    # As the ROS 2 bag: measured 1.4e-13° and 1.7e-9 m.
    got_estimate = replay(got, pseudo=NO_DECLINATION, gps_delay=delay, baro_delay=baro_delay)
    assert_same_estimate(got_estimate, want, attitude_deg=3e-13, position_m=4e-9)
