//! Expansion to second order about a point, polynomial coefficients, free variables.
//!
//! [`Arena::taylor`] expands `e` in the variables `vars` about `vars = 0` (the undisturbed
//! motion, once coordinates are measured from it), keeping every other variable symbolic, and
//! truncates at total degree `order <= 2`:
//!
//! `e ≈ e(0) + Σ_k ∂_k e(0) x_k + Σ_{k<=l} c_kl x_k x_l`, `c_kk = ∂_kk e(0)/2`, `c_kl = ∂_kl e(0)`.
//!
//! It works by truncated-polynomial ("jet") arithmetic over the graph in id order, not by
//! differentiating twice per variable pair: each node gets its value at the point and its
//! linear and quadratic coefficients; sums add them, products multiply them (dropping degree
//! > 2), and a function `f(u)` composes as `f(c) + f'(c) δ + f''(c) δ²/2` with `δ = u − c`.
//!
//! Where the expansion does not exist the result is an error naming the subexpression: a
//! negative or fractional power (below the order) of something that vanishes at the point, a
//! logarithm of it, a symbolic power of it. At a kink of a non-smooth function
//! (`abs`, `relu`, `sign`, `heaviside`, a table breakpoint) exactly at the point, the one-sided
//! conventions of the derivative are used (`sign(0) = 0`, `heaviside(0) = 0`, a table's slope to
//! the right), as [`Arena::diff`] does.

use std::collections::BTreeMap;

use super::{Arena, ExprId, Func, Node, SymError, VarId};

/// A truncated polynomial in the expansion variables: value at the point, linear coefficients
/// by variable position, quadratic coefficients by `(k, l)` with `k <= l`.
#[derive(Clone, Debug)]
struct Jet {
    c: ExprId,
    lin: BTreeMap<usize, ExprId>,
    quad: BTreeMap<(usize, usize), ExprId>,
}

impl Jet {
    fn constant(c: ExprId) -> Jet {
        Jet { c, lin: BTreeMap::new(), quad: BTreeMap::new() }
    }
    fn is_constant(&self) -> bool {
        self.lin.is_empty() && self.quad.is_empty()
    }
}

/// Collects terms per key and sums them at the end.
struct Acc<K: Ord>(BTreeMap<K, Vec<ExprId>>);

impl<K: Ord> Acc<K> {
    fn new() -> Self {
        Acc(BTreeMap::new())
    }
    fn push(&mut self, k: K, t: ExprId) {
        self.0.entry(k).or_default().push(t);
    }
    fn finish(self, arena: &mut Arena) -> BTreeMap<K, ExprId> {
        let mut out = BTreeMap::new();
        for (k, ts) in self.0 {
            let s = arena.add(&ts);
            if !arena.is_zero(s) {
                out.insert(k, s);
            }
        }
        out
    }
}

impl Arena {
    /// Marks the nodes reachable from `roots` (indexed by id, up to the largest root).
    fn reachable(&self, roots: &[ExprId]) -> Vec<bool> {
        let top = roots.iter().map(|e| e.index() + 1).max().unwrap_or(0);
        let mut needed = vec![false; top];
        let mut stack = roots.to_vec();
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut needed[x.index()], true) {
                continue;
            }
            self.node(x).for_each_child(|c| stack.push(c));
        }
        needed
    }

    /// For every node id below `top`: whether it depends on a variable with `is_var[v]`.
    fn depends_mask(&self, top: usize, is_var: impl Fn(VarId) -> bool) -> Vec<bool> {
        let mut dep = vec![false; top];
        for i in 0..top {
            dep[i] = match &self.nodes[i] {
                Node::Num(_) => false,
                Node::Var(v) => is_var(*v),
                node => {
                    let mut d = false;
                    node.for_each_child(|c| d |= dep[c.index()]);
                    d
                }
            };
        }
        dep
    }

    /// The variables `e` depends on, ascending.
    pub fn free_vars(&self, e: ExprId) -> Vec<VarId> {
        let needed = self.reachable(&[e]);
        let mut vs: Vec<VarId> = needed
            .iter()
            .enumerate()
            .filter(|&(_, &n)| n)
            .filter_map(|(i, _)| match self.nodes[i] {
                Node::Var(v) => Some(v),
                _ => None,
            })
            .collect();
        vs.sort();
        vs
    }

    /// Whether `e` is, as built, a polynomial in `vars` (coefficients may be any expressions
    /// of the other variables): only sums, products and non-negative integer powers touch
    /// `vars`. Structural: `sqrt(x^2)` or `(x^2 + 1)/(x^2 + 1)` unsimplified are not.
    pub fn is_polynomial_in(&self, e: ExprId, vars: &[VarId]) -> bool {
        let needed = self.reachable(&[e]);
        let dep = self.depends_mask(needed.len(), |v| vars.contains(&v));
        let mut poly = vec![true; needed.len()];
        for i in 0..needed.len() {
            if !needed[i] || !dep[i] {
                continue;
            }
            poly[i] = match &self.nodes[i] {
                Node::Num(_) | Node::Var(_) => true,
                Node::Add(cs) | Node::Mul(cs) => cs.iter().all(|c| poly[c.index()]),
                Node::Pow(b, x) => {
                    !dep[x.index()] && self.as_num(*x).is_some_and(|k| k >= 0.0 && k.fract() == 0.0) && poly[b.index()]
                }
                Node::Func(..) | Node::Table(..) => false,
            };
        }
        poly[e.index()]
    }

    /// The coefficient of `var^power` in `e`: `(1/power!) ∂^power e/∂var^power` at `var = 0`.
    /// For `e` polynomial in `var` ([`Arena::is_polynomial_in`]) this is exactly the polynomial
    /// coefficient (an expression of the other variables); otherwise it is the Taylor
    /// coefficient about 0, which may not exist (then it contains an unevaluated `0^-k` or
    /// `ln(0)` that evaluates to a non-finite number).
    pub fn coefficient(&mut self, e: ExprId, var: VarId, power: usize) -> ExprId {
        let mut d = e;
        let mut factorial = 1.0;
        for k in 1..=power {
            d = self.diff(d, var);
            factorial *= k as f64;
        }
        let zero = self.zero();
        let map = std::collections::HashMap::from([(var, zero)]);
        let at0 = self.subs(d, &map);
        self.scale(1.0 / factorial, at0)
    }

    /// `e` expanded about `vars = 0` to total degree `order` (0, 1 or 2) in `vars`; see the
    /// module doc. Errors when `order > 2` or the expansion does not exist at the point.
    pub fn taylor(&mut self, e: ExprId, vars: &[VarId], order: usize) -> Result<ExprId, SymError> {
        if order > 2 {
            return Err(SymError::Taylor {
                expr: self.display(e),
                reason: format!("expansion to order {order} requested; orders 0, 1 and 2 are supported"),
            });
        }
        let mut vars_dedup: Vec<VarId> = Vec::new();
        for &v in vars {
            if !vars_dedup.contains(&v) {
                vars_dedup.push(v);
            }
        }
        let pos = |v: VarId| vars_dedup.iter().position(|&w| w == v);
        let needed = self.reachable(&[e]);
        let dep = self.depends_mask(needed.len(), |v| pos(v).is_some());
        let mut jets: Vec<Option<Jet>> = vec![None; needed.len()];
        for i in 0..needed.len() {
            if !needed[i] || !dep[i] {
                continue;
            }
            let node = self.nodes[i].clone();
            let id = ExprId(i as u32);
            let jet_of = |jets: &[Option<Jet>], c: ExprId| jets[c.index()].clone().unwrap_or(Jet::constant(c));
            let jet = match node {
                Node::Num(_) => Jet::constant(id),
                Node::Var(v) => {
                    let zero = self.zero();
                    let one = self.one();
                    let mut j = Jet::constant(zero);
                    if let Some(k) = pos(v)
                        && order >= 1
                    {
                        j.lin.insert(k, one);
                    }
                    j
                }
                Node::Add(ts) => {
                    let parts: Vec<Jet> = ts.iter().map(|&t| jet_of(&jets, t)).collect();
                    self.add_jets(&parts)
                }
                Node::Mul(fs) => {
                    let parts: Vec<Jet> = fs.iter().map(|&f| jet_of(&jets, f)).collect();
                    self.mul_jets(&parts, order)
                }
                Node::Pow(b, x) => {
                    let jb = jet_of(&jets, b);
                    if !dep[x.index()] {
                        self.pow_jet(id, &jb, x, order)?
                    } else {
                        // b^x = exp(x ln b)
                        let jx = jet_of(&jets, x);
                        let jln = self.func_jet(id, Func::Ln, &jb, order)?;
                        let prod = self.mul_jets(&[jx, jln], order);
                        self.func_jet(id, Func::Exp, &prod, order)?
                    }
                }
                Node::Func(f, a) => {
                    let ja = jet_of(&jets, a);
                    self.func_jet(id, f, &ja, order)?
                }
                Node::Table(t, a) => {
                    let ja = jet_of(&jets, a);
                    let f0 = self.apply_table(t, ja.c);
                    let f1 = match self.slope_table(t) {
                        Some(s) => self.apply_table(s, ja.c),
                        None => self.zero(),
                    };
                    let f2 = self.zero();
                    self.compose(&ja, f0, f1, f2, order)
                }
            };
            jets[i] = Some(jet);
        }
        let jet = jets[e.index()].clone().unwrap_or(Jet::constant(e));
        let mut terms = vec![jet.c];
        for (&k, &a) in &jet.lin {
            let x = self.var_expr(vars_dedup[k]);
            terms.push(self.mul(&[a, x]));
        }
        for (&(k, l), &a) in &jet.quad {
            let xk = self.var_expr(vars_dedup[k]);
            let xl = self.var_expr(vars_dedup[l]);
            terms.push(self.mul(&[a, xk, xl]));
        }
        Ok(self.add(&terms))
    }

    fn add_jets(&mut self, parts: &[Jet]) -> Jet {
        let cs: Vec<ExprId> = parts.iter().map(|j| j.c).collect();
        let c = self.add(&cs);
        let mut lin = Acc::new();
        let mut quad = Acc::new();
        for j in parts {
            for (&k, &a) in &j.lin {
                lin.push(k, a);
            }
            for (&kl, &a) in &j.quad {
                quad.push(kl, a);
            }
        }
        Jet { c, lin: lin.finish(self), quad: quad.finish(self) }
    }

    /// Pushes `scale * (a ⊗ b)` symmetrised onto `quad`: the degree-2 part of the product of the
    /// linear forms `a` and `b`.
    fn push_cross(
        &mut self,
        quad: &mut Acc<(usize, usize)>,
        a: &BTreeMap<usize, ExprId>,
        b: &BTreeMap<usize, ExprId>,
        scale: ExprId,
    ) {
        for (&k, &ak) in a {
            for (&l, &bl) in b {
                let key = if k <= l { (k, l) } else { (l, k) };
                let t = self.mul(&[scale, ak, bl]);
                quad.push(key, t);
            }
        }
    }

    fn mul_jets(&mut self, parts: &[Jet], order: usize) -> Jet {
        let cs: Vec<ExprId> = parts.iter().map(|j| j.c).collect();
        let c = self.mul(&cs);
        let d: Vec<usize> = (0..parts.len()).filter(|&i| !parts[i].is_constant()).collect();
        let mut lin = Acc::new();
        let mut quad = Acc::new();
        let except = |arena: &mut Arena, skip: &[usize]| {
            let rest: Vec<ExprId> = (0..cs.len()).filter(|i| !skip.contains(i)).map(|i| cs[i]).collect();
            arena.mul(&rest)
        };
        for (n, &i) in d.iter().enumerate() {
            let p = except(self, &[i]);
            if self.is_zero(p) && order < 2 {
                continue;
            }
            for (&k, &a) in &parts[i].lin {
                let t = self.mul(&[a, p]);
                lin.push(k, t);
            }
            if order >= 2 {
                for (&kl, &a) in &parts[i].quad {
                    let t = self.mul(&[a, p]);
                    quad.push(kl, t);
                }
                for &j in &d[n + 1..] {
                    let pij = except(self, &[i, j]);
                    self.push_cross(&mut quad, &parts[i].lin, &parts[j].lin, pij);
                }
            }
        }
        Jet { c, lin: lin.finish(self), quad: quad.finish(self) }
    }

    /// `f(u)` from `f(c), f'(c), f''(c)`: `f(c) + f'(c) δ + f''(c) δ²/2`.
    fn compose(&mut self, u: &Jet, f0: ExprId, f1: ExprId, f2: ExprId, order: usize) -> Jet {
        let mut lin = Acc::new();
        let mut quad = Acc::new();
        if !self.is_zero(f1) {
            for (&k, &a) in &u.lin {
                let t = self.mul(&[f1, a]);
                lin.push(k, t);
            }
            for (&kl, &a) in &u.quad {
                let t = self.mul(&[f1, a]);
                quad.push(kl, t);
            }
        }
        if order >= 2 && !self.is_zero(f2) {
            let half = self.scale(0.5, f2);
            self.push_cross(&mut quad, &u.lin, &u.lin, half);
        }
        Jet { c: f0, lin: lin.finish(self), quad: quad.finish(self) }
    }

    fn no_expansion(&self, e: ExprId, reason: &str) -> SymError {
        SymError::Taylor { expr: self.display(e), reason: reason.to_string() }
    }

    /// Jet of `b^x` with `x` free of the expansion variables.
    fn pow_jet(&mut self, e: ExprId, b: &Jet, x: ExprId, order: usize) -> Result<Jet, SymError> {
        if self.is_zero(b.c) {
            // b = O(δ): b^k is a plain truncated power for integer k, negligible for k > order.
            return match self.as_num(x) {
                Some(k) if k.fract() == 0.0 && k >= 1.0 => {
                    let mut j = Jet::constant(b.c);
                    if k == 1.0 {
                        return Ok(b.clone());
                    }
                    if k == 2.0 && order >= 2 {
                        let mut quad = Acc::new();
                        let one = self.one();
                        self.push_cross(&mut quad, &b.lin, &b.lin, one);
                        j.quad = quad.finish(self);
                    }
                    Ok(j)
                }
                Some(k) if k > order as f64 => Ok(Jet::constant(b.c)),
                _ => {
                    Err(self.no_expansion(e, "a power with this exponent of an expression that vanishes at the point"))
                }
            };
        }
        let one = self.one();
        let f0 = self.pow(b.c, x);
        let xm1 = self.sub(x, one);
        let cxm1 = self.pow(b.c, xm1);
        let f1 = self.mul(&[x, cxm1]);
        let f2 = if order >= 2 {
            let two = self.num(2.0);
            let xm2 = self.sub(x, two);
            let cxm2 = self.pow(b.c, xm2);
            self.mul(&[x, xm1, cxm2])
        } else {
            self.zero()
        };
        Ok(self.compose(b, f0, f1, f2, order))
    }

    fn func_jet(&mut self, e: ExprId, f: Func, a: &Jet, order: usize) -> Result<Jet, SymError> {
        let c = a.c;
        if f == Func::Ln && self.is_zero(c) && !a.is_constant() {
            return Err(self.no_expansion(e, "a logarithm of an expression that vanishes at the point"));
        }
        let f0 = self.func(f, c);
        if a.is_constant() {
            return Ok(Jet::constant(f0));
        }
        let one = self.one();
        let (f1, f2) = match f {
            Func::Sin => {
                let cc = self.cos(c);
                let s = self.neg(f0);
                (cc, s)
            }
            Func::Cos => {
                let s = self.sin(c);
                let ms = self.neg(s);
                let mc = self.neg(f0);
                (ms, mc)
            }
            Func::Tan => {
                // tan' = 1 + tan², tan'' = 2 tan (1 + tan²)
                let t2 = self.powi(f0, 2);
                let d1 = self.add(&[one, t2]);
                let d2 = self.mul(&[f0, d1]);
                let d2 = self.scale(2.0, d2);
                (d1, d2)
            }
            Func::Exp => (f0, f0),
            Func::Ln => {
                let inv = self.powi(c, -1);
                let inv2 = self.powi(c, -2);
                let m = self.neg(inv2);
                (inv, m)
            }
            Func::Abs => (self.func(Func::Sign, c), self.zero()),
            Func::Sign | Func::Heaviside => (self.zero(), self.zero()),
            Func::Tanh => {
                // tanh' = 1 − tanh², tanh'' = −2 tanh (1 − tanh²)
                let t2 = self.powi(f0, 2);
                let d1 = self.sub(one, t2);
                let d2 = self.mul(&[f0, d1]);
                let d2 = self.scale(-2.0, d2);
                (d1, d2)
            }
            Func::Atan => {
                // atan' = 1/(1 + c²), atan'' = −2c/(1 + c²)²
                let c2 = self.powi(c, 2);
                let s = self.add(&[one, c2]);
                let d1 = self.powi(s, -1);
                let s2 = self.powi(s, -2);
                let d2 = self.mul(&[c, s2]);
                let d2 = self.scale(-2.0, d2);
                (d1, d2)
            }
            Func::Relu => (self.func(Func::Heaviside, c), self.zero()),
        };
        Ok(self.compose(a, f0, f1, f2, order))
    }
}
