//! Φ and Q_d of the position filter's optional blocks — the accelerometer-bias random walk and
//! the attitude-coupling Gauss–Markov process — against a numerical Van Loan discretisation
//! (Van Loan 1978, "Computing integrals involving the matrix exponential") of the continuous
//! model stated in `helistate_core::accel`, with nalgebra's Padé exponential as the oracle.
//!
//! Bounds, with what was measured when they were set: Φ is exact in both layouts (measured
//! ≤ 1e-16 relative; bound 1e-12, round-off). Q_d with the bias block is exact (measured
//! ≤ 3.2e-16; bound 1e-14, round-off). Q_d of the coupling block keeps the leading order in
//! Δt/τ only, so the relative error of its terms is O(Δt/τ): measured 1.00·Δt/τ at
//! Δt/τ = 1e-4 … 1e-1 (1e-3 at the paper's 10 ms IMU step and τ = 10 s), bounded by
//! 2·Δt/τ, and it must shrink in proportion to Δt/τ.

use helistate_core::accel::{Driving, Layout, error_transition};
use nalgebra::{Matrix3, SMatrix};

/// `(Φ, Q_d)` from `exp([[−F, G Qc Gᵀ], [0, Fᵀ]] Δt) = [[·, Φ⁻¹ Q_d], [0, Φᵀ]]`.
fn van_loan(f: &M9, gqg: &M9, dt: f64) -> (M9, M9) {
    let mut m = SMatrix::<f64, 18, 18>::zeros();
    m.fixed_view_mut::<9, 9>(0, 0).copy_from(&(-f * dt));
    m.fixed_view_mut::<9, 9>(0, 9).copy_from(&(gqg * dt));
    m.fixed_view_mut::<9, 9>(9, 9)
        .copy_from(&(f.transpose() * dt));
    let e = m.exp();
    let phi = e.fixed_view::<9, 9>(9, 9).transpose();
    let qd = phi * e.fixed_view::<9, 9>(0, 9);
    (phi, qd)
}

type M9 = SMatrix<f64, 9, 9>;

fn relative(a: &M9, b: &M9) -> f64 {
    (a - b).norm() / b.norm()
}

/// A proper rotation (body → NED) away from any axis, so every block of R is populated.
fn rotation() -> Matrix3<f64> {
    Matrix3::new(0.36, 0.48, -0.8, -0.8, 0.6, 0.0, 0.48, 0.64, 0.6)
}

/// A stationary coupling covariance `G P_θ Gᵀ` with correlations.
fn coupling_covariance() -> Matrix3<f64> {
    Matrix3::new(2e-4, 1e-5, 0.0, 1e-5, 3e-4, -2e-5, 0.0, -2e-5, 1e-6)
}

fn set(m: &mut M9, i: usize, j: usize, b: &Matrix3<f64>) {
    m.fixed_view_mut::<3, 3>(i, j).copy_from(b);
}

#[test]
fn bias_block_equals_van_loan() {
    let r = rotation();
    let (sa, sba) = (0.05_f64, 3e-3_f64);
    let driving = Driving {
        accel_psd: Matrix3::identity() * (sa * sa),
        bias_psd: sba * sba,
        coupling: None,
    };
    // δṙ = δu, δu̇ = −R δb_a − R n_a, δḃ_a = n_ba.
    let mut f = M9::zeros();
    set(&mut f, 0, 3, &Matrix3::identity());
    set(&mut f, 3, 6, &(-r));
    let mut gqg = M9::zeros();
    set(&mut gqg, 3, 3, &(r * driving.accel_psd * r.transpose()));
    set(&mut gqg, 6, 6, &(Matrix3::identity() * driving.bias_psd));
    for &dt in &[1e-3, 0.01, 0.2, 1.0] {
        let (phi, qd) = error_transition::<9, f64>(&Layout::new(true, false), &driving, &r, dt);
        let (phi_vl, qd_vl) = van_loan(&f, &gqg, dt);
        let (ep, eq) = (relative(&phi, &phi_vl), relative(&qd, &qd_vl));
        eprintln!("bias block, Δt {dt}: Φ {ep:.1e}, Q_d {eq:.1e}");
        assert!(ep < 1e-12, "Φ at Δt {dt}: {ep}");
        assert!(eq < 1e-14, "Q_d at Δt {dt}: {eq}");
    }
}

#[test]
fn coupling_block_equals_van_loan_to_first_order_in_dt_over_tau() {
    let r = rotation();
    // No accelerometer noise: the error measured is that of the coupling terms alone.
    let sa = 0.0_f64;
    let tau = 10.0;
    let sigma = coupling_covariance();
    let driving = Driving {
        accel_psd: Matrix3::identity() * (sa * sa),
        bias_psd: 0.0,
        coupling: Some((tau, sigma)),
    };
    // δṙ = δu, δu̇ = δc − R n_a, δċ = −δc/τ + w_c with density 2Σ/τ (stationary cov Σ).
    let mut f = M9::zeros();
    set(&mut f, 0, 3, &Matrix3::identity());
    set(&mut f, 3, 6, &Matrix3::identity());
    set(&mut f, 6, 6, &(-Matrix3::identity() / tau));
    let mut gqg = M9::zeros();
    set(&mut gqg, 3, 3, &(r * driving.accel_psd * r.transpose()));
    set(&mut gqg, 6, 6, &(sigma * (2.0 / tau)));
    let mut previous: Option<(f64, f64)> = None;
    for &dt in &[1e-3, 0.01, 0.1, 1.0] {
        let (phi, qd) = error_transition::<9, f64>(&Layout::new(false, true), &driving, &r, dt);
        let (phi_vl, qd_vl) = van_loan(&f, &gqg, dt);
        let (ep, eq) = (relative(&phi, &phi_vl), relative(&qd, &qd_vl));
        let x = dt / tau;
        eprintln!(
            "coupling block, Δt/τ {x:.0e}: Φ {ep:.1e}, Q_d {eq:.2e} = {:.4}·Δt/τ",
            eq / x
        );
        assert!(ep < 1e-12, "Φ at Δt {dt}: {ep}");
        assert!(eq < 2.0 * x, "Q_d at Δt/τ {x}: {eq}");
        // First order: ten times shorter steps, ten times smaller error (within 20 %).
        if let Some((x0, e0)) = previous {
            let order = (e0 / eq).log10() / (x0 / x).log10();
            assert!((order - 1.0).abs() < 0.2, "order {order}");
        }
        previous = Some((x, eq));
    }
}
