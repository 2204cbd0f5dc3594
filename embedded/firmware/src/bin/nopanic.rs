//! The replay in f32 and in f64, with `panic-never`'s panic handler: a call to a symbol that
//! does not exist. This binary links only if the optimiser has removed every panic from the
//! navigator's code, that is, if no panic is reachable from it (bounds checks, `unwrap`s and
//! assertions included; docs/EMBEDDED.md). It prints nothing (formatting has panics of its
//! own) and exits QEMU with status 0 if both replays succeeded.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use helistate_embedded_replay::{config, replay};
use panic_never as _;

/// With `panic-never-full` (the core's every feature): the configurations that use what the
/// firmware leaves out, each in both scalars: the coupled filter; the cascade with both
/// vibration monitors and a GPS delay (the buffers, the output predictor, late and forced
/// releases); the accelerometer-bias states. Their gates from `gate_probability` (χ² quantiles).
#[cfg(feature = "panic-never-full")]
fn full_features() -> bool {
    use helistate_core::navigator::{NavigatorConfig, Structure};
    let coupled = NavigatorConfig {
        structure: Structure::Coupled,
        ..NavigatorConfig::paper()
    };
    let mut vibration = NavigatorConfig::paper();
    vibration.attitude.adaptive_gyro_noise = true;
    vibration.position.adaptive_accel_noise = true;
    vibration.delays.gps = 0.1;
    let mut bias = NavigatorConfig::paper();
    bias.position.estimate_accel_bias = true;
    bias.position.attitude_coupling_time = 0.0;
    [coupled, vibration, bias].iter().all(|c| {
        // Opaque to the optimiser, so that no configuration's branches are folded away.
        let c = core::hint::black_box(c);
        replay::<f32>(c, || 0).map(core::hint::black_box).is_ok()
            && replay::<f64>(c, || 0).map(core::hint::black_box).is_ok()
    })
}

#[cfg(not(feature = "panic-never-full"))]
fn full_features() -> bool {
    true
}

#[entry]
fn main() -> ! {
    let c = config();
    let f32_ok = replay::<f32>(&c, || 0).map(core::hint::black_box).is_ok();
    let f64_ok = replay::<f64>(&c, || 0).map(core::hint::black_box).is_ok();
    debug::exit(if f32_ok && f64_ok && full_features() {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::bkpt();
    }
}
