"""The issue-16 reproducers from Python: finite but absurd inputs and configuration values are
errors naming the stream, the index or the field, never states run to NaN."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import helistate
from helistate import EstimatorConfig
from helistate.navigator import PositionFilter
from helistate.sensorlog import SensorLog


def _log(**change: object) -> SensorLog:
    rec = helistate.synthetic_recording(seed=0, duration=20.0)
    log = rec.sensor_log()
    fields = {f.name: getattr(log, f.name) for f in dataclasses.fields(log)}
    fields.update(change)
    return SensorLog(**fields)


def _with(stream: tuple[np.ndarray, np.ndarray], k: int, axis: int, v: float) -> tuple:
    t, x = stream
    x = x.copy()
    x[k, axis] = v
    return t, x


@pytest.mark.parametrize(
    ("stream", "value", "message"),
    [
        ("gyro", 1e160, r"gyro\[500\]: value 1e160 exceeds max_gyro_rate = 70"),
        ("accel", 1e200, r"accel\[500\]: value 1e200 exceeds max_specific_force = 313.8"),
    ],
)
@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_a_reading_beyond_the_sensor_range_names_the_sample(
    stream: str, value: float, message: str, structure: str
) -> None:
    log = _log()
    cfg = EstimatorConfig(structure=structure)  # type: ignore[arg-type]
    bad = _log(**{stream: _with(getattr(log, stream), 500, 0, value)})
    with pytest.raises(ValueError, match=message):
        helistate.estimate(bad, cfg)
    # A wider sensor is a configuration away.
    if stream == "gyro":
        wide = EstimatorConfig(max_gyro_rate=1000.0, structure=structure)  # type: ignore[arg-type]
        bad = _log(gyro=_with(log.gyro, 500, 0, 500.0))
        assert np.isfinite(helistate.estimate(bad, wide).quaternion).all()


@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_stamps_of_a_large_epoch_or_jumping_far_are_refused_or_kept_exact(structure: str) -> None:
    cfg = EstimatorConfig(structure=structure)  # type: ignore[arg-type]
    log = _log()
    t, g = log.gyro
    jumped = t.copy()
    jumped[600:] += 1e100
    with pytest.raises(ValueError, match=r"gyro_t\[600\]: time 1e100 s is beyond 2\^32 s"):
        helistate.estimate(_log(gyro=(jumped, g)), cfg)

    def shifted(offset: float) -> SensorLog:
        return SensorLog(**{n: (s[0] + offset, s[1]) for n, s in log.streams() if len(s[0])})

    with pytest.raises(ValueError, match=r"gyro_t\[0\]: time 1e16 s"):
        helistate.estimate(shifted(1e16), cfg)
    # UNIX seconds: the same fixes accepted and the same estimates as stamps from 0, to what
    # the 2.4e-7 s the stamps resolve there does at up to 10 m/s (2.4e-6 m; measured 1.05e-6).
    a, b = helistate.estimate(log, cfg), helistate.estimate(shifted(1.7e9), cfg)
    assert a.gps.accepted.sum() == b.gps.accepted.sum() == 100
    assert np.abs(a.position - b.position).max() < 2.4e-6


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("gps_sigma", 1e200),
        ("initial_bias_sigma", 1e200),
        ("initial_bias", (0.0, 1e300, 0.0)),
        ("attitude_coupling_time", 1e-300),
        ("max_imu_gap", 1e9),
        ("accel_noise_density", 1e160),
        ("integrator", 3),
        ("initial_bias", 3),
        ("estimate_accel_bias", "yes"),  # used to read as true (so did "no" and 2)
        ("estimate_accel_bias", 2),
    ],
)
def test_configuration_values_that_overflow_or_mistype_name_the_field(
    field: str, value: object
) -> None:
    with pytest.raises(ValueError, match=rf"^(estimator: )?{field}: "):
        EstimatorConfig(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("covariance", "message"),
    [
        (np.full((3, 3), np.nan), "not finite"),
        (np.diag([1e-4, np.inf, 1e-4]), "not finite"),
        (np.diag([1e-4, -1e-4, 1e-4]), "not symmetric positive definite"),
        (np.array([[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1.0]]), "not symmetric positive"),
        (np.array([[1.0, 0.1, 0], [0.0, 1.0, 0], [0, 0, 1.0]]), "not symmetric positive"),
    ],
)
def test_the_position_filter_refuses_a_broken_attitude_covariance(
    covariance: np.ndarray, message: str
) -> None:
    # It used to accept them and go NaN.
    f = PositionFilter()
    with pytest.raises(ValueError, match=rf"attitude_covariance: .*{message}"):
        f.propagate(0.0, [0.0, 0.0, -9.8], [0.0, 0.0, 0.0, 1.0], covariance)
    f.propagate(0.0, [0.0, 0.0, -9.8], [0.0, 0.0, 0.0, 1.0], np.eye(3) * 1e-4)
