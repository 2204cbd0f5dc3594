//! Rotation conventions of docs/DESIGN.md §3, in one place.
//!
//! * Hamilton unit quaternion `q` rotating body vectors into NED: `v_ned = R(q) v_body`.
//! * Storage and exchange scalar-last `[x, y, z, w]` (nalgebra's own storage order); reported
//!   with `w >= 0`.
//! * Euler angles aerospace 3-2-1: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
//! * Local (body-frame) error: `q_true = q_est ⊗ δq(δθ)`.

use crate::error::{Error, ErrorKind, Result};
use crate::scalar::{Real, asin, atan2, lit, remainder, sincos, sqrt};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Unit quaternion, body → NED.
pub type Quat<T = f64> = UnitQuaternion<T>;

/// Cross-product (skew-symmetric) matrix: `skew(a) b = a × b`.
#[inline]
pub fn skew<T: Real>(a: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -a.z, a.y, a.z, z, -a.x, -a.y, a.x, z)
}

/// Builds a unit quaternion from scalar-last `[x, y, z, w]`, normalising it.
///
/// Rejects non-finite components and norms far from one (|‖q‖ − 1| > 1e-3), which signal a
/// wrong storage order or units rather than round-off.
pub fn quat_from_xyzw<T: Real>(field: &'static str, xyzw: [T; 4]) -> Result<Quat<T>> {
    for &c in &xyzw {
        crate::error::finite(field, c.to_f64())?;
    }
    let q = Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
    let n = q.norm();
    if (n - T::one()).abs() > lit(1e-3) {
        return Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: n.to_f64(),
                allowed: "quaternion norm within 1e-3 of 1",
            },
        ));
    }
    Ok(UnitQuaternion::new_normalize(q))
}

/// Scalar-last `[x, y, z, w]` with the sign fixed by `w >= 0` (docs/DESIGN.md §3).
#[inline]
pub fn to_xyzw<T: Real>(q: &Quat<T>) -> [T; 4] {
    let c = q.as_ref().coords; // nalgebra stores [i, j, k, w]
    let s = if c.w < T::zero() { -T::one() } else { T::one() };
    [s * c.x, s * c.y, s * c.z, s * c.w]
}

/// Quaternion of the 3-2-1 Euler angles: `q = qz(yaw) ⊗ qy(pitch) ⊗ qx(roll)`.
pub fn from_euler<T: Real>(roll: T, pitch: T, yaw: T) -> Quat<T> {
    let half = lit::<T>(0.5);
    let (sr, cr) = sincos(half * roll);
    let (sp, cp) = sincos(half * pitch);
    let (sy, cy) = sincos(half * yaw);
    // Product of the three elementary half-angle quaternions, expanded.
    let w = cy * cp * cr + sy * sp * sr;
    let x = cy * cp * sr - sy * sp * cr;
    let y = cy * sp * cr + sy * cp * sr;
    let z = sy * cp * cr - cy * sp * sr;
    UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
}

/// 3-2-1 Euler angles `[roll, pitch, yaw]` of `q`; pitch in [−π/2, π/2], roll and yaw in
/// (−π, π]. At pitch = ±90° roll and yaw are not separable and the split is arbitrary.
pub fn to_euler<T: Real>(q: &Quat<T>) -> [T; 3] {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let roll = atan2(m[(2, 1)], m[(2, 2)]);
    let pitch = asin((-m[(2, 0)]).clamp(-T::one(), T::one()));
    let yaw = atan2(m[(1, 0)], m[(0, 0)]);
    [roll, pitch, yaw]
}

/// 3-2-1 Euler angles of `q` (as [`to_euler`]), `|cos(pitch)|` and the Euler-rate matrix
/// [`euler_jacobian`] there, all from one rotation matrix: `cos θ = √(m₂₁² + m₂₂²)`,
/// `sin φ = m₂₁/cos θ`, `cos φ = m₂₂/cos θ`, `sin θ = −m₂₀`, so the matrix costs no
/// trigonometric function (the measurement updates need both at every aiding sample). The
/// matrix is meaningless where `cos θ` is 0 (gimbal lock); callers check it first.
pub fn euler_with_jacobian<T: Real>(q: &Quat<T>) -> ([T; 3], T, Matrix3<T>) {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let (m20, m21, m22) = (m[(2, 0)].clamp(-T::one(), T::one()), m[(2, 1)], m[(2, 2)]);
    let euler = [atan2(m21, m22), asin(-m20), atan2(m[(1, 0)], m[(0, 0)])];
    let cp = sqrt(m21 * m21 + m22 * m22);
    let inv = if cp > T::zero() {
        T::one() / cp
    } else {
        T::zero()
    };
    let (sr, cr, sp) = (m21 * inv, m22 * inv, -m20);
    let tp = sp * inv;
    let (one, zero) = (T::one(), T::zero());
    let w = Matrix3::new(
        one,
        sr * tp,
        cr * tp,
        zero,
        cr,
        -sr,
        zero,
        sr * inv,
        cr * inv,
    );
    (euler, cp, w)
}

/// Exact exponential map of a local rotation vector: `δq = [sin(|δθ|/2) δθ/|δθ|, cos(|δθ|/2)]`.
pub fn exp_local<T: Real>(dtheta: &Vector3<T>) -> Quat<T> {
    let a2 = dtheta.norm_squared();
    // Below 0.5 rad (every gyro step short of 50 rad/s at 100 Hz) the Taylor series of
    // cos(θ/2) and sin(θ/2)/θ to (θ/2)¹² are exact to round-off and much cheaper than libm.
    let (w, k) = if a2 < lit(0.25) {
        let h2 = lit::<T>(0.25) * a2; // (θ/2)²
        // Horner in h² with the coefficients (−1)ⁿ/(2n)! and (−1)ⁿ/(2n+1)!: no divisions.
        const COS: [f64; 7] = [
            1.0,
            -1.0 / 2.0,
            1.0 / 24.0,
            -1.0 / 720.0,
            1.0 / 40_320.0,
            -1.0 / 3_628_800.0,
            1.0 / 479_001_600.0,
        ];
        const SINC: [f64; 7] = [
            1.0,
            -1.0 / 6.0,
            1.0 / 120.0,
            -1.0 / 5_040.0,
            1.0 / 362_880.0,
            -1.0 / 39_916_800.0,
            1.0 / 6_227_020_800.0,
        ];
        let horner = |c: &[f64; 7]| {
            c.iter()
                .rev()
                .fold(T::zero(), |acc, &ci| acc * h2 + lit(ci))
        };
        (horner(&COS), lit::<T>(0.5) * horner(&SINC))
    } else {
        let angle = sqrt(a2);
        let (s, c) = sincos(lit::<T>(0.5) * angle);
        (c, s / angle)
    };
    UnitQuaternion::new_unchecked(Quaternion::new(w, k * dtheta.x, k * dtheta.y, k * dtheta.z))
}

/// Logarithm map: the rotation vector of `q` (angle in [0, π]).
pub fn log_local<T: Real>(q: &Quat<T>) -> Vector3<T> {
    let c = q.as_ref().coords;
    let (v, w) = if c.w < T::zero() {
        (-c.xyz(), -c.w)
    } else {
        (c.xyz(), c.w)
    };
    let s = v.norm();
    if s < lit(1e-12) {
        return v * lit::<T>(2.0);
    }
    let angle = lit::<T>(2.0) * atan2(s, w);
    v * (angle / s)
}

/// Local attitude error `δθ` with `q_true = q_est ⊗ δq(δθ)` (docs/DESIGN.md §3).
pub fn attitude_error<T: Real>(q_true: &Quat<T>, q_est: &Quat<T>) -> Vector3<T> {
    log_local(&(q_est.inverse() * q_true))
}

/// Jacobian of `[roll, pitch, yaw]` with respect to a local (body) rotation `δθ`.
///
/// A body perturbation acts like a body rate times a short time, so this is the classical
/// Euler-rate matrix `[φ̇ θ̇ ψ̇]ᵀ = W(φ, θ) ω` (e.g. Stevens & Lewis, eq. 1.4-4).
pub fn euler_jacobian<T: Real>(roll: T, pitch: T) -> Matrix3<T> {
    let (sr, cr) = sincos(roll);
    let (sp, cp) = sincos(pitch);
    let tp = sp / cp;
    let (one, zero) = (T::one(), T::zero());
    Matrix3::new(one, sr * tp, cr * tp, zero, cr, -sr, zero, sr / cp, cr / cp)
}

/// Inverse of [`euler_jacobian`]: maps small Euler-angle perturbations to `δθ`.
pub fn euler_jacobian_inverse<T: Real>(roll: T, pitch: T) -> Matrix3<T> {
    let (sr, cr) = sincos(roll);
    let (sp, cp) = sincos(pitch);
    let (one, zero) = (T::one(), T::zero());
    Matrix3::new(one, zero, -sp, zero, cr, sr * cp, zero, -sr, cr * cp)
}

/// One of the Euler angles `[roll, pitch, yaw]`: an index into them that is in range by its
/// type, so indexing with it needs no bounds check (the core has no reachable panic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EulerAxis {
    /// Roll, index 0.
    Roll = 0,
    /// Pitch, index 1.
    Pitch = 1,
    /// Yaw, index 2.
    Yaw = 2,
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle<T: Real>(a: T) -> T {
    let (pi, tau) = (T::pi(), T::two_pi());
    let r = remainder(a, tau);
    if r <= -pi { r + tau } else { r }
}
