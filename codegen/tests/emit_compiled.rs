//! The golden generated files (see `emit_source.rs`) compiled here under `#![deny(warnings)]`
//! (and linted by `cargo clippy --all-targets`), and evaluated against the tape and direct
//! symbolic evaluation.
#![deny(warnings)]

mod emit_common;

use emit_common::*;
use rail_codegen::tape_compile::tape_model_from_eom;

mod wheelset_eq3 {
    include!("golden/wheelset_eq3.rs");
}
mod synthetic {
    include!("golden/synthetic.rs");
}

/// Generated code, the tape and `Arena::eval` on 200 random points each. Generated code and the
/// tape perform the same operations in the same order, so they agree to the last bit; the
/// direct evaluation folds divisions as products with reciprocals, which moves a few ulps:
/// 1e-12 relative (entries that cancel compared with 1e-12 of their matrix' largest entry).
#[test]
fn generated_tape_and_direct_evaluation_agree() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let cases: [(&str, rail_codegen::eom::Eom, Box<dyn Backend>); 2] = [
        ("wheelset_eq3", wheelset_eq3(), Box::new(wheelset_eq3::WheelsetSuspended::default())),
        ("synthetic", synthetic(), Box::new(synthetic::WheelsetSuspended::default())),
    ];
    for (name, eom, mut generated) in cases {
        let mut tape = tape_model_from_eom(&eom).unwrap();
        let (mut worst_direct, mut worst_tape) = (0.0_f64, 0.0_f64);
        for _ in 0..200 {
            let (p, q, qd, t) = point(&mut rng, &eom);
            let direct = eval_direct(&eom, &p, &q, &qd, t);
            let by_tape = eval_traits(&mut tape, &p, &q, &qd, t);
            let by_gen = generated.eval(&p, &q, &qd, t);
            worst_direct = worst_direct.max(max_rel_diff(&direct, &by_gen, 1e-12));
            worst_tape = worst_tape.max(max_rel_diff(&by_tape, &by_gen, 0.0));
        }
        println!("{name}: generated vs direct {worst_direct:e}, generated vs tape {worst_tape:e}");
        assert!(worst_direct < 1e-12, "generated vs direct: {worst_direct:e}");
        assert!(worst_tape == 0.0, "generated vs tape differ: {worst_tape:e}");
    }
}

/// Object-safe access to the two generated models.
trait Backend {
    fn eval(&mut self, p: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<Vec<f64>>;
}
impl<M: rail_runtime::SecondOrder + rail_runtime::Linear> Backend for M {
    fn eval(&mut self, p: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<Vec<f64>> {
        eval_traits(self, p, q, qd, t)
    }
}

#[test]
fn generated_wheelset_matches_seed_eq3_by_hand() {
    use rail_runtime::{LinearExt, Model};
    let model = wheelset_eq3::WheelsetSuspended::default();
    let p = *model.params();
    assert_eq!(model.name(), "wheelset_suspended");
    assert_eq!((wheelset_eq3::Y, wheelset_eq3::PSI, wheelset_eq3::N_COORDS), (0, 1, 2));
    assert_eq!(model.speed_index(), Some(9));
    assert_eq!(model.param_unit(model.param_index("ky").unwrap()), "kg/s^2");
    // Defaults from the file: ky = 1.5 MN/m, V = 30 m/s.
    assert_eq!((p.ky, p.V), (1.5e6, 30.0));
    let lin = model.linear();
    // B₁₁ = 2 f d²/V and C₁₀ = 2 f d γ/r0 with the file's values; a few roundings: 1e-15 relative.
    let b11 = 2.0 * 6.0e6 * 0.75 * 0.75 / 30.0;
    let c10 = 2.0 * 6.0e6 * 0.75 * 0.05 / 0.45;
    assert!((lin.b[(1, 1)] - b11).abs() <= 1e-15 * b11);
    assert!((lin.c[(1, 0)] - c10).abs() <= 1e-15 * c10);
    assert_eq!(lin.c[(0, 1)], -2.0 * 6.0e6);
    // ∂C/∂ky = [[2, 0], [0, 0]] exactly.
    let dky = model.linear_param_derivative(model.param_index("ky").unwrap());
    assert_eq!(dky.c.as_slice(), &[2.0, 0.0, 0.0, 0.0]);
}
