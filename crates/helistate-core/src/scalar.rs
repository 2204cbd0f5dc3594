//! The scalar the filters compute in: `f64` (the default everywhere) or `f32`, for the
//! single-precision FPUs of autopilot microcontrollers (Cortex-M4F).
//!
//! Configurations, validation and time stamps stay `f64` whatever the scalar: they are read
//! once, or need the range (a stamp of 10⁴ s has a 1 ms ulp in `f32`). States, covariances,
//! samples and the arithmetic of every step are `T`. Transcendental functions go through
//! `libm` for both types (sine and cosine in `f32` through [`crate::sincosf`]), never the
//! standard library's, so that a host run and a firmware run of the same scalar compute the
//! same numbers (the platform's would differ in the last bit).

use nalgebra::RealField;

/// A floating-point type the filters run in: implemented for `f32` and `f64`.
pub trait Real: RealField + Copy + Default {
    /// `x` rounded to this type: constants and configuration values.
    fn of(x: f64) -> Self;
    /// The value widened to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Machine epsilon of this type.
    fn epsilon() -> Self;
    /// Smallest positive normal value of this type.
    fn min_positive() -> Self;
    /// Square root (`libm`).
    fn libm_sqrt(self) -> Self;
    /// Sine and cosine (`libm` in `f64`, [`crate::sincosf`] in `f32`).
    fn libm_sin_cos(self) -> (Self, Self);
    /// Four-quadrant arctangent of `self / x` (`libm`).
    fn libm_atan2(self, x: Self) -> Self;
    /// Arcsine (`libm`).
    fn libm_asin(self) -> Self;
    /// `eˣ` (`libm`).
    fn libm_exp(self) -> Self;
    /// `eˣ − 1`, accurate near 0 (`libm`).
    fn libm_exp_m1(self) -> Self;
    /// IEEE remainder of `self / y` (`libm`).
    fn libm_remainder(self, y: Self) -> Self;
}

macro_rules! real {
    ($t:ty, $sqrt:ident, $sincos:path, $atan2:ident, $asin:ident, $exp:ident, $expm1:ident, $rem:ident) => {
        impl Real for $t {
            #[inline(always)]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            #[inline(always)]
            fn epsilon() -> Self {
                <$t>::EPSILON
            }
            #[inline(always)]
            fn min_positive() -> Self {
                <$t>::MIN_POSITIVE
            }
            #[inline(always)]
            fn libm_sqrt(self) -> Self {
                libm::$sqrt(self)
            }
            #[inline(always)]
            fn libm_sin_cos(self) -> (Self, Self) {
                $sincos(self)
            }
            #[inline(always)]
            fn libm_atan2(self, x: Self) -> Self {
                libm::$atan2(self, x)
            }
            #[inline(always)]
            fn libm_asin(self) -> Self {
                libm::$asin(self)
            }
            #[inline(always)]
            fn libm_exp(self) -> Self {
                libm::$exp(self)
            }
            #[inline(always)]
            fn libm_exp_m1(self) -> Self {
                libm::$expm1(self)
            }
            #[inline(always)]
            fn libm_remainder(self, y: Self) -> Self {
                libm::$rem(self, y)
            }
        }
    };
}

real!(f64, sqrt, libm::sincos, atan2, asin, exp, expm1, remainder);
// Sine and cosine in f32 computed in f32: libm's widen to f64, software floating point on a
// single-precision FPU (crate::sincosf).
real!(
    f32,
    sqrtf,
    crate::sincosf::sin_cos,
    atan2f,
    asinf,
    expf,
    expm1f,
    remainderf
);

/// `x` in the scalar `T`: shorthand for [`Real::of`] in formulas.
#[inline(always)]
pub fn lit<T: Real>(x: f64) -> T {
    T::of(x)
}

/// Square root (`libm`).
#[inline(always)]
pub fn sqrt<T: Real>(x: T) -> T {
    x.libm_sqrt()
}

/// `(sin x, cos x)` (`libm`).
#[inline(always)]
pub fn sincos<T: Real>(x: T) -> (T, T) {
    x.libm_sin_cos()
}

/// Sine (`libm`).
#[inline(always)]
pub fn sin<T: Real>(x: T) -> T {
    x.libm_sin_cos().0
}

/// Cosine (`libm`).
#[inline(always)]
pub fn cos<T: Real>(x: T) -> T {
    x.libm_sin_cos().1
}

/// Four-quadrant arctangent of `y / x` (`libm`).
#[inline(always)]
pub fn atan2<T: Real>(y: T, x: T) -> T {
    y.libm_atan2(x)
}

/// Arcsine (`libm`).
#[inline(always)]
pub fn asin<T: Real>(x: T) -> T {
    x.libm_asin()
}

/// `eˣ` (`libm`).
#[inline(always)]
pub fn exp<T: Real>(x: T) -> T {
    x.libm_exp()
}

/// `eˣ − 1` (`libm`).
#[inline(always)]
pub fn expm1<T: Real>(x: T) -> T {
    x.libm_exp_m1()
}

/// IEEE remainder of `x / y` (`libm`).
#[inline(always)]
pub fn remainder<T: Real>(x: T, y: T) -> T {
    x.libm_remainder(y)
}

/// `f64` samples as `T` (rounded).
#[inline(always)]
pub fn array3<T: Real>(a: &[f64; 3]) -> [T; 3] {
    [T::of(a[0]), T::of(a[1]), T::of(a[2])]
}

/// `T` values widened to `f64`.
#[inline(always)]
pub fn widen3<T: Real>(a: &[T; 3]) -> [f64; 3] {
    [a[0].to_f64(), a[1].to_f64(), a[2].to_f64()]
}

/// A unit quaternion widened to `f64` (its components exactly; not re-normalised).
#[inline]
pub fn widen_quaternion<T: Real>(q: &nalgebra::UnitQuaternion<T>) -> nalgebra::UnitQuaternion<f64> {
    nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::from(q.coords.map(T::to_f64)))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// `libm` against the standard library (an independent implementation), in both types.
    #[test]
    fn the_math_functions_are_libms_in_both_scalars() {
        for &x in &[-2.5f64, -0.3, 0.0, 0.7, 1.9, 3.0] {
            let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * (1.0 + b.abs());
            let (s, c) = sincos(x);
            assert!(close(s, x.sin(), 1e-15) && close(c, x.cos(), 1e-15), "{x}");
            assert!(close(sin(x), x.sin(), 1e-15) && close(cos(x), x.cos(), 1e-15));
            assert!(close(atan2(x, 0.8), x.atan2(0.8), 1e-15));
            assert!(close(exp(x), x.exp(), 1e-15) && close(expm1(x), x.exp_m1(), 1e-15));
            assert!(close(sqrt(x.abs()), x.abs().sqrt(), 1e-15));
            assert!(close(asin(x / 4.0), (x / 4.0).asin(), 1e-15));
            assert!(close(
                remainder(x, 1.5),
                x - 1.5 * (x / 1.5).round_ties_even(),
                1e-15
            ));
            let y = x as f32;
            let closef = |a: f32, b: f32| (a - b).abs() <= 4e-7 * (1.0 + b.abs());
            let (s, c) = sincos(y);
            assert!(closef(s, y.sin()) && closef(c, y.cos()), "{y}");
            assert!(closef(sin(y), y.sin()) && closef(cos(y), y.cos()));
            assert!(closef(atan2(y, 0.8), y.atan2(0.8)));
            assert!(closef(exp(y), y.exp()) && closef(expm1(y), y.exp_m1()));
            assert!(closef(sqrt(y.abs()), y.abs().sqrt()));
            assert!(closef(asin(y / 4.0), (y / 4.0).asin()));
            assert!(closef(
                remainder(y, 1.5),
                y - 1.5 * (y / 1.5).round_ties_even()
            ));
        }
    }

    #[test]
    fn conversions_round_once_and_widen_exactly() {
        let v = [0.1f64, -2.0e-7, 3.0e5];
        let r: [f32; 3] = array3(&v);
        assert_eq!(r, [0.1f32, -2.0e-7, 3.0e5]);
        assert_eq!(
            widen3(&r),
            [f64::from(0.1f32), f64::from(-2.0e-7f32), 3.0e5]
        );
        assert_eq!(widen3(&array3::<f64>(&v)), v);
        assert_eq!(
            (lit::<f32>(0.1), f32::of(0.1).to_f64()),
            (0.1f32, f64::from(0.1f32))
        );
        assert_eq!(
            (f32::epsilon(), f64::epsilon()),
            (f32::EPSILON, f64::EPSILON)
        );
        assert_eq!(f32::min_positive(), f32::MIN_POSITIVE);
        assert_eq!(f64::min_positive(), f64::MIN_POSITIVE);
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.1f32, -0.2, 0.3);
        let w = widen_quaternion(&q);
        assert_eq!(w.coords, q.coords.map(f64::from));
    }
}
