//! The derivation of the wheelset models against seed wheelset-lyapunov-stability (Verbitskii
//! et al., IJTPE 2021): eq. 3 (suspended wheelset), the creepages of a conical wheelset, and
//! Klingel's kinematic oscillation (section 2).

mod support;

use rail_codegen::mechanics::{self, DeriveOptions};
use support::{Poly, load_model, rel_err};

/// Seed eq. 3, written out as matrices in q = (y, ψ):
///   m ÿ + 2f(ẏ/V − ψ) + 2 ky y = 0
///   J ψ̈ + 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ = 0
/// so M = diag(m, J), B = diag(2f/V, 2 f d²/V), C = [[2 ky, −2f], [2 f d γ/r0, 2 kx b²]].
fn seed_eq3(p: &dyn Fn(&str) -> f64) -> [Vec<f64>; 3] {
    let (m, j, f, v) = (p("m"), p("J"), p("f"), p("V"));
    let (d, r0, g, ky, kx, b) = (p("d"), p("r0"), p("gamma"), p("ky"), p("kx"), p("b"));
    [
        vec![m, 0.0, 0.0, j],
        vec![2.0 * f / v, 0.0, 0.0, 2.0 * f * d * d / v],
        vec![2.0 * ky, -2.0 * f, 2.0 * f * d * g / r0, 2.0 * kx * b * b],
    ]
}

#[test]
fn wheelset_suspended_equals_seed_eq3_at_two_parameter_sets() {
    let model = load_model("wheelset_suspended.rail");
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let defaults = model.param_values();
    // A second set far from the defaults, every parameter changed.
    let mut other = defaults.clone();
    for (name, v) in [
        ("m", 1800.0),
        ("J", 1100.0),
        ("r0", 0.5),
        ("d", 0.7175),
        ("gamma", 0.2),
        ("f", 9.0e6),
        ("ky", 2.5e6),
        ("kx", 1.1e6),
        ("b", 0.9),
        ("V", 55.0),
    ] {
        other[model.param_id(name).unwrap().index()] = v;
    }
    for values in [&defaults, &other] {
        let p = |n: &str| values[model.param_id(n).unwrap().index()];
        let got = eom.linear_at(values);
        let want = seed_eq3(&p);
        for (k, name) in ["M", "B", "C"].iter().enumerate() {
            for i in 0..4 {
                // The entries are a few products of the parameters: 1e-12 relative to the
                // matrix scale covers their round-off.
                let scale = want[k].iter().fold(0.0f64, |a, x| a.max(x.abs()));
                assert!(
                    (got[k][i] - want[k][i]).abs() <= 1e-12 * scale,
                    "{name}[{i}] = {} but seed eq. 3 gives {}",
                    got[k][i],
                    want[k][i]
                );
            }
        }
    }
}

#[test]
fn wheelset_suspended_equals_seed_eq3_symbolically() {
    let model = load_model("wheelset_suspended.rail");
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let mut a = eom.arena.clone();
    let var = |a: &mut rail_codegen::sym::Arena, n: &str| {
        let id = eom.symbols.params[model.param_id(n).unwrap().index()];
        a.var_expr(id)
    };
    let (m, j, f, v) = (var(&mut a, "m"), var(&mut a, "J"), var(&mut a, "f"), var(&mut a, "V"));
    let (d, r0, g) = (var(&mut a, "d"), var(&mut a, "r0"), var(&mut a, "gamma"));
    let (ky, kx, b) = (var(&mut a, "ky"), var(&mut a, "kx"), var(&mut a, "b"));
    let z = a.zero();
    let inv_v = a.powi(v, -1);
    let inv_r0 = a.powi(r0, -1);
    let d2 = a.powi(d, 2);
    let b2 = a.powi(b, 2);
    // Seed eq. 3 as expressions (see `seed_eq3`).
    let two = a.num(2.0);
    let m_want = [m, z, z, j];
    let b_want = [a.mul(&[two, f, inv_v]), z, z, a.mul(&[two, f, d2, inv_v])];
    let c_want = {
        let m2 = a.num(-2.0);
        [a.mul(&[two, ky]), a.mul(&[m2, f]), a.mul(&[two, f, d, g, inv_r0]), a.mul(&[two, kx, b2])]
    };
    for (name, got, want) in [("M", &eom.linear.m, m_want), ("B", &eom.linear.b, b_want), ("C", &eom.linear.c, c_want)]
    {
        for i in 0..4 {
            let diff = a.sub(got[i], want[i]);
            assert!(
                a.is_zero(diff),
                "{name}[{i}]: derived {:?} − seed {:?} does not simplify to 0: {:?}",
                a.node(got[i]),
                a.node(want[i]),
                a.node(diff)
            );
        }
    }
}

/// Derivative of `e` with respect to the named variable, at q = q̇ = 0 and the defaults.
fn slope_at_rest(d: &mechanics::Derivation, e: rail_codegen::sym::ExprId, var: &str, values: &[f64]) -> f64 {
    let mut a = d.eom.arena.clone();
    let v = a.find_var(var).unwrap_or_else(|| panic!("no variable {var}"));
    let de = a.diff(e, v);
    let vars = d.eom.symbols.values(a.n_vars(), values, &[], &[], 0.0);
    a.eval(de, &vars)
}

#[test]
fn creepages_are_the_conical_wheelset_expressions() {
    // Conical wheelset, yaw ψ, lateral y, rolling radii r0 ± γ y, spin β̇ = V/r0:
    //   v_P·e_x = V cos ψ + ẏ sin ψ ∓ d ψ̇ − (V/r0)(r0 ± γ y)  →  ξx = ∓(γ y/r0 + d ψ̇/V)
    //   v_P·e_y = −V sin ψ + ẏ cos ψ                           →  ξy = ẏ/V − ψ
    // and with the normal n ∝ (0, ∓γ, 1): φ = (ψ̇ ∓ γ V/r0)/(V sqrt(1 + γ²)).
    let model = load_model("wheelset_suspended.rail");
    let d = mechanics::derive_detailed(&model, &DeriveOptions::default()).unwrap();
    let values = model.param_values();
    let p = |n: &str| values[model.param_id(n).unwrap().index()];
    let (v, dd, r0, g) = (p("V"), p("d"), p("r0"), p("gamma"));
    let wheels = &d.contacts[0].wheels;
    let vars = d.eom.symbols.values(d.eom.arena.n_vars(), &values, &[], &[], 0.0);
    for (side, sign) in [(0, 1.0), (1, -1.0)] {
        let c = wheels[side].creepages;
        // Linear coefficients: exact products of the parameters, so 1e-12 relative.
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs().max(1e-300);
        // At rest ξx = (V − (V/r0) r0)/V: zero up to one rounding of a ratio of order 1.
        assert!(d.eom.arena.eval(c.longitudinal, &vars).abs() < 1e-15, "ξx at rest");
        assert!(d.eom.arena.eval(c.lateral, &vars).abs() < 1e-15, "ξy at rest");
        assert!(close(slope_at_rest(&d, c.longitudinal, "y", &values), -sign * g / r0));
        assert!(close(slope_at_rest(&d, c.longitudinal, "psi_dot", &values), -sign * dd / v));
        assert_eq!(slope_at_rest(&d, c.longitudinal, "psi", &values), 0.0);
        assert_eq!(slope_at_rest(&d, c.longitudinal, "y_dot", &values), 0.0);
        assert!(close(slope_at_rest(&d, c.lateral, "y_dot", &values), 1.0 / v));
        assert!(close(slope_at_rest(&d, c.lateral, "psi", &values), -1.0));
        assert_eq!(slope_at_rest(&d, c.lateral, "y", &values), 0.0);
        let phi0 = d.eom.arena.eval(c.spin, &vars);
        assert!(close(phi0, -sign * g / (r0 * (1.0 + g * g).sqrt())), "φ at rest {phi0}");
        assert!(close(slope_at_rest(&d, c.spin, "psi_dot", &values), 1.0 / (v * (1.0 + g * g).sqrt())));
    }
}

#[test]
fn free_wheelset_hunts_at_the_klingel_wavelength_for_large_creep() {
    // Kinematic oscillation (seed section 2): ẏ = Vψ, ψ̇ = −Vγ y/(d r0), so ω = V sqrt(γ/(d r0))
    // and L = 2π V/ω = 2π sqrt(d r0/γ). The dynamic roots approach it as 1/f: with the default
    // f = 1e8 N the model's doc gives 3e-5; at f = 1e12 N the gap is ~3e-9, well inside 1e-6.
    let model = load_model("wheelset_free.rail");
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let mut values = model.param_values();
    values[model.param_id("f").unwrap().index()] = 1e12;
    let p = |n: &str| values[model.param_id(n).unwrap().index()];
    let [m, b, c] = eom.linear_at(&values);
    let roots = Poly::char_2x2(&m, &b, &c).roots();
    // The oscillatory pair is the one with the largest |Im| among roots of modest size (the
    // two creep-damped roots are real, of order −f/(mV)).
    let omega = roots.iter().filter(|r| r.1 > 0.0).map(|r| r.1).fold(0.0, f64::max);
    assert!(omega > 0.0, "no oscillatory root in {roots:?}");
    let v = p("V");
    let wavelength = 2.0 * std::f64::consts::PI * v / omega;
    let klingel = 2.0 * std::f64::consts::PI * (p("d") * p("r0") / p("gamma")).sqrt();
    assert!(rel_err(wavelength, klingel) < 1e-6, "wavelength {wavelength} m, Klingel {klingel} m, roots {roots:?}");
}
