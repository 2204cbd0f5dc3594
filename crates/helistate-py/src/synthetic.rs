//! Synthetic recordings with exact truth (for demos, tests and benchmarks).

use crate::convert::{array, matrix};
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording as generate};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

const KEYS: [&str; 15] = [
    "duration",
    "gyro_rate",
    "inclinometer_rate",
    "compass_rate",
    "gps_rate",
    "rate_noise_density",
    "rate_random_walk_density",
    "initial_bias",
    "initial_bias_sigma",
    "inclinometer_sigma",
    "compass_sigma",
    "accel_noise_density",
    "accel_bias",
    "gps_sigma",
    "gps_vertical_sigma",
];

fn number(key: &str, v: &Bound<'_, PyAny>, strictly_positive: bool) -> PyResult<f64> {
    let x: f64 = v
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{key}: expected a number")))?;
    let ok = x.is_finite() && if strictly_positive { x > 0.0 } else { x >= 0.0 };
    if ok {
        Ok(x)
    } else {
        let allowed = if strictly_positive { "> 0" } else { ">= 0" };
        Err(PyValueError::new_err(format!(
            "{key}: value {x} is out of range (allowed: {allowed})"
        )))
    }
}

fn triple(key: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let a: [f64; 3] = v
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{key}: expected three numbers")))?;
    if a.iter().all(|x| x.is_finite()) {
        Ok(a)
    } else {
        Err(PyValueError::new_err(format!(
            "{key}: values must be finite"
        )))
    }
}

/// A synthetic recording of every sensor along the built-in manoeuvre (roll ±30°, pitch ±20°,
/// yaw ±90°, tens of metres of motion, starting at rest) with the seed's sensor values unless
/// overridden by keyword (SI units).
#[pyfunction]
#[pyo3(signature = (seed=0, **overrides))]
pub fn synthetic_recording<'py>(
    py: Python<'py>,
    seed: u64,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut s = SyntheticScenario::paper();
    if let Some(o) = overrides {
        for (k, v) in o.iter() {
            let key: String = k.extract()?;
            match key.as_str() {
                "duration" => s.duration = number(&key, &v, true)?,
                "gyro_rate" => s.gyro_rate = number(&key, &v, true)?,
                "inclinometer_rate" => s.inclinometer_rate = number(&key, &v, true)?,
                "compass_rate" => s.compass_rate = number(&key, &v, true)?,
                "gps_rate" => s.gps_rate = number(&key, &v, true)?,
                "rate_noise_density" => s.rate_noise_density = number(&key, &v, false)?,
                "rate_random_walk_density" => {
                    s.rate_random_walk_density = number(&key, &v, false)?;
                }
                "initial_bias" => s.initial_bias_mean = triple(&key, &v)?,
                "initial_bias_sigma" => s.initial_bias_sigma = number(&key, &v, false)?,
                "inclinometer_sigma" => s.inclinometer_sigma = number(&key, &v, false)?,
                "compass_sigma" => s.compass_sigma = number(&key, &v, false)?,
                "accel_noise_density" => s.accel_noise_density = number(&key, &v, false)?,
                "accel_bias" => s.accel_bias = triple(&key, &v)?,
                "gps_sigma" => s.gps_sigma = number(&key, &v, false)?,
                "gps_vertical_sigma" => s.gps_vertical_sigma = number(&key, &v, false)?,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "unknown synthetic-recording option {other:?} (allowed: {})",
                        KEYS.join(", ")
                    )));
                }
            }
        }
    }
    if s.duration * s.gyro_rate > 1e9 {
        return Err(PyValueError::new_err(
            "duration: duration × gyro_rate exceeds 1e9 samples",
        ));
    }
    let rec = py.detach(|| generate(&s, seed));
    let d = PyDict::new(py);
    d.set_item("gyro_t", array(py, rec.gyro_t))?;
    d.set_item("gyro", matrix(py, rec.gyro.into_flattened(), 3)?)?;
    d.set_item("accel_t", array(py, rec.accel_t))?;
    d.set_item("accel", matrix(py, rec.accel.into_flattened(), 3)?)?;
    d.set_item("inclinometer_t", array(py, rec.inclinometer_t))?;
    d.set_item(
        "inclinometer",
        matrix(py, rec.inclinometer.into_flattened(), 2)?,
    )?;
    d.set_item("compass_t", array(py, rec.compass_t))?;
    d.set_item("compass", array(py, rec.compass))?;
    d.set_item("gps_t", array(py, rec.gps_t))?;
    d.set_item("gps", matrix(py, rec.gps.into_flattened(), 3)?)?;
    d.set_item(
        "truth_quaternion",
        matrix(py, rec.truth_quaternion.into_flattened(), 4)?,
    )?;
    d.set_item(
        "truth_gyro_bias",
        matrix(py, rec.truth_bias.into_flattened(), 3)?,
    )?;
    d.set_item(
        "truth_position",
        matrix(py, rec.truth_position.into_flattened(), 3)?,
    )?;
    d.set_item(
        "truth_velocity",
        matrix(py, rec.truth_velocity.into_flattened(), 3)?,
    )?;
    Ok(d)
}
