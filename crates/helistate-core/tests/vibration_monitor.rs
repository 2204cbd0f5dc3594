//! The vibration monitor measures the jitter that the nominal (trapezoidal) integration gives a
//! rotor line, aliased lines included, and nothing for the white noise the filter already
//! models (issue 12; crates/helistate-core/src/vibration.rs). Oracles are closed forms
//! computed here.

use helistate_core::vibration::VibrationMonitor;
use nalgebra::Vector3;
use std::f64::consts::PI;

const G: f64 = 9.80665;
const CUTOFF: f64 = 2.0;

/// A monitor after `seconds` of a line of amplitude `a` at `f` Hz (phase `phase`) on body z,
/// over gravity, sampled at `rate`.
fn run(a: f64, f: f64, phase: f64, rate: f64, seconds: f64) -> VibrationMonitor {
    let mut m = VibrationMonitor::new(CUTOFF, 0.0);
    let n = (seconds * rate) as usize;
    for k in 0..n {
        let t = k as f64 / rate;
        let z = -G + a * (2.0 * PI * f * t + phase).sin();
        m.update(&Vector3::new(0.0, 0.0, z), 1.0 / rate);
    }
    m
}

/// Velocity jitter variance of a line `a` at `f` sampled at `rate`: the trapezoid's gain
/// `(Δt/2) cot(ωΔt/2)` at the line's alias (a sampled line *is* its alias), times the
/// monitor's high-pass-and-leak `ω²/(ω² + a²)` at the cut-off.
fn expected_velocity(a: f64, f: f64, rate: f64) -> f64 {
    let alias = (f - (f / rate).round() * rate).abs();
    let w = 2.0 * PI * alias;
    let trapezoid = (0.5 / rate) / (w / (2.0 * rate)).tan();
    let c = 2.0 * PI * CUTOFF;
    let shaping = w * w / (w * w + c * c);
    (a * trapezoid * shaping).powi(2) / 2.0
}

#[test]
fn a_line_gives_the_jitter_of_the_trapezoidal_integration() {
    // X-Cell 1/rev (26.6 Hz) at 100 Hz; its 2/rev (53.2 Hz, above Nyquist: aliased to
    // 46.8 Hz, where the trapezoid's gain is 0.1/ω); an A109's 1/rev at 200 Hz; a 123.9 Hz
    // tail 1/rev aliased to 23.9 Hz.
    for (f, rate) in [(26.6, 100.0), (53.2, 100.0), (6.4, 200.0), (123.9, 100.0)] {
        let (v, _) = run(30.0, f, 0.3, rate, 10.0).jitter();
        let want = expected_velocity(30.0, f, rate);
        // Measured within 0.7 % (the sections' discretisation).
        assert!(
            (v[(2, 2)] / want - 1.0).abs() < 0.015,
            "{f} Hz at {rate}: {} vs {want}",
            v[(2, 2)]
        );
        // One axis shaken: nothing on the others.
        assert!(
            v[(0, 0)] == 0.0 && v[(1, 1)] == 0.0 && v[(0, 2)] == 0.0,
            "{v}"
        );
    }
}

#[test]
fn position_jitter_is_the_line_over_omega_squared() {
    // 6.4 Hz (an A109's 1/rev) of 30 m/s² at 200 Hz: amplitude ≈ a/ω² (the trapezoids' and
    // the sections' gains are within 3 % of 1 here: (ω²/(ω² + c²))·ω/√(ω² + c²)).
    let (_, r) = run(30.0, 6.4, 0.0, 200.0, 10.0).jitter();
    let (w, c) = (2.0 * PI * 6.4, 2.0 * PI * CUTOFF);
    let shaping = (w * w / (w * w + c * c)) * (w / (w * w + c * c).sqrt());
    let want = (30.0 / (w * w) * shaping).powi(2) / 2.0;
    // Measured 2.7 % over (the continuous-time shaping is approximate at 6.4 Hz).
    assert!(
        (r[(2, 2)] / want - 1.0).abs() < 0.05,
        "{} vs {want}",
        r[(2, 2)]
    );
}

#[test]
fn a_first_sample_on_a_peak_leaves_no_transient() {
    // Started on the crest, 0.6 s later the average is the steady value (without the warm-up
    // the low-pass's start left a 1 m/s transient, 20× the jitter, in the average).
    let want = expected_velocity(30.0, 26.6, 100.0);
    for phase in [0.0, PI / 2.0, PI] {
        let (v, _) = run(30.0, 26.6, phase, 100.0, 0.6).jitter();
        // Measured within 1.2 % at all three phases.
        assert!(
            (v[(2, 2)] / want - 1.0).abs() < 0.025,
            "phase {phase}: {} vs {want}",
            v[(2, 2)]
        );
    }
    // And nothing is reported before the sections have settled (5 τ = 0.4 s).
    let (v, _) = run(30.0, 26.6, PI / 2.0, 100.0, 0.3).jitter();
    assert_eq!(v.trace(), 0.0);
}

#[test]
fn the_modelled_white_noise_is_not_counted_twice() {
    // White noise of the density the filter models measures σ²τ/4 per axis (here 0.86 of
    // it: the last 2 s average of 30 s), which is taken off, so nothing is reported; a
    // monitor told the density is zero reports it all.
    let sigma = 0.5; // m/s²/√Hz
    let rate: f64 = 200.0;
    let tau = 1.0 / (2.0 * PI * CUTOFF);
    let white = sigma * sigma * tau / 4.0;
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut gauss = || {
        // Box–Muller on xorshift: independent of any RNG crate.
        let mut u = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (u1, u2) = (u().max(1e-300), u());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    };
    let (mut told, mut untold) = (
        VibrationMonitor::new(CUTOFF, sigma),
        VibrationMonitor::new(CUTOFF, 0.0),
    );
    let per_sample = sigma * rate.sqrt();
    for _ in 0..(30.0 * rate) as usize {
        let f = Vector3::new(gauss(), gauss(), gauss() - G / per_sample) * per_sample;
        told.update(&f, 1.0 / rate);
        untold.update(&f, 1.0 / rate);
    }
    let all = untold.jitter().0.trace() / 3.0;
    assert!((all / white - 1.0).abs() < 0.28, "{all} vs {white}");
    assert_eq!(told.jitter().0.trace(), 0.0);
}

#[test]
fn the_ned_jitter_is_the_body_jitter_rotated() {
    let m = run(30.0, 26.6, 0.0, 100.0, 5.0);
    // Body z pitched 90° nose-up points along NED north (R maps body to NED).
    let r = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
    let (body, _) = m.jitter();
    let (ned, _) = m.jitter_ned(&r);
    assert!((ned[(0, 0)] - body[(2, 2)]).abs() < 1e-15 && ned[(2, 2)].abs() < 1e-15);
}

#[test]
fn the_white_noise_share_comes_off_the_trace_and_keeps_the_shape() {
    // A pure line measured by a monitor told of a white density σ: what it reports is the
    // line's covariance scaled so that its trace loses exactly 3 σ²τ/4, the white noise's
    // share (scaling, unlike subtracting σ²τ/4 · I, keeps it positive semi-definite: the
    // unshaken axes stay zero).
    let sigma = 0.2; // 3σ²τ/4 = 0.0024 of the line's 0.0090 (m/s)²
    let feed = |density: f64| {
        let mut m = VibrationMonitor::new(CUTOFF, density);
        for k in 0..1000 {
            let t = f64::from(k) / 100.0;
            let z = -G + 30.0 * (2.0 * PI * 26.6 * t + 0.3).sin();
            m.update(&Vector3::new(0.0, 0.0, z), 0.01);
        }
        m.jitter().0
    };
    let (all, told) = (feed(0.0), feed(sigma));
    let tau = 1.0 / (2.0 * PI * CUTOFF);
    let white = sigma * sigma * tau / 4.0;
    assert!(
        (told.trace() - (all.trace() - 3.0 * white)).abs() < 1e-12,
        "{told} {all}"
    );
    assert!(told[(0, 0)] == 0.0 && told[(1, 1)] == 0.0);
}

#[test]
fn the_one_integration_monitor_measures_the_same_first_jitter_and_no_second() {
    let feed = |mut m: VibrationMonitor| {
        for k in 0..500 {
            let t = f64::from(k) / 100.0;
            let z = -G + 30.0 * (2.0 * PI * 26.6 * t).sin();
            m.update(&Vector3::new(0.0, 0.0, z), 0.01);
        }
        m.jitter()
    };
    let (both, once) = (
        feed(VibrationMonitor::new(CUTOFF, 0.0)),
        feed(VibrationMonitor::once(CUTOFF, 0.0)),
    );
    assert_eq!(both.0, once.0);
    assert!(both.1.trace() > 0.0);
    assert_eq!(once.1.trace(), 0.0);
}
