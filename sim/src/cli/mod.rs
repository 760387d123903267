//! The `goji` command line: one module per subcommand, each a thin layer over the library.

pub mod dataset;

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
}

/// Runs the parsed command; errors are printed by `main`.
pub fn run(cli: Cli) -> Result<(), goji_sim::SimError> {
    match cli.command {
        Command::Dataset(a) => dataset::run(a),
    }
}
