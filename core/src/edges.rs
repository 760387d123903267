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
//! navigation line is the mean of the two sides. With `far_quadratic` the far
//! vertex (row 0) comes from a quadratic `x = c0 + c1·row + c2·row²` refitted
//! the same way, because on a bend the straight fit is a chord. All integer
//! (the normal equations in exact `i128`); the per-row edges live on the
//! stack (2 × [`MAX_HEIGHT`] `i16`).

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
    /// Take the far vertex (row 0) from a robust quadratic of each side. On a
    /// bend a straight fit is a chord whose far end lies well outside the
    /// curve; near the robot the straight fit stays (a quadratic's tangent
    /// below the rows seen swings with its curvature term).
    pub far_quadratic: bool,
    /// The quadratic's far vertex stays within this (px) of the straight
    /// fit's. For the simulated camera a 30 m bend moves it about 5 px; much
    /// more is the quadratic following a gap or the headland past a row's
    /// end (4 px clipped the gain on bends; sim/README.md, session 21).
    pub far_max_shift: u8,
}

impl EdgeConfig {
    pub const DEFAULT: EdgeConfig = EdgeConfig {
        merge_gap: 10,
        iterations: 4,
        min_points_div: 6,
        far_quadratic: false,
        far_max_shift: 8,
    };
}

/// One side's fit: a straight line, and with [`EdgeConfig::far_quadratic`]
/// its own column at the far vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SideFit {
    /// Rows where this side's edge is inside the image.
    pub points: u16,
    /// Rows kept by the line's last re-fit.
    pub inliers: u16,
    /// Median absolute residual of the kept rows (Q6 px): how straight the edge is.
    pub spread_q6: u32,
    line: Line,
    /// How far (Q6 px) the quadratic puts this side's far vertex from the
    /// straight fit's, within `far_max_shift`; if asked for and fitted.
    far_shift_q6: Option<i64>,
}

impl SideFit {
    /// This side's straight line's column at `row` (Q6 px, the edges'
    /// boundary columns), if fitted.
    pub fn col_q6(&self, row: i32) -> Option<i32> {
        self.boundary_q6(i64::from(row)).map(clamp_q6)
    }

    fn usable(&self) -> bool {
        self.line.den > 0 && self.line.n > 1
    }

    /// [`SideFit::col_q6`] before it is narrowed to `i32`.
    fn boundary_q6(&self, row: i64) -> Option<i64> {
        self.usable().then(|| {
            let (p, q) = self.line.at(row);
            div_round(p << FRAC_BITS, q)
        })
    }

    /// The boundary column (Q6) at vertex `k` (row `row`) of this side's
    /// own line: the far vertex moved by its quadratic's shift.
    fn vertex_q6(&self, k: usize, row: u16) -> Option<i64> {
        let shift = if k == 0 { self.far_shift_q6 } else { None };
        Some(self.boundary_q6(i64::from(row))? + shift.unwrap_or(0))
    }

    /// This side's edge as a line through the vertex rows of an image
    /// `height` tall, in the navigation line's pixel-index columns, if
    /// fitted. With one side missing (a gap beside the robot) a controller
    /// that knows the corridor's width can still place the centre from it.
    pub fn line(&self, height: usize) -> Option<NavLine> {
        let rows = NavLine::vertex_rows(height);
        let mut cols_q6 = [0; 4];
        for (k, (col, &row)) in cols_q6.iter_mut().zip(&rows).enumerate() {
            *col = clamp_q6(self.vertex_q6(k, row)? - i64::from(ONE_PX / 2));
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

/// Residuals are capped at 1024 px (Q6): every product of [`Line`] then
/// fits an `i64` (rows ≤ 416, columns ≤ 1024), so the board's straight fit
/// needs no 128-bit arithmetic.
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

/// A least-squares curve `x(row)` through an edge's points, in exact
/// integer arithmetic (rows < 416 and columns ≤ 1024 bound every sum).
trait EdgeModel: Sized {
    /// The fit through the points `keep` accepts, with how many it used;
    /// `None` if they do not determine one.
    fn fit(edge: &[i16], keep: impl Fn(i64, i64) -> bool) -> Option<(Self, i64)>;
    /// Whether `col` lies within `t` (Q6 px) of the curve at `row`, without division.
    fn within(&self, row: i64, col: i64, t: i64) -> bool;
    /// `|col − x(row)|` in Q6 px, rounded.
    fn residual_q6(&self, row: i64, col: i64) -> i64;
}

/// `x = (sc·den + num·(n·row − sr)) / (n·den)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Line {
    num: i64,
    den: i64,
    sc: i64,
    sr: i64,
    n: i64,
}

impl EdgeModel for Line {
    fn fit(edge: &[i16], keep: impl Fn(i64, i64) -> bool) -> Option<(Self, i64)> {
        let (mut n, mut sr, mut sc, mut srr, mut src) = (0i64, 0i64, 0i64, 0i64, 0i64);
        for (r, c) in points(edge).filter(|&(r, c)| keep(r, c)) {
            n += 1;
            sr += r;
            sc += c;
            srr += r * r;
            src += r * c;
        }
        let den = n * srr - sr * sr;
        (n > 1 && den > 0).then_some((
            Line {
                num: n * src - sr * sc,
                den,
                sc,
                sr,
                n,
            },
            n,
        ))
    }

    fn within(&self, row: i64, col: i64, t: i64) -> bool {
        let (p, q) = self.at(row);
        ((col * q - p) << FRAC_BITS).abs() <= t * q
    }

    fn residual_q6(&self, row: i64, col: i64) -> i64 {
        let (p, q) = self.at(row);
        div_round(((col * q - p) << FRAC_BITS).abs(), q)
    }
}

impl Line {
    /// The column at `row` as `p / q` px, `q > 0` once fitted.
    fn at(&self, row: i64) -> (i64, i64) {
        (
            self.sc * self.den + self.num * (self.n * row - self.sr),
            self.n * self.den,
        )
    }
}

/// `x = (c0 + c1·row + c2·row²) / d` by Cramer's rule on the normal
/// equations. The power sums fit an `i64` (Σ row⁴ < 1.3·10¹³) and every
/// product below stays under 2¹¹² (the `i128` limit is 2¹²⁷).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Quadratic {
    c: [i128; 3],
    d: i128,
}

impl EdgeModel for Quadratic {
    fn fit(edge: &[i16], keep: impl Fn(i64, i64) -> bool) -> Option<(Self, i64)> {
        // s[k] = Σ row^k, t[k] = Σ row^k · col.
        let (mut s, mut t) = ([0i64; 5], [0i64; 3]);
        for (r, c) in points(edge).filter(|&(r, c)| keep(r, c)) {
            let mut p = 1;
            for (k, sk) in s.iter_mut().enumerate() {
                *sk += p;
                if let Some(tk) = t.get_mut(k) {
                    *tk += p * c;
                }
                p *= r;
            }
        }
        let [s0, s1, s2, s3, s4] = s.map(i128::from);
        let [t0, t1, t2] = t.map(i128::from);
        let d = det3([[s0, s1, s2], [s1, s2, s3], [s2, s3, s4]]);
        let c = [
            det3([[t0, s1, s2], [t1, s2, s3], [t2, s3, s4]]),
            det3([[s0, t0, s2], [s1, t1, s3], [s2, t2, s4]]),
            det3([[s0, s1, t0], [s1, s2, t1], [s2, s3, t2]]),
        ];
        // The moment matrix is positive semi-definite: d > 0 unless fewer
        // than three distinct rows.
        (d > 0).then_some((Quadratic { c, d }, s[0]))
    }

    fn within(&self, row: i64, col: i64, t: i64) -> bool {
        let p = self.at(row);
        ((i128::from(col) * self.d - p) << FRAC_BITS).abs() <= i128::from(t) * self.d
    }

    fn residual_q6(&self, row: i64, col: i64) -> i64 {
        div_round_wide(
            ((i128::from(col) * self.d - self.at(row)) << FRAC_BITS).abs(),
            self.d,
        )
    }
}

impl Quadratic {
    /// The column at `row` times `d`.
    fn at(&self, row: i64) -> i128 {
        let r = i128::from(row);
        self.c[0] + self.c[1] * r + self.c[2] * r * r
    }

    /// The column at row 0 (Q6), along the tangent at `first` (the topmost
    /// edge row) when the edge starts below it: a quadratic's far tail
    /// swings with its curvature term.
    fn top_q6(&self, first: i64) -> i64 {
        let f = i128::from(first);
        let p = (self.c[0] - self.c[2] * f * f) << FRAC_BITS;
        div_round_wide(p, self.d)
    }
}

/// The determinant of a 3×3 matrix. Not inlined: the four calls of
/// [`Quadratic::fit`] share one copy of its 128-bit products on the board.
#[inline(never)]
fn det3(m: [[i128; 3]; 3]) -> i128 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The rows of `edge` that hold a point, as (row, column).
fn points(edge: &[i16]) -> impl Iterator<Item = (i64, i64)> + '_ {
    edge.iter()
        .enumerate()
        .filter(|&(_, &v)| v != NONE)
        .map(|(y, &v)| (y as i64, i64::from(v)))
}

/// `round(p / q)` half up for `q > 0`; 0 otherwise (no panic path: the
/// firmware's no-panic proof links only if none is left).
fn div_round(p: i64, q: i64) -> i64 {
    (2 * p + q).checked_div_euclid(2 * q).unwrap_or(0)
}

/// [`div_round`] of the quadratic's wide products, narrowed to `i64` (the
/// results are columns in Q6, well inside it). Not inlined: a 128-bit
/// division is a long routine on the board, and one copy serves.
#[inline(never)]
fn div_round_wide(p: i128, q: i128) -> i64 {
    let v = (2 * p + q).checked_div_euclid(2 * q).unwrap_or(0);
    v.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

/// A model fitted robustly: how many rows it kept, and how far they lie.
struct Robust<M> {
    model: M,
    inliers: u16,
    spread_q6: u32,
}

/// `M` through every point, then `iterations` re-fits on the points within
/// `max(5/2 · median residual, 2 px)` of the last fit; the last fit with at
/// least `min_points` points (`None` if the first has fewer).
fn robust<M: EdgeModel>(edge: &[i16], iterations: u8, min_points: usize) -> Option<Robust<M>> {
    let min_points = min_points.max(2) as i64;
    let mut residual = [0u32; MAX_HEIGHT];
    let mut best: Option<Robust<M>> = None;
    // Start from every point; then keep those near the previous fit.
    let mut threshold_q6: Option<i64> = None;
    for _ in 0..=iterations {
        let keep = |r: i64, c: i64| match (&best, threshold_q6) {
            (Some(b), Some(t)) => b.model.within(r, c, t),
            _ => true,
        };
        let Some((model, n)) = M::fit(edge, keep).filter(|&(_, n)| n >= min_points) else {
            // Too few inliers: keep the last good fit, if any.
            break;
        };
        // Absolute residuals (Q6) over every point, for the next threshold.
        let mut k = 0;
        for ((r, c), slot) in points(edge).zip(residual.iter_mut()) {
            *slot = model.residual_q6(r, c).clamp(0, MAX_RESIDUAL_Q6) as u32;
            k += 1;
        }
        let median = median_of(residual.get(..k).unwrap_or(&[]));
        threshold_q6 = Some((i64::from(median) * 5 / 2).clamp(2 << FRAC_BITS, MAX_RESIDUAL_Q6));
        best = Some(Robust {
            model,
            inliers: n as u16,
            spread_q6: median,
        });
    }
    best
}

/// Robust line (and, with `cfg.far_quadratic`, the far vertex's column from
/// a robust quadratic) through the rows of `edge` that hold a point.
fn fit_side(edge: &[i16], cfg: &EdgeConfig, min_points: usize) -> SideFit {
    let points_n = points(edge).count();
    let mut fit = SideFit {
        points: points_n as u16,
        ..SideFit::default()
    };
    if points_n < min_points.max(2) {
        return fit;
    }
    let Some(line) = robust::<Line>(edge, cfg.iterations, min_points) else {
        return fit;
    };
    fit.line = line.model;
    fit.inliers = line.inliers;
    fit.spread_q6 = line.spread_q6;
    if cfg.far_quadratic {
        let first = points(edge).next().map_or(0, |(r, _)| r);
        let max = i64::from(cfg.far_max_shift) << FRAC_BITS;
        fit.far_shift_q6 = robust::<Quadratic>(edge, cfg.iterations, min_points)
            .zip(fit.boundary_q6(0))
            .map(|(q, straight)| (q.model.top_q6(first) - straight).clamp(-max, max));
    }
    fit
}

/// The centre's far-vertex shift from the two sides' (Q6 px): the smaller
/// when both move the same way, else none. A bend moves both edges' far
/// ends alike; a gap beside one edge or the open headland past a row's end
/// moves one of them, or pulls them apart.
fn common_shift(left: Option<i64>, right: Option<i64>) -> i64 {
    match (left, right) {
        (Some(l), Some(r)) if l.signum() == r.signum() => l.signum() * l.abs().min(r.abs()),
        _ => 0,
    }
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
    let far_shift = common_shift(left.far_shift_q6, right.far_shift_q6);
    let mut both = true;
    for (k, (col, &row)) in line.cols_q6.iter_mut().zip(&line.rows).enumerate() {
        // Each side's column in Q6, then their mean. Edges are pixel
        // boundaries; the line is in pixel-index columns like the
        // octagon's (pixel x is column x, its left boundary x − ½),
        // hence the half pixel.
        match (
            left.boundary_q6(i64::from(row)),
            right.boundary_q6(i64::from(row)),
        ) {
            (Some(l), Some(r)) => {
                let shift = if k == 0 { far_shift } else { 0 };
                *col = clamp_q6((l + r).div_euclid(2) + shift - i64::from(ONE_PX / 2));
            }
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
    extern crate std;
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

    /// The default edge reading with the far vertex's quadratic off or on.
    fn far(on: bool) -> EdgeConfig {
        EdgeConfig {
            far_quadratic: on,
            ..EdgeConfig::DEFAULT
        }
    }

    #[test]
    fn the_far_vertex_follows_a_bend_with_far_quadratic() {
        // Both edges bend by 0.003·(207 − y)² px: 128.5 px at the top row.
        let bend = |y: f64| 0.003 * (207.0 - y).powi(2);
        let edges = |y: f64| (100.0 + bend(y) - y / 4.0, 150.0 + bend(y) + y / 2.0);
        let m = corridor(416, 208, |y| {
            let (l, r) = edges(y as f64);
            (l.ceil() as i32, r.ceil() as i32)
        });
        let guide = Octagon::from_px([0, 415, 415, 415, 415, 0, 0, 0]);
        let straight = far(false);
        let curved = EdgeConfig {
            far_max_shift: 255,
            ..far(true)
        };
        let (s, q) = (
            edge_fit(&m, &guide, &straight).line.unwrap(),
            edge_fit(&m, &guide, &curved).line.unwrap(),
        );
        // Boundary columns ceil(edge); the line is half a pixel less.
        let (l, r) = edges(0.0);
        let want = (l.ceil() + r.ceil()) / 2.0 - 0.5;
        let err = |line: NavLine| (f64::from(line.cols_q6[0]) / 64.0 - want).abs();
        assert!(err(s) > 20.0, "the chord's far end: {} px off", err(s));
        assert!(err(q) < 1.0, "the quadratic's: {} px off", err(q));
        // The other vertices stay the straight fit's.
        assert_eq!(s.cols_q6[1..], q.cols_q6[1..]);
        // A bend this sharp is more than `far_max_shift` allows: the far
        // vertex moves that far towards it, and no further.
        let capped = EdgeConfig {
            far_max_shift: 4,
            ..curved
        };
        let c = edge_fit(&m, &guide, &capped).line.unwrap();
        let toward = (q.cols_q6[0] - s.cols_q6[0]).signum();
        assert_eq!(c.cols_q6[0], s.cols_q6[0] + toward * 4 * 64);
    }

    #[test]
    fn one_edge_bending_alone_does_not_move_the_centre() {
        // Left edge straight; the right one opens outward over the top 70
        // rows, as beside a gap or past a row's end.
        let m = corridor(416, 208, |y| {
            let open = (70.0 - y as f64).max(0.0);
            (100 + y as i32 / 4, 300 + (0.01 * open * open) as i32)
        });
        let guide = Octagon::from_px([0, 415, 415, 415, 415, 0, 0, 0]);
        let (s, q) = (
            edge_fit(&m, &guide, &far(false)),
            edge_fit(&m, &guide, &far(true)),
        );
        // The right side's own line follows its bend at the far vertex …
        let (sr, qr) = (s.right.line(208).unwrap(), q.right.line(208).unwrap());
        assert!(qr.cols_q6[0] - sr.cols_q6[0] >= 2 * 64, "{sr:?} vs {qr:?}");
        // … the left one does not move, and neither does the centre.
        assert_eq!(s.left.line(208), q.left.line(208));
        assert_eq!(s.line, q.line);
    }

    #[test]
    fn the_integer_quadratic_matches_floating_least_squares() {
        use rand_core::RngCore;
        let mut rng = crate::rng::SplitMix64::new(11);
        for case in 0..200 {
            let h = 30 + (rng.next_u32() % 387) as usize;
            let mut edge = [NONE; MAX_HEIGHT];
            let (a, b, c) = (
                f64::from(rng.next_u32() % 1024),
                (f64::from(rng.next_u32() % 2001) - 1000.0) / 200.0,
                (f64::from(rng.next_u32() % 2001) - 1000.0) / 50_000.0,
            );
            for (y, e) in edge.iter_mut().enumerate().take(h) {
                if rng.next_u32().is_multiple_of(3) {
                    continue;
                }
                let y = y as f64;
                let noise = f64::from(rng.next_u32() % 9) - 4.0;
                *e = (a + b * y + c * y * y + noise).clamp(0.0, 1024.0) as i16;
            }
            let pts: std::vec::Vec<(f64, f64)> =
                points(&edge).map(|(r, c)| (r as f64, c as f64)).collect();
            let Some((q, n)) = Quadratic::fit(&edge, |_, _| true) else {
                assert!(pts.len() < 3, "case {case}: {} points", pts.len());
                continue;
            };
            assert_eq!(n as usize, pts.len());
            // Reference: the normal equations in f64, centred for conditioning.
            let m = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
            let mut ata = [[0.0f64; 3]; 3];
            let mut atb = [0.0f64; 3];
            for &(r, x) in &pts {
                let v = [1.0, r - m, (r - m) * (r - m)];
                for i in 0..3 {
                    for j in 0..3 {
                        ata[i][j] += v[i] * v[j];
                    }
                    atb[i] += v[i] * x;
                }
            }
            let det = |m: [[f64; 3]; 3]| {
                m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                    - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                    + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
            };
            let d = det(ata);
            let col = |k: usize| {
                let mut mk = ata;
                for (row, &v) in mk.iter_mut().zip(&atb) {
                    row[k] = v;
                }
                det(mk) / d
            };
            let (c0, c1, c2) = (col(0), col(1), col(2));
            for row in [0i64, h as i64 / 2, h as i64 - 1] {
                let got = q.at(row) as f64 / q.d as f64;
                let t = row as f64 - m;
                let want = c0 + c1 * t + c2 * t * t;
                assert!(
                    (got - want).abs() < 1e-6 * (1.0 + want.abs()),
                    "case {case} row {row}"
                );
            }
            // Row 0 along the tangent at the first point, in Q6.
            let first = pts[0].0;
            let t = first - m;
            let at_first = c0 + c1 * t + c2 * t * t;
            let slope = c1 + 2.0 * c2 * t;
            let want = (at_first - slope * first) * 64.0;
            let got = q.top_q6(first as i64) as f64;
            assert!(
                (got - want).abs() <= 0.5 + 1e-6 * want.abs(),
                "case {case}: {got} vs {want}"
            );
        }
    }
}
