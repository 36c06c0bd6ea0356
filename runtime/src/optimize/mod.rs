//! Suspension optimisation for the stability margin, and its robust variant (seed
//! stability-of-locomotives-and-cars): choose parameters α in a box
//! `D = {α_j⁻ ≤ α_j ≤ α_j⁺}` so that the degree of stability is greatest, `h_max(α) → min`;
//! or the critical speed greatest; or, since the creep coefficient and the conicity drift in
//! service, minimise `F(α, K) = K (h_max − ξ)² + S(α)` ([`objective`]). The target function
//! is multi-extremal, so local probing (Nelder–Mead, bound-respecting) is combined with a
//! choice of starting points (shifted Sobol points) ([`search`], [`sobol`]).
//!
//! [`optimize`] works on any model implementing [`Linear`] (generated or tape) that can be
//! cloned and shared between threads. After it ran: the model passed in is unchanged; the
//! report holds the design before and after (value, `h_max`, critical speed, `S(α)`), every
//! start in start order, the convergence history, the evaluation count and why the best
//! start stopped; the same seed gives bit-identical reports whatever the thread count.
//!
//! ```
//! use rail_runtime::optimize::{Goal, Objective, Problem, SearchOptions, Speeds, optimize};
//! use rail_runtime::reference::HandModel;
//! use rail_runtime::stability::CriticalOptions;
//! use rail_runtime::Model;
//!
//! // The suspended wheelset of seed 2 (hand-assembled here; a generated model of rail-models
//! // works the same, see tests/tests/optimize.rs; it gives its bounds through `overrides`
//! // until the emitter writes `param_bounds`):
//! // the longitudinal axle-box stiffness kx that maximises the degree of stability at 60 m/s.
//! let wheelset = HandModel::suspended_wheelset();
//! let kx = wheelset.param_index("kx").unwrap();
//! let problem = Problem::new(
//!     &wheelset,
//!     &["kx"],
//!     &[("kx", (1.0e5, 1.0e7))],
//!     Objective::margin(&wheelset, Speeds::At(60.0), &[kx], CriticalOptions::default()),
//! )
//! .unwrap();
//! let opts = SearchOptions { starts: 3, ..SearchOptions::default() };
//! let report = optimize(&wheelset, &problem, &opts, &|| {}).unwrap();
//! assert!(report.best.h_max < report.initial.h_max);
//! assert_eq!(wheelset.param(kx), HandModel::suspended_wheelset().param(kx)); // unchanged
//! ```

pub mod objective;
pub mod search;
pub mod sobol;

use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::Serialize;

pub use objective::{
    Design, Goal, Objective, SensitivitySpec, Speeds, evaluate, objective_value, weighted_sensitivity,
};
pub use search::{
    BoxError, HistoryPoint, Interval, LocalResult, Scale, SearchOptions, SearchResult, StopReason, multi_start,
    nelder_mead, start_points,
};

use crate::eigen::AnalysisError;
use crate::model::{Linear, Model};
use crate::stability::CriticalOptions;

/// Default band ε of near-critical roots for `S(α)`, 1/s: roots within 0.5/s of the least
/// stable one (a decay-time difference that matters at the seed's scale of margins, −1…−10/s).
pub const DEFAULT_BAND: f64 = 0.5;

/// Why an optimisation could not run or found nothing.
#[derive(Clone, Debug, PartialEq)]
pub enum OptimizeError {
    /// A parameter name the model does not have.
    UnknownParam(String),
    /// The same parameter twice in the list.
    DuplicateParam(String),
    /// A parameter to optimise without bounds (neither in the model nor given).
    NoBounds(String),
    /// Bounds that do not make a box.
    BadBounds { param: String, lo: f64, hi: f64, reason: &'static str },
    /// Bad settings of the objective or the search, said in words.
    BadInput(String),
    /// The design as given cannot be analysed (the error carries the speed and the numbers).
    Initial(AnalysisError),
    /// No evaluated point of any start could be analysed.
    NoFeasiblePoint { evaluations: usize },
    /// The best design found failed its final analysis (should not happen: it was evaluated).
    Final(AnalysisError),
}

impl fmt::Display for OptimizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptimizeError::UnknownParam(p) => write!(f, "the model has no parameter `{p}`"),
            OptimizeError::DuplicateParam(p) => write!(f, "parameter `{p}` is listed twice"),
            OptimizeError::NoBounds(p) => write!(
                f,
                "parameter `{p}` has no bounds: declare them in the model (`param {p} = ... in LO .. HI`) or give `--bounds {p}=LO..HI` (SI)"
            ),
            OptimizeError::BadBounds { param, lo, hi, reason } => write!(f, "bounds {lo}..{hi} of `{param}`: {reason}"),
            OptimizeError::BadInput(s) => f.write_str(s),
            OptimizeError::Initial(e) => write!(f, "the initial design cannot be analysed: {e}"),
            OptimizeError::NoFeasiblePoint { evaluations } => {
                write!(f, "none of the {evaluations} evaluated designs could be analysed")
            }
            OptimizeError::Final(e) => write!(f, "the best design failed its final analysis: {e}"),
        }
    }
}

impl std::error::Error for OptimizeError {}

impl Objective {
    /// `h_max` at the speeds, with `S(α)` reported for `params` weighted by their current
    /// values (relative sensitivities) and the default band.
    pub fn margin<T: Model + ?Sized>(
        model: &T,
        speeds: Speeds,
        params: &[usize],
        critical: CriticalOptions,
    ) -> Objective {
        Objective { goal: Goal::Margin, speeds, critical, sensitivity: relative_weights(model, params, DEFAULT_BAND) }
    }
}

/// `S(α)` weights `γ_j = |α_j|` at the model's current values: `γ_j ∂Re λ/∂α_j` is then the
/// change of Re λ per unit relative change of α_j, comparable across units.
pub fn relative_weights<T: Model + ?Sized>(model: &T, params: &[usize], band: f64) -> SensitivitySpec {
    SensitivitySpec { band, weights: params.iter().map(|&p| (p, model.param(p).abs())).collect() }
}

/// What to optimise: which parameters, in which box, for which objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Indices of the parameters α_j, in the order of the box.
    pub params: Vec<usize>,
    pub bounds: Vec<Interval>,
    pub objective: Objective,
}

impl Problem {
    /// The parameters by name, bounds from `overrides` (SI) else from the model
    /// ([`Model::param_bounds`]), each on [`Scale::auto`].
    pub fn new<T: Model + ?Sized>(
        model: &T,
        names: &[&str],
        overrides: &[(&str, (f64, f64))],
        objective: Objective,
    ) -> Result<Problem, OptimizeError> {
        let mut params = Vec::with_capacity(names.len());
        for name in names {
            let p = model.param_index(name).ok_or_else(|| OptimizeError::UnknownParam(name.to_string()))?;
            if params.contains(&p) {
                return Err(OptimizeError::DuplicateParam(name.to_string()));
            }
            params.push(p);
        }
        for (name, _) in overrides {
            if model.param_index(name).is_none() {
                return Err(OptimizeError::UnknownParam(name.to_string()));
            }
        }
        let mut bounds = Vec::with_capacity(params.len());
        for (&p, name) in params.iter().zip(names) {
            let given = overrides.iter().rev().find(|(n, _)| n == name).map(|(_, b)| *b);
            let (lo, hi) =
                given.or_else(|| model.param_bounds(p)).ok_or_else(|| OptimizeError::NoBounds(name.to_string()))?;
            let bad = |reason| OptimizeError::BadBounds { param: name.to_string(), lo, hi, reason };
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(bad("the ends must be finite"));
            }
            if lo >= hi {
                return Err(bad("need LO < HI"));
            }
            bounds.push(Interval::new(lo, hi));
        }
        objective.check(model.n_params()).map_err(|e| OptimizeError::BadInput(e.to_string()))?;
        Ok(Problem { params, bounds, objective })
    }
}

/// One optimised parameter in the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OptimizedParam {
    pub name: String,
    /// SI unit.
    pub unit: String,
    pub lo: f64,
    pub hi: f64,
    pub scale: Scale,
    pub initial: f64,
    pub best: f64,
}

/// A weight of `S(α)` by parameter name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weight {
    pub param: String,
    pub weight: f64,
}

/// One start in the report (its history is in the combined one).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartSummary {
    pub from: Vec<f64>,
    pub best: Vec<f64>,
    pub value: f64,
    pub evaluations: usize,
    pub iterations: usize,
    pub stop: StopReason,
}

/// The result of [`optimize`] (`rail optimize --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OptimizeReport {
    pub model: String,
    /// `margin`, `critical_speed` or `robust`.
    pub objective: &'static str,
    pub speeds: Speeds,
    /// The range of the critical speed, m/s.
    pub critical_range: Option<[f64; 2]>,
    /// ξ and K of the robust penalty.
    pub reserve: Option<f64>,
    pub penalty: Option<f64>,
    /// ε and γ_j of `S(α)`.
    pub band: f64,
    pub weights: Vec<Weight>,
    pub parameters: Vec<OptimizedParam>,
    pub initial: Design,
    pub best: Design,
    pub seed: u64,
    pub evaluations: usize,
    /// Evaluations at which the model could not be analysed (counted as +∞).
    pub failed_evaluations: usize,
    pub best_start: usize,
    /// Why the best start's local search stopped.
    pub stop: StopReason,
    pub starts: Vec<StartSummary>,
    pub history: Vec<HistoryPoint>,
}

fn goal_name(goal: &Goal) -> &'static str {
    match goal {
        Goal::Margin => "margin",
        Goal::CriticalSpeed => "critical_speed",
        Goal::Robust { .. } => "robust",
    }
}

/// Runs the multi-start search of `problem` on clones of `model` (left unchanged); `progress`
/// is called once per finished start.
pub fn optimize<T>(
    model: &T,
    problem: &Problem,
    opts: &SearchOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<OptimizeReport, OptimizeError>
where
    T: Linear + Clone + Send + Sync,
{
    if problem.params.len() != problem.bounds.len() {
        return Err(OptimizeError::BadInput(format!(
            "{} parameters but {} bounds",
            problem.params.len(),
            problem.bounds.len()
        )));
    }
    if opts.starts == 0 || opts.max_evaluations == 0 {
        return Err(OptimizeError::BadInput("need at least one start and one evaluation per start".into()));
    }
    let objective = &problem.objective;
    objective.check(model.n_params()).map_err(|e| OptimizeError::BadInput(e.to_string()))?;
    search::check_box(&problem.bounds).map_err(|e| OptimizeError::BadInput(e.to_string()))?;
    let initial_values: Vec<f64> = problem.params.iter().map(|&p| model.param(p)).collect();
    let initial = evaluate(&mut model.clone(), objective).map_err(OptimizeError::Initial)?;

    let failed = AtomicUsize::new(0);
    let make = || {
        let mut m = model.clone();
        let failed = &failed;
        move |x: &[f64]| {
            for (&p, &v) in problem.params.iter().zip(x) {
                m.set_param(p, v);
            }
            match objective_value(&mut m, objective) {
                Ok(v) => v,
                Err(_) => {
                    failed.fetch_add(1, Ordering::Relaxed);
                    f64::INFINITY
                }
            }
        }
    };
    let result = multi_start(make, &problem.bounds, Some(&initial_values), opts, progress)
        .map_err(|e| OptimizeError::BadInput(e.to_string()))?;
    if !result.value.is_finite() {
        return Err(OptimizeError::NoFeasiblePoint { evaluations: result.evaluations });
    }
    let mut best_model = model.clone();
    for (&p, &v) in problem.params.iter().zip(&result.best) {
        best_model.set_param(p, v);
    }
    let best = evaluate(&mut best_model, objective).map_err(OptimizeError::Final)?;

    let parameters = problem
        .params
        .iter()
        .zip(&problem.bounds)
        .zip(initial_values.iter().zip(&result.best))
        .map(|((&p, b), (&initial, &best))| OptimizedParam {
            name: model.param_name(p).to_string(),
            unit: model.param_unit(p).to_string(),
            lo: b.lo,
            hi: b.hi,
            scale: b.scale,
            initial,
            best,
        })
        .collect();
    let (reserve, penalty) = match objective.goal {
        Goal::Robust { reserve, penalty } => (Some(reserve), Some(penalty)),
        _ => (None, None),
    };
    let critical_range = model.speed_index().map(|_| {
        let (lo, hi) = objective.critical.range.unwrap_or(crate::stability::DEFAULT_SPEED_RANGE);
        [lo, hi]
    });
    Ok(OptimizeReport {
        model: model.name().to_string(),
        objective: goal_name(&objective.goal),
        speeds: objective.speeds.clone(),
        critical_range,
        reserve,
        penalty,
        band: objective.sensitivity.band,
        weights: objective
            .sensitivity
            .weights
            .iter()
            .map(|&(p, weight)| Weight { param: model.param_name(p).to_string(), weight })
            .collect(),
        parameters,
        initial,
        best,
        seed: opts.seed,
        evaluations: result.evaluations,
        failed_evaluations: failed.load(Ordering::Relaxed),
        best_start: result.best_start,
        stop: result.starts[result.best_start].stop,
        starts: result
            .starts
            .iter()
            .map(|s| StartSummary {
                from: s.from.clone(),
                best: s.best.clone(),
                value: s.value,
                evaluations: s.evaluations,
                iterations: s.iterations,
                stop: s.stop,
            })
            .collect(),
        history: result.history,
    })
}

fn speed_text(v: Option<f64>) -> String {
    v.map_or_else(|| "none in range".to_string(), |v| format!("{v:.4} m/s"))
}

impl fmt::Display for OptimizeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = match &self.speeds {
            Speeds::At(v) => format!("at {v} m/s"),
            Speeds::Range { lo, hi, samples } => format!("worst over {lo}..{hi} m/s ({samples} speeds)"),
        };
        let what = match self.objective {
            "margin" => format!("minimise h_max {at}"),
            "critical_speed" => "maximise the critical speed".to_string(),
            _ => format!(
                "minimise F = K (h_max − ξ)² + S, K = {}, ξ = {} 1/s, h_max {at}",
                self.penalty.unwrap_or(f64::NAN),
                self.reserve.unwrap_or(f64::NAN)
            ),
        };
        writeln!(f, "optimisation of `{}`: {what}", self.model)?;
        writeln!(
            f,
            "{} starts (seed {}), {} evaluations ({} failed); best from start {}: {}",
            self.starts.len(),
            self.seed,
            self.evaluations,
            self.failed_evaluations,
            self.best_start,
            self.stop
        )?;
        writeln!(f, "  {:<10} {:>14} {:>14} {:>14} {:>14}  unit", "parameter", "lo", "hi", "initial", "best")?;
        for p in &self.parameters {
            writeln!(
                f,
                "  {:<10} {:>14.6e} {:>14.6e} {:>14.6e} {:>14.6e}  {}",
                p.name, p.lo, p.hi, p.initial, p.best, p.unit
            )?;
        }
        writeln!(f, "  {:<16} {:>16} {:>16}", "", "initial", "best")?;
        let (i, b) = (&self.initial, &self.best);
        writeln!(f, "  {:<16} {:>16.8e} {:>16.8e}", "objective", i.value, b.value)?;
        writeln!(f, "  {:<16} {:>16.8} {:>16.8}", "h_max, 1/s", i.h_max, b.h_max)?;
        writeln!(f, "  {:<16} {:>16.4} {:>16.4}", "  at speed, m/s", i.h_max_speed, b.h_max_speed)?;
        writeln!(
            f,
            "  {:<16} {:>16} {:>16}",
            "critical speed",
            speed_text(i.critical_speed),
            speed_text(b.critical_speed)
        )?;
        writeln!(f, "  {:<16} {:>16.8e} {:>16.8e}", "S, 1/s", i.sensitivity, b.sensitivity)?;
        let w: Vec<String> = self.weights.iter().map(|w| format!("{} γ = {:e}", w.param, w.weight)).collect();
        writeln!(f, "  S over roots within ε = {} 1/s of h_max; weights: {}", self.band, w.join(", "))?;
        write!(f, "history (evaluations: best value):")?;
        for h in &self.history {
            write!(f, " {}: {:.6e};", h.evaluations, h.value)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::HandModel;
    use crate::stability::stability_margin_of;

    #[test]
    fn problem_needs_known_parameters_and_bounds() {
        let w = HandModel::suspended_wheelset();
        let o = || Objective::margin(&w, Speeds::At(60.0), &[], CriticalOptions::default());
        assert_eq!(Problem::new(&w, &["nope"], &[], o()), Err(OptimizeError::UnknownParam("nope".into())));
        // HandModel declares no bounds (the trait default), so they must be given.
        assert_eq!(Problem::new(&w, &["kx"], &[], o()), Err(OptimizeError::NoBounds("kx".into())));
        assert!(matches!(
            Problem::new(&w, &["kx"], &[("kx", (2.0, 1.0))], o()),
            Err(OptimizeError::BadBounds { reason: "need LO < HI", .. })
        ));
        assert_eq!(
            Problem::new(&w, &["kx", "kx"], &[("kx", (1.0, 2.0))], o()),
            Err(OptimizeError::DuplicateParam("kx".into()))
        );
        let msg = OptimizeError::NoBounds("kx".into()).to_string();
        assert!(msg.contains("--bounds kx=LO..HI"), "{msg}");
    }

    #[test]
    fn one_parameter_optimum_agrees_with_a_dense_grid() {
        // h_max(kx) of the suspended wheelset at 60 m/s, ky = 1 MN/m: a single interior
        // minimum (where the two root pairs exchange the lead). Grid: 401 points, log-spaced
        // over 0.1..10 MN/m, ratio step 10^(2/400) = 1.16 %.
        let w = HandModel::suspended_wheelset();
        let kx = w.param_index("kx").unwrap();
        let (lo, hi): (f64, f64) = (1.0e5, 1.0e7);
        let n = 401;
        let mut best = (f64::INFINITY, 0.0);
        let mut m = w.clone();
        for k in 0..n {
            let v = lo * (hi / lo).powf(k as f64 / (n - 1) as f64);
            m.set_param(kx, v);
            let h = stability_margin_of(&m.clone().with("V", 60.0)).unwrap();
            if h < best.0 {
                best = (h, v);
            }
        }
        let o = Objective::margin(&w, Speeds::At(60.0), &[kx], CriticalOptions::default());
        let problem = Problem::new(&w, &["kx"], &[("kx", (lo, hi))], o).unwrap();
        let opts = SearchOptions { starts: 3, ..SearchOptions::default() };
        let r = optimize(&w, &problem, &opts, &|| {}).unwrap();
        let found = r.parameters[0].best;
        let step = (hi / lo).powf(1.0 / (n - 1) as f64);
        // Within one grid step of the grid's best, and at least as good as it.
        assert!(found / best.1 < step && best.1 / found < step, "found {found}, grid {}", best.1);
        assert!(r.best.h_max <= best.0 + 1e-12, "{} vs grid {}", r.best.h_max, best.0);
        assert!(r.best.h_max < r.initial.h_max);
        assert_eq!(w.param(kx), HandModel::suspended_wheelset().param(kx), "the model is unchanged");
        assert_eq!(r.evaluations, r.starts.iter().map(|s| s.evaluations).sum::<usize>());
    }
}
