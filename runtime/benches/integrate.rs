//! The integrators on the suspended wheelset of seed 2 eq. 3 (the reference model's linear
//! matrices as `ẋ = A x`, 4 states): 1 s from y = 1 mm at rtol 1e-8, at V = 1 m/s (stiff:
//! creep damping ≈ 8000 1/s) and V = 30 m/s (non-stiff), DOPRI5 and Radau IIA.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_runtime::LinearExt;
use rail_runtime::integrate::{Dopri5, FnProblem, Options, Output, Radau5};
use rail_runtime::reference::HandModel;

/// Row-major first-order matrix A = [[0, I], [−M⁻¹C, −M⁻¹B]] of the wheelset at speed v.
fn first_order_matrix(v: f64) -> [f64; 16] {
    let lin = HandModel::suspended_wheelset().with("V", v).linear();
    let minv = lin.m.clone().try_inverse().expect("M is diagonal and positive");
    let (mc, mb) = (-&minv * &lin.c, -&minv * &lin.b);
    let mut a = [0.0; 16];
    a[2] = 1.0;
    a[4 + 3] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i) * 4 + j] = mc[(i, j)];
            a[(2 + i) * 4 + 2 + j] = mb[(i, j)];
        }
    }
    a
}

fn bench(c: &mut Criterion) {
    let opts = Options { rtol: 1e-8, atol: 1e-12, ..Options::default() };
    let x0 = [1e-3, 0.0, 0.0, 0.0];
    let mut g = c.benchmark_group("integrate_wheelset_1s");
    for v in [1.0, 30.0] {
        let a = first_order_matrix(v);
        let problem = || {
            FnProblem::new(&["y", "psi", "dy/dt", "dpsi/dt"], move |_t, x, d| {
                for i in 0..4 {
                    d[i] = (0..4).map(|j| a[i * 4 + j] * x[j]).sum();
                }
            })
        };
        g.bench_function(format!("dopri5_V{v}"), |b| {
            b.iter(|| {
                Dopri5::new(opts.clone())
                    .solve(&mut problem(), 0.0, black_box(&x0), 1.0, Output::Steps, &mut [])
                    .unwrap()
            })
        });
        g.bench_function(format!("radau5_V{v}"), |b| {
            b.iter(|| {
                Radau5::new(opts.clone())
                    .solve(&mut problem(), 0.0, black_box(&x0), 1.0, Output::Steps, &mut [])
                    .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
