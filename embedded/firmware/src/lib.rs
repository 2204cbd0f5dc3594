//! The firmware's one job: replay the compiled-in SensorLog through the Navigator in the
//! scalar `T`, counting instructions with SysTick (QEMU's `-icount shift=0` makes the core
//! clock one instruction per virtual nanosecond; the count is calibrated against a loop of
//! known length), and print the estimate and the cost through semihosting.
#![no_std]

use core::fmt::Write;
use cortex_m::peripheral::{SYST, syst::SystClkSource};
use cortex_m_semihosting::{debug, hio};
use helistate_embedded_replay::{Nav, SOURCE, Scalar, config, log_bytes, replay, write_estimate};

/// SysTick's 24-bit down counter, read often enough (more than once per wrap) to count on.
struct Ticks {
    last: u32,
    total: u64,
}

impl Ticks {
    fn start(syst: &mut SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Self {
            last: SYST::get_current(),
            total: 0,
        }
    }

    fn read(&mut self) -> u64 {
        let now = SYST::get_current();
        self.total += u64::from(self.last.wrapping_sub(now) & 0x00FF_FFFF);
        self.last = now;
        self.total
    }
}

/// `n` iterations of a two-instruction loop (`subs`, `bne`).
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: register arithmetic and a branch, no memory.
    unsafe {
        core::arch::asm!("2:", "subs {0}, {0}, #1", "bne 2b", inout(reg) n => _, options(nomem, nostack));
    }
}

// Section bounds from cortex-m-rt's link.x.
unsafe extern "C" {
    static __vector_table: u8;
    static __erodata: u8;
    static __sdata: u8;
    static __edata: u8;
    static __sbss: u8;
    static __ebss: u8;
}

/// Bytes between two linker symbols.
fn span(start: &u8, end: &u8) -> usize {
    end as *const u8 as usize - start as *const u8 as usize
}

/// Flash (vector table, code, constants, the initial values of `.data`) and static RAM
/// (`.data`, `.bss`) of this image, from the linker's section bounds.
fn image_bytes() -> (usize, usize) {
    // SAFETY: only the addresses of the linker's symbols are taken, never their contents.
    let (text, data, bss) = unsafe {
        (
            span(&__vector_table, &__erodata),
            span(&__sdata, &__edata),
            span(&__sbss, &__ebss),
        )
    };
    (text + data, data + bss)
}

/// Bytes of stack below the caller's frame painted to find the replay's peak use.
const PAINT: usize = 64 * 1024;
const PATTERN: u32 = 0xA5A5_A5A5;

/// Paints the stack below the current frame; returns the painted range `[low, high)`.
#[inline(never)]
fn paint_stack() -> (usize, usize) {
    let high = (cortex_m::register::msp::read() as usize - 256) & !3;
    let low = high - PAINT;
    for a in (low..high).step_by(4) {
        // SAFETY: unused stack below this frame, inside the 4 MB RAM.
        unsafe { core::ptr::write_volatile(a as *mut u32, PATTERN) };
    }
    (low, high)
}

/// Bytes of the painted range written since [`paint_stack`].
fn stack_touched((low, high): (usize, usize)) -> usize {
    let mut a = low;
    // SAFETY: reads of the range painted above.
    while a < high && unsafe { core::ptr::read_volatile(a as *const u32) } == PATTERN {
        a += 4;
    }
    high - a
}

/// Runs the replay in `T`, prints what it found and exits QEMU (status 0 on success).
pub fn run<T: Scalar>() -> ! {
    let mut out = hio::hstdout().ok();
    let status = match report::<T>(&mut out) {
        Ok(()) => debug::EXIT_SUCCESS,
        Err(()) => debug::EXIT_FAILURE,
    };
    debug::exit(status);
    loop {
        cortex_m::asm::bkpt();
    }
}

fn report<T: Scalar>(out: &mut Option<hio::HostStream>) -> Result<(), ()> {
    let mut p = cortex_m::Peripherals::take().ok_or(())?;
    let mut ticks = Ticks::start(&mut p.SYST);
    // Instructions per SysTick tick, from a loop of known length.
    let calibration = 1_000_000u32;
    let t0 = ticks.read();
    spin(calibration);
    let per_tick = 2.0 * f64::from(calibration) / (ticks.read() - t0) as f64;
    let painted = paint_stack();
    let result = replay::<T>(&config(), || ticks.read());
    let stack = stack_touched(painted);
    let w = out.as_mut().ok_or(())?;
    let o = match result {
        Ok(o) => o,
        Err(e) => {
            writeln!(w, "replay failed: {e}").map_err(drop)?;
            return Err(());
        }
    };
    let name = T::NAME;
    let instructions = o.ticks as f64 * per_tick / f64::from(o.imu_samples.max(1));
    writeln!(w, "log: {SOURCE}").map_err(drop)?;
    let (flash, ram) = image_bytes();
    writeln!(w, "image flash bytes ({name}): {flash}").map_err(drop)?;
    writeln!(w, "static RAM bytes ({name}): {ram}").map_err(drop)?;
    writeln!(w, "log bytes ({name}): {}", log_bytes::<T>()).map_err(drop)?;
    writeln!(
        w,
        "navigator bytes ({name}): {}",
        core::mem::size_of::<Nav<T>>()
    )
    .map_err(drop)?;
    writeln!(
        w,
        "stack peak bytes, the navigator included ({name}): {stack}"
    )
    .map_err(drop)?;
    writeln!(w, "instructions per tick: {per_tick:.3}").map_err(drop)?;
    writeln!(w, "instructions per IMU sample ({name}): {instructions:.0}").map_err(drop)?;
    write_estimate(w, &o).map_err(drop)
}

#[cfg(not(feature = "panic-never"))]
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    if let Ok(mut w) = hio::hstdout() {
        let _ = writeln!(w, "panic: {info}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
