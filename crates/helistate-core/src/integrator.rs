//! Quaternion propagation over one gyro interval.
//!
//! Kinematics `q̇ = ½ q ⊗ [ω, 0]` (Hamilton, body rate) is `q̇ = ½ Ω(ω) q` with
//! `Ω(ω) = [[−[ω×], ω], [−ωᵀ, 0]]` on `[q_xyz, q_w]` — the same matrix as Trawny &
//! Roumeliotis' JPL form, so their first-order integrator (paper eq. 9, Trawny eq. 131) carries
//! over unchanged:
//!
//! `q_k = (exp(½Ω(ω̄)Δt) + Δt²/48 (Ω(ω_k)Ω(ω_{k−1}) − Ω(ω_{k−1})Ω(ω_k))) q_{k−1}`.
//!
//! Since `Ω(a) q = q ⊗ [a, 0]`, the exponential is `q ⊗ δq(ω̄Δt)` and the commutator term is
//! `q ⊗ [Δt²/24 · ω_{k−1} × ω_k, 0]`; both are right products, so one quaternion product
//! does the step.

use crate::rotation::{Quat, exp_local};
use crate::scalar::{Real, lit};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Which integrator propagates the nominal quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Integrator {
    /// Paper eq. 9: exponential of the mean rate plus the commutator (coning) term.
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "commutator"))]
    FirstOrderCommutator,
    /// Exponential of the mean rate only (for comparison; it misses coning).
    #[cfg_attr(feature = "serde", serde(rename = "exponential"))]
    MeanRateExponential,
}

/// Propagates `q` over `dt` given bias-corrected rates at the interval's start and end.
///
/// The result is renormalised: the commutator term leaves the unit sphere by O(Δt⁴).
pub fn propagate<T: Real>(
    q: &Quat<T>,
    omega_start: &Vector3<T>,
    omega_end: &Vector3<T>,
    dt: T,
    integrator: Integrator,
) -> Quat<T> {
    let mean = (omega_start + omega_end) * lit::<T>(0.5);
    let dq = exp_local(&(mean * dt));
    match integrator {
        Integrator::MeanRateExponential => renormalised(q.quaternion() * dq.quaternion()),
        Integrator::FirstOrderCommutator => {
            let c = omega_start.cross(omega_end) * (dt * dt / lit(24.0));
            let step = dq.quaternion() + Quaternion::from_imag(c);
            renormalised(q.quaternion() * step)
        }
    }
}

/// Back onto the unit sphere. A step leaves `|q|² = 1 + ε` with ε ~ 1e-16…1e-10, so the
/// first-order Newton step `q (3 − |q|²)/2` restores `|q|` to O(ε²) without a square root or
/// a division (this runs twice per gyro sample); larger ε falls back to exact normalisation.
#[inline]
fn renormalised<T: Real>(q: Quaternion<T>) -> Quat<T> {
    let n2 = q.norm_squared();
    if (n2 - T::one()).abs() < lit(1e-6) {
        UnitQuaternion::new_unchecked(q * (lit::<T>(1.5) - lit::<T>(0.5) * n2))
    } else {
        UnitQuaternion::new_normalize(q)
    }
}
