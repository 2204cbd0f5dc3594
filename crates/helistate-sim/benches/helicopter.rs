//! Helicopter model cost. Targets (issue: helicopter model): one derivative ≤ 2 µs; 60 s of
//! open-loop flight at the 5 ms step ≥ 2000× real time.

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_sim::heli::integrate::DEFAULT_STEP;
use helistate_sim::heli::{Helicopter, HelicopterParams, TrimCondition};
use std::hint::black_box;

fn helicopter(c: &mut Criterion) {
    let h = Helicopter::new(HelicopterParams::builtin("a109").unwrap());
    let t = h
        .trim(TrimCondition {
            airspeed: 30.0,
            climb_rate: 0.0,
            sideslip: 0.0,
        })
        .unwrap();
    c.bench_function("helicopter/derivative", |b| {
        b.iter(|| h.derivative(black_box(&t.state), black_box(&t.controls)));
    });
    let mut g = c.benchmark_group("helicopter");
    g.sample_size(10);
    g.bench_function("open_loop_60s", |b| {
        b.iter(|| {
            let mut s = t.state;
            for _ in 0..(60.0 / DEFAULT_STEP) as usize {
                s = h.step(&s, &t.controls, DEFAULT_STEP);
            }
            black_box(s)
        });
    });
    g.finish();
}

criterion_group!(benches, helicopter);
criterion_main!(benches);
