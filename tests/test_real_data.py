"""Replay of the real (and SITL) logs in ../shared/data, readers' error handling, Allan.

Bounds, each with what was measured when it was set:
* sample_log_small.ulg (real VTOL, 6.5 s, nearly static): roll and pitch vs EKF2 ≤ 2° RMS after
  2 s (measured 0.07°, 0.05°); position vs EKF2 ≤ 2 m horizontal, ≤ 3 m vertical RMS after
  aligning the origins (0.71 m, 1.09 m: GPS-only height against EKF2's baro-aided one).
* SITL log with ground truth: roll and pitch vs truth ≤ 1° RMS (0.14°, 0.16°) and within 3× EKF2's
  own error on the same truth (EKF2: 0.15°, 0.15°); yaw ≤ 5° (3.0°; no declination given, EKF2
  uses its world magnetic model); position vs truth ≤ 0.2 m (0.016 m horizontal, over the last
  second only: the first 3-D fix comes at 9.5 s of 10.8 s).
* trex550 2016-09-08 (real, large hand rotations, no GPS): roll, pitch vs onboard ATT ≤ 3° RMS
  (0.45°, 0.27°). sess005 (motors running, vibration): runs, attitude finite, NIS reported.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate import rotations
from helistate.allan import fit_noise, overlapping_adev, read_static_csv, resample_uniform
from helistate.cli import main
from helistate.io import read_log
from helistate.io.readers import LogError
from helistate.replay import replay

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
if not DATA.is_dir():  # CI always has it; a user's clone may not
    pytest.skip(f"shared data not found at {DATA}", allow_module_level=True)


def rms(m: dict, axis: str) -> float:  # type: ignore[type-arg]
    return float(m["attitude_deg"][axis]["rms"])


def test_real_vtol_log_agrees_with_ekf2() -> None:
    r = replay(read_log(DATA / "pyulog/sample_log_small.ulg"))
    m = r.metrics["vs_autopilot"]
    assert rms(m, "roll") <= 2.0 and rms(m, "pitch") <= 2.0
    assert m["position"]["horizontal_rms_m"] <= 2.0
    assert m["position"]["vertical_rms_m"] <= 3.0
    assert r.metrics["nis"]["gps"]["samples"] > 20


def test_sitl_log_against_ground_truth() -> None:
    r = replay(read_log(DATA / "pyulog/sample_logging_tagged_and_default_params.ulg"))
    ours, ekf2 = r.metrics["vs_truth"], r.metrics["autopilot_vs_truth"]
    for axis in ("roll", "pitch"):
        assert rms(ours, axis) <= 1.0
        assert rms(ours, axis) <= 3.0 * rms(ekf2, axis)
    assert rms(ours, "yaw") <= 5.0
    assert ours["position"]["horizontal_rms_m"] <= 0.2
    assert ours["position"]["vertical_rms_m"] <= 0.2


def test_helicopter_px4log_large_rotations() -> None:
    r = replay(read_log(DATA / "trex550_sysid_px4log/2016-09-08_10_32_26.px4log"))
    m = r.metrics["vs_autopilot"]
    assert rms(m, "roll") <= 3.0 and rms(m, "pitch") <= 3.0
    assert r.estimate.position is None  # no GPS fix in this log


def test_motors_running_px4log_runs_and_reports_nis() -> None:
    r = replay(read_log(DATA / "trex550_sysid_px4log/sess005_log001.px4log"))
    assert np.all(np.isfinite(r.estimate.quaternion))
    nis = r.metrics["nis"]
    for name in ("inclinometer", "compass"):
        assert math.isfinite(nis[name]["nis_mean"]) and nis[name]["samples"] > 100


def truncated(src: Path, tmp: Path, fraction: float) -> Path:
    data = src.read_bytes()
    out = tmp / src.name
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("pyulog/sample_log_small.ulg", "not a complete ULog"),
        ("trex550_sysid_px4log/2016-09-08_10_32_26.px4log", "truncated px4log"),
    ],
)
def test_readers_reject_truncated_files(tmp_path: Path, name: str, match: str) -> None:
    with pytest.raises(LogError, match=match):
        read_log(truncated(DATA / name, tmp_path, 0.6137))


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
    p = tmp_path / "x.bag"
    p.write_bytes(b"\0")
    with pytest.raises(LogError, match="unknown log type"):
        read_log(p)
    q = tmp_path / "garbage.ulg"
    q.write_bytes(b"not a ulog at all")
    with pytest.raises(LogError, match="not a complete ULog"):
        read_log(q)


def test_replay_cli_writes_outputs(tmp_path: Path) -> None:
    out = tmp_path / "replay"
    assert main(["replay", str(DATA / "pyulog/sample_log_small.ulg"), "--out", str(out)]) == 0
    for name in ("replay.json", "report.html", "replay_attitude.png", "replay_position.png"):
        assert (out / name).stat().st_size > 500
    assert "vs_autopilot" in json.loads((out / "replay.json").read_text())


def test_allan_recovers_simulated_gyro_noise_within_10_percent() -> None:
    rng = np.random.default_rng(42)
    rate, hours = 100.0, 4.0
    sr = math.radians(0.009)  # the seed's σr, rad/s/√Hz
    sw = math.radians(0.005012)  # the seed's σw, rad/s²/√Hz
    n = int(hours * 3600 * rate)
    bias = np.cumsum(rng.normal(0.0, sw / math.sqrt(rate), n))
    x = rng.normal(0.0, sr * math.sqrt(rate), n) + bias
    taus, adev = overlapping_adev(x, rate)
    fit = fit_noise(taus, adev, n / rate)
    assert abs(fit.white / sr - 1.0) < 0.10, fit.white / sr
    assert abs(fit.random_walk / sw - 1.0) < 0.10, fit.random_walk / sw
    assert fit.identifiable["white"] and fit.identifiable["random_walk"]


def test_overlapping_adev_matches_allantools() -> None:
    import allantools

    x = np.random.default_rng(3).normal(size=20_000)
    taus, adev = overlapping_adev(x, 50.0)
    t2, ref, _, _ = allantools.oadev(x, rate=50.0, data_type="freq", taus=taus)
    assert np.allclose(t2, taus) and np.allclose(adev, ref, rtol=1e-9)


def test_allan_on_the_static_mpu6050_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = DATA / "sensorfusion_mpu6050_static/mpu6050_static_10min.csv"
    t, gyro, _ = read_static_csv(str(src))
    rate, _ = resample_uniform(t, gyro)
    assert 95 < rate < 105  # jittery ~99 Hz stamps, resampled at the mean rate
    out = tmp_path / "allan"
    assert main(["allan", str(src), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "gyro_rate_random_walk_density: not identifiable from 655 s" in printed
    assert (out / "allan.png").stat().st_size > 1000
    cfg = helistate.EstimatorConfig.from_toml(out / "estimator.toml")
    assert 1e-5 < cfg.gyro_rate_noise_density < 1e-3  # MPU6050 class, rad/s/√Hz
    assert (
        cfg.gyro_rate_random_walk_density
        == helistate.EstimatorConfig.replay().gyro_rate_random_walk_density
    )
    summary = json.loads((out / "allan.json").read_text())
    assert not summary["axes"]["gyro_x"]["identifiable"]["random_walk"]
    shutil.rmtree(out)


def test_dataflash_reader_round_trip_and_replay(tmp_path: Path) -> None:
    import sys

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
    cut = tmp_path / "cut.bin"
    cut.write_bytes(path.read_bytes()[:-5])  # every message is longer than 5 bytes
    with pytest.raises(LogError, match="truncated DataFlash"):
        read_log(cut)


def test_sensorlog_from_logs() -> None:
    a = helistate.SensorLog.from_ulog(DATA / "pyulog/sample_log_small.ulg")
    b = helistate.SensorLog.from_log(DATA / "pyulog/sample_log_small.ulg")
    assert a == b and len(a.gyro[0]) == 1298 and len(a.inclinometer[0]) > 50
    e = helistate.estimate(a, helistate.EstimatorConfig.replay())
    assert e.position is not None
