//! Per-step cost of the estimator: one propagation and each kind of update, each measured on
//! a copy of a filter at its operating point (60 s of 100 Hz propagation with its aiding), so
//! the covariance is neither fresh nor grown without bound.
//! Targets (issue: attitude filter): propagate ≤ 300 ns, an update ≤ 500 ns.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use helistate_core::position::{PositionConfig, PositionFilter};
use helistate_core::rotation::from_euler;
use helistate_core::{AttitudeConfig, AttitudeFilter, Navigator, NavigatorConfig};
use nalgebra::Matrix3;
use std::hint::black_box;

const T_END: f64 = 60.0;
const GYRO: [f64; 3] = [0.1, -0.2, 0.05];

fn attitude_at_operating_point() -> AttitudeFilter {
    let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
    f.update_inclinometers(0.0, 0.1, -0.05).unwrap();
    f.update_compass(0.0, 0.3).unwrap();
    for k in 1..=6000 {
        let t = f64::from(k) * 0.01;
        f.propagate(t, &GYRO).unwrap();
        if k % 10 == 0 {
            let e = f.euler().unwrap();
            f.update_inclinometers(t, e[0], e[1]).unwrap();
            f.update_compass(t, e[2]).unwrap();
        }
    }
    f
}

fn attitude(c: &mut Criterion) {
    let f0 = attitude_at_operating_point();
    let e = f0.euler().unwrap();
    let mut g = c.benchmark_group("attitude");
    let small = BatchSize::SmallInput;
    g.bench_function("propagate", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| f.propagate(black_box(T_END + 0.01), &GYRO).unwrap(),
            small,
        );
    });
    g.bench_function("update_inclinometers", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| {
                f.update_inclinometers(T_END, black_box(e[0]), e[1])
                    .unwrap()
            },
            small,
        );
    });
    g.bench_function("update_compass", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| f.update_compass(T_END, black_box(e[2])).unwrap(),
            small,
        );
    });
    g.bench_function("update_roll", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| f.update_roll(T_END, black_box(e[0])).unwrap(),
            small,
        );
    });
    g.finish();
}

fn position_filter<const N: usize>(c: &mut Criterion, name: &str, config: PositionConfig) {
    let q = from_euler(0.1, -0.05, 0.3);
    let f_hover = (q.inverse() * nalgebra::Vector3::new(0.0, 0.0, -9.80665)).into();
    let p_theta = Matrix3::identity() * 2e-6;
    let mut f0 = PositionFilter::<N>::new(config).unwrap();
    f0.update_gps(0.0, &[0.0; 3], &q).unwrap();
    for k in 1..=6000 {
        let t = f64::from(k) * 0.01;
        f0.propagate(t, &f_hover, &q, &p_theta).unwrap();
        if k % 20 == 0 {
            f0.update_gps(t, &[0.0; 3], &q).unwrap();
        }
    }
    let mut g = c.benchmark_group(name);
    let small = BatchSize::SmallInput;
    g.bench_function("propagate", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| {
                f.propagate(black_box(T_END + 0.01), &f_hover, &q, &p_theta)
                    .unwrap()
            },
            small,
        );
    });
    g.bench_function("update_gps", |b| {
        b.iter_batched_ref(
            || f0.clone(),
            |f| {
                f.update_gps(T_END, black_box(&[0.01, 0.0, 0.0]), &q)
                    .unwrap()
            },
            small,
        );
    });
    g.finish();
}

fn position(c: &mut Criterion) {
    let decoupled = PositionConfig {
        attitude_coupling_time: 0.0,
        ..PositionConfig::paper()
    };
    position_filter::<6>(c, "position6_decoupled", decoupled);
    position_filter::<9>(c, "position9_coupled", PositionConfig::paper());
}

/// One IMU sample (gyro + accelerometer) through the whole Navigator, default configuration.
fn navigator(c: &mut Criterion) {
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    nav.inclinometers(0.0, 0.0, 0.0).unwrap();
    nav.compass(0.0, 0.0).unwrap();
    nav.gps(0.0, &[0.0; 3]).unwrap();
    for k in 1..=6000 {
        let t = f64::from(k) * 0.01;
        nav.gyro(t, &[0.01, -0.02, 0.005]).unwrap();
        nav.accel(t, &[0.0, 0.0, -9.80665]).unwrap();
        if k % 10 == 0 {
            nav.inclinometers(t, 0.0, 0.0).unwrap();
            nav.compass(t, 0.0).unwrap();
        }
        if k % 20 == 0 {
            nav.gps(t, &[0.0; 3]).unwrap();
        }
    }
    c.bench_function("navigator/imu_sample", |b| {
        b.iter_batched_ref(
            || nav.clone(),
            |n| {
                n.gyro(T_END + 0.01, black_box(&[0.01, -0.02, 0.005]))
                    .unwrap();
                n.accel(T_END + 0.01, black_box(&[0.0, 0.0, -9.80665]))
                    .unwrap();
            },
            BatchSize::SmallInput,
        );
    });
}

criterion_group!(benches, attitude, position, navigator);
criterion_main!(benches);
