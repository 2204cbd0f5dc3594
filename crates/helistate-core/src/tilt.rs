//! Tilt from a physical inclinometer in accelerated flight.
//!
//! A pendulum, a fluid level or a MEMS accelerometer does not sense gravity: it senses the
//! specific force `f = Rᵀ(a − g)` (docs/DESIGN.md §3), and a real one through a lag. The seed
//! paper's inclinometers read roll and pitch directly ([`InclinometerModel::Gravity`]); in a
//! banked turn or a climb-out a physical one reads the tilt of `f`, which is the attitude's
//! only when `a = 0`. With [`InclinometerModel::SpecificForce`] the filters predict that
//! reading from the estimated attitude and the vehicle's kinematic acceleration `a`, taken
//! from velocity aiding ([`KinematicAcceleration`]; the velocity-derivative correction of
//! ArduPilot's `AP_AHRS_DCM`), and carry the acceleration's uncertainty in the measurement
//! noise (docs/EQUATIONS.md T1–T4).

use crate::scalar::Real;
use crate::scalar::{atan2, sincos, sqrt};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// What an inclinometer senses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum InclinometerModel {
    /// The seed paper's ideal sensor: the roll and pitch of the attitude itself.
    #[default]
    Gravity,
    /// A physical sensor: the roll and pitch of the specific force (through a first-order
    /// lag), compensated with the kinematic acceleration from velocity aiding.
    SpecificForce,
}

/// A velocity observation older than this [s] gives no acceleration: the inclinometer is
/// then uncompensated (the seed's rule: only readings whose force is near `g` are used).
pub const MAX_ACCELERATION_AGE: f64 = 1.0;

/// Velocity observations closer together than this [s] are not differenced: the later one
/// waits for a longer baseline. On the synthetic manoeuvres (benchmarks/tilt_manoeuvres.py,
/// GPS position at 5 Hz) the cascade's tilt error after alignment was 0.2–0.4° at 0.35 s,
/// 0.3–0.6° at 0.2 s (noise) and 0.2–2° at 0.75 s (lag).
pub const MIN_VELOCITY_BASELINE: f64 = 0.35;

/// The vehicle's kinematic acceleration from a sequence of velocity observations (GPS
/// velocity, or the position filter's velocity after each accepted fix): the backward
/// difference of the last two (eq. T1), its variance from theirs, and its growth with the
/// age of the difference from the change between the last two differences (the jerk).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KinematicAcceleration<T: Real = f64> {
    /// The last velocity observation: time, NED velocity, variance per axis.
    last: Option<(f64, Vector3<T>, T)>,
    /// The last difference: its mid time, the acceleration and its variance per axis.
    estimate: Option<(f64, Vector3<T>, T)>,
    /// The jerk [m/s³] from the last two differences, and its variance per axis.
    jerk: Option<(Vector3<T>, T)>,
    /// The baseline of the last difference [s].
    baseline: f64,
}

impl<T: Real> KinematicAcceleration<T> {
    /// Takes a velocity observation `v` [m/s] at `t` [s] with variance `variance` per axis.
    pub fn observe(&mut self, t: f64, v: &Vector3<T>, variance: T) {
        let Some((t0, v0, var0)) = self.last else {
            self.last = Some((t, *v, variance));
            return;
        };
        let dt = t - t0;
        // Not `dt < MIN`: a NaN interval is not differenced either.
        if dt.is_nan() || dt < MIN_VELOCITY_BASELINE {
            return;
        }
        let dtt = T::of(dt);
        let a = (v - v0) / dtt;
        let var = (variance + var0) / (dtt * dtt);
        let t_mid = 0.5 * (t + t0);
        if let Some((tp, ap, varp)) = self.estimate {
            let span = T::of(t_mid - tp);
            if span > T::zero() {
                self.jerk = Some(((a - ap) / span, (var + varp) / (span * span)));
            }
        }
        self.estimate = Some((t_mid, a, var));
        self.last = Some((t, *v, variance));
        self.baseline = dt;
    }

    /// The acceleration [m/s²] at `t` and its variance per axis (eq. T2), if the last
    /// difference is at most [`MAX_ACCELERATION_AGE`] old: the last difference carried from
    /// its mid time to `t` with the jerk of the last two (a turn's acceleration rotates at
    /// the turn rate: held, it would lag by the age), the jerk's variance carried with it.
    pub fn at(&self, t: f64) -> Option<(Vector3<T>, T)> {
        let (tm, a, var) = self.estimate?;
        let age = t - tm;
        if age.is_nan() || age.abs() > MAX_ACCELERATION_AGE {
            return None;
        }
        let age = T::of(age);
        Some(match self.jerk {
            Some((j, var_j)) => (a + j * age, var + var_j * age * age),
            None => (a, var),
        })
    }

    /// How long ago [s] the acceleration [`Self::at`] gives for `t` was held from, without a
    /// jerk to carry it (0 with one, or without an estimate).
    pub fn held_for(&self, t: f64) -> f64 {
        match self.jerk {
            None => self.age(t),
            Some(_) => 0.0,
        }
    }

    /// How far [s] the acceleration [`Self::at`] gives for `t` is carried from its
    /// difference's mid time (0 without an estimate).
    pub fn age(&self, t: f64) -> f64 {
        self.estimate.map_or(0.0, |(tm, _, _)| (t - tm).max(0.0))
    }

    /// The baseline of the last difference [s] (0 before the first).
    pub fn baseline(&self) -> f64 {
        self.baseline
    }

    /// Forgets everything (after an IMU gap or a position reset).
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// What a specific-force inclinometer at the estimated attitude would read: the predicted
/// body specific force `ŵ` (lagged as the sensor lags), the variance per axis of its
/// kinematic-acceleration part [m²/s⁴], and that acceleration (NED) when velocity aiding
/// gave one (`None`: uncompensated, `a = 0` assumed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltPrediction<T: Real = f64> {
    /// Predicted body specific force [m/s²].
    pub force: Vector3<T>,
    /// Variance per axis of its acceleration part [m²/s⁴].
    pub variance: T,
    /// The kinematic acceleration removed (NED) [m/s²], if any.
    pub acceleration: Option<Vector3<T>>,
}

/// `[roll, pitch]` of the specific force `f` (body): the tilt a level sensor reads,
/// `φ = atan2(−f_y, −f_z)`, `θ = atan2(f_x, √(f_y² + f_z²))` (eq. T3).
pub fn tilt_of<T: Real>(f: &Vector3<T>) -> [T; 2] {
    [atan2(-f.y, -f.z), atan2(f.x, sqrt(f.y * f.y + f.z * f.z))]
}

/// The Jacobian of [`tilt_of`] with respect to `f` (rows roll, pitch). Its two rows are
/// orthogonal, so an isotropic error of `f` gives uncorrelated roll and pitch errors.
pub fn tilt_jacobian<T: Real>(f: &Vector3<T>) -> SMatrix<T, 2, 3> {
    let rho2 = f.y * f.y + f.z * f.z;
    let rho = sqrt(rho2);
    let n2 = rho2 + f.x * f.x;
    let z = T::zero();
    if rho2 <= T::zero() || n2 <= T::zero() {
        return SMatrix::zeros();
    }
    SMatrix::<T, 2, 3>::new(
        z,
        f.z / rho2,
        -f.y / rho2,
        rho / n2,
        -f.x * f.y / (rho * n2),
        -f.x * f.z / (rho * n2),
    )
}

/// The predicted reading `ẑ = tilt(ŵ)` of a sensor whose specific force is `ŵ` under the
/// estimated attitude, and its Jacobian with respect to the local attitude error
/// (`w = (I − [δθ×]) ŵ`, so `H = J(ŵ) [ŵ×]`, eq. T4).
pub fn predicted_tilt<T: Real>(w: &Vector3<T>) -> ([T; 2], SMatrix<T, 2, 3>) {
    let j = tilt_jacobian(w);
    (tilt_of(w), j * crate::rotation::skew(w))
}

/// The variance [rad²] of each predicted angle from an isotropic variance `variance`
/// [m²/s⁴] per axis of `ŵ`: the diagonal of `J σ² Jᵀ` (its off-diagonal is zero).
pub fn tilt_variance<T: Real>(w: &Vector3<T>, variance: T) -> [T; 2] {
    let j = tilt_jacobian(w);
    let row = |i: usize| (0..3).fold(T::zero(), |s, k| s + j[(i, k)] * j[(i, k)]);
    [row(0) * variance, row(1) * variance]
}

/// The specific force in body axes a vehicle at attitude `r` (body → NED) with kinematic
/// acceleration `a` (NED) senses: `Rᵀ(a − g)`.
pub fn specific_force<T: Real>(r: &Matrix3<T>, a: &Vector3<T>) -> Vector3<T> {
    r.transpose() * (a - crate::paper::gravity_ned::<T>())
}

/// The gravity tilt equivalent to a specific-force reading `[roll, pitch]`: the reading's
/// direction scaled to `|a − g|`, less the kinematic acceleration in body axes `Rᵀa`, as
/// roll and pitch (the compensated inclinometer; used to reset to a compensated reading).
pub fn compensated_tilt<T: Real>(reading: [T; 2], r: &Matrix3<T>, a: &Vector3<T>) -> [T; 2] {
    let (sr, cr) = sincos(reading[0]);
    let (sp, cp) = sincos(reading[1]);
    let magnitude = (a - crate::paper::gravity_ned::<T>()).norm();
    // The unit specific force of roll φ, pitch θ: −[−sin θ, sin φ cos θ, cos φ cos θ].
    let direction = Vector3::new(sp, -sr * cp, -cr * cp);
    tilt_of(&(direction * magnitude - r.transpose() * a))
}

/// Where a velocity observation came from, worst first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum VelocitySource {
    /// Differences of raw GPS fixes (until the position filter gives velocities).
    Fixes,
    /// The position filter's velocity after an accepted fix.
    Filter,
    /// GPS velocity samples (independent of the attitude).
    GpsVelocity,
}

/// Raw fixes closer together than this [s] are not differenced into a velocity: at the
/// seed's 7 cm and 5 Hz, two fixes 0.2 s apart give a velocity of σ 0.5 m/s.
pub const FIX_BASELINE: f64 = 0.4;

/// The roll and pitch that a specific-force reading `[roll, pitch]` means at heading `yaw`
/// with kinematic acceleration `a` (NED): the fixed point of [`compensated_tilt`], started
/// from the reading itself (five iterations: from level to a 45° bank the error falls
/// 45° → 10° → 0.7° → …, since the acceleration's body components change slowly with tilt).
pub fn aligned_tilt<T: Real>(reading: [T; 2], yaw: T, a: &Vector3<T>) -> [T; 2] {
    let mut tilt = reading;
    for _ in 0..5 {
        let r = crate::rotation::from_euler(tilt[0], tilt[1], yaw)
            .to_rotation_matrix()
            .into_inner();
        tilt = compensated_tilt(reading, &r, a);
    }
    tilt
}

/// Time constant [s] of the low-passed accelerometer whose norm the uncompensated rule
/// judges (the window of a pseudo-inclinometer, docs/DESIGN.md §5).
pub const FORCE_GATE_TIME: f64 = 0.1;

/// What the navigator keeps to predict a specific-force inclinometer's readings: the
/// kinematic acceleration from velocity aiding, the sensor's lag applied to the predicted
/// force, and the low-passed accelerometer for the uncompensated rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltCompensation<T: Real = f64> {
    lag: f64,
    accel_gate: f64,
    acceleration: KinematicAcceleration<T>,
    /// The best source of velocity seen so far; observations of a worse one are ignored.
    source: Option<VelocitySource>,
    /// The last raw fix, while fixes are the source: time, NED position, variance per axis.
    last_fix: Option<(f64, Vector3<T>, T)>,
    /// The lagged predicted force and the time of its last step.
    lagged: Option<(f64, Vector3<T>)>,
    /// The low-passed accelerometer and the time of its last sample.
    force: Option<(f64, Vector3<T>)>,
    /// The magnitude of the last gyro sample [rad/s].
    rate: f64,
    last_reading: Option<f64>,
}

/// One first-order lag step of `state` towards `input` over `dt` with time constant `tau`
/// (backward Euler, `α = Δt/(τ + Δt)`: the simulated sensor's discretisation too).
pub fn lag_step<T: Real>(state: &mut Vector3<T>, input: &Vector3<T>, dt: f64, tau: f64) {
    if dt > 0.0 {
        let alpha = T::of(dt / (tau + dt));
        *state += (input - *state) * alpha;
    }
}

impl<T: Real> TiltCompensation<T> {
    /// For a sensor of first-order lag `lag` [s]; `accel_gate` [m/s²] is the uncompensated
    /// rule's tolerance on the accelerometer's norm.
    pub fn new(lag: f64, accel_gate: f64) -> Self {
        Self {
            lag,
            accel_gate,
            acceleration: KinematicAcceleration::default(),
            source: None,
            last_fix: None,
            lagged: None,
            force: None,
            rate: 0.0,
            last_reading: None,
        }
    }

    /// A velocity observation from `source`. A better source than the current one replaces it
    /// (what came from the worse is forgotten); a worse one is ignored.
    pub fn velocity(&mut self, t: f64, v: &Vector3<T>, variance: T, source: VelocitySource) {
        match self.source {
            Some(current) if source < current => return,
            Some(current) if source == current => {}
            _ => {
                self.source = Some(source);
                self.acceleration.clear();
            }
        }
        self.acceleration.observe(t, v, variance);
    }

    /// A GPS fix `p` (NED) at `t` with variance `variance` per axis. Until the position filter
    /// gives velocities, fixes at least [`FIX_BASELINE`] apart give velocities by their
    /// difference, so that a vehicle already manoeuvring can be aligned with a compensated
    /// tilt.
    pub fn fix(&mut self, t: f64, p: &Vector3<T>, variance: T) {
        if self.source.is_some_and(|s| s > VelocitySource::Fixes) {
            return;
        }
        match self.last_fix {
            Some((t0, p0, var0)) if t - t0 >= FIX_BASELINE => {
                let dt = T::of(t - t0);
                let v = (p - p0) / dt;
                self.velocity(
                    0.5 * (t + t0),
                    &v,
                    (variance + var0) / (dt * dt),
                    VelocitySource::Fixes,
                );
                self.last_fix = Some((t, *p, variance));
            }
            Some(_) => {}
            None => self.last_fix = Some((t, *p, variance)),
        }
    }

    /// Whether velocity aiding gives an acceleration at `t`.
    pub fn is_aided(&self, t: f64) -> bool {
        self.acceleration.at(t).is_some()
    }

    /// A gyro sample released at `t` with the attitude `q` (body → NED) after it: one lag step
    /// of the predicted force (nothing without a lag).
    pub fn gyro(&mut self, t: f64, q: &crate::rotation::Quat<T>) {
        if self.lag <= 0.0 {
            return;
        }
        let r = q.to_rotation_matrix().into_inner();
        let a = self
            .acceleration
            .at(t)
            .map_or_else(Vector3::zeros, |(a, _)| a);
        let w = specific_force(&r, &a);
        match self.lagged.as_mut() {
            Some((tl, state)) => {
                lag_step(state, &w, t - *tl, self.lag);
                *tl = t;
            }
            None => self.lagged = Some((t, w)),
        }
    }

    /// A gyro sample `w` [rad/s] released, before the attitude exists too: its rate bounds how
    /// fast a held acceleration turns away ([`Self::alignment`]).
    pub fn rate(&mut self, w: &Vector3<T>) {
        self.rate = w.norm().to_f64();
    }

    /// An accelerometer sample `f` released at `t`.
    pub fn accel(&mut self, t: f64, f: &Vector3<T>) {
        match self.force.as_mut() {
            Some((tl, state)) => {
                lag_step(state, f, t - *tl, FORCE_GATE_TIME);
                *tl = t;
            }
            None => self.force = Some((t, *f)),
        }
    }

    /// After an IMU gap: the lag and the low-pass start again.
    pub fn restart(&mut self) {
        self.lagged = None;
        self.force = None;
    }

    /// The variance [rad²] of an uncompensated reading taken as the attitude, for an
    /// alignment: the angle a horizontal acceleration puts between the specific force and
    /// the vertical at the low-passed accelerometer's norm, `acos(g/|f|)` (45° in a 45° turn),
    /// and at least the rule's own, `accel_gate/g`; squared (eq. T6).
    pub fn alignment_variance(&self) -> f64 {
        let g = crate::paper::STANDARD_GRAVITY;
        let bound = self.force.map_or(0.0, |(_, f)| {
            let n = f.norm().to_f64();
            if n > g { libm::acos(g / n) } else { 0.0 }
        });
        let sigma = bound.max(self.accel_gate / g);
        sigma * sigma
    }

    /// How the next reading aligns a filter that waits for its first tilt: with the
    /// kinematic acceleration to compensate it by and its tilt variance
    /// (`σ_a² / ‖a − g‖²`), or uncompensated with [`Self::alignment_variance`] if the
    /// accelerometer's norm is within the rule's gate of g; `None`: not yet (a vehicle that
    /// is manoeuvring waits for velocity aiding).
    pub fn alignment(&self, t: f64) -> Option<(Option<Vector3<T>>, f64)> {
        if let Some((a, var)) = self.acceleration.at(t) {
            let n = (a - crate::paper::gravity_ned::<T>()).norm().to_f64();
            // A difference held, with no jerk yet to carry it, turns with the vehicle: in a
            // 45° turn its 9.8 m/s² swing through 28° a second (per axis, a third of it).
            let turned = a.norm().to_f64() * self.rate * self.acceleration.held_for(t);
            let var = var.to_f64() + turned * turned / 3.0;
            return Some((Some(a), var / (n * n).max(1e-6)));
        }
        let g = crate::paper::STANDARD_GRAVITY;
        let near_g = self
            .force
            .is_none_or(|(_, f)| (f.norm().to_f64() - g).abs() <= self.accel_gate);
        near_g.then(|| (None, self.alignment_variance()))
    }

    /// The prediction of a reading at `t` for the attitude `r`, or `None` when the reading
    /// is uncompensated and the accelerometer's norm is further than the gate from g (the
    /// seed's rule: such a reading is not used); `aligning` (the filter waits for its first
    /// tilt) lets an uncompensated reading through whatever the norm, to be taken with
    /// [`Self::alignment_variance`].
    ///
    /// Velocity differences at a baseline longer than the readings' interval are used by
    /// several readings: their variance is multiplied by that ratio, so that the readings
    /// sharing one difference take no more from it than one would.
    pub fn predict(&mut self, t: f64, r: &Matrix3<T>, aligning: bool) -> Option<TiltPrediction<T>> {
        let interval = self.last_reading.map(|tl| t - tl);
        self.last_reading = Some(t);
        let (a, variance) = match self.acceleration.at(t) {
            Some((a, var)) => {
                let shared = match interval {
                    Some(i) if i > 0.0 => (self.acceleration.baseline() / i).max(1.0),
                    _ => 1.0,
                };
                // What the jerk's straight line misses of an acceleration turning with the
                // vehicle at the gyro's rate ω: `½ |a| ω² age²` (held: `|a| ω age`), a third
                // per axis (eq. T2b).
                let age = self.acceleration.age(t);
                let held = self.acceleration.held_for(t);
                let n = a.norm().to_f64();
                let turned = if held > 0.0 {
                    n * self.rate * held
                } else {
                    0.5 * n * self.rate * self.rate * age * age
                };
                (
                    Some(a),
                    (var + T::of(turned * turned / 3.0)) * T::of(shared),
                )
            }
            None => {
                let norm = self.force.map(|(_, f)| f.norm().to_f64());
                let g = crate::paper::STANDARD_GRAVITY;
                if !aligning && norm.is_some_and(|n| n.is_nan() || (n - g).abs() > self.accel_gate)
                {
                    return None;
                }
                // The rule assumes an acceleration within its gate: that much is noise.
                (None, T::of(self.accel_gate * self.accel_gate))
            }
        };
        let now = specific_force(r, &a.unwrap_or_else(Vector3::zeros));
        let force = match self.lagged {
            Some((_, w)) if self.lag > 0.0 => w,
            _ => now,
        };
        Some(TiltPrediction {
            force,
            variance,
            acceleration: a,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::{from_euler, to_euler};

    #[test]
    fn at_rest_the_prediction_is_the_attitude_and_its_jacobian_the_euler_rows() {
        let q = from_euler(0.3_f64, -0.2, 1.0);
        let r = q.to_rotation_matrix().into_inner();
        let (z, h) = predicted_tilt(&specific_force(&r, &Vector3::zeros()));
        let e = to_euler(&q);
        assert!((z[0] - e[0]).abs() < 1e-12 && (z[1] - e[1]).abs() < 1e-12);
        let (_, _, w) = crate::rotation::euler_with_jacobian(&q);
        for i in 0..2 {
            for j in 0..3 {
                assert!((h[(i, j)] - w[(i, j)]).abs() < 1e-12, "{h} vs {w}");
            }
        }
    }

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let q = from_euler(0.7_f64, 0.4, -2.0);
        let r = q.to_rotation_matrix().into_inner();
        let a = Vector3::new(3.0, -6.0, 1.5);
        let w = specific_force(&r, &a);
        let (z, h) = predicted_tilt(&w);
        for k in 0..3 {
            let mut d = Vector3::<f64>::zeros();
            d[k] = 1e-7;
            let rt = (q * crate::rotation::exp_local(&d))
                .to_rotation_matrix()
                .into_inner();
            let zt = tilt_of(&specific_force(&rt, &a));
            for i in 0..2 {
                let fd = (zt[i] - z[i]) / 1e-7;
                assert!(
                    (fd - h[(i, k)]).abs() < 1e-5,
                    "({i},{k}) {fd} vs {}",
                    h[(i, k)]
                );
            }
        }
    }

    #[test]
    fn a_coordinated_turn_reads_level_and_compensates_to_its_bank() {
        // Bank 45°, level turn: a = g tan φ towards the turn's centre (east at yaw 0).
        let phi = 45f64.to_radians();
        let q = from_euler::<f64>(phi, 0.0, 0.0);
        let r = q.to_rotation_matrix().into_inner();
        let a = Vector3::new(0.0, crate::paper::STANDARD_GRAVITY * phi.tan(), 0.0);
        let reading = tilt_of(&specific_force(&r, &a));
        assert!(reading[0].abs() < 1e-12 && reading[1].abs() < 1e-12);
        let c = compensated_tilt(reading, &r, &a);
        assert!((c[0] - phi).abs() < 1e-12 && c[1].abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn a_held_acceleration_turning_with_the_vehicle_widens_the_alignment() {
        let mut c = TiltCompensation::<f64>::new(0.0, 0.5);
        c.velocity(0.0, &Vector3::zeros(), 0.0, VelocitySource::Fixes);
        c.velocity(
            0.4,
            &Vector3::new(0.0, 4.0, 0.0),
            0.0,
            VelocitySource::Fixes,
        );
        // a = 10 m/s² east at 0.2 s, no jerk yet: at 0.7 s it has been held 0.5 s.
        let still = c.alignment(0.7).unwrap();
        assert!(still.1.abs() < 1e-12, "{still:?}");
        c.rate(&Vector3::new(0.0, 0.0, 0.4));
        let (a, var) = c.alignment(0.7).unwrap();
        let turned = 10.0 * 0.4 * 0.5;
        let n2 = 10.0f64.powi(2) + crate::paper::STANDARD_GRAVITY.powi(2);
        assert!((a.unwrap().y - 10.0).abs() < 1e-12);
        assert!((var - turned * turned / 3.0 / n2).abs() < 1e-12, "{var}");
    }

    #[test]
    fn the_acceleration_is_the_velocity_difference_and_ages() {
        let mut k = KinematicAcceleration::<f64>::default();
        assert!(k.at(0.0).is_none());
        k.observe(0.0, &Vector3::new(0.0, 0.0, 0.0), 0.01);
        k.observe(0.1, &Vector3::new(9.0, 0.0, 0.0), 0.01);
        assert!(
            k.at(0.0).is_none(),
            "a baseline under the minimum is not differenced"
        );
        k.observe(0.4, &Vector3::new(0.8, 0.0, 0.0), 0.01);
        let (a, var) = k.at(0.2).unwrap();
        assert!((a.x - 2.0).abs() < 1e-12 && (var - 0.02 / 0.16).abs() < 1e-12);
        k.observe(0.8, &Vector3::new(2.4, 0.0, 0.0), 0.01);
        let (a, var0) = k.at(0.6).unwrap();
        assert!((a.x - 4.0).abs() < 1e-12);
        // Jerk 5 m/s³: carried 0.4 s on, with the jerk's variance 0.25 / 0.4² per s².
        let (a, var1) = k.at(1.0).unwrap();
        assert!((a.x - 6.0).abs() < 1e-9, "{a}");
        assert!((var1 - var0 - 0.25 / 0.16 * 0.16).abs() < 1e-9);
        assert!(k.at(0.6 + MAX_ACCELERATION_AGE + 0.01).is_none());
    }
}
