//! Step 2: the paper's noise removal (Fig. 7) and the plant/soil edge.
//!
//! `close(r) → keep plant regions ≥ 2nd-largest area → invert → keep soil
//! regions ≥ largest area`. The first filter keeps the two plant columns and
//! drops weeds on the soil; the second keeps the soil corridor and fills bare
//! holes inside the columns. The result is the soil mask the template fit
//! scores against.
//!
//! Degenerate cases, decided here:
//! - **one plant region**: the threshold is its own area, so it is kept;
//! - **no plant** (empty after closing): nothing is kept, the whole frame is
//!   one soil region and the soil mask is full;
//! - **no soil** (the kept plant covers the frame): the soil mask is empty
//!   and `soil_regions = 0`;
//! - **ties**: "≥" keeps every region whose area equals the threshold, so
//!   areas 900, 500, 500 keep all three plant regions and two equal largest
//!   soil regions are both kept.
//!
//! Later stages judge such frames (the fit's confidence); this stage never
//! fails on content, only on a bad radius or a labeller overflow.

use crate::label::Labeler;
use crate::morph::close;
use crate::{Error, Mask};

/// What the filtering saw: the paper's Table 2 and 3 in numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DenoiseStats {
    /// 4-connected plant regions after the closing (Table 2's count).
    pub plant_regions: u32,
    /// Area threshold for plant regions: the 2nd-largest area, the only
    /// area if there is one region, 0 if there is none.
    pub plant_min_area: u32,
    /// 4-connected soil regions after the first filter (Table 3's count).
    pub soil_regions: u32,
    /// Pixels in the final soil mask (the largest soil area unless tied).
    pub soil_area: u32,
}

/// The paper's Step 2 exactly: close(radius) → keep plant regions ≥
/// 2nd-largest area → invert → keep soil regions ≥ largest → `soil`
/// (soil = 1).
///
/// `tmp` is scratch (it ends holding the soil mask too); `soil` doubles as
/// scratch on the way, so the pipeline needs only three masks (the
/// workspace budget). All outputs take `plant`'s geometry. Errors: `radius >
/// MAX_RADIUS` → [`Error::BadConfig`]; more provisional regions than the
/// labeller holds → [`Error::TooManyRegions`].
pub fn paper_denoise(
    plant: &Mask,
    radius: u8,
    labeler: &mut Labeler,
    tmp: &mut Mask,
    soil: &mut Mask,
) -> Result<DenoiseStats, Error> {
    // Closed plant mask in `tmp` (`soil` is the closing's scratch).
    close(plant, radius, soil, tmp)?;
    let plant_regions = labeler.label(tmp)?;
    let plant_min_area = labeler
        .kth_largest_area(2)
        .or_else(|| labeler.kth_largest_area(1))
        .unwrap_or(0);
    labeler.keep_min_area(tmp, plant_min_area, soil)?;
    // Soil candidates: everything but the kept plant regions.
    soil.invert();
    let soil_regions = labeler.label(soil)?;
    let soil_min_area = labeler.kth_largest_area(1).unwrap_or(0);
    labeler.keep_min_area(soil, soil_min_area, tmp)?;
    soil.copy_from(tmp);
    Ok(DenoiseStats {
        plant_regions: plant_regions as u32,
        plant_min_area,
        soil_regions: soil_regions as u32,
        soil_area: soil.count_ones(),
    })
}

/// Edge of the soil mask: soil pixels with a 4-neighbour non-soil pixel
/// inside the image (the image border itself is no edge; the paper's
/// Fig. 15). `out` takes `soil`'s geometry.
pub fn edges(soil: &Mask, out: &mut Mask) -> Result<(), Error> {
    out.reset(soil.geometry());
    let n = soil.words_per_row();
    let h = soil.height();
    let last = soil.last_word_mask();
    for y in 0..h {
        let row = soil.row(y);
        let up = if y > 0 { soil.row(y - 1) } else { &[] };
        let down = if y + 1 < h { soil.row(y + 1) } else { &[] };
        let dst = out.row_mut(y);
        for (i, d) in dst.iter_mut().enumerate().take(n) {
            let valid = if i + 1 == n { last } else { u64::MAX };
            let w = row.get(i).copied().unwrap_or(0);
            // Outside the image counts as soil, so padding bits are soil here.
            let s = w | !valid;
            let prev = if i == 0 {
                u64::MAX
            } else {
                row.get(i - 1).copied().unwrap_or(u64::MAX)
            };
            let next = row.get(i + 1).copied().unwrap_or(u64::MAX);
            let left = (s << 1) | (prev >> 63);
            let right = (s >> 1) | (next << 63);
            let above = up.get(i).copied().unwrap_or(u64::MAX);
            let below = down.get(i).copied().unwrap_or(u64::MAX);
            *d = w & !(left & right & above & below) & valid;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::label::reference::{flood, keep_min_area};
    use crate::morph::tests::{ascii, masks, pic};
    use crate::morph::{MAX_RADIUS, reference};
    use crate::{Geometry, HEIGHT, WIDTH};
    use proptest::prelude::*;
    use std::vec::Vec;

    struct Buffers {
        labeler: Labeler,
        tmp: Mask,
        soil: Mask,
    }

    impl Buffers {
        fn new() -> Self {
            Buffers {
                labeler: Labeler::new(),
                tmp: Mask::default(),
                soil: Mask::default(),
            }
        }

        fn run(&mut self, plant: &Mask, r: u8) -> Result<DenoiseStats, Error> {
            paper_denoise(plant, r, &mut self.labeler, &mut self.tmp, &mut self.soil)
        }
    }

    /// Step 2 from the per-pixel references, read off the paper.
    fn reference_denoise(plant: &Mask, r: u8) -> (Mask, DenoiseStats) {
        let closed = reference::close(plant, r);
        let (_, mut areas) = flood(&closed);
        let plant_regions = areas.len() as u32;
        areas.sort_unstable_by(|a, b| b.cmp(a));
        let plant_min_area = areas.get(1).or(areas.first()).copied().unwrap_or(0);
        let mut soil = keep_min_area(&closed, plant_min_area);
        soil.invert();
        let (_, soil_areas) = flood(&soil);
        let largest = soil_areas.iter().copied().max().unwrap_or(0);
        let soil = keep_min_area(&soil, largest);
        let stats = DenoiseStats {
            plant_regions,
            plant_min_area,
            soil_regions: soil_areas.len() as u32,
            soil_area: soil.count_ones(),
        };
        (soil, stats)
    }

    fn reference_edges(soil: &Mask) -> Mask {
        let mut out = Mask::new(soil.geometry());
        let (w, h) = (soil.width() as i64, soil.height() as i64);
        for y in 0..h {
            for x in 0..w {
                if !soil.get(x as usize, y as usize) {
                    continue;
                }
                let edge = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| {
                    let (nx, ny) = (x + dx, y + dy);
                    (0..w).contains(&nx)
                        && (0..h).contains(&ny)
                        && !soil.get(nx as usize, ny as usize)
                });
                out.set(x as usize, y as usize, edge);
            }
        }
        out
    }

    #[test]
    fn fixture_two_columns_weed_and_hole() {
        // Columns with a bare hole (left) and a one-pixel notch (right),
        // a weed and a speck on the soil.
        let plant = Mask::from_ascii(
            "
            #####..........#####
            #####..........#####
            #...#.....##...#####
            #...#.....##...#####
            #...#..........#.###
            #####.....#....#####
            #####..........#####
            ",
        )
        .unwrap();
        let mut b = Buffers::new();
        let stats = b.run(&plant, 1).unwrap();
        assert_eq!(
            ascii(&b.soil),
            pic("
                .....##########.....
                .....##########.....
                .....##########.....
                .....##########.....
                .....##########.....
                .....##########.....
                .....##########.....
            ")
        );
        // Closing fills the notch and the hole's corners, not its middle
        // plus; regions: the columns (35, 30), weed, speck; soil: corridor
        // and what is left of the hole.
        assert_eq!(
            stats,
            DenoiseStats {
                plant_regions: 4,
                plant_min_area: 30,
                soil_regions: 2,
                soil_area: 70
            }
        );
        let mut e = Mask::default();
        edges(&b.soil, &mut e).unwrap();
        assert_eq!(
            ascii(&e),
            pic("
                .....#........#.....
                .....#........#.....
                .....#........#.....
                .....#........#.....
                .....#........#.....
                .....#........#.....
                .....#........#.....
            ")
        );
    }

    #[test]
    fn degenerate_frames() {
        let g = Geometry::new(40, 10).unwrap();
        let mut b = Buffers::new();
        // No plant: the whole frame is soil.
        let empty = Mask::new(g);
        let s = b.run(&empty, 8).unwrap();
        assert_eq!(
            s,
            DenoiseStats {
                plant_regions: 0,
                plant_min_area: 0,
                soil_regions: 1,
                soil_area: 400
            }
        );
        assert_eq!(b.soil.count_ones(), 400);
        // All plant: no soil at all.
        let mut full = Mask::new(g);
        full.fill(true);
        let s = b.run(&full, 8).unwrap();
        assert_eq!(
            s,
            DenoiseStats {
                plant_regions: 1,
                plant_min_area: 400,
                soil_regions: 0,
                soil_area: 0
            }
        );
        assert_eq!(b.soil.count_ones(), 0);
        // One plant region is kept.
        let one = Mask::from_ascii("##......\n##......\n........\n........").unwrap();
        let s = b.run(&one, 0).unwrap();
        assert_eq!((s.plant_regions, s.plant_min_area, s.soil_area), (1, 4, 28));
        // Ties at the 2nd-largest area keep every tied region; tied soil too.
        let tie = Mask::from_ascii(
            "
            ###.##.##.
            ###.##.##.
            ###.##.##.
            ..........
            #.........
            ",
        )
        .unwrap();
        let s = b.run(&tie, 0).unwrap();
        assert_eq!((s.plant_regions, s.plant_min_area), (4, 6));
        assert_eq!((s.soil_regions, s.soil_area), (1, 50 - 9 - 6 - 6));
        let stripes = Mask::from_ascii(
            "
            ....#....
            ....#....
            ....#....
            ....#....
            ",
        )
        .unwrap();
        let s = b.run(&stripes, 0).unwrap();
        assert_eq!(
            (s.soil_regions, s.soil_area),
            (2, 32),
            "equal soil halves both kept"
        );
    }

    #[test]
    fn radius_too_large() {
        let mut b = Buffers::new();
        assert!(matches!(
            b.run(&Mask::default(), MAX_RADIUS + 1),
            Err(Error::BadConfig(_))
        ));
    }

    #[test]
    fn noise_frame_overflows_cleanly_without_closing() {
        let mut m = Mask::default();
        for y in 0..HEIGHT {
            for x in 0..WIDTH {
                m.set(x, y, (x + y) % 2 == 0);
            }
        }
        let mut b = Buffers::new();
        assert_eq!(
            b.run(&m, 0),
            Err(Error::TooManyRegions {
                capacity: crate::label::MAX_LABELS
            })
        );
        // With the paper's closing the checkerboard becomes one plant region.
        let s = b.run(&m, 8).unwrap();
        assert_eq!((s.plant_regions, s.soil_area), (1, 0));
    }

    /// The paper's Table 2/3 behaviour on a synthetic 416×208 frame: the soil
    /// corridor of image 101's fitted octagon, weeds on the soil, bare holes
    /// in the columns, salt-and-pepper noise.
    #[test]
    fn synthetic_two_columns_with_weeds() {
        let xs = [148i64, 278, 368, 407, 407, 70, 42, 87]; // x1..x8
        let bound = |a: i64, b: i64, y: i64, y0: i64| a + ((b - a) * (y - y0) + 34) / 69;
        let corridor = |x: i64, y: i64| {
            let (l, r) = match y {
                0..=68 => (bound(xs[0], xs[7], y, 0), bound(xs[1], xs[2], y, 0)),
                69..=137 => (bound(xs[7], xs[6], y, 69), bound(xs[2], xs[3], y, 69)),
                _ => (bound(xs[6], xs[5], y, 138), bound(xs[3], xs[4], y, 138)),
            };
            l < x && x < r
        };
        let disk =
            |x: i64, y: i64, cx: i64, cy: i64, r: i64| (x - cx).pow(2) + (y - cy).pow(2) <= r * r;
        let weeds = [
            (200, 40, 4),
            (250, 110, 6),
            (180, 170, 3),
            (300, 190, 5),
            (230, 60, 2),
        ];
        let big_holes = [(35, 110, 14), (380, 40, 12)];
        let small_holes = [(20, 180, 3), (400, 150, 4), (60, 20, 2)];
        let mut rng = 0x2545_F491_4F6C_DD1Du64;
        let mut plant = Mask::default();
        let mut truth = Mask::default();
        for y in 0..HEIGHT as i64 {
            for x in 0..WIDTH as i64 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let soil = corridor(x, y);
                let weed = weeds.iter().any(|&(cx, cy, r)| disk(x, y, cx, cy, r));
                let hole = big_holes
                    .iter()
                    .chain(&small_holes)
                    .any(|&(cx, cy, r)| disk(x, y, cx, cy, r));
                let flip = rng % 1000 < 3;
                let p = if soil { weed } else { !hole };
                plant.set(x as usize, y as usize, p ^ flip);
                truth.set(x as usize, y as usize, soil);
            }
        }
        let mut b = Buffers::new();
        let s = b.run(&plant, 8).unwrap();
        // Table 2: two huge regions, then weeds and noise specks far below.
        let (_, mut areas) = flood(&reference::close(&plant, 8));
        areas.sort_unstable_by(|a, b| b.cmp(a));
        assert_eq!(s.plant_regions as usize, areas.len());
        assert!(s.plant_regions as usize >= 2 + weeds.len(), "{s:?}");
        assert_eq!(s.plant_min_area, areas[1]);
        assert!(areas[1] > 20 * areas[2], "{:?}", &areas[..4]);
        // Table 3: the corridor plus the holes too big for the closing.
        assert_eq!(s.soil_regions as usize, 1 + big_holes.len(), "{s:?}");
        let mut l = Labeler::new();
        assert_eq!(l.label(&b.soil), Ok(1));
        // Eq. 5 quality against the true corridor: 99.3 % (623 pixels, all
        // noise specks the closing joins to a column edge); the paper
        // reports 97.09 % on real frames.
        let wrong = b.soil.count_diff(&truth).unwrap();
        assert!(
            wrong * 100 < (WIDTH * HEIGHT) as u32,
            "{wrong} pixels wrong"
        );
        assert_eq!(s.soil_area, b.soil.count_ones());
        // And the whole thing equals the per-pixel reference.
        let (want, want_stats) = reference_denoise(&plant, 8);
        assert_eq!(s, want_stats);
        assert_eq!(b.soil, want);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn denoise_matches_reference(m in masks(140, 36), r in prop_oneof![Just(0u8), 1u8..=4, Just(8)]) {
            let mut b = Buffers::new();
            let stats = b.run(&m, r).unwrap();
            let (want, want_stats) = reference_denoise(&m, r);
            prop_assert_eq!(stats, want_stats);
            prop_assert_eq!(ascii(&b.soil), ascii(&want));
            prop_assert_eq!(&b.soil, &want);
        }

        #[test]
        fn edges_match_reference(m in masks(200, 30)) {
            let mut e = Mask::default();
            edges(&m, &mut e).unwrap();
            prop_assert_eq!(&e, &reference_edges(&m));
            // Edges are a subset of the soil.
            let v: Vec<_> = e.words().iter().zip(m.words()).map(|(a, b)| a & !b).collect();
            prop_assert!(v.iter().all(|&w| w == 0));
        }
    }
}
