//! The whole detection on one caller-owned [`Workspace`].
//!
//! Every buffer the stages need lives in the workspace, so a firmware can put
//! one in a `static` and a host can keep one per camera; `detect` allocates
//! nothing and never panics.

use core::fmt;

use rand_core::RngCore;

use crate::denoise::{self, DenoiseStats};
use crate::edges::{EdgeConfig, edge_fit};
use crate::ga::{Ga, GaConfig};
use crate::label::Labeler;
use crate::line::NavLine;
use crate::net::{self, Subsample};
use crate::octagon::{Fitness, Octagon, SoilIndex};
use crate::otsu::{self, Otsu};
use crate::refine::{RefineConfig, refine};
use crate::weights::Weights;
use crate::{Error, FrameView, MAX_PIXELS, Mask};

/// Knobs of the whole pipeline. [`DetectorConfig::DEFAULT`] is the project's
/// choice; [`DetectorConfig::PAPER`] reproduces the 2019 paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DetectorConfig {
    /// Evaluate the net at every pixel or on a 2×2 grid.
    pub subsample: Subsample,
    /// Passes of a 3×3 mean over the net's output before Otsu
    /// ([`crate::smooth`]; the paper: none).
    pub smooth_passes: u8,
    /// Radius of the closing disk (the paper: 8).
    pub closing_radius: u8,
    pub ga: GaConfig,
    /// Pattern search after the GA (`None`: the paper's GA result as is).
    pub refine: Option<RefineConfig>,
    /// Read the line from the corridor's edges (`None`: the octagon's midline,
    /// as the paper).
    pub edges: Option<EdgeConfig>,
    /// Below this best IoU (×65536) the frame has no line.
    pub min_fitness_q16: u32,
    /// Soil must cover at least this share of the frame (×65536).
    pub min_soil_q16: u32,
    /// Confidence (0..=255) at or above which a detection is trusted.
    pub min_confidence: u8,
}

impl DetectorConfig {
    /// The paper's pipeline: GA without elitism, no early stop.
    pub const PAPER: DetectorConfig = DetectorConfig {
        subsample: Subsample::Full,
        smooth_passes: 0,
        closing_radius: 8,
        ga: GaConfig::PAPER,
        refine: None,
        edges: None,
        min_fitness_q16: 39_322, // 0.60
        min_soil_q16: 1_966,     // 3 %
        min_confidence: 64,
    };
    /// The project's default: the paper plus a smoothed net output, elitism,
    /// a local polish of the GA's best octagon, and the line read from the
    /// corridor's edges.
    pub const DEFAULT: DetectorConfig = DetectorConfig {
        smooth_passes: 2,
        ga: GaConfig::DEFAULT,
        refine: Some(RefineConfig::DEFAULT),
        edges: Some(EdgeConfig::DEFAULT),
        ..DetectorConfig::PAPER
    };
    /// [`DetectorConfig::DEFAULT`] for driving: the far vertex from a
    /// quadratic fit of each edge ([`EdgeConfig::far_quadratic`]), so the
    /// four points bend with the row instead of lying on one chord. For a
    /// controller that models what is left of the fit's bias on a bend (as
    /// goji-sim's closed loop does); a still frame's line angle is about as
    /// good without it (session 21, sim/README.md).
    pub const DRIVING: DetectorConfig = DetectorConfig {
        edges: Some(EdgeConfig {
            far_quadratic: true,
            ..EdgeConfig::DEFAULT
        }),
        ..DetectorConfig::DEFAULT
    };

    pub fn validate(&self) -> Result<(), Error> {
        self.ga.validate()?;
        if self.smooth_passes > crate::smooth::MAX_PASSES {
            return Err(Error::BadConfig(
                "smoothing passes above smooth::MAX_PASSES",
            ));
        }
        if self.closing_radius > crate::morph::MAX_RADIUS {
            return Err(Error::BadConfig("closing radius above morph::MAX_RADIUS"));
        }
        if self.min_fitness_q16 > 65_536 || self.min_soil_q16 > 65_536 {
            return Err(Error::BadConfig("a fraction above 1"));
        }
        Ok(())
    }
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig::DEFAULT
    }
}

/// Why a frame gave no navigation line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoLine {
    /// The net's output has one mode: nothing to separate (uniform frame,
    /// winter shrubs the colour of the soil, a covered lens).
    FlatHistogram,
    /// Too little soil survived noise removal.
    NoSoil,
    /// The best octagon matches the soil poorly.
    PoorFit,
    /// The best octagon is not a corridor (crossed sides, outside the image),
    /// or the edge-read corridor is wider at the far end than a corridor can
    /// be, or its centre leaves the image.
    Implausible,
    /// The plant mask breaks into more pieces than the labeller holds
    /// (noise, a shattered image): nothing to fit.
    Cluttered,
    /// The edge reading found only one side of the corridor (a gap in a row,
    /// the robot against one column): the octagon's midline alone puts the
    /// centre wherever the soil ends, often the image border.
    OneEdge,
}

impl fmt::Display for NoLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NoLine::FlatHistogram => "flat-histogram",
            NoLine::NoSoil => "no-soil",
            NoLine::PoorFit => "poor-fit",
            NoLine::Implausible => "implausible",
            NoLine::Cluttered => "cluttered",
            NoLine::OneEdge => "one-edge",
        })
    }
}

/// What each stage measured, for logs, viewers and confidence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageStats {
    pub otsu: Otsu,
    pub denoise: DenoiseStats,
    /// Plant pixels after thresholding.
    pub plant_pixels: u32,
    /// Soil pixels after noise removal.
    pub soil_pixels: u32,
    /// Noise removal gave up: more regions than the labeller holds. The soil
    /// mask is then empty.
    pub cluttered: bool,
}

/// Cheap integer evidence about one fit, gathered after the GA and the
/// polish without extra passes over the image: what [`confidence`] weighs.
/// Kept in the [`Detection`] so host tools can re-fit the weighing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Evidence {
    /// Best IoU ×65536.
    pub fit_q16: u32,
    /// Soil after noise removal, share of the frame ×65536.
    pub soil_q16: u32,
    /// Otsu's η ×65536 (net output separation).
    pub separability_q16: u32,
    /// Otsu's valley depth ×65536 (0 = empty valley).
    pub valley_q16: u32,
    /// Chord widths, top to bottom (Q6 px).
    pub chords_q6: [i32; 4],
    /// How much the chords shrink going down (a corridor widens towards the
    /// camera): sum of the drops (Q6 px).
    pub narrowing_q6: u32,
    /// Midline kink |I − 2J + K| + |J − 2K + L| (Q6 px): a straight row in
    /// perspective gives a straight midline.
    pub kink_q6: u32,
    /// Vertices within a pixel of the left or right image border: their
    /// true position may lie outside the image.
    pub clipped: u8,
    /// IoU gained by the polish (×65536): a large gain says the GA had not
    /// converged.
    pub polish_gain_q16: u32,
    /// Whether the line came from the corridor's edges (else the octagon).
    pub edge_line: bool,
    /// Edge rows kept by each side's fit (left, right).
    pub edge_inliers: [u16; 2],
    /// Median residual of each side's fit (Q6 px): ragged edges are doubtful.
    pub edge_spread_q6: [u32; 2],
    /// How far the edge line lies from the octagon's midline: |top| + |bottom|
    /// column differences (Q6 px); 0 without an edge line.
    pub line_shift_q6: u32,
}

impl Evidence {
    /// Gathers the evidence of an octagon fit.
    fn of_fit(
        oct: &Octagon,
        line: &NavLine,
        fit_q16: u32,
        ga_fit_q16: u32,
        soil_q16: u32,
        otsu: &Otsu,
        width: usize,
    ) -> Evidence {
        let x = &oct.x;
        let chord = |l: usize, r: usize| match (x.get(l), x.get(r)) {
            (Some(l), Some(r)) => r.saturating_sub(*l),
            _ => 0,
        };
        let chords_q6 = [chord(0, 1), chord(7, 2), chord(6, 3), chord(5, 4)];
        let narrowing_q6 = chords_q6
            .windows(2)
            .map(|w| match w {
                [a, b] => a.saturating_sub(*b).max(0).unsigned_abs(),
                _ => 0,
            })
            .fold(0u32, u32::saturating_add);
        let c = line.cols_q6.map(i64::from);
        let kink = |a: i64, b: i64, d: i64| (a - 2 * b + d).unsigned_abs();
        let kink_q6 = kink(c[0], c[1], c[2])
            .saturating_add(kink(c[1], c[2], c[3]))
            .min(u64::from(u32::MAX)) as u32;
        let hi = (width as i32 - 1).saturating_mul(crate::octagon::ONE_PX);
        let clipped = x
            .iter()
            .filter(|&&v| v <= crate::octagon::ONE_PX || v >= hi - crate::octagon::ONE_PX)
            .count() as u8;
        Evidence {
            fit_q16,
            soil_q16,
            separability_q16: otsu.separability_q16,
            valley_q16: otsu.valley_q16,
            chords_q6,
            narrowing_q6,
            kink_q6,
            clipped,
            polish_gain_q16: fit_q16.saturating_sub(ga_fit_q16),
            ..Evidence::default()
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Detection {
    pub octagon: Octagon,
    pub line: NavLine,
    pub fitness: Fitness,
    /// 0 = no support for a line … 255 = a clean corridor.
    pub confidence: u8,
    /// `Some` when the frame does not support a line; `line` is then only
    /// the GA's best guess and must not be steered by.
    pub no_line: Option<NoLine>,
    pub generations: u16,
    pub evaluations: u32,
    pub stats: StageStats,
    /// What the confidence was computed from (all zero for frames the
    /// early gates stopped).
    pub evidence: Evidence,
    /// The corridor's left and right edges as lines, where the edge
    /// reading fitted them. Beside a gap ([`NoLine::OneEdge`], or
    /// [`NoLine::Implausible`] when the gap shows the next row) the side
    /// that is right still says where the corridor is, to a controller
    /// that knows its width.
    pub sides: [Option<NavLine>; 2],
}

impl Detection {
    /// True when a controller may steer by [`Detection::line`].
    pub fn is_confident(&self) -> bool {
        self.no_line.is_none()
    }
}

/// Canonical one-line text form: identical bytes on every platform, so a
/// board's output can be compared with the host's.
impl fmt::Display for Detection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "oct=")?;
        for (i, x) in self.octagon.x.iter().enumerate() {
            write!(f, "{}{x}", if i == 0 { "" } else { "," })?;
        }
        write!(f, " line=")?;
        for (i, c) in self.line.cols_q6.iter().enumerate() {
            write!(f, "{}{c}", if i == 0 { "" } else { "," })?;
        }
        write!(
            f,
            " fit={}/{} conf={} gens={} evals={} otsu={}/{} plant={} soil={}",
            self.fitness.inter,
            self.fitness.union,
            self.confidence,
            self.generations,
            self.evaluations,
            self.stats.otsu.threshold,
            self.stats.otsu.separability_q16,
            self.stats.plant_pixels,
            self.stats.soil_pixels,
        )?;
        match self.no_line {
            Some(why) => write!(f, " no-line={why}"),
            None => write!(f, " ok"),
        }
    }
}

/// Every buffer of the pipeline: 163,040 bytes on x86-64, 163,032 on
/// thumbv7em where `u128` aligns to 8 (grey image
/// 86,528; three masks 34,968; labeller 10,264; soil index 16,152; GA
/// 15,120; see [`Workspace::BYTES`]), within [`WORKSPACE_BUDGET`].
pub struct Workspace {
    grey: [u8; MAX_PIXELS],
    plant: Mask,
    tmp: Mask,
    soil: Mask,
    labeler: Labeler,
    index: SoilIndex,
    ga: Ga,
}

impl fmt::Debug for Workspace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Workspace")
            .field("bytes", &Self::BYTES)
            .finish()
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace::new()
    }
}

/// The budget of a Cortex-M7-class board: every buffer in at most 160 KiB
/// (the input frame not counted). Checked when the crate compiles.
pub const WORKSPACE_BUDGET: usize = 160 * 1024;
const _: () = assert!(Workspace::BYTES <= WORKSPACE_BUDGET);

impl Workspace {
    /// Size in bytes, not counting the input frame.
    pub const BYTES: usize = core::mem::size_of::<Workspace>();

    /// All-zero bytes (every part starts unset), so a firmware's `static`
    /// workspace costs RAM but no flash.
    pub const fn new() -> Self {
        Workspace {
            grey: [0; MAX_PIXELS],
            plant: Mask::new(crate::Geometry::UNSET),
            tmp: Mask::new(crate::Geometry::UNSET),
            soil: Mask::new(crate::Geometry::UNSET),
            labeler: Labeler::new(),
            index: SoilIndex::new(),
            ga: Ga::new(),
        }
    }

    /// Runs the whole pipeline on one frame.
    ///
    /// `warm` seeds the GA with the previous frame's octagon (temporal use);
    /// `Err` only for unusable inputs (configuration, geometry, labeller
    /// capacity). A frame that is merely bad gives `Ok` with `no_line` set.
    pub fn detect<R: RngCore>(
        &mut self,
        weights: &Weights,
        frame: &FrameView,
        cfg: &DetectorConfig,
        rng: &mut R,
        warm: Option<&Octagon>,
    ) -> Result<Detection, Error> {
        self.detect_observed(weights, frame, cfg, rng, warm, None)
    }

    /// [`Workspace::detect`] with an observer called once per GA generation
    /// (generation, best fitness so far), for viewers.
    pub fn detect_observed<R: RngCore>(
        &mut self,
        weights: &Weights,
        frame: &FrameView,
        cfg: &DetectorConfig,
        rng: &mut R,
        warm: Option<&Octagon>,
        observer: Option<&mut dyn FnMut(u16, Fitness)>,
    ) -> Result<Detection, Error> {
        cfg.validate()?;
        let stats = self.segment_and_denoise(weights, frame, cfg)?;
        self.fit(cfg, stats, rng, warm, observer)
    }

    /// Stages 1–2: net, Otsu, noise removal. Fills `grey`, `plant`, `soil`.
    pub fn segment_and_denoise(
        &mut self,
        weights: &Weights,
        frame: &FrameView,
        cfg: &DetectorConfig,
    ) -> Result<StageStats, Error> {
        let geometry = frame.geometry();
        let pixels = geometry.pixels();
        let grey = self.grey.get_mut(..pixels).ok_or(Error::BadGeometry {
            width: geometry.width(),
            height: geometry.height(),
        })?;
        net::segment(weights, frame, cfg.subsample, grey)?;
        crate::smooth::smooth(grey, geometry, cfg.smooth_passes)?;
        let otsu = otsu::otsu(&otsu::histogram(grey));
        self.plant.reset(geometry);
        otsu::threshold(grey, otsu.threshold, &mut self.plant)?;
        let plant_pixels = self.plant.count_ones();
        self.tmp.reset(geometry);
        self.soil.reset(geometry);
        let denoised = denoise::paper_denoise(
            &self.plant,
            cfg.closing_radius,
            &mut self.labeler,
            &mut self.tmp,
            &mut self.soil,
        );
        let (denoise, cluttered) = match denoised {
            Ok(stats) => (stats, false),
            Err(Error::TooManyRegions { .. }) => {
                self.soil.reset(geometry);
                (DenoiseStats::default(), true)
            }
            Err(e) => return Err(e),
        };
        Ok(StageStats {
            otsu,
            denoise,
            plant_pixels,
            soil_pixels: self.soil.count_ones(),
            cluttered,
        })
    }

    /// Stages 3–4 on the soil mask left by [`Workspace::segment_and_denoise`].
    pub fn fit<R: RngCore>(
        &mut self,
        cfg: &DetectorConfig,
        stats: StageStats,
        rng: &mut R,
        warm: Option<&Octagon>,
        observer: Option<&mut dyn FnMut(u16, Fitness)>,
    ) -> Result<Detection, Error> {
        let geometry = self.soil.geometry();
        let pixels = geometry.pixels() as u64;
        let soil_q16 = ((stats.soil_pixels as u64) << 16) / pixels.max(1);
        // Gates that need no fit: the GA is not run for such frames.
        let early = if stats.cluttered {
            Some(NoLine::Cluttered)
        } else if !stats.otsu.two_peaked {
            Some(NoLine::FlatHistogram)
        } else if soil_q16 < u64::from(cfg.min_soil_q16) {
            Some(NoLine::NoSoil)
        } else {
            None
        };
        if let Some(why) = early {
            return Ok(Detection {
                octagon: Octagon::default(),
                line: NavLine::default(),
                fitness: Fitness::default(),
                confidence: 0,
                no_line: Some(why),
                generations: 0,
                evaluations: 0,
                stats,
                evidence: Evidence {
                    soil_q16: soil_q16.min(1 << 16) as u32,
                    separability_q16: stats.otsu.separability_q16,
                    valley_q16: stats.otsu.valley_q16,
                    ..Evidence::default()
                },
                sides: [None; 2],
            });
        }
        self.index.build(&self.soil);
        let mut result = self.ga.run(&cfg.ga, &self.index, rng, warm, observer)?;
        let ga_fit_q16 = result.fitness.q16();
        if let Some(rc) = &cfg.refine {
            let r = refine(&self.index, &result.best, result.fitness, cfg.ga.min_q6, rc);
            result.best = r.best;
            result.fitness = r.fitness;
            result.evaluations = result.evaluations.saturating_add(r.evaluations);
        }
        let oct_line = NavLine::from_octagon(&result.best, geometry.height());
        let edges = cfg.edges.map(|ec| edge_fit(&self.soil, &result.best, &ec));
        let line = edges.and_then(|e| e.line).unwrap_or(oct_line);
        let fit_q16 = result.fitness.q16();
        let no_line = if !is_corridor(&result.best, geometry) {
            Some(NoLine::Implausible)
        } else if fit_q16 < cfg.min_fitness_q16 {
            Some(NoLine::PoorFit)
        } else if edges.is_some_and(|e| e.line.is_none()) {
            Some(NoLine::OneEdge)
        } else if edges
            .and_then(|e| e.top_width_q6())
            .is_some_and(|t| t > max_top_width_q6(geometry))
            || !line.is_inside(geometry.width())
        {
            Some(NoLine::Implausible)
        } else {
            None
        };
        let mut evidence = Evidence::of_fit(
            &result.best,
            &oct_line,
            fit_q16,
            ga_fit_q16,
            soil_q16.min(1 << 16) as u32,
            &stats.otsu,
            geometry.width(),
        );
        if let Some(e) = &edges {
            evidence.edge_line = e.line.is_some();
            evidence.edge_inliers = [e.left.inliers, e.right.inliers];
            evidence.edge_spread_q6 = [e.left.spread_q6, e.right.spread_q6];
            let d = |k: usize| {
                let a = line.cols_q6.get(k).copied().unwrap_or(0);
                let b = oct_line.cols_q6.get(k).copied().unwrap_or(0);
                a.abs_diff(b)
            };
            evidence.line_shift_q6 = d(0).saturating_add(d(3));
        }
        let confidence = confidence(&evidence, cfg.min_fitness_q16, no_line.is_none());
        let no_line = match no_line {
            None if confidence < cfg.min_confidence => Some(NoLine::PoorFit),
            other => other,
        };
        Ok(Detection {
            octagon: result.best,
            line,
            fitness: result.fitness,
            confidence,
            no_line,
            generations: result.generations,
            evaluations: result.evaluations,
            stats,
            evidence,
            sides: edges.map_or([None; 2], |e| {
                [
                    e.left.line(geometry.height()),
                    e.right.line(geometry.height()),
                ]
            }),
        })
    }

    /// The net's grey output of the last frame (row-major).
    pub fn grey(&self) -> &[u8] {
        self.grey
            .get(..self.plant.geometry().pixels())
            .unwrap_or(&[])
    }

    /// The Otsu plant mask of the last frame.
    pub fn plant_mask(&self) -> &Mask {
        &self.plant
    }

    /// The soil mask after noise removal of the last frame.
    pub fn soil_mask(&self) -> &Mask {
        &self.soil
    }
}

/// Whether an octagon reads as a corridor: [`Octagon::is_plausible`] except
/// that the top chord may cross by up to a quarter of the width. A camera that
/// sees the far end of the row sees the soil wedge close below row 0; the
/// template rows above the apex are then empty whatever the top chord does,
/// and its midpoint still marks the apex.
fn is_corridor(oct: &Octagon, geometry: crate::Geometry) -> bool {
    if oct.is_plausible(geometry) {
        return true;
    }
    let mut open_top = *oct;
    let slack = (geometry.width() as i32 / 4) * crate::octagon::ONE_PX;
    let (l, r) = (oct.x[0], oct.x[1]);
    if l - r > slack {
        return false;
    }
    // Judge the rest with the top chord opened around its midpoint.
    let mid = (l + r) / 2;
    open_top.x[0] = mid - crate::octagon::ONE_PX;
    open_top.x[1] = mid + crate::octagon::ONE_PX;
    open_top.is_plausible(geometry)
}

/// The widest top an edge-read corridor may have: 3/8 of the image width
/// (Q6). Over 500 held-out frames the top width's 99th percentile is a
/// quarter of that; the two frames above it had lines 5° or 20 px off.
fn max_top_width_q6(geometry: crate::Geometry) -> i32 {
    (geometry.width() as i32 * 3 / 8).saturating_mul(crate::octagon::ONE_PX)
}

/// Maps fitness above the acceptance floor linearly onto 1..=255; 0 when a
/// gate failed.
fn confidence(e: &Evidence, floor_q16: u32, gates_ok: bool) -> u8 {
    let fit_q16 = e.fit_q16;
    if !gates_ok || fit_q16 < floor_q16 {
        return 0;
    }
    let span = (65_536 - floor_q16).max(1) as u64;
    let above = (fit_q16 - floor_q16) as u64;
    (1 + (above * 254) / span).min(255) as u8
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::rng::SplitMix64;
    use crate::{HEIGHT, WIDTH};

    /// A corridor frame: green plant columns whose inner edges run from
    /// `bottom` (left, right) at the last row to `top` at row 0, soil between.
    fn corridor(top: (i32, i32), bottom: (i32, i32), seed: u64) -> Vec<u8> {
        let mut rng = SplitMix64::new(seed);
        let mut data = Vec::with_capacity(WIDTH * HEIGHT * 3);
        for y in 0..HEIGHT as i32 {
            let t = y as f32 / (HEIGHT - 1) as f32;
            let l = top.0 as f32 + (bottom.0 - top.0) as f32 * t;
            let r = top.1 as f32 + (bottom.1 - top.1) as f32 * t;
            for x in 0..WIDTH as i32 {
                let n = (rng.next() % 24) as u8;
                let soil = (x as f32) > l && (x as f32) < r;
                let px = if soil {
                    [150 + n, 135 + n, 110 + n]
                } else {
                    [40 + n / 2, 110 + n, 30 + n / 2]
                };
                data.extend_from_slice(&px);
            }
        }
        data
    }

    fn run(data: &[u8], cfg: &DetectorConfig, seed: u64) -> Result<Detection, Error> {
        let mut ws = std::boxed::Box::new(Workspace::new());
        let frame = FrameView::new(data, WIDTH, HEIGHT)?;
        ws.detect(
            &Weights::colour_rule(),
            &frame,
            cfg,
            &mut SplitMix64::new(seed),
            None,
        )
    }

    #[test]
    fn workspace_size_is_as_documented() {
        assert_eq!(Workspace::BYTES, 163_040);
    }

    #[test]
    fn corridor_gives_a_confident_centred_line() {
        let data = corridor((180, 236), (60, 356), 3);
        let d = run(&data, &DetectorConfig::DEFAULT, 7).unwrap();
        assert!(d.is_confident(), "{d}");
        assert!(d.fitness.q16() > 60_000, "{d}");
        // True midline: x = 208 at every row.
        for c in d.line.cols_q6 {
            assert!((c - 208 * 64).abs() <= 4 * 64, "{d}");
        }
        assert!(d.line.angle_deg().abs() < 1.5, "{d}");
    }

    #[test]
    fn leaning_corridor_gives_a_leaning_line() {
        // Midline from x=150 at the bottom to x=260 at the top: leans right.
        let data = corridor((235, 285), (60, 240), 4);
        let d = run(&data, &DetectorConfig::DEFAULT, 1).unwrap();
        assert!(d.is_confident(), "{d}");
        let truth = [260.0f32, 223.33, 186.67, 150.0];
        for (c, t) in d.line.cols_q6.iter().zip(truth) {
            assert!((*c as f32 / 64.0 - t).abs() < 5.0, "{d}");
        }
        assert!(d.line.angle_deg() > 20.0, "{d}");
    }

    #[test]
    fn a_corridor_missing_one_side_has_no_default_line() {
        // The right column is gone (a gap in the row): soil to the border.
        let data = corridor((180, 500), (60, 700), 5);
        let d = run(&data, &DetectorConfig::DEFAULT, 3).unwrap();
        assert_eq!(d.no_line, Some(NoLine::OneEdge), "{d}");
        assert_eq!(d.confidence, 0, "{d}");
        assert!(d.evidence.edge_inliers[0] > 100 && d.evidence.edge_inliers[1] == 0);
        // The paper reads the octagon whatever it spans.
        let p = run(&data, &DetectorConfig::PAPER, 3).unwrap();
        assert_ne!(p.no_line, Some(NoLine::OneEdge), "{p}");
    }

    #[test]
    fn a_wide_far_end_is_not_a_corridor() {
        // Edges 100 and 300 px apart at the top: a gap shows the next row.
        let data = corridor((100, 300), (0, 400), 6);
        let d = run(&data, &DetectorConfig::DEFAULT, 2).unwrap();
        assert_eq!(d.no_line, Some(NoLine::Implausible), "{d}");
        let ok = run(
            &corridor((170, 246), (20, 396), 6),
            &DetectorConfig::DEFAULT,
            2,
        )
        .unwrap();
        assert!(ok.is_confident(), "{ok}");
    }

    #[test]
    fn a_centre_outside_the_image_is_not_a_line() {
        // The left edge leaves the image a quarter of the way down; its
        // extrapolation puts the centre left of column 0 at the bottom.
        let data = corridor((100, 160), (-260, 20), 4);
        let d = run(&data, &DetectorConfig::DEFAULT, 2).unwrap();
        assert_eq!(d.no_line, Some(NoLine::Implausible), "{d}");
        assert!(!d.line.is_inside(WIDTH), "{d}");
    }

    #[test]
    fn a_closed_top_chord_is_still_a_corridor() {
        let g = crate::Geometry::DEFAULT;
        let open = Octagon::from_px([200, 216, 260, 300, 356, 60, 100, 150]);
        let apex = Octagon::from_px([212, 204, 260, 300, 356, 60, 100, 150]);
        let crossed_far = Octagon::from_px([330, 100, 260, 300, 356, 60, 100, 150]);
        let pinched_low = Octagon::from_px([200, 216, 260, 300, 100, 300, 100, 150]);
        assert!(is_corridor(&open, g));
        assert!(is_corridor(&apex, g));
        assert!(!apex.is_plausible(g));
        assert!(!is_corridor(&crossed_far, g));
        assert!(!is_corridor(&pinched_low, g));
    }

    #[test]
    fn same_seed_same_detection() {
        let data = corridor((180, 236), (60, 356), 5);
        let a = run(&data, &DetectorConfig::DEFAULT, 11).unwrap();
        let b = run(&data, &DetectorConfig::DEFAULT, 11).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn frames_without_a_corridor_give_no_line() {
        let n = WIDTH * HEIGHT * 3;
        let grey = std::vec![128u8; n];
        let black = std::vec![0u8; n];
        let white = std::vec![255u8; n];
        let green: Vec<u8> = (0..n).map(|i| [40, 120, 30][i % 3]).collect();
        let soil: Vec<u8> = (0..n).map(|i| [160, 140, 110][i % 3]).collect();
        let mut rng = SplitMix64::new(9);
        let noise: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
        for (name, data) in [
            ("grey", &grey),
            ("black", &black),
            ("white", &white),
            ("all plant", &green),
            ("all soil", &soil),
            ("noise", &noise),
        ] {
            for cfg in [DetectorConfig::DEFAULT, DetectorConfig::PAPER] {
                let d = run(data, &cfg, 2).unwrap();
                assert!(!d.is_confident(), "{name}: {d}");
                assert_eq!(d.confidence, 0, "{name}: {d}");
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let data = corridor((180, 236), (60, 356), 3);
        assert!(matches!(
            FrameView::new(&data[..1000], WIDTH, HEIGHT),
            Err(Error::BufferTooSmall { .. })
        ));
        let mut cfg = DetectorConfig::DEFAULT;
        cfg.closing_radius = 200;
        assert!(matches!(run(&data, &cfg, 1), Err(Error::BadConfig(_))));
        let mut cfg = DetectorConfig::DEFAULT;
        cfg.ga.population = 0;
        assert!(matches!(run(&data, &cfg, 1), Err(Error::BadConfig(_))));
        cfg = DetectorConfig::DEFAULT;
        cfg.min_fitness_q16 = 70_000;
        assert!(matches!(run(&data, &cfg, 1), Err(Error::BadConfig(_))));
    }

    #[test]
    fn other_geometries_work() {
        let mut ws = std::boxed::Box::new(Workspace::new());
        for (w, h) in [(320usize, 240usize), (64, 32), (8, 4), (1024, 84)] {
            let data: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect();
            let frame = FrameView::new(&data, w, h).unwrap();
            let r = ws.detect(
                &Weights::colour_rule(),
                &frame,
                &DetectorConfig::DEFAULT,
                &mut SplitMix64::new(1),
                None,
            );
            assert!(r.is_ok(), "{w}x{h}: {r:?}");
        }
    }
}
