//! What both filters share about a measurement: the update (gain, χ² gate, Joseph-form
//! covariance), its outcome and counters, and the gate thresholds.

use crate::chi2;
use crate::error::{Error, ErrorKind, Result, finite};
use crate::scalar::{Real, lit, sqrt};
use nalgebra::{SMatrix, SVector};

/// What happened to one measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpdateOutcome {
    /// Passed the gate and corrected the state.
    Accepted,
    /// Innovation outside the χ² gate: counted, not used.
    RejectedByGate,
    /// Innovation covariance not positive definite, or the measurement model singular there
    /// (e.g. roll/yaw at pitch ±90°): not used.
    Singular,
    /// Arrived before the filter was initialised (it may have been used to initialise it).
    #[default]
    NotInitialised,
    /// Started the filter, or reset part of its state to the measurement after persistent
    /// rejection or an IMU gap (see [`ResetKind`]).
    Reset,
    /// Valid before the navigator's fusion horizon had already passed its time (older than the
    /// buffers reach): counted, not used.
    TooOld,
    /// Not used by design: a specific-force inclinometer reading that cannot be compensated
    /// while the vehicle accelerates, or one the coupled filter does not need in aided flight.
    NotUsed,
}

/// Why a filter reset part of its state to a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetKind {
    /// GPS position rejected continuously for `gps_reset_timeout`: position and velocity
    /// reset to GPS.
    GpsRejected,
    /// Compass rejected continuously for `compass_reset_timeout`: yaw reset to the compass.
    CompassRejected,
    /// Inclinometers rejected continuously for `inclinometer_reset_timeout`: roll and pitch
    /// reset to them.
    InclinometerRejected,
    /// An IMU gap longer than `max_imu_gap`: attitude re-initialised from the next
    /// inclinometer and compass readings, position and velocity from the next GPS.
    ImuGap,
    /// Position and velocity reset to the next GPS fix because the attitude they had been
    /// integrated with was reset.
    FollowingAttitude,
    /// Uncompensated specific-force inclinometers rejected continuously for
    /// `inclinometer_reset_timeout`: roll and pitch kept, their covariance inflated to cover
    /// the residual (a reading that may hold an acceleration is no attitude to reset to).
    TiltInflated,
    /// Barometer rejected continuously for `baro_reset_timeout`: its bias reset so that it
    /// agrees with the estimated height (the state is kept: the barometer, not the height, is
    /// what is in doubt).
    BaroRejected,
}

impl ResetKind {
    /// Name used in files and the Python API.
    pub const fn name(self) -> &'static str {
        match self {
            Self::GpsRejected => "gps_rejected",
            Self::CompassRejected => "compass_rejected",
            Self::InclinometerRejected => "inclinometer_rejected",
            Self::ImuGap => "imu_gap",
            Self::FollowingAttitude => "following_attitude",
            Self::TiltInflated => "tilt_inflated",
            Self::BaroRejected => "baro_rejected",
        }
    }
}

impl UpdateOutcome {
    /// Small integer code used in batch outputs: 1 accepted, 0 rejected by the gate,
    /// 2 singular, 3 before initialisation, 4 reset, 5 too old, 6 not used.
    pub const fn code(self) -> u8 {
        match self {
            Self::Accepted => 1,
            Self::RejectedByGate => 0,
            Self::Singular => 2,
            Self::NotInitialised => 3,
            Self::Reset => 4,
            Self::TooOld => 5,
            Self::NotUsed => 6,
        }
    }
}

/// Result of one (possibly stacked) measurement update, padded to 3 components.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateReport {
    /// What happened.
    pub outcome: UpdateOutcome,
    /// Normalised innovation squared `yᵀ S⁻¹ y` (NaN when not computed).
    pub nis: f64,
    /// Measurement dimension `m` (components past `m` are zero).
    pub dof: u8,
    /// Innovation `y = z − h(x̂)`.
    pub innovation: [f64; 3],
    /// Square roots of the diagonal of the innovation covariance `S`.
    pub innovation_sigma: [f64; 3],
}

impl UpdateReport {
    /// A report for a measurement that was not processed by the filter.
    pub const fn unprocessed(outcome: UpdateOutcome, dof: u8) -> Self {
        Self {
            outcome,
            nis: f64::NAN,
            dof,
            innovation: [0.0; 3],
            innovation_sigma: [0.0; 3],
        }
    }
}

/// Error-state correction and report of one update.
pub struct Correction<const N: usize, T: Real = f64> {
    /// `δx = K y` when accepted.
    pub dx: Option<SVector<T, N>>,
    /// What happened and the innovation statistics.
    pub report: UpdateReport,
}

/// The innovation report and χ² gate of a measurement with innovation `y` and innovation
/// covariance `s`: `Ok` with its Cholesky factor if it passes, else the report that says why
/// not (singular `S`, non-finite NIS, or rejected by the gate).
fn gated<const M: usize, T: Real>(
    s: &SMatrix<T, M, M>,
    y: &SVector<T, M>,
    gate: T,
) -> core::result::Result<(nalgebra::Cholesky<T, nalgebra::Const<M>>, UpdateReport), UpdateReport> {
    let mut report = UpdateReport::unprocessed(UpdateOutcome::Singular, M as u8);
    for i in 0..M.min(3) {
        report.innovation[i] = y[i].to_f64();
        report.innovation_sigma[i] = standard_deviation(s[(i, i)]).to_f64();
    }
    let Some(chol) = s.cholesky() else {
        return Err(report);
    };
    let nis = y.dot(&chol.solve(y));
    report.nis = nis.to_f64();
    if !nis.is_finite() {
        return Err(report);
    }
    if nis > gate {
        report.outcome = UpdateOutcome::RejectedByGate;
        return Err(report);
    }
    Ok((chol, report))
}

/// Kalman update of covariance `p` with innovation `y`, model `h`, noise `r` and χ² gate
/// threshold `gate` (`f64::INFINITY` disables it).
///
/// Gain `K = P Hᵀ S⁻¹` (paper eq. 11); covariance in Joseph form
/// `P⁺ = (I − KH) P (I − KH)ᵀ + K R Kᵀ`, the numerically safe form of paper eq. 12
/// (Bucy & Joseph 1968), which stays symmetric positive semidefinite for any gain.
pub fn update<const N: usize, const M: usize, T: Real>(
    p: &mut SMatrix<T, N, N>,
    h: &SMatrix<T, M, N>,
    r: &SMatrix<T, M, M>,
    y: &SVector<T, M>,
    gate: T,
) -> Correction<N, T> {
    let ph_t = *p * h.transpose();
    let s = h * ph_t + r;
    let (chol, mut report) = match gated(&s, y, gate) {
        Ok(passed) => passed,
        Err(report) => return Correction { dx: None, report },
    };
    // K = P Hᵀ S⁻¹, computed as (S⁻¹ (P Hᵀ)ᵀ)ᵀ since S is symmetric.
    let k: SMatrix<T, N, M> = chol.solve(&ph_t.transpose()).transpose();
    let ikh = SMatrix::<T, N, N>::identity() - k * h;
    let joseph = ikh * *p * ikh.transpose() + k * r * k.transpose();
    *p = (joseph + joseph.transpose()) * lit::<T>(0.5);
    report.outcome = UpdateOutcome::Accepted;
    Correction {
        dx: Some(k * y),
        report,
    }
}

/// Kalman update of covariance `p` with innovation `y`, model `h` and *diagonal* noise
/// `r_diag`, gated on the stacked NIS: the same posterior as [`update`] (paper eqs. 11–12),
/// computed as `M` sequential scalar updates, which a diagonal `R` makes exact.
///
/// The gate needs the stacked `S = H P Hᵀ + R` (`M`×`M`, one small Cholesky); each scalar
/// update then costs one symmetric rank-1 downdate `P ← P − u uᵀ / s` with `u = P hᵢ`,
/// `s = hᵢᵀ u + rᵢ`: for the optimal gain `k = u / s` the Joseph form
/// `(I − k hᵢᵀ) P (I − k hᵢᵀ)ᵀ + k rᵢ kᵀ` reduces to exactly this (Bierman 1977, ch. II), and
/// forming it from one triangle keeps `P` symmetric to the last bit. The columns of `U = P Hᵀ`
/// still to be used are downdated alongside, so `P` is multiplied once, not `M` times.
pub fn update_sequential<const N: usize, const M: usize, T: Real>(
    p: &mut SMatrix<T, N, N>,
    h: &SMatrix<T, M, N>,
    r_diag: &SVector<T, M>,
    y: &SVector<T, M>,
    gate: T,
) -> Correction<N, T> {
    update_sequential_block::<N, M, N, T>(p, h, 0, r_diag, y, gate)
}

/// [`update_sequential`] for a model that is zero outside the `K` columns from `offset`:
/// `H = [0, h, 0]`, which is how every aiding sensor here sees the error state (the attitude
/// sensors see `δθ` only, GPS position or velocity one 3-block). `P Hᵀ` then reads only those
/// columns of `P`: for the 3-dof GPS update on 9 states a third of the dense product.
pub fn update_sequential_block<const N: usize, const M: usize, const K: usize, T: Real>(
    p: &mut SMatrix<T, N, N>,
    h: &SMatrix<T, M, K>,
    offset: usize,
    r_diag: &SVector<T, M>,
    y: &SVector<T, M>,
    gate: T,
) -> Correction<N, T> {
    update_sequential_block_frozen(p, h, offset, r_diag, y, gate, 0)
}

/// [`update_sequential_block`] with the states of the bits of `frozen` not corrected (their
/// gain zero; the covariance exact for that gain, as the Joseph form gives it). The frozen
/// states must lie outside the measured block. A block beyond the state (`offset + K > N`)
/// is not applied: [`UpdateOutcome::Singular`].
pub fn update_sequential_block_frozen<const N: usize, const M: usize, const K: usize, T: Real>(
    p: &mut SMatrix<T, N, N>,
    h: &SMatrix<T, M, K>,
    offset: usize,
    r_diag: &SVector<T, M>,
    y: &SVector<T, M>,
    gate: T,
    frozen: u32,
) -> Correction<N, T> {
    // The model's block must lie inside the state: refused here rather than asserted, so
    // that the views below need no bounds check and nothing in the core can panic.
    if K > N || offset > N - K {
        return Correction {
            dx: None,
            report: UpdateReport::unprocessed(UpdateOutcome::Singular, M as u8),
        };
    }
    let mut u: SMatrix<T, N, M> = p.fixed_view::<N, K>(0, offset) * h.transpose();
    let mut s: SMatrix<T, M, M> = h * u.fixed_view::<K, M>(offset, 0);
    for i in 0..M {
        s[(i, i)] += r_diag[i];
    }
    let mut report = match gated(&s, y, gate) {
        Ok((_, report)) => report,
        Err(report) => return Correction { dx: None, report },
    };
    let mut dx = SVector::<T, N>::zeros();
    for i in 0..M {
        // `from_fn`, not `column(i).into_owned()`: the latter builds from an iterator whose
        // length check the optimiser does not always remove (a reachable panic at opt-level s).
        let ui = SVector::<T, N>::from_fn(|r, _| u[(r, i)]);
        let hi = h.row(i);
        let si = (hi * ui.fixed_rows::<K>(offset))[0] + r_diag[i];
        if !(si > T::zero() && si.is_finite()) {
            report.outcome = UpdateOutcome::Singular;
            return Correction { dx: None, report };
        }
        let k = ui / si;
        // Innovation of component i after the components before it have been applied.
        let yi = y[i] - (hi * dx.fixed_rows::<K>(offset))[0];
        if frozen == 0 {
            dx += k * yi;
            for c in 0..N {
                for r in 0..=c {
                    let v = p[(r, c)] - ui[r] * k[c];
                    p[(r, c)] = v;
                    p[(c, r)] = v;
                }
            }
        } else {
            // The gain of frozen states is zero: Joseph form with that gain,
            // `(I − K'H)P(I − K'H)ᵀ + K' r K'ᵀ`, is `P − u uᵀ/s` except on the frozen block,
            // which keeps its covariance (the update's other states are not frozen).
            let is_frozen = |j: usize| frozen & (1 << j) != 0;
            for j in 0..N {
                if !is_frozen(j) {
                    dx[j] += k[j] * yi;
                }
            }
            for c in 0..N {
                for r in 0..=c {
                    if !(is_frozen(r) && is_frozen(c)) {
                        let v = p[(r, c)] - ui[r] * k[c];
                        p[(r, c)] = v;
                        p[(c, r)] = v;
                    }
                }
            }
        }
        for j in (i + 1)..M {
            let hj_u = (h.row(j) * ui.fixed_rows::<K>(offset))[0];
            let mut uj = u.column_mut(j);
            uj -= k * hj_u;
        }
    }
    report.outcome = UpdateOutcome::Accepted;
    Correction {
        dx: Some(dx),
        report,
    }
}

/// Accepted / rejected counts of one aiding sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorCounters {
    /// Measurements that corrected the state.
    pub accepted: u64,
    /// Measurements rejected by the χ² gate.
    pub rejected: u64,
    /// Measurements not used (singular geometry, before initialisation, or not used by
    /// design: [`UpdateOutcome::NotUsed`]).
    pub skipped: u64,
    /// Measurements that reset the state to themselves.
    pub resets: u64,
    /// Measurements older than the fusion horizon by more than `late_tolerance`.
    pub too_old: u64,
    /// Measurements the horizon had passed by at most `late_tolerance`, fused at the horizon
    /// (counted under their outcome as well).
    pub late: u64,
}

/// Tracks one aiding sensor's unbroken run of gate rejections, `since` the time of its first
/// (`None` while the sensor is accepted), with this update's `outcome` at `t`. Returns whether
/// the run has lasted `timeout` (0: never), which the filter answers by resetting what the
/// sensor measures to it; the run then ends. Every filter's recovery (PX4 EKF2 resets to a
/// persistently rejected sensor alike) is this rule.
// Called from the filters' generic code, which is instantiated in the caller's crate:
// without this it could not be inlined there.
#[inline]
pub(crate) fn rejection_streak_expired(
    since: &mut Option<f64>,
    outcome: UpdateOutcome,
    t: f64,
    timeout: f64,
) -> bool {
    match outcome {
        UpdateOutcome::Accepted => {
            *since = None;
            false
        }
        UpdateOutcome::RejectedByGate => {
            let first = *since.get_or_insert(t);
            let expired = timeout > 0.0 && t - first >= timeout;
            if expired {
                *since = None;
            }
            expired
        }
        _ => false,
    }
}

impl SensorCounters {
    /// The last rejection counted turned into a reset (the update that reset the state).
    pub(crate) fn rejection_became_reset(&mut self) {
        self.rejected -= 1;
        self.resets += 1;
    }

    /// Counts one outcome.
    // Called from the filters' generic code, which is instantiated in the caller's crate:
    // without this it could not be inlined there.
    #[inline]
    pub fn count(&mut self, outcome: UpdateOutcome) {
        match outcome {
            UpdateOutcome::Accepted => self.accepted += 1,
            UpdateOutcome::RejectedByGate => self.rejected += 1,
            UpdateOutcome::Singular | UpdateOutcome::NotInitialised | UpdateOutcome::NotUsed => {
                self.skipped += 1
            }
            UpdateOutcome::Reset => self.resets += 1,
            UpdateOutcome::TooOld => self.too_old += 1,
        }
    }
}

/// `√variance`, with round-off below zero read as 0 but a NaN kept NaN (`max` would turn it
/// into 0 and report a broken covariance as a certain one). In the scalar of the variance, so
/// that an `f32` filter's reports need no `f64` square root (software on a Cortex-M4F).
// Called from the filters' generic code, which is instantiated in the caller's crate:
// without this it could not be inlined there.
#[inline]
pub fn standard_deviation<T: Real>(variance: T) -> T {
    // `v != v`: NaN (`Real` has no `is_nan`).
    #[allow(clippy::eq_op)]
    if variance != variance {
        variance
    } else {
        sqrt(variance.max(T::zero()))
    }
}

/// A covariance fit to go on with: a finite, non-negative diagonal. The diagonal is enough:
/// a NaN or ∞ anywhere in `P` reaches every diagonal element at the next propagation (the
/// dense `ΦPΦᵀ` multiplies it, and NaN·0 and ∞·0 are NaN), so it is caught within one step.
/// One sum (NaN and ∞ make it non-finite) and one minimum: this runs at every IMU sample.
#[inline]
pub fn is_healthy_covariance<const N: usize, T: Real>(p: &SMatrix<T, N, N>) -> bool {
    let (mut sum, mut min) = (T::zero(), T::of(f64::INFINITY));
    for i in 0..N {
        let v = p[(i, i)];
        sum += v;
        min = min.min(v);
    }
    sum.is_finite() && min >= -lit::<T>(1e-12)
}

/// Checks a covariance handed in by a caller: finite, symmetric to round-off and positive
/// semidefinite (Cholesky succeeds once 1e-12 of its largest element is added to the
/// diagonal); the error names `field`.
pub fn validate_covariance<const N: usize, T: Real>(
    field: &'static str,
    p: &SMatrix<T, N, N>,
) -> Result<()> {
    for &x in p.iter() {
        finite(field, x.to_f64())?;
    }
    let scale = p.amax().max(T::min_positive());
    let asymmetry = (p - p.transpose()).amax();
    let shifted = p + SMatrix::<T, N, N>::identity() * (lit::<T>(1e-12) * scale);
    if asymmetry > lit::<T>(1e-9) * scale || nalgebra::Cholesky::new(shifted).is_none() {
        return Err(Error::new(field, ErrorKind::NotPositiveDefinite));
    }
    Ok(())
}

/// Validates a gate probability: `0 < p <= 1` (1 disables the gate).
pub fn gate_probability(field: &'static str, p: f64) -> Result<f64> {
    finite(field, p)?;
    if p > 0.0 && p <= 1.0 {
        Ok(p)
    } else {
        Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: p,
                allowed: "0 < p <= 1 (1 disables the gate)",
            },
        ))
    }
}

/// Validates one sensor's gate threshold: a NIS `>= 0` (0: from the gate probability `p`;
/// `inf`: no gate). Without the `gate-quantiles` feature 0 is refused unless `p = 1`.
pub fn gate_threshold(field: &'static str, nis: f64, p: f64) -> Result<f64> {
    if nis.is_nan() || nis < 0.0 {
        return Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: nis,
                allowed: "a NIS >= 0 (0: the gate_probability quantile; inf: no gate)",
            },
        ));
    }
    if !cfg!(feature = "gate-quantiles") && nis == 0.0 && p < 1.0 {
        return Err(Error::new(
            field,
            ErrorKind::NotBuiltIn {
                feature: "gate-quantiles",
            },
        ));
    }
    Ok(nis)
}

/// One sensor's gate: its own NIS threshold if set (`> 0`), else the χ² quantile of `p`
/// for `dof` degrees of freedom (`inf` at `p = 1`). Expects a threshold that
/// [`gate_threshold`] accepted.
pub fn sensor_gate(threshold: f64, p: f64, dof: u8) -> f64 {
    if threshold > 0.0 {
        threshold
    } else if cfg!(feature = "gate-quantiles") {
        gate_thresholds(p)[usize::from(dof) - 1]
    } else {
        // Validated: without the quantiles a 0 threshold comes only with p = 1, no gate.
        f64::INFINITY
    }
}

/// χ² gate thresholds for 1, 2 and 3 degrees of freedom at probability `p`.
pub fn gate_thresholds(p: f64) -> [f64; 3] {
    if p >= 1.0 {
        return [f64::INFINITY; 3];
    }
    [
        chi2::quantile(p, 1.0),
        chi2::quantile(p, 2.0),
        chi2::quantile(p, 3.0),
    ]
}
