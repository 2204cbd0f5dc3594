//! Sine and cosine in single precision, computed in single precision.
//!
//! `libm::sincosf` follows FreeBSD's `s_sincosf.c`: it widens to `f64`, reduces and evaluates
//! its kernels in double precision, and links the large-argument reduction (`__rem_pio2_large`
//! and its table of 2/π). That is the right design where double is as fast as single; on a
//! Cortex-M4F, whose FPU is single precision only, every one of those operations is a call into
//! software floating point. Measured on the embedded example (docs/EMBEDDED.md): 7 160 bytes of
//! flash and about 290 soft-float calls per evaluation. This function reduces and evaluates in
//! `f32` (a few dozen FPU instructions) and falls back to an `f64` reduction only for
//! `|x| > 8192`, which no angle of the filters reaches.
//!
//! Method (Cody & Waite, *Software Manual for the Elementary Functions*, 1980, ch. 8):
//! `k = round(x·2/π)`, `r = x − k·π/2` with π/2 split in three `f32` parts whose products
//! with `k` are exact for `|k| < 2¹²` (the split of Cephes' `sinf.c`, S. Moshier, doubled to
//! π/2), then the Taylor polynomials of sin and cos on `|r| ≤ π/4` (truncation below 3e-9
//! relative) and the quadrant `k mod 4`. Accuracy, measured in the tests against the `f64`
//! functions: within 1.5 ulp of the exact value (libm's is within 1), from keeping the reduced
//! argument in `f32`; the filters' own `f32` rounding is orders of magnitude larger.

/// π/2 in three parts: `P1 + P2 + P3` to ~2⁻⁷⁰, `P1` and `P2` with trailing zero bits so
/// that `k·P1` and `k·P2` are exact in `f32` for `|k| < 2¹²`.
const P1: f32 = 1.570_312_5;
const P2: f32 = 4.837_513e-4;
const P3: f32 = 7.549_79e-8;

/// Below this `|x|` (2⁻¹²) the polynomials round to `(x, 1)`.
const TINY: f32 = 2.441_406_3e-4;

/// Above this `|x|` the three-part reduction loses bits; the `f64` reduction takes over.
const F32_REDUCTION_LIMIT: f32 = 8192.0;

/// π/2 in two `f64` parts (fdlibm's `pio2_1`, 33 bits, and `pio2_1t`): `k·PIO2_HI` is exact
/// for `|k| < 2²⁰`.
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;

/// `(sin x, cos x)` in `f32`: NaN for a non-finite `x`, as `libm`.
pub fn sin_cos(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    if x.abs() < TINY {
        // sin x = x and cos x = 1 to the last bit (x³/6 is under half an ulp of x); keeps −0.
        return (x, 1.0);
    }
    let (quadrant, r) = if x.abs() <= F32_REDUCTION_LIMIT {
        let k = round(x * core::f32::consts::FRAC_2_PI);
        (k as i32, ((x - k * P1) - k * P2) - k * P3)
    } else {
        let xd = f64::from(x);
        let k = libm::rint(xd * core::f64::consts::FRAC_2_PI);
        (
            (k as i64 & 3) as i32,
            ((xd - k * PIO2_HI) - k * PIO2_LO) as f32,
        )
    };
    let (s, c) = kernel(r);
    match quadrant & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Round half away from zero, for `|x| < 2²³` (the reduction's `k`).
#[inline(always)]
fn round(x: f32) -> f32 {
    (x + 0.5f32.copysign(x)) as i32 as f32
}

/// Taylor polynomials of sin and cos for `|r| ≤ π/4 + ε`, by Horner in `r²`.
#[inline(always)]
fn kernel(r: f32) -> (f32, f32) {
    let z = r * r;
    // 1/3!, 1/5!, 1/7!, 1/9!: the next term, r¹¹/11!, is under 1.8e-9 at π/4.
    let s = r + r * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0 + z / 362_880.0)));
    // 1/2!, …, 1/10!: the next term, r¹²/12!, is under 1.2e-10.
    let c = 1.0
        + z * (-0.5
            + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40_320.0 - z / 3_628_800.0))));
    (s, c)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// The error of `got` in ulps of `exact` (the `f64` value, rounded to `f32`).
    fn ulps(got: f32, exact: f64) -> f64 {
        let rounded = exact as f32;
        let ulp = f64::from(f32::from_bits(rounded.abs().to_bits() + 1) - rounded.abs());
        (f64::from(got) - exact).abs() / ulp
    }

    /// The worst error of sine and cosine over `xs`, in ulps, and where.
    fn worst(xs: impl Iterator<Item = f32>) -> (f64, f32) {
        let mut worst = (0.0f64, 0.0f32);
        for x in xs {
            let (s, c) = sin_cos(x);
            let xd = f64::from(x);
            for (got, exact) in [(s, xd.sin()), (c, xd.cos())] {
                let e = ulps(got, exact);
                if e > worst.0 {
                    worst = (e, x);
                }
            }
        }
        worst
    }

    /// Every 97th `f32` in [−8, 8] (≈ 2.2e7 arguments, all binades down to 1e-38) and a sweep
    /// to 1e5 and beyond the `f32` reduction: sine and cosine against the exact value (the
    /// `f64` functions, within 1e-16 relative). Measured: 1.42 ulp in [−8, 8] (at 3.656),
    /// 1.46 beyond (at 3419.1); the rounding of the Horner sums and of the reduced argument.
    #[test]
    fn within_one_and_a_half_ulp_of_the_exact_value() {
        let top = 8.0f32.to_bits();
        let small = worst(
            (0..top)
                .step_by(97)
                .flat_map(|b| [f32::from_bits(b), -f32::from_bits(b)]),
        );
        let sweep = (0..200_000).map(|i| i as f32 * 0.5 + 0.1);
        let beyond = [F32_REDUCTION_LIMIT, 8192.5, 1.0e5, 1.0e7, -3.0e6];
        let large = worst(sweep.chain(beyond));
        std::eprintln!("sin_cos: {small:?} in [-8, 8], {large:?} beyond");
        assert!(small.0 <= 1.5, "{} ulp at x = {}", small.0, small.1);
        assert!(large.0 <= 1.5, "{} ulp at x = {}", large.0, large.1);
    }

    #[test]
    fn the_quadrants_and_special_values() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f32).to_bits());
        let (s, c) = sin_cos(core::f32::consts::PI);
        assert!(s.abs() < 1e-7 && (c + 1.0).abs() < 1e-7);
        let (s, c) = sin_cos(-core::f32::consts::FRAC_PI_2);
        assert!((s + 1.0).abs() < 1e-7 && c.abs() < 1e-7);
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }
}
