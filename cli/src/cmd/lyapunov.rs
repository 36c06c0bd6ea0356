//! `rail lyapunov FILE [--speed V] [--clearance NAME=DELTA] [--json]`: the force structure
//! (D, G, K, N and what Kelvin–Tait–Chetaev says of it), the solution P of the Lyapunov
//! equation AᵀP + PA = −I, Verbitskii's sufficient condition (seed
//! wheelset-lyapunov-stability), and with `--clearance` the largest level set of xᵀPx inside
//! |q_NAME| ≤ δ (an estimate of the domain of attraction inside the flange clearance).

use rail_runtime::Model;
use rail_runtime::lyapunov::{LyapunovOptions, lyapunov_analysis};

use crate::analysis::{self, ModelArgs};
use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Coordinate and clearance (SI) for the domain-of-attraction estimate, e.g. `y=0.01`.
    #[arg(long, value_name = "NAME=DELTA", value_parser = common::parse_set)]
    pub clearance: Option<(String, f64)>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, args.speed)?;
    let clearance = match &args.clearance {
        None => None,
        Some((name, delta)) => {
            let i = loaded.model.coord_index(name).ok_or_else(|| {
                Failure::BadInput(format!(
                    "error: `--clearance {name}=...`: no coordinate `{name}`\n  help: the coordinates are {}",
                    loaded.model.coord_names().join(", ")
                ))
            })?;
            if *delta <= 0.0 {
                return Err(Failure::BadInput(format!(
                    "error: `--clearance`: the clearance must be positive, got {delta}"
                )));
            }
            Some((i, *delta))
        }
    };
    let opts = LyapunovOptions { q: None, clearance };
    let report = lyapunov_analysis(&loaded.model, &opts).map_err(analysis::analysis_failure)?;
    analysis::print(&report, args.model.json)
}
