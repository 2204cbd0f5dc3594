//! Small, exact checks of the position filter's pieces that the Monte Carlo tests see only
//! through averages: the initial covariance, distinct horizontal and vertical GPS noise, GPS
//! velocity updates, the acceleration held from before initialisation, and the
//! attitude-coupling block's noise. Written against `cargo mutants` survivors; each oracle is
//! computed here independently of the filter's code.

use helistate_core::kalman::UpdateOutcome;
use helistate_core::position::{CLIPPED_ACCEL_SIGMA, GRAVITY_NED, VelocitySource};
use helistate_core::rotation::{Quat, from_euler};
use helistate_core::{Navigator, NavigatorConfig, PositionConfig, PositionFilter};
use nalgebra::{Matrix3, Vector3};

/// Distinct σ for every block, so a swapped or mangled term shows.
fn distinct(coupling: f64) -> PositionConfig {
    PositionConfig {
        gps_sigma: 0.3,
        gps_vertical_sigma: 0.8,
        gps_velocity_sigma: 0.25,
        initial_velocity: [0.4, -0.2, 0.1],
        initial_velocity_sigma: 1.5,
        initial_accel_bias_sigma: 0.05,
        attitude_coupling_time: coupling,
        initial_velocity_source: VelocitySource::Prior,
        ..PositionConfig::paper()
    }
}

fn level() -> Quat {
    from_euler(0.0, 0.0, 0.0)
}

/// Body specific force of a vehicle at rest, level: `f = −g` in body = NED axes.
const AT_REST: [f64; 3] = [0.0, 0.0, -9.806_65];

#[test]
fn initial_covariance_holds_each_blocks_prior() {
    let c = distinct(7.0);
    let mut f = PositionFilter::<9>::new(c).unwrap();
    assert!(!f.is_initialised());
    f.update_gps(0.0, &[1.0, 2.0, 3.0], &level()).unwrap();
    assert!(f.is_initialised());
    let want = [0.09, 0.09, 0.64, 2.25, 2.25, 2.25, 0.0025, 0.0025, 0.0025];
    let p = f.covariance();
    for (i, w) in want.iter().enumerate() {
        assert!((p[(i, i)] - w).abs() < 1e-15, "P[{i},{i}] = {}", p[(i, i)]);
    }
    assert_eq!(p.sum() - p.trace(), 0.0, "off-diagonal terms in P0");
    assert_eq!(f.nominal().unwrap().position, Vector3::new(1.0, 2.0, 3.0));
}

#[test]
fn gps_update_uses_horizontal_and_vertical_noise() {
    let c = distinct(0.0);
    let mut f = PositionFilter::<6>::new(c).unwrap();
    f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
    let p0 = *f.covariance();
    let z = [0.2, -0.1, 0.5];
    let r = f.update_gps(0.0, &z, &level()).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Accepted);
    // Independent scalar updates (P0 is diagonal, H selects each position axis).
    for (i, (zi, sigma)) in z.iter().zip([0.3, 0.3, 0.8]).enumerate() {
        let gain = p0[(i, i)] / (p0[(i, i)] + sigma * sigma);
        let got = f.nominal().unwrap().position[i];
        assert!((got - gain * zi).abs() < 1e-14, "axis {i}: {got}");
        let var = (1.0 - gain) * p0[(i, i)];
        assert!((f.covariance()[(i, i)] - var).abs() < 1e-15, "axis {i}");
        let s = (p0[(i, i)] + sigma * sigma).sqrt();
        assert!((r.innovation_sigma[i] - s).abs() < 1e-15);
    }
}

#[test]
fn gps_position_and_velocity_have_their_own_gates() {
    // The velocity innovation [1.1, −0.3, 0.1] m/s on S = (1.5² + 0.25²) I has NIS 0.57;
    // a 100 m position outlier is far outside the 99.99 % gate (21.1).
    let probe = |c: PositionConfig| {
        let mut f = PositionFilter::<6>::new(c).unwrap();
        f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
        let v = f
            .update_gps_velocity(0.0, &[1.5, -0.5, 0.2], &level())
            .unwrap();
        let p = f.update_gps(0.0, &[100.0, 0.0, 0.0], &level()).unwrap();
        (v.outcome, p.outcome)
    };
    use UpdateOutcome::{Accepted, RejectedByGate};
    assert_eq!(probe(distinct(0.0)), (Accepted, RejectedByGate));
    let own = PositionConfig {
        gps_gate: f64::INFINITY,
        gps_velocity_gate: 0.5,
        ..distinct(0.0)
    };
    assert_eq!(probe(own), (RejectedByGate, Accepted));
    for field in ["gps_gate", "gps_velocity_gate"] {
        let mut c = distinct(0.0);
        *if field == "gps_gate" {
            &mut c.gps_gate
        } else {
            &mut c.gps_velocity_gate
        } = -0.5;
        assert_eq!(c.validate().unwrap_err().field, field);
    }
}

#[test]
fn gps_velocity_corrects_the_velocity() {
    let c = distinct(0.0);
    let mut f = PositionFilter::<6>::new(c).unwrap();
    // A second before the fix: too old to be the fix's velocity.
    let before = f
        .update_gps_velocity(-1.0, &[1.0, 0.0, 0.0], &level())
        .unwrap();
    assert_eq!(before.outcome, UpdateOutcome::NotInitialised);
    assert_eq!(f.gps_velocity_counters.skipped, 1);
    f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
    // The prior velocity is the configured [0.4, −0.2, 0.1] ± 1.5 m/s.
    let (z, v0) = ([1.5, -0.5, 0.2], [0.4, -0.2, 0.1]);
    let r = f.update_gps_velocity(0.0, &z, &level()).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Accepted);
    assert_eq!(r.dof, 3);
    let gain = 2.25 / (2.25 + 0.25 * 0.25);
    let v = f.nominal().unwrap().velocity;
    for i in 0..3 {
        let want = v0[i] + gain * (z[i] - v0[i]);
        assert!((v[i] - want).abs() < 1e-14, "axis {i}: {}", v[i]);
        assert!((r.innovation[i] - (z[i] - v0[i])).abs() < 1e-15);
    }
    assert_eq!(f.gps_velocity_counters.accepted, 1);
    // Through the Navigator too, once the attitude filter runs.
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    nav.gyro(0.0, &[0.0; 3]).unwrap();
    nav.gps_velocity(0.0, &[1.0, 0.0, 0.0]).unwrap();
    assert_eq!(fused(&mut nav), vec![UpdateOutcome::NotInitialised]);
    nav.inclinometers(0.0, 0.0, 0.0).unwrap();
    nav.compass(0.0, 0.0).unwrap();
    nav.gps(0.0, &[0.0; 3]).unwrap();
    // The fix starts the filter with the velocity unknown; the GPS velocity of its time sets it.
    nav.gps_velocity(0.0, &[0.3, 0.0, 0.0]).unwrap();
    let outcomes = fused(&mut nav);
    assert_eq!(
        outcomes[2..],
        [UpdateOutcome::NotInitialised, UpdateOutcome::Accepted]
    );
    let v = nav.position().nominal().unwrap().velocity.x;
    assert!((v - 0.3).abs() < 1e-5, "{v}");
    nav.gyro(0.01, &[0.0; 3]).unwrap();
    nav.gps_velocity(0.01, &[0.6, 0.0, 0.0]).unwrap();
    assert_eq!(fused(&mut nav), vec![UpdateOutcome::Accepted]);
    assert!(nav.position().nominal().unwrap().velocity.x > 0.4);
}

/// Outcomes of the aiding samples fused since the last call.
fn fused(nav: &mut Navigator<9>) -> Vec<UpdateOutcome> {
    let mut out = Vec::new();
    while let Some(e) = nav.next_event() {
        if let helistate_core::navigator::Event::Fused { report, .. } = e {
            out.push(report.outcome);
        }
    }
    out
}

#[test]
fn the_acceleration_before_the_first_fix_seeds_the_first_step() {
    // At rest, level: the sample before the fix gives a = R f + g = 0. The next step
    // integrates the trapezoid between that held value and the new sample, so the velocity
    // after it is exactly half the new acceleration times Δt.
    let mut f = PositionFilter::<6>::new(distinct(0.0)).unwrap();
    let c = Matrix3::identity() * 1e-6;
    f.propagate(0.0, &AT_REST, &level(), &c).unwrap();
    f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
    let push = [AT_REST[0] + 1.0, AT_REST[1], AT_REST[2]]; // 1 m/s² north
    f.propagate(0.1, &push, &level(), &c).unwrap();
    // (on top of the configured initial velocity [0.4, −0.2, 0.1])
    let v = f.nominal().unwrap().velocity;
    assert!(
        (v.x - 0.45).abs() < 1e-15 && (v.z - 0.1).abs() < 1e-15,
        "{v}"
    );
    assert_eq!(GRAVITY_NED.z, 9.806_65);
}

#[test]
fn coupling_block_noise_is_the_attitude_covariance_seen_through_the_specific_force() {
    // One IMU step from P0: the coupling block becomes e^{−2Δt/τ} P0_cc + W Δt with
    // W = 2 G P_θ Gᵀ/τ, G = R [f×] (helistate_core::accel, to leading order in Δt/τ).
    let tau = 7.0;
    let mut f = PositionFilter::<9>::new(distinct(tau)).unwrap();
    let q = from_euler(0.2, -0.1, 0.7);
    let p_theta = Matrix3::new(4e-6, 1e-7, 0.0, 1e-7, 2e-6, -3e-7, 0.0, -3e-7, 9e-6);
    let accel = [0.5, -0.3, -9.7];
    f.update_gps(0.0, &[0.0; 3], &q).unwrap();
    f.propagate(0.0, &accel, &q, &p_theta).unwrap();
    let p0 = *f.covariance();
    let dt = 0.01;
    f.propagate(dt, &accel, &q, &p_theta).unwrap();
    let r = *q.to_rotation_matrix().matrix();
    let fv = Vector3::from(accel);
    let fx = Matrix3::new(0.0, -fv.z, fv.y, fv.z, 0.0, -fv.x, -fv.y, fv.x, 0.0);
    let g = r * fx;
    let w = g * p_theta * g.transpose() * (2.0 / tau);
    let decay = (-dt / tau).exp();
    let p0_cc: Matrix3<f64> = p0.fixed_view::<3, 3>(6, 6).into_owned();
    let want = p0_cc * decay * decay + w * dt;
    let got: Matrix3<f64> = f.covariance().fixed_view::<3, 3>(6, 6).into_owned();
    assert!((got - want).norm() < 1e-12 * want.norm(), "{got} vs {want}");
    // Without coupling there is no such block: the 6-state filter's velocity noise is σa² Δt.
    let mut plain = PositionFilter::<6>::new(distinct(0.0)).unwrap();
    plain.update_gps(0.0, &[0.0; 3], &q).unwrap();
    plain.propagate(0.0, &accel, &q, &p_theta).unwrap();
    let v0 = plain.covariance()[(3, 3)];
    plain.propagate(dt, &accel, &q, &p_theta).unwrap();
    let sa2 = PositionConfig::paper().accel_noise_density.powi(2);
    assert!((plain.covariance()[(3, 3)] - (v0 + sa2 * dt)).abs() < 1e-15);
}

#[test]
fn navigator_meets_an_aiding_sample_with_the_interpolated_rate() {
    // A compass reading halfway to the next gyro sample (1 rad/s yaw, from rest) waits for
    // it, then meets the state after turning 1.25e-3 rad, not after holding the zero rate.
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    nav.gyro(0.0, &[0.0; 3]).unwrap();
    nav.inclinometers(0.0, 0.0, 0.0).unwrap();
    nav.compass(0.0, 0.0).unwrap();
    let _ = fused(&mut nav);
    nav.compass(0.005, 0.0).unwrap();
    assert!(
        nav.next_event().is_none(),
        "it waits for the next gyro sample"
    );
    nav.gyro(0.01, &[0.0, 0.0, 1.0]).unwrap();
    let Some(helistate_core::navigator::Event::Fused { report, t, .. }) = nav.next_event() else {
        panic!("the compass reading is fused once the gyro sample arrives");
    };
    assert_eq!(t, 0.005);
    assert!(
        (report.innovation[0] + 1.25e-3).abs() < 1e-9,
        "{}",
        report.innovation[0]
    );
}

#[test]
fn extrapolation_holds_the_last_acceleration() {
    use helistate_core::position::NominalPosition;
    let a = Vector3::new(1.0, -2.0, 0.5);
    let mut n = NominalPosition::new(0.0, Vector3::zeros(), Vector3::zeros(), Some((0.0, a)));
    assert_eq!(n.extrapolate_to(0.05), 0.05);
    assert!((n.velocity - a * 0.05).norm() < 1e-15);
    assert!((n.position - a * (0.5 * 0.05 * 0.05)).norm() < 1e-15);
    // Not ahead of the state: nothing moves.
    let before = (n.t, n.position, n.velocity);
    assert_eq!(n.extrapolate_to(0.05), 0.0);
    assert_eq!(n.extrapolate_to(0.01), 0.0);
    assert_eq!((n.t, n.position, n.velocity), before);
}

#[test]
fn the_coupling_correction_decays_like_the_process_it_estimates() {
    use helistate_core::position::NominalPosition;
    let mut n = NominalPosition::new(0.0, Vector3::zeros(), Vector3::zeros(), None);
    n.tau = 5.0;
    n.accel_correction = Vector3::new(0.2, 0.0, -0.1);
    let q = level();
    n.integrate_accel(0.0, &AT_REST, &q).unwrap();
    let dt = 0.1;
    n.integrate_accel(dt, &AT_REST, &q).unwrap();
    let c0 = Vector3::new(0.2, 0.0, -0.1);
    let c1 = c0 * (-dt / 5.0_f64).exp();
    assert!((n.accel_correction - c1).norm() < 1e-15);
    assert!(
        (n.velocity - (c0 + c1) * (0.5 * dt)).norm() < 1e-15,
        "{}",
        n.velocity
    );
    assert!((n.position - (2.0 * c0 + c1) * (dt * dt / 6.0)).norm() < 1e-16);
    // Without a correlation time there is no correction to apply (dead reckoning).
    let mut d = NominalPosition::new(0.0, Vector3::zeros(), Vector3::zeros(), None);
    d.accel_correction = c0;
    d.integrate_accel(0.0, &AT_REST, &q).unwrap();
    d.integrate_accel(dt, &AT_REST, &q).unwrap();
    assert!(d.velocity.norm() < 1e-15 && d.accel_correction == c0);
}

#[test]
fn a_gps_fix_between_imu_samples_meets_the_extrapolated_state() {
    // The fix at 0.05 s, between accelerometer samples at 0 and 0.1 s, is a 100 m outlier
    // (gated), so the state and covariance stay as extrapolated: Δt = 0.05 s of the held
    // acceleration, and P propagated over the same Δt.
    let mut f = PositionFilter::<6>::new(distinct(0.0)).unwrap();
    let c = Matrix3::zeros();
    let push = [AT_REST[0] + 1.0, AT_REST[1], AT_REST[2]];
    f.propagate(0.0, &push, &level(), &c).unwrap();
    f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
    let p0 = *f.covariance();
    let r = f.update_gps(0.05, &[100.0, 0.0, 0.0], &level()).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::RejectedByGate);
    let n = f.nominal().unwrap();
    assert_eq!(n.t, 0.05);
    // (on top of the configured initial velocity, 0.4 m/s north)
    assert!((n.velocity.x - 0.45).abs() < 1e-15);
    assert!((n.position.x - (0.4 * 0.05 + 0.00125)).abs() < 1e-15);
    let sa2 = PositionConfig::paper().accel_noise_density.powi(2);
    let dt: f64 = 0.05;
    let pr = p0[(0, 0)] + 2.0 * dt * p0[(0, 3)] + dt * dt * p0[(3, 3)] + sa2 * dt.powi(3) / 3.0;
    assert!(
        (f.covariance()[(0, 0)] - pr).abs() < 1e-15 * pr,
        "{}",
        f.covariance()[(0, 0)]
    );
}

#[test]
fn a_clipped_axis_gets_the_clipped_noise_on_its_own_ned_axis() {
    // Two filters through the same 10 samples at 100 Hz, one told that body x clipped on
    // each. Yawed 90°: body x is NED east, so east velocity variance alone grows by the
    // clipped noise, σ² Δt_sample per unit time: 10 × 0.01 s × 4.9² × 0.01 = 0.024 m²/s² (to
    // first order; the position block follows it), and north and down are unchanged.
    let cfg = distinct(0.0);
    let yawed = from_euler(0.0, 0.0, core::f64::consts::FRAC_PI_2);
    // The covariance after 0.1 s at `rate` Hz, every sample flagged `clipped`, under `cfg`.
    let after = |cfg: PositionConfig, rate: u32, clipped: u8| {
        let mut f = PositionFilter::<6>::new(cfg).unwrap();
        f.update_gps(0.0, &[0.0; 3], &yawed).unwrap();
        for k in 1..=rate / 10 {
            let t = f64::from(k) / f64::from(rate);
            f.propagate_clipped(t, &AT_REST, clipped, &yawed, &Matrix3::zeros())
                .unwrap();
        }
        *f.covariance()
    };
    let run = |clipped: u8| after(cfg, 100, clipped);
    let (plain, clipped) = (run(0), run(0b001));
    let sigma = cfg.clipped_accel_sigma;
    let want = 10.0 * 0.01 * sigma * sigma * 0.01;
    let d = clipped - plain;
    assert!(
        (d[(4, 4)] - want).abs() < 1e-12 * want.max(1.0),
        "{}",
        d[(4, 4)]
    );
    assert!(d[(3, 3)].abs() < 1e-15 && d[(5, 5)].abs() < 1e-15, "{d}");
    assert!(d[(1, 1)] > 0.0 && d[(0, 0)].abs() < 1e-15);
    // Body z (bit 2) is NED down, whatever the yaw.
    let dz = run(0b100) - plain;
    assert!(
        (dz[(5, 5)] - want).abs() < 1e-12 && dz[(3, 3)].abs() < 1e-15 && dz[(4, 4)].abs() < 1e-15
    );
    // At 200 Hz each covariance step holds two samples: the density is per sample, so over the
    // same 0.1 s the growth halves (σ² × 0.005 s × 0.1 s).
    let d200 = after(cfg, 200, 0b001) - after(cfg, 200, 0);
    assert!(
        (d200[(4, 4)] - want / 2.0).abs() < 1e-12,
        "{}",
        d200[(4, 4)]
    );
    // Ignored when the configuration says so.
    let mut off = cfg;
    off.clipped_accel_sigma = 0.0;
    assert!((after(off, 100, 0b111) - plain).abs().max() < 1e-15);
}

#[test]
fn a_clipped_axis_learns_no_bias_and_keeps_its_bias_variance() {
    // With the bias state, 10 s at rest with a GPS fix every 0.1 s, body x flagged clipped
    // throughout: x's bias estimate stays 0 and its variance at its initial value (the
    // frozen state's covariance is that of the Joseph form with a zero gain: the initial
    // variance plus the bias random walk's σ²T), while y and z,
    // which feel the same 0.2 m/s² error, learn theirs.
    let cfg = PositionConfig {
        estimate_accel_bias: true,
        attitude_coupling_time: 0.0,
        clipped_accel_sigma: 0.0,
        ..distinct(0.0)
    };
    let run = |clipped: u8| {
        let mut f = PositionFilter::<9>::new(cfg).unwrap();
        f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
        let biased = [AT_REST[0] + 0.2, AT_REST[1] + 0.2, AT_REST[2] + 0.2];
        for k in 1..=1000 {
            let t = f64::from(k) / 100.0;
            f.propagate_clipped(t, &biased, clipped, &level(), &Matrix3::zeros())
                .unwrap();
            if k % 10 == 0 {
                f.update_gps(t, &[0.0; 3], &level()).unwrap();
            }
        }
        f
    };
    let (free, frozen) = (run(0), run(0b001));
    let b_free = free.nominal().unwrap().accel_bias;
    let b_frozen = frozen.nominal().unwrap().accel_bias;
    let s0 = cfg.initial_accel_bias_sigma * cfg.initial_accel_bias_sigma;
    assert!(b_free.x > 0.01, "{b_free}");
    assert_eq!(b_frozen.x, 0.0);
    let walk = cfg.accel_bias_random_walk_density.powi(2) * 10.0;
    assert!((frozen.covariance()[(6, 6)] - (s0 + walk)).abs() < 1e-15);
    assert!(free.covariance()[(6, 6)] < 0.9 * s0);
    // The other axes learn as if nothing clipped.
    assert!((b_frozen.y - b_free.y).abs() < 1e-12 && (b_frozen.z - b_free.z).abs() < 1e-12);
    // Still a covariance: symmetric, positive definite.
    let p = frozen.covariance();
    assert!((p - p.transpose()).abs().max() == 0.0);
    assert!(p.cholesky().is_some());
}

#[test]
fn the_attitude_coupling_sees_the_mean_force_not_the_vibration() {
    // 40 m/s² of 26.6 Hz on body z over gravity, a 0.1 rad attitude σ: the coupling noise
    // `G P_θ Gᵀ` is that of the mean force (g), not of the peaks (up to 5 g). After 10 s the
    // horizontal velocity variances with the line are 6.7 % above those without (the 3 m/s²
    // the first-order low-pass leaves of the line); with the instantaneous force, as before,
    // they were 8.75× larger.
    let cfg = distinct(10.0);
    let p_theta = Matrix3::identity() * 1e-2;
    let run = |amplitude: f64| {
        let mut f = PositionFilter::<9>::new(cfg).unwrap();
        f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
        for k in 1..=1000 {
            let t = f64::from(k) / 100.0;
            let z = AT_REST[2] + amplitude * (2.0 * core::f64::consts::PI * 26.6 * t).sin();
            f.propagate(t, &[AT_REST[0], AT_REST[1], z], &level(), &p_theta)
                .unwrap();
        }
        f.flush_covariance();
        *f.covariance()
    };
    let (quiet, shaken) = (run(0.0), run(40.0));
    for i in 3..6 {
        let ratio = shaken[(i, i)] / quiet[(i, i)];
        assert!((1.0..1.14).contains(&ratio), "axis {i}: {ratio}");
    }
}

#[test]
fn vibration_jitter_enters_the_output_covariance_and_the_gps_innovation() {
    // 30 m/s² of 26.6 Hz on body z, 3 s at 100 Hz, then one GPS fix. With
    // adaptive_accel_noise the output covariance is the filter's plus the measured jitter on
    // the velocity and position blocks, the fix's innovation covariance holds the position
    // jitter (its NIS is that of S = P + R + J_r), and without the option nothing changes.
    let run = |adaptive: bool| {
        let cfg = PositionConfig {
            adaptive_accel_noise: adaptive,
            ..distinct(0.0)
        };
        let mut f = PositionFilter::<6>::new(cfg).unwrap();
        f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
        for k in 1..=300 {
            let t = f64::from(k) / 100.0;
            let z = AT_REST[2] + 30.0 * (2.0 * core::f64::consts::PI * 26.6 * t).sin();
            f.propagate(t, &[AT_REST[0], AT_REST[1], z], &level(), &Matrix3::zeros())
                .unwrap();
        }
        f
    };
    let (plain, adaptive) = (run(false), run(true));
    let (jv, jr) = adaptive.vibration_jitter();
    // Trapezoidal gain at 26.6 Hz sampled at 100 Hz, 0.76/ω: variance ≈ 0.0093 (m/s)².
    assert!((jv[(2, 2)] / 0.0092 - 1.0).abs() < 0.05, "{jv}");
    assert!(jr[(2, 2)] > 0.0 && jr[(2, 2)] < 1e-5, "{jr}");
    assert_eq!(plain.vibration_jitter().0, Matrix3::zeros());
    assert_eq!(plain.output_covariance(), *plain.covariance());
    let d = adaptive.output_covariance() - adaptive.covariance();
    // Exact but for the rounding of P + J.
    let rounding = 4.0 * f64::EPSILON * adaptive.covariance().abs().max();
    assert!((d.fixed_view::<3, 3>(3, 3) - jv).abs().max() < rounding);
    assert!((d.fixed_view::<3, 3>(0, 0) - jr).abs().max() < rounding);
    assert_eq!(d.fixed_view::<3, 3>(0, 3).into_owned(), Matrix3::zeros());
    // The fix: NIS with the jitter in S.
    let mut f = adaptive.clone();
    f.advance_to(3.01, &level());
    let y = Vector3::new(0.05, -0.03, 0.04) - f.nominal().unwrap().position;
    let (_, jr) = f.vibration_jitter();
    let s = f.covariance().fixed_view::<3, 3>(0, 0).into_owned()
        + Matrix3::from_diagonal(&Vector3::new(0.09, 0.09, 0.64))
        + Matrix3::from_diagonal(&jr.diagonal());
    let want = y.dot(&(s.try_inverse().unwrap() * y));
    let report = f.update_gps(3.01, &[0.05, -0.03, 0.04], &level()).unwrap();
    assert!(
        (report.nis / want - 1.0).abs() < 1e-9,
        "{} vs {want}",
        report.nis
    );
}

#[test]
fn clipped_noise_grows_with_the_overshoot_when_the_monitor_runs() {
    // 2 s of a 26.6 Hz line on body z at 100 Hz, read through a ±78.45 m/s² range with the
    // clip flags set where it clips. With the monitor (adaptive_accel_noise), a clipped
    // axis's noise is max(0.5 g, overshoot·√(clipped samples in 0.5 s)): for 80 m/s²
    // (overshoot 11.4 m/s², ~8 clipped samples per 0.5 s) the down-velocity variance the clip
    // flags add is about 11× what the fixed 0.5 g adds.
    let range = 8.0 * 9.806_65;
    let run = |adaptive: bool, sigma: f64| {
        let cfg = PositionConfig {
            adaptive_accel_noise: adaptive,
            clipped_accel_sigma: sigma,
            ..distinct(0.0)
        };
        let mut f = PositionFilter::<6>::new(cfg).unwrap();
        f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
        for k in 1..=200 {
            let t = f64::from(k) / 100.0;
            let z = AT_REST[2] + 80.0 * (2.0 * core::f64::consts::PI * 26.6 * t).sin();
            let clipped = if z.abs() > range { 0b100 } else { 0 };
            let read = z.clamp(-range, range);
            f.propagate_clipped(t, &[0.0, 0.0, read], clipped, &level(), &Matrix3::zeros())
                .unwrap();
        }
        f.flush_covariance();
        f.covariance()[(5, 5)]
    };
    let s = CLIPPED_ACCEL_SIGMA;
    let fixed = run(false, s) - run(false, 0.0);
    let adaptive = run(true, s) - run(true, 0.0);
    // 2 s × 16 % × 100 Hz ≈ 34 clipped samples: fixed adds 34 × (4.9 × 0.01)² ≈ 0.08.
    assert!(
        (fixed / (34.0 * (s * 0.01).powi(2)) - 1.0).abs() < 0.06,
        "{fixed}"
    );
    // Measured 11.3× (the rule's σ ≈ 3.4 × 4.9 m/s²), 0.97 of the fixed estimate.
    assert!(
        adaptive > 6.0 * fixed && adaptive < 20.0 * fixed,
        "{adaptive} vs {fixed}"
    );
    // A configured σ larger than the rule's keeps its own.
    let large = run(true, 200.0) - run(true, 0.0);
    let large_fixed = run(false, 200.0) - run(false, 0.0);
    assert!(
        (large / large_fixed - 1.0).abs() < 1e-9,
        "{large} vs {large_fixed}"
    );
}

#[test]
fn a_gps_reset_by_rejection_reports_reset_and_clears_the_streak() {
    // Fixes 50 m off a confident filter are rejected; the one that comes 7 s after the first
    // rejection resets position to itself and is reported as Reset.
    let cfg = distinct(0.0);
    let mut f = PositionFilter::<6>::new(cfg).unwrap();
    f.update_gps(0.0, &[0.0; 3], &level()).unwrap();
    let mut outcomes = Vec::new();
    for k in 1..=100 {
        let t = 0.1 * f64::from(k);
        f.propagate(t, &AT_REST, &level(), &Matrix3::zeros())
            .unwrap();
        if k >= 10 {
            outcomes.push(
                f.update_gps(t, &[50.0, 0.0, 0.0], &level())
                    .unwrap()
                    .outcome,
            );
            if outcomes.last() == Some(&UpdateOutcome::Reset) {
                break;
            }
        } else {
            f.update_gps(t, &[0.0; 3], &level()).unwrap();
        }
    }
    assert_eq!(outcomes.first(), Some(&UpdateOutcome::RejectedByGate));
    assert_eq!(outcomes.last(), Some(&UpdateOutcome::Reset), "{outcomes:?}");
    assert_eq!(f.gps_rejected_since(), None);
    assert_eq!(f.last_report().outcome, UpdateOutcome::Reset);
    assert!((f.nominal().unwrap().position.x - 50.0).abs() < 1e-9);
    // 1.0 s to 8.0 s: 71 fixes, the last the reset.
    assert_eq!(outcomes.len(), 71);
}
