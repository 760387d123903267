//! Stage 3a: the octagon template (paper Eqs. 6–14) and its IoU with the
//! soil mask (Eq. 15), computed per row in O(height).
//!
//! The GA evaluates ~12,500 templates per frame, so the template is never
//! drawn: [`SoilIndex`] keeps, for every row, its soil runs `[start, end)`
//! when there are at most two (one is the usual case after denoising; a
//! branch or a gap in a shrub row makes two), and the mask's words for the
//! other rows. [`iou`] walks the rows once per band, each boundary column
//! stepped in a 32-bit accumulator (one add and one shift per row, no
//! division; exact by a bound checked for every valid geometry), in
//! branch-free `i16` lanes that vectorise, and adds the rare rows of three or
//! more runs with popcounts. For the GA, a memo of per-band boundary
//! sums (`SegmentCache`) skips the sides a child shares with earlier
//! individuals. [`iou_by_raster`] is the slow per-pixel definition both are
//! tested against (proptest, exact equality).
//!
//! Geometry: column x in `0..W`, row y in `0..H`, top to bottom. Vertex rows
//! are `0, (H−1)/3, 2(H−1)/3, H−1`, kept in exact thirds for any height.
//! A boundary column is the linear interpolation between two vertices,
//! rounded half up (every value is ≥ 0 for in-image parameters; for others
//! "half up" means `floor(v + ½)`). The template row holds the pixels
//! strictly between the left and the right boundary column.

use crate::frame::Geometry;
use crate::mask::{MASK_WORDS, Mask};
use crate::{MAX_HEIGHT, MAX_WIDTH};

/// Fractional bits of octagon parameters: they live in 1/64 px so the GA
/// can move a vertex by less than a pixel.
pub const FRAC_BITS: u32 = 6;
/// One pixel in octagon units.
pub const ONE_PX: i32 = 1 << FRAC_BITS;

/// The paper's octagon ABCDEFGH as its eight column parameters x1…x8, in
/// 1/64 px (`x[0]` is x1):
/// A=(x1,0) B=(x2,0) C=(x3,r1) D=(x4,r2) E=(x5,bottom) F=(x6,bottom)
/// G=(x7,r2) H=(x8,r1). Left boundary A–H–G–F, right boundary B–C–D–E.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Octagon {
    pub x: [i32; 8],
}

/// (from, to) parameter indices of the left boundary in bands 0, 1, 2
/// (the row loops spell the same pairs out, in `fast_sums`).
const LEFT: [(usize, usize); 3] = [(0, 7), (7, 6), (6, 5)];
/// (from, to) parameter indices of the right boundary in bands 0, 1, 2.
const RIGHT: [(usize, usize); 3] = [(1, 2), (2, 3), (3, 4)];

/// `floor(v / 64 + ½)` for a Q6 value: the paper's pixel rounding.
fn round_q6(v: i64) -> i64 {
    (2 * v + i64::from(ONE_PX)).div_euclid(2 * i64::from(ONE_PX))
}

fn saturate(v: i64) -> i32 {
    v.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// Band of row `y` for `h1 = H − 1 ≥ 1`: 0 while `3y ≤ h1`, 1 while
/// `3y ≤ 2·h1`, else 2. Shared integer vertex rows go to the upper band; both
/// bands' formulas agree there.
fn band_of(y: i64, h1: i64) -> usize {
    let t = 3 * y;
    if t <= h1 {
        0
    } else if t <= 2 * h1 {
        1
    } else {
        2
    }
}

impl Octagon {
    /// An octagon from whole-pixel parameters (saturating).
    pub const fn from_px(x: [i32; 8]) -> Self {
        let mut q = [0i32; 8];
        let mut i = 0;
        while i < 8 {
            q[i] = x[i].saturating_mul(ONE_PX);
            i += 1;
        }
        Octagon { x: q }
    }

    /// The parameters rounded to whole pixels, for display.
    pub fn to_px(&self) -> [i32; 8] {
        self.x.map(|v| saturate(round_q6(i64::from(v))))
    }

    /// `(left, right)` boundary columns of row `y` of a `height`-row image;
    /// the template row is `left < x < right`. Rows outside the image give
    /// an empty `(0, 0)`, and so does every row of a height above 65,536 (no
    /// geometry is that tall; the cap keeps the arithmetic exact). A one-row
    /// image uses the top chord.
    ///
    /// This is the reference definition; [`iou`] computes the same numbers
    /// incrementally.
    pub fn bounds(&self, y: usize, height: usize) -> (i32, i32) {
        if y >= height || height > 1 << 16 {
            return (0, 0);
        }
        let x = self.x.map(i64::from);
        if height < 2 {
            return (saturate(round_q6(x[0])), saturate(round_q6(x[1])));
        }
        // i32 parameters, heights ≤ 2^16: every product below fits an i64.
        let h1 = (height - 1) as i64;
        let y = y as i64;
        let k = band_of(y, h1);
        let (la, lb) = LEFT[k];
        let (ra, rb) = RIGHT[k];
        let t = 3 * y - k as i64 * h1;
        let one = i64::from(ONE_PX);
        let edge = |a: i64, b: i64| {
            // v = a + t(b − a)/h1 in Q6; round(v/64) = floor((2N + 64·h1) / (128·h1)).
            let n = a * h1 + t * (b - a);
            saturate((2 * n + one * h1).div_euclid(2 * one * h1))
        };
        (edge(x[la], x[lb]), edge(x[ra], x[rb]))
    }

    /// Whether pixel `(x, y)` is inside the template: `left < x < right`.
    pub fn contains(&self, x: usize, y: usize, height: usize) -> bool {
        let (l, r) = self.bounds(y, height);
        let x = x as i64;
        i64::from(l) < x && x < i64::from(r)
    }

    /// Whether this octagon could be a soil corridor in `geometry`: every
    /// parameter lies in `[0, W−1]` px, and at each vertex row the right
    /// vertex is at least 2 px right of the left one. The 2 px make every
    /// template row hold at least one pixel (rounding keeps a ≥ 2 px gap ≥ 2
    /// columns), so a plausible octagon never pinches or crosses itself.
    pub fn is_plausible(&self, geometry: Geometry) -> bool {
        let hi = (geometry.width() as i32 - 1) * ONE_PX;
        let inside = self.x.iter().all(|&v| (0..=hi).contains(&v));
        let chords = [(0, 1), (7, 2), (6, 3), (5, 4)];
        inside
            && chords.iter().all(|&(l, r)| {
                let (l, r) = (self.x.get(l).copied(), self.x.get(r).copied());
                matches!((l, r), (Some(l), Some(r)) if r - l >= 2 * ONE_PX)
            })
    }

    /// Draws the template into `mask` (cleared first; its geometry is kept).
    /// Per pixel and slow: for viewers, fixtures and tests, never for fitness.
    pub fn rasterise(&self, mask: &mut Mask) {
        let g = mask.geometry();
        mask.reset(g);
        for y in 0..g.height() {
            let (l, r) = self.bounds(y, g.height());
            let from = (i64::from(l) + 1).clamp(0, g.width() as i64) as usize;
            let to = i64::from(r).clamp(0, g.width() as i64) as usize;
            for x in from..to {
                mask.set(x, y, true);
            }
        }
    }
}

/// Intersection and union pixel counts of a template with the soil mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fitness {
    pub inter: u32,
    pub union: u32,
}

impl Fitness {
    /// IoU × 65536, rounded down; 0 when the union is empty.
    pub fn q16(&self) -> u32 {
        if self.union == 0 {
            return 0;
        }
        let q = (u64::from(self.inter) << 16) / u64::from(self.union);
        q.min(1 << 16) as u32
    }

    /// Exact comparison of the two IoUs (cross-multiplied, no rounding);
    /// an empty union counts as IoU 0.
    pub fn cmp_iou(&self, other: &Fitness) -> core::cmp::Ordering {
        let a = if self.union == 0 { 0 } else { self.inter };
        let b = if other.union == 0 { 0 } else { other.inter };
        let (ua, ub) = (u64::from(self.union.max(1)), u64::from(other.union.max(1)));
        (u64::from(a) * ub).cmp(&(u64::from(b) * ua))
    }

    /// IoU as a float, for hosts and reports.
    pub fn as_f32(&self) -> f32 {
        if self.union == 0 {
            0.0
        } else {
            self.inter as f32 / self.union as f32
        }
    }
}

/// Fractional bits of the boundary reciprocal. A boundary is
/// `floor(M / D)` with `D = 128·(H−1)` and `M < 2^27` (`2·65472·511 +
/// 64·511`); with `c = ceil(2^44 / D)`, `floor(M·c / 2^44)` is exact because
/// `M·D < 2^44` (Lemire, Kaser & Kurz 2019, "Faster remainder by direct
/// computation", Thm. 1), and `M·c < 2^63`.
const RECIP_SHIFT: u32 = 44;

/// Rows of `MAX_HEIGHT` as bits of `u64` words (flags of rows with three or
/// more soil runs: "multi-run" rows below).
const ROW_FLAG_WORDS: usize = MAX_HEIGHT.div_ceil(64);
/// Rows per block of the row loops: eight `i16` lanes, one SSE2/NEON
/// register. Bands padded to whole blocks vectorise without a scalar tail.
const BLOCK: usize = 8;
/// Row slots: each band's rows padded to whole blocks.
const ROW_SLOTS: usize = MAX_HEIGHT + 3 * BLOCK;

/// What [`iou`] needs to know about a soil mask, built once per frame.
///
/// Size: the mask's words (11,648 B) + five `i16` per row slot (two runs'
/// start and end, a live-row mask: 5 × 1,072 B) + 64 B of flags for rows of
/// three or more runs + a small header = 16,152 bytes at MAX_HEIGHT 416 (`size_of::<SoilIndex>()`
/// is tested). The words cannot be dropped: an exact count for *any* mask
/// needs its 86,528 bits, so no index under ~10.6 KiB can be exact; rows of
/// one or two runs never touch them.
#[derive(Clone)]
pub struct SoilIndex {
    geometry: Geometry,
    soil_total: u32,
    /// `[start, end)` row ranges of the three bands.
    bands: [(u16, u16); 3],
    /// `ceil(2^RECIP_SHIFT / (128·(H−1)))`.
    recip: u64,
    /// Fractional bits K of the 32-bit row accumulators (see
    /// [`narrow_shift`]); 0 if this geometry had no exact K (then [`iou`]
    /// takes the per-row reference path; no valid geometry does, tested).
    narrow: u32,
    /// First row slot of each band (a multiple of [`BLOCK`]); row y of band
    /// k sits in slot `slot0[k] + y − bands[k].0`.
    slot0: [u16; 3],
    /// First soil run `[start, end)` of rows with one or two runs; `(0, 0)`
    /// for empty and multi-run rows and for the padding slots.
    run_start: [i16; ROW_SLOTS],
    run_end: [i16; ROW_SLOTS],
    /// The second soil run of two-run rows (`(0, 0)` elsewhere): a branch
    /// or a gap in a shrub row splits the soil of a row in two, and such
    /// rows stay in the vectorised loops.
    run2_start: [i16; ROW_SLOTS],
    run2_end: [i16; ROW_SLOTS],
    /// −1 for the slots of real rows, 0 for padding (an AND mask).
    live: [i16; ROW_SLOTS],
    /// Bit y set: row y has more than one soil run (counted from `words`).
    multi: [u64; ROW_FLAG_WORDS],
    /// Whether any bit of `multi` is set.
    any_multi: bool,
    /// Whether band k holds a row of two runs (else its loops skip the
    /// second run).
    two_in_band: [bool; 3],
    words: [u64; MASK_WORDS],
}

impl core::fmt::Debug for SoilIndex {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let multi: u32 = self.multi.iter().map(|w| w.count_ones()).sum();
        f.debug_struct("SoilIndex")
            .field("width", &self.geometry.width())
            .field("height", &self.geometry.height())
            .field("soil_total", &self.soil_total)
            .field("multi_run_rows", &multi)
            .finish()
    }
}

impl Default for SoilIndex {
    fn default() -> Self {
        SoilIndex::new()
    }
}

/// Band rows, reciprocal and 32-bit accumulator shift of a geometry
/// (valid geometries have H ≥ 4).
const fn band_params(g: Geometry) -> ([(u16, u16); 3], u64, u32) {
    // (The padded slot layout follows from the band rows: see `slots`.)
    // Saturating and ≥ 1 only so the code has no panic path (H ≥ 4 here).
    let h = g.height();
    let h1 = h.saturating_sub(1);
    let b1 = h1 / 3 + 1; // first row with 3y > h1
    let b2 = 2 * h1 / 3 + 1; // first row with 3y > 2·h1
    let d = 128 * (if h1 == 0 { 1 } else { h1 as u64 });
    let recip = (1u64 << RECIP_SHIFT).div_ceil(d);
    let rows = [b1, b2.saturating_sub(b1), h.saturating_sub(b2)];
    let longest = if rows[0] > rows[1] { rows[0] } else { rows[1] };
    let longest = if longest > rows[2] { longest } else { rows[2] };
    (
        [
            (0, b1 as u16),
            (b1 as u16, b2 as u16),
            (b2 as u16, h as u16),
        ],
        recip,
        narrow_shift(g.width() as u64, h1 as u64, longest as u64),
    )
}

/// The row loops step a boundary in a `u32` (four lanes to an SSE2/NEON
/// register, where a `u64` gives two): `F_j = (acc_0 >> s) + n + j·(Σ >> s)`
/// with `s = 44 − K`, and column `F_j >> K`. Truncating `acc_0` and the
/// step Σ loses less than `j + 1 ≤ n` units of `2^−K`, which the bias `n`
/// turns into a non-negative error `ε ≤ n`; the exact quotient `M/D` has at
/// least `1/D − M/2^44` of room below the next integer (the reciprocal's own
/// error is `< M/2^44`), so the column is exact while
/// `n·D·2^(44−K) + M_max·D < 2^44`. `F < W·2^K ≤ 2^32` picks K =
/// 32 − ceil(log2 W). Returns K, or 0 when the inequality fails.
const fn narrow_shift(width: u64, h1: u64, longest: u64) -> u32 {
    let bits = 64 - width.saturating_sub(1).leading_zeros();
    if bits >= 32 {
        return 0;
    }
    let k = 32 - bits;
    if k > RECIP_SHIFT {
        return 0;
    }
    let d = 128 * h1 as u128;
    let m_max = (2 * (width.saturating_sub(1) as u128) * 64 + 64) * h1 as u128;
    let lhs = longest as u128 * d * (1u128 << (RECIP_SHIFT - k)) + m_max * d;
    if lhs < 1u128 << RECIP_SHIFT { k } else { 0 }
}

/// First slot of each band: bands padded to whole blocks, back to back.
const fn slots(bands: [(u16, u16); 3]) -> [u16; 3] {
    const fn pad(n: u16) -> u16 {
        n.div_ceil(BLOCK as u16) * BLOCK as u16
    }
    let s1 = pad(bands[0].1.saturating_sub(bands[0].0));
    let s2 = s1.saturating_add(pad(bands[1].1.saturating_sub(bands[1].0)));
    [0, s1, s2]
}

/// The live mask of a band layout: −1 in the slots of real rows.
const fn live_slots(bands: [(u16, u16); 3]) -> [i16; ROW_SLOTS] {
    let first = slots(bands);
    let mut live = [0; ROW_SLOTS];
    let mut k = 0;
    while k < 3 {
        let mut i = 0;
        while i < bands[k].1.saturating_sub(bands[k].0) as usize {
            let slot = first[k] as usize + i;
            if slot < ROW_SLOTS {
                live[slot] = -1;
            }
            i += 1;
        }
        k += 1;
    }
    live
}

// The reciprocal bound above assumes parameters ≤ 65472 (1023 px) and H ≤ 512.
const _: () = assert!(MAX_WIDTH <= 1024 && MAX_HEIGHT <= 512);

impl SoilIndex {
    /// An index of an empty 416×208 mask; call [`SoilIndex::build`].
    /// An unbuilt, all-zero index (0×0 geometry: every IoU is empty until
    /// [`SoilIndex::build`]); all-zero so a `static` costs no flash.
    pub const fn new() -> Self {
        SoilIndex {
            geometry: Geometry::UNSET,
            soil_total: 0,
            bands: [(0, 0); 3],
            recip: 0,
            narrow: 0,
            slot0: [0; 3],
            run_start: [0; ROW_SLOTS],
            run_end: [0; ROW_SLOTS],
            run2_start: [0; ROW_SLOTS],
            run2_end: [0; ROW_SLOTS],
            live: [0; ROW_SLOTS],
            multi: [0; ROW_FLAG_WORDS],
            any_multi: false,
            two_in_band: [false; 3],
            words: [0; MASK_WORDS],
        }
    }

    /// Indexes a soil mask (soil = 1), replacing what was there. O(pixels/64).
    pub fn build(&mut self, soil: &Mask) {
        let g = soil.geometry();
        let (bands, recip, narrow) = band_params(g);
        self.geometry = g;
        self.bands = bands;
        self.recip = recip;
        self.narrow = narrow;
        self.slot0 = slots(bands);
        self.run_start = [0; ROW_SLOTS];
        self.run_end = [0; ROW_SLOTS];
        self.run2_start = [0; ROW_SLOTS];
        self.run2_end = [0; ROW_SLOTS];
        self.live = live_slots(bands);
        self.multi = [0; ROW_FLAG_WORDS];
        self.words = [0; MASK_WORDS];
        let src = soil.words();
        if let Some(dst) = self.words.get_mut(..src.len()) {
            dst.copy_from_slice(src);
        }
        self.soil_total = soil.count_ones();
        for y in 0..g.height() {
            let [(s, e), (s2, e2)] = match two_runs(soil.row(y), g.width()) {
                Some(runs) => runs,
                None => {
                    if let Some(w) = self.multi.get_mut(y / 64) {
                        *w |= 1 << (y % 64);
                    }
                    [(0, 0); 2]
                }
            };
            let Some(slot) = self.slot(y) else { continue };
            for (array, v) in [
                (&mut self.run_start, s),
                (&mut self.run_end, e),
                (&mut self.run2_start, s2),
                (&mut self.run2_end, e2),
            ] {
                if let Some(a) = array.get_mut(slot) {
                    *a = v as i16;
                }
            }
        }
        self.any_multi = self.multi.iter().any(|&w| w != 0);
        for k in 0..3 {
            let rows = self.band_rows(k);
            let two = rows.start2.iter().zip(rows.end2).any(|(s, e)| s != e);
            if let Some(flag) = self.two_in_band.get_mut(k) {
                *flag = two;
            }
        }
    }

    pub fn geometry(&self) -> Geometry {
        self.geometry
    }

    /// Soil pixels in the whole mask.
    pub fn soil_total(&self) -> u32 {
        self.soil_total
    }

    /// Soil pixels in columns `[x0, x1)` of row `y` (clipped to the image).
    /// O(1) for rows of one or two soil runs, O((x1 − x0)/64) otherwise.
    pub fn count(&self, y: usize, x0: usize, x1: usize) -> u32 {
        let (w, h) = (self.geometry.width(), self.geometry.height());
        let x1 = x1.min(w);
        if y >= h || x0 >= x1 {
            return 0;
        }
        if !self.is_multi(y) {
            let slot = self.slot(y).unwrap_or(usize::MAX);
            let at = |a: &[i16; ROW_SLOTS]| a.get(slot).map_or(0, |&v| v as usize);
            let (s, e) = (at(&self.run_start), at(&self.run_end));
            let (s2, e2) = (at(&self.run2_start), at(&self.run2_end));
            let overlap = |s: usize, e: usize| e.min(x1).saturating_sub(s.max(x0));
            return (overlap(s, e) + overlap(s2, e2)) as u32;
        }
        let row = self.row_words(y);
        let (k0, k1) = (x0 / 64, (x1 - 1) / 64);
        let lo = u64::MAX << (x0 % 64);
        let hi = u64::MAX >> (63 - (x1 - 1) % 64);
        let mut n = 0;
        for k in k0..=k1 {
            let mut m = u64::MAX;
            if k == k0 {
                m &= lo;
            }
            if k == k1 {
                m &= hi;
            }
            n += (row.get(k).copied().unwrap_or(0) & m).count_ones();
        }
        n
    }

    /// Slot of row y (`None` past the bottom).
    fn slot(&self, y: usize) -> Option<usize> {
        let k = self
            .bands
            .iter()
            .position(|&(_, end)| y < usize::from(end))?;
        let (first, _) = self.bands.get(k)?;
        Some(usize::from(*self.slot0.get(k)?) + y - usize::from(*first))
    }

    /// The padded row slots of band k.
    fn band_rows(&self, k: usize) -> BandRows<'_> {
        let (first, end) = self.bands.get(k).copied().unwrap_or((0, 0));
        let from = usize::from(self.slot0.get(k).copied().unwrap_or(0));
        let to = from + usize::from(end - first).div_ceil(BLOCK) * BLOCK;
        BandRows {
            two: self.two_in_band.get(k).copied().unwrap_or(true),
            start: self.run_start.get(from..to).unwrap_or(&[]),
            end: self.run_end.get(from..to).unwrap_or(&[]),
            start2: self.run2_start.get(from..to).unwrap_or(&[]),
            end2: self.run2_end.get(from..to).unwrap_or(&[]),
            live: self.live.get(from..to).unwrap_or(&[]),
        }
    }

    /// The multi-run rows in `[y0, y1)`, ascending.
    fn multi_rows(&self, y0: usize, y1: usize) -> impl Iterator<Item = usize> + '_ {
        let words = if self.any_multi {
            y0 / 64..y1.div_ceil(64)
        } else {
            0..0
        };
        words.flat_map(move |wi| {
            let mut bits = self.multi.get(wi).copied().unwrap_or(0);
            core::iter::from_fn(move || {
                while bits != 0 {
                    let y = wi * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    if (y0..y1).contains(&y) {
                        return Some(y);
                    }
                }
                None
            })
        })
    }

    fn is_multi(&self, y: usize) -> bool {
        self.multi
            .get(y / 64)
            .is_some_and(|w| (w >> (y % 64)) & 1 == 1)
    }

    fn row_words(&self, y: usize) -> &[u64] {
        let n = self.geometry.words_per_row();
        self.words.get(y * n..(y + 1) * n).unwrap_or(&[])
    }
}

/// The row's soil runs if there are at most two (`(0, 0)` for missing
/// ones), `None` if there are more.
fn two_runs(row: &[u64], width: usize) -> Option<[(u16, u16); 2]> {
    let mut runs = [(0u16, 0u16); 2];
    let mut x = 0;
    for run in runs.iter_mut() {
        let Some(s) = next_bit(row, x, true) else {
            return Some(runs);
        };
        // Padding bits are clear, so a run ends by `width` at the latest.
        let e = next_bit(row, s, false).unwrap_or(width).min(width);
        *run = (s as u16, e as u16);
        x = e;
    }
    next_bit(row, x, true).is_none().then_some(runs)
}

/// The first column ≥ `from` whose bit is `set`, if any in the row's words.
fn next_bit(row: &[u64], from: usize, set: bool) -> Option<usize> {
    let flip = if set { 0 } else { u64::MAX };
    let first = from / 64;
    let mut word = (row.get(first)? ^ flip) & (u64::MAX << (from % 64));
    for k in first.. {
        if word != 0 {
            return Some(k * 64 + word.trailing_zeros() as usize);
        }
        word = row.get(k + 1)? ^ flip;
    }
    None
}

/// IoU of the octagon's template with the indexed soil mask, in O(height).
///
/// Exactly [`iou_by_raster`] for every octagon: parameters inside `[0, W−1]`
/// px (all the GA produces) take the incremental path; others fall back to
/// [`Octagon::bounds`] per row, with clipping.
pub fn iou(index: &SoilIndex, oct: &Octagon) -> Fitness {
    iou_with(index, oct, None)
}

/// [`iou`] with a memo of boundary-segment sums (see [`SegmentCache`]); the
/// cache must have been cleared since `index` was last built.
pub(crate) fn iou_cached(index: &SoilIndex, cache: &mut SegmentCache, oct: &Octagon) -> Fitness {
    iou_with(index, oct, Some(cache))
}

fn iou_with(index: &SoilIndex, oct: &Octagon, cache: Option<&mut SegmentCache>) -> Fitness {
    let hi = (index.geometry.width() as i32 - 1) * ONE_PX;
    let (template, inter) = if index.narrow > 0 && oct.x.iter().all(|&v| (0..=hi).contains(&v)) {
        fast_sums(index, oct, cache)
    } else {
        clipped_sums(index, oct)
    };
    let union = (template + index.soil_total).saturating_sub(inter);
    Fitness { inter, union }
}

/// Slots of the segment memo (a power of two).
pub(crate) const SEG_SLOTS: usize = 1024;

/// Memo of one boundary segment's row sums, for the GA.
///
/// Where a band's template cannot pinch (right vertex ≥ 1 px right of the
/// left one at both of its vertex rows, so `right ≥ left + 1` on every row),
/// its overlap with a row splits into a right and a left term:
/// `#soil[a, b) = C(b) − C(a)` with `C(x) = #soil[0, x)`, and its width into
/// `b − a`. Each side's `(ΣC, Σx)` over the band depends on just two
/// parameters, and GA children share most genes with their parents, so
/// these sums are looked up by `(band, side, x_from, x_to)` rather than
/// recomputed. Direct-mapped, 1024 slots × 8 B.
#[derive(Clone)]
pub(crate) struct SegmentCache {
    /// Tag (high 32 bits: valid bit + key bits the slot does not give) and
    /// the two sums as `u16` (each `< 2^15`, see [`band_sums`]).
    slots: [u64; SEG_SLOTS],
}

/// Keys: `(2·band + side + 1) << 32 | x_from << 16 | x_to`, below 2^35.
const KEY_BITS: u32 = 35;
const SEG_BITS: u32 = SEG_SLOTS.trailing_zeros();
const TAG_VALID: u32 = 1 << 31;
const _: () = assert!(KEY_BITS - SEG_BITS < 31);

impl core::fmt::Debug for SegmentCache {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let used = self.slots.iter().filter(|&&e| e != 0).count();
        f.debug_struct("SegmentCache").field("used", &used).finish()
    }
}

impl SegmentCache {
    pub(crate) const fn new() -> Self {
        SegmentCache {
            slots: [0; SEG_SLOTS],
        }
    }

    pub(crate) fn clear(&mut self) {
        self.slots = [0; SEG_SLOTS];
    }

    /// The sums for `key`, computed on a miss. Exact, not probabilistic:
    /// multiplying by an odd constant mod 2^35 permutes the key space, the
    /// slot is the top bits of the image and the tag keeps the rest, so a
    /// (slot, tag) pair names one key.
    fn get_or(&mut self, key: u64, compute: impl FnOnce() -> (i32, i32)) -> (i32, i32) {
        let mixed = key.wrapping_mul(0x9e37_79b9_7f4a_7c15) & ((1 << KEY_BITS) - 1);
        let slot = (mixed >> (KEY_BITS - SEG_BITS)) as usize;
        let tag = (mixed & ((1 << (KEY_BITS - SEG_BITS)) - 1)) as u32 | TAG_VALID;
        let Some(entry) = self.slots.get_mut(slot) else {
            return compute();
        };
        if (*entry >> 32) as u32 == tag {
            return ((*entry & 0xffff) as i32, ((*entry >> 16) & 0xffff) as i32);
        }
        let (a, b) = compute();
        *entry = (u64::from(tag) << 32) | (u64::from(b as u16) << 16) | u64::from(a as u16);
        (a, b)
    }
}

/// (template pixels, template ∩ soil) for in-image parameters.
fn fast_sums(index: &SoilIndex, oct: &Octagon, mut cache: Option<&mut SegmentCache>) -> (u32, u32) {
    let h1 = index.geometry.height() as i64 - 1;
    let c = index.recip as i64;
    let k_bits = index.narrow;
    let [x1, x2, x3, x4, x5, x6, x7, x8] = oct.x.map(i64::from);
    // (left from, left to), (right from, right to) of each band.
    let segments = [
        ((x1, x8), (x2, x3)),
        ((x8, x7), (x3, x4)),
        ((x7, x6), (x4, x5)),
    ];
    let one = i64::from(ONE_PX);
    let (mut template, mut inter) = (0i32, 0i32);
    for (k, (&(y0, y1), &(lseg, rseg))) in index.bands.iter().zip(&segments).enumerate() {
        let (y0, y1) = (usize::from(y0), usize::from(y1));
        let t0 = 3 * y0 as i64 - k as i64 * h1;
        let rows = (y1 - y0) as u32;
        // acc = M·c with M = 2·(a·h1 + t(b − a)) + 64·h1, so acc >> SHIFT is
        // floor(M / (128·h1)): the rounded boundary; M steps by 6(b − a).
        // Then to 32 bits, biased by the row count (see `narrow_shift`).
        let start = |(a, b): (i64, i64)| {
            let m0 = 2 * (a * h1 + t0 * (b - a)) + one * h1;
            let (acc, step) = (m0 * c, 6 * (b - a) * c);
            let s = RECIP_SHIFT - k_bits;
            (((acc >> s) as u32).wrapping_add(rows), (step >> s) as u32)
        };
        let band = index.band_rows(k);
        let separable = rseg.0 - lseg.0 >= one && rseg.1 - lseg.1 >= one;
        match cache.as_deref_mut() {
            Some(memo) if separable => {
                // Parameters are < 2^16 here; the tag (≥ 1) keeps keys ≠ 0.
                let key = |side: u64, (a, b): (i64, i64)| {
                    ((2 * k as u64 + side + 1) << 32) | ((a as u64) << 16) | b as u64
                };
                // Set up a side only when the memo misses it.
                let side = |seg, plus| side_with_multi(index, &band, (y0, y1), start(seg), plus);
                let (cl, xl) = memo.get_or(key(0, lseg), || side(lseg, 1));
                let (cr, xr) = memo.get_or(key(1, rseg), || side(rseg, 0));
                template += xr - xl;
                inter += cr - cl;
            }
            _ => {
                let (left, right) = (start(lseg), start(rseg));
                let (t, mut i) = if band.two {
                    band_sums::<true>(&band, left, right, k_bits)
                } else {
                    band_sums::<false>(&band, left, right, k_bits)
                };
                // The row loop counts multi-run rows as soil-free; add their
                // soil from the words.
                for y in index.multi_rows(y0, y1) {
                    let a = column(left, y - y0, k_bits).wrapping_add(1).max(0) as usize;
                    let b = column(right, y - y0, k_bits).max(0) as usize;
                    i += index.count(y, a, b) as i32;
                }
                template += t;
                inter += i;
            }
        }
    }
    (template as u32, inter as u32)
}

/// Boundary column of row j of a band from its accumulator `(F0, step)`.
fn column((f0, step): (u32, u32), j: usize, k: u32) -> i16 {
    col(f0.wrapping_add(step.wrapping_mul(j as u32)), k)
}

/// [`side_sums`] plus the multi-run rows, which the row loop counts as
/// soil-free: their `C(x)` is their soil left of `x`, from the words.
#[inline(always)]
fn side_with_multi(
    index: &SoilIndex,
    band: &BandRows<'_>,
    (y0, y1): (usize, usize),
    edge: (u32, u32),
    plus: i16,
) -> (i32, i32) {
    let k = index.narrow;
    let (mut soil, cols) = if band.two {
        side_sums::<true>(band, edge, k, plus)
    } else {
        side_sums::<false>(band, edge, k, plus)
    };
    for y in index.multi_rows(y0, y1) {
        let x = column(edge, y - y0, k).wrapping_add(plus).max(0) as usize;
        soil += index.count(y, 0, x) as i32;
    }
    (soil, cols)
}

/// The column of an accumulator: `acc >> k < 2^(32−k)`, at most 1024, so
/// the clamp never bites; it is there because a saturating narrowing is one
/// SSE2 `packssdw`, where a truncating one takes three instructions.
fn col(acc: u32, k: u32) -> i16 {
    ((acc >> k) as i32).clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
}

/// One band's row slots, padded to whole blocks of [`BLOCK`] rows.
struct BandRows<'a> {
    /// Whether any row has a second run (else the loops skip it).
    two: bool,
    start: &'a [i16],
    end: &'a [i16],
    start2: &'a [i16],
    end2: &'a [i16],
    live: &'a [i16],
}

/// One band slot: `((((s, e), s2), e2), live)`.
type Slot<'a> = ((((&'a i16, &'a i16), &'a i16), &'a i16), &'a i16);

impl<'a> BandRows<'a> {
    fn runs(&self) -> impl Iterator<Item = Slot<'a>> + use<'a> {
        let (start, end, start2, end2, live) =
            (self.start, self.end, self.start2, self.end2, self.live);
        start.iter().zip(end).zip(start2).zip(end2).zip(live)
    }
}

/// The joint row loop of a band: per row the two boundary columns (a shift
/// of a 32-bit accumulator with `k` fractional bits), the template width
/// and its overlap with the row's soil run. Branch-free `i16` lanes, sums
/// included: every term is ≥ 0 and a band's total is at most
/// `rows · W < 2^15` for every valid geometry (tested), so nothing widens.
/// The padded length (a multiple of 8) leaves the vectorised loop no scalar
/// tail. Padding slots compute garbage columns (the accumulators run past
/// the band, wrapping) that their `live` mask of 0 discards.
fn band_sums<const TWO: bool>(
    rows: &BandRows<'_>,
    left: (u32, u32),
    right: (u32, u32),
    k: u32,
) -> (i32, i32) {
    let ((mut al, sl), (mut ar, sr)) = (left, right);
    let (mut template, mut inter) = (0i16, 0i16);
    for ((((&s, &e), &s2), &e2), &live) in rows.runs() {
        let a = col(al, k).wrapping_add(1);
        let b = col(ar, k);
        template += b.wrapping_sub(a).max(0) & live;
        let first = e.min(b).wrapping_sub(s.max(a)).max(0);
        let second = if TWO {
            e2.min(b).wrapping_sub(s2.max(a)).max(0)
        } else {
            0
        };
        inter += first.wrapping_add(second) & live;
        al = al.wrapping_add(sl);
        ar = ar.wrapping_add(sr);
    }
    (i32::from(template), i32::from(inter))
}

/// One side of a non-pinching band: `(Σ C(x), Σ x)` over its rows, with
/// `x` the boundary column plus `plus` (1 on the left: the first template
/// column) and `C(x)` the soil left of `x`: `clamp(x, s, e) − s` summed over
/// the row's (up to two) runs; 0 in rows of three or more runs (counted
/// apart) and in padding, where every run is `(0, 0)`.
fn side_sums<const TWO: bool>(
    rows: &BandRows<'_>,
    edge: (u32, u32),
    k: u32,
    plus: i16,
) -> (i32, i32) {
    let (mut acc, step) = edge;
    let (mut soil, mut cols) = (0i16, 0i16);
    for ((((&s, &e), &s2), &e2), &live) in rows.runs() {
        let x = col(acc, k).wrapping_add(plus);
        let second = if TWO { x.max(s2).min(e2) - s2 } else { 0 };
        soil += (x.max(s).min(e) - s) + second;
        cols += x & live;
        acc = acc.wrapping_add(step);
    }
    (i32::from(soil), i32::from(cols))
}

/// (template pixels, template ∩ soil) for any parameters: per-row reference
/// bounds, clipped to the image.
fn clipped_sums(index: &SoilIndex, oct: &Octagon) -> (u32, u32) {
    let (w, h) = (index.geometry.width() as i64, index.geometry.height());
    let (mut template, mut inter) = (0u32, 0u32);
    for y in 0..h {
        let (l, r) = oct.bounds(y, h);
        let a = (i64::from(l) + 1).clamp(0, w) as usize;
        let b = i64::from(r).clamp(0, w) as usize;
        if b > a {
            template += (b - a) as u32;
            inter += index.count(y, a, b);
        }
    }
    (template, inter)
}

/// The slow reference: IoU by visiting every pixel with
/// [`Octagon::contains`]. For tests and for checking [`iou`].
pub fn iou_by_raster(soil: &Mask, oct: &Octagon) -> Fitness {
    let (w, h) = (soil.width(), soil.height());
    let (mut inter, mut union) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let t = oct.contains(x, y, h);
            let s = soil.get(x, y);
            inter += u32::from(t && s);
            union += u32::from(t || s);
        }
    }
    Fitness { inter, union }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::rng::SplitMix64;
    use proptest::prelude::*;
    use rand_core::RngCore;
    use std::string::String;

    fn ascii(m: &Mask) -> String {
        let mut s = String::new();
        m.write_ascii(&mut s).unwrap();
        s
    }

    fn index_of(m: &Mask) -> SoilIndex {
        let mut ix = SoilIndex::new();
        ix.build(m);
        ix
    }

    /// Hand-computed template of a 16×7 octagon (vertex rows 0, 2, 4, 6),
    /// with halves rounded up: row 1 left = 3.5 → 4, row 5 left = 1.5 → 2,
    /// row 5 right = 12.5 → 13.
    const OCT16: Octagon = Octagon::from_px([4, 11, 13, 13, 12, 2, 1, 3]);
    const OCT16_ASCII: &str = "
        .....######.....
        .....#######....
        ....#########...
        ...##########...
        ..###########...
        ...##########...
        ...#########....
    ";

    #[test]
    fn template_matches_hand_drawing() {
        let want = Mask::from_ascii(OCT16_ASCII).unwrap();
        let mut got = Mask::new(want.geometry());
        OCT16.rasterise(&mut got);
        assert_eq!(ascii(&got), ascii(&want));
        assert_eq!(OCT16.bounds(1, 7), (4, 12));
        assert_eq!(OCT16.bounds(5, 7), (2, 13));
        assert_eq!(OCT16.bounds(7, 7), (0, 0));
        // Its own template as the soil: a perfect match.
        let f = iou(&index_of(&want), &OCT16);
        assert_eq!(
            f,
            Fitness {
                inter: 62,
                union: 62
            }
        );
        assert_eq!(f.q16(), 65536);
    }

    #[test]
    fn hand_counted_overlap() {
        // Soil: columns 4..=11 everywhere (8 × 7 = 56 pixels), plus one
        // two-run row to exercise the word path.
        let soil = Mask::from_ascii(
            "
            ....########....
            ....########....
            ....########....
            ##..########..##
            ....########....
            ....########....
            ....########....
            ",
        )
        .unwrap();
        // Per row, template ∩ columns 4..=11: 6, 7, 8, 8, 8, 8, 8 = 53.
        // Template 62 + soil 60 − 53 = 69.
        let f = iou(&index_of(&soil), &OCT16);
        assert_eq!(
            f,
            Fitness {
                inter: 53,
                union: 69
            }
        );
        assert_eq!(f, iou_by_raster(&soil, &OCT16));
        assert_eq!(f.q16(), (53u64 * 65536 / 69) as u32);
    }

    #[test]
    fn fractional_vertex_rows() {
        // H = 8: vertex rows 0, 7/3, 14/3, 7. Straight left edge 0 → 21 px
        // (3 px per row); right edge fixed at 30 px.
        let o = Octagon::from_px([0, 30, 30, 30, 30, 21, 14, 7]);
        for y in 0..8 {
            assert_eq!(o.bounds(y, 8), (3 * y as i32, 30), "row {y}");
        }
        // Kinked: x8 = 10 at row 7/3. Row 2 (band 0, 3·2 ≤ 7): 6·10/7 = 8.57
        // → 9. Row 3 (band 1): 10 + (9 − 7)·4/7 = 11.14 → 11. Row 4 (band 1,
        // 12 ≤ 14): 10 + 5·4/7 = 12.86 → 13. Row 5 (band 2): 14 + 1·7/7 = 15.
        let k = Octagon::from_px([0, 30, 30, 30, 30, 21, 14, 10]);
        let lefts: [i32; 4] = core::array::from_fn(|i| k.bounds(i + 2, 8).0);
        assert_eq!(lefts, [9, 11, 13, 15]);
    }

    #[test]
    fn count_and_totals() {
        let m = Mask::from_ascii(OCT16_ASCII).unwrap();
        let ix = index_of(&m);
        assert_eq!(ix.soil_total(), 62);
        assert_eq!(ix.count(0, 0, 16), 6);
        assert_eq!(ix.count(0, 6, 8), 2);
        assert_eq!(ix.count(0, 8, 6), 0);
        assert_eq!(ix.count(0, 0, 1000), 6);
        assert_eq!(ix.count(99, 0, 16), 0);
        assert_eq!(ix.geometry(), m.geometry());
    }

    #[test]
    fn every_valid_geometry_has_exact_32_bit_rows() {
        let mut valid = 0;
        for h in 4..=MAX_HEIGHT {
            for w in 8..=MAX_WIDTH {
                if let Ok(g) = Geometry::new(w, h) {
                    valid += 1;
                    let (bands, _, k) = band_params(g);
                    assert!(k > 0, "{w}x{h}");
                    // The i16 row sums: a band's columns add up below 2^15.
                    for (y0, y1) in bands {
                        assert!(usize::from(y1 - y0) * w < 1 << 15, "{w}x{h}");
                    }
                }
            }
        }
        assert!(valid > 100_000, "{valid}");
        assert_eq!(band_params(Geometry::DEFAULT).2, 23);
        // A (hypothetical) geometry beyond the capacities finds no K and
        // would take the reference path rather than round wrongly.
        assert_eq!(narrow_shift(1 << 20, 4095, 1365), 0);
    }

    #[test]
    fn memo_never_confuses_keys() {
        // Keys crowd 1024 slots: every answer must be the key's own value
        // (recomputed on a miss), never another key's that shares a slot.
        let mut memo = SegmentCache::new();
        let mut r = SplitMix64::new(5);
        let value = |key: u64| ((key % 32_749) as i32, ((key >> 7) % 32_719) as i32);
        let keys: std::vec::Vec<u64> = (0..5_000)
            .map(|_| ((1 + r.next_u64() % 6) << 32) | (r.next_u64() & 0xffff_ffff))
            .collect();
        let mut hits = 0;
        for i in 0..100_000 {
            let key = keys[(r.next_u64() % 5_000) as usize ^ (i % 2)];
            let mut computed = false;
            let got = memo.get_or(key, || {
                computed = true;
                value(key)
            });
            assert_eq!(got, value(key), "{key:#x}");
            hits += u32::from(!computed);
        }
        assert!(hits > 10_000, "{hits} hits");
        memo.clear();
        let mut computed = false;
        let _ = memo.get_or(keys[0], || {
            computed = true;
            value(keys[0])
        });
        assert!(computed, "cleared memo must miss");
    }

    #[test]
    fn index_size_is_documented() {
        let n = core::mem::size_of::<SoilIndex>();
        assert_eq!(n, 16_152, "SoilIndex is {n} bytes");
    }

    #[test]
    fn empty_and_unbuilt_index_never_panic() {
        let ix = SoilIndex::new();
        let f = iou(
            &ix,
            &Octagon::from_px([100, 300, 320, 340, 360, 50, 60, 80]),
        );
        // An unbuilt index has no rows (0×0): nothing intersects, nothing unites.
        assert_eq!(f, Fitness { inter: 0, union: 0 });
        assert_eq!(f.q16(), 0);
        let empty = Octagon::default();
        assert_eq!(iou(&ix, &empty), Fitness { inter: 0, union: 0 });
        assert_eq!(iou(&ix, &empty).q16(), 0);
        let wild = Octagon {
            x: [i32::MIN, i32::MAX, -5, 1 << 30, 0, i32::MAX, i32::MIN, 7],
        };
        let _ = iou(&ix, &wild);
        let _ = wild.bounds(3, 0);
        let _ = wild.bounds(0, 1);
        let _ = wild.bounds(5, usize::MAX);
    }

    #[test]
    fn fitness_order_is_exact() {
        let a = Fitness { inter: 1, union: 3 };
        let b = Fitness {
            inter: 33,
            union: 100,
        };
        assert_eq!(a.cmp_iou(&b), core::cmp::Ordering::Greater);
        assert_eq!(
            a.cmp_iou(&Fitness { inter: 2, union: 6 }),
            core::cmp::Ordering::Equal
        );
        assert_eq!(Fitness::default().cmp_iou(&a), core::cmp::Ordering::Less);
    }

    #[test]
    fn plausibility() {
        let g = Geometry::new(16, 7).unwrap();
        assert!(OCT16.is_plausible(g));
        let mut thin = OCT16;
        thin.x[1] = thin.x[0] + ONE_PX; // 1 px chord at the top
        assert!(!thin.is_plausible(g));
        let mut out = OCT16;
        out.x[3] = 16 * ONE_PX;
        assert!(!out.is_plausible(g));
    }

    /// A random mask: per row either random bits or a few random runs, with
    /// density and style from the seed so whole-run, empty and noisy rows all
    /// occur.
    fn random_mask(w: usize, h: usize, seed: u64) -> Mask {
        let mut r = SplitMix64::new(seed);
        let mut m = Mask::new(Geometry::new(w, h).unwrap());
        let style = r.next_u64() % 3;
        for y in 0..h {
            let runs = match style {
                0 => 1,
                1 => r.next_u64() % 3,
                _ => 0,
            };
            if style == 2 {
                let density = r.next_u64() % 100;
                for x in 0..w {
                    m.set(x, y, r.next_u64() % 100 < density);
                }
            }
            for _ in 0..runs {
                let a = (r.next_u64() % (w as u64 + 1)) as usize;
                let b = (r.next_u64() % (w as u64 + 1)) as usize;
                for x in a.min(b)..a.max(b) {
                    m.set(x, y, true);
                }
            }
        }
        m
    }

    fn arb_octagon(w: usize, wild: bool) -> impl Strategy<Value = Octagon> {
        let hi = (w as i32 - 1) * ONE_PX;
        let range = if wild { -3 * hi..=4 * hi } else { 0..=hi };
        proptest::array::uniform8(range).prop_map(|x| Octagon { x })
    }

    fn case() -> impl Strategy<Value = (Mask, Octagon)> {
        (8usize..140, 4usize..40, any::<u64>(), any::<bool>()).prop_flat_map(
            |(w, h, seed, wild)| {
                let m = random_mask(w, h, seed);
                (Just(m), arb_octagon(w, wild))
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn iou_equals_raster((soil, oct) in case()) {
            let ix = index_of(&soil);
            prop_assert_eq!(iou(&ix, &oct), iou_by_raster(&soil, &oct));
        }

        #[test]
        fn count_equals_pixels(w in 8usize..140, h in 4usize..12, seed: u64,
                               y in 0usize..14, x0 in 0usize..150, x1 in 0usize..150) {
            let m = random_mask(w, h, seed);
            let ix = index_of(&m);
            let naive = (x0..x1.min(w)).filter(|&x| m.get(x, y)).count() as u32;
            prop_assert_eq!(ix.count(y, x0, x1), naive);
        }
    }

    /// Octagons from a few column values, so boundary segments repeat and
    /// the memo is hit; pinching bands (right ≤ left + 1 px) occur too.
    fn arb_repeating(w: usize) -> impl Strategy<Value = Octagon> {
        let hi = (w as i32 - 1) * ONE_PX;
        let pick = proptest::sample::select(std::vec![
            0,
            1,
            63,
            64,
            65,
            hi / 3,
            hi / 2,
            hi / 2 + 64,
            hi - 64,
            hi
        ]);
        proptest::array::uniform8(pick).prop_map(|x| Octagon { x })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn cached_iou_equals_raster(w in 8usize..140, h in 4usize..40, seed: u64,
                                    octs in proptest::collection::vec(arb_repeating(139), 40)) {
            let soil = random_mask(w, h, seed);
            let ix = index_of(&soil);
            let mut memo = SegmentCache::new();
            for o in &octs {
                let o = Octagon { x: o.x.map(|v| v.min((w as i32 - 1) * ONE_PX)) };
                prop_assert_eq!(iou_cached(&ix, &mut memo, &o), iou_by_raster(&soil, &o), "{:?}", o);
            }
        }
    }

    #[test]
    fn iou_equals_raster_on_default_frame() {
        // Full size, where the reciprocal's range matters most.
        let mut r = SplitMix64::new(7);
        for seed in 0..6 {
            let soil = random_mask(416, 208, seed);
            let ix = index_of(&soil);
            for _ in 0..20 {
                let x = core::array::from_fn(|_| (r.next_u64() % (415 * 64 + 1)) as i32);
                let o = Octagon { x };
                assert_eq!(iou(&ix, &o), iou_by_raster(&soil, &o), "{o:?}");
            }
        }
        // Extreme parameters at the widest and tallest geometries.
        for (w, h) in [(1024, 84), (128, 416)] {
            let soil = random_mask(w, h, 3);
            let ix = index_of(&soil);
            let hi = (w as i32 - 1) * ONE_PX;
            for _ in 0..200 {
                let x = core::array::from_fn(|_| (r.next_u64() % (hi as u64 + 1)) as i32);
                let o = Octagon { x };
                assert_eq!(iou(&ix, &o), iou_by_raster(&soil, &o), "{w}x{h} {o:?}");
            }
            for o in [
                Octagon {
                    x: [0, hi, hi, hi, hi, 0, 0, 0],
                },
                Octagon {
                    x: [hi, 0, 0, 0, 0, hi, hi, hi],
                },
                Octagon {
                    x: [0, hi, 0, hi, 0, hi, 0, hi],
                },
            ] {
                assert_eq!(iou(&ix, &o), iou_by_raster(&soil, &o), "{w}x{h} {o:?}");
            }
        }
    }
}
