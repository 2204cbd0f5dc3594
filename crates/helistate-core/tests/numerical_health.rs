//! No silent garbage (issue 16): finite but absurd inputs are errors naming the sample, the
//! configuration refuses values whose squares overflow the covariance, stamps of a large
//! epoch keep their resolution, and dead reckoning holds across an IMU gap.

use helistate_core::error::{ErrorKind, MAX_TIME};
use helistate_core::kalman::{UpdateReport, is_healthy_covariance, validate_covariance};
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, PositionState, Stream,
};
use helistate_core::{Navigator, NavigatorConfig};
use nalgebra::{Matrix3, Matrix6};

const G: f64 = 9.806_65;

#[derive(Default)]
struct Rows {
    quaternion: Vec<[f64; 4]>,
    dead_reckoning: Vec<[f64; 4]>,
    position: Vec<[f64; 3]>,
    dead_reckoning_position: Vec<[f64; 3]>,
}

impl NavigationSink<9> for Rows {
    fn estimate(
        &mut self,
        _k: usize,
        _t: f64,
        a: &AttitudeState<'_>,
        p: Option<&PositionState<'_, 9>>,
    ) {
        self.quaternion.push(a.quaternion);
        self.dead_reckoning.push(a.dead_reckoning);
        if let Some(p) = p {
            self.position.push(p.position);
            self.dead_reckoning_position.push(p.dead_reckoning_position);
        }
    }
    fn aiding(&mut self, _stream: Stream, _j: usize, _r: &UpdateReport) {}
}

/// A 10 s hover at 100 Hz with a slow yaw: IMU at every 0.01 s, inclinometer and compass at
/// 10 Hz, GPS at 5 Hz; times offset by `t0`.
struct Hover {
    imu_t: Vec<f64>,
    gyro: Vec<[f64; 3]>,
    accel: Vec<[f64; 3]>,
    aiding_t: Vec<f64>,
    tilt: Vec<[f64; 2]>,
    yaw: Vec<f64>,
    gps_t: Vec<f64>,
    gps: Vec<[f64; 3]>,
}

fn hover(t0: f64) -> Hover {
    let mut h = Hover {
        imu_t: vec![],
        gyro: vec![],
        accel: vec![],
        aiding_t: vec![],
        tilt: vec![],
        yaw: vec![],
        gps_t: vec![],
        gps: vec![],
    };
    for k in 0..1000 {
        let t = f64::from(k) * 0.01;
        h.imu_t.push(t0 + t);
        h.gyro.push([0.0, 0.0, 0.05]);
        h.accel.push([0.0, 0.0, -G]);
        if k % 10 == 0 {
            h.aiding_t.push(t0 + t);
            h.tilt.push([0.0, 0.0]);
            h.yaw.push(0.05 * t);
        }
        if k % 20 == 0 {
            h.gps_t.push(t0 + t);
            h.gps.push([0.0, 0.0, -10.0]);
        }
    }
    h
}

fn inputs(h: &Hover) -> NavigationInputs<'_> {
    NavigationInputs {
        gyro_t: &h.imu_t,
        gyro: &h.gyro,
        accel_t: &h.imu_t,
        accel: &h.accel,
        inclinometer_t: &h.aiding_t,
        inclinometer: &h.tilt,
        compass_t: &h.aiding_t,
        compass: &h.yaw,
        gps_t: &h.gps_t,
        gps: &h.gps,
        ..NavigationInputs::default()
    }
}

fn run(h: &Hover) -> helistate_core::Result<Rows> {
    let mut rows = Rows::default();
    batch::run(&NavigatorConfig::paper(), &inputs(h), &mut rows)?;
    Ok(rows)
}

#[test]
fn a_reading_beyond_the_sensor_range_is_an_error_naming_the_sample() {
    // The reproducers: one gyro sample of 1e160 rad/s, one accelerometer of 1e200
    // m/s²; both used to run the state to NaN without a word.
    let mut h = hover(0.0);
    h.gyro[500][0] = 1e160;
    let e = run(&h).err().expect("refused");
    assert_eq!((e.field, e.index), ("gyro", Some(500)));
    assert!(matches!(
        e.kind,
        ErrorKind::AboveLimit { setting: "max_gyro_rate", limit, .. } if limit == 70.0
    ));
    assert!(
        e.to_string().contains("1e160 exceeds max_gyro_rate = 70"),
        "{e}"
    );

    let mut h = hover(0.0);
    h.accel[321][2] = -1e200;
    let e = run(&h).err().expect("refused");
    assert_eq!((e.field, e.index), ("accel", Some(321)));
    assert!(matches!(
        e.kind,
        ErrorKind::AboveLimit {
            setting: "max_specific_force",
            ..
        }
    ));
    // Just inside the range is a reading like any other.
    let mut h = hover(0.0);
    h.gyro[500][0] = 69.9;
    assert!(run(&h).is_ok());
}

#[test]
fn the_limits_are_the_configuration_s() {
    let mut cfg = NavigatorConfig::paper();
    cfg.attitude.max_gyro_rate = 2.2;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    nav.gyro(0.0, &[2.1, 0.0, 0.0]).unwrap();
    let e = nav.gyro(0.01, &[0.0, -2.3, 0.0]).unwrap_err();
    assert_eq!(e.field, "gyro");
    cfg.position.max_specific_force = 20.0;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    let e = nav.accel(0.0, &[0.0, 0.0, -20.5]).unwrap_err();
    assert_eq!(e.field, "accel");
}

#[test]
fn stamps_beyond_two_to_the_32_seconds_are_refused() {
    // A jump of 1e100 s and stamps offset by 1e16 s (where f64 resolves 2 s): refused with the
    // stream and the index, rather than run with a zero quaternion or 97 of 101 fixes
    // rejected.
    let mut h = hover(0.0);
    for t in &mut h.imu_t[600..] {
        *t += 1e100;
    }
    let e = run(&h).err().expect("refused");
    assert_eq!((e.field, e.index), ("gyro_t", Some(600)));
    assert!(matches!(e.kind, ErrorKind::TimeTooLarge { .. }));
    let e = run(&hover(1e16)).err().expect("refused");
    assert_eq!((e.field, e.index), ("gyro_t", Some(0)));
    assert!(e.to_string().contains("1e16 s is beyond 2^32 s"), "{e}");
    // The bound itself is accepted, one step past it is not.
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    assert!(nav.gyro(MAX_TIME, &[0.0; 3]).is_ok());
    let past = f64::from_bits(MAX_TIME.to_bits() + 1);
    assert!(nav.gyro(past, &[0.0; 3]).is_err());
    assert!(nav.compass(-past, 0.0).is_err());
}

#[test]
fn a_unix_epoch_gives_the_estimates_of_stamps_from_zero() {
    // 1.7e9 s (UNIX time): stamps resolve 2.4e-7 s there. Times are relative to the first
    // sample inside, so the estimates match those of the same hover stamped from 0 to what
    // that resolution does to the steps: at 0.05 rad/s, 2.4e-7 s of stamp is 1.2e-8 rad of
    // yaw. Measured: 4.1e-9 in the quaternion, 0 m in position; bounds at that one step's
    // worth.
    let (a, b) = (run(&hover(0.0)).unwrap(), run(&hover(1.7e9)).unwrap());
    assert_eq!(a.quaternion.len(), b.quaternion.len());
    assert_eq!(a.position.len(), b.position.len());
    let dq = a
        .quaternion
        .iter()
        .zip(&b.quaternion)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max);
    let dp = a
        .position
        .iter()
        .zip(&b.position)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max);
    eprintln!("UNIX epoch against 0: quaternion {dq:e}, position {dp:e} m");
    assert!(!a.position.is_empty());
    assert!(dq < 1.2e-8 && dp < 1e-8, "{dq:e} {dp:e}");
}

#[test]
fn dead_reckoning_holds_across_an_imu_gap() {
    // A 2 s gap in the IMU (max_imu_gap 0.25 s) at a yaw rate of 0.05 rad/s. The filters
    // restart from aiding; dead reckoning has no aiding, so it must not spin the last rate
    // over the gap (that adds 0.1 rad of yaw, or 5e98 rad for the 1e100 s jump):
    // it turns by the rate over the samples only.
    let mut h = hover(0.0);
    for t in &mut h.imu_t[500..] {
        *t += 2.0;
    }
    // And a steady 0.5 m/s² forward, which dead reckoning would carry 1 m over the gap.
    for a in &mut h.accel {
        a[0] = 0.5;
    }
    let rows = run(&h).unwrap();
    let dr = &rows.dead_reckoning_position;
    let k = rows.position.len() - (1000 - 500); // the first row after the gap
    let across = (0..3)
        .map(|i| (dr[k][i] - dr[k - 1][i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let before = (0..3)
        .map(|i| (dr[k - 1][i] - dr[k - 2][i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        across < 2.0 * before + 1e-9,
        "moved {across} m across the gap, {before} m a step before"
    );
    assert!(
        before > 0.01,
        "dead reckoning must integrate between the gaps: {before} m"
    );
    let yaw = |q: &[f64; 4]| 2.0 * q[2].atan2(q[3]);
    let first = yaw(&rows.dead_reckoning[0]);
    let last = yaw(rows.dead_reckoning.last().unwrap());
    // 999 steps of 0.01 s at 0.05 rad/s, less the gap step.
    let expected = 0.05 * 0.01 * 998.0;
    assert!(
        (last - first - expected).abs() < 1e-9,
        "turned {} rad, expected {expected}",
        last - first
    );
}

#[test]
fn configuration_values_whose_squares_overflow_are_refused() {
    // The issue's: gps_sigma 1e200 (σ² = ∞, every fix "singular"), initial_bias_sigma 1e200,
    // initial_bias 1e300, attitude_coupling_time 1e-300 (position σ 4e145).
    type Case = (&'static str, fn(&mut NavigatorConfig));
    let cases: [Case; 9] = [
        ("gps_sigma", |c| c.position.gps_sigma = 1e200),
        ("gps_vertical_sigma", |c| {
            c.position.gps_vertical_sigma = 2e4
        }),
        ("initial_bias_sigma", |c| {
            c.attitude.initial_bias_sigma = 1e200
        }),
        ("initial_bias", |c| c.attitude.initial_bias[1] = 1e300),
        ("attitude_coupling_time", |c| {
            c.position.attitude_coupling_time = 1e-300;
        }),
        ("accel_noise_density", |c| {
            c.position.accel_noise_density = 1e160
        }),
        ("gyro_rate_noise_density", |c| {
            c.attitude.gyro.rate_noise_density = 2.0
        }),
        ("max_imu_gap", |c| c.max_imu_gap = 1e300),
        ("max_specific_force", |c| {
            c.position.max_specific_force = 1.0
        }),
    ];
    for (field, set) in cases {
        let mut c = NavigatorConfig::paper();
        set(&mut c);
        let e = c.validate().expect_err(field);
        assert_eq!(e.field, field, "{e}");
        assert!(matches!(e.kind, ErrorKind::OutOfRange { .. }), "{e}");
    }
    // At the bounds the filters run and stay finite.
    let mut c = NavigatorConfig::paper();
    c.position.gps_sigma = 1e4;
    c.position.attitude_coupling_time = 0.01;
    c.attitude.initial_bias_sigma = c.attitude.max_gyro_rate;
    let mut rows = Rows::default();
    batch::run(&c, &inputs(&hover(0.0)), &mut rows).unwrap();
    assert!(rows.position.iter().flatten().all(|x| x.is_finite()));
    assert!(!rows.position.is_empty());
}

#[test]
fn caller_covariances_must_be_finite_symmetric_and_semidefinite() {
    let good = Matrix3::from_diagonal(&[1e-4, 1e-4, 0.0].into());
    assert!(validate_covariance("p", &good).is_ok());
    let mut nan = good;
    nan[(0, 1)] = f64::NAN;
    let e = validate_covariance("p", &nan).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::NotFinite { .. }));
    let mut skew = good;
    skew[(0, 1)] = 1e-5;
    assert_eq!(
        validate_covariance("p", &skew).unwrap_err().kind,
        ErrorKind::NotPositiveDefinite
    );
    let negative = Matrix3::from_diagonal(&[1e-4, -1e-6, 1e-4].into());
    assert!(validate_covariance("p", &negative).is_err());
    // Indefinite with positive diagonal.
    let indefinite = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    assert!(validate_covariance("p", &indefinite).is_err());
}

#[test]
fn a_covariance_with_a_nan_an_infinity_or_a_negative_variance_is_unhealthy() {
    let p = Matrix6::<f64>::identity() * 1e-3;
    assert!(is_healthy_covariance(&p));
    for (i, v) in [(2, f64::NAN), (5, f64::INFINITY), (4, -1e-6)] {
        let mut q = p;
        q[(i, i)] = v;
        assert!(!is_healthy_covariance(&q), "({i},{i}) = {v}");
    }
    // Round-off below zero on a variance that is 0 is not a failure.
    let mut q = p;
    q[(1, 1)] = -1e-15;
    assert!(is_healthy_covariance(&q));
    // Only the diagonal is looked at: an off-diagonal NaN reaches every diagonal element at
    // the next propagation, even through a transition that is the identity (NaN·0 is NaN).
    let mut q = p;
    q[(0, 5)] = f64::NAN;
    q[(5, 0)] = f64::NAN;
    let phi = Matrix6::<f64>::identity();
    let next = phi * q * phi.transpose();
    assert!((0..6).all(|i| next[(i, i)].is_nan()));
    assert!(!is_healthy_covariance(&next));
}

#[test]
fn a_filter_whose_covariance_overflowed_is_unhealthy() {
    // Validated inputs and configurations keep the filters finite, so the per-step check is a
    // guard; here it is shown to fire: a caller's p0 of 1e308 per variance is finite and
    // positive definite, but its diagonal sums past f64::MAX, which a real covariance never
    // does. A fresh filter (no gyro interval pending) looks at its covariance at once.
    use helistate_core::rotation::Quat;
    use helistate_core::{AttitudeConfig, AttitudeFilter};
    let cfg = AttitudeConfig::paper();
    let q = Quat::identity();
    let ok =
        AttitudeFilter::<f64>::with_initial_state(cfg, 0.0, q, Matrix6::identity() * 1e-4).unwrap();
    assert!(ok.is_healthy());
    let huge = AttitudeFilter::<f64>::with_initial_state(cfg, 0.0, q, Matrix6::identity() * 1e308)
        .unwrap();
    assert!(!huge.is_healthy());
}

#[test]
fn times_given_back_are_in_the_caller_s_stamps() {
    // Inside, times are relative to the first stamp; what the navigator reports (the fusion
    // horizon, its events) is in the caller's stamps again.
    let t0 = 1.7e9;
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    for k in 0..5 {
        let t = t0 + f64::from(k) * 0.01;
        nav.gyro(t, &[0.0; 3]).unwrap();
        nav.accel(t, &[0.0, 0.0, -G]).unwrap();
    }
    assert_eq!(nav.epoch(), t0);
    assert_eq!(nav.fusion_time(), t0 + 0.04);
    nav.inclinometers(t0 + 0.04, 0.0, 0.0).unwrap();
    nav.compass(t0 + 0.04, 0.0).unwrap();
    let mut times = vec![];
    while let Some(e) = nav.next_event() {
        if let helistate_core::navigator::Event::Fused { t, .. } = e {
            times.push(t);
        }
    }
    assert_eq!(times, vec![t0 + 0.04, t0 + 0.04]);
    // The limit error names the largest reading, the first of equal ones.
    let e = nav.gyro(t0 + 0.05, &[-80.0, 80.0, 0.0]).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::AboveLimit { value, .. } if value == -80.0));
}

#[test]
fn a_computed_rank_deficient_covariance_is_accepted() {
    // C Cᵀ of a 3×2 C at a scale of 1e4: rank 2, its zero eigenvalue a round-off away from
    // zero, either side. Semidefinite is what a covariance of a perfectly known direction is;
    // the check allows round-off relative to the matrix's scale.
    let c = nalgebra::Matrix3x2::new(70.0, 10.0, -30.0, 55.0, 20.0, -45.0);
    let p = c * c.transpose();
    assert!(validate_covariance("p", &p).is_ok());
}
