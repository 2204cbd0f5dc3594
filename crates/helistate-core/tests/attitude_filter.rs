//! Attitude filter unit behaviour: initialisation, numerical health over 10⁷ steps, bad input.

use helistate_core::kalman::{UpdateOutcome, UpdateReport};
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, PositionState, Stream,
};
use helistate_core::rotation::{exp_local, from_euler, to_euler};
use helistate_core::{AttitudeConfig, AttitudeFilter, ErrorKind, NavigatorConfig};
use nalgebra::{Matrix6, Vector3};

fn health(f: &AttitudeFilter) {
    let q = f.quaternion().unwrap();
    assert!(
        (q.quaternion().norm() - 1.0).abs() < 1e-12,
        "|q| - 1 = {}",
        q.quaternion().norm() - 1.0
    );
    let p = f.covariance();
    assert_eq!(*p, p.transpose(), "P not symmetric");
    assert!(p.cholesky().is_some(), "P not positive definite");
}

/// 10⁷ propagations at 100 Hz (~28 h of flight) with inclinometer and compass at 10 Hz.
/// `HELISTATE_LONG_RUN_STEPS` shortens it for quick local runs; CI runs the full count.
#[test]
fn ten_million_propagations_keep_unit_quaternion_and_spd_covariance() {
    let steps: u64 = std::env::var("HELISTATE_LONG_RUN_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000);
    let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
    f.update_inclinometers(0.0, 0.1, -0.05).unwrap();
    f.update_compass(0.0, 1.0).unwrap();
    let dt = 0.01;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let w = [
            0.4 * (0.7 * t).sin(),
            0.3 * (1.1 * t).cos(),
            0.2 * (0.3 * t).sin(),
        ];
        f.propagate(t, &w).unwrap();
        if k % 10 == 0 {
            // Read back the estimate, perturbed by a deterministic ±0.005 rad pattern.
            let e = to_euler(&f.quaternion().unwrap());
            let s = if (k / 10) % 2 == 0 { 0.005 } else { -0.005 };
            f.update_inclinometers(t, e[0] + s, e[1] - s).unwrap();
            f.update_compass(t, e[2] + s).unwrap();
        }
        if k % 100_000 == 0 {
            health(&f);
        }
    }
    health(&f);
}

#[test]
fn initialises_from_first_inclinometer_and_compass() {
    let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
    assert!(!f.is_initialised());
    f.propagate(0.0, &[0.0, 0.0, 0.1]).unwrap();
    let r = f.update_compass(0.05, 0.7).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::NotInitialised);
    assert!(!f.is_initialised());
    f.update_inclinometers(0.1, 0.2, -0.3).unwrap();
    assert!(f.is_initialised());
    let e = f.euler().unwrap();
    // The older compass reading is carried forward to the inclinometers' time with the
    // Euler rates of the held gyro sample: a vehicle already turning starts without lag.
    let rates = helistate_core::rotation::euler_jacobian(0.2_f64, -0.3)
        * nalgebra::Vector3::new(0.0, 0.0, 0.1);
    let yaw = 0.7 + rates[2] * 0.05;
    assert!((yaw - 0.7).abs() > 4e-3, "the carry is large enough to see");
    assert!((e[0] - 0.2).abs() < 1e-12 && (e[1] + 0.3).abs() < 1e-12 && (e[2] - yaw).abs() < 1e-12);
    assert_eq!(f.time(), Some(0.1));
    // P0 maps the sensor variances through W⁻¹: the roll/pitch/yaw variances come back.
    let w = helistate_core::rotation::euler_jacobian(0.2_f64, -0.3);
    let p_euler = w * f.covariance().fixed_view::<3, 3>(0, 0) * w.transpose();
    for i in 0..3 {
        assert!((p_euler[(i, i)] - 1e-4).abs() < 1e-15);
    }
    // The held gyro sample (z rate 0.1) carries the state forward.
    f.propagate(1.1, &[0.0, 0.0, 0.1]).unwrap();
    let expected = from_euler(0.2, -0.3, yaw) * exp_local(&Vector3::new(0.0, 0.0, 0.1));
    assert!(f.quaternion().unwrap().angle_to(&expected) < 1e-12);
    assert_eq!(
        f.inclinometer_counters.skipped + f.compass_counters.skipped,
        2
    );
}

#[test]
fn explicit_initial_state_and_bad_covariance() {
    let q0 = from_euler(0.0, 0.1, 0.0);
    let f = AttitudeFilter::<f64>::with_initial_state(
        AttitudeConfig::paper(),
        2.0,
        q0,
        Matrix6::identity() * 1e-4,
    )
    .unwrap();
    assert_eq!(f.time(), Some(2.0));
    let mut bad = Matrix6::identity();
    bad[(0, 0)] = -1.0;
    let e = AttitudeFilter::<f64>::with_initial_state(AttitudeConfig::paper(), 0.0, q0, bad)
        .unwrap_err();
    assert_eq!(e.field, "p0");
}

#[test]
fn bad_streaming_input_is_an_error_not_a_panic() {
    let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
    f.update_inclinometers(0.0, 0.0, 0.0).unwrap();
    f.update_compass(0.0, 0.0).unwrap();
    f.propagate(0.01, &[0.0; 3]).unwrap();
    let e = f.propagate(0.005, &[0.0; 3]).unwrap_err();
    assert_eq!(e.field, "gyro.t");
    assert!(matches!(e.kind, ErrorKind::NonMonotonicTime { .. }));
    assert_eq!(
        f.propagate(0.02, &[f64::NAN, 0.0, 0.0]).unwrap_err().field,
        "gyro"
    );
    assert_eq!(
        f.propagate(f64::INFINITY, &[0.0; 3]).unwrap_err().field,
        "gyro.t"
    );
    assert_eq!(
        f.update_compass(0.03, f64::NAN).unwrap_err().field,
        "compass.yaw"
    );
    assert_eq!(
        f.update_inclinometers(-1.0, 0.0, 0.0).unwrap_err().field,
        "inclinometer.t"
    );
    // The state survived the rejected inputs.
    f.propagate(0.02, &[0.0; 3]).unwrap();
    assert!(f.quaternion().unwrap().quaternion().norm().is_finite());
}

#[test]
fn bad_config_names_the_field() {
    let mut c = AttitudeConfig::paper();
    c.compass_sigma = -0.1;
    assert_eq!(
        AttitudeFilter::<f64>::new(c).unwrap_err().field,
        "compass_sigma"
    );
    let mut c = AttitudeConfig::paper();
    c.gyro.rate_random_walk_density = -1.0;
    assert_eq!(
        AttitudeFilter::<f64>::new(c).unwrap_err().field,
        "gyro_rate_random_walk_density"
    );
    let mut c = AttitudeConfig::paper();
    c.gate_probability = 1.5;
    assert_eq!(
        AttitudeFilter::<f64>::new(c).unwrap_err().field,
        "gate_probability"
    );
}

#[test]
fn yaw_innovation_wraps_across_pi() {
    let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
    f.update_inclinometers(0.0, 0.0, 0.0).unwrap();
    f.update_compass(0.0, 3.13).unwrap();
    let r = f.update_compass(0.1, -3.13).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Accepted);
    assert!((r.innovation[0] - (2.0 * std::f64::consts::PI - 6.26)).abs() < 1e-12);
}

#[test]
fn gimbal_lock_skips_roll_and_yaw_updates() {
    let q0 = from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    let mut f = AttitudeFilter::<f64>::with_initial_state(
        AttitudeConfig::paper(),
        0.0,
        q0,
        Matrix6::identity() * 1e-4,
    )
    .unwrap();
    let r = f.update_compass(0.1, 0.0).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::Singular);
    assert_eq!(f.compass_counters.skipped, 1);
}

struct Null;
impl NavigationSink<6> for Null {
    fn estimate(
        &mut self,
        _: usize,
        _: f64,
        _: &AttitudeState<'_>,
        _: Option<&PositionState<'_, 6>>,
    ) {
    }
    fn aiding(&mut self, _: Stream, _: usize, _: &UpdateReport) {}
}

#[test]
fn batch_validation_names_field_and_index_before_running() {
    let gyro_t = [0.0, 0.01, 0.02, 0.015];
    let gyro = [[0.0; 3]; 4];
    let config = NavigatorConfig::paper();
    let inputs = NavigationInputs {
        gyro_t: &gyro_t,
        gyro: &gyro,
        inclinometer_t: &[0.0],
        inclinometer: &[[0.0, 0.0]],
        compass_t: &[0.0],
        compass: &[0.0],
        ..NavigationInputs::default()
    };
    let e = batch::run(&config, &inputs, &mut Null).unwrap_err();
    assert_eq!((e.field, e.index), ("gyro_t", Some(3)));
    assert!(e.to_string().contains("gyro_t[3]"));

    let gyro_t = [0.0, 0.01];
    let gyro = [[0.0; 3], [0.0, f64::NAN, 0.0]];
    let inputs = NavigationInputs {
        gyro_t: &gyro_t,
        gyro: &gyro,
        ..inputs
    };
    let e = batch::run(&config, &inputs, &mut Null).unwrap_err();
    assert_eq!((e.field, e.index), ("gyro", Some(1)));

    let good_gyro = [[0.0; 3]; 2];
    let inputs = NavigationInputs {
        gyro: &good_gyro,
        compass_t: &[0.0, 1.0],
        ..inputs
    };
    let e = batch::run(&config, &inputs, &mut Null).unwrap_err();
    assert_eq!((e.field, e.index), ("compass", None));
    assert!(matches!(
        e.kind,
        ErrorKind::LengthMismatch {
            found: 1,
            expected: 2
        }
    ));

    let gps = [[0.0, f64::INFINITY, 0.0]];
    let inputs = NavigationInputs {
        compass_t: &[0.0],
        gps_t: &[0.0],
        gps: &gps,
        ..inputs
    };
    let e = batch::run(&config, &inputs, &mut Null).unwrap_err();
    assert_eq!((e.field, e.index), ("gps", Some(0)));
}
