//! rail-dsl: the `.rail` modelling language.
//!
//! Text -> [`ast::File`] (spanned, [`parse()`]) -> [`ir::Model`] (typed ids, SI units,
//! dimension-checked, [`load`]). Errors are [`diag::Diagnostic`]s with spans.

pub mod ast;
pub mod diag;
pub mod ir;
pub mod load;
pub mod parse;
pub mod units;
pub mod validate;

pub use load::{Loaded, Rejected, load, load_source};

pub use parse::parse;
