"""The public logs of ../shared/data/external (other autopilots, firmware generations and
vehicles) and the damaged ones, each through ``helistate replay`` as a user would run it: a
result, or a one-line refusal a user can act on, never a traceback.

Bounds are 2× what was measured when they were set (benchmarks/external_logs.py prints the
table, docs/LOGS.md holds it), roll / pitch / yaw RMS [deg]:
* dronekit_la_log171.bin (ArduCopter 3.3, TimeMS, EKF1; ends in a crash, upside down;
  accelerated flight: the compensated coupled filter) vs the autopilot 3.68 / 3.89 / 7.32 →
  7.4 / 7.8 / 14.6 (the gravity model: 4.36 / 5.12 / 15.8, its yaw hanging on a reset to the
  compass after an inclinometer rejected in accelerated flight);
* px4tools_01_07_59.px4log (PX4 2015 octocopter, ATT without quaternions; accelerated) vs
  ATT's Euler angles 0.63 / 0.70 / 2.83 → 1.3 / 1.4 / 5.7 (the gravity model: 1.67 / 2.01 /
  3.51);
* yfysiks SITL loiter (gravity model) vs truth 0.09 / 0.08 / 0.08 → 0.18 / 0.16 / 0.16;
* skapila SITL manoeuvres, IMU at 25 Hz (accelerated) vs truth 0.55 / 0.37 / 0.64 → 1.1 /
  0.74, yaw held to 1.0 (its autopilot: 0.99);
* auterion_esc_status_log.ulg (sensor_combined at 9.6 Hz): refused, exit 2.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from shared_data import shared_data

DATA = shared_data()
LOGS = sorted(
    p
    for folder in ("external", "damaged")
    for p in (DATA / folder).iterdir()
    if p.suffix.lower() in (".bin", ".ulg", ".px4log", ".tlog")
)


@pytest.fixture(scope="module")
def replays(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Every log through the command line once: exit code, stderr, and replay.json."""
    out: dict[str, Any] = {}
    for log in LOGS:
        folder = tmp_path_factory.mktemp(log.stem)
        r = subprocess.run(
            ["helistate", "replay", str(log), "--out", str(folder)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        metrics = None
        if (folder / "replay.json").exists():
            metrics = json.loads((folder / "replay.json").read_text())
        out[log.name] = {"rc": r.returncode, "stderr": r.stderr, "metrics": metrics}
    return out


def rms(block: dict[str, Any], axis: str) -> float:
    return float(block["attitude_deg"][axis]["rms"])


def test_every_log_replays_or_is_refused_in_one_line(replays: dict[str, Any]) -> None:
    assert len(replays) >= 7, sorted(replays)
    for name, r in replays.items():
        assert "Traceback" not in r["stderr"], (name, r["stderr"])
        if r["rc"] == 0:
            assert r["metrics"] is not None, name
        else:
            errors = [line for line in r["stderr"].splitlines() if line.startswith("helistate:")]
            assert r["rc"] == 2 and len(errors) == 1, (name, r["stderr"])


def test_a_pre_2015_dataflash_log_is_read_with_its_own_estimator_and_declination(
    replays: dict[str, Any],
) -> None:
    m = replays["dronekit_la_log171.bin"]["metrics"]
    assert m["references"]["autopilot"].startswith("ArduPilot EKF (before EKF2) (EKF1 core 0")
    h = m["heading"]
    # COMPASS_AUTODEC = 1 with a logged COMPASS_DEC of 0: the lookup at the first fix (2015).
    assert "COMPASS_AUTODEC = 1" in h["declination_source"], h["declination_source"]
    assert h["declination_deg"] == pytest.approx(12.39, abs=0.01)
    assert "2015.89" in h["declination_source"]
    assert m["imu"]["sensors"]["imu"].startswith("IMU 0 (the first; logged: 0, 1, 2)")
    assert m["imu"]["sensors"]["mag"].startswith("MAG 0 (COMPASS_PRIMARY")
    ours = m["vs_autopilot"]
    assert m["configuration"]["chosen"].startswith("accelerated flight (17%")
    for axis, bound in (("roll", 7.4), ("pitch", 7.8), ("yaw", 14.6)):
        assert rms(ours, axis) <= bound, ours["attitude_deg"]
    assert m["has_position"]


def test_a_crash_costs_the_coupled_filter_its_position_for_seconds_not_for_good() -> None:
    # Flying, the compensated coupled filter is 0.80 m RMS from the autopilot horizontally
    # (max 1.7 m; bound 1.6 m). Upside down after the crash (228 s), with the accelerometer
    # clipped in the tumble, its GPS is rejected and the position runs up to 100 m off for 7 s,
    # until the GPS reset (247.6 s); from then it is back (measured 0.15 m RMS over the last
    # 6 s; bound 0.3 m). The gravity cascade, whose attitude needs no GPS, keeps 1.9 m RMS over
    # the whole log.
    from helistate.io import read_log
    from helistate.io.flightlog import Reference
    from helistate.replay import position_difference, replay

    log = read_log(DATA / "external" / "dronekit_la_log171.bin")
    r = replay(log)
    ap, est = log.autopilot, r.estimate
    assert ap is not None and ap.position is not None and ap.position_t is not None
    assert est.position is not None

    def horizontal(t0: float, t1: float) -> dict[str, float]:
        k = (ap.position_t >= t0) & (ap.position_t < t1)
        ref = Reference(ap.attitude_t, ap.quaternion, ap.position_t[k], ap.position[k])
        return position_difference(est.t, est.position, ref, t0)

    flying = horizontal(float(est.t[0]) + 2.0, 225.0)
    assert flying["horizontal_rms_m"] < 1.6, flying
    assert [x["kind"] for x in r.metrics["resets"]][-1] == "gps_rejected"
    recovered = horizontal(250.0, 256.0)
    assert recovered["horizontal_rms_m"] < 0.3, recovered


def test_an_attitude_without_quaternions_is_compared_by_its_euler_angles(
    replays: dict[str, Any],
) -> None:
    m = replays["px4tools_01_07_59.px4log"]["metrics"]
    assert "Euler angles" in m["references"]["autopilot"]
    ours = m["vs_autopilot"]
    for axis, bound in (("roll", 1.3), ("pitch", 1.4), ("yaw", 5.7)):
        assert rms(ours, axis) <= bound, ours["attitude_deg"]


def test_ardupilot_sitl_logs_against_their_truth(replays: dict[str, Any]) -> None:
    loiter = replays["yfysiks_sitl_copter_00000002.BIN"]["metrics"]
    for axis, bound in (("roll", 0.18), ("pitch", 0.16), ("yaw", 0.16)):
        assert rms(loiter["vs_truth"], axis) <= bound, loiter["vs_truth"]["attitude_deg"]
    flying = replays["skapila_sitl_copter_00000006.BIN"]["metrics"]
    assert loiter["configuration"]["chosen"].startswith("not accelerated flight")
    for axis, bound in (("roll", 1.1), ("pitch", 0.74), ("yaw", 1.0)):
        assert rms(flying["vs_truth"], axis) <= bound, flying["vs_truth"]["attitude_deg"]
    assert flying["references"] == {
        "autopilot": "ArduPilot EKF3 (XKF1 core 0; attitude ATT, its output)",
        "truth": "ArduPilot SITL (SIM)",
    }
    # The coupled filter leaves the inclinometer unused in aided flight: the handful it fused
    # while aligning (7) say nothing about its noise, and no NIS warning is made of them.
    assert flying["nis"]["inclinometer"]["with_nis"] < 10
    assert not any(w.startswith("inclinometer: mean NIS") for w in flying["warnings"])
    # Both IMUs logged at 25 Hz: the replay says what that costs.
    assert any("IMU logged at 25.0 Hz" in w for w in flying["warnings"]), flying["warnings"]


def test_an_imu_logged_too_slowly_is_refused(replays: dict[str, Any]) -> None:
    r = replays["auterion_esc_status_log.ulg"]
    assert r["rc"] == 2 and r["metrics"] is None
    assert "IMU logged at 9.6 Hz, below the 10 Hz a replay needs" in r["stderr"], r["stderr"]


@pytest.mark.parametrize(
    ("name", "source", "bound"),
    [
        # Measured: 0.41, 0.11, 0.034, 0.025 m over climbs of 16.7, 8.6, 7.4, 2.8 m.
        ("external/dronekit_la_log171.bin", "ArduPilot BARO", 0.82),
        ("external/skapila_sitl_copter_00000006.BIN", "ArduPilot BARO", 0.22),
        ("external/px4tools_01_07_59.px4log", "PX4 sdlog2 SENS", 0.068),
        ("pyulog/sample_px4_events.ulg", "PX4 vehicle_air_data", 0.05),
    ],
)
def test_the_barometer_is_read_in_pascals(name: str, source: str, bound: float) -> None:
    from helistate.io import read_log

    baro = read_log(DATA / name).baro
    assert baro is not None and baro.source == source and baro.altitude is not None
    # The height the autopilot computed is the pressure's, by the standard atmosphere
    # (h = 44 330.77 (1 − (p/p₀)^0.190263) m about the first sample), to its own rounding.
    height = 44_330.77 * (1.0 - (baro.pressure / baro.pressure[0]) ** 0.190263)
    assert np.abs(height - (baro.altitude - baro.altitude[0])).max() < bound
