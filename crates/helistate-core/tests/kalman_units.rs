//! The sequential scalar update against the stacked Joseph-form update it replaces: the same
//! posterior, the same NIS and gate decision.

use helistate_core::kalman::{UpdateOutcome, update, update_sequential, update_sequential_block};
use nalgebra::{SMatrix, SVector};

fn case<const N: usize, const M: usize>(
    seed: u64,
) -> (
    SMatrix<f64, N, N>,
    SMatrix<f64, M, N>,
    SVector<f64, M>,
    SVector<f64, M>,
) {
    // A deterministic, well-conditioned P = L Lᵀ + I/10, a dense H, distinct noises.
    let f = |i: usize, j: usize, k: u64| {
        ((i as u64 * 7 + j as u64 * 13 + k * 29) % 17) as f64 / 17.0 - 0.5
    };
    let l = SMatrix::<f64, N, N>::from_fn(|i, j| f(i, j, seed));
    let p = l * l.transpose() + SMatrix::<f64, N, N>::identity() * 0.1;
    let h = SMatrix::<f64, M, N>::from_fn(|i, j| f(i + 3, j, seed + 1));
    let r = SVector::<f64, M>::from_fn(|i, _| 0.05 + 0.1 * i as f64);
    let y = SVector::<f64, M>::from_fn(|i, _| 0.2 * f(i, 1, seed + 2));
    (p, h, r, y)
}

fn agree<const N: usize, const M: usize>(seed: u64) {
    let (p0, h, r, y) = case::<N, M>(seed);
    let mut pa = p0;
    let a = update(
        &mut pa,
        &h,
        &SMatrix::<f64, M, M>::from_diagonal(&r),
        &y,
        f64::INFINITY,
    );
    let mut pb = p0;
    let b = update_sequential(&mut pb, &h, &r, &y, f64::INFINITY);
    assert_eq!(a.report.outcome, UpdateOutcome::Accepted);
    assert_eq!(b.report.outcome, UpdateOutcome::Accepted);
    assert!((a.report.nis - b.report.nis).abs() < 1e-12 * a.report.nis.max(1.0));
    let (da, db) = (a.dx.unwrap(), b.dx.unwrap());
    assert!((da - db).norm() < 1e-12 * da.norm().max(1e-3), "{da} {db}");
    assert!((pa - pb).norm() < 1e-12 * pa.norm(), "{}", (pa - pb).norm());
    assert_eq!(pb, pb.transpose(), "symmetric to the last bit");
    // The gate decides on the stacked NIS, as before.
    let mut pc = p0;
    let c = update_sequential(&mut pc, &h, &r, &y, 0.5 * a.report.nis);
    assert_eq!(c.report.outcome, UpdateOutcome::RejectedByGate);
    assert_eq!(pc, p0, "a rejected measurement leaves P alone");
}

/// The block form with `H = [0, h, 0]` against the dense sequential update with that `H`
/// written out: the same posterior to the last bits.
fn block_agrees<const N: usize, const M: usize, const K: usize>(seed: u64, offset: usize) {
    let (p0, dense_h, r, y) = case::<N, M>(seed);
    let h = dense_h.fixed_view::<M, K>(0, 0).into_owned();
    let mut embedded = SMatrix::<f64, M, N>::zeros();
    embedded.fixed_view_mut::<M, K>(0, offset).copy_from(&h);
    let (mut pa, mut pb) = (p0, p0);
    let a = update_sequential(&mut pa, &embedded, &r, &y, f64::INFINITY);
    let b = update_sequential_block(&mut pb, &h, offset, &r, &y, f64::INFINITY);
    assert_eq!(b.report.outcome, UpdateOutcome::Accepted);
    assert!((a.report.nis - b.report.nis).abs() < 1e-13 * a.report.nis.max(1.0));
    assert!((a.dx.unwrap() - b.dx.unwrap()).norm() < 1e-13 * a.dx.unwrap().norm().max(1e-3));
    assert!((pa - pb).norm() < 1e-13 * pa.norm(), "{}", (pa - pb).norm());
    assert_eq!(pb, pb.transpose());
}

#[test]
fn the_block_update_equals_the_dense_one() {
    for seed in 0..5 {
        block_agrees::<6, 1, 3>(seed, 0);
        block_agrees::<6, 2, 3>(seed, 0);
        block_agrees::<9, 3, 3>(seed, 0);
        block_agrees::<9, 3, 3>(seed, 3);
        block_agrees::<9, 3, 3>(seed, 6);
    }
}

#[test]
fn sequential_equals_stacked_for_every_shape_the_filters_use() {
    for seed in 0..5 {
        agree::<6, 1>(seed);
        agree::<6, 2>(seed);
        agree::<6, 3>(seed);
        agree::<9, 3>(seed);
    }
}

/// σ from a variance: round-off below zero is 0, a NaN stays NaN (it was reported as 0, a
/// certain estimate, when a covariance broke).
#[test]
fn standard_deviation_keeps_nan() {
    use helistate_core::kalman::standard_deviation;
    assert_eq!(standard_deviation(4.0), 2.0);
    assert_eq!(standard_deviation(-1e-18), 0.0);
    assert!(standard_deviation(f64::NAN).is_nan());
    assert_eq!(standard_deviation(f64::INFINITY), f64::INFINITY);
}

#[test]
fn a_block_beyond_the_state_is_refused_not_a_panic() {
    let (p0, dense_h, r, y) = case::<9, 3>(0);
    let h = dense_h.fixed_view::<3, 3>(0, 0).into_owned();
    for offset in [7, 9, usize::MAX] {
        let mut p = p0;
        let c = update_sequential_block(&mut p, &h, offset, &r, &y, f64::INFINITY);
        assert_eq!(c.report.outcome, UpdateOutcome::Singular);
        assert!(c.dx.is_none());
        assert_eq!(p, p0);
    }
}
