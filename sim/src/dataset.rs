//! Dataset export in the DESIGN.md layout, plus a contact sheet for people.
//!
//! Per frame `NNNN`: `NNNN.png` (RGB), `NNNN.mask.png` (grey, plant = 255), `NNNN.line.json`
//! (`{"rows":[…],"cols":[…],"visible":[…],"free_cols":[…],"free_visible":[…]}`: the true corridor
//! centre, the planting midline, and the centre of the free corridor between the crowns, a second
//! truth, see [`crate::truth::free_centre_line`]) and
//! `NNNN.pose.json` (camera pose, its offset and heading relative to the row, lighting, garden
//! seed). Every frame is a pure function of (seed, frame number, options): the frames can be
//! rendered in any order or on any number of threads and the files are the same bytes.

use crate::camera::{Camera, CameraPose, Intrinsics, Vec3};
use crate::error::SimError;
use crate::garden::{Garden, GardenSpec, Growth, RowCurve, Season};
use crate::lighting::{Category, Lighting};
use crate::noise::{Rng, mix64};
use crate::render::{Frame, Motion, RenderOptions, Renderer, encode_png, write_file};
use crate::truth::{PoseRecord, centre_line, free_centre_line, vertex_rows};
use crate::world::World;
use serde::Serialize;
use std::path::Path;

/// Which lighting categories a dataset draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CategoryChoice {
    /// Every frame in this category.
    One(Category),
    /// Cycle 1, 2, 3, 4 over the frames.
    Mixed,
}

/// What to export.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetSpec {
    /// Number of frames (ignored with `paper_split`, which writes 120).
    pub n: usize,
    /// Master seed.
    pub seed: u64,
    /// Lighting categories.
    pub category: CategoryChoice,
    /// Season.
    pub season: Season,
    /// The paper's split: 120 frames, 30 per category, 1–100 train (25 per category), 101–120 test.
    pub paper_split: bool,
    /// Frames rendered in parallel (output identical for any value).
    pub threads: usize,
    /// JPEG round trip quality for the RGB frames (None = lossless render).
    pub jpeg_quality: Option<u8>,
    /// Image size and field of view.
    pub intrinsics: Intrinsics,
}

impl Default for DatasetSpec {
    fn default() -> Self {
        DatasetSpec {
            n: 16,
            seed: 1,
            category: CategoryChoice::Mixed,
            season: Season::Summer,
            paper_split: false,
            threads: 1,
            jpeg_quality: None,
            intrinsics: Intrinsics::default(),
        }
    }
}

/// Everything that makes one frame.
#[derive(Debug, Clone)]
pub struct FrameConfig {
    /// 1-based frame number.
    pub number: usize,
    /// Garden spec.
    pub garden: GardenSpec,
    /// Garden seed.
    pub garden_seed: u64,
    /// Lighting category.
    pub category: Category,
    /// Seed of the lighting draw and sensor noise.
    pub light_seed: u64,
    /// Along-row camera position (m).
    pub along: f32,
    /// Lateral offset from the corridor centre (m, + = left).
    pub lateral: f32,
    /// Yaw relative to the row (rad).
    pub yaw: f32,
    /// Pitch down (rad).
    pub pitch: f32,
    /// Roll (rad).
    pub roll: f32,
    /// Camera height above ground (m).
    pub height: f32,
    /// Forward speed for motion blur (m/s).
    pub speed: f32,
}

impl FrameConfig {
    /// Draws frame `number` of a dataset with master `seed`.
    pub fn draw(seed: u64, number: usize, category: Category, season: Season) -> FrameConfig {
        let mut rng = Rng::new(mix64(seed) ^ mix64(number as u64 * 0x1000_0001));
        let curve = match rng.below(4) {
            0 | 1 => RowCurve::Straight,
            2 => RowCurve::Arc {
                radius: rng.range(40.0, 150.0) * if rng.chance(0.5) { 1.0 } else { -1.0 },
            },
            _ => RowCurve::SCurve {
                amplitude: rng.range(0.3, 1.5),
                wavelength: rng.range(30.0, 60.0),
            },
        };
        let growth = match rng.below(4) {
            0 => Growth::Green,
            1 => Growth::LightGreen,
            2 => Growth::YellowGreen,
            _ => Growth::Mixed,
        };
        let rmin = rng.range(0.75, 0.9);
        let garden = GardenSpec {
            row_spacing: rng.range(2.7, 3.2),
            plant_spacing: rng.range(0.8, 1.1),
            row_length: 30.0,
            canopy_height: (rng.range(1.2, 1.4), rng.range(1.45, 1.7)),
            canopy_radius: (rmin, rmin + rng.range(0.1, 0.2)),
            curve,
            gap_probability: rng.range(0.0, 0.08),
            weed_density: rng.range(0.5, 4.0),
            ground_roughness: rng.range(0.01, 0.05),
            bare_patch_probability: rng.range(0.1, 0.5),
            growth,
            season,
            ..GardenSpec::default()
        };
        FrameConfig {
            number,
            garden_seed: rng.next_u64(),
            light_seed: rng.next_u64(),
            garden,
            category,
            along: rng.range(3.0, 9.0),
            lateral: rng.range(-0.2, 0.2),
            yaw: rng.range(-5.0, 5.0).to_radians(),
            pitch: rng.range(30.0, 34.0).to_radians(),
            roll: rng.range(-1.5, 1.5).to_radians(),
            height: rng.range(0.45, 0.7),
            speed: rng.range(0.0, 1.0),
        }
    }

    /// Builds the world and camera of this frame.
    pub fn build(&self, intrinsics: Intrinsics) -> Result<(World, Camera), SimError> {
        let garden = Garden::generate(&self.garden, self.garden_seed)?;
        let c = garden.corridor_centre(self.along);
        let heading = garden.heading(self.along);
        let left = Vec3::new(-heading.sin(), heading.cos(), 0.0);
        let mut pos = c + left * self.lateral;
        pos.z = garden.terrain.height(pos.x, pos.y) + self.height;
        let camera = Camera::new(
            intrinsics,
            CameraPose {
                position: pos,
                yaw: heading + self.yaw,
                pitch: self.pitch,
                roll: self.roll,
            },
        )?;
        Ok((World::new(garden), camera))
    }
}

/// One exported frame: the image, its truth and the records written beside it.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The config it came from.
    pub config: FrameConfig,
    /// The rendered frame.
    pub frame: Frame,
    /// `line.json` contents.
    pub line_json: String,
    /// `pose.json` contents.
    pub pose_json: String,
}

#[derive(Serialize)]
struct LineJson {
    rows: Vec<usize>,
    cols: Vec<f32>,
    visible: Vec<bool>,
    free_cols: Vec<f32>,
    free_visible: Vec<bool>,
}

#[derive(Serialize)]
struct PoseJson {
    camera: PoseRecord,
    category: u8,
    season: &'static str,
    garden_seed: u64,
    speed_m_s: f32,
}

fn json<T: Serialize>(v: &T) -> Result<String, SimError> {
    serde_json::to_string(v).map_err(|e| SimError::Json(e.to_string()))
}

/// Renders one frame of a dataset (no files written).
pub fn render_frame(config: &FrameConfig, spec: &DatasetSpec) -> Result<Exported, SimError> {
    let (world, camera) = config.build(spec.intrinsics)?;
    let mut rng = Rng::new(config.light_seed);
    let lighting = Lighting::sample(config.category, camera.pose.yaw, &mut rng);
    let (f, _, _) = camera.pose.axes();
    let opts = RenderOptions {
        noise_seed: config.light_seed,
        jpeg_quality: spec.jpeg_quality,
        motion: Some(Motion {
            velocity: Vec3::new(f.x, f.y, 0.0).normalize() * config.speed,
            yaw_rate: 0.0,
            exposure_s: 1.0 / 120.0,
        }),
        ..RenderOptions::default()
    };
    let frame = Renderer::new(&world, lighting).render(&camera, &opts)?;
    let rows = vertex_rows(spec.intrinsics.height);
    let pts = centre_line(&world.garden, &camera, &rows);
    let free = free_centre_line(&world.garden, &camera, &rows);
    let cols = |pts: &[crate::truth::LinePoint]| -> Vec<f32> {
        pts.iter()
            .map(|p| (p.col * 100.0).round() / 100.0)
            .collect()
    };
    let line = LineJson {
        rows: rows.to_vec(),
        cols: cols(&pts),
        visible: pts.iter().map(|p| p.visible).collect(),
        free_cols: cols(&free),
        free_visible: free.iter().map(|p| p.visible).collect(),
    };
    let pose = PoseJson {
        camera: PoseRecord::new(&world.garden, &camera),
        category: config.category.number(),
        season: match config.garden.season {
            Season::Summer => "summer",
            Season::Winter => "winter",
        },
        garden_seed: config.garden_seed,
        speed_m_s: config.speed,
    };
    Ok(Exported {
        config: config.clone(),
        frame,
        line_json: json(&line)?,
        pose_json: json(&pose)?,
    })
}

/// Frame configs of a dataset, in file order.
pub fn plan(spec: &DatasetSpec) -> Result<Vec<FrameConfig>, SimError> {
    spec.intrinsics.validate()?;
    if spec.threads == 0 || spec.threads > 256 {
        return Err(SimError::spec(
            "threads",
            format!("must be in [1, 256], got {}", spec.threads),
        ));
    }
    let n = if spec.paper_split { 120 } else { spec.n };
    if n == 0 || n > 9999 {
        return Err(SimError::spec(
            "n",
            format!("must be in [1, 9999], got {n}"),
        ));
    }
    Ok((1..=n)
        .map(|i| {
            let cat = if spec.paper_split {
                // 1–100: 25 per category in blocks; 101–120: 5 per category.
                let k = if i <= 100 {
                    (i - 1) / 25
                } else {
                    (i - 101) / 5
                };
                Category::ALL[k.min(3)]
            } else {
                match spec.category {
                    CategoryChoice::One(c) => c,
                    CategoryChoice::Mixed => Category::ALL[(i - 1) % 4],
                }
            };
            FrameConfig::draw(spec.seed, i, cat, spec.season)
        })
        .collect())
}

/// Writes a whole dataset to `dir`; `progress` is called once per finished frame.
pub fn write_dataset(
    dir: &Path,
    spec: &DatasetSpec,
    progress: &(dyn Fn() + Sync),
) -> Result<usize, SimError> {
    let configs = plan(spec)?;
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let threads = spec.threads.min(configs.len()).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let sheet: std::sync::Mutex<Vec<(usize, Frame)>> = std::sync::Mutex::new(Vec::new());
    let run = || -> Result<(), SimError> {
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(cfg) = configs.get(i) else {
                return Ok(());
            };
            let e = render_frame(cfg, spec)?;
            let stem = format!("{:04}", cfg.number);
            write_file(&dir.join(format!("{stem}.png")), &e.frame.png_bytes()?)?;
            write_file(
                &dir.join(format!("{stem}.mask.png")),
                &e.frame.mask_png_bytes()?,
            )?;
            write_file(
                &dir.join(format!("{stem}.line.json")),
                e.line_json.as_bytes(),
            )?;
            write_file(
                &dir.join(format!("{stem}.pose.json")),
                e.pose_json.as_bytes(),
            )?;
            if i < 16
                && let Ok(mut s) = sheet.lock()
            {
                s.push((i, e.frame));
            }
            progress();
        }
    };
    let results: Vec<Result<(), SimError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads).map(|_| s.spawn(run)).collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(SimError::Json("worker thread panicked".into())))
            })
            .collect()
    });
    for r in results {
        r?;
    }
    if spec.paper_split {
        let names =
            |r: std::ops::RangeInclusive<usize>| r.map(|i| format!("{i:04}")).collect::<Vec<_>>();
        let split = serde_json::json!({
            "train": names(1..=100),
            "test": names(101..=120),
            "category": configs.iter().map(|c| (format!("{:04}", c.number), c.category.number())).collect::<std::collections::BTreeMap<_, _>>(),
        });
        write_file(&dir.join("split.json"), split.to_string().as_bytes())?;
    }
    let mut frames = sheet.into_inner().unwrap_or_default();
    frames.sort_by_key(|(i, _)| *i);
    let frames: Vec<Frame> = frames.into_iter().map(|(_, f)| f).collect();
    write_file(&dir.join("contact-sheet.png"), &contact_sheet(&frames, 4)?)?;
    Ok(configs.len())
}

/// A grid of frames at half size (2×2 box filter), `cols` per row, as PNG bytes.
pub fn contact_sheet(frames: &[Frame], cols: usize) -> Result<Vec<u8>, SimError> {
    let Some(first) = frames.first() else {
        return Err(SimError::spec(
            "frames",
            "contact sheet needs at least one frame",
        ));
    };
    let (tw, th) = (first.width / 2, first.height / 2);
    let cols = cols.clamp(1, frames.len());
    let rows = frames.len().div_ceil(cols);
    let (w, h) = (tw * cols + (cols - 1) * 2, th * rows + (rows - 1) * 2);
    let mut out = vec![255u8; w * h * 3];
    for (k, f) in frames.iter().enumerate() {
        let (ox, oy) = ((k % cols) * (tw + 2), (k / cols) * (th + 2));
        for y in 0..th.min(f.height / 2) {
            for x in 0..tw.min(f.width / 2) {
                for c in 0..3 {
                    let px = |dx: usize, dy: usize| {
                        f.rgb
                            .get(((2 * y + dy) * f.width + 2 * x + dx) * 3 + c)
                            .copied()
                            .unwrap_or(0) as u32
                    };
                    let v = (px(0, 0) + px(1, 0) + px(0, 1) + px(1, 1) + 2) / 4;
                    if let Some(o) = out.get_mut(((oy + y) * w + ox + x) * 3 + c) {
                        *o = v as u8;
                    }
                }
            }
        }
    }
    encode_png(&out, w, h, image::ExtendedColorType::Rgb8)
}
