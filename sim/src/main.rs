//! The `goji` binary: parse, dispatch, print errors, exit non-zero on failure.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("goji: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
