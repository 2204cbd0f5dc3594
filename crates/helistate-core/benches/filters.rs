//! Per-step cost of the estimator: one propagation and each kind of update.
//! Targets (issue: attitude filter): propagate ≤ 300 ns, an update ≤ 500 ns.

use criterion::{Criterion, criterion_group, criterion_main};
use helistate_core::position::{PositionConfig, PositionFilter};
use helistate_core::rotation::from_euler;
use helistate_core::{AttitudeConfig, AttitudeFilter, Navigator, NavigatorConfig};
use nalgebra::Matrix3;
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

fn position_filter<const N: usize>(c: &mut Criterion, name: &str, config: PositionConfig) {
    let mut g = c.benchmark_group(name);
    let q = from_euler(0.1, -0.05, 0.3);
    let f_hover = (q.inverse() * nalgebra::Vector3::new(0.0, 0.0, -9.80665)).into();
    let p_theta = Matrix3::identity() * 1e-6;
    let mut f = PositionFilter::<N>::new(config).unwrap();
    f.update_gps(0.0, &[0.0; 3], &q).unwrap();
    let mut t = 0.0;
    g.bench_function("propagate", |b| {
        b.iter(|| {
            t += 0.01;
            f.propagate(black_box(t), black_box(&f_hover), &q, &p_theta)
                .unwrap();
        });
    });
    let tg = t;
    g.bench_function("update_gps", |b| {
        b.iter(|| {
            f.update_gps(black_box(tg), black_box(&[0.01, 0.0, 0.0]), &q)
                .unwrap()
        });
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
    let mut t = 0.0;
    c.bench_function("navigator/imu_sample", |b| {
        b.iter(|| {
            t += 0.01;
            nav.gyro(black_box(t), black_box(&[0.01, -0.02, 0.005]))
                .unwrap();
            nav.accel(black_box(t), black_box(&[0.0, 0.0, -9.80665]))
                .unwrap();
        });
    });
}

criterion_group!(benches, attitude, position, navigator);
criterion_main!(benches);
