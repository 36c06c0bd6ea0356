//! Diagnostics: spans into source files, errors and warnings, rustc-style rendering.
//!
//! Every stage that can reject a model (parse, validate, and the derivation in rail-codegen)
//! reports [`Diagnostic`]s; [`render`] prints them as
//! `error: message`, `--> file:line:col`, the source line, a caret under the span and a
//! `help:` line.

use serde::{Deserialize, Serialize};

/// A byte range in one source file (`file` indexes `ir::Model::sources` or the
/// [`SourceMap`] given to [`render`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Span {
    pub file: u32,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: u32, start: usize, end: usize) -> Span {
        Span { file, start: start as u32, end: end as u32 }
    }

    /// The span from the start of `self` to the end of `other` (same file).
    pub fn to(self, other: Span) -> Span {
        Span { file: self.file, start: self.start.min(other.start), end: self.end.max(other.end) }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    Error,
    Warning,
}

/// One error or warning with its primary span and an optional hint.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    pub span: Span,
    /// Secondary labelled spans ("first declared here").
    pub labels: Vec<(Span, String)>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic { severity: Severity::Error, message: message.into(), span, labels: Vec::new(), help: None }
    }
    pub fn warning(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic { severity: Severity::Warning, ..Diagnostic::error(span, message) }
    }
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }
    pub fn with_label(mut self, span: Span, label: impl Into<String>) -> Diagnostic {
        self.labels.push((span, label.into()));
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// The texts diagnostics point into: `(path, text)` by file index.
pub type SourceMap = [(String, String)];

/// The largest char boundary at or below `i` (clamped to the text).
pub fn floor_boundary(text: &str, i: usize) -> usize {
    let mut i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..floor_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Renders diagnostics rustc-style through ariadne:
///
/// ```text
/// error: unknown name `gama`
///   --> models/x.rail:7:22
///    |
///  7 |   param f = 2 * gama
///    |                 ^^^^ unknown name `gama`
///    |
///    | help: did you mean `gamma`?
/// ```
///
/// Errors come first in the given order, then warnings. Spans outside the source map are
/// rendered as a header line only. `color` turns on ANSI colours (never in tests or CI).
pub fn render(diags: &[Diagnostic], sources: &SourceMap, color: bool) -> String {
    let mut out = String::new();
    let ordered = diags.iter().filter(|d| d.is_error()).chain(diags.iter().filter(|d| !d.is_error()));
    for d in ordered {
        out.push_str(&render_one(d, sources, color));
    }
    let errors = diags.iter().filter(|d| d.is_error()).count();
    if errors > 0 {
        let s = if errors == 1 { "" } else { "s" };
        out.push_str(&format!("error: {errors} error{s} found, model rejected\n"));
    }
    out
}

/// A span clamped into its text, on character boundaries, never backwards.
fn clamp(span: Span, text: &str) -> std::ops::Range<usize> {
    let start = floor_boundary(text, span.start as usize);
    let mut end = (span.end as usize).clamp(start, text.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    start..end
}

fn render_one(d: &Diagnostic, sources: &SourceMap, color: bool) -> String {
    use ariadne::{CharSet, Color, Config, IndexType, Label, Report, ReportKind};
    let (word, tint) = match d.severity {
        Severity::Error => ("error", Color::Red),
        Severity::Warning => ("warning", Color::Yellow),
    };
    let Some((path, text)) = sources.get(d.span.file as usize) else {
        let mut s = format!("{word}: {}\n", d.message);
        if let Some(h) = &d.help {
            s.push_str(&format!("  = help: {h}\n"));
        }
        return s;
    };
    if text.is_empty() {
        // Nothing to quote (an unreadable file): the header and the hint suffice.
        let mut s = format!("{word}: {}\n  --> {path}\n", d.message);
        if let Some(h) = &d.help {
            s.push_str(&format!("  = help: {h}\n"));
        }
        return s;
    }
    let (line, col) = line_col(text, d.span.start as usize);
    let config = Config::default()
        .with_color(color)
        .with_char_set(CharSet::Ascii)
        .with_index_type(IndexType::Byte)
        .with_compact(false);
    let primary = clamp(d.span, text);
    // Sources are identified by their path, so ariadne's own headers name the file.
    let id = |file: u32| sources.get(file as usize).map_or_else(String::new, |s| s.0.clone());
    let mut report = Report::build(ReportKind::Custom(word, tint), (id(d.span.file), primary.clone()))
        .with_config(config)
        .with_message(&d.message);
    report = report.with_label(Label::new((id(d.span.file), primary)).with_message(&d.message).with_color(tint));
    for (span, msg) in &d.labels {
        if let Some((_, t)) = sources.get(span.file as usize) {
            report = report
                .with_label(Label::new((id(span.file), clamp(*span, t))).with_message(msg).with_color(Color::Blue));
        }
    }
    if let Some(h) = &d.help {
        report = report.with_help(h);
    }
    let cache = ariadne::sources(sources.iter().map(|(p, t)| (p.clone(), t.clone())));
    let mut buf = Vec::new();
    if report.finish().write(cache, &mut buf).is_err() {
        return format!("{word}: {}\n  --> {path}:{line}:{col}\n", d.message);
    }
    let raw = String::from_utf8_lossy(&buf).into_owned();
    // ariadne heads the snippet with `,-[ file:line:col ]`; rustc writes `--> file:line:col`.
    // The first line is ariadne's `error: message`, coloured even without colour; write our own.
    let mut s = if color {
        let code = if d.is_error() { "\x1b[1;31m" } else { "\x1b[1;33m" };
        format!("{code}{word}\x1b[0m: {}\n", d.message)
    } else {
        format!("{word}: {}\n", d.message)
    };
    let mut headed = false;
    for l in raw.lines().skip(1) {
        let trimmed = l.trim_start();
        if !headed && (trimmed.starts_with(",-[") || trimmed.starts_with("╭─[")) {
            let indent = &l[..l.len() - trimmed.len()];
            s.push_str(&format!("{indent}--> {path}:{line}:{col}\n"));
            headed = true;
            continue;
        }
        s.push_str(&l.replace("Help:", "help:"));
        s.push('\n');
    }
    s
}
