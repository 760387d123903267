//! `--features stages`: instruction counts per pipeline stage, by calling the
//! stage functions of goji-core directly on the first frame. Tells where the
//! time of a frame goes on the M7 (the budget build only times `detect`).

use core::fmt::Write;

use goji_core::net::{self, Subsample};
use goji_core::{FrameView, MAX_PIXELS, Mask, morph, otsu};

use crate::board::Counter;

/// Buffers of this profiling pass only (the `stages` build links against
/// the board's full RAM, so these do not count against the budget).
static mut GREY: [u8; MAX_PIXELS] = [0; MAX_PIXELS];

/// Prints one `stage NAME insns: N` line per stage.
pub fn profile(out: &mut impl Write, counter: &Counter, frame: &FrameView, weights: &goji_core::weights::Weights) {
    // SAFETY: called once, from `run`; nothing else refers to GREY.
    let grey: &'static mut [u8; MAX_PIXELS] = unsafe { &mut *core::ptr::addr_of_mut!(GREY) };
    let mut report = |name: &str, t0: u32, ok: bool| {
        let insns = Counter::insns_between(t0, counter.ticks());
        writeln!(out, "stage {name} insns: {insns}{}", if ok { "" } else { " (error)" }).ok();
    };

    let t = counter.ticks();
    let ok = net::segment(weights, frame, Subsample::Half, &mut grey[..]).is_ok();
    report("net-half", t, ok);

    let t = counter.ticks();
    let ok = net::segment(weights, frame, Subsample::Full, &mut grey[..]).is_ok();
    report("net-full", t, ok);

    let geometry = frame.geometry();
    let pixels = geometry.pixels().min(MAX_PIXELS);
    let t = counter.ticks();
    let hist = otsu::histogram(&grey[..pixels]);
    let o = otsu::otsu(&hist);
    let mut plant = Mask::new(geometry);
    let ok = otsu::threshold(&grey[..pixels], o.threshold, &mut plant).is_ok();
    report("otsu+threshold", t, ok);

    let mut tmp = Mask::new(geometry);
    let mut closed = Mask::new(geometry);
    let t = counter.ticks();
    let ok = morph::close(&plant, 8, &mut tmp, &mut closed).is_ok();
    report("close-r8", t, ok);
}
