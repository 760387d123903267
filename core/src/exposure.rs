//! Exposure normalisation before the net: a frame shot darker, brighter or
//! flatter is seen by the net as if its dark and bright ends sat at fixed
//! levels.
//!
//! Why: the net reads raw bytes, so a camera that exposes at 55 % of the
//! simulator's level made the trained net lose 13 points of precision while
//! still calling most frames confident (sim/README.md, "Photometric
//! robustness"). Training on exposure-varied copies fixes that only at a cost
//! on normal frames; this costs nothing on them. A gain alone (session 17,
//! [`InputMode::Gain`]) cannot undo another tone curve: at gamma 1.5 the
//! shadows on the soil sink and read as plant. The affine map of session 18
//! ([`InputMode::Affine`]) lifts a sunken dark end too.
//!
//! How: from the histogram of each pixel's brightest channel, the gain `k`
//! maps the 98th percentile to [`TARGET`]; in affine mode the 2nd percentile
//! goes to [`LOW_TARGET`] as well (`x' = k·x + o`), but only upwards (`o ≥
//! 0`): a dark end above the target is left to the gain. Lowering it would
//! undo flat contrast, but a frame of soil alone (a row's end, winter shrubs
//! the colour of the soil) has the same percentiles as a flat one, and
//! stretching it makes its darker soil read as plant: in winter 10 of 30
//! frames became confident, 3 of them badly wrong, and a row's end was no
//! longer seen. Instead of mapping 260 k
//! input bytes, the net's first layer is changed once per frame:
//! `w·(k·x + o) + b = (k·w)·x + (b + o·Σw)`, so the per-pixel work is one
//! histogram pass. Only nets trained this way ask for it
//! ([`Weights::input_mode`]); the trainer uses [`normalisation`] and the same
//! map in float ([`crate::weights::FloatWeights::forward_normalised`]).

use crate::FrameView;
use crate::weights::{BIAS_LANE, INPUTS, InputMode, SHIFT1_MIN, Weights};

/// Level the bright end is mapped to (of 255).
pub const TARGET: u32 = 215;
/// Share of pixels at or below the bright end, in thousandths.
pub const PERCENTILE_PER_MILLE: u32 = 980;
/// Level the dark end is mapped to in affine mode: the mean over the
/// simulator's paper-split frames of their 2nd percentile after the gain
/// alone (62.7), so a typical frame keeps its shadows.
pub const LOW_TARGET: u32 = 63;
/// Share of pixels at or below the dark end, in thousandths.
pub const LOW_PERCENTILE_PER_MILLE: u32 = 20;
/// Smallest and largest gain, ×256 (¼× to 4×): a black or blown-out frame
/// is not stretched without bound.
pub const GAIN_Q8_MIN: u16 = 64;
/// See [`GAIN_Q8_MIN`].
pub const GAIN_Q8_MAX: u16 = 1024;
/// The gain that changes nothing.
pub const UNITY_Q8: u16 = 256;

/// One frame's input map `x' = (gain_q8 · x + offset_q8) / 256`, per
/// channel byte `x`, unclamped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Normalisation {
    /// The gain ×256.
    pub gain_q8: u16,
    /// The offset ×256, in bytes (negative where the dark end is lowered).
    pub offset_q8: i32,
}

impl Normalisation {
    /// The map that changes nothing (raw nets).
    pub const IDENTITY: Normalisation = Normalisation {
        gain_q8: UNITY_Q8,
        offset_q8: 0,
    };

    /// The gain as a float (the trainer's side).
    pub fn gain(self) -> f32 {
        f32::from(self.gain_q8) / 256.0
    }

    /// The offset in bytes as a float (the trainer's side).
    pub fn offset(self) -> f32 {
        self.offset_q8 as f32 / 256.0
    }
}

/// Histogram of each pixel's brightest channel, and the pixel count.
pub fn brightness_histogram(frame: &FrameView) -> ([u32; 256], u32) {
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
    (hist, n)
}

/// The frame's gain ×256 alone ([`InputMode::Gain`]): `round(256·TARGET /
/// p)` with `p` the [`PERCENTILE_PER_MILLE`] percentile of `max(R, G, B)`
/// over every pixel, clamped to [`GAIN_Q8_MIN`]..=[`GAIN_Q8_MAX`].
pub fn gain_q8(frame: &FrameView) -> u16 {
    let (hist, n) = brightness_histogram(frame);
    gain_from_histogram(&hist, n)
}

/// The map a net of input `mode` needs for `frame`.
pub fn normalisation(frame: &FrameView, mode: InputMode) -> Normalisation {
    if mode == InputMode::Raw {
        return Normalisation::IDENTITY;
    }
    let (hist, n) = brightness_histogram(frame);
    normalisation_from_histogram(&hist, n, mode)
}

/// [`normalisation`] from a histogram of `n` pixels' brightest channel.
/// Affine: `k = round(256·(TARGET − LOW_TARGET) / (hi − lo))` clamped like
/// the gain (`hi − lo` at least 1), and the offset puts `lo` at
/// [`LOW_TARGET`] exactly: `offset_q8 = 256·LOW_TARGET − k·lo`; where that
/// offset would be negative, the gain alone (the two agree at offset 0).
pub fn normalisation_from_histogram(hist: &[u32; 256], n: u32, mode: InputMode) -> Normalisation {
    match mode {
        InputMode::Raw => Normalisation::IDENTITY,
        InputMode::Gain => Normalisation {
            gain_q8: gain_from_histogram(hist, n),
            offset_q8: 0,
        },
        InputMode::Affine => {
            let lo = percentile(hist, n, LOW_PERCENTILE_PER_MILLE);
            let hi = percentile(hist, n, PERCENTILE_PER_MILLE);
            let span = hi.saturating_sub(lo).max(1);
            let g = (256 * (TARGET - LOW_TARGET) + span / 2) / span;
            let gain_q8 = g.clamp(u32::from(GAIN_Q8_MIN), u32::from(GAIN_Q8_MAX)) as u16;
            let offset_q8 = (256 * LOW_TARGET) as i32 - i32::from(gain_q8) * lo as i32;
            if offset_q8 < 0 {
                // The dark end is lowered only by the gain: a frame of soil alone (a row's
                // end, winter shrubs) looks like a flat frame to percentiles, and stretching
                // it would make its darker soil read as plant.
                return Normalisation {
                    gain_q8: gain_from_histogram(hist, n),
                    offset_q8: 0,
                };
            }
            Normalisation { gain_q8, offset_q8 }
        }
    }
}

/// Smallest value `v` with at least `per_mille`/1000 of the `n` pixels at or
/// below it (255 for an empty histogram).
fn percentile(hist: &[u32; 256], n: u32, per_mille: u32) -> u32 {
    let want = (u64::from(n) * u64::from(per_mille)).div_ceil(1000);
    let mut seen = 0u64;
    for (v, &h) in (0u32..).zip(hist.iter()) {
        seen += u64::from(h);
        if seen >= want {
            return v;
        }
    }
    255
}

/// [`gain_q8`] from a histogram of `n` pixels' brightest channel.
pub fn gain_from_histogram(hist: &[u32; 256], n: u32) -> u16 {
    let p = percentile(hist, n, PERCENTILE_PER_MILLE).max(1);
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

/// `round(v / d)` for `d > 0`, halves away from zero.
fn div_round(v: i64, d: i64) -> i64 {
    if v >= 0 {
        (v + d / 2) / d
    } else {
        -((-v + d / 2) / d)
    }
}

impl Weights {
    /// [`Self::normalised`] with a gain alone.
    pub fn exposed(&self, gain_q8: u16) -> Weights {
        self.normalised(Normalisation {
            gain_q8,
            offset_q8: 0,
        })
    }

    /// This net for a frame whose bytes were mapped by `n`: the input weights
    /// scaled by the gain, and each hidden bias moved by `o·Σw` (rounded to
    /// the bias lane's step, which is 255 times an input weight's). Where a
    /// value leaves `i16`, layer 1 gives up fractional bits (`shift1` falls,
    /// every value rounded) until it fits; at [`SHIFT1_MIN`] the values
    /// saturate instead. The result is a raw-input net for that frame's
    /// bytes, so [`crate::net::segment`] never maps it a second time.
    pub fn normalised(&self, n: Normalisation) -> Weights {
        let g = i32::from(n.gain_q8);
        let mut scaled = [[0i32; BIAS_LANE + 1]; crate::weights::HIDDEN];
        let mut peak = 0i32;
        for (dst, src) in scaled.iter_mut().zip(&self.w1) {
            // Σw in weight steps; the offset adds o·Σw to the sum, which the
            // bias lane (input 255) carries as o·Σw / 255.
            let sum: i64 = src.iter().take(INPUTS).map(|&q| i64::from(q)).sum();
            let shift = div_round(sum * i64::from(n.offset_q8), 256 * 255);
            for (i, (d, &q)) in dst.iter_mut().zip(src.iter()).enumerate() {
                *d = if i < INPUTS {
                    shift_round(i32::from(q) * g, 8)
                } else {
                    let b = i64::from(q) + shift;
                    b.clamp(i64::from(i32::MIN / 2), i64::from(i32::MAX / 2)) as i32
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
        out.input = InputMode::Raw;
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
        let marked = w.clone().with_input_mode(InputMode::Gain);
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
    fn the_affine_map_pins_both_ends() {
        // Max channel 40 on 10 % of the pixels, 100 on 80 %, 140 on 10 %:
        // p2 = 40, p98 = 140.
        let mut hist = [0u32; 256];
        hist[40] = 10;
        hist[100] = 80;
        hist[140] = 10;
        let n = normalisation_from_histogram(&hist, 100, InputMode::Affine);
        let at = |x: i32| (i32::from(n.gain_q8) * x + n.offset_q8) as f32 / 256.0;
        assert_eq!(at(40), LOW_TARGET as f32);
        assert!((at(140) - TARGET as f32).abs() < 0.5, "{}", at(140));
        assert_eq!(n.gain_q8, ((256 * 152 + 50) / 100) as u16);
        // Gain mode: the same histogram, the bright end alone.
        let g = normalisation_from_histogram(&hist, 100, InputMode::Gain);
        assert_eq!(
            (g.gain_q8, g.offset_q8),
            (gain_from_histogram(&hist, 100), 0)
        );
        assert_eq!(
            normalisation_from_histogram(&hist, 100, InputMode::Raw),
            Normalisation::IDENTITY
        );
        // A dark end above the target (flat contrast, soil alone) is not
        // pulled down: the gain alone, as in gain mode.
        let mut flat = [0u32; 256];
        flat[90] = 100;
        let n = normalisation_from_histogram(&flat, 100, InputMode::Affine);
        assert_eq!(n, normalisation_from_histogram(&flat, 100, InputMode::Gain));
        let mut soil = [0u32; 256];
        soil[120] = 10;
        soil[200] = 90;
        let n = normalisation_from_histogram(&soil, 100, InputMode::Affine);
        assert_eq!(
            (n.gain_q8, n.offset_q8),
            (gain_from_histogram(&soil, 100), 0)
        );
        // A dark end just at the target after the gain: both maps agree.
        let mut edge = [0u32; 256];
        edge[50] = 10;
        edge[170] = 90;
        let a = normalisation_from_histogram(&edge, 100, InputMode::Affine);
        let g = normalisation_from_histogram(&edge, 100, InputMode::Gain);
        let at = |n: Normalisation, x: i32| (i32::from(n.gain_q8) * x + n.offset_q8) as f32 / 256.0;
        for x in [50, 170] {
            assert!((at(a, x) - at(g, x)).abs() < 1.5, "{x}: {a:?} {g:?}");
        }
    }

    #[test]
    fn an_offset_moves_only_the_biases() {
        let mut rng = crate::weights::tests::TestRng(5);
        let f = crate::weights::tests::random_float_net(&mut rng, 1.0);
        let w = Weights::quantise(&f).unwrap();
        let o = Normalisation {
            gain_q8: UNITY_Q8,
            offset_q8: 256 * 20,
        };
        let m = w.normalised(o);
        // A bias pushed past i16 costs layer 1 fractional bits (r of them).
        let r = u32::from(w.shift1() - m.shift1());
        assert!(r <= 2, "{r}");
        for (a, b) in m.w1.iter().zip(&w.w1) {
            for i in 0..INPUTS {
                assert_eq!(i32::from(a[i]), shift_round(i32::from(b[i]), r));
            }
            let sum: i64 = b[..INPUTS].iter().map(|&q| i64::from(q)).sum();
            let want = i64::from(b[BIAS_LANE]) + div_round(sum * 20, 255);
            let want = shift_round(want as i32, r).clamp(-32768, 32767);
            assert_eq!(i32::from(a[BIAS_LANE]), want);
        }
        // Inputs x read by the moved net as x + 20 by the original one.
        let x = [7u8; INPUTS];
        let shifted = [27u8; INPUTS];
        let d =
            i32::from(crate::net::classify(&m, &x)) - i32::from(crate::net::classify(&w, &shifted));
        assert!(d.abs() <= 2, "{d}");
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
