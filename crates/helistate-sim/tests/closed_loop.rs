//! The closed-loop runner and its sensor suite: bit-for-bit reproducibility, noise statistics
//! of every sensor against its spec, faults, validation and divergence errors.

use helistate_sim::closed_loop::{Faults, Feedback, Scenario, SimOutput, simulate};
use nalgebra::{Quaternion, UnitQuaternion};

fn short(vehicle: &str, seconds: f64) -> Scenario {
    let mut s = Scenario::paper(vehicle).unwrap();
    s.duration = seconds;
    s
}

fn euler(q: &[f64; 4]) -> (f64, f64, f64) {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])).euler_angles()
}

fn std_of(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Index of the record row at time `t` (sensor times are multiples of the IMU period).
fn row(out: &SimOutput, t: f64) -> usize {
    out.record
        .t
        .iter()
        .position(|&r| (r - t).abs() < 1e-9)
        .unwrap()
}

#[test]
fn same_seed_same_bits_different_seed_differs() {
    let sc = short("xcell", 3.0);
    let a = simulate(&sc, Feedback::Filter, 42).unwrap();
    let b = simulate(&sc, Feedback::Filter, 42).unwrap();
    let c = simulate(&sc, Feedback::Filter, 43).unwrap();
    assert_eq!(a.record.quaternion, b.record.quaternion);
    // Bit for bit, NaN rows (before the position filter starts) included.
    let bits = |o: &SimOutput| -> Vec<u64> {
        o.record
            .filter
            .position
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert!(
        a.record
            .filter
            .position
            .iter()
            .flatten()
            .any(|x| x.is_finite())
    );
    assert_eq!(a.sensors.gps, b.sensors.gps);
    assert_ne!(a.sensors.gps, c.sensors.gps);
    assert_ne!(a.record.quaternion, c.record.quaternion);
}

#[test]
fn every_sensor_has_its_specified_noise() {
    // 20 s of the X-Cell holding its trim (no command), truth feedback so the flight is the
    // same for every seed. Sample σ / spec, measured (seed 5): gyro 0.986, accel 0.988
    // (6000 samples each), inclinometer 0.959 (402), compass 1.043 (201), GPS horizontal
    // 1.032 (202), vertical 1.030 (101). Bounds: about 2× the measured departure, and never
    // tighter than the 95 % interval of a sample σ (±1.96/√(2n): ±1.8 % at 6000, ±6.9 % at
    // 402, ±9.8 % at 201, ±13.8 % at 101) would make sense for a new seed.
    let mut sc = short("xcell", 20.0);
    sc.command.start = sc.duration;
    let spec = sc.sensors.clone();
    let out = simulate(&sc, Feedback::Truth, 5).unwrap();
    let (r, s) = (&out.record, &out.sensors);
    let dt = 1.0 / spec.imu.rate;
    // Gyro: ω_m − ω − b is white with σ_r/√Δt (the first sample has no interval).
    let mut gyro = Vec::new();
    for (k, w) in s.gyro.iter().enumerate().skip(1) {
        gyro.extend((0..3).map(|i| w[i] - r.rates[k][i] - r.gyro_bias[k][i]));
    }
    let want = spec.imu.gyro_rate_noise_density / dt.sqrt();
    assert!(
        (std_of(&gyro) / want - 1.0).abs() < 0.03,
        "gyro σ {}",
        std_of(&gyro)
    );
    // Accelerometers: with truth feedback the flight does not depend on sensor noise, and each
    // sensor draws from its own stream, so the same run without accelerometer noise gives
    // the true specific force plus bias; the difference is the white noise, σ_a/√Δt.
    let mut quiet = sc.clone();
    quiet.sensors.imu.accel_noise_density = 0.0;
    let clean = simulate(&quiet, Feedback::Truth, 5).unwrap();
    assert_eq!(clean.record.quaternion, r.quaternion);
    let accel: Vec<f64> = s
        .accel
        .iter()
        .zip(&clean.sensors.accel)
        .flat_map(|(a, b)| (0..3).map(move |i| a[i] - b[i]))
        .collect();
    let want_a = spec.imu.accel_noise_density / dt.sqrt();
    eprintln!(
        "sample σ / spec: gyro {:.4}, accel {:.4}",
        std_of(&gyro) / want,
        std_of(&accel) / want_a
    );
    assert!(
        (std_of(&accel) / want_a - 1.0).abs() < 0.03,
        "accel σ {}",
        std_of(&accel)
    );
    // The bias walked by σ_w √T from its initial value.
    let drift = r.gyro_bias.last().unwrap()[0] - spec.imu.gyro_bias[0];
    assert!(drift.abs() < 4.0 * spec.imu.gyro_rate_random_walk_density * sc.duration.sqrt());
    assert!(drift != 0.0);
    // Inclinometers and compass: σ on each angle.
    let mut incl = Vec::new();
    for (t, m) in s.inclinometer_t.iter().zip(&s.inclinometer) {
        let (phi, theta, _) = euler(&r.quaternion[row(&out, *t)]);
        incl.push(m[0] - phi);
        incl.push(m[1] - theta);
    }
    eprintln!(
        "sample σ / spec: inclinometer {:.4}",
        std_of(&incl) / spec.inclinometer.sigma
    );
    assert!((std_of(&incl) / spec.inclinometer.sigma - 1.0).abs() < 0.06);
    let compass: Vec<f64> = s
        .compass_t
        .iter()
        .zip(&s.compass)
        .map(|(t, m)| m - euler(&r.quaternion[row(&out, *t)]).2)
        .collect();
    eprintln!(
        "sample σ / spec: compass {:.4}",
        std_of(&compass) / spec.compass.sigma
    );
    assert!((std_of(&compass) / spec.compass.sigma - 1.0).abs() < 0.09);
    // GPS: horizontal and vertical σ.
    let (mut h, mut v) = (Vec::new(), Vec::new());
    for (t, m) in s.gps_t.iter().zip(&s.gps) {
        let p = r.position[row(&out, *t)];
        h.push(m[0] - p[0]);
        h.push(m[1] - p[1]);
        v.push(m[2] - p[2]);
    }
    eprintln!(
        "sample σ / spec: GPS horizontal {:.4}, vertical {:.4}",
        std_of(&h) / spec.gps.sigma,
        std_of(&v) / spec.gps.vertical_sigma
    );
    assert!((std_of(&h) / spec.gps.sigma - 1.0).abs() < 0.065);
    assert!((std_of(&v) / spec.gps.vertical_sigma - 1.0).abs() < 0.06);
    // Counts follow the rates.
    assert_eq!(s.gps_t.len(), 101);
    assert_eq!(s.compass_t.len(), 201);
    assert_eq!(s.imu_t.len(), 2001);
}

#[test]
fn noise_free_sensors_read_the_truth() {
    let mut sc = short("a109", 2.0);
    sc.sensors = sc.sensors.noise_free();
    let out = simulate(&sc, Feedback::Filter, 1).unwrap();
    for (k, w) in out.sensors.gyro.iter().enumerate() {
        assert_eq!(*w, out.record.rates[k]);
    }
    for (t, m) in out.sensors.gps_t.iter().zip(&out.sensors.gps) {
        assert_eq!(*m, out.record.position[row(&out, *t)]);
    }
}

#[test]
fn dropouts_remove_samples_and_outliers_have_their_size_and_rate() {
    let mut sc = short("xcell", 20.0);
    sc.command.start = sc.duration;
    sc.sensors.gps.faults = Faults {
        dropouts: vec![[2.0, 4.0], [10.0, 10.5]],
        ..Faults::default()
    };
    sc.sensors.compass.faults = Faults {
        dropouts: vec![],
        outlier_probability: 0.1,
        outlier_sigmas: 40.0,
    };
    let out = simulate(&sc, Feedback::Truth, 9).unwrap();
    let s = &out.sensors;
    assert!(
        s.gps_t
            .iter()
            .all(|t| !((2.0..4.0).contains(t) || (10.0..10.5).contains(t)))
    );
    assert_eq!(s.gps_t.len(), 101 - 10 - 3);
    let sigma = sc.sensors.compass.sigma;
    let big: Vec<f64> = s
        .compass_t
        .iter()
        .zip(&s.compass)
        .map(|(t, m)| m - euler(&out.record.quaternion[row(&out, *t)]).2)
        .filter(|e| e.abs() > 10.0 * sigma)
        .collect();
    // 201 samples at p = 0.1: 20 expected, binomial σ ≈ 4.3.
    assert!((8..=33).contains(&big.len()), "{} outliers", big.len());
    assert!(
        big.iter()
            .all(|e| (e.abs() - 40.0 * sigma).abs() < 6.0 * sigma)
    );
}

#[test]
fn bad_scenarios_name_the_field() {
    let check = |f: &dyn Fn(&mut Scenario), field: &str| {
        let mut sc = short("a109", 2.0);
        f(&mut sc);
        let e = sc.validate().unwrap_err();
        assert!(e.field.starts_with(field), "{e} (wanted {field})");
        let run = simulate(&sc, Feedback::Truth, 0).unwrap_err();
        assert!(run.message.contains(field), "{run}");
    };
    check(&|s| s.sensors.gps.rate = 3.0, "sensors.gps.rate");
    check(&|s| s.sensors.compass.rate = 400.0, "sensors.compass.rate");
    check(&|s| s.sensors.imu.rate = 0.0, "sensors.imu.rate");
    check(&|s| s.control_rate = 33.0, "control_rate");
    check(
        &|s| s.sensors.inclinometer.sigma = -0.01,
        "sensors.inclinometer.sigma",
    );
    check(
        &|s| s.sensors.imu.accel_noise_density = f64::NAN,
        "sensors.imu.accel_noise_density",
    );
    check(&|s| s.command.theta = 0.8, "command.theta_deg");
    check(&|s| s.command.rate_limit = 0.0, "command.rate_limit_deg_s");
    check(
        &|s| s.sensors.gps.faults.dropouts = vec![[3.0, 1.0]],
        "sensors.gps.faults.dropouts[0]",
    );
    check(&|s| s.vehicle.body.mass = -1.0, "vehicle.body.mass");
    check(&|s| s.estimator.position.gps_sigma = 0.0, "estimator");
}

#[test]
fn divergence_stops_the_run_and_names_the_time() {
    // Dead reckoning with a 20 °/s gyro bias: the controller flies a drifting attitude.
    let mut sc = short("a109", 15.0);
    sc.sensors.imu.gyro_bias = [0.35, -0.35, 0.35];
    let e = simulate(&sc, Feedback::DeadReckoning, 0).unwrap_err();
    assert!(e.time > 0.0 && e.time < 15.0, "{e}");
    assert!(e.to_string().starts_with("at t = "), "{e}");
}

#[test]
fn secant_factorisation_flies_the_paper_scenario_too() {
    // Both SDC forms (Cloutier, Mracek & D'Souza): the frozen Jacobian (default) and the exact
    // secant about the frame's reference. Both track the final command within 0.01° and
    // 1 cm (measured worst: frozen Jacobian 0.0035° / 6 mm, secant 0.0028° / 4 mm).
    use helistate_sim::sdre::Factorisation;
    for f in [Factorisation::FrozenJacobian, Factorisation::Secant] {
        let mut sc = Scenario::paper("a109").unwrap();
        sc.sensors = sc.sensors.noise_free();
        sc.controller.factorisation = f;
        let out = simulate(&sc, Feedback::Truth, 0).unwrap();
        let r = &out.record;
        let (mut worst, mut worst_h) = (0.0f64, 0.0f64);
        for (k, t) in r.t.iter().enumerate() {
            if *t < 7.0 {
                continue;
            }
            let (phi, theta, psi) = euler(&r.quaternion[k]);
            let c = &sc.command;
            worst = worst
                .max((phi - c.phi).abs())
                .max((theta - c.theta).abs())
                .max((psi - c.psi).abs());
            worst_h = worst_h.max((-r.position[k][2] - c.height).abs());
        }
        eprintln!(
            "{}: worst attitude error {:.4}°, height {:.4} m, fallbacks {}",
            f.name(),
            worst.to_degrees(),
            worst_h,
            out.fallbacks
        );
        assert!(
            worst < 0.01f64.to_radians() && worst_h < 0.01,
            "{}",
            f.name()
        );
        assert_eq!(out.fallbacks, 0);
    }
}

/// RMS over the run of the attitude's departure from the shaped command, and the worst
/// departure from the final command after 7 s [rad].
fn tracking(sc: &Scenario, out: &SimOutput) -> (f64, f64) {
    let r = &out.record;
    let (mut sum, mut n, mut worst) = (0.0, 0usize, 0.0f64);
    for (k, t) in r.t.iter().enumerate() {
        let (p, th, _) = euler(&r.quaternion[k]);
        let c = r.command[k];
        sum += (p - c[0]).powi(2) + (th - c[1]).powi(2);
        n += 2;
        if *t > 7.0 {
            worst = worst
                .max((p - sc.command.phi).abs())
                .max((th - sc.command.theta).abs());
        }
    }
    ((sum / n as f64).sqrt(), worst)
}

#[test]
fn hover_lqr_baseline_against_the_sdre() {
    // The fixed-gain regulator of the hover trim (same weights, same integrators, trim
    // feedforward) against the SDRE on the paper's manoeuvre, no noise. Measured: RMS
    // departure from the shaped command LQR 0.583° vs SDRE 0.576° (both dominated by the lag
    // behind the rate-limited command), worst error after 7 s 0.082° vs 0.003°. The LQR flies
    // it — 20°/30° of tilt stays within reach of the hover model — but only the
    // state-dependent model and feedforward remove the steady error as the speed builds.
    use helistate_sim::sdre::Factorisation;
    let d = std::f64::consts::PI / 180.0;
    let mut results = Vec::new();
    for f in [Factorisation::HoverLqr, Factorisation::FrozenJacobian] {
        let mut sc = Scenario::paper("a109").unwrap();
        sc.sensors = sc.sensors.noise_free();
        sc.controller.factorisation = f;
        let out = simulate(&sc, Feedback::Truth, 0).unwrap();
        let (rms, worst) = tracking(&sc, &out);
        eprintln!(
            "{}: RMS departure from the shaped command {:.3}°, worst after 7 s {:.4}°",
            f.name(),
            rms / d,
            worst / d
        );
        results.push((rms, worst));
    }
    let (lqr, sdre) = (results[0], results[1]);
    assert!(
        sdre.0 < 1.05 * lqr.0,
        "transient: SDRE {} LQR {}",
        sdre.0,
        lqr.0
    );
    // The README's "25× less precisely" (measured 26.5×).
    assert!(
        25.0 * sdre.1 < lqr.1,
        "steady: SDRE {} LQR {}",
        sdre.1,
        lqr.1
    );
}

#[test]
fn latency_delays_what_a_sensor_reads() {
    // Unmodelled latency: a GPS with 0.2 s latency reports, at t, the position of t − 0.2 s;
    // the compass with 0.1 s reports the heading of t − 0.1 s.
    let mut sc = short("xcell", 6.0);
    sc.sensors = sc.sensors.noise_free();
    sc.sensors.gps.latency = 0.2;
    sc.sensors.compass.latency = 0.1;
    sc.sensors.inclinometer.latency = 0.05;
    let out = simulate(&sc, Feedback::Truth, 0).unwrap();
    let (r, s) = (&out.record, &out.sensors);
    for (t, m) in s.gps_t.iter().zip(&s.gps).filter(|(t, _)| **t >= 0.2) {
        assert_eq!(*m, r.position[row(&out, t - 0.2)], "t = {t}");
    }
    for (t, m) in s
        .compass_t
        .iter()
        .zip(&s.compass)
        .filter(|(t, _)| **t >= 0.1)
    {
        let truth = euler(&r.quaternion[row(&out, t - 0.1)]).2;
        assert!((m - truth).abs() < 1e-12, "t = {t}");
    }
    // The inclinometers with 0.05 s report the roll and pitch of t − 0.05 s, not of t.
    let mut moved = 0.0_f64;
    for (t, m) in s
        .inclinometer_t
        .iter()
        .zip(&s.inclinometer)
        .filter(|(t, _)| **t >= 0.05)
    {
        let (phi, theta, _) = euler(&r.quaternion[row(&out, t - 0.05)]);
        assert!(
            (m[0] - phi).abs() < 1e-12 && (m[1] - theta).abs() < 1e-12,
            "t = {t}"
        );
        let (phi_now, _, _) = euler(&r.quaternion[row(&out, *t)]);
        moved = moved.max((phi_now - phi).abs());
    }
    assert!(
        moved > 1e-6,
        "the flight must move for this test to discriminate: {moved}"
    );
    sc.sensors.gps.latency = 0.015;
    let e = sc.validate().unwrap_err();
    assert_eq!(e.field, "sensors.gps.latency", "{e}");
}
