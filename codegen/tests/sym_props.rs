//! Property tests of the symbolic engine: random expression trees over three variables, built
//! through the canonicalising constructors and evaluated by an independent naive evaluator.
//!
//! Tolerances are relative to a magnitude `mag` computed alongside the naive value: it bounds
//! the sum of the absolute values of the intermediate results, weighted by how much each one
//! moves the final value (a first-order condition bound). Reassociating a sum or product
//! changes the result by at most about (number of operations) × ε × mag; the trees have at
//! most ~60 operations, so 1e-12 × mag (≈ 4500 ε) leaves a wide margin while still catching any
//! wrong rewrite, which changes the value by O(1) relative.

use std::collections::HashMap;

use proptest::prelude::*;
use rail_codegen::sym::{Arena, ExprId, Interp, TableId, VarId};

/// A random expression tree (the reference form).
#[derive(Clone, Debug)]
enum T {
    Num(f64),
    Var(usize),
    Add(Box<T>, Box<T>),
    Sub(Box<T>, Box<T>),
    Mul(Box<T>, Box<T>),
    Div(Box<T>, Box<T>),
    Neg(Box<T>),
    Powi(Box<T>, i32),
    /// sqrt(1 + a²): a fractional power of a positive base.
    Hyp(Box<T>),
    Sin(Box<T>),
    Cos(Box<T>),
    Exp(Box<T>),
    Tanh(Box<T>),
    Atan(Box<T>),
    /// Non-smooth: only in value tests.
    Abs(Box<T>),
    Relu(Box<T>),
    Table(Box<T>),
}

/// The table used by `T::Table`: breakpoints −1, 0, 0.5, 2 with values 1, 0, 0.25, 3.
const TXS: [f64; 4] = [-1.0, 0.0, 0.5, 2.0];
const TYS: [f64; 4] = [1.0, 0.0, 0.25, 3.0];

fn leaf() -> impl Strategy<Value = T> {
    prop_oneof![
        prop::sample::select(vec![-2.0, -1.0, 0.5, 1.0, 2.0, 3.0]).prop_map(T::Num),
        (0usize..3).prop_map(T::Var),
        (0usize..3).prop_map(T::Var),
    ]
}

fn tree(smooth: bool) -> impl Strategy<Value = T> {
    leaf().prop_recursive(4, 40, 2, move |inner| {
        let b = |t: T| Box::new(t);
        let mut options: Vec<BoxedStrategy<T>> = vec![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| T::Add(b(x), b(y))).boxed(),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| T::Sub(b(x), b(y))).boxed(),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| T::Mul(b(x), b(y))).boxed(),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| T::Div(b(x), b(y))).boxed(),
            inner.clone().prop_map(move |x| T::Neg(b(x))).boxed(),
            (inner.clone(), -1i32..4).prop_map(move |(x, k)| T::Powi(b(x), k)).boxed(),
            inner.clone().prop_map(move |x| T::Hyp(b(x))).boxed(),
            inner.clone().prop_map(move |x| T::Sin(b(x))).boxed(),
            inner.clone().prop_map(move |x| T::Cos(b(x))).boxed(),
            inner.clone().prop_map(move |x| T::Exp(b(x))).boxed(),
            inner.clone().prop_map(move |x| T::Tanh(b(x))).boxed(),
            inner.clone().prop_map(move |x| T::Atan(b(x))).boxed(),
        ];
        if !smooth {
            options.push(inner.clone().prop_map(move |x| T::Abs(b(x))).boxed());
            options.push(inner.clone().prop_map(move |x| T::Relu(b(x))).boxed());
            options.push(inner.clone().prop_map(move |x| T::Table(b(x))).boxed());
        }
        prop::strategy::Union::new(options)
    })
}

/// Naive value, magnitude (see the module doc) and the smallest |denominator| met.
#[derive(Clone, Copy, Debug)]
struct Val {
    v: f64,
    mag: f64,
    min_den: f64,
}

fn naive_table(x: f64) -> f64 {
    // Independent of `Table::eval`: linear scan for the segment, end segments extrapolated.
    let mut i = 0;
    while i + 2 < TXS.len() && x >= TXS[i + 1] {
        i += 1;
    }
    TYS[i] + (TYS[i + 1] - TYS[i]) / (TXS[i + 1] - TXS[i]) * (x - TXS[i])
}

fn naive(t: &T, x: &[f64; 3]) -> Val {
    let un = |a: Val, v: f64, dmag: f64| Val { v, mag: v.abs() + dmag * a.mag, min_den: a.min_den };
    match t {
        T::Num(c) => Val { v: *c, mag: c.abs(), min_den: f64::INFINITY },
        T::Var(i) => Val { v: x[*i], mag: x[*i].abs(), min_den: f64::INFINITY },
        T::Add(a, b) | T::Sub(a, b) => {
            let (a, b) = (naive(a, x), naive(b, x));
            let v = if matches!(t, T::Add(..)) { a.v + b.v } else { a.v - b.v };
            Val { v, mag: a.mag + b.mag, min_den: a.min_den.min(b.min_den) }
        }
        T::Mul(a, b) => {
            let (a, b) = (naive(a, x), naive(b, x));
            Val { v: a.v * b.v, mag: a.mag * b.mag, min_den: a.min_den.min(b.min_den) }
        }
        T::Div(a, b) => {
            let (a, b) = (naive(a, x), naive(b, x));
            let v = a.v / b.v;
            let mag = a.mag / b.v.abs() + a.v.abs() * b.mag / (b.v * b.v);
            Val { v, mag, min_den: a.min_den.min(b.min_den).min(b.v.abs()) }
        }
        T::Neg(a) => {
            let a = naive(a, x);
            Val { v: -a.v, ..a }
        }
        T::Powi(a, k) => {
            let a = naive(a, x);
            let v = a.v.powi(*k);
            let d = (*k as f64) * a.v.powi(k - 1);
            let mut r = un(a, v, d.abs());
            if *k < 0 {
                r.min_den = r.min_den.min(a.v.abs());
            }
            r
        }
        T::Hyp(a) => {
            let a = naive(a, x);
            let v = (1.0 + a.v * a.v).sqrt();
            un(a, v, 1.0)
        }
        T::Sin(a) => {
            let a = naive(a, x);
            un(a, a.v.sin(), 1.0)
        }
        T::Cos(a) => {
            let a = naive(a, x);
            un(a, a.v.cos(), 1.0)
        }
        T::Exp(a) => {
            let a = naive(a, x);
            un(a, a.v.exp(), a.v.exp())
        }
        T::Tanh(a) => {
            let a = naive(a, x);
            un(a, a.v.tanh(), 1.0)
        }
        T::Atan(a) => {
            let a = naive(a, x);
            un(a, a.v.atan(), 1.0)
        }
        T::Abs(a) => {
            let a = naive(a, x);
            un(a, a.v.abs(), 1.0)
        }
        T::Relu(a) => {
            let a = naive(a, x);
            un(a, a.v.max(0.0), 1.0)
        }
        T::Table(a) => {
            let a = naive(a, x);
            // steepest segment slope: 2/1.5 and 0.5 … (3 − 0.25)/1.5 < 2
            un(a, naive_table(a.v), 2.0)
        }
    }
}

struct Ctx {
    a: Arena,
    v: [ExprId; 3],
    vid: [VarId; 3],
    table: TableId,
}

impl Ctx {
    fn new() -> Ctx {
        let mut a = Arena::new();
        let v = [a.var("x0"), a.var("x1"), a.var("x2")];
        let vid = [VarId(0), VarId(1), VarId(2)];
        let table = a.add_table("t", Interp::Linear, TXS.to_vec(), TYS.to_vec()).unwrap();
        Ctx { a, v, vid, table }
    }

    fn build(&mut self, t: &T) -> ExprId {
        match t {
            T::Num(c) => self.a.num(*c),
            T::Var(i) => self.v[*i],
            T::Add(x, y) => {
                let (x, y) = (self.build(x), self.build(y));
                self.a.add(&[x, y])
            }
            T::Sub(x, y) => {
                let (x, y) = (self.build(x), self.build(y));
                self.a.sub(x, y)
            }
            T::Mul(x, y) => {
                let (x, y) = (self.build(x), self.build(y));
                self.a.mul(&[x, y])
            }
            T::Div(x, y) => {
                let (x, y) = (self.build(x), self.build(y));
                self.a.div(x, y)
            }
            T::Neg(x) => {
                let x = self.build(x);
                self.a.neg(x)
            }
            T::Powi(x, k) => {
                let x = self.build(x);
                self.a.powi(x, *k)
            }
            T::Hyp(x) => {
                let x = self.build(x);
                let x2 = self.a.powi(x, 2);
                let one = self.a.one();
                let s = self.a.add(&[one, x2]);
                self.a.sqrt(s)
            }
            T::Sin(x) => {
                let x = self.build(x);
                self.a.sin(x)
            }
            T::Cos(x) => {
                let x = self.build(x);
                self.a.cos(x)
            }
            T::Exp(x) => {
                let x = self.build(x);
                self.a.exp(x)
            }
            T::Tanh(x) => {
                let x = self.build(x);
                self.a.tanh(x)
            }
            T::Atan(x) => {
                let x = self.build(x);
                self.a.atan(x)
            }
            T::Abs(x) => {
                let x = self.build(x);
                self.a.abs(x)
            }
            T::Relu(x) => {
                let x = self.build(x);
                self.a.relu(x)
            }
            T::Table(x) => {
                let x = self.build(x);
                self.a.apply_table(self.table, x)
            }
        }
    }
}

/// Values that keep the naive evaluation well conditioned: finite, moderate, no denominator
/// near zero.
fn usable(r: &Val) -> bool {
    r.v.is_finite() && r.mag < 1e8 && r.min_den > 0.05
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64]
}

fn config() -> ProptestConfig {
    // Small counts keep the debug test suite fast; PROPTEST_CASES=20000 gives a longer run.
    // About one case in five is rejected as ill-conditioned (see `usable`); the reject limit
    // is raised so that long runs do not abort on the count alone.
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256);
    ProptestConfig { cases, max_global_rejects: 1_000_000, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn canonical_forms_preserve_value(t in tree(false), x in point()) {
        let r = naive(&t, &x);
        prop_assume!(usable(&r));
        let mut c = Ctx::new();
        let e = c.build(&t);
        let got = c.a.eval(e, &x);
        prop_assert!((got - r.v).abs() <= 1e-12 * r.mag.max(1.0),
            "{} = {got}, naive {} (mag {})", c.a.display(e), r.v, r.mag);
    }

    #[test]
    fn equal_trees_share_one_node(t in tree(false), u in tree(false)) {
        let mut c = Ctx::new();
        let e1 = c.build(&t);
        let n = c.a.len();
        let e2 = c.build(&t);
        prop_assert_eq!(e1, e2);
        // Rebuilding creates nothing new.
        prop_assert_eq!(c.a.len(), n);
        // Commutativity of the binary constructors: a + b and b + a are one node, as are a·b
        // and b·a (exact, since each side contributes at most one coefficient per term).
        let f = c.build(&u);
        let s1 = c.a.add(&[e1, f]);
        let s2 = c.a.add(&[f, e1]);
        prop_assert_eq!(s1, s2);
        let p1 = c.a.mul(&[e1, f]);
        let p2 = c.a.mul(&[f, e1]);
        prop_assert_eq!(p1, p2);
    }

    #[test]
    fn derivatives_match_central_differences(t in tree(true), x in point(), k in 0usize..3) {
        // Denominators ≥ 0.2 also at the difference points keep f⁽⁵⁾ small (see below).
        let h = 1e-3;
        for dx in [-h, 0.0, h] {
            let mut y = x;
            y[k] += dx;
            let r = naive(&t, &y);
            prop_assume!(usable(&r) && r.mag < 1e4 && r.min_den > 0.2);
        }
        let r = naive(&t, &x);
        let mut c = Ctx::new();
        let e = c.build(&t);
        let d = c.a.diff(e, c.vid[k]);
        let exact = c.a.eval(d, &x);
        // Richardson-extrapolated central differences: D(h) = (f(x+h) − f(x−h))/2h has error
        // h² f'''/6 + O(h⁴), and R(h) = (4 D(h/2) − D(h))/3 cancels the h² term, leaving O(h⁴).
        // Rounding adds about ε·mag/h ≈ 1e-12·mag at h/4 = 2.5e-4. The O(h⁴) term is not bounded
        // by mag for fast oscillations (cos(exp(3x)) has f⁽⁵⁾ ~ 1e12), so it is estimated from
        // the differences themselves: R(h/2) is off by about |R(h) − R(h/2)|/16, and that
        // estimate (which never looks at the symbolic derivative) is added to the tolerance.
        // Cases the differences cannot resolve to 1e-4 are skipped, so a wrong derivative (off
        // by O(1) relative) is always caught.
        let f = |c: &Ctx, dx: f64| {
            let mut y = x;
            y[k] += dx;
            c.a.eval(e, &y)
        };
        let d = |c: &Ctx, h: f64| (f(c, h) - f(c, -h)) / (2.0 * h);
        let rich = |c: &Ctx, h: f64| (4.0 * d(c, h / 2.0) - d(c, h)) / 3.0;
        let (r1, r2) = (rich(&c, h), rich(&c, h / 2.0));
        let scale = (r.mag + exact.abs()).max(1.0);
        prop_assume!((r1 - r2).abs() <= 1e-4 * scale);
        let fd = r2;
        let tol = 1e-8 * scale + (r1 - r2).abs();
        prop_assert!((exact - fd).abs() <= tol, "d/dx{k} {} = {exact}, fd {fd}", c.a.display(e));
    }

    #[test]
    fn subs_then_eval_is_eval_at_substituted_values(t in tree(false), s in tree(false), x in point()) {
        let rs = naive(&s, &x);
        prop_assume!(usable(&rs) && rs.v.abs() < 2.0);
        let y = [rs.v, x[1], x[2]];
        let r = naive(&t, &y);
        prop_assume!(usable(&r));
        let mut c = Ctx::new();
        let e = c.build(&t);
        let se = c.build(&s);
        let map = HashMap::from([(c.vid[0], se)]);
        let sub = c.a.subs(e, &map);
        let got = c.a.eval(sub, &x);
        let direct = c.a.eval(e, &y);
        // x0 itself carries the rounding of s (≈ 60 ε·mag_s); it moves t by at most mag_t times
        // that relative amount. Kinks (abs, relu, tables) are Lipschitz so the bound holds.
        let tol = 1e-12 * r.mag.max(1.0) * (1.0 + rs.mag);
        prop_assert!((got - direct).abs() <= tol, "{} vs {}", got, direct);
        prop_assert!((got - r.v).abs() <= tol, "{} vs naive {}", got, r.v);
    }

    #[test]
    fn taylor_of_a_quadratic_is_exact(
        lin1 in prop::collection::vec(tree(true), 3),
        lin2 in prop::collection::vec(tree(true), 3),
        x in point(),
    ) {
        // p = (a0 + a1 x0 + a2 x1)(b0 + b1 x0 + b2 x1) with coefficients functions of x2 only:
        // a polynomial of degree 2 in (x0, x1), so its expansion to second order is itself.
        let only_x2 = |t: &T| -> T { subst_vars(t) };
        let mut c = Ctx::new();
        let mut forms = Vec::new();
        for coeffs in [&lin1, &lin2] {
            let cs: Vec<T> = coeffs.iter().map(only_x2).collect();
            for ct in &cs {
                prop_assume!(usable(&naive(ct, &x)));
            }
            let e: Vec<ExprId> = cs.iter().map(|t| c.build(t)).collect();
            let t1 = c.a.mul(&[e[1], c.v[0]]);
            let t2 = c.a.mul(&[e[2], c.v[1]]);
            forms.push(c.a.add(&[e[0], t1, t2]));
        }
        let p = c.a.mul(&[forms[0], forms[1]]);
        let vars = [c.vid[0], c.vid[1]];
        let tp = c.a.taylor(p, &vars, 2).unwrap();
        prop_assert!(c.a.is_polynomial_in(tp, &vars));
        let (v1, v2) = (c.a.eval(p, &x), c.a.eval(tp, &x));
        let m = c.a.eval(forms[0], &x).abs().max(1.0) * c.a.eval(forms[1], &x).abs().max(1.0);
        // Expanded vs factored evaluation: a few dozen roundings on terms of size ≤ m·(coefficient
        // magnitudes ≤ 1e8 by `usable`); 1e-12 relative to the products' magnitude.
        let scale: f64 = lin1.iter().chain(&lin2).map(|t| naive(&only_x2(t), &x).mag.max(1.0)).product::<f64>().sqrt();
        prop_assert!((v1 - v2).abs() <= 1e-12 * m.max(scale), "{v1} vs {v2}");
    }

    #[test]
    fn taylor_matches_derivatives_at_the_point(t in tree(true), x in point()) {
        // Second-order expansion in (x0, x1) about 0 with x2 symbolic, against the oracle built
        // from memoised derivatives: f(0) + Σ ∂k f(0) xk + ½ Σ ∂kl f(0) xk xl.
        let at0 = [0.0, 0.0, x[2]];
        let r = naive(&t, &at0);
        prop_assume!(usable(&r) && r.mag < 1e4);
        let mut c = Ctx::new();
        let e = c.build(&t);
        let vars = [c.vid[0], c.vid[1]];
        let tp = match c.a.taylor(e, &vars, 2) {
            Ok(tp) => tp,
            Err(err) => return Err(TestCaseError::fail(format!("{err}"))),
        };
        let mut oracle = c.a.eval(e, &at0);
        let mut scale = r.mag.max(1.0);
        for k in 0..2 {
            let dk = c.a.diff(e, vars[k]);
            let gk = c.a.eval(dk, &at0);
            oracle += gk * x[k];
            scale += (gk * x[k]).abs();
            for l in 0..2 {
                let dkl = c.a.diff(dk, vars[l]);
                let hkl = c.a.eval(dkl, &at0);
                oracle += 0.5 * hkl * x[k] * x[l];
                scale += (0.5 * hkl * x[k] * x[l]).abs();
            }
        }
        prop_assume!(oracle.is_finite() && scale < 1e10);
        let got = c.a.eval(tp, &x);
        // Two different evaluation orders of the same polynomial coefficients; each coefficient
        // carries ~100 roundings of intermediate values bounded by `scale`.
        prop_assert!((got - oracle).abs() <= 1e-10 * scale, "{} -> {}: {got} vs {oracle}", c.a.display(e), c.a.display(tp));
    }
}

/// The tree with every variable replaced by x2 (coefficients of the quadratic form).
fn subst_vars(t: &T) -> T {
    let b = |t: &T| Box::new(subst_vars(t));
    match t {
        T::Num(c) => T::Num(*c),
        T::Var(_) => T::Var(2),
        T::Add(x, y) => T::Add(b(x), b(y)),
        T::Sub(x, y) => T::Sub(b(x), b(y)),
        T::Mul(x, y) => T::Mul(b(x), b(y)),
        T::Div(x, y) => T::Div(b(x), b(y)),
        T::Neg(x) => T::Neg(b(x)),
        T::Powi(x, k) => T::Powi(b(x), *k),
        T::Hyp(x) => T::Hyp(b(x)),
        T::Sin(x) => T::Sin(b(x)),
        T::Cos(x) => T::Cos(b(x)),
        T::Exp(x) => T::Exp(b(x)),
        T::Tanh(x) => T::Tanh(b(x)),
        T::Atan(x) => T::Atan(b(x)),
        T::Abs(x) => T::Abs(b(x)),
        T::Relu(x) => T::Relu(b(x)),
        T::Table(x) => T::Table(b(x)),
    }
}
