//! The pure-Rust CARE solver against two published documentation examples (values in the tests); random
//! systems are compared with SciPy in tests/test_care.py.

use helistate_sim::care::{CareError, care, care_warm};
use nalgebra::DMatrix;

/// A seeded uniform stream on [−0.5, 0.5) (a 64-bit LCG, Knuth's MMIX constants).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn published_example_one() {
    // A = [[−3, 2], [1, 1]], B = [0; 1], Q = CᵀC with C = [1, −1], R = 3.
    let a = DMatrix::from_row_slice(2, 2, &[-3.0, 2.0, 1.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
    let q = c.transpose() * &c;
    let r = DMatrix::from_element(1, 1, 3.0);
    let s = care(&a, &b, &q, &r).unwrap();
    let x = [[0.5895, 1.8216], [1.8216, 8.8188]];
    for (i, row) in x.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            assert!(close(s.x[(i, j)], v, 1e-4), "X = {}", s.x);
        }
    }
    assert!(close(s.k[(0, 0)], 0.6072, 1e-4) && close(s.k[(0, 1)], 2.9396, 1e-4));
    let mut eig: Vec<f64> = (&a - &b * &s.k)
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .collect();
    eig.sort_by(f64::total_cmp);
    assert!(
        close(eig[0], -3.5026, 1e-4) && close(eig[1], -1.4370, 1e-4),
        "{eig:?}"
    );
    assert!(s.relative_residual < 1e-12);
}

#[test]
fn published_example_two() {
    // A = [[−15, 1], [0.5, 5]], B = [0; 5], Q = qᵀq with q = [5, −0.5], R = 1.5.
    let a = DMatrix::from_row_slice(2, 2, &[-15.0, 1.0, 0.5, 5.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 5.0]);
    let qv = DMatrix::from_row_slice(1, 2, &[5.0, -0.5]);
    let q = qv.transpose() * &qv;
    let r = DMatrix::from_element(1, 1, 1.5);
    let s = care(&a, &b, &q, &r).unwrap();
    let x = [[0.82854, -0.06766], [-0.06766, 0.61126]];
    for (i, row) in x.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            assert!(close(s.x[(i, j)], v, 1e-5), "X = {}", s.x);
        }
    }
    assert!(close(s.k[(0, 0)], -0.22552, 1e-5) && close(s.k[(0, 1)], 2.03752, 1e-5));
    // Warm start from a perturbed solution converges to the same X.
    let w = care_warm(&a, &b, &q, &r, &(&s.x * 1.05)).unwrap();
    assert!((&w.x - &s.x).norm() < 1e-10);
}

#[test]
fn a_non_stabilisable_pair_is_a_clear_error() {
    // The unstable mode (eigenvalue +1) is not reachable from B.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let e = care(&a, &b, &q, &r).unwrap_err();
    assert!(
        matches!(e, CareError::NotStabilisable | CareError::Check(_)),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("care:"));
    let bad_r = DMatrix::from_element(1, 1, -1.0);
    assert_eq!(
        care(&a, &b, &q, &bad_r).unwrap_err(),
        CareError::RNotPositiveDefinite
    );
    assert!(matches!(
        care(&a, &b, &DMatrix::identity(3, 3), &r),
        Err(CareError::Shape(_))
    ));
}

#[test]
fn schur_and_direct_lyapunov_solvers_agree() {
    use helistate_sim::care::{lyapunov_direct, lyapunov_schur};
    // A stable matrix with a complex eigenvalue pair and real ones.
    let f = DMatrix::from_row_slice(
        4,
        4,
        &[
            -1.0, 3.0, 0.2, 0.0, -3.0, -1.0, 0.0, 0.5, 0.1, 0.0, -2.0, 0.0, 0.0, -0.4, 1.0, -0.5,
        ],
    );
    let c = DMatrix::from_row_slice(
        4,
        4,
        &[
            2.0, 0.1, 0.0, 0.3, 0.1, 1.0, 0.2, 0.0, 0.0, 0.2, 3.0, 0.1, 0.3, 0.0, 0.1, 1.5,
        ],
    );
    let y = lyapunov_direct(&f, &c).unwrap();
    assert!((f.transpose() * &y + &y * &f + &c).norm() < 1e-12 * c.norm());
    let s = lyapunov_schur(&f, &c).unwrap();
    assert!((&s - &y).norm() < 1e-10 * y.norm(), "{s} vs {y}");
    // And on larger random stable matrices (shifted left of their spectral abscissa).
    let mut rnd = uniform(12345);
    for n in [3usize, 7, 14] {
        let mut f = DMatrix::from_fn(n, n, |_, _| rnd() * 4.0);
        let shift = f
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::MIN, f64::max)
            + 0.5;
        f -= DMatrix::identity(n, n) * shift;
        let g = DMatrix::from_fn(n, n, |_, _| rnd());
        let c = &g * g.transpose();
        let y = lyapunov_direct(&f, &c).unwrap();
        let s = lyapunov_schur(&f, &c).unwrap();
        assert!((&s - &y).norm() < 1e-9 * y.norm(), "n = {n}");
    }
}

/// A stabilisable random 12×4 system (the controller's size, where the stack path applies),
/// with a nearby second problem 1 % away, as consecutive control frames are.
fn controller_sized() -> [DMatrix<f64>; 5] {
    let mut next = uniform(11);
    let a = DMatrix::from_fn(12, 12, |_, _| next());
    let b = DMatrix::from_fn(12, 4, |_, _| next());
    let nudge = DMatrix::from_fn(12, 12, |_, _| 0.01 * next());
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(12, |i, _| 1.0 + i as f64));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(4, |i, _| 0.5 + i as f64));
    [a, b, q, r, nudge]
}

/// The controller-size stack path agrees with the cold solve to the accuracy its residual
/// promises, and a looser tolerance is honoured exactly: the residual reported is below it and
/// the solution within it of the accurate one.
#[test]
fn the_controller_size_path_agrees_with_the_cold_solve() {
    use helistate_sim::care::care_warm_to;
    let [a, b, q, r, nudge] = controller_sized();
    let first = care(&a, &b, &q, &r).unwrap();
    let a2 = &a + &nudge;
    let cold = care(&a2, &b, &q, &r).unwrap();
    let warm = care_warm(&a2, &b, &q, &r, &first.x).unwrap();
    assert!(warm.relative_residual < 1e-9, "{}", warm.relative_residual);
    let rel = |x: &DMatrix<f64>| (x - &cold.x).norm() / cold.x.norm();
    // Measured: 3.2e-10.
    assert!(rel(&warm.x) < 6.4e-10, "{}", rel(&warm.x));
    let loose = care_warm_to(&a2, &b, &q, &r, &first.x, 1e-4).unwrap();
    assert!(loose.relative_residual < 1e-4);
    // Measured: residual 1.0e-5 (one Newton–Kleinman step), X within 1.6e-5 of the cold one.
    assert!(rel(&loose.x) < 3.2e-5, "{}", rel(&loose.x));
    assert!(
        matches!(
            care_warm_to(&a2, &b, &q, &r, &first.x, 0.5),
            Err(CareError::Shape(_))
        ),
        "a tolerance above 0.01 is refused"
    );
}
