//! `rail`: the command-line tool. One module per subcommand under `cmd/`; shared plumbing
//! (loading a model, `--set`, exit codes) in `common`.
//!
//! Exit codes (DESIGN.md "CLI contract"): 0 success, 1 analysis failure, 2 bad input.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod analysis;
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
    /// Print the derived equations of motion, grouped by force kind (text or LaTeX).
    Equations(cmd::equations::Args),
    /// Print the linear matrices M, B, C and their force structure D, G, K, N.
    Linear(cmd::linear::Args),
    /// Eigenvalues with frequency, damping ratio and mode shapes; the stability margin.
    Eig(cmd::eig::Args),
    /// The critical (hunting) speed: every loss and regain of stability over a speed range.
    Critical(cmd::critical::Args),
    /// Root loci over the forward speed with mode tracking (JSON, CSV, SVG).
    Locus(cmd::locus::Args),
    /// Eigenvalue sensitivities to every parameter.
    Sensitivity(cmd::sensitivity::Args),
    /// Independent subsystems and the mirror-symmetric split.
    Subsystems(cmd::subsystems::Args),
    /// Force structure, Lyapunov function, Verbitskii condition, domain of attraction.
    Lyapunov(cmd::lyapunov::Args),
    /// Integrate the nonlinear equations of motion from initial displacements (CSV, SVG, JSON).
    Simulate(cmd::simulate::Args),
    /// Optimise suspension parameters for the stability margin, critical speed or robustness.
    Optimize(cmd::optimize::Args),
    /// Floquet multipliers of a model with periodic (load) inputs; the periodic critical speed.
    Floquet(cmd::floquet::Args),
    /// The limit cycle (hunting) at one speed: amplitude, period, Floquet multipliers.
    LimitCycle(cmd::limit_cycle::Args),
    /// Limit cycles against speed: bifurcation diagram, nonlinear critical speed, speed ramp.
    Bifurcation(cmd::bifurcation::Args),
    /// Order reduction: keep the roots nearest the imaginary axis, drop the fast-damping ones.
    Reduce(cmd::reduce::Args),
    /// Emit the generated Rust module of a model (what build.rs writes).
    Gen(cmd::r#gen::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Equations(args) => cmd::equations::run(args),
        Command::Linear(args) => cmd::linear::run(args),
        Command::Eig(args) => cmd::eig::run(args),
        Command::Critical(args) => cmd::critical::run(args),
        Command::Locus(args) => cmd::locus::run(args),
        Command::Sensitivity(args) => cmd::sensitivity::run(args),
        Command::Subsystems(args) => cmd::subsystems::run(args),
        Command::Lyapunov(args) => cmd::lyapunov::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Optimize(args) => cmd::optimize::run(args),
        Command::Floquet(args) => cmd::floquet::run(args),
        Command::LimitCycle(args) => cmd::limit_cycle::run(args),
        Command::Bifurcation(args) => cmd::bifurcation::run(args),
        Command::Reduce(args) => cmd::reduce::run(args),
        Command::Gen(args) => cmd::r#gen::run(args),
    };
    common::finish(result)
}
