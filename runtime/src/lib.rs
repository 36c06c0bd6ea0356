//! rail-runtime: what a derived model runs on.
//!
//! - [`model`]: the traits generated and interpreted models implement.

pub mod model;

pub use model::{Linear, LinearExt, LinearMatrices, Model, SecondOrder};
