//! The warm path of [`crate::care::care_warm`] at a size known at compile time (the SDRE
//! controller's 12×4): the same Newton–Kleinman steps (Kleinman 1968) with the same squared
//! Smith Lyapunov solver (Smith 1968; Penzl 2000, §2) and the same acceptance checks, on
//! stack-allocated matrices, reusing `XGX` between the residual of one iterate and the
//! Lyapunov right-hand side of the next. Any failure returns `None`, and the caller takes the
//! general path (which falls back to the cold solve): this module only makes the common case
//! cheap.

use nalgebra::SMatrix;

type Square<const N: usize> = SMatrix<f64, N, N>;

/// The warm-started solution `(X, K, relative residual)` with the residual below
/// `tolerance`, or `None` where the general path must decide.
pub(crate) fn warm<const N: usize, const M: usize>(
    a: &Square<N>,
    b: &SMatrix<f64, N, M>,
    q: &Square<N>,
    r: &SMatrix<f64, M, M>,
    previous: &Square<N>,
    tolerance: f64,
) -> Option<(Square<N>, SMatrix<f64, M, N>, f64)> {
    let r_sym = (r + r.transpose()) * 0.5;
    let rinv_bt = r_sym.cholesky()?.solve(&b.transpose());
    let g = b * rinv_bt;
    let g = (g + g.transpose()) * 0.5;
    let q = (q + q.transpose()) * 0.5;
    let q_norm = q.norm();
    // ‖AᵀX + XA − XGX + Q‖_F / max(‖Q‖_F, ‖XGX‖_F), with XGX returned for the next step.
    let residual = |x: &Square<N>| {
        let xgx = x * g * x;
        let res = a.transpose() * x + x * a - xgx + q;
        let rel = res.norm() / q_norm.max(xgx.norm()).max(f64::MIN_POSITIVE);
        (rel, xgx)
    };
    let mut x = *previous;
    let mut xgx = x * g * x;
    let mut rel = f64::NAN;
    let mut shift = None;
    for _ in 0..6 {
        // (A − GX)ᵀX' + X'(A − GX) + Q + XGX = 0.
        let f = a - g * x;
        // The Cayley shift only sets the convergence rate: the first step's serves the
        // next (the closed loop moves little between steps).
        let alpha = match shift {
            Some(alpha) => alpha,
            None => balanced_shift(&f)?,
        };
        shift = Some(alpha);
        let next = smith(&f, &(q + xgx), alpha)?;
        let (r_next, xgx_next) = residual(&next);
        x = next;
        xgx = xgx_next;
        rel = r_next;
        // The residual is final (Smith's result is symmetric by construction), so the
        // tolerance itself is the stop.
        if rel < tolerance {
            break;
        }
    }
    // NaN (a non-finite iterate) fails too.
    if rel.is_nan() || rel >= tolerance {
        return None;
    }
    // Positive semidefinite, and the Lyapunov certificate of a stable closed loop: with X > 0
    // and Q + XGX > 0 the CARE says (A − GX)ᵀX + X(A − GX) < 0. Without the certificate the
    // general path looks at the eigenvalues.
    let scale = x.norm().max(1.0);
    (x + Square::<N>::identity() * (1e-9 * scale)).cholesky()?;
    x.cholesky()?;
    (q + xgx).cholesky()?;
    Some((x, rinv_bt * x, rel))
}

/// `α = √(‖F‖/‖F⁻¹‖)`, balancing the fastest and slowest modes of `F`.
fn balanced_shift<const N: usize>(f: &Square<N>) -> Option<f64> {
    let alpha = (f.norm() / f.try_inverse()?.norm()).sqrt();
    (alpha.is_finite() && alpha > 0.0).then_some(alpha)
}

/// `FᵀY + YF + C = 0` by the squared Smith iteration with Cayley shift `alpha`, as
/// [`crate::care::lyapunov_smith`]. It stops when the next term cannot matter:
/// `‖MᵀYM‖_F ≤ ‖M‖_F² ‖Y‖_F ≤ 1e-16 ‖Y‖_F` (the general path computes that term first).
fn smith<const N: usize>(f: &Square<N>, c: &Square<N>, alpha: f64) -> Option<Square<N>> {
    let eye = Square::<N>::identity();
    let l = (f - eye * alpha).try_inverse()?;
    let mut m = (f + eye * alpha) * l;
    let mut y = l.transpose() * c * l * (2.0 * alpha);
    for _ in 0..40 {
        let m2 = m.norm_squared();
        if !m2.is_finite() {
            return None;
        }
        if m2 <= 1e-16 {
            return Some((y + y.transpose()) * 0.5);
        }
        let step = m.transpose() * y * m;
        let (ds, ys) = (step.norm(), y.norm());
        y += step;
        if !ds.is_finite() {
            return None;
        }
        if ds <= 1e-16 * ys {
            return Some((y + y.transpose()) * 0.5);
        }
        m = m * m;
    }
    None
}
