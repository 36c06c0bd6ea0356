//! rail-dsl: the `.rail` modelling language.
//!
//! Text -> [`ast::File`] (spanned, `parse`) -> [`ir::Model`] (typed ids, SI units,
//! dimension-checked, `validate`). Errors are [`diag::Diagnostic`]s with spans.

pub mod diag;
pub mod ir;
