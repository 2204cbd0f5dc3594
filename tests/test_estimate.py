"""helistate.estimate: both filters and dead reckoning from a SensorLog."""

from __future__ import annotations

import numpy as np
import pytest

import helistate
from helistate import EstimatorConfig, SensorLog, rotations


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(x * x, axis=-1))))


@pytest.fixture(scope="module")
def rec() -> helistate.SyntheticRecording:
    return helistate.synthetic_recording(seed=8)


def test_estimate_shapes_and_accuracy(rec: helistate.SyntheticRecording) -> None:
    est = helistate.estimate(rec.sensor_log())
    n = len(est.t)
    assert est.first_index == 0 and n == len(rec.gyro_t)
    assert est.position is not None and est.velocity is not None
    assert est.position.shape == est.velocity.shape == (n, 3)
    assert est.position_sigma is not None and est.position_3sigma is not None
    assert est.accel_bias is None  # no bias state in the default configuration
    assert est.dead_reckoning_position is not None
    k = slice(6000, None)  # after 60 s
    err = rec.truth_position - est.position
    dr_err = rec.truth_position - est.dead_reckoning_position
    assert 10 * rms(err[k]) < rms(dr_err[k])
    assert np.mean(np.abs(err) < est.position_3sigma) > 0.99
    att = rotations.attitude_error(rec.truth_quaternion, est.quaternion)
    assert np.mean(np.abs(att) < est.attitude_3sigma) > 0.99
    gps_nis = est.gps.nis[1:]
    assert abs(np.mean(gps_nis) - 3.0) < 0.3  # 3 dof, 600 samples: σ(mean) ≈ 0.1
    assert set(est.nis) == {"inclinometer", "compass", "gps", "gps_velocity", "baro"}


def test_decoupled_and_bias_variants_run(rec: helistate.SyntheticRecording) -> None:
    log = rec.sensor_log()
    a = helistate.estimate(log, EstimatorConfig(attitude_coupling_time=0.0))
    b = helistate.estimate(
        log, EstimatorConfig(attitude_coupling_time=0.0, estimate_accel_bias=True)
    )
    assert a.accel_bias is None and b.accel_bias is not None
    assert b.accel_bias.shape == (len(b.t), 3)
    for e in (a, b):
        assert e.position is not None
        assert rms(rec.truth_position - e.position) < 0.2
    with pytest.raises(ValueError, match="attitude_coupling_time"):
        EstimatorConfig(estimate_accel_bias=True)


def test_the_coupled_filter_estimates_the_accelerometer_bias() -> None:
    # The same bias as crates/helistate-sim/tests/coupled_consistency.rs, one seed: the
    # coupled filter's bias ends within 3σ per axis; the cascade reports none.
    bias = (0.2, -0.15, 0.1)
    rec = helistate.synthetic_recording(seed=1, duration=60.0, accel_bias=bias)
    cfg = EstimatorConfig(structure="coupled", accel_bias_random_walk_density=1e-6)
    e = helistate.estimate(rec.sensor_log(), cfg, full_covariance=True)
    assert e.accel_bias is not None and e.position_covariance is not None
    sigma = np.sqrt(np.diag(e.position_covariance[-1])[6:9])
    assert np.all(np.abs(e.accel_bias[-1] - bias) <= 3 * sigma), (e.accel_bias[-1], sigma)
    assert np.all(sigma < 0.01)
    assert helistate.estimate(rec.sensor_log()).accel_bias is None
    # Structure and the cascade-only options: the coupled filter always has the bias state.
    assert EstimatorConfig(structure="coupled", estimate_accel_bias=True).structure == "coupled"
    with pytest.raises(ValueError, match="structure"):
        EstimatorConfig(structure="tightly")  # type: ignore[arg-type]


def test_full_covariance(rec: helistate.SyntheticRecording) -> None:
    log = helistate.synthetic_recording(seed=1, duration=5.0).sensor_log()
    e = helistate.estimate(log, full_covariance=True)
    assert e.position_covariance is not None and e.attitude_covariance is not None
    assert e.position_covariance.shape == (len(e.t), 9, 9)
    assert e.position_sigma is not None
    assert np.allclose(
        np.sqrt(np.einsum("kii->ki", e.position_covariance))[:, :3],
        e.position_sigma,
        rtol=1e-12,
        atol=0,
    )


def test_rows_start_when_both_filters_run() -> None:
    rec = helistate.synthetic_recording(seed=3, duration=5.0)
    late_gps = (rec.gps_t[5:], rec.gps[5:])  # first fix at 1 s
    log = SensorLog(
        gyro=(rec.gyro_t, rec.gyro),
        accel=(rec.accel_t, rec.accel),
        inclinometer=(rec.inclinometer_t, rec.inclinometer),
        compass=(rec.compass_t, rec.compass),
        gps=late_gps,
    )
    e = helistate.estimate(log)
    assert e.t[0] == pytest.approx(1.0) and e.first_index == 100
    assert e.position is not None and np.all(np.isfinite(e.position))
    # Without GPS there is no position at all (attitude only), rather than NaN rows.
    e2 = helistate.estimate(
        SensorLog(
            gyro=log.gyro, accel=log.accel, inclinometer=log.inclinometer, compass=log.compass
        )
    )
    assert e2.position is None and len(e2.t) == len(rec.gyro_t)


@pytest.mark.parametrize("scalar", ["f64", "f32"])
@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_streaming_navigator_reproduces_the_batch(structure: str, scalar: str) -> None:
    # To the last bit in either scalar: the same calls in the same order.
    rec = helistate.synthetic_recording(seed=4, duration=4.0)
    cfg = EstimatorConfig(structure=structure, scalar=scalar)  # type: ignore[arg-type]
    batch = helistate.estimate(rec.sensor_log(), cfg)
    nav = helistate.Navigator(cfg)
    i = c = g = 0
    pos = []
    for k, t in enumerate(rec.gyro_t):
        nav.gyro(t, rec.gyro[k])
        nav.accel(t, rec.accel[k])
        while i < len(rec.inclinometer_t) and rec.inclinometer_t[i] <= t:
            nav.update_inclinometers(rec.inclinometer_t[i], *rec.inclinometer[i])
            i += 1
        while c < len(rec.compass_t) and rec.compass_t[c] <= t:
            nav.update_compass(rec.compass_t[c], rec.compass[c])
            c += 1
        while g < len(rec.gps_t) and rec.gps_t[g] <= t:
            nav.update_gps(rec.gps_t[g], rec.gps[g])
            g += 1
        if nav.position is not None:
            pos.append(nav.position)
    assert batch.position is not None
    assert np.array_equal(np.array(pos), batch.position)
    assert nav.position_covariance.shape == (9, 9)
    assert nav.counters["gps"]["accepted"] == len(rec.gps_t) - 1


def test_position_filter_alone() -> None:
    f = helistate.PositionFilter(EstimatorConfig(attitude_coupling_time=0.0))
    level = [0.0, 0.0, 0.0, 1.0]
    assert f.update_gps(0.0, [1.0, 2.0, -3.0], level) == "not_initialised"
    assert f.initialised and f.position is not None
    for k in range(1, 101):
        f.propagate(k * 0.01, [0.0, 0.0, -9.80665], level)
    assert f.update_gps(1.0, [1.0, 2.0, -3.0], level) == "accepted"
    assert f.update_gps(1.2, [60.0, 2.0, -3.0], level) == "rejected"
    assert f.counters["gps"]["rejected"] == 1
    assert np.allclose(f.position, [1.0, 2.0, -3.0], atol=0.1)
    assert f.covariance.shape == (6, 6)


def test_estimate_bad_input() -> None:
    with pytest.raises(TypeError, match="SensorLog"):
        helistate.estimate({"gyro": None})  # type: ignore[arg-type]
    t = np.arange(3) * 0.1
    with pytest.raises(ValueError, match=r"gps\[1\]"):
        SensorLog(gps=(t, np.array([[0, 0, 0], [0, np.nan, 0], [0, 0, 0]])))
    nav = helistate.Navigator()
    with pytest.raises(ValueError, match="accel"):
        nav.accel(0.0, [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="gps"):
        nav.update_gps(0.0, [0.0, 0.0])
    with pytest.raises(ValueError, match="gps_noise: unknown field `gps_noise`, expected one of"):
        EstimatorConfig.from_dict({"gps_noise": 1.0})
    with pytest.raises(ValueError, match="accel_noise_density"):
        EstimatorConfig(accel_noise_density=-1.0)


def test_gps_velocity_aiding_tightens_velocity() -> None:
    rec = helistate.synthetic_recording(seed=6, duration=30.0)
    rng = np.random.default_rng(0)
    k = np.searchsorted(rec.gyro_t, rec.gps_t)
    vel = rec.truth_velocity[k] + rng.normal(0.0, 0.02, (len(k), 3))
    base = rec.sensor_log()
    with_vel = SensorLog(
        gyro=base.gyro,
        accel=base.accel,
        inclinometer=base.inclinometer,
        compass=base.compass,
        gps=base.gps,
        gps_velocity=(rec.gps_t, vel),
    )
    cfg = EstimatorConfig(gps_velocity_sigma=0.02)
    a = helistate.estimate(base, cfg)
    b = helistate.estimate(with_vel, cfg)
    assert a.velocity is not None and b.velocity is not None
    assert b.velocity_sigma is not None and a.velocity_sigma is not None
    assert np.mean(b.gps_velocity.accepted[1:]) > 0.99
    assert np.mean(b.velocity_sigma[500:]) < 0.5 * np.mean(a.velocity_sigma[500:])
    err_a = rms(rec.truth_velocity[a.first_index :] - a.velocity)
    err_b = rms(rec.truth_velocity[b.first_index :] - b.velocity)
    assert err_b < 0.6 * err_a
    assert abs(np.nanmean(b.gps_velocity.nis[1:]) - 3.0) < 0.5


def test_resets_are_counted_timestamped_and_marked() -> None:
    rec = helistate.synthetic_recording(seed=1, duration=60.0)
    gps = rec.gps.copy()
    gps[rec.gps_t >= 30.0, 0] += 50.0  # a permanent 50 m offset from 30 s
    log = rec.sensor_log()
    log = SensorLog(
        gyro=log.gyro,
        accel=log.accel,
        inclinometer=log.inclinometer,
        compass=log.compass,
        gps=(rec.gps_t, gps),
    )
    e = helistate.estimate(log)
    assert e.resets.kind == ("gps_rejected",)
    assert 37.0 <= e.resets.t[0] <= 37.2 + 1e-9
    assert int(np.sum(e.gps.reset)) == 1 and e.gps.t[e.gps.reset][0] == e.resets.t[0]
    assert e.counters["gps"]["resets"] == 1
    assert e.health["resets"] == 1 and e.health["forced_releases"] == 0
    # With no delay the covariance is the row's own.
    assert np.array_equal(e.t, e.covariance_t)


def test_streaming_navigator_with_a_delay_reports_every_sample() -> None:
    rec = helistate.synthetic_recording(seed=2, duration=5.0)
    nav = helistate.Navigator(EstimatorConfig(gps_delay=0.2))
    g = 0
    indices, events = [], []
    for k, t in enumerate(rec.gyro_t):
        nav.gyro(t, rec.gyro[k])
        nav.accel(t, rec.accel[k])
        if k % 10 == 0:
            nav.update_inclinometers(t, *rec.inclinometer[k // 10])
            nav.update_compass(t, rec.compass[k // 10])
        # Fixes stamped 0.2 s after their time of validity, as a receiver's would be.
        while g < len(rec.gps_t) and rec.gps_t[g] + 0.2 <= t + 1e-9:
            indices.append(nav.update_gps(rec.gps_t[g] + 0.2, rec.gps[g]))
            g += 1
        events += nav.events()
        if k > 100:
            assert nav.fusion_time <= t - 0.2 + 1e-9
    nav.flush()
    events += nav.events()
    fused = [e for e in events if e.get("stream") == "gps"]
    assert indices == list(range(len(indices)))
    assert [e["index"] for e in fused] == indices  # every fix reported, in order
    assert [e["t"] for e in fused] == pytest.approx(list(rec.gps_t[: len(indices)]))
    assert sum(e["outcome"] == "accepted" for e in fused) == len(fused) - 1
    assert nav.position is not None and nav.health["forced_releases"] == 0


def _real_time_loop(cfg: EstimatorConfig, handed_after: int) -> tuple[helistate.Navigator, float]:
    """A streaming run as a real-time loop feeds it: each aiding sample handed over after the
    IMU sample ``handed_after`` samples past its stamp (0: in order). Returns the navigator
    and its position error RMS [m] against the truth over the last 10 s."""
    rec = helistate.synthetic_recording(seed=2, duration=20.0)
    nav = helistate.Navigator(cfg)
    queues = [
        (
            rec.inclinometer_t,
            lambda k: nav.update_inclinometers(rec.inclinometer_t[k], *rec.inclinometer[k]),
        ),
        (rec.compass_t, lambda k: nav.update_compass(rec.compass_t[k], rec.compass[k])),
        (rec.gps_t, lambda k: nav.update_gps(rec.gps_t[k], rec.gps[k])),
    ]
    nexts, errors = [0, 0, 0], []
    for k, t in enumerate(rec.gyro_t):
        nav.gyro(t, rec.gyro[k])
        nav.accel(t, rec.accel[k])
        due = rec.gyro_t[k - handed_after] if k >= handed_after else -np.inf
        for q, (stamps, hand) in enumerate(queues):
            while nexts[q] < len(stamps) and stamps[nexts[q]] <= due + 1e-9:
                hand(nexts[q])
                nexts[q] += 1
        nav.events()
        if t >= 10.0 and nav.position is not None:
            errors.append(nav.position - rec.truth_position[k])
    return nav, rms(np.array(errors)) if errors else float("inf")


def test_aiding_handed_over_after_the_next_imu_sample_is_fused_late_not_refused() -> None:
    # Every delay 0, each sample handed over one IMU sample (10 ms) after its stamp. Without a
    # tolerance all are refused and nothing starts; with the default all are fused, counted.
    strict, _ = _real_time_loop(EstimatorConfig(late_tolerance=0.0), 1)
    assert strict.position is None
    assert strict.counters["gps"]["too_old"] > 90 and strict.counters["gps"]["accepted"] == 0
    nav, late = _real_time_loop(EstimatorConfig(), 1)
    in_order_nav, in_order = _real_time_loop(EstimatorConfig(), 0)
    for sensor in ("inclinometer", "compass", "gps"):
        c = nav.counters[sensor]
        assert c["too_old"] == 0 and c["late"] > 90, (sensor, c)
        assert c["accepted"] >= 0.95 * c["late"], (sensor, c)
        assert in_order_nav.counters[sensor]["late"] == 0
    # Fused 10 ms late at up to 7.5 m/s, the fixes are up to 7.5 cm behind: it shows in the
    # error against the truth, not much. Measured: 0.084 m against 0.067 m in order (1.26×).
    print(f"position RMS, last 10 s: late {late:.4f} m, in order {in_order:.4f} m")
    assert late < 1.5 * in_order
