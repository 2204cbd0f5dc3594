//! Monte Carlo consistency of the position/velocity filter running behind the attitude filter
//! in the Navigator. Same 50 seeds and statistics as `attitude_consistency.rs`: each mean
//! (NEES of `[δr, δu]`, 6 dof; GPS NIS, 3 dof) over the runs must lie within `MODEL_TOLERANCE`
//! of its dof plus the t-interval of the seed-to-seed spread of the per-run time averages
//! (which accounts for the correlation of one run's NEES over seconds).
//!
//! Measured with the default attitude coupling (τ = 10 s), seeds 0–49: ANEES 5.973 ± 0.046
//! (allowed ± 0.156), GPS NIS 2.993 ± 0.014, per-step GPS NIS inside its band at 0.958. With
//! the paper's fully decoupled filters (τ = 0) the tilt error is unmodelled (a 1.5 mrad tilt is
//! a 0.015 m/s² acceleration error, correlated over seconds): ANEES 6.212 ± 0.048, over-
//! confident by more than the interval allows, so that variant must fail the check the
//! coupled one passes.

mod common;

use common::{
    T_975_49, average_chi2_interval, fraction_inside, mean_series, run_navigation_scored,
    seed_mean_and_standard_error,
};
use helistate_core::NavigatorConfig;
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};

const RUNS: usize = 50;
/// Relative departure from consistency accepted beyond the sampling interval: 1 %, twice the
/// largest measured (NEES −0.45 %, GPS NIS −0.25 %); the decoupled model departs by +3.5 %.
const MODEL_TOLERANCE: f64 = 0.01;

struct Runs {
    nees: Vec<Vec<f64>>,
    nis: Vec<Vec<f64>>,
}

fn runs(config: &NavigatorConfig) -> Runs {
    let scenario = SyntheticScenario::paper();
    let mut out = Runs {
        nees: Vec::new(),
        nis: Vec::new(),
    };
    for seed in 0..RUNS as u64 {
        let rec = synthetic_recording(&scenario, seed);
        let s = run_navigation_scored(config, &rec);
        assert_eq!(s.position_nees.len(), rec.gyro_t.len());
        out.nees.push(s.position_nees);
        out.nis.push(
            s.gps
                .iter()
                .map(|r| r.nis)
                .filter(|n| n.is_finite())
                .collect(),
        );
    }
    out
}

/// `(mean − dof) / allowed`: inside `[−1, 1]` for a consistent filter.
fn departure(name: &str, series: &[Vec<f64>], dof: f64) -> f64 {
    let (mean, se) = seed_mean_and_standard_error(series);
    let allowed = MODEL_TOLERANCE * dof + T_975_49 * se;
    eprintln!("{name}: mean {mean:.4} ± {se:.4} (SE), dof {dof}, allowed ± {allowed:.4}");
    (mean - dof) / allowed
}

#[test]
fn position_nees_and_gps_nis_lie_in_their_95_percent_intervals() {
    let r = runs(&NavigatorConfig::paper());
    let d_nees = departure("position NEES", &r.nees, 6.0);
    let d_nis = departure("GPS NIS", &r.nis, 3.0);
    assert!(d_nees.abs() <= 1.0, "NEES departure {d_nees}");
    assert!(d_nis.abs() <= 1.0, "GPS NIS departure {d_nis}");
    let per_step = fraction_inside(&mean_series(&r.nis), average_chi2_interval(3.0, RUNS));
    // 600 GPS steps: the 99.9 % binomial lower bound of 95 % is 0.922.
    eprintln!("GPS NIS: seed average inside its 95 % band at {per_step:.3} of steps");
    assert!(per_step >= 0.922, "GPS NIS inside at {per_step:.3}");
}

#[test]
fn the_decoupled_paper_model_fails_the_consistency_check() {
    let mut config = NavigatorConfig::paper();
    config.position.attitude_coupling_time = 0.0;
    let d = departure("decoupled position NEES", &runs(&config).nees, 6.0);
    assert!(
        d > 1.0,
        "decoupled NEES departure {d}: expected over-confidence"
    );
}
