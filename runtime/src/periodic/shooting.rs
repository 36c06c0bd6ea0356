//! Periodic orbits by single shooting with Newton's method, and their Floquet multipliers.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::{Family, ParameterLabel, PeriodicError, amplitude_names, integrate_measuring};
use crate::eigen::C64;
use crate::floquet::{self, FloquetOptions, Multiplier};

/// How [`shoot`] iterates.
#[derive(Clone, Debug, PartialEq)]
pub struct ShootingOptions {
    /// State component of the section (the phase condition `x0_section = level`).
    pub section: usize,
    pub level: f64,
    /// Converged when `‖φ_T(x0) − x0‖∞ ≤ tol · ‖x0‖∞` (default 1e-8: a hundred times the
    /// integration tolerance of the default [`FloquetOptions`], rtol 1e-10).
    pub tol: f64,
    pub max_iterations: usize,
    /// The orbit counts as stable when every nontrivial multiplier has modulus below
    /// `1 − neutral_tol` (default 1e-4: above the multipliers' error on the flange model,
    /// where the trivial multiplier comes out 1 − 3e-6 with the variational equations crossing
    /// the dead band's kink; a neutral orbit, e.g. a linear centre, is not called stable).
    pub neutral_tol: f64,
    /// Integration of the trajectory with its variational equations.
    pub floquet: FloquetOptions,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            section: 0,
            level: 0.0,
            tol: 1e-8,
            max_iterations: 20,
            neutral_tol: 1e-4,
            floquet: FloquetOptions::default(),
        }
    }
}

/// A periodic orbit from shooting, with its Floquet multipliers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PeriodicOrbit {
    pub parameter: f64,
    pub names: Vec<String>,
    /// max |x_i| over the period (SI).
    pub amplitude: Vec<f64>,
    pub period: f64,
    /// The state on the section.
    pub x_section: Vec<f64>,
    /// Eigenvalues of the monodromy matrix, largest modulus first.
    pub multipliers: Vec<Multiplier>,
    /// Index in `multipliers` of the trivial multiplier (the one nearest 1).
    pub trivial: usize,
    /// Largest modulus among the others.
    pub max_nontrivial_modulus: f64,
    /// All nontrivial multipliers inside the circle of radius `1 − neutral_tol`: orbitally
    /// asymptotically stable.
    pub stable: bool,
    pub iterations: usize,
    /// `‖φ_T(x0) − x0‖∞` at the solution.
    pub residual: f64,
}

/// One evaluation of the periodicity map.
pub(super) struct Evaluation {
    /// `φ_T(x0) − x0`.
    pub residual: DVector<f64>,
    pub monodromy: DMatrix<f64>,
    /// f at `φ_T(x0)`: the derivative of the end point with respect to T.
    pub f_end: DVector<f64>,
}

/// `φ_T(x0)`, its monodromy matrix and f at the end, at the system's current parameter.
pub(super) fn evaluate<P: Family>(
    p: &mut P,
    x0: &[f64],
    period: f64,
    opts: &FloquetOptions,
) -> Result<Evaluation, PeriodicError> {
    let lambda = p.parameter();
    let label = ParameterLabel::of(p);
    let prop = floquet::propagate(p, 0.0, x0, period, opts).map_err(|source| PeriodicError::Floquet {
        parameter: lambda,
        label: label.clone(),
        source,
    })?;
    let mut f_end = vec![0.0; x0.len()];
    p.rhs_into(period, &prop.x_end, &mut f_end).map_err(|source| PeriodicError::Integrate {
        parameter: lambda,
        label,
        stage: "f at the end of the period",
        source,
    })?;
    let residual = DVector::from_iterator(x0.len(), prop.x_end.iter().zip(x0).map(|(a, b)| a - b));
    Ok(Evaluation { residual, monodromy: prop.monodromy, f_end: DVector::from_vec(f_end) })
}

/// The Newton matrix `[Φ − I without column s | f(φ_T(x0))]` (N × N; the unknowns are x0
/// without its section component, then T).
pub(super) fn newton_matrix(e: &Evaluation, section: usize) -> DMatrix<f64> {
    let n = e.residual.len();
    let mut j = DMatrix::zeros(n, n);
    let mut col = 0;
    for c in 0..n {
        if c == section {
            continue;
        }
        for r in 0..n {
            j[(r, col)] = e.monodromy[(r, c)] - if r == c { 1.0 } else { 0.0 };
        }
        col += 1;
    }
    j.set_column(n - 1, &e.f_end);
    j
}

/// Adds the Newton correction `delta` (x0 without the section component, then T).
pub(super) fn apply(x0: &mut [f64], period: &mut f64, delta: &[f64], section: usize, scale: f64) {
    let mut k = 0;
    for (c, x) in x0.iter_mut().enumerate() {
        if c == section {
            continue;
        }
        *x += scale * delta[k];
        k += 1;
    }
    *period += scale * delta[k];
}

pub(super) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, b| a.max(b.abs()))
}

/// Finds the periodic orbit through the section near `(x0, period)` (e.g. from [`super::detect`])
/// by Newton's method with backtracking, then its amplitudes and Floquet multipliers.
pub fn shoot<P: Family>(
    p: &mut P,
    x0: &[f64],
    period: f64,
    opts: &ShootingOptions,
) -> Result<PeriodicOrbit, PeriodicError> {
    let lambda = p.parameter();
    let label = ParameterLabel::of(p);
    let n = p.dim();
    if x0.len() != n || opts.section >= n || !(period.is_finite() && period > 0.0) {
        return Err(PeriodicError::BadInput(format!(
            "shooting needs a state of {n} components, a section component below {n} and a period > 0 s (got {} components, section {}, period {period})",
            x0.len(),
            opts.section
        )));
    }
    let mut x = x0.to_vec();
    x[opts.section] = opts.level;
    let mut t = period;
    let mut e = evaluate(p, &x, t, &opts.floquet)?;
    let mut norm = inf_norm(e.residual.as_slice());
    let mut iterations = 0;
    loop {
        let tolerance = opts.tol * inf_norm(&x);
        if norm <= tolerance {
            break;
        }
        if iterations >= opts.max_iterations {
            return Err(PeriodicError::NewtonNoConvergence {
                parameter: lambda,
                label,
                iterations,
                residual: norm,
                tolerance,
            });
        }
        iterations += 1;
        let j = newton_matrix(&e, opts.section);
        let delta = j.lu().solve(&(-&e.residual)).ok_or_else(|| PeriodicError::SingularJacobian {
            parameter: lambda,
            label: label.clone(),
            iteration: iterations,
        })?;
        // Backtracking: halve the step while the residual grows (at most 6 times).
        let mut scale = 1.0;
        loop {
            let (mut xn, mut tn) = (x.clone(), t);
            apply(&mut xn, &mut tn, delta.as_slice(), opts.section, scale);
            let trial = if tn > 0.0 { evaluate(p, &xn, tn, &opts.floquet).ok() } else { None };
            if let Some(en) = trial {
                let nn = inf_norm(en.residual.as_slice());
                if nn < norm || scale < 0.02 {
                    (x, t, e, norm) = (xn, tn, en, nn);
                    break;
                }
            } else if scale < 0.02 {
                return Err(PeriodicError::NewtonNoConvergence {
                    parameter: lambda,
                    label,
                    iterations,
                    residual: norm,
                    tolerance: opts.tol * inf_norm(&x),
                });
            }
            scale *= 0.5;
        }
    }
    finish(p, x, t, &e, iterations, norm, opts)
}

/// Amplitudes over one period and the multipliers of `e.monodromy`.
pub(super) fn finish<P: Family>(
    p: &mut P,
    x: Vec<f64>,
    period: f64,
    e: &Evaluation,
    iterations: usize,
    residual: f64,
    shooting: &ShootingOptions,
) -> Result<PeriodicOrbit, PeriodicError> {
    let opts = &shooting.floquet;
    let lambda = p.parameter();
    let label = ParameterLabel::of(p);
    let m = integrate_measuring(p, 0.0, &x, period, None, &opts.integrate).map_err(|source| {
        PeriodicError::Integrate { parameter: lambda, label: label.clone(), stage: "amplitude over the period", source }
    })?;
    let report = floquet::report(&e.monodromy, period, opts.neutral_tol).map_err(|source| PeriodicError::Floquet {
        parameter: lambda,
        label,
        source,
    })?;
    let multipliers = report.multipliers;
    let trivial = trivial_index(&multipliers);
    let max_nontrivial_modulus =
        multipliers.iter().enumerate().filter(|(i, _)| *i != trivial).fold(0.0_f64, |a, (_, m)| a.max(m.modulus));
    Ok(PeriodicOrbit {
        parameter: lambda,
        names: amplitude_names(p),
        amplitude: m.amplitude,
        period,
        x_section: x,
        stable: max_nontrivial_modulus < 1.0 - shooting.neutral_tol,
        multipliers,
        trivial,
        max_nontrivial_modulus,
        iterations,
        residual,
    })
}

/// The multiplier nearest 1 (the flow direction of an autonomous orbit).
fn trivial_index(m: &[Multiplier]) -> usize {
    let d = |m: &Multiplier| (C64::new(m.re, m.im) - C64::new(1.0, 0.0)).norm();
    (0..m.len()).min_by(|&a, &b| d(&m[a]).total_cmp(&d(&m[b]))).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::super::hopf::Hopf;
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn hopf_orbit_and_its_multipliers() {
        // Supercritical, μ = 0.25, ω = 2π: r = 0.5, T = 1 s; the multipliers are 1 (trivial)
        // and exp(−2μT) = exp(−0.5) = 0.60653. Start off the orbit: r = 0.4, T = 1.1.
        let mut p = Hopf { mu: 0.25, omega: 2.0 * PI, subcritical: false };
        let o = shoot(&mut p, &[0.0, -0.4], 1.1, &ShootingOptions::default()).unwrap();
        // Newton to 1e-8 relative on top of rtol 1e-10: 1e-8 on r and T.
        assert!((o.amplitude[0] - 0.5).abs() < 1e-8, "{o:?}");
        assert!((o.amplitude[1] - 0.5).abs() < 1e-8, "{o:?}");
        assert!((o.period - 1.0).abs() < 1e-8, "{o:?}");
        let nontrivial = &o.multipliers[1 - o.trivial];
        // The variational equations at rtol 1e-10 with a central-difference Jacobian
        // (error ~ 1e-10 per entry): 1e-7 on the multipliers.
        assert!((o.multipliers[o.trivial].modulus - 1.0).abs() < 1e-7, "{o:?}");
        assert!((nontrivial.modulus - (-0.5_f64).exp()).abs() < 1e-7, "{o:?}");
        assert!(o.stable);
    }

    #[test]
    fn subcritical_inner_orbit_is_unstable() {
        // Subcritical, μ = −0.1: inner cycle r² = (1 − sqrt(0.6))/2 = 0.112702, radial
        // derivative d(r g)/dr = μ + 3r² − 5r⁴ = −0.1 + 0.338105 − 0.063508 = 0.174597 > 0: the
        // nontrivial multiplier is exp(0.174597 · T), T = 1 s, = 1.190782.
        let mut p = Hopf { mu: -0.1, omega: 2.0 * PI, subcritical: true };
        let r2: f64 = (1.0 - 0.6_f64.sqrt()) / 2.0;
        let o = shoot(&mut p, &[0.0, -0.9 * r2.sqrt()], 1.0, &ShootingOptions::default()).unwrap();
        assert!((o.amplitude[0] - r2.sqrt()).abs() < 1e-8, "{o:?}");
        let g = -0.1 + 3.0 * r2 - 5.0 * r2 * r2;
        // As above: 1e-7.
        assert!((o.multipliers[1 - o.trivial].modulus - g.exp()).abs() < 1e-7, "{o:?}");
        assert!(!o.stable);
    }

    #[test]
    fn newton_failure_reports_the_residual() {
        // μ < 0 in the supercritical form has no orbit at all: Newton cannot converge.
        let mut p = Hopf { mu: -0.2, omega: 2.0 * PI, subcritical: false };
        let opts = ShootingOptions { max_iterations: 4, ..ShootingOptions::default() };
        let err = shoot(&mut p, &[0.0, -0.3], 1.0, &opts).unwrap_err();
        assert!(
            matches!(err, PeriodicError::NewtonNoConvergence { .. } | PeriodicError::SingularJacobian { .. }),
            "{err}"
        );
    }
}
