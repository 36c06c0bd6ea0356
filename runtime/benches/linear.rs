//! Benchmarks of the linear analyses on a 36th-order rail-like system: a chain of 9 identical
//! suspended wheelsets coupled by lateral and yaw springs and lateral dampers (the structure
//! of a train's running gear; identical subsystems are the hard case for the QR iteration).
//! Targets (issue 5): critical speed ≤ 5 ms, a 1000-point root locus ≤ 100 ms. The critical
//! speed uses the defaults (16-point scan with trend bisection, Brent to 1e-6 relative); the
//! locus tracks by prediction with eigenvectors only at ambiguous steps.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_runtime::LinearExt;
use rail_runtime::eigen::{Vectors, eig, eig_faer, first_order};
use rail_runtime::locus::{LocusOptions, root_locus};
use rail_runtime::model::Model;
use rail_runtime::reference::HandModel;
use rail_runtime::stability::{CriticalOptions, critical_speed, stability_margin};

fn car_like() -> HandModel {
    HandModel::wheelset_chain(9, false)
}

fn linear(c: &mut Criterion) {
    let mut model = car_like();
    model.set_speed(80.0);
    let a = first_order(&model.linear()).unwrap();
    c.bench_function("eig_values_36", |b| b.iter(|| eig(black_box(&a), Vectors::None).unwrap()));
    c.bench_function("eig_left_right_36", |b| b.iter(|| eig(black_box(&a), Vectors::LeftAndRight).unwrap()));
    // The same two through faer's evd_real (what eig used before our own QR, hqr).
    c.bench_function("eig_values_36_faer", |b| b.iter(|| eig_faer(black_box(&a), Vectors::None).unwrap()));
    c.bench_function("eig_left_right_36_faer", |b| b.iter(|| eig_faer(black_box(&a), Vectors::LeftAndRight).unwrap()));
    let mut ring = HandModel::wheelset_chain(9, true);
    ring.set_speed(120.0);
    let a_ring = first_order(&ring.linear()).unwrap();
    c.bench_function("eig_left_right_36_ring", |b| b.iter(|| eig(black_box(&a_ring), Vectors::LeftAndRight).unwrap()));
    c.bench_function("eig_left_right_36_ring_faer", |b| {
        b.iter(|| eig_faer(black_box(&a_ring), Vectors::LeftAndRight).unwrap())
    });
    c.bench_function("h_max_36", |b| b.iter(|| stability_margin(black_box(&model.linear())).unwrap()));
    let opts = CriticalOptions::default();
    c.bench_function("critical_speed_36", |b| b.iter(|| critical_speed(black_box(&mut model), &opts).unwrap()));
    let lopts = LocusOptions { range: None, points: 1000 };
    let mut group = c.benchmark_group("locus");
    group.sample_size(10);
    group.bench_function("locus_1000_36", |b| b.iter(|| root_locus(black_box(&mut model), &lopts).unwrap()));
    group.finish();
}

criterion_group!(benches, linear);
criterion_main!(benches);
