//! rail-runtime: what a derived model runs on.
//!
//! - [`model`]: the traits generated and interpreted models implement.
//! - [`chebyshev`]: Chebyshev (Remez) linearisation and the algebraic limit-cycle amplitude.
//! - [`reduce`]: order reduction by modal truncation, projecting the nonlinear equations.
//! - [`eigen`]: eigen-analysis of the linear equations (first-order form, balanced QR).
//! - [`stability`]: stability margin and critical speed.
//! - [`locus`]: root loci over speed with mode tracking, CSV and SVG.
//! - [`shift`]: shift of roots.
//! - [`sensitivity`]: eigenvalue sensitivities to every parameter.
//! - [`subsystems`]: independent blocks and the mirror-symmetric split.
//! - [`lyapunov`]: force structure, Lyapunov equation, Verbitskii's condition.
//! - [`elementary`]: sign, relu, heaviside and tables, as every backend evaluates them.
//! - [`tape`]: the interpreted tape and [`tape::TapeModel`].
//! - [`first_order`]: the first-order right-hand side `ẋ = (q̇, M⁻¹h)` (LU, no allocation).
//! - [`floquet`]: monodromy matrix, Floquet multipliers and the critical speed of periodic systems.
//! - [`integrate`]: DOPRI5 and Radau IIA integration with dense output and events.
//! - [`periodic`]: limit cycles (integration, shooting), continuation in speed, bifurcation diagram.
//! - [`optimize`]: suspension optimisation of the stability margin, critical speed, robust penalty.
//! - [`reference`]: hand-assembled linear models from the seeds (test and bench oracles).

pub mod chebyshev;
pub mod eigen;
pub mod elementary;
pub mod first_order;
pub mod floquet;
pub mod integrate;
pub mod locus;
pub mod lyapunov;
pub mod model;
pub mod optimize;
pub mod periodic;
pub mod reduce;
pub mod reference;
pub mod sensitivity;
pub mod shift;
pub mod stability;
pub mod subsystems;
pub mod tape;

pub use model::{Linear, LinearExt, LinearMatrices, Model, SecondOrder};
