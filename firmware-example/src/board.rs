//! The few board services the example needs: a free-running instruction
//! counter and the stack high-water mark. Everything here is specific to
//! QEMU's mps2-an500; a real board replaces this file (see the README).

use core::ptr;

/// CMSDK APB dual timer, timer 1, on the MPS2 peripheral bus.
const DUALTIMER1: usize = 0x4000_2000;
const LOAD: usize = DUALTIMER1;
const VALUE: usize = DUALTIMER1 + 0x04;
const CONTROL: usize = DUALTIMER1 + 0x08;
/// CONTROL: enable, free-running (no periodic reload), no interrupt,
/// prescale /1, 32-bit counter, wrapping mode.
const CONTROL_FREE_RUNNING_32: u32 = (1 << 7) | (1 << 1);

/// Guest instructions per timer tick. QEMU clocks the timer at the board's
/// 25 MHz SYSCLK (40 ns per tick); with `-icount shift=0` one instruction
/// takes one virtual nanosecond. `calibrate` checks this at every boot.
pub const INSNS_PER_TICK: u32 = 40;

/// A 32-bit down-counter ticking every [`INSNS_PER_TICK`] instructions; it
/// wraps after 2^32 ticks (≈ 172 G instructions), far beyond one frame.
#[derive(Debug)]
pub struct Counter(());

impl Counter {
    /// Starts the timer. Call once.
    pub fn start() -> Self {
        // SAFETY: fixed MMIO addresses of the CMSDK dual timer on this board;
        // nothing else in the program touches timer 1.
        unsafe {
            ptr::write_volatile(CONTROL as *mut u32, 0);
            ptr::write_volatile(LOAD as *mut u32, u32::MAX);
            ptr::write_volatile(CONTROL as *mut u32, CONTROL_FREE_RUNNING_32);
        }
        Counter(())
    }

    /// Ticks elapsed since the timer started (an up-count).
    pub fn ticks(&self) -> u32 {
        // SAFETY: a read of the timer's VALUE register has no side effects.
        let value = unsafe { ptr::read_volatile(VALUE as *const u32) };
        u32::MAX - value
    }

    /// Instructions elapsed between two readings of [`Counter::ticks`].
    pub fn insns_between(start: u32, end: u32) -> u64 {
        u64::from(end.wrapping_sub(start)) * u64::from(INSNS_PER_TICK)
    }
}

/// Runs a loop of exactly `4 * n + c` instructions (c: a handful around it)
/// and returns the measured instruction count, so the run's log shows that
/// the tick-to-instruction factor holds.
pub fn calibrate(counter: &Counter, n: u32) -> u64 {
    let t0 = counter.ticks();
    // SAFETY: a pure register loop; touches no memory.
    unsafe {
        core::arch::asm!(
            "2:",
            "nop",
            "nop",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) n => _,
            options(nomem, nostack),
        );
    }
    Counter::insns_between(t0, counter.ticks())
}

unsafe extern "C" {
    /// Lowest address of the stack region (end of .bss/.uninit), from
    /// cortex-m-rt's linker script; with its `paint-stack` feature the
    /// whole region is filled with [`PAINT`] before `main`.
    static _stack_end: u32;
    /// Initial stack pointer (top of RAM).
    static _stack_start: u32;
}

/// cortex-m-rt's `STACK_PAINT_VALUE`.
const PAINT: u32 = 0xCCCC_CCCC;

/// Size of the stack region in bytes.
pub fn stack_size() -> usize {
    let (lo, hi) = stack_bounds();
    hi - lo
}

fn stack_bounds() -> (usize, usize) {
    (
        ptr::addr_of!(_stack_end) as usize,
        ptr::addr_of!(_stack_start) as usize,
    )
}

/// Paints the unused part of the stack again (below the caller's frame), so
/// that [`stack_high_water`] afterwards measures only what follows.
#[cfg(feature = "stages")]
pub fn repaint_stack() {
    let (lo, _) = stack_bounds();
    // A margin below the current stack pointer for this function's own frame.
    let sp = (cortex_m::register::msp::read() as usize).saturating_sub(64) & !3;
    let mut addr = lo;
    while addr < sp {
        // SAFETY: word-aligned, inside the stack region and below the live
        // part of the stack, which nothing uses.
        unsafe { ptr::write_volatile(addr as *mut u32, PAINT) };
        addr += 4;
    }
}

/// Deepest stack use since boot (or the last [`repaint_stack`]), in bytes:
/// the distance from the stack top to the lowest word whose paint has been
/// scrubbed off.
pub fn stack_high_water() -> usize {
    let (lo, hi) = stack_bounds();
    let mut addr = lo;
    while addr < hi {
        // SAFETY: `addr` is word-aligned (cortex-m-rt aligns `_stack_end`)
        // and inside the stack region, which is ordinary RAM.
        let word = unsafe { ptr::read_volatile(addr as *const u32) };
        if word != PAINT {
            break;
        }
        addr += 4;
    }
    hi - addr
}
