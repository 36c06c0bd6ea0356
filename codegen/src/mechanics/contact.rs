//! Wheel-rail contact: creepages, creep forces and their generalised forces.
//!
//! After this stage holds, for every wheelset and each of its two wheels (left first):
//! - the contact frame is the wheelset's body frame without the rotations through cyclic
//!   coordinates (it yaws and rolls with the wheelset but does not spin): `R_ns`, with
//!   longitudinal and lateral axes `e_x = R_ns e_x`, `e_y = R_ns e_y`;
//! - the contact point is `ρ = R_ns (0, ±d, −r)` from the wheelset centre, with the rolling
//!   radius `r_L = r0 + Δr(y_w − y_t)`, `r_R = r0 + Δr(−(y_w − y_t))` (cone: `Δr(y) = γ y`;
//!   table: the piecewise-linear Δr of the left wheel, mirrored for the right one), y_w the
//!   lateral position of the wheelset centre, y_t the track's lateral irregularity (the sum of
//!   the `lateral` inputs at the distance travelled `V t + x_w`, x_w the wheelset's
//!   longitudinal offset from the forward coordinate);
//! - the velocity of the wheel's material point there is `v_P = v_c + ω × ρ` (full ω, spin
//!   included), with the cyclic velocities at their steady rates (`ṡ = V`, `β̇ = V/r0`: the
//!   drive and the traction hold them; the contact forces' generalised forces on the cyclic
//!   coordinates are taken as balanced by the drive) and the cyclic positions at 0;
//! - the rail is at rest, so the creepages are `ξx = v_P·e_x/V`, `ξy = v_P·e_y/V`, and the spin
//!   creepage `φ = ω·n/V` with the contact normal tilted by the profile slope,
//!   `n ∝ R_ns (0, ∓Δr', 1)` (for a cone, `φ = ψ̇/V ∓ γ/r0` to first order);
//! - the wheel load is `N = N0 (1 + ν)`, N0 the wheelset's `load` and ν the sum of the `load`
//!   inputs at `V t + x_w` (a placeholder variable, like y_t, so the linear matrices have
//!   ν = 0); the creep law gets [`creep::Load`] `{ nominal: N0, current: N }`;
//! - the creep law gives `X, Y, Mz`; the force on the wheel is `F = X e_x + Y e_y` and the
//!   generalised forces follow by virtual power, `Q_i = F·∂v_P/∂q̇_i + Mz ∂(ω·n)/∂q̇_i`;
//! - with `gravitational_stiffness on`, the rail's normal force `F_n` (vertical component N)
//!   at the contact point ρ_n of the yawed wheel ([`super::normal`]) adds
//!   `Q_i = F_n·∂v_Pn/∂q̇_i`, `v_Pn = v_c + ω × ρ_n`.
//!
//! Included effects: rolling-radius difference (cone or table), yaw of the contact frame,
//! lateral and longitudinal creep, spin creep (switch `spin_creep`, off by default as in the
//! seeds' models), track lateral irregularity, time-varying wheel load (in the creep law and
//! the normal forces), the gravitational stiffness (switch `gravitational_stiffness`, off by
//! default as in the seeds' models: the normal forces at the contact moved round the wheel by
//! yaw, along the normal tilted by the contact angle `tan δ = Δr'`; linearised
//! `C_ψψ += −2 N s (d − s r0)`, `C_yy += 2 N Δr''(0)`, see [`super::normal`]). Not included:
//! contact-angle and rolling-radius changes from roll (the roll that keeps both wheels on the
//! rails, which would add W λ/d to the lateral gravitational stiffness of a cone), the
//! contact-point shift in the creepages (second order: the creep forces vanish in the
//! undisturbed motion), flange contact (model it as a dead-band spring).
//!
//! For a conical wheelset with yaw ψ and lateral displacement y this gives, to first order,
//! `ξx = ∓(γ y/r0 + d ψ̇/V)` and `ξy = ẏ/V − ψ` (seed wheelset-lyapunov-stability, eq. 3).

use std::collections::HashMap;

use rail_dsl::diag::{Diagnostic, Span};
use rail_dsl::ir;

use super::creep::{self, CreepForces, Creepages};
use super::energies::PiecewiseLinear;
use super::kinematics::{self as kin, BodyKin, Ctx, M3, V3};
use super::normal::{self, NormalContact};
use crate::sym::{ExprId, VarId};

/// One wheel's contact.
#[derive(Clone, Debug)]
pub struct WheelContact {
    pub rolling_radius: ExprId,
    /// Velocity of the wheel's material point at the contact (inertial components).
    pub velocity: V3,
    pub creepages: Creepages,
    pub forces: CreepForces,
    /// Contact point and normal force (with `gravitational_stiffness on`).
    pub normal: Option<NormalContact>,
}

/// The contacts of one wheelset.
#[derive(Clone, Debug)]
pub struct ContactDetails {
    pub wheelset: ir::WheelsetId,
    /// The placeholder variable for the track's lateral position y_t under this wheelset
    /// (appears in the creepages and forces; 0 for the linear matrices).
    pub track_offset: VarId,
    /// y_t as a function of time (the inputs), substituted in the equations of motion.
    pub track_signal: ExprId,
    /// The placeholder for the relative load variation ν under this wheelset (the wheel load
    /// is `N0 (1 + ν)`; 0 for the linear matrices).
    pub load_variation: VarId,
    /// ν as a function of time (the `load` inputs), substituted in the equations of motion.
    pub load_signal: ExprId,
    /// Left wheel, then right wheel.
    pub wheels: [WheelContact; 2],
}

impl ContactDetails {
    /// The input placeholders and their signals: `(y_t, y_t(t))` and `(ν, ν(t))`.
    pub fn inputs(&self) -> [(VarId, ExprId); 2] {
        [(self.track_offset, self.track_signal), (self.load_variation, self.load_signal)]
    }
}

/// The contact generalised forces, by coordinate, with the y_t placeholders still in them.
#[derive(Clone, Debug)]
pub struct ContactForces {
    pub generalized: Vec<ExprId>,
    pub details: Vec<ContactDetails>,
}

fn span_of(v: &[Span], i: usize) -> Span {
    v.get(i).copied().unwrap_or_default()
}

/// The sum of the inputs of `kind` as a function of time, for a wheelset at longitudinal offset
/// `x_w`: each signal at the distance travelled `x = V t + x_w` (the lateral track position
/// y_t for [`ir::InputKind::Lateral`], the relative load variation for [`ir::InputKind::Load`]).
fn input_signal(
    ctx: &mut Ctx,
    kind: ir::InputKind,
    speed: ExprId,
    x_w: ExprId,
    errors: &mut Vec<Diagnostic>,
) -> ExprId {
    let model = ctx.model;
    let t = ctx.var(ctx.v.time);
    let vt = ctx.a.mul2(speed, t);
    let x = ctx.a.add2(vt, x_w);
    let mut terms = Vec::new();
    for (i, input) in model.inputs.iter().enumerate().filter(|(_, i)| i.kind == kind) {
        match &input.signal {
            ir::Signal::Sine { amplitude, wavelength } => {
                // a sin(2π x / L)
                let a = ctx.lower(amplitude);
                let l = ctx.lower(wavelength);
                let two_pi = ctx.a.num(2.0 * std::f64::consts::PI);
                let arg = ctx.a.div(x, l);
                let arg = ctx.a.mul2(two_pi, arg);
                let s = ctx.a.sin(arg);
                terms.push(ctx.a.mul2(a, s));
            }
            ir::Signal::Samples { path, samples } => match PiecewiseLinear::through(samples) {
                Some(f) => terms.push(f.value(ctx, x)),
                None => errors.push(Diagnostic::error(
                    span_of(&model.spans.inputs, i),
                    format!("input `{}`: the samples of `{path}` need at least two rows with increasing x", input.name),
                )),
            },
        }
    }
    ctx.a.add(&terms)
}

/// A fresh variable named `base`, with `_` appended until the name is free.
fn placeholder(ctx: &mut Ctx, base: String) -> VarId {
    let mut name = base;
    while ctx.a.find_var(&name).is_some() {
        name.push('_');
    }
    ctx.a.var_id(&name)
}

/// Creepages, creep forces and generalised forces of every wheelset.
pub fn contacts(ctx: &mut Ctx, kin: &[BodyKin]) -> Result<ContactForces, Vec<Diagnostic>> {
    let model = ctx.model;
    let n = model.coords.len();
    let mut generalized: Vec<Vec<ExprId>> = vec![Vec::new(); n];
    let mut details = Vec::new();
    let mut errors = Vec::new();
    if model.wheelsets.is_empty() {
        let z = ctx.a.zero();
        return Ok(ContactForces { generalized: vec![z; n], details });
    }
    let Some(forward) = model.forward() else {
        return Err(model
            .wheelsets
            .iter()
            .enumerate()
            .map(|(i, _)| {
                Diagnostic::error(span_of(&model.spans.wheelsets, i), "a wheelset needs a forward motion")
                    .with_help("declare the forward coordinate: `cyclic s : m rate V forward`")
            })
            .collect());
    };
    // The steady motion of the cyclic coordinates: positions 0, velocities at their rates.
    let mut steady: HashMap<VarId, ExprId> = HashMap::new();
    let z = ctx.a.zero();
    for c in 0..model.cyclics.len() {
        let rate = ctx.lower(&model.cyclics[c].rate);
        steady.insert(ctx.v.qcd[c], rate);
        steady.insert(ctx.v.qc[c], z);
    }
    let speed = steady[&ctx.v.qcd[forward.index()]];
    let inv_speed = ctx.a.powi(speed, -1);

    for (w, ws) in model.wheelsets.iter().enumerate() {
        let span = span_of(&model.spans.wheelsets, w);
        let law = match creep::law(ctx, ws, span) {
            Ok(l) => l,
            Err(d) => {
                errors.push(d);
                continue;
            }
        };
        if ws.gravitational_stiffness && ws.normal_load.is_none() {
            // Validation rejects this; a hand-built IR gets the same message here.
            errors.push(
                Diagnostic::error(span, "`gravitational_stiffness on` needs the normal load of a wheel")
                    .with_help("add `load 60 kN` (the vertical load per wheel) to this wheelset"),
            );
            continue;
        }
        let b = &kin[ws.body.index()];
        let body = &model.bodies[ws.body.index()];
        // R_ns: the body's rotations without those through cyclic coordinates.
        let mut r_ns: M3 = ctx.identity();
        for (k, rot) in body.rotations.iter().enumerate() {
            if !b.cyclic_rotation[k] {
                let r = ctx.elementary(rot.axis, b.angles[k]);
                r_ns = ctx.matmul(&r_ns, &r);
            }
        }
        let r_ns = r_ns.map(|row| row.map(|e| ctx.a.subs(e, &steady)));
        let w_full = kin::omega_inertial(ctx, b);
        let omega = w_full.map(|e| ctx.a.subs(e, &steady));
        let vc = ctx.tdiff3(b.position);
        let vc = vc.map(|e| ctx.a.subs(e, &steady));
        let e_long = Ctx::column(&r_ns, 0);
        let e_lat = Ctx::column(&r_ns, 1);

        let e_vert = Ctx::column(&r_ns, 2);

        let yt = placeholder(ctx, format!("y_track_{}", body.name));
        let yt_e = ctx.var(yt);
        // ν: the relative load variation under this wheelset, N = N0 (1 + ν).
        let nu = placeholder(ctx, format!("load_variation_{}", body.name));
        let nu_e = ctx.var(nu);
        let at_rest: Vec<VarId> = ctx.v.q.iter().chain(&ctx.v.qc).chain([&ctx.v.time]).copied().collect();
        let rest = ctx.zero_map(&at_rest);
        let x_w = {
            let x = ctx.a.subs(b.position[0], &rest);
            let s = ctx.var(ctx.v.qc[forward.index()]);
            let xs = ctx.a.subs(s, &rest);
            ctx.a.sub(x, xs)
        };
        let signal = input_signal(ctx, ir::InputKind::Lateral, speed, x_w, &mut errors);
        let load_signal = input_signal(ctx, ir::InputKind::Load, speed, x_w, &mut errors);
        let y_w = ctx.a.subs(b.position[1], &steady);
        let rel = ctx.a.sub(y_w, yt_e);
        let mrel = ctx.a.neg(rel);
        let r0 = ctx.lower(&ws.radius);
        let d = ctx.lower(&ws.half_gauge);
        // The wheel load: nominal N0 (the `load`), current N0 (1 + ν).
        let load = ws.normal_load.as_ref().map(|n| {
            let nominal = ctx.lower(n);
            let one = ctx.a.one();
            let factor = ctx.a.add2(one, nu_e);
            creep::Load { nominal, current: ctx.a.mul2(nominal, factor) }
        });
        // Δr for the left wheel at rel, the right wheel at −rel.
        let dr = match &ws.profile {
            ir::Profile::Cone(gamma) => {
                let g = ctx.lower(gamma);
                [ctx.a.mul2(g, rel), ctx.a.mul2(g, mrel)]
            }
            ir::Profile::Table { path, samples } => match PiecewiseLinear::through(samples) {
                Some(f) => [f.value(ctx, rel), f.value(ctx, mrel)],
                None => {
                    errors.push(Diagnostic::error(
                        span,
                        format!("profile table `{path}` needs at least two rows with increasing y"),
                    ));
                    continue;
                }
            },
        };
        let wheels = [0usize, 1].map(|side| {
            let sign = if side == 0 { 1.0 } else { -1.0 };
            let r = ctx.a.add2(r0, dr[side]);
            let mr = ctx.a.neg(r);
            let sd = ctx.a.scale(sign, d);
            let rho = ctx.matvec(&r_ns, [z, sd, mr]);
            let wr = ctx.cross(omega, rho);
            let vp = ctx.add3(vc, wr);
            let vx = ctx.dot(vp, e_long);
            let vy = ctx.dot(vp, e_lat);
            let xi_x = ctx.a.mul2(vx, inv_speed);
            let xi_y = ctx.a.mul2(vy, inv_speed);
            // Profile slope at the contact: d(Δr_L)/d(rel) on the left, d(Δr_R)/d(−rel) on the
            // right, both by differentiating in y_t (rel = y_w − y_t).
            let slope = {
                let ds = ctx.a.diff(dr[side], yt);
                if side == 0 { ctx.a.neg(ds) } else { ds }
            };
            // n ∝ (0, ∓slope, 1) in the contact frame.
            let ny = ctx.a.scale(-sign, slope);
            let one = ctx.a.one();
            let s2 = ctx.a.powi(slope, 2);
            let norm2 = ctx.a.add2(one, s2);
            let inv_norm = {
                let h = ctx.a.num(-0.5);
                ctx.a.pow(norm2, h)
            };
            let n_local = [z, ctx.a.mul2(ny, inv_norm), inv_norm];
            let normal = ctx.matvec(&r_ns, n_local);
            let wn = ctx.dot(omega, normal);
            let phi = ctx.a.mul2(wn, inv_speed);
            let creepages = Creepages { longitudinal: xi_x, lateral: xi_y, spin: phi };
            let forces = law.forces(&mut ctx.a, &creepages, load);
            // Virtual power: Q_i = F·∂v_P/∂q̇_i + Mz ∂(ω·n)/∂q̇_i
            let fx = ctx.scale3(forces.longitudinal, e_long);
            let fy = ctx.scale3(forces.lateral, e_lat);
            let force = ctx.add3(fx, fy);
            // The normal force at its own contact point (module normal): its virtual power
            // Q_i = F_n·∂v_Pn/∂q̇_i, v_Pn = v_c + ω × ρ_n the material point there.
            let normal_force = match (ws.gravitational_stiffness, load) {
                (true, Some(load)) => {
                    let geometry = normal::WheelGeometry { side: sign, half_gauge: d, rel, radius: r, slope };
                    let nc = normal::normal_contact(ctx, [e_long, e_lat, e_vert], &geometry, load.current);
                    let wr = ctx.cross(omega, nc.point);
                    Some((nc, ctx.add3(vc, wr)))
                }
                _ => None,
            };
            for (i, gen_i) in generalized.iter_mut().enumerate() {
                let qd = ctx.v.qd[i];
                let dv = vp.map(|e| ctx.a.diff(e, qd));
                let mut q = ctx.dot(force, dv);
                if !ctx.a.is_zero(forces.spin_moment) {
                    let dwn = ctx.a.diff(wn, qd);
                    let m = ctx.a.mul2(forces.spin_moment, dwn);
                    q = ctx.a.add2(q, m);
                }
                if let Some((nc, vpn)) = &normal_force {
                    let dv = vpn.map(|e| ctx.a.diff(e, qd));
                    let qn = ctx.dot(nc.force, dv);
                    q = ctx.a.add2(q, qn);
                }
                if !ctx.a.is_zero(q) {
                    gen_i.push(q);
                }
            }
            let normal = normal_force.map(|(nc, _)| nc);
            WheelContact { rolling_radius: r, velocity: vp, creepages, forces, normal }
        });
        details.push(ContactDetails {
            wheelset: ir::WheelsetId(w as u32),
            track_offset: yt,
            track_signal: signal,
            load_variation: nu,
            load_signal,
            wheels,
        });
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let generalized = generalized.into_iter().map(|ts| ctx.a.add(&ts)).collect();
    Ok(ContactForces { generalized, details })
}
