//! Synthetic recordings with exact truth (for demos, tests and benchmarks).

use crate::convert::{array, from_py, matrix};
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording as generate};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A synthetic recording of every sensor along the built-in manoeuvre (roll ±30°, pitch ±20°,
/// yaw ±90°, tens of metres of motion, starting at rest) with the paper's sensor values unless
/// overridden by keyword (SI units; the fields of `helistate_sim::synthetic::SyntheticScenario`).
#[pyfunction]
#[pyo3(signature = (seed=0, **overrides))]
pub fn synthetic_recording<'py>(
    py: Python<'py>,
    seed: u64,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s: SyntheticScenario = match overrides {
        Some(o) => from_py("synthetic_recording", o.as_any())?,
        None => SyntheticScenario::paper(),
    };
    s.validate()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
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
    d.set_item("baro_t", array(py, rec.baro_t))?;
    d.set_item("baro", array(py, rec.baro))?;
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
