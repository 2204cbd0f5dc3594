//! Conversions between Python objects and the core's types. Nothing here computes.

use helistate_core::Error;
use helistate_core::integrator::Integrator;
use helistate_core::{AttitudeConfig, NavigatorConfig, PositionConfig};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A core error as a Python `ValueError` (its message names field, index and range).
pub fn value_error(e: Error) -> PyErr {
    PyValueError::new_err(e.to_string())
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

fn float(field: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>()
        .map_err(|_| PyValueError::new_err(format!("{field}: expected a number")))
}

/// Keys of the attitude part of an estimator configuration.
pub const ATTITUDE_KEYS: [&str; 8] = [
    "gyro_rate_noise_density",
    "gyro_rate_random_walk_density",
    "inclinometer_sigma",
    "compass_sigma",
    "gate_probability",
    "initial_bias",
    "initial_bias_sigma",
    "integrator",
];

/// Keys of the position part of an estimator configuration.
pub const POSITION_KEYS: [&str; 11] = [
    "accel_noise_density",
    "estimate_accel_bias",
    "accel_bias_random_walk_density",
    "initial_accel_bias_sigma",
    "gps_sigma",
    "gps_vertical_sigma",
    "gps_velocity_sigma",
    "initial_velocity",
    "initial_velocity_sigma",
    "gate_probability",
    "attitude_coupling_time",
];

/// The attitude part of a full estimator configuration dict (position keys are accepted and
/// validated, so one dict serves every class).
pub fn attitude_config(d: Option<&Bound<'_, PyDict>>) -> PyResult<AttitudeConfig> {
    Ok(navigator_config(d)?.attitude)
}

/// Builds and validates both filters' configuration from one flat dict of SI values
/// (`gate_probability` applies to both); missing keys keep the seed's values, unknown keys are
/// an error that lists the allowed ones.
pub fn navigator_config(d: Option<&Bound<'_, PyDict>>) -> PyResult<NavigatorConfig> {
    let mut nav = NavigatorConfig::paper();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            // gate_probability is shared: set here, then also below for the attitude filter.
            if set_position(&mut nav.position, &key, &v)? && key != "gate_probability" {
                continue;
            }
            let c = &mut nav.attitude;
            match key.as_str() {
                "gyro_rate_noise_density" => c.gyro.rate_noise_density = float(&key, &v)?,
                "gyro_rate_random_walk_density" => {
                    c.gyro.rate_random_walk_density = float(&key, &v)?;
                }
                "inclinometer_sigma" => c.inclinometer_sigma = float(&key, &v)?,
                "compass_sigma" => c.compass_sigma = float(&key, &v)?,
                "gate_probability" => c.gate_probability = float(&key, &v)?,
                "initial_bias" => {
                    c.initial_bias = v.extract::<[f64; 3]>().map_err(|_| {
                        PyValueError::new_err("initial_bias: expected three numbers [rad/s]")
                    })?;
                }
                "initial_bias_sigma" => c.initial_bias_sigma = float(&key, &v)?,
                "integrator" => {
                    let name: String = v.extract()?;
                    c.integrator = match name.as_str() {
                        "commutator" => Integrator::FirstOrderCommutator,
                        "exponential" => Integrator::MeanRateExponential,
                        other => {
                            return Err(PyValueError::new_err(format!(
                                "integrator: unknown value {other:?} (allowed: \"commutator\", \"exponential\")"
                            )));
                        }
                    };
                }
                other => {
                    let allowed =
                        format!("{}, {}", ATTITUDE_KEYS.join(", "), POSITION_KEYS.join(", "));
                    return Err(PyValueError::new_err(format!(
                        "unknown config key {other:?} (allowed: {allowed})"
                    )));
                }
            }
        }
    }
    nav.validate().map_err(value_error)?;
    Ok(nav)
}

/// Sets one position key; `Ok(false)` if `key` is not a position key.
fn set_position(c: &mut PositionConfig, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    match key {
        "accel_noise_density" => c.accel_noise_density = float(key, v)?,
        "estimate_accel_bias" => {
            c.estimate_accel_bias = v
                .extract::<bool>()
                .map_err(|_| PyValueError::new_err("estimate_accel_bias: expected a bool"))?;
        }
        "accel_bias_random_walk_density" => c.accel_bias_random_walk_density = float(key, v)?,
        "initial_accel_bias_sigma" => c.initial_accel_bias_sigma = float(key, v)?,
        "gps_sigma" => c.gps_sigma = float(key, v)?,
        "gps_vertical_sigma" => c.gps_vertical_sigma = float(key, v)?,
        "gps_velocity_sigma" => c.gps_velocity_sigma = float(key, v)?,
        "initial_velocity" => {
            c.initial_velocity = v.extract::<[f64; 3]>().map_err(|_| {
                PyValueError::new_err("initial_velocity: expected three numbers [m/s]")
            })?;
        }
        "initial_velocity_sigma" => c.initial_velocity_sigma = float(key, v)?,
        "gate_probability" => c.gate_probability = float(key, v)?,
        "attitude_coupling_time" => c.attitude_coupling_time = float(key, v)?,
        _ => return Ok(false),
    }
    Ok(true)
}
