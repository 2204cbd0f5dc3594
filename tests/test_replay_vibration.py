"""Replay's vibration side (issue 12): the metrics from the raw IMU, the logs' clip flags and
counters, the harmonic notch, and clipped windows kept out of the pseudo-inclinometers.
Oracles are closed forms computed here; the real logs are in tests/test_real_data.py."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import helistate
from helistate.cli import main
from helistate.io import FlightLog
from helistate.io.notch import Notch, notch_filter, notched
from helistate.io.pseudo import pseudo_measurements_reported
from helistate.io.vibration import (
    FLOOR_CUTOFF,
    VIBE_CUTOFF,
    verdict,
    vibration_metrics,
    vibration_summary,
    vibration_warnings,
)

G = 9.80665


def _line(rate: float, f: float, a: float, seconds: float = 10.0) -> tuple[np.ndarray, ...]:
    t = np.arange(0.0, seconds, 1.0 / rate)
    accel = np.zeros((len(t), 3))
    accel[:, 2] = -G + a * np.sin(2 * np.pi * f * t)
    gyro = np.zeros((len(t), 3))
    gyro[:, 0] = 0.5 * np.sin(2 * np.pi * f * t)
    return t, accel, gyro


def test_vibe_of_a_line_is_its_rms_through_the_floor_filter() -> None:
    # ArduPilot's VIBE of a 40 m/s² line at 47.3 Hz sampled at 400 Hz (incommensurate, so the
    # samples cover its phases evenly): the line minus its 5 Hz
    # low-pass (discrete response |1 − H(e^{jωΔt})| of y += α(x − y)), RMS A/√2 after the 2 Hz
    # average. Within 3 % over the last 5 s (measured 0.4 %: the 2 Hz average still ripples).
    rate, f, a = 400.0, 47.3, 40.0
    t, accel, gyro = _line(rate, f, a)
    m = vibration_metrics(t, accel, gyro)
    dt = 1.0 / rate
    alpha = dt / (dt + 1.0 / (2 * np.pi * FLOOR_CUTOFF))
    z = np.exp(1j * 2 * np.pi * f * dt)
    high = abs(1.0 - alpha / (1.0 - (1.0 - alpha) / z))
    want = a * high / np.sqrt(2)
    late = m.vibe[t > 5.0, 2]
    assert np.max(np.abs(late / want - 1.0)) < 0.03, (late.min(), late.max(), want)
    assert np.all(m.vibe[t > 5.0, :2] < 1e-9)
    assert VIBE_CUTOFF < FLOOR_CUTOFF
    # PX4's metric averages |Δf|: for a line, (2/π)·2A·sin(ωΔt/2) (mean of |cos|).
    want_px4 = (2 / np.pi) * 2 * a * np.sin(np.pi * f * dt)
    assert abs(np.mean(m.accel_metric[t > 5.0]) / want_px4 - 1.0) < 0.02
    want_gyro = (2 / np.pi) * 2 * 0.5 * np.sin(np.pi * f * dt)
    assert abs(np.mean(m.gyro_metric[t > 5.0]) / want_gyro - 1.0) < 0.02


def test_verdicts_follow_ardupilots_guide() -> None:
    assert verdict(12.0) == "fine"
    assert verdict(45.0).startswith("high")
    assert verdict(75.0).startswith("trouble")


def _log(t: np.ndarray, accel: np.ndarray, gyro: np.ndarray, **kw: object) -> FlightLog:
    mag = np.tile([0.2, 0.0, 0.4], (len(t), 1))
    return FlightLog(
        source="synthetic",
        imu_t=t,
        gyro=gyro,
        accel=accel,
        mag_t=t,
        mag=mag,
        gps_t=np.zeros(0),
        gps=np.zeros((0, 3)),
        gps_velocity=None,
        autopilot=None,
        **kw,  # type: ignore[arg-type]
    )


def test_summary_counts_time_above_thresholds_and_clipped_samples() -> None:
    # 70 m/s² of 50 Hz for the middle 4 s of 10 (VIBE ≈ 70·0.98/√2 = 48.5 m/s²: above 30,
    # not 60), z clipped on 25 samples: the summary says so and the warnings name both.
    rate = 400.0
    t, accel, gyro = _line(rate, 50.0, 70.0)
    quiet = (t < 3.0) | (t >= 7.0)
    accel[quiet, 2] = -G
    clipped = np.zeros((len(t), 3), dtype=bool)
    clipped[2000:2025, 2] = True
    log = _log(t, accel, gyro, accel_clipped=clipped)
    s = vibration_summary(log, vibration_metrics(t, accel, gyro))
    assert 3.5 < s["time_above_30_s"] < 4.5 and s["time_above_60_s"] == 0.0, s
    assert s["verdict"].startswith("high")
    assert s["clipped_samples"] == {"x": 0, "y": 0, "z": 25}
    w = vibration_warnings(s)
    peak = s["vibe_peak_m_s2"]["z"]
    assert 47.5 < peak < 49.5, peak
    assert any(f"on z peaks at {peak:.0f} m/s²" in x for x in w), w
    assert any("25 on z" in x for x in w), w


def test_clipped_windows_give_no_inclinometer_sample() -> None:
    # Level and still, 100 Hz, 10 Hz windows: every window gives a tilt sample, except the
    # two holding a flagged sample, which are counted.
    t = np.arange(0.0, 5.0, 0.01)
    accel = np.tile([0.0, 0.0, -G], (len(t), 1))
    gyro = np.zeros((len(t), 3))
    clipped = np.zeros((len(t), 3), dtype=bool)
    clipped[[105, 233], [2, 0]] = True
    plain, w0 = pseudo_measurements_reported(_log(t, accel, gyro))
    flagged, w1 = pseudo_measurements_reported(_log(t, accel, gyro, accel_clipped=clipped))
    assert len(plain.inclinometer[0]) == 50 and w0["inclinometer_windows_clipped"] == 0
    assert len(flagged.inclinometer[0]) == 48 and w1["inclinometer_windows_clipped"] == 2
    gone = set(np.round(plain.inclinometer[0], 3)) - set(np.round(flagged.inclinometer[0], 3))
    assert sorted(int(x * 10) for x in gone) == [10, 23]
    # And the flags reach the filter's input.
    assert flagged.accel_clipped is not None and flagged.accel_clipped.sum() == 2


def test_notch_removes_the_harmonics_at_their_aliases_and_keeps_the_motion() -> None:
    # 100 Hz IMU; rotor at 30 Hz with its 2nd harmonic at 60 Hz, which the samples hold at
    # its 40 Hz alias; a 0.5 Hz manoeuvre. Notched 30:2, both lines lose > 30 dB and the
    # manoeuvre keeps its amplitude within 1 %.
    rate = 100.0
    t = np.arange(0.0, 20.0, 1.0 / rate)
    motion = 2.0 * np.sin(2 * np.pi * 0.5 * t)
    x = motion + 10 * np.sin(2 * np.pi * 30 * t) + 5 * np.sin(2 * np.pi * 60 * t)
    notch = Notch.parse("30:2")
    assert notch.sampled(rate) == pytest.approx([30.0, 40.0])
    y = notch_filter(np.column_stack([x, x, x]), rate, notch)[:, 0]
    f, p_in = signal.welch(x, fs=rate, nperseg=1000)
    _, p_out = signal.welch(y, fs=rate, nperseg=1000)
    for line in (30.0, 40.0):
        i = int(np.argmin(np.abs(f - line)))
        assert 10 * np.log10(p_out[i] / p_in[i]) < -30, line
    inner = (t > 2) & (t < 18)
    assert np.max(np.abs(y[inner] - motion[inner])) < 0.02 * 2.0 + 1e-9
    # A harmonic that aliases onto 0 Hz or onto the Nyquist frequency is left alone.
    assert Notch(50.0, 2).sampled(rate) == []
    # The log form notches gyro and accelerometer and says where.
    log = notched(_log(t, np.column_stack([x, x, x]), np.column_stack([x, x, x])), notch)
    assert "notched at 30.0, 40.0 Hz" in log.warnings[-1]
    np.testing.assert_allclose(log.accel[:, 0], y, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("abc", "not HZ"),
        ("-3", "notch frequency: value -3.0 is out of range"),
        ("25:0", "notch harmonics: value 0 is out of range"),
        ("25:x", "not HZ"),
    ],
)
def test_bad_notch_is_a_clear_error(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Notch.parse(text)


def test_bad_notch_on_the_command_line_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "x.ulg"
    log.write_bytes(b"x")
    with pytest.raises(SystemExit) as e:
        main(["replay", str(log), "--out", str(tmp_path / "o"), "--notch", "25:0"])
    assert e.value.code == 2
    assert "notch harmonics" in capsys.readouterr().err


def test_dataflash_vibe_is_read_for_imu_0(tmp_path: Path) -> None:
    from dataflash import write_synthetic

    from helistate.io import read_log

    rec = helistate.synthetic_recording(seed=3, duration=4.0)
    rows = [(0.5 * k, 3.0 + k, 4.0, 5.0 + k, 10 * k) for k in range(8)]
    path = tmp_path / "vibe.bin"
    write_synthetic(path, rec, vibe=rows)
    log = read_log(path)
    assert log.vibration is not None and log.vibration.source == "ArduPilot VIBE"
    np.testing.assert_allclose(log.vibration.metric[:, 0], [r[1] for r in rows], rtol=1e-6)
    np.testing.assert_array_equal(log.vibration.clips, [r[4] for r in rows])
    s = vibration_summary(log, vibration_metrics(log.imu_t, log.accel, log.gyro))
    # The peak over the three axes: VibeZ of the last row, 5 + 7.
    assert s["logged"] == {"source": "ArduPilot VIBE", "metric_peak": 12.0, "clips": 70.0}
    # Counted clips the log does not flag per sample: said.
    assert any("does not flag per sample" in w for w in vibration_warnings(s))


def test_replay_reports_vibration_and_writes_its_figure(tmp_path: Path) -> None:
    from dataflash import write_synthetic

    rec = helistate.synthetic_recording(seed=4, duration=20.0)
    path = tmp_path / "flight.bin"
    write_synthetic(path, rec)
    out = tmp_path / "out"
    assert main(["replay", str(path), "--out", str(out), "--notch", "23:2"]) == 0
    m = json.loads((out / "replay.json").read_text())
    v = m["vibration"]
    assert v["verdict"] == "fine" and v["notch_hz"] == pytest.approx([23.0, 46.0])
    assert (out / "replay_vibration.png").stat().st_size > 5000
    assert "vibration and clipping of the raw IMU" in (out / "report.html").read_text()
    assert any("notched at 23.0, 46.0 Hz" in w for w in m["warnings"])


def test_replay_passes_the_logs_clip_flags_to_the_filter() -> None:
    rec = helistate.synthetic_recording(seed=5, duration=10.0)
    from helistate.replay import replay
    from helistate.synthetic import synthetic_flight_log

    n = len(rec.gyro_t)
    clipped = np.zeros((n, 3), dtype=bool)
    clipped[300:320, 2] = True
    # The magnetometer measures the field as the vehicle turns: a constant one would be a
    # stuck sensor, which replay refuses.
    log = dataclasses.replace(synthetic_flight_log(rec), accel_clipped=clipped)
    r = replay(log)
    assert r.sensors.accel_clipped is not None
    assert int(r.sensors.accel_clipped.sum()) == 20
    assert r.metrics["vibration"]["clipped_samples"]["z"] == 20
    assert r.metrics["vibration"]["inclinometer_windows_clipped"] >= 1


def test_covariance_matching_scales_each_filters_noise_together() -> None:
    # Attitude: inclinometer NIS 0.04 of its dof sets λ: gyro densities and inclinometer σ
    # scale by √λ = 0.2; the compass, at 0.09, has its σ scaled by √0.09 = 0.3. Position: GPS
    # 4× its dof, λ = 4. GPS velocity has too few samples: unchanged.
    from helistate.replay import matched_noise

    cfg = helistate.EstimatorConfig.replay()
    nis = {
        "inclinometer": {"samples": 100, "with_nis": 100, "nis_mean": 0.08, "dof": 2},
        "compass": {"samples": 100, "with_nis": 100, "nis_mean": 0.09, "dof": 1},
        "gps": {"samples": 50, "with_nis": 50, "nis_mean": 12.0, "dof": 3},
        "gps_velocity": {"samples": 5, "with_nis": 5, "nis_mean": 100.0, "dof": 3},
    }
    out, factors = matched_noise(cfg, nis)
    assert factors == pytest.approx({"inclinometer": 0.04, "compass": 0.09, "gps": 4.0})
    for name, scale in (
        ("gyro_rate_noise_density", 0.2),
        ("gyro_rate_random_walk_density", 0.2),
        ("inclinometer_sigma", 0.2),
        ("compass_sigma", 0.3),
        ("accel_noise_density", 2.0),
        ("accel_bias_random_walk_density", 2.0),
        ("gps_sigma", 2.0),
        ("gps_vertical_sigma", 2.0),
        ("gps_velocity_sigma", 1.0),
    ):
        assert getattr(out, name) == pytest.approx(getattr(cfg, name) * scale), name
    # Half a step (damping 0.5) is the square root of the whole one; a step is at most 100×
    # in variance.
    half, _ = matched_noise(cfg, nis, {"inclinometer": 0.5})
    assert half.gyro_rate_noise_density == pytest.approx(cfg.gyro_rate_noise_density * 0.2**0.5)
    assert half.compass_sigma == pytest.approx(cfg.compass_sigma * 0.3)
    nis["inclinometer"]["nis_mean"] = 1e-6
    far, _ = matched_noise(cfg, nis)
    assert far.inclinometer_sigma == pytest.approx(cfg.inclinometer_sigma * 0.1)
    # Without an inclinometer the compass sets λ.
    del nis["inclinometer"]
    alone, _ = matched_noise(cfg, nis)
    assert alone.gyro_rate_noise_density == pytest.approx(cfg.gyro_rate_noise_density * 0.3)
