//! The closed-form Φ and Q_d of the attitude error state against a numerical Van Loan
//! discretisation (Van Loan 1978, "Computing integrals involving the matrix exponential"),
//! using nalgebra's Padé matrix exponential as the oracle.

use helistate_core::gyro::{GyroNoise, error_transition};
use helistate_core::rotation::skew;
use nalgebra::{Matrix6, SMatrix, Vector3};

type M12 = SMatrix<f64, 12, 12>;

/// Φ and Q_d from `exp([[−F, G Qc Gᵀ], [0, Fᵀ]] Δt) = [[·, Φ⁻¹ Q_d], [0, Φᵀ]]`.
fn van_loan(noise: &GyroNoise, omega: &Vector3<f64>, dt: f64) -> (Matrix6<f64>, Matrix6<f64>) {
    let mut f = Matrix6::zeros();
    f.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(omega)));
    f.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-nalgebra::Matrix3::identity()));
    let mut gqg = Matrix6::zeros();
    for i in 0..3 {
        gqg[(i, i)] = noise.rate_noise_density.powi(2);
        gqg[(i + 3, i + 3)] = noise.rate_random_walk_density.powi(2);
    }
    let mut m = M12::zeros();
    m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(-f * dt));
    m.fixed_view_mut::<6, 6>(0, 6).copy_from(&(gqg * dt));
    m.fixed_view_mut::<6, 6>(6, 6)
        .copy_from(&(f.transpose() * dt));
    let e = m.exp();
    let phi = e.fixed_view::<6, 6>(6, 6).transpose();
    let qd = phi * e.fixed_view::<6, 6>(0, 6);
    (phi, qd)
}

fn relative(a: &Matrix6<f64>, b: &Matrix6<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn closed_form_matches_van_loan_from_tiny_to_large_rotation_per_step() {
    let noise = GyroNoise::new(1.5e-3, 4e-4).unwrap();
    let dir = Vector3::new(0.3, -0.8, 0.52).normalize();
    // |ω|Δt from 1e-9 (series branch) through the branch switch to 3 rad per step.
    for &(w, dt) in &[
        (1e-7, 0.01),
        (1e-3, 0.01),
        (0.3, 0.01),
        (45.0, 0.01),
        (49.0, 0.01),
        (51.0, 0.01),
        (3.0, 0.5),
        (6.0, 0.5),
        (2.0, 0.001),
    ] {
        let omega = dir * w;
        let (phi, qd) = error_transition(&noise, &omega, dt);
        let (phi_vl, qd_vl) = van_loan(&noise, &omega, dt);
        assert!(
            relative(&phi, &phi_vl) < 1e-11,
            "Φ at |ω|Δt={}: {}",
            w * dt,
            relative(&phi, &phi_vl)
        );
        assert!(
            relative(&qd, &qd_vl) < 1e-8,
            "Q_d at |ω|Δt={}: {}",
            w * dt,
            relative(&qd, &qd_vl)
        );
        // Q_d is a covariance: symmetric positive definite.
        assert!((qd - qd.transpose()).norm() <= 1e-15 * qd.norm());
        assert!(qd.cholesky().is_some());
    }
}

#[test]
fn zero_rate_reduces_to_integrated_random_walk() {
    let noise = GyroNoise::new(2e-3, 5e-4).unwrap();
    let dt = 0.02_f64;
    let (phi, qd) = error_transition(&noise, &Vector3::zeros(), dt);
    let sr2 = noise.rate_noise_density.powi(2);
    let sw2 = noise.rate_random_walk_density.powi(2);
    for i in 0..3 {
        assert_eq!(phi[(i, i)], 1.0);
        assert!((phi[(i, i + 3)] + dt).abs() < 1e-18);
        assert!((qd[(i, i)] - (sr2 * dt + sw2 * dt.powi(3) / 3.0)).abs() < 1e-20);
        assert!((qd[(i, i + 3)] + sw2 * dt * dt / 2.0).abs() < 1e-20);
        assert!((qd[(i + 3, i + 3)] - sw2 * dt).abs() < 1e-20);
    }
}
