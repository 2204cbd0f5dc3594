//! Python face of the Navigator batch: both filters and dead reckoning over a whole log.

use crate::convert::{
    array, counters_dict, cube, health_dict, matrix, navigator_config, rows, value_error, vector,
};
use helistate_core::Scalar;
use helistate_core::kalman::{ResetKind, UpdateOutcome, UpdateReport, standard_deviation};
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, PositionState, Stream,
};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Per-sample outcome of one aiding stream, row-major with `dim` components.
struct AidingBuffers {
    dim: usize,
    innovation: Vec<f64>,
    sigma: Vec<f64>,
    nis: Vec<f64>,
    status: Vec<u8>,
}

impl AidingBuffers {
    fn new(n: usize, dim: usize) -> Self {
        Self {
            dim,
            innovation: vec![f64::NAN; dim * n],
            sigma: vec![f64::NAN; dim * n],
            nis: vec![f64::NAN; n],
            status: vec![UpdateOutcome::NotInitialised.code(); n],
        }
    }

    fn record(&mut self, j: usize, r: &UpdateReport) {
        let d = self.dim;
        self.innovation[d * j..d * (j + 1)].copy_from_slice(&r.innovation[..d]);
        self.sigma[d * j..d * (j + 1)].copy_from_slice(&r.innovation_sigma[..d]);
        self.nis[j] = r.nis;
        self.status[j] = r.outcome.code();
    }

    fn into_dict<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if self.dim == 1 {
            d.set_item("innovation", array(py, self.innovation))?;
            d.set_item("innovation_sigma", array(py, self.sigma))?;
        } else {
            d.set_item("innovation", matrix(py, self.innovation, self.dim)?)?;
            d.set_item("innovation_sigma", matrix(py, self.sigma, self.dim)?)?;
        }
        d.set_item("nis", array(py, self.nis))?;
        d.set_item("status", array(py, self.status))?;
        Ok(d)
    }
}

/// Output buffers of a batch run, one row per gyro sample from attitude initialisation on.
struct Buffers {
    states: usize,
    full_covariance: bool,
    rows: usize,
    first_position_row: Option<usize>,
    t: Vec<f64>,
    covariance_t: Vec<f64>,
    resets: Vec<(&'static str, f64)>,
    quaternion: Vec<f64>,
    gyro_bias: Vec<f64>,
    attitude_sigma: Vec<f64>,
    attitude_covariance: Vec<f64>,
    dr_quaternion: Vec<f64>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    accel_bias: Vec<f64>,
    position_sigma: Vec<f64>,
    position_covariance: Vec<f64>,
    dr_position: Vec<f64>,
    dr_velocity: Vec<f64>,
    aiding: [AidingBuffers; 5],
}

impl Buffers {
    fn new(inputs: &NavigationInputs<'_>, states: usize, full_covariance: bool) -> Self {
        let n = inputs.gyro_t.len();
        let with_position = !inputs.gps_t.is_empty();
        let cap = |k: usize| Vec::with_capacity(k * n);
        let pcap = |k: usize| if with_position { cap(k) } else { Vec::new() };
        Self {
            states,
            full_covariance,
            rows: 0,
            first_position_row: None,
            t: cap(1),
            covariance_t: cap(1),
            resets: Vec::new(),
            quaternion: cap(4),
            gyro_bias: cap(3),
            attitude_sigma: cap(6),
            attitude_covariance: if full_covariance { cap(36) } else { Vec::new() },
            dr_quaternion: cap(4),
            position: pcap(3),
            velocity: pcap(3),
            accel_bias: pcap(3),
            position_sigma: pcap(states),
            position_covariance: if full_covariance && with_position {
                cap(states * states)
            } else {
                Vec::new()
            },
            dr_position: pcap(3),
            dr_velocity: pcap(3),
            aiding: [
                AidingBuffers::new(inputs.inclinometer_t.len(), 2),
                AidingBuffers::new(inputs.compass_t.len(), 1),
                AidingBuffers::new(inputs.gps_t.len(), 3),
                AidingBuffers::new(inputs.gps_velocity_t.len(), 3),
                AidingBuffers::new(inputs.baro_t.len(), 1),
            ],
        }
    }
}

impl<const N: usize> NavigationSink<N> for Buffers {
    fn estimate(
        &mut self,
        _k: usize,
        t: f64,
        a: &AttitudeState<'_>,
        p: Option<&PositionState<'_, N>>,
    ) {
        self.t.push(t);
        self.covariance_t.push(a.covariance_time);
        self.quaternion.extend_from_slice(&a.quaternion);
        self.gyro_bias.extend_from_slice(&a.gyro_bias);
        self.attitude_sigma.extend(
            a.covariance
                .diagonal()
                .iter()
                .map(|&v| standard_deviation(v)),
        );
        if self.full_covariance {
            // Symmetric, so nalgebra's column-major storage is also row-major.
            self.attitude_covariance
                .extend_from_slice(a.covariance.as_slice());
        }
        self.dr_quaternion.extend_from_slice(&a.dead_reckoning);
        // Rows before the position filter starts are trimmed away by the caller.
        let nan3 = [f64::NAN; 3];
        match p {
            Some(p) => {
                self.first_position_row.get_or_insert(self.rows);
                self.position.extend_from_slice(&p.position);
                self.velocity.extend_from_slice(&p.velocity);
                self.accel_bias.extend_from_slice(&p.accel_bias);
                self.position_sigma.extend(
                    p.covariance
                        .diagonal()
                        .iter()
                        .map(|&v| standard_deviation(v)),
                );
                if self.full_covariance {
                    self.position_covariance
                        .extend_from_slice(p.covariance.as_slice());
                }
                self.dr_position
                    .extend_from_slice(&p.dead_reckoning_position);
                self.dr_velocity
                    .extend_from_slice(&p.dead_reckoning_velocity);
            }
            None if self.position.capacity() > 0 => {
                for v in [
                    &mut self.position,
                    &mut self.velocity,
                    &mut self.accel_bias,
                    &mut self.dr_position,
                    &mut self.dr_velocity,
                ] {
                    v.extend_from_slice(&nan3);
                }
                self.position_sigma
                    .extend(std::iter::repeat_n(f64::NAN, self.states));
                if self.full_covariance {
                    self.position_covariance
                        .extend(std::iter::repeat_n(f64::NAN, self.states * self.states));
                }
            }
            None => {}
        }
        self.rows += 1;
    }

    fn aiding(&mut self, stream: Stream, j: usize, r: &UpdateReport) {
        let slot = match stream {
            Stream::Inclinometer => 0,
            Stream::Compass => 1,
            Stream::Gps => 2,
            Stream::GpsVelocity => 3,
            Stream::Baro => 4,
            Stream::Gyro | Stream::Accel => return,
        };
        self.aiding[slot].record(j, r);
    }

    fn reset(&mut self, kind: ResetKind, t: f64) {
        self.resets.push((kind.name(), t));
    }
}

/// Runs both filters and dead reckoning over a whole recording in one call. Streams may be
/// empty (e.g. no accelerometer or GPS: attitude only).
#[pyfunction]
#[pyo3(signature = (gyro_t, gyro, accel_t, accel, inclinometer_t, inclinometer, compass_t, compass, gps_t, gps, gps_velocity_t, gps_velocity, config=None, full_covariance=false, accel_clipped=None, baro_t=None, baro=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_navigation<'py>(
    py: Python<'py>,
    gyro_t: PyReadonlyArray1<'py, f64>,
    gyro: PyReadonlyArray2<'py, f64>,
    accel_t: PyReadonlyArray1<'py, f64>,
    accel: PyReadonlyArray2<'py, f64>,
    inclinometer_t: PyReadonlyArray1<'py, f64>,
    inclinometer: PyReadonlyArray2<'py, f64>,
    compass_t: PyReadonlyArray1<'py, f64>,
    compass: PyReadonlyArray1<'py, f64>,
    gps_t: PyReadonlyArray1<'py, f64>,
    gps: PyReadonlyArray2<'py, f64>,
    gps_velocity_t: PyReadonlyArray1<'py, f64>,
    gps_velocity: PyReadonlyArray2<'py, f64>,
    config: Option<&Bound<'py, PyDict>>,
    full_covariance: bool,
    accel_clipped: Option<numpy::PyReadonlyArray1<'py, u8>>,
    baro_t: Option<PyReadonlyArray1<'py, f64>>,
    baro: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = navigator_config(config)?;
    let clipped = match accel_clipped.as_ref() {
        Some(a) => a.as_slice().map_err(|_| {
            pyo3::exceptions::PyValueError::new_err(
                "accel_clipped: array must be C-contiguous uint8",
            )
        })?,
        None => &[],
    };
    let inputs = NavigationInputs {
        accel_clipped: clipped,
        gyro_t: vector("gyro_t", &gyro_t)?,
        gyro: rows::<3>("gyro", &gyro)?,
        accel_t: vector("accel_t", &accel_t)?,
        accel: rows::<3>("accel", &accel)?,
        inclinometer_t: vector("inclinometer_t", &inclinometer_t)?,
        inclinometer: rows::<2>("inclinometer", &inclinometer)?,
        compass_t: vector("compass_t", &compass_t)?,
        compass: vector("compass", &compass)?,
        gps_t: vector("gps_t", &gps_t)?,
        gps: rows::<3>("gps", &gps)?,
        gps_velocity_t: vector("gps_velocity_t", &gps_velocity_t)?,
        gps_velocity: rows::<3>("gps_velocity", &gps_velocity)?,
        baro_t: match baro_t.as_ref() {
            Some(a) => vector("baro_t", a)?,
            None => &[],
        },
        baro: match baro.as_ref() {
            Some(a) => vector("baro", a)?,
            None => &[],
        },
    };
    let states = cfg.states();
    let mut out = Buffers::new(&inputs, states, full_covariance);
    let summary = py
        .detach(|| match (states, cfg.scalar) {
            (6, Scalar::F64) => batch::run_as::<6, f64>(&cfg, &inputs, &mut out),
            (6, Scalar::F32) => batch::run_as::<6, f32>(&cfg, &inputs, &mut out),
            (_, Scalar::F64) => batch::run_as::<9, f64>(&cfg, &inputs, &mut out),
            (_, Scalar::F32) => batch::run_as::<9, f32>(&cfg, &inputs, &mut out),
        })
        .map_err(value_error)?;

    let d = PyDict::new(py);
    d.set_item("first_index", summary.first_attitude)?;
    d.set_item("position_first_row", out.first_position_row)?;
    d.set_item("position_states", states)?;
    d.set_item("t", array(py, out.t))?;
    d.set_item("covariance_t", array(py, out.covariance_t))?;
    let resets = PyDict::new(py);
    resets.set_item("kind", out.resets.iter().map(|r| r.0).collect::<Vec<_>>())?;
    resets.set_item("t", array(py, out.resets.iter().map(|r| r.1).collect()))?;
    d.set_item("resets", resets)?;
    d.set_item("health", health_dict(py, &summary.health)?)?;
    d.set_item(
        "counters",
        counters_dict(
            py,
            &[
                ("inclinometer", summary.inclinometer),
                ("compass", summary.compass),
                ("gps", summary.gps),
                ("gps_velocity", summary.gps_velocity),
                ("baro", summary.baro),
            ],
        )?,
    )?;
    d.set_item("quaternion", matrix(py, out.quaternion, 4)?)?;
    d.set_item("gyro_bias", matrix(py, out.gyro_bias, 3)?)?;
    d.set_item("attitude_sigma", matrix(py, out.attitude_sigma, 6)?)?;
    if full_covariance {
        d.set_item("attitude_covariance", cube(py, out.attitude_covariance, 6)?)?;
    }
    d.set_item(
        "dead_reckoning_quaternion",
        matrix(py, out.dr_quaternion, 4)?,
    )?;
    if !inputs.gps_t.is_empty() {
        d.set_item("position", matrix(py, out.position, 3)?)?;
        d.set_item("velocity", matrix(py, out.velocity, 3)?)?;
        d.set_item("accel_bias", matrix(py, out.accel_bias, 3)?)?;
        d.set_item("position_sigma", matrix(py, out.position_sigma, states)?)?;
        if full_covariance {
            d.set_item(
                "position_covariance",
                cube(py, out.position_covariance, states)?,
            )?;
        }
        d.set_item("dead_reckoning_position", matrix(py, out.dr_position, 3)?)?;
        d.set_item("dead_reckoning_velocity", matrix(py, out.dr_velocity, 3)?)?;
    }
    let [incl, comp, gps_b, gpsv, baro_b] = out.aiding;
    d.set_item("inclinometer", incl.into_dict(py)?)?;
    d.set_item("compass", comp.into_dict(py)?)?;
    d.set_item("gps", gps_b.into_dict(py)?)?;
    d.set_item("gps_velocity", gpsv.into_dict(py)?)?;
    d.set_item("baro", baro_b.into_dict(py)?)?;
    Ok(d)
}
