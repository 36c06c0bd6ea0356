//! `rail reduce FILE --keep N [--speed V] [--set NAME=VALUE]... [--json]`: order reduction by
//! elimination of the fast-damping solutions (seed stability-of-locomotives-and-cars): the
//! modal transformation of the linear equations at speed V keeps the N real dimensions of the
//! roots nearest the imaginary axis (complex pairs whole) and drops the rest; printed are the
//! kept roots with their dominant coordinates and how fast the slowest dropped solution decays.
//! The reduced nonlinear model `ż = Wᵀ f(V z)` is `rail_runtime::reduce::Reduced`.
//! JSON: `{"speed", "full_order", "reduced_order", "kept": [{"re", "im", "freq_hz",
//! "damping_ratio", "mode"}], "dropped_max_re", "dropped_damping_ratio",
//! "dropped_min_damping_ratio"}`.

use rail_runtime::reduce::{modal_basis, reduction_report};
use rail_runtime::{LinearExt, Model};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Order of the reduced system (real dimensions; a complex pair counts 2).
    #[arg(long)]
    pub keep: usize,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load(&args.model, args.speed)?;
    let model = &loaded.model;
    let order = 2 * model.n_coords();
    if args.keep == 0 || args.keep > order {
        return Err(Failure::BadInput(format!(
            "error: `--keep {}`: model `{}` has order {order} (2 × {} coordinates); keep 1..={order}\n",
            args.keep,
            model.name(),
            model.n_coords()
        )));
    }
    let basis = modal_basis(&model.linear(), args.keep).map_err(|e| match e {
        rail_runtime::eigen::AnalysisError::BadInput(msg) => Failure::BadInput(format!("error: {msg}\n")),
        e => analysis::analysis_failure(e.at_speed(model.speed())),
    })?;
    let report = reduction_report(&basis, &model.coord_names(), model.speed());
    analysis::print(&report, args.model.json)
}
