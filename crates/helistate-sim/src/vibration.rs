//! Rotor vibration on the IMU and the sensor's range limits (issue 12).
//!
//! A helicopter's IMU sits on a structure shaken by the main rotor at 1/rev and N/rev (N the
//! blade count) and by the tail rotor at 1/rev. Each is a sinusoid per body axis; the IMU
//! *samples* the continuous signal, so a line above half the sample rate appears at its alias
//! `|f − k f_s|` (nothing removes it but an anti-alias filter before sampling, which real
//! MEMS IMUs have as a digital low-pass). The anti-alias filter here is a second-order
//! Butterworth low-pass applied to each line exactly (its gain and phase at that frequency:
//! the steady-state response to a sinusoid). Broadband vibration is white, of the given
//! density up to the Nyquist frequency of the dynamics step (or the filter's noise bandwidth),
//! added as independent samples: exact without a filter, an approximation with one (which
//! correlates neighbouring samples). Readings beyond the sensor's range clip, per axis, and
//! each clipped axis is flagged, as PX4 counts clipping per axis.

use crate::error::{FieldError, check_range};
use crate::sensors::Noise;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

/// Vibration of the IMU: line amplitudes per body axis at the rotors' harmonics, broadband
/// densities, and the anti-alias filter. All zero (the default): no vibration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VibrationSpec {
    /// Specific-force amplitude [m/s²] per body axis at main-rotor 1/rev.
    pub accel_main_1p: [f64; 3],
    /// At main-rotor N/rev (N = the vehicle's `main_rotor.blades`).
    pub accel_main_np: [f64; 3],
    /// At tail-rotor 1/rev.
    pub accel_tail_1p: [f64; 3],
    /// Gyro amplitude [rad/s] per body axis at main-rotor 1/rev.
    pub gyro_main_1p: [f64; 3],
    /// At main-rotor N/rev.
    pub gyro_main_np: [f64; 3],
    /// At tail-rotor 1/rev.
    pub gyro_tail_1p: [f64; 3],
    /// Broadband specific-force vibration density [m/s²/√Hz], every axis.
    pub accel_broadband_density: f64,
    /// Broadband gyro vibration density [rad/s/√Hz], every axis.
    pub gyro_broadband_density: f64,
    /// Cut-off [Hz] of the IMU's anti-alias low-pass (second-order Butterworth); 0: none.
    pub anti_alias_cutoff: f64,
}

impl VibrationSpec {
    /// Checks amplitudes (0–1000 m/s², 0–100 rad/s), densities and the cut-off.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        let lines = [
            ("accel_main_1p", &self.accel_main_1p, 1000.0),
            ("accel_main_np", &self.accel_main_np, 1000.0),
            ("accel_tail_1p", &self.accel_tail_1p, 1000.0),
            ("gyro_main_1p", &self.gyro_main_1p, 100.0),
            ("gyro_main_np", &self.gyro_main_np, 100.0),
            ("gyro_tail_1p", &self.gyro_tail_1p, 100.0),
        ];
        for (name, a, max) in lines {
            for (k, &v) in a.iter().enumerate() {
                check_range(&format!("{field}.{name}[{k}]"), v, 0.0, max)?;
            }
        }
        check_range(
            &format!("{field}.accel_broadband_density"),
            self.accel_broadband_density,
            0.0,
            100.0,
        )?;
        check_range(
            &format!("{field}.gyro_broadband_density"),
            self.gyro_broadband_density,
            0.0,
            10.0,
        )?;
        check_range(
            &format!("{field}.anti_alias_cutoff"),
            self.anti_alias_cutoff,
            0.0,
            1e5,
        )
    }

    /// Whether any vibration is configured.
    pub fn is_active(&self) -> bool {
        *self != Self::default()
    }
}

/// The rotors' fundamental frequencies [Hz] and the main rotor's blade count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotors {
    /// Main rotor 1/rev [Hz].
    pub main_hz: f64,
    /// Main rotor blades (N of N/rev).
    pub main_blades: u32,
    /// Tail rotor 1/rev [Hz].
    pub tail_hz: f64,
}

impl Rotors {
    /// From the rotor speeds [rad/s] of a parameter set.
    pub fn of(params: &crate::heli::HelicopterParams) -> Self {
        Self {
            main_hz: params.main_rotor.omega / (2.0 * PI),
            main_blades: params.main_rotor.blades,
            tail_hz: params.tail_rotor.omega / (2.0 * PI),
        }
    }

    /// The three lines' frequencies [Hz]: main 1/rev, main N/rev, tail 1/rev.
    pub fn lines(&self) -> [f64; 3] {
        [
            self.main_hz,
            self.main_hz * f64::from(self.main_blades),
            self.tail_hz,
        ]
    }
}

/// Gain and phase [rad] of the second-order Butterworth low-pass of cut-off `fc` at `f`
/// (`H(s) = ω_c² / (s² + √2 ω_c s + ω_c²)`); unity when `fc` is 0 (no filter).
pub fn anti_alias_response(f: f64, fc: f64) -> (f64, f64) {
    if fc <= 0.0 {
        return (1.0, 0.0);
    }
    let x = f / fc;
    let (re, im) = (1.0 - x * x, SQRT_2 * x);
    (1.0 / re.hypot(im), -im.atan2(re))
}

/// Where `f` appears when sampled at `fs`: its alias in `[0, fs/2]`.
pub fn alias(f: f64, fs: f64) -> f64 {
    let r = f.rem_euclid(fs);
    r.min(fs - r)
}

/// One line on three axes: frequency, gain-scaled amplitudes, phases.
#[derive(Debug, Clone, Copy)]
struct Line {
    omega: f64,
    amplitude: Vector3<f64>,
    phase: Vector3<f64>,
}

/// The vibration and clipping of one run's IMU: lines with their random phases (one draw per
/// line and axis from the run's seed), broadband noise, ranges.
#[derive(Debug, Clone)]
pub struct Vibration {
    accel: Vec<Line>,
    gyro: Vec<Line>,
    accel_sigma: f64,
    gyro_sigma: f64,
    noise: Noise,
}

impl Vibration {
    /// The vibration of `spec` on a vehicle with `rotors`, sampled at IMU rate; broadband up
    /// to the Nyquist frequency of `dynamics_rate` [Hz]; phases and noise from `noise`.
    pub fn new(spec: &VibrationSpec, rotors: Rotors, dynamics_rate: f64, mut noise: Noise) -> Self {
        let fc = spec.anti_alias_cutoff;
        let mut lines = |amplitudes: [&[f64; 3]; 3]| -> Vec<Line> {
            rotors
                .lines()
                .into_iter()
                .zip(amplitudes)
                .filter(|(_, a)| a.iter().any(|&v| v > 0.0))
                .map(|(f, a)| {
                    let (gain, lag) = anti_alias_response(f, fc);
                    let phase = Vector3::from_fn(|_, _| 2.0 * PI * noise.uniform() + lag);
                    Line {
                        omega: 2.0 * PI * f,
                        amplitude: Vector3::from(*a) * gain,
                        phase,
                    }
                })
                .collect()
        };
        let accel = lines([
            &spec.accel_main_1p,
            &spec.accel_main_np,
            &spec.accel_tail_1p,
        ]);
        let gyro = lines([&spec.gyro_main_1p, &spec.gyro_main_np, &spec.gyro_tail_1p]);
        // White of two-sided density D² up to f_d/2 has variance D² f_d; through the filter,
        // D² · 2 · 1.1107 f_c (a second-order Butterworth's noise bandwidth is 1.1107 f_c).
        let band = if fc > 0.0 {
            dynamics_rate.min(2.0 * 1.1107 * fc)
        } else {
            dynamics_rate
        };
        Self {
            accel,
            gyro,
            accel_sigma: spec.accel_broadband_density * band.sqrt(),
            gyro_sigma: spec.gyro_broadband_density * band.sqrt(),
            noise,
        }
    }

    /// The vibration at `t` added to the gyro and accelerometer readings: (gyro [rad/s],
    /// specific force [m/s²]).
    pub fn at(&mut self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let sum = |lines: &[Line]| {
            lines.iter().fold(Vector3::zeros(), |acc, l| {
                acc + l
                    .amplitude
                    .zip_map(&l.phase, |a, p| a * (l.omega * t + p).sin())
            })
        };
        let mut gyro = sum(&self.gyro);
        let mut accel = sum(&self.accel);
        if self.gyro_sigma > 0.0 {
            gyro += self.noise.vector(self.gyro_sigma);
        }
        if self.accel_sigma > 0.0 {
            accel += self.noise.vector(self.accel_sigma);
        }
        (gyro, accel)
    }
}

/// `v` clipped to `±range` per axis (0: no limit), and which axes clipped.
pub fn clip(v: Vector3<f64>, range: f64) -> (Vector3<f64>, [bool; 3]) {
    if range <= 0.0 {
        return (v, [false; 3]);
    }
    let flags = [0, 1, 2].map(|k| v[k].abs() > range);
    (v.map(|x| x.clamp(-range, range)), flags)
}
