//! Fixtures for the emitter and tape tests: equations of motion built by hand (so these tests do
//! not wait on the derivation), random points, and the comparison rule.
#![allow(dead_code)]

use std::path::PathBuf;

use rail_codegen::eom::{Energies, Eom, Linearized, Symbols};
use rail_codegen::sym::{Arena, ExprId, Interp};

pub fn load(name: &str) -> rail_dsl::ir::Model {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models").join(name);
    match rail_dsl::load(&path) {
        Ok(l) => l.model,
        Err(r) => panic!("{name}: {}", r.render()),
    }
}

/// Variables of `wheelset_suspended`: params m, J, r0, d, gamma, f, ky, kx, b, V; q = (y, ψ).
struct Vars {
    p: Vec<ExprId>,
    q: Vec<ExprId>,
    qd: Vec<ExprId>,
    t: ExprId,
    symbols: Symbols,
}

fn vars(a: &mut Arena, model: &rail_dsl::ir::Model) -> Vars {
    let p: Vec<ExprId> = model.params.iter().map(|p| a.var(&p.name)).collect();
    let q: Vec<ExprId> = model.coords.iter().map(|c| a.var(&c.name)).collect();
    let qd: Vec<ExprId> = model.coords.iter().map(|c| a.var(&format!("{}_dot", c.name))).collect();
    let t = a.var("t");
    let id = |a: &Arena, n: &str| a.find_var(n).unwrap();
    let symbols = Symbols {
        params: model.params.iter().map(|p| id(a, &p.name)).collect(),
        q: model.coords.iter().map(|c| id(a, &c.name)).collect(),
        qd: model.coords.iter().map(|c| id(a, &format!("{}_dot", c.name))).collect(),
        qdd: Vec::new(),
        time: id(a, "t"),
    };
    Vars { p, q, qd, t, symbols }
}

fn finish(
    model: rail_dsl::ir::Model,
    mut a: Arena,
    symbols: Symbols,
    mass: Vec<ExprId>,
    forcing: Vec<ExprId>,
    lin: [Vec<ExprId>; 3],
) -> Eom {
    let dparam =
        symbols.params.iter().map(|&v| lin.clone().map(|mat| mat.iter().map(|&e| a.diff(e, v)).collect())).collect();
    let [m, b, c] = lin;
    let zero = a.zero();
    Eom {
        model,
        arena: a,
        symbols,
        energies: Energies {
            kinetic: zero,
            potential: zero,
            dissipation: zero,
            routhian: zero,
            r2: zero,
            r1: zero,
            r0: zero,
        },
        mass,
        forcing,
        linear: Linearized { m, b, c, dparam },
    }
}

/// Seed wheelset-lyapunov-stability eq. 3, by hand:
///   M = diag(m, J),
///   h = −(2f(ẏ/V − ψ) + 2 ky y,  2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ),
///   B = diag(2f/V, 2 f d²/V),  C = [[2 ky, −2f], [2 f d γ/r0, 2 kx b²]].
pub fn wheelset_eq3() -> Eom {
    let model = load("wheelset_suspended.rail");
    let mut a = Arena::new();
    let v = vars(&mut a, &model);
    let [m, jz, r0, d, gamma, f, ky, kx, b, speed]: [ExprId; 10] = v.p.clone().try_into().unwrap();
    let (y, psi, yd, psid) = (v.q[0], v.q[1], v.qd[0], v.qd[1]);
    let zero = a.zero();
    let inv_v = a.powi(speed, -1);
    // Lateral: 2f(ẏ/V − ψ) + 2 ky y.
    let yd_v = a.mul(&[yd, inv_v]);
    let xi_y = a.sub(yd_v, psi);
    let lat_creep = a.mul(&[f, xi_y]);
    let lat_creep = a.scale(2.0, lat_creep);
    let lat_spring = a.mul(&[ky, y]);
    let lat_spring = a.scale(2.0, lat_spring);
    let h0 = a.add(&[lat_creep, lat_spring]);
    let h0 = a.neg(h0);
    // Yaw: 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ.
    let d_psid_v = a.mul(&[d, psid, inv_v]);
    let inv_r0 = a.powi(r0, -1);
    let gy_r0 = a.mul(&[gamma, y, inv_r0]);
    let xi_x = a.add(&[d_psid_v, gy_r0]);
    let yaw_creep = a.mul(&[f, d, xi_x]);
    let yaw_creep = a.scale(2.0, yaw_creep);
    let b2 = a.powi(b, 2);
    let yaw_spring = a.mul(&[kx, b2, psi]);
    let yaw_spring = a.scale(2.0, yaw_spring);
    let h1 = a.add(&[yaw_creep, yaw_spring]);
    let h1 = a.neg(h1);
    // Linear matrices.
    let two_f_v = a.mul(&[f, inv_v]);
    let two_f_v = a.scale(2.0, two_f_v);
    let d2 = a.powi(d, 2);
    let yaw_damp = a.mul(&[f, d2, inv_v]);
    let yaw_damp = a.scale(2.0, yaw_damp);
    let c00 = a.scale(2.0, ky);
    let c01 = a.scale(-2.0, f);
    let c10 = a.mul(&[f, d, gamma, inv_r0]);
    let c10 = a.scale(2.0, c10);
    let c11 = a.mul(&[kx, b2]);
    let c11 = a.scale(2.0, c11);
    let lin = [vec![m, zero, zero, jz], vec![two_f_v, zero, zero, yaw_damp], vec![c00, c01, c10, c11]];
    finish(model, a, v.symbols, vec![m, zero, zero, jz], vec![h0, h1], lin)
}

/// Not physics: expressions over the same variables that exercise every node kind the
/// backends must agree on — a q-dependent mass matrix, time, every function, fractional and
/// negative powers, a power with a symbolic exponent, and both table kinds.
pub fn synthetic() -> Eom {
    let model = load("wheelset_suspended.rail");
    let mut a = Arena::new();
    let v = vars(&mut a, &model);
    let [m, jz, r0, d, gamma, f, ky, kx, b, speed]: [ExprId; 10] = v.p.clone().try_into().unwrap();
    let (y, psi, yd, psid, t) = (v.q[0], v.q[1], v.qd[0], v.qd[1], v.t);
    let profile = a
        .add_table("profile", Interp::Linear, vec![-0.01, 0.0, 0.004, 0.01], vec![-0.0006, 0.0, 0.0002, 0.0011])
        .unwrap();
    let slope = a.slope_table(profile).unwrap();
    let s = a.sin(psi);
    let c = a.cos(psi);
    let s2 = a.powi(s, 2);
    let js2 = a.mul(&[jz, s2]);
    let m00 = a.add(&[m, js2]);
    let mc = a.mul(&[m, d, c]);
    let m01 = a.mul(&[mc, y]);
    let sqrt_j = a.sqrt(jz);
    let tanh_y = a.tanh(y);
    let m11a = a.mul(&[sqrt_j, tanh_y]);
    let m11 = a.add(&[jz, m11a]);
    let mass = vec![m00, m01, m01, m11];
    // Forcing.
    let dr = a.apply_table(profile, y);
    let dr_slope = a.apply_table(slope, y);
    let inv_r0 = a.powi(r0, -1);
    let gy = a.mul(&[gamma, dr, inv_r0]);
    let relu = a.relu(y);
    let flange = a.mul(&[ky, relu]);
    let heav = a.heaviside(psid);
    let ab = a.abs(yd);
    let sg = a.func(rail_codegen::sym::Func::Sign, psi);
    let at = a.atan(psid);
    let ex = a.exp(y);
    let lnv = a.ln(speed);
    let tn = a.tan(psi);
    let wt = a.mul(&[speed, t]);
    let swt = a.sin(wt);
    let half = a.num(-0.5);
    let spow = a.pow(speed, half);
    let x15 = a.num(1.5);
    let bp = a.pow(b, x15);
    let kxv = a.pow(kx, y); // symbolic exponent
    let m_sq = a.powi(m, -2);
    let yd_v = a.div(yd, speed);
    let xi = a.sub(yd_v, psi);
    let creep = a.mul(&[f, xi, spow]);
    let h0 = a.add(&[creep, flange, gy, dr_slope, swt, ab, kxv]);
    let h0 = a.neg(h0);
    let p1 = a.mul(&[heav, at, ex, lnv]);
    let p2 = a.mul(&[sg, tn, bp, m_sq]);
    let cc = a.mul(&[c, s, d]);
    let h1 = a.add(&[p1, p2, cc, s2]);
    // Linear: parameters only, with shared pieces.
    let k = a.mul(&[f, inv_r0, spow]);
    let k2 = a.mul(&[k, gamma]);
    let neg_k = a.neg(k);
    let lin = [vec![m, bp, bp, jz], vec![k, neg_k, k2, lnv], vec![ky, m_sq, k2, kx]];
    finish(model, a, v.symbols, mass, vec![h0, h1], lin)
}

/// A deterministic xorshift generator (tests must not depend on a random seed).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// A random point: every parameter scaled by a factor in [0.5, 2] from its default (positive
/// parameters stay positive, so 1/V, ln V, √J are defined), coordinates and velocities in
/// ±0.02 (m, rad; m/s, rad/s), time in [0, 2] s.
pub fn point(rng: &mut Rng, eom: &Eom) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let p = eom.model.params.iter().map(|p| p.value * rng.uniform(0.5, 2.0)).collect();
    let n = eom.n();
    let q = (0..n).map(|_| rng.uniform(-0.02, 0.02)).collect();
    let qd = (0..n).map(|_| rng.uniform(-0.02, 0.02)).collect();
    (p, q, qd, rng.uniform(0.0, 2.0))
}

/// Values of all outputs by direct symbolic evaluation: [M, h, Mlin, B, C, then ∂M, ∂B, ∂C per
/// parameter].
pub fn eval_direct(eom: &Eom, p: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<Vec<f64>> {
    let vars = eom.symbols.values(eom.arena.n_vars(), p, q, qd, t);
    let ev = |es: &[ExprId]| eom.arena.eval_many(es, &vars);
    let mut out = vec![ev(&eom.mass), ev(&eom.forcing), ev(&eom.linear.m), ev(&eom.linear.b), ev(&eom.linear.c)];
    for d in &eom.linear.dparam {
        for m in d {
            out.push(ev(m));
        }
    }
    out
}

/// The same outputs through the runtime traits (one helper for every backend comparison).
#[allow(unused_imports)]
pub use rail_runtime::model::outputs_at as eval_traits;

/// Largest relative difference between two evaluations, entry by entry, against
/// max(|a|, |b|, floor · largest entry of that matrix): an entry that cancels to almost zero is
/// compared with the size of its matrix, not with its own rounding noise.
pub fn max_rel_diff(a: &[Vec<f64>], b: &[Vec<f64>], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0_f64;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.len(), y.len());
        let scale = x.iter().chain(y).fold(0.0_f64, |s, v| s.max(v.abs()));
        for (u, v) in x.iter().zip(y) {
            assert!(u.is_finite() && v.is_finite(), "non-finite output {u} vs {v}");
            let denom = u.abs().max(v.abs()).max(floor * scale);
            if denom > 0.0 {
                worst = worst.max((u - v).abs() / denom);
            }
        }
    }
    worst
}
