//! `rail sensitivity FILE [--speed V] [--roots K] [--json]`: exact eigenvalue sensitivities
//! ∂λ/∂p of the least stable roots to every parameter, from left and right eigenvectors and
//! the symbolic ∂M/∂p, ∂B/∂p, ∂C/∂p.

use rail_runtime::sensitivity::{RootSelection, eigenvalue_sensitivities};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
    /// How many of the least stable roots (one of each conjugate pair).
    #[arg(long, default_value_t = 2)]
    pub roots: usize,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, args.speed)?;
    let report = eigenvalue_sensitivities(&loaded.model, RootSelection::LeastStable(args.roots.max(1)))
        .map_err(analysis::analysis_failure)?;
    analysis::print(&report, args.model.json)
}
