//! Energies: the kinetic energy by König's theorem, the potential energy of springs and gravity,
//! the dissipation function of dampers — each kept as a list of parts by source (body,
//! element), so that the Routh stage can say which part depends on a cyclic coordinate.
//!
//! After this stage holds:
//! - `T = Σ_b ½ m_b v_b·v_b + ½ ω_bᵀ I_b ω_b` (v_b the total time derivative of the centre
//!   position; ω from the rotation sequence). When the last rotations of a body turn about
//!   cyclic coordinates (a wheel's spin) and the inertia tensor is invariant under them
//!   (symmetric about that axis), ω is taken in the frame before those rotations, where the
//!   same tensor applies; T then does not mention the spin angle at all (no `sin² + cos²` left
//!   to cancel). Otherwise the full body frame is used and T may depend on the spin angle,
//!   which the Routh stage reports.
//! - a spring's extension is `u = (r_a − r_b)·e − u⁰`, with `e` the axis of `b`'s frame and
//!   `u⁰` its value at q = 0, cyclic coordinates 0, t = 0 (the undisturbed place; preload is not
//!   modelled); `Π = ½ k u²` (linear), `½ k relu(|u| − c)²` (dead band, relu(x) = (x + |x|)/2),
//!   `∫₀ᵘ F` (table, piecewise linear written with `|u − u_k|`); a 3-D element is the sum over
//!   the three axes. Gravity: `Π = Σ m g z`.
//! - a damper dissipates `Φ = ½ c u̇²` with `u̇` the total time derivative of `u`.

use rail_dsl::diag::Diagnostic;
use rail_dsl::ir;

use super::kinematics::{self as kin, BodyKin, Ctx, M3};
use crate::sym::{ExprId, Func};

/// Where a part of an energy comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    Body(ir::BodyId),
    Element(ir::ElementId),
    Gravity(ir::BodyId),
}

/// One term of an energy and its source.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Part {
    pub source: Source,
    pub expr: ExprId,
}

/// T, Π, Φ by parts, before the elimination of the cyclic coordinates.
#[derive(Clone, Debug, Default)]
pub struct Raw {
    pub kinetic: Vec<Part>,
    pub potential: Vec<Part>,
    pub dissipation: Vec<Part>,
    /// For each body: how many rotations define the frame its rotational energy is taken in.
    pub energy_frame: Vec<usize>,
}

/// Whether the inertia tensor `i` is invariant under rotations about `axis` (structurally:
/// the two other diagonal entries are one node, the off-diagonal entries involving the axis
/// and between the two others are zero).
fn symmetric_about(ctx: &Ctx, i: &M3, axis: ir::Axis) -> bool {
    let a = axis.index();
    let (j, k) = ((a + 1) % 3, (a + 2) % 3);
    i[j][j] == i[k][k] && [(a, j), (a, k), (j, k), (j, a), (k, a), (k, j)].iter().all(|&(r, c)| ctx.a.is_zero(i[r][c]))
}

pub fn lower_inertia(ctx: &mut Ctx, body: &ir::Body) -> M3 {
    [0, 1, 2].map(|r| [0, 1, 2].map(|c| ctx.lower(&body.inertia[r][c])))
}

/// The kinetic energy of one body (König) and the number of rotations of its energy frame.
pub fn kinetic_energy(ctx: &mut Ctx, body: &ir::Body, b: &BodyKin) -> (ExprId, usize) {
    let inertia = lower_inertia(ctx, body);
    let mut m = b.n_rot();
    while m > 0 && b.cyclic_rotation[m - 1] && symmetric_about(ctx, &inertia, b.axes[m - 1]) {
        m -= 1;
    }
    let mass = ctx.lower(&body.mass);
    let v = ctx.tdiff3(b.position);
    let v2 = ctx.dot(v, v);
    let rots = kin::elementary_rotations(ctx, b);
    let w = kin::omega_in_frame(ctx, b, m, &rots);
    let iw = ctx.matvec(&inertia, w);
    let wiw = ctx.dot(w, iw);
    let trans = ctx.a.mul(&[mass, v2]);
    let sum = ctx.a.add2(trans, wiw);
    (ctx.a.scale(0.5, sum), m)
}

/// `F(x) = α + β x + Σ c_k |x − x_k|`: the piecewise-linear function through the given points,
/// extrapolated with the end slopes (relu(z) = (z + |z|)/2 at each interior breakpoint).
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewiseLinear {
    pub alpha: f64,
    pub beta: f64,
    pub kinks: Vec<(f64, f64)>,
}

impl PiecewiseLinear {
    /// None unless there are at least two points with strictly increasing abscissae.
    pub fn through(points: &[(f64, f64)]) -> Option<PiecewiseLinear> {
        if points.len() < 2 || points.windows(2).any(|w| w[1].0 <= w[0].0) {
            return None;
        }
        let slopes: Vec<f64> = points.windows(2).map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0)).collect();
        let (x0, f0, s0) = (points[0].0, points[0].1, slopes[0]);
        // F = f0 + s0 (x − x0) + Σ_k (s_k − s_{k−1}) (x − x_k + |x − x_k|)/2
        let mut alpha = f0 - s0 * x0;
        let mut beta = s0;
        let mut kinks = Vec::new();
        for k in 1..slopes.len() {
            let jump = slopes[k] - slopes[k - 1];
            let xk = points[k].0;
            alpha -= jump * xk / 2.0;
            beta += jump / 2.0;
            kinks.push((xk, jump / 2.0));
        }
        Some(PiecewiseLinear { alpha, beta, kinks })
    }

    pub fn value(&self, ctx: &mut Ctx, x: ExprId) -> ExprId {
        let mut terms = vec![ctx.a.num(self.alpha), ctx.a.scale(self.beta, x)];
        for &(xk, ck) in &self.kinks {
            let xk = ctx.a.num(-xk);
            let d = ctx.a.add2(x, xk);
            let ad = ctx.a.func(Func::Abs, d);
            terms.push(ctx.a.scale(ck, ad));
        }
        ctx.a.add(&terms)
    }

    /// `∫₀ˣ F`, using `∫|x − x_k| dx = ½ (x − x_k)|x − x_k|`.
    pub fn integral(&self, ctx: &mut Ctx, x: ExprId) -> ExprId {
        let x2 = ctx.a.powi(x, 2);
        let mut terms = vec![ctx.a.scale(self.alpha, x), ctx.a.scale(0.5 * self.beta, x2)];
        for &(xk, ck) in &self.kinks {
            let m = ctx.a.num(-xk);
            let d = ctx.a.add2(x, m);
            let ad = ctx.a.func(Func::Abs, d);
            let p = ctx.a.mul2(d, ad);
            terms.push(ctx.a.scale(0.5 * ck, p));
            terms.push(ctx.a.num(-0.5 * ck * (-xk) * xk.abs()));
        }
        ctx.a.add(&terms)
    }
}

/// The extension of an element along one axis of its second point's frame, measured from the
/// undisturbed place.
/// Π(u) of a dead band: ½ k relu(|u| − c)², relu(x) = (x + |x|)/2, zero inside the clearance,
/// so F = Π'(u) = k (|u| − c)₊ sign u. With a smoothing length ε both absolute values become
/// sqrt(x² + ε²): the force is then smooth and odd, its slope at u = 0 is O(k ε²/c²) and it
/// differs from the sharp dead band by at most O(k ε).
pub fn deadband_potential(
    ctx: &mut Ctx,
    u: ExprId,
    clearance: &ir::Expr,
    stiffness: &ir::Expr,
    smoothing: Option<&ir::Expr>,
) -> ExprId {
    let c = ctx.lower(clearance);
    let k = ctx.lower(stiffness);
    let eps2 = smoothing.map(|e| {
        let e = ctx.lower(e);
        ctx.a.powi(e, 2)
    });
    let abs = |ctx: &mut Ctx, x: ExprId| match eps2 {
        None => ctx.a.func(Func::Abs, x),
        Some(e2) => {
            let x2 = ctx.a.powi(x, 2);
            let s = ctx.a.add2(x2, e2);
            ctx.a.sqrt(s)
        }
    };
    let au = abs(ctx, u);
    let x = ctx.a.sub(au, c);
    let ax = abs(ctx, x);
    let s = ctx.a.add2(x, ax);
    let relu = ctx.a.scale(0.5, s);
    let r2 = ctx.a.powi(relu, 2);
    let p = ctx.a.mul2(k, r2);
    ctx.a.scale(0.5, p)
}

pub fn extension(ctx: &mut Ctx, kin: &[BodyKin], el: &ir::Element, axis: usize) -> ExprId {
    let (ra, _) = kin::point(ctx, kin, &el.a);
    let (rb, frame_b) = kin::point(ctx, kin, &el.b);
    let e = Ctx::column(&frame_b, axis);
    let d = ctx.sub3(ra, rb);
    let u = ctx.dot(d, e);
    let mut at_rest: Vec<_> = ctx.v.q.clone();
    at_rest.extend_from_slice(&ctx.v.qc.clone());
    at_rest.push(ctx.v.time);
    let map = ctx.zero_map(&at_rest);
    let u0 = ctx.a.subs(u, &map);
    ctx.a.sub(u, u0)
}

fn element_span(model: &ir::Model, i: usize) -> rail_dsl::diag::Span {
    model.spans.elements.get(i).copied().unwrap_or_default()
}

/// T, Π and Φ by parts.
pub fn energies(ctx: &mut Ctx, kin: &[BodyKin]) -> Result<Raw, Vec<Diagnostic>> {
    let model = ctx.model;
    let mut raw = Raw::default();
    let mut errors = Vec::new();
    for (i, body) in model.bodies.iter().enumerate() {
        let (t, m) = kinetic_energy(ctx, body, &kin[i]);
        raw.kinetic.push(Part { source: Source::Body(ir::BodyId(i as u32)), expr: t });
        raw.energy_frame.push(m);
    }
    if let Some(g) = &model.gravity {
        let g = ctx.lower(g);
        for (i, body) in model.bodies.iter().enumerate() {
            let m = ctx.lower(&body.mass);
            let p = ctx.a.mul(&[m, g, kin[i].position[2]]);
            raw.potential.push(Part { source: Source::Gravity(ir::BodyId(i as u32)), expr: p });
        }
    }
    for (i, el) in model.elements.iter().enumerate() {
        let source = Source::Element(ir::ElementId(i as u32));
        let axes: Vec<(usize, Option<&ir::Characteristic>, Option<&ir::Expr>)> = match &el.direction {
            ir::Direction::Axis(axis, ch) => vec![(axis.index(), Some(ch), None)],
            ir::Direction::Diagonal(ks) => (0..3).map(|j| (j, None, Some(&ks[j]))).collect(),
        };
        let mut terms = Vec::new();
        for (axis, ch, coeff) in axes {
            let lin = match (ch, coeff) {
                (Some(ir::Characteristic::Linear(k)), _) | (None, Some(k)) => Some(k),
                _ => None,
            };
            // A zero coefficient of a 3-D element (e.g. `kz = 0`) contributes nothing.
            if let Some(ir::Expr::Num(x)) = lin
                && *x == 0.0
            {
                continue;
            }
            let u = extension(ctx, kin, el, axis);
            let term = match (el.kind, lin, ch) {
                (ir::ElementKind::Spring, Some(k), _) => {
                    // Π = ½ k u²
                    let k = ctx.lower(k);
                    let u2 = ctx.a.powi(u, 2);
                    let p = ctx.a.mul2(k, u2);
                    ctx.a.scale(0.5, p)
                }
                (ir::ElementKind::Damper, Some(c), _) => {
                    // Φ = ½ c u̇²
                    let c = ctx.lower(c);
                    let ud = ctx.tdiff(u);
                    let ud2 = ctx.a.powi(ud, 2);
                    let p = ctx.a.mul2(c, ud2);
                    ctx.a.scale(0.5, p)
                }
                (
                    ir::ElementKind::Spring,
                    None,
                    Some(ir::Characteristic::DeadBand { clearance, stiffness, smoothing }),
                ) => deadband_potential(ctx, u, clearance, stiffness, smoothing.as_ref()),
                (ir::ElementKind::Spring, None, Some(ir::Characteristic::Table(points))) => {
                    match PiecewiseLinear::through(points) {
                        Some(f) => f.integral(ctx, u),
                        None => {
                            errors.push(
                                Diagnostic::error(
                                    element_span(model, i),
                                    format!(
                                        "the force table of `{}` needs at least two points with increasing displacement",
                                        el.name
                                    ),
                                )
                                .with_help("write `force table(u1 : F1, u2 : F2, ...)` with u1 < u2 < ..."),
                            );
                            continue;
                        }
                    }
                }
                (ir::ElementKind::Damper, None, _) => {
                    errors.push(
                        Diagnostic::error(
                            element_span(model, i),
                            format!("damper `{}`: only linear damping is supported", el.name),
                        )
                        .with_help("write `coefficient C` (N*s/m)"),
                    );
                    continue;
                }
                _ => unreachable!("energies: every characteristic is matched above"),
            };
            terms.push(term);
        }
        let expr = ctx.a.add(&terms);
        match el.kind {
            ir::ElementKind::Spring => raw.potential.push(Part { source, expr }),
            ir::ElementKind::Damper => raw.dissipation.push(Part { source, expr }),
        }
    }
    if errors.is_empty() { Ok(raw) } else { Err(errors) }
}
