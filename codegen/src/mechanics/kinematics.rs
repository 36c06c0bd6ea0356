//! Kinematics: the model's variables in the arena, lowering of IR expressions, rotation
//! matrices from the rotation sequences, angular velocities, positions of points and total time
//! derivatives.
//!
//! After this stage holds, for every body: its centre position `r_c` (inertial frame), the
//! cumulative rotations `R^(m) = R1⋯Rm` for `m = 0..=n`, the total time derivatives `θ̇_k` of
//! its rotation angles, and hence
//! - the inertial angular velocity `ω = Σ_k R^(k) e_{axis_k} θ̇_k` (the k-th rotation turns about
//!   the k-th axis of the frame it starts from, which `R_k` leaves fixed: `R^(k−1) e = R^(k) e`);
//! - its components in the frame after `m` rotations, `R^(m)ᵀ ω` (for `m = n` this is the
//!   body-frame `ω_b = Σ_k (R_{k+1}⋯R_n)ᵀ e_{axis_k} θ̇_k`).
//!
//! No matrix is differentiated: angular velocities come from the sequence.

use std::collections::HashMap;

use rail_dsl::ir;

use crate::sym::{Arena, ExprId, Func, VarId};

pub type V3 = [ExprId; 3];
pub type M3 = [[ExprId; 3]; 3];

/// The variables of a derivation, by role, in the arena.
#[derive(Clone, Debug)]
pub struct Vars {
    pub params: Vec<VarId>,
    pub q: Vec<VarId>,
    pub qd: Vec<VarId>,
    pub qdd: Vec<VarId>,
    /// Cyclic coordinates (positions) and their velocities.
    pub qc: Vec<VarId>,
    pub qcd: Vec<VarId>,
    pub time: VarId,
}

/// The arena with the model's variables: the state shared by every derivation stage.
#[derive(Debug)]
pub struct Ctx<'m> {
    pub model: &'m ir::Model,
    pub a: Arena,
    pub v: Vars,
}

/// A fresh variable name: `base` unless taken, else `base_`, `base__`, ...
fn fresh(a: &mut Arena, base: &str) -> VarId {
    let mut name = base.to_string();
    while a.find_var(&name).is_some() {
        name.push('_');
    }
    a.var_id(&name)
}

impl<'m> Ctx<'m> {
    /// Declares the variables in a fixed order: parameters, q, q̇, q̈, cyclic q and q̇, t.
    pub fn new(model: &'m ir::Model) -> Ctx<'m> {
        let mut a = Arena::new();
        let params = model.params.iter().map(|p| fresh(&mut a, &p.name)).collect();
        let q = model.coords.iter().map(|c| fresh(&mut a, &c.name)).collect();
        let qd = model.coords.iter().map(|c| fresh(&mut a, &format!("{}_dot", c.name))).collect();
        let qdd = model.coords.iter().map(|c| fresh(&mut a, &format!("{}_ddot", c.name))).collect();
        let qc = model.cyclics.iter().map(|c| fresh(&mut a, &c.name)).collect();
        let qcd = model.cyclics.iter().map(|c| fresh(&mut a, &format!("{}_dot", c.name))).collect();
        let time = fresh(&mut a, "t");
        Ctx { model, a, v: Vars { params, q, qd, qdd, qc, qcd, time } }
    }

    pub fn var(&mut self, v: VarId) -> ExprId {
        self.a.var_expr(v)
    }

    /// An IR expression as a node of the arena.
    pub fn lower(&mut self, e: &ir::Expr) -> ExprId {
        use ir::Expr::*;
        match e {
            Num(x) => self.a.num(*x),
            Const(c) => self.a.num(c.value()),
            Param(p) => self.a.var_expr(self.v.params[p.index()]),
            Coord(c) => self.a.var_expr(self.v.q[c.index()]),
            Cyclic(c) => self.a.var_expr(self.v.qc[c.index()]),
            Time => self.a.var_expr(self.v.time),
            Neg(x) => {
                let x = self.lower(x);
                self.a.neg(x)
            }
            Add(x, y) => {
                let (x, y) = (self.lower(x), self.lower(y));
                self.a.add2(x, y)
            }
            Sub(x, y) => {
                let (x, y) = (self.lower(x), self.lower(y));
                self.a.sub(x, y)
            }
            Mul(x, y) => {
                let (x, y) = (self.lower(x), self.lower(y));
                self.a.mul2(x, y)
            }
            Div(x, y) => {
                let (x, y) = (self.lower(x), self.lower(y));
                self.a.div(x, y)
            }
            Pow(x, y) => {
                let (x, y) = (self.lower(x), self.lower(y));
                self.a.pow(x, y)
            }
            Call(f, x) => {
                let x = self.lower(x);
                match f {
                    ir::Func::Sin => self.a.func(Func::Sin, x),
                    ir::Func::Cos => self.a.func(Func::Cos, x),
                    ir::Func::Tan => self.a.func(Func::Tan, x),
                    ir::Func::Exp => self.a.func(Func::Exp, x),
                    ir::Func::Ln => self.a.func(Func::Ln, x),
                    ir::Func::Abs => self.a.func(Func::Abs, x),
                    ir::Func::Sqrt => self.a.sqrt(x),
                }
            }
        }
    }

    /// The total time derivative `ė = Σ ∂e/∂q_i q̇_i + Σ ∂e/∂q_c q̇_c + ∂e/∂t`.
    pub fn tdiff(&mut self, e: ExprId) -> ExprId {
        let mut terms = Vec::new();
        let pairs: Vec<(VarId, VarId)> =
            self.v.q.iter().zip(&self.v.qd).chain(self.v.qc.iter().zip(&self.v.qcd)).map(|(&x, &xd)| (x, xd)).collect();
        for (x, xd) in pairs {
            let d = self.a.diff(e, x);
            if !self.a.is_zero(d) {
                let xd = self.a.var_expr(xd);
                terms.push(self.a.mul2(d, xd));
            }
        }
        let dt = self.a.diff(e, self.v.time);
        terms.push(dt);
        self.a.add(&terms)
    }

    pub fn tdiff3(&mut self, r: V3) -> V3 {
        r.map(|x| self.tdiff(x))
    }

    /// Whether `e` depends on any cyclic coordinate (position).
    pub fn depends_on_cyclic(&self, e: ExprId) -> bool {
        self.v.qc.iter().any(|&c| self.a.depends_on(e, c))
    }

    /// A substitution map sending the given variables to zero.
    pub fn zero_map(&mut self, vars: &[VarId]) -> HashMap<VarId, ExprId> {
        let z = self.a.zero();
        vars.iter().map(|&v| (v, z)).collect()
    }

    // ---- small vector algebra on expressions ----

    pub fn dot(&mut self, x: V3, y: V3) -> ExprId {
        let t: Vec<ExprId> = (0..3).map(|i| self.a.mul2(x[i], y[i])).collect();
        self.a.add(&t)
    }
    pub fn cross(&mut self, x: V3, y: V3) -> V3 {
        let c = |s: &mut Self, i: usize, j: usize| {
            let p = s.a.mul2(x[i], y[j]);
            let q = s.a.mul2(x[j], y[i]);
            s.a.sub(p, q)
        };
        [c(self, 1, 2), c(self, 2, 0), c(self, 0, 1)]
    }
    pub fn add3(&mut self, x: V3, y: V3) -> V3 {
        [0, 1, 2].map(|i| self.a.add2(x[i], y[i]))
    }
    pub fn sub3(&mut self, x: V3, y: V3) -> V3 {
        [0, 1, 2].map(|i| self.a.sub(x[i], y[i]))
    }
    pub fn scale3(&mut self, k: ExprId, x: V3) -> V3 {
        x.map(|e| self.a.mul2(k, e))
    }
    pub fn matvec(&mut self, m: &M3, x: V3) -> V3 {
        [0, 1, 2].map(|i| {
            let t: Vec<ExprId> = (0..3).map(|j| self.a.mul2(m[i][j], x[j])).collect();
            self.a.add(&t)
        })
    }
    /// `mᵀ x`.
    pub fn matvec_t(&mut self, m: &M3, x: V3) -> V3 {
        [0, 1, 2].map(|i| {
            let t: Vec<ExprId> = (0..3).map(|j| self.a.mul2(m[j][i], x[j])).collect();
            self.a.add(&t)
        })
    }
    pub fn matmul(&mut self, m: &M3, n: &M3) -> M3 {
        [0, 1, 2].map(|i| {
            [0, 1, 2].map(|j| {
                let t: Vec<ExprId> = (0..3).map(|k| self.a.mul2(m[i][k], n[k][j])).collect();
                self.a.add(&t)
            })
        })
    }
    pub fn identity(&mut self) -> M3 {
        let (o, z) = (self.a.one(), self.a.zero());
        [[o, z, z], [z, o, z], [z, z, o]]
    }
    pub fn unit(&mut self, axis: ir::Axis) -> V3 {
        let (o, z) = (self.a.one(), self.a.zero());
        let mut e = [z, z, z];
        e[axis.index()] = o;
        e
    }
    pub fn column(m: &M3, j: usize) -> V3 {
        [m[0][j], m[1][j], m[2][j]]
    }

    /// The elementary rotation about `axis` by `angle` (active, right-handed).
    pub fn elementary(&mut self, axis: ir::Axis, angle: ExprId) -> M3 {
        let c = self.a.cos(angle);
        let s = self.a.sin(angle);
        let ms = self.a.neg(s);
        let (o, z) = (self.a.one(), self.a.zero());
        match axis {
            ir::Axis::X => [[o, z, z], [z, c, ms], [z, s, c]],
            ir::Axis::Y => [[c, z, s], [z, o, z], [ms, z, c]],
            ir::Axis::Z => [[c, ms, z], [s, c, z], [z, z, o]],
        }
    }
}

/// The kinematics of one body.
#[derive(Clone, Debug)]
pub struct BodyKin {
    /// Centre of mass, inertial frame.
    pub position: V3,
    /// `R^(m) = R1⋯Rm`, m = 0..=n.
    pub prefix: Vec<M3>,
    pub axes: Vec<ir::Axis>,
    pub angles: Vec<ExprId>,
    /// Total time derivatives of the angles.
    pub rates: Vec<ExprId>,
    /// Whether the k-th angle depends on a cyclic coordinate (a spin).
    pub cyclic_rotation: Vec<bool>,
}

impl BodyKin {
    pub fn n_rot(&self) -> usize {
        self.axes.len()
    }
    pub fn rotation(&self) -> &M3 {
        self.prefix.last().expect("prefix has R^(0)")
    }
}

pub fn body_kinematics(ctx: &mut Ctx, body: &ir::Body) -> BodyKin {
    let position = [0, 1, 2].map(|i| ctx.lower(&body.position[i]));
    let mut prefix = vec![ctx.identity()];
    let mut axes = Vec::new();
    let mut angles = Vec::new();
    let mut rates = Vec::new();
    let mut cyclic_rotation = Vec::new();
    for rot in &body.rotations {
        let angle = ctx.lower(&rot.angle);
        let r = ctx.elementary(rot.axis, angle);
        let next = ctx.matmul(prefix.last().expect("nonempty"), &r);
        prefix.push(next);
        axes.push(rot.axis);
        rates.push(ctx.tdiff(angle));
        cyclic_rotation.push(ctx.depends_on_cyclic(angle));
        angles.push(angle);
    }
    BodyKin { position, prefix, axes, angles, rates, cyclic_rotation }
}

/// Inertial angular velocity `ω = Σ_k R^(k) e_{axis_k} θ̇_k`.
pub fn omega_inertial(ctx: &mut Ctx, b: &BodyKin) -> V3 {
    let mut w = [ctx.a.zero(); 3];
    for k in 0..b.n_rot() {
        let e = Ctx::column(&b.prefix[k + 1], b.axes[k].index());
        let term = ctx.scale3(b.rates[k], e);
        w = ctx.add3(w, term);
    }
    w
}

/// Angular velocity in the frame after `m` rotations: `R^(m)ᵀ ω`, built directly as
/// `Σ_k (R_{k+1}⋯R_m)ᵀ e θ̇_k` for k ≤ m plus `(R_{m+1}⋯R_k) e θ̇_k` for k > m, so that no
/// `sin² + cos²` is left to cancel.
pub fn omega_in_frame(ctx: &mut Ctx, b: &BodyKin, m: usize, rot: &[M3]) -> V3 {
    let mut w = [ctx.a.zero(); 3];
    for k in 0..b.n_rot() {
        let mut e = ctx.unit(b.axes[k]);
        if k < m {
            // (R_{k+1}⋯R_m)ᵀ e = R_mᵀ ⋯ R_{k+1}ᵀ e: apply R_{k+1}ᵀ first.
            for r in &rot[k + 1..m] {
                e = ctx.matvec_t(r, e);
            }
        } else {
            // (R_{m+1}⋯R_k) e, with R_k e = e: apply R_{k−1} first, ..., R_{m+1} last.
            for r in rot[m..k].iter().rev() {
                e = ctx.matvec(r, e);
            }
        }
        let term = ctx.scale3(b.rates[k], e);
        w = ctx.add3(w, term);
    }
    w
}

/// The elementary matrices `R_k` of a body (for [`omega_in_frame`]).
pub fn elementary_rotations(ctx: &mut Ctx, b: &BodyKin) -> Vec<M3> {
    (0..b.n_rot()).map(|k| ctx.elementary(b.axes[k], b.angles[k])).collect()
}

/// The origin and orientation of a frame: `(origin, R)` with inertial components.
pub fn frame(ctx: &mut Ctx, kin: &[BodyKin], f: &ir::FrameRef) -> (V3, M3) {
    match f {
        ir::FrameRef::Track => {
            let z = ctx.a.zero();
            let origin = match ctx.model.forward() {
                Some(c) => [ctx.a.var_expr(ctx.v.qc[c.index()]), z, z],
                None => [z, z, z],
            };
            (origin, ctx.identity())
        }
        ir::FrameRef::Body { body, after } => {
            let b = &kin[body.index()];
            let after = (*after).min(b.n_rot());
            (b.position, b.prefix[after])
        }
    }
}

/// Inertial position of a point and the orientation of its frame.
pub fn point(ctx: &mut Ctx, kin: &[BodyKin], p: &ir::Point) -> (V3, M3) {
    let (origin, r) = frame(ctx, kin, &p.frame);
    let offset = [0, 1, 2].map(|i| ctx.lower(&p.offset[i]));
    let rel = ctx.matvec(&r, offset);
    (ctx.add3(origin, rel), r)
}
