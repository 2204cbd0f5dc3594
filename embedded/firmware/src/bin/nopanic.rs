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

#[entry]
fn main() -> ! {
    let c = config();
    let f32_ok = replay::<f32>(&c, || 0).map(core::hint::black_box).is_ok();
    let f64_ok = replay::<f64>(&c, || 0).map(core::hint::black_box).is_ok();
    debug::exit(if f32_ok && f64_ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::bkpt();
    }
}
