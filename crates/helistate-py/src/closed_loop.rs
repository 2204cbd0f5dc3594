//! Closed-loop simulation: a scenario dict in, one native run, a dict of arrays out.

use crate::convert::{array, flat, from_py, matrix, navigator_config, to_py};
use helistate_core::NavigatorConfig;
use helistate_sim::closed_loop::{Estimates, Feedback, Scenario, ScenarioFile, simulate};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    _native,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "A closed-loop run stopped early (divergence); the message names the time."
);

fn scenario_error(e: helistate_sim::FieldError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The document form of a scenario from a complete dict (`helistate.Scenario.to_dict()`).
fn document(d: &Bound<'_, PyDict>) -> PyResult<ScenarioFile> {
    from_py("scenario", d.as_any())
}

/// Builds a runnable scenario from a complete scenario dict: one validation.
pub fn scenario(d: &Bound<'_, PyDict>) -> PyResult<Scenario> {
    document(d)?.build().map_err(scenario_error)
}

/// Validates a scenario dict (raises ValueError naming the field and the allowed range).
#[pyfunction]
pub fn validate_scenario(scenario_dict: &Bound<'_, PyDict>) -> PyResult<()> {
    scenario(scenario_dict).map(|_| ())
}

/// The default scenario on `vehicle` as a dict (the defaults of `helistate.Scenario`: the
/// paper's with physical inclinometers).
#[pyfunction]
pub fn scenario_defaults<'py>(py: Python<'py>, vehicle: &str) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &ScenarioFile::new(vehicle))
}

/// The paper's own experiment on `vehicle` as a dict (`helistate.Scenario.paper`: the
/// seed's ideal inclinometers).
#[pyfunction]
pub fn paper_scenario<'py>(py: Python<'py>, vehicle: &str) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &ScenarioFile::paper(vehicle))
}

/// The paper's estimator configuration as a dict (the defaults of `helistate.EstimatorConfig`).
#[pyfunction]
pub fn estimator_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py(py, &NavigatorConfig::paper())
}

/// A complete, validated scenario dict from a partial one (keys not given keep the paper's
/// values of `scenario_defaults` for the document's vehicle).
#[pyfunction]
pub fn complete_scenario<'py>(
    py: Python<'py>,
    partial: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    let table: toml::Table = from_py("scenario", partial.as_any())?;
    let doc = ScenarioFile::from_partial(table).map_err(scenario_error)?;
    doc.build().map_err(scenario_error)?;
    to_py(py, &doc)
}

/// A complete, validated scenario dict from scenario TOML text; a relative vehicle file is
/// looked for in `base_dir`.
#[pyfunction]
pub fn scenario_from_toml<'py>(
    py: Python<'py>,
    text: &str,
    source: &str,
    base_dir: std::path::PathBuf,
) -> PyResult<Bound<'py, PyAny>> {
    let doc = ScenarioFile::from_toml(text, source, &base_dir).map_err(scenario_error)?;
    doc.build().map_err(scenario_error)?;
    to_py(py, &doc)
}

/// TOML text of a complete scenario dict, read back exactly by `scenario_from_toml`.
#[pyfunction]
pub fn scenario_to_toml(scenario_dict: &Bound<'_, PyDict>) -> PyResult<String> {
    let doc = document(scenario_dict)?;
    doc.build().map_err(scenario_error)?;
    doc.to_toml().map_err(scenario_error)
}

/// TOML text of an estimator configuration dict, as an `[estimator]` table in the schema's
/// field order.
#[pyfunction]
pub fn estimator_to_toml(config: &Bound<'_, PyDict>) -> PyResult<String> {
    #[derive(serde::Serialize)]
    struct Document {
        estimator: NavigatorConfig,
    }
    let estimator = navigator_config(Some(config))?;
    toml::to_string(&Document { estimator })
        .map_err(|e| PyValueError::new_err(format!("internal conversion error: {e}")))
}

fn put_estimates(py: Python<'_>, d: &Bound<'_, PyDict>, name: &str, e: &Estimates) -> PyResult<()> {
    d.set_item(format!("{name}.valid"), array(py, e.valid.clone()))?;
    d.set_item(
        format!("{name}.position"),
        matrix(py, flat(&e.position), 3)?,
    )?;
    d.set_item(
        format!("{name}.velocity"),
        matrix(py, flat(&e.velocity), 3)?,
    )?;
    d.set_item(
        format!("{name}.quaternion"),
        matrix(py, flat(&e.quaternion), 4)?,
    )?;
    d.set_item(format!("{name}.rates"), matrix(py, flat(&e.rates), 3)?)?;
    Ok(())
}

/// Runs one closed-loop simulation; returns a flat dict of arrays (see `helistate.SimResult`).
#[pyfunction]
#[pyo3(signature = (scenario_dict, feedback, seed, noise_free=false))]
pub fn simulate_closed_loop<'py>(
    py: Python<'py>,
    scenario_dict: &Bound<'py, PyDict>,
    feedback: &str,
    seed: u64,
    noise_free: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut sc = scenario(scenario_dict)?;
    if noise_free {
        sc.sensors = sc.sensors.noise_free();
    }
    let fb = Feedback::parse(feedback).ok_or_else(|| {
        PyValueError::new_err(format!(
            "feedback: unknown value {feedback:?} (allowed: \"truth\", \"sensors\", \"dead_reckoning\", \"filter\")"
        ))
    })?;
    sc.check_feedback(fb).map_err(scenario_error)?;
    let out = py
        .detach(|| simulate(&sc, fb, seed))
        .map_err(|e| SimulationError::new_err(e.to_string()))?;
    let r = &out.record;
    let d = PyDict::new(py);
    d.set_item("t", array(py, r.t.clone()))?;
    d.set_item("position", matrix(py, flat(&r.position), 3)?)?;
    d.set_item("velocity", matrix(py, flat(&r.velocity), 3)?)?;
    d.set_item("quaternion", matrix(py, flat(&r.quaternion), 4)?)?;
    d.set_item("rates", matrix(py, flat(&r.rates), 3)?)?;
    d.set_item("gyro_bias", matrix(py, flat(&r.gyro_bias), 3)?)?;
    d.set_item("controls", matrix(py, flat(&r.controls), 4)?)?;
    d.set_item("command", matrix(py, flat(&r.command), 4)?)?;
    d.set_item("nees", matrix(py, flat(&r.nees), 2)?)?;
    d.set_item("fusion_error", matrix(py, flat(&r.fusion_error), 2)?)?;
    d.set_item("sigma", matrix(py, flat(&r.sigma), 9)?)?;
    put_estimates(py, &d, "filter", &r.filter)?;
    put_estimates(py, &d, "dead_reckoning", &r.dead_reckoning)?;
    put_estimates(py, &d, "sensors", &r.sensors)?;
    let s = &out.sensors;
    d.set_item("imu_t", array(py, s.imu_t.clone()))?;
    d.set_item("gyro", matrix(py, flat(&s.gyro), 3)?)?;
    d.set_item("accel", matrix(py, flat(&s.accel), 3)?)?;
    d.set_item("imu_clipped", array(py, s.clipped.clone()))?;
    d.set_item("inclinometer_t", array(py, s.inclinometer_t.clone()))?;
    d.set_item("inclinometer", matrix(py, flat(&s.inclinometer), 2)?)?;
    d.set_item("compass_t", array(py, s.compass_t.clone()))?;
    d.set_item("compass", array(py, s.compass.clone()))?;
    d.set_item("gps_t", array(py, s.gps_t.clone()))?;
    d.set_item("gps", matrix(py, flat(&s.gps), 3)?)?;
    d.set_item("baro_t", array(py, s.baro_t.clone()))?;
    d.set_item("baro", array(py, s.baro.clone()))?;
    d.set_item("fallbacks", out.fallbacks)?;
    d.set_item("frames", out.frames)?;
    let resets = PyDict::new(py);
    resets.set_item(
        "kind",
        out.resets.iter().map(|r| r.0.name()).collect::<Vec<_>>(),
    )?;
    resets.set_item("t", array(py, out.resets.iter().map(|r| r.1).collect()))?;
    d.set_item("resets", resets)?;
    let c = &out.counters;
    d.set_item(
        "counters",
        crate::convert::counters_dict(
            py,
            &[
                ("inclinometer", c.inclinometer),
                ("compass", c.compass),
                ("gps", c.gps),
            ],
        )?,
    )?;
    d.set_item("health", crate::convert::health_dict(py, &c.health)?)?;
    Ok(d)
}
