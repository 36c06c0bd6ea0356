//! `rail locus FILE [--range LO..HI] [--points N] [--svg F] [--csv F] [--json]`: root loci over
//! the forward speed with mode tracking (roots matched between speeds by eigenvector
//! similarity), and `h_max` against speed.

use rail_runtime::locus::{LocusOptions, root_locus};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Speed range LO..HI, m/s (default: the speed parameter's bounds, else 1..150).
    #[arg(long, value_parser = analysis::parse_range)]
    pub range: Option<(f64, f64)>,
    /// Number of speeds.
    #[arg(long, default_value_t = 200)]
    pub points: usize,
    /// Write an SVG plot (root locus coloured by speed; h_max against speed).
    #[arg(long)]
    pub svg: Option<std::path::PathBuf>,
    /// Write the branches as CSV.
    #[arg(long)]
    pub csv: Option<std::path::PathBuf>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let mut loaded = analysis::load_any(&args.model, None)?;
    if loaded.ir.speed.is_none() {
        return Err(Failure::BadInput(format!("error: model `{}` declares no forward speed", loaded.ir.name)));
    }
    let opts = LocusOptions { range: analysis::speed_range(&loaded.ir, args.range), points: args.points.max(2) };
    let locus = root_locus(&mut loaded.model, &opts).map_err(analysis::analysis_failure)?;
    let write = |path: &std::path::Path, text: &str| {
        std::fs::write(path, text).map_err(|e| Failure::Analysis(format!("cannot write {}: {e}", path.display())))
    };
    if let Some(path) = &args.svg {
        write(path, &locus.to_svg().map_err(analysis::analysis_failure)?)?;
    }
    if let Some(path) = &args.csv {
        write(path, &locus.to_csv())?;
    }
    if args.model.json {
        return analysis::print_json(&locus);
    }
    let (lo, hi) = (locus.speeds[0], locus.speeds[locus.speeds.len() - 1]);
    let worst = locus.h_max.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    analysis::write_stdout(&format!(
        "{}: root locus of {} branches over {} speeds, {lo}..{hi} {}\nlargest h_max over the range: {worst:.6} 1/s\n",
        loaded.ir.name,
        locus.branches.len(),
        locus.speeds.len(),
        locus.unit
    ))
}
