//! The smooth dead band (`force deadband(clearance = c, stiffness = k, smoothing = ε)`, issue 6
//! item 1 "and a smooth variant"): the derived forcing and linear matrices against the hand
//! formula of dsl/LANGUAGE.md "Elements", and the limit ε → 0.
//!
//! The model is one lateral mass on the track with only the flange spring, so the forcing of
//! `y` is exactly −F(y) and C_yy is exactly F'(0).
//! Hand derivation: Π = ½ k r², r = (x + |x|_ε)/2, x = |u|_ε − c, |x|_ε = sqrt(x² + ε²), so
//! F = Π'(u) = k r · ½ (1 + x/|x|_ε) · u/|u|_ε and, at u = 0 (|u|_ε = ε, x0 = ε − c),
//! F'(0) = k r0 (1 + x0/|x0|_ε) / (2ε).

use rail_runtime::{LinearExt, SecondOrder};

fn model(smoothing: Option<f64>) -> rail_runtime::tape::TapeModel {
    let law = match smoothing {
        Some(e) => format!("deadband(clearance = 8 mm, stiffness = 1e7 N/m, smoothing = {e} m)"),
        None => "deadband(clearance = 8 mm, stiffness = 1e7 N/m)".to_string(),
    };
    let text = format!(
        "model flange \"one mass and a flange\" {{
  param m = 1500 kg
  speed V = 30 m/s
  coord y : m
  cyclic s : m rate V
  body axle {{
    mass m
    inertia (Jx = 700 kg*m^2, Jy = 100 kg*m^2, Jz = 700 kg*m^2)
    position (s, y, 0)
  }}
  spring flange axle -- track along y force {law}
}}"
    );
    let loaded = rail_dsl::load_source("flange.rail", &text).unwrap_or_else(|r| panic!("{}", r.render()));
    rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{d:?}"))
}

const K: f64 = 1e7;
const C: f64 = 8e-3;

/// The hand formula of the module comment.
fn smooth_force(u: f64, eps: f64) -> f64 {
    let au = (u * u + eps * eps).sqrt();
    let x = au - C;
    let ax = (x * x + eps * eps).sqrt();
    let r = 0.5 * (x + ax);
    K * r * 0.5 * (1.0 + x / ax) * u / au
}

fn force(m: &rail_runtime::tape::TapeModel, y: f64) -> f64 {
    let mut h = [0.0];
    m.forcing_into(0.0, &[y], &[0.0], &mut h);
    -h[0]
}

#[test]
fn smooth_dead_band_force_and_slope_equal_the_hand_formula() {
    let eps = 0.5e-3;
    let smooth = model(Some(eps));
    // Forces from inside the clearance to well beyond it, both signs (odd).
    for y in [-15e-3, -8e-3, -3e-3, 0.0, 1e-3, 7.5e-3, 8e-3, 8.5e-3, 12e-3] {
        let (got, want) = (force(&smooth, y), smooth_force(y, eps));
        // 1e-9 of k·c (80 kN): rounding of a handful of sqrt and products, far below any
        // wrong term (the smallest compared value, inside the clearance, is ~1 N).
        assert!((got - want).abs() <= 1e-9 * K * C, "y = {y}: {got} vs {want}");
    }
    // F'(0) = k r0 (1 + x0/|x0|_ε)/(2ε) is the only entry of C.
    let x0 = eps - C;
    let ax0 = (x0 * x0 + eps * eps).sqrt();
    let r0 = 0.5 * (x0 + ax0);
    let slope = K * r0 * (1.0 + x0 / ax0) / (2.0 * eps);
    let c = smooth.linear().c[(0, 0)];
    assert!((c - slope).abs() <= 1e-12 * slope.abs(), "C_yy {c} vs {slope}");
    // Of order k ε²/c² (here ~1e3 N/m against k = 1e7): the linear matrices barely change.
    assert!(slope > 0.0 && slope < K * (eps / C).powi(2), "slope {slope}");
    // The sharp dead band has no stiffness at rest.
    assert_eq!(model(None).linear().c[(0, 0)], 0.0);
}

#[test]
fn smooth_dead_band_tends_to_the_sharp_one() {
    let sharp = model(None);
    for eps in [1e-3, 1e-4, 1e-5] {
        let smooth = model(Some(eps));
        for y in [-12e-3, -4e-3, 2e-3, 9e-3, 14e-3] {
            let (s, h) = (force(&smooth, y), force(&sharp, y));
            // |F_ε − F| ≤ k ε: each rounded corner moves the characteristic by at most ε.
            assert!((s - h).abs() <= K * eps, "ε = {eps}, y = {y}: smooth {s}, sharp {h}");
        }
    }
    // Beyond the clearance the sharp force is k (|y| − c) sign y.
    assert!((force(&sharp, 12e-3) - K * 4e-3).abs() < 1e-6);
}
