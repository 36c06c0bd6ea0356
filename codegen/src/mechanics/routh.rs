//! Routh: the check that the cyclic coordinates are cyclic, and their elimination.
//!
//! After this stage holds:
//! - T, Π and Φ do not depend on any cyclic coordinate (checked numerically on each part, at
//!   random points with randomly scaled parameters, so an accidental dependence through a
//!   parameter value is caught too; a part that depends only structurally, e.g. through
//!   `sin²β + cos²β`, passes and the cyclic positions are then set to 0 in it, which changes
//!   nothing);
//! - [`CyclicTreatment::Routh`]: the cyclic momenta `p_c = ∂T/∂q̇_c` are fixed at their
//!   undisturbed values `α_c = p_c(q = 0, q̇ = 0, q̇_c = rate_c, t = 0)`; the linear system
//!   `p_c(q, q̇, q̇_c) = α_c` is solved for the cyclic velocities (Gaussian elimination with
//!   pivots chosen by their value at the default parameters; the cyclic block of the inertia
//!   is usually diagonal); `R = T − Σ α_c q̇_c` with them substituted, a function of q, q̇, t;
//! - [`CyclicTreatment::Prescribed`]: the cyclic velocities are held at their rates (a
//!   rheonomic constraint, the drive supplying whatever force it takes) and `R = T|_{q̇_c = rate}`;
//! - `R = R2 + R1 − R0` by order in q̇ (seed stability-of-locomotives-and-cars).
//!
//! The two treatments differ when the cyclic velocities are coupled to the position velocities
//! in T (`∂²T/∂q̇_c∂q̇_i ≠ 0`): Routh then lowers the apparent mass (a sprung mass moving
//! fore and aft on a freely rolling cart: `m1 m2/(m1 + m2)` instead of `m1`), and adds
//! gyroscopic terms when the coupling depends on q. With no such coupling — the lateral models
//! here, where the spin inertia is symmetric and the forward motion is uncoupled — they agree.

use std::collections::HashMap;

use rail_dsl::diag::{Diagnostic, Span};
use rail_dsl::ir;

use super::CyclicTreatment;
use super::energies::{Part, Raw, Source};
use super::kinematics::{BodyKin, Ctx};
use crate::sym::{ExprId, Node, VarId};

/// The energies after elimination of the cyclic coordinates.
#[derive(Clone, Debug)]
pub struct Reduced {
    /// T with the cyclic positions at 0 (cyclic velocities still variables).
    pub kinetic: ExprId,
    pub potential: ExprId,
    /// Φ with the cyclic positions at 0 (cyclic velocities still variables).
    pub dissipation: ExprId,
    pub routhian: ExprId,
    pub r2: ExprId,
    pub r1: ExprId,
    pub r0: ExprId,
    /// The cyclic velocities as functions of q, q̇, t (Routh) or their rates (prescribed).
    pub cyclic_velocity: Vec<ExprId>,
    /// The steady rates.
    pub rates: Vec<ExprId>,
    /// The undisturbed cyclic momenta α_c (Routh) — for the prescribed treatment the momenta
    /// at the steady motion, for information.
    pub momenta: Vec<ExprId>,
}

/// A small deterministic generator (xorshift64*), for the random points of the dependence check.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [−1, 1].
    fn sym(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
}

/// Random points for the dependence check: parameters at their defaults times a factor in
/// [0.75, 1.25], coordinates in [−0.3, 0.3], velocities in [−1, 1], cyclic positions in
/// [−3, 3], time in [0, 1].
fn random_points(ctx: &Ctx, count: usize) -> Vec<Vec<f64>> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let n = ctx.a.n_vars();
    (0..count)
        .map(|_| {
            let mut v: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
            for (i, p) in ctx.model.params.iter().enumerate() {
                v[ctx.v.params[i].index()] = p.value * (1.0 + 0.25 * rng.sym());
            }
            for &q in &ctx.v.q {
                v[q.index()] = 0.3 * rng.sym();
            }
            for &c in &ctx.v.qc {
                v[c.index()] = 3.0 * rng.sym();
            }
            v[ctx.v.time.index()] = rng.next();
            v
        })
        .collect()
}

/// The values at default parameters, everything else 0.
pub fn default_point(ctx: &Ctx) -> Vec<f64> {
    let mut v = vec![0.0; ctx.a.n_vars()];
    for (i, p) in ctx.model.params.iter().enumerate() {
        v[ctx.v.params[i].index()] = p.value;
    }
    v
}

/// Whether `part` changes with `var` at any of the points: `|∂part/∂var|` beyond 1e-9 of the
/// sum of the magnitudes of its terms (round-off in a cancelling `sin² + cos²` is ~1e-16 of
/// them; a real dependence is of their order).
fn depends_numerically(ctx: &mut Ctx, part: ExprId, var: VarId, points: &[Vec<f64>]) -> bool {
    let d = ctx.a.diff(part, var);
    if ctx.a.is_zero(d) {
        return false;
    }
    let terms: Vec<ExprId> = match ctx.a.node(part) {
        Node::Add(ts) => ts.to_vec(),
        _ => vec![part],
    };
    points.iter().any(|p| {
        let mut p = p.clone();
        p.resize(ctx.a.n_vars(), 0.0);
        let dv = ctx.a.eval(d, &p);
        let scale: f64 = ctx.a.eval_many(&terms, &p).iter().map(|x| x.abs()).sum();
        // NaN counts as a dependence (it cannot be shown absent).
        dv.is_nan() || dv.abs() > 1e-9 * scale || (scale == 0.0 && dv != 0.0)
    })
}

fn span_of(v: &[Span], i: usize) -> Span {
    v.get(i).copied().unwrap_or_default()
}

/// Checks that no part of T, Π, Φ depends on a cyclic coordinate; one diagnostic per
/// (cyclic coordinate, energy) naming the bodies or elements responsible.
pub fn check_cyclic(ctx: &mut Ctx, kin: &[BodyKin], raw: &Raw) -> Result<(), Vec<Diagnostic>> {
    let model = ctx.model;
    let points = random_points(ctx, 3);
    let mut errors = Vec::new();
    for (c, cyc) in model.cyclics.iter().enumerate() {
        let var = ctx.v.qc[c];
        for (what, parts) in [
            ("kinetic energy T", &raw.kinetic),
            ("potential energy Π", &raw.potential),
            ("dissipation function Φ", &raw.dissipation),
        ] {
            let culprits: Vec<Part> =
                parts.iter().copied().filter(|p| depends_numerically(ctx, p.expr, var, &points)).collect();
            if culprits.is_empty() {
                continue;
            }
            let names: Vec<String> = culprits.iter().map(|p| describe(model, p.source)).collect();
            let mut d = Diagnostic::error(
                span_of(&model.spans.cyclics, c),
                format!(
                    "`{}` is declared cyclic, but the {what} depends on it (through {})",
                    cyc.name,
                    names.join(", ")
                ),
            );
            for p in &culprits {
                let (span, label) = match p.source {
                    Source::Body(b) | Source::Gravity(b) => (span_of(&model.spans.bodies, b.index()), "this body"),
                    Source::Element(e) => (span_of(&model.spans.elements, e.index()), "this element"),
                };
                d = d.with_label(span, label);
            }
            d = d.with_help(hint(ctx, kin, c, &culprits));
            errors.push(d);
        }
    }
    if errors.is_empty() { Ok(()) } else { Err(errors) }
}

fn describe(model: &ir::Model, s: Source) -> String {
    match s {
        Source::Body(b) => format!("body `{}`", model.bodies[b.index()].name),
        Source::Gravity(b) => format!("the weight of body `{}`", model.bodies[b.index()].name),
        Source::Element(e) => {
            let el = &model.elements[e.index()];
            let kind = match el.kind {
                ir::ElementKind::Spring => "spring",
                ir::ElementKind::Damper => "damper",
            };
            format!("{kind} `{}`", el.name)
        }
    }
}

/// The most likely cause, as a help line.
fn hint(ctx: &mut Ctx, kin: &[BodyKin], c: usize, culprits: &[Part]) -> String {
    let model = ctx.model;
    let name = &model.cyclics[c].name;
    let var = ctx.v.qc[c];
    for p in culprits {
        if let Source::Body(b) = p.source {
            let bk = &kin[b.index()];
            if let Some(k) = (0..bk.n_rot()).find(|&k| ctx.a.depends_on(bk.angles[k], var)) {
                let axis = ["x", "y", "z"][bk.axes[k].index()];
                let others = match bk.axes[k] {
                    ir::Axis::X => "Jy = Jz",
                    ir::Axis::Y => "Jx = Jz",
                    ir::Axis::Z => "Jx = Jy",
                };
                if k + 1 == bk.n_rot() {
                    return format!(
                        "body `{}` turns about its {axis} axis with `{name}`, but its inertia is not symmetric about that axis: the kinetic energy then changes with the angle; make it a body of revolution ({others} as one expression, no products of inertia with that axis) or declare `{name}` as a `coord`",
                        model.bodies[b.index()].name
                    );
                }
                return format!(
                    "the rotation of body `{}` about {axis} with `{name}` is followed by further rotations, so the energy changes with `{name}`; put the rotation through a cyclic coordinate last in the sequence",
                    model.bodies[b.index()].name
                );
            }
            return format!(
                "the velocity of body `{}` changes with `{name}`; a cyclic coordinate may enter positions only as an added offset (e.g. `s + a`)",
                model.bodies[b.index()].name
            );
        }
    }
    if model.cyclics[c].forward {
        format!(
            "attach elements to `track(...)`, which moves with `{name}`, rather than to a fixed place, and make sure both ends move with `{name}`"
        )
    } else {
        format!(
            "attach elements to a sub-frame that does not turn with `{name}` (e.g. `rotation yaw(psi) as box spin({name})` and `axle.box(...)`)"
        )
    }
}

/// Solves the small dense system `a x = b` symbolically by Gaussian elimination, choosing each
/// pivot as the entry of largest magnitude at `point`. None if singular there.
pub fn solve(ctx: &mut Ctx, mut a: Vec<Vec<ExprId>>, mut b: Vec<ExprId>, point: &[f64]) -> Option<Vec<ExprId>> {
    let n = b.len();
    let mut p = point.to_vec();
    for k in 0..n {
        p.resize(ctx.a.n_vars(), 0.0);
        let (piv, val) = (k..n)
            .map(|r| (r, ctx.a.eval(a[r][k], &p).abs()))
            .fold((k, -1.0), |best, x| if x.1 > best.1 { x } else { best });
        if val.is_nan() || val <= 0.0 {
            return None;
        }
        a.swap(k, piv);
        b.swap(k, piv);
        for r in k + 1..n {
            if ctx.a.is_zero(a[r][k]) {
                continue;
            }
            let f = ctx.a.div(a[r][k], a[k][k]);
            let pivot_row = a[k].clone();
            for (j, &akj) in pivot_row.iter().enumerate().skip(k) {
                let t = ctx.a.mul2(f, akj);
                a[r][j] = ctx.a.sub(a[r][j], t);
            }
            let t = ctx.a.mul2(f, b[k]);
            b[r] = ctx.a.sub(b[r], t);
        }
    }
    let mut x = vec![ctx.a.zero(); n];
    for k in (0..n).rev() {
        let mut s = vec![b[k]];
        for j in k + 1..n {
            let t = ctx.a.mul2(a[k][j], x[j]);
            s.push(ctx.a.neg(t));
        }
        let num = ctx.a.add(&s);
        x[k] = ctx.a.div(num, a[k][k]);
    }
    Some(x)
}

fn sum_parts(ctx: &mut Ctx, parts: &[Part]) -> ExprId {
    let es: Vec<ExprId> = parts.iter().map(|p| p.expr).collect();
    ctx.a.add(&es)
}

/// Eliminates the cyclic coordinates from the energies (after [`check_cyclic`]).
pub fn eliminate(ctx: &mut Ctx, raw: &Raw, treatment: CyclicTreatment) -> Result<Reduced, Vec<Diagnostic>> {
    let model = ctx.model;
    let qc0 = ctx.zero_map(&ctx.v.qc.clone());
    let t = sum_parts(ctx, &raw.kinetic);
    let kinetic = ctx.a.subs(t, &qc0);
    let p = sum_parts(ctx, &raw.potential);
    let potential = ctx.a.subs(p, &qc0);
    let f = sum_parts(ctx, &raw.dissipation);
    let dissipation = ctx.a.subs(f, &qc0);

    let rates: Vec<ExprId> = model.cyclics.iter().map(|c| ctx.lower(&c.rate)).collect();
    let nc = rates.len();
    let qcd = ctx.v.qcd.clone();
    let momenta_expr: Vec<ExprId> = qcd.iter().map(|&v| ctx.a.diff(kinetic, v)).collect();
    // α_c: the momenta in the undisturbed motion.
    let mut undisturbed: HashMap<VarId, ExprId> = HashMap::new();
    let z = ctx.a.zero();
    for &v in ctx.v.q.iter().chain(&ctx.v.qd).chain(std::iter::once(&ctx.v.time)) {
        undisturbed.insert(v, z);
    }
    for (c, &v) in qcd.iter().enumerate() {
        undisturbed.insert(v, rates[c]);
    }
    let momenta = ctx.a.subs_all(&momenta_expr, &undisturbed);

    let (routhian, cyclic_velocity) = match treatment {
        CyclicTreatment::Prescribed => {
            let map: HashMap<VarId, ExprId> = qcd.iter().copied().zip(rates.iter().copied()).collect();
            (ctx.a.subs(kinetic, &map), rates.clone())
        }
        CyclicTreatment::Routh => {
            // p_c = Σ_d A_cd q̇_d + b_c (T is quadratic in the velocities): A x = α − b.
            let a: Vec<Vec<ExprId>> =
                momenta_expr.iter().map(|&pc| qcd.iter().map(|&v| ctx.a.diff(pc, v)).collect()).collect();
            let no_cyclic_velocity = ctx.zero_map(&qcd);
            let b: Vec<ExprId> = momenta_expr
                .iter()
                .zip(&momenta)
                .map(|(&pc, &alpha)| {
                    let rest = ctx.a.subs(pc, &no_cyclic_velocity);
                    ctx.a.sub(alpha, rest)
                })
                .collect();
            let point = default_point(ctx);
            let Some(x) = solve(ctx, a, b, &point) else {
                return Err(vec![
                    Diagnostic::error(
                        model.spans.cyclics.first().copied().unwrap_or(model.spans.model),
                        "the kinetic energy is singular in the cyclic velocities (a cyclic coordinate moves no mass)",
                    )
                    .with_help("every cyclic coordinate must move a body with mass or inertia"),
                ]);
            };
            let map: HashMap<VarId, ExprId> = qcd.iter().copied().zip(x.iter().copied()).collect();
            let t_sub = ctx.a.subs(kinetic, &map);
            let mut terms = vec![t_sub];
            for c in 0..nc {
                let ax = ctx.a.mul2(momenta[c], x[c]);
                terms.push(ctx.a.neg(ax));
            }
            (ctx.a.add(&terms), x)
        }
    };

    // Orders in q̇: R(λ q̇) = λ² R2 + λ R1 − R0.
    let lambda = {
        let mut name = String::from("lambda_order");
        while ctx.a.find_var(&name).is_some() {
            name.push('_');
        }
        ctx.a.var_id(&name)
    };
    let l = ctx.a.var_expr(lambda);
    let mut scaled: HashMap<VarId, ExprId> = HashMap::new();
    for &v in &ctx.v.qd.clone() {
        let ve = ctx.a.var_expr(v);
        scaled.insert(v, ctx.a.mul2(l, ve));
    }
    let rl = ctx.a.subs(routhian, &scaled);
    let l0 = ctx.zero_map(&[lambda]);
    let d1 = ctx.a.diff(rl, lambda);
    let d2 = ctx.a.diff(d1, lambda);
    let r1 = ctx.a.subs(d1, &l0);
    let r2h = ctx.a.subs(d2, &l0);
    let r2 = ctx.a.scale(0.5, r2h);
    let r00 = ctx.a.subs(rl, &l0);
    let r0 = ctx.a.neg(r00);

    Ok(Reduced { kinetic, potential, dissipation, routhian, r2, r1, r0, cyclic_velocity, rates, momenta })
}
