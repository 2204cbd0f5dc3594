//! Small, exact checks of the coupled 15-state filter that its Monte Carlo tests
//! (`helistate-sim/tests/coupled_consistency.rs`, `recovery_coupled.rs`) see only through
//! averages: how it starts, each update against an independent dense Kalman update, the
//! frozen states, the resets and the IMU-gap restart. Each oracle is computed here.

use helistate_core::kalman::{ResetKind, UpdateOutcome};
use helistate_core::rotation::{euler_jacobian, from_euler, to_euler};
use helistate_core::{AttitudeConfig, CoupledFilter, PositionConfig};
use nalgebra::{SMatrix, SVector, Vector3};

type Cov = SMatrix<f64, 15, 15>;
const G: f64 = 9.806_65;
/// Tilted, turning and accelerating: every block of the covariance gets correlated.
const ROLL: f64 = 0.2;
const PITCH: f64 = -0.1;
const YAW: f64 = 0.5;
const GYRO: [f64; 3] = [0.05, -0.03, 0.1];

fn filter() -> CoupledFilter {
    CoupledFilter::new(AttitudeConfig::paper(), PositionConfig::paper()).unwrap()
}

/// Noisy sensors, so that the gyro noise through the accelerometers' lever and the
/// accelerometer-bias random walk are a visible share of a step's increment.
fn noisy() -> (AttitudeConfig, PositionConfig) {
    let mut ac = AttitudeConfig::paper();
    ac.gyro.rate_noise_density = 0.05;
    let pc = PositionConfig {
        accel_bias_random_walk_density: 0.05,
        ..PositionConfig::paper()
    };
    (ac, pc)
}

/// The specific force of a vehicle at the test's attitude accelerating 1 m/s² north.
fn force() -> [f64; 3] {
    let q = from_euler(ROLL, PITCH, YAW);
    let f = q.inverse() * (Vector3::new(1.0, 0.0, 0.0) - Vector3::new(0.0, 0.0, G));
    f.into()
}

/// A filter started from readings at t = 0 and a fix at t = 0.02, then propagated to
/// `until` at 100 Hz with the attitude aided at 10 Hz and GPS at 5 Hz (all on their truth,
/// roughly: the checks here are of the algebra, not of accuracy).
fn running(until: f64) -> CoupledFilter {
    running_with(filter(), until)
}

/// [`running`] from the filter `f`.
fn running_with(mut f: CoupledFilter, until: f64) -> CoupledFilter {
    let mut k = 0;
    loop {
        let t = f64::from(k) * 0.01;
        if t > until + 1e-9 {
            break f;
        }
        f.propagate_gyro(t, &GYRO).unwrap();
        f.propagate_accel(t, &force(), 0).unwrap();
        if k % 10 == 0 {
            let [roll, pitch, yaw] =
                to_euler(&f.attitude().map_or(from_euler(ROLL, PITCH, YAW), |a| a.q));
            f.update_inclinometers(t, roll, pitch).unwrap();
            f.update_compass(t, yaw).unwrap();
        }
        if k % 20 == 2 {
            let p = f.position().map_or([0.0; 3], |n| n.position.into());
            f.update_gps(t, &p).unwrap();
        }
        k += 1;
    }
}

/// The dense Joseph-form update `K = PHᵀ(HPHᵀ + R)⁻¹`, `P⁺ = (I − KH)P(I − KH)ᵀ + KRKᵀ`.
fn dense_update<const M: usize>(
    p: &Cov,
    h: &SMatrix<f64, M, 15>,
    r: &SMatrix<f64, M, M>,
    y: &SVector<f64, M>,
) -> (SVector<f64, 15>, Cov) {
    let s = h * p * h.transpose() + r;
    let k = p * h.transpose() * s.try_inverse().unwrap();
    let ikh = Cov::identity() - k * h;
    (k * y, ikh * p * ikh.transpose() + k * r * k.transpose())
}

/// The reset after injecting `δθ`: `G P Gᵀ`, `G = blockdiag(I − ½[δθ×], I)`.
fn reset(p: &Cov, dtheta: &Vector3<f64>) -> Cov {
    let mut g = Cov::identity();
    g.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(nalgebra::Matrix3::identity() - 0.5 * dtheta.cross_matrix()));
    g * p * g.transpose()
}

fn close(a: &Cov, b: &Cov, rel: f64) -> bool {
    (a - b).norm() <= rel * b.norm()
}

#[test]
fn it_starts_from_the_readings_and_the_first_fix() {
    let mut f = filter();
    f.propagate_gyro(0.0, &GYRO).unwrap();
    f.propagate_accel(0.0, &force(), 0).unwrap();
    // No attitude yet: GPS is not processed.
    let r = f.update_gps(0.0, &[1.0, 2.0, 3.0]).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::NotInitialised);
    assert!(f.position().is_none());
    f.update_inclinometers(0.0, ROLL, PITCH).unwrap();
    assert!(!f.is_initialised());
    f.update_compass(0.0, YAW).unwrap();
    assert!(f.is_initialised());
    let a = *f.attitude().unwrap();
    let e = to_euler(&a.q);
    assert!((e[0] - ROLL).abs() < 1e-12 && (e[1] - PITCH).abs() < 1e-12);
    assert!((e[2] - YAW).abs() < 1e-12);
    // Attitude block: the readings' noise through W⁻¹; nothing else but the gyro bias's.
    let p = *f.covariance();
    let w = euler_jacobian(ROLL, PITCH);
    let back = w * p.fixed_view::<3, 3>(0, 0) * w.transpose();
    let s2 = 0.01_f64.powi(2);
    assert!((back - nalgebra::Matrix3::identity() * s2).norm() < 1e-15);
    let b2 = (1.0_f64.to_radians()).powi(2);
    for i in 9..12 {
        assert!((p[(i, i)] - b2).abs() < 1e-18);
    }
    assert_eq!(p.fixed_view::<6, 15>(3, 0).norm(), 0.0);
    // The first fix: position at it with the GPS noise, velocity unknown (100 m/s), the
    // accelerometer bias at its prior, none of them correlated with the attitude.
    let r = f.update_gps(0.0, &[1.0, 2.0, 3.0]).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::NotInitialised);
    let n = *f.position().unwrap();
    assert_eq!(n.position, Vector3::new(1.0, 2.0, 3.0));
    let p = *f.covariance();
    let sb = PositionConfig::paper().initial_accel_bias_sigma;
    for i in 0..3 {
        assert!((p[(6 + i, 6 + i)] - 0.07_f64.powi(2)).abs() < 1e-18);
        assert!((p[(3 + i, 3 + i)] - 1e4).abs() < 1e-9);
        assert!((p[(12 + i, 12 + i)] - sb * sb).abs() < 1e-18);
    }
    assert_eq!(p.fixed_view::<3, 12>(0, 3).norm(), 0.0);
    assert_eq!(f.gps_counters.skipped, 2);
}

#[test]
fn a_gps_fix_is_the_dense_update_and_corrects_the_attitude() {
    let mut f = running(3.0);
    let t = 3.005;
    f.advance_to(t);
    f.flush_covariance();
    let p0 = *f.covariance();
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    let z = n0.position + Vector3::new(0.02, -0.015, 0.01);
    let r = f.update_gps(t, &z.into()).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Accepted);
    let mut h = SMatrix::<f64, 3, 15>::zeros();
    h.fixed_view_mut::<3, 3>(0, 6)
        .copy_from(&nalgebra::Matrix3::identity());
    let rn = SMatrix::<f64, 3, 3>::identity() * 0.07_f64.powi(2);
    let (dx, post) = dense_update(&p0, &h, &rn, &(z - n0.position));
    let n = f.position().unwrap();
    assert!((n.position - n0.position - dx.fixed_rows::<3>(6)).norm() < 1e-12);
    assert!((n.velocity - n0.velocity - dx.fixed_rows::<3>(3)).norm() < 1e-12);
    assert!((n.accel_bias - n0.accel_bias - dx.fixed_rows::<3>(12)).norm() < 1e-12);
    let a = f.attitude().unwrap();
    assert!((a.bias - a0.bias - dx.fixed_rows::<3>(9)).norm() < 1e-14);
    // GPS moved the attitude (the coupling), by the local rotation δθ of the gain.
    let dtheta = dx.fixed_rows::<3>(0).into_owned();
    assert!(dtheta.norm() > 1e-7, "{dtheta}");
    let moved = helistate_core::rotation::attitude_error(&a.q, &a0.q);
    assert!((moved - dtheta).norm() < 1e-9 * dtheta.norm().max(1e-12) + 1e-15);
    assert!(close(f.covariance(), &reset(&post, &dtheta), 1e-10));
}

#[test]
fn an_inclinometer_update_is_the_dense_update_and_corrects_the_velocity() {
    let mut f = running(3.0);
    let t = 3.005;
    f.advance_to(t);
    f.flush_covariance();
    let p0 = *f.covariance();
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    let [roll, pitch, _] = to_euler(&a0.q);
    let (dr, dp) = (0.003, -0.002);
    let r = f.update_inclinometers(t, roll + dr, pitch + dp).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Accepted);
    let w = euler_jacobian(roll, pitch);
    let mut h = SMatrix::<f64, 2, 15>::zeros();
    for i in 0..2 {
        for j in 0..3 {
            h[(i, j)] = w[(i, j)];
        }
    }
    let rn = SMatrix::<f64, 2, 2>::identity() * 0.01_f64.powi(2);
    let (dx, post) = dense_update(&p0, &h, &rn, &SVector::<f64, 2>::new(dr, dp));
    let n = f.position().unwrap();
    let dv = dx.fixed_rows::<3>(3).into_owned();
    assert!(
        dv.norm() > 1e-6,
        "the tilt's correlation with velocity moves it: {dv}"
    );
    assert!((n.velocity - n0.velocity - dv).norm() < 1e-11);
    assert!((n.position - n0.position - dx.fixed_rows::<3>(6)).norm() < 1e-11);
    let dtheta = dx.fixed_rows::<3>(0).into_owned();
    assert!(close(f.covariance(), &reset(&post, &dtheta), 1e-9));
}

#[test]
fn a_contested_attitude_is_not_corrected_by_gps() {
    let mut f = running(3.0);
    // A compass reading 90° off: rejected, a rejection streak starts.
    let yaw = to_euler(&f.attitude().unwrap().q)[2];
    let r = f.update_compass(3.01, yaw + 1.5).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::RejectedByGate);
    assert_eq!(f.rejected_since()[1], Some(3.01));
    let a0 = *f.attitude().unwrap();
    let n0 = *f.position().unwrap();
    let z = n0.position + Vector3::new(0.05, 0.0, 0.0);
    assert_eq!(
        f.update_gps(3.02, &z.into()).unwrap().outcome,
        UpdateOutcome::Accepted
    );
    let (a, n) = (f.attitude().unwrap(), f.position().unwrap());
    // Attitude, gyro bias and accelerometer bias as they were (the attitude extrapolated to
    // the fix's time only); position corrected.
    assert_eq!(a.bias, a0.bias);
    assert_eq!(n.accel_bias, n0.accel_bias);
    assert!((n.position - n0.position).norm() > 1e-3);
    // Accepting the compass again ends the streak, and GPS corrects the attitude again.
    let yaw = to_euler(&f.attitude().unwrap().q)[2];
    assert_eq!(
        f.update_compass(3.03, yaw).unwrap().outcome,
        UpdateOutcome::Accepted
    );
    assert_eq!(f.rejected_since()[1], None);
    let b0 = f.attitude().unwrap().bias;
    let z = f.position().unwrap().position + Vector3::new(0.05, 0.0, 0.0);
    f.update_gps(3.04, &z.into()).unwrap();
    assert_ne!(f.attitude().unwrap().bias, b0);
}

#[test]
fn a_clipped_axis_learns_no_bias_from_the_next_fix() {
    let mut f = running(3.0);
    f.propagate_gyro(3.01, &GYRO).unwrap();
    f.propagate_accel(3.01, &force(), 0b010).unwrap();
    let b0 = f.position().unwrap().accel_bias;
    let z = f.position().unwrap().position + Vector3::new(0.05, -0.04, 0.03);
    f.update_gps(3.015, &z.into()).unwrap();
    let b = f.position().unwrap().accel_bias;
    assert_eq!(b.y, b0.y);
    assert_ne!(b.x, b0.x);
    assert_ne!(b.z, b0.z);
    // The flag covers that one update only.
    let z = f.position().unwrap().position + Vector3::new(0.05, -0.04, 0.03);
    f.update_gps(3.02, &z.into()).unwrap();
    assert_ne!(f.position().unwrap().accel_bias.y, b.y);
}

#[test]
fn persistent_gps_rejection_resets_position_once_after_the_timeout() {
    let mut f = running(3.0);
    let timeout = PositionConfig::paper().gps_reset_timeout;
    let mut resets = Vec::new();
    let mut k = 0;
    loop {
        let t = 3.0 + f64::from(k) * 0.2;
        if t > 3.0 + timeout + 0.5 {
            break;
        }
        let p = f.position().unwrap().position + Vector3::new(50.0, 0.0, 0.0);
        let r = f.update_gps(t, &p.into()).unwrap();
        if r.outcome == UpdateOutcome::Reset {
            resets.push(t);
            // The reset position is the fix, with the GPS noise and no correlation.
            let c = f.covariance();
            assert!((c[(6, 6)] - 0.07_f64.powi(2)).abs() < 1e-15);
            assert_eq!(c.fixed_view::<3, 6>(6, 0).norm(), 0.0);
            assert_eq!(f.position().unwrap().position, p);
        }
        k += 1;
    }
    assert_eq!(resets.len(), 1, "{resets:?}");
    assert!((resets[0] - (3.0 + timeout)).abs() < 1e-9);
    assert_eq!(f.last_reset(), Some((ResetKind::GpsRejected, resets[0])));
    assert_eq!(f.gps_counters.resets, 1);
    // The resetting fix counts as a reset, not as a rejection too; the two after it are
    // accepted (the reset velocity is unknown, so 50 m in 0.2 s is inside the gate).
    assert_eq!(f.gps_counters.rejected as i64, i64::from(k) - 3);
}

#[test]
fn an_imu_gap_restarts_the_attitude_from_the_readings_and_the_position_from_the_next_fix() {
    let mut f = running(3.0);
    let v0 = f.position().unwrap().velocity;
    f.restart_after_gap_gyro(4.0, &GYRO).unwrap();
    f.restart_after_gap_accel(4.0, &force()).unwrap();
    let pi2 = std::f64::consts::PI.powi(2);
    assert!((f.covariance()[(0, 0)] - pi2).abs() < 1e-12);
    assert_eq!(f.covariance().fixed_view::<3, 12>(0, 3).norm(), 0.0);
    // Nothing integrated across the gap: the next sample moves velocity by its own 10 ms.
    f.propagate_gyro(4.01, &GYRO).unwrap();
    f.propagate_accel(4.01, &force(), 0).unwrap();
    assert!((f.position().unwrap().velocity - v0).norm() < 0.05);
    let bias_var = f.covariance()[(9, 9)];
    // GPS waits for the attitude.
    let z = [0.0; 3];
    assert_eq!(
        f.update_gps(4.0, &z).unwrap().outcome,
        UpdateOutcome::NotInitialised
    );
    f.update_inclinometers(4.01, ROLL, PITCH).unwrap();
    let r = f.update_compass(4.01, YAW).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Reset);
    assert_eq!(f.last_reset(), Some((ResetKind::ImuGap, 4.01)));
    assert!((f.covariance()[(9, 9)] - bias_var).abs() < 1e-12 * bias_var);
    let r = f.update_gps(4.02, &[7.0, 8.0, 9.0]).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Reset);
    assert_eq!(f.position().unwrap().position, Vector3::new(7.0, 8.0, 9.0));
}

#[test]
fn a_gap_before_the_first_fix_leaves_the_first_fixes_alone() {
    let mut f = filter();
    f.propagate_gyro(0.0, &GYRO).unwrap();
    f.update_inclinometers(0.0, ROLL, PITCH).unwrap();
    f.update_compass(0.0, YAW).unwrap();
    f.restart_after_gap_gyro(1.0, &GYRO).unwrap();
    f.update_inclinometers(1.0, ROLL, PITCH).unwrap();
    f.update_compass(1.0, YAW).unwrap();
    f.propagate_accel(1.0, &force(), 0).unwrap();
    assert_eq!(
        f.update_gps(1.0, &[0.0; 3]).unwrap().outcome,
        UpdateOutcome::NotInitialised
    );
    f.propagate_gyro(1.01, &GYRO).unwrap();
    f.propagate_accel(1.01, &force(), 0).unwrap();
    let p = f.position().unwrap().position;
    assert_eq!(
        f.update_gps(1.01, &p.into()).unwrap().outcome,
        UpdateOutcome::Accepted
    );
}

#[test]
fn a_re_initialisation_carries_the_older_reading_with_the_bias_corrected_rate() {
    // After a gap, the tilt read at 4.00 s and the heading at 4.05 s: the attitude starts at
    // 4.05 s with the tilt carried by the Euler rates W(ω − b̂) of the held gyro sample.
    let config = AttitudeConfig {
        initial_bias: [0.01, -0.02, 0.005],
        ..AttitudeConfig::paper()
    };
    let mut f = CoupledFilter::new(config, PositionConfig::paper()).unwrap();
    f.propagate_gyro(3.0, &GYRO).unwrap();
    f.update_inclinometers(3.0, ROLL, PITCH).unwrap();
    f.update_compass(3.0, YAW).unwrap();
    f.propagate_gyro(3.01, &GYRO).unwrap();
    f.restart_after_gap_gyro(4.0, &GYRO).unwrap();
    let b = f.attitude().unwrap().bias;
    assert!(b.norm() > 1e-3, "a bias to tell ω from ω − b̂: {b}");
    f.update_inclinometers(4.0, ROLL, PITCH).unwrap();
    let r = f.update_compass(4.05, YAW).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Reset);
    let e = to_euler(&f.attitude().unwrap().q);
    let rates = euler_jacobian(ROLL, PITCH) * (Vector3::from(GYRO) - b);
    assert!((e[0] - (ROLL + rates[0] * 0.05)).abs() < 1e-12, "{e:?}");
    assert!((e[1] - (PITCH + rates[1] * 0.05)).abs() < 1e-12);
    assert!((e[2] - YAW).abs() < 1e-12);
}

#[test]
fn bad_input_is_an_error_naming_the_field() {
    let mut f = running(0.5);
    assert_eq!(
        f.propagate_gyro(0.6, &[1e3, 0.0, 0.0]).unwrap_err().field,
        "gyro"
    );
    assert_eq!(
        f.propagate_accel(0.6, &[0.0, 1e4, 0.0], 0)
            .unwrap_err()
            .field,
        "accel"
    );
    assert_eq!(
        f.update_gps(0.6, &[f64::NAN, 0.0, 0.0]).unwrap_err().field,
        "gps"
    );
    assert_eq!(
        f.update_compass(0.6, f64::INFINITY).unwrap_err().field,
        "compass.yaw"
    );
    assert_eq!(f.update_gps(0.1, &[0.0; 3]).unwrap_err().field, "gps.t");
    assert!(f.is_healthy());
}

/// Van Loan's discretisation of the continuous error model (docs/EQUATIONS.md C1) over `dt`
/// at constant `ω`, `f` and `R`: `Φ = exp(FΔt)`, `Q_d = ∫ Φ(s) G Q Gᵀ Φ(s)ᵀ ds`, from
/// `exp([[−F, GQGᵀ], [0, Fᵀ]]Δt)` (Van Loan 1978), independent of the filter's closed forms.
fn van_loan(
    omega: &Vector3<f64>,
    f: &Vector3<f64>,
    r: &nalgebra::Matrix3<f64>,
    dt: f64,
) -> (Cov, Cov) {
    van_loan_with(
        &AttitudeConfig::paper(),
        &PositionConfig::paper(),
        omega,
        f,
        r,
        dt,
    )
}

/// [`van_loan`] with the noise of `ac` and `pc`.
fn van_loan_with(
    ac: &AttitudeConfig,
    pc: &PositionConfig,
    omega: &Vector3<f64>,
    f: &Vector3<f64>,
    r: &nalgebra::Matrix3<f64>,
    dt: f64,
) -> (Cov, Cov) {
    let mut a = SMatrix::<f64, 15, 15>::zeros();
    let i3 = nalgebra::Matrix3::identity();
    a.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-omega.cross_matrix()));
    a.fixed_view_mut::<3, 3>(0, 9).copy_from(&(-i3));
    a.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(-r * f.cross_matrix()));
    a.fixed_view_mut::<3, 3>(3, 12).copy_from(&(-r));
    a.fixed_view_mut::<3, 3>(6, 3).copy_from(&i3);
    let mut q = SMatrix::<f64, 15, 15>::zeros();
    let densities = [
        (0, ac.gyro.rate_noise_density),
        (3, pc.accel_noise_density),
        (9, ac.gyro.rate_random_walk_density),
        (12, pc.accel_bias_random_walk_density),
    ];
    for (o, d) in densities {
        q.fixed_view_mut::<3, 3>(o, o).copy_from(&(i3 * (d * d)));
    }
    let mut m = SMatrix::<f64, 30, 30>::zeros();
    m.fixed_view_mut::<15, 15>(0, 0).copy_from(&(-a * dt));
    m.fixed_view_mut::<15, 15>(0, 15).copy_from(&(q * dt));
    m.fixed_view_mut::<15, 15>(15, 15)
        .copy_from(&(a.transpose() * dt));
    let e = m.exp();
    let phi = e.fixed_view::<15, 15>(15, 15).transpose();
    let qd = phi * e.fixed_view::<15, 15>(0, 15);
    (phi, qd)
}

#[test]
fn a_covariance_step_is_van_loans_discretisation_of_the_error_model() {
    // One gyro interval at constant rate and force: the filter's step against Van Loan's of
    // the continuous model. They differ by what the filter's Φ leaves out, the rotation over
    // the step in the lever (`ωΔt` = 1.2e-3 relative) and R at the step's end against its
    // start; a wrong sign or factor anywhere is O(1) of the increment.
    let mut f = running(3.0);
    let p0 = *f.covariance();
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    let omega = Vector3::from(GYRO) - a0.bias;
    let force_b = Vector3::from(force()) - n0.accel_bias;
    f.propagate_gyro(3.01, &GYRO).unwrap();
    assert_eq!(f.covariance_time(), Some(3.01));
    let p1 = *f.covariance();
    let r = *f.attitude().unwrap().q.to_rotation_matrix().matrix();
    let (phi, qd) = van_loan(&omega, &force_b, &r, 0.01);
    let want = phi * p0 * phi.transpose() + qd;
    let (got_step, want_step) = (p1 - p0, want - p0);
    let err = (got_step - want_step).norm() / want_step.norm();
    assert!(err < 1.6e-5, "relative error of the increment {err:.2e}");
    // Block by block, so that a small block's error is not hidden by a large one's; bounds
    // twice the measured relative errors: θθ and θb_g exact (the same closed form), vθ and θv
    // 4.0e-4 (the rotation within the step), vv 5.5e-6, vp 7.8e-6, pp 7.8e-9, vb_a 2.2e-5,
    // pb_a 5.8e-8, pθ 2.3e-6, the bias blocks exact.
    let bounds = [
        ((0, 0), 1e-13),
        ((0, 9), 1e-13),
        ((0, 3), 8e-4),
        ((3, 0), 8e-4),
        ((3, 3), 1.1e-5),
        ((3, 6), 1.6e-5),
        ((6, 6), 1.6e-8),
        ((3, 12), 4.5e-5),
        ((6, 12), 1.2e-7),
        ((6, 0), 4.6e-6),
        ((9, 9), 1e-14),
        ((12, 12), 1e-14),
    ];
    for ((i, j), bound) in bounds {
        let g = got_step.fixed_view::<3, 3>(i, j).into_owned();
        let w = want_step.fixed_view::<3, 3>(i, j).into_owned();
        let rel = (g - w).norm() / w.norm();
        assert!(
            rel <= bound,
            "block ({i}, {j}): {rel:.3e} against {bound:.1e}"
        );
    }
}

/// [`running`] at `rate` Hz with the accelerometer alternating `force() ± wobble` on body x.
fn running_at(rate: f64, until: f64, wobble: f64) -> CoupledFilter {
    let mut f = filter();
    let mut k = 0u32;
    loop {
        let t = f64::from(k) / rate;
        if t > until + 1e-9 {
            break f;
        }
        let mut a = force();
        a[0] += if k.is_multiple_of(2) { wobble } else { -wobble };
        f.propagate_gyro(t, &GYRO).unwrap();
        f.propagate_accel(t, &a, 0).unwrap();
        let every = (rate / 10.0).round() as u32;
        if k.is_multiple_of(every) {
            let q = f.attitude().map_or(from_euler(ROLL, PITCH, YAW), |a| a.q);
            let [roll, pitch, yaw] = to_euler(&q);
            f.update_inclinometers(t, roll, pitch).unwrap();
            f.update_compass(t, yaw).unwrap();
        }
        if k % (2 * every) == 2 {
            let p = f.position().map_or([0.0; 3], |n| n.position.into());
            f.update_gps(t, &p).unwrap();
        }
        k += 1;
    }
}

#[test]
fn at_200_hz_a_step_spans_two_samples_at_their_mean_force() {
    // Two accelerometer samples per 10 ms step, 0.3 m/s² either side of their mean on body x:
    // the step is Van Loan's at the mean force, to the bounds of the 100 Hz test.
    let mut f = running_at(200.0, 3.0, 0.3);
    let p0 = *f.covariance();
    assert_eq!(f.covariance_time(), Some(3.0));
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    // The sample at 3.0 is in (+0.3 at even k = 600); the one at 3.005 comes next.
    let mut second = force();
    second[0] -= 0.3;
    f.propagate_gyro(3.005, &GYRO).unwrap();
    assert_eq!(
        f.covariance_time(),
        Some(3.0),
        "half a covariance period: no step yet"
    );
    f.propagate_accel(3.005, &second, 0).unwrap();
    f.propagate_gyro(3.01, &GYRO).unwrap();
    assert_eq!(f.covariance_time(), Some(3.01));
    let p1 = *f.covariance();
    let omega = Vector3::from(GYRO) - a0.bias;
    let mean = Vector3::from(force()) - n0.accel_bias;
    let r = *f.attitude().unwrap().q.to_rotation_matrix().matrix();
    let (phi, qd) = van_loan(&omega, &mean, &r, 0.01);
    let (got, want) = (p1 - p0, phi * p0 * phi.transpose() + qd - p0);
    let err = (got - want).norm() / want.norm();
    assert!(err < 1.6e-5, "relative error of the increment {err:.2e}");
    let lever = |m: &Cov| m.fixed_view::<3, 3>(3, 0).into_owned();
    let rel = (lever(&got) - lever(&want)).norm() / lever(&want).norm();
    assert!(rel < 8e-4, "vθ block {rel:.2e}");
}

#[test]
fn a_clipped_sample_inflates_the_velocity_variance_on_its_axis() {
    // One clipped body-z sample in a 10 ms step (two samples at 200 Hz): the velocity
    // covariance grows by R diag(0, 0, σ_clip² Δt_sample) Rᵀ Δt beyond the unclipped step.
    let step = |clipped: u8| {
        let mut f = running_at(200.0, 3.0, 0.0);
        let p0 = *f.covariance();
        f.propagate_gyro(3.005, &GYRO).unwrap();
        f.propagate_accel(3.005, &force(), clipped).unwrap();
        f.propagate_gyro(3.01, &GYRO).unwrap();
        (
            *f.covariance() - p0,
            *f.attitude().unwrap().q.to_rotation_matrix().matrix(),
        )
    };
    let ((plain, _), (clipped, r)) = (step(0), step(0b100));
    let sc = PositionConfig::paper().clipped_accel_sigma;
    let extra = nalgebra::Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, sc * sc * 0.005));
    let want = r * extra * r.transpose() * 0.01;
    let got = (clipped - plain).fixed_view::<3, 3>(3, 3).into_owned();
    assert!((got - want).norm() < 1e-9 * want.norm(), "{got} vs {want}");
}

#[test]
fn an_update_between_samples_meets_the_extrapolated_state() {
    let mut f = running(3.0);
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    let held = n0.held_acceleration().unwrap();
    // 4 ms ahead: both nominals moved (rate and acceleration held), the covariance not yet.
    f.advance_to(3.004);
    let (a, n) = (*f.attitude().unwrap(), *f.position().unwrap());
    assert!((a.t - 3.004).abs() < 1e-12 && (n.t - 3.004).abs() < 1e-12);
    let turned = helistate_core::rotation::attitude_error(&a.q, &a0.q);
    let rate = Vector3::from(GYRO) - a0.bias;
    assert!((turned - rate * 0.004).norm() < 1e-9, "{turned}");
    assert!((n.velocity - n0.velocity - held * 0.004).norm() < 1e-12);
    let dp = n.position - n0.position - n0.velocity * 0.004 - held * (0.5 * 0.004 * 0.004);
    assert!(dp.norm() < 1e-12);
    assert_eq!(f.covariance_time(), Some(3.0));
    // 8 ms: three quarters of a covariance period gathered, the covariance steps, over the
    // 8 ms at the held rate and force (Van Loan's, to the 100 Hz test's bound).
    let p0 = *f.covariance();
    let force_b = Vector3::from(force()) - n0.accel_bias;
    f.advance_to(3.008);
    assert_eq!(f.covariance_time(), Some(3.008));
    let r = *f.attitude().unwrap().q.to_rotation_matrix().matrix();
    let (phi, qd) = van_loan(&rate, &force_b, &r, 0.008);
    let (got, want) = (*f.covariance() - p0, phi * p0 * phi.transpose() + qd - p0);
    let err = (got - want).norm() / want.norm();
    assert!(err < 1.6e-5, "relative error of the increment {err:.2e}");
}

#[test]
fn an_attitude_correction_re_rotates_the_held_acceleration() {
    let mut f = running(3.0);
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    let [roll, pitch, _] = to_euler(&a0.q);
    f.update_inclinometers(3.0, roll + 0.004, pitch - 0.003)
        .unwrap();
    let (a, n) = (f.attitude().unwrap(), f.position().unwrap());
    let dr = a.q * a0.q.inverse();
    let g = Vector3::new(0.0, 0.0, G);
    let want = dr * (n0.held_acceleration().unwrap() - g) + g;
    assert!((n.held_acceleration().unwrap() - want).norm() < 1e-12);
    assert!((dr.angle()) > 1e-4);
}

#[test]
fn gps_velocity_is_remembered_for_the_first_fix_and_then_a_dense_update() {
    let mut f = filter();
    f.propagate_gyro(0.0, &GYRO).unwrap();
    f.propagate_accel(0.0, &force(), 0).unwrap();
    f.update_inclinometers(0.0, ROLL, PITCH).unwrap();
    f.update_compass(0.0, YAW).unwrap();
    let v = [3.0, -1.0, 0.5];
    let r = f.update_gps_velocity(0.0, &v).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::NotInitialised);
    // A fix 0.05 s later pairs with it (within 0.1 s): velocity and its σ from GPS.
    f.propagate_gyro(0.05, &GYRO).unwrap();
    f.propagate_accel(0.05, &force(), 0).unwrap();
    f.update_gps(0.05, &[0.0; 3]).unwrap();
    let sv = PositionConfig::paper().gps_velocity_sigma;
    assert_eq!(f.position().unwrap().velocity, Vector3::from(v));
    assert!((f.covariance()[(3, 3)] - sv * sv).abs() < 1e-15);
    // The next accelerometer sample starts its trapezoid from the acceleration held at the
    // fix: R f + g, here 1 m/s² north.
    f.propagate_gyro(0.06, &GYRO).unwrap();
    f.propagate_accel(0.06, &force(), 0).unwrap();
    let dv = f.position().unwrap().velocity - Vector3::from(v);
    let q0 = f.attitude().unwrap().q;
    // To 1e-3: the attitude has turned since the readings (0.1 rad/s for 0.06 s); a sign
    // error in the held acceleration would be 2g·Δt/2 = 0.1 m/s.
    assert!(
        (dv - Vector3::new(0.01, 0.0, 0.0)).norm() < 1e-3,
        "{dv} ({q0:?})"
    );
    // Then each GPS velocity is the dense update of the velocity block.
    f.advance_to(0.06);
    f.flush_covariance();
    let p0 = *f.covariance();
    let v0 = f.position().unwrap().velocity;
    let z = v0 + Vector3::new(0.05, -0.02, 0.01);
    assert_eq!(
        f.update_gps_velocity(0.06, &z.into()).unwrap().outcome,
        UpdateOutcome::Accepted
    );
    let mut h = SMatrix::<f64, 3, 15>::zeros();
    h.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&nalgebra::Matrix3::identity());
    let rn = SMatrix::<f64, 3, 3>::identity() * (sv * sv);
    let (dx, _) = dense_update(&p0, &h, &rn, &(z - v0));
    assert!((f.position().unwrap().velocity - v0 - dx.fixed_rows::<3>(3)).norm() < 1e-12);
    // An outlier starts a rejection streak, an acceptance ends it.
    let far = f.position().unwrap().velocity + Vector3::new(30.0, 0.0, 0.0);
    let r = f.update_gps_velocity(0.07, &far.into()).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::RejectedByGate);
    assert_eq!(f.rejected_since()[3], Some(0.07));
    let near = f.position().unwrap().velocity;
    f.update_gps_velocity(0.08, &near.into()).unwrap();
    assert_eq!(f.rejected_since()[3], None);
    assert_eq!(f.gps_velocity_counters.accepted, 2);
    assert_eq!(f.gps_velocity_counters.rejected, 1);
}

#[test]
fn a_gps_velocity_too_far_from_the_fix_or_a_prior_sets_the_start_velocity() {
    let start = |config: PositionConfig, tv: f64| {
        let mut f = CoupledFilter::new(AttitudeConfig::paper(), config).unwrap();
        f.propagate_gyro(0.0, &GYRO).unwrap();
        f.update_inclinometers(0.0, ROLL, PITCH).unwrap();
        f.update_compass(0.0, YAW).unwrap();
        f.update_gps_velocity(tv, &[3.0, -1.0, 0.5]).unwrap();
        f.update_gps(0.2, &[0.0; 3]).unwrap();
        (f.position().unwrap().velocity, f.covariance()[(3, 3)])
    };
    let c = PositionConfig::paper();
    // 0.11 s apart: not paired; the velocity is unknown.
    let (v, var) = start(c, 0.09);
    assert_eq!(v, Vector3::zeros());
    assert!((var - 1e4).abs() < 1e-9);
    // 0.1 s apart: paired.
    assert_eq!(start(c, 0.1).0, Vector3::new(3.0, -1.0, 0.5));
    // A prior, without a paired GPS velocity.
    let prior = PositionConfig {
        initial_velocity_source: helistate_core::position::VelocitySource::Prior,
        initial_velocity: [1.0, 2.0, 0.0],
        initial_velocity_sigma: 0.5,
        ..c
    };
    let (v, var) = start(prior, 0.0);
    assert_eq!(v, Vector3::new(1.0, 2.0, 0.0));
    assert!((var - 0.25).abs() < 1e-15);
}

#[test]
fn a_gps_rejection_streak_is_broken_by_an_acceptance() {
    let mut f = running(3.0);
    let timeout = PositionConfig::paper().gps_reset_timeout;
    let off = |f: &mut CoupledFilter, t: f64, d: f64| {
        f.advance_to(t);
        let p: [f64; 3] = (f.position().unwrap().position + Vector3::new(d, 0.0, 0.0)).into();
        f.update_gps(t, &p).unwrap().outcome
    };
    assert_eq!(off(&mut f, 3.0, 50.0), UpdateOutcome::RejectedByGate);
    assert_eq!(off(&mut f, 3.2, 0.0), UpdateOutcome::Accepted);
    assert_eq!(f.rejected_since()[2], None);
    // Rejected again from 3.4 s: the timeout counts from there, so at 3.0 s + timeout (and
    // 0.2 s after) nothing resets yet.
    let mut outcomes = Vec::new();
    let mut t = 3.4;
    while t <= 3.0 + timeout + 0.2 + 1e-9 {
        outcomes.push(off(&mut f, t, 50.0));
        t += 0.2;
    }
    assert!(
        outcomes.iter().all(|o| *o == UpdateOutcome::RejectedByGate),
        "{outcomes:?}"
    );
    assert_eq!(f.gps_counters.rejected as usize, 1 + outcomes.len());
    assert_eq!(f.gps_counters.resets, 0);
    assert_eq!(f.rejected_since()[2], Some(3.4));
}

#[test]
fn persistent_attitude_sensor_rejection_resets_its_angles_after_the_timeout() {
    for (sensor, axes) in [("compass", vec![2]), ("inclinometer", vec![0, 1])] {
        let mut f = running(3.0);
        let timeout = AttitudeConfig::paper().compass_reset_timeout;
        let mut resets = Vec::new();
        let mut k = 0;
        let truth = to_euler(&f.attitude().unwrap().q);
        let wrong = [truth[0] + 0.3, truth[1] - 0.3, truth[2] + 1.0];
        loop {
            let t = 3.0 + f64::from(k) * 0.1;
            if t > 3.0 + timeout + 0.05 {
                break;
            }
            let r = if sensor == "compass" {
                f.update_compass(t, wrong[2]).unwrap()
            } else {
                f.update_inclinometers(t, wrong[0], wrong[1]).unwrap()
            };
            if r.outcome == UpdateOutcome::Reset {
                resets.push(t);
            }
            k += 1;
        }
        assert_eq!(resets.len(), 1, "{sensor}: {resets:?}");
        assert!(
            (resets[0] - (3.0 + timeout)).abs() < 1e-9,
            "{sensor}: {resets:?}"
        );
        let kind = if sensor == "compass" {
            ResetKind::CompassRejected
        } else {
            ResetKind::InclinometerRejected
        };
        assert_eq!(f.last_reset(), Some((kind, resets[0])));
        let e = to_euler(&f.attitude().unwrap().q);
        for axis in axes {
            assert!((e[axis] - wrong[axis]).abs() < 1e-9, "{sensor} axis {axis}");
        }
        let c = if sensor == "compass" {
            f.compass_counters
        } else {
            f.inclinometer_counters
        };
        assert_eq!((c.resets, c.rejected), (1, k as u64 - 1));
        // The next fix resets position and velocity, which the wrong attitude had moved.
        let r = f.update_gps(3.0 + timeout + 0.1, &[0.0; 3]).unwrap();
        assert_eq!(r.outcome, UpdateOutcome::Reset);
        assert_eq!(
            f.last_reset().map(|r| r.0),
            Some(ResetKind::FollowingAttitude)
        );
    }
    // A timeout of 0 never resets.
    let config = AttitudeConfig {
        compass_reset_timeout: 0.0,
        ..AttitudeConfig::paper()
    };
    let mut f = CoupledFilter::new(config, PositionConfig::paper()).unwrap();
    f.propagate_gyro(0.0, &[0.0; 3]).unwrap();
    f.update_inclinometers(0.0, 0.0, 0.0).unwrap();
    f.update_compass(0.0, 0.0).unwrap();
    for k in 1..100 {
        let r = f.update_compass(f64::from(k) * 0.1, 1.0).unwrap();
        assert_eq!(r.outcome, UpdateOutcome::RejectedByGate);
    }
}

#[test]
fn with_noisy_sensors_the_noise_cross_blocks_are_van_loans_too() {
    // σr = 0.05 rad/s/√Hz and σba = 0.05 m/s³/√Hz make the gyro noise through the lever
    // (θv, θp) and the bias random walk's cross terms (vb_a, pb_a) a visible part of the step.
    let (ac, pc) = noisy();
    let mut f = running_with(CoupledFilter::new(ac, pc).unwrap(), 3.0);
    let p0 = *f.covariance();
    let (a0, n0) = (*f.attitude().unwrap(), *f.position().unwrap());
    f.propagate_gyro(3.01, &GYRO).unwrap();
    let r = *f.attitude().unwrap().q.to_rotation_matrix().matrix();
    let omega = Vector3::from(GYRO) - a0.bias;
    let force_b = Vector3::from(force()) - n0.accel_bias;
    let (phi, qd) = van_loan_with(&ac, &pc, &omega, &force_b, &r, 0.01);
    let (got, want) = (*f.covariance() - p0, phi * p0 * phi.transpose() + qd - p0);
    for (i, j) in [(0, 3), (0, 6), (3, 12), (6, 12)] {
        let g = got.fixed_view::<3, 3>(i, j).into_owned();
        let w = want.fixed_view::<3, 3>(i, j).into_owned();
        let q = qd.fixed_view::<3, 3>(i, j).norm();
        let rel = (g - w).norm() / w.norm();
        eprintln!(
            "block ({i}, {j}): {rel:.3e}, Q_d share {:.3e}",
            q / w.norm()
        );
        assert!(rel < 0.25 * q / w.norm(), "block ({i}, {j}): {rel:.3e}");
    }
}

#[test]
fn an_announced_gyro_sample_is_interpolated_towards() {
    // Batch runs announce the next gyro sample: an update between two samples meets the
    // attitude integrated at the linearly interpolated rate, not the held one.
    let mut f = running(3.0);
    let a0 = *f.attitude().unwrap();
    let next = [GYRO[0] + 0.4, GYRO[1], GYRO[2]];
    f.set_next_gyro(3.01, &next);
    f.advance_to(3.005);
    let turned = helistate_core::rotation::attitude_error(&f.attitude().unwrap().q, &a0.q);
    // Mean of the rate over the first half: the start plus a quarter of the change.
    let want = (Vector3::from(GYRO) - a0.bias + Vector3::new(0.1, 0.0, 0.0)) * 0.005;
    // To 1e-6, the rotation's second order over 5 ms; the held rate is 5e-4 off.
    assert!((turned - want).norm() < 1e-6, "{turned} vs {want}");
}

#[test]
fn at_gimbal_lock_the_attitude_sensors_are_singular() {
    let mut f = filter();
    let lock = std::f64::consts::FRAC_PI_2;
    f.propagate_gyro(0.0, &[0.0; 3]).unwrap();
    f.update_inclinometers(0.0, 0.0, lock).unwrap();
    f.update_compass(0.0, 0.0).unwrap();
    let r = f.update_compass(0.01, 0.0).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Singular);
    // Skipped: the reading that started the filter, and this one.
    assert_eq!(f.compass_counters.skipped, 2);
    // Just off it, the update runs.
    let mut g = filter();
    g.propagate_gyro(0.0, &[0.0; 3]).unwrap();
    g.update_inclinometers(0.0, 0.0, lock - 0.01).unwrap();
    g.update_compass(0.0, 0.0).unwrap();
    assert_eq!(
        g.update_compass(0.01, 0.0).unwrap().outcome,
        UpdateOutcome::Accepted
    );
}
