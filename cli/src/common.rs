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
        Err(rejected) => Err(Failure::BadInput(rail_dsl::diag::render(
            &rejected.diagnostics,
            &rejected.sources,
            stderr_color(),
        ))),
    }
}
