//! The paper's scenario in closed loop (A109, 15 s, RK4 at 5 ms, IMU 100 Hz, SDRE at
//! 50 Hz, both filters): one whole run per iteration, with
//! truth feedback beside it, and with the secant factorisation (four linearisations per
//! frame). Target (issue: campaigns): ≥ 600× real time on one core, i.e. ≤ 25 ms per 15 s
//! run, for the default controller (frozen Jacobian, a solve every third frame to 1e-4).

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_sim::closed_loop::{Feedback, Scenario, simulate};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sc = Scenario::paper("a109").unwrap();
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(20);
    for fb in [Feedback::Filter, Feedback::Truth] {
        g.bench_function(format!("paper_a109_15s_{}", fb.name()), |b| {
            b.iter(|| simulate(black_box(&sc), fb, 0).unwrap())
        });
    }
    let mut secant = sc.clone();
    secant.controller.factorisation = helistate_sim::sdre::Factorisation::Secant;
    g.bench_function("paper_a109_15s_filter_secant", |b| {
        b.iter(|| simulate(black_box(&secant), Feedback::Filter, 0).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
