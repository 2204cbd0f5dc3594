//! Shared helpers of the filter tests: run a synthetic recording through the batch attitude
//! filter and score it against truth.
#![allow(dead_code)]

use helistate_core::attitude::batch::{self, AttitudeInputs, AttitudeSample, AttitudeSink};
use helistate_core::kalman::UpdateReport;
use helistate_core::rotation::{attitude_error, quat_from_xyzw};
use helistate_core::{AttitudeConfig, chi2};
use helistate_sim::synthetic::AttitudeRecording;
use nalgebra::{Vector3, Vector6};

/// Per-gyro-step results of one run against truth.
#[derive(Default)]
pub struct Scored {
    pub nees: Vec<f64>,
    pub attitude_error: Vec<Vector3<f64>>,
    pub bias_error: Vec<Vector3<f64>>,
    pub attitude_sigma: Vec<Vector3<f64>>,
    pub bias_sigma: Vec<Vector3<f64>>,
    pub dead_reckoning_error: Vec<f64>,
    pub inclinometer: Vec<UpdateReport>,
    pub compass: Vec<UpdateReport>,
}

struct Scorer<'a> {
    rec: &'a AttitudeRecording,
    out: Scored,
}

impl AttitudeSink for Scorer<'_> {
    fn estimate(&mut self, k: usize, s: &AttitudeSample<'_>) {
        let q_true = quat_from_xyzw("truth", self.rec.truth_quaternion[k]).unwrap();
        let q_est = quat_from_xyzw("est", s.quaternion).unwrap();
        let q_dr = quat_from_xyzw("dr", s.dead_reckoning).unwrap();
        let dtheta = attitude_error(&q_true, &q_est);
        let db = Vector3::from(self.rec.truth_bias[k]) - Vector3::from(s.gyro_bias);
        let e = Vector6::new(dtheta.x, dtheta.y, dtheta.z, db.x, db.y, db.z);
        let p_inv = s
            .covariance
            .cholesky()
            .expect("P must stay positive definite")
            .inverse();
        self.out.nees.push((e.transpose() * p_inv * e)[0]);
        self.out.attitude_error.push(dtheta);
        self.out.bias_error.push(db);
        let d = s.covariance.diagonal().map(f64::sqrt);
        self.out.attitude_sigma.push(d.fixed_rows::<3>(0).into());
        self.out.bias_sigma.push(d.fixed_rows::<3>(3).into());
        self.out
            .dead_reckoning_error
            .push(attitude_error(&q_true, &q_dr).norm());
    }
    fn inclinometer(&mut self, _j: usize, r: &UpdateReport) {
        self.out.inclinometer.push(*r);
    }
    fn compass(&mut self, _j: usize, r: &UpdateReport) {
        self.out.compass.push(*r);
    }
}

pub fn inputs(rec: &AttitudeRecording) -> AttitudeInputs<'_> {
    AttitudeInputs {
        gyro_t: &rec.gyro_t,
        gyro: &rec.gyro,
        inclinometer_t: &rec.inclinometer_t,
        inclinometer: &rec.inclinometer,
        compass_t: &rec.compass_t,
        compass: &rec.compass,
    }
}

/// Runs the batch filter and scores every gyro step (the recording's first samples
/// initialise the filter at t = 0, so every step has an estimate).
pub fn run_scored(config: &AttitudeConfig, rec: &AttitudeRecording) -> Scored {
    let mut scorer = Scorer {
        rec,
        out: Scored::default(),
    };
    let summary = batch::run(config, &inputs(rec), &mut scorer).expect("valid recording");
    assert_eq!(summary.first_estimate, 0);
    scorer.out
}

/// Two-sided 95 % interval of the average of `runs` χ²(dof) variables.
pub fn average_chi2_interval(dof: f64, runs: usize) -> (f64, f64) {
    let n = runs as f64;
    (
        chi2::quantile(0.025, dof * n) / n,
        chi2::quantile(0.975, dof * n) / n,
    )
}

/// Fraction of the averaged statistics inside `[lo, hi]`.
pub fn fraction_inside(averages: &[f64], (lo, hi): (f64, f64)) -> f64 {
    averages.iter().filter(|&&a| a >= lo && a <= hi).count() as f64 / averages.len() as f64
}

/// Element-wise mean of equally long series.
pub fn mean_series(series: &[Vec<f64>]) -> Vec<f64> {
    let n = series.len() as f64;
    (0..series[0].len())
        .map(|k| series.iter().map(|s| s[k]).sum::<f64>() / n)
        .collect()
}
