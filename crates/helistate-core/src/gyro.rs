//! Gyro noise model and the closed-form discretisation of the attitude error state.
//!
//! Model (docs/DESIGN.md §3): `ω_m = ω + b + n_r`, `ḃ = n_w`, with white `n_r`, `n_w` of densities
//! `σ_r` [rad/s/√Hz] and `σ_w` [rad/s²/√Hz].
//!
//! Error dynamics for the local error `q_true = q̂ ⊗ δq(δθ)`, `δb = b − b̂`, `ω̂ = ω_m − b̂`:
//! `δθ̇ = −[ω̂×] δθ − δb − n_r`, `δḃ = n_w`. These are the equations of Trawny & Roumeliotis
//! (2005), eq. 166, which come out identical for our Hamilton/local form; so do their closed
//! forms of `Φ` (eqs. 186–187) and `Q_d` (eqs. 198–201), re-derived below with `x = |ω̂|Δt`.

use crate::error::{Result, within};
use crate::rotation::skew;
use crate::scalar::{Real, cos, lit, sin};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// Densities of the two gyro noise terms, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroNoise {
    /// Rate white noise `σ_r` [rad/s/√Hz] (angle random walk).
    pub rate_noise_density: f64,
    /// Rate random walk `σ_w` [rad/s²/√Hz] (bias drift).
    pub rate_random_walk_density: f64,
}

impl GyroNoise {
    /// Validated noise model; densities must be finite and non-negative.
    pub fn new(rate_noise_density: f64, rate_random_walk_density: f64) -> Result<Self> {
        Ok(Self {
            // Upper bounds: 1 rad/s/√Hz is 57 °/s/√Hz, far beyond any gyro; beyond them the
            // squared densities of the process noise leave the range the covariance resolves.
            rate_noise_density: within(
                "gyro_rate_noise_density",
                rate_noise_density,
                0.0,
                1.0,
                "0 <= density <= 1 rad/s/√Hz",
            )?,
            rate_random_walk_density: within(
                "gyro_rate_random_walk_density",
                rate_random_walk_density,
                0.0,
                1.0,
                "0 <= density <= 1 rad/s²/√Hz",
            )?,
        })
    }
}

/// `Σ_{k≥0} (−1)^k x^{2k} / (2k + first)!` — the well-conditioned form of the trigonometric
/// quotients below; used when `x` is small enough that the direct form cancels.
fn alternating_series<T: Real>(x: T, first: u32) -> T {
    // Coefficients (−1)^k/(2k + first)! for first = 1…5, k = 0…6, as constants: no divisions
    // on the gyro-rate path.
    const fn coefficients(first: u64) -> [f64; 7] {
        let mut c = [0.0; 7];
        let mut fact = 1.0;
        let mut i = 2;
        while i <= first {
            fact *= i as f64;
            i += 1;
        }
        let mut k = 0;
        let mut n = first;
        while k < 7 {
            c[k] = if k % 2 == 0 { 1.0 / fact } else { -1.0 / fact };
            fact *= ((n + 1) * (n + 2)) as f64;
            n += 2;
            k += 1;
        }
        c
    }
    const TABLE: [[f64; 7]; 5] = [
        coefficients(1),
        coefficients(2),
        coefficients(3),
        coefficients(4),
        coefficients(5),
    ];
    let c = &TABLE[(first as usize).clamp(1, 5) - 1];
    let x2 = x * x;
    c.iter()
        .rev()
        .fold(T::zero(), |acc, &ci| acc * x2 + lit(ci))
}

/// Threshold on `x = |ω|Δt` under which the series replace the direct quotients. At 0.5 the
/// series (7 terms) is exact to round-off and the direct forms would still lose ~3 digits.
const SERIES_BELOW: f64 = 0.5;

/// `(1 − cos x) / x²`
fn c2<T: Real>(x: T) -> T {
    if x < lit(SERIES_BELOW) {
        alternating_series(x, 2)
    } else {
        (T::one() - cos(x)) / (x * x)
    }
}

/// `(x − sin x) / x³`
fn c3<T: Real>(x: T) -> T {
    if x < lit(SERIES_BELOW) {
        alternating_series(x, 3)
    } else {
        (x - sin(x)) / (x * x * x)
    }
}

/// `(x²/2 + cos x − 1) / x⁴`
fn c4<T: Real>(x: T) -> T {
    if x < lit(SERIES_BELOW) {
        alternating_series(x, 4)
    } else {
        (lit::<T>(0.5) * x * x + cos(x) - T::one()) / (x * x * x * x)
    }
}

/// `(x³/3 + 2 sin x − 2x) / x⁵`
fn c5<T: Real>(x: T) -> T {
    if x < lit(SERIES_BELOW) {
        lit::<T>(2.0) * alternating_series(x, 5)
    } else {
        (x * x * x / lit(3.0) + lit::<T>(2.0) * sin(x) - lit::<T>(2.0) * x) / (x * x * x * x * x)
    }
}

/// The 3×3 blocks of `Φ = [[Θ, Ψ], [0, I]]` and `Q_d = [[Q11, Q12], [Q12ᵀ, Q22]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionBlocks<T: Real = f64> {
    /// `Θ = exp(−[ω̂×]Δt)`.
    pub theta: Matrix3<T>,
    /// `Ψ = −∫₀^Δt exp(−[ω̂×]s) ds`.
    pub psi: Matrix3<T>,
    /// Attitude block of `Q_d`.
    pub q11: Matrix3<T>,
    /// Attitude–bias block of `Q_d`.
    pub q12: Matrix3<T>,
    /// Bias block of `Q_d` (a multiple of the identity).
    pub q22: T,
}

/// Blocks of the state transition and discrete process noise of `[δθ, δb]` over `dt` at
/// constant bias-corrected rate `omega`.
///
/// With `K = [ω̂×]`, `x = |ω̂|Δt`:
/// * `Θ = I − Δt (sin x / x) K + Δt² c2(x) K²`, `Ψ = −ΔtI + Δt² c2(x) K − Δt³ c3(x) K²`
///   (Trawny eqs. 186–187);
/// * `Q11 = σr²Δt I + σw² (Δt³/3 I + Δt⁵ c5(x) K²)`,
///   `Q12 = σw² (−Δt²/2 I + Δt³ c3(x) K − Δt⁴ c4(x) K²)`, `Q22 = σw² Δt I` (Trawny eqs. 198–201).
pub fn transition_blocks<T: Real>(
    noise: &GyroNoise,
    omega: &Vector3<T>,
    dt: T,
) -> TransitionBlocks<T> {
    let k = skew(omega);
    // [ω×]² = ωωᵀ − |ω|² I, without the matrix product.
    let k2 = omega * omega.transpose() - Matrix3::identity() * omega.norm_squared();
    let x = omega.norm() * dt;
    let i3 = Matrix3::identity();
    let dt2 = dt * dt;
    let dt3 = dt2 * dt;
    // sin(x)/x, by its series where the others use theirs.
    let sin_over = dt
        * if x < lit(SERIES_BELOW) {
            alternating_series(x, 1)
        } else {
            sin(x) / x
        };
    let (f2, f3) = (c2(x), c3(x));
    let sr2 = lit::<T>(noise.rate_noise_density * noise.rate_noise_density);
    let sw2 = lit::<T>(noise.rate_random_walk_density * noise.rate_random_walk_density);
    TransitionBlocks {
        theta: i3 - k * sin_over + k2 * (dt2 * f2),
        psi: -i3 * dt + k * (dt2 * f2) - k2 * (dt3 * f3),
        q11: i3 * (sr2 * dt + sw2 * dt3 / lit(3.0)) + k2 * (sw2 * dt3 * dt2 * c5(x)),
        q12: (-i3 * (lit::<T>(0.5) * dt2) + k * (dt3 * f3) - k2 * (dt2 * dt2 * c4(x))) * sw2,
        q22: sw2 * dt,
    }
}

/// State transition `Φ` and discrete process noise `Q_d` of the error state `[δθ, δb]` over
/// `dt` at constant bias-corrected rate `omega`, assembled from [`transition_blocks`].
pub fn error_transition<T: Real>(
    noise: &GyroNoise,
    omega: &Vector3<T>,
    dt: T,
) -> (Matrix6<T>, Matrix6<T>) {
    let b = transition_blocks(noise, omega, dt);
    let mut phi = Matrix6::identity();
    phi.fixed_view_mut::<3, 3>(0, 0).copy_from(&b.theta);
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&b.psi);
    let mut qd = Matrix6::zeros();
    qd.fixed_view_mut::<3, 3>(0, 0).copy_from(&b.q11);
    qd.fixed_view_mut::<3, 3>(0, 3).copy_from(&b.q12);
    qd.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&b.q12.transpose());
    qd.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * b.q22));
    (phi, qd)
}

/// `P ← Φ P Φᵀ + Q_d` (paper eq. 10) by blocks: with `P = [[A, B], [Bᵀ, C]]`,
/// `Y = ΘB + ΨC`, `A' = (ΘA + ΨBᵀ)Θᵀ + YΨᵀ + Q11`, `B' = Y + Q12`, `C' = C + Q22` — six 3×3
/// products instead of two 6×6 ones (this runs at the gyro rate).
pub fn propagate_covariance<T: Real>(p: &mut Matrix6<T>, blocks: &TransitionBlocks<T>) {
    let a = p.fixed_view::<3, 3>(0, 0).into_owned();
    let b = p.fixed_view::<3, 3>(0, 3).into_owned();
    let c = p.fixed_view::<3, 3>(3, 3).into_owned();
    let (theta, psi) = (&blocks.theta, &blocks.psi);
    let x = theta * a + psi * b.transpose();
    let y = theta * b + psi * c;
    let a_new = x * theta.transpose() + y * psi.transpose() + blocks.q11;
    let a_sym = (a_new + a_new.transpose()) * lit::<T>(0.5);
    let b_new = y + blocks.q12;
    let c_new = c + Matrix3::identity() * blocks.q22;
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(&a_sym);
    p.fixed_view_mut::<3, 3>(0, 3).copy_from(&b_new);
    p.fixed_view_mut::<3, 3>(3, 0).copy_from(&b_new.transpose());
    p.fixed_view_mut::<3, 3>(3, 3).copy_from(&c_new);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_match_direct_forms_where_both_are_accurate() {
        for &x in &[0.3_f64, 0.45, 0.49] {
            let d2 = (1.0 - x.cos()) / (x * x);
            let d3 = (x - x.sin()) / x.powi(3);
            let d4 = (0.5 * x * x + x.cos() - 1.0) / x.powi(4);
            let d5 = (x.powi(3) / 3.0 + 2.0 * x.sin() - 2.0 * x) / x.powi(5);
            assert!((alternating_series(x, 2) - d2).abs() < 1e-13 * d2);
            assert!((alternating_series(x, 3) - d3).abs() < 1e-11 * d3);
            assert!((alternating_series(x, 4) - d4).abs() < 1e-9 * d4);
            assert!((2.0 * alternating_series(x, 5) - d5).abs() < 1e-7 * d5);
        }
        assert!((c2(0.0_f64) - 0.5).abs() < 1e-16);
        assert!((c5(0.0_f64) - 1.0 / 60.0).abs() < 1e-16);
    }

    #[test]
    fn block_propagation_equals_the_dense_product() {
        let noise = GyroNoise::new(1.5e-3, 4e-4).unwrap();
        let l = Matrix6::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 }
        });
        let p0 = l * l.transpose();
        for &(w, dt) in &[(0.0, 0.01), (0.7, 0.01), (5.0, 0.3)] {
            let omega = Vector3::new(0.3, -0.8, 0.52) * w;
            let (phi, qd) = error_transition(&noise, &omega, dt);
            let dense = phi * p0 * phi.transpose() + qd;
            let mut fast = p0;
            propagate_covariance(&mut fast, &transition_blocks(&noise, &omega, dt));
            assert!((fast - dense).norm() < 1e-13 * dense.norm());
        }
    }

    #[test]
    fn negative_density_is_rejected_by_name() {
        let e = GyroNoise::new(-1.0, 0.0).unwrap_err();
        assert_eq!(e.field, "gyro_rate_noise_density");
        let e = GyroNoise::new(1.0, f64::NAN).unwrap_err();
        assert_eq!(e.field, "gyro_rate_random_walk_density");
    }
}
