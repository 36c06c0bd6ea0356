//! Shared plumbing of the analysis commands (`eig`, `critical`, `locus`, `sensitivity`,
//! `subsystems`, `lyapunov`): load, derive, compile to the interpreted tape, apply `--set`.

use rail_runtime::Model;
use rail_runtime::eigen::AnalysisError;
use rail_runtime::tape::TapeModel;

use crate::common::{self, Failure};

/// The arguments every analysis command takes.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Model file.
    pub file: std::path::PathBuf,
    /// Override a parameter, SI units (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = common::parse_set)]
    pub set: Vec<(String, f64)>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A model ready for analysis, with the IR it came from.
#[derive(Debug)]
pub struct Loaded {
    pub ir: rail_dsl::ir::Model,
    pub model: TapeModel,
}

/// Loads, validates, derives and compiles the model, then applies `--set` and `speed`.
pub fn load(args: &ModelArgs, speed: Option<f64>) -> Result<Loaded, Failure> {
    let loaded = common::load_model(&args.file)?;
    let ir = loaded.model;
    let values = common::parameter_values(&ir, &args.set, speed)?;
    let mut model = rail_codegen::tape_model(&ir).map_err(|diags| {
        let sources: Vec<(String, String)> = ir.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
        Failure::BadInput(rail_dsl::diag::render(&diags, &sources, common::stderr_color()))
    })?;
    for (i, v) in values.iter().enumerate() {
        model.set_param(i, *v);
    }
    Ok(Loaded { ir, model })
}

/// Parses `LO..HI` (m/s).
pub fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = s.split_once("..").ok_or_else(|| format!("expected LO..HI, found `{s}`"))?;
    let num = |t: &str| t.trim().parse::<f64>().map_err(|_| format!("`{}` is not a number", t.trim()));
    let (lo, hi) = (num(lo)?, num(hi)?);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!("`{s}`: need finite LO < HI"));
    }
    Ok((lo, hi))
}

/// A failed analysis: exit 1 with the reason (which carries the speed and the numbers).
pub fn analysis_failure(e: AnalysisError) -> Failure {
    Failure::Analysis(e.to_string())
}

/// Prints `value` as one JSON object (pretty, deterministic field order) or its text form.
pub fn print<T: serde::Serialize + std::fmt::Display>(value: &T, json: bool) -> Result<(), Failure> {
    if json {
        return print_json(value);
    }
    write_stdout(&format!("{value}\n"))
}

/// The speed range for scans: `--range`, else the speed parameter's bounds, else the default.
pub fn speed_range(ir: &rail_dsl::ir::Model, range: Option<(f64, f64)>) -> Option<(f64, f64)> {
    range.or_else(|| ir.speed.and_then(|p| ir.params[p.index()].bounds))
}

/// Prints `value` as one JSON object.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<(), Failure> {
    let s = serde_json::to_string_pretty(value)
        .map_err(|e| Failure::Analysis(format!("could not serialise the result: {e}")))?;
    write_stdout(&format!("{s}\n"))
}

/// Writes to stdout; a closed pipe (`rail ... | head`) ends the output quietly instead of
/// panicking like `println!` does.
pub fn write_stdout(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Failure::Analysis(format!("cannot write to stdout: {e}"))),
    }
}
