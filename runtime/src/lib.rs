//! rail-runtime: what a derived model runs on.
//!
//! - [`model`]: the traits generated and interpreted models implement.
//! - [`elementary`]: sign, relu, heaviside and tables, as every backend evaluates them.
//! - [`tape`]: the interpreted tape and [`tape::TapeModel`].
//! - [`first_order`]: the first-order right-hand side `ẋ = (q̇, M⁻¹h)` (LU, no allocation).

pub mod elementary;
pub mod first_order;
pub mod model;
pub mod tape;

pub use model::{Linear, LinearExt, LinearMatrices, Model, SecondOrder};
