//! The sensor suite's vibration (issue 12): the simulated IMU's spectrum holds the configured
//! lines at their frequencies, aliased where the IMU samples too slowly for them, at the
//! configured amplitudes times the anti-alias filter's gain; clipping is flagged exactly
//! where a reading exceeds the range.

use helistate_sim::closed_loop::SensorSuite;
use helistate_sim::closed_loop::suite::SensorState;
use helistate_sim::vibration::{Rotors, VibrationSpec, alias, anti_alias_response};
use nalgebra::Vector3;
use std::f64::consts::PI;

const G: f64 = 9.806_65;
const FS: f64 = 100.0;

/// The X-Cell's rotors: main 167 rad/s (26.6 Hz), 2 blades; tail 778.2 rad/s (123.9 Hz).
fn xcell() -> Rotors {
    Rotors {
        main_hz: 167.0 / (2.0 * PI),
        main_blades: 2,
        tail_hz: 778.2 / (2.0 * PI),
    }
}

/// A noise-free suite with `vibration`, and `seconds` of IMU samples at rest.
fn samples(vibration: VibrationSpec, accel_range: f64, seconds: f64) -> Vec<(Vector3<f64>, u8)> {
    let mut suite = SensorSuite::paper().noise_free();
    suite.imu.vibration = vibration;
    suite.imu.accel_range = accel_range;
    let mut s = SensorState::new(&suite, 7, xcell(), 1000.0);
    let n = (seconds * FS) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 / FS;
            let (_, f, clipped) = s.imu(&suite, t, &Vector3::zeros(), &Vector3::new(0.0, 0.0, -G));
            (f, clipped)
        })
        .collect()
}

/// Least-squares amplitude of a sinusoid of frequency `f` in `x` sampled at `FS` (exact for a
/// whole number of periods of every line present).
fn amplitude(x: &[f64], f: f64) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let a = 2.0 * PI * f * k as f64 / FS;
        c += v * a.cos();
        s += v * a.sin();
    }
    2.0 * c.hypot(s) / x.len() as f64
}

/// Frequency of the largest periodogram value on a 0.005 Hz grid over (0.5 Hz, FS/2).
fn peak(x: &[f64]) -> f64 {
    let mut best = (0.0, 0.0);
    let mut f = 0.5;
    while f < FS / 2.0 {
        let a = amplitude(x, f);
        if a > best.1 {
            best = (f, a);
        }
        f += 0.005;
    }
    best.0
}

fn spec() -> VibrationSpec {
    VibrationSpec {
        accel_main_1p: [0.5, 0.0, 0.0],
        accel_main_np: [0.0, 1.0, 0.0],
        accel_tail_1p: [0.0, 0.0, 2.0],
        ..VibrationSpec::default()
    }
}

#[test]
fn the_lines_appear_at_their_aliases_with_their_amplitudes() {
    // At 100 Hz: main 1/rev 26.58 Hz is below Nyquist; 2/rev 53.16 Hz appears at 46.84 Hz and
    // the tail's 123.86 Hz at 23.86 Hz, where it looks like a slow motion. 60 s of samples.
    let x = samples(spec(), 0.0, 60.0);
    let axis = |k: usize| x.iter().map(|(f, _)| f[k]).collect::<Vec<_>>();
    let [main, main_2p, tail] = xcell().lines();
    let z: Vec<f64> = axis(2).iter().map(|v| v + G).collect();
    for (signal, f, a) in [
        (axis(0), main, 0.5),
        (axis(1), main_2p, 1.0),
        (z, tail, 2.0),
    ] {
        let fa = alias(f, FS);
        let found = peak(&signal);
        let got = amplitude(&signal, fa);
        let rel = (got - a).abs() / a;
        eprintln!(
            "line {f:.2} Hz: alias {fa:.3} Hz, peak at {found:.3} Hz, amplitude {got:.4} ({rel:.1e})"
        );
        assert!(
            (found - fa).abs() < 0.01,
            "{f} Hz: peak {found}, alias {fa}"
        );
        // Not a whole number of periods in 60 s: leakage of the other lines. Measured
        // relative errors 1.6e-4 to 1.8e-4; bound 2× the largest.
        assert!(rel < 4e-4, "{f} Hz: amplitude {got}, want {a}");
    }
    assert!((alias(main_2p, FS) - 46.84).abs() < 0.01);
    assert!((alias(xcell().tail_hz, FS) - 23.86).abs() < 0.01);
}

#[test]
fn the_anti_alias_filter_scales_each_line_by_its_gain() {
    // A 20 Hz second-order Butterworth: 26.6 Hz passes at gain 0.49, 53.2 Hz at 0.14, 123.9 Hz
    // at 0.026 (what is left of it still lands at 23.9 Hz).
    let with = samples(
        VibrationSpec {
            anti_alias_cutoff: 20.0,
            ..spec()
        },
        0.0,
        60.0,
    );
    let [main, main_2p, tail] = xcell().lines();
    for (k, f, a) in [(0, main, 0.5), (1, main_2p, 1.0), (2, tail, 2.0)] {
        let signal: Vec<f64> = with
            .iter()
            .map(|(v, _)| v[k] + if k == 2 { G } else { 0.0 })
            .collect();
        let (gain, _) = anti_alias_response(f, 20.0);
        let got = amplitude(&signal, alias(f, FS));
        let rel = (got - a * gain).abs() / (a * gain);
        eprintln!("{f:.2} Hz through 20 Hz: gain {gain:.4}, amplitude {got:.5} ({rel:.1e})");
        // Measured 1.0e-4 to 1.6e-4 (leakage, as above).
        assert!(rel < 4e-4, "{f}: {got} vs {}", a * gain);
    }
    let (g1, _) = anti_alias_response(20.0, 20.0);
    assert!((g1 - 1.0 / 2f64.sqrt()).abs() < 1e-12); // −3 dB at the cut-off
}

#[test]
fn clip_flags_are_set_exactly_where_the_reading_exceeds_the_range() {
    // ±8 g with 80 m/s² of 1/rev on z over gravity: the downward peaks reach 89.8 m/s².
    let strong = VibrationSpec {
        accel_main_1p: [0.0, 0.0, 80.0],
        ..VibrationSpec::default()
    };
    let range = 8.0 * G;
    let free = samples(strong.clone(), 0.0, 5.0);
    let clipped = samples(strong, range, 5.0);
    let mut count = 0;
    for ((f, none), (c, flags)) in free.iter().zip(&clipped) {
        assert_eq!(*none, 0);
        let over = f[2].abs() > range;
        assert_eq!(flags & 0b100 != 0, over, "{f:?} {flags:b}");
        assert_eq!(flags & 0b011_011, 0);
        assert_eq!(c[2], f[2].clamp(-range, range));
        count += usize::from(over);
    }
    eprintln!("{count} of {} samples clipped", free.len());
    assert!(count > 20 && count < free.len() / 2);
}
