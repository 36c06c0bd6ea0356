//! Focused tests of the symbolic engine: each canonical rule as an id equality, printing as
//! exact strings, expansion, tables and the schedule.

use std::collections::HashMap;

use rail_codegen::sym::{Arena, ExprId, Func, Interp, Node, SymError, VarId, latex_symbol, schedule};

fn vars(a: &mut Arena, names: &[&str]) -> Vec<ExprId> {
    names.iter().map(|n| a.var(n)).collect()
}

fn vid(a: &Arena, name: &str) -> VarId {
    a.find_var(name).expect("variable exists")
}

// ---- canonical rules ----

#[test]
fn identities_vanish_and_constants_fold() {
    let mut a = Arena::new();
    let x = a.var("x");
    let (zero, one) = (a.zero(), a.one());
    assert_eq!(a.add(&[x, zero]), x);
    assert_eq!(a.mul(&[x, one]), x);
    assert_eq!(a.mul(&[x, zero]), zero);
    assert_eq!(a.pow(x, one), x);
    assert_eq!(a.pow(x, zero), one);
    let (two, three) = (a.num(2.0), a.num(3.0));
    assert_eq!(a.mul(&[two, three]), a.num(6.0));
    assert_eq!(a.pow(two, three), a.num(8.0));
    assert_eq!(a.sin(zero), zero);
    // −0 and +0 are one node.
    assert_eq!(a.num(-0.0), zero);
}

#[test]
fn non_finite_results_are_not_folded() {
    let mut a = Arena::new();
    let zero = a.zero();
    let l = a.ln(zero);
    assert_eq!(a.node(l), &Node::Func(Func::Ln, zero));
    assert_eq!(a.eval(l, &[]), f64::NEG_INFINITY);
    let inv = a.powi(zero, -1);
    assert!(a.as_num(inv).is_none());
    assert_eq!(a.eval(inv, &[]), f64::INFINITY);
}

#[test]
fn sums_and_products_are_order_free() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y", "z"]);
    let (x, y, z) = (v[0], v[1], v[2]);
    let xy = a.add(&[x, y]);
    let s1 = a.add(&[xy, z]);
    let yz = a.add(&[y, z]);
    let s2 = a.add(&[x, yz]);
    let s3 = a.add(&[z, y, x]);
    assert_eq!(s1, s2);
    assert_eq!(s1, s3);
    let p1 = a.mul(&[x, y, z]);
    let zx = a.mul(&[z, x]);
    let p2 = a.mul(&[y, zx]);
    assert_eq!(p1, p2);
}

#[test]
fn numbers_distribute_over_a_single_sum() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y"]);
    let s = a.add(&[v[0], v[1]]);
    let two_s = a.scale(2.0, s);
    let tx = a.scale(2.0, v[0]);
    let ty = a.scale(2.0, v[1]);
    assert_eq!(two_s, a.add(&[tx, ty]));
    // so s − s cancels term by term
    let d = a.sub(s, s);
    assert!(a.is_zero(d));
}

#[test]
fn symbolic_powers_combine_as_a_whole() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y"]);
    let xy = a.pow(v[0], v[1]);
    let two = a.num(2.0);
    assert_eq!(a.mul(&[xy, xy]), a.pow(xy, two));
}

#[test]
fn a_fractional_power_squared_reflattens() {
    // sqrt(x y) · sqrt(x y) = x y, a flat product, not a product holding a product.
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y", "z"]);
    let xy = a.mul(&[v[0], v[1]]);
    let r = a.sqrt(xy);
    let p = a.mul(&[r, r, v[2]]);
    assert_eq!(p, a.mul(&[v[0], v[1], v[2]]));
    assert!(matches!(a.node(p), Node::Mul(fs) if fs.len() == 3));
}

#[test]
fn odd_and_even_functions_take_the_sign_out() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y"]);
    let (x, y) = (v[0], v[1]);
    let mx = a.neg(x);
    let s = a.sin(x);
    let sm = a.sin(mx);
    assert_eq!(sm, a.neg(s));
    assert_eq!(a.cos(mx), a.cos(x));
    assert_eq!(a.abs(mx), a.abs(x));
    let t = a.tanh(x);
    let tm = a.tanh(mx);
    assert_eq!(tm, a.neg(t));
    // sin(x − y) and sin(y − x) are built as one node and its negative.
    let d1 = a.sub(x, y);
    let d2 = a.sub(y, x);
    let s1 = a.sin(d1);
    let s2 = a.sin(d2);
    let z = a.add(&[s1, s2]);
    assert!(a.is_zero(z));
    assert_eq!(a.cos(d1), a.cos(d2));
    // −3x: a negative coefficient.
    let m3x = a.scale(-3.0, x);
    let p3x = a.scale(3.0, x);
    let s3 = a.sin(p3x);
    assert_eq!(a.sin(m3x), a.neg(s3));
}

#[test]
fn pythagoras_in_sums() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["psi", "m", "v"]);
    let (psi, m, vv) = (v[0], v[1], v[2]);
    let s = a.sin(psi);
    let c = a.cos(psi);
    let s2 = a.powi(s, 2);
    let c2 = a.powi(c, 2);
    let one = a.one();
    assert_eq!(a.add(&[s2, c2]), one);
    // m v² sin²ψ / 2 + m v² cos²ψ / 2 = m v² / 2 (a rotating velocity's square)
    let v2 = a.powi(vv, 2);
    let t1 = a.mul(&[m, v2, s2]);
    let t1 = a.scale(0.5, t1);
    let t2 = a.mul(&[c2, v2, m]);
    let t2 = a.scale(0.5, t2);
    let sum = a.add(&[t1, t2]);
    let expect = a.mul(&[m, v2]);
    assert_eq!(sum, a.scale(0.5, expect));
    // Unequal coefficients stay: 2 sin² + 3 cos² is a sum of two terms.
    let a2 = a.scale(2.0, s2);
    let a3 = a.scale(3.0, c2);
    let u = a.add(&[a2, a3]);
    assert!(matches!(a.node(u), Node::Add(ts) if ts.len() == 2));
    // With a third term and a constant: 1 + sin² + cos² + m = 2 + m.
    let sum = a.add(&[one, s2, m, c2]);
    let two = a.num(2.0);
    assert_eq!(sum, a.add(&[two, m]));
}

#[test]
fn ramps_and_steps() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y"]);
    let (x, y) = (v[0], v[1]);
    let r = a.relu(x);
    assert_eq!(a.relu(r), r);
    let xv = vid(&a, "x");
    let h = a.heaviside(x);
    assert_eq!(a.diff(r, xv), h);
    let z = a.diff(h, xv);
    assert!(a.is_zero(z));
    let mx = a.max(x, y);
    let mn = a.min(x, y);
    // max(2, 5) = 5, min(2, 5) = 2; max(−1, −4) = −1, min(−1, −4) = −4: exact, as relu of a
    // difference of small integers is exact.
    assert_eq!(a.eval_many(&[mx, mn], &[2.0, 5.0]), vec![5.0, 2.0]);
    assert_eq!(a.eval_many(&[mx, mn], &[-1.0, -4.0]), vec![-1.0, -4.0]);
    // Dead band of clearance 1: relu(x − 1) − relu(−x − 1) is 0 inside, x ∓ 1 outside.
    let one = a.one();
    let xm1 = a.sub(x, one);
    let r1 = a.relu(xm1);
    let nx = a.neg(x);
    let nxm1 = a.sub(nx, one);
    let r2 = a.relu(nxm1);
    let band = a.sub(r1, r2);
    let vals: Vec<f64> = [-3.0, -0.5, 0.0, 0.5, 3.0].iter().map(|&t| a.eval(band, &[t, 0.0])).collect();
    assert_eq!(vals, vec![-2.0, 0.0, 0.0, 0.0, 2.0]);
}

#[test]
fn new_functions_differentiate() {
    let mut a = Arena::new();
    let x = a.var("x");
    let xv = vid(&a, "x");
    let t = a.tanh(x);
    let at = a.atan(x);
    let dt = a.diff(t, xv);
    let dat = a.diff(at, xv);
    let p = 0.7_f64;
    // tanh' = 1 − tanh², atan' = 1/(1 + x²); a few roundings on O(1) values: 1e-15.
    assert!((a.eval(dt, &[p]) - (1.0 - p.tanh().powi(2))).abs() < 1e-15);
    assert!((a.eval(dat, &[p]) - 1.0 / (1.0 + p * p)).abs() < 1e-15);
}

// ---- tables ----

#[test]
fn tables_evaluate_differentiate_and_share() {
    let mut a = Arena::new();
    let x = a.var("x");
    let xv = vid(&a, "x");
    let t = a.add_table("k", Interp::Linear, vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 3.0]).unwrap();
    let t_again = a.add_table("k", Interp::Linear, vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 3.0]).unwrap();
    assert_eq!(t, t_again);
    let e = a.apply_table(t, x);
    assert_eq!(a.apply_table(t_again, x), e);
    // Segments: slope 2 on [0, 1), slope 1/2 from 1 on; extrapolated with the end slopes.
    // 0.5 → 1; 2 → 2 + 0.5 = 2.5; −1 → −2; 5 → 2 + 0.5·4 = 4 (all exact in binary).
    let vals: Vec<f64> = [0.5, 2.0, -1.0, 5.0].iter().map(|&p| a.eval(e, &[p])).collect();
    assert_eq!(vals, vec![1.0, 2.5, -2.0, 4.0]);
    let d = a.diff(e, xv);
    // The derivative is the step table of the slopes; at the breakpoint 1 the right slope.
    let ds: Vec<f64> = [-1.0, 0.5, 1.0, 9.0].iter().map(|&p| a.eval(d, &[p])).collect();
    assert_eq!(ds, vec![2.0, 2.0, 0.5, 0.5]);
    let s = a.slope_table(t).unwrap();
    assert_eq!(a.node(d), &Node::Table(s, x));
    assert_eq!(a.table(s).interp, Interp::Step);
    assert_eq!(a.table(s).name, "k_slope");
    let z = a.diff(d, xv);
    assert!(a.is_zero(z));
    // A number argument folds: k(2) = 2.5.
    let two = a.num(2.0);
    assert_eq!(a.apply_table(t, two), a.num(2.5));
    assert!(a.eval(e, &[f64::NAN]).is_nan());
}

#[test]
fn bad_tables_are_rejected_with_a_reason() {
    let mut a = Arena::new();
    let e = a.add_table("f", Interp::Linear, vec![0.0, 1.0], vec![0.0]).unwrap_err();
    assert_eq!(e.to_string(), "table `f`: 2 breakpoints but 1 values");
    let e = a.add_table("f", Interp::Linear, vec![0.0, 1.0, 1.0], vec![0.0, 1.0, 2.0]).unwrap_err();
    assert_eq!(e.to_string(), "table `f`: breakpoints must increase strictly, but x[1] = 1 and x[2] = 1");
    let e = a.add_table("f", Interp::Linear, vec![0.0], vec![0.0]).unwrap_err();
    assert_eq!(e.to_string(), "table `f`: Linear interpolation needs at least 2 points, got 1");
    let e = a.add_table("f", Interp::Step, vec![0.0, f64::NAN], vec![0.0, 1.0]).unwrap_err();
    assert!(matches!(e, SymError::Table { ref reason, .. } if reason == "breakpoint 1 is not finite"));
    assert!(a.add_table("f", Interp::Step, vec![0.0], vec![4.0]).is_ok());
}

// ---- printing ----

#[test]
fn display_reads_like_a_formula() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y", "m", "v", "psi", "r0"]);
    let (x, y, m, vv, psi, r0) = (v[0], v[1], v[2], v[3], v[4], v[5]);
    let x2 = a.powi(x, 2);
    assert_eq!(a.display(x2), "x^2");
    let two_xy = a.mul(&[x, y]);
    let two_xy = a.scale(2.0, two_xy);
    assert_eq!(a.display(two_xy), "2*x*y");
    let d = a.sub(y, x);
    assert_eq!(a.display(d), "y - x");
    let md = a.sub(x, y);
    assert_eq!(a.display(md), "x - y");
    let v2 = a.powi(vv, 2);
    let ke = a.mul(&[m, v2]);
    let ke = a.scale(0.5, ke);
    assert_eq!(a.display(ke), "m*v^2/2");
    let s = a.sin(psi);
    let q = a.div(s, r0);
    assert_eq!(a.display(q), "sin(psi)/r0");
    let xy = a.add(&[x, y]);
    let r = a.sqrt(xy);
    assert_eq!(a.display(r), "sqrt(x + y)");
    let inv = a.powi(x, -1);
    assert_eq!(a.display(inv), "1/x");
    let p = a.mul(&[xy, m]);
    assert_eq!(a.display(p), "m*(x + y)");
    let q2 = a.div(m, two_xy);
    assert_eq!(a.display(q2), "m/(2*x*y)");
    let three = a.num(3.0);
    let sum = a.add(&[three, x2, s]);
    assert_eq!(a.display(sum), "x^2 + sin(psi) + 3");
    let neg = a.scale(-1.5, x);
    let neg = a.sub(neg, y);
    assert_eq!(a.display(neg), "-y - 1.5*x");
    let c = a.num(1.5e-7);
    let cx = a.mul(&[c, x]);
    assert_eq!(a.display(cx), "1.5e-7*x");
    let pw = a.pow(x, y);
    let pw2 = a.pow(xy, md);
    assert_eq!(a.display(pw), "x^y");
    assert_eq!(a.display(pw2), "(x + y)^(x - y)");
}

#[test]
fn latex_uses_fractions_and_symbols() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["m", "y_d", "psi", "k_y", "r0"]);
    let (m, yd, psi, ky, r0) = (v[0], v[1], v[2], v[3], v[4]);
    let y2 = a.powi(yd, 2);
    let ke = a.mul(&[m, y2]);
    let ke = a.scale(0.5, ke);
    assert_eq!(a.latex_default(ke), "\\frac{m \\dot{y}^{2}}{2}");
    let s = a.sin(psi);
    let s2 = a.powi(s, 2);
    let e = a.mul(&[ky, s2]);
    assert_eq!(a.latex_default(e), "k_{y} \\sin^{2}\\left(\\psi\\right)");
    let q = a.div(psi, r0);
    assert_eq!(a.latex_default(q), "\\frac{\\psi}{r_{0}}");
    let custom = a.latex(q, |v| format!("v{}", v.0));
    assert_eq!(custom, "\\frac{v2}{v4}");
    let x = a.abs(psi);
    assert_eq!(a.latex_default(x), "\\left|\\psi\\right|");
}

#[test]
fn latex_symbols() {
    assert_eq!(latex_symbol("gamma"), "\\gamma");
    assert_eq!(latex_symbol("psi_d"), "\\dot{\\psi}");
    assert_eq!(latex_symbol("y_dd"), "\\ddot{y}");
    assert_eq!(latex_symbol("ky"), "k_{y}");
    assert_eq!(latex_symbol("Jz"), "J_{z}");
    assert_eq!(latex_symbol("f11"), "f_{11}");
    assert_eq!(latex_symbol("m_car"), "m_{\\mathrm{car}}");
    assert_eq!(latex_symbol("mass"), "\\mathrm{mass}");
    assert_eq!(latex_symbol("V"), "V");
    assert_eq!(latex_symbol("ky2"), "k_{y2}");
    assert_eq!(latex_symbol("beta1"), "\\beta_{1}");
    assert_eq!(latex_symbol("mass2"), "\\mathrm{mass}_{2}");
    assert_eq!(latex_symbol("r0_d"), "\\dot{r}_{0}");
}

// ---- expansion ----

#[test]
fn taylor_of_elementary_functions() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["psi", "y", "b"]);
    let (psi, y, b) = (v[0], v[1], v[2]);
    let (pv, yv) = (vid(&a, "psi"), vid(&a, "y"));
    // cos ψ ≈ 1 − ψ²/2
    let c = a.cos(psi);
    let t = a.taylor(c, &[pv], 2).unwrap();
    let one = a.one();
    let p2 = a.powi(psi, 2);
    let hp2 = a.scale(0.5, p2);
    assert_eq!(t, a.sub(one, hp2));
    assert_eq!(a.taylor(c, &[pv], 1).unwrap(), one);
    // b sin ψ · y ≈ b ψ y (degree 2 in (ψ, y)); b stays symbolic.
    let s = a.sin(psi);
    let e = a.mul(&[b, s, y]);
    let t = a.taylor(e, &[pv, yv], 2).unwrap();
    assert_eq!(t, a.mul(&[b, psi, y]));
    let z = a.taylor(e, &[pv, yv], 1).unwrap();
    assert!(a.is_zero(z));
    // 1/(1 + ψ) ≈ 1 − ψ + ψ²
    let s1 = a.add(&[one, psi]);
    let inv = a.powi(s1, -1);
    let t = a.taylor(inv, &[pv], 2).unwrap();
    let mp = a.neg(psi);
    assert_eq!(t, a.add(&[one, mp, p2]));
    // ψ³ vanishes to second order.
    let p3 = a.powi(psi, 3);
    let z = a.taylor(p3, &[pv], 2).unwrap();
    assert!(a.is_zero(z));
}

#[test]
fn taylor_reports_missing_expansions() {
    let mut a = Arena::new();
    let x = a.var("x");
    let xv = vid(&a, "x");
    let inv = a.powi(x, -1);
    let err = a.taylor(inv, &[xv], 2).unwrap_err();
    assert_eq!(
        err.to_string(),
        "cannot expand `1/x`: a power with this exponent of an expression that vanishes at the point"
    );
    let l = a.ln(x);
    assert!(matches!(a.taylor(l, &[xv], 1), Err(SymError::Taylor { .. })));
    let r = a.sqrt(x);
    assert!(a.taylor(r, &[xv], 2).is_err());
    // x^2.5 = o(x²): zero to second order.
    let k = a.num(2.5);
    let p = a.pow(x, k);
    let z = a.taylor(p, &[xv], 2).unwrap();
    assert!(a.is_zero(z));
    let err = a.taylor(x, &[xv], 3).unwrap_err();
    assert!(err.to_string().contains("orders 0, 1 and 2"));
}

#[test]
fn coefficients_free_vars_and_polynomials() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "p", "q"]);
    let (x, p, q) = (v[0], v[1], v[2]);
    let (xv, pv, qv) = (vid(&a, "x"), vid(&a, "p"), vid(&a, "q"));
    // (p x + q)² = p² x² + 2 p q x + q²
    let px = a.mul(&[p, x]);
    let l = a.add(&[px, q]);
    let e = a.powi(l, 2);
    let c2 = a.coefficient(e, xv, 2);
    assert_eq!(c2, a.powi(p, 2));
    let c1 = a.coefficient(e, xv, 1);
    let pq = a.mul(&[p, q]);
    assert_eq!(c1, a.scale(2.0, pq));
    let c0 = a.coefficient(e, xv, 0);
    assert_eq!(c0, a.powi(q, 2));
    let z = a.coefficient(e, xv, 3);
    assert!(a.is_zero(z));
    assert_eq!(a.free_vars(e), vec![xv, pv, qv]);
    assert_eq!(a.free_vars(px), vec![xv, pv]);
    assert!(a.is_polynomial_in(e, &[xv]));
    let s = a.sin(p);
    let f = a.mul(&[s, e]);
    assert!(a.is_polynomial_in(f, &[xv, qv]));
    assert!(!a.is_polynomial_in(f, &[pv]));
    let inv = a.powi(x, -1);
    assert!(!a.is_polynomial_in(inv, &[xv]));
    assert!(a.is_polynomial_in(inv, &[pv]));
}

// ---- schedule ----

#[test]
fn schedule_orders_needed_nodes_and_counts_uses() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y", "unused"]);
    let (x, y) = (v[0], v[1]);
    let s = a.add(&[x, y]); // x + y, used by both outputs
    let sin_s = a.sin(s);
    let cos_s = a.cos(s);
    let o1 = a.mul(&[sin_s, x]);
    let o2 = a.add(&[cos_s, sin_s]);
    let sch = schedule(&a, &[o1, o2, o1]);
    // needed: x, y, x+y, sin, cos, o1, o2 (not `unused`), ascending ids.
    assert_eq!(sch.len(), 7);
    assert!(sch.nodes.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(sch.slot(v[2]), None);
    // x: child of x+y and of o1 → 2; x+y: child of sin and cos → 2; sin: of o1 and o2 → 2;
    // cos: of o2 → 1; o1: listed twice in the outputs → 2; o2: once → 1.
    assert_eq!([x, y, s, sin_s, cos_s, o1, o2].map(|e| sch.uses_of(e)), [2, 1, 2, 2, 1, 2, 1]);
    // Shared temporaries: interior nodes used twice (x is a variable: written in place).
    assert_eq!(sch.temporaries().collect::<Vec<_>>(), vec![s, sin_s, o1]);
    assert!(!sch.is_shared(x) && !sch.is_shared(cos_s));
    // Every child is scheduled before its parent.
    for (k, &e) in sch.nodes.iter().enumerate() {
        a.node(e).for_each_child(|c| assert!(sch.slot(c).unwrap() < k));
    }
    assert!(sch.tables.is_empty());
}

#[test]
fn schedule_lists_tables() {
    let mut a = Arena::new();
    let x = a.var("x");
    let t = a.add_table("k", Interp::Linear, vec![0.0, 1.0], vec![0.0, 1.0]).unwrap();
    let e = a.apply_table(t, x);
    let xv = vid(&a, "x");
    let d = a.diff(e, xv);
    let sch = schedule(&a, &[e, d]);
    let s = a.slope_table(t).unwrap();
    assert_eq!(sch.tables, vec![t, s]);
}

#[test]
fn subs_rebuilds_canonically() {
    let mut a = Arena::new();
    let v = vars(&mut a, &["x", "y"]);
    let (x, y) = (v[0], v[1]);
    let xv = vid(&a, "x");
    let e = a.sub(x, y);
    let map = HashMap::from([(xv, y)]);
    let z = a.subs(e, &map);
    assert!(a.is_zero(z));
}
