//! Synthetic recordings with exact truth (for demos, tests and benchmarks).

use crate::convert::{array, matrix};
use helistate_sim::synthetic::{AttitudeScenario, attitude_recording};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn check_positive(field: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "{field}: value {v} is out of range (allowed: > 0)"
        )))
    }
}

fn check_non_negative(field: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "{field}: value {v} is out of range (allowed: >= 0)"
        )))
    }
}

/// A synthetic attitude recording on the built-in manoeuvre (roll ±30°, pitch ±20°, yaw ±90°)
/// with the seed's sensor values unless overridden; SI units.
#[pyfunction]
#[pyo3(signature = (seed=0, duration=None, gyro_rate=None, inclinometer_rate=None, compass_rate=None, rate_noise_density=None, rate_random_walk_density=None, inclinometer_sigma=None, compass_sigma=None, initial_bias=None, initial_bias_sigma=None))]
#[allow(clippy::too_many_arguments)]
pub fn synthetic_attitude<'py>(
    py: Python<'py>,
    seed: u64,
    duration: Option<f64>,
    gyro_rate: Option<f64>,
    inclinometer_rate: Option<f64>,
    compass_rate: Option<f64>,
    rate_noise_density: Option<f64>,
    rate_random_walk_density: Option<f64>,
    inclinometer_sigma: Option<f64>,
    compass_sigma: Option<f64>,
    initial_bias: Option<[f64; 3]>,
    initial_bias_sigma: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = AttitudeScenario::paper();
    let s = AttitudeScenario {
        manoeuvre: p.manoeuvre,
        duration: check_positive("duration", duration.unwrap_or(p.duration))?,
        gyro_rate: check_positive("gyro_rate", gyro_rate.unwrap_or(p.gyro_rate))?,
        inclinometer_rate: check_positive(
            "inclinometer_rate",
            inclinometer_rate.unwrap_or(p.inclinometer_rate),
        )?,
        compass_rate: check_positive("compass_rate", compass_rate.unwrap_or(p.compass_rate))?,
        rate_noise_density: check_non_negative(
            "rate_noise_density",
            rate_noise_density.unwrap_or(p.rate_noise_density),
        )?,
        rate_random_walk_density: check_non_negative(
            "rate_random_walk_density",
            rate_random_walk_density.unwrap_or(p.rate_random_walk_density),
        )?,
        initial_bias_mean: initial_bias.unwrap_or(p.initial_bias_mean),
        initial_bias_sigma: check_non_negative(
            "initial_bias_sigma",
            initial_bias_sigma.unwrap_or(p.initial_bias_sigma),
        )?,
        inclinometer_sigma: check_non_negative(
            "inclinometer_sigma",
            inclinometer_sigma.unwrap_or(p.inclinometer_sigma),
        )?,
        compass_sigma: check_non_negative(
            "compass_sigma",
            compass_sigma.unwrap_or(p.compass_sigma),
        )?,
    };
    if s.duration * s.gyro_rate > 1e9 {
        return Err(PyValueError::new_err(
            "duration: duration × gyro_rate exceeds 1e9 samples",
        ));
    }
    let rec = py.detach(|| attitude_recording(&s, seed));
    let d = PyDict::new(py);
    d.set_item("gyro_t", array(py, rec.gyro_t))?;
    d.set_item("gyro", matrix(py, rec.gyro.into_flattened(), 3)?)?;
    d.set_item("inclinometer_t", array(py, rec.inclinometer_t))?;
    d.set_item(
        "inclinometer",
        matrix(py, rec.inclinometer.into_flattened(), 2)?,
    )?;
    d.set_item("compass_t", array(py, rec.compass_t))?;
    d.set_item("compass", array(py, rec.compass))?;
    d.set_item(
        "truth_quaternion",
        matrix(py, rec.truth_quaternion.into_flattened(), 4)?,
    )?;
    d.set_item(
        "truth_gyro_bias",
        matrix(py, rec.truth_bias.into_flattened(), 3)?,
    )?;
    Ok(d)
}
