//! The outer door of the language: reads files, splices includes, reads CSV tables, and runs
//! parse + validate.
//!
//! After [`load`] succeeds, the model is validated ([`crate::validate`]) and
//! `Model::sources` holds the main file first, then every included file in the order first
//! included; spans index that list. Includes resolve relative to the including file; a file
//! that includes itself, directly or not, is an error at the `include` that closes the cycle.

use std::path::{Path, PathBuf};

use crate::ast;
use crate::diag::{self, Diagnostic, Span};
use crate::ir;

/// A validated model and its warnings.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub model: ir::Model,
    pub warnings: Vec<Diagnostic>,
}

/// Why a model was rejected: the diagnostics (errors sorted by position, then warnings) and the
/// source texts they point into, by file index.
#[derive(Clone, Debug)]
pub struct Rejected {
    pub diagnostics: Vec<Diagnostic>,
    pub sources: Vec<(String, String)>,
}

impl Rejected {
    /// The diagnostics rendered rustc-style, without colour.
    pub fn render(&self) -> String {
        diag::render(&self.diagnostics, &self.sources, false)
    }
    /// The error diagnostics only.
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics.iter().filter(|d| d.is_error())
    }
}

/// Deepest include nesting accepted (a guard against runaway non-cyclic chains).
pub const MAX_INCLUDE_DEPTH: usize = 32;

/// Reads, parses and validates the model file at `path`.
pub fn load(path: &Path) -> Result<Loaded, Rejected> {
    let label = path.display().to_string();
    match std::fs::read(path) {
        Ok(bytes) => {
            let (text, bad) = decode(&bytes);
            if let Some(at) = bad {
                return Err(not_utf8(label, text, at));
            }
            load_text(label, text, &|p| std::fs::read(p))
        }
        Err(e) => Err(Rejected {
            diagnostics: vec![Diagnostic::error(Span::new(0, 0, 0), format!("cannot read `{label}`: {e}"))],
            sources: vec![(label, String::new())],
        }),
    }
}

/// Parses and validates `text` as if it were the file `path_label` (includes and tables are
/// read relative to its directory).
pub fn load_source(path_label: &str, text: &str) -> Result<Loaded, Rejected> {
    load_text(path_label.to_string(), text.to_string(), &|p| std::fs::read(p))
}

/// Text of the bytes (invalid sequences replaced) and the offset of the first invalid byte.
fn decode(bytes: &[u8]) -> (String, Option<usize>) {
    match std::str::from_utf8(bytes) {
        Ok(s) => (s.to_string(), None),
        Err(e) => (String::from_utf8_lossy(bytes).into_owned(), Some(e.valid_up_to())),
    }
}

fn not_utf8(label: String, text: String, at: usize) -> Rejected {
    let end = text[at..].chars().next().map_or(at, |c| at + c.len_utf8());
    Rejected {
        diagnostics: vec![
            Diagnostic::error(Span::new(0, at, end), format!("`{label}` is not valid UTF-8 text"))
                .with_help("a .rail file must be UTF-8 encoded"),
        ],
        sources: vec![(label, text)],
    }
}

type ReadFn<'a> = dyn Fn(&Path) -> std::io::Result<Vec<u8>> + 'a;

struct Loader<'a> {
    sources: Vec<(String, String)>,
    /// Directory of each source, for resolving its includes and tables.
    dirs: Vec<PathBuf>,
    diags: Vec<Diagnostic>,
    read: &'a ReadFn<'a>,
}

fn load_text(label: String, text: String, read: &ReadFn<'_>) -> Result<Loaded, Rejected> {
    let dir = Path::new(&label).parent().map(Path::to_path_buf).unwrap_or_default();
    let mut l = Loader { sources: vec![(label.clone(), text)], dirs: vec![dir], diags: Vec::new(), read };
    let main = match crate::parse::parse(0, &l.sources[0].1) {
        Ok(f) => f,
        Err(d) => {
            return Err(Rejected { diagnostics: d, sources: l.sources });
        }
    };
    // The include stack holds canonical paths; the main file's own path may not exist
    // (load_source), then it cannot take part in a cycle.
    let mut stack: Vec<PathBuf> = std::fs::canonicalize(&label).into_iter().collect();
    let items = l.expand(main.items, &mut stack);
    let Some(header) = main.model else {
        let mut d = Diagnostic::error(Span::new(0, 0, 0), "this file has no `model` block")
            .with_help("write `model NAME \"title\" { ... }` around the items; only an included file holds bare items");
        if let Some(first) = items.first() {
            d.span = Span { end: first.span().start, ..first.span() };
        }
        l.diags.push(d);
        return Err(l.reject());
    };
    if l.diags.iter().any(Diagnostic::is_error) {
        return Err(l.reject());
    }
    let sources: Vec<ir::SourceFile> =
        l.sources.iter().map(|(p, t)| ir::SourceFile { path: p.clone(), text: t.clone() }).collect();
    let dirs = l.dirs.clone();
    let read_table = |span: Span, rel: &str| -> Result<Vec<(f64, f64)>, String> {
        let path = dirs.get(span.file as usize).map_or_else(|| PathBuf::from(rel), |d| d.join(rel));
        let bytes = read(&path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
        let text = std::str::from_utf8(&bytes).map_err(|_| format!("`{}` is not valid UTF-8 text", path.display()))?;
        parse_csv(text).map_err(|m| format!("`{}`: {m}", path.display()))
    };
    let mut read_table = read_table;
    let (model, diags) = crate::validate::validate(&header, &items, sources, &mut read_table);
    match model {
        Some(model) => Ok(Loaded { model, warnings: diags }),
        None => Err(Rejected { diagnostics: diags, sources: l.sources }),
    }
}

impl Loader<'_> {
    fn reject(mut self) -> Rejected {
        self.diags.sort_by_key(|d| (d.severity, d.span));
        Rejected { diagnostics: self.diags, sources: self.sources }
    }

    /// Replaces every `include` by the items of the included file, recursively.
    fn expand(&mut self, items: Vec<ast::Item>, stack: &mut Vec<PathBuf>) -> Vec<ast::Item> {
        let mut out = Vec::new();
        for item in items {
            let ast::Item::Include(path, span) = &item else {
                out.push(item);
                continue;
            };
            let dir = self.dirs[span.file as usize].clone();
            let full = dir.join(&path.value);
            let canonical = match std::fs::canonicalize(&full) {
                Ok(c) => c,
                Err(e) => {
                    self.diags.push(Diagnostic::error(
                        path.span,
                        format!("cannot read included file `{}`: {e}", full.display()),
                    ));
                    continue;
                }
            };
            if let Some(pos) = stack.iter().position(|p| *p == canonical) {
                let chain: Vec<String> = stack[pos..]
                    .iter()
                    .chain([&canonical])
                    .map(|p| {
                        p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
                    })
                    .collect();
                self.diags.push(
                    Diagnostic::error(path.span, format!("include cycle: {}", chain.join(" -> ")))
                        .with_help("a file cannot include itself, directly or through others"),
                );
                continue;
            }
            if stack.len() >= MAX_INCLUDE_DEPTH {
                self.diags
                    .push(Diagnostic::error(path.span, format!("includes nested more than {MAX_INCLUDE_DEPTH} deep")));
                continue;
            }
            let bytes = match (self.read)(&canonical) {
                Ok(b) => b,
                Err(e) => {
                    self.diags.push(Diagnostic::error(
                        path.span,
                        format!("cannot read included file `{}`: {e}", full.display()),
                    ));
                    continue;
                }
            };
            let (text, bad) = decode(&bytes);
            let file = self.sources.len() as u32;
            self.sources.push((full.display().to_string(), text));
            self.dirs.push(canonical.parent().map(Path::to_path_buf).unwrap_or_default());
            if let Some(at) = bad {
                let text = &self.sources[file as usize].1;
                let end = text[at..].chars().next().map_or(at, |c| at + c.len_utf8());
                self.diags.push(
                    Diagnostic::error(
                        Span::new(file, at, end),
                        format!("included file `{}` is not valid UTF-8 text", full.display()),
                    )
                    .with_label(path.span, "included here"),
                );
                continue;
            }
            let parsed = crate::parse::parse(file, &self.sources[file as usize].1);
            match parsed {
                Err(d) => self.diags.extend(d),
                Ok(f) => {
                    if let Some(h) = &f.model {
                        self.diags.push(
                            Diagnostic::error(h.span, "an included file holds items only, not a `model` block")
                                .with_label(path.span, "included here"),
                        );
                        continue;
                    }
                    stack.push(canonical);
                    let inner = self.expand(f.items, stack);
                    stack.pop();
                    out.extend(inner);
                }
            }
        }
        out
    }
}

/// Parses a two-column CSV of numbers (SI): `x, y` per line; blank lines, `#` comments and a
/// first line that is not numeric (a header) are skipped.
pub fn parse_csv(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
        let nums: Option<Vec<f64>> = cells.iter().map(|c| c.parse::<f64>().ok().filter(|v| v.is_finite())).collect();
        match nums {
            Some(n) if n.len() == 2 => rows.push((n[0], n[1])),
            _ if rows.is_empty() && i == 0 => {} // header
            _ => {
                return Err(format!("line {}: expected two numbers `x, y`, found `{line}`", i + 1));
            }
        }
    }
    Ok(rows)
}
