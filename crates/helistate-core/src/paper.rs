//! The one home of the paper's values and the physical constants (Jun, Roumeliotis &
//! Sukhatme, "State Estimation of an Autonomous Helicopter Using Kalman Filtering", IROS 1999;
//! `docs/EQUATIONS.md` maps its equations to code). Both the estimator's defaults
//! ([`crate::NavigatorConfig::paper`]) and the simulated sensors (`helistate-sim`) take their
//! values from here, so the truth and the filter's belief agree by construction.

use nalgebra::Vector3;

/// Standard gravity [m/s²] (CGPM 1901), on a flat non-rotating earth.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// Gravity in NED [m/s²].
pub const GRAVITY_NED: Vector3<f64> = Vector3::new(0.0, 0.0, STANDARD_GRAVITY);

/// [`GRAVITY_NED`] in the scalar `T`.
#[inline(always)]
pub fn gravity_ned<T: crate::scalar::Real>() -> Vector3<T> {
    Vector3::new(T::zero(), T::zero(), T::of(STANDARD_GRAVITY))
}

const DEG: f64 = core::f64::consts::PI / 180.0;

/// σr, gyro rate white-noise density: 0.009 °/s/√Hz, in rad/s/√Hz.
pub const GYRO_RATE_NOISE_DENSITY: f64 = 0.009 * DEG;

/// σw, gyro rate-random-walk density: 0.005012 °/s²/√Hz (read as a density), in rad/s²/√Hz.
pub const GYRO_RATE_RANDOM_WALK_DENSITY: f64 = 0.005012 * DEG;

/// σa, accelerometer white-noise density [m/s²/√Hz].
pub const ACCEL_NOISE_DENSITY: f64 = 0.05;

/// Compass heading noise [rad].
pub const COMPASS_SIGMA: f64 = 0.01;

/// Inclinometer roll and pitch noise [rad].
pub const INCLINOMETER_SIGMA: f64 = 0.01;

/// GPS position noise, every axis [m].
pub const GPS_SIGMA: f64 = 0.07;

/// Gyro and accelerometer rate [Hz].
pub const IMU_RATE: f64 = 100.0;

/// Compass and inclinometer rate [Hz].
pub const AIDING_RATE: f64 = 10.0;

/// GPS rate [Hz].
pub const GPS_RATE: f64 = 5.0;
