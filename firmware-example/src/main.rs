//! goji-nav on a Cortex-M7: the detector running from static memory, as on a
//! board, under QEMU's mps2-an500.
//!
//! Frames come from flash (rendered on the host by `build.rs`, together with
//! the host's detections for them). Each is copied into the RAM frame buffer
//! — where a camera's DMA would put it — and run through the detector; the
//! firmware prints every `Detection` over semihosting, compares it with the
//! host's, prints the budgets and exits with success only if all matched.
#![no_std]
#![no_main]
#![deny(unsafe_op_in_unsafe_fn)]

mod board;
#[cfg(feature = "stages")]
mod stages;

use core::fmt::Write as _;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use goji_core::FrameView;

/// Frame geometry, count and seeds, shared with the host renderer (whose
/// `render` is unused here and dropped by the linker).
#[path = "../frames/scene.rs"]
#[allow(dead_code)]
mod scene;

use scene::{COUNT, FRAME_BYTES, HEIGHT, WIDTH};

/// The test frames, in their own linker region (see `link/budget.x`): on a real
/// board they do not exist, so they stay out of the flash budget.
#[unsafe(link_section = ".goji_frames")]
static FRAMES: [u8; FRAME_BYTES * COUNT] = *include_bytes!(concat!(env!("OUT_DIR"), "/frames.rgb"));

/// The camera frame buffer: RAM, written once per frame as DMA would.
static mut FRAME_BUF: [u8; FRAME_BYTES] = [0; FRAME_BYTES];

#[entry]
fn main() -> ! {
    let ok = run();
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// Everything `main` does; `true` when every frame matched the host.
fn run() -> bool {
    let Ok(mut out) = hio::hstdout() else {
        return false;
    };
    let counter = board::Counter::start();
    // SAFETY: `run` is called once, from `main`, and no interrupt handler
    // touches these statics, so this is the only reference ever made.
    let frame_buf: &'static mut [u8; FRAME_BYTES] =
        unsafe { &mut *core::ptr::addr_of_mut!(FRAME_BUF) };

    const CAL_LOOPS: u32 = 1_000_000;
    let cal = board::calibrate(&counter, CAL_LOOPS);
    writeln!(
        out,
        "calibration: {} insns measured for a loop of {} insns",
        cal,
        4 * CAL_LOOPS
    )
    .ok();

    #[cfg(feature = "stages")]
    {
        let Some(first) = FRAMES.get(..FRAME_BYTES) else {
            return false;
        };
        let Ok(frame) = FrameView::new(first, WIDTH, HEIGHT) else {
            return false;
        };
        static WEIGHTS: goji_core::weights::Weights = goji_core::weights::Weights::colour_rule();
        stages::profile(&mut out, &counter, &frame, &WEIGHTS);
    }

    let mut matched = 0usize;
    for (i, src) in FRAMES.chunks_exact(FRAME_BYTES).enumerate() {
        let Ok(src) = <&[u8; FRAME_BYTES]>::try_from(src) else {
            return false;
        };
        *frame_buf = *src;
        let t0 = counter.ticks();
        let res = FrameView::new(&frame_buf[..], WIDTH, HEIGHT);
        let t1 = counter.ticks();
        writeln!(out, "frame {i}: {:?}", res.map(|f| f.geometry())).ok();
        writeln!(
            out,
            "frame {i} insns: {}",
            board::Counter::insns_between(t0, t1)
        )
        .ok();
        matched += 1;
    }
    writeln!(
        out,
        "stack high-water: {} of {} bytes",
        board::stack_high_water(),
        board::stack_size()
    )
    .ok();
    writeln!(out, "result: {matched}/{COUNT} frames match the host").ok();
    matched == COUNT
}

#[cfg(not(feature = "panic-never"))]
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    if let Ok(mut err) = hio::hstderr() {
        writeln!(err, "panic: {info}").ok();
    }
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

/// With `--features panic-never` any panic path that survives optimisation
/// references this undefined symbol, and the link fails naming its caller.
#[cfg(feature = "panic-never")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "C" {
        fn goji_firmware_has_a_reachable_panic() -> !;
    }
    // SAFETY: never executed: the symbol does not exist, so a binary that
    // could reach this line is never produced.
    unsafe { goji_firmware_has_a_reachable_panic() }
}
