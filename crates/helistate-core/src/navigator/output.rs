//! The output predictor: the current-time estimate, carried forward from the fusion horizon
//! through the IMU samples still waiting in the buffer (docs/DESIGN.md §4.4).
//!
//! It integrates each arriving IMU sample with the same nominal integrators as the filters
//! (paper eqs. 8–9 and the trapezoidal eq. 1) into a *raw* state that is never corrected, and
//! keeps the raw attitude, velocity and position of every sample still buffered. Whenever the
//! horizon passes a sample (or fuses a measurement), the map from the raw trajectory to the
//! horizon's is re-anchored there: the rotation `δR = q_h q_raw⁻¹` and the velocity and
//! position of both at that instant. The output is the raw state carried through that map
//! ([`NominalPosition::carry`]; integration commutes with it), so it is always the horizon
//! state plus the buffered samples' increments, whatever the horizon did in between: O(1) per
//! sample, with no error that accumulates. What it leaves out is the effect, within the
//! window, of a gyro-bias change on the samples integrated before it; the attitude part of
//! that, `Σ (b_then − b_now) Δt` over the buffered samples, is carried in closed form.
//! The raw state is re-seeded from the horizon after a reset or initialisation, and every
//! [`RESEED_EVERY`] samples so that it never strays far from the estimate.

use super::buffer::Ring;
use crate::attitude::{AttitudeFilter, NominalAttitude};
use crate::error::Result;
use crate::position::{Kinematics, NominalPosition, PositionFilter};
use crate::rotation::{Quat, exp_local};
use crate::scalar::{Real, exp, lit};
use nalgebra::Vector3;

/// Gyro samples between re-seeds of the raw state from the horizon (about 5 s at 200 Hz):
/// the anchoring makes the output independent of it; it only bounds how far the raw
/// (uncorrected) integration drifts.
pub const RESEED_EVERY: usize = 1024;

/// A current-time estimate: attitude and gyro bias, and position, velocity and accelerometer
/// bias once the position filter has started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<T: Real = f64> {
    /// Attitude part (time, quaternion, gyro bias).
    pub attitude: NominalAttitude<T>,
    /// Position part (time, position, velocity, accelerometer bias).
    pub position: Option<NominalPosition<T>>,
}

impl<T: Real> Output<T> {
    /// The filters' own state (no delay to bridge).
    pub fn of_filters<const N: usize>(
        attitude: &AttitudeFilter<T>,
        position: &PositionFilter<N, T>,
    ) -> Option<Self> {
        Some(Self {
            attitude: *attitude.nominal()?,
            position: position.nominal().copied(),
        })
    }
}

/// The raw attitude after one buffered gyro sample, and the bias and step it was integrated
/// with.
#[derive(Debug, Clone, Copy)]
struct AttitudeMark<T: Real = f64> {
    t: f64,
    q: Quat<T>,
    bias_dt: Vector3<T>,
    dt: T,
}

impl<T: Real> Default for AttitudeMark<T> {
    fn default() -> Self {
        Self {
            t: f64::NAN,
            q: Quat::identity(),
            bias_dt: Vector3::zeros(),
            dt: T::zero(),
        }
    }
}

/// The raw velocity and position after one buffered accelerometer sample.
#[derive(Debug, Clone, Copy, Default)]
struct PositionMark<T: Real = f64> {
    t: f64,
    at: Kinematics<T>,
}

/// The map from the raw trajectory to the horizon's: at time `t`, the raw `from` corresponds to
/// the horizon's `to`, and the raw frame is rotated by `dr` from the horizon's.
#[derive(Debug, Clone, Copy)]
struct Anchor<T: Real = f64> {
    t: f64,
    dr: Quat<T>,
    from: Kinematics<T>,
    to: Kinematics<T>,
}

impl<T: Real> Default for Anchor<T> {
    fn default() -> Self {
        Self {
            t: 0.0,
            dr: Quat::identity(),
            from: Kinematics::default(),
            to: Kinematics::default(),
        }
    }
}

/// Times closer than this are the same sample (as the navigator's tie rule).
const SAME_TIME: f64 = super::TIME_EPSILON;

/// The predictor's raw state, the marks of the buffered samples and the anchor.
#[derive(Debug, Clone)]
pub(crate) struct Predictor<const B: usize, T: Real = f64> {
    raw: Option<Output<T>>,
    attitude_marks: Ring<AttitudeMark<T>, B>,
    position_marks: Ring<PositionMark<T>, B>,
    anchor: Anchor<T>,
    /// `Σ b Δt` and `Σ Δt` over the attitude marks still buffered.
    sum_bias_dt: Vector3<T>,
    sum_dt: T,
    since_reseed: usize,
    stale: bool,
    /// An IMU interval longer than this [s] is a gap the raw state is not integrated across
    /// (the navigator's `max_imu_gap`): it holds, as dead reckoning does, until the filters
    /// restart.
    max_gap: f64,
}

impl<const B: usize, T: Real> Default for Predictor<B, T> {
    fn default() -> Self {
        Self::new(f64::INFINITY)
    }
}

impl<const B: usize, T: Real> Predictor<B, T> {
    /// A predictor that holds across IMU intervals longer than `max_gap` [s].
    pub(crate) fn new(max_gap: f64) -> Self {
        Self {
            raw: None,
            attitude_marks: Ring::default(),
            position_marks: Ring::default(),
            anchor: Anchor::default(),
            sum_bias_dt: Vector3::zeros(),
            sum_dt: T::zero(),
            since_reseed: 0,
            stale: false,
            max_gap,
        }
    }

    /// The current-time estimate: the raw state carried through the anchor, its attitude
    /// turned by the buffered samples' bias difference.
    pub(crate) fn output(&self) -> Option<Output<T>> {
        let raw = self.raw?;
        let a = &self.anchor;
        let mut attitude = raw.attitude;
        // Σ (b_then − b_now) Δt: the rotation the buffered samples lack (first order).
        let beta = self.sum_bias_dt - attitude.bias * self.sum_dt;
        attitude.q = Quat::new_normalize(*(a.dr * attitude.q * exp_local(&beta)).quaternion());
        let position = raw.position.map(|mut p| {
            p.carry(a.t, &a.from, &a.to, &a.dr);
            p
        });
        Some(Output { attitude, position })
    }

    /// The filters changed in a way the anchoring does not cover (reset, initialisation,
    /// IMU gap, a sample integrated outside the buffer).
    pub(crate) fn invalidate(&mut self) {
        self.stale = true;
    }

    /// Whether to re-seed from the horizon: no state yet, invalidated, or [`RESEED_EVERY`]
    /// samples since the last time.
    pub(crate) fn needs_resync(&self) -> bool {
        self.raw.is_none() || self.stale || self.since_reseed >= RESEED_EVERY
    }

    /// Re-seeds the raw state from the filters' horizon state and integrates every buffered
    /// IMU sample, marking each.
    pub(crate) fn resync(
        &mut self,
        horizon: Option<Output<T>>,
        gyros: &Ring<(f64, [T; 3]), B>,
        accels: &Ring<(f64, [T; 3]), B>,
    ) -> Result<()> {
        // Field by field: the rings are large, and only their indices need resetting.
        self.raw = horizon;
        self.attitude_marks.clear();
        self.position_marks.clear();
        // The identity map, anchored at the horizon state itself: `carry` works on the
        // interval since the anchor, which must stay short (a time stamp of ~1e9 s, as UNIX
        // times are, would otherwise cancel gΔt against itself to nothing).
        self.anchor = match self.raw.and_then(|r| r.position) {
            Some(p) => {
                let at = Kinematics {
                    velocity: p.velocity,
                    position: p.position,
                };
                Anchor {
                    t: p.t,
                    dr: Quat::identity(),
                    from: at,
                    to: at,
                }
            }
            None => Anchor::default(),
        };
        self.sum_bias_dt = Vector3::zeros();
        self.sum_dt = T::zero();
        self.stale = false;
        if self.raw.is_none() {
            return Ok(());
        }
        let (mut g, mut a) = (gyros.iter().peekable(), accels.iter().peekable());
        loop {
            // Gyro first among equal times, as the filters release them.
            let gyro_next = match (g.peek(), a.peek()) {
                (Some(x), Some(y)) => x.0 <= y.0,
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if gyro_next {
                if let Some((t, w)) = g.next() {
                    self.integrate_gyro(*t, w)?;
                }
            } else if let Some((t, f)) = a.next() {
                self.integrate_accel(*t, f)?;
            }
        }
        self.since_reseed = 0;
        Ok(())
    }

    fn integrate_gyro(&mut self, t: f64, w: &[T; 3]) -> Result<()> {
        let Some(s) = self.raw.as_mut() else {
            return Ok(());
        };
        if t - s.attitude.t > self.max_gap {
            // Across a gap no rate is known: hold (the filters restart after it), and
            // re-anchor, since the anchored map's `gΔt` terms would span the gap.
            s.attitude.skip_to(t, w);
            self.stale = true;
            return Ok(());
        }
        let (_, dt) = s.attitude.integrate_gyro(t, w)?;
        let bias_dt = s.attitude.bias * dt;
        self.sum_bias_dt += bias_dt;
        self.sum_dt += dt;
        let mark = AttitudeMark {
            t,
            q: s.attitude.q,
            bias_dt,
            dt,
        };
        if let Some(old) = self.attitude_marks.push(mark) {
            self.forget(&old);
        }
        Ok(())
    }

    fn integrate_accel(&mut self, t: f64, f: &[T; 3]) -> Result<()> {
        let Some(s) = self.raw.as_mut() else {
            return Ok(());
        };
        let Some(p) = s.position.as_mut() else {
            return Ok(());
        };
        if p.last_accel_time().is_some_and(|tp| t - tp > self.max_gap) {
            p.skip_to(t, &Vector3::from(*f), &s.attitude.q);
            self.stale = true;
            return Ok(());
        }
        p.integrate_accel(t, f, &s.attitude.q)?;
        let at = Kinematics {
            velocity: p.velocity,
            position: p.position,
        };
        self.position_marks.push(PositionMark { t, at });
        Ok(())
    }

    fn forget(&mut self, m: &AttitudeMark<T>) {
        self.sum_bias_dt -= m.bias_dt;
        self.sum_dt -= m.dt;
    }

    /// A gyro sample arrived (after the buffered ones).
    pub(crate) fn gyro(&mut self, t: f64, w: &[T; 3]) {
        self.since_reseed += 1;
        if self.integrate_gyro(t, w).is_err() {
            self.stale = true;
        }
    }

    /// An accelerometer sample arrived (after the buffered ones).
    pub(crate) fn accel(&mut self, t: f64, f: &[T; 3]) {
        if self.integrate_accel(t, f).is_err() {
            self.stale = true;
        }
    }

    /// The horizon integrated the gyro sample at `t` and is now `horizon`: the rotation
    /// between the raw and horizon trajectories is re-anchored at that sample.
    pub(crate) fn gyro_released(&mut self, t: f64, horizon: &NominalAttitude<T>) {
        while let Some(m) = self.attitude_marks.front().copied() {
            if m.t > t + SAME_TIME {
                return;
            }
            self.attitude_marks.pop();
            self.forget(&m);
            if m.t >= t - SAME_TIME {
                self.anchor.dr = horizon.q * m.q.inverse();
                if let Some(s) = self.raw.as_mut() {
                    s.attitude.bias = horizon.bias;
                }
                return;
            }
        }
    }

    /// The horizon integrated the accelerometer sample at `t` and is now `horizon`: the
    /// velocity and position are re-anchored at that sample.
    pub(crate) fn accel_released(&mut self, t: f64, horizon: &NominalPosition<T>) {
        while let Some(m) = self.position_marks.front().copied() {
            if m.t > t + SAME_TIME {
                return;
            }
            self.position_marks.pop();
            if m.t >= t - SAME_TIME {
                self.anchor.t = m.t;
                self.anchor.from = m.at;
                self.anchor.to = Kinematics {
                    velocity: horizon.velocity,
                    position: horizon.position,
                };
                return;
            }
        }
    }

    /// The horizon fused a measurement at its time: `before` and `after` are its attitude
    /// and position just before and after. The anchor moves to that instant (the raw point
    /// that maps to `before`) and takes the corrected state and rotation; the raw state takes
    /// the new biases for the samples still to come.
    pub(crate) fn corrected(
        &mut self,
        before: (&NominalAttitude<T>, Option<&NominalPosition<T>>),
        after: (&NominalAttitude<T>, Option<&NominalPosition<T>>),
    ) {
        let Some(s) = self.raw.as_mut() else {
            return;
        };
        let dr_c = after.0.q * before.0.q.inverse();
        if let (Some(b), Some(a), true) = (before.1, after.1, s.position.is_some()) {
            // The raw point that maps to `before`: the anchor's map inverted.
            let a0 = &self.anchor;
            let before = Kinematics {
                velocity: b.velocity,
                position: b.position,
            };
            let from = before.carried(T::of(b.t - a0.t), &a0.to, &a0.from, &a0.dr.inverse());
            self.anchor.t = b.t;
            self.anchor.from = from;
            self.anchor.to = Kinematics {
                velocity: a.velocity,
                position: a.position,
            };
            if let Some(p) = s.position.as_mut() {
                p.accel_bias = a.accel_bias;
                let dc = a.accel_correction - b.accel_correction;
                if dc != Vector3::zeros() {
                    let dc_raw = self.anchor.dr.inverse() * dc;
                    shift_for_coupling(&mut self.position_marks, p, &dc_raw, a.t);
                }
            }
        }
        self.anchor.dr = dr_c * self.anchor.dr;
        s.attitude.bias = after.0.bias;
    }
}

/// A change `δc` (raw frame) of the attitude-coupling correction at `t_c` acts on every
/// sample after it, decaying as `e^{−(t−t_c)/τ}`: the raw state and the marks after `t_c` take
/// its integral and double integral, so that the anchor carries it as the horizon will
/// integrate it.
fn shift_for_coupling<const B: usize, T: Real>(
    marks: &mut Ring<PositionMark<T>, B>,
    raw: &mut NominalPosition<T>,
    dc: &Vector3<T>,
    t_c: f64,
) {
    let tau = raw.tau;
    let shift = |at: &mut Kinematics<T>, dt: T, e: T| {
        // ∫₀^Δt e^{−s/τ} ds = τ(1 − e^{−Δt/τ}) and its integral τ(Δt − ·) (Δt ≤ 1 s here, so
        // the cancellation costs at most a few digits of a correction to a correction).
        let (iv, ip) = if tau > T::zero() {
            let iv = tau * (T::one() - e);
            (iv, tau * (dt - iv))
        } else {
            (dt, lit::<T>(0.5) * dt * dt)
        };
        at.velocity += dc * iv;
        at.position += dc * ip;
    };
    // e^{−(t−t_c)/τ} along the marks by its recurrence: the marks are evenly spaced as a rule,
    // so one exponential serves them all.
    let (mut t_prev, mut e, mut step) = (t_c, T::one(), (f64::NAN, T::one()));
    marks.for_each_mut(|m| {
        if m.t > t_c {
            let h = m.t - t_prev;
            if (step.0 - h).abs() > crate::accel::SAME_STEP * h || step.0.is_nan() {
                step = (h, decay(T::of(h), tau));
            }
            e *= step.1;
            t_prev = m.t;
            shift(&mut m.at, T::of(m.t - t_c), e);
        }
    });
    let mut at = Kinematics {
        velocity: raw.velocity,
        position: raw.position,
    };
    let since = T::of(raw.t - t_c);
    let e_now = decay(since, tau);
    shift(&mut at, since, e_now);
    raw.velocity = at.velocity;
    raw.position = at.position;
    raw.accel_correction += dc * e_now;
}

/// `e^{−Δt/τ}`, the decay of the attitude-coupling correction (1 without it).
fn decay<T: Real>(dt: T, tau: T) -> T {
    if tau > T::zero() {
        exp(-dt / tau)
    } else {
        T::one()
    }
}
