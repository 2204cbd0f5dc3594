//! Accelerometer noise model and the discretisation of the position/velocity error state.
//!
//! Model (DESIGN §2): `f_m = R(q)ᵀ(a − g) + b_a + n_a`, `ḃ_a = n_ba`, white `n_a`, `n_ba` of
//! densities `σ_a` [m/s²/√Hz] and `σ_ba` [m/s³/√Hz]. With `â = R(q̂)(f_m − b̂_a) + g` the error
//! state (true minus estimate) obeys, per the seed's eqs. 1–3,
//! `δṙ = δu`, `δu̇ = −R̂ n_a (− R̂ δb_a) (+ δc)`, `δḃ_a = n_ba`, where the optional `δc` is the
//! NED acceleration error caused by the attitude error, `δc ≈ −R̂[f×]δθ`, modelled as a
//! first-order Gauss–Markov process `δċ = −δc/τ + w_c` whose stationary covariance is the
//! attitude filter's `G P_θ Gᵀ` (so `w_c` has density `2 G P_θ Gᵀ / τ`).

use nalgebra::{Matrix3, SMatrix};

/// Where the optional blocks sit in the error state `[δr, δu, (δb_a), (δc)]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Offset of the accelerometer-bias block.
    pub bias: Option<usize>,
    /// Offset of the attitude-coupling block.
    pub coupling: Option<usize>,
}

impl Layout {
    /// Layout with the bias block first, then the coupling block.
    pub const fn new(bias: bool, coupling: bool) -> Self {
        let b = if bias { Some(6) } else { None };
        let c = if coupling {
            Some(if bias { 9 } else { 6 })
        } else {
            None
        };
        Self {
            bias: b,
            coupling: c,
        }
    }

    /// Number of error states.
    pub const fn states(&self) -> usize {
        6 + 3 * (self.bias.is_some() as usize) + 3 * (self.coupling.is_some() as usize)
    }
}

/// Noise densities driving the error state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driving {
    /// NED acceleration white-noise density `σ_a² I` [m²/s⁴/Hz].
    pub accel_psd: Matrix3<f64>,
    /// Bias random-walk density `σ_ba²`.
    pub bias_psd: f64,
    /// Attitude coupling: correlation time τ [s] and stationary covariance `G P_θ Gᵀ`.
    pub coupling: Option<(f64, Matrix3<f64>)>,
}

fn add_block<const N: usize>(m: &mut SMatrix<f64, N, N>, i: usize, j: usize, b: &Matrix3<f64>) {
    let cur = m.fixed_view::<3, 3>(i, j).into_owned();
    m.fixed_view_mut::<3, 3>(i, j).copy_from(&(cur + b));
    if i != j {
        let cur_t = m.fixed_view::<3, 3>(j, i).into_owned();
        m.fixed_view_mut::<3, 3>(j, i)
            .copy_from(&(cur_t + b.transpose()));
    }
}

/// Adds the noise of a block `x` driven by white noise of density `w`, which enters the
/// velocity through `u̇ = M x`: the integrated / doubly integrated random walk of Van Loan
/// (1978) to leading order in Δt.
fn add_driven_block<const N: usize>(
    q: &mut SMatrix<f64, N, N>,
    off: usize,
    m: &Matrix3<f64>,
    w: &Matrix3<f64>,
    dt: f64,
) {
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    let mw = m * w;
    add_block(q, 0, 0, &(mw * m.transpose() * (dt3 * dt2 / 20.0)));
    add_block(q, 0, 3, &(mw * m.transpose() * (dt2 * dt2 / 8.0)));
    add_block(q, 3, 3, &(mw * m.transpose() * (dt3 / 3.0)));
    add_block(q, 0, off, &(mw * (dt3 / 6.0)));
    add_block(q, 3, off, &(mw * (dt2 / 2.0)));
    add_block(q, off, off, &(w * dt));
}

/// Φ and Q_d of the error state over `dt` with the body→NED rotation `r` held over the step.
///
/// `Φ`: `[[I, IΔt, −RΔt²/2, φ_rc I], [0, I, −RΔt, φ_uc I], [0, 0, I, 0], [0, 0, 0, e^{−Δt/τ} I]]`
/// with `φ_uc = τ(1 − e^{−Δt/τ})`, `φ_rc = τ(Δt − φ_uc)` (exact).
/// `Q_d` from `S = σ_a² I`: `[[Δt³/3, Δt²/2], [Δt²/2, Δt]] ⊗ S` (seed eqs. 4–5, exact); from
/// the bias random walk: `σ_ba² [[Δt⁵/20 I, Δt⁴/8 I, −Δt³/6 R], [·, Δt³/3 I, −Δt²/2 R],
/// [·, ·, Δt I]]` (exact); from the coupling, the same form with `M = I` and density
/// `2 G P_θ Gᵀ/τ`, exact to a relative O(Δt/τ).
pub fn error_transition<const N: usize>(
    layout: &Layout,
    driving: &Driving,
    r: &Matrix3<f64>,
    dt: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    let i3 = Matrix3::identity();
    let dt2 = dt * dt;
    let dt3 = dt2 * dt;
    let mut phi = SMatrix::<f64, N, N>::identity();
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&(i3 * dt));
    let s = &driving.accel_psd;
    let mut q = SMatrix::<f64, N, N>::zeros();
    q.fixed_view_mut::<3, 3>(0, 0).copy_from(&(s * (dt3 / 3.0)));
    q.fixed_view_mut::<3, 3>(0, 3).copy_from(&(s * (dt2 / 2.0)));
    q.fixed_view_mut::<3, 3>(3, 0).copy_from(&(s * (dt2 / 2.0)));
    q.fixed_view_mut::<3, 3>(3, 3).copy_from(&(s * dt));
    if let Some(b) = layout.bias {
        phi.fixed_view_mut::<3, 3>(0, b)
            .copy_from(&(-r * (dt2 / 2.0)));
        phi.fixed_view_mut::<3, 3>(3, b).copy_from(&(-r * dt));
        add_driven_block(&mut q, b, &(-r), &(i3 * driving.bias_psd), dt);
    }
    if let (Some(c), Some((tau, sigma))) = (layout.coupling, driving.coupling) {
        let x = dt / tau;
        let decay = libm::exp(-x);
        let phi_uc = -tau * libm::expm1(-x);
        // τ(Δt − φ_uc) cancels for small Δt/τ; its series is Δt²/2 (1 − x/3 + x²/12).
        let phi_rc = if x < 1e-3 {
            0.5 * dt2 * (1.0 - x / 3.0 + x * x / 12.0)
        } else {
            tau * (dt - phi_uc)
        };
        phi.fixed_view_mut::<3, 3>(0, c).copy_from(&(i3 * phi_rc));
        phi.fixed_view_mut::<3, 3>(3, c).copy_from(&(i3 * phi_uc));
        phi.fixed_view_mut::<3, 3>(c, c).copy_from(&(i3 * decay));
        add_driven_block(&mut q, c, &i3, &(sigma * (2.0 / tau)), dt);
    }
    (phi, q)
}
