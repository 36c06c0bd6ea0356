//! The target functions of suspension design (seed stability-of-locomotives-and-cars):
//!
//! - the degree of stability `h_max(α) = max Re λ_i` at one speed, or its worst value over a
//!   speed range (stable with a reserve up to a target speed), to be minimised;
//! - the critical speed over a range, to be maximised (minimised as `−V_cr`);
//! - the robust penalty `F(α, K) = K (h_max − ξ)² + S(α)`, with
//!   `S(α) = max_{i: Re λ_i ≥ h_max − ε} [Σ_j (γ_j ∂Re λ_i/∂α_j)²]^{1/2}`, the largest weighted
//!   sensitivity of the near-critical roots to the parameters that drift in service (the seed:
//!   the creep coefficient and the conicity), from the exact sensitivities of
//!   [`crate::sensitivity`].
//!
//! After [`evaluate`] ran, the model's parameters are those of the design evaluated (the speed
//! at the last speed looked at); callers that need the model unchanged work on a clone.

use serde::Serialize;

use crate::eigen::AnalysisError;
use crate::model::{Linear, LinearExt};
use crate::sensitivity::{quadratic_eigenvectors, root_sensitivity};
use crate::stability::{CriticalOptions, critical_speed, stability_margin_of};

/// Where the margin is looked at.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Speeds {
    /// One forward speed, m/s.
    At(f64),
    /// The worst `h_max` over `samples` equally spaced speeds from `lo` to `hi` (both ends
    /// included), m/s. Between samples the margin is not checked.
    Range { lo: f64, hi: f64, samples: usize },
}

impl Speeds {
    fn grid(&self) -> Vec<f64> {
        match *self {
            Speeds::At(v) => vec![v],
            Speeds::Range { lo, hi, samples } => {
                let n = samples.max(2);
                (0..n).map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64).collect()
            }
        }
    }
}

/// The weighted sensitivity `S(α)` of the near-critical roots.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivitySpec {
    /// Roots with `Re λ ≥ h_max − band` count (ε > 0), 1/s.
    pub band: f64,
    /// `(parameter index, γ_j)`: the parameters whose drift matters and their weights. With
    /// `γ_j` the nominal value of parameter j, `γ_j ∂Re λ/∂α_j` is the change of Re λ per unit
    /// relative change of α_j.
    pub weights: Vec<(usize, f64)>,
}

/// What is minimised.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// `h_max` (at the speed, or the worst over the range).
    Margin,
    /// `−V_cr` over the critical-speed range (see [`Objective::critical`]). Where the design is
    /// stable over the whole range the value is `−hi + h_worst` (h_worst < 0, 1/s, added as if
    /// in m/s: it only orders designs that all reach the range's end, favouring the larger
    /// reserve); where it is unstable already at `lo`, `−lo + h_max(lo)`. Both are continuous
    /// with `−V_cr` at the ends of the range.
    CriticalSpeed,
    /// `K (h_max − ξ)² + S(α)`.
    Robust {
        /// ξ < 0: the required reserve of stability, 1/s.
        reserve: f64,
        /// K > 0.
        penalty: f64,
    },
}

/// A target function of the design parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    pub goal: Goal,
    /// Speeds of the margin (goals `Margin` and `Robust`).
    pub speeds: Speeds,
    /// Range and scan settings of the critical speed (goal `CriticalSpeed`, and the reports).
    pub critical: CriticalOptions,
    /// `S(α)` (goal `Robust`, and the reports).
    pub sensitivity: SensitivitySpec,
}

/// Everything known about one design.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Design {
    /// The objective's value.
    pub value: f64,
    /// `h_max` at the speed, or its worst over the range, 1/s.
    pub h_max: f64,
    /// The speed where that `h_max` was found, m/s.
    pub h_max_speed: f64,
    /// Lowest speed of lost stability over the critical range (`None`: stable throughout).
    pub critical_speed: Option<f64>,
    /// `S(α)` at `h_max_speed`, 1/s.
    pub sensitivity: f64,
}

impl Objective {
    /// Checks the settings; the message says which one is wrong.
    pub fn check(&self, n_params: usize) -> Result<(), AnalysisError> {
        let bad = |s: String| Err(AnalysisError::BadInput(s));
        match self.speeds {
            Speeds::At(v) if !v.is_finite() => return bad(format!("speed {v} is not finite")),
            Speeds::Range { lo, hi, .. } if !(lo.is_finite() && hi.is_finite() && lo < hi) => {
                return Err(AnalysisError::BadRange { lo, hi, reason: "need finite LO < HI" });
            }
            Speeds::Range { samples, .. } if samples < 2 => {
                return bad(format!("a speed range needs at least 2 samples, got {samples}"));
            }
            _ => {}
        }
        if let Goal::Robust { reserve, penalty } = self.goal {
            if !(reserve < 0.0 && reserve.is_finite()) {
                return bad(format!("the reserve of stability ξ must be negative (a margin to keep), got {reserve}"));
            }
            if !(penalty > 0.0 && penalty.is_finite()) {
                return bad(format!("the penalty K must be positive, got {penalty}"));
            }
        }
        if !(self.sensitivity.band > 0.0 && self.sensitivity.band.is_finite()) {
            return bad(format!("the band ε of near-critical roots must be positive, got {}", self.sensitivity.band));
        }
        for &(p, w) in &self.sensitivity.weights {
            if p >= n_params {
                return bad(format!("sensitivity parameter index {p} out of range ({n_params} parameters)"));
            }
            if !w.is_finite() {
                return bad(format!("weight {w} of parameter {p} is not finite"));
            }
        }
        Ok(())
    }
}

/// `h_max` over the speeds: the worst value and where.
fn worst_margin<T: Linear + ?Sized>(model: &mut T, speeds: &Speeds) -> Result<(f64, f64), AnalysisError> {
    let mut worst = (f64::NEG_INFINITY, f64::NAN);
    for v in speeds.grid() {
        model.set_speed(v);
        let h = stability_margin_of(model)?;
        if h > worst.0 || worst.1.is_nan() {
            worst = (h, v);
        }
    }
    model.set_speed(worst.1);
    Ok(worst)
}

/// `S(α)` at the model's current parameters and speed.
pub fn weighted_sensitivity<T: Linear + ?Sized>(model: &T, spec: &SensitivitySpec) -> Result<f64, AnalysisError> {
    let lin = model.linear();
    let mut roots = quadratic_eigenvectors(&lin).map_err(|e| e.at_speed(model.speed()))?;
    roots.retain(|(l, _, _)| l.im >= 0.0);
    let h_max = roots.iter().map(|r| r.0.re).fold(f64::NEG_INFINITY, f64::max);
    let derivatives: Vec<_> = spec.weights.iter().map(|&(p, w)| (model.linear_param_derivative(p), w)).collect();
    let mut s = 0.0f64;
    for (lambda, u, v) in roots.iter().filter(|r| r.0.re >= h_max - spec.band) {
        let mut sum = 0.0;
        for (d, w) in &derivatives {
            let dl = root_sensitivity(&lin, d, *lambda, u, v).map_err(|e| e.at_speed(model.speed()))?;
            sum += (w * dl.re).powi(2);
        }
        s = s.max(sum.sqrt());
    }
    Ok(s)
}

fn critical_value<T: Linear + ?Sized>(
    model: &mut T,
    opts: &CriticalOptions,
) -> Result<(f64, Option<f64>), AnalysisError> {
    let c = critical_speed(model, opts)?;
    let [lo, hi] = c.range;
    let value = match c.critical_speed {
        Some(v) if !c.unstable_at_start => -v,
        Some(_) => {
            model.set_speed(lo);
            -lo + stability_margin_of(model)?
        }
        None => {
            let n = opts.samples.max(2);
            let (h, _) = worst_margin(model, &Speeds::Range { lo, hi, samples: n })?;
            -hi + h
        }
    };
    Ok((value, c.critical_speed))
}

/// The objective's value at the model's current parameters (only what the goal needs).
pub fn objective_value<T: Linear + ?Sized>(model: &mut T, objective: &Objective) -> Result<f64, AnalysisError> {
    match objective.goal {
        Goal::Margin => Ok(worst_margin(model, &objective.speeds)?.0),
        Goal::CriticalSpeed => Ok(critical_value(model, &objective.critical)?.0),
        Goal::Robust { reserve, penalty } => {
            let (h, _) = worst_margin(model, &objective.speeds)?;
            let s = weighted_sensitivity(model, &objective.sensitivity)?;
            Ok(penalty * (h - reserve).powi(2) + s)
        }
    }
}

/// Everything about the design at the model's current parameters: the value, `h_max` and
/// where, the critical speed, `S(α)`.
pub fn evaluate<T: Linear + ?Sized>(model: &mut T, objective: &Objective) -> Result<Design, AnalysisError> {
    let value = objective_value(model, objective)?;
    let critical_speed = match model.speed_index() {
        Some(_) => critical_speed(model, &objective.critical)?.critical_speed,
        None => None,
    };
    let (h_max, h_max_speed) = worst_margin(model, &objective.speeds)?;
    let sensitivity = weighted_sensitivity(model, &objective.sensitivity)?;
    Ok(Design { value, h_max, h_max_speed, critical_speed, sensitivity })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::reference::HandModel;
    use crate::stability::stability_margin_of;

    fn spec(model: &HandModel, names: &[&str]) -> SensitivitySpec {
        let weights = names
            .iter()
            .map(|n| {
                let p = model.param_index(n).unwrap();
                (p, model.param(p))
            })
            .collect();
        SensitivitySpec { band: 1.0, weights }
    }

    #[test]
    fn weighted_sensitivity_is_the_largest_near_critical_norm() {
        // One weight: S = |γ ∂Re λ/∂p| of the least stable root when the band holds only it.
        // The suspended wheelset at 60 m/s has well separated roots (checked: the second
        // pair lies more than 1/s below), so S equals the sensitivity module's value.
        let mut w = HandModel::suspended_wheelset();
        w.set_speed(60.0);
        let report =
            crate::sensitivity::eigenvalue_sensitivities(&w, crate::sensitivity::RootSelection::LeastStable(2))
                .unwrap();
        assert!(report.roots[0].re - report.roots[1].re > 1.0);
        let f = w.param_index("f").unwrap();
        let expected = report.roots[0].parameters[f].scaled_re.abs();
        let s = weighted_sensitivity(&w, &spec(&w, &["f"])).unwrap();
        // Same formula, same vectors: only rounding differs.
        assert!((s - expected).abs() <= 1e-12 * expected, "{s} vs {expected}");
        // Two weights: the root norm sqrt(a² + b²).
        let g = w.param_index("gamma").unwrap();
        let b = report.roots[0].parameters[g].scaled_re;
        let s2 = weighted_sensitivity(&w, &spec(&w, &["f", "gamma"])).unwrap();
        assert!((s2 - expected.hypot(b)).abs() <= 1e-12 * s2);
    }

    #[test]
    fn worst_margin_over_a_range_is_the_largest_sample() {
        // h_max of the wheelset grows with speed toward the critical speed (with equal partial
        // frequencies and ky = 1 MN/m, V_cr = sqrt(τ d r0/γ) = sqrt(9000) = 94.9 m/s); the
        // worst of 30, 60, 90 m/s is the one at 90.
        let kx = 1.0e6 * 800.0 / 1500.0;
        let mut w = HandModel::suspended_wheelset().with("kx", kx);
        let o = Objective {
            goal: Goal::Margin,
            speeds: Speeds::Range { lo: 30.0, hi: 90.0, samples: 3 },
            critical: CriticalOptions::default(),
            sensitivity: spec(&w, &["f"]),
        };
        let v = objective_value(&mut w, &o).unwrap();
        let mut at90 = w.clone();
        at90.set_speed(90.0);
        assert_eq!(v, stability_margin_of(&at90).unwrap());
        let d = evaluate(&mut w, &o).unwrap();
        assert_eq!(d.h_max_speed, 90.0);
        // V_cr = sqrt(τ d r0/γ), τ = 2 ky/m (seed 2 eq. 6), refined to 1e-9 by Brent.
        let v_cr = (2.0e6 / 1500.0 * 0.75 * 0.45 / 0.05f64).sqrt();
        assert!((d.critical_speed.unwrap() / v_cr - 1.0).abs() < 1e-6);
    }

    #[test]
    fn critical_speed_goal_is_minus_the_critical_speed() {
        let kx = 1.0e6 * 800.0 / 1500.0;
        let mut w = HandModel::suspended_wheelset().with("kx", kx);
        let mut o = Objective {
            goal: Goal::CriticalSpeed,
            speeds: Speeds::At(30.0),
            critical: CriticalOptions::default(),
            sensitivity: spec(&w, &["f"]),
        };
        let v_cr = (2.0e6 / 1500.0 * 0.75 * 0.45 / 0.05f64).sqrt();
        let v = objective_value(&mut w, &o).unwrap();
        assert!((-v / v_cr - 1.0).abs() < 1e-6, "{v}");
        // Stable up to the end of a shorter range: −hi + h_worst, h_worst the largest h_max
        // on the scan's grid (50 points over 1..80 m/s; h_max is not monotonic in V here),
        // negative, so the value lies below −hi.
        o.critical.range = Some((1.0, 80.0));
        let v = objective_value(&mut w, &o).unwrap();
        let mut h_worst = f64::NEG_INFINITY;
        for k in 0..50 {
            let mut at = w.clone();
            at.set_speed(1.0 + 79.0 * k as f64 / 49.0);
            h_worst = h_worst.max(stability_margin_of(&at).unwrap());
        }
        assert!(h_worst < 0.0);
        assert!((v - (-80.0 + h_worst)).abs() < 1e-12, "{v} vs {}", -80.0 + h_worst);
    }

    #[test]
    fn bad_settings_are_errors_that_say_which() {
        let w = HandModel::suspended_wheelset();
        let good = Objective {
            goal: Goal::Robust { reserve: -5.0, penalty: 1.0 },
            speeds: Speeds::At(30.0),
            critical: CriticalOptions::default(),
            sensitivity: spec(&w, &["f"]),
        };
        assert!(good.check(w.n_params()).is_ok());
        let mut o = good.clone();
        o.goal = Goal::Robust { reserve: 1.0, penalty: 1.0 };
        assert!(o.check(w.n_params()).unwrap_err().to_string().contains("ξ must be negative"));
        let mut o = good.clone();
        o.speeds = Speeds::Range { lo: 5.0, hi: 1.0, samples: 3 };
        assert!(matches!(o.check(w.n_params()), Err(AnalysisError::BadRange { .. })));
        let mut o = good.clone();
        o.sensitivity.band = 0.0;
        assert!(o.check(w.n_params()).unwrap_err().to_string().contains("band ε"));
        let mut o = good;
        o.sensitivity.weights.push((99, 1.0));
        assert!(o.check(w.n_params()).unwrap_err().to_string().contains("out of range"));
    }
}
