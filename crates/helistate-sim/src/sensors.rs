//! Sensor noise models of docs/DESIGN.md §3, seeded so that a run is reproducible bit for bit.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Seeded source of Gaussian noise.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    /// A generator for `seed`; the same seed gives the same sequence on every platform.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One standard normal draw.
    pub fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    /// One draw uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// Three independent draws with standard deviation `sigma`.
    pub fn vector(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }

    /// One sample of three-axis white noise of density `density` over an interval `dt`
    /// (standard deviation `density/√dt`); zero, without a draw, when `dt` is not positive
    /// (the first sample of a stream).
    pub fn white(&mut self, density: f64, dt: f64) -> Vector3<f64> {
        if dt > 0.0 {
            self.vector(density / dt.sqrt())
        } else {
            Vector3::zeros()
        }
    }
}

/// A three-axis gyro: `ω_m = ω + b + n_r`, `ḃ = n_w` (docs/DESIGN.md §3).
///
/// Sampling white noise of density `σ_r` at interval `Δt` gives a per-sample standard
/// deviation `σ_r/√Δt`; the bias walks by `σ_w √Δt` per sample.
#[derive(Debug, Clone)]
pub struct Gyro {
    /// Rate-noise density [rad/s/√Hz].
    pub rate_noise_density: f64,
    /// Rate-random-walk density [rad/s²/√Hz].
    pub rate_random_walk_density: f64,
    /// Current bias [rad/s].
    pub bias: Vector3<f64>,
}

impl Gyro {
    /// One sample of true rate `omega` after `dt` since the previous one.
    pub fn sample(&mut self, noise: &mut Noise, omega: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        if dt > 0.0 {
            self.bias += noise.vector(self.rate_random_walk_density * dt.sqrt());
        }
        omega + self.bias + noise.white(self.rate_noise_density, dt)
    }
}

/// A barometer's rate and errors ([`Barometer`]); none in the paper's suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaroSpec {
    /// Sample rate [Hz] (0: no barometer).
    pub rate: f64,
    /// White noise [m].
    pub sigma: f64,
    /// Height of its zero below the start [m].
    pub offset: f64,
    /// Drift as it warms [m/s].
    pub drift_rate: f64,
    /// Bias random walk [m/√s].
    pub bias_random_walk: f64,
    /// How low it reads at the ground in the rotor's downwash [m].
    pub ground_effect: f64,
    /// Height above the ground where the downwash error ends [m] (about a rotor diameter).
    pub ground_effect_height: f64,
    /// Height of the start above the ground [m].
    pub ground_clearance: f64,
}

impl Default for BaroSpec {
    /// No barometer; its errors, once given a rate, those of a MEMS barometer on a small
    /// helicopter (0.3 m, its zero 25 m off, 5 mm/s of drift, 0.02 m/√s of walk, reading
    /// 1.5 m low at the ground, nothing from 2 m up), the start far above the ground.
    fn default() -> Self {
        Self {
            rate: 0.0,
            sigma: 0.3,
            offset: 25.0,
            drift_rate: 0.005,
            bias_random_walk: 0.02,
            ground_effect: 1.5,
            ground_effect_height: 2.0,
            ground_clearance: 1000.0,
        }
    }
}

/// A barometer's error model (docs/DESIGN.md §3): the true height plus the barometer's own
/// zero (`offset`), a drift as it warms (`drift_rate`), a bias random walk (weather and
/// temperature), white noise, and the static-pressure rise of the rotor's downwash near the
/// ground, which makes it read low: by `ground_effect` at the ground, tapering linearly to
/// nothing at `ground_effect_height` (ground effect reaches about one rotor diameter up,
/// Cheeseman & Bennett 1955; PX4 EKF2 allows 4 m of it by default, `EKF2_GND_EFF_DZ`).
#[derive(Debug, Clone, PartialEq)]
pub struct Barometer {
    spec: BaroSpec,
    /// Current random-walk bias [m] and the time of the last reading.
    walk: f64,
    last: Option<f64>,
}

impl Barometer {
    /// A barometer with the errors of `spec`, its random walk at zero.
    pub fn new(spec: &BaroSpec) -> Self {
        Self {
            spec: spec.clone(),
            walk: 0.0,
            last: None,
        }
    }

    /// The downwash error [m] at `above_ground` [m] (negative: it reads low).
    pub fn ground_effect_error(&self, above_ground: f64) -> f64 {
        let s = &self.spec;
        if s.ground_effect_height <= 0.0 {
            return 0.0;
        }
        let share = (1.0 - above_ground.max(0.0) / s.ground_effect_height).max(0.0);
        -s.ground_effect * share
    }

    /// The reading at `t` of a vehicle at `height` [m] above the start (`ground_clearance`
    /// above the ground there).
    pub fn sample(&mut self, noise: &mut Noise, t: f64, height: f64) -> f64 {
        let s = &self.spec;
        if let Some(tl) = self.last {
            let dt = (t - tl).max(0.0);
            self.walk += s.bias_random_walk * dt.sqrt() * noise.normal();
        }
        self.last = Some(t);
        height
            + s.offset
            + s.drift_rate * t
            + self.walk
            + self.ground_effect_error(s.ground_clearance + height)
            + s.sigma * noise.normal()
    }
}
