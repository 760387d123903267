//! The one detector call for the example frames, shared word for word by the
//! firmware, its `build.rs` (the host's expected results) and the host-side
//! bit-exact test: same weights, configurations, seed and (no) warm start, so
//! the platform is the only thing that differs.
//!
//! Expects a sibling module `scene` at the crate root.

use goji_core::ga::{EarlyStop, GaConfig};
use goji_core::net::Subsample;
use goji_core::pipeline::{Detection, DetectorConfig, Workspace};
use goji_core::rng::SplitMix64;
use goji_core::weights::{self, Weights};
use goji_core::{Error, FrameView};

/// The trained default weights compiled into goji-core (parsed once, at
/// start-up: parsing checks the blob's CRC).
pub fn weights() -> Weights {
    weights::builtin()
}

/// The configurations every frame runs with: the project's default
/// pipeline (`full`); the same with the stride-2 net (`half`: a quarter of
/// the net's work, each sample fills its 2×2 block); and `fast`, the
/// stride-2 net plus the GA's suggested early stop (30 generations without
/// a 0.1 % IoU gain), the cheapest configuration for a board; and
/// `driving`, `DetectorConfig::DRIVING` (the far vertex from a quadratic
/// edge fit, as goji-sim's closed loop drives), so that its 128-bit
/// arithmetic is checked bit for bit on the board too.
pub const CONFIGS: [(&str, DetectorConfig); 4] = [
    ("full", DetectorConfig::DEFAULT),
    ("half", HALF),
    (
        "fast",
        DetectorConfig {
            ga: GaConfig {
                early_stop: Some(EarlyStop::SUGGESTED),
                ..HALF.ga
            },
            ..HALF
        },
    ),
    ("driving", DetectorConfig::DRIVING),
];

const HALF: DetectorConfig = DetectorConfig {
    subsample: Subsample::Half,
    ..DetectorConfig::DEFAULT
};

/// Runs the detector on the tightly packed 416×208 RGB frame `rgb`, which is
/// example frame `index` (the index picks the GA seed).
pub fn detect(
    ws: &mut Workspace,
    weights: &Weights,
    config: &DetectorConfig,
    rgb: &[u8],
    index: usize,
) -> Result<Detection, Error> {
    let frame = FrameView::new(rgb, crate::scene::WIDTH, crate::scene::HEIGHT)?;
    let mut rng = SplitMix64::new(crate::scene::seed(index));
    ws.detect(weights, &frame, config, &mut rng, None)
}
