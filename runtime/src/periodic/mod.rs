//! Limit cycles of autonomous systems `ẋ = f(x; λ)` and their dependence on a parameter λ (the
//! forward speed of a rail model): the nonlinear critical speed (seed
//! stability-of-locomotives-and-cars: hunting as a limit cycle, its amplitude and period).
//!
//! - [`detect`]: integration past the transient; the period from successive upward crossings
//!   of a Poincaré section `x_s = level`, the amplitude of each component as max |x_i| over a
//!   cycle (located at the zeros of ẋ_i on the dense output), converged when amplitude and
//!   period change by less than a relative tolerance from one cycle to the next.
//! - [`shoot`]: Newton's method on the periodic boundary-value problem: unknowns the state on
//!   the section and the period, residual `φ_T(x0) − x0`, phase condition `x0_s = level`
//!   (imposed by leaving x0_s out of the unknowns). The Jacobian is `[Φ − I | f(φ_T(x0))]`
//!   with Φ the monodromy matrix from the variational equations ([`crate::floquet::propagate`]:
//!   Φ integrated with the trajectory under the same error control, with a central-difference
//!   Jacobian of f). Finite differences of the flow were not used: each column would carry the
//!   integrator's error divided by the difference step (about rtol/h), which spoils both the
//!   Newton step and the Floquet multipliers at the same cost. The multipliers are the
//!   eigenvalues of Φ at the converged orbit; the trivial one (nearest 1, the flow direction)
//!   is set aside and the orbit is stable when all others lie inside the unit circle.
//! - [`continuation`]: pseudo-arclength continuation of the orbit in λ (Keller; Seydel,
//!   *Practical Bifurcation and Stability Analysis*, §4.5), so that folds — an unstable branch
//!   turning into a stable one — are passed; the bifurcation diagram (amplitude against λ,
//!   stable and unstable points), the folds (refined by a parabola through the three points
//!   around each), and the nonlinear critical speed: the lowest λ with a stable limit cycle.
//! - [`ramp`]: the speed-ramp method used in practice — integrate while λ decreases slowly and
//!   record where the oscillation dies — as a cross-check of the continuation.
//!
//! Every failure is a [`PeriodicError`] that says at which parameter value and why; integration
//! failures pass the integrator's error through.

mod continuation;
mod detect;
mod shooting;

pub use continuation::{BifurcationDiagram, BranchPoint, ContinuationOptions, continuation};
pub use detect::{DetectOptions, LimitCycle, RampOptions, RampResult, detect, ramp};
pub use shooting::{PeriodicOrbit, ShootingOptions, shoot};

use std::fmt;

use crate::first_order::FirstOrder;
use crate::floquet::FloquetError;
use crate::integrate::{Direction, Dopri5, Event, IntegrateError, Options, Output, Problem};
use crate::model::SecondOrder;

/// A one-parameter family of autonomous systems whose first components are "coordinates" with
/// an amplitude (for a rail model: the state `(q, q̇)`, the coordinates q, the speed V).
pub trait Family: Problem + Clone {
    /// Current value of the continuation parameter λ.
    fn parameter(&self) -> f64;
    fn set_parameter(&mut self, value: f64);
    /// Number of leading state components whose amplitudes are reported.
    fn n_amplitudes(&self) -> usize;
    /// Index of the state component equal to `d x_i/dt`, when there is one (the velocity of a
    /// second-order model). Without it the extremum events evaluate f on a copy of the system.
    fn derivative_index(&self, _i: usize) -> Option<usize> {
        None
    }
    /// Name of the parameter (for reports).
    fn parameter_name(&self) -> String {
        "lambda".into()
    }
    /// Unit of the parameter, SI (for reports; empty when dimensionless).
    fn parameter_unit(&self) -> String {
        String::new()
    }
}

/// The continuation parameter as reports and errors name it: `V` in `m/s`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ParameterLabel {
    pub name: String,
    pub unit: String,
}

impl ParameterLabel {
    /// The name and unit `p` gives its parameter (boxed, as [`PeriodicError`] holds it: two
    /// strings inline would make every `Result` of this module large).
    pub fn of<P: Family>(p: &P) -> Box<ParameterLabel> {
        Box::new(ParameterLabel { name: p.parameter_name(), unit: p.parameter_unit() })
    }

    /// `V = 100 m/s` (`mu = -0.1` without a unit, `parameter 100` without a name).
    pub fn at(&self, value: f64) -> String {
        match (self.name.is_empty(), self.unit.is_empty()) {
            (true, _) => format!("parameter {value}"),
            (false, true) => format!("{} = {value}", self.name),
            (false, false) => format!("{} = {value} {}", self.name, self.unit),
        }
    }
}

/// A second-order model in first-order form; λ is the forward speed, the amplitudes are those
/// of the coordinates q (state components 0..n, velocities n..2n).
impl<M: SecondOrder + Clone> Family for FirstOrder<M> {
    fn parameter(&self) -> f64 {
        self.model().speed()
    }
    fn set_parameter(&mut self, value: f64) {
        self.model_mut().set_speed(value);
    }
    fn n_amplitudes(&self) -> usize {
        self.model().n_coords()
    }
    fn derivative_index(&self, i: usize) -> Option<usize> {
        Some(self.model().n_coords() + i)
    }
    fn parameter_name(&self) -> String {
        match self.model().speed_index() {
            Some(i) => self.model().param_name(i).to_string(),
            None => "V".into(),
        }
    }
    fn parameter_unit(&self) -> String {
        match self.model().speed_index() {
            Some(i) => self.model().param_unit(i).to_string(),
            None => "m/s".into(),
        }
    }
}

/// Why a limit-cycle analysis failed. `parameter` is the value of the continuation parameter
/// where it happened, `label` its name and unit ([`ParameterLabel::of`] the system), so that
/// the message reads "at V = 100 m/s".
#[derive(Clone, Debug, PartialEq)]
pub enum PeriodicError {
    /// The integrator failed (its error names the time and the component).
    Integrate { parameter: f64, label: Box<ParameterLabel>, stage: &'static str, source: IntegrateError },
    /// The monodromy matrix or its eigenvalues could not be computed.
    Floquet { parameter: f64, label: Box<ParameterLabel>, source: FloquetError },
    /// The motion decayed to rest: the amplitude of a whole cycle fell below the rest level, or
    /// no section crossing happened and the state is at rest.
    Decayed { parameter: f64, label: Box<ParameterLabel>, t: f64, amplitude: f64 },
    /// No section crossing for a whole window while the motion is not at rest (a drift, or a
    /// section that the orbit does not cross).
    NoCrossing { parameter: f64, label: Box<ParameterLabel>, t: f64, component: String },
    /// Cycles were still changing at `t_max`.
    NotSettled { parameter: f64, label: Box<ParameterLabel>, t_max: f64, cycles: usize, relative_change: f64 },
    /// Newton's method did not reach the tolerance.
    NewtonNoConvergence { parameter: f64, label: Box<ParameterLabel>, iterations: usize, residual: f64, tolerance: f64 },
    /// The Newton matrix is singular (a multiplier 1 besides the trivial one: a bifurcation
    /// point, or a section the flow does not cross transversally).
    SingularJacobian { parameter: f64, label: Box<ParameterLabel>, iteration: usize },
    /// An unusable argument, said in words.
    BadInput(String),
}

impl fmt::Display for PeriodicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PeriodicError::Integrate { parameter, label, stage, source } => {
                write!(f, "at {}: integration failed ({stage}): {source}", label.at(*parameter))
            }
            PeriodicError::Floquet { parameter, label, source } => write!(f, "at {}: {source}", label.at(*parameter)),
            PeriodicError::Decayed { parameter, label, t, amplitude } => write!(
                f,
                "at {}: the motion decayed to rest by t = {t} s (cycle amplitude {amplitude:.3e}): no limit cycle from this start",
                label.at(*parameter)
            ),
            PeriodicError::NoCrossing { parameter, label, t, component } => write!(
                f,
                "at {}: `{component}` did not cross the section upward up to t = {t} s although the motion is not at rest",
                label.at(*parameter)
            ),
            PeriodicError::NotSettled { parameter, label, t_max, cycles, relative_change } => write!(
                f,
                "at {}: the oscillation did not settle by t_max = {t_max} s ({cycles} cycles, last relative change {relative_change:.3e}); raise t_max or loosen the tolerance",
                label.at(*parameter)
            ),
            PeriodicError::NewtonNoConvergence { parameter, label, iterations, residual, tolerance } => write!(
                f,
                "at {}: Newton's method did not converge in {iterations} iterations (residual {residual:.3e}, tolerance {tolerance:.3e})",
                label.at(*parameter)
            ),
            PeriodicError::SingularJacobian { parameter, label, iteration } => write!(
                f,
                "at {}: the shooting Jacobian is singular at Newton iteration {iteration} (a second multiplier at 1, or a section not crossed transversally)",
                label.at(*parameter)
            ),
            PeriodicError::BadInput(s) => f.write_str(s),
        }
    }
}
impl std::error::Error for PeriodicError {}

/// The relative change `|a − b| / max(|a|, |b|, floor)`.
fn relative_change(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(floor)
}

/// What [`integrate_measuring`] returns.
struct Measured {
    t_final: f64,
    x_final: Vec<f64>,
    /// max |x_i| over the run, for the amplitude components.
    amplitude: Vec<f64>,
    /// The run ended at an upward section crossing.
    crossed: bool,
}

/// Integrates from `(t0, x0)` up to `t_end`, stopping at the first upward crossing of
/// `x_section = level` when `section` is given; the amplitude of component i is the largest
/// |x_i| at the run's ends and at the zeros of ẋ_i located on the dense output (a smooth
/// maximum is a zero of the derivative, so the sampled steps do not clip it).
fn integrate_measuring<P: Family>(
    p: &mut P,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    section: Option<(usize, f64)>,
    opts: &Options,
) -> Result<Measured, IntegrateError> {
    let na = p.n_amplitudes();
    let mut events: Vec<Event<'_>> = Vec::with_capacity(na + 1);
    if let Some((s, level)) = section {
        events.push(Event::new(move |_, x: &[f64]| x[s] - level, Direction::Rising, true));
    }
    for i in 0..na {
        events.push(extremum_event(p, i));
    }
    let offset = usize::from(section.is_some());
    let sol = Dopri5::new(opts.clone()).solve(p, t0, x0, t_end, Output::Times(vec![]), &mut events)?;
    let mut amplitude: Vec<f64> = (0..na).map(|i| x0[i].abs().max(sol.x_final[i].abs())).collect();
    let mut crossed = false;
    for hit in &sol.events {
        if section.is_some() && hit.index == 0 {
            crossed = true;
        } else {
            let i = hit.index - offset;
            amplitude[i] = amplitude[i].max(hit.x[i].abs());
        }
    }
    Ok(Measured { t_final: sol.t_final, x_final: sol.x_final, amplitude, crossed })
}

/// The event `ẋ_i = 0` (either direction): from the state when it holds the derivative,
/// otherwise from f evaluated on a copy of the system.
fn extremum_event<'a, P: Family + 'a>(p: &P, i: usize) -> Event<'a> {
    match p.derivative_index(i) {
        Some(j) => Event::new(move |_, x: &[f64]| x[j], Direction::Either, false),
        None => {
            let mut copy = p.clone();
            let mut xdot = vec![0.0; p.dim()];
            // A failed evaluation gives NaN, which counts as no sign change.
            Event::new(
                move |t, x: &[f64]| if copy.rhs_into(t, x, &mut xdot).is_ok() { xdot[i] } else { f64::NAN },
                Direction::Either,
                false,
            )
        }
    }
}

/// Names of the amplitude components.
fn amplitude_names<P: Family>(p: &P) -> Vec<String> {
    (0..p.n_amplitudes()).map(|i| p.state_name(i)).collect()
}

#[cfg(test)]
pub(crate) mod hopf {
    //! The Hopf normal form in Cartesian coordinates, a system with closed-form limit cycles:
    //! with r² = x² + y², ẋ = g(r²) x − ω y, ẏ = ω x + g(r²) y, so ṙ = r g(r²), θ̇ = ω.
    //! Supercritical: g = μ − r², cycle r = sqrt(μ) for μ > 0, stable.
    //! Subcritical: g = μ + r² − r⁴, cycles r² = (1 ± sqrt(1 + 4μ))/2 for −1/4 < μ < 0 (the
    //! larger stable, the smaller unstable), a fold at μ = −1/4, r² = 1/2.
    //! Period 2π/ω in both; on the cycle x(t) = r cos(ωt + θ0), so max |x| = max |y| = r.
    //! The nontrivial Floquet multiplier is exp(T · d(r g)/dr) at the cycle: supercritical
    //! d/dr (μr − r³) = μ − 3r² = −2μ, so exp(−2μT).
    use super::Family;
    use crate::integrate::{IntegrateError, Problem};

    #[derive(Clone, Debug)]
    pub struct Hopf {
        pub mu: f64,
        pub omega: f64,
        pub subcritical: bool,
    }

    impl Hopf {
        pub fn g(&self, r2: f64) -> f64 {
            if self.subcritical { self.mu + r2 - r2 * r2 } else { self.mu - r2 }
        }
    }

    impl Problem for Hopf {
        fn dim(&self) -> usize {
            2
        }
        fn rhs_into(&mut self, _t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
            let g = self.g(x[0] * x[0] + x[1] * x[1]);
            xdot[0] = g * x[0] - self.omega * x[1];
            xdot[1] = self.omega * x[0] + g * x[1];
            Ok(())
        }
        fn state_name(&self, i: usize) -> String {
            ["x", "y"][i].into()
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
        fn parameter_name(&self) -> String {
            "mu".into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_parameter_with_its_unit() {
        let label = Box::new(ParameterLabel { name: "V".into(), unit: "m/s".into() });
        let err = PeriodicError::SingularJacobian { parameter: 100.0, label, iteration: 3 };
        assert_eq!(
            err.to_string(),
            "at V = 100 m/s: the shooting Jacobian is singular at Newton iteration 3 (a second multiplier at 1, or a section not crossed transversally)"
        );
        // Without a name (a hand-built error) it falls back to the bare value.
        assert_eq!(ParameterLabel::default().at(2.5), "parameter 2.5");
    }
}
