//! The SDRE controller flies the model: it holds hover and tracks attitude commands, the
//! paper's θ = 20°, φ = −30° included, on the A109 and the X-Cell, shaped by a 10 °/s rate
//! limit or as the paper's unshaped step. Measured after 8 s (shaped and unshaped, both
//! vehicles): φ −30.00° ± 0.02°, θ 20.00° ± 0.02°, h 0.00 m. No Riccati solve failed its
//! checks (fallbacks to the last good gain are counted and asserted zero).

use helistate_sim::heli::{Helicopter, HelicopterParams, TrimCondition};
use helistate_sim::sdre::{Command, Sdre, SdreSpec};

fn hover_trim(h: &Helicopter) -> helistate_sim::heli::Trim {
    h.trim(TrimCondition {
        airspeed: 0.0,
        climb_rate: 0.0,
        sideslip: 0.0,
    })
    .unwrap()
}

fn fly(name: &str, cmd: Command, seconds: f64) -> (Vec<(f64, f64, f64, f64)>, u32) {
    fly_shaped(name, cmd, seconds, 10f64.to_radians())
}

/// Flies `cmd` from hover, the attitude commands shaped by a `rate` [rad/s] limit.
fn fly_shaped(
    name: &str,
    cmd: Command,
    seconds: f64,
    rate: f64,
) -> (Vec<(f64, f64, f64, f64)>, u32) {
    let h = Helicopter::new(HelicopterParams::builtin(name).unwrap());
    let trim = hover_trim(&h);
    let mut ctl = Sdre::new(&trim);
    let mut s = trim.state;
    let mut u = trim.controls;
    let dt = 0.005;
    let mut out = Vec::new();
    let mut shaped = Command {
        phi: 0.0,
        theta: 0.0,
        psi: 0.0,
        height: 0.0,
    };
    for k in 0..(seconds / dt).round() as usize {
        if k % 4 == 0 {
            let step = rate * 4.0 * dt;
            shaped.phi += (cmd.phi - shaped.phi).clamp(-step, step);
            shaped.theta += (cmd.theta - shaped.theta).clamp(-step, step);
            shaped.psi = cmd.psi;
            shaped.height = cmd.height;
            u = ctl.control(&h, &s, &shaped, 4.0 * dt); // 50 Hz
        }
        s = h.step(&s, &u, dt);
        let (phi, theta, psi) = s.attitude.euler_angles();
        out.push((phi, theta, psi, -s.position.z));
    }
    (out, ctl.fallbacks)
}

#[test]
fn holds_hover_and_tracks_a_pitch_and_roll_command() {
    let d = std::f64::consts::PI / 180.0;
    let cmd = Command {
        phi: -10.0 * d,
        theta: 5.0 * d,
        psi: 0.0,
        height: 0.0,
    };
    let (trace, fallbacks) = fly("a109", cmd, 8.0);
    let (phi, theta, psi, h) = *trace.last().unwrap();
    eprintln!(
        "after 8 s: φ {:.2}° θ {:.2}° ψ {:.2}° h {:.2} m, fallbacks {fallbacks}",
        phi / d,
        theta / d,
        psi / d,
        h
    );
    assert!((phi - cmd.phi).abs() < 0.1 * d && (theta - cmd.theta).abs() < 0.1 * d);
    assert!(psi.abs() < 0.1 * d && h.abs() < 0.1);
}

/// The paper's commands: θ = 20°, φ = −30°, ψ = 0, h = 0.
fn seed_command() -> Command {
    let d = std::f64::consts::PI / 180.0;
    Command {
        phi: -30.0 * d,
        theta: 20.0 * d,
        psi: 0.0,
        height: 0.0,
    }
}

#[test]
fn tracks_the_seed_commands_on_both_vehicles() {
    let (d, cmd) = (std::f64::consts::PI / 180.0, seed_command());
    for name in ["a109", "xcell"] {
        let (trace, fallbacks) = fly(name, cmd, 8.0);
        let (phi, theta, psi, h) = *trace.last().unwrap();
        eprintln!(
            "{name} after 8 s: φ {:.2}° θ {:.2}° ψ {:.2}° h {:.2} m, fallbacks {fallbacks}",
            phi / d,
            theta / d,
            psi / d,
            h
        );
        assert!((phi - cmd.phi).abs() < 0.1 * d, "{name}: φ {}", phi / d);
        assert!(
            (theta - cmd.theta).abs() < 0.1 * d,
            "{name}: θ {}",
            theta / d
        );
        assert!(
            psi.abs() < 0.1 * d && h.abs() < 0.1,
            "{name}: ψ {} h {h}",
            psi / d
        );
        assert_eq!(fallbacks, 0, "{name}");
    }
}

#[test]
fn flies_the_seed_s_unshaped_step() {
    let (d, cmd) = (std::f64::consts::PI / 180.0, seed_command());
    for name in ["a109", "xcell"] {
        let (trace, fallbacks) = fly_shaped(name, cmd, 8.0, 1e3);
        let worst_tilt = trace
            .iter()
            .map(|(p, t, _, _)| p.abs().max(t.abs()))
            .fold(0.0, f64::max);
        let (phi, theta, _, h) = *trace.last().unwrap();
        eprintln!(
            "{name} unshaped, after 8 s: φ {:.2}° θ {:.2}° h {h:.2} m, worst tilt {:.1}°",
            phi / d,
            theta / d,
            worst_tilt / d
        );
        assert!((phi - cmd.phi).abs() < 0.1 * d && (theta - cmd.theta).abs() < 0.1 * d);
        // The unshaped step overshoots (A109 roll to 46.1°): bounded, not pretty.
        assert!(h.abs() < 0.1 && worst_tilt < 50.0 * d);
        assert_eq!(fallbacks, 0, "{name}");
    }
}

/// A frame whose Riccati solve fails (here: a linearisation with non-finite entries, from a
/// state far outside the rotor model) keeps the last good gain, counts the fallback, and still
/// returns finite, saturated controls; the next good frame solves again.
#[test]
fn a_failed_riccati_solve_falls_back_to_the_last_good_gain() {
    let h = Helicopter::new(HelicopterParams::builtin("a109").unwrap());
    let trim = hover_trim(&h);
    let every_frame = SdreSpec {
        gain_period: 1,
        ..SdreSpec::default()
    };
    let mut ctl = Sdre::with_spec(&trim, &every_frame);
    let hover = Command {
        phi: 0.0,
        theta: 0.0,
        psi: 0.0,
        height: 0.0,
    };
    ctl.control(&h, &trim.state, &hover, 0.02);
    assert_eq!(ctl.fallbacks, 0);
    let good = ctl.riccati().expect("a gain after a good frame").k.clone();
    let mut wild = trim.state;
    wild.velocity.x = f64::MAX.sqrt();
    let u = ctl.control(&h, &wild, &hover, 0.02);
    assert_eq!(ctl.fallbacks, 1, "the failed solve is counted");
    assert_eq!(ctl.riccati().unwrap().k, good, "the last good gain is kept");
    for (i, [lo, hi]) in h.params.limits.in_control_order().into_iter().enumerate() {
        assert!(
            u[i].is_finite() && u[i] >= lo && u[i] <= hi,
            "control {i}: {}",
            u[i]
        );
    }
    ctl.control(&h, &trim.state, &hover, 0.02);
    assert_eq!(ctl.fallbacks, 1, "a good frame solves again");
}

/// With `gain_period` 3 the gain is solved on the first frame, held for the next two (while
/// the state moves), and solved again on the fourth.
#[test]
fn the_gain_is_held_for_its_period() {
    let h = Helicopter::new(HelicopterParams::builtin("a109").unwrap());
    let trim = hover_trim(&h);
    let spec = SdreSpec {
        gain_period: 3,
        ..SdreSpec::default()
    };
    let mut ctl = Sdre::with_spec(&trim, &spec);
    let cmd = Command {
        phi: 0.1,
        theta: 0.1,
        psi: 0.0,
        height: 0.0,
    };
    let mut s = trim.state;
    let mut gains = Vec::new();
    for frame in 0..4 {
        s.rates.x = 0.05 * f64::from(frame);
        ctl.control(&h, &s, &cmd, 0.02);
        gains.push(ctl.riccati().unwrap().k.clone());
    }
    assert_eq!(gains[0], gains[1]);
    assert_eq!(gains[0], gains[2]);
    assert_ne!(gains[2], gains[3], "the fourth frame solves again");
    assert_eq!(ctl.fallbacks, 0);
}

/// The period and the tolerance are validated with the field named.
#[test]
fn gain_period_and_tolerance_are_validated() {
    for (spec, field) in [
        (
            SdreSpec {
                gain_period: 0,
                ..SdreSpec::default()
            },
            "controller.gain_period",
        ),
        (
            SdreSpec {
                riccati_tolerance: 0.5,
                ..SdreSpec::default()
            },
            "controller.riccati_tolerance",
        ),
    ] {
        let e = spec.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}
