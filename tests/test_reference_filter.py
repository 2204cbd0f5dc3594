"""The Rust attitude filter against an independent Python implementation of the same
equations on FilterPy (benchmarks/filterpy_reference.py): they must agree to round-off."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import helistate
from helistate import rotations

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import filterpy_reference


def test_rust_and_filterpy_filters_agree() -> None:
    rec = helistate.synthetic_attitude(seed=11, duration=20.0)
    cfg = helistate.EstimatorConfig.paper()
    est = helistate.estimate_attitude(**rec.sensors, config=cfg)
    q_ref = filterpy_reference.run_attitude(rec, cfg)
    diff = np.linalg.norm(rotations.attitude_error(q_ref, est.quaternion), axis=1)
    # Filter error is ~3e-3 rad; the two implementations differ only by round-off.
    assert diff.max() < 1e-8, diff.max()


def test_rust_and_filterpy_navigation_agree() -> None:
    rec = helistate.synthetic_recording(seed=12, duration=10.0)
    # The paper's decoupled model, with its prior velocity (the reference starts at the first fix).
    cfg = helistate.EstimatorConfig(attitude_coupling_time=0.0, initial_velocity_source="prior")
    est = helistate.estimate(rec.sensor_log(), cfg)
    q_ref, r_ref = filterpy_reference.run_navigation(rec, cfg, filterpy_reference.gates(cfg))
    assert est.position is not None
    assert np.abs(r_ref - est.position).max() < 1e-8
    diff = np.linalg.norm(rotations.attitude_error(q_ref, est.quaternion), axis=1)
    assert diff.max() < 1e-8


def test_rust_and_filterpy_coupled_navigation_agree() -> None:
    # The default configuration: the position filter with the attitude-coupling states.
    rec = helistate.synthetic_recording(seed=12, duration=10.0)
    cfg = helistate.EstimatorConfig(initial_velocity_source="prior")
    assert cfg.attitude_coupling_time > 0
    est = helistate.estimate(rec.sensor_log(), cfg)
    _, r_ref = filterpy_reference.run_navigation(rec, cfg, filterpy_reference.gates(cfg))
    assert est.position is not None
    assert np.abs(r_ref - est.position).max() < 1e-8
    # and the coupling matters here: the decoupled filter's positions differ by far more
    decoupled = helistate.estimate(
        rec.sensor_log(),
        helistate.EstimatorConfig(attitude_coupling_time=0.0, initial_velocity_source="prior"),
    )
    assert decoupled.position is not None
    assert np.abs(decoupled.position - est.position).max() > 1e-4
