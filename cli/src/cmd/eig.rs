//! `rail eig FILE [--speed V] [--shift ALPHA] [--set NAME=VALUE]... [--json]`: eigenvalues of the
//! linear equations with frequency, damping ratio and labelled mode shapes, and the stability
//! margin `h_max = max Re λ`. With `--shift α` the analysis is of the shifted system
//! `M, B + 2αM, C + αB + α²M` (seed stability-of-locomotives-and-cars), whose roots are λ − α.

use rail_runtime::eigen::eigen_report;
use rail_runtime::shift::shifted;
use rail_runtime::{LinearExt, Model};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Shift of roots α, 1/s: analyse `x = e^{αt} y`, roots λ − α.
    #[arg(long, allow_hyphen_values = true)]
    pub shift: Option<f64>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, args.speed)?;
    let model = &loaded.model;
    let mut lin = model.linear();
    if let Some(alpha) = args.shift {
        lin = shifted(&lin, alpha);
    }
    let report = eigen_report(&lin, &model.coord_names(), model.speed()).map_err(analysis::analysis_failure)?;
    analysis::print(&report, args.model.json)
}
