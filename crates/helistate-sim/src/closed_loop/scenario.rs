//! A closed-loop scenario: vehicle, commands, timing, the sensor suite and the estimator.
//! Every field is SI; [`Scenario::validate`] names the first bad field and its allowed range.

use super::suite::SensorSuite;
use crate::heli::HelicopterParams;
use crate::sdre::SdreSpec;
use helistate_core::navigator::NavigatorConfig;
use std::fmt;

/// Commanded attitude and height, reached through a rate limit from the trim attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSpec {
    /// Roll [rad].
    pub phi: f64,
    /// Pitch [rad].
    pub theta: f64,
    /// Yaw [rad].
    pub psi: f64,
    /// Height above the start [m].
    pub height: f64,
    /// Rate limit of the attitude commands [rad/s] (a pilot or guidance loop's shaping; the
    /// seed's step is not flyable unshaped by a full-scale aircraft).
    pub rate_limit: f64,
    /// Time the commands start [s]; before it the aircraft holds its hover trim.
    pub start: f64,
}

/// Everything one closed-loop run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The helicopter.
    pub vehicle: HelicopterParams,
    /// Length of the run [s].
    pub duration: f64,
    /// Integration step of the dynamics [s]; every sensor and control period must be a whole
    /// number of steps.
    pub dynamics_step: f64,
    /// Controller (SDRE) rate [Hz].
    pub control_rate: f64,
    /// Controller design: factorisation and Bryson maxima.
    pub controller: SdreSpec,
    /// Commands.
    pub command: CommandSpec,
    /// Sensors.
    pub sensors: SensorSuite,
    /// The estimator's configuration (what it believes about the sensors).
    pub estimator: NavigatorConfig,
}

/// A scenario field out of range.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// Dotted field name, e.g. `sensors.gps.rate`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for ScenarioError {}

pub(crate) fn bad(field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        field: field.into(),
        message: message.into(),
    }
}

pub(crate) fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(
            field,
            format!("value {v} is out of range (allowed: [{lo}, {hi}])"),
        ))
    }
}

/// Whole number of `step`s in `period`, or an error naming `field`.
pub(crate) fn steps_per(field: &str, rate: f64, step: f64) -> Result<usize, ScenarioError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(bad(field, format!("rate {rate} Hz must be positive")));
    }
    let n = 1.0 / (rate * step);
    let k = n.round();
    if k < 1.0 || (n - k).abs() > 1e-6 * n {
        return Err(bad(
            field,
            format!(
                "rate {rate} Hz is not a whole fraction of the dynamics rate {} Hz",
                1.0 / step
            ),
        ));
    }
    Ok(k as usize)
}

impl Scenario {
    /// The seed's experiment on `vehicle` ("a109" or "xcell"): commands θ = 20°, φ = −30°,
    /// ψ = 0, h = 0 rate-limited at 10 °/s from t = 1 s; the seed's sensor suite; SDRE at
    /// 50 Hz; dynamics at 5 ms. 15 s on the A109 and 10 s on the X-Cell keep the advance ratio
    /// below 0.25, inside the quasi-steady rotor model's validity (μ ≤ 0.4, reference file §4).
    pub fn paper(vehicle: &str) -> Result<Self, ScenarioError> {
        let params =
            HelicopterParams::builtin(vehicle).map_err(|e| bad("vehicle", e.to_string()))?;
        let d = std::f64::consts::PI / 180.0;
        let duration = if vehicle == "xcell" { 10.0 } else { 15.0 };
        Ok(Self {
            vehicle: params,
            duration,
            dynamics_step: crate::heli::integrate::DEFAULT_STEP,
            control_rate: 50.0,
            controller: SdreSpec::default(),
            command: CommandSpec {
                phi: -30.0 * d,
                theta: 20.0 * d,
                psi: 0.0,
                height: 0.0,
                rate_limit: 10.0 * d,
                start: 1.0,
            },
            sensors: SensorSuite::paper(),
            estimator: NavigatorConfig::paper(),
        })
    }

    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.vehicle
            .validate()
            .map_err(|e| bad(format!("vehicle.{}", e.field), e.message))?;
        check_range("duration", self.duration, 1e-3, 3600.0)?;
        check_range("dynamics_step", self.dynamics_step, 1e-4, 0.02)?;
        steps_per("control_rate", self.control_rate, self.dynamics_step)?;
        self.controller.validate().map_err(|(name, v)| {
            bad(
                format!("controller.{name}"),
                format!("value {v} is out of range (allowed: > 0)"),
            )
        })?;
        let c = &self.command;
        let d = std::f64::consts::PI / 180.0;
        check_range("command.phi", c.phi, -60.0 * d, 60.0 * d)?;
        check_range("command.theta", c.theta, -30.0 * d, 30.0 * d)?;
        check_range("command.psi", c.psi, -180.0 * d, 180.0 * d)?;
        check_range("command.height", c.height, -100.0, 100.0)?;
        check_range("command.rate_limit", c.rate_limit, 1e-3, 10.0)?;
        check_range("command.start", c.start, 0.0, self.duration)?;
        self.sensors.validate(self.dynamics_step)?;
        self.estimator
            .validate()
            .map_err(|e| bad(format!("estimator.{}", e.field), format!("{e}")))
    }
}
