//! The generated wheelset_suspended at V = 30 m/s against seed wheelset-lyapunov-stability
//! eq. 3, assembled by hand:
//!
//!   m ÿ + 2 f (ẏ/V − ψ) + 2 ky y = 0
//!   J ψ̈ + 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ = 0
//!
//! so, for q = (y, ψ):
//!   M = diag(m, J),  B = [[2f/V, 0], [0, 2 f d²/V]],  C = [[2ky, −2f], [2 f d γ/r0, 2 kx b²]].
//!
//! The parameter values are those of models/wheelset_suspended.rail, typed here again so the
//! test does not read them from the code it checks.

use nalgebra::{DMatrix, Matrix2, Matrix4};
use rail_downstream_example::wheelset_suspended as ws;
use rail_runtime::{LinearExt, Model};

// models/wheelset_suspended.rail, in SI.
const M: f64 = 1500.0; // kg
const J: f64 = 800.0; // kg m²
const R0: f64 = 0.45; // m
const D: f64 = 0.75; // m
const GAMMA: f64 = 0.05;
const F: f64 = 6.0e6; // N
const KY: f64 = 1.5e6; // N/m
const KX: f64 = 0.8e6; // N/m
const B_HALF: f64 = 1.0; // m
const V: f64 = 30.0; // m/s

/// Seed eq. 3 as M, B, C.
fn hand_matrices() -> (Matrix2<f64>, Matrix2<f64>, Matrix2<f64>) {
    let m = Matrix2::new(M, 0.0, 0.0, J);
    let b = Matrix2::new(2.0 * F / V, 0.0, 0.0, 2.0 * F * D * D / V);
    let c = Matrix2::new(2.0 * KY, -2.0 * F, 2.0 * F * D * GAMMA / R0, 2.0 * KX * B_HALF * B_HALF);
    (m, b, c)
}

/// A = [[0, I], [−M⁻¹C, −M⁻¹B]] for the state (q, q̇).
fn first_order(m: &Matrix2<f64>, b: &Matrix2<f64>, c: &Matrix2<f64>) -> Matrix4<f64> {
    let mi = m.try_inverse().expect("M = diag(m, J) is invertible");
    let (mc, mb) = (-(mi * c), -(mi * b));
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = mc[(i, j)];
            a[(2 + i, 2 + j)] = mb[(i, j)];
        }
    }
    a
}

fn to2(x: &DMatrix<f64>) -> Matrix2<f64> {
    assert_eq!(x.shape(), (2, 2));
    Matrix2::new(x[(0, 0)], x[(0, 1)], x[(1, 0)], x[(1, 1)])
}

/// Eigenvalues sorted by imaginary then real part (a 4×4 of two complex pairs).
fn eigenvalues(a: &Matrix4<f64>) -> Vec<nalgebra::Complex<f64>> {
    let mut l: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
    l.sort_by(|x, y| x.im.total_cmp(&y.im).then(x.re.total_cmp(&y.re)));
    l
}

#[test]
fn generated_matrices_are_seed_eq_3() {
    let mut model = ws::WheelsetSuspended::default();
    model.set_param_by_name("V", V).unwrap();
    assert_eq!(model.coord_names(), ["y", "psi"]);
    let lin = model.linear();
    let (m, b, c) = hand_matrices();
    // The derivation multiplies and adds the same few terms (2 f d γ/r0 is four roundings):
    // 1e-12 relative to each matrix's largest entry allows that and nothing else.
    for (what, got, want) in [("M", to2(&lin.m), m), ("B", to2(&lin.b), b), ("C", to2(&lin.c), c)] {
        let scale = want.amax();
        assert!((got - want).amax() <= 1e-12 * scale, "{what}: generated {got} vs seed eq. 3 {want}");
    }
}

#[test]
fn eigenvalues_at_30_m_per_s_match_seed_eq_3() {
    let mut model = ws::WheelsetSuspended::default();
    model.set_param_by_name("V", V).unwrap();
    let lin = model.linear();
    let got = eigenvalues(&first_order(&to2(&lin.m), &to2(&lin.b), &to2(&lin.c)));
    let (m, b, c) = hand_matrices();
    let want = eigenvalues(&first_order(&m, &b, &c));
    assert_eq!(got.len(), 4);
    // Same 4×4 up to 1e-12 relative entries; the eigenvalues of this well-separated,
    // non-defective matrix move by at most about its condition (~1e3) times that.
    let scale = want.iter().map(|l| l.norm()).fold(0.0, f64::max);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).norm() <= 1e-9 * scale, "generated {g} vs hand {w}");
    }
    // Closed forms from the hand matrices, independent of the eigen-solver:
    //   Σλ = tr A = −tr(M⁻¹B) = −(2f/(V m) + 2 f d²/(V J)) = −(266.67 + 281.25) s⁻¹
    //   Πλ = det A = det(M⁻¹C) = (2ky · 2kx b² + 2f · 2 f d γ/r0) / (m J)
    let sum: nalgebra::Complex<f64> = got.iter().sum();
    let trace = -(2.0 * F / (V * M) + 2.0 * F * D * D / (V * J));
    assert!((trace - (-547.916_666_666_666_6_f64)).abs() < 1e-9);
    assert!((sum.re - trace).abs() <= 1e-9 * trace.abs() && sum.im.abs() <= 1e-9 * trace.abs(), "Σλ = {sum}");
    let product: nalgebra::Complex<f64> = got.iter().product();
    let det = (2.0 * KY * 2.0 * KX * B_HALF * B_HALF + 2.0 * F * 2.0 * F * D * GAMMA / R0) / (M * J);
    assert!((product.re - det).abs() <= 1e-9 * det && product.im.abs() <= 1e-9 * det, "Πλ = {product} vs {det}");
    // V = 30 m/s is below the critical speed sqrt(τ d r0/γ) ≈ 116.2 m/s (seed eq. 6, with
    // τ = 2ky/m = 2kx b²/J = 2000 s⁻²): every root decays.
    assert!(got.iter().all(|l| l.re < 0.0), "{got:?}");
}

#[test]
fn above_the_critical_speed_a_root_grows() {
    // Seed eq. 6: V_cr = sqrt(τ d r0/γ) = sqrt(2000 · 0.75 · 0.45 / 0.05) = sqrt(13500) m/s.
    let v_cr = (2.0 * KY / M * D * R0 / GAMMA).sqrt();
    let h_max = |v: f64| {
        let mut model = ws::WheelsetSuspended::default();
        model.set_param_by_name("V", v).unwrap();
        let lin = model.linear();
        eigenvalues(&first_order(&to2(&lin.m), &to2(&lin.b), &to2(&lin.c)))
            .iter()
            .map(|l| l.re)
            .fold(f64::MIN, f64::max)
    };
    assert!(h_max(0.99 * v_cr) < 0.0);
    assert!(h_max(1.01 * v_cr) > 0.0);
}
