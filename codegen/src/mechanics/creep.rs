//! Creep laws: tangential contact forces from creepages.
//!
//! A law maps the creepages `(ξx, ξy, φ)` of one contact (expressions) to the forces
//! `(X, Y, Mz)` on the wheel (expressions), X along the wheel's longitudinal axis, Y along its
//! lateral axis, Mz about the contact normal. Nonlinear laws (saturation, Polach, ...) come
//! with the nonlinear-dynamics issue behind the same trait.
//!
//! Implemented: Carter/Kalker linear, `X = −f11 ξx`, `Y = −f22 ξy − f23 φ`,
//! `Mz = f23 ξy − f33 φ` (Kalker's linear theory; seed stability-of-locomotives-and-cars writes
//! Carter's `X = −F εx, Y = −F εy`). The spin terms enter only with `spin_creep on`.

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

/// The creep law of a wheelset, or a diagnostic at its span when not yet supported.
pub fn law(ctx: &mut Ctx, ws: &ir::Wheelset, span: rail_dsl::diag::Span) -> Result<Box<dyn CreepLaw>, Diagnostic> {
    match &ws.creep {
        ir::CreepLaw::Linear { f11, f22, f23, f33 } => Ok(Box::new(LinearCreep {
            f11: ctx.lower(f11),
            f22: ctx.lower(f22),
            f23: ctx.lower(f23),
            f33: ctx.lower(f33),
            spin: ws.spin_creep,
        })),
        ir::CreepLaw::Kalker { .. } => Err(Diagnostic::error(
            span,
            "creep law `kalker(...)` is not supported by the derivation yet",
        )
        .with_help(
            "give the coefficients directly: `creep linear(f11, f22, f23, f33)` (Kalker's C_ij times G a b, see shared/data/kalker-creep-coefficients.csv)",
        )),
        ir::CreepLaw::Nonlinear { law, .. } => Err(Diagnostic::error(
            span,
            format!("nonlinear creep law `{law}` is not supported by the derivation yet"),
        )
        .with_help("use `creep linear(f)` or `linear(f11, f22, f23, f33)` for now")),
    }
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
