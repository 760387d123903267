//! The one detector call for the example frames, shared word for word by the
//! firmware, its `build.rs` (the host's expected results) and the host-side
//! bit-exact test: same weights, configuration, seed and (no) warm start, so
//! the platform is the only thing that differs.
//!
//! Expects a sibling module `scene` at the crate root.

use goji_core::pipeline::{Detection, DetectorConfig, Workspace};
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{Error, FrameView};

/// The hand-set colour-rule net: trained default weights do not exist yet.
pub static WEIGHTS: Weights = Weights::colour_rule();

/// The project's default pipeline.
pub const CONFIG: DetectorConfig = DetectorConfig::DEFAULT;

/// Runs the detector on the tightly packed 416×208 RGB frame `rgb`, which is
/// example frame `index` (the index picks the GA seed).
pub fn detect(ws: &mut Workspace, rgb: &[u8], index: usize) -> Result<Detection, Error> {
    let frame = FrameView::new(rgb, crate::scene::WIDTH, crate::scene::HEIGHT)?;
    let mut rng = SplitMix64::new(crate::scene::seed(index));
    ws.detect(&WEIGHTS, &frame, &CONFIG, &mut rng, None)
}
