//! The nonlinear equations M(q) q̈ = h(q, q̇, t) against their linearisation, the parameter
//! derivatives of the linear matrices, and the nonlinear parts of the language (profile table,
//! dead-band flange spring, track irregularity).

mod support;

use rail_codegen::mechanics::{self, DeriveOptions};
use support::{load_fixture, load_model};

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn forcing_linearises_to_minus_b_and_c() {
    // M(q) q̈ = h(q, q̇) and M q̈ + B q̇ + C q = 0 about q = q̇ = 0, so ∂h/∂q = −C, ∂h/∂q̇ = −B
    // (h(0) = 0). Central differences with ε = 1e-6 m or rad: truncation ε² ~ 1e-12 relative,
    // round-off ~1e-16 |h|/ε ~ 1e-10 of the matrix scale; 1e-7 leaves a margin.
    for name in ["bogie_two_axle.rail", "top_inverted.rail", "wheelset_balancer.rail"] {
        let model = load_model(name);
        let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
        let n = eom.n();
        let p = model.param_values();
        let [m0, b0, c0] = eom.linear_at(&p);
        let h = |q: &[f64], qd: &[f64]| {
            let vars = eom.symbols.values(eom.arena.n_vars(), &p, q, qd, 0.0);
            eom.arena.eval_many(&eom.forcing, &vars)
        };
        let mass_at_rest = {
            let vars = eom.symbols.values(eom.arena.n_vars(), &p, &vec![0.0; n], &vec![0.0; n], 0.0);
            eom.arena.eval_many(&eom.mass, &vars)
        };
        assert_eq!(mass_at_rest, m0, "{name}: M(0)");
        let eps = 1e-6;
        let zero = vec![0.0; n];
        for j in 0..n {
            let mut up = zero.clone();
            let mut down = zero.clone();
            up[j] = eps;
            down[j] = -eps;
            for (what, mat, hp, hm) in
                [("C", &c0, h(&up, &zero), h(&down, &zero)), ("B", &b0, h(&zero, &up), h(&zero, &down))]
            {
                for i in 0..n {
                    let slope = (hp[i] - hm[i]) / (2.0 * eps);
                    assert!(
                        (slope + mat[i * n + j]).abs() <= 1e-7 * max_abs(mat).max(1e-300),
                        "{name}: −∂h{i}/∂q{j} = {} but {what} = {}",
                        -slope,
                        mat[i * n + j]
                    );
                }
            }
        }
    }
}

#[test]
fn parameter_derivatives_match_central_differences() {
    // ∂M/∂p, ∂B/∂p, ∂C/∂p are exact symbolic derivatives; the entries are rational in the
    // parameters, so a central difference with δ = 1e-5 p agrees to ~δ² = 1e-10 relative.
    let model = load_model("wheelset_balancer.rail");
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let p0 = model.param_values();
    let vars = eom.symbols.values(eom.arena.n_vars(), &p0, &[], &[], 0.0);
    for (k, param) in model.params.iter().enumerate() {
        let delta = 1e-5 * param.value.abs();
        let mut up = p0.clone();
        let mut down = p0.clone();
        up[k] += delta;
        down[k] -= delta;
        let (lu, ld) = (eom.linear_at(&up), eom.linear_at(&down));
        for mat in 0..3 {
            let exact = eom.arena.eval_many(&eom.linear.dparam[k][mat], &vars);
            let scale = max_abs(&lu[mat]) / param.value.abs();
            for i in 0..exact.len() {
                let fd = (lu[mat][i] - ld[mat][i]) / (2.0 * delta);
                assert!(
                    (fd - exact[i]).abs() <= 1e-8 * scale.max(1e-300),
                    "∂{}/∂{}[{i}] = {} but the central difference gives {fd}",
                    ["M", "B", "C"][mat],
                    param.name,
                    exact[i]
                );
            }
        }
    }
}

#[test]
fn profile_table_flange_and_track_input() {
    let model = load_fixture("wheelset_flange.rail");
    let d = mechanics::derive_detailed(&model, &DeriveOptions::default()).unwrap();
    let eom = &d.eom;
    let p = model.param_values();
    let val = |n: &str| p[model.param_id(n).unwrap().index()];

    // About the centre the table has slope γ = 0.05 and the flange no stiffness: the linear
    // matrices are seed eq. 3's, as for the conical wheelset_suspended with the same numbers.
    let cone = load_model("wheelset_suspended.rail");
    let cone_eom = mechanics::derive(&cone, &DeriveOptions::default()).unwrap();
    let want = cone_eom.linear_at(&cone.param_values());
    let got = eom.linear_at(&p);
    for k in 0..3 {
        for i in 0..4 {
            // Same products of the same numbers; the table's slope 0.05 comes from
            // 0.0005/0.01, one rounding: 1e-14 relative.
            assert!((got[k][i] - want[k][i]).abs() <= 1e-14 * max_abs(&want[k]), "{k} {i}");
        }
    }

    // Rolling radii at y = 8 mm: Δr(8 mm) = 0.05·5 mm + 0.25·3 mm = 1 mm; right Δr(−8 mm) = −1 mm.
    let n_vars = eom.arena.n_vars();
    let vars = eom.symbols.values(n_vars, &p, &[0.008, 0.0], &[0.0, 0.0], 0.0);
    let r0 = val("r0");
    let wheels = &d.contacts[0].wheels;
    assert!((eom.arena.eval(wheels[0].rolling_radius, &vars) - (r0 + 0.001)).abs() < 1e-15);
    assert!((eom.arena.eval(wheels[1].rolling_radius, &vars) - (r0 - 0.001)).abs() < 1e-15);

    // Flange: ∂Π/∂y = 2 ky y + kf (|y| − 8 mm) sign(y) beyond the clearance, 2 ky y inside.
    let (ky, kf) = (val("ky"), val("kf"));
    for (y, want) in
        [(0.005, 2.0 * ky * 0.005), (0.012, 2.0 * ky * 0.012 + kf * 0.004), (-0.012, -2.0 * ky * 0.012 - kf * 0.004)]
    {
        let vars = eom.symbols.values(n_vars, &p, &[y, 0.0], &[0.0, 0.0], 0.0);
        let got = eom.arena.eval(d.terms[0].potential, &vars);
        // Sums of two products: 1e-12 relative.
        assert!((got - want).abs() <= 1e-12 * want.abs(), "y = {y}: ∂Π/∂y = {got}, want {want}");
    }

    // Track input y_t = a sin(2π V t/L) (x_w = 0). Centred wheelset, t = 0.1 s: |y_t| < 5 mm, in
    // the table's middle segment, so ξx = ∓Δr(∓y_t)/r0 = ±γ y_t/r0 exactly, and
    //   h_ψ = Q_ψ = (d f/r0)(Δr(y_t) − Δr(−y_t)) = 2 d f γ y_t/r0,  h_y = 0.
    let (a, l, v, t) = (val("a"), val("L"), val("V"), 0.1);
    let yt = a * (2.0 * std::f64::consts::PI * v * t / l).sin();
    let vars = eom.symbols.values(n_vars, &p, &[0.0, 0.0], &[0.0, 0.0], t);
    assert!((eom.arena.eval(d.contacts[0].track_signal, &vars) - yt).abs() < 1e-18);
    let h = eom.arena.eval_many(&eom.forcing, &vars);
    let want = 2.0 * val("d") * val("f") * 0.05 * yt / r0;
    assert!((h[1] - want).abs() <= 1e-9 * want.abs(), "h_ψ = {}, want {want}", h[1]);
    assert!(h[0].abs() <= 1e-9 * want.abs(), "h_y = {}", h[0]);
}
