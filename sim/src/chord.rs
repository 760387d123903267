//! The detector's straight lines on a bending row, and how far off they sit.
//!
//! The detector fits each corridor edge with a straight image line (least squares over the image
//! rows where the edge is inside the frame). A bending row's edges are curves, so each line is a
//! chord: at mid range it lies on the inside of the bend, and at the far vertex row (about 6.6 m
//! ahead for the simulated camera) well outside it, about 15 cm at 60 m radius, every frame the
//! same way. Averaging frames does not remove a bias that every frame shares; the controller
//! subtracts it instead.
//!
//! [`ChordBias::of`] models that fit once for a camera: it images a centred row of curvature
//! [`MODEL_CURVATURE`], fits the lines as the detector does, and records where their ground points
//! land against the true curve, per unit curvature. The bias is linear in the curvature for the
//! gentle bends of a garden (checked in the tests), so one table serves every curvature.

use crate::camera::{Camera, Vec3};

/// Curvature (1/m) the table is modelled at: mid-range of the bends a garden has (40–80 m radii).
pub const MODEL_CURVATURE: f32 = 0.01;

/// Ranges (m) outside which ground points are not tabulated (as in the controller).
const RANGE: (f32, f32) = (0.2, crate::control::MAX_RANGE);

/// Which line a ground point came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The corridor's centre (the mean of its two edges).
    Centre,
    /// The left edge alone.
    Left,
    /// The right edge alone.
    Right,
}

/// Lateral bias of the detector's lines against a bending row, per unit curvature: for each line,
/// (range m, bias m·m) at the vertex rows that land on the ground, nearest first. Empty (no
/// correction) when the camera sees too little of the modelled row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChordBias {
    table: [[(f32, f32); 4]; 3],
    len: [usize; 3],
    /// Whether each table's last (farthest) entry is the far vertex I.
    far: [bool; 3],
}

impl ChordBias {
    /// Models the detector's fits for `camera` (in the robot's level frame, image of the
    /// detector's size) on a row whose edges lie `half_width` either side of a centre through the
    /// body origin, bending at [`MODEL_CURVATURE`]. `far_quadratic` as the detector's
    /// [`goji_core::edges::EdgeConfig::far_quadratic`]: the far vertex from a quadratic fit.
    pub fn of(camera: &Camera, half_width: f32, far_quadratic: bool) -> ChordBias {
        Self::model(camera, half_width, MODEL_CURVATURE, far_quadratic)
    }

    /// [`ChordBias::of`] modelled at curvature `k` (1/m, not 0).
    fn model(camera: &Camera, half_width: f32, k: f32, far_quadratic: bool) -> ChordBias {
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        let curve = |x: f32| 0.5 * k * x * x;
        // Each side's edge in the image: rows where it is on the ground and inside the frame.
        let fit_side = |offset: f32| -> Option<SideModel> {
            let mut points = Vec::new();
            for row in 0..h {
                let v = row as f32 + 0.5;
                let Some(g) = camera.ground_point(w as f32 * 0.5, v, 0.0) else {
                    continue;
                };
                if g.x < RANGE.0 {
                    continue;
                }
                let Some((u, _)) = camera.project(Vec3::new(g.x, offset + curve(g.x), 0.0)) else {
                    continue;
                };
                if (0.0..w as f32).contains(&u) {
                    points.push((f64::from(v), f64::from(u)));
                }
            }
            SideModel::fit(&points, far_quadratic)
        };
        let (left, right) = (fit_side(half_width), fit_side(-half_width));
        let rows = goji_core::line::NavLine::vertex_rows(h);
        let mut out = ChordBias::default();
        let lines = [
            left.as_ref()
                .zip(right.as_ref())
                .map(|(l, r)| (vec![l, r], 0.0)),
            left.as_ref().map(|l| (vec![l], half_width)),
            right.as_ref().map(|r| (vec![r], -half_width)),
        ];
        for (((table, len), far), line) in out
            .table
            .iter_mut()
            .zip(&mut out.len)
            .zip(&mut out.far)
            .zip(lines)
        {
            let Some((sides, offset)) = line else {
                continue;
            };
            // Far rows first in the image; nearest first in the table.
            for (vertex, &row) in rows.iter().enumerate().rev() {
                let v = f32::from(row) + 0.5;
                let Some(g) =
                    camera.ground_point(SideModel::mean_col(&sides, v, vertex == 0), v, 0.0)
                else {
                    continue;
                };
                if !(RANGE.0..RANGE.1).contains(&g.x) {
                    continue;
                }
                if let Some(slot) = table.get_mut(*len) {
                    *slot = (g.x, (g.y - offset - curve(g.x)) / k);
                    *len += 1;
                    *far = vertex == 0;
                }
            }
            if *len < 2 {
                *len = 0;
                *far = false;
            }
        }
        out
    }

    /// The table with the far vertex's bias multiplied by `scale`. On the curved preset the
    /// detector's far vertex sat 1.5 times as far inside the bend as modelled (mean over ten
    /// seeds at 1 m/s, −7.6 against −5.1 m·m per unit curvature at 6.5 m;
    /// `examples/chord_check.rs`), while the near vertices stayed within a few millimetres of
    /// the model. Likely why: the detector moves its far vertex only by the smaller of the two
    /// sides' quadratic shifts, only where they agree in sign and by at most
    /// `far_max_shift`, and ragged crown edges often disagree, leaving the straight chord.
    pub fn with_far_scale(mut self, scale: f32) -> ChordBias {
        for ((table, &len), &far) in self.table.iter_mut().zip(&self.len).zip(&self.far) {
            if let (true, Some(last)) = (far, len.checked_sub(1).and_then(|i| table.get_mut(i))) {
                last.1 *= scale;
            }
        }
        self
    }

    /// A table given directly: (range, bias per unit curvature) pairs, nearest first, for all
    /// three lines (tests of what uses the table).
    #[cfg(test)]
    pub(crate) fn uniform(table: [(f32, f32); 4]) -> ChordBias {
        ChordBias {
            table: [table; 3],
            len: [4; 3],
            far: [true; 3],
        }
    }

    /// Lateral bias (m, + = left) of `side`'s ground point at range `x` on a row of curvature
    /// `kappa`: linear between the tabulated ranges, held beyond them; 0 without a table.
    pub fn at(&self, side: Side, x: f32, kappa: f32) -> f32 {
        let i = match side {
            Side::Centre => 0,
            Side::Left => 1,
            Side::Right => 2,
        };
        let (Some(table), Some(&len)) = (self.table.get(i), self.len.get(i)) else {
            return 0.0;
        };
        let Some(t) = table.get(..len).filter(|t| !t.is_empty()) else {
            return 0.0;
        };
        let per_unit = match t.windows(2).find(|p| x <= p[1].0) {
            _ if x <= t[0].0 => t[0].1,
            Some(p) => {
                let s = ((x - p[0].0) / (p[1].0 - p[0].0).max(1e-6)).clamp(0.0, 1.0);
                p[0].1 + s * (p[1].1 - p[0].1)
            }
            None => t[len - 1].1,
        };
        kappa * per_unit
    }
}

/// One side's edge as the detector fits it (least squares in the image, column on row): a
/// straight line, and with the far-vertex option a quadratic used at the top vertex row.
#[derive(Debug, Clone)]
struct SideModel {
    /// Column = a·v + b.
    line: (f32, f32),
    /// Column = c0 + c1·v + c2·v², and the topmost row fitted (along the tangent above it).
    quad: Option<([f64; 3], f64)>,
}

impl SideModel {
    /// The fits through (row, column) `points`; `None` if they do not determine a line.
    fn fit(points: &[(f64, f64)], far_quadratic: bool) -> Option<SideModel> {
        let (mut n, mut sv, mut su, mut svv, mut svu) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
        for &(v, u) in points {
            (n, sv, su, svv, svu) = (n + 1.0, sv + v, su + u, svv + v * v, svu + v * u);
        }
        let den = n * svv - sv * sv;
        if n < 2.0 || den <= 1e-9 {
            return None;
        }
        let a = (n * svu - sv * su) / den;
        let quad = far_quadratic
            .then(|| Self::quadratic(points))
            .flatten()
            .zip(points.first().map(|p| p.0));
        Some(SideModel {
            line: (a as f32, ((su - a * sv) / n) as f32),
            quad,
        })
    }

    /// Least-squares `[c0, c1, c2]` by Gauss–Jordan on the normal equations (positive definite
    /// for three rows or more, so no pivoting); `None` if singular.
    fn quadratic(points: &[(f64, f64)]) -> Option<[f64; 3]> {
        let mut m = [[0.0f64; 4]; 3];
        for &(v, u) in points {
            let p = [1.0, v, v * v];
            for (row, &pi) in m.iter_mut().zip(&p) {
                for (x, &pj) in row.iter_mut().zip(&p) {
                    *x += pi * pj;
                }
                row[3] += pi * u;
            }
        }
        for i in 0..3 {
            let pivot = m[i];
            if pivot[i].abs() < 1e-9 {
                return None;
            }
            for (j, row) in m.iter_mut().enumerate() {
                if j != i {
                    let f = row[i] / pivot[i];
                    for (x, &p) in row.iter_mut().zip(&pivot) {
                        *x -= f * p;
                    }
                }
            }
        }
        Some([0, 1, 2].map(|i| m[i][3] / m[i][i]))
    }

    /// The mean column of `sides` at row `v` as the detector's line: the mean straight line, and
    /// at the far vertex the quadratics' shift from it (one side's own; of two, the smaller when
    /// both move the same way, else none; see `goji_core::edges`). `far_max_shift` is not
    /// modelled: at [`MODEL_CURVATURE`] the shift is about 1.5 px, well inside it.
    fn mean_col(sides: &[&SideModel], v: f32, far: bool) -> f32 {
        let n = sides.len().max(1) as f32;
        let (a, b) = sides
            .iter()
            .fold((0.0, 0.0), |(a, b), s| (a + s.line.0, b + s.line.1));
        // The mean line's coefficients, then its column (as the detector's centre line).
        let straight = (a / n) * v + b / n;
        if !far {
            return straight;
        }
        let shift = |s: &SideModel| {
            let (c, first) = s.quad?;
            let (v, b) = (f64::from(v), f64::from(v).max(first));
            let quad = c[0] + c[1] * b + c[2] * b * b + (c[1] + 2.0 * c[2] * b) * (v - b);
            Some(quad - f64::from(s.line.0 * v as f32 + s.line.1))
        };
        let shift = match sides {
            [one] => shift(one).unwrap_or(0.0),
            [l, r] => match (shift(l), shift(r)) {
                (Some(l), Some(r)) if l.signum() == r.signum() => l.signum() * l.abs().min(r.abs()),
                _ => 0.0,
            },
            _ => 0.0,
        };
        straight + shift as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, camera_pose};

    /// The simulated robot's camera, level.
    fn camera() -> Camera {
        let p = RobotParams::default();
        let pose = camera_pose(
            Vec3::ZERO,
            rapier3d::math::Rotation::IDENTITY,
            p.camera_mount,
            p.camera_pitch,
        );
        Camera::new(p.intrinsics, pose).unwrap()
    }

    /// A chord's middle lies inside the bend, by less than its sag, and its bias flips and
    /// scales with the curvature.
    #[test]
    fn chords_sit_inside_the_bend_at_mid_range() {
        let bias = ChordBias::of(&camera(), 0.65, false);
        for side in [Side::Centre, Side::Left, Side::Right] {
            let at = |x| bias.at(side, x, 0.01);
            // A left bend (κ > 0): mid-range points of a chord lie left of the curve (inside),
            // by at most span²·κ/8 for a span within 0.2..8 m.
            let mid = at(2.0);
            assert!(mid > 0.0, "{side:?}: chord at 2 m is {mid} m off");
            assert!(mid < 7.8f32.powi(2) * 0.01 / 8.0, "{side:?}: {mid} m");
            // The bias changes sign with the bend and scales with it.
            assert!((bias.at(side, 2.0, -0.02) + 2.0 * mid).abs() < 1e-6);
        }
    }

    #[test]
    fn the_bias_is_linear_in_curvature() {
        let cam = camera();
        for far_quadratic in [false, true] {
            let unit = ChordBias::of(&cam, 0.65, far_quadratic);
            // Modelled at a 40 m radius instead of 100 m, per unit of curvature.
            let sharp = ChordBias::model(&cam, 0.65, 0.025, far_quadratic);
            for side in [Side::Centre, Side::Left, Side::Right] {
                for x in [0.8, 1.5, 2.5, 4.0] {
                    let (a, b) = (unit.at(side, x, 1.0), sharp.at(side, x, 1.0));
                    assert!(
                        (a - b).abs() < 0.15 * a.abs() + 0.05,
                        "{side:?} at {x} m: {a} vs {b}"
                    );
                }
            }
        }
    }

    /// The quadratic's far vertex follows the bend better than the chord's, the same way, and
    /// the nearer vertices are the straight fit's in both.
    #[test]
    fn a_quadratic_far_vertex_is_less_biased() {
        let cam = camera();
        let (chord, quad) = (
            ChordBias::of(&cam, 0.65, false),
            ChordBias::of(&cam, 0.65, true),
        );
        for side in [Side::Centre, Side::Left, Side::Right] {
            let i = side as usize;
            let (c, q) = (&chord.table[i], &quad.table[i]);
            assert_eq!(chord.len[i], 4);
            assert_eq!(c[..3], q[..3], "{side:?}");
            // The far vertex (6.6 m): outside the bend, by about 9 cm per 0.01 1/m as a chord.
            assert!(c[3].1 < -8.0, "{side:?}: {:?}", c[3]);
            assert!(
                q[3].1 > 0.8 * c[3].1 && q[3].1 < 0.3 * c[3].1,
                "{side:?}: {:?}",
                q[3]
            );
        }
    }

    /// The far-vertex factor moves the far vertex's bias only, and 1 is the model itself.
    #[test]
    fn the_far_scale_moves_the_far_vertex_only() {
        let model = ChordBias::of(&camera(), 0.65, true);
        assert_eq!(model.with_far_scale(1.0), model);
        let scaled = model.with_far_scale(1.5);
        for side in [Side::Centre, Side::Left, Side::Right] {
            let i = side as usize;
            let (m, s) = (&model.table[i], &scaled.table[i]);
            assert!(model.far[i], "{side:?}: the far vertex is tabulated");
            assert_eq!(m[..3], s[..3], "{side:?}");
            assert_eq!(s[3].0, m[3].0);
            assert!((s[3].1 - 1.5 * m[3].1).abs() < 1e-6, "{side:?}: {:?}", s[3]);
            let beyond = m[3].0 + 1.0;
            let (a, b) = (scaled.at(side, beyond, 0.01), model.at(side, beyond, 0.01));
            assert!((a - 1.5 * b).abs() < 1e-6, "{side:?}: {a} vs {b}");
        }
        // Without the far vertex in a table, nothing moves.
        let mut near = model;
        near.far = [false; 3];
        assert_eq!(near.with_far_scale(2.0), near);
    }

    #[test]
    fn a_camera_that_sees_no_ground_gives_no_correction() {
        let mut cam = camera();
        cam.pose.pitch = -30f32.to_radians();
        let bias = ChordBias::of(&cam, 0.65, false);
        assert_eq!(bias, ChordBias::default());
        assert_eq!(bias.at(Side::Centre, 2.0, 0.02), 0.0);
    }
}
