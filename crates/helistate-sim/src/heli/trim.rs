//! Trim (steady straight flight) by damped Newton iterations, and linearisation about it.

use super::model::{Controls, G, Helicopter, Loads, State};
use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};
use std::fmt;

/// Flight condition to trim for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimCondition {
    /// Airspeed [m/s] (no wind).
    pub airspeed: f64,
    /// Climb rate [m/s], positive up.
    pub climb_rate: f64,
    /// Sideslip [rad]: the velocity's angle to the right of the nose, in the horizontal plane.
    pub sideslip: f64,
}

/// A trimmed flight condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// The condition.
    pub condition: TrimCondition,
    /// Controls `[θ0, θ1s, θ1c, θ0T]` [rad].
    pub controls: Controls,
    /// Roll attitude [rad].
    pub phi: f64,
    /// Pitch attitude [rad].
    pub theta: f64,
    /// The trimmed state (heading north, at the origin).
    pub state: State,
    /// Rotor and power quantities at trim.
    pub loads: Loads,
    /// Norm of the scaled residual (accelerations / g, angular accelerations in rad/s²).
    pub residual: f64,
    /// Newton iterations.
    pub iterations: u32,
}

/// Trim failed to converge.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimError {
    /// The condition.
    pub condition: TrimCondition,
    /// Residual reached.
    pub residual: f64,
    /// Iterations spent.
    pub iterations: u32,
    /// Why.
    pub reason: String,
}

impl fmt::Display for TrimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "trim at airspeed {:.2} m/s, climb {:.2} m/s, sideslip {:.3} rad did not converge: {} (residual {:.3e} after {} iterations)",
            self.condition.airspeed,
            self.condition.climb_rate,
            self.condition.sideslip,
            self.reason,
            self.residual,
            self.iterations
        )
    }
}

impl std::error::Error for TrimError {}

type V6 = SVector<f64, 6>;

impl Helicopter {
    /// The state of a trim candidate: heading north, attitude `(φ, θ)`, velocity from the
    /// condition expressed in body axes, no rotation.
    pub fn trim_state(&self, c: &TrimCondition, phi: f64, theta: f64) -> State {
        let q = UnitQuaternion::from_euler_angles(phi, theta, 0.0);
        let v_ned = Vector3::new(
            c.airspeed * c.sideslip.cos(),
            c.airspeed * c.sideslip.sin(),
            -c.climb_rate,
        );
        State {
            position: Vector3::zeros(),
            velocity: q.inverse() * v_ned,
            attitude: q,
            rates: Vector3::zeros(),
        }
    }

    fn trim_residual(&self, c: &TrimCondition, x: &V6) -> V6 {
        let s = self.trim_state(c, x[4], x[5]);
        let (d, _) = self.derivative(&s, &[x[0], x[1], x[2], x[3]]);
        V6::new(
            d.velocity.x / G,
            d.velocity.y / G,
            d.velocity.z / G,
            d.rates.x,
            d.rates.y,
            d.rates.z,
        )
    }

    /// Trims for `condition`: unknowns `[θ0, θ1s, θ1c, θ0T, φ, θ]`, equations zero linear and
    /// angular acceleration; Newton steps with a central-difference Jacobian and a backtracking
    /// line search, to a scaled residual of 1e-10.
    pub fn trim(&self, condition: TrimCondition) -> Result<Trim, TrimError> {
        let fail = |residual: f64, iterations: u32, reason: &str| TrimError {
            condition,
            residual,
            iterations,
            reason: reason.to_string(),
        };
        if !(condition.airspeed.is_finite()
            && condition.climb_rate.is_finite()
            && condition.sideslip.is_finite())
        {
            return Err(fail(f64::NAN, 0, "condition must be finite"));
        }
        let l = &self.params.limits;
        let mid = |r: [f64; 2]| 0.5 * (r[0] + r[1]);
        let mut x = V6::new(
            mid(l.collective),
            0.0,
            0.0,
            mid(l.tail_collective),
            0.0,
            0.0,
        );
        let mut r = self.trim_residual(&condition, &x);
        for it in 1..=60 {
            let norm = r.norm();
            if norm < 1e-10 {
                return Ok(self.finish(condition, &x, norm, it - 1));
            }
            let mut j = SMatrix::<f64, 6, 6>::zeros();
            for k in 0..6 {
                let h = 1e-6;
                let mut xp = x;
                let mut xm = x;
                xp[k] += h;
                xm[k] -= h;
                let col = (self.trim_residual(&condition, &xp)
                    - self.trim_residual(&condition, &xm))
                    / (2.0 * h);
                j.set_column(k, &col);
            }
            let Some(dx) = j.lu().solve(&(-r)) else {
                return Err(fail(norm, it, "singular trim Jacobian"));
            };
            let mut step = 1.0;
            loop {
                let xn = x + dx * step;
                let rn = self.trim_residual(&condition, &xn);
                if rn.norm() < norm || step < 1e-4 {
                    x = xn;
                    r = rn;
                    break;
                }
                step *= 0.5;
            }
            if !r.norm().is_finite() {
                return Err(fail(r.norm(), it, "residual became non-finite"));
            }
        }
        let norm = r.norm();
        if norm < 1e-10 {
            return Ok(self.finish(condition, &x, norm, 60));
        }
        Err(fail(norm, 60, "no convergence in 60 Newton iterations"))
    }

    fn finish(&self, condition: TrimCondition, x: &V6, residual: f64, iterations: u32) -> Trim {
        let state = self.trim_state(&condition, x[4], x[5]);
        let controls = [x[0], x[1], x[2], x[3]];
        let (_, loads) = self.derivative(&state, &controls);
        Trim {
            condition,
            controls,
            phi: x[4],
            theta: x[5],
            state,
            loads,
            residual,
            iterations,
        }
    }

    /// Linearisation about `trim`: `ẋ = A x + B u` for `x = [u v w p q r φ θ ψ]` (body
    /// velocities, rates, 3-2-1 Euler angles; position does not feed the dynamics) and
    /// `u = [θ0 θ1s θ1c θ0T]`: the leading block of [`Self::linearize_at`].
    pub fn linearize(&self, trim: &Trim) -> (SMatrix<f64, 9, 9>, SMatrix<f64, 9, 4>) {
        let (a, b) = self.linearize_at(&trim.state, &trim.controls);
        (
            a.fixed_view::<9, 9>(0, 0).into_owned(),
            b.fixed_view::<9, 4>(0, 0).into_owned(),
        )
    }

    /// Frozen Jacobians at any `state` and `controls`, by central differences of the nonlinear
    /// model: `x = [u v w p q r φ θ ψ h]` with height `h = −z`, Euler-angle kinematics of
    /// Stevens & Lewis eq. 1.4-4. Used for the hover modes and, every frame, by the SDRE.
    pub fn linearize_at(
        &self,
        state: &State,
        controls: &Controls,
    ) -> (SMatrix<f64, 10, 10>, SMatrix<f64, 10, 4>) {
        type X = SVector<f64, 10>;
        let f = |x: &X, u: &Controls| -> X {
            // Horizontal position does not enter the dynamics.
            let s = from_coordinates(x, 0.0, 0.0);
            let (d, _) = self.derivative(&s, u);
            let (sphi, cphi) = x[6].sin_cos();
            let (sth, cth) = x[7].sin_cos();
            let (p, q, r) = (x[3], x[4], x[5]);
            X::from_column_slice(&[
                d.velocity.x,
                d.velocity.y,
                d.velocity.z,
                d.rates.x,
                d.rates.y,
                d.rates.z,
                p + (q * sphi + r * cphi) * sth / cth,
                q * cphi - r * sphi,
                (q * sphi + r * cphi) / cth,
                -d.position.z,
            ])
        };
        let x0 = coordinates(state);
        let mut a = SMatrix::<f64, 10, 10>::zeros();
        for k in 0..10 {
            let h = 1e-5 * (1.0 + x0[k].abs());
            let (mut xp, mut xm) = (x0, x0);
            xp[k] += h;
            xm[k] -= h;
            a.set_column(k, &((f(&xp, controls) - f(&xm, controls)) / (2.0 * h)));
        }
        let mut b = SMatrix::<f64, 10, 4>::zeros();
        for k in 0..4 {
            let h = 1e-5;
            let (mut up, mut um) = (*controls, *controls);
            up[k] += h;
            um[k] -= h;
            b.set_column(k, &((f(&x0, &up) - f(&x0, &um)) / (2.0 * h)));
        }
        (a, b)
    }
}

/// `[u v w p q r φ θ ψ h]` of a state: the coordinates of [`Helicopter::linearize_at`].
pub fn coordinates(s: &State) -> SVector<f64, 10> {
    let (phi, theta, psi) = s.attitude.euler_angles();
    let (v, w) = (s.velocity, s.rates);
    SVector::<f64, 10>::from_column_slice(&[
        v.x,
        v.y,
        v.z,
        w.x,
        w.y,
        w.z,
        phi,
        theta,
        psi,
        -s.position.z,
    ])
}

/// The state with coordinates `x` ([`coordinates`]) at north, east position `(north, east)`.
pub fn from_coordinates(x: &SVector<f64, 10>, north: f64, east: f64) -> State {
    State {
        position: Vector3::new(north, east, -x[9]),
        velocity: Vector3::new(x[0], x[1], x[2]),
        attitude: UnitQuaternion::from_euler_angles(x[6], x[7], x[8]),
        rates: Vector3::new(x[3], x[4], x[5]),
    }
}
