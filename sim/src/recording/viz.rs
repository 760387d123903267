//! The Rerun half of [`crate::recording`] (feature `rerun`): the [`LoopObserver`] that feeds a
//! [`goji_viz::Recorder`], the conversions from the simulator's types to goji-viz's plain ones,
//! and the recording of still images and datasets.

use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{Detection, DetectorConfig, FrameView, Workspace};
use goji_viz::{CameraImage, GardenScene, Ground, Level, Pinhole, Pose3, Recorder, Shrub, Sink};

use super::RecordArgs;

use crate::camera::{CameraPose, Intrinsics, Vec3};
use crate::closed_loop::{FrameRecord, LoopConfig, LoopEvent, LoopObserver, StepRecord};
use crate::control::Gate;
use crate::garden::Garden;
use crate::render::Frame;
use crate::robot::RobotPose;
use crate::tools::eval::frame_seed;
use crate::tools::images::Rgb;
use crate::truth::LinePoint;

/// JPEG quality of the recorded camera frames (raw RGB would be ~260 KB a frame).
pub const JPEG_QUALITY: u8 = 90;

impl RecordArgs {
    /// The sink asked for, if any (`--rrd` and `--connect` together are refused).
    pub fn sink(&self) -> Result<Option<Sink>, String> {
        match (&self.rrd, &self.connect) {
            (Some(_), Some(_)) => Err("--rrd and --connect exclude each other".into()),
            (Some(p), None) => Ok(Some(Sink::File(p.clone()))),
            (None, Some(a)) => Ok(Some(Sink::Connect((!a.is_empty()).then(|| a.clone())))),
            (None, None) => Ok(None),
        }
    }

    /// A recorder named `app_id` on the asked-for sink, if any; the viewer opens on
    /// `timeline`.
    pub fn recorder(&self, app_id: &str, timeline: &str) -> Result<Option<Recorder>, String> {
        self.sink()?
            .map(|s| Recorder::create(app_id, &s, timeline).map_err(|e| e.to_string()))
            .transpose()
    }
}

fn arr(v: Vec3) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// Linear RGB in [0, 1] to 8-bit sRGB.
fn srgb8(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| {
        let v = v.clamp(0.0, 1.0);
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    })
}

/// The robot body's pose.
pub fn robot_pose(p: &RobotPose) -> Pose3 {
    Pose3::from_yaw_pitch_roll(arr(p.position), p.yaw, p.pitch, p.roll)
}

/// The camera's optical frame (x right, y down, z forward) in the world.
pub fn camera_pose(c: &CameraPose) -> Pose3 {
    let (forward, right, down) = c.axes();
    Pose3 {
        translation: arr(c.position),
        rotation: [arr(right), arr(down), arr(forward)],
    }
}

/// The pinhole of `i`.
pub fn pinhole(i: &Intrinsics) -> Pinhole {
    Pinhole {
        focal_px: i.focal(),
        width: i.width as u32,
        height: i.height as u32,
    }
}

/// The viewer's garden: shrubs as ellipsoids, the terrain under the rows and 1 m around them
/// (every `stride`-th vertex, at most ~200 along x), the row centre every 0.2 m, and the
/// chassis box.
pub fn garden_scene(g: &Garden, cfg: &LoopConfig) -> GardenScene {
    let shrubs = g
        .plants
        .iter()
        .map(|p| Shrub {
            centre: [p.base.x, p.base.y, p.base.z + 0.5 * p.height],
            half_size: [p.radius, p.radius, 0.5 * p.height],
            colour: srgb8(p.leaf_colour),
        })
        .collect();
    let t = &g.terrain;
    // Only the terrain under the rows and 1 m around them: the whole terrain is several times
    // the garden, and the 3D view frames everything it holds, so the robot was a speck.
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for p in &g.plants {
        lo = [
            lo[0].min(p.base.x - p.radius),
            lo[1].min(p.base.y - p.radius),
        ];
        hi = [
            hi[0].max(p.base.x + p.radius),
            hi[1].max(p.base.y + p.radius),
        ];
    }
    let last = |n: usize| n.saturating_sub(1) as f32;
    let cells = |v: f32, v0: f32, n: usize| ((v - v0) / t.cell).clamp(0.0, last(n));
    let (i0, i1, j0, j1) = if g.plants.is_empty() {
        (0, t.nx.saturating_sub(1), 0, t.ny.saturating_sub(1))
    } else {
        (
            cells(lo[0] - 1.0, t.x0, t.nx).floor() as usize,
            cells(hi[0] + 1.0, t.x0, t.nx).ceil() as usize,
            cells(lo[1] - 1.0, t.y0, t.ny).floor() as usize,
            cells(hi[1] + 1.0, t.y0, t.ny).ceil() as usize,
        )
    };
    let (span_x, span_y) = (i1 - i0 + 1, j1 - j0 + 1);
    let stride = span_x.div_ceil(200).max(1);
    let (nx, ny) = (span_x.div_ceil(stride), span_y.div_ceil(stride));
    let mut heights = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let ii = (i0 + i * stride).min(t.nx.saturating_sub(1));
            let jj = (j0 + j * stride).min(t.ny.saturating_sub(1));
            heights.push(t.heights.get(jj * t.nx + ii).copied().unwrap_or(0.0));
        }
    }
    let ground = (nx >= 2 && ny >= 2).then(|| Ground {
        origin: [t.x0 + i0 as f32 * t.cell, t.y0 + j0 as f32 * t.cell],
        cell: t.cell * stride as f32,
        nx,
        ny,
        heights,
        colour: srgb8(g.soil_colour),
    });
    let len = g.spec.row_length;
    let n = (len / 0.2).ceil().max(1.0) as usize;
    let row_centre = (0..=n)
        .map(|k| {
            let x = (k as f32 * 0.2).min(len);
            let c = g.corridor_centre(x);
            [c.x, c.y, g.terrain.height(c.x, c.y) + 0.02]
        })
        .collect();
    let r = &cfg.robot;
    let half_h = 0.5 * (r.body_height - r.clearance);
    GardenScene {
        shrubs,
        ground,
        row_centre,
        robot_box_centre: [0.0, 0.0, r.clearance + half_h],
        robot_half_size: [0.5 * r.length, 0.5 * r.width, half_h],
    }
}

/// The true centre line's visible points as image `[col, row]` (pixel-centre coordinates).
pub fn truth_points(truth: &[LinePoint]) -> Vec<[f32; 2]> {
    truth
        .iter()
        .filter(|p| p.visible)
        .map(|p| [p.col, p.row as f32 + 0.5])
        .collect()
}

/// JPEG bytes of an RGB frame.
pub fn jpeg(rgb: &[u8], width: usize, height: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .encode(
            rgb,
            width as u32,
            height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| format!("jpeg: {e}"))?;
    Ok(out)
}

fn gate_event(gate: Gate) -> (Level, &'static str) {
    match gate {
        Gate::Waiting => (Level::Info, "waiting for a first line"),
        Gate::Tracking => (Level::Info, "tracking"),
        Gate::Holding => (Level::Warn, "hold: no fresh line, holding course"),
        Gate::Slowing => (Level::Warn, "slowing: still no line"),
        Gate::Stopped => (Level::Error, "stop: no line for too long"),
        Gate::RowEnd => (Level::Info, "row end"),
    }
}

/// Records a closed-loop run. The observer callbacks cannot fail, so the first error is kept
/// (and recording stops) until [`LoopRecorder::finish`] reports it.
#[derive(Debug)]
pub struct LoopRecorder {
    rec: Recorder,
    intrinsics: Intrinsics,
    track: Vec<[f32; 3]>,
    error: Option<String>,
}

impl LoopRecorder {
    /// Records on `rec`.
    pub fn new(rec: Recorder) -> Self {
        LoopRecorder {
            rec,
            intrinsics: Intrinsics::default(),
            track: Vec::new(),
            error: None,
        }
    }

    fn keep(&mut self, r: Result<(), String>) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }

    fn frame(&mut self, record: &FrameRecord, frame: &Frame, ws: &Workspace) -> Result<(), String> {
        let rec = &self.rec;
        rec.at_frame(record.index, Some(f64::from(record.t)));
        let bytes = jpeg(&frame.rgb, frame.width, frame.height)?;
        let image = CameraImage::Jpeg(&bytes);
        let e = |e: goji_viz::VizError| e.to_string();
        rec.log_camera_image(&image).map_err(e)?;
        rec.log_stages(ws.grey(), ws.plant_mask(), ws.soil_mask())
            .map_err(e)?;
        rec.log_detection(&record.detection).map_err(e)?;
        rec.log_truth_line(&truth_points(&record.truth))
            .map_err(e)?;
        let body = robot_pose(&record.pose);
        let cam = camera_pose(&record.camera).relative_to(&body);
        rec.log_robot_camera(&cam, pinhole(&self.intrinsics), &image)
            .map_err(e)?;
        self.track.push(arr(record.pose.position));
        rec.log_driven(&self.track).map_err(e)?;
        for (name, v) in [
            ("time/render_ms", record.render_s),
            ("time/detect_ms", record.detect_s),
            ("time/segment_ms", record.segment_s),
            ("time/fit_ms", record.detect_s - record.segment_s),
        ] {
            rec.scalar(name, 1e3 * f64::from(v)).map_err(e)?;
        }
        if let Some(px) = record.line_error_px {
            rec.scalar("line_error_px", f64::from(px)).map_err(e)?;
        }
        rec.scalar("lower_plant_share", f64::from(record.lower_plant_share))
            .map_err(e)?;
        self.rec.end_frame().map_err(e)
    }

    /// Flushes and closes the recording; the first error met while recording, if any.
    pub fn finish(self) -> Result<(), String> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.rec.finish().map_err(|e| e.to_string())
    }
}

impl LoopObserver for LoopRecorder {
    fn on_start(&mut self, garden: &Garden, cfg: &LoopConfig) {
        self.intrinsics = cfg.robot.intrinsics;
        let r = self
            .rec
            .log_garden(&garden_scene(garden, cfg))
            .map_err(|e| e.to_string());
        self.keep(r);
    }

    fn on_step(&mut self, step: &StepRecord) {
        if self.error.is_some() {
            return;
        }
        let rec = &self.rec;
        rec.at_step(f64::from(step.t));
        let r = (|| {
            rec.log_robot(&robot_pose(&step.pose))?;
            rec.scalar("cross_track_m", f64::from(step.cross_track))?;
            rec.scalar(
                "heading_error_deg",
                f64::from(step.heading_error.to_degrees()),
            )?;
            // What the controller believes beside the truth: the gap between them is the
            // estimate's error, the rest is how the robot follows it.
            if let Some((offset, heading)) = step.estimate {
                rec.scalar("estimate/cross_track_m", f64::from(offset))?;
                rec.scalar(
                    "estimate/heading_error_deg",
                    f64::from(heading.to_degrees()),
                )?;
            }
            rec.scalar("speed_m_s", f64::from(step.pose.speed))?;
            rec.scalar("command/speed_m_s", f64::from(step.command.speed))?;
            rec.scalar("command/yaw_rate_rad_s", f64::from(step.command.yaw_rate))?;
            // The rate loop: how short the platform turns, and what it adds on bends for that.
            rec.scalar("command/bend_yaw_rate_rad_s", f64::from(step.bend_yaw_rate))?;
            if let Some(e) = step.turn_efficiency {
                rec.scalar("command/turn_efficiency", f64::from(e))?;
            }
            // How far dead reckoning has drifted from the truth: the frame the estimate lives in.
            let (drift, heading) = step.odometry_drift();
            rec.scalar("odometry/drift_m", f64::from(drift))?;
            rec.scalar(
                "odometry/heading_drift_deg",
                f64::from(heading.to_degrees()),
            )
        })()
        .map_err(|e| e.to_string());
        self.keep(r);
    }

    fn on_frame_stages(&mut self, record: &FrameRecord, frame: &Frame, ws: &Workspace) {
        if self.error.is_some() {
            return;
        }
        let r = self.frame(record, frame, ws);
        self.keep(r);
    }

    fn on_event(&mut self, event: &LoopEvent) {
        if self.error.is_some() {
            return;
        }
        let (t, level, text) = match event {
            LoopEvent::Contact {
                t,
                material,
                position,
            } => (
                *t,
                Level::Warn,
                format!(
                    "contact: chassis touched {material:?} at x {:.2} m, y {:.2} m",
                    position.x, position.y
                ),
            ),
            LoopEvent::Gate { t, gate } => {
                let (l, s) = gate_event(*gate);
                (*t, l, s.to_string())
            }
            LoopEvent::End { t, reason } => (*t, Level::Info, format!("run ended: {reason}")),
        };
        self.rec.at_step(f64::from(t));
        let r = self.rec.event(level, &text).map_err(|e| e.to_string());
        self.keep(r);
    }
}

/// Detects on one still image as frame `frame` of `rec` and records it: image, every stage,
/// octagon, line, `truth` (image `[col, row]` points) when known, stage times, and with `ga`
/// the GA's best fitness per generation. The GA seed is [`frame_seed`]`(seed, name)`, as in
/// `goji detect` and `goji eval`, so the recorded detection is theirs.
#[allow(clippy::too_many_arguments)]
pub fn record_still(
    rec: &mut Recorder,
    frame: u32,
    name: &str,
    rgb: &Rgb,
    truth: Option<&[[f32; 2]]>,
    (weights, cfg, seed): (&Weights, &DetectorConfig, u64),
    ws: &mut Workspace,
    ga: bool,
) -> Result<Detection, String> {
    let e = |e: goji_viz::VizError| e.to_string();
    let view = FrameView::new(&rgb.data, rgb.width, rgb.height).map_err(|e| e.to_string())?;
    let mut rng = SplitMix64::new(frame_seed(seed, name));
    let mut best: Vec<(u16, f32)> = Vec::new();
    let mut on_gen = |g: u16, f: goji_core::octagon::Fitness| best.push((g, f.as_f32()));
    cfg.validate().map_err(|e| e.to_string())?;
    let t0 = std::time::Instant::now();
    let stats = ws
        .segment_and_denoise(weights, &view, cfg)
        .map_err(|e| e.to_string())?;
    let t1 = std::time::Instant::now();
    let observer: Option<&mut dyn FnMut(u16, goji_core::octagon::Fitness)> =
        if ga { Some(&mut on_gen) } else { None };
    let det = ws
        .fit(cfg, stats, &mut rng, None, observer)
        .map_err(|e| e.to_string())?;
    let t2 = std::time::Instant::now();
    rec.at_frame(frame, None);
    rec.event(Level::Info, &format!("frame {frame}: {name}"))
        .map_err(e)?;
    rec.log_camera_image(&CameraImage::Rgb {
        rgb: &rgb.data,
        width: rgb.width as u32,
        height: rgb.height as u32,
    })
    .map_err(e)?;
    rec.log_stages(ws.grey(), ws.plant_mask(), ws.soil_mask())
        .map_err(e)?;
    rec.log_detection(&det).map_err(e)?;
    if let Some(t) = truth {
        rec.log_truth_line(t).map_err(e)?;
    }
    rec.scalar("time/segment_ms", 1e3 * (t1 - t0).as_secs_f64())
        .map_err(e)?;
    rec.scalar("time/fit_ms", 1e3 * (t2 - t1).as_secs_f64())
        .map_err(e)?;
    rec.scalar("time/detect_ms", 1e3 * (t2 - t0).as_secs_f64())
        .map_err(e)?;
    if ga {
        rec.log_ga_run(&best).map_err(e)?;
    }
    rec.end_frame().map_err(e)?;
    Ok(det)
}

/// Records every frame of a labelled dataset as [`record_still`] does, with its true line and
/// the angle and offset errors against it (`metrics/angle_err_deg`, `metrics/offset_err_px`).
pub fn record_dataset(
    rec: &mut Recorder,
    frames: &[crate::tools::images::Labelled],
    (weights, cfg, seed): (&Weights, &DetectorConfig, u64),
    ga: bool,
) -> Result<(), String> {
    let mut ws = Box::new(Workspace::new());
    for (i, l) in frames.iter().enumerate() {
        let truth: Option<Vec<[f32; 2]>> = l.line.as_ref().map(|t| {
            t.points
                .iter()
                .map(|&(r, c)| [c as f32, r as f32 + 0.5])
                .collect()
        });
        let det = record_still(
            rec,
            i as u32,
            &l.files.name,
            &l.rgb,
            truth.as_deref(),
            (weights, cfg, seed),
            &mut ws,
            ga,
        )?;
        if let Some((angle, offset)) = l
            .line
            .as_ref()
            .and_then(|t| crate::tools::eval::line_errors(&det, t, l.rgb.height))
        {
            rec.scalar("angle_err_deg", angle)
                .map_err(|e| e.to_string())?;
            rec.scalar("offset_err_px", offset)
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
