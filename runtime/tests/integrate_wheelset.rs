//! The suspended wheelset of seed 2 eq. 3 written by hand as a [`SecondOrder`] model, integrated
//! through the [`FirstOrder`] adapter at V = 1 m/s, where the creep damping 2f/(mV) ≈ 8000 1/s
//! makes it stiff, against the exact solution `x(t) = exp(A t) x₀`.
//!
//! Eq. 3: `m ÿ + 2f (ẏ/V − ψ) + 2 ky y = 0`, `J ψ̈ + 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ = 0`,
//! i.e. `M q̈ = h = −(B q̇ + C q)` with the matrices of `HandModel::suspended_wheelset`.

use nalgebra::DMatrix;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{Dopri5, Options, Output, Radau5};
use rail_runtime::reference::HandModel;
use rail_runtime::{LinearExt, Model, SecondOrder};

/// Seed 2 eq. 3 with DESIGN.md's values (m = 1500, J = 800, r0 = 0.45, d = 0.75, γ = 0.05,
/// f = 6e6, ky = kx = 1e6, b = 1).
struct Wheelset {
    v: f64,
}

const M: f64 = 1500.0;
const J: f64 = 800.0;
const R0: f64 = 0.45;
const D: f64 = 0.75;
const GAMMA: f64 = 0.05;
const F: f64 = 6.0e6;
const KY: f64 = 1.0e6;
const KX: f64 = 1.0e6;
const B: f64 = 1.0;

impl Model for Wheelset {
    fn name(&self) -> &str {
        "wheelset_eq3"
    }
    fn n_coords(&self) -> usize {
        2
    }
    fn coord_name(&self, i: usize) -> &str {
        ["y", "psi"][i]
    }
    fn coord_unit(&self, i: usize) -> &str {
        ["m", "rad"][i]
    }
    fn n_params(&self) -> usize {
        1
    }
    fn param_name(&self, _: usize) -> &str {
        "V"
    }
    fn param_unit(&self, _: usize) -> &str {
        "m/s"
    }
    fn param(&self, _: usize) -> f64 {
        self.v
    }
    fn set_param(&mut self, _: usize, value: f64) {
        self.v = value;
    }
    fn speed_index(&self) -> Option<usize> {
        Some(0)
    }
}

impl SecondOrder for Wheelset {
    fn mass_into(&self, _t: f64, _q: &[f64], m: &mut [f64]) {
        m.copy_from_slice(&[M, 0.0, 0.0, J]);
    }
    fn forcing_into(&self, _t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
        let (y, psi, yd, psid) = (q[0], q[1], qd[0], qd[1]);
        h[0] = -(2.0 * F * (yd / self.v - psi) + 2.0 * KY * y);
        h[1] = -(2.0 * F * D * (D * psid / self.v + GAMMA * y / R0) + 2.0 * KX * B * B * psi);
    }
}

/// exp(A t) x₀ for the first-order matrix A = [[0, I], [−M⁻¹C, −M⁻¹B]] of the reference model.
fn exact(v: f64, t: f64, x0: &[f64]) -> Vec<f64> {
    let lin = HandModel::suspended_wheelset().with("V", v).linear();
    let minv = lin.m.clone().try_inverse().unwrap();
    let mut a = DMatrix::zeros(4, 4);
    a.view_mut((0, 2), (2, 2)).copy_from(&DMatrix::identity(2, 2));
    a.view_mut((2, 0), (2, 2)).copy_from(&(-&minv * &lin.c));
    a.view_mut((2, 2), (2, 2)).copy_from(&(-&minv * &lin.b));
    let x = (a * t).exp() * nalgebra::DVector::from_column_slice(x0);
    x.iter().copied().collect()
}

#[test]
fn stiff_wheelset_at_1_m_per_s() {
    let v = 1.0;
    let x0 = [1e-3, 0.0, 0.0, 0.0];
    let t_end = 1.0;
    let opts = Options { rtol: 1e-8, atol: 1e-12, ..Options::default() };
    let want = exact(v, t_end, &x0);
    let r = Radau5::new(opts.clone())
        .solve(&mut FirstOrder::new(Wheelset { v }), 0.0, &x0, t_end, Output::Steps, &mut [])
        .unwrap();
    let d =
        Dopri5::new(opts).solve(&mut FirstOrder::new(Wheelset { v }), 0.0, &x0, t_end, Output::Steps, &mut []).unwrap();
    for (name, sol) in [("radau5", &r), ("dopri5", &d)] {
        for (i, w) in want.iter().enumerate() {
            // Global error within 1e3 × the local tolerance rtol·|x| + atol on a 1 mm start
            // (states decay to ~1e-6 here, so atol dominates): 1e-9 absolute in every component.
            assert!((sol.x_final[i] - w).abs() < 1e-9, "{name}: x[{i}] = {:e}, exact {w:e}", sol.x_final[i]);
        }
    }
    // Eigenvalues near −2f/(mV) = −8000 and −2fd²/(JV) ≈ −8440 1/s bound DOPRI5's step by
    // 3.3/8440 ≈ 4e-4 s (≥ 2500 steps per second); Radau follows the slow modes.
    println!("wheelset at 1 m/s: radau {:?}, dopri5 {:?}", r.stats, d.stats);
    assert!(d.stats.steps > 2000, "dopri5 {:?}", d.stats);
    assert!(r.stats.steps * 10 < d.stats.steps, "radau {:?} vs dopri5 {:?}", r.stats, d.stats);
}

#[test]
fn wheelset_at_running_speeds_matches_the_exact_solution() {
    // At 30 and 80 m/s (no longer stiff) DOPRI5 through the adapter against exp(A t) x₀.
    let x0 = [1e-3, 0.0, 0.0, 0.0];
    let opts = Options { rtol: 1e-8, atol: 1e-12, ..Options::default() };
    for v in [30.0, 80.0] {
        let sol = Dopri5::new(opts.clone())
            .solve(&mut FirstOrder::new(Wheelset { v }), 0.0, &x0, 2.0, Output::Steps, &mut [])
            .unwrap();
        let want = exact(v, 2.0, &x0);
        // Near the critical speed the hunting mode is weakly damped and carries
        // the local errors along: 1e-8 plus 1e-6 relative, 100× rtol.
        let tol = |w: f64| 1e-8 + 1e-6 * w.abs();
        assert!(
            (sol.x_final[0] - want[0]).abs() < tol(want[0]),
            "V = {v}: y = {:e}, exact {:e}",
            sol.x_final[0],
            want[0]
        );
        assert!(
            (sol.x_final[1] - want[1]).abs() < tol(want[1]),
            "V = {v}: psi = {:e}, exact {:e}",
            sol.x_final[1],
            want[1]
        );
    }
}
