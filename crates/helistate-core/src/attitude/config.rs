//! Configuration of the attitude filter.

use crate::error::{Result, built_in, non_negative, within};
use crate::gyro::GyroNoise;
use crate::integrator::Integrator;
use crate::kalman::{gate_probability, gate_threshold};
use crate::paper;
pub use crate::tilt::InclinometerModel;

/// Everything the attitude filter needs to know, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeConfig {
    /// Gyro noise densities.
    pub gyro: GyroNoise,
    /// Standard deviation of each inclinometer reading (roll, pitch) [rad].
    pub inclinometer_sigma: f64,
    /// Standard deviation of the compass heading [rad].
    pub compass_sigma: f64,
    /// Probability mass inside the χ² innovation gate; `1.0` disables gating.
    pub gate_probability: f64,
    /// The inclinometers' own gate, a NIS threshold (0: the `gate_probability` quantile for
    /// 2 degrees of freedom; `inf`: no gate).
    pub inclinometer_gate: f64,
    /// The compass's own gate, a NIS threshold (0: the `gate_probability` quantile for 1
    /// degree of freedom; `inf`: no gate).
    pub compass_gate: f64,
    /// Initial gyro-bias estimate [rad/s] per axis.
    pub initial_bias: [f64; 3],
    /// Initial gyro-bias standard deviation [rad/s] per axis.
    pub initial_bias_sigma: f64,
    /// Quaternion integrator.
    pub integrator: Integrator,
    /// After the compass has been rejected continuously for this long [s], yaw is reset to
    /// it (0 never resets).
    pub compass_reset_timeout: f64,
    /// After the inclinometers have been rejected continuously for this long [s], roll and
    /// pitch are reset to them (0 never resets).
    pub inclinometer_reset_timeout: f64,
    /// The covariance steps over gyro intervals of at least ¾ of this [s] (their sum, at
    /// their mean rate): every sample at 100 Hz and below, every other at 200 Hz (0: every
    /// sample). Its time is [`super::AttitudeFilter::covariance_time`].
    pub covariance_period: f64,
    /// Largest gyro reading accepted per axis [rad/s]: the sensor's range. A sample beyond it
    /// is an error naming the sample, not a state run to NaN.
    pub max_gyro_rate: f64,
    /// Measure the vibration jitter of the integrated gyro
    /// ([`crate::vibration::VibrationMonitor`]) and count it as an error of the attitude: in
    /// the output covariance and in the inclinometer and compass innovations' covariance.
    pub adaptive_gyro_noise: bool,
    /// High-pass cut-off [Hz] of that measurement (shared with the position filter's,
    /// [`crate::PositionConfig::vibration_cutoff`]).
    pub vibration_cutoff: f64,
    /// What the inclinometers sense: the attitude itself (the seed paper's ideal sensor) or
    /// the specific force, compensated with the kinematic acceleration (`crate::tilt`).
    pub inclinometer_model: InclinometerModel,
    /// First-order lag [s] of a specific-force inclinometer (0: none; a window mean stamped
    /// at its mean time has none to first order).
    pub inclinometer_lag: f64,
    /// Without velocity aiding a specific-force reading is used only while the low-passed
    /// accelerometer's norm is within this of g [m/s²] (the seed's rule, flagged as
    /// uncompensated).
    pub inclinometer_accel_gate: f64,
}

/// Default [`AttitudeConfig::max_gyro_rate`]: ±4000 °/s, the widest range of common MEMS
/// gyros (e.g. TDK ICM-42688-P, Bosch BMI088 reaches ±2000 °/s).
pub const DEFAULT_MAX_GYRO_RATE: f64 = 70.0;

/// Default [`AttitudeConfig::inclinometer_accel_gate`] [m/s²].
pub const DEFAULT_INCLINOMETER_ACCEL_GATE: f64 = 0.5;

impl AttitudeConfig {
    /// The paper's values ([`crate::paper`]): σr = 0.009 °/s/√Hz, σw = 0.005012 °/s²/√Hz, compass and
    /// inclinometers 0.01 rad; initial bias 0 ± 1 °/s; gate at 99.99 %;
    /// yaw and tilt resets after 5 s of compass or inclinometer rejection (not in the paper).
    pub fn paper() -> Self {
        let deg = core::f64::consts::PI / 180.0;
        Self {
            gyro: GyroNoise {
                rate_noise_density: paper::GYRO_RATE_NOISE_DENSITY,
                rate_random_walk_density: paper::GYRO_RATE_RANDOM_WALK_DENSITY,
            },
            inclinometer_sigma: paper::INCLINOMETER_SIGMA,
            compass_sigma: paper::COMPASS_SIGMA,
            gate_probability: 0.9999,
            inclinometer_gate: 0.0,
            compass_gate: 0.0,
            initial_bias: [0.0; 3],
            initial_bias_sigma: 1.0 * deg,
            integrator: Integrator::FirstOrderCommutator,
            compass_reset_timeout: 5.0,
            inclinometer_reset_timeout: 5.0,
            covariance_period: 0.01,
            max_gyro_rate: DEFAULT_MAX_GYRO_RATE,
            adaptive_gyro_noise: false,
            vibration_cutoff: crate::vibration::DEFAULT_VIBRATION_CUTOFF,
            inclinometer_model: InclinometerModel::Gravity,
            inclinometer_lag: 0.0,
            inclinometer_accel_gate: DEFAULT_INCLINOMETER_ACCEL_GATE,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        GyroNoise::new(
            self.gyro.rate_noise_density,
            self.gyro.rate_random_walk_density,
        )?;
        // Below 2 rad/s no gyro exists (the narrowest MEMS range is ±125 °/s, 2.2 rad/s).
        within(
            "max_gyro_rate",
            self.max_gyro_rate,
            2.0,
            1000.0,
            "2 <= rate <= 1000 rad/s",
        )?;
        let angle = "0 < sigma <= pi rad";
        within(
            "inclinometer_sigma",
            self.inclinometer_sigma,
            f64::MIN_POSITIVE,
            core::f64::consts::PI,
            angle,
        )?;
        within(
            "compass_sigma",
            self.compass_sigma,
            f64::MIN_POSITIVE,
            core::f64::consts::PI,
            angle,
        )?;
        gate_probability("gate_probability", self.gate_probability)?;
        gate_threshold(
            "inclinometer_gate",
            self.inclinometer_gate,
            self.gate_probability,
        )?;
        gate_threshold("compass_gate", self.compass_gate, self.gate_probability)?;
        let rate = self.max_gyro_rate;
        for &b in &self.initial_bias {
            within("initial_bias", b, -rate, rate, "|bias| <= max_gyro_rate")?;
        }
        within(
            "initial_bias_sigma",
            self.initial_bias_sigma,
            f64::MIN_POSITIVE,
            rate,
            "0 < sigma <= max_gyro_rate",
        )?;
        non_negative("compass_reset_timeout", self.compass_reset_timeout)?;
        non_negative(
            "inclinometer_reset_timeout",
            self.inclinometer_reset_timeout,
        )?;
        covariance_period(self.covariance_period)?;
        vibration_cutoff(self.vibration_cutoff)?;
        within(
            "inclinometer_lag",
            self.inclinometer_lag,
            0.0,
            10.0,
            "0 <= lag <= 10 s",
        )?;
        within(
            "inclinometer_accel_gate",
            self.inclinometer_accel_gate,
            f64::MIN_POSITIVE,
            100.0,
            "0 < gate <= 100 m/s^2",
        )?;
        built_in(
            "adaptive_gyro_noise",
            self.adaptive_gyro_noise,
            cfg!(feature = "vibration"),
            "vibration",
        )?;
        Ok(())
    }
}

/// Checks a `vibration_cutoff` (both filters have one, set from one schema field).
pub(crate) fn vibration_cutoff(v: f64) -> Result<f64> {
    within(
        "vibration_cutoff",
        v,
        0.01,
        100.0,
        "0.01 <= cutoff <= 100 Hz",
    )
}

/// Checks a `covariance_period` (both filters have one, set from one schema field).
pub(crate) fn covariance_period(v: f64) -> Result<f64> {
    within("covariance_period", v, 0.0, 1.0, "0 <= period <= 1 s")
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        Self::paper()
    }
}
