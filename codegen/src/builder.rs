//! The build.rs door: `.rail` files in, `$OUT_DIR/<model_name>.rs` out (like prost-build).
//!
//! ```no_run
//! // build.rs
//! rail_codegen::compile_models(&["models/wheelset_suspended.rail"]).unwrap();
//! ```
//! ```ignore
//! // src/lib.rs
//! pub mod wheelset_suspended {
//!     include!(concat!(env!("OUT_DIR"), "/wheelset_suspended.rs"));
//! }
//! ```
//!
//! After [`Builder::compile`] returned `Ok`:
//! - every model loaded, validated and generated; `<out_dir>/<model_name>.rs` holds exactly
//!   what [`crate::generate_source`] returned for it;
//! - a file whose bytes were already right was not touched (its mtime is unchanged, so cargo
//!   does not rebuild the including crate); a changed file was written to a temporary file
//!   beside it and renamed over it, so no reader ever sees half a file;
//! - cargo was told `rerun-if-changed` for every model file, every file it includes and every
//!   CSV table it reads (the models live outside `src/`, where cargo would not look).
//!
//! After `Err`: nothing was written. Every model was still loaded, so the error holds the
//! rendered diagnostics of every rejected file at once; its `Display` and `Debug` are that
//! text, so `unwrap()` or `?` in build.rs prints it and fails the build.
//!
//! This module is the only part of rail-codegen that touches the file system or the
//! environment; the generator returns text and never writes.

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use rail_dsl::diag;
use rail_dsl::ir;

/// Generates Rust for every `.rail` file in `paths` into `$OUT_DIR`, printing
/// `cargo:rerun-if-changed` lines: the one-line form of [`Builder`] for build.rs.
pub fn compile_models(paths: &[impl AsRef<Path>]) -> Result<(), BuildError> {
    Builder::new().models(paths).compile()
}

/// Configuration of a build.rs run: which models, where to write, whether to talk to cargo.
#[derive(Clone, Debug)]
pub struct Builder {
    models: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    emit_rerun_if_changed: bool,
}

impl Default for Builder {
    fn default() -> Self {
        Builder::new()
    }
}

/// One generated file, as [`Builder::compile_outputs`] reports it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    /// The model's name (`model NAME` in the source), also the file stem.
    pub model_name: String,
    /// `<out_dir>/<model_name>.rs`.
    pub path: PathBuf,
    /// False when the file already held these bytes and was left alone.
    pub written: bool,
    /// Every file the model was read from: the model file, its includes, its CSV tables.
    pub sources: Vec<PathBuf>,
}

impl Builder {
    /// No models yet; output to `$OUT_DIR`; `rerun-if-changed` lines on.
    pub fn new() -> Builder {
        Builder { models: Vec::new(), out_dir: None, emit_rerun_if_changed: true }
    }

    /// Adds a model file (relative paths are relative to the current directory, which for
    /// build.rs is the crate's manifest directory).
    pub fn model(&mut self, path: impl AsRef<Path>) -> &mut Self {
        self.models.push(path.as_ref().to_path_buf());
        self
    }

    /// Adds several model files.
    pub fn models(&mut self, paths: impl IntoIterator<Item = impl AsRef<Path>>) -> &mut Self {
        self.models.extend(paths.into_iter().map(|p| p.as_ref().to_path_buf()));
        self
    }

    /// Writes into `dir` instead of `$OUT_DIR` (the directory must exist).
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Whether to print `cargo:rerun-if-changed` and `cargo:warning` lines (default on; turn it
    /// off when not running inside build.rs).
    pub fn emit_rerun_if_changed(&mut self, on: bool) -> &mut Self {
        self.emit_rerun_if_changed = on;
        self
    }

    /// Loads, generates and writes every model; see the module documentation.
    pub fn compile(&self) -> Result<(), BuildError> {
        self.compile_outputs().map(|_| ())
    }

    /// As [`Builder::compile`], reporting each generated file.
    pub fn compile_outputs(&self) -> Result<Vec<Output>, BuildError> {
        let stdout = io::stdout();
        let mut cargo = CargoLines { out: stdout.lock(), on: self.emit_rerun_if_changed };
        self.compile_to(&mut cargo)
    }

    fn compile_to(&self, cargo: &mut CargoLines<impl Write>) -> Result<Vec<Output>, BuildError> {
        let out_dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR").map(PathBuf::from).ok_or(BuildError::NoOutDir)?,
        };
        // Generate everything first: an error in one model must leave every file alone, and
        // the user should see all rejected models at once.
        let mut generated: Vec<(Generated, PathBuf)> = Vec::new();
        let mut rejected = String::new();
        for path in &self.models {
            let result = generate_file(path);
            let sources = match &result {
                Ok(g) => g.sources.clone(),
                Err(r) => r.sources.clone(),
            };
            for s in &sources {
                cargo.rerun_if_changed(s);
            }
            match result {
                Ok(g) => {
                    for line in g.warnings.lines() {
                        cargo.warning(line);
                    }
                    if let Some((_, first)) = generated.iter().find(|(other, _)| other.model_name == g.model_name) {
                        return Err(BuildError::DuplicateModel {
                            name: g.model_name.clone(),
                            first: first.clone(),
                            second: path.clone(),
                        });
                    }
                    generated.push((g, path.clone()));
                }
                Err(r) => rejected.push_str(&r.rendered),
            }
        }
        if !rejected.is_empty() {
            return Err(BuildError::Rejected { rendered: rejected });
        }
        let mut outputs = Vec::new();
        for (g, _) in generated {
            let file = out_dir.join(format!("{}.rs", g.model_name));
            let written = write_if_changed(&file, g.code.as_bytes())
                .map_err(|error| BuildError::Io { path: file.clone(), error })?;
            outputs.push(Output { model_name: g.model_name, path: file, written, sources: g.sources });
        }
        Ok(outputs)
    }
}

/// Why a build.rs run failed. `Display` and `Debug` print the same text (the rendered
/// diagnostics for rejected models), so `unwrap()` shows it as it should be read.
pub enum BuildError {
    /// One or more models were rejected (by the language or by the derivation); the
    /// rustc-style rendered diagnostics of all of them.
    Rejected { rendered: String },
    /// Two model files declare the same `model NAME`; both would be written to `NAME.rs`.
    DuplicateModel { name: String, first: PathBuf, second: PathBuf },
    /// `OUT_DIR` is not set (not running inside build.rs) and no `out_dir` was given.
    NoOutDir,
    /// Writing a generated file failed.
    Io { path: PathBuf, error: io::Error },
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Rejected { rendered } => f.write_str(rendered),
            BuildError::DuplicateModel { name, first, second } => write!(
                f,
                "error: `{}` and `{}` both declare `model {name}`; each model needs its own name (it names the generated file `{name}.rs`)",
                first.display(),
                second.display()
            ),
            BuildError::NoOutDir => f.write_str(
                "error: OUT_DIR is not set; call rail_codegen::Builder from build.rs, or give it `.out_dir(dir)`",
            ),
            BuildError::Io { path, error } => {
                write!(f, "error: cannot write `{}`: {error}", path.display())
            }
        }
    }
}

impl fmt::Debug for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `unwrap()` and `main() -> Result` print Debug: show the diagnostics as text, not as
        // an escaped one-line string.
        writeln!(f)?;
        fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for BuildError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BuildError::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// One model, generated: what [`Builder`] and the proc macro both need.
#[derive(Clone, Debug)]
pub struct Generated {
    pub model_name: String,
    /// The formatted module source ([`crate::generate_source`]).
    pub code: String,
    /// Rendered warnings (empty when none).
    pub warnings: String,
    /// Files read: the model file first, then includes and CSV tables.
    pub sources: Vec<PathBuf>,
}

/// A model that could not be generated: the rendered diagnostics and the files read (so cargo
/// reruns the build when the user fixes any of them).
#[derive(Clone, Debug)]
pub struct GenerateFailure {
    pub rendered: String,
    pub sources: Vec<PathBuf>,
}

/// Loads the model at `path` and generates its source. Reads files, never writes.
pub fn generate_file(path: &Path) -> Result<Generated, GenerateFailure> {
    let loaded = rail_dsl::load(path).map_err(|r| GenerateFailure {
        rendered: r.render(),
        sources: existing_files(r.sources.iter().map(|(p, _)| PathBuf::from(p))),
    })?;
    let model = loaded.model;
    let source_map: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
    let sources = model_files(&model);
    let code = crate::generate_source(&model).map_err(|diags| GenerateFailure {
        rendered: diag::render(&diags, &source_map, false),
        sources: sources.clone(),
    })?;
    Ok(Generated {
        model_name: model.name.clone(),
        code,
        warnings: diag::render(&loaded.warnings, &source_map, false),
        sources,
    })
}

/// What `rail_model!("PATH")` expands to, before it is given a span: the generated module
/// (the same [`crate::generate`] tokens build.rs formats and writes) and the files to track.
#[derive(Clone, Debug)]
pub struct MacroExpansion {
    pub module: proc_macro2::TokenStream,
    /// Absolute paths of every file read (model, includes, tables), for `include_str!`.
    pub tracked: Vec<PathBuf>,
}

/// The proc macro's door: resolves `literal` against `manifest_dir` (the invoking crate's
/// `CARGO_MANIFEST_DIR`), loads and generates. Diagnostics name files relative to
/// `manifest_dir`, as the user wrote them, so the message reads the same on every machine and
/// the generated tokens equal those of a build.rs given the same relative path.
pub fn macro_expansion(literal: &str, manifest_dir: &Path) -> Result<MacroExpansion, String> {
    let path = manifest_dir.join(literal);
    if let Err(e) = std::fs::metadata(&path) {
        // Said here rather than by the loader, whose message would carry the absolute path.
        return Err(format!(
            "error: cannot read model file `{literal}`: {e}\n  = note: the path is relative to CARGO_MANIFEST_DIR, the directory of the invoking crate's Cargo.toml\n"
        ));
    }
    let relabel = |label: &str| -> String {
        Path::new(label).strip_prefix(manifest_dir).map_or_else(|_| label.to_string(), |p| p.display().to_string())
    };
    let mut model = match rail_dsl::load(&path) {
        Ok(loaded) => loaded.model,
        Err(mut rejected) => {
            for (label, _) in &mut rejected.sources {
                *label = relabel(label);
            }
            return Err(rejected.render());
        }
    };
    let tracked: Vec<PathBuf> =
        model_files(&model).into_iter().map(|p| std::fs::canonicalize(&p).unwrap_or(p)).collect();
    for s in &mut model.sources {
        s.path = relabel(&s.path);
    }
    let module = crate::generate(&model).map_err(|diags| {
        let map: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
        diag::render(&diags, &map, false)
    })?;
    Ok(MacroExpansion { module, tracked })
}

/// Every file a validated model was read from: its sources (main file, includes), then the
/// CSV tables of tabulated profiles and sampled inputs, resolved against the directory of the
/// file that names them.
pub fn model_files(model: &ir::Model) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = model.sources.iter().map(|s| PathBuf::from(&s.path)).collect();
    let table = |file: u32, rel: &str| -> PathBuf {
        let dir = model
            .sources
            .get(file as usize)
            .and_then(|s| Path::new(&s.path).parent().map(Path::to_path_buf))
            .unwrap_or_default();
        dir.join(rel)
    };
    for (w, span) in model.wheelsets.iter().zip(&model.spans.wheelsets) {
        if let ir::Profile::Table { path, .. } = &w.profile {
            files.push(table(span.file, path));
        }
    }
    for (input, span) in model.inputs.iter().zip(&model.spans.inputs) {
        if let ir::Signal::Samples { path, .. } = &input.signal {
            files.push(table(span.file, path));
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    files.retain(|f| seen.insert(f.clone()));
    files
}

/// The paths that name existing files (a rejected model's source list may name a file that
/// could not be read; cargo would rerun forever on a path that does not exist).
fn existing_files(paths: impl Iterator<Item = PathBuf>) -> Vec<PathBuf> {
    paths.filter(|p| p.is_file()).collect()
}

/// Writes `bytes` to `path` unless it already holds exactly them; returns whether it wrote.
/// The write goes to a temporary file in the same directory, renamed over `path`, so the file
/// is replaced whole or not at all.
pub fn write_if_changed(path: &Path, bytes: &[u8]) -> io::Result<bool> {
    if let Ok(old) = std::fs::read(path)
        && old == bytes
    {
        return Ok(false);
    }
    let name = path.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "path has no file name"))?;
    let tmp = path.with_file_name(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map(|()| true)
}

/// The `cargo:` lines a build script prints.
struct CargoLines<W: Write> {
    out: W,
    on: bool,
}

impl<W: Write> CargoLines<W> {
    fn rerun_if_changed(&mut self, path: &Path) {
        if self.on {
            // A failed write to stdout cannot be reported better than cargo will.
            let _ = writeln!(self.out, "cargo:rerun-if-changed={}", path.display());
        }
    }
    fn warning(&mut self, line: &str) {
        if self.on {
            let _ = writeln!(self.out, "cargo:warning={line}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh, empty directory under the system temp dir.
    fn scratch(tag: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "rail-builder-{}-{}-{tag}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn run(b: &Builder) -> (Result<Vec<Output>, BuildError>, String) {
        let mut cargo = CargoLines { out: Vec::new(), on: b.emit_rerun_if_changed };
        let r = b.compile_to(&mut cargo);
        (r, String::from_utf8(cargo.out).unwrap())
    }

    #[test]
    fn write_if_changed_writes_new_and_changed_files_only() {
        let dir = scratch("wic");
        let f = dir.join("m.rs");
        assert!(write_if_changed(&f, b"one").unwrap());
        assert_eq!(std::fs::read(&f).unwrap(), b"one");
        let before = std::fs::metadata(&f).unwrap().modified().unwrap();
        // Long enough for any file system's mtime resolution to show a rewrite.
        std::thread::sleep(std::time::Duration::from_millis(20));
        assert!(!write_if_changed(&f, b"one").unwrap());
        let after = std::fs::metadata(&f).unwrap().modified().unwrap();
        assert_eq!(before, after, "unchanged bytes must leave the mtime alone");
        assert!(write_if_changed(&f, b"two").unwrap());
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        // No temporary file left beside it.
        let names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, vec!["m.rs".to_string()]);
    }

    #[test]
    fn write_into_missing_directory_fails_and_leaves_nothing() {
        let dir = scratch("wic-missing");
        let f = dir.join("no").join("m.rs");
        assert!(write_if_changed(&f, b"x").is_err());
        assert!(!dir.join("no").exists());
    }

    #[test]
    fn rejected_model_renders_its_line_and_writes_nothing() {
        let dir = scratch("bad");
        let model = dir.join("bad.rail");
        // Line 3 adds a length to a mass: a dimension error the validator reports there.
        std::fs::write(
            &model,
            "model bad \"dimension error\" {\n  param m = 10 kg\n  param l = 1 m + m\n  coord y : m\n  body b { mass m  inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2)  position (0, y, 0) }\n}\n",
        )
        .unwrap();
        let out = dir.join("out");
        std::fs::create_dir(&out).unwrap();
        let (r, lines) = run(Builder::new().model(&model).out_dir(&out));
        let err = r.unwrap_err();
        let text = err.to_string();
        assert!(text.contains(&format!("{}:3:", model.display())), "diagnostic must point at line 3:\n{text}");
        assert!(text.contains("model rejected"), "{text}");
        // Debug (what unwrap prints) is the same text.
        assert!(format!("{err:?}").contains(&text));
        // cargo still learns the file, so fixing it reruns the build.
        assert_eq!(lines, format!("cargo:rerun-if-changed={}\n", model.display()));
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    }

    #[test]
    fn missing_model_file_is_a_diagnostic_not_a_panic() {
        let dir = scratch("missing");
        let model = dir.join("nowhere.rail");
        let (r, lines) = run(Builder::new().model(&model).out_dir(&dir));
        let text = r.unwrap_err().to_string();
        assert!(text.contains("cannot read"), "{text}");
        assert!(text.contains("nowhere.rail"), "{text}");
        // A path that does not exist is not given to cargo.
        assert_eq!(lines, "");
    }

    #[test]
    fn every_rejected_model_is_reported_at_once() {
        let dir = scratch("two-bad");
        let a = dir.join("a.rail");
        let b = dir.join("b.rail");
        std::fs::write(&a, "model a \"x\" {\n  param m = 1 kg + 1 m\n}\n").unwrap();
        std::fs::write(&b, "model b \"x\" {\n\n  param k = oops\n}\n").unwrap();
        let (r, _) = run(Builder::new().models([&a, &b]).out_dir(&dir).emit_rerun_if_changed(false));
        let text = r.unwrap_err().to_string();
        assert!(text.contains(&format!("{}:2:", a.display())), "{text}");
        assert!(text.contains(&format!("{}:3:", b.display())), "{text}");
    }

    #[test]
    fn no_out_dir_outside_build_rs() {
        // Unit tests do not run under build.rs, so OUT_DIR is unset unless cargo leaks it.
        if std::env::var_os("OUT_DIR").is_some() {
            return;
        }
        let (r, _) = run(&Builder::new());
        assert!(matches!(r, Err(BuildError::NoOutDir)));
    }

    #[test]
    fn rerun_lines_can_be_turned_off() {
        let dir = scratch("quiet");
        let model = dir.join("bad.rail");
        std::fs::write(&model, "model bad \"x\" {\n  param m = 1 kg + 1 m\n}\n").unwrap();
        let (_, lines) = run(Builder::new().model(&model).out_dir(&dir).emit_rerun_if_changed(false));
        assert_eq!(lines, "");
    }
}
