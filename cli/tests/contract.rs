//! The CLI contract of DESIGN.md, exercised on the real binary: JSON shapes, exit codes, and
//! the values of the seeds' closed forms where a model has one.

use serde_json::Value;

mod common;
use common::{json, rail, repo};

fn models() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(repo().join("models"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "rail"))
        .map(|p| format!("models/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    v.sort();
    v
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

#[test]
fn critical_speed_of_the_suspended_wheelset_is_the_closed_form_whatever_the_creep_coefficient() {
    // Seed wheelset-lyapunov-stability eq. 6: with equal partial frequencies ky/m = kx b²/J the
    // critical speed is V_cr = sqrt(τ d r0/γ), τ = 2 ky/m, independent of f. The model's
    // defaults: m = 1500 kg, ky = 1.5 MN/m, d = 0.75 m, r0 = 0.45 m, γ = 0.05.
    let tau = 2.0 * 1.5e6 / 1500.0;
    let v_cr = (tau * 0.75 * 0.45 / 0.05_f64).sqrt();
    for f in ["1.5e6", "6e6", "1.5e7"] {
        let set = format!("f={f}");
        let out = json(&["critical", "models/wheelset_suspended.rail", "--set", &set, "--json"]);
        let v = out["critical_speed"].as_f64().expect("a critical speed");
        // Brent refines to 1e-9 relative; 1e-6 is the bar.
        assert!((v - v_cr).abs() < 1e-6 * v_cr, "f = {f}: {v} vs {v_cr}");
        // At the boundary the critical root is ±i sqrt(τ) (seed eq. 6): frequency sqrt(τ)/2π.
        let hz = out["frequency_hz"].as_f64().unwrap();
        assert!((hz - tau.sqrt() / (2.0 * std::f64::consts::PI)).abs() < 1e-5, "f = {f}: {hz} Hz");
        assert_eq!(out["crossings"].as_array().unwrap().len(), 1);
    }
}

#[test]
fn critical_speed_is_null_when_stable_over_the_range() {
    let out = json(&["critical", "models/wheelset_suspended.rail", "--range", "5..100", "--json"]);
    assert!(out["critical_speed"].is_null(), "{out}");
}

#[test]
fn linear_json_holds_seed_eq_3_matrices_and_their_force_structure() {
    // Seed eq. 3 at V = 20 m/s: M = diag(m, J), B = diag(2f/V, 2 f d²/V),
    // C = [[2ky, −2f], [2 f d γ/r0, 2 kx b²]], defaults m 1500, J 800, f 6e6, d 0.75,
    // r0 0.45, γ 0.05, ky 1.5e6, kx 0.8e6, b 1.
    let out = json(&["linear", "models/wheelset_suspended.rail", "--speed", "20", "--json"]);
    assert_eq!(out["coords"], serde_json::json!(["y", "psi"]));
    let (m, b, c) = (matrix(&out["M"]), matrix(&out["B"]), matrix(&out["C"]));
    let (f, d, r0, g, v) = (6e6, 0.75, 0.45, 0.05, 20.0);
    let expect_c = [[3e6, -2.0 * f], [2.0 * f * d * g / r0, 1.6e6]];
    let expect_b = [[2.0 * f / v, 0.0], [0.0, 2.0 * f * d * d / v]];
    let expect_m = [[1500.0, 0.0], [0.0, 800.0]];
    for i in 0..2 {
        for j in 0..2 {
            // Entries up to 1.2e7 from a handful of operations: 1e-9 relative is round-off.
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1.0);
            assert!(close(m[i][j], expect_m[i][j]), "M[{i}][{j}] = {}", m[i][j]);
            assert!(close(b[i][j], expect_b[i][j]), "B[{i}][{j}] = {}", b[i][j]);
            assert!(close(c[i][j], expect_c[i][j]), "C[{i}][{j}] = {}", c[i][j]);
        }
    }
    // N = (C − Cᵀ)/2: the circulatory part of the creep forces; the entry is −6.5e6, so 1e-3
    // absolute is 1.5e-10 relative, round-off of one subtraction of 1e7-sized numbers.
    let n = matrix(&out["N"]);
    assert!((n[0][1] - (expect_c[0][1] - expect_c[1][0]) / 2.0).abs() < 1e-3);
    assert!(matrix(&out["G"]).iter().flatten().all(|&x| x == 0.0), "no gyroscopic forces without roll");
}

#[test]
fn eig_json_reports_every_root_and_the_margin() {
    let out = json(&["eig", "models/wheelset_suspended.rail", "--speed", "30", "--json"]);
    let roots = out["eigenvalues"].as_array().unwrap();
    assert_eq!(roots.len(), 4, "2n roots of the first-order form");
    let h = out["h_max"].as_f64().unwrap();
    let max_re = roots.iter().map(|r| r["re"].as_f64().unwrap()).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(h, max_re);
    for r in roots {
        for key in ["re", "im", "freq_hz", "damping_ratio", "mode"] {
            assert!(!r[key].is_null(), "root lacks `{key}`: {r}");
        }
        // f = |Im λ| / 2π and ζ = −Re λ / |λ|.
        let (re, im) = (r["re"].as_f64().unwrap(), r["im"].as_f64().unwrap());
        assert!(
            (r["freq_hz"].as_f64().unwrap() - im.abs() / (2.0 * std::f64::consts::PI)).abs() < 1e-12 * (1.0 + im.abs())
        );
        assert!((r["damping_ratio"].as_f64().unwrap() + re / re.hypot(im)).abs() < 1e-12);
    }
}

#[test]
fn shift_of_roots_moves_every_root_by_alpha() {
    // Seed stability-of-locomotives: x = e^{αt} y turns the roots λ into λ − α.
    let base = json(&["eig", "models/bogie_two_axle.rail", "--speed", "40", "--json"]);
    let shifted = json(&["eig", "models/bogie_two_axle.rail", "--speed", "40", "--shift", "-2.5", "--json"]);
    let key = |r: &Value| (r["re"].as_f64().unwrap(), r["im"].as_f64().unwrap());
    let mut a: Vec<(f64, f64)> = base["eigenvalues"].as_array().unwrap().iter().map(key).collect();
    let mut b: Vec<(f64, f64)> = shifted["eigenvalues"].as_array().unwrap().iter().map(key).collect();
    a.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.total_cmp(&y.0)));
    b.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.total_cmp(&y.0)));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        // Roots of size up to ~1e3 1/s from two separate QR runs: 1e-8 relative to |λ|.
        let scale = 1.0 + x.0.hypot(x.1);
        assert!((y.0 - (x.0 + 2.5)).abs() < 1e-8 * scale && (y.1 - x.1).abs() < 1e-8 * scale, "{x:?} -> {y:?}");
    }
}

#[test]
fn every_bundled_model_runs_through_eig_critical_and_locus() {
    for m in models() {
        let eig = json(&["eig", &m, "--json"]);
        assert!(eig["h_max"].is_number(), "{m}: {eig}");
        let has_speed = !json(&["check", &m, "--json"])["speed"].is_null();
        if has_speed {
            let crit = json(&["critical", &m, "--samples", "12", "--json"]);
            assert!(crit["critical_speed"].is_number() || crit["critical_speed"].is_null(), "{m}");
            let locus = json(&["locus", &m, "--points", "8", "--json"]);
            assert_eq!(locus["speeds"].as_array().unwrap().len(), 8, "{m}");
        } else {
            let out = rail(&["critical", &m]);
            assert_eq!(out.status.code(), Some(2), "{m}: no speed is bad input");
        }
    }
}

#[test]
fn bad_input_exits_2_with_a_located_diagnostic() {
    let dir = std::env::temp_dir().join(format!("rail-cli-contract-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.rail");
    std::fs::write(
        &file,
        "model bad \"x\" {\n  param m = 10 kg\n  coord y : m\n  body b { mass mm position (0, y, 0) }\n}\n",
    )
    .unwrap();
    let out = rail(&["eig", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    // `mm` is on line 4, column 17.
    assert!(err.contains("bad.rail:4:17"), "{err}");
    let out = rail(&["eig", "models/wheelset_suspended.rail", "--set", "nope=1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no parameter `nope`"));
    let out = rail(&["eig", "models/does_not_exist.rail"]);
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn analysis_failure_exits_1_and_says_why() {
    // A tiny mass makes M numerically singular: M = diag(m, J) = diag(1e-12, 800) has the
    // condition estimate 8e14 above the limit 1e13, so the first-order form cannot be built.
    // (A zero mass is bad input: `--set` values are checked like the file's, exit 2.)
    let out = rail(&["eig", "models/wheelset_suspended.rail", "--set", "m=1e-12"]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("singular"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = rail(&["eig", "models/wheelset_suspended.rail", "--set", "m=0"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn builtin_model_gives_the_critical_speed_of_its_file() {
    // The compiled wheelset and the file through the tape evaluate the same equations (to
    // rounding, tests/tests/generated_backends.rs); the critical speed is refined by Brent to
    // 1e-9 relative in both, so they agree to that.
    let file = json(&["critical", "models/wheelset_suspended.rail", "--json"]);
    let builtin = json(&["critical", "--builtin", "wheelset_suspended", "--json"]);
    let (a, b) = (file["critical_speed"].as_f64().unwrap(), builtin["critical_speed"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-9 * a, "file {a} vs builtin {b}");
    // `--set` applies to a builtin too: with ky doubled, V_cr = sqrt(2 ky/m · d r0/γ) (seed eq. 6
    // needs ky/m = kx b²/J, so kx doubles with it) grows by √2, to 164 m/s: above the speed
    // bounds of the file, so the range is given.
    let set = json(&[
        "critical",
        "--builtin",
        "wheelset_suspended",
        "--set",
        "ky=3e6",
        "--set",
        "kx=1.6e6",
        "--range",
        "100..250",
        "--json",
    ]);
    let v = set["critical_speed"].as_f64().unwrap();
    // Brent's 1e-9 on each run; the closed forms of the two runs differ by exactly √2.
    assert!((v - a * 2.0_f64.sqrt()).abs() < 1e-6 * v, "{v} vs √2 · {a}");
}

#[test]
fn builtin_names_are_checked_and_exclusive_with_a_file() {
    let out = rail(&["critical", "--builtin", "no_such_model"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no such built-in model") && err.contains("wheelset_suspended"), "{err}");
    // FILE and --builtin together, or neither: a usage error (clap's exit code 2).
    let out = rail(&["eig", "models/wheelset_suspended.rail", "--builtin", "wheelset_suspended"]);
    assert_eq!(out.status.code(), Some(2));
    let out = rail(&["eig"]);
    assert_eq!(out.status.code(), Some(2));
}
