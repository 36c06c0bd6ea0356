//! Integration of the 17-DOF passenger car (`models/car_passenger.rail`) through the
//! interpreted tape: 10 s from y1 = 1 mm at rtol 1e-6 (atol 1e-9), DOPRI5 and Radau IIA, at the
//! model's default speed (40 m/s, below its linear critical speed 81.26 m/s). The scipy
//! counterpart is `bench/compare/integrate_scipy.py`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{Dopri5, Options, Output, Radau5};
use rail_runtime::tape::TapeModel;

fn car() -> TapeModel {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/car_passenger.rail");
    let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
    rail_codegen::tape_model(&loaded.model).expect("the car compiles to a tape")
}

fn start(model: &TapeModel) -> Vec<f64> {
    let mut x0 = vec![0.0; 2 * model.n_coords()];
    x0[model.coord_index("y1").expect("coordinate y1")] = 1e-3;
    x0
}

fn bench(c: &mut Criterion) {
    let model = car();
    let x0 = start(&model);
    let opts = Options { rtol: 1e-6, atol: 1e-9, ..Options::default() };
    let mut problem = FirstOrder::new(model);
    let d = Dopri5::new(opts.clone()).solve(&mut problem, 0.0, &x0, 10.0, Output::Steps, &mut []).unwrap();
    let r = Radau5::new(opts.clone()).solve(&mut problem, 0.0, &x0, 10.0, Output::Steps, &mut []).unwrap();
    eprintln!("car 10 s, rtol 1e-6: dopri5 {:?}", d.stats);
    eprintln!("car 10 s, rtol 1e-6: radau5 {:?}", r.stats);
    let mut g = c.benchmark_group("integrate_car_10s");
    g.sample_size(10);
    g.bench_function("dopri5", |b| {
        b.iter(|| {
            Dopri5::new(opts.clone()).solve(&mut problem, 0.0, black_box(&x0), 10.0, Output::Steps, &mut []).unwrap()
        })
    });
    g.bench_function("radau5", |b| {
        b.iter(|| {
            Radau5::new(opts.clone()).solve(&mut problem, 0.0, black_box(&x0), 10.0, Output::Steps, &mut []).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
