//! The value conditions of validation, at any parameter values.
//!
//! Validation checks some conditions on the *values* of parameter expressions — masses
//! positive, inertia tensors positive definite, rolling radius and half gauge positive, dead-band
//! clearance not negative and smoothing length positive, input wavelengths positive, relative
//! load amplitudes below 1 in magnitude — at the file's default parameters. A caller that
//! changes parameters afterwards (the CLI's `--set` and `--speed`, an optimiser) must check
//! them again at its own values, or the equations produce NaN forces (a negative wheel load
//! raised to the power 2/3) instead of an error: [`check_param_values`] does that on the
//! validated [`ir::Model`], pointing each broken condition at its item's span.
//!
//! The conditions and their messages are written once here; the validator uses the same
//! functions at the defaults, so both say the same thing.
//!
//! Not covered because no parameter can change them: force tables and `samples(..)` files hold
//! numbers only (checked once by validation).

use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Expr, ParamId};

/// A condition broken at the given parameter values: the diagnostic (at the item's span) and
/// the parameters the offending quantity depends on (declaration order, no repeats), so that a
/// caller can say which of its overrides caused it.
#[derive(Clone, Debug, PartialEq)]
pub struct BrokenCondition {
    pub diagnostic: Diagnostic,
    pub params: Vec<ParamId>,
}

/// What a broken condition says: the message and an optional hint.
pub(crate) type Complaint = (String, Option<String>);

/// A body's mass must be positive and finite.
pub(crate) fn mass(body: &str, v: f64) -> Option<Complaint> {
    (!(v > 0.0 && v.is_finite())).then(|| (format!("the mass of `{body}` must be positive, it is {v} kg"), None))
}

/// An inertia tensor (symmetric, kg·m²) must be positive definite. `at` says where it was
/// evaluated ("at the default parameters").
pub(crate) fn inertia(body: &str, n: &[[f64; 3]; 3], at: &str) -> Option<Complaint> {
    // Sylvester's criterion: a symmetric matrix is positive definite iff its leading
    // principal minors are all positive.
    let m1 = n[0][0];
    let m2 = n[0][0] * n[1][1] - n[0][1] * n[1][0];
    let m3 = n[0][0] * (n[1][1] * n[2][2] - n[1][2] * n[2][1]) - n[0][1] * (n[1][0] * n[2][2] - n[1][2] * n[2][0])
        + n[0][2] * (n[1][0] * n[2][1] - n[1][1] * n[2][0]);
    if m1 > 0.0 && m2 > 0.0 && m3 > 0.0 {
        return None;
    }
    Some((
        format!("the inertia of `{body}` is not positive definite"),
        Some(format!(
            "{at} the tensor is [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]] kg*m^2; every principal moment must be positive",
            n[0][0], n[0][1], n[0][2], n[1][0], n[1][1], n[1][2], n[2][0], n[2][1], n[2][2]
        )),
    ))
}

/// A length that must be positive (`what`: "the half gauge", "the rolling radius").
pub(crate) fn positive_length(what: &str, v: f64) -> Option<Complaint> {
    (v.is_nan() || v <= 0.0).then(|| (format!("{what} must be positive, it is {v} m"), None))
}

/// The clearance of a dead band must not be negative.
pub(crate) fn clearance(v: f64) -> Option<Complaint> {
    (v.is_nan() || v < 0.0).then(|| (format!("the clearance of a dead band must not be negative, it is {v} m"), None))
}

/// The smoothing length of a dead band must be positive.
pub(crate) fn smoothing(v: f64) -> Option<Complaint> {
    (v.is_nan() || v <= 0.0).then(|| {
        (
            format!("the smoothing length of a dead band must be positive, it is {v} m"),
            Some("leave `smoothing` out for the sharp dead band".into()),
        )
    })
}

/// The wavelength of a sine input must be positive.
pub(crate) fn wavelength(v: f64) -> Option<Complaint> {
    (v.is_nan() || v <= 0.0).then(|| (format!("the wavelength must be positive, it is {v} m"), None))
}

/// The relative amplitude of a sine load input must be below 1 in magnitude.
pub(crate) fn load_amplitude(a: f64) -> Option<Complaint> {
    (a.is_nan() || a.abs() >= 1.0).then(|| {
        (
            format!("the relative load amplitude must be less than 1 in magnitude, it is {a}"),
            Some("N(t) = N0 (1 + a sin(2π x/L)) must stay positive: the wheel would lift".into()),
        )
    })
}

/// Checks every value condition of validation at the parameter values `values` (SI, one per
/// `model.params`, declaration order). Returns the broken ones in item order (bodies,
/// elements, wheelsets, inputs); empty when all hold — always so at the model's defaults,
/// which validation checked.
///
/// # Panics
/// If `values.len()` differs from `model.params.len()` (a caller's bug, not bad input).
pub fn check_param_values(model: &ir::Model, values: &[f64]) -> Vec<BrokenCondition> {
    assert_eq!(values.len(), model.params.len(), "one value per parameter");
    let mut out = Vec::new();
    // The item's first line: a body block's span covers all its lines, but its head says which.
    let span = |spans: &[Span], i: usize| first_line(model, spans.get(i).copied().unwrap_or(model.spans.model));
    let mut report = |at: Span, complaint: Option<Complaint>, exprs: &[&Expr]| {
        if let Some((message, help)) = complaint {
            let mut diagnostic = Diagnostic::error(at, message);
            diagnostic.help = help;
            out.push(BrokenCondition { diagnostic, params: params_of(exprs) });
        }
    };
    let eval = |e: &Expr| e.eval_params(values);
    let at = "at these parameter values";

    for (i, b) in model.bodies.iter().enumerate() {
        let s = span(&model.spans.bodies, i);
        report(s, mass(&b.name, eval(&b.mass)), &[&b.mass]);
        let n = b.inertia.each_ref().map(|row| row.each_ref().map(eval));
        let all: Vec<&Expr> = b.inertia.iter().flatten().collect();
        report(s, inertia(&b.name, &n, at), &all);
    }
    for (i, e) in model.elements.iter().enumerate() {
        if let ir::Direction::Axis(_, ir::Characteristic::DeadBand { clearance: c, smoothing: eps, .. }) = &e.direction
        {
            let s = span(&model.spans.elements, i);
            report(s, clearance(eval(c)), &[c]);
            if let Some(eps) = eps {
                report(s, smoothing(eval(eps)), &[eps]);
            }
        }
    }
    for (i, w) in model.wheelsets.iter().enumerate() {
        let s = span(&model.spans.wheelsets, i);
        report(s, positive_length("the half gauge", eval(&w.half_gauge)), &[&w.half_gauge]);
        report(s, positive_length("the rolling radius", eval(&w.radius)), &[&w.radius]);
    }
    for (i, input) in model.inputs.iter().enumerate() {
        if let ir::Signal::Sine { amplitude, wavelength: l } = &input.signal {
            let s = span(&model.spans.inputs, i);
            report(s, wavelength(eval(l)), &[l]);
            if input.kind == ir::InputKind::Load {
                report(s, load_amplitude(eval(amplitude)), &[amplitude]);
            }
        }
    }
    out
}

/// `span` cut at the end of its first line (unchanged when its file is unknown).
fn first_line(model: &ir::Model, span: Span) -> Span {
    let Some(text) = model.sources.get(span.file as usize).map(|f| f.text.as_str()) else { return span };
    let start = (span.start as usize).min(text.len());
    let end = (span.end as usize).min(text.len()).max(start);
    match text.get(start..end).and_then(|t| t.find('\n')) {
        Some(k) => Span::new(span.file, start, start + k),
        None => span,
    }
}

/// The parameters the expressions mention, sorted, without repeats.
fn params_of(exprs: &[&Expr]) -> Vec<ParamId> {
    let mut out: Vec<ParamId> = exprs.iter().flat_map(|e| e.params()).collect();
    out.sort();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::line_col;

    /// A small model with every value condition: one body (mass, inertia), a dead band with
    /// smoothing, a wheelset (half gauge, radius) and a sine load input. Line numbers matter
    /// to the tests below (line 1 is `model ...`).
    const MODEL: &str = "model values_demo {
  param m = 1000 kg
  param J = 500 kg*m^2
  param c0 = 5 mm
  param eps = 0.5 mm
  param d = 0.75 m
  param r0 = 0.45 m
  param a = 0.5
  param L = 20 m
  param scale = 1
  coord y : m
  coord psi : rad
  body axle { mass m * scale  inertia (Jx = J, Jy = J, Jz = J)  position (0, y, 0)  rotation yaw(psi) }
  spring flange axle -- track along y force deadband(clearance = c0, stiffness = 1 MN/m, smoothing = eps)
  wheelset axle { half_gauge d  radius r0  profile cone(0.05)  load 50 kN  creep linear(6 MN) }
  input bump = load sine(amplitude = a, wavelength = L)
}
";

    fn model() -> ir::Model {
        crate::load_source("values_demo.rail", MODEL).unwrap_or_else(|r| panic!("{}", r.render())).model
    }

    /// The values with `name` changed to `v`.
    fn with(model: &ir::Model, name: &str, v: f64) -> Vec<f64> {
        let mut values = model.param_values();
        values[model.param_id(name).expect("parameter").index()] = v;
        values
    }

    /// The line of a broken condition's span in `MODEL`.
    fn line(b: &BrokenCondition) -> usize {
        line_col(MODEL, b.diagnostic.span.start as usize).0
    }

    #[test]
    fn defaults_break_nothing() {
        let m = model();
        assert_eq!(check_param_values(&m, &m.param_values()), Vec::new());
    }

    #[test]
    fn each_condition_is_checked_again_at_new_values() {
        let m = model();
        // (parameter, value, message fragment, line of the item that breaks)
        let cases = [
            ("scale", -1.0, "the mass of `axle` must be positive, it is -1000 kg", 13),
            ("J", 0.0, "the inertia of `axle` is not positive definite", 13),
            ("c0", -0.001, "the clearance of a dead band must not be negative, it is -0.001 m", 14),
            ("eps", 0.0, "the smoothing length of a dead band must be positive, it is 0 m", 14),
            ("d", 0.0, "the half gauge must be positive, it is 0 m", 15),
            ("r0", -0.45, "the rolling radius must be positive, it is -0.45 m", 15),
            ("L", -20.0, "the wavelength must be positive, it is -20 m", 16),
            ("a", 1.2, "the relative load amplitude must be less than 1 in magnitude, it is 1.2", 16),
            ("a", -1.0, "the relative load amplitude must be less than 1 in magnitude, it is -1", 16),
        ];
        for (name, v, message, at) in cases {
            let broken = check_param_values(&m, &with(&m, name, v));
            assert_eq!(broken.len(), 1, "{name} = {v}: {broken:?}");
            let b = &broken[0];
            assert!(b.diagnostic.message.contains(message), "{name} = {v}: {}", b.diagnostic.message);
            assert_eq!(line(b), at, "{name} = {v}");
            assert!(b.params.contains(&m.param_id(name).unwrap()), "{name} = {v}: {:?}", b.params);
        }
    }

    #[test]
    fn the_broken_mass_names_every_parameter_it_depends_on() {
        let m = model();
        let broken = check_param_values(&m, &with(&m, "m", -5.0));
        // `mass m * scale`: both parameters, in declaration order.
        assert_eq!(broken[0].params, vec![m.param_id("m").unwrap(), m.param_id("scale").unwrap()]);
    }

    #[test]
    fn a_valid_change_breaks_nothing() {
        let m = model();
        // |a| = 0.99 < 1 still keeps N(t) = N0 (1 + a sin) > 0.
        assert!(check_param_values(&m, &with(&m, "a", -0.99)).is_empty());
    }
}
