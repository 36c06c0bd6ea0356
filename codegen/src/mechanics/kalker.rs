//! Kalker's linear creep coefficients from the Hertz contact ellipse (`creep kalker(...)`).
//!
//! After [`coefficients`] holds: `f11 = G a b C11`, `f22 = G a b C22`, `f23 = G (ab)^{3/2} C23`,
//! `f33 = 0` as expressions, `G = E/(2(1+ν))`, a the semi-axis of the contact ellipse in the
//! rolling direction, b the lateral one, `C_ij(g, ν)` from Kalker's table.
//!
//! Hertz (Johnson, *Contact Mechanics*, 1985, §4.2, eqs. 4.39–4.41): with the gap
//! `h = A x² + B y²` between the undeformed surfaces, x along the rolling direction,
//! `A = 1/(2 r0)` (wheel rolling radius; a straight rail has no longitudinal curvature) and
//! `B = (1/R_w + 1/R_r)/2` (the wheel's transverse radius of curvature, positive when convex,
//! and the rail head radius), the major semi-axis c (along the smaller of A, B) and the
//! eccentricity e of the ellipse satisfy
//! - `B'/A' = ((1/(1−e²)) E(e) − K(e)) / (K(e) − E(e))` (A' ≤ B' the smaller and larger of A, B),
//! - `c³ = 3 N (K(e) − E(e)) / (2π E* e² A')`, the minor semi-axis `c sqrt(1 − e²)`,
//!
//! `E* = E/(2(1−ν²))` for wheel and rail of one material, K and E the complete elliptic integrals
//! of modulus e (computed by the arithmetic-geometric mean, [`elliptic_k_e`]; the ratio is solved
//! for e by bisection). For A = B this is the circular contact `c = (3 N R/(4 E*))^{1/3}`,
//! `R = 1/(2A)`. Equivalently, Hertz's classical `c = m (3N/(4E*(A+B)))^{1/3}` with the tabulated
//! m, n (Timoshenko & Goodier) — the unit tests check both.
//!
//! Kalker's table (Kalker 1990, *Three-dimensional elastic bodies in rolling contact*, Table E.3,
//! as transcribed in `codegen/data/kalker-creep-coefficients.csv`, copied from the project's
//! shared data; see its header) gives C11, C22, C23 at g = min(a/b, b/a) = 0.1, 0.2, …, 1 for
//! a ≤ b and a > b and ν = 0, 0.25, 0.5; we interpolate linearly in g and then in ν. Not
//! covered: g < 0.1 (Kalker's asymptotic formulas; an error here), ν outside [0, 0.5] (an
//! error), and C33 (not in the table: f33 = 0, so with `spin_creep on` the spin moment keeps
//! only its f23 ξy part).
//!
//! What stays symbolic: E, ν and the load N enter as expressions (`a, b ∝ (N/E*)^{1/3}`), so
//! `--set` of them changes f_ij. The ellipse's shape (g, and the factor c/(N/E*)^{1/3}) and the
//! table's C_ij(g, ν) are numbers computed from the curvature radii and ν at their declared
//! values: `--set` of r0, `wheel_radius`, `rail_radius` does not move them, and `--set` of ν
//! moves G and E* but not C_ij. Re-derive with the new values in the file instead.

use std::sync::OnceLock;

use rail_dsl::ir;

use super::kinematics::Ctx;
use super::routh::default_point;
use crate::sym::ExprId;

/// The table, as shipped (Kalker 1990, Table E.3; attribution in its header).
pub const TABLE_CSV: &str = include_str!("../../data/kalker-creep-coefficients.csv");

/// One row of the table: C11, C22, C23 at ν = 0, 0.25, 0.5.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    g: f64,
    c: [[f64; 3]; 3],
}

/// The rows for a ≤ b and for a > b, by increasing g.
struct Table {
    a_le_b: Vec<Row>,
    a_gt_b: Vec<Row>,
}

fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = Table { a_le_b: Vec::new(), a_gt_b: Vec::new() };
        for line in TABLE_CSV.lines() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || line.starts_with("case") {
                continue;
            }
            let cols: Vec<&str> = line.split(',').collect();
            // The table is part of the source; a malformed row is a build defect the unit tests
            // catch, not user input.
            let num = |i: usize| cols[i].trim().parse::<f64>().expect("kalker table: number");
            let row =
                Row { g: num(1), c: [[num(2), num(3), num(4)], [num(5), num(6), num(7)], [num(8), num(9), num(10)]] };
            match cols[0] {
                "a<=b" => t.a_le_b.push(row),
                _ => t.a_gt_b.push(row),
            }
        }
        t.a_le_b.sort_by(|x, y| x.g.total_cmp(&y.g));
        t.a_gt_b.sort_by(|x, y| x.g.total_cmp(&y.g));
        t
    })
}

/// Kalker's `[C11, C22, C23]` for the semi-axis ratio `a_over_b` (a rolling direction, b
/// lateral) and Poisson's ratio `nu`: linear in g = min(a/b, b/a) between the table's rows, then
/// linear in ν between its columns (exact at tabulated points).
pub fn creep_coefficients(a_over_b: f64, nu: f64) -> Result<[f64; 3], String> {
    if !(a_over_b.is_finite() && a_over_b > 0.0) {
        return Err(format!("the contact ellipse's axis ratio a/b = {a_over_b} is not positive"));
    }
    if !(0.0..=0.5).contains(&nu) {
        return Err(format!("Poisson's ratio ν = {nu} is outside Kalker's table (0 to 0.5)"));
    }
    let t = table();
    let (rows, g) = if a_over_b <= 1.0 { (&t.a_le_b, a_over_b) } else { (&t.a_gt_b, 1.0 / a_over_b) };
    let g_min = rows[0].g;
    // 1e-12: a ratio computed as exactly 0.1 may come out a rounding below it.
    if g < g_min - 1e-12 {
        return Err(format!(
            "the contact ellipse is too slender for Kalker's table: min(a/b, b/a) = {g:.4} < {g_min} (a = {} b)",
            a_over_b
        ));
    }
    let g = g.clamp(g_min, 1.0);
    let k = rows.iter().rposition(|r| r.g <= g).unwrap_or(0).min(rows.len() - 2);
    let (r0, r1) = (rows[k], rows[k + 1]);
    let s = (g - r0.g) / (r1.g - r0.g);
    // ν columns at 0, 0.25, 0.5.
    let (j, tn) = if nu <= 0.25 { (0, nu / 0.25) } else { (1, (nu - 0.25) / 0.25) };
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let at = |r: Row, col: usize| r.c[i][col];
        let in_g = |col: usize| if s == 0.0 { at(r0, col) } else { at(r0, col) + s * (at(r1, col) - at(r0, col)) };
        let (lo, hi) = (in_g(j), in_g(j + 1));
        *o = if tn == 0.0 {
            lo
        } else if tn == 1.0 {
            hi
        } else {
            lo + tn * (hi - lo)
        };
    }
    Ok(out)
}

/// The complete elliptic integrals `(K(e), E(e))` of the first and second kind for the modulus
/// `e` in [0, 1), by the arithmetic-geometric mean (Abramowitz & Stegun 17.6):
/// `a₀ = 1, b₀ = sqrt(1 − e²), c₀ = e`, `K = π/(2 a_N)`, `E = K (1 − Σ 2^{n−1} c_n²)`.
pub fn elliptic_k_e(e: f64) -> (f64, f64) {
    let (mut a, mut b, mut c) = (1.0f64, (1.0 - e * e).sqrt(), e);
    let mut sum = 0.5 * c * c;
    let mut pow = 0.5;
    for _ in 0..40 {
        if c.abs() <= 1e-17 * a {
            break;
        }
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        c = 0.5 * (a - b);
        a = an;
        b = bn;
        pow *= 2.0;
        sum += pow * c * c;
    }
    let k = std::f64::consts::PI / (2.0 * a);
    (k, k * (1.0 - sum))
}

/// `(K − E)/e²` and `((1/(1−e²)) E − K)/e²`, by series for small e (where the differences
/// cancel) and from the AGM otherwise.
fn hertz_integrals(e: f64) -> (f64, f64) {
    let e2 = e * e;
    let h = std::f64::consts::FRAC_PI_2;
    if e2 < 1e-4 {
        // K = π/2 (1 + e²/4 + 9e⁴/64 + 25e⁶/256), E = π/2 (1 − e²/4 − 3e⁴/64 − 5e⁶/256);
        // the next terms are below 1e-13 relative here.
        let d = h * (0.5 + 3.0 / 16.0 * e2 + 15.0 / 128.0 * e2 * e2);
        // (1 + e² + e⁴ + e⁶) E − K, over e²: π/2 (1/2 + 9e²/16 + 75e⁴/128)
        let n = h * (0.5 + 9.0 / 16.0 * e2 + 75.0 / 128.0 * e2 * e2);
        return (d, n);
    }
    let (k, ee) = elliptic_k_e(e);
    ((k - ee) / e2, (ee / (1.0 - e2) - k) / e2)
}

/// The semi-axes of the Hertz ellipse per `(N/E*)^{1/3}`: `a` along x (curvature `a_curv` = A),
/// `b` along y (curvature `b_curv` = B), both curvatures positive (1/m); module doc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzShape {
    pub a: f64,
    pub b: f64,
}

pub fn hertz_shape(a_curv: f64, b_curv: f64) -> Result<HertzShape, String> {
    if !(a_curv.is_finite() && b_curv.is_finite() && a_curv > 0.0 && b_curv > 0.0) {
        return Err(format!(
            "the relative curvatures must be positive for a Hertz ellipse (A = {a_curv} 1/m along the rail, B = {b_curv} 1/m across)"
        ));
    }
    let (small, large) = (a_curv.min(b_curv), a_curv.max(b_curv));
    let ratio = large / small;
    // Solve n(e)/d(e) = ratio for e in [0, 1): the ratio grows from 1 (e = 0) to ∞ (e → 1).
    let r = |e: f64| {
        let (d, n) = hertz_integrals(e);
        n / d
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    if ratio > 1.0 {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break;
            }
            if r(mid) < ratio { lo = mid } else { hi = mid }
        }
    }
    let e = if ratio > 1.0 { 0.5 * (lo + hi) } else { 0.0 };
    let (d, _) = hertz_integrals(e);
    // c³ = 3 N (K − E)/(2π E* e² A') per N/E* = 1
    let major = (3.0 * d / (2.0 * std::f64::consts::PI * small)).cbrt();
    let minor = major * (1.0 - e * e).sqrt();
    Ok(if a_curv <= b_curv { HertzShape { a: major, b: minor } } else { HertzShape { a: minor, b: major } })
}

/// The Kalker coefficients of a wheelset as expressions.
#[derive(Clone, Copy, Debug)]
pub struct KalkerCoefficients {
    pub f11: ExprId,
    pub f22: ExprId,
    pub f23: ExprId,
    pub f33: ExprId,
}

/// `f11, f22, f23, f33` of `kalker(E, nu, wheel_radius, rail_radius)` for the wheelset `ws`
/// under the normal load `load` (module doc); an error message when the ellipse or ν is outside
/// what the table covers.
pub fn coefficients(
    ctx: &mut Ctx,
    ws: &ir::Wheelset,
    load: &ir::Expr,
    young: &ir::Expr,
    poisson: &ir::Expr,
    wheel_radius: &ir::Expr,
    rail_radius: &ir::Expr,
) -> Result<KalkerCoefficients, String> {
    let point = default_point(ctx);
    let mut value = |e: &ir::Expr| {
        let x = ctx.lower(e);
        let mut p = point.clone();
        p.resize(ctx.a.n_vars(), 0.0);
        ctx.a.eval(x, &p)
    };
    let (r0, rw, rr, nu) = (value(&ws.radius), value(wheel_radius), value(rail_radius), value(poisson));
    let a_curv = 1.0 / (2.0 * r0);
    let b_curv = 0.5 * (1.0 / rw + 1.0 / rr);
    let shape = hertz_shape(a_curv, b_curv)?;
    let [c11, c22, c23] = creep_coefficients(shape.a / shape.b, nu)?;

    let e = ctx.lower(young);
    let nu_x = ctx.lower(poisson);
    let n = ctx.lower(load);
    let a = &mut ctx.a;
    let one = a.one();
    // G = E/(2(1+ν)), E* = E/(2(1−ν²))
    let one_plus = a.add2(one, nu_x);
    let two_one_plus = a.scale(2.0, one_plus);
    let g_mod = a.div(e, two_one_plus);
    let nu2 = a.powi(nu_x, 2);
    let one_minus = a.sub(one, nu2);
    let two_one_minus = a.scale(2.0, one_minus);
    let e_star = a.div(e, two_one_minus);
    // ab = (shape.a shape.b) (N/E*)^{2/3}
    let ne = a.div(n, e_star);
    let two_thirds = a.num(2.0 / 3.0);
    let ne23 = a.pow(ne, two_thirds);
    let ab = a.scale(shape.a * shape.b, ne23);
    let gab = a.mul2(g_mod, ab);
    let f11 = a.scale(c11, gab);
    let f22 = a.scale(c22, gab);
    let sqrt_ab = a.sqrt(ab);
    let gab32 = a.mul2(gab, sqrt_ab);
    let f23 = a.scale(c23, gab32);
    let f33 = a.zero();
    Ok(KalkerCoefficients { f11, f22, f23, f33 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A & S table 17.1 / any CAS: K(1/√2) = 1.854074677301372, E(1/√2) = 1.350643881047675;
    /// K(0) = E(0) = π/2. 1e-14: the AGM converges quadratically to rounding.
    #[test]
    fn elliptic_integrals_match_reference_values() {
        let (k, e) = elliptic_k_e(std::f64::consts::FRAC_1_SQRT_2);
        assert!((k - 1.854074677301372).abs() < 1e-14, "{k}");
        assert!((e - 1.350643881047675).abs() < 1e-14, "{e}");
        let (k0, e0) = elliptic_k_e(0.0);
        assert_eq!((k0, e0), (std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2));
        // The series branch and the AGM branch meet at e² = 1e-4 (to 1e-12 relative).
        let e = 1e-2;
        let (k, ee) = elliptic_k_e(e * (1.0 + 1e-9));
        let (d_series, _) = hertz_integrals(e * (1.0 - 1e-9));
        let e2 = (e * (1.0 + 1e-9)).powi(2);
        assert!(((k - ee) / e2 / d_series - 1.0).abs() < 1e-9);
    }

    /// Equal curvatures give the circular contact a = b = (3 N R/(4 E*))^{1/3}, R = 1/(2A)
    /// (Johnson eq. 4.22); per (N/E*)^{1/3} that is (3R/4)^{1/3}. 1e-12: exact formula.
    #[test]
    fn equal_curvatures_give_the_circular_contact() {
        let r = 0.46;
        let s = hertz_shape(0.5 / r, 0.5 / r).unwrap();
        let expect = (0.75 * r).cbrt();
        assert!((s.a - expect).abs() < 1e-12 * expect && (s.b - expect).abs() < 1e-12 * expect, "{s:?}");
        // N = 60 kN, E = 210 GPa, ν = 0.3: E* = E/(2(1−ν²)) = 115.38 GPa and
        // a = (3·60e3·0.46/(4·E*))^{1/3} = 5.640 mm.
        let e_star: f64 = 210e9 / (2.0 * (1.0 - 0.09));
        let a = s.a * (60e3 / e_star).cbrt();
        let by_hand = (3.0 * 60e3 * 0.46 / (4.0 * e_star)).cbrt();
        assert!((a - by_hand).abs() < 1e-15, "{a} {by_hand}");
        assert!((a - 5.640e-3).abs() < 0.001e-3, "{a}");
    }

    /// Hertz's classical coefficients (Timoshenko & Goodier, Theory of Elasticity, §140 table):
    /// c = m (3N/(4E*(A+B)))^{1/3} (major), n the same for the minor semi-axis, with
    /// cos θ = (B − A)/(A + B): θ = 60° (B = 3A) m = 1.486, n = 0.717; θ = 30° m = 2.731,
    /// n = 0.493. Tolerance 1.5e-3: the table has 4 significant digits.
    #[test]
    fn hertz_coefficients_match_timoshenko() {
        for (cos_t, m, n) in [(0.5f64, 1.486, 0.717), ((30f64).to_radians().cos(), 2.731, 0.493)] {
            let a_curv = 1.0;
            let b_curv = (1.0 + cos_t) / (1.0 - cos_t);
            let s = hertz_shape(a_curv, b_curv).unwrap();
            let unit = (3.0 / (4.0 * (a_curv + b_curv))).cbrt();
            assert!((s.a / unit - m).abs() < 1.5e-3, "m: {} vs {m}", s.a / unit);
            assert!((s.b / unit - n).abs() < 1.5e-3, "n: {} vs {n}", s.b / unit);
            // Swapping the curvatures swaps the axes.
            let t = hertz_shape(b_curv, a_curv).unwrap();
            assert!((t.a - s.b).abs() < 1e-14 && (t.b - s.a).abs() < 1e-14);
        }
    }

    /// At tabulated points the coefficients are the table's entries (1e-12: no arithmetic
    /// beyond s = 0 or 1); between them linear interpolation.
    #[test]
    fn coefficients_equal_the_table_at_its_points_and_interpolate_between() {
        // a > b, g = b/a = 0.5, ν = 0.25: 5.10, 4.90, 2.62.
        let c = creep_coefficients(2.0, 0.25).unwrap();
        for (x, y) in c.iter().zip([5.10, 4.90, 2.62]) {
            assert!((x - y).abs() < 1e-12, "{c:?}");
        }
        // a ≤ b, g = a/b = 0.3, ν = 0: 2.68, 2.68, 0.607; ν = 0.5: 4.80, 2.81, 0.889.
        let c = creep_coefficients(0.3, 0.0).unwrap();
        assert!((c[0] - 2.68).abs() < 1e-12 && (c[1] - 2.68).abs() < 1e-12 && (c[2] - 0.607).abs() < 1e-12);
        let c = creep_coefficients(0.3, 0.5).unwrap();
        assert!((c[0] - 4.80).abs() < 1e-12 && (c[1] - 2.81).abs() < 1e-12 && (c[2] - 0.889).abs() < 1e-12);
        // g = 1 from both sides: 4.12, 3.67, 1.47 at ν = 0.25.
        for r in [1.0, 1.0 + 1e-15] {
            let c = creep_coefficients(r, 0.25).unwrap();
            assert!((c[0] - 4.12).abs() < 1e-12 && (c[1] - 3.67).abs() < 1e-12 && (c[2] - 1.47).abs() < 1e-12);
        }
        // Midway in g (a > b, g = 0.45) and in ν (0.375): the mean of the four corners
        // C11(0.4, 0.25) = 5.57, (0.5, 0.25) = 5.10, (0.4, 0.5) = 6.57, (0.5, 0.5) = 6.11.
        let c = creep_coefficients(1.0 / 0.45, 0.375).unwrap();
        let mean = (5.57 + 5.10 + 6.57 + 6.11) / 4.0;
        assert!((c[0] - mean).abs() < 1e-12, "{} vs {mean}", c[0]);
        // ν = 0.3 (0.2 of the way from 0.25 to 0.5) at g = 0.5, a > b:
        // C22 = 4.90 + 0.2 (5.56 − 4.90) = 5.032.
        let c = creep_coefficients(2.0, 0.3).unwrap();
        assert!((c[1] - 5.032).abs() < 1e-12, "{}", c[1]);
    }

    #[test]
    fn outside_the_table_is_an_error() {
        let e = creep_coefficients(20.0, 0.3).unwrap_err();
        assert!(e.contains("too slender") && e.contains("0.05"), "{e}");
        assert!(creep_coefficients(2.0, 0.6).unwrap_err().contains("Poisson"));
        assert!(hertz_shape(1.0, -2.0).unwrap_err().contains("positive"));
    }
}
