//! The mechanics derivation: from a validated [`ir::Model`] to the equations of motion
//! [`Eom`] by Lagrange's equations of the second kind, with the cyclic coordinates (forward
//! motion, wheel spin) eliminated by Routh's method (seed stability-of-locomotives-and-cars:
//! `R = T − Σ α q̇_c = R2 + R1 − R0`, gyroscopic forces `Γ_ij q̇_j`, apparent change of mass).
//!
//! Stages, each a module, each a function of the previous one's output:
//! 1. [`kinematics`]: centre positions (given in the inertial frame: x forward, y left, z up),
//!    orientations `R = R1·R2·…·Rn` (intrinsic elementary rotations), angular velocities from
//!    the sequence, `ω_b = Σ_k (R_{k+1}⋯R_n)ᵀ e_{axis_k} θ̇_k`, θ̇_k the total time derivative of
//!    the k-th angle; velocities by total time derivative,
//!    `ṙ = Σ ∂r/∂q_i q̇_i + Σ ∂r/∂q_c q̇_c + ∂r/∂t`. The `track` frame has inertial axes and its
//!    origin at `(s, 0, 0)`, s the forward cyclic coordinate; a sub-frame `BODY.NAME` uses the
//!    first rotations of the body's sequence only.
//! 2. [`energies`]: König's `T = ½ m v·v + ½ ω_bᵀ I ω_b`; springs `Π = ½ k u²` with
//!    `u = (r_a − r_b)·e` (e the axis of b's frame) less its value at q = 0 and cyclic
//!    coordinates 0; dampers `Φ = ½ c u̇²`; gravity `Π = Σ m g z`; dead-band and table springs
//!    through `|·|` (see the module).
//! 3. [`routh`]: the check that T, Π, Φ do not depend on the cyclic coordinates (a diagnostic at
//!    the coordinate's declaration naming the body or element otherwise — in particular a spin
//!    about an axis the inertia is not symmetric about); the elimination, by Routh
//!    ([`CyclicTreatment::Routh`], momenta fixed at their undisturbed values) or with the
//!    cyclic velocities prescribed ([`CyclicTreatment::Prescribed`], a rheonomic constraint).
//!    The two differ when T couples the cyclic and position velocities (apparent mass).
//! 4. [`contact`] with [`creep`]: creepages of the wheel's material point at each contact,
//!    forces from a creep law (linear Carter/Kalker), generalised forces by virtual power. The
//!    cyclic velocities in the creepages are the steady rates, and the contact forces'
//!    generalised forces on the cyclic coordinates are taken as balanced by the drive.
//!    Effects included and left out are listed in that module.
//! 5. [`equations`]: `E_i = d/dt ∂R/∂q̇_i − ∂R/∂q_i + ∂Φ/∂q̇_i + ∂Π/∂q_i − Q_i`, the form
//!    `M(q) q̈ = h(q, q̇, t)`, the linear `M, B, C` about the undisturbed motion and their
//!    parameter derivatives.
//!
//! After [`derive`] holds everything the [`Eom`] contract states; the force structure
//! `B = D + G`, `C = K + N` (symmetric and skew parts, seed wheelset-lyapunov-stability
//! section 5) is [`force_structure`] of the evaluated matrices.

pub mod contact;
pub mod creep;
pub mod energies;
pub mod equations;
pub mod kalker;
pub mod kinematics;
pub mod nonlinear;
pub mod normal;
pub mod routh;

use rail_dsl::diag::Diagnostic;
use rail_dsl::ir;

use crate::eom::{Energies, Eom, Symbols};
use crate::sym::{ExprId, VarId};

/// How the cyclic coordinates are eliminated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CyclicTreatment {
    /// Routh: the cyclic momenta are conserved at their undisturbed values.
    #[default]
    Routh,
    /// The cyclic velocities are held at their steady rates (a rheonomic constraint: a drive
    /// supplies whatever force that takes).
    Prescribed,
}

/// Options of the derivation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeriveOptions {
    pub cyclic: CyclicTreatment,
}

/// The derived equations with the intermediate results kept for printing and tests.
#[derive(Clone, Debug)]
pub struct Derivation {
    pub eom: Eom,
    /// Cyclic coordinates and their velocities (variables of `eom.arena`, only in `energies`).
    pub cyclic_q: Vec<VarId>,
    pub cyclic_qd: Vec<VarId>,
    /// The cyclic velocities as eliminated: functions of q, q̇, t (Routh) or the rates.
    pub cyclic_velocity: Vec<ExprId>,
    /// The undisturbed cyclic momenta α_c.
    pub cyclic_momenta: Vec<ExprId>,
    /// Each equation split by force kind.
    pub terms: Vec<equations::EquationTerms>,
    /// Creepages and forces of every wheelset.
    pub contacts: Vec<contact::ContactDetails>,
    /// Warnings (e.g. a residual force in the undisturbed motion).
    pub warnings: Vec<Diagnostic>,
}

/// Derives the equations of motion of `model`.
pub fn derive(model: &ir::Model, opts: &DeriveOptions) -> Result<Eom, Vec<Diagnostic>> {
    derive_detailed(model, opts).map(|d| d.eom)
}

/// [`derive`], keeping the intermediate results.
pub fn derive_detailed(model: &ir::Model, opts: &DeriveOptions) -> Result<Derivation, Vec<Diagnostic>> {
    let mut ctx = kinematics::Ctx::new(model);
    let kin: Vec<kinematics::BodyKin> = model.bodies.iter().map(|b| kinematics::body_kinematics(&mut ctx, b)).collect();
    let raw = energies::energies(&mut ctx, &kin);
    let contacts = contact::contacts(&mut ctx, &kin);
    let mut errors = Vec::new();
    let raw = raw.map_err(|e| errors.extend(e)).ok();
    if let Some(raw) = &raw
        && let Err(e) = routh::check_cyclic(&mut ctx, &kin, raw)
    {
        errors.extend(e);
    }
    let contacts = contacts.map_err(|e| errors.extend(e)).ok();
    let (Some(raw), Some(contacts), true) = (raw, contacts, errors.is_empty()) else {
        errors.sort_by_key(|d| d.span);
        return Err(errors);
    };
    let reduced = routh::eliminate(&mut ctx, &raw, opts.cyclic)?;
    let eq = equations::equations(&mut ctx, &reduced, &contacts);
    let kinematics::Ctx { a: arena, v, .. } = ctx;
    let symbols = Symbols { params: v.params, q: v.q, qd: v.qd, qdd: v.qdd, time: v.time };
    let energies = Energies {
        kinetic: reduced.kinetic,
        potential: reduced.potential,
        dissipation: reduced.dissipation,
        routhian: reduced.routhian,
        r2: reduced.r2,
        r1: reduced.r1,
        r0: reduced.r0,
    };
    Ok(Derivation {
        eom: Eom {
            model: model.clone(),
            arena,
            symbols,
            energies,
            mass: eq.mass,
            forcing: eq.forcing,
            linear: eq.linear,
        },
        cyclic_q: v.qc,
        cyclic_qd: v.qcd,
        cyclic_velocity: reduced.cyclic_velocity,
        cyclic_momenta: reduced.momenta,
        terms: eq.terms,
        contacts: contacts.details,
        warnings: eq.warnings,
    })
}

/// The symmetric and skew parts of a row-major n × n matrix: `(½(A + Aᵀ), ½(A − Aᵀ))` — for B
/// the dissipative D and gyroscopic G, for C the potential K and circulatory N.
pub fn force_structure(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut sym = vec![0.0; n * n];
    let mut skew = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            sym[i * n + j] = 0.5 * (a[i * n + j] + a[j * n + i]);
            skew[i * n + j] = 0.5 * (a[i * n + j] - a[j * n + i]);
        }
    }
    (sym, skew)
}

impl Eom {
    /// The linear matrices `(M, B, C)` evaluated at the parameter values `params` (SI, in
    /// declaration order), row-major.
    pub fn linear_at(&self, params: &[f64]) -> [Vec<f64>; 3] {
        let vars = self.symbols.values(self.arena.n_vars(), params, &[], &[], 0.0);
        [&self.linear.m, &self.linear.b, &self.linear.c].map(|m| self.arena.eval_many(m, &vars))
    }
}
