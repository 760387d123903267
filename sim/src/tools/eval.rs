//! The paper's evaluation on a labelled dataset: Eq. 4 precision, Eq. 5 quality, match (best
//! fitness), line angle and bottom-offset errors against `line.json`, per-stage time.
//!
//! Definitions (fractions in 0..1):
//! - precision = `1 − Σ(truth XOR otsu_plant) / pixels` — the net + Otsu mask (Eq. 4; with the
//!   default configuration the net's output is smoothed first, `goji_core::smooth`);
//! - quality = `1 − Σ(truth XOR denoised_plant) / pixels`, where the noise-removed plant mask is
//!   the inverted soil mask of Step 2.3 (Eq. 5);
//! - match = the best octagon's IoU with the soil mask (Eq. 15), as the detector reports it;
//! - angle error = `|atan a_detected − atan a_true|` in degrees, and offset error =
//!   `|x_detected(H−1) − x_true(H−1)|` in pixels, each line the least-squares `x = a·row + b`
//!   through its points (the detected I, J, K, L; the true line's *visible* points, at least 2).
//! - `free_angle_err_deg`, `free_offset_err_px`: the same errors against the free corridor's
//!   centre (`free_cols` of `line.json`, see `goji_sim::truth::free_centre_line`), a second truth:
//!   the planting midline stays the truth, the free centre separates the detector's own error
//!   from the truth's ambiguity (crowns of random size make the visible corridor off-centre).
//!   `null` when the file has no free line; `calibration_free` is the calibration against it,
//!   present when any frame has one.
//!
//! Timing: `net`, `otsu` (the smoothing passes + histogram + threshold + packing) and `denoise` are measured by running
//! those core functions on the frame one after the other on buffers of our own (they are what
//! `Workspace::segment_and_denoise` calls); `fit` is `Workspace::fit`; `total` is
//! `segment_and_denoise + fit` on the workspace. Each is the median over the images, one run per
//! image, one thread, wall clock (`std::time::Instant`).

use super::ToolError;
use super::images::{Labelled, TrueLine};
use super::train::{frame_view, to_mask};
use goji_core::label::Labeler;
use goji_core::net as gnet;
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{Detection, DetectorConfig, Mask, Workspace, denoise, otsu, smooth};
use serde::Serialize;
use std::time::Instant;

/// One image's metrics.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ImageResult {
    /// Frame stem.
    pub name: String,
    /// Eq. 4.
    pub precision: f64,
    /// Eq. 5.
    pub quality: f64,
    /// Best fitness (IoU), 0..1.
    #[serde(rename = "match")]
    pub match_: f64,
    /// Degrees; `null` without a usable true line.
    pub angle_err_deg: Option<f64>,
    /// Pixels at the bottom row; `null` without a usable true line.
    pub offset_err_px: Option<f64>,
    /// Degrees against the free corridor's centre; `null` without a usable free line.
    pub free_angle_err_deg: Option<f64>,
    /// Pixels at the bottom row against the free corridor's centre; `null` without one.
    pub free_offset_err_px: Option<f64>,
    /// The detector trusts its line.
    pub confident: bool,
    /// The detector's confidence, 0–255.
    pub confidence: u8,
    /// The dataset has a usable true line for this frame (not in the JSON).
    #[serde(skip)]
    pub has_truth: bool,
    /// The dataset has a usable free line for this frame (not in the JSON).
    #[serde(skip)]
    pub has_free_truth: bool,
    /// Why there is no line (not in the JSON).
    #[serde(skip)]
    pub no_line: Option<goji_core::NoLine>,
    /// What the confidence was computed from (not in the JSON; `--evidence-csv`).
    #[serde(skip)]
    pub evidence: goji_core::pipeline::Evidence,
}

/// Means over the images (angle and offset over those that have them).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Means {
    /// Mean Eq. 4.
    pub precision: f64,
    /// Mean Eq. 5.
    pub quality: f64,
    /// Mean best fitness.
    #[serde(rename = "match")]
    pub match_: f64,
    /// Mean angle error (deg).
    pub angle_err_deg: Option<f64>,
    /// Mean offset error (px).
    pub offset_err_px: Option<f64>,
    /// Mean angle error against the free corridor's centre (deg).
    pub free_angle_err_deg: Option<f64>,
    /// Mean offset error against the free corridor's centre (px).
    pub free_offset_err_px: Option<f64>,
}

/// Medians of the line errors.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Medians {
    /// Median angle error (deg).
    pub angle_err_deg: Option<f64>,
    /// Median offset error (px).
    pub offset_err_px: Option<f64>,
    /// Median angle error against the free corridor's centre (deg).
    pub free_angle_err_deg: Option<f64>,
    /// Median offset error against the free corridor's centre (px).
    pub free_offset_err_px: Option<f64>,
}

/// Median nanoseconds per stage.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq, Default)]
pub struct Timing {
    /// The net over the frame.
    pub net: u64,
    /// Histogram, Otsu threshold, mask packing.
    pub otsu: u64,
    /// Closing and region filtering.
    pub denoise: u64,
    /// GA (+ refinement in the default config), line, confidence.
    pub fit: u64,
    /// The whole detection.
    pub total: u64,
}

/// The `eval --json` object.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EvalReport {
    /// Per image, in dataset order.
    pub images: Vec<ImageResult>,
    /// Means.
    pub mean: Means,
    /// Medians of the line errors.
    pub median: Medians,
    /// Median stage times.
    pub timing_ns: Timing,
    /// Confidence against the real line error.
    pub calibration: super::calibration::Calibration,
    /// Confidence against the error from the free corridor's centre; only when some frame has
    /// a free line.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration_free: Option<super::calibration::Calibration>,
}

/// Least-squares `x = a·row + b` through `points` (row, col); `None` with fewer than two distinct
/// rows.
pub fn fit_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (sr, sc) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (r, c)| (a + r, b + c));
    let (mr, mc) = (sr / n, sc / n);
    let (num, den) = points.iter().fold((0.0, 0.0), |(num, den), (r, c)| {
        (num + (r - mr) * (c - mc), den + (r - mr) * (r - mr))
    });
    if den <= 1e-12 {
        return None;
    }
    let a = num / den;
    Some((a, mc - a * mr))
}

/// The detected line's four points as (row, column in px).
pub fn line_points(d: &Detection) -> Vec<(f64, f64)> {
    d.line
        .rows
        .iter()
        .zip(&d.line.cols_q6)
        .map(|(&r, &c)| (f64::from(r), f64::from(c) / 64.0))
        .collect()
}

/// Angle (deg) and bottom-row offset (px) errors of the detected line against the truth.
pub fn line_errors(d: &Detection, truth: &TrueLine, height: usize) -> Option<(f64, f64)> {
    point_line_errors(&line_points(d), truth, height)
}

/// [`line_errors`] for a line given as points.
pub fn point_line_errors(
    det: &[(f64, f64)],
    truth: &TrueLine,
    height: usize,
) -> Option<(f64, f64)> {
    let (ad, bd) = fit_line(det)?;
    let (at, bt) = fit_line(&truth.points)?;
    let bottom = height.saturating_sub(1) as f64;
    Some((
        (ad.atan() - at.atan()).abs().to_degrees(),
        ((ad * bottom + bd) - (at * bottom + bt)).abs(),
    ))
}

/// FNV-1a of the frame name: the GA seed of a frame depends on its name and the run's seed only,
/// not on which other frames are evaluated with it.
pub fn frame_seed(seed: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    h ^ seed
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Median (mean of the two middle values for an even count).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    })
}

fn median_u64(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    match v.len() {
        0 => 0,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2,
    }
}

fn ns(t: Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Scratch for timing the stages one by one.
struct StageBench {
    grey: Vec<u8>,
    plant: Mask,
    tmp: Mask,
    soil: Mask,
    labeler: Box<Labeler>,
}

/// Runs the detector on every frame with `cfg` and `weights`; `progress` after each frame.
pub fn evaluate(
    frames: &[Labelled],
    weights: &Weights,
    cfg: &DetectorConfig,
    seed: u64,
    progress: &mut dyn FnMut(),
) -> Result<EvalReport, ToolError> {
    let mut ws = Box::new(Workspace::new());
    let g = goji_core::Geometry::DEFAULT;
    let mut bench = StageBench {
        grey: Vec::new(),
        plant: Mask::new(g),
        tmp: Mask::new(g),
        soil: Mask::new(g),
        labeler: Box::new(Labeler::new()),
    };
    let mut images = Vec::with_capacity(frames.len());
    let mut times: [Vec<u64>; 5] = Default::default();
    for l in frames {
        let path = &l.files.image;
        let err = |e| ToolError::core(path, e);
        let view = frame_view(l)?;
        let geometry = view.geometry();
        let truth = to_mask(geometry, &l.plant);

        // Stage times on our own buffers.
        bench.grey.resize(geometry.pixels(), 0);
        let t = Instant::now();
        gnet::segment(weights, &view, cfg.subsample, &mut bench.grey).map_err(err)?;
        let t_net = ns(t);
        let t = Instant::now();
        smooth::smooth(&mut bench.grey, geometry, cfg.smooth_passes).map_err(err)?;
        let o = otsu::otsu(&otsu::histogram(&bench.grey));
        bench.plant.reset(geometry);
        otsu::threshold(&bench.grey, o.threshold, &mut bench.plant).map_err(err)?;
        let t_otsu = ns(t);
        let t = Instant::now();
        bench.tmp.reset(geometry);
        bench.soil.reset(geometry);
        // A labeller overflow is a "cluttered" frame for the pipeline, not an error.
        match denoise::paper_denoise(
            &bench.plant,
            cfg.closing_radius,
            &mut bench.labeler,
            &mut bench.tmp,
            &mut bench.soil,
        ) {
            Ok(_) | Err(goji_core::Error::TooManyRegions { .. }) => {}
            Err(e) => return Err(err(e)),
        }
        let t_denoise = ns(t);

        // The detection itself.
        cfg.validate().map_err(err)?;
        let mut rng = SplitMix64::new(frame_seed(seed, &l.files.name));
        let t = Instant::now();
        let stats = ws.segment_and_denoise(weights, &view, cfg).map_err(err)?;
        let t_sd = ns(t);
        let t = Instant::now();
        let d = ws.fit(cfg, stats, &mut rng, None, None).map_err(err)?;
        let t_fit = ns(t);
        for (v, x) in times
            .iter_mut()
            .zip([t_net, t_otsu, t_denoise, t_fit, t_sd + t_fit])
        {
            v.push(x);
        }

        let px = geometry.pixels() as f64;
        let p_diff = ws.plant_mask().count_diff(&truth).map_err(err)?;
        // XOR(!soil, truth) = pixels − XOR(soil, truth).
        let s_diff = ws.soil_mask().count_diff(&truth).map_err(err)?;
        let errs = l
            .line
            .as_ref()
            .and_then(|t| line_errors(&d, t, geometry.height()));
        let free = l.line.as_ref().and_then(TrueLine::free_line);
        let free_errs = free
            .as_ref()
            .and_then(|t| line_errors(&d, t, geometry.height()));
        images.push(ImageResult {
            name: l.files.name.clone(),
            precision: 1.0 - f64::from(p_diff) / px,
            quality: f64::from(s_diff) / px,
            match_: f64::from(d.fitness.as_f32()),
            angle_err_deg: errs.map(|e| e.0),
            offset_err_px: errs.map(|e| e.1),
            free_angle_err_deg: free_errs.map(|e| e.0),
            free_offset_err_px: free_errs.map(|e| e.1),
            confident: d.is_confident(),
            confidence: d.confidence,
            has_truth: l
                .line
                .as_ref()
                .is_some_and(|t| fit_line(&t.points).is_some()),
            has_free_truth: free.is_some_and(|t| fit_line(&t.points).is_some()),
            no_line: d.no_line,
            evidence: d.evidence,
        });
        progress();
    }
    let angles: Vec<f64> = images.iter().filter_map(|i| i.angle_err_deg).collect();
    let offsets: Vec<f64> = images.iter().filter_map(|i| i.offset_err_px).collect();
    let free_angles: Vec<f64> = images.iter().filter_map(|i| i.free_angle_err_deg).collect();
    let free_offsets: Vec<f64> = images.iter().filter_map(|i| i.free_offset_err_px).collect();
    let [t_net, t_otsu, t_denoise, t_fit, t_total] = times.map(median_u64);
    Ok(EvalReport {
        mean: Means {
            precision: mean(images.iter().map(|i| i.precision)).unwrap_or(0.0),
            quality: mean(images.iter().map(|i| i.quality)).unwrap_or(0.0),
            match_: mean(images.iter().map(|i| i.match_)).unwrap_or(0.0),
            angle_err_deg: mean(angles.iter().copied()),
            offset_err_px: mean(offsets.iter().copied()),
            free_angle_err_deg: mean(free_angles.iter().copied()),
            free_offset_err_px: mean(free_offsets.iter().copied()),
        },
        median: Medians {
            angle_err_deg: median(angles),
            offset_err_px: median(offsets),
            free_angle_err_deg: median(free_angles),
            free_offset_err_px: median(free_offsets),
        },
        timing_ns: Timing {
            net: t_net,
            otsu: t_otsu,
            denoise: t_denoise,
            fit: t_fit,
            total: t_total,
        },
        calibration: super::calibration::calibrate(
            &images.iter().map(ImageResult::sample).collect::<Vec<_>>(),
            cfg.min_confidence,
        ),
        calibration_free: images.iter().any(|i| i.has_free_truth).then(|| {
            super::calibration::calibrate(
                &images
                    .iter()
                    .map(ImageResult::free_sample)
                    .collect::<Vec<_>>(),
                cfg.min_confidence,
            )
        }),
        images,
    })
}

impl ImageResult {
    /// The calibration's view of this frame.
    pub fn sample(&self) -> super::calibration::Sample {
        super::calibration::Sample {
            confidence: self.confidence,
            confident: self.confident,
            errors: self.angle_err_deg.zip(self.offset_err_px),
            has_truth: self.has_truth,
        }
    }

    /// The calibration's view of this frame against the free corridor's centre.
    pub fn free_sample(&self) -> super::calibration::Sample {
        super::calibration::Sample {
            confidence: self.confidence,
            confident: self.confident,
            errors: self.free_angle_err_deg.zip(self.free_offset_err_px),
            has_truth: self.has_free_truth,
        }
    }
}

/// Builds the fixed-point net the tools use: a blob file if given, else the built-in weights.
pub fn load_weights(path: Option<&std::path::Path>) -> Result<Weights, ToolError> {
    match path {
        None => Ok(goji_core::weights::builtin()),
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| ToolError::io(p, e))?;
            Weights::parse(&bytes).map_err(|e| ToolError::core(p, e))
        }
    }
}

/// `--config`: which pipeline(s).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigChoice {
    /// `DetectorConfig::DEFAULT`.
    Default,
    /// `DetectorConfig::PAPER`.
    Paper,
    /// `DetectorConfig::DRIVING`: what the closed loop drives with.
    Driving,
    /// Paper and default, side by side.
    Both,
}

impl std::str::FromStr for ConfigChoice {
    type Err = ToolError;
    fn from_str(s: &str) -> Result<Self, ToolError> {
        match s {
            "default" => Ok(ConfigChoice::Default),
            "paper" => Ok(ConfigChoice::Paper),
            "driving" => Ok(ConfigChoice::Driving),
            "both" => Ok(ConfigChoice::Both),
            _ => Err(ToolError::Option(format!(
                "--config must be default, paper, driving or both, got {s:?}"
            ))),
        }
    }
}

impl ConfigChoice {
    /// The (name, config) pairs to run.
    pub fn configs(self) -> Vec<(&'static str, DetectorConfig)> {
        match self {
            ConfigChoice::Default => vec![("default", DetectorConfig::DEFAULT)],
            ConfigChoice::Paper => vec![("paper", DetectorConfig::PAPER)],
            ConfigChoice::Driving => vec![("driving", DetectorConfig::DRIVING)],
            ConfigChoice::Both => vec![
                ("paper", DetectorConfig::PAPER),
                ("default", DetectorConfig::DEFAULT),
            ],
        }
    }
}
