//! The output predictor: the current-time estimate, carried forward from the fusion horizon
//! through the IMU samples still waiting in the buffer (docs/DESIGN.md §4.4).
//!
//! It integrates each arriving IMU sample with the same nominal integrators as the filters
//! (paper eqs. 8–9 and the trapezoidal eq. 1), so between corrections it is exactly the
//! horizon state propagated to now. A correction at the horizon is carried to now in closed
//! form: an attitude change `δR = q⁺ q⁻⁻¹` rotates everything integrated since the horizon
//! time (velocity and position increments net of gravity included), a position or velocity
//! change shifts it. What that leaves out (a bias change acting on the buffered samples) is
//! removed by re-integrating the buffer from the horizon state once per buffer length, and at
//! once after a reset or initialisation.

use super::buffer::Ring;
use crate::attitude::{AttitudeFilter, NominalAttitude};
use crate::error::Result;
use crate::position::{NominalPosition, PositionFilter};
use crate::rotation::{Quat, exp_local};

/// A current-time estimate: attitude and gyro bias, and position, velocity and accelerometer
/// bias once the position filter has started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Attitude part (time, quaternion, gyro bias).
    pub attitude: NominalAttitude,
    /// Position part (time, position, velocity, accelerometer bias).
    pub position: Option<NominalPosition>,
}

impl Output {
    /// The filters' own state (no delay to bridge).
    pub fn of_filters<const N: usize>(
        attitude: &AttitudeFilter,
        position: &PositionFilter<N>,
    ) -> Option<Self> {
        Some(Self {
            attitude: *attitude.nominal()?,
            position: position.nominal().copied(),
        })
    }
}

/// The predictor's state and when it was last re-seeded from the filters.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Predictor {
    state: Option<Output>,
    since_resync: usize,
    stale: bool,
}

impl Predictor {
    pub(crate) fn output(&self) -> Option<Output> {
        self.state
    }

    /// The filters changed in a way the closed-form carry does not cover.
    pub(crate) fn invalidate(&mut self) {
        self.stale = true;
    }

    /// Whether to re-integrate from the horizon: no state yet, invalidated, or a whole buffer
    /// (`window` samples) integrated since the last time.
    pub(crate) fn needs_resync(&self, window: usize) -> bool {
        self.state.is_none() || self.stale || self.since_resync >= window.max(1)
    }

    /// Re-seeds from the filters' horizon state and integrates every buffered IMU sample.
    pub(crate) fn resync<const N: usize, const B: usize>(
        &mut self,
        attitude: &AttitudeFilter,
        position: &PositionFilter<N>,
        gyros: &Ring<(f64, [f64; 3]), B>,
        accels: &Ring<(f64, [f64; 3]), B>,
    ) -> Result<()> {
        self.since_resync = 0;
        self.stale = false;
        let Some(mut s) = Output::of_filters(attitude, position) else {
            self.state = None;
            return Ok(());
        };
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
                    s.attitude.integrate_gyro(*t, w)?;
                }
            } else if let Some((t, f)) = a.next()
                && let Some(p) = s.position.as_mut()
            {
                p.integrate_accel(*t, f, &s.attitude.q)?;
            }
        }
        self.state = Some(s);
        Ok(())
    }

    /// A new gyro sample at the current time.
    pub(crate) fn gyro(&mut self, t: f64, w: &[f64; 3]) {
        if let Some(s) = self.state.as_mut() {
            self.since_resync += 1;
            if s.attitude.integrate_gyro(t, w).is_err() {
                self.stale = true;
            }
        }
    }

    /// A new accelerometer sample at the current time.
    pub(crate) fn accel(&mut self, t: f64, f: &[f64; 3]) {
        if let Some(s) = self.state.as_mut()
            && let Some(p) = s.position.as_mut()
            && p.integrate_accel(t, f, &s.attitude.q).is_err()
        {
            self.stale = true;
        }
    }

    /// The attitude filter went from `before` to `after` at the horizon; `position` is the
    /// position filter's state there, `window` the time from the horizon to now [s].
    ///
    /// The buffered gyro samples were integrated with the old bias: the new one turns the
    /// window's rotation by `−δb · window` (first order, in the body frame of now).
    pub(crate) fn attitude_corrected(
        &mut self,
        before: &NominalAttitude,
        after: &NominalAttitude,
        position: Option<&NominalPosition>,
        window: f64,
    ) {
        let Some(s) = self.state.as_mut() else {
            return;
        };
        let dr = after.q * before.q.inverse();
        let bias_turn = exp_local(&((before.bias - after.bias) * window.max(0.0)));
        s.attitude.q = Quat::new_normalize(*(dr * s.attitude.q * bias_turn).quaternion());
        s.attitude.bias = after.bias;
        if let (Some(o), Some(f)) = (s.position.as_mut(), position) {
            o.rotate_since(f, &dr);
        }
    }

    /// The position filter went from `before` to `after` at the horizon.
    pub(crate) fn position_corrected(&mut self, before: &NominalPosition, after: &NominalPosition) {
        if let Some(o) = self.state.as_mut().and_then(|s| s.position.as_mut()) {
            let dt = o.t - after.t;
            let dv = after.velocity - before.velocity;
            // The attitude-coupling correction δc acts on the whole window, decaying as
            // e^{−s/τ}: it adds ∫δc e^{−s/τ} ds to the velocity and its integral to the
            // position.
            let dc = after.accel_correction - before.accel_correction;
            let (iv, ip) = decayed_integrals(dt, o.tau);
            o.position += after.position - before.position + dv * dt + dc * ip;
            o.velocity += dv + dc * iv;
            o.accel_bias = after.accel_bias;
            o.accel_correction += dc * decay(dt, o.tau);
        }
    }
}

/// `e^{−Δt/τ}` (1 without a correlation time).
fn decay(dt: f64, tau: f64) -> f64 {
    if tau > 0.0 { libm::exp(-dt / tau) } else { 1.0 }
}

/// `(∫₀^Δt e^{−s/τ} ds, ∫₀^Δt ∫₀^u e^{−s/τ} ds du)`: what a unit acceleration decaying with
/// `τ` adds to velocity and position over `Δt` (`Δt` and `Δt²/2` without decay).
fn decayed_integrals(dt: f64, tau: f64) -> (f64, f64) {
    if tau <= 0.0 {
        return (dt, 0.5 * dt * dt);
    }
    let iv = tau * (1.0 - decay(dt, tau));
    (iv, tau * (dt - iv))
}
