//! goji-core: the navigation-line detector of goji-nav.
//!
//! The pipeline follows the 2019 paper (see the project's `docs/PIPELINE.md`):
//! a 27-27-1 net on 3×3 RGB neighbourhoods → Otsu → closing + region
//! filtering → an octagon template fitted by a genetic algorithm → its
//! midline. Everything here is `no_std`, allocation-free, integer-only on the
//! hot path and deterministic, so a board and a PC give the same bytes.
#![no_std]
#![forbid(unsafe_code)]

pub mod error;
pub mod frame;
pub mod mask;

// Stage 1: segmentation.
pub mod exposure;
pub mod net;
pub mod otsu;
pub mod smooth;
pub mod weights;
// Stage 2: noise removal.
pub mod denoise;
pub mod label;
pub mod morph;
// Stage 3 and 4: template fit and navigation line.
pub mod edges;
pub mod ga;
pub mod line;
pub mod octagon;
pub mod refine;
pub mod rng;
// The whole detection.
pub mod pipeline;

pub use error::Error;
pub use frame::{FrameView, Geometry};
pub use mask::Mask;
pub use pipeline::{Detection, DetectorConfig, NoLine, Workspace};

/// Default image width: the paper's 416 columns.
pub const WIDTH: usize = 416;
/// Default image height: the paper's 208 rows.
pub const HEIGHT: usize = 208;
/// Largest pixel count any geometry may have (the default frame's).
pub const MAX_PIXELS: usize = WIDTH * HEIGHT;
/// Widest frame the fixed buffers accept.
pub const MAX_WIDTH: usize = 1024;
/// Tallest frame the fixed buffers accept (twice the default; per-row
/// tables of the soil index are sized by it).
pub const MAX_HEIGHT: usize = 416;
