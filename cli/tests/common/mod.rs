//! What every CLI test file needs: the repository root (the tests run `rail` there, so model
//! paths read as in the README) and the `rail` binary with its JSON output.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Runs `rail ARGS...` in the repository root.
pub fn rail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rail")).args(args).current_dir(repo()).output().expect("the rail binary runs")
}

/// Runs `rail ARGS...`, which must succeed, and parses its stdout as JSON.
pub fn json(args: &[&str]) -> Value {
    let out = rail(args);
    assert!(out.status.success(), "rail {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("rail {args:?}: not JSON ({e})"))
}
