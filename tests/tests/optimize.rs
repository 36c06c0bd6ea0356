//! Suspension optimisation (issue 7) on the generated wheelset of rail-models and on the tape:
//! the optimum of one stiffness agrees with a dense grid, multi-start finds the better of two
//! basins of h_max(kx, ky) that a single local search misses, the robust penalty trades
//! margin for a smaller sensitivity S while keeping the reserve, and both backends agree.
//!
//! The model (models/wheelset_suspended.rail, seed wheelset-lyapunov-stability eq. 3):
//! `m ÿ + 2f(ẏ/V − ψ) + 2ky y = 0`, `J ψ̈ + 2fd(dψ̇/V + γy/r0) + 2kx b² ψ = 0`, with the
//! file's defaults (ky = 1.5 MN/m, kx = 0.8 MN/m) and its bounds 0.1..10 MN/m on both.

use rail_models::wheelset_suspended::WheelsetSuspended;
use rail_runtime::Model;
use rail_runtime::optimize::{
    Goal, Objective, OptimizeReport, Problem, SearchOptions, SensitivitySpec, Speeds, optimize, relative_weights,
};
use rail_runtime::stability::{CriticalOptions, stability_margin_of};

const BOUNDS: (f64, f64) = (1.0e5, 1.0e7);
const SPEED: f64 = 60.0;

fn margin_problem(model: &WheelsetSuspended, names: &[&str]) -> Problem {
    let params: Vec<usize> = names.iter().map(|n| model.param_index(n).unwrap()).collect();
    let o = Objective::margin(model, Speeds::At(SPEED), &params, CriticalOptions::default());
    let overrides: Vec<(&str, (f64, f64))> = names.iter().map(|n| (*n, BOUNDS)).collect();
    Problem::new(model, names, &overrides, o).unwrap()
}

fn run(model: &WheelsetSuspended, problem: &Problem, opts: &SearchOptions) -> OptimizeReport {
    optimize(model, problem, opts, &|| {}).unwrap()
}

#[test]
fn one_stiffness_agrees_with_a_dense_grid_within_the_grid_step() {
    // h_max(kx) at 60 m/s has one interior minimum, where the two root pairs exchange the lead
    // (a kink). Grid: 801 log-spaced points over 0.1..10 MN/m, ratio step 10^(2/800) ≈ 0.58 %.
    let w = WheelsetSuspended::default();
    let kx = w.param_index("kx").unwrap();
    let n = 801;
    let ratio = (BOUNDS.1 / BOUNDS.0).powf(1.0 / (n - 1) as f64);
    let mut grid_best = (f64::INFINITY, 0.0);
    let mut m = w.clone();
    m.set_speed(SPEED);
    for k in 0..n {
        let v = BOUNDS.0 * ratio.powi(k);
        m.set_param(kx, v);
        let h = stability_margin_of(&m).unwrap();
        if h < grid_best.0 {
            grid_best = (h, v);
        }
    }
    let r = run(&w, &margin_problem(&w, &["kx"]), &SearchOptions { starts: 3, ..SearchOptions::default() });
    let found = r.parameters[0].best;
    assert!(found / grid_best.1 < ratio && grid_best.1 / found < ratio, "found {found}, grid {}", grid_best.1);
    // The search may only do better than the grid, never worse (it can land between nodes).
    assert!(r.best.h_max <= grid_best.0 + 1e-12, "{} vs grid {}", r.best.h_max, grid_best.0);
    assert!(grid_best.1 > 1.1 * BOUNDS.0 && grid_best.1 < BOUNDS.1 / 1.1, "the optimum is interior");
}

#[test]
fn multi_start_finds_the_better_basin_that_one_local_search_misses() {
    // h_max(kx, ky) at 60 m/s has two basins whose floors run into the box's faces: one ends
    // at (kx ≈ 1.52 MN/m, ky = 10 MN/m), h ≈ −66.14/s, the other at (kx = 10 MN/m,
    // ky ≈ 2.96 MN/m), h ≈ −66.57/s (found by a 41 × 41 grid below and by the searches).
    let w = WheelsetSuspended::default();
    let (ikx, iky) = (w.param_index("kx").unwrap(), w.param_index("ky").unwrap());
    let problem = margin_problem(&w, &["kx", "ky"]);
    // Independent oracle: a coarse log grid (ratio step 12 %) puts the best node at the
    // kx = 10 MN/m face with ky near 3 MN/m.
    let n = 41;
    let ratio = (BOUNDS.1 / BOUNDS.0).powf(1.0 / (n - 1) as f64);
    let mut grid_best = (f64::INFINITY, 0.0, 0.0);
    let mut m = w.clone();
    m.set_speed(SPEED);
    for i in 0..n {
        for j in 0..n {
            let (kx, ky) = (BOUNDS.0 * ratio.powi(i), BOUNDS.0 * ratio.powi(j));
            m.set_param(ikx, kx);
            m.set_param(iky, ky);
            let h = stability_margin_of(&m).unwrap();
            if h < grid_best.0 {
                grid_best = (h, kx, ky);
            }
        }
    }
    assert!((grid_best.1 / BOUNDS.1 - 1.0).abs() < 1e-9 && (grid_best.2 / 3.0e6 - 1.0).abs() < 0.15, "{grid_best:?}");

    // One local search from the design as given (kx = 0.8, ky = 1.5 MN/m) ends in the other
    // basin, at the ky = 10 MN/m face.
    let single = run(&w, &problem, &SearchOptions { starts: 1, ..SearchOptions::default() });
    let [kx1, ky1] = [single.parameters[0].best, single.parameters[1].best];
    assert!((ky1 / BOUNDS.1 - 1.0).abs() < 1e-6 && (kx1 / 1.52e6 - 1.0).abs() < 0.02, "{kx1}, {ky1}");
    // Six starts reach the better basin.
    let multi = run(&w, &problem, &SearchOptions { starts: 6, ..SearchOptions::default() });
    let [kx6, ky6] = [multi.parameters[0].best, multi.parameters[1].best];
    assert!((kx6 / BOUNDS.1 - 1.0).abs() < 1e-6 && (ky6 / 2.96e6 - 1.0).abs() < 0.02, "{kx6}, {ky6}");
    assert!(multi.best.h_max <= grid_best.0 + 1e-9, "{} vs grid {}", multi.best.h_max, grid_best.0);
    // The two floors differ by 0.43/s; both searches converge to 1e-9 relative in value.
    assert!(single.best.h_max - multi.best.h_max > 0.3, "{} vs {}", single.best.h_max, multi.best.h_max);
    assert_eq!(multi.starts[0], single.starts[0], "start 0 is the same local search");
}

#[test]
fn robust_design_is_less_sensitive_and_keeps_the_reserve() {
    // F = K (h_max − ξ)² + S(α), S over the near-critical roots of the creep coefficient and
    // the conicity (the parameters that drift in service, seed stability-of-locomotives),
    // weighted by their nominal values. ξ = −20/s lies well above the plain optimum's −66/s,
    // so the robust design gives up margin down to ξ for a smaller S.
    let w = WheelsetSuspended::default();
    let drift: Vec<usize> = ["f", "gamma"].iter().map(|n| w.param_index(n).unwrap()).collect();
    let sensitivity: SensitivitySpec = relative_weights(&w, &drift, 0.5);
    let names = ["kx", "ky"];
    let overrides = [("kx", BOUNDS), ("ky", BOUNDS)];
    let objective = |goal| Objective {
        goal,
        speeds: Speeds::At(SPEED),
        critical: CriticalOptions::default(),
        sensitivity: sensitivity.clone(),
    };
    let opts = SearchOptions { starts: 4, max_evaluations: 250, ..SearchOptions::default() };
    let plain = run(&w, &Problem::new(&w, &names, &overrides, objective(Goal::Margin)).unwrap(), &opts);
    let (reserve, penalty) = (-20.0, 100.0);
    let robust =
        run(&w, &Problem::new(&w, &names, &overrides, objective(Goal::Robust { reserve, penalty })).unwrap(), &opts);
    assert!(
        robust.best.sensitivity < 0.5 * plain.best.sensitivity,
        "S robust {} vs plain {}",
        robust.best.sensitivity,
        plain.best.sensitivity
    );
    // At the minimum of F, ∂F/∂h = 0 along the trade-off: h − ξ = −(dS/dh)/(2K). S changes
    // by about 1/s per 1/s of h here, so h sits about 1/(2·100) = 0.005/s above ξ; 0.05/s is
    // ten times that.
    assert!(robust.best.h_max <= reserve + 0.05, "h_max {} vs ξ {reserve}", robust.best.h_max);
    assert!(robust.best.h_max >= reserve - 0.5, "the penalty keeps h_max near ξ: {}", robust.best.h_max);
    assert_eq!(robust.best.value, penalty * (robust.best.h_max - reserve).powi(2) + robust.best.sensitivity);
}

#[test]
fn tape_and_generated_model_give_the_same_optimum() {
    // The tape evaluates the same schedule as the generated code (bit for bit, see
    // generated_backends.rs); the search is deterministic, so the results agree exactly —
    // allow 1e-12 relative in case the two ever differ in the last bits of a matrix entry.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_suspended.rail");
    let ir = rail_dsl::load(&path).unwrap().model;
    let tape = rail_codegen::tape_model(&ir).unwrap();
    let kx = tape.param_index("kx").unwrap();
    assert_eq!(tape.param_bounds(kx), Some(BOUNDS), "bounds from `in 0.1 MN/m .. 10 MN/m`");
    let o = Objective::margin(&tape, Speeds::At(SPEED), &[kx], CriticalOptions::default());
    // No overrides: the tape's bounds come from the model file.
    let on_tape =
        optimize(&tape, &Problem::new(&tape, &["kx"], &[], o).unwrap(), &SearchOptions::default(), &|| {}).unwrap();
    let w = WheelsetSuspended::default();
    let generated = run(&w, &margin_problem(&w, &["kx"]), &SearchOptions::default());
    let (a, b) = (on_tape.parameters[0].best, generated.parameters[0].best);
    assert!((a - b).abs() <= 1e-12 * b, "{a} vs {b}");
    assert!((on_tape.best.h_max - generated.best.h_max).abs() <= 1e-12 * generated.best.h_max.abs());
}
