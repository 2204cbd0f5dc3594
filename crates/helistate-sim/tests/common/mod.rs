//! Shared helpers of the filter tests: run a synthetic recording through the batch attitude
//! filter and score it against truth.
#![allow(dead_code)]

use helistate_core::kalman::UpdateReport;
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, PositionState, Stream,
};
use helistate_core::rotation::{attitude_error, quat_from_xyzw};
use helistate_core::{NavigatorConfig, chi2};
use helistate_sim::synthetic::SyntheticRecording;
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
    pub gps: Vec<UpdateReport>,
    /// Position/velocity NEES per step (6 dof), once the position filter runs.
    pub position_nees: Vec<f64>,
    pub position_error: Vec<Vector3<f64>>,
    pub velocity_error: Vec<Vector3<f64>>,
    pub position_sigma: Vec<Vector3<f64>>,
    pub velocity_sigma: Vec<Vector3<f64>>,
    pub dead_reckoning_position_error: Vec<Vector3<f64>>,
    /// Accelerometer-bias estimate and σ (zero σ without the bias state).
    pub accel_bias: Vec<Vector3<f64>>,
    pub accel_bias_sigma: Vec<Vector3<f64>>,
}

struct Scorer<'a> {
    rec: &'a SyntheticRecording,
    out: Scored,
}

impl<const N: usize> NavigationSink<N> for Scorer<'_> {
    fn estimate(
        &mut self,
        k: usize,
        _t: f64,
        s: &AttitudeState<'_>,
        position: Option<&PositionState<'_, N>>,
    ) {
        match position {
            Some(p) => self.position(k, p),
            None => self.no_position(),
        }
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
    fn aiding(&mut self, stream: Stream, _j: usize, r: &UpdateReport) {
        match stream {
            Stream::Inclinometer => self.out.inclinometer.push(*r),
            Stream::Compass => self.out.compass.push(*r),
            Stream::Gps => self.out.gps.push(*r),
            _ => {}
        }
    }
}

impl Scorer<'_> {
    /// A row before the position filter starts: NaN, so every series stays one row per
    /// gyro sample.
    fn no_position(&mut self) {
        let nan = Vector3::repeat(f64::NAN);
        let o = &mut self.out;
        o.position_nees.push(f64::NAN);
        for v in [
            &mut o.position_error,
            &mut o.velocity_error,
            &mut o.position_sigma,
            &mut o.velocity_sigma,
            &mut o.dead_reckoning_position_error,
            &mut o.accel_bias,
            &mut o.accel_bias_sigma,
        ] {
            v.push(nan);
        }
    }

    fn position<const N: usize>(&mut self, k: usize, p: &PositionState<'_, N>) {
        let dr = Vector3::from(self.rec.truth_position[k]) - Vector3::from(p.position);
        let du = Vector3::from(self.rec.truth_velocity[k]) - Vector3::from(p.velocity);
        let e = Vector6::new(dr.x, dr.y, dr.z, du.x, du.y, du.z);
        // NEES of [δr, δu] uses their marginal covariance, whatever else the state holds.
        let marginal: nalgebra::Matrix6<f64> = p.covariance.fixed_view::<6, 6>(0, 0).into_owned();
        let p_inv = marginal
            .cholesky()
            .expect("P must stay positive definite")
            .inverse();
        self.out.position_nees.push((e.transpose() * p_inv * e)[0]);
        self.out.position_error.push(dr);
        self.out.velocity_error.push(du);
        let d = p.covariance.diagonal().map(f64::sqrt);
        self.out.position_sigma.push(d.fixed_rows::<3>(0).into());
        self.out.velocity_sigma.push(d.fixed_rows::<3>(3).into());
        self.out.accel_bias.push(Vector3::from(p.accel_bias));
        self.out.accel_bias_sigma.push(if N >= 9 {
            Vector3::new(d[6], d[7], d[8])
        } else {
            Vector3::zeros()
        });
        self.out.dead_reckoning_position_error.push(
            Vector3::from(self.rec.truth_position[k]) - Vector3::from(p.dead_reckoning_position),
        );
    }
}

/// The recording's streams; `with_translation` adds the accelerometers and GPS.
pub fn inputs(rec: &SyntheticRecording, with_translation: bool) -> NavigationInputs<'_> {
    let mut i = NavigationInputs {
        gyro_t: &rec.gyro_t,
        gyro: &rec.gyro,
        inclinometer_t: &rec.inclinometer_t,
        inclinometer: &rec.inclinometer,
        compass_t: &rec.compass_t,
        compass: &rec.compass,
        ..NavigationInputs::default()
    };
    if with_translation {
        i.accel_t = &rec.accel_t;
        i.accel = &rec.accel;
        i.gps_t = &rec.gps_t;
        i.gps = &rec.gps;
    }
    i
}

/// Runs the attitude filter alone and scores every gyro step (the recording's first samples
/// initialise the filter at t = 0, so every step has an estimate).
pub fn run_scored(config: &NavigatorConfig, rec: &SyntheticRecording) -> Scored {
    run_inputs(config, rec, &inputs(rec, false))
}

/// Runs both filters and scores every gyro step.
pub fn run_navigation_scored(config: &NavigatorConfig, rec: &SyntheticRecording) -> Scored {
    run_inputs(config, rec, &inputs(rec, true))
}

/// Runs `inputs` (streams of `rec`, possibly edited) and scores against `rec`'s truth.
pub fn run_inputs(
    config: &NavigatorConfig,
    rec: &SyntheticRecording,
    inputs: &NavigationInputs<'_>,
) -> Scored {
    let mut scorer = Scorer {
        rec,
        out: Scored::default(),
    };
    let summary = match config.position.states() {
        6 => batch::run::<6>(config, inputs, &mut scorer),
        _ => batch::run::<9>(config, inputs, &mut scorer),
    }
    .expect("valid recording");
    assert_eq!(summary.first_attitude, 0);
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

/// Fraction of the averaged statistics inside `[lo, hi]` (NaN steps, before a filter
/// starts, are not counted).
pub fn fraction_inside(averages: &[f64], (lo, hi): (f64, f64)) -> f64 {
    let finite = averages.iter().filter(|a| a.is_finite());
    let n = finite.clone().count();
    finite.filter(|&&a| a >= lo && a <= hi).count() as f64 / n as f64
}

/// Element-wise mean of equally long series.
pub fn mean_series(series: &[Vec<f64>]) -> Vec<f64> {
    let n = series.len() as f64;
    (0..series[0].len())
        .map(|k| series.iter().map(|s| s[k]).sum::<f64>() / n)
        .collect()
}

/// Mean and standard error over runs of each run's time-averaged statistic.
///
/// A run's NEES is correlated over seconds, so the per-step χ² band says little about its
/// time average; the runs are independent, so the spread of the per-run averages gives the
/// standard error of their mean, correlation included (the "seed-to-seed spread" interval).
pub fn seed_mean_and_standard_error(series: &[Vec<f64>]) -> (f64, f64) {
    // NaN steps (before a filter starts) are not part of a run's average.
    let per_run: Vec<f64> = series
        .iter()
        .map(|s| {
            let f: Vec<f64> = s.iter().copied().filter(|x| x.is_finite()).collect();
            f.iter().sum::<f64>() / f.len() as f64
        })
        .collect();
    let n = per_run.len() as f64;
    let mean = per_run.iter().sum::<f64>() / n;
    let var = per_run.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Two-sided 95 % quantile of Student's t with 49 degrees of freedom (50 runs), from tables.
pub const T_975_49: f64 = 2.009_575;
