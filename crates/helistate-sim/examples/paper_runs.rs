//! Runs the paper scenario in closed loop (filter feedback) `N` times (default 1), printing
//! the real-time factor: a target for profilers (`valgrind --tool=callgrind`) and a quick
//! check outside criterion. `cargo run --release -p helistate-sim --example paper_runs -- 20`
use helistate_sim::closed_loop::{Feedback, Scenario, simulate};
use std::time::Instant;

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let sc = Scenario::paper("a109").expect("the paper scenario loads");
    let start = Instant::now();
    for seed in 0..runs as u64 {
        simulate(&sc, Feedback::Filter, seed).expect("the paper scenario flies");
    }
    let wall = start.elapsed().as_secs_f64();
    let flown = sc.duration * runs as f64;
    println!("{runs} runs, {wall:.3} s, {:.0}x real time", flown / wall);
}
