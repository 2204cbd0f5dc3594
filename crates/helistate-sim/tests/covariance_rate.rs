//! The covariance at a fixed rate (`covariance_period`, 10 ms by default, as PX4 EKF2): at
//! 200 Hz it steps every other IMU sample, and the filters stay as consistent as stepping at
//! every sample. At 100 Hz nothing changes (the paper's runs are byte-identical).

mod common;

use common::{run_navigation_scored, seed_mean_and_standard_error};
use helistate_core::NavigatorConfig;
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};

const RUNS: u64 = 20;

fn anees(config: &NavigatorConfig, rate: f64) -> ((f64, f64), (f64, f64)) {
    let scenario = SyntheticScenario {
        gyro_rate: rate,
        duration: 60.0,
        ..SyntheticScenario::paper()
    };
    let (mut att, mut pos) = (Vec::new(), Vec::new());
    for seed in 0..RUNS {
        let s = run_navigation_scored(config, &synthetic_recording(&scenario, seed));
        att.push(s.nees);
        pos.push(s.position_nees);
    }
    (
        seed_mean_and_standard_error(&att),
        seed_mean_and_standard_error(&pos),
    )
}

#[test]
fn every_other_sample_at_200_hz_is_as_consistent_as_every_sample() {
    // Measured (seeds 0–19, 60 s, the same noise draws for both, so the difference is the
    // discretisation's alone): attitude ANEES 6.0794 every sample, 6.0809 every other
    // (+0.025 %); position 6.0662 and 6.0800 (+0.23 %); seed-to-seed SE 0.28 and 0.12.
    // Bounds: 2× those departures.
    let every = NavigatorConfig {
        attitude: helistate_core::AttitudeConfig {
            covariance_period: 0.0,
            ..helistate_core::AttitudeConfig::paper()
        },
        position: helistate_core::PositionConfig {
            covariance_period: 0.0,
            ..helistate_core::PositionConfig::paper()
        },
        ..NavigatorConfig::paper()
    };
    let (a_every, p_every) = anees(&every, 200.0);
    let (a_dec, p_dec) = anees(&NavigatorConfig::paper(), 200.0);
    eprintln!(
        "200 Hz: attitude ANEES every sample {:.4} ± {:.4}, every other {:.4} ± {:.4}; \
         position {:.4} ± {:.4} vs {:.4} ± {:.4}",
        a_every.0, a_every.1, a_dec.0, a_dec.1, p_every.0, p_every.1, p_dec.0, p_dec.1
    );
    assert!((a_dec.0 / a_every.0 - 1.0).abs() < 5e-4);
    assert!((p_dec.0 / p_every.0 - 1.0).abs() < 5e-3);
}

#[test]
fn the_covariance_says_when_it_was_last_stepped() {
    use helistate_core::{Navigator, NavigatorConfig};
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    nav.gyro(0.0, &[0.0; 3]).unwrap();
    nav.inclinometers(0.0, 0.0, 0.0).unwrap();
    nav.compass(0.0, 0.0).unwrap();
    let times: Vec<f64> = (1..=4)
        .map(|k| {
            let t = f64::from(k) * 0.005;
            nav.gyro(t, &[0.0, 0.0, 0.1]).unwrap();
            nav.attitude().covariance_time().unwrap()
        })
        .collect();
    // 200 Hz against a 10 ms period: the covariance steps at 10 and 20 ms only.
    assert_eq!(times, [0.0, 0.01, 0.01, 0.02]);
    // An update brings it to the measurement's time first.
    nav.gyro(0.025, &[0.0, 0.0, 0.1]).unwrap();
    nav.compass(0.025, 0.0).unwrap();
    assert_eq!(nav.attitude().covariance_time(), Some(0.025));
}
