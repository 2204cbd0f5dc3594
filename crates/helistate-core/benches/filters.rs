//! Per-step cost of the estimator: one propagation and each kind of update.
//! Targets (issue: attitude filter): propagate ≤ 300 ns, an update ≤ 500 ns.

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_core::{AttitudeConfig, AttitudeFilter};
use std::hint::black_box;

fn initialised() -> AttitudeFilter {
    let mut f = AttitudeFilter::new(AttitudeConfig::paper()).unwrap();
    f.update_inclinometers(0.0, 0.1, -0.05).unwrap();
    f.update_compass(0.0, 0.3).unwrap();
    f
}

fn attitude(c: &mut Criterion) {
    let mut g = c.benchmark_group("attitude");
    let mut f = initialised();
    let mut t = 0.0;
    g.bench_function("propagate", |b| {
        b.iter(|| {
            t += 0.01;
            f.propagate(black_box(t), black_box(&[0.1, -0.2, 0.05]))
                .unwrap();
        });
    });
    let mut f = initialised();
    g.bench_function("update_inclinometers", |b| {
        b.iter(|| {
            f.update_inclinometers(black_box(0.0), black_box(0.1), black_box(-0.05))
                .unwrap()
        });
    });
    let mut f = initialised();
    g.bench_function("update_compass", |b| {
        b.iter(|| f.update_compass(black_box(0.0), black_box(0.3)).unwrap());
    });
    let mut f = initialised();
    g.bench_function("update_roll", |b| {
        b.iter(|| f.update_roll(black_box(0.0), black_box(0.1)).unwrap());
    });
    g.finish();
}

criterion_group!(benches, attitude);
criterion_main!(benches);
