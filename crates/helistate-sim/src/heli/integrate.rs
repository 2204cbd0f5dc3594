//! Fixed-step RK4 (classical fourth order) for the helicopter; default step 5 ms.

use super::model::{Controls, Helicopter, State, StateDot};

/// Default integration step [s]: well inside the fastest rigid-body mode of either vehicle
/// (the convergence test measures what halving it changes over 10 s).
pub const DEFAULT_STEP: f64 = 0.005;

fn weighted(k: [&StateDot; 4], w: [f64; 4]) -> StateDot {
    let mut out = *k[0];
    out.position *= w[0];
    out.velocity *= w[0];
    out.attitude *= w[0];
    out.rates *= w[0];
    for (ki, wi) in k.iter().zip(w).skip(1) {
        out.position += ki.position * wi;
        out.velocity += ki.velocity * wi;
        out.attitude += ki.attitude * wi;
        out.rates += ki.rates * wi;
    }
    out
}

impl Helicopter {
    /// One RK4 step of `dt` with controls held; the quaternion is renormalised once, at the
    /// end (the stage states are renormalised too, which changes them by O(dt⁴)).
    pub fn step(&self, s: &State, u: &Controls, dt: f64) -> State {
        let (k1, _) = self.derivative(s, u);
        let (k2, _) = self.derivative(&s.add(&k1, 0.5 * dt), u);
        let (k3, _) = self.derivative(&s.add(&k2, 0.5 * dt), u);
        let (k4, _) = self.derivative(&s.add(&k3, dt), u);
        let d = weighted([&k1, &k2, &k3, &k4], [1.0, 2.0, 2.0, 1.0]);
        s.add(&d, dt / 6.0)
    }
}
