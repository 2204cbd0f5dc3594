//! State-dependent Riccati equation (SDRE) control of the helicopter, first version: the
//! frozen Jacobian of the nonlinear model at the current state (Çimen's "option 3"; see
//! ../shared/reference/helicopters.md §6) with integrators of the θ, φ, ψ, h tracking errors,
//! the CARE solved every control frame (warm-started from the previous one), a model-inverse
//! feedforward and actuator saturation. Weights by Bryson's rule.
//!
//! Feedforward: the controls that, at the current velocity but the commanded attitude and zero
//! rates, give zero angular acceleration and zero vertical acceleration — two Newton steps on
//! the nonlinear model each frame from the previous frame's value (the "model-inverse term"
//! of the reference file, solved exactly instead of through `B⁺`). The feedback then only
//! corrects the departure from that quasi-equilibrium.
//!
//! State `x = [w p q r φ θ ψ h | ∫eθ ∫eφ ∫eψ ∫eh]` (n = 12), controls `[θ0 θ1s θ1c θ0T]`.
//! The horizontal velocities `u, v` are not states of the regulator but parameters of its
//! frozen model: an attitude command (the seed's θ = 20°, φ = −30°) must accelerate the
//! aircraft without bound, so no stabilising gain can also regulate `u, v`. With them in the
//! state the Riccati solution grew by three orders of magnitude within a frame wherever the
//! speed mode was weakly controllable, and the gain switched between saturated extremes.

use crate::care::{CareSolution, care, care_warm};
use crate::heli::{Controls, Helicopter, State, Trim};
use nalgebra::{DMatrix, DVector, Matrix4, UnitQuaternion, Vector3, Vector4};

/// Commanded attitude and height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Roll [rad].
    pub phi: f64,
    /// Pitch [rad].
    pub theta: f64,
    /// Yaw [rad].
    pub psi: f64,
    /// Height above the origin [m] (−z).
    pub height: f64,
}

/// The controller and its memory (integrators, last Riccati solution).
#[derive(Debug, Clone)]
pub struct Sdre {
    feedforward: Controls,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    integrators: [f64; 4],
    last: Option<CareSolution>,
    /// Frames whose Riccati solve failed and reused the last good gain.
    pub fallbacks: u32,
}

fn euler(q: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    q.euler_angles()
}

/// Bryson's rule `1/max²` on each state and control.
fn bryson(maxima: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_iterator(
        maxima.len(),
        maxima.iter().map(|m| 1.0 / (m * m)),
    ))
}

impl Sdre {
    /// A controller starting from the trim controls. Bryson maxima: vertical velocity 5 m/s,
    /// rates 30 °/s, attitudes 5°, height 2 m, integrated errors 1° s (attitude) and 0.5 m s;
    /// collective 5°, cyclic 4°, tail-rotor collective 8°.
    pub fn new(trim: &Trim) -> Self {
        let d = std::f64::consts::PI / 180.0;
        let q = bryson(&[
            5.0,
            30.0 * d,
            30.0 * d,
            30.0 * d,
            5.0 * d,
            5.0 * d,
            5.0 * d,
            2.0,
            1.0 * d,
            1.0 * d,
            1.0 * d,
            0.5,
        ]);
        let r = bryson(&[5.0 * d, 4.0 * d, 4.0 * d, 8.0 * d]);
        Self {
            feedforward: trim.controls,
            q,
            r,
            integrators: [0.0; 4],
            last: None,
            fallbacks: 0,
        }
    }

    fn state_vector(s: &State, cmd: &Command, integrators: &[f64; 4]) -> DVector<f64> {
        let (phi, theta, psi) = euler(&s.attitude);
        let wrap = |a: f64| {
            (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        // `w` is regulated to the body-z velocity of level flight at the current horizontal
        // velocity and attitude (zero climb rate), not to zero: a tilted aircraft in fast
        // level flight has a large body `w`.
        let mut level = s.attitude * s.velocity;
        level.z = 0.0;
        let w_ref = (s.attitude.inverse() * level).z;
        DVector::from_column_slice(&[
            s.velocity.z - w_ref,
            s.rates.x,
            s.rates.y,
            s.rates.z,
            phi - cmd.phi,
            theta - cmd.theta,
            wrap(psi - cmd.psi),
            -s.position.z - cmd.height,
            integrators[0],
            integrators[1],
            integrators[2],
            integrators[3],
        ])
    }

    /// The regulator's linear model at state `s` and controls `u`: [`Helicopter::linearize_at`]
    /// without `u, v`, augmented with the integrators of the `[θ φ ψ h]` errors.
    pub fn jacobians(h: &Helicopter, s: &State, u: &Controls) -> (DMatrix<f64>, DMatrix<f64>) {
        let (a10, b10) = h.linearize_at(s, u);
        let mut a = DMatrix::zeros(12, 12);
        let mut b = DMatrix::zeros(12, 4);
        a.view_mut((0, 0), (8, 8))
            .copy_from(&a10.fixed_view::<8, 8>(2, 2));
        b.view_mut((0, 0), (8, 4))
            .copy_from(&b10.fixed_view::<8, 4>(2, 0));
        // ∫e̊ = [θ φ ψ h] errors.
        a[(8, 5)] = 1.0;
        a[(9, 4)] = 1.0;
        a[(10, 6)] = 1.0;
        a[(11, 7)] = 1.0;
        (a, b)
    }

    /// The Bryson weights `(Q, R)`.
    pub fn weights(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.q, &self.r)
    }

    /// The last good Riccati solution (its gain `K` included), if any.
    pub fn riccati(&self) -> Option<&CareSolution> {
        self.last.as_ref()
    }

    /// The feedforward of the last frame.
    pub fn feedforward(&self) -> Controls {
        self.feedforward
    }

    /// Controls giving zero angular and vertical acceleration at the current velocity, the
    /// commanded attitude and zero rates; Newton's method from `guess` with a forward-
    /// difference Jacobian (the residual is smooth in the controls).
    fn model_inverse(h: &Helicopter, s: &State, cmd: &Command, guess: &Controls) -> Controls {
        let attitude = UnitQuaternion::from_euler_angles(cmd.phi, cmd.theta, cmd.psi);
        let v_ned = s.attitude * s.velocity;
        let reference = State {
            position: s.position,
            velocity: attitude.inverse() * v_ned,
            attitude,
            rates: Vector3::zeros(),
        };
        let residual = |u: &Controls| {
            let (d, _) = h.derivative(&reference, u);
            let a = attitude * d.velocity;
            Vector4::new(d.rates.x, d.rates.y, d.rates.z, a.z)
        };
        let mut u = *guess;
        for _ in 0..2 {
            let r0 = residual(&u);
            let mut jac = Matrix4::zeros();
            for j in 0..4 {
                let mut up = u;
                up[j] += 1e-5;
                jac.set_column(j, &((residual(&up) - r0) / 1e-5));
            }
            let Some(step) = jac.lu().solve(&r0) else {
                return *guess;
            };
            if !step.iter().all(|v| v.is_finite()) {
                return *guess;
            }
            for j in 0..4 {
                u[j] -= step[j];
            }
        }
        u
    }

    /// Controls for this frame at state `s` (`_u_prev`, the last applied controls, is kept in
    /// the signature for controllers that need it),
    /// advancing the integrators by `dt`.
    pub fn control(
        &mut self,
        h: &Helicopter,
        s: &State,
        _u_prev: &Controls,
        cmd: &Command,
        dt: f64,
    ) -> Controls {
        let x = Self::state_vector(s, cmd, &self.integrators);
        for i in 0..4 {
            self.integrators[i] += dt * [x[5], x[4], x[6], x[7]][i];
        }
        // The feedforward first: it is smooth in time, so linearising at it (rather than at
        // the last applied controls, which saturation can make jump) keeps A and B smooth.
        self.feedforward = Self::model_inverse(h, s, cmd, &self.feedforward);
        let (a, b) = Self::jacobians(h, s, &self.feedforward);
        let solved = match &self.last {
            Some(prev) => care_warm(&a, &b, &self.q, &self.r, &prev.x),
            None => care(&a, &b, &self.q, &self.r),
        };
        match solved {
            Ok(sol) => self.last = Some(sol),
            Err(_) => self.fallbacks += 1,
        }
        let Some(sol) = &self.last else {
            return self.feedforward;
        };
        let du = -&sol.k * &x;
        let l = &h.params.limits;
        let lim = [
            l.collective,
            l.longitudinal_cyclic,
            l.lateral_cyclic,
            l.tail_collective,
        ];
        let mut u = self.feedforward;
        for (i, [lo, hi]) in lim.into_iter().enumerate() {
            // Far outside the limits the feedforward has no meaning; keep it near them.
            let span = hi - lo;
            self.feedforward[i] = self.feedforward[i].clamp(lo - span, hi + span);
            u[i] = (self.feedforward[i] + du[i]).clamp(lo, hi);
        }
        u
    }
}
