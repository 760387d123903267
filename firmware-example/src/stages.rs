//! `--features stages`: instruction counts per pipeline stage, by calling the
//! stage functions of goji-core directly on the first frame. Tells where the
//! time of a frame goes on the M7 (the budget build only times `detect`).

use core::fmt::Write;

use goji_core::net::{self, Subsample};
use goji_core::pipeline::{DetectorConfig, Workspace};
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{FrameView, MAX_PIXELS, Mask, morph, otsu};

use crate::board::{self, Counter};
use crate::{run, scene};

/// Buffers of this profiling pass only (not part of the budget build).
static mut GREY: [u8; MAX_PIXELS] = [0; MAX_PIXELS];

/// Prints one `stage NAME insns: N` line per stage for frame 0 (`rgb`).
pub fn profile(
    out: &mut impl Write,
    counter: &Counter,
    ws: &mut Workspace,
    weights: &Weights,
    rgb: &[u8],
) {
    let config = &run::CONFIGS[0].1;
    let Ok(frame) = FrameView::new(rgb, scene::WIDTH, scene::HEIGHT) else {
        writeln!(out, "stage profiling: bad frame").ok();
        return;
    };
    // SAFETY: called once, from `run`; nothing else refers to GREY.
    let grey: &'static mut [u8; MAX_PIXELS] = unsafe { &mut *core::ptr::addr_of_mut!(GREY) };
    // Each stage starts on a freshly painted stack, so the high-water mark
    // printed after it is that stage's own (plus this function's frame).
    let mut report = |name: &str, t0: u32, ok: bool| {
        let insns = Counter::insns_between(t0, counter.ticks());
        let stack = board::stack_high_water();
        let note = if ok { "" } else { " (error)" };
        writeln!(out, "stage {name} insns: {insns} stack: {stack}{note}").ok();
        board::repaint_stack();
    };
    board::repaint_stack();
    // Subtract this from the stage figures: it is `profile`'s own frame
    // (three masks and the closures), scrubbed before any stage runs.
    report("(baseline)", counter.ticks(), true);

    let t = counter.ticks();
    let ok = net::segment(weights, &frame, Subsample::Half, &mut grey[..]).is_ok();
    report("net (half)", t, ok);

    let t = counter.ticks();
    let ok = net::segment(weights, &frame, Subsample::Full, &mut grey[..]).is_ok();
    report("net (full)", t, ok);

    let geometry = frame.geometry();
    let pixels = geometry.pixels().min(MAX_PIXELS);
    let t = counter.ticks();
    let o = otsu::otsu(&otsu::histogram(&grey[..pixels]));
    let mut plant = Mask::new(geometry);
    let ok = otsu::threshold(&grey[..pixels], o.threshold, &mut plant).is_ok();
    report("otsu+threshold", t, ok);

    let mut tmp = Mask::new(geometry);
    let mut closed = Mask::new(geometry);
    let t = counter.ticks();
    let ok = morph::close(&plant, config.closing_radius, &mut tmp, &mut closed).is_ok();
    report("close", t, ok);

    let t = counter.ticks();
    let stats = ws.segment_and_denoise(weights, &frame, config);
    report("net+otsu+denoise (full)", t, stats.is_ok());

    if let Ok(stats) = stats {
        let mut rng = SplitMix64::new(scene::seed(0));
        let t = counter.ticks();
        let ok = ws.fit(config, stats, &mut rng, None, None).is_ok();
        report("soil index+GA+line", t, ok);
    }

    let half = DetectorConfig {
        subsample: Subsample::Half,
        ..*config
    };
    let mut rng = SplitMix64::new(scene::seed(0));
    let t = counter.ticks();
    let ok = ws.detect(weights, &frame, &half, &mut rng, None).is_ok();
    report("detect (half-resolution net)", t, ok);

    kernels(out, counter, weights, rgb);
}

/// Layer 1 of the net (the 27 hidden dot products, 27 inputs + bias each,
/// 756 MACs per pixel) over the whole frame, in two alternative kernels
/// that pack two `i16` lanes per `u32`, as a measured basis for optimising
/// `goji_core::net` on the M7:
///
/// - `packed`: safe Rust, 4 hidden units per pass over the inputs; LLVM
///   turns each lane pair into `SMLABB` + `SMLATT` (1 MAC per instruction).
/// - `smlad`: the same loop with the dual 16-bit MAC `SMLAD` (2 MACs per
///   instruction) by inline assembly — what core cannot write itself
///   (`forbid(unsafe_code)`, and the intrinsic is unstable).
///
/// Both are checked against a plain scalar dot product on every pixel's
/// first hidden unit.
fn kernels(out: &mut impl Write, counter: &Counter, weights: &Weights, rgb: &[u8]) {
    const PAIRS: usize = 14;
    const UNITS: usize = 27;
    // Weights from the blob: w1 [27][27] at byte 16, b1 [27] at 1474.
    let blob = weights.to_blob();
    let le = |at: usize| -> i16 {
        match blob.get(at..at + 2) {
            Some(&[a, b]) => i16::from_le_bytes([a, b]),
            _ => 0,
        }
    };
    let mut w = [[0i16; 2 * PAIRS]; UNITS];
    for (j, row) in w.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate().take(27) {
            *v = le(16 + 2 * (27 * j + k));
        }
        if let Some(b) = row.get_mut(27) {
            *b = le(1474 + 2 * j);
        }
    }
    let pack = |lo: i16, hi: i16| u32::from(lo as u16) | (u32::from(hi as u16) << 16);
    // Transposed for `packed`: [block of 4 units][pair][unit in block].
    let mut wt = [[[0u32; 4]; PAIRS]; 7];
    // Row-major for `smlad`: [unit][pair].
    let mut wr = [[0u32; PAIRS]; UNITS];
    for (j, row) in w.iter().enumerate() {
        for (k, pair) in row.chunks_exact(2).enumerate() {
            let p = pack(pair[0], pair[1]);
            if let Some(slot) = wt
                .get_mut(j / 4)
                .and_then(|b| b.get_mut(k))
                .and_then(|u| u.get_mut(j % 4))
            {
                *slot = p;
            }
            if let Some(slot) = wr.get_mut(j).and_then(|r| r.get_mut(k)) {
                *slot = p;
            }
        }
    }

    let (width, height) = (scene::WIDTH, scene::HEIGHT);
    let row = |y: usize| rgb.get(3 * width * y..3 * width * (y + 1)).unwrap_or(&[]);
    // Interior pixels only (the kernels, not edge handling, are measured).
    let gather = |x: usize, y: usize, xs: &mut [u32; PAIRS]| {
        let mut bytes = [0u8; 28];
        for (dy, chunk) in bytes.chunks_exact_mut(9).enumerate() {
            if let Some(src) = row(y + dy - 1).get(3 * (x - 1)..3 * (x - 1) + 9) {
                chunk.copy_from_slice(src);
            }
        }
        if let Some(b) = bytes.get_mut(27) {
            *b = 255;
        }
        for (d, pair) in xs.iter_mut().zip(bytes.chunks_exact(2)) {
            *d = u32::from(pair[0]) | (u32::from(pair[1]) << 16);
        }
        bytes
    };

    let mut sink = 0i32;
    let t = counter.ticks();
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let mut xs = [0u32; PAIRS];
            gather(x, y, &mut xs);
            sink = sink.wrapping_add(fold(&layer1_packed(&wt, &xs)));
        }
    }
    let insns = Counter::insns_between(t, counter.ticks());
    writeln!(
        out,
        "stage layer-1 kernel packed (safe Rust) insns: {insns}"
    )
    .ok();

    let t = counter.ticks();
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let mut xs = [0u32; PAIRS];
            gather(x, y, &mut xs);
            sink = sink.wrapping_add(fold(&layer1_smlad(&wr, &xs)));
        }
    }
    let insns = Counter::insns_between(t, counter.ticks());
    writeln!(out, "stage layer-1 kernel SMLAD (asm) insns: {insns}").ok();

    let t = counter.ticks();
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let mut xs = [0u32; PAIRS];
            let bytes = gather(x, y, &mut xs);
            let mut acc = [0i32; UNITS];
            for (a, wj) in acc.iter_mut().zip(&w) {
                *a = reference(wj, &bytes);
            }
            sink = sink.wrapping_add(fold(&acc));
        }
    }
    let insns = Counter::insns_between(t, counter.ticks());
    writeln!(out, "stage layer-1 kernel scalar i16 insns: {insns}").ok();

    // Untimed: both kernels equal the scalar reference on every pixel.
    let mut bad = 0u32;
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let mut xs = [0u32; PAIRS];
            let bytes = gather(x, y, &mut xs);
            let mut acc = [0i32; UNITS];
            for (a, wj) in acc.iter_mut().zip(&w) {
                *a = reference(wj, &bytes);
            }
            if layer1_packed(&wt, &xs) != acc || layer1_smlad(&wr, &xs) != acc {
                bad += 1;
            }
        }
    }
    writeln!(
        out,
        "stage layer-1 kernels vs scalar: {bad} mismatching pixels ({sink})"
    )
    .ok();
}

fn fold(acc: &[i32; 27]) -> i32 {
    acc.iter().fold(0, |s, &a| s ^ a)
}

#[inline(never)]
fn layer1_packed(wt: &[[[u32; 4]; 14]; 7], xs: &[u32; 14]) -> [i32; 27] {
    let mut out = [0i32; 27];
    for (blk, o) in wt.iter().zip(out.chunks_mut(4)) {
        let mut acc = [0i32; 4];
        for (wk, &xk) in blk.iter().zip(xs) {
            for (a, &wv) in acc.iter_mut().zip(wk) {
                *a = a
                    .wrapping_add(i32::from(wv as i16) * i32::from(xk as i16))
                    .wrapping_add(i32::from((wv >> 16) as i16) * i32::from((xk >> 16) as i16));
            }
        }
        for (d, s) in o.iter_mut().zip(acc) {
            *d = s;
        }
    }
    out
}

#[inline(never)]
fn layer1_smlad(wr: &[[u32; 14]; 27], xs: &[u32; 14]) -> [i32; 27] {
    let mut out = [0i32; 27];
    for (o, wj) in out.iter_mut().zip(wr) {
        let mut acc = 0i32;
        for (&a, &b) in wj.iter().zip(xs) {
            // SAFETY: SMLAD is a pure register operation.
            unsafe {
                core::arch::asm!(
                    "smlad {acc}, {a}, {b}, {acc}",
                    acc = inout(reg) acc, a = in(reg) a, b = in(reg) b,
                    options(pure, nomem, nostack),
                );
            }
        }
        *o = acc;
    }
    out
}

/// Plain scalar dot product: the obvious reference for one hidden unit.
fn reference(w: &[i16; 28], bytes: &[u8; 28]) -> i32 {
    w.iter()
        .zip(bytes)
        .map(|(&a, &b)| i32::from(a) * i32::from(b))
        .sum()
}

/// Frame `index` split in its two halves: segmentation + noise removal, and
/// the template fit (soil index, GA, line), whose cost varies by frame.
pub fn split(
    out: &mut impl Write,
    counter: &Counter,
    ws: &mut Workspace,
    weights: &Weights,
    rgb: &[u8],
    index: usize,
) {
    let config = &run::CONFIGS[0].1;
    let Ok(frame) = FrameView::new(rgb, scene::WIDTH, scene::HEIGHT) else {
        return;
    };
    let t = counter.ticks();
    let stats = ws.segment_and_denoise(weights, &frame, config);
    let seg = Counter::insns_between(t, counter.ticks());
    let Ok(stats) = stats else {
        writeln!(out, "stage split frame {index}: segment error").ok();
        return;
    };
    let mut rng = SplitMix64::new(scene::seed(index));
    let t = counter.ticks();
    let fit = ws.fit(config, stats, &mut rng, None, None);
    let fit_insns = Counter::insns_between(t, counter.ticks());
    let gens = fit.map(|d| d.generations).unwrap_or(0);
    writeln!(
        out,
        "stage split frame {index}: net+otsu+denoise {seg} insns, fit {fit_insns} insns ({gens} generations)"
    )
    .ok();
}
