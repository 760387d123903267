//! Binary dilation, erosion and closing with an exact Euclidean disk on
//! bit-packed masks (the paper's Step 2.1, `strel('disk', 8)`).
//!
//! The disk of radius `r` is every offset with `dx² + dy² ≤ r²` — the honest
//! disk, not MATLAB's line-segment approximation. Outside the image counts
//! as 0 for dilation and as 1 for erosion, so a closing never eats the image
//! border (a plant column cut by the frame edge stays intact) — the padding
//! MATLAB's `imdilate`/`imerode` use, hence the paper's `imclose`. A side
//! effect: the border acts like plant for the erosion, so a background gap
//! narrower than the disk between a shape and the border is filled too.
//!
//! Kernel: the disk is a union of centred rectangles `[−w_k, w_k] × [−D_k, D_k]`
//! (one per distinct half-width `w(dy) = ⌊√(r² − dy²)⌋`). For each output row
//! the rows are OR-ed in order of growing `D_k` and, between groups, the
//! accumulator is dilated horizontally by `w_{k−1} − w_k` (Horner's scheme:
//! `H_a(H_b(x)) = H_{a+b}(x)`), so each output row costs `2r + 1` row ORs
//! and about `log₂` many word-parallel shift-ORs per half-width step.
//! Erosion is the dual: complement on load, dilate, complement on store.

use crate::{Error, MAX_WIDTH, Mask};

/// Largest radius accepted (a 33×33 disk).
pub const MAX_RADIUS: u8 = 16;

/// Words in the widest row.
const MAX_ROW_WORDS: usize = MAX_WIDTH.div_ceil(64);

/// The disk as Horner steps: start with the rows `|dy| ≤ depth[0]`, then for
/// each following step dilate horizontally by `grow[k]` and OR in the rows
/// up to `|dy| ≤ depth[k]`; finally dilate by `last_width`.
#[derive(Debug, Clone, Copy)]
struct Disk {
    /// `D_k`: vertical half-extent of rectangle `k` (increasing).
    depth: [u8; MAX_RADIUS as usize + 1],
    /// `w_{k−1} − w_k`: horizontal growth applied before adding group `k`.
    grow: [u8; MAX_RADIUS as usize + 1],
    steps: usize,
    /// The narrowest half-width (that of the rows `|dy| = r`).
    last_width: u8,
}

/// `⌊√v⌋` for small `v`, integers only.
fn isqrt(v: u32) -> u32 {
    let mut r = 0u32;
    while (r + 1) * (r + 1) <= v {
        r += 1;
    }
    r
}

impl Disk {
    fn new(radius: u8) -> Disk {
        let r = u32::from(radius.min(MAX_RADIUS));
        let mut disk = Disk {
            depth: [0; MAX_RADIUS as usize + 1],
            grow: [0; MAX_RADIUS as usize + 1],
            steps: 0,
            last_width: 0,
        };
        let mut prev_w = None;
        for dy in 0..=r {
            let w = isqrt(r * r - dy * dy) as u8;
            match prev_w {
                Some(p) if p == w => {
                    // Same half-width: rectangle k extends one row further.
                    if let Some(d) = disk
                        .steps
                        .checked_sub(1)
                        .and_then(|k| disk.depth.get_mut(k))
                    {
                        *d = dy as u8;
                    }
                }
                _ => {
                    if let (Some(d), Some(g)) = (
                        disk.depth.get_mut(disk.steps),
                        disk.grow.get_mut(disk.steps),
                    ) {
                        *d = dy as u8;
                        *g = prev_w.map_or(0, |p: u8| p - w);
                    }
                    disk.steps += 1;
                }
            }
            prev_w = Some(w);
        }
        disk.last_width = prev_w.unwrap_or(0);
        disk
    }
}

/// One symmetric horizontal dilation step: `x |= x << b | x >> b` across the
/// row's words, outside the row 0, padding cleared with `last`.
#[inline(always)]
fn spread(x: &mut [u64], b: u32, last: u64) {
    debug_assert!((1..64).contains(&b));
    let n = x.len();
    let mut prev = 0u64;
    for i in 0..n {
        let cur = x.get(i).copied().unwrap_or(0);
        let next = x.get(i + 1).copied().unwrap_or(0);
        let v = cur | (cur << b) | (prev >> (64 - b)) | (cur >> b) | (next << (64 - b));
        if let Some(d) = x.get_mut(i) {
            *d = v;
        }
        prev = cur;
    }
    if let Some(l) = x.last_mut() {
        *l &= last;
    }
}

/// Horizontal dilation by `[−w, w]`: doubling steps `1, 2, 4, …` then a
/// remainder, so `w = 8` costs 4 spreads instead of 8.
#[inline(always)]
fn hdilate(x: &mut [u64], w: u32, last: u64) {
    let mut done = 0u32; // x now covers [−done, done]
    while done < w {
        let b = (done + 1).min(w - done);
        spread(x, b, last);
        done += b;
    }
}

/// OR the (complemented if `INVERT`) row `y` of `src` into `acc`; rows
/// outside the image contribute nothing (0 for dilation, 1 → 0 for erosion).
#[inline(always)]
fn or_row<const INVERT: bool>(acc: &mut [u64], src: &Mask, y: isize, last: u64) {
    let Ok(y) = usize::try_from(y) else { return };
    let row = src.row(y);
    if INVERT {
        let n = row.len();
        for (i, (a, &s)) in acc.iter_mut().zip(row).enumerate() {
            let valid = if i + 1 == n { last } else { u64::MAX };
            *a |= !s & valid;
        }
    } else {
        for (a, &s) in acc.iter_mut().zip(row) {
            *a |= s;
        }
    }
}

fn check(radius: u8) -> Result<(), Error> {
    if radius > MAX_RADIUS {
        return Err(Error::BadConfig(
            "morphology radius exceeds MAX_RADIUS (16)",
        ));
    }
    Ok(())
}

/// Dilation (`INVERT = false`) or, by duality, erosion (`INVERT = true`).
fn morph<const INVERT: bool>(src: &Mask, radius: u8, out: &mut Mask) -> Result<(), Error> {
    check(radius)?;
    out.reset(src.geometry());
    let disk = Disk::new(radius);
    let n = src.words_per_row();
    let h = src.height() as isize;
    let last = src.last_word_mask();
    let mut buf = [0u64; MAX_ROW_WORDS];
    let acc = buf.get_mut(..n).ok_or(Error::BadGeometry {
        width: src.width(),
        height: src.height(),
    })?;
    for y in 0..h {
        acc.fill(0);
        let mut covered: isize = -1; // rows |dy| ≤ covered are in acc
        for k in 0..disk.steps {
            let depth = isize::from(disk.depth.get(k).copied().unwrap_or(0));
            let grow = u32::from(disk.grow.get(k).copied().unwrap_or(0));
            hdilate(acc, grow, last);
            for dy in covered + 1..=depth {
                if dy == 0 {
                    or_row::<INVERT>(acc, src, y, last);
                } else {
                    if y - dy >= 0 {
                        or_row::<INVERT>(acc, src, y - dy, last);
                    }
                    if y + dy < h {
                        or_row::<INVERT>(acc, src, y + dy, last);
                    }
                }
            }
            covered = depth;
        }
        hdilate(acc, u32::from(disk.last_width), last);
        let dst = out.row_mut(y as usize);
        if INVERT {
            for (i, (d, &a)) in dst.iter_mut().zip(acc.iter()).enumerate() {
                let valid = if i + 1 == n { last } else { u64::MAX };
                *d = !a & valid;
            }
        } else {
            for (d, &a) in dst.iter_mut().zip(acc.iter()) {
                *d = a;
            }
        }
    }
    Ok(())
}

/// Dilation by the disk of `radius`; pixels outside the image count as 0.
/// `out` takes `src`'s geometry.
pub fn dilate(src: &Mask, radius: u8, out: &mut Mask) -> Result<(), Error> {
    morph::<false>(src, radius, out)
}

/// Erosion by the disk of `radius`; pixels outside the image count as 1, so
/// the border itself does not erode. `out` takes `src`'s geometry.
pub fn erode(src: &Mask, radius: u8, out: &mut Mask) -> Result<(), Error> {
    morph::<true>(src, radius, out)
}

/// Closing (dilate, then erode) by the disk of `radius`: fills gaps and
/// holes narrower than the disk without growing convex shapes. `tmp` holds
/// the dilation; `out` and `tmp` take `src`'s geometry.
pub fn close(src: &Mask, radius: u8, tmp: &mut Mask, out: &mut Mask) -> Result<(), Error> {
    check(radius)?;
    dilate(src, radius, tmp)?;
    erode(tmp, radius, out)
}

#[cfg(test)]
pub(crate) mod reference {
    //! Per-pixel disk loops: the obvious definition.
    use crate::Mask;

    pub(crate) fn dilate(src: &Mask, r: u8, out: &mut Mask) {
        out.reset(src.geometry());
        let r = i64::from(r);
        let (w, h) = (src.width() as i64, src.height() as i64);
        for y in 0..h {
            for x in 0..w {
                let mut v = false;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (sx, sy) = (x + dx, y + dy);
                        if dx * dx + dy * dy <= r * r
                            && (0..w).contains(&sx)
                            && (0..h).contains(&sy)
                            && src.get(sx as usize, sy as usize)
                        {
                            v = true;
                        }
                    }
                }
                out.set(x as usize, y as usize, v);
            }
        }
    }

    pub(crate) fn erode(src: &Mask, r: u8, out: &mut Mask) {
        out.reset(src.geometry());
        let r = i64::from(r);
        let (w, h) = (src.width() as i64, src.height() as i64);
        for y in 0..h {
            for x in 0..w {
                let mut v = true;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (sx, sy) = (x + dx, y + dy);
                        let inside = (0..w).contains(&sx) && (0..h).contains(&sy);
                        if dx * dx + dy * dy <= r * r
                            && inside
                            && !src.get(sx as usize, sy as usize)
                        {
                            v = false;
                        }
                    }
                }
                out.set(x as usize, y as usize, v);
            }
        }
    }

    pub(crate) fn close(src: &Mask, r: u8) -> Mask {
        let mut tmp = src.clone();
        let mut out = src.clone();
        dilate(src, r, &mut tmp);
        erode(&tmp, r, &mut out);
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    extern crate std;
    use super::*;
    use crate::Geometry;
    use proptest::prelude::*;
    use std::string::String;

    pub(crate) fn ascii(m: &Mask) -> String {
        let mut s = String::new();
        m.write_ascii(&mut s).unwrap();
        s
    }

    /// Strips the indentation of an inline picture.
    pub(crate) fn pic(s: &str) -> String {
        let mut out = String::new();
        for l in s.lines().map(str::trim).filter(|l| !l.is_empty()) {
            out.push_str(l);
            out.push('\n');
        }
        out
    }

    /// Random masks of random geometry: widths across word boundaries, tiny
    /// sizes, densities from sparse to dense.
    pub(crate) fn masks(max_w: usize, max_h: usize) -> impl Strategy<Value = Mask> {
        (
            8..=max_w,
            4..=max_h,
            prop_oneof![
                Just(0.02),
                Just(0.1),
                Just(0.3),
                Just(0.5),
                Just(0.7),
                Just(0.95)
            ],
        )
            .prop_flat_map(|(w, h, p)| {
                (
                    Just(w),
                    Just(h),
                    prop::collection::vec(prop::bool::weighted(p), w * h),
                )
            })
            .prop_map(|(w, h, bits)| {
                let mut m = Mask::new(Geometry::new(w, h).unwrap());
                for (i, b) in bits.into_iter().enumerate() {
                    m.set(i % w, i / w, b);
                }
                m
            })
    }

    #[test]
    fn disk_shapes_are_euclidean() {
        let mut m = Mask::new(Geometry::new(9, 9).unwrap());
        m.set(4, 4, true);
        let mut out = Mask::default();
        dilate(&m, 2, &mut out).unwrap();
        assert_eq!(
            ascii(&out),
            pic("
                .........
                .........
                ....#....
                ...###...
                ..#####..
                ...###...
                ....#....
                .........
                .........
            ")
        );
        dilate(&m, 4, &mut out).unwrap();
        assert_eq!(
            ascii(&out),
            pic("
                ....#....
                ..#####..
                .#######.
                .#######.
                #########
                .#######.
                .#######.
                ..#####..
                ....#....
            ")
        );
        dilate(&m, 0, &mut out).unwrap();
        assert_eq!(out, m);
        // r = 8: 17 wide, 197 pixels (the exact Euclidean disk's count).
        let mut big = Mask::new(Geometry::new(40, 40).unwrap());
        big.set(20, 20, true);
        dilate(&big, 8, &mut out).unwrap();
        assert_eq!(out.count_ones(), 197);
        assert!(out.get(12, 20) && out.get(28, 20) && !out.get(11, 20));
        assert!(out.get(20, 12) && !out.get(20, 11) && !out.get(14, 14) && out.get(15, 14));
    }

    #[test]
    fn close_fills_gaps_keeps_border() {
        let m = Mask::from_ascii(
            "
            ................
            ..########.###..
            ..##..####.###..
            ..########.###..
            ................
            ....#...........
            ................
            ",
        )
        .unwrap();
        let (mut tmp, mut out) = (Mask::default(), Mask::default());
        close(&m, 1, &mut tmp, &mut out).unwrap();
        // The hole fills; the slit fills only where the plus cannot reach
        // in from its open ends; the one-row gap under the block bridges,
        // and so does the one-row gap to the top border, which counts as
        // set for the erosion (as in MATLAB's imclose).
        assert_eq!(
            ascii(&out),
            pic("
                ...######...#...
                ..########.###..
                ..############..
                ..########.###..
                ...###..........
                ....#...........
                ................
            ")
        );
        // Touching the border: a full mask stays full, as does a half plane.
        let mut full = Mask::new(Geometry::new(70, 20).unwrap());
        full.fill(true);
        close(&full, 8, &mut tmp, &mut out).unwrap();
        assert_eq!(out, full);
        let mut half = Mask::new(Geometry::new(70, 20).unwrap());
        for y in 0..20 {
            for x in 0..30 {
                half.set(x, y, true);
            }
        }
        close(&half, 8, &mut tmp, &mut out).unwrap();
        assert_eq!(ascii(&out), ascii(&half));
    }

    #[test]
    fn erode_treats_outside_as_set() {
        let mut full = Mask::new(Geometry::new(65, 5).unwrap());
        full.fill(true);
        let mut out = Mask::default();
        erode(&full, 3, &mut out).unwrap();
        assert_eq!(out, full);
        full.set(64, 4, false);
        erode(&full, 1, &mut out).unwrap();
        assert_eq!(out.count_ones(), 65 * 5 - 3);
        assert!(!out.get(63, 4) && !out.get(64, 3) && !out.get(64, 4));
    }

    #[test]
    fn radius_too_large_is_rejected() {
        let m = Mask::default();
        let (mut a, mut b) = (Mask::default(), Mask::default());
        let e = Err(Error::BadConfig(
            "morphology radius exceeds MAX_RADIUS (16)",
        ));
        assert_eq!(dilate(&m, 17, &mut a), e);
        assert_eq!(erode(&m, 200, &mut a), e);
        assert_eq!(close(&m, 17, &mut a, &mut b), e);
        assert!(close(&m, 16, &mut a, &mut b).is_ok());
    }

    #[test]
    fn disk_steps_for_radius_8() {
        let d = Disk::new(8);
        // Half-widths 8,7,7,7,6,6,5,3,0 for dy = 0..8.
        assert_eq!(d.steps, 6);
        assert_eq!(&d.depth[..6], &[0, 3, 5, 6, 7, 8]);
        assert_eq!(&d.grow[..6], &[0, 1, 1, 1, 2, 3]);
        assert_eq!(d.last_width, 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(160))]

        #[test]
        fn dilate_erode_close_match_reference(m in masks(150, 40), r in 0u8..=MAX_RADIUS) {
            let (mut fast, mut slow, mut tmp) = (Mask::default(), Mask::default(), Mask::default());
            dilate(&m, r, &mut fast).unwrap();
            reference::dilate(&m, r, &mut slow);
            prop_assert_eq!(ascii(&fast), ascii(&slow));
            prop_assert_eq!(&fast, &slow);
            erode(&m, r, &mut fast).unwrap();
            reference::erode(&m, r, &mut slow);
            prop_assert_eq!(&fast, &slow);
            close(&m, r, &mut tmp, &mut fast).unwrap();
            prop_assert_eq!(&fast, &reference::close(&m, r));
        }

        #[test]
        fn close_r8_matches_on_wide_masks(m in masks(300, 24)) {
            let (mut fast, mut tmp) = (Mask::default(), Mask::default());
            close(&m, 8, &mut tmp, &mut fast).unwrap();
            prop_assert_eq!(&fast, &reference::close(&m, 8));
        }
    }
}
