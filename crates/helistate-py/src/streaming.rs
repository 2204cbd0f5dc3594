//! Streaming (one sample per call) Navigator and PositionFilter classes.

use crate::convert::{
    counters_dict, health_dict, navigator_config, outcome_name, square, stream_name, value_error,
    vec3,
};
use helistate_core::navigator::{Event, Navigator, Stream};
use helistate_core::position::{NominalPosition, PositionFilter};
use helistate_core::rotation::to_euler;
use helistate_core::rotation::to_xyzw;
use helistate_core::scalar::{array3, widen_quaternion};
use helistate_core::{Real, Scalar};
use nalgebra::{DMatrix, Matrix3, SMatrix};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

// One variant per state count (6, or 9 with the bias or the coupling block) and scalar; the
// pyclass lives on the heap anyway, so the size difference costs nothing.
#[allow(clippy::large_enum_variant)]
enum AnyNavigator {
    S6(Navigator<6>),
    S9(Navigator<9>),
    S6F32(Navigator<6, f32>),
    S9F32(Navigator<9, f32>),
}

// Bodies are written for any scalar: samples go in through `array3`/`Real::of` (the identity
// in f64), values come out through `wide`/`widen_quaternion`.
macro_rules! with_nav {
    ($inner:expr, $n:ident => $body:expr) => {
        match $inner {
            AnyNavigator::S6($n) => $body,
            AnyNavigator::S9($n) => $body,
            AnyNavigator::S6F32($n) => $body,
            AnyNavigator::S9F32($n) => $body,
        }
    };
}

/// A matrix or vector of the navigator's scalar, in f64.
fn wide<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> SMatrix<f64, R, C> {
    m.map(T::to_f64)
}

/// Both filters and dead reckoning, fed one sample at a time in time order.
#[pyclass(module = "helistate._native", name = "Navigator")]
pub struct PyNavigator {
    inner: AnyNavigator,
}

#[pymethods]
impl PyNavigator {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = navigator_config(config)?;
        let inner = match (cfg.states(), cfg.scalar) {
            (6, Scalar::F64) => AnyNavigator::S6(Navigator::new(&cfg).map_err(value_error)?),
            (_, Scalar::F64) => AnyNavigator::S9(Navigator::new(&cfg).map_err(value_error)?),
            (6, Scalar::F32) => AnyNavigator::S6F32(Navigator::new(&cfg).map_err(value_error)?),
            (_, Scalar::F32) => AnyNavigator::S9F32(Navigator::new(&cfg).map_err(value_error)?),
        };
        Ok(Self { inner })
    }

    /// Gyro sample [rad/s] at t [s].
    fn gyro(&mut self, t: f64, gyro: [f64; 3]) -> PyResult<()> {
        with_nav!(&mut self.inner, n => n.gyro(t, &array3(&gyro))).map_err(value_error)
    }

    /// Accelerometer sample (body specific force [m/s²]) at t.
    fn accel(&mut self, t: f64, accel: [f64; 3]) -> PyResult<()> {
        with_nav!(&mut self.inner, n => n.accel(t, &array3(&accel))).map_err(value_error)
    }

    /// Inclinometer roll and pitch [rad] stamped t; returns the sample's index (its outcome
    /// arrives through `events()` once the fusion horizon reaches its time).
    fn update_inclinometers(&mut self, t: f64, roll: f64, pitch: f64) -> PyResult<u32> {
        with_nav!(&mut self.inner, n => n.inclinometers(t, Real::of(roll), Real::of(pitch)))
            .map_err(value_error)
    }

    /// Compass heading [rad] stamped t; returns the sample's index.
    fn update_compass(&mut self, t: f64, yaw: f64) -> PyResult<u32> {
        with_nav!(&mut self.inner, n => n.compass(t, Real::of(yaw))).map_err(value_error)
    }

    /// GPS position, NED [m], stamped t; returns the sample's index.
    fn update_gps(&mut self, t: f64, ned: [f64; 3]) -> PyResult<u32> {
        with_nav!(&mut self.inner, n => n.gps(t, &array3(&ned))).map_err(value_error)
    }

    /// GPS velocity, NED [m/s], stamped t; returns the sample's index.
    fn update_gps_velocity(&mut self, t: f64, velocity: [f64; 3]) -> PyResult<u32> {
        with_nav!(&mut self.inner, n => n.gps_velocity(t, &array3(&velocity))).map_err(value_error)
    }

    /// Barometric height [m] (above the barometer's own zero) stamped t; returns the sample's
    /// index.
    fn update_baro(&mut self, t: f64, height: f64) -> PyResult<u32> {
        with_nav!(&mut self.inner, n => n.baro(t, Real::of(height))).map_err(value_error)
    }

    /// Fuses everything still buffered (the end of a recording).
    fn flush(&mut self) -> PyResult<()> {
        with_nav!(&mut self.inner, n => n.flush()).map_err(value_error)
    }

    /// What happened since the last call, oldest first: one dict per fused aiding sample
    /// (`stream`, `index`, `t` of validity, `outcome`, `nis`) and per reset (`reset`, `t`).
    fn events<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut out = Vec::new();
        while let Some(e) = with_nav!(&mut self.inner, n => n.next_event()) {
            let d = PyDict::new(py);
            match e {
                Event::Fused {
                    stream,
                    index,
                    t,
                    report,
                } => {
                    d.set_item("stream", stream_name(stream))?;
                    d.set_item("index", index)?;
                    d.set_item("t", t)?;
                    d.set_item("outcome", outcome_name(report.outcome))?;
                    d.set_item("nis", report.nis)?;
                }
                Event::Reset { kind, t } => {
                    d.set_item("reset", kind.name())?;
                    d.set_item("t", t)?;
                }
            }
            out.push(d);
        }
        Ok(out)
    }

    /// Time of the fusion horizon [s]: the covariances describe the state there.
    #[getter]
    fn fusion_time(&self) -> f64 {
        with_nav!(&self.inner, n => n.fusion_time())
    }

    /// Forced releases, lost events, resets and IMU gaps so far.
    #[getter]
    fn health<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let h = with_nav!(&self.inner, n => *n.health());
        health_dict(py, &h)
    }

    /// Current-time attitude [x, y, z, w] (at the newest IMU sample).
    #[getter]
    fn quaternion<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().map(|o| widen_quaternion(&o.attitude.q)))
            .map(|q| to_xyzw(&q).to_pyarray(py))
    }

    #[getter]
    fn euler<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().map(|o| widen_quaternion(&o.attitude.q)))
            .map(|q| to_euler(&q).to_pyarray(py))
    }

    #[getter]
    fn gyro_bias<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().map(|o| wide(&o.attitude.bias))).map(|b| vec3(py, b))
    }

    #[getter]
    fn attitude_covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = with_nav!(&self.inner, n => DMatrix::from_column_slice(6, 6, wide(&n.attitude_covariance()).as_slice()));
        square(py, p)
    }

    /// Current-time position, NED [m].
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().and_then(|o| o.position).map(|p| wide(&p.position)))
            .map(|v| vec3(py, v))
    }

    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().and_then(|o| o.position).map(|p| wide(&p.velocity)))
            .map(|v| vec3(py, v))
    }

    #[getter]
    fn accel_bias<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.output().and_then(|o| o.position).map(|p| wide(&p.accel_bias)))
            .map(|v| vec3(py, v))
    }

    #[getter]
    fn position_covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = with_nav!(&self.inner, n => {
            let c = wide(&n.position_covariance());
            DMatrix::from_column_slice(c.nrows(), c.ncols(), c.as_slice())
        });
        square(py, p)
    }

    /// Measured vibration jitter covariances: attitude (body axes), velocity and position
    /// (NED).
    #[getter]
    fn vibration_jitter<'py>(&self, py: Python<'py>) -> PyResult<JitterTriple<'py>> {
        let (a, (v, r)) = with_nav!(&self.inner, n => {
            let (a, (v, r)) = n.vibration_jitter();
            (wide(&a), (wide(&v), wide(&r)))
        });
        let (v, r) = jitter_pair(py, &v, &r)?;
        Ok((
            square(py, DMatrix::from_column_slice(3, 3, a.as_slice()))?,
            v,
            r,
        ))
    }

    #[getter]
    fn dead_reckoning_quaternion<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.dead_reckoning_attitude().map(|d| widen_quaternion(&d.q)))
            .map(|q| to_xyzw(&q).to_pyarray(py))
    }

    #[getter]
    fn dead_reckoning_position<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_nav!(&self.inner, n => n.dead_reckoning_position().map(|d| wide(&d.position)))
            .map(|v| vec3(py, v))
    }

    /// Accepted/rejected/skipped counts per aiding sensor.
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let items = with_nav!(&self.inner, n => [
            ("inclinometer", n.sensor_counters(Stream::Inclinometer)),
            ("compass", n.sensor_counters(Stream::Compass)),
            ("gps", n.sensor_counters(Stream::Gps)),
            ("gps_velocity", n.sensor_counters(Stream::GpsVelocity)),
            ("baro", n.sensor_counters(Stream::Baro)),
        ]);
        counters_dict(py, &items)
    }
}

#[allow(clippy::large_enum_variant)]
enum AnyPosition {
    S6(PositionFilter<6>),
    S9(PositionFilter<9>),
}

macro_rules! with_pos {
    ($inner:expr, $n:ident => $body:expr) => {
        match $inner {
            AnyPosition::S6($n) => $body,
            AnyPosition::S9($n) => $body,
        }
    };
}

/// Streaming position/velocity filter driven by accelerometers and an external attitude.
#[pyclass(module = "helistate._native", name = "PositionFilter")]
pub struct PyPositionFilter {
    inner: AnyPosition,
}

impl PyPositionFilter {
    /// Refuses to go on from a non-finite state (the sample in `field` made it).
    fn check(&self, field: &'static str) -> PyResult<()> {
        crate::convert::healthy(
            with_pos!(&self.inner, f => f.is_healthy()),
            field,
            "position",
        )
    }
}

#[pymethods]
impl PyPositionFilter {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = navigator_config(config)?.position;
        let inner = match cfg.states() {
            6 => AnyPosition::S6(PositionFilter::new(cfg).map_err(value_error)?),
            _ => AnyPosition::S9(PositionFilter::new(cfg).map_err(value_error)?),
        };
        Ok(Self { inner })
    }

    /// Accelerometer sample at t, rotated with the attitude `quaternion` [x, y, z, w] whose
    /// 3×3 attitude-error covariance is `attitude_covariance` (zero if omitted).
    #[pyo3(signature = (t, accel, quaternion, attitude_covariance=None))]
    fn propagate(
        &mut self,
        t: f64,
        accel: [f64; 3],
        quaternion: [f64; 4],
        attitude_covariance: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let q = crate::convert::quaternion("quaternion", quaternion)?;
        let p = match attitude_covariance {
            None => Matrix3::zeros(),
            Some(a) => {
                let r = crate::convert::rows::<3>("attitude_covariance", &a)?;
                if r.len() != 3 {
                    return Err(PyValueError::new_err(
                        "attitude_covariance: expected shape (3, 3)",
                    ));
                }
                let p = Matrix3::from_fn(|i, j| r[i][j]);
                helistate_core::kalman::validate_covariance("attitude_covariance", &p)
                    .map_err(value_error)?;
                p
            }
        };
        with_pos!(&mut self.inner, f => f.propagate(t, &accel, &q, &p)).map_err(value_error)?;
        self.check("accel")
    }

    /// GPS position, NED [m], with the current attitude; returns the outcome name.
    fn update_gps(
        &mut self,
        t: f64,
        ned: [f64; 3],
        quaternion: [f64; 4],
    ) -> PyResult<&'static str> {
        let q = crate::convert::quaternion("quaternion", quaternion)?;
        let r = with_pos!(&mut self.inner, f => f.update_gps(t, &ned, &q)).map_err(value_error)?;
        self.check("gps")?;
        Ok(outcome_name(r.outcome))
    }

    /// GPS velocity, NED [m/s]; returns the outcome name.
    fn update_gps_velocity(
        &mut self,
        t: f64,
        velocity: [f64; 3],
        quaternion: [f64; 4],
    ) -> PyResult<&'static str> {
        let q = crate::convert::quaternion("quaternion", quaternion)?;
        let r = with_pos!(&mut self.inner, f => f.update_gps_velocity(t, &velocity, &q))
            .map_err(value_error)?;
        self.check("gps_velocity")?;
        Ok(outcome_name(r.outcome))
    }

    #[getter]
    fn initialised(&self) -> bool {
        with_pos!(&self.inner, f => f.is_initialised())
    }

    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_pos!(&self.inner, f => f.nominal().map(|p: &NominalPosition| p.position))
            .map(|v| vec3(py, v))
    }

    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_pos!(&self.inner, f => f.nominal().map(|p: &NominalPosition| p.velocity))
            .map(|v| vec3(py, v))
    }

    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = with_pos!(&self.inner, f => {
            let c = f.output_covariance();
            DMatrix::from_column_slice(c.nrows(), c.ncols(), c.as_slice())
        });
        square(py, p)
    }

    /// Measured vibration jitter (velocity, position) covariances, NED.
    #[getter]
    fn vibration_jitter<'py>(&self, py: Python<'py>) -> PyResult<JitterPair<'py>> {
        let (v, r) = with_pos!(&self.inner, f => f.vibration_jitter());
        jitter_pair(py, &v, &r)
    }

    #[getter]
    fn last_nis(&self) -> f64 {
        with_pos!(&self.inner, f => f.last_report().nis)
    }

    /// Accepted/rejected/skipped counts of GPS position and velocity.
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let items = with_pos!(&self.inner, f => [("gps", f.gps_counters), ("gps_velocity", f.gps_velocity_counters)]);
        counters_dict(py, &items)
    }
}

/// Velocity and position jitter covariances, 3×3 arrays.
type JitterPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);
/// Attitude, velocity and position jitter covariances, 3×3 arrays.
type JitterTriple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// The two 3×3 jitter covariances as arrays.
fn jitter_pair<'py>(
    py: Python<'py>,
    v: &nalgebra::Matrix3<f64>,
    r: &nalgebra::Matrix3<f64>,
) -> PyResult<JitterPair<'py>> {
    let m = |c: &nalgebra::Matrix3<f64>| DMatrix::from_column_slice(3, 3, c.as_slice());
    Ok((square(py, m(v))?, square(py, m(r))?))
}
