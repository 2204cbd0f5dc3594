//! The position/velocity (accelerometer) error-state Kalman filter: nominal position and
//! velocity integrated from specific force rotated with the *estimated* attitude, corrected by
//! GPS position (and optionally velocity) at its own rate.
//!
//! `N = 6` states `[δr, δu]` (paper eqs. 1–5, per axis), or `N = 9` with either an
//! accelerometer bias or the attitude-coupling process of
//! [`PositionConfig::attitude_coupling_time`].

pub mod config;
pub mod nominal;

pub use config::{PositionConfig, VelocitySource};
pub use nominal::{GRAVITY_NED, Kinematics, NominalPosition, gravity_ned};

use crate::accel::{CouplingFactors, Driving, Layout, propagate_bias_blocks, propagate_kronecker};
use crate::error::{Error, ErrorKind, Result, finite, finite3, time, time_after, within_limit};
use crate::kalman::{self, ResetKind, SensorCounters, UpdateOutcome, UpdateReport, sensor_gate};
use crate::rotation::{Quat, skew};
use crate::scalar::{Real, lit, sqrt};
use crate::vibration::{self, VibrationMonitor};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Which block a direct GPS measurement observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Direct {
    Position,
    Velocity,
}

/// A GPS velocity within this much time of a fix [s] is taken as the fix's velocity.
const MAX_PAIRING: f64 = 0.1;
/// Standard deviation of a velocity not known yet [m/s]: faster than any drone or helicopter
/// flies, so the next GPS velocity or position fix sets it (to within 1/σ² of the estimate
/// from that measurement alone) with the covariance the measurement gives.
pub const UNKNOWN_VELOCITY_SIGMA: f64 = 100.0;

/// A starting state built from aiding: position, velocity, their covariance blocks.
struct Start<T: Real = f64> {
    position: Vector3<T>,
    velocity: Vector3<T>,
    p_vv: Matrix3<T>,
    p_rv: Matrix3<T>,
}

/// Default standard deviation per sample of the acceleration error of a clipped accelerometer axis
/// [m/s²]: its reading only says the specific force was at least the range. 0.5 g, PX4
/// EKF2's `BADACC_BIAS_PNOISE` (4.9 m/s²), the delta-velocity noise it uses for an axis that
/// clips.
pub const CLIPPED_ACCEL_SIGMA: f64 = 0.5 * 9.806_65;

/// Time constant [s] of the per-axis clip rate ([`PositionFilter`]'s adaptive clipped noise).
pub const CLIP_RATE_TIME: f64 = 1.0;
/// How long [s] the one-sided errors of clipped samples are taken to add up before the GPS
/// corrects them. Measured (X-Cell, 80 m/s² of 1/rev on ±8 g, 100 seeds): position ANEES
/// 5.53 with 1 s, 5.98 ± 0.15 with 0.5 s, 6.54 with 0.3 s.
pub const CLIP_PERSISTENCE: f64 = 0.5;

/// Position filter with `N` error states (6 or 9; see the module docs).
#[derive(Debug, Clone)]
pub struct PositionFilter<const N: usize, T: Real = f64> {
    config: PositionConfig,
    /// NIS thresholds of the GPS position and velocity gates.
    gates: [T; 2],
    /// Whether GPS position fixes its height too (not while the barometer is the reference).
    gps_vertical: bool,
    nominal: Option<NominalPosition<T>>,
    p: SMatrix<T, N, N>,
    /// Last accelerometer sample before initialisation: time and NED acceleration.
    pending_accel: Option<(f64, Vector3<T>)>,
    last_gps_t: [f64; 2],
    layout: Layout,
    /// Noise of the latest step, held over extrapolations.
    driving: Driving<T>,
    /// Coupling-block transition factors of the last step length (IMU steps repeat).
    factors: Option<CouplingFactors<T>>,
    /// Accelerometer time not yet applied to the covariance, and the rotation to apply it
    /// with (see [`Self::propagate`]).
    pending_dt: T,
    /// Accelerometer samples in `pending_dt`, and the body axes that clipped in it.
    pending_samples: u32,
    pending_clipped: u8,
    /// Body axes that clipped since the last GPS update: their bias is not learnt from it.
    clipped_since_update: u8,
    /// Per body axis: clipped samples per second (averaged over [`CLIP_RATE_TIME`]) and the
    /// magnitude of the last clipped reading, the sensor's range.
    clip_rate: Vector3<T>,
    clip_level: Vector3<T>,
    /// Vibration jitter of the integrated accelerometer (with `adaptive_accel_noise`), and
    /// the time of its last sample.
    vibration: Option<(vibration::Held<T>, f64)>,
    /// Specific force low-passed at `vibration_cutoff` and the time of its last sample: the
    /// attitude coupling's `[f×]`. A rotor line's instantaneous force times the tilt error
    /// averages out within its period; counting its peaks would inflate the coupling noise
    /// (by (1 + A/g)², 25× with 40 m/s² of 1/rev).
    mean_force: Option<(Vector3<T>, f64)>,
    rotation: Matrix3<T>,
    /// Latest GPS position fix and latest GPS velocity (time, value), whatever their outcome.
    last_fix: Option<(f64, Vector3<T>)>,
    last_velocity: Option<(f64, Vector3<T>)>,
    /// Time of the first GPS rejection of the current unbroken run of rejections.
    gps_rejected_since: Option<f64>,
    /// After an IMU gap or a yaw reset: the next GPS fix resets position and velocity, for
    /// this reason.
    awaiting_reset: Option<ResetKind>,
    last_reset: Option<(ResetKind, f64)>,
    /// Counters of the GPS position updates.
    pub gps_counters: SensorCounters,
    /// Counters of the GPS velocity updates.
    pub gps_velocity_counters: SensorCounters,
    last_report: UpdateReport,
}

impl<const N: usize, T: Real> PositionFilter<N, T> {
    const VALID_N: () = assert!(N == 6 || N == 9, "PositionFilter has 6 or 9 states");

    /// A filter that initialises itself from its first GPS position fix.
    pub fn new(config: PositionConfig) -> Result<Self> {
        let () = Self::VALID_N;
        config.validate()?;
        if config.states() != N {
            return Err(Error::new(
                "estimate_accel_bias",
                ErrorKind::OutOfRange {
                    value: config.states() as f64,
                    allowed: "the filter's state count: 6, +3 with bias, +3 with coupling",
                },
            ));
        }
        Ok(Self {
            gates: [
                T::of(sensor_gate(config.gps_gate, config.gate_probability, 3)),
                T::of(sensor_gate(
                    config.gps_velocity_gate,
                    config.gate_probability,
                    3,
                )),
            ],
            gps_vertical: true,
            config,
            nominal: None,
            p: SMatrix::zeros(),
            pending_accel: None,
            last_gps_t: [f64::NEG_INFINITY; 2],
            layout: config.layout(),
            factors: None,
            pending_dt: T::zero(),
            pending_samples: 0,
            pending_clipped: 0,
            clipped_since_update: 0,
            clip_rate: Vector3::zeros(),
            clip_level: Vector3::zeros(),
            vibration: vibration::held(config.adaptive_accel_noise, || {
                VibrationMonitor::new(config.vibration_cutoff, config.accel_noise_density)
            })
            .map(|m| (m, f64::NAN)),
            mean_force: None,
            rotation: Matrix3::identity(),
            driving: Driving {
                accel_psd: Matrix3::identity()
                    * T::of(config.accel_noise_density * config.accel_noise_density),
                bias_psd: T::of(
                    config.accel_bias_random_walk_density * config.accel_bias_random_walk_density,
                ),
                coupling: None,
            },
            last_fix: None,
            last_velocity: None,
            gps_rejected_since: None,
            awaiting_reset: None,
            last_reset: None,
            gps_counters: SensorCounters::default(),
            gps_velocity_counters: SensorCounters::default(),
            last_report: UpdateReport::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &PositionConfig {
        &self.config
    }

    /// Whether the filter has an estimate yet.
    pub fn is_initialised(&self) -> bool {
        self.nominal.is_some()
    }

    /// Whether the state and covariance are finite with non-negative variances (true before
    /// initialisation); the covariance only when it has just changed, as the attitude
    /// filter's [`crate::AttitudeFilter::is_healthy`].
    pub fn is_healthy(&self) -> bool {
        let state_ok = self.nominal.as_ref().is_none_or(|n| {
            (n.position + n.velocity + n.accel_bias + n.accel_correction)
                .sum()
                .is_finite()
        });
        state_ok && (self.pending_dt != T::zero() || crate::kalman::is_healthy_covariance(&self.p))
    }

    /// The nominal state (estimate), once initialised.
    pub fn nominal(&self) -> Option<&NominalPosition<T>> {
        self.nominal.as_ref()
    }

    /// The attitude estimate the last accelerometer sample was rotated with has been
    /// corrected by `dr` (NED frame): see [`NominalPosition::rotate_held_acceleration`].
    pub fn attitude_corrected(&mut self, dr: &Quat<T>) {
        if let Some(n) = self.nominal.as_mut() {
            n.rotate_held_acceleration(dr);
        }
    }

    /// Covariance of the error state `[δr, δu(, δb_a)]`.
    pub fn covariance(&self) -> &SMatrix<T, N, N> {
        &self.p
    }

    /// The measured vibration jitter of velocity and position [(m/s)², m²], NED, that the
    /// state does not model (zero without `adaptive_accel_noise`; see
    /// [`crate::vibration`]).
    pub fn vibration_jitter(&self) -> (Matrix3<T>, Matrix3<T>) {
        match &self.vibration {
            Some((m, _)) => m.jitter_ned(&self.rotation),
            None => (Matrix3::zeros(), Matrix3::zeros()),
        }
    }

    /// The covariance of the estimate's error: [`Self::covariance`] with the vibration jitter
    /// added to the position and velocity blocks.
    pub fn output_covariance(&self) -> SMatrix<T, N, N> {
        let mut p = self.p;
        if self.vibration.is_some() {
            let (v, r) = self.vibration_jitter();
            let mut rr = p.fixed_view_mut::<3, 3>(0, 0);
            rr += r;
            let mut vv = p.fixed_view_mut::<3, 3>(3, 3);
            vv += v;
        }
        p
    }

    /// Report of the most recent update.
    pub fn last_report(&self) -> &UpdateReport {
        &self.last_report
    }

    /// The most recent reset: why, and the time of the measurement that made it.
    pub fn last_reset(&self) -> Option<(ResetKind, f64)> {
        self.last_reset
    }

    /// Time of the first GPS rejection of the current unbroken run of rejections (`None` while
    /// fixes are accepted): how long the position has gone uncorrected.
    pub fn gps_rejected_since(&self) -> Option<f64> {
        self.gps_rejected_since
    }

    /// Whether the filter waits for GPS to reset (after an IMU gap or a yaw reset).
    pub fn is_awaiting_reset(&self) -> bool {
        self.awaiting_reset.is_some()
    }

    /// Has the next GPS fix reset position and velocity, reported as `kind` (a running
    /// filter only; one waiting already keeps its first reason).
    pub fn request_reset(&mut self, kind: ResetKind) {
        if self.nominal.is_some() && self.awaiting_reset.is_none() {
            self.awaiting_reset = Some(kind);
        }
    }

    /// Restarts after an IMU gap ending with the accelerometer sample `accel` at `t`: the
    /// state is not integrated across the gap (no acceleration is assumed for it). The
    /// velocity variance grows by (1 g × gap)² and the position variance by what that
    /// velocity and the old one cover in the gap, until the next GPS resets both
    /// ([`ResetKind::ImuGap`]).
    pub fn restart_after_gap(&mut self, t: f64, accel: &[T; 3], q: &Quat<T>) -> Result<()> {
        finite("accel.t", t)?;
        finite3("accel", accel)?;
        let Some(nominal) = self.nominal.as_mut() else {
            let p_theta = Matrix3::zeros();
            return self.propagate(t, accel, q, &p_theta);
        };
        let gap = T::of((t - nominal.t).max(0.0));
        nominal.skip_to(t, &Vector3::from(*accel), q);
        self.pending_dt = T::zero();
        let g = lit::<T>(crate::paper::STANDARD_GRAVITY);
        for i in 0..3 {
            let sv = sqrt(self.p[(i + 3, i + 3)]);
            let sr = sqrt(self.p[(i, i)]) + sv * gap + lit::<T>(0.5) * g * gap * gap;
            for j in 0..N {
                // Both indices written out (not a loop over [i, i + 3]): `i + 3 < 6 <= N` is
                // then plain to the compiler at every optimisation level, and no bounds check
                // (no panic) is left.
                self.p[(i, j)] = T::zero();
                self.p[(j, i)] = T::zero();
                self.p[(i + 3, j)] = T::zero();
                self.p[(j, i + 3)] = T::zero();
            }
            self.p[(i, i)] = sr * sr;
            self.p[(i + 3, i + 3)] = sv * sv + (g * gap) * (g * gap);
        }
        self.awaiting_reset = Some(ResetKind::ImuGap);
        Ok(())
    }

    /// Propagates with a body specific-force sample `accel` [m/s²] at `t`, rotated into NED
    /// with the attitude estimate `q` of the same instant, whose local attitude-error
    /// covariance is `attitude_covariance` (see [`PositionConfig::attitude_coupling_time`]).
    pub fn propagate(
        &mut self,
        t: f64,
        accel: &[T; 3],
        q: &Quat<T>,
        attitude_covariance: &Matrix3<T>,
    ) -> Result<()> {
        self.propagate_clipped(t, accel, 0, q, attitude_covariance)
    }

    /// [`Self::propagate`] with the axes that clipped (bits 0–2: body x, y, z): the
    /// acceleration noise of those axes is inflated to
    /// [`PositionConfig::clipped_accel_sigma`] per sample over the covariance step they fall
    /// in (PX4 EKF2 does the same with a clipped axis).
    pub fn propagate_clipped(
        &mut self,
        t: f64,
        accel: &[T; 3],
        clipped: u8,
        q: &Quat<T>,
        attitude_covariance: &Matrix3<T>,
    ) -> Result<()> {
        time("accel.t", t)?;
        within_limit(
            "accel",
            accel,
            T::of(self.config.max_specific_force),
            "max_specific_force",
        )?;
        let force = self.low_passed_force(t, accel);
        let Some(nominal) = self.nominal.as_mut() else {
            if let Some((t_prev, _)) = self.pending_accel {
                time_after("accel.t", t, t_prev)?;
            }
            self.pending_accel = Some((t, q * Vector3::from(*accel) + gravity_ned::<T>()));
            let r = *q.to_rotation_matrix().matrix();
            let rest = NominalPosition::new(t, Vector3::zeros(), Vector3::zeros(), None);
            self.driving.coupling = coupling(&self.config, &r, &force, &rest, attitude_covariance);
            return Ok(());
        };
        let dt = nominal.integrate_accel(t, accel, q)?;
        if let Some((monitor, t_last)) = self.vibration.as_mut() {
            let step = T::of(t - *t_last);
            monitor.update(&Vector3::from(*accel), step);
            *t_last = t;
            if step > T::zero() {
                let w = (step / lit(CLIP_RATE_TIME)).min(T::one());
                for (k, &a) in accel.iter().enumerate() {
                    let hit = clipped & (1 << k) != 0;
                    if hit {
                        self.clip_level[k] = a.abs();
                    }
                    let rate = if hit { T::one() / step } else { T::zero() };
                    let old = self.clip_rate[k];
                    self.clip_rate[k] = old + (rate - old) * w;
                }
            }
        }
        self.pending_dt += dt;
        self.pending_samples += 1;
        self.pending_clipped |= clipped & 0b111;
        self.clipped_since_update |= clipped & 0b111;
        // As the attitude filter: the covariance steps over intervals of at least ¾ of
        // `covariance_period`, with the rotation and coupling noise of the latest sample.
        if self.pending_dt >= T::of(0.75 * self.config.covariance_period) {
            let r = *q.to_rotation_matrix().matrix();
            self.driving.coupling =
                coupling(&self.config, &r, &force, nominal, attitude_covariance);
            self.rotation = r;
            self.flush_covariance();
        }
        Ok(())
    }

    /// The specific force low-passed (first order) at `vibration_cutoff`, with the sample
    /// `accel` at `t` (the sample itself when there is no coupling, which alone uses it).
    fn low_passed_force(&mut self, t: f64, accel: &[T; 3]) -> Vector3<T> {
        let f = Vector3::from(*accel);
        if self.config.attitude_coupling_time <= 0.0 {
            return f;
        }
        let tau = 1.0 / (2.0 * core::f64::consts::PI * self.config.vibration_cutoff);
        let (mean, t_last) = self.mean_force.get_or_insert((f, t));
        let a = T::of(((t - *t_last) / tau).clamp(0.0, 1.0));
        *mean += (f - *mean) * a;
        *t_last = t;
        *mean
    }

    /// Applies the accelerometer intervals accumulated since the last covariance step
    /// (paper eq. 5 over their total length).
    pub fn flush_covariance(&mut self) {
        let dt = self.pending_dt;
        self.pending_dt = T::zero();
        let (clipped, samples) = (self.pending_clipped, self.pending_samples.max(1));
        self.pending_clipped = 0;
        self.pending_samples = 0;
        let l = &self.layout;
        let sigma = T::of(self.config.clipped_accel_sigma);
        if clipped == 0 || sigma == T::zero() {
            let d = &self.driving;
            propagate_covariance(l, d, &mut self.factors, &mut self.p, &self.rotation, dt);
            return;
        }
        // A clipped axis: white acceleration noise of σ per sample (density σ²·Δt_sample) on
        // that body axis, rotated into NED beside the configured noise.
        let sample_dt = dt / T::of(f64::from(samples));
        let sigmas = self.clipped_sigmas(sigma);
        let extra = Matrix3::from_diagonal(&Vector3::from_fn(|k, _| {
            if clipped & (1 << k) != 0 {
                sigmas[k] * sigmas[k] * sample_dt
            } else {
                T::zero()
            }
        }));
        let mut d = self.driving;
        d.accel_psd += self.rotation * extra * self.rotation.transpose();
        propagate_covariance(l, &d, &mut self.factors, &mut self.p, &self.rotation, dt);
    }

    /// Acceleration noise per sample of each clipped body axis: `clipped_accel_sigma`, or with
    /// the vibration monitor more where the vibration overshoots the range by more. A clipped
    /// reading is short of the force by up to the overshoot `A + |f̄| − range` (amplitude,
    /// mean force, the clipped reading's magnitude), always on the same side, so the errors
    /// of successive clipped samples add up like a bias rather than averaging out; as white
    /// noise over the `n` clipped samples of [`CLIP_PERSISTENCE`] it needs `overshoot·√n`.
    /// Measured on the X-Cell with 80 m/s² of 1/rev on a ±8 g accelerometer (16 % of samples
    /// clipped): the fixed 0.5 g lets the GPS gate reject fixes until the aircraft is lost on
    /// 37 of 100 seeds; this rule flies all of them, ANEES 5.98 ± 0.15.
    fn clipped_sigmas(&self, sigma: T) -> Vector3<T> {
        let Some((monitor, _)) = &self.vibration else {
            return Vector3::repeat(sigma);
        };
        // The monitor sees the clipped readings, so its amplitude falls short of the force's
        // by the clipped peaks: the overshoot is a lower bound, which the measured 0.5 s
        // persistence was fitted with.
        let (mean, amplitude) = monitor.force();
        Vector3::from_fn(|k, _| {
            let overshoot = amplitude[k] + mean[k].abs() - self.clip_level[k];
            let persisting = sqrt((self.clip_rate[k] * lit(CLIP_PERSISTENCE)).max(T::one()));
            sigma.max(overshoot * persisting)
        })
    }

    /// Moves the state and covariance ahead to `t` holding the last acceleration, as an update
    /// at `t` would; `q` is the current attitude estimate. No effect if `t` is not ahead.
    pub fn advance_to(&mut self, t: f64, q: &Quat<T>) {
        if let Some(nominal) = self.nominal.as_mut() {
            self.pending_dt += nominal.extrapolate_to(t);
            self.rotation = *q.to_rotation_matrix().matrix();
            self.flush_covariance();
        }
    }

    /// GPS position update, NED [m] at `t` (3 dof); the first one initialises the filter.
    /// `q` is the current attitude estimate, used if the state must be extrapolated to `t`.
    pub fn update_gps(&mut self, t: f64, ned: &[T; 3], q: &Quat<T>) -> Result<UpdateReport> {
        self.update_direct(Direct::Position, t, ned, q)
    }

    /// GPS velocity update, NED [m/s] at `t` (3 dof); ignored before initialisation.
    pub fn update_gps_velocity(
        &mut self,
        t: f64,
        velocity: &[T; 3],
        q: &Quat<T>,
    ) -> Result<UpdateReport> {
        self.update_direct(Direct::Velocity, t, velocity, q)
    }

    /// Moves the down position by `d` [m], its covariance unchanged (the barometer's bias
    /// refined: the height it holds moves with it, crate::baro B4b).
    pub fn shift_down(&mut self, d: T) {
        if let Some(n) = self.nominal.as_mut() {
            n.position.z += d;
        }
    }

    /// Adds `variance` [m²] to the down position's (the barometer's bias, when it stops being
    /// the height reference: its error stays in the height).
    pub fn inflate_down(&mut self, variance: T) {
        self.flush_covariance();
        self.p[(2, 2)] += variance;
    }

    /// Whether GPS position fixes the height as well as north and east (the default); off
    /// while the barometer is the height reference (`crate::baro`).
    pub fn set_gps_vertical(&mut self, on: bool) {
        self.gps_vertical = on;
    }

    /// The down position and its variance at `t` (the state carried there with the attitude
    /// `q`): the prior of a barometer update; `None` before the first fix or while a reset
    /// waits for the next.
    pub fn height_prior(&mut self, t: f64, q: &Quat<T>) -> Option<crate::baro::HeightPrior<T>> {
        self.advance_to(t, q);
        let n = self
            .nominal
            .as_ref()
            .filter(|_| self.awaiting_reset.is_none())?;
        Some(crate::baro::HeightPrior {
            down: n.position.z,
            variance: self.p[(2, 2)],
        })
    }

    /// A scalar measurement of the down position (the barometer's, docs/EQUATIONS.md B3):
    /// innovation `y` [m], noise `r` [m²] (the vibration jitter of the height is added, as to
    /// GPS), NIS threshold `gate`; after [`Self::height_prior`] at the same time.
    pub fn update_down(&mut self, y: T, r: T, gate: T) -> UpdateReport {
        let (_, jitter_r) = self.vibration_jitter();
        let r = SVector::<T, 1>::new(r + jitter_r[(2, 2)]);
        self.update_block(2, &SVector::<T, 1>::new(y), &r, gate)
    }

    /// A direct measurement of the position or velocity block: `H = [0 … I … 0]`.
    fn update_direct(
        &mut self,
        kind: Direct,
        t: f64,
        value: &[T; 3],
        q: &Quat<T>,
    ) -> Result<UpdateReport> {
        let (time_field, field, slot, offset) = match kind {
            Direct::Position => ("gps.t", "gps", 0, 0),
            Direct::Velocity => ("gps_velocity.t", "gps_velocity", 1, 3),
        };
        time_after(time_field, t, self.last_gps_t[slot])?;
        finite3(field, value)?;
        self.last_gps_t[slot] = t;
        let z = Vector3::from(*value);
        // Meet the measurement at its own time, holding the last acceleration.
        self.advance_to(t, q);
        let report = match self.nominal.as_ref() {
            Some(nominal) if self.awaiting_reset.is_none() => {
                let y = match kind {
                    Direct::Position => z - nominal.position,
                    Direct::Velocity => z - nominal.velocity,
                };
                let (jitter_v, jitter_r) = self.vibration_jitter();
                // The jitter is an error of the nominal state the filter does not model: to
                // the measurement it is noise (diagonal, as the sequential update takes it).
                let noise = match kind {
                    Direct::Position => self.gps_noise() + jitter_r,
                    Direct::Velocity => {
                        let s = self.config.gps_velocity_sigma;
                        Matrix3::identity() * T::of(s * s) + jitter_v
                    }
                };
                let report = if kind == Direct::Position && !self.gps_vertical {
                    // North and east only: the barometer holds the height (crate::baro).
                    let c = &self.config;
                    let gate = T::of(sensor_gate(c.gps_gate, c.gate_probability, 2));
                    let r = noise.diagonal();
                    self.update_block(
                        0,
                        &y.fixed_rows::<2>(0).into_owned(),
                        &r.fixed_rows::<2>(0).into_owned(),
                        gate,
                    )
                } else {
                    self.update_block(offset, &y, &noise.diagonal(), self.gates[kind as usize])
                };
                self.counters(kind).count(report.outcome);
                match kind {
                    Direct::Position => self.gps_recovery(t, z, report),
                    Direct::Velocity => report,
                }
            }
            _ => self.try_start(kind, t, z),
        };
        match kind {
            Direct::Position => self.last_fix = Some((t, z)),
            Direct::Velocity => self.last_velocity = Some((t, z)),
        }
        self.last_report = report;
        Ok(report)
    }

    fn gps_noise(&self) -> Matrix3<T> {
        let c = &self.config;
        let (h, v) = (
            c.gps_sigma * c.gps_sigma,
            c.gps_vertical_sigma * c.gps_vertical_sigma,
        );
        Matrix3::from_diagonal(&Vector3::new(T::of(h), T::of(h), T::of(v)))
    }

    /// Tracks unbroken GPS rejection; once it has lasted `gps_reset_timeout`, resets position
    /// and velocity to GPS (PX4 EKF2 does the same after `EKF2_RESET_TOUT`-like timeouts).
    fn gps_recovery(&mut self, t: f64, z: Vector3<T>, report: UpdateReport) -> UpdateReport {
        let timeout = self.config.gps_reset_timeout;
        let since = &mut self.gps_rejected_since;
        if !kalman::rejection_streak_expired(since, report.outcome, t, timeout) {
            return report;
        }
        let start = self.start_from_fix(t, z, false);
        self.apply_start(t, start, Some(ResetKind::GpsRejected));
        self.gps_counters.rejection_became_reset();
        UpdateReport {
            outcome: UpdateOutcome::Reset,
            ..report
        }
    }

    /// Starts the filter at a position fix (or resets it when one is awaited); a velocity
    /// sample before the first fix is only remembered. Reports `NotInitialised` for a first
    /// start and `Reset` for a reset.
    fn try_start(&mut self, kind: Direct, t: f64, z: Vector3<T>) -> UpdateReport {
        let reset = self
            .nominal
            .is_some()
            .then(|| self.awaiting_reset.unwrap_or(ResetKind::ImuGap));
        let outcome = match kind {
            Direct::Position => {
                let start = self.start_from_fix(t, z, reset.is_none());
                self.apply_start(t, start, reset);
                if reset.is_some() {
                    UpdateOutcome::Reset
                } else {
                    UpdateOutcome::NotInitialised
                }
            }
            Direct::Velocity => UpdateOutcome::NotInitialised,
        };
        self.counters(kind).count(outcome);
        UpdateReport::unprocessed(outcome, 3)
    }

    /// Position from the fix `z` at `t`, and a velocity: a GPS velocity of the same time if one
    /// arrived; else, at a first start with [`VelocitySource::Prior`], the configured prior;
    /// else unknown ([`UNKNOWN_VELOCITY_SIGMA`]), so that the next GPS velocity or fix sets
    /// it — from the difference of two fixes, with the accelerometers between them — with the
    /// covariance that measurement gives.
    fn start_from_fix(&self, t: f64, z: Vector3<T>, first: bool) -> Start<T> {
        let c = &self.config;
        let (velocity, sigma) = match self
            .last_velocity
            .filter(|(tv, _)| (t - tv).abs() <= MAX_PAIRING)
        {
            Some((_, v)) => (v, c.gps_velocity_sigma),
            None if first && c.initial_velocity_source == VelocitySource::Prior => (
                Vector3::from(crate::scalar::array3(&c.initial_velocity)),
                c.initial_velocity_sigma,
            ),
            None => (Vector3::zeros(), UNKNOWN_VELOCITY_SIGMA),
        };
        Start {
            position: z,
            velocity,
            p_vv: Matrix3::identity() * T::of(sigma * sigma),
            p_rv: Matrix3::zeros(),
        }
    }

    /// Sets position and velocity from `start` at `t` with their covariance blocks; a reset
    /// keeps the other states and their variances but not their correlations with these.
    fn apply_start(&mut self, t: f64, start: Start<T>, reset: Option<ResetKind>) {
        let c = self.config;
        let r = self.gps_noise();
        match self.nominal.as_mut() {
            Some(nominal) => {
                nominal.position = start.position;
                nominal.velocity = start.velocity;
                for i in 0..6 {
                    for j in 0..N {
                        self.p[(i, j)] = T::zero();
                        self.p[(j, i)] = T::zero();
                    }
                }
                // The attitude-coupling state estimated the attitude-induced acceleration
                // error behind the trouble: it restarts from zero with its initial variance.
                if let Some(o) = self.layout.coupling {
                    nominal.accel_correction = Vector3::zeros();
                    let sc = T::of(c.initial_accel_bias_sigma * c.initial_accel_bias_sigma);
                    // `min(N)`: the layout keeps the block inside, which the compiler cannot
                    // see; with it the indexing needs no bounds check (no reachable panic).
                    for i in o..(o + 3).min(N) {
                        for j in 0..N {
                            self.p[(i, j)] = T::zero();
                            self.p[(j, i)] = T::zero();
                        }
                        self.p[(i, i)] = sc;
                    }
                }
            }
            None => {
                let mut nominal = NominalPosition::new(
                    t,
                    start.position,
                    start.velocity,
                    self.pending_accel.take(),
                );
                nominal.tau = T::of(c.attitude_coupling_time);
                self.nominal = Some(nominal);
                self.p = SMatrix::zeros();
                if N == 9 {
                    let sb = T::of(c.initial_accel_bias_sigma * c.initial_accel_bias_sigma);
                    for i in 6..9 {
                        self.p[(i, i)] = sb;
                    }
                }
            }
        }
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&start.p_vv);
        self.p.fixed_view_mut::<3, 3>(0, 3).copy_from(&start.p_rv);
        self.p
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&start.p_rv.transpose());
        self.awaiting_reset = None;
        if let Some(kind) = reset {
            self.last_reset = Some((kind, t));
        }
    }

    fn counters(&mut self, kind: Direct) -> &mut SensorCounters {
        match kind {
            Direct::Position => &mut self.gps_counters,
            Direct::Velocity => &mut self.gps_velocity_counters,
        }
    }

    /// Update with a direct measurement of the 3-vector block starting at state `offset`.
    fn update_block<const M: usize>(
        &mut self,
        offset: usize,
        y: &SVector<T, M>,
        r: &SVector<T, M>,
        gate: T,
    ) -> UpdateReport {
        // GPS noise is diagonal: the sequential form of the same update, `H = [0 … I … 0]`.
        let h = SMatrix::<T, M, M>::identity();
        // A clipped axis's reading is the range, not the force: its bias is not learnt from
        // the innovations it caused (PX4 EKF2 inhibits the bias of a clipping axis alike).
        let frozen = match self.layout.bias() {
            Some(b) => u32::from(core::mem::take(&mut self.clipped_since_update)) << b,
            None => 0,
        };
        let correction =
            kalman::update_sequential_block_frozen(&mut self.p, &h, offset, r, y, gate, frozen);
        if let (Some(dx), Some(nominal)) = (correction.dx, self.nominal.as_mut()) {
            inject(&self.layout, nominal, &dx);
        }
        self.last_report = correction.report;
        correction.report
    }
}

/// The attitude-coupling process: correlation time and stationary covariance `G P_θ Gᵀ` of
/// `δc = R̂[δθ×]f = −R̂[f×]δθ`, or `None` when the option is off.
fn coupling<T: Real>(
    c: &PositionConfig,
    r: &Matrix3<T>,
    force: &Vector3<T>,
    nominal: &NominalPosition<T>,
    attitude_covariance: &Matrix3<T>,
) -> Option<(T, Matrix3<T>)> {
    let tau = c.attitude_coupling_time;
    (tau > 0.0).then(|| {
        let g = r * skew(&(force - nominal.accel_bias));
        (T::of(tau), g * attitude_covariance * g.transpose())
    })
}

/// `P ← Φ P Φᵀ + Q_d` (paper eq. 5 generalised to 3 axes), kept exactly symmetric.
fn propagate_covariance<const N: usize, T: Real>(
    layout: &Layout,
    driving: &Driving<T>,
    factors: &mut Option<CouplingFactors<T>>,
    p: &mut SMatrix<T, N, N>,
    r: &Matrix3<T>,
    dt: T,
) {
    if dt <= T::zero() {
        return;
    }
    // Without the `accel-bias` feature the compiler drops the block step (`Layout::bias`).
    if layout.bias().is_none() {
        propagate_kronecker(layout, driving, p, dt, factors);
        return;
    }
    propagate_bias_blocks(layout, driving, p, r, dt);
}

/// Additive injection of `[δr, δu, (δb_a), (δc)]`; the errors are additive, so no reset
/// Jacobian.
fn inject<const N: usize, T: Real>(
    layout: &Layout,
    nominal: &mut NominalPosition<T>,
    dx: &SVector<T, N>,
) {
    nominal.position += dx.fixed_rows::<3>(0);
    nominal.velocity += dx.fixed_rows::<3>(3);
    // The layout keeps its blocks inside the state; the filters say so to the compiler, so
    // that the views need no bounds check (the core has no reachable panic).
    let inside = |&o: &usize| o + 3 <= N;
    if let Some(b) = layout.bias().filter(inside) {
        nominal.accel_bias += dx.fixed_rows::<3>(b);
    }
    if let Some(c) = layout.coupling.filter(inside) {
        nominal.accel_correction += dx.fixed_rows::<3>(c);
    }
}
