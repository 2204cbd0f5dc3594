//! A closed-loop scenario: vehicle, commands, timing, the sensor suite and the estimator.
//! Every field is SI; [`Scenario::validate`] names the first bad field and its allowed range.

use super::suite::SensorSuite;
use crate::error::{FieldError, check_range, steps_per};
use crate::heli::HelicopterParams;
use crate::sdre::SdreSpec;
use helistate_core::navigator::NavigatorConfig;
use helistate_core::tilt::InclinometerModel;
use serde::{Deserialize, Serialize};
use std::path::Path;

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
    /// paper's step is not flyable unshaped by a full-scale aircraft).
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

impl Scenario {
    /// The paper's experiment on `vehicle` ("a109" or "xcell"): commands θ = 20°, φ = −30°,
    /// ψ = 0, h = 0 rate-limited at 10 °/s from t = 1 s; the paper's sensor suite; SDRE at
    /// 50 Hz; dynamics at 5 ms. 15 s on the A109 and 10 s on the X-Cell keep the advance ratio
    /// below 0.25, inside the quasi-steady rotor model's validity (μ ≤ 0.4 for the classical flapping forms of NASA TP-1285).
    pub fn paper(vehicle: &str) -> Result<Self, FieldError> {
        if !BUILTIN_VEHICLES.contains(&vehicle) {
            return Err(FieldError::new(
                "vehicle",
                format!("unknown built-in vehicle {vehicle:?} (allowed: {BUILTIN_VEHICLES:?})"),
            ));
        }
        ScenarioFile::paper(vehicle).build()
    }

    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.vehicle
            .validate()
            .map_err(|e| FieldError::new(format!("vehicle.{}", e.field), e.message))?;
        check_range("duration", self.duration, 1e-3, 3600.0)?;
        check_range("dynamics_step", self.dynamics_step, 1e-4, 0.02)?;
        steps_per("control_rate", self.control_rate, self.dynamics_step)?;
        self.controller.validate()?;
        // Named and bounded as scenario files write them: angles in degrees.
        let c = &self.command;
        check_range("command.phi_deg", c.phi.to_degrees(), -60.0, 60.0)?;
        check_range("command.theta_deg", c.theta.to_degrees(), -30.0, 30.0)?;
        check_range("command.psi_deg", c.psi.to_degrees(), -180.0, 180.0)?;
        check_range("command.height", c.height, -100.0, 100.0)?;
        check_range(
            "command.rate_limit_deg_s",
            c.rate_limit.to_degrees(),
            0.05,
            573.0,
        )?;
        check_range("command.start", c.start, 0.0, self.duration)?;
        self.sensors.validate(self.dynamics_step)?;
        self.estimator
            .validate()
            .map_err(|e| FieldError::new(format!("estimator.{}", e.field), format!("{e}")))
    }
}

/// The commands as scenario files and Python write them: angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommandFile {
    /// Roll [deg].
    pub phi_deg: f64,
    /// Pitch [deg].
    pub theta_deg: f64,
    /// Yaw [deg].
    pub psi_deg: f64,
    /// Height above the start [m].
    pub height: f64,
    /// Rate limit of the attitude commands [deg/s].
    pub rate_limit_deg_s: f64,
    /// Time the commands start [s].
    pub start: f64,
}

impl Default for CommandFile {
    /// The paper's: θ = 20°, φ = −30°, ψ = 0, h = 0, shaped at 10 °/s from t = 1 s.
    fn default() -> Self {
        Self {
            phi_deg: -30.0,
            theta_deg: 20.0,
            psi_deg: 0.0,
            height: 0.0,
            rate_limit_deg_s: 10.0,
            start: 1.0,
        }
    }
}

impl CommandFile {
    /// The runner's SI form.
    pub fn spec(&self) -> CommandSpec {
        CommandSpec {
            phi: self.phi_deg.to_radians(),
            theta: self.theta_deg.to_radians(),
            psi: self.psi_deg.to_radians(),
            height: self.height,
            rate_limit: self.rate_limit_deg_s.to_radians(),
            start: self.start,
        }
    }
}

/// The first-order lag [s] of the default scenarios' inclinometers ([`ScenarioFile::new`]):
/// a MEMS inclinometer's output filter, e.g. the 10 Hz setting of Murata's SCL3300
/// (τ = 1/(2π·10 Hz) ≈ 0.016 s) to a damped pendulum's tenths of a second; 0.05 s between.
pub const PHYSICAL_INCLINOMETER_LAG: f64 = 0.05;

/// Built-in vehicles, by the names scenario files use.
pub const BUILTIN_VEHICLES: [&str; 2] = ["a109", "xcell"];

/// A scenario as TOML files and the Python API write it: the one schema of a closed-loop
/// experiment. `vehicle` is a built-in name or a helicopter parameter file; everything else
/// is SI except the command angles. [`ScenarioFile::build`] resolves and validates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// `"a109"`, `"xcell"` or the path of a helicopter parameter TOML.
    pub vehicle: String,
    /// Length of the run [s].
    pub duration: f64,
    /// Integration step of the dynamics [s].
    pub dynamics_step: f64,
    /// Controller rate [Hz].
    pub control_rate: f64,
    /// Controller design.
    pub controller: SdreSpec,
    /// Commands.
    pub command: CommandFile,
    /// Sensors.
    pub sensors: SensorSuite,
    /// The estimator's configuration (the flat `[estimator]` table).
    pub estimator: NavigatorConfig,
}

impl ScenarioFile {
    /// The paper's experiment on `vehicle` (see [`Scenario::paper`]); a parameter file gets the
    /// A109's timing.
    pub fn paper(vehicle: &str) -> Self {
        let duration = if vehicle == "xcell" { 10.0 } else { 15.0 };
        Self {
            vehicle: vehicle.to_owned(),
            duration,
            dynamics_step: crate::heli::integrate::DEFAULT_STEP,
            control_rate: 50.0,
            controller: SdreSpec::default(),
            command: CommandFile::default(),
            sensors: SensorSuite::paper(),
            estimator: NavigatorConfig::paper(),
        }
    }

    /// The default experiment on `vehicle`: [`Self::paper`]'s with physical inclinometers,
    /// which sense the specific force through a [`PHYSICAL_INCLINOMETER_LAG`] lag (in a
    /// banked turn or a climb-out they do not read the attitude), and an estimator that
    /// knows it (`inclinometer_model = "specific_force"`). Only the paper's own experiment
    /// keeps the seed's ideal sensor.
    pub fn new(vehicle: &str) -> Self {
        let mut s = Self::paper(vehicle);
        s.sensors.inclinometer.model = InclinometerModel::SpecificForce;
        s.sensors.inclinometer.lag = PHYSICAL_INCLINOMETER_LAG;
        s.estimator.attitude.inclinometer_model = InclinometerModel::SpecificForce;
        s.estimator.attitude.inclinometer_lag = PHYSICAL_INCLINOMETER_LAG;
        s
    }

    /// A complete document from a partial one: keys not given keep [`Self::new`]'s values for
    /// the document's vehicle; unknown keys and wrong types are errors naming the key.
    pub fn from_partial(doc: toml::Table) -> Result<Self, FieldError> {
        let vehicle = match doc.get("vehicle") {
            None => "a109".to_owned(),
            Some(toml::Value::String(v)) => v.clone(),
            Some(other) => {
                return Err(FieldError::new(
                    "vehicle",
                    format!("expected a string, got {other}"),
                ));
            }
        };
        let base = toml::Table::try_from(Self::new(&vehicle))
            .map_err(|e| FieldError::new("scenario", format!("internal: {e}")))?;
        let mut merged = base;
        merge(&mut merged, doc);
        let value = toml::Value::Table(merged);
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            FieldError::new(path, e.into_inner().to_string().trim_end().to_owned())
        })
    }

    /// Parses scenario TOML text; `base_dir` is where a relative vehicle file is looked for
    /// (the scenario's own folder). `source` names the text in errors.
    pub fn from_toml(text: &str, source: &str, base_dir: &Path) -> Result<Self, FieldError> {
        let mut doc: toml::Table = text
            .parse()
            .map_err(|e| FieldError::new(source, format!("not valid TOML ({e})")))?;
        if let Some(toml::Value::String(v)) = doc.get_mut("vehicle")
            && !BUILTIN_VEHICLES.contains(&v.as_str())
            && Path::new(v.as_str()).is_relative()
        {
            *v = base_dir.join(v.as_str()).to_string_lossy().into_owned();
        }
        Self::from_partial(doc)
    }

    /// TOML text that [`Self::from_toml`] reads back exactly.
    pub fn to_toml(&self) -> Result<String, FieldError> {
        toml::to_string(self)
            .map_err(|e| FieldError::new("scenario", format!("cannot write TOML: {e}")))
    }

    /// The runnable scenario: the vehicle loaded (a parameter file is read only if it is a
    /// regular file of at most [`MAX_VEHICLE_FILE_BYTES`]), everything validated.
    pub fn build(&self) -> Result<Scenario, FieldError> {
        let vehicle = if BUILTIN_VEHICLES.contains(&self.vehicle.as_str()) {
            HelicopterParams::builtin(&self.vehicle)
        } else {
            let text = read_vehicle_file(&self.vehicle)?;
            HelicopterParams::from_toml(&text)
        }
        .map_err(|e| FieldError::new("vehicle", e.to_string()))?;
        let s = Scenario {
            vehicle,
            duration: self.duration,
            dynamics_step: self.dynamics_step,
            control_rate: self.control_rate,
            controller: self.controller,
            command: self.command.spec(),
            sensors: self.sensors.clone(),
            estimator: self.estimator,
        };
        s.validate()?;
        Ok(s)
    }
}

/// Overwrites `base` with `over`, table by table (so a partial document keeps the rest).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Largest helicopter parameter file read [bytes]: far above any real one, and a bound on
/// what a wrong path (a device such as /dev/zero, a log) can make the reader take in.
pub const MAX_VEHICLE_FILE_BYTES: u64 = 1 << 20;

/// A helicopter parameter file's text, refusing what is not a small regular UTF-8 file.
fn read_vehicle_file(path: &str) -> Result<String, FieldError> {
    use std::io::Read;
    let fail = |why: String| {
        FieldError::new(
            "vehicle",
            format!(
                "{path:?} is neither a built-in vehicle {BUILTIN_VEHICLES:?} nor a readable \
                 parameter file ({why})"
            ),
        )
    };
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_VEHICLE_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > MAX_VEHICLE_FILE_BYTES {
        return Err(fail(format!("larger than {MAX_VEHICLE_FILE_BYTES} bytes")));
    }
    String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))
}
