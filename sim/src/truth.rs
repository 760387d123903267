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
}
