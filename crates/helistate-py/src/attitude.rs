//! Python face of the attitude filter: the streaming class and the batch call.

use crate::convert::{array, attitude_config, matrix, rows, value_error, vector};
use helistate_core::AttitudeFilter as CoreFilter;
use helistate_core::attitude::batch::{self, AttitudeInputs, AttitudeSample, AttitudeSink};
use helistate_core::kalman::{UpdateOutcome, UpdateReport};
use helistate_core::rotation::{quat_from_xyzw, to_euler, to_xyzw};
use nalgebra::Matrix6;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn outcome_name(o: UpdateOutcome) -> &'static str {
    match o {
        UpdateOutcome::Accepted => "accepted",
        UpdateOutcome::RejectedByGate => "rejected",
        UpdateOutcome::Singular => "singular",
        UpdateOutcome::NotInitialised => "not_initialised",
    }
}

/// Streaming attitude filter (one sample per call).
#[pyclass(module = "helistate._native", name = "AttitudeFilter")]
pub struct PyAttitudeFilter {
    inner: CoreFilter,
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
        let cfg = attitude_config(config)?;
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
                    None => default_p0(&cfg),
                };
                CoreFilter::with_initial_state(cfg, t0, q, p).map_err(value_error)?
            }
            (None, Some(_)) => return Err(PyValueError::new_err("p0: given without q0")),
        };
        Ok(Self { inner })
    }

    /// Propagates with gyro rates [rad/s] sampled at time t [s].
    fn propagate(&mut self, t: f64, gyro: [f64; 3]) -> PyResult<()> {
        self.inner.propagate(t, &gyro).map_err(value_error)
    }

    /// Stacked roll/pitch update; returns the outcome name.
    fn update_inclinometers(&mut self, t: f64, roll: f64, pitch: f64) -> PyResult<&'static str> {
        let r = self
            .inner
            .update_inclinometers(t, roll, pitch)
            .map_err(value_error)?;
        Ok(outcome_name(r.outcome))
    }

    /// Roll-only update; returns the outcome name.
    fn update_roll(&mut self, t: f64, roll: f64) -> PyResult<&'static str> {
        let r = self.inner.update_roll(t, roll).map_err(value_error)?;
        Ok(outcome_name(r.outcome))
    }

    /// Pitch-only update; returns the outcome name.
    fn update_pitch(&mut self, t: f64, pitch: f64) -> PyResult<&'static str> {
        let r = self.inner.update_pitch(t, pitch).map_err(value_error)?;
        Ok(outcome_name(r.outcome))
    }

    /// Compass update; returns the outcome name.
    fn update_compass(&mut self, t: f64, yaw: f64) -> PyResult<&'static str> {
        let r = self.inner.update_compass(t, yaw).map_err(value_error)?;
        Ok(outcome_name(r.outcome))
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
        let p = self.inner.covariance();
        matrix(py, p.transpose().as_slice().to_vec(), 6)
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
        let d = PyDict::new(py);
        for (name, c) in [
            ("inclinometer", self.inner.inclinometer_counters),
            ("compass", self.inner.compass_counters),
        ] {
            let e = PyDict::new(py);
            e.set_item("accepted", c.accepted)?;
            e.set_item("rejected", c.rejected)?;
            e.set_item("skipped", c.skipped)?;
            d.set_item(name, e)?;
        }
        Ok(d)
    }
}

/// P0 used with an explicit q0 and no p0: attitude σ from the aiding sensors, bias σ from
/// the configuration.
fn default_p0(cfg: &helistate_core::AttitudeConfig) -> Matrix6<f64> {
    let mut p = Matrix6::zeros();
    for i in 0..3 {
        let s = if i < 2 {
            cfg.inclinometer_sigma
        } else {
            cfg.compass_sigma
        };
        p[(i, i)] = s * s;
        p[(i + 3, i + 3)] = cfg.initial_bias_sigma * cfg.initial_bias_sigma;
    }
    p
}

/// Output buffers of a batch run, row-major.
struct Buffers {
    t: Vec<f64>,
    quaternion: Vec<f64>,
    euler: Vec<f64>,
    gyro_bias: Vec<f64>,
    sigma: Vec<f64>,
    covariance: Option<Vec<f64>>,
    dr_quaternion: Vec<f64>,
    dr_euler: Vec<f64>,
    incl_innovation: Vec<f64>,
    incl_sigma: Vec<f64>,
    incl_nis: Vec<f64>,
    incl_status: Vec<u8>,
    comp_innovation: Vec<f64>,
    comp_sigma: Vec<f64>,
    comp_nis: Vec<f64>,
    comp_status: Vec<u8>,
}

impl Buffers {
    fn new(n: usize, n_incl: usize, n_comp: usize, full_covariance: bool) -> Self {
        Self {
            t: Vec::with_capacity(n),
            quaternion: Vec::with_capacity(4 * n),
            euler: Vec::with_capacity(3 * n),
            gyro_bias: Vec::with_capacity(3 * n),
            sigma: Vec::with_capacity(6 * n),
            covariance: full_covariance.then(|| Vec::with_capacity(36 * n)),
            dr_quaternion: Vec::with_capacity(4 * n),
            dr_euler: Vec::with_capacity(3 * n),
            incl_innovation: vec![f64::NAN; 2 * n_incl],
            incl_sigma: vec![f64::NAN; 2 * n_incl],
            incl_nis: vec![f64::NAN; n_incl],
            incl_status: vec![UpdateOutcome::NotInitialised.code(); n_incl],
            comp_innovation: vec![f64::NAN; n_comp],
            comp_sigma: vec![f64::NAN; n_comp],
            comp_nis: vec![f64::NAN; n_comp],
            comp_status: vec![UpdateOutcome::NotInitialised.code(); n_comp],
        }
    }
}

fn euler_of(xyzw: &[f64; 4]) -> [f64; 3] {
    // Always a unit quaternion here: it comes straight from the filter.
    quat_from_xyzw("q", *xyzw).map_or([f64::NAN; 3], |q| to_euler(&q))
}

impl AttitudeSink for Buffers {
    fn estimate(&mut self, _k: usize, s: &AttitudeSample<'_>) {
        self.t.push(s.t);
        self.quaternion.extend_from_slice(&s.quaternion);
        self.euler.extend_from_slice(&euler_of(&s.quaternion));
        self.gyro_bias.extend_from_slice(&s.gyro_bias);
        self.sigma
            .extend(s.covariance.diagonal().iter().map(|v| v.max(0.0).sqrt()));
        if let Some(c) = self.covariance.as_mut() {
            // nalgebra is column-major; P is symmetric, so its storage is also row-major.
            c.extend_from_slice(s.covariance.as_slice());
        }
        self.dr_quaternion.extend_from_slice(&s.dead_reckoning);
        self.dr_euler
            .extend_from_slice(&euler_of(&s.dead_reckoning));
    }

    fn inclinometer(&mut self, j: usize, r: &UpdateReport) {
        self.incl_innovation[2 * j..2 * j + 2].copy_from_slice(&r.innovation[..2]);
        self.incl_sigma[2 * j..2 * j + 2].copy_from_slice(&r.innovation_sigma[..2]);
        self.incl_nis[j] = r.nis;
        self.incl_status[j] = r.outcome.code();
    }

    fn compass(&mut self, j: usize, r: &UpdateReport) {
        self.comp_innovation[j] = r.innovation[0];
        self.comp_sigma[j] = r.innovation_sigma[0];
        self.comp_nis[j] = r.nis;
        self.comp_status[j] = r.outcome.code();
    }
}

/// Runs the attitude filter and dead reckoning over a whole recording in one call.
#[pyfunction]
#[pyo3(signature = (gyro_t, gyro, inclinometer_t, inclinometer, compass_t, compass, config=None, full_covariance=false))]
#[allow(clippy::too_many_arguments)]
pub fn run_attitude<'py>(
    py: Python<'py>,
    gyro_t: PyReadonlyArray1<'py, f64>,
    gyro: PyReadonlyArray2<'py, f64>,
    inclinometer_t: PyReadonlyArray1<'py, f64>,
    inclinometer: PyReadonlyArray2<'py, f64>,
    compass_t: PyReadonlyArray1<'py, f64>,
    compass: PyReadonlyArray1<'py, f64>,
    config: Option<&Bound<'py, PyDict>>,
    full_covariance: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = attitude_config(config)?;
    let inputs = AttitudeInputs {
        gyro_t: vector("gyro_t", &gyro_t)?,
        gyro: rows::<3>("gyro", &gyro)?,
        inclinometer_t: vector("inclinometer_t", &inclinometer_t)?,
        inclinometer: rows::<2>("inclinometer", &inclinometer)?,
        compass_t: vector("compass_t", &compass_t)?,
        compass: vector("compass", &compass)?,
    };
    let mut out = Buffers::new(
        inputs.gyro.len(),
        inputs.inclinometer.len(),
        inputs.compass.len(),
        full_covariance,
    );
    let summary = py
        .detach(|| batch::run(&cfg, &inputs, &mut out))
        .map_err(value_error)?;

    let d = PyDict::new(py);
    d.set_item("first_index", summary.first_estimate)?;
    d.set_item("t", array(py, out.t))?;
    d.set_item("quaternion", matrix(py, out.quaternion, 4)?)?;
    d.set_item("euler", matrix(py, out.euler, 3)?)?;
    d.set_item("gyro_bias", matrix(py, out.gyro_bias, 3)?)?;
    d.set_item("sigma", matrix(py, out.sigma, 6)?)?;
    if let Some(c) = out.covariance {
        let n = c.len() / 36;
        let cube = numpy::ndarray::Array3::from_shape_vec((n, 6, 6), c)
            .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
        d.set_item("covariance", cube.into_pyarray(py))?;
    }
    d.set_item(
        "dead_reckoning_quaternion",
        matrix(py, out.dr_quaternion, 4)?,
    )?;
    d.set_item("dead_reckoning_euler", matrix(py, out.dr_euler, 3)?)?;
    d.set_item(
        "inclinometer_innovation",
        matrix(py, out.incl_innovation, 2)?,
    )?;
    d.set_item(
        "inclinometer_innovation_sigma",
        matrix(py, out.incl_sigma, 2)?,
    )?;
    d.set_item("inclinometer_nis", array(py, out.incl_nis))?;
    d.set_item("inclinometer_status", array(py, out.incl_status))?;
    d.set_item("compass_innovation", array(py, out.comp_innovation))?;
    d.set_item("compass_innovation_sigma", array(py, out.comp_sigma))?;
    d.set_item("compass_nis", array(py, out.comp_nis))?;
    d.set_item("compass_status", array(py, out.comp_status))?;
    Ok(d)
}
