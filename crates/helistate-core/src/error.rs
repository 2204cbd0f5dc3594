//! Errors returned (never panicked) by the estimator core.
//!
//! Every error names the offending field, the sample index when the input came from a batch,
//! and the range that would have been accepted, so that the Python layer can raise a
//! `ValueError` a user can act on.

use core::fmt;

/// What was wrong with an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ErrorKind {
    /// A value was NaN or infinite.
    NotFinite {
        /// The value found.
        value: f64,
    },
    /// A value lay outside its allowed range.
    OutOfRange {
        /// The value found.
        value: f64,
        /// Human-readable allowed range, e.g. `"> 0"`.
        allowed: &'static str,
    },
    /// A timestamp was earlier than the one before it in the same stream.
    NonMonotonicTime {
        /// The timestamp found.
        t: f64,
        /// The previous timestamp of the stream (or the filter's current time).
        previous: f64,
    },
    /// Two arrays that must have the same number of samples did not.
    LengthMismatch {
        /// Length found.
        found: usize,
        /// Length required.
        expected: usize,
    },
    /// A covariance matrix given by the caller was not symmetric positive definite.
    NotPositiveDefinite,
    /// A call needed an initialised filter.
    NotInitialised,
    /// A sample exceeded an input limit of the configuration (a sensor's physical range).
    AboveLimit {
        /// The value found.
        value: f64,
        /// The configured limit.
        limit: f64,
        /// The configuration field that sets it.
        setting: &'static str,
    },
    /// A time stamp lay beyond [`MAX_TIME`] s, where `f64` no longer resolves a microsecond.
    TimeTooLarge {
        /// The time found.
        t: f64,
    },
    /// A step left a filter's state or covariance non-finite or with a negative variance.
    NumericalFailure {
        /// Which filter.
        filter: &'static str,
    },
    /// The configuration asked for something this build of the core leaves out: a Cargo
    /// feature of `helistate-core` that a firmware may drop to save flash (docs/EMBEDDED.md).
    NotBuiltIn {
        /// The feature that provides it.
        feature: &'static str,
    },
}

/// Largest time stamp accepted [s]: 2³² s (136 years), the magnitude up to which an `f64`
/// resolves 1 µs. Larger stamps (e.g. microseconds given as seconds) are refused rather than
/// quantised.
pub const MAX_TIME: f64 = 4_294_967_296.0;

/// An input error: which field, which sample, and what was wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Error {
    /// Name of the offending field (a config key or an input stream).
    pub field: &'static str,
    /// Sample index within a batch input, if the error came from one.
    pub index: Option<usize>,
    /// What was wrong.
    pub kind: ErrorKind,
}

impl Error {
    /// A new error for `field` without a sample index.
    pub const fn new(field: &'static str, kind: ErrorKind) -> Self {
        Self {
            field,
            index: None,
            kind,
        }
    }

    /// The same error, attributed to sample `index` of a batch input.
    #[must_use]
    pub const fn at(mut self, index: usize) -> Self {
        self.index = Some(index);
        self
    }
}

/// A number as a person reads it: plain in the everyday range, in exponent form beyond it
/// (`1e160`, not 161 digits).
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e9).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(f, "{}[{}]: ", self.field, i)?,
            None => write!(f, "{}: ", self.field)?,
        }
        match self.kind {
            ErrorKind::NotFinite { value } => write!(f, "value {} is not finite", Num(value)),
            ErrorKind::OutOfRange { value, allowed } => {
                write!(
                    f,
                    "value {} is out of range (allowed: {allowed})",
                    Num(value)
                )
            }
            ErrorKind::NonMonotonicTime { t, previous } => write!(
                f,
                "time {} is before the previous time {}; timestamps must be non-decreasing",
                Num(t),
                Num(previous)
            ),
            ErrorKind::LengthMismatch { found, expected } => write!(
                f,
                "has {found} samples but its timestamps have {expected}; they must match"
            ),
            ErrorKind::NotPositiveDefinite => {
                write!(f, "matrix is not symmetric positive definite")
            }
            ErrorKind::NotInitialised => write!(
                f,
                "filter is not initialised (give q0 or feed inclinometer and compass first)"
            ),
            ErrorKind::AboveLimit {
                value,
                limit,
                setting,
            } => write!(
                f,
                "value {} exceeds {setting} = {} (a sample beyond the sensor's range is a \
                 fault; raise {setting} in the estimator configuration if the sensor's range \
                 is wider)",
                Num(value),
                Num(limit)
            ),
            ErrorKind::TimeTooLarge { t } => write!(
                f,
                "time {} s is beyond 2^32 s, where float64 no longer resolves 1 µs (are the \
                 stamps in µs or ns? subtract an epoch or convert to seconds)",
                Num(t)
            ),
            ErrorKind::NumericalFailure { filter } => write!(
                f,
                "the {filter} filter's state or covariance became non-finite or lost positive \
                 variance at this sample; the estimate stops here rather than continue as NaN"
            ),
            ErrorKind::NotBuiltIn { feature } => write!(
                f,
                "needs helistate-core's `{feature}` feature, which this build leaves out \
                 (docs/EMBEDDED.md)"
            ),
        }
    }
}

impl core::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, Error>;

/// `Ok(v)` if `v` is finite, else a [`ErrorKind::NotFinite`] error for `field`.
// Called from the filters' generic code, which is instantiated in the caller's crate:
// without this it could not be inlined there.
#[inline]
pub fn finite(field: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::new(field, ErrorKind::NotFinite { value: v }))
    }
}

/// Checks that every component of `v` is finite.
pub fn finite3<T: crate::scalar::Real>(field: &'static str, v: &[T; 3]) -> Result<()> {
    for &x in v {
        if !x.is_finite() {
            finite(field, x.to_f64())?;
        }
    }
    Ok(())
}

/// `Ok(v)` if `v` is finite and strictly positive.
pub fn positive(field: &'static str, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: v,
                allowed: "> 0",
            },
        ))
    }
}

/// Refuses a configuration that asks (`wanted`) for what this build leaves out: `built` is
/// whether the core was compiled with `feature` (`cfg!(feature = "…")`).
pub fn built_in(
    field: &'static str,
    wanted: bool,
    built: bool,
    feature: &'static str,
) -> Result<()> {
    if wanted && !built {
        Err(Error::new(field, ErrorKind::NotBuiltIn { feature }))
    } else {
        Ok(())
    }
}

/// `Ok(v)` if `v` is finite and non-negative.
pub fn non_negative(field: &'static str, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: v,
                allowed: ">= 0",
            },
        ))
    }
}

/// `Ok(p)` if `p` is a probability strictly between 0 and 1.
pub fn probability(field: &'static str, p: f64) -> Result<f64> {
    finite(field, p)?;
    if p > 0.0 && p < 1.0 {
        Ok(p)
    } else {
        Err(Error::new(
            field,
            ErrorKind::OutOfRange {
                value: p,
                allowed: "0 < p < 1",
            },
        ))
    }
}

/// Checks that `t` is finite and within ±[`MAX_TIME`].
#[inline]
pub fn time(field: &'static str, t: f64) -> Result<f64> {
    // One comparison on the path taken at every sample; NaN fails it too.
    if t.abs() <= MAX_TIME {
        return Ok(t);
    }
    finite(field, t)?;
    Err(Error::new(field, ErrorKind::TimeTooLarge { t }))
}

/// `Ok(v)` if `v` is finite and `lo <= v <= hi`; `allowed` spells the range in the error.
pub fn within(field: &'static str, v: f64, lo: f64, hi: f64, allowed: &'static str) -> Result<f64> {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(Error::new(
            field,
            ErrorKind::OutOfRange { value: v, allowed },
        ))
    }
}

/// Checks that every component of `v` lies within `±limit`, the configuration's `setting`.
#[inline]
pub fn within_limit<T: crate::scalar::Real>(
    field: &'static str,
    v: &[T; 3],
    limit: T,
    setting: &'static str,
) -> Result<()> {
    // Three comparisons on the path taken at every IMU sample (NaN fails them too); the
    // error is worked out only when one fails.
    if v[0].abs() <= limit && v[1].abs() <= limit && v[2].abs() <= limit {
        return Ok(());
    }
    limit_error(field, &crate::scalar::widen3(v), limit.to_f64(), setting)
}

#[cold]
fn limit_error(field: &'static str, v: &[f64; 3], limit: f64, setting: &'static str) -> Result<()> {
    finite3(field, v)?;
    let value = v
        .iter()
        .copied()
        .fold(0.0, |m: f64, x| if x.abs() > m.abs() { x } else { m });
    Err(Error::new(
        field,
        ErrorKind::AboveLimit {
            value,
            limit,
            setting,
        },
    ))
}

/// Checks that `t` is finite, within ±[`MAX_TIME`] and not before `previous`.
// Called from the filters' generic code, which is instantiated in the caller's crate:
// without this it could not be inlined there.
#[inline]
pub fn time_after(field: &'static str, t: f64, previous: f64) -> Result<f64> {
    time(field, t)?;
    if t >= previous {
        Ok(t)
    } else {
        Err(Error::new(
            field,
            ErrorKind::NonMonotonicTime { t, previous },
        ))
    }
}
