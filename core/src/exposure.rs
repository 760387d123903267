//! Exposure normalisation before the net: a frame shot darker or brighter is
//! seen by the net as if exposed so that its bright end sits at one level.
//!
//! Why: the net reads raw bytes, so a camera that exposes at 55 % of the
//! simulator's level made the trained net lose 13 points of precision while
//! still calling most frames confident (sim/README.md, "Photometric
//! robustness"). Training on exposure-varied copies fixes that only at a cost
//! on normal frames; this costs nothing on them.
//!
//! How: the gain `k` maps the 98th percentile of each pixel's brightest
//! channel to [`TARGET`]. Instead of scaling 260 k input bytes, the net's
//! first-layer input weights are scaled once per frame (`w·(k·x) = (k·w)·x`;
//! the biases stay), so the per-pixel work is one histogram pass. Only nets
//! trained this way ask for it ([`Weights::normalises_exposure`]); the
//! trainer uses [`gain_q8`] and the same `k` in float.

use crate::FrameView;
use crate::weights::{BIAS_LANE, INPUTS, SHIFT1_MIN, Weights};

/// Level the bright end is mapped to (of 255).
pub const TARGET: u32 = 215;
/// Share of pixels at or below the bright end, in thousandths.
pub const PERCENTILE_PER_MILLE: u32 = 980;
/// Smallest and largest gain, ×256 (¼× to 4×): a black or blown-out frame
/// is not stretched without bound.
pub const GAIN_Q8_MIN: u16 = 64;
/// See [`GAIN_Q8_MIN`].
pub const GAIN_Q8_MAX: u16 = 1024;
/// The gain that changes nothing.
pub const UNITY_Q8: u16 = 256;

/// The frame's gain ×256: `round(256·TARGET / p)` with `p` the
/// [`PERCENTILE_PER_MILLE`] percentile of `max(R, G, B)` over every pixel,
/// clamped to [`GAIN_Q8_MIN`]..=[`GAIN_Q8_MAX`].
pub fn gain_q8(frame: &FrameView) -> u16 {
    let mut hist = [0u32; 256];
    let mut n = 0u32;
    for y in 0..frame.height() {
        for px in frame.row(y).chunks_exact(3) {
            let m = px.iter().copied().max().unwrap_or(0);
            if let Some(h) = hist.get_mut(usize::from(m)) {
                *h += 1;
            }
            n += 1;
        }
    }
    gain_from_histogram(&hist, n)
}

/// [`gain_q8`] from a histogram of `n` pixels' brightest channel.
pub fn gain_from_histogram(hist: &[u32; 256], n: u32) -> u16 {
    let want = (u64::from(n) * u64::from(PERCENTILE_PER_MILLE)).div_ceil(1000);
    let mut seen = 0u64;
    let mut p = 255u32;
    for (v, &h) in (0u32..).zip(hist.iter()) {
        seen += u64::from(h);
        if seen >= want {
            p = v;
            break;
        }
    }
    let p = p.max(1);
    let g = (256 * TARGET + p / 2) / p;
    g.clamp(u32::from(GAIN_Q8_MIN), u32::from(GAIN_Q8_MAX)) as u16
}

/// `round(v / 2^r)`, halves away from zero (exact integer arithmetic).
fn shift_round(v: i32, r: u32) -> i32 {
    if r == 0 {
        return v;
    }
    let half = 1i32 << (r - 1);
    if v >= 0 {
        (v + half) >> r
    } else {
        -((-v + half) >> r)
    }
}

impl Weights {
    /// This net with its input weights scaled by `gain_q8 / 256` (biases
    /// as they are): the net for a frame whose bytes were multiplied by that
    /// gain. Where a scaled weight leaves `i16`, layer 1 gives up fractional
    /// bits (`shift1` falls, every value rounded) until it fits; at
    /// [`SHIFT1_MIN`] the values saturate instead. The result is a raw-input
    /// net (`normalises_exposure` false) for that frame's bytes, so
    /// [`crate::net::segment`] never scales it a second time.
    pub fn exposed(&self, gain_q8: u16) -> Weights {
        let g = i32::from(gain_q8);
        let mut scaled = [[0i32; BIAS_LANE + 1]; crate::weights::HIDDEN];
        let mut peak = 0i32;
        for (dst, src) in scaled.iter_mut().zip(&self.w1) {
            for (i, (d, &q)) in dst.iter_mut().zip(src.iter()).enumerate() {
                *d = if i < INPUTS {
                    shift_round(i32::from(q) * g, 8)
                } else {
                    i32::from(q)
                };
                peak = peak.max(d.abs());
            }
        }
        let mut r = 0u32;
        while (peak >> r) > i32::from(i16::MAX)
            && u32::from(self.shift1) > u32::from(SHIFT1_MIN) + r
        {
            r += 1;
        }
        let mut out = self.clone();
        out.exposure = false;
        out.shift1 = self.shift1 - r as u8;
        for (dst, src) in out.w1.iter_mut().zip(&scaled) {
            for (d, &v) in dst.iter_mut().zip(src) {
                let v = shift_round(v, r);
                *d = v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::{FloatWeights, HIDDEN};

    fn frame_of(value: [u8; 3], bright: [u8; 3], bright_every: usize) -> [u8; 100 * 3] {
        let mut out = [0u8; 300];
        for (i, px) in out.chunks_exact_mut(3).enumerate() {
            px.copy_from_slice(if i % bright_every == 0 {
                &bright
            } else {
                &value
            });
        }
        out
    }

    #[test]
    fn the_gain_maps_the_bright_end_to_the_target() {
        // 100 pixels of max channel 100: p98 = 100, gain 215/100.
        let f = frame_of([20, 100, 40], [20, 100, 40], 1);
        let v = FrameView::new(&f, 10, 10).unwrap();
        assert_eq!(gain_q8(&v), ((256 * 215 + 50) / 100) as u16);
        // One pixel in 50 brighter (2 %) does not move the 98th percentile;
        // one in 25 (4 %) does.
        let f = frame_of([0, 100, 0], [250, 0, 0], 50);
        let v = FrameView::new(&f, 10, 10).unwrap();
        assert_eq!(gain_q8(&v), 550);
        let f = frame_of([0, 100, 0], [250, 0, 0], 25);
        let v = FrameView::new(&f, 10, 10).unwrap();
        assert_eq!(gain_q8(&v), ((256 * 215 + 125) / 250) as u16);
    }

    #[test]
    fn black_and_white_frames_clamp_the_gain() {
        let black = [0u8; 300];
        let v = FrameView::new(&black, 10, 10).unwrap();
        assert_eq!(gain_q8(&v), GAIN_Q8_MAX);
        let white = [255u8; 300];
        let v = FrameView::new(&white, 10, 10).unwrap();
        assert_eq!(gain_q8(&v), 216);
        let mut hist = [0u32; 256];
        hist[255] = 1;
        assert_eq!(gain_from_histogram(&hist, 1), 216);
        assert_eq!(gain_from_histogram(&[0; 256], 0), GAIN_Q8_MAX);
    }

    #[test]
    fn unity_gain_changes_nothing_and_the_bias_never_scales() {
        let w = Weights::colour_rule();
        assert_eq!(w.exposed(UNITY_Q8), w);
        // The scaled net reads raw bytes: segment must not scale it again.
        let marked = w.clone().with_exposure_normalised(true);
        assert_eq!(marked.exposed(UNITY_Q8), w);
        let e = w.exposed(512);
        assert_eq!(e.shift1(), w.shift1());
        for (a, b) in e.w1.iter().zip(&w.w1) {
            assert_eq!(a[BIAS_LANE], b[BIAS_LANE]);
            for i in 0..INPUTS {
                assert_eq!(i32::from(a[i]), 2 * i32::from(b[i]));
            }
        }
    }

    #[test]
    fn a_gain_that_overflows_i16_gives_up_fractional_bits() {
        let mut f = FloatWeights::default();
        f.w1[0][0] = 60.0; // near the top of i16 at the chosen shift
        f.b1[0] = -3.0;
        f.w2[0] = 1.0;
        let w = Weights::quantise(&f).unwrap();
        let e = w.exposed(4 * 256);
        assert_eq!(e.shift1(), w.shift1() - 2);
        // The value is still ≈ 240 and the bias ≈ −3 at the new scale.
        let s = f64::from(1u32 << e.shift1());
        assert!((f64::from(e.w1[0][0]) / s - 240.0).abs() < 0.1);
        assert!((f64::from(e.w1[0][BIAS_LANE]) / s + 3.0).abs() < 0.1);
        for row in e.w1.iter().take(HIDDEN) {
            assert!(row[INPUTS + 1..].iter().all(|&q| q == 0));
        }
    }

    #[test]
    fn rounding_is_symmetric() {
        assert_eq!(shift_round(3, 1), 2);
        assert_eq!(shift_round(-3, 1), -2);
        assert_eq!(shift_round(5, 2), 1);
        assert_eq!(shift_round(-5, 2), -1);
        assert_eq!(shift_round(6, 2), 2);
        assert_eq!(shift_round(-6, 2), -2);
        assert_eq!(shift_round(7, 0), 7);
    }
}
