//! `rail_model!` in an ordinary crate: it expands, compiles, and the model it gives equals the
//! build.rs one of the models crate.

use rail_runtime::LinearExt;

mod wheelset {
    rail_macros::rail_model!("../models/wheelset_suspended.rail");
}

#[test]
fn the_macro_model_equals_the_build_rs_model() {
    let from_macro: Box<dyn rail_models::Builtin> = Box::new(wheelset::WheelsetSuspended::default());
    let from_build = rail_models::builtin("wheelset_suspended").unwrap();
    assert_eq!(from_macro.name(), "wheelset_suspended");
    let (a, b) = (from_macro.linear(), from_build.linear());
    // The same code compiled twice: bit-identical.
    assert_eq!(a, b);
    // And not trivially: M = diag(m, J) = diag(1500 kg, 800 kg m^2) at the file's defaults.
    assert_eq!(a.m[(0, 0)], 1500.0);
    assert_eq!(a.m[(1, 1)], 800.0);
}
