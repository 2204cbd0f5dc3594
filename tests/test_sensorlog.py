from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate import SensorLog


@pytest.fixture(scope="module")
def log() -> SensorLog:
    return helistate.synthetic_recording(seed=2, duration=3.0).sensor_log()


def test_csv_round_trip_is_exact(tmp_path: Path, log: SensorLog) -> None:
    path = tmp_path / "log.csv"
    log.to_csv(path)
    back = SensorLog.from_csv(path)
    assert back == log
    assert path.read_text().startswith("# helistate SensorLog v1")
    assert not list(tmp_path.glob(".*.tmp"))


def test_csv_rows_may_come_in_any_order(tmp_path: Path) -> None:
    path = tmp_path / "mixed.csv"
    path.write_text(
        "stream,t,v0,v1,v2\n"
        "compass,0.2,1.0,,\n"
        "gyro,0.1,0,0,1\n"
        "compass,0.1,0.5,,\n"
        "inclinometer,0.1,0.01,0.02,\n"
    )
    s = SensorLog.from_csv(path)
    assert np.array_equal(s.compass[0], [0.1, 0.2]) and np.array_equal(s.compass[1], [0.5, 1.0])
    assert s.gyro[1].shape == (1, 3) and s.inclinometer[1].shape == (1, 2)
    assert len(s.gps[0]) == 0 and s.gps[1].shape == (0, 3)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("stream,t,v0,v1,v2\nsonar,0,1,,\n", r":2: unknown stream 'sonar'"),
        ("stream,t,v0,v1,v2\ngyro,0,1,x,0\n", r":2: not a number"),
        ("stream,t,v0,v1,v2\ngyro,0,1\n", r":2: gyro needs 3 value"),
        ("t,x\n", "expected header"),
    ],
)
def test_bad_csv_names_the_line(tmp_path: Path, body: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(ValueError, match=match):
        SensorLog.from_csv(path)


def test_validation_names_field_and_index() -> None:
    t = np.arange(5) * 0.1
    good = np.zeros((5, 3))
    with pytest.raises(ValueError, match=r"gyro: expected shape \(n, 3\)"):
        SensorLog(gyro=(t, np.zeros((5, 2))))
    bad = good.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"accel\[3\]"):
        SensorLog(accel=(t, bad))
    t2 = t.copy()
    t2[4] = 0.05
    with pytest.raises(ValueError, match=r"gps_t\[4\].*non-decreasing"):
        SensorLog(gps=(t2, good))
    with pytest.raises(ValueError, match=r"compass_t\[1\].*not finite"):
        SensorLog(compass=([0.0, np.inf], [0.0, 0.0]))
    with pytest.raises(ValueError, match="inclinometer: expected a"):
        SensorLog(inclinometer=np.zeros((3, 2)))


def test_repr_and_len(log: SensorLog) -> None:
    assert "gyro=301" in repr(log)
    assert len(log) == sum(len(t) for _, (t, _) in log.streams())
