//! Derived parameter defaults (`param kx = w2 * J / b^2`) follow `--set` of the parameters they
//! use, unless set themselves (cli/src/common.rs::parameter_values); `rail optimize` refuses
//! bounds whose ends break a value condition of the model (cli/src/cmd/optimize.rs).

mod common;
use common::{json, rail};

/// The suspended wheelset with kx derived so that the partial frequencies stay equal,
/// kx = (ky/m) J / b² (see the file's comment).
const DERIVED: &str = "tests/fixtures/models/wheelset_derived.rail";

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

/// C[psi][psi] = 2 kx b² of `rail linear --json` (seed eq. 3) with the given `--set`s.
fn yaw_stiffness(sets: &[&str]) -> f64 {
    let mut args = vec!["linear", DERIVED, "--speed", "20", "--json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let out = json(&args);
    assert_eq!(out["coords"], serde_json::json!(["y", "psi"]));
    matrix(&out["C"])[1][1]
}

/// Runs `rail ARGS...`, which must fail with exit 2 and nothing on stdout; returns stderr.
fn rejected(args: &[&str]) -> String {
    let out = rail(args);
    assert_eq!(out.status.code(), Some(2), "rail {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "rail {args:?} printed on stdout");
    String::from_utf8(out.stderr).expect("UTF-8 stderr")
}

// Entries up to a few 1e6 from a handful of operations: 1e-9 relative is round-off.
fn close(x: f64, y: f64) -> bool {
    (x - y).abs() <= 1e-9 * y.abs()
}

#[test]
fn a_derived_stiffness_follows_set_and_an_explicit_set_wins() {
    // Defaults m 1500 kg, J 800 kg m², ky 1.5 MN/m, b 1 m: kx = 1000·800/1 = 0.8 MN/m,
    // 2 kx b² = 1.6e6 N m.
    let c = yaw_stiffness(&[]);
    assert!(close(c, 1.6e6), "{c}");
    // m = 3000 kg: kx = (1.5e6/3000)·800 = 0.4 MN/m, 2 kx b² = 8e5 (a kx stuck at the file's
    // 0.8 MN/m would give 1.6e6).
    let c = yaw_stiffness(&["m=3000"]);
    assert!(close(c, 8e5), "{c}");
    // b = 2 m: kx = 1000·800/4 = 0.2 MN/m, so 2 kx b² = 1.6e6 again (a kx stuck at 0.8 MN/m
    // would give 6.4e6).
    let c = yaw_stiffness(&["b=2"]);
    assert!(close(c, 1.6e6), "{c}");
    // An explicit kx wins over its default, before or after the `--set` it depends on:
    // 2·1.2e6·1 = 2.4e6.
    for sets in [["m=3000", "kx=1.2e6"], ["kx=1.2e6", "m=3000"]] {
        let c = yaw_stiffness(&sets);
        assert!(close(c, 2.4e6), "{sets:?}: {c}");
    }
}

#[test]
fn the_closed_form_critical_speed_follows_a_set_mass() {
    // Seed wheelset-lyapunov-stability eq. 6: with ky/m = kx b²/J (kept by the derived kx),
    // V_cr = sqrt(τ d r0/γ), τ = 2 ky/m. m = 3000 kg: τ = 2·1.5e6/3000 = 1000 s⁻²,
    // V_cr = sqrt(1000·0.75·0.45/0.05) = sqrt(6750) ≈ 82.16 m/s (116.19 m/s at the defaults).
    // With kx stuck at 0.8 MN/m the frequencies would differ and the closed form would not hold.
    let v_cr = (1000.0_f64 * 0.75 * 0.45 / 0.05).sqrt();
    let out = json(&["critical", DERIVED, "--set", "m=3000", "--json"]);
    let v = out["critical_speed"].as_f64().expect("a critical speed");
    // Brent refines to 1e-9 relative; 1e-6 as in the contract test of the original model.
    assert!((v - v_cr).abs() < 1e-6 * v_cr, "{v} vs {v_cr}");
    // The critical root is ±i sqrt(τ): frequency sqrt(1000)/2π ≈ 5.03 Hz.
    let hz = out["frequency_hz"].as_f64().unwrap();
    assert!((hz - 1000.0_f64.sqrt() / (2.0 * std::f64::consts::PI)).abs() < 1e-5, "{hz} Hz");
}

#[test]
fn a_derived_default_that_is_no_longer_finite_is_bad_input() {
    // b = 0: kx = w2 J / 0² = inf.
    let err = rejected(&["linear", DERIVED, "--set", "b=0", "--speed", "20"]);
    assert!(
        err.contains("error: `--set b=0`: the default of `kx` is not a finite number at these values, it is inf"),
        "{err}"
    );
    assert!(err.contains("help: set `kx` itself with `--set kx=VALUE`"), "{err}");
    // Setting kx itself is the way out.
    yaw_stiffness(&["b=0.5", "kx=1e6"]);
}

/// A small model written to the temporary directory: a body whose mass is the derived `mb`,
/// and an inertia `J` whose bounds reach below zero.
fn mass_model() -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("rail-derived-mass-{}.rail", std::process::id()));
    let text = "model derived_mass {
  param a = 1 kg
  param mb = 2 * a
  param J = 1 kg*m^2  in -1 kg*m^2 .. 2 kg*m^2
  param k = 1 kN/m
  speed V = 10 m/s
  coord y : m
  cyclic s : m rate V forward
  body x { mass mb  inertia (Jx = J, Jy = J, Jz = J)  position (s, y, 0) }
  spring lat x -- track along y stiffness k
}
";
    std::fs::write(&path, text).expect("the temporary directory is writable");
    path
}

#[test]
fn a_condition_broken_through_a_derived_default_names_the_set_it_follows() {
    let path = mass_model();
    let file = path.to_str().unwrap();
    // mb = 2 a = -2 kg: the `--set a=-1` that caused it is named, at the body's line (9).
    let err = rejected(&["linear", file, "--set", "a=-1", "--json"]);
    assert!(err.contains("error: `--set a=-1`: the mass of `x` must be positive, it is -2 kg"), "{err}");
    assert!(err.contains(":9:3"), "{err}");
    // An explicit mb wins over 2 a: valid.
    let out = json(&["linear", file, "--set", "a=-1", "--set", "mb=3", "--json"]);
    assert_eq!(matrix(&out["M"])[0][0], 3.0, "M = diag(mb), exactly the value given");
    std::fs::remove_file(&path).ok();
}

#[test]
fn optimize_refuses_bounds_that_break_a_value_condition() {
    // m at LO = -1000 kg is a negative mass: the search would evaluate there.
    let err = rejected(&[
        "optimize",
        "models/wheelset_suspended.rail",
        "--params",
        "m",
        "--bounds",
        "m=-1000..3000",
        "--starts",
        "1",
    ]);
    assert!(
        err.contains(
            "error: `--bounds m=-1000..3000`: at LO, m = -1000, the mass of `axle` must be positive, it is -1000 kg"
        ),
        "{err}"
    );
    assert!(err.contains("narrow the bounds of `m`"), "{err}");
    // The model's own `in LO .. HI`: J = -1 kg m² at LO is not positive definite; HI = 2 is fine.
    let path = mass_model();
    let file = path.to_str().unwrap();
    let err = rejected(&["optimize", file, "--params", "J", "--starts", "1"]);
    assert!(
        err.contains("error: the bounds `in -1 .. 2` (SI) of `J` in the model: at LO, J = -1, the inertia of `x`"),
        "{err}"
    );
    assert!(!err.contains("at HI"), "{err}");
    assert!(err.contains("bounds declared here"), "{err}");
    std::fs::remove_file(&path).ok();
}

#[test]
fn optimize_with_valid_bounds_runs_and_writes_the_derived_value_it_kept() {
    // kx does not follow m during the search; `--write` writes it at its start value
    // (0.8 MN/m) so that the file is the vehicle that was optimised.
    let out_path = std::env::temp_dir().join(format!("rail-derived-opt-{}.rail", std::process::id()));
    let out = rail(&[
        "optimize",
        DERIVED,
        "--params",
        "m",
        "--bounds",
        "m=1000..2000",
        "--starts",
        "1",
        "--max-evaluations",
        "6",
        "--speed",
        "60",
        "--write",
        out_path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&out_path).expect("the written model");
    assert!(text.contains("param kx    = 800000.0 N/m"), "{text}");
    std::fs::remove_file(&out_path).ok();
}
