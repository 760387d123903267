//! Step 1b: Otsu's threshold on the 256-bin histogram of the net's grey
//! output, with a two-peakedness verdict so that a frame with nothing to
//! separate (uniform grey, noise, all plant) is flagged, not cut blindly.
//!
//! Everything is integer arithmetic with exact comparisons, so the host and
//! a board pick the same threshold for the same histogram.

use crate::{Error, Mask};

/// Smoothing half-width (bins) used only by the two-peakedness measure: the
/// net's quantised sigmoid can leave empty bins between used ones, and a
/// 9-bin triangle bridges such combs without merging distinct modes.
pub const SMOOTH_HALF: usize = 4;
/// `two_peaked` needs η ≥ 0.5: the classes must explain half the variance.
pub const MIN_SEPARABILITY_Q16: u32 = 1 << 15;
/// `two_peaked` needs the smoothed valley between the two modes to be at
/// most half the lower mode. A uniform or unimodal histogram has a "valley"
/// about as high as its "modes" and fails here, although its η can be 0.75.
pub const MAX_VALLEY_Q16: u32 = 1 << 15;
/// `two_peaked` needs the smaller class to hold at least 1/64 of the pixels:
/// a few stray bright pixels on an empty frame are not a second mode.
pub const MIN_MINOR_CLASS_Q16: u32 = 1 << 10;
/// Histograms with more samples than this are scaled down (counts `>> s`)
/// before the search so that every product fits the exact 192-bit
/// comparison. No frame within capacity comes near it (86,528 pixels).
pub const MAX_EXACT_TOTAL: u64 = 1 << 28;

/// Counts of each grey value.
pub fn histogram(grey: &[u8]) -> [u32; 256] {
    let mut hist = [0u32; 256];
    histogram_accumulate(&mut hist, grey);
    hist
}

/// Adds the counts of `grey` to `hist` (saturating), so a producer can
/// count rows as it writes them while they are still in cache.
///
/// Eight bytes at a time: a word of eight equal bytes (saturated soil or
/// leaf) is one `+= 8`; otherwise its bytes go to four interleaved
/// sub-histograms, which hides the store-to-load latency of repeated values.
/// About one store per pixel remains on noisy frames.
pub fn histogram_accumulate(hist: &mut [u32; 256], grey: &[u8]) {
    // Blocks small enough that no sub-histogram counter can overflow; the
    // merge saturates, so even an absurd slice cannot wrap.
    for block in grey.chunks(1 << 30) {
        let mut sub = [[0u32; 256]; 4];
        let mut words = block.chunks_exact(8);
        let mut uniform = 0usize;
        for q in &mut words {
            let v = q.try_into().map_or(0, u64::from_le_bytes);
            let byte = |k: u32| ((v >> (8 * k)) & 0xFF) as usize;
            if v == (v & 0xFF) * 0x0101_0101_0101_0101 {
                // Rotate so that a long uniform area is not one latency chain.
                sub[uniform % 4][byte(0)] += 8;
                uniform += 1;
                continue;
            }
            sub[0][byte(0)] += 1;
            sub[1][byte(1)] += 1;
            sub[2][byte(2)] += 1;
            sub[3][byte(3)] += 1;
            sub[0][byte(4)] += 1;
            sub[1][byte(5)] += 1;
            sub[2][byte(6)] += 1;
            sub[3][byte(7)] += 1;
        }
        for &g in words.remainder() {
            sub[0][usize::from(g)] += 1;
        }
        for (i, o) in hist.iter_mut().enumerate() {
            let s = sub[0][i] + sub[1][i] + sub[2][i] + sub[3][i];
            *o = o.saturating_add(s);
        }
    }
}

/// Otsu's threshold and how well it separates the histogram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Otsu {
    /// Class "plant" is `grey > threshold`.
    pub threshold: u8,
    /// η = σ_B²/σ_T² at the threshold, ×65536, rounded down: 0 when there
    /// is no variance (empty or single-valued histogram), 65536 for two
    /// spikes. A perfectly flat histogram (all bins equal) has η = 3/4
    /// (49152), which is why η alone cannot say "two modes".
    pub separability_q16: u32,
    /// True only if the histogram really has two modes: η ≥
    /// [`MIN_SEPARABILITY_Q16`], valley ≤ [`MAX_VALLEY_Q16`] and minor class
    /// ≥ [`MIN_MINOR_CLASS_Q16`].
    pub two_peaked: bool,
    /// Mode of the smoothed histogram at or below the threshold (lowest bin
    /// on ties).
    pub low_peak: u8,
    /// Mode of the smoothed histogram above the threshold (lowest bin on
    /// ties; 255 if that class is empty).
    pub high_peak: u8,
    /// Lowest smoothed count between the two modes divided by the lower
    /// mode's smoothed count, ×65536 (65536 if either class is empty).
    pub valley_q16: u32,
    /// Pixels in the smaller class divided by all pixels, ×65536.
    pub minor_class_q16: u32,
}

/// `a * b` as a 192-bit number `(high 64 bits, low 128 bits)`.
fn mul_wide(a: u128, b: u64) -> (u64, u128) {
    let b = u128::from(b);
    let p0 = (a & u128::from(u64::MAX)) * b;
    let p1 = (a >> 64) * b;
    let (lo, carry) = p0.overflowing_add(p1 << 64);
    // p1 < 2^128, so p1 >> 64 < 2^64 and adding the carry cannot overflow.
    let hi = (p1 >> 64) + u128::from(carry);
    (hi as u64, lo)
}

/// `floor(x * 2^16 / y)` for `x ≤ y < 2^127` by binary long division.
fn ratio_q16(x: u128, y: u128) -> u32 {
    if y == 0 {
        return 0;
    }
    if x >= y {
        return 1 << 16;
    }
    let mut r = x;
    let mut q = 0u32;
    for _ in 0..16 {
        // r < y < 2^127, so the shift cannot overflow.
        r <<= 1;
        q <<= 1;
        if r >= y {
            r -= y;
            q |= 1;
        }
    }
    q
}

/// Otsu's threshold: the `t` maximising the between-class variance of the
/// classes `≤ t` and `> t`; ties go to the lowest `t` (so an empty or
/// single-valued histogram gives `t = 0`).
///
/// Exact: each candidate's σ_B²·N² is the fraction `(S·w0 − N·s0)² / (w0·w1)`,
/// and fractions are compared by 192-bit cross-multiplication, so there is
/// no rounding and no platform dependence.
pub fn otsu(hist: &[u32; 256]) -> Otsu {
    let raw_total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    // Scale absurdly large histograms into the exact range (see MAX_EXACT_TOTAL).
    let shift = if raw_total > MAX_EXACT_TOTAL {
        (64 - raw_total.leading_zeros()) - MAX_EXACT_TOTAL.trailing_zeros()
    } else {
        0
    };
    let mut h = [0u64; 256];
    for (d, &c) in h.iter_mut().zip(hist) {
        *d = u64::from(c) >> shift;
    }
    let n: u64 = h.iter().sum();
    let (s, q) = h
        .iter()
        .zip(0u64..)
        .fold((0u64, 0u64), |(s, q), (&c, i)| (s + i * c, q + i * i * c));

    // Search. best = best_num / best_den, starting from 0/1. Empty bins are
    // skipped: their (w0, s0) equal the previous bin's, so they can only
    // tie, and ties keep the lower t.
    let mut best_t = 0u8;
    let mut best_num: u128 = 0;
    let mut best_den: u64 = 1;
    let mut best_w0 = 0u64;
    let mut w0 = 0u64;
    let mut s0 = 0u64;
    // Up to 2^18 samples (every frame within capacity) the cross products
    // fit in u128: num < 2^84, den < 2^34. Beyond, compare in 192 bits.
    let small = n <= 1 << 18;
    for (&c, t) in h.iter().zip(0u8..=255) {
        if c == 0 {
            continue;
        }
        w0 += c;
        s0 += u64::from(t) * c;
        let w1 = n - w0;
        if w1 == 0 {
            break;
        }
        let a = u128::from(s) * u128::from(w0);
        let b = u128::from(n) * u128::from(s0);
        let diff = a.abs_diff(b); // < 255 · 2^54 < 2^62
        let num = diff * diff; // < 2^124
        let den = w0 * w1; // ≤ n²/4 ≤ 2^54
        let better = if small {
            num * u128::from(best_den) > best_num * u128::from(den)
        } else {
            mul_wide(num, best_den) > mul_wide(best_num, den)
        };
        if better {
            best_t = t;
            best_num = num;
            best_den = den;
            best_w0 = w0;
        }
    }

    // η = σ_B²/σ_T² = num / (den · (N·Q − S²)).
    let total_var = u128::from(n) * u128::from(q) - u128::from(s) * u128::from(s); // < 2^72
    let separability_q16 = if best_num == 0 {
        0
    } else {
        ratio_q16(best_num, u128::from(best_den) * total_var) // den·T < 2^126
    };

    let minor = best_w0.min(n - best_w0);
    let minor_class_q16 = if n == 0 {
        0
    } else {
        ((u128::from(minor) << 16) / u128::from(n)) as u32
    };

    let (low_peak, high_peak, valley_q16) = modes(&h, best_t);
    let two_peaked = separability_q16 >= MIN_SEPARABILITY_Q16
        && valley_q16 <= MAX_VALLEY_Q16
        && minor_class_q16 >= MIN_MINOR_CLASS_Q16;
    Otsu {
        threshold: best_t,
        separability_q16,
        two_peaked,
        low_peak,
        high_peak,
        valley_q16,
        minor_class_q16,
    }
}

/// Triangular smoothing `Σ (SMOOTH_HALF + 1 − |d|) · h[i + d]` of the bins
/// in `lo..=hi` only (so one class's mass never leaks into the other's
/// mode), for every bin; the triangle, unlike a box, gives a spike a unique
/// maximum at itself. Computed as two 5-bin box sums (box ∗ box = the
/// 1‑2‑3‑4‑5‑4‑3‑2‑1 triangle), about 10 additions per bin.
fn triangle(h: &[u64; 256], lo: usize, hi: usize) -> [u64; 256] {
    const PAD: usize = SMOOTH_HALF;
    let mut a = [0u64; 256 + 2 * PAD];
    if let Some(dst) = a.get_mut(PAD..PAD + 256) {
        for (j, (d, &v)) in dst.iter_mut().zip(h).enumerate() {
            if (lo..=hi).contains(&j) {
                *d = v;
            }
        }
    }
    // b[k] = a[k−2] + … + a[k+2] (indices shifted by PAD).
    let mut b = [0u64; 256 + 2 * PAD];
    if let Some(dst) = b.get_mut(2..2 + 256 + 4) {
        for (d, w) in dst.iter_mut().zip(a.windows(5)) {
            *d = w.iter().sum();
        }
    }
    let mut out = [0u64; 256];
    for (d, w) in out.iter_mut().zip(b.get(2..).unwrap_or(&[]).windows(5)) {
        *d = w.iter().sum();
    }
    out
}

/// The modes of the smoothed histogram on each side of `t` and the depth
/// of the valley between them (see [`Otsu::valley_q16`]).
fn modes(h: &[u64; 256], t: u8) -> (u8, u8, u32) {
    let t = usize::from(t);
    // First (lowest) maximum of `v` over `lo..=hi`.
    let argmax = |v: &[u64; 256], lo: usize, hi: usize| -> (usize, u64) {
        let mut best = (lo, 0u64);
        for (i, &x) in v.iter().enumerate().take(hi + 1).skip(lo) {
            if x > best.1 {
                best = (i, x);
            }
        }
        best
    };
    let (lo_i, lo_v) = argmax(&triangle(h, 0, t), 0, t);
    let (hi_i, hi_v) = if t < 255 {
        argmax(&triangle(h, t + 1, 255), t + 1, 255)
    } else {
        (255, 0)
    };
    let peak = lo_v.min(hi_v);
    let valley_q16 = if peak == 0 {
        1 << 16
    } else {
        // Between the modes the smoothing spans both classes: a valley is
        // a dip in the whole histogram.
        let whole = triangle(h, 0, 255);
        let valley = whole
            .get(lo_i..=hi_i)
            .and_then(|v| v.iter().min())
            .copied()
            .unwrap_or(0);
        ((u128::from(valley) << 16) / u128::from(peak)).min(1 << 16) as u32
    };
    (lo_i as u8, hi_i as u8, valley_q16)
}

/// Binarises `grey` (row-major, `out.width()` bytes per row, at least
/// `out.geometry().pixels()` bytes; extra bytes are ignored) into `out`:
/// bit set where `grey > t`.
pub fn threshold(grey: &[u8], t: u8, out: &mut Mask) -> Result<(), Error> {
    let w = out.width();
    let h = out.height();
    let needed = w * h;
    let grey = grey.get(..needed).ok_or(Error::BufferTooSmall {
        needed,
        got: grey.len(),
    })?;
    let gt = GreaterThan::new(t);
    // `max(1)`: a geometry is never 0 wide, and the compiler can now see it.
    for (y, src) in grey.chunks_exact(w.max(1)).enumerate().take(h) {
        let row = out.row_mut(y);
        let mut chunks = src.chunks_exact(64);
        for (word, chunk) in row.iter_mut().zip(&mut chunks) {
            *word = gt.pack64(chunk);
        }
        let rest = chunks.remainder();
        if !rest.is_empty()
            && let Some(word) = row.get_mut(w / 64)
        {
            // Bytes past the row's end do not exist, so padding stays zero.
            *word = gt.pack_short(rest);
        }
    }
    Ok(())
}

/// `grey > t` for eight bytes at a time in a `u64` (SWAR): portable, no
/// SIMD intrinsics, and 5–10× faster than a per-byte loop here.
#[derive(Debug, Clone, Copy)]
struct GreaterThan {
    t: u8,
    /// Low seven bits of `t + 1` in every byte.
    low: u64,
    /// Whether `t + 1 ≥ 128`; `None` for `t = 255` (nothing is greater).
    high: Option<bool>,
}

impl GreaterThan {
    const H: u64 = 0x8080_8080_8080_8080;

    fn new(t: u8) -> Self {
        let y = u64::from(t) + 1; // x > t  ⇔  x ≥ y
        GreaterThan {
            t,
            low: (y & 0x7F) * 0x0101_0101_0101_0101,
            high: (t < 255).then_some(y >= 128),
        }
    }

    /// Bit `i` of the result (i < 8) is `bytes[i] ≥ t + 1`.
    #[inline(always)]
    fn pack8(&self, x: u64) -> u64 {
        let Some(high) = self.high else { return 0 };
        // Per byte: (x_low | 0x80) − y_low never borrows across bytes, and
        // its top bit says x_low ≥ y_low. Combine with the top bits.
        let ge_low = (((x & !Self::H) | Self::H) - self.low) & Self::H;
        let x_high = x & Self::H;
        let ge = if high {
            x_high & ge_low
        } else {
            x_high | ge_low
        };
        // Gather the eight top bits into the low byte (distinct partial
        // products, so no carries).
        ((ge >> 7).wrapping_mul(0x0102_0408_1020_4080)) >> 56
    }

    #[inline(always)]
    fn pack64(&self, bytes: &[u8]) -> u64 {
        let mut bits = 0u64;
        for (k, q) in bytes.chunks_exact(8).enumerate().take(8) {
            let x = q.try_into().map_or(0, u64::from_le_bytes);
            bits |= self.pack8(x) << (8 * k);
        }
        bits
    }

    /// The tail of a row (fewer than 64 bytes): whole groups of eight by
    /// SWAR, the last few one at a time.
    fn pack_short(&self, bytes: &[u8]) -> u64 {
        let mut bits = 0u64;
        let mut groups = bytes.chunks_exact(8);
        let mut n = 0u32;
        for q in (&mut groups).take(8) {
            let x = q.try_into().map_or(0, u64::from_le_bytes);
            bits |= self.pack8(x) << n;
            n += 8;
        }
        for (i, &g) in groups.remainder().iter().enumerate() {
            bits |= u64::from(g > self.t) << (n + i as u32);
        }
        bits
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::Geometry;
    use proptest::prelude::*;
    use std::vec::Vec;

    /// Slow, obvious Otsu for small histograms: class sums recomputed from
    /// scratch for every t, σ_B²·N² as the exact fraction
    /// (s0·w1 − s1·w0)² / (w0·w1), compared by cross-multiplication in u128.
    fn reference(h: &[u32; 256]) -> (u8, u32) {
        let mut best = (0u8, 0u128, 1u128);
        let mut n_total = 0u128;
        let mut s_total = 0u128;
        let mut q_total = 0u128;
        for (i, &c) in h.iter().enumerate() {
            let (i, c) = (i as u128, u128::from(c));
            n_total += c;
            s_total += i * c;
            q_total += i * i * c;
        }
        for t in 0..256usize {
            let (mut w0, mut w1, mut s0, mut s1) = (0u128, 0u128, 0u128, 0u128);
            for (i, &c) in h.iter().enumerate() {
                let c = u128::from(c);
                if i <= t {
                    w0 += c;
                    s0 += i as u128 * c;
                } else {
                    w1 += c;
                    s1 += i as u128 * c;
                }
            }
            if w0 == 0 || w1 == 0 {
                continue;
            }
            let d = (s0 * w1).abs_diff(s1 * w0);
            let num = d * d;
            let den = w0 * w1;
            if num * best.2 > best.1 * den {
                best = (t as u8, num, den);
            }
        }
        let var = n_total * q_total - s_total * s_total;
        // η = (num / den) / (var · ...): the class-sum form carries an extra
        // factor: (s0·w1 − s1·w0) = (S·w0 − N·s0), so the same η formula holds.
        let eta = if best.1 == 0 {
            0
        } else {
            ((best.1 << 16) / (best.2 * var)) as u32
        };
        (best.0, eta)
    }

    fn spikes(pairs: &[(usize, u32)]) -> [u32; 256] {
        let mut h = [0u32; 256];
        for &(i, c) in pairs {
            h[i] += c;
        }
        h
    }

    /// Deterministic pseudo-random bytes (splitmix64).
    fn noise(n: usize, seed: u64) -> Vec<u8> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = s;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                (z ^ (z >> 31)) as u8
            })
            .collect()
    }

    /// A rounded Gaussian bump of `n` samples around `mean` (integers only).
    fn bump(h: &mut [u32; 256], mean: i32, sd: i32, n: u32) {
        // Weights ∝ exp(−d²/2sd²) approximated by a table-free rational.
        let mut weights = [0u64; 256];
        let mut total = 0u64;
        for (i, w) in weights.iter_mut().enumerate() {
            let d = i as i64 - i64::from(mean);
            let x = (d * d * 1000) / i64::from(2 * sd * sd);
            // 1 / (1 + x + x²/2 + x³/6) ~ exp(−x), scaled by 1000.
            let x = x as u64;
            let denom = 1_000_000_000u64
                .saturating_add(x * 1_000_000)
                .saturating_add(x * x * 500)
                .saturating_add(x.saturating_mul(x).saturating_mul(x) / 6);
            *w = 1_000_000_000_000 / denom.max(1);
            total += *w;
        }
        for (c, w) in h.iter_mut().zip(weights) {
            *c += (u64::from(n) * w / total) as u32;
        }
    }

    #[test]
    fn histogram_counts_every_byte() {
        let mut g = noise(10_007, 1);
        // Uniform words (the fast path), aligned and not.
        g[800..1700].fill(0);
        g[3001..4000].fill(255);
        let h = histogram(&g);
        let mut naive = [0u32; 256];
        for &v in &g {
            naive[usize::from(v)] += 1;
        }
        assert_eq!(h, naive);
        let mut acc = [0u32; 256];
        histogram_accumulate(&mut acc, &g[..5000]);
        histogram_accumulate(&mut acc, &g[5000..]);
        assert_eq!(acc, naive);
        let mut full = [u32::MAX - 1; 256];
        histogram_accumulate(&mut full, &g);
        assert!(full.iter().all(|&c| c == u32::MAX || c == u32::MAX - 1));
        assert_eq!(histogram(&[]), [0; 256]);
        assert_eq!(histogram(&[7, 7, 7])[7], 3);
    }

    #[test]
    fn empty_histogram_is_flat_zero() {
        let o = otsu(&[0; 256]);
        assert_eq!(o.threshold, 0);
        assert_eq!(o.separability_q16, 0);
        assert!(!o.two_peaked);
        assert_eq!(o.minor_class_q16, 0);
    }

    #[test]
    fn single_value_is_not_two_peaked() {
        let o = otsu(&spikes(&[(200, 86_528)]));
        assert_eq!(o.separability_q16, 0);
        assert!(!o.two_peaked);
        assert_eq!(o.threshold, 0, "no split beats another: lowest t");
    }

    #[test]
    fn two_spikes_split_between_them() {
        let o = otsu(&spikes(&[(30, 50_000), (220, 36_528)]));
        assert_eq!(o.threshold, 30, "every t in 30..220 ties; lowest wins");
        assert_eq!(o.separability_q16, 65_536);
        assert!(o.two_peaked);
        assert_eq!((o.low_peak, o.high_peak), (30, 220));
        assert_eq!(o.valley_q16, 0);
    }

    #[test]
    fn flat_histogram_splits_in_the_middle_but_is_flagged() {
        let o = otsu(&[338; 256]);
        assert_eq!(o.threshold, 127);
        // Uniform distribution: η = 3/4 exactly in the continuum, a hair
        // above with 256 discrete levels.
        assert!((49_000..49_300).contains(&o.separability_q16), "{o:?}");
        assert!(!o.two_peaked);
        assert_eq!(o.valley_q16, 65_536);
    }

    #[test]
    fn uniform_noise_frame_is_flagged() {
        let o = otsu(&histogram(&noise(416 * 208, 7)));
        assert!((120..136).contains(&o.threshold), "{o:?}");
        assert!(o.separability_q16 > 45_000, "{o:?}");
        assert!(!o.two_peaked, "{o:?}");
    }

    #[test]
    fn unimodal_bump_is_flagged_bimodal_is_not() {
        let mut one = [0u32; 256];
        bump(&mut one, 120, 20, 86_528);
        let o = otsu(&one);
        assert!(!o.two_peaked, "{o:?}");
        assert!((110..130).contains(&o.threshold), "{o:?}");

        let mut two = [0u32; 256];
        bump(&mut two, 40, 12, 55_000);
        bump(&mut two, 200, 15, 31_528);
        let o = otsu(&two);
        assert!(o.two_peaked, "{o:?}");
        assert!((90..150).contains(&o.threshold), "{o:?}");
        assert!((38..=42).contains(&o.low_peak) && (198..=202).contains(&o.high_peak));
    }

    #[test]
    fn a_few_stray_pixels_are_not_a_second_mode() {
        let mut h = [0u32; 256];
        bump(&mut h, 30, 8, 86_000);
        h[250] += 300; // 0.35 % of the frame
        let o = otsu(&h);
        assert!(o.separability_q16 > MIN_SEPARABILITY_Q16, "{o:?}");
        assert!(!o.two_peaked, "{o:?}");
    }

    #[test]
    fn huge_counts_do_not_overflow() {
        let o = otsu(&[u32::MAX; 256]);
        assert_eq!(o.threshold, 127);
        assert!(!o.two_peaked);
        let o = otsu(&spikes(&[(10, u32::MAX), (240, u32::MAX)]));
        assert_eq!((o.threshold, o.separability_q16), (10, 65_536));
        assert!(o.two_peaked);
        let mut h = [0u32; 256];
        h[0] = u32::MAX;
        h[255] = 1;
        let o = otsu(&h);
        assert!(!o.two_peaked, "{o:?}");
    }

    #[test]
    fn wide_product_is_exact() {
        assert_eq!(
            mul_wide(u128::MAX, u64::MAX),
            (u64::MAX - 1, {
                // (2^128 − 1)(2^64 − 1) = 2^192 − 2^128 − 2^64 + 1
                1u128.wrapping_sub(1u128 << 64)
            })
        );
        assert_eq!(mul_wide(3, 5), (0, 15));
        assert_eq!(mul_wide(1 << 100, 1 << 40), (1 << 12, 0));
    }

    #[test]
    fn triangle_is_the_direct_weighted_sum() {
        let mut h = [0u64; 256];
        for (i, v) in noise(256, 9).into_iter().enumerate() {
            h[i] = u64::from(v) * 1000 + i as u64;
        }
        for (lo, hi) in [
            (0, 255),
            (0, 0),
            (0, 3),
            (5, 200),
            (250, 255),
            (255, 255),
            (40, 41),
        ] {
            let fast = triangle(&h, lo, hi);
            for (i, &f) in fast.iter().enumerate() {
                let mut want = 0;
                for (j, &c) in h.iter().enumerate().take(hi + 1).skip(lo) {
                    let d = i.abs_diff(j);
                    if d <= SMOOTH_HALF {
                        want += (SMOOTH_HALF + 1 - d) as u64 * c;
                    }
                }
                assert_eq!(f, want, "bin {i} of {lo}..={hi}");
            }
        }
    }

    #[test]
    fn swar_compare_is_exact_for_every_byte_pair() {
        for t in 0..=255u8 {
            let gt = GreaterThan::new(t);
            for x in 0..=255u8 {
                for lane in 0..8 {
                    // The other lanes hold values on both sides of t.
                    let mut bytes = [t, t.wrapping_add(1), 0, 255, 128, 127, x, t.wrapping_sub(1)];
                    bytes[lane] = x;
                    let want = bytes
                        .iter()
                        .enumerate()
                        .fold(0u64, |m, (i, &b)| m | (u64::from(b > t) << i));
                    assert_eq!(gt.pack8(u64::from_le_bytes(bytes)), want, "t={t} x={x}");
                }
            }
        }
    }

    #[test]
    fn threshold_packs_rows() {
        let g = Geometry::new(70, 5).unwrap();
        let mut m = Mask::new(g);
        let grey = noise(70 * 5 + 3, 3);
        threshold(&grey, 100, &mut m).unwrap();
        for y in 0..5 {
            for x in 0..70 {
                assert_eq!(m.get(x, y), grey[y * 70 + x] > 100, "({x},{y})");
            }
        }
        // padding stays zero: one more row's worth of ones would show here.
        assert_eq!(m.row(0)[1] >> 6, 0);
        assert_eq!(
            threshold(&grey[..349], 100, &mut m),
            Err(Error::BufferTooSmall {
                needed: 350,
                got: 349
            })
        );
    }

    proptest! {
        #[test]
        fn otsu_matches_reference(
            counts in prop::collection::vec(
                prop_oneof![Just(0u32), 0u32..20, 0u32..2000], 256),
        ) {
            let mut h = [0u32; 256];
            h.copy_from_slice(&counts);
            let o = otsu(&h);
            let (t, eta) = reference(&h);
            prop_assert_eq!(o.threshold, t);
            prop_assert_eq!(o.separability_q16, eta);
        }

        #[test]
        fn sparse_histograms_match_reference(
            pairs in prop::collection::vec((0usize..256, 1u32..100_000), 0..5),
        ) {
            let h = spikes(&pairs);
            let o = otsu(&h);
            prop_assert_eq!((o.threshold, o.separability_q16), reference(&h));
        }

        #[test]
        fn threshold_matches_per_pixel(
            (w, h, t, seed) in (8usize..200, 4usize..20, any::<u8>(), any::<u64>()),
        ) {
            let mut m = Mask::new(Geometry::new(w, h).unwrap());
            let grey = noise(w * h, seed);
            threshold(&grey, t, &mut m).unwrap();
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(m.get(x, y), grey[y * w + x] > t);
                }
            }
            let last = m.last_word_mask();
            for y in 0..h {
                prop_assert_eq!(m.row(y).last().unwrap() & !last, 0);
            }
        }
    }
}
