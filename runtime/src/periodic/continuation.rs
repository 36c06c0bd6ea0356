//! Pseudo-arclength continuation of periodic orbits in the parameter, the bifurcation diagram
//! and the nonlinear critical speed.
//!
//! Unknowns `u = (x0 without its section component, T, λ)`, each scaled (x0 by ‖x0‖∞ of the
//! starting orbit, T by its period, λ by the width of the range) so that the arclength weighs
//! them alike. Equations: `F(u) = φ_T(x0; λ) − x0 = 0` (N) and, for the corrector, the
//! arclength condition `τᵀ (u − u_pred) = 0`, τ the unit tangent, the null vector of `∂F/∂u`
//! (found from `[∂F/∂u; τ_prevᵀ] τ = e_last`). `∂F/∂x0` and `∂F/∂T` come from the monodromy
//! matrix (see [`super::shooting`]), `∂F/∂λ` from central differences of the flow in λ. Since
//! λ is an unknown, a fold of the branch (dλ/ds = 0) is an ordinary point of these equations
//! and is passed; it shows as a sign change of the tangent's λ component.

use plotters::prelude::*;
use serde::Serialize;

use super::shooting::{Evaluation, PeriodicOrbit, ShootingOptions, evaluate, finish, inf_norm, newton_matrix};
use super::{Family, ParameterLabel, PeriodicError};
use crate::integrate::{Dopri5, Output};
use nalgebra::{DMatrix, DVector};

/// How [`continuation`] steps.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuationOptions {
    /// The parameter range; the branch ends where it leaves it.
    pub range: (f64, f64),
    /// Initial, smallest and largest step in scaled arclength.
    pub step: f64,
    pub step_min: f64,
    pub step_max: f64,
    /// +1: start towards larger λ, −1: towards smaller.
    pub direction: f64,
    pub max_points: usize,
    /// The branch ends when its largest amplitude falls below this fraction of the starting
    /// orbit's (the orbit shrinks into a Hopf point).
    pub min_amplitude_fraction: f64,
    /// Corrector iterations per step before the step is halved.
    pub max_corrector: usize,
    /// Tolerances and the integration of each orbit.
    pub shooting: ShootingOptions,
    /// The linear critical value, drawn in the diagram when given.
    pub linear_critical: Option<f64>,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        ContinuationOptions {
            range: (f64::NEG_INFINITY, f64::INFINITY),
            step: 0.05,
            step_min: 1e-4,
            step_max: 0.1,
            direction: -1.0,
            max_points: 200,
            min_amplitude_fraction: 0.02,
            max_corrector: 8,
            shooting: ShootingOptions::default(),
            linear_critical: None,
        }
    }
}

/// One orbit on the branch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchPoint {
    pub parameter: f64,
    /// max |x_i| over the period, per amplitude component (SI).
    pub amplitude: Vec<f64>,
    pub period: f64,
    pub stable: bool,
    pub max_nontrivial_modulus: f64,
}

/// The branch of periodic orbits against the parameter (`rail bifurcation --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BifurcationDiagram {
    pub parameter: String,
    pub names: Vec<String>,
    /// In order along the branch.
    pub points: Vec<BranchPoint>,
    /// Parameter values of the folds (refined by a parabola through three points).
    pub folds: Vec<f64>,
    /// Lowest parameter value with a stable limit cycle on the branch (a fold where a stable
    /// branch turns, else the lowest stable point); `None` when no point is stable.
    pub nonlinear_critical: Option<f64>,
    pub linear_critical: Option<f64>,
    /// Why the branch ended.
    pub end: String,
}

/// Scaling of the unknowns.
struct Scales {
    x: f64,
    t: f64,
    lambda: f64,
}

/// Continues the orbit `start` (from [`super::shoot`] at the system's current parameter) along
/// its branch (see the module docs). Failures of single corrector steps shorten the step; the
/// branch ends (and says why in `end`) when the step falls below `step_min`, at the ends of
/// the range, when the orbit shrinks away, or after `max_points`. The system's parameter is
/// restored afterwards.
pub fn continuation<P: Family>(
    p: &mut P,
    start: &PeriodicOrbit,
    opts: &ContinuationOptions,
) -> Result<BifurcationDiagram, PeriodicError> {
    let saved = p.parameter();
    let result = run(p, start, opts);
    p.set_parameter(saved);
    result
}

fn run<P: Family>(
    p: &mut P,
    start: &PeriodicOrbit,
    opts: &ContinuationOptions,
) -> Result<BifurcationDiagram, PeriodicError> {
    let (lo, hi) = opts.range;
    let n = p.dim();
    let s = opts.shooting.section;
    if lo.is_nan() || hi.is_nan() || lo >= hi || start.x_section.len() != n || !(opts.step > 0.0 && opts.step_min > 0.0)
    {
        return Err(PeriodicError::BadInput(format!(
            "continuation needs lo < hi, positive steps and a starting orbit of this system (range {lo}..{hi})"
        )));
    }
    let width = if (hi - lo).is_finite() { hi - lo } else { start.parameter.abs().max(1.0) };
    let sc = Scales { x: inf_norm(&start.x_section).max(f64::MIN_POSITIVE), t: start.period, lambda: width };
    let a0 = start.amplitude.iter().fold(0.0_f64, |a, b| a.max(*b));
    let mut u = pack(&start.x_section, start.period, start.parameter, s, &sc);
    let mut points = vec![point(start)];
    let mut arclength = vec![0.0];
    let mut tau_lambda = vec![opts.direction.signum()];
    let mut tau = DVector::zeros(n + 1);
    tau[n] = opts.direction.signum();
    // Tangent at the start, oriented along the requested direction.
    let (e, dl) = eval_all(p, &u, s, &sc, &opts.shooting)?;
    tau = tangent(&e, &dl, s, &sc, &tau).ok_or_else(|| PeriodicError::SingularJacobian {
        parameter: start.parameter,
        label: ParameterLabel::of(p),
        iteration: 0,
    })?;
    let mut ds = opts.step;
    let end;
    loop {
        if points.len() >= opts.max_points {
            end = format!("{} points", opts.max_points);
            break;
        }
        let pred = &u + &tau * ds;
        match correct(p, &pred, &tau, s, &sc, opts) {
            Ok((un, e, dl, iterations)) => {
                let (x, t, lambda) = unpack(&un, n, s, &sc);
                if !(lo..=hi).contains(&lambda) {
                    end = format!("left the range at {lambda}");
                    break;
                }
                if t > 20.0 * start.period {
                    end = format!("period {t} s, twenty times the start's (towards a homoclinic orbit)");
                    break;
                }
                // The orbit passed through the equilibrium: the state on the section turned
                // to the opposite side (the mirror orbit, half a period on). The branch was
                // born there, at a Hopf point.
                let through_zero = u.rows(0, n - 1).dot(&un.rows(0, n - 1)) < 0.0;
                if through_zero {
                    end = format!("the orbit shrank through the equilibrium at {lambda} (a Hopf point)");
                    break;
                }
                let Some(tn) = tangent(&e, &dl, s, &sc, &tau) else {
                    end = format!("singular continuation matrix at {lambda}");
                    break;
                };
                p.set_parameter(lambda);
                let residual = inf_norm(e.residual.as_slice());
                let orbit = finish(p, x, t, &e, iterations, residual, &opts.shooting)?;
                arclength.push(arclength.last().copied().unwrap_or(0.0) + (&un - &u).norm());
                tau_lambda.push(tn[n]);
                points.push(point(&orbit));
                (u, tau) = (un, tn);
                if iterations <= 2 {
                    ds = (ds * 1.5).min(opts.step_max);
                } else if iterations >= 5 {
                    ds *= 0.7;
                }
                let a = orbit.amplitude.iter().fold(0.0_f64, |a, b| a.max(*b));
                if a < opts.min_amplitude_fraction * a0 {
                    end = format!("the orbit shrank to amplitude {a:.3e} at {lambda} (a Hopf point)");
                    break;
                }
            }
            Err(err) => {
                ds *= 0.5;
                if ds < opts.step_min {
                    end = format!("the corrector failed with the smallest step: {err}");
                    break;
                }
            }
        }
    }
    let folds = folds(&points, &arclength, &tau_lambda);
    let nonlinear_critical = lowest_stable(&points, &folds);
    Ok(BifurcationDiagram {
        parameter: p.parameter_name(),
        names: start.names.clone(),
        points,
        folds,
        nonlinear_critical,
        linear_critical: opts.linear_critical,
        end,
    })
}

fn point(o: &PeriodicOrbit) -> BranchPoint {
    BranchPoint {
        parameter: o.parameter,
        amplitude: o.amplitude.clone(),
        period: o.period,
        stable: o.stable,
        max_nontrivial_modulus: o.max_nontrivial_modulus,
    }
}

fn pack(x: &[f64], t: f64, lambda: f64, s: usize, sc: &Scales) -> DVector<f64> {
    let mut v: Vec<f64> = x.iter().enumerate().filter(|(i, _)| *i != s).map(|(_, v)| v / sc.x).collect();
    v.push(t / sc.t);
    v.push(lambda / sc.lambda);
    DVector::from_vec(v)
}

fn unpack(u: &DVector<f64>, n: usize, s: usize, sc: &Scales) -> (Vec<f64>, f64, f64) {
    let mut x = vec![0.0; n];
    let mut k = 0;
    for (i, xi) in x.iter_mut().enumerate() {
        if i != s {
            *xi = u[k] * sc.x;
            k += 1;
        }
    }
    (x, u[n - 1] * sc.t, u[n] * sc.lambda)
}

/// F, its monodromy and `∂F/∂λ` (unscaled) at `u`. The section component of x0 is the level.
fn eval_all<P: Family>(
    p: &mut P,
    u: &DVector<f64>,
    s: usize,
    sc: &Scales,
    opts: &ShootingOptions,
) -> Result<(Evaluation, DVector<f64>), PeriodicError> {
    let n = p.dim();
    let (mut x, t, lambda) = unpack(u, n, s, sc);
    x[s] = opts.level;
    if t.is_nan() || t <= 0.0 {
        return Err(PeriodicError::BadInput(format!("the period became {t} s")));
    }
    p.set_parameter(lambda);
    let e = evaluate(p, &x, t, &opts.floquet)?;
    // Central differences in λ: truncation O(h²), and each end point carries the
    // integration error (rtol), so h ~ 1e-4 of the scale keeps the error near rtol/h ≈ 1e-6.
    let h = 1e-4 * lambda.abs().max(sc.lambda * 1e-2);
    let mut ends = [vec![], vec![]];
    for (k, l) in [lambda + h, lambda - h].into_iter().enumerate() {
        p.set_parameter(l);
        let sol = Dopri5::new(opts.floquet.integrate.clone()).solve(p, 0.0, &x, t, Output::Times(vec![]), &mut []);
        ends[k] = sol
            .map_err(|source| PeriodicError::Integrate {
                parameter: l,
                label: ParameterLabel::of(p),
                stage: "∂F/∂λ",
                source,
            })?
            .x_final;
    }
    p.set_parameter(lambda);
    let dl = DVector::from_iterator(n, ends[0].iter().zip(&ends[1]).map(|(a, b)| (a - b) / (2.0 * h)));
    Ok((e, dl))
}

/// `∂F/∂u` in scaled unknowns (N × (N + 1)).
fn scaled_jacobian(e: &Evaluation, dl: &DVector<f64>, s: usize, sc: &Scales) -> DMatrix<f64> {
    let n = e.residual.len();
    let j = newton_matrix(e, s);
    let mut js = DMatrix::zeros(n, n + 1);
    for c in 0..n - 1 {
        js.set_column(c, &(j.column(c) * sc.x));
    }
    js.set_column(n - 1, &(j.column(n - 1) * sc.t));
    js.set_column(n, &(dl * sc.lambda));
    js
}

/// The unit null vector of `∂F/∂u`, oriented like `prev`.
fn tangent(e: &Evaluation, dl: &DVector<f64>, s: usize, sc: &Scales, prev: &DVector<f64>) -> Option<DVector<f64>> {
    let n = e.residual.len();
    let js = scaled_jacobian(e, dl, s, sc);
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n + 1)).copy_from(&js);
    a.set_row(n, &prev.transpose());
    let mut rhs = DVector::zeros(n + 1);
    rhs[n] = 1.0;
    let t = a.lu().solve(&rhs)?;
    let norm = t.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    let t = t / norm;
    Some(if t.dot(prev) < 0.0 { -t } else { t })
}

/// Newton on `[F(u); τᵀ(u − pred)] = 0` from the predictor.
#[allow(clippy::type_complexity)]
fn correct<P: Family>(
    p: &mut P,
    pred: &DVector<f64>,
    tau: &DVector<f64>,
    s: usize,
    sc: &Scales,
    opts: &ContinuationOptions,
) -> Result<(DVector<f64>, Evaluation, DVector<f64>, usize), PeriodicError> {
    let n = p.dim();
    let mut u = pred.clone();
    for iteration in 0..=opts.max_corrector {
        let (e, dl) = eval_all(p, &u, s, sc, &opts.shooting)?;
        let (x, _, lambda) = unpack(&u, n, s, sc);
        let norm = inf_norm(e.residual.as_slice());
        let tolerance = opts.shooting.tol * inf_norm(&x);
        if norm <= tolerance {
            return Ok((u, e, dl, iteration));
        }
        if iteration == opts.max_corrector {
            return Err(PeriodicError::NewtonNoConvergence {
                parameter: lambda,
                label: ParameterLabel::of(p),
                iterations: iteration,
                residual: norm,
                tolerance,
            });
        }
        let js = scaled_jacobian(&e, &dl, s, sc);
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n + 1)).copy_from(&js);
        a.set_row(n, &tau.transpose());
        let mut g = DVector::zeros(n + 1);
        g.rows_mut(0, n).copy_from(&e.residual);
        g[n] = tau.dot(&(&u - pred));
        let delta = a.lu().solve(&(-g)).ok_or_else(|| PeriodicError::SingularJacobian {
            parameter: lambda,
            label: ParameterLabel::of(p),
            iteration: iteration + 1,
        })?;
        u += delta;
    }
    unreachable!("the loop returns at iteration max_corrector")
}

/// Folds: sign changes of dλ/ds between consecutive points, refined by the vertex of the
/// parabola λ(s) through the three points around the turn.
fn folds(points: &[BranchPoint], s: &[f64], tau_lambda: &[f64]) -> Vec<f64> {
    let mut out = vec![];
    for k in 1..points.len() {
        if tau_lambda[k - 1] * tau_lambda[k] >= 0.0 {
            continue;
        }
        // The extreme one of the two points as the centre, its neighbours around it.
        let lam = |i: usize| points[i].parameter;
        let turning_down = tau_lambda[k - 1] < 0.0;
        let mut c = if (lam(k) < lam(k - 1)) == turning_down { k } else { k - 1 };
        c = c.clamp(1, points.len().saturating_sub(2).max(1));
        if c + 1 >= points.len() {
            out.push(lam(c));
            continue;
        }
        let (s0, s1, s2) = (s[c - 1], s[c], s[c + 1]);
        let (l0, l1, l2) = (lam(c - 1), lam(c), lam(c + 1));
        // Newton's divided differences: λ ≈ l0 + d1 (s − s0) + d2 (s − s0)(s − s1).
        let d1 = (l1 - l0) / (s1 - s0);
        let d2 = ((l2 - l1) / (s2 - s1) - d1) / (s2 - s0);
        if d2.abs() < 1e-300 {
            out.push(l1);
            continue;
        }
        let sv = 0.5 * (s0 + s1) - d1 / (2.0 * d2);
        out.push(l0 + d1 * (sv - s0) + d2 * (sv - s0) * (sv - s1));
    }
    out
}

/// The lowest λ with a stable cycle: the lowest stable point; lower still, where the stable
/// branch ends: a fold next to it, or, between a stable point and an unstable neighbour, the λ
/// where the largest nontrivial multiplier modulus reaches 1 (linear interpolation).
fn lowest_stable(points: &[BranchPoint], folds: &[f64]) -> Option<f64> {
    let mut best = points.iter().filter(|p| p.stable).map(|p| p.parameter).reduce(f64::min)?;
    for w in points.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.stable == b.stable {
            continue;
        }
        let (ma, mb) = (a.max_nontrivial_modulus, b.max_nontrivial_modulus);
        let f = if (mb - ma).abs() > 0.0 { ((1.0 - ma) / (mb - ma)).clamp(0.0, 1.0) } else { 0.5 };
        best = best.min(a.parameter + f * (b.parameter - a.parameter));
    }
    // A fold bounds the stable branch from below when the stable branch turns there.
    let step = points.windows(2).map(|w| (w[1].parameter - w[0].parameter).abs()).fold(0.0_f64, f64::max);
    let fold = folds.iter().copied().filter(|f| *f <= best && best - *f <= step).fold(f64::INFINITY, f64::min);
    Some(best.min(fold))
}

impl BifurcationDiagram {
    /// SVG of the largest amplitude of component `which` against the parameter: stable points
    /// joined by solid lines, the others (unstable, or neutral within `neutral_tol`) by dashed
    /// ones, the linear critical value as a vertical
    /// line.
    pub fn to_svg(&self, which: usize, unit: &str, parameter_unit: &str) -> Result<String, PeriodicError> {
        if which >= self.names.len() {
            return Err(PeriodicError::BadInput(format!("no amplitude component {which}")));
        }
        let mut out = String::new();
        self.draw(&mut out, which, unit, parameter_unit)
            .map_err(|e| PeriodicError::BadInput(format!("drawing the bifurcation diagram failed: {e}")))?;
        Ok(out)
    }

    fn draw(
        &self,
        out: &mut String,
        which: usize,
        unit: &str,
        parameter_unit: &str,
    ) -> Result<(), Box<dyn std::error::Error + '_>> {
        let root = SVGBackend::with_string(out, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut x0 = self.points.iter().map(|p| p.parameter).fold(f64::INFINITY, f64::min);
        let mut x1 = self.points.iter().map(|p| p.parameter).fold(f64::NEG_INFINITY, f64::max);
        if let Some(l) = self.linear_critical {
            (x0, x1) = (x0.min(l), x1.max(l));
        }
        if !x0.is_finite() {
            (x0, x1) = (0.0, 1.0);
        }
        let pad = 0.05 * (x1 - x0).max(1e-9);
        let y1 = self.points.iter().map(|p| p.amplitude[which]).fold(0.0_f64, f64::max).max(1e-12) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("limit cycles: amplitude of {} against {}", self.names[which], self.parameter),
                ("sans-serif", 20),
            )
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0 - pad..x1 + pad, 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc(format!("{}, {parameter_unit}", self.parameter))
            .y_desc(format!("max |{}|, {unit}", self.names[which]))
            .draw()?;
        // Runs of equal stability, each joined to the next point so the curve is unbroken.
        let mut k = 0;
        while k + 1 < self.points.len() {
            let stable = self.points[k].stable;
            let mut e = k + 1;
            while e + 1 < self.points.len() && self.points[e].stable == stable {
                e += 1;
            }
            let pts: Vec<(f64, f64)> = self.points[k..=e].iter().map(|p| (p.parameter, p.amplitude[which])).collect();
            if stable {
                chart
                    .draw_series(LineSeries::new(pts, BLUE.stroke_width(2)))?
                    .label("stable")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, RED.stroke_width(2)))?
                    .label("not stable (unstable or neutral)")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
            }
            k = e;
        }
        chart.draw_series(
            self.points.iter().map(|p| Circle::new((p.parameter, p.amplitude[which]), 2, BLACK.filled())),
        )?;
        if let Some(l) = self.linear_critical {
            chart
                .draw_series(LineSeries::new(vec![(l, 0.0), (l, y1)], BLACK.stroke_width(1)))?
                .label(format!("linear critical {l:.3}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::hopf::Hopf;
    use super::super::shoot;
    use super::*;
    use std::f64::consts::PI;

    /// Loose integration for speed: rtol 1e-8 leaves about 1e-7 on the orbits.
    fn shooting() -> ShootingOptions {
        let mut o = ShootingOptions { tol: 1e-6, ..ShootingOptions::default() };
        o.floquet.integrate.rtol = 1e-8;
        o.floquet.integrate.atol = 1e-10;
        o
    }

    #[test]
    fn subcritical_branch_passes_the_fold() {
        // Subcritical form (see `hopf`): outer stable cycle r² = (1 + sqrt(1 + 4μ))/2 from
        // μ = −0.1 downwards to the fold μ = −1/4, r² = 1/2, then the inner unstable one
        // r² = (1 − sqrt(1 + 4μ))/2 with μ growing again.
        let mut p = Hopf { mu: -0.1, omega: 2.0 * PI, subcritical: true };
        let r = ((1.0 + 0.6_f64.sqrt()) / 2.0).sqrt();
        let start = shoot(&mut p, &[0.0, -r], 1.0, &shooting()).unwrap();
        let opts = ContinuationOptions {
            range: (-0.4, -0.05),
            shooting: shooting(),
            max_points: 40,
            ..ContinuationOptions::default()
        };
        let d = continuation(&mut p, &start, &opts).unwrap();
        assert_eq!(d.folds.len(), 1, "{d:#?}");
        // The parabola through three points with steps ≲ 0.1 of the scaled arclength: λ(s) is
        // smooth, the vertex error is third order in the step; 2e-3 of the width 0.35 keeps it
        // honest.
        assert!((d.folds[0] + 0.25).abs() < 2e-3, "{:?}", d.folds);
        assert!((d.nonlinear_critical.unwrap() + 0.25).abs() < 2e-3);
        // Every point lies on its closed-form branch: stable ones outside r² = 1/2.
        for pt in &d.points {
            let disc = (1.0 + 4.0 * pt.parameter).max(0.0).sqrt();
            let r2 = pt.amplitude[0] * pt.amplitude[0];
            let want = if r2 > 0.5 { (1.0 + disc) / 2.0 } else { (1.0 - disc) / 2.0 };
            // Newton tolerance 1e-6 on the state, the integration 1e-8.
            assert!((r2 - want).abs() < 1e-5, "{pt:?}");
            if (r2 - 0.5).abs() > 0.02 {
                assert_eq!(pt.stable, r2 > 0.5, "{pt:?}");
            }
        }
        assert_eq!(p.mu, -0.1, "parameter restored");
        assert!(d.to_svg(0, "-", "-").unwrap().contains("<svg"));
    }

    #[test]
    fn supercritical_branch_ends_at_the_hopf_point() {
        // r = sqrt(μ) from μ = 0.25 down to the Hopf point μ = 0; stable all along.
        let mut p = Hopf { mu: 0.25, omega: 2.0 * PI, subcritical: false };
        let start = shoot(&mut p, &[0.0, -0.5], 1.0, &shooting()).unwrap();
        let opts = ContinuationOptions {
            range: (-0.1, 0.3),
            shooting: shooting(),
            min_amplitude_fraction: 0.2,
            ..ContinuationOptions::default()
        };
        let d = continuation(&mut p, &start, &opts).unwrap();
        assert!(d.folds.is_empty());
        for pt in &d.points {
            // Newton stops at a residual of 1e-6 · ‖x0‖; the state error is the residual over
            // 1 − ρ, ρ = exp(−2μT) the contraction, ≥ 1 − 2μ = 0.98 near the end (μ ≈ 0.01): 5e-5.
            assert!((pt.amplitude[0] - pt.parameter.sqrt()).abs() < 5e-5, "{pt:?}");
            // Nontrivial multiplier exp(−2μ T), T = 1 s; stable below 1 − 1e-4.
            assert!(pt.stable || (-2.0 * pt.parameter).exp() > 1.0 - 2e-4, "{pt:?}");
        }
        // The branch stops once the amplitude is below 0.2 · 0.5 = 0.1, i.e. μ < 0.01.
        let last = d.points.last().unwrap();
        assert!(last.parameter < 0.01 && last.parameter > 0.0, "{last:?} {}", d.end);
        assert!(d.end.contains("Hopf point"), "{}", d.end);
    }
}
