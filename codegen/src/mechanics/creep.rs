//! Creep laws: tangential contact forces from creepages.
//!
//! A law maps the creepages `(ξx, ξy, φ)` of one contact (expressions) to the forces
//! `(X, Y, Mz)` on the wheel (expressions), X along the wheel's longitudinal axis, Y along its
//! lateral axis (the contact frame yaws with the wheelset), Mz about the contact normal. After
//! [`law`] holds: every law is an exact expression of the creepages (up to the stated
//! sub-rounding regularisations), finite at zero creepage, differentiable there, and its
//! first-order expansion at ξ = 0 is the linear law `X = −f ξx, Y = −f ξy` with the law's `f`
//! (Polach: with `f (k_A + k_S)/2`). So the linear matrices of a model do not depend on which
//! saturating law it uses.
//!
//! Notation: `w = ξx² + ξy²` (the squared creepage resultant σ²), `N` the current normal load
//! of the wheel, `N0` the nominal one (`load`), `μ` the friction coefficient.
//!
//! - `linear(f11, f22, f23, f33)` (Kalker's linear theory; seed stability-of-locomotives-and-cars
//!   writes Carter's `X = −F εx, Y = −F εy`): `X = −f11 ξx`, `Y = −f22 ξy − f23 φ`,
//!   `Mz = f23 ξy − f33 φ`, spin terms only with `spin_creep on`. Under a load N ≠ N0 the
//!   coefficients scale as Kalker's `f11 = G ab C11`, `f22 = G ab C22`, `f23 = G (ab)^{3/2} C23`,
//!   `f33 = G (ab)² C33` with Hertz's `ab ∝ N^{2/3}`: by `r^{2/3}, r^{2/3}, r, r^{4/3}`, `r = N/N0`.
//! - `kalker(E, nu, wheel_radius, rail_radius)`: the linear law with the coefficients from the
//!   Hertz ellipse and Kalker's table ([`super::kalker`]).
//! - `dry_friction(f, f1)` (seed stability-of-locomotives-and-cars, "if dry friction is taken
//!   into account at the slipping section of the contact area"): `X = −f ξx − f1 ξx²`,
//!   `Y = −f ξy`, in the contact frame. The seed writes the components parallel and normal to
//!   the track, `X = −f εx − f1 εx²`, `Y = −f εy − f1 ψ εx²`; its `−f1 ψ εx²` is the
//!   track-lateral component `X sin ψ` of the longitudinal `−f1 εx²` of a wheel yawed by ψ. Our
//!   contact frame yaws with the wheelset, so that term arises from `F = X e_x + Y e_y` by itself
//!   (writing it into Y as well would count it twice); the law needs no yaw angle.
//! - `saturating(f, mu)` (seed wheelset-lyapunov-stability, eq. 4: the creep force `k1 ξ`
//!   divided by a function of `(k1 σ/(k_f P))²`; the extracted text does not show whether the
//!   root is taken — we take it, the form that saturates at μN, without it the force would peak
//!   at μN/2 and fall to zero): `(X, Y) = −f (ξx, ξy) / sqrt(1 + (f/(μN))² w)`. The resultant
//!   `f σ / sqrt(1 + (fσ/μN)²)` tends to μN.
//! - `vermeulen_johnson(f, mu)` (Vermeulen & Johnson 1964, "Contact of nonspherical elastic
//!   bodies transmitting tangential forces", J. Appl. Mech. 31): the resultant
//!   `F = μN [1 − (1 − u/3)³]` for `u = fσ/(μN) < 3`, `F = μN` beyond, along the creepage:
//!   `(X, Y) = −f (ξx, ξy) g(u)`, `g(u) = 1 − u/3 + u²/27` (u < 3), `1/u` (u ≥ 3), built as
//!   `g = p(min(u, 3)) · 3/(3 + relu(u − 3))` (C¹ at u = 3, no division by zero).
//! - `shen_hedrick_elkins(f, mu)` (Shen, Hedrick & Elkins 1983, "A comparison of alternative
//!   creep force models for rail vehicle dynamic analysis", Proc. 8th IAVSD Symposium): Kalker's
//!   linear forces `(X', Y', Mz')` scaled by `ε = g(β)`, `β = sqrt(X'² + Y'²)/(μN)` (the same
//!   cubic: `F_R = μN (β − β²/3 + β³/27)` for β ≤ 3, μN beyond, `ε = F_R/(μN β)`). With the single
//!   coefficient f and no spin it coincides with `vermeulen_johnson`; they differ once the
//!   linear forces have unequal coefficients or spin.
//! - `polach(f, mu[, k_a, k_s])` (Polach 1999, "A fast wheel-rail forces calculation computer
//!   code", Veh. Syst. Dyn. Suppl. 33; reduction factors from Polach 2005, "Creep forces in
//!   simulations of traction vehicles running on adhesion limit", Wear 258): the resultant
//!   `F = (2μN/π) [k_A ε/(1 + (k_A ε)²) + atan(k_S ε)]` with the gradient of tangential stress
//!   `ε = (1/4) G π a b c_jj σ/(N μ) = π f σ/(4 μN)` (f = G a b c_jj), along the creepage; k_A,
//!   k_S default 1 (Polach 1999). The simple version: no spin, constant μ (no dependence on the
//!   slip velocity). Small creepage: `F ≈ f (k_A + k_S)/2 σ`.
//!
//! Differentiability at zero creepage: the linear matrices come from a first-order expansion at
//! ξ = 0, so every law is written through `w` (never `sqrt(w)` divided by itself). Two terms are
//! not smooth functions of w and are regularised below rounding or far below any physical
//! creepage:
//! - `atan(z)/z` (Polach, z = k_S ε) is even and smooth but has no elementary form in z²; we
//!   evaluate it at `ẑ = sqrt(z² + z0²)`, z0 = 1e-8, which changes it by at most z0²/3 ≈ 3e-17
//!   (below f64 rounding of a value near 1) and makes it exactly 1 at zero creepage.
//! - the cubic `g(u)` has a term odd in σ (the law is C¹, not C², at zero); we use
//!   `ũ = sqrt(u² + u0²) − u0 = u²/(sqrt(u² + u0²) + u0)`, u0 = 1e-9, which vanishes with its
//!   first derivative at zero and differs from u by less than u0: the force differs from the
//!   exact law by less than u0/3 ≈ 3e-10 of μN.
//!
//! Load: every law uses μN with the current load N and, when the wheelset has a `load`, its
//! creep coefficient f (not f1) at the current load, `f (N/N0)^{2/3}` (Kalker + Hertz, above).
//! The nonlinear laws carry no spin coefficient; `spin_creep on` with them is an error.

use rail_dsl::diag::Diagnostic;
use rail_dsl::ir;

use super::kinematics::Ctx;
use crate::sym::{Arena, ExprId};

/// Creepages of one contact: longitudinal ξx, lateral ξy (dimensionless), spin φ (1/m).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Creepages {
    pub longitudinal: ExprId,
    pub lateral: ExprId,
    pub spin: ExprId,
}

/// Tangential forces on the wheel at one contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CreepForces {
    pub longitudinal: ExprId,
    pub lateral: ExprId,
    /// Spin moment about the contact normal.
    pub spin_moment: ExprId,
}

/// The normal load of one wheel (N): the nominal value the law's coefficients refer to and the
/// current one (which may vary with time). With `current == nominal` every load factor of a law
/// vanishes symbolically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Load {
    pub nominal: ExprId,
    pub current: ExprId,
}

/// A creep law.
pub trait CreepLaw: std::fmt::Debug {
    /// The forces at the creepages `c` under the normal load `load` (None when the wheelset
    /// declares no `load`; laws that need one are rejected before).
    fn forces(&self, a: &mut Arena, c: &Creepages, load: Option<Load>) -> CreepForces;
}

/// Kalker's linear law with the coefficients as expressions.
#[derive(Clone, Copy, Debug)]
pub struct LinearCreep {
    pub f11: ExprId,
    pub f22: ExprId,
    pub f23: ExprId,
    pub f33: ExprId,
    /// Whether the spin creepage enters (`spin_creep on`).
    pub spin: bool,
}

impl CreepLaw for LinearCreep {
    fn forces(&self, a: &mut Arena, c: &Creepages, load: Option<Load>) -> CreepForces {
        // Kalker: f11 = G ab C11, f22 = G ab C22, f23 = G (ab)^{3/2} C23, f33 = G (ab)^2 C33
        // and, by Hertz, a and b each grow as N^{1/3} at fixed ratio b/a, so ab ∝ N^{2/3}: at the
        // current load the coefficients are the nominal ones times r^{2/3}, r^{2/3}, r, r^{4/3},
        // r = N/N0. With N = N0 the ratio is 1 symbolically and every factor vanishes.
        let [f11, f22, f23, f33] = match load {
            Some(l) => {
                let ratio = a.div(l.current, l.nominal);
                let mut scaled = |f: ExprId, e: f64| {
                    let e = a.num(e);
                    let p = a.pow(ratio, e);
                    a.mul2(p, f)
                };
                [
                    scaled(self.f11, 2.0 / 3.0),
                    scaled(self.f22, 2.0 / 3.0),
                    scaled(self.f23, 1.0),
                    scaled(self.f33, 4.0 / 3.0),
                ]
            }
            None => [self.f11, self.f22, self.f23, self.f33],
        };
        let x = a.mul2(f11, c.longitudinal);
        let longitudinal = a.neg(x);
        let y = a.mul2(f22, c.lateral);
        let mut lateral = a.neg(y);
        let mut spin_moment = a.zero();
        if self.spin {
            // Y −= f23 φ; Mz = f23 ξy − f33 φ
            let yp = a.mul2(f23, c.spin);
            lateral = a.sub(lateral, yp);
            let m1 = a.mul2(f23, c.lateral);
            let m2 = a.mul2(f33, c.spin);
            spin_moment = a.sub(m1, m2);
        }
        CreepForces { longitudinal, lateral, spin_moment }
    }
}

/// The factor `(N/N0)^e` of a coefficient at the current load (1 without a load; 1
/// symbolically when `current == nominal`).
fn load_factor(a: &mut Arena, load: Option<Load>, e: f64) -> ExprId {
    match load {
        Some(l) => {
            let ratio = a.div(l.current, l.nominal);
            let e = a.num(e);
            a.pow(ratio, e)
        }
        None => a.one(),
    }
}

/// `ξx² + ξy²`.
fn resultant2(a: &mut Arena, c: &Creepages) -> ExprId {
    let x2 = a.powi(c.longitudinal, 2);
    let y2 = a.powi(c.lateral, 2);
    a.add2(x2, y2)
}

/// `(−k ξx, −k ξy, 0)`: a force along the creepage with the coefficient `k`.
fn along_creepage(a: &mut Arena, c: &Creepages, k: ExprId) -> CreepForces {
    let x = a.mul2(k, c.longitudinal);
    let y = a.mul2(k, c.lateral);
    CreepForces { longitudinal: a.neg(x), lateral: a.neg(y), spin_moment: a.zero() }
}

/// Regularisation scale of the normalised resultant in the cubic laws (module doc).
pub const CUBIC_U0: f64 = 1e-9;
/// Regularisation scale of `atan(z)/z` in Polach's law (module doc).
pub const POLACH_Z0: f64 = 1e-8;

/// The cubic saturation ratio `g(u) = F/(μN u)`, `F/(μN) = 1 − (1 − u/3)³` for u < 3, 1 beyond,
/// from `u² ` (normalised resultant squared): `g = p(min(ũ, 3)) · 3/(3 + relu(ũ − 3))`,
/// `p(m) = 1 − m/3 + m²/27`, ũ the regularised u (module doc). g(0) = 1 with zero first-order
/// jet, g = 1/u for u ≥ 3.
fn cubic_ratio(a: &mut Arena, u2: ExprId) -> ExprId {
    let u0 = a.num(CUBIC_U0);
    let u0sq = a.num(CUBIC_U0 * CUBIC_U0);
    let root = {
        let s = a.add2(u2, u0sq);
        a.sqrt(s)
    };
    let den = a.add2(root, u0);
    let u = a.div(u2, den);
    let three = a.num(3.0);
    let m = a.min(u, three);
    let over = {
        let d = a.sub(u, three);
        a.relu(d)
    };
    // p(m) = 1 − m/3 + m²/27
    let one = a.one();
    let t1 = a.scale(-1.0 / 3.0, m);
    let m2 = a.powi(m, 2);
    let t2 = a.scale(1.0 / 27.0, m2);
    let p = a.add(&[one, t1, t2]);
    // 3/(3 + relu(u − 3))
    let tail = {
        let d = a.add2(three, over);
        let inv = a.powi(d, -1);
        a.mul2(three, inv)
    };
    a.mul2(p, tail)
}

/// Seed stability-of-locomotives-and-cars' dry-friction law (module doc).
#[derive(Clone, Copy, Debug)]
pub struct DryFriction {
    pub f: ExprId,
    pub f1: ExprId,
}

impl CreepLaw for DryFriction {
    fn forces(&self, a: &mut Arena, c: &Creepages, load: Option<Load>) -> CreepForces {
        let k = load_factor(a, load, 2.0 / 3.0);
        let f = a.mul2(k, self.f);
        let mut out = along_creepage(a, c, f);
        // X = −f ξx − f1 ξx²
        let x2 = a.powi(c.longitudinal, 2);
        let q = a.mul2(self.f1, x2);
        out.longitudinal = a.sub(out.longitudinal, q);
        out
    }
}

/// Which saturating law of the creepage resultant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Saturation {
    /// Seed wheelset-lyapunov-stability: `1/sqrt(1 + u²)`.
    Root,
    /// Vermeulen–Johnson's cubic.
    Cubic,
    /// Polach with the reduction factors k_A, k_S.
    Polach { k_a: ExprId, k_s: ExprId },
}

/// A law `(X, Y) = −f (ξx, ξy) g(fσ/(μN))` saturating at μN.
#[derive(Clone, Copy, Debug)]
pub struct Saturating {
    pub f: ExprId,
    pub mu: ExprId,
    pub kind: Saturation,
}

impl CreepLaw for Saturating {
    fn forces(&self, a: &mut Arena, c: &Creepages, load: Option<Load>) -> CreepForces {
        let k = load_factor(a, load, 2.0 / 3.0);
        let f = a.mul2(k, self.f);
        // Without a load the law is rejected in `law`; N = 1 keeps this total.
        let n = load.map(|l| l.current).unwrap_or_else(|| a.one());
        let mu_n = a.mul2(self.mu, n);
        let w = resultant2(a, c);
        // u² = (f/(μN))² w
        let r = a.div(f, mu_n);
        let r2 = a.powi(r, 2);
        let u2 = a.mul2(r2, w);
        let g = match self.kind {
            Saturation::Root => {
                let one = a.one();
                let s = a.add2(one, u2);
                let h = a.num(-0.5);
                a.pow(s, h)
            }
            Saturation::Cubic => cubic_ratio(a, u2),
            Saturation::Polach { k_a, k_s } => {
                // F/(fσ) = ½ [k_A/(1 + k_A² ε²) + k_S atan(ẑ)/ẑ], ε = π f σ/(4μN) = (π/4) u,
                // ẑ = sqrt(k_S² ε² + z0²).
                let eps2 = a.scale(std::f64::consts::PI * std::f64::consts::PI / 16.0, u2);
                let one = a.one();
                let ka2 = a.powi(k_a, 2);
                let ka2e2 = a.mul2(ka2, eps2);
                let den = a.add2(one, ka2e2);
                let inv = a.powi(den, -1);
                let adhesion = a.mul2(k_a, inv);
                let ks2 = a.powi(k_s, 2);
                let z2 = a.mul2(ks2, eps2);
                let z0sq = a.num(POLACH_Z0 * POLACH_Z0);
                let zs = a.add2(z2, z0sq);
                let z = a.sqrt(zs);
                let at = a.atan(z);
                let zi = a.powi(z, -1);
                let ratio = a.mul(&[k_s, at, zi]);
                let sum = a.add2(adhesion, ratio);
                a.scale(0.5, sum)
            }
        };
        let fg = a.mul2(f, g);
        along_creepage(a, c, fg)
    }
}

/// Shen–Hedrick–Elkins: a linear law's forces scaled by the cubic saturation of their
/// resultant (module doc).
#[derive(Clone, Copy, Debug)]
pub struct ShenHedrickElkins {
    pub linear: LinearCreep,
    pub mu: ExprId,
}

impl CreepLaw for ShenHedrickElkins {
    fn forces(&self, a: &mut Arena, c: &Creepages, load: Option<Load>) -> CreepForces {
        let lin = self.linear.forces(a, c, load);
        let n = load.map(|l| l.current).unwrap_or_else(|| a.one());
        let mu_n = a.mul2(self.mu, n);
        // β² = (X'² + Y'²)/(μN)²
        let x2 = a.powi(lin.longitudinal, 2);
        let y2 = a.powi(lin.lateral, 2);
        let f2 = a.add2(x2, y2);
        let mn2 = a.powi(mu_n, -2);
        let b2 = a.mul2(f2, mn2);
        let eps = cubic_ratio(a, b2);
        CreepForces {
            longitudinal: a.mul2(eps, lin.longitudinal),
            lateral: a.mul2(eps, lin.lateral),
            spin_moment: a.mul2(eps, lin.spin_moment),
        }
    }
}

/// The creep law of a wheelset, or a diagnostic at its span.
pub fn law(ctx: &mut Ctx, ws: &ir::Wheelset, span: rail_dsl::diag::Span) -> Result<Box<dyn CreepLaw>, Diagnostic> {
    match &ws.creep {
        ir::CreepLaw::Linear { f11, f22, f23, f33 } => Ok(Box::new(LinearCreep {
            f11: ctx.lower(f11),
            f22: ctx.lower(f22),
            f23: ctx.lower(f23),
            f33: ctx.lower(f33),
            spin: ws.spin_creep,
        })),
        ir::CreepLaw::Kalker { young, poisson, wheel_radius_transverse, rail_radius } => {
            let Some(load) = &ws.normal_load else {
                return Err(needs_load(span, "kalker"));
            };
            let c = super::kalker::coefficients(ctx, ws, load, young, poisson, wheel_radius_transverse, rail_radius)
                .map_err(|msg| {
                    Diagnostic::error(span, format!("creep law `kalker(...)`: {msg}")).with_help(
                        "give the coefficients directly: `creep linear(f11, f22, f23, f33)` (Kalker's C_ij times G a b)",
                    )
                })?;
            Ok(Box::new(LinearCreep { f11: c.f11, f22: c.f22, f23: c.f23, f33: c.f33, spin: ws.spin_creep }))
        }
        ir::CreepLaw::Nonlinear { law, args } => {
            let mut arg = |name: &str| args.iter().find(|(n, _)| n == name).map(|(_, e)| ctx.lower(e));
            let missing =
                |name: &str| Diagnostic::error(span, format!("creep law `{law}` needs the argument `{name}`"));
            let f = arg("f").ok_or_else(|| missing("f"))?;
            if ws.spin_creep {
                return Err(Diagnostic::error(
                    span,
                    format!("creep law `{law}` has no spin coefficient, so `spin_creep on` would be ignored"),
                )
                .with_help("leave `spin_creep` off, or use `kalker(...)` or `linear(f11, f22, f23, f33)` for spin"));
            }
            if law != "dry_friction" && ws.normal_load.is_none() {
                return Err(needs_load(span, law));
            }
            let out: Box<dyn CreepLaw> = match law.as_str() {
                "dry_friction" => Box::new(DryFriction { f, f1: arg("f1").ok_or_else(|| missing("f1"))? }),
                "saturating" | "vermeulen_johnson" | "polach" | "shen_hedrick_elkins" => {
                    let mu = arg("mu").ok_or_else(|| missing("mu"))?;
                    match law.as_str() {
                        "saturating" => Box::new(Saturating { f, mu, kind: Saturation::Root }),
                        "vermeulen_johnson" => Box::new(Saturating { f, mu, kind: Saturation::Cubic }),
                        "polach" => {
                            let (k_a, k_s) = (arg("k_a"), arg("k_s"));
                            let k_a = k_a.unwrap_or_else(|| ctx.a.one());
                            let k_s = k_s.unwrap_or_else(|| ctx.a.one());
                            Box::new(Saturating { f, mu, kind: Saturation::Polach { k_a, k_s } })
                        }
                        _ => {
                            let z = ctx.a.zero();
                            Box::new(ShenHedrickElkins {
                                linear: LinearCreep { f11: f, f22: f, f23: z, f33: z, spin: false },
                                mu,
                            })
                        }
                    }
                }
                _ => {
                    return Err(Diagnostic::error(span, format!("unknown creep law `{law}`"))
                        .with_help("the creep laws are linear, kalker, dry_friction, saturating, polach, shen_hedrick_elkins, vermeulen_johnson"));
                }
            };
            Ok(out)
        }
    }
}

fn needs_load(span: rail_dsl::diag::Span, law: &str) -> Diagnostic {
    Diagnostic::error(span, format!("creep law `{law}` needs the normal load"))
        .with_help("add `load 60 kN` (per wheel) to the wheelset")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With the current load equal to the nominal one the load factor (N/N0)^{2/3} is 1 by
    /// canonicalisation, so the forces are the very nodes of the law without a load.
    #[test]
    fn linear_law_at_nominal_load_has_no_load_factor() {
        let mut a = Arena::new();
        let [f11, f22, f23, f33, n, xx, xy, sp] =
            ["f11", "f22", "f23", "f33", "N", "xi_x", "xi_y", "phi"].map(|s| a.var(s));
        let law = LinearCreep { f11, f22, f23, f33, spin: true };
        let c = Creepages { longitudinal: xx, lateral: xy, spin: sp };
        let without = law.forces(&mut a, &c, None);
        let with = law.forces(&mut a, &c, Some(Load { nominal: n, current: n }));
        assert_eq!(without, with);
    }
}
