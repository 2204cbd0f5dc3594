//! Columns recorded by a closed-loop run.

use crate::heli::{Controls, State};
use crate::sdre::Command;
use helistate_core::rotation::to_xyzw;
use nalgebra::{UnitQuaternion, Vector3};

/// One estimate of the controller's state: NED position and velocity, attitude (body → NED),
/// body rates.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Estimated {
    pub position: Vector3<f64>,
    pub velocity_ned: Vector3<f64>,
    pub attitude: UnitQuaternion<f64>,
    pub rates: Vector3<f64>,
}

impl Estimated {
    /// As a model state (body velocity).
    pub fn state(&self) -> State {
        State {
            position: self.position,
            velocity: self.attitude.inverse() * self.velocity_ned,
            attitude: self.attitude,
            rates: self.rates,
        }
    }
}

/// Time series at the IMU rate. Estimates are NaN until their source has a first value
/// ([`Estimates::valid`] says where); everything else is always finite.
#[derive(Debug, Clone, Default)]
pub struct Record {
    /// Time [s].
    pub t: Vec<f64>,
    /// True NED position [m].
    pub position: Vec<[f64; 3]>,
    /// True NED velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// True attitude, `[x, y, z, w]`.
    pub quaternion: Vec<[f64; 4]>,
    /// True body rates [rad/s].
    pub rates: Vec<[f64; 3]>,
    /// True gyro bias [rad/s].
    pub gyro_bias: Vec<[f64; 3]>,
    /// Controls applied `[θ0, θ1s, θ1c, θ0T]` [rad].
    pub controls: Vec<[f64; 4]>,
    /// Shaped command `[φ, θ, ψ, h]` [rad, m].
    pub command: Vec<[f64; 4]>,
    /// The filters: position, velocity, attitude, and rates as gyro minus estimated bias.
    pub filter: Estimates,
    /// Dead reckoning (rates: gyro minus the bias it forked with).
    pub dead_reckoning: Estimates,
    /// Raw sensors, held: position from GPS, velocity from GPS differences (zero before the
    /// second fix), attitude from the inclinometers and compass, rates from the gyros.
    pub sensors: Estimates,
    /// NEES of the attitude filter (6 dof) and of the position filter's `[δr, δu]` (6 dof),
    /// at their fusion horizon against the truth of that time.
    pub nees: Vec<[f64; 2]>,
    /// Error at the fusion horizon against the truth of that time: attitude angle [rad] and
    /// position [m] (the current-time errors are those of `filter`).
    pub fusion_error: Vec<[f64; 2]>,
    /// Filter standard deviations: attitude `δθ` [rad], position [m], velocity [m/s] (NaN
    /// until initialised).
    pub sigma: Vec<[f64; 9]>,
}

/// One source's estimates.
#[derive(Debug, Clone, Default)]
pub struct Estimates {
    /// Whether the source had a value at each row.
    pub valid: Vec<bool>,
    /// NED position [m].
    pub position: Vec<[f64; 3]>,
    /// NED velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Attitude `[x, y, z, w]`.
    pub quaternion: Vec<[f64; 4]>,
    /// Body rates used by the controller [rad/s].
    pub rates: Vec<[f64; 3]>,
}

impl Estimates {
    fn push(&mut self, e: Option<&Estimated>) {
        let nan3 = [f64::NAN; 3];
        match e {
            Some(e) => {
                self.valid.push(true);
                self.position.push(e.position.into());
                self.velocity.push(e.velocity_ned.into());
                self.quaternion.push(to_xyzw(&e.attitude));
                self.rates.push(e.rates.into());
            }
            None => {
                self.valid.push(false);
                self.position.push(nan3);
                self.velocity.push(nan3);
                self.quaternion.push([f64::NAN; 4]);
                self.rates.push(nan3);
            }
        }
    }
}

/// The raw sensor streams.
#[derive(Debug, Clone, Default)]
pub struct SensorRecord {
    /// IMU sample times [s].
    pub imu_t: Vec<f64>,
    /// Gyro [rad/s].
    pub gyro: Vec<[f64; 3]>,
    /// Accelerometer specific force [m/s²].
    pub accel: Vec<[f64; 3]>,
    /// Which axes clipped, per IMU sample (bits 0–2 accelerometer x, y, z; 3–5 gyro).
    pub clipped: Vec<u8>,
    /// Inclinometer times [s].
    pub inclinometer_t: Vec<f64>,
    /// Roll and pitch [rad].
    pub inclinometer: Vec<[f64; 2]>,
    /// Compass times [s].
    pub compass_t: Vec<f64>,
    /// Heading [rad].
    pub compass: Vec<f64>,
    /// GPS times [s].
    pub gps_t: Vec<f64>,
    /// GPS NED position [m].
    pub gps: Vec<[f64; 3]>,
    /// Barometer times [s].
    pub baro_t: Vec<f64>,
    /// Barometric height [m], above the barometer's zero.
    pub baro: Vec<f64>,
}

impl SensorRecord {
    pub(crate) fn push_imu(&mut self, t: f64, w: [f64; 3], f: [f64; 3], clipped: u8) {
        self.imu_t.push(t);
        self.gyro.push(w);
        self.accel.push(f);
        self.clipped.push(clipped);
    }
    pub(crate) fn push_inclinometer(&mut self, t: f64, m: [f64; 2]) {
        self.inclinometer_t.push(t);
        self.inclinometer.push(m);
    }
    pub(crate) fn push_compass(&mut self, t: f64, m: f64) {
        self.compass_t.push(t);
        self.compass.push(m);
    }
    pub(crate) fn push_gps(&mut self, t: f64, m: [f64; 3]) {
        self.gps_t.push(t);
        self.gps.push(m);
    }
    pub(crate) fn push_baro(&mut self, t: f64, h: f64) {
        self.baro_t.push(t);
        self.baro.push(h);
    }
}

impl Record {
    pub(crate) fn with_capacity(n: usize) -> Self {
        let mut r = Self::default();
        r.t.reserve(n);
        r
    }

    pub(crate) fn push(
        &mut self,
        t: f64,
        s: &State,
        bias: &Vector3<f64>,
        u: &Controls,
        c: &Command,
        [filter, dead_reckoning, sensors]: [Option<&Estimated>; 3],
    ) {
        self.t.push(t);
        self.position.push(s.position.into());
        self.velocity.push((s.attitude * s.velocity).into());
        self.quaternion.push(to_xyzw(&s.attitude));
        self.rates.push(s.rates.into());
        self.gyro_bias.push((*bias).into());
        self.controls.push(*u);
        self.command.push([c.phi, c.theta, c.psi, c.height]);
        self.filter.push(filter);
        self.dead_reckoning.push(dead_reckoning);
        self.sensors.push(sensors);
    }

    pub(crate) fn push_consistency(&mut self, nees: [f64; 2], error: [f64; 2], sigma: [f64; 9]) {
        self.nees.push(nees);
        self.fusion_error.push(error);
        self.sigma.push(sigma);
    }
}
