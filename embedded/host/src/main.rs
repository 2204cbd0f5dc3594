//! The firmware's replay on the host: `helistate-embedded-host f32|f64` prints the same
//! `estimate …` lines as the firmware, for `scripts/embedded` to compare. Built with the
//! `full` feature it runs the core with its default features and the paper's configuration
//! as the main workspace has it (gates from the gate probability).
use helistate_embedded_replay::{Scalar, replay, write_estimate};

#[cfg(feature = "full")]
fn config() -> helistate_core::NavigatorConfig {
    helistate_core::NavigatorConfig::paper()
}

#[cfg(not(feature = "full"))]
use helistate_embedded_replay::config;

fn run<T: Scalar>() -> Result<(), String> {
    let o = replay::<T>(&config(), || 0).map_err(|e| e.to_string())?;
    let mut s = String::new();
    write_estimate(&mut s, &o).map_err(|e| e.to_string())?;
    print!("{s}");
    Ok(())
}

fn main() {
    let result = match std::env::args().nth(1).as_deref() {
        Some("f32") => run::<f32>(),
        Some("f64") => run::<f64>(),
        other => Err(format!(
            "usage: helistate-embedded-host f32|f64 (got {other:?})"
        )),
    };
    if let Err(e) = result {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
