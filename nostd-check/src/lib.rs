//! Links the attitude filter into a `#![no_std]` static library with no allocator.
#![no_std]

use core::panic::PanicInfo;
use helistate_core::{AttitudeConfig, AttitudeFilter};

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    loop {}
}

/// Runs `n` gyro steps with 10:1 inclinometer/compass updates; returns the final w of the
/// attitude quaternion (NaN on error), so the optimiser cannot drop the filter.
#[unsafe(no_mangle)]
pub extern "C" fn helistate_nostd_smoke(n: u32) -> f64 {
    let Ok(mut f) = AttitudeFilter::new(AttitudeConfig::paper()) else {
        return f64::NAN;
    };
    if f.update_inclinometers(0.0, 0.0, 0.0).is_err() || f.update_compass(0.0, 0.0).is_err() {
        return f64::NAN;
    }
    for k in 1..=n {
        let t = f64::from(k) * 0.01;
        if f.propagate(t, &[0.01, 0.0, 0.0]).is_err() {
            return f64::NAN;
        }
        if k % 10 == 0 && f.update_inclinometers(t, 0.0, 0.0).is_err() {
            return f64::NAN;
        }
    }
    f.quaternion().map_or(f64::NAN, |q| q.w)
}
