//! `rail check FILE... [--json]`: validates model files.
//!
//! Prints one line per valid model (`NAME (PATH): 1 body, 2 coordinates, 2 cyclic
//! coordinates, 4 elements, 2 contacts`; each wheelset has two wheel-rail contacts), or with
//! `--json` the validated IR (one object for one file, an array for several). Files are all
//! checked; if any is rejected its diagnostics go to stderr and the exit code is 2.

use crate::common::{Failure, load_model};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model files.
    #[arg(required = true)]
    pub files: Vec<std::path::PathBuf>,
    /// Print the validated IR as JSON.
    #[arg(long)]
    pub json: bool,
}

fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The one-line summary of a validated model.
pub fn summary(model: &rail_dsl::ir::Model, path: &str) -> String {
    format!(
        "{} ({path}): {}, {}, {}, {}, {}",
        model.name,
        count(model.bodies.len(), "body", "bodies"),
        count(model.coords.len(), "coordinate", "coordinates"),
        count(model.cyclics.len(), "cyclic coordinate", "cyclic coordinates"),
        count(model.elements.len(), "element", "elements"),
        count(2 * model.wheelsets.len(), "contact", "contacts"),
    )
}

pub fn run(args: Args) -> Result<(), Failure> {
    let mut rejected = String::new();
    let mut models = Vec::new();
    for file in &args.files {
        match load_model(file) {
            Ok(loaded) => {
                if !args.json {
                    crate::analysis::write_stdout(&format!(
                        "{}\n",
                        summary(&loaded.model, &file.display().to_string())
                    ))?;
                }
                models.push(loaded.model);
            }
            Err(Failure::BadInput(msg)) => rejected.push_str(&msg),
            Err(other) => return Err(other),
        }
    }
    if args.json {
        let text = if args.files.len() == 1 {
            models.first().map(serde_json::to_string_pretty)
        } else {
            Some(serde_json::to_string_pretty(&models))
        };
        if let Some(text) = text {
            let text = text.map_err(|e| Failure::Analysis(format!("cannot write JSON: {e}")))?;
            crate::analysis::write_stdout(&format!("{text}\n"))?;
        }
    }
    if rejected.is_empty() { Ok(()) } else { Err(Failure::BadInput(rejected)) }
}
