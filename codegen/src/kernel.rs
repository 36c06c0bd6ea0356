//! Kernels: the derived equations cut into the functions a backend evaluates, each lowered to
//! straight-line arithmetic that the Rust emitter ([`crate::emit`]) prints and the tape
//! compiler ([`crate::tape_compile`]) flattens into instructions — the same operations in the
//! same order, so the two backends agree to the last bit but for library functions.
//!
//! After [`KernelSet::new`] holds:
//! - there are kernels `mass` (M(q, t), n × n), `forcing` (h(q, q̇, t), n), `linear`
//!   (M, B, C: three n × n buffers) and one `dparam` kernel per parameter (∂M/∂p, ∂B/∂p, ∂C/∂p);
//! - each kernel lists only its nonzero outputs (a backend zeroes its buffers first), and reads
//!   only the input slots its outputs depend on ([`Kernel::reads`]);
//! - each kernel's [`Lowered`] form comes from the kernel's [`Schedule`]: the schedule's shared
//!   nodes are the temporaries, in schedule order, every other interior node is inlined into its
//!   single user; sums are left folds in the schedule's term order (`a + (−c)·x` written
//!   `a − c·x`, which is the same in floating point), products are left folds of their factors
//!   with the factors of negative numeric exponent gathered into one divisor;
//! - the per-call kernels `mass` and `forcing` read no parameter-only work: every maximal
//!   parameter-only subexpression that is not a bare parameter or number is a
//!   [`LExpr::Cached`] value of [`KernelSet::prologue`], computed once per parameter change
//!   (deduplicated over both kernels, in order of first use; a prologue entry may use earlier
//!   ones). The linear kernels depend on the parameters only and are left whole.

use std::collections::HashMap;

use rail_dsl::diag::Diagnostic;

use crate::eom::Eom;
use crate::sym::{Arena, ExprId, Func, Node, Schedule, TableId, VarId, schedule};

/// An input of a kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Slot {
    /// Parameter i (declaration order).
    Param(usize),
    /// Position coordinate q_i.
    Q(usize),
    /// Velocity q̇_i.
    Qd(usize),
    /// Time t.
    Time,
}

/// A lowered expression: binary arithmetic over inputs, numbers and temporaries.
#[derive(Clone, Debug, PartialEq)]
pub enum LExpr {
    Input(Slot),
    /// A finite number (never negative: signs are [`LExpr::Neg`]).
    Num(f64),
    /// Temporary k of the kernel ([`Lowered::temps`]).
    Temp(usize),
    /// Prologue value k ([`KernelSet::prologue`]), a function of the parameters only.
    Cached(usize),
    Add(Box<LExpr>, Box<LExpr>),
    Sub(Box<LExpr>, Box<LExpr>),
    Mul(Box<LExpr>, Box<LExpr>),
    Div(Box<LExpr>, Box<LExpr>),
    Neg(Box<LExpr>),
    Powi(Box<LExpr>, i32),
    Powf(Box<LExpr>, Box<LExpr>),
    Sqrt(Box<LExpr>),
    Call(Func, Box<LExpr>),
    Table(TableId, Box<LExpr>),
}

impl LExpr {
    /// Calls `f` on every leaf of `self` (input, number, temporary, prologue value), left to
    /// right.
    pub fn for_each_leaf(&self, f: &mut impl FnMut(&LExpr)) {
        match self {
            LExpr::Input(_) | LExpr::Num(_) | LExpr::Temp(_) | LExpr::Cached(_) => f(self),
            LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
                a.for_each_leaf(f);
                b.for_each_leaf(f);
            }
            LExpr::Neg(a) | LExpr::Powi(a, _) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => {
                a.for_each_leaf(f)
            }
        }
    }
}

/// One output entry: `buffers[buf][idx] = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub buf: u8,
    pub idx: u32,
    pub expr: ExprId,
    pub value: LExpr,
}

/// A kernel after lowering: temporaries in evaluation order, then the output stores. No
/// temporary is a bare input, number, prologue value or temporary ([`fold_negations`] inlines
/// them; the tape compiler relies on it).
#[derive(Clone, Debug, PartialEq)]
pub struct Lowered {
    pub temps: Vec<LExpr>,
    pub outputs: Vec<Output>,
}

/// One function of the model.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// `mass`, `forcing`, `linear` or `dparam` (the parameter is [`KernelSet::dparam`]'s index).
    pub name: &'static str,
    /// Number of output buffers and the length of each.
    pub n_bufs: usize,
    pub buf_len: usize,
    pub schedule: Schedule,
    pub lowered: Lowered,
    /// The input slots read, ascending.
    pub reads: Vec<Slot>,
    /// Tables used, ascending.
    pub tables: Vec<TableId>,
}

impl Kernel {
    pub fn reads_any(&self, f: impl Fn(Slot) -> bool) -> bool {
        self.reads.iter().any(|&s| f(s))
    }
}

/// The kernels of one model.
#[derive(Clone, Debug)]
pub struct KernelSet {
    /// Number of position coordinates.
    pub n: usize,
    pub n_params: usize,
    pub mass: Kernel,
    pub forcing: Kernel,
    pub linear: Kernel,
    /// One per parameter, declaration order.
    pub dparam: Vec<Kernel>,
    /// The parameter-only values the mass and forcing kernels read as [`LExpr::Cached`];
    /// entry k may read `Cached(j)` for j < k only.
    pub prologue: Vec<LExpr>,
}

impl KernelSet {
    /// Cuts `eom` into kernels and lowers each. Fails (pointing at the model) if an output
    /// depends on a variable that is not a parameter, coordinate, velocity or time — a
    /// derivation bug, reported rather than emitted.
    pub fn new(eom: &Eom) -> Result<KernelSet, Vec<Diagnostic>> {
        KernelSet::build(eom, true)
    }

    /// [`KernelSet::new`], with the repeated subtrees shared ([`share_repeated`]) or not.
    fn build(eom: &Eom, share: bool) -> Result<KernelSet, Vec<Diagnostic>> {
        let share_repeated = |low: &mut Lowered| {
            if share {
                share_repeated(low)
            }
        };
        let n = eom.n();
        let np = eom.symbols.params.len();
        let mut slots: HashMap<VarId, Slot> = HashMap::new();
        for (i, &v) in eom.symbols.params.iter().enumerate() {
            slots.insert(v, Slot::Param(i));
        }
        for (i, &v) in eom.symbols.q.iter().enumerate() {
            slots.insert(v, Slot::Q(i));
        }
        for (i, &v) in eom.symbols.qd.iter().enumerate() {
            slots.insert(v, Slot::Qd(i));
        }
        slots.insert(eom.symbols.time, Slot::Time);

        let check_len = |what: &str, got: usize, want: usize| {
            if got == want {
                Ok(())
            } else {
                Err(vec![Diagnostic::error(
                    eom.model.spans.model,
                    format!("internal error: the derived {what} has {got} entries, expected {want}"),
                )])
            }
        };
        check_len("mass matrix", eom.mass.len(), n * n)?;
        check_len("forcing", eom.forcing.len(), n)?;
        for (what, v) in [("linear M", &eom.linear.m), ("linear B", &eom.linear.b), ("linear C", &eom.linear.c)] {
            check_len(what, v.len(), n * n)?;
        }
        check_len("list of parameter derivatives", eom.linear.dparam.len(), np)?;

        let build = |name: &'static str, bufs: &[&[ExprId]], allowed: &dyn Fn(Slot) -> bool| {
            Kernel::build(&eom.arena, &slots, name, bufs, allowed).map_err(|var| {
                vec![Diagnostic::error(
                    eom.model.spans.model,
                    format!(
                        "internal error: the derived {name} kernel depends on `{var}`, which is not one of its inputs"
                    ),
                )
                .with_help("this is a bug of the derivation; please report it with the model file")]
            })
        };
        let no_velocity = |s: Slot| !matches!(s, Slot::Qd(_));
        let any = |_: Slot| true;
        let params_only = |s: Slot| matches!(s, Slot::Param(_));
        let mut mass = build("mass", &[&eom.mass], &no_velocity)?;
        let mut forcing = build("forcing", &[&eom.forcing], &any)?;
        let mut hoister = Hoister::default();
        hoister.hoist(&mut mass);
        hoister.hoist(&mut forcing);
        share_repeated(&mut mass.lowered);
        share_repeated(&mut forcing.lowered);
        fold_negations(&mut mass.lowered);
        fold_negations(&mut forcing.lowered);
        let lin = &eom.linear;
        let mut linear = build("linear", &[&lin.m, &lin.b, &lin.c], &params_only)?;
        share_repeated(&mut linear.lowered);
        fold_negations(&mut linear.lowered);
        let mut dparam = Vec::with_capacity(np);
        for (p, [dm, db, dc]) in lin.dparam.iter().enumerate() {
            check_len(&format!("∂M/∂p{p}"), dm.len(), n * n)?;
            check_len(&format!("∂B/∂p{p}"), db.len(), n * n)?;
            check_len(&format!("∂C/∂p{p}"), dc.len(), n * n)?;
            let mut k = build("dparam", &[dm, db, dc], &params_only)?;
            share_repeated(&mut k.lowered);
            fold_negations(&mut k.lowered);
            dparam.push(k);
        }
        Ok(KernelSet { n, n_params: np, mass, forcing, linear, dparam, prologue: hoister.prologue })
    }

    /// What the mass kernel guarantees about M: (constant: it reads no coordinate and not the
    /// time, only parameters and prologue values; diagonal: it stores only entries (i, i)).
    pub fn mass_structure(&self) -> (bool, bool) {
        let constant = !self.mass.reads_any(|s| matches!(s, Slot::Q(_) | Slot::Qd(_) | Slot::Time));
        let n1 = self.n as u32 + 1;
        let diagonal = self.mass.lowered.outputs.iter().all(|o| o.idx % n1 == 0);
        (constant, diagonal)
    }

    /// All kernels: mass, forcing, linear, then the parameter derivatives.
    pub fn all(&self) -> impl Iterator<Item = &Kernel> {
        [&self.mass, &self.forcing, &self.linear].into_iter().chain(&self.dparam)
    }

    /// Tables used by any kernel, ascending.
    pub fn tables(&self) -> Vec<TableId> {
        let mut t: Vec<TableId> = self.all().flat_map(|k| k.tables.iter().copied()).collect();
        t.sort();
        t.dedup();
        t
    }
}

impl Kernel {
    /// `Err(name)` names a variable outside the allowed slots.
    fn build(
        arena: &Arena,
        slots: &HashMap<VarId, Slot>,
        name: &'static str,
        bufs: &[&[ExprId]],
        allowed: &dyn Fn(Slot) -> bool,
    ) -> Result<Kernel, String> {
        let mut outs: Vec<(u8, u32, ExprId)> = Vec::new();
        for (b, buf) in bufs.iter().enumerate() {
            for (i, &e) in buf.iter().enumerate() {
                if !arena.is_zero(e) {
                    outs.push((b as u8, i as u32, e));
                }
            }
        }
        let exprs: Vec<ExprId> = outs.iter().map(|o| o.2).collect();
        let sched = schedule(arena, &exprs);
        let mut reads = Vec::new();
        for &e in &sched.nodes {
            if let Node::Var(v) = arena.node(e) {
                match slots.get(v) {
                    Some(&s) if allowed(s) => reads.push(s),
                    _ => return Err(arena.var_name(*v).to_string()),
                }
            }
        }
        reads.sort();
        let mut lower = Lowerer { arena, slots, temp_of: HashMap::new() };
        let mut temps = Vec::new();
        for &e in sched.temporaries().collect::<Vec<_>>().iter() {
            let def = lower.define(e);
            lower.temp_of.insert(e, temps.len());
            temps.push(def);
        }
        let outputs = outs.iter().map(|&(buf, idx, e)| Output { buf, idx, expr: e, value: lower.lower(e) }).collect();
        let tables = sched.tables.clone();
        Ok(Kernel {
            name,
            n_bufs: bufs.len(),
            buf_len: bufs.first().map_or(0, |b| b.len()),
            lowered: Lowered { temps, outputs },
            schedule: sched,
            reads,
            tables,
        })
    }
}

struct Lowerer<'a> {
    arena: &'a Arena,
    slots: &'a HashMap<VarId, Slot>,
    temp_of: HashMap<ExprId, usize>,
}

fn bx(e: LExpr) -> Box<LExpr> {
    Box::new(e)
}

/// `k` as the exponent of `powi` if `b^k` is evaluated by `powi` (the rule of `sym::pow_f64`).
fn as_powi(k: f64) -> Option<i32> {
    (k.fract() == 0.0 && k.abs() <= 64.0).then_some(k as i32)
}

impl Lowerer<'_> {
    /// The value of `e` where it is used: a temporary if shared, else its definition inline.
    fn lower(&self, e: ExprId) -> LExpr {
        match self.temp_of.get(&e) {
            Some(&k) => LExpr::Temp(k),
            None => self.define(e),
        }
    }

    fn num(&self, e: ExprId) -> Option<f64> {
        self.arena.as_num(e)
    }

    /// An inlined (single-use) term `c·rest` with `c < 0`: `Some(|c|·rest)` lowered, to be
    /// subtracted or negated.
    fn negated_term(&self, e: ExprId) -> Option<LExpr> {
        if self.temp_of.contains_key(&e) {
            return None;
        }
        match self.arena.node(e) {
            Node::Num(b) if f64::from_bits(*b) < 0.0 => Some(LExpr::Num(-f64::from_bits(*b))),
            Node::Mul(fs) => match self.num(fs[0]) {
                Some(c) if c < 0.0 => Some(self.product(-c, &fs[1..])),
                _ => None,
            },
            _ => None,
        }
    }

    /// The definition of node `e` from its children.
    fn define(&self, e: ExprId) -> LExpr {
        match self.arena.node(e) {
            Node::Num(b) => {
                let v = f64::from_bits(*b);
                if v < 0.0 { LExpr::Neg(bx(LExpr::Num(-v))) } else { LExpr::Num(v) }
            }
            Node::Var(v) => LExpr::Input(self.slots[v]),
            Node::Add(ts) => {
                let mut acc = match self.negated_term(ts[0]) {
                    Some(pos) => LExpr::Neg(bx(pos)),
                    None => self.lower(ts[0]),
                };
                for &t in &ts[1..] {
                    acc = match self.negated_term(t) {
                        Some(pos) => LExpr::Sub(bx(acc), bx(pos)),
                        None => LExpr::Add(bx(acc), bx(self.lower(t))),
                    };
                }
                acc
            }
            Node::Mul(fs) => match self.num(fs[0]) {
                Some(c) if c < 0.0 => LExpr::Neg(bx(self.product(-c, &fs[1..]))),
                Some(c) => self.product(c, &fs[1..]),
                None => self.product(1.0, fs),
            },
            Node::Pow(b, x) => match self.num(*x) {
                Some(k) => self.power(*b, k),
                None => LExpr::Powf(bx(self.lower(*b)), bx(self.lower(*x))),
            },
            Node::Func(f, a) => LExpr::Call(*f, bx(self.lower(*a))),
            Node::Table(t, a) => LExpr::Table(*t, bx(self.lower(*a))),
        }
    }

    /// `b^k` by the rule of `sym::pow_f64`.
    fn power(&self, b: ExprId, k: f64) -> LExpr {
        let base = self.lower(b);
        if let Some(k) = as_powi(k) {
            LExpr::Powi(bx(base), k)
        } else if k == 0.5 {
            LExpr::Sqrt(bx(base))
        } else {
            LExpr::Powf(bx(base), bx(self.define_num(k)))
        }
    }

    fn define_num(&self, v: f64) -> LExpr {
        if v < 0.0 { LExpr::Neg(bx(LExpr::Num(-v))) } else { LExpr::Num(v) }
    }

    /// `c · f1 · f2 ⋯` (c > 0), factors `b^−k` that are inlined moving to one divisor.
    ///
    /// The factors keep their schedule order (which is also the order of direct evaluation,
    /// `Arena::eval`). Moving the parameter-only factors to the front would let more of each
    /// product go to the prologue, but it changes the rounding of every product, and in sums
    /// that cancel (the bogie's creep forces) the change reached 1.2e-11 relative, above the
    /// 1e-12 the backends must agree to.
    fn product(&self, c: f64, factors: &[ExprId]) -> LExpr {
        let mut num: Option<LExpr> = (c != 1.0).then_some(LExpr::Num(c));
        let mut den: Option<LExpr> = None;
        let fold = |acc: Option<LExpr>, x: LExpr| match acc {
            None => Some(x),
            Some(a) => Some(LExpr::Mul(bx(a), bx(x))),
        };
        for &f in factors {
            let divisor = match self.arena.node(f) {
                Node::Pow(b, x) if !self.temp_of.contains_key(&f) => match self.num(*x) {
                    Some(k) if k < 0.0 && (as_powi(k).is_some() || k == -0.5) => {
                        Some(if k == -1.0 { self.lower(*b) } else { self.power(*b, -k) })
                    }
                    _ => None,
                },
                _ => None,
            };
            match divisor {
                Some(d) => den = fold(den, d),
                None => num = fold(num, self.lower(f)),
            }
        }
        match (num, den) {
            (Some(n), Some(d)) => LExpr::Div(bx(n), bx(d)),
            (None, Some(d)) => LExpr::Div(bx(LExpr::Num(1.0)), bx(d)),
            (Some(n), None) => n,
            (None, None) => LExpr::Num(1.0),
        }
    }
}

/// Moves the parameter-only work of the per-call kernels into the prologue.
#[derive(Default)]
struct Hoister {
    prologue: Vec<LExpr>,
    /// Structural key (`Debug` text, which prints every number in round-trip form) → index.
    index: HashMap<String, usize>,
}

/// A value that costs nothing to read: a parameter, a number or a prologue value.
fn is_leaf(e: &LExpr) -> bool {
    matches!(e, LExpr::Input(Slot::Param(_)) | LExpr::Num(_) | LExpr::Cached(_))
}

impl Hoister {
    fn intern(&mut self, e: LExpr) -> LExpr {
        if is_leaf(&e) {
            return e;
        }
        let key = format!("{e:?}");
        if let Some(&k) = self.index.get(&key) {
            return LExpr::Cached(k);
        }
        self.prologue.push(e);
        self.index.insert(key, self.prologue.len() - 1);
        LExpr::Cached(self.prologue.len() - 1)
    }

    /// Rewrites `k`: parameter-only temporaries become prologue values (or leaves), the others
    /// are renumbered; maximal parameter-only subexpressions become prologue values; `reads`
    /// is recomputed.
    fn hoist(&mut self, k: &mut Kernel) {
        let mut temp_map: Vec<LExpr> = Vec::with_capacity(k.lowered.temps.len());
        let mut temps = Vec::new();
        for def in std::mem::take(&mut k.lowered.temps) {
            let (e, fixed) = self.rewrite(&def, &temp_map);
            if fixed {
                let v = self.intern(e);
                temp_map.push(v);
            } else {
                temp_map.push(LExpr::Temp(temps.len()));
                temps.push(e);
            }
        }
        k.lowered.temps = temps;
        for o in &mut k.lowered.outputs {
            let (e, fixed) = self.rewrite(&o.value, &temp_map);
            o.value = if fixed { self.intern(e) } else { e };
        }
        let mut reads = Vec::new();
        for e in k.lowered.temps.iter().chain(k.lowered.outputs.iter().map(|o| &o.value)) {
            collect_inputs(e, &mut reads);
        }
        reads.sort();
        reads.dedup();
        k.reads = reads;
    }

    /// `e` with temporaries mapped, and whether it is parameter-only (then not yet interned:
    /// the caller interns the maximal one).
    fn rewrite(&mut self, e: &LExpr, temp_map: &[LExpr]) -> (LExpr, bool) {
        let child = |this: &mut Hoister, a: &LExpr| this.rewrite(a, temp_map);
        // A mixed node interns its parameter-only children.
        let settle = |this: &mut Hoister, (e, fixed): (LExpr, bool), all: bool| {
            if fixed && !all { this.intern(e) } else { e }
        };
        match e {
            LExpr::Input(s) => (e.clone(), matches!(s, Slot::Param(_))),
            LExpr::Num(_) | LExpr::Cached(_) => (e.clone(), true),
            LExpr::Temp(k) => {
                let v = temp_map[*k].clone();
                let fixed = !matches!(v, LExpr::Temp(_));
                (v, fixed)
            }
            LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
                let (ra, rb) = (child(self, a), child(self, b));
                let all = ra.1 && rb.1;
                let (a2, b2) = (bx(settle(self, ra, all)), bx(settle(self, rb, all)));
                let node = match e {
                    LExpr::Add(..) => LExpr::Add(a2, b2),
                    LExpr::Sub(..) => LExpr::Sub(a2, b2),
                    LExpr::Mul(..) => LExpr::Mul(a2, b2),
                    LExpr::Div(..) => LExpr::Div(a2, b2),
                    _ => LExpr::Powf(a2, b2),
                };
                (node, all)
            }
            LExpr::Neg(a) | LExpr::Powi(a, _) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => {
                let ra = child(self, a);
                let all = ra.1;
                let a2 = bx(settle(self, ra, all));
                let node = match e {
                    LExpr::Neg(_) => LExpr::Neg(a2),
                    LExpr::Powi(_, k) => LExpr::Powi(a2, *k),
                    LExpr::Sqrt(_) => LExpr::Sqrt(a2),
                    LExpr::Call(f, _) => LExpr::Call(*f, a2),
                    LExpr::Table(t, _) => LExpr::Table(*t, a2),
                    _ => unreachable!("one-operand nodes only"),
                };
                (node, all)
            }
        }
    }
}

/// The structure of one lowered node, its children by id ([`Sharer`]).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum NodeKey {
    Input(Slot),
    Num(u64),
    Temp(usize),
    Cached(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    Powf(usize, usize),
    Neg(usize),
    Powi(usize, i32),
    Sqrt(usize),
    Call(Func, usize),
    Table(TableId, usize),
}

/// Exact common-subexpression sharing over a lowered kernel: every subtree that occurs more
/// than once (outside other repeated subtrees) becomes one temporary. The lowering builds
/// products as left folds in schedule order, so the products of two outputs often begin with
/// the same factors (`cos ψ · V · (1/r0)` for both wheels of the wheelset, `sin ψ · (1/V) · f`
/// for every creep component): these prefixes are subtrees, found here. Two equal subtrees
/// are the same operations on the same operands in the same order, so sharing them changes
/// no bit of any output: both backends only do less work.
#[derive(Default)]
struct Sharer {
    ids: HashMap<NodeKey, usize>,
    /// Children of each id (for counting uses).
    children: Vec<Vec<usize>>,
    /// Uses of each id, not counting uses inside another use of a repeated subtree.
    uses: Vec<u32>,
    /// The new temporary holding each shared id.
    temp_of: HashMap<usize, usize>,
    temps: Vec<LExpr>,
    /// New index of each old temporary.
    old_temps: Vec<usize>,
}

/// Not worth a temporary: reading it costs nothing (a negative number is `-(c)`, folded by
/// the Rust compiler; the tape reads it as one instruction either way).
fn is_cheap(e: &LExpr) -> bool {
    matches!(e, LExpr::Input(_) | LExpr::Num(_) | LExpr::Temp(_) | LExpr::Cached(_))
        || matches!(e, LExpr::Neg(a) if matches!(**a, LExpr::Num(_)))
}

impl Sharer {
    fn intern(&mut self, key: NodeKey, children: Vec<usize>) -> usize {
        if let Some(&id) = self.ids.get(&key) {
            return id;
        }
        let id = self.children.len();
        self.children.push(children);
        self.uses.push(0);
        self.ids.insert(key, id);
        id
    }

    /// The id of `e`, interning every subtree.
    fn id(&mut self, e: &LExpr) -> usize {
        let (key, ch) = match e {
            LExpr::Input(s) => (NodeKey::Input(*s), vec![]),
            LExpr::Num(v) => (NodeKey::Num(v.to_bits()), vec![]),
            LExpr::Temp(k) => (NodeKey::Temp(*k), vec![]),
            LExpr::Cached(k) => (NodeKey::Cached(*k), vec![]),
            LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
                let (a, b) = (self.id(a), self.id(b));
                let key = match e {
                    LExpr::Add(..) => NodeKey::Add(a, b),
                    LExpr::Sub(..) => NodeKey::Sub(a, b),
                    LExpr::Mul(..) => NodeKey::Mul(a, b),
                    LExpr::Div(..) => NodeKey::Div(a, b),
                    _ => NodeKey::Powf(a, b),
                };
                (key, vec![a, b])
            }
            LExpr::Neg(a) | LExpr::Powi(a, _) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => {
                let a = self.id(a);
                let key = match e {
                    LExpr::Neg(_) => NodeKey::Neg(a),
                    LExpr::Powi(_, k) => NodeKey::Powi(a, *k),
                    LExpr::Sqrt(_) => NodeKey::Sqrt(a),
                    LExpr::Call(f, _) => NodeKey::Call(*f, a),
                    LExpr::Table(t, _) => NodeKey::Table(*t, a),
                    _ => unreachable!("one-operand nodes only"),
                };
                (key, vec![a])
            }
        };
        self.intern(key, ch)
    }

    /// Counts one use of `id`; the children of a subtree are counted at its first use only.
    fn count(&mut self, id: usize) {
        self.uses[id] += 1;
        if self.uses[id] == 1 {
            for c in self.children[id].clone() {
                self.count(c);
            }
        }
    }

    /// `e` with shared subtrees replaced by temporaries (defined on first meeting), and its id.
    fn rebuild(&mut self, e: &LExpr) -> (LExpr, usize) {
        let id = self.id(e);
        if let Some(&t) = self.temp_of.get(&id) {
            return (LExpr::Temp(t), id);
        }
        let r = |this: &mut Sharer, a: &LExpr| bx(this.rebuild(a).0);
        let node = match e {
            LExpr::Input(_) | LExpr::Num(_) | LExpr::Cached(_) => e.clone(),
            LExpr::Temp(k) => LExpr::Temp(self.old_temps[*k]),
            LExpr::Add(a, b) => LExpr::Add(r(self, a), r(self, b)),
            LExpr::Sub(a, b) => LExpr::Sub(r(self, a), r(self, b)),
            LExpr::Mul(a, b) => LExpr::Mul(r(self, a), r(self, b)),
            LExpr::Div(a, b) => LExpr::Div(r(self, a), r(self, b)),
            LExpr::Powf(a, b) => LExpr::Powf(r(self, a), r(self, b)),
            LExpr::Neg(a) => LExpr::Neg(r(self, a)),
            LExpr::Powi(a, k) => LExpr::Powi(r(self, a), *k),
            LExpr::Sqrt(a) => LExpr::Sqrt(r(self, a)),
            LExpr::Call(f, a) => LExpr::Call(*f, r(self, a)),
            LExpr::Table(t, a) => LExpr::Table(*t, r(self, a)),
        };
        if self.uses[id] >= 2 && !is_cheap(e) {
            self.temps.push(node);
            self.temp_of.insert(id, self.temps.len() - 1);
            return (LExpr::Temp(self.temps.len() - 1), id);
        }
        (node, id)
    }
}

/// Rewrites `low` by [`Sharer`]: the same outputs, bit for bit, from fewer operations. After
/// it holds what [`Lowered`] promises: temporaries in evaluation order (each defined before its
/// first read), outputs in their order.
fn share_repeated(low: &mut Lowered) {
    let mut s = Sharer::default();
    let roots: Vec<usize> = low.temps.iter().chain(low.outputs.iter().map(|o| &o.value)).map(|e| s.id(e)).collect();
    for id in roots {
        s.count(id);
    }
    for def in std::mem::take(&mut low.temps) {
        let (e, id) = s.rebuild(&def);
        // An old temporary equal to a repeated subtree met before is that temporary.
        let t = match e {
            LExpr::Temp(t) if s.temp_of.get(&id) == Some(&t) => t,
            e => {
                s.temps.push(e);
                s.temp_of.insert(id, s.temps.len() - 1);
                s.temps.len() - 1
            }
        };
        s.old_temps.push(t);
    }
    for o in &mut low.outputs {
        o.value = s.rebuild(&o.value).0;
    }
    low.temps = s.temps;
}

/// Folds negations into the operations that read them, as LLVM does for generated code and
/// the interpreter cannot: `a + (−b)` → `a − b`, `(−a) + b` → `b − a`, `a − (−b)` → `a + b`,
/// `(−a)·b` and `a·(−b)` → `−(a·b)`, `(−a)·(−b)` → `a·b`, the same for `/`, and `−(−a)` → `a`,
/// where `−b` is a negation or a temporary defined as the negation of an input, number, prologue
/// value or temporary (an atom: inlining it repeats no arithmetic; a negated temporary read by
/// several products or quotients becomes a negation of each, which the tape fuses into the
/// product). Each rewrite is exact in IEEE arithmetic, signed zeros included (x − y is
/// x + (−y) by definition; the rounding of · and / is symmetric in sign); `(−a) − b` →
/// `−(a + b)` is not one (−0 − (−0) = +0 but −(−0 + +0) = −0) and is not done. A temporary
/// that folds to an atom itself (`t1 = −t0` with `t0 = −x`) is replaced by the atom where it is
/// read, so that no temporary is a bare atom (the tape compiler gives a temporary the
/// register of the value it holds, and an atom's register is not its own). Temporaries no
/// longer read are removed, the others renumbered in order.
fn fold_negations(low: &mut Lowered) {
    let is_atom = |e: &LExpr| matches!(e, LExpr::Input(_) | LExpr::Num(_) | LExpr::Temp(_) | LExpr::Cached(_));
    // The operand of each temporary defined as the negation of an atom (atoms only: inlining
    // them repeats no operation).
    let mut negated: Vec<Option<LExpr>> = Vec::with_capacity(low.temps.len());
    // The atom each temporary that folded to an atom stands for.
    let mut alias: Vec<Option<LExpr>> = Vec::with_capacity(low.temps.len());
    let mut temps = std::mem::take(&mut low.temps);
    for t in &mut temps {
        let e = fold(std::mem::replace(t, LExpr::Num(0.0)), &negated, &alias);
        negated.push(match &e {
            LExpr::Neg(a) if is_atom(a) => Some((**a).clone()),
            _ => None,
        });
        alias.push(is_atom(&e).then(|| e.clone()));
        *t = e;
    }
    for o in &mut low.outputs {
        o.value = fold(std::mem::replace(&mut o.value, LExpr::Num(0.0)), &negated, &alias);
    }
    // Drop the temporaries nothing reads any more (reads only go to earlier temporaries, so
    // counting from the outputs backwards through the definitions finds every live one).
    let mut reads = vec![0usize; temps.len()];
    for o in &low.outputs {
        count_temps(&o.value, &mut reads);
    }
    for k in (0..temps.len()).rev() {
        if reads[k] > 0 {
            count_temps(&temps[k], &mut reads);
        }
    }
    let mut new_index = vec![usize::MAX; temps.len()];
    let mut kept = Vec::with_capacity(temps.len());
    for (k, t) in temps.into_iter().enumerate() {
        if reads[k] > 0 {
            new_index[k] = kept.len();
            kept.push(renumber(t, &new_index));
        }
    }
    for o in &mut low.outputs {
        o.value = renumber(std::mem::replace(&mut o.value, LExpr::Num(0.0)), &new_index);
    }
    low.temps = kept;
}

/// `e` with [`fold_negations`]'s rewrites, bottom up; `negated[k]` is the operand of temporary
/// k if it is the negation of an atom, `alias[k]` the atom temporary k is, if it is one.
fn fold(e: LExpr, negated: &[Option<LExpr>], alias: &[Option<LExpr>]) -> LExpr {
    use LExpr::*;
    // The operand of a negated value: `−x` or a temporary that is one.
    let neg_of = |x: &LExpr| -> Option<LExpr> {
        match x {
            Neg(a) => Some((**a).clone()),
            Temp(k) => negated.get(*k).cloned().flatten(),
            _ => None,
        }
    };
    let f = |x: Box<LExpr>| Box::new(fold(*x, negated, alias));
    match e {
        Temp(k) => alias.get(k).cloned().flatten().unwrap_or(Temp(k)),
        Add(a, b) => {
            let (a, b) = (f(a), f(b));
            match (neg_of(&a), neg_of(&b)) {
                (_, Some(nb)) => Sub(a, Box::new(nb)),
                (Some(na), None) => Sub(b, Box::new(na)),
                (None, None) => Add(a, b),
            }
        }
        Sub(a, b) => {
            let (a, b) = (f(a), f(b));
            match neg_of(&b) {
                Some(nb) => Add(a, Box::new(nb)),
                None => Sub(a, b),
            }
        }
        Mul(a, b) => sign_through(f(a), f(b), neg_of, Mul),
        Div(a, b) => sign_through(f(a), f(b), neg_of, Div),
        Neg(a) => {
            let a = f(a);
            match neg_of(&a) {
                Some(na) => na,
                None => Neg(a),
            }
        }
        Powi(a, k) => Powi(f(a), k),
        Powf(a, b) => Powf(f(a), f(b)),
        Sqrt(a) => Sqrt(f(a)),
        Call(func, a) => Call(func, f(a)),
        Table(t, a) => Table(t, f(a)),
        atom => atom,
    }
}

/// `a op b` for `op` a product or quotient, with the signs of negated operands taken outside:
/// `(−x) op y = −(x op y)`, `(−x) op (−y) = x op y`.
fn sign_through(
    a: Box<LExpr>,
    b: Box<LExpr>,
    neg_of: impl Fn(&LExpr) -> Option<LExpr>,
    op: fn(Box<LExpr>, Box<LExpr>) -> LExpr,
) -> LExpr {
    match (neg_of(&a), neg_of(&b)) {
        (Some(x), Some(y)) => op(Box::new(x), Box::new(y)),
        (Some(x), None) => LExpr::Neg(Box::new(op(Box::new(x), b))),
        (None, Some(y)) => LExpr::Neg(Box::new(op(a, Box::new(y)))),
        (None, None) => op(a, b),
    }
}

/// Adds one per read of temporary k in `e` to `reads[k]`.
fn count_temps(e: &LExpr, reads: &mut [usize]) {
    e.for_each_leaf(&mut |leaf| {
        if let LExpr::Temp(k) = leaf {
            reads[*k] += 1;
        }
    });
}

/// `e` with temporary k read as temporary `new_index[k]`.
fn renumber(e: LExpr, new_index: &[usize]) -> LExpr {
    use LExpr::*;
    let r = |x: Box<LExpr>| Box::new(renumber(*x, new_index));
    match e {
        Temp(k) => Temp(new_index[k]),
        Add(a, b) => Add(r(a), r(b)),
        Sub(a, b) => Sub(r(a), r(b)),
        Mul(a, b) => Mul(r(a), r(b)),
        Div(a, b) => Div(r(a), r(b)),
        Powf(a, b) => Powf(r(a), r(b)),
        Neg(a) => Neg(r(a)),
        Powi(a, k) => Powi(r(a), k),
        Sqrt(a) => Sqrt(r(a)),
        Call(func, a) => Call(func, r(a)),
        Table(t, a) => Table(t, r(a)),
        atom => atom,
    }
}

/// The input slots `e` reads.
fn collect_inputs(e: &LExpr, out: &mut Vec<Slot>) {
    e.for_each_leaf(&mut |leaf| {
        if let LExpr::Input(s) = leaf {
            out.push(*s);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eom::{Energies, Linearized, Symbols};

    /// Interprets a lowered kernel directly (a third evaluator, for the lowering's own test).
    fn eval_lowered(low: &Lowered, arena: &Arena, input: &dyn Fn(Slot) -> f64) -> Vec<(u8, u32, f64)> {
        fn ev(e: &LExpr, temps: &[f64], arena: &Arena, input: &dyn Fn(Slot) -> f64) -> f64 {
            let r = |x: &LExpr| ev(x, temps, arena, input);
            match e {
                LExpr::Input(s) => input(*s),
                LExpr::Num(v) => *v,
                LExpr::Temp(k) => temps[*k],
                LExpr::Cached(k) => input(Slot::Param(usize::MAX - k)),
                LExpr::Add(a, b) => r(a) + r(b),
                LExpr::Sub(a, b) => r(a) - r(b),
                LExpr::Mul(a, b) => r(a) * r(b),
                LExpr::Div(a, b) => r(a) / r(b),
                LExpr::Neg(a) => -r(a),
                LExpr::Powi(a, k) => r(a).powi(*k),
                LExpr::Powf(a, b) => r(a).powf(r(b)),
                LExpr::Sqrt(a) => r(a).sqrt(),
                LExpr::Call(f, a) => f.apply(r(a)),
                LExpr::Table(t, a) => arena.table(*t).eval(r(a)),
            }
        }
        let mut temps = Vec::new();
        for t in &low.temps {
            let v = ev(t, &temps, arena, input);
            temps.push(v);
        }
        low.outputs.iter().map(|o| (o.buf, o.idx, ev(&o.value, &temps, arena, input))).collect()
    }

    /// Number of arithmetic operations and calls of a lowered kernel.
    fn op_count(low: &Lowered) -> usize {
        fn ops(e: &LExpr) -> usize {
            match e {
                LExpr::Input(_) | LExpr::Num(_) | LExpr::Temp(_) | LExpr::Cached(_) => 0,
                LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
                    1 + ops(a) + ops(b)
                }
                LExpr::Neg(a) | LExpr::Powi(a, _) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => {
                    1 + ops(a)
                }
            }
        }
        low.temps.iter().chain(low.outputs.iter().map(|o| &o.value)).map(ops).sum()
    }

    /// Sharing repeated subtrees changes no bit of any output of any kernel of the bogie (whose
    /// creep sums cancel, so a reordered product would show) and of the wheelset, and saves
    /// operations in the forcing (the wheelset's: the product prefixes `cos ψ · V · (1/r0)`
    /// and `sin ψ · (1/V) · f` of both wheels).
    #[test]
    fn sharing_repeated_subtrees_changes_no_bit() {
        for name in ["wheelset_suspended", "bogie_two_axle"] {
            let path = format!("{}/../models/{name}.rail", env!("CARGO_MANIFEST_DIR"));
            let model = rail_dsl::load(std::path::Path::new(&path)).unwrap().model;
            let eom = crate::mechanics::derive(&model, &crate::mechanics::DeriveOptions::default()).unwrap();
            let (plain, shared) = (KernelSet::build(&eom, false).unwrap(), KernelSet::build(&eom, true).unwrap());
            assert_eq!(plain.prologue, shared.prologue);
            let p = model.param_values();
            let (n, mut seed) = (eom.n(), 0x9e37_79b9_7f4a_7c15_u64);
            let mut next = || {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let (q, qd): (Vec<f64>, Vec<f64>) =
                ((0..n).map(|_| 0.02 * next()).collect(), (0..n).map(|_| 0.2 * next()).collect());
            // Prologue values: a `Cached(k)` reads slot Param(usize::MAX - k) (see eval_lowered).
            let mut cached: Vec<f64> = Vec::new();
            for e in &plain.prologue {
                let low = Lowered {
                    temps: vec![],
                    outputs: vec![Output { buf: 0, idx: 0, expr: ExprId(0), value: e.clone() }],
                };
                let v = eval_lowered(&low, &eom.arena, &|s| match s {
                    Slot::Param(i) if i < p.len() => p[i],
                    Slot::Param(i) => cached[usize::MAX - i],
                    _ => unreachable!("the prologue reads parameters only"),
                })[0]
                    .2;
                cached.push(v);
            }
            let input = |s: Slot| match s {
                Slot::Param(i) if i < p.len() => p[i],
                Slot::Param(i) => cached[usize::MAX - i],
                Slot::Q(i) => q[i],
                Slot::Qd(i) => qd[i],
                Slot::Time => 0.3,
            };
            for (a, b) in plain.all().zip(shared.all()) {
                let (va, vb) =
                    (eval_lowered(&a.lowered, &eom.arena, &input), eval_lowered(&b.lowered, &eom.arena, &input));
                let bits = |v: &[(u8, u32, f64)]| v.iter().map(|o| (o.0, o.1, o.2.to_bits())).collect::<Vec<_>>();
                assert_eq!(bits(&va), bits(&vb), "{name}: kernel {} changed", a.name);
                assert!(op_count(&b.lowered) <= op_count(&a.lowered));
            }
            let (before, after) = (op_count(&plain.forcing.lowered), op_count(&shared.forcing.lowered));
            println!("{name}: forcing {before} -> {after} operations");
            assert!(after < before, "{name}: nothing shared in the forcing");
        }
    }

    /// Negations folded into their readers give the same bits on every combination of signed
    /// zeros, infinities, a subnormal and rounding values, and the temporary that only held a
    /// negation goes.
    #[test]
    fn folding_negations_changes_no_bit() {
        use LExpr::*;
        let b = Box::new;
        let (p0, p1, q0) = (|| b(Input(Slot::Param(0))), || b(Input(Slot::Param(1))), || b(Input(Slot::Q(0))));
        let t = || b(Temp(0));
        let outputs = [
            Add(p0(), t()),
            Add(t(), p1()),
            Add(t(), t()),
            Sub(p0(), t()),
            Sub(t(), p1()),
            Mul(t(), p1()),
            Mul(p0(), t()),
            Mul(t(), t()),
            Div(p0(), t()),
            Div(t(), p1()),
            Neg(t()),
            Add(p1(), b(Neg(b(Mul(p0(), q0()))))),
            Sub(p0(), b(Neg(b(Neg(q0()))))),
        ];
        let before = Lowered {
            temps: vec![Neg(q0())],
            outputs: outputs
                .into_iter()
                .enumerate()
                .map(|(i, value)| Output { buf: 0, idx: i as u32, expr: ExprId(0), value })
                .collect(),
        };
        let mut after = before.clone();
        fold_negations(&mut after);
        let text = format!("{:?}", after.outputs.iter().map(|o| &o.value).collect::<Vec<_>>());
        // Only (−q) + (−q) → (−q) − q and (−q) − p1 still read the negation; without them the
        // temporary goes.
        let reading: Vec<u32> =
            after.outputs.iter().filter(|o| format!("{:?}", o.value).contains("Temp")).map(|o| o.idx).collect();
        assert_eq!(reading, [2, 4], "{text}");
        let mut only_foldable = before.clone();
        only_foldable.outputs.retain(|o| o.idx != 2 && o.idx != 4);
        fold_negations(&mut only_foldable);
        assert!(only_foldable.temps.is_empty(), "{:?}", only_foldable.temps);
        // p1 + (−(p0·q0)) → p1 − p0·q0; p0 − (−(−q0)) → p0 − q0.
        assert!(matches!(&after.outputs[11].value, Sub(_, m) if matches!(**m, Mul(..))), "{text}");
        assert!(matches!(&after.outputs[12].value, Sub(_, q) if **q == Input(Slot::Q(0))), "{text}");
        let values = [0.0, -0.0, 1.0, -1.0, 1.0 / 3.0, -2.0 / 7.0, f64::INFINITY, f64::NEG_INFINITY, 5e-324, 1e308];
        let arena = Arena::new();
        for &x in &values {
            for &y in &values {
                for &z in &values {
                    let input = |s: Slot| match s {
                        Slot::Param(0) => x,
                        Slot::Param(_) => y,
                        _ => z,
                    };
                    let (u, v) = (eval_lowered(&before, &arena, &input), eval_lowered(&after, &arena, &input));
                    for (a, c) in u.iter().zip(&v) {
                        assert!(
                            a.2.to_bits() == c.2.to_bits() || (a.2.is_nan() && c.2.is_nan()),
                            "output {} at ({x}, {y}, {z}): {} vs {}",
                            a.1,
                            a.2,
                            c.2
                        );
                    }
                }
            }
        }
    }

    /// A temporary that folds to an atom (`t1 = −t0`, `t0 = −q`) is read as the atom, so no
    /// temporary is a bare atom after folding (the tape compiler would alias the atom's
    /// register). The bundled models: `tests/tests/backends_tape.rs`.
    #[test]
    fn no_temporary_folds_to_a_bare_atom() {
        use LExpr::*;
        let b = Box::new;
        let q = || b(Input(Slot::Q(0)));
        let before = Lowered {
            temps: vec![Neg(q()), Neg(b(Temp(0)))],
            outputs: vec![Output {
                buf: 0,
                idx: 0,
                expr: ExprId(0),
                value: Add(b(Mul(b(Temp(1)), b(Temp(1)))), b(Add(b(Temp(0)), b(Temp(0))))),
            }],
        };
        let mut after = before.clone();
        fold_negations(&mut after);
        assert_eq!(after.temps, vec![Neg(q())]);
        // t1·t1 + (t0 + t0) → q·q + (t0 − q).
        assert_eq!(
            after.outputs[0].value,
            Add(b(Mul(q(), q())), b(Sub(b(Temp(0)), q()))),
            "{:?}",
            after.outputs[0].value
        );
        let arena = Arena::new();
        for x in [3.0, -0.0, 0.0, 1.0 / 3.0] {
            let input = |_: Slot| x;
            let (u, v) = (eval_lowered(&before, &arena, &input), eval_lowered(&after, &arena, &input));
            assert_eq!(u[0].2.to_bits(), v[0].2.to_bits(), "q = {x}");
        }
    }

    /// A 1-DOF Eom by hand: params (k, c), M = [1 + q²], h = [−k q − c q̇ / (1 + q²) + sin(q)·sin(q)].
    fn tiny() -> Eom {
        let mut a = Arena::new();
        let (k, c, q, qd, t) = (a.var("k"), a.var("c"), a.var("q"), a.var("qd"), a.var("t"));
        let _ = t;
        let one = a.one();
        let q2 = a.powi(q, 2);
        let m = a.add(&[one, q2]);
        let kq = a.mul(&[k, q]);
        let nkq = a.neg(kq);
        let cqd = a.mul(&[c, qd]);
        let damp = a.div(cqd, m);
        let ndamp = a.neg(damp);
        let s = a.sin(q);
        let s2 = a.mul(&[s, s]);
        let h = a.add(&[nkq, ndamp, s2]);
        let zero = a.zero();
        let symbols = Symbols {
            params: vec![a.find_var("k").unwrap(), a.find_var("c").unwrap()],
            q: vec![a.find_var("q").unwrap()],
            qd: vec![a.find_var("qd").unwrap()],
            qdd: vec![],
            time: a.find_var("t").unwrap(),
        };
        let linear = Linearized {
            m: vec![one],
            b: vec![c],
            c: vec![k],
            dparam: vec![[vec![zero], vec![zero], vec![one]], [vec![zero], vec![one], vec![zero]]],
        };
        // Any valid model serves for the spans; the expressions are the hand-built ones above.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/wheelset_suspended.rail");
        let model = rail_dsl::load(std::path::Path::new(path)).unwrap().model;
        Eom {
            model,
            arena: a,
            symbols,
            energies: Energies {
                kinetic: zero,
                potential: zero,
                dissipation: zero,
                routhian: zero,
                r2: zero,
                r1: zero,
                r0: zero,
            },
            mass: vec![m],
            forcing: vec![h],
            linear,
        }
    }

    #[test]
    fn lowering_shares_temporaries_and_subtracts_negated_terms() {
        let eom = tiny();
        let ks = KernelSet::new(&eom).unwrap();
        // 1 + q² is used by the mass output and inside h only in the forcing kernel; in the
        // forcing kernel it is used once (inside the divisor), sin q twice (s·s is s²: one
        // power node, so no temporary either).
        assert_eq!(ks.mass.reads, vec![Slot::Q(0)]);
        assert_eq!(ks.forcing.reads, vec![Slot::Param(0), Slot::Param(1), Slot::Q(0), Slot::Qd(0)]);
        assert_eq!(ks.linear.reads, vec![Slot::Param(0), Slot::Param(1)]);
        // The derivative kernels store only their single nonzero entry.
        assert_eq!(ks.dparam[0].lowered.outputs.len(), 1);
        assert_eq!((ks.dparam[0].lowered.outputs[0].buf, ks.dparam[1].lowered.outputs[0].buf), (2, 1));
        // h = −k q − c q̇/(1 + q²) + sin²q: a leading negation, then a subtraction with a divisor.
        let h = &ks.forcing.lowered.outputs[0].value;
        let text = format!("{h:?}");
        assert!(text.contains("Sub(") && text.contains("Div(") && text.starts_with("Add(Sub(Neg("), "{text}");

        let (k, c, q, qd) = (3.0, 0.25, 0.7, -1.3);
        let input = |s: Slot| match s {
            Slot::Param(0) => k,
            Slot::Param(_) => c,
            Slot::Q(_) => q,
            Slot::Qd(_) => qd,
            Slot::Time => 0.0,
        };
        let got = eval_lowered(&ks.forcing.lowered, &eom.arena, &input)[0].2;
        let want: f64 = -k * q - c * qd / (1.0 + q * q) + q.sin().powi(2);
        // A dozen roundings on order-1 values.
        assert!((got - want).abs() < 1e-14, "{got} vs {want}");
    }
}
