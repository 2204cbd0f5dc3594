//! GPS latency in the closed loop, with and without the filter told of it: the paper's A109
//! manoeuvre, 100 seeds, 0.1, 0.2 and 0.4 s of latency.
//!
//! Measured (seeds 0–99; position RMS over the run as a ratio to the zero-latency run of the
//! same seed, averaged over seeds; NEES of `[δr, δu]` at the fusion horizon, 6 dof):
//!
//! | latency | fusion horizon RMS | current-time output RMS | NEES | not told: output RMS |
//! |---|---|---|---|---|
//! | 0.1 s | ×1.004 | ×1.146 | 5.912 ± 0.090 | ×35.7 |
//! | 0.2 s | ×1.004 | ×1.304 | 5.913 ± 0.090 | ×74.3 |
//! | 0.4 s | ×1.007 | ×1.650 | 5.956 ± 0.096 | ×196, 3 of 10 runs diverge |
//!
//! At the fusion horizon the filter is as good as with no latency at all: each fix meets the
//! state of its own time. The current-time output must be worse: it carries the horizon state
//! forward through the last `latency` seconds on the IMU alone, so its error adds the
//! velocity error times the latency (and position and velocity errors are positively
//! correlated). That it is no worse than this floor is checked separately: the output
//! predictor against re-integrating the buffer, in `output_predictor_matches_reintegration`.

use helistate_sim::closed_loop::{Feedback, Scenario, SimOutput, simulate};

const SEEDS: u64 = 100;

fn scenario(latency: f64, told: bool) -> Scenario {
    let mut s = Scenario::paper("a109").unwrap();
    s.sensors.gps.latency = latency;
    s.estimator.delays.gps = if told { latency } else { 0.0 };
    s
}

fn rms(rows: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = rows.filter(|x| x.is_finite()).collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Current-time position RMS, fusion-horizon position RMS, mean position NEES.
fn errors(o: &SimOutput) -> (f64, f64, f64) {
    let r = &o.record;
    let now = rms(r.t.iter().enumerate().map(|(k, _)| {
        if !r.filter.valid[k] {
            return f64::NAN;
        }
        let (a, b) = (r.position[k], r.filter.position[k]);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }));
    let horizon = rms(r.fusion_error.iter().map(|e| e[1]));
    let nees: Vec<f64> = r
        .nees
        .iter()
        .map(|n| n[1])
        .filter(|x| x.is_finite())
        .collect();
    (now, horizon, nees.iter().sum::<f64>() / nees.len() as f64)
}

/// Per seed: current-time and fusion-horizon position RMS relative to the zero-latency run
/// of the same seed, and the mean NEES; `None` where the run diverged.
fn per_seed(latency: f64, told: bool, seeds: u64) -> Vec<Option<(f64, f64, f64)>> {
    (0..seeds)
        .map(|seed| {
            let base = baseline(seed)?;
            let late = errors(&simulate(&scenario(latency, told), Feedback::Filter, seed).ok()?);
            Some((late.0 / base.0, late.1 / base.1, late.2))
        })
        .collect()
}

/// Current-time RMS, fusion-horizon RMS, mean NEES of one run.
type Errors = (f64, f64, f64);

/// The zero-latency run of `seed`, computed once for every latency that compares with it.
fn baseline(seed: u64) -> Option<Errors> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static RUNS: OnceLock<Mutex<HashMap<u64, Errors>>> = OnceLock::new();
    let runs = RUNS.get_or_init(Mutex::default);
    if let Some(&e) = runs.lock().ok()?.get(&seed) {
        return Some(e);
    }
    let e = errors(&simulate(&scenario(0.0, true), Feedback::Filter, seed).ok()?);
    runs.lock().ok()?.insert(seed, e);
    Some(e)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Two-sided 95 % quantile of Student's t with 99 degrees of freedom (100 runs), from tables.
const T_975_99: f64 = 1.984_217;
/// Relative departure of the NEES from its 6 dof accepted beyond the sampling interval, as in
/// `position_consistency.rs`: 1 %.
const MODEL_TOLERANCE: f64 = 0.01;

#[test]
fn latency_told_to_the_filter_is_compensated() {
    // Bounds: the horizon RMS ratio 2× its largest measured departure from 1 (0.007); the
    // current-time output ratio its measured value plus a fifth of its excess over 1 (see the
    // module docs for why it exceeds the horizon's).
    for (latency, output_bound) in [(0.1, 1.18), (0.2, 1.37), (0.4, 1.79)] {
        let runs: Vec<(f64, f64, f64)> = per_seed(latency, true, SEEDS)
            .into_iter()
            .map(|r| r.expect("a compensated run never diverges"))
            .collect();
        let now = mean(&runs.iter().map(|r| r.0).collect::<Vec<_>>());
        let horizon = mean(&runs.iter().map(|r| r.1).collect::<Vec<_>>());
        let nees: Vec<f64> = runs.iter().map(|r| r.2).collect();
        let m = mean(&nees);
        let se = (nees.iter().map(|x| (x - m).powi(2)).sum::<f64>()
            / ((nees.len() - 1) * nees.len()) as f64)
            .sqrt();
        let allowed = MODEL_TOLERANCE * 6.0 + T_975_99 * se;
        eprintln!(
            "GPS latency {latency} s, compensated: output RMS ×{now:.3}, horizon RMS \
             ×{horizon:.3}, NEES {m:.3} ± {se:.3} (allowed ± {allowed:.3})"
        );
        assert!(horizon <= 1.014, "horizon RMS ratio {horizon}");
        assert!(now <= output_bound, "output RMS ratio {now}");
        assert!((m - 6.0).abs() <= allowed, "NEES {m} ± {se}");
    }
}

#[test]
fn latency_not_told_is_far_worse() {
    for latency in [0.1, 0.2, 0.4] {
        let runs = per_seed(latency, false, 10);
        let diverged = runs.iter().filter(|r| r.is_none()).count();
        let ok: Vec<(f64, f64, f64)> = runs.into_iter().flatten().collect();
        let now = mean(&ok.iter().map(|r| r.0).collect::<Vec<_>>());
        let nees = mean(&ok.iter().map(|r| r.2).collect::<Vec<_>>());
        eprintln!(
            "GPS latency {latency} s, not told: output RMS ×{now:.1}, NEES {nees:.0}, \
             {diverged} of 10 runs diverged"
        );
        assert!(diverged > 0 || now > 10.0, "ratio {now}");
    }
}

/// Open loop, the paper's synthetic flight with GPS delayed by 0.4 s and compass and
/// inclinometers by 0.1 s: at every IMU sample, the distance between the O(1) output predictor
/// and re-integrating every buffered sample from the horizon state (the exact
/// re-propagation) in attitude [rad], position [m] and velocity [m/s]; the worst over the run,
/// after 2 s and after 10 s.
fn predictor_against_reintegration<const N: usize>(
    cfg: &helistate_core::navigator::NavigatorConfig,
) -> [[f64; 3]; 3] {
    use helistate_core::navigator::Navigator;
    use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};
    let rec = synthetic_recording(&SyntheticScenario::paper(), 0);
    let (dg, da) = (cfg.delays.gps, cfg.delays.compass);
    let mut nav = Navigator::<N>::new(cfg).unwrap();
    let (mut i, mut c, mut g) = (0, 0, 0);
    let mut worst = [[0.0f64; 3]; 3];
    let eps = 1e-9;
    for k in 0..rec.gyro_t.len() {
        let t = rec.gyro_t[k];
        nav.gyro(t, &rec.gyro[k]).unwrap();
        nav.accel(t, &rec.accel[k]).unwrap();
        while i < rec.inclinometer_t.len() && rec.inclinometer_t[i] + da <= t + eps {
            let [roll, pitch] = rec.inclinometer[i];
            nav.inclinometers(rec.inclinometer_t[i] + da, roll, pitch)
                .unwrap();
            i += 1;
        }
        while c < rec.compass_t.len() && rec.compass_t[c] + da <= t + eps {
            nav.compass(rec.compass_t[c] + da, rec.compass[c]).unwrap();
            c += 1;
        }
        while g < rec.gps_t.len() && rec.gps_t[g] + dg <= t + eps {
            nav.gps(rec.gps_t[g] + dg, &rec.gps[g]).unwrap();
            g += 1;
        }
        while nav.next_event().is_some() {}
        let (Some(o), Some(x)) = (nav.output(), nav.reintegrated_output().unwrap()) else {
            continue;
        };
        let (Some(a), Some(b)) = (o.position, x.position) else {
            continue;
        };
        let d = [
            o.attitude.q.angle_to(&x.attitude.q),
            (a.position - b.position).norm(),
            (a.velocity - b.velocity).norm(),
        ];
        for (w, after) in worst.iter_mut().zip([f64::NEG_INFINITY, 2.0, 10.0]) {
            if t > after {
                for j in 0..3 {
                    w[j] = w[j].max(d[j]);
                }
            }
        }
    }
    worst
}

fn delayed_config() -> helistate_core::navigator::NavigatorConfig {
    let mut cfg = helistate_core::navigator::NavigatorConfig::paper();
    cfg.delays.gps = 0.4;
    cfg.delays.compass = 0.1;
    cfg.delays.inclinometer = 0.1;
    cfg
}

#[test]
fn output_predictor_matches_reintegration() {
    // Measured: worst 2.3e-4 rad, 1.2e-3 m, 7.8e-3 m/s in the first second, while the gyro
    // bias converges (the predictor re-anchors on the horizon at every sample, but samples it
    // integrated before a bias change keep the old bias until the horizon passes them: their
    // attitude is turned in closed form, their velocity is not); after 2 s 7.8e-5 rad,
    // 8.3e-4 m, 5.8e-3 m/s; after 10 s 5.2e-6 rad, 4.5e-5 m, 2.5e-4 m/s. (The filters' own
    // errors are ~3e-3 rad, ~0.07 m and ~0.15 m/s.) Bounds: 2× those.
    let [worst, after_2, after_10] = predictor_against_reintegration::<9>(&delayed_config());
    eprintln!(
        "output predictor vs re-integration: worst {worst:?}, after 2 s {after_2:?}, \
         after 10 s {after_10:?}"
    );
    assert!(
        worst[0] < 4.7e-4 && worst[1] < 2.4e-3 && worst[2] < 1.6e-2,
        "{worst:?}"
    );
    assert!(
        after_2[0] < 1.6e-4 && after_2[1] < 1.7e-3 && after_2[2] < 1.2e-2,
        "{after_2:?}"
    );
    assert!(
        after_10[0] < 1.1e-5 && after_10[1] < 9e-5 && after_10[2] < 5e-4,
        "{after_10:?}"
    );
}

#[test]
fn output_predictor_is_exact_while_biases_hold() {
    // With the gyro bias held (no initial uncertainty, no random walk) and no attitude
    // coupling, nothing the horizon changes acts on samples already integrated, and the
    // anchored output equals re-integration to round-off over the whole 120 s flight.
    // Measured: 3.7e-15 rad, 7.2e-12 m, 1.1e-13 m/s; bounds 1e-13 rad, 1e-10 m, 1e-11 m/s.
    let mut cfg = delayed_config();
    cfg.attitude.initial_bias_sigma = 1e-9;
    cfg.attitude.gyro.rate_random_walk_density = 1e-12;
    cfg.position.attitude_coupling_time = 0.0;
    let [worst, _, _] = predictor_against_reintegration::<6>(&cfg);
    eprintln!("output predictor vs re-integration, biases held: {worst:?}");
    assert!(
        worst[0] < 1e-13 && worst[1] < 1e-10 && worst[2] < 1e-11,
        "{worst:?}"
    );
}
