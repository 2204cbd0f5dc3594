//! Synthetic sensor recordings along an analytic [`Manoeuvre`], with exact truth.

use crate::error::{FieldError, check_non_negative, check_positive, check_range};
use crate::kinematic::{Manoeuvre, Trajectory};
use crate::sensors::{BaroSpec, Barometer, Gyro, Noise};
use helistate_core::paper;
use helistate_core::rotation::{to_xyzw, wrap_angle};
use helistate_core::tilt::{InclinometerModel, tilt_of};
use nalgebra::Vector3;

/// Rates and noise of a synthetic recording (SI units). Read from the keyword options of
/// Python's `helistate.synthetic_recording` (serde: unknown keys refused, missing ones keep
/// [`SyntheticScenario::paper`]'s values), checked by [`SyntheticScenario::validate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SyntheticScenario {
    /// Trajectory ([`Manoeuvre::lively`] from Python unless `trajectory` names another).
    #[serde(skip)]
    pub manoeuvre: Manoeuvre,
    /// A named trajectory of accelerated flight in place of `manoeuvre`.
    pub trajectory: Trajectory,
    /// What the inclinometers sense: "gravity" (the seed's ideal sensor, the default) or
    /// "specific_force" (a physical one: the tilt of the specific force through a lag).
    pub inclinometer_model: InclinometerModel,
    /// First-order lag of a specific-force inclinometer [s].
    pub inclinometer_lag: f64,
    /// Length [s].
    pub duration: f64,
    /// Gyro rate [Hz].
    pub gyro_rate: f64,
    /// IMU timestamp jitter as a fraction of the period (uniform in ±jitter, < 0.5): makes Δt
    /// irregular and puts aiding samples between IMU samples. Noise follows each actual Δt.
    pub imu_jitter: f64,
    /// Inclinometer rate [Hz].
    pub inclinometer_rate: f64,
    /// Compass rate [Hz].
    pub compass_rate: f64,
    /// Gyro rate-noise density σr [rad/s/√Hz].
    pub gyro_rate_noise_density: f64,
    /// Gyro rate-random-walk density σw [rad/s²/√Hz].
    pub gyro_rate_random_walk_density: f64,
    /// Mean of the initial gyro bias [rad/s].
    pub initial_bias: [f64; 3],
    /// Standard deviation of the initial gyro bias, drawn per axis [rad/s].
    pub initial_bias_sigma: f64,
    /// Inclinometer noise [rad].
    pub inclinometer_sigma: f64,
    /// Compass noise [rad].
    pub compass_sigma: f64,
    /// Accelerometer white-noise density [m/s²/√Hz]; sampled with the gyro (one IMU).
    pub accel_noise_density: f64,
    /// Constant accelerometer bias, body [m/s²].
    pub accel_bias: [f64; 3],
    /// GPS position rate [Hz].
    pub gps_rate: f64,
    /// GPS horizontal position noise [m].
    pub gps_sigma: f64,
    /// GPS vertical position noise [m].
    pub gps_vertical_sigma: f64,
    /// Barometer rate [Hz] (0: no barometer, as in the paper's suite).
    pub baro_rate: f64,
    /// Barometer white noise [m].
    pub baro_sigma: f64,
    /// Height of the barometer's zero below the start [m].
    pub baro_offset: f64,
    /// Barometer drift as it warms [m/s].
    pub baro_drift_rate: f64,
    /// Barometer bias random walk [m/√s].
    pub baro_bias_random_walk: f64,
    /// How low the barometer reads at the ground in the rotor's downwash [m].
    pub baro_ground_effect: f64,
    /// Height above the ground where the downwash error ends [m].
    pub baro_ground_effect_height: f64,
    /// Height of the start above the ground [m] (the trajectory's heights are about the start).
    pub ground_clearance: f64,
}

impl SyntheticScenario {
    /// The paper's sensor values on the [`Manoeuvre::lively`] trajectory for 120 s: gyro and
    /// accelerometers 100 Hz with σr = 0.009 °/s/√Hz, σw = 0.005012 °/s²/√Hz and
    /// σa = 0.05 m/s²/√Hz, inclinometers and compass 10 Hz with σ = 0.01 rad, GPS 5 Hz with
    /// σ = 0.07 m; initial gyro bias drawn with σ = 1 °/s.
    pub fn paper() -> Self {
        let d = std::f64::consts::PI / 180.0;
        Self {
            manoeuvre: Manoeuvre::lively(),
            trajectory: Trajectory::Lively,
            inclinometer_model: InclinometerModel::Gravity,
            inclinometer_lag: 0.0,
            duration: 120.0,
            gyro_rate: 100.0,
            imu_jitter: 0.0,
            inclinometer_rate: 10.0,
            compass_rate: 10.0,
            gyro_rate_noise_density: paper::GYRO_RATE_NOISE_DENSITY,
            gyro_rate_random_walk_density: paper::GYRO_RATE_RANDOM_WALK_DENSITY,
            initial_bias: [0.0; 3],
            initial_bias_sigma: 1.0 * d,
            inclinometer_sigma: paper::INCLINOMETER_SIGMA,
            compass_sigma: paper::COMPASS_SIGMA,
            accel_noise_density: paper::ACCEL_NOISE_DENSITY,
            accel_bias: [0.0; 3],
            gps_rate: paper::GPS_RATE,
            gps_sigma: paper::GPS_SIGMA,
            gps_vertical_sigma: paper::GPS_SIGMA,
            baro_rate: 0.0,
            baro_sigma: 0.3,
            baro_offset: 25.0,
            baro_drift_rate: 0.005,
            baro_bias_random_walk: 0.02,
            baro_ground_effect: 1.5,
            baro_ground_effect_height: 2.0,
            ground_clearance: 1000.0,
        }
    }

    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (field, v) in [
            ("duration", self.duration),
            ("gyro_rate", self.gyro_rate),
            ("inclinometer_rate", self.inclinometer_rate),
            ("compass_rate", self.compass_rate),
            ("gps_rate", self.gps_rate),
        ] {
            check_positive(field, v)?;
        }
        for (field, v) in [
            ("gyro_rate_noise_density", self.gyro_rate_noise_density),
            (
                "gyro_rate_random_walk_density",
                self.gyro_rate_random_walk_density,
            ),
            ("initial_bias_sigma", self.initial_bias_sigma),
            ("inclinometer_sigma", self.inclinometer_sigma),
            ("compass_sigma", self.compass_sigma),
            ("accel_noise_density", self.accel_noise_density),
            ("gps_sigma", self.gps_sigma),
            ("gps_vertical_sigma", self.gps_vertical_sigma),
            ("baro_rate", self.baro_rate),
            ("baro_sigma", self.baro_sigma),
            ("baro_bias_random_walk", self.baro_bias_random_walk),
            ("baro_ground_effect", self.baro_ground_effect),
            ("baro_ground_effect_height", self.baro_ground_effect_height),
            ("ground_clearance", self.ground_clearance),
        ] {
            check_non_negative(field, v)?;
        }
        check_range("baro_offset", self.baro_offset, -1e4, 1e4)?;
        check_range("baro_drift_rate", self.baro_drift_rate, -10.0, 10.0)?;
        for (field, a) in [
            ("initial_bias", self.initial_bias),
            ("accel_bias", self.accel_bias),
        ] {
            if !a.iter().all(|x| x.is_finite()) {
                return Err(FieldError::new(field, "values must be finite"));
            }
        }
        check_range("imu_jitter", self.imu_jitter, 0.0, 0.49)?;
        check_range("inclinometer_lag", self.inclinometer_lag, 0.0, 10.0)?;
        if self.duration * self.gyro_rate > 1e9 {
            return Err(FieldError::new(
                "duration",
                "duration × gyro_rate exceeds 1e9 samples",
            ));
        }
        Ok(())
    }
}

impl Default for SyntheticScenario {
    fn default() -> Self {
        Self::paper()
    }
}

/// A synthetic recording with its truth.
#[derive(Debug, Clone, Default)]
pub struct SyntheticRecording {
    /// Gyro timestamps [s].
    pub gyro_t: Vec<f64>,
    /// Gyro samples [rad/s].
    pub gyro: Vec<[f64; 3]>,
    /// Inclinometer timestamps [s].
    pub inclinometer_t: Vec<f64>,
    /// Inclinometer `[roll, pitch]` [rad].
    pub inclinometer: Vec<[f64; 2]>,
    /// Compass timestamps [s].
    pub compass_t: Vec<f64>,
    /// Compass heading [rad].
    pub compass: Vec<f64>,
    /// True attitude `[x, y, z, w]` at each gyro time.
    pub truth_quaternion: Vec<[f64; 4]>,
    /// True gyro bias at each gyro time [rad/s].
    pub truth_bias: Vec<[f64; 3]>,
    /// Accelerometer timestamps [s] (the gyro's).
    pub accel_t: Vec<f64>,
    /// Specific force, body [m/s²].
    pub accel: Vec<[f64; 3]>,
    /// GPS timestamps [s].
    pub gps_t: Vec<f64>,
    /// GPS position, NED [m].
    pub gps: Vec<[f64; 3]>,
    /// True position at each gyro time, NED [m].
    pub truth_position: Vec<[f64; 3]>,
    /// True velocity at each gyro time, NED [m/s].
    pub truth_velocity: Vec<[f64; 3]>,
    /// Barometer timestamps [s].
    pub baro_t: Vec<f64>,
    /// Barometric height [m], above the barometer's zero.
    pub baro: Vec<f64>,
}

/// Sample times `k / rate` for `k = 0, 1, …` up to `duration`; computed by division so that
/// streams at commensurate rates share exactly equal timestamps.
pub fn sample_times(rate: f64, duration: f64) -> impl Iterator<Item = f64> {
    (0_u64..)
        .map(move |k| k as f64 / rate)
        .take_while(move |&t| t <= duration + 1e-9)
}

/// Generates the recording of `scenario` with noise seed `seed`.
pub fn synthetic_recording(scenario: &SyntheticScenario, seed: u64) -> SyntheticRecording {
    let mut noise = Noise::new(seed);
    // Translational sensors draw from their own stream, so adding them (or changing their
    // rates) leaves the attitude sensors' noise of a seed unchanged.
    let mut translational = Noise::new(seed ^ 0x005E_ED0F_7A4A_5E45);
    let named = Manoeuvre::of(scenario.trajectory);
    let m = named.as_ref().unwrap_or(&scenario.manoeuvre);
    let mut gyro = Gyro {
        rate_noise_density: scenario.gyro_rate_noise_density,
        rate_random_walk_density: scenario.gyro_rate_random_walk_density,
        bias: Vector3::zeros(),
    };
    gyro.bias = Vector3::from(scenario.initial_bias) + noise.vector(scenario.initial_bias_sigma);
    let mut rec = SyntheticRecording::default();
    let mut t_prev = 0.0;
    let period = 1.0 / scenario.gyro_rate;
    for (k, nominal_t) in sample_times(scenario.gyro_rate, scenario.duration).enumerate() {
        let t = if k == 0 || scenario.imu_jitter == 0.0 {
            nominal_t
        } else {
            let u: f64 = translational.uniform() * 2.0 - 1.0;
            nominal_t + u * scenario.imu_jitter * period
        };
        let dt = t - t_prev;
        let w = gyro.sample(&mut noise, &m.body_rate(t), dt);
        t_prev = t;
        rec.gyro_t.push(t);
        rec.gyro.push(w.into());
        rec.truth_quaternion.push(to_xyzw(&m.quaternion(t)));
        rec.truth_bias.push(gyro.bias.into());
        let f = m.specific_force(t)
            + Vector3::from(scenario.accel_bias)
            + translational.white(scenario.accel_noise_density, dt);
        rec.accel_t.push(t);
        rec.accel.push(f.into());
        let (r, v, _) = m.translation(t);
        rec.truth_position.push(r.into());
        rec.truth_velocity.push(v.into());
    }
    for t in sample_times(scenario.gps_rate, scenario.duration) {
        let (r, _, _) = m.translation(t);
        let n = Vector3::new(
            scenario.gps_sigma * translational.normal(),
            scenario.gps_sigma * translational.normal(),
            scenario.gps_vertical_sigma * translational.normal(),
        );
        rec.gps_t.push(t);
        rec.gps.push((r + n).into());
    }
    if scenario.baro_rate > 0.0 {
        // Its own stream: a barometer added leaves every other sensor's noise unchanged.
        let mut baro_noise = Noise::new(seed ^ 0x0BA2_0BA2_0BA2_0BA2);
        let s = scenario;
        let mut baro = Barometer::new(&BaroSpec {
            rate: s.baro_rate,
            sigma: s.baro_sigma,
            offset: s.baro_offset,
            drift_rate: s.baro_drift_rate,
            bias_random_walk: s.baro_bias_random_walk,
            ground_effect: s.baro_ground_effect,
            ground_effect_height: s.baro_ground_effect_height,
            ground_clearance: s.ground_clearance,
        });
        let start = m.translation(0.0).0.z;
        for t in sample_times(s.baro_rate, s.duration) {
            let height = start - m.translation(t).0.z;
            rec.baro_t.push(t);
            rec.baro.push(baro.sample(&mut baro_noise, t, height));
        }
    }
    let mut sensed = PhysicalInclinometer::new(m, scenario.inclinometer_lag);
    for t in sample_times(scenario.inclinometer_rate, scenario.duration) {
        let (roll, pitch) = match scenario.inclinometer_model {
            InclinometerModel::Gravity => {
                let (roll, pitch, _) = m.quaternion(t).euler_angles();
                (roll, pitch)
            }
            InclinometerModel::SpecificForce => {
                let [roll, pitch] = tilt_of(&sensed.at(t));
                (roll, pitch)
            }
        };
        rec.inclinometer_t.push(t);
        rec.inclinometer.push([
            wrap_angle(roll + scenario.inclinometer_sigma * noise.normal()),
            pitch + scenario.inclinometer_sigma * noise.normal(),
        ]);
    }
    for t in sample_times(scenario.compass_rate, scenario.duration) {
        let (_, _, yaw) = m.quaternion(t).euler_angles();
        rec.compass_t.push(t);
        rec.compass
            .push(wrap_angle(yaw + scenario.compass_sigma * noise.normal()));
    }
    rec
}

/// A physical inclinometer on a manoeuvre: the body specific force through a first-order lag
/// of time constant `lag`, integrated exactly (`e^{−Δt/τ}`) in steps of at most
/// [`PhysicalInclinometer::STEP`] between readings.
struct PhysicalInclinometer<'a> {
    manoeuvre: &'a Manoeuvre,
    lag: f64,
    state: Option<(f64, Vector3<f64>)>,
}

impl<'a> PhysicalInclinometer<'a> {
    const STEP: f64 = 1e-3;

    fn new(manoeuvre: &'a Manoeuvre, lag: f64) -> Self {
        Self {
            manoeuvre,
            lag,
            state: None,
        }
    }

    /// The sensed specific force at `t` (non-decreasing).
    fn at(&mut self, t: f64) -> Vector3<f64> {
        let f = |t| self.manoeuvre.specific_force(t);
        if self.lag <= 0.0 {
            return f(t);
        }
        let (mut tl, mut x) = self.state.unwrap_or((t, f(t)));
        while tl < t {
            let dt = (t - tl).min(Self::STEP);
            tl += dt;
            x += (f(tl) - x) * (1.0 - (-dt / self.lag).exp());
        }
        self.state = Some((t, x));
        x
    }
}
