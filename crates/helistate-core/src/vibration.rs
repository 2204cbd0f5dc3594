//! Vibration jitter: the part of the integrated accelerometer signal that is faster than the
//! vehicle's motion, measured from the accelerometer itself (issue 12, docs/DESIGN.md §4).
//!
//! Rotor vibration shakes the IMU at 1/rev, N/rev and the tail rotor's harmonics (aliased
//! where they lie above half the sample rate). The position filter integrates those lines
//! into its velocity and position like any acceleration: a line of amplitude `A` at `ω` adds
//! a velocity oscillation of amplitude `A/ω` and a position one of `A/ω²`. They are bounded
//! (no random walk), and far too fast for GPS to correct, so inflating the white-noise
//! density for them would make the filter over-cautious by orders of magnitude; ignoring them
//! makes it over-confident (position NEES 14 instead of 6 in the closed loop with 60 m/s² of
//! 1/rev). What they are is an error of the nominal velocity and position that the state does
//! not model, of known size: the monitor measures it.
//!
//! Per body axis, the specific force is high-passed (first order, cut-off `f_c`) and
//! leaky-integrated twice with the same time constant `τ = 1/(2π f_c)`: the velocity and
//! position jitter, `H_v(s) = s/(s + 1/τ)²` and `H_r(s) = s/(s + 1/τ)³` from acceleration.
//! Their covariances are exponential averages over [`AVERAGING_TIME`]. Of white noise of
//! density `σ_a` (which the filter's covariance already carries) they would measure
//! `σ_a² τ/4` and `σ_a² τ³/16` per axis (`(1/2π)∫|H|² dω`); that much of their trace is taken
//! off. Lines below `f_c` (an alias close to a multiple of the sample rate, say) look like
//! motion to this monitor, as to any: only a model of the rotor's spectrum would tell them
//! apart.

use crate::scalar::{Real, lit, sqrt};
use nalgebra::{Matrix3, Vector3};

/// The monitor the filters hold: [`VibrationMonitor`], or in a build without the `vibration`
/// feature [`Absent`], a type with no values: the filters' `Option` of it is then `None` by
/// type, and the compiler drops every use of it (docs/EMBEDDED.md).
#[cfg(feature = "vibration")]
pub(crate) type Held<T> = VibrationMonitor<T>;
/// See the `vibration`-feature definition.
#[cfg(not(feature = "vibration"))]
pub(crate) type Held<T> = Absent<T>;

/// The monitor `make` builds if `on` (`adaptive_accel_noise` or `adaptive_gyro_noise`, which
/// validation refuses in a build without the feature), else `None`.
pub(crate) fn held<T: Real>(
    on: bool,
    make: impl FnOnce() -> VibrationMonitor<T>,
) -> Option<Held<T>> {
    #[cfg(feature = "vibration")]
    return on.then(make);
    #[cfg(not(feature = "vibration"))]
    {
        let _ = (on, make);
        None
    }
}

/// No monitor: the stand-in of a build without the `vibration` feature (see [`Held`]).
#[cfg(not(feature = "vibration"))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Absent<T: Real> {
    /// Never constructed: `Infallible` has no values.
    #[allow(dead_code)]
    Never(core::convert::Infallible, core::marker::PhantomData<T>),
}

#[cfg(not(feature = "vibration"))]
impl<T: Real> Absent<T> {
    fn never(&self) -> ! {
        match *self {
            Self::Never(n, _) => match n {},
        }
    }
    pub(crate) fn update(&mut self, _: &Vector3<T>, _: T) {
        self.never()
    }
    pub(crate) fn force(&self) -> (Vector3<T>, Vector3<T>) {
        self.never()
    }
    pub(crate) fn jitter(&self) -> (Matrix3<T>, Matrix3<T>) {
        self.never()
    }
    pub(crate) fn jitter_ned(&self, _: &Matrix3<T>) -> (Matrix3<T>, Matrix3<T>) {
        self.never()
    }
}

/// Time constant [s] of the exponential averages of the jitter covariances: a few hundred
/// periods of the slowest rotor line (5–10 Hz), short against a manoeuvre's changes of
/// vibration.
pub const AVERAGING_TIME: f64 = 2.0;

/// Time constants the sections run before the averages start: the low-pass, a running mean
/// until then, has converged on the mean force and the integrators have forgotten their start
/// (a first sample on a 30 m/s² peak would otherwise leave a 1 m/s transient in the average).
pub const WARM_UP: f64 = 5.0;

/// Default [`crate::PositionConfig::vibration_cutoff`] [Hz]: below the 1/rev of any
/// helicopter (6.4 Hz on an A109, 27 Hz on an X-Cell) and above most of a manoeuvre's
/// acceleration content.
pub const DEFAULT_VIBRATION_CUTOFF: f64 = 2.0;

/// The jitter monitor of one accelerometer triad (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibrationMonitor<T: Real = f64> {
    tau: T,
    /// Expected velocity and position jitter variance of the modelled white noise, per axis.
    white: [T; 2],
    low: Vector3<T>,
    high: Vector3<T>,
    velocity: Vector3<T>,
    position: Vector3<T>,
    velocity_covariance: Matrix3<T>,
    position_covariance: Matrix3<T>,
    /// Mean square of the high-passed force per axis (averaged as the covariances).
    force_power: Vector3<T>,
    /// Whether the second integration (position) runs: the gyro's monitor needs only one.
    twice: bool,
    /// Time since the first sample; the averages start after [`WARM_UP`] time constants, as
    /// running means (not from zero).
    elapsed: T,
    started: bool,
}

impl<T: Real> VibrationMonitor<T> {
    /// A monitor with high-pass cut-off `cutoff` [Hz] (> 0) for an accelerometer whose white
    /// noise density `accel_noise_density` [m/s²/√Hz] the filter models.
    pub fn new(cutoff: f64, accel_noise_density: f64) -> Self {
        let tau = 1.0 / (2.0 * core::f64::consts::PI * cutoff);
        let q = accel_noise_density * accel_noise_density;
        Self {
            tau: T::of(tau),
            white: [T::of(q * tau / 4.0), T::of(q * tau * tau * tau / 16.0)],
            low: Vector3::zeros(),
            high: Vector3::zeros(),
            velocity: Vector3::zeros(),
            position: Vector3::zeros(),
            velocity_covariance: Matrix3::zeros(),
            position_covariance: Matrix3::zeros(),
            force_power: Vector3::zeros(),
            twice: true,
            elapsed: T::zero(),
            started: false,
        }
    }

    /// A monitor of the one integration only (the gyro's: angle jitter), with cut-off `cutoff`
    /// [Hz] and modelled white density `noise_density`; its position jitter stays zero.
    pub fn once(cutoff: f64, noise_density: f64) -> Self {
        Self {
            twice: false,
            ..Self::new(cutoff, noise_density)
        }
    }

    /// Takes a body specific-force sample `f` [m/s²] that follows the previous one by `dt` [s].
    pub fn update(&mut self, f: &Vector3<T>, dt: T) {
        if !self.started {
            // The first sample is the low-pass's start: no step into the high-pass.
            self.low = *f;
            self.started = true;
            return;
        }
        if dt <= T::zero() {
            return;
        }
        // The leak and the low-pass are forward Euler, exact enough for dt ≪ τ (0.16 s at
        // 1 Hz). The integrations are trapezoidal, as the filter's nominal (paper eq. 1): at
        // a line near the sample rate their gain differs from 1/ω — 0.76/ω at 0.27 f_s, 0.1/ω
        // at 0.47 f_s — and the jitter measured must be the one the nominal state has.
        let a = (dt / self.tau).min(T::one());
        self.elapsed += dt;
        let warm_up = lit::<T>(WARM_UP) * self.tau;
        self.low += (f - self.low) * a.max(dt / self.elapsed).min(T::one());
        let high = f - self.low;
        let velocity = self.velocity * (T::one() - a) + (high + self.high) * (lit::<T>(0.5) * dt);
        if self.twice {
            self.position =
                self.position * (T::one() - a) + (velocity + self.velocity) * (lit::<T>(0.5) * dt);
        }
        self.high = high;
        self.velocity = velocity;
        let averaged = self.elapsed - warm_up;
        if averaged <= T::zero() {
            return;
        }
        let w = (dt / averaged.min(lit(AVERAGING_TIME))).min(T::one());
        average(&mut self.velocity_covariance, &self.velocity, w);
        if self.twice {
            average(&mut self.position_covariance, &self.position, w);
        }
        self.force_power += (high.component_mul(&high) - self.force_power) * w;
    }

    /// Per axis, the low-passed (mean) force and the amplitude of the vibration about it,
    /// `√2 ×` the RMS of the high-passed force (a sinusoid's peak), in the input's frame.
    pub fn force(&self) -> (Vector3<T>, Vector3<T>) {
        (self.low, self.force_power.map(|p| sqrt(lit::<T>(2.0) * p)))
    }

    /// Velocity and position jitter covariances [(m/s)², m²] in the body frame, beyond what
    /// the modelled white noise gives.
    pub fn jitter(&self) -> (Matrix3<T>, Matrix3<T>) {
        (
            beyond_white(&self.velocity_covariance, self.white[0]),
            beyond_white(&self.position_covariance, self.white[1]),
        )
    }

    /// The same in NED, through the body-to-NED rotation `r`.
    pub fn jitter_ned(&self, r: &Matrix3<T>) -> (Matrix3<T>, Matrix3<T>) {
        let (v, p) = self.jitter();
        (r * v * r.transpose(), r * p * r.transpose())
    }
}

/// `c ← c + w (x xᵀ − c)`, on the upper triangle mirrored (symmetric by construction).
fn average<T: Real>(c: &mut Matrix3<T>, x: &Vector3<T>, w: T) {
    for j in 0..3 {
        for i in 0..=j {
            let v = c[(i, j)] + w * (x[i] * x[j] - c[(i, j)]);
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
    }
}

/// `c` scaled so that its trace loses `3 white` (zero if it has less): positive
/// semi-definite whenever `c` is, unlike subtracting `white · I`.
fn beyond_white<T: Real>(c: &Matrix3<T>, white: T) -> Matrix3<T> {
    let trace = c.trace();
    if trace <= lit::<T>(3.0) * white {
        return Matrix3::zeros();
    }
    c * (T::one() - lit::<T>(3.0) * white / trace)
}
