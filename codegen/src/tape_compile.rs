//! The tape compiler: [`KernelSet`] → [`rail_runtime::tape::Tape`], and [`tape_model`], the
//! interpreted model the CLI runs.
//!
//! Each lowered kernel ([`crate::kernel::Lowered`]) is flattened in post-order, operand by
//! operand as the Rust emitter prints it, so the tape performs the same floating-point
//! operations on the same operands as generated code. Registers: inputs and constants at fixed
//! places, temporaries allocated from a free list (a register is freed after its last read),
//! so the register file stays about as small as the widest point of any kernel. A product read
//! once by the operation right after it is fused into that operation (`Mul3`, `MulAdd`,
//! `MulSub`, `SubMul`, `NegMul`; two products summed, `MulMulAdd`, `MulMulSub`), likewise a sum
//! continued by a sum (`AddAdd` … `SubSub`):
//! the same roundings in the same order, one dispatch fewer. Each block except the prologue is
//! then reordered for the interpreter, like instructions next to each other, and its
//! registers allocated again ([`crate::tape_schedule`]); the operations and their operands do
//! not change, so the values stay bitwise those of generated code.
//!
//! The parameter prologue ([`KernelSet::prologue`]) becomes the tape's prologue block: entry k
//! is flattened and stored into prologue register k, which the mass and forcing blocks read.
//!
//! After [`compile`] holds: the tape passes [`Tape::check`]; constants are deduplicated by
//! bits, in order of first use over the prologue and the kernels mass, forcing, linear, ∂/∂p;
//! a model whose registers, outputs or tables do not fit the tape's `u16` indices is an error.

use std::collections::HashMap;

use rail_dsl::diag::Diagnostic;
use rail_dsl::ir;
use rail_runtime::tape::{
    Block, CoordInfo, Instr, MAX_REGS, ModelInfo, ParamInfo, Reg, TAPE_FORMAT, Tape, TapeModel, TapeTable,
};

use crate::eom::Eom;
use crate::kernel::{KernelSet, LExpr, Slot};
use crate::sym::{Arena, Func, Interp, TableId};

/// Derives the equations of `model` and compiles them into a [`TapeModel`] at the file's
/// parameter values.
pub fn tape_model(model: &ir::Model) -> Result<TapeModel, Vec<Diagnostic>> {
    let eom = crate::mechanics::derive(model, &crate::mechanics::DeriveOptions::default())?;
    tape_model_from_eom(&eom)
}

/// [`tape_model`] from equations already derived.
pub fn tape_model_from_eom(eom: &Eom) -> Result<TapeModel, Vec<Diagnostic>> {
    let kernels = KernelSet::new(eom)?;
    let tape = compile(&kernels, &eom.arena).map_err(|e| vec![Diagnostic::error(eom.model.spans.model, e)])?;
    TapeModel::new(model_info(&eom.model), tape).map_err(|e| {
        vec![Diagnostic::error(eom.model.spans.model, format!("internal error: the tape compiler produced an {e}"))]
    })
}

/// Names, SI units, defaults and bounds of the model, as the runtime reports them.
pub fn model_info(model: &ir::Model) -> ModelInfo {
    ModelInfo {
        name: model.name.clone(),
        title: model.title.clone(),
        coords: model.coords.iter().map(|c| CoordInfo { name: c.name.clone(), unit: c.unit.clone() }).collect(),
        params: model
            .params
            .iter()
            .map(|p| ParamInfo { name: p.name.clone(), unit: p.dim.to_string(), default: p.value, bounds: p.bounds })
            .collect(),
        speed: model.speed.map(|s| s.index()),
    }
}

/// Flattens every kernel into one tape; `Err` says why the model does not fit the tape's
/// `u16` registers and indices.
pub fn compile(kernels: &KernelSet, arena: &Arena) -> Result<Tape, String> {
    let n_params = kernels.n_params as u32;
    let n_coords = kernels.n as u32;
    let first_const = u64::from(n_params) + 2 * u64::from(n_coords) + 1;
    // The constants in order of first use, as the flattener meets them: then every register
    // is known before flattening (constants, then prologue values, then temporaries).
    let mut consts = Consts { values: Vec::new(), index: HashMap::new(), bad_powi: None };
    for e in kernels.prologue.iter() {
        consts.collect(e);
    }
    for k in kernels.all() {
        for e in k.lowered.temps.iter().chain(k.lowered.outputs.iter().map(|o| &o.value)) {
            consts.collect(e);
        }
    }
    let n_cached = kernels.prologue.len() as u64;
    let first_cached = first_const + consts.values.len() as u64;
    let first_temp = first_cached + n_cached;
    let too_big = |what: String| format!("the model is too large for the tape: {what}");
    if let Some(k) = consts.bad_powi {
        return Err(format!("the integer power {k} does not fit the tape's 16-bit exponent"));
    }
    if first_temp > MAX_REGS as u64 {
        return Err(too_big(format!("{first_temp} inputs and constants, at most {MAX_REGS} registers")));
    }
    if (kernels.n * kernels.n).max(kernels.prologue.len()) > usize::from(u16::MAX) + 1 {
        return Err(too_big(format!("{} coordinates", kernels.n)));
    }
    let table_ids = kernels.tables();
    let table_index: HashMap<TableId, u16> = table_ids.iter().enumerate().map(|(i, &t)| (t, i as u16)).collect();
    if table_ids.len() > usize::from(u16::MAX) + 1 {
        return Err(too_big(format!("{} tables", table_ids.len())));
    }
    let layout = Layout { n_params, n_coords, first_cached: first_cached as u32, first_temp: first_temp as u32 };
    let mut blocks = Vec::new();
    let mut peak = 0u32;
    // The flattener's register count, before the schedule allocates again.
    let mut flat_peak = 0u32;
    let new_flattener = |temps: usize| Flattener {
        layout,
        consts: &consts,
        first_const: first_const as u32,
        table_index: &table_index,
        instrs: Vec::new(),
        free: Vec::new(),
        next: 0,
        temp_regs: Vec::new(),
        temp_uses: vec![0; temps],
    };
    {
        let mut f = new_flattener(0);
        for (k, e) in kernels.prologue.iter().enumerate() {
            let r = f.expr(e);
            f.instrs.push(Instr::Store { buf: 0, idx: k as u16, src: r.reg });
            f.release(r);
        }
        peak = peak.max(f.next);
        blocks.push(Block { instrs: f.instrs });
    }
    for k in kernels.all() {
        let mut f = new_flattener(k.lowered.temps.len());
        for e in k.lowered.temps.iter().chain(k.lowered.outputs.iter().map(|o| &o.value)) {
            count_temp_uses(e, &mut f.temp_uses);
        }
        for e in &k.lowered.temps {
            let r = f.expr(e);
            f.temp_regs.push(r);
        }
        for o in &k.lowered.outputs {
            let r = f.expr(&o.value);
            f.instrs.push(Instr::Store { buf: o.buf, idx: o.idx as u16, src: r.reg });
            f.release(r);
        }
        // The flattener's own registers must fit (past the last one `reg` aliases them, and the
        // schedule would read the aliased code); then reordered for long runs of one kind, the
        // registers allocated again.
        flat_peak = flat_peak.max(f.next);
        let (instrs, used) = crate::tape_schedule::schedule(&f.instrs, reg(layout.first_temp));
        peak = peak.max(used);
        blocks.push(Block { instrs });
    }
    let needed = first_temp + u64::from(peak.max(flat_peak));
    if needed > MAX_REGS as u64 {
        return Err(too_big(format!("{needed} registers needed, at most {MAX_REGS}")));
    }
    let n_regs = first_temp + u64::from(peak);
    let mut blocks = blocks.into_iter();
    let prologue = blocks.next().unwrap_or_default();
    let mass = blocks.next().unwrap_or_default();
    let forcing = blocks.next().unwrap_or_default();
    let linear = blocks.next().unwrap_or_default();
    let dparam: Vec<Block> = blocks.collect();
    let tables = table_ids
        .iter()
        .map(|&t| {
            let t = arena.table(t);
            TapeTable { linear: t.interp == Interp::Linear, xs: t.xs.clone(), ys: t.ys.clone() }
        })
        .collect();
    Ok(Tape {
        format: TAPE_FORMAT,
        n_params,
        n_coords,
        consts: consts.values,
        n_cached: n_cached as u32,
        prologue,
        n_regs: n_regs as u32,
        tables,
        mass,
        forcing,
        linear,
        dparam,
    })
}

/// Where the register groups start.
#[derive(Clone, Copy)]
struct Layout {
    n_params: u32,
    n_coords: u32,
    first_cached: u32,
    first_temp: u32,
}

/// The distinct constants by bits, in order of first use, and each one's index.
struct Consts {
    values: Vec<f64>,
    index: HashMap<u64, usize>,
    /// An integer power the tape's `i16` exponent cannot hold.
    bad_powi: Option<i32>,
}

impl Consts {
    /// Adds the numbers of `e` in the order the flattener reads them (operands left to right).
    fn collect(&mut self, e: &LExpr) {
        match e {
            LExpr::Num(v) => {
                let values = &mut self.values;
                self.index.entry(v.to_bits()).or_insert_with(|| {
                    values.push(*v);
                    values.len() - 1
                });
            }
            LExpr::Input(_) | LExpr::Temp(_) | LExpr::Cached(_) => {}
            LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
                self.collect(a);
                self.collect(b);
            }
            LExpr::Powi(a, k) => {
                if i16::try_from(*k).is_err() {
                    self.bad_powi = Some(*k);
                }
                self.collect(a)
            }
            LExpr::Neg(a) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => self.collect(a),
        }
    }
}

/// A binary operation of [`LExpr`].
#[derive(Clone, Copy)]
enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Powf,
}

/// Register `r` as a [`Reg`]; one past the last (`u16::MAX`) if it does not fit, which
/// `compile` then refuses by the register count.
fn reg(r: u32) -> Reg {
    Reg::try_from(r).unwrap_or(Reg::MAX)
}

/// A value's register, and whether it is a scratch register to free after its one read.
#[derive(Clone, Copy)]
struct Val {
    reg: Reg,
    scratch: bool,
    /// The temporary this register holds, if any (freed after its last read).
    temp: Option<usize>,
}

struct Flattener<'a> {
    layout: Layout,
    consts: &'a Consts,
    first_const: u32,
    table_index: &'a HashMap<TableId, u16>,
    instrs: Vec<Instr>,
    /// Free scratch registers, reused last-freed first.
    free: Vec<Reg>,
    /// Scratch registers ever allocated.
    next: u32,
    temp_regs: Vec<Val>,
    /// Remaining reads of each temporary.
    temp_uses: Vec<u32>,
}

fn count_temp_uses(e: &LExpr, uses: &mut [u32]) {
    e.for_each_leaf(&mut |leaf| {
        if let LExpr::Temp(k) = leaf {
            uses[*k] += 1;
        }
    });
}

impl Flattener<'_> {
    fn alloc(&mut self) -> Reg {
        self.free.pop().unwrap_or_else(|| {
            self.next += 1;
            // Past the last register: `compile` refuses the tape by its register count.
            reg(self.layout.first_temp + self.next - 1)
        })
    }

    /// Called once per read of `v`.
    fn release(&mut self, v: Val) {
        if let Some(k) = v.temp {
            self.temp_uses[k] -= 1;
            // (Only a scratch register is the temporary's own: never an input's.)
            if self.temp_uses[k] == 0 && v.scratch {
                self.free.push(v.reg);
            }
        } else if v.scratch {
            self.free.push(v.reg);
        }
    }

    fn input(&self, s: Slot) -> Reg {
        let Layout { n_params, n_coords, .. } = self.layout;
        reg(match s {
            Slot::Param(i) => i as u32,
            Slot::Q(i) => n_params + i as u32,
            Slot::Qd(i) => n_params + n_coords + i as u32,
            Slot::Time => n_params + 2 * n_coords,
        })
    }

    /// The operands `(x, y)` of the last instruction if it is the product `v = x·y`, read once
    /// (a value inlined into its one user), so that the user can do the multiplication itself.
    fn product(&self, v: Val) -> Option<(Reg, Reg)> {
        if !v.scratch || v.temp.is_some() {
            return None;
        }
        match self.instrs.last() {
            Some(&Instr::Mul(d, x, y)) if d == v.reg => Some((x, y)),
            _ => None,
        }
    }

    /// The operands of both products when `a = x·y` and `b = z·w` are the last two
    /// instructions, in that order, each read once: `a ± b` becomes one `MulMulAdd`/`MulMulSub`
    /// (the same three roundings). b's code is then the one instruction after a's, so nothing
    /// between them writes x, y, z or w.
    fn products(&self, a: Val, b: Val) -> Option<(Reg, Reg, Reg, Reg)> {
        if !(a.scratch && b.scratch && a.temp.is_none() && b.temp.is_none()) {
            return None;
        }
        match self.instrs.as_slice() {
            [.., Instr::Mul(da, x, y), Instr::Mul(db, z, w)] if *da == a.reg && *db == b.reg => Some((*x, *y, *z, *w)),
            _ => None,
        }
    }

    /// The operands of the last instruction if it is the sum or difference `v = x ± y`, read
    /// once, and whether it is a sum.
    fn sum(&self, v: Val) -> Option<(bool, Reg, Reg)> {
        if !v.scratch || v.temp.is_some() {
            return None;
        }
        match self.instrs.last() {
            Some(&Instr::Add(d, x, y)) if d == v.reg => Some((true, x, y)),
            Some(&Instr::Sub(d, x, y)) if d == v.reg => Some((false, x, y)),
            _ => None,
        }
    }

    fn unary(&mut self, a: &LExpr, op: impl Fn(Reg, Reg) -> Instr) -> Val {
        let a = self.expr(a);
        self.release(a);
        let d = self.alloc();
        self.instrs.push(op(d, a.reg));
        Val { reg: d, scratch: true, temp: None }
    }

    /// `−a`, as `NegMul` if `a` is a product computed just before.
    fn neg(&mut self, a: &LExpr) -> Val {
        let a = self.expr(a);
        self.release(a);
        let fused = self.product(a);
        let d = self.alloc();
        match fused {
            Some((x, y)) => {
                self.instrs.pop();
                self.instrs.push(Instr::NegMul(d, x, y));
            }
            None => self.instrs.push(Instr::Neg(d, a.reg)),
        }
        Val { reg: d, scratch: true, temp: None }
    }

    /// `a op b`. A product operand computed by the last instruction is fused into this one:
    /// `(x·y)·c`, `x·y + c`, `x·y − c`, `c − x·y` with the same two roundings (+ and · commute
    /// exactly in IEEE arithmetic, so `c·(x·y) = (x·y)·c` and `c + x·y = x·y + c` bit for bit).
    fn binary(&mut self, a: &LExpr, b: &LExpr, op: Bin) -> Val {
        let a = self.expr(a);
        let b = self.expr(b);
        self.release(a);
        self.release(b);
        // b's product is the last instruction if b has code; else a's may be.
        let (fb, fa) = (self.product(b), self.product(a));
        // A sum continued: (x ± y) ± b, and b + (x ± y) = (x ± y) + b.
        let (sa, sb) = (self.sum(a), self.sum(b));
        let d = self.alloc();
        let sum3 = |first_add: bool, x: Reg, y: Reg, add: bool, c: Reg| match (first_add, add) {
            (true, true) => Instr::AddAdd(d, x, y, c),
            (true, false) => Instr::AddSub(d, x, y, c),
            (false, true) => Instr::SubAdd(d, x, y, c),
            (false, false) => Instr::SubSub(d, x, y, c),
        };
        if let (Bin::Add | Bin::Sub, Some((x, y, z, w))) = (op, self.products(a, b)) {
            self.instrs.pop();
            self.instrs.pop();
            let add = matches!(op, Bin::Add);
            self.instrs.push(if add { Instr::MulMulAdd(d, x, y, z, w) } else { Instr::MulMulSub(d, x, y, z, w) });
            return Val { reg: d, scratch: true, temp: None };
        }
        let fused = match (op, fb, fa) {
            (Bin::Mul, Some((x, y)), _) => Some(Instr::Mul3(d, x, y, a.reg)),
            (Bin::Mul, None, Some((x, y))) => Some(Instr::Mul3(d, x, y, b.reg)),
            (Bin::Add, Some((x, y)), _) => Some(Instr::MulAdd(d, x, y, a.reg)),
            (Bin::Add, None, Some((x, y))) => Some(Instr::MulAdd(d, x, y, b.reg)),
            (Bin::Sub, Some((x, y)), _) => Some(Instr::SubMul(d, x, y, a.reg)),
            (Bin::Sub, None, Some((x, y))) => Some(Instr::MulSub(d, x, y, b.reg)),
            _ => match (op, sb, sa) {
                (Bin::Add, Some((s, x, y)), _) => Some(sum3(s, x, y, true, a.reg)),
                (Bin::Add, None, Some((s, x, y))) => Some(sum3(s, x, y, true, b.reg)),
                (Bin::Sub, None, Some((s, x, y))) => Some(sum3(s, x, y, false, b.reg)),
                _ => None,
            },
        };
        let ins = match fused {
            Some(ins) => {
                self.instrs.pop();
                ins
            }
            None => match op {
                Bin::Add => Instr::Add(d, a.reg, b.reg),
                Bin::Sub => Instr::Sub(d, a.reg, b.reg),
                Bin::Mul => Instr::Mul(d, a.reg, b.reg),
                Bin::Div => Instr::Div(d, a.reg, b.reg),
                Bin::Powf => Instr::Powf(d, a.reg, b.reg),
            },
        };
        self.instrs.push(ins);
        Val { reg: d, scratch: true, temp: None }
    }

    /// Emits the instructions computing `e`; the caller releases the result once read.
    /// A temporary's definition is returned as a value that holds the temporary.
    fn expr(&mut self, e: &LExpr) -> Val {
        match e {
            LExpr::Input(s) => Val { reg: self.input(*s), scratch: false, temp: None },
            LExpr::Num(v) => {
                Val { reg: reg(self.first_const + self.consts.index[&v.to_bits()] as u32), scratch: false, temp: None }
            }
            LExpr::Cached(k) => Val { reg: reg(self.layout.first_cached + *k as u32), scratch: false, temp: None },
            LExpr::Temp(k) => {
                let v = self.temp_regs[*k];
                Val { temp: Some(*k), ..v }
            }
            LExpr::Add(a, b) => self.binary(a, b, Bin::Add),
            LExpr::Sub(a, b) => self.binary(a, b, Bin::Sub),
            LExpr::Mul(a, b) => self.binary(a, b, Bin::Mul),
            LExpr::Div(a, b) => self.binary(a, b, Bin::Div),
            LExpr::Powf(a, b) => self.binary(a, b, Bin::Powf),
            LExpr::Neg(a) => self.neg(a),
            LExpr::Powi(a, k) => {
                // Out of range refused by `compile` before flattening (`Consts::bad_powi`).
                let k = i16::try_from(*k).unwrap_or(0);
                self.unary(a, move |d, a| Instr::Powi(d, a, k))
            }
            LExpr::Sqrt(a) => self.unary(a, Instr::Sqrt),
            LExpr::Call(f, a) => self.unary(
                a,
                match f {
                    Func::Sin => Instr::Sin,
                    Func::Cos => Instr::Cos,
                    Func::Tan => Instr::Tan,
                    Func::Exp => Instr::Exp,
                    Func::Ln => Instr::Ln,
                    Func::Abs => Instr::Abs,
                    Func::Sign => Instr::Sign,
                    Func::Tanh => Instr::Tanh,
                    Func::Atan => Instr::Atan,
                    Func::Relu => Instr::Relu,
                    Func::Heaviside => Instr::Heaviside,
                },
            ),
            LExpr::Table(t, a) => {
                let t = self.table_index[t];
                self.unary(a, move |d, a| Instr::Table(d, a, t))
            }
        }
    }
}
