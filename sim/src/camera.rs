//! Pinhole camera on the robot: intrinsics, pose, and the project/unproject pair that the renderer,
//! the ground-truth line and (later) the controller all share.
//!
//! World frame: Z up, X along the rows (forward), Y to the left. Camera frame: forward, right,
//! down; pixel (u, v) has its centre at (u + 0.5, v + 0.5), u to the right, v down.

use crate::error::{SimError, check_range};
pub use rapier3d::math::Vector as Vec3;

/// Intrinsics of a square-pixel pinhole with the principal point at the image centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Horizontal field of view in degrees.
    pub hfov_deg: f32,
}

impl Default for Intrinsics {
    fn default() -> Self {
        Intrinsics {
            width: goji_core::WIDTH,
            height: goji_core::HEIGHT,
            hfov_deg: 90.0,
        }
    }
}

impl Intrinsics {
    /// Rejects sizes the detector cannot take and absurd fields of view.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.width < 8 || self.width > goji_core::MAX_WIDTH {
            return Err(SimError::spec(
                "width",
                format!(
                    "must be in [8, {}], got {}",
                    goji_core::MAX_WIDTH,
                    self.width
                ),
            ));
        }
        if self.height < 8 || self.height > goji_core::MAX_HEIGHT {
            return Err(SimError::spec(
                "height",
                format!(
                    "must be in [8, {}], got {}",
                    goji_core::MAX_HEIGHT,
                    self.height
                ),
            ));
        }
        check_range("hfov_deg", self.hfov_deg, 10.0, 150.0)
    }

    /// Focal length in pixels.
    pub fn focal(&self) -> f32 {
        (self.width as f32 * 0.5) / (self.hfov_deg.to_radians() * 0.5).tan()
    }

    /// Vertical field of view in degrees.
    pub fn vfov_deg(&self) -> f32 {
        2.0 * ((self.height as f32 * 0.5) / self.focal())
            .atan()
            .to_degrees()
    }
}

/// Where the camera is and where it looks. Yaw about Z (0 = +X, positive = to the left),
/// pitch down positive, roll about the optical axis (positive = clockwise in the image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre in world coordinates (metres).
    pub position: Vec3,
    /// Heading in radians.
    pub yaw: f32,
    /// Downward tilt in radians.
    pub pitch: f32,
    /// Roll in radians.
    pub roll: f32,
}

impl CameraPose {
    /// Rejects non-finite poses.
    pub fn validate(&self) -> Result<(), SimError> {
        let p = self.position;
        for (f, v) in [("pose.x", p.x), ("pose.y", p.y), ("pose.z", p.z)] {
            check_range(f, v, -1.0e5, 1.0e5)?;
        }
        check_range("pose.yaw", self.yaw, -10.0, 10.0)?;
        check_range("pose.pitch", self.pitch, -1.5, 1.5)?;
        check_range("pose.roll", self.roll, -1.5, 1.5)
    }

    /// Orthonormal camera axes in world coordinates: (forward, right, down).
    pub fn axes(&self) -> (Vec3, Vec3, Vec3) {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        // Heading frame, then pitch down about the right axis.
        let fwd_h = Vec3::new(cy, sy, 0.0);
        let right_h = Vec3::new(sy, -cy, 0.0);
        let up = Vec3::new(0.0, 0.0, 1.0);
        let forward = fwd_h * cp - up * sp;
        let down0 = -(up * cp + fwd_h * sp);
        // Roll about forward: positive turns the image clockwise.
        let (sr, cr) = self.roll.sin_cos();
        let right = right_h * cr + down0 * sr;
        let down = down0 * cr - right_h * sr;
        (forward, right, down)
    }
}

/// A camera: intrinsics plus pose. `project` and `unproject` are exact inverses on the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image size and field of view.
    pub intrinsics: Intrinsics,
    /// Pose in the world.
    pub pose: CameraPose,
}

impl Camera {
    /// A validated camera.
    pub fn new(intrinsics: Intrinsics, pose: CameraPose) -> Result<Self, SimError> {
        intrinsics.validate()?;
        pose.validate()?;
        Ok(Camera { intrinsics, pose })
    }

    /// Projects a world point to continuous pixel coordinates (pixel (u, v) spans [u, u+1)).
    /// None when the point is not in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let (f, r, d) = self.pose.axes();
        let rel = p - self.pose.position;
        let z = rel.dot(f);
        if z <= 1e-6 {
            return None;
        }
        let k = self.intrinsics.focal();
        let u = self.intrinsics.width as f32 * 0.5 + k * rel.dot(r) / z;
        let v = self.intrinsics.height as f32 * 0.5 + k * rel.dot(d) / z;
        Some((u, v))
    }

    /// Unit ray direction (world) through continuous pixel coordinates (u, v).
    pub fn unproject(&self, u: f32, v: f32) -> Vec3 {
        let (f, r, d) = self.pose.axes();
        let k = self.intrinsics.focal();
        let x = (u - self.intrinsics.width as f32 * 0.5) / k;
        let y = (v - self.intrinsics.height as f32 * 0.5) / k;
        (f + r * x + d * y).normalize()
    }

    /// Ray direction through the centre of pixel (px, py).
    pub fn pixel_ray(&self, px: usize, py: usize) -> Vec3 {
        self.unproject(px as f32 + 0.5, py as f32 + 0.5)
    }

    /// Where the ray through (u, v) meets the horizontal plane z = `ground_z`; None if it never does
    /// (at or above the horizon). The controller uses this to turn an image line into a ground line.
    pub fn ground_point(&self, u: f32, v: f32, ground_z: f32) -> Option<Vec3> {
        let dir = self.unproject(u, v);
        if dir.z >= -1e-6 {
            return None;
        }
        let t = (ground_z - self.pose.position.z) / dir.z;
        if t <= 0.0 {
            return None;
        }
        Some(self.pose.position + dir * t)
    }

    /// Image row (continuous) of the horizon at the image centre column; may lie outside the image.
    pub fn horizon_row(&self) -> f32 {
        let (f, _, d) = self.pose.axes();
        // A far point straight ahead at camera height, projected.
        let ahead = Vec3::new(f.x, f.y, 0.0).normalize();
        let k = self.intrinsics.focal();
        let z = ahead.dot(f);
        self.intrinsics.height as f32 * 0.5 + k * ahead.dot(d) / z.max(1e-6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(yaw: f32, pitch: f32, roll: f32) -> Camera {
        Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: Vec3::new(1.0, -0.3, 0.6),
                yaw,
                pitch,
                roll,
            },
        )
        .unwrap()
    }

    #[test]
    fn project_unproject_round_trip() {
        for &(yaw, pitch, roll) in &[(0.0, 0.38, 0.0), (0.08, 0.3, 0.02), (-0.1, 0.45, -0.05)] {
            let c = cam(yaw, pitch, roll);
            for v in (0..208).step_by(13) {
                for u in (0..416).step_by(29) {
                    let (uf, vf) = (u as f32 + 0.5, v as f32 + 0.5);
                    let dir = c.unproject(uf, vf);
                    let p = c.pose.position + dir * 3.7;
                    let (pu, pv) = c.project(p).unwrap();
                    assert!(
                        (pu - uf).abs() < 1e-2 && (pv - vf).abs() < 1e-2,
                        "{u},{v} -> {pu},{pv}"
                    );
                    if let Some(g) = c.ground_point(uf, vf, 0.0) {
                        assert!(g.z.abs() < 1e-4);
                        let (gu, gv) = c.project(g).unwrap();
                        assert!((gu - uf).abs() < 2e-2 && (gv - vf).abs() < 2e-2);
                    }
                }
            }
        }
    }

    #[test]
    fn axes_are_orthonormal_and_pitch_looks_down() {
        let (f, r, d) = cam(0.2, 0.4, 0.1).pose.axes();
        for (a, b) in [(f, r), (f, d), (r, d)] {
            assert!(a.dot(b).abs() < 1e-5);
        }
        for a in [f, r, d] {
            assert!((a.length() - 1.0).abs() < 1e-5);
        }
        let c = cam(0.0, 0.4, 0.0);
        let (f, r, _) = c.pose.axes();
        assert!(f.z < 0.0, "pitched down");
        assert!(r.y < 0.0, "right is -Y when looking along +X");
        // A point to the left projects to the left half.
        let (u, _) = c.project(Vec3::new(5.0, 1.0, 0.0)).unwrap();
        assert!(u < 208.0);
        assert!(c.project(Vec3::new(-5.0, 0.0, 0.0)).is_none());
    }

    #[test]
    fn bad_intrinsics_are_rejected() {
        let bad = [
            Intrinsics {
                width: 0,
                ..Intrinsics::default()
            },
            Intrinsics {
                height: 100_000,
                ..Intrinsics::default()
            },
            Intrinsics {
                hfov_deg: f32::NAN,
                ..Intrinsics::default()
            },
            Intrinsics {
                hfov_deg: 179.0,
                ..Intrinsics::default()
            },
        ];
        for b in bad {
            let e = b.validate().unwrap_err();
            assert!(matches!(e, SimError::InvalidSpec { .. }), "{e}");
        }
    }
}
