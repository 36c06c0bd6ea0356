//! `rail subsystems FILE [--speed V] [--json]`: the independent subsystems of the linear
//! equations (blocks of the coupling pattern of M, B, C found by permutation) and, where the
//! model declares mirror pairs, the symmetric and antisymmetric parts (seed 1, x = S y); the
//! parts' eigenvalues together are the whole system's.

use rail_runtime::subsystems::{MirrorPair, subsystems};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, args.speed)?;
    let pairs: Vec<MirrorPair> = loaded
        .ir
        .mirror
        .iter()
        .map(|p| MirrorPair { a: p.a.index(), b: p.b.index(), sign: f64::from(p.sign) })
        .collect();
    let mirror = (!pairs.is_empty()).then_some(pairs.as_slice());
    let report = subsystems(&loaded.model, mirror).map_err(analysis::analysis_failure)?;
    analysis::print(&report, args.model.json)
}
