"""Tilt in accelerated flight with a physical (specific-force) inclinometer: the seed's
gravity model against the acceleration-compensated one (docs/EQUATIONS.md T1–T6).

Bounds sit at about twice what was measured over the same seeds (benchmarks/
tilt_manoeuvres.py prints the full table)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import helistate
from helistate import rotations
from helistate.estimate import STATUS_NOT_USED
from helistate.scenario import Scenario
from helistate.sensorlog import SensorLog
from helistate.simulate import SimulationError

SEEDS = range(5)


def tilt_rms_deg(
    trajectory: str, model: str, structure: str, seed: int, after: float = 0.0
) -> float:
    """Tilt RMS error [deg] against the truth, over the samples after ``after`` [s]."""
    rec = helistate.synthetic_recording(
        seed, trajectory=trajectory, inclinometer_model="specific_force", duration=60.0
    )
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(), inclinometer_model=model, structure=structure
    )
    est = helistate.estimate(rec.sensor_log(), cfg)
    idx = est.first_index + np.arange(len(est.t))
    d = rotations.wrap(est.euler - rotations.to_euler(rec.truth_quaternion[idx]))[est.t > after]
    return float(np.degrees(np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2) / 2.0)))


def test_a_physical_inclinometer_reads_level_in_a_coordinated_turn() -> None:
    rec = helistate.synthetic_recording(
        0, trajectory="turn_45", inclinometer_model="specific_force", duration=10.0
    )
    roll_true = rotations.to_euler(rec.truth_quaternion)[:, 0]
    assert np.allclose(roll_true, np.radians(45.0), atol=1e-9)
    # The specific force lies along body z: the reading is level, but for its noise.
    sigma = helistate.EstimatorConfig.paper().inclinometer_sigma
    assert np.max(np.abs(rec.inclinometer)) < 5.0 * sigma


# Measured over seeds 0–4 (mean tilt RMS, deg; the turn after its first 10 s, the others
# over the whole run): gravity model 6.0 / 3.8 / 21.2, compensated cascade 0.37 / 0.36 /
# 0.40, coupled 0.42 / 0.41 / 0.22 (accelerate-decelerate / climb-out / 30° turn).
@pytest.mark.parametrize(
    ("trajectory", "structure", "after", "bound"),
    [
        ("accelerate_decelerate", "cascade", 0.0, 0.7),
        ("accelerate_decelerate", "coupled", 0.0, 0.8),
        ("climb_out", "cascade", 0.0, 0.7),
        ("climb_out", "coupled", 0.0, 0.8),
        ("turn_30", "cascade", 10.0, 0.8),
        ("turn_30", "coupled", 10.0, 0.45),
    ],
)
def test_compensation_holds_the_tilt_where_the_gravity_model_loses_it(
    trajectory: str, structure: str, after: float, bound: float
) -> None:
    def mean(model: str) -> float:
        return float(np.mean([tilt_rms_deg(trajectory, model, structure, s, after) for s in SEEDS]))

    compensated, old_rule = mean("specific_force"), mean("gravity")
    print(f"{trajectory} {structure}: compensated {compensated:.3f}°, gravity {old_rule:.3f}°")
    assert compensated <= bound
    assert old_rule >= 5.0 * compensated


def test_without_velocity_aiding_every_reading_is_flagged_uncompensated() -> None:
    rec = helistate.synthetic_recording(
        1, trajectory="turn_30", inclinometer_model="specific_force", duration=20.0
    )
    log = rec.sensor_log()
    no_gps = SensorLog(
        gyro=log.gyro, accel=log.accel, inclinometer=log.inclinometer, compass=log.compass
    )
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(), inclinometer_model="specific_force"
    )
    est = helistate.estimate(no_gps, cfg)
    assert est.health["uncompensated_tilt"] == len(rec.inclinometer_t)
    # In a 30° turn |f| = g / cos 30° = 11.3 m/s², far past the rule's 0.5 m/s²: after the
    # alignment no reading is used (an accelerating, pitched helicopter's |f| stays near g:
    # the rule cannot see that acceleration at all, which is why compensation is needed).
    assert np.all(est.inclinometer.status[1:] == STATUS_NOT_USED)


def test_the_coupled_filter_takes_no_inclinometer_in_aided_flight() -> None:
    rec = helistate.synthetic_recording(
        2, trajectory="climb_out", inclinometer_model="specific_force", duration=30.0
    )
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(), inclinometer_model="specific_force", structure="coupled"
    )
    est = helistate.estimate(rec.sensor_log(), cfg)
    status = est.inclinometer.status
    # Aligned from the first readings, then tilted by GPS alone.
    late = rec.inclinometer_t > 1.0
    assert np.all(status[late] == STATUS_NOT_USED)


def _closed_loop_tilt_deg(vehicle: str, model: str, structure: str, seed: int) -> float:
    # The default scenario: the paper's manoeuvre (θ 20°, φ −30°: a helicopter accelerating
    # forward and sideways) with physical inclinometers.
    sc = Scenario(vehicle=vehicle, duration=10.0 if vehicle == "xcell" else 15.0)
    est = dataclasses.replace(sc.estimator, inclinometer_model=model, structure=structure)
    r = helistate.simulate(sc.replace(estimator=est), "filter", seed)
    v = r.estimate.valid
    d = rotations.wrap(
        rotations.to_euler(r.estimate.quaternion[v]) - rotations.to_euler(r.truth.quaternion[v])
    )
    return float(np.degrees(np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2) / 2.0)))


# Measured over seeds 0–2 (mean tilt RMS over the run, deg): A109 cascade 0.76, coupled
# 1.07; X-Cell cascade 0.90, coupled 0.80.
@pytest.mark.parametrize(
    ("vehicle", "structure", "bound"),
    [
        ("a109", "cascade", 1.5),
        ("a109", "coupled", 2.1),
        ("xcell", "cascade", 1.8),
        ("xcell", "coupled", 1.6),
    ],
)
def test_the_closed_loop_flies_on_physical_inclinometers_only_when_compensated(
    vehicle: str, structure: str, bound: float
) -> None:
    tilt = np.mean(
        [_closed_loop_tilt_deg(vehicle, "specific_force", structure, s) for s in range(3)]
    )
    print(f"{vehicle} {structure}: tilt {tilt:.3f}°")
    assert tilt <= bound
    # Taken for the attitude, the readings of the accelerating helicopter lose it.
    with pytest.raises(SimulationError):
        _closed_loop_tilt_deg(vehicle, "gravity", structure, 0)


@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_an_uncompensated_reading_never_resets_the_attitude(structure: str) -> None:
    # Without GPS nothing compensates the readings of the manoeuvring vehicle: those the
    # gate keeps rejecting inflate the tilt's covariance ("tilt_inflated"), where the paper's
    # model resets roll and pitch to them ("inclinometer_rejected"). Measured on seed 1:
    # 2 (cascade) and 6 (coupled) inflations, no reset to a reading.
    rec = helistate.synthetic_recording(
        1, trajectory="lively", inclinometer_model="specific_force", duration=60.0
    )
    log = rec.sensor_log()
    no_gps = SensorLog(
        gyro=log.gyro, accel=log.accel, inclinometer=log.inclinometer, compass=log.compass
    )

    def kinds(model: str) -> tuple[str, ...]:
        cfg = dataclasses.replace(
            helistate.EstimatorConfig.paper(), inclinometer_model=model, structure=structure
        )
        return helistate.estimate(no_gps, cfg).resets.kind

    compensated = kinds("specific_force")
    assert "tilt_inflated" in compensated and "inclinometer_rejected" not in compensated
    assert "inclinometer_rejected" in kinds("gravity")
