//! Closed-loop simulation: a scenario dict in, one native run, a dict of arrays out.

use crate::convert::{array, matrix, navigator_config};
use helistate_sim::closed_loop::{
    AidingSpec, CommandSpec, Estimates, Faults, Feedback, GpsSpec, ImuSpec, Scenario, SensorSuite,
    simulate,
};
use helistate_sim::heli::HelicopterParams;
use helistate_sim::sdre::{Factorisation, SdreSpec};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    _native,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "A closed-loop run stopped early (divergence); the message names the time."
);

/// Reads `d[key]` of type `T`, naming `key` in the error.
fn get<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    key: &str,
    what: &str,
) -> PyResult<T> {
    let v = d
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("{key}: missing")))?;
    v.extract::<T>()
        .map_err(|_| PyValueError::new_err(format!("{key}: expected {what}")))
}

fn faults(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<Faults> {
    Ok(Faults {
        dropouts: get(
            d,
            &format!("{prefix}.dropouts"),
            "a list of [start, end] pairs [s]",
        )?,
        outlier_probability: get(d, &format!("{prefix}.outlier_probability"), "a number")?,
        outlier_sigmas: get(d, &format!("{prefix}.outlier_sigmas"), "a number")?,
    })
}

fn aiding(d: &Bound<'_, PyDict>, name: &str) -> PyResult<AidingSpec> {
    let p = format!("sensors.{name}");
    Ok(AidingSpec {
        rate: get(d, &format!("{p}.rate"), "a number [Hz]")?,
        sigma: get(d, &format!("{p}.sigma"), "a number [rad]")?,
        bias: get(d, &format!("{p}.bias"), "a number [rad]")?,
        latency: get(d, &format!("{p}.latency"), "a number [s]")?,
        faults: faults(d, &p)?,
    })
}

/// Builds a scenario from the flat dict of `helistate.Scenario.to_native()` and validates it.
pub fn scenario(d: &Bound<'_, PyDict>) -> PyResult<Scenario> {
    let vehicle: String = get(d, "vehicle", "a vehicle name")?;
    let toml: Option<String> = get(d, "vehicle_toml", "TOML text or None")?;
    let params = match toml {
        Some(t) => HelicopterParams::from_toml(&t),
        None => HelicopterParams::builtin(&vehicle),
    }
    .map_err(|e| PyValueError::new_err(format!("vehicle: {e}")))?;
    let num = |k: &str| get::<f64>(d, k, "a number");
    let v3 = |k: &str| get::<[f64; 3]>(d, k, "three numbers");
    let estimator: Bound<'_, PyDict> = get(d, "estimator", "an estimator configuration dict")?;
    let name: String = get(d, "controller.factorisation", "a factorisation name")?;
    let factorisation = Factorisation::parse(&name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "controller.factorisation: unknown value {name:?} (allowed: \"frozen_jacobian\", \"secant\", \"hover_lqr\")"
        ))
    })?;
    let controller = SdreSpec {
        factorisation,
        max_vertical_speed: num("controller.max_vertical_speed")?,
        max_rate: num("controller.max_rate")?,
        max_attitude: num("controller.max_attitude")?,
        max_height: num("controller.max_height")?,
        max_attitude_integral: num("controller.max_attitude_integral")?,
        max_height_integral: num("controller.max_height_integral")?,
        max_collective: num("controller.max_collective")?,
        max_cyclic: num("controller.max_cyclic")?,
        max_tail_collective: num("controller.max_tail_collective")?,
    };
    let s = Scenario {
        vehicle: params,
        duration: num("duration")?,
        dynamics_step: num("dynamics_step")?,
        control_rate: num("control_rate")?,
        controller,
        command: CommandSpec {
            phi: num("command.phi")?,
            theta: num("command.theta")?,
            psi: num("command.psi")?,
            height: num("command.height")?,
            rate_limit: num("command.rate_limit")?,
            start: num("command.start")?,
        },
        sensors: SensorSuite {
            imu: ImuSpec {
                rate: num("sensors.imu.rate")?,
                gyro_noise_density: num("sensors.imu.gyro_noise_density")?,
                gyro_random_walk_density: num("sensors.imu.gyro_random_walk_density")?,
                gyro_bias: v3("sensors.imu.gyro_bias")?,
                accel_noise_density: num("sensors.imu.accel_noise_density")?,
                accel_bias: v3("sensors.imu.accel_bias")?,
            },
            compass: aiding(d, "compass")?,
            inclinometer: aiding(d, "inclinometer")?,
            gps: GpsSpec {
                rate: num("sensors.gps.rate")?,
                sigma: num("sensors.gps.sigma")?,
                vertical_sigma: num("sensors.gps.vertical_sigma")?,
                bias: v3("sensors.gps.bias")?,
                latency: num("sensors.gps.latency")?,
                faults: faults(d, "sensors.gps")?,
            },
        },
        estimator: navigator_config(Some(&estimator))?,
    };
    s.validate()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(s)
}

/// Validates a scenario dict (raises ValueError naming the field and the allowed range).
#[pyfunction]
pub fn validate_scenario(scenario_dict: &Bound<'_, PyDict>) -> PyResult<()> {
    scenario(scenario_dict).map(|_| ())
}

fn flat<const D: usize>(rows: &[[f64; D]]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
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
    d.set_item("sigma", matrix(py, flat(&r.sigma), 9)?)?;
    put_estimates(py, &d, "filter", &r.filter)?;
    put_estimates(py, &d, "dead_reckoning", &r.dead_reckoning)?;
    put_estimates(py, &d, "sensors", &r.sensors)?;
    let s = &out.sensors;
    d.set_item("imu_t", array(py, s.imu_t.clone()))?;
    d.set_item("gyro", matrix(py, flat(&s.gyro), 3)?)?;
    d.set_item("accel", matrix(py, flat(&s.accel), 3)?)?;
    d.set_item("inclinometer_t", array(py, s.inclinometer_t.clone()))?;
    d.set_item("inclinometer", matrix(py, flat(&s.inclinometer), 2)?)?;
    d.set_item("compass_t", array(py, s.compass_t.clone()))?;
    d.set_item("compass", array(py, s.compass.clone()))?;
    d.set_item("gps_t", array(py, s.gps_t.clone()))?;
    d.set_item("gps", matrix(py, flat(&s.gps), 3)?)?;
    d.set_item("fallbacks", out.fallbacks)?;
    d.set_item("frames", out.frames)?;
    Ok(d)
}
