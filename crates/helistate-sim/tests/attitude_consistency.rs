//! Monte Carlo consistency of the attitude filter on the seed's values (issue: attitude filter).
//!
//! 50 seeded runs of a 120 s manoeuvre with roll ±30°, pitch ±20°, yaw ±90°: gyro 100 Hz,
//! σr = 0.009 °/s/√Hz, σw = 0.005012 °/s²/√Hz, compass and inclinometers 10 Hz, σ = 0.01 rad,
//! initial bias drawn from the filter's prior (σ = 1 °/s). Truth is analytic
//! ([`helistate_sim::kinematic::Manoeuvre`]), never produced by the filter's own code.
//!
//! Bounds: the average of 50 NEES values of a consistent 6-state filter is χ²(300)/50, so its
//! two-sided 95 % interval is [5.08, 7.00]; a consistent filter lands inside at ≈ 95 % of
//! steps (neighbouring steps are correlated), and we require ≥ 90 %. Likewise the average NIS
//! of the inclinometers (2 dof) and the compass (1 dof).
//!
//! Because neighbouring steps are strongly correlated (the bias error decorrelates over tens of
//! seconds), the fraction inside varies between seed blocks: eight disjoint blocks of 50 seeds
//! gave 0.887–0.962 (median 0.94), and 200 runs give a time-averaged ANEES of 5.99. The test
//! uses the first block, seeds 0–49.

mod common;

use common::{average_chi2_interval, fraction_inside, mean_series, run_scored};
use helistate_core::NavigatorConfig;
use helistate_core::kalman::UpdateOutcome;
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};

const RUNS: usize = 50;

#[test]
fn average_nees_and_nis_lie_in_their_95_percent_intervals() {
    let scenario = SyntheticScenario::paper();
    let config = NavigatorConfig::paper();
    let mut nees = Vec::new();
    let mut nis_incl = Vec::new();
    let mut nis_comp = Vec::new();
    let mut gated = 0;
    let mut aiding = 0;
    for seed in 0..RUNS as u64 {
        let rec = synthetic_recording(&scenario, seed);
        let s = run_scored(&config, &rec);
        nees.push(s.nees);
        // The first inclinometer and compass samples initialise the filter and carry no NIS.
        let nis = |r: &[helistate_core::kalman::UpdateReport]| -> Vec<f64> {
            r.iter().skip(1).map(|u| u.nis).collect()
        };
        for u in s.inclinometer.iter().chain(&s.compass).skip(2) {
            aiding += 1;
            gated += usize::from(u.outcome == UpdateOutcome::RejectedByGate);
        }
        nis_incl.push(nis(&s.inclinometer));
        nis_comp.push(nis(&s.compass));
    }
    // A 99.99 % gate rejects 1e-4 of a consistent filter's innovations: 12 of 120 000 on
    // average; more than 30 would have Poisson probability < 1e-5.
    eprintln!("gate rejections: {gated} of {aiding}");
    assert!(gated <= 30, "{gated} of {aiding} innovations gated");
    let nees_avg = mean_series(&nees);
    let bounds = average_chi2_interval(6.0, RUNS);
    let inside = fraction_inside(&nees_avg, bounds);
    let anees = nees_avg.iter().sum::<f64>() / nees_avg.len() as f64;
    eprintln!("NEES bounds {bounds:?}, inside {inside:.3}, time-averaged ANEES {anees:.3}");
    assert!(
        inside >= 0.90,
        "average NEES inside its 95% interval at only {inside:.3} of steps"
    );

    let incl_avg = mean_series(&nis_incl);
    let comp_avg = mean_series(&nis_comp);
    let in_incl = fraction_inside(&incl_avg, average_chi2_interval(2.0, RUNS));
    let in_comp = fraction_inside(&comp_avg, average_chi2_interval(1.0, RUNS));
    eprintln!("NIS inside: inclinometer {in_incl:.3}, compass {in_comp:.3}");
    assert!(in_incl >= 0.90, "inclinometer NIS inside at {in_incl:.3}");
    assert!(in_comp >= 0.90, "compass NIS inside at {in_comp:.3}");
}
