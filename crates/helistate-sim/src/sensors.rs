//! Sensor noise models of docs/DESIGN.md §3, seeded so that a run is reproducible bit for bit.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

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

/// A barometer's error model (docs/DESIGN.md §3): the true height plus the barometer's own
/// zero (`offset`), a drift as it warms (`drift_rate`), a bias random walk (weather and
/// temperature), white noise, and the static-pressure rise of the rotor's downwash near the
/// ground, which makes it read low: by `ground_effect` at the ground, tapering linearly to
/// nothing at `ground_effect_height` (ground effect reaches about one rotor diameter up,
/// Cheeseman & Bennett 1955; PX4 EKF2 allows 4 m of it by default, `EKF2_GND_EFF_DZ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barometer {
    /// White noise [m].
    pub sigma: f64,
    /// Height of the barometer's zero below the start [m].
    pub offset: f64,
    /// Linear drift [m/s].
    pub drift_rate: f64,
    /// Bias random walk [m/√s].
    pub bias_random_walk: f64,
    /// How low it reads at the ground in the rotor's downwash [m].
    pub ground_effect: f64,
    /// Height above the ground where the downwash error ends [m].
    pub ground_effect_height: f64,
    /// Current random-walk bias [m] and the time of the last reading.
    walk: f64,
    last: Option<f64>,
}

impl Barometer {
    /// A barometer with these errors, its random walk at zero.
    pub fn new(
        sigma: f64,
        offset: f64,
        drift_rate: f64,
        bias_random_walk: f64,
        ground_effect: f64,
        ground_effect_height: f64,
    ) -> Self {
        Self {
            sigma,
            offset,
            drift_rate,
            bias_random_walk,
            ground_effect,
            ground_effect_height,
            walk: 0.0,
            last: None,
        }
    }

    /// The downwash error [m] at `above_ground` [m] (negative: it reads low).
    pub fn ground_effect_error(&self, above_ground: f64) -> f64 {
        if self.ground_effect_height <= 0.0 {
            return 0.0;
        }
        let share = (1.0 - above_ground.max(0.0) / self.ground_effect_height).max(0.0);
        -self.ground_effect * share
    }

    /// The reading at `t` of a vehicle at `height` [m] above the start and `above_ground` [m]
    /// above the ground.
    pub fn sample(&mut self, noise: &mut Noise, t: f64, height: f64, above_ground: f64) -> f64 {
        if let Some(tl) = self.last {
            let dt = (t - tl).max(0.0);
            self.walk += self.bias_random_walk * dt.sqrt() * noise.normal();
        }
        self.last = Some(t);
        height
            + self.offset
            + self.drift_rate * t
            + self.walk
            + self.ground_effect_error(above_ground)
            + self.sigma * noise.normal()
    }
}
