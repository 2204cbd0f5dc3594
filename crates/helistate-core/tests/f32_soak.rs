//! Ten million IMU steps of the f32 navigator (issue 18): 50 000 s (almost 14 h) at 200 Hz of
//! a vehicle turning at a constant 0.05 rad/s about a level yaw axis, with inclinometers and
//! compass at 50 Hz and GPS at 5 Hz, noisy. In single precision the quaternion must stay
//! normalised, both covariances symmetric and positive definite, and the filter on track.
use helistate_core::navigator::{Navigator, NavigatorConfig, Stream};
use helistate_core::rotation::{to_euler, wrap_angle};
use nalgebra::DMatrix;

const STEPS: u64 = 10_000_000;
const RATE: f64 = 200.0;
const YAW_RATE: f64 = 0.05;
const G: f64 = 9.806_65;

/// A deterministic uniform(−1, 1) sequence (64-bit LCG, top bits).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Symmetric to the last bit and positive definite (Cholesky in f64 of the f32 values).
fn symmetric_positive_definite(p: &DMatrix<f64>) -> bool {
    p == &p.transpose() && p.clone().cholesky().is_some()
}

#[test]
fn ten_million_f32_steps_keep_the_quaternion_unit_and_the_covariances_positive_definite() {
    let cfg = NavigatorConfig::paper();
    let mut nav = Navigator::<9, f32>::new(&cfg).unwrap();
    let mut noise = Noise(7);
    // Uniform white noise of the paper's standard deviations (what the configuration models):
    // gyro and accelerometer densities × √rate per sample, 0.01 rad, 0.07 m.
    let mut n = |sigma: f64| (noise.next() * sigma * 3f64.sqrt()) as f32;
    let root_rate = RATE.sqrt();
    let (sg, sa) = (
        cfg.attitude.gyro.rate_noise_density * root_rate,
        cfg.position.accel_noise_density * root_rate,
    );
    let (si, sc, sp) = (
        cfg.attitude.inclinometer_sigma,
        cfg.attitude.compass_sigma,
        cfg.position.gps_sigma,
    );
    let (mut worst_norm, mut worst_yaw, mut checks) = (0.0f64, 0.0f64, 0);
    for k in 0..STEPS {
        let t = k as f64 / RATE;
        let gyro = [n(sg), n(sg), (YAW_RATE as f32) + n(sg)];
        nav.gyro(t, &gyro).unwrap();
        nav.accel(t, &[n(sa), n(sa), -(G as f32) + n(sa)]).unwrap();
        if k % 4 == 0 {
            nav.inclinometers(t, n(si), n(si)).unwrap();
            nav.compass(t, wrap_angle(YAW_RATE * t) as f32 + n(sc))
                .unwrap();
        }
        if k % 40 == 0 {
            nav.gps(t, &[n(sp), n(sp), n(sp)]).unwrap();
        }
        while nav.next_event().is_some() {}
        if k % 100_000 == 99_999 {
            checks += 1;
            let o = nav.output().expect("initialised");
            let norm = f64::from(o.attitude.q.coords.norm());
            worst_norm = worst_norm.max((norm - 1.0).abs());
            let yaw = f64::from(to_euler(&o.attitude.q)[2]);
            worst_yaw = worst_yaw.max(wrap_angle(yaw - YAW_RATE * t).abs());
            let pa = nav.attitude_covariance().map(f64::from);
            let pp = nav.position_covariance().map(f64::from);
            let (pa, pp) = (
                DMatrix::from_column_slice(6, 6, pa.as_slice()),
                DMatrix::from_column_slice(9, 9, pp.as_slice()),
            );
            assert!(
                symmetric_positive_definite(&pa),
                "attitude covariance at t = {t}: {pa}"
            );
            assert!(
                symmetric_positive_definite(&pp),
                "position covariance at t = {t}: {pp}"
            );
            // On track: every position axis within 4σ of the truth (the origin).
            let r = o.position.expect("position").position;
            for i in 0..3 {
                let sigma = pp[(i, i)].sqrt();
                assert!(
                    f64::from(r[i]).abs() < 4.0 * sigma,
                    "t = {t}: {r} vs σ {sigma}"
                );
            }
        }
    }
    assert_eq!(checks, 100);
    // Measured: 6.0e-8 (half an f32 ulp of 1) and 1.89 mrad (the compass's σ is 10 mrad);
    // bounds 2× those.
    assert!(worst_norm < 1.2e-7, "quaternion norm off by {worst_norm}");
    assert!(worst_yaw < 3.8e-3, "yaw error {worst_yaw} rad");
    let incl = nav.sensor_counters(Stream::Inclinometer);
    let gps = nav.sensor_counters(Stream::Gps);
    assert!(incl.accepted as f64 > 0.99 * (STEPS / 4) as f64, "{incl:?}");
    assert!(gps.accepted as f64 > 0.99 * (STEPS / 40) as f64, "{gps:?}");
    assert_eq!(nav.health().resets, 0);
}
