//! Real-sensor trouble on synthetic flights with exact truth (`recovery_cases`), on the
//! paper's cascade: a vehicle already moving and turning at the start, bad first samples,
//! persistent GPS offsets and glitches, compass jumps, and IMU gaps while turning. The
//! filters must never lock out silently: each case either stays consistent or recovers by a
//! counted, timestamped reset.

use helistate_core::NavigatorConfig;

fn config() -> NavigatorConfig {
    NavigatorConfig::paper()
}

#[path = "recovery_cases/mod.rs"]
mod cases;
