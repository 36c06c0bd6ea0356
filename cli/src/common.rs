//! Plumbing shared by the subcommands.

use std::process::ExitCode;

/// Why a command failed; decides the exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad input (diagnostics already rendered into the message): exit 2.
    BadInput(String),
    /// The analysis failed (said why): exit 1.
    Analysis(String),
}

/// Prints the failure on stderr and maps it to the exit code of the CLI contract.
pub fn finish(result: Result<(), Failure>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadInput(msg)) => {
            eprint!("{msg}");
            if !msg.ends_with('\n') {
                eprintln!();
            }
            ExitCode::from(2)
        }
        Err(Failure::Analysis(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}

/// True when diagnostics on stderr may use colour: a terminal, and `NO_COLOR` unset.
pub fn stderr_color() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// Loads and validates a model file. Warnings are printed on stderr; errors become
/// `Failure::BadInput` with the rendered diagnostics (exit 2).
pub fn load_model(path: &std::path::Path) -> Result<rail_dsl::Loaded, Failure> {
    match rail_dsl::load(path) {
        Ok(loaded) => {
            if !loaded.warnings.is_empty() {
                let sources: Vec<(String, String)> =
                    loaded.model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
                eprint!("{}", rail_dsl::diag::render(&loaded.warnings, &sources, stderr_color()));
            }
            Ok(loaded)
        }
        Err(rejected) => {
            Err(Failure::BadInput(rail_dsl::diag::render(&rejected.diagnostics, &rejected.sources, stderr_color())))
        }
    }
}

/// Parses `NAME=VALUE` (VALUE in SI units) for `--set`.
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, found `{s}`"))?;
    let value: f64 =
        value.trim().parse().map_err(|_| format!("`{}` is not a number (give the value in SI units)", value.trim()))?;
    if !value.is_finite() {
        return Err(format!("`{s}`: the value must be finite"));
    }
    Ok((name.trim().to_string(), value))
}

/// The parameter values of a run: the `--set` overrides (the last of a name wins) and the
/// forward speed, when given, and every other parameter at its default, re-evaluated in
/// declaration order from the values above it ([`rail_dsl::ir::Model::param_values_from`]), so
/// that `param b = 2*a` follows `--set a=..` unless `b` is set itself. An unknown name is bad
/// input, and so are values that break a condition validation checked at the defaults (a mass
/// not positive, a relative load amplitude |a| ≥ 1, ...:
/// [`rail_dsl::validate::check_param_values`]), which would otherwise give NaN forces, and a
/// derived default that is no longer a finite number.
pub fn parameter_values(
    model: &rail_dsl::ir::Model,
    sets: &[(String, f64)],
    speed: Option<f64>,
) -> Result<Vec<f64>, Failure> {
    let mut given: Vec<Option<f64>> = vec![None; model.params.len()];
    for (name, value) in sets {
        match model.param_id(name) {
            Some(p) => given[p.index()] = Some(*value),
            None => {
                let known: Vec<&str> = model.params.iter().map(|p| p.name.as_str()).collect();
                return Err(Failure::BadInput(format!(
                    "error: `--set {name}=...`: model `{}` has no parameter `{name}`\n  help: its parameters are {}",
                    model.name,
                    known.join(", ")
                )));
            }
        }
    }
    if let Some(v) = speed {
        match model.speed {
            Some(p) => given[p.index()] = Some(v),
            None => {
                return Err(Failure::BadInput(format!(
                    "error: `--speed`: model `{}` declares no forward speed (`speed V = ...`)",
                    model.name
                )));
            }
        }
    }
    let values = model.param_values_from(&given);
    let roots = override_roots(model, &given);
    if let Some((i, p)) = model.params.iter().enumerate().find(|(i, _)| !values[*i].is_finite()) {
        let origins = origins(model, sets, speed, &roots[i]).join(", ");
        let origins = if origins.is_empty() { String::new() } else { format!("{origins}: ") };
        return Err(Failure::BadInput(format!(
            "error: {origins}the default of `{}` is not a finite number at these values, it is {}\n  help: set `{}` itself with `--set {}=VALUE`",
            p.name, values[i], p.name, p.name
        )));
    }
    check_values(model, sets, speed, &values, &roots)?;
    Ok(values)
}

/// For each parameter, the parameters whose overrides decide its value: itself when it is
/// given or a plain number, else (a derived default) the roots of the parameters its default
/// uses, so that a broken condition on `b = 2*a` names `--set a=..`. Declaration order, no
/// repeats.
fn override_roots(model: &rail_dsl::ir::Model, given: &[Option<f64>]) -> Vec<Vec<rail_dsl::ir::ParamId>> {
    use rail_dsl::ir::ParamId;
    let mut roots: Vec<Vec<ParamId>> = Vec::with_capacity(model.params.len());
    for (i, p) in model.params.iter().enumerate() {
        let mut own = vec![ParamId(i as u32)];
        if let (None, Some(default)) = (given[i], &p.default) {
            // A default uses only earlier parameters, whose roots are known.
            own.extend(default.params().iter().flat_map(|q| roots[q.index()].iter().copied()));
            own.sort();
            own.dedup();
        }
        roots.push(own);
    }
    roots
}

/// The overrides (`--set NAME=VALUE`, `--speed V`) of the parameters `params`, in order.
fn origins(
    model: &rail_dsl::ir::Model,
    sets: &[(String, f64)],
    speed: Option<f64>,
    params: &[rail_dsl::ir::ParamId],
) -> Vec<String> {
    let mut origins: Vec<String> = params
        .iter()
        .flat_map(|&p| {
            let name = &model.params[p.index()].name;
            // The last `--set` of a name wins (as applied above).
            let set = sets.iter().rev().find(|(n, _)| n == name).map(|(n, v)| format!("`--set {n}={v}`"));
            let spd = (model.speed == Some(p)).then_some(speed).flatten().map(|v| format!("`--speed {v}`"));
            set.into_iter().chain(spd)
        })
        .collect();
    origins.dedup();
    origins
}

/// Bad input when `values` break a value condition of the model; each diagnostic points at the
/// model line and names the overrides (`--set NAME=VALUE`, `--speed V`) of the parameters the
/// broken quantity depends on.
fn check_values(
    model: &rail_dsl::ir::Model,
    sets: &[(String, f64)],
    speed: Option<f64>,
    values: &[f64],
    roots: &[Vec<rail_dsl::ir::ParamId>],
) -> Result<(), Failure> {
    let broken = rail_dsl::validate::check_param_values(model, values);
    if broken.is_empty() {
        return Ok(());
    }
    let diagnostics: Vec<rail_dsl::diag::Diagnostic> = broken
        .into_iter()
        .map(|b| {
            let mut params: Vec<rail_dsl::ir::ParamId> =
                b.params.iter().flat_map(|p| roots[p.index()].iter().copied()).collect();
            params.sort();
            params.dedup();
            let origins = origins(model, sets, speed, &params);
            let mut d = b.diagnostic;
            if !origins.is_empty() {
                d.message = format!("{}: {}", origins.join(", "), d.message);
            }
            d
        })
        .collect();
    let sources: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
    Err(Failure::BadInput(rail_dsl::diag::render(&diagnostics, &sources, stderr_color())))
}
