//! The non-standard elementary functions and tabulated functions of derived expressions, in one
//! place so that generated code, the tape and the symbolic engine's `eval` give the same bits.
//! Each follows the rule written in `rail_codegen::sym` (module docs of `sym` and `sym::table`).

/// sign(x): −1, 0 or 1 (0 for ±0; NaN gives 0, as the comparisons are false).
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// relu(x) = max(x, 0); NaN stays NaN.
pub fn relu(x: f64) -> f64 {
    if x <= 0.0 { 0.0 } else { x }
}

/// heaviside(x): 1 for x > 0, 0 for x ≤ 0, NaN stays NaN.
pub fn heaviside(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x <= 0.0 {
        0.0
    } else {
        x
    }
}

/// Piecewise-linear table through `(xs[i], ys[i])`, extrapolated with the end segments.
/// Segment `i` = number of `xs[1..=n-2]` that are ≤ x; value `ys[i] + s (x − xs[i])`,
/// `s = (ys[i+1] − ys[i]) / (xs[i+1] − xs[i])`. Needs `xs.len() == ys.len() >= 2`.
pub fn table_linear(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let n = xs.len();
    let i = xs[1..n - 1].partition_point(|&b| b <= x);
    let s = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    ys[i] + s * (x - xs[i])
}

/// Piecewise-constant table, continuous from the right: step `i` = number of `xs[1..]` that are
/// ≤ x, value `ys[i]`. Needs `xs.len() == ys.len() >= 1`.
pub fn table_step(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    ys[xs[1..].partition_point(|&b| b <= x)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_follow_the_segment_rule() {
        let (xs, ys) = ([0.0, 1.0, 3.0], [0.0, 2.0, 3.0]);
        // Inside: 0.5 on the first segment (slope 2) → 1; 2 on the second (slope 1/2) → 2.5.
        assert_eq!(table_linear(&xs, &ys, 0.5), 1.0);
        assert_eq!(table_linear(&xs, &ys, 2.0), 2.5);
        // At the breakpoint 1 the right segment is used: 2 + 0.5·0 = 2.
        assert_eq!(table_linear(&xs, &ys, 1.0), 2.0);
        // Extrapolated: −1 → 0 + 2·(−1) = −2; 5 → 2 + 0.5·4 = 4.
        assert_eq!(table_linear(&xs, &ys, -1.0), -2.0);
        assert_eq!(table_linear(&xs, &ys, 5.0), 4.0);
        assert_eq!([table_step(&xs, &ys, -1.0), table_step(&xs, &ys, 1.0), table_step(&xs, &ys, 9.0)], [0.0, 2.0, 3.0]);
        assert!(table_linear(&xs, &ys, f64::NAN).is_nan());
    }

    #[test]
    fn ramps_at_zero_and_nan() {
        assert_eq!((relu(-2.0), relu(0.0), relu(3.0)), (0.0, 0.0, 3.0));
        assert_eq!((heaviside(-2.0), heaviside(0.0), heaviside(3.0)), (0.0, 0.0, 1.0));
        assert_eq!((sign(-0.0), sign(-2.0), sign(5.0)), (0.0, -1.0, 1.0));
        assert!(relu(f64::NAN).is_nan() && heaviside(f64::NAN).is_nan());
    }
}
