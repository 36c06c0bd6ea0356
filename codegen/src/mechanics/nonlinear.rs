//! The scalar nonlinearities of a model, for Chebyshev linearisation
//! ([`rail_runtime::chebyshev`]): every spring with a nonlinear characteristic (`deadband`,
//! `table`) acts on one scalar argument, its extension `u = (r_a − r_b)·e − u⁰` (the same
//! expression the energies use, [`super::energies::extension`]).
//!
//! After [`scalar_nonlinearities`] holds, for each such spring in declaration order: the
//! gradient `g = ∂u/∂q` at the undisturbed motion (q = 0, cyclic coordinates and t at 0, where
//! `u⁰` is taken) as expressions of the parameters; [`Nonlinearities::at`] evaluates them and
//! gives the characteristic `F(u)` as a number function, with the Taylor slope that the linear
//! `C` already holds: `Π''(0)` differentiated by the symbolic engine itself (so the convention
//! `d|x|/dx = sign x`, `sign 0 = 0` of the derivation applies: a dead band with clearance > 0
//! has slope 0, it is invisible to the linear equations). The equivalent system at the
//! arguments' amplitudes is then `M, B, C + Σ (k_eq,i − Π_i''(0)) g_i g_iᵀ`; the first-order
//! term `Π'(0) ∂²u/∂q²` is zero because F(0) = 0 for both characteristics (a table through a
//! nonzero F(0) would be a preload, which the language does not model).
//! Left out: the nonlinear creep laws and tabulated profiles (not scalar spring
//! characteristics), and the curvature of u in q (g is taken at q = 0).

use std::sync::Arc;

use rail_dsl::ir;
use rail_runtime::chebyshev::ScalarNonlinearity;

use super::energies::{self, PiecewiseLinear, extension};
use super::kinematics::{self, Ctx};
use crate::sym::{Arena, ExprId, VarId};

/// A nonlinear spring: its element, characteristic and the symbolic gradient of its argument.
#[derive(Clone, Debug)]
pub struct NonlinearSpring {
    pub element: ir::ElementId,
    pub name: String,
    pub characteristic: ir::Characteristic,
    /// `∂u/∂q_j` at q = 0, expressions of the parameters (variables of [`Nonlinearities`]).
    pub g: Vec<ExprId>,
    /// `Π''(u)` at u = 0 as an expression of the parameters.
    pub taylor_slope: ExprId,
}

/// The nonlinear springs of a model with the arena their expressions live in.
#[derive(Clone, Debug)]
pub struct Nonlinearities {
    arena: Arena,
    params: Vec<VarId>,
    pub springs: Vec<NonlinearSpring>,
}

/// The nonlinear springs of `model`, in declaration order.
pub fn scalar_nonlinearities(model: &ir::Model) -> Nonlinearities {
    let mut ctx = Ctx::new(model);
    let kin: Vec<kinematics::BodyKin> = model.bodies.iter().map(|b| kinematics::body_kinematics(&mut ctx, b)).collect();
    let mut at_rest: Vec<VarId> = ctx.v.q.clone();
    at_rest.extend_from_slice(&ctx.v.qc.clone());
    at_rest.push(ctx.v.time);
    let rest = ctx.zero_map(&at_rest);
    // A fresh variable for the argument of Π(u), to take Π''(0) by the engine's rules.
    let mut name = String::from("u");
    while ctx.a.find_var(&name).is_some() {
        name.push('_');
    }
    let u_var = ctx.a.var_id(&name);
    let u = ctx.var(u_var);
    let u_zero = std::collections::HashMap::from([(u_var, ctx.a.num(0.0))]);
    let mut springs = Vec::new();
    for (i, el) in model.elements.iter().enumerate() {
        let (ir::ElementKind::Spring, ir::Direction::Axis(axis, ch)) = (el.kind, &el.direction) else { continue };
        let potential = match ch {
            ir::Characteristic::Linear(_) => continue,
            ir::Characteristic::DeadBand { clearance, stiffness, smoothing } => {
                energies::deadband_potential(&mut ctx, u, clearance, stiffness, smoothing.as_ref())
            }
            // Rejected by validation and by the energies when not increasing; skip it here.
            ir::Characteristic::Table(points) => match PiecewiseLinear::through(points) {
                Some(f) => f.integral(&mut ctx, u),
                None => continue,
            },
        };
        let d1 = ctx.a.diff(potential, u_var);
        let d2 = ctx.a.diff(d1, u_var);
        let taylor_slope = ctx.a.subs(d2, &u_zero);
        let arg = extension(&mut ctx, &kin, el, axis.index());
        let q = ctx.v.q.clone();
        let g = q
            .iter()
            .map(|&qj| {
                let d = ctx.a.diff(arg, qj);
                ctx.a.subs(d, &rest)
            })
            .collect();
        springs.push(NonlinearSpring {
            element: ir::ElementId(i as u32),
            name: el.name.clone(),
            characteristic: ch.clone(),
            g,
            taylor_slope,
        });
    }
    let params = ctx.v.params.clone();
    Nonlinearities { arena: ctx.a, params, springs }
}

impl Nonlinearities {
    pub fn len(&self) -> usize {
        self.springs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.springs.is_empty()
    }

    /// The nonlinearities at parameter values `params` (SI, declaration order), for
    /// [`rail_runtime::chebyshev`].
    pub fn at(&self, params: &[f64]) -> Vec<ScalarNonlinearity> {
        let mut vars = vec![0.0; self.arena.n_vars()];
        for (&v, &x) in self.params.iter().zip(params) {
            vars[v.index()] = x;
        }
        self.springs
            .iter()
            .map(|s| {
                let force: Arc<dyn Fn(f64) -> f64 + Send + Sync> = match &s.characteristic {
                    ir::Characteristic::DeadBand { clearance, stiffness, smoothing: None } => {
                        let (c, k) = (clearance.eval_params(params), stiffness.eval_params(params));
                        // F = Π'(u) = k relu(|u| − c) sign u.
                        Arc::new(move |u: f64| k * (u.abs() - c).max(0.0) * rail_runtime::elementary::sign(u))
                    }
                    ir::Characteristic::DeadBand { clearance, stiffness, smoothing: Some(e) } => {
                        let (c, k, e) =
                            (clearance.eval_params(params), stiffness.eval_params(params), e.eval_params(params));
                        // F = Π'(u) of `energies::deadband_potential` with |x| → sqrt(x² + ε²):
                        // Π = ½ k r², r = (x + |x|_ε)/2, x = |u|_ε − c, so
                        // F = k r · ½ (1 + x/|x|_ε) · u/|u|_ε.
                        Arc::new(move |u: f64| {
                            let au = u.hypot(e);
                            let x = au - c;
                            let ax = x.hypot(e);
                            let relu = 0.5 * (x + ax);
                            k * relu * 0.5 * (1.0 + x / ax) * (u / au)
                        })
                    }
                    ir::Characteristic::Table(points) => {
                        let f = PiecewiseLinear::through(points).expect("kept only when it has a piecewise form");
                        // F = α + β u + Σ c_k |u − u_k|, the form the energies integrate.
                        Arc::new(move |u: f64| {
                            f.alpha + f.beta * u + f.kinks.iter().map(|&(uk, ck)| ck * (u - uk).abs()).sum::<f64>()
                        })
                    }
                    ir::Characteristic::Linear(_) => unreachable!("Nonlinearities::at: linear springs are not kept"),
                };
                ScalarNonlinearity {
                    name: s.name.clone(),
                    g: self.arena.eval_many(&s.g, &vars),
                    taylor_slope: self.arena.eval(s.taylor_slope, &vars),
                    force,
                }
            })
            .collect()
    }
}
