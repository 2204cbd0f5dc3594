//! One CARE solve at the SDRE controller's size (n = 12, m = 4) on the controller's own
//! problem: the A109's regulator model in the paper's manoeuvre (θ 20°, φ −30°), cold (sign
//! function and refinement) and warm from the previous frame's solution (20 ms earlier).
//! Target (issue: campaigns): ≤ 15 µs per warm solve as the controller runs it (to its
//! `riccati_tolerance`). A random system of the same size is timed
//! beside it for comparison with earlier figures.

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_sim::care::{care, care_warm, care_warm_to};
use helistate_sim::closed_loop::{Feedback, Scenario, simulate};
use helistate_sim::heli::{Helicopter, State};
use helistate_sim::sdre::Sdre;
use nalgebra::{DMatrix, Quaternion, UnitQuaternion, Vector3};
use std::hint::black_box;

fn state_at(record: &helistate_sim::closed_loop::Record, k: usize) -> (State, [f64; 4]) {
    let q = record.quaternion[k];
    let attitude = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    let v = Vector3::from(record.velocity[k]);
    let s = State {
        position: Vector3::from(record.position[k]),
        velocity: attitude.inverse() * v,
        attitude,
        rates: Vector3::from(record.rates[k]),
    };
    (s, record.controls[k])
}

fn bench(c: &mut Criterion) {
    let sc = Scenario::paper("a109").unwrap();
    let run = simulate(&sc, Feedback::Truth, 0).unwrap();
    let heli = Helicopter::new(sc.vehicle.clone());
    let trim = heli
        .trim(helistate_sim::heli::TrimCondition {
            airspeed: 0.0,
            climb_rate: 0.0,
            sideslip: 0.0,
        })
        .unwrap();
    let ctl = Sdre::new(&trim);
    let (q, r) = ctl.weights();
    // Two consecutive control frames (2 IMU samples apart) at t = 8 s.
    let (s0, u0) = state_at(&run.record, 800);
    let (s1, u1) = state_at(&run.record, 802);
    let (a0, b0) = Sdre::jacobians(&heli, &s0, &u0);
    let (a1, b1) = Sdre::jacobians(&heli, &s1, &u1);
    let x0 = care(&a0, &b0, q, r).unwrap().x;
    c.bench_function("care/sdre_cold_12x4", |bch| {
        bch.iter(|| care(black_box(&a1), &b1, q, r).unwrap())
    });
    c.bench_function("care/sdre_warm_12x4", |bch| {
        bch.iter(|| care_warm(black_box(&a1), &b1, q, r, &x0).unwrap())
    });
    // As the controller solves it: to its `riccati_tolerance` (default 1e-4).
    let tolerance = helistate_sim::sdre::SdreSpec::default().riccati_tolerance;
    c.bench_function("care/sdre_warm_12x4_controller_tolerance", |bch| {
        bch.iter(|| care_warm_to(black_box(&a1), &b1, q, r, &x0, tolerance).unwrap())
    });
    let mut x = 7u64;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let a = DMatrix::from_fn(12, 12, |_, _| next());
    let b = DMatrix::from_fn(12, 4, |_, _| next());
    let qr = DMatrix::from_diagonal_element(12, 12, 1.0);
    let rr = DMatrix::from_diagonal_element(4, 4, 0.5);
    let xr = care(&a, &b, &qr, &rr).unwrap().x;
    let a2 = &a * 1.01;
    c.bench_function("care/random_warm_12x4", |bch| {
        bch.iter(|| care_warm(black_box(&a2), &b, &qr, &rr, &xr).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
