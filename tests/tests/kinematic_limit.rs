//! The free wheelset in the kinematic limit (issue 6 tests): as the creep coefficient grows the
//! creepages are driven to zero, ẏ = V ψ and ψ̇ = −V γ y/(d r0) (Klingel's kinematic
//! equations), whose first integral is I = y² + (d r0/γ) ψ² (d/dt I = 2 y V ψ − 2 y V ψ = 0).
//! The nonlinear derived equations (through the tape and the first-order form) integrated by
//! the stiff Radau IIA method, whose step is not limited by the creep damping f/(m V).
//!
//! Away from the limit the free wheelset's kinematic mode grows at a rate σ ∝ 1/f (creep
//! forces are needed to accelerate the inertia), so I drifts by about 2σt; the test checks the
//! 1e-6 bar at large f and that the drift indeed falls like 1/f — a test that could fail both
//! ways (a wrong creep term gives a drift that does not scale, or an O(1) one).

use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{Options, Output, Radau5};

/// Relative change of I over ten Klingel periods at creep coefficient `f`.
fn drift(f: f64) -> f64 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_free.rail");
    let loaded = rail_dsl::load(&path).unwrap_or_else(|r| panic!("{}", r.render()));
    let mut tape = rail_codegen::tape_model(&loaded.model).unwrap_or_else(|d| panic!("{d:?}"));
    tape.set_param_by_name("f", f).unwrap();
    let p = |n: &str| tape.param(tape.param_index(n).unwrap());
    let (d, r0, gamma, v) = (p("d"), p("r0"), p("gamma"), tape.speed());
    let ratio = d * r0 / gamma;
    // Klingel: wavelength 2π sqrt(d r0/γ), period wavelength / V.
    let period = 2.0 * std::f64::consts::PI * ratio.sqrt() / v;
    // Start on the kinematic motion: y = 2 mm, ψ = 0, ẏ = Vψ = 0, ψ̇ = −Vγy/(d r0).
    let (y0, psi0) = (2e-3, 0.0);
    let x0 = [y0, psi0, 0.0, -v * gamma * y0 / (d * r0)];
    let first_integral = |x: &[f64]| x[0] * x[0] + ratio * x[1] * x[1];
    let mut problem = FirstOrder::new(tape);
    let opts = Options { rtol: 1e-10, atol: 1e-14, ..Options::default() };
    let sol = Radau5::new(opts).solve(&mut problem, 0.0, &x0, 10.0 * period, Output::Times(vec![]), &mut []).unwrap();
    (first_integral(&sol.x_final) - first_integral(&x0)).abs() / first_integral(&x0)
}

#[test]
fn free_wheelset_conserves_the_kinematic_first_integral_at_large_creep() {
    let (d12, d14) = (drift(1e12), drift(1e14));
    // The bar: conserved to 1e-6 over ten periods in the kinematic limit.
    assert!(d14 < 1e-6, "drift at f = 1e14 N: {d14:e}");
    // σ ∝ 1/f: a hundred times the creep coefficient, a hundredth of the drift. Within 5 %:
    // the next term of σ is O(1/f²), and the integration error, ~1e-9 at rtol 1e-10, is 0.3 %
    // of the 3e-7 drift at 1e14 N; measured 100.0.
    let scaling = d12 / d14;
    eprintln!("first-integral drift over 10 periods: {d12:e} at f = 1e12 N, {d14:e} at 1e14 N");
    assert!((95.0..105.0).contains(&scaling), "drift {d12:e} at 1e12 N, {d14:e} at 1e14 N: ratio {scaling}");
}
