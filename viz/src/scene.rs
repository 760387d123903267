//! Plain scene types the recorder takes: poses, plants, ground. Callers (the simulator) convert
//! their own types at the edge, so this crate needs neither Rapier nor a maths library.

/// A rigid pose: `rotation` holds the body's axes in the parent frame as columns, so a body
/// point `p` sits at `rotation · p + translation` in the parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose3 {
    /// Origin of the body in the parent frame (m).
    pub translation: [f32; 3],
    /// Columns: the body's x, y, z axes in the parent frame.
    pub rotation: [[f32; 3]; 3],
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Pose3 {
    /// No rotation, no offset.
    pub const IDENTITY: Pose3 = Pose3 {
        translation: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// A Z-up vehicle pose: yaw about Z, then pitch about the body's y (positive turns the
    /// nose, +x, down), then roll about the body's x (positive lowers the −y side).
    pub fn from_yaw_pitch_roll(translation: [f32; 3], yaw: f32, pitch: f32, roll: f32) -> Pose3 {
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sr, cr) = roll.sin_cos();
        // R = Rz(yaw) · Ry(pitch) · Rx(roll), written out by columns.
        let x = [cy * cp, sy * cp, -sp];
        let y = [cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr];
        let z = [cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr];
        Pose3 {
            translation,
            rotation: [x, y, z],
        }
    }

    /// `self` expressed in `parent`'s body frame: parent⁻¹ · self. Used for the camera, which
    /// the viewer nests under the robot.
    pub fn relative_to(&self, parent: &Pose3) -> Pose3 {
        let pr = parent.rotation;
        // Rᵀ · v: the components of a parent-frame vector along the parent's axes.
        let inv = |v: [f32; 3]| [dot(pr[0], v), dot(pr[1], v), dot(pr[2], v)];
        Pose3 {
            translation: inv(sub(self.translation, parent.translation)),
            rotation: self.rotation.map(inv),
        }
    }

    /// A parent-frame point of a body-frame point.
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = self.rotation;
        let mut out = self.translation;
        for (axis, &c) in r.iter().zip(&p) {
            for (o, &a) in out.iter_mut().zip(axis) {
                *o += a * c;
            }
        }
        out
    }
}

/// A shrub as an ellipsoid: the viewer needs the shape, not the leaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shrub {
    /// Centre (m, world).
    pub centre: [f32; 3],
    /// Half sizes along x, y, z (m).
    pub half_size: [f32; 3],
    /// sRGB colour.
    pub colour: [u8; 3],
}

/// The ground as a regular height grid (row-major, `nx` columns along x).
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// World x, y of vertex (0, 0).
    pub origin: [f32; 2],
    /// Vertex spacing (m).
    pub cell: f32,
    /// Vertices along x.
    pub nx: usize,
    /// Vertices along y.
    pub ny: usize,
    /// Heights, `nx · ny`, row-major.
    pub heights: Vec<f32>,
    /// sRGB colour.
    pub colour: [u8; 3],
}

/// Everything static about a garden.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GardenScene {
    /// One per plant.
    pub shrubs: Vec<Shrub>,
    /// The terrain.
    pub ground: Option<Ground>,
    /// The true row centre as a polyline (m, world).
    pub row_centre: Vec<[f32; 3]>,
    /// Centre of the robot's chassis box in the body frame (m), for `world/robot/body`.
    pub robot_box_centre: [f32; 3],
    /// Half sizes of that box (m); all zero = no box.
    pub robot_half_size: [f32; 3],
}

/// A pinhole camera with the principal point at the image centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length (px).
    pub focal_px: f32,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
}

/// A camera frame: raw RGB, or already compressed (JPEG/PNG bytes) to keep recordings small.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraImage<'a> {
    /// Interleaved RGB, `3 · width · height` bytes.
    Rgb {
        /// The bytes.
        rgb: &'a [u8],
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
    },
    /// A JPEG file's bytes.
    Jpeg(&'a [u8]),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn yaw_turns_x_to_the_left() {
        let p = Pose3::from_yaw_pitch_roll([0.0; 3], core::f32::consts::FRAC_PI_2, 0.0, 0.0);
        assert!(close(p.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
    }

    #[test]
    fn positive_pitch_is_nose_down_and_roll_lowers_the_right() {
        let p = Pose3::from_yaw_pitch_roll([0.0; 3], 0.0, 0.3, 0.0);
        assert!(p.apply([1.0, 0.0, 0.0])[2] < 0.0);
        let r = Pose3::from_yaw_pitch_roll([0.0; 3], 0.0, 0.0, 0.3);
        assert!(r.apply([0.0, -1.0, 0.0])[2] < 0.0);
    }

    #[test]
    fn relative_pose_composes_back() {
        let parent = Pose3::from_yaw_pitch_roll([1.0, 2.0, 0.5], 0.7, 0.1, -0.05);
        let child = Pose3::from_yaw_pitch_roll([1.3, 2.1, 1.4], 0.6, 0.4, 0.02);
        let rel = child.relative_to(&parent);
        for p in [[0.0, 0.0, 0.0], [1.0, -2.0, 0.5], [0.0, 0.0, 3.0]] {
            let via = parent.apply(rel.apply(p));
            assert!(
                close(via, child.apply(p)),
                "{via:?} vs {:?}",
                child.apply(p)
            );
        }
    }
}
