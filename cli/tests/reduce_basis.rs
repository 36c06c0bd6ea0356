//! `rail reduce --basis chebyshev`: the modes of the Chebyshev-equivalent system at the
//! algebraic limit cycle, on the wheelset with a flange dead band (order 4, so debug-fast).

mod common;
use common::{json, rail};

const FLANGE: &str = "tests/fixtures/models/cheb_flange_linear_creep.rail";

#[test]
fn chebyshev_basis_keeps_the_neutral_root_of_the_limit_cycle() {
    // At 130 m/s, above the linear critical speed V_cr = √(τ d r0/γ) = √13500 = 116.19 m/s
    // (ky/m = kx b²/J = 1000 s⁻², seed eq. 6; the flange does not act at y = 0), the linear
    // equations have a growing hunting root. The Chebyshev-equivalent system at the algebraic
    // cycle is, by definition of that cycle, neutral: h_max = 0. So keeping the pair nearest
    // the axis (order 2 of 4), the linear basis keeps Re λ > 0 and the Chebyshev basis
    // Re λ = 0, at the cycle's frequency.
    let lin = json(&["reduce", FLANGE, "--keep", "2", "--speed", "130", "--json"]);
    assert_eq!(lin["basis"], "linear");
    assert!(lin.get("chebyshev").is_none());
    assert!(lin["kept"][0]["re"].as_f64().unwrap() > 0.1, "{}", lin["kept"]);

    let cheb = json(&["reduce", FLANGE, "--keep", "2", "--speed", "130", "--basis", "chebyshev", "--json"]);
    assert_eq!(cheb["basis"], "chebyshev");
    assert_eq!((cheb["full_order"].as_u64(), cheb["reduced_order"].as_u64()), (Some(4), Some(2)));
    let root = &cheb["kept"][0];
    // The cycle's amplitude is found to rel 1e-8 (Brent), which leaves |h_max| ≲ 1e-6 1/s
    // (tests/reduce_chebyshev.rs uses the same bound through `rail eig`).
    assert!(root["re"].as_f64().unwrap().abs() < 1e-5, "{root}");
    let cycle = &cheb["chebyshev"];
    assert_eq!(cycle["stable"], true);
    let f = cycle["frequency_hz"].as_f64().unwrap();
    // The same root, computed twice from the same matrices: equal to rounding.
    assert!((root["freq_hz"].as_f64().unwrap() - f).abs() < 1e-9 * f, "{root} vs {f} Hz");
    // The cycle reaches beyond the dead band δ = 8 mm, else the flange would not act.
    assert!(cycle["amplitude"]["y"].as_f64().unwrap() > 0.008, "{cycle}");
    // And it is the cycle `rail limit-cycle --method chebyshev` reports.
    let lc = json(&["limit-cycle", FLANGE, "--speed", "130", "--method", "chebyshev", "--json"]);
    assert_eq!(lc["amplitude"]["y"], cycle["amplitude"]["y"]);
}

#[test]
fn chebyshev_basis_needs_a_nonlinear_spring() {
    let out = rail(&["reduce", "models/wheelset_suspended.rail", "--keep", "2", "--basis", "chebyshev"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("has no nonlinear spring"));
}
