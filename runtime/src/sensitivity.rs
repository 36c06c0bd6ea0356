//! Eigenvalue sensitivities `∂λ/∂p` for every parameter p, from left and right eigenvectors and
//! the model's exact `∂M/∂p, ∂B/∂p, ∂C/∂p` (DESIGN.md: derived symbolically by codegen).
//!
//! For the quadratic eigenproblem `(λ²M + λB + C) v = 0`, `uᴴ(λ²M + λB + C) = 0`,
//! differentiating and multiplying by uᴴ gives (simple root):
//!
//! `∂λ/∂p = −uᴴ(λ² ∂M + λ ∂B + ∂C) v / uᴴ(2λM + B) v`.
//!
//! v is the position part of the right state vector of `A = [[0, I], [−M⁻¹C, −M⁻¹B]]`; the left
//! state vector `w = (w1, w2)` with `wᴴA = λwᴴ` gives `w1ᴴ = −w2ᴴM⁻¹C/λ` and
//! `w2ᴴM⁻¹(λ²M + λB + C) = 0`, so `u = M⁻ᵀ w2` (M real). After [`eigenvalue_sensitivities`]:
//! for each selected root, ∂λ/∂p and the scaled `p ∂λ/∂p` (the change of λ per unit relative
//! change of p, the seed's inputs to the robust stability criterion `S(α)`).

use std::fmt;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::eigen::{AnalysisError, C64, Vectors, eig, first_order, mass_lu, root_order};
use crate::model::{Linear, LinearExt, LinearMatrices};

/// A root's sensitivity to one parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamSensitivity {
    pub param: String,
    pub unit: String,
    pub value: f64,
    /// `∂Re λ/∂p`, `∂Im λ/∂p` (1/s per unit of p).
    pub d_re: f64,
    pub d_im: f64,
    /// `p ∂Re λ/∂p`, `p ∂Im λ/∂p` (1/s per unit relative change of p).
    pub scaled_re: f64,
    pub scaled_im: f64,
}

/// One root and its sensitivities to every parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RootSensitivity {
    pub re: f64,
    pub im: f64,
    pub freq_hz: f64,
    pub parameters: Vec<ParamSensitivity>,
}

/// Sensitivities of the selected roots (`rail sensitivity --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivityReport {
    pub speed: f64,
    pub roots: Vec<RootSensitivity>,
}

/// A root with its left and right vectors of the quadratic problem, `(λ, u, v)`.
pub type QuadraticEigenpair = (C64, DVector<C64>, DVector<C64>);

/// Left and right vectors of the quadratic problem for every root of `lin`, in the order of
/// the state eigen-solver: `(λ, u, v)` with `uᴴ(λ²M + λB + C) = 0`, `(λ²M + λB + C) v = 0`.
pub fn quadratic_eigenvectors(lin: &LinearMatrices) -> Result<Vec<QuadraticEigenpair>, AnalysisError> {
    let n = lin.n();
    let e = eig(&first_order(lin)?, Vectors::LeftAndRight)?;
    let (right, left) = (e.right.expect("asked for"), e.left.expect("asked for"));
    let lu_t = mass_lu(&lin.m.transpose())?;
    let mut out = Vec::with_capacity(e.values.len());
    for (j, &lambda) in e.values.iter().enumerate() {
        let v = DVector::from_iterator(n, (0..n).map(|i| right[(i, j)]));
        // u = M⁻ᵀ w2: real and imaginary parts solved separately (M is real).
        let w2_re = DVector::from_iterator(n, (0..n).map(|i| left[(n + i, j)].re));
        let w2_im = DVector::from_iterator(n, (0..n).map(|i| left[(n + i, j)].im));
        let (ur, ui) = (lu_t.solve(&w2_re), lu_t.solve(&w2_im));
        let (ur, ui) =
            ur.zip(ui).ok_or(AnalysisError::SingularMass { condition_estimate: f64::INFINITY, speed: None })?;
        let u = DVector::from_iterator(n, (0..n).map(|i| C64::new(ur[i], ui[i])));
        out.push((lambda, u, v));
    }
    Ok(out)
}

fn complex(m: &DMatrix<f64>) -> DMatrix<C64> {
    m.map(|x| C64::new(x, 0.0))
}

/// `∂λ/∂p = −uᴴ(λ²∂M + λ∂B + ∂C)v / uᴴ(2λM + B)v` for one root; errors when the denominator
/// vanishes (a multiple, defective root has no derivative).
pub fn root_sensitivity(
    lin: &LinearMatrices,
    derivative: &LinearMatrices,
    lambda: C64,
    u: &DVector<C64>,
    v: &DVector<C64>,
) -> Result<C64, AnalysisError> {
    let (m, b) = (complex(&lin.m), complex(&lin.b));
    let denom = u.dotc(&((m * (lambda * 2.0) + b) * v));
    let (dm, db, dc) = (complex(&derivative.m), complex(&derivative.b), complex(&derivative.c));
    let numer = u.dotc(&((dm * (lambda * lambda) + db * lambda + dc) * v));
    let scale = u.norm() * v.norm() * (lin.m.norm() * lambda.norm() + lin.b.norm());
    if denom.norm() <= 1e-12 * scale {
        return Err(AnalysisError::BadInput(format!(
            "root {:.6}{:+.6}i is (nearly) defective: uᴴ(2λM + B)v = {:.3e}, no derivative",
            lambda.re,
            lambda.im,
            denom.norm()
        )));
    }
    Ok(-numer / denom)
}

/// Which roots [`eigenvalue_sensitivities`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RootSelection {
    /// Every root with `Im λ ≥ 0` (one of each conjugate pair).
    All,
    /// The `k` roots of largest real part with `Im λ ≥ 0`.
    LeastStable(usize),
    /// Roots with `Re λ ≥ h_max − ε` and `Im λ ≥ 0` (the seed's near-critical set for `S(α)`).
    NearCritical(f64),
}

/// Sensitivities of the selected roots to every parameter of the model, at its current values.
pub fn eigenvalue_sensitivities<T: Linear + ?Sized>(
    model: &T,
    selection: RootSelection,
) -> Result<SensitivityReport, AnalysisError> {
    let speed = model.speed();
    let lin = model.linear();
    let mut roots = quadratic_eigenvectors(&lin).map_err(|e| e.at_speed(speed))?;
    roots.retain(|(l, _, _)| l.im >= 0.0);
    roots.sort_by(|a, b| root_order(&a.0, &b.0));
    let h_max = roots.first().map_or(f64::NEG_INFINITY, |r| r.0.re);
    match selection {
        RootSelection::All => {}
        RootSelection::LeastStable(k) => roots.truncate(k),
        RootSelection::NearCritical(eps) => roots.retain(|r| r.0.re >= h_max - eps),
    }
    let derivatives: Vec<LinearMatrices> = (0..model.n_params()).map(|p| model.linear_param_derivative(p)).collect();
    let mut out = Vec::with_capacity(roots.len());
    for (lambda, u, v) in &roots {
        let mut parameters = Vec::with_capacity(derivatives.len());
        for (p, d) in derivatives.iter().enumerate() {
            let dl = root_sensitivity(&lin, d, *lambda, u, v).map_err(|e| e.at_speed(speed))?;
            let value = model.param(p);
            parameters.push(ParamSensitivity {
                param: model.param_name(p).to_string(),
                unit: model.param_unit(p).to_string(),
                value,
                d_re: dl.re,
                d_im: dl.im,
                scaled_re: value * dl.re,
                scaled_im: value * dl.im,
            });
        }
        out.push(RootSensitivity {
            re: lambda.re,
            im: lambda.im,
            freq_hz: lambda.im.abs() / (2.0 * std::f64::consts::PI),
            parameters,
        });
    }
    Ok(SensitivityReport { speed, roots: out })
}

impl fmt::Display for SensitivityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "eigenvalue sensitivities at V = {} m/s", self.speed)?;
        for r in &self.roots {
            write!(f, "\nroot {:.6} {:+.6}i ({:.4} Hz)", r.re, r.im, r.freq_hz)?;
            write!(f, "\n  {:<12} {:>14} {:>14} {:>14}", "parameter", "p dRe/dp", "p dIm/dp", "dRe/dp")?;
            for p in &r.parameters {
                write!(
                    f,
                    "\n  {:<12} {:>14.6e} {:>14.6e} {:>14.6e} per {}",
                    p.param, p.scaled_re, p.scaled_im, p.d_re, p.unit
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::eig_linear;
    use crate::model::Model;
    use crate::reference::HandModel;

    /// The root of `lin` nearest `target`.
    fn nearest(lin: &LinearMatrices, target: C64) -> C64 {
        let e = eig_linear(lin, Vectors::None).unwrap();
        e.values.into_iter().min_by(|a, b| (a - target).norm().total_cmp(&(b - target).norm())).unwrap()
    }

    #[test]
    fn sensitivities_agree_with_central_differences() {
        // Central differences with step h = 1e-4 |p| have truncation error (h²/6)|λ'''| and
        // rounding error ε|λ|/h; for these smooth, well-separated roots both are below ~1e-8
        // relative, so 1e-5 relative (of the larger of |∂λ/∂p| and |λ|/|p|, which guards
        // parameters λ barely depends on) is a real test of the formula and the left vectors.
        for (mut model, speed) in [
            (HandModel::suspended_wheelset(), 60.0),
            (HandModel::wheelset_chain(3, false), 110.0),
            (HandModel::inverted_top(0.01, 0.02, 9.0, 1.0, 9.81, 0.05), 9.0),
        ] {
            model.set_speed(speed);
            let report = eigenvalue_sensitivities(&model, RootSelection::All).unwrap();
            assert!(!report.roots.is_empty());
            for root in &report.roots {
                let lambda = C64::new(root.re, root.im);
                for (p, s) in root.parameters.iter().enumerate() {
                    let value = model.param(p);
                    let h = 1e-4 * value.abs();
                    let mut plus = model.clone();
                    plus.set_param(p, value + h);
                    let mut minus = model.clone();
                    minus.set_param(p, value - h);
                    let fd = (nearest(&plus.linear(), lambda) - nearest(&minus.linear(), lambda)) / (2.0 * h);
                    let analytic = C64::new(s.d_re, s.d_im);
                    let scale = fd.norm().max(lambda.norm() / value.abs());
                    let err = (analytic - fd).norm() / scale;
                    assert!(err < 1e-5, "{} root {lambda}, ∂/∂{}: analytic {analytic}, fd {fd}", model.name(), s.param);
                }
            }
        }
    }

    #[test]
    fn critical_root_crosses_the_axis_with_positive_speed_derivative() {
        // At the critical speed of the equal-frequency wheelset (V_cr = sqrt(τ d r0/γ)) the
        // least-stable root crosses the axis from left to right: ∂Re λ/∂V > 0 there.
        let kx = 1.0e6 * 800.0 / 1500.0;
        let v_cr = (2.0e6 / 1500.0 * 0.75 * 0.45 / 0.05f64).sqrt();
        let w = HandModel::suspended_wheelset().with("kx", kx).with("V", v_cr);
        let r = eigenvalue_sensitivities(&w, RootSelection::LeastStable(1)).unwrap();
        assert_eq!(r.roots.len(), 1);
        assert!(r.roots[0].re.abs() < 1e-9, "on the axis: {}", r.roots[0].re);
        let dv = r.roots[0].parameters.iter().find(|p| p.param == "V").unwrap();
        assert!(dv.d_re > 0.0, "∂Re λ/∂V = {}", dv.d_re);
    }
}
