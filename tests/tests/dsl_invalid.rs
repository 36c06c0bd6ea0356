//! Every file in `tests/fixtures/invalid/*.rail` must be rejected with the diagnostic its
//! `.expected` file names: a message fragment, the 1-based line and column of the primary
//! span, and optionally the file the span is in (for errors inside included files; default the
//! case file itself). A new case is a new pair of files.
//!
//! The fixtures' line and column were fixed by hand (a marker at the intended position when the
//! case was written), so a span that drifts fails here.

use std::path::{Path, PathBuf};

use rail_dsl::diag::line_col;

struct Expected {
    message: String,
    line: usize,
    column: usize,
    file: Option<String>,
}

fn read_expected(path: &Path) -> Expected {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut e = Expected { message: String::new(), line: 0, column: 0, file: None };
    for line in text.lines() {
        let Some((key, value)) = line.split_once(':') else { continue };
        let value = value.trim().to_string();
        match key.trim() {
            "message" => e.message = value,
            "line" => e.line = value.parse().expect("line number"),
            "column" => e.column = value.parse().expect("column number"),
            "file" => e.file = Some(value),
            other => panic!("{}: unknown key `{other}`", path.display()),
        }
    }
    assert!(!e.message.is_empty() && e.line > 0 && e.column > 0, "{}: incomplete", path.display());
    e
}

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/invalid");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("fixtures/invalid")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "rail"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_invalid_fixture_gives_its_diagnostic() {
    let cases = cases();
    assert!(cases.len() >= 30, "only {} invalid cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let expected = read_expected(&case.with_extension("expected"));
        let rejected = match rail_dsl::load(case) {
            Ok(_) => {
                failures.push(format!("{}: accepted", case.display()));
                continue;
            }
            Err(r) => r,
        };
        let found = rejected.errors().any(|d| {
            let Some((path, text)) = rejected.sources.get(d.span.file as usize) else { return false };
            let right_file = match &expected.file {
                Some(f) => path.ends_with(f.as_str()),
                None => d.span.file == 0,
            };
            right_file
                && d.message.contains(&expected.message)
                && line_col(text, d.span.start as usize) == (expected.line, expected.column)
        });
        if !found {
            let got: Vec<String> = rejected
                .diagnostics
                .iter()
                .map(|d| {
                    let (l, c) = rejected
                        .sources
                        .get(d.span.file as usize)
                        .map_or((0, 0), |s| line_col(&s.1, d.span.start as usize));
                    format!("  file {} {l}:{c}: {}", d.span.file, d.message)
                })
                .collect();
            failures.push(format!(
                "{}: expected `{}` at {}:{}, got\n{}",
                case.display(),
                expected.message,
                expected.line,
                expected.column,
                got.join("\n")
            ));
            continue;
        }
        // The rendering points at the same place, rustc-style.
        let rendered = rejected.render();
        let file = match &expected.file {
            Some(f) => {
                rejected.sources.iter().map(|s| s.0.clone()).find(|p| p.ends_with(f.as_str())).unwrap_or_default()
            }
            None => case.display().to_string(),
        };
        let arrow = format!("--> {file}:{}:{}", expected.line, expected.column);
        if !rendered.contains(&arrow) || !rendered.contains("error: ") {
            failures.push(format!("{}: rendering lacks `{arrow}`:\n{rendered}", case.display()));
        }
    }
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// A body and a coordinate, so the inline models below are not rejected as empty.
const BODY: &str = "  coord q : m\n  body b {\n    mass 1 kg\n    inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2)\n    position (0, q, 0)\n  }\n";

#[test]
fn errors_are_sorted_by_position_and_all_reported() {
    // Three independent errors in one file: all three come back, in source order.
    let text = format!("model m \"t\" {{\n  param a = 2 * zz\n  param b = 1 kg + 1 m\n  coord y : mm\n{BODY}}}\n");
    let text = text.as_str();
    let r = rail_dsl::load_source("inline.rail", text).expect_err("three errors");
    let lines: Vec<usize> = r.errors().map(|d| line_col(text, d.span.start as usize).0).collect();
    assert_eq!(lines, vec![2, 3, 4], "{}", r.render());
}

#[test]
fn unused_parameter_is_a_warning_not_an_error() {
    let text = "model m \"t\" {\n  param unused = 3 kg\n  param mw = 1 kg\n  coord y : m\n  body b {\n    mass mw\n    inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2)\n    position (0, y, 0)\n  }\n}\n";
    let loaded = rail_dsl::load_source("inline.rail", text).expect("valid model");
    assert_eq!(loaded.warnings.len(), 1);
    let w = &loaded.warnings[0];
    assert!(!w.is_error());
    assert_eq!(w.message, "parameter `unused` is never used");
    assert_eq!(line_col(text, w.span.start as usize), (2, 9));
}

#[test]
fn did_you_mean_hints_name_the_closest_declared_name() {
    let text = format!("model m \"t\" {{\n  param gamma = 0.05\n  param mw = 1 kg * gama\n{BODY}}}\n");
    let text = text.as_str();
    let r = rail_dsl::load_source("inline.rail", text).expect_err("unknown name");
    let d = r.errors().next().expect("one error");
    assert_eq!(d.help.as_deref(), Some("did you mean `gamma`?"));
    let rendered = r.render();
    assert!(rendered.contains("help: did you mean `gamma`?"), "{rendered}");
    assert!(rendered.contains("--> inline.rail:3:21"), "{rendered}");
}

#[test]
fn duplicates_point_at_the_first_declaration() {
    let text = format!("model m \"t\" {{\n  param k = 1 N/m\n  param k = 2 N/m\n{BODY}}}\n");
    let text = text.as_str();
    let r = rail_dsl::load_source("inline.rail", text).expect_err("duplicate");
    let d = r.errors().next().expect("one error");
    assert_eq!(line_col(text, d.span.start as usize), (3, 9));
    assert_eq!(d.labels.len(), 1);
    assert_eq!(d.labels[0].1, "first declared here");
    assert_eq!(line_col(text, d.labels[0].0.start as usize), (2, 9));
}

#[test]
fn a_missing_file_is_a_diagnostic() {
    let r = rail_dsl::load(Path::new("/nonexistent/dir/model.rail")).expect_err("missing");
    assert!(r.errors().next().expect("one error").message.starts_with("cannot read `/nonexistent/dir/model.rail`"));
}
