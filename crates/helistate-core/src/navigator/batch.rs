//! A whole recording through the [`Navigator`], without heap: inputs are borrowed slices,
//! outputs go to a caller's [`NavigationSink`].

pub use super::Stream;
use super::{Event, Navigator, NavigatorConfig, NavigatorHealth};
use crate::error::{Error, ErrorKind, Result, finite, time_after};
use crate::kalman::{ResetKind, SensorCounters, UpdateReport};
use crate::rotation::to_xyzw;
use crate::scalar::{Real, array3};
use nalgebra::{Matrix6, SMatrix};

/// The sensor streams of a recording, each sorted by its own time; any may be empty.
#[derive(Debug, Clone, Copy, Default)]
pub struct NavigationInputs<'a> {
    /// Gyro timestamps [s] and rates [rad/s], body.
    pub gyro_t: &'a [f64],
    /// Gyro rates.
    pub gyro: &'a [[f64; 3]],
    /// Accelerometer timestamps [s].
    pub accel_t: &'a [f64],
    /// Specific force [m/s²], body.
    pub accel: &'a [[f64; 3]],
    /// Per accelerometer sample, the axes that clipped (bits 0–2: x, y, z); empty: none.
    pub accel_clipped: &'a [u8],
    /// Inclinometer timestamps [s].
    pub inclinometer_t: &'a [f64],
    /// Roll and pitch [rad].
    pub inclinometer: &'a [[f64; 2]],
    /// Compass timestamps [s].
    pub compass_t: &'a [f64],
    /// Heading [rad].
    pub compass: &'a [f64],
    /// GPS position timestamps [s].
    pub gps_t: &'a [f64],
    /// GPS position, NED [m].
    pub gps: &'a [[f64; 3]],
    /// GPS velocity timestamps [s].
    pub gps_velocity_t: &'a [f64],
    /// GPS velocity, NED [m/s].
    pub gps_velocity: &'a [[f64; 3]],
    /// Barometer timestamps [s].
    pub baro_t: &'a [f64],
    /// Barometric height [m], above the barometer's own zero.
    pub baro: &'a [f64],
}

const STREAMS: [Stream; 7] = [
    Stream::Gyro,
    Stream::Accel,
    Stream::Inclinometer,
    Stream::Compass,
    Stream::Gps,
    Stream::GpsVelocity,
    Stream::Baro,
];

impl NavigationInputs<'_> {
    fn times(&self, s: Stream) -> &[f64] {
        match s {
            Stream::Gyro => self.gyro_t,
            Stream::Accel => self.accel_t,
            Stream::Inclinometer => self.inclinometer_t,
            Stream::Compass => self.compass_t,
            Stream::Gps => self.gps_t,
            Stream::GpsVelocity => self.gps_velocity_t,
            Stream::Baro => self.baro_t,
        }
    }

    /// Validates every stream before anything runs, so that no output is half-written.
    pub fn validate(&self) -> Result<()> {
        validate_stream("gyro_t", "gyro", self.gyro_t, self.gyro)?;
        validate_stream("accel_t", "accel", self.accel_t, self.accel)?;
        if !self.accel_clipped.is_empty() && self.accel_clipped.len() != self.accel.len() {
            return Err(Error::new(
                "accel_clipped",
                ErrorKind::LengthMismatch {
                    found: self.accel_clipped.len(),
                    expected: self.accel.len(),
                },
            ));
        }
        validate_stream(
            "inclinometer_t",
            "inclinometer",
            self.inclinometer_t,
            self.inclinometer,
        )?;
        validate_stream(
            "compass_t",
            "compass",
            self.compass_t,
            self.compass.as_chunks::<1>().0,
        )?;
        validate_stream("gps_t", "gps", self.gps_t, self.gps)?;
        validate_stream(
            "gps_velocity_t",
            "gps_velocity",
            self.gps_velocity_t,
            self.gps_velocity,
        )?;
        validate_stream("baro_t", "baro", self.baro_t, self.baro.as_chunks::<1>().0)
    }
}

/// Checks one stream: equal lengths, finite and non-decreasing times, finite values.
pub fn validate_stream<const D: usize>(
    time_field: &'static str,
    value_field: &'static str,
    t: &[f64],
    values: &[[f64; D]],
) -> Result<()> {
    if t.len() != values.len() {
        return Err(Error::new(
            value_field,
            ErrorKind::LengthMismatch {
                found: values.len(),
                expected: t.len(),
            },
        ));
    }
    let mut previous = f64::NEG_INFINITY;
    for (i, (&ti, v)) in t.iter().zip(values).enumerate() {
        previous = time_after(time_field, ti, previous).map_err(|e| e.at(i))?;
        for &x in v {
            finite(value_field, x).map_err(|e| e.at(i))?;
        }
    }
    Ok(())
}

/// Attitude part of the state after one gyro sample: the current-time output, and the
/// covariance of the filter at the fusion horizon.
#[derive(Debug, Clone, Copy)]
pub struct AttitudeState<'a> {
    /// Estimated attitude `[x, y, z, w]`, `w >= 0`, at the gyro sample's time.
    pub quaternion: [f64; 4],
    /// Estimated gyro bias [rad/s].
    pub gyro_bias: [f64; 3],
    /// Covariance of `[δθ, δb]` at the fusion horizon ([`Self::covariance_time`]).
    pub covariance: &'a Matrix6<f64>,
    /// Time of the fusion horizon the covariance describes [s] (the row's own time when
    /// every delay is 0).
    pub covariance_time: f64,
    /// Dead-reckoning attitude `[x, y, z, w]`.
    pub dead_reckoning: [f64; 4],
}

/// Position part of the state after one gyro sample.
#[derive(Debug, Clone, Copy)]
pub struct PositionState<'a, const N: usize> {
    /// Position, NED [m].
    pub position: [f64; 3],
    /// Velocity, NED [m/s].
    pub velocity: [f64; 3],
    /// Accelerometer bias [m/s²] (zero without the bias state).
    pub accel_bias: [f64; 3],
    /// Covariance of `[δr, δu(, δb_a)]` at the fusion horizon.
    pub covariance: &'a SMatrix<f64, N, N>,
    /// Dead-reckoning position [m].
    pub dead_reckoning_position: [f64; 3],
    /// Dead-reckoning velocity [m/s].
    pub dead_reckoning_velocity: [f64; 3],
}

/// Receives the outputs of [`run`].
pub trait NavigationSink<const N: usize> {
    /// State after gyro sample `k` at time `t`, once the attitude filter is initialised;
    /// `position` once the position filter is too.
    fn estimate(
        &mut self,
        k: usize,
        t: f64,
        attitude: &AttitudeState<'_>,
        position: Option<&PositionState<'_, N>>,
    );
    /// Outcome of sample `j` of aiding stream `stream`.
    fn aiding(&mut self, stream: Stream, j: usize, report: &UpdateReport);
    /// A filter reset part of its state at time `t` (of validity).
    fn reset(&mut self, kind: ResetKind, t: f64) {
        let _ = (kind, t);
    }
}

/// Counters of a batch run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavigationSummary {
    /// First gyro index with an attitude estimate (`gyro.len()` if never).
    pub first_attitude: usize,
    /// First gyro index with a position estimate (`gyro.len()` if never).
    pub first_position: usize,
    /// Inclinometer counters.
    pub inclinometer: SensorCounters,
    /// Compass counters.
    pub compass: SensorCounters,
    /// GPS position counters.
    pub gps: SensorCounters,
    /// GPS velocity counters.
    pub gps_velocity: SensorCounters,
    /// Barometer counters.
    pub baro: SensorCounters,
    /// Forced releases, lost events, resets, IMU gaps.
    pub health: NavigatorHealth,
}

/// Runs both filters and dead reckoning over a whole recording.
///
/// Samples are fed in order of their time stamps (ties: gyro, accelerometer, inclinometers,
/// compass, GPS, GPS velocity, barometer); each aiding sample is fused at its time of validity (stamp
/// minus its delay), met by interpolating the gyro rate and holding the acceleration. One
/// output row per gyro sample, after every sample stamped up to its time has arrived; the
/// rest is fused at the end and reported through the sink.
pub fn run<const N: usize>(
    config: &NavigatorConfig,
    inputs: &NavigationInputs<'_>,
    sink: &mut impl NavigationSink<N>,
) -> Result<NavigationSummary> {
    run_as::<N, f64>(config, inputs, sink)
}

/// [`run`] with the filters computing in the scalar `T` (`f32` to see what single precision
/// does to the estimate): the inputs are rounded to `T` as they enter, the outputs widened
/// to `f64` as they leave.
pub fn run_as<const N: usize, T: Real>(
    config: &NavigatorConfig,
    inputs: &NavigationInputs<'_>,
    sink: &mut impl NavigationSink<N>,
) -> Result<NavigationSummary> {
    inputs.validate()?;
    let mut nav = Navigator::<N, T>::new(config)?;
    let mut next = [0usize; STREAMS.len()];
    let n_gyro = inputs.gyro_t.len();
    let mut summary = NavigationSummary {
        first_attitude: n_gyro,
        first_position: n_gyro,
        ..NavigationSummary::default()
    };
    let mut pending_row: Option<usize> = None;
    // Time of each stream's next sample (+∞ once exhausted); validated finite above.
    let mut heads = [f64::INFINITY; STREAMS.len()];
    for s in STREAMS {
        heads[s as usize] = inputs.times(s).first().copied().unwrap_or(f64::INFINITY);
    }
    loop {
        // Head of the merge: earliest time, ties broken by stream order (strict < keeps the
        // first stream among equal times).
        let mut best = 0;
        for i in 1..STREAMS.len() {
            if heads[i] < heads[best] {
                best = i;
            }
        }
        let head = (heads[best] < f64::INFINITY).then(|| (heads[best], STREAMS[best]));
        if let Some(k) = pending_row {
            let due = match head {
                None => true,
                Some((t, s)) => s == Stream::Gyro || t > inputs.gyro_t[k],
            };
            if due {
                emit(&nav, k, inputs.gyro_t[k], sink, &mut summary);
                pending_row = None;
            }
        }
        let Some((t, stream)) = head else { break };
        let j = next[stream as usize];
        next[stream as usize] += 1;
        heads[stream as usize] = inputs
            .times(stream)
            .get(j + 1)
            .copied()
            .unwrap_or(f64::INFINITY);
        let at = |e: Error| e.at(j);
        match stream {
            Stream::Gyro => {
                nav.gyro(t, &array3(&inputs.gyro[j])).map_err(at)?;
                pending_row = Some(j);
            }
            Stream::Accel => {
                let clipped = inputs.accel_clipped.get(j).copied().unwrap_or(0);
                nav.accel_clipped(t, &array3(&inputs.accel[j]), clipped)
                    .map_err(at)?;
            }
            Stream::Inclinometer => {
                let [roll, pitch] = inputs.inclinometer[j];
                nav.inclinometers(t, T::of(roll), T::of(pitch))
                    .map_err(at)?;
            }
            Stream::Compass => {
                nav.compass(t, T::of(inputs.compass[j])).map_err(at)?;
            }
            Stream::Gps => {
                nav.gps(t, &array3(&inputs.gps[j])).map_err(at)?;
            }
            Stream::GpsVelocity => {
                nav.gps_velocity(t, &array3(&inputs.gps_velocity[j]))
                    .map_err(at)?;
            }
            Stream::Baro => {
                nav.baro(t, T::of(inputs.baro[j])).map_err(at)?;
            }
        }
        drain(&mut nav, sink);
    }
    nav.flush()?;
    drain(&mut nav, sink);
    summary.inclinometer = nav.sensor_counters(Stream::Inclinometer);
    summary.compass = nav.sensor_counters(Stream::Compass);
    summary.gps = nav.sensor_counters(Stream::Gps);
    summary.gps_velocity = nav.sensor_counters(Stream::GpsVelocity);
    summary.baro = nav.sensor_counters(Stream::Baro);
    summary.health = *nav.health();
    Ok(summary)
}

/// Hands the navigator's events to the sink.
fn drain<const N: usize, T: Real>(nav: &mut Navigator<N, T>, sink: &mut impl NavigationSink<N>) {
    while let Some(e) = nav.next_event() {
        match e {
            Event::Fused {
                stream,
                index,
                report,
                ..
            } => sink.aiding(stream, index as usize, &report),
            Event::Reset { kind, t } => sink.reset(kind, t),
        }
    }
}

fn emit<const N: usize, T: Real>(
    nav: &Navigator<N, T>,
    k: usize,
    t: f64,
    sink: &mut impl NavigationSink<N>,
    summary: &mut NavigationSummary,
) {
    let (Some(out), Some(dra)) = (nav.output(), nav.dead_reckoning_attitude()) else {
        return;
    };
    summary.first_attitude = summary.first_attitude.min(k);
    let att = out.attitude;
    let attitude_covariance = nav.attitude_covariance().map(T::to_f64);
    let attitude = AttitudeState {
        quaternion: widen(&to_xyzw(&att.q)),
        gyro_bias: widen(&att.bias.into()),
        covariance: &attitude_covariance,
        covariance_time: nav
            .attitude_covariance_time()
            .map_or(t, |tc| tc + nav.epoch()),
        dead_reckoning: widen(&to_xyzw(&dra.q)),
    };
    let covariance = nav.position_covariance().map(T::to_f64);
    let covariance = &covariance;
    let position = match (out.position.as_ref(), nav.dead_reckoning_position()) {
        (Some(p), Some(dr)) => {
            summary.first_position = summary.first_position.min(k);
            Some(PositionState {
                position: widen(&p.position.into()),
                velocity: widen(&p.velocity.into()),
                accel_bias: widen(&p.accel_bias.into()),
                covariance,
                dead_reckoning_position: widen(&dr.position.into()),
                dead_reckoning_velocity: widen(&dr.velocity.into()),
            })
        }
        _ => None,
    };
    sink.estimate(k, t, &attitude, position.as_ref());
}

/// `T` values widened to `f64`.
fn widen<T: Real, const D: usize>(a: &[T; D]) -> [f64; D] {
    a.map(T::to_f64)
}
