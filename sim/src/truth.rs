//! Ground truth for a frame: the true corridor centre line in the image, and the camera pose.
//!
//! For an image row v, the true centre is the ground point on the garden's corridor-centre curve
//! (ahead of the camera) whose projection lands on the centre of that row; its column is the
//! truth. Where no point of the curve projects onto the row — the row looks above the horizon,
//! past the end of the rows, or the curve leaves the picture — the point is marked not visible
//! and its column is extrapolated along the image line through the visible points (so the file
//! always holds four numbers; consumers should skip points with `visible == false`).

use crate::camera::{Camera, Vec3};
use crate::garden::Garden;
use serde::Serialize;

/// One point of the true centre line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinePoint {
    /// Image row.
    pub row: usize,
    /// Image column (continuous pixels; pixel x spans [x, x+1)).
    pub col: f32,
    /// Whether the centre curve really projects onto this row (see module docs).
    pub visible: bool,
    /// Distance ahead along the curve (m) of the ground point, when visible.
    pub distance: f32,
}

/// The paper's vertex rows for an image of height `h`: 0, (h−1)/3, 2(h−1)/3, h−1.
pub fn vertex_rows(h: usize) -> [usize; 4] {
    let m = h.saturating_sub(1);
    [0, m / 3, 2 * m / 3, m]
}

/// The true centre line at the given rows.
pub fn centre_line(garden: &Garden, camera: &Camera, rows: &[usize]) -> Vec<LinePoint> {
    let x_cam = camera.pose.position.x;
    let far = (garden.spec.row_length - x_cam).clamp(0.5, 80.0);
    let point = |s: f32| garden.corridor_centre(x_cam + s);
    // Row coordinate of the curve point s metres ahead (None behind the camera).
    let v_at = |s: f32| camera.project(point(s)).map(|(_, v)| v);
    let mut out: Vec<LinePoint> = rows
        .iter()
        .map(|&row| {
            let target = row as f32 + 0.5;
            // Scan outward for a bracket where v crosses the target (v falls with distance).
            let steps = 400;
            let mut prev: Option<(f32, f32)> = None;
            for k in 0..=steps {
                let s = 0.05 + (far - 0.05) * (k as f32 / steps as f32).powi(2);
                let Some(v) = v_at(s) else {
                    prev = None;
                    continue;
                };
                if let Some((s0, v0)) = prev
                    && (v0 - target) * (v - target) <= 0.0
                    && v0 != v
                {
                    {
                        let (mut lo, mut hi) = (s0, s);
                        for _ in 0..40 {
                            let mid = 0.5 * (lo + hi);
                            let vm = v_at(mid).unwrap_or(target);
                            if (v0 - target) * (vm - target) <= 0.0 {
                                hi = mid;
                            } else {
                                lo = mid;
                            }
                        }
                        let s = 0.5 * (lo + hi);
                        if let Some((u, _)) = camera.project(point(s)) {
                            return LinePoint {
                                row,
                                col: u,
                                visible: true,
                                distance: s,
                            };
                        }
                    }
                }
                prev = Some((s, v));
            }
            LinePoint {
                row,
                col: f32::NAN,
                visible: false,
                distance: f32::NAN,
            }
        })
        .collect();
    extrapolate(&mut out);
    out
}

/// Fills invisible points from the line through the nearest two visible ones (or the one, as a
/// vertical line; or the image centre if none is visible).
fn extrapolate(points: &mut [LinePoint]) {
    let vis: Vec<(f32, f32)> = points
        .iter()
        .filter(|p| p.visible)
        .map(|p| (p.row as f32, p.col))
        .collect();
    for p in points.iter_mut().filter(|p| !p.visible) {
        let r = p.row as f32;
        p.col = match vis.len() {
            0 => f32::NAN,
            1 => vis[0].1,
            _ => {
                let mut near = vis.clone();
                near.sort_by(|a, b| (a.0 - r).abs().total_cmp(&(b.0 - r).abs()));
                let ((r0, c0), (r1, c1)) = (near[0], near[1]);
                c0 + (c1 - c0) * (r - r0) / (r1 - r0)
            }
        };
    }
}

/// Nearest ground distance (m) ahead of the camera sampled by [`free_centre_line`].
pub const FREE_NEAR_M: f32 = 0.2;
/// Farthest ground distance (m) sampled by [`free_centre_line`].
pub const FREE_FAR_M: f32 = 25.0;
/// Ratio between successive sample distances of [`free_centre_line`].
pub const FREE_STEP: f32 = 1.03;

/// The centre of the *free* corridor at along-row position `x`: midway between the corridor's
/// two inner crown edges, cut along y at this x as the planting midline is
/// ([`Garden::corridor_centre`]). The crowns are those of the corridor's two rows
/// ([`Garden::corridor_left_row`] and the one to its right, by `Plant::row`).
///
/// Each side's edge is the envelope of its crowns: the line through the inner extremes of the
/// two crowns on either side of `x` (trunk offset from the planting line, minus the crown
/// radius), following the planting line between them. Not the cut across the crowns' discs:
/// between two trunks a disc's chord shrinks to nothing, while from a camera looking down the
/// row the nearer crown's bulge hides that dip, and a missing crown (a gap) would bend the free
/// corridor into the gap. One missing crown 0.8 m ahead of the camera moved the cut's line 58 px
/// at the bottom row (`a_missing_crown_does_not_bend_the_free_centre`); on frame 923 of seed 8
/// it leaned 30° from the corridor the detector saw. `None` before the first or past the last
/// crown of a side (the end of the rows).
pub fn free_centre(garden: &Garden, x: f32) -> Option<Vec3> {
    let l = garden.corridor_left_row();
    let lo = crown_edge(garden, l - 1, 1.0, x)?;
    let hi = crown_edge(garden, l, -1.0, x)?;
    let y = 0.5 * (lo + hi);
    Some(Vec3::new(x, y, garden.terrain.height(x, y)))
}

/// The inner edge (world y) at `x` of row `row`'s crowns, `toward` the corridor (+1: +y), as
/// [`free_centre`] describes. `None` outside the row's first and last trunk.
fn crown_edge(garden: &Garden, row: usize, toward: f32, x: f32) -> Option<f32> {
    // The trunks on either side of x, by along-row position.
    let (mut before, mut after): (Option<&crate::garden::Plant>, Option<&crate::garden::Plant>) =
        (None, None);
    for p in garden.plants.iter().filter(|p| p.row == row) {
        if p.base.x <= x {
            if before.is_none_or(|b| p.base.x > b.base.x) {
                before = Some(p);
            }
        } else if after.is_none_or(|a| p.base.x < a.base.x) {
            after = Some(p);
        }
    }
    let reach =
        |p: &crate::garden::Plant| p.base.y - garden.row_y(row, p.base.x) + toward * p.radius;
    let (a, b) = (before?, after?);
    let t = (x - a.base.x) / (b.base.x - a.base.x);
    Some(garden.row_y(row, x) + reach(a) + (reach(b) - reach(a)) * t)
}

/// The centre line of the *free* corridor (the soil between the crowns, what the camera sees)
/// at the given rows: a second truth beside [`centre_line`], the planting midline, which stays
/// the dataset's truth.
///
/// The crowns' radii vary from shrub to shrub (and the trunks stand a few cm off the planting
/// line), so the visible corridor is not centred on the planting midline; the difference is
/// several pixels at the bottom of the image. [`free_centre`] is sampled on the ground ahead of
/// the camera from [`FREE_NEAR_M`] to [`FREE_FAR_M`] in steps of ×[`FREE_STEP`]; the samples that
/// project into the image give (row, column) points, and the line is their least-squares fit
/// `col = a·row + b`, evaluated at `rows`. A fitted line and not per-row points: the free width
/// at a single row depends on which crowns happen to be there (the edge of one big crown moves
/// the centre of that row only, and the crowns' scalloped edges face each other at a different
/// phase on each row); the detector, too, reports one straight line. The fit is weighted
/// uniformly in image rows, as the four equally spaced vertex rows are (the distances grow by a
/// fixed ratio, so unweighted most samples would sit in the few rows near the far end).
///
/// With every crown the same size and the trunks on the planting lines (the tests) the free
/// centre is the planting midline at every x. The line is then the midline on straight rows; on
/// curved ones it is a straight fit of the bending midline: against the straight fit through the
/// midline's four points, 0.8° / 0.8 px on a 60 m arc and 1.2° / 1.1 px on a strong S-curve (1 m
/// amplitude, 40 m wavelength, 9° of heading at its steepest). Part of the midline-to-free
/// difference `goji eval` reports on curved frames is that.
///
/// A point is visible when its row lies inside the rows the samples cover (within the largest
/// row step between samples of successive distances, the sampling's resolution, plus half a
/// pixel); otherwise its column is the line extrapolated, as [`centre_line`] extrapolates. With
/// fewer than two sampled rows there is no line: every point is invisible and the columns are
/// those of [`centre_line`], so the file still holds four finite numbers. `distance` is the
/// ground distance of the sample nearest in row (NaN when invisible).
pub fn free_centre_line(garden: &Garden, camera: &Camera, rows: &[usize]) -> Vec<LinePoint> {
    let x_cam = camera.pose.position.x;
    let (w, h) = (
        camera.intrinsics.width as f32,
        camera.intrinsics.height as f32,
    );
    // (row, col, distance): row = v − 0.5, so a point at the centre of pixel row r has row r.
    let mut samples: Vec<(f64, f64, f32)> = Vec::new();
    // The largest row step between samples of successive distances: the sampling's resolution
    // (samples skipped, outside the image or past the rows' end, must not widen it).
    let mut step = 0.0f64;
    let mut prev: Option<(usize, f64)> = None;
    let mut s = FREE_NEAR_M;
    let mut k = 0usize;
    while s < FREE_FAR_M {
        if let Some(p) = free_centre(garden, x_cam + s)
            && let Some((u, v)) = camera.project(p)
            && (0.0..w).contains(&u)
            && (0.0..h).contains(&v)
        {
            let r = f64::from(v) - 0.5;
            if let Some((k0, r0)) = prev
                && k0 + 1 == k
            {
                step = step.max((r - r0).abs());
            }
            prev = Some((k, r));
            samples.push((r, f64::from(u), s));
        }
        s *= FREE_STEP;
        k += 1;
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some((a, b)) = fit_col_of_row(&samples) else {
        return centre_line(garden, camera, rows)
            .into_iter()
            .map(|p| LinePoint {
                visible: false,
                distance: f32::NAN,
                ..p
            })
            .collect();
    };
    let first = samples.first().map_or(f64::NAN, |p| p.0);
    let last = samples.last().map_or(f64::NAN, |p| p.0);
    let margin = step + 0.5;
    rows.iter()
        .map(|&row| {
            let r = row as f64;
            let visible = r >= first - margin && r <= last + margin;
            LinePoint {
                row,
                col: (a * r + b) as f32,
                visible,
                distance: if visible {
                    samples
                        .iter()
                        .min_by(|x, y| (x.0 - r).abs().total_cmp(&(y.0 - r).abs()))
                        .map_or(f32::NAN, |p| p.2)
                } else {
                    f32::NAN
                },
            }
        })
        .collect()
}

/// Weighted least-squares `col = a·row + b` through (row, col, _) samples sorted by row, each
/// sample weighing the rows it stands for (half the row distance to each neighbour). `None`
/// without two distinct rows (a weighted spread of the rows under one row).
fn fit_col_of_row(samples: &[(f64, f64, f32)]) -> Option<(f64, f64)> {
    let n = samples.len();
    if n < 2 {
        return None;
    }
    let weight = |i: usize| 0.5 * (samples[(i + 1).min(n - 1)].0 - samples[i.saturating_sub(1)].0);
    let (mut sw, mut sr, mut sc) = (0.0, 0.0, 0.0);
    for (i, p) in samples.iter().enumerate() {
        let w = weight(i);
        sw += w;
        sr += w * p.0;
        sc += w * p.1;
    }
    if sw <= 1e-9 {
        return None;
    }
    let (mr, mc) = (sr / sw, sc / sw);
    let (mut num, mut den) = (0.0, 0.0);
    for (i, p) in samples.iter().enumerate() {
        let w = weight(i);
        num += w * (p.0 - mr) * (p.1 - mc);
        den += w * (p.0 - mr) * (p.0 - mr);
    }
    // A spread of under a row (den/sw is the weighted variance of the rows): no slope.
    if den <= 1e-9 || den / sw < 1.0 {
        return None;
    }
    let a = num / den;
    Some((a, mc - a * mr))
}

/// The camera pose and its relation to the row, as written to `NNNN.pose.json`.
#[derive(Debug, Clone, Serialize)]
pub struct PoseRecord {
    /// Optical centre, world metres (X along the rows, Y left, Z up).
    pub position: [f32; 3],
    /// Heading (degrees, about Z, 0 = +X).
    pub yaw_deg: f32,
    /// Downward tilt (degrees).
    pub pitch_deg: f32,
    /// Roll (degrees).
    pub roll_deg: f32,
    /// Horizontal field of view (degrees).
    pub hfov_deg: f32,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Camera height above the ground below it (m).
    pub height_above_ground_m: f32,
    /// Lateral offset from the corridor centre (m, positive = left of centre).
    pub lateral_offset_m: f32,
    /// Heading relative to the row (degrees, positive = turned left).
    pub heading_error_deg: f32,
}

impl PoseRecord {
    /// The record for `camera` in `garden`.
    pub fn new(garden: &Garden, camera: &Camera) -> PoseRecord {
        let p = camera.pose.position;
        let c = garden.corridor_centre(p.x);
        let ground = garden.terrain.height(p.x, p.y);
        let rel_heading = camera.pose.yaw - garden.heading(p.x);
        PoseRecord {
            position: [p.x, p.y, p.z],
            yaw_deg: camera.pose.yaw.to_degrees(),
            pitch_deg: camera.pose.pitch.to_degrees(),
            roll_deg: camera.pose.roll.to_degrees(),
            hfov_deg: camera.intrinsics.hfov_deg,
            width: camera.intrinsics.width,
            height: camera.intrinsics.height,
            height_above_ground_m: p.z - ground,
            lateral_offset_m: (p.y - c.y) * garden.heading(p.x).cos(),
            heading_error_deg: rel_heading.to_degrees(),
        }
    }
}

/// A point `ahead` metres down the corridor centre, for tests and the controller.
pub fn centre_ahead(garden: &Garden, camera: &Camera, ahead: f32) -> Vec3 {
    garden.corridor_centre(camera.pose.position.x + ahead)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{CameraPose, Intrinsics};
    use crate::garden::GardenSpec;

    #[test]
    fn straight_row_centred_camera_gives_a_centred_vertical_line() {
        let g = Garden::generate(
            &GardenSpec {
                ground_roughness: 0.0,
                ..GardenSpec::default()
            },
            1,
        )
        .unwrap();
        let c0 = g.corridor_centre(5.0);
        let cam = Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(5.0, c0.y, c0.z + 0.6),
                yaw: 0.0,
                pitch: 32f32.to_radians(),
                roll: 0.0,
            },
        )
        .unwrap();
        let pts = centre_line(&g, &cam, &vertex_rows(208));
        for p in &pts {
            assert!(p.visible, "{p:?}");
            // Ruts make the ground uneven by a few mm at most here; the line stays central.
            assert!((p.col - 208.0).abs() < 1.5, "{p:?}");
        }
        // Shifted left of centre: the centre line appears to the right.
        let mut cam2 = cam;
        cam2.pose.position.y += 0.2;
        let pts = centre_line(&g, &cam2, &[207]);
        assert!(pts[0].col > 230.0, "{:?}", pts[0]);
    }

    #[test]
    fn rows_above_the_horizon_are_marked_invisible_and_extrapolated() {
        let g = Garden::generate(&GardenSpec::default(), 1).unwrap();
        let c0 = g.corridor_centre(5.0);
        let cam = Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(5.0, c0.y + 0.1, c0.z + 0.6),
                yaw: 0.03,
                pitch: 5f32.to_radians(),
                roll: 0.0,
            },
        )
        .unwrap();
        let pts = centre_line(&g, &cam, &vertex_rows(208));
        assert!(!pts[0].visible);
        assert!(pts[3].visible && pts[2].visible);
        assert!(pts[0].col.is_finite());
    }

    /// A garden whose two corridor rows have crowns of one radius, in pairs facing each other
    /// across the corridor, trunks exactly on the planting lines: the free corridor is centred
    /// on the planting midline.
    fn even_garden(curve: crate::garden::RowCurve) -> Garden {
        let mut g = Garden::generate(
            &GardenSpec {
                ground_roughness: 0.0,
                curve,
                ..GardenSpec::default()
            },
            3,
        )
        .unwrap();
        let l = g.corridor_left_row();
        let template = g.plants[0].clone();
        let mut plants = Vec::new();
        // As the generator plants them (same x grid on both rows), without its jitter.
        for k in 0..=30 {
            let x = k as f32;
            for row in [l - 1, l] {
                let y = g.row_y(row, x);
                plants.push(crate::garden::Plant {
                    base: Vec3::new(x, y, g.terrain.height(x, y)),
                    radius: 0.9,
                    row,
                    ..template.clone()
                });
            }
        }
        g.plants = plants;
        g
    }

    fn camera_at(g: &Garden, x: f32, lateral: f32, yaw: f32) -> Camera {
        let c = g.corridor_centre(x);
        Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(x, c.y + lateral, c.z + 0.6),
                yaw: g.heading(x) + yaw,
                pitch: 32f32.to_radians(),
                roll: 0.0,
            },
        )
        .unwrap()
    }

    #[test]
    fn free_centre_of_equal_crowns_is_the_planting_midline() {
        use crate::garden::RowCurve;
        for curve in [
            RowCurve::Straight,
            RowCurve::Arc { radius: -60.0 },
            RowCurve::SCurve {
                amplitude: 1.0,
                wavelength: 40.0,
            },
        ] {
            let g = even_garden(curve);
            for (x, lat, yaw) in [(5.0, 0.0, 0.0), (7.0, 0.15, 0.06), (4.0, -0.1, -0.08)] {
                let cam = camera_at(&g, x, lat, yaw);
                let rows = vertex_rows(208);
                let truth = centre_line(&g, &cam, &rows);
                let free = free_centre_line(&g, &cam, &rows);
                for f in &free {
                    assert!(f.visible, "{curve:?} {x} {f:?}");
                    assert!(f.distance.is_finite());
                }
                // Compared as `goji eval` compares lines: the straight fits' angle and bottom
                // offset. Straight rows agree exactly; on curved ones a straight fit of many
                // samples of the bending midline meets the fit through its four points at
                // 0.8° / 0.8 px (arc) and 1.2° / 1.1 px (S-curve; see `free_centre_line`).
                let fit = |p: &[LinePoint]| {
                    let s: Vec<(f64, f64, f32)> = p
                        .iter()
                        .map(|p| (p.row as f64, f64::from(p.col), 0.0))
                        .collect();
                    fit_col_of_row(&s).unwrap()
                };
                let ((at, bt), (af, bf)) = (fit(&truth), fit(&free));
                let angle = (at.atan() - af.atan()).abs().to_degrees();
                let offset = ((at * 207.0 + bt) - (af * 207.0 + bf)).abs();
                let (max_a, max_o) = match curve {
                    RowCurve::Straight => (0.05, 0.2),
                    RowCurve::Arc { .. } => (1.0, 1.0),
                    RowCurve::SCurve { .. } => (1.5, 1.5),
                };
                assert!(
                    angle < max_a && offset < max_o,
                    "{curve:?} {x}: {angle} deg {offset} px\n{truth:?}\n{free:?}"
                );
            }
        }
    }

    #[test]
    fn free_centre_follows_the_smaller_crowns() {
        // Bigger crowns on the left row push the free corridor to the right (higher columns).
        let mut g = even_garden(crate::garden::RowCurve::Straight);
        let l = g.corridor_left_row();
        for p in g.plants.iter_mut().filter(|p| p.row == l) {
            p.radius = 1.1;
        }
        let cam = camera_at(&g, 5.0, 0.0, 0.0);
        let rows = vertex_rows(208);
        let truth = centre_line(&g, &cam, &rows);
        let free = free_centre_line(&g, &cam, &rows);
        assert!(free[3].col > truth[3].col + 10.0, "{truth:?} {free:?}");
        // Without crowns there is no free line: invisible, the planting columns kept.
        g.plants.clear();
        let free = free_centre_line(&g, &cam, &rows);
        for (t, f) in truth.iter().zip(&free) {
            assert!(!f.visible);
            assert_eq!(t.col, f.col);
        }
    }

    #[test]
    fn a_missing_crown_does_not_bend_the_free_centre() {
        // Dataset frame 923 of seed 8: one crown missing just ahead of the camera swung the
        // free line 30° toward the gap when the corridor was cut across the crowns' discs.
        let mut g = even_garden(crate::garden::RowCurve::Straight);
        let l = g.corridor_left_row();
        g.plants
            .retain(|p| !(p.row + 1 == l && (p.base.x - 6.0).abs() < 0.1));
        let cam = camera_at(&g, 5.2, 0.15, -0.03);
        let rows = vertex_rows(208);
        let (truth, free) = (
            centre_line(&g, &cam, &rows),
            free_centre_line(&g, &cam, &rows),
        );
        for (t, f) in truth.iter().zip(&free) {
            assert!(
                f.visible && (t.col - f.col).abs() < 0.5,
                "{truth:?}\n{free:?}"
            );
        }
    }

    #[test]
    fn the_free_centre_stays_within_the_crowns_spread_of_the_midline() {
        // Each side's edge lies between its crowns' inner extremes, so the centre is off the
        // midline by at most half the radius range plus the trunks' ±6 cm jitter, gaps or not,
        // and it exists wherever both rows have a crown on either side.
        let spec = GardenSpec {
            gap_probability: 0.3,
            ..GardenSpec::default()
        };
        for seed in 1..=4 {
            let g = Garden::generate(&spec, seed).unwrap();
            let l = g.corridor_left_row();
            let span = |row: usize| {
                let xs = g.plants.iter().filter(|p| p.row == row).map(|p| p.base.x);
                (
                    xs.clone().fold(f32::MAX, f32::min),
                    xs.fold(f32::MIN, f32::max),
                )
            };
            let ((a0, a1), (b0, b1)) = (span(l - 1), span(l));
            let bound = 0.06 + 0.5 * (spec.canopy_radius.1 - spec.canopy_radius.0) + 1e-4;
            for i in 0..=300 {
                let x = i as f32 * 0.1;
                let inside = x >= a0.max(b0) && x < a1.min(b1);
                match free_centre(&g, x) {
                    Some(c) => {
                        let off = c.y - g.corridor_centre(x).y;
                        assert!(off.abs() <= bound, "seed {seed} x {x}: {off} > {bound}");
                    }
                    None => assert!(!inside, "seed {seed} x {x}: no free centre"),
                }
            }
        }
    }

    #[test]
    fn free_centre_rows_above_the_horizon_are_invisible() {
        let g = even_garden(crate::garden::RowCurve::Straight);
        let mut cam = camera_at(&g, 5.0, 0.1, 0.03);
        cam.pose.pitch = 5f32.to_radians();
        let pts = free_centre_line(&g, &cam, &vertex_rows(208));
        assert!(!pts[0].visible, "{pts:?}");
        assert!(pts[3].visible && pts[2].visible, "{pts:?}");
        assert!(pts.iter().all(|p| p.col.is_finite()));
    }
}
