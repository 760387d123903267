//! Detection on image files: load (PNG/JPEG), fit to the detector's geometry, detect, draw an
//! overlay (plant mask tinted, octagon outline, navigation line).

use super::ToolError;
use super::images::{Rgb, load_rgb};
use goji_core::line::NavLine;
use goji_core::octagon::ONE_PX;
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{Detection, DetectorConfig, FrameView, HEIGHT, Mask, WIDTH, Workspace};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The line in the `detect --json` output: pixel rows and columns of I, J, K, L.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct JsonLine {
    /// Rows (0 = top).
    pub rows: Vec<u16>,
    /// Columns in pixels (0 = left), 1/64 px resolution.
    pub cols: Vec<f64>,
}

/// One element of `detect --json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DetectJson {
    /// The input path as given.
    pub image: String,
    /// The detector trusts its line.
    pub confident: bool,
    /// Best fitness (IoU with the soil mask), 0..1.
    pub fitness: f64,
    /// The navigation line, in the detector's 416×208 coordinates.
    pub line: JsonLine,
    /// The original size when the image was resized to 416×208.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resized_from: Option<[usize; 2]>,
}

/// Resizes to the detector's 416×208 (triangle filter) if needed; returns the original size when
/// it did.
pub fn to_detector_size(rgb: Rgb) -> Result<(Rgb, Option<[usize; 2]>), String> {
    if (rgb.width, rgb.height) == (WIDTH, HEIGHT) {
        return Ok((rgb, None));
    }
    let from = [rgb.width, rgb.height];
    let img = image::RgbImage::from_raw(rgb.width as u32, rgb.height as u32, rgb.data)
        .ok_or_else(|| "image buffer does not match its size".to_string())?;
    let out = image::imageops::resize(
        &img,
        WIDTH as u32,
        HEIGHT as u32,
        image::imageops::FilterType::Triangle,
    );
    Ok((
        Rgb {
            width: WIDTH,
            height: HEIGHT,
            data: out.into_raw(),
        },
        Some(from),
    ))
}

fn put(img: &mut image::RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && x < i64::from(img.width()) && y < i64::from(img.height()) {
        img.put_pixel(x as u32, y as u32, image::Rgb(c));
    }
}

fn segment(img: &mut image::RgbImage, a: (f64, f64), b: (f64, f64), half: i64, c: [u8; 3]) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).clamp(1, 10_000);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let x = (a.0 + (b.0 - a.0) * t).round() as i64;
        let y = (a.1 + (b.1 - a.1) * t).round() as i64;
        for dy in -half..=half {
            for dx in -half..=half {
                put(img, x + dx, y + dy, c);
            }
        }
    }
}

/// The overlay: plant pixels (net + Otsu) tinted magenta, the octagon in yellow, the corridor's
/// edge lines in blue, the navigation line in red when confident, grey when not.
pub fn overlay(rgb: &Rgb, plant: &Mask, d: &Detection) -> image::RgbImage {
    let mut img = image::RgbImage::from_fn(rgb.width as u32, rgb.height as u32, |x, y| {
        let i = (y as usize * rgb.width + x as usize) * 3;
        let p = |k: usize| rgb.data.get(i + k).copied().unwrap_or(0);
        let mut c = [p(0), p(1), p(2)];
        if plant.get(x as usize, y as usize) {
            c = [
                ((u16::from(c[0]) + 255) / 2) as u8,
                c[1] / 2,
                ((u16::from(c[2]) + 255) / 2) as u8,
            ];
        }
        image::Rgb(c)
    });
    let q = |v: i32| f64::from(v) / f64::from(ONE_PX);
    let r = d.line.rows.map(f64::from);
    let x = d.octagon.x.map(q);
    // A B C D E F G H: (x1,r0) (x2,r0) (x3,r1) (x4,r2) (x5,r3) (x6,r3) (x7,r2) (x8,r1).
    let v = [
        (x[0], r[0]),
        (x[1], r[0]),
        (x[2], r[1]),
        (x[3], r[2]),
        (x[4], r[3]),
        (x[5], r[3]),
        (x[6], r[2]),
        (x[7], r[1]),
    ];
    for k in 0..8 {
        segment(&mut img, v[k], v[(k + 1) % 8], 0, [255, 230, 0]);
    }
    // The corridor's two edge lines, which the default navigation line is the mean of.
    for side in d.sides.iter().flatten() {
        polyline(&mut img, side, 0, [40, 140, 255]);
    }
    let colour = if d.is_confident() {
        [230, 20, 20]
    } else {
        [160, 160, 160]
    };
    polyline(&mut img, &d.line, 1, colour);
    img
}

/// A line's three segments between its four vertex rows.
fn polyline(img: &mut image::RgbImage, line: &NavLine, half: i64, c: [u8; 3]) {
    let p = |k: usize| {
        (
            f64::from(line.cols_q6[k]) / f64::from(ONE_PX),
            f64::from(line.rows[k]),
        )
    };
    for k in 0..3 {
        segment(img, p(k), p(k + 1), half, c);
    }
}

/// The result of one image.
#[derive(Debug, Clone)]
pub struct Detected {
    /// JSON record.
    pub json: DetectJson,
    /// Overlay file written, if any.
    pub overlay: Option<PathBuf>,
    /// The core's canonical one-line form.
    pub text: String,
}

/// Runs the detector on one image file; writes `OUT/STEM.overlay.png` when `out` is given.
pub fn detect_file(
    path: &Path,
    out: Option<&Path>,
    weights: &Weights,
    cfg: &DetectorConfig,
    seed: u64,
    ws: &mut Workspace,
) -> Result<Detected, ToolError> {
    let rgb = load_rgb(path)?;
    let (rgb, resized_from) = to_detector_size(rgb).map_err(|m| ToolError::Image {
        path: path.to_path_buf(),
        message: m,
    })?;
    let view =
        FrameView::new(&rgb.data, rgb.width, rgb.height).map_err(|e| ToolError::core(path, e))?;
    let name = path.to_string_lossy().to_string();
    let mut rng = SplitMix64::new(super::eval::frame_seed(seed, &name));
    let d = ws
        .detect(weights, &view, cfg, &mut rng, None)
        .map_err(|e| ToolError::core(path, e))?;
    let overlay_path = match out {
        None => None,
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| ToolError::io(dir, e))?;
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_else(|| "image".into());
            let p = dir.join(format!("{stem}.overlay.png"));
            let img = overlay(&rgb, ws.plant_mask(), &d);
            let mut bytes = Vec::new();
            img.write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|e| ToolError::Image {
                path: p.clone(),
                message: e.to_string(),
            })?;
            super::write_atomic(&p, &bytes)?;
            Some(p)
        }
    };
    Ok(Detected {
        json: DetectJson {
            image: name,
            confident: d.is_confident(),
            fitness: f64::from(d.fitness.as_f32()),
            line: JsonLine {
                rows: d.line.rows.to_vec(),
                cols: d
                    .line
                    .cols_q6
                    .iter()
                    .map(|&c| f64::from(c) / f64::from(ONE_PX))
                    .collect(),
            },
            resized_from,
        },
        overlay: overlay_path,
        text: d.to_string(),
    })
}
