//! Units: names to SI factors and dimensions, compound units (`kN/mm`, `kg*m^2`).
//!
//! A unit `u` means: value_SI = value_written × factor(u). Compound units multiply factors and
//! add dimension exponents left to right (`N*s/m` = N·s/m, `kg/m/s` = kg/(m·s)). Angles are
//! dimensionless (`rad` = 1, `deg` = π/180).

use crate::ast;
use crate::diag::Diagnostic;
use crate::ir::Dim;

/// Every unit name the language knows: (name, SI factor, dimension).
pub const UNITS: &[(&str, f64, Dim)] = &[
    ("kg", 1.0, Dim::MASS),
    ("t", 1000.0, Dim::MASS),
    ("m", 1.0, Dim::LENGTH),
    ("mm", 1e-3, Dim::LENGTH),
    ("cm", 1e-2, Dim::LENGTH),
    ("km", 1e3, Dim::LENGTH),
    ("s", 1.0, Dim::TIME),
    ("min", 60.0, Dim::TIME),
    ("h", 3600.0, Dim::TIME),
    ("N", 1.0, Dim::FORCE),
    ("kN", 1e3, Dim::FORCE),
    ("MN", 1e6, Dim::FORCE),
    ("Pa", 1.0, Dim::new(1, -1, -2)),
    ("kPa", 1e3, Dim::new(1, -1, -2)),
    ("MPa", 1e6, Dim::new(1, -1, -2)),
    ("GPa", 1e9, Dim::new(1, -1, -2)),
    ("J", 1.0, Dim::new(1, 2, -2)),
    ("W", 1.0, Dim::new(1, 2, -3)),
    ("Hz", 1.0, Dim::new(0, 0, -1)),
    ("rad", 1.0, Dim::NONE),
    ("deg", std::f64::consts::PI / 180.0, Dim::NONE),
    // One revolution per minute: 2π rad / 60 s.
    ("rpm", 2.0 * std::f64::consts::PI / 60.0, Dim::new(0, 0, -1)),
];

/// SI factor and dimension of one unit name, e.g. `unit("kN") == Some((1000.0, Dim::FORCE))`.
pub fn unit(name: &str) -> Option<(f64, Dim)> {
    UNITS.iter().find(|(n, _, _)| *n == name).map(|&(_, f, d)| (f, d))
}

/// `d^k` without overflow.
pub fn dim_pow(d: Dim, k: i32) -> Option<Dim> {
    let p = |e: i8| i8::try_from(i32::from(e).checked_mul(k)?).ok();
    Some(Dim::new(p(d.mass)?, p(d.length)?, p(d.time)?))
}

/// `a·b` (or `a/b` when `divide`) without overflow.
pub fn dim_combine(a: Dim, b: Dim, divide: bool) -> Option<Dim> {
    let s = if divide { -1 } else { 1 };
    let c = |x: i8, y: i8| x.checked_add(y.checked_mul(s)?);
    Some(Dim::new(c(a.mass, b.mass)?, c(a.length, b.length)?, c(a.time, b.time)?))
}

/// Parses a compound unit written as in the language (`kN/mm`, `kg*m^2`, `N*s/m`, `s^-2`)
/// into its SI factor and dimension; `None` for an unknown name or a malformed string.
///
/// `parse_unit("km/h") == Some((1000.0 / 3600.0, Dim::VELOCITY))`.
pub fn parse_unit(text: &str) -> Option<(f64, Dim)> {
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    let mut divide = false;
    let mut rest = text.trim();
    loop {
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let (part, tail) = rest.split_at(end);
        let (name, exponent) = match part.split_once('^') {
            Some((n, e)) => (n.trim(), e.trim().parse::<i32>().ok()?),
            None => (part.trim(), 1),
        };
        let (f, d) = unit(name)?;
        let (f, d) = (f.powi(exponent), dim_pow(d, exponent)?);
        if divide {
            factor /= f;
        } else {
            factor *= f;
        }
        dim = dim_combine(dim, d, divide)?;
        if tail.is_empty() {
            return Some((factor, dim));
        }
        divide = tail.starts_with('/');
        rest = &tail[1..];
    }
}

/// SI factor and dimension of a unit as written in the source; unknown names and exponent
/// overflow are errors at the offending factor.
pub fn resolve(u: &ast::Unit) -> Result<(f64, Dim), Diagnostic> {
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    for f in &u.factors {
        let Some((fac, d)) = unit(&f.name.name) else {
            let names: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
            let mut diag = Diagnostic::error(f.name.span, format!("unknown unit `{}`", f.name.name));
            diag = match crate::validate::closest(&f.name.name, names.iter().copied()) {
                Some(s) => diag.with_help(format!(
                    "did you mean `{s}`? (to multiply a quantity by a name, write `(2 m) * {}`)",
                    f.name.name
                )),
                None => diag.with_help(format!(
                    "known units: {}; to multiply a quantity by a name, write `(2 m) * {}`",
                    names.join(" "),
                    f.name.name
                )),
            };
            return Err(diag);
        };
        let overflow = || Diagnostic::error(f.span, "unit exponent out of range");
        let d = dim_pow(d, f.exponent).ok_or_else(overflow)?;
        let fac = fac.powi(f.exponent);
        if f.divide {
            factor /= fac;
        } else {
            factor *= fac;
        }
        dim = dim_combine(dim, d, f.divide).ok_or_else(overflow)?;
    }
    Ok((factor, dim))
}

/// A dimension in words for messages: base SI units, with the usual name when there is one
/// (`kg*m/s^2 (N, force)`).
pub fn describe(d: Dim) -> String {
    let name = match (d.mass, d.length, d.time) {
        (0, 0, 0) => return "dimensionless".to_string(),
        (1, 0, 0) => Some("mass"),
        (0, 1, 0) => Some("length"),
        (0, 0, 1) => Some("time"),
        (0, 1, -1) => Some("velocity"),
        (0, 1, -2) => Some("acceleration"),
        (1, 1, -2) => Some("N, force"),
        (1, 2, 0) => Some("inertia"),
        (1, 0, -2) => Some("N/m, stiffness"),
        (1, 0, -1) => Some("N*s/m, damping"),
        (1, -1, -2) => Some("Pa, pressure"),
        (1, 2, -2) => Some("N*m, torque or energy"),
        (0, 0, -1) => Some("1/s, rate"),
        _ => None,
    };
    match name {
        Some(n) => format!("{d} ({n})"),
        None => d.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Exact expectations: each factor is the same f64 operation the conversion performs
    // (a product or quotient of the table's factors), so equality is exact, not approximate.
    #[test]
    fn km_per_hour_is_one_over_three_point_six() {
        assert_eq!(parse_unit("km/h"), Some((1000.0 / 3600.0, Dim::VELOCITY)));
        // 120 km/h = 33.333... m/s; 120 * (1000/3600) rounds to 33.333333333333336.
        let (f, _) = parse_unit("km/h").unwrap();
        assert_eq!(120.0 * f, 33.333333333333336);
    }

    #[test]
    fn millimetre_is_a_thousandth() {
        assert_eq!(parse_unit("mm"), Some((1e-3, Dim::LENGTH)));
        assert_eq!(parse_unit("mm^2"), Some((1e-3 * 1e-3, Dim::new(0, 2, 0))));
    }

    #[test]
    fn kilonewton_per_millimetre_is_a_meganewton_per_metre() {
        // 1e3 / 1e-3 is exactly 1e6 in binary floating point (checked: it rounds to 1000000.0).
        assert_eq!(parse_unit("kN/mm"), Some((1e6, Dim::STIFFNESS)));
        assert_eq!(parse_unit("MN/m"), Some((1e6, Dim::STIFFNESS)));
    }

    #[test]
    fn degree_is_pi_over_180() {
        assert_eq!(parse_unit("deg"), Some((std::f64::consts::PI / 180.0, Dim::NONE)));
        assert_eq!(parse_unit("rad"), Some((1.0, Dim::NONE)));
    }

    #[test]
    fn compound_units_have_their_dimensions() {
        assert_eq!(parse_unit("kg*m^2"), Some((1.0, Dim::INERTIA)));
        assert_eq!(parse_unit("N*s/m"), Some((1.0, Dim::DAMPING)));
        assert_eq!(parse_unit("m/s^2"), Some((1.0, Dim::new(0, 1, -2))));
        assert_eq!(parse_unit("t"), Some((1000.0, Dim::MASS)));
        assert_eq!(parse_unit("kg/m/s"), Some((1.0, Dim::new(1, -1, -1))));
        assert_eq!(parse_unit("rpm"), Some((2.0 * std::f64::consts::PI / 60.0, Dim::new(0, 0, -1))));
        assert_eq!(parse_unit("GPa"), Some((1e9, Dim::new(1, -1, -2))));
    }

    #[test]
    fn unknown_or_malformed_units_are_none() {
        assert_eq!(parse_unit("furlong"), None);
        assert_eq!(parse_unit("m^x"), None);
        assert_eq!(parse_unit("m/"), None);
        assert_eq!(parse_unit("m^200"), None); // the exponent overflows the dimension's i8
    }

    #[test]
    fn describe_names_common_dimensions() {
        assert_eq!(describe(Dim::FORCE), "kg*m/s^2 (N, force)");
        assert_eq!(describe(Dim::NONE), "dimensionless");
        assert_eq!(describe(Dim::new(2, 0, 0)), "kg^2");
    }
}
