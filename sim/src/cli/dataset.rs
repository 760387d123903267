//! `goji dataset DIR`: export labelled synthetic frames.

use goji_sim::SimError;
use goji_sim::dataset::{CategoryChoice, DatasetSpec, write_dataset};
use goji_sim::garden::Season;
use goji_sim::lighting::Category;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Options of `goji dataset`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing).
    pub dir: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 16)]
    pub n: usize,
    /// Master seed: same seed, same files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Lighting category: 1 (low sun), 2 (bright), 3 (dappled shadows), 4 (cloudy) or mixed.
    #[arg(long, default_value = "mixed")]
    pub category: String,
    /// Season: summer or winter.
    #[arg(long, default_value = "summer")]
    pub season: String,
    /// The paper's split: 120 frames, 30 per category; 1–100 train, 101–120 test (split.json).
    #[arg(long)]
    pub paper_split: bool,
    /// Frames rendered in parallel (the files are identical for any value).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Pass the RGB frames through JPEG at this quality (1–100), like a phone camera.
    #[arg(long)]
    pub jpeg: Option<u8>,
}

/// Parses the options, exports, reports.
pub fn run(a: Args) -> Result<(), SimError> {
    let category = match a.category.as_str() {
        "mixed" => CategoryChoice::Mixed,
        s => CategoryChoice::One(Category::from_number(s.parse::<u8>().map_err(|_| {
            SimError::spec(
                "category",
                format!("must be 1, 2, 3, 4 or mixed, got {s:?}"),
            )
        })?)?),
    };
    let season = match a.season.as_str() {
        "summer" => Season::Summer,
        "winter" => Season::Winter,
        s => {
            return Err(SimError::spec(
                "season",
                format!("must be summer or winter, got {s:?}"),
            ));
        }
    };
    let spec = DatasetSpec {
        n: a.n,
        seed: a.seed,
        category,
        season,
        paper_split: a.paper_split,
        threads: a.threads,
        jpeg_quality: a.jpeg,
        ..DatasetSpec::default()
    };
    let total = if spec.paper_split { 120 } else { spec.n };
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let n = write_dataset(&a.dir, &spec, &|| bar.inc(1))?;
    bar.finish_and_clear();
    println!("wrote {n} frames to {}", a.dir.display());
    Ok(())
}
