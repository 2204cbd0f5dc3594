"""The DataFlash reader: the native decoder against pymavlink's, value for value, on every
shared DataFlash log and on damaged copies; and what the reader makes of each firmware
generation's messages (time fields, instances, integrated IMU records, the estimators)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from helistate.io import Instances, LogError, read_log
from helistate.io.dataflash import (
    default_instances,
    read_messages,
    read_messages_pymavlink,
)
from helistate.io.readers import _captured_output

sys.path.insert(0, str(Path(__file__).parent))
from dataflash import Writer
from shared_data import DATA, shared_data

SHARED = sorted((DATA / "external").glob("*.[bB][iI][nN]")) if DATA.is_dir() else []


def assert_same(path: Path) -> None:
    native, params, trailing, _ = read_messages(path)
    with _captured_output():
        reference, ref_params, ref_trailing = read_messages_pymavlink(path)
    assert set(native) == set(reference)
    for kind, columns in native.items():
        assert set(columns) == set(reference[kind]), kind
        for name, values in columns.items():
            # Bit for bit: the same framing, the same scaling arithmetic.
            assert np.array_equal(values, reference[kind][name], equal_nan=True), (kind, name)
    assert params == ref_params
    assert trailing == ref_trailing


@pytest.mark.parametrize("path", SHARED, ids=lambda p: p.name)
def test_native_reader_equals_pymavlink_on_real_logs(path: Path) -> None:
    assert_same(path)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_native_reader_equals_pymavlink_on_damaged_logs(tmp_path: Path, seed: int) -> None:
    shared_data()  # skips on a user's machine without it, fails under CI
    data = bytearray(SHARED[-1].read_bytes())
    rng = np.random.default_rng(seed)
    for i in rng.integers(0, len(data), 200):
        data[i] = int(rng.integers(0, 256))
    cut = tmp_path / "damaged.bin"
    cut.write_bytes(bytes(data[: len(data) - 1001 + seed]))
    assert_same(cut)
    _, _, _, skipped = read_messages(cut)
    assert skipped > 0


def old_log(path: Path, imt: bool = False) -> None:
    """An ArduCopter 3.2-style log: TimeMS, IMU and IMU2 as separate messages, a GPS whose
    TimeMS is GPS time of week and T the system time, EKF1 beside ATT."""
    w = Writer()
    w.define("PARM", "Nf", "Name,Value")
    for name, value in (("AHRS_EKF_USE", 1.0), ("COMPASS_AUTODEC", 0.0), ("COMPASS_DEC", 0.05)):
        w.write("PARM", name.encode(), value)
    w.define("IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("IMU2", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("MAG", "Ihhh", "TimeMS,MagX,MagY,MagZ")
    w.define("GPS", "BIHBcLLeeI", "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,T")
    w.define("ATT", "Iccc", "TimeMS,Roll,Pitch,Yaw")
    w.define("EKF1", "Icccfff", "TimeMS,Roll,Pitch,Yaw,PN,PE,PD")
    if imt:
        w.define(
            "IMT",
            "QBffffffff",
            "TimeUS,I,DelaT,DelvT,DelAX,DelAY,DelAZ,DelVX,DelVY,DelVZ",
        )
    for k in range(500):
        ms = 10_000 + 20 * k
        w.write("IMU", ms, 0.01, 0.0, 0.0, 0.0, 0.0, -9.8)
        w.write("IMU2", ms, 0.02, 0.0, 0.0, 0.0, 0.0, -9.7)
        if imt:
            w.write("IMT", ms * 1000, 0, 0.02, 0.02, 0.0006, 0.0, 0.0, 0.0, 0.0, -0.196)
        w.write("MAG", ms, 200, 0, 400)
        w.write("ATT", ms, 1.5, -0.5, 90.0)
        w.write("EKF1", ms, 1.25, -0.5, 90.0, 0.1 * k, 0.0, 0.0)
        if k % 10 == 0:
            # GPS week 1860 (2015-09), time of week 300 000 s on; its own clock.
            w.write("GPS", 3, 300_000_000 + ms, 1860, 9, 1.2, -35.36, 149.16, 0.0, 584.0, ms)
    w.save(path)


def test_a_timems_log_reads_its_clocks_instances_and_estimator(tmp_path: Path) -> None:
    path = tmp_path / "old.bin"
    old_log(path)
    log = read_log(path)
    assert log.imu_t[0] == pytest.approx(10.0) and log.imu_t[-1] == pytest.approx(19.98)
    # The GPS on the system clock (T), not on its time of week (TimeMS).
    assert log.gps_t[0] == pytest.approx(10.0) and log.gps_t[-1] == pytest.approx(19.8)
    # 2015-09-13 (week 1860) + 300 010 s, less the leap seconds.
    assert log.utc == pytest.approx(315_964_800 + 1860 * 604_800 + 300_010.0 - 18)
    assert log.gyro[0, 0] == pytest.approx(0.01)
    assert log.autopilot is not None
    assert (
        log.autopilot.name == "ArduPilot EKF (before EKF2) (EKF1 core 0; attitude ATT, its output)"
    )
    assert log.autopilot.position is not None and log.autopilot.position[-1, 0] == pytest.approx(
        49.9
    )
    assert log.sensors["imu"].startswith("IMU 0 (the first; logged: 0, 1)")
    second = read_log(path, Instances(imu=1))
    assert second.gyro[0, 0] == pytest.approx(0.02)
    assert second.sensors["imu"].startswith("IMU 1 (chosen")
    with pytest.raises(
        LogError, match=r"IMU instance 2: not in the log \(instances logged: \[0, 1\]\)"
    ):
        read_log(path, Instances(imu=2))


def test_integrated_imu_records_are_preferred(tmp_path: Path) -> None:
    path = tmp_path / "imt.bin"
    old_log(path, imt=True)
    log = read_log(path)
    assert log.imu_integrated
    assert "from IMT (integrated)" in log.sensors["imu"]
    # The mean rate over each period, stamped at its middle.
    assert log.gyro[0, 0] == pytest.approx(0.03)
    assert log.accel[0, 2] == pytest.approx(-9.8)
    assert log.imu_t[0] == pytest.approx(9.99)


def test_default_instances_are_the_autopilots() -> None:
    chosen, why = default_instances(
        {"EK3_ENABLE": 1, "EK3_IMU_MASK": 6, "EK3_PRIMARY": 1, "COMPASS_PRIMARY": 2}
    )
    # IMUs 1 and 2 in the mask; the primary core is the second: IMU 2.
    assert chosen == Instances(imu=2, gps=0, mag=2)
    assert why["imu"] == "EK3_PRIMARY core of EK3_IMU_MASK"
    chosen, _ = default_instances({"GPS_AUTO_SWITCH": 0, "GPS_PRIMARY": 1})
    assert chosen == Instances(imu=0, gps=1, mag=0)


def test_gps_velocity_is_read_in_ned() -> None:
    # Ground speed along the course and VZ (down positive) agree with the fixes' own motion:
    # measured 0.018, 0.016, 0.014 m/s mean difference from the positions' derivative.
    log = read_log(shared_data() / "external" / "skapila_sitl_copter_00000006.BIN")
    assert log.gps_velocity is not None
    derivative = np.gradient(log.gps, log.gps_t, axis=0)
    assert np.all(np.abs(log.gps_velocity - derivative).mean(axis=0) < 0.036)
    assert np.abs(log.gps_velocity).max() > 7.0  # it flew


def test_a_text_dataflash_log_reads_as_its_binary(tmp_path: Path) -> None:
    from dataflash import to_text

    binary = shared_data() / "external" / "dronekit_la_log171.bin"
    text = tmp_path / "log171.log"
    to_text(binary, text)
    a, b = read_log(binary), read_log(text)
    for field in ("imu_t", "gyro", "accel", "mag_t", "mag", "gps_t", "gps"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert a.autopilot is not None and b.autopilot is not None
    assert b.autopilot.name == a.autopilot.name and b.utc == a.utc
    not_text = tmp_path / "notes.log"
    not_text.write_text("2026-12-25 12:00 armed\n")
    with pytest.raises(LogError, match="not a DataFlash text log"):
        read_log(not_text)
