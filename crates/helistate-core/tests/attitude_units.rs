//! Small, exact checks of the attitude filter's pieces that the Monte Carlo tests see only
//! through averages: the initial covariance, the counters, the single-axis updates, the
//! symmetry check of a given P0, and the rate interpolation towards an announced gyro sample.
//! Written against `cargo mutants` survivors; each oracle is computed here independently.

use helistate_core::kalman::UpdateOutcome;
use helistate_core::rotation::{from_euler, to_euler};
use helistate_core::{AttitudeConfig, AttitudeFilter, ErrorKind};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// A configuration whose inclinometer, compass and bias σ all differ, so that a swapped or
/// mangled term shows.
fn distinct_sigmas() -> AttitudeConfig {
    AttitudeConfig {
        inclinometer_sigma: 0.02,
        compass_sigma: 0.05,
        initial_bias_sigma: 0.003,
        ..AttitudeConfig::paper()
    }
}

#[test]
fn initial_covariance_is_the_readings_noise_mapped_to_the_local_error() {
    let (roll, pitch, yaw) = (0.3, -0.4, 1.2);
    let c = distinct_sigmas();
    let mut f = AttitudeFilter::<f64>::new(c).unwrap();
    f.update_inclinometers(0.0, roll, pitch).unwrap();
    f.update_compass(0.0, yaw).unwrap();
    let p = f.covariance();
    // Independent oracle: the local error δθ maps to Euler-angle errors through the Euler-rate
    // matrix W (δe = W δθ), written out here from the 3-2-1 kinematics.
    let (sr, cr, tp, cp) = (roll.sin(), roll.cos(), pitch.tan(), pitch.cos());
    let w = Matrix3::new(1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr / cp, cr / cp);
    let wi = w.try_inverse().unwrap();
    let r = Matrix3::from_diagonal(&Vector3::new(
        c.inclinometer_sigma.powi(2),
        c.inclinometer_sigma.powi(2),
        c.compass_sigma.powi(2),
    ));
    let want = wi * r * wi.transpose();
    let got = p.fixed_view::<3, 3>(0, 0).into_owned();
    assert!((got - want).norm() < 1e-14 * want.norm(), "{got} vs {want}");
    let bias = p.fixed_view::<3, 3>(3, 3).into_owned();
    assert!((bias - Matrix3::identity() * 9e-6).norm() < 1e-20, "{bias}");
    assert_eq!(p.fixed_view::<3, 3>(0, 3).norm(), 0.0);
    // And the state is the readings' attitude.
    let e = to_euler(&f.quaternion().unwrap());
    for (a, b) in e.iter().zip([roll, pitch, yaw]) {
        assert!((a - b).abs() < 1e-14);
    }
}

#[test]
fn counters_count_every_outcome() {
    let c = AttitudeConfig::paper();
    let mut f = AttitudeFilter::<f64>::new(c).unwrap();
    // Before initialisation: the first readings are counted as skipped.
    f.update_inclinometers(0.0, 0.0, 0.0).unwrap();
    f.update_compass(0.0, 0.0).unwrap();
    for k in 1..=5 {
        let t = k as f64 * 0.1;
        f.propagate(t, &[0.0; 3]).unwrap();
        f.update_inclinometers(t, 0.0, 0.0).unwrap();
        f.update_compass(t, 0.0).unwrap();
    }
    // Two compass spikes far outside the gate, and one roll-only reading.
    f.update_compass(0.6, 1.0).unwrap();
    f.update_compass(0.7, -1.0).unwrap();
    f.update_roll(0.7, 0.0).unwrap();
    let (i, m) = (f.inclinometer_counters, f.compass_counters);
    assert_eq!((i.accepted, i.rejected, i.skipped), (6, 0, 1));
    assert_eq!((m.accepted, m.rejected, m.skipped), (5, 2, 1));
}

#[test]
fn roll_and_pitch_updates_correct_their_own_axis() {
    let c = AttitudeConfig::paper();
    let p0 = Matrix6::from_diagonal(&nalgebra::Vector6::new(1e-4, 1e-4, 1e-4, 1e-8, 1e-8, 1e-8));
    for (axis, update) in [(0usize, "roll"), (1, "pitch")] {
        let mut f =
            AttitudeFilter::<f64>::with_initial_state(c, 0.0, from_euler(0.0, 0.0, 0.0), p0)
                .unwrap();
        let z = 0.01; // 1σ of the prior away
        let report = if axis == 0 {
            f.update_roll(0.0, z).unwrap()
        } else {
            f.update_pitch(0.0, z).unwrap()
        };
        assert_eq!(report.outcome, UpdateOutcome::Accepted, "{update}");
        assert_eq!(report.dof, 1);
        // Scalar Kalman update with H = e_axis at zero attitude: gain P/(P + R).
        let gain = 1e-4 / (1e-4 + c.inclinometer_sigma.powi(2));
        assert!((report.innovation[0] - z).abs() < 1e-15);
        let nis = z * z / (1e-4 + c.inclinometer_sigma.powi(2));
        assert!(
            (report.nis - nis).abs() < 1e-12 * nis,
            "{update} NIS {}",
            report.nis
        );
        let e = to_euler(&f.quaternion().unwrap());
        assert!((e[axis] - gain * z).abs() < 1e-9, "{update}: {e:?}");
        assert!(
            e[1 - axis].abs() < 1e-12 && e[2].abs() < 1e-12,
            "{update}: {e:?}"
        );
        let pa = f.covariance()[(axis, axis)];
        assert!((pa - (1.0 - gain) * 1e-4).abs() < 1e-15, "{update}: P {pa}");
    }
    // Before initialisation a single-axis reading is counted and not used.
    let mut g = AttitudeFilter::<f64>::new(c).unwrap();
    let r = g.update_pitch(0.0, 0.1).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::NotInitialised);
    assert_eq!(g.inclinometer_counters.skipped, 1);
    assert!(!g.is_initialised());
}

#[test]
fn a_given_initial_covariance_must_be_symmetric_to_round_off() {
    let c = AttitudeConfig::paper();
    let q = from_euler(0.0, 0.0, 0.0);
    let mut p0 = Matrix6::identity() * 1e-4;
    p0[(0, 1)] = 1e-6;
    p0[(1, 0)] = 1e-6;
    assert!(AttitudeFilter::<f64>::with_initial_state(c, 0.0, q, p0).is_ok());
    // Round-off asymmetry (1e-20 against entries of 1e-4) is accepted and symmetrised...
    let mut nearly = p0;
    nearly[(0, 1)] += 1e-20;
    let f = AttitudeFilter::<f64>::with_initial_state(c, 0.0, q, nearly).unwrap();
    assert_eq!(*f.covariance(), f.covariance().transpose());
    // ...a real one (1e-10, a thousand times the 1e-9·‖P0‖ tolerance) is refused.
    let mut skew = p0;
    skew[(0, 1)] += 1e-10;
    let e = AttitudeFilter::<f64>::with_initial_state(c, 0.0, q, skew).unwrap_err();
    assert_eq!(e.field, "p0");
    assert_eq!(e.kind, ErrorKind::NotPositiveDefinite);
}

#[test]
fn an_announced_gyro_sample_is_interpolated_towards() {
    // Rate 0 at t = 0, 1 rad/s about x announced for t = 0.01; a compass reading at
    // t = 0.005 meets the state there. With the rate interpolated linearly the angle turned
    // is ∫₀^0.005 (t/0.01) dt = 1.25e-3 rad; holding the last rate would turn none.
    let c = AttitudeConfig::paper();
    let q0 = from_euler(0.0, 0.0, 0.0);
    let p0 = Matrix6::identity() * 1e-6;
    let mut f = AttitudeFilter::<f64>::with_initial_state(c, 0.0, q0, p0).unwrap();
    f.propagate(0.0, &[0.0; 3]).unwrap();
    f.set_next_gyro(0.01, &[1.0, 0.0, 0.0]);
    let mut held = f.clone();
    held.set_next_gyro(f64::NAN, &[0.0; 3]); // no usable announcement: hold
    f.update_compass(0.005, 0.0).unwrap();
    held.update_compass(0.005, 0.0).unwrap();
    let roll = to_euler(&f.quaternion().unwrap())[0];
    let roll_held = to_euler(&held.quaternion().unwrap())[0];
    assert!((roll - 1.25e-3).abs() < 1e-9, "interpolated roll {roll}");
    assert!(roll_held.abs() < 1e-12, "held roll {roll_held}");
    assert_eq!(f.time(), Some(0.005));
}

#[test]
fn outcome_codes_are_the_documented_ones() {
    // The batch outputs and the Python API read these integers.
    assert_eq!(UpdateOutcome::RejectedByGate.code(), 0);
    assert_eq!(UpdateOutcome::Accepted.code(), 1);
    assert_eq!(UpdateOutcome::Singular.code(), 2);
    assert_eq!(UpdateOutcome::NotInitialised.code(), 3);
}

/// A filter at zero attitude with `P_θ = s² I` and a reading whose innovation gives NIS `nis`
/// on the compass (1 dof) or on both inclinometers (2 dof, split equally).
fn gate_probe(dof: usize, nis: f64) -> UpdateOutcome {
    gate_probe_with(AttitudeConfig::paper(), dof, nis)
}

/// [`gate_probe`] with configuration `c` (its σ the paper's).
fn gate_probe_with(c: AttitudeConfig, dof: usize, nis: f64) -> UpdateOutcome {
    let s2 = 1e-4;
    let p0 = Matrix6::from_diagonal(&nalgebra::Vector6::new(s2, s2, s2, 1e-8, 1e-8, 1e-8));
    let mut f =
        AttitudeFilter::<f64>::with_initial_state(c, 0.0, from_euler(0.0, 0.0, 0.0), p0).unwrap();
    let var = s2 + c.compass_sigma.powi(2); // = s2 + inclinometer σ² too (both 0.01)
    if dof == 1 {
        f.update_compass(0.0, (nis * var).sqrt()).unwrap().outcome
    } else {
        let z = (0.5 * nis * var).sqrt();
        f.update_inclinometers(0.0, z, z).unwrap().outcome
    }
}

#[test]
fn each_measurement_is_gated_at_its_own_degrees_of_freedom() {
    // 99.99 % χ² quantiles: 15.137 (1 dof), 18.421 (2 dof), 21.108 (3 dof). A NIS between a
    // measurement's own quantile and the next one up must be rejected.
    assert_eq!(gate_probe(1, 15.0), UpdateOutcome::Accepted);
    assert_eq!(gate_probe(1, 16.5), UpdateOutcome::RejectedByGate);
    assert_eq!(gate_probe(2, 18.2), UpdateOutcome::Accepted);
    assert_eq!(gate_probe(2, 19.5), UpdateOutcome::RejectedByGate);
}

#[test]
fn a_sensor_with_its_own_gate_is_gated_there_and_the_other_at_the_probability() {
    use UpdateOutcome::{Accepted, RejectedByGate};
    let own = AttitudeConfig {
        inclinometer_gate: 30.0,
        ..AttitudeConfig::paper()
    };
    assert_eq!(gate_probe_with(own, 2, 29.0), Accepted);
    assert_eq!(gate_probe_with(own, 2, 31.0), RejectedByGate);
    assert_eq!(gate_probe_with(own, 1, 16.5), RejectedByGate);
    let open = AttitudeConfig {
        compass_gate: f64::INFINITY,
        inclinometer_gate: 5.0,
        ..AttitudeConfig::paper()
    };
    assert_eq!(gate_probe_with(open, 1, 1e6), Accepted);
    assert_eq!(gate_probe_with(open, 2, 5.5), RejectedByGate);
    for (nis, ok) in [
        (-1.0, false),
        (f64::NAN, false),
        (0.0, true),
        (f64::INFINITY, true),
    ] {
        let c = AttitudeConfig {
            compass_gate: nis,
            ..AttitudeConfig::paper()
        };
        assert_eq!(c.validate().is_ok(), ok, "{nis}");
        if let Err(e) = c.validate() {
            assert_eq!(e.field, "compass_gate");
        }
    }
}

#[test]
fn injection_resets_the_covariance_with_the_error_rotation() {
    // After an update the covariance is G P⁺ Gᵀ with G = I − ½[δθ×] (the reset of the
    // local error, Solà 2017 eq. 287). With an anisotropic P the sign of the ½[δθ×] term
    // shows at first order in δθ.
    let c = AttitudeConfig::paper();
    let p0 = Matrix6::from_diagonal(&nalgebra::Vector6::new(
        4e-4, 1e-4, 2.5e-5, 1e-8, 1e-8, 1e-8,
    ));
    let mut f =
        AttitudeFilter::<f64>::with_initial_state(c, 0.0, from_euler(0.0, 0.0, 0.0), p0).unwrap();
    let z = [0.02, -0.015];
    f.update_inclinometers(0.0, z[0], z[1]).unwrap();
    // Independent Kalman update at zero attitude: H = [I₂ 0], R = σ² I.
    let mut h = nalgebra::SMatrix::<f64, 2, 6>::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    let r = nalgebra::Matrix2::identity() * c.inclinometer_sigma.powi(2);
    let s = h * p0 * h.transpose() + r;
    let k = p0 * h.transpose() * s.try_inverse().unwrap();
    let dx = k * nalgebra::Vector2::new(z[0], z[1]);
    let ikh = Matrix6::identity() - k * h;
    let post = ikh * p0 * ikh.transpose() + k * r * k.transpose();
    let dtheta = Vector3::new(dx[0], dx[1], dx[2]);
    let skew = Matrix3::new(
        0.0, -dtheta.z, dtheta.y, dtheta.z, 0.0, -dtheta.x, -dtheta.y, dtheta.x, 0.0,
    );
    let mut g = Matrix6::identity();
    g.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() - 0.5 * skew));
    let want = g * post * g.transpose();
    let got = f.covariance();
    assert!((got - want).norm() < 1e-12 * want.norm(), "{got} vs {want}");
}

#[test]
fn paper_values_are_the_papers() {
    // The values the README and docs/EQUATIONS.md quote, in SI.
    let c = AttitudeConfig::paper();
    let deg = std::f64::consts::PI / 180.0;
    assert_eq!(c.gyro.rate_noise_density, 0.009 * deg);
    assert_eq!(c.gyro.rate_random_walk_density, 0.005012 * deg);
    assert_eq!((c.inclinometer_sigma, c.compass_sigma), (0.01, 0.01));
    assert_eq!(c.initial_bias_sigma, deg);
    assert_eq!(c.initial_bias, [0.0; 3]);
    assert_eq!(c.gate_probability, 0.9999);
    let p = helistate_core::PositionConfig::paper();
    assert_eq!(
        (p.accel_noise_density, p.gps_sigma, p.gps_vertical_sigma),
        (0.05, 0.07, 0.07)
    );
    assert_eq!(p.attitude_coupling_time, 10.0);
}

#[test]
fn gate_probability_must_lie_in_zero_to_one() {
    for (p, ok) in [
        (0.0, false),
        (-0.1, false),
        (1e-9, true),
        (1.0, true),
        (1.0 + 1e-12, false),
    ] {
        let c = AttitudeConfig {
            gate_probability: p,
            ..AttitudeConfig::paper()
        };
        match c.validate() {
            Ok(()) => assert!(ok, "{p} accepted"),
            Err(e) => {
                assert!(!ok, "{p} refused");
                assert_eq!(e.field, "gate_probability");
            }
        }
    }
}

#[test]
fn the_nominal_state_remembers_the_last_raw_gyro_sample() {
    let c = AttitudeConfig::paper();
    let mut f = AttitudeFilter::<f64>::with_initial_state(
        c,
        0.0,
        from_euler(0.0, 0.0, 0.0),
        Matrix6::identity() * 1e-6,
    )
    .unwrap();
    assert_eq!(f.nominal().unwrap().last_gyro(), None);
    f.propagate(0.01, &[0.1, -0.2, 0.3]).unwrap();
    let (t, w) = f.nominal().unwrap().last_gyro().unwrap();
    assert_eq!((t, w), (0.01, Vector3::new(0.1, -0.2, 0.3)));
}

#[test]
fn the_covariance_follows_the_interpolated_rate_to_an_aiding_sample() {
    // As above, the state meets a reading at 0.005 s on the way to an announced 1 rad/s
    // sample at 0.01 s; the covariance is propagated with the mean of the rates at the two
    // ends, 0 and 0.5 rad/s. The reading itself is a gated outlier, so P stays as propagated.
    let c = AttitudeConfig::paper();
    let p0 = Matrix6::from_diagonal(&nalgebra::Vector6::new(4e-6, 1e-6, 2e-6, 1e-8, 2e-8, 3e-8));
    let mut f =
        AttitudeFilter::<f64>::with_initial_state(c, 0.0, from_euler(0.0, 0.0, 0.0), p0).unwrap();
    f.propagate(0.0, &[0.0; 3]).unwrap();
    f.set_next_gyro(0.01, &[1.0, 0.0, 0.0]);
    let r = f.update_compass(0.005, 1.0).unwrap();
    assert_eq!(r.outcome, UpdateOutcome::RejectedByGate);
    let (phi, qd) =
        helistate_core::gyro::error_transition(&c.gyro, &Vector3::new(0.25, 0.0, 0.0), 0.005);
    let want = phi * p0 * phi.transpose() + qd;
    let got = f.covariance();
    assert!((got - want).norm() < 1e-12 * want.norm(), "{got} vs {want}");
}

#[test]
fn only_a_newer_announced_sample_ahead_of_the_reading_is_interpolated_towards() {
    // From t0 = 1 s (not 0, so that t − t0 and t1 − t0 differ from t and t1): an announced
    // sample is used only if it is newer than the last one and not before the reading;
    // otherwise the rate is held (here zero, so nothing turns).
    let c = AttitudeConfig::paper();
    let q0 = from_euler(0.0, 0.0, 0.0);
    let start = |announce_t: f64| {
        let mut f =
            AttitudeFilter::<f64>::with_initial_state(c, 1.0, q0, Matrix6::identity() * 1e-6)
                .unwrap();
        f.propagate(1.0, &[0.0; 3]).unwrap();
        f.set_next_gyro(announce_t, &[1.0, 0.0, 0.0]);
        f.update_compass(1.005, 0.0).unwrap();
        to_euler(&f.quaternion().unwrap())[0]
    };
    // Interpolated: ∫₁^1.005 (t − 1)/0.01 dt = 1.25e-3 rad.
    assert!((start(1.01) - 1.25e-3).abs() < 1e-9, "{}", start(1.01));
    // Announced before the reading, or at the last sample's own time: held.
    assert!(start(1.004).abs() < 1e-12, "{}", start(1.004));
    assert!(start(1.0).abs() < 1e-12, "{}", start(1.0));
}

#[test]
fn gyro_vibration_jitter_enters_the_output_covariance_and_the_inclinometer_innovation() {
    // 0.3 rad/s of 26.6 Hz on the body-x gyro, 3 s at 100 Hz, level: with
    // adaptive_gyro_noise the attitude jitter is the line's trapezoidal (0.3·0.76/ω)²/2 ≈
    // 1.5e-6 rad² on x alone, the output covariance is P plus it, and a roll reading's NIS is
    // that of S = W P Wᵀ + σ² + (W J Wᵀ)₀₀; without the option nothing changes.
    let run = |adaptive: bool| {
        let cfg = AttitudeConfig {
            adaptive_gyro_noise: adaptive,
            vibration_cutoff: 2.0,
            ..AttitudeConfig::paper()
        };
        let q0 = from_euler(0.0, 0.0, 0.0);
        let mut f =
            AttitudeFilter::<f64>::with_initial_state(cfg, 0.0, q0, Matrix6::identity() * 1e-4)
                .unwrap();
        for k in 1..=300 {
            let t = f64::from(k) / 100.0;
            let x = 0.3 * (2.0 * core::f64::consts::PI * 26.6 * t).sin();
            f.propagate(t, &[x, 0.0, 0.0]).unwrap();
        }
        f
    };
    let (plain, adaptive) = (run(false), run(true));
    let j = adaptive.vibration_jitter();
    let w = 2.0 * core::f64::consts::PI * 26.6;
    let gain = 0.005 / (w * 0.005).tan();
    let want =
        (0.3 * gain).powi(2) / 2.0 * (w * w / (w * w + (4.0 * core::f64::consts::PI).powi(2)));
    assert!(
        (j[(0, 0)] / want - 1.0).abs() < 0.03,
        "{} vs {want}",
        j[(0, 0)]
    );
    assert!(j[(1, 1)] == 0.0 && j[(2, 2)] == 0.0, "{j}");
    assert_eq!(plain.vibration_jitter(), Matrix3::zeros());
    assert_eq!(plain.output_covariance(), *plain.covariance());
    let d = adaptive.output_covariance() - adaptive.covariance();
    assert!((d.fixed_view::<3, 3>(0, 0) - j).abs().max() < 1e-18);
    assert_eq!(d.fixed_view::<3, 3>(3, 3).into_owned(), Matrix3::zeros());
    // Roll reading at 3.01 s: level, so W = I and S = P₀₀ + σ² + J₀₀.
    let mut f = adaptive.clone();
    f.advance_to(3.01);
    let roll = 0.004;
    let y = roll - to_euler(&f.quaternion().unwrap())[0];
    let s = f.covariance()[(0, 0)] + 0.01f64.powi(2) + f.vibration_jitter()[(0, 0)];
    let report = f.update_roll(3.01, roll).unwrap();
    assert!(
        (report.nis / (y * y / s) - 1.0).abs() < 1e-6,
        "{} vs {}",
        report.nis,
        y * y / s
    );
}

#[test]
fn a_reset_by_rejection_reports_reset_and_clears_the_streak() {
    // Compass readings 90° off the estimate are rejected; once they have been for the 5 s
    // timeout, the reading that resets yaw is reported as Reset (not RejectedByGate), the
    // streak ends and the estimate takes the reading's yaw.
    let cfg = AttitudeConfig::paper();
    let q0 = from_euler(0.0, 0.0, 0.0);
    let mut f = AttitudeFilter::<f64>::with_initial_state(cfg, 0.0, q0, Matrix6::identity() * 1e-6)
        .unwrap();
    let yaw = core::f64::consts::FRAC_PI_2;
    let mut outcomes = Vec::new();
    for k in 1..=60 {
        let t = 0.1 * f64::from(k);
        f.propagate(t, &[0.0; 3]).unwrap();
        outcomes.push(f.update_compass(t, yaw).unwrap().outcome);
        if outcomes.last() == Some(&UpdateOutcome::Reset) {
            break;
        }
    }
    assert_eq!(outcomes.first(), Some(&UpdateOutcome::RejectedByGate));
    assert_eq!(outcomes.last(), Some(&UpdateOutcome::Reset), "{outcomes:?}");
    // Rejected from 0.1 s, reset at the first reading at least 5 s later.
    assert_eq!(outcomes.len(), 51);
    assert_eq!(f.rejected_since(), [None, None]);
    assert!((to_euler(&f.quaternion().unwrap())[2] - yaw).abs() < 1e-12);
    assert_eq!(f.last_report().outcome, UpdateOutcome::Reset);
}
