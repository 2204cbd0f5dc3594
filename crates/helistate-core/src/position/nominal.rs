//! Nominal position and velocity integrated from accelerometer samples — the position
//! filter's nominal state and, run on its own with dead-reckoning attitude, dead reckoning.

use crate::error::{Result, finite, finite3, time_after};
use crate::rotation::Quat;
use crate::scalar::{Real, exp, lit};
use nalgebra::Vector3;

pub use crate::paper::{GRAVITY_NED, gravity_ned};

/// Velocity and position of one trajectory at one instant, NED: the reference points of
/// [`NominalPosition::carry`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics<T: Real = f64> {
    /// Velocity, NED [m/s].
    pub velocity: Vector3<T>,
    /// Position, NED [m].
    pub position: Vector3<T>,
}

impl<T: Real> Kinematics<T> {
    /// This point, `dt` after the instant at which the trajectory it lies on passed `from`,
    /// moved to the trajectory that passed `to` then, rotated by `dr` from it (NED frame):
    /// `u = u₁ + δR (u − u₀ − gΔt) + gΔt`, `r = r₁ + u₁Δt + δR (r − r₀ − u₀Δt − gΔt²/2) + gΔt²/2`.
    /// With `to`, `from` swapped and `δR⁻¹` it is its own inverse.
    pub fn carried(
        &self,
        dt: T,
        from: &Kinematics<T>,
        to: &Kinematics<T>,
        dr: &Quat<T>,
    ) -> Kinematics<T> {
        let g = gravity_ned::<T>();
        let dv = self.velocity - from.velocity - g * dt;
        let dp = self.position - from.position - from.velocity * dt - g * (lit::<T>(0.5) * dt * dt);
        Kinematics {
            velocity: to.velocity + dr * dv + g * dt,
            position: to.position + to.velocity * dt + dr * dp + g * (lit::<T>(0.5) * dt * dt),
        }
    }
}

/// Position, velocity (NED) and accelerometer bias integrated from specific force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalPosition<T: Real = f64> {
    /// Time of the state [s].
    pub t: f64,
    /// Position, NED [m].
    pub position: Vector3<T>,
    /// Velocity, NED [m/s].
    pub velocity: Vector3<T>,
    /// Accelerometer bias estimate, body [m/s²].
    pub accel_bias: Vector3<T>,
    /// Estimated attitude-induced acceleration error, NED [m/s²] (attitude-coupling option);
    /// decays with the coupling time `tau` like the Gauss–Markov process it estimates.
    pub accel_correction: Vector3<T>,
    /// Correlation time of `accel_correction` [s] (0: no correction).
    pub tau: T,
    /// `(Δt, e^{−Δt/τ})` of the last step: IMU steps repeat, so the exponential rarely does.
    decay: (T, T),
    /// Time of the last accelerometer sample and its kinematic acceleration in NED.
    last: Option<(f64, Vector3<T>)>,
}

impl<T: Real> NominalPosition<T> {
    /// A state at time `t`; `held` is the last accelerometer sample (time, NED acceleration).
    pub fn new(
        t: f64,
        position: Vector3<T>,
        velocity: Vector3<T>,
        held: Option<(f64, Vector3<T>)>,
    ) -> Self {
        Self {
            t,
            position,
            velocity,
            accel_bias: Vector3::zeros(),
            accel_correction: Vector3::zeros(),
            tau: T::zero(),
            decay: (T::of(f64::NAN), T::one()),
            last: held,
        }
    }

    /// Kinematic acceleration `a = R(q)(f − b_a) + g` (paper eq. 1 with the attitude estimate).
    pub fn acceleration(&self, specific_force: &Vector3<T>, q: &Quat<T>) -> Vector3<T> {
        q * (specific_force - self.accel_bias) + gravity_ned::<T>()
    }

    /// Consumes an accelerometer sample (body specific force [m/s²]) at `t`, rotated with `q`,
    /// and integrates to it (trapezoidal in acceleration, exact for piecewise-linear `a`).
    /// Returns `Δt`.
    pub fn integrate_accel(&mut self, t: f64, accel: &[T; 3], q: &Quat<T>) -> Result<T> {
        finite("accel.t", t)?;
        finite3("accel", accel)?;
        if let Some((t_prev, _)) = self.last {
            time_after("accel.t", t, t_prev)?;
        }
        let a_end = self.acceleration(&Vector3::from(*accel), q);
        let a_start = self.last.map_or(a_end, |(_, a)| a);
        let dt = (t - self.t).max(0.0);
        if dt > 0.0 {
            self.step(&a_start, &a_end, T::of(dt));
            self.t = t;
        }
        self.last = Some((t, a_end));
        Ok(T::of(dt))
    }

    /// Restarts after an IMU gap: the state time jumps to the accelerometer sample at `t`
    /// (body specific force, rotated with `q`) without integrating across the gap.
    pub fn skip_to(&mut self, t: f64, accel: &Vector3<T>, q: &Quat<T>) {
        self.t = self.t.max(t);
        self.last = Some((t, self.acceleration(accel, q)));
    }

    /// Moves this state from one trajectory to another: `from` and `to` are the
    /// `(velocity, position)` of the two at time `t0`, `dr` the rotation (NED frame) between
    /// them. What this state integrated since `t0` — the velocity and position increments net
    /// of gravity, and the held acceleration — is rotated by `dr` and continued from `to`:
    /// `u = u₁ + δR (u − u₀ − gΔt) + gΔt`,
    /// `r = r₁ + u₁Δt + δR (r − r₀ − u₀Δt − gΔt²/2) + gΔt²/2` with `Δt = t − t0`.
    /// Integration commutes with this map (a rotation, a boost and a shift of the frame in
    /// which gravity is removed), so it may be applied before or after integrating.
    pub fn carry(&mut self, t0: f64, from: &Kinematics<T>, to: &Kinematics<T>, dr: &Quat<T>) {
        let here = Kinematics {
            velocity: self.velocity,
            position: self.position,
        };
        let moved = here.carried(T::of(self.t - t0), from, to, dr);
        self.velocity = moved.velocity;
        self.position = moved.position;
        self.rotate_held_acceleration(dr);
    }

    /// Re-rotates the held acceleration after the attitude it was rotated with was corrected
    /// by `dr` (NED frame): the next trapezoidal step then starts from the best estimate of
    /// the acceleration at the last sample, `a = δR (a − g) + g`.
    pub fn rotate_held_acceleration(&mut self, dr: &Quat<T>) {
        if let Some((t, a)) = self.last {
            self.last = Some((t, dr * (a - gravity_ned::<T>()) + gravity_ned::<T>()));
        }
    }

    /// Time of the last accelerometer sample integrated.
    pub fn last_accel_time(&self) -> Option<f64> {
        self.last.map(|(t, _)| t)
    }

    /// The kinematic acceleration held from the last accelerometer sample, NED [m/s²].
    pub fn held_acceleration(&self) -> Option<Vector3<T>> {
        self.last.map(|(_, a)| a)
    }

    /// Moves the state ahead to `t` holding the last acceleration; returns `Δt` (0 if `t` is
    /// not ahead).
    pub fn extrapolate_to(&mut self, t: f64) -> T {
        let a = self.last.map_or(Vector3::zeros(), |(_, a)| a);
        let dt = t - self.t;
        if dt > 0.0 {
            let dt = T::of(dt);
            self.step(&a, &a, dt);
            self.t = t;
            dt
        } else {
            T::zero()
        }
    }

    fn step(&mut self, a_start: &Vector3<T>, a_end: &Vector3<T>, dt: T) {
        if dt <= T::zero() {
            return;
        }
        // The correction decays as the process it estimates; dead reckoning never has one.
        let (a_start, a_end) = if self.tau > T::zero() && self.accel_correction != Vector3::zeros()
        {
            if (self.decay.0 - dt).abs() > lit::<T>(crate::accel::SAME_STEP) * dt
                || !self.decay.0.is_finite()
            {
                self.decay = (dt, exp(-dt / self.tau));
            }
            let c0 = self.accel_correction;
            self.accel_correction *= self.decay.1;
            (a_start + c0, a_end + self.accel_correction)
        } else {
            (*a_start, *a_end)
        };
        // r(t+Δt) = r + uΔt + (2a₀ + a₁)Δt²/6, u(t+Δt) = u + (a₀ + a₁)Δt/2 for linear a(t).
        self.position +=
            self.velocity * dt + (a_start * lit::<T>(2.0) + a_end) * (dt * dt / lit::<T>(6.0));
        self.velocity += (a_start + a_end) * (lit::<T>(0.5) * dt);
    }
}
