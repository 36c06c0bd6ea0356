//! rail-codegen: from a validated `rail_dsl::ir::Model` to equations of motion and code.
//!
//! - [`sym`]: the symbolic expression graph (hash-consed DAG, canonicalising constructors,
//!   memoised differentiation).

pub mod sym;
