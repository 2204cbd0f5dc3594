//! Analytic kinematic trajectories: truth that owes nothing to the estimator's code.
//!
//! Attitude is given as 3-2-1 Euler angles that are sums of sinusoids, so the quaternion,
//! the body rate and its derivative are closed-form; position likewise. The filters are then
//! tested against exact truth rather than against another integrator.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// One sinusoid on a ramp, `a sin(2π f t + φ) + offset + rate t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude.
    pub amplitude: f64,
    /// Frequency [Hz].
    pub frequency: f64,
    /// Phase [rad].
    pub phase: f64,
    /// Constant offset.
    pub offset: f64,
    /// Slope of the ramp [unit/s] (a yaw that keeps turning, a speed that is held).
    pub rate: f64,
}

impl Sine {
    /// Value, first and second derivative at `t`.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let w = std::f64::consts::TAU * self.frequency;
        let (s, c) = (w * t + self.phase).sin_cos();
        (
            self.offset + self.rate * t + self.amplitude * s,
            self.rate + self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )
    }
}

/// The named trajectories of a synthetic recording: the caller's manoeuvre, or one of
/// accelerated flight in which a specific-force inclinometer does not read the attitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Trajectory {
    /// [`Manoeuvre::lively`] (or, from Rust, the recording's own manoeuvre).
    #[default]
    Lively,
    /// A level coordinated turn at 30° of bank, 20 m/s.
    #[serde(rename = "turn_30")]
    Turn30,
    /// A level coordinated turn at 45° of bank, 20 m/s.
    #[serde(rename = "turn_45")]
    Turn45,
    /// 0 → 40 kt → 0 in forward flight, every 40 s.
    AccelerateDecelerate,
    /// Pull-up load factors at 20 m/s: height bobbing 12.4 m every 10 s, 1.5 g at each
    /// bottom, pitch along the flight path. The acceleration is vertical, so the specific
    /// force stays vertical and even the gravity model reads the attitude: the case where
    /// compensation must cost no accuracy.
    PullUp,
    /// A climb out of hover: 5 m/s up, 10 m/s forward.
    ClimbOut,
    /// A hover: the height bobbing ±0.2 m every 8 s, the position wandering ±0.5 m and the
    /// heading ±10°, as a hovering helicopter holds its spot (with `ground_clearance`, the
    /// case of a hover in ground effect).
    Hover,
    /// The attitude swung briskly (roll ±30° at 0.4 Hz, pitch ±20° at 0.25 Hz, yaw ±90° at
    /// 0.03 Hz: up to 75°/s, as a multirotor or a helicopter flies a pattern) over a tenth of
    /// [`Manoeuvre::lively`]'s translation: the flight of the logged-IMU-rate study.
    Manoeuvring,
}

/// A smooth 3-D manoeuvre: Euler angles and NED position as sinusoids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manoeuvre {
    /// Roll, pitch, yaw [rad].
    pub euler: [Sine; 3],
    /// North, east, down position [m].
    pub position: [Sine; 3],
}

impl Manoeuvre {
    /// A lively default: roll ±30°, pitch ±20° (keeps clear of gimbal lock), yaw sweeping
    /// ±90°, and a few metres of motion on each axis with accelerations of a few m/s².
    pub fn lively() -> Self {
        use std::f64::consts::FRAC_PI_2;
        let d = std::f64::consts::PI / 180.0;
        let s = |amplitude, frequency, phase, offset| Sine {
            amplitude,
            frequency,
            phase,
            offset,
            rate: 0.0,
        };
        Self {
            euler: [
                s(30.0 * d, 0.11, 0.3, 0.0),
                s(20.0 * d, 0.07, 1.1, 2.0 * d),
                s(90.0 * d, 0.013, 0.0, 10.0 * d),
            ],
            // Phase π/2: the vehicle starts at rest.
            position: [
                s(40.0, 0.03, FRAC_PI_2, 0.0),
                s(25.0, 0.045, FRAC_PI_2, 0.0),
                s(5.0, 0.06, FRAC_PI_2, -20.0),
            ],
        }
    }

    /// A named manoeuvre of accelerated flight ([`Trajectory`]), or `None` for
    /// [`Trajectory::Lively`] (the caller's own).
    pub fn of(trajectory: Trajectory) -> Option<Self> {
        use std::f64::consts::{FRAC_PI_2, TAU};
        let g = crate::heli::model::G;
        let s = |amplitude: f64, frequency: f64, phase: f64, offset: f64, rate: f64| Sine {
            amplitude,
            frequency,
            phase,
            offset,
            rate,
        };
        let constant = |offset| s(0.0, 0.0, 0.0, offset, 0.0);
        let height = constant(-50.0);
        Some(match trajectory {
            Trajectory::Lively => return None,
            Trajectory::Manoeuvring => {
                // Little translation (accelerations below 0.15 m/s²), so the attitude error
                // left is the strapdown integration's, not the inclinometer's.
                let d = std::f64::consts::PI / 180.0;
                let mut position = Self::lively().position;
                for p in &mut position {
                    p.amplitude *= 0.1;
                }
                Self {
                    euler: [
                        s(30.0 * d, 0.4, 0.3, 0.0, 0.0),
                        s(20.0 * d, 0.25, 1.1, 2.0 * d, 0.0),
                        s(90.0 * d, 0.03, 0.0, 10.0 * d, 0.0),
                    ],
                    position,
                }
            }
            Trajectory::Turn30 | Trajectory::Turn45 => {
                // A level coordinated turn at V = 20 m/s: bank φ, yaw rate Ω = g tan φ / V,
                // radius V/Ω; the specific force lies along body z (Stevens & Lewis §2.5).
                let bank = if trajectory == Trajectory::Turn30 {
                    30f64.to_radians()
                } else {
                    45f64.to_radians()
                };
                let v = 20.0;
                let omega = g * bank.tan() / v;
                let radius = v / omega;
                let f = omega / TAU;
                Self {
                    euler: [constant(bank), constant(0.0), s(0.0, 0.0, 0.0, 0.0, omega)],
                    position: [
                        s(radius, f, 0.0, 0.0, 0.0),
                        s(-radius, f, FRAC_PI_2, radius, 0.0),
                        height,
                    ],
                }
            }
            Trajectory::AccelerateDecelerate => {
                // 0 → 40 kt → 0 north in 40 s (peak 1.6 m/s²), nose down to accelerate and
                // up to stop, as a helicopter tilts its thrust: θ = −atan(a/g).
                let (top, period) = (20.58, 40.0);
                let w = TAU / period;
                let peak = 0.5 * top * w;
                Self {
                    euler: [
                        constant(0.0),
                        s(-(peak / g).atan(), 1.0 / period, 0.0, 0.0, 0.0),
                        constant(0.0),
                    ],
                    position: [
                        s(-0.5 * top / w, 1.0 / period, 0.0, 0.0, 0.5 * top),
                        constant(0.0),
                        height,
                    ],
                }
            }
            Trajectory::PullUp => {
                // 20 m/s north; height 12.4 (1 − cos ωt) with a 10 s period: 1.5 g at the
                // bottom of each cycle (Aω² = g/2), pitch along the flight path.
                let (v, period) = (20.0, 10.0);
                let w = TAU / period;
                let amplitude = 0.5 * g / (w * w);
                Self {
                    euler: [
                        constant(0.0),
                        s((amplitude * w / v).atan(), 1.0 / period, 0.0, 0.0, 0.0),
                        constant(0.0),
                    ],
                    position: [
                        s(0.0, 0.0, 0.0, 0.0, v),
                        constant(0.0),
                        s(amplitude, 1.0 / period, FRAC_PI_2, -50.0 - amplitude, 0.0),
                    ],
                }
            }
            Trajectory::Hover => {
                let d = std::f64::consts::PI / 180.0;
                Self {
                    euler: [
                        s(2.0 * d, 0.2, 0.0, 0.0, 0.0),
                        s(2.0 * d, 0.15, 1.0, 0.0, 0.0),
                        s(10.0 * d, 0.02, 0.0, 0.0, 0.0),
                    ],
                    position: [
                        s(0.5, 0.05, FRAC_PI_2, -0.5, 0.0),
                        s(0.5, 0.035, FRAC_PI_2, -0.5, 0.0),
                        s(0.2, 0.125, FRAC_PI_2, -0.2, 0.0),
                    ],
                }
            }
            Trajectory::ClimbOut => {
                // From hover: climb rate 0 → 5 m/s and forward speed 0 → 10 m/s over 30 s,
                // nose down as it accelerates.
                let period = 30.0;
                let w = TAU / period;
                let ramp = |top: f64, sign: f64| {
                    s(
                        -sign * 0.5 * top / w,
                        1.0 / period,
                        0.0,
                        0.0,
                        sign * 0.5 * top,
                    )
                };
                Self {
                    euler: [
                        constant(0.0),
                        s(-(0.5 * 10.0 * w / g).atan(), 1.0 / period, 0.0, 0.0, 0.0),
                        constant(0.3),
                    ],
                    position: [ramp(10.0, 1.0), constant(0.0), ramp(5.0, -1.0)],
                }
            }
        })
    }

    /// Euler angles, their rates and accelerations at `t`.
    pub fn euler(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let mut e = [0.0; 3];
        let mut de = [0.0; 3];
        let mut dde = [0.0; 3];
        for i in 0..3 {
            (e[i], de[i], dde[i]) = self.euler[i].eval(t);
        }
        (e, de, dde)
    }

    /// True attitude, body → NED (nalgebra's 3-2-1 constructor, not the core's).
    pub fn quaternion(&self, t: f64) -> UnitQuaternion<f64> {
        let (e, _, _) = self.euler(t);
        UnitQuaternion::from_euler_angles(e[0], e[1], e[2])
    }

    /// True body angular rate [rad/s]: `ω = E(φ, θ) [φ̇ θ̇ ψ̇]ᵀ` (Stevens & Lewis eq. 1.4-3).
    pub fn body_rate(&self, t: f64) -> Vector3<f64> {
        let (e, de, _) = self.euler(t);
        let (sr, cr) = e[0].sin_cos();
        let (sp, cp) = e[1].sin_cos();
        let m = Matrix3::new(1.0, 0.0, -sp, 0.0, cr, sr * cp, 0.0, -sr, cr * cp);
        m * Vector3::from(de)
    }

    /// Position, velocity and acceleration in NED at `t`.
    pub fn translation(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let mut r = Vector3::zeros();
        let mut v = Vector3::zeros();
        let mut a = Vector3::zeros();
        for i in 0..3 {
            (r[i], v[i], a[i]) = self.position[i].eval(t);
        }
        (r, v, a)
    }

    /// Specific force in the body frame: `f = R(q)ᵀ (a − g)` (docs/DESIGN.md §3).
    pub fn specific_force(&self, t: f64) -> Vector3<f64> {
        let (_, _, a) = self.translation(t);
        self.quaternion(t).inverse() * (a - crate::GRAVITY_NED)
    }
}

/// Classical coning motion: `q(t) = qz(Ωt) ⊗ qx(α) ⊗ qz(−Ωt)`, body rate
/// `ω = (Ω sin α sin(−Ωt), Ω sin α cos(−Ωt), Ω(cos α − 1))`, derived by `2 q⁻¹ q̇`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coning {
    /// Half-cone angle α [rad].
    pub half_angle: f64,
    /// Coning frequency Ω [rad/s].
    pub rate: f64,
}

impl Coning {
    /// True attitude at `t`.
    pub fn quaternion(&self, t: f64) -> UnitQuaternion<f64> {
        let z = Vector3::z_axis();
        let x = Vector3::x_axis();
        UnitQuaternion::from_axis_angle(&z, self.rate * t)
            * UnitQuaternion::from_axis_angle(&x, self.half_angle)
            * UnitQuaternion::from_axis_angle(&z, -self.rate * t)
    }

    /// True body rate at `t`.
    pub fn body_rate(&self, t: f64) -> Vector3<f64> {
        let (sa, ca) = self.half_angle.sin_cos();
        let b = -self.rate * t;
        Vector3::new(
            self.rate * sa * b.sin(),
            self.rate * sa * b.cos(),
            self.rate * (ca - 1.0),
        )
    }
}
