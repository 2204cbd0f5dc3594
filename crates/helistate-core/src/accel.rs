//! Accelerometer noise model and the discretisation of the position/velocity error state.
//!
//! Model (docs/DESIGN.md §3): `f_m = R(q)ᵀ(a − g) + b_a + n_a`, `ḃ_a = n_ba`, white `n_a`, `n_ba` of
//! densities `σ_a` [m/s²/√Hz] and `σ_ba` [m/s³/√Hz]. With `â = R(q̂)(f_m − b̂_a) + g` the error
//! state (true minus estimate) obeys, per the paper's eqs. 1–3,
//! `δṙ = δu`, `δu̇ = −R̂ n_a (− R̂ δb_a) (+ δc)`, `δḃ_a = n_ba`, where the optional `δc` is the
//! NED acceleration error caused by the attitude error, `δc ≈ −R̂[f×]δθ`, modelled as a
//! first-order Gauss–Markov process `δċ = −δc/τ + w_c` whose stationary covariance is the
//! attitude filter's `G P_θ Gᵀ` (so `w_c` has density `2 G P_θ Gᵀ / τ`).

use crate::block::{get3, set3};
use crate::scalar::{Real, exp, expm1, lit};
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

    /// Offset of the bias block, read by the filter's steps: always `None` in a build without
    /// the `accel-bias` feature (where no configuration can ask for it), so that the compiler
    /// drops every bias path.
    #[inline(always)]
    pub const fn bias(&self) -> Option<usize> {
        if cfg!(feature = "accel-bias") {
            self.bias
        } else {
            None
        }
    }

    /// Number of error states.
    pub const fn states(&self) -> usize {
        6 + 3 * (self.bias.is_some() as usize) + 3 * (self.coupling.is_some() as usize)
    }
}

/// Noise densities driving the error state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driving<T: Real = f64> {
    /// NED acceleration white-noise density `σ_a² I` [m²/s⁴/Hz].
    pub accel_psd: Matrix3<T>,
    /// Bias random-walk density `σ_ba²`.
    pub bias_psd: T,
    /// Attitude coupling: correlation time τ [s] and stationary covariance `G P_θ Gᵀ`.
    pub coupling: Option<(T, Matrix3<T>)>,
}

fn add_block<const N: usize, T: Real>(
    m: &mut SMatrix<T, N, N>,
    i: usize,
    j: usize,
    b: &Matrix3<T>,
) {
    set3(m, i, j, &(get3(m, i, j) + b));
    if i != j {
        set3(m, j, i, &(get3(m, j, i) + b.transpose()));
    }
}

/// Adds the noise of a block `x` driven by white noise of density `w`, which enters the
/// velocity through `u̇ = M x`: the integrated / doubly integrated random walk of Van Loan
/// (1978) to leading order in Δt.
fn add_driven_block<const N: usize, T: Real>(
    q: &mut SMatrix<T, N, N>,
    off: usize,
    m: &Matrix3<T>,
    w: &Matrix3<T>,
    dt: T,
) {
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    let mw = m * w;
    add_block(
        q,
        0,
        0,
        &(mw * m.transpose() * (dt3 * dt2 / lit::<T>(20.0))),
    );
    add_block(q, 0, 3, &(mw * m.transpose() * (dt2 * dt2 / lit::<T>(8.0))));
    add_block(q, 3, 3, &(mw * m.transpose() * (dt3 / lit::<T>(3.0))));
    add_block(q, 0, off, &(mw * (dt3 / lit::<T>(6.0))));
    add_block(q, 3, off, &(mw * (dt2 / lit::<T>(2.0))));
    add_block(q, off, off, &(w * dt));
}

/// Steps within this relative difference share their transition factors: time-stamp
/// differences jitter by ~1e-11 relative (600 s of 200 Hz samples), and the factors change by
/// ~1e-8 Δt/τ relative, far below anything the filter resolves.
pub const SAME_STEP: f64 = 1e-8;

/// The Gauss–Markov transition terms of the coupling block over `dt`:
/// `decay = e^{−Δt/τ}`, `φ_uc = τ(1 − e^{−Δt/τ})`, `φ_rc = τ(Δt − φ_uc)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingFactors<T: Real = f64> {
    /// Step [s].
    pub dt: T,
    /// Correlation time [s].
    pub tau: T,
    /// `e^{−Δt/τ}`.
    pub decay: T,
    /// Velocity response to the coupling state.
    pub phi_uc: T,
    /// Position response to the coupling state.
    pub phi_rc: T,
}

impl<T: Real> CouplingFactors<T> {
    /// Factors for step `dt` and correlation time `tau`.
    pub fn new(dt: T, tau: T) -> Self {
        let x = dt / tau;
        let phi_uc = -tau * expm1(-x);
        // τ(Δt − φ_uc) cancels for small Δt/τ; its series is Δt²/2 (1 − x/3 + x²/12).
        let phi_rc = if x < lit::<T>(1e-3) {
            lit::<T>(0.5) * dt * dt * (T::one() - x / lit::<T>(3.0) + x * x / lit::<T>(12.0))
        } else {
            tau * (dt - phi_uc)
        };
        Self {
            dt,
            tau,
            decay: exp(-x),
            phi_uc,
            phi_rc,
        }
    }
}

/// Φ and Q_d of the error state over `dt` with the body→NED rotation `r` held over the step.
///
/// `Φ`: `[[I, IΔt, −RΔt²/2, φ_rc I], [0, I, −RΔt, φ_uc I], [0, 0, I, 0], [0, 0, 0, e^{−Δt/τ} I]]`
/// with `φ_uc = τ(1 − e^{−Δt/τ})`, `φ_rc = τ(Δt − φ_uc)` (exact).
/// `Q_d` from `S = σ_a² I`: `[[Δt³/3, Δt²/2], [Δt²/2, Δt]] ⊗ S` (paper eqs. 4–5, exact); from
/// the bias random walk: `σ_ba² [[Δt⁵/20 I, Δt⁴/8 I, −Δt³/6 R], [·, Δt³/3 I, −Δt²/2 R],
/// [·, ·, Δt I]]` (exact); from the coupling, the same form with `M = I` and density
/// `2 G P_θ Gᵀ/τ`, exact to a relative O(Δt/τ).
pub fn error_transition<const N: usize, T: Real>(
    layout: &Layout,
    driving: &Driving<T>,
    r: &Matrix3<T>,
    dt: T,
) -> (SMatrix<T, N, N>, SMatrix<T, N, N>) {
    let i3 = Matrix3::identity();
    let dt2 = dt * dt;
    let dt3 = dt2 * dt;
    let mut phi = SMatrix::<T, N, N>::identity();
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&(i3 * dt));
    let s = &driving.accel_psd;
    let mut q = SMatrix::<T, N, N>::zeros();
    q.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(s * (dt3 / lit::<T>(3.0))));
    q.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(s * (dt2 / lit::<T>(2.0))));
    q.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(s * (dt2 / lit::<T>(2.0))));
    q.fixed_view_mut::<3, 3>(3, 3).copy_from(&(s * dt));
    if let Some(b) = layout.bias() {
        set3(&mut phi, 0, b, &(-r * (dt2 / lit::<T>(2.0))));
        set3(&mut phi, 3, b, &(-r * dt));
        add_driven_block(&mut q, b, &(-r), &(i3 * driving.bias_psd), dt);
    }
    if let (Some(c), Some((tau, sigma))) = (layout.coupling, driving.coupling) {
        let f = CouplingFactors::new(dt, tau);
        let (phi_rc, phi_uc, decay) = (f.phi_rc, f.phi_uc, f.decay);
        set3(&mut phi, 0, c, &(i3 * phi_rc));
        set3(&mut phi, 3, c, &(i3 * phi_uc));
        set3(&mut phi, c, c, &(i3 * decay));
        add_driven_block(&mut q, c, &i3, &(sigma * (lit::<T>(2.0) / tau)), dt);
    }
    (phi, q)
}

/// `P ← Φ P Φᵀ + Q_d` for the accelerometer-bias layout `[δr, δu, δb_a]` (`N` = 9) by 3×3
/// blocks: the same result as the dense product with [`error_transition`] in 8 block products
/// instead of two 9×9 ones. With `Φ = [[I, ΔtI, A], [0, I, B], [0, 0, I]]` (`A = −R̂Δt²/2`,
/// `B = −R̂Δt`), `M = ΦP` has `M₀ⱼ = P₀ⱼ + ΔtP₁ⱼ + AP₂ⱼ`, `M₁ⱼ = P₁ⱼ + BP₂ⱼ`, `M₂ⱼ = P₂ⱼ`, and
/// the upper blocks of `MΦᵀ` are `N₀₀ = M₀₀ + ΔtM₀₁ + M₀₂Aᵀ`, `N₀₁ = M₀₁ + M₀₂Bᵀ`, `N₀₂ = M₀₂`,
/// `N₁₁ = M₁₁ + M₁₂Bᵀ`, `N₁₂ = M₁₂`, `N₂₂ = P₂₂`. `Q_d` is [`error_transition`]'s.
pub fn propagate_bias_blocks<const N: usize, T: Real>(
    layout: &Layout,
    driving: &Driving<T>,
    p: &mut SMatrix<T, N, N>,
    r: &Matrix3<T>,
    dt: T,
) {
    debug_assert!(N == 9 && layout.bias == Some(6) && layout.coupling.is_none());
    let (phi, q) = error_transition::<N, T>(layout, driving, r, dt);
    let blk = |m: &SMatrix<T, N, N>, i: usize, j: usize| get3(m, 3 * i, 3 * j);
    let (a, b) = (blk(&phi, 0, 2), blk(&phi, 1, 2));
    let (p01, p02, p11, p12, p22) = (
        blk(p, 0, 1),
        blk(p, 0, 2),
        blk(p, 1, 1),
        blk(p, 1, 2),
        blk(p, 2, 2),
    );
    let p00 = blk(p, 0, 0);
    let m00 = p00 + p01 * dt + a * p02.transpose();
    let m01 = p01 + p11 * dt + a * p12.transpose();
    let m02 = p02 + p12 * dt + a * p22;
    let m11 = p11 + b * p12.transpose();
    let m12 = p12 + b * p22;
    let (a_t, b_t) = (a.transpose(), b.transpose());
    let n00 = m00 + m01 * dt + m02 * a_t + blk(&q, 0, 0);
    let n01 = m01 + m02 * b_t + blk(&q, 0, 1);
    let n02 = m02 + blk(&q, 0, 2);
    let n11 = m11 + m12 * b_t + blk(&q, 1, 1);
    let n12 = m12 + blk(&q, 1, 2);
    let n22 = p22 + blk(&q, 2, 2);
    let half = lit::<T>(0.5);
    let mut put = |i: usize, j: usize, x: Matrix3<T>| {
        if i == j {
            set3(p, 3 * i, 3 * i, &((x + x.transpose()) * half));
        } else {
            set3(p, 3 * i, 3 * j, &x);
            set3(p, 3 * j, 3 * i, &x.transpose());
        }
    };
    put(0, 0, n00);
    put(0, 1, n01);
    put(0, 2, n02);
    put(1, 1, n11);
    put(1, 2, n12);
    put(2, 2, n22);
}

/// `P ← Φ P Φᵀ + Q_d` for layouts without the bias block, where `Φ = Φ_m ⊗ I₃` and
/// `Q_d = A ⊗ σ_a² I + B ⊗ W` (`m` = 2 or 3 blocks): the same result as the dense product
/// with [`error_transition`], in about a third of the operations (this runs at the IMU rate).
pub fn propagate_kronecker<const N: usize, T: Real>(
    layout: &Layout,
    driving: &Driving<T>,
    p: &mut SMatrix<T, N, N>,
    dt: T,
    cache: &mut Option<CouplingFactors<T>>,
) {
    debug_assert!(layout.bias.is_none());
    let m = N / 3;
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    // Φ_m and the scalar noise patterns A (accelerometer) and B (coupling process).
    let mut phi = [[T::zero(); 3]; 3];
    let mut a = [[T::zero(); 3]; 3];
    let mut b = [[T::zero(); 3]; 3];
    phi[0][0] = T::one();
    phi[0][1] = dt;
    phi[1][1] = T::one();
    // A and B are symmetric; only their upper triangles are read below.
    a[0][0] = dt3 / lit::<T>(3.0);
    a[0][1] = dt2 / lit::<T>(2.0);
    a[1][1] = dt;
    let mut w = Matrix3::zeros();
    if let (Some(_), Some((tau, sigma))) = (layout.coupling, driving.coupling) {
        let f = match cache {
            // IMU steps repeat up to the rounding of the time stamps' differences.
            Some(f) if (f.dt - dt).abs() <= lit::<T>(SAME_STEP) * dt && f.tau == tau => *f,
            _ => CouplingFactors::new(dt, tau),
        };
        *cache = Some(f);
        phi[0][2] = f.phi_rc;
        phi[1][2] = f.phi_uc;
        phi[2][2] = f.decay;
        b = [
            [
                dt3 * dt2 / lit::<T>(20.0),
                dt2 * dt2 / lit::<T>(8.0),
                dt3 / lit::<T>(6.0),
            ],
            [T::zero(), dt3 / lit::<T>(3.0), dt2 / lit::<T>(2.0)],
            [T::zero(), T::zero(), dt],
        ];
        // Exactly symmetric, so that the diagonal blocks below stay so.
        w = (sigma + sigma.transpose()) * (T::one() / tau);
    }
    // The acceleration noise density as a matrix: `σ_a² I`, or anisotropic when an axis clips.
    let s_a = driving.accel_psd;
    // With Φ_m = [[1, Δt, φ_rc], [0, 1, φ_uc], [0, 0, d]] and P = [[A, B, C], [·, D, E],
    // [·, ·, F]] in 3×3 blocks, Φ P Φᵀ by blocks (the diagonal ones exactly symmetric):
    // A' = A + Δt(B + Bᵀ) + φ_rc(C + Cᵀ) + Δt²D + Δtφ_rc(E + Eᵀ) + φ_rc²F,
    // B' = B + ΔtD + φ_rc Eᵀ + φ_uc(C + ΔtE + φ_rc F), C' = d(C + ΔtE + φ_rc F),
    // D' = D + φ_uc(E + Eᵀ) + φ_uc²F, E' = d(E + φ_uc F), F' = d²F.
    let blk = |p: &SMatrix<T, N, N>, i: usize, j: usize| -> Matrix3<T> {
        p.fixed_view::<3, 3>(3 * i, 3 * j).into_owned()
    };
    let (a0, b0, d0) = (blk(p, 0, 0), blk(p, 0, 1), blk(p, 1, 1));
    let (mut a1, mut b1, mut d1) = (a0 + (b0 + b0.transpose()) * dt + d0 * dt2, b0 + d0 * dt, d0);
    if m == 3 {
        let (x, y, z) = (phi[0][2], phi[1][2], phi[2][2]);
        let (c0, e0, f0) = (blk(p, 0, 2), blk(p, 1, 2), blk(p, 2, 2));
        let e_sym = e0 + e0.transpose();
        let rc = c0 + e0 * dt + f0 * x;
        let uc = e0 + f0 * y;
        a1 += (c0 + c0.transpose()) * x + e_sym * (dt * x) + f0 * (x * x);
        b1 += e0.transpose() * x + rc * y;
        d1 += e_sym * y + f0 * (y * y);
        let c1 = rc * z + w * b[0][2];
        let e1 = uc * z + w * b[1][2];
        let f1 = f0 * (z * z) + w * b[2][2];
        p.fixed_view_mut::<3, 3>(0, 6).copy_from(&c1);
        p.fixed_view_mut::<3, 3>(6, 0).copy_from(&c1.transpose());
        p.fixed_view_mut::<3, 3>(3, 6).copy_from(&e1);
        p.fixed_view_mut::<3, 3>(6, 3).copy_from(&e1.transpose());
        p.fixed_view_mut::<3, 3>(6, 6).copy_from(&f1);
    }
    a1 += s_a * a[0][0] + w * b[0][0];
    b1 += s_a * a[0][1] + w * b[0][1];
    d1 += s_a * a[1][1] + w * b[1][1];
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(&a1);
    p.fixed_view_mut::<3, 3>(0, 3).copy_from(&b1);
    p.fixed_view_mut::<3, 3>(3, 0).copy_from(&b1.transpose());
    p.fixed_view_mut::<3, 3>(3, 3).copy_from(&d1);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        // Deterministic pseudo-random SPD matrix (LCG), no dev-dependency needed.
        let mut x = seed;
        let a = SMatrix::<f64, N, N>::from_fn(|_, _| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        a * a.transpose() + SMatrix::<f64, N, N>::identity() * 0.1
    }

    fn check<const N: usize>(layout: Layout, driving: Driving) {
        let r = Matrix3::new(0.36, 0.48, -0.8, -0.8, 0.6, 0.0, 0.48, 0.64, 0.6);
        for &dt in &[0.004, 0.01, 0.2] {
            let p0 = spd::<N>(7);
            let (phi, q) = error_transition::<N, f64>(&layout, &driving, &r, dt);
            let dense = phi * p0 * phi.transpose() + q;
            let mut fast = p0;
            propagate_kronecker(&layout, &driving, &mut fast, dt, &mut None);
            assert!((fast - dense).norm() < 1e-13 * dense.norm(), "dt {dt}");
        }
    }

    #[test]
    fn cached_coupling_factors_follow_a_change_of_step() {
        // The factors are cached for repeated IMU steps; a different Δt (an extrapolation to
        // an aiding sample, an irregular IMU) or τ must not reuse them.
        let w = Matrix3::new(2e-4, 1e-5, 0.0, 1e-5, 3e-4, -2e-5, 0.0, -2e-5, 1e-6);
        let layout = Layout::new(false, true);
        let r = Matrix3::identity();
        let mut cache = None;
        for (dt, tau) in [
            (0.01, 10.0),
            (0.003, 10.0),
            (0.003, 2.0),
            (0.003, 2.0),
            (0.01, 10.0),
        ] {
            let driving = Driving {
                accel_psd: Matrix3::identity() * 0.0025,
                bias_psd: 0.0,
                coupling: Some((tau, w)),
            };
            let p0 = spd::<9>(3);
            let (phi, q) = error_transition::<9, f64>(&layout, &driving, &r, dt);
            let dense = phi * p0 * phi.transpose() + q;
            let mut fast = p0;
            propagate_kronecker(&layout, &driving, &mut fast, dt, &mut cache);
            assert!(
                (fast - dense).norm() < 1e-13 * dense.norm(),
                "dt {dt} tau {tau}"
            );
            assert_eq!(cache.map(|f| (f.dt, f.tau)), Some((dt, tau)));
        }
    }

    #[test]
    fn bias_block_propagation_equals_the_dense_product() {
        let layout = Layout::new(true, false);
        let r = Matrix3::new(0.36, 0.48, -0.8, -0.8, 0.6, 0.0, 0.48, 0.64, 0.6);
        for (bias_psd, accel) in [(4e-4, 0.0025), (1e-6, 0.3)] {
            let driving = Driving {
                accel_psd: Matrix3::identity() * accel,
                bias_psd,
                coupling: None,
            };
            for &dt in &[0.004, 0.01, 0.2] {
                let p0 = spd::<9>(11);
                let (phi, q) = error_transition::<9, f64>(&layout, &driving, &r, dt);
                let dense = phi * p0 * phi.transpose() + q;
                let mut fast = p0;
                propagate_bias_blocks(&layout, &driving, &mut fast, &r, dt);
                assert!((fast - dense).norm() < 1e-13 * dense.norm(), "dt {dt}");
                assert_eq!(fast, fast.transpose());
            }
        }
    }

    #[test]
    fn kronecker_propagation_equals_the_dense_product() {
        let w = Matrix3::new(2e-4, 1e-5, 0.0, 1e-5, 3e-4, -2e-5, 0.0, -2e-5, 1e-6);
        let base = Driving {
            accel_psd: Matrix3::identity() * 0.0025,
            bias_psd: 0.0,
            coupling: None,
        };
        check::<6>(Layout::new(false, false), base);
        let coupled = Driving {
            coupling: Some((10.0, w)),
            ..base
        };
        check::<9>(Layout::new(false, true), coupled);
        check::<9>(
            Layout::new(false, true),
            Driving {
                coupling: Some((1e-3, w)),
                ..base
            },
        );
        // An axis that clips makes the density anisotropic (a full symmetric matrix in NED).
        let clipped = Driving {
            accel_psd: Matrix3::new(0.3, 0.1, -0.05, 0.1, 0.2, 0.02, -0.05, 0.02, 0.0025),
            ..coupled
        };
        check::<6>(
            Layout::new(false, false),
            Driving {
                coupling: None,
                ..clipped
            },
        );
        check::<9>(Layout::new(false, true), clipped);
    }
}
