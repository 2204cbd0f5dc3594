// Real-sensor trouble on synthetic flights with exact truth: a vehicle already moving and
// turning at the start, bad first samples, persistent GPS offsets and glitches, compass
// jumps, and IMU gaps while turning. The filters must never lock out silently: each case
// either stays consistent or recovers by a counted, timestamped reset.
//
// The cases are shared: `recovery.rs` runs them on the cascade, `recovery_coupled.rs` on the
// coupled filter; `super::config()` is the structure's configuration.

use super::config;
use helistate_core::kalman::{ResetKind, UpdateOutcome, UpdateReport};
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, NavigationSummary, PositionState, Stream,
};
use helistate_core::rotation::{attitude_error, quat_from_xyzw};
use helistate_core::{NavigatorConfig, rotation};
use helistate_sim::kinematic::{Manoeuvre, Sine};
use helistate_sim::synthetic::{SyntheticRecording, SyntheticScenario, synthetic_recording};
use nalgebra::Vector3;

/// One output row: time, attitude error, its 1σ, position error, its 1σ (NaN before start).
#[derive(Debug, Clone, Copy)]
struct Row {
    t: f64,
    attitude_error: Vector3<f64>,
    attitude_sigma: Vector3<f64>,
    position_error: Vector3<f64>,
    position_sigma: Vector3<f64>,
}

#[derive(Default)]
struct Run {
    rows: Vec<Row>,
    compass: Vec<UpdateReport>,
    gps: Vec<UpdateReport>,
    inclinometer: Vec<UpdateReport>,
    resets: Vec<(ResetKind, f64)>,
    summary: NavigationSummary,
}

struct Sink<'a> {
    rec: &'a SyntheticRecording,
    run: Run,
}

impl<const N: usize> NavigationSink<N> for Sink<'_> {
    fn estimate(
        &mut self,
        _k: usize,
        t: f64,
        a: &AttitudeState<'_>,
        p: Option<&PositionState<'_, N>>,
    ) {
        // Rows are looked up in the truth by time: gaps remove IMU samples.
        let k = (t * 100.0).round() as usize;
        let q_true = quat_from_xyzw("truth", self.rec.truth_quaternion[k]).unwrap();
        let q = quat_from_xyzw("estimate", a.quaternion).unwrap();
        let d = a.covariance.diagonal().map(f64::sqrt);
        let nan = Vector3::repeat(f64::NAN);
        let (position_error, position_sigma) = p.map_or((nan, nan), |p| {
            let s = p.covariance.diagonal().map(f64::sqrt);
            (
                Vector3::from(self.rec.truth_position[k]) - Vector3::from(p.position),
                Vector3::new(s[0], s[1], s[2]),
            )
        });
        self.run.rows.push(Row {
            t,
            attitude_error: attitude_error(&q_true, &q),
            attitude_sigma: Vector3::new(d[0], d[1], d[2]),
            position_error,
            position_sigma,
        });
    }
    fn aiding(&mut self, stream: Stream, _j: usize, r: &UpdateReport) {
        match stream {
            Stream::Compass => self.run.compass.push(*r),
            Stream::Gps => self.run.gps.push(*r),
            Stream::Inclinometer => self.run.inclinometer.push(*r),
            _ => {}
        }
    }
    fn reset(&mut self, kind: ResetKind, t: f64) {
        self.run.resets.push((kind, t));
    }
}

/// Editable copies of a recording's streams.
#[derive(Clone)]
struct Streams {
    gyro_t: Vec<f64>,
    gyro: Vec<[f64; 3]>,
    accel_t: Vec<f64>,
    accel: Vec<[f64; 3]>,
    compass: Vec<f64>,
    gps: Vec<[f64; 3]>,
}

impl Streams {
    fn of(rec: &SyntheticRecording) -> Self {
        Self {
            gyro_t: rec.gyro_t.clone(),
            gyro: rec.gyro.clone(),
            accel_t: rec.accel_t.clone(),
            accel: rec.accel.clone(),
            compass: rec.compass.clone(),
            gps: rec.gps.clone(),
        }
    }

    /// Removes the IMU samples in `[from, to)`.
    fn imu_gap(mut self, from: f64, to: f64) -> Self {
        let keep = |t: &f64| *t < from || *t >= to;
        let g: Vec<usize> = (0..self.gyro_t.len())
            .filter(|&k| keep(&self.gyro_t[k]))
            .collect();
        self.gyro = g.iter().map(|&k| self.gyro[k]).collect();
        self.gyro_t = g.iter().map(|&k| self.gyro_t[k]).collect();
        let a: Vec<usize> = (0..self.accel_t.len())
            .filter(|&k| keep(&self.accel_t[k]))
            .collect();
        self.accel = a.iter().map(|&k| self.accel[k]).collect();
        self.accel_t = a.iter().map(|&k| self.accel_t[k]).collect();
        self
    }
}

fn run(config: &NavigatorConfig, rec: &SyntheticRecording, s: &Streams) -> Run {
    let inputs = NavigationInputs {
        gyro_t: &s.gyro_t,
        gyro: &s.gyro,
        accel_t: &s.accel_t,
        accel: &s.accel,
        inclinometer_t: &rec.inclinometer_t,
        inclinometer: &rec.inclinometer,
        compass_t: &rec.compass_t,
        compass: &s.compass,
        gps_t: &rec.gps_t,
        gps: &s.gps,
        ..NavigationInputs::default()
    };
    let mut sink = Sink {
        rec,
        run: Run::default(),
    };
    let summary = batch::run::<9>(config, &inputs, &mut sink).unwrap();
    sink.run.summary = summary;
    sink.run
}

/// The paper's sensors on a manoeuvre that starts at speed and turning: north 7.5 m/s, east
/// 7.1 m/s (|v| = 10.3 m/s) and yaw sweeping at up to 0.38 rad/s.
fn moving(duration: f64) -> SyntheticScenario {
    let mut m = Manoeuvre::lively();
    for p in &mut m.position {
        p.phase = 0.0;
    }
    m.euler[2] = Sine {
        amplitude: std::f64::consts::FRAC_PI_2,
        frequency: 0.38 / (std::f64::consts::TAU * std::f64::consts::FRAC_PI_2),
        phase: 0.0,
        offset: 0.2,
        rate: 0.0,
    };
    SyntheticScenario {
        manoeuvre: m,
        duration,
        ..SyntheticScenario::paper()
    }
}

/// Rows with every axis inside 3σ, read statistically: a consistent filter has 0.9973³ =
/// 0.992 of them; the bound allows twice the expected misses.
const INSIDE: f64 = 0.984;

/// After a recovery, the rows inside 3σ may fall short of the same seed's fault-free run by
/// this much (on the turning manoeuvre the fault-free filter itself has 0.972–0.997 of its
/// rows inside, seeds 0–4).
const SHORTFALL: f64 = 0.01;

/// Whether the rows from `from` on are inside 3σ as often as in the fault-free run (`clean`)
/// less [`SHORTFALL`], or [`INSIDE`] whichever is lower.
fn as_consistent_as(r: &Run, clean: &Run, from: f64) -> bool {
    [false, true].iter().all(|&attitude| {
        let f = inside_3_sigma(&r.rows, from, attitude);
        let c = inside_3_sigma(&clean.rows, from, attitude);
        let ok = f >= INSIDE.min(c - SHORTFALL);
        if !ok {
            eprintln!("inside 3σ from {from}: {f:.4} against {c:.4} without the fault");
        }
        ok
    })
}

/// Fraction of rows from `from` on whose error lies inside 3σ on every axis.
fn inside_3_sigma(rows: &[Row], from: f64, attitude: bool) -> f64 {
    let later: Vec<&Row> = rows.iter().filter(|r| r.t >= from).collect();
    let ok = later
        .iter()
        .filter(|r| {
            let (e, s) = if attitude {
                (r.attitude_error, r.attitude_sigma)
            } else {
                (r.position_error, r.position_sigma)
            };
            (0..3).all(|i| e[i].abs() <= 3.0 * s[i])
        })
        .count();
    ok as f64 / later.len() as f64
}

fn accepted_fraction(reports: &[UpdateReport]) -> f64 {
    let n = reports
        .iter()
        .filter(|r| r.outcome == UpdateOutcome::Accepted)
        .count();
    n as f64 / reports.len() as f64
}

#[test]
fn a_vehicle_moving_and_turning_at_the_start_is_tracked_from_its_first_fixes() {
    // Measured (seed 0): speed 10.3 m/s and yaw rate 0.38 rad/s at t = 0; every GPS fix after
    // the first (which starts the filter) accepted; rows from 1 s on with every axis inside
    // 3σ: position 0.9931, attitude 1.0000 (a consistent filter: 0.9973³ = 0.992).
    let rec = synthetic_recording(&moving(30.0), 0);
    let v0 = Vector3::from(rec.truth_velocity[0]).norm();
    assert!(v0 >= 5.0, "starts at {v0} m/s");
    let r = run(&config(), &rec, &Streams::of(&rec));
    assert_eq!(r.gps[0].outcome, UpdateOutcome::NotInitialised);
    assert!(
        r.gps[1..]
            .iter()
            .all(|g| g.outcome == UpdateOutcome::Accepted),
        "GPS accepted from the second fix"
    );
    let pos = inside_3_sigma(&r.rows, 1.0, false);
    let att = inside_3_sigma(&r.rows, 1.0, true);
    eprintln!("moving start: inside 3σ from 1 s: position {pos:.4}, attitude {att:.4}");
    assert!(pos >= INSIDE && att >= INSIDE);
    assert!(r.resets.is_empty());
    // The paper's prior (at rest ± 1 m/s) is what locked out before.
    let mut prior = config();
    prior.position.initial_velocity_source = helistate_core::position::VelocitySource::Prior;
    prior.position.gps_reset_timeout = 0.0;
    let p = run(&prior, &rec, &Streams::of(&rec));
    let rejected = p
        .gps
        .iter()
        .take(10)
        .filter(|g| g.outcome == UpdateOutcome::RejectedByGate)
        .count();
    eprintln!("with the at-rest prior: {rejected} of the first 10 fixes rejected");
    assert!(rejected >= 5);
}

/// A run with the GPS fixes in `[from, to)` moved north by `offset` metres.
fn gps_offset(from: f64, to: f64, offset: f64) -> (SyntheticRecording, Run) {
    let rec = synthetic_recording(&SyntheticScenario::paper(), 1);
    let mut s = Streams::of(&rec);
    for (j, &t) in rec.gps_t.iter().enumerate() {
        if t >= from && t < to {
            s.gps[j][0] += offset;
        }
    }
    let r = run(&config(), &rec, &s);
    (rec, r)
}

#[test]
fn a_permanent_gps_offset_causes_exactly_one_reset_after_the_timeout() {
    let (rec, r) = gps_offset(30.0, f64::INFINITY, 50.0);
    eprintln!("permanent 50 m offset: resets {:?}", r.resets);
    assert_eq!(r.resets.len(), 1);
    let (kind, t) = r.resets[0];
    assert_eq!(kind, ResetKind::GpsRejected);
    let timeout = config().position.gps_reset_timeout;
    assert!(
        t >= 30.0 + timeout && t <= 30.0 + timeout + 0.2 + 1e-9,
        "reset at {t}"
    );
    assert_eq!(r.summary.gps.resets, 1);
    // After it the filter follows the (offset) GPS again.
    let after: Vec<UpdateReport> = rec
        .gps_t
        .iter()
        .zip(&r.gps)
        .filter(|(tg, _)| **tg > t)
        .map(|(_, g)| *g)
        .collect();
    assert!(accepted_fraction(&after) >= 0.95);
}

#[test]
fn a_two_second_glitch_is_rejected_throughout_with_the_error_inside_3_sigma() {
    let (rec, r) = gps_offset(30.0, 32.0, 50.0);
    assert!(r.resets.is_empty());
    for (tg, g) in rec.gps_t.iter().zip(&r.gps) {
        if (30.0..32.0).contains(tg) {
            assert_eq!(g.outcome, UpdateOutcome::RejectedByGate, "fix at {tg}");
        }
    }
    let during = inside_3_sigma(&r.rows, 29.0, false);
    eprintln!("2 s glitch: position inside 3σ from 29 s on: {during:.4}");
    assert!(during >= INSIDE);
}

/// A run with the first compass reading shifted by `first` rad and the gyro z sample at
/// `spike_at` raised so that the integrated yaw jumps by `jump` rad.
fn heading_fault(first: f64, spike_at: f64, jump: f64) -> (SyntheticRecording, Run, Run) {
    let rec = synthetic_recording(&moving(60.0), 2);
    let mut s = Streams::of(&rec);
    s.compass[0] = rotation::wrap_angle(s.compass[0] + first);
    if let Some(k) = rec.gyro_t.iter().position(|&t| t >= spike_at) {
        // The trapezoid spreads one sample's excess over the two intervals it bounds.
        s.gyro[k][2] += jump / (rec.gyro_t[k + 1] - rec.gyro_t[k]);
    }
    let r = run(&config(), &rec, &s);
    let clean = run(&config(), &rec, &Streams::of(&rec));
    (rec, r, clean)
}

fn after(t: &[f64], reports: &[UpdateReport], from: f64) -> Vec<UpdateReport> {
    t.iter()
        .zip(reports)
        .filter(|(ti, _)| **ti > from)
        .map(|(_, x)| *x)
        .collect()
}

#[test]
fn a_compass_wrong_by_90_degrees_at_the_start_is_recovered_by_a_reset() {
    let (rec, r, clean) = heading_fault(std::f64::consts::FRAC_PI_2, f64::INFINITY, 0.0);
    eprintln!("first compass reading 90° off: resets {:?}", r.resets);
    let timeout = config().attitude.compass_reset_timeout;
    let kinds: Vec<ResetKind> = r.resets.iter().map(|r| r.0).collect();
    // The yaw reset, then position and velocity from the next fix: they had been integrated
    // with the wrong yaw.
    assert_eq!(
        kinds,
        [ResetKind::CompassRejected, ResetKind::FollowingAttitude]
    );
    let t = r.resets[0].1;
    assert!(t <= timeout + 0.1 + 1e-9, "reset at {t}");
    assert!(r.resets[1].1 <= t + 0.2 + 1e-9);
    assert_eq!(r.summary.compass.resets, 1);
    assert!(as_consistent_as(&r, &clean, t + 0.3));
    assert!(accepted_fraction(&after(&rec.gps_t, &r.gps, t + 0.3)) >= 0.95);
}

#[test]
fn a_30_degree_heading_jump_mid_flight_is_recovered_by_a_reset() {
    // The estimate's heading jumps (one corrupt gyro sample); the compass stays right.
    let (rec, r, clean) = heading_fault(0.0, 30.0, 30f64.to_radians());
    eprintln!("30° heading jump at 30 s: resets {:?}", r.resets);
    let timeout = config().attitude.compass_reset_timeout;
    let kinds: Vec<ResetKind> = r.resets.iter().map(|r| r.0).collect();
    // Turned about the tilted body axis, the estimate is wrong in roll and pitch as well: the
    // inclinometers reset those, the compass yaw, then the position filter follows.
    assert_eq!(
        kinds,
        [
            ResetKind::InclinometerRejected,
            ResetKind::CompassRejected,
            ResetKind::FollowingAttitude
        ]
    );
    let t = r.resets[1].1;
    assert!(
        t >= 30.0 + timeout && t <= 30.0 + timeout + 0.1 + 1e-9,
        "reset at {t}"
    );
    assert_eq!(r.summary.compass.resets, 1);
    for (name, times, reports) in [
        ("compass", &rec.compass_t, &r.compass),
        ("gps", &rec.gps_t, &r.gps),
    ] {
        let f = accepted_fraction(&after(times, reports, t + 0.3));
        assert!(f >= 0.95, "{name} accepted {f}");
    }
    assert!(as_consistent_as(&r, &clean, t + 0.3));
}

/// The lock-out cases of the issue: after the fault, ≥ 95 % of the later aiding is accepted
/// and the error is back inside 3σ within the reset timeout.
fn recovers(
    name: &str,
    rec: &SyntheticRecording,
    r: &Run,
    clean: &Run,
    fault_end: f64,
    timeout: f64,
) {
    let later = |t: &[f64], reports: &[UpdateReport]| -> Vec<UpdateReport> {
        t.iter()
            .zip(reports)
            .filter(|(ti, _)| **ti >= fault_end + timeout)
            .map(|(_, x)| *x)
            .collect()
    };
    let gps = accepted_fraction(&later(&rec.gps_t, &r.gps));
    let compass = accepted_fraction(&later(&rec.compass_t, &r.compass));
    let incl = accepted_fraction(&later(&rec.inclinometer_t, &r.inclinometer));
    let pos = inside_3_sigma(&r.rows, fault_end + timeout, false);
    let att = inside_3_sigma(&r.rows, fault_end + timeout, true);
    eprintln!(
        "{name}: resets {:?}; accepted after: GPS {gps:.3}, compass {compass:.3}, \
         inclinometer {incl:.3}; inside 3σ after: position {pos:.4}, attitude {att:.4}",
        r.resets
    );
    for f in [gps, compass, incl] {
        assert!(f >= 0.95, "{name}: accepted {f}");
    }
    assert!(
        as_consistent_as(r, clean, fault_end + timeout),
        "{name}: inside 3σ {pos} {att}"
    );
}

#[test]
fn a_first_gps_fix_1_m_off_recovers() {
    let rec = synthetic_recording(&SyntheticScenario::paper(), 0);
    let mut s = Streams::of(&rec);
    s.gps[0][0] += 1.0;
    let r = run(&config(), &rec, &s);
    let clean = run(&config(), &rec, &Streams::of(&rec));
    let timeout = config().position.gps_reset_timeout;
    assert_eq!(r.resets.len(), 1);
    recovers(
        "first GPS fix 1 m off",
        &rec,
        &r,
        &clean,
        0.0,
        timeout + 0.2,
    );
}

#[test]
fn a_first_compass_reading_0_3_rad_off_recovers() {
    let rec = synthetic_recording(&SyntheticScenario::paper(), 0);
    let mut s = Streams::of(&rec);
    s.compass[0] += 0.3;
    let r = run(&config(), &rec, &s);
    let clean = run(&config(), &rec, &Streams::of(&rec));
    let timeout = config().attitude.compass_reset_timeout;
    recovers(
        "first compass 0.3 rad off",
        &rec,
        &r,
        &clean,
        0.0,
        timeout + 0.3,
    );
}

#[test]
fn imu_gaps_while_turning_restart_the_filters_from_aiding() {
    for gap in [5.0, 10.0] {
        let rec = synthetic_recording(&moving(120.0), 0);
        let s = Streams::of(&rec).imu_gap(40.0, 40.0 + gap);
        let r = run(&config(), &rec, &s);
        let clean = run(&config(), &rec, &Streams::of(&rec));
        assert_eq!(r.summary.health.imu_gaps, 1);
        let gaps = r
            .resets
            .iter()
            .filter(|(k, _)| *k == ResetKind::ImuGap)
            .count();
        // One for the attitude filter, one for the position filter.
        assert_eq!(gaps, 2, "{:?}", r.resets);
        // The reset timeout the issue allows; the restart takes one aiding period.
        let timeout = config().position.gps_reset_timeout;
        recovers(
            &format!("{gap} s IMU gap"),
            &rec,
            &r,
            &clean,
            40.0 + gap,
            timeout,
        );
        // Attitude is back within a second.
        assert!(as_consistent_as(&r, &clean, 40.0 + gap + 1.0));
    }
}
