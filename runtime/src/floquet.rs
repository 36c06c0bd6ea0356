//! Floquet analysis of periodic systems: the monodromy matrix, its multipliers, the
//! characteristic exponents and the stability verdict; the critical speed of a periodic system.
//!
//! For `ẋ = f(t, x)` with `f(t + T, ·) = f(t, ·)` and a trajectory `x(t)` from `x(t0) = x0`, the
//! monodromy matrix is `Φ(t0 + T)` of the variational equations
//!
//! ```text
//!   Φ̇ = J(t, x(t)) Φ,   Φ(t0) = I,   J = ∂f/∂x,
//! ```
//!
//! integrated together with `ẋ = f(t, x)` by the runtime's [`Dopri5`] (state `(x, Φ)` of length
//! `N + N²`, Φ row-major), so that the integrator's error control covers Φ itself. The Jacobian
//! is formed by central differences of the right-hand side, column j from
//! `(f(x + h_j e_j) − f(x − h_j e_j)) / (2 h_j)` with `h_j = ε^{1/3} max(|x_j|, jacobian_scale)`:
//! truncation error O(h²) (exact for a right-hand side linear in x, such as the linearised
//! system about x = 0), rounding error O(ε/h), balanced at `h ∝ ε^{1/3}` (Nocedal & Wright,
//! *Numerical Optimization*, §8.1). The alternative, columnwise finite differences of the flow
//! `(φ_T(x0 + h e_j) − φ_T(x0 − h e_j)) / 2h`, divides the integrator's tolerance-level error in
//! each trajectory by h, so its accuracy is about `rtol / h` — orders of magnitude worse at the
//! same cost; it is not used.
//!
//! Floquet's theorem (Yakubovich & Starzhinskii, *Linear Differential Equations with Periodic
//! Coefficients*, ch. II): the periodic solution (or, for a linear system, the zero solution) is
//! asymptotically stable when every multiplier ρ (eigenvalue of Φ, by [`crate::eigen::eig`])
//! has `|ρ| < 1`; the characteristic exponents are `μ = ln(ρ)/T` (principal complex logarithm,
//! `Im μ` defined modulo `2π/T`), and `max Re μ = ln(max |ρ|)/T` plays the role of the margin
//! `h_max` of [`crate::stability`]: for constant coefficients it equals `max Re λ(A)`, since then
//! `Φ = exp(A T)` and `ρ = exp(λ T)`. Multipliers below about `1e-15 · max |ρ|` (strongly damped
//! modes over a long period) are rounding noise of Φ: their moduli and exponents carry no digits. For an autonomous system about a periodic orbit one
//! multiplier is 1 (the direction of the flow); the verdict then counts only as orbital when
//! that multiplier is set aside by the caller.
//!
//! After [`monodromy`] or [`propagate`]: every entry of Φ is finite and was integrated to the
//! tolerances of [`FloquetOptions::integrate`]. After [`critical_speed`]: `max Re μ` has been
//! sampled on a uniform speed grid, each change of sign bracketed and refined by Brent's method
//! ([`crate::stability::brent`]) to the relative tolerance asked for.

use std::fmt;

use nalgebra::DMatrix;
use serde::Serialize;

use crate::eigen::{AnalysisError, C64, Vectors, eig};
use crate::first_order::FirstOrder;
use crate::integrate::{Dopri5, IntegrateError, Options, Output, Problem, Stats};
use crate::model::SecondOrder;
use crate::stability::{CrossingKind, brent};

/// Why a Floquet analysis failed.
#[derive(Clone, Debug, PartialEq)]
pub enum FloquetError {
    /// The variational equations could not be integrated (the error names time and component).
    Integrate(IntegrateError),
    /// The eigenvalues of the monodromy matrix could not be computed.
    Eigen(AnalysisError),
    /// An unusable argument, said in words.
    BadInput(String),
    /// A failure at a given forward speed (m/s) during a speed scan.
    AtSpeed { speed: f64, source: Box<FloquetError> },
}

impl FloquetError {
    fn at_speed(self, speed: f64) -> FloquetError {
        match self {
            FloquetError::AtSpeed { .. } => self,
            e => FloquetError::AtSpeed { speed, source: Box::new(e) },
        }
    }
}

impl fmt::Display for FloquetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FloquetError::Integrate(e) => write!(f, "integrating the variational equations: {e}"),
            FloquetError::Eigen(e) => write!(f, "eigenvalues of the monodromy matrix: {e}"),
            FloquetError::BadInput(s) => f.write_str(s),
            FloquetError::AtSpeed { speed, source } => write!(f, "at speed {speed} m/s: {source}"),
        }
    }
}
impl std::error::Error for FloquetError {}

impl From<IntegrateError> for FloquetError {
    fn from(e: IntegrateError) -> Self {
        FloquetError::Integrate(e)
    }
}
impl From<AnalysisError> for FloquetError {
    fn from(e: AnalysisError) -> Self {
        FloquetError::Eigen(e)
    }
}

/// Tolerances of the monodromy computation.
#[derive(Clone, Debug, PartialEq)]
pub struct FloquetOptions {
    /// Error control of the integration of `(x, Φ)` (default rtol 1e-10, atol 1e-12: Φ starts
    /// at I, entries of order 1, so multipliers come out to about 1e-9).
    pub integrate: Options,
    /// Floor of the central-difference step scale, in the SI unit of each state component
    /// (default 1: steps `6e-6 · max(|x_j|, 1)`, far inside the flange clearance and the
    /// creep saturation of the rail models).
    pub jacobian_scale: f64,
    /// `max Re μ` at or below this (1/s) counts as stable (default 1e-7: above the error of
    /// ln|ρ|/T that the default tolerances leave, so marginal systems — conservative ones,
    /// rigid-body modes — do not produce spurious verdicts or crossings).
    pub neutral_tol: f64,
}

impl Default for FloquetOptions {
    fn default() -> Self {
        FloquetOptions {
            integrate: Options { rtol: 1e-10, atol: 1e-12, ..Options::default() },
            jacobian_scale: 1.0,
            neutral_tol: 1e-7,
        }
    }
}

/// The state after one period and the monodromy matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Propagated {
    /// `x(t0 + T)`.
    pub x_end: Vec<f64>,
    /// `Φ(t0 + T) = ∂x(t0 + T)/∂x0`.
    pub monodromy: DMatrix<f64>,
    /// Work of the integration (evaluations count whole augmented right-hand sides, each
    /// `2N + 1` evaluations of f).
    pub stats: Stats,
}

/// `ẋ = f(t, x)` together with `Φ̇ = J Φ` (see the module docs).
struct Variational<'a, P: ?Sized> {
    inner: &'a mut P,
    n: usize,
    scale: f64,
    xp: Vec<f64>,
    fp: Vec<f64>,
    fm: Vec<f64>,
    /// Row-major Jacobian.
    jac: Vec<f64>,
}

impl<P: Problem + ?Sized> Problem for Variational<'_, P> {
    fn dim(&self) -> usize {
        self.n + self.n * self.n
    }
    fn rhs_into(&mut self, t: f64, z: &[f64], zdot: &mut [f64]) -> Result<(), IntegrateError> {
        let n = self.n;
        let (x, phi) = z.split_at(n);
        let (xdot, phidot) = zdot.split_at_mut(n);
        self.inner.rhs_into(t, x, xdot)?;
        self.xp.copy_from_slice(x);
        for (j, &xj) in x.iter().enumerate() {
            let h = f64::EPSILON.cbrt() * xj.abs().max(self.scale);
            self.xp[j] = xj + h;
            let up = self.xp[j];
            self.inner.rhs_into(t, &self.xp, &mut self.fp)?;
            self.xp[j] = xj - h;
            let down = self.xp[j];
            self.inner.rhs_into(t, &self.xp, &mut self.fm)?;
            self.xp[j] = xj;
            // The representable step, not h, so that the division does not add an error.
            let width = up - down;
            for i in 0..n {
                self.jac[i * n + j] = (self.fp[i] - self.fm[i]) / width;
            }
        }
        for i in 0..n {
            let row = &self.jac[i * n..(i + 1) * n];
            for k in 0..n {
                let mut s = 0.0;
                for (l, &a) in row.iter().enumerate() {
                    s += a * phi[l * n + k];
                }
                phidot[i * n + k] = s;
            }
        }
        Ok(())
    }
    fn state_name(&self, i: usize) -> String {
        let n = self.n;
        if i < n {
            self.inner.state_name(i)
        } else {
            let (r, c) = ((i - n) / n, (i - n) % n);
            format!("monodromy[{}][{}] (∂{}/∂{}(t0))", r, c, self.inner.state_name(r), self.inner.state_name(c))
        }
    }
}

/// Integrates the trajectory from `(t0, x0)` over one period `period` together with its
/// variational equations; returns `x(t0 + T)` and the monodromy matrix.
pub fn propagate<P: Problem + ?Sized>(
    problem: &mut P,
    t0: f64,
    x0: &[f64],
    period: f64,
    opts: &FloquetOptions,
) -> Result<Propagated, FloquetError> {
    let n = problem.dim();
    if x0.len() != n {
        return Err(FloquetError::BadInput(format!("the initial state has {} components, the system {n}", x0.len())));
    }
    if n == 0 {
        return Err(FloquetError::BadInput("the system has no state components".into()));
    }
    if !(period.is_finite() && period > 0.0) {
        return Err(FloquetError::BadInput(format!("the period must be finite and > 0 s, got {period}")));
    }
    if !(opts.jacobian_scale.is_finite() && opts.jacobian_scale > 0.0) {
        return Err(FloquetError::BadInput(format!(
            "the Jacobian step scale must be finite and > 0, got {}",
            opts.jacobian_scale
        )));
    }
    let mut z0 = vec![0.0; n + n * n];
    z0[..n].copy_from_slice(x0);
    for i in 0..n {
        z0[n + i * n + i] = 1.0;
    }
    let mut var = Variational {
        inner: problem,
        n,
        scale: opts.jacobian_scale,
        xp: vec![0.0; n],
        fp: vec![0.0; n],
        fm: vec![0.0; n],
        jac: vec![0.0; n * n],
    };
    let sol =
        Dopri5::new(opts.integrate.clone()).solve(&mut var, t0, &z0, t0 + period, Output::Times(vec![]), &mut [])?;
    let z = &sol.x_final;
    Ok(Propagated { x_end: z[..n].to_vec(), monodromy: DMatrix::from_row_slice(n, n, &z[n..]), stats: sol.stats })
}

/// The monodromy matrix `Φ(t0 + T)` of the trajectory from `(t0, x0)` (see [`propagate`]).
pub fn monodromy<P: Problem + ?Sized>(
    problem: &mut P,
    t0: f64,
    x0: &[f64],
    period: f64,
    opts: &FloquetOptions,
) -> Result<DMatrix<f64>, FloquetError> {
    Ok(propagate(problem, t0, x0, period, opts)?.monodromy)
}

/// The Floquet multipliers (eigenvalues of the monodromy matrix), largest modulus first (ties:
/// larger real part, then larger imaginary part first).
pub fn multipliers(monodromy: &DMatrix<f64>) -> Result<Vec<C64>, FloquetError> {
    let mut values = eig(monodromy, Vectors::None)?.values;
    values.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.re.total_cmp(&a.re)).then(b.im.total_cmp(&a.im)));
    Ok(values)
}

/// The characteristic exponents `μ = ln(ρ)/T` (principal logarithm: `Im μ ∈ (−π/T, π/T]`), in
/// the order of `multipliers`. A zero multiplier gives `Re μ = −∞`.
pub fn exponents(multipliers: &[C64], period: f64) -> Vec<C64> {
    multipliers.iter().map(|r| C64::new(r.norm().ln() / period, r.im.atan2(r.re) / period)).collect()
}

/// One multiplier with its exponent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Multiplier {
    pub re: f64,
    pub im: f64,
    pub modulus: f64,
    /// `Re μ = ln|ρ|/T`, 1/s.
    pub exponent_re: f64,
    /// `Im μ = arg ρ / T`, rad/s (modulo 2π/T).
    pub exponent_im: f64,
}

/// The Floquet analysis of one period (`rail floquet --json` prints it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FloquetReport {
    pub period_s: f64,
    /// Largest modulus first.
    pub multipliers: Vec<Multiplier>,
    /// `max |ρ|`.
    pub max_modulus: f64,
    /// `max Re μ = ln(max |ρ|)/T`, 1/s (the periodic counterpart of `h_max`).
    pub max_exponent: f64,
    /// `max Re μ ≤ neutral_tol`, i.e. `max |ρ| ≤ exp(neutral_tol · T)` (≈ `max |ρ| < 1`).
    pub stable: bool,
}

/// The report of a monodromy matrix over period `period`.
pub fn report(monodromy: &DMatrix<f64>, period: f64, neutral_tol: f64) -> Result<FloquetReport, FloquetError> {
    let rho = multipliers(monodromy)?;
    let mu = exponents(&rho, period);
    let multipliers: Vec<Multiplier> = rho
        .iter()
        .zip(&mu)
        .map(|(r, m)| Multiplier { re: r.re, im: r.im, modulus: r.norm(), exponent_re: m.re, exponent_im: m.im })
        .collect();
    let max_modulus = multipliers.first().map_or(0.0, |m| m.modulus);
    let max_exponent = max_modulus.ln() / period;
    Ok(FloquetReport { period_s: period, multipliers, max_modulus, max_exponent, stable: max_exponent <= neutral_tol })
}

/// Monodromy, multipliers, exponents and verdict of the trajectory from `(t0, x0)`.
pub fn floquet<P: Problem + ?Sized>(
    problem: &mut P,
    t0: f64,
    x0: &[f64],
    period: f64,
    opts: &FloquetOptions,
) -> Result<FloquetReport, FloquetError> {
    let phi = monodromy(problem, t0, x0, period, opts)?;
    report(&phi, period, opts.neutral_tol)
}

/// The Floquet analysis of a model's undisturbed motion `x = 0` at forward speed `speed`, with
/// period `wavelength / speed` (a periodic input of wavelength L passes at ω = 2πV/L). `x = 0`
/// must be a solution: true when the only periodic inputs vary coefficients (the normal load),
/// not when they force the motion (a track irregularity). The model's speed is left at `speed`.
pub fn model_floquet<M: SecondOrder>(
    system: &mut FirstOrder<M>,
    speed: f64,
    wavelength: f64,
    opts: &FloquetOptions,
) -> Result<FloquetReport, FloquetError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(FloquetError::BadInput(format!("the speed must be finite and > 0 m/s, got {speed}")));
    }
    if !(wavelength.is_finite() && wavelength > 0.0) {
        return Err(FloquetError::BadInput(format!("the wavelength must be finite and > 0 m, got {wavelength}")));
    }
    system.model_mut().set_speed(speed);
    let x0 = vec![0.0; system.dim()];
    floquet(system, 0.0, &x0, wavelength / speed, opts)
}

/// How [`critical_speed`] scans and refines.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicCriticalOptions {
    /// Speed range (lo, hi), m/s, lo > 0.
    pub range: (f64, f64),
    /// Grid points including both ends (≥ 2). Each costs one monodromy matrix.
    pub samples: usize,
    /// Relative tolerance of each crossing.
    pub rel_tol: f64,
    pub floquet: FloquetOptions,
}

impl Default for PeriodicCriticalOptions {
    fn default() -> Self {
        PeriodicCriticalOptions {
            range: crate::stability::DEFAULT_SPEED_RANGE,
            samples: 30,
            rel_tol: 1e-6,
            floquet: FloquetOptions::default(),
        }
    }
}

/// One change of the Floquet verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PeriodicCrossing {
    pub speed: f64,
    pub kind: CrossingKind,
    /// The multiplier of largest modulus there (modulus ≈ 1).
    pub multiplier_re: f64,
    pub multiplier_im: f64,
    pub period_s: f64,
}

/// The result of a Floquet speed scan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PeriodicCritical {
    pub range: [f64; 2],
    pub samples: usize,
    pub unstable_at_start: bool,
    /// The first loss of stability, the low end of the range when already unstable there,
    /// `None` when stable over the whole range.
    pub critical_speed: Option<f64>,
    pub crossings: Vec<PeriodicCrossing>,
}

/// The critical speed of a periodic system: scans `max Re μ − neutral_tol` (see
/// [`FloquetReport::max_exponent`]) over the grid, `at_speed(V)` giving the Floquet report at
/// speed V, and refines each change of sign by Brent's method.
pub fn critical_speed_by<F>(mut at_speed: F, opts: &PeriodicCriticalOptions) -> Result<PeriodicCritical, FloquetError>
where
    F: FnMut(f64) -> Result<FloquetReport, FloquetError>,
{
    let (lo, hi) = opts.range;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
        return Err(FloquetError::BadInput(format!("bad speed range {lo}..{hi}: need finite 0 < lo < hi")));
    }
    if opts.samples < 2 {
        return Err(FloquetError::BadInput(format!("at least 2 samples are needed, got {}", opts.samples)));
    }
    if !(opts.rel_tol > 0.0 && opts.rel_tol < 0.1) {
        return Err(FloquetError::BadInput(format!("rel_tol must be in (0, 0.1), got {}", opts.rel_tol)));
    }
    let tol = opts.floquet.neutral_tol;
    let n = opts.samples;
    let grid: Vec<f64> = (0..n).map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64).collect();
    let mut values = Vec::with_capacity(n);
    for &v in &grid {
        values.push(at_speed(v).map_err(|e| e.at_speed(v))?.max_exponent - tol);
    }
    // Brent works on AnalysisError; a Floquet failure inside is kept aside and returned.
    let mut inner_error: Option<FloquetError> = None;
    let mut crossings = Vec::new();
    for k in 1..n {
        let (a, b) = (values[k - 1] > 0.0, values[k] > 0.0);
        if a == b {
            continue;
        }
        let mut excess = |v: f64| -> Result<f64, AnalysisError> {
            match at_speed(v) {
                Ok(r) => Ok(r.max_exponent - tol),
                Err(e) => {
                    inner_error = Some(e.at_speed(v));
                    Err(AnalysisError::BadInput(String::new()))
                }
            }
        };
        let found = brent(&mut excess, grid[k - 1], grid[k], values[k - 1], values[k], opts.rel_tol);
        if let Some(e) = inner_error.take() {
            return Err(e);
        }
        let v = found?;
        let r = at_speed(v).map_err(|e| e.at_speed(v))?;
        let top = r.multipliers.first();
        crossings.push(PeriodicCrossing {
            speed: v,
            kind: if b { CrossingKind::Loss } else { CrossingKind::Regain },
            multiplier_re: top.map_or(0.0, |m| m.re),
            multiplier_im: top.map_or(0.0, |m| m.im),
            period_s: r.period_s,
        });
    }
    let unstable_at_start = values[0] > 0.0;
    let critical_speed = if unstable_at_start {
        Some(lo)
    } else {
        crossings.iter().find(|c| c.kind == CrossingKind::Loss).map(|c| c.speed)
    };
    Ok(PeriodicCritical { range: [lo, hi], samples: n, unstable_at_start, critical_speed, crossings })
}

/// The critical speed of a model's undisturbed motion under a periodic input of wavelength
/// `wavelength` (period L/V at each speed, see [`model_floquet`]); the model's speed is
/// restored afterwards.
pub fn critical_speed<M: SecondOrder>(
    system: &mut FirstOrder<M>,
    wavelength: f64,
    opts: &PeriodicCriticalOptions,
) -> Result<PeriodicCritical, FloquetError> {
    let original = system.model().speed();
    let result = critical_speed_by(|v| model_floquet(system, v, wavelength, &opts.floquet), opts);
    system.model_mut().set_speed(original);
    result
}

impl fmt::Display for FloquetReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "period T = {:.6e} s", self.period_s)?;
        writeln!(
            f,
            "{:>4} {:>14} {:>14} {:>12} {:>14} {:>14}",
            "#", "Re rho", "Im rho", "|rho|", "Re mu 1/s", "Im mu rad/s"
        )?;
        for (k, m) in self.multipliers.iter().enumerate() {
            writeln!(
                f,
                "{:>4} {:>14.6e} {:>14.6e} {:>12.8} {:>14.6e} {:>14.6e}",
                k + 1,
                m.re,
                m.im,
                m.modulus,
                m.exponent_re,
                m.exponent_im
            )?;
        }
        writeln!(
            f,
            "max |rho| = {:.8}, max Re mu = {:.6e} 1/s: {}",
            self.max_modulus,
            self.max_exponent,
            if self.stable { "stable" } else { "unstable" }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::spectrum_distance;
    use crate::integrate::FnProblem;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn constant_coefficients_give_exp_lambda_t() {
        // A = [[0, 1, 0], [−ω², −2ζω, 1], [0, 0, −a]]: eigenvalues −ζω ± iω√(1−ζ²) and −a
        // (block upper triangular). ω = 3, ζ = 0.1, a = 0.5, T = 1.3.
        let (w, z, a, period) = (3.0_f64, 0.1_f64, 0.5_f64, 1.3_f64);
        let mut p = FnProblem::new(&["y", "v", "u"], |_t, x: &[f64], d: &mut [f64]| {
            d[0] = x[1];
            d[1] = -w * w * x[0] - 2.0 * z * w * x[1] + x[2];
            d[2] = -a * x[2];
        });
        let phi = monodromy(&mut p, 0.0, &[0.0; 3], period, &FloquetOptions::default()).unwrap();
        let rho = multipliers(&phi).unwrap();
        let wd = w * (1.0 - z * z).sqrt();
        let lambdas = [C64::new(-z * w, wd), C64::new(-z * w, -wd), C64::new(-a, 0.0)];
        let expected: Vec<C64> = lambdas.iter().map(|l| (l * period).exp()).collect();
        // rtol 1e-10 over ~100 steps and a well-conditioned eigenproblem: 1e-8 leaves margin.
        let d = spectrum_distance(&expected, &rho, 1.0).unwrap();
        assert!(d < 1e-8, "distance {d:e}: {rho:?} vs {expected:?}");
        // Largest modulus first: |exp(−0.3·1.3)| = 0.677 > exp(−0.65) = 0.522.
        assert!(close(rho[0].norm(), (-z * w * period).exp(), 1e-8));
        let mu = exponents(&rho, period);
        assert!(close(mu[0].re, -z * w, 1e-8) && close(mu[2].re, -a, 1e-8), "{mu:?}");
    }

    #[test]
    fn scalar_periodic_coefficient() {
        // x' = (a + b cos t) x: x(2π) = exp(∫₀^{2π} (a + b cos t) dt) x(0) = exp(2π a) x(0).
        let (a, b) = (-0.1, 1.0);
        let mut p = FnProblem::new(&["x"], move |t, x: &[f64], d: &mut [f64]| d[0] = (a + b * t.cos()) * x[0]);
        let period = 2.0 * std::f64::consts::PI;
        let r = floquet(&mut p, 0.0, &[0.0], period, &FloquetOptions::default()).unwrap();
        // |ρ| ≈ 0.53: rtol 1e-10 per step, 1e-9 absolute.
        assert!(close(r.max_modulus, (2.0 * std::f64::consts::PI * a).exp(), 1e-9), "{r:?}");
        assert!(close(r.max_exponent, a, 1e-9));
        assert!(r.stable);
    }

    #[test]
    fn nonlinear_trajectory_monodromy() {
        // x' = −x³ from x0: x(t) = x0/√(1 + 2x0²t), so Φ(T) = ∂x(T)/∂x0 = (1 + 2x0²T)^(−3/2)
        // — the Jacobian −3x² must follow the trajectory.
        let mut p = FnProblem::new(&["x"], |_t, x: &[f64], d: &mut [f64]| d[0] = -x[0].powi(3));
        let (x0, period) = (0.8_f64, 2.0_f64);
        let prop = propagate(&mut p, 0.0, &[x0], period, &FloquetOptions::default()).unwrap();
        let s = 1.0 + 2.0 * x0 * x0 * period;
        assert!(close(prop.x_end[0], x0 / s.sqrt(), 1e-9), "{:?}", prop.x_end);
        // Central differences with h = 6e-6: truncation (h²/6)·|f'''| = 6e-12 relative, plus the
        // integration error: 1e-8.
        assert!(close(prop.monodromy[(0, 0)], s.powf(-1.5), 1e-8), "{}", prop.monodromy);
    }

    /// Damped Mathieu `x'' + c x' + (δ + ε cos t) x = 0` as a first-order system.
    fn mathieu(delta: f64, eps: f64, c: f64) -> FnProblem<impl FnMut(f64, &[f64], &mut [f64])> {
        FnProblem::new(&["x", "v"], move |t, x: &[f64], d: &mut [f64]| {
            d[0] = x[1];
            d[1] = -c * x[1] - (delta + eps * t.cos()) * x[0];
        })
    }

    #[test]
    fn mathieu_liouville_and_first_tongue_boundary() {
        let period = 2.0 * std::f64::consts::PI;
        let opts = FloquetOptions::default();
        // Liouville: det Φ(T) = exp(∫ tr J) = exp(−cT).
        let c = 0.05;
        let phi = monodromy(&mut mathieu(0.4, 0.3, c), 0.0, &[0.0; 2], period, &opts).unwrap();
        assert!(close(phi.determinant(), (-c * period).exp(), 1e-9), "{}", phi.determinant());

        // Undamped: the upper boundary of the first instability tongue (period-2T solutions,
        // tr Φ = −2) is δ = 1/4 + ε/2 − ε²/8 − ε³/32 + O(ε⁴) (Nayfeh & Mook, *Nonlinear
        // Oscillations*, §5.2: Lindstedt–Poincaré on Mathieu's equation). Bisection on δ for
        // tr Φ(δ) = −2 with ε = 0.1: inside the tongue tr Φ < −2.
        let eps = 0.1;
        let trace =
            |delta: f64| monodromy(&mut mathieu(delta, eps, 0.0), 0.0, &[0.0; 2], period, &opts).unwrap().trace();
        let (mut lo, mut hi) = (0.27, 0.33);
        assert!(trace(lo) < -2.0 && trace(hi) > -2.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if trace(mid) < -2.0 { lo = mid } else { hi = mid }
        }
        let series = 0.25 + eps / 2.0 - eps * eps / 8.0 - eps.powi(3) / 32.0;
        // The neglected O(ε⁴) term is 1e-4 times a coefficient below 1: 1e-5 (the bisection
        // width is 6e-11, the integration error in the trace about 1e-9).
        assert!(close(0.5 * (lo + hi), series, 1e-5), "boundary {} vs series {series}", 0.5 * (lo + hi));
        // Inside the tongue (δ = 1/4): growth rate σ = √(ε²/4 − (δ − 1/4)²) = ε/2 to first order
        // (averaging), so max|ρ| = exp(σ T); unstable.
        let r = floquet(&mut mathieu(0.25, eps, 0.0), 0.0, &[0.0; 2], period, &opts).unwrap();
        assert!(!r.stable);
        // The O(ε²) correction of σ relative to ε/2 is O(ε): 15 % of the exponent.
        assert!(close(r.max_exponent, eps / 2.0, 0.15 * eps / 2.0), "{}", r.max_exponent);
    }

    #[test]
    fn critical_speed_of_a_hand_written_periodic_system() {
        // x' = (V − V0 + b cos(2πV t/L)) x: ρ = exp((V − V0) T), loss of stability at V = V0
        // whatever b and L (the cosine integrates to zero over T = L/V).
        let (v0, b, wavelength) = (37.0, 5.0, 20.0);
        let opts = PeriodicCriticalOptions { range: (10.0, 100.0), samples: 10, ..Default::default() };
        let result = critical_speed_by(
            |v| {
                let om = 2.0 * std::f64::consts::PI * v / wavelength;
                let mut p = FnProblem::new(&["x"], move |t, x: &[f64], d: &mut [f64]| {
                    d[0] = (v - v0 + b * (om * t).cos()) * x[0]
                });
                floquet(&mut p, 0.0, &[0.0], wavelength / v, &opts.floquet)
            },
            &opts,
        )
        .unwrap();
        assert!(!result.unstable_at_start);
        assert_eq!(result.crossings.len(), 1);
        // The crossing is where V − V0 = neutral_tol (1e-7), refined to rel_tol 1e-6, with
        // max Re μ accurate to ~1e-9: 1e-4 m/s.
        let vc = result.critical_speed.unwrap();
        assert!(close(vc, v0, 1e-4), "{vc}");
        assert_eq!(result.crossings[0].kind, CrossingKind::Loss);
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut p = FnProblem::new(&["x"], |_t, x: &[f64], d: &mut [f64]| d[0] = x[0]);
        let opts = FloquetOptions::default();
        assert!(matches!(monodromy(&mut p, 0.0, &[0.0], 0.0, &opts), Err(FloquetError::BadInput(_))));
        assert!(matches!(monodromy(&mut p, 0.0, &[0.0, 1.0], 1.0, &opts), Err(FloquetError::BadInput(_))));
        // A blow-up names the component of the monodromy matrix or of the state.
        let mut q = FnProblem::new(&["x"], |_t, x: &[f64], d: &mut [f64]| d[0] = x[0] * x[0]);
        let err = monodromy(&mut q, 0.0, &[1.0], 2.0, &opts).unwrap_err();
        assert!(matches!(err, FloquetError::Integrate(_)), "{err}");
    }
}
