//! PyO3 bindings of helistate, importable as `helistate._native`.
//!
//! This crate only converts: NumPy arrays and dicts in, core calls, NumPy arrays out. Every
//! core error becomes a `ValueError` naming the field, the sample index and the allowed range.

mod attitude;
mod convert;
mod navigation;
mod streaming;
mod synthetic;

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Validates a flat estimator configuration of both filters (raises ValueError).
#[pyfunction]
#[pyo3(signature = (config=None))]
fn validate_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    convert::navigator_config(config, true).map(|_| ())
}

/// χ² quantile (the core's, used for gates), for tests and reports.
#[pyfunction]
fn chi2_quantile(p: f64, dof: f64) -> PyResult<f64> {
    if !(p > 0.0 && p < 1.0 && dof > 0.0 && dof.is_finite()) {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "chi2_quantile: need 0 < p < 1 and dof > 0",
        ));
    }
    Ok(helistate_core::chi2::quantile(p, dof))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<attitude::PyAttitudeFilter>()?;
    m.add_class::<streaming::PyNavigator>()?;
    m.add_class::<streaming::PyPositionFilter>()?;
    m.add_function(wrap_pyfunction!(streaming::quaternion_to_euler, m)?)?;
    m.add_function(wrap_pyfunction!(navigation::run_navigation, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic::synthetic_recording, m)?)?;
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    m.add_function(wrap_pyfunction!(chi2_quantile, m)?)?;
    Ok(())
}
