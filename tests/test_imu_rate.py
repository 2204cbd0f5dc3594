"""The logged-IMU-rate study behind the replay's warning and refusal, and a magnetometer that
cannot give a heading refused in one line."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helistate.io import LogError
from helistate.io.imu_rate import (
    EXPECTED_ERROR_DEG,
    MIN_IMU_RATE,
    ImuRateError,
    check_imu_rate,
    study_point,
)
from helistate.replay import replay
from helistate.synthetic import synthetic_flight_log, synthetic_recording

sys.path.insert(0, str(Path(__file__).parent))
from dataflash import write_synthetic


@pytest.mark.parametrize("rate", [16.0, 400.0])
def test_the_warnings_figures_are_the_studys(rate: float) -> None:
    # The table is benchmarks/imu_rate.py's output: the same 5 seeds give it again.
    rows = np.array([study_point(rate, seed) for seed in range(5)])
    mean = rows.mean(axis=0)
    want = dict((r, (tilt, yaw)) for r, tilt, yaw in EXPECTED_ERROR_DEG)[rate]
    assert max(mean[0], mean[1]) == pytest.approx(want[0], abs=0.006)
    assert mean[2] == pytest.approx(want[1], abs=0.006)


def test_slow_imus_warn_and_too_slow_ones_are_refused() -> None:
    t = np.arange(0.0, 10.0, 1 / 25)
    warning = check_imu_rate(t, integrated=False)
    assert warning is not None and "IMU logged at 25.0 Hz" in warning
    assert "1.1° tilt and 2.8° yaw RMS" in warning, warning
    assert check_imu_rate(np.arange(0.0, 10.0, 1 / 100), integrated=False) is None
    assert check_imu_rate(t[::4], integrated=True) is None
    with pytest.raises(ImuRateError, match=r"IMU logged at 6.2 Hz, below the 10 Hz"):
        check_imu_rate(t[::4], integrated=False)
    # A 50 Hz logger's millisecond stamps read 49.99 Hz: at the threshold, not below.
    assert check_imu_rate(np.arange(0, 500) * 0.0200002, integrated=False) is None
    assert MIN_IMU_RATE == 10.0


def test_a_magnetometer_reading_zeros_is_refused_in_one_line(tmp_path: Path) -> None:
    rec = synthetic_recording(seed=3, duration=20.0)
    log = synthetic_flight_log(rec)
    with pytest.raises(LogError, match="reads all zeros: no heading to start"):
        replay(dataclasses.replace(log, mag=np.zeros_like(log.mag)))
    with pytest.raises(LogError, match=r"reads one value throughout .* while the IMU turns"):
        replay(dataclasses.replace(log, mag=np.tile(log.mag[0], (len(log.mag), 1))))
    # Through the command line, on a DataFlash log whose MAG reads zeros: exit 2, one line
    # naming the instance and what to do.
    path = tmp_path / "zero_mag.bin"
    write_synthetic(path, rec, zero_mag=True)
    r = subprocess.run(
        ["helistate", "replay", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("helistate:")]
    assert len(errors) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "MAG 0 (the first; logged: 0) reads all zeros" in errors[0], errors[0]
    assert "choose another with --mag N" in errors[0]
