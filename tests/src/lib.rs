//! Shared helpers of the integration tests (paths to the bundled models and fixtures).

use std::path::PathBuf;

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// Every `models/*.rail`, sorted by name.
pub fn model_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join("models"))
        .expect("models/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rail"))
        .collect();
    files.sort();
    files
}

/// A model file (path relative to the repository root) as its validated IR and the tape model
/// the CLI would run; a model that does not load panics with its rendered diagnostics.
pub fn load_tape(relative: &str) -> (rail_dsl::ir::Model, rail_runtime::tape::TapeModel) {
    let ir = match rail_dsl::load(&repo_root().join(relative)) {
        Ok(l) => l.model,
        Err(r) => panic!("{}", r.render()),
    };
    let tape = rail_codegen::tape_model(&ir).unwrap_or_else(|d| panic!("{relative}: {d:?}"));
    (ir, tape)
}
