//! Shared plumbing of the analysis commands (`eig`, `critical`, `locus`, `sensitivity`,
//! `subsystems`, `lyapunov`, `simulate`, ...): load, derive, compile to the interpreted tape
//! (or take the compiled model of `--builtin NAME`), apply `--set`.

use std::path::PathBuf;

use rail_runtime::eigen::AnalysisError;
use rail_runtime::model::MassStructure;
use rail_runtime::tape::TapeModel;
use rail_runtime::{Linear, Model, SecondOrder};

use crate::common::{self, Failure};

/// The arguments every analysis command takes.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Model file (or `--builtin NAME`).
    #[arg(required_unless_present = "builtin", conflicts_with = "builtin")]
    pub file: Option<PathBuf>,
    /// Run on a model compiled into rail (one of models/*.rail) instead of interpreting a file.
    #[arg(long, value_name = "NAME")]
    pub builtin: Option<String>,
    /// Override a parameter, SI units (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = common::parse_set)]
    pub set: Vec<(String, f64)>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A model ready for analysis, with the IR it came from: the tape ([`load`]) or, with
/// `--builtin`, the compiled model ([`load_any`]).
#[derive(Debug)]
pub struct Loaded<M = TapeModel> {
    pub ir: rail_dsl::ir::Model,
    pub model: M,
}

/// The model an analysis runs on: a file through the interpreted tape, or a compiled model of
/// rail-models (`--builtin`). Both implement the runtime traits and give the same numbers
/// (tests/tests/generated_backends.rs).
#[derive(Clone, Debug)]
pub enum AnyModel {
    Tape(Box<TapeModel>),
    Builtin(Box<dyn rail_models::Builtin>),
}

/// Forwards a method of the runtime traits to whichever model is inside.
macro_rules! forward {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            AnyModel::Tape($m) => $e,
            AnyModel::Builtin($m) => $e,
        }
    };
}

impl Model for AnyModel {
    fn name(&self) -> &str {
        forward!(self, m => m.name())
    }
    fn n_coords(&self) -> usize {
        forward!(self, m => m.n_coords())
    }
    fn coord_name(&self, i: usize) -> &str {
        forward!(self, m => m.coord_name(i))
    }
    fn coord_unit(&self, i: usize) -> &str {
        forward!(self, m => m.coord_unit(i))
    }
    fn n_params(&self) -> usize {
        forward!(self, m => m.n_params())
    }
    fn param_name(&self, i: usize) -> &str {
        forward!(self, m => m.param_name(i))
    }
    fn param_unit(&self, i: usize) -> &str {
        forward!(self, m => m.param_unit(i))
    }
    fn param(&self, i: usize) -> f64 {
        forward!(self, m => m.param(i))
    }
    fn set_param(&mut self, i: usize, value: f64) {
        forward!(self, m => m.set_param(i, value))
    }
    fn speed_index(&self) -> Option<usize> {
        forward!(self, m => m.speed_index())
    }
    fn param_bounds(&self, i: usize) -> Option<(f64, f64)> {
        forward!(self, m => m.param_bounds(i))
    }
}

impl SecondOrder for AnyModel {
    fn mass_into(&self, t: f64, q: &[f64], mass: &mut [f64]) {
        forward!(self, m => m.mass_into(t, q, mass))
    }
    fn forcing_into(&self, t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
        forward!(self, m => m.forcing_into(t, q, qd, h))
    }
    fn mass_structure(&self) -> MassStructure {
        forward!(self, m => m.mass_structure())
    }
    fn accelerations_into(&self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> bool {
        forward!(self, m => m.accelerations_into(t, q, qd, qdd))
    }
}

impl Linear for AnyModel {
    fn linear_into(&self, mass: &mut [f64], b: &mut [f64], c: &mut [f64]) {
        forward!(self, m => m.linear_into(mass, b, c))
    }
    fn linear_param_derivative_into(&self, p: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
        forward!(self, m => m.linear_param_derivative_into(p, dm, db, dc))
    }
}

/// Loads, validates, derives and compiles the model to the tape, then applies `--set` and
/// `speed`. With `--builtin NAME` the tape is compiled from the bundled model's file; commands
/// that can run on compiled code take [`load_any`] instead.
pub fn load(args: &ModelArgs, speed: Option<f64>) -> Result<Loaded, Failure> {
    let ir = match &args.builtin {
        Some(name) => builtin_ir(name)?.0,
        None => {
            let file = args
                .file
                .as_ref()
                .ok_or_else(|| Failure::BadInput("error: give a model FILE or `--builtin NAME`".into()))?;
            common::load_model(file)?.model
        }
    };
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

/// As [`load`], but `--builtin NAME` runs on the compiled model of rail-models (no tape).
pub fn load_any(args: &ModelArgs, speed: Option<f64>) -> Result<Loaded<AnyModel>, Failure> {
    let Some(name) = &args.builtin else {
        let Loaded { ir, model } = load(args, speed)?;
        return Ok(Loaded { ir, model: AnyModel::Tape(Box::new(model)) });
    };
    let (ir, mut model) = builtin_ir(name)?;
    let values = common::parameter_values(&ir, &args.set, speed)?;
    for (i, v) in values.iter().enumerate() {
        model.set_param(i, *v);
    }
    Ok(Loaded { ir, model: AnyModel::Builtin(model) })
}

/// The IR of a bundled model, read from the model file it was generated from (names, bounds,
/// mirror pairs), and the compiled model. A file changed since is refused: the compiled
/// equations would no longer be the file's.
fn builtin_ir(name: &str) -> Result<(rail_dsl::ir::Model, Box<dyn rail_models::Builtin>), Failure> {
    let (Some(model), Some((path, hash))) = (rail_models::builtin(name), rail_models::builtin_source(name)) else {
        return Err(Failure::BadInput(format!(
            "error: `--builtin {name}`: no such built-in model\n  help: the built-in models are {}",
            rail_models::builtin_names().join(", ")
        )));
    };
    let ir = common::load_model(std::path::Path::new(path))?.model;
    if rail_codegen::emit::source_hash(&ir) != hash {
        return Err(Failure::BadInput(format!(
            "error: `--builtin {name}`: `{path}` changed since rail was built, so the compiled model is out of date\n  help: rebuild rail, or pass the file itself"
        )));
    }
    Ok((ir, model))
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
