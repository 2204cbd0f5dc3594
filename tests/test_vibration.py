"""Rotor vibration in the closed loop: with clip handling and adaptive accelerometer noise the
position filter stays consistent (issue 12).

The X-Cell flies the paper's manoeuvre with filter feedback and an IMU (100 Hz, ±8 g) shaken at
main-rotor 1/rev (26.6 Hz), 2/rev (53.2 Hz: above the Nyquist frequency, sampled at its alias
46.8 Hz) and tail-rotor 1/rev (123.9 Hz: aliased to 23.9 Hz), mostly vertically. Three
amplitudes: ×1 (z: 20, 5, 5 m/s²), ×2, ×2.5, which clips the accelerometer's z (0.9 % of
samples). Measured over seeds 0–99, position-filter ANEES after 3 s, ± its standard error:

========  ======================  =====================  ====================
case      clip flags + adaptive   neither                position RMS (both)
========  ======================  =====================  ====================
none      6.12 ± 0.12 (without)   —                      0.089 m
×1        6.01 ± 0.13             9.11 ± 0.14            0.089 m
×2        6.03 ± 0.12             18.06 ± 0.14           0.090 m
×2.5      6.00 ± 0.12             24.90 ± 0.15           0.090 m
========  ======================  =====================  ====================

Without the adaptive noise the filter is over-confident by the velocity jitter of the lines
(up to 0.14 m/s at ×2.5): its ANEES is 1.5–4× the state dimension, while its estimate (and so
the RMS) is the same; the monitor only changes what the filter says about its error. Larger
vibration (×3: 60 m/s² of 1/rev) loses the aircraft on some seeds whatever the filter does
(the controller flies on the jittering estimate), so it is not part of the test.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import helistate
from helistate.scenario import Scenario, VibrationSpec

SEEDS = range(100)
SETTLE = 3.0
#: Per-unit line amplitudes [m/s²] (body x, y, z): main 1/rev, main 2/rev, tail 1/rev.
UNIT = np.array([[2.0, 2.0, 20.0], [1.0, 1.0, 5.0], [1.0, 1.0, 5.0]])
T_975_99 = 1.984217


def _shaken(base: Scenario, scale: float) -> Scenario:
    u = UNIT * scale
    spec = VibrationSpec(
        accel_main_1p=tuple(u[0]), accel_main_np=tuple(u[1]), accel_tail_1p=tuple(u[2])
    )
    imu = dataclasses.replace(base.sensors.imu, accel_range=8 * 9.80665, vibration=spec)
    return base.replace(sensors=dataclasses.replace(base.sensors, imu=imu))


def _runs(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-seed position ANEES and position RMS, and the fraction of clipped z samples."""
    anees, rms, clipped = [], [], []
    for seed in SEEDS:
        r = helistate.simulate(scenario, "filter", seed)
        k = r.t > SETTLE
        anees.append(np.mean(r.nees[k, 1]))
        e = r.estimate.position - r.truth.position
        rms.append(np.sqrt(np.mean(np.sum(e * e, axis=1))))
        clipped.append(np.mean(r.imu_clipped[:, 2]))
    return np.array(anees), np.array(rms), float(np.mean(clipped))


def _consistent(anees: np.ndarray) -> bool:
    # As the paper Monte Carlo test (tests/test_closed_loop.py): a consistent filter's ANEES
    # lies within t(0.975, 99)·SE of 6, with a 2 % model tolerance.
    se = np.std(anees, ddof=1) / np.sqrt(len(anees))
    return bool(abs(np.mean(anees) - 6.0) <= 0.02 * 6 + T_975_99 * se)


@pytest.fixture(scope="module")
def quiet() -> tuple[np.ndarray, np.ndarray]:
    """The vibration-free runs with adaptive noise on: per-seed ANEES and RMS."""
    base = Scenario.paper("xcell")
    adaptive = dataclasses.replace(base.estimator, adaptive_accel_noise=True)
    anees, rms, _ = _runs(base.replace(estimator=adaptive))
    return anees, rms


@pytest.mark.parametrize("scale", [1.0, 2.0, 2.5])
def test_vibration_with_clip_flags_and_adaptive_noise_stays_consistent(
    scale: float, quiet: tuple[np.ndarray, np.ndarray]
) -> None:
    quiet_rms = float(np.mean(quiet[1]))
    base = Scenario.paper("xcell")
    adaptive = dataclasses.replace(base.estimator, adaptive_accel_noise=True)
    anees, rms, clipped = _runs(_shaken(base, scale).replace(estimator=adaptive))
    assert _consistent(anees), (np.mean(anees), np.std(anees, ddof=1) / 10)
    assert np.mean(rms) <= 2.0 * quiet_rms, (np.mean(rms), quiet_rms)
    # The largest case does clip (measured 0.9 % of z samples), the others do not.
    assert (clipped > 0.004) == (scale == 2.5), clipped
    # Without either, the same runs are over-confident (measured 9.1, 18.1, 24.9): the
    # test would see a filter that ignored the vibration.
    blind = dataclasses.replace(base.estimator, clipped_accel_sigma=0.0)
    anees_blind, _, _ = _runs(_shaken(base, scale).replace(estimator=blind))
    assert np.mean(anees_blind) > 1.4 * 6.0, np.mean(anees_blind)


def test_adaptive_noise_leaves_a_vibration_free_run_consistent(
    quiet: tuple[np.ndarray, np.ndarray],
) -> None:
    # Manoeuvre accelerations above the 2 Hz cut-off count as jitter too, so the option makes
    # a quiet run a little more cautious (measured ANEES 6.12 without, 5.94 with); it stays
    # consistent.
    assert _consistent(quiet[0]), np.mean(quiet[0])


def test_gyro_vibration_with_adaptive_gyro_noise_is_far_less_over_confident() -> None:
    # Gyro lines too (rad/s, body x, y, z: 1/rev 0.6, 0.6, 0.3; 2/rev and tail 1/rev 0.3,
    # 0.3, 0.15) beside the ×2 accelerometer lines, seeds 0–99. The attitude filter's ANEES
    # is 18.61 ± 0.66 without adaptive gyro noise and 7.74 ± 0.39 with it at a 5 Hz cut-off
    # (position unchanged, 6.08–6.11): far better, not yet consistent. What is left grows
    # with the amplitude (×2.5: 30.1 → 10.4) and is not jitter: lines of different
    # frequencies on different axes beat into coning, a real low-frequency attitude error
    # the monitor does not see. At the default 2 Hz cut-off the manoeuvre's own rotation
    # counts as jitter (ANEES 4.27 at ×1), hence 5 Hz here; without vibration either cut-off
    # keeps the paper run consistent (5.64 at 2 Hz is the cautious edge, 6.30 at 5 Hz).
    base = Scenario.paper("xcell")
    shaken = _shaken(base, 2.0)
    imu = dataclasses.replace(
        shaken.sensors.imu,
        vibration=dataclasses.replace(
            shaken.sensors.imu.vibration,
            gyro_main_1p=(0.6, 0.6, 0.3),
            gyro_main_np=(0.3, 0.3, 0.15),
            gyro_tail_1p=(0.3, 0.3, 0.15),
        ),
    )
    shaken = shaken.replace(sensors=dataclasses.replace(shaken.sensors, imu=imu))

    def attitude_anees(scenario: Scenario, gyro: bool) -> np.ndarray:
        est = dataclasses.replace(
            base.estimator,
            adaptive_accel_noise=True,
            adaptive_gyro_noise=gyro,
            vibration_cutoff=5.0,
        )
        runs = [helistate.simulate(scenario.replace(estimator=est), "filter", s) for s in SEEDS]
        return np.array([np.mean(r.nees[r.t > SETTLE, 0]) for r in runs])

    blind, adaptive = attitude_anees(shaken, False), attitude_anees(shaken, True)
    assert np.mean(adaptive) <= 0.5 * np.mean(blind), (np.mean(adaptive), np.mean(blind))
    assert np.mean(adaptive) < 9.0, np.mean(adaptive)  # measured 7.74: a regression guard
    assert _consistent(attitude_anees(base, True)), "vibration-free, adaptive gyro noise"


def test_heavy_clipping_flies_with_the_overshoot_scaled_clip_noise() -> None:
    # 80 m/s² of 1/rev on z (16 % of the z samples clip on ±8 g). With the fixed 0.5 g per
    # clipped sample, the rectified error (always on the same side) outgrows the covariance,
    # the GPS gate rejects fixes, and 37 of 100 seeds lose the aircraft (12 of seeds 0–39).
    # With the monitor on, a clipped axis's noise is the overshoot (amplitude + mean − range)
    # × √(clipped samples in 0.5 s): every seed flies, ANEES 5.98 ± 0.15, RMS 0.125 m
    # (vibration-free 0.089 m).
    base = Scenario.paper("xcell")
    spec = VibrationSpec(
        accel_main_1p=(2.0, 2.0, 80.0), accel_main_np=(1.0, 1.0, 5.0), accel_tail_1p=(1.0, 1.0, 5.0)
    )
    imu = dataclasses.replace(base.sensors.imu, accel_range=8 * 9.80665, vibration=spec)
    shaken = base.replace(sensors=dataclasses.replace(base.sensors, imu=imu))
    adaptive = dataclasses.replace(base.estimator, adaptive_accel_noise=True)
    anees, rms, clipped = _runs(shaken.replace(estimator=adaptive))
    assert clipped > 0.12, clipped  # measured 0.16
    assert _consistent(anees), (np.mean(anees), np.std(anees, ddof=1) / 10)
    assert np.mean(rms) <= 2.0 * 0.089, np.mean(rms)
    lost = []
    for seed in range(40):
        try:
            helistate.simulate(shaken, "filter", seed)
        except helistate.SimulationError as e:
            lost.append(str(e))
    assert len(lost) >= 6, lost  # measured 12 of 40 with the fixed 0.5 g
    # Each loss names the estimator's lock-out behind it (measured: GPS rejected for 3.9–6.1
    # s before the aircraft went, short of the 7 s reset timeout).
    assert all("the estimator had rejected every GPS fix since" in m for m in lost), lost
