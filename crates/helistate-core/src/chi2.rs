//! χ² distribution function and quantiles for innovation gates (no_std).
//!
//! `F(x; k) = P(k/2, x/2)`, the regularised lower incomplete gamma function, evaluated by its
//! power series below `a + 1` and by the Lentz continued fraction of `Q = 1 − P` above
//! (Abramowitz & Stegun 6.5.29 and 6.5.31). Quantiles by bisection: gates are computed once
//! per configuration, so robustness matters more than speed.

/// Regularised lower incomplete gamma `P(a, x)` for `a > 0`, `x >= 0`.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefactor = a * libm::log(x) - x - libm::lgamma(a);
    if x < a + 1.0 {
        // Series: P = e^{-x} x^a / Γ(a+1) Σ x^n / ((a+1)…(a+n)).
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut ap = a;
        for _ in 0..500 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * libm::exp(log_prefactor)).clamp(0.0, 1.0)
    } else {
        // Continued fraction for Q(a, x), modified Lentz.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..500 {
            let fi = f64::from(i);
            let an = -fi * (fi - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - libm::exp(log_prefactor) * h).clamp(0.0, 1.0)
    }
}

/// χ² cumulative distribution with `dof` degrees of freedom.
pub fn cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// χ² quantile: the `x` with `cdf(x, dof) = p`, for `0 < p < 1`, `dof > 0`.
pub fn quantile(p: f64, dof: f64) -> f64 {
    let mut lo = 0.0;
    let mut hi = dof.max(1.0);
    while cdf(hi, dof) < p && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        // Reference values: scipy.stats.chi2.ppf (SciPy 1.17), which agree with printed tables.
        let cases = [
            (0.95, 1.0, 3.841_458_820_694_124),
            (0.99, 1.0, 6.634_896_601_021_214),
            (0.95, 2.0, 5.991_464_547_107_979),
            (0.95, 3.0, 7.814_727_903_251_178),
            (0.95, 6.0, 12.591_587_243_743_977),
            (0.025, 6.0, 1.237_344_245_791_203_8),
            (0.975, 300.0, 349.874_468_829_915_26),
        ];
        for (p, k, expected) in cases {
            let q = quantile(p, k);
            assert!(
                (q - expected).abs() < 1e-9 * expected,
                "p={p} k={k}: {q} vs {expected}"
            );
        }
    }

    #[test]
    fn two_dof_has_closed_form() {
        for &x in &[0.1, 1.0, 5.0, 30.0] {
            let exact = 1.0 - libm::exp(-0.5 * x);
            assert!((cdf(x, 2.0) - exact).abs() < 1e-14);
        }
    }
}
