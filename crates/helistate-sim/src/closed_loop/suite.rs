//! The sensor suite of docs/DESIGN.md §3 on the simulated helicopter: three gyros (rate noise and rate
//! random walk), three accelerometers, compass, two inclinometers and GPS, each with its own
//! rate, noise and optional bias, dropout windows and outlier injection. One seeded generator
//! per sensor, so that changing one sensor leaves the others' noise of a seed unchanged and a
//! run is reproducible bit for bit from its seed.

use crate::error::{FieldError, check_range, steps_per};
pub use crate::sensors::BaroSpec;
use crate::sensors::{Barometer, Gyro, Noise};
use crate::vibration::{Rotors, Vibration, VibrationSpec, clip};
use helistate_core::paper;
use helistate_core::rotation::wrap_angle;
use helistate_core::tilt::{InclinometerModel, tilt_of};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Dropouts and outliers of one sensor.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Faults {
    /// Windows `[start, end)` [s] in which the sensor delivers nothing.
    pub dropouts: Vec<[f64; 2]>,
    /// Probability that a sample is an outlier.
    pub outlier_probability: f64,
    /// Size of an outlier, in standard deviations of the sensor's noise (sign random).
    pub outlier_sigmas: f64,
}

impl Faults {
    fn validate(&self, field: &str) -> Result<(), FieldError> {
        for (i, w) in self.dropouts.iter().enumerate() {
            let f = format!("{field}.dropouts[{i}]");
            if !(w[0].is_finite() && w[1].is_finite() && w[0] >= 0.0 && w[1] > w[0]) {
                return Err(FieldError::new(
                    f,
                    format!("window {w:?} must satisfy 0 <= start < end"),
                ));
            }
        }
        check_range(
            &format!("{field}.outlier_probability"),
            self.outlier_probability,
            0.0,
            1.0,
        )?;
        check_range(
            &format!("{field}.outlier_sigmas"),
            self.outlier_sigmas,
            0.0,
            1e4,
        )
    }

    /// Whether the dropout windows together cover `[start, end)`: the sensor says nothing then.
    pub fn covers(&self, start: f64, end: f64) -> bool {
        let mut windows = self.dropouts.clone();
        windows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut reached = start;
        for w in windows {
            if w[0] > reached {
                break;
            }
            reached = reached.max(w[1]);
        }
        reached >= end
    }

    fn dropped(&self, t: f64) -> bool {
        self.dropouts.iter().any(|w| t >= w[0] && t < w[1])
    }

    /// Outlier offset for one scalar sample of noise `sigma`, or 0.
    fn outlier(&self, noise: &mut Noise, sigma: f64) -> f64 {
        if self.outlier_probability > 0.0 && noise.uniform() < self.outlier_probability {
            let sign = if noise.uniform() < 0.5 { -1.0 } else { 1.0 };
            sign * self.outlier_sigmas * sigma
        } else {
            0.0
        }
    }
}

/// Gyros and accelerometers, sampled together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuSpec {
    /// Sample rate [Hz].
    pub rate: f64,
    /// Gyro rate-noise density σr [rad/s/√Hz].
    pub gyro_rate_noise_density: f64,
    /// Gyro rate-random-walk density σw [rad/s²/√Hz].
    pub gyro_rate_random_walk_density: f64,
    /// Initial gyro bias [rad/s].
    pub gyro_bias: [f64; 3],
    /// Accelerometer noise density σa [m/s²/√Hz].
    pub accel_noise_density: f64,
    /// Constant accelerometer bias [m/s²].
    pub accel_bias: [f64; 3],
    /// Gyro range [rad/s]: readings beyond ±range clip, per axis (0: no limit).
    pub gyro_range: f64,
    /// Accelerometer range [m/s²], as `gyro_range` (e.g. 78.45 for ±8 g).
    pub accel_range: f64,
    /// Rotor and broadband vibration, and the anti-alias filter (none by default).
    pub vibration: VibrationSpec,
}

/// A scalar-noise aiding sensor (compass; the two inclinometers share one spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AidingSpec {
    /// Sample rate [Hz].
    pub rate: f64,
    /// White-noise standard deviation [rad].
    pub sigma: f64,
    /// Constant bias [rad] (inclinometers: the same on roll and pitch).
    pub bias: f64,
    /// Unmodelled latency [s]: each sample reads the truth this long before its time stamp
    /// (a whole number of IMU periods; 0 by default).
    pub latency: f64,
    /// Dropouts and outliers.
    pub faults: Faults,
    /// Inclinometers only: what they sense, "gravity" (the seed's ideal sensor: roll and
    /// pitch themselves) or "specific_force" (a pendulum, fluid or MEMS sensor: the tilt of
    /// the specific force through a first-order lag).
    pub model: InclinometerModel,
    /// Inclinometers only: that lag's time constant [s] (specific force).
    pub lag: f64,
}

/// GPS position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsSpec {
    /// Sample rate [Hz].
    pub rate: f64,
    /// Horizontal (north, east) noise [m].
    pub sigma: f64,
    /// Vertical noise [m].
    pub vertical_sigma: f64,
    /// Constant bias, NED [m].
    pub bias: [f64; 3],
    /// Unmodelled latency [s], as [`AidingSpec::latency`].
    pub latency: f64,
    /// Dropouts and outliers.
    pub faults: Faults,
}

/// The whole suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSuite {
    /// Gyros and accelerometers.
    pub imu: ImuSpec,
    /// Compass (heading).
    pub compass: AidingSpec,
    /// Inclinometers (roll, pitch).
    pub inclinometer: AidingSpec,
    /// GPS position.
    pub gps: GpsSpec,
    /// Barometer.
    pub baro: BaroSpec,
}

impl SensorSuite {
    /// The first aiding sensor that a filter needs to start (inclinometer and compass for the
    /// attitude, GPS for the position) whose dropouts cover the whole of `[0, duration)`, as
    /// its field name.
    pub fn silent_throughout(&self, duration: f64) -> Option<&'static str> {
        [
            (
                "sensors.inclinometer.faults.dropouts",
                &self.inclinometer.faults,
            ),
            ("sensors.compass.faults.dropouts", &self.compass.faults),
            ("sensors.gps.faults.dropouts", &self.gps.faults),
        ]
        .into_iter()
        .find(|(_, f)| f.covers(0.0, duration))
        .map(|(name, _)| name)
    }
}

impl Default for ImuSpec {
    fn default() -> Self {
        SensorSuite::paper().imu
    }
}

impl Default for AidingSpec {
    /// The paper's compass (the inclinometers have the same values).
    fn default() -> Self {
        SensorSuite::paper().compass
    }
}

impl Default for GpsSpec {
    fn default() -> Self {
        SensorSuite::paper().gps
    }
}

impl Default for SensorSuite {
    fn default() -> Self {
        Self::paper()
    }
}

impl SensorSuite {
    /// The paper's values ([`helistate_core::paper`]): IMU 100 Hz, σr = 0.009 °/s/√Hz, σw = 0.005012 °/s²/√Hz,
    /// σa = 0.05 m/s²/√Hz; compass and inclinometers 10 Hz, σ = 0.01 rad; GPS 5 Hz,
    /// σ = 0.07 m. Gyro bias [0.5, −0.3, 0.2] °/s (inside the filter's ±1 °/s prior), no
    /// other biases, no faults.
    pub fn paper() -> Self {
        let d = std::f64::consts::PI / 180.0;
        let aiding = |rate, sigma| AidingSpec {
            rate,
            sigma,
            bias: 0.0,
            latency: 0.0,
            faults: Faults::default(),
            model: InclinometerModel::Gravity,
            lag: 0.0,
        };
        Self {
            imu: ImuSpec {
                rate: paper::IMU_RATE,
                gyro_rate_noise_density: paper::GYRO_RATE_NOISE_DENSITY,
                gyro_rate_random_walk_density: paper::GYRO_RATE_RANDOM_WALK_DENSITY,
                gyro_bias: [0.5 * d, -0.3 * d, 0.2 * d],
                accel_noise_density: paper::ACCEL_NOISE_DENSITY,
                accel_bias: [0.0; 3],
                gyro_range: 0.0,
                accel_range: 0.0,
                vibration: VibrationSpec::default(),
            },
            compass: aiding(paper::AIDING_RATE, paper::COMPASS_SIGMA),
            inclinometer: aiding(paper::AIDING_RATE, paper::INCLINOMETER_SIGMA),
            gps: GpsSpec {
                rate: paper::GPS_RATE,
                sigma: paper::GPS_SIGMA,
                vertical_sigma: paper::GPS_SIGMA,
                bias: [0.0; 3],
                latency: 0.0,
                faults: Faults::default(),
            },
            baro: BaroSpec::default(),
        }
    }

    /// The same suite with every noise, bias and fault removed (the noise-free baseline).
    pub fn noise_free(&self) -> Self {
        let mut s = self.clone();
        let i = &mut s.imu;
        i.gyro_rate_noise_density = 0.0;
        i.gyro_rate_random_walk_density = 0.0;
        i.gyro_bias = [0.0; 3];
        i.accel_noise_density = 0.0;
        i.accel_bias = [0.0; 3];
        i.vibration = VibrationSpec::default();
        for a in [&mut s.compass, &mut s.inclinometer] {
            a.sigma = 0.0;
            a.bias = 0.0;
            a.faults = Faults::default();
        }
        s.gps.sigma = 0.0;
        s.gps.vertical_sigma = 0.0;
        s.gps.bias = [0.0; 3];
        s.gps.faults = Faults::default();
        let b = &mut s.baro;
        (b.sigma, b.drift_rate, b.bias_random_walk, b.ground_effect) = (0.0, 0.0, 0.0, 0.0);
        s
    }

    /// Checks rates (whole fractions of the dynamics rate, aiding no faster than the IMU),
    /// noise (non-negative) and faults.
    pub fn validate(&self, dynamics_step: f64) -> Result<(), FieldError> {
        let imu_steps = steps_per("sensors.imu.rate", self.imu.rate, dynamics_step)?;
        let i = &self.imu;
        let big = 1.0;
        check_range(
            "sensors.imu.gyro_rate_noise_density",
            i.gyro_rate_noise_density,
            0.0,
            big,
        )?;
        check_range(
            "sensors.imu.gyro_rate_random_walk_density",
            i.gyro_rate_random_walk_density,
            0.0,
            big,
        )?;
        check_range(
            "sensors.imu.accel_noise_density",
            i.accel_noise_density,
            0.0,
            10.0,
        )?;
        for k in 0..3 {
            check_range(
                &format!("sensors.imu.gyro_bias[{k}]"),
                i.gyro_bias[k],
                -0.5,
                0.5,
            )?;
            check_range(
                &format!("sensors.imu.accel_bias[{k}]"),
                i.accel_bias[k],
                -5.0,
                5.0,
            )?;
        }
        check_range("sensors.imu.gyro_range", i.gyro_range, 0.0, 1000.0)?;
        check_range("sensors.imu.accel_range", i.accel_range, 0.0, 10_000.0)?;
        i.vibration.validate("sensors.imu.vibration")?;
        for (name, a) in [
            ("compass", &self.compass),
            ("inclinometer", &self.inclinometer),
        ] {
            let f = format!("sensors.{name}");
            let steps = steps_per(&format!("{f}.rate"), a.rate, dynamics_step)?;
            if steps % imu_steps != 0 {
                return Err(FieldError::new(
                    format!("{f}.rate"),
                    format!(
                        "rate {} Hz must be a whole fraction of the IMU rate",
                        a.rate
                    ),
                ));
            }
            check_range(&format!("{f}.sigma"), a.sigma, 0.0, 1.0)?;
            check_range(&format!("{f}.lag"), a.lag, 0.0, 10.0)?;
            if name == "compass" && (a.model != InclinometerModel::Gravity || a.lag != 0.0) {
                return Err(FieldError::new(
                    format!("{f}.model"),
                    "only the inclinometers sense specific force (allowed: \"gravity\", lag 0)",
                ));
            }
            if a.model == InclinometerModel::SpecificForce && a.latency != 0.0 {
                return Err(FieldError::new(
                    format!("{f}.latency"),
                    "a specific-force inclinometer's delay is its lag (allowed: 0)",
                ));
            }
            check_range(&format!("{f}.bias"), a.bias, -0.5, 0.5)?;
            latency_steps(&format!("{f}.latency"), a.latency, self.imu.rate)?;
            a.faults.validate(&format!("{f}.faults"))?;
        }
        let g = &self.gps;
        let steps = steps_per("sensors.gps.rate", g.rate, dynamics_step)?;
        if steps % imu_steps != 0 {
            return Err(FieldError::new(
                "sensors.gps.rate",
                format!(
                    "rate {} Hz must be a whole fraction of the IMU rate",
                    g.rate
                ),
            ));
        }
        check_range("sensors.gps.sigma", g.sigma, 0.0, 100.0)?;
        check_range("sensors.gps.vertical_sigma", g.vertical_sigma, 0.0, 100.0)?;
        for k in 0..3 {
            check_range(&format!("sensors.gps.bias[{k}]"), g.bias[k], -100.0, 100.0)?;
        }
        latency_steps("sensors.gps.latency", g.latency, self.imu.rate)?;
        g.faults.validate("sensors.gps.faults")?;
        let b = &self.baro;
        if b.rate != 0.0 {
            let steps = steps_per("sensors.baro.rate", b.rate, dynamics_step)?;
            if steps % imu_steps != 0 {
                return Err(FieldError::new(
                    "sensors.baro.rate",
                    format!(
                        "rate {} Hz must be a whole fraction of the IMU rate (or 0: none)",
                        b.rate
                    ),
                ));
            }
        }
        check_range("sensors.baro.sigma", b.sigma, 0.0, 100.0)?;
        check_range("sensors.baro.offset", b.offset, -1e4, 1e4)?;
        check_range("sensors.baro.drift_rate", b.drift_rate, -10.0, 10.0)?;
        check_range(
            "sensors.baro.bias_random_walk",
            b.bias_random_walk,
            0.0,
            10.0,
        )?;
        check_range("sensors.baro.ground_effect", b.ground_effect, 0.0, 100.0)?;
        check_range(
            "sensors.baro.ground_effect_height",
            b.ground_effect_height,
            0.0,
            1000.0,
        )?;
        check_range(
            "sensors.baro.ground_clearance",
            b.ground_clearance,
            0.0,
            1e5,
        )
    }
}

/// `latency` [s] in IMU periods at `imu_rate`, or an error naming `field`.
pub(crate) fn latency_steps(field: &str, latency: f64, imu_rate: f64) -> Result<usize, FieldError> {
    check_range(field, latency, 0.0, 1.0)?;
    let n = latency * imu_rate;
    if (n - n.round()).abs() > 1e-6 {
        return Err(FieldError::new(
            field,
            format!("latency {latency} s must be a whole number of IMU periods (1/{imu_rate} s)"),
        ));
    }
    Ok(n.round() as usize)
}

/// Noise generators and sensor states of one run.
#[derive(Debug, Clone)]
pub struct SensorState {
    gyro: Gyro,
    gyro_noise: Noise,
    accel_noise: Noise,
    compass_noise: Noise,
    inclinometer_noise: Noise,
    gps_noise: Noise,
    baro: Barometer,
    baro_noise: Noise,
    vibration: Option<Vibration>,
    last_imu: Option<f64>,
    /// A specific-force inclinometer's lagged force and the time of its last step.
    sensed_force: Option<(f64, Vector3<f64>)>,
}

/// Which IMU axes clipped in one sample: bits 0–2 accelerometer x, y, z; 3–5 gyro x, y, z.
pub type ClipFlags = u8;

impl SensorState {
    /// Generators for `seed`, one stream per sensor; the vibration's lines at the harmonics
    /// of `rotors`, its broadband noise up to the Nyquist frequency of `dynamics_rate` [Hz].
    pub fn new(suite: &SensorSuite, seed: u64, rotors: Rotors, dynamics_rate: f64) -> Self {
        let stream = |k: u64| Noise::new(seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        Self {
            gyro: Gyro {
                rate_noise_density: suite.imu.gyro_rate_noise_density,
                rate_random_walk_density: suite.imu.gyro_rate_random_walk_density,
                bias: Vector3::from(suite.imu.gyro_bias),
            },
            gyro_noise: stream(1),
            accel_noise: stream(2),
            compass_noise: stream(3),
            inclinometer_noise: stream(4),
            gps_noise: stream(5),
            baro: Barometer::new(&suite.baro),
            baro_noise: stream(7),
            vibration: suite
                .imu
                .vibration
                .is_active()
                .then(|| Vibration::new(&suite.imu.vibration, rotors, dynamics_rate, stream(6))),
            last_imu: None,
            sensed_force: None,
        }
    }

    /// True gyro bias now [rad/s].
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.gyro.bias
    }

    /// Gyro and accelerometer samples at `t` from the true rates and specific force, with
    /// vibration, clipped to the ranges; and which axes clipped.
    pub fn imu(
        &mut self,
        suite: &SensorSuite,
        t: f64,
        rates: &Vector3<f64>,
        specific_force: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>, ClipFlags) {
        let dt = self.last_imu.map_or(0.0, |t0| t - t0);
        self.last_imu = Some(t);
        let mut w = self.gyro.sample(&mut self.gyro_noise, rates, dt);
        let white = self.accel_noise.white(suite.imu.accel_noise_density, dt);
        let mut f = specific_force + Vector3::from(suite.imu.accel_bias) + white;
        if let Some(v) = self.vibration.as_mut() {
            let (vw, vf) = v.at(t);
            w += vw;
            f += vf;
        }
        let (f, accel_clipped) = clip(f, suite.imu.accel_range);
        let (w, gyro_clipped) = clip(w, suite.imu.gyro_range);
        let flags = accel_clipped
            .iter()
            .chain(&gyro_clipped)
            .enumerate()
            .fold(0, |bits, (k, &c)| bits | (u8::from(c) << k));
        (w, f, flags)
    }

    /// Compass heading at `t`, or `None` in a dropout.
    pub fn compass(&mut self, spec: &AidingSpec, t: f64, yaw: f64) -> Option<f64> {
        let n = self.compass_noise.normal() * spec.sigma
            + spec.faults.outlier(&mut self.compass_noise, spec.sigma);
        (!spec.faults.dropped(t)).then(|| wrap_angle(yaw + spec.bias + n))
    }

    /// The true specific force (body) at `t`, for a specific-force inclinometer: one step of
    /// its first-order lag, integrated exactly (`e^{−Δt/τ}`) between IMU samples.
    pub fn sense_specific_force(&mut self, spec: &AidingSpec, t: f64, force: &Vector3<f64>) {
        if spec.model != InclinometerModel::SpecificForce {
            return;
        }
        self.sensed_force = Some(match self.sensed_force {
            Some((tl, x)) if spec.lag > 0.0 => {
                (t, x + (force - x) * (1.0 - (-(t - tl) / spec.lag).exp()))
            }
            _ => (t, *force),
        });
    }

    /// The roll and pitch a specific-force inclinometer senses now (`None` before the first
    /// IMU step, or for the seed's ideal sensor).
    pub fn sensed_tilt(&self) -> Option<[f64; 2]> {
        self.sensed_force.map(|(_, f)| tilt_of(&f))
    }

    /// Inclinometer roll and pitch at `t`, or `None` in a dropout.
    pub fn inclinometers(
        &mut self,
        spec: &AidingSpec,
        t: f64,
        roll: f64,
        pitch: f64,
    ) -> Option<[f64; 2]> {
        let g = &mut self.inclinometer_noise;
        let nr = g.normal() * spec.sigma + spec.faults.outlier(g, spec.sigma);
        let np = g.normal() * spec.sigma + spec.faults.outlier(g, spec.sigma);
        (!spec.faults.dropped(t))
            .then(|| [wrap_angle(roll + spec.bias + nr), pitch + spec.bias + np])
    }

    /// Barometric height at `t` of a vehicle `height` [m] above the start.
    pub fn baro(&mut self, t: f64, height: f64) -> f64 {
        self.baro.sample(&mut self.baro_noise, t, height)
    }

    /// GPS position at `t`, or `None` in a dropout.
    pub fn gps(&mut self, spec: &GpsSpec, t: f64, ned: &Vector3<f64>) -> Option<[f64; 3]> {
        let g = &mut self.gps_noise;
        let mut n = Vector3::zeros();
        for (k, sigma) in [spec.sigma, spec.sigma, spec.vertical_sigma]
            .into_iter()
            .enumerate()
        {
            n[k] = g.normal() * sigma + spec.faults.outlier(g, sigma);
        }
        (!spec.faults.dropped(t)).then(|| (ned + Vector3::from(spec.bias) + n).into())
    }
}
