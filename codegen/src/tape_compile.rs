//! The tape compiler: [`KernelSet`] → [`rail_runtime::tape::Tape`], and [`tape_model`], the
//! interpreted model the CLI runs.
//!
//! Each lowered kernel ([`crate::kernel::Lowered`]) is flattened in post-order, operand by
//! operand as the Rust emitter prints it, so the tape performs the same floating-point
//! operations in the same order as generated code. Registers: inputs and constants at fixed
//! places, temporaries allocated from a free list (a register is freed after its last read),
//! so the register file stays about as small as the widest point of any kernel.
//!
//! The parameter prologue ([`KernelSet::prologue`]) becomes the tape's prologue block: entry k
//! is flattened and stored into prologue register k, which the mass and forcing blocks read.
//!
//! After [`compile`] holds: the tape passes [`Tape::check`]; constants are deduplicated by
//! bits, in order of first use over the prologue and the kernels mass, forcing, linear, ∂/∂p.

use std::collections::HashMap;

use rail_dsl::diag::Diagnostic;
use rail_dsl::ir;
use rail_runtime::tape::{Block, CoordInfo, Instr, ModelInfo, ParamInfo, Reg, Tape, TapeModel, TapeTable};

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
    let tape = compile(&kernels, &eom.arena);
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

/// Flattens every kernel into one tape.
pub fn compile(kernels: &KernelSet, arena: &Arena) -> Tape {
    let n_params = kernels.n_params as u32;
    let n_coords = kernels.n as u32;
    let first_const = n_params + 2 * n_coords + 1;
    let mut consts = Consts { first: first_const, values: Vec::new(), index: HashMap::new() };
    // Constant registers are only known after all kernels are flattened, so blocks are first
    // built with constant numbers in a separate space, then relocated.
    let table_ids = kernels.tables();
    let table_index: HashMap<TableId, u32> = table_ids.iter().enumerate().map(|(i, &t)| (t, i as u32)).collect();
    let mut raw_blocks = Vec::new();
    let mut peak = 0u32;
    {
        let mut f = Flattener {
            n_params,
            n_coords,
            consts: &mut consts,
            table_index: &table_index,
            instrs: Vec::new(),
            free: Vec::new(),
            next: 0,
            temp_regs: Vec::new(),
            temp_uses: Vec::new(),
        };
        for (k, e) in kernels.prologue.iter().enumerate() {
            let r = f.expr(e);
            f.instrs.push(Instr::Store { buf: 0, idx: k as u32, src: r.reg });
            f.release(r);
        }
        peak = peak.max(f.next);
        raw_blocks.push(f.instrs);
    }
    for k in kernels.all() {
        let mut f = Flattener {
            n_params,
            n_coords,
            consts: &mut consts,
            table_index: &table_index,
            instrs: Vec::new(),
            free: Vec::new(),
            next: 0,
            temp_regs: Vec::new(),
            temp_uses: vec![0; k.lowered.temps.len()],
        };
        for e in k.lowered.temps.iter().chain(k.lowered.outputs.iter().map(|o| &o.value)) {
            count_temp_uses(e, &mut f.temp_uses);
        }
        for e in &k.lowered.temps {
            let r = f.expr(e);
            f.temp_regs.push(r);
        }
        for o in &k.lowered.outputs {
            let r = f.expr(&o.value);
            f.instrs.push(Instr::Store { buf: o.buf, idx: o.idx, src: r.reg });
            f.release(r);
        }
        peak = peak.max(f.next);
        raw_blocks.push(f.instrs);
    }
    // Relocate: prologue values (tagged by CACHED) move behind the constants, temporaries
    // (numbered from 0 in the raw blocks, tagged by TEMP) behind those.
    let n_cached = kernels.prologue.len() as u32;
    let first_cached = first_const + consts.values.len() as u32;
    let first_temp = first_cached + n_cached;
    let reloc = |r: Reg| {
        if r & TEMP != 0 {
            first_temp + (r & !TEMP)
        } else if r & CACHED != 0 {
            first_cached + (r & !CACHED)
        } else {
            r
        }
    };
    let mut blocks = raw_blocks.into_iter().map(|instrs| Block {
        instrs: instrs
            .into_iter()
            .map(|i| {
                use Instr::*;
                match i {
                    Add(d, a, b) => Add(reloc(d), reloc(a), reloc(b)),
                    Sub(d, a, b) => Sub(reloc(d), reloc(a), reloc(b)),
                    Mul(d, a, b) => Mul(reloc(d), reloc(a), reloc(b)),
                    Div(d, a, b) => Div(reloc(d), reloc(a), reloc(b)),
                    Powf(d, a, b) => Powf(reloc(d), reloc(a), reloc(b)),
                    Neg(d, a) => Neg(reloc(d), reloc(a)),
                    Powi(d, a, k) => Powi(reloc(d), reloc(a), k),
                    Sqrt(d, a) => Sqrt(reloc(d), reloc(a)),
                    Sin(d, a) => Sin(reloc(d), reloc(a)),
                    Cos(d, a) => Cos(reloc(d), reloc(a)),
                    Tan(d, a) => Tan(reloc(d), reloc(a)),
                    Exp(d, a) => Exp(reloc(d), reloc(a)),
                    Ln(d, a) => Ln(reloc(d), reloc(a)),
                    Abs(d, a) => Abs(reloc(d), reloc(a)),
                    Sign(d, a) => Sign(reloc(d), reloc(a)),
                    Tanh(d, a) => Tanh(reloc(d), reloc(a)),
                    Atan(d, a) => Atan(reloc(d), reloc(a)),
                    Relu(d, a) => Relu(reloc(d), reloc(a)),
                    Heaviside(d, a) => Heaviside(reloc(d), reloc(a)),
                    Table(d, a, t) => Table(reloc(d), reloc(a), t),
                    Store { buf, idx, src } => Store { buf, idx, src: reloc(src) },
                }
            })
            .collect(),
    });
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
    Tape {
        n_params,
        n_coords,
        consts: consts.values,
        n_cached,
        prologue,
        n_regs: first_temp + peak,
        tables,
        mass,
        forcing,
        linear,
        dparam,
    }
}

/// Tag of a temporary register before relocation.
const TEMP: Reg = 1 << 31;
/// Tag of a prologue register before relocation.
const CACHED: Reg = 1 << 30;

struct Consts {
    first: Reg,
    values: Vec<f64>,
    index: HashMap<u64, Reg>,
}

impl Consts {
    fn reg(&mut self, v: f64) -> Reg {
        let first = self.first;
        let values = &mut self.values;
        *self.index.entry(v.to_bits()).or_insert_with(|| {
            values.push(v);
            first + values.len() as u32 - 1
        })
    }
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
    n_params: u32,
    n_coords: u32,
    consts: &'a mut Consts,
    table_index: &'a HashMap<TableId, u32>,
    instrs: Vec<Instr>,
    /// Free scratch registers (raw numbering), reused last-freed first.
    free: Vec<Reg>,
    /// Scratch registers ever allocated.
    next: u32,
    temp_regs: Vec<Val>,
    /// Remaining reads of each temporary.
    temp_uses: Vec<u32>,
}

fn count_temp_uses(e: &LExpr, uses: &mut [u32]) {
    match e {
        LExpr::Temp(k) => uses[*k] += 1,
        LExpr::Input(_) | LExpr::Num(_) | LExpr::Cached(_) => {}
        LExpr::Add(a, b) | LExpr::Sub(a, b) | LExpr::Mul(a, b) | LExpr::Div(a, b) | LExpr::Powf(a, b) => {
            count_temp_uses(a, uses);
            count_temp_uses(b, uses);
        }
        LExpr::Neg(a) | LExpr::Powi(a, _) | LExpr::Sqrt(a) | LExpr::Call(_, a) | LExpr::Table(_, a) => {
            count_temp_uses(a, uses)
        }
    }
}

impl Flattener<'_> {
    fn alloc(&mut self) -> Reg {
        self.free.pop().unwrap_or_else(|| {
            self.next += 1;
            TEMP | (self.next - 1)
        })
    }

    /// Called once per read of `v`.
    fn release(&mut self, v: Val) {
        if let Some(k) = v.temp {
            self.temp_uses[k] -= 1;
            if self.temp_uses[k] == 0 {
                self.free.push(v.reg);
            }
        } else if v.scratch {
            self.free.push(v.reg);
        }
    }

    fn input(&self, s: Slot) -> Reg {
        match s {
            Slot::Param(i) => i as Reg,
            Slot::Q(i) => self.n_params + i as Reg,
            Slot::Qd(i) => self.n_params + self.n_coords + i as Reg,
            Slot::Time => self.n_params + 2 * self.n_coords,
        }
    }

    fn unary(&mut self, a: &LExpr, op: impl Fn(Reg, Reg) -> Instr) -> Val {
        let a = self.expr(a);
        self.release(a);
        let d = self.alloc();
        self.instrs.push(op(d, a.reg));
        Val { reg: d, scratch: true, temp: None }
    }

    fn binary(&mut self, a: &LExpr, b: &LExpr, op: impl Fn(Reg, Reg, Reg) -> Instr) -> Val {
        let a = self.expr(a);
        let b = self.expr(b);
        self.release(a);
        self.release(b);
        let d = self.alloc();
        self.instrs.push(op(d, a.reg, b.reg));
        Val { reg: d, scratch: true, temp: None }
    }

    /// Emits the instructions computing `e`; the caller releases the result once read.
    /// A temporary's definition is returned as a value that holds the temporary.
    fn expr(&mut self, e: &LExpr) -> Val {
        match e {
            LExpr::Input(s) => Val { reg: self.input(*s), scratch: false, temp: None },
            LExpr::Num(v) => Val { reg: self.consts.reg(*v), scratch: false, temp: None },
            LExpr::Cached(k) => Val { reg: CACHED | *k as Reg, scratch: false, temp: None },
            LExpr::Temp(k) => {
                let v = self.temp_regs[*k];
                Val { temp: Some(*k), ..v }
            }
            LExpr::Add(a, b) => self.binary(a, b, Instr::Add),
            LExpr::Sub(a, b) => self.binary(a, b, Instr::Sub),
            LExpr::Mul(a, b) => self.binary(a, b, Instr::Mul),
            LExpr::Div(a, b) => self.binary(a, b, Instr::Div),
            LExpr::Powf(a, b) => self.binary(a, b, Instr::Powf),
            LExpr::Neg(a) => self.unary(a, Instr::Neg),
            LExpr::Powi(a, k) => {
                let k = *k;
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
