//! `rail`: the command-line tool. One module per subcommand under `cmd/`; shared plumbing
//! (loading a model, `--set`, exit codes) in `common`.
//!
//! Exit codes (DESIGN.md "CLI contract"): 0 success, 1 analysis failure, 2 bad input.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
mod common;

#[derive(Debug, Parser)]
#[command(name = "rail", version, about = "Equations of motion and stability of railway vehicles")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate model files and print a one-line summary of each (or the diagnostics).
    Check(cmd::check::Args),
    /// Print the linear matrices M, B, C and their force structure D, G, K, N.
    Linear(cmd::linear::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Linear(args) => cmd::linear::run(args),
    };
    common::finish(result)
}
