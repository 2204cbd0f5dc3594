//! Python face of the attitude filter: the streaming class and the batch call.

use crate::convert::{
    counters_dict, healthy, matrix, navigator_config, outcome_name, rows, value_error,
};
use helistate_core::AttitudeFilter as CoreFilter;
use helistate_core::rotation::{quat_from_xyzw, to_xyzw};
use nalgebra::Matrix6;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Streaming attitude filter (one sample per call).
#[pyclass(module = "helistate._native", name = "AttitudeFilter")]
pub struct PyAttitudeFilter {
    inner: CoreFilter,
}

impl PyAttitudeFilter {
    /// The outcome's name once the filter is checked healthy after an aiding update.
    fn checked(&self, outcome: helistate_core::kalman::UpdateOutcome) -> PyResult<&'static str> {
        healthy(self.inner.is_healthy(), "aiding", "attitude")?;
        Ok(outcome_name(outcome))
    }
}

#[pymethods]
impl PyAttitudeFilter {
    #[new]
    #[pyo3(signature = (config=None, q0=None, p0=None, t0=0.0))]
    fn new(
        config: Option<&Bound<'_, PyDict>>,
        q0: Option<[f64; 4]>,
        p0: Option<PyReadonlyArray2<'_, f64>>,
        t0: f64,
    ) -> PyResult<Self> {
        let cfg = navigator_config(config)?.attitude;
        let inner = match (q0, p0) {
            (None, None) => CoreFilter::new(cfg).map_err(value_error)?,
            (Some(q), p) => {
                let q = quat_from_xyzw("q0", q).map_err(value_error)?;
                let p = match p {
                    Some(p) => {
                        let r = rows::<6>("p0", &p)?;
                        if r.len() != 6 {
                            return Err(PyValueError::new_err("p0: expected shape (6, 6)"));
                        }
                        Matrix6::from_fn(|i, j| r[i][j])
                    }
                    None => helistate_core::attitude::initial_covariance(&cfg, &q),
                };
                CoreFilter::with_initial_state(cfg, t0, q, p).map_err(value_error)?
            }
            (None, Some(_)) => return Err(PyValueError::new_err("p0: given without q0")),
        };
        Ok(Self { inner })
    }

    /// Propagates with gyro rates [rad/s] sampled at time t [s].
    fn propagate(&mut self, t: f64, gyro: [f64; 3]) -> PyResult<()> {
        self.inner.propagate(t, &gyro).map_err(value_error)?;
        healthy(self.inner.is_healthy(), "gyro", "attitude")
    }

    /// Stacked roll/pitch update; returns the outcome name.
    fn update_inclinometers(&mut self, t: f64, roll: f64, pitch: f64) -> PyResult<&'static str> {
        let r = self
            .inner
            .update_inclinometers(t, roll, pitch)
            .map_err(value_error)?;
        self.checked(r.outcome)
    }

    /// Roll-only update; returns the outcome name.
    fn update_roll(&mut self, t: f64, roll: f64) -> PyResult<&'static str> {
        let r = self.inner.update_roll(t, roll).map_err(value_error)?;
        self.checked(r.outcome)
    }

    /// Pitch-only update; returns the outcome name.
    fn update_pitch(&mut self, t: f64, pitch: f64) -> PyResult<&'static str> {
        let r = self.inner.update_pitch(t, pitch).map_err(value_error)?;
        self.checked(r.outcome)
    }

    /// Compass update; returns the outcome name.
    fn update_compass(&mut self, t: f64, yaw: f64) -> PyResult<&'static str> {
        let r = self.inner.update_compass(t, yaw).map_err(value_error)?;
        self.checked(r.outcome)
    }

    #[getter]
    fn initialised(&self) -> bool {
        self.inner.is_initialised()
    }

    #[getter]
    fn time(&self) -> Option<f64> {
        self.inner.time()
    }

    #[getter]
    fn quaternion<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.quaternion().map(|q| to_xyzw(&q).to_pyarray(py))
    }

    #[getter]
    fn euler<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.euler().map(|e| e.to_pyarray(py))
    }

    #[getter]
    fn gyro_bias<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.gyro_bias().map(|b| b.as_slice().to_pyarray(py))
    }

    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.output_covariance();
        matrix(py, p.transpose().as_slice().to_vec(), 6)
    }

    /// Measured vibration jitter of the attitude [rad²], body axes.
    #[getter]
    fn vibration_jitter<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self.inner.vibration_jitter();
        matrix(py, j.transpose().as_slice().to_vec(), 3)
    }

    #[getter]
    fn last_nis(&self) -> f64 {
        self.inner.last_report().nis
    }

    #[getter]
    fn last_outcome(&self) -> &'static str {
        outcome_name(self.inner.last_report().outcome)
    }

    #[getter]
    fn last_innovation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let r = self.inner.last_report();
        r.innovation[..usize::from(r.dof)].to_pyarray(py)
    }

    /// Accepted/rejected/skipped counts per aiding sensor.
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        counters_dict(
            py,
            &[
                ("inclinometer", self.inner.inclinometer_counters),
                ("compass", self.inner.compass_counters),
            ],
        )
    }
}
