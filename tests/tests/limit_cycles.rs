//! Limit cycles, shooting, continuation and the speed ramp (`rail_runtime::periodic`) on a
//! system with closed-form cycles (the Hopf normal form) and on `models/wheelset_flange.rail`.

use std::f64::consts::PI;

use rail_models::wheelset_flange::WheelsetFlange;
use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{IntegrateError, Problem};
use rail_runtime::periodic::{
    ContinuationOptions, DetectOptions, Family, PeriodicError, RampOptions, ShootingOptions, continuation, detect,
    ramp, shoot,
};
use rail_runtime::stability::{CriticalOptions, critical_speed};

/// The Hopf normal form in Cartesian coordinates: with r² = x² + y²,
/// ẋ = g(r²) x − ω y, ẏ = ω x + g(r²) y, so that ṙ = r g(r²) and θ̇ = ω: every cycle is a circle
/// r = const with g(r²) = 0, period 2π/ω, and max |x| = max |y| = r on it. Its nontrivial Floquet
/// multiplier is exp(T d(r g(r²))/dr).
/// Supercritical g = μ − r²: r = sqrt(μ), d/dr(μ r − r³) = μ − 3r² = −2μ, multiplier exp(−2μT).
/// Subcritical g = μ + r² − r⁴: r² = (1 ± sqrt(1 + 4μ))/2 for −1/4 < μ < 0, the outer stable
/// and the inner unstable, meeting at the fold μ = −1/4, r² = 1/2.
#[derive(Clone, Debug)]
struct Hopf {
    mu: f64,
    omega: f64,
    subcritical: bool,
}

impl Problem for Hopf {
    fn dim(&self) -> usize {
        2
    }
    fn rhs_into(&mut self, _t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let g = if self.subcritical { self.mu + r2 - r2 * r2 } else { self.mu - r2 };
        xdot[0] = g * x[0] - self.omega * x[1];
        xdot[1] = self.omega * x[0] + g * x[1];
        Ok(())
    }
}

impl Family for Hopf {
    fn parameter(&self) -> f64 {
        self.mu
    }
    fn set_parameter(&mut self, value: f64) {
        self.mu = value;
    }
    fn n_amplitudes(&self) -> usize {
        2
    }
}

#[test]
fn hopf_cycle_by_integration_and_by_shooting() {
    // μ = 0.36, ω = π: r = 0.6, T = 2 s, nontrivial multiplier exp(−2 · 0.36 · 2) = 0.236928.
    let mut p = Hopf { mu: 0.36, omega: PI, subcritical: false };
    let opts = DetectOptions { t_transient: 10.0, t_max: 60.0, tol: 1e-8, ..DetectOptions::default() };
    let c = detect(&mut p, &[0.05, 0.0], &opts).unwrap();
    // Settled to 1e-8 per cycle with contraction 0.24 per cycle; integration at rtol 1e-9.
    assert!((c.amplitude[0] - 0.6).abs() < 1e-7, "{c:?}");
    assert!((c.period - 2.0).abs() < 1e-7, "{c:?}");
    let o = shoot(&mut p, &c.x_section, c.period, &ShootingOptions::default()).unwrap();
    // Newton to 1e-8 relative, the variational equations at rtol 1e-10.
    assert!((o.amplitude[0] - 0.6).abs() < 1e-8 && (o.amplitude[1] - 0.6).abs() < 1e-8, "{o:?}");
    assert!((o.period - 2.0).abs() < 1e-8, "{o:?}");
    let trivial = &o.multipliers[o.trivial];
    let other = &o.multipliers[1 - o.trivial];
    // Central-difference Jacobian and rtol 1e-10: 1e-7 on the multipliers.
    assert!((trivial.modulus - 1.0).abs() < 1e-7, "{o:?}");
    assert!((other.modulus - (-1.44_f64).exp()).abs() < 1e-7, "{o:?}");
    assert!(o.stable);
}

#[test]
fn subcritical_hopf_fold_is_the_nonlinear_critical_value() {
    // Start on the outer (stable) cycle at μ = −0.05: r² = (1 + sqrt(0.8))/2.
    let mut p = Hopf { mu: -0.05, omega: 2.0 * PI, subcritical: true };
    let r = ((1.0 + 0.8_f64.sqrt()) / 2.0).sqrt();
    let mut shooting = ShootingOptions { tol: 1e-7, ..ShootingOptions::default() };
    shooting.floquet.integrate.rtol = 1e-9;
    let start = shoot(&mut p, &[0.0, -r], 1.0, &shooting).unwrap();
    assert!(start.stable);
    let opts = ContinuationOptions { range: (-0.5, -0.02), shooting, max_points: 50, ..ContinuationOptions::default() };
    let d = continuation(&mut p, &start, &opts).unwrap();
    // One fold, at μ = −1/4 (closed form above); the parabola through three points of the
    // smooth branch λ(s) leaves an error third order in the step (≤ 0.1 scaled): 2e-3.
    assert_eq!(d.folds.len(), 1, "{d:#?}");
    assert!((d.folds[0] + 0.25).abs() < 2e-3, "{:?}", d.folds);
    assert!((d.nonlinear_critical.unwrap() + 0.25).abs() < 2e-3, "{:?}", d.nonlinear_critical);
    // Both branches: stable outside r² = 1/2, unstable inside (away from the fold itself,
    // where the multiplier passes 1).
    let (mut stable, mut unstable) = (0, 0);
    for pt in &d.points {
        let r2 = pt.amplitude[0].powi(2);
        if (r2 - 0.5).abs() > 0.05 {
            assert_eq!(pt.stable, r2 > 0.5, "{pt:?}");
            if pt.stable { stable += 1 } else { unstable += 1 }
        }
    }
    assert!(stable >= 2 && unstable >= 2, "{d:#?}");
}

/// The flange model at speed `v`, with its clearance δ.
fn flange(v: f64) -> (FirstOrder<WheelsetFlange>, f64) {
    let mut m = WheelsetFlange::default();
    m.set_speed(v);
    let delta = m.param(m.param_index("delta").unwrap());
    (FirstOrder::new(m), delta)
}

/// Seed eq. 6 for the equal-frequency suspended wheelset: V_cr = sqrt(τ d r0/γ) with
/// τ = 2 ky/m = 2000 s⁻², d = 0.75 m, r0 = 0.45 m, γ = 0.05: sqrt(13500) m/s. The dead band
/// exerts no force for |y| ≤ δ, so the linear matrices at y = 0 are those of
/// `wheelset_suspended`.
fn v_linear() -> f64 {
    13500.0_f64.sqrt()
}

#[test]
fn flange_limit_cycle_above_the_linear_critical_speed() {
    let (mut p, delta) = flange(130.0);
    let crit = critical_speed(p.model_mut(), &CriticalOptions { range: Some((100.0, 150.0)), ..Default::default() })
        .unwrap()
        .critical_speed
        .unwrap();
    // The scan's default relative tolerance is 1e-6.
    assert!((crit - v_linear()).abs() < 1e-6 * v_linear() * 2.0, "{crit}");

    // At 130 m/s (12 % above V_cr) from y = 2 mm: the oscillation grows until the flange bounds
    // it. The slowest transient is the cycle's own multiplier ≈ 0.19 per period, so a few
    // periods settle it.
    let opts = DetectOptions { t_transient: 3.0, t_max: 20.0, tol: 1e-7, ..DetectOptions::default() };
    let c = detect(&mut p, &[0.002, 0.0, 0.0, 0.0], &opts).unwrap();
    let o = shoot(&mut p, &c.x_section, c.period, &ShootingOptions::default()).unwrap();
    // Beyond the clearance, but a flange stiff against ky (k0 = 1e7 against 2 ky = 3e6 N/m)
    // lets it only a little further: between δ and 1.5 δ.
    assert!(c.amplitude[0] > delta && c.amplitude[0] < 1.5 * delta, "{c:?}");
    // Shooting and integration agree (issue 6): 1e-4 on the amplitudes, 1e-6 on the period
    // (detection settled to 1e-7 per cycle at rtol 1e-9; shooting to 1e-8).
    for i in 0..2 {
        assert!((o.amplitude[i] - c.amplitude[i]).abs() < 1e-4 * o.amplitude[i], "{c:?} {o:?}");
    }
    assert!((o.period - c.period).abs() < 1e-6 * o.period, "{c:?} {o:?}");
    // The hunting frequency stays near the linear one sqrt(τ)/2π = 7.12 Hz: 7.86 Hz at 130 m/s
    // (the flange adds stiffness during part of the cycle).
    let f = 1.0 / o.period;
    assert!(f > 7.1 && f < 8.5, "{f}");
    // Stable: the trivial multiplier is 1 (to the variational equations' accuracy across the
    // kink, 1e-5) and every other one well inside the unit circle.
    assert!((o.multipliers[o.trivial].modulus - 1.0).abs() < 1e-5, "{o:?}");
    assert!(o.stable && o.max_nontrivial_modulus < 0.5, "{o:?}");
}

#[test]
fn flange_model_has_no_cycle_below_the_linear_critical_speed() {
    // At 110 m/s, from y = 12 mm (1.5 δ, on the flange): the motion decays to rest. With the
    // clearance the model is linear for |y| ≤ δ and stable there below V_cr; the flange adds
    // lateral stiffness only, which does not make it hunt.
    let (mut p, _) = flange(110.0);
    let opts = DetectOptions { t_max: 30.0, rest: 1e-7, ..DetectOptions::default() };
    let err = detect(&mut p, &[0.012, 0.0, 0.0, 0.0], &opts).unwrap_err();
    assert!(matches!(err, PeriodicError::Decayed { parameter, .. } if parameter == 110.0), "{err}");
}

#[test]
fn flange_bifurcation_diagram_and_speed_ramp() {
    let (mut p, delta) = flange(130.0);
    let opts = DetectOptions { t_transient: 3.0, t_max: 20.0, ..DetectOptions::default() };
    let c = detect(&mut p, &[0.002, 0.0, 0.0, 0.0], &opts).unwrap();
    let start = shoot(&mut p, &c.x_section, c.period, &ShootingOptions::default()).unwrap();
    let copts = ContinuationOptions { range: (100.0, 140.0), max_points: 40, ..ContinuationOptions::default() };
    let d = continuation(&mut p, &start, &copts).unwrap();
    // Down from 130 m/s the amplitude falls towards δ as V → V_cr; at V_cr itself the branch
    // turns vertical: inside the dead band the model is linear and neutral there, so cycles
    // of every amplitude ≤ δ exist at V = V_cr exactly (multiplier 1, not stable), and the
    // branch ends at the Hopf point y = 0. No fold, no cycle below V_cr.
    assert!(d.folds.is_empty(), "{d:#?}");
    assert!(d.end.contains("Hopf point"), "{}", d.end);
    for pt in &d.points {
        assert!(pt.parameter > v_linear() - 1e-3, "{pt:?}");
        if pt.amplitude[0] > delta * 1.0001 {
            // On the flange part of the branch: above V_cr, and stable once clear of it (at
            // V_cr + 0.1 m/s the largest nontrivial multiplier is still near 1).
            assert!(pt.parameter > v_linear(), "{pt:?}");
            assert!(pt.stable || pt.parameter < v_linear() + 0.1, "{pt:?}");
        } else {
            // On the vertical segment: V_cr to 1e-6 relative (continuation tolerance 1e-8 on
            // the state, the linear part exact).
            assert!((pt.parameter - v_linear()).abs() < 1e-6 * v_linear(), "{pt:?}");
            assert!(pt.amplitude[0] <= delta * 1.0001, "{pt:?}");
        }
    }
    // Hence the nonlinear critical speed is the linear one (no subcritical hunting with linear
    // creep and a dead band): where the largest nontrivial multiplier reaches 1, interpolated
    // between the last stable point and the vertical segment: 1e-5 relative.
    let nl = d.nonlinear_critical.unwrap();
    assert!((nl - v_linear()).abs() < 1e-5 * v_linear(), "{nl}");
    assert!(p.parameter() == 130.0, "the speed is restored");

    // The speed ramp from 130 m/s down at 1 m/s²: the oscillation follows the branch down to
    // V_cr and then decays at a rate that grows with the distance below V_cr, so it dies (falls
    // to a tenth) a few m/s below V_cr: the ramp brackets the nonlinear critical speed from below.
    let r = ramp(&mut p, &c.x_section, &RampOptions { from: 130.0, to: 100.0, rate: 1.0, ..RampOptions::default() })
        .unwrap();
    let died = r.died_at.unwrap();
    assert!(died < v_linear() && died > v_linear() - 8.0, "died at {died}");
}
