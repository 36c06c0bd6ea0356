//! Benchmarks of the suspension optimiser (issue 7) on the two-axle bogie
//! (models/bogie_two_axle.rail, 6 DOF, 12th-order first-order system), through the tape as
//! `rail optimize` runs it and as the generated model of rail-models: one objective evaluation
//! (h_max at 60 m/s; the robust penalty, which adds left/right vectors and the sensitivities;
//! the critical speed over 1..150 m/s) and a whole optimisation of the primary stiffnesses
//! kx1, ky1 in their declared bounds (8 starts). Lives in the tests crate, which has the
//! language, the derivation and the generated models at hand.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_runtime::Model;
use rail_runtime::optimize::{
    Goal, Objective, Problem, SearchOptions, Speeds, objective_value, optimize, relative_weights,
};
use rail_runtime::stability::CriticalOptions;
use rail_runtime::tape::TapeModel;

fn bogie() -> TapeModel {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/bogie_two_axle.rail");
    let ir = rail_dsl::load(&path).expect("the bogie loads").model;
    rail_codegen::tape_model(&ir).expect("the bogie compiles to a tape")
}

fn optimize_bench(c: &mut Criterion) {
    let model = bogie();
    let names = ["kx1", "ky1"];
    let drift: Vec<usize> = ["f11", "f22", "gamma"].iter().map(|n| model.param_index(n).unwrap()).collect();
    let critical =
        CriticalOptions { range: Some((1.0, 150.0)), samples: 30, rel_tol: 1e-6, ..CriticalOptions::default() };
    let objective = |goal| Objective {
        goal,
        speeds: Speeds::At(60.0),
        critical: critical.clone(),
        sensitivity: relative_weights(&model, &drift, 0.5),
    };
    let margin = objective(Goal::Margin);
    let robust = objective(Goal::Robust { reserve: -2.0, penalty: 100.0 });
    let crit = objective(Goal::CriticalSpeed);
    let mut m = model.clone();
    c.bench_function("objective_margin_bogie", |b| b.iter(|| objective_value(black_box(&mut m), &margin).unwrap()));
    c.bench_function("objective_robust_bogie", |b| b.iter(|| objective_value(black_box(&mut m), &robust).unwrap()));
    c.bench_function("objective_critical_speed_bogie", |b| {
        b.iter(|| objective_value(black_box(&mut m), &crit).unwrap())
    });

    let problem = Problem::new(&model, &names, &[], margin.clone()).unwrap();
    let opts = SearchOptions::default();
    let report = optimize(&model, &problem, &opts, &|| {}).unwrap();
    eprintln!(
        "bogie kx1, ky1 at 60 m/s: {} starts, {} evaluations, h_max {:.6} -> {:.6} 1/s, best {:?}",
        report.starts.len(),
        report.evaluations,
        report.initial.h_max,
        report.best.h_max,
        report.parameters.iter().map(|p| p.best).collect::<Vec<_>>()
    );
    // The generated bogie: same parameters (declaration order), bounds given as in the file.
    let generated = rail_models::bogie_two_axle::BogieTwoAxle::default();
    let mut g = generated.clone();
    c.bench_function("objective_margin_bogie_generated", |b| {
        b.iter(|| objective_value(black_box(&mut g), &margin).unwrap())
    });
    let bounds = [("kx1", (1.0e6, 5.0e7)), ("ky1", (5.0e5, 2.0e7))];
    let gproblem = Problem::new(&generated, &names, &bounds, margin.clone()).unwrap();
    let mut group = c.benchmark_group("optimize");
    group.sample_size(10);
    group.bench_function("optimize_bogie_margin_8_starts", |b| {
        b.iter(|| optimize(black_box(&model), &problem, &opts, &|| {}).unwrap())
    });
    group.bench_function("optimize_bogie_margin_8_starts_generated", |b| {
        b.iter(|| optimize(black_box(&generated), &gproblem, &opts, &|| {}).unwrap())
    });
    group.finish();
}

criterion_group!(benches, optimize_bench);
criterion_main!(benches);
