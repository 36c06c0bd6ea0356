//! The evaluation functions allocate nothing (issue 4): `mass_into`, `forcing_into`, the
//! first-order right-hand side and the linear-matrix `*_into` calls, for generated models and
//! for the tape, after warm-up. Counted by dhat as this binary's global allocator (the
//! workspace forbids `unsafe`, so no hand-written counting allocator); everything runs in one
//! test because dhat allows one profiler per process and counts every thread.

use rail_runtime::first_order::FirstOrder;
use rail_runtime::{Linear, Model, SecondOrder};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

/// Buffers for one model, allocated before the counted window.
struct Buffers {
    x: Vec<f64>,
    xdot: Vec<f64>,
    m: Vec<f64>,
    h: Vec<f64>,
    lin: [Vec<f64>; 3],
}

impl Buffers {
    fn new(n: usize) -> Buffers {
        // A state of the size of hunting motion: mm and cm/s.
        let x = (0..2 * n).map(|i| 1e-3 * (1.0 + i as f64).sin()).collect();
        Buffers {
            x,
            xdot: vec![0.0; 2 * n],
            m: vec![0.0; n * n],
            h: vec![0.0; n],
            lin: [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]],
        }
    }
}

/// Every evaluation once, and a parameter change (which refreshes the prologue values and,
/// through `model_mut`, a cached constant mass matrix).
fn evaluate_all<M: SecondOrder + Linear>(rhs: &mut FirstOrder<M>, b: &mut Buffers, round: usize) {
    let n = rhs.model().n_coords();
    let t = 0.1 * round as f64;
    let (q, qd) = b.x.split_at(n);
    rhs.model().mass_into(t, q, &mut b.m);
    rhs.model().forcing_into(t, q, qd, &mut b.h);
    rhs.rhs_into(t, &b.x, &mut b.xdot).expect("the bundled models have a regular mass matrix");
    let [lm, lb, lc] = &mut b.lin;
    rhs.model().linear_into(lm, lb, lc);
    for p in 0..rhs.model().n_params() {
        rhs.model().linear_param_derivative_into(p, lm, lb, lc);
    }
    if let Some(v) = rhs.model().speed_index() {
        let speed = 30.0 + round as f64;
        rhs.model_mut().set_param(v, speed);
    }
}

fn tape(name: &str) -> rail_runtime::tape::TapeModel {
    let path = rail_tests::repo_root().join(format!("models/{name}.rail"));
    let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
    rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{name}: {d:?}"))
}

#[test]
fn evaluation_does_not_allocate() {
    // Models and buffers first: deriving and compiling allocate, of course.
    let mut gen_wheelset = FirstOrder::new(rail_models::wheelset_suspended::WheelsetSuspended::default());
    let mut gen_car = FirstOrder::new(rail_models::car_passenger::CarPassenger::default());
    let mut tape_wheelset = FirstOrder::new(tape("wheelset_suspended"));
    let mut tape_car = FirstOrder::new(tape("car_passenger"));
    let mut bufs: Vec<Buffers> = [2, 17, 2, 17].into_iter().map(Buffers::new).collect();
    assert_eq!((gen_car.model().n_coords(), tape_car.model().n_coords()), (17, 17));

    let _profiler = dhat::Profiler::builder().testing().build();
    // The counter counts: one small vector is one block.
    let control = dhat::HeapStats::get();
    let v = std::hint::black_box(vec![0u8; 16]);
    drop(v);
    assert_eq!(dhat::HeapStats::get().total_blocks - control.total_blocks, 1);
    let mut run = |round: usize, bufs: &mut [Buffers]| {
        evaluate_all(&mut gen_wheelset, &mut bufs[0], round);
        evaluate_all(&mut gen_car, &mut bufs[1], round);
        evaluate_all(&mut tape_wheelset, &mut bufs[2], round);
        evaluate_all(&mut tape_car, &mut bufs[3], round);
    };
    // Warm-up: one round (nothing is allocated lazily, but this is what "after warm-up" means).
    run(0, &mut bufs);
    let before = dhat::HeapStats::get();
    for round in 1..4 {
        run(round, &mut bufs);
    }
    let after = dhat::HeapStats::get();
    // Counts, not sizes: a single allocation anywhere in the evaluation fails the test.
    assert_eq!(after.total_blocks - before.total_blocks, 0, "allocations during evaluation: {before:?} -> {after:?}");
    assert_eq!(after.total_bytes, before.total_bytes);
    // The evaluations did run and wrote finite values.
    assert!(bufs.iter().all(|b| b.xdot.iter().chain(&b.h).all(|v| v.is_finite())));
    assert!(bufs.iter().all(|b| b.xdot.iter().any(|v| *v != 0.0)));
}
