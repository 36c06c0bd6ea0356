//! Integration of `ẋ = f(t, x)`: the problem ([`Problem`], with [`FirstOrder`] as the adapter for
//! every [`SecondOrder`](crate::SecondOrder) model), the methods ([`Dopri5`], explicit 5(4) with
//! dense output; [`Radau5`], implicit and L-stable for stiff models), and what a run returns
//! ([`Solution`]: samples, located events, counts).
//!
//! After a successful run every stored state is finite and every accepted step met
//! `‖err‖ ≤ 1` in the weighted RMS norm `sqrt(mean((errᵢ / (atol + rtol·max(|xᵢ|, |x̃ᵢ|)))²))`
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4). A failure is an [`IntegrateError`] that
//! names the time and the coordinate; no NaN is ever returned as a result.

mod dopri5;
mod events;
mod plot;
mod radau5;

pub use dopri5::Dopri5;
pub use events::{Direction, Event, EventHit};
pub use radau5::Radau5;

use crate::first_order::{FirstOrder, SingularMass};
use crate::model::SecondOrder;

/// The initial-value problem `ẋ = f(t, x)`.
pub trait Problem {
    /// Length of the state x.
    fn dim(&self) -> usize;
    /// Writes f(t, x) into `xdot` (length [`Problem::dim`]); must not allocate.
    fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError>;
    /// Name of state component `i` for error messages.
    fn state_name(&self, i: usize) -> String {
        format!("x[{i}]")
    }
}

/// Any second-order model: state `(q, q̇)`, component names `q` and `dq/dt`.
impl<M: SecondOrder> Problem for FirstOrder<M> {
    fn dim(&self) -> usize {
        FirstOrder::dim(self)
    }
    fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
        FirstOrder::rhs_into(self, t, x, xdot).map_err(IntegrateError::SingularMass)
    }
    fn state_name(&self, i: usize) -> String {
        let n = self.model().n_coords();
        if i < n { self.model().coord_name(i).to_string() } else { format!("d{}/dt", self.model().coord_name(i - n)) }
    }
}

/// A problem given by a closure `f(t, x, ẋ)` and component names (tests, small systems).
pub struct FnProblem<F> {
    names: Vec<String>,
    f: F,
}

impl<F> std::fmt::Debug for FnProblem<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnProblem").field("names", &self.names).finish_non_exhaustive()
    }
}

impl<F: FnMut(f64, &[f64], &mut [f64])> FnProblem<F> {
    pub fn new(names: &[&str], f: F) -> FnProblem<F> {
        FnProblem { names: names.iter().map(|s| s.to_string()).collect(), f }
    }
}

impl<F: FnMut(f64, &[f64], &mut [f64])> Problem for FnProblem<F> {
    fn dim(&self) -> usize {
        self.names.len()
    }
    fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
        (self.f)(t, x, xdot);
        Ok(())
    }
    fn state_name(&self, i: usize) -> String {
        self.names[i].clone()
    }
}

/// Why an integration stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrateError {
    /// The step size fell below the rounding level of t, `h < 16 ε |t|` (or `h_min`).
    StepSizeUnderflow { t: f64, h: f64, coord: String },
    /// The right-hand side or the state became NaN or infinite.
    NonFinite { t: f64, coord: String },
    /// The model's mass matrix could not be factored.
    SingularMass(SingularMass),
    /// `max_steps` accepted and rejected steps were taken before reaching the end.
    TooManySteps { t: f64, steps: usize },
    /// The options or the initial state were unusable.
    BadInput(String),
}

impl std::fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntegrateError::StepSizeUnderflow { t, h, coord } => {
                write!(f, "step size underflow at t = {t} s (h = {h:e} s), largest error in coordinate `{coord}`")
            }
            IntegrateError::NonFinite { t, coord } => write!(f, "non-finite state at t = {t} s in `{coord}`"),
            IntegrateError::SingularMass(e) => write!(f, "{e}"),
            IntegrateError::TooManySteps { t, steps } => {
                write!(f, "gave up after {steps} steps at t = {t} s (raise max_steps or loosen the tolerance)")
            }
            IntegrateError::BadInput(s) => write!(f, "{s}"),
        }
    }
}
impl std::error::Error for IntegrateError {}

/// Error control and limits shared by the methods.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component (in the component's SI unit).
    pub atol: f64,
    /// Initial step; `None` picks one from f(t0, x0) (Hairer's `hinit`).
    pub h0: Option<f64>,
    /// Largest step (default: the whole interval).
    pub h_max: Option<f64>,
    /// Take fixed steps of `h0` with no error control (convergence studies only).
    pub fixed: bool,
    /// Limit on accepted plus rejected steps.
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options { rtol: 1e-6, atol: 1e-9, h0: None, h_max: None, fixed: false, max_steps: 1_000_000 }
    }
}

impl Options {
    fn check(&self, t0: f64, t_end: f64) -> Result<(), IntegrateError> {
        let bad = |s: String| Err(IntegrateError::BadInput(s));
        if !(self.rtol > 0.0 && self.rtol.is_finite() && self.atol >= 0.0 && self.atol.is_finite()) {
            return bad(format!("need rtol > 0 and atol ≥ 0, got rtol = {}, atol = {}", self.rtol, self.atol));
        }
        if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
            return bad(format!("need finite t0 < t_end, got {t0} .. {t_end}"));
        }
        if self.fixed && !self.h0.is_some_and(|h| h > 0.0) {
            return bad("fixed steps need h0 > 0".into());
        }
        Ok(())
    }
}

/// Which states a run stores.
#[derive(Clone, Debug, PartialEq)]
pub enum Output {
    /// The state after every accepted step (and the initial state).
    Steps,
    /// The state at these times (ascending, within [t0, t_end]), from the dense output.
    Times(Vec<f64>),
}

/// Work counts of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    pub steps: usize,
    pub rejected: usize,
    /// Evaluations of f (Jacobian columns included).
    pub evaluations: usize,
    pub jacobians: usize,
    pub factorizations: usize,
}

/// The result of a run: the stored samples `x[k]` at `t[k]`, the events in time order, the
/// final time (t_end unless a terminal event stopped the run) and the counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub events: Vec<EventHit>,
    pub t_final: f64,
    pub x_final: Vec<f64>,
    pub stats: Stats,
}

impl Solution {
    /// SVG of the components `which` of the samples against time, labelled by `names`.
    pub fn to_svg(&self, which: &[usize], names: &[String], title: &str) -> Result<String, IntegrateError> {
        plot::svg(self, which, names, title)
    }
}

/// The weighted RMS norm of `e` with scale `atol + rtol·max(|a|, |b|)`, and the component
/// with the largest weighted entry.
fn error_norm(e: &[f64], a: &[f64], b: &[f64], opts: &Options) -> (f64, usize) {
    let (mut sum, mut worst, mut big) = (0.0, 0, -1.0);
    for i in 0..e.len() {
        let w = e[i] / (opts.atol + opts.rtol * a[i].abs().max(b[i].abs()));
        let w2 = w * w;
        // NaN sorts as the worst component.
        if w2.is_nan() || w2 > big {
            (big, worst) = (w2, i);
        }
        sum += w2;
    }
    ((sum / e.len().max(1) as f64).sqrt(), worst)
}

/// The first non-finite component of `v`, if any.
fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

/// Evaluates f and turns a non-finite result into an error naming the component.
fn eval<P: Problem + ?Sized>(
    p: &mut P,
    t: f64,
    x: &[f64],
    xdot: &mut [f64],
    stats: &mut Stats,
) -> Result<(), IntegrateError> {
    stats.evaluations += 1;
    p.rhs_into(t, x, xdot)?;
    if let Some(i) = first_non_finite(xdot) {
        return Err(IntegrateError::NonFinite { t, coord: p.state_name(i) });
    }
    Ok(())
}

/// Checks the initial state and the common options.
fn check_start<P: Problem + ?Sized>(
    p: &P,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
) -> Result<(), IntegrateError> {
    opts.check(t0, t_end)?;
    if x0.len() != p.dim() {
        return Err(IntegrateError::BadInput(format!(
            "the initial state has {} components, the problem {}",
            x0.len(),
            p.dim()
        )));
    }
    if let Some(i) = first_non_finite(x0) {
        return Err(IntegrateError::NonFinite { t: t0, coord: p.state_name(i) });
    }
    Ok(())
}

/// Hairer's starting step (*Solving ODEs I*, §II.4): `h = 0.01 ‖x0‖/‖f0‖`, refined by one
/// explicit Euler step so that `max(‖f0‖, ‖f1 − f0‖/h) · h^(p+1) = 0.01`.
#[allow(clippy::too_many_arguments)]
fn initial_step<P: Problem + ?Sized>(
    p: &mut P,
    t0: f64,
    x0: &[f64],
    f0: &[f64],
    order: i32,
    h_max: f64,
    opts: &Options,
    stats: &mut Stats,
) -> Result<f64, IntegrateError> {
    let n = x0.len();
    let sc: Vec<f64> = x0.iter().map(|x| opts.atol + opts.rtol * x.abs()).collect();
    let rms = |v: &[f64]| (v.iter().zip(&sc).map(|(a, s)| (a / s).powi(2)).sum::<f64>() / n as f64).sqrt();
    let (d0, d1) = (rms(x0), rms(f0));
    let mut h = if d0 < 1e-10 || d1 < 1e-10 { 1e-6 } else { 0.01 * d0 / d1 };
    h = h.min(h_max);
    let x1: Vec<f64> = x0.iter().zip(f0).map(|(x, f)| x + h * f).collect();
    let mut f1 = vec![0.0; n];
    eval(p, t0 + h, &x1, &mut f1, stats)?;
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let d2 = rms(&diff) / h;
    let h1 = if d1.max(d2) <= 1e-15 {
        (1e-6_f64).max(h * 1e-3)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (order as f64 + 1.0))
    };
    Ok((100.0 * h).min(h1).min(h_max))
}

/// Smallest usable step at time t: below it `t + h` rounds to t.
fn h_floor(t: f64) -> f64 {
    16.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE.sqrt())
}
