//! `rail optimize` on the real binary: the same seed gives the same bytes, `--write` writes a
//! model that reproduces the optimised margin, the critical-speed objective raises the
//! critical speed, and bad input exits 2 with a message that says what to do.

use serde_json::Value;

mod common;
use common::rail;

fn json(args: &[&str]) -> (Value, Vec<u8>) {
    let out = rail(args);
    assert!(out.status.success(), "rail {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    (serde_json::from_slice(&out.stdout).expect("JSON on stdout"), out.stdout)
}

/// A small run: kx of the suspended wheelset at 60 m/s, 3 starts of at most 60 evaluations.
const SMALL: [&str; 11] = [
    "optimize",
    "models/wheelset_suspended.rail",
    "--params",
    "kx",
    "--speed",
    "60",
    "--starts",
    "3",
    "--max-evaluations",
    "60",
    "--json",
];

#[test]
fn same_seed_gives_bit_identical_json_and_another_seed_other_starts() {
    let (a, bytes_a) = json(&SMALL);
    let (_, bytes_b) = json(&SMALL);
    assert_eq!(bytes_a, bytes_b, "two runs with seed 1 differ");
    let mut other = SMALL.to_vec();
    other.extend(["--seed", "7"]);
    let (c, _) = json(&other);
    // Start 0 is the design as given in both; the Sobol starts move with the seed's shift.
    assert_eq!(a["starts"][0]["from"], c["starts"][0]["from"]);
    assert_ne!(a["starts"][1]["from"], c["starts"][1]["from"]);
    // The report's contract: best α, h_max and critical speed before and after, S, counts.
    assert_eq!(a["objective"], "margin");
    assert_eq!(a["parameters"][0]["name"], "kx");
    assert_eq!(a["parameters"][0]["lo"], 1.0e5, "bounds from `in 0.1 MN/m .. 10 MN/m`");
    assert_eq!(a["parameters"][0]["scale"], "log");
    assert!(a["best"]["h_max"].as_f64().unwrap() < a["initial"]["h_max"].as_f64().unwrap());
    assert!(a["initial"]["critical_speed"].is_number() && a["best"]["sensitivity"].is_number());
    let evals: u64 = a["starts"].as_array().unwrap().iter().map(|s| s["evaluations"].as_u64().unwrap()).sum();
    assert_eq!(a["evaluations"].as_u64().unwrap(), evals);
    assert!(!a["history"].as_array().unwrap().is_empty());
    assert!(a["stop"].is_string());
}

#[test]
fn written_model_reproduces_the_optimised_margin() {
    let dir = std::env::temp_dir().join(format!("rail-optimize-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let best = dir.join("best.rail");
    let mut args = SMALL.to_vec();
    args.extend(["--write", best.to_str().unwrap()]);
    let (r, _) = json(&args);
    let text = std::fs::read_to_string(&best).unwrap();
    assert!(
        text.starts_with("// Parameters optimised by `rail optimize` (objective: minimise h_max; h_max at 60.0 m/s).")
    );
    let kx = r["parameters"][0]["best"].as_f64().unwrap();
    // Written in SI with its unit, shortest round-trip decimal: it reads back to the same f64.
    assert!(text.contains(&format!("param kx    = {kx:?} N/m ")), "{text}");
    // The written file, analysed afresh, has the reported optimum's margin: same parameter
    // bits, same tape, same eigen-solver, so equal up to nothing at all (1e-12 relative
    // allows for a different summation order should the loader ever reorder).
    let (eig, _) = json(&["eig", best.to_str().unwrap(), "--speed", "60", "--json"]);
    let (h_file, h_best) = (eig["h_max"].as_f64().unwrap(), r["best"]["h_max"].as_f64().unwrap());
    assert!((h_file - h_best).abs() <= 1e-12 * h_best.abs(), "{h_file} vs {h_best}");
    // The same run writes the same bytes (no date in the comment).
    let again = dir.join("again.rail");
    let mut args = SMALL.to_vec();
    args.extend(["--write", again.to_str().unwrap()]);
    json(&args);
    assert_eq!(std::fs::read(&again).unwrap(), text.as_bytes());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn written_bogie_splices_its_includes() {
    // kx1 is declared in common/manchester_bogie.rail: the copy inlines the includes and stands
    // alone, wherever it is written.
    let dir = std::env::temp_dir().join(format!("rail-optimize-bogie-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let best = dir.join("bogie.rail");
    let args = [
        "optimize",
        "models/bogie_two_axle.rail",
        "--params",
        "kx1",
        "--speed",
        "60",
        "--starts",
        "1",
        "--max-evaluations",
        "8",
        "--json",
        "--write",
        best.to_str().unwrap(),
    ];
    let (r, _) = json(&args);
    let text = std::fs::read_to_string(&best).unwrap();
    assert!(!text.contains("include \""), "includes left in the copy");
    assert!(text.contains("// ---- from "));
    let kx1 = r["parameters"][0]["best"].as_f64().unwrap();
    assert!(text.contains(&format!("param kx1   = {kx1:?} N/m ")));
    let (eig, _) = json(&["eig", best.to_str().unwrap(), "--speed", "60", "--json"]);
    let (h_file, h_best) = (eig["h_max"].as_f64().unwrap(), r["best"]["h_max"].as_f64().unwrap());
    assert!((h_file - h_best).abs() <= 1e-12 * h_best.abs(), "{h_file} vs {h_best}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn critical_speed_objective_raises_the_critical_speed() {
    // The default design has equal partial frequencies, V_cr = sqrt(τ d r0/γ) = 116.19 m/s
    // (seed 2 eq. 6); raising kx beyond ky J/(m b²) stiffens the yaw and raises V_cr.
    let (r, _) = json(&[
        "optimize",
        "models/wheelset_suspended.rail",
        "--params",
        "kx",
        "--objective",
        "critical-speed",
        "--starts",
        "2",
        "--max-evaluations",
        "30",
        "--critical-samples",
        "12",
        "--json",
    ]);
    let before = r["initial"]["critical_speed"].as_f64().unwrap();
    assert!((before - 13500f64.sqrt()).abs() < 1e-4, "{before}");
    let after = r["best"]["critical_speed"].as_f64().unwrap_or(150.0);
    assert!(after > before + 1.0, "{before} -> {after}");
    assert!(r["best"]["value"].as_f64().unwrap() <= -after + 1e-9);
}

fn fails_with(args: &[&str], code: i32, needle: &str) {
    let out = rail(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "rail {args:?}: {err}");
    assert!(err.contains(needle), "rail {args:?}: stderr lacks `{needle}`:\n{err}");
}

#[test]
fn bad_input_exits_2_and_says_why() {
    let f = "models/wheelset_suspended.rail";
    fails_with(&["optimize", f, "--params", "nope"], 2, "the model has no parameter `nope`");
    fails_with(&["optimize", f, "--params", "m"], 2, "--bounds m=LO..HI");
    fails_with(&["optimize", f, "--params", "V"], 2, "is the forward speed");
    fails_with(&["optimize", f, "--params", "kx", "--objective", "robust"], 2, "needs `--reserve XI`");
    fails_with(&["optimize", f, "--params", "kx", "--objective", "robust", "--reserve", "3"], 2, "must be negative");
    fails_with(&["optimize", f, "--params", "kx", "--bounds", "kx=5..1"], 2, "LO < HI");
    fails_with(&["optimize", f, "--params", "kx", "--sensitive", "zeta"], 2, "has no parameter `zeta`");
}
