//! A mean of the net's output over each pixel's neighbourhood, before Otsu
//! (not in the paper).
//!
//! Sensor noise makes the net call single pixels of the soil plant and single
//! pixels of the crowns soil. The radius-8 closing then joins the plant specks
//! into one blob and the corridor is lost (σ 10 noise: quality 77 %).
//! Averaging the net's output is a soft majority vote: an isolated speck falls
//! below the threshold, while a straight plant/soil edge stays where it was,
//! because the mean is symmetric. Two passes of a 3×3 mean (a 5×5 tent) are
//! the default ([`crate::DetectorConfig::smooth_passes`]).

use crate::{Error, Geometry, MAX_WIDTH};

/// Most passes a configuration may ask for: each pass costs about as much as
/// Otsu, and more than a few blur the narrow far end of the corridor.
pub const MAX_PASSES: u8 = 4;

/// `passes` times [`box3`]. Errors: `passes > MAX_PASSES` →
/// [`Error::BadConfig`], and those of [`box3`].
pub fn smooth(grey: &mut [u8], geometry: Geometry, passes: u8) -> Result<(), Error> {
    if passes > MAX_PASSES {
        return Err(Error::BadConfig(
            "smoothing passes above smooth::MAX_PASSES",
        ));
    }
    for _ in 0..passes {
        box3(grey, geometry)?;
    }
    Ok(())
}

/// Replaces `grey` (row-major, `geometry`'s pixels) by its 3×3 mean, rounded
/// half up. Border pixels average the neighbours inside the image, so a
/// uniform image stays unchanged. In place, with two rows and one row of
/// column sums on the stack (4 KiB) and no other buffer. Errors: `grey`
/// shorter than the geometry → [`Error::BufferTooSmall`].
pub fn box3(grey: &mut [u8], geometry: Geometry) -> Result<(), Error> {
    let w = geometry.width();
    let h = geometry.height();
    let needed = geometry.pixels();
    let got = grey.len();
    let grey = grey
        .get_mut(..needed)
        .ok_or(Error::BufferTooSmall { needed, got })?;
    // The original values of the row above and of the row being written: by
    // the time row y is written, row y − 1 already holds its mean.
    let mut above = [0u8; MAX_WIDTH];
    let mut here = [0u8; MAX_WIDTH];
    let mut cols = [0u16; MAX_WIDTH];
    let (Some(above), Some(here), Some(cols)) =
        (above.get_mut(..w), here.get_mut(..w), cols.get_mut(..w))
    else {
        return Err(Error::BadGeometry {
            width: w,
            height: h,
        });
    };
    for y in 0..h {
        let rest = grey.get_mut(y * w..).unwrap_or(&mut []);
        let (row, next) = rest.split_at_mut(w.min(rest.len()));
        here.copy_from_slice(row);
        let next = next.get(..w).filter(|_| y + 1 < h);
        // Column sums over the rows inside the image (0..=765).
        for (c, &v) in cols.iter_mut().zip(here.iter()) {
            *c = u16::from(v);
        }
        if y > 0 {
            for (c, &v) in cols.iter_mut().zip(above.iter()) {
                *c += u16::from(v);
            }
        }
        if let Some(next) = next {
            for (c, &v) in cols.iter_mut().zip(next.iter()) {
                *c += u16::from(v);
            }
        }
        match (y > 0, next.is_some()) {
            (true, true) => mean_row::<3>(cols, row),
            _ => mean_row::<2>(cols, row),
        }
        above.copy_from_slice(here);
    }
    Ok(())
}

/// One output row from its column sums over `R` rows: the mean of each
/// pixel's three (two at the row's ends) columns. `R` is a constant so the
/// divisions compile to multiplications.
fn mean_row<const R: u16>(cols: &[u16], out: &mut [u8]) {
    // At most 9 · 255 + 4 = 2299: u16 holds every sum.
    let inner = 3 * R;
    let end = 2 * R;
    let w = cols.len().min(out.len());
    if let (Some(o), [a, b, ..]) = (out.first_mut(), cols) {
        *o = ((a + b + end / 2) / end) as u8;
    }
    if let Some(mid) = out.get_mut(1..w.saturating_sub(1)) {
        for (o, c) in mid.iter_mut().zip(cols.windows(3)) {
            if let [a, b, c] = c {
                *o = ((a + b + c + inner / 2) / inner) as u8;
            }
        }
    }
    if let (Some(o), [.., a, b]) = (out.get_mut(w.wrapping_sub(1)), cols) {
        *o = ((a + b + end / 2) / end) as u8;
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    /// The obvious mean: every in-image neighbour, one pixel at a time.
    fn reference(grey: &[u8], w: usize, h: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (mut s, mut n) = (0u32, 0u32);
                for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                    for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                        s += u32::from(grey[yy * w + xx]);
                        n += 1;
                    }
                }
                out.push(((s + n / 2) / n) as u8);
            }
        }
        out
    }

    /// ASCII pictures: `#` is 255 (plant), `.` is 0 (soil).
    fn picture(rows: &[&str]) -> (Vec<u8>, Geometry) {
        let g = Geometry::new(rows[0].len(), rows.len()).unwrap();
        let grey = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| if b == b'#' { 255 } else { 0 }))
            .collect();
        (grey, g)
    }

    /// Above 127 (Otsu's cut on a 0/255 picture) as `#`.
    fn thresholded(grey: &[u8], g: Geometry) -> Vec<std::string::String> {
        grey.chunks(g.width())
            .map(|r| r.iter().map(|&v| if v > 127 { '#' } else { '.' }).collect())
            .collect()
    }

    #[test]
    fn an_isolated_speck_disappears_and_an_edge_stays() {
        let (mut grey, g) = picture(&[
            "########........",
            "########........",
            "########.....#..",
            "###.####........",
            "########........",
            "########........",
        ]);
        box3(&mut grey, g).unwrap();
        assert_eq!(
            thresholded(&grey, g),
            [
                "########........",
                "########........",
                "########........",
                "########........",
                "########........",
                "########........",
            ]
        );
    }

    #[test]
    fn uniform_images_are_unchanged() {
        for v in [0u8, 1, 128, 254, 255] {
            let g = Geometry::new(9, 5).unwrap();
            let mut grey = std::vec![v; g.pixels()];
            smooth(&mut grey, g, MAX_PASSES).unwrap();
            assert!(grey.iter().all(|&x| x == v), "{v}");
        }
    }

    #[test]
    fn zero_passes_change_nothing_and_too_many_are_refused() {
        let g = Geometry::new(8, 4).unwrap();
        let mut grey: Vec<u8> = (0..32).map(|i| (i * 37 % 256) as u8).collect();
        let before = grey.clone();
        smooth(&mut grey, g, 0).unwrap();
        assert_eq!(grey, before);
        assert_eq!(
            smooth(&mut grey, g, MAX_PASSES + 1),
            Err(Error::BadConfig(
                "smoothing passes above smooth::MAX_PASSES"
            ))
        );
        assert_eq!(grey, before);
    }

    #[test]
    fn a_short_buffer_is_an_error() {
        let g = Geometry::new(8, 4).unwrap();
        let mut grey = [0u8; 31];
        assert_eq!(
            box3(&mut grey, g),
            Err(Error::BufferTooSmall {
                needed: 32,
                got: 31
            })
        );
    }

    proptest! {
        #[test]
        fn box3_is_the_reference_mean(
            w in 8usize..40,
            h in 4usize..20,
            seed in any::<u64>(),
            extra in 0usize..5,
        ) {
            let g = Geometry::new(w, h).unwrap();
            let mut state = seed;
            let mut grey: Vec<u8> = (0..w * h + extra)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (state >> 56) as u8
                })
                .collect();
            let want = reference(&grey, w, h);
            let tail: Vec<u8> = grey[w * h..].to_vec();
            box3(&mut grey, g).unwrap();
            prop_assert_eq!(&grey[..w * h], &want[..]);
            // Bytes past the frame are not touched.
            prop_assert_eq!(&grey[w * h..], &tail[..]);
        }
    }
}
