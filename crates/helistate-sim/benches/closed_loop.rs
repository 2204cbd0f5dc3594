//! The seed's paper scenario in closed loop (A109, 15 s, RK4 at 5 ms, IMU 100 Hz, SDRE at
//! 50 Hz with a Riccati solve every frame, both filters): one whole run per iteration, and
//! the dynamics alone over the same controls for the ratio. Target (issue: controller):
//! ≥ 200× real time on one core, i.e. ≤ 75 ms per 15 s run.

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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
