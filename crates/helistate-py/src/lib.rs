//! PyO3 bindings of helistate, importable as `helistate._native`.
//!
//! This crate only converts: NumPy arrays and dicts in, core calls, NumPy arrays out. Every
//! core error becomes a `ValueError` naming the field, the sample index and the allowed range.

mod attitude;
mod closed_loop;
mod convert;
mod dataflash;
mod helicopter;
mod navigation;
mod numbers;
mod streaming;
mod synthetic;
mod ulog;

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Validates a flat estimator configuration of both filters (raises ValueError) and returns
/// it complete: keys not given hold the paper's values.
#[pyfunction]
#[pyo3(signature = (config=None))]
fn validate_config<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    convert::to_py(py, &convert::navigator_config(config)?)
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

/// Paper eq. 6: steady-state covariance of one axis of the continuous position filter for
/// process-noise density `q` [m²/s⁴/Hz] and measurement-noise density `r` [m²·s].
#[pyfunction]
fn continuous_position_covariance<'py>(
    py: Python<'py>,
    q: f64,
    r: f64,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let p = helistate_core::steady_state::continuous_position_covariance(q, r)
        .map_err(convert::value_error)?;
    convert::matrix(py, vec![p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]], 2)
}

/// Steady state of one axis of the discrete position filter at a GPS period.
#[pyfunction]
fn discrete_position_steady_state<'py>(
    py: Python<'py>,
    accel_noise_density: f64,
    gps_sigma: f64,
    gps_period: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let s = helistate_core::steady_state::discrete_position_steady_state(
        accel_noise_density,
        gps_sigma,
        gps_period,
    )
    .map_err(convert::value_error)?;
    let m = |p: nalgebra::Matrix2<f64>| {
        convert::matrix(py, vec![p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]], 2)
    };
    let d = PyDict::new(py);
    d.set_item("prior", m(s.prior)?)?;
    d.set_item("posterior", m(s.posterior)?)?;
    d.set_item("gain", convert::array(py, vec![s.gain[0], s.gain[1]]))?;
    d.set_item("iterations", s.iterations)?;
    Ok(d)
}

/// Solves `AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0` (pure Rust: sign function + Newton–Kleinman,
/// or Newton–Kleinman from `initial`, a stabilising solution of a nearby problem, to a relative
/// residual below `tolerance` where the controller's 12×4 fast path applies, else 1e-9); returns
/// a dict with `x`, `k = R⁻¹BᵀX` and `relative_residual`.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, initial=None, tolerance=1e-9))]
fn care<'py>(
    py: Python<'py>,
    a: numpy::PyReadonlyArray2<'py, f64>,
    b: numpy::PyReadonlyArray2<'py, f64>,
    q: numpy::PyReadonlyArray2<'py, f64>,
    r: numpy::PyReadonlyArray2<'py, f64>,
    initial: Option<numpy::PyReadonlyArray2<'py, f64>>,
    tolerance: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (a, b, q, r) = (
        convert::dmatrix("A", &a)?,
        convert::dmatrix("B", &b)?,
        convert::dmatrix("Q", &q)?,
        convert::dmatrix("R", &r)?,
    );
    let initial = initial
        .map(|x| convert::dmatrix("initial", &x))
        .transpose()?;
    let s = py
        .detach(|| match &initial {
            Some(x0) => helistate_sim::care::care_warm_to(&a, &b, &q, &r, x0, tolerance),
            None => helistate_sim::care::care(&a, &b, &q, &r),
        })
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    let to_py = |m: &nalgebra::DMatrix<f64>| {
        convert::matrix(py, m.transpose().as_slice().to_vec(), m.ncols())
    };
    let d = PyDict::new(py);
    d.set_item("x", to_py(&s.x)?)?;
    d.set_item("k", to_py(&s.k)?)?;
    d.set_item("relative_residual", s.relative_residual)?;
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // NumPy's C API is fetched (a Python import) on first use; fetched here, at import, a
    // later array conversion runs no Python code, so a signal handler that raises (the CLI's
    // SIGTERM) cannot fire inside it and turn into a panic.
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    m.add_class::<attitude::PyAttitudeFilter>()?;
    m.add_class::<streaming::PyNavigator>()?;
    m.add_class::<helicopter::PyHelicopter>()?;
    m.add_class::<streaming::PyPositionFilter>()?;
    m.add_function(wrap_pyfunction!(navigation::run_navigation, m)?)?;
    m.add_function(wrap_pyfunction!(dataflash::read_dataflash_messages, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic::synthetic_recording, m)?)?;
    m.add("STANDARD_GRAVITY", helistate_core::paper::STANDARD_GRAVITY)?;
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::scenario_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::paper_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::estimator_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::complete_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::scenario_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::scenario_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::estimator_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(chi2_quantile, m)?)?;
    m.add_function(wrap_pyfunction!(care, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::simulate_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::validate_scenario, m)?)?;
    m.add(
        "SimulationError",
        m.py().get_type::<closed_loop::SimulationError>(),
    )?;
    m.add_function(wrap_pyfunction!(continuous_position_covariance, m)?)?;
    m.add_function(wrap_pyfunction!(discrete_position_steady_state, m)?)?;
    m.add_function(wrap_pyfunction!(ulog::read_ulog_topics, m)?)?;
    Ok(())
}
