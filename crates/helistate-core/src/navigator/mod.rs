//! The Navigator: both filters, and dead reckoning beside them, fed from one stream of
//! samples of any mix of rates, each aiding sensor with its own delay.
//!
//! Delayed fusion (docs/DESIGN.md §4.4), in the manner of PX4 EKF2 and ArduPilot's EKF3: the
//! filters run at a *fusion horizon* that lags the newest IMU sample by the largest
//! configured delay. IMU samples wait in a ring buffer, aiding samples in a queue sorted by
//! their time of validity (time stamp minus the sensor's delay); everything up to the horizon
//! is released in time order, so each measurement meets the state of its own time. An
//! *output predictor* carries the horizon state forward through the buffered IMU samples to
//! give the current-time attitude, velocity and position at every IMU sample. With every
//! delay 0 the horizon is the newest sample and the output is the filters' own state.
//!
//! Within the released stream the attitude filter always runs first, so the position filter
//! rotates each accelerometer sample with the freshest attitude.

pub mod batch;
pub mod buffer;
pub mod output;
#[cfg(feature = "serde")]
pub mod schema;

use crate::attitude::{AttitudeConfig, AttitudeFilter, NominalAttitude};
use crate::baro::BaroHeight;
use crate::block;
use crate::coupled::CoupledFilter;
use crate::error::{
    Error, ErrorKind, Result, finite, finite3, non_negative, time, time_after, within, within_limit,
};
use crate::kalman::{ResetKind, SensorCounters, UpdateOutcome, UpdateReport};
use crate::position::{NominalPosition, PositionConfig, PositionFilter};
use crate::scalar::Real;
use crate::tilt::{InclinometerModel, TiltCompensation, VelocitySource};
use buffer::{Ordered, Ring, SortedQueue};
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};
pub use output::Output;
use output::Predictor;

/// Largest sensor delay accepted [s].
pub const MAX_DELAY: f64 = 1.0;
/// Default number of aiding samples that can wait for the fusion horizon at once (the
/// navigator's `A`).
pub const AIDING_CAPACITY: usize = 64;
/// Default number of fusion events ([`Event`]) held until the caller takes them (the
/// navigator's `E`).
pub const EVENT_CAPACITY: usize = 64;
/// Times closer than this [s] are the same instant: a stamp minus a delay lands a rounding
/// error off the IMU sample it describes, and must not be fused before that sample.
pub const TIME_EPSILON: f64 = 1e-9;
/// Default [`NavigatorConfig::late_tolerance`] [s]: a real-time loop's ordering slop (one IMU
/// period at 50 Hz), short enough that the motion over it stays within the aiding noise of a
/// helicopter (8 cm of GPS at 4 m/s, 0.4° of compass at 0.38 rad/s).
pub const DEFAULT_LATE_TOLERANCE: f64 = 0.02;
/// Largest [`NavigatorConfig::late_tolerance`] [s], PX4 EKF2's (`RingBuffer::pop_first_older_than`
/// takes observations up to 100 ms older than its horizon): beyond it a sample is fused at a
/// state it no longer describes.
pub const MAX_LATE_TOLERANCE: f64 = 0.1;
/// Aiding streams: inclinometers, compass, GPS position and velocity, barometer.
const AIDING_STREAMS: usize = 5;
/// Default IMU ring capacity (samples per stream): 0.64 s of delay at 200 Hz.
pub const DEFAULT_IMU_CAPACITY: usize = 128;

/// How long after its time of validity each aiding sensor's sample is stamped [s]: the
/// sample stamped `t` describes the vehicle at `t − delay`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorDelays {
    /// GPS position.
    pub gps: f64,
    /// GPS velocity.
    pub gps_velocity: f64,
    /// Compass.
    pub compass: f64,
    /// Inclinometers.
    pub inclinometer: f64,
    /// Barometer.
    pub baro: f64,
}

impl SensorDelays {
    /// The largest delay: how far the fusion horizon lags the newest IMU sample.
    pub fn max(&self) -> f64 {
        self.gps
            .max(self.gps_velocity)
            .max(self.compass)
            .max(self.inclinometer)
            .max(self.baro)
    }

    /// Checks each delay: `0 <= delay <= MAX_DELAY`.
    pub fn validate(&self) -> Result<()> {
        for (field, d) in [
            ("gps_delay", self.gps),
            ("gps_velocity_delay", self.gps_velocity),
            ("compass_delay", self.compass),
            ("inclinometer_delay", self.inclinometer),
            ("baro_delay", self.baro),
        ] {
            non_negative(field, d)?;
            if d > MAX_DELAY {
                return Err(Error::new(
                    field,
                    ErrorKind::OutOfRange {
                        value: d,
                        allowed: "0 <= delay <= 1 s",
                    },
                ));
            }
        }
        Ok(())
    }

    fn of(&self, stream: Stream) -> f64 {
        match stream {
            Stream::Gps => self.gps,
            Stream::GpsVelocity => self.gps_velocity,
            Stream::Compass => self.compass,
            Stream::Inclinometer => self.inclinometer,
            Stream::Baro => self.baro,
            Stream::Gyro | Stream::Accel => 0.0,
        }
    }
}

/// How the estimator is built from its states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Structure {
    /// The paper's: an attitude filter, and a position filter behind it that takes the
    /// estimated attitude as given ([`AttitudeFilter`], [`PositionFilter`]).
    #[default]
    Cascade,
    /// One 15-state filter of attitude, velocity, position and both biases
    /// ([`CoupledFilter`]): GPS corrects the attitude, the accelerometer bias is observable.
    Coupled,
}

/// The floating-point type the filters compute in, for the runners that choose it from the
/// configuration (the batch run, the streaming bindings, the closed loop); a [`Navigator`]
/// built directly computes in its own `T` whatever this says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum Scalar {
    /// Double precision (the default).
    #[default]
    F64,
    /// Single precision: what a Cortex-M4F's FPU computes in hardware.
    F32,
}

/// Configuration of both filters. With the `serde` feature it reads and writes the flat
/// table of [`schema::EstimatorFields`], validated on reading.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "schema::EstimatorFields", into = "schema::EstimatorFields")
)]
pub struct NavigatorConfig {
    /// Attitude filter.
    pub attitude: AttitudeConfig,
    /// Position filter.
    pub position: PositionConfig,
    /// Aiding delays (the paper's are all 0).
    pub delays: SensorDelays,
    /// An IMU interval longer than this [s] is a gap: the filters restart from aiding rather
    /// than integrate across it.
    pub max_imu_gap: f64,
    /// An aiding sample whose time of validity the fusion horizon has already passed, by at
    /// most this [s], is fused at the horizon (counted as [`SensorCounters::late`]); older
    /// ones are refused as [`UpdateOutcome::TooOld`]. It covers a real-time loop that hands a
    /// sample over after the IMU sample that followed it (PX4 EKF2 fuses observations up to
    /// 0.1 s behind its horizon the same way); the state moves by its rate times the lateness
    /// in between, which the update does not model.
    pub late_tolerance: f64,
    /// Cascade (the paper's) or one coupled filter.
    pub structure: Structure,
    /// The scalar the runners instantiate the filters in.
    pub scalar: Scalar,
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl NavigatorConfig {
    /// The paper's values for both filters; no delays; IMU gaps over 0.25 s restart; aiding
    /// up to [`DEFAULT_LATE_TOLERANCE`] behind the horizon is fused there.
    pub fn paper() -> Self {
        Self {
            attitude: AttitudeConfig::paper(),
            position: PositionConfig::paper(),
            delays: SensorDelays::default(),
            max_imu_gap: 0.25,
            late_tolerance: DEFAULT_LATE_TOLERANCE,
            structure: Structure::Cascade,
            scalar: Scalar::F64,
        }
    }

    /// Position error states of the navigator this configuration needs: the cascade's
    /// position filter's ([`PositionConfig::states`]), or 9 for the coupled filter (its
    /// velocity, position and accelerometer-bias marginal is reported in that shape).
    pub fn states(&self) -> usize {
        match self.structure {
            Structure::Cascade => self.position.states(),
            Structure::Coupled => 9,
        }
    }

    /// The cascade's position configuration, or for the coupled filter one the 9-state
    /// position filter accepts (that filter is then never fed).
    fn cascade_position(&self) -> PositionConfig {
        match self.structure {
            Structure::Cascade => self.position,
            Structure::Coupled => PositionConfig {
                estimate_accel_bias: true,
                attitude_coupling_time: 0.0,
                ..self.position
            },
        }
    }

    /// Checks every field of both filters.
    pub fn validate(&self) -> Result<()> {
        // First: without the coupled filter, its position configuration (with the bias states)
        // would be refused under another name.
        crate::error::built_in(
            "structure",
            self.structure == Structure::Coupled,
            cfg!(feature = "coupled"),
            "coupled",
        )?;
        self.attitude.validate()?;
        self.cascade_position().validate()?;
        self.delays.validate()?;
        within(
            "max_imu_gap",
            self.max_imu_gap,
            f64::MIN_POSITIVE,
            60.0,
            "0 < gap <= 60 s",
        )?;
        within(
            "late_tolerance",
            self.late_tolerance,
            0.0,
            MAX_LATE_TOLERANCE,
            "0 <= late_tolerance <= 0.1 s",
        )
        .map(|_| ())
    }
}

/// Which stream a sample came from; the order breaks ties between equal times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum Stream {
    /// Gyro.
    #[default]
    Gyro,
    /// Accelerometer.
    Accel,
    /// Inclinometers.
    Inclinometer,
    /// Compass.
    Compass,
    /// GPS position.
    Gps,
    /// GPS velocity.
    GpsVelocity,
    /// Barometric height.
    Baro,
}

/// Something the navigator did that the caller should know of, in the order it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// Aiding sample `index` (its position in its stream, from 0) was fused (or refused).
    Fused {
        /// Its stream.
        stream: Stream,
        /// Its index in the stream.
        index: u32,
        /// Its time of validity [s]; for a late sample fused at the horizon
        /// ([`NavigatorConfig::late_tolerance`]), the horizon's.
        t: f64,
        /// What happened to it.
        report: UpdateReport,
    },
    /// A filter reset part of its state.
    Reset {
        /// Why.
        kind: ResetKind,
        /// Time of validity of the measurement that made it [s].
        t: f64,
    },
}

/// What the navigator did beyond fusing: everything that would otherwise go unsaid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavigatorHealth {
    /// Samples released before the horizon reached them because a buffer was full.
    pub forced_releases: u64,
    /// Events dropped because the caller had not taken them (more than the navigator's `E`,
    /// [`EVENT_CAPACITY`] by default).
    pub events_lost: u64,
    /// Resets of either filter.
    pub resets: u64,
    /// IMU gaps longer than `max_imu_gap`.
    pub imu_gaps: u64,
    /// Specific-force inclinometer readings met without velocity aiding: judged by the seed's
    /// rule (used only while the accelerometer's norm is near g), not compensated.
    pub uncompensated_tilt: u64,
}

/// A horizon state with its covariance flushed to the state's time
/// ([`Navigator::flushed_horizon`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlushedHorizon<const N: usize, T: Real = f64> {
    /// Attitude and gyro bias, with the covariance of `[δθ, δb_g]`.
    pub attitude: Option<(NominalAttitude<T>, Matrix6<T>)>,
    /// Position, velocity and accelerometer bias, with the covariance of `[δr, δu, …]`.
    pub position: Option<(NominalPosition<T>, SMatrix<T, N, N>)>,
}

/// A barometer sample to `baro` against the filter's height `prior` (`None`: before the
/// filters have a height to compare with, counted as such), fused by `update`.
fn fuse_baro<T: Real>(
    baro: &mut BaroHeight<T>,
    p: &Pending<T>,
    prior: Option<crate::baro::HeightPrior<T>>,
    c: &crate::position::PositionConfig,
    update: impl FnOnce(T, T, T) -> UpdateReport,
) -> UpdateReport {
    match prior {
        Some(prior) => baro.fuse(p.t, p.value[0], prior, c, update),
        None => {
            baro.counters.count(UpdateOutcome::NotInitialised);
            UpdateReport::unprocessed(UpdateOutcome::NotInitialised, 1)
        }
    }
}

/// The `[δθ, δb_g]` marginal of the coupled filter's covariance.
fn attitude_marginal<T: Real>(p: &SMatrix<T, 15, 15>) -> Matrix6<T> {
    marginal(p, &[0, 9])
}

/// The `[δp, δv, δb_a]` marginal of the coupled filter's covariance, in the position filter's
/// order (`N` = 9; a smaller `N` takes its leading part).
fn position_marginal<const N: usize, T: Real>(p: &SMatrix<T, 15, 15>) -> SMatrix<T, N, N> {
    marginal(p, &[6, 3, 12])
}

/// The marginal of the 3-blocks that start at `blocks`, in that order (as many as `N` holds).
fn marginal<const N: usize, T: Real>(p: &SMatrix<T, 15, 15>, blocks: &[usize]) -> SMatrix<T, N, N> {
    let mut m = SMatrix::zeros();
    for (a, &i) in blocks.iter().enumerate() {
        for (b, &j) in blocks.iter().enumerate() {
            block::set3(&mut m, 3 * a, 3 * b, &block::get3(p, i, j));
        }
    }
    m
}

/// The coupled filter of a navigator, `Option<&CoupledFilter>`: with the `coupled` feature
/// off there is none (nor its storage), and the code that would use it compiles away.
#[cfg(feature = "coupled")]
macro_rules! coupled {
    ($nav:expr) => {
        $nav.coupled.as_ref()
    };
}
#[cfg(not(feature = "coupled"))]
macro_rules! coupled {
    ($nav:expr) => {
        None::<&CoupledFilter<T>>
    };
}
/// [`coupled!`], mutable (a field borrow, so that the navigator's other fields stay free).
#[cfg(feature = "coupled")]
macro_rules! coupled_mut {
    ($nav:expr) => {
        $nav.coupled.as_mut()
    };
}
#[cfg(not(feature = "coupled"))]
macro_rules! coupled_mut {
    ($nav:expr) => {
        None::<&mut CoupledFilter<T>>
    };
}

/// An aiding sample waiting for the fusion horizon.
#[derive(Debug, Clone, Copy, Default)]
struct Pending<T: Real> {
    t: f64,
    stream: Stream,
    index: u32,
    value: [T; 3],
}

impl<T: Real> Ordered for Pending<T> {
    fn key(&self) -> (f64, u64) {
        (self.t, ((self.stream as u64) << 32) | u64::from(self.index))
    }
}

/// An IMU sample (time, vector).
type Sample<T> = (f64, [T; 3]);

/// Both filters and their dead-reckoning counterparts; `N` = 6 or 9 position error states,
/// computing in the scalar `T` (`f64`, or `f32` for a single-precision FPU; time stamps are
/// `f64` either way), `B` IMU samples per stream buffered for delayed fusion, `A` aiding
/// samples waiting for the fusion horizon and `E` events waiting for the caller. Fixed-size
/// and heap-free: usable as is on an embedded computer ([`Self::buffer_bytes`] tells what it
/// takes; with no delay `B`, `A` and `E` can be a few samples).
#[derive(Debug, Clone)]
pub struct Navigator<
    const N: usize,
    T: Real = f64,
    const B: usize = DEFAULT_IMU_CAPACITY,
    const A: usize = AIDING_CAPACITY,
    const E: usize = EVENT_CAPACITY,
> {
    /// What the navigator itself reads of its configuration (the filters hold the rest; a
    /// whole copy would cost a microcontroller ~340 bytes).
    delays: SensorDelays,
    max_imu_gap: f64,
    late_tolerance: f64,
    /// The gyro's and the accelerometer's ranges, in the samples' type.
    ranges: [T; 2],
    structure: Structure,
    scalar: Scalar,
    /// The two position fields [`NavigatorConfig::cascade_position`] overrides for the
    /// coupled filter: `estimate_accel_bias`, `attitude_coupling_time`.
    position_overrides: (bool, f64),
    /// Stamp of the first sample: every time inside is relative to it, so that stamps of a
    /// large epoch (UNIX or GPS seconds) keep their full resolution in the differences and in
    /// the [`TIME_EPSILON`] comparisons (`t − epoch` is exact for stamps within 2× of it).
    epoch: Option<f64>,
    lag: f64,
    attitude: AttitudeFilter<T>,
    position: PositionFilter<N, T>,
    /// The coupled filter, with [`Structure::Coupled`] (the cascade's two are then unused).
    #[cfg(feature = "coupled")]
    coupled: Option<CoupledFilter<T>>,
    #[cfg(feature = "dead-reckoning")]
    dead_reckoning_attitude: Option<NominalAttitude<T>>,
    #[cfg(feature = "dead-reckoning")]
    dead_reckoning_position: Option<NominalPosition<T>>,
    gyros: Ring<Sample<T>, B>,
    accels: Ring<Sample<T>, B>,
    /// Clip flags of the buffered accelerometer samples, in step with `accels`.
    accel_clips: Ring<u8, B>,
    aiding: SortedQueue<Pending<T>, A>,
    events: Ring<Option<Event>, E>,
    /// Newest IMU times as they arrived.
    newest_gyro: f64,
    newest_accel: f64,
    /// Time of the last sample released to the filters.
    released: f64,
    last_released_gyro: Option<f64>,
    last_released_accel: Option<f64>,
    /// An aiding sample came more than `max_imu_gap` after the last gyro sample: the filters
    /// wait for the IMU to resume and do not fuse meanwhile.
    in_gap: bool,
    indices: [u32; AIDING_STREAMS],
    /// Per aiding stream, the latest time of validity given to the filters: a late sample
    /// older than it would be fused out of its stream's order, and is refused instead.
    fused_validity: [f64; AIDING_STREAMS],
    predictor: Predictor<B, T>,
    health: NavigatorHealth,
    /// The barometer's bias and counters (one unit for both structures).
    baro: BaroHeight<T>,
    /// With [`InclinometerModel::SpecificForce`]: the kinematic acceleration, the sensor's lag
    /// and the uncompensated rule (`crate::tilt`).
    tilt: Option<TiltCompensation<T>>,
}

impl<const N: usize, T: Real, const B: usize, const A: usize, const E: usize>
    Navigator<N, T, B, A, E>
{
    /// A navigator that initialises from its first aiding samples.
    pub fn new(config: &NavigatorConfig) -> Result<Self> {
        config.validate()?;
        let coupled = match config.structure {
            Structure::Cascade => None,
            #[cfg(not(feature = "coupled"))]
            Structure::Coupled => {
                return Err(Error::new(
                    "structure",
                    ErrorKind::NotBuiltIn { feature: "coupled" },
                ));
            }
            #[cfg(feature = "coupled")]
            Structure::Coupled if N == 9 => Some(CoupledFilter::new(
                config.attitude,
                config.cascade_position(),
            )?),
            #[cfg(feature = "coupled")]
            Structure::Coupled => {
                return Err(Error::new(
                    "structure",
                    ErrorKind::OutOfRange {
                        value: N as f64,
                        allowed: "the coupled filter reports 9 position states: Navigator<9>",
                    },
                ));
            }
        };
        #[cfg(not(feature = "coupled"))]
        let _: Option<CoupledFilter<T>> = coupled;
        Ok(Self {
            #[cfg(feature = "coupled")]
            coupled,
            delays: config.delays,
            max_imu_gap: config.max_imu_gap,
            late_tolerance: config.late_tolerance,
            ranges: [
                T::of(config.attitude.max_gyro_rate),
                T::of(config.position.max_specific_force),
            ],
            structure: config.structure,
            scalar: config.scalar,
            position_overrides: (
                config.position.estimate_accel_bias,
                config.position.attitude_coupling_time,
            ),
            epoch: None,
            lag: config.delays.max(),
            attitude: AttitudeFilter::new(config.attitude)?,
            position: PositionFilter::new(config.cascade_position())?,
            #[cfg(feature = "dead-reckoning")]
            dead_reckoning_attitude: None,
            #[cfg(feature = "dead-reckoning")]
            dead_reckoning_position: None,
            gyros: Ring::default(),
            accels: Ring::default(),
            accel_clips: Ring::default(),
            aiding: SortedQueue::default(),
            events: Ring::default(),
            newest_gyro: f64::NEG_INFINITY,
            newest_accel: f64::NEG_INFINITY,
            released: f64::NEG_INFINITY,
            last_released_gyro: None,
            last_released_accel: None,
            in_gap: false,
            indices: [0; AIDING_STREAMS],
            fused_validity: [f64::NEG_INFINITY; AIDING_STREAMS],
            baro: BaroHeight::new(&config.position),
            predictor: Predictor::new(config.max_imu_gap),
            health: NavigatorHealth::default(),
            tilt: (config.attitude.inclinometer_model == InclinometerModel::SpecificForce).then(
                || {
                    TiltCompensation::new(
                        config.attitude.inclinometer_lag,
                        config.attitude.inclinometer_accel_gate,
                    )
                },
            ),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> NavigatorConfig {
        let (estimate_accel_bias, attitude_coupling_time) = self.position_overrides;
        NavigatorConfig {
            attitude: *self.attitude.config(),
            position: PositionConfig {
                estimate_accel_bias,
                attitude_coupling_time,
                ..*self.position.config()
            },
            delays: self.delays,
            max_imu_gap: self.max_imu_gap,
            late_tolerance: self.late_tolerance,
            structure: self.structure,
            scalar: self.scalar,
        }
    }

    /// Bytes taken by the navigator, buffers included (it allocates nothing else).
    pub const fn buffer_bytes() -> usize {
        core::mem::size_of::<Self>()
    }

    /// The cascade's attitude filter, at the fusion horizon (never fed with
    /// [`Structure::Coupled`]; the views below serve both structures).
    pub fn attitude(&self) -> &AttitudeFilter<T> {
        &self.attitude
    }

    /// The cascade's position filter, at the fusion horizon (never fed with
    /// [`Structure::Coupled`]).
    pub fn position(&self) -> &PositionFilter<N, T> {
        &self.position
    }

    /// The coupled filter, at the fusion horizon, with [`Structure::Coupled`].
    pub fn coupled(&self) -> Option<&CoupledFilter<T>> {
        coupled!(self)
    }

    /// The attitude and gyro bias at the fusion horizon, once initialised.
    pub fn attitude_nominal(&self) -> Option<&NominalAttitude<T>> {
        match coupled!(self) {
            Some(c) => c.attitude(),
            None => self.attitude.nominal(),
        }
    }

    /// Position, velocity and accelerometer bias at the fusion horizon, once initialised.
    pub fn position_nominal(&self) -> Option<&NominalPosition<T>> {
        match coupled!(self) {
            Some(c) => c.position(),
            None => self.position.nominal(),
        }
    }

    /// Covariance of `[δθ, δb_g]` at [`Self::attitude_covariance_time`], with the vibration
    /// jitter the cascade measures when `adaptive_gyro_noise` is on (for the coupled filter,
    /// the marginal of its covariance).
    pub fn attitude_covariance(&self) -> Matrix6<T> {
        match coupled!(self) {
            Some(c) => attitude_marginal(c.covariance()),
            None if self.attitude.config().adaptive_gyro_noise => self.attitude.output_covariance(),
            None => *self.attitude.covariance(),
        }
    }

    /// Time the attitude covariance describes (relative, as [`Self::epoch`] says).
    pub fn attitude_covariance_time(&self) -> Option<f64> {
        match coupled!(self) {
            Some(c) => c.covariance_time(),
            None => self.attitude.covariance_time(),
        }
    }

    /// Covariance of the position filter's error state `[δr, δu, …]` (with the vibration
    /// jitter when `adaptive_accel_noise` is on); for the coupled filter the marginal of
    /// `[δp, δv, δb_a]` in that order.
    pub fn position_covariance(&self) -> SMatrix<T, N, N> {
        let p = match coupled!(self) {
            Some(c) => position_marginal(c.covariance()),
            None if self.position.config().adaptive_accel_noise => {
                self.position.output_covariance()
            }
            None => *self.position.covariance(),
        };
        self.with_baro_bias(p)
    }

    /// `p` with the barometer's bias variance added to the down position's while the
    /// barometer holds the height (crate::baro, B6).
    fn with_baro_bias(&self, mut p: SMatrix<T, N, N>) -> SMatrix<T, N, N> {
        if N > 2 {
            p[(2, 2)] += self.baro.height_variance(self.released);
        }
        p
    }

    /// The barometer's bias estimate and counters (crate::baro).
    pub fn baro_height(&self) -> &BaroHeight<T> {
        &self.baro
    }

    /// The counters of one aiding stream (zero for the IMU streams).
    pub fn sensor_counters(&self, stream: Stream) -> SensorCounters {
        match (coupled!(self), stream) {
            (Some(c), Stream::Inclinometer) => c.inclinometer_counters,
            (Some(c), Stream::Compass) => c.compass_counters,
            (Some(c), Stream::Gps) => c.gps_counters,
            (Some(c), Stream::GpsVelocity) => c.gps_velocity_counters,
            (None, Stream::Inclinometer) => self.attitude.inclinometer_counters,
            (None, Stream::Compass) => self.attitude.compass_counters,
            (None, Stream::Gps) => self.position.gps_counters,
            (None, Stream::GpsVelocity) => self.position.gps_velocity_counters,
            (_, Stream::Baro) => self.baro.counters,
            (_, Stream::Gyro | Stream::Accel) => SensorCounters::default(),
        }
    }

    /// Time (relative) of the first rejection of the current unbroken run of rejections of
    /// the inclinometers, the compass or GPS position (`None` while accepted, and for the
    /// other streams).
    pub fn rejected_since(&self, stream: Stream) -> Option<f64> {
        match (coupled!(self), stream) {
            (Some(c), Stream::Inclinometer) => c.rejected_since()[0],
            (Some(c), Stream::Compass) => c.rejected_since()[1],
            (Some(c), Stream::Gps) => c.rejected_since()[2],
            (None, Stream::Inclinometer) => self.attitude.rejected_since()[0],
            (None, Stream::Compass) => self.attitude.rejected_since()[1],
            (None, Stream::Gps) => self.position.gps_rejected_since(),
            (_, Stream::Baro) => self.baro.rejected_since(),
            _ => None,
        }
    }

    /// The horizon state with each covariance flushed to its state's time (on copies: the
    /// navigator is left alone), for scoring a state against the truth of its instant:
    /// attitude with [`Self::attitude_covariance`], position with
    /// [`Self::position_covariance`].
    pub fn flushed_horizon(&self) -> FlushedHorizon<N, T> {
        if let Some(c) = coupled!(self) {
            let mut c = c.clone();
            c.flush_covariance();
            let p = c.covariance();
            return FlushedHorizon {
                attitude: c.attitude().map(|a| (*a, attitude_marginal(p))),
                position: c
                    .position()
                    .map(|n| (*n, self.with_baro_bias(position_marginal(p)))),
            };
        }
        let mut attitude = self.attitude.clone();
        attitude.flush_covariance();
        let mut position = self.position.clone();
        position.flush_covariance();
        FlushedHorizon {
            attitude: attitude
                .nominal()
                .map(|a| (*a, attitude.output_covariance())),
            position: position
                .nominal()
                .map(|p| (*p, self.with_baro_bias(position.output_covariance()))),
        }
    }

    /// The measured vibration jitter: attitude [rad²] (body), velocity [(m/s)²] and position
    /// [m²] (NED); zero for the coupled filter, which does not measure it.
    pub fn vibration_jitter(&self) -> (Matrix3<T>, (Matrix3<T>, Matrix3<T>)) {
        if coupled!(self).is_some() {
            return (Matrix3::zeros(), (Matrix3::zeros(), Matrix3::zeros()));
        }
        (
            self.attitude.vibration_jitter(),
            self.position.vibration_jitter(),
        )
    }

    /// The filters' own state at the horizon.
    fn horizon_output(&self) -> Option<Output<T>> {
        match coupled!(self) {
            Some(c) => Some(Output {
                attitude: *c.attitude()?,
                position: c.position().copied(),
            }),
            None => Output::of_filters(&self.attitude, &self.position),
        }
    }

    fn is_attitude_initialised(&self) -> bool {
        match coupled!(self) {
            Some(c) => c.is_initialised(),
            None => self.attitude.is_initialised(),
        }
    }

    /// Time of the fusion horizon: of the last sample released to the filters.
    pub fn fusion_time(&self) -> f64 {
        self.released + self.epoch()
    }

    /// Stamp of the first sample (0 before any): the filters' own times
    /// ([`Self::attitude`], [`Self::position`], [`Self::output`]) are relative to it.
    pub fn epoch(&self) -> f64 {
        self.epoch.unwrap_or(0.0)
    }

    /// The fusion horizon, the newest gyro time less the largest delay, relative. The delay
    /// comes off in the caller's stamps, as from the aiding stamps (see
    /// [`Self::aiding_sample`]), so that the horizon lands on their grid.
    fn horizon(&self) -> f64 {
        let epoch = self.epoch();
        ((self.newest_gyro + epoch) - self.lag) - epoch
    }

    /// `t` relative to the epoch, which the first sample sets.
    fn relative(&mut self, field: &'static str, t: f64) -> Result<f64> {
        time(field, t)?;
        Ok(t - *self.epoch.get_or_insert(t))
    }

    /// Checks that the filters a sample of `field` moved (`attitude`, `position`) are still
    /// finite with non-negative variances (Error kind [`ErrorKind::NumericalFailure`],
    /// attributed by the caller to the sample): a gyro sample released at once moves the
    /// attitude filter alone, an accelerometer sample the position filter alone; a release
    /// from the buffers or an aiding sample may move both.
    fn check_health(&self, field: &'static str, attitude: bool, position: bool) -> Result<()> {
        let failed = if let Some(c) = coupled!(self) {
            if c.is_healthy() {
                return Ok(());
            }
            "coupled"
        } else if attitude && !self.attitude.is_healthy() {
            "attitude"
        } else if position && !self.position.is_healthy() {
            "position"
        } else {
            return Ok(());
        };
        Err(Error::new(
            field,
            ErrorKind::NumericalFailure { filter: failed },
        ))
    }

    /// What the navigator did beyond fusing (forced releases, lost events, resets, gaps).
    pub fn health(&self) -> &NavigatorHealth {
        &self.health
    }

    /// The current-time estimate, at the newest IMU sample: the filters' own state when no
    /// IMU sample waits in the buffer (every delay 0), else the output predictor's.
    pub fn output(&self) -> Option<Output<T>> {
        if self.gyros.is_empty() && self.accels.is_empty() {
            return self.horizon_output();
        }
        self.predictor.output()
    }

    /// The current-time estimate by re-integrating every buffered IMU sample from the horizon
    /// state, as [`Self::output`] approximates in O(1): the reference for measuring the output
    /// predictor (its cost is one nominal step per buffered sample).
    pub fn reintegrated_output(&self) -> Result<Option<Output<T>>> {
        let mut p = Predictor::<B, T>::default();
        p.resync(self.horizon_output(), &self.gyros, &self.accels)?;
        Ok(p.output())
    }

    /// Dead-reckoning attitude (gyro only, forked from the output when the filter
    /// initialised), at the newest IMU sample; always `None` in a build without the
    /// `dead-reckoning` feature.
    pub fn dead_reckoning_attitude(&self) -> Option<&NominalAttitude<T>> {
        #[cfg(feature = "dead-reckoning")]
        return self.dead_reckoning_attitude.as_ref();
        #[cfg(not(feature = "dead-reckoning"))]
        None
    }

    /// Dead-reckoning position (accelerometers rotated by the dead-reckoning attitude, no
    /// GPS), at the newest IMU sample; always `None` without the `dead-reckoning` feature.
    pub fn dead_reckoning_position(&self) -> Option<&NominalPosition<T>> {
        #[cfg(feature = "dead-reckoning")]
        return self.dead_reckoning_position.as_ref();
        #[cfg(not(feature = "dead-reckoning"))]
        None
    }

    /// The oldest event not yet taken (its time in the caller's stamps, not relative).
    pub fn next_event(&mut self) -> Option<Event> {
        let epoch = self.epoch();
        self.events.pop().flatten().map(|mut e| {
            match &mut e {
                Event::Fused { t, .. } | Event::Reset { t, .. } => *t += epoch,
            }
            e
        })
    }

    /// A gyro sample [rad/s] at `t`; an error if a component exceeds
    /// [`AttitudeConfig::max_gyro_rate`] or the step leaves a filter non-finite.
    pub fn gyro(&mut self, t: f64, gyro: &[T; 3]) -> Result<()> {
        let t = self.relative("gyro.t", t)?;
        time_after("gyro.t", t, self.newest_gyro)?;
        let limit = self.ranges[0];
        within_limit("gyro", gyro, limit, "max_gyro_rate")?;
        self.newest_gyro = t;
        #[cfg(feature = "dead-reckoning")]
        if let Some(dr) = self.dead_reckoning_attitude.as_mut() {
            let max_gap = self.max_imu_gap;
            // Across a gap there is nothing to integrate: dead reckoning holds, as the
            // filters restart, rather than spin the last rate over it.
            match dr.last_gyro() {
                Some((tp, _)) if t - tp > max_gap => dr.skip_to(t, gyro),
                _ => {
                    dr.integrate_gyro(t, gyro)?;
                }
            }
        }
        if self.lag == 0.0 && self.nothing_waits_before(t) {
            // No delay and nothing buffered: straight to the filter (the common case).
            self.release_gyro(t, gyro)?;
            self.check_health("gyro", true, false)?;
            // Nothing buffered: the output is the filters' own; the predictor re-seeds
            // when samples wait again.
            self.predictor.invalidate();
            return self.after_arrival();
        }
        if self.gyros.is_full() {
            self.health.forced_releases += 1;
            self.release_next()?;
        }
        self.gyros.push((t, *gyro));
        self.release(self.horizon())?;
        self.check_health("gyro", true, true)?;
        self.predictor.gyro(t, gyro);
        self.after_arrival()
    }

    /// An accelerometer sample (body specific force [m/s²]) at `t`. It moves the position
    /// filter once the attitude filter has an estimate to rotate it with; an error if a
    /// component exceeds [`PositionConfig::max_specific_force`].
    pub fn accel(&mut self, t: f64, accel: &[T; 3]) -> Result<()> {
        self.accel_clipped(t, accel, 0)
    }

    /// [`Self::accel`] with the axes the sensor flagged as clipped (bits 0–2: x, y, z, as PX4
    /// logs them): the position filter's noise of a clipped axis is inflated while it clips
    /// ([`PositionConfig::clipped_accel_sigma`]), since its reading says only that the
    /// specific force was at least the range.
    pub fn accel_clipped(&mut self, t: f64, accel: &[T; 3], clipped: u8) -> Result<()> {
        let t = self.relative("accel.t", t)?;
        time_after("accel.t", t, self.newest_accel)?;
        let limit = self.ranges[1];
        within_limit("accel", accel, limit, "max_specific_force")?;
        self.newest_accel = t;
        #[cfg(feature = "dead-reckoning")]
        if let (Some(dr), Some(dra)) = (
            self.dead_reckoning_position.as_mut(),
            self.dead_reckoning_attitude.as_ref(),
        ) {
            match dr.last_accel_time() {
                Some(tp) if t - tp > self.max_imu_gap => dr.skip_to(t, &(*accel).into(), &dra.q),
                _ => {
                    dr.integrate_accel(t, accel, &dra.q)?;
                }
            }
        }
        if t <= self.horizon() + TIME_EPSILON && self.nothing_waits_before(t) {
            self.release_accel(t, accel, clipped)?;
            self.check_health("accel", false, true)?;
            self.predictor.invalidate();
            return self.after_arrival();
        }
        if self.accels.is_full() {
            self.health.forced_releases += 1;
            self.release_next()?;
        }
        self.accels.push((t, *accel));
        self.accel_clips.push(clipped);
        self.release(self.horizon())?;
        self.check_health("accel", true, true)?;
        self.predictor.accel(t, accel);
        self.after_arrival()
    }

    /// Inclinometer roll and pitch [rad] stamped `t`; returns the sample's index, which its
    /// [`Event::Fused`] carries.
    pub fn inclinometers(&mut self, t: f64, roll: T, pitch: T) -> Result<u32> {
        finite("inclinometer.roll", roll.to_f64())?;
        finite("inclinometer.pitch", pitch.to_f64())?;
        self.aiding_sample(
            Stream::Inclinometer,
            "inclinometer.t",
            t,
            [roll, pitch, T::zero()],
        )
    }

    /// Compass heading [rad] stamped `t`; returns the sample's index.
    pub fn compass(&mut self, t: f64, yaw: T) -> Result<u32> {
        finite("compass.yaw", yaw.to_f64())?;
        self.aiding_sample(Stream::Compass, "compass.t", t, [yaw, T::zero(), T::zero()])
    }

    /// GPS position, NED [m], stamped `t`; returns the sample's index.
    pub fn gps(&mut self, t: f64, ned: &[T; 3]) -> Result<u32> {
        finite3("gps", ned)?;
        self.aiding_sample(Stream::Gps, "gps.t", t, *ned)
    }

    /// GPS velocity, NED [m/s], stamped `t`; returns the sample's index.
    pub fn gps_velocity(&mut self, t: f64, velocity: &[T; 3]) -> Result<u32> {
        finite3("gps_velocity", velocity)?;
        self.aiding_sample(Stream::GpsVelocity, "gps_velocity.t", t, *velocity)
    }

    /// Barometric height [m] (above the barometer's own zero, which need not be known)
    /// stamped `t`; returns the sample's index.
    pub fn baro(&mut self, t: f64, height: T) -> Result<u32> {
        finite("baro.height", height.to_f64())?;
        self.aiding_sample(Stream::Baro, "baro.t", t, [height, T::zero(), T::zero()])
    }

    /// Releases everything still buffered (the end of a recording).
    pub fn flush(&mut self) -> Result<()> {
        self.release(f64::INFINITY)?;
        self.check_health("flush", true, true)?;
        self.after_arrival()
    }

    fn aiding_sample(
        &mut self,
        stream: Stream,
        field: &'static str,
        t: f64,
        value: [T; 3],
    ) -> Result<u32> {
        time(field, t)?;
        let slot = stream as usize - Stream::Inclinometer as usize;
        let index = self.indices[slot];
        self.indices[slot] += 1;
        // The delay comes off in the caller's stamps, before the epoch: the time of validity
        // then falls on the same grid of representable times as the IMU stamps it describes
        // (at a UNIX epoch the grid is 2.4e-7 s, coarser than TIME_EPSILON), so that a tie
        // with them stays a tie.
        let valid = self.relative(field, t - self.delays.of(stream))?;
        let sample = Pending {
            t: valid,
            stream,
            index,
            value,
        };
        if valid < self.released - TIME_EPSILON {
            // Its time has been fused past. Slightly late and in its stream's order: fused at
            // the horizon, as PX4 EKF2 does, and counted. Otherwise refused and reported.
            let in_order = valid >= self.fused_validity[slot] - TIME_EPSILON;
            if self.released - valid > self.late_tolerance + TIME_EPSILON || !in_order {
                self.refuse(&sample, UpdateOutcome::TooOld);
                return Ok(index);
            }
            self.fused_validity[slot] = valid;
            self.counters(stream).late += 1;
            self.fuse(&Pending {
                t: self.released,
                ..sample
            })?;
            self.check_health(field, true, true)?;
            self.predictor.invalidate();
            self.after_arrival()?;
            return Ok(index);
        }
        if valid <= self.horizon() + TIME_EPSILON && self.nothing_waits_before(valid) {
            // Due already and nothing before it waits: fused at once.
            self.released = self.released.max(valid);
            self.fused_validity[slot] = valid;
            self.fuse(&sample)?;
            self.check_health(field, true, true)?;
            self.predictor.invalidate();
            self.after_arrival()?;
            return Ok(index);
        }
        if self.aiding.is_full() {
            self.health.forced_releases += 1;
            self.release_next()?;
        }
        // Cannot fail: a slot was just freed if there was none.
        let _ = self.aiding.insert(sample);
        self.release(self.horizon())?;
        self.check_health(field, true, true)?;
        self.after_arrival()?;
        Ok(index)
    }

    fn counters(&mut self, stream: Stream) -> &mut SensorCounters {
        if stream == Stream::Baro {
            return &mut self.baro.counters;
        }
        if let Some(c) = coupled_mut!(self) {
            return match stream {
                Stream::Inclinometer => &mut c.inclinometer_counters,
                Stream::Compass => &mut c.compass_counters,
                Stream::Gps => &mut c.gps_counters,
                _ => &mut c.gps_velocity_counters,
            };
        }
        match stream {
            Stream::Inclinometer => &mut self.attitude.inclinometer_counters,
            Stream::Compass => &mut self.attitude.compass_counters,
            Stream::Gps => &mut self.position.gps_counters,
            _ => &mut self.position.gps_velocity_counters,
        }
    }

    /// An aiding sample not given to its filter: counted under `outcome` and reported.
    fn refuse(&mut self, p: &Pending<T>, outcome: UpdateOutcome) {
        let dof = match p.stream {
            Stream::Inclinometer => 2,
            Stream::Compass | Stream::Baro => 1,
            _ => 3,
        };
        self.counters(p.stream).count(outcome);
        self.emit(Event::Fused {
            stream: p.stream,
            index: p.index,
            t: p.t,
            report: UpdateReport::unprocessed(outcome, dof),
        });
    }

    fn emit(&mut self, event: Event) {
        if self.events.push(Some(event)).is_some() {
            self.health.events_lost += 1;
        }
    }

    /// Releases, in time order, every buffered sample of validity up to `horizon`.
    fn release(&mut self, horizon: f64) -> Result<()> {
        while let Some((t, stream)) = self.next_sample() {
            if t > horizon + TIME_EPSILON {
                break;
            }
            self.release_sample(t, stream)?;
        }
        Ok(())
    }

    /// Time and stream of the earliest buffered sample (ties: gyro, accelerometer, then the
    /// aiding streams in [`Stream`] order).
    fn next_sample(&self) -> Option<(f64, Stream)> {
        // Candidates in stream order, so that a later one wins only if clearly earlier.
        let mut best = self.gyros.front().map(|s| (s.0, Stream::Gyro));
        let mut consider = |c: (f64, Stream)| {
            if best.is_none_or(|(t, _)| c.0 < t - TIME_EPSILON) {
                best = Some(c);
            }
        };
        if let Some(s) = self.accels.front() {
            consider((s.0, Stream::Accel));
        }
        if let Some(p) = self.aiding.first() {
            consider((p.t, p.stream));
        }
        best
    }

    /// Fuses the earliest buffered sample into the filters (a buffer is full).
    fn release_next(&mut self) -> Result<()> {
        match self.next_sample() {
            Some((t, stream)) => self.release_sample(t, stream),
            None => Ok(()),
        }
    }

    /// Fuses the earliest buffered sample, of time `t` and stream `stream`.
    fn release_sample(&mut self, t: f64, stream: Stream) -> Result<()> {
        match stream {
            Stream::Gyro => match self.gyros.pop() {
                Some((t, w)) => self.release_gyro(t, &w),
                None => Ok(()),
            },
            Stream::Accel => match self.accels.pop() {
                Some((t, f)) => {
                    let clipped = self.accel_clips.pop().unwrap_or(0);
                    self.release_accel(t, &f, clipped)
                }
                None => Ok(()),
            },
            _ => match self.aiding.pop_first() {
                Some(p) => {
                    self.released = self.released.max(t);
                    let slot = p.stream as usize - Stream::Inclinometer as usize;
                    if let Some(v) = self.fused_validity.get_mut(slot) {
                        *v = p.t;
                    }
                    self.fuse(&p)
                }
                None => Ok(()),
            },
        }
    }

    /// Nothing waits that a sample at `t` must follow: it can go straight to the filters.
    fn nothing_waits_before(&self, t: f64) -> bool {
        self.gyros.is_empty()
            && self.accels.is_empty()
            && self.aiding.first().is_none_or(|p| p.t > t + TIME_EPSILON)
    }

    /// A gyro sample to the attitude filter (restarting it after a gap).
    fn release_gyro(&mut self, t: f64, w: &[T; 3]) -> Result<()> {
        self.released = self.released.max(t);
        let gap = self.in_gap
            || self
                .last_released_gyro
                .is_some_and(|tp| t - tp > self.max_imu_gap);
        self.last_released_gyro = Some(t);
        self.in_gap = false;
        if let Some(tilt) = self.tilt.as_mut() {
            if gap {
                tilt.restart();
            }
            tilt.rate(&Vector3::from(*w));
        }
        if let Some(c) = coupled_mut!(self) {
            if gap && c.is_initialised() {
                self.health.imu_gaps += 1;
                self.predictor.invalidate();
                return c.restart_after_gap_gyro(t, w);
            }
            c.propagate_gyro(t, w)?;
            if let Some(a) = c.attitude() {
                self.predictor.gyro_released(t, a);
                if let Some(tilt) = self.tilt.as_mut() {
                    tilt.gyro(t, &a.q);
                }
            }
            return Ok(());
        }
        if gap && self.attitude.is_initialised() {
            self.health.imu_gaps += 1;
            self.predictor.invalidate();
            self.attitude.restart_after_gap(t, w)
        } else {
            self.attitude.propagate(t, w)?;
            if let Some(a) = self.attitude.nominal() {
                self.predictor.gyro_released(t, a);
                if let Some(tilt) = self.tilt.as_mut() {
                    tilt.gyro(t, &a.q);
                }
            }
            Ok(())
        }
    }

    /// An accelerometer sample to the position filter, rotated with the attitude of the
    /// horizon (restarting it after a gap).
    fn release_accel(&mut self, t: f64, f: &[T; 3], clipped: u8) -> Result<()> {
        self.released = self.released.max(t);
        let gap = self
            .last_released_accel
            .is_some_and(|tp| t - tp > self.max_imu_gap);
        self.last_released_accel = Some(t);
        if let Some(tilt) = self.tilt.as_mut() {
            tilt.accel(t, &Vector3::from(*f));
        }
        if let Some(c) = coupled_mut!(self) {
            if gap && c.position().is_some() {
                self.predictor.invalidate();
                return c.restart_after_gap_accel(t, f);
            }
            c.propagate_accel(t, f, clipped)?;
            if let Some(p) = c.position() {
                self.predictor.accel_released(t, p);
            }
            return Ok(());
        }
        let Some(q) = self.attitude.quaternion() else {
            return Ok(());
        };
        if gap && self.position.is_initialised() {
            self.predictor.invalidate();
            return self.position.restart_after_gap(t, f, &q);
        }
        let p_theta = self
            .attitude
            .covariance()
            .fixed_view::<3, 3>(0, 0)
            .into_owned();
        self.position
            .propagate_clipped(t, f, clipped, &q, &p_theta)?;
        if let Some(p) = self.position.nominal() {
            self.predictor.accel_released(t, p);
        }
        Ok(())
    }

    /// One aiding sample at its time of validity.
    fn fuse(&mut self, p: &Pending<T>) -> Result<()> {
        // Later than the IMU reaches by more than a gap: the state cannot be carried there
        // without assuming the last rate held, so nothing is fused until the IMU resumes
        // (which restarts the filters from aiding).
        if self.in_gap
            || (self.is_attitude_initialised()
                && self
                    .last_released_gyro
                    .is_some_and(|tg| p.t - tg > self.max_imu_gap))
        {
            self.in_gap = true;
            self.refuse(p, UpdateOutcome::NotInitialised);
            return Ok(());
        }
        if p.stream == Stream::Gps
            && let Some(tilt) = self.tilt.as_mut()
        {
            let c = self.position.config();
            let variance =
                (c.gps_sigma * c.gps_sigma).max(c.gps_vertical_sigma * c.gps_vertical_sigma);
            let fix = Vector3::new(p.value[0], p.value[1], p.value[2]);
            tilt.fix(p.t, &fix, T::of(variance));
        }
        if matches!(p.stream, Stream::Gps | Stream::Baro) {
            self.sync_height_reference(p.t);
        }
        if coupled!(self).is_some() {
            return self.fuse_coupled(p);
        }
        // Batch and delayed runs know the next gyro sample: the attitude filter interpolates
        // the rate towards it rather than holding the last one.
        if let Some(&(tg, g)) = self.gyros.front()
            && tg > p.t
        {
            self.attitude.set_next_gyro(tg, &g);
        }
        // Both filters meet the sample at its time first, so that what changes below is the
        // correction alone (the output predictor carries exactly that to the current time).
        self.attitude.advance_to(p.t);
        if let Some(q) = self.attitude.quaternion() {
            self.position.advance_to(p.t, &q);
        }
        let attitude_before = self.attitude.nominal().copied();
        let position_before = self.position.nominal().copied();
        let report = match p.stream {
            Stream::Inclinometer if self.tilt.is_some() => self.fuse_specific_force(p)?,
            Stream::Inclinometer => self
                .attitude
                .update_inclinometers(p.t, p.value[0], p.value[1])?,
            Stream::Compass => self.attitude.update_compass(p.t, p.value[0])?,
            Stream::Gps | Stream::GpsVelocity => match self.attitude.quaternion() {
                None => {
                    let report = UpdateReport::unprocessed(UpdateOutcome::NotInitialised, 3);
                    self.counters(p.stream).count(report.outcome);
                    report
                }
                Some(q) if p.stream == Stream::Gps => {
                    self.position.update_gps(p.t, &p.value, &q)?
                }
                Some(q) => self.position.update_gps_velocity(p.t, &p.value, &q)?,
            },
            Stream::Baro => {
                let prior = self
                    .attitude
                    .quaternion()
                    .and_then(|q| self.position.height_prior(p.t, &q));
                let c = *self.position.config();
                let position = &mut self.position;
                fuse_baro(&mut self.baro, p, prior, &c, |y, r, gate| {
                    position.update_down(y, r, gate)
                })
            }
            Stream::Gyro | Stream::Accel => return Ok(()),
        };
        self.emit(Event::Fused {
            stream: p.stream,
            index: p.index,
            t: p.t,
            report,
        });
        let attitude_aiding = matches!(p.stream, Stream::Inclinometer | Stream::Compass);
        self.teach_baro(p, &report);
        if report.outcome == UpdateOutcome::Accepted && self.tilt.is_some() {
            let velocity = self
                .position
                .nominal()
                .filter(|_| p.stream == Stream::Gps)
                .map(|n| (n.velocity, block::get3(self.position.covariance(), 3, 3)));
            self.velocity_observed(p, velocity);
        }
        match report.outcome {
            UpdateOutcome::Accepted => {
                if let (Some(b), Some(&a)) = (attitude_before, self.attitude.nominal()) {
                    if attitude_aiding {
                        // The held acceleration was rotated with the attitude before.
                        self.position.attitude_corrected(&(a.q * b.q.inverse()));
                    }
                    let after = (&a, self.position.nominal());
                    self.predictor
                        .corrected((&b, position_before.as_ref()), after);
                }
            }
            UpdateOutcome::Reset => {
                let last = if attitude_aiding {
                    self.attitude.last_reset()
                } else if p.stream == Stream::Baro {
                    self.baro.last_reset()
                } else {
                    self.position.last_reset()
                };
                if let Some((kind, t)) = last {
                    self.health.resets += 1;
                    self.emit(Event::Reset { kind, t });
                    // Position and velocity were integrated with the old attitude.
                    if matches!(
                        kind,
                        ResetKind::CompassRejected | ResetKind::InclinometerRejected
                    ) {
                        self.position.request_reset(ResetKind::FollowingAttitude);
                    }
                    if matches!(p.stream, Stream::Gps | Stream::GpsVelocity) {
                        // The height moved to GPS's: the barometer's bias is of the old one.
                        self.baro.forget_bias();
                    }
                }
                self.predictor.invalidate();
            }
            UpdateOutcome::NotInitialised => self.predictor.invalidate(),
            _ => {}
        }
        Ok(())
    }

    /// [`Self::fuse`] for the coupled filter: one filter takes every sensor, and carries the
    /// held acceleration through its own attitude corrections.
    fn fuse_coupled(&mut self, p: &Pending<T>) -> Result<()> {
        let Some(c) = coupled_mut!(self) else {
            return Ok(());
        };
        if let Some(&(tg, g)) = self.gyros.front()
            && tg > p.t
        {
            c.set_next_gyro(tg, &g);
        }
        c.advance_to(p.t);
        let attitude_before = c.attitude().copied();
        let position_before = c.position().copied();
        // In aided flight the coupled filter's tilt comes from velocity aiding (as PX4 EKF2's
        // and ArduPilot EKF3's): a specific-force inclinometer only aligns it, or holds it
        // while aiding is lost, by the seed's rule.
        let unused = p.stream == Stream::Inclinometer
            && self.tilt.as_mut().is_some_and(|tilt| {
                let r = c.attitude().map(|a| a.q.to_rotation_matrix().into_inner());
                match r {
                    None => match tilt.alignment(p.t) {
                        Some((a, variance)) => {
                            c.set_alignment_variance(variance);
                            c.set_alignment_acceleration(a);
                            false
                        }
                        None => true,
                    },
                    Some(r) => tilt.is_aided(p.t) || tilt.predict(p.t, &r, false).is_none(),
                }
            });
        let report = match p.stream {
            Stream::Inclinometer if unused => {
                c.inclinometer_counters.count(UpdateOutcome::NotUsed);
                UpdateReport::unprocessed(UpdateOutcome::NotUsed, 2)
            }
            Stream::Inclinometer => {
                if self.tilt.is_some() {
                    self.health.uncompensated_tilt += 1;
                }
                c.update_inclinometers(p.t, p.value[0], p.value[1])?
            }
            Stream::Compass => c.update_compass(p.t, p.value[0])?,
            Stream::Gps => c.update_gps(p.t, &p.value)?,
            Stream::GpsVelocity => c.update_gps_velocity(p.t, &p.value)?,
            Stream::Baro => {
                let prior = c.height_prior(p.t);
                fuse_baro(
                    &mut self.baro,
                    p,
                    prior,
                    self.position.config(),
                    |y, r, gate| c.update_down(y, r, gate),
                )
            }
            Stream::Gyro | Stream::Accel => return Ok(()),
        };
        let velocity = c
            .position()
            .filter(|_| self.tilt.is_some() && p.stream == Stream::Gps)
            .map(|n| (n.velocity, block::get3(c.covariance(), 3, 3)));
        let last_reset = c.last_reset();
        self.teach_baro(p, &report);
        let after = coupled!(self).map_or((None, None, None), |c| {
            (c.attitude().copied(), c.position().copied(), last_reset)
        });
        if report.outcome == UpdateOutcome::Accepted {
            self.velocity_observed(p, velocity);
        }
        self.emit(Event::Fused {
            stream: p.stream,
            index: p.index,
            t: p.t,
            report,
        });
        match report.outcome {
            UpdateOutcome::Accepted => {
                if let (Some(b), Some(a)) = (attitude_before, after.0) {
                    self.predictor
                        .corrected((&b, position_before.as_ref()), (&a, after.1.as_ref()));
                }
            }
            UpdateOutcome::Reset => {
                let last = if p.stream == Stream::Baro {
                    self.baro.last_reset()
                } else {
                    after.2
                };
                if let Some((kind, t)) = last {
                    self.health.resets += 1;
                    self.emit(Event::Reset { kind, t });
                    if matches!(p.stream, Stream::Gps | Stream::GpsVelocity) {
                        self.baro.forget_bias();
                    }
                }
                self.predictor.invalidate();
            }
            UpdateOutcome::NotInitialised => self.predictor.invalidate(),
            _ => {}
        }
        Ok(())
    }

    /// A specific-force inclinometer reading to the cascade's attitude filter, predicted with
    /// the kinematic acceleration (docs/EQUATIONS.md T1–T5); without velocity aiding by the
    /// seed's rule, counted as uncompensated.
    fn fuse_specific_force(&mut self, p: &Pending<T>) -> Result<UpdateReport> {
        let r = self
            .attitude
            .quaternion()
            .map_or_else(Matrix3::identity, |q| q.to_rotation_matrix().into_inner());
        let aligning = !self.attitude.is_initialised() || self.attitude.is_awaiting_aiding();
        let Some(tilt) = self.tilt.as_mut() else {
            return Ok(UpdateReport::unprocessed(UpdateOutcome::NotUsed, 2));
        };
        let prediction = if aligning {
            // A vehicle already manoeuvring aligns once velocity aiding can compensate it.
            let alignment = tilt.alignment(p.t);
            if let Some((a, variance)) = alignment {
                self.attitude.set_alignment_variance(variance);
                self.attitude.set_alignment_acceleration(a);
            }
            alignment.and_then(|_| tilt.predict(p.t, &r, true))
        } else {
            tilt.predict(p.t, &r, false)
        };
        if prediction.is_none_or(|pr| pr.acceleration.is_none()) {
            self.health.uncompensated_tilt += 1;
        }
        match prediction {
            Some(pr) => self
                .attitude
                .update_inclinometers_predicted(p.t, p.value[0], p.value[1], &pr),
            None => {
                self.attitude
                    .inclinometer_counters
                    .count(UpdateOutcome::NotUsed);
                Ok(UpdateReport::unprocessed(UpdateOutcome::NotUsed, 2))
            }
        }
    }

    /// Which sensor holds the height at `t` (crate::baro): while the barometer does, GPS
    /// height reaches the filter through the barometer's bias only (B4); when it stops, the
    /// bias's variance moves into the filter's height (B6).
    fn sync_height_reference(&mut self, t: f64) {
        let left = self.baro.left_reference(t);
        let vertical = !self.baro.is_reference(t);
        self.position.set_gps_vertical(vertical);
        if let Some(var) = left {
            self.position.inflate_down(var);
        }
        if let Some(c) = coupled_mut!(self) {
            c.set_gps_vertical(vertical);
            if let Some(var) = left {
                c.inflate_down(var);
            }
        }
    }

    /// An accepted GPS fix teaches the barometer's bias its height (crate::baro, B4); while
    /// the barometer is the reference the height moves with the bias (B4b).
    fn teach_baro(&mut self, p: &Pending<T>, report: &UpdateReport) {
        if p.stream != Stream::Gps || report.outcome != UpdateOutcome::Accepted {
            return;
        }
        let c = *self.position.config();
        if let Some(d) = self.baro.gps_height(p.t, p.value[2], &c) {
            self.position.shift_down(d);
            if let Some(c) = coupled_mut!(self) {
                c.shift_down(d);
            }
        }
    }

    /// An accepted GPS sample, as a velocity observation for the tilt compensation: a GPS
    /// velocity as measured, or a fix as the filter's velocity after it (`velocity`, with its
    /// covariance; the mean of its diagonal as the per-axis variance).
    fn velocity_observed(&mut self, p: &Pending<T>, velocity: Option<(Vector3<T>, Matrix3<T>)>) {
        let sigma = self.position.config().gps_velocity_sigma;
        let Some(tilt) = self.tilt.as_mut() else {
            return;
        };
        match (p.stream, velocity) {
            (Stream::GpsVelocity, _) => {
                let v = Vector3::new(p.value[0], p.value[1], p.value[2]);
                tilt.velocity(p.t, &v, T::of(sigma * sigma), VelocitySource::GpsVelocity);
            }
            (Stream::Gps, Some((v, cov))) => {
                tilt.velocity(p.t, &v, cov.trace() / T::of(3.0), VelocitySource::Filter);
            }
            _ => {}
        }
    }

    /// After a sample has arrived and been released as far as the horizon: re-seed the
    /// output predictor if it needs it, fork dead reckoning once the filters start.
    fn after_arrival(&mut self) -> Result<()> {
        let waiting = !(self.gyros.is_empty() && self.accels.is_empty());
        if waiting && self.predictor.needs_resync() {
            self.predictor
                .resync(self.horizon_output(), &self.gyros, &self.accels)?;
        }
        #[cfg(feature = "dead-reckoning")]
        {
            if self.dead_reckoning_attitude.is_none()
                && let Some(o) = self.output()
            {
                self.dead_reckoning_attitude = Some(o.attitude);
            }
            if self.dead_reckoning_position.is_none()
                && let Some(p) = self.output().and_then(|o| o.position)
            {
                self.dead_reckoning_position = Some(p);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod features {
    //! Each optional feature of the core (Cargo.toml): a configuration that asks for it is
    //! refused by field name when the build leaves it out, and accepted when it is in. Runs in
    //! both builds (`scripts/test` runs the core's unit tests with no default features too).
    use super::*;

    type Nav = Navigator<9, f32, 4, 4, 4>;

    /// The paper's configuration with every gate a NIS threshold: needs no optional feature.
    fn thresholds() -> NavigatorConfig {
        let mut c = NavigatorConfig::paper();
        c.attitude.inclinometer_gate = 18.4;
        c.attitude.compass_gate = 15.1;
        c.position.gps_gate = 21.1;
        c.position.gps_velocity_gate = 21.1;
        c.position.baro_gate = 15.1;
        c
    }

    fn check(cfg: &NavigatorConfig, field: &str, feature: &'static str, built: bool) {
        match Nav::new(cfg) {
            Ok(_) => assert!(built, "{field}: accepted without `{feature}`"),
            Err(e) => {
                assert!(!built, "{field}: refused with `{feature}`: {e}");
                assert_eq!(e.field, field);
                assert_eq!(e.kind, ErrorKind::NotBuiltIn { feature });
            }
        }
    }

    #[test]
    fn each_feature_left_out_is_refused_by_name() {
        let base = thresholds();
        assert!(Nav::new(&base).is_ok());
        let coupled = NavigatorConfig {
            structure: Structure::Coupled,
            ..base
        };
        check(&coupled, "structure", "coupled", cfg!(feature = "coupled"));
        let mut c = base;
        c.position.adaptive_accel_noise = true;
        check(
            &c,
            "adaptive_accel_noise",
            "vibration",
            cfg!(feature = "vibration"),
        );
        let mut c = base;
        c.attitude.adaptive_gyro_noise = true;
        check(
            &c,
            "adaptive_gyro_noise",
            "vibration",
            cfg!(feature = "vibration"),
        );
        let mut c = base;
        c.position.estimate_accel_bias = true;
        c.position.attitude_coupling_time = 0.0;
        check(
            &c,
            "estimate_accel_bias",
            "accel-bias",
            cfg!(feature = "accel-bias"),
        );
        let quantiles = cfg!(feature = "gate-quantiles");
        check(
            &NavigatorConfig::paper(),
            "inclinometer_gate",
            "gate-quantiles",
            quantiles,
        );
        let mut c = base;
        c.position.gps_velocity_gate = 0.0;
        check(&c, "gps_velocity_gate", "gate-quantiles", quantiles);
        let mut c = base;
        c.position.baro_gate = 0.0;
        check(&c, "baro_gate", "gate-quantiles", quantiles);
    }

    #[test]
    fn dead_reckoning_runs_only_where_it_is_built() {
        let mut nav = Nav::new(&thresholds()).unwrap();
        for k in 0..20 {
            let t = f64::from(k) * 0.01;
            nav.gyro(t, &[0.0; 3]).unwrap();
            nav.accel(t, &[0.0, 0.0, -9.81]).unwrap();
            if k % 4 == 0 {
                nav.inclinometers(t, 0.0, 0.0).unwrap();
                nav.compass(t, 0.1).unwrap();
            }
        }
        assert!(nav.output().is_some());
        let built = cfg!(feature = "dead-reckoning");
        assert_eq!(nav.dead_reckoning_attitude().is_some(), built);
    }

    #[test]
    fn no_gates_need_no_quantiles() {
        let mut c = NavigatorConfig::paper();
        c.attitude.gate_probability = 1.0;
        c.position.gate_probability = 1.0;
        assert!(Nav::new(&c).is_ok());
    }
}
