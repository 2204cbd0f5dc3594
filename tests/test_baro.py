"""Barometric height (docs/EQUATIONS.md B1–B6): what the barometer buys, that the height σ stays
honest with it, ground effect, its bias reset, and the logs' barometers reaching the filter."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate.io import read_log
from helistate.io.baro import baro_height, pressure_height
from helistate.io.pseudo import PseudoConfig
from helistate.replay import log_baro_delay, replay
from helistate.sensorlog import SensorLog

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"

#: GPS height as poor as a consumer receiver's, a 20 Hz barometer 0.3 m noisy, its zero 25 m
#: off, drifting 5 mm/s and walking 0.02 m/√s (the simulator's defaults).
FLIGHT = {"gps_vertical_sigma": 3.0, "duration": 120.0, "baro_sigma": 0.3}


def _vertical(seed: int, structure: str, baro: bool, **sim: float | str) -> tuple[float, float]:
    """Vertical RMS error [m] and mean squared normalised error of one run."""
    over: dict[str, float | str] = {**FLIGHT, **sim}
    if baro:
        over["baro_rate"] = 20.0
    rec = helistate.synthetic_recording(seed, **over)
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(),
        gps_vertical_sigma=3.0,
        baro_sigma=0.3,
        structure=structure,
        # The lively flight starts in the air: nothing below it is ground.
        baro_ground_effect_height=0.0,
    )
    est = helistate.estimate(rec.sensor_log(), cfg)
    assert est.position is not None and est.position_sigma is not None
    idx = est.first_index + np.arange(len(est.t))
    e = est.position[:, 2] - rec.truth_position[idx, 2]
    return float(np.sqrt(np.mean(e**2))), float(np.mean((e / est.position_sigma[:, 2]) ** 2))


@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_the_barometer_more_than_halves_the_height_error_and_its_sigma_stays_honest(
    structure: str,
) -> None:
    # 6 seeds. Measured (benchmarks/baro.py, 20 seeds): 0.81 → 0.31 m (cascade), 0.84 → 0.31 m
    # (coupled); mean z² 0.64 with the barometer: the bias's random walk, configured at
    # 0.05 m/√s, is cautious against the simulated 0.02 m/√s and 5 mm/s.
    without = [_vertical(s, structure, False) for s in range(6)]
    with_baro = [_vertical(s, structure, True) for s in range(6)]
    rms0 = np.mean([r for r, _ in without])
    rms1 = np.mean([r for r, _ in with_baro])
    assert rms1 < 0.5 * rms0, (rms0, rms1)
    z2 = np.mean([z for _, z in with_baro])
    assert 0.3 < z2 < 1.2, z2


def _hover(ground_effect: float) -> helistate.Estimate:
    rec = helistate.synthetic_recording(
        2, **FLIGHT, baro_rate=20.0, trajectory="hover", ground_clearance=1.0
    )
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(),
        gps_vertical_sigma=3.0,
        baro_sigma=0.3,
        baro_ground_effect_height=ground_effect,
    )
    return helistate.estimate(rec.sensor_log(), cfg)


def test_in_ground_effect_the_barometer_is_not_used_and_gps_holds_the_height() -> None:
    # A hover 1.0–1.4 m above the ground, the barometer reading 0.45–0.75 m low in the
    # downwash: below 2 m above its first reading it is not used, and the estimate is GPS's.
    est = _hover(2.0)
    # The first reading sets the bias ("not_initialised", 3); every other is "not_used" (6).
    assert est.baro.status[0] == 3 and np.all(est.baro.status[1:] == 6)
    assert est.counters["baro"]["skipped"] == len(est.baro.t)
    # Without the handling it is used throughout (all but the first reading, which sets its
    # bias): a steady downwash error is then part of the bias GPS teaches it.
    used = _hover(0.0)
    assert np.mean(used.baro.status == 1) > 0.99


def test_a_barometer_step_resets_its_bias_not_the_height() -> None:
    # A 30 m step in the reading at 60 s (a pressure port blocked, a door opened): rejected,
    # then after 5 s (`baro_reset_timeout`) its bias is reset to the estimate, which GPS kept.
    rec = helistate.synthetic_recording(1, **FLIGHT, baro_rate=20.0)
    t, h = rec.baro_t, rec.baro.copy()
    h[t >= 60.0] += 30.0
    log = rec.sensor_log()
    stepped = SensorLog(
        gyro=log.gyro, accel=log.accel, inclinometer=log.inclinometer,
        compass=log.compass, gps=log.gps, baro=(t, h),
    )  # fmt: skip
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(),
        gps_vertical_sigma=3.0,
        baro_sigma=0.3,
        baro_ground_effect_height=0.0,
    )
    est = helistate.estimate(stepped, cfg)
    kinds = list(est.resets.kind)
    assert kinds == ["baro_rejected"], kinds
    assert est.resets.t[0] == pytest.approx(65.0, abs=0.1)
    idx = est.first_index + np.arange(len(est.t))
    assert est.position is not None
    e = np.abs(est.position[:, 2] - rec.truth_position[idx, 2])
    # Measured: at most 1.5 m anywhere (GPS's 3 m holds the height while it is rejected).
    assert e.max() < 3.0, e.max()
    after = est.baro.status[t > 66.0]
    assert np.mean(after == 1) > 0.99


def test_the_isa_height_of_a_pressure() -> None:
    # ISA: 101 325 Pa at 0 m, 89 875 Pa at 1000 m, 79 495 Pa at 2000 m (U.S. Standard
    # Atmosphere 1976, table I).
    h = pressure_height(np.array([101_325.0, 89_874.6, 79_495.2]))
    assert h == pytest.approx([0.0, 1000.0, 2000.0], abs=0.5)


def test_a_logs_barometer_reaches_the_filter() -> None:
    log = read_log(DATA / "external/dronekit_la_log171.bin")
    assert log.baro is not None and log.baro.source == "ArduPilot BARO"
    heights = baro_height(log.baro)
    assert heights is not None and len(heights[0]) == len(log.baro.t)
    r = replay(log)
    counters = r.estimate.counters["baro"]
    # Measured: 1474 of its 2383 readings fused, 567 in ground effect, the rest before GPS.
    assert counters["accepted"] > 1000, counters
    assert replay(log, pseudo=PseudoConfig(use_baro=False)).estimate.counters["baro"] == {
        k: 0 for k in counters
    }


def test_a_sensor_log_with_a_barometer_round_trips_through_csv(tmp_path: Path) -> None:
    rec = helistate.synthetic_recording(0, duration=5.0, baro_rate=20.0)
    log = rec.sensor_log()
    assert len(log.baro[0]) == 101
    log.to_csv(tmp_path / "log.csv")
    assert SensorLog.from_csv(tmp_path / "log.csv") == log


def test_the_replay_takes_the_barometer_delay_the_log_says_and_reports_what_it_did() -> None:
    skapila = read_log(DATA / "external/skapila_sitl_copter_00000006.BIN")
    assert log_baro_delay(skapila) == (0.06, "EK3_HGT_DELAY = 60 ms in the log")
    small = read_log(DATA / "pyulog/sample_log_small.ulg")
    assert log_baro_delay(small) == (0.0, "EKF2_BARO_DELAY = 0 ms in the log")
    r = replay(skapila)
    assert r.config.baro_delay == 0.06
    b = r.metrics["barometer"]
    assert b["source"] == "ArduPilot BARO" and b["delay_s"] == 0.06
    assert b["readings"] == len(r.estimate.baro.t)
    # Measured: 387 fused, the rest before GPS or within 2 m of the ground.
    assert b["fused"] > 300 and b["not_used_in_ground_effect"] > 0, b


@pytest.mark.parametrize("vehicle", ["a109", "xcell"])
def test_both_helicopters_fly_with_a_barometer(vehicle: str) -> None:
    # The paper's manoeuvre (15 s A109, 10 s X-Cell), GPS height 3 m noisy, the controller on
    # the truth so that the estimate alone differs. Measured over seeds 0–2: vertical RMS
    # 1.25 → 0.64 m (A109), 1.43 → 0.76 m (X-Cell): in so short a flight the bias keeps most
    # of the first fixes' error, which GPS has had a few seconds to average.
    from helistate.scenario import Scenario

    rms = {}
    for rate in (0.0, 20.0):
        errors = []
        for seed in range(3):
            sc = Scenario.from_dict(
                {
                    "vehicle": vehicle,
                    "sensors": {"gps": {"vertical_sigma": 3.0}, "baro": {"rate": rate}},
                    "estimator": {
                        "gps_vertical_sigma": 3.0,
                        "baro_sigma": 0.3,
                        "baro_ground_effect_height": 0.0,
                    },
                }
            )
            r = helistate.simulate(sc, "truth", seed)
            assert len(r.sensors.baro[0]) == (0 if rate == 0 else round(sc.duration * rate) + 1)
            assert r.estimate.position is not None
            e = r.estimate.position[:, 2] - r.truth.position[:, 2]
            errors.append(np.sqrt(np.nanmean(e**2)))
        rms[rate] = np.mean(errors)
    assert rms[20.0] < 0.7 * rms[0.0], rms
