//! Does the chord model ([`goji_sim::chord::ChordBias`]) predict how far the detector's line sits
//! off a bending row? A measurement (session 29): drives a closed-loop run and, on every confident
//! frame, casts the detected line's points I, J, K, L onto the ground through the true camera and
//! measures each one's lateral distance from the true corridor centre (+ = left of it). Per vertex
//! it prints the mean range ahead, the mean residual, that residual per unit curvature, and the
//! model's bias per unit curvature at that range. The robot is not held on the centre line, so
//! each frame also carries its pose error's share; over a row that averages out.
//!
//! `cargo run --release -p goji-sim --example chord_check -- PRESET SEED SPEED LENGTH [FROM TO]`
//! (frames with the robot between FROM and TO metres along the row, default 4 and LENGTH − 5).

use goji_sim::camera::{Camera, Vec3};
use goji_sim::chord::{ChordBias, Side};
use goji_sim::closed_loop::{self, FrameRecord, LoopConfig, LoopObserver};
use goji_sim::garden::{Garden, RowCurve};
use goji_sim::render::Frame;
use goji_sim::robot::camera_pose;
use goji_sim::scenario::{Scenario, ScenarioOptions};

#[derive(Default)]
struct Check {
    /// The corridor centre every 2 cm along the row (world x, y).
    centre: Vec<(f32, f32)>,
    kappa: f32,
    intrinsics: Option<goji_sim::camera::Intrinsics>,
    span: (f32, f32),
    /// Per vertex: (Σ range, Σ residual, Σ residual², n).
    sums: [(f64, f64, f64, u32); 4],
}

impl Check {
    /// Signed lateral distance (m, + = left) of world point (x, y) from the centre polyline.
    fn residual(&self, x: f32, y: f32) -> Option<f32> {
        let i = self
            .centre
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let d = |p: &(f32, f32)| (p.0 - x).powi(2) + (p.1 - y).powi(2);
                d(a.1).total_cmp(&d(b.1))
            })?
            .0;
        let (a, b) = (
            *self.centre.get(i.saturating_sub(1))?,
            *self.centre.get((i + 1).min(self.centre.len() - 1))?,
        );
        let (tx, ty) = (b.0 - a.0, b.1 - a.1);
        let n = (tx * tx + ty * ty).sqrt().max(1e-6);
        let p = *self.centre.get(i)?;
        Some((tx * (y - p.1) - ty * (x - p.0)) / n)
    }
}

impl LoopObserver for Check {
    fn on_start(&mut self, garden: &Garden, cfg: &LoopConfig) {
        let n = (garden.spec.row_length / 0.02) as usize + 500;
        self.centre = (0..n)
            .map(|i| {
                let c = garden.corridor_centre(i as f32 * 0.02 - 2.0);
                (c.x, c.y)
            })
            .collect();
        self.kappa = match garden.spec.curve {
            RowCurve::Arc { radius } => 1.0 / radius,
            _ => 0.0,
        };
        self.intrinsics = Some(cfg.robot.intrinsics);
    }

    fn on_frame(&mut self, r: &FrameRecord, _frame: &Frame) {
        let x = r.pose.position.x;
        if r.ground_line.is_none() || x < self.span.0 || x > self.span.1 {
            return;
        }
        let Some(cam) = self.intrinsics.and_then(|i| Camera::new(i, r.camera).ok()) else {
            return;
        };
        let (sy, cy) = r.pose.yaw.sin_cos();
        for (k, (&row, &col)) in r
            .detection
            .line
            .rows
            .iter()
            .zip(&r.detection.line.cols_q6)
            .enumerate()
        {
            let u = col as f32 / 64.0 + 0.5;
            let v = f32::from(row) + 0.5;
            let Some(g) = cam.ground_point(u, v, 0.0) else {
                continue;
            };
            let ahead = (g.x - r.pose.position.x) * cy + (g.y - r.pose.position.y) * sy;
            if !(0.2..goji_sim::control::MAX_RANGE).contains(&ahead) {
                continue;
            }
            if let (Some(res), Some(s)) = (self.residual(g.x, g.y), self.sums.get_mut(k)) {
                *s = (
                    s.0 + f64::from(ahead),
                    s.1 + f64::from(res),
                    s.2 + f64::from(res * res),
                    s.3 + 1,
                );
            }
        }
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: &str| a.get(i).cloned().unwrap_or_else(|| default.to_string());
    let number = |i: usize, default: &str| -> f32 { arg(i, default).parse().expect("a number") };
    let length = number(4, "30");
    let sc = Scenario::preset(&arg(1, "curved"), number(2, "1") as u64)
        .and_then(|s| {
            s.with_options(&ScenarioOptions {
                speed: Some(number(3, "1.0")),
                length: Some(length),
                ..ScenarioOptions::default()
            })
        })
        .expect("scenario");
    let cfg = LoopConfig::default();
    let mut c = Check {
        span: (number(5, "4"), number(6, &format!("{}", length - 5.0))),
        ..Check::default()
    };
    closed_loop::run(&sc, &closed_loop::default_weights(), &cfg, &mut c).expect("run");
    // The camera in the robot's level frame, as `closed_loop::run` models the bias with.
    let level = Camera::new(
        cfg.robot.intrinsics,
        camera_pose(
            Vec3::ZERO,
            rapier3d::math::Rotation::IDENTITY,
            cfg.robot.camera_mount,
            cfg.robot.camera_pitch,
        ),
    )
    .expect("camera");
    let model = ChordBias::of(
        &level,
        cfg.control.half_width,
        cfg.detector.edges.is_some_and(|e| e.far_quadratic),
    );
    println!("curvature {:+.5} 1/m", c.kappa);
    for (k, s) in c.sums.iter().enumerate() {
        let n = f64::from(s.3.max(1));
        let (range, mean) = (s.0 / n, s.1 / n);
        let sd = (s.2 / n - mean * mean).max(0.0).sqrt();
        let per = if c.kappa != 0.0 {
            mean / f64::from(c.kappa)
        } else {
            f64::NAN
        };
        println!(
            "vertex {k}: n {:4} range {:5.2} m residual {:+6.3} m (sd {:.3}) per unit κ {:+7.2} model {:+7.2}",
            s.3,
            range,
            mean,
            sd,
            per,
            model.at(Side::Centre, range as f32, 1.0)
        );
    }
}
