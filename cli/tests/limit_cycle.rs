//! `rail limit-cycle` and `rail bifurcation` on the real binary with the flange model
//! (`models/wheelset_flange.rail`: the suspended wheelset, linear critical speed
//! V_cr = sqrt(τ d r0/γ) = sqrt(13500) ≈ 116.19 m/s by seed eq. 6, plus a flange dead band of
//! δ = 8 mm): the JSON shape, agreement of the methods, and the exit codes.

mod common;
use common::{json, rail};

const FLANGE: &str = "models/wheelset_flange.rail";
const DELTA: f64 = 0.008;

#[test]
fn limit_cycle_json_by_integration_and_shooting() {
    let a = json(&["limit-cycle", FLANGE, "--speed", "130", "--json"]);
    assert_eq!(a["method"], "integrate");
    assert_eq!(a["model"], "wheelset_flange");
    assert_eq!(a["speed"], 130.0);
    let (y, psi) = (a["amplitude"]["y"].as_f64().unwrap(), a["amplitude"]["psi"].as_f64().unwrap());
    // Above V_cr the hunting grows until the flange bounds it: beyond the clearance δ, and
    // (stiff flange, k0 = 1e7 against 2 ky = 3e6 N/m) within 1.5 δ.
    assert!(y > DELTA && y < 1.5 * DELTA, "{a}");
    assert!(psi > 0.0);
    let period = a["period_s"].as_f64().unwrap();
    // frequency = 1/period, printed from the same double.
    assert!((a["frequency_hz"].as_f64().unwrap() * period - 1.0).abs() < 1e-12);
    // Near the linear hunting frequency sqrt(2000)/2π = 7.12 Hz, raised by the flange.
    assert!(period > 1.0 / 8.5 && period < 1.0 / 7.1, "{a}");
    assert!(a.get("multipliers").is_none());

    let s = json(&["limit-cycle", FLANGE, "--speed", "130", "--method", "shooting", "--json"]);
    assert_eq!(s["method"], "shooting");
    let m = s["multipliers"].as_array().unwrap();
    assert_eq!(m.len(), 4, "state (y, psi, ẏ, ψ̇)");
    // Largest first: the trivial multiplier 1 (to the accuracy of the variational equations
    // across the dead band's kink, 1e-5).
    assert!((m[0]["modulus"].as_f64().unwrap() - 1.0).abs() < 1e-5, "{s}");
    assert_eq!(s["stable"], true);
    // The methods agree (issue 6): 1e-4 relative on the amplitude, 1e-6 on the period.
    let ys = s["amplitude"]["y"].as_f64().unwrap();
    assert!((ys - y).abs() < 1e-4 * ys, "{y} {ys}");
    assert!((s["period_s"].as_f64().unwrap() - period).abs() < 1e-6 * period);
}

#[test]
fn bifurcation_json_and_svg() {
    let svg = std::env::temp_dir().join(format!("rail-bifurcation-{}.svg", std::process::id()));
    let svg_arg = svg.to_str().unwrap();
    let d = json(&["bifurcation", FLANGE, "--range", "110..125", "--svg", svg_arg, "--json"]);
    let v_cr = 13500.0_f64.sqrt();
    let linear = d["linear_critical_speed"].as_f64().unwrap();
    // The linear scan refines to 1e-6 relative.
    assert!((linear - v_cr).abs() < 2e-6 * v_cr, "{linear}");
    // No subcritical hunting in this model (dead band, linear creep): the stable branch ends
    // at V_cr, where the largest nontrivial multiplier reaches 1 (1e-5 relative).
    let nonlinear = d["nonlinear_critical_speed"].as_f64().unwrap();
    assert!((nonlinear - v_cr).abs() < 1e-5 * v_cr, "{nonlinear}");
    let points = d["diagram"]["points"].as_array().unwrap();
    assert!(points.len() >= 3);
    assert_eq!(points[0]["parameter"], 125.0, "the branch starts at HI");
    assert_eq!(points[0]["stable"], true);
    let text = std::fs::read_to_string(&svg).unwrap();
    std::fs::remove_file(&svg).ok();
    assert!(text.starts_with("<svg") && text.contains("linear critical"));
}

#[test]
fn bad_input_exits_2_and_no_cycle_exits_1() {
    let out = rail(&["limit-cycle", "models/no_such_model.rail", "--speed", "130"]);
    assert_eq!(out.status.code(), Some(2));
    let out = rail(&["limit-cycle", FLANGE, "--speed", "130", "--init", "z=1e-3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no coordinate `z`"));
    let out = rail(&["bifurcation", FLANGE, "--range", "120..110"]);
    assert_eq!(out.status.code(), Some(2));
    // Below V_cr the motion decays: an analysis failure saying so.
    let out = rail(&["limit-cycle", FLANGE, "--speed", "100", "--t-max", "20"]);
    assert_eq!(out.status.code(), Some(1));
    // The message names the speed parameter with its unit, not "at parameter 100".
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error: at V = 100 m/s: the motion decayed to rest by t = "), "{err}");
}
