//! Generated code (the models crate, compiled by build.rs) against the interpreted tape
//! (`rail_codegen::tape_model`), for every model in `models/`: mass matrix, forcing, linear
//! matrices and their parameter derivatives at random states and parameter sets.
//!
//! Both backends read one schedule (the same operations in the same order, STYLE.md "The
//! expression graph"), and Rust neither reassociates nor contracts floating-point operations,
//! so they should agree to the last bit; the tolerance 1e-12 relative to the largest entry of
//! each output leaves room only for a libm call compiled differently (sin, cos, powi), never
//! for a wrong term, whose size is that of the entries themselves.

use rail_runtime::{Linear, Model, SecondOrder};
use rail_tests::model_files;

/// Samples per model (issue 4: at least 100).
const SAMPLES: usize = 100;
/// Relative agreement, see the module comment.
const TOL: f64 = 1e-12;

/// SplitMix64: a small deterministic generator, so a failure reproduces.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-1, 1).
    fn sym(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
}

fn assert_close(what: &str, model: &str, sample: usize, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().chain(b).fold(0.0_f64, |s, x| s.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.is_finite() && y.is_finite(), "{model} sample {sample}: {what}[{i}] not finite: {x} vs {y}");
        assert!(
            (x - y).abs() <= TOL * scale,
            "{model} sample {sample}: {what}[{i}] generated {x:e} vs tape {y:e} (scale {scale:e})"
        );
    }
}

#[test]
fn generated_and_tape_agree_on_every_model() {
    let files = model_files();
    assert!(files.len() >= 3, "expected the bundled models, found {files:?}");
    for path in files {
        let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
        let name = loaded.model.name.clone();
        let mut tape = rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{name}: tape: {d:?}"));
        let mut generated = rail_models::builtin(&name).unwrap_or_else(|| panic!("{name} is not in rail-models"));
        let n = generated.n_coords();
        let np = generated.n_params();
        assert_eq!((tape.n_coords(), tape.n_params()), (n, np), "{name}");
        let defaults: Vec<f64> = (0..np).map(|i| generated.param(i)).collect();
        for i in 0..np {
            assert_eq!(generated.param_name(i), tape.param_name(i), "{name}");
            assert_eq!(
                generated.param(i).to_bits(),
                tape.param(i).to_bits(),
                "{name}: default of {}",
                tape.param_name(i)
            );
        }
        let mut rng = Rng(0x5EED ^ name.len() as u64);
        let (mut m1, mut m2) = (vec![0.0; n * n], vec![0.0; n * n]);
        let (mut h1, mut h2) = (vec![0.0; n], vec![0.0; n]);
        let mut l1 = [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]];
        let mut l2 = l1.clone();
        for sample in 0..SAMPLES {
            // Parameters within ±20 % of their defaults (signs kept, so masses stay positive);
            // coordinates up to 10 mm / 10 mrad and rates up to 0.1 m/s, rad/s: the range of
            // hunting motion, where every nonlinear term is active but nothing degenerates.
            for (i, &p) in defaults.iter().enumerate() {
                let v = p * (1.0 + 0.2 * rng.sym());
                generated.set_param(i, v);
                tape.set_param(i, v);
            }
            let q: Vec<f64> = (0..n).map(|_| 0.01 * rng.sym()).collect();
            let qd: Vec<f64> = (0..n).map(|_| 0.1 * rng.sym()).collect();
            let t = rng.next();
            generated.mass_into(t, &q, &mut m1);
            tape.mass_into(t, &q, &mut m2);
            assert_close("M(q)", &name, sample, &m1, &m2);
            generated.forcing_into(t, &q, &qd, &mut h1);
            tape.forcing_into(t, &q, &qd, &mut h2);
            assert_close("h(q, qd, t)", &name, sample, &h1, &h2);
            {
                let [a, b, c] = &mut l1;
                generated.linear_into(a, b, c);
                let [a, b, c] = &mut l2;
                tape.linear_into(a, b, c);
            }
            for (k, what) in ["M", "B", "C"].iter().enumerate() {
                assert_close(what, &name, sample, &l1[k], &l2[k]);
            }
            // Not vacuous: the mass matrix has a positive diagonal (kinetic energy is positive
            // definite), so both backends computed something.
            assert!((0..n).all(|i| l1[0][i * n + i] > 0.0), "{name}: M has a non-positive diagonal");
            // Every parameter derivative on the first samples, one rotating parameter after
            // (the car has dozens of parameters; all of them on 100 samples is slow in debug).
            let ps: Vec<usize> = if sample < 3 { (0..np).collect() } else { vec![sample % np] };
            for p in ps {
                {
                    let [a, b, c] = &mut l1;
                    generated.linear_param_derivative_into(p, a, b, c);
                    let [a, b, c] = &mut l2;
                    tape.linear_param_derivative_into(p, a, b, c);
                }
                for (k, what) in ["dM/dp", "dB/dp", "dC/dp"].iter().enumerate() {
                    assert_close(&format!("{what} ({})", tape.param_name(p)), &name, sample, &l1[k], &l2[k]);
                }
            }
        }
    }
}

/// The mass-matrix structure both backends report, against the models' mass matrices by hand:
/// the wheelset's M = diag(m, J) (seed wheelset-lyapunov-stability eq. 3) is constant and
/// diagonal; the car's body and frames carry J_y sin²φ + J_z cos²φ in yaw (the yaw axis tilts
/// with the roll angle φ), diagonal but not constant; every model agrees between backends.
#[test]
fn generated_and_tape_report_the_same_mass_structure() {
    use rail_runtime::model::MassStructure;
    for path in model_files() {
        let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
        let name = loaded.model.name.clone();
        let tape = rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{name}: tape: {d:?}"));
        let generated = rail_models::builtin(&name).unwrap_or_else(|| panic!("{name} is not in rail-models"));
        assert_eq!(generated.mass_structure(), tape.mass_structure(), "{name}");
        let want = match name.as_str() {
            "wheelset_suspended" => Some(MassStructure::ConstantDiagonal),
            "car_passenger" => Some(MassStructure::Diagonal),
            _ => None,
        };
        if let Some(want) = want {
            assert_eq!(generated.mass_structure(), want, "{name}");
        }
    }
}

/// `param NAME = .. in LO .. HI` reaches both backends as `Model::param_bounds` (the optimiser's
/// box): the same values as the IR for every parameter of every model, `None` where undeclared.
/// Exact equality: the emitter writes the bounds as round-trip literals.
#[test]
fn generated_and_tape_report_the_declared_bounds() {
    let mut declared = 0;
    for path in model_files() {
        let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
        let ir = &loaded.model;
        let tape = rail_codegen::tape_model(ir).unwrap_or_else(|d| panic!("{}: tape: {d:?}", ir.name));
        let generated = rail_models::builtin(&ir.name).unwrap_or_else(|| panic!("{} is not in rail-models", ir.name));
        for (i, p) in ir.params.iter().enumerate() {
            assert_eq!(generated.param_name(i), p.name, "{}", ir.name);
            assert_eq!(generated.param_bounds(i), p.bounds, "{} {}: generated", ir.name, p.name);
            assert_eq!(tape.param_bounds(i), p.bounds, "{} {}: tape", ir.name, p.name);
            declared += usize::from(p.bounds.is_some());
        }
    }
    // top_inverted's omega and the speed bounds of the bogie and the car at least.
    assert!(declared >= 3, "only {declared} declared bounds found in models/");
}

/// `accelerations_into` of generated code: provided exactly for the models whose M is constant
/// and diagonal, and then bit for bit hᵢ / mᵢᵢ from `forcing_into` and `mass_into` (the same
/// expressions and the same division), at random states and parameters. Models with any other
/// M keep the trait's default (false) and leave the buffer alone.
#[test]
fn generated_accelerations_are_the_forcing_divided_by_the_diagonal() {
    use rail_runtime::model::MassStructure;
    let mut provided = 0;
    for &name in rail_models::builtin_names() {
        let mut model = rail_models::builtin(name).unwrap_or_else(|| panic!("{name} is not in rail-models"));
        let n = model.n_coords();
        let constant_diagonal = model.mass_structure() == MassStructure::ConstantDiagonal;
        let mut rng = Rng(0xACC ^ name.len() as u64);
        let defaults: Vec<f64> = (0..model.n_params()).map(|i| model.param(i)).collect();
        let (mut m, mut h, mut a) = (vec![0.0; n * n], vec![0.0; n], vec![f64::NAN; n]);
        for sample in 0..SAMPLES {
            for (i, &p) in defaults.iter().enumerate() {
                model.set_param(i, p * (1.0 + 0.2 * rng.sym()));
            }
            let q: Vec<f64> = (0..n).map(|_| 0.01 * rng.sym()).collect();
            let qd: Vec<f64> = (0..n).map(|_| 0.1 * rng.sym()).collect();
            let t = rng.next();
            let given = model.accelerations_into(t, &q, &qd, &mut a);
            assert_eq!(
                given,
                constant_diagonal,
                "{name}: accelerations_into provided for {:?}",
                model.mass_structure()
            );
            if !given {
                assert!(a.iter().all(|x| x.is_nan()), "{name}: the default wrote into the buffer");
                break;
            }
            model.mass_into(t, &q, &mut m);
            model.forcing_into(t, &q, &qd, &mut h);
            for i in 0..n {
                let want = h[i] / m[i * (n + 1)];
                assert_eq!(a[i].to_bits(), want.to_bits(), "{name} sample {sample}: q̈[{i}] {} vs h/m {want}", a[i]);
            }
        }
        provided += usize::from(constant_diagonal);
    }
    // The wheelsets and the bogie have constant diagonal M (rigid bodies in body axes).
    assert!(provided >= 3, "only {provided} models provide accelerations_into");
}

/// `FirstOrder` takes the accelerations from `accelerations_into` when the model gives them:
/// the same state derivative, bit for bit, as the forcing divided by the diagonal of M.
#[test]
fn first_order_uses_the_generated_accelerations() {
    use rail_runtime::first_order::FirstOrder;
    let model = rail_models::bogie_two_axle::BogieTwoAxle::default();
    let n = model.n_coords();
    let q: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 + 1.0)).collect();
    let qd: Vec<f64> = (0..n).map(|i| -1e-2 * (i as f64 + 0.5)).collect();
    let (mut m, mut h) = (vec![0.0; n * n], vec![0.0; n]);
    model.mass_into(0.0, &q, &mut m);
    model.forcing_into(0.0, &q, &qd, &mut h);
    let x: Vec<f64> = q.iter().chain(&qd).copied().collect();
    let mut xdot = vec![0.0; 2 * n];
    let mut first_order = FirstOrder::new(model);
    // Twice: the first call checks and keeps M, the second divides inside the model only.
    for _ in 0..2 {
        first_order.rhs_into(0.0, &x, &mut xdot).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&xdot[..n], &qd[..]);
        for i in 0..n {
            assert_eq!(xdot[n + i].to_bits(), (h[i] / m[i * (n + 1)]).to_bits(), "q̈[{i}]");
        }
    }
}
