//! Gyro noise model and the closed-form discretisation of the attitude error state.
//!
//! Model (DESIGN §2): `ω_m = ω + b + n_r`, `ḃ = n_w`, with white `n_r`, `n_w` of densities
//! `σ_r` [rad/s/√Hz] and `σ_w` [rad/s²/√Hz].
//!
//! Error dynamics for the local error `q_true = q̂ ⊗ δq(δθ)`, `δb = b − b̂`, `ω̂ = ω_m − b̂`:
//! `δθ̇ = −[ω̂×] δθ − δb − n_r`, `δḃ = n_w`. These are the equations of Trawny & Roumeliotis
//! (2005), eq. 166, which come out identical for our Hamilton/local form; so do their closed
//! forms of `Φ` (eqs. 186–187) and `Q_d` (eqs. 198–201), re-derived below with `x = |ω̂|Δt`.

use crate::error::{Result, non_negative};
use crate::rotation::skew;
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
            rate_noise_density: non_negative("gyro_rate_noise_density", rate_noise_density)?,
            rate_random_walk_density: non_negative(
                "gyro_rate_random_walk_density",
                rate_random_walk_density,
            )?,
        })
    }
}

/// `Σ_{k≥0} (−1)^k x^{2k} / (2k + first)!` — the well-conditioned form of the trigonometric
/// quotients below; used when `x` is small enough that the direct form cancels.
fn alternating_series(x: f64, first: u32) -> f64 {
    let x2 = x * x;
    let mut fact = 1.0;
    for i in 2..=first {
        fact *= f64::from(i);
    }
    let mut term = 1.0 / fact;
    let mut sum = term;
    let mut n = first;
    for _ in 0..6 {
        term *= -x2 / (f64::from(n + 1) * f64::from(n + 2));
        n += 2;
        sum += term;
    }
    sum
}

/// Threshold on `x = |ω|Δt` under which the series replace the direct quotients. At 0.5 the
/// series (7 terms) is exact to round-off and the direct forms would still lose ~3 digits.
const SERIES_BELOW: f64 = 0.5;

/// `(1 − cos x) / x²`
fn c2(x: f64) -> f64 {
    if x < SERIES_BELOW {
        alternating_series(x, 2)
    } else {
        (1.0 - libm::cos(x)) / (x * x)
    }
}

/// `(x − sin x) / x³`
fn c3(x: f64) -> f64 {
    if x < SERIES_BELOW {
        alternating_series(x, 3)
    } else {
        (x - libm::sin(x)) / (x * x * x)
    }
}

/// `(x²/2 + cos x − 1) / x⁴`
fn c4(x: f64) -> f64 {
    if x < SERIES_BELOW {
        alternating_series(x, 4)
    } else {
        (0.5 * x * x + libm::cos(x) - 1.0) / (x * x * x * x)
    }
}

/// `(x³/3 + 2 sin x − 2x) / x⁵`
fn c5(x: f64) -> f64 {
    if x < SERIES_BELOW {
        2.0 * alternating_series(x, 5)
    } else {
        (x * x * x / 3.0 + 2.0 * libm::sin(x) - 2.0 * x) / (x * x * x * x * x)
    }
}

/// State transition `Φ` and discrete process noise `Q_d` of the error state `[δθ, δb]` over
/// `dt` at constant bias-corrected rate `omega`.
///
/// With `K = [ω̂×]`, `x = |ω̂|Δt`:
/// * `Θ = exp(−KΔt) = I − Δt sinc-like terms`, `Ψ = −∫₀^Δt exp(−Ks) ds
///   = −ΔtI + Δt² c2(x) K − Δt³ c3(x) K²` (Trawny eq. 187);
/// * `Q11 = σr²Δt I + σw² (Δt³/3 I + Δt⁵ c5(x) K²)`,
///   `Q12 = σw² (−Δt²/2 I + Δt³ c3(x) K − Δt⁴ c4(x) K²)`, `Q22 = σw² Δt I` (Trawny eqs. 198–201).
pub fn error_transition(
    noise: &GyroNoise,
    omega: &Vector3<f64>,
    dt: f64,
) -> (Matrix6<f64>, Matrix6<f64>) {
    let k = skew(omega);
    let k2 = k * k;
    let x = omega.norm() * dt;
    let i3 = Matrix3::identity();
    let dt2 = dt * dt;
    let dt3 = dt2 * dt;
    // Θ = I − sin(x)/|ω| K + (1 − cos x)/|ω|² K², written with Δt factors so it is exact at ω = 0.
    let sin_over = if x < 1e-4 {
        dt * (1.0 - x * x / 6.0)
    } else {
        dt * libm::sin(x) / x
    };
    let theta = i3 - k * sin_over + k2 * (dt2 * c2(x));
    let psi = -i3 * dt + k * (dt2 * c2(x)) - k2 * (dt3 * c3(x));

    let mut phi = Matrix6::identity();
    phi.fixed_view_mut::<3, 3>(0, 0).copy_from(&theta);
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&psi);

    let sr2 = noise.rate_noise_density * noise.rate_noise_density;
    let sw2 = noise.rate_random_walk_density * noise.rate_random_walk_density;
    let q11 = i3 * (sr2 * dt + sw2 * dt3 / 3.0) + k2 * (sw2 * dt3 * dt2 * c5(x));
    let q12 = (-i3 * (0.5 * dt2) + k * (dt3 * c3(x)) - k2 * (dt2 * dt2 * c4(x))) * sw2;
    let q22 = i3 * (sw2 * dt);

    let mut qd = Matrix6::zeros();
    qd.fixed_view_mut::<3, 3>(0, 0).copy_from(&q11);
    qd.fixed_view_mut::<3, 3>(0, 3).copy_from(&q12);
    qd.fixed_view_mut::<3, 3>(3, 0).copy_from(&q12.transpose());
    qd.fixed_view_mut::<3, 3>(3, 3).copy_from(&q22);
    (phi, qd)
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
        assert!((c2(0.0) - 0.5).abs() < 1e-16);
        assert!((c5(0.0) - 1.0 / 60.0).abs() < 1e-16);
    }

    #[test]
    fn negative_density_is_rejected_by_name() {
        let e = GyroNoise::new(-1.0, 0.0).unwrap_err();
        assert_eq!(e.field, "gyro_rate_noise_density");
        let e = GyroNoise::new(1.0, f64::NAN).unwrap_err();
        assert_eq!(e.field, "gyro_rate_random_walk_density");
    }
}
