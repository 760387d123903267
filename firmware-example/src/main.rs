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

/// Frame geometry, count and seeds, shared with the host renderer (whose
/// `render` is unused here and dropped by the linker).
#[path = "../frames/scene.rs"]
#[allow(dead_code)]
mod scene;

/// The detector call, shared with `build.rs` and the host test.
#[path = "../frames/run.rs"]
mod run;

use goji_core::pipeline::Workspace;
use scene::{COUNT, FRAME_BYTES};

/// The test frames, in their own linker region (see `memory.x`): on a
/// real board they do not exist, so they stay out of the flash budget.
#[unsafe(link_section = ".goji_frames")]
static FRAMES: [u8; FRAME_BYTES * COUNT] = *include_bytes!(concat!(env!("OUT_DIR"), "/frames.rgb"));

/// The host's canonical detection line for each frame and configuration
/// (`run::CONFIGS`), from `build.rs`.
static EXPECTED: [[&str; run::CONFIGS.len()]; COUNT] =
    include!(concat!(env!("OUT_DIR"), "/expected.rs"));

/// The camera frame buffer: RAM, written once per frame as DMA would.
static mut FRAME_BUF: [u8; FRAME_BYTES] = [0; FRAME_BYTES];

/// Every buffer of the detector, in `.bss`.
static mut WORKSPACE: Workspace = Workspace::new();

#[entry]
fn main() -> ! {
    let ok = run();
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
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
    // touches these statics, so these are the only references ever made.
    let (frame_buf, ws): (&'static mut [u8; FRAME_BYTES], &'static mut Workspace) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(FRAME_BUF),
            &mut *core::ptr::addr_of_mut!(WORKSPACE),
        )
    };

    const CAL_LOOPS: u32 = 1_000_000;
    let cal = board::calibrate(&counter, CAL_LOOPS);
    writeln!(
        out,
        "calibration: {} insns measured for a loop of {} insns",
        cal,
        4 * CAL_LOOPS
    )
    .ok();
    writeln!(out, "workspace bytes: {}", Workspace::BYTES).ok();
    writeln!(out, "frame buffer bytes: {FRAME_BYTES}").ok();

    let weights = run::weights();

    #[cfg(feature = "stages")]
    if let Some(first) = FRAMES.get(..FRAME_BYTES) {
        stages::profile(&mut out, &counter, ws, &weights, first);
        for (i, rgb) in FRAMES.chunks_exact(FRAME_BYTES).enumerate() {
            stages::split(&mut out, &counter, ws, &weights, rgb, i);
        }
    }

    let mut matched = 0usize;
    let mut line: heapless::String<512> = heapless::String::new();
    for (i, (src, expected)) in FRAMES.chunks_exact(FRAME_BYTES).zip(&EXPECTED).enumerate() {
        let Ok(src) = <&[u8; FRAME_BYTES]>::try_from(src) else {
            return false;
        };
        for ((name, config), &host) in run::CONFIGS.iter().zip(expected) {
            // What a camera DMA would do; not part of the measured time.
            *frame_buf = *src;
            let t0 = counter.ticks();
            let result = run::detect(ws, &weights, config, &frame_buf[..], i);
            let t1 = counter.ticks();
            line.clear();
            // A line longer than the buffer is cut short and then mismatches.
            let _ = match result {
                Ok(d) => write!(line, "{d}"),
                Err(e) => write!(line, "error: {e}"),
            };
            writeln!(out, "frame {i} {name}: {line}").ok();
            if host == line.as_str() {
                matched += 1;
            } else {
                writeln!(out, "frame {i} {name} MISMATCH; host: {host}").ok();
            }
            writeln!(
                out,
                "frame {i} {name} insns: {}",
                board::Counter::insns_between(t0, t1)
            )
            .ok();
        }
    }
    writeln!(
        out,
        "stack high-water: {} of {} bytes",
        board::stack_high_water(),
        board::stack_size()
    )
    .ok();
    let runs = COUNT * run::CONFIGS.len();
    writeln!(out, "result: {matched}/{runs} runs match the host").ok();
    matched == runs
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
