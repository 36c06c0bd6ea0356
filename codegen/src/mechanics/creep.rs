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

/// A creep law.
pub trait CreepLaw: std::fmt::Debug {
    fn forces(&self, a: &mut Arena, c: &Creepages) -> CreepForces;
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
    fn forces(&self, a: &mut Arena, c: &Creepages) -> CreepForces {
        let x = a.mul2(self.f11, c.longitudinal);
        let longitudinal = a.neg(x);
        let y = a.mul2(self.f22, c.lateral);
        let mut lateral = a.neg(y);
        let mut spin_moment = a.zero();
        if self.spin {
            // Y −= f23 φ; Mz = f23 ξy − f33 φ
            let yp = a.mul2(self.f23, c.spin);
            lateral = a.sub(lateral, yp);
            let m1 = a.mul2(self.f23, c.lateral);
            let m2 = a.mul2(self.f33, c.spin);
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
