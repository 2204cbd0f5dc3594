//! Nominal attitude propagated from gyro samples alone — the filter's nominal state and, run
//! on its own, dead reckoning.

use crate::error::{Result, finite, finite3, time_after};
use crate::integrator::{Integrator, propagate};
use crate::rotation::Quat;
use crate::scalar::{Real, lit};
use nalgebra::Vector3;

/// Quaternion and gyro bias integrated from gyro samples (paper eqs. 8–9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalAttitude<T: Real = f64> {
    /// Time of the state [s].
    pub t: f64,
    /// Attitude, body → NED.
    pub q: Quat<T>,
    /// Gyro bias estimate [rad/s].
    pub bias: Vector3<T>,
    /// Last raw gyro sample and its time; the rate is held from it until the next one.
    last_gyro: Option<(f64, Vector3<T>)>,
    /// The next raw gyro sample, when the caller knows it (batch runs): lets
    /// [`Self::extrapolate_to`] interpolate instead of holding the rate.
    next_gyro: Option<(f64, Vector3<T>)>,
    integrator: Integrator,
}

impl<T: Real> NominalAttitude<T> {
    /// A nominal state at time `t`; `last_gyro` is the most recent raw sample, if any.
    pub fn new(
        t: f64,
        q: Quat<T>,
        bias: Vector3<T>,
        last_gyro: Option<(f64, Vector3<T>)>,
        integrator: Integrator,
    ) -> Self {
        Self {
            t,
            q,
            bias,
            last_gyro,
            next_gyro: None,
            integrator,
        }
    }

    /// Announces the next gyro sample (time, raw rate), so that aiding samples stamped before
    /// it are met by linear interpolation of the rate rather than a zero-order hold.
    pub fn set_next_gyro(&mut self, t: f64, gyro: &[T; 3]) {
        self.next_gyro = Some((t, Vector3::from(*gyro)));
    }

    /// Last raw gyro sample (time, rate), if any.
    pub fn last_gyro(&self) -> Option<(f64, Vector3<T>)> {
        self.last_gyro
    }

    /// Bias-corrected rate held since the last gyro sample (zero before any sample).
    pub fn held_rate(&self) -> Vector3<T> {
        self.last_gyro
            .map_or_else(Vector3::zeros, |(_, w)| w - self.bias)
    }

    /// Consumes a gyro sample taken at `t` and integrates up to it.
    ///
    /// Returns `(ω̄, Δt)`, the mean bias-corrected rate and the step, for the error-state
    /// transition. Gyro times must not decrease; a sample older than the state time (the
    /// state was moved ahead to meet an aiding sample) only updates the held rate.
    pub fn integrate_gyro(&mut self, t: f64, gyro: &[T; 3]) -> Result<(Vector3<T>, T)> {
        finite("gyro.t", t)?;
        finite3("gyro", gyro)?;
        if let Some((t_prev, _)) = self.last_gyro {
            time_after("gyro.t", t, t_prev)?;
        }
        let omega_end_raw = Vector3::from(*gyro);
        let omega_start = self.last_gyro.map_or(omega_end_raw, |(_, w)| w) - self.bias;
        let omega_end = omega_end_raw - self.bias;
        let dt = T::of((t - self.t).max(0.0));
        if dt > T::zero() {
            self.q = propagate(&self.q, &omega_start, &omega_end, dt, self.integrator);
            self.t = t;
        }
        self.last_gyro = Some((t, omega_end_raw));
        self.next_gyro = None;
        Ok(((omega_start + omega_end) * lit::<T>(0.5), dt))
    }

    /// Restarts after an IMU gap: the state time jumps to the gyro sample at `t` without
    /// integrating across the gap (whatever the vehicle did then is unknown, not held).
    pub fn skip_to(&mut self, t: f64, gyro: &[T; 3]) {
        self.t = self.t.max(t);
        self.last_gyro = Some((t, Vector3::from(*gyro)));
        self.next_gyro = None;
    }

    /// Moves the state ahead to `t`: with the rate interpolated towards the announced next
    /// sample if there is one (the interpolated rate then stands in as the last sample, so
    /// the next step starts from it), else with the last rate held. Returns the mean
    /// bias-corrected rate and `Δt` (0 if `t` is not ahead of the state).
    pub fn extrapolate_to(&mut self, t: f64) -> (Vector3<T>, T) {
        let dt = t - self.t;
        let start = self.held_rate();
        if dt <= 0.0 {
            return (start, T::zero());
        }
        let end = match (self.last_gyro, self.next_gyro) {
            (Some((t0, w0)), Some((t1, w1))) if t1 > t0 && t <= t1 => {
                let raw = w0 + (w1 - w0) * T::of((t - t0) / (t1 - t0));
                self.last_gyro = Some((t, raw));
                raw - self.bias
            }
            _ => start,
        };
        let dt = T::of(dt);
        self.q = propagate(&self.q, &start, &end, dt, self.integrator);
        self.t = t;
        ((start + end) * lit::<T>(0.5), dt)
    }
}
