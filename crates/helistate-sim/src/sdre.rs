//! State-dependent Riccati equation (SDRE) control of the helicopter (Bogdanov & Wan, AIAA
//! 2003-6512): a state-dependent coefficient matrix each frame — the frozen Jacobian of the
//! nonlinear model at the current state, or the exact secant about the frame's reference
//! (two of the SDC factorisations surveyed by Cloutier, Mracek & D'Souza and by Çimen;
//! [`Factorisation`]) — with
//! integrators of the θ, φ, ψ, h tracking errors, the CARE solved every control frame
//! (warm-started from the previous one), a model-inverse feedforward and actuator
//! saturation. Weights by Bryson's rule ([`SdreSpec`]). A fixed-gain hover LQR is kept as the
//! baseline.
//!
//! Feedforward: the controls that, at the current velocity but the commanded attitude and zero
//! rates, give zero angular acceleration and zero vertical acceleration — two chord-Newton steps on
//! the nonlinear model each frame from the previous frame's value (the "model-inverse term"
//! of Bogdanov & Wan, solved exactly instead of through `B⁺`). The feedback then only
//! corrects the departure from that quasi-equilibrium.
//!
//! State `x = [w p q r φ θ ψ h | ∫eθ ∫eφ ∫eψ ∫eh]` (n = 12), controls `[θ0 θ1s θ1c θ0T]`.
//! The horizontal velocities `u, v` are not states of the regulator but parameters of its
//! frozen model: an attitude command (the paper's θ = 20°, φ = −30°) must accelerate the
//! aircraft without bound, so no stabilising gain can also regulate `u, v`. With them in the
//! state the Riccati solution grew by three orders of magnitude within a frame wherever the
//! speed mode was weakly controllable, and the gain switched between saturated extremes.

use crate::care::{CareSolution, care, care_warm_to};
use crate::closed_loop::CommandSpec;
use crate::heli::trim::{coordinates, from_coordinates};
use crate::heli::{Controls, Helicopter, State, Trim};
use helistate_core::rotation::wrap_angle;
use nalgebra::{DMatrix, DVector, Matrix4, SMatrix, UnitQuaternion, Vector3, Vector4};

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

/// Shapes a scenario's commands for the controller: from the trim attitude, each angle moves
/// towards its command at the command's rate limit once `start` has passed; the height
/// command applies at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandShaper {
    target: CommandSpec,
    shaped: Command,
}

impl CommandShaper {
    /// Starting from the trim attitude `phi`, `theta` (yaw and height 0).
    pub fn new(target: &CommandSpec, phi: f64, theta: f64) -> Self {
        Self {
            target: *target,
            shaped: Command {
                phi,
                theta,
                psi: 0.0,
                height: 0.0,
            },
        }
    }

    /// The command of the last frame.
    pub fn current(&self) -> &Command {
        &self.shaped
    }

    /// The command of the frame at `t`, one rate-limited step of `dt` on from the last.
    pub fn advance(&mut self, t: f64, dt: f64) -> Command {
        let (c, s) = (&self.target, &mut self.shaped);
        if t >= c.start {
            let step = c.rate_limit * dt;
            s.phi += (c.phi - s.phi).clamp(-step, step);
            s.theta += (c.theta - s.theta).clamp(-step, step);
            s.psi += (c.psi - s.psi).clamp(-step, step);
            s.height = c.height;
        }
        *s
    }
}

/// How the state-dependent coefficient matrix `A(x)` is formed each frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Factorisation {
    /// The Jacobian of the nonlinear model at the current state (the frozen-Jacobian choice of
    /// Cloutier, Mracek & D'Souza's SDC factorisations): one central-difference linearisation per frame.
    #[default]
    FrozenJacobian,
    /// The exact secant about the frame's reference `x*` (commanded attitude, zero rates,
    /// level flight at the current horizontal velocity, commanded height):
    /// `Ā(x) = ∫₀¹ ∂f/∂x(x* + s(x − x*)) ds` by 3-point Gauss–Legendre quadrature, so that
    /// `f(x) − f(x*) = Ā(x)(x − x*)` up to the quadrature error. `B(x)` is the
    /// control Jacobian at `x`. Four linearisations per frame.
    Secant,
    /// Not state-dependent: the linear-quadratic regulator of the hover trim, `A`, `B` and
    /// the gain computed once, trim controls as the feedforward. The baseline the SDRE is
    /// compared with.
    HoverLqr,
}

impl Factorisation {
    /// Name used in scenario files (serde writes and reads the same).
    pub fn name(self) -> &'static str {
        match self {
            Factorisation::FrozenJacobian => "frozen_jacobian",
            Factorisation::Secant => "secant",
            Factorisation::HoverLqr => "hover_lqr",
        }
    }
}

/// Design choices of the controller: the factorisation and the Bryson maxima that set its
/// weights, `Q_ii = 1/max_i²`, `R_jj = 1/max_j²` (Bryson's rule).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SdreSpec {
    /// How `A(x)` is formed.
    pub factorisation: Factorisation,
    /// Largest tolerable vertical-velocity error [m/s].
    pub max_vertical_speed: f64,
    /// Largest tolerable body rate [rad/s].
    pub max_rate: f64,
    /// Largest tolerable attitude error [rad].
    pub max_attitude: f64,
    /// Largest tolerable height error [m].
    pub max_height: f64,
    /// Largest tolerable integrated attitude error [rad s].
    pub max_attitude_integral: f64,
    /// Largest tolerable integrated height error [m s].
    pub max_height_integral: f64,
    /// Largest collective deflection from the feedforward [rad].
    pub max_collective: f64,
    /// Largest cyclic deflection from the feedforward [rad].
    pub max_cyclic: f64,
    /// Largest tail-rotor collective deflection from the feedforward [rad].
    pub max_tail_collective: f64,
    /// Control frames per Riccati solve: the gain (and the linearisation it comes from) is
    /// held for this many frames, the feedforward and the integrators still run every frame.
    /// 1 solves every frame.
    pub gain_period: u32,
    /// Relative residual to which each frame's Riccati equation is solved (warm starts):
    /// the frozen Jacobian of a noisy state estimate moves the solution by about 2e-3 from
    /// one frame to the next, so digits beyond that describe the noise, not the aircraft.
    pub riccati_tolerance: f64,
}

impl Default for SdreSpec {
    /// Frozen Jacobian; vertical velocity 5 m/s, rates 30 °/s, attitudes 5°, height 2 m,
    /// integrals 1° s and 0.5 m s; collective 5°, cyclic 4°, tail-rotor collective 8°; a
    /// Riccati solve every third frame (16.7 Hz at the paper's 50 Hz), to a relative residual
    /// of 1e-4: on the paper's manoeuvre the attitude stays within 0.0004° of solving every
    /// frame to 1e-9 once the command has arrived (0.018° during the transient), at about half
    /// the cost of a run.
    fn default() -> Self {
        let d = std::f64::consts::PI / 180.0;
        Self {
            factorisation: Factorisation::FrozenJacobian,
            max_vertical_speed: 5.0,
            max_rate: 30.0 * d,
            max_attitude: 5.0 * d,
            max_height: 2.0,
            max_attitude_integral: 1.0 * d,
            max_height_integral: 0.5,
            max_collective: 5.0 * d,
            max_cyclic: 4.0 * d,
            max_tail_collective: 8.0 * d,
            gain_period: 3,
            riccati_tolerance: 1e-4,
        }
    }
}

impl SdreSpec {
    /// Every maximum must be positive and finite; the error names the field.
    pub fn validate(&self) -> Result<(), crate::FieldError> {
        for (name, v) in [
            ("max_vertical_speed", self.max_vertical_speed),
            ("max_rate", self.max_rate),
            ("max_attitude", self.max_attitude),
            ("max_height", self.max_height),
            ("max_attitude_integral", self.max_attitude_integral),
            ("max_height_integral", self.max_height_integral),
            ("max_collective", self.max_collective),
            ("max_cyclic", self.max_cyclic),
            ("max_tail_collective", self.max_tail_collective),
        ] {
            crate::error::check_positive(&format!("controller.{name}"), v)?;
        }
        if !(self.riccati_tolerance >= 1e-12 && self.riccati_tolerance <= 1e-2) {
            return Err(crate::FieldError::new(
                "controller.riccati_tolerance",
                format!(
                    "value {} is out of range (allowed: 1e-12 to 0.01)",
                    self.riccati_tolerance
                ),
            ));
        }
        if !(1..=1000).contains(&self.gain_period) {
            return Err(crate::FieldError::new(
                "controller.gain_period",
                format!(
                    "value {} is out of range (allowed: 1 to 1000 frames)",
                    self.gain_period
                ),
            ));
        }
        Ok(())
    }
}

/// The controller and its memory (integrators, last Riccati solution).
#[derive(Debug, Clone)]
pub struct Sdre {
    factorisation: Factorisation,
    trim: Trim,
    feedforward: Controls,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    integrators: [f64; 4],
    last: Option<CareSolution>,
    gain_period: u32,
    tolerance: f64,
    frames_since_solve: u32,
    /// Frames whose Riccati solve failed and reused the last good gain.
    pub fallbacks: u32,
}

/// Bryson's rule `1/max²` on each state and control.
fn bryson(maxima: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_iterator(
        maxima.len(),
        maxima.iter().map(|m| 1.0 / (m * m)),
    ))
}

impl Sdre {
    /// A controller with the default [`SdreSpec`], starting from the trim controls.
    pub fn new(trim: &Trim) -> Self {
        Self::with_spec(trim, &SdreSpec::default())
    }

    /// A controller with `spec`, starting from the trim controls.
    pub fn with_spec(trim: &Trim, spec: &SdreSpec) -> Self {
        let (v, w, a, h) = (
            spec.max_vertical_speed,
            spec.max_rate,
            spec.max_attitude,
            spec.max_height,
        );
        let (ia, ih) = (spec.max_attitude_integral, spec.max_height_integral);
        let q = bryson(&[v, w, w, w, a, a, a, h, ia, ia, ia, ih]);
        let r = bryson(&[
            spec.max_collective,
            spec.max_cyclic,
            spec.max_cyclic,
            spec.max_tail_collective,
        ]);
        Self {
            factorisation: spec.factorisation,
            trim: *trim,
            feedforward: trim.controls,
            q,
            r,
            integrators: [0.0; 4],
            last: None,
            gain_period: spec.gain_period.max(1),
            tolerance: spec.riccati_tolerance,
            frames_since_solve: 0,
            fallbacks: 0,
        }
    }

    /// Regulator error; `w_ref` is the body-z velocity `w` is regulated to.
    fn state_vector(s: &State, cmd: &Command, integrators: &[f64; 4], w_ref: f64) -> DVector<f64> {
        let (phi, theta, psi) = s.attitude.euler_angles();
        DVector::from_column_slice(&[
            s.velocity.z - w_ref,
            s.rates.x,
            s.rates.y,
            s.rates.z,
            phi - cmd.phi,
            theta - cmd.theta,
            wrap_angle(psi - cmd.psi),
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
        augment(&a10, &b10)
    }

    /// The secant model of [`Factorisation::Secant`] about `reference`, and `B` at `s`.
    fn secant(
        h: &Helicopter,
        s: &State,
        reference: &State,
        u: &Controls,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        // Gauss–Legendre on [0, 1], 3 nodes: exact for polynomials of degree 5.
        let r = (0.6f64).sqrt() / 2.0;
        let nodes = [
            (0.5 - r, 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.5 + r, 5.0 / 18.0),
        ];
        let (x, x_star) = (coordinates(s), coordinates(reference));
        let mut e = x - x_star;
        e[8] = wrap_angle(e[8]);
        let mut a10 = SMatrix::<f64, 10, 10>::zeros();
        for (node, weight) in nodes {
            let at = from_coordinates(&(x_star + e * node), s.position.x, s.position.y);
            let (a, _) = h.linearize_at(&at, u);
            a10 += a * weight;
        }
        let (_, b10) = h.linearize_at(s, u);
        augment(&a10, &b10)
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

    /// Controls giving zero angular and vertical acceleration at the frame's reference
    /// attitude and rates with the current velocity `s.velocity`; two chord-Newton steps from
    /// `guess` with a forward-difference Jacobian (the residual is smooth in the controls).
    fn model_inverse(h: &Helicopter, s: &State, reference: &State, guess: &Controls) -> Controls {
        let attitude = reference.attitude;
        let at = State {
            velocity: attitude.inverse() * (s.attitude * s.velocity),
            ..*reference
        };
        let residual = |u: &Controls| {
            let (d, _) = h.derivative(&at, u);
            let a = attitude * d.velocity;
            Vector4::new(d.rates.x, d.rates.y, d.rates.z, a.z)
        };
        let mut u = *guess;
        let mut lu = None;
        for _ in 0..2 {
            let r0 = residual(&u);
            // A chord step: the second iteration reuses the first one's Jacobian (the
            // start, the last frame's value, is already close).
            let lu = lu.get_or_insert_with(|| {
                let mut jac = Matrix4::zeros();
                for j in 0..4 {
                    let mut up = u;
                    up[j] += 1e-5;
                    jac.set_column(j, &((residual(&up) - r0) / 1e-5));
                }
                jac.lu()
            });
            let Some(step) = lu.solve(&r0) else {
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

    /// Controls for this frame at state `s` (true or estimated) and command `cmd`, advancing
    /// the integrators by `dt`.
    pub fn control(&mut self, h: &Helicopter, s: &State, cmd: &Command, dt: f64) -> Controls {
        // `w` is regulated to level flight at the current horizontal velocity (a tilted
        // aircraft in fast level flight has a large body `w`): at the current attitude for
        // the frozen Jacobian, at the reference's for the secant, whose error is `x − x*`.
        let reference = reference(s, cmd);
        let w_ref = match self.factorisation {
            Factorisation::FrozenJacobian | Factorisation::HoverLqr => level_w(s),
            Factorisation::Secant => reference.velocity.z,
        };
        let x = Self::state_vector(s, cmd, &self.integrators, w_ref);
        for i in 0..4 {
            self.integrators[i] += dt * [x[5], x[4], x[6], x[7]][i];
        }
        let (a, b) = match self.factorisation {
            Factorisation::HoverLqr => {
                if self.last.is_none() {
                    let (a, b) = Self::jacobians(h, &self.trim.state, &self.trim.controls);
                    match care(&a, &b, &self.q, &self.r) {
                        Ok(sol) => self.last = Some(sol),
                        Err(_) => self.fallbacks += 1,
                    }
                }
                return self.apply(h, &x);
            }
            // The feedforward first: it is smooth in time, so linearising at it (rather than
            // at the last applied controls, which saturation can make jump) keeps A and B
            // smooth.
            Factorisation::FrozenJacobian | Factorisation::Secant => {
                self.feedforward = Self::model_inverse(h, s, &reference, &self.feedforward);
                // Hold the gain between solves: neither A nor B is needed for it.
                self.frames_since_solve += 1;
                if self.last.is_some() && self.frames_since_solve < self.gain_period {
                    return self.apply(h, &x);
                }
                self.frames_since_solve = 0;
                if self.factorisation == Factorisation::Secant {
                    Self::secant(h, s, &reference, &self.feedforward)
                } else {
                    Self::jacobians(h, s, &self.feedforward)
                }
            }
        };
        let solved = match &self.last {
            Some(last) => care_warm_to(&a, &b, &self.q, &self.r, &last.x, self.tolerance),
            None => care(&a, &b, &self.q, &self.r),
        };
        match solved {
            Ok(sol) => self.last = Some(sol),
            Err(_) => self.fallbacks += 1,
        }
        self.apply(h, &x)
    }

    /// `u = u_ff − K x`, saturated (the feedforward alone while there is no gain yet).
    fn apply(&mut self, h: &Helicopter, x: &DVector<f64>) -> Controls {
        let Some(sol) = &self.last else {
            return self.feedforward;
        };
        let du = -&sol.k * x;
        let mut u = self.feedforward;
        for (i, [lo, hi]) in h.params.limits.in_control_order().into_iter().enumerate() {
            // Far outside the limits the feedforward has no meaning; keep it near them.
            let span = hi - lo;
            self.feedforward[i] = self.feedforward[i].clamp(lo - span, hi + span);
            u[i] = (self.feedforward[i] + du[i]).clamp(lo, hi);
        }
        u
    }
}

/// The frame's reference (secant and feedforward): commanded attitude and height, zero rates, level
/// flight at the current horizontal velocity.
fn reference(s: &State, cmd: &Command) -> State {
    let attitude = UnitQuaternion::from_euler_angles(cmd.phi, cmd.theta, cmd.psi);
    let mut v_ned = s.attitude * s.velocity;
    v_ned.z = 0.0;
    State {
        position: Vector3::new(s.position.x, s.position.y, -cmd.height),
        velocity: attitude.inverse() * v_ned,
        attitude,
        rates: Vector3::zeros(),
    }
}

/// Body-z velocity of level flight at the current horizontal velocity and attitude.
fn level_w(s: &State) -> f64 {
    let mut level = s.attitude * s.velocity;
    level.z = 0.0;
    (s.attitude.inverse() * level).z
}

/// The 10-state model without `u, v`, augmented with the integrators of the `[θ φ ψ h]`
/// errors.
fn augment(a10: &SMatrix<f64, 10, 10>, b10: &SMatrix<f64, 10, 4>) -> (DMatrix<f64>, DMatrix<f64>) {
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
