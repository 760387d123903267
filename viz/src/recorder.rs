//! The one [`Recorder`]: a Rerun recording stream with this project's entity paths, timelines and
//! flush policy. Every Rerun call of the project goes through here, so the SDK stays in this crate.

use std::path::PathBuf;
use std::time::Duration;

use goji_core::line::NavLine;
use goji_core::octagon::{ONE_PX, Octagon};
use goji_core::{Detection, Mask};

use crate::rerun;
use rerun::RecordingStream;
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial2DView, Spatial3DView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use crate::scene::{CameraImage, GardenScene, Pinhole, Pose3};

/// Timeline of camera frames (sequence, from 0).
pub const FRAME: &str = "frame";
/// Timeline of simulated time (duration).
pub const SIM_TIME: &str = "sim_time";
/// Timeline of one GA run's generations (sequence).
pub const GA_GENERATION: &str = "ga_generation";
/// Frames between two blocking flushes: a recording killed mid-run loses at most this many.
pub const DEFAULT_FLUSH_EVERY: u32 = 10;
/// Entity of the text-log events.
pub const EVENTS: &str = "events";

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file (created or truncated).
    File(PathBuf),
    /// A running viewer's gRPC proxy: `rerun+http://HOST:PORT/proxy`, or `HOST:PORT`;
    /// `None` is Rerun's default ([`rerun::DEFAULT_CONNECT_URL`]).
    Connect(Option<String>),
}

impl Sink {
    /// The full gRPC URL of a `Connect` sink (a bare `HOST:PORT` gets scheme and `/proxy`).
    pub fn url(addr: Option<&str>) -> String {
        match addr.map(str::trim) {
            None | Some("") => rerun::DEFAULT_CONNECT_URL.to_string(),
            Some(a) if a.starts_with("rerun") => a.to_string(),
            Some(a) => format!("rerun+http://{a}/proxy"),
        }
    }
}

/// What went wrong while recording.
#[derive(Debug)]
pub enum VizError {
    /// Creating the stream or its sink failed.
    Open(String),
    /// Logging an entity failed.
    Log {
        /// Entity path.
        entity: String,
        /// Rerun's message.
        message: String,
    },
    /// A flush did not complete.
    Flush(String),
    /// Input the recorder cannot draw (mismatched sizes).
    Input(String),
    /// Reading an `.rrd` back failed.
    Read(String),
}

impl std::fmt::Display for VizError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VizError::Open(m) => write!(f, "cannot open the recording: {m}"),
            VizError::Log { entity, message } => write!(f, "cannot log {entity}: {message}"),
            VizError::Flush(m) => write!(f, "cannot flush the recording: {m}"),
            VizError::Input(m) => write!(f, "cannot record: {m}"),
            VizError::Read(m) => write!(f, "cannot read the recording: {m}"),
        }
    }
}

impl std::error::Error for VizError {}

/// Severity of an event line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Normal course (row end, run end).
    Info,
    /// Something a developer should look at (low confidence, hold, contact).
    Warn,
    /// The run failed at something (stop).
    Error,
}

/// Colours, fixed so every recording reads the same.
const OCTAGON: [u8; 3] = [255, 140, 0];
const LINE: [u8; 3] = [255, 40, 40];
const TRUTH: [u8; 3] = [40, 220, 255];
const EDGE: [u8; 3] = [255, 255, 0];
const DRIVEN: [u8; 3] = [255, 60, 200];
const ROW_CENTRE: [u8; 3] = [40, 220, 255];

/// Segmentation classes of `camera/soil`: what noise removal did to the Otsu output.
pub const SOIL_CLASSES: [(u16, &str, [u8; 4]); 4] = [
    (0, "plant", [0, 0, 0, 0]),
    (1, "soil", [90, 160, 255, 120]),
    (2, "plant speck made soil", [255, 0, 255, 255]),
    (3, "soil speck removed", [255, 255, 255, 255]),
];

fn srgb(c: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(c[0], c[1], c[2])
}

/// A Rerun recording of goji-nav runs.
pub struct Recorder {
    rec: RecordingStream,
    flush_every: u32,
    frames_since_flush: u32,
    connected: bool,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("flush_every", &self.flush_every)
            .field("connected", &self.connected)
            .finish()
    }
}

/// The viewer layout: camera view with overlays, the net and Otsu stages, the 3D world, one
/// small plot per quantity (a shared axis hid centimetres of cross-track under a 0–255
/// confidence) and the events, all at once; side panels collapsed; the time panel opens on
/// `timeline`, following the latest data (a finished file opens on its last frame).
pub fn blueprint(timeline: &str) -> Blueprint {
    let camera = Spatial2DView::new("camera")
        .with_origin("/camera")
        .with_contents([
            "$origin/**",
            "- /camera/net",
            "- /camera/otsu",
            "- /camera/edges",
        ]);
    let net = Spatial2DView::new("net (grey)").with_origin("/camera/net");
    let otsu = Spatial2DView::new("otsu + edges")
        .with_origin("/camera")
        .with_contents(["/camera/otsu", "/camera/edges", "/camera/line"]);
    let world = Spatial3DView::new("world").with_origin("/world");
    let plot = |name: &str, contents: &[&str]| {
        ContainerLike::from(
            TimeSeriesView::new(name)
                .with_origin("/metrics")
                .with_contents(contents.iter().copied()),
        )
    };
    let metrics: ContainerLike = Grid::new([
        plot(
            "cross-track (m)",
            &["/metrics/cross_track_m", "/metrics/estimate/cross_track_m"],
        ),
        plot(
            "heading error (°)",
            &[
                "/metrics/heading_error_deg",
                "/metrics/estimate/heading_error_deg",
            ],
        ),
        plot(
            "line error (px)",
            &["/metrics/line_error_px", "/metrics/offset_err_px"],
        ),
        plot("fitness (IoU)", &["/metrics/fitness"]),
        plot("confidence", &["/metrics/confidence"]),
        plot("stage times (ms)", &["/metrics/time/**"]),
        plot(
            "yaw rate (rad/s)",
            &[
                "/metrics/command/yaw_rate_rad_s",
                "/metrics/command/bend_yaw_rate_rad_s",
            ],
        ),
        plot("turn efficiency", &["/metrics/command/turn_efficiency"]),
        plot("odometry drift", &["/metrics/odometry/**"]),
    ])
    .with_grid_columns(4)
    .into();
    let events = TextLogView::new("events").with_origin("/events");
    let left: ContainerLike = Vertical::new([
        ContainerLike::from(camera),
        Horizontal::new([ContainerLike::from(net), ContainerLike::from(otsu)]).into(),
    ])
    .with_row_shares([0.6, 0.4])
    .into();
    let right: ContainerLike = Vertical::new([ContainerLike::from(world), metrics, events.into()])
        .with_row_shares([0.45, 0.4, 0.15])
        .into();
    Blueprint::new(Horizontal::new([left, right]))
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline(timeline)
                .with_play_state(PlayState::Following),
        )
}

impl Recorder {
    /// Opens a recording named `app_id` on `sink`, with [`blueprint`]`(timeline)` (the
    /// timeline the viewer starts on: [`SIM_TIME`] for runs, [`FRAME`] for stills). Timelines
    /// `log_time` and `log_tick` are off: recordings of the same run are then the same apart
    /// from ids.
    pub fn create(app_id: &str, sink: &Sink, timeline: &str) -> Result<Recorder, VizError> {
        let id = rerun::ApplicationId::try_new(app_id)
            .map_err(|e| VizError::Open(format!("application id {app_id:?}: {e}")))?;
        let builder = rerun::RecordingStreamBuilder::new(id);
        let open = |e: rerun::RecordingStreamError| VizError::Open(e.to_string());
        let (rec, connected) = match sink {
            Sink::File(path) => (
                builder
                    .save(path)
                    .map_err(|e| VizError::Open(format!("{}: {e}", path.display())))?,
                false,
            ),
            Sink::Connect(addr) => (
                builder
                    .connect_grpc_opts(Sink::url(addr.as_deref()))
                    .map_err(open)?,
                true,
            ),
        };
        rec.set_log_tick_enabled(false);
        rec.set_log_time_enabled(false);
        blueprint(timeline)
            .send(
                &rec,
                BlueprintActivation {
                    make_active: true,
                    make_default: true,
                },
            )
            .map_err(open)?;
        let r = Recorder {
            rec,
            flush_every: DEFAULT_FLUSH_EVERY,
            frames_since_flush: 0,
            connected,
        };
        r.log_static_context()?;
        Ok(r)
    }

    /// Flush every `n` frames instead of [`DEFAULT_FLUSH_EVERY`] (0 = only at the end).
    pub fn with_flush_every(mut self, n: u32) -> Self {
        self.flush_every = n;
        self
    }

    /// The underlying stream, for anything this API does not cover.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    fn log<A: rerun::AsComponents + ?Sized>(&self, entity: &str, a: &A) -> Result<(), VizError> {
        self.rec.log(entity, a).map_err(|e| VizError::Log {
            entity: entity.to_string(),
            message: e.to_string(),
        })
    }

    fn log_static<A: rerun::AsComponents + ?Sized>(
        &self,
        entity: &str,
        a: &A,
    ) -> Result<(), VizError> {
        self.rec.log_static(entity, a).map_err(|e| VizError::Log {
            entity: entity.to_string(),
            message: e.to_string(),
        })
    }

    fn log_static_context(&self) -> Result<(), VizError> {
        self.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        self.log_static(
            "camera",
            &rerun::AnnotationContext::new(SOIL_CLASSES.map(|(id, label, c)| {
                (
                    id,
                    label,
                    rerun::Rgba32::from_unmultiplied_rgba(c[0], c[1], c[2], c[3]),
                )
            })),
        )?;
        let series = |entity: &str, name: &str, colour: [u8; 3]| {
            self.log_static(
                entity,
                &rerun::SeriesLines::new()
                    .with_names([name])
                    .with_colors([srgb(colour)]),
            )
        };
        series("metrics/cross_track_m", "cross-track (m)", [255, 80, 80])?;
        series(
            "metrics/heading_error_deg",
            "heading error (°)",
            [80, 160, 255],
        )?;
        series(
            "metrics/estimate/cross_track_m",
            "estimated cross-track (m)",
            [255, 170, 170],
        )?;
        series(
            "metrics/estimate/heading_error_deg",
            "estimated heading error (°)",
            [170, 210, 255],
        )?;
        series(
            "metrics/command/yaw_rate_rad_s",
            "yaw rate given (rad/s)",
            [200, 120, 255],
        )?;
        series(
            "metrics/command/bend_yaw_rate_rad_s",
            "of it for the turn deficit (rad/s)",
            [255, 120, 200],
        )?;
        series(
            "metrics/command/turn_efficiency",
            "turn efficiency (gyro / given)",
            [120, 220, 220],
        )?;
        series(
            "metrics/odometry/drift_m",
            "odometry − truth, position (m)",
            [255, 160, 60],
        )?;
        series(
            "metrics/odometry/heading_drift_deg",
            "odometry − truth, heading (°)",
            [160, 255, 60],
        )?;
        series("metrics/fitness", "fitness (IoU)", [255, 200, 0])?;
        series("metrics/confidence", "confidence", [120, 255, 120])?;
        Ok(())
    }

    /// Data from now on belongs to physics step time `sim_time_s` only (not to a frame).
    pub fn at_step(&self, sim_time_s: f64) {
        self.rec.disable_timeline(FRAME);
        self.rec.set_duration_secs(SIM_TIME, sim_time_s);
    }

    /// Data from now on belongs to camera frame `frame`, at `sim_time_s` when there is one.
    pub fn at_frame(&self, frame: u32, sim_time_s: Option<f64>) {
        self.rec.set_time_sequence(FRAME, i64::from(frame));
        match sim_time_s {
            Some(t) => self.rec.set_duration_secs(SIM_TIME, t),
            None => self.rec.disable_timeline(SIM_TIME),
        }
    }

    /// `camera/image`.
    pub fn log_camera_image(&self, image: &CameraImage<'_>) -> Result<(), VizError> {
        self.log("camera/image", &*encode(image)?)
    }

    /// `camera/net` (grey), `camera/otsu` (plant mask), `camera/soil` (segmentation, see
    /// [`SOIL_CLASSES`]), `camera/edges` (soil-mask edge pixels as points).
    pub fn log_stages(&self, grey: &[u8], plant: &Mask, soil: &Mask) -> Result<(), VizError> {
        let (w, h) = (plant.width(), plant.height());
        if soil.geometry() != plant.geometry() || grey.len() != w * h {
            return Err(VizError::Input(format!(
                "stage sizes differ: grey {} px, plant {}x{}, soil {}x{}",
                grey.len(),
                w,
                h,
                soil.width(),
                soil.height()
            )));
        }
        let res = [w as u32, h as u32];
        self.log("camera/net", &rerun::Image::from_l8(grey.to_vec(), res))?;
        let mut otsu = Vec::with_capacity(w * h);
        let mut classes = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (p, s) = (plant.get(x, y), soil.get(x, y));
                otsu.push(if p { 255u8 } else { 0 });
                classes.push(match (p, s) {
                    (true, false) => 0u8,
                    (false, true) => 1,
                    (true, true) => 2,
                    (false, false) => 3,
                });
            }
        }
        self.log("camera/otsu", &rerun::Image::from_l8(otsu, res))?;
        self.log(
            "camera/soil",
            &rerun::SegmentationImage::new(
                classes,
                rerun::ImageFormat::segmentation(res, rerun::ChannelDatatype::U8),
            )
            .with_opacity(0.35)
            .with_draw_order(1.0),
        )?;
        let mut edges = Mask::new(soil.geometry());
        goji_core::denoise::edges(soil, &mut edges)
            .map_err(|e| VizError::Input(format!("edges: {e}")))?;
        let mut pts = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if edges.get(x, y) {
                    pts.push([x as f32 + 0.5, y as f32 + 0.5]);
                }
            }
        }
        self.log(
            "camera/edges",
            &rerun::Points2D::new(pts)
                .with_radii([0.5])
                .with_colors([srgb(EDGE)])
                .with_draw_order(2.0),
        )
    }

    /// `camera/octagon` and `camera/line` of a detection, plus
    /// the scalars `metrics/fitness` and `metrics/confidence`, and a warning event when the
    /// frame gave no confident line.
    pub fn log_detection(&self, det: &Detection) -> Result<(), VizError> {
        let oct = octagon_strip(&det.octagon, &det.line);
        self.log(
            "camera/octagon",
            &rerun::LineStrips2D::new([oct])
                .with_colors([srgb(OCTAGON)])
                .with_radii([0.6])
                .with_draw_order(3.0),
        )?;
        let pts: Vec<[f32; 2]> = det
            .line
            .rows
            .iter()
            .zip(&det.line.cols_q6)
            .map(|(&r, &c)| [c as f32 / ONE_PX as f32 + 0.5, f32::from(r) + 0.5])
            .collect();
        let label = if det.is_confident() {
            format!("{:+.1}°", det.line.angle_deg())
        } else {
            "no line".to_string()
        };
        self.log(
            "camera/line",
            &rerun::LineStrips2D::new([pts])
                .with_colors([srgb(LINE)])
                .with_radii([if det.is_confident() { 1.2 } else { 0.4 }])
                .with_labels([label])
                .with_draw_order(4.0),
        )?;
        self.scalar("fitness", f64::from(det.fitness.as_f32()))?;
        self.scalar("confidence", f64::from(det.confidence))?;
        if let Some(why) = det.no_line {
            self.event(
                Level::Warn,
                &format!(
                    "low confidence: {why} (fitness {:.3}, confidence {})",
                    det.fitness.as_f32(),
                    det.confidence
                ),
            )?;
        }
        Ok(())
    }

    /// `camera/truth`: the true centre line as image points `[col, row]` (pixel-centre
    /// coordinates, as the simulator's truth uses).
    pub fn log_truth_line(&self, points: &[[f32; 2]]) -> Result<(), VizError> {
        self.log(
            "camera/truth",
            &rerun::LineStrips2D::new([points.to_vec()])
                .with_colors([srgb(TRUTH)])
                .with_radii([0.8])
                .with_draw_order(3.5),
        )
    }

    /// The static world: `world/garden/shrubs`, `world/garden/ground`, `world/path/truth`.
    pub fn log_garden(&self, scene: &GardenScene) -> Result<(), VizError> {
        if !scene.shrubs.is_empty() {
            self.log_static(
                "world/garden/shrubs",
                &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                    scene.shrubs.iter().map(|s| s.centre),
                    scene.shrubs.iter().map(|s| s.half_size),
                )
                .with_colors(scene.shrubs.iter().map(|s| srgb(s.colour)))
                .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        if let Some(g) = &scene.ground {
            if g.nx < 2 || g.ny < 2 || g.heights.len() != g.nx * g.ny {
                return Err(VizError::Input(format!(
                    "ground grid {}x{} with {} heights",
                    g.nx,
                    g.ny,
                    g.heights.len()
                )));
            }
            let mut pos = Vec::with_capacity(g.heights.len());
            for j in 0..g.ny {
                for i in 0..g.nx {
                    pos.push([
                        g.origin[0] + i as f32 * g.cell,
                        g.origin[1] + j as f32 * g.cell,
                        g.heights[j * g.nx + i],
                    ]);
                }
            }
            let mut tris = Vec::with_capacity(2 * (g.nx - 1) * (g.ny - 1));
            for j in 0..g.ny - 1 {
                for i in 0..g.nx - 1 {
                    let a = (j * g.nx + i) as u32;
                    let (b, c, d) = (a + 1, a + g.nx as u32, a + g.nx as u32 + 1);
                    tris.push([a, b, d]);
                    tris.push([a, d, c]);
                }
            }
            self.log_static(
                "world/garden/ground",
                &rerun::Mesh3D::new(pos)
                    .with_triangle_indices(tris)
                    .with_albedo_factor(rerun::Rgba32::from_rgb(
                        g.colour[0],
                        g.colour[1],
                        g.colour[2],
                    )),
            )?;
        }
        if scene.row_centre.len() >= 2 {
            self.log_static(
                "world/path/truth",
                &rerun::LineStrips3D::new([scene.row_centre.clone()])
                    .with_colors([srgb(ROW_CENTRE)])
                    .with_radii([0.01]),
            )?;
        }
        let h = scene.robot_half_size;
        if h.iter().all(|&v| v > 0.0) {
            self.log_static(
                "world/robot/body",
                &rerun::Boxes3D::from_centers_and_half_sizes([scene.robot_box_centre], [h])
                    .with_colors([srgb([230, 230, 230])]),
            )?;
        }
        Ok(())
    }

    /// `world/robot`: the body's pose in the world.
    pub fn log_robot(&self, pose: &Pose3) -> Result<(), VizError> {
        self.log("world/robot", &transform(pose))
    }

    /// `world/robot/camera`: pose relative to the robot (optical frame right-down-forward),
    /// pinhole, and the image drawn on its image plane.
    pub fn log_robot_camera(
        &self,
        relative: &Pose3,
        pinhole: Pinhole,
        image: &CameraImage<'_>,
    ) -> Result<(), VizError> {
        self.log("world/robot/camera", &transform(relative))?;
        self.log(
            "world/robot/camera",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [pinhole.focal_px, pinhole.focal_px],
                [pinhole.width as f32, pinhole.height as f32],
            )
            .with_camera_xyz(rerun::components::ViewCoordinates::RDF)
            .with_image_plane_distance(0.5),
        )?;
        self.log("world/robot/camera", &*encode(image)?)
    }

    /// `world/path/driven`: the track so far.
    pub fn log_driven(&self, track: &[[f32; 3]]) -> Result<(), VizError> {
        self.log(
            "world/path/driven",
            &rerun::LineStrips3D::new([track.to_vec()])
                .with_colors([srgb(DRIVEN)])
                .with_radii([0.012]),
        )
    }

    /// `metrics/NAME` = `value` at the current time.
    pub fn scalar(&self, name: &str, value: f64) -> Result<(), VizError> {
        self.log(&format!("metrics/{name}"), &rerun::Scalars::single(value))
    }

    /// A line on `events`.
    pub fn event(&self, level: Level, text: &str) -> Result<(), VizError> {
        let l = match level {
            Level::Info => rerun::TextLogLevel::INFO,
            Level::Warn => rerun::TextLogLevel::WARN,
            Level::Error => rerun::TextLogLevel::ERROR,
        };
        self.log(EVENTS, &rerun::TextLog::new(text).with_level(l))
    }

    /// `ga/best_fitness` per generation of one GA run, on the `ga_generation` timeline (the
    /// other timelines keep the frame's values, so the run sits at its frame).
    pub fn log_ga_run(&self, best: &[(u16, f32)]) -> Result<(), VizError> {
        for &(g, f) in best {
            self.rec.set_time_sequence(GA_GENERATION, i64::from(g));
            self.log("ga/best_fitness", &rerun::Scalars::single(f64::from(f)))?;
        }
        self.rec.disable_timeline(GA_GENERATION);
        Ok(())
    }

    /// Marks the end of a camera frame; every `flush_every` frames the data so far is written
    /// out (blocking), so a killed process leaves a file readable up to there.
    pub fn end_frame(&mut self) -> Result<(), VizError> {
        self.frames_since_flush += 1;
        if self.flush_every > 0 && self.frames_since_flush >= self.flush_every {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes everything logged so far (to the file, or to the viewer within 10 s).
    pub fn flush(&mut self) -> Result<(), VizError> {
        self.frames_since_flush = 0;
        let r = if self.connected {
            self.rec.flush_with_timeout(Duration::from_secs(10))
        } else {
            self.rec.flush_blocking()
        };
        r.map_err(|e| VizError::Flush(e.to_string()))
    }

    /// Flushes and closes the sink (a file gets its footer).
    pub fn finish(mut self) -> Result<(), VizError> {
        self.flush()?;
        self.rec.disconnect();
        Ok(())
    }
}

fn transform(p: &Pose3) -> rerun::Transform3D {
    rerun::Transform3D::from_translation_mat3x3(p.translation, p.rotation)
}

fn encode(image: &CameraImage<'_>) -> Result<Box<dyn rerun::AsComponents>, VizError> {
    match *image {
        CameraImage::Rgb { rgb, width, height } => {
            if rgb.len() != 3 * width as usize * height as usize {
                return Err(VizError::Input(format!(
                    "{} RGB bytes for {width}x{height}",
                    rgb.len()
                )));
            }
            Ok(Box::new(rerun::Image::from_rgb24(
                rgb.to_vec(),
                [width, height],
            )))
        }
        CameraImage::Jpeg(bytes) => Ok(Box::new(
            rerun::EncodedImage::new(bytes.to_vec()).with_media_type(rerun::MediaType::jpeg()),
        )),
    }
}

/// The octagon A B C D E F G H as a closed polyline in image coordinates.
fn octagon_strip(oct: &Octagon, line: &NavLine) -> Vec<[f32; 2]> {
    let [r0, r1, r2, r3] = line.rows.map(|r| f32::from(r) + 0.5);
    let x = oct.x.map(|v| v as f32 / ONE_PX as f32 + 0.5);
    vec![
        [x[0], r0],
        [x[1], r0],
        [x[2], r1],
        [x[3], r2],
        [x[4], r3],
        [x[5], r3],
        [x[6], r2],
        [x[7], r1],
        [x[0], r0],
    ]
}
