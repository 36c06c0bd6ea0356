//! The derived equations of motion: what the derivation ([`crate::mechanics`]) produces and the
//! emitters ([`crate::emit`], the tape compiler) consume.
//!
//! After derivation holds:
//! - `mass` (n × n, row-major) and `forcing` (n) give `M(q, t) q̈ = h(q, q̇, t)` in the
//!   position coordinates of the model (cyclic coordinates eliminated by Routh's method),
//!   as expressions of the variables in [`Symbols`] only;
//! - `linear` holds `M q̈ + B q̇ + C q = 0` about the undisturbed motion (q = q̇ = 0), as
//!   expressions of the parameters only (the forward speed is a parameter), and the exact
//!   derivatives of M, B, C with respect to every parameter;
//! - every expression lives in `arena`.

use rail_dsl::ir;

use crate::sym::{Arena, ExprId, VarId};

/// The variables of the derived expressions, by role.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Symbols {
    /// One per `ir::Model::params`, in declaration order.
    pub params: Vec<VarId>,
    /// Position coordinates q, in declaration order.
    pub q: Vec<VarId>,
    /// Velocities q̇.
    pub qd: Vec<VarId>,
    /// Accelerations q̈ (appear only during derivation, never in the outputs).
    pub qdd: Vec<VarId>,
    /// Time t.
    pub time: VarId,
}

impl Symbols {
    /// The variable values as a vector indexed by `VarId`, for [`Arena::eval`].
    pub fn values(&self, n_vars: usize, params: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<f64> {
        let mut v = vec![0.0; n_vars];
        for (&id, &x) in self.params.iter().zip(params) {
            v[id.index()] = x;
        }
        for (&id, &x) in self.q.iter().zip(q) {
            v[id.index()] = x;
        }
        for (&id, &x) in self.qd.iter().zip(qd) {
            v[id.index()] = x;
        }
        v[self.time.index()] = t;
        v
    }
}

/// Energies and the Routh function, kept for printing and tests.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Energies {
    /// Kinetic energy T (König), with the cyclic velocities still in it as variables.
    pub kinetic: ExprId,
    /// Potential energy Π (springs, gravity).
    pub potential: ExprId,
    /// Dissipation function Φ (dampers).
    pub dissipation: ExprId,
    /// Routh function R = T − Σ α_c q̇_c = R2 + R1 − R0 (orders in q̇), after elimination.
    pub routhian: ExprId,
    pub r2: ExprId,
    pub r1: ExprId,
    pub r0: ExprId,
}

/// Linear matrices about the undisturbed motion, row-major n × n, parameters only.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Linearized {
    pub m: Vec<ExprId>,
    pub b: Vec<ExprId>,
    pub c: Vec<ExprId>,
    /// `[∂M/∂p, ∂B/∂p, ∂C/∂p]` for every parameter p, in declaration order.
    pub dparam: Vec<[Vec<ExprId>; 3]>,
}

/// The derived equations of one model.
#[derive(Clone, Debug)]
pub struct Eom {
    pub model: ir::Model,
    pub arena: Arena,
    pub symbols: Symbols,
    pub energies: Energies,
    /// M(q, t), n × n row-major.
    pub mass: Vec<ExprId>,
    /// h(q, q̇, t), n.
    pub forcing: Vec<ExprId>,
    pub linear: Linearized,
}

impl Eom {
    /// Number of position coordinates.
    pub fn n(&self) -> usize {
        self.symbols.q.len()
    }
}
