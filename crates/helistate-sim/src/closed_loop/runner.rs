//! The closed loop in one call: dynamics (RK4), the sensor suite, the Navigator (both filters
//! and dead reckoning) and the SDRE controller, whose state comes from the chosen source.
//!
//! Order within one dynamics step at `t = k Δt`: check for divergence, sample the sensors due
//! at `t` from the true state, feed them to the Navigator (IMU first, then inclinometers,
//! compass, GPS), record, run the controller if a control frame is due (its output takes
//! effect half an IMU period later), integrate to `t + Δt`.

use super::record::{Estimated, Record, SensorRecord};
use super::scenario::Scenario;
use super::suite::SensorState;
use crate::error::FieldError;
use crate::heli::{Controls, Helicopter, Loads, State, TrimCondition};
use crate::sdre::{CommandShaper, Sdre};
use helistate_core::kalman::{ResetKind, SensorCounters};
use helistate_core::navigator::{Event, Navigator, NavigatorHealth, Stream};
use helistate_core::rotation::attitude_error;
use helistate_core::scalar::{array3, widen_quaternion};
use helistate_core::{Real, Scalar};
use nalgebra::{Matrix6, UnitQuaternion, Vector3, Vector6};
use std::collections::VecDeque;

/// Where the controller's state comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedback {
    /// The true state.
    Truth,
    /// Raw measurements: attitude from inclinometers and compass, rates from the gyros,
    /// height from GPS, velocity from GPS differences, each held between samples.
    Sensors,
    /// Gyro and accelerometer integration from the filters' initial state, never aided.
    DeadReckoning,
    /// The two Kalman filters (rates: gyro minus the estimated bias).
    Filter,
}

impl Feedback {
    /// All sources, in the order of the paper's comparison.
    pub const ALL: [Feedback; 4] = [
        Feedback::Truth,
        Feedback::Sensors,
        Feedback::DeadReckoning,
        Feedback::Filter,
    ];

    /// Name used in files and the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Feedback::Truth => "truth",
            Feedback::Sensors => "sensors",
            Feedback::DeadReckoning => "dead_reckoning",
            Feedback::Filter => "filter",
        }
    }

    /// Parses a [`Feedback::name`].
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

impl Scenario {
    /// Checks that `feedback` can ever be had: every source but the truth needs the
    /// inclinometers, the compass and the GPS to say something, so a sensor in dropout for the
    /// whole run would leave the aircraft on trim controls with an estimate of NaN throughout.
    pub fn check_feedback(&self, feedback: Feedback) -> Result<(), FieldError> {
        if feedback == Feedback::Truth {
            return Ok(());
        }
        match self.sensors.silent_throughout(self.duration) {
            None => Ok(()),
            Some(field) => Err(FieldError::new(
                field,
                format!(
                    "the dropouts cover the whole run (0–{} s): feedback \"{}\" would never have \
                     an estimate and the aircraft would fly on its trim controls throughout",
                    self.duration,
                    feedback.name()
                ),
            )),
        }
    }
}

/// Why a run stopped early (an invalid scenario stops it at t = 0).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("at t = {time:.3} s: {message}")]
pub struct SimError {
    /// Simulation time [s].
    pub time: f64,
    /// What happened.
    pub message: String,
}

/// Limits beyond which the run is declared divergent.
const MAX_TILT: f64 = 85.0 * std::f64::consts::PI / 180.0;
/// Advance ratio beyond which the quasi-steady rotor model is not valid (NASA TP-1285's flapping forms hold to μ ≈ 0.4).
const MAX_ADVANCE_RATIO: f64 = 0.45;
/// Tip-path-plane tilt beyond which the rotor has left its linear flapping range [rad].
const MAX_FLAPPING: f64 = 0.35;

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct SimOutput {
    /// Time series at the IMU rate.
    pub record: Record,
    /// The raw sensor streams (what a flight log would hold).
    pub sensors: SensorRecord,
    /// Control frames whose Riccati solve failed and reused the last good gain.
    pub fallbacks: u32,
    /// Control frames.
    pub frames: u32,
    /// Filter resets: why, and the time of validity of the measurement that made them.
    pub resets: Vec<(ResetKind, f64)>,
    /// The Navigator's per-sensor counters and health at the end of the run.
    pub counters: NavigationCounters,
}

/// Per-sensor counters and health of the Navigator at the end of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct NavigationCounters {
    /// Inclinometers.
    pub inclinometer: SensorCounters,
    /// Compass.
    pub compass: SensorCounters,
    /// GPS position.
    pub gps: SensorCounters,
    /// Forced releases, lost events, resets, IMU gaps.
    pub health: NavigatorHealth,
}

impl NavigationCounters {
    fn of<const N: usize, T: Real>(nav: &Navigator<N, T>) -> Self {
        Self {
            inclinometer: nav.sensor_counters(Stream::Inclinometer),
            compass: nav.sensor_counters(Stream::Compass),
            gps: nav.sensor_counters(Stream::Gps),
            health: *nav.health(),
        }
    }
}

/// Runs `scenario` with the controller fed from `feedback`, noise drawn from `seed`.
pub fn simulate(scenario: &Scenario, feedback: Feedback, seed: u64) -> Result<SimOutput, SimError> {
    scenario
        .validate()
        .and_then(|()| scenario.check_feedback(feedback))
        .map_err(|e| SimError {
            time: 0.0,
            message: format!("invalid scenario: {e}"),
        })?;
    let nav_error = |e: helistate_core::Error| SimError {
        time: 0.0,
        message: format!("estimator: {e}"),
    };
    let cfg = &scenario.estimator;
    match (cfg.states(), cfg.scalar) {
        (6, Scalar::F64) => run::<6, f64>(
            scenario,
            feedback,
            seed,
            Navigator::new(cfg).map_err(nav_error)?,
        ),
        (6, Scalar::F32) => run::<6, f32>(
            scenario,
            feedback,
            seed,
            Navigator::new(cfg).map_err(nav_error)?,
        ),
        (9, Scalar::F64) => run::<9, f64>(
            scenario,
            feedback,
            seed,
            Navigator::new(cfg).map_err(nav_error)?,
        ),
        (9, Scalar::F32) => run::<9, f32>(
            scenario,
            feedback,
            seed,
            Navigator::new(cfg).map_err(nav_error)?,
        ),
        (n, _) => Err(SimError {
            time: 0.0,
            message: format!("unsupported number of position states {n}"),
        }),
    }
}

/// The truth at one IMU sample, for sensors with latency and for scoring the filters at
/// their fusion horizon.
#[derive(Debug, Clone, Copy)]
struct Past {
    t: f64,
    euler: [f64; 3],
    position: Vector3<f64>,
    attitude: UnitQuaternion<f64>,
    velocity_ned: Vector3<f64>,
    gyro_bias: Vector3<f64>,
}

/// The latest raw measurements, held between samples.
#[derive(Debug, Clone, Copy, Default)]
struct Held {
    gyro: Option<Vector3<f64>>,
    roll_pitch: Option<[f64; 2]>,
    yaw: Option<f64>,
    gps: Option<(f64, Vector3<f64>)>,
    gps_velocity: Option<Vector3<f64>>,
}

fn run<const N: usize, T: Real>(
    sc: &Scenario,
    feedback: Feedback,
    seed: u64,
    mut nav: Navigator<N, T>,
) -> Result<SimOutput, SimError> {
    let heli = Helicopter::new(sc.vehicle.clone());
    let trim = heli
        .trim(TrimCondition {
            airspeed: 0.0,
            climb_rate: 0.0,
            sideslip: 0.0,
        })
        .map_err(|e| SimError {
            time: 0.0,
            message: format!("hover trim failed: {e}"),
        })?;
    let dt = sc.dynamics_step;
    let steps = |rate: f64| (1.0 / (rate * dt)).round() as usize;
    let (imu_n, ctl_n) = (steps(sc.sensors.imu.rate), steps(sc.control_rate));
    let (compass_n, incl_n, gps_n) = (
        steps(sc.sensors.compass.rate),
        steps(sc.sensors.inclinometer.rate),
        steps(sc.sensors.gps.rate),
    );
    // A barometer only with a rate; none in the paper's suite.
    let baro_n = (sc.sensors.baro.rate > 0.0).then(|| steps(sc.sensors.baro.rate));
    let start_down = trim.state.position.z;
    let total = (sc.duration / dt).round() as usize;
    // Latencies in IMU periods (validated), and the truth of the last samples they reach back to.
    let rate = sc.sensors.imu.rate;
    let lag = |l: f64| (l * rate).round() as usize;
    let (incl_lag, compass_lag, gps_lag) = (
        lag(sc.sensors.inclinometer.latency),
        lag(sc.sensors.compass.latency),
        lag(sc.sensors.gps.latency),
    );
    // The filters' own lag (their fusion horizon) reaches back as well.
    let horizon_lag = lag(sc.estimator.delays.max()) + 1;
    let mut history =
        TruthHistory::new(incl_lag.max(compass_lag).max(gps_lag).max(horizon_lag) + 1);
    let mut resets = Vec::new();
    let mut sensors = SensorState::new(
        &sc.sensors,
        seed,
        crate::vibration::Rotors::of(&sc.vehicle),
        1.0 / sc.dynamics_step,
    );
    let mut ctl = Sdre::with_spec(&trim, &sc.controller);
    let mut s = trim.state;
    let mut u: Controls = trim.controls;
    let mut held = Held::default();
    let mut shaper = CommandShaper::new(&sc.command, trim.phi, trim.theta);
    let mut rec = Record::with_capacity(total / imu_n + 1);
    let mut raw = SensorRecord::default();
    let mut frames = 0;
    // The controller's output takes effect half an IMU period after the samples it used (a
    // computation delay). Besides being realistic, this puts every control step in the middle
    // of an accelerometer interval, where the filter's trapezoidal integration of the
    // point-sampled specific force is exact; a step at a sample instant would be seen from
    // the wrong side.
    let mut delay = ControlDelay::new(imu_n / 2);
    let nav_err = |t: f64| {
        move |e: helistate_core::Error| SimError {
            time: t,
            message: format!("estimator: {e}"),
        }
    };
    for k in 0..=total {
        let t = k as f64 * dt;
        let (phi, theta, psi) = s.attitude.euler_angles();
        check_state(&s, t).map_err(|e| lockouts(e, &nav, t))?;
        if k % imu_n == 0 {
            let (_, loads) = heli.derivative(&s, &u);
            check_rotor(&loads, t).map_err(|e| lockouts(e, &nav, t))?;
            let gravity_body = s.attitude.inverse()
                * Vector3::new(0.0, 0.0, sc.vehicle.body.mass * crate::heli::model::G);
            let specific_force = (loads.force - gravity_body) / sc.vehicle.body.mass;
            sensors.sense_specific_force(&sc.sensors.inclinometer, t, &specific_force);
            let (w, f, clipped) = sensors.imu(&sc.sensors, t, &s.rates, &specific_force);
            nav.gyro(t, &array3(&w.into())).map_err(nav_err(t))?;
            // The IMU reports which axes clipped, as real ones do (PX4 logs it per axis).
            nav.accel_clipped(t, &array3(&f.into()), clipped & 0b111)
                .map_err(nav_err(t))?;
            held.gyro = Some(w);
            raw.push_imu(t, w.into(), f.into(), clipped);
            history.push(Past {
                t,
                euler: [phi, theta, psi],
                position: s.position,
                attitude: s.attitude,
                velocity_ned: s.attitude * s.velocity,
                gyro_bias: sensors.gyro_bias(),
            });
        }
        let past = |n: usize| history.ago(n);
        if k % incl_n == 0
            && let Some(m) = {
                let p = past(incl_lag).euler;
                let [roll, pitch] = sensors.sensed_tilt().unwrap_or([p[0], p[1]]);
                sensors.inclinometers(&sc.sensors.inclinometer, t, roll, pitch)
            }
        {
            nav.inclinometers(t, T::of(m[0]), T::of(m[1]))
                .map_err(nav_err(t))?;
            held.roll_pitch = Some(m);
            raw.push_inclinometer(t, m);
        }
        if k % compass_n == 0
            && let Some(m) = sensors.compass(&sc.sensors.compass, t, past(compass_lag).euler[2])
        {
            nav.compass(t, T::of(m)).map_err(nav_err(t))?;
            held.yaw = Some(m);
            raw.push_compass(t, m);
        }
        if k % gps_n == 0
            && let Some(m) = sensors.gps(&sc.sensors.gps, t, &past(gps_lag).position)
        {
            nav.gps(t, &array3(&m)).map_err(nav_err(t))?;
            let m = Vector3::from(m);
            if let Some((t0, p0)) = held.gps {
                held.gps_velocity = Some((m - p0) / (t - t0));
            }
            held.gps = Some((t, m));
            raw.push_gps(t, m.into());
        }
        if baro_n.is_some_and(|n| k % n == 0) {
            // The barometer has no transport delay: its reading is of the present.
            let h = sensors.baro(t, start_down - s.position.z);
            nav.baro(t, T::of(h)).map_err(nav_err(t))?;
            raw.push_baro(t, h);
        }
        while let Some(e) = nav.next_event() {
            if let Event::Reset { kind, t } = e {
                resets.push((kind, t));
            }
        }
        let (record_due, control_due) = (k % imu_n == 0, k % ctl_n == 0);
        let (filter, dead_reckoning, measured) = if record_due || control_due {
            (
                filter_estimate(&nav, &held),
                dead_reckoning_estimate(&nav, &held),
                sensor_estimate(&held),
            )
        } else {
            (None, None, None)
        };
        if record_due {
            let bias = sensors.gyro_bias();
            rec.push(
                t,
                &s,
                &bias,
                &u,
                shaper.current(),
                [filter.as_ref(), dead_reckoning.as_ref(), measured.as_ref()],
            );
            let (nees, error) = nees(&nav, &history);
            rec.push_consistency(nees, error, sigmas(&nav));
        }
        if control_due {
            frames += 1;
            let ctl_dt = ctl_n as f64 * dt;
            let shaped = shaper.advance(t, ctl_dt);
            let source = match feedback {
                Feedback::Truth => Some(s),
                Feedback::Filter => filter.map(|e| e.state()),
                Feedback::DeadReckoning => dead_reckoning.map(|e| e.state()),
                Feedback::Sensors => measured.map(|e| e.state()),
            };
            // Until the source has a first estimate the aircraft holds its trim controls.
            if let Some(x) = source {
                delay.schedule(k, ctl.control(&heli, &x, &shaped, ctl_dt));
            }
        }
        if let Some(next) = delay.due(k) {
            u = next;
        }
        if k < total {
            s = heli.step(&s, &u, dt);
        }
    }
    Ok(SimOutput {
        record: rec,
        sensors: raw,
        fallbacks: ctl.fallbacks,
        frames,
        resets,
        counters: NavigationCounters::of(&nav),
    })
}

/// `e` with what the estimator had stopped fusing when the aircraft was lost: a rejection
/// streak of GPS, inclinometers or compass of more than a second, which the filter would
/// have resolved by a reset only later (a loss the estimate caused names its cause).
fn lockouts<const N: usize, T: Real>(mut e: SimError, nav: &Navigator<N, T>, t: f64) -> SimError {
    let epoch = nav.epoch();
    let streams = [
        ("GPS fix", nav.rejected_since(Stream::Gps)),
        (
            "inclinometer reading",
            nav.rejected_since(Stream::Inclinometer),
        ),
        ("compass reading", nav.rejected_since(Stream::Compass)),
    ];
    let streaks: Vec<String> = streams
        .iter()
        .filter_map(|(what, since)| {
            let since = (*since)? + epoch;
            (t - since > 1.0).then(|| format!("every {what} since t = {since:.2} s"))
        })
        .collect();
    if !streaks.is_empty() {
        e.message = format!(
            "{} (the estimator had rejected {})",
            e.message,
            streaks.join(", ")
        );
    }
    e
}

/// A divergence: a non-finite state or a tilt the controller cannot come back from.
fn check_state(s: &State, t: f64) -> Result<(), SimError> {
    let finite = [s.position, s.velocity, s.rates]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
        && s.attitude.coords.iter().all(|x| x.is_finite());
    if !finite {
        return Err(SimError {
            time: t,
            message: "state is not finite".into(),
        });
    }
    let (phi, theta, _) = s.attitude.euler_angles();
    if phi.abs() > MAX_TILT || theta.abs() > MAX_TILT {
        return Err(SimError {
            time: t,
            message: format!(
                "attitude beyond ±85° (roll {:.1}°, pitch {:.1}°): the controller lost the aircraft",
                phi.to_degrees(),
                theta.to_degrees()
            ),
        });
    }
    Ok(())
}

/// The rotor outside its model's validity (advance ratio, flapping).
fn check_rotor(loads: &Loads, t: f64) -> Result<(), SimError> {
    if loads.advance_ratio > MAX_ADVANCE_RATIO {
        return Err(SimError {
            time: t,
            message: format!(
                "advance ratio {:.3} beyond the rotor model's validity ({MAX_ADVANCE_RATIO})",
                loads.advance_ratio
            ),
        });
    }
    let tilt = loads.flapping[0].hypot(loads.flapping[1]);
    if tilt > MAX_FLAPPING {
        return Err(SimError {
            time: t,
            message: format!(
                "rotor flapping {:.1}° beyond {:.0}°",
                tilt.to_degrees(),
                MAX_FLAPPING.to_degrees()
            ),
        });
    }
    Ok(())
}

/// The truth at the last IMU samples, newest first, for sensors with latency.
struct TruthHistory {
    samples: VecDeque<Past>,
    keep: usize,
}

impl TruthHistory {
    fn new(keep: usize) -> Self {
        Self {
            samples: VecDeque::with_capacity(keep),
            keep,
        }
    }

    fn push(&mut self, p: Past) {
        if self.samples.len() == self.keep {
            self.samples.pop_back();
        }
        self.samples.push_front(p);
    }

    /// Truth `n` IMU periods ago (or the oldest kept, at the start of the run).
    fn ago(&self, n: usize) -> Past {
        self.samples[n.min(self.samples.len() - 1)]
    }

    /// Truth at the kept IMU sample nearest to `t` (the filters' states sit on IMU samples,
    /// or on aiding samples stamped at IMU instants).
    fn at(&self, t: f64) -> Past {
        let newest = self.samples[0];
        let period = match self.samples.get(1) {
            Some(p) => newest.t - p.t,
            None => return newest,
        };
        let n = ((newest.t - t) / period).round().max(0.0) as usize;
        self.ago(n)
    }
}

/// The controller's output takes effect `delay` dynamics steps after the samples it used (a
/// computation delay).
struct ControlDelay {
    delay: usize,
    pending: Option<(usize, Controls)>,
}

impl ControlDelay {
    fn new(delay: usize) -> Self {
        Self {
            delay,
            pending: None,
        }
    }

    /// Controls computed at step `k`.
    fn schedule(&mut self, k: usize, u: Controls) {
        self.pending = Some((k + self.delay, u));
    }

    /// The controls that take effect at step `k`, if any.
    fn due(&mut self, k: usize) -> Option<Controls> {
        match self.pending {
            Some((at, u)) if k >= at => {
                self.pending = None;
                Some(u)
            }
            _ => None,
        }
    }
}

/// The filters' current-time output (the controller never sees the delayed horizon).
fn filter_estimate<const N: usize, T: Real>(
    nav: &Navigator<N, T>,
    held: &Held,
) -> Option<Estimated> {
    let o = nav.output()?;
    let p = o.position?;
    Some(Estimated {
        position: p.position.map(T::to_f64),
        velocity_ned: p.velocity.map(T::to_f64),
        attitude: widen_quaternion(&o.attitude.q),
        rates: held.gyro? - o.attitude.bias.map(T::to_f64),
    })
}

fn dead_reckoning_estimate<const N: usize, T: Real>(
    nav: &Navigator<N, T>,
    held: &Held,
) -> Option<Estimated> {
    let a = nav.dead_reckoning_attitude()?;
    let p = nav.dead_reckoning_position()?;
    Some(Estimated {
        position: p.position.map(T::to_f64),
        velocity_ned: p.velocity.map(T::to_f64),
        attitude: widen_quaternion(&a.q),
        rates: held.gyro? - a.bias.map(T::to_f64),
    })
}

fn sensor_estimate(held: &Held) -> Option<Estimated> {
    let [roll, pitch] = held.roll_pitch?;
    let (_, gps) = held.gps?;
    Some(Estimated {
        position: gps,
        velocity_ned: held.gps_velocity.unwrap_or_else(Vector3::zeros),
        attitude: UnitQuaternion::from_euler_angles(roll, pitch, held.yaw?),
        rates: held.gyro?,
    })
}

/// NEES of the attitude filter `[δθ, δb]` and of the position filter's `[δr, δu]` marginal,
/// each at its fusion horizon against the truth of that time (NaN until the filter has
/// initialised); and the attitude [rad] and position [m] errors there.
///
/// The filters step their covariances once per `covariance_period`, so between steps a
/// covariance can be one IMU interval older than the state (IMU faster than 133 Hz). A copy of
/// each filter is flushed to the state's time first, so state and covariance describe the
/// same instant; the filters themselves are left alone.
fn nees<const N: usize, T: Real>(
    nav: &Navigator<N, T>,
    history: &TruthHistory,
) -> ([f64; 2], [f64; 2]) {
    let mut out = [f64::NAN; 2];
    let mut error = [f64::NAN; 2];
    let horizon = nav.flushed_horizon();
    if let Some((a, cov)) = horizon.attitude {
        let truth = history.at(a.t);
        let d = attitude_error(&truth.attitude, &widen_quaternion(&a.q));
        let db = truth.gyro_bias - a.bias.map(T::to_f64);
        let e = Vector6::new(d.x, d.y, d.z, db.x, db.y, db.z);
        out[0] = quadratic(&cov.map(T::to_f64), &e);
        error[0] = d.norm();
    }
    if let Some((p, cov)) = horizon.position {
        let truth = history.at(p.t);
        let dr = truth.position - p.position.map(T::to_f64);
        let dv = truth.velocity_ned - p.velocity.map(T::to_f64);
        let e = Vector6::new(dr.x, dr.y, dr.z, dv.x, dv.y, dv.z);
        let cov: Matrix6<f64> = cov.fixed_view::<6, 6>(0, 0).into_owned().map(T::to_f64);
        out[1] = quadratic(&cov, &e);
        error[1] = dr.norm();
    }
    (out, error)
}

/// Standard deviations of `δθ`, `δr`, `δu` from the filters' covariance diagonals (with
/// their vibration jitter).
fn sigmas<const N: usize, T: Real>(nav: &Navigator<N, T>) -> [f64; 9] {
    let mut out = [f64::NAN; 9];
    if nav.attitude_nominal().is_some() {
        let p = nav.attitude_covariance();
        for i in 0..3 {
            out[i] = p[(i, i)].to_f64().sqrt();
        }
    }
    if nav.position_nominal().is_some() {
        let p = nav.position_covariance();
        for i in 0..6 {
            out[3 + i] = p[(i, i)].to_f64().sqrt();
        }
    }
    out
}

fn quadratic(p: &Matrix6<f64>, e: &Vector6<f64>) -> f64 {
    p.cholesky().map_or(f64::NAN, |c| e.dot(&c.solve(e)))
}
