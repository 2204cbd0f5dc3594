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
        // Residual of the momentum balance, written without square roots of differences.
        let residual = |vi: f64| {
            let vhat2 = in_plane2 + wr * (wr - 2.0 * vi);
            let t = thrust(vi);
            // vi² + v̂²/2 = √((v̂²/2)² + (T/2ρA)²)  ⇔  vi⁴ + vi² v̂² − (T/2ρA)² = 0 for vi ≥ 0.
            vi * vi * (vi * vi + vhat2) - (t / k) * (t / k)
        };
        // d/dvi of the residual, with T' = −K and (v̂²)' = −2 w_r.
        let slope = |vi: f64| {
            let vhat2 = in_plane2 + wr * (wr - 2.0 * vi);
            2.0 * vi * (vi * vi + vhat2)
                + 2.0 * vi * vi * (vi - wr)
                + 2.0 * self.thrust_gain * thrust(vi) / (k * k)
        };
        let mut vi = guess
            .filter(|g| *g > 0.0)
            .unwrap_or_else(|| (thrust(0.0).abs() / k).sqrt().max(1e-3 * tip));
        let mut iterations = 0;
        for it in 1..=60 {
            iterations = it;
            let f = residual(vi);
            let df = slope(vi);
            if df == 0.0 || !df.is_finite() {
                break;
            }
            let mut step = f / df;
            // Keep vi positive: momentum theory's branch.
            while vi - step <= 0.0 {
                step *= 0.5;
            }
            vi -= step;
            if step.abs() <= 1e-13 * (1.0 + vi.abs()) {
                break;
            }
        }
        RotorSolution {
            thrust: thrust(vi),
            induced: vi,
            iterations,
        }
    }
}
