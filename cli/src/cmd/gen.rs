//! `rail gen FILE [-o OUT.rs]`: the generated Rust for a model (what build.rs writes), on stdout
//! or into a file. The file is written whole (temporary file, then rename) and only when its
//! bytes change, so a build that depends on it is not triggered by an unchanged model.

use std::path::{Path, PathBuf};

use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file.
    pub file: PathBuf,
    /// Write the module here instead of stdout.
    #[arg(short = 'o', long = "output", value_name = "OUT.rs")]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let model = common::load_model(&args.file)?.model;
    let source = rail_codegen::generate_source(&model).map_err(|diags| {
        let sources: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
        Failure::BadInput(rail_dsl::diag::render(&diags, &sources, common::stderr_color()))
    })?;
    match &args.output {
        None => {
            use std::io::Write;
            // A closed pipe (`rail gen x.rail | head`) is not an error of ours.
            let _ = std::io::stdout().write_all(source.as_bytes());
            Ok(())
        }
        Some(path) => write_if_changed(path, &source)
            .map_err(|e| Failure::Analysis(format!("cannot write `{}`: {e}", path.display()))),
    }
}

fn write_if_changed(path: &Path, text: &str) -> std::io::Result<()> {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(());
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}
