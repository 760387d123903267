//! The `goji` command line: one module per subcommand, each a thin layer over the library.

pub mod dataset;
pub mod detect;
pub mod eval;
pub mod sim;
pub mod sweep;
pub mod train;

use clap::{Parser, Subcommand};

/// goji-nav: navigation-line detection for goji rows, and its simulator.
#[derive(Debug, Parser)]
#[command(name = "goji", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands (train, eval, detect, sim, sweep join here later).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Export labelled synthetic frames (DIR/NNNN.png, .mask.png, .line.json, .pose.json).
    Dataset(dataset::Args),
    /// Train the 27-27-1 net on a labelled dataset, quantise, report float vs fixed-point precision.
    Train(train::Args),
    /// Run the whole pipeline on a labelled dataset: the paper's metrics and per-stage timings.
    Eval(eval::Args),
    /// Detect the navigation line in image files; overlays and JSON.
    Detect(detect::Args),
    /// Closed-loop row following in simulation: one seeded scenario, a summary or `--json`.
    Sim(sim::Args),
    /// Closed-loop runs over presets × seeds × speeds in parallel: a table and JSON.
    Sweep(sweep::Args),
}

/// Runs the parsed command; errors are printed by `main`.
pub fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Dataset(a) => Ok(dataset::run(a)?),
        Command::Train(a) => Ok(train::run(a)?),
        Command::Eval(a) => Ok(eval::run(a)?),
        Command::Detect(a) => Ok(detect::run(a)?),
        Command::Sim(a) => sim::run(a),
        Command::Sweep(a) => sweep::run(a),
    }
}
