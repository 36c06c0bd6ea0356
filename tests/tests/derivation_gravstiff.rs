//! The gravitational stiffness (`gravitational_stiffness on`, codegen/src/mechanics/normal.rs)
//! and the time-varying wheel load (`input NAME = load sine(...)`), against hand results.
//!
//! Model (normal.rs): in the contact frame (e_u forward, e_a along the axle, e_n up; for a yaw
//! ψ, e_u = (cos ψ, sin ψ, 0), e_a = (−sin ψ, cos ψ, 0)), wheel σ (+1 left, −1 right) touches
//! the knife-edge rail at lateral σd (+ y_t) where the rail line meets its tangent cone
//! R(a) = r − σ s (a − w), s = tan δ the profile slope, w = σd − y, and the rail pushes along
//! the cone's normal with the vertical component N:
//!   F = N (u*/z*, σ s R*/z*, 1),  ρ = (u*, a*, z*)  (contact-frame components).
//! To first order in ψ (from t* = (R0 g − p0_u τ_u)/(τ_u² − g²), g = σ s sin ψ,
//! p0 = w (sin ψ, cos ψ), τ = (cos ψ, −sin ψ)): t* ≈ ψ (σ s r − w), so
//!   u* ≈ σ s r ψ,  a* ≈ w,  z* ≈ −r,  F ≈ N (−σ s ψ, −σ s, 1)
//! (the contact runs forward round the left wheel, back round the right one, and the normal
//! leans with it). Virtual power, with ∂v_P/∂ẏ = e_y and ∂v_P/∂ψ̇ = e_z × ρ:
//!   Q_y = F·e_y = Σ_σ (F_u sin ψ + F_a cos ψ) ≈ Σ_σ (−σ s_σ N)
//!       = N (s_R − s_L)                           (exact at ψ = 0)
//!   Q_ψ = (ρ × F)_z = Σ_σ (u* F_a − a* F_u) ≈ Σ_σ [σ s r ψ (−σ s N) − σ d (−σ s N ψ)]
//!       = 2 N s (d − s r) ψ.
//! With s_L = Δr'(y), s_R = Δr'(−y): ∂Q_y/∂y = −2 N Δr''(0), ∂Q_y/∂ψ = 0 (F_a is even in ψ),
//! ∂Q_ψ/∂y = 0 (Q_ψ = 0 at ψ = 0 for every y), and nothing depends on q̇. Hence, since the
//! contact forces enter E = … − Q:
//!   C(on) − C(off) = [[2 N Δr''(0), 0], [0, −2 N s (d − s r)]],  M and B unchanged.
//! This is the classical pair (Wickens; Garg & Dukkipati ch. 4; Knothe & Stichel): the lateral
//! gravitational stiffness W ε/d with ε = d Δr''(0) (zero for a cone: constant contact angle,
//! and no roll in this geometry), and the yaw gravitational stiffness −W d λ (W = 2N, λ = s),
//! which ours has with the factor (1 − s r/d) from the contact's height r below the axle
//! (λ r0/d = 3 % for the defaults). It is symmetric: a potential (K) term, N (skew) unchanged.

use std::path::PathBuf;

use nalgebra::Matrix4;
use rail_codegen::eom::Eom;
use rail_codegen::mechanics::{self, DeriveOptions};
use rail_codegen::tape_compile::tape_model_from_eom;
use rail_dsl::ir;
use rail_runtime::{Model as _, SecondOrder};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/models").join(name)
}

fn load(path: &std::path::Path) -> ir::Model {
    match rail_dsl::load(path) {
        Ok(l) => l.model,
        Err(r) => panic!("{}", r.render()),
    }
}

fn derive(model: &ir::Model) -> Eom {
    mechanics::derive(model, &DeriveOptions::default()).unwrap_or_else(|d| panic!("{d:?}"))
}

/// The model derived with the gravitational stiffness as in the file (on) and switched off.
fn on_and_off(model: &ir::Model) -> (Eom, Eom) {
    let mut off = model.clone();
    for ws in &mut off.wheelsets {
        ws.gravitational_stiffness = false;
    }
    (derive(model), derive(&off))
}

fn with(model: &ir::Model, sets: &[(&str, f64)]) -> Vec<f64> {
    let mut p = model.param_values();
    for &(name, v) in sets {
        p[model.param_id(name).unwrap_or_else(|| panic!("no parameter {name}")).index()] = v;
    }
    p
}

fn forcing(eom: &Eom, p: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<f64> {
    let vars = eom.symbols.values(eom.arena.n_vars(), p, q, qd, t);
    eom.arena.eval_many(&eom.forcing, &vars)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// C(on) − C(off) of the cone: only C_ψψ changes, by −2 N γ (d − γ r0), at the defaults and at a
/// second parameter set; M and B are unchanged; the change is symmetric.
#[test]
fn cone_gives_the_yaw_gravitational_stiffness() {
    let model = load(&fixture("gravstiff_cone.rail"));
    let (on, off) = on_and_off(&model);
    assert_eq!(model.coords.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["y", "psi"]);
    for sets in [vec![], vec![("gamma", 0.15), ("N0", 80e3), ("r0", 0.5), ("d", 0.7), ("V", 50.0), ("f", 9e6)]] {
        let p = with(&model, &sets);
        let g = |n: &str| p[model.param_id(n).unwrap().index()];
        let (n0, s, d, r0) = (g("N0"), g("gamma"), g("d"), g("r0"));
        // Defaults: −2 · 50e3 · 0.05 · (0.75 − 0.05 · 0.45) = −3637.5 N·m/rad (classical
        // −W d λ = −3750).
        let want_psi = -2.0 * n0 * s * (d - s * r0);
        if sets.is_empty() {
            assert!((want_psi + 3637.5).abs() < 1e-9);
        }
        let [m_on, b_on, c_on] = on.linear_at(&p);
        let [m_off, b_off, c_off] = off.linear_at(&p);
        let dc: Vec<f64> = c_on.iter().zip(&c_off).map(|(a, b)| a - b).collect();
        // C entries are ~1e6 and the change ~4e3: the subtraction leaves ~1e-10 of rounding,
        // below 1e-12 of the change.
        let tol = 1e-12 * want_psi.abs();
        let want = [0.0, 0.0, 0.0, want_psi];
        for k in 0..4 {
            assert!((dc[k] - want[k]).abs() <= tol, "{sets:?}: ΔC[{k}] = {}, hand {}", dc[k], want[k]);
        }
        // M and B do not see the normal forces (they depend on q only): equal to round-off of
        // the matrix scale.
        for (x, y) in [(&m_on, &m_off), (&b_on, &b_off)] {
            let scale = max_abs(y);
            for (a, b) in x.iter().zip(y.iter()) {
                assert!((a - b).abs() <= 1e-14 * scale, "{sets:?}: M or B changed: {a} vs {b}");
            }
        }
        // The change is symmetric (a potential term): the skew (circulatory) part is unchanged.
        let (_, n_on) = mechanics::force_structure(&c_on, 2);
        let (_, n_off) = mechanics::force_structure(&c_off, 2);
        for (a, b) in n_on.iter().zip(&n_off) {
            assert!((a - b).abs() <= tol, "{sets:?}: N changed: {a} vs {b}");
        }
    }
}

/// The table profile: slope 0.05 through 0 (so ΔC as the cone with s = 0.05, and no lateral
/// term: the piecewise-linear Δr has Δr'' = 0), and beyond the breakpoint at 2 mm the contact
/// angles differ: at y = 5 mm, ψ = 0, s_L = Δr'(5 mm) = 0.15, s_R = Δr'(−5 mm) = 0.05, so the
/// normal forces add Q_y = N (s_R − s_L) = −0.1 N = −5000 N (restoring) and no yaw moment.
#[test]
fn table_profile_takes_the_contact_angle_from_its_slope() {
    let model = load(&fixture("gravstiff_table.rail"));
    let (on, off) = on_and_off(&model);
    let p = model.param_values();
    let g = |n: &str| p[model.param_id(n).unwrap().index()];
    let (n0, d, r0) = (g("N0"), g("d"), g("r0"));
    let s = 0.05;
    let want_psi = -2.0 * n0 * s * (d - s * r0);
    let dc: Vec<f64> = on.linear_at(&p)[2].iter().zip(&off.linear_at(&p)[2]).map(|(a, b)| a - b).collect();
    // As in the cone test: rounding of ~1e6 entries, 1e-12 of the change.
    let tol = 1e-12 * want_psi.abs();
    for (k, want) in [0.0, 0.0, 0.0, want_psi].into_iter().enumerate() {
        assert!((dc[k] - want).abs() <= tol, "ΔC[{k}] = {}, hand {want}", dc[k]);
    }
    let q = [0.005, 0.0];
    let dh: Vec<f64> = forcing(&on, &p, &q, &[0.0, 0.0], 0.0)
        .iter()
        .zip(&forcing(&off, &p, &q, &[0.0, 0.0], 0.0))
        .map(|(a, b)| a - b)
        .collect();
    // h = −E|_{q̈=0} contains +Q: Δh_y = N (s_R − s_L). The forcing is ~1e4 N, so 1e-12 of it.
    let want_y = n0 * (0.05 - 0.15);
    assert!((dh[0] - want_y).abs() <= 1e-12 * 2e4, "Δh_y = {}, hand {want_y}", dh[0]);
    assert!(dh[1].abs() <= 1e-12 * 2e4, "Δh_ψ = {}, hand 0", dh[1]);
}

/// The contact of the tangent cone with the rail, found numerically (bisection on the
/// stationarity condition of R(a(t))² − u(t)², independent of the closed form t*), and the
/// generalised forces (Q_y, Q_ψ) of the two normal forces at lateral position y and yaw ψ.
fn normal_forces_by_search(
    n: f64,
    s_of: impl Fn(f64) -> f64,
    r_of: impl Fn(f64) -> f64,
    d: f64,
    y: f64,
    psi: f64,
) -> [f64; 2] {
    let (sp, cp) = psi.sin_cos();
    let mut q = [0.0; 2];
    for sigma in [1.0, -1.0] {
        // Left: slope and radius at rel = y; right: at −y.
        let (s, r) = (s_of(sigma * y), r_of(sigma * y));
        let w = sigma * d - y;
        let point = |t: f64| {
            let (u, a) = (w * sp + t * cp, w * cp - t * sp);
            (u, a, r - sigma * s * (a - w))
        };
        // d/dt (R² − u²) = 2 R R' − 2 u u', R' = σ s sin ψ, u' = cos ψ: decreasing in t here.
        let slope = |t: f64| {
            let (u, _, rr) = point(t);
            rr * sigma * s * sp - u * cp
        };
        let (mut lo, mut hi) = (-0.5, 0.5);
        assert!(slope(lo) > 0.0 && slope(hi) < 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if slope(mid) > 0.0 { lo = mid } else { hi = mid }
        }
        let (u, a, rr) = point(0.5 * (lo + hi));
        let z = -(rr * rr - u * u).sqrt();
        let (f_u, f_a) = (n * u / z, n * sigma * s * rr / z);
        q[0] += f_u * sp + f_a * cp;
        q[1] += u * f_a - a * f_u;
    }
    q
}

/// At a finite yaw (20 mrad) and lateral displacement (3 mm) the normal forces' generalised
/// forces equal those of the numerically found contact: Δh = Q. Bisection to round-off, the
/// products of a few terms: 1e-9 of N.
#[test]
fn finite_yaw_contact_equals_a_numerical_search() {
    let model = load(&fixture("gravstiff_cone.rail"));
    let (on, off) = on_and_off(&model);
    let p = model.param_values();
    let g = |n: &str| p[model.param_id(n).unwrap().index()];
    let (n0, s, d, r0) = (g("N0"), g("gamma"), g("d"), g("r0"));
    for (y, psi) in [(0.0, 0.02), (0.003, 0.02), (-0.002, -0.05)] {
        let q = [y, psi];
        let on_h = forcing(&on, &p, &q, &[0.0, 0.0], 0.0);
        let off_h = forcing(&off, &p, &q, &[0.0, 0.0], 0.0);
        let want = normal_forces_by_search(n0, |_| s, |rel| r0 + s * rel, d, y, psi);
        for k in 0..2 {
            let got = on_h[k] - off_h[k];
            assert!((got - want[k]).abs() <= 1e-9 * n0, "y = {y}, ψ = {psi}: ΔQ[{k}] = {got}, search {}", want[k]);
        }
        // The first-order estimate Q_ψ ≈ 2 N s (d − s r) ψ holds to O(ψ², y ψ).
        let lin = 2.0 * n0 * s * (d - s * r0) * psi;
        assert!((want[1] - lin).abs() <= 0.02 * lin.abs(), "Q_ψ = {}, linear {lin}", want[1]);
    }
}

/// The largest real part of the eigenvalues of M λ² + B λ + C at speed V.
fn growth_rate(eom: &Eom, p: &mut [f64], speed: usize, v: f64) -> f64 {
    p[speed] = v;
    let [m, b, c] = eom.linear_at(p);
    // M is diagonal here (diag(m, J)): A = [[0, I], [−M⁻¹C, −M⁻¹B]].
    assert!(m[1] == 0.0 && m[2] == 0.0);
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -c[2 * i + j] / m[3 * i];
            a[(2 + i, 2 + j)] = -b[2 * i + j] / m[3 * i];
        }
    }
    a.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
}

/// The speed in 60..200 m/s where the largest real part crosses zero, by bisection.
fn critical_speed(eom: &Eom, p: &mut [f64], speed: usize) -> f64 {
    let (mut lo, mut hi) = (60.0, 200.0);
    assert!(growth_rate(eom, p, speed, lo) < 0.0 && growth_rate(eom, p, speed, hi) > 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if growth_rate(eom, p, speed, mid) < 0.0 { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// V_cr² = α β e / (α² a0 + β² a4 − α β c) of the suspended wheelset (derivation below).
#[allow(clippy::too_many_arguments)]
fn hurwitz_critical_speed(m: f64, j: f64, r0: f64, d: f64, gamma: f64, f: f64, ky: f64, kpsi: f64) -> f64 {
    let alpha = 2.0 * f * (m * d * d + j);
    let beta = 2.0 * f * (kpsi + ky * d * d);
    let e = 4.0 * f * f * d * d;
    let c = m * kpsi + j * ky;
    let a0 = ky * kpsi + 4.0 * f * f * d * gamma / r0;
    (alpha * beta * e / (alpha * alpha * a0 + beta * beta * m * j - alpha * beta * c)).sqrt()
}

/// The critical speed: the gravitational yaw stiffness lowers it, to the Routh–Hurwitz value.
///
/// det(M λ² + B λ + C) with M = diag(m, J), B = diag(2f/V, 2f d²/V),
/// C = [[Ky, −2f], [2f d γ/r0, Kψ]] (Ky = 2ky; Kψ = 2 kx b² − 2 N γ (d − γ r0) when on) is
/// a4 λ⁴ + a3 λ³ + a2 λ² + a1 λ + a0 with a4 = mJ, a3 = α/V, a2 = c + e/V², a1 = β/V,
/// a0 = Ky Kψ + 4f² d γ/r0, α = 2f(m d² + J), β = 2f(Kψ + Ky d²), c = m Kψ + J Ky, e = 4f²d².
/// Hurwitz' a3 a2 a1 − a3² a0 − a1² a4 = 0 gives V_cr² = α β e / (α² a0 + β² a4 − α β c).
/// Defaults: off 116.1895 m/s (the seed's sqrt(τ d r0/γ), equal partial frequencies), on
/// 116.1252 m/s. Direction, by hand: for large f, V_cr² → (d r0/γ)(Kψ + d² Ky)/(J + m d²),
/// increasing in Kψ, and the gravitational yaw stiffness is negative (−3637.5 N·m/rad of
/// 1.6e6): the critical speed drops, by about ½ · 3637.5/3.2875e6 = 5.5e-4 relative.
#[test]
fn gravitational_stiffness_lowers_the_critical_speed_to_the_hurwitz_value() {
    let model = load(&fixture("gravstiff_cone.rail"));
    let (on, off) = on_and_off(&model);
    let speed = model.speed.unwrap().index();
    let p0 = model.param_values();
    let g = |n: &str| p0[model.param_id(n).unwrap().index()];
    let (m, j, r0, d, gamma, f) = (g("m"), g("J"), g("r0"), g("d"), g("gamma"), g("f"));
    let (ky, kx, b, n0) = (2.0 * g("ky"), g("kx"), g("b"), g("N0"));
    let hurwitz = |kpsi: f64| hurwitz_critical_speed(m, j, r0, d, gamma, f, ky, kpsi);
    let k_off = 2.0 * kx * b * b;
    let k_on = k_off - 2.0 * n0 * gamma * (d - gamma * r0);
    let mut found = Vec::new();
    for (eom, kpsi) in [(&off, k_off), (&on, k_on)] {
        let v = critical_speed(eom, &mut p0.clone(), speed);
        // The real part crosses zero with slope ~0.1 s⁻¹ per m/s and the eigenvalues carry
        // ~1e-13 of |λ| ~ 50 s⁻¹ of rounding: the crossing is fixed to ~1e-10 m/s; 1e-8 relative.
        let want = hurwitz(kpsi);
        assert!((v - want).abs() <= 1e-8 * want, "V_cr = {v}, Hurwitz {want}");
        found.push(v);
    }
    assert!((found[0] - 116.1895).abs() < 1e-4 && (found[1] - 116.1252).abs() < 1e-4, "{found:?}");
    assert!(found[1] < found[0]);
}

/// models/wheelset_load.rail through the tape: at y = ψ = 0, ψ̇ = 0, ẏ = v0 the only force is
/// the lateral creep of the two wheels, Y = −f (N/N0)^(2/3) ẏ/V each (creep.rs scales f22 with
/// the contact area ∝ N^(2/3)), with N/N0 = 1 + a sin(2π V t/L):
///   h_y = −2 f (1 + a sin(2π V t/L))^(2/3) v0/V,  h_ψ = 0.
/// At t = 0 (nominal), L/(4V) (1.7 N0) and 3L/(4V) (0.3 N0). A few operations: 1e-12.
#[test]
fn load_input_modulates_the_creep_force_in_both_backends() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_load.rail");
    let model = load(&path);
    let eom = derive(&model);
    let mut tape = tape_model_from_eom(&eom).unwrap();
    let p = model.param_values();
    for (i, &v) in p.iter().enumerate() {
        tape.set_param(i, v);
    }
    let g = |n: &str| p[model.param_id(n).unwrap().index()];
    let (f, v, a, l) = (g("f"), g("V"), g("a_load"), g("L_load"));
    let v0 = 0.01;
    let (q, qd) = ([0.0, 0.0], [v0, 0.0]);
    for t in [0.0, l / (4.0 * v), 3.0 * l / (4.0 * v), 0.37] {
        let ratio: f64 = 1.0 + a * (2.0 * std::f64::consts::PI * v * t / l).sin();
        let want = -2.0 * f * ratio.powf(2.0 / 3.0) * v0 / v;
        let mut h = [f64::NAN; 2];
        tape.forcing_into(t, &q, &qd, &mut h);
        let direct = forcing(&eom, &p, &q, &qd, t);
        for (name, got) in [("tape", h), ("direct", [direct[0], direct[1]])] {
            assert!((got[0] - want).abs() <= 1e-12 * want.abs(), "{name} t = {t}: h_y = {}, hand {want}", got[0]);
            assert!(got[1].abs() <= 1e-12 * want.abs(), "{name} t = {t}: h_ψ = {}, hand 0", got[1]);
        }
    }
    // The linear matrices use the nominal load: B_yy = 2f/V.
    let [_, b, _] = eom.linear_at(&p);
    assert!((b[0] - 2.0 * f / v).abs() <= 1e-12 * b[0], "B_yy = {}", b[0]);
}

/// The varying load scales the normal forces too: with gravitational stiffness, at a yaw
/// ψ = 20 mrad and q̇ = 0, Δh (on − off) is the normal forces' Q at N(t) = N0 (1 + a sin(2πVt/L)),
/// i.e. the search value at N0 times N(t)/N0; the linear C keeps N0.
#[test]
fn load_input_scales_the_normal_forces() {
    let model = load(&fixture("gravstiff_load.rail"));
    let (on, off) = on_and_off(&model);
    let p = model.param_values();
    let g = |n: &str| p[model.param_id(n).unwrap().index()];
    let (n0, s, d, r0, v, a, l) = (g("N0"), g("gamma"), g("d"), g("r0"), g("V"), g("a_load"), g("L_load"));
    let q = [0.001, 0.02];
    let at_n0 = normal_forces_by_search(n0, |_| s, |rel| r0 + s * rel, d, q[0], q[1]);
    for t in [0.0, l / (4.0 * v), 3.0 * l / (4.0 * v)] {
        let ratio = 1.0 + a * (2.0 * std::f64::consts::PI * v * t / l).sin();
        let on_h = forcing(&on, &p, &q, &[0.0, 0.0], t);
        let off_h = forcing(&off, &p, &q, &[0.0, 0.0], t);
        for k in 0..2 {
            let want = ratio * at_n0[k];
            let got = on_h[k] - off_h[k];
            // As in the finite-yaw test: 1e-9 of N.
            assert!((got - want).abs() <= 1e-9 * n0, "t = {t}: ΔQ[{k}] = {got}, hand {want}");
        }
    }
    let dc = on.linear_at(&p)[2][3] - off.linear_at(&p)[2][3];
    let want = -2.0 * n0 * s * (d - s * r0);
    assert!((dc - want).abs() <= 1e-12 * want.abs(), "ΔC_ψψ = {dc}, hand {want}");
}

/// With the switch off a `load` alone adds no normal forces: C is the seed's eq. 3.
#[test]
fn load_without_the_switch_leaves_the_linear_matrices() {
    let model = load(&fixture("gravstiff_cone.rail"));
    let (_, off) = on_and_off(&model);
    let p = model.param_values();
    let g = |n: &str| p[model.param_id(n).unwrap().index()];
    let c = &off.linear_at(&p)[2];
    // C = [[2ky, −2f], [2 f d γ/r0, 2 kx b²]] (seed eq. 3).
    let want =
        [2.0 * g("ky"), -2.0 * g("f"), 2.0 * g("f") * g("d") * g("gamma") / g("r0"), 2.0 * g("kx") * g("b").powi(2)];
    for k in 0..4 {
        assert!((c[k] - want[k]).abs() <= 1e-12 * max_abs(&want), "C[{k}] = {}, seed {}", c[k], want[k]);
    }
}

/// models/wheelset_load.rail: its linear matrices (nominal load) have the Hurwitz critical speed
/// 105.80 m/s quoted in its header (kx = 0.5 MN/m: unequal partial frequencies, so V_cr depends
/// on f), and frozen at the extreme loads 0.3 N0 and 1.7 N0 (f times 0.3^(2/3), 1.7^(2/3)) it
/// would be 108.93 and 105.42 m/s: the quasi-static bound the Floquet analysis is compared with.
/// Tolerance as in the gravitational-stiffness critical-speed test.
#[test]
fn wheelset_load_has_the_quoted_critical_speeds() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_load.rail");
    let model = load(&path);
    let eom = derive(&model);
    let speed = model.speed.unwrap().index();
    let p0 = model.param_values();
    let g = |n: &str| p0[model.param_id(n).unwrap().index()];
    let (m, j, r0, d, gamma, f) = (g("m"), g("J"), g("r0"), g("d"), g("gamma"), g("f"));
    let (ky, kpsi) = (2.0 * g("ky"), 2.0 * g("kx") * g("b").powi(2));
    for (ratio, quoted) in [(1.0f64, 105.80), (0.3, 108.93), (1.7, 105.42)] {
        let mut p = p0.clone();
        let fr = f * ratio.powf(2.0 / 3.0);
        p[model.param_id("f").unwrap().index()] = fr;
        let v = critical_speed(&eom, &mut p, speed);
        let want = hurwitz_critical_speed(m, j, r0, d, gamma, fr, ky, kpsi);
        assert!((v - want).abs() <= 1e-8 * want, "N/N0 = {ratio}: V_cr = {v}, Hurwitz {want}");
        assert!((v - quoted).abs() < 0.005, "N/N0 = {ratio}: V_cr = {v}, quoted {quoted}");
    }
}
