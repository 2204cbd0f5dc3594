"""The open-loop estimation experiment: both filters vs dead reckoning vs raw sensors on a
long synthetic flight with exact analytic truth (no vehicle model). The closed-loop helicopter
experiments of the seed are in :mod:`helistate.paper`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from helistate import rotations
from helistate._arrays import FloatArray, rms_norm
from helistate.config import EstimatorConfig
from helistate.estimate import Estimate, estimate
from helistate.plots import EstimationView
from helistate.synthetic import SyntheticRecording, synthetic_recording


@dataclass(frozen=True)
class EstimationExperiment:
    """One run of the estimation experiment, its raw-sensor baselines and its scores."""

    recording: SyntheticRecording
    estimate: Estimate
    sensor_t: FloatArray
    sensor_quaternion: FloatArray
    gps_velocity_t: FloatArray
    gps_velocity: FloatArray
    metrics: dict[str, Any]


def sensor_attitude(rec: SyntheticRecording) -> tuple[FloatArray, FloatArray]:
    """Attitude read straight off the inclinometers and the compass (compass held to each
    inclinometer time): what a controller without a filter would see."""
    j = np.clip(np.searchsorted(rec.compass_t, rec.inclinometer_t, side="right") - 1, 0, None)
    euler = np.column_stack([rec.inclinometer, rec.compass[j]])
    return rec.inclinometer_t, rotations.from_euler(euler)


def gps_difference_velocity(rec: SyntheticRecording) -> tuple[FloatArray, FloatArray]:
    """Velocity from successive GPS fixes, stamped at the later fix."""
    return rec.gps_t[1:], np.diff(rec.gps, axis=0) / np.diff(rec.gps_t)[:, None]


def _nees(err: FloatArray, cov: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("ki,ki->k", err, np.linalg.solve(cov, err[..., None])[..., 0])
    return out


def run_estimation_experiment(
    seed: int = 0, duration: float = 120.0, config: EstimatorConfig | None = None
) -> EstimationExperiment:
    """Runs both filters on a seeded synthetic flight and scores them against truth."""
    rec = synthetic_recording(seed=seed, duration=duration)
    est = estimate(rec.sensor_log(), config, full_covariance=True)
    assert est.position is not None and est.velocity is not None
    assert est.dead_reckoning_position is not None and est.dead_reckoning_velocity is not None
    assert est.attitude_covariance is not None and est.position_covariance is not None
    k0 = est.first_index
    truth_q = rec.truth_quaternion[k0:]
    truth_r, truth_u = rec.truth_position[k0:], rec.truth_velocity[k0:]
    att = rotations.attitude_error(truth_q, est.quaternion)
    att_dr = rotations.attitude_error(truth_q, est.dead_reckoning_quaternion)
    st, sq = sensor_attitude(rec)
    att_s = rotations.attitude_error(rec.truth_quaternion[np.searchsorted(rec.gyro_t, st)], sq)
    kg = np.searchsorted(rec.gyro_t, rec.gps_t)
    vt, vg = gps_difference_velocity(rec)
    kv = np.searchsorted(rec.gyro_t, vt)
    e_att = np.hstack([att, rec.truth_gyro_bias[k0:] - est.gyro_bias])
    e_pos = np.hstack([truth_r - est.position, truth_u - est.velocity])
    deg = float(np.degrees(1.0))
    metrics: dict[str, Any] = {
        "seed": seed,
        "duration_s": duration,
        "estimation": {
            "filter": {
                "attitude_rms_deg": rms_norm(att) * deg,
                "position_rms_m": rms_norm(truth_r - est.position),
                "velocity_rms_mps": rms_norm(truth_u - est.velocity),
            },
            "dead_reckoning": {
                "attitude_rms_deg": rms_norm(att_dr) * deg,
                "position_rms_m": rms_norm(truth_r - est.dead_reckoning_position),
                "velocity_rms_mps": rms_norm(truth_u - est.dead_reckoning_velocity),
            },
            "sensors": {
                "attitude_rms_deg": rms_norm(att_s) * deg,
                "position_rms_m": rms_norm(rec.truth_position[kg] - rec.gps),
                "velocity_rms_mps": rms_norm(rec.truth_velocity[kv] - vg),
            },
        },
        "consistency": {
            "attitude_nees_mean_6dof": float(np.mean(_nees(e_att, est.attitude_covariance))),
            "position_nees_mean_6dof": float(
                np.mean(_nees(e_pos, est.position_covariance[:, :6, :6]))
            ),
            "nis_mean": {
                "inclinometer_2dof": float(np.nanmean(est.inclinometer.nis)),
                "compass_1dof": float(np.nanmean(est.compass.nis)),
                "gps_3dof": float(np.nanmean(est.gps.nis)),
            },
            "gated": {
                name: int(np.sum(getattr(est, name).rejected))
                for name in ("inclinometer", "compass", "gps")
            },
        },
    }
    return EstimationExperiment(rec, est, st, sq, vt, vg, metrics)


def estimation_view(x: EstimationExperiment) -> EstimationView:
    """Figs. 2 and 3 of this experiment."""
    rec, est = x.recording, x.estimate
    assert est.position is not None and est.velocity is not None
    assert est.dead_reckoning_position is not None and est.dead_reckoning_velocity is not None
    k0 = est.first_index
    kg = np.searchsorted(rec.gyro_t, rec.gps_t)
    kv = np.searchsorted(rec.gyro_t, x.gps_velocity_t)
    return EstimationView(
        t=est.t,
        truth_quaternion=rec.truth_quaternion[k0:],
        filter_quaternion=est.quaternion,
        dead_reckoning_quaternion=est.dead_reckoning_quaternion,
        sensor_t=x.sensor_t,
        sensor_quaternion=x.sensor_quaternion,
        attitude_sigma=est.attitude_sigma,
        truth_position=rec.truth_position[k0:],
        truth_velocity=rec.truth_velocity[k0:],
        filter_position=est.position,
        filter_velocity=est.velocity,
        dead_reckoning_position=est.dead_reckoning_position,
        dead_reckoning_velocity=est.dead_reckoning_velocity,
        position_sigma=est.position_sigma,
        velocity_sigma=est.velocity_sigma,
        gps_t=rec.gps_t,
        gps_error=rec.truth_position[kg] - rec.gps,
        gps_velocity_t=x.gps_velocity_t,
        gps_velocity_error=rec.truth_velocity[kv] - x.gps_velocity,
    )
