//! The helistate part of `../shared/bench/peers` (fusion-nav and PX4 EKF2 are timed beside it
//! there), kept here so that it follows the API: the Navigator (both filters and dead
//! reckoning, f64) per IMU sample on the peers' input shapes — 200 Hz IMU for 600 s, GPS
//! position and velocity at 5 Hz, compass and inclinometers at 50 Hz.
//!
//! `cargo run --release -p helistate-core --example peers_shape -- [cascade|seed|bias|delayed|adaptive|coupled|coupled_delayed][_f32]`:
//! `cascade` is the default configuration (9 position states), `seed` the decoupled 6-state
//! position filter, `bias` the 9-state filter with the accelerometer bias instead of the coupling, `delayed` the default with GPS position and velocity stamped 0.2 s after
//! their time of validity and the filter told so (fusion horizon 0.2 s behind, output
//! predictor), `adaptive` the default with `adaptive_accel_noise` and `adaptive_gyro_noise` (both
//! vibration monitors), `coupled` the 15-state coupled filter (`structure = "coupled"`) and
//! `coupled_delayed` it with the GPS delays of `delayed`; any mode with `_f32` appended runs the
//! navigator in single precision (`Navigator<N, f32>`), as fusion-nav and EKF2 compute.
//! Prints ns per IMU sample and the navigator's size in bytes, buffers included.
use helistate_core::Real;
use helistate_core::navigator::{Navigator, NavigatorConfig, Structure};
use std::time::Instant;

const IMU_HZ: u32 = 200;
const G: f64 = 9.806_65;

fn run<const N: usize, T: Real>(cfg: &NavigatorConfig, seconds: u32) -> (f64, u32, u64) {
    let mut nav = Navigator::<N, T>::new(cfg).expect("config");
    let c = |x: f64| T::of(x);
    let zero = [T::zero(); 3];
    let dt = 1.0 / f64::from(IMU_HZ);
    let delay = cfg.delays.gps;
    // GPS fixes accepted, from the navigator's events.
    let count = |nav: &mut Navigator<N, T>| {
        let mut accepted = 0;
        while let Some(e) = nav.next_event() {
            if let helistate_core::navigator::Event::Fused {
                stream: helistate_core::navigator::Stream::Gps,
                report,
                ..
            } = e
                && report.outcome.code() == 1
            {
                accepted += 1;
            }
        }
        accepted
    };
    // Initialise: a second at rest with aiding.
    let mut k0 = 0u32;
    for _ in 0..IMU_HZ {
        let t = f64::from(k0) * dt;
        nav.gyro(t, &zero).unwrap();
        nav.accel(t, &[T::zero(), T::zero(), c(-G)]).unwrap();
        if k0.is_multiple_of(IMU_HZ / 50) {
            nav.inclinometers(t, T::zero(), T::zero()).unwrap();
            nav.compass(t, T::zero()).unwrap();
        }
        if k0.is_multiple_of(IMU_HZ / 5) {
            nav.gps(t + delay, &zero).unwrap();
        }
        count(&mut nav);
        k0 += 1;
    }
    let n = seconds * IMU_HZ;
    let mut accepted = 0u32;
    let start = Instant::now();
    for k in 0..n {
        let t = f64::from(k0 + k) * dt;
        let ph = f64::from(k) * 0.001;
        nav.gyro(t, &[c(0.01 * ph.sin()), c(-0.002), c(0.03 * ph.cos())])
            .unwrap();
        nav.accel(t, &[c(0.2 * ph.cos()), c(0.1), c(-G)]).unwrap();
        if k.is_multiple_of(IMU_HZ / 5) {
            nav.gps(t + delay, &zero).unwrap();
            nav.gps_velocity(t + delay, &zero).unwrap();
        }
        if k.is_multiple_of(IMU_HZ / 50) {
            nav.compass(t, T::zero()).unwrap();
            nav.inclinometers(t, T::zero(), T::zero()).unwrap();
        }
        accepted += count(&mut nav);
    }
    let el = start.elapsed().as_secs_f64();
    std::hint::black_box(&nav);
    // The shape's aiding disagrees with its gyro (a constant zero attitude against a turning
    // rate), so the filters reset now and then: counted, as every run should say.
    (el / f64::from(n) * 1e9, accepted, nav.health().resets)
}

/// [`run`] and the navigator's size in bytes.
fn measure<const N: usize, T: Real>(
    cfg: &NavigatorConfig,
    seconds: u32,
) -> ((f64, u32, u64), usize) {
    (run::<N, T>(cfg, seconds), Navigator::<N, T>::buffer_bytes())
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "cascade".into());
    // `MODE_f32`: the same in single precision (fusion-nav and EKF2 compute in f32).
    let (mode, single) = match name.strip_suffix("_f32") {
        Some(m) => (m.to_string(), true),
        None => (name.clone(), false),
    };
    // A shorter run for instruction counting (`valgrind --tool=callgrind`).
    let seconds: u32 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let mut cfg = NavigatorConfig::paper();
    let states = match mode.as_str() {
        "seed" => {
            cfg.position.attitude_coupling_time = 0.0;
            6
        }
        "bias" => {
            cfg.position.attitude_coupling_time = 0.0;
            cfg.position.estimate_accel_bias = true;
            9
        }
        "adaptive" => {
            cfg.position.adaptive_accel_noise = true;
            cfg.attitude.adaptive_gyro_noise = true;
            9
        }
        "delayed" => {
            cfg.delays.gps = 0.2;
            cfg.delays.gps_velocity = 0.2;
            9
        }
        "coupled" => {
            cfg.structure = Structure::Coupled;
            9
        }
        "coupled_delayed" => {
            cfg.structure = Structure::Coupled;
            cfg.delays.gps = 0.2;
            cfg.delays.gps_velocity = 0.2;
            9
        }
        _ => 9,
    };
    let ((ns, acc, resets), bytes) = match (states, single) {
        (6, false) => measure::<6, f64>(&cfg, seconds),
        (6, true) => measure::<6, f32>(&cfg, seconds),
        (_, false) => measure::<9, f64>(&cfg, seconds),
        (_, true) => measure::<9, f32>(&cfg, seconds),
    };
    println!(
        "helistate_{name}_ns_per_imu_sample {ns:.1} (n={}, gps accepted={acc}, resets={resets}, navigator {bytes} bytes)",
        seconds * IMU_HZ
    );
}
