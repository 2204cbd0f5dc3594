//! One CARE solve at the SDRE controller's size (n = 14, m = 4): cold (sign function and
//! refinement) and warm (Newton–Kleinman from a nearby solution, as from the previous control
//! frame). Target (issue: controller): ≤ 50 µs per solve.

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_sim::care::{care, care_warm};
use nalgebra::DMatrix;
use std::hint::black_box;

fn system(
    n: usize,
    m: usize,
    seed: u64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut x = seed;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let a = DMatrix::from_fn(n, n, |_, _| next());
    let b = DMatrix::from_fn(n, m, |_, _| next());
    let q = DMatrix::from_diagonal_element(n, n, 1.0);
    let r = DMatrix::from_diagonal_element(m, m, 0.5);
    (a, b, q, r)
}

fn bench(c: &mut Criterion) {
    let (a, b, q, r) = system(14, 4, 7);
    let x0 = care(&a, &b, &q, &r).unwrap().x;
    // The next frame's problem: the state-dependent A moved by 1 %.
    let a2 = &a * 1.01;
    c.bench_function("care/cold_14x4", |bch| {
        bch.iter(|| care(black_box(&a2), &b, &q, &r).unwrap())
    });
    c.bench_function("care/warm_14x4", |bch| {
        bch.iter(|| care_warm(black_box(&a2), &b, &q, &r, &x0).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
