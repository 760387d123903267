//! Rerun recordings of simulator runs: the [`LoopObserver`] that feeds a [`goji_viz::Recorder`],
//! the conversions from the simulator's types (Rapier vectors, poses, garden) to goji-viz's
//! plain ones, and the `--rrd FILE` / `--connect [ADDR]` options the CLI commands share.
//!
//! Time: physics-step data (robot pose, cross-track, heading error, commands, events) sits on
//! `sim_time` only; camera-frame data (every `camera/…` stage, the robot camera, the driven
//! track, fitness, timings) on `frame` and `sim_time`. The recorder flushes every
//! [`goji_viz::DEFAULT_FLUSH_EVERY`] frames, so a killed run keeps all frames before the last
//! flush.
//!
//! Rerun itself (goji-viz, ~400 crates) is behind the `rerun` feature of goji-sim, off by default:
//! without it the flags still parse, and [`RecordArgs::check_available`] refuses them with an
//! error that says how to rebuild, so a recording is never silently skipped.

use std::path::PathBuf;

/// The recording options of `goji sim`, `goji detect` and `goji eval`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RecordArgs {
    /// Record a Rerun .rrd file of the run (every stage, world, metrics, events).
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Stream the recording to a running Rerun viewer (default rerun+http://127.0.0.1:9876/proxy;
    /// ADDR may be HOST:PORT or a full URL).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "")]
    pub connect: Option<String>,
    /// With --rrd/--connect on detect and eval: also record each frame's GA best fitness per
    /// generation (`ga/best_fitness` on the `ga_generation` timeline).
    #[arg(long)]
    pub rrd_ga: bool,
}

/// What a build without the `rerun` feature says to `--rrd`, `--connect` or `--rrd-ga`.
pub const NOT_BUILT: &str = "built without the rerun feature; rebuild with --features rerun \
     (cargo build -p goji-sim --features rerun)";

impl RecordArgs {
    /// Whether any recording option was given.
    pub fn requested(&self) -> bool {
        self.rrd.is_some() || self.connect.is_some() || self.rrd_ga
    }

    /// `Err(NOT_BUILT)` when a recording was asked for and this build cannot make one.
    pub fn check_available(&self) -> Result<(), String> {
        if self.requested() && !cfg!(feature = "rerun") {
            return Err(format!("{} given, but goji was {NOT_BUILT}", self.flags()));
        }
        Ok(())
    }

    fn flags(&self) -> String {
        let mut f = Vec::new();
        if self.rrd.is_some() {
            f.push("--rrd");
        }
        if self.connect.is_some() {
            f.push("--connect");
        }
        if self.rrd_ga {
            f.push("--rrd-ga");
        }
        f.join(" and ")
    }
}

#[cfg(feature = "rerun")]
mod viz;
#[cfg(feature = "rerun")]
pub use viz::*;
