//! `--set` values are checked against the conditions validation checks at the file's defaults
//! (rail_dsl::validate::check_param_values): a value that breaks one is bad input (exit 2),
//! naming the `--set` and pointing at the model line, instead of NaN forces later.

mod common;
use common::{json, rail, repo};

/// The 1-based line of `models/NAME` that contains `needle` (so the tests follow edits of the
/// model file instead of hard-coding a line number).
fn line_of(name: &str, needle: &str) -> usize {
    let text = std::fs::read_to_string(repo().join("models").join(name)).expect("model file");
    text.lines().position(|l| l.contains(needle)).expect("needle in the model") + 1
}

/// Runs `rail ARGS...`, which must fail with exit 2 and nothing on stdout; returns stderr.
fn rejected(args: &[&str]) -> String {
    let out = rail(args);
    assert_eq!(out.status.code(), Some(2), "rail {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "rail {args:?} printed on stdout");
    String::from_utf8(out.stderr).expect("UTF-8 stderr")
}

#[test]
fn a_load_amplitude_of_one_or_more_is_rejected_at_the_input_line() {
    // N(t) = N0 (1 + a sin(2π x/L)) turns negative for |a| ≥ 1, and f (N/N0)^(2/3) is NaN.
    // `--set f=...` is valid and has nothing to do with the amplitude: it is not named.
    let err = rejected(&[
        "simulate",
        "models/wheelset_load.rail",
        "--set",
        "f=5e6",
        "--set",
        "a_load=1.2",
        "--speed",
        "30",
        "--t-end",
        "1",
    ]);
    assert!(!err.contains("--set f="), "{err}");
    assert!(
        err.contains(
            "error: `--set a_load=1.2`: the relative load amplitude must be less than 1 in magnitude, it is 1.2"
        ),
        "{err}"
    );
    let line = line_of("wheelset_load.rail", "input wheel_load");
    // The input item starts in column 3 (two spaces of indentation).
    assert!(err.contains(&format!("--> models/wheelset_load.rail:{line}:3")), "{err}");
    assert!(err.contains("error: 1 error found"), "{err}");
}

#[test]
fn a_mass_and_an_inertia_not_positive_are_both_reported() {
    let err = rejected(&["eig", "models/wheelset_load.rail", "--set", "m=0", "--set", "J=-3", "--speed", "30"]);
    assert!(err.contains("error: `--set m=0`: the mass of `axle` must be positive, it is 0 kg"), "{err}");
    // inertia (Jx = J, Jy = 100 kg*m^2 (the let Jy), Jz = J) with J = -3.
    assert!(err.contains("error: `--set J=-3`: the inertia of `axle` is not positive definite"), "{err}");
    assert!(err.contains("[[-3, 0, 0], [0, 100, 0], [0, 0, -3]] kg*m^2"), "{err}");
    let line = line_of("wheelset_load.rail", "body axle {");
    assert!(err.contains(&format!("--> models/wheelset_load.rail:{line}:3")), "{err}");
    assert!(err.contains("error: 2 errors found"), "{err}");
}

#[test]
fn the_last_set_of_a_name_is_the_one_checked() {
    // `--set a_load=1.5 --set a_load=0.5`: the later value wins, so nothing is broken.
    let out = rail(&["eig", "models/wheelset_load.rail", "--set", "a_load=1.5", "--set", "a_load=0.5", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_valid_set_still_runs_and_takes_effect() {
    // Seed wheelset-lyapunov-stability eq. 6: with ky/m = kx b²/J the critical speed is
    // V_cr = √(τ d r0/γ), τ = 2 ky/m. Doubling m and J keeps the two ratios equal
    // (ky/m = 1.5e6/3000 = 500 s⁻², kx b²/J = 0.8e6·1/1600 = 500 s⁻²), so
    // V_cr = √(2·500·0.75·0.45/0.05) = √6750 = 82.158 m/s (116.19 m/s at the defaults).
    let v = json(&["critical", "models/wheelset_suspended.rail", "--set", "m=3000", "--set", "J=1600", "--json"]);
    let vcr = v["critical_speed"].as_f64().expect("a critical speed");
    // The bisection stops at rel_tol 1e-6 of the speed; 1e-5 relative leaves room for it.
    assert!((vcr - 6750f64.sqrt()).abs() < 1e-5 * vcr, "V_cr = {vcr}");
}
