//! The robot: a skid-steer platform as one dynamic Rapier rigid body with the camera rigidly
//! mounted on it.
//!
//! Four balls at the wheel positions carry the body on the ground trimesh (they touch the ground
//! and nothing else, via a contact-filter hook), so terrain pitches and rolls the chassis and the
//! camera with it. A sensor box the size of the chassis reports every plant it touches as a Rapier
//! collision event; it exerts no force, so a run that brushes a shrub is counted, not deflected.
//!
//! Drive: body-velocity commands (forward speed, yaw rate) pass through acceleration limits, then
//! a skid-steer slip model (longitudinal slip, turning efficiency below one, lateral drift that
//! grows with speed × yaw rate and decays), and are written into the body's horizontal velocity
//! and yaw rate each physics step; gravity and the wheel contacts own the rest (height, pitch,
//! roll). Frames: body origin at the footprint centre on the ground, x forward, y left, z up.

use crate::camera::{Camera, CameraPose, Intrinsics, Vec3};
use crate::error::{SimError, check_range};
use crate::garden::Material;
use rapier3d::prelude::*;

/// `user_data` material byte of the robot's own colliders (world.rs uses 0–3 for the garden).
pub const ROBOT_TAG: u8 = 0xFF;

/// The garden material a collider's `user_data` encodes (see world.rs), or None for robot parts.
pub fn material_of(user_data: u128) -> Option<Material> {
    match (user_data >> 64) as u8 {
        0 => Some(Material::Soil),
        1 => Some(Material::Leaf),
        2 => Some(Material::Bark),
        3 => Some(Material::Weed),
        _ => None,
    }
}

/// Physical and drive parameters of the platform.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotParams {
    /// Mass (kg).
    pub mass: f32,
    /// Footprint width across the wheels' outer faces (m).
    pub width: f32,
    /// Footprint length (m).
    pub length: f32,
    /// Chassis top above the ground (m).
    pub body_height: f32,
    /// Ground clearance under the chassis (m).
    pub clearance: f32,
    /// Wheel radius (m); the wheel balls.
    pub wheel_radius: f32,
    /// Camera position in the body frame (m). At the front edge so it never sees the chassis.
    pub camera_mount: Vec3,
    /// Camera pitch down relative to the chassis (rad).
    pub camera_pitch: f32,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Top forward speed (m/s).
    pub max_speed: f32,
    /// Longitudinal acceleration limit (m/s²).
    pub max_accel: f32,
    /// Top yaw rate (rad/s).
    pub max_yaw_rate: f32,
    /// Yaw acceleration limit (rad/s²).
    pub max_yaw_accel: f32,
    /// Longitudinal slip: ground speed = wheel speed × (1 − slip).
    pub slip: f32,
    /// Skid-steer turning efficiency: achieved yaw rate / commanded (≤ 1).
    pub turn_efficiency: f32,
    /// Lateral drift per (m/s × rad/s) of turning (m/s), outward.
    pub drift_gain: f32,
    /// Time constant (s) with which lateral drift decays.
    pub drift_tau: f32,
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            mass: 60.0,
            width: 0.6,
            length: 0.8,
            body_height: 0.42,
            clearance: 0.08,
            wheel_radius: 0.12,
            // High enough that the bottom row sees both corridor edges (at 0.6 m the soil
            // fills the bottom rows and the octagon's lower half carries no lateral information).
            camera_mount: Vec3::new(0.42, 0.0, 0.6),
            camera_pitch: 32f32.to_radians(),
            intrinsics: Intrinsics::default(),
            max_speed: 1.5,
            max_accel: 0.8,
            max_yaw_rate: 0.8,
            max_yaw_accel: 2.0,
            slip: 0.02,
            turn_efficiency: 0.85,
            drift_gain: 0.05,
            drift_tau: 0.15,
        }
    }
}

impl RobotParams {
    /// Rejects platforms outside the envelope or with nonsense numbers.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("robot.mass", self.mass, 5.0, 1000.0)?;
        check_range("robot.width", self.width, 0.6, 0.8)?;
        check_range("robot.length", self.length, 0.3, 2.0)?;
        check_range("robot.clearance", self.clearance, 0.0, 0.5)?;
        check_range(
            "robot.body_height",
            self.body_height,
            self.clearance + 0.05,
            1.5,
        )?;
        check_range("robot.wheel_radius", self.wheel_radius, 0.03, 0.4)?;
        check_range("robot.camera_mount.z", self.camera_mount.z, 0.2, 2.0)?;
        check_range("robot.camera_pitch", self.camera_pitch, 0.0, 1.2)?;
        check_range("robot.max_speed", self.max_speed, 0.05, 5.0)?;
        check_range("robot.max_accel", self.max_accel, 0.05, 10.0)?;
        check_range("robot.max_yaw_rate", self.max_yaw_rate, 0.05, 5.0)?;
        check_range("robot.max_yaw_accel", self.max_yaw_accel, 0.05, 50.0)?;
        check_range("robot.slip", self.slip, 0.0, 0.5)?;
        check_range("robot.turn_efficiency", self.turn_efficiency, 0.3, 1.0)?;
        check_range("robot.drift_gain", self.drift_gain, 0.0, 1.0)?;
        check_range("robot.drift_tau", self.drift_tau, 0.01, 5.0)?;
        self.intrinsics.validate()
    }
}

/// A drive command: what the controller asks of the platform.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward speed (m/s).
    pub speed: f32,
    /// Yaw rate (rad/s, positive = turn left).
    pub yaw_rate: f32,
}

/// Where the robot is: planar pose plus the attitude that terrain gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotPose {
    /// Body origin (world).
    pub position: Vec3,
    /// Heading of the body's x axis (rad, about Z).
    pub yaw: f32,
    /// Nose-down pitch (rad).
    pub pitch: f32,
    /// Roll (rad, positive = right side down).
    pub roll: f32,
    /// Forward speed over ground (m/s).
    pub speed: f32,
    /// Yaw rate (rad/s).
    pub yaw_rate: f32,
}

/// The robot in a world: body and collider handles, drive state.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Parameters it was built with.
    pub params: RobotParams,
    /// The rigid body.
    pub body: RigidBodyHandle,
    /// The chassis sensor that reports plant contacts.
    pub sensor: ColliderHandle,
    /// The four wheel balls.
    pub wheels: [ColliderHandle; 4],
    /// Wheel-speed command after the acceleration limits (m/s, rad/s).
    drive: Command,
    /// Lateral drift velocity state (m/s, + = left).
    drift: f32,
}

/// Contact filter: wheels touch only the ground; the sensor ignores the ground and weeds.
#[derive(Debug, Clone, Copy)]
pub struct RobotHooks {
    /// The ground collider of the world.
    pub ground: ColliderHandle,
}

impl PhysicsHooks for RobotHooks {
    fn filter_contact_pair(&self, c: &PairFilterContext) -> Option<SolverFlags> {
        (c.collider1 == self.ground || c.collider2 == self.ground)
            .then_some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }

    fn filter_intersection_pair(&self, c: &PairFilterContext) -> bool {
        let other = |h: ColliderHandle| c.colliders.get(h).and_then(|x| material_of(x.user_data));
        [other(c.collider1), other(c.collider2)]
            .iter()
            .any(|m| matches!(m, Some(Material::Leaf | Material::Bark)))
    }
}

/// Yaw, nose-down pitch and roll of a rotation (Z-Y-X), matching [`CameraPose`]'s conventions.
fn yaw_pitch_roll(r: Rotation) -> (f32, f32, f32) {
    let f = r * Vec3::X;
    let left = r * Vec3::Y;
    let yaw = f.y.atan2(f.x);
    let pitch = (-f.z).clamp(-1.0, 1.0).asin();
    // Level left vector for this heading; roll is the tilt of the body's left axis from it.
    let roll = left.z.atan2(left.x * -yaw.sin() + left.y * yaw.cos());
    (yaw, pitch, roll)
}

/// Camera pose for a camera whose optical axis is the body's x axis pitched down by `pitch`,
/// mounted at `mount` in a body with pose (`position`, `rotation`).
pub fn camera_pose(position: Vec3, rotation: Rotation, mount: Vec3, pitch: f32) -> CameraPose {
    let cam_rot = rotation * Rotation::from_rotation_y(pitch);
    let f = cam_rot * Vec3::X;
    let right = cam_rot * -Vec3::Y;
    let yaw = f.y.atan2(f.x);
    let cam_pitch = (-f.z).clamp(-1.0, 1.0).asin();
    // Unrolled axes for this yaw/pitch (see CameraPose::axes); roll is the right axis' turn
    // toward the unrolled down axis.
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = cam_pitch.sin_cos();
    let right_h = Vec3::new(sy, -cy, 0.0);
    let down0 = -(Vec3::Z * cp + Vec3::new(cy, sy, 0.0) * sp);
    let roll = right.dot(down0).atan2(right.dot(right_h));
    CameraPose {
        position: position + rotation * mount,
        yaw,
        pitch: cam_pitch,
        roll,
    }
}

impl Robot {
    /// Puts the robot into `world` at planar position (x, y) and heading `yaw`, resting on the
    /// ground height `ground_z` under it.
    pub fn spawn(
        physics: &mut PhysicsWorld,
        params: RobotParams,
        x: f32,
        y: f32,
        ground_z: f32,
        yaw: f32,
    ) -> Result<Robot, SimError> {
        params.validate()?;
        let p = &params;
        let com_z = (p.clearance + p.body_height) * 0.5;
        let (w, l, h) = (p.width, p.length, p.body_height);
        // A box's principal inertia about its centre.
        let inertia = Vec3::new(
            p.mass * (w * w + h * h) / 12.0,
            p.mass * (l * l + h * h) / 12.0,
            p.mass * (w * w + l * l) / 12.0,
        );
        let body = RigidBodyBuilder::dynamic()
            .translation(Vec3::new(x, y, ground_z + 0.01))
            .rotation(Vec3::new(0.0, 0.0, yaw))
            .additional_mass_properties(MassProperties::new(
                Vec3::new(0.0, 0.0, com_z),
                p.mass,
                inertia,
            ))
            .can_sleep(false)
            .user_data(u128::from(ROBOT_TAG) << 64)
            .build();
        let body = physics.insert_body(body);
        let tag = u128::from(ROBOT_TAG) << 64;
        let r = p.wheel_radius;
        let (wx, wy) = (p.length * 0.5 - r, p.width * 0.5 - r);
        let mut wheels = [ColliderHandle::invalid(); 4];
        for (k, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
            .into_iter()
            .enumerate()
        {
            let c = ColliderBuilder::ball(r)
                .translation(Vec3::new(sx * wx, sy * wy, r))
                .density(0.0)
                .friction(0.0)
                .restitution(0.0)
                .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS)
                .user_data(tag)
                .build();
            if let Some(slot) = wheels.get_mut(k) {
                *slot = physics.insert_collider(c, Some(body));
            }
        }
        let half_h = (p.body_height - p.clearance) * 0.5;
        let sensor = ColliderBuilder::cuboid(p.length * 0.5, p.width * 0.5, half_h)
            .translation(Vec3::new(0.0, 0.0, p.clearance + half_h))
            .density(0.0)
            .sensor(true)
            .active_events(ActiveEvents::COLLISION_EVENTS)
            .active_hooks(ActiveHooks::FILTER_INTERSECTION_PAIR)
            .user_data(tag)
            .build();
        let sensor = physics.insert_collider(sensor, Some(body));
        Ok(Robot {
            params,
            body,
            sensor,
            wheels,
            drive: Command::default(),
            drift: 0.0,
        })
    }

    /// The body's current pose and planar velocities.
    pub fn pose(&self, physics: &PhysicsWorld) -> RobotPose {
        let Some(b) = physics.bodies.get(self.body) else {
            return RobotPose {
                position: Vec3::ZERO,
                yaw: 0.0,
                pitch: 0.0,
                roll: 0.0,
                speed: 0.0,
                yaw_rate: 0.0,
            };
        };
        let rot = *b.rotation();
        let (yaw, pitch, roll) = yaw_pitch_roll(rot);
        let fwd = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
        RobotPose {
            position: b.translation(),
            yaw,
            pitch,
            roll,
            speed: b.linvel().dot(fwd),
            yaw_rate: b.angvel().z,
        }
    }

    /// The camera as mounted, in the world, from the body's exact pose.
    pub fn camera(&self, physics: &PhysicsWorld) -> Result<Camera, SimError> {
        let (pos, rot) = physics
            .bodies
            .get(self.body)
            .map_or((Vec3::ZERO, Rotation::IDENTITY), |b| {
                (b.translation(), *b.rotation())
            });
        Camera::new(
            self.params.intrinsics,
            camera_pose(pos, rot, self.params.camera_mount, self.params.camera_pitch),
        )
    }

    /// The camera in the robot's level frame (origin on the ground under the body origin, x along
    /// the heading), tilted by the measured pitch and roll (an IMU): what the controller uses to
    /// turn image points into ground points, assuming locally flat ground.
    pub fn camera_in_level_frame(&self, pitch: f32, roll: f32) -> Result<Camera, SimError> {
        let rot = Rotation::from_rotation_y(pitch) * Rotation::from_rotation_x(roll);
        Camera::new(
            self.params.intrinsics,
            camera_pose(
                Vec3::ZERO,
                rot,
                self.params.camera_mount,
                self.params.camera_pitch,
            ),
        )
    }

    /// Applies `cmd` for one physics step of `dt` seconds: acceleration limits, slip, drift.
    pub fn drive(&mut self, physics: &mut PhysicsWorld, cmd: Command, dt: f32) {
        let p = &self.params;
        let speed = cmd.speed.clamp(-p.max_speed, p.max_speed);
        let yaw_rate = cmd.yaw_rate.clamp(-p.max_yaw_rate, p.max_yaw_rate);
        let dv = (speed - self.drive.speed).clamp(-p.max_accel * dt, p.max_accel * dt);
        let dw =
            (yaw_rate - self.drive.yaw_rate).clamp(-p.max_yaw_accel * dt, p.max_yaw_accel * dt);
        self.drive.speed += dv;
        self.drive.yaw_rate += dw;
        let ground_speed = self.drive.speed * (1.0 - p.slip);
        let ground_yaw_rate = self.drive.yaw_rate * p.turn_efficiency;
        // Outward (right for a left turn) drift, first-order.
        let target_drift = -p.drift_gain * ground_speed * ground_yaw_rate;
        self.drift += (target_drift - self.drift) * (dt / p.drift_tau).min(1.0);
        let drift = self.drift;
        let Some(b) = physics.bodies.get_mut(self.body) else {
            return;
        };
        let (yaw, _, _) = yaw_pitch_roll(*b.rotation());
        let fwd = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
        let left = Vec3::new(-yaw.sin(), yaw.cos(), 0.0);
        let v = b.linvel();
        b.set_linvel(fwd * ground_speed + left * drift + Vec3::Z * v.z, true);
        let w = b.angvel();
        b.set_angvel(Vec3::new(w.x, w.y, ground_yaw_rate), true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_pose_of_a_level_body_is_the_mount() {
        let rot = Rotation::from_rotation_z(0.3);
        let c = camera_pose(Vec3::new(1.0, 2.0, 0.0), rot, Vec3::new(0.4, 0.0, 0.6), 0.3);
        assert!((c.yaw - 0.3).abs() < 1e-5);
        assert!((c.pitch - 0.3).abs() < 1e-5);
        assert!(c.roll.abs() < 1e-5);
        assert!((c.position.z - 0.6).abs() < 1e-5);
        assert!((c.position.x - (1.0 + 0.4 * 0.3f32.cos())).abs() < 1e-5);
    }

    #[test]
    fn camera_pose_axes_match_the_rotated_body() {
        // Body pitched nose down 0.05 and rolled 0.04: the camera's axes from its yaw/pitch/roll
        // must equal the body rotation applied to the mount's axes.
        let rot = Rotation::from_rotation_z(-0.2)
            * Rotation::from_rotation_y(0.05)
            * Rotation::from_rotation_x(0.04);
        let pose = camera_pose(Vec3::ZERO, rot, Vec3::ZERO, 0.3);
        let (f, r, d) = pose.axes();
        let cam = rot * Rotation::from_rotation_y(0.3);
        for (a, b) in [(f, cam * Vec3::X), (r, cam * -Vec3::Y), (d, cam * -Vec3::Z)] {
            assert!((a - b).length() < 1e-5, "{a:?} vs {b:?}");
        }
        let (yaw, pitch, roll) = yaw_pitch_roll(rot);
        assert!((yaw + 0.2).abs() < 1e-4 && (pitch - 0.05).abs() < 1e-4);
        assert!((roll - 0.04).abs() < 1e-3, "{roll}");
    }

    #[test]
    fn bad_params_are_rejected() {
        for p in [
            RobotParams {
                width: 1.2,
                ..RobotParams::default()
            },
            RobotParams {
                mass: f32::NAN,
                ..RobotParams::default()
            },
            RobotParams {
                turn_efficiency: 1.5,
                ..RobotParams::default()
            },
        ] {
            assert!(matches!(p.validate(), Err(SimError::InvalidSpec { .. })));
        }
    }
}
