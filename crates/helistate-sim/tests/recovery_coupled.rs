//! The cases of `recovery.rs` (`recovery_cases`) on the coupled 15-state filter: everything
//! the cascade survives in bad input, outages and outliers, it must survive with the same
//! bounds (issue 14).

use helistate_core::{NavigatorConfig, Structure};

fn config() -> NavigatorConfig {
    NavigatorConfig {
        structure: Structure::Coupled,
        ..NavigatorConfig::paper()
    }
}

#[path = "recovery_cases/mod.rs"]
mod cases;
