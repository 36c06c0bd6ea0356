//! DOPRI5 and Radau IIA against closed-form solutions: order of convergence, energy of an
//! undamped oscillator, dense output and event location, a stiff linear system, and the
//! errors (step-size underflow, non-finite state) that name the time and the coordinate.

use rail_runtime::integrate::{Direction, Dopri5, Event, FnProblem, IntegrateError, Options, Output, Radau5};

/// `ẋ = A x`, A = [[−1, 2], [−2, −1]] (eigenvalues −1 ± 2i):
/// x(t) = e^{−t} (cos 2t · x₁ + sin 2t · x₂, −sin 2t · x₁ + cos 2t · x₂).
fn spiral() -> FnProblem<impl FnMut(f64, &[f64], &mut [f64])> {
    FnProblem::new(&["u", "w"], |_t, x, d| {
        d[0] = -x[0] + 2.0 * x[1];
        d[1] = -2.0 * x[0] - x[1];
    })
}

fn spiral_exact(t: f64, x0: [f64; 2]) -> [f64; 2] {
    let (c, s, e) = ((2.0 * t).cos(), (2.0 * t).sin(), (-t).exp());
    [e * (c * x0[0] + s * x0[1]), e * (-s * x0[0] + c * x0[1])]
}

#[test]
fn dopri5_converges_at_order_five() {
    let x0 = [1.0, 0.5];
    let exact = spiral_exact(1.0, x0);
    let err = |h: f64| {
        let opts = Options { h0: Some(h), fixed: true, ..Options::default() };
        let sol = Dopri5::new(opts).solve(&mut spiral(), 0.0, &x0, 1.0, Output::Steps, &mut []).unwrap();
        (sol.x_final[0] - exact[0]).hypot(sol.x_final[1] - exact[1])
    };
    let (e1, e2, e3) = (err(0.1), err(0.05), err(0.025));
    // Global error C h⁵: halving h divides it by 2⁵ = 32, log₂ of the ratio → 5. At |λ| h ≤ 0.22
    // the next term of the error expansion is a few per cent of the leading one, so ±0.3 in the
    // exponent; the errors (1e-8 .. 1e-11) are far above rounding (1e-16 per step).
    for (a, b) in [(e1, e2), (e2, e3)] {
        let order = (a / b).log2();
        assert!((order - 5.0).abs() < 0.3, "observed order {order} (errors {e1:e}, {e2:e}, {e3:e})");
    }
}

#[test]
fn undamped_oscillator_keeps_its_energy_over_100_periods() {
    // ẍ = −ω² x, ω = 2π (period 1 s); E = (ẋ² + ω² x²)/2 is constant.
    let w = 2.0 * std::f64::consts::PI;
    let mut p = FnProblem::new(&["x", "v"], move |_t, x, d| {
        d[0] = x[1];
        d[1] = -w * w * x[0];
    });
    let energy = |x: &[f64]| 0.5 * (x[1] * x[1] + w * w * x[0] * x[0]);
    let x0 = [1.0, 0.0];
    let opts = Options { rtol: 1e-10, atol: 1e-12, ..Options::default() };
    let sol = Dopri5::new(opts).solve(&mut p, 0.0, &x0, 100.0, Output::Steps, &mut []).unwrap();
    let drift = sol.x.iter().map(|x| (energy(x) / energy(&x0) - 1.0).abs()).fold(0.0, f64::max);
    // DOPRI5 is not symplectic: the energy error grows linearly, about rtol per period times
    // the steps per period (~30 at this tolerance), so 100 periods at rtol 1e-10 drift by
    // ≲ 1e-7; a tolerance error of 10× would break the bound.
    assert!(drift < 1e-7, "relative energy drift {drift:e} over {} steps", sol.stats.steps);
    // And the phase: x(100) = cos(200π) = 1.
    assert!((sol.x_final[0] - 1.0).abs() < 1e-7, "x(100) = {}", sol.x_final[0]);
}

/// x = sin ωt, ω = 3: `ẋ = v`, `v̇ = −ω² x`, x(0) = 0, v(0) = ω; zeros at kπ/ω.
fn sine() -> FnProblem<impl FnMut(f64, &[f64], &mut [f64])> {
    FnProblem::new(&["x", "v"], |_t, x, d| {
        d[0] = x[1];
        d[1] = -9.0 * x[0];
    })
}

#[test]
fn dense_output_and_events_on_a_harmonic_oscillator() {
    let w = 3.0;
    let pi = std::f64::consts::PI;
    let opts = Options { rtol: 1e-12, atol: 1e-12, ..Options::default() };
    let times: Vec<f64> = (0..=200).map(|k| k as f64 * 0.05).collect();
    let mut events = [
        Event::new(|_t, x: &[f64]| x[0], Direction::Either, false),
        Event::new(|_t, x: &[f64]| x[0], Direction::Rising, false),
    ];
    let sol = Dopri5::new(opts.clone())
        .solve(&mut sine(), 0.0, &[0.0, w], 10.0, Output::Times(times.clone()), &mut events)
        .unwrap();
    assert_eq!(sol.t, times);
    for (t, x) in sol.t.iter().zip(&sol.x) {
        // The continuous extension is of order 4 and the steps at rtol 1e-12 are short, so its
        // error stays within a few times the tolerance on an amplitude-1 solution: 1e-9.
        assert!((x[0] - (w * t).sin()).abs() < 1e-9, "x({t}) = {}", x[0]);
    }
    // Zeros at kπ/3 ≤ 10: k = 1..9 (t = 0 is the start, not a crossing). Rising: even k.
    let either: Vec<f64> = sol.events.iter().filter(|e| e.index == 0).map(|e| e.t).collect();
    let rising: Vec<f64> = sol.events.iter().filter(|e| e.index == 1).map(|e| e.t).collect();
    assert_eq!(either.len(), 9);
    assert_eq!(rising.len(), 4);
    for (k, t) in either.iter().enumerate() {
        // Root found to a few ulps of t on the dense output, whose error is ≲ 1e-11 here.
        assert!((t - (k + 1) as f64 * pi / w).abs() < 1e-9, "zero {k}: {t}");
    }
    for (k, t) in rising.iter().enumerate() {
        assert!((t - 2.0 * (k + 1) as f64 * pi / w).abs() < 1e-9, "rising zero {k}: {t}");
    }
    // A terminal falling zero stops the run at π/ω with x = 0, v = −ω.
    let mut stop = [Event::new(|_t, x: &[f64]| x[0], Direction::Falling, true)];
    for radau in [false, true] {
        let sol = if radau {
            Radau5::new(opts.clone()).solve(&mut sine(), 0.0, &[0.0, w], 10.0, Output::Steps, &mut stop)
        } else {
            Dopri5::new(opts.clone()).solve(&mut sine(), 0.0, &[0.0, w], 10.0, Output::Steps, &mut stop)
        }
        .unwrap();
        // Radau's collocation polynomial is of order 3 at interior points (superconvergent only
        // at the step ends), so the located time is good to ~1e-9 rather than 1e-11.
        assert!((sol.t_final - pi / w).abs() < 1e-8, "radau {radau}: stopped at {}", sol.t_final);
        assert!((sol.x_final[1] + w).abs() < 1e-7, "radau {radau}: v = {}", sol.x_final[1]);
        assert_eq!(*sol.t.last().unwrap(), sol.t_final);
    }
}

#[test]
fn radau_takes_far_fewer_steps_on_a_stiff_system() {
    // u̇ = −u, ẇ = −1e4 w + u: eigenvalues −1 and −1e4. With u(0) = 1, w(0) = 0:
    // u = e^{−t}, w = c (e^{−t} − e^{−1e4 t}), c = 1/(1e4 − 1).
    let stiff = || {
        FnProblem::new(&["u", "w"], |_t, x, d| {
            d[0] = -x[0];
            d[1] = -1e4 * x[1] + x[0];
        })
    };
    let opts = Options { rtol: 1e-6, atol: 1e-10, ..Options::default() };
    let t_end = 10.0;
    let d = Dopri5::new(opts.clone()).solve(&mut stiff(), 0.0, &[1.0, 0.0], t_end, Output::Steps, &mut []).unwrap();
    let r = Radau5::new(opts).solve(&mut stiff(), 0.0, &[1.0, 0.0], t_end, Output::Steps, &mut []).unwrap();
    let c = 1.0 / (1e4 - 1.0);
    let exact = [(-t_end).exp(), c * (-t_end).exp()];
    for (name, sol) in [("dopri5", &d), ("radau5", &r)] {
        // Both must be right, not only fast: global error within 100× the local tolerance
        // rtol·|u| + atol (u(10) = 4.5e-5).
        for (i, e) in exact.iter().enumerate() {
            let bound = 100.0 * (1e-6 * e.abs() + 1e-10);
            assert!((sol.x_final[i] - e).abs() < bound, "{name}: x[{i}] = {}", sol.x_final[i]);
        }
    }
    // DOPRI5's stability boundary on the negative real axis is |λh| ≈ 3.3, so it needs ≥ 1e4·10/3.3
    // ≈ 3e4 steps whatever the tolerance; Radau IIA is L-stable and follows the slow mode only.
    println!("stiff linear: radau {:?}, dopri5 {:?}", r.stats, d.stats);
    assert!(d.stats.steps > 25_000, "dopri5 took {} steps", d.stats.steps);
    assert!(r.stats.steps * 100 < d.stats.steps, "radau {:?} vs dopri5 {:?}", r.stats, d.stats);
}

#[test]
fn blow_up_is_a_step_size_underflow_at_the_singularity() {
    // u̇ = u², u(0) = 1: u = 1/(1 − t), infinite at t = 1.
    let blow = || FnProblem::new(&["u"], |_t, x, d| d[0] = x[0] * x[0]);
    for radau in [false, true] {
        let opts = Options::default();
        let err = if radau {
            Radau5::new(opts).solve(&mut blow(), 0.0, &[1.0], 2.0, Output::Steps, &mut [])
        } else {
            Dopri5::new(opts).solve(&mut blow(), 0.0, &[1.0], 2.0, Output::Steps, &mut [])
        }
        .unwrap_err();
        match &err {
            // The step shrinks with the distance to the pole; the run stops within 1e-3 of it.
            IntegrateError::StepSizeUnderflow { t, coord, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "radau {radau}: {err}");
                assert_eq!(coord, "u");
            }
            other => panic!("radau {radau}: expected a step size underflow, got {other}"),
        }
        let msg = err.to_string();
        assert!(
            msg.starts_with("step size underflow at t = 0.99") || msg.starts_with("step size underflow at t = 1"),
            "{msg}"
        );
        assert!(msg.contains("coordinate `u`"), "{msg}");
    }
}

#[test]
fn a_nan_right_hand_side_is_an_error_naming_time_and_coordinate() {
    // ẏ = √(1 − t) is NaN past t = 1: the first stage beyond it must stop the run.
    let mut p = FnProblem::new(&["x", "y"], |t, _x, d| {
        d[0] = 1.0;
        d[1] = (1.0 - t).sqrt();
    });
    let err = Dopri5::new(Options::default()).solve(&mut p, 0.0, &[0.0, 0.0], 2.0, Output::Steps, &mut []).unwrap_err();
    match &err {
        IntegrateError::NonFinite { t, coord } => {
            assert!(*t > 1.0 && *t < 2.0, "{err}");
            assert_eq!(coord, "y");
        }
        other => panic!("expected a non-finite state, got {other}"),
    }
    assert!(err.to_string().contains("non-finite state at t = 1"), "{err}");
    // A NaN initial state is refused at t0.
    let err = Dopri5::new(Options::default())
        .solve(&mut spiral(), 0.5, &[0.0, f64::NAN], 1.0, Output::Steps, &mut [])
        .unwrap_err();
    assert_eq!(err, IntegrateError::NonFinite { t: 0.5, coord: "w".into() });
}

#[test]
fn radau_matches_the_spiral_to_tolerance() {
    let x0 = [1.0, 0.5];
    let opts = Options { rtol: 1e-9, atol: 1e-12, ..Options::default() };
    let times: Vec<f64> = (0..=20).map(|k| k as f64 * 0.25).collect();
    let sol = Radau5::new(opts).solve(&mut spiral(), 0.0, &x0, 5.0, Output::Times(times), &mut []).unwrap();
    for (t, x) in sol.t.iter().zip(&sol.x) {
        let e = spiral_exact(*t, x0);
        // Interior points come from the order-3 collocation polynomial; 1e-7 absolute on an
        // amplitude ≤ 1 solution at rtol 1e-9 leaves room for that and the global accumulation.
        assert!((x[0] - e[0]).abs() < 1e-7 && (x[1] - e[1]).abs() < 1e-7, "t = {t}: {x:?} vs {e:?}");
    }
}
