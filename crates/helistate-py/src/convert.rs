//! Conversions between Python objects and the core's types. Nothing here computes.

use helistate_core::kalman::{SensorCounters, UpdateOutcome};
use helistate_core::rotation::{Quat, quat_from_xyzw};
use helistate_core::{Error, NavigatorConfig};
use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
    ToPyArray,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A core error as a Python `ValueError` (its message names field, index and range).
pub fn value_error(e: Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// `Ok` if a streaming filter is still healthy after a call with `field`'s sample, else the
/// core's numerical-failure error for it (the batch and the Navigator check the same).
pub fn healthy(ok: bool, field: &'static str, filter: &'static str) -> PyResult<()> {
    if ok {
        Ok(())
    } else {
        Err(value_error(Error::new(
            field,
            helistate_core::ErrorKind::NumericalFailure { filter },
        )))
    }
}

/// Borrows a contiguous float64 array of shape `(n,)`.
pub fn vector<'a>(field: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{field}: array must be C-contiguous float64")))
}

/// Borrows a contiguous float64 array of shape `(n, D)` as `n` rows.
pub fn rows<'a, const D: usize>(
    field: &str,
    a: &'a PyReadonlyArray2<'_, f64>,
) -> PyResult<&'a [[f64; D]]> {
    let shape = a.shape();
    if shape[1] != D {
        return Err(PyValueError::new_err(format!(
            "{field}: expected shape (n, {D}), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    let flat = a.as_slice().map_err(|_| {
        PyValueError::new_err(format!("{field}: array must be C-contiguous float64"))
    })?;
    Ok(flat.as_chunks::<D>().0)
}

/// A row-major `(n, D)` array from a flat buffer, without copying.
pub fn matrix<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = data.len() / cols;
    Array2::from_shape_vec((n, cols), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))
}

/// A 1-D array from a buffer, without copying.
pub fn array<'py, T: numpy::Element>(py: Python<'py>, data: Vec<T>) -> Bound<'py, PyArray1<T>> {
    data.into_pyarray(py)
}

/// Reads a Python object into the one schema of `T` (serde, unknown keys refused); the error
/// names the key path, e.g. `sensors.gps.sigma: invalid type`.
pub fn from_py<T: serde::de::DeserializeOwned>(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<T> {
    let mut de = pythonize::Depythonizer::from_object(obj);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        let inner = inner.trim_end();
        if path == "." || path.is_empty() {
            PyValueError::new_err(format!("{what}: {inner}"))
        } else {
            PyValueError::new_err(format!("{path}: {inner}"))
        }
    })
}

/// A schema value as Python objects (dicts, lists, floats, strings).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value)
        .map_err(|e| PyValueError::new_err(format!("internal conversion error: {e}")))
}

/// Both filters' configuration from the flat estimator dict (`helistate.EstimatorConfig`'s
/// fields), validated once; `None` gives the paper's values.
pub fn navigator_config(d: Option<&Bound<'_, PyDict>>) -> PyResult<NavigatorConfig> {
    match d {
        Some(d) => from_py("estimator", d.as_any()),
        None => Ok(NavigatorConfig::paper()),
    }
}

/// Rows flattened row-major.
pub fn flat<const D: usize>(rows: &[[f64; D]]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}

/// A fixed-size matrix as a 2-D array.
pub fn fixed_matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A C-contiguous 2-D float64 array as a dynamic matrix.
pub fn dmatrix(
    field: &str,
    a: &numpy::PyReadonlyArray2<'_, f64>,
) -> PyResult<nalgebra::DMatrix<f64>> {
    use numpy::PyUntypedArrayMethods;
    let shape = a.shape();
    let data = a.as_slice().map_err(|_| {
        pyo3::exceptions::PyValueError::new_err(format!("{field}: must be C-contiguous float64"))
    })?;
    Ok(nalgebra::DMatrix::from_row_slice(shape[0], shape[1], data))
}

/// `rows` stacked `n × n` matrices as an `(rows, n, n)` array.
pub fn cube<'py>(py: Python<'py>, data: Vec<f64>, n: usize) -> PyResult<Bound<'py, PyAny>> {
    use numpy::IntoPyArray;
    let rows = if n == 0 { 0 } else { data.len() / (n * n) };
    numpy::ndarray::Array3::from_shape_vec((rows, n, n), data)
        .map(|a| a.into_pyarray(py).into_any())
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("internal shape error: {e}")))
}

/// Accepted/rejected/skipped counts per named sensor.
pub fn counters_dict<'py>(
    py: Python<'py>,
    items: &[(&str, SensorCounters)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, c) in items {
        let e = PyDict::new(py);
        e.set_item("accepted", c.accepted)?;
        e.set_item("rejected", c.rejected)?;
        e.set_item("skipped", c.skipped)?;
        e.set_item("resets", c.resets)?;
        e.set_item("too_old", c.too_old)?;
        e.set_item("late", c.late)?;
        d.set_item(*name, e)?;
    }
    Ok(d)
}

/// A square dynamic matrix as a row-major 2-D array.
pub fn square<'py>(py: Python<'py>, m: DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = m.nrows();
    // Row-major copy of a (symmetric) covariance.
    matrix(py, m.transpose().as_slice().to_vec(), n)
}

/// A 3-vector as a 1-D array.
pub fn vec3<'py>(py: Python<'py>, v: nalgebra::Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    v.as_slice().to_pyarray(py)
}

/// A quaternion `[x, y, z, w]` from Python, validated.
pub fn quaternion(field: &'static str, q: [f64; 4]) -> PyResult<Quat> {
    quat_from_xyzw(field, q).map_err(value_error)
}

/// The outcome as the Python API names it.
pub fn outcome_name(o: UpdateOutcome) -> &'static str {
    match o {
        UpdateOutcome::Accepted => "accepted",
        UpdateOutcome::RejectedByGate => "rejected",
        UpdateOutcome::Singular => "singular",
        UpdateOutcome::NotInitialised => "not_initialised",
        UpdateOutcome::Reset => "reset",
        UpdateOutcome::TooOld => "too_old",
        UpdateOutcome::NotUsed => "not_used",
    }
}

/// The stream as the Python API names it.
pub fn stream_name(s: helistate_core::navigator::Stream) -> &'static str {
    use helistate_core::navigator::Stream;
    match s {
        Stream::Gyro => "gyro",
        Stream::Accel => "accel",
        Stream::Inclinometer => "inclinometer",
        Stream::Compass => "compass",
        Stream::Gps => "gps",
        Stream::GpsVelocity => "gps_velocity",
        Stream::Baro => "baro",
    }
}

/// The navigator's health counters as a dict.
pub fn health_dict<'py>(
    py: Python<'py>,
    h: &helistate_core::navigator::NavigatorHealth,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("forced_releases", h.forced_releases)?;
    d.set_item("events_lost", h.events_lost)?;
    d.set_item("resets", h.resets)?;
    d.set_item("imu_gaps", h.imu_gaps)?;
    d.set_item("uncompensated_tilt", h.uncompensated_tilt)?;
    Ok(d)
}
