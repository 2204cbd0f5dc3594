//! Configuration of the position/velocity filter.

use crate::error::{Error, ErrorKind, Result, built_in, non_negative, within};
use crate::kalman::{gate_probability, gate_threshold};
use crate::paper;

/// Everything the position filter needs to know, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionConfig {
    /// Accelerometer white-noise density `σ_a` [m/s²/√Hz].
    pub accel_noise_density: f64,
    /// Estimate a 3-axis accelerometer bias (9 states instead of 6).
    pub estimate_accel_bias: bool,
    /// Accelerometer bias random walk `σ_ba` [m/s³/√Hz] (used with `estimate_accel_bias`).
    pub accel_bias_random_walk_density: f64,
    /// Initial accelerometer-bias standard deviation [m/s²] (with `estimate_accel_bias`).
    pub initial_accel_bias_sigma: f64,
    /// GPS horizontal (north, east) position noise [m].
    pub gps_sigma: f64,
    /// GPS vertical (down) position noise [m].
    pub gps_vertical_sigma: f64,
    /// GPS velocity noise per axis [m/s].
    pub gps_velocity_sigma: f64,
    /// Where the initial velocity comes from.
    pub initial_velocity_source: VelocitySource,
    /// Initial velocity estimate, NED [m/s] (with [`VelocitySource::Prior`]).
    pub initial_velocity: [f64; 3],
    /// Initial velocity standard deviation [m/s] (with [`VelocitySource::Prior`]).
    pub initial_velocity_sigma: f64,
    /// After GPS position has been rejected continuously for this long [s], position and
    /// velocity are reset to GPS (PX4 EKF2's `EKF2_RESET_TOUT`-like 7 s; 0 never resets).
    pub gps_reset_timeout: f64,
    /// Probability inside the χ² gate of GPS updates; `1.0` disables it.
    pub gate_probability: f64,
    /// GPS position's own gate, a NIS threshold (0: the `gate_probability` quantile for 3
    /// degrees of freedom; `inf`: no gate).
    pub gps_gate: f64,
    /// GPS velocity's own gate, likewise.
    pub gps_velocity_gate: f64,
    /// Correlation time τ [s] of the attitude-induced acceleration error `δc ≈ −R̂[f×]δθ`.
    /// When positive, three states model it as a Gauss–Markov process whose stationary
    /// covariance is the attitude filter's `G P_θ Gᵀ`, so the position covariance accounts for
    /// the attitude uncertainty (which dominates in GPS outages). `0` gives the paper's fully
    /// decoupled filters.
    pub attitude_coupling_time: f64,
    /// The covariance steps over accelerometer intervals of at least ¾ of this [s], as the
    /// attitude filter's ([`crate::AttitudeConfig::covariance_period`]).
    pub covariance_period: f64,
    /// Largest accelerometer reading accepted per axis [m/s²]: the sensor's range.
    pub max_specific_force: f64,
    /// Acceleration noise per sample [m/s²] of an axis the accelerometer flags as clipped
    /// (0: clip flags ignored); default [`super::CLIPPED_ACCEL_SIGMA`], 0.5 g.
    pub clipped_accel_sigma: f64,
    /// Measure the vibration jitter of the integrated accelerometer
    /// ([`crate::vibration::VibrationMonitor`]) and count it as an error of the nominal
    /// velocity and position: in the output covariance and in the GPS innovations' covariance.
    pub adaptive_accel_noise: bool,
    /// High-pass cut-off [Hz] of that measurement: acceleration faster than this is taken as
    /// vibration (default [`crate::vibration::DEFAULT_VIBRATION_CUTOFF`], 1 Hz).
    pub vibration_cutoff: f64,
    /// Barometric height noise [m] (docs/EQUATIONS.md B1).
    pub baro_sigma: f64,
    /// The barometer's gate, a NIS threshold (0: the `gate_probability` quantile for 1 degree
    /// of freedom; `inf`: no gate).
    pub baro_gate: f64,
    /// Random walk of the barometer's bias [m/√s] (its drift with temperature and weather,
    /// B2).
    pub baro_bias_random_walk: f64,
    /// Below this height above the start [m] the vehicle is taken to be in its own downwash,
    /// which raises the static pressure and makes the barometer read low by an amount that
    /// cannot be told from its bias: there the barometer is not used, and GPS holds the height
    /// (B3b; 0: never).
    pub baro_ground_effect_height: f64,
    /// After the barometer has been rejected continuously for this long [s], its bias is reset
    /// to agree with the estimated height (0: never).
    pub baro_reset_timeout: f64,
}

/// Default [`PositionConfig::max_specific_force`]: ±32 g, beyond the ±16–24 g of common
/// navigation MEMS accelerometers (a sensor cannot report more than its range).
pub const DEFAULT_MAX_SPECIFIC_FORCE: f64 = 32.0 * 9.80665;

/// Default [`PositionConfig::baro_sigma`] [m]: a MEMS barometer's height noise at 10–50 Hz
/// (MS5611: 0.1–0.3 m RMS in still air; airframe and propwash pressure noise add to it).
pub const DEFAULT_BARO_SIGMA: f64 = 0.5;

/// Default [`PositionConfig::baro_bias_random_walk`] [m/√s]: 1 m over 7 minutes, the order of
/// a barometer's drift as it warms up and as the weather moves (2 hPa/h is 17 m/h).
pub const DEFAULT_BARO_BIAS_RANDOM_WALK: f64 = 0.05;

/// Default [`PositionConfig::baro_ground_effect_height`] [m]: ground effect reaches about one
/// rotor diameter up (Cheeseman & Bennett 1955); 2 m covers small helicopters and drones.
pub const DEFAULT_BARO_GROUND_EFFECT_HEIGHT: f64 = 2.0;

/// Shortest positive [`PositionConfig::attitude_coupling_time`] [s]: a faster Gauss–Markov
/// model would inject `G P_θ Gᵀ · 2/τ` of process noise, unbounded as τ → 0.
pub const MIN_ATTITUDE_COUPLING_TIME: f64 = 0.01;

/// Where the position filter takes its initial velocity from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum VelocitySource {
    /// From the aiding: a GPS velocity of the first fix's time if there is one; else the
    /// filter starts at the first fix with the velocity unknown
    /// ([`crate::position::UNKNOWN_VELOCITY_SIGMA`]), and the next GPS velocity or fix sets
    /// it (the difference of the first two fixes, in effect).
    #[default]
    Aiding,
    /// From `initial_velocity` ± `initial_velocity_sigma` at the first fix (the paper's
    /// vehicle starts at rest).
    Prior,
}

impl PositionConfig {
    /// The paper's values: σa = 0.05 m/s²/√Hz, GPS σ = 0.07 m on every axis; no
    /// accelerometer-bias state; gate at 99.99 %. Not in the paper: the initial velocity
    /// comes from the aiding (the paper's vehicle starts at rest, so it assumed 0 ± 1 m/s;
    /// [`VelocitySource::Prior`] restores that), and position resets after 7 s of rejection. Attitude
    /// coupling on with τ = 10 s (not in the paper, whose filters are fully decoupled: set it
    /// to 0 for that): without it the position filter is over-confident by the tilt error,
    /// ANEES 6.2 instead of 6 and errors of 3.9σ after a 20 s GPS outage.
    pub fn paper() -> Self {
        Self {
            accel_noise_density: paper::ACCEL_NOISE_DENSITY,
            estimate_accel_bias: false,
            accel_bias_random_walk_density: 1e-3,
            initial_accel_bias_sigma: 0.1,
            gps_sigma: paper::GPS_SIGMA,
            gps_vertical_sigma: paper::GPS_SIGMA,
            gps_velocity_sigma: 0.1,
            initial_velocity_source: VelocitySource::Aiding,
            initial_velocity: [0.0; 3],
            initial_velocity_sigma: 1.0,
            gps_reset_timeout: 7.0,
            gate_probability: 0.9999,
            gps_gate: 0.0,
            gps_velocity_gate: 0.0,
            attitude_coupling_time: 10.0,
            covariance_period: 0.01,
            max_specific_force: DEFAULT_MAX_SPECIFIC_FORCE,
            clipped_accel_sigma: super::CLIPPED_ACCEL_SIGMA,
            adaptive_accel_noise: false,
            vibration_cutoff: crate::vibration::DEFAULT_VIBRATION_CUTOFF,
            baro_sigma: DEFAULT_BARO_SIGMA,
            baro_gate: 0.0,
            baro_bias_random_walk: DEFAULT_BARO_BIAS_RANDOM_WALK,
            baro_ground_effect_height: DEFAULT_BARO_GROUND_EFFECT_HEIGHT,
            baro_reset_timeout: 5.0,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        // Upper bounds keep every squared value well inside the covariance's range: σ of
        // 10 km or 1 km/s, densities of 100 are beyond any real sensor.
        // Below 2 g no accelerometer exists (and gravity alone is 1 g).
        let force = within(
            "max_specific_force",
            self.max_specific_force,
            19.6,
            10_000.0,
            "19.6 (2 g) <= force <= 10000 m/s²",
        )?;
        within(
            "accel_noise_density",
            self.accel_noise_density,
            0.0,
            100.0,
            "0 <= density <= 100 m/s²/√Hz",
        )?;
        within(
            "accel_bias_random_walk_density",
            self.accel_bias_random_walk_density,
            0.0,
            100.0,
            "0 <= density <= 100 m/s³/√Hz",
        )?;
        within(
            "initial_accel_bias_sigma",
            self.initial_accel_bias_sigma,
            f64::MIN_POSITIVE,
            force,
            "0 < sigma <= max_specific_force",
        )?;
        let metres = "0 < sigma <= 10000 m";
        within("gps_sigma", self.gps_sigma, f64::MIN_POSITIVE, 1e4, metres)?;
        within(
            "gps_vertical_sigma",
            self.gps_vertical_sigma,
            f64::MIN_POSITIVE,
            1e4,
            metres,
        )?;
        let speed = "0 < sigma <= 1000 m/s";
        within(
            "gps_velocity_sigma",
            self.gps_velocity_sigma,
            f64::MIN_POSITIVE,
            1e3,
            speed,
        )?;
        for &v in &self.initial_velocity {
            within("initial_velocity", v, -1e4, 1e4, "|v| <= 10000 m/s")?;
        }
        within(
            "initial_velocity_sigma",
            self.initial_velocity_sigma,
            f64::MIN_POSITIVE,
            1e4,
            "0 < sigma <= 10000 m/s",
        )?;
        non_negative("gps_reset_timeout", self.gps_reset_timeout)?;
        gate_probability("gate_probability", self.gate_probability)?;
        gate_threshold("gps_gate", self.gps_gate, self.gate_probability)?;
        gate_threshold(
            "gps_velocity_gate",
            self.gps_velocity_gate,
            self.gate_probability,
        )?;
        within(
            "baro_sigma",
            self.baro_sigma,
            f64::MIN_POSITIVE,
            1e4,
            metres,
        )?;
        gate_threshold("baro_gate", self.baro_gate, self.gate_probability)?;
        within(
            "baro_bias_random_walk",
            self.baro_bias_random_walk,
            0.0,
            100.0,
            "0 <= density <= 100 m/√s",
        )?;
        let height = "0 <= height <= 10000 m";
        within(
            "baro_ground_effect_height",
            self.baro_ground_effect_height,
            0.0,
            1e4,
            height,
        )?;
        non_negative("baro_reset_timeout", self.baro_reset_timeout)?;
        let tau = non_negative("attitude_coupling_time", self.attitude_coupling_time)?;
        if tau > 0.0 {
            within(
                "attitude_coupling_time",
                tau,
                MIN_ATTITUDE_COUPLING_TIME,
                1e6,
                "0 (off) or 0.01 <= tau <= 1e6 s",
            )?;
        }
        crate::attitude::config::covariance_period(self.covariance_period)?;
        crate::attitude::config::vibration_cutoff(self.vibration_cutoff)?;
        built_in(
            "adaptive_accel_noise",
            self.adaptive_accel_noise,
            cfg!(feature = "vibration"),
            "vibration",
        )?;
        built_in(
            "estimate_accel_bias",
            self.estimate_accel_bias,
            cfg!(feature = "accel-bias"),
            "accel-bias",
        )?;
        if self.estimate_accel_bias && self.attitude_coupling_time > 0.0 {
            // Measured: with a real bias present the 12-state combination is inconsistent
            // (bias errors of 3σ), so it is refused rather than shipped.
            return Err(Error::new(
                "attitude_coupling_time",
                ErrorKind::OutOfRange {
                    value: self.attitude_coupling_time,
                    allowed: "0 when estimate_accel_bias is set (the two cannot be combined yet)",
                },
            ));
        }
        Ok(())
    }

    /// Where the optional blocks sit in the error state.
    pub fn layout(&self) -> crate::accel::Layout {
        crate::accel::Layout::new(self.estimate_accel_bias, self.attitude_coupling_time > 0.0)
    }

    /// Number of error states: 6, +3 with the accelerometer bias, +3 with attitude coupling.
    pub fn states(&self) -> usize {
        self.layout().states()
    }
}

impl Default for PositionConfig {
    fn default() -> Self {
        Self::paper()
    }
}
