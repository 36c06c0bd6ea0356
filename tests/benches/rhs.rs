//! First-order right-hand side `ẋ = (q̇, M⁻¹ h)`, mass-matrix solve included, for the
//! wheelset, the bogie and the car: generated code (rail-models, through build.rs) against the
//! interpreted tape (`rail_codegen::tape_model`), both through `rail_runtime`'s `FirstOrder`
//! (M solved as its structure allows), and for the wheelset against a hand-written Rust
//! right-hand side, called directly and through `FirstOrder` (with an LU of M, and with M
//! claimed constant diagonal as the generated model reports it), and against the same
//! generated wheelset compiled into this crate by `rail_model!` (`generated-in-crate`), as a
//! user's crate compiles it.
//!
//! Run: `cargo bench -p rail-tests --bench rhs`. The numbers are recorded in BENCHMARKS.md.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_runtime::first_order::FirstOrder;
use rail_runtime::model::MassStructure;
use rail_runtime::{Model, SecondOrder};
use rail_tests::repo_root;

/// A state within the range of hunting motion (mm, mrad; cm/s), the same for every backend:
/// `x = (q, q̇)`, length 2n.
fn state(n: usize) -> Vec<f64> {
    (0..2 * n)
        .map(|i| if i < n { 1e-3 * (1.0 + i as f64 * 0.37).sin() } else { 1e-2 * (0.5 + i as f64 * 0.61).cos() })
        .collect()
}

/// The wheelset generated into this crate by the proc macro, as a user's crate gets it (the
/// models crate's copy sits behind a crate boundary that the hand-written code does not cross).
mod local {
    rail_macros::rail_model!("../models/wheelset_suspended.rail");
}

fn tape(name: &str) -> rail_runtime::tape::TapeModel {
    let path = repo_root().join(format!("models/{name}.rail"));
    let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
    rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{name}: {d:?}"))
}

/// The parameters of models/wheelset_suspended.rail, SI.
#[derive(Debug)]
struct Wheelset {
    m: f64,
    j: f64,
    r0: f64,
    d: f64,
    gamma: f64,
    f: f64,
    ky: f64,
    kx: f64,
    b: f64,
    v: f64,
}

const WHEELSET: Wheelset =
    Wheelset { m: 1500.0, j: 800.0, r0: 0.45, d: 0.75, gamma: 0.05, f: 6.0e6, ky: 1.5e6, kx: 0.8e6, b: 1.0, v: 30.0 };

/// The nonlinear wheelset of models/wheelset_suspended.rail written by hand, as one would
/// without rail: q = (y, ψ), M = diag(m, J) constant, so no LU.
///
/// Contact of wheel σ = ±1 (left, right): the material point at (0, σd, −r_σ) in the axle-box
/// frame, r_σ = r0 + σγy. Its velocity is (V, ẏ, 0) + ω × ρ with ω = ψ̇ e_z + (V/r0) e_y'
/// (spin about the yawed axle): v = (V − σdψ̇ cosψ − (V/r0) r_σ cosψ, ẏ − σdψ̇ sinψ − (V/r0)
/// r_σ sinψ, 0). In the axle-box frame divided by V this is the creepage (ξx, ξy); Carter's
/// law X = −f ξx, Y = −f ξy; the generalised forces by virtual power are Q_y = sinψ X + cosψ Y
/// and Q_ψ = −σ d X. The springs, with δ = b (cosψ − 1): Π = ky((y + δ)² + (y − δ)²)/2 +
/// kx b² sin²ψ, so −∂Π/∂y = −2 ky y and −∂Π/∂ψ = 2 ky b sinψ δ − 2 kx b² sinψ cosψ.
fn hand_rhs(p: &Wheelset, x: &[f64; 4], xdot: &mut [f64; 4]) {
    let [y, _psi, yd, psid] = *x;
    let (s, c) = x[1].sin_cos();
    let spin = p.v / p.r0;
    let (mut qy, mut qpsi) = (0.0, 0.0);
    for sigma in [1.0, -1.0] {
        let r = p.r0 + sigma * p.gamma * y;
        let vx = p.v - sigma * p.d * psid * c - spin * r * c;
        let vy = yd - sigma * p.d * psid * s - spin * r * s;
        let long = -p.f * (c * vx + s * vy) / p.v;
        let lat = -p.f * (c * vy - s * vx) / p.v;
        qy += s * long + c * lat;
        qpsi -= sigma * p.d * long;
    }
    let delta = p.b * (c - 1.0);
    qy -= 2.0 * p.ky * y;
    qpsi += 2.0 * p.ky * p.b * s * delta - 2.0 * p.kx * p.b * p.b * s * c;
    *xdot = [yd, psid, qy / p.m, qpsi / p.j];
}

/// The same hand-written wheelset as a [`SecondOrder`] model, so it runs through the same
/// `FirstOrder` as the generated and taped models: with the LU of a general M per call, or
/// claiming M constant and diagonal as the generated model does — then the difference to the
/// generated model is the kernels alone.
#[derive(Debug)]
struct HandWheelset(Wheelset, MassStructure);

impl Model for HandWheelset {
    fn name(&self) -> &str {
        "wheelset_suspended"
    }
    fn n_coords(&self) -> usize {
        2
    }
    fn coord_name(&self, i: usize) -> &str {
        ["y", "psi"][i]
    }
    fn coord_unit(&self, i: usize) -> &str {
        ["m", "rad"][i]
    }
    fn n_params(&self) -> usize {
        0
    }
    fn param_name(&self, _: usize) -> &str {
        unreachable!("HandWheelset::param_name: the bench sets no parameters")
    }
    fn param_unit(&self, _: usize) -> &str {
        unreachable!("HandWheelset::param_unit: the bench sets no parameters")
    }
    fn param(&self, _: usize) -> f64 {
        unreachable!("HandWheelset::param: the bench sets no parameters")
    }
    fn set_param(&mut self, _: usize, _: f64) {
        unreachable!("HandWheelset::set_param: the bench sets no parameters")
    }
    fn speed_index(&self) -> Option<usize> {
        None
    }
}

impl SecondOrder for HandWheelset {
    fn mass_into(&self, _t: f64, _q: &[f64], m: &mut [f64]) {
        m.copy_from_slice(&[self.0.m, 0.0, 0.0, self.0.j]);
    }
    fn forcing_into(&self, _t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
        let mut xdot = [0.0; 4];
        hand_rhs(&self.0, &[q[0], q[1], qd[0], qd[1]], &mut xdot);
        h[0] = xdot[2] * self.0.m;
        h[1] = xdot[3] * self.0.j;
    }
    fn mass_structure(&self) -> MassStructure {
        self.1
    }
}

fn check_close(name: &str, what: &str, a: &[f64], b: &[f64]) {
    let scale = a.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
    // The same formula in another order of operations: rounding only, relative to the largest
    // component.
    assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * scale), "{name}: {what} disagree: {a:?} vs {b:?}");
}

fn bench_model<M: SecondOrder>(c: &mut Criterion, name: &str, generated: M) {
    let n = generated.n_coords();
    let x = state(n);
    let mut g = FirstOrder::new(generated);
    let mut t = FirstOrder::new(tape(name));
    let (mut xg, mut xt) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
    g.rhs_into(0.0, &x, &mut xg).unwrap();
    t.rhs_into(0.0, &x, &mut xt).unwrap();
    check_close(name, "generated and tape", &xg, &xt);
    let mut group = c.benchmark_group(format!("rhs/{name}"));
    group.bench_function("generated", |b| b.iter(|| g.rhs_into(0.0, black_box(&x), &mut xg).unwrap()));
    group.bench_function("tape", |b| b.iter(|| t.rhs_into(0.0, black_box(&x), &mut xt).unwrap()));
    if name == "wheelset_suspended" {
        let mut l = FirstOrder::new(local::WheelsetSuspended::default());
        let mut xl = vec![0.0; 4];
        l.rhs_into(0.0, &x, &mut xl).unwrap();
        assert_eq!(xl, xg, "the macro's model is the models crate's");
        group.bench_function("generated-in-crate", |b| b.iter(|| l.rhs_into(0.0, black_box(&x), &mut xl).unwrap()));
        let xh: [f64; 4] = x.clone().try_into().unwrap();
        let mut dh = [0.0; 4];
        hand_rhs(&WHEELSET, &xh, &mut dh);
        check_close(name, "generated and hand-written", &xg, &dh);
        group.bench_function("hand-written", |b| b.iter(|| hand_rhs(black_box(&WHEELSET), black_box(&xh), &mut dh)));
        for (label, structure) in
            [("hand-written+LU", MassStructure::General), ("hand-written+diagonal", MassStructure::ConstantDiagonal)]
        {
            let mut hf = FirstOrder::new(HandWheelset(WHEELSET, structure));
            let mut xf = vec![0.0; 4];
            hf.rhs_into(0.0, &x, &mut xf).unwrap();
            check_close(name, "generated and hand-written through FirstOrder", &xg, &xf);
            group.bench_function(label, |b| b.iter(|| hf.rhs_into(0.0, black_box(&x), &mut xf).unwrap()));
        }
    }
    group.finish();
}

fn rhs(c: &mut Criterion) {
    bench_model(c, "wheelset_suspended", rail_models::wheelset_suspended::WheelsetSuspended::default());
    bench_model(c, "bogie_two_axle", rail_models::bogie_two_axle::BogieTwoAxle::default());
    bench_model(c, "car_passenger", rail_models::car_passenger::CarPassenger::default());
}

criterion_group!(benches, rhs);
criterion_main!(benches);
