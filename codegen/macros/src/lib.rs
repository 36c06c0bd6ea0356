//! `rail_model!("models/x.rail")`: the proc-macro entry point of rail-codegen.
