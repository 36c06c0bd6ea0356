//! `rail floquet` on the real binary, on models/wheelset_load.rail (the suspended wheelset of
//! seed wheelset-lyapunov-stability eq. 3 with kx = 0.5 MN/m and the wheel load
//! N(t) = N0 (1 + a sin(2π V t / L)), L = 50 m, a = 0.7; the creep coefficient follows the load
//! as f (N/N0)^(2/3)).
//!
//! - With a = 0 the coefficients are constant: the monodromy is exp(A T), so the largest
//!   exponent is h_max of `rail eig` and the periodic critical speed is `rail critical`'s
//!   (105.80 m/s by Routh–Hurwitz, see the model file).
//! - Seed stability-of-locomotives-and-cars claims that a load variation of amplitude 0.7 of the
//!   nominal changes the critical speed by at most 10 %.

mod common;
use common::{json, rail};

const MODEL: &str = "models/wheelset_load.rail";

#[test]
fn constant_load_gives_the_eigenvalue_margin() {
    let fl = json(&["floquet", MODEL, "--speed", "100", "--set", "a_load=0", "--json"]);
    let eig = json(&["eig", MODEL, "--speed", "100", "--json"]);
    let (mu, h) = (fl["max_exponent"].as_f64().unwrap(), eig["h_max"].as_f64().unwrap());
    // ln|ρ|/T with |ρ| ≈ 0.57 to ~1e-9 (rtol 1e-10 over one period), T = 0.5 s: 1e-7 1/s.
    assert!((mu - h).abs() < 1e-7, "max Re mu {mu} vs h_max {h}");
    assert_eq!(fl["period_s"], 0.5, "T = L/V = 50/100");
    assert_eq!(fl["stable"], true);
    assert_eq!(fl["multipliers"].as_array().unwrap().len(), 4, "2 coordinates, 4 states");
    // The varying load changes the multipliers (the input is not ignored).
    let varied = json(&["floquet", MODEL, "--speed", "100", "--json"]);
    let m = varied["max_modulus"].as_f64().unwrap();
    assert!((m - fl["max_modulus"].as_f64().unwrap()).abs() > 1e-4, "{m}");
}

#[test]
fn seed_claim_load_amplitude_changes_the_critical_speed_by_at_most_ten_percent() {
    let critical = |a: &str| {
        let args = [
            "floquet",
            MODEL,
            "--critical",
            "--range",
            "95..125",
            "--samples",
            "7",
            "--set",
            &format!("a_load={a}"),
            "--json",
        ];
        let v = json(&args);
        (
            v["critical_speed"].as_f64().expect("a critical speed in 95..125"),
            v["frozen_critical_speed"].as_f64().unwrap(),
        )
    };
    let (v0, frozen) = critical("0");
    // a = 0: constant coefficients, the crossing is the frozen one (Brent to 1e-6 relative in
    // both scans, plus the 1e-7 1/s neutral tolerance: 1e-5 relative).
    assert!((v0 - frozen).abs() < 1e-5 * frozen, "{v0} vs {frozen}");
    // Routh–Hurwitz closed form of the model file: 105.80 m/s (given to 0.01 m/s).
    assert!((v0 - 105.80).abs() < 0.01, "{v0}");
    let (v7, _) = critical("0.7");
    let change = (v7 - v0).abs() / v0;
    // Seed: at most 10 %. Measured: 106.23 against 105.80 m/s, 0.41 %. The lower bound checks
    // that the load variation acts at all.
    assert!(change <= 0.10, "critical speed {v7} vs {v0}: {:.2} %", 100.0 * change);
    assert!(change > 1e-3, "critical speed {v7} vs {v0}: the load variation has no effect");
}

#[test]
fn a_model_without_periodic_input_is_bad_input() {
    let out = rail(&["floquet", "models/wheelset_suspended.rail", "--speed", "50"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no periodic input"), "{err}");
}
