"""The filters in single precision (``EstimatorConfig(scalar="f32")``, what a Cortex-M4F's
FPU computes; issue 18): as consistent as in f64 in the closed loop, as accurate, and within
a hair of the f64 estimate on every real log."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from shared_data import shared_data
from test_closed_loop import assert_consistent

import helistate
from helistate import EstimatorConfig, rotations
from helistate.io import read_log
from helistate.montecarlo import run_monte_carlo
from helistate.scenario import Scenario


def with_scalar(sc: Scenario, scalar: str) -> Scenario:
    return sc.replace(estimator=dataclasses.replace(sc.estimator, scalar=scalar))


def test_f32_filters_are_consistent_in_the_closed_loop_monte_carlo() -> None:
    # The f64 test's 100 seeds and bounds (test_closed_loop.assert_consistent) with the f32
    # filters feeding the controller. Measured (seeds 0–99): attitude 6.2257 ± 0.2405,
    # position 5.9822 ± 0.0903 (f64: 6.226 ± 0.241, 5.981 ± 0.090).
    assert_consistent(run_monte_carlo(with_scalar(Scenario.paper("a109"), "f32"), runs=100))


def rms_errors(sc: Scenario, seeds: range) -> tuple[float, float]:
    """Attitude [deg] and position [m] RMS error of the filter-fed runs after 1 s."""
    att, pos = [], []
    for seed in seeds:
        r = helistate.simulate(sc, "filter", seed)
        k = r.t >= 1.0
        e = rotations.attitude_error(r.truth.quaternion[k], r.estimate.quaternion[k])
        att.append(np.mean(np.sum(e * e, axis=1)))
        d = r.truth.position[k] - r.estimate.position[k]
        pos.append(np.mean(np.sum(d * d, axis=1)))
    return float(np.degrees(np.sqrt(np.mean(att)))), float(np.sqrt(np.mean(pos)))


def test_f32_and_f64_are_equally_accurate_in_the_closed_loop() -> None:
    # The issue asks for < 10 %. Measured over seeds 0–19: attitude 0.252527° (f64) and
    # 0.252526° (f32), position 0.080866 m and 0.080867 m: relative differences 2.2e-6 and
    # 2.3e-5. The second bound, 5e-5, is 2× the larger: it catches single precision starting
    # to cost accuracy long before 10 % does.
    base = Scenario.paper("a109")
    f64 = rms_errors(base, range(20))
    f32 = rms_errors(with_scalar(base, "f32"), range(20))
    for a, b in zip(f64, f32, strict=True):
        assert abs(b / a - 1.0) < 0.10
        assert abs(b / a - 1.0) < 5e-5, (f64, f32)
    # And it is another computation, not the f64 one relabelled.
    r64 = helistate.simulate(base, "filter", 0)
    r32 = helistate.simulate(with_scalar(base, "f32"), "filter", 0)
    assert 0 < np.max(np.abs(r64.estimate.position - r32.estimate.position)) < 1e-3


#: Every flight log of ../shared/data (the damaged ones are the readers' business).
LOGS = (
    "pyulog/sample.ulg",
    "pyulog/sample_px4_events.ulg",
    "pyulog/sample_logging_tagged_and_default_params.ulg",
    "pyulog/sample_log_small.ulg",
    "pyulog/sample_appended_multiple.ulg",
    "trex550_sysid_px4log/2016-08-09_11_35_37.px4log",
    "trex550_sysid_px4log/2016-08-09_13_30_41.px4log",
    "trex550_sysid_px4log/2016-09-08_10_32_26.px4log",
    "trex550_sysid_px4log/sess005_log001.px4log",
)


@pytest.mark.parametrize("name", LOGS)
def test_f32_replay_of_real_logs_keeps_the_tilt_of_f64(name: str) -> None:
    # The issue asks for roll and pitch within 0.02° RMS of the f64 run. Measured: 1.1e-7° to
    # 1.8e-5° RMS (sess005, the worst, 1.73e-5° roll and 1.82e-5° pitch). The second bound,
    # 4e-5°, is 2× the worst: a regression of single precision shows long before 0.02° does.
    from helistate.replay import replay

    log = read_log(shared_data() / name)
    euler = {}
    for scalar in ("f64", "f32"):
        cfg = dataclasses.replace(EstimatorConfig.replay(), scalar=scalar)
        euler[scalar] = replay(log, cfg).estimate.euler
    d = np.degrees(euler["f32"][:, :2] - euler["f64"][:, :2])
    ok = np.isfinite(d).all(axis=1)
    assert ok.sum() > 100
    rms = np.sqrt(np.mean(d[ok] ** 2, axis=0))
    assert (rms < 0.02).all() and (rms < 4e-5).all(), rms
    assert (rms > 0).all(), "the f32 replay computed in f64"


@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_f32_with_delayed_fusion_and_either_structure_matches_f64(structure: str) -> None:
    # 0.2 s of GPS latency told to the filter (fusion horizon, output predictor, IMU buffers)
    # and both structures, 30 closed-loop seeds: the ANEES in f32 is the f64 one. Measured
    # differences: cascade 6.5e-6 (attitude) and 4.0e-4 (position), coupled 3.2e-4 and
    # 2.7e-4; bound 8e-4, 2× the largest.
    root = Path(__file__).parents[1]
    sc = Scenario.from_toml(root / "scenarios" / "gps_latency_compensated.toml")
    summary = {}
    for scalar in ("f64", "f32"):
        est = dataclasses.replace(sc.estimator, scalar=scalar, structure=structure)
        summary[scalar] = run_monte_carlo(sc.replace(estimator=est), runs=30).summary
    for name in ("attitude", "position"):
        d = abs(summary["f32"][name]["anees"] - summary["f64"][name]["anees"])
        assert 0 < d < 8e-4, (name, d)
