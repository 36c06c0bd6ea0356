//! Every model in `models/`: the interpreted tape against direct symbolic evaluation of the
//! derived expressions (`Arena::eval`), for M, h, the linear M, B, C and every parameter
//! derivative, on 100 random states and parameter sets per model; and the Rust generator's
//! output is deterministic. (Generated code against the tape: the models crate's tests.)

use std::path::{Path, PathBuf};

use rail_codegen::eom::Eom;
use rail_codegen::mechanics::{self, DeriveOptions};
use rail_codegen::sym::ExprId;
use rail_codegen::tape_compile::tape_model_from_eom;
use rail_runtime::model::outputs_at;

fn models() -> Vec<PathBuf> {
    let v = rail_tests::model_files();
    assert!(v.len() >= 6, "expected the six bundled models, found {v:?}");
    v
}

fn derive(path: &Path) -> Eom {
    let model = match rail_dsl::load(path) {
        Ok(l) => l.model,
        Err(r) => panic!("{}", r.render()),
    };
    match mechanics::derive(&model, &DeriveOptions::default()) {
        Ok(e) => e,
        Err(d) => panic!("{}: {d:?}", path.display()),
    }
}

/// Deterministic xorshift (no seed from the environment).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn direct(eom: &Eom, p: &[f64], q: &[f64], qd: &[f64], t: f64) -> Vec<Vec<f64>> {
    let vars = eom.symbols.values(eom.arena.n_vars(), p, q, qd, t);
    let ev = |es: &[ExprId]| eom.arena.eval_many(es, &vars);
    let mut out = vec![ev(&eom.mass), ev(&eom.forcing), ev(&eom.linear.m), ev(&eom.linear.b), ev(&eom.linear.c)];
    for d in &eom.linear.dparam {
        out.extend(d.iter().map(|m| ev(m)));
    }
    out
}

/// Largest difference relative to max(|a|, |b|, 1e-12 · the largest entry of the same matrix);
/// the floor keeps entries that cancel to rounding noise from being compared with themselves.
fn max_rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let mut worst = 0.0_f64;
    for (x, y) in a.iter().zip(b) {
        let scale = x.iter().chain(y).filter(|v| v.is_finite()).fold(0.0_f64, |s, v| s.max(v.abs()));
        for (u, v) in x.iter().zip(y) {
            if u.is_nan() && v.is_nan() {
                continue;
            }
            assert!(u.is_finite() && v.is_finite(), "one backend gives {u}, the other {v}");
            let denom = u.abs().max(v.abs()).max(1e-12 * scale);
            if denom > 0.0 {
                worst = worst.max((u - v).abs() / denom);
            }
        }
    }
    worst
}

/// The tape performs the generated code's operations (divisions as divisions); `eval` multiplies
/// by reciprocals and sums in id order, a few ulps apart per operation: 1e-12 relative bounds
/// that with a wide margin for the expression depths of the car.
#[test]
fn tape_agrees_with_direct_evaluation_for_every_model() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for path in models() {
        let eom = derive(&path);
        let mut tape = tape_model_from_eom(&eom).unwrap();
        let n = eom.n();
        let mut worst = 0.0_f64;
        for _ in 0..100 {
            // Parameters within a factor 2 of the file's values (signs kept), states of the
            // size of hunting motion: ±10 mm, ±10 mrad, velocities ±0.1 m/s (rad/s).
            let p: Vec<f64> = eom.model.params.iter().map(|p| p.value * rng.uniform(0.5, 2.0)).collect();
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-0.01, 0.01)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-0.1, 0.1)).collect();
            let t = rng.uniform(0.0, 5.0);
            let a = direct(&eom, &p, &q, &qd, t);
            let b = outputs_at(&mut tape, &p, &q, &qd, t);
            worst = worst.max(max_rel_diff(&a, &b));
        }
        println!(
            "{}: {} coordinates, tape {} instructions, worst relative difference {worst:e}",
            eom.model.name,
            n,
            tape.tape().len()
        );
        assert!(worst < 1e-12, "{}: tape vs eval differ by {worst:e}", eom.model.name);
    }
}

/// No kernel of any bundled model keeps a temporary that is a bare input, number, prologue
/// value or temporary after the negations are folded: the tape compiler gives a temporary the
/// register of the value it holds, so such a temporary would alias that value's register
/// (`kernel::fold_negations`, whose unit test builds the case by hand).
#[test]
fn no_kernel_temporary_is_a_bare_atom() {
    use rail_codegen::kernel::{KernelSet, LExpr};
    for path in models() {
        let ks = KernelSet::new(&derive(&path)).unwrap_or_else(|d| panic!("{}: {d:?}", path.display()));
        for k in ks.all() {
            let atom = k
                .lowered
                .temps
                .iter()
                .position(|e| matches!(e, LExpr::Input(_) | LExpr::Num(_) | LExpr::Temp(_) | LExpr::Cached(_)));
            assert_eq!(atom, None, "{}: kernel {}", path.display(), k.name);
        }
    }
}

#[test]
fn generated_source_is_deterministic_for_every_model() {
    for path in models() {
        let model = rail_dsl::load(&path).unwrap().model;
        let a = rail_codegen::generate_source(&model).unwrap();
        let b = rail_codegen::generate_source(&model).unwrap();
        assert!(a == b, "{}: two generations differ", model.name);
        assert!(a.starts_with("// @generated by rail-codegen"));
        // The macro path's tokens print to the same items.
        let tokens = rail_codegen::generate(&model).unwrap().to_string();
        assert_eq!(tokens, rail_codegen::generate(&model).unwrap().to_string());
    }
}

/// The first-order right-hand side over the tape: for `wheelset_suspended` M = diag(m, J)
/// (seed eq. 3), so ẋ = (q̇, h₀/m, h₁/J) with h from direct evaluation; one division each
/// after an LU of a diagonal matrix (exact pivots): 1e-15 relative.
#[test]
fn first_order_rhs_over_the_tape_solves_the_mass_matrix() {
    use rail_runtime::first_order::FirstOrder;
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_suspended.rail");
    let eom = derive(&path);
    let p = eom.model.param_values();
    let (q, qd, t) = ([0.003, -0.002], [0.05, 0.01], 0.5);
    let h = direct(&eom, &p, &q, &qd, t)[1].clone();
    let (m, jz) = (p[eom.model.param_id("m").unwrap().index()], p[eom.model.param_id("J").unwrap().index()]);
    let mut rhs = FirstOrder::new(tape_model_from_eom(&eom).unwrap());
    let mut xdot = [0.0; 4];
    rhs.rhs_into(t, &[q[0], q[1], qd[0], qd[1]], &mut xdot).unwrap();
    assert_eq!(&xdot[..2], &qd);
    for (got, want) in xdot[2..].iter().zip([h[0] / m, h[1] / jz]) {
        assert!((got - want).abs() <= 1e-15 * want.abs(), "{got} vs {want}");
    }
}
