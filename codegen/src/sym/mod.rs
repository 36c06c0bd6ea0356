//! The symbolic expression graph.
//!
//! Expressions live in one [`Arena`] as nodes whose children are [`ExprId`]s into it. Nodes are
//! hash-consed: structurally equal expressions are one node, so `a == b` on ids is structural
//! equality of canonical forms. Every node is built through the smart constructors
//! ([`Arena::add`], [`Arena::mul`], [`Arena::pow`], ...) which canonicalise:
//!
//! - constants are folded (`2 * 3 -> 6`, `sin(0) -> 0`);
//! - sums and products are flattened and their operands sorted by id, with at most one numeric
//!   operand, placed first;
//! - like terms are combined (`2x + 3x -> 5x`) and so are like powers (`x^2 * x -> x^3`);
//! - `x + 0`, `x * 1`, `x * 0`, `x^1`, `x^0` vanish.
//!
//! After construction holds: a child's id is always smaller than its parent's, so the ids
//! `0..arena.len()` are a topological order (evaluation loops over them in order).
//! Differentiation is memoised on `(node, variable)`.
//!
//! Further canonical rules (see the unit tests in `tests/sym_canonical.rs`):
//!
//! - odd functions take the sign out of a negative argument (`sin(-x) -> -sin(x)`, likewise
//!   `tan`, `tanh`, `atan`, `sign`), even ones drop it (`cos(-x) -> cos(x)`, `abs(-x) -> abs(x)`).
//!   "Negative" is decided by [`Arena::is_negative_form`], which picks exactly one of `a` and
//!   `-a` for every non-zero `a`, so the rule cannot loop;
//! - in a sum, `c R sin(u)^2 + c R cos(u)^2 -> c R` when both terms carry the same numeric
//!   coefficient `c` and the same remaining factors `R`;
//! - constants fold only when the result is finite (`ln(0)`, `0^-1` stay symbolic and evaluate to
//!   their IEEE values), so every `Num` node holds a finite value unless the caller passed one.
//!
//! Submodules: [`print`] (readable text and LaTeX), [`taylor`] (expansion to second order,
//! coefficients, free variables), [`schedule`] (the evaluation order read by the emitters),
//! [`table`] (tabulated piecewise-linear functions).

use std::collections::HashMap;
use std::fmt;

use rail_runtime::elementary;

pub mod print;
pub mod schedule;
pub mod table;
pub mod taylor;

pub use print::latex_symbol;
pub use schedule::{Schedule, schedule};
pub use table::{Interp, Table, TableId};

/// An expression: an index into its [`Arena`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ExprId(pub u32);

impl ExprId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A variable (a symbol): an index into the arena's variable names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct VarId(pub u32);

impl VarId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Unary elementary functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Abs,
    /// sign(x): −1, 0 or 1 (the derivative of `abs`).
    Sign,
    Tanh,
    /// The principal arc tangent, in (−π/2, π/2).
    Atan,
    /// relu(x) = max(x, 0): `x` if `x > 0`, else `0` (NaN stays NaN). Dead bands and one-sided
    /// contacts are built from it; its derivative is [`Func::Heaviside`].
    Relu,
    /// heaviside(x) = 1 if `x > 0`, 0 if `x <= 0` (so `heaviside(0) = 0`), NaN stays NaN. Its
    /// derivative is taken as 0 (it is one almost everywhere).
    Heaviside,
}

impl Func {
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Abs => x.abs(),
            // The non-standard functions come from the runtime, so that generated code, the tape
            // and `eval` share one definition (and one result bit for bit).
            Func::Sign => elementary::sign(x),
            Func::Tanh => x.tanh(),
            Func::Atan => x.atan(),
            Func::Relu => elementary::relu(x),
            Func::Heaviside => elementary::heaviside(x),
        }
    }
    /// All functions, in declaration order (for tests and emitters that tabulate them).
    pub const ALL: [Func; 11] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Exp,
        Func::Ln,
        Func::Abs,
        Func::Sign,
        Func::Tanh,
        Func::Atan,
        Func::Relu,
        Func::Heaviside,
    ];
    /// Whether `f(-x) = -f(x)`.
    pub fn is_odd(self) -> bool {
        matches!(self, Func::Sin | Func::Tan | Func::Sign | Func::Tanh | Func::Atan)
    }
    /// Whether `f(-x) = f(x)`.
    pub fn is_even(self) -> bool {
        matches!(self, Func::Cos | Func::Abs)
    }
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Tanh => "tanh",
            Func::Atan => "atan",
            Func::Relu => "relu",
            Func::Heaviside => "heaviside",
        }
    }
}

/// A node of the graph. `Num` holds the bits of a finite `f64` (−0 normalised to +0) so the
/// node can be hashed.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Num(u64),
    Var(VarId),
    /// At least two terms, sorted by id, at most one `Num`, first.
    Add(Box<[ExprId]>),
    /// At least two factors, sorted by id, at most one `Num`, first.
    Mul(Box<[ExprId]>),
    Pow(ExprId, ExprId),
    Func(Func, ExprId),
    /// A tabulated function of the argument: `arena.tables()[id]` evaluated at it (see
    /// [`Table::eval`] for the rule every backend follows).
    Table(TableId, ExprId),
}

impl Node {
    /// Calls `f` on every child of the node, in order (base before exponent).
    pub fn for_each_child(&self, mut f: impl FnMut(ExprId)) {
        match self {
            Node::Num(_) | Node::Var(_) => {}
            Node::Add(cs) | Node::Mul(cs) => cs.iter().for_each(|&c| f(c)),
            Node::Pow(a, b) => {
                f(*a);
                f(*b);
            }
            Node::Func(_, a) | Node::Table(_, a) => f(*a),
        }
    }
    /// The children of the node, in order (base before exponent).
    pub fn children(&self) -> Vec<ExprId> {
        let mut v = Vec::new();
        self.for_each_child(|c| v.push(c));
        v
    }
}

/// Errors of the symbolic engine: bad tables, expansions that do not exist.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SymError {
    /// A table was rejected when added to the arena.
    Table { name: String, reason: String },
    /// An expansion does not exist at the point (a pole or a logarithm of zero), or the order
    /// is not supported.
    Taylor { expr: String, reason: String },
}

impl fmt::Display for SymError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SymError::Table { name, reason } => write!(f, "table `{name}`: {reason}"),
            SymError::Taylor { expr, reason } => write!(f, "cannot expand `{expr}`: {reason}"),
        }
    }
}

impl std::error::Error for SymError {}

/// The arena of hash-consed expressions.
#[derive(Debug, Default, Clone)]
pub struct Arena {
    nodes: Vec<Node>,
    memo: HashMap<Node, ExprId>,
    var_names: Vec<String>,
    var_by_name: HashMap<String, VarId>,
    diff_memo: HashMap<(ExprId, VarId), ExprId>,
    tables: Vec<Table>,
    table_memo: HashMap<table::TableKey, TableId>,
    slope_memo: HashMap<TableId, TableId>,
}

impl Arena {
    pub fn new() -> Arena {
        Arena::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    pub fn node(&self, e: ExprId) -> &Node {
        &self.nodes[e.index()]
    }
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(node.clone());
        self.memo.insert(node, id);
        id
    }

    // ---- variables ----

    /// The variable named `name` (created on first use).
    pub fn var(&mut self, name: &str) -> ExprId {
        let v = self.var_id(name);
        self.intern(Node::Var(v))
    }
    /// The id of the variable named `name` (created on first use).
    pub fn var_id(&mut self, name: &str) -> VarId {
        if let Some(&v) = self.var_by_name.get(name) {
            return v;
        }
        let v = VarId(self.var_names.len() as u32);
        self.var_names.push(name.to_string());
        self.var_by_name.insert(name.to_string(), v);
        v
    }
    pub fn var_expr(&mut self, v: VarId) -> ExprId {
        self.intern(Node::Var(v))
    }
    pub fn var_name(&self, v: VarId) -> &str {
        &self.var_names[v.index()]
    }
    pub fn n_vars(&self) -> usize {
        self.var_names.len()
    }
    pub fn find_var(&self, name: &str) -> Option<VarId> {
        self.var_by_name.get(name).copied()
    }

    // ---- constants ----

    pub fn num(&mut self, v: f64) -> ExprId {
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Num(v.to_bits()))
    }
    pub fn zero(&mut self) -> ExprId {
        self.num(0.0)
    }
    pub fn one(&mut self) -> ExprId {
        self.num(1.0)
    }
    /// The value of `e` if it is a number.
    pub fn as_num(&self, e: ExprId) -> Option<f64> {
        match self.node(e) {
            Node::Num(bits) => Some(f64::from_bits(*bits)),
            _ => None,
        }
    }
    pub fn is_zero(&self, e: ExprId) -> bool {
        self.as_num(e) == Some(0.0)
    }

    // ---- sums ----

    /// Splits a term into (numeric coefficient, rest); rest is `None` for a pure number.
    fn split_coeff(&mut self, e: ExprId) -> (f64, Option<ExprId>) {
        match self.node(e).clone() {
            Node::Num(b) => (f64::from_bits(b), None),
            Node::Mul(fs) => match self.as_num(fs[0]) {
                Some(c) => {
                    let rest = if fs.len() == 2 { fs[1] } else { self.intern(Node::Mul(fs[1..].into())) };
                    (c, Some(rest))
                }
                None => (1.0, Some(e)),
            },
            _ => (1.0, Some(e)),
        }
    }

    /// The canonical sum of `terms`.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        let mut flat = Vec::with_capacity(terms.len());
        for &t in terms {
            match self.node(t) {
                Node::Add(ts) => flat.extend_from_slice(ts),
                _ => flat.push(t),
            }
        }
        // Combine like terms: coefficient per distinct rest, in first-seen order, then sort.
        let mut constant = 0.0;
        let mut coeffs: Vec<(ExprId, f64)> = Vec::new();
        let mut index: HashMap<ExprId, usize> = HashMap::new();
        for t in flat {
            match self.split_coeff(t) {
                (c, None) => constant += c,
                (c, Some(rest)) => match index.get(&rest) {
                    Some(&i) => coeffs[i].1 += c,
                    None => {
                        index.insert(rest, coeffs.len());
                        coeffs.push((rest, c));
                    }
                },
            }
        }
        if let Some(terms) = self.pythagoras(&coeffs, constant) {
            return self.add(&terms);
        }
        let mut out: Vec<ExprId> = Vec::with_capacity(coeffs.len() + 1);
        for (rest, c) in coeffs {
            if c != 0.0 {
                let c = self.num(c);
                out.push(self.mul(&[c, rest]));
            }
        }
        out.sort();
        if constant != 0.0 {
            out.insert(0, self.num(constant));
        }
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => self.intern(Node::Add(out.into())),
        }
    }
    /// `c R sin(u)^2 + c R cos(u)^2 -> c R`: finds one such pair among the combined terms
    /// `(rest, coefficient)` and returns the rewritten term list, or `None`. Every rewrite removes
    /// a `sin(u)^2` factor, so the caller's re-addition terminates. Only looks nodes up (never
    /// creates the partner), so sums without the pair cost a few hash look-ups.
    fn pythagoras(&mut self, coeffs: &[(ExprId, f64)], constant: f64) -> Option<Vec<ExprId>> {
        let two = *self.memo.get(&Node::Num(2.0f64.to_bits()))?;
        // Cheap pre-check (sums are built constantly): is there a sin(u)^2 factor at all?
        let is_sin2 = |f: ExprId| matches!(*self.node(f), Node::Pow(b, k) if k == two && matches!(self.node(b), Node::Func(Func::Sin, _)));
        let has_sin2 = coeffs.iter().any(|&(rest, _)| match self.node(rest) {
            Node::Mul(fs) => fs.iter().any(|&f| is_sin2(f)),
            _ => is_sin2(rest),
        });
        if !has_sin2 || coeffs.len() < 2 {
            return None;
        }
        let index: HashMap<ExprId, usize> = coeffs.iter().enumerate().map(|(i, &(r, _))| (r, i)).collect();
        for (i, &(rest, c)) in coeffs.iter().enumerate() {
            if c == 0.0 {
                continue;
            }
            let factors: Vec<ExprId> = match self.node(rest) {
                Node::Mul(fs) => fs.to_vec(),
                _ => vec![rest],
            };
            for (p, &f) in factors.iter().enumerate() {
                let Node::Pow(s, k) = *self.node(f) else { continue };
                let Node::Func(Func::Sin, u) = *self.node(s) else { continue };
                if k != two {
                    continue;
                }
                let Some(&cos_u) = self.memo.get(&Node::Func(Func::Cos, u)) else { continue };
                let Some(&cos2) = self.memo.get(&Node::Pow(cos_u, two)) else { continue };
                let mut partner_factors = factors.clone();
                partner_factors[p] = cos2;
                partner_factors.sort();
                let partner = if partner_factors.len() == 1 {
                    Some(cos2)
                } else {
                    self.memo.get(&Node::Mul(partner_factors.into())).copied()
                };
                let Some(j) = partner.and_then(|q| index.get(&q).copied()) else { continue };
                if coeffs[j].1 != c {
                    continue;
                }
                let others: Vec<ExprId> =
                    factors.iter().enumerate().filter(|&(q, _)| q != p).map(|(_, &g)| g).collect();
                let r = self.mul(&others);
                let mut terms = Vec::with_capacity(coeffs.len());
                terms.push(self.scale(c, r));
                for (q, &(rest_q, c_q)) in coeffs.iter().enumerate() {
                    if q != i && q != j && c_q != 0.0 {
                        terms.push(self.scale(c_q, rest_q));
                    }
                }
                terms.push(self.num(constant));
                return Some(terms);
            }
        }
        None
    }

    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m1 = self.num(-1.0);
        self.mul(&[m1, a])
    }

    // ---- products ----

    /// Splits a factor into (base, numeric exponent) when its exponent is a number.
    fn split_power(&self, e: ExprId) -> (ExprId, Option<f64>) {
        match self.node(e) {
            Node::Pow(b, x) => match self.as_num(*x) {
                Some(k) => (*b, Some(k)),
                // x^y is its own base: x^y * x^y -> (x^y)^2.
                None => (e, Some(1.0)),
            },
            _ => (e, Some(1.0)),
        }
    }

    /// The canonical product of `factors`.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        let mut flat = Vec::with_capacity(factors.len());
        for &f in factors {
            match self.node(f) {
                Node::Mul(fs) => flat.extend_from_slice(fs),
                _ => flat.push(f),
            }
        }
        let mut coeff = 1.0;
        let mut powers: Vec<(ExprId, f64)> = Vec::new();
        let mut symbolic: Vec<ExprId> = Vec::new();
        let mut index: HashMap<ExprId, usize> = HashMap::new();
        for f in flat {
            if let Some(c) = self.as_num(f) {
                coeff *= c;
                continue;
            }
            match self.split_power(f) {
                (base, Some(k)) => match index.get(&base) {
                    Some(&i) => powers[i].1 += k,
                    None => {
                        index.insert(base, powers.len());
                        powers.push((base, k));
                    }
                },
                (_, None) => symbolic.push(f),
            }
        }
        if coeff == 0.0 {
            return self.zero();
        }
        let mut out = symbolic;
        let mut reflatten = false;
        for (base, k) in powers {
            if k != 0.0 {
                let k = self.num(k);
                let p = self.pow(base, k);
                match self.node(p) {
                    // x^k folded to a number: fold it in.
                    Node::Num(b) => coeff *= f64::from_bits(*b),
                    // Re-expanded into a product (sqrt(x y)^2 -> x y): flatten it again.
                    Node::Mul(_) => {
                        reflatten = true;
                        out.push(p)
                    }
                    _ => out.push(p),
                }
            }
        }
        if reflatten {
            out.push(self.num(coeff));
            return self.mul(&out);
        }
        out.sort();
        // A number times a single sum is distributed, as in SymPy: 2(x + y) -> 2x + 2y, so
        // that negation and subtraction of sums cancel term by term.
        if coeff != 1.0
            && out.len() == 1
            && let Node::Add(ts) = self.node(out[0]).clone()
        {
            let scaled: Vec<ExprId> = ts.iter().map(|&t| self.scale(coeff, t)).collect();
            return self.add(&scaled);
        }
        if coeff != 1.0 {
            out.insert(0, self.num(coeff));
        }
        match out.len() {
            0 => self.one(),
            1 => out[0],
            _ => self.intern(Node::Mul(out.into())),
        }
    }
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let m1 = self.num(-1.0);
        let inv = self.pow(b, m1);
        self.mul(&[a, inv])
    }
    pub fn scale(&mut self, c: f64, a: ExprId) -> ExprId {
        let c = self.num(c);
        self.mul(&[c, a])
    }

    // ---- powers and functions ----

    pub fn pow(&mut self, base: ExprId, exp: ExprId) -> ExprId {
        let (b, k) = (self.as_num(base), self.as_num(exp));
        match (b, k) {
            (Some(b), Some(k)) if pow_f64(b, k).is_finite() => return self.num(pow_f64(b, k)),
            (_, Some(0.0)) => return self.one(),
            (_, Some(1.0)) => return base,
            (Some(1.0), _) => return self.one(),
            _ => {}
        }
        if let Some(k) = k {
            match self.node(base).clone() {
                // (x^a)^k = x^(a k) holds for integer k.
                Node::Pow(inner, a) if k.fract() == 0.0 => {
                    if let Some(a) = self.as_num(a) {
                        let e = self.num(a * k);
                        return self.pow(inner, e);
                    }
                }
                // (c x y)^k = c^k x^k y^k for integer k keeps products canonical.
                Node::Mul(fs) if k.fract() == 0.0 => {
                    let parts: Vec<ExprId> = fs.iter().map(|&f| self.pow(f, exp)).collect();
                    return self.mul(&parts);
                }
                _ => {}
            }
        }
        self.intern(Node::Pow(base, exp))
    }
    pub fn powi(&mut self, base: ExprId, k: i32) -> ExprId {
        let k = self.num(k as f64);
        self.pow(base, k)
    }
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        let h = self.num(0.5);
        self.pow(a, h)
    }
    pub fn func(&mut self, f: Func, a: ExprId) -> ExprId {
        if let Some(x) = self.as_num(a) {
            let y = f.apply(x);
            if y.is_finite() {
                return self.num(y);
            }
            return self.intern(Node::Func(f, a));
        }
        if (f.is_odd() || f.is_even()) && self.is_negative_form(a) {
            let minus_a = self.neg(a);
            let fa = self.func(f, minus_a);
            return if f.is_odd() { self.neg(fa) } else { fa };
        }
        match (f, self.node(a).clone()) {
            (Func::Ln, Node::Func(Func::Exp, x)) => return x,
            (Func::Abs | Func::Relu, Node::Func(Func::Abs | Func::Relu, _)) => return a,
            (Func::Sign | Func::Heaviside, Node::Func(Func::Heaviside, _)) => return a,
            _ => {}
        }
        self.intern(Node::Func(f, a))
    }

    /// Whether `a` counts as negative for the sign rules of odd and even functions: a negative
    /// number, a product with a negative coefficient, or a sum whose term with the
    /// smallest-id coefficient-free part has a negative coefficient. For every non-zero `a`
    /// exactly one of `a` and `-a` is negative in this sense (negation keeps the
    /// coefficient-free parts and flips every coefficient).
    pub fn is_negative_form(&mut self, a: ExprId) -> bool {
        match self.node(a).clone() {
            Node::Num(b) => f64::from_bits(b) < 0.0,
            Node::Mul(fs) => self.as_num(fs[0]).is_some_and(|c| c < 0.0),
            Node::Add(ts) => {
                let mut lead: Option<(ExprId, f64)> = None;
                for &t in ts.iter() {
                    if let (c, Some(rest)) = self.split_coeff(t)
                        && lead.is_none_or(|(r, _)| rest < r)
                    {
                        lead = Some((rest, c));
                    }
                }
                lead.is_some_and(|(_, c)| c < 0.0)
            }
            _ => false,
        }
    }
    pub fn tan(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Tan, a)
    }
    pub fn exp(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Exp, a)
    }
    pub fn ln(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Ln, a)
    }
    pub fn abs(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Abs, a)
    }
    pub fn tanh(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Tanh, a)
    }
    pub fn atan(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Atan, a)
    }
    pub fn relu(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Relu, a)
    }
    pub fn heaviside(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Heaviside, a)
    }
    /// max(a, b) = a + relu(b − a) (exact in real arithmetic; no extra node kind, so every
    /// backend that evaluates `relu` evaluates `max`).
    pub fn max(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let d = self.sub(b, a);
        let r = self.relu(d);
        self.add(&[a, r])
    }
    /// min(a, b) = a − relu(a − b).
    pub fn min(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let d = self.sub(a, b);
        let r = self.relu(d);
        self.sub(a, r)
    }
    pub fn sin(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Sin, a)
    }
    pub fn cos(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Cos, a)
    }

    // ---- analysis ----

    /// ∂e/∂v, memoised.
    pub fn diff(&mut self, e: ExprId, v: VarId) -> ExprId {
        if let Some(&d) = self.diff_memo.get(&(e, v)) {
            return d;
        }
        let d = match self.node(e).clone() {
            Node::Num(_) => self.zero(),
            Node::Var(w) => self.num(if w == v { 1.0 } else { 0.0 }),
            Node::Add(ts) => {
                let ds: Vec<ExprId> = ts.iter().map(|&t| self.diff(t, v)).collect();
                self.add(&ds)
            }
            Node::Mul(fs) => {
                let mut terms = Vec::new();
                for i in 0..fs.len() {
                    let di = self.diff(fs[i], v);
                    if self.is_zero(di) {
                        continue;
                    }
                    let mut parts: Vec<ExprId> =
                        fs.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &f)| f).collect();
                    parts.push(di);
                    terms.push(self.mul(&parts));
                }
                self.add(&terms)
            }
            Node::Pow(b, x) => {
                let db = self.diff(b, v);
                match self.as_num(x) {
                    Some(k) => {
                        // d(b^k) = k b^(k-1) db
                        let km1 = self.num(k - 1.0);
                        let p = self.pow(b, km1);
                        let kk = self.num(k);
                        self.mul(&[kk, p, db])
                    }
                    None => {
                        // d(b^x) = b^x (dx ln b + x db / b)
                        let dx = self.diff(x, v);
                        let lnb = self.func(Func::Ln, b);
                        let t1 = self.mul(&[dx, lnb]);
                        let t2 = {
                            let q = self.div(db, b);
                            self.mul(&[x, q])
                        };
                        let s = self.add(&[t1, t2]);
                        self.mul(&[e, s])
                    }
                }
            }
            Node::Func(f, a) => {
                let da = self.diff(a, v);
                if self.is_zero(da) {
                    self.zero()
                } else {
                    let outer = match f {
                        Func::Sin => self.cos(a),
                        Func::Cos => {
                            let s = self.sin(a);
                            self.neg(s)
                        }
                        Func::Tan => {
                            let t2 = self.powi(e, 2);
                            let one = self.one();
                            self.add(&[one, t2])
                        }
                        Func::Exp => e,
                        Func::Ln => self.powi(a, -1),
                        Func::Abs => self.func(Func::Sign, a),
                        Func::Sign | Func::Heaviside => self.zero(),
                        Func::Tanh => {
                            // tanh' = 1 − tanh²
                            let t2 = self.powi(e, 2);
                            let one = self.one();
                            self.sub(one, t2)
                        }
                        Func::Atan => {
                            // atan' = 1 / (1 + a²)
                            let a2 = self.powi(a, 2);
                            let one = self.one();
                            let s = self.add(&[one, a2]);
                            self.powi(s, -1)
                        }
                        Func::Relu => self.heaviside(a),
                    };
                    self.mul(&[outer, da])
                }
            }
            Node::Table(t, a) => {
                let da = self.diff(a, v);
                match self.slope_table(t) {
                    Some(s) if !self.is_zero(da) => {
                        let outer = self.apply_table(s, a);
                        self.mul(&[outer, da])
                    }
                    // A step table is piecewise constant: derivative 0 almost everywhere.
                    _ => self.zero(),
                }
            }
        };
        self.diff_memo.insert((e, v), d);
        d
    }

    /// Substitutes variables: every `Var(v)` with `map[v]`, rebuilding through the canonical
    /// constructors.
    pub fn subs(&mut self, e: ExprId, map: &HashMap<VarId, ExprId>) -> ExprId {
        let mut memo = HashMap::new();
        self.subs_memo(e, map, &mut memo)
    }

    /// [`Arena::subs`] over many expressions sharing one memo.
    pub fn subs_all(&mut self, es: &[ExprId], map: &HashMap<VarId, ExprId>) -> Vec<ExprId> {
        let mut memo = HashMap::new();
        es.iter().map(|&e| self.subs_memo(e, map, &mut memo)).collect()
    }

    fn subs_memo(&mut self, e: ExprId, map: &HashMap<VarId, ExprId>, memo: &mut HashMap<ExprId, ExprId>) -> ExprId {
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let r = match self.node(e).clone() {
            Node::Num(_) => e,
            Node::Var(v) => map.get(&v).copied().unwrap_or(e),
            Node::Add(ts) => {
                let ts: Vec<ExprId> = ts.iter().map(|&t| self.subs_memo(t, map, memo)).collect();
                self.add(&ts)
            }
            Node::Mul(fs) => {
                let fs: Vec<ExprId> = fs.iter().map(|&f| self.subs_memo(f, map, memo)).collect();
                self.mul(&fs)
            }
            Node::Pow(b, x) => {
                let b = self.subs_memo(b, map, memo);
                let x = self.subs_memo(x, map, memo);
                self.pow(b, x)
            }
            Node::Func(f, a) => {
                let a = self.subs_memo(a, map, memo);
                self.func(f, a)
            }
            Node::Table(t, a) => {
                let a = self.subs_memo(a, map, memo);
                self.apply_table(t, a)
            }
        };
        memo.insert(e, r);
        r
    }

    /// Whether `e` depends on variable `v`.
    pub fn depends_on(&self, e: ExprId, v: VarId) -> bool {
        let mut seen = vec![false; e.index() + 1];
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut seen[x.index()], true) {
                continue;
            }
            match self.node(x) {
                Node::Num(_) => {}
                Node::Var(w) => {
                    if *w == v {
                        return true;
                    }
                }
                Node::Add(cs) | Node::Mul(cs) => stack.extend_from_slice(cs),
                Node::Pow(a, b) => stack.extend([*a, *b]),
                Node::Func(_, a) | Node::Table(_, a) => stack.push(*a),
            }
        }
        false
    }

    /// Evaluates `e` with variable values `vars` (indexed by [`VarId`]).
    pub fn eval(&self, e: ExprId, vars: &[f64]) -> f64 {
        self.eval_many(&[e], vars)[0]
    }

    /// Evaluates several expressions, sharing the evaluation of common nodes.
    pub fn eval_many(&self, es: &[ExprId], vars: &[f64]) -> Vec<f64> {
        let top = es.iter().map(|e| e.index()).max().map_or(0, |m| m + 1);
        let mut needed = vec![false; top];
        let mut stack: Vec<ExprId> = es.to_vec();
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut needed[x.index()], true) {
                continue;
            }
            match self.node(x) {
                Node::Add(cs) | Node::Mul(cs) => stack.extend_from_slice(cs),
                Node::Pow(a, b) => stack.extend([*a, *b]),
                Node::Func(_, a) | Node::Table(_, a) => stack.push(*a),
                _ => {}
            }
        }
        let mut val = vec![0.0; top];
        for i in 0..top {
            if !needed[i] {
                continue;
            }
            val[i] = match &self.nodes[i] {
                Node::Num(b) => f64::from_bits(*b),
                Node::Var(v) => vars[v.index()],
                Node::Add(ts) => ts.iter().map(|t| val[t.index()]).sum(),
                Node::Mul(fs) => fs.iter().map(|f| val[f.index()]).product(),
                Node::Pow(b, x) => pow_f64(val[b.index()], val[x.index()]),
                Node::Func(f, a) => f.apply(val[a.index()]),
                Node::Table(t, a) => self.tables[t.index()].eval(val[a.index()]),
            };
        }
        es.iter().map(|e| val[e.index()]).collect()
    }
}

/// `b^x` with integer exponents computed by `powi` (exact for small integers, and defined for
/// negative bases), others by `powf`.
pub fn pow_f64(b: f64, x: f64) -> f64 {
    if x.fract() == 0.0 && x.abs() <= 64.0 {
        b.powi(x as i32)
    } else if x == 0.5 {
        b.sqrt()
    } else {
        b.powf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn like_terms_and_powers_combine() {
        let mut a = Arena::new();
        let x = a.var("x");
        let y = a.var("y");
        let two_x = a.scale(2.0, x);
        let three_x = a.scale(3.0, x);
        let s = a.add(&[two_x, y, three_x]);
        let five_x = a.scale(5.0, x);
        assert_eq!(s, a.add(&[y, five_x]));
        let x2 = a.powi(x, 2);
        let p = a.mul(&[x2, x]);
        assert_eq!(p, a.powi(x, 3));
        let inv = a.powi(x, -1);
        assert_eq!(a.mul(&[x, inv]), a.one());
        let d = a.sub(s, s);
        assert!(a.is_zero(d));
    }

    #[test]
    fn derivative_of_product_with_chain_rule() {
        let mut a = Arena::new();
        let x = a.var("x");
        let xv = a.find_var("x").unwrap();
        let s = a.sin(x);
        let x2 = a.powi(x, 2);
        let e = a.mul(&[x2, s]); // x² sin x
        let d = a.diff(e, xv); // 2x sin x + x² cos x
        let at = 0.7_f64;
        let exact = 2.0 * at * at.sin() + at * at * at.cos();
        // One rounding per operation on values of order 1: 1e-14 is ample.
        assert!((a.eval(d, &[at]) - exact).abs() < 1e-14);
    }
}
