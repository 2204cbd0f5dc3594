//! The estimator configuration as users write it: one flat table of SI values (the
//! `[estimator]` table of a scenario or `estimator.toml`, the fields of Python's
//! `helistate.EstimatorConfig`). This is the only place those names are written; serde
//! reads them into a validated [`NavigatorConfig`] and writes them back. Missing keys keep
//! the paper's values ([`NavigatorConfig::paper`]); unknown keys are refused.

use super::{NavigatorConfig, Scalar, SensorDelays, Structure};
use crate::attitude::AttitudeConfig;
use crate::gyro::GyroNoise;
use crate::integrator::Integrator;
use crate::position::{PositionConfig, VelocitySource};
use crate::tilt::InclinometerModel;
use serde::{Deserialize, Serialize};

/// Flat form of [`NavigatorConfig`]; see the field docs of [`AttitudeConfig`] and
/// [`PositionConfig`] for units. `gate_probability` applies to every aiding sensor without a gate of its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorFields {
    /// σr, gyro rate white noise [rad/s/√Hz].
    pub gyro_rate_noise_density: f64,
    /// σw, gyro rate random walk [rad/s²/√Hz].
    pub gyro_rate_random_walk_density: f64,
    /// Inclinometer roll and pitch noise [rad].
    pub inclinometer_sigma: f64,
    /// Compass heading noise [rad].
    pub compass_sigma: f64,
    /// Probability inside the χ² innovation gates (1 disables them).
    pub gate_probability: f64,
    /// The inclinometers' gate as a NIS threshold (0: from `gate_probability`; inf: none).
    pub inclinometer_gate: f64,
    /// The compass's gate as a NIS threshold (0: from `gate_probability`; inf: none).
    pub compass_gate: f64,
    /// GPS position's gate as a NIS threshold (0: from `gate_probability`; inf: none).
    pub gps_gate: f64,
    /// GPS velocity's gate as a NIS threshold (0: from `gate_probability`; inf: none).
    pub gps_velocity_gate: f64,
    /// Initial gyro-bias estimate [rad/s].
    pub initial_bias: [f64; 3],
    /// Its standard deviation [rad/s].
    pub initial_bias_sigma: f64,
    /// Quaternion integrator: "commutator" (paper eq. 9) or "exponential".
    pub integrator: Integrator,
    /// Yaw resets to the compass after this long of unbroken rejection [s] (0: never).
    pub compass_reset_timeout: f64,
    /// Roll and pitch reset to the inclinometers after this long of unbroken rejection [s]
    /// (0: never).
    pub inclinometer_reset_timeout: f64,
    /// σa, accelerometer white noise [m/s²/√Hz].
    pub accel_noise_density: f64,
    /// GPS horizontal position noise [m].
    pub gps_sigma: f64,
    /// GPS vertical position noise [m].
    pub gps_vertical_sigma: f64,
    /// GPS velocity noise [m/s].
    pub gps_velocity_sigma: f64,
    /// Initial velocity from "aiding" (GPS velocity, else two fixes) or the "prior" below.
    pub initial_velocity_source: VelocitySource,
    /// Initial NED velocity [m/s] (prior).
    pub initial_velocity: [f64; 3],
    /// Its standard deviation [m/s] (prior).
    pub initial_velocity_sigma: f64,
    /// Position and velocity reset to GPS after this long of unbroken rejection [s] (0: never).
    pub gps_reset_timeout: f64,
    /// Add a 3-axis accelerometer-bias state.
    #[serde(deserialize_with = "strict_bool")]
    pub estimate_accel_bias: bool,
    /// Its random walk [m/s³/√Hz].
    pub accel_bias_random_walk_density: f64,
    /// Its initial standard deviation [m/s²].
    pub initial_accel_bias_sigma: f64,
    /// τ [s] of the attitude-coupling states (0: the paper's decoupled filters).
    pub attitude_coupling_time: f64,
    /// GPS position delay: a fix stamped t describes the vehicle at t − gps_delay [s].
    pub gps_delay: f64,
    /// GPS velocity delay [s].
    pub gps_velocity_delay: f64,
    /// Compass delay [s].
    pub compass_delay: f64,
    /// Inclinometer delay [s].
    pub inclinometer_delay: f64,
    /// An IMU interval longer than this [s] restarts the filters from aiding.
    pub max_imu_gap: f64,
    /// Aiding at most this far [s] behind the fusion horizon is fused there (counted as late);
    /// older is refused as too old.
    pub late_tolerance: f64,
    /// Both covariances step over IMU intervals of at least ¾ of this [s] (0: every sample).
    pub covariance_period: f64,
    /// Largest gyro reading accepted per axis [rad/s] (the sensor's range).
    pub max_gyro_rate: f64,
    /// Largest accelerometer reading accepted per axis [m/s²] (the sensor's range).
    pub max_specific_force: f64,
    /// Acceleration noise per sample [m/s²] of an axis flagged as clipped (0: flags ignored).
    pub clipped_accel_sigma: f64,
    /// Count the measured vibration jitter as velocity and position error.
    #[serde(deserialize_with = "strict_bool")]
    pub adaptive_accel_noise: bool,
    /// Count the measured vibration jitter of the integrated gyro as attitude error.
    #[serde(deserialize_with = "strict_bool")]
    pub adaptive_gyro_noise: bool,
    /// High-pass cut-off [Hz] above which acceleration and rotation count as vibration.
    pub vibration_cutoff: f64,
    /// "gravity" (the seed's ideal inclinometer: roll and pitch themselves) or
    /// "specific_force" (a physical one, compensated with the kinematic acceleration).
    pub inclinometer_model: InclinometerModel,
    /// First-order lag of a specific-force inclinometer [s].
    pub inclinometer_lag: f64,
    /// Uncompensated (no velocity aiding), a specific-force reading is used only while the
    /// accelerometer's norm is within this of g [m/s²].
    pub inclinometer_accel_gate: f64,
    /// Barometric height noise [m].
    pub baro_sigma: f64,
    /// The barometer's gate as a NIS threshold (0: from `gate_probability`; inf: none).
    pub baro_gate: f64,
    /// Random walk of the barometer's bias [m/√s].
    pub baro_bias_random_walk: f64,
    /// Below this height above the start [m] the barometer is not used: rotor downwash makes
    /// it read low (0: never).
    pub baro_ground_effect_height: f64,
    /// The barometer's bias resets to the estimated height after this long of unbroken
    /// rejection [s] (0: never).
    pub baro_reset_timeout: f64,
    /// Barometer delay [s].
    pub baro_delay: f64,
    /// "cascade" (the paper's attitude filter, then position filter) or "coupled" (one
    /// 15-state filter; `estimate_accel_bias` and `attitude_coupling_time` do not apply).
    pub structure: Structure,
    /// "f64" (default) or "f32": the floating-point type the filters compute in.
    pub scalar: Scalar,
}

impl Default for EstimatorFields {
    fn default() -> Self {
        NavigatorConfig::paper().into()
    }
}

impl From<NavigatorConfig> for EstimatorFields {
    fn from(c: NavigatorConfig) -> Self {
        let (a, p, d) = (c.attitude, c.position, c.delays);
        Self {
            gyro_rate_noise_density: a.gyro.rate_noise_density,
            gyro_rate_random_walk_density: a.gyro.rate_random_walk_density,
            inclinometer_sigma: a.inclinometer_sigma,
            compass_sigma: a.compass_sigma,
            gate_probability: a.gate_probability,
            inclinometer_gate: a.inclinometer_gate,
            compass_gate: a.compass_gate,
            gps_gate: p.gps_gate,
            gps_velocity_gate: p.gps_velocity_gate,
            initial_bias: a.initial_bias,
            initial_bias_sigma: a.initial_bias_sigma,
            integrator: a.integrator,
            compass_reset_timeout: a.compass_reset_timeout,
            inclinometer_reset_timeout: a.inclinometer_reset_timeout,
            accel_noise_density: p.accel_noise_density,
            gps_sigma: p.gps_sigma,
            gps_vertical_sigma: p.gps_vertical_sigma,
            gps_velocity_sigma: p.gps_velocity_sigma,
            initial_velocity_source: p.initial_velocity_source,
            initial_velocity: p.initial_velocity,
            initial_velocity_sigma: p.initial_velocity_sigma,
            gps_reset_timeout: p.gps_reset_timeout,
            estimate_accel_bias: p.estimate_accel_bias,
            accel_bias_random_walk_density: p.accel_bias_random_walk_density,
            initial_accel_bias_sigma: p.initial_accel_bias_sigma,
            attitude_coupling_time: p.attitude_coupling_time,
            gps_delay: d.gps,
            gps_velocity_delay: d.gps_velocity,
            compass_delay: d.compass,
            inclinometer_delay: d.inclinometer,
            max_imu_gap: c.max_imu_gap,
            late_tolerance: c.late_tolerance,
            covariance_period: a.covariance_period,
            max_gyro_rate: a.max_gyro_rate,
            max_specific_force: p.max_specific_force,
            clipped_accel_sigma: p.clipped_accel_sigma,
            adaptive_accel_noise: p.adaptive_accel_noise,
            adaptive_gyro_noise: a.adaptive_gyro_noise,
            vibration_cutoff: p.vibration_cutoff,
            inclinometer_model: a.inclinometer_model,
            inclinometer_lag: a.inclinometer_lag,
            inclinometer_accel_gate: a.inclinometer_accel_gate,
            baro_sigma: p.baro_sigma,
            baro_gate: p.baro_gate,
            baro_bias_random_walk: p.baro_bias_random_walk,
            baro_ground_effect_height: p.baro_ground_effect_height,
            baro_reset_timeout: p.baro_reset_timeout,
            baro_delay: d.baro,
            structure: c.structure,
            scalar: c.scalar,
        }
    }
}

impl TryFrom<EstimatorFields> for NavigatorConfig {
    type Error = crate::Error;

    /// The one validation of an estimator configuration.
    fn try_from(f: EstimatorFields) -> crate::Result<Self> {
        let c = Self {
            attitude: AttitudeConfig {
                gyro: GyroNoise {
                    rate_noise_density: f.gyro_rate_noise_density,
                    rate_random_walk_density: f.gyro_rate_random_walk_density,
                },
                inclinometer_sigma: f.inclinometer_sigma,
                compass_sigma: f.compass_sigma,
                gate_probability: f.gate_probability,
                inclinometer_gate: f.inclinometer_gate,
                compass_gate: f.compass_gate,
                initial_bias: f.initial_bias,
                initial_bias_sigma: f.initial_bias_sigma,
                integrator: f.integrator,
                compass_reset_timeout: f.compass_reset_timeout,
                inclinometer_reset_timeout: f.inclinometer_reset_timeout,
                covariance_period: f.covariance_period,
                max_gyro_rate: f.max_gyro_rate,
                adaptive_gyro_noise: f.adaptive_gyro_noise,
                vibration_cutoff: f.vibration_cutoff,
                inclinometer_model: f.inclinometer_model,
                inclinometer_lag: f.inclinometer_lag,
                inclinometer_accel_gate: f.inclinometer_accel_gate,
            },
            position: PositionConfig {
                accel_noise_density: f.accel_noise_density,
                estimate_accel_bias: f.estimate_accel_bias,
                accel_bias_random_walk_density: f.accel_bias_random_walk_density,
                initial_accel_bias_sigma: f.initial_accel_bias_sigma,
                gps_sigma: f.gps_sigma,
                gps_vertical_sigma: f.gps_vertical_sigma,
                gps_velocity_sigma: f.gps_velocity_sigma,
                initial_velocity_source: f.initial_velocity_source,
                initial_velocity: f.initial_velocity,
                initial_velocity_sigma: f.initial_velocity_sigma,
                gps_reset_timeout: f.gps_reset_timeout,
                gate_probability: f.gate_probability,
                gps_gate: f.gps_gate,
                gps_velocity_gate: f.gps_velocity_gate,
                attitude_coupling_time: f.attitude_coupling_time,
                covariance_period: f.covariance_period,
                max_specific_force: f.max_specific_force,
                clipped_accel_sigma: f.clipped_accel_sigma,
                adaptive_accel_noise: f.adaptive_accel_noise,
                vibration_cutoff: f.vibration_cutoff,
                baro_sigma: f.baro_sigma,
                baro_gate: f.baro_gate,
                baro_bias_random_walk: f.baro_bias_random_walk,
                baro_ground_effect_height: f.baro_ground_effect_height,
                baro_reset_timeout: f.baro_reset_timeout,
            },
            delays: SensorDelays {
                gps: f.gps_delay,
                gps_velocity: f.gps_velocity_delay,
                compass: f.compass_delay,
                inclinometer: f.inclinometer_delay,
                baro: f.baro_delay,
            },
            max_imu_gap: f.max_imu_gap,
            late_tolerance: f.late_tolerance,
            structure: f.structure,
            scalar: f.scalar,
        };
        c.validate()?;
        Ok(c)
    }
}

/// A boolean that must be written as one: some readers (pythonize) would otherwise take any
/// value's truth, so that `"no"` or `2` read as `true`.
fn strict_bool<'de, D: serde::Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    struct Strict;
    impl serde::de::Visitor<'_> for Strict {
        type Value = bool;
        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("true or false")
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<bool, E> {
            Ok(v)
        }
    }
    d.deserialize_any(Strict)
}
