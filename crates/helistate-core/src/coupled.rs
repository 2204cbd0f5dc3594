//! One coupled error-state filter of attitude, velocity, position, gyro bias and
//! accelerometer bias (15 states), beside the paper's cascade (issue 14).
//!
//! The cascade runs an attitude filter and, behind it, a position filter that takes the
//! estimated attitude as exact (or, with attitude coupling, as a Gauss–Markov disturbance).
//! Here one covariance holds every correlation: GPS corrects the attitude through the
//! accelerometers' lever `−R̂[f×]`, and the accelerometer bias is observable once the vehicle
//! rotates. The nominal state integrates exactly as the cascade's (paper eqs. 8–9 and the
//! trapezoidal eq. 1: [`NominalAttitude`], [`NominalPosition`]); measurements, gates,
//! outcomes, counters and resets are the cascade's.
//!
//! Error state `x = [δθ, δv, δp, δb_g, δb_a]` (true minus estimate; `δθ` local, docs/DESIGN.md
//! §3), with `ω̂ = ω_m − b̂_g`, `f̂ = f_m − b̂_a` (Solà 2017, *Quaternion kinematics for the
//! error-state Kalman filter*, eqs. 237 and 269, in our signs):
//! `δθ̇ = −[ω̂×]δθ − δb_g − n_r`, `δv̇ = −R̂[f̂×]δθ − R̂δb_a − R̂n_a`, `δṗ = δv`,
//! `δḃ_g = n_w`, `δḃ_a = n_ba`.

use crate::attitude::{
    AttitudeConfig, NominalAttitude, inflate_euler_angles, initial_attitude, initial_covariance,
    reset_euler_angles,
};
use crate::block::{get3, set3};
use crate::error::{Result, finite, finite3, time, time_after, within_limit};
use crate::gyro::transition_blocks;
use crate::kalman::{
    self, ResetKind, SensorCounters, UpdateOutcome, UpdateReport, is_healthy_covariance,
    sensor_gate,
};
use crate::paper::gravity_ned;
use crate::position::{NominalPosition, PositionConfig, UNKNOWN_VELOCITY_SIGMA, VelocitySource};
use crate::rotation::{
    EulerAxis, Quat, euler_with_jacobian, exp_local, skew, to_euler, wrap_angle,
};
use crate::scalar::{Real, lit};
use crate::tilt::InclinometerModel;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Number of error states.
pub const STATES: usize = 15;
/// Offsets of the blocks of the error state.
const TH: usize = 0;
const V: usize = 3;
const P: usize = 6;
const BG: usize = 9;
const BA: usize = 12;
/// A GPS velocity within this much time of a fix [s] is taken as the fix's velocity.
const MAX_PAIRING: f64 = 0.1;
/// Below this |cos(pitch)| the roll and yaw measurement models are singular.
const MIN_COS_PITCH: f64 = 1e-3;

type Cov<T = f64> = SMatrix<T, STATES, STATES>;
type State<T = f64> = SVector<T, STATES>;

/// Which aiding sensor a measurement came from (index into the per-sensor arrays).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Aiding {
    Inclinometer,
    Compass,
    Gps,
    GpsVelocity,
}

/// The coupled 15-state filter. Configured by the cascade's two configurations: every noise,
/// gate, timeout and initial uncertainty means the same here (the accelerometer bias is
/// always estimated; `attitude_coupling_time` has no meaning, the coupling being exact).
#[derive(Debug, Clone)]
pub struct CoupledFilter<T: Real = f64> {
    attitude_config: AttitudeConfig,
    position_config: PositionConfig,
    /// NIS thresholds per [`Aiding`].
    gates: [T; 4],
    /// Whether GPS position fixes its height too (not while the barometer is the reference).
    gps_vertical: bool,
    attitude: Option<NominalAttitude<T>>,
    position: Option<NominalPosition<T>>,
    /// Covariance of `x`; the `δv, δp, δb_a` rows and columns are zero until the first fix.
    p: Cov<T>,
    p_time: f64,
    /// Gyro intervals not yet applied to `p`: `(Σ ω̄ Δt, Σ Δt)`.
    pending: (Vector3<T>, T),
    /// Bias-corrected specific force of the accelerometer samples since the last covariance
    /// step, summed, and their count; the clipped axes among them (bits 0–2).
    force: (Vector3<T>, u32, u8),
    /// The latest accelerometer sample's bias-corrected force (held across empty steps).
    held_force: Vector3<T>,
    last_gyro: Option<(f64, Vector3<T>)>,
    last_accel: Option<(f64, Vector3<T>)>,
    pending_tilt: Option<(f64, T, T)>,
    /// Variance [rad²] beyond the inclinometers' own of the tilt an initialisation takes
    /// ([`Self::set_alignment_variance`]).
    alignment_variance: f64,
    /// The acceleration that tilt is compensated by ([`Self::set_alignment_acceleration`]).
    alignment_acceleration: Option<Vector3<T>>,
    pending_yaw: Option<(f64, T)>,
    last_velocity: Option<(f64, Vector3<T>)>,
    last_aiding_t: [f64; 4],
    rejected_since: [Option<f64>; 4],
    /// The next fix resets position and velocity (after an attitude reset or an IMU gap),
    /// reported so.
    awaiting_reset: Option<ResetKind>,
    /// After an IMU gap: the next inclinometer and compass readings re-initialise the attitude.
    awaiting_aiding: bool,
    clipped_since_update: u8,
    last_reset: Option<(ResetKind, f64)>,
    last_report: UpdateReport,
    /// Counters of the inclinometer updates.
    pub inclinometer_counters: SensorCounters,
    /// Counters of the compass updates.
    pub compass_counters: SensorCounters,
    /// Counters of the GPS position updates.
    pub gps_counters: SensorCounters,
    /// Counters of the GPS velocity updates.
    pub gps_velocity_counters: SensorCounters,
}

impl<T: Real> CoupledFilter<T> {
    /// A filter that initialises its attitude from the first inclinometer and compass
    /// readings and its position and velocity from the first GPS fix after that.
    pub fn new(attitude: AttitudeConfig, position: PositionConfig) -> Result<Self> {
        attitude.validate()?;
        position.validate()?;
        let p = attitude.gate_probability;
        let q = position.gate_probability;
        Ok(Self {
            gps_vertical: true,
            gates: [
                T::of(sensor_gate(attitude.inclinometer_gate, p, 2)),
                T::of(sensor_gate(attitude.compass_gate, p, 1)),
                T::of(sensor_gate(position.gps_gate, q, 3)),
                T::of(sensor_gate(position.gps_velocity_gate, q, 3)),
            ],
            attitude_config: attitude,
            position_config: position,
            attitude: None,
            position: None,
            p: Cov::zeros(),
            p_time: f64::NEG_INFINITY,
            pending: (Vector3::zeros(), T::zero()),
            force: (Vector3::zeros(), 0, 0),
            held_force: Vector3::zeros(),
            last_gyro: None,
            last_accel: None,
            pending_tilt: None,
            alignment_variance: 0.0,
            alignment_acceleration: None,
            pending_yaw: None,
            last_velocity: None,
            last_aiding_t: [f64::NEG_INFINITY; 4],
            rejected_since: [None; 4],
            awaiting_reset: None,
            awaiting_aiding: false,
            clipped_since_update: 0,
            last_reset: None,
            last_report: UpdateReport::default(),
            inclinometer_counters: SensorCounters::default(),
            compass_counters: SensorCounters::default(),
            gps_counters: SensorCounters::default(),
            gps_velocity_counters: SensorCounters::default(),
        })
    }

    /// Whether the attitude has been initialised.
    pub fn is_initialised(&self) -> bool {
        self.attitude.is_some()
    }

    /// The nominal attitude and gyro bias, once initialised.
    pub fn attitude(&self) -> Option<&NominalAttitude<T>> {
        self.attitude.as_ref()
    }

    /// The nominal velocity, position and accelerometer bias, once the first fix arrived.
    pub fn position(&self) -> Option<&NominalPosition<T>> {
        self.position.as_ref()
    }

    /// Covariance of `[δθ, δv, δp, δb_g, δb_a]`, at [`Self::covariance_time`].
    pub fn covariance(&self) -> &Cov<T> {
        &self.p
    }

    /// Time the covariance describes [s]: the attitude's, or up to one covariance period
    /// before it.
    pub fn covariance_time(&self) -> Option<f64> {
        self.attitude.map(|_| self.p_time)
    }

    /// Whether state and covariance are finite with non-negative variances.
    pub fn is_healthy(&self) -> bool {
        let attitude = self
            .attitude
            .is_none_or(|n| (n.q.coords.sum() + n.bias.sum()).is_finite());
        let position = self
            .position
            .is_none_or(|n| (n.position + n.velocity + n.accel_bias).sum().is_finite());
        // The covariance only when it has just changed (no interval waits to be applied to
        // it), as the cascade's filters: in between it is what was last checked.
        attitude && position && (self.pending.1 != T::zero() || is_healthy_covariance(&self.p))
    }

    /// The most recent reset: why, and the time of the measurement that made it.
    pub fn last_reset(&self) -> Option<(ResetKind, f64)> {
        self.last_reset
    }

    /// Report of the most recent measurement update.
    pub fn last_report(&self) -> &UpdateReport {
        &self.last_report
    }

    /// Time of the first rejection of the current unbroken run of rejections, per sensor
    /// (inclinometers, compass, GPS position, GPS velocity).
    pub fn rejected_since(&self) -> [Option<f64>; 4] {
        self.rejected_since
    }

    /// Restarts after an IMU gap ending with the gyro sample `gyro` at `t`, as the cascade:
    /// nothing is integrated across the gap; the attitude becomes uninformative (π² rad² per
    /// axis, uncorrelated) until the next inclinometer and compass readings re-initialise it
    /// ([`ResetKind::ImuGap`]), and the next fix after that resets position and velocity.
    pub fn restart_after_gap_gyro(&mut self, t: f64, gyro: &[T; 3]) -> Result<()> {
        finite("gyro.t", t)?;
        finite3("gyro", gyro)?;
        let Some(a) = self.attitude.as_mut() else {
            return self.propagate_gyro(t, gyro);
        };
        a.skip_to(t, gyro);
        self.pending = (Vector3::zeros(), T::zero());
        self.force = (Vector3::zeros(), 0, 0);
        self.p_time = t;
        clear(&mut self.p, TH);
        let pi2 = T::pi() * T::pi();
        set3(&mut self.p, TH, TH, &(Matrix3::identity() * pi2));
        self.awaiting_aiding = true;
        self.pending_tilt = None;
        self.pending_yaw = None;
        if self.position.is_some() && self.awaiting_reset.is_none() {
            self.awaiting_reset = Some(ResetKind::ImuGap);
        }
        Ok(())
    }

    /// Restarts the velocity and position integration after an IMU gap ending with the
    /// accelerometer sample `accel` at `t`: not integrated across the gap; the next fix
    /// resets them ([`ResetKind::ImuGap`]).
    pub fn restart_after_gap_accel(&mut self, t: f64, accel: &[T; 3]) -> Result<()> {
        finite("accel.t", t)?;
        finite3("accel", accel)?;
        let (Some(n), Some(a)) = (self.position.as_mut(), self.attitude) else {
            return self.propagate_accel(t, accel, 0);
        };
        let f = Vector3::from(*accel);
        n.skip_to(t, &f, &a.q);
        self.last_accel = Some((t, f));
        if self.awaiting_reset.is_none() {
            self.awaiting_reset = Some(ResetKind::ImuGap);
        }
        Ok(())
    }

    /// Propagates the attitude with a gyro sample [rad/s] at `t` (paper eqs. 8–9); the
    /// covariance steps once `covariance_period` has been gathered, as the cascade's.
    pub fn propagate_gyro(&mut self, t: f64, gyro: &[T; 3]) -> Result<()> {
        time("gyro.t", t)?;
        within_limit(
            "gyro",
            gyro,
            T::of(self.attitude_config.max_gyro_rate),
            "max_gyro_rate",
        )?;
        let Some(nominal) = self.attitude.as_mut() else {
            if let Some((t_prev, _)) = self.last_gyro {
                time_after("gyro.t", t, t_prev)?;
            }
            self.last_gyro = Some((t, Vector3::from(*gyro)));
            return Ok(());
        };
        let (omega, dt) = nominal.integrate_gyro(t, gyro)?;
        self.pending.0 += omega * dt;
        self.pending.1 += dt;
        if self.pending.1 >= T::of(0.75 * self.attitude_config.covariance_period) {
            self.flush_covariance();
        }
        Ok(())
    }

    /// Propagates velocity and position with a body specific-force sample [m/s²] at `t`,
    /// rotated with the current attitude; `clipped` flags the axes that clipped (bits 0–2):
    /// their noise is [`PositionConfig::clipped_accel_sigma`] per sample over the covariance
    /// step, and their bias is not learnt from the next GPS update (as the cascade).
    pub fn propagate_accel(&mut self, t: f64, accel: &[T; 3], clipped: u8) -> Result<()> {
        time("accel.t", t)?;
        let limit = T::of(self.position_config.max_specific_force);
        within_limit("accel", accel, limit, "max_specific_force")?;
        if let Some((t_prev, _)) = self.last_accel {
            time_after("accel.t", t, t_prev)?;
        }
        let f = Vector3::from(*accel);
        self.last_accel = Some((t, f));
        let Some(q) = self.attitude.map(|a| a.q) else {
            return Ok(());
        };
        let Some(nominal) = self.position.as_mut() else {
            self.held_force = f;
            return Ok(());
        };
        nominal.integrate_accel(t, accel, &q)?;
        let fb = f - nominal.accel_bias;
        self.held_force = fb;
        self.force.0 += fb;
        self.force.1 += 1;
        self.force.2 |= clipped & 0b111;
        self.clipped_since_update |= clipped & 0b111;
        Ok(())
    }

    /// Moves the state to `t` as an update at `t` would: the rate interpolated towards an
    /// announced next gyro sample, else held; the acceleration held. The covariance steps
    /// only once a covariance period has gathered (as at a gyro sample): an update meets the
    /// covariance of up to that long before, as PX4 EKF2's fusion meets the covariance of its
    /// last prediction. Stepping it at every update would double the filter's cost at 50 Hz
    /// aiding on a 200 Hz IMU, for a reordering of under 10 ms of propagation.
    pub fn advance_to(&mut self, t: f64) {
        if let Some(a) = self.attitude.as_mut() {
            let (omega, dt) = a.extrapolate_to(t);
            self.pending.0 += omega * dt;
            self.pending.1 += dt;
            if let Some(n) = self.position.as_mut() {
                n.extrapolate_to(t);
            }
            if self.pending.1 >= T::of(0.75 * self.attitude_config.covariance_period) {
                self.flush_covariance();
            }
        }
    }

    /// Announces the next gyro sample, as [`crate::AttitudeFilter::set_next_gyro`].
    pub fn set_next_gyro(&mut self, t: f64, gyro: &[T; 3]) {
        if let Some(a) = self.attitude.as_mut() {
            a.set_next_gyro(t, gyro);
        }
    }

    /// `P ← Φ P Φᵀ + Q_d` over the gathered interval, at its mean rate and force.
    pub fn flush_covariance(&mut self) {
        let (omega_dt, dt) = self.pending;
        self.pending = (Vector3::zeros(), T::zero());
        let Some(a) = self.attitude else {
            return;
        };
        if dt > T::zero() {
            let (sum, n, clipped) = core::mem::take(&mut self.force);
            let force = if n > 0 {
                sum / T::of(f64::from(n))
            } else {
                self.held_force
            };
            let r = *a.q.to_rotation_matrix().matrix();
            let step = Step {
                omega: omega_dt / dt,
                force,
                rotation: r,
                dt,
                clipped,
                samples: n.max(1),
            };
            self.propagate_covariance(&step);
        }
        self.p_time = a.t;
    }

    fn propagate_covariance(&mut self, s: &Step<T>) {
        let blocks = transition_blocks(&self.attitude_config.gyro, &s.omega, s.dt);
        if self.position.is_none() {
            // Attitude and gyro bias only: the other blocks are not yet defined.
            let mut pa = SMatrix::<T, 6, 6>::zeros();
            copy_attitude_blocks(&self.p, &mut pa);
            crate::gyro::propagate_covariance(&mut pa, &blocks);
            paste_attitude_blocks(&pa, &mut self.p);
            return;
        }
        let d = Discrete::new(&self.attitude_config, &self.position_config, s, &blocks);
        d.propagate(&mut self.p);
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

    /// Inclinometer update with roll and pitch [rad] at `t` (2 dof).
    pub fn update_inclinometers(&mut self, t: f64, roll: T, pitch: T) -> Result<UpdateReport> {
        self.aiding_time(Aiding::Inclinometer, "inclinometer.t", t)?;
        finite("inclinometer.roll", roll.to_f64())?;
        finite("inclinometer.pitch", pitch.to_f64())?;
        if self.attitude.is_none() || self.awaiting_aiding {
            self.pending_tilt = Some((t, roll, pitch));
            return Ok(self.try_initialise(Aiding::Inclinometer, 2));
        }
        let s = T::of(self.attitude_config.inclinometer_sigma);
        let report = self.update_euler::<2>(
            Aiding::Inclinometer,
            t,
            [EulerAxis::Roll, EulerAxis::Pitch],
            [roll, pitch],
            s,
        );
        Ok(self.recovery(
            Aiding::Inclinometer,
            t,
            &[(EulerAxis::Roll, roll), (EulerAxis::Pitch, pitch)],
            report,
        ))
    }

    /// Compass update with heading `yaw` [rad] at `t` (1 dof).
    pub fn update_compass(&mut self, t: f64, yaw: T) -> Result<UpdateReport> {
        self.aiding_time(Aiding::Compass, "compass.t", t)?;
        finite("compass.yaw", yaw.to_f64())?;
        if self.attitude.is_none() || self.awaiting_aiding {
            self.pending_yaw = Some((t, yaw));
            return Ok(self.try_initialise(Aiding::Compass, 1));
        }
        let s = T::of(self.attitude_config.compass_sigma);
        let report = self.update_euler::<1>(Aiding::Compass, t, [EulerAxis::Yaw], [yaw], s);
        Ok(self.recovery(Aiding::Compass, t, &[(EulerAxis::Yaw, yaw)], report))
    }

    /// GPS position update, NED [m] at `t` (3 dof); the first after the attitude starts the
    /// position and velocity.
    pub fn update_gps(&mut self, t: f64, ned: &[T; 3]) -> Result<UpdateReport> {
        self.aiding_time(Aiding::Gps, "gps.t", t)?;
        finite3("gps", ned)?;
        let z = Vector3::from(*ned);
        if self.attitude.is_none() || self.awaiting_aiding {
            return Ok(self.unprocessed(Aiding::Gps, UpdateOutcome::NotInitialised, 3));
        }
        if self.position.is_none() || self.awaiting_reset.is_some() {
            let reset = self.position.is_some().then(|| self.awaiting_reset.take());
            self.start_position(t, z);
            let outcome = match reset.flatten() {
                Some(kind) => {
                    self.last_reset = Some((kind, t));
                    UpdateOutcome::Reset
                }
                None => UpdateOutcome::NotInitialised,
            };
            return Ok(self.unprocessed(Aiding::Gps, outcome, 3));
        }
        self.advance_to(t);
        let y = z - self.position.map_or(z, |n| n.position);
        let c = &self.position_config;
        let (h2, v2) = (
            c.gps_sigma * c.gps_sigma,
            c.gps_vertical_sigma * c.gps_vertical_sigma,
        );
        let r = Vector3::new(T::of(h2), T::of(h2), T::of(v2));
        let report = self.update_direct(Aiding::Gps, P, &y, &r);
        Ok(self.gps_recovery(t, z, report))
    }

    /// GPS velocity update, NED [m/s] at `t` (3 dof); remembered before the first fix.
    pub fn update_gps_velocity(&mut self, t: f64, velocity: &[T; 3]) -> Result<UpdateReport> {
        self.aiding_time(Aiding::GpsVelocity, "gps_velocity.t", t)?;
        finite3("gps_velocity", velocity)?;
        let z = Vector3::from(*velocity);
        self.last_velocity = Some((t, z));
        if self.position.is_none() || self.awaiting_reset.is_some() {
            return Ok(self.unprocessed(Aiding::GpsVelocity, UpdateOutcome::NotInitialised, 3));
        }
        self.advance_to(t);
        let y = z - self.position.map_or(z, |n| n.velocity);
        let s = self.position_config.gps_velocity_sigma;
        let report = self.update_direct(Aiding::GpsVelocity, V, &y, &Vector3::repeat(T::of(s * s)));
        // Its rejection streak is tracked and reported; GPS velocity alone never resets.
        let since = &mut self.rejected_since[Aiding::GpsVelocity as usize];
        kalman::rejection_streak_expired(since, report.outcome, t, 0.0);
        Ok(report)
    }

    fn unprocessed(&mut self, sensor: Aiding, outcome: UpdateOutcome, dof: u8) -> UpdateReport {
        self.counters(sensor).count(outcome);
        self.last_report = UpdateReport::unprocessed(outcome, dof);
        self.last_report
    }

    fn counters(&mut self, sensor: Aiding) -> &mut SensorCounters {
        match sensor {
            Aiding::Inclinometer => &mut self.inclinometer_counters,
            Aiding::Compass => &mut self.compass_counters,
            Aiding::Gps => &mut self.gps_counters,
            Aiding::GpsVelocity => &mut self.gps_velocity_counters,
        }
    }

    fn aiding_time(&mut self, sensor: Aiding, field: &'static str, t: f64) -> Result<()> {
        time(field, t)?;
        let slot = &mut self.last_aiding_t[sensor as usize];
        time_after(field, t, *slot)?;
        *slot = t;
        Ok(())
    }

    /// Update with `M` of the Euler angles selected by `axes`: `H = [W rows, 0, …]`, the
    /// Euler-rate matrix `W(φ, θ)` on `δθ` (as the cascade's attitude filter).
    fn update_euler<const M: usize>(
        &mut self,
        sensor: Aiding,
        t: f64,
        axes: [EulerAxis; M],
        z: [T; M],
        sigma: T,
    ) -> UpdateReport {
        self.advance_to(t);
        let Some(a) = self.attitude else {
            return self.unprocessed(sensor, UpdateOutcome::NotInitialised, M as u8);
        };
        let (euler, cos_pitch, w) = euler_with_jacobian(&a.q);
        let report = if cos_pitch < lit(MIN_COS_PITCH) {
            UpdateReport::unprocessed(UpdateOutcome::Singular, M as u8)
        } else {
            let mut h = SMatrix::<T, M, 3>::zeros();
            let mut y = SVector::<T, M>::zeros();
            for (i, &axis) in axes.iter().enumerate() {
                let axis = axis as usize;
                for j in 0..3 {
                    h[(i, j)] = w[(axis, j)];
                }
                y[i] = wrap_angle(z[i] - euler[axis]);
            }
            let r = SVector::<T, M>::repeat(sigma * sigma);
            let gate = self.gates[sensor as usize];
            let correction = kalman::update_sequential_block(&mut self.p, &h, TH, &r, &y, gate);
            if let Some(dx) = correction.dx {
                self.inject(&dx);
            }
            correction.report
        };
        self.counters(sensor).count(report.outcome);
        self.last_report = report;
        report
    }

    /// The down position and its variance at `t`: the prior of a barometer update; `None`
    /// before the first fix or while a reset waits for the next.
    pub fn height_prior(&mut self, t: f64) -> Option<crate::baro::HeightPrior<T>> {
        self.advance_to(t);
        self.flush_covariance();
        let n = self
            .position
            .as_ref()
            .filter(|_| self.awaiting_reset.is_none())?;
        Some(crate::baro::HeightPrior {
            down: n.position.z,
            variance: self.p[(P + 2, P + 2)],
        })
    }

    /// A scalar measurement of the down position (the barometer's, docs/EQUATIONS.md B3):
    /// innovation `y` [m], noise `r` [m²], NIS threshold `gate`; after [`Self::height_prior`]
    /// at the same time. The attitude is corrected through the position's correlations as by
    /// GPS, and frozen alike while its sensors are contested.
    pub fn update_down(&mut self, y: T, r: T, gate: T) -> UpdateReport {
        self.correct(
            true,
            P + 2,
            &SVector::<T, 1>::new(y),
            &SVector::<T, 1>::new(r),
            gate,
        )
    }

    /// Moves the down position by `d` [m], its covariance unchanged (the barometer's bias
    /// refined: the height it holds moves with it, crate::baro B4b).
    pub fn shift_down(&mut self, d: T) {
        if let Some(n) = self.position.as_mut() {
            n.position.z += d;
        }
    }

    /// Adds `variance` [m²] to the down position's (the barometer's bias, when it stops being
    /// the height reference: its error stays in the height).
    pub fn inflate_down(&mut self, variance: T) {
        self.flush_covariance();
        self.p[(P + 2, P + 2)] += variance;
    }

    /// Whether GPS position fixes the height as well as north and east (the default); off
    /// while the barometer is the height reference (`crate::baro`).
    pub fn set_gps_vertical(&mut self, on: bool) {
        self.gps_vertical = on;
    }

    /// Update with a direct measurement of the 3-block at `offset` (`H = [0 … I … 0]`).
    fn update_direct(
        &mut self,
        sensor: Aiding,
        offset: usize,
        y: &Vector3<T>,
        r: &Vector3<T>,
    ) -> UpdateReport {
        let by_position = matches!(sensor, Aiding::Gps | Aiding::GpsVelocity);
        let gate = self.gates[sensor as usize];
        let report = if sensor == Aiding::Gps && !self.gps_vertical {
            // North and east only: the barometer holds the height (crate::baro).
            let c = &self.position_config;
            let gate = T::of(sensor_gate(c.gps_gate, c.gate_probability, 2));
            self.correct(
                by_position,
                offset,
                &y.fixed_rows::<2>(0).into_owned(),
                &r.fixed_rows::<2>(0).into_owned(),
                gate,
            )
        } else {
            self.correct(by_position, offset, y, r, gate)
        };
        self.counters(sensor).count(report.outcome);
        report
    }

    /// The update of a direct measurement of the `M` states from `offset` with diagonal noise
    /// `r`; `by_position` (GPS, the barometer): it corrects neither the attitude nor the
    /// biases while the attitude sensors are being rejected.
    fn correct<const M: usize>(
        &mut self,
        by_position: bool,
        offset: usize,
        y: &SVector<T, M>,
        r: &SVector<T, M>,
        gate: T,
    ) -> UpdateReport {
        let h = SMatrix::<T, M, M>::identity();
        // A clipped axis's bias is not learnt from the innovations it caused (as the cascade).
        let mut frozen = u32::from(core::mem::take(&mut self.clipped_since_update)) << BA;
        // While the inclinometers or the compass are being rejected the attitude is contested
        // and its error may be far beyond the linearisation GPS would correct it through
        // (`δv̇ = −R̂[f×]δθ` holds for small δθ): GPS then corrects neither the attitude nor
        // the biases (the accelerometer's is seen only through the attitude), until the
        // attitude sensor is accepted again or resets it. Without this a first compass
        // reading 0.3 rad off let GPS drag the tilt until the inclinometers were rejected
        // too, and one 90° off left a corrupt accelerometer bias after the yaw reset
        // (recovery_coupled.rs).
        let contested = self.rejected_since[Aiding::Inclinometer as usize].is_some()
            || self.rejected_since[Aiding::Compass as usize].is_some();
        if contested && by_position {
            frozen |= (0b111 << TH) | (0b111 << BG) | (0b111 << BA);
        }
        let correction =
            kalman::update_sequential_block_frozen(&mut self.p, &h, offset, r, y, gate, frozen);
        if let Some(dx) = correction.dx {
            self.inject(&dx);
        }
        self.last_report = correction.report;
        correction.report
    }

    /// Injects `δx` into the nominal state and resets the error: `P ← G P Gᵀ` with
    /// `G = I − ½[δθ×]` on the attitude block (Solà 2017 eq. 287), identity elsewhere. The
    /// held acceleration is re-rotated with the attitude correction.
    fn inject(&mut self, dx: &State<T>) {
        let dtheta = dx.fixed_rows::<3>(TH).into_owned();
        if let Some(a) = self.attitude.as_mut() {
            let before = a.q;
            a.q = Quat::new_normalize(*(a.q * exp_local(&dtheta)).quaternion());
            a.bias += dx.fixed_rows::<3>(BG);
            if let Some(n) = self.position.as_mut() {
                n.velocity += dx.fixed_rows::<3>(V);
                n.position += dx.fixed_rows::<3>(P);
                n.accel_bias += dx.fixed_rows::<3>(BA);
                n.rotate_held_acceleration(&(a.q * before.inverse()));
            }
        }
        // G is the identity but for its attitude block: `A ← G A Gᵀ` for that block, `B ← G B`
        // for its rows (and their transposes), nothing else changes.
        let g = Matrix3::identity() - skew(&dtheta) * lit::<T>(0.5);
        let a = g * self.p.fixed_view::<3, 3>(TH, TH) * g.transpose();
        let rest = g * self.p.fixed_view::<3, 12>(TH, 3);
        self.p
            .fixed_view_mut::<3, 3>(TH, TH)
            .copy_from(&((a + a.transpose()) * lit::<T>(0.5)));
        self.p.fixed_view_mut::<3, 12>(TH, 3).copy_from(&rest);
        self.p
            .fixed_view_mut::<12, 3>(3, TH)
            .copy_from(&rest.transpose());
    }

    /// Starts the attitude from the latest roll/pitch and yaw once both have arrived, as the
    /// cascade's attitude filter (the older reading carried to the newer one's time with the
    /// Euler rates of the latest gyro sample; `P_θ = W⁻¹ diag(σ²) W⁻ᵀ`).
    fn try_initialise(&mut self, sensor: Aiding, dof: u8) -> UpdateReport {
        let (Some((t_tilt, roll, pitch)), Some((t_yaw, yaw))) =
            (self.pending_tilt, self.pending_yaw)
        else {
            return self.unprocessed(sensor, UpdateOutcome::NotInitialised, dof);
        };
        let bias = self.attitude.map_or_else(
            || Vector3::from(crate::scalar::array3(&self.attitude_config.initial_bias)),
            |a| a.bias,
        );
        let held = (self.attitude.and_then(|a| a.last_gyro()))
            .or(self.last_gyro)
            .map(|(_, w)| w - bias);
        let [roll, pitch] = match self.alignment_acceleration {
            Some(a) => crate::tilt::aligned_tilt([roll, pitch], yaw, &a),
            None => [roll, pitch],
        };
        let (t0, q0) = initial_attitude((t_tilt, roll, pitch), (t_yaw, yaw), held);
        let aligned = AttitudeConfig {
            inclinometer_sigma: libm::sqrt(
                self.attitude_config.inclinometer_sigma * self.attitude_config.inclinometer_sigma
                    + self.alignment_variance,
            ),
            ..self.attitude_config
        };
        let pa = initial_covariance(&aligned, &q0);
        if let Some(a) = self.attitude.as_mut() {
            // Re-initialisation after an IMU gap: the biases and their covariance carry on.
            a.extrapolate_to(t0);
            a.q = q0;
            clear(&mut self.p, TH);
            set3(
                &mut self.p,
                TH,
                TH,
                &pa.fixed_view::<3, 3>(0, 0).into_owned(),
            );
            self.awaiting_aiding = false;
            self.last_reset = Some((ResetKind::ImuGap, t0));
            return self.unprocessed(sensor, UpdateOutcome::Reset, dof);
        }
        self.p = Cov::zeros();
        paste_attitude_blocks(&pa, &mut self.p);
        self.p_time = t0;
        self.attitude = Some(NominalAttitude::new(
            t0,
            q0,
            bias,
            self.last_gyro,
            self.attitude_config.integrator,
        ));
        self.unprocessed(sensor, UpdateOutcome::NotInitialised, dof)
    }

    /// Position from the fix `z` at `t`, velocity from a GPS velocity of the same time, else
    /// the configured prior at a first start, else unknown ([`UNKNOWN_VELOCITY_SIGMA`]: the
    /// next fixes set it); their covariance blocks from those sources, uncorrelated with the
    /// rest. A restart keeps the other states and their variances.
    fn start_position(&mut self, t: f64, z: Vector3<T>) {
        let c = self.position_config;
        let first = self.position.is_none();
        let (velocity, sigma) = match self
            .last_velocity
            .filter(|(tv, _)| libm::fabs(t - tv) <= MAX_PAIRING)
        {
            Some((_, v)) => (v, c.gps_velocity_sigma),
            None if first && c.initial_velocity_source == VelocitySource::Prior => (
                Vector3::from(crate::scalar::array3(&c.initial_velocity)),
                c.initial_velocity_sigma,
            ),
            None => (Vector3::zeros(), UNKNOWN_VELOCITY_SIGMA),
        };
        self.advance_to(t);
        let q = self.attitude.map_or(Quat::identity(), |a| a.q);
        match self.position.as_mut() {
            Some(n) => {
                n.position = z;
                n.velocity = velocity;
            }
            None => {
                let held = self
                    .last_accel
                    .map(|(ta, f)| (ta, q * f + gravity_ned::<T>()));
                self.position = Some(NominalPosition::new(t, z, velocity, held));
                let sb = T::of(c.initial_accel_bias_sigma * c.initial_accel_bias_sigma);
                clear(&mut self.p, BA);
                set3(&mut self.p, BA, BA, &(Matrix3::identity() * sb));
            }
        }
        clear(&mut self.p, V);
        clear(&mut self.p, P);
        let (h2, v2) = (
            c.gps_sigma * c.gps_sigma,
            c.gps_vertical_sigma * c.gps_vertical_sigma,
        );
        set3(
            &mut self.p,
            P,
            P,
            &Matrix3::from_diagonal(&Vector3::new(T::of(h2), T::of(h2), T::of(v2))),
        );
        set3(
            &mut self.p,
            V,
            V,
            &(Matrix3::identity() * T::of(sigma * sigma)),
        );
        self.force = (Vector3::zeros(), 0, 0);
        self.rejected_since[Aiding::Gps as usize] = None;
    }

    /// Tracks unbroken GPS rejection; after `gps_reset_timeout` resets position and velocity
    /// to GPS (as the cascade).
    fn gps_recovery(&mut self, t: f64, z: Vector3<T>, report: UpdateReport) -> UpdateReport {
        let timeout = self.position_config.gps_reset_timeout;
        let since = &mut self.rejected_since[Aiding::Gps as usize];
        if !kalman::rejection_streak_expired(since, report.outcome, t, timeout) {
            return report;
        }
        self.start_position(t, z);
        self.last_reset = Some((ResetKind::GpsRejected, t));
        self.gps_counters.rejection_became_reset();
        self.last_report = UpdateReport {
            outcome: UpdateOutcome::Reset,
            ..report
        };
        self.last_report
    }

    /// Tracks unbroken rejection of an attitude sensor; after its timeout resets the angles
    /// it measures to the reading (as the cascade), and has the next fix reset position and
    /// velocity, which were integrated with the wrong attitude.
    fn recovery(
        &mut self,
        sensor: Aiding,
        t: f64,
        set: &[(EulerAxis, T)],
        report: UpdateReport,
    ) -> UpdateReport {
        let (timeout, kind) = match sensor {
            Aiding::Compass => (
                self.attitude_config.compass_reset_timeout,
                ResetKind::CompassRejected,
            ),
            _ => (
                self.attitude_config.inclinometer_reset_timeout,
                ResetKind::InclinometerRejected,
            ),
        };
        let since = &mut self.rejected_since[sensor as usize];
        if !kalman::rejection_streak_expired(since, report.outcome, t, timeout) {
            return report;
        }
        let uncompensated = sensor == Aiding::Inclinometer
            && self.attitude_config.inclinometer_model == InclinometerModel::SpecificForce;
        match (uncompensated, self.attitude.as_ref()) {
            // A specific-force reading reaches this filter only uncompensated: it may hold the
            // acceleration it could not remove, so it never moves the state (the cascade's
            // rule, docs/EQUATIONS.md T7); the tilt's covariance covers the residual instead.
            (true, Some(a)) => {
                let [roll, pitch, _] = to_euler(&a.q);
                let s2 = self.attitude_config.inclinometer_sigma
                    * self.attitude_config.inclinometer_sigma;
                let y = report.innovation;
                inflate_euler_angles(
                    &mut self.p,
                    (roll, pitch),
                    &[
                        (EulerAxis::Roll, T::of(y[0] * y[0] + s2)),
                        (EulerAxis::Pitch, T::of(y[1] * y[1] + s2)),
                    ],
                );
                self.last_reset = Some((ResetKind::TiltInflated, t));
            }
            _ => {
                self.reset_angles(set);
                self.last_reset = Some((kind, t));
                if self.position.is_some() {
                    self.awaiting_reset = Some(ResetKind::FollowingAttitude);
                }
            }
        }
        self.counters(sensor).rejection_became_reset();
        self.last_report = UpdateReport {
            outcome: UpdateOutcome::Reset,
            ..report
        };
        self.last_report
    }

    /// Sets the Euler angles `(axis, value)` given, each with its sensor's variance and no
    /// correlation to the rest, as the cascade's attitude filter does.
    fn reset_angles(&mut self, set_angles: &[(EulerAxis, T)]) {
        if let Some(a) = self.attitude.as_mut() {
            reset_euler_angles(&self.attitude_config, &mut a.q, &mut self.p, set_angles);
        }
    }
}

/// One covariance step's inputs.
struct Step<T: Real = f64> {
    omega: Vector3<T>,
    force: Vector3<T>,
    rotation: Matrix3<T>,
    dt: T,
    clipped: u8,
    samples: u32,
}

/// The non-trivial blocks of `Φ` and `Q_d` of one covariance step (the bias rows of `Φ` are
/// the identity's; `Q_d` blocks not named are zero).
///
/// `Φ`: `θθ = Θ`, `θb_g = Ψ` (the gyro's closed form, Trawny & Roumeliotis 2005 eqs. 186–187);
/// `vθ = −R̂[f×]Δt`, `vb_g = R̂[f×]Δt²/2`, `vb_a = −R̂Δt`; `pθ = −R̂[f×]Δt²/2`, `pv = IΔt`,
/// `pb_g = R̂[f×]Δt³/6`, `pb_a = −R̂Δt²/2` (the double integrator of `δv̇`, exact to the first
/// order in the rotation over the step).
///
/// `Q_d`: the gyro's closed form (Trawny eqs. 198–201); the accelerometer's white noise `S`
/// (clipped axes added, as the cascade) and bias random walk `σ_ba` through the double
/// integrator, exact for a constant rotation (`vv = SΔt + σ_ba²Δt³/3`, `vp = SΔt²/2 +
/// σ_ba²Δt⁴/8`, `pp = SΔt³/3 + σ_ba²Δt⁵/20`, `b_ab_a = σ_ba²Δt`, `vb_a = −R̂σ_ba²Δt²/2`,
/// `pb_a = −R̂σ_ba²Δt³/6`); the gyro's white noise through the lever `L = R̂[f×]` into δv and
/// δp (`θv = σ_r²[f×]R̂ᵀΔt²/2`, `θp = σ_r²[f×]R̂ᵀΔt³/6`, and `σ_r² L Lᵀ` times `Δt³/3`,
/// `Δt⁴/8`, `Δt⁵/20` in `vv`, `vp`, `pp`). The rate random walk's share there, of order
/// `σ_w²Δt³|f|`, is dropped.
struct Discrete<T: Real = f64> {
    dt: T,
    #[cfg(test)]
    rotation: Matrix3<T>,
    #[cfg(test)]
    force: Vector3<T>,
    theta: Matrix3<T>,
    psi: Matrix3<T>,
    v_th: Matrix3<T>,
    v_bg: Matrix3<T>,
    v_ba: Matrix3<T>,
    q_tt: Matrix3<T>,
    q_tbg: Matrix3<T>,
    q_bgbg: T,
    q_tv: Matrix3<T>,
    q_tp: Matrix3<T>,
    q_vv: Matrix3<T>,
    q_vp: Matrix3<T>,
    q_pp: Matrix3<T>,
    q_vba: Matrix3<T>,
    q_pba: Matrix3<T>,
    q_baba: T,
}

impl<T: Real> Discrete<T> {
    fn new(
        ac: &AttitudeConfig,
        pc: &PositionConfig,
        s: &Step<T>,
        blocks: &crate::gyro::TransitionBlocks<T>,
    ) -> Self {
        let dt = s.dt;
        let r = &s.rotation;
        let fx = skew(&s.force);
        let rf = r * fx;
        let (dt2, dt3) = (dt * dt, dt * dt * dt);
        let (dt4, dt5) = (dt2 * dt2, dt2 * dt3);
        let mut sa = Matrix3::identity() * T::of(pc.accel_noise_density * pc.accel_noise_density);
        if s.clipped != 0 && pc.clipped_accel_sigma > 0.0 {
            let sample_dt = dt / T::of(f64::from(s.samples));
            let sc = T::of(pc.clipped_accel_sigma * pc.clipped_accel_sigma) * sample_dt;
            let extra = Matrix3::from_diagonal(&Vector3::from_fn(|k, _| {
                if s.clipped & (1 << k) != 0 {
                    sc
                } else {
                    T::zero()
                }
            }));
            sa += r * extra * r.transpose();
        }
        let sb = T::of(pc.accel_bias_random_walk_density * pc.accel_bias_random_walk_density);
        let sr = T::of(ac.gyro.rate_noise_density * ac.gyro.rate_noise_density);
        let lever = rf * rf.transpose() * sr;
        let lever_t = fx * r.transpose() * sr;
        let i3 = Matrix3::identity();
        Self {
            dt,
            #[cfg(test)]
            rotation: *r,
            #[cfg(test)]
            force: s.force,
            theta: blocks.theta,
            psi: blocks.psi,
            v_th: -rf * dt,
            v_bg: rf * (lit::<T>(0.5) * dt2),
            v_ba: -r * dt,
            q_tt: blocks.q11,
            q_tbg: blocks.q12,
            q_bgbg: blocks.q22,
            q_tv: lever_t * (lit::<T>(0.5) * dt2),
            q_tp: lever_t * (dt3 / lit::<T>(6.0)),
            q_vv: sa * dt + i3 * (sb * dt3 / lit::<T>(3.0)) + lever * (dt3 / lit::<T>(3.0)),
            q_vp: sa * (lit::<T>(0.5) * dt2)
                + i3 * (sb * dt4 / lit::<T>(8.0))
                + lever * (dt4 / lit::<T>(8.0)),
            q_pp: sa * (dt3 / lit::<T>(3.0))
                + i3 * (sb * dt5 / lit::<T>(20.0))
                + lever * (dt5 / lit::<T>(20.0)),
            q_vba: -r * (sb * lit::<T>(0.5) * dt2),
            q_pba: -r * (sb * dt3 / lit::<T>(6.0)),
            q_baba: sb * dt,
        }
    }

    /// `Q_d` block `(i, k)` (block indices: θ 0, v 1, p 2, b_g 3, b_a 4).
    fn q(&self, i: usize, k: usize) -> Matrix3<T> {
        let i3 = Matrix3::identity();
        match (i.min(k), i.max(k)) {
            (0, 0) => self.q_tt,
            (0, 1) => self.oriented(i, k, &self.q_tv),
            (0, 2) => self.oriented(i, k, &self.q_tp),
            (0, 3) => self.oriented(i, k, &self.q_tbg),
            (1, 1) => self.q_vv,
            (1, 2) => self.oriented(i, k, &self.q_vp),
            (1, 4) => self.oriented(i, k, &self.q_vba),
            (2, 2) => self.q_pp,
            (2, 4) => self.oriented(i, k, &self.q_pba),
            (3, 3) => i3 * self.q_bgbg,
            (4, 4) => i3 * self.q_baba,
            _ => Matrix3::zeros(),
        }
    }

    /// An upper block `b` = `(min, max)`, transposed for the lower triangle.
    fn oriented(&self, i: usize, k: usize, b: &Matrix3<T>) -> Matrix3<T> {
        if i <= k { *b } else { b.transpose() }
    }

    /// `Φ` and `Q_d` as dense matrices: the reference [`Self::propagate`] is tested against.
    #[cfg(test)]
    fn dense(&self) -> (Cov<T>, Cov<T>) {
        let mut phi = Cov::identity();
        set3(&mut phi, TH, TH, &self.theta);
        set3(&mut phi, TH, BG, &self.psi);
        set3(&mut phi, V, TH, &self.v_th);
        set3(&mut phi, V, BG, &self.v_bg);
        set3(&mut phi, V, BA, &self.v_ba);
        // The p row as the paragraph above writes it, not as `propagate` shares its products.
        let s = self.rotation * skew(&self.force);
        let (dt2, dt3) = (self.dt * self.dt, self.dt * self.dt * self.dt);
        set3(&mut phi, P, TH, &(-s * (lit::<T>(0.5) * dt2)));
        set3(&mut phi, P, V, &(Matrix3::identity() * self.dt));
        set3(&mut phi, P, BG, &(s * (dt3 / lit::<T>(6.0))));
        set3(&mut phi, P, BA, &(-self.rotation * (lit::<T>(0.5) * dt2)));
        let mut q = Cov::zeros();
        for i in 0..5 {
            for k in 0..5 {
                set3(&mut q, 3 * i, 3 * k, &self.q(i, k));
            }
        }
        (phi, q)
    }

    /// `P ← Φ P Φᵀ + Q_d` by 3×3 blocks: `M = ΦP` needs only the θ, v and p rows (the bias
    /// rows of `Φ` are the identity's), and `MΦᵀ` only its upper block triangle. The p row
    /// of `Φ` is `Δt` times the v row's terms, halved or thirded (`pθ = vθΔt/2`,
    /// `pb_g = vb_gΔt/3`, `pb_a = vb_aΔt/2`), so the two share their products: 40 3×3
    /// products instead of the dense form's 250.
    fn propagate(&self, p: &mut Cov<T>) {
        let b = |p: &Cov<T>, i: usize, j: usize| get3(p, 3 * i, 3 * j);
        let dt = self.dt;
        // Rows θ, v, p of M, one column block j at a time.
        let mut m = [[Matrix3::zeros(); 5]; 3];
        let [mt, mv, mp] = &mut m;
        let rows = mt.iter_mut().zip(mv.iter_mut()).zip(mp.iter_mut());
        for (j, ((mt, mv), mp)) in rows.enumerate() {
            let (pt, pv, pp, pg, pa) = (b(p, 0, j), b(p, 1, j), b(p, 2, j), b(p, 3, j), b(p, 4, j));
            let (x, y, z) = (self.v_th * pt, self.v_bg * pg, self.v_ba * pa);
            *mt = self.theta * pt + self.psi * pg;
            *mv = x + pv + y + z;
            *mp = pp + (pv + (x + z) * lit::<T>(0.5) + y * (T::one() / lit::<T>(3.0))) * dt;
        }
        let (theta_t, psi_t) = (self.theta.transpose(), self.psi.transpose());
        let (v_th_t, v_bg_t, v_ba_t) = (
            self.v_th.transpose(),
            self.v_bg.transpose(),
            self.v_ba.transpose(),
        );
        let write = |p: &mut Cov<T>, i: usize, k: usize, n: Matrix3<T>| {
            if i == k {
                set3(p, 3 * i, 3 * i, &((n + n.transpose()) * lit::<T>(0.5)));
            } else {
                set3(p, 3 * i, 3 * k, &n);
                set3(p, 3 * k, 3 * i, &n.transpose());
            }
        };
        // The bias blocks first: they read P's bias rows, which the rows below do not change.
        for (i, k) in [(3, 3), (3, 4), (4, 4)] {
            let n = b(p, i, k) + self.q(i, k);
            write(p, i, k, n);
        }
        for (i, mi) in m.iter().enumerate() {
            // Only the upper block triangle (k ≥ i): the θ column for the θ row alone.
            if i == 0 {
                write(p, 0, 0, mi[0] * theta_t + mi[3] * psi_t + self.q(0, 0));
            }
            let (x, y, z) = (mi[0] * v_th_t, mi[3] * v_bg_t, mi[4] * v_ba_t);
            if i <= 1 {
                write(p, i, 1, x + mi[1] + y + z + self.q(i, 1));
            }
            let column_p =
                mi[2] + (mi[1] + (x + z) * lit::<T>(0.5) + y * (T::one() / lit::<T>(3.0))) * dt;
            write(p, i, 2, column_p + self.q(i, 2));
            write(p, i, 3, mi[3] + self.q(i, 3));
            write(p, i, 4, mi[4] + self.q(i, 4));
        }
    }
}

/// Zeroes the rows and columns of the 3-block at `i`.
fn clear<T: Real>(m: &mut Cov<T>, i: usize) {
    for k in i..i + 3 {
        for j in 0..STATES {
            if let Some(x) = m.get_mut((k, j)) {
                *x = T::zero();
            }
            if let Some(x) = m.get_mut((j, k)) {
                *x = T::zero();
            }
        }
    }
}

/// The `[δθ, δb_g]` covariance out of the 15-state one.
fn copy_attitude_blocks<T: Real>(p: &Cov<T>, pa: &mut SMatrix<T, 6, 6>) {
    for (i, &a) in [TH, BG].iter().enumerate() {
        for (j, &b) in [TH, BG].iter().enumerate() {
            set3(pa, 3 * i, 3 * j, &get3(p, a, b));
        }
    }
}

/// The `[δθ, δb_g]` covariance into the 15-state one.
fn paste_attitude_blocks<T: Real>(pa: &SMatrix<T, 6, 6>, p: &mut Cov<T>) {
    for (i, &a) in [TH, BG].iter().enumerate() {
        for (j, &b) in [TH, BG].iter().enumerate() {
            set3(p, a, b, &get3(pa, 3 * i, 3 * j));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::from_euler;

    #[test]
    fn block_propagation_equals_the_dense_product() {
        let ac = AttitudeConfig::paper();
        let pc = PositionConfig {
            accel_bias_random_walk_density: 0.02,
            ..PositionConfig::paper()
        };
        let l = Cov::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 }
        });
        let p0 = l * l.transpose();
        let q = from_euler(0.3, -0.2, 1.1);
        for (clipped, dt) in [(0, 0.01), (0b101, 0.02)] {
            let step = Step {
                omega: Vector3::new(0.3, -0.8, 0.52),
                force: Vector3::new(1.5, -0.7, -9.6),
                rotation: *q.to_rotation_matrix().matrix(),
                dt,
                clipped,
                samples: 2,
            };
            let blocks = transition_blocks(&ac.gyro, &step.omega, dt);
            let d = Discrete::new(&ac, &pc, &step, &blocks);
            let (phi, qd) = d.dense();
            let dense = phi * p0 * phi.transpose() + qd;
            let mut fast = p0;
            d.propagate(&mut fast);
            assert!(
                (fast - dense).norm() < 1e-13 * dense.norm(),
                "{}",
                (fast - dense).norm()
            );
            assert!((qd - qd.transpose()).norm() < 1e-15 * qd.norm());
        }
    }
}
