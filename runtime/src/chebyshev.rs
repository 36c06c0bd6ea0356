//! Chebyshev linearisation (seed stability-of-locomotives-and-cars): each scalar nonlinearity
//! `F(u)` of a model is replaced by its best uniform linear approximation on the range of
//! motion `[−A, A]`, found by Remez's second algorithm; the linear equations with those slopes
//! are the *equivalent linear system* at the amplitudes `A_i`, and the amplitude at which its
//! stability margin `h_max` is zero is the algebraic limit-cycle amplitude ("varying the
//! linearisation ranges it is possible to find such amplitude values for which the maximum
//! real part of the matrix eigen numbers in the linearized equations becomes equal to zero").
//!
//! After [`best_linear`] / [`best_odd_linear`] return `Ok`, the fit `a + b u` (or `k u`)
//! satisfies Chebyshev's alternation theorem to the tolerance: the error `e = F − (a + b u)` takes
//! its largest magnitude `E` with alternating signs at the `n + 1` reference points (3 for
//! `a + b u` on `[−A, A]`, 2 for `k u` on `(0, A]`), and `max |e| ≤ (1 + rel_tol) E` over a dense
//! search (grid plus golden-section refinement of every candidate). Non-convergence within the
//! iteration cap is an error, never a silent fit.
//!
//! After [`limit_cycles`]: for every sign change of `h_max(A)` over the scanned amplitudes of
//! the chosen coordinate, the amplitude where `h_max = 0` (bracketing + Brent), with the mode
//! shape of the critical root iterated to self-consistency (the arguments' amplitudes
//! `A_i = A |g_iᵀ v| / |v_c|`, v the position part of the critical right vector, c the chosen
//! coordinate), its frequency, and whether it is stable (`h_max` falls through zero as A grows).

use std::fmt;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::eigen::{AnalysisError, C64, Vectors, eig_linear};
use crate::model::LinearMatrices;
use crate::stability::brent;

/// Why a Chebyshev fit or a limit-cycle search failed.
#[derive(Clone, Debug, PartialEq)]
pub enum ChebyshevError {
    /// An argument that cannot be used, said in words.
    BadInput(String),
    /// F(u) is NaN or infinite at `u`.
    NotFinite { u: f64 },
    /// The exchange did not level the error within the iteration cap.
    NoConvergence { iterations: usize, levelled_error: f64, max_error: f64 },
    /// The final reference does not equioscillate (a failed alternation check).
    NotEquioscillating { reference: Vec<f64>, errors: Vec<f64> },
    /// The eigen-analysis of an equivalent system failed.
    Analysis(AnalysisError),
}

impl fmt::Display for ChebyshevError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChebyshevError::BadInput(s) => f.write_str(s),
            ChebyshevError::NotFinite { u } => write!(f, "the characteristic is not finite at u = {u}"),
            ChebyshevError::NoConvergence { iterations, levelled_error, max_error } => write!(
                f,
                "the Remez exchange did not converge in {iterations} iterations (levelled error {levelled_error:.6e}, largest error {max_error:.6e})"
            ),
            ChebyshevError::NotEquioscillating { reference, errors } => {
                write!(f, "the fit does not equioscillate: errors {errors:?} at the reference {reference:?}")
            }
            ChebyshevError::Analysis(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ChebyshevError {}

impl From<AnalysisError> for ChebyshevError {
    fn from(e: AnalysisError) -> Self {
        ChebyshevError::Analysis(e)
    }
}

/// Controls of the Remez exchange.
#[derive(Clone, Debug, PartialEq)]
pub struct RemezOptions {
    /// Iteration cap of the exchange.
    pub max_iterations: usize,
    /// Converged when `max |e| − E ≤ rel_tol · max |e|` (de la Vallée Poussin: the best error
    /// lies between the levelled error E and max |e|).
    pub rel_tol: f64,
    /// Points of the uniform grid on which the error's extrema are first located.
    pub grid: usize,
}

impl Default for RemezOptions {
    fn default() -> Self {
        RemezOptions { max_iterations: 60, rel_tol: 1e-9, grid: 1024 }
    }
}

/// A best uniform linear approximation `F(u) ≈ intercept + slope · u` on `[−amplitude, amplitude]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinearFit {
    pub amplitude: f64,
    pub intercept: f64,
    pub slope: f64,
    /// Largest |F(u) − intercept − slope·u| over the range found by the search.
    pub max_error: f64,
    /// The levelled error |E| on the final reference.
    pub levelled_error: f64,
    /// The final alternation points.
    pub reference: Vec<f64>,
    pub iterations: usize,
}

/// The basis of the approximating space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Basis {
    /// `a + b u` on `[−A, A]`.
    Affine,
    /// `k u` on `[0, A]` (odd F: the best odd approximation on `[−A, A]` is the best on `[0, A]`).
    Odd,
}

impl Basis {
    fn len(self) -> usize {
        match self {
            Basis::Affine => 2,
            Basis::Odd => 1,
        }
    }
    fn eval(self, c: &[f64], u: f64) -> f64 {
        match self {
            Basis::Affine => c[0] + c[1] * u,
            Basis::Odd => c[0] * u,
        }
    }
    fn row(self, u: f64) -> Vec<f64> {
        match self {
            Basis::Affine => vec![1.0, u],
            Basis::Odd => vec![u],
        }
    }
}

/// The best uniform approximation `a + b u` of `f` on `[−amplitude, amplitude]` (Remez's second
/// algorithm, single exchange).
pub fn best_linear(f: &dyn Fn(f64) -> f64, amplitude: f64, opts: &RemezOptions) -> Result<LinearFit, ChebyshevError> {
    remez(f, amplitude, Basis::Affine, opts)
}

/// The best uniform approximation `k u` of an odd `f` on `[−amplitude, amplitude]`; the fit's
/// intercept is 0. (For odd F the best `a + b u` is odd too, by uniqueness, so this equals
/// [`best_linear`]; it needs one reference point fewer.) `f` is not checked for oddness here;
/// see [`is_odd`].
pub fn best_odd_linear(
    f: &dyn Fn(f64) -> f64,
    amplitude: f64,
    opts: &RemezOptions,
) -> Result<LinearFit, ChebyshevError> {
    remez(f, amplitude, Basis::Odd, opts)
}

/// Whether `f(−u) = −f(u)` at 64 points of `(0, amplitude]`, to 1e-12 of the largest |f|.
pub fn is_odd(f: &dyn Fn(f64) -> f64, amplitude: f64) -> bool {
    let pts: Vec<f64> = (1..=64).map(|k| amplitude * k as f64 / 64.0).collect();
    let scale = pts.iter().map(|&u| f(u).abs().max(f(-u).abs())).fold(0.0, f64::max);
    pts.iter().all(|&u| (f(u) + f(-u)).abs() <= 1e-12 * scale)
}

fn remez(
    f: &dyn Fn(f64) -> f64,
    amplitude: f64,
    basis: Basis,
    opts: &RemezOptions,
) -> Result<LinearFit, ChebyshevError> {
    if !(amplitude.is_finite() && amplitude > 0.0) {
        return Err(ChebyshevError::BadInput(format!("the range [−A, A] needs a finite A > 0, got A = {amplitude}")));
    }
    if opts.grid < 8 || opts.max_iterations == 0 || opts.rel_tol.is_nan() || opts.rel_tol <= 0.0 {
        return Err(ChebyshevError::BadInput(format!("unusable Remez options {opts:?}")));
    }
    let value = |u: f64| {
        let y = f(u);
        if y.is_finite() { Ok(y) } else { Err(ChebyshevError::NotFinite { u }) }
    };
    let (lo, hi) = match basis {
        Basis::Affine => (-amplitude, amplitude),
        Basis::Odd => (0.0, amplitude),
    };
    let n = basis.len();
    // Start from the Chebyshev extrema of degree n on [lo, hi]; for the odd basis, on (0, A]
    // (u = 0 is useless there: every k u vanishes at it).
    let mut reference: Vec<f64> = match basis {
        Basis::Affine => (0..=n)
            .map(|k| 0.5 * (lo + hi) - 0.5 * (hi - lo) * (std::f64::consts::PI * k as f64 / n as f64).cos())
            .collect(),
        Basis::Odd => vec![0.5 * amplitude, amplitude],
    };
    let grid: Vec<f64> = (0..=opts.grid).map(|k| lo + (hi - lo) * k as f64 / opts.grid as f64).collect();
    let f_grid: Vec<f64> = grid.iter().map(|&u| value(u)).collect::<Result<_, _>>()?;
    let scale = f_grid.iter().fold(0.0_f64, |m, y| m.max(y.abs()));
    // Below this the error is rounding: F is linear on the range.
    let floor = 1e-13 * scale.max(f64::MIN_POSITIVE);
    let (mut coef, mut levelled) = (vec![0.0; n], 0.0);
    let mut max_error = f64::INFINITY;
    for iteration in 1..=opts.max_iterations {
        // Solve Σ_j c_j φ_j(x_i) + (−1)^i E = F(x_i), i = 0..n.
        let mut a = DMatrix::zeros(n + 1, n + 1);
        let mut rhs = DVector::zeros(n + 1);
        for (i, &x) in reference.iter().enumerate() {
            for (j, phi) in basis.row(x).into_iter().enumerate() {
                a[(i, j)] = phi;
            }
            a[(i, n)] = if i % 2 == 0 { 1.0 } else { -1.0 };
            rhs[i] = value(x)?;
        }
        let sol = a.lu().solve(&rhs).ok_or_else(|| {
            ChebyshevError::BadInput(format!("the Remez reference {reference:?} gives a singular system"))
        })?;
        coef.copy_from_slice(&sol.as_slice()[..n]);
        levelled = sol[n].abs();
        let err = |u: f64| -> Result<f64, ChebyshevError> { Ok(value(u)? - basis.eval(&coef, u)) };
        // The extremum of |e|: the grid maximum, refined by golden section between its neighbours.
        let (k, _) = grid
            .iter()
            .zip(&f_grid)
            .map(|(&u, &y)| (y - basis.eval(&coef, u)).abs())
            .enumerate()
            .fold((0, -1.0), |best, (i, e)| if e > best.1 { (i, e) } else { best });
        let sign = err(grid[k])?.signum();
        let (a_lo, a_hi) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
        let mut z = golden_max(&|u| err(u).map(|e| sign * e), a_lo, a_hi, grid[k])?;
        let mut ez = err(z)?;
        for &x in &reference {
            let ex = err(x)?;
            if ex.abs() > ez.abs() {
                (z, ez) = (x, ex);
            }
        }
        max_error = ez.abs();
        if max_error <= floor || max_error - levelled <= opts.rel_tol * max_error {
            let fit = LinearFit {
                amplitude,
                intercept: if basis == Basis::Affine { coef[0] } else { 0.0 },
                slope: coef[n - 1],
                max_error,
                levelled_error: levelled,
                reference: reference.clone(),
                iterations: iteration,
            };
            check_alternation(&fit, &err, floor, opts.rel_tol)?;
            return Ok(fit);
        }
        exchange(&mut reference, z, ez, &err)?;
    }
    Err(ChebyshevError::NoConvergence { iterations: opts.max_iterations, levelled_error: levelled, max_error })
}

/// Chebyshev's alternation: the errors at the reference alternate in sign with magnitude E.
fn check_alternation(
    fit: &LinearFit,
    err: &dyn Fn(f64) -> Result<f64, ChebyshevError>,
    floor: f64,
    rel_tol: f64,
) -> Result<(), ChebyshevError> {
    let errors: Vec<f64> = fit.reference.iter().map(|&x| err(x)).collect::<Result<_, _>>()?;
    if fit.max_error <= floor {
        return Ok(());
    }
    // 1e3·rel_tol: the levelled system is solved to rounding, the extremum search to rel_tol.
    let tol = (1e3 * rel_tol).max(1e-9) * fit.max_error + floor;
    let level = errors.iter().all(|e| (e.abs() - fit.levelled_error).abs() <= tol);
    let alternate = errors.windows(2).all(|w| w[0] * w[1] < 0.0);
    if level && alternate {
        Ok(())
    } else {
        Err(ChebyshevError::NotEquioscillating { reference: fit.reference.clone(), errors })
    }
}

/// De la Vallée Poussin's single exchange: `z` (error `ez`) replaces the reference point whose
/// error has the same sign and keeps the signs alternating.
fn exchange(
    reference: &mut Vec<f64>,
    z: f64,
    ez: f64,
    err: &dyn Fn(f64) -> Result<f64, ChebyshevError>,
) -> Result<(), ChebyshevError> {
    let last = reference.len() - 1;
    let same = |x: f64| -> Result<bool, ChebyshevError> { Ok(err(x)?.signum() == ez.signum()) };
    if z < reference[0] {
        if same(reference[0])? {
            reference[0] = z;
        } else {
            reference.pop();
            reference.insert(0, z);
        }
    } else if z > reference[last] {
        if same(reference[last])? {
            reference[last] = z;
        } else {
            reference.remove(0);
            reference.push(z);
        }
    } else {
        let i = reference.windows(2).position(|w| w[0] <= z && z <= w[1]).unwrap_or(0);
        if same(reference[i])? {
            reference[i] = z;
        } else {
            reference[i + 1] = z;
        }
    }
    Ok(())
}

/// Golden-section search for the maximum of `h` on `[a, b]`, starting knowledge `x0` (kept if
/// better); 80 steps shrink the bracket by 0.618⁸⁰ ≈ 2e-17.
fn golden_max(h: &dyn Fn(f64) -> Result<f64, ChebyshevError>, a: f64, b: f64, x0: f64) -> Result<f64, ChebyshevError> {
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut a, mut b) = (a, b);
    let mut c = b - R * (b - a);
    let mut d = a + R * (b - a);
    let (mut hc, mut hd) = (h(c)?, h(d)?);
    for _ in 0..80 {
        if b - a <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE) {
            break;
        }
        if hc >= hd {
            b = d;
            (d, hd) = (c, hc);
            c = b - R * (b - a);
            hc = h(c)?;
        } else {
            a = c;
            (c, hc) = (d, hd);
            d = a + R * (b - a);
            hd = h(d)?;
        }
    }
    let mut best = (x0, h(x0)?);
    for x in [a, b, c, d] {
        let hx = h(x)?;
        if hx > best.1 {
            best = (x, hx);
        }
    }
    Ok(best.0)
}

/// A scalar nonlinearity of a model: a force characteristic `F(u)` acting on the scalar
/// argument `u = gᵀ q` (g = ∂u/∂q at the undisturbed motion). Its potential contributes the
/// generalised force `−F(u) g`, so a slope k of F adds `k g gᵀ` to C.
#[derive(Clone)]
pub struct ScalarNonlinearity {
    /// The element's name.
    pub name: String,
    /// ∂u/∂q at q = 0, one entry per coordinate.
    pub g: Vec<f64>,
    /// The slope of F at u = 0 already contained in the model's C (the Taylor linearisation).
    pub taylor_slope: f64,
    /// F(u), N (or N·m), at the parameter values it was made for.
    pub force: Arc<dyn Fn(f64) -> f64 + Send + Sync>,
}

impl fmt::Debug for ScalarNonlinearity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ScalarNonlinearity")
            .field("name", &self.name)
            .field("g", &self.g)
            .field("taylor_slope", &self.taylor_slope)
            .finish_non_exhaustive()
    }
}

/// How a nonlinearity is replaced by a slope at the amplitude A of its argument.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Linearisation {
    /// The best uniform (Chebyshev) slope on [−A, A] (Remez).
    #[default]
    Chebyshev,
    /// The Taylor slope at u = 0, whatever A is (the linear equations themselves).
    Taylor,
    /// The secant `(F(A) − F(−A)) / 2A`: the slope that matches the force at the ends of the
    /// range (a point-wise linearisation at the amplitude, for comparison).
    Secant,
}

/// The slope of `nl` over `[−a, a]` by `method`.
pub fn equivalent_slope(
    nl: &ScalarNonlinearity,
    a: f64,
    method: Linearisation,
    opts: &RemezOptions,
) -> Result<f64, ChebyshevError> {
    if a <= 0.0 {
        return Ok(nl.taylor_slope);
    }
    let f = |u: f64| (nl.force)(u);
    match method {
        Linearisation::Taylor => Ok(nl.taylor_slope),
        Linearisation::Secant => Ok((f(a) - f(-a)) / (2.0 * a)),
        Linearisation::Chebyshev => {
            let fit = if is_odd(&f, a) { best_odd_linear(&f, a, opts)? } else { best_linear(&f, a, opts)? };
            Ok(fit.slope)
        }
    }
}

/// The equivalent linear system `M, B, C + Σ (k_i − k_taylor,i) g_i g_iᵀ` for the slopes `k_i`.
pub fn equivalent_system(lin: &LinearMatrices, nls: &[ScalarNonlinearity], slopes: &[f64]) -> LinearMatrices {
    let mut c = lin.c.clone();
    for (nl, k) in nls.iter().zip(slopes) {
        let dk = k - nl.taylor_slope;
        let g = DVector::from_column_slice(&nl.g);
        c += &g * g.transpose() * dk;
    }
    LinearMatrices { m: lin.m.clone(), b: lin.b.clone(), c }
}

/// Options of the limit-cycle search.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitCycleOptions {
    /// The coordinate whose amplitude A is the unknown (the mode shape is normalised on it).
    pub coord: usize,
    /// Scanned amplitudes of that coordinate, SI: `lo..hi`, geometric grid.
    pub range: (f64, f64),
    /// Grid points of the scan.
    pub points: usize,
    /// Relative tolerance of the amplitude (Brent).
    pub rel_tol: f64,
    /// Cap on the mode-shape iterations at one amplitude.
    pub mode_iterations: usize,
    pub method: Linearisation,
    pub remez: RemezOptions,
}

impl Default for LimitCycleOptions {
    fn default() -> Self {
        LimitCycleOptions {
            coord: 0,
            range: (1e-5, 0.1),
            points: 48,
            rel_tol: 1e-8,
            mode_iterations: 50,
            method: Linearisation::Chebyshev,
            remez: RemezOptions::default(),
        }
    }
}

/// The equivalent system at one amplitude, with the self-consistent critical mode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EquivalentState {
    /// Amplitude of the chosen coordinate, SI.
    pub amplitude: f64,
    /// `h_max` of the equivalent system, 1/s.
    pub h_max: f64,
    /// The critical root λ (largest real part, Im ≥ 0).
    pub re: f64,
    pub im: f64,
    /// Amplitudes of every coordinate `A |v_k| / |v_c|`, SI.
    pub coord_amplitudes: Vec<f64>,
    /// Amplitudes A_i of the nonlinearities' arguments.
    pub argument_amplitudes: Vec<f64>,
    /// Their equivalent slopes k_i.
    pub slopes: Vec<f64>,
    /// Mode-shape iterations used.
    pub mode_iterations: usize,
}

/// An algebraic limit cycle: an amplitude where `h_max` of the equivalent system is zero.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlgebraicLimitCycle {
    pub state: EquivalentState,
    /// `|Im λ| / 2π` at the cycle, Hz.
    pub frequency_hz: f64,
    pub period_s: f64,
    /// True when `h_max` falls through zero as the amplitude grows (small oscillations grow to
    /// it, large ones decay to it).
    pub stable: bool,
}

/// The critical root of `lin`: largest real part, Im ≥ 0, with its position vector.
fn critical_root(lin: &LinearMatrices) -> Result<(C64, Vec<C64>), ChebyshevError> {
    let n = lin.n();
    let e = eig_linear(lin, Vectors::Right)?;
    let right = e.right.as_ref().expect("right vectors were asked for");
    let j = (0..e.values.len())
        .filter(|&j| e.values[j].im >= 0.0)
        .max_by(|&i, &j| e.values[i].re.total_cmp(&e.values[j].re).then(e.values[i].im.total_cmp(&e.values[j].im)))
        .ok_or_else(|| ChebyshevError::BadInput("the system has no roots".into()))?;
    Ok((e.values[j], (0..n).map(|i| right[(i, j)]).collect()))
}

/// The equivalent system at amplitude `amplitude` of coordinate `opts.coord`, iterating the mode
/// shape: start from `start` (or the critical mode of `lin`), form `A_i = A |g_iᵀ v| / |v_c|`,
/// the slopes, the system, its critical mode, until the normalised mode changes by less than
/// 1e-10 (or `opts.mode_iterations`).
pub fn equivalent_state(
    lin: &LinearMatrices,
    nls: &[ScalarNonlinearity],
    amplitude: f64,
    opts: &LimitCycleOptions,
) -> Result<EquivalentState, ChebyshevError> {
    let n = lin.n();
    if opts.coord >= n {
        return Err(ChebyshevError::BadInput(format!("coordinate index {} out of 0..{n}", opts.coord)));
    }
    if let Some(nl) = nls.iter().find(|nl| nl.g.len() != n) {
        return Err(ChebyshevError::BadInput(format!(
            "nonlinearity `{}` has {} entries in g, the model {n} coordinates",
            nl.name,
            nl.g.len()
        )));
    }
    let normalise = |v: &[C64]| -> Result<Vec<C64>, ChebyshevError> {
        let vc = v[opts.coord];
        if vc.norm() <= 1e-12 * v.iter().map(|z| z.norm()).fold(0.0, f64::max) {
            return Err(ChebyshevError::BadInput(format!(
                "the critical mode does not move coordinate {} (cannot normalise the amplitude on it)",
                opts.coord
            )));
        }
        Ok(v.iter().map(|z| z / vc).collect())
    };
    let (_, v0) = critical_root(lin)?;
    let mut v = normalise(&v0)?;
    let mut iterations = 0;
    loop {
        iterations += 1;
        let args: Vec<f64> =
            nls.iter().map(|nl| amplitude * nl.g.iter().zip(&v).map(|(g, z)| z * *g).sum::<C64>().norm()).collect();
        let slopes: Vec<f64> = nls
            .iter()
            .zip(&args)
            .map(|(nl, &a)| equivalent_slope(nl, a, opts.method, &opts.remez))
            .collect::<Result<_, _>>()?;
        let eq = equivalent_system(lin, nls, &slopes);
        let (lambda, w) = critical_root(&eq)?;
        let w = normalise(&w)?;
        let change = w.iter().zip(&v).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        v = w;
        if change <= 1e-10 || iterations >= opts.mode_iterations {
            return Ok(EquivalentState {
                amplitude,
                h_max: lambda.re,
                re: lambda.re,
                im: lambda.im,
                coord_amplitudes: v.iter().map(|z| amplitude * z.norm()).collect(),
                argument_amplitudes: args,
                slopes,
                mode_iterations: iterations,
            });
        }
    }
}

/// Every algebraic limit cycle in `opts.range` (ascending amplitude): the zeros of
/// `h_max(A)` of the equivalent system, bracketed on a geometric grid and refined by Brent.
pub fn limit_cycles(
    lin: &LinearMatrices,
    nls: &[ScalarNonlinearity],
    opts: &LimitCycleOptions,
) -> Result<Vec<AlgebraicLimitCycle>, ChebyshevError> {
    let (lo, hi) = opts.range;
    if !(lo > 0.0 && hi > lo && hi.is_finite() && opts.points >= 2) {
        return Err(ChebyshevError::BadInput(format!(
            "the amplitude scan needs 0 < lo < hi and at least 2 points, got {lo}..{hi} with {} points",
            opts.points
        )));
    }
    let grid: Vec<f64> = (0..opts.points).map(|k| lo * (hi / lo).powf(k as f64 / (opts.points - 1) as f64)).collect();
    let h: Vec<f64> =
        grid.iter().map(|&a| equivalent_state(lin, nls, a, opts).map(|s| s.h_max)).collect::<Result<_, _>>()?;
    let mut cycles = Vec::new();
    for k in 0..grid.len() - 1 {
        if h[k] == 0.0 || h[k].signum() == h[k + 1].signum() {
            continue;
        }
        // Brent's closure reports eigen failures as AnalysisError; a Chebyshev failure is kept
        // aside and returned as itself.
        let mut failure = None;
        let mut margin = |a: f64| match equivalent_state(lin, nls, a, opts) {
            Ok(s) => Ok(s.h_max),
            Err(ChebyshevError::Analysis(e)) => Err(e),
            Err(e) => {
                let msg = e.to_string();
                failure = Some(e);
                Err(AnalysisError::BadInput(msg))
            }
        };
        let root = brent(&mut margin, grid[k], grid[k + 1], h[k], h[k + 1], opts.rel_tol);
        if let Some(e) = failure {
            return Err(e);
        }
        let state = equivalent_state(lin, nls, root?, opts)?;
        let frequency_hz = state.im.abs() / (2.0 * std::f64::consts::PI);
        cycles.push(AlgebraicLimitCycle {
            frequency_hz,
            period_s: if frequency_hz > 0.0 { 1.0 / frequency_hz } else { f64::INFINITY },
            stable: h[k] > 0.0,
            state,
        });
    }
    Ok(cycles)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> RemezOptions {
        RemezOptions::default()
    }

    #[test]
    fn cubic_has_the_closed_form_fit() {
        // u³ on [−A, A]: e = u³ − k u with k = 3A²/4 has e(A/2) = A³/8 − 3A³/8 = −A³/4 and
        // e(A) = A³/4, alternating at −A, −A/2, A/2, A: the best fit, error A³/4.
        for a in [0.3, 1.0, 2.5] {
            let f = |u: f64| u * u * u;
            for fit in [best_linear(&f, a, &opts()).unwrap(), best_odd_linear(&f, a, &opts()).unwrap()] {
                // 1e-9 relative: the exchange stops at rel_tol 1e-9 of the levelled error.
                assert!((fit.slope - 0.75 * a * a).abs() <= 1e-9 * a * a, "{fit:?}");
                // The intercept is 0 for odd F; the exchange leaves ~rel_tol · E of it.
                assert!(fit.intercept.abs() <= 1e-9 * a * a * a, "{fit:?}");
                assert!((fit.max_error - a * a * a / 4.0).abs() <= 1e-8 * a * a * a, "{fit:?}");
            }
        }
    }

    #[test]
    fn dead_band_has_the_hand_derived_fit() {
        // F = k0 (|u| − δ)₊ sign u, odd, so the fit is k u. On [0, A], A > δ, the error
        // e = F − k u is −k u on [0, δ] (extreme −kδ at u = δ) and linear on [δ, A] up to
        // e(A) = k0 (A − δ) − k A. Alternation at −A, −δ, δ, A needs e(A) = kδ:
        //   k = k0 (A − δ)/(A + δ),  E = k0 δ (A − δ)/(A + δ).
        let (k0, delta) = (1e7, 0.008);
        let f = move |u: f64| k0 * (u.abs() - delta).max(0.0) * u.signum();
        for a in [0.009, 0.012, 0.03] {
            let k = k0 * (a - delta) / (a + delta);
            let e = k0 * delta * (a - delta) / (a + delta);
            for fit in [best_linear(&f, a, &opts()).unwrap(), best_odd_linear(&f, a, &opts()).unwrap()] {
                // 1e-8 relative: rel_tol 1e-9 of the exchange plus the kink located by golden
                // section to ~1e-16 A.
                assert!((fit.slope - k).abs() <= 1e-8 * k, "A = {a}: {} vs {k}", fit.slope);
                assert!((fit.max_error - e).abs() <= 1e-8 * e, "A = {a}: {} vs {e}", fit.max_error);
            }
        }
        // Inside the clearance F ≡ 0: slope 0, no error.
        let fit = best_odd_linear(&f, 0.005, &opts()).unwrap();
        assert_eq!((fit.slope, fit.max_error), (0.0, 0.0));
    }

    #[test]
    fn tanh_saturation_matches_a_dense_minimax_scan() {
        // F = tanh(u) on [−2, 2]: no closed form. Cross-check: for each k on a fine grid the
        // error max_u |tanh u − k u| (dense in u), minimised over k by golden section; the
        // minimax slope and error must agree with Remez.
        let a = 2.0;
        let f = |u: f64| u.tanh();
        let fit = best_linear(&f, a, &opts()).unwrap();
        let us: Vec<f64> = (0..=20000).map(|i| -a + 2.0 * a * i as f64 / 20000.0).collect();
        let worst = |k: f64| us.iter().map(|&u| (u.tanh() - k * u).abs()).fold(0.0, f64::max);
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..100 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if worst(m1) < worst(m2) { hi = m2 } else { lo = m1 }
        }
        let k_scan = 0.5 * (lo + hi);
        // The grid step 2e-4 bounds the scan's error in the maximum by ~|e'|·1e-4 ≈ 1e-4 at
        // worst; near the interior extremum e' = 0, so the error term is second order (~1e-8).
        assert!((fit.slope - k_scan).abs() < 1e-5, "{} vs {k_scan}", fit.slope);
        assert!((fit.max_error - worst(k_scan)).abs() < 1e-6, "{} vs {}", fit.max_error, worst(k_scan));
        assert!(fit.intercept.abs() < 1e-12);
        // The reference is ±A and the interior extremum ±u*, tanh'(u*) = k: sech²(u*) = k. A
        // smooth extremum is located only to ~sqrt(rel_tol) ≈ 3e-5 (the error is flat there).
        let u_star = (1.0 / fit.slope.sqrt()).acosh();
        assert!(fit.reference.iter().any(|&r| (r.abs() - u_star).abs() < 1e-4), "{:?} vs {u_star}", fit.reference);
    }

    #[test]
    fn an_asymmetric_table_gets_an_intercept() {
        // F = u for u < 0, 3u for u ≥ 0 on [−1, 1]: F − (a + b u) with b = 2 is −u·1 + ... :
        // e(−1) = −1 − a + 2 = 1 − a, e(0) = −a, e(1) = 3 − a − 2 = 1 − a; alternation
        // (−1, 0, 1) needs 1 − a = a, a = 1/2, E = 1/2.
        let f = |u: f64| if u < 0.0 { u } else { 3.0 * u };
        let fit = best_linear(&f, 1.0, &opts()).unwrap();
        assert!((fit.slope - 2.0).abs() < 1e-9 && (fit.intercept - 0.5).abs() < 1e-9, "{fit:?}");
        assert!((fit.max_error - 0.5).abs() < 1e-9);
        assert!(!is_odd(&f, 1.0));
    }

    #[test]
    fn bad_input_and_the_iteration_cap_are_errors() {
        let f = |u: f64| u * u * u;
        assert!(matches!(best_linear(&f, 0.0, &opts()), Err(ChebyshevError::BadInput(_))));
        assert!(matches!(best_linear(&f, f64::NAN, &opts()), Err(ChebyshevError::BadInput(_))));
        let g = |u: f64| if u > 0.5 { f64::NAN } else { u };
        assert!(matches!(best_linear(&g, 1.0, &opts()), Err(ChebyshevError::NotFinite { .. })));
        // One exchange is not enough for u³ from the Chebyshev start (−1, 0, 1), where the
        // levelled error is 0 and the true one 1/4.
        let capped = RemezOptions { max_iterations: 1, ..opts() };
        assert!(matches!(best_linear(&f, 1.0, &capped), Err(ChebyshevError::NoConvergence { iterations: 1, .. })));
    }

    /// One mass on a linear spring-damper with negative damping −c and a cubic spring:
    /// m ẍ − c ẋ + k x + k3 x³ = 0 has no limit cycle (cubic stiffness does not damp), so h_max
    /// of the equivalent system stays c/2m > 0 for every amplitude.
    #[test]
    fn stiffness_alone_gives_no_cycle() {
        let lin = LinearMatrices {
            m: DMatrix::from_element(1, 1, 1.0),
            b: DMatrix::from_element(1, 1, -0.2),
            c: DMatrix::from_element(1, 1, 4.0),
        };
        let nl = ScalarNonlinearity {
            name: "cubic".into(),
            g: vec![1.0],
            taylor_slope: 0.0,
            force: Arc::new(|u: f64| 2.0 * u * u * u),
        };
        let o = LimitCycleOptions { range: (1e-3, 10.0), points: 12, ..Default::default() };
        assert!(limit_cycles(&lin, std::slice::from_ref(&nl), &o).unwrap().is_empty());
        // Equivalent slope at amplitude 2: (3/4)·2·A² = 6, so C_eq = 10 and λ = 0.1 ± i sqrt(10 − 0.01).
        let s = equivalent_state(&lin, &[nl], 2.0, &o).unwrap();
        assert!((s.slopes[0] - 6.0).abs() < 1e-8 && (s.re - 0.1).abs() < 1e-12);
        assert!((s.im - (10.0_f64 - 0.01).sqrt()).abs() < 1e-9, "{s:?}");
    }
}
