//! `rail critical FILE [--range LO..HI] [--samples N] [--set NAME=VALUE]... [--json]`: the
//! critical (hunting) speed — the lowest speed at which the undisturbed motion loses
//! stability — with every crossing of the stability boundary in the range, the critical mode,
//! its frequency and wavelength. `critical_speed` is null when stable over the whole range.

use rail_runtime::stability::{CriticalOptions, critical_speed};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Speed range LO..HI, m/s (default: the speed parameter's bounds, else 1..150).
    #[arg(long, value_parser = analysis::parse_range)]
    pub range: Option<(f64, f64)>,
    /// Grid points of the scan before refinement (default: the runtime's, 16; intervals whose
    /// trend predicts a crossing between samples are bisected).
    #[arg(long)]
    pub samples: Option<usize>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let mut loaded = analysis::load_any(&args.model, None)?;
    if loaded.ir.speed.is_none() {
        return Err(Failure::BadInput(format!(
            "error: model `{}` declares no forward speed (`speed V = ...`): there is no critical speed to find",
            loaded.ir.name
        )));
    }
    let defaults = CriticalOptions::default();
    let opts = CriticalOptions {
        range: analysis::speed_range(&loaded.ir, args.range),
        samples: args.samples.unwrap_or(defaults.samples).max(2),
        ..defaults
    };
    let report = critical_speed(&mut loaded.model, &opts).map_err(analysis::analysis_failure)?;
    analysis::print(&report, args.model.json)
}
