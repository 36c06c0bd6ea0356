//! `rail reduce` and `rail limit-cycle --method chebyshev` on the real binary.

mod common;
use common::{json, rail};

#[test]
fn reduce_keeps_the_hunting_roots_of_the_car() {
    // At 90 m/s the car (linear critical speed 81.26 m/s, models/README.md) is unstable: the
    // kept roots of order 4 are the two pairs nearest the axis, the first with Re λ > 0.
    let v = json(&["reduce", "models/car_passenger.rail", "--keep", "4", "--speed", "90", "--json"]);
    assert_eq!((v["full_order"].as_u64(), v["reduced_order"].as_u64()), (Some(34), Some(4)));
    let kept = v["kept"].as_array().unwrap();
    assert_eq!(kept.len(), 2);
    assert!(kept[0]["re"].as_f64().unwrap() > 0.0);
    let slowest_dropped = v["dropped_max_re"].as_f64().unwrap();
    assert!(kept.iter().all(|r| r["re"].as_f64().unwrap() >= slowest_dropped));
    // Splitting a complex pair, or more than the order, is bad input (exit 2).
    assert_eq!(rail(&["reduce", "models/car_passenger.rail", "--keep", "3", "--speed", "90"]).status.code(), Some(2));
    assert_eq!(rail(&["reduce", "models/car_passenger.rail", "--keep", "35"]).status.code(), Some(2));
}

#[test]
fn chebyshev_cycle_is_where_the_equivalent_stiffness_makes_h_max_zero() {
    let v = json(&[
        "limit-cycle",
        "tests/fixtures/models/cheb_flange_linear_creep.rail",
        "--speed",
        "130",
        "--method",
        "chebyshev",
        "--json",
    ]);
    assert_eq!(v["method"], "chebyshev");
    let a = v["amplitude"]["y"].as_f64().unwrap();
    let k_eq = v["equivalent_slopes"]["flange"].as_f64().unwrap();
    // Dead band δ = 8 mm, k0 = 1e7 N/m: the best uniform slope on [−A, A] is k0 (A − δ)/(A + δ).
    let (delta, k0) = (0.008, 1e7);
    assert!((k_eq - k0 * (a - delta) / (a + delta)).abs() < 1e-6 * k_eq, "{k_eq} at A = {a}");
    // The flange acts on y alone, like the two lateral springs: the equivalent system is the
    // model with ky + k_eq/2 per spring, whose h_max must be zero (to the amplitude tolerance:
    // rel 1e-8 in A moves h by ≲ 1e-6 1/s).
    let ky = format!("ky={}", 1.5e6 + 0.5 * k_eq);
    let e =
        json(&["eig", "tests/fixtures/models/cheb_flange_linear_creep.rail", "--speed", "130", "--set", &ky, "--json"]);
    assert!(e["h_max"].as_f64().unwrap().abs() < 1e-5, "{}", e["h_max"]);
    // The frequency is that of the critical root there.
    let f = v["frequency_hz"].as_f64().unwrap();
    assert!((f - e["eigenvalues"][0]["freq_hz"].as_f64().unwrap()).abs() < 1e-6 * f);
    assert!((v["period_s"].as_f64().unwrap() * f - 1.0).abs() < 1e-12);
    // A model without nonlinear springs has nothing to linearise: bad input.
    let out = rail(&["limit-cycle", "models/wheelset_suspended.rail", "--speed", "130", "--method", "chebyshev"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
