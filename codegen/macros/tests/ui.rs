//! trybuild UI tests of `rail_model!`: what a user sees when the model is missing or wrong.
//!
//! trybuild compiles each case in its own project under `<target>/tests/trybuild/rail-macros`,
//! whose `CARGO_MANIFEST_DIR` is that project, not this crate. The macro resolves paths
//! against `CARGO_MANIFEST_DIR`, so the model files are copied there under the same relative
//! path they have here (`tests/ui/models/…`): the cases then read the same in both places, and
//! the expected stderr holds no machine-specific path.

use std::path::{Path, PathBuf};

fn trybuild_project_dir() -> PathBuf {
    // CARGO_TARGET_TMPDIR is `<target>/tmp`; trybuild works in `<target>/tests/trybuild/<crate>`.
    Path::new(env!("CARGO_TARGET_TMPDIR")).parent().expect("target/tmp has a parent").join("tests/trybuild/rail-macros")
}

fn copy_models() {
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ui/models");
    let to = trybuild_project_dir().join("tests/ui/models");
    std::fs::create_dir_all(&to).expect("create the trybuild model dir");
    for entry in std::fs::read_dir(&from).expect("tests/ui/models exists") {
        let path = entry.expect("read tests/ui/models").path();
        std::fs::copy(&path, to.join(path.file_name().expect("a file name"))).expect("copy a UI model");
    }
}

#[test]
fn ui() {
    copy_models();
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/missing_file.rs");
    t.compile_fail("tests/ui/dimension_error.rs");
}
