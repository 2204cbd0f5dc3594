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
    let mut f = filter();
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
}

#[test]
fn an_imu_gap_restarts_the_attitude_from_the_readings_and_the_position_from_the_next_fix() {
    let mut f = running(3.0);
    let bias_var = f.covariance()[(9, 9)];
    f.restart_after_gap_gyro(4.0, &GYRO).unwrap();
    f.restart_after_gap_accel(4.0, &force()).unwrap();
    let pi2 = std::f64::consts::PI.powi(2);
    assert!((f.covariance()[(0, 0)] - pi2).abs() < 1e-12);
    assert_eq!(f.covariance().fixed_view::<3, 12>(0, 3).norm(), 0.0);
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
    let (ac, pc) = (AttitudeConfig::paper(), PositionConfig::paper());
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
