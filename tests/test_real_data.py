"""Replay of the real (and SITL) logs in ../shared/data and the readers' handling of them.

Bounds are 2× what was measured when they were set (measured values in the README's
verification table; re-measure with `python -m pytest tests/test_real_data.py -s`):
* sample_log_small.ulg (real VTOL, 6.5 s, nearly static): roll, pitch vs EKF2 after 2 s
  0.070°, 0.047° → bounds 0.14°, 0.09°; position vs EKF2 after aligning origins (GPS fused at
  the log's EKF2_GPS_DELAY, 110 ms), horizontal 0.68 m, vertical 0.94 m (GPS-only height
  against EKF2's baro-aided one) → 1.36 m, 1.88 m. (At 0 delay: 0.69 m, 0.98 m.)
* SITL log with ground truth: roll, pitch vs truth 0.136°, 0.158° → 0.27°, 0.31°, and at most
  1.5× EKF2's own error on the same truth (EKF2 0.145°, 0.152°: ratios 0.94, 1.04); yaw with
  the log's declination (EKF2_MAG_DECL, the autopilot's own lookup, 2.98°) 0.095° vs truth and
  0.089° vs EKF2 → 0.19°, 0.18° (EKF2 itself: 0.111° vs truth); position over the last
  second (the first 3-D fix comes at 9.5 s of 10.8 s) horizontal 0.016 m, vertical 0.010 m →
  0.033 m, 0.020 m.
* trex550 2016-09-08 (real, large hand rotations, no GPS): roll, pitch vs onboard ATT 0.461°,
  0.273° → 0.89°, 0.54°.
* sess005 (motors running, vibration): roll, pitch vs ATT 1.93°, 1.94° → 3.9° (where the
  vehicle is still the onboard pitch is 1.1–2.2° off gravity, ours within 0.6°: see
  test_where_the_helicopter_is_still…); inclinometer NIS
  mean 5.1 for 2 dof (vibration the replay configuration does not model) → below 10.3, with
  93 % accepted → at least 86 %.

Without ../shared/data these tests skip on a user's machine and fail under CI (CI=true).
Tests that need no recorded data live in test_readers.py, test_allan.py and test_pseudo.py.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from shared_data import shared_data

import helistate
from helistate import _native
from helistate.allan import resample_uniform
from helistate.cli import main
from helistate.io import read_log
from helistate.io.imu_csv import read_imu_csv
from helistate.io.readers import LogError
from helistate.replay import replay

DATA = shared_data()


def rms(m: dict, axis: str) -> float:  # type: ignore[type-arg]
    return float(m["attitude_deg"][axis]["rms"])


def test_real_vtol_log_agrees_with_ekf2() -> None:
    r = replay(read_log(DATA / "pyulog/sample_log_small.ulg"))
    m = r.metrics["vs_autopilot"]
    assert rms(m, "roll") <= 0.14 and rms(m, "pitch") <= 0.09, m["attitude_deg"]
    assert m["position"]["horizontal_rms_m"] <= 1.36, m["position"]
    assert m["position"]["vertical_rms_m"] <= 1.88, m["position"]
    gps = r.metrics["nis"]["gps"]
    assert gps["samples"] > 20 and gps["accepted_fraction"] >= 0.9, gps  # 31 of 32 (1st inits)


def test_replay_fuses_gps_at_the_delay_the_log_says() -> None:
    log = read_log(DATA / "pyulog/sample_log_small.ulg")
    assert log.parameters["EKF2_GPS_DELAY"] == 110.0
    r = replay(log)
    assert r.metrics["delays"] == {
        "gps_s": 0.11,
        "gps_source": "EKF2_GPS_DELAY = 110 ms in the log",
    }
    assert r.metrics["resets"] == [] and r.metrics["health"]["forced_releases"] == 0
    # The rows are the current-time output; the covariance trails them by the delay.
    lag = r.estimate.t - r.estimate.covariance_t
    assert np.all(lag >= 0) and np.median(lag) == pytest.approx(0.11, abs=0.006)
    given = replay(log, gps_delay=0.0)
    assert given.metrics["delays"]["gps_source"] == "given (--gps-delay)"
    # No delay: the covariance is the row's, or one that steps at most ¾ of its 10 ms period
    # plus one IMU interval (205 Hz) earlier. Measured: 39 % of rows exact (every aiding
    # sample, the barometer's too, meets the covariance at its own time), lag ≤ 7.4 ms.
    lag0 = given.estimate.t - given.estimate.covariance_t
    assert np.all(lag0 >= 0) and lag0.max() <= 0.0075 + 0.005 and np.mean(lag0 == 0) > 0.35


def test_sitl_log_against_ground_truth() -> None:
    r = replay(read_log(DATA / "pyulog/sample_logging_tagged_and_default_params.ulg"))
    ours, ekf2 = r.metrics["vs_truth"], r.metrics["autopilot_vs_truth"]
    for axis, bound in (("roll", 0.27), ("pitch", 0.31)):
        assert rms(ours, axis) <= bound, ours["attitude_deg"]
        assert rms(ours, axis) <= 1.5 * rms(ekf2, axis), (ours["attitude_deg"], ekf2)
    assert rms(ours, "yaw") <= 0.19, ours["attitude_deg"]
    assert rms(r.metrics["vs_autopilot"], "yaw") <= 0.18, r.metrics["vs_autopilot"]
    assert "EKF2_MAG_DECL" in r.metrics["heading"]["declination_source"]
    assert ours["position"]["horizontal_rms_m"] <= 0.033, ours["position"]
    assert ours["position"]["vertical_rms_m"] <= 0.020, ours["position"]


def test_sitl_takeoff_heading_follows_the_logs_declination() -> None:
    # EKF2_DECL_TYPE = 7 and EKF2_MAG_DECL = 3.32°: yaw within 0.25° RMS of EKF2 with no flag
    # (3.49° with the declination left at 0, as replay did before) → bound 0.5°, the issue's.
    r = replay(read_log(DATA / "pyulog/sample_px4_events.ulg"))
    assert r.metrics["heading"]["declination_deg"] == pytest.approx(3.323, abs=1e-3)
    assert rms(r.metrics["vs_autopilot"], "yaw") <= 0.5, r.metrics["vs_autopilot"]


def test_field_check_flags_the_vtol_magnetometer() -> None:
    # The VTOL's logged field dips −7.7° where the model says 74.9° (Trondheim, 2021): it is
    # not the Earth's field in the body frame, which is why its heading and EKF2's disagree by
    # 15.5° RMS whatever the declination; the SITL logs' dip is within 0.3° of the model's.
    field = replay(read_log(DATA / "pyulog/sample_log_small.ulg")).metrics["heading"]["field"]
    assert field["consistent_with_model"] is False
    assert field["dip_minus_model_deg"] == pytest.approx(-82.6, abs=0.5)
    sitl = replay(read_log(DATA / "pyulog/sample_px4_events.ulg")).metrics["heading"]["field"]
    assert sitl["consistent_with_model"] is True
    assert abs(sitl["dip_minus_model_deg"]) < 0.6


# Issue 17's table: yaw RMS vs the autopilot with defaults, and the magnetometer's dip
# (median, half the 16–84 % range) against the model's inclination where the log has a fix.
# Measured: sample_log_small 15.5° (dip −7.7° vs 74.9°); the two SITL logs 0.09° and 0.25°
# (dip within 0.3° of the model, spread 0.25–0.34°); trex 2016-08-09_11_35 3.2° (dip 5.5° vs
# 14.0°, spread 8.9°); trex 2016-09-08 4.5° (no fix; spread 6.7°); sess005 8.4° (no fix, motors
# running; spread 13.0°). Where yaw is more than 1° off, the dip shows a magnetometer that
# does not measure the Earth's field alone, so the autopilot's heading from it is no reference.
HEADING_LOGS = [
    "pyulog/sample_log_small.ulg",
    "pyulog/sample_logging_tagged_and_default_params.ulg",
    "pyulog/sample_px4_events.ulg",
    "trex550_sysid_px4log/2016-08-09_11_35_37.px4log",
    "trex550_sysid_px4log/2016-09-08_10_32_26.px4log",
    "trex550_sysid_px4log/sess005_log001.px4log",
]


@pytest.mark.parametrize("name", HEADING_LOGS)
def test_yaw_within_a_degree_of_the_autopilot_or_the_magnetometer_is_disturbed(name: str) -> None:
    r = replay(read_log(DATA / name))
    yaw = rms(r.metrics["vs_autopilot"], "yaw")
    field = r.metrics["heading"]["field"]
    disturbed = field.get("consistent_with_model") is False or field["dip_spread_deg"] > 3.0
    if yaw > 1.0:
        assert disturbed, (yaw, field)
    else:
        # A clean magnetometer: dip steady and, where the model is known, on it.
        assert not disturbed and field["dip_spread_deg"] < 0.7, (yaw, field)


def test_helicopter_px4log_large_rotations() -> None:
    r = replay(read_log(DATA / "trex550_sysid_px4log/2016-09-08_10_32_26.px4log"))
    m = r.metrics["vs_autopilot"]
    assert rms(m, "roll") <= 0.89 and rms(m, "pitch") <= 0.54, m["attitude_deg"]
    assert r.estimate.position is None  # no GPS fix in this log


def test_motors_running_px4log_runs_and_reports_nis() -> None:
    r = replay(read_log(DATA / "trex550_sysid_px4log/sess005_log001.px4log"))
    assert np.all(np.isfinite(r.estimate.quaternion))
    nis = r.metrics["nis"]
    for name in ("inclinometer", "compass"):
        assert math.isfinite(nis[name]["nis_mean"]) and nis[name]["samples"] > 100
    assert (
        nis["inclinometer"]["nis_mean"] < 10.3 and nis["inclinometer"]["accepted_fraction"] >= 0.86
    )
    m = r.metrics["vs_autopilot"]
    assert rms(m, "roll") <= 3.9 and rms(m, "pitch") <= 3.9, m["attitude_deg"]


def test_where_the_helicopter_is_still_the_onboard_attitude_is_off_gravity() -> None:
    # Issue 12's evidence for sess005 (tilt 1.97°, 1.99° RMS off the onboard ATT): in its two
    # quiet windows (25.1–28.9 s and 37.2–47.3 s, motors stopped: VIBE < 0.1 m/s²) the
    # onboard pitch is 2.21° and 1.09° off the gravity direction, ours 0.58° and 0.42°
    # (roll: onboard 0.42°, 0.08°; ours 0.45°, 0.48°). The onboard offset moves by 1.12°
    # between the windows, which no constant accelerometer bias does. Bounds: onboard pitch
    # off by more than 0.9° in both (half the smaller), ours within 0.65° on both axes
    # (measured 0.58°), the onboard offset's change over 0.55° (half of it).
    r = replay(read_log(DATA / "trex550_sysid_px4log/sess005_log001.px4log"))
    windows = r.metrics["quiet_windows"]
    assert [round(w["from_s"]) for w in windows] == [25, 37]
    onboard = np.array([w["autopilot_minus_gravity_deg"] for w in windows])
    ours = np.array([w["ours_minus_gravity_deg"] for w in windows])
    assert np.all(np.abs(onboard[:, 1]) > 0.9), onboard
    assert np.all(np.abs(ours) < 0.65), ours
    assert abs(onboard[0, 1] - onboard[1, 1]) > 0.55, onboard
    assert sum("off the gravity direction" in w for w in r.metrics["warnings"]) == 2
    # On the quiet logs both estimates sit on gravity: the diagnostic is not a bias of ours
    # (sample_px4_events: both within 0.17°, measured 0.16°).
    quiet = replay(read_log(DATA / "pyulog/sample_px4_events.ulg")).metrics["quiet_windows"]
    assert len(quiet) == 2
    for w in quiet:
        assert max(map(abs, w["ours_minus_gravity_deg"] + w["autopilot_minus_gravity_deg"])) < 0.2


def truncated(src: Path, tmp: Path, fraction: float) -> Path:
    data = src.read_bytes()
    out = tmp / src.name
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


@pytest.mark.parametrize(
    "name",
    ["pyulog/sample_log_small.ulg", "trex550_sysid_px4log/2016-09-08_10_32_26.px4log"],
)
def test_truncated_logs_are_read_up_to_the_cut(tmp_path: Path, name: str) -> None:
    # Cut at 61 % as power lost while logging would: what precedes the cut is read, and the
    # cut is said; a few bytes left of the header is an error.
    whole = read_log(DATA / name)
    cut = read_log(truncated(DATA / name, tmp_path, 0.6137))
    assert any("truncated inside" in w for w in cut.warnings), cut.warnings
    assert 0.4 * whole.duration < cut.duration < 0.8 * whole.duration
    np.testing.assert_array_equal(cut.imu_t, whole.imu_t[: len(cut.imu_t)])
    with pytest.raises(LogError):
        read_log(truncated(DATA / name, tmp_path, 0.0005))


def test_replay_cli_writes_outputs(tmp_path: Path) -> None:
    out = tmp_path / "replay"
    assert main(["replay", str(DATA / "pyulog/sample_log_small.ulg"), "--out", str(out)]) == 0
    for name in ("replay.json", "report.html", "replay_attitude.png", "replay_position.png"):
        assert (out / name).stat().st_size > 500
    written = json.loads((out / "replay.json").read_text())
    assert "vs_autopilot" in written
    assert written["delays"]["gps_s"] == 0.11 and written["resets"] == []
    assert written["counters"]["gps"]["accepted"] > 20


def test_replay_cli_uses_config_and_declination(tmp_path: Path) -> None:
    import dataclasses

    from helistate.io import PseudoConfig

    src = DATA / "pyulog/sample_log_small.ulg"
    cfg = dataclasses.replace(helistate.EstimatorConfig.replay(), gps_sigma=7.0)
    path = tmp_path / "estimator.toml"
    cfg.to_toml(path)
    out = tmp_path / "replay"
    args = ["replay", str(src), "--out", str(out), "--config", str(path), "--declination", "9"]
    assert main(args) == 0
    written = json.loads((out / "replay.json").read_text())
    # The CLI's metrics are those of the same replay from Python with that config...
    direct = replay(read_log(src), cfg, PseudoConfig(declination_deg=9.0))
    assert written == json.loads(json.dumps(direct.metrics))
    # ...and both settings reached the filter: a default replay differs in position and yaw.
    default = replay(read_log(src)).metrics["vs_autopilot"]
    ours = written["vs_autopilot"]
    assert ours["position"] != default["position"]
    assert ours["attitude_deg"]["yaw"] != default["attitude_deg"]["yaw"]


def test_allan_on_the_static_mpu6050_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = DATA / "sensorfusion_mpu6050_static/mpu6050_static_10min.csv"
    t, gyro, _ = read_imu_csv(src)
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


def test_read_sensor_log() -> None:
    from helistate.io import pseudo_measurements, read_sensor_log, read_ulog

    a = read_sensor_log(DATA / "pyulog/sample_log_small.ulg")
    b = pseudo_measurements(read_ulog(DATA / "pyulog/sample_log_small.ulg"))
    assert a == b and len(a.gyro[0]) == 1298 and len(a.inclinometer[0]) > 50
    assert helistate.read_sensor_log is read_sensor_log
    e = helistate.estimate(a, helistate.EstimatorConfig.replay())
    assert e.position is not None


#: Covariance matching on the real logs (issue 12), measured: mean NIS / dof after matching
#: 0.91–1.06 (before: 0.0012–3.2), in 2 or 3 runs, and the worse of the roll and pitch RMS
#: differences to the autopilot after / before, per log. Each sensor's gate stays where the
#: configured noise put it (:func:`helistate.replay.kept_gates`), so the tilt channel is the
#: unmatched one but for the initial transient.
MATCHING = {
    "pyulog/sample.ulg": 1.0009,  # 0.0828°, 0.0549° both ways
    "pyulog/sample_px4_events.ulg": 1.0010,  # 0.0342°, 0.0531°; GPS NIS 0.0012 → 0.999
    "trex550_sysid_px4log/2016-09-08_10_32_26.px4log": 0.9604,  # 0.458° → 0.436°, 0.272° → 0.262°
    # 2.000° → 2.110°, 1.970° → 1.966° (yaw 7.03°, 8.37° before the compass took its tilt from
    # the estimate): the onboard attitude is 1–2° off gravity here
    # (test_where_the_helicopter_is_still_the_onboard_attitude_is_off_gravity); against gravity the
    # matched tilt is closer in both quiet windows, both axes.
    "trex550_sysid_px4log/sess005_log001.px4log": 1.0548,
}


@pytest.mark.parametrize("name", sorted(MATCHING))
def test_covariance_matching_brings_the_nis_to_its_dof(name: str) -> None:
    # Bounds: every sensor's NIS within MATCHED (1.25) of its dof, the matching's own stopping
    # rule (the issue asks for a factor 2); the tilt ratio within 0.2 % of the measured one.
    from helistate.replay import MATCHED

    log = read_log(DATA / name)
    plain, matched = replay(log), replay(log, adapt_noise=True)
    for sensor, s in matched.metrics["nis"].items():
        ratio = s["nis_mean"] / s["dof"]
        assert 1 / MATCHED <= ratio <= MATCHED, (sensor, ratio)
    worst = max(
        rms(matched.metrics["vs_autopilot"], a) / rms(plain.metrics["vs_autopilot"], a)
        for a in ("roll", "pitch")
    )
    assert worst <= MATCHING[name] + 0.002, worst
    assert matched.metrics["adapted_noise"]["runs"] >= 2
    if "sess005" in name:
        # Against gravity, where the helicopter is still, the matched tilt is closer in three
        # of the four (window, axis) pairs and 0.016° further in the fourth (measured: roll
        # and pitch −0.445°, −0.559° → −0.297°, −0.446° from 25 s; −0.484°, +0.408° →
        # −0.499°, +0.402° from 37 s): closer overall, and nowhere further by 0.03°.
        pairs = [
            (abs(a), abs(b))
            for p, m in zip(
                plain.metrics["quiet_windows"], matched.metrics["quiet_windows"], strict=True
            )
            for a, b in zip(p["ours_minus_gravity_deg"], m["ours_minus_gravity_deg"], strict=True)
        ]
        assert sum(b for _, b in pairs) < sum(a for a, _ in pairs), pairs
        assert all(b <= a + 0.03 for a, b in pairs), pairs


def test_kept_gates_keeps_each_gate_in_innovation_units() -> None:
    import dataclasses

    from helistate.replay import kept_gates

    configured = dataclasses.replace(helistate.EstimatorConfig.replay(), compass_gate=9.0)
    matched = dataclasses.replace(
        configured,
        inclinometer_sigma=configured.inclinometer_sigma / 2,  # λ = 1/4
        compass_sigma=configured.compass_sigma * 3,  # λ = 9
        gps_velocity_sigma=configured.gps_velocity_sigma * 0.1,
    )
    kept = kept_gates(configured, matched)
    assert kept.inclinometer_gate == pytest.approx(4 * _native.chi2_quantile(0.9999, 2))
    assert kept.compass_gate == pytest.approx(1.0)  # its own 9, over λ = 9
    assert kept.gps_gate == 0.0  # unscaled: still the gate probability's
    assert kept.gps_velocity_gate == pytest.approx(100 * _native.chi2_quantile(0.9999, 3))
    assert kept.inclinometer_sigma == matched.inclinometer_sigma
    ungated = dataclasses.replace(configured, gate_probability=1.0)
    assert kept_gates(ungated, matched).inclinometer_gate == math.inf


def test_matched_noise_leaves_the_tilt_where_the_gate_does_not_intervene() -> None:
    # The property the matching rests on: the tilt channel's process and aiding noise scaled
    # together give the same tilt. sample.ulg with the gate off: identical to 1e-9 rad.
    import dataclasses

    cfg = dataclasses.replace(helistate.EstimatorConfig.replay(), gate_probability=1.0)
    log = read_log(DATA / "pyulog/sample.ulg")
    plain, matched = replay(log, cfg), replay(log, cfg, adapt_noise=True)
    assert matched.metrics["nis"]["inclinometer"]["nis_mean"] / 2 == pytest.approx(1.0, abs=0.1)
    for a in ("roll", "pitch"):
        assert rms(matched.metrics["vs_autopilot"], a) == pytest.approx(
            rms(plain.metrics["vs_autopilot"], a), rel=0.02
        )


# Measured roll / pitch / yaw RMS [deg] against the simulator's SIM (ours; ArduCopter EKF3),
# with the replay's default configuration for each flight: the loiter (gravity model,
# cascade) 0.09 / 0.08 / 0.08 (0.17 / 0.16 / 0.67); the manoeuvring flight (accelerated: the
# compensated coupled filter) 0.55 / 0.37 / 0.64 (0.13 / 0.13 / 0.99); the IMU logged at
# 25 Hz in both. Bounds 2× ours, the manoeuvres' yaw held to 1° (the gravity model there:
# 0.76 / 0.82 / 1.00). The share of samples with the truth inside ±3σ on all three axes
# (0.973 for a consistent filter): measured 1.000 in the loiter, 0.994 in the manoeuvres
# (0.795 with the accelerometer taken for gravity, over-confident).
@pytest.mark.parametrize(
    ("name", "bounds", "autopilot", "inside"),
    [
        ("yfysiks_sitl_copter_00000002.BIN", (0.18, 0.16, 0.16), (0.165, 0.164, 0.673), 0.99),
        ("skapila_sitl_copter_00000006.BIN", (1.1, 0.74, 1.0), (0.129, 0.125, 0.994), 0.97),
    ],
)
def test_ardupilot_sitl_logs_are_scored_against_the_simulators_truth(
    name: str,
    bounds: tuple[float, float, float],
    autopilot: tuple[float, float, float],
    inside: float,
) -> None:
    log = read_log(DATA / "external" / name)
    assert log.truth is not None and log.truth.position is not None
    r = replay(log)
    ours, ekf3 = r.metrics["vs_truth"], r.metrics["autopilot_vs_truth"]
    for axis, bound, theirs in zip(("roll", "pitch", "yaw"), bounds, autopilot, strict=True):
        assert rms(ours, axis) <= bound, ours["attitude_deg"]
        assert rms(ekf3, axis) == pytest.approx(theirs, abs=1e-3), ekf3["attitude_deg"]
    assert ours["attitude_inside_3sigma"]["all"] >= inside, ours["attitude_inside_3sigma"]
    # Position against the truth, the loiter's two IMU pauses (15 s, 35 s) included: measured
    # 0.023 and 0.10 m (68 m at the second pause when the output integrated across it).
    assert ours["position"]["horizontal_rms_m"] <= 0.25, ours["position"]
    # The truth's position is in the log's NED: the autopilot's is centimetres from it
    # (measured 0.023 and 0.112 m).
    assert ekf3["position"]["horizontal_rms_m"] < 0.23, ekf3["position"]


def test_ulog_sensor_instances_are_chosen_and_named() -> None:
    from helistate.io import Instances
    from helistate.io.imu_rate import ImuRateError

    path = DATA / "pyulog/sample_logging_tagged_and_default_params.ulg"
    default = read_log(path)
    assert default.sensors["imu"] == "sensor_combined (PX4's selected IMU)"
    chosen = read_log(path, Instances(imu=2, mag=1, gps=0))
    assert chosen.sensors["imu"].startswith("vehicle_imu instance 2")
    assert chosen.sensors["mag"].startswith("sensor_mag instance 1")
    # vehicle_imu is logged at 2 Hz here, each record the integral over its own few ms: not
    # the logging period's, so the replay judges it as a sample per period and refuses it.
    assert not chosen.imu_integrated
    with pytest.raises(ImuRateError, match="below the 10 Hz"):
        replay(chosen)
    with pytest.raises(
        LogError, match=r"vehicle_imu instance 3: not in the log \(instances logged: \[0, 1, 2\]\)"
    ):
        read_log(path, Instances(imu=3))
