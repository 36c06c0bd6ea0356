//! Limit cycles found by integration, and the speed-ramp method.

use serde::Serialize;

use super::{Family, Measured, ParameterLabel, PeriodicError, amplitude_names, integrate_measuring, relative_change};
use crate::integrate::{Direction, Dopri5, Event, IntegrateError, Options, Output, Problem};

/// How [`detect`] integrates and when it calls a cycle settled.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectOptions {
    /// State component of the Poincaré section (crossed upward), e.g. a lateral displacement.
    pub section: usize,
    /// The section's level (0: the undisturbed motion).
    pub level: f64,
    /// Integrate this long (s) before watching cycles.
    pub t_transient: f64,
    /// Give up at this time (s).
    pub t_max: f64,
    /// Settled when amplitudes and period change by less than this (relative) between two
    /// consecutive cycles.
    pub tol: f64,
    /// A cycle whose largest amplitude is below this (SI) counts as rest.
    pub rest: f64,
    /// Error control of the integration.
    pub integrate: Options,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            section: 0,
            level: 0.0,
            t_transient: 0.0,
            t_max: 100.0,
            tol: 1e-6,
            rest: 1e-9,
            integrate: Options { rtol: 1e-9, atol: 1e-12, ..Options::default() },
        }
    }
}

/// A limit cycle as integration found it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LimitCycle {
    /// The parameter λ (speed, m/s, for a model).
    pub parameter: f64,
    /// Names of the amplitude components, in state order.
    pub names: Vec<String>,
    /// max |x_i| over the last cycle (SI).
    pub amplitude: Vec<f64>,
    /// Time between the last two upward section crossings, s.
    pub period: f64,
    /// The state at the last section crossing (a point on the cycle).
    pub x_section: Vec<f64>,
    /// Time of that crossing, s.
    pub t_section: f64,
    /// Whole cycles watched.
    pub cycles: usize,
    /// The largest relative change of amplitude or period between the last two cycles.
    pub relative_change: f64,
}

/// Integrates from `x0` past the transient and watches cycles between upward crossings of the
/// section until two consecutive ones agree to `opts.tol` (see the module docs of
/// [`crate::periodic`]). Errors: [`PeriodicError::Decayed`] when the motion comes to rest,
/// [`PeriodicError::NotSettled`] at `t_max`, [`PeriodicError::NoCrossing`] when a window of
/// `t_max − t_transient` passes without a crossing.
pub fn detect<P: Family>(p: &mut P, x0: &[f64], opts: &DetectOptions) -> Result<LimitCycle, PeriodicError> {
    let lambda = p.parameter();
    let label = ParameterLabel::of(p);
    check(p, x0, opts.section)?;
    if !(opts.t_transient >= 0.0 && opts.t_max > opts.t_transient && opts.t_max.is_finite()) {
        return Err(PeriodicError::BadInput(format!(
            "need 0 ≤ t_transient < t_max, got {} and {}",
            opts.t_transient, opts.t_max
        )));
    }
    let fail = |stage| {
        let label = label.clone();
        move |source| PeriodicError::Integrate { parameter: lambda, label, stage, source }
    };
    let (mut t, mut x) = (0.0, x0.to_vec());
    if opts.t_transient > 0.0 {
        let sol = Dopri5::new(opts.integrate.clone())
            .solve(p, 0.0, &x, opts.t_transient, Output::Times(vec![]), &mut [])
            .map_err(fail("transient"))?;
        (t, x) = (sol.t_final, sol.x_final);
    }
    let section = Some((opts.section, opts.level));
    // Up to the first crossing: not a whole cycle.
    let first = integrate_measuring(p, t, &x, opts.t_max, section, &opts.integrate).map_err(fail("first crossing"))?;
    no_crossing(p, &first, lambda, opts)?;
    (t, x) = (first.t_final, first.x_final);
    let mut previous: Option<(f64, Vec<f64>)> = None;
    let mut cycles = 0;
    let mut change = f64::INFINITY;
    while t < opts.t_max {
        // On the section exactly: the located crossing may sit an ulp below the level, which
        // would count as a new upward crossing at once.
        x[opts.section] = opts.level;
        let m = integrate_measuring(p, t, &x, opts.t_max, section, &opts.integrate).map_err(fail("cycle"))?;
        if !m.crossed {
            // t_max inside a cycle: at rest, or still changing.
            no_crossing(p, &m, lambda, opts).or_else(|e| match e {
                PeriodicError::NoCrossing { .. } => Ok(()),
                e => Err(e),
            })?;
            break;
        }
        let peak = m.amplitude.iter().fold(0.0_f64, |a, b| a.max(*b));
        if peak < opts.rest {
            return Err(PeriodicError::Decayed { parameter: lambda, label, t: m.t_final, amplitude: peak });
        }
        let period = m.t_final - t;
        cycles += 1;
        if let Some((t_old, a_old)) = &previous {
            // Changes relative to the cycle's largest amplitude: a component that hardly moves
            // must not keep the test from passing on rounding.
            change = relative_change(period, *t_old, 0.0);
            for (a, b) in m.amplitude.iter().zip(a_old) {
                change = change.max((a - b).abs() / peak);
            }
            if change <= opts.tol {
                return Ok(LimitCycle {
                    parameter: lambda,
                    names: amplitude_names(p),
                    amplitude: m.amplitude,
                    period,
                    x_section: m.x_final,
                    t_section: m.t_final,
                    cycles,
                    relative_change: change,
                });
            }
        }
        previous = Some((period, m.amplitude));
        (t, x) = (m.t_final, m.x_final);
    }
    Err(PeriodicError::NotSettled { parameter: lambda, label, t_max: opts.t_max, cycles, relative_change: change })
}

/// The run reached t_max without crossing: at rest (decayed) or not.
fn no_crossing<P: Family>(p: &P, m: &Measured, lambda: f64, opts: &DetectOptions) -> Result<(), PeriodicError> {
    if m.crossed {
        return Ok(());
    }
    let at_rest = m.x_final.iter().all(|v| v.abs() < opts.rest);
    if at_rest {
        let amplitude = m.x_final.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        return Err(PeriodicError::Decayed {
            parameter: lambda,
            label: ParameterLabel::of(p),
            t: m.t_final,
            amplitude,
        });
    }
    Err(PeriodicError::NoCrossing {
        parameter: lambda,
        label: ParameterLabel::of(p),
        t: m.t_final,
        component: p.state_name(opts.section),
    })
}

fn check<P: Family>(p: &P, x0: &[f64], section: usize) -> Result<(), PeriodicError> {
    if x0.len() != p.dim() {
        return Err(PeriodicError::BadInput(format!(
            "the initial state has {} components, the system {}",
            x0.len(),
            p.dim()
        )));
    }
    if section >= p.dim() {
        return Err(PeriodicError::BadInput(format!(
            "section component {section} out of range (the state has {} components)",
            p.dim()
        )));
    }
    Ok(())
}

/// How [`ramp`] lowers the parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct RampOptions {
    /// λ at t = 0 (where the oscillation exists).
    pub from: f64,
    /// λ at the end of the run (below the expected critical value).
    pub to: f64,
    /// |dλ/dt| (m/s² for a speed): slow against the decay of the cycle's transients.
    pub rate: f64,
    /// Amplitude component watched (a coordinate).
    pub component: usize,
    /// The oscillation has died when an extremum of the component falls below this fraction
    /// of the largest extremum seen so far.
    pub die_fraction: f64,
    pub integrate: Options,
}

impl Default for RampOptions {
    fn default() -> Self {
        RampOptions {
            from: 0.0,
            to: 0.0,
            rate: 1.0,
            component: 0,
            die_fraction: 0.1,
            integrate: Options { rtol: 1e-7, atol: 1e-10, ..Options::default() },
        }
    }
}

/// What the speed ramp saw.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RampResult {
    /// λ where the oscillation died (`None`: still oscillating at `to`).
    pub died_at: Option<f64>,
    /// (λ, |x_component|) at every extremum, in time order.
    pub extrema: Vec<(f64, f64)>,
}

/// The system with its parameter swept linearly in time, λ(t) = from − rate·t (or + when
/// `to > from`).
struct Ramped<'a, P> {
    inner: &'a mut P,
    from: f64,
    slope: f64,
}

impl<P: Family> Problem for Ramped<'_, P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
        self.inner.set_parameter(self.from + self.slope * t);
        self.inner.rhs_into(t, x, xdot)
    }
    fn state_name(&self, i: usize) -> String {
        self.inner.state_name(i)
    }
}

/// The speed-ramp method: integrates from `x0` (on or near the cycle at `from`) while λ moves
/// linearly to `to` at `rate`, and reports λ at the first extremum below `die_fraction` times
/// the largest one seen. The answer lags the true loss of the cycle by the time the decay takes
/// (smaller for slower ramps), so it is an estimate from the side of the ramp. The system's
/// parameter is restored afterwards.
pub fn ramp<P: Family>(p: &mut P, x0: &[f64], opts: &RampOptions) -> Result<RampResult, PeriodicError> {
    check(p, x0, 0)?;
    let i = opts.component;
    if i >= p.n_amplitudes() {
        return Err(PeriodicError::BadInput(format!("ramp component {i} is not an amplitude component")));
    }
    if !(opts.rate > 0.0
        && opts.rate.is_finite()
        && opts.from.is_finite()
        && opts.to.is_finite()
        && opts.from != opts.to)
    {
        return Err(PeriodicError::BadInput(format!(
            "a ramp needs rate > 0 and from ≠ to, got rate {}, {} .. {}",
            opts.rate, opts.from, opts.to
        )));
    }
    let saved = p.parameter();
    let label = ParameterLabel::of(p);
    let slope = if opts.to < opts.from { -opts.rate } else { opts.rate };
    let t_end = (opts.to - opts.from) / slope;
    let event = match p.derivative_index(i) {
        Some(j) => Event::new(move |_, x: &[f64]| x[j], Direction::Either, false),
        None => {
            // The derivative of a component that is not a velocity: f at λ(t) on a copy.
            let mut copy = p.clone();
            let (from, mut xdot) = (opts.from, vec![0.0; p.dim()]);
            Event::new(
                move |t, x: &[f64]| {
                    copy.set_parameter(from + slope * t);
                    if copy.rhs_into(t, x, &mut xdot).is_ok() { xdot[i] } else { f64::NAN }
                },
                Direction::Either,
                false,
            )
        }
    };
    let mut events = [event];
    let mut ramped = Ramped { inner: &mut *p, from: opts.from, slope };
    let sol =
        Dopri5::new(opts.integrate.clone()).solve(&mut ramped, 0.0, x0, t_end, Output::Times(vec![]), &mut events);
    p.set_parameter(saved);
    let sol =
        sol.map_err(|source| PeriodicError::Integrate { parameter: opts.from, label, stage: "speed ramp", source })?;
    let extrema: Vec<(f64, f64)> = sol.events.iter().map(|h| (opts.from + slope * h.t, h.x[i].abs())).collect();
    let mut largest = 0.0_f64;
    let mut died_at = None;
    for &(lambda, a) in &extrema {
        largest = largest.max(a);
        if a < opts.die_fraction * largest {
            died_at = Some(lambda);
            break;
        }
    }
    Ok(RampResult { died_at, extrema })
}

#[cfg(test)]
mod tests {
    use super::super::hopf::Hopf;
    use super::*;

    #[test]
    fn hopf_cycle_by_integration() {
        // Supercritical, μ = 0.25, ω = 2π: r = sqrt(μ) = 0.5, T = 2π/ω = 1 s. The radial
        // transient decays like exp(−2μ t) = exp(−t/2); from r = 0.1 the cycle is reached to
        // 1e-6 after about 30 s.
        let mut p = Hopf { mu: 0.25, omega: 2.0 * std::f64::consts::PI, subcritical: false };
        let opts = DetectOptions { t_transient: 20.0, t_max: 60.0, tol: 1e-7, ..DetectOptions::default() };
        let c = detect(&mut p, &[0.1, 0.0], &opts).unwrap();
        // Converged to 1e-7 per cycle with a contraction exp(−2μT) = 0.61 per cycle: the
        // remaining distance is about 1e-7/(1 − 0.61) ≈ 3e-7, the integration 1e-9.
        assert!((c.amplitude[0] - 0.5).abs() < 2e-6, "{c:?}");
        assert!((c.amplitude[1] - 0.5).abs() < 2e-6, "{c:?}");
        assert!((c.period - 1.0).abs() < 1e-7, "{c:?}");
        assert_eq!(c.names, ["x", "y"]);
    }

    #[test]
    fn decay_is_an_error() {
        // μ = −0.5: the origin is stable, r(t) = r0 exp(−0.5 t) and faster: rest (1e-9) by t ≈ 40.
        let mut p = Hopf { mu: -0.5, omega: 2.0 * std::f64::consts::PI, subcritical: false };
        let opts = DetectOptions { t_max: 80.0, ..DetectOptions::default() };
        let err = detect(&mut p, &[0.1, 0.0], &opts).unwrap_err();
        assert!(matches!(err, PeriodicError::Decayed { .. }), "{err}");
        // Hopf names its parameter `mu` and gives no unit (dimensionless).
        assert!(err.to_string().starts_with("at mu = -0.5: the motion decayed to rest by t = "), "{err}");
    }

    #[test]
    fn not_settled_names_the_time() {
        let mut p = Hopf { mu: 0.01, omega: 2.0 * std::f64::consts::PI, subcritical: false };
        // Contraction exp(−0.02) per cycle: 5 s is far too short to settle to 1e-6.
        let opts = DetectOptions { t_max: 5.0, ..DetectOptions::default() };
        let err = detect(&mut p, &[0.01, 0.0], &opts).unwrap_err();
        assert!(matches!(err, PeriodicError::NotSettled { t_max, .. } if t_max == 5.0), "{err}");
    }

    /// ẋ = x², blowing up at t = 1/x0: no cycle, and the integrator's failure must come
    /// through as it is.
    #[derive(Clone, Debug)]
    struct Blowup;
    impl Problem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs_into(&mut self, _t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
            xdot[0] = x[0] * x[0];
            Ok(())
        }
    }
    impl Family for Blowup {
        fn parameter(&self) -> f64 {
            7.0
        }
        fn set_parameter(&mut self, _: f64) {}
        fn n_amplitudes(&self) -> usize {
            1
        }
    }

    #[test]
    fn integration_failure_passes_through() {
        // x(t) = 1/(1 − t) from x0 = 1: infinite at t = 1 s, inside the 2 s transient.
        let opts = DetectOptions { t_transient: 2.0, t_max: 4.0, ..DetectOptions::default() };
        let err = detect(&mut Blowup, &[1.0], &opts).unwrap_err();
        match &err {
            PeriodicError::Integrate { parameter, stage, source, .. } => {
                assert_eq!((*parameter, *stage), (7.0, "transient"));
                let t = match source {
                    IntegrateError::StepSizeUnderflow { t, .. } | IntegrateError::NonFinite { t, .. } => *t,
                    e => panic!("unexpected integrator error {e}"),
                };
                // The blow-up time, to the resolution the step-size control leaves near it.
                assert!((t - 1.0).abs() < 1e-3, "{err}");
            }
            e => panic!("expected an integration error, got {e}"),
        }
        assert!(err.to_string().contains("integration failed (transient)"), "{err}");
    }

    #[test]
    fn ramp_loses_the_subcritical_cycle_below_the_fold() {
        // Subcritical form, stable cycle r² = (1 + sqrt(1 + 4μ))/2, lost at the fold μ = −1/4.
        // Ramping μ down from −0.1 at 0.002 per s: the cycle follows until μ = −0.25, then r
        // collapses within a few time units (ṙ ≈ r(μ + r² − r⁴) < −0.05 r near r² = 1/2). So the
        // oscillation dies a little below −0.25, and above −0.4.
        let mut p = Hopf { mu: -0.1, omega: 2.0 * std::f64::consts::PI, subcritical: true };
        let r = ((1.0 + (1.0_f64 - 0.4).sqrt()) / 2.0).sqrt();
        let opts = RampOptions { from: -0.1, to: -0.4, rate: 0.002, ..RampOptions::default() };
        let res = ramp(&mut p, &[r, 0.0], &opts).unwrap();
        let died = res.died_at.unwrap();
        assert!(died < -0.25 && died > -0.4, "died at {died}");
        assert_eq!(p.mu, -0.1);
    }
}
