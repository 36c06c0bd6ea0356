//! The search: quasi-random multi-start over a box, each start refined by a bound-respecting
//! Nelder–Mead simplex (seed stability-of-locomotives-and-cars: the target function may be
//! multi-extremal, so local probing is combined with a choice of starting points).
//!
//! The search works in the unit cube: each coordinate of the box is mapped to `[0, 1]`,
//! linearly or logarithmically ([`Scale`]), so one step length and one tolerance fit
//! stiffnesses in N/m and dampings in N·s/m alike. Points leaving the cube are projected back
//! onto it (clamped), so every evaluated point lies inside the box.
//!
//! After [`multi_start`] ran: every start point has been refined independently (in parallel
//! on rayon's pool, each with its own evaluator from the factory), the results are listed in
//! start order, the best is the lowest value (the earliest start on ties), and the combined
//! history is the best value so far as if the starts had run one after the other in order.
//! Nothing depends on the thread count or on timing: the same seed gives the same bits.

use rayon::prelude::*;
use serde::Serialize;

use super::sobol::{MAX_DIMENSIONS, Sobol};

/// How a coordinate of the box maps to the unit interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// `x = lo + u (hi − lo)`.
    Linear,
    /// `x = lo (hi/lo)^u`: equal steps in ratio, for positive quantities spanning decades.
    Log,
}

impl Scale {
    /// Log when `0 < lo` and `hi/lo ≥ 10` (a decade or more, where a linear step would crowd
    /// the starts at the top end), else linear.
    pub fn auto(lo: f64, hi: f64) -> Scale {
        if lo > 0.0 && hi / lo >= 10.0 { Scale::Log } else { Scale::Linear }
    }
}

/// One coordinate of the search box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
    pub scale: Scale,
}

impl Interval {
    pub fn new(lo: f64, hi: f64) -> Interval {
        Interval { lo, hi, scale: Scale::auto(lo, hi) }
    }
    pub fn to_unit(&self, x: f64) -> f64 {
        let u = match self.scale {
            Scale::Linear => (x - self.lo) / (self.hi - self.lo),
            Scale::Log => (x / self.lo).ln() / (self.hi / self.lo).ln(),
        };
        u.clamp(0.0, 1.0)
    }
    pub fn from_unit(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let x = match self.scale {
            Scale::Linear => self.lo + u * (self.hi - self.lo),
            Scale::Log => self.lo * (self.hi / self.lo).powf(u),
        };
        // Rounding in powf may step a hair outside; the box is a hard constraint.
        x.clamp(self.lo, self.hi)
    }
}

/// Why a box is unusable.
#[derive(Clone, Debug, PartialEq)]
pub enum BoxError {
    Empty,
    /// Coordinate `index` has `!(lo < hi)` or a non-finite end, or a log scale with `lo ≤ 0`.
    BadInterval {
        index: usize,
        lo: f64,
        hi: f64,
        reason: &'static str,
    },
    TooManyDimensions {
        dimensions: usize,
    },
}

impl std::fmt::Display for BoxError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BoxError::Empty => write!(f, "nothing to optimise: the box has no coordinates"),
            BoxError::BadInterval { index, lo, hi, reason } => {
                write!(f, "coordinate {index} of the box, {lo}..{hi}: {reason}")
            }
            BoxError::TooManyDimensions { dimensions } => write!(
                f,
                "{dimensions} parameters: the Sobol starts cover at most {MAX_DIMENSIONS}; optimise fewer at a time"
            ),
        }
    }
}

impl std::error::Error for BoxError {}

/// Checks the box: finite ends, `lo < hi`, positive ends on a log scale, at most
/// [`MAX_DIMENSIONS`] coordinates.
pub fn check_box(bx: &[Interval]) -> Result<(), BoxError> {
    if bx.is_empty() {
        return Err(BoxError::Empty);
    }
    if bx.len() > MAX_DIMENSIONS {
        return Err(BoxError::TooManyDimensions { dimensions: bx.len() });
    }
    for (index, i) in bx.iter().enumerate() {
        let bad = |reason| Err(BoxError::BadInterval { index, lo: i.lo, hi: i.hi, reason });
        if !(i.lo.is_finite() && i.hi.is_finite()) {
            return bad("the ends must be finite");
        }
        if i.lo >= i.hi {
            return bad("need LO < HI");
        }
        if i.scale == Scale::Log && i.lo <= 0.0 {
            return bad("a log scale needs LO > 0");
        }
    }
    Ok(())
}

/// Why a local search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The simplex shrank below `x_tol` (unit-cube units) with values within `f_tol`, and a
    /// restart from the best point found no further improvement.
    Converged,
    /// The evaluation budget of the start ran out first.
    EvaluationLimit,
    /// Every point of the initial simplex failed to evaluate (infinite or NaN value).
    NoFeasiblePoint,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::Converged => "converged (simplex below the step tolerance, values within the value tolerance)",
            StopReason::EvaluationLimit => "evaluation limit reached",
            StopReason::NoFeasiblePoint => "no feasible point: every evaluation of the initial simplex failed",
        })
    }
}

/// Settings of the local search and the multi-start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchOptions {
    /// Number of starts, including the initial point when `include_initial` (at least 1).
    pub starts: usize,
    /// Seed of the digital shift of the Sobol points.
    pub seed: u64,
    /// Use the initial point (the design as given) as the first start.
    pub include_initial: bool,
    /// Evaluation budget of each start.
    pub max_evaluations: usize,
    /// Edge of the initial simplex, unit-cube units.
    pub initial_step: f64,
    /// Simplex size at which a round stops, unit-cube units.
    pub x_tol: f64,
    /// Spread of the simplex values at which a round stops: `f_tol · (1 + |f_best|)`.
    pub f_tol: f64,
    /// Rounds after the first convergence, each from a fresh simplex at the best point (guards
    /// against Nelder–Mead's collapse on kinks, which `h_max = max Re λ` has where roots
    /// exchange the lead). A restart that does not improve by more than `f_tol` ends the start.
    pub restarts: usize,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            starts: 8,
            seed: 1,
            include_initial: true,
            max_evaluations: 400,
            initial_step: 0.1,
            x_tol: 1e-6,
            f_tol: 1e-9,
            restarts: 2,
        }
    }
}

/// One point of a convergence history: the best value after `evaluations` evaluations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HistoryPoint {
    pub evaluations: usize,
    pub value: f64,
}

/// The outcome of one local search.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LocalResult {
    /// Where it started and where it ended, in the box's units.
    pub from: Vec<f64>,
    pub best: Vec<f64>,
    pub value: f64,
    pub evaluations: usize,
    pub iterations: usize,
    pub stop: StopReason,
    /// Every improvement of the best value (evaluations counted within this start).
    pub history: Vec<HistoryPoint>,
}

/// The outcome of a multi-start search.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchResult {
    pub best: Vec<f64>,
    pub value: f64,
    /// Index of the start that found `best`.
    pub best_start: usize,
    /// Total evaluations over all starts.
    pub evaluations: usize,
    /// Every start, in start order.
    pub starts: Vec<LocalResult>,
    /// The best value so far over the starts taken in order, evaluations counted cumulatively.
    pub history: Vec<HistoryPoint>,
}

/// Counts evaluations, maps NaN to +∞ and records improvements.
struct Counted<'a, G> {
    f: &'a mut G,
    bx: &'a [Interval],
    evaluations: usize,
    best: f64,
    history: Vec<HistoryPoint>,
    x: Vec<f64>,
}

impl<G: FnMut(&[f64]) -> f64> Counted<'_, G> {
    fn eval(&mut self, u: &[f64]) -> f64 {
        for ((x, i), &ui) in self.x.iter_mut().zip(self.bx).zip(u) {
            *x = i.from_unit(ui);
        }
        let v = (self.f)(&self.x);
        let v = if v.is_nan() { f64::INFINITY } else { v };
        self.evaluations += 1;
        if v < self.best {
            self.best = v;
            self.history.push(HistoryPoint { evaluations: self.evaluations, value: v });
        }
        v
    }
}

/// Bound-respecting Nelder–Mead (Nelder and Mead 1965; the coefficients 1, 2, ½, ½ of Lagarias
/// et al., SIAM J. Optim. 9 (1998)) minimising `f` over `bx` from `x0` (box units; clamped
/// into the box). `f` returns +∞ (or NaN) where the model cannot be evaluated; such points
/// are simply worse than any finite one.
pub fn nelder_mead<G: FnMut(&[f64]) -> f64>(
    f: &mut G,
    bx: &[Interval],
    x0: &[f64],
    opts: &SearchOptions,
) -> LocalResult {
    let n = bx.len();
    let mut c = Counted { f, bx, evaluations: 0, best: f64::INFINITY, history: Vec::new(), x: vec![0.0; n] };
    let mut best_u: Vec<f64> = bx.iter().zip(x0).map(|(i, &x)| i.to_unit(x)).collect();
    let mut best_f = f64::INFINITY;
    let mut iterations = 0;
    let mut stop = StopReason::Converged;
    for round in 0..=opts.restarts {
        let before = best_f;
        // Initial simplex: the point and a step along each axis, stepping inward at the top
        // face so that no vertex is clamped onto another.
        let mut simplex: Vec<Vec<f64>> = vec![best_u.clone()];
        for k in 0..n {
            let mut v = best_u.clone();
            v[k] = if v[k] + opts.initial_step <= 1.0 { v[k] + opts.initial_step } else { v[k] - opts.initial_step };
            simplex.push(v);
        }
        let mut values: Vec<f64> = simplex.iter().map(|v| c.eval(v)).collect();
        if round == 0 && values.iter().all(|v| v.is_infinite()) {
            stop = StopReason::NoFeasiblePoint;
            break;
        }
        let outcome = simplex_round(&mut c, &mut simplex, &mut values, opts, &mut iterations);
        let k = argmin(&values);
        if values[k] < best_f {
            best_f = values[k];
            best_u = simplex[k].clone();
        }
        stop = outcome;
        if outcome != StopReason::Converged {
            break;
        }
        if round > 0 && before - best_f <= opts.f_tol * (1.0 + best_f.abs()) {
            break;
        }
    }
    let best = bx.iter().zip(&best_u).map(|(i, &u)| i.from_unit(u)).collect();
    let from = bx.iter().zip(x0).map(|(i, &x)| x.clamp(i.lo, i.hi)).collect();
    LocalResult { from, best, value: best_f, evaluations: c.evaluations, iterations, stop, history: c.history }
}

fn argmin(values: &[f64]) -> usize {
    // The first of equal values, so ties resolve the same way on every run.
    let mut k = 0;
    for (i, v) in values.iter().enumerate() {
        if *v < values[k] {
            k = i;
        }
    }
    k
}

fn clamp_unit(v: &mut [f64]) {
    for x in v {
        *x = x.clamp(0.0, 1.0);
    }
}

/// `c + t (x − c)`, clamped into the cube.
fn along(c: &[f64], x: &[f64], t: f64) -> Vec<f64> {
    let mut p: Vec<f64> = c.iter().zip(x).map(|(ci, xi)| ci + t * (xi - ci)).collect();
    clamp_unit(&mut p);
    p
}

/// Nelder–Mead iterations on `simplex` until it converges or the budget runs out.
fn simplex_round<G: FnMut(&[f64]) -> f64>(
    c: &mut Counted<'_, G>,
    simplex: &mut [Vec<f64>],
    values: &mut [f64],
    opts: &SearchOptions,
    iterations: &mut usize,
) -> StopReason {
    let n = simplex.len() - 1;
    let mut order: Vec<usize> = (0..=n).collect();
    loop {
        // Stable sort by value: ties keep vertex order, so the run is reproducible.
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        let (best, worst, second) = (order[0], order[n], order[n.saturating_sub(1)]);
        let size = simplex
            .iter()
            .map(|v| v.iter().zip(&simplex[best]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        let spread = values[worst] - values[best];
        if size <= opts.x_tol && spread <= opts.f_tol * (1.0 + values[best].abs()) {
            return StopReason::Converged;
        }
        if c.evaluations >= opts.max_evaluations {
            return StopReason::EvaluationLimit;
        }
        *iterations += 1;
        let mut centroid = vec![0.0; n];
        for &i in &order[..n] {
            for (s, x) in centroid.iter_mut().zip(&simplex[i]) {
                *s += x / n as f64;
            }
        }
        let reflected = along(&centroid, &simplex[worst], -1.0);
        let fr = c.eval(&reflected);
        if fr < values[best] {
            let expanded = along(&centroid, &simplex[worst], -2.0);
            let fe = c.eval(&expanded);
            if fe < fr {
                simplex[worst] = expanded;
                values[worst] = fe;
            } else {
                simplex[worst] = reflected;
                values[worst] = fr;
            }
            continue;
        }
        if fr < values[second] {
            simplex[worst] = reflected;
            values[worst] = fr;
            continue;
        }
        // Contraction: outside when the reflection beat the worst vertex, inside otherwise.
        let (contracted, bar) = if fr < values[worst] {
            (along(&centroid, &reflected, 0.5), fr)
        } else {
            (along(&centroid, &simplex[worst], 0.5), values[worst])
        };
        let fc = c.eval(&contracted);
        if fc < bar {
            simplex[worst] = contracted;
            values[worst] = fc;
            continue;
        }
        // Shrink toward the best vertex.
        let anchor = simplex[best].clone();
        for i in 0..=n {
            if i != best {
                simplex[i] = along(&anchor, &simplex[i], 0.5);
                values[i] = c.eval(&simplex[i]);
            }
        }
    }
}

/// The start points: the initial point first (when given and asked for), then shifted Sobol
/// points mapped into the box.
pub fn start_points(bx: &[Interval], initial: Option<&[f64]>, opts: &SearchOptions) -> Result<Vec<Vec<f64>>, BoxError> {
    check_box(bx)?;
    let mut points = Vec::with_capacity(opts.starts.max(1));
    if let (true, Some(x0)) = (opts.include_initial, initial) {
        points.push(x0.to_vec());
    }
    let mut sobol = Sobol::shifted(bx.len(), opts.seed).ok_or(BoxError::TooManyDimensions { dimensions: bx.len() })?;
    while points.len() < opts.starts.max(1) {
        let u = sobol.next_point();
        points.push(bx.iter().zip(&u).map(|(i, &ui)| i.from_unit(ui)).collect());
    }
    Ok(points)
}

/// Multi-start search: [`start_points`], each refined by [`nelder_mead`] with its own
/// evaluator from `make` (so evaluators may keep mutable state, e.g. a model whose parameters
/// they set), in parallel; `progress` is called once per finished start (from any thread).
pub fn multi_start<M, G>(
    make: M,
    bx: &[Interval],
    initial: Option<&[f64]>,
    opts: &SearchOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<SearchResult, BoxError>
where
    M: Fn() -> G + Sync,
    G: FnMut(&[f64]) -> f64,
{
    let points = start_points(bx, initial, opts)?;
    let starts: Vec<LocalResult> = points
        .par_iter()
        .map(|x0| {
            let mut f = make();
            let r = nelder_mead(&mut f, bx, x0, opts);
            progress();
            r
        })
        .collect();
    Ok(combine(starts))
}

/// The best start (earliest on ties) and the history over the starts in order.
fn combine(starts: Vec<LocalResult>) -> SearchResult {
    let mut best_start = 0;
    let mut history = Vec::new();
    let mut so_far = f64::INFINITY;
    let mut offset = 0;
    for (k, s) in starts.iter().enumerate() {
        if s.value < starts[best_start].value {
            best_start = k;
        }
        for h in &s.history {
            if h.value < so_far {
                so_far = h.value;
                history.push(HistoryPoint { evaluations: offset + h.evaluations, value: h.value });
            }
        }
        offset += s.evaluations;
    }
    let b = &starts[best_start];
    SearchResult { best: b.best.clone(), value: b.value, best_start, evaluations: offset, history, starts }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(n: usize, lo: f64, hi: f64) -> Vec<Interval> {
        vec![Interval { lo, hi, scale: Scale::Linear }; n]
    }

    #[test]
    fn nelder_mead_finds_the_rosenbrock_minimum() {
        // Rosenbrock's valley (a standard hard case for simplex methods): minimum 0 at (1, 1).
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let bx = unit_box(2, -2.0, 2.0);
        let opts = SearchOptions { max_evaluations: 2000, ..SearchOptions::default() };
        let r = nelder_mead(&mut f, &bx, &[-1.2, 1.0], &opts);
        assert_eq!(r.stop, StopReason::Converged);
        // x_tol 1e-6 of the unit cube is 4e-6 in x; along the valley floor f grows only
        // quadratically, so the point is good to a few 1e-6.
        assert!((r.best[0] - 1.0).abs() < 1e-4 && (r.best[1] - 1.0).abs() < 2e-4, "{:?}", r.best);
        assert!(r.value < 1e-8);
        assert!(r.history.windows(2).all(|w| w[1].value < w[0].value && w[1].evaluations > w[0].evaluations));
    }

    #[test]
    fn the_box_is_respected_and_a_minimum_on_its_face_is_found() {
        // f = (x − 3)² + (y + 1)² over [0, 1]²: the constrained minimum is the corner (1, 0).
        let bx = unit_box(2, 0.0, 1.0);
        let mut seen_outside = false;
        let mut f = |x: &[f64]| {
            seen_outside |= x.iter().any(|v| !(0.0..=1.0).contains(v));
            (x[0] - 3.0).powi(2) + (x[1] + 1.0).powi(2)
        };
        let r = nelder_mead(&mut f, &bx, &[0.2, 0.7], &SearchOptions::default());
        assert!(!seen_outside);
        assert_eq!(r.best, vec![1.0, 0.0]);
        assert_eq!(r.value, 5.0);
    }

    #[test]
    fn log_scale_maps_the_ends_and_the_geometric_mean() {
        let i = Interval::new(1e5, 1e7);
        assert_eq!(i.scale, Scale::Log);
        assert_eq!(i.from_unit(0.0), 1e5);
        assert_eq!(i.from_unit(1.0), 1e7);
        // u = ½ is the geometric mean 1e6; powf is correct to about 1 ulp.
        assert!((i.from_unit(0.5) / 1e6 - 1.0).abs() < 1e-14);
        assert!((i.to_unit(1e6) - 0.5).abs() < 1e-14);
        assert_eq!(Interval::new(1.0, 5.0).scale, Scale::Linear);
        assert_eq!(Interval::new(-1.0, 50.0).scale, Scale::Linear);
    }

    /// Two wells on [0, 1]²: a shallow wide one at (0.2, 0.2), depth 1, and a deep narrow one
    /// at (0.8, 0.75), depth 2: f = −exp(−|x−a|²/(2·0.15²)) − 2 exp(−|x−b|²/(2·0.08²)).
    /// The global minimum is at b (the shallow well's tail adds only ~e⁻¹⁵ there).
    fn two_wells(x: &[f64]) -> f64 {
        let g = |cx: f64, cy: f64, w: f64| (-((x[0] - cx).powi(2) + (x[1] - cy).powi(2)) / (2.0 * w * w)).exp();
        -g(0.2, 0.2, 0.15) - 2.0 * g(0.8, 0.75, 0.08)
    }

    #[test]
    fn multi_start_finds_the_deep_well_that_a_local_search_from_the_shallow_one_misses() {
        let bx = unit_box(2, 0.0, 1.0);
        let opts = SearchOptions { starts: 8, ..SearchOptions::default() };
        // A single local search from a poor start inside the shallow well's basin.
        let local = nelder_mead(&mut |x: &[f64]| two_wells(x), &bx, &[0.1, 0.3], &opts);
        assert_eq!(local.stop, StopReason::Converged);
        assert!((local.best[0] - 0.2).abs() < 1e-3 && (local.best[1] - 0.2).abs() < 1e-3, "{:?}", local.best);
        assert!((local.value + 1.0).abs() < 1e-6);
        // Eight Sobol starts (the poor one first) spread over the square; at least one lands
        // in the deep well's basin (radius ≈ 0.2 around b).
        let r = multi_start(|| two_wells, &bx, Some(&[0.1, 0.3]), &opts, &|| {}).unwrap();
        assert_eq!(r.starts.len(), 8);
        assert_eq!(r.starts[0].from, vec![0.1, 0.3]);
        assert!((r.best[0] - 0.8).abs() < 1e-3 && (r.best[1] - 0.75).abs() < 1e-3, "{:?}", r.best);
        // At b the value is −2 − exp(−(0.6² + 0.55²)/0.045) = −2 − 4e-6.
        assert!((r.value + 2.0).abs() < 1e-5, "{}", r.value);
        assert_eq!(r.evaluations, r.starts.iter().map(|s| s.evaluations).sum::<usize>());
        assert_eq!(r.history.last().unwrap().value, r.value);
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_starts() {
        let bx = unit_box(2, 0.0, 1.0);
        let opts = SearchOptions { starts: 6, include_initial: false, ..SearchOptions::default() };
        let a = multi_start(|| two_wells, &bx, None, &opts, &|| {}).unwrap();
        let b = multi_start(|| two_wells, &bx, None, &opts, &|| {}).unwrap();
        assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
        let c = multi_start(|| two_wells, &bx, None, &SearchOptions { seed: 2, ..opts }, &|| {}).unwrap();
        assert_ne!(a.starts[0].from, c.starts[0].from);
    }

    #[test]
    fn infeasible_everywhere_and_bad_boxes() {
        let bx = unit_box(1, 0.0, 1.0);
        let r = nelder_mead(&mut |_: &[f64]| f64::NAN, &bx, &[0.5], &SearchOptions::default());
        assert_eq!(r.stop, StopReason::NoFeasiblePoint);
        assert_eq!(r.evaluations, 2);
        assert!(r.value.is_infinite());
        let opts = SearchOptions::default();
        assert_eq!(start_points(&[], None, &opts), Err(BoxError::Empty));
        let bad = [Interval { lo: 2.0, hi: 1.0, scale: Scale::Linear }];
        assert!(matches!(start_points(&bad, None, &opts), Err(BoxError::BadInterval { index: 0, .. })));
        let log0 = [Interval { lo: 0.0, hi: 1.0, scale: Scale::Log }];
        assert!(matches!(start_points(&log0, None, &opts), Err(BoxError::BadInterval { .. })));
        let many = unit_box(MAX_DIMENSIONS + 1, 0.0, 1.0);
        assert!(matches!(start_points(&many, None, &opts), Err(BoxError::TooManyDimensions { .. })));
    }

    #[test]
    fn budget_stops_the_search() {
        let bx = unit_box(2, -2.0, 2.0);
        let opts = SearchOptions { max_evaluations: 20, ..SearchOptions::default() };
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let r = nelder_mead(&mut f, &bx, &[-1.2, 1.0], &opts);
        assert_eq!(r.stop, StopReason::EvaluationLimit);
        // The check comes before each iteration, which costs at most n + 2 = 4 evaluations
        // (a reflection, an expansion or contraction, or a shrink of the two other vertices).
        assert!(r.evaluations >= 20 && r.evaluations < 20 + 4, "{}", r.evaluations);
    }
}
