//! A whole recording through the attitude filter and dead reckoning, without heap: inputs are
//! borrowed slices, outputs go to a caller's [`AttitudeSink`].

use super::{AttitudeConfig, AttitudeFilter, NominalAttitude, SensorCounters};
use crate::error::{Error, ErrorKind, Result, finite, time_after};
use crate::kalman::UpdateReport;
use crate::rotation::to_xyzw;
use nalgebra::Matrix6;

/// Time-stamped sensor streams of one recording (each stream sorted by its own time).
#[derive(Debug, Clone, Copy)]
pub struct AttitudeInputs<'a> {
    /// Gyro timestamps [s].
    pub gyro_t: &'a [f64],
    /// Gyro rates [rad/s], body frame.
    pub gyro: &'a [[f64; 3]],
    /// Inclinometer timestamps [s].
    pub inclinometer_t: &'a [f64],
    /// Inclinometer `[roll, pitch]` [rad].
    pub inclinometer: &'a [[f64; 2]],
    /// Compass timestamps [s].
    pub compass_t: &'a [f64],
    /// Compass heading [rad].
    pub compass: &'a [f64],
}

/// The filter's state after one gyro sample.
#[derive(Debug, Clone, Copy)]
pub struct AttitudeSample<'a> {
    /// Gyro sample time [s].
    pub t: f64,
    /// Estimated attitude `[x, y, z, w]`, `w >= 0`.
    pub quaternion: [f64; 4],
    /// Estimated gyro bias [rad/s].
    pub gyro_bias: [f64; 3],
    /// Covariance of `[δθ, δb]`.
    pub covariance: &'a Matrix6<f64>,
    /// Dead-reckoning attitude `[x, y, z, w]` (gyro only, from the same initial state).
    pub dead_reckoning: [f64; 4],
}

/// Receives the outputs of [`run`].
pub trait AttitudeSink {
    /// State after gyro sample `k` (only once the filter is initialised).
    fn estimate(&mut self, k: usize, sample: &AttitudeSample<'_>);
    /// Outcome of inclinometer sample `j`.
    fn inclinometer(&mut self, j: usize, report: &UpdateReport);
    /// Outcome of compass sample `j`.
    fn compass(&mut self, j: usize, report: &UpdateReport);
}

/// What a batch run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSummary {
    /// First gyro index with an estimate (`gyro.len()` if the filter never initialised).
    pub first_estimate: usize,
    /// Inclinometer counters.
    pub inclinometer: SensorCounters,
    /// Compass counters.
    pub compass: SensorCounters,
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

impl AttitudeInputs<'_> {
    /// Validates every stream before anything runs, so that no output is half-written.
    pub fn validate(&self) -> Result<()> {
        validate_stream("gyro_t", "gyro", self.gyro_t, self.gyro)?;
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
        )
    }
}

/// Runs the attitude filter and dead reckoning over a whole recording.
///
/// Events are merged in time order; an aiding sample stamped between two gyro samples is met
/// by extrapolating with the held rate, and one stamped with a gyro sample's time is applied
/// just after that sample.
pub fn run(
    config: &AttitudeConfig,
    inputs: &AttitudeInputs<'_>,
    sink: &mut impl AttitudeSink,
) -> Result<AttitudeSummary> {
    inputs.validate()?;
    let mut filter = AttitudeFilter::new(*config)?;
    let mut dead_reckoning: Option<NominalAttitude> = None;
    let mut cursor = AidingCursor::default();
    let mut first_estimate = inputs.gyro.len();

    for (k, (&t, gyro)) in inputs.gyro_t.iter().zip(inputs.gyro).enumerate() {
        cursor.drain(&mut filter, &mut dead_reckoning, inputs, sink, |ta| ta < t)?;
        filter.propagate(t, gyro).map_err(|e| e.at(k))?;
        if let Some(dr) = dead_reckoning.as_mut() {
            dr.integrate_gyro(t, gyro).map_err(|e| e.at(k))?;
        }
        cursor.drain(&mut filter, &mut dead_reckoning, inputs, sink, |ta| ta <= t)?;
        let (Some(nominal), Some(dr)) = (filter.nominal(), dead_reckoning.as_ref()) else {
            continue;
        };
        if first_estimate == inputs.gyro.len() {
            first_estimate = k;
        }
        sink.estimate(
            k,
            &AttitudeSample {
                t,
                quaternion: to_xyzw(&nominal.q),
                gyro_bias: nominal.bias.into(),
                covariance: filter.covariance(),
                dead_reckoning: to_xyzw(&dr.q),
            },
        );
    }
    cursor.drain(&mut filter, &mut dead_reckoning, inputs, sink, |_| true)?;
    Ok(AttitudeSummary {
        first_estimate,
        inclinometer: filter.inclinometer_counters,
        compass: filter.compass_counters,
    })
}

/// Position in the two aiding streams.
#[derive(Default)]
struct AidingCursor {
    inclinometer: usize,
    compass: usize,
}

impl AidingCursor {
    /// Applies, in time order, every pending aiding sample whose time satisfies `due`.
    ///
    /// Dead reckoning is forked from the filter the moment it initialises, before any update.
    fn drain(
        &mut self,
        filter: &mut AttitudeFilter,
        dead_reckoning: &mut Option<NominalAttitude>,
        inputs: &AttitudeInputs<'_>,
        sink: &mut impl AttitudeSink,
        due: impl Fn(f64) -> bool,
    ) -> Result<()> {
        loop {
            if dead_reckoning.is_none() {
                *dead_reckoning = filter.nominal().copied();
            }
            let ti = inputs
                .inclinometer_t
                .get(self.inclinometer)
                .copied()
                .filter(|&t| due(t));
            let tc = inputs
                .compass_t
                .get(self.compass)
                .copied()
                .filter(|&t| due(t));
            match (ti, tc) {
                (Some(a), Some(b)) if b < a => self.compass(filter, inputs, sink)?,
                (Some(_), _) => {
                    let j = self.inclinometer;
                    let [roll, pitch] = inputs.inclinometer[j];
                    let report = filter
                        .update_inclinometers(inputs.inclinometer_t[j], roll, pitch)
                        .map_err(|e| e.at(j))?;
                    sink.inclinometer(j, &report);
                    self.inclinometer += 1;
                }
                (None, Some(_)) => self.compass(filter, inputs, sink)?,
                (None, None) => return Ok(()),
            }
        }
    }

    fn compass(
        &mut self,
        filter: &mut AttitudeFilter,
        inputs: &AttitudeInputs<'_>,
        sink: &mut impl AttitudeSink,
    ) -> Result<()> {
        let j = self.compass;
        let report = filter
            .update_compass(inputs.compass_t[j], inputs.compass[j])
            .map_err(|e| e.at(j))?;
        sink.compass(j, &report);
        self.compass += 1;
        Ok(())
    }
}
