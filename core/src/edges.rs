//! Stage 4, the default way: the navigation line from the corridor's two
//! edges instead of the octagon's four chord midpoints.
//!
//! Why: seen from below the canopy the soil spans the whole image width near
//! the bottom, so the octagon's lower chords run from border to border and
//! their midpoints sit at the image centre whatever the robot's offset. The
//! plant/soil edges that *are* visible carry the row's position: each image
//! row maps to a ground line of constant depth, the projection along it is
//! affine, so the image midpoint of the two edges is the image of the ground
//! midpoint. Straight edges give a straight centre line, and a line can be
//! read below the rows where an edge leaves the image.
//!
//! How: for every row, the soil run that overlaps the octagon's template row
//! most (runs split by plant pieces shorter than `merge_gap` joined); its ends
//! are edge points unless they touch the image border. Each side gets a
//! least-squares line `x = a·row + b`, refitted `iterations` times on the
//! points within `max(5/2 · median residual, 2 px)` of the last fit. The
//! navigation line is the mean of the two sides. All integer; the per-row
//! edges live on the stack (2 × [`MAX_HEIGHT`] `i16`).

use crate::line::NavLine;
use crate::octagon::{FRAC_BITS, ONE_PX, Octagon};
use crate::{MAX_HEIGHT, Mask};

/// Knobs of the edge reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeConfig {
    /// Plant pieces shorter than this (px) inside a row's soil do not split it.
    pub merge_gap: u8,
    /// Re-fits on the inliers of the previous fit.
    pub iterations: u8,
    /// A side needs at least `height / min_points_div` inlier rows.
    pub min_points_div: u8,
}

impl EdgeConfig {
    pub const DEFAULT: EdgeConfig = EdgeConfig {
        merge_gap: 10,
        iterations: 4,
        min_points_div: 6,
    };
}

/// One side's fit: `x(row) = (sc·den + num·(n·row − sr)) / (n·den)` px.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SideFit {
    /// Rows where this side's edge is inside the image.
    pub points: u16,
    /// Rows kept by the last re-fit.
    pub inliers: u16,
    /// Median absolute residual of the kept rows (Q6 px): how straight the edge is.
    pub spread_q6: u32,
    num: i64,
    den: i64,
    sc: i64,
    sr: i64,
    n: i64,
}

impl SideFit {
    /// Numerator and denominator of the column at `row` (px); `den > 0`.
    fn at(&self, row: i64) -> (i64, i64) {
        (
            self.sc * self.den + self.num * (self.n * row - self.sr),
            self.n * self.den,
        )
    }

    /// This side's column at `row` (Q6 px, the edges' boundary columns), if fitted.
    pub fn col_q6(&self, row: i32) -> Option<i32> {
        self.boundary_q6(i64::from(row)).map(clamp_q6)
    }

    fn usable(&self) -> bool {
        self.den > 0 && self.n > 1
    }

    /// [`SideFit::col_q6`] before it is narrowed to `i32`.
    fn boundary_q6(&self, row: i64) -> Option<i64> {
        self.usable().then(|| {
            let (p, q) = self.at(row);
            div_round(p << FRAC_BITS, q)
        })
    }

    /// This side's edge as a line through the vertex rows of an image
    /// `height` tall, in the navigation line's pixel-index columns, if
    /// fitted. With one side missing (a gap beside the robot) a controller
    /// that knows the corridor's width can still place the centre from it.
    pub fn line(&self, height: usize) -> Option<NavLine> {
        let rows = NavLine::vertex_rows(height);
        let mut cols_q6 = [0; 4];
        for (col, &row) in cols_q6.iter_mut().zip(&rows) {
            *col = clamp_q6(self.boundary_q6(i64::from(row))? - i64::from(ONE_PX / 2));
        }
        Some(NavLine { rows, cols_q6 })
    }
}

fn clamp_q6(v: i64) -> i32 {
    v.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// Both sides and, when both are usable, the centre line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EdgeFit {
    pub left: SideFit,
    pub right: SideFit,
    /// `None` when a side has too few rows (the pipeline then reports
    /// `NoLine::OneEdge` and keeps the octagon's midline as its guess).
    pub line: Option<NavLine>,
}

impl EdgeFit {
    /// Corridor width at row 0 (Q6 px), when both sides are fitted. The far
    /// end of a corridor is narrow; a wide top says one "edge" is the next
    /// row over, seen through a gap.
    pub fn top_width_q6(&self) -> Option<i32> {
        Some(self.right.col_q6(0)?.saturating_sub(self.left.col_q6(0)?))
    }
}

/// `round(p / q)` half up for `q > 0`; 0 otherwise (no panic path: the
/// firmware's no-panic proof links only if none is left).
fn div_round(p: i64, q: i64) -> i64 {
    (2 * p + q).checked_div_euclid(2 * q).unwrap_or(0)
}

/// The soil run of row `y` (ends as `[start, end)`) that overlaps `lo..hi`
/// most, runs closer than `gap` joined; `None` if none overlaps.
fn best_run(soil: &Mask, y: usize, lo: usize, hi: usize, gap: usize) -> Option<(usize, usize)> {
    let w = soil.width();
    let mut best: Option<(usize, usize, usize)> = None;
    let mut cur: Option<(usize, usize)> = None;
    let mut x = 0;
    let close = |run: (usize, usize), best: &mut Option<(usize, usize, usize)>| {
        let overlap = run.1.min(hi).saturating_sub(run.0.max(lo));
        if overlap > 0 && best.is_none_or(|b| overlap > b.2) {
            *best = Some((run.0, run.1, overlap));
        }
    };
    while x < w {
        if !soil.get(x, y) {
            x += 1;
            continue;
        }
        let start = x;
        while x < w && soil.get(x, y) {
            x += 1;
        }
        cur = match cur {
            Some((s, e)) if start - e < gap => Some((s, x)),
            Some(run) => {
                close(run, &mut best);
                Some((start, x))
            }
            None => Some((start, x)),
        };
    }
    if let Some(run) = cur {
        close(run, &mut best);
    }
    best.map(|(s, e, _)| (s, e))
}

/// Sentinel for "no edge in this row".
const NONE: i16 = i16::MIN;

/// Residuals are capped at 1024 px (Q6): every product in [`fit_side`] then
/// fits an `i64` (rows ≤ 416, columns ≤ 1024), so the board needs no 128-bit
/// arithmetic here.
const MAX_RESIDUAL_Q6: i64 = 1 << 16;

/// The median (element `len / 2` in sorted order, values capped at
/// [`MAX_RESIDUAL_Q6`]; 0 for none) by bisection on the value: no sort, so no
/// sorting code in the firmware's flash.
fn median_of(v: &[u32]) -> u32 {
    if v.is_empty() {
        return 0;
    }
    let want = v.len() / 2 + 1;
    let (mut lo, mut hi) = (0u32, MAX_RESIDUAL_Q6 as u32);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if v.iter().filter(|&&x| x <= mid).count() >= want {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

/// Robust line through the rows of `edge` that hold a point.
fn fit_side(edge: &[i16], cfg: &EdgeConfig, min_points: usize) -> SideFit {
    let points = edge.iter().filter(|&&v| v != NONE).count();
    let mut fit = SideFit {
        points: points as u16,
        ..SideFit::default()
    };
    if points < min_points.max(2) {
        return fit;
    }
    let mut residual = [0u32; MAX_HEIGHT];
    // Start from every point; then keep those near the previous line.
    let mut threshold_q6: Option<i64> = None;
    for _ in 0..=cfg.iterations {
        let (mut n, mut sr, mut sc, mut srr, mut src) = (0i64, 0i64, 0i64, 0i64, 0i64);
        for (y, &v) in edge.iter().enumerate() {
            if v == NONE {
                continue;
            }
            let (r, c) = (y as i64, i64::from(v));
            if let Some(t) = threshold_q6 {
                let (p, q) = fit.at(r);
                // |c − p/q| in Q6 px, compared without division.
                if ((c * q - p) << FRAC_BITS).abs() > t * q {
                    continue;
                }
            }
            n += 1;
            sr += r;
            sc += c;
            srr += r * r;
            src += r * c;
        }
        let den = n * srr - sr * sr;
        if n < min_points.max(2) as i64 || den <= 0 {
            // Too few inliers: keep the last good fit, if any.
            break;
        }
        fit.num = n * src - sr * sc;
        fit.den = den;
        fit.sc = sc;
        fit.sr = sr;
        fit.n = n;
        fit.inliers = n as u16;
        // Absolute residuals (Q6) over every point, for the next threshold.
        let mut k = 0;
        for (y, &v) in edge.iter().enumerate() {
            if v == NONE {
                continue;
            }
            let (p, q) = fit.at(y as i64);
            let res = div_round(((i64::from(v) * q - p) << FRAC_BITS).abs(), q);
            if let Some(slot) = residual.get_mut(k) {
                *slot = res.min(MAX_RESIDUAL_Q6) as u32;
                k += 1;
            }
        }
        let median = median_of(residual.get(..k).unwrap_or(&[]));
        fit.spread_q6 = median;
        threshold_q6 = Some((i64::from(median) * 5 / 2).clamp(2 << FRAC_BITS, MAX_RESIDUAL_Q6));
    }
    if usize::from(fit.inliers) < min_points {
        fit.den = 0;
    }
    fit
}

/// Reads both edges of `soil` guided by `guide`'s template rows.
pub fn edge_fit(soil: &Mask, guide: &Octagon, cfg: &EdgeConfig) -> EdgeFit {
    let (w, h) = (soil.width(), soil.height().min(MAX_HEIGHT));
    let mut left = [NONE; MAX_HEIGHT];
    let mut right = [NONE; MAX_HEIGHT];
    for y in 0..h {
        let (lo, hi) = guide.bounds(y, h);
        let lo = (lo.max(-1) + 1) as usize;
        let hi = hi.clamp(0, w as i32) as usize;
        if let Some((s, e)) = best_run(soil, y, lo, hi, usize::from(cfg.merge_gap))
            && let (Some(l), Some(r)) = (left.get_mut(y), right.get_mut(y))
        {
            if s > 0 {
                *l = s as i16;
            }
            if e < w {
                *r = e as i16;
            }
        }
    }
    let min_points = h / usize::from(cfg.min_points_div.max(1));
    let (left, right) = (
        fit_side(left.get(..h).unwrap_or(&[]), cfg, min_points),
        fit_side(right.get(..h).unwrap_or(&[]), cfg, min_points),
    );
    let mut line = NavLine {
        rows: NavLine::vertex_rows(h),
        cols_q6: [0; 4],
    };
    let mut both = true;
    for (col, &row) in line.cols_q6.iter_mut().zip(&line.rows) {
        // Each side's column in Q6, then their mean. Edges are pixel
        // boundaries; the line is in pixel-index columns like the
        // octagon's (pixel x is column x, its left boundary x − ½),
        // hence the half pixel.
        match (
            left.boundary_q6(i64::from(row)),
            right.boundary_q6(i64::from(row)),
        ) {
            (Some(l), Some(r)) => *col = clamp_q6((l + r).div_euclid(2) - i64::from(ONE_PX / 2)),
            _ => both = false,
        }
    }
    EdgeFit {
        left,
        right,
        line: both.then_some(line),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Geometry;

    /// A corridor with straight edges `x = l0 + dl·y` and `x = r0 + dr·y`.
    fn corridor(w: usize, h: usize, edge: impl Fn(usize) -> (i32, i32)) -> Mask {
        let mut m = Mask::new(Geometry::new(w, h).unwrap());
        for y in 0..h {
            let (l, r) = edge(y);
            for x in 0..w {
                m.set(x, y, (x as i32) >= l && (x as i32) < r);
            }
        }
        m
    }

    #[test]
    fn reads_a_centre_line_below_the_visible_edges() {
        // Edges leave the image near the bottom; their mean is col 180 + y/4.
        let m = corridor(416, 208, |y| {
            let y = y as i32;
            (150 - y, 210 + y + y / 2)
        });
        let guide = Octagon::from_px([100, 300, 415, 415, 415, 0, 0, 0]);
        let f = edge_fit(&m, &guide, &EdgeConfig::DEFAULT);
        let line = f.line.expect("both sides");
        assert_eq!(f.left.points, 150);
        assert_eq!(f.right.points, 138);
        assert_eq!(f.left.spread_q6, 0);
        // The centre is the mean of the two sides' lines, to rounding.
        let (l, r) = (f.left.line(208).unwrap(), f.right.line(208).unwrap());
        for k in 0..4 {
            let mean = (l.cols_q6[k] + r.cols_q6[k]).div_euclid(2);
            assert!((line.cols_q6[k] - mean).abs() <= 1, "vertex {k}");
        }
        for (&row, &col) in line.rows.iter().zip(&line.cols_q6) {
            // x_l = 150 − y, x_r ≈ 210 + 1.5 y → mean 180 + y/4 (± rounding of
            // y/2) as boundaries, half a pixel less as pixel-index columns.
            let want = (179.5 + f64::from(row) / 4.0) * 64.0;
            assert!(
                (f64::from(col) - want).abs() <= 32.0,
                "row {row}: {col} vs {want}"
            );
        }
    }

    #[test]
    fn ignores_a_bite_out_of_one_edge() {
        // A straight corridor 100..300 with a 40-px plant bulge over rows 50..70.
        let m = corridor(416, 208, |y| {
            if (50..70).contains(&y) {
                (140, 300)
            } else {
                (100, 300)
            }
        });
        let guide = Octagon::from_px([100, 300, 300, 300, 300, 100, 100, 100]);
        let f = edge_fit(&m, &guide, &EdgeConfig::DEFAULT);
        let line = f.line.expect("both sides");
        // Soil pixels 100..=299: centre column 199.5.
        assert_eq!(line.cols_q6, [199 * 64 + 32; 4]);
        assert_eq!(f.left.inliers, 188);
    }

    #[test]
    fn one_side_missing_gives_no_line() {
        let m = corridor(416, 208, |y| (120 + y as i32 / 3, 416));
        let guide = Octagon::from_px([100, 415, 415, 415, 415, 100, 100, 100]);
        let f = edge_fit(&m, &guide, &EdgeConfig::DEFAULT);
        assert_eq!(f.right.points, 0);
        assert!(f.line.is_none());
        assert!(f.right.line(208).is_none());
        // The side that is there: boundary 120 + y/3, half a pixel less as
        // pixel-index columns.
        let left = f.left.line(208).expect("left side");
        assert_eq!(left.rows, NavLine::vertex_rows(208));
        for (&row, &col) in left.rows.iter().zip(&left.cols_q6) {
            let want = (119.5 + f64::from(row) / 3.0) * 64.0;
            assert!(
                (f64::from(col) - want).abs() <= 32.0,
                "row {row}: {col} vs {want}"
            );
        }
        let empty = Mask::new(Geometry::DEFAULT);
        assert!(
            edge_fit(&empty, &guide, &EdgeConfig::DEFAULT)
                .line
                .is_none()
        );
    }

    #[test]
    fn median_matches_a_sort() {
        use rand_core::RngCore;
        let mut rng = crate::rng::SplitMix64::new(5);
        for len in 1..80 {
            let mut v = [0u32; 80];
            for x in v.iter_mut().take(len) {
                // Small ranges give ties; the cap is the largest value.
                *x = rng.next_u32() % if len % 2 == 0 { 7 } else { 1 << 16 };
            }
            let mut sorted = v;
            sorted[..len].sort_unstable();
            assert_eq!(median_of(&v[..len]), sorted[len / 2], "len {len}");
        }
        assert_eq!(median_of(&[]), 0);
        assert_eq!(median_of(&[u32::MAX]), MAX_RESIDUAL_Q6 as u32);
    }

    #[test]
    fn short_plant_pieces_do_not_split_the_corridor() {
        // A weed (4 px) in the middle of every row: still one corridor 100..300.
        let mut m = corridor(416, 208, |_| (100, 300));
        for y in 0..208 {
            for x in 198..202 {
                m.set(x, y, false);
            }
        }
        let guide = Octagon::from_px([100, 300, 300, 300, 300, 100, 100, 100]);
        let f = edge_fit(&m, &guide, &EdgeConfig::DEFAULT);
        assert_eq!(f.line.expect("joined").cols_q6, [199 * 64 + 32; 4]);
    }
}
