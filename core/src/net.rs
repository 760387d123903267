//! Stage 1: the 27→27→1 sigmoid net in fixed point, per pixel and per frame.
//!
//! # Arithmetic (integers only, bit-exact on every target)
//!
//! 1. Inputs: the 27 bytes of [`neighbourhood`] plus a constant 255 in the
//!    bias lane, widened to a padded `[i16; LANES]`.
//! 2. Hidden unit `j`: `acc = Σ w1[j][k]·x[k]`, an `i16×i16→i32` dot product
//!    over 32 lanes, shaped for x86 `pmaddwd` and the Cortex-M7's `SMLAD`
//!    (LLVM uses `pmaddwd` today; on thumbv7em it still emits one `SMLABB`
//!    per product); `acc = z·255·2^shift1`.
//! 3. Hidden sigmoid by lookup: `i = round(acc / 2^(shift1 − SIG_STEP_BITS))`
//!    picks `round(32768·σ(i / (255·2^SIG_STEP_BITS)))` (capped at 32767)
//!    from a table built at compile time: a step of 1/510 in `z`, saturated
//!    from [`SIG_SATURATED`] (|z| ≈ 11.09) on, only its negative half stored.
//! 4. Output: `acc2 = Σ w2[j]·h[j] + b2·2^15` in `i64`.
//! 5. Grey: the number of compile-time thresholds `logit((g − ½)/255)`,
//!    g = 1..=255, that `acc2` reaches — exactly `round(255·σ(z2))` of the
//!    fixed-point `z2`, found by an 8-step branchless binary search.
//!
//! [`classify`] is the plain reference of these steps; [`segment`] runs the
//! same integers rearranged for speed (see `Kernel`): bytes stay bytes, the
//! index rounding rides in a padding lane, and six pixels share each pass
//! over the weights. Integer sums do not depend on order and cannot
//! overflow, so both give the same bits (tested per pixel).
//!
//! # Accuracy bound
//!
//! Against the float net it was quantised from (`f`, with
//! `Weights::quantise(f) == w`), [`classify`] satisfies
//! `|classify(w, x) − round(255·f.forward(x))| ≤ `[`Weights::error_bound`]
//! for every input. The bound follows from the weight rounding (½ LSB per
//! weight), the table step and Q15 rounding, and `σ' ≤ ¼`, summed worst-case
//! (see `error_bound`). For a net whose weights and biases all lie within ±1
//! it is 1; random nets with weights within ±4 get 2–4. Measured errors are
//! smaller: over random nets of scale 0.5–8 and random inputs the tests see
//! at most 1.
//!
//! # Speed and memory
//!
//! [`segment`] first drops hidden units that cannot matter (a zero output
//! weight) and folds constant ones (all input weights zero) into the output
//! bias, then runs one of two kernel paths over the live units, chosen by
//! target and both tested against [`classify`] on every host:
//!
//! - *wide* (x86-64 and other non-ARM targets): per pixel a 32-lane byte
//!   vector, `u8×i16→i32` dot products that LLVM turns into `pmaddwd`, six
//!   pixels per pass over the weights; about 2.6 KB of stack.
//!   Host instructions per 416×208 frame (callgrind, `cargo bench -p
//!   goji-core --bench net`): 76.1 M full / 19.6 M half with the built-in
//!   net (27 live units; 75.2 M / 19.4 M before unit skipping), 14.6 M full
//!   with the 2-unit colour rule. `-C target-cpu=x86-64-v3` is slower: LLVM
//!   then widens the dot products to `i32` lanes.
//! - *packed* (the Cortex-M7): inputs and weights as two `i16` lanes per
//!   `u32` word, so each word is one load and its halves feed
//!   `SMLABB`/`SMLATT`; rows converted once per frame row (no per-pixel
//!   gather), two units × two pixels per pass. About 39 KB of stack (each
//!   of the 3 window rows at both lane parities, for `MAX_WIDTH`). On the
//!   M7 (QEMU instruction count, built-in net) 219 M instructions per
//!   full frame and 62 M half (206 M and 58 M with the whole sigmoid
//!   table), against 312 M and 79 M for the wide path
//!   there. Safe Rust cannot reach `SMLAD` (two MACs per instruction):
//!   LLVM's ARM parallel-DSP pass only pairs single-use `i16` loads, at
//!   most 16 per basic block, which rules out sharing loaded weights
//!   across pixels; the inline-asm measurement is in
//!   `firmware-example/src/stages.rs`.

use crate::weights::{BIAS_LANE, HIDDEN, INPUTS, LANES, Weights};
use crate::{Error, FrameView, MAX_WIDTH};

/// Fractional bits of the hidden table's index beyond `1/255`: the table
/// step in `z` is `1 / (255·2^SIG_STEP_BITS)`.
pub const SIG_STEP_BITS: u32 = 1;
/// The first table index at which `σ` has saturated: `32768·σ(−m/510)`
/// rounds to 0 from here on, and `32768·σ(m/510)` to 32768, capped at 32767
/// (z ≈ 11.09), so clamping there loses nothing.
pub const SIG_SATURATED: u32 = 5657;
const SIG_LEN: usize = SIG_SATURATED as usize + 1;

/// `round(32768·σ(−m/510))` for `m = 0..=SIG_SATURATED`: the negative half of
/// the table, and through `σ(z) = 1 − σ(−z)` the positive half too (no entry
/// is a rounding tie; tested against `libm`). The Cortex-M7 looks up this
/// half alone: 11 KB less of the 128 KiB flash, which had run out, for about
/// 5 instructions more a lookup (and a table that fits a 16 KB D-cache).
static SIGMOID_NEG_Q15: [i16; SIG_LEN] = sigmoid_table();
/// The whole table, `round(32768·σ(j/510))` capped at 32767 for
/// `j = −SIG_SATURATED..=SIG_SATURATED` at index `j + SIG_SATURATED`, built
/// from the half: the host's lookup, one load after a clamp (the half cost
/// the host's net 21 % more instructions).
#[cfg_attr(target_arch = "arm", allow(dead_code))]
static SIGMOID_Q15: [i16; 2 * SIG_LEN - 1] = whole_table(&SIGMOID_NEG_Q15);
/// `round(2^31·logit((g + ½)/255))` for g = 0..=254: output grey `g + 1`
/// starts there.
static GREY_THRESHOLDS: [i64; 255] = grey_thresholds();

/// Input order (fixed, trainers rely on it): `k = ((dy+1)*3 + (dx+1))*3 + c`,
/// `dy, dx` in -1..=1, `c` = R, G, B; frame borders replicate the edge pixel.
/// Coordinates outside the frame clamp to it.
pub fn neighbourhood(frame: &FrameView, x: usize, y: usize) -> [u8; INPUTS] {
    let mut out = [0u8; INPUTS];
    let xs = [x.saturating_sub(1), x, x.saturating_add(1)];
    let ys = [y.saturating_sub(1), y, y.saturating_add(1)];
    let mut slots = out.chunks_exact_mut(3);
    for &py in &ys {
        for &px in &xs {
            if let Some(slot) = slots.next() {
                slot.copy_from_slice(&frame.pixel(px, py));
            }
        }
    }
    out
}

/// Scalar per-pixel reference: exactly the same bits as [`segment`] for that
/// pixel. 0 = soil … 255 = plant.
pub fn classify(weights: &Weights, inputs: &[u8; INPUTS]) -> u8 {
    let mut x = input_vector();
    for (d, &s) in x.iter_mut().zip(inputs) {
        *d = i16::from(s);
    }
    eval(weights, &x)
}

/// How [`segment`] samples the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Subsample {
    /// The net at every pixel.
    #[default]
    Full,
    /// The net at even `(x, y)`; each value fills its 2×2 block (a quarter
    /// of the work, for slow boards).
    Half,
}

/// Grey plant-likelihood image, row-major: `width*height` bytes of `grey`
/// written. `BufferTooSmall` if `grey` is shorter. A net trained on
/// exposure-normalised frames runs with the frame's gain applied
/// ([`crate::exposure`]).
pub fn segment(
    weights: &Weights,
    frame: &FrameView,
    sub: Subsample,
    grey: &mut [u8],
) -> Result<(), Error> {
    let needed = frame.geometry().pixels();
    let got = grey.len();
    let grey = grey
        .get_mut(..needed)
        .ok_or(Error::BufferTooSmall { needed, got })?;
    let normalised;
    let weights = if weights.normalises_exposure() {
        normalised =
            weights.normalised(crate::exposure::normalisation(frame, weights.input_mode()));
        &normalised
    } else {
        weights
    };
    let kernel = Kernel::new(weights);
    // The kernel each target runs; the others are tested on every host.
    #[cfg(target_arch = "arm")]
    let mut rows = packed::PackedRows::new(&kernel);
    #[cfg(not(target_arch = "arm"))]
    let mut rows = wide::WideRows::new(&kernel);
    run_rows(&kernel, &mut rows, frame, sub, grey);
    Ok(())
}

/// How a kernel path computes one output row: [`wide::WideRows`] (x86 and
/// other hosts: 32-lane vectors for `pmaddwd`) or [`packed::PackedRows`]
/// (the M7: packed `u32` words for `SMLABB`/`SMLATT`).
trait RowPath {
    /// Grey values of row `y` at columns `0, step, 2·step, …` into `out`.
    fn row(&mut self, kernel: &Kernel, frame: &FrameView, y: usize, step: usize, out: &mut [u8]);
}

/// The sampling of [`segment`] (`grey` already cut to the frame's pixels).
fn run_rows(
    kernel: &Kernel,
    rows: &mut impl RowPath,
    frame: &FrameView,
    sub: Subsample,
    grey: &mut [u8],
) {
    let w = frame.width();
    match sub {
        Subsample::Full => {
            // `max(1)`: w >= MIN_WIDTH already; this keeps the zero-size
            // panic of `chunks` out of the binary.
            for (y, out) in grey.chunks_exact_mut(w.max(1)).enumerate() {
                rows.row(kernel, frame, y, 1, out);
            }
        }
        Subsample::Half => {
            let mut samples = [0u8; MAX_WIDTH.div_ceil(2)];
            let samples = samples.get_mut(..w.div_ceil(2)).unwrap_or(&mut []);
            for (y2, pair) in grey.chunks_mut(2 * w.max(1)).enumerate() {
                rows.row(kernel, frame, 2 * y2, 2, samples);
                let (top, bottom) = pair.split_at_mut(w.min(pair.len()));
                for (block, &v) in top.chunks_mut(2).zip(samples.iter()) {
                    block.fill(v);
                }
                if bottom.len() == top.len() {
                    bottom.copy_from_slice(top);
                }
            }
        }
    }
}

/// Lanes of one frame row in a pixel's input: its 3 pixels' 9 bytes plus
/// one lane whose weight is zero, so a row is 5 whole `i16` pairs.
const ROW_LANES: usize = 10;
/// A converted row: the frame row widened to `i16` with its first and last
/// pixel repeated on either side (so border pixels need no special case),
/// plus one lane for the zero-weight lane of the last pixel.
const ROW_BUF: usize = 3 * (MAX_WIDTH + 2) + 1;
/// Hidden units that [`Kernel`] evaluates, padded to an even count.
const UNITS: usize = HIDDEN + 1;

/// One hidden unit as [`Kernel`] evaluates it.
#[derive(Clone, Copy)]
struct Unit {
    /// Weights per frame row `dy`: lane `3·dx + c`, lane 9 zero.
    w: [[i16; ROW_LANES]; 3],
    /// `255·b1 + 2^(drop-1)`: the bias and the index rounding, added once.
    c: i32,
    /// `b1` itself, for the wide path's bias lane.
    bias: i16,
    w2: i16,
}

const ZERO_UNIT: Unit = Unit {
    w: [[0; ROW_LANES]; 3],
    c: 0,
    bias: 0,
    w2: 0,
};

/// The net prepared for a frame: the live hidden units, for either kernel
/// path. Same integers as [`eval`] (the reference), rearranged for speed;
/// integer sums do not depend on their order, so the bits are the same
/// (tested per pixel, both paths): units with a zero output weight are
/// dropped, and units whose input weights are all zero (a constant
/// activation) are folded into the output bias.
struct Kernel {
    units: [Unit; UNITS],
    /// Live units.
    live: usize,
    /// `live` rounded up to even (a zero unit pads an odd count), for the
    /// paths that take units in pairs.
    n: usize,
    /// `b2·2^15` plus the constant units' `w2·h`.
    b2: i64,
    drop: u32,
    shift2: u8,
}

impl Kernel {
    fn new(weights: &Weights) -> Kernel {
        let drop = u32::from(weights.shift1).saturating_sub(SIG_STEP_BITS);
        let half = (1i32 << drop) >> 1;
        let mut units = [ZERO_UNIT; UNITS];
        let mut n = 0;
        let mut b2 = i64::from(weights.b2) << 15;
        for (row, &w2) in weights.w1.iter().zip(&weights.w2) {
            let (inputs, rest) = row.split_at(INPUTS.min(row.len()));
            let bias = rest.first().copied().unwrap_or(0);
            // |255·b1| < 2^23: no overflow.
            let c = 255 * i32::from(bias) + half;
            if w2 == 0 {
                continue;
            }
            if inputs.iter().all(|&v| v == 0) {
                b2 += i64::from(w2) * i64::from(sigmoid(c >> drop));
                continue;
            }
            let Some(u) = units.get_mut(n) else { break };
            for (dst, src) in u.w.iter_mut().zip(inputs.chunks_exact(9)) {
                for (d, &s) in dst.iter_mut().zip(src) {
                    *d = s;
                }
            }
            u.c = c;
            u.bias = bias;
            u.w2 = w2;
            n += 1;
        }
        Kernel {
            units,
            live: n,
            n: n + n % 2,
            b2,
            drop,
            shift2: weights.shift2,
        }
    }
}

/// Q15 sigmoid of a table index in steps of `1/(255·2^SIG_STEP_BITS)`:
/// `round(32768·σ(i/510))` capped at 32767, for any `i`. Both lookups are
/// compiled and tested on every target.
#[inline(always)]
fn sigmoid(i: i32) -> i16 {
    #[cfg(target_arch = "arm")]
    {
        sigmoid_half(i)
    }
    #[cfg(not(target_arch = "arm"))]
    {
        sigmoid_whole(i)
    }
}

/// [`sigmoid`] from the half table.
#[cfg_attr(not(target_arch = "arm"), allow(dead_code))]
#[inline(always)]
fn sigmoid_half(i: i32) -> i16 {
    // The positive side stops one entry short of saturation, where
    // 32768 − low is already the cap, 32767, so it needs no check of its own;
    // the bound is one the optimiser sees, so the lookup needs none either.
    let bound = SIG_SATURATED - 1 + ((i as u32) >> 31);
    let m = i.unsigned_abs().min(bound);
    let low = i32::from(SIGMOID_NEG_Q15.get(m as usize).copied().unwrap_or(0));
    (if i > 0 { 32768 - low } else { low }) as i16
}

/// [`sigmoid`] from the whole table.
#[cfg_attr(target_arch = "arm", allow(dead_code))]
#[inline(always)]
fn sigmoid_whole(i: i32) -> i16 {
    let r = SIG_SATURATED as i32;
    let j = i.clamp(-r, r) + r;
    SIGMOID_Q15.get(j as usize).copied().unwrap_or(0)
}

/// The host kernel path (x86-64 and anything not ARM); compiled (and tested)
/// on every target.
#[cfg_attr(target_arch = "arm", allow(dead_code))]
mod wide {
    use super::*;

    /// Lane of an input vector that carries the sigmoid index's rounding
    /// offset (a zero lane of the padded layout, so it costs nothing).
    const ROUND_LANE: usize = BIAS_LANE + 1;

    /// Pixels evaluated together: 6 was fastest on x86-64 (SSE2), where 6
    /// input vectors plus a weight row nearly fill the 16 registers.
    const GROUP: usize = 6;

    /// Inputs stay bytes (`u8×i16→i32` dot products over 32 lanes, which
    /// LLVM turns into `pmaddwd` on x86), gathered per pixel; the bias rides
    /// in [`BIAS_LANE`] (input 255) and the index rounding `+2^(drop-1)` in
    /// [`ROUND_LANE`] as `2^k · 2^(drop-1-k)`, exactly.
    pub(super) struct WideRows {
        /// Rows of the live units: 27 input weights, `b1`, the rounding weight.
        w1: [[i16; LANES]; UNITS],
        /// Input byte for [`ROUND_LANE`].
        round_input: u8,
    }

    impl WideRows {
        pub(super) fn new(kernel: &Kernel) -> WideRows {
            let drop = kernel.drop;
            // 2^(drop-1) = 2^k · 2^(drop-1-k), k <= 7 (u8 input), drop-1-k <= 14
            // (i16 weight): fine for drop <= 22, and shift1 <= 20 gives drop <= 19.
            let (round_input, round_weight) = match drop.checked_sub(1) {
                None => (0u8, 0i16),
                Some(e) => {
                    let k = e.min(7);
                    (1u8 << k, 1i16 << (e - k).min(14))
                }
            };
            let mut w1 = [[0i16; LANES]; UNITS];
            for (row, unit) in w1.iter_mut().zip(&kernel.units) {
                for (d, &s) in row
                    .chunks_exact_mut(9)
                    .zip(&unit.w)
                    .flat_map(|(d, s)| d.iter_mut().zip(s))
                {
                    *d = s;
                }
                if let Some(b) = row.get_mut(BIAS_LANE) {
                    *b = unit.bias;
                }
                if let Some(r) = row.get_mut(ROUND_LANE) {
                    *r = round_weight;
                }
            }
            WideRows { w1, round_input }
        }

        /// An input vector with the constant lanes set.
        fn inputs(&self) -> [u8; LANES] {
            let mut x = [0u8; LANES];
            if let Some(b) = x.get_mut(BIAS_LANE) {
                *b = 255;
            }
            if let Some(r) = x.get_mut(ROUND_LANE) {
                *r = self.round_input;
            }
            x
        }

        /// `GROUP` pixels at once: each weight row is loaded once for all,
        /// and their dependency chains interleave. Not inlined: inlined into
        /// `row`, LLVM scalarises the input arrays and loses the vector dot
        /// products.
        #[inline(never)]
        fn pixels(&self, kernel: &Kernel, xs: &[[u8; LANES]; GROUP]) -> [u8; GROUP] {
            let mut acc = [kernel.b2; GROUP];
            let n = kernel.live.min(UNITS);
            let rows = self.w1.get(..n).unwrap_or(&[]);
            for (row, unit) in rows.iter().zip(&kernel.units) {
                let w2 = i64::from(unit.w2);
                for (a, x) in acc.iter_mut().zip(xs) {
                    // |sum| < 2^28 + 2^21: no overflow.
                    let s = row
                        .iter()
                        .zip(x)
                        .map(|(&w, &b)| i32::from(w) * i32::from(b))
                        .fold(0i32, i32::wrapping_add);
                    *a += w2 * i64::from(sigmoid(s >> kernel.drop));
                }
            }
            acc.map(|a| grey_fast(a, kernel.shift2))
        }
    }

    impl RowPath for WideRows {
        fn row(
            &mut self,
            kernel: &Kernel,
            frame: &FrameView,
            y: usize,
            step: usize,
            out: &mut [u8],
        ) {
            let rows = window(frame, y);
            let w = frame.width();
            let mut x = [self.inputs(); GROUP];
            let n = out.len();
            let mut groups = out.chunks_exact_mut(GROUP);
            for (i, o) in groups.by_ref().enumerate() {
                for (p, xp) in x.iter_mut().enumerate() {
                    gather(&rows, step * (GROUP * i + p), w, xp);
                }
                o.copy_from_slice(&self.pixels(kernel, &x));
            }
            let rest = groups.into_remainder();
            if rest.is_empty() {
                return;
            }
            let first = n - rest.len();
            for (p, xp) in x.iter_mut().enumerate() {
                // Lanes past the row's end repeat its last sample.
                gather(&rows, step * (first + p).min(n.saturating_sub(1)), w, xp);
            }
            let g = self.pixels(kernel, &x);
            for (o, &v) in rest.iter_mut().zip(&g) {
                *o = v;
            }
        }
    }

    /// Rows `y-1, y, y+1` with the frame's top and bottom rows replicated.
    fn window<'a>(frame: &FrameView<'a>, y: usize) -> [&'a [u8]; 3] {
        [
            frame.row(y.saturating_sub(1)),
            frame.row(y),
            frame.row(y.saturating_add(1)),
        ]
    }

    /// Fills lanes 0..27 of `x` with pixel `px`'s neighbourhood from a 3-row
    /// window of a frame `w` pixels wide (same order as [`neighbourhood`]).
    #[inline(always)]
    fn gather(rows: &[&[u8]; 3], px: usize, w: usize, x: &mut [u8; LANES]) {
        if px >= 1 && px + 1 < w {
            // Interior: each row's three pixels are 9 contiguous bytes.
            let start = 3 * (px - 1);
            for (lanes, row) in x.chunks_exact_mut(9).zip(rows) {
                if let Some(src) = row.get(start..start + 9) {
                    lanes.copy_from_slice(src);
                }
            }
        } else {
            let cols = [px.saturating_sub(1), px, (px + 1).min(w.saturating_sub(1))];
            for (lanes, row) in x.chunks_exact_mut(9).zip(rows) {
                for (pix, &c) in lanes.chunks_exact_mut(3).zip(&cols) {
                    if let Some(src) = row.get(3 * c..3 * c + 3) {
                        pix.copy_from_slice(src);
                    }
                }
            }
        }
    }
}

/// The M7's kernel path; compiled (and tested) on every target.
#[cfg_attr(not(target_arch = "arm"), allow(dead_code))]
mod packed {
    use super::*;

    /// Pixels per pass over the weights (2 units each).
    const PGROUP: usize = 2;

    /// `u32` words per parity of a [`PackedRows`] row.
    const ROW_WORDS: usize = ROW_BUF.div_ceil(2) + 1;
    /// Words of one frame row in a pixel's input (its 10 lanes).
    const ROW_PAIRS: usize = ROW_LANES / 2;

    /// The M7's path: the same integers as [`wide::WideRows`],
    /// with inputs and weights stored as two `i16` lanes per `u32` word, so
    /// each word is one load and its halves feed `SMLABB`/`SMLATT` directly
    /// (LLVM's ARM patterns for `lo·lo` and `hi·hi` of packed halves; from
    /// `i16` arrays it loads every lane alone with `LDRSH`). A pixel's lanes
    /// start at an odd lane for odd `x`, so each row is kept at both parities:
    /// word `j` of parity `s` holds lanes `2j+s` and `2j+s+1`.
    pub(super) struct PackedRows {
        /// `[slot][parity][word]`, slot `y % 3` holding row `y` (each row
        /// converted once, however many windows use it).
        rows: [[[u32; ROW_WORDS]; 2]; 3],
        held: [usize; 3],
        /// `[unit][dy][pair]`: [`Unit::w`] packed.
        w: [[[u32; ROW_PAIRS]; 3]; UNITS],
    }

    impl PackedRows {
        pub(super) fn new(kernel: &Kernel) -> PackedRows {
            let mut w = [[[0u32; ROW_PAIRS]; 3]; UNITS];
            for (dst, unit) in w.iter_mut().zip(&kernel.units) {
                for (d, src) in dst.iter_mut().zip(&unit.w) {
                    for (word, &[lo, hi]) in d.iter_mut().zip(src.as_chunks::<2>().0) {
                        *word = pack(lo, hi);
                    }
                }
            }
            PackedRows {
                rows: [[[0; ROW_WORDS]; 2]; 3],
                held: [usize::MAX; 3],
                w,
            }
        }

        /// Converts rows `y-1, y, y+1` (replicated at the frame's top and
        /// bottom) as needed; returns their slots.
        fn window(&mut self, frame: &FrameView, y: usize) -> [usize; 3] {
            let last = frame.height().saturating_sub(1);
            let ys = [
                y.saturating_sub(1),
                y.min(last),
                y.saturating_add(1).min(last),
            ];
            for &r in &ys {
                let slot = r % 3;
                if let (Some(buf), Some(held)) = (self.rows.get_mut(slot), self.held.get_mut(slot))
                    && *held != r
                {
                    convert_packed(frame.row(r), buf);
                    *held = r;
                }
            }
            ys.map(|r| r % 3)
        }

        /// The 5 words of pixel `x`'s lanes in row slot `slot`.
        #[inline(always)]
        fn words(&self, slot: usize, x: usize) -> &[u32; ROW_PAIRS] {
            const ZERO: [u32; ROW_PAIRS] = [0; ROW_PAIRS];
            let lane = 3 * x;
            self.rows
                .get(slot)
                .and_then(|r| r.get(lane % 2))
                .and_then(|r| r.get(lane / 2..))
                .and_then(|s| s.first_chunk::<ROW_PAIRS>())
                .unwrap_or(&ZERO)
        }

        /// `PGROUP` pixels, two units at a time: each weight word is loaded
        /// once for both pixels, each input word once for both units.
        #[inline(never)]
        fn pixels(&self, kernel: &Kernel, xs: &[[&[u32; ROW_PAIRS]; 3]; PGROUP]) -> [u8; PGROUP] {
            let mut acc = [kernel.b2; PGROUP];
            let n = kernel.n.min(UNITS);
            let units = kernel.units.get(..n).unwrap_or(&[]);
            let weights = self.w.get(..n).unwrap_or(&[]);
            for ([ua, ub], [wa, wb]) in units
                .as_chunks::<2>()
                .0
                .iter()
                .zip(weights.as_chunks::<2>().0)
            {
                let mut sa = [ua.c; PGROUP];
                let mut sb = [ub.c; PGROUP];
                for (dy, (wa, wb)) in wa.iter().zip(wb).enumerate() {
                    for (p, x) in xs.iter().enumerate() {
                        let Some(x) = x.get(dy) else { continue };
                        let (Some(a), Some(b)) = (sa.get_mut(p), sb.get_mut(p)) else {
                            continue;
                        };
                        *a = a.wrapping_add(dot_words(wa, x));
                        *b = b.wrapping_add(dot_words(wb, x));
                    }
                }
                for (a, (&s_a, &s_b)) in acc.iter_mut().zip(sa.iter().zip(&sb)) {
                    *a += i64::from(ua.w2) * i64::from(sigmoid(s_a >> kernel.drop))
                        + i64::from(ub.w2) * i64::from(sigmoid(s_b >> kernel.drop));
                }
            }
            acc.map(|a| grey_fast(a, kernel.shift2))
        }
    }

    impl RowPath for PackedRows {
        fn row(
            &mut self,
            kernel: &Kernel,
            frame: &FrameView,
            y: usize,
            step: usize,
            out: &mut [u8],
        ) {
            let slots = self.window(frame, y);
            let n = out.len();
            let mut groups = out.chunks_exact_mut(PGROUP);
            let this = &*self;
            let inputs = |x: usize| slots.map(|s| this.words(s, x));
            for (i, o) in groups.by_ref().enumerate() {
                let xs = core::array::from_fn(|p| inputs(step * (PGROUP * i + p)));
                o.copy_from_slice(&this.pixels(kernel, &xs));
            }
            let rest = groups.into_remainder();
            if rest.is_empty() {
                return;
            }
            let first = n - rest.len();
            // Lanes past the row's end repeat its last sample.
            let xs = core::array::from_fn(|p| inputs(step * (first + p).min(n.saturating_sub(1))));
            let g = this.pixels(kernel, &xs);
            for (o, &v) in rest.iter_mut().zip(&g) {
                *o = v;
            }
        }
    }

    /// Two `i16` lanes in one word, `lo` in the low half.
    #[inline(always)]
    fn pack(lo: i16, hi: i16) -> u32 {
        u32::from(lo as u16) | (u32::from(hi as u16) << 16)
    }

    /// `Σ lo(w)·lo(x) + hi(w)·hi(x)` over packed words. Cannot overflow:
    /// inputs are bytes, so |sum| < 10·32768·255 < 2^27.
    #[inline(always)]
    fn dot_words(w: &[u32; ROW_PAIRS], x: &[u32; ROW_PAIRS]) -> i32 {
        w.iter().zip(x).fold(0i32, |acc, (&w, &x)| {
            let lo = i32::from(w as i16).wrapping_mul(i32::from(x as i16));
            let hi = i32::from((w >> 16) as i16).wrapping_mul(i32::from((x >> 16) as i16));
            acc.wrapping_add(lo).wrapping_add(hi)
        })
    }

    /// Widens an RGB row (first pixel, the row, last pixel: border pixels
    /// need no special case) into both parities of packed words. Words past
    /// it keep what they held (zero or bytes of an earlier row): only
    /// zero-weight lanes read them.
    fn convert_packed(row: &[u8], buf: &mut [[u32; ROW_WORDS]; 2]) {
        let edge_l = row.get(..3).unwrap_or(&[]);
        let edge_r = row.get(row.len().saturating_sub(3)..).unwrap_or(&[]);
        let used = (row.len() + 6).div_ceil(2) + 1;
        for (s, words) in buf.iter_mut().enumerate() {
            let mut lanes = edge_l
                .iter()
                .chain(row)
                .chain(edge_r)
                .skip(s)
                .map(|&b| u32::from(b));
            for word in words.iter_mut().take(used) {
                let lo = lanes.next().unwrap_or(0);
                let hi = lanes.next().unwrap_or(0);
                *word = lo | (hi << 16);
            }
        }
    }
}

/// A padded input vector: zeros, and the constant 1.0 (255) the bias needs.
fn input_vector() -> [i16; LANES] {
    let mut x = [0i16; LANES];
    if let Some(b) = x.get_mut(BIAS_LANE) {
        *b = 255;
    }
    x
}

/// The reference arithmetic on one padded input vector ([`classify`]'s
/// path, written plainly); `Kernel` must match it bit for bit (tested).
#[inline(always)]
fn eval(weights: &Weights, x: &[i16; LANES]) -> u8 {
    let mut acc = [0i32; HIDDEN];
    for (a, row) in acc.iter_mut().zip(&weights.w1) {
        *a = dot(row, x);
    }
    // shift1 >= SIG_STEP_BITS is a Weights invariant.
    let drop = u32::from(weights.shift1).saturating_sub(SIG_STEP_BITS);
    let half = (1i32 << drop) >> 1;
    let mut acc2 = i64::from(weights.b2) << 15;
    for (&a, &w2) in acc.iter().zip(&weights.w2) {
        // |a| < 2^28, so neither the add nor the shift can overflow.
        acc2 += i64::from(w2) * i64::from(sigmoid((a + half) >> drop));
    }
    grey(acc2, weights.shift2)
}

/// `Σ a[k]·b[k]` over 32 lanes. Cannot overflow: one operand is a byte or
/// the bias constant (≤ 255), so |sum| ≤ 28·32768·255 < 2^28.
#[inline(always)]
fn dot(a: &[i16; LANES], b: &[i16; LANES]) -> i32 {
    a.iter()
        .zip(b)
        .map(|(&p, &q)| i32::from(p) * i32::from(q))
        .fold(0i32, i32::wrapping_add)
}

/// Output grey level of the accumulator `acc2 = z2·2^(shift2+15)`, by
/// binary search over the thresholds (the reference).
#[inline(always)]
fn grey(acc2: i64, shift2: u8) -> u8 {
    grey_search(grey_units(acc2, shift2))
}

/// The accumulator in the thresholds' 2^-31 units of `z2`; |acc2| < 2^36
/// and shift2 <= 16, so the result stays below 2^52.
#[inline(always)]
fn grey_units(acc2: i64, shift2: u8) -> i64 {
    acc2 << 16u8.saturating_sub(shift2)
}

/// Bucket width of the fast grey lookup: 2^-6 in `z2`. Thresholds are at
/// least 4/255 > 2^-6 apart (`logit' >= 4`), so a bucket holds at most one.
const GREY_BUCKET_SHIFT: u32 = 25;
/// Buckets below zero: bucket 0 starts at z2 = -6.40625, under the lowest
/// threshold (logit(0.5/255) ≈ -6.24).
const GREY_BUCKET_OFFSET: i64 = 410;
const GREY_BUCKETS: usize = 2 * GREY_BUCKET_OFFSET as usize;
/// Grey level at the start of each bucket: thresholds at or below it.
static GREY_START: [u8; GREY_BUCKETS] = grey_starts();

/// Same result as [`grey`] with one table step and one compare instead of
/// eight: the bucket's starting level, plus one if `v` passes the single
/// threshold the bucket can hold.
#[inline(always)]
fn grey_fast(acc2: i64, shift2: u8) -> u8 {
    let v = grey_units(acc2, shift2);
    let b = ((v >> GREY_BUCKET_SHIFT) + GREY_BUCKET_OFFSET).clamp(0, GREY_BUCKETS as i64 - 1);
    let start = GREY_START.get(b as usize).copied().unwrap_or(0);
    let next = GREY_THRESHOLDS
        .get(usize::from(start))
        .copied()
        .unwrap_or(i64::MAX);
    start + u8::from(v >= next)
}

#[inline(always)]
fn grey_search(v: i64) -> u8 {
    let mut g = 0usize;
    for step in [128usize, 64, 32, 16, 8, 4, 2, 1] {
        let t = GREY_THRESHOLDS
            .get(g + step - 1)
            .copied()
            .unwrap_or(i64::MAX);
        g += if v >= t { step } else { 0 };
    }
    g as u8
}

// --- compile-time tables (f64 arithmetic in const fn is IEEE-exact and
// deterministic; the tests check them against libm) ---

const LN2: f64 = core::f64::consts::LN_2;

/// e^x for |x| <= 40, to within a few ulp.
const fn exp_const(x: f64) -> f64 {
    // x = k·ln2 + r, |r| <= ln2/2; Cody–Waite split of ln2 keeps r exact.
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let kf = x / LN2;
    let k = if kf < 0.0 {
        (kf - 0.5) as i32
    } else {
        (kf + 0.5) as i32
    };
    let r = x - k as f64 * LN2_HI - k as f64 * LN2_LO;
    let mut sum = 1.0;
    let mut term = 1.0;
    let mut n = 1;
    while n <= 24 {
        term = term * r / n as f64;
        sum += term;
        n += 1;
    }
    let mut k = k;
    while k > 0 {
        sum *= 2.0;
        k -= 1;
    }
    while k < 0 {
        sum *= 0.5;
        k += 1;
    }
    sum
}

/// ln(y) for y > 0.
const fn ln_const(y: f64) -> f64 {
    let mut m = y;
    let mut e = 0i32;
    while m >= 2.0 {
        m *= 0.5;
        e += 1;
    }
    while m < 1.0 {
        m *= 2.0;
        e -= 1;
    }
    if m > core::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    // ln m = 2·atanh(t), t = (m-1)/(m+1), |t| <= 0.172.
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let mut power = t;
    let mut sum = 0.0;
    let mut n = 1;
    while n < 60 {
        sum += power / n as f64;
        power *= t2;
        n += 2;
    }
    e as f64 * LN2 + 2.0 * sum
}

const fn round_const(v: f64) -> i64 {
    if v < 0.0 {
        (v - 0.5) as i64
    } else {
        (v + 0.5) as i64
    }
}

const fn sigmoid_table() -> [i16; SIG_LEN] {
    let mut t = [0i16; SIG_LEN];
    let mut m = 0;
    while m < SIG_LEN {
        let z = -(m as f64) / (255.0 * (1u32 << SIG_STEP_BITS) as f64);
        // σ(z) <= ½ here, so q <= 16384.
        t[m] = round_const(32768.0 / (1.0 + exp_const(-z))) as i16;
        m += 1;
    }
    t
}

const fn whole_table(half: &[i16; SIG_LEN]) -> [i16; 2 * SIG_LEN - 1] {
    let mut t = [0i16; 2 * SIG_LEN - 1];
    let mut m = 0;
    while m < SIG_LEN {
        let low = half[m];
        t[SIG_LEN - 1 - m] = low;
        t[SIG_LEN - 1 + m] = if low == 0 { 32767 } else { 32768 - low as i32 } as i16;
        m += 1;
    }
    t
}

const fn grey_starts() -> [u8; GREY_BUCKETS] {
    let thresholds = grey_thresholds();
    let mut t = [0u8; GREY_BUCKETS];
    let mut b = 0;
    let mut g = 0;
    while b < GREY_BUCKETS {
        let start = (b as i64 - GREY_BUCKET_OFFSET) << GREY_BUCKET_SHIFT;
        while g < 255 && thresholds[g] <= start {
            g += 1;
        }
        t[b] = g as u8;
        b += 1;
    }
    t
}

const fn grey_thresholds() -> [i64; 255] {
    let mut t = [0i64; 255];
    let mut g = 0;
    while g < 255 {
        let p = (g as f64 + 0.5) / 255.0;
        t[g] = round_const(ln_const(p / (1.0 - p)) * 2_147_483_648.0);
        g += 1;
    }
    t
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::weights::FloatWeights;
    use crate::weights::tests::{TestRng, random_float_net};
    use proptest::prelude::*;
    use std::vec;
    use std::vec::Vec;

    fn float_grey(f: &FloatWeights, x: &[u8; INPUTS]) -> i32 {
        libm::roundf(255.0 * f.forward(x)) as i32
    }

    /// A `w×h` frame with `pad` bytes after each row, random pixels.
    fn random_frame(rng: &mut TestRng, w: usize, h: usize, pad: usize) -> Vec<u8> {
        let stride = 3 * w + pad;
        (0..stride * h).map(|_| rng.next_u64() as u8).collect()
    }

    #[test]
    fn const_exp_and_ln_match_libm() {
        let mut z = -30.0;
        while z <= 30.0 {
            let (a, b) = (exp_const(z), libm::exp(z));
            assert!(((a - b) / b).abs() < 1e-14, "exp({z}) = {a} vs {b}");
            let y = libm::exp(z);
            assert!((ln_const(y) - z).abs() < 1e-13, "ln({y})");
            z += 0.0137;
        }
    }

    #[test]
    fn sigmoid_matches_libm() {
        // Every index of the whole range, both halves, and past both ends.
        let r = SIG_SATURATED as i32;
        let mut last = i16::MIN;
        for i in -r - 50..=r + 50 {
            let z = f64::from(i) / 510.0;
            let exact = 32768.0 / (1.0 + libm::exp(-z));
            let want = libm::round(exact).min(32767.0) as i16;
            assert_eq!(sigmoid_half(i), want, "index {i}, half table");
            assert_eq!(sigmoid_whole(i), want, "index {i}, whole table");
            // No rounding ties, where σ(z) = 1 − σ(−z) would not carry over.
            assert!(
                (exact - libm::floor(exact) - 0.5).abs() > 1e-6,
                "tie at {i}"
            );
            assert!(sigmoid(i) >= last, "monotone at {i}");
            last = sigmoid(i);
        }
        // Saturated exactly from SIG_SATURATED on, so clamping there loses
        // nothing; and any index is taken.
        assert_eq!(SIGMOID_NEG_Q15[SIG_LEN - 1], 0);
        assert_eq!(SIGMOID_NEG_Q15[SIG_LEN - 2], 1);
        assert_eq!(sigmoid(0), 16384);
        for i in [i32::MIN, i32::MIN + 1, -1 << 20, -r - 1] {
            assert_eq!((sigmoid_half(i), sigmoid_whole(i)), (0, 0), "{i}");
        }
        for i in [r - 1, r, 1 << 20, i32::MAX] {
            assert_eq!((sigmoid_half(i), sigmoid_whole(i)), (32767, 32767), "{i}");
        }
    }

    #[test]
    fn grey_thresholds_match_libm_and_round_like_the_float() {
        for (g, &t) in GREY_THRESHOLDS.iter().enumerate() {
            let p = (g as f64 + 0.5) / 255.0;
            let want = libm::log(p / (1.0 - p)) * 2_147_483_648.0;
            assert!((t as f64 - want).abs() <= 1.0, "threshold {g}");
        }
        // grey() on exact z values equals round(255·σ(z)).
        for shift2 in [0u8, 7, 16] {
            let mut z = -8.0f64;
            while z < 8.0 {
                let acc2 = libm::round(z * f64::from(1u32 << (shift2 + 15))) as i64;
                let zq = acc2 as f64 / f64::from(1u32 << (shift2 + 15));
                let want = libm::round(255.0 / (1.0 + libm::exp(-zq))) as u8;
                assert_eq!(grey(acc2, shift2), want, "z = {zq}, shift2 = {shift2}");
                z += 0.00731;
            }
        }
        // The accumulator's extremes (|acc2| < 2^36) at both shift ends.
        for shift2 in [0, 16] {
            assert_eq!(grey(-(1 << 36), shift2), 0);
            assert_eq!(grey(1 << 36, shift2), 255);
        }
    }

    #[test]
    fn grey_fast_equals_the_binary_search() {
        // One threshold per bucket at most, as grey_fast assumes.
        for pair in GREY_THRESHOLDS.windows(2) {
            assert!(pair[1] - pair[0] > 1 << GREY_BUCKET_SHIFT);
        }
        assert!(GREY_THRESHOLDS[0] > -GREY_BUCKET_OFFSET << GREY_BUCKET_SHIFT);
        assert!(GREY_THRESHOLDS[254] < GREY_BUCKET_OFFSET << GREY_BUCKET_SHIFT);
        let mut values = std::vec![-(1i64 << 51), -1, 0, 1, 1 << 51];
        for &t in &GREY_THRESHOLDS {
            values.extend([t - 2, t - 1, t, t + 1, t + 2]);
        }
        for b in 0..=GREY_BUCKETS as i64 {
            let start = (b - GREY_BUCKET_OFFSET) << GREY_BUCKET_SHIFT;
            values.extend([start - 1, start, start + 1]);
        }
        let mut rng = TestRng(31);
        values.extend((0..100_000).map(|_| (rng.next_u64() as i64) >> 29));
        for &v in &values {
            // shift2 = 16: grey_units is the identity.
            assert_eq!(grey_fast(v, 16), grey(v, 16), "v = {v}");
        }
        for shift2 in [0u8, 5, 11] {
            for &v in &values {
                let acc2 = v >> 20;
                assert_eq!(grey_fast(acc2, shift2), grey(acc2, shift2), "acc2 = {acc2}");
            }
        }
    }

    #[test]
    fn neighbourhood_order_and_replicated_edges() {
        // 8×4 frame, pixel (x, y) = (x, y, 100 + x + 10·y).
        let mut buf = [0u8; 8 * 4 * 3];
        for y in 0..4 {
            for x in 0..8 {
                buf[3 * (8 * y + x)..][..3].copy_from_slice(&[
                    x as u8,
                    y as u8,
                    (100 + x + 10 * y) as u8,
                ]);
            }
        }
        let f = FrameView::new(&buf, 8, 4).unwrap();
        let px = |x: u8, y: u8| [x, y, 100 + x + 10 * y];
        let expect = |cols: [u8; 3], rows: [u8; 3]| {
            let mut e = [0u8; INPUTS];
            for (dy, &yy) in rows.iter().enumerate() {
                for (dx, &xx) in cols.iter().enumerate() {
                    e[(dy * 3 + dx) * 3..][..3].copy_from_slice(&px(xx, yy));
                }
            }
            e
        };
        assert_eq!(neighbourhood(&f, 3, 2), expect([2, 3, 4], [1, 2, 3]));
        assert_eq!(neighbourhood(&f, 0, 0), expect([0, 0, 1], [0, 0, 1]));
        assert_eq!(neighbourhood(&f, 7, 3), expect([6, 7, 7], [2, 3, 3]));
        assert_eq!(neighbourhood(&f, 99, 99), expect([7, 7, 7], [3, 3, 3]));
        // k = ((dy+1)*3 + (dx+1))*3 + c: the G of (dx, dy) = (1, -1) is k = 7.
        assert_eq!(neighbourhood(&f, 3, 2)[7], 1);
        assert_eq!(neighbourhood(&f, 3, 2)[6], 4);
    }

    #[test]
    fn error_bound_of_small_nets_is_one() {
        let mut rng = TestRng(11);
        for _ in 0..50 {
            let w = Weights::quantise(&random_float_net(&mut rng, 1.0)).unwrap();
            assert_eq!(w.error_bound(), 1, "shifts {} {}", w.shift1(), w.shift2());
        }
        // The worst net of that size: every weight at the top of the range.
        let mut f = FloatWeights::default();
        for v in f.w1.iter_mut().flatten().chain(&mut f.b1).chain(&mut f.w2) {
            *v = 0.999;
        }
        f.b2 = -0.999;
        assert_eq!(Weights::quantise(&f).unwrap().error_bound(), 1);
        let mut rng = TestRng(12);
        let bounds: Vec<u32> = (0..20)
            .map(|_| {
                Weights::quantise(&random_float_net(&mut rng, 4.0))
                    .unwrap()
                    .error_bound()
            })
            .collect();
        std::println!("error bounds at scale 4: {bounds:?}");
    }

    /// Typical error of random nets (deterministic seeds): much smaller than
    /// the worst case `error_bound`.
    #[test]
    fn typical_error_of_random_nets() {
        let mut rng = TestRng(2024);
        for scale in [0.5f32, 1.0, 2.0, 4.0, 8.0] {
            let mut hist = [0usize; 8];
            for _ in 0..40 {
                let f = random_float_net(&mut rng, scale);
                let w = Weights::quantise(&f).unwrap();
                for _ in 0..500 {
                    let mut x = [0u8; INPUTS];
                    for b in &mut x {
                        *b = rng.next_u64() as u8;
                    }
                    let e = (i32::from(classify(&w, &x)) - float_grey(&f, &x)).unsigned_abs();
                    hist[(e as usize).min(7)] += 1;
                }
            }
            std::println!("scale {scale}: |error| histogram {hist:?}");
            let worst = hist.iter().rposition(|&n| n > 0).unwrap_or(0);
            assert!(worst <= 1, "scale {scale}: {hist:?}");
        }
    }

    /// A normalised net: `segment` applies the frame's map (every pixel
    /// equals `classify` with the mapped weights), and the mapped fixed-point
    /// net stays within a level or two of the float net on mapped inputs, for
    /// gains from ¼ to 4 and offsets of either sign.
    #[test]
    fn a_normalised_net_runs_with_the_frames_map() {
        use crate::exposure::{Normalisation, normalisation};
        use crate::weights::InputMode;
        let mut rng = TestRng(31);
        for mode in [InputMode::Gain, InputMode::Affine] {
            for (i, scale) in [0.5f32, 1.0, 2.0].into_iter().enumerate() {
                let f = random_float_net(&mut rng, scale);
                let w = Weights::quantise(&f).unwrap().with_input_mode(mode);
                // Darker and flatter frames: bytes in base..=base + span.
                let (base, span) = [(0u64, 255u64), (0, 120), (90, 40)][i];
                let (fw, fh) = (23, 7);
                let data: Vec<u8> = (0..3 * fw * fh)
                    .map(|_| (base + rng.next_u64() % (span + 1)) as u8)
                    .collect();
                let frame = FrameView::new(&data, fw, fh).unwrap();
                let n = normalisation(&frame, mode);
                let mapped = w.normalised(n);
                let mut grey = vec![0u8; fw * fh];
                segment(&w, &frame, Subsample::Full, &mut grey).unwrap();
                for y in 0..fh {
                    for x in 0..fw {
                        let nb = neighbourhood(&frame, x, y);
                        assert_eq!(grey[y * fw + x], classify(&mapped, &nb), "({x}, {y})");
                    }
                }
                if span < 255 {
                    assert!(n.gain_q8 > crate::exposure::UNITY_Q8, "{n:?}");
                }
                // The affine map only ever lifts the dark end.
                if mode == InputMode::Gain || base > 0 {
                    assert_eq!(n.offset_q8, 0, "{n:?}");
                } else {
                    assert!(n.offset_q8 >= 0, "{n:?}");
                }
            }
        }
        for (gain_q8, offset_q8) in [
            (64u16, 0i32),
            (200, 4000),
            (256, 0),
            (700, -30_000),
            (1024, -9000),
        ] {
            let n = Normalisation { gain_q8, offset_q8 };
            let f = random_float_net(&mut rng, 1.0);
            let w = Weights::quantise(&f).unwrap();
            let scaled = w.normalised(n);
            for _ in 0..500 {
                let mut x = [0u8; INPUTS];
                for b in &mut x {
                    *b = (rng.next_u64() % 64) as u8;
                }
                let want = libm::roundf(255.0 * f.forward_normalised(&x, n.gain(), n.offset()));
                let e = (i32::from(classify(&scaled, &x)) - want as i32).abs();
                assert!(e <= 2, "{n:?}: error {e}");
            }
        }
    }

    #[test]
    fn saturation_matches_the_float_net() {
        let mut rng = TestRng(99);
        for b2 in [-40.0f32, 40.0] {
            let mut f = random_float_net(&mut rng, 30.0);
            f.b2 = b2 * 30.0;
            f.w2 = [0.5; HIDDEN];
            let w = Weights::quantise(&f).unwrap();
            for v in [0u8, 1, 128, 254, 255] {
                let x = [v; INPUTS];
                assert_eq!(
                    i32::from(classify(&w, &x)),
                    float_grey(&f, &x),
                    "b2 {b2} v {v}"
                );
            }
        }
        // Saturated hidden units: huge layer-1 weights, moderate output.
        let mut f = random_float_net(&mut rng, 1.0);
        for row in &mut f.w1 {
            for w in row.iter_mut() {
                *w *= 1000.0;
            }
        }
        let w = Weights::quantise(&f).unwrap();
        for v in [0u8, 255] {
            let x = [v; INPUTS];
            let e = (i32::from(classify(&w, &x)) - float_grey(&f, &x)).abs();
            assert!(e <= 1, "v {v}: error {e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// The stated bound, over random nets of many sizes and random inputs.
        #[test]
        fn fixed_point_stays_within_error_bound(
            seed in any::<u64>(),
            log_scale in -6.0f32..13.0,
            inputs in proptest::collection::vec(any::<[u8; INPUTS]>(), 16),
        ) {
            let f = random_float_net(&mut TestRng(seed), libm::exp2f(log_scale));
            let w = Weights::quantise(&f).unwrap();
            let bound = w.error_bound() as i32;
            for x in inputs.iter().chain(&[[0u8; INPUTS], [255u8; INPUTS]]) {
                let e = (i32::from(classify(&w, x)) - float_grey(&f, x)).abs();
                prop_assert!(e <= bound, "error {} > bound {}", e, bound);
            }
        }

        #[test]
        fn segment_equals_classify_per_pixel(
            seed in any::<u64>(),
            w in 8usize..40,
            h in 4usize..20,
            pad in 0usize..7,
            half in any::<bool>(),
        ) {
            let mut rng = TestRng(seed);
            let net = Weights::quantise(&random_float_net(&mut rng, 2.0)).unwrap();
            let buf = random_frame(&mut rng, w, h, pad);
            let frame = FrameView::with_stride(&buf, w, h, 3 * w + pad).unwrap();
            let sub = if half { Subsample::Half } else { Subsample::Full };
            let mut grey = vec![0xA5u8; w * h + 5];
            segment(&net, &frame, sub, &mut grey).unwrap();
            let [wide, packed] = both_paths(&net, &frame, sub);
            for y in 0..h {
                for x in 0..w {
                    let (sx, sy) = if half { (x & !1, y & !1) } else { (x, y) };
                    let want = classify(&net, &neighbourhood(&frame, sx, sy));
                    prop_assert_eq!(grey[y * w + x], want, "({}, {})", x, y);
                    prop_assert_eq!(wide[y * w + x], want, "i16 path ({}, {})", x, y);
                    prop_assert_eq!(packed[y * w + x], want, "packed path ({}, {})", x, y);
                }
            }
            prop_assert!(grey[w * h..].iter().all(|&b| b == 0xA5), "wrote past w*h");
        }

        /// Dropped (zero output weight) and folded (zero input weights)
        /// units change nothing, on both kernel paths.
        #[test]
        fn units_with_zero_weights_are_skipped_exactly(
            seed in any::<u64>(),
            zero_out in any::<u32>(),
            zero_in in any::<u32>(),
            half in any::<bool>(),
        ) {
            let mut rng = TestRng(seed);
            let mut f = random_float_net(&mut rng, 2.0);
            for j in 0..HIDDEN {
                if zero_out & (1 << j) != 0 {
                    f.w2[j] = 0.0;
                }
                if zero_in & (1 << j) != 0 {
                    f.w1[j] = [0.0; INPUTS];
                }
            }
            let net = Weights::quantise(&f).unwrap();
            let (w, h) = (19, 6);
            let buf = random_frame(&mut rng, w, h, 0);
            let frame = FrameView::new(&buf, w, h).unwrap();
            let sub = if half { Subsample::Half } else { Subsample::Full };
            for grey in both_paths(&net, &frame, sub) {
                for y in 0..h {
                    for x in 0..w {
                        let (sx, sy) = if half { (x & !1, y & !1) } else { (x, y) };
                        let want = classify(&net, &neighbourhood(&frame, sx, sy));
                        prop_assert_eq!(grey[y * w + x], want, "({}, {})", x, y);
                    }
                }
            }
        }
    }

    /// `segment`'s output through the `i16` path and the packed (M7) path,
    /// whichever this target uses by default.
    fn both_paths(net: &Weights, frame: &FrameView, sub: Subsample) -> [Vec<u8>; 2] {
        let kernel = Kernel::new(net);
        let n = frame.geometry().pixels();
        let mut wide = vec![0u8; n];
        run_rows(
            &kernel,
            &mut wide::WideRows::new(&kernel),
            frame,
            sub,
            &mut wide,
        );
        let mut packed = vec![0u8; n];
        let mut rows = packed::PackedRows::new(&kernel);
        run_rows(&kernel, &mut rows, frame, sub, &mut packed);
        [wide, packed]
    }

    #[test]
    fn grey_buffer_too_short_is_an_error() {
        let buf = [0u8; 9 * 5 * 3];
        let frame = FrameView::new(&buf, 9, 5).unwrap();
        let mut grey = [0u8; 44];
        for sub in [Subsample::Full, Subsample::Half] {
            assert_eq!(
                segment(&Weights::colour_rule(), &frame, sub, &mut grey),
                Err(Error::BufferTooSmall {
                    needed: 45,
                    got: 44
                })
            );
        }
    }

    /// Plant columns left and right (dark, light and yellow-green leaves),
    /// soil in the middle (grey, yellow-brown, dark), as in the paper's frames.
    #[test]
    fn colour_rule_separates_green_plants_from_grey_and_yellow_soil() {
        let (w, h) = (48, 12);
        let leaves = [[40, 110, 35], [120, 190, 70], [150, 185, 60], [70, 140, 60]];
        let soils = [
            [128, 128, 128],
            [190, 170, 110],
            [160, 140, 100],
            [60, 55, 50],
            [210, 200, 170],
        ];
        let mut buf = vec![0u8; 3 * w * h];
        let mut rng = TestRng(5);
        let mut truth = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                let plant = !(12..36).contains(&x);
                let r = rng.next_u64() as usize;
                let base = if plant { leaves[r % 4] } else { soils[r % 5] };
                for c in 0..3 {
                    // A little sensor noise, ±8.
                    let n = (rng.next_u64() % 17) as i32 - 8;
                    buf[3 * (y * w + x) + c] = (base[c] + n).clamp(0, 255) as u8;
                }
                truth[y * w + x] = plant;
            }
        }
        let frame = FrameView::new(&buf, w, h).unwrap();
        let mut grey = vec![0u8; w * h];
        segment(&Weights::colour_rule(), &frame, Subsample::Full, &mut grey).unwrap();
        for y in 0..h {
            for x in 0..w {
                // The columns next to the plant/soil edge see both classes.
                if (11..=12).contains(&x) || (35..=36).contains(&x) {
                    continue;
                }
                let g = grey[y * w + x];
                if truth[y * w + x] {
                    assert!(g >= 200, "plant ({x}, {y}) = {g}");
                } else {
                    assert!(g <= 40, "soil ({x}, {y}) = {g}");
                }
            }
        }
    }

    #[test]
    fn odd_sizes_fill_every_pixel() {
        let mut rng = TestRng(77);
        for (w, h) in [(9, 5), (8, 4), (13, 7), (416, 208)] {
            let buf = random_frame(&mut rng, w, h, 1);
            let frame = FrameView::with_stride(&buf, w, h, 3 * w + 1).unwrap();
            let net = Weights::quantise(&random_float_net(&mut rng, 3.0)).unwrap();
            let mut full = vec![0u8; w * h];
            let mut half = vec![0u8; w * h];
            segment(&net, &frame, Subsample::Full, &mut full).unwrap();
            segment(&net, &frame, Subsample::Half, &mut half).unwrap();
            // Half equals Full at even (x, y) and copies it into the block.
            for y in 0..h {
                for x in 0..w {
                    assert_eq!(
                        half[y * w + x],
                        full[(y & !1) * w + (x & !1)],
                        "{w}x{h} ({x}, {y})"
                    );
                }
            }
        }
    }
}
