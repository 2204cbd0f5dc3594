//! The replay in f64 on the Cortex-M4F.
#![no_std]
#![no_main]

use cortex_m_rt::entry;

#[entry]
fn main() -> ! {
    helistate_embedded_firmware::run::<f64>()
}
