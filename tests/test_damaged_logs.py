"""Damaged logs end, quickly, with a clear error or a clean and plausible result (issue 16):
the two regression logs of ``../shared/data/damaged`` and logs damaged here on purpose (one
corrupt sample, one corrupt stamp, a format that lost a field)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate.io.readers import LogError, read_log
from helistate.replay import replay

sys.path.insert(0, str(Path(__file__).parent))
from dataflash import write_synthetic
from shared_data import shared_data

DAMAGED = shared_data() / "damaged"


def test_the_log_that_sent_pyulog_into_an_endless_loop_is_refused_at_once(
    tmp_path: Path,
) -> None:
    # It used to read for ever (still "reading" after 90 s). A subprocess with a timeout, so
    # that a regression fails instead of hanging the suite.
    start = time.monotonic()
    r = subprocess.run(
        ["helistate", "replay", str(DAMAGED / "pyulog_mutated_hang.ulg"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    elapsed = time.monotonic() - start
    assert r.returncode == 2, r.stderr
    assert "not a complete ULog file: data message encountered before data section" in r.stderr
    assert "Traceback" not in r.stderr
    assert elapsed < 10.0
    assert not any(tmp_path.iterdir())


def test_the_flipped_bytes_px4log_replays_like_the_clean_one() -> None:
    # 100 flipped bytes, one of them in a TIME stamp: the log used to last 1e13 s with roll
    # 141° off the autopilot at worst (RMS 1.84°). The corrupt stamp is cut off and the
    # corrupt samples (two magnetometer readings, three autopilot quaternions off unit norm)
    # dropped, each said; the replay then matches the clean log's: measured roll RMS 0.059°
    # (clean 0.058°), at worst 0.173° (clean 0.172°), pitch RMS 0.070° (clean 0.070°).
    start = time.monotonic()
    log = read_log(DAMAGED / "trex550_flipped_bytes.px4log")
    clean = read_log(shared_data() / "trex550_sysid_px4log" / "2016-08-09_11_35_37.px4log")
    assert abs(log.duration - clean.duration) < 0.1
    assert any("stamps jump by up to 1.07e+13 s" in w for w in log.warnings), log.warnings
    r = replay(log)
    assert time.monotonic() - start < 10.0
    att = r.metrics["vs_autopilot"]["attitude_deg"]
    assert att["roll"]["rms"] < 0.12 and att["pitch"]["rms"] < 0.14, att
    assert att["roll"]["max"] < 0.35, att
    assert any("dropped 3 autopilot attitude samples" in w for w in log.warnings)
    assert any("stamps jump" in w for w in r.metrics["warnings"])


def _flight(tmp_path: Path, name: str = "flight.bin") -> tuple[Path, object]:
    rec = helistate.synthetic_recording(seed=3, duration=20.0)
    path = tmp_path / name
    write_synthetic(path, rec)
    return path, rec


def test_single_corrupt_samples_are_dropped_and_counted_not_the_whole_log(
    tmp_path: Path,
) -> None:
    # One NaN gyro sample used to refuse the whole log; a 1e30 m/s² one now exceeds the
    # estimator's range. Both are dropped with one warning, as is a GPS fix at NaN.
    rec = helistate.synthetic_recording(seed=3, duration=20.0)
    gyro, accel, gps = rec.gyro.copy(), rec.accel.copy(), rec.gps.copy()
    gyro[100, 1] = np.nan
    accel[700, 2] = 1e30
    gps[10, 2] = np.nan  # the altitude: latitude is an integer in DataFlash
    import dataclasses

    damaged = dataclasses.replace(rec, gyro=gyro, accel=accel, gps=gps)
    path = tmp_path / "damaged.bin"
    write_synthetic(path, damaged)
    log = read_log(path)
    assert len(log.imu_t) == len(rec.gyro_t) - 2
    assert len(log.gps_t) == len(rec.gps_t) - 1
    text = " ".join(log.warnings)
    assert "dropped 2 IMU samples" in text and "dropped 1 GPS fix" in text, log.warnings
    r = replay(log)
    assert np.isfinite(r.estimate.quaternion).all()


def test_a_stamp_far_in_the_future_cuts_the_log_to_its_continuous_part(tmp_path: Path) -> None:
    # One IMU stamp of 1e7 s in a 20 s log: sorted to the end, it made a log of 1e7 s.
    import dataclasses

    rec = helistate.synthetic_recording(seed=3, duration=20.0)
    t = rec.gyro_t.copy()
    t[-1] = 1e7
    path = tmp_path / "stamp.bin"
    write_synthetic(path, dataclasses.replace(rec, gyro_t=t))
    log = read_log(path)
    assert log.duration < 21.0
    assert len(log.imu_t) == len(t) - 1
    assert any("kept the longest continuous part" in w for w in log.warnings)


def test_a_ulog_whose_format_lost_a_field_is_a_log_error(tmp_path: Path) -> None:
    # Two mutated ULogs ended in an uncaught KeyError: 'accelerometer_m_s2[0]'. The same
    # damage made here: the field renamed in the format message, framing intact.
    data = (shared_data() / "pyulog" / "sample.ulg").read_bytes()
    assert data.count(b"accelerometer_m_s2") >= 1
    path = tmp_path / "renamed.ulg"
    path.write_bytes(data.replace(b"accelerometer_m_s2", b"accelerometer_m_sX"))
    with pytest.raises(LogError, match=r"field 'accelerometer_m_s2\[0\]' missing"):
        read_log(path)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null"])
def test_a_device_is_not_a_log(device: str, tmp_path: Path) -> None:
    target = tmp_path / "device.ulg"
    target.symlink_to(device)
    with pytest.raises(LogError, match="not a regular file"):
        read_log(target)


def test_mutated_dataflash_logs_replay_like_the_clean_one(tmp_path: Path) -> None:
    # Mutated DataFlash logs once replayed with RMS errors of 50–87° and exit 0. Thirty
    # flipped bytes each, eight seeds: every one is read (the native reader skips what no
    # message starts at, as pymavlink) and replays within 0.62° RMS per axis of the clean
    # log's estimate (measured: at most 0.31°, median 0.08°, over 30 seeds), in a flight whose
    # attitude swings briskly over little translation.
    import random

    from test_fuzz import _mutate

    from helistate.io.flightlog import Reference
    from helistate.replay import attitude_difference

    path = tmp_path / "flight.bin"
    rec = helistate.synthetic_recording(seed=2, duration=30.0, trajectory="manoeuvring")
    write_synthetic(path, rec, params={"COMPASS_DEC": 0.0, "COMPASS_AUTODEC": 0.0})
    clean = replay(read_log(path)).attitude
    reference = Reference(clean.t, clean.quaternion)
    rng = random.Random(5)
    for _ in range(8):
        recipe = [[0, rng.randint(0, 2**31), rng.randint(1, 255)] for _ in range(30)]
        damaged = tmp_path / "damaged.bin"
        damaged.write_bytes(_mutate(path.read_bytes(), recipe))
        log = read_log(damaged)
        assert any("corrupt bytes skipped" in w for w in log.warnings), log.warnings
        got = replay(log).attitude
        diff = attitude_difference(got.t, got.quaternion, reference, float(clean.t[0]) + 2.0)
        for axis in ("roll", "pitch", "yaw"):
            assert diff[axis]["rms"] < 0.62, (axis, diff)
