//! Continuous algebraic Riccati equation `AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0` in pure Rust.
//!
//! Cold start: the matrix sign function of the Hamiltonian `H = [[A, −G], [−Q, −Aᵀ]]`
//! (`G = B R⁻¹ Bᵀ`) by Newton's iteration with determinant scaling (Byers 1987, "Solving the
//! algebraic Riccati equation with the matrix sign function"), then
//! `[W12; W22 + I] X = −[W11 + I; W21]` by least squares. Warm start (and refinement of the
//! cold solution): Newton–Kleinman (Kleinman 1968), each step a Lyapunov equation
//! `(A − GX)ᵀX' + X'(A − GX) + Q + XGX = 0`, solved by Bartels–Stewart on the warm path and
//! by its exact Kronecker form when refining a cold solution.
//! Every solution is checked: residual, symmetry, positive semidefiniteness, and a stable
//! closed loop `A − GX`.

use nalgebra::DMatrix;
use std::fmt;

/// Why a Riccati solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum CareError {
    /// Shapes do not fit: `A` n×n, `B` n×m, `Q` n×n, `R` m×m.
    Shape(String),
    /// `R` is not symmetric positive definite.
    RNotPositiveDefinite,
    /// The Hamiltonian has eigenvalues on (or numerically at) the imaginary axis: the pair is
    /// not stabilisable (or `(Q, A)` not detectable).
    NotStabilisable,
    /// The sign iteration did not converge.
    NoConvergence(usize),
    /// The result failed a check: relative residual, or an unstable closed loop.
    Check(String),
}

impl fmt::Display for CareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Shape(s) => write!(f, "care: {s}"),
            Self::RNotPositiveDefinite => write!(f, "care: R must be symmetric positive definite"),
            Self::NotStabilisable => write!(
                f,
                "care: Hamiltonian eigenvalues on the imaginary axis: (A, B) not stabilisable or (Q, A) not detectable"
            ),
            Self::NoConvergence(k) => {
                write!(f, "care: sign iteration did not converge in {k} steps")
            }
            Self::Check(s) => write!(f, "care: solution rejected: {s}"),
        }
    }
}

impl std::error::Error for CareError {}

/// A checked solution.
#[derive(Debug, Clone, PartialEq)]
pub struct CareSolution {
    /// The stabilising solution `X` (symmetric).
    pub x: DMatrix<f64>,
    /// The gain `K = R⁻¹ Bᵀ X`.
    pub k: DMatrix<f64>,
    /// `‖AᵀX + XA − XGX + Q‖_F / max(‖Q‖_F, ‖XGX‖_F)`.
    pub relative_residual: f64,
}

const MAX_ITER: usize = 100;

/// Relative asymmetry of `Q` or `R` accepted (round-off of a symmetric matrix computed as
/// `CᵀC`); above it the matrix is refused.
const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// Largest size refined by the exact Kronecker Lyapunov solve (`n² × n²`: 65 536 entries at
/// 16); larger problems are refined by Bartels–Stewart, O(n³) time and O(n²) memory.
const DIRECT_LYAPUNOV_MAX: usize = 16;

/// Newton sign iteration with determinant scaling on a square matrix; returns `sign(z)`.
fn sign(mut z: DMatrix<f64>) -> Result<DMatrix<f64>, CareError> {
    let n = z.nrows() as f64;
    for k in 0..MAX_ITER {
        let lu = z.clone().lu();
        // |det|^(1/n) from the LU factor's diagonal in logarithms: the determinant itself
        // overflows (or underflows) for large matrices, which is no sign of a singular one.
        let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
        let Some(inv) = lu.try_inverse() else {
            return Err(CareError::NotStabilisable);
        };
        if !log_det.is_finite() {
            return Err(CareError::NotStabilisable);
        }
        let c = (-log_det / n).exp();
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-14 || (k > 5 && change < 1e-12) {
            return Ok(z);
        }
    }
    Err(CareError::NoConvergence(MAX_ITER))
}

/// Gaussian elimination with partial pivoting on a k×k system (k ≤ 4) held on the stack.
fn solve_small(mut m: [[f64; 4]; 4], mut b: [f64; 4], k: usize) -> Option<[f64; 4]> {
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col] == 0.0 {
            return None;
        }
        m.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = m[col];
        for row in (col + 1)..k {
            let f = m[row][col] / pivot_row[col];
            for (v, p) in m[row][col..k].iter_mut().zip(&pivot_row[col..k]) {
                *v -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for row in (0..k).rev() {
        let mut acc = b[row];
        for c in (row + 1)..k {
            acc -= m[row][c] * x[c];
        }
        x[row] = acc / m[row][row];
    }
    Some(x)
}

/// `FᵀY + YF + C = 0` by Bartels–Stewart (1972): real Schur form `F = U T Uᵀ`, then
/// `TᵀZ + ZT = −UᵀCU` solved column block by column block of `Z`, each by forward
/// substitution on the lower quasi-triangular `Tᵀ` (1×1 and 2×2 diagonal blocks), and
/// `Y = U Z Uᵀ`: O(n³) after the Schur decomposition.
pub fn lyapunov_schur(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, CareError> {
    let n = f.nrows();
    let (u, t) = nalgebra::Schur::try_new(f.clone(), 1e-15, 1000)
        .ok_or_else(|| CareError::Check("Schur decomposition did not converge".into()))?
        .unpack();
    let d = -(u.transpose() * c * &u);
    // Row/column block starts: a 2×2 block where T has a subdiagonal entry.
    let mut blocks = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        let two =
            i + 1 < n && t[(i + 1, i)].abs() > 1e-14 * (t[(i, i)].abs() + t[(i + 1, i + 1)].abs());
        blocks.push((i, if two { 2 } else { 1 }));
        i += if two { 2 } else { 1 };
    }
    let singular = || CareError::Check("singular Lyapunov operator".into());
    let mut z = DMatrix::<f64>::zeros(n, n);
    for &(j, s) in &blocks {
        // R_J = D_J − Σ_{k<j} Z_k T_kJ.
        let mut r = d.columns(j, s).into_owned();
        if j > 0 {
            r -= z.columns(0, j) * t.view((0, j), (j, s));
        }
        // Column-block coefficients of Z_J T_JJ: column a of Z_J T_JJ = Σ_b Z_{J,b} T_{j+b, j+a}.
        for &(i, p) in &blocks {
            // Unknowns: Z[i..i+p, j..j+s]; equation rows i..i+p of TᵀZ_J + Z_J T_JJ = R_J.
            let k = p * s;
            let mut m = [[0.0; 4]; 4];
            let mut rhs = [0.0; 4];
            for a in 0..s {
                for rr in 0..p {
                    let row = a * p + rr;
                    // Known part: Σ_{q < i} (Tᵀ)[i+rr, q] Z[q, j+a] = Σ_{q<i} T[q, i+rr] Z[q, j+a].
                    let mut acc = r[(i + rr, a)];
                    for q in 0..i {
                        acc -= t[(q, i + rr)] * z[(q, j + a)];
                    }
                    rhs[row] = acc;
                    for b in 0..s {
                        for cc in 0..p {
                            let col = b * p + cc;
                            let mut v = 0.0;
                            if a == b {
                                v += t[(i + cc, i + rr)]; // (Tᵀ)[i+rr, i+cc]
                            }
                            if rr == cc {
                                v += t[(j + b, j + a)];
                            }
                            m[row][col] = v;
                        }
                    }
                }
            }
            let x = solve_small(m, rhs, k).ok_or_else(singular)?;
            for a in 0..s {
                for rr in 0..p {
                    z[(i + rr, j + a)] = x[a * p + rr];
                }
            }
        }
    }
    let y = &u * z * u.transpose();
    Ok((&y + y.transpose()) * 0.5)
}

/// `FᵀY + YF + C = 0` for a stable `F` by the squared Smith iteration (Smith 1968; Penzl
/// 2000, §2): the Cayley transform with shift `α > 0`, `M = (F + αI)(F − αI)⁻¹`,
/// `L = (F − αI)⁻¹`, turns it into the Stein equation `Y = MᵀYM + 2α LᵀCL`, whose series is
/// summed by doubling, `Y ← Y + MᵀYM`, `M ← M²`. `α = √(‖F‖/‖F⁻¹‖)` balances the fastest and
/// slowest modes. Only matrix products and one LU: no eigen-decomposition. Returns `None` if
/// `F` is not stable enough for the series to converge within 40 doublings.
pub fn lyapunov_smith(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let f_inv = f.clone().lu().try_inverse()?;
    let alpha = (f.norm() / f_inv.norm()).sqrt();
    if !(alpha.is_finite() && alpha > 0.0) {
        return None;
    }
    let l = (f - &eye * alpha).lu().try_inverse()?;
    let mut m = (f + &eye * alpha) * &l;
    let mut y = l.transpose() * c * &l * (2.0 * alpha);
    for _ in 0..40 {
        let step = m.transpose() * &y * &m;
        let (ds, ys) = (step.norm(), y.norm());
        y += step;
        if !ds.is_finite() {
            return None;
        }
        if ds <= 1e-16 * ys {
            return Some((&y + y.transpose()) * 0.5);
        }
        m = &m * &m;
    }
    None
}

/// `FᵀY + YF + C = 0` by one LU solve of its Kronecker form `(I ⊗ Fᵀ + Fᵀ ⊗ I) vec Y = −vec C`:
/// O(n⁶) but exact to the conditioning of the equation, for refining cold solutions.
pub fn lyapunov_direct(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, CareError> {
    let n = f.nrows();
    let mut m = DMatrix::zeros(n * n, n * n);
    // vec is column-major: (FᵀY)_{ij} = Σ_k F_{ki} Y_{kj}, (YF)_{ij} = Σ_k Y_{ik} F_{kj}.
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for k in 0..n {
                m[(row, k + n * j)] += f[(k, i)];
                m[(row, i + n * k)] += f[(k, j)];
            }
        }
    }
    let rhs = DMatrix::from_column_slice(n * n, 1, (-c).as_slice());
    let y = m
        .lu()
        .solve(&rhs)
        .ok_or_else(|| CareError::Check("singular Lyapunov operator".into()))?;
    let y = DMatrix::from_column_slice(n, n, y.as_slice());
    Ok((&y + y.transpose()) * 0.5)
}

fn check_shapes(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), CareError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) || n == 0 {
        return Err(CareError::Shape(format!(
            "need A n×n, B n×m, Q n×n, R m×m; got A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    if a.iter()
        .chain(b.iter())
        .chain(q.iter())
        .chain(r.iter())
        .any(|v| !v.is_finite())
    {
        return Err(CareError::Shape("entries must be finite".into()));
    }
    for (name, m) in [("Q", q), ("R", r)] {
        // The equation holds only the symmetric part of Q and R: a non-symmetric one is a
        // mistake, and symmetrising it silently would report a residual of another problem.
        let asymmetry = (m - m.transpose()).norm();
        if asymmetry > SYMMETRY_TOLERANCE * m.norm() {
            return Err(CareError::Shape(format!(
                "{name} must be symmetric (‖{name} − {name}ᵀ‖ / ‖{name}‖ = {:.2e})",
                asymmetry / m.norm()
            )));
        }
    }
    Ok(())
}

struct Problem {
    a: DMatrix<f64>,
    q: DMatrix<f64>,
    g: DMatrix<f64>,
    rinv_bt: DMatrix<f64>,
    q_norm: f64,
}

impl Problem {
    fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<Self, CareError> {
        check_shapes(a, b, q, r)?;
        let r_sym = (r + r.transpose()) * 0.5;
        let chol = r_sym.cholesky().ok_or(CareError::RNotPositiveDefinite)?;
        let rinv_bt = chol.solve(&b.transpose());
        let g = b * &rinv_bt;
        let q_sym = (q + q.transpose()) * 0.5;
        Ok(Self {
            a: a.clone(),
            q_norm: q_sym.norm(),
            q: q_sym,
            g: (&g + g.transpose()) * 0.5,
            rinv_bt,
        })
    }

    fn residual(&self, x: &DMatrix<f64>) -> f64 {
        let xgx = x * &self.g * x;
        let res = self.a.transpose() * x + x * &self.a - &xgx + &self.q;
        res.norm() / self.q_norm.max(xgx.norm()).max(f64::MIN_POSITIVE)
    }

    fn closed_loop(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        &self.a - &self.g * x
    }

    /// One Newton–Kleinman step from a stabilising `x`; `exact` solves the Lyapunov equation
    /// directly (Kronecker up to `DIRECT_LYAPUNOV_MAX`, Bartels–Stewart above) rather than by
    /// the (faster, iterative) Smith doubling.
    fn kleinman(&self, x: &DMatrix<f64>, exact: bool) -> Result<DMatrix<f64>, CareError> {
        let f = self.closed_loop(x);
        let c = &self.q + x * &self.g * x;
        if exact && f.nrows() <= DIRECT_LYAPUNOV_MAX {
            lyapunov_direct(&f, &c)
        } else if exact {
            lyapunov_schur(&f, &c)
        } else {
            // Smith's doubling is several times faster than a Schur decomposition at the
            // controller's size; Bartels–Stewart remains for the rare non-converging case.
            lyapunov_smith(&f, &c).map_or_else(|| lyapunov_schur(&f, &c), Ok)
        }
    }

    fn finish(&self, x: DMatrix<f64>) -> Result<CareSolution, CareError> {
        let x = (&x + x.transpose()) * 0.5;
        let relative_residual = self.residual(&x);
        if relative_residual.is_nan() || relative_residual >= 1e-8 {
            return Err(CareError::Check(format!(
                "relative residual {relative_residual:.2e} ≥ 1e-8"
            )));
        }
        let n = x.nrows();
        let scale = x.norm().max(1.0);
        let shifted = &x + DMatrix::<f64>::identity(n, n) * (1e-9 * scale);
        if shifted.cholesky().is_none() {
            return Err(CareError::Check("X is not positive semidefinite".into()));
        }
        // Stability certificate (Lyapunov): with X > 0 and Q + XGX > 0, the CARE itself says
        // (A − GX)ᵀX + X(A − GX) = −(Q + XGX) < 0, so A − GX is stable. Otherwise look at the
        // eigenvalues (slower, but only for semidefinite X).
        let certified =
            x.clone().cholesky().is_some() && (&self.q + &x * &self.g * &x).cholesky().is_some();
        if !certified {
            let cl = self.closed_loop(&x).complex_eigenvalues();
            if cl.iter().any(|l| l.re >= 0.0) {
                return Err(CareError::Check("closed loop A − GX not stable".into()));
            }
        }
        Ok(CareSolution {
            k: &self.rinv_bt * &x,
            x,
            relative_residual,
        })
    }
}

/// Solves the CARE from scratch (sign function, then up to six Newton–Kleinman refinements
/// while they reduce the residual).
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<CareSolution, CareError> {
    let p = Problem::new(a, b, q, r)?;
    let n = a.nrows();
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(&p.a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&p.g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&p.q));
    h.view_mut((n, n), (n, n)).copy_from(&(-p.a.transpose()));
    let w = sign(h)?;
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let svd = lhs.svd(true, true);
    if svd.singular_values.min() < 1e-12 * svd.singular_values.max() {
        return Err(CareError::NotStabilisable);
    }
    let mut x = svd
        .solve(&rhs, 1e-14)
        .map_err(|e| CareError::Check(format!("least squares failed: {e}")))?;
    x = (&x + x.transpose()) * 0.5;
    // Refine: the sign function loses digits on ill-conditioned problems.
    for _ in 0..6 {
        if p.residual(&x) < 1e-13 {
            break;
        }
        match p.kleinman(&x, true) {
            Ok(next) if p.residual(&next) < p.residual(&x) => x = next,
            _ => break,
        }
    }
    p.finish(x)
}

/// The SDRE controller's size, solved on the stack (`care_fixed`); `None` for any other size
/// or wherever the general path must decide.
fn warm_at_controller_size(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    previous: &DMatrix<f64>,
    tolerance: f64,
) -> Option<CareSolution> {
    const N: usize = 12;
    const M: usize = 4;
    // Only the shapes: a non-finite entry makes the stack path fail (a NaN residual or a
    // failed factorisation), and the general path then names it.
    let shapes = a.shape() == (N, N) && b.shape() == (N, M) && q.shape() == (N, N);
    if !shapes || r.shape() != (M, M) || previous.shape() != (N, N) {
        return None;
    }
    let (x, k, relative_residual) = crate::care_fixed::warm::<N, M>(
        &a.fixed_view::<N, N>(0, 0).into_owned(),
        &b.fixed_view::<N, M>(0, 0).into_owned(),
        &q.fixed_view::<N, N>(0, 0).into_owned(),
        &r.fixed_view::<M, M>(0, 0).into_owned(),
        &previous.fixed_view::<N, N>(0, 0).into_owned(),
        tolerance,
    )?;
    Some(CareSolution {
        x: DMatrix::from_column_slice(N, N, x.as_slice()),
        k: DMatrix::from_column_slice(M, N, k.as_slice()),
        relative_residual,
    })
}

/// Where the warm path stops: a decade inside the 1e-8 acceptance of every solution.
const WARM_STOP: f64 = 1e-9;

/// Solves the CARE warm-started from `previous` (a stabilising solution of a nearby problem,
/// e.g. the last control frame): Newton–Kleinman steps until the relative residual is below
/// 1e-9; falls back to [`care`] if `previous` does not stabilise this problem.
pub fn care_warm(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    previous: &DMatrix<f64>,
) -> Result<CareSolution, CareError> {
    care_warm_to(a, b, q, r, previous, WARM_STOP)
}

/// [`care_warm`] stopping at a relative residual below `tolerance` (in (0, 0.01]) where the
/// controller's 12×4 fast path applies; elsewhere, and whenever that path cannot decide, the
/// general path's 1e-9 stop and 1e-8 acceptance (so a looser `tolerance` never loosens a
/// solution of another size).
pub fn care_warm_to(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    previous: &DMatrix<f64>,
    tolerance: f64,
) -> Result<CareSolution, CareError> {
    if !(tolerance > 0.0 && tolerance <= 1e-2) {
        return Err(CareError::Shape(format!(
            "tolerance {tolerance} is out of range (allowed: (0, 0.01])"
        )));
    }
    if let Some(sol) = warm_at_controller_size(a, b, q, r, previous, tolerance) {
        return Ok(sol);
    }
    let p = Problem::new(a, b, q, r)?;
    if previous.shape() != a.shape() {
        return care(a, b, q, r);
    }
    // A start that does not stabilise this problem shows up as a failed Lyapunov solve or a
    // rejected result; both fall back to the cold solve.
    let mut x = previous.clone();
    for _ in 0..6 {
        let Ok(next) = p.kleinman(&x, false) else {
            return care(a, b, q, r);
        };
        // Stop a decade inside the 1e-8 acceptance of `finish`.
        let done = p.residual(&next) < WARM_STOP;
        x = next;
        if done {
            break;
        }
    }
    p.finish(x).or_else(|_| care(a, b, q, r))
}
