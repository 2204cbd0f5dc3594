//! Barometric height, for both structures (docs/EQUATIONS.md B1–B6).
//!
//! A barometer measures height above its own zero, `h = −r_d + b + ε` (B1): its zero is
//! unknown and drifts with temperature and weather, so its bias `b` is estimated, as a scalar
//! random walk beside the filter (B2), as PX4 EKF2 estimates the bias of each height source
//! that is not its reference (`aid_sources/barometer/baro_height_control.cpp`, its
//! `BiasEstimator`). Here the barometer is the filters' height reference while it is accepted,
//! as in ArduPilot EKF3 (`EK3_SRC1_POSZ = baro`): the filter fuses the bias-corrected
//! reading (B3), the bias learns from the reading against GPS height (B4), and GPS height is
//! then not fused into the filter (its information arrives through the bias; fused twice it
//! would be counted twice, and the bias's error, common to every reading, would not be in
//! the filter's covariance at all). The estimate's height error is then the filter's plus the
//! bias's, independent of each other: the reported down variance is their sum (B6).
//! Near the ground the rotor's downwash raises the static pressure and the barometer reads
//! low, by an amount it cannot tell from its bias: below a height above the start it is not
//! used and its bias learns nothing, and GPS holds the height (B3b). PX4 EKF2 fuses such
//! readings one-sidedly instead, through a dead zone (`EKF2_GND_EFF_DZ`), because there the
//! barometer is often the only height; here GPS is the height then, so the dead zone's
//! one-sided information is given up for a statistic that stays the barometer's (its NIS
//! otherwise mixes the downwash in). A barometer rejected for its
//! timeout has its bias reset to the estimate (B5); while it is rejected, GPS height is fused
//! again.

use crate::kalman::{self, ResetKind, SensorCounters, UpdateOutcome, UpdateReport};
use crate::position::PositionConfig;
use crate::scalar::Real;

/// A barometer reading at most this far [s] from a GPS fix is compared with it for the bias.
pub const GPS_PAIRING: f64 = 0.1;

/// The barometer is the height reference while its last accepted reading is at most this old
/// [s]; after it GPS height is fused again.
pub const REFERENCE_TIMEOUT: f64 = 1.0;

/// The filter's height before a barometer update: down position [m] and its variance [m²].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightPrior<T: Real = f64> {
    /// Down position `r̂_d` [m].
    pub down: T,
    /// Its variance `P_dd` [m²].
    pub variance: T,
}

/// The barometer's bias estimate, the ground's height and the barometer's counters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaroHeight<T: Real = f64> {
    /// Bias `b̂` [m], its variance [m²] and the time it describes.
    bias: Option<(T, T, f64)>,
    /// The ground's reading: the first one (the vehicle starts on it). The barometer's own
    /// height above it says when the vehicle is near the ground: to its noise, where the
    /// filter's, from a first GPS fix of metres, would say so only to that fix's error.
    ground: Option<T>,
    /// The last reading: its time, height, and whether it was in ground effect.
    last_reading: Option<(f64, T, bool)>,
    /// Time of the last accepted reading.
    last_accepted: Option<f64>,
    /// Start of the current unbroken run of rejections.
    rejected_since: Option<f64>,
    last_reset: Option<(ResetKind, f64)>,
    /// The bias's random walk [m/√s].
    walk: f64,
    /// Whether it was the reference at the last [`Self::left_reference`].
    was_reference: bool,
    /// Counters of the barometer's updates.
    pub counters: SensorCounters,
}

impl<T: Real> BaroHeight<T> {
    /// A barometer whose bias walks `c.baro_bias_random_walk` [m/√s].
    pub fn new(c: &PositionConfig) -> Self {
        Self {
            walk: c.baro_bias_random_walk,
            ..Self::default()
        }
    }

    /// The bias estimate [m] and its standard deviation [m], once the first reading came.
    pub fn bias(&self) -> Option<(T, T)> {
        self.bias
            .map(|(b, var, _)| (b, kalman::standard_deviation(var)))
    }

    /// Whether the barometer is the height reference at `t`: a reading accepted within
    /// [`REFERENCE_TIMEOUT`], the last one out of ground effect (GPS height is then not fused
    /// into the filter).
    pub fn is_reference(&self, t: f64) -> bool {
        self.bias.is_some()
            && self
                .last_accepted
                .is_some_and(|ta| t - ta <= REFERENCE_TIMEOUT)
            && self
                .last_reading
                .is_some_and(|(_, _, ground_effect)| !ground_effect)
    }

    /// At `t`: if the barometer has stopped being the height reference since the last call,
    /// the bias's variance, which the filter's height must now carry itself (its error stays
    /// in the height when GPS takes over); `None` otherwise.
    pub fn left_reference(&mut self, t: f64) -> Option<T> {
        let now = self.is_reference(t);
        let left = self.was_reference && !now;
        self.was_reference = now;
        left.then(|| self.bias_at(t).map_or(T::zero(), |(_, var)| var))
    }

    /// The variance [m²] the bias adds to the estimate's height at `t` (B6): the bias's while
    /// the barometer is the reference, else none.
    pub fn height_variance(&self, t: f64) -> T {
        match self.bias {
            Some((_, var, tb)) if self.is_reference(t) => var + self.walked(tb, t),
            _ => T::zero(),
        }
    }

    /// The last reset, and when.
    pub fn last_reset(&self) -> Option<(ResetKind, f64)> {
        self.last_reset
    }

    /// Time of the first rejection of the current unbroken run (`None` while accepted).
    pub fn rejected_since(&self) -> Option<f64> {
        self.rejected_since
    }

    /// Forgets the bias (the filter's height was reset: the next reading sets it again). The
    /// ground stays where it was: the frame is the same.
    pub fn forget_bias(&mut self) {
        self.bias = None;
        self.last_accepted = None;
        self.rejected_since = None;
    }

    /// B2: the variance the bias gains walking from `from` to `to`.
    fn walked(&self, from: f64, to: f64) -> T {
        T::zero().max(T::of(self.walk * self.walk * (to - from).max(0.0)))
    }

    /// The bias carried to `t`, with its variance.
    fn bias_at(&self, t: f64) -> Option<(T, T)> {
        self.bias.map(|(b, var, tb)| (b, var + self.walked(tb, t)))
    }

    /// A reading `height` [m] at `t` against the filter's `prior` there; `update(y, r, gate)`
    /// applies the scalar update of the down position with innovation `y`, noise `r` and NIS
    /// threshold `gate`, and reports it. The first reading sets the bias so that the barometer
    /// agrees with the estimate (reported as before initialisation).
    pub fn fuse(
        &mut self,
        t: f64,
        height: T,
        prior: HeightPrior<T>,
        c: &PositionConfig,
        update: impl FnOnce(T, T, T) -> UpdateReport,
    ) -> UpdateReport {
        let noise = T::of(c.baro_sigma * c.baro_sigma);
        let ground = *self.ground.get_or_insert(height);
        let reach = c.baro_ground_effect_height;
        let in_ground_effect = reach > 0.0 && height - ground < T::of(reach);
        self.last_reading = Some((t, height, in_ground_effect));
        let Some((b, _)) = self.bias_at(t) else {
            self.start(t, height, prior, noise);
            return self.count(UpdateReport::unprocessed(UpdateOutcome::NotInitialised, 1));
        };
        if in_ground_effect {
            // B3b: downwash raises the static pressure, by an amount the barometer cannot tell
            // from its bias: not used (GPS holds the height), and it teaches the bias nothing.
            return self.count(UpdateReport::unprocessed(UpdateOutcome::NotUsed, 1));
        }
        // B1/B3: the bias-corrected reading as a down position, its innovation; as the
        // reference, the bias's error is reported beside the filter's (B6).
        let y = -(height - b) - prior.down;
        let gate = T::of(kalman::sensor_gate(c.baro_gate, c.gate_probability, 1));
        let report = update(y, noise, gate);
        if report.outcome == UpdateOutcome::Accepted {
            self.last_accepted = Some(t);
        }
        let timeout = c.baro_reset_timeout;
        if kalman::rejection_streak_expired(&mut self.rejected_since, report.outcome, t, timeout) {
            // B5: reset the bias, not the height.
            self.start(t, height, prior, noise);
            self.last_reset = Some((ResetKind::BaroRejected, t));
            self.counters.count(report.outcome);
            self.counters.rejection_became_reset();
            return UpdateReport {
                outcome: UpdateOutcome::Reset,
                ..report
            };
        }
        self.count(report)
    }

    /// B4: a GPS fix's down position `down` [m] at `t` (variance `c.gps_vertical_sigma²`)
    /// teaches the bias, against the last reading if it is at most [`GPS_PAIRING`] away and
    /// out of ground effect: `b = h + r_d`, measured with the variance of both. Returns the
    /// change of the bias while the barometer is the reference: the filter's height, which
    /// is the barometer's corrected by the bias, moves down by as much (B4b).
    pub fn gps_height(&mut self, t: f64, down: T, c: &PositionConfig) -> Option<T> {
        let (tr, h, ground_effect) = self.last_reading?;
        if ground_effect || (t - tr).abs() > GPS_PAIRING {
            return None;
        }
        let reference = self.is_reference(t);
        let (b, var) = self.bias_at(t)?;
        let r = T::of(c.baro_sigma * c.baro_sigma + c.gps_vertical_sigma * c.gps_vertical_sigma);
        let k = var / (var + r);
        let change = k * (h + down - b);
        self.bias = Some((b + change, (T::one() - k) * var, t));
        reference.then_some(change)
    }

    /// The bias that makes `height` agree with the prior, with the variance of both.
    fn start(&mut self, t: f64, height: T, prior: HeightPrior<T>, noise: T) {
        self.bias = Some((height + prior.down, prior.variance + noise, t));
    }

    fn count(&mut self, report: UpdateReport) -> UpdateReport {
        self.counters.count(report.outcome);
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Started in the air: no ground effect.
    fn config() -> PositionConfig {
        PositionConfig {
            baro_sigma: 0.5,
            baro_bias_random_walk: 0.0,
            baro_ground_effect_height: 0.0,
            ..PositionConfig::paper()
        }
    }

    /// An update that accepts whatever it is given and records it.
    fn accept(seen: &mut Option<(f64, f64)>) -> impl FnOnce(f64, f64, f64) -> UpdateReport + '_ {
        move |y, r, _| {
            *seen = Some((y, r));
            UpdateReport {
                outcome: UpdateOutcome::Accepted,
                nis: 0.0,
                dof: 1,
                innovation: [y, 0.0, 0.0],
                innovation_sigma: [r.sqrt(), 0.0, 0.0],
            }
        }
    }

    #[test]
    fn the_first_reading_sets_the_bias_and_the_next_is_its_height_difference() {
        let c = config();
        let mut baro = BaroHeight::<f64>::new(&c);
        let prior = HeightPrior {
            down: -10.0,
            variance: 0.01,
        };
        // The barometer's zero is 100 m below the start: it reads 110 m at 10 m up.
        let first = baro.fuse(0.0, 110.0, prior, &c, |_, _, _| unreachable!());
        assert_eq!(first.outcome, UpdateOutcome::NotInitialised);
        let (b, sigma) = baro.bias().unwrap();
        assert!((b - 100.0).abs() < 1e-12 && (sigma * sigma - 0.26).abs() < 1e-12);
        // Now at 10 m it reads 111 m: 1 m higher than the estimate, a down innovation of −1 m.
        let mut seen = None;
        let high = HeightPrior {
            down: -10.0,
            ..prior
        };
        baro.fuse(0.1, 111.0, high, &c, accept(&mut seen));
        let (y, r) = seen.unwrap();
        // The filter takes the barometer's own noise: the bias's is reported beside it.
        assert!(
            (y + 1.0).abs() < 1e-12 && (r - 0.25).abs() < 1e-12,
            "{y} {r}"
        );
    }

    #[test]
    fn gps_fixes_teach_the_bias_and_the_reference_reports_its_variance() {
        let c = PositionConfig {
            gps_vertical_sigma: 3.0,
            ..config()
        };
        let mut baro = BaroHeight::<f64>::new(&c);
        // The filter started at a first fix 2 m off (σ 3 m): the bias takes its error.
        let prior = HeightPrior {
            down: -10.0,
            variance: 9.0,
        };
        baro.fuse(0.0, 110.0, prior, &c, |_, _, _| unreachable!());
        assert!(!baro.is_reference(0.0), "nothing accepted yet");
        let mut seen = None;
        baro.fuse(0.05, 110.0, prior, &c, accept(&mut seen));
        assert!(baro.is_reference(0.05));
        assert!((baro.height_variance(0.05) - 9.25).abs() < 1e-12);
        // Truly 12 m up: GPS says so, and the barometer reads 110 m, so b = 98.
        let mut t = 0.05;
        for k in 0..400 {
            t = 0.1 + f64::from(k) * 0.2;
            baro.fuse(t, 110.0, prior, &c, accept(&mut seen));
            baro.gps_height(t + 0.01, -12.0, &c);
        }
        // A prior of 100 ± √9.25 and 400 measurements of 98 with variance 0.25 + 9.
        let (b, sigma) = baro.bias().unwrap();
        let expected = (100.0 + 400.0 * 98.0) / 401.0;
        assert!((b - expected).abs() < 1e-9, "{b}");
        assert!((sigma * sigma - 9.25 / 401.0).abs() < 1e-9, "{sigma}");
        // A fix far from any reading teaches nothing.
        baro.gps_height(t + 0.5, 0.0, &c);
        assert!((baro.bias().unwrap().0 - expected).abs() < 1e-9);
        // No reading accepted for longer than the timeout: GPS is the height again.
        assert!(!baro.is_reference(t + REFERENCE_TIMEOUT + 0.1));
        assert_eq!(baro.height_variance(t + REFERENCE_TIMEOUT + 0.1), 0.0);
    }

    #[test]
    fn in_ground_effect_the_barometer_is_not_used_and_learns_nothing() {
        let c = PositionConfig {
            baro_ground_effect_height: 2.0,
            ..config()
        };
        let mut baro = BaroHeight::<f64>::new(&c);
        let ground = HeightPrior {
            down: 0.0,
            variance: 0.01,
        };
        baro.fuse(0.0, 50.0, ground, &c, |_, _, _| unreachable!());
        // 1 m up, in ground effect: it reads 1.5 m low (downwash), or 0.9 m high: under 2 m
        // above its first reading either way, neither is used.
        let hover = HeightPrior {
            down: -1.0,
            ..ground
        };
        for (t, h) in [(0.1, 49.5), (0.2, 51.9)] {
            let unused = baro.fuse(t, h, hover, &c, |_, _, _| unreachable!());
            assert_eq!(unused.outcome, UpdateOutcome::NotUsed);
        }
        assert_eq!(baro.counters.skipped, 3, "the first reading and these two");
        assert!(
            !baro.is_reference(0.2),
            "GPS holds the height in ground effect"
        );
        // A fix teaches the bias nothing there.
        let before = baro.bias();
        assert_eq!(baro.gps_height(0.21, -1.0, &c), None);
        assert_eq!(baro.bias(), before);
        // Out of ground effect (2.5 m above its first reading; 3 m by the estimate) it is used.
        let up = HeightPrior {
            down: -3.0,
            ..ground
        };
        let mut seen = None;
        baro.fuse(0.4, 52.5, up, &c, accept(&mut seen));
        assert!((seen.unwrap().0 - 0.5).abs() < 1e-9, "{seen:?}");
        assert!(baro.is_reference(0.4));
    }

    #[test]
    fn a_barometer_rejected_for_its_timeout_has_its_bias_reset_not_the_height() {
        let c = config();
        let mut baro = BaroHeight::<f64>::new(&c);
        let prior = HeightPrior {
            down: -20.0,
            variance: 0.01,
        };
        baro.fuse(0.0, 20.0, prior, &c, |_, _, _| unreachable!());
        let reject = |y: f64, r: f64, _| UpdateReport {
            outcome: UpdateOutcome::RejectedByGate,
            nis: y * y / r,
            dof: 1,
            innovation: [y, 0.0, 0.0],
            innovation_sigma: [r.sqrt(), 0.0, 0.0],
        };
        // A 30 m step in the reading (a pressure port blocked, a door opened).
        let mut last = UpdateOutcome::Accepted;
        let mut t = 0.0;
        for k in 1..=60 {
            t = f64::from(k) * 0.1;
            last = baro.fuse(t, 50.0, prior, &c, reject).outcome;
            if last == UpdateOutcome::Reset {
                break;
            }
        }
        assert_eq!(last, UpdateOutcome::Reset);
        // Rejected from 0.1 s: reset once 5 s of rejection have passed.
        assert!((t - 0.1 - c.baro_reset_timeout).abs() < 1e-9, "{t}");
        assert_eq!(
            baro.last_reset().map(|r| r.0),
            Some(ResetKind::BaroRejected)
        );
        assert!((baro.bias().unwrap().0 - 30.0).abs() < 1e-12);
        assert_eq!(baro.counters.resets, 1);
    }
}
