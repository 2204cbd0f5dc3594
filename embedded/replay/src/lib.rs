//! A SensorLog compiled into the binary (see `build.rs`), replayed through the helistate
//! [`Navigator`] in `f32` or `f64`: the same code on the Cortex-M4F firmware and on the host,
//! so that their outputs can be compared number for number (`scripts/embedded`).
#![no_std]

use helistate_core::navigator::{Navigator, NavigatorConfig, Stream};
use helistate_core::rotation::to_xyzw;
use helistate_core::{Real, Result};

mod gates {
    include!(concat!(env!("OUT_DIR"), "/gates.rs"));
}

// Generated data: a time of 3.14 s is a time, not an approximation of π.
#[allow(missing_docs, clippy::approx_constant)]
mod log {
    include!(concat!(env!("OUT_DIR"), "/log.rs"));
}

pub use log::SOURCE;

/// The navigator of the example: 9 position states (the paper's default: attitude coupling),
/// and buffers for a log without delays (4 IMU samples per stream, 4 waiting aiding samples,
/// 4 events): nothing waits for a fusion horizon, and the replay takes the events after
/// every call (one call makes at most two: a fusion and a reset).
pub type Nav<T> = Navigator<9, T, 4, 4, 4>;

/// A scalar the log's values are stored in.
pub trait Scalar: Real {
    /// The log's values in this type.
    fn values() -> &'static [[Self; 3]];
    /// Its name.
    const NAME: &'static str;
}

impl Scalar for f32 {
    fn values() -> &'static [[f32; 3]] {
        &log::VALUES_F32
    }
    const NAME: &'static str = "f32";
}

impl Scalar for f64 {
    fn values() -> &'static [[f64; 3]] {
        &log::VALUES_F64
    }
    const NAME: &'static str = "f64";
}

/// Bytes of the log's tables in the binary for scalar `T` (times, stream codes, values).
pub fn log_bytes<T: Scalar>() -> usize {
    core::mem::size_of_val(&log::TIMES)
        + core::mem::size_of_val(&log::STREAMS)
        + core::mem::size_of_val(T::values())
}

/// The final estimate of a replay and what it took.
#[derive(Debug, Clone, Copy)]
pub struct Outcome<T> {
    /// Attitude body → NED, `[x, y, z, w]`.
    pub quaternion: [T; 4],
    /// Gyro bias [rad/s].
    pub gyro_bias: [T; 3],
    /// Position, NED [m].
    pub position: [T; 3],
    /// Velocity, NED [m/s].
    pub velocity: [T; 3],
    /// Variances of the attitude error [rad²] and of the position error [m²].
    pub variances: [T; 6],
    /// IMU (gyro) samples replayed.
    pub imu_samples: u32,
    /// Aiding samples accepted: inclinometers, compass, GPS.
    pub accepted: [u64; 3],
    /// Resets of either filter.
    pub resets: u64,
    /// Clock ticks spent in the navigator's calls, as the caller's clock counts them.
    pub ticks: u64,
}

/// The paper's configuration, its gates given as the NIS thresholds of the paper's gate
/// probability (computed on the host at build time; the core here has no `gate-quantiles`).
pub fn config() -> NavigatorConfig {
    let mut c = NavigatorConfig::paper();
    let ([a1, a2, _], [p1, _, p3]) = (gates::ATTITUDE, gates::POSITION);
    c.attitude.inclinometer_gate = a2;
    c.attitude.compass_gate = a1;
    c.position.gps_gate = p3;
    c.position.gps_velocity_gate = p3;
    c.position.baro_gate = p1;
    c
}

/// Replays the whole log through a [`Nav<T>`] with `config` (the firmware's: [`config`]). `clock` reads
/// a monotonic tick count; it is read before and after every call into the navigator, so
/// that [`Outcome::ticks`] counts the navigator's work alone. Never inlined, so that the
/// navigator's code inlined into it is counted as the estimator's flash (`compare.py`).
#[inline(never)]
pub fn replay<T: Scalar>(
    config: &NavigatorConfig,
    mut clock: impl FnMut() -> u64,
) -> Result<Outcome<T>> {
    let mut nav = Nav::<T>::new(config)?;
    let values = T::values();
    let (mut ticks, mut imu_samples) = (0u64, 0u32);
    for (k, (&t, &stream)) in log::TIMES.iter().zip(&log::STREAMS).enumerate() {
        let v = &values[k];
        let start = clock();
        match stream {
            0 => {
                nav.gyro(t, v)?;
                imu_samples += 1;
            }
            1 => nav.accel(t, v)?,
            2 => nav.inclinometers(t, v[0], v[1]).map(drop)?,
            3 => nav.compass(t, v[0]).map(drop)?,
            4 => nav.gps(t, v).map(drop)?,
            5 => nav.gps_velocity(t, v).map(drop)?,
            _ => nav.baro(t, v[0]).map(drop)?,
        }
        // The events are the caller's to take; a firmware would act on them.
        while nav.next_event().is_some() {}
        ticks += clock().wrapping_sub(start);
    }
    let zero = [T::zero(); 3];
    let (att, pos) = match nav.output() {
        Some(o) => (Some(o.attitude), o.position),
        None => (None, None),
    };
    let pa = nav.attitude_covariance();
    let pp = nav.position_covariance();
    Ok(Outcome {
        quaternion: att.map_or([T::zero(); 4], |a| to_xyzw(&a.q)),
        gyro_bias: att.map_or(zero, |a| a.bias.into()),
        position: pos.map_or(zero, |p| p.position.into()),
        velocity: pos.map_or(zero, |p| p.velocity.into()),
        variances: [
            pa[(0, 0)],
            pa[(1, 1)],
            pa[(2, 2)],
            pp[(0, 0)],
            pp[(1, 1)],
            pp[(2, 2)],
        ],
        imu_samples,
        accepted: [
            nav.sensor_counters(Stream::Inclinometer).accepted,
            nav.sensor_counters(Stream::Compass).accepted,
            nav.sensor_counters(Stream::Gps).accepted,
        ],
        resets: nav.health().resets,
        ticks,
    })
}

/// Writes the outcome's estimate, one quantity per line, each value with enough digits to
/// identify it in its type (`{:e}` of `f32` and `f64` is the shortest exact form).
pub fn write_estimate<T: Scalar>(
    w: &mut impl core::fmt::Write,
    o: &Outcome<T>,
) -> core::fmt::Result {
    let line = |w: &mut dyn core::fmt::Write, name: &str, v: &[T]| -> core::fmt::Result {
        write!(w, "estimate {name}:")?;
        for x in v {
            write!(w, " {:e}", x.to_f64())?;
        }
        writeln!(w)
    };
    line(w, "quaternion", &o.quaternion)?;
    line(w, "gyro_bias", &o.gyro_bias)?;
    line(w, "position", &o.position)?;
    line(w, "velocity", &o.velocity)?;
    line(w, "variances", &o.variances)?;
    writeln!(
        w,
        "estimate counts: imu {} inclinometer {} compass {} gps {} resets {}",
        o.imu_samples, o.accepted[0], o.accepted[1], o.accepted[2], o.resets
    )
}
