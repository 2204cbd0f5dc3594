//! Rotor thrust and induced velocity, after Heffley & Mnich (NASA CR-177476, §2.1): blade-
//! element thrust `T = ρΩR²abc/4 (w_b − v_i)` with
//! `w_b = w_r + ΩR [⅔θ₀(1 + 3/2 μ²) + ½θ_tw(1 + μ²)]` (the μ² factors are the usual blade-
//! element integrals, e.g. Padfield, *Helicopter Flight Dynamics*, eq. 3.64), balanced against
//! momentum theory. The report integrates lift to the tip; we integrate to `B R` with the
//! classical tip-loss factor `B` (Prouty, *Helicopter Performance, Stability, and Control*,
//! §1: `B ≈ 0.97`), which scales the inflow term by `B²`, the pitch term by `B³` and the
//! twist term by `B⁴` — `T = ρΩR²abc/4 · B² (w_b − v_i)`,
//! `w_b = w_r + ΩR [⅔Bθ₀(1 + 3/2 μ²) + ½B²θ_tw(1 + μ²)]` (`B = 1` is the report's form),
//! balanced against
//! momentum theory `v_i² = √((v̂²/2)² + (T/2ρA)²) − v̂²/2`, `v̂² = u² + v² + w_r(w_r − 2v_i)`.
//! The report iterates this a few times; we solve it by Newton's method to 1e-12 so that the
//! hover identity `v_i = √(T/2ρA)` holds to round-off.

/// Rotor constants used by the thrust/inflow balance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorDisc {
    /// Air density [kg/m³].
    pub rho: f64,
    /// Radius [m].
    pub radius: f64,
    /// Rotor speed [rad/s].
    pub omega: f64,
    /// `ρ Ω R² a b c / 4 · B²` [N s/m].
    pub thrust_gain: f64,
    /// Tip-loss factor `B` (1: lift to the tip).
    pub tip_loss: f64,
    /// Disc area [m²].
    pub area: f64,
}

/// Result of the balance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorSolution {
    /// Thrust along the disc normal [N].
    pub thrust: f64,
    /// Induced velocity [m/s].
    pub induced: f64,
    /// Newton iterations used.
    pub iterations: u32,
}

impl RotorDisc {
    /// Thrust and induced velocity for in-plane speed² `in_plane2` [m²/s²], velocity through
    /// the disc `wr` (positive from below, i.e. the rotor moving towards its wake) and blade
    /// pitch `theta0`, twist `twist`.
    pub fn solve(&self, in_plane2: f64, wr: f64, theta0: f64, twist: f64) -> RotorSolution {
        self.solve_from(in_plane2, wr, theta0, twist, None)
    }

    /// [`Self::solve`] starting Newton's method from `guess` (e.g. the previous pass).
    pub fn solve_from(
        &self,
        in_plane2: f64,
        wr: f64,
        theta0: f64,
        twist: f64,
        guess: Option<f64>,
    ) -> RotorSolution {
        let tip = self.omega * self.radius;
        let mu2 = in_plane2 / (tip * tip);
        let b = self.tip_loss;
        let wb = wr
            + tip
                * (2.0 / 3.0 * b * theta0 * (1.0 + 1.5 * mu2) + 0.5 * b * b * twist * (1.0 + mu2));
        let k = 2.0 * self.rho * self.area;
        let thrust = |vi: f64| self.thrust_gain * (wb - vi);
        // Momentum theory in its signed form `T = 2ρA v_i V'`, `V'² = u² + v² + (w_r − v_i)²`
        // (squaring it gives the report's `v_i²` formula). The squared form also admits a
        // spurious root with negative thrust and positive v_i, which Newton's method can jump
        // to after a large control step; the signed form cannot.
        // Residual and its slope together: one square root per evaluation.
        let eval = |vi: f64| {
            let v = (in_plane2 + (wr - vi) * (wr - vi)).sqrt().max(1e-9);
            (
                k * vi * v - thrust(vi),
                k * (v + vi * (vi - wr) / v) + self.thrust_gain,
            )
        };
        // Without a guess, start from the exact hover root of `k v_i² + K v_i − K w_b = 0`.
        let mut vi = guess.filter(|g| g.is_finite()).unwrap_or_else(|| {
            let gain = self.thrust_gain;
            let disc = gain * gain + 4.0 * k * gain * wb.abs();
            wb.signum() * ((disc.sqrt() - gain) / (2.0 * k)).max(1e-3 * tip)
        });
        let mut iterations = 0;
        let (mut f, mut df) = eval(vi);
        for it in 1..=60 {
            iterations = it;
            if df == 0.0 || !df.is_finite() {
                break;
            }
            let mut step = f / df;
            if step.abs() <= 1e-13 * (1.0 + vi.abs()) {
                // Converged: a residual at round-off level would only defeat the backtracking.
                vi -= step;
                break;
            }
            // Backtrack while the step does not reduce the residual (vortex-ring region, where
            // the residual is not monotonic).
            let mut next = eval(vi - step);
            let mut tries = 0;
            while next.0.abs() > f.abs() && tries < 30 {
                step *= 0.5;
                next = eval(vi - step);
                tries += 1;
            }
            vi -= step;
            (f, df) = next;
        }
        RotorSolution {
            thrust: thrust(vi),
            induced: vi,
            iterations,
        }
    }
}
