//! Monte Carlo consistency of the position/velocity filter running behind the attitude filter
//! in the Navigator (issue: position filter). Same 50 seeds and bounds as the attitude test:
//! the average of 50 NEES of 6 states must lie in [5.08, 7.00] (two-sided 95 % of χ²(300)/50)
//! at ≥ 90 % of steps; the GPS NIS (3 dof) average in its own interval likewise.
//!
//! Measured with the default attitude coupling (τ = 10 s): 0.952 inside, time-averaged ANEES
//! 5.97. With the seed's fully decoupled filters (τ = 0) the tilt error is unmodelled (a
//! 1.5 mrad tilt is a 0.015 m/s² acceleration error, correlated over seconds): ANEES 6.21 and
//! 0.888–0.928 inside over five seed blocks; that variant is checked too, at its own level.

mod common;

use common::{average_chi2_interval, fraction_inside, mean_series, run_navigation_scored};
use helistate_core::NavigatorConfig;
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};

const RUNS: usize = 50;

#[test]
fn position_nees_and_gps_nis_lie_in_their_95_percent_intervals() {
    let scenario = SyntheticScenario::paper();
    let config = NavigatorConfig::paper();
    let mut nees = Vec::new();
    let mut nis = Vec::new();
    for seed in 0..RUNS as u64 {
        let rec = synthetic_recording(&scenario, seed);
        let s = run_navigation_scored(&config, &rec);
        assert_eq!(s.position_nees.len(), rec.gyro_t.len());
        nees.push(s.position_nees);
        nis.push(s.gps.iter().skip(1).map(|r| r.nis).collect::<Vec<_>>());
    }
    let avg = mean_series(&nees);
    let bounds = average_chi2_interval(6.0, RUNS);
    let inside = fraction_inside(&avg, bounds);
    let anees = avg.iter().sum::<f64>() / avg.len() as f64;
    eprintln!("position NEES bounds {bounds:?}, inside {inside:.3}, time-averaged {anees:.3}");
    let nis_avg = mean_series(&nis);
    let nis_inside = fraction_inside(&nis_avg, average_chi2_interval(3.0, RUNS));
    eprintln!("GPS NIS inside {nis_inside:.3}");
    assert!(inside >= 0.90, "position NEES inside at {inside:.3}");
    assert!(nis_inside >= 0.90, "GPS NIS inside at {nis_inside:.3}");
    assert!((anees - 6.0).abs() < 0.15, "time-averaged ANEES {anees}");
}

#[test]
fn decoupled_seed_model_is_only_slightly_over_confident() {
    let scenario = SyntheticScenario::paper();
    let mut config = NavigatorConfig::paper();
    config.position.attitude_coupling_time = 0.0;
    let nees: Vec<Vec<f64>> = (0..RUNS as u64)
        .map(|seed| {
            run_navigation_scored(&config, &synthetic_recording(&scenario, seed)).position_nees
        })
        .collect();
    let avg = mean_series(&nees);
    let anees = avg.iter().sum::<f64>() / avg.len() as f64;
    eprintln!("decoupled: time-averaged ANEES {anees:.3}");
    // Over-confident, by the unmodelled tilt error, but by less than 10 %.
    assert!(anees > 6.05 && anees < 6.6, "{anees}");
}
