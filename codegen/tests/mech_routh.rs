//! Routh's elimination of the cyclic coordinates: the gyroscopic top, the apparent mass of a
//! sprung mass on a freely rolling cart, and the diagnostics for coordinates that are not
//! cyclic.

mod support;

use rail_codegen::mechanics::{self, CyclicTreatment, DeriveOptions};
use support::{Poly, load_fixture, load_model, rel_err};

const ROUTH: DeriveOptions = DeriveOptions { cyclic: CyclicTreatment::Routh };
const PRESCRIBED: DeriveOptions = DeriveOptions { cyclic: CyclicTreatment::Prescribed };

#[test]
fn inverted_top_gyroscopic_and_potential_matrices() {
    // Orientation Rx(α) Ry(β) Rz(φ), spin φ cyclic at rate ω, inertia diag(A − m l², A − m l², C)
    // about the centre, centre at R (0, 0, l). With ω_z = φ̇ + α̇ sin β the Routhian is
    //   R = ½ A (α̇² cos²β + β̇²) + ... + C ω α̇ sin β − ½ C ω²,   Π = m g l cos α cos β,
    // so to first order A q̈ + G q̇ + K q = 0 with
    //   G = [[0, C ω], [−C ω, 0]]  (from R1 = C ω α̇ sin β),   K = −m g l I.
    let model = load_model("top_inverted.rail");
    let values = model.param_values();
    let p = |n: &str| values[model.param_id(n).unwrap().index()];
    let (a, c, w, m, l) = (p("A"), p("C"), p("omega"), p("m"), p("l"));
    let g = 9.80665;
    for opts in [ROUTH, PRESCRIBED] {
        let eom = mechanics::derive(&model, &opts).unwrap();
        let [mm, b, k] = eom.linear_at(&values);
        let (d, gyro) = mechanics::force_structure(&b, 2);
        let (kk, n) = mechanics::force_structure(&k, 2);
        // Products of a few parameters: 1e-12 relative covers the round-off.
        let tol = 1e-12;
        for (got, want) in mm.iter().zip([a, 0.0, 0.0, a]) {
            assert!((got - want).abs() <= tol * a, "{opts:?}: M = {mm:?}");
        }
        for (got, want) in gyro.iter().zip([0.0, c * w, -c * w, 0.0]) {
            assert!((got - want).abs() <= tol * c * w, "{opts:?}: G = {gyro:?}");
        }
        for (got, want) in kk.iter().zip([-m * g * l, 0.0, 0.0, -m * g * l]) {
            assert!((got - want).abs() <= tol * m * g * l, "{opts:?}: K = {kk:?}");
        }
        assert!(d.iter().chain(&n).all(|x| x.abs() <= tol * c * w), "D = {d:?}, N = {n:?}");
    }
}

#[test]
fn inverted_top_routh_and_prescribed_spin_agree() {
    // No coupling of the spin velocity with α̇, β̇ at β = 0 beyond R1, so both treatments give
    // the same linear matrices (the prescribed one adds ½ C α̇² sin²β: second order).
    let model = load_model("top_inverted.rail");
    let values = model.param_values();
    let r = mechanics::derive(&model, &ROUTH).unwrap().linear_at(&values);
    let s = mechanics::derive(&model, &PRESCRIBED).unwrap().linear_at(&values);
    for k in 0..3 {
        for i in 0..4 {
            assert!((r[k][i] - s[k][i]).abs() <= 1e-15 * (1.0 + r[k][i].abs()), "{k} {i}");
        }
    }
}

#[test]
fn inverted_top_is_stable_iff_c2_w2_exceeds_4_a_m_g_l() {
    // det(A λ² I + G λ + K) = (A λ² − m g l)² + C² ω² λ² = 0: λ² real negative (marginal
    // stability) iff C² ω² > 4 A m g l, ω_c = 2 sqrt(A m g l)/C ≈ 94.27 rad/s for the defaults;
    // at ω = 150 rad/s λ = i [C ω ± sqrt(C² ω² − 4 A m g l)]/(2 A) ≈ ±36.783i, ±4.597i.
    let model = load_model("top_inverted.rail");
    let eom = mechanics::derive(&model, &ROUTH).unwrap();
    let mut values = model.param_values();
    let p = |v: &[f64], n: &str| v[model.param_id(n).unwrap().index()];
    let (a, c, m, l) = (p(&values, "A"), p(&values, "C"), p(&values, "m"), p(&values, "l"));
    let mgl = m * 9.80665 * l;
    let w_c = 2.0 * (a * mgl).sqrt() / c;
    assert!((w_c - 94.27).abs() < 0.01);
    let iw = model.param_id("omega").unwrap().index();
    for (w, stable) in [(150.0, true), (0.99 * w_c, false), (1.01 * w_c, true), (80.0, false)] {
        values[iw] = w;
        let [mm, b, k] = eom.linear_at(&values);
        let roots = Poly::char_2x2(&mm, &b, &k).roots();
        let h_max = roots.iter().map(|r| r.0).fold(f64::NEG_INFINITY, f64::max);
        let size = roots.iter().map(|r| r.0.hypot(r.1)).fold(0.0, f64::max);
        // Marginal stability: the real parts vanish up to the root finder's round-off (1e-9 of
        // the root size); instability: a real part of the order of the roots themselves.
        if stable {
            assert!(h_max.abs() <= 1e-9 * size, "ω = {w}: roots {roots:?}");
        } else {
            assert!(h_max > 1e-3 * size, "ω = {w}: roots {roots:?}");
        }
        if w == 150.0 {
            let disc = (c * w).powi(2) - 4.0 * a * mgl;
            let fast = (c * w + disc.sqrt()) / (2.0 * a);
            let slow = (c * w - disc.sqrt()) / (2.0 * a);
            let mut ims: Vec<f64> = roots.iter().map(|r| r.1).filter(|&x| x > 0.0).collect();
            ims.sort_by(f64::total_cmp);
            assert!(rel_err(ims[0], slow) < 1e-9 && rel_err(ims[1], fast) < 1e-9, "{ims:?}");
            assert!((fast - 36.783).abs() < 1e-3 && (slow - 4.597).abs() < 1e-3);
        }
    }
}

#[test]
fn sprung_mass_on_a_free_cart_has_the_reduced_mass_under_routh() {
    // T = ½ m2 ṡ² + ½ m1 (ṡ + ẋ)², p_s = (m1 + m2) ṡ + m1 ẋ = (m1 + m2) V, so
    //   ṡ = V − m1 ẋ/(m1 + m2),  R = T − p_s ṡ = ½ m1 m2/(m1 + m2) ẋ² − ½ (m1 + m2) V²:
    // R2 has the reduced mass μ = m1 m2/(m1 + m2) = 75 kg and ω = sqrt(k/μ) = 11.547 rad/s.
    // With ṡ = V prescribed, T = ½ m1 (V + ẋ)² + const: mass m1 and ω = sqrt(k/m1) = 10 rad/s.
    let model = load_fixture("cart_sprung.rail");
    let values = model.param_values();
    let p = |n: &str| values[model.param_id(n).unwrap().index()];
    let (m1, m2, k) = (p("m1"), p("m2"), p("k"));
    let mu = m1 * m2 / (m1 + m2);

    let routh = mechanics::derive_detailed(&model, &ROUTH).unwrap();
    let [m, b, c] = routh.eom.linear_at(&values);
    assert!(rel_err(m[0], mu) < 1e-14, "M = {m:?}, μ = {mu}");
    assert!(rel_err(c[0], k) < 1e-14 && b[0] == 0.0);
    let omega = (c[0] / m[0]).sqrt();
    assert!(rel_err(omega, (k * (m1 + m2) / (m1 * m2)).sqrt()) < 1e-14);
    // R2 at ẋ = 1 is ½ μ.
    let e = &routh.eom;
    let vars = e.symbols.values(e.arena.n_vars(), &values, &[0.0], &[1.0], 0.0);
    assert!(rel_err(e.arena.eval(e.energies.r2, &vars), 0.5 * mu) < 1e-14);
    // R0 = ½ (m1 + m2) V² (R = R2 + R1 − R0).
    let v = p("V");
    assert!(rel_err(e.arena.eval(e.energies.r0, &vars), 0.5 * (m1 + m2) * v * v) < 1e-14);

    let prescribed = mechanics::derive(&model, &PRESCRIBED).unwrap();
    let [m, _, c] = prescribed.linear_at(&values);
    assert!(rel_err(m[0], m1) < 1e-14, "M = {m:?}");
    assert!(rel_err((c[0] / m[0]).sqrt(), (k / m1).sqrt()) < 1e-14);
}

#[test]
fn wheelset_suspended_routh_and_prescribed_agree() {
    // The spin inertia is symmetric and the forward motion uncoupled: R2 = T2, no R1.
    let model = load_model("wheelset_suspended.rail");
    let values = model.param_values();
    let r = mechanics::derive(&model, &ROUTH).unwrap().linear_at(&values);
    let s = mechanics::derive(&model, &PRESCRIBED).unwrap().linear_at(&values);
    assert_eq!(r, s);
}

fn line_of(model_text: &str, offset: u32) -> usize {
    rail_dsl::diag::line_col(model_text, offset as usize).0
}

#[test]
fn spin_of_an_unsymmetric_body_is_reported_at_the_cyclic_declaration() {
    // Jx = 700 ≠ Jz = J = 800 kg m² with the spin about y: in the body frame
    // ω_b = (−ψ̇ sin β, β̇, ψ̇ cos β), T_rot ∋ ½ (Jx sin²β + Jz cos²β) ψ̇², which depends on β.
    let model = load_fixture("wheelset_unsymmetric.rail");
    let errs = mechanics::derive(&model, &ROUTH).unwrap_err();
    assert_eq!(errs.len(), 1, "{errs:?}");
    let e = &errs[0];
    assert_eq!(e.span, model.spans.cyclics[1]);
    let text = &model.sources[0].text;
    assert_eq!(line_of(text, e.span.start), 16, "the line of `cyclic beta`");
    assert_eq!(e.message, "`beta` is declared cyclic, but the kinetic energy T depends on it (through body `axle`)");
    let help = e.help.as_deref().unwrap();
    assert!(help.contains("inertia is not symmetric about that axis"), "{help}");
    assert!(help.contains("Jx = Jz"), "{help}");
}

#[test]
fn spring_on_the_spinning_frame_is_reported_at_the_cyclic_declaration() {
    // The spring's end axle(0, b, 0.2 m) turns with the spin: its x offset 0.2 sin β changes
    // with β, so Π = ½ ky (0.2 m)² sin²β depends on β.
    let model = load_fixture("spring_to_spinning_axle.rail");
    let errs = mechanics::derive(&model, &ROUTH).unwrap_err();
    assert_eq!(errs.len(), 1, "{errs:?}");
    let e = &errs[0];
    assert_eq!(e.span, model.spans.cyclics[1]);
    assert_eq!(line_of(&model.sources[0].text, e.span.start), 12);
    assert_eq!(e.message, "`beta` is declared cyclic, but the potential energy Π depends on it (through spring `lat`)");
    assert_eq!(e.labels[0].0, model.spans.elements[0]);
    assert!(e.help.as_deref().unwrap().contains("sub-frame"));
}
