"""Log readers on inputs the tests make themselves (no ../shared/data needed): truncated CSV,
missing and unknown files, and the DataFlash reader on a log in the documented binary layout."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate import rotations
from helistate.io import read_log
from helistate.io.readers import LogError
from helistate.replay import replay


def truncated(src: Path, tmp: Path, fraction: float) -> Path:
    data = src.read_bytes()
    out = tmp / src.name
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


def test_truncated_csv_names_the_line(tmp_path: Path) -> None:
    log = helistate.synthetic_recording(seed=1, duration=1.0).sensor_log()
    full = tmp_path / "log.csv"
    log.to_csv(full)
    cut = tmp_path / "cut"
    cut.mkdir()
    with pytest.raises(ValueError, match=r"log\.csv:\d+"):
        helistate.SensorLog.from_csv(truncated(full, cut, 0.5))


def test_reader_errors_for_missing_and_unknown(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "nope.ulg")
    p = tmp_path / "x.csv"
    p.write_bytes(b"\0")
    with pytest.raises(LogError, match="unknown log type"):
        read_log(p)
    # A ROS 1 bag that is not one: its reader's reason, in one line.
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"\0")
    with pytest.raises(LogError, match="cannot open as a ROS bag"):
        read_log(bag)
    with pytest.raises(LogError, match="a folder, but not a ROS 2 bag"):
        read_log(tmp_path)
    q = tmp_path / "garbage.ulg"
    q.write_bytes(b"not a ulog at all")
    with pytest.raises(LogError, match="not a complete ULog"):
        read_log(q)


def test_dataflash_reader_round_trip_and_replay(tmp_path: Path) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from dataflash import write_synthetic

    rec = helistate.synthetic_recording(seed=5, duration=20.0)
    path = tmp_path / "flight.bin"
    write_synthetic(path, rec)
    log = read_log(path)
    assert len(log.imu_t) == len(rec.gyro_t) and len(log.gps_t) == len(rec.gps_t)
    assert np.allclose(log.gyro, rec.gyro, atol=1e-6)  # float32 in the log
    # GPS back in NED about the first fix, to the precision of 1e-7° (1 cm) and a sphere model.
    assert np.allclose(log.gps - log.gps[0], rec.gps - rec.gps[0], atol=0.3)
    assert log.autopilot is not None  # ATT (degrees) back to quaternions
    d = rotations.attitude_error(rec.truth_quaternion, log.autopilot.quaternion)
    assert np.abs(d).max() < 1e-5
    # The reader feeds a replay end to end. (Accuracy is not asserted: this synthetic flight
    # accelerates at a few m/s², which accelerometer-derived tilt cannot tell from gravity.)
    r = replay(log)
    assert "vs_autopilot" in r.metrics and np.all(np.isfinite(r.estimate.quaternion))
    # No GPS_DELAY_MS in this log: ArduPilot's driver default, and said so.
    assert r.metrics["delays"]["gps_s"] == 0.12
    assert "driver default" in r.metrics["delays"]["gps_source"]
    cut = tmp_path / "cut.bin"
    cut.write_bytes(path.read_bytes()[:-5])  # every message is longer than 5 bytes
    short = read_log(cut)
    assert any("truncated inside its last message" in w for w in short.warnings)
    assert len(short.gps_t) == len(log.gps_t) - 1  # GPS messages come last


@pytest.mark.parametrize(
    ("params", "delay", "source"),
    [
        ({"GPS_DELAY_MS": 0.0}, 0.12, "GPS_DELAY_MS = 0 in the log"),
        ({"GPS_DELAY_MS": 220.0}, 0.22, "GPS_DELAY_MS = 220 ms in the log"),
        ({"GPS_DELAY_MS": 50.0, "GPS1_DELAY_MS": 80.0}, 0.08, "GPS1_DELAY_MS = 80 ms"),
    ],
)
def test_dataflash_gps_delay_parameters(
    tmp_path: Path, params: dict[str, float], delay: float, source: str
) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from dataflash import write_synthetic

    from helistate.replay import log_gps_delay

    path = tmp_path / "flight.bin"
    write_synthetic(path, helistate.synthetic_recording(seed=5, duration=2.0), params=params)
    log = read_log(path)
    assert log.firmware == "ardupilot" and log.parameters == pytest.approx(params)
    d, s = log_gps_delay(log)
    assert d == pytest.approx(delay) and s.startswith(source)


@pytest.mark.parametrize(
    "name",
    [
        "sample.ulg",
        "sample_appended_multiple.ulg",
        "sample_log_small.ulg",
        "sample_logging_tagged_and_default_params.ulg",
        "sample_px4_events.ulg",
    ],
)
def test_ulog_reader_matches_pyulog(name: str) -> None:
    # The native reader (px4-ulog) against pyulog, the reader it replaced, on every real ULog
    # we have: the same IMU samples bit for bit, the same fixes, the same parameters.
    from pyulog import ULog

    sys.path.insert(0, str(Path(__file__).parent))
    from shared_data import shared_data

    path = shared_data() / "pyulog" / name
    ours = read_log(path)
    ref = ULog(str(path))
    topics = {d.name: d.data for d in ref.data_list if d.multi_id == 0}
    sc = topics["sensor_combined"]
    stamps, first = np.unique(sc["timestamp"], return_index=True)
    np.testing.assert_array_equal(ours.imu_t, stamps * 1e-6)
    for i in range(3):
        np.testing.assert_array_equal(ours.gyro[:, i], sc[f"gyro_rad[{i}]"][first])
        np.testing.assert_array_equal(ours.accel[:, i], sc[f"accelerometer_m_s2[{i}]"][first])
    gps = topics.get("vehicle_gps_position") or topics.get("sensor_gps")
    fixes = 0 if gps is None else len(np.unique(gps["timestamp"][gps["fix_type"] >= 3]))
    assert len(ours.gps_t) == fixes
    assert ours.parameters == {k: float(v) for k, v in ref.initial_parameters.items()}
    att = topics["vehicle_attitude"]
    assert ours.autopilot is not None
    assert len(ours.autopilot.attitude_t) == len(np.unique(att["timestamp"]))
