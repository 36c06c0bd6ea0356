//! Order reduction by elimination of the fast-damping solutions (seed
//! stability-of-locomotives-and-cars: a car with double suspension, 32nd → 4th order, 3 % in
//! frequency and 5 % in limit-cycle amplitude), on the 17-DOF passenger car (order 34).

use rail_codegen::mechanics::nonlinear::scalar_nonlinearities;
use rail_runtime::chebyshev::{LimitCycleOptions, equivalent_system, limit_cycles};
use rail_runtime::eigen::{Vectors, eig, first_order};
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{Dopri5, Options, Output, Problem};
use rail_runtime::reduce::{ModalBasis, Reduced, modal_basis};
use rail_runtime::{LinearExt, Model};

use rail_tests::load_tape as load;

#[test]
fn reduced_linear_roots_are_the_kept_roots() {
    // Wᵀ A V restricted to the kept invariant subspace has exactly the kept roots.
    for (file, speed) in
        [("models/car_passenger.rail", 40.0), ("models/car_passenger.rail", 90.0), ("models/bogie_two_axle.rail", 60.0)]
    {
        let (_, mut tape) = load(file);
        tape.set_speed(speed);
        let lin = tape.linear();
        let a = first_order(&lin).unwrap();
        let scale = a.norm();
        for keep in [2, 4, 8] {
            let basis = modal_basis(&lin, keep).unwrap();
            let reduced = eig(&basis.reduced_matrix(&a), Vectors::None).unwrap();
            for k in &basis.kept {
                let nearest = reduced.values.iter().map(|r| (r - k).norm()).fold(f64::INFINITY, f64::min);
                // 1e-9 relative to ‖A‖: rounding of the order-34 decomposition and the projection.
                assert!(nearest < 1e-9 * scale, "{file} at {speed}, keep {keep}: {k} missing ({nearest:e})");
            }
            // The kept roots are the ones nearest the imaginary axis.
            let worst_kept = basis.kept.iter().map(|l| l.re).fold(f64::INFINITY, f64::min);
            assert!(basis.dropped.iter().all(|l| l.re <= worst_kept), "{file}: {:?}", basis.dropped);
        }
    }
}

/// Peak |q_coord| and mean period (upward zero crossings) over the last `window` s of a run of
/// `p` from `x0` for `t_end` s; `coord_of` reads the coordinate from the problem's state.
fn cycle<P: Problem>(p: &mut P, x0: &[f64], t_end: f64, window: f64, coord_of: &dyn Fn(&[f64]) -> f64) -> (f64, f64) {
    let dt = 1e-3;
    let t0 = t_end - window;
    let times: Vec<f64> = (0..=((window / dt).round() as usize)).map(|k| (t0 + k as f64 * dt).min(t_end)).collect();
    let opts = Options { rtol: 1e-7, atol: 1e-10, ..Options::default() };
    let sol = Dopri5::new(opts).solve(p, 0.0, x0, t_end, Output::Times(times), &mut []).unwrap();
    let y: Vec<f64> = sol.x.iter().map(|x| coord_of(x)).collect();
    let peak = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let ups: Vec<f64> = (1..y.len())
        .filter(|&k| y[k - 1] < 0.0 && y[k] >= 0.0)
        .map(|k| sol.t[k - 1] + dt * y[k - 1] / (y[k - 1] - y[k]))
        .collect();
    assert!(ups.len() >= 3, "no oscillation in the last {window} s: peak {peak}");
    (peak, (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64)
}

/// The car with a flange on every wheelset (`tests/fixtures/models/cheb_car_flange.rail`) at
/// 90 m/s, 11 % above its linear critical speed: the full order-34 model against order 4.
/// Measured (rtol 1e-7): full y1 peak 10.467 mm at 4.3261 Hz; algebraic Chebyshev cycle
/// 10.224 mm (2.3 %), 4.3131 Hz; reduced on the modes of the linear system 11.093 mm (6.0 %),
/// 4.4109 Hz (2.0 %); reduced on the modes of the Chebyshev-equivalent system at the algebraic
/// cycle (the seed's order: linearise by Chebyshev, then reduce) 10.479 mm (0.11 %),
/// 4.3226 Hz (0.08 %). The seed's 3 % / 5 % holds for the latter; the linear-basis reduction
/// keeps 3 % in frequency but misses 5 % in amplitude, so it is asserted at 7 %.
#[test]
fn reduced_car_with_flanges_keeps_the_limit_cycle() {
    let (ir, mut tape) = load("tests/fixtures/models/cheb_car_flange.rail");
    let speed = 90.0;
    tape.set_speed(speed);
    let n = tape.n_coords();
    assert_eq!(2 * n, 34);
    let y1 = tape.coord_index("y1").unwrap();
    let lin = tape.linear();
    let mut x0 = vec![0.0; 2 * n];
    x0[y1] = 0.002;
    let (t_end, window) = (40.0, 4.0);
    let mut full = FirstOrder::new(tape.clone());
    let (peak_full, period_full) = cycle(&mut full, &x0, t_end, window, &|x| x[y1]);

    // Chebyshev: the equivalent system at the algebraic cycle.
    let params: Vec<f64> = (0..tape.n_params()).map(|i| tape.param(i)).collect();
    let nls = scalar_nonlinearities(&ir).at(&params);
    assert_eq!(nls.len(), 4);
    let opts = LimitCycleOptions { coord: y1, range: (1e-4, 0.1), points: 30, ..Default::default() };
    let cycles = limit_cycles(&lin, &nls, &opts).unwrap();
    let cheb = cycles.iter().find(|c| c.stable).expect("a stable Chebyshev cycle").clone();
    let eq = equivalent_system(&lin, &nls, &cheb.state.slopes);

    let reduced_run = |basis: ModalBasis| {
        let mut red = Reduced::new(FirstOrder::new(tape.clone()), basis.clone()).unwrap();
        let z0 = basis.project(&x0);
        let b = basis.clone();
        cycle(&mut red, &z0, t_end, window, &move |z| {
            let mut x = vec![0.0; 2 * b.n];
            b.expand_into(z, &mut x);
            x[y1]
        })
    };
    let (peak_lin4, period_lin4) = reduced_run(modal_basis(&lin, 4).unwrap());
    let (peak_eq4, period_eq4) = reduced_run(modal_basis(&eq, 4).unwrap());
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    eprintln!(
        "car with flanges at {speed} m/s: full y1 peak {peak_full:.6} m, {:.4} Hz; Chebyshev A = {:.6} m, {:.4} Hz; \
         reduced (linear basis, 4): {peak_lin4:.6} m, {:.4} Hz; reduced (Chebyshev basis, 4): {peak_eq4:.6} m, {:.4} Hz",
        1.0 / period_full,
        cheb.state.amplitude,
        cheb.frequency_hz,
        1.0 / period_lin4,
        1.0 / period_eq4
    );
    eprintln!(
        "errors: Chebyshev amplitude {:.2} %; reduced linear basis {:.2} % amplitude, {:.2} % frequency; Chebyshev basis {:.2} %, {:.2} %",
        100.0 * rel(cheb.state.amplitude, peak_full),
        100.0 * rel(peak_lin4, peak_full),
        100.0 * rel(period_full, period_lin4),
        100.0 * rel(peak_eq4, peak_full),
        100.0 * rel(period_full, period_eq4)
    );
    // Seed: "3 % for frequency and 5 % for limiting cycle amplitudes" (32nd → 4th order).
    assert!(rel(period_full, period_eq4) < 0.03 && rel(peak_eq4, peak_full) < 0.05);
    assert!(rel(period_full, period_lin4) < 0.03 && rel(peak_lin4, peak_full) < 0.07);
    // The algebraic amplitude on the car: "the error does not exceed 7 %".
    assert!(rel(cheb.state.amplitude, peak_full) < 0.07);
    assert!(peak_full > 0.008, "the cycle reaches the flanges: {peak_full}");
}
