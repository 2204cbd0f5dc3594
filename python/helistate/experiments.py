"""Experiments that reproduce the seed's results. For now: the attitude-filter experiment
(filter vs dead reckoning vs raw sensors on a synthetic manoeuvre with exact truth)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from helistate import rotations
from helistate._arrays import FloatArray
from helistate.attitude import AttitudeEstimate, estimate_attitude
from helistate.config import EstimatorConfig
from helistate.synthetic import SyntheticAttitude, synthetic_attitude


@dataclass(frozen=True)
class AttitudeExperiment:
    """One run of the attitude experiment and its scores."""

    recording: SyntheticAttitude
    estimate: AttitudeEstimate
    sensor_t: FloatArray
    sensor_quaternion: FloatArray
    metrics: dict[str, Any]


def sensor_attitude(rec: SyntheticAttitude) -> tuple[FloatArray, FloatArray]:
    """Attitude read straight off the inclinometers and the compass (compass held to each
    inclinometer time): what a controller without a filter would see."""
    j = np.clip(np.searchsorted(rec.compass_t, rec.inclinometer_t, side="right") - 1, 0, None)
    euler = np.column_stack([rec.inclinometer, rec.compass[j]])
    return rec.inclinometer_t, rotations.from_euler(euler)


def _rms_deg(err: FloatArray) -> float:
    return float(np.degrees(np.sqrt(np.mean(np.sum(err * err, axis=-1)))))


def run_attitude_experiment(
    seed: int = 0, duration: float = 120.0, config: EstimatorConfig | None = None
) -> AttitudeExperiment:
    """Runs the filter on a seeded synthetic recording and scores it against truth."""
    rec = synthetic_attitude(seed=seed, duration=duration)
    est = estimate_attitude(
        (rec.gyro_t, rec.gyro),
        (rec.inclinometer_t, rec.inclinometer),
        (rec.compass_t, rec.compass),
        config,
    )
    truth = rec.truth_quaternion[est.first_index :]
    err = rotations.attitude_error(truth, est.quaternion)
    dr = rotations.attitude_error(truth, est.dead_reckoning_quaternion)
    st, sq = sensor_attitude(rec)
    k = np.searchsorted(rec.gyro_t, st)
    serr = rotations.attitude_error(rec.truth_quaternion[k], sq)
    cov_inv_err = err / est.attitude_sigma
    bias_err = rec.truth_gyro_bias[est.first_index :] - est.gyro_bias
    metrics = {
        "seed": seed,
        "duration_s": duration,
        "attitude_rms_deg": {
            "filter": _rms_deg(err),
            "dead_reckoning": _rms_deg(dr),
            "sensors": _rms_deg(serr),
        },
        "gyro_bias_rms_deg_s": float(np.degrees(np.sqrt(np.mean(bias_err**2)))),
        "attitude_inside_3sigma": float(np.mean(np.abs(cov_inv_err) < 3.0)),
        "nis_mean": {
            "inclinometer_2dof": float(np.nanmean(est.inclinometer.nis)),
            "compass_1dof": float(np.nanmean(est.compass.nis)),
        },
        "gated": {
            "inclinometer": int(np.sum(est.inclinometer.rejected)),
            "compass": int(np.sum(est.compass.rejected)),
        },
    }
    return AttitudeExperiment(rec, est, st, sq, metrics)
