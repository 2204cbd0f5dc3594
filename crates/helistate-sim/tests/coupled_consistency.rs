//! Monte Carlo consistency of the coupled 15-state filter (issue 14) on the synthetic paper
//! recordings of `position_consistency.rs` (the lively manoeuvre, 120 s, 100 Hz IMU,
//! inclinometers and compass at 10 Hz, GPS at 5 Hz), with and without a true accelerometer
//! bias, and the cascade beside it on the same recordings.
//!
//! Measured, 100 seeds, from 2 s on (mean of the per-run time averages ± its standard error;
//! allowed: 1 % of the dof plus the t-interval of that spread, as `position_consistency.rs`):
//!
//! | true accelerometer bias | NEES 15 | attitude NEES 3 | velocity–position NEES 6 |
//! |---|---|---|---|
//! | none | 14.81 ± 0.18 | 2.992 ± 0.046 | 5.957 ± 0.032 |
//! | (0.2, −0.15, 0.1) m/s² | 14.92 ± 0.19 | 2.993 ± 0.046 | 5.985 ± 0.032 |
//!
//! With the default bias random walk (1e-3 m/s³/√Hz) against these constant biases the
//! filter is under-confident in the bias: 15-state NEES 14.07 ± 0.17 (50 seeds). The bias
//! ends inside 3σ (σ ≤ 5.3 mm/s²) on all 300 axes.

mod common;

use common::{run_navigation_scored, seed_mean_and_standard_error};
use helistate_core::rotation::{attitude_error, quat_from_xyzw};
use helistate_core::{CoupledFilter, NavigatorConfig};
use helistate_sim::synthetic::{SyntheticRecording, SyntheticScenario, synthetic_recording};
use nalgebra::{SMatrix, SVector, Vector3};

const RUNS: u64 = 100;
/// Two-sided 95 % quantile of Student's t with 99 degrees of freedom (100 runs), from tables.
const T_975_99: f64 = 1.984_217;
/// The filter is scored from here on [s]: the velocity is unknown until the second fix and
/// the accelerometer bias takes the first turns to become observable.
const SETTLE: f64 = 2.0;
/// Relative departure from consistency accepted beyond the sampling interval, as
/// `position_consistency.rs`.
const MODEL_TOLERANCE: f64 = 0.01;

/// Per IMU step after `SETTLE`: NEES of the whole state (15), of `δθ` (3) and of `[δv, δp]`
/// (6); accelerometer-bias error and σ at the end.
#[derive(Default)]
struct Scored {
    nees: Vec<f64>,
    attitude_nees: Vec<f64>,
    position_nees: Vec<f64>,
    position_error: Vec<f64>,
    tilt_error: Vec<f64>,
    final_bias_error: Vector3<f64>,
    final_bias_sigma: Vector3<f64>,
    gps_rejected: u64,
}

fn nees<const K: usize>(e: &SVector<f64, K>, p: &SMatrix<f64, K, K>) -> f64 {
    let inv = p.cholesky().expect("P positive definite").inverse();
    (e.transpose() * inv * e)[0]
}

/// Feeds `rec` in time order (at equal times: gyro, accelerometer, then the aiding samples
/// of that instant) and scores against its truth.
fn run_coupled(config: &NavigatorConfig, rec: &SyntheticRecording, bias: &[f64; 3]) -> Scored {
    let mut f = CoupledFilter::new(config.attitude, config.position).unwrap();
    let (mut i, mut c, mut g) = (0, 0, 0);
    let mut out = Scored::default();
    for k in 0..rec.gyro_t.len() {
        let t = rec.gyro_t[k];
        f.propagate_gyro(t, &rec.gyro[k]).unwrap();
        f.propagate_accel(t, &rec.accel[k], 0).unwrap();
        while i < rec.inclinometer_t.len() && rec.inclinometer_t[i] <= t + 1e-9 {
            let [roll, pitch] = rec.inclinometer[i];
            f.update_inclinometers(rec.inclinometer_t[i], roll, pitch)
                .unwrap();
            i += 1;
        }
        while c < rec.compass_t.len() && rec.compass_t[c] <= t + 1e-9 {
            f.update_compass(rec.compass_t[c], rec.compass[c]).unwrap();
            c += 1;
        }
        while g < rec.gps_t.len() && rec.gps_t[g] <= t + 1e-9 {
            f.update_gps(rec.gps_t[g], &rec.gps[g]).unwrap();
            g += 1;
        }
        let (Some(a), Some(n)) = (f.attitude(), f.position()) else {
            continue;
        };
        if t < SETTLE {
            continue;
        }
        let q_true = quat_from_xyzw("truth", rec.truth_quaternion[k]).unwrap();
        let dtheta = attitude_error(&q_true, &a.q);
        let dv = Vector3::from(rec.truth_velocity[k]) - n.velocity;
        let dp = Vector3::from(rec.truth_position[k]) - n.position;
        let dbg = Vector3::from(rec.truth_bias[k]) - a.bias;
        let dba = Vector3::from(*bias) - n.accel_bias;
        let mut e = SVector::<f64, 15>::zeros();
        for (o, v) in [(0, dtheta), (3, dv), (6, dp), (9, dbg), (12, dba)] {
            e.fixed_rows_mut::<3>(o).copy_from(&v);
        }
        let p = f.covariance();
        out.nees.push(nees(&e, p));
        out.attitude_nees
            .push(nees(&dtheta, &p.fixed_view::<3, 3>(0, 0).into_owned()));
        let pv = e.fixed_rows::<6>(3).into_owned();
        out.position_nees
            .push(nees(&pv, &p.fixed_view::<6, 6>(3, 3).into_owned()));
        out.position_error.push(dp.norm());
        out.tilt_error.push(dtheta.xy().norm());
        out.final_bias_error = dba;
        out.final_bias_sigma = Vector3::from_fn(|j, _| p[(12 + j, 12 + j)].sqrt());
    }
    out.gps_rejected = f.gps_counters.rejected;
    out
}

fn coupled_config() -> NavigatorConfig {
    let mut c = NavigatorConfig::paper();
    c.position.estimate_accel_bias = true;
    c.position.attitude_coupling_time = 0.0;
    // The recordings' bias is constant: a random walk of the default 1e-3 m/s³/√Hz would
    // make the filter under-confident in it (15-state NEES 14.07 ± 0.17).
    c.position.accel_bias_random_walk_density = 1e-6;
    c
}

/// `(mean − dof) / allowed` over the runs, as `position_consistency.rs`.
fn departure(name: &str, series: &[Vec<f64>], dof: f64) -> f64 {
    let (mean, se) = seed_mean_and_standard_error(series);
    let allowed = MODEL_TOLERANCE * dof + T_975_99 * se;
    eprintln!("{name}: mean {mean:.4} ± {se:.4} (SE), dof {dof}, allowed ± {allowed:.4}");
    (mean - dof) / allowed
}

fn scenario(bias: [f64; 3]) -> SyntheticScenario {
    SyntheticScenario {
        accel_bias: bias,
        ..SyntheticScenario::paper()
    }
}

fn consistency(bias: [f64; 3]) {
    let s = scenario(bias);
    let runs: Vec<Scored> = (0..RUNS)
        .map(|seed| run_coupled(&coupled_config(), &synthetic_recording(&s, seed), &bias))
        .collect();
    let pick = |f: fn(&Scored) -> &Vec<f64>| runs.iter().map(|r| f(r).clone()).collect::<Vec<_>>();
    let d = [
        departure("coupled NEES (15)", &pick(|r| &r.nees), 15.0),
        departure(
            "coupled attitude NEES (3)",
            &pick(|r| &r.attitude_nees),
            3.0,
        ),
        departure(
            "coupled position NEES (6)",
            &pick(|r| &r.position_nees),
            6.0,
        ),
    ];
    for (name, x) in ["15", "attitude", "position"].iter().zip(d) {
        assert!(x.abs() <= 1.0, "{name} NEES departure {x}");
    }
    // The bias estimate ends within 3σ on every axis of (nearly) every run: 3σ holds 99.7 %
    // of a consistent estimate's axes, so 300 axes may miss a few times (2.7 % of 300 is 0.9 on average).
    let outside = runs
        .iter()
        .flat_map(|r| (0..3).map(|j| r.final_bias_error[j].abs() > 3.0 * r.final_bias_sigma[j]))
        .filter(|&x| x)
        .count();
    let sigma = runs
        .iter()
        .map(|r| r.final_bias_sigma.max())
        .fold(0.0, f64::max);
    eprintln!("accelerometer bias outside 3σ on {outside} of 300 axes; largest σ {sigma:.4}");
    assert!(outside <= 4, "{outside} axes outside 3σ");
    // The 99.99 % gate refuses 6 of the 60 000 fixes on average; 15 is the 99.9 % Poisson
    // bound.
    let rejected = runs.iter().map(|r| r.gps_rejected).sum::<u64>();
    eprintln!("GPS fixes rejected: {rejected} of {}", 600 * RUNS);
    assert!(rejected <= 15, "{rejected} fixes rejected");
}

#[test]
fn the_coupled_filter_is_consistent_without_an_accelerometer_bias() {
    consistency([0.0; 3]);
}

#[test]
fn the_coupled_filter_is_consistent_with_an_accelerometer_bias() {
    consistency([0.2, -0.15, 0.1]);
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// With a 0.2 m/s² accelerometer bias the cascade (which cannot see it: its position
/// filter takes the attitude as given and, with the attitude coupling, has no bias state)
/// against the coupled filter, on the same 20 recordings. Measured, RMS from 2 s on: cascade
/// position 0.1150 m, tilt 2.308 mrad; coupled 0.0746 m, 2.129 mrad.
#[test]
fn with_an_accelerometer_bias_the_coupled_filter_beats_the_cascade() {
    let bias = [0.2, 0.0, 0.0];
    let s = scenario(bias);
    let (mut cascade, mut coupled) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for seed in 0..20 {
        let rec = synthetic_recording(&s, seed);
        let c = run_coupled(&coupled_config(), &rec, &bias);
        coupled.0.push(rms(&c.position_error));
        coupled.1.push(rms(&c.tilt_error));
        let k = run_navigation_scored(&NavigatorConfig::paper(), &rec);
        let from = (SETTLE * 100.0) as usize;
        let position: Vec<f64> = k.position_error[from..].iter().map(|e| e.norm()).collect();
        let tilt: Vec<f64> = k.attitude_error[from..]
            .iter()
            .map(|e| e.xy().norm())
            .collect();
        cascade.0.push(rms(&position));
        cascade.1.push(rms(&tilt));
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (cp, ct) = (mean(&cascade.0), mean(&cascade.1));
    let (kp, kt) = (mean(&coupled.0), mean(&coupled.1));
    eprintln!("0.2 m/s² accelerometer bias, 20 seeds, RMS after {SETTLE} s:");
    eprintln!("  cascade: position {cp:.4} m, tilt {:.4} mrad", ct * 1e3);
    eprintln!("  coupled: position {kp:.4} m, tilt {:.4} mrad", kt * 1e3);
    assert!(kp < cp, "position: coupled {kp} vs cascade {cp}");
    assert!(kt < ct, "tilt: coupled {kt} vs cascade {ct}");
}
