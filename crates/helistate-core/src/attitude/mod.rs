//! The attitude (gyro) error-state Kalman filter: nominal quaternion and gyro bias driven by
//! three gyros, corrected by inclinometers (roll, pitch) and a compass (yaw).

pub mod config;
pub mod nominal;

pub use config::AttitudeConfig;
pub use nominal::NominalAttitude;

use crate::error::{Result, finite, finite3, time, time_after, within_limit};
use crate::gyro::{GyroNoise, transition_blocks};
use crate::kalman::{self, ResetKind, SensorCounters, UpdateOutcome, UpdateReport};
use crate::rotation::{
    EulerAxis, Quat, euler_jacobian, euler_jacobian_inverse, euler_with_jacobian, exp_local,
    from_euler, skew, to_euler, wrap_angle,
};
use crate::scalar::{Real, lit};
use crate::tilt::{TiltPrediction, compensated_tilt, predicted_tilt, tilt_variance};
use crate::vibration::{self, VibrationMonitor};
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// Which aiding sensor a measurement came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Aiding {
    Inclinometer,
    Compass,
}

/// Below this |cos(pitch)| the roll and yaw measurement models are singular (gimbal lock).
const MIN_COS_PITCH: f64 = 1e-3;

/// Error-state Kalman filter of attitude and gyro bias (docs/DESIGN.md §4).
#[derive(Debug, Clone)]
pub struct AttitudeFilter<T: Real = f64> {
    config: AttitudeConfig,
    /// NIS thresholds of the inclinometer and compass gates.
    gates: [T; 2],
    nominal: Option<NominalAttitude<T>>,
    /// Covariance of `[δθ, δb]` (true minus estimate, docs/DESIGN.md §3), at `p_time`.
    p: Matrix6<T>,
    p_time: f64,
    /// Gyro intervals not yet applied to `p`: `(Σ ω̄ Δt, Σ Δt)` (see [`Self::propagate`]).
    pending: (Vector3<T>, T),
    /// Gyro samples seen before initialisation: only the latest is kept.
    last_gyro: Option<(f64, Vector3<T>)>,
    pending_tilt: Option<(f64, T, T)>,
    pending_yaw: Option<(f64, T)>,
    /// Variance [rad²] beyond the inclinometers' own of the tilt an initialisation takes
    /// (an uncompensated specific-force reading: [`Self::set_alignment_variance`]).
    alignment_variance: f64,
    /// The acceleration that tilt is compensated by ([`Self::set_alignment_acceleration`]).
    alignment_acceleration: Option<Vector3<T>>,
    last_aiding_t: [f64; 2],
    /// Time of the first rejection of the current unbroken run of rejections, per sensor.
    rejected_since: [Option<f64>; 2],
    /// After an IMU gap: the next inclinometer and compass readings re-initialise the attitude.
    awaiting_aiding: bool,
    last_reset: Option<(ResetKind, f64)>,
    /// Vibration jitter of the integrated gyro (with `adaptive_gyro_noise`), and the time
    /// of its last sample.
    vibration: Option<(vibration::Held<T>, f64)>,
    /// Counters of the inclinometer updates.
    pub inclinometer_counters: SensorCounters,
    /// Counters of the compass updates.
    pub compass_counters: SensorCounters,
    last_report: UpdateReport,
}

impl<T: Real> AttitudeFilter<T> {
    /// A filter that initialises itself from its first inclinometer and compass readings.
    pub fn new(config: AttitudeConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            gates: [
                T::of(kalman::sensor_gate(
                    config.inclinometer_gate,
                    config.gate_probability,
                    2,
                )),
                T::of(kalman::sensor_gate(
                    config.compass_gate,
                    config.gate_probability,
                    1,
                )),
            ],
            config,
            nominal: None,
            p: Matrix6::zeros(),
            p_time: f64::NEG_INFINITY,
            pending: (Vector3::zeros(), T::zero()),
            last_gyro: None,
            pending_tilt: None,
            pending_yaw: None,
            alignment_variance: 0.0,
            alignment_acceleration: None,
            last_aiding_t: [f64::NEG_INFINITY; 2],
            rejected_since: [None; 2],
            awaiting_aiding: false,
            last_reset: None,
            vibration: vibration::held(config.adaptive_gyro_noise, || {
                VibrationMonitor::once(config.vibration_cutoff, config.gyro.rate_noise_density)
            })
            .map(|m| (m, f64::NAN)),
            inclinometer_counters: SensorCounters::default(),
            compass_counters: SensorCounters::default(),
            last_report: UpdateReport::default(),
        })
    }

    /// A filter initialised at time `t0` with attitude `q0` and covariance `p0` of `[δθ, δb]`
    /// (the bias estimate starts at `config.initial_bias`).
    pub fn with_initial_state(
        config: AttitudeConfig,
        t0: f64,
        q0: Quat<T>,
        p0: Matrix6<T>,
    ) -> Result<Self> {
        let mut f = Self::new(config)?;
        time("t0", t0)?;
        crate::kalman::validate_covariance("p0", &p0)?;
        f.p = (p0 + p0.transpose()) * lit::<T>(0.5);
        f.p_time = t0;
        f.nominal = Some(NominalAttitude::new(
            t0,
            q0,
            Vector3::from(crate::scalar::array3(&config.initial_bias)),
            None,
            config.integrator,
        ));
        Ok(f)
    }

    /// The configuration in use.
    pub fn config(&self) -> &AttitudeConfig {
        &self.config
    }

    /// Whether the filter has a state estimate yet.
    pub fn is_initialised(&self) -> bool {
        self.nominal.is_some()
    }

    /// Whether the state and covariance are finite with non-negative variances (true before
    /// initialisation). The covariance is looked at only when it has just changed (no gyro
    /// interval waits to be applied to it): in between it is what was last checked.
    pub fn is_healthy(&self) -> bool {
        let state_ok = self
            .nominal
            .as_ref()
            .is_none_or(|n| (n.q.coords.sum() + n.bias.sum()).is_finite());
        state_ok && (self.pending.1 != T::zero() || crate::kalman::is_healthy_covariance(&self.p))
    }

    /// The measured vibration jitter of the attitude [rad²], local (body) axes, that the state
    /// does not model (zero without `adaptive_gyro_noise`; see [`crate::vibration`]).
    pub fn vibration_jitter(&self) -> Matrix3<T> {
        self.vibration
            .as_ref()
            .map_or_else(Matrix3::zeros, |(m, _)| m.jitter().0)
    }

    /// The covariance of the estimate's error: [`Self::covariance`] with the vibration jitter
    /// added to the attitude block.
    pub fn output_covariance(&self) -> Matrix6<T> {
        let mut p = self.p;
        if self.vibration.is_some() {
            let mut pa = p.fixed_view_mut::<3, 3>(0, 0);
            pa += self.vibration_jitter();
        }
        p
    }

    /// Time of the first rejection of the current unbroken run of rejections of the
    /// inclinometers and of the compass (`None` while that sensor is accepted).
    pub fn rejected_since(&self) -> [Option<f64>; 2] {
        self.rejected_since
    }

    /// The nominal state (estimate), once initialised.
    pub fn nominal(&self) -> Option<&NominalAttitude<T>> {
        self.nominal.as_ref()
    }

    /// Estimated attitude, body → NED.
    pub fn quaternion(&self) -> Option<Quat<T>> {
        self.nominal.map(|n| n.q)
    }

    /// Estimated 3-2-1 Euler angles `[roll, pitch, yaw]` [rad].
    pub fn euler(&self) -> Option<[T; 3]> {
        self.nominal.map(|n| to_euler(&n.q))
    }

    /// Estimated gyro bias [rad/s].
    pub fn gyro_bias(&self) -> Option<Vector3<T>> {
        self.nominal.map(|n| n.bias)
    }

    /// Covariance of `[δθ, δb]` (zero before initialisation), at [`Self::covariance_time`].
    pub fn covariance(&self) -> &Matrix6<T> {
        &self.p
    }

    /// Time the covariance describes [s]: the state's time, or up to one covariance period
    /// before it ([`AttitudeConfig::covariance_period`]).
    pub fn covariance_time(&self) -> Option<f64> {
        self.nominal.map(|_| self.p_time)
    }

    /// Applies the gyro intervals accumulated since the last covariance step:
    /// `P ← Φ P Φᵀ + Q_d` over their total length at their mean rate (paper eq. 10).
    pub fn flush_covariance(&mut self) {
        let (omega_dt, dt) = self.pending;
        if dt > T::zero() {
            propagate_covariance(&self.config.gyro, &mut self.p, &(omega_dt / dt), dt);
        }
        self.pending = (Vector3::zeros(), T::zero());
        if let Some(n) = self.nominal {
            self.p_time = n.t;
        }
    }

    /// Time of the state estimate [s].
    pub fn time(&self) -> Option<f64> {
        self.nominal.map(|n| n.t)
    }

    /// Announces the next gyro sample so that aiding samples stamped before it are met by
    /// interpolating the rate (batch runs, which know the future); no effect before
    /// initialisation.
    pub fn set_next_gyro(&mut self, t: f64, gyro: &[T; 3]) {
        if let Some(n) = self.nominal.as_mut() {
            n.set_next_gyro(t, gyro);
        }
    }

    /// Report of the most recent measurement update.
    pub fn last_report(&self) -> &UpdateReport {
        &self.last_report
    }

    /// The most recent reset: why, and the time of the measurement that made it.
    pub fn last_reset(&self) -> Option<(ResetKind, f64)> {
        self.last_reset
    }

    /// Whether the filter waits for aiding to re-initialise after an IMU gap.
    pub fn is_awaiting_aiding(&self) -> bool {
        self.awaiting_aiding
    }

    /// Restarts after an IMU gap ending with the gyro sample `gyro` at `t`: the attitude is
    /// not propagated across the gap (no rate is assumed for it); its covariance becomes
    /// uninformative (π² rad² per axis, uncorrelated with the bias) until the next inclinometer
    /// and compass readings re-initialise it, which is reported as a [`ResetKind::ImuGap`].
    pub fn restart_after_gap(&mut self, t: f64, gyro: &[T; 3]) -> Result<()> {
        finite("gyro.t", t)?;
        finite3("gyro", gyro)?;
        let Some(nominal) = self.nominal.as_mut() else {
            return self.propagate(t, gyro);
        };
        nominal.skip_to(t, gyro);
        self.pending = (Vector3::zeros(), T::zero());
        self.p_time = t;
        let pi2 = T::pi() * T::pi();
        // By `block::get3`: `into_owned`'s iterator keeps a panic here at `opt-level = 3`.
        let bias = crate::block::get3(&self.p, 3, 3);
        self.p = Matrix6::zeros();
        self.p
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * pi2));
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&bias);
        self.awaiting_aiding = true;
        self.pending_tilt = None;
        self.pending_yaw = None;
        Ok(())
    }

    /// Propagates with a gyro sample `gyro` [rad/s] taken at time `t` [s].
    ///
    /// Nominal state by paper eqs. 8–9; covariance `P = Φ P Φᵀ + Q_d` (paper eq. 10) with the
    /// closed-form `Φ`, `Q_d` of [`crate::gyro::error_transition`].
    pub fn propagate(&mut self, t: f64, gyro: &[T; 3]) -> Result<()> {
        time("gyro.t", t)?;
        within_limit(
            "gyro",
            gyro,
            T::of(self.config.max_gyro_rate),
            "max_gyro_rate",
        )?;
        let Some(nominal) = self.nominal.as_mut() else {
            if let Some((t_prev, _)) = self.last_gyro {
                time_after("gyro.t", t, t_prev)?;
            }
            self.last_gyro = Some((t, Vector3::from(*gyro)));
            return Ok(());
        };
        let (omega, dt) = nominal.integrate_gyro(t, gyro)?;
        if let Some((monitor, t_last)) = self.vibration.as_mut() {
            monitor.update(&Vector3::from(*gyro), T::of(t - *t_last));
            *t_last = t;
        }
        // The covariance steps over intervals of at least ¾ of `covariance_period` (PX4 EKF2
        // runs its covariance at 100 Hz the same way): every sample at 100 Hz, every other at
        // 200 Hz. Φ and Q_d over the sum at the mean rate are exact for a constant rate.
        self.pending.0 += omega * dt;
        self.pending.1 += dt;
        if self.pending.1 >= T::of(0.75 * self.config.covariance_period) {
            self.flush_covariance();
        }
        Ok(())
    }

    /// Moves the state and covariance ahead to `t` as an update at `t` would (rate
    /// interpolated towards an announced next gyro sample, else held); no effect if `t` is
    /// not ahead of the state.
    pub fn advance_to(&mut self, t: f64) {
        if let Some(nominal) = self.nominal.as_mut() {
            let (omega, dt) = nominal.extrapolate_to(t);
            self.pending.0 += omega * dt;
            self.pending.1 += dt;
            self.flush_covariance();
        }
    }

    /// The variance [rad²] beyond the inclinometers' own that the tilt of the next
    /// initialisation has (for a reading that may hold an unknown acceleration).
    pub fn set_alignment_variance(&mut self, variance: f64) {
        self.alignment_variance = variance;
    }

    /// The kinematic acceleration (NED) the next initialisation compensates its tilt
    /// reading by, as a specific-force reading at that heading ([`crate::tilt::aligned_tilt`]);
    /// `None`: the reading is taken as the tilt.
    pub fn set_alignment_acceleration(&mut self, a: Option<Vector3<T>>) {
        self.alignment_acceleration = a;
    }

    /// Checks a roll and pitch reading at `t`; before initialisation (or after an IMU gap)
    /// it is kept to initialise from, and the report of that is returned.
    fn tilt_reading(&mut self, t: f64, roll: T, pitch: T) -> Result<Option<UpdateReport>> {
        self.aiding_time(Aiding::Inclinometer, "inclinometer.t", t)?;
        finite("inclinometer.roll", roll.to_f64())?;
        finite("inclinometer.pitch", pitch.to_f64())?;
        if self.nominal.is_none() || self.awaiting_aiding {
            self.pending_tilt = Some((t, roll, pitch));
            return Ok(Some(self.try_initialise(Aiding::Inclinometer, 2)));
        }
        Ok(None)
    }

    /// Inclinometer update with roll and pitch [rad] measured at `t` (stacked, 2 dof).
    pub fn update_inclinometers(&mut self, t: f64, roll: T, pitch: T) -> Result<UpdateReport> {
        if let Some(report) = self.tilt_reading(t, roll, pitch)? {
            return Ok(report);
        }
        let s = T::of(self.config.inclinometer_sigma);
        let report = self.update_euler::<2>(
            Aiding::Inclinometer,
            t,
            [EulerAxis::Roll, EulerAxis::Pitch],
            [roll, pitch],
            [s, s],
        );
        Ok(self.recovery(
            Aiding::Inclinometer,
            t,
            &[(EulerAxis::Roll, roll), (EulerAxis::Pitch, pitch)],
            report,
        ))
    }

    /// Roll-only inclinometer update [rad] (1 dof).
    pub fn update_roll(&mut self, t: f64, roll: T) -> Result<UpdateReport> {
        self.single_tilt(t, EulerAxis::Roll, roll, "inclinometer.roll")
    }

    /// Pitch-only inclinometer update [rad] (1 dof).
    pub fn update_pitch(&mut self, t: f64, pitch: T) -> Result<UpdateReport> {
        self.single_tilt(t, EulerAxis::Pitch, pitch, "inclinometer.pitch")
    }

    fn single_tilt(
        &mut self,
        t: f64,
        axis: EulerAxis,
        z: T,
        field: &'static str,
    ) -> Result<UpdateReport> {
        self.aiding_time(Aiding::Inclinometer, "inclinometer.t", t)?;
        finite(field, z.to_f64())?;
        if self.nominal.is_none() {
            self.inclinometer_counters
                .count(UpdateOutcome::NotInitialised);
            self.last_report = UpdateReport::unprocessed(UpdateOutcome::NotInitialised, 1);
            return Ok(self.last_report);
        }
        let s = T::of(self.config.inclinometer_sigma);
        Ok(self.update_euler::<1>(Aiding::Inclinometer, t, [axis], [z], [s]))
    }

    /// Compass update with heading `yaw` [rad] measured at `t` (1 dof).
    pub fn update_compass(&mut self, t: f64, yaw: T) -> Result<UpdateReport> {
        self.aiding_time(Aiding::Compass, "compass.t", t)?;
        finite("compass.yaw", yaw.to_f64())?;
        if self.nominal.is_none() || self.awaiting_aiding {
            self.pending_yaw = Some((t, yaw));
            return Ok(self.try_initialise(Aiding::Compass, 1));
        }
        let s = T::of(self.config.compass_sigma);
        let report = self.update_euler::<1>(Aiding::Compass, t, [EulerAxis::Yaw], [yaw], [s]);
        Ok(self.recovery(Aiding::Compass, t, &[(EulerAxis::Yaw, yaw)], report))
    }

    /// Tracks unbroken rejection of one aiding sensor; once it has lasted its reset timeout,
    /// resets the angles it measures to this reading (PX4 EKF2 resets yaw to the magnetometer
    /// in the same situation; a tilt gone wrong, e.g. after a corrupt gyro sample, would
    /// otherwise never be corrected again).
    fn recovery(
        &mut self,
        sensor: Aiding,
        t: f64,
        set: &[(EulerAxis, T)],
        report: UpdateReport,
    ) -> UpdateReport {
        let (timeout, kind) = match sensor {
            Aiding::Compass => (
                self.config.compass_reset_timeout,
                ResetKind::CompassRejected,
            ),
            Aiding::Inclinometer => (
                self.config.inclinometer_reset_timeout,
                ResetKind::InclinometerRejected,
            ),
        };
        let since = &mut self.rejected_since[sensor as usize];
        if !kalman::rejection_streak_expired(since, report.outcome, t, timeout) {
            return report;
        }
        self.reset_angles(set);
        self.last_reset = Some((kind, t));
        self.counters(sensor).rejection_became_reset();
        self.last_report = UpdateReport {
            outcome: UpdateOutcome::Reset,
            ..report
        };
        self.last_report
    }

    /// Sets the 3-2-1 Euler angles `(axis, value)` given, keeping the others, and gives each
    /// its sensor's variance with its correlations to everything else removed: in Euler
    /// coordinates `e = W δθ`, those rows and columns of `W P Wᵀ` (and of `W P_θb`) are
    /// replaced, then mapped back with `W⁻¹`.
    fn reset_angles(&mut self, set: &[(EulerAxis, T)]) {
        if let Some(nominal) = self.nominal.as_mut() {
            reset_euler_angles(&self.config, &mut nominal.q, &mut self.p, set);
        }
    }

    fn aiding_time(&mut self, sensor: Aiding, field: &'static str, t: f64) -> Result<()> {
        let slot = &mut self.last_aiding_t[sensor as usize];
        time_after(field, t, *slot)?;
        *slot = t;
        Ok(())
    }

    fn counters(&mut self, sensor: Aiding) -> &mut SensorCounters {
        match sensor {
            Aiding::Inclinometer => &mut self.inclinometer_counters,
            Aiding::Compass => &mut self.compass_counters,
        }
    }

    /// Initialises (or, after an IMU gap, re-initialises) from the latest roll/pitch and yaw
    /// once both have arrived.
    ///
    /// `P0` of the attitude error is the sensors' noise mapped through the inverse Euler-rate
    /// matrix, `P_θ = W⁻¹ diag(σ²) W⁻ᵀ`, so the initial error is exactly as uncertain as the
    /// readings it came from. The older of the two readings is carried forward to the newer
    /// one's time with the Euler rates `ė = W ω` of the latest gyro sample, so a vehicle that
    /// is already turning starts without the lag between them. A re-initialisation keeps the
    /// bias estimate and its covariance.
    fn try_initialise(&mut self, sensor: Aiding, dof: u8) -> UpdateReport {
        let (Some((t_tilt, roll, pitch)), Some((t_yaw, yaw))) =
            (self.pending_tilt, self.pending_yaw)
        else {
            self.counters(sensor).count(UpdateOutcome::NotInitialised);
            self.last_report = UpdateReport::unprocessed(UpdateOutcome::NotInitialised, dof);
            return self.last_report;
        };
        let bias = self.nominal.map_or_else(
            || Vector3::from(crate::scalar::array3(&self.config.initial_bias)),
            |n| n.bias,
        );
        let held = self
            .nominal
            .and_then(|n| n.last_gyro())
            .or(self.last_gyro)
            .map(|(_, w)| w - bias);
        let [roll, pitch] = match self.alignment_acceleration {
            Some(a) => crate::tilt::aligned_tilt([roll, pitch], yaw, &a),
            None => [roll, pitch],
        };
        let (t0, q0) = initial_attitude((t_tilt, roll, pitch), (t_yaw, yaw), held);
        let aligned = AttitudeConfig {
            inclinometer_sigma: libm::sqrt(
                self.config.inclinometer_sigma * self.config.inclinometer_sigma
                    + self.alignment_variance,
            ),
            ..self.config
        };
        let mut p = initial_covariance(&aligned, &q0);
        let outcome = match self.nominal.as_mut() {
            Some(n) => {
                // Re-initialisation after an IMU gap: bias and its covariance carry on.
                p.fixed_view_mut::<3, 3>(3, 3)
                    .copy_from(&self.p.fixed_view::<3, 3>(3, 3));
                n.extrapolate_to(t0);
                n.q = q0;
                self.awaiting_aiding = false;
                self.last_reset = Some((ResetKind::ImuGap, t0));
                UpdateOutcome::Reset
            }
            None => {
                // A gyro sample older than the readings seeds the held rate.
                self.nominal = Some(NominalAttitude::new(
                    t0,
                    q0,
                    bias,
                    self.last_gyro,
                    self.config.integrator,
                ));
                UpdateOutcome::NotInitialised
            }
        };
        self.p = p;
        self.p_time = t0;
        self.pending = (Vector3::zeros(), T::zero());
        self.pending_tilt = None;
        self.pending_yaw = None;
        self.counters(sensor).count(outcome);
        self.last_report = UpdateReport::unprocessed(outcome, dof);
        self.last_report
    }

    /// Update with `M` of the Euler angles `[roll, pitch, yaw]` selected by `axes`.
    ///
    /// `h(q)` is the 3-2-1 Euler angle; its Jacobian with respect to the local error is the
    /// Euler-rate matrix `W(φ, θ)` (see [`euler_jacobian`]), zero with respect to the bias.
    fn update_euler<const M: usize>(
        &mut self,
        sensor: Aiding,
        t: f64,
        axes: [EulerAxis; M],
        z: [T; M],
        sigma: [T; M],
    ) -> UpdateReport {
        let Some(nominal) = self.nominal.as_mut() else {
            return UpdateReport::unprocessed(UpdateOutcome::NotInitialised, M as u8);
        };
        // Meet the measurement at its own time; a late one is applied at the state time.
        let (omega, dt) = nominal.extrapolate_to(t);
        self.pending.0 += omega * dt;
        self.pending.1 += dt;
        self.flush_covariance();
        let Some(nominal) = self.nominal.as_mut() else {
            return UpdateReport::unprocessed(UpdateOutcome::NotInitialised, M as u8);
        };

        let (euler, cos_pitch, w) = euler_with_jacobian(&nominal.q);
        let report = if cos_pitch < lit(MIN_COS_PITCH) {
            UpdateReport::unprocessed(UpdateOutcome::Singular, M as u8)
        } else {
            // H = [W rows, 0]: the bias columns are zero.
            let mut h = SMatrix::<T, M, 3>::zeros();
            let mut y = SVector::<T, M>::zeros();
            let mut r = SVector::<T, M>::zeros();
            for (i, &axis) in axes.iter().enumerate() {
                let axis = axis as usize;
                for j in 0..3 {
                    h[(i, j)] = w[(axis, j)];
                }
                y[i] = wrap_angle(z[i] - euler[axis]);
                r[i] = sigma[i] * sigma[i];
            }
            self.fuse_rows(sensor, &h, &y, r)
        };
        self.counters(sensor).count(report.outcome);
        self.last_report = report;
        report
    }

    /// The gated sequential update of `M` rows `h` (on `δθ`; zero on the bias) with
    /// innovation `y` and noise variances `r`, injected (paper eqs. 11–12).
    fn fuse_rows<const M: usize>(
        &mut self,
        sensor: Aiding,
        h: &SMatrix<T, M, 3>,
        y: &SVector<T, M>,
        mut r: SVector<T, M>,
    ) -> UpdateReport {
        if let Some((monitor, _)) = &self.vibration {
            // The jitter is an error of the nominal attitude the filter does not model: to
            // the measurement it is noise, `h J hᵀ` (its diagonal, as the update takes R).
            let hjh = h * monitor.jitter().0 * h.transpose();
            for i in 0..M {
                r[i] += hjh[(i, i)];
            }
        }
        let correction =
            kalman::update_sequential_block(&mut self.p, h, 0, &r, y, self.gates[sensor as usize]);
        if let (Some(dx), Some(nominal)) = (correction.dx, self.nominal.as_mut()) {
            inject(nominal, &mut self.p, &dx);
        }
        correction.report
    }

    /// Update with a specific-force inclinometer's roll and pitch [rad] at `t`, against the
    /// reading `prediction` says a sensor at the estimated attitude would give
    /// (`ẑ = tilt(ŵ)`, `H = J(ŵ)[ŵ×]`, `R = σ² + J σ_a² Jᵀ`: docs/EQUATIONS.md T3–T5).
    ///
    /// The filter starts from a reading as if it were gravity's (alignment assumes no
    /// acceleration). After the readings have been rejected for `inclinometer_reset_timeout`,
    /// a compensated reading resets roll and pitch to its compensated tilt; an uncompensated
    /// one, whose error may be the acceleration it could not remove, never moves the state:
    /// the tilt's covariance is inflated to cover the residual ([`ResetKind::TiltInflated`]).
    pub fn update_inclinometers_predicted(
        &mut self,
        t: f64,
        roll: T,
        pitch: T,
        prediction: &TiltPrediction<T>,
    ) -> Result<UpdateReport> {
        if let Some(report) = self.tilt_reading(t, roll, pitch)? {
            return Ok(report);
        }
        self.advance_to(t);
        let (z_hat, h) = predicted_tilt(&prediction.force);
        let [va, vb] = tilt_variance(&prediction.force, prediction.variance);
        let s2 = T::of(self.config.inclinometer_sigma * self.config.inclinometer_sigma);
        let y = SVector::<T, 2>::new(wrap_angle(roll - z_hat[0]), wrap_angle(pitch - z_hat[1]));
        let r = SVector::<T, 2>::new(s2 + va, s2 + vb);
        let report = if h.norm_squared() > T::zero() {
            self.fuse_rows(Aiding::Inclinometer, &h, &y, r)
        } else {
            UpdateReport::unprocessed(UpdateOutcome::Singular, 2)
        };
        self.counters(Aiding::Inclinometer).count(report.outcome);
        self.last_report = report;
        let since = &mut self.rejected_since[Aiding::Inclinometer as usize];
        let timeout = self.config.inclinometer_reset_timeout;
        if !kalman::rejection_streak_expired(since, report.outcome, t, timeout) {
            return Ok(report);
        }
        let kind = match (prediction.acceleration, self.nominal.as_mut()) {
            (Some(a), Some(nominal)) => {
                let rot = nominal.q.to_rotation_matrix().into_inner();
                let [cr, cp] = compensated_tilt([roll, pitch], &rot, &a);
                reset_euler_angles(
                    &self.config,
                    &mut nominal.q,
                    &mut self.p,
                    &[(EulerAxis::Roll, cr), (EulerAxis::Pitch, cp)],
                );
                ResetKind::InclinometerRejected
            }
            (_, Some(nominal)) => {
                let [er, ep, _] = to_euler(&nominal.q);
                inflate_euler_angles(
                    &mut self.p,
                    (er, ep),
                    &[
                        (EulerAxis::Roll, y[0] * y[0] + r[0]),
                        (EulerAxis::Pitch, y[1] * y[1] + r[1]),
                    ],
                );
                ResetKind::TiltInflated
            }
            _ => return Ok(report),
        };
        self.last_reset = Some((kind, t));
        self.counters(Aiding::Inclinometer).rejection_became_reset();
        self.last_report = UpdateReport {
            outcome: UpdateOutcome::Reset,
            ..report
        };
        Ok(self.last_report)
    }
}

/// The attitude at the newer of an inclinometer reading `(t, roll, pitch)` and a compass
/// reading `(t, yaw)`: the older carried forward to the newer one's time with the Euler rates
/// `ė = W ω` of the latest bias-corrected gyro rate `held`, so a vehicle that is already
/// turning starts without the lag between them. Returns that time and the attitude.
pub(crate) fn initial_attitude<T: Real>(
    (t_tilt, roll, pitch): (f64, T, T),
    (t_yaw, yaw): (f64, T),
    held: Option<Vector3<T>>,
) -> (f64, Quat<T>) {
    let t0 = t_tilt.max(t_yaw);
    let mut euler = Vector3::new(roll, pitch, yaw);
    if let Some(omega) = held {
        let rates = euler_jacobian(roll, pitch) * omega;
        for axis in 0..3 {
            let t_axis = if axis < 2 { t_tilt } else { t_yaw };
            euler[axis] += rates[axis] * T::of(t0 - t_axis);
        }
    }
    (t0, from_euler(euler[0], euler[1], euler[2]))
}

/// Sets the 3-2-1 Euler angles `(axis, value)` of `q`, keeping the others, and gives each its
/// sensor's variance with its correlations to everything else removed, in the covariance `p`
/// of an error state whose first three components are `δθ`: in Euler coordinates `e = W δθ`
/// those rows and columns of `E P Eᵀ` (`E = blockdiag(W, I)`) are replaced, then mapped back
/// with `W⁻¹`.
pub(crate) fn reset_euler_angles<const N: usize, T: Real>(
    config: &AttitudeConfig,
    q: &mut Quat<T>,
    p: &mut SMatrix<T, N, N>,
    set: &[(EulerAxis, T)],
) {
    let mut euler = to_euler(q);
    for &(axis, value) in set {
        euler[axis as usize] = value;
    }
    *q = from_euler(euler[0], euler[1], euler[2]);
    let variance = |axis: EulerAxis| {
        let s = if axis == EulerAxis::Yaw {
            config.compass_sigma
        } else {
            config.inclinometer_sigma
        };
        T::of(s * s)
    };
    let mut with_variance = [(EulerAxis::Roll, T::zero()); 3];
    for (slot, &(axis, _)) in with_variance.iter_mut().zip(set) {
        *slot = (axis, variance(axis));
    }
    inflate_euler_angles(p, (euler[0], euler[1]), &with_variance[..set.len().min(3)]);
}

/// Gives the 3-2-1 Euler angles `axis` of an attitude at `(roll, pitch)` the variance given
/// each, with their correlations to everything else removed, in the covariance `p` of an
/// error state whose first three components are `δθ`: in Euler coordinates `e = W δθ`,
/// those rows and columns of `E P Eᵀ` (`E = blockdiag(W, I)`) are replaced, then mapped back
/// with `W⁻¹`. The attitude itself is not changed.
pub(crate) fn inflate_euler_angles<const N: usize, T: Real>(
    p: &mut SMatrix<T, N, N>,
    (roll, pitch): (T, T),
    set: &[(EulerAxis, T)],
) {
    let w = euler_jacobian(roll, pitch);
    let wi = euler_jacobian_inverse(roll, pitch);
    let mut e = SMatrix::<T, N, N>::identity();
    e.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    let mut pe = e * *p * e.transpose();
    for &(axis, variance) in set {
        let axis = axis as usize;
        for j in 0..N {
            pe[(axis, j)] = T::zero();
            pe[(j, axis)] = T::zero();
        }
        pe[(axis, axis)] = variance;
    }
    let mut ei = SMatrix::<T, N, N>::identity();
    ei.fixed_view_mut::<3, 3>(0, 0).copy_from(&wi);
    let back = ei * pe * ei.transpose();
    *p = (back + back.transpose()) * lit::<T>(0.5);
}

/// The covariance of `[δθ, δb]` of a filter started at attitude `q0` from one inclinometer and
/// one compass reading: their noise mapped through the inverse Euler-rate matrix,
/// `P_θ = W⁻¹ diag(σ_i², σ_i², σ_c²) W⁻ᵀ` at `q0`'s roll and pitch, so the initial error is
/// exactly as uncertain as the readings; the bias block is `initial_bias_sigma² I`.
pub fn initial_covariance<T: Real>(config: &AttitudeConfig, q0: &Quat<T>) -> Matrix6<T> {
    let [roll, pitch, _] = to_euler(q0);
    let wi = euler_jacobian_inverse(roll, pitch);
    let si = T::of(config.inclinometer_sigma);
    let sc = T::of(config.compass_sigma);
    let r = Matrix3::from_diagonal(&Vector3::new(si * si, si * si, sc * sc));
    let sb = T::of(config.initial_bias_sigma);
    let mut p = Matrix6::zeros();
    p.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(wi * r * wi.transpose()));
    p.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * (sb * sb)));
    p
}

/// `P ← Φ P Φᵀ + Q_d` over `dt` at mean rate `omega` (paper eq. 10), kept exactly symmetric.
fn propagate_covariance<T: Real>(gyro: &GyroNoise, p: &mut Matrix6<T>, omega: &Vector3<T>, dt: T) {
    if dt > T::zero() {
        crate::gyro::propagate_covariance(p, &transition_blocks(gyro, omega, dt));
    }
}

/// Injects the error estimate into the nominal state and resets it (Solà 2017, eqs. 282–287):
/// `q ← q ⊗ δq(δθ)`, `b ← b + δb`, `P ← G P Gᵀ` with `G = blkdiag(I − ½[δθ×], I)`.
fn inject<T: Real>(nominal: &mut NominalAttitude<T>, p: &mut Matrix6<T>, dx: &Vector6<T>) {
    let dtheta = dx.fixed_rows::<3>(0).into_owned();
    nominal.q = Quat::new_normalize(*(nominal.q * exp_local(&dtheta)).quaternion());
    nominal.bias += dx.fixed_rows::<3>(3);
    // G is block diagonal with an identity bias block: only the attitude rows and columns
    // change, `A ← G_θ A G_θᵀ`, `B ← G_θ B`.
    let g = Matrix3::identity() - skew(&dtheta) * lit::<T>(0.5);
    let a = g * p.fixed_view::<3, 3>(0, 0) * g.transpose();
    let b = g * p.fixed_view::<3, 3>(0, 3);
    p.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&((a + a.transpose()) * lit::<T>(0.5)));
    p.fixed_view_mut::<3, 3>(0, 3).copy_from(&b);
    p.fixed_view_mut::<3, 3>(3, 0).copy_from(&b.transpose());
}
