//! The detector allocates nothing: a counting global allocator sees zero
//! allocations during whole detections (DEFAULT, PAPER and DRIVING
//! configurations, good and bad frames).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{DetectorConfig, FrameView, HEIGHT, WIDTH, Workspace};
use goji_tests::corridor_frame;

struct Counting;

thread_local! {
    // Per thread: the test harness's own thread may allocate while this test
    // runs (a global count failed CI once with 4 such allocations).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// This thread's allocations so far.
fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn count() {
    // `try_with`, so that the allocator can never panic.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

#[allow(unsafe_code)]
// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_whole_detection_allocates_nothing() {
    let frames = [
        corridor_frame((180.0, 236.0), (60.0, 356.0), 1),
        vec![128u8; WIDTH * HEIGHT * 3],
        (0..WIDTH * HEIGHT * 3)
            .map(|i| (i * 31 % 256) as u8)
            .collect(),
    ];
    let weights = Weights::colour_rule();
    let mut ws = Box::new(Workspace::new());
    let configs = [
        DetectorConfig::DEFAULT,
        DetectorConfig::PAPER,
        DetectorConfig::DRIVING,
    ];
    let mut results = Vec::with_capacity(frames.len() * configs.len());
    let before = allocations();
    for data in &frames {
        for cfg in &configs {
            let frame = FrameView::new(data, WIDTH, HEIGHT).expect("frame");
            let mut rng = SplitMix64::new(5);
            let warm = results
                .last()
                .and_then(|d: &Result<goji_core::Detection, _>| d.as_ref().ok().map(|d| d.octagon));
            results.push(ws.detect(&weights, &frame, cfg, &mut rng, warm.as_ref()));
        }
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during detection");
    assert!(results.iter().all(Result::is_ok), "{results:?}");
    // The allocator does count: this must register.
    let v = std::hint::black_box(vec![1u8; 10]);
    assert!(allocations() > after);
    drop(v);
}
