//! Equations of motion from the Routh function, the potential, the dissipation function and the
//! contact forces; their linearisation about the undisturbed motion.
//!
//! After this stage holds, with `P_i = ∂R/∂q̇_i`:
//! - `E_i = d/dt P_i − ∂R/∂q_i + ∂Φ/∂q̇_i + ∂Π/∂q_i − Q_i = 0`, where
//!   `d/dt P_i = Σ_j ∂P_i/∂q̇_j q̈_j + Σ_j ∂P_i/∂q_j q̇_j + ∂P_i/∂t`;
//! - `M_ij = ∂P_i/∂q̇_j = ∂E_i/∂q̈_j` and `h_i = −E_i|_{q̈=0}` (M is never inverted);
//! - the linear matrices at q = q̇ = q̈ = 0, t = 0, inputs zero:
//!   `M_ij = ∂E_i/∂q̈_j`, `B_ij = ∂E_i/∂q̇_j`, `C_ij = ∂E_i/∂q_j`. They are read off the
//!   first-order expansion of `E_i − Σ_j M_ij q̈_j` in (q, q̇, t, y_t, ν) about 0 by jet arithmetic
//!   ([`crate::sym::Arena::taylor`]: one pass over the row's graph, no 2n derivatives of the
//!   full nonlinear row); only if that expansion does not exist at the point are they built
//!   from derivatives of the parts,
//!   `B_ij = ∂P_i/∂q_j − ∂²R/∂q_i∂q̇_j + ∂(∂Φ/∂q̇_i)/∂q̇_j − ∂Q_i/∂q̇_j (+ ∂²P_i/∂t∂q̇_j)`,
//!   `C_ij = −∂²R/∂q_i∂q_j + ∂²Π/∂q_i∂q_j + ∂(∂Φ/∂q̇_i)/∂q_j − ∂Q_i/∂q_j (+ ∂²P_i/∂t∂q_j)`
//!   (terms of second order in the deviations vanish at the undisturbed motion). At a kink
//!   exactly at the undisturbed place (a table breakpoint at 0) `sign(0) = 0` applies, i.e.
//!   the mean of the two one-sided slopes for `|x|`-built tables;
//! - `∂M/∂p, ∂B/∂p, ∂C/∂p` for every parameter, by differentiating the entries.
//!
//! Φ's derivative is taken with the cyclic velocities held, then the cyclic velocities of the
//! Routh (or prescribed) treatment are substituted.

use std::collections::HashMap;

use rail_dsl::diag::Diagnostic;

use super::contact::ContactForces;
use super::kinematics::Ctx;
use super::routh::{Reduced, default_point};
use crate::eom::Linearized;
use crate::sym::{ExprId, VarId};

/// One equation split by force kind: `E_i = inertia + kinetic + potential + dissipative +
/// contact` (the forces moved to the left-hand side).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EquationTerms {
    /// `Σ_j M_ij(q) q̈_j` (q̈ variables).
    pub inertia: ExprId,
    /// Centrifugal, gyroscopic and Routh-potential terms: `Σ_j ∂P_i/∂q_j q̇_j + ∂P_i/∂t − ∂R/∂q_i`.
    pub kinetic: ExprId,
    /// `∂Π/∂q_i` (springs, gravity).
    pub potential: ExprId,
    /// `∂Φ/∂q̇_i` (dampers).
    pub dissipative: ExprId,
    /// `−Q_i` (wheel-rail contact).
    pub contact: ExprId,
}

#[derive(Clone, Debug)]
pub struct Equations {
    pub mass: Vec<ExprId>,
    pub forcing: Vec<ExprId>,
    pub terms: Vec<EquationTerms>,
    pub linear: Linearized,
    pub warnings: Vec<Diagnostic>,
}

pub fn equations(ctx: &mut Ctx, red: &Reduced, contacts: &ContactForces) -> Equations {
    equations_by(ctx, red, contacts, true)
}

/// [`equations`], with the linear matrices by expansion (`expand`, falling back to the parts
/// when it does not exist) or from the parts.
fn equations_by(ctx: &mut Ctx, red: &Reduced, contacts: &ContactForces, expand: bool) -> Equations {
    let model = ctx.model;
    let n = model.coords.len();
    let q = ctx.v.q.clone();
    let qd = ctx.v.qd.clone();
    let qdd = ctx.v.qdd.clone();
    let time = ctx.v.time;

    let mut cyc: HashMap<VarId, ExprId> = HashMap::new();
    let z = ctx.a.zero();
    for c in 0..model.cyclics.len() {
        cyc.insert(ctx.v.qcd[c], red.cyclic_velocity[c]);
        cyc.insert(ctx.v.qc[c], z);
    }
    // Inputs: y_t(t) and the load variation ν(t) in the equations of motion, 0 in the linear
    // matrices.
    let mut signals: HashMap<VarId, ExprId> = HashMap::new();
    for d in &contacts.details {
        signals.extend(d.inputs());
    }

    let r = red.routhian;
    let p: Vec<ExprId> = qd.iter().map(|&v| ctx.a.diff(r, v)).collect();
    let fr: Vec<ExprId> = q.iter().map(|&v| ctx.a.diff(r, v)).collect();
    let fp: Vec<ExprId> = q.iter().map(|&v| ctx.a.diff(red.potential, v)).collect();
    let dis_held: Vec<ExprId> = qd.iter().map(|&v| ctx.a.diff(red.dissipation, v)).collect();
    let dis = if cyc.keys().any(|&v| ctx.a.depends_on(red.dissipation, v)) {
        ctx.a.subs_all(&dis_held, &cyc)
    } else {
        dis_held
    };
    let qc_lin = &contacts.generalized;
    let qc_nl = ctx.a.subs_all(qc_lin, &signals);

    let mut mass = Vec::with_capacity(n * n);
    let mut forcing = Vec::with_capacity(n);
    let mut terms = Vec::with_capacity(n);
    let mut dp_dq: Vec<Vec<ExprId>> = Vec::with_capacity(n);
    let mut dp_dt = Vec::with_capacity(n);
    // E_i − Σ_j M_ij q̈_j with the inputs' placeholders y_t kept (for the linear matrices).
    let mut rest_lin = Vec::with_capacity(n);
    for i in 0..n {
        let row: Vec<ExprId> = qd.iter().map(|&v| ctx.a.diff(p[i], v)).collect();
        let mut inertia = Vec::new();
        for j in 0..n {
            if !ctx.a.is_zero(row[j]) {
                let a = ctx.var(qdd[j]);
                inertia.push(ctx.a.mul2(row[j], a));
            }
        }
        mass.extend_from_slice(&row);
        let inertia = ctx.a.add(&inertia);
        let dq: Vec<ExprId> = q.iter().map(|&v| ctx.a.diff(p[i], v)).collect();
        let pt = ctx.a.diff(p[i], time);
        let mut kinetic = vec![pt, ctx.a.neg(fr[i])];
        for j in 0..n {
            if !ctx.a.is_zero(dq[j]) {
                let v = ctx.var(qd[j]);
                kinetic.push(ctx.a.mul2(dq[j], v));
            }
        }
        let kinetic = ctx.a.add(&kinetic);
        let contact = ctx.a.neg(qc_nl[i]);
        let e_rest = ctx.a.add(&[kinetic, fp[i], dis[i], contact]);
        let contact_lin = ctx.a.neg(qc_lin[i]);
        rest_lin.push(ctx.a.add(&[kinetic, fp[i], dis[i], contact_lin]));
        forcing.push(ctx.a.neg(e_rest));
        terms.push(EquationTerms { inertia, kinetic, potential: fp[i], dissipative: dis[i], contact });
        dp_dq.push(dq);
        dp_dt.push(pt);
    }

    // ---- linear matrices ----
    // First-order expansion of each row in (q, q̇, t, y_t) by jets, then its coefficients: one
    // pass over each row's graph instead of 2n derivatives of it. Where the expansion does not
    // exist at the point (a model dividing by a coordinate), differentiate the parts instead.
    let mut state: Vec<VarId> = q.iter().chain(&qd).copied().collect();
    state.push(time);
    state.extend(contacts.details.iter().flat_map(|d| d.inputs().map(|(v, _)| v)));
    let expanded: Option<Vec<ExprId>> =
        if expand { rest_lin.iter().map(|&e| ctx.a.taylor(e, &state, 1).ok()).collect() } else { None };
    let (b_raw, c_raw, residual) = match expanded {
        Some(rows) => linear_from_expansion(ctx, &rows, &q, &qd),
        None => linear_from_parts(ctx, &fr, &fp, &dis, qc_lin, &dp_dq, &dp_dt),
    };
    let mut at_zero: Vec<VarId> = q.iter().chain(&qd).chain(&qdd).copied().collect();
    at_zero.push(time);
    at_zero.extend(contacts.details.iter().flat_map(|d| d.inputs().map(|(v, _)| v)));
    let zero = ctx.zero_map(&at_zero);
    let mut all = mass.clone();
    all.extend_from_slice(&b_raw);
    all.extend_from_slice(&c_raw);
    all.extend_from_slice(&residual);
    let all = ctx.a.subs_all(&all, &zero);
    let nn = n * n;
    let m0 = all[..nn].to_vec();
    let b0 = all[nn..2 * nn].to_vec();
    let c0 = all[2 * nn..3 * nn].to_vec();
    let res0 = &all[3 * nn..];

    let mut warnings = Vec::new();
    let point = default_point(ctx);
    for (i, &e) in res0.iter().enumerate() {
        if ctx.a.is_zero(e) {
            continue;
        }
        let mut pt = point.clone();
        pt.resize(ctx.a.n_vars(), 0.0);
        let v = ctx.a.eval(e, &pt);
        // A residual generalised force in the undisturbed motion (a preloaded table spring,
        // gravity on an inclined coordinate): the linear matrices then describe the motion
        // about a state that is not an equilibrium.
        if v.abs() > 1e-9 {
            warnings.push(Diagnostic::warning(
                model.spans.coords.get(i).copied().unwrap_or(model.spans.model),
                format!(
                    "the undisturbed motion is not an equilibrium: the equation of `{}` has the residual {v:.6e} at q = 0",
                    model.coords[i].name
                ),
            ));
        }
    }

    let params = ctx.v.params.clone();
    let dparam = params
        .iter()
        .map(|&pv| {
            [&m0, &b0, &c0].map(|mat| {
                mat.iter().map(|&e| if ctx.a.is_zero(e) { e } else { ctx.a.diff(e, pv) }).collect::<Vec<_>>()
            })
        })
        .collect();

    Equations { mass, forcing, terms, linear: Linearized { m: m0, b: b0, c: c0, dparam }, warnings }
}

/// `(B, C, residual)` before evaluation at the undisturbed motion, from the first-order
/// expansions of the rows: `B_ij = ∂row_i/∂q̇_j`, `C_ij = ∂row_i/∂q_j` (coefficients of a
/// polynomial of degree 1), the residual its constant term.
fn linear_from_expansion(
    ctx: &mut Ctx,
    rows: &[ExprId],
    q: &[VarId],
    qd: &[VarId],
) -> (Vec<ExprId>, Vec<ExprId>, Vec<ExprId>) {
    let n = rows.len();
    let mut b_raw = Vec::with_capacity(n * n);
    let mut c_raw = Vec::with_capacity(n * n);
    for &row in rows {
        for j in 0..n {
            b_raw.push(ctx.a.diff(row, qd[j]));
            c_raw.push(ctx.a.diff(row, q[j]));
        }
    }
    (b_raw, c_raw, rows.to_vec())
}

/// `(B, C, residual)` before evaluation, from derivatives of the parts of E (module doc).
fn linear_from_parts(
    ctx: &mut Ctx,
    fr: &[ExprId],
    fp: &[ExprId],
    dis: &[ExprId],
    qc_lin: &[ExprId],
    dp_dq: &[Vec<ExprId>],
    dp_dt: &[ExprId],
) -> (Vec<ExprId>, Vec<ExprId>, Vec<ExprId>) {
    let n = fr.len();
    let q = ctx.v.q.clone();
    let qd = ctx.v.qd.clone();
    let mut b_raw = Vec::with_capacity(n * n);
    let mut c_raw = Vec::with_capacity(n * n);
    let mut residual = Vec::with_capacity(n);
    for i in 0..n {
        for j in 0..n {
            let mut bt = vec![dp_dq[i][j]];
            let d = ctx.a.diff(fr[i], qd[j]);
            bt.push(ctx.a.neg(d));
            bt.push(ctx.a.diff(dis[i], qd[j]));
            let dq = ctx.a.diff(qc_lin[i], qd[j]);
            bt.push(ctx.a.neg(dq));
            bt.push(ctx.a.diff(dp_dt[i], qd[j]));
            b_raw.push(ctx.a.add(&bt));

            let d = ctx.a.diff(fr[i], q[j]);
            let mut ct = vec![ctx.a.neg(d)];
            ct.push(ctx.a.diff(fp[i], q[j]));
            ct.push(ctx.a.diff(dis[i], q[j]));
            let dq = ctx.a.diff(qc_lin[i], q[j]);
            ct.push(ctx.a.neg(dq));
            ct.push(ctx.a.diff(dp_dt[i], q[j]));
            c_raw.push(ctx.a.add(&ct));
        }
        let nf = ctx.a.neg(fr[i]);
        let nq = ctx.a.neg(qc_lin[i]);
        residual.push(ctx.a.add(&[dp_dt[i], nf, fp[i], dis[i], nq]));
    }
    (b_raw, c_raw, residual)
}

#[cfg(test)]
mod tests {
    use super::super::{CyclicTreatment, contact, energies, kinematics, routh};
    use super::*;

    /// Both ways to the linear matrices agree on the bogie (springs, dampers, creep) and the
    /// top (gyroscopic, gravity): sums of the same products in another order, so 1e-12 of the
    /// matrix scale.
    #[test]
    fn expansion_and_parts_give_the_same_linear_matrices() {
        for name in ["bogie_two_axle.rail", "top_inverted.rail", "wheelset_balancer.rail"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(name);
            let model = rail_dsl::load(&path).map_err(|r| r.diagnostics).unwrap().model;
            let mut mats = Vec::new();
            for expand in [true, false] {
                let mut ctx = Ctx::new(&model);
                let kin: Vec<_> = model.bodies.iter().map(|b| kinematics::body_kinematics(&mut ctx, b)).collect();
                let raw = energies::energies(&mut ctx, &kin).unwrap();
                let contacts = contact::contacts(&mut ctx, &kin).unwrap();
                let red = routh::eliminate(&mut ctx, &raw, CyclicTreatment::Routh).unwrap();
                let eq = equations_by(&mut ctx, &red, &contacts, expand);
                let vars = routh::default_point(&ctx);
                let lin = &eq.linear;
                mats.push([&lin.m, &lin.b, &lin.c].map(|m| ctx.a.eval_many(m, &vars)));
            }
            for (by_expansion, by_parts) in mats[0].iter().zip(&mats[1]) {
                let scale = by_expansion.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                for (x, y) in by_expansion.iter().zip(by_parts) {
                    assert!((x - y).abs() <= 1e-12 * scale, "{name}: {x} vs {y}");
                }
            }
        }
    }
}
