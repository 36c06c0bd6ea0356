//! rail-codegen: from a validated `rail_dsl::ir::Model` to equations of motion and code.
//!
//! Stages: `ir::Model` -> [`mechanics::derive`] -> [`eom::Eom`] -> kernels -> Rust tokens
//! ([`emit`]) or a tape (`rail_runtime::tape`).
//!
//! - [`sym`]: the symbolic expression graph (hash-consed DAG, canonicalising constructors,
//!   memoised differentiation).
//! - [`eom`]: the derived equations, the contract between derivation and emission.

pub mod builder;
pub mod emit;
pub mod eom;
pub mod kernel;
pub mod mechanics;
pub mod sym;
pub mod tape_compile;
pub mod tape_schedule;

pub use builder::{Builder, compile_models};
pub use emit::{generate, generate_source};
pub use tape_compile::tape_model;
