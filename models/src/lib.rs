//! The bundled models in `models/*.rail`, compiled to Rust by this crate's build.rs.
//!
//! One module per model (`wheelset_suspended`, `bogie_two_axle`, …), each the generated code
//! of that file: a `Params` struct, coordinate index constants and a model type implementing
//! the runtime's traits. [`builtin`] gives any of them by name as a trait object, for callers
//! that choose the model at run time (the CLI's `--builtin NAME`, the cross-backend tests).

use rail_runtime::{Linear, Model, SecondOrder};

include!(concat!(env!("OUT_DIR"), "/all_models.rs"));

/// What a bundled model offers through a trait object: names and parameters, the nonlinear
/// equations and the linear matrices (upcast to `&dyn Linear` etc. where a function wants one).
pub trait Builtin: Model + SecondOrder + Linear + Send + Sync + std::fmt::Debug {
    /// A copy with the same parameter values (trait objects cannot be `Clone`).
    fn clone_builtin(&self) -> Box<dyn Builtin>;
}
impl<T: Model + SecondOrder + Linear + Send + Sync + std::fmt::Debug + Clone + 'static> Builtin for T {
    fn clone_builtin(&self) -> Box<dyn Builtin> {
        Box::new(self.clone())
    }
}

impl Clone for Box<dyn Builtin> {
    fn clone(&self) -> Self {
        self.clone_builtin()
    }
}

/// Names of the bundled models, sorted (the values `--builtin NAME` accepts).
pub fn builtin_names() -> &'static [&'static str] {
    BUILTIN_NAMES
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_gives_its_model() {
        assert!(!builtin_names().is_empty());
        for &name in builtin_names() {
            let model = builtin(name).unwrap_or_else(|| panic!("no builtin `{name}`"));
            assert_eq!(model.name(), name);
        }
        assert!(builtin("no_such_model").is_none());
    }

    #[test]
    fn every_name_has_its_source_file() {
        for &name in builtin_names() {
            let (path, _) = builtin_source(name).unwrap_or_else(|| panic!("no source for `{name}`"));
            let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
            assert!(text.contains(&format!("model {name}")), "{path} does not declare model `{name}`");
        }
        assert!(builtin_source("no_such_model").is_none());
    }

    #[test]
    fn a_clone_keeps_the_parameters() {
        let mut model = builtin("wheelset_suspended").unwrap();
        let v = model.speed_index().unwrap();
        model.set_param(v, 42.0);
        assert_eq!(model.clone().param(v), 42.0);
    }

    #[test]
    fn names_are_sorted_and_include_the_seed_wheelset() {
        let names = builtin_names();
        assert!(names.windows(2).all(|w| w[0] < w[1]), "{names:?}");
        assert!(names.contains(&"wheelset_suspended"));
    }
}
