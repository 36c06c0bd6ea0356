//! The creep laws (codegen/src/mechanics/creep.rs, kalker.rs) through the whole derivation, on
//! the suspended wheelset of seed wheelset-lyapunov-stability eq. 3 with a normal load
//! (tests/fixtures/models/creep_wheelset.rail, its creep line swapped per law):
//! - every nonlinear law linearises to `creep linear(f)` exactly (B and C);
//! - small creepage: the force is the law's hand formula, whose slope is f;
//! - large creepage: the lateral force saturates at μN (tape and arena evaluation agree);
//! - the dry-friction term of seed stability-of-locomotives-and-cars against the hand formula;
//! - `kalker(...)`: the linear matrices carry G a b C_ij from the Hertz ellipse and the table.
//!
//! Kinematics used by the hand formulas (contact.rs; the wheelset at lateral position y, yaw ψ,
//! lateral velocity ẏ, ψ̇ = 0, spinning at V/r0 about its axle e_y' = (−sin ψ, cos ψ, 0)): the
//! wheel's material point at the contact has `v_P = V e_x + ẏ e_y − V (r/r0) e_x'`
//! (ω × ρ = (V/r0) e_y' × (±d e_y' − r e_z) = −(V r/r0) e_x'), with `r = r0 ± γ y` (left, right),
//! so `ξx = cos ψ − r/r0`, `ξy = (ẏ cos ψ)/V − sin ψ`. The generalised force on y is the sum of
//! the wheels' inertial lateral force components, `Q_y = Σ (X sin ψ + Y cos ψ)`, and at
//! y = ψ = 0 the forcing is `h_y = Q_y = 2 Y(ξx = 0, ξy = ẏ/V)`.

use std::f64::consts::PI;
use std::path::PathBuf;

use rail_codegen::eom::Eom;
use rail_codegen::mechanics::{self, DeriveOptions, kalker};
use rail_codegen::tape_compile::tape_model_from_eom;
use rail_dsl::ir;
use rail_runtime::{Model, SecondOrder};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/models").join(name)
}

/// The fixture with its creep line replaced by `creep LAW`.
fn model_with(law: &str) -> ir::Model {
    let path = fixture("creep_wheelset.rail");
    let text = std::fs::read_to_string(&path).unwrap();
    let line = "creep saturating(f = f, mu = mu)";
    assert!(text.contains(line));
    let text = text.replace(line, &format!("creep {law}"));
    match rail_dsl::load_source(&path.display().to_string(), &text) {
        Ok(l) => l.model,
        Err(r) => panic!("{law}: {}", r.render()),
    }
}

fn derive(model: &ir::Model) -> Eom {
    mechanics::derive(model, &DeriveOptions::default()).unwrap_or_else(|d| panic!("{d:?}"))
}

fn param(model: &ir::Model, values: &[f64], name: &str) -> f64 {
    values[model.param_id(name).unwrap().index()]
}

const NONLINEAR: [&str; 5] = [
    "dry_friction(f = f, f1 = f1)",
    "saturating(f = f, mu = mu)",
    "vermeulen_johnson(f = f, mu = mu)",
    "shen_hedrick_elkins(f = f, mu = mu)",
    "polach(f = f, mu = mu)",
];

/// The linear matrices of every law equal those of `linear(f)`, which are seed eq. 3:
/// B = diag(2f/V, 2 f d²/V), C = [[2ky, −2f], [2 f d γ/r0, 2 kx b²]].
/// 1e-12 of the matrix scale: a few products of parameters each, and the regularisations of
/// the laws are below rounding at zero creepage (creep.rs module doc).
#[test]
fn every_law_linearises_to_the_linear_law() {
    let base_model = model_with("linear(f)");
    let base = derive(&base_model);
    let laws: Vec<Eom> = NONLINEAR.iter().map(|l| derive(&model_with(l))).collect();
    let mut values = base_model.param_values();
    for speed in [10.0, 30.0, 90.0] {
        values[base_model.speed.unwrap().index()] = speed;
        let p = |n: &str| param(&base_model, &values, n);
        let (f, d, g, r0, ky, kx, b) = (p("f"), p("d"), p("gamma"), p("r0"), p("ky"), p("kx"), p("b"));
        let want_b = [2.0 * f / speed, 0.0, 0.0, 2.0 * f * d * d / speed];
        let want_c = [2.0 * ky, -2.0 * f, 2.0 * f * d * g / r0, 2.0 * kx * b * b];
        let [_, bl, cl] = base.linear_at(&values);
        for i in 0..4 {
            assert!((bl[i] - want_b[i]).abs() <= 1e-12 * want_b[3].max(want_b[0]), "B {i}: {} vs {}", bl[i], want_b[i]);
            assert!((cl[i] - want_c[i]).abs() <= 1e-12 * 2.0 * f, "C {i}: {} vs {}", cl[i], want_c[i]);
        }
        for (law, eom) in NONLINEAR.iter().zip(&laws) {
            let [_, bn, cn] = eom.linear_at(&values);
            for i in 0..4 {
                let sb = bl.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                let sc = cl.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                assert!((bn[i] - bl[i]).abs() <= 1e-12 * sb, "{law} V = {speed}: B[{i}] {} vs {}", bn[i], bl[i]);
                assert!((cn[i] - cl[i]).abs() <= 1e-12 * sc, "{law} V = {speed}: C[{i}] {} vs {}", cn[i], cl[i]);
            }
        }
    }
}

/// Polach with reduction factors: the small-creepage slope is f (k_A + k_S)/2 (creep.rs), so
/// the creep entries of B and C are those of linear(f) times 0.6 for k_A = 0.8, k_S = 0.4.
#[test]
fn polach_reduction_factors_scale_the_linear_law() {
    let base_model = model_with("linear(f)");
    let values = base_model.param_values();
    let [_, bl, cl] = derive(&base_model).linear_at(&values);
    let [_, bp, cp] = derive(&model_with("polach(f = f, mu = mu, k_a = 0.8, k_s = 0.4)")).linear_at(&values);
    for i in [0, 3] {
        assert!((bp[i] / bl[i] - 0.6).abs() < 1e-12, "B[{i}]: {}", bp[i] / bl[i]);
    }
    // Off-diagonal C is creep only (the springs are on the diagonal).
    for i in [1, 2] {
        assert!((cp[i] / cl[i] - 0.6).abs() < 1e-12, "C[{i}]: {}", cp[i] / cl[i]);
    }
}

/// The lateral force of one wheel at y = ψ = 0, ψ̇ = 0, lateral creepage ξy = ẏ/V, by the hand
/// formulas of the laws (creep.rs module doc), u = f ξy/(μN):
/// saturating `f ξ/sqrt(1+u²)`; Vermeulen–Johnson and Shen–Hedrick–Elkins (equal here: one
/// coefficient, no spin) `μN (1 − (1 − u/3)³)` for u < 3, else μN; Polach
/// `(2μN/π)(ε/(1+ε²) + atan ε)`, ε = π u/4 (k_A = k_S = 1); magnitudes, the force opposes ξy.
fn hand_lateral_force(law: &str, f: f64, mu_n: f64, xi: f64) -> f64 {
    let u = f * xi / mu_n;
    let mag = match law.split('(').next().unwrap() {
        "linear" | "dry_friction" => f * xi,
        "saturating" => f * xi / (1.0 + u * u).sqrt(),
        "vermeulen_johnson" | "shen_hedrick_elkins" => {
            if u < 3.0 {
                mu_n * (1.0 - (1.0 - u / 3.0).powi(3))
            } else {
                mu_n
            }
        }
        "polach" => {
            let e = PI * u / 4.0;
            2.0 * mu_n / PI * (e / (1.0 + e * e) + e.atan())
        }
        other => panic!("{other}"),
    };
    -mag
}

/// `h_y` at y = ψ = 0, ψ̇ = 0, ẏ = ξ V by the tape and by the arena (direct evaluation of the
/// derived expression), checked against each other.
fn lateral_forcing(eom: &Eom, values: &[f64], xi: f64) -> f64 {
    let speed = values[eom.model.speed.unwrap().index()];
    let (q, qd) = ([0.0, 0.0], [xi * speed, 0.0]);
    let vars = eom.symbols.values(eom.arena.n_vars(), values, &q, &qd, 0.0);
    let direct = eom.arena.eval(eom.forcing[0], &vars);
    let mut tape = tape_model_from_eom(eom).unwrap_or_else(|d| panic!("{d:?}"));
    for (i, &v) in values.iter().enumerate() {
        tape.set_param(i, v);
    }
    let mut h = [0.0; 2];
    tape.forcing_into(0.0, &q, &qd, &mut h);
    // Tape and arena evaluate the same expression graph in a different order: 1e-12 relative
    // (the forcing is a short sum of terms of one sign here).
    assert!((h[0] - direct).abs() <= 1e-12 * direct.abs().max(1e-300), "tape {} vs arena {direct}", h[0]);
    h[0]
}

/// Small creepage ξy = 1e-6 (u = 3.3e-4): h_y = 2 Y equals twice the hand force. Tolerance
/// 1e-9 relative: the cubic laws' regularisation changes the force by less than u0/3 ≈ 3e-10
/// of f ξ, the rest is rounding. Against the linear law −2 f ξ the deviation is the law's own
/// curvature: u/3 = 1.1e-4 for the cubic ones, u²/2 for the saturating one.
#[test]
fn small_creepage_force_is_the_hand_formula_with_slope_f() {
    for law in NONLINEAR.iter().chain(&["linear(f)"]) {
        let model = model_with(law);
        let eom = derive(&model);
        let values = model.param_values();
        let (f, mu_n) = (param(&model, &values, "f"), param(&model, &values, "mu") * param(&model, &values, "N0"));
        let xi = 1e-6;
        let h = lateral_forcing(&eom, &values, xi);
        let want = 2.0 * hand_lateral_force(law, f, mu_n, xi);
        assert!((h - want).abs() <= 1e-9 * want.abs(), "{law}: h_y = {h}, hand {want}");
        let linear = -2.0 * f * xi;
        assert!((h - linear).abs() <= 1.2e-4 * linear.abs(), "{law}: {h} vs linear {linear}");
        // Exactly at zero creepage every law is finite (no 0/0) and zero.
        assert_eq!(lateral_forcing(&eom, &values, 0.0), 0.0, "{law}");
    }
}

/// Large creepage ξy = 0.5 (ẏ = 15 m/s at 30 m/s; u = f ξ/(μN) = 6e6·0.5/18e3 = 166.7): the
/// hand formulas (1e-9 relative, as above) and saturation at μN = 18 kN per wheel: exactly
/// for the cubic laws (u ≥ 3), `1/sqrt(1 + 1/u²)` = 1 − 1.8e-5 for the saturating one, and
/// Polach 1 − (2/π)(1/ε − ε/(1+ε²) + O(ε⁻³)) ≈ 1 − 2e-7 (ε = πu/4 = 131): within 2e-5 of μN.
#[test]
fn large_creepage_saturates_at_mu_n() {
    for law in &NONLINEAR[1..] {
        let model = model_with(law);
        let eom = derive(&model);
        let values = model.param_values();
        let (f, mu_n) = (param(&model, &values, "f"), param(&model, &values, "mu") * param(&model, &values, "N0"));
        assert_eq!(mu_n, 18e3);
        for xi in [0.5, 0.02, 2e-3] {
            let h = lateral_forcing(&eom, &values, xi);
            let want = 2.0 * hand_lateral_force(law, f, mu_n, xi);
            assert!((h - want).abs() <= 1e-9 * want.abs(), "{law} ξ = {xi}: h_y = {h}, hand {want}");
            if xi == 0.5 {
                assert!((h.abs() / (2.0 * mu_n) - 1.0).abs() < 2e-5, "{law}: |Y| = {} vs μN = {mu_n}", h.abs() / 2.0);
                assert!(h.abs() <= 2.0 * mu_n * (1.0 + 1e-9), "{law}: beyond μN");
            }
        }
    }
}

/// Seed stability-of-locomotives-and-cars' dry friction X = −f εx − f1 εx² (along the wheel),
/// Y = −f εy. At y = 2 mm, ψ = 3 mrad, at rest otherwise, the difference to linear(f) is the
/// quadratic term alone: per wheel ΔX = −f1 ξx², ξx = cos ψ − 1 ∓ γ y/r0 (module doc), so
/// `Δh_y = ΔQ_y = −f1 sin ψ (ξxL² + ξxR²)` (the seed's −f1 ψ εx² per wheel, resolved across the
/// track) and `Δh_ψ = ΔX·∂v_P/∂ψ̇` with ∂v_P/∂ψ̇ = e_z × ρ = ∓d e_x':
/// `Δh_ψ = f1 d (ξxL² − ξxR²)`.
#[test]
fn dry_friction_term_matches_the_hand_formula() {
    let lin_model = model_with("linear(f)");
    let dry_model = model_with("dry_friction(f = f, f1 = f1)");
    let (lin, dry) = (derive(&lin_model), derive(&dry_model));
    let mut values = dry_model.param_values();
    let p = |values: &[f64], n: &str| param(&dry_model, values, n);
    let (f1, g, r0, d) = (p(&values, "f1"), p(&values, "gamma"), p(&values, "r0"), p(&values, "d"));
    let (y, psi) = (2e-3, 3e-3);
    let h = |eom: &Eom, values: &[f64]| {
        let vars = eom.symbols.values(eom.arena.n_vars(), values, &[y, psi], &[0.0, 0.0], 0.0);
        eom.arena.eval_many(&eom.forcing, &vars)
    };
    let xl = psi.cos() - 1.0 - g * y / r0;
    let xr = psi.cos() - 1.0 + g * y / r0;
    let want_y = -f1 * psi.sin() * (xl * xl + xr * xr);
    let want_psi = f1 * d * (xl * xl - xr * xr);
    // With the model's f, ky, kx: the differences (~6e-4 N) are ~1e-6 of the cancelling spring
    // and linear creep terms (~1e3 N), so rounding of those (1e-16 · 1e3) allows 1e-8 relative.
    let (hl, hd) = (h(&lin, &values), h(&dry, &values));
    let (dy, dpsi) = (hd[0] - hl[0], hd[1] - hl[1]);
    assert!((dy - want_y).abs() <= 1e-8 * want_y.abs(), "Δh_y = {dy}, hand {want_y}");
    assert!((dpsi - want_psi).abs() <= 1e-8 * want_psi.abs(), "Δh_ψ = {dpsi}, hand {want_psi}");
    // With f = ky = kx = 0 nothing cancels and the forcing is the quadratic term alone: 1e-12.
    for n in ["f", "ky", "kx"] {
        values[dry_model.param_id(n).unwrap().index()] = 0.0;
    }
    let hd = h(&dry, &values);
    assert!((hd[0] - want_y).abs() <= 1e-12 * want_y.abs(), "h_y = {}, hand {want_y}", hd[0]);
    // h_ψ ∝ ξxL² − ξxR² = 4 (γ y/r0)(1 − cos ψ): the derivation forms cos ψ − r/r0 from
    // cos ψ ≈ 1, so 1 − cos ψ = 4.5e-6 carries a rounding of 1e-16/4.5e-6 ≈ 2e-11: 1e-10.
    let want_psi = f1 * d * 4.0 * (g * y / r0) * 2.0 * (psi / 2.0).sin().powi(2);
    assert!((hd[1] - want_psi).abs() <= 1e-10 * want_psi.abs(), "h_ψ = {}, hand {want_psi}", hd[1]);
    // The seed's small-angle form, −f1 ψ εx² per wheel with εx = ∓γ y/r0: equal up to the size
    // of cos ψ − 1 against γ y/r0 (4.5e-6 vs 2.2e-4: 2 % in ξx, ±, so 4e-4 in the sum of
    // squares) and O(ψ²) in sin ψ: 1e-3.
    let seed = -f1 * psi * 2.0 * (g * y / r0).powi(2);
    assert!((dy - seed).abs() <= 1e-3 * seed.abs(), "Δh_y = {dy}, seed {seed}");
}

/// `kalker(E, nu, wheel_radius, rail_radius)`: the linear matrices carry f11 = G a b C11,
/// f22 = G a b C22 with the semi-axes from the Hertz ellipse (A = 1/(2 r0) = 1.111 1/m,
/// B = (1/0.5 + 1/0.3)/2 = 2.667 1/m) and C_ij from the table at a/b and ν = 0.3:
/// B_yy = 2 f22/V, B_ψψ = 2 f11 d²/V, C_yψ = −2 f22, C_ψy = 2 f11 d γ/r0 (1e-12: the same
/// numbers through expressions). E and N stay symbolic: f ∝ G (N/E*)^{2/3} ∝ E^{1/3} N^{2/3}.
#[test]
fn kalker_coefficients_enter_the_linear_matrices() {
    let path = fixture("creep_kalker.rail");
    let model = rail_dsl::load(&path).map_err(|r| r.render()).unwrap().model;
    let eom = derive(&model);
    let mut values = model.param_values();
    let p = |values: &[f64], n: &str| param(&model, values, n);
    let (e, nu, n, r0, d, g, v) = (
        p(&values, "E"),
        p(&values, "nu"),
        p(&values, "N0"),
        p(&values, "r0"),
        p(&values, "d"),
        p(&values, "gamma"),
        p(&values, "V"),
    );
    let shape = kalker::hertz_shape(1.0 / (2.0 * r0), 0.5 * (1.0 / 0.5 + 1.0 / 0.3)).unwrap();
    // B > A: the major axis is along the rail.
    assert!(shape.a > shape.b);
    let [c11, c22, _] = kalker::creep_coefficients(shape.a / shape.b, nu).unwrap();
    let e_star = e / (2.0 * (1.0 - nu * nu));
    let ab = shape.a * shape.b * (n / e_star).powf(2.0 / 3.0);
    let gm = e / (2.0 * (1.0 + nu));
    let (f11, f22) = (gm * ab * c11, gm * ab * c22);
    // Order of magnitude: a few mm semi-axes, f ≈ 1e7 N for 60 kN (Kalker's values for a
    // passenger wheel are 0.8e7 to 1.2e7 N).
    assert!((5e6..2e7).contains(&f11) && (5e6..2e7).contains(&f22), "f11 = {f11}, f22 = {f22}");
    let [_, b, c] = eom.linear_at(&values);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs();
    assert!(close(b[0], 2.0 * f22 / v), "B_yy {} vs {}", b[0], 2.0 * f22 / v);
    assert!(close(b[3], 2.0 * f11 * d * d / v), "B_ψψ {} vs {}", b[3], 2.0 * f11 * d * d / v);
    assert!(close(c[1], -2.0 * f22), "C_yψ {} vs {}", c[1], -2.0 * f22);
    assert!(close(c[2], 2.0 * f11 * d * g / r0), "C_ψy {} vs {}", c[2], 2.0 * f11 * d * g / r0);
    // Doubling E multiplies f by 2^{1/3}, doubling N by 2^{2/3} (the shape stays).
    values[model.param_id("E").unwrap().index()] = 2.0 * e;
    let [_, b2, _] = eom.linear_at(&values);
    assert!((b2[0] / b[0] - 2f64.powf(1.0 / 3.0)).abs() < 1e-12, "{}", b2[0] / b[0]);
    values[model.param_id("E").unwrap().index()] = e;
    values[model.param_id("N0").unwrap().index()] = 2.0 * n;
    let [_, b3, _] = eom.linear_at(&values);
    assert!((b3[0] / b[0] - 2f64.powf(2.0 / 3.0)).abs() < 1e-12, "{}", b3[0] / b[0]);
}

/// Bad combinations are errors at the wheelset, with a reason.
#[test]
fn unsupported_combinations_are_diagnosed_at_the_wheelset() {
    let path = fixture("creep_kalker.rail");
    let text = std::fs::read_to_string(&path).unwrap();
    let label = path.display().to_string();
    let line_of = |t: &str, pat: &str| t.lines().position(|l| l.contains(pat)).unwrap() + 1;
    // A nearly flat rail head and wheel: A/B = 1.11/0.00505 = 220, b/a ≈ 0.03 < 0.1.
    let slender =
        text.replace("wheel_radius = 0.5 m, rail_radius = 0.3 m", "wheel_radius = 10000 m, rail_radius = 100 m");
    let model = rail_dsl::load_source(&label, &slender).unwrap().model;
    let err = mechanics::derive(&model, &DeriveOptions::default()).unwrap_err();
    assert_eq!(err.len(), 1);
    assert!(err[0].message.contains("too slender for Kalker's table"), "{}", err[0].message);
    let (line, _) = rail_dsl::diag::line_col(&slender, err[0].span.start as usize);
    assert_eq!(line, line_of(&slender, "wheelset axle {"));
    // spin_creep with a law that has no spin coefficient.
    let path = fixture("creep_wheelset.rail");
    let text = std::fs::read_to_string(&path).unwrap().replace("load N0", "load N0  spin_creep on");
    let model = rail_dsl::load_source(&path.display().to_string(), &text).unwrap().model;
    let err = mechanics::derive(&model, &DeriveOptions::default()).unwrap_err();
    assert!(err[0].message.contains("no spin coefficient"), "{}", err[0].message);
    let (line, _) = rail_dsl::diag::line_col(&text, err[0].span.start as usize);
    assert_eq!(line, line_of(&text, "wheelset axle {"));
}
