//! The closed loop: physics at a fixed step, the camera and detector at their own rate with the
//! detector's latency, the controller in between, metrics against the truth.
//!
//! One run builds its world once, spawns the robot in it, then repeats: every physics step the
//! controller turns the stored line into a command and the robot drives; every camera tick the
//! renderer draws the robot's camera view, the detector (warm-started from the last confident
//! octagon) finds the line, and the result is queued to reach the controller `latency_s` later,
//! tied to the odometry pose at capture. Everything is seeded and no wall-clock time feeds back,
//! so the same scenario and seed give the same track, bit for bit.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::Instant;

use goji_core::pipeline::{Detection, DetectorConfig, NoLine, Workspace};
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{FrameView, octagon::Octagon};
use rapier3d::prelude::*;

use crate::camera::{CameraPose, Vec3};
use crate::control::{ControlParams, Controller, Gate, GroundLine, Measurement, Odometry};
use crate::error::{SimError, check_range};
use crate::garden::{Garden, Material};
use crate::lighting::Lighting;
use crate::metrics::{Accumulator, END_ZONE_M, RunSummary};
use crate::noise::{Rng, mix64};
use crate::odometry::{DeadReckoning, OdometryNoise};
use crate::render::{Frame, Motion, RenderOptions, Renderer};
use crate::robot::{Command, Robot, RobotHooks, RobotParams, RobotPose, material_of};
use crate::scenario::Scenario;
use crate::truth::{LinePoint, centre_line, vertex_rows};
use crate::world::World;

/// Rates, latency, and the parts' settings.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// Physics steps per second.
    pub physics_hz: f32,
    /// Camera frames per second; must divide `physics_hz`.
    pub camera_hz: f32,
    /// Time from capture to the detection reaching the controller (s); rounded to steps.
    pub latency_s: f32,
    /// Detector configuration (default `DetectorConfig::DRIVING`: the far vertex follows a bend).
    pub detector: DetectorConfig,
    /// Renderer settings (threads; noise seed and motion are set per frame).
    pub render: RenderOptions,
    /// Motion blur from the body's velocity, exposure (s); None = sharp frames.
    pub exposure_s: Option<f32>,
    /// The platform.
    pub robot: RobotParams,
    /// The controller.
    pub control: ControlParams,
    /// Along-row start of the body origin (m).
    pub start_x: f32,
    /// Share of net-plant pixels (grey ≥ 128) in the frame below which the frame looks past the
    /// row's end.
    pub row_end_share: f32,
    /// Consecutive such frames that make a row end.
    pub row_end_frames: u32,
    /// The gyro and wheel odometry the controller's pose comes from; None = the body's true
    /// pose (as before session 25).
    pub odometry: Option<OdometryNoise>,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            physics_hz: 100.0,
            camera_hz: 10.0,
            latency_s: 0.1,
            detector: DetectorConfig::DRIVING,
            render: RenderOptions::default(),
            exposure_s: Some(1.0 / 250.0),
            robot: RobotParams::default(),
            control: ControlParams::default(),
            start_x: 1.0,
            row_end_share: 0.02,
            row_end_frames: 2,
            odometry: Some(OdometryNoise::default()),
        }
    }
}

impl LoopConfig {
    /// Rejects rates and settings that make no loop.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("physics_hz", self.physics_hz, 20.0, 2000.0)?;
        check_range("camera_hz", self.camera_hz, 0.5, self.physics_hz)?;
        let ratio = self.physics_hz / self.camera_hz;
        if (ratio - ratio.round()).abs() > 1e-3 {
            return Err(SimError::spec(
                "camera_hz",
                format!(
                    "must divide physics_hz {} (got {})",
                    self.physics_hz, self.camera_hz
                ),
            ));
        }
        check_range("latency_s", self.latency_s, 0.0, 2.0)?;
        if let Some(e) = self.exposure_s {
            check_range("exposure_s", e, 0.0, 0.1)?;
        }
        check_range("start_x", self.start_x, 0.0, 10.0)?;
        check_range("row_end_share", self.row_end_share, 0.0, 1.0)?;
        self.detector
            .validate()
            .map_err(|e| SimError::spec("detector", e.to_string()))?;
        self.render.validate()?;
        self.robot.validate()?;
        if let Some(n) = &self.odometry {
            n.validate()?;
        }
        self.control.validate()
    }
}

/// One physics step, for recorders.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord {
    /// Simulated time (s).
    pub t: f32,
    /// True robot pose.
    pub pose: RobotPose,
    /// The command applied: the controller's, plus `bend_yaw_rate`.
    pub command: Command,
    /// What [`crate::control::RateLoop`] added to the controller's yaw rate for the bend's
    /// share of the turn deficit (rad/s; 0 with the loop off).
    pub bend_yaw_rate: f32,
    /// The turning efficiency the rate loop has measured (the gyro's yaw rate over the one
    /// given), `None` with the loop off (`rate_window` 0).
    pub turn_efficiency: Option<f32>,
    /// Signed cross-track error of the body origin (m, + = left of the row centre).
    pub cross_track: f32,
    /// Heading error against the row (rad).
    pub heading_error: f32,
    /// Gate state.
    pub gate: Gate,
    /// The controller's row estimate's curvature (1/m, + = bends left), once it has one.
    pub curvature: Option<f32>,
    /// The curvature it holds while the row's far end is open (1/m).
    pub held_curvature: Option<f32>,
    /// The estimate's (offset, heading) of the robot when it gave the command (m, rad; + =
    /// left), to set against `cross_track` and `heading_error`: their difference is what the
    /// estimate gets wrong, the rest is how the robot follows it.
    pub estimate: Option<(f32, f32)>,
    /// Where dead reckoning puts the robot after the step (its frame starts at the true start
    /// pose, so the difference from `pose` is the odometry's drift).
    pub odometry: Odometry,
}

impl StepRecord {
    /// How far dead reckoning has drifted from the truth: (distance in m, heading in rad, +
    /// = the odometry turned further left).
    pub fn odometry_drift(&self) -> (f32, f32) {
        let (p, o) = (self.pose.position, self.odometry);
        ((o.x - p.x).hypot(o.y - p.y), wrap(o.yaw - self.pose.yaw))
    }
}

/// The planar pose (x, y, yaw) the controller has: dead reckoning's, or the body's own.
fn reckoned(reckoning: Option<&DeadReckoning>, pose: &RobotPose) -> (f32, f32, f32) {
    reckoning.map_or(
        (pose.position.x, pose.position.y, pose.yaw),
        DeadReckoning::pose,
    )
}

/// One camera frame, for recorders.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// Frame number from 0.
    pub index: u32,
    /// Capture time (s).
    pub t: f32,
    /// True robot pose at capture.
    pub pose: RobotPose,
    /// True camera pose at capture.
    pub camera: CameraPose,
    /// What the detector returned.
    pub detection: Detection,
    /// The detection as a ground line (confident frames).
    pub ground_line: Option<GroundLine>,
    /// What the controller was told.
    pub measurement: Measurement,
    /// The true centre line at the vertex rows.
    pub truth: Vec<LinePoint>,
    /// Mean |detected − true| column over visible points (px), for confident frames.
    pub line_error_px: Option<f32>,
    /// Net-plant share of the frame (row-end cue; the name is from when it was the lower two
    /// thirds).
    pub lower_plant_share: f32,
    /// Ground width of the octagon's top edge (m; the far-open cue), where the GA ran.
    pub far_width: Option<f32>,
    /// Wall time of the render (s).
    pub render_s: f32,
    /// Wall time of the detection (s).
    pub detect_s: f32,
    /// Of `detect_s`, the net, Otsu and noise removal (the rest is the GA and the line).
    pub segment_s: f32,
}

/// Things that happen once.
#[derive(Debug, Clone, PartialEq)]
pub enum LoopEvent {
    /// The chassis started touching a plant collider.
    Contact {
        /// Time (s).
        t: f32,
        /// Leaf or bark.
        material: Material,
        /// Robot position.
        position: Vec3,
    },
    /// The gate changed state.
    Gate {
        /// Time (s).
        t: f32,
        /// New state.
        gate: Gate,
    },
    /// The run ended.
    End {
        /// Time (s).
        t: f32,
        /// "row-end", "stopped", "overran" or "timeout".
        reason: &'static str,
    },
}

/// Callbacks for whoever records a run (the Rerun recorder, tests).
pub trait LoopObserver {
    /// Once, after the garden is built and before the first step.
    fn on_start(&mut self, _garden: &Garden, _cfg: &LoopConfig) {}
    /// After every physics step.
    fn on_step(&mut self, _step: &StepRecord) {}
    /// After every camera frame, with the rendered frame.
    fn on_frame(&mut self, _record: &FrameRecord, _frame: &Frame) {}
    /// After every camera frame, with the detector's buffers of that frame (grey, masks);
    /// by default [`LoopObserver::on_frame`].
    fn on_frame_stages(&mut self, record: &FrameRecord, frame: &Frame, _ws: &Workspace) {
        self.on_frame(record, frame);
    }
    /// On every event.
    fn on_event(&mut self, _event: &LoopEvent) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl LoopObserver for NoObserver {}

/// Collects Rapier's collision events during a step.
#[derive(Debug, Default)]
struct Events(Mutex<Vec<CollisionEvent>>);

impl EventHandler for Events {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _pair: Option<&ContactPair>,
    ) {
        if let Ok(mut v) = self.0.lock() {
            v.push(event);
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

fn wrap(a: f32) -> f32 {
    (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

/// Signed cross-track (m, + = left) and heading error (rad) of a pose against the row centre.
pub fn row_errors(garden: &Garden, pose: &RobotPose) -> (f32, f32) {
    let p = pose.position;
    let c = garden.corridor_centre(p.x);
    let h = garden.heading(p.x);
    ((p.y - c.y) * h.cos(), wrap(pose.yaw - h))
}

/// Share of pixels whose net output says plant (grey ≥ 128) in the whole frame. With the wide,
/// steep camera the lower rows see mostly corridor soil even mid-row (a share of 0.00–0.05
/// there, which made a gap look like the row's end); the shrubs beside and ahead fill the upper
/// part (about 0.2 of the frame mid-row, under 0.02 once the last plants leave the view).
fn plant_share(grey: &[u8], width: usize, height: usize) -> f32 {
    let lower = grey.get(..width * height).unwrap_or(grey);
    if lower.is_empty() {
        return 0.0;
    }
    lower.iter().filter(|&&g| g >= 128).count() as f32 / lower.len() as f32
}

/// Runs one scenario with the given detector weights; `observer` sees every step and frame.
pub fn run(
    scenario: &Scenario,
    weights: &Weights,
    cfg: &LoopConfig,
    observer: &mut dyn LoopObserver,
) -> Result<RunSummary, SimError> {
    let wall = Instant::now();
    scenario.validate()?;
    cfg.validate()?;
    let mut garden = Garden::generate(&scenario.garden_spec(), scenario.garden_seed())?;
    let (w, h) = (cfg.robot.intrinsics.width, cfg.robot.intrinsics.height);
    let mut faults = crate::faults::Injector::new(&scenario.faults, scenario.seed, w, h)?;
    faults.cut_gap(&mut garden);
    let mut freshness = crate::faults::Freshness::default();
    let mut world = World::new(garden);
    world.physics.gravity = Vec3::new(0.0, 0.0, -9.81);
    let dt = 1.0 / cfg.physics_hz;
    world.physics.integration_parameters.dt = dt;
    let hooks = RobotHooks {
        ground: world.ground,
    };

    // Start pose: offset and yaw relative to the row at start_x.
    let g = &world.garden;
    let x0 = cfg.start_x;
    let c0 = g.corridor_centre(x0);
    let h0 = g.heading(x0);
    let (sx, sy) = (
        c0.x - h0.sin() * scenario.initial_offset,
        c0.y + h0.cos() * scenario.initial_offset,
    );
    let gz = g.terrain.height(sx, sy);
    let mut robot = Robot::spawn(
        &mut world.physics,
        cfg.robot.clone(),
        sx,
        sy,
        gz,
        h0 + scenario.initial_yaw,
    )?;
    let mut light_rng = Rng::new(scenario.light_seed());
    let lighting = Lighting::sample(scenario.category, h0, &mut light_rng);
    let mut controller = Controller::new(cfg.control.clone(), scenario.speed)?;
    controller.set_chord_bias(
        crate::chord::ChordBias::of(
            &robot.camera_in_level_frame(0.0, 0.0)?,
            cfg.control.half_width,
            cfg.detector.edges.is_some_and(|e| e.far_quadratic),
        )
        .with_far_scale(cfg.control.chord_far_scale),
    );
    controller.set_camera_ahead(cfg.robot.camera_mount.x);
    let mut ws = Box::new(Workspace::new());
    let mut ga_rng = SplitMix64::new(mix64(scenario.seed ^ 0x6A_0001));
    let events = Events::default();
    observer.on_start(&world.garden, cfg);

    let steps_per_frame = (cfg.physics_hz / cfg.camera_hz).round().max(1.0) as u64;
    let latency_steps = (cfg.latency_s / dt).round() as u64;
    let settle_steps = (0.3 / dt).round() as u64;
    let row_length = scenario.row_length;
    // The end zone lies before the corridor's last plant (not the planted length, which a
    // gap at the row's end cuts short).
    let end_zone = world.garden.corridor_end() - END_ZONE_M;
    let time_limit = 2.0 * (row_length - x0) / scenario.speed + 20.0;
    let max_steps = (time_limit / dt).ceil() as u64;
    let rows = vertex_rows(cfg.robot.intrinsics.height);

    let mut pending: VecDeque<(u64, Measurement, Odometry)> = VecDeque::new();
    let mut odo = Odometry::default();
    let start = robot.pose(&world.physics);
    let mut reckoning = cfg
        .odometry
        .map(|n| {
            DeadReckoning::new(
                n,
                mix64(scenario.seed ^ 0x6A_0002),
                (start.position.x, start.position.y, start.yaw),
            )
        })
        .transpose()?;
    let mut rate_loop = crate::control::RateLoop::default();
    let mut acc = Accumulator::new();
    let mut warm: Option<Octagon> = None;
    let mut frames = 0u32;
    let mut row_end_run = 0u32;
    let (mut contacts, mut stops) = (0u32, 0u32);
    let mut touched: std::collections::BTreeSet<u32> = std::collections::BTreeSet::new();
    let (mut render_s, mut detect_s) = (0.0f64, 0.0f64);
    let mut gate = controller.gate();
    let mut stopped_since: Option<f32> = None;
    let mut max_x = f32::MIN;
    let mut mount_applied_m = 0.0f32;
    let mut end_reason = "timeout";
    let mut t = 0.0f32;

    for step in 0..max_steps {
        t = step as f32 * dt;
        let pose = robot.pose(&world.physics);
        (odo.x, odo.y, odo.yaw) = reckoned(reckoning.as_ref(), &pose);
        let gyro = reckoning.as_ref().map_or(pose.yaw_rate, |r| r.gyro());

        let shot = if step >= settle_steps && (step - settle_steps).is_multiple_of(steps_per_frame)
        {
            let camera = faults.mount(robot.camera(&world.physics)?);
            let mut opts = cfg.render.clone();
            opts.noise_seed = mix64(scenario.light_seed() ^ u64::from(frames));
            opts.motion = cfg.exposure_s.map(|e| {
                let v = world
                    .physics
                    .bodies
                    .get(robot.body)
                    .map_or(Vec3::ZERO, |b| b.linvel());
                Motion {
                    velocity: v,
                    yaw_rate: pose.yaw_rate,
                    exposure_s: e,
                }
            });
            let t0 = Instant::now();
            // The camera may drop or freeze frames (faults.rs); only fresh ones are evidence.
            let shot = faults.capture(|| Renderer::new(&world, lighting).render(&camera, &opts))?;
            shot.filter(|s| freshness.admit(s))
                .map(|s| (camera, s.frame, t0))
        } else {
            None
        };
        if let Some((camera, frame, t0)) = shot {
            let t1 = Instant::now();
            let view = FrameView::new(&frame.rgb, frame.width, frame.height)
                .map_err(|e| SimError::spec("frame", e.to_string()))?;
            // `Workspace::detect` in its two halves, to time them apart.
            let mut t_seg = t1;
            let det = cfg
                .detector
                .validate()
                .and_then(|()| ws.segment_and_denoise(weights, &view, &cfg.detector))
                .and_then(|stats| {
                    t_seg = Instant::now();
                    ws.fit(&cfg.detector, stats, &mut ga_rng, warm.as_ref(), None)
                })
                .map_err(|e| SimError::spec("detector", e.to_string()))?;
            let share = plant_share(ws.grey(), frame.width, frame.height);
            let t2 = Instant::now();
            render_s += (t1 - t0).as_secs_f64();
            detect_s += (t2 - t1).as_secs_f64();

            let mut level = robot.camera_in_level_frame(pose.pitch, pose.roll)?;
            // Cast through the camera's yaw on its mount as the controller has learnt it.
            level.pose.yaw += controller.mount_yaw();
            let gl = det
                .is_confident()
                .then(|| {
                    let inside = crate::control::unclipped_points(&det.octagon, frame.width);
                    crate::control::ground_line_flagged(
                        &det.line,
                        [true; 4],
                        inside.map(|i| !i),
                        &level,
                    )
                })
                .flatten();
            // The edges on the ground: both measure the corridor's width; one alone, on a frame
            // beside a gap, still places the centre.
            let sides = det
                .sides
                .map(|side| side.and_then(|l| crate::control::ground_line(&l, [true; 4], &level)));
            // A confident frame whose edges disagree (beside a gap) counts as its better edge,
            // or whole where its centre line still agrees with the estimate (a row's end).
            let skewed = gl.and_then(|g| controller.skewed_sides(&sides, &g, odo));
            // A skewed frame's centre line still tells the camera's mount.
            let centre = skewed.and(gl);
            let gl = if skewed.is_some() { None } else { gl };
            if gl.is_some()
                && let [Some(left), Some(right)] = &sides
                && let Some(half) = crate::control::half_width(left, right)
            {
                controller.observe_half_width(half);
            }
            // One side only; or a far end too wide for a corridor (a gap showing the next row)
            // where exactly one side is where the corridor's edge should be.
            let lone = skewed.unwrap_or_else(|| match (det.no_line, sides) {
                (Some(NoLine::OneEdge), s) => s,
                (Some(NoLine::Implausible), [Some(l), Some(r)]) => [
                    controller.edge_is_plausible(&l, true, odo).then_some(l),
                    controller.edge_is_plausible(&r, false, odo).then_some(r),
                ],
                _ => [None, None],
            });
            let one_edge = match lone {
                [Some(line), None] => Some((line, true)),
                [None, Some(line)] => Some((line, false)),
                _ => None,
            }
            .map(|(line, left)| Measurement::Edge { line, left, centre });
            controller.observe_plant_share(share);
            // Only where the GA ran: frames without a fit carry a zero octagon.
            let far_width = (det.generations > 0)
                .then(|| crate::control::far_width(&det.octagon, &level))
                .flatten();
            controller.observe_far_width(far_width);
            warm = det.is_confident().then_some(det.octagon);
            row_end_run = if share < cfg.row_end_share {
                row_end_run + 1
            } else {
                0
            };
            let measurement = if row_end_run >= cfg.row_end_frames {
                Measurement::RowEnd
            } else {
                gl.map(Measurement::Line)
                    .or(one_edge)
                    .unwrap_or(Measurement::NoLine)
            };
            pending.push_back((step + latency_steps, measurement, odo));

            let truth = centre_line(&world.garden, &camera, &rows);
            let line_error_px = gl.and_then(|_| {
                let errs: Vec<f32> = truth
                    .iter()
                    .zip(&det.line.cols_q6)
                    .filter(|(p, _)| p.visible)
                    .map(|(p, &c)| (c as f32 / 64.0 + 0.5 - p.col).abs())
                    .collect();
                (!errs.is_empty()).then(|| errs.iter().sum::<f32>() / errs.len() as f32)
            });
            let in_row = pose.position.x < end_zone;
            acc.frame(in_row, gl.is_some(), line_error_px);
            let record = FrameRecord {
                index: frames,
                t,
                pose,
                camera: camera.pose,
                detection: det,
                ground_line: gl,
                measurement,
                truth,
                line_error_px,
                lower_plant_share: share,
                far_width,
                render_s: (t1 - t0).as_secs_f32(),
                detect_s: (t2 - t1).as_secs_f32(),
                segment_s: (t_seg - t1).as_secs_f32(),
            };
            observer.on_frame_stages(&record, &frame, &ws);
            frames += 1;
        }

        while let Some(&(due, m, at)) = pending.front() {
            if due > step {
                break;
            }
            pending.pop_front();
            controller.observe(m, at, odo);
        }
        let (command, bend_yaw_rate) = if step < settle_steps {
            (Command::default(), 0.0)
        } else {
            let asked = controller.command(odo);
            let driven = rate_loop.drive(asked, controller.curvature(), gyro, &cfg.control, dt);
            (driven, driven.yaw_rate - asked.yaw_rate)
        };
        let estimate = controller.errors(odo);
        if controller.gate() != gate {
            gate = controller.gate();
            if gate == Gate::Stopped && pose.position.x < end_zone {
                stops += 1;
            }
            observer.on_event(&LoopEvent::Gate { t, gate });
        }
        robot.drive(&mut world.physics, command, dt);
        world.physics.step_with_events(&hooks, &events);
        let evs: Vec<CollisionEvent> = events
            .0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        for ev in evs {
            if let CollisionEvent::Started(a, b, _) = ev {
                let other = if a == robot.sensor { b } else { a };
                let m = world
                    .physics
                    .colliders
                    .get(other)
                    .and_then(|c| material_of(c.user_data));
                if let Some(material @ (Material::Leaf | Material::Bark)) = m {
                    contacts += 1;
                    touched.insert(other.into_raw_parts().0);
                    observer.on_event(&LoopEvent::Contact {
                        t,
                        material,
                        position: pose.position,
                    });
                }
            }
        }

        let after = robot.pose(&world.physics);
        match reckoning.as_mut() {
            Some(r) => {
                // From what the step really moved, not the body's velocities after it: the
                // solver's position correction moves the body too (integrating the velocities
                // lost 1.4 % of the distance and 1.8° of heading over 24 s of a straight row).
                let turned = wrap(after.yaw - pose.yaw);
                let mid = pose.yaw + 0.5 * turned;
                let moved = (after.position.x - pose.position.x) * mid.cos()
                    + (after.position.y - pose.position.y) * mid.sin();
                r.step(turned / dt, moved / dt, dt);
                odo.distance = r.distance();
            }
            None => odo.distance += after.speed.abs() * dt,
        }
        let (ct, he) = row_errors(&world.garden, &after);
        let x = after.position.x;
        if controller.mount_yaw() != 0.0 {
            mount_applied_m += (x - pose.position.x).max(0.0);
        }
        max_x = max_x.max(x);
        if gate != Gate::Waiting && x <= row_length {
            acc.sample(ct, he);
        }
        observer.on_step(&StepRecord {
            t,
            pose: after,
            command,
            bend_yaw_rate,
            turn_efficiency: rate_loop.efficiency_in_use(&cfg.control),
            cross_track: ct,
            heading_error: he,
            gate,
            curvature: controller.curvature(),
            held_curvature: controller.frozen_curvature(),
            estimate,
            odometry: {
                let (x, y, yaw) = reckoned(reckoning.as_ref(), &after);
                Odometry {
                    x,
                    y,
                    yaw,
                    distance: odo.distance,
                }
            },
        });

        if gate == Gate::RowEnd && after.speed.abs() < 0.02 {
            end_reason = "row-end";
            break;
        }
        if matches!(gate, Gate::Stopped | Gate::Waiting) {
            let since = *stopped_since.get_or_insert(t);
            if t - since > 3.0 {
                end_reason = "stopped";
                break;
            }
        } else {
            stopped_since = None;
        }
        if x > row_length + 3.0 {
            end_reason = "overran";
            break;
        }
    }
    observer.on_event(&LoopEvent::End {
        t,
        reason: end_reason,
    });

    let (mean, rms, max, hrms, rate, line_err) = acc.finish();
    let wall_s = wall.elapsed().as_secs_f32();
    let sim_s = t + dt;
    let distance = (max_x - x0).max(0.0);
    Ok(RunSummary {
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        speed_m_s: scenario.speed,
        row_length_m: row_length,
        distance_m: distance,
        completed: max_x >= end_zone,
        contacts,
        colliders_touched: touched.len() as u32,
        stops,
        end: end_reason.to_string(),
        cross_track_mean_m: mean,
        cross_track_rms_m: rms,
        cross_track_max_m: max,
        heading_rms_deg: hrms,
        detection_rate: rate,
        frames,
        line_error_px_mean: line_err,
        sim_s,
        wall_s,
        render_s: render_s as f32,
        detect_s: detect_s as f32,
        real_time_factor: sim_s / wall_s.max(1e-6),
        mount_yaw_deg: controller.mount_yaw().to_degrees(),
        mount_applied_m,
    })
}

/// The detector weights a run uses unless told otherwise: goji-core's trained built-in set.
pub fn default_weights() -> Weights {
    goji_core::weights::builtin()
}
