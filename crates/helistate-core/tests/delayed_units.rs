//! The delayed-fusion navigator on small hand-made streams: aiding samples arriving out of
//! order within the buffer horizon give the same estimate as in order, one older than the
//! horizon is refused as `TooOld` (counted and reported), and with every delay 0 the output is
//! the filters' own state.

use helistate_core::kalman::UpdateOutcome;
use helistate_core::navigator::{Event, Navigator, NavigatorConfig, Stream};

const G: f64 = 9.806_65;

/// A level vehicle turning and accelerating gently, 100 Hz IMU for 10 s; aiding at 10 Hz
/// (inclinometers, compass) and 5 Hz (GPS), each consistent with the motion.
#[derive(Clone)]
struct Flight {
    imu: Vec<(f64, [f64; 3], [f64; 3])>,
    aiding: Vec<(Stream, f64, [f64; 3])>,
}

fn flight() -> Flight {
    biased_flight([0.0; 3], 0.0)
}

/// [`flight`] with a constant gyro bias [rad/s] in the gyro samples, and the inclinometers and
/// compass valid `offset` [s] after the IMU sample they are listed with (between IMU samples
/// if not 0; the GPS, the most delayed, has no slack for that).
fn biased_flight(bias: [f64; 3], offset: f64) -> Flight {
    let mut imu = Vec::new();
    let mut aiding = Vec::new();
    let (mut yaw, mut vn, mut pn) = (0.1_f64, 0.0_f64, 0.0_f64);
    for k in 0..=1000 {
        let t = f64::from(k) * 0.01;
        let rate = 0.2 * (0.5 * t).sin();
        let accel_n = 0.3 * (0.3 * t).cos();
        imu.push((
            t,
            [bias[0], bias[1], rate + bias[2]],
            [accel_n * yaw.cos(), -accel_n * yaw.sin(), -G],
        ));
        if k % 10 == 0 {
            aiding.push((Stream::Inclinometer, t + offset, [0.0, 0.0, 0.0]));
            aiding.push((Stream::Compass, t + offset, [yaw, 0.0, 0.0]));
        }
        if k % 20 == 0 {
            aiding.push((Stream::Gps, t, [pn, 0.0, 0.0]));
        }
        yaw += rate * 0.01;
        pn += vn * 0.01 + 0.5 * accel_n * 1e-4;
        vn += accel_n * 0.01;
    }
    Flight { imu, aiding }
}

fn push(nav: &mut Navigator<9>, stream: Stream, stamp: f64, v: &[f64; 3]) {
    match stream {
        Stream::Inclinometer => nav.inclinometers(stamp, v[0], v[1]).map(drop),
        Stream::Compass => nav.compass(stamp, v[0]).map(drop),
        Stream::Gps => nav.gps(stamp, v).map(drop),
        _ => unreachable!(),
    }
    .unwrap();
}

/// Runs `f` with the GPS stamped 0.3 s after its time of validity (the horizon lag) and
/// inclinometers and compass stamped at theirs, so those have 0.3 s of slack; with `shuffle`
/// they are handed over in blocks of 0.2 s, each block reversed (stamps going backwards).
/// Returns the output at every IMU sample.
/// The aiding samples from `f.aiding[*a]` on whose stamp (GPS `lag` late) is due by `t`,
/// stamped; `*a` moves past them.
fn due(f: &Flight, a: &mut usize, t: f64, lag: f64) -> Vec<(Stream, f64, [f64; 3])> {
    let mut out = Vec::new();
    while let Some(&(s, tv, v)) = f.aiding.get(*a) {
        let stamp = if s == Stream::Gps { tv + lag } else { tv };
        if stamp > t + 1e-9 {
            break;
        }
        out.push((s, stamp, v));
        *a += 1;
    }
    out
}

fn run(f: &Flight, shuffle: bool) -> Vec<[f64; 7]> {
    let lag = 0.3;
    let mut cfg = NavigatorConfig::paper();
    cfg.delays.gps = lag;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    let mut out = Vec::new();
    let (mut a, mut block) = (0, Vec::new());
    for &(t, w, acc) in &f.imu {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &acc).unwrap();
        for (s, stamp, v) in due(f, &mut a, t, lag) {
            if s == Stream::Gps || !shuffle {
                push(&mut nav, s, stamp, &v);
            } else {
                block.push((s, stamp, v));
            }
        }
        let k = (t * 100.0).round() as u32;
        if shuffle && k % 20 == 19 {
            for (s, stamp, v) in block.drain(..).rev() {
                push(&mut nav, s, stamp, &v);
            }
        }
        while let Some(e) = nav.next_event() {
            if let Event::Fused { report, .. } = e {
                assert_ne!(report.outcome, UpdateOutcome::TooOld);
            }
        }
        if let Some(o) = nav.output()
            && let Some(p) = o.position
        {
            let q = o.attitude.q;
            out.push([q.i, q.j, q.k, q.w, p.position.x, p.position.y, p.velocity.x]);
        }
    }
    out
}

#[test]
fn aiding_shuffled_within_the_horizon_gives_the_in_order_estimate() {
    let f = flight();
    let (in_order, shuffled) = (run(&f, false), run(&f, true));
    assert_eq!(in_order.len(), shuffled.len());
    assert!(in_order.len() > 900);
    let worst = in_order
        .iter()
        .zip(&shuffled)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-9, "worst difference {worst}");
    // And the estimate is a real one: position tracks the flight.
    let last = in_order.last().unwrap();
    assert!(last[4].abs() > 0.5);
}

/// Index, reported time and outcome of every fusion event waiting in `nav`.
fn fused_outcomes(nav: &mut Navigator<9>) -> Vec<(u32, f64, UpdateOutcome)> {
    let mut outcomes = Vec::new();
    while let Some(e) = nav.next_event() {
        if let Event::Fused {
            index, report, t, ..
        } = e
        {
            outcomes.push((index, t, report.outcome));
        }
    }
    outcomes
}

#[test]
fn aiding_older_than_the_horizon_is_too_old_and_counted() {
    let f = flight();
    let mut cfg = NavigatorConfig::paper();
    cfg.delays.gps = 0.1;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    for &(t, w, a) in f.imu.iter().take(300) {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &a).unwrap();
    }
    // Horizon at 2.9 s: a fix stamped 3.0 (valid 2.9) is in time, one stamped 2.5 is not.
    let ok = nav.gps(3.0, &[0.0; 3]).unwrap();
    let late = nav.gps(2.5, &[0.0; 3]).unwrap();
    let outcomes = fused_outcomes(&mut nav);
    assert_eq!((ok, late), (0, 1));
    assert!(
        outcomes.contains(&(1, 2.4, UpdateOutcome::TooOld)),
        "{outcomes:?}"
    );
    assert_eq!(nav.position().gps_counters.too_old, 1);
}

#[test]
fn with_no_delay_the_output_is_the_filters_state() {
    let f = flight();
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    let mut a = 0;
    for &(t, w, acc) in &f.imu {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &acc).unwrap();
        while a < f.aiding.len() && f.aiding[a].1 <= t {
            let (s, tv, v) = f.aiding[a];
            push(&mut nav, s, tv, &v);
            a += 1;
        }
        while nav.next_event().is_some() {}
        let o = nav.output().unwrap();
        assert_eq!(Some(o.attitude.q), nav.attitude().quaternion());
        assert_eq!(
            o.position.map(|p| p.position),
            nav.position().nominal().map(|p| p.position)
        );
        assert_eq!(nav.fusion_time(), t.max(nav.fusion_time()));
    }
    assert!(nav.position().gps_counters.accepted > 40);
}

#[test]
fn full_buffers_release_early_and_say_so() {
    // 0.3 s of delay needs 30 IMU samples at 100 Hz; a ring of 8 holds 0.08 s. The oldest
    // samples are released early (counted), the filters keep working, and events nobody takes
    // are counted as lost rather than growing anything.
    let f = flight();
    let mut cfg = NavigatorConfig::paper();
    cfg.delays.gps = 0.3;
    let mut small = Navigator::<9, f64, 8>::new(&cfg).unwrap();
    let (mut a, mut g) = (0, 0);
    let gps: Vec<_> = f.aiding.iter().filter(|x| x.0 == Stream::Gps).collect();
    for &(t, w, acc) in &f.imu {
        small.gyro(t, &w).unwrap();
        small.accel(t, &acc).unwrap();
        while a < f.aiding.len() && f.aiding[a].1 <= t {
            let (s, tv, v) = f.aiding[a];
            match s {
                Stream::Inclinometer => small.inclinometers(tv, v[0], v[1]).unwrap(),
                Stream::Compass => small.compass(tv, v[0]).unwrap(),
                _ => 0,
            };
            a += 1;
        }
        // Each fix arrives at its stamp, 0.3 s after its time of validity.
        while g < gps.len() && gps[g].1 + 0.3 <= t + 1e-9 {
            small.gps(gps[g].1 + 0.3, &gps[g].2).unwrap();
            g += 1;
        }
    }
    let h = *small.health();
    assert!(h.forced_releases > 1000, "{h:?}");
    assert!(h.events_lost > 0, "{h:?}");
    // Released early, GPS fixes arrive behind the horizon: refused, counted, not fused wrong.
    let gps = small.position().gps_counters;
    assert!(gps.too_old > 0, "{gps:?}");
    assert!(small.output().is_some());
    assert!(Navigator::<9, f64, 8>::buffer_bytes() < Navigator::<9>::buffer_bytes());
}

#[test]
fn the_output_predictor_follows_the_horizon_state_carried_to_now() {
    // Every aiding sensor delayed (GPS 0.3 s, compass and inclinometers 0.1 s): at every IMU
    // sample the O(1) output against re-integrating the buffer from the horizon state.
    // Measured: worst 1.3e-15 rad (the anchored attitude is exact to round-off), 1.9e-7 m,
    // 1.7e-6 m/s on this gentle flight (its corrections are ~1e-4 rad and ~1e-2 m, so a
    // correction not carried forward shows); what remains is the effect, within the window,
    // of a gyro-bias change on the velocity of samples integrated before it. Bounds: 1e-12
    // rad (round-off), 2× the position, 1.5× the velocity.
    let worst = predictor_against_reintegration(&flight(), 0.3);
    assert!(
        worst[0] < 1e-12 && worst[1] < 3.8e-7 && worst[2] < 2.5e-6,
        "{worst:?}"
    );
}

#[test]
fn the_output_predictor_carries_a_converging_gyro_bias() {
    // The same flight with a gyro bias of 0.6°/s per axis, which the filter (started at 0)
    // learns over the run: every attitude update changes the bias, and the buffered samples
    // were integrated with the old one. Their attitude is turned by Σ (b_then − b_now) Δt in
    // closed form (without it the attitude is off by 1.2e-3 rad). Measured: worst 1.5e-5 rad,
    // 1.9e-4 m, 1.8e-3 m/s (the bias change's effect on the velocity of the buffered samples is
    // not carried; the horizon absorbs it as it passes them); bounds 2× those.
    let worst =
        predictor_against_reintegration(&biased_flight([0.0105, -0.0105, 0.0105], 0.0), 0.3);
    assert!(
        worst[0] < 2.9e-5 && worst[1] < 3.8e-4 && worst[2] < 3.5e-3,
        "{worst:?}"
    );
}

#[test]
fn the_output_predictor_re_anchors_at_measurements_between_imu_samples() {
    // Inclinometers and compass valid 4 ms after each 10 ms IMU sample, and the horizon 0.305 s
    // behind (between IMU samples too, so a correction can be the last thing it does before
    // the output is read; the GPS, stamped 0.3 s late, is then taken as valid 5 ms earlier
    // than listed, which both sides of the comparison see alike): the horizon meets them by
    // extrapolating,
    // and the predictor re-anchors at that instant, from the raw point that maps to the state
    // before the correction. Until the next IMU sample the raw increments still span the
    // whole interval (the horizon's are split), which is what remains. Measured: worst
    // 4.0e-7 rad, 6.9e-7 m, 3.3e-6 m/s (the inverse map's velocity term with the wrong sign:
    // 0.03 m, 0.1 m/s); bounds 2× those.
    let worst = predictor_against_reintegration(&biased_flight([0.0; 3], 0.004), 0.305);
    assert!(
        worst[0] < 8.1e-7 && worst[1] < 1.4e-6 && worst[2] < 6.6e-6,
        "{worst:?}"
    );
}

#[test]
fn the_output_predictor_holds_with_unix_time_stamps() {
    // The gentle flight stamped in UNIX time (1.7e9 s, as PX4 and ArduPilot logs often are)
    // against the same flight stamped from 0: the predictor's map works on intervals since its
    // anchor, never on absolute times, where gΔt cancels against itself (an anchor left at
    // t = 0 set the vertical position to 0 on the first output after each re-seed of a real
    // log). The stamps resolve only 2.4e-7 s at 1.7e9 s, so the two runs differ by what that
    // does to the integration. Measured: worst 1.7e-7 m, 7.7e-8 m/s (with the anchor left at
    // t = 0: 12 m, the whole altitude); bounds 2× those.
    // At 12 m altitude, so that a vertical position set to zero shows.
    let mut base = flight();
    for s in &mut base.aiding {
        if s.0 == Stream::Gps {
            s.2[2] = -12.0;
        }
    }
    let mut unix = base.clone();
    let t0 = 1.7e9;
    for s in &mut unix.imu {
        s.0 += t0;
    }
    for s in &mut unix.aiding {
        s.1 += t0;
    }
    let states = |f: &Flight| {
        let mut cfg = NavigatorConfig::paper();
        cfg.delays.gps = 0.3;
        let mut nav = Navigator::<9>::new(&cfg).unwrap();
        let (mut a, mut out) = (0, Vec::new());
        for &(t, w, acc) in &f.imu {
            nav.gyro(t, &w).unwrap();
            nav.accel(t, &acc).unwrap();
            while a < f.aiding.len() {
                let (s, tv, v) = f.aiding[a];
                let stamp = tv + if s == Stream::Gps { 0.3 } else { 0.0 };
                if stamp > t + 1e-9 {
                    break;
                }
                push(&mut nav, s, stamp, &v);
                a += 1;
            }
            while nav.next_event().is_some() {}
            out.push(nav.output().and_then(|o| o.position));
        }
        out
    };
    let (a, b) = (states(&base), states(&unix));
    let mut worst = [0.0_f64; 2];
    let mut compared = 0;
    for (x, y) in a.iter().zip(&b) {
        if let (Some(x), Some(y)) = (x, y) {
            worst[0] = worst[0].max((x.position - y.position).norm());
            worst[1] = worst[1].max((x.velocity - y.velocity).norm());
            compared += 1;
        }
    }
    eprintln!("UNIX-stamped vs 0-stamped: {worst:?} over {compared} samples");
    assert!(compared > 900);
    assert!(worst[0] < 3.5e-7 && worst[1] < 1.6e-7, "{worst:?}");
}

/// Every aiding sensor delayed (GPS stamped 0.3 s late, its delay told as `gps_delay`;
/// compass and inclinometers 0.1 s): the worst
/// distance, over the IMU samples, between the O(1) output and re-integrating the buffer from
/// the horizon state, in attitude [rad], position [m] and velocity [m/s].
fn predictor_against_reintegration(f: &Flight, gps_delay: f64) -> [f64; 3] {
    let mut cfg = NavigatorConfig::paper();
    cfg.delays.gps = gps_delay;
    cfg.delays.compass = 0.1;
    cfg.delays.inclinometer = 0.1;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    let (mut a, mut worst, mut compared) = (0, [0.0_f64; 3], 0);
    for &(t, w, acc) in &f.imu {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &acc).unwrap();
        while a < f.aiding.len() {
            let (s, tv, v) = f.aiding[a];
            // GPS stamped 0.3 s after its listed time whatever the delay told.
            let stamp = tv + if s == Stream::Gps { 0.3 } else { 0.1 };
            if stamp > t + 1e-9 {
                break;
            }
            push(&mut nav, s, stamp, &v);
            a += 1;
        }
        while nav.next_event().is_some() {}
        let (Some(o), Some(x)) = (nav.output(), nav.reintegrated_output().unwrap()) else {
            continue;
        };
        let (Some(p), Some(r)) = (o.position, x.position) else {
            continue;
        };
        compared += 1;
        let d = [
            o.attitude.q.angle_to(&x.attitude.q),
            (p.position - r.position).norm(),
            (p.velocity - r.velocity).norm(),
        ];
        for k in 0..3 {
            worst[k] = worst[k].max(d[k]);
        }
    }
    eprintln!("predictor vs re-integration: {worst:?} over {compared} samples");
    assert!(compared > 900);
    worst
}

#[test]
fn the_navigator_gives_back_the_configuration_it_was_built_with() {
    // It keeps only what it reads itself and rebuilds the rest from its filters, including
    // the two position fields the coupled structure overrides.
    use helistate_core::navigator::{SensorDelays, Structure};
    for structure in [Structure::Cascade, Structure::Coupled] {
        let mut cfg = NavigatorConfig {
            structure,
            max_imu_gap: 0.4,
            delays: SensorDelays {
                gps: 0.2,
                compass: 0.05,
                ..SensorDelays::default()
            },
            ..NavigatorConfig::paper()
        };
        cfg.attitude.max_gyro_rate = 20.0;
        cfg.position.attitude_coupling_time = 3.0;
        let nav = Navigator::<9>::new(&cfg).unwrap();
        assert_eq!(nav.config(), cfg, "{structure:?}");
    }
}

/// [`flight`] with every delay 0, each aiding sample handed over after the IMU sample
/// stamped `after` [s] past it: 0 in order, 0.01 as a real-time loop may (one IMU sample
/// later, behind the horizon). Returns the output at every IMU sample and the navigator.
fn handed(tolerance: f64, after: f64) -> (Vec<[f64; 7]>, Navigator<9>) {
    let f = flight();
    let mut cfg = NavigatorConfig::paper();
    cfg.late_tolerance = tolerance;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    let (mut out, mut a) = (Vec::new(), 0);
    for &(t, w, acc) in &f.imu {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &acc).unwrap();
        while a < f.aiding.len() && f.aiding[a].1 <= t - after + 1e-9 {
            let (s, tv, v) = f.aiding[a];
            push(&mut nav, s, tv, &v);
            a += 1;
        }
        while nav.next_event().is_some() {}
        if let Some(o) = nav.output()
            && let Some(p) = o.position
        {
            let q = o.attitude.q;
            out.push([q.i, q.j, q.k, q.w, p.position.x, p.position.y, p.velocity.x]);
        }
    }
    (out, nav)
}

#[test]
fn aiding_slightly_late_is_fused_at_the_horizon_and_counted() {
    // Without the tolerance every sample is refused and the filters never start: the lock-out
    // a real-time loop met before `late_tolerance`.
    let (none, strict) = handed(0.0, 0.01);
    assert!(none.is_empty());
    let refused = strict.sensor_counters(Stream::Compass);
    assert_eq!((refused.accepted, refused.too_old), (0, 100), "{refused:?}");
    // With the default 0.02 s each is fused 10 ms late, at the horizon, and counted.
    let (late, nav) = handed(NavigatorConfig::paper().late_tolerance, 0.01);
    for s in [Stream::Inclinometer, Stream::Compass, Stream::Gps] {
        let c = nav.sensor_counters(s);
        assert_eq!(c.too_old, 0, "{s:?} {c:?}");
        assert_eq!(
            c.late,
            c.accepted + c.rejected + c.skipped + c.resets,
            "{s:?} {c:?}"
        );
        assert!(c.accepted as f64 >= 0.95 * c.late as f64, "{s:?} {c:?}");
    }
    // Against the same aiding handed over in order: the motion over 10 ms (0.2 rad/s of yaw,
    // under 1 m/s) is what the late fusion misses. Measured after the first second: 1.17e-3
    // in a quaternion component (yaw 0.2 rad/s × 10 ms), 1.03 cm, 3.2 mm/s; bounds 2× that.
    let (in_order, _) = handed(0.0, 0.0);
    let skip = in_order.len() - late.len();
    let worst = |range: core::ops::Range<usize>| {
        in_order[skip + 100..]
            .iter()
            .zip(&late[100..])
            .flat_map(|(a, b)| range.clone().map(move |i| (a[i] - b[i]).abs()))
            .fold(0.0, f64::max)
    };
    let (dq, dp, dv) = (worst(0..4), worst(4..6), worst(6..7));
    println!("late against in order: {dq:.2e} quaternion, {dp:.2e} m, {dv:.2e} m/s");
    assert!(dq < 2.4e-3 && dp < 2.1e-2 && dv < 6.4e-3, "{dq} {dp} {dv}");
}

#[test]
fn a_late_sample_behind_its_own_stream_is_too_old() {
    // Two fixes handed over newest first, both behind the horizon: the newer is fused late,
    // the older would go in after it, out of its stream's order, and is refused.
    let f = flight();
    let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
    for &(t, w, a) in f.imu.iter().take(300) {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &a).unwrap();
    }
    nav.gps(2.985, &[0.0; 3]).unwrap();
    nav.gps(2.981, &[0.0; 3]).unwrap();
    let outcomes = fused_outcomes(&mut nav);
    let gps = nav.sensor_counters(Stream::Gps);
    assert_eq!((gps.late, gps.too_old), (1, 1), "{gps:?}");
    // The late one is reported at the horizon it was fused at.
    assert_eq!(outcomes[0].0, 0);
    assert!((outcomes[0].1 - 2.99).abs() < 1e-9, "{outcomes:?}");
    assert_eq!(outcomes[1], (1, 2.981, UpdateOutcome::TooOld));
}

#[test]
fn late_tolerance_is_validated_by_name() {
    let mut cfg = NavigatorConfig::paper();
    cfg.late_tolerance = 0.2;
    let e = Navigator::<9>::new(&cfg).unwrap_err();
    assert_eq!(e.field, "late_tolerance");
    cfg.late_tolerance = -1e-3;
    assert_eq!(
        Navigator::<9>::new(&cfg).unwrap_err().field,
        "late_tolerance"
    );
}

#[test]
fn across_an_imu_gap_the_output_holds_rather_than_integrating_the_gap() {
    // The flight's first 6 s, then the IMU silent for 30 s (a logger pause) and back for
    // 0.5 s, GPS 0.3 s late. The output of each sample after the gap, before the horizon
    // reaches it and the filters restart, must be where the vehicle was, not 30 s of the
    // last acceleration integrated in one step (metres; measured 68 m on a real log).
    let f = flight();
    let lag = 0.3;
    let mut cfg = NavigatorConfig::paper();
    cfg.delays.gps = lag;
    let mut nav = Navigator::<9>::new(&cfg).unwrap();
    let mut last_before = None;
    let mut a = 0;
    for &(t, w, acc) in f.imu.iter().filter(|s| s.0 <= 6.0) {
        nav.gyro(t, &w).unwrap();
        nav.accel(t, &acc).unwrap();
        for (s, stamp, v) in due(&f, &mut a, t, lag) {
            push(&mut nav, s, stamp, &v);
        }
        last_before = nav.output().and_then(|o| o.position).map(|p| p.position);
    }
    let before = last_before.expect("the position filter runs before the gap");
    for k in 0..50 {
        let t = 36.0 + 0.01 * f64::from(k);
        nav.gyro(t, &[0.0, 0.0, 0.0]).unwrap();
        nav.accel(t, &[0.2, 0.0, -G]).unwrap();
        if let Some(p) = nav.output().and_then(|o| o.position) {
            let moved = (p.position - before).norm();
            assert!(moved < 1.0, "moved {moved} m at {t} s across the gap");
        }
    }
    assert!(nav.health().imu_gaps >= 1);
}
