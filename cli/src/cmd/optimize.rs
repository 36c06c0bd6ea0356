//! `rail optimize FILE --params NAME,NAME... [--speed V | --speed-range LO..HI]
//! [--objective margin|critical-speed|robust] [--starts N] [--seed S] [--bounds NAME=LO..HI]...
//! [--json] [--write best.rail]`: choose suspension parameters in a box so that the degree of
//! stability `h_max` is greatest (seed stability-of-locomotives-and-cars), the critical speed
//! highest, or the robust penalty `K (h_max − ξ)² + S(α)` least; multi-start Nelder–Mead from
//! shifted Sobol points ([`rail_runtime::optimize`]).
//!
//! Bounds come from `param NAME = .. in LO .. HI` in the model, or `--bounds` (SI, wins).
//! `--write` saves a self-contained copy of the model (includes spliced in) with the optimised
//! values (and the `--set` overrides) written in SI with their unit, and a comment saying how
//! they were found; no date, so the same run writes the same bytes.

use std::io::IsTerminal;

use rail_dsl::ast;
use rail_dsl::ir::Dim;
use rail_runtime::Model;
use rail_runtime::optimize::{
    DEFAULT_BAND, Goal, Objective, OptimizeError, OptimizeReport, Problem, SearchOptions, SensitivitySpec, Speeds,
    optimize,
};
use rail_runtime::stability::CriticalOptions;

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectiveArg {
    /// Minimise h_max = max Re λ (at --speed, or the worst over --speed-range).
    Margin,
    /// Maximise the critical speed over --range.
    CriticalSpeed,
    /// Minimise K (h_max − ξ)² + S(α) (--reserve ξ, --penalty K, --sensitive, --band).
    Robust,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Parameters to optimise, comma-separated. A parameter whose default is derived from them
    /// (`param b = 2*a`) does not follow them during the search: it keeps its value at the start
    /// (and `--write` writes that value), so optimise or `--set` it explicitly.
    #[arg(long, value_delimiter = ',', required = true, value_name = "NAME,NAME...")]
    pub params: Vec<String>,
    /// Forward speed of the margin, m/s (default: the model's `speed` value).
    #[arg(long, conflicts_with = "speed_range")]
    pub speed: Option<f64>,
    /// The worst margin over a speed range LO..HI, m/s.
    #[arg(long, value_parser = analysis::parse_range, value_name = "LO..HI")]
    pub speed_range: Option<(f64, f64)>,
    /// Speeds sampled over --speed-range (both ends included).
    #[arg(long, default_value_t = 8)]
    pub speed_samples: usize,
    #[arg(long, value_enum, default_value_t = ObjectiveArg::Margin)]
    pub objective: ObjectiveArg,
    /// Range of the critical speed, m/s (default: the speed parameter's bounds, else 1..150).
    #[arg(long, value_parser = analysis::parse_range, value_name = "LO..HI")]
    pub range: Option<(f64, f64)>,
    /// Grid points of each critical-speed scan.
    #[arg(long, default_value_t = 30)]
    pub critical_samples: usize,
    /// Bounds of a parameter, SI (repeatable; overrides the model's `in LO .. HI`).
    #[arg(long = "bounds", value_name = "NAME=LO..HI", value_parser = parse_bounds)]
    pub bounds: Vec<(String, (f64, f64))>,
    /// Number of starts (the design as given, then shifted Sobol points).
    #[arg(long, default_value_t = 8)]
    pub starts: usize,
    /// Seed of the Sobol shift.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluation budget of each start.
    #[arg(long, default_value_t = 400)]
    pub max_evaluations: usize,
    /// Robust: the required reserve of stability ξ < 0, 1/s.
    #[arg(long, allow_hyphen_values = true)]
    pub reserve: Option<f64>,
    /// Robust: the penalty coefficient K, s (so that K (h_max − ξ)² is in 1/s like S).
    #[arg(long, default_value_t = 100.0)]
    pub penalty: f64,
    /// S(α): near-critical roots are those within ε of h_max, 1/s.
    #[arg(long, default_value_t = DEFAULT_BAND)]
    pub band: f64,
    /// S(α): the parameters whose drift matters, NAME or NAME=WEIGHT, comma-separated
    /// (default: the optimised ones; default weight: the parameter's value, so that the terms
    /// are changes of Re λ per unit relative change).
    #[arg(long, value_delimiter = ',', value_name = "NAME[=WEIGHT],...")]
    pub sensitive: Vec<String>,
    /// Write a copy of the model with the optimised values to this file.
    #[arg(long, value_name = "FILE")]
    pub write: Option<std::path::PathBuf>,
}

/// Parses `NAME=LO..HI`.
fn parse_bounds(s: &str) -> Result<(String, (f64, f64)), String> {
    let (name, range) = s.split_once('=').ok_or_else(|| format!("expected NAME=LO..HI, found `{s}`"))?;
    Ok((name.trim().to_string(), analysis::parse_range(range)?))
}

fn bad(msg: String) -> Failure {
    Failure::BadInput(format!("error: {msg}"))
}

fn failure(e: OptimizeError) -> Failure {
    match e {
        OptimizeError::Initial(_) | OptimizeError::NoFeasiblePoint { .. } | OptimizeError::Final(_) => {
            Failure::Analysis(e.to_string())
        }
        _ => bad(e.to_string()),
    }
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, None)?;
    let model = &loaded.model;
    let ir = &loaded.ir;
    if args.objective == ObjectiveArg::CriticalSpeed && ir.speed.is_none() {
        return Err(bad(format!("model `{}` declares no forward speed: there is no critical speed to raise", ir.name)));
    }
    if (args.speed.is_some() || args.speed_range.is_some()) && ir.speed.is_none() {
        return Err(bad(format!("`--speed`: model `{}` declares no forward speed (`speed V = ...`)", ir.name)));
    }
    let speeds = match (args.speed, args.speed_range) {
        (_, Some((lo, hi))) => Speeds::Range { lo, hi, samples: args.speed_samples.max(2) },
        (Some(v), None) => Speeds::At(v),
        (None, None) => Speeds::At(model.speed()),
    };
    let critical = CriticalOptions {
        range: analysis::speed_range(ir, args.range),
        samples: args.critical_samples.max(2),
        rel_tol: 1e-6,
        ..CriticalOptions::default()
    };
    let names: Vec<&str> = args.params.iter().map(|s| s.trim()).filter(|s| !s.is_empty()).collect();
    if let Some(s) = ir.speed
        && names.contains(&ir.params[s.index()].name.as_str())
    {
        return Err(bad(format!(
            "`--params`: `{}` is the forward speed, an operating condition, not a design parameter",
            ir.params[s.index()].name
        )));
    }
    if let Some(unknown) = names.iter().find(|n| model.param_index(n).is_none()) {
        return Err(bad(format!(
            "`--params`: the model has no parameter `{unknown}`\n  help: its parameters are {}",
            model.param_names().join(", ")
        )));
    }
    let sensitivity = sensitivity_spec(model, &names, &args.sensitive, args.band)?;
    let goal = match args.objective {
        ObjectiveArg::Margin => Goal::Margin,
        ObjectiveArg::CriticalSpeed => Goal::CriticalSpeed,
        ObjectiveArg::Robust => {
            let reserve = args.reserve.ok_or_else(|| {
                bad("`--objective robust` needs `--reserve XI`, the required reserve of stability ξ < 0 (1/s)".into())
            })?;
            Goal::Robust { reserve, penalty: args.penalty }
        }
    };
    let objective = Objective { goal, speeds, critical, sensitivity };
    // The model's `in LO .. HI` from the IR (so that a compiled `--builtin` model gets them
    // too), then `--bounds`, which win.
    let mut overrides: Vec<(&str, (f64, f64))> =
        ir.params.iter().filter_map(|p| p.bounds.map(|b| (p.name.as_str(), b))).collect();
    overrides.extend(args.bounds.iter().map(|(n, b)| (n.as_str(), *b)));
    let problem = Problem::new(model, &names, &overrides, objective).map_err(failure)?;
    let start: Vec<f64> = (0..model.n_params()).map(|i| model.param(i)).collect();
    check_bounds(ir, &problem, &start, &args.bounds)?;
    let opts = SearchOptions {
        starts: args.starts.max(1),
        seed: args.seed,
        max_evaluations: args.max_evaluations.max(1),
        ..SearchOptions::default()
    };

    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(opts.starts as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template("optimising {bar:30} {pos}/{len} starts [{elapsed}]")
        {
            bar.set_style(style);
        }
        bar
    });
    let progress = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let result = optimize(model, &problem, &opts, &progress);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let report = result.map_err(failure)?;

    if let Some(path) = &args.write {
        let text = rewrite(ir, &report, &args, &start)?;
        std::fs::write(path, text).map_err(|e| Failure::Analysis(format!("cannot write `{}`: {e}", path.display())))?;
    }
    analysis::print(&report, args.model.json)
}

/// Bad input when an optimised parameter at an end of its box breaks a value condition of the
/// model (a mass not positive, an inertia not positive definite, ...: the conditions
/// [`rail_dsl::validate::check_param_values`] checks for `--set`), where the search would
/// evaluate NaN forces or a singular mass matrix. Each parameter is tried at its LO and at its
/// HI with every other parameter at the start values `start`; the message names the bounds
/// (`--bounds NAME=LO..HI`, or the model's `in LO .. HI`) and the broken condition at its line.
fn check_bounds(
    ir: &rail_dsl::ir::Model,
    problem: &Problem,
    start: &[f64],
    given: &[(String, (f64, f64))],
) -> Result<(), Failure> {
    let mut diagnostics = Vec::new();
    for (&p, box_) in problem.params.iter().zip(&problem.bounds) {
        let param = &ir.params[p];
        let name = &param.name;
        let (lo, hi) = (box_.lo, box_.hi);
        // `--bounds` wins over the model's (as in `Problem::new`): the last one of a name.
        let origin = if given.iter().any(|(n, _)| n == name) {
            format!("`--bounds {name}={lo}..{hi}`")
        } else {
            format!("the bounds `in {lo} .. {hi}` (SI) of `{name}` in the model")
        };
        for (end, v) in [("LO", lo), ("HI", hi)] {
            let mut values = start.to_vec();
            values[p] = v;
            for b in rail_dsl::validate::check_param_values(ir, &values) {
                let mut d = b.diagnostic;
                d.message = format!("{origin}: at {end}, {name} = {v}, {}", d.message);
                if !given.iter().any(|(n, _)| n == name)
                    && let Some(&span) = ir.spans.params.get(p)
                {
                    d = d.with_label(span, "bounds declared here");
                }
                d.help.get_or_insert_with(|| format!("narrow the bounds of `{name}` to values the model accepts"));
                diagnostics.push(d);
            }
        }
    }
    if diagnostics.is_empty() {
        return Ok(());
    }
    let sources: Vec<(String, String)> = ir.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
    Err(Failure::BadInput(rail_dsl::diag::render(&diagnostics, &sources, crate::common::stderr_color())))
}

/// The `--sensitive` list, or the optimised parameters, with their weights.
fn sensitivity_spec<T: Model + ?Sized>(
    model: &T,
    names: &[&str],
    sensitive: &[String],
    band: f64,
) -> Result<SensitivitySpec, Failure> {
    let items: Vec<String> = if sensitive.is_empty() {
        names.iter().map(|s| s.to_string()).collect()
    } else {
        sensitive.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()
    };
    let mut weights = Vec::with_capacity(items.len());
    for item in &items {
        let (name, weight) =
            match item.split_once('=') {
                Some((n, w)) => {
                    let w: f64 =
                        w.trim().parse().ok().filter(|w: &f64| w.is_finite()).ok_or_else(|| {
                            bad(format!("`--sensitive {item}`: `{}` is not a finite number", w.trim()))
                        })?;
                    (n.trim(), Some(w))
                }
                None => (item.as_str(), None),
            };
        let p = model.param_index(name).ok_or_else(|| {
            bad(format!(
                "`--sensitive`: model `{}` has no parameter `{name}`\n  help: its parameters are {}",
                model.name(),
                model.param_names().join(", ")
            ))
        })?;
        weights.push((p, weight.unwrap_or_else(|| model.param(p).abs())));
    }
    Ok(SensitivitySpec { band, weights })
}

/// A unit text for `dim` that the language reads back with factor exactly 1 (SI).
fn si_unit(dim: Dim) -> Option<String> {
    if dim == Dim::NONE {
        return Some(String::new());
    }
    let named = [
        (Dim::STIFFNESS, "N/m"),
        (Dim::DAMPING, "N*s/m"),
        (Dim::FORCE, "N"),
        (Dim::new(1, 2, -2), "N*m"),
        (Dim::new(1, 2, -1), "N*m*s"),
    ];
    let mut candidates: Vec<String> = named.iter().filter(|(d, _)| *d == dim).map(|(_, u)| u.to_string()).collect();
    candidates.push(dim.to_string());
    candidates.into_iter().find(|u| rail_dsl::units::parse_unit(u) == Some((1.0, dim)))
}

/// The number and unit as a `param` value: shortest round-trip decimal, SI unit.
fn si_value(value: f64, dim: Dim) -> Option<String> {
    let unit = si_unit(dim)?;
    // `{:?}` gives the shortest text that reads back to the same f64, with a decimal point
    // or exponent as the language accepts (`1e-5` → `1e-5`, `3.0` → `3.0`).
    let number = format!("{value:?}");
    Some(if unit.is_empty() { number } else { format!("{number} {unit}") })
}

/// The comment block at the top of the written file.
fn provenance(ir: &rail_dsl::ir::Model, report: &OptimizeReport, args: &Args) -> String {
    let mut lines = Vec::new();
    let what = match report.objective {
        "margin" => "minimise h_max".to_string(),
        "critical_speed" => "maximise the critical speed".to_string(),
        _ => format!(
            "robust, minimise K (h_max - xi)^2 + S with K = {:?}, xi = {:?} 1/s",
            report.penalty.unwrap_or(f64::NAN),
            report.reserve.unwrap_or(f64::NAN)
        ),
    };
    let at = match report.speeds {
        Speeds::At(v) => format!("at {v:?} m/s"),
        Speeds::Range { lo, hi, samples } => format!("worst over {lo:?}..{hi:?} m/s ({samples} speeds)"),
    };
    lines.push(format!("// Parameters optimised by `rail optimize` (objective: {what}; h_max {at})."));
    lines.push(format!(
        "// Multi-start Nelder-Mead from {} shifted Sobol starts, seed {}, {} evaluations; best start {}: {}.",
        report.starts.len(),
        report.seed,
        report.evaluations,
        report.best_start,
        report.stop
    ));
    for p in &report.parameters {
        let unit = ir.params.iter().find(|q| q.name == p.name).and_then(|q| si_unit(q.dim)).unwrap_or(p.unit.clone());
        lines.push(format!(
            "//   {} = {:?} {unit} (was {:?}, bounds {:?}..{:?})",
            p.name, p.best, p.initial, p.lo, p.hi
        ));
    }
    let cs = |v: Option<f64>| v.map_or_else(|| "none in range".to_string(), |v| format!("{v:.4} m/s"));
    lines.push(format!(
        "//   h_max {:.6} -> {:.6} 1/s; critical speed {} -> {}; S {:.6e} -> {:.6e} 1/s.",
        report.initial.h_max,
        report.best.h_max,
        cs(report.initial.critical_speed),
        cs(report.best.critical_speed),
        report.initial.sensitivity,
        report.best.sensitivity
    ));
    if !args.model.set.is_empty() {
        let sets: Vec<String> = args.model.set.iter().map(|(n, v)| format!("{n}={v:?}")).collect();
        lines.push(format!("//   with --set {} (written in below).", sets.join(" ")));
    }
    lines.push("// Includes are spliced in, so this file stands alone.".into());
    lines.join("\n") + "\n"
}

/// The model's source with every include spliced in, the optimised values and the `--set`
/// overrides (other than the speed) written in SI, and the provenance comment on top. A
/// derived parameter whose default uses an optimised one is written with its value `start`
/// (the search kept it there), so the file describes the vehicle that was optimised.
fn rewrite(ir: &rail_dsl::ir::Model, report: &OptimizeReport, args: &Args, start: &[f64]) -> Result<String, Failure> {
    let mut values: Vec<(String, f64)> = Vec::new();
    for (name, v) in &args.model.set {
        let is_speed = ir.speed.is_some_and(|s| ir.params[s.index()].name == *name);
        if !is_speed {
            values.push((name.clone(), *v));
        }
    }
    for p in &report.parameters {
        values.retain(|(n, _)| *n != p.name);
        values.push((p.name.clone(), p.best));
    }
    let optimised: Vec<usize> =
        report.parameters.iter().filter_map(|p| ir.param_id(&p.name).map(|id| id.index())).collect();
    for (i, p) in ir.params.iter().enumerate() {
        let follows = p.default.as_ref().is_some_and(|e| uses_any(e, &optimised));
        if follows && !p.is_speed && !values.iter().any(|(n, _)| *n == p.name) {
            values.push((p.name.clone(), start[i]));
        }
    }
    let mut next_file = 1;
    let body = splice(ir, 0, &values, &mut next_file)?;
    Ok(provenance(ir, report, args) + &body)
}

/// True when `e` mentions one of the parameters `params` (indices).
fn uses_any(e: &rail_dsl::ir::Expr, params: &[usize]) -> bool {
    use rail_dsl::ir::Expr;
    match e {
        Expr::Param(p) => params.contains(&p.index()),
        Expr::Num(_) | Expr::Const(_) | Expr::Coord(_) | Expr::Cyclic(_) | Expr::Time => false,
        Expr::Neg(a) | Expr::Call(_, a) => uses_any(a, params),
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
            uses_any(a, params) || uses_any(b, params)
        }
    }
}

/// File `file` with its edits; includes replaced by their (edited) text in the loader's order
/// (depth first, each include a new source in the order met).
fn splice(
    ir: &rail_dsl::ir::Model,
    file: usize,
    values: &[(String, f64)],
    next_file: &mut usize,
) -> Result<String, Failure> {
    let source = ir
        .sources
        .get(file)
        .ok_or_else(|| Failure::Analysis("`--write`: the model's include list is inconsistent".into()))?;
    let parsed = rail_dsl::parse(file as u32, &source.text)
        .map_err(|_| Failure::Analysis(format!("`--write`: `{}` no longer parses", source.path)))?;
    let mut edits: Vec<(usize, usize, String)> = Vec::new();
    for item in &parsed.items {
        match item {
            ast::Item::Param(p) => {
                if let Some((_, v)) = values.iter().find(|(n, _)| *n == p.name.name) {
                    let dim = ir.params.iter().find(|q| q.name == p.name.name).map_or(Dim::NONE, |q| q.dim);
                    let text = si_value(*v, dim).ok_or_else(|| {
                        Failure::Analysis(format!("`--write`: no SI unit text for `{}` ({dim})", p.name.name))
                    })?;
                    edits.push((p.value.span.start as usize, p.value.span.end as usize, text));
                }
            }
            ast::Item::Include(_, span) => {
                let k = *next_file;
                *next_file += 1;
                let text = splice(ir, k, values, next_file)?;
                let label = &ir.sources[k].path;
                let text = format!("// ---- from {label} ----\n{}\n// ---- end of {label} ----", text.trim_end());
                edits.push((span.start as usize, span.end as usize, text));
            }
            _ => {}
        }
    }
    let mut text = source.text.clone();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    for (start, end, replacement) in edits {
        text.replace_range(start..end, &replacement);
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_units_read_back_with_factor_one() {
        assert_eq!(si_unit(Dim::STIFFNESS).as_deref(), Some("N/m"));
        assert_eq!(si_unit(Dim::DAMPING).as_deref(), Some("N*s/m"));
        assert_eq!(si_unit(Dim::NONE).as_deref(), Some(""));
        assert_eq!(si_unit(Dim::INERTIA).as_deref(), Some("kg*m^2"));
        assert_eq!(si_value(3.5e6, Dim::STIFFNESS).as_deref(), Some("3500000.0 N/m"));
        assert_eq!(si_value(0.05, Dim::NONE).as_deref(), Some("0.05"));
    }

    #[test]
    fn bounds_argument() {
        assert_eq!(parse_bounds("kx=1e5..1e7"), Ok(("kx".into(), (1e5, 1e7))));
        assert!(parse_bounds("kx").is_err());
        assert!(parse_bounds("kx=5..1").is_err());
    }
}
