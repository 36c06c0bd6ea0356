//! Normal forces of the wheel-rail contacts (`gravitational_stiffness on`): where the rail
//! touches the yawed wheel, and the force it exerts there along the contact normal.
//!
//! After [`normal_contact`] holds, for one wheel (side σ = +1 left, −1 right), in the contact
//! frame `(e_u, e_a, e_n)` (the wheelset frame without spin: longitudinal, axial, normal to the
//! axle):
//! - the wheel near the contact is its *tangent cone*: radius `R(a) = r − σ s (a − w)` at the
//!   axial coordinate a, with r the rolling radius and `s = tan δ` the profile slope `dΔr/dy`
//!   (δ the contact angle; `s = γ` for `cone(γ)`) at the undisplaced contact, and
//!   `w = σ d − (y_w − y_t)` the rail's axial position (the rail is a knife edge along the
//!   track at lateral `σ d + y_t`);
//! - the rail line is `p(t) = p0 + t τ` with `p0 = (w e_y·e_u, w e_y·e_a)` and
//!   `τ = (e_x·e_u, e_x·e_a)` (for a pure yaw ψ: `p0 = w (sin ψ, cos ψ)`,
//!   `τ = (cos ψ, −sin ψ)`), and the contact is where the wheel rests on that line: the
//!   lowest point of the cone above the line, i.e. the maximum over t of `R(a(t))² − u(t)²`
//!   (a quadratic in t, so the stationary point is exact):
//!   `t* = (R0 g − p0_u τ_u) / (τ_u² − g²)`, `g = −σ s τ_a`, `R0 = r − σ s (p0_a − w)`, giving
//!   `u* = p0_u + t* τ_u`, `a* = p0_a + t* τ_a`, `R* = R0 + g t*`, `z* = −√(R*² − u*²)` — to
//!   first order in ψ the contact moves round the wheel by the angle `θ = σ s ψ` (forward on
//!   the left wheel, back on the right: `u* ≈ σ s r ψ`);
//! - the force of the rail on the wheel is along the tangent cone's inward normal there,
//!   scaled so that its component along e_n is the wheel load N (the vertical load, which the
//!   wheelset's weight and its suspension put on the wheel):
//!   `F = N (u*/z*, σ s R*/z*, 1)` in the contact frame; at the undisturbed place
//!   `F = N (0, −σ s, 1)`: the lateral components `∓N tan δ` cancel between the wheels.
//!
//! Left out: the roll of a wheelset that keeps both wheels on the rails (the contact frame
//! rolls only through a declared roll coordinate, and then tilts the normals but does not move
//! the contact); the change of N with the roll and the vertical dynamics (N is the declared
//! load, times the load inputs); the profile's curvature in the yaw shift (the tangent cone);
//! the lateral shift of the creep forces' point of application (they act at `(0, ±d, −r)`,
//! see [`super::contact`]).
//!
//! Linear result (derived in tests/tests/derivation_gravstiff.rs): with `s0 = Δr'(0)` and
//! `r = r0 + Δr(0)`, the generalised forces `Q = F·∂v_P/∂q̇` of a yaw-and-lateral wheelset
//! give `C_ψψ += −2 N s0 (d − s0 r)` (the yaw gravitational stiffness, −W d λ to leading order
//! in λ, W = 2N), `C_yy += 2 N Δr''(0)` (the lateral gravitational stiffness W ε/d with
//! `ε = d Δr''(0)`: zero for a cone, and zero in the linear matrices of a piecewise-linear
//! table, whose slope is piecewise constant) and nothing in `C_yψ`, `C_ψy` or in B.

use super::kinematics::{Ctx, V3};
use crate::sym::ExprId;

/// The contact point and normal force of one wheel.
#[derive(Clone, Copy, Debug)]
pub struct NormalContact {
    /// The contact point relative to the wheelset centre (inertial components).
    pub point: V3,
    /// The force of the rail on the wheel (inertial components).
    pub force: V3,
}

/// The geometry of one wheel for [`normal_contact`].
#[derive(Clone, Copy, Debug)]
pub struct WheelGeometry {
    /// +1 for the left wheel, −1 for the right one.
    pub side: f64,
    /// Half distance between the contact points, d.
    pub half_gauge: ExprId,
    /// `y_w − y_t`: the wheelset centre's lateral position relative to the track.
    pub rel: ExprId,
    /// Rolling radius r at the undisplaced contact.
    pub radius: ExprId,
    /// Profile slope s = tan δ there (positive: the radius grows towards the flange).
    pub slope: ExprId,
}

/// Contact point and normal force of one wheel in the contact frame `frame = [e_u, e_a, e_n]`
/// (inertial components) under the wheel load `load` (module doc).
pub fn normal_contact(ctx: &mut Ctx, frame: [V3; 3], g: &WheelGeometry, load: ExprId) -> NormalContact {
    let [e_u, e_a, e_n] = frame;
    let a = &mut ctx.a;
    let sd = a.scale(g.side, g.half_gauge);
    let w = a.sub(sd, g.rel);
    // p0 = w (e_y·e_u, e_y·e_a), τ = (e_x·e_u, e_x·e_a)
    let p0_u = a.mul2(w, e_u[1]);
    let p0_a = a.mul2(w, e_a[1]);
    let (tau_u, tau_a) = (e_u[0], e_a[0]);
    // σ s and the cone's radius along the line: R(t) = R0 + g t
    let ss = a.scale(g.side, g.slope);
    let gl = {
        let x = a.mul2(ss, tau_a);
        a.neg(x)
    };
    let r0 = {
        let da = a.sub(p0_a, w);
        let x = a.mul2(ss, da);
        a.sub(g.radius, x)
    };
    // t* = (R0 g − p0_u τ_u) / (τ_u² − g²)
    let t_star = {
        let n1 = a.mul2(r0, gl);
        let n2 = a.mul2(p0_u, tau_u);
        let num = a.sub(n1, n2);
        let d1 = a.powi(tau_u, 2);
        let d2 = a.powi(gl, 2);
        let den = a.sub(d1, d2);
        a.div(num, den)
    };
    let u = {
        let x = a.mul2(t_star, tau_u);
        a.add2(p0_u, x)
    };
    let ax = {
        let x = a.mul2(t_star, tau_a);
        a.add2(p0_a, x)
    };
    let rr = {
        let x = a.mul2(gl, t_star);
        a.add2(r0, x)
    };
    let z = {
        let r2 = a.powi(rr, 2);
        let u2 = a.powi(u, 2);
        let h = a.sub(r2, u2);
        let root = a.sqrt(h);
        a.neg(root)
    };
    // F = N (u*/z*, σ s R*/z*, 1)
    let inv_z = a.powi(z, -1);
    let nz = a.mul2(load, inv_z);
    let f_u = a.mul2(nz, u);
    let f_a = a.mul(&[nz, ss, rr]);
    let f_n = load;
    let point = local_to_inertial(ctx, frame, [u, ax, z]);
    let force = local_to_inertial(ctx, [e_u, e_a, e_n], [f_u, f_a, f_n]);
    NormalContact { point, force }
}

/// `c_u e_u + c_a e_a + c_n e_n`.
fn local_to_inertial(ctx: &mut Ctx, frame: [V3; 3], c: [ExprId; 3]) -> V3 {
    let x = ctx.scale3(c[0], frame[0]);
    let y = ctx.scale3(c[1], frame[1]);
    let z = ctx.scale3(c[2], frame[2]);
    let xy = ctx.add3(x, y);
    ctx.add3(xy, z)
}
