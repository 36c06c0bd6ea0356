//! The interpreted tape: the derived equations as a compact instruction list over a register
//! file, evaluated without allocation. The CLI runs models through it, so no Rust compile step
//! is needed; [`TapeModel`] implements the same traits as generated code
//! ([`Model`], [`SecondOrder`], [`Linear`]) and gives the same numbers: the tape compiler
//! (`rail_codegen::tape_compile`) and the Rust emitter lower one schedule, operation for
//! operation.
//!
//! Register file layout (all `f64`):
//! `[params (n_params) | q (n) | q̇ (n) | t | constants | prologue values | temporaries]`.
//! Inputs are loaded before each evaluation; constants are written once when the scratch is
//! made; the prologue block writes the prologue values (the parameter-only subexpressions of
//! the mass and forcing blocks) and runs when the parameters change ([`Tape::run_prologue`]);
//! other instructions write temporaries only. After [`Tape::check`] holds: every register an
//! instruction reads is an input of its block or a constant or a prologue value (mass and
//! forcing only; in the prologue only after its store) or was written earlier in the same
//! block, every write is a temporary, the prologue stores every prologue value, and every
//! store is inside its output buffer — so a checked tape (also one read back from JSON)
//! evaluates without panicking.
//!
//! Speed: registers are `u16` and the register file is an array of [`MAX_REGS`] values, so
//! every register index is in bounds by its type and the interpreter checks none; an
//! instruction is 12 bytes; fused instructions (`(a·b)·c`, `a·b ± c`, `c − a·b`, `−(a·b)`,
//! `(a ± b) ± c`, `a·b ± c·d`) perform the same roundings as the separate ones, in the same
//! order, so the tape still does exactly the generated code's operations with fewer
//! dispatches. The interpreter dispatches once per run of instructions of one kind
//! ([`Instr::kind`]) and runs the rest of the run in a loop of that kind's own; the tape
//! compiler orders each block by dependency level and, within a level, by kind
//! (`rail_codegen::tape_schedule`), so that runs are long: the car's forcing is 1608
//! instructions in 162 runs (1154 in the order of the expressions).

use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::elementary;
use crate::model::{Linear, MassStructure, Model, SecondOrder};

/// A register index: every value of the type indexes the register file ([`MAX_REGS`]).
pub type Reg = u16;

/// Length of a register file: one entry per [`Reg`] value.
pub const MAX_REGS: usize = 1 << 16;

/// A register file ([`Tape::scratch`]).
pub type Registers = Box<[f64; MAX_REGS]>;

/// The version of the instruction set and of the JSON layout; [`Tape::check`] refuses others.
/// 2: `u16` registers, fused multiplications.
pub const TAPE_FORMAT: u32 = 3;

/// One instruction. `dst` is always the first field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Instr {
    Add(Reg, Reg, Reg),
    Sub(Reg, Reg, Reg),
    Mul(Reg, Reg, Reg),
    Div(Reg, Reg, Reg),
    /// `dst = (a·b)·c`.
    Mul3(Reg, Reg, Reg, Reg),
    /// `dst = a·b + c`.
    MulAdd(Reg, Reg, Reg, Reg),
    /// `dst = a·b − c`.
    MulSub(Reg, Reg, Reg, Reg),
    /// `dst = c − a·b`.
    SubMul(Reg, Reg, Reg, Reg),
    /// `dst = −(a·b)`.
    NegMul(Reg, Reg, Reg),
    /// `dst = a·b + c·d`: the sums of products that fill linearised mechanics.
    MulMulAdd(Reg, Reg, Reg, Reg, Reg),
    /// `dst = a·b − c·d`.
    MulMulSub(Reg, Reg, Reg, Reg, Reg),
    /// `dst = (a + b) + c`.
    AddAdd(Reg, Reg, Reg, Reg),
    /// `dst = (a + b) − c`.
    AddSub(Reg, Reg, Reg, Reg),
    /// `dst = (a − b) + c`.
    SubAdd(Reg, Reg, Reg, Reg),
    /// `dst = (a − b) − c`.
    SubSub(Reg, Reg, Reg, Reg),
    Neg(Reg, Reg),
    /// `dst = a.powi(k)`.
    Powi(Reg, Reg, i16),
    /// `dst = a.powf(b)`.
    Powf(Reg, Reg, Reg),
    Sqrt(Reg, Reg),
    Sin(Reg, Reg),
    Cos(Reg, Reg),
    Tan(Reg, Reg),
    Exp(Reg, Reg),
    Ln(Reg, Reg),
    Abs(Reg, Reg),
    /// sign(a): −1, 0 or 1 ([`elementary::sign`]).
    Sign(Reg, Reg),
    Tanh(Reg, Reg),
    Atan(Reg, Reg),
    /// [`elementary::relu`].
    Relu(Reg, Reg),
    /// [`elementary::heaviside`].
    Heaviside(Reg, Reg),
    /// `dst = tables[t](a)`.
    Table(Reg, Reg, u16),
    /// `bufs[buf][idx] = src`: writes one output entry (in the prologue: prologue value `idx`).
    Store {
        buf: u8,
        idx: u16,
        src: Reg,
    },
}

impl Instr {
    /// The register written, if any.
    pub fn dst(&self) -> Option<Reg> {
        use Instr::*;
        match *self {
            Add(d, ..) | Sub(d, ..) | Mul(d, ..) | Div(d, ..) | Powf(d, ..) | NegMul(d, ..) => Some(d),
            Mul3(d, ..) | MulAdd(d, ..) | MulSub(d, ..) | SubMul(d, ..) => Some(d),
            MulMulAdd(d, ..) | MulMulSub(d, ..) => Some(d),
            AddAdd(d, ..) | AddSub(d, ..) | SubAdd(d, ..) | SubSub(d, ..) => Some(d),
            Neg(d, _)
            | Powi(d, _, _)
            | Sqrt(d, _)
            | Sin(d, _)
            | Cos(d, _)
            | Tan(d, _)
            | Exp(d, _)
            | Ln(d, _)
            | Abs(d, _)
            | Sign(d, _)
            | Tanh(d, _)
            | Atan(d, _)
            | Relu(d, _)
            | Heaviside(d, _)
            | Table(d, _, _) => Some(d),
            Store { .. } => None,
        }
    }
    /// The registers read (at most four), left to right, the empty slots last.
    pub fn reads(&self) -> [Option<Reg>; 4] {
        use Instr::*;
        match *self {
            MulMulAdd(_, a, b, c, d) | MulMulSub(_, a, b, c, d) => [Some(a), Some(b), Some(c), Some(d)],
            Mul3(_, a, b, c)
            | MulAdd(_, a, b, c)
            | MulSub(_, a, b, c)
            | SubMul(_, a, b, c)
            | AddAdd(_, a, b, c)
            | AddSub(_, a, b, c)
            | SubAdd(_, a, b, c)
            | SubSub(_, a, b, c) => [Some(a), Some(b), Some(c), None],
            Add(_, a, b) | Sub(_, a, b) | Mul(_, a, b) | Div(_, a, b) | Powf(_, a, b) | NegMul(_, a, b) => {
                [Some(a), Some(b), None, None]
            }
            Neg(_, a)
            | Powi(_, a, _)
            | Sqrt(_, a)
            | Sin(_, a)
            | Cos(_, a)
            | Tan(_, a)
            | Exp(_, a)
            | Ln(_, a)
            | Abs(_, a)
            | Sign(_, a)
            | Tanh(_, a)
            | Atan(_, a)
            | Relu(_, a)
            | Heaviside(_, a)
            | Table(_, a, _) => [Some(a), None, None, None],
            Store { src, .. } => [Some(src), None, None, None],
        }
    }

    /// The same instruction with its registers renamed: `read` maps each one read, left to
    /// right as [`Instr::reads`] lists them, then `write` the one written.
    pub fn rename(self, write: impl FnOnce(Reg) -> Reg, mut read: impl FnMut(Reg) -> Reg) -> Instr {
        let [a, b, c, e] = self.reads().map(|r| r.map_or(0, &mut read));
        let d = self.dst().map_or(0, write);
        use Instr::*;
        match self {
            Add(..) => Add(d, a, b),
            Sub(..) => Sub(d, a, b),
            Mul(..) => Mul(d, a, b),
            Div(..) => Div(d, a, b),
            Mul3(..) => Mul3(d, a, b, c),
            MulAdd(..) => MulAdd(d, a, b, c),
            MulSub(..) => MulSub(d, a, b, c),
            SubMul(..) => SubMul(d, a, b, c),
            NegMul(..) => NegMul(d, a, b),
            MulMulAdd(..) => MulMulAdd(d, a, b, c, e),
            MulMulSub(..) => MulMulSub(d, a, b, c, e),
            AddAdd(..) => AddAdd(d, a, b, c),
            AddSub(..) => AddSub(d, a, b, c),
            SubAdd(..) => SubAdd(d, a, b, c),
            SubSub(..) => SubSub(d, a, b, c),
            Neg(..) => Neg(d, a),
            Powi(_, _, k) => Powi(d, a, k),
            Powf(..) => Powf(d, a, b),
            Sqrt(..) => Sqrt(d, a),
            Sin(..) => Sin(d, a),
            Cos(..) => Cos(d, a),
            Tan(..) => Tan(d, a),
            Exp(..) => Exp(d, a),
            Ln(..) => Ln(d, a),
            Abs(..) => Abs(d, a),
            Sign(..) => Sign(d, a),
            Tanh(..) => Tanh(d, a),
            Atan(..) => Atan(d, a),
            Relu(..) => Relu(d, a),
            Heaviside(..) => Heaviside(d, a),
            Table(_, _, t) => Table(d, a, t),
            Store { buf, idx, .. } => Store { buf, idx, src: a },
        }
    }

    /// Which kind of instruction (variant) this is, numbered in declaration order: the
    /// interpreter runs consecutive instructions of one kind in one loop.
    pub fn kind(&self) -> u8 {
        use Instr::*;
        match self {
            Add(..) => 0,
            Sub(..) => 1,
            Mul(..) => 2,
            Div(..) => 3,
            Mul3(..) => 4,
            MulAdd(..) => 5,
            MulSub(..) => 6,
            SubMul(..) => 7,
            NegMul(..) => 8,
            MulMulAdd(..) => 9,
            MulMulSub(..) => 10,
            AddAdd(..) => 11,
            AddSub(..) => 12,
            SubAdd(..) => 13,
            SubSub(..) => 14,
            Neg(..) => 15,
            Powi(..) => 16,
            Powf(..) => 17,
            Sqrt(..) => 18,
            Sin(..) => 19,
            Cos(..) => 20,
            Tan(..) => 21,
            Exp(..) => 22,
            Ln(..) => 23,
            Abs(..) => 24,
            Sign(..) => 25,
            Tanh(..) => 26,
            Atan(..) => 27,
            Relu(..) => 28,
            Heaviside(..) => 29,
            Table(..) => 30,
            Store { .. } => 31,
        }
    }
}

/// The instructions of one kernel (mass, forcing, linear, or one parameter derivative).
/// The block stores the nonzero entries; the entries it does not store are zero after it runs
/// (the buffers are zeroed first unless the block stores every entry).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub instrs: Vec<Instr>,
}

/// Which inputs a block may read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reads {
    /// params, q, t (the mass matrix).
    NoVelocity,
    /// params, q, q̇, t (the forcing).
    All,
    /// params only (the linear matrices about the undisturbed motion).
    ParamsOnly,
    /// params, and the prologue values it has stored (the prologue).
    Prologue,
}

/// A compiled model: instruction blocks over one register file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tape {
    /// [`TAPE_FORMAT`] of the writer (absent in JSON before format 2: refused by the check).
    #[serde(default)]
    pub format: u32,
    pub n_params: u32,
    pub n_coords: u32,
    /// Values of the constant registers, in order, starting at [`Tape::const_reg`]`(0)`.
    pub consts: Vec<f64>,
    /// Number of prologue values, from [`Tape::cached_reg`]`(0)`.
    #[serde(default)]
    pub n_cached: u32,
    /// Parameter-only values of the mass and forcing blocks into the prologue registers.
    #[serde(default)]
    pub prologue: Block,
    /// Total number of registers.
    pub n_regs: u32,
    /// Tables referenced by [`Instr::Table`].
    pub tables: Vec<TapeTable>,
    /// M(q, t), n × n row-major, into buffer 0.
    pub mass: Block,
    /// h(q, q̇, t), n, into buffer 0.
    pub forcing: Block,
    /// M, B, C about the undisturbed motion into buffers 0, 1, 2 (n × n each).
    pub linear: Block,
    /// ∂M/∂p, ∂B/∂p, ∂C/∂p for every parameter p, into buffers 0, 1, 2.
    pub dparam: Vec<Block>,
}

/// Why a tape was rejected by [`Tape::check`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TapeError(pub String);

impl std::fmt::Display for TapeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid tape: {}", self.0)
    }
}
impl std::error::Error for TapeError {}

impl Tape {
    // The layout as register numbers in `u64`, so that no sizes read from JSON overflow;
    // [`Tape::check`] holds them below [`MAX_REGS`].
    pub fn param_reg(&self, i: usize) -> u64 {
        i as u64
    }
    pub fn q_reg(&self, i: usize) -> u64 {
        u64::from(self.n_params) + i as u64
    }
    pub fn qd_reg(&self, i: usize) -> u64 {
        u64::from(self.n_params) + u64::from(self.n_coords) + i as u64
    }
    pub fn time_reg(&self) -> u64 {
        u64::from(self.n_params) + 2 * u64::from(self.n_coords)
    }
    pub fn const_reg(&self, k: usize) -> u64 {
        self.time_reg() + 1 + k as u64
    }
    /// Register of prologue value k.
    pub fn cached_reg(&self, k: usize) -> u64 {
        self.const_reg(self.consts.len()) + k as u64
    }
    /// The first temporary register.
    pub fn first_temp(&self) -> u64 {
        self.cached_reg(self.n_cached as usize)
    }
    /// Number of instructions over all blocks.
    pub fn len(&self) -> usize {
        self.blocks().map(|(_, b, _)| b.instrs.len()).sum()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn blocks(&self) -> impl Iterator<Item = (String, &Block, Reads)> {
        [
            ("prologue".to_string(), &self.prologue, Reads::Prologue),
            ("mass".to_string(), &self.mass, Reads::NoVelocity),
            ("forcing".to_string(), &self.forcing, Reads::All),
        ]
        .into_iter()
        .chain(std::iter::once(("linear".to_string(), &self.linear, Reads::ParamsOnly)))
        .chain(self.dparam.iter().enumerate().map(|(p, b)| (format!("parameter derivative {p}"), b, Reads::ParamsOnly)))
    }

    /// Checks the invariants in the module doc, so that evaluation cannot index out of bounds
    /// or read a register no instruction of the block has written.
    pub fn check(&self) -> Result<(), TapeError> {
        let err = |s: String| Err(TapeError(s));
        if self.format != TAPE_FORMAT {
            return err(format!("tape format {}, this rail reads format {TAPE_FORMAT}", self.format));
        }
        if self.n_regs as usize > MAX_REGS {
            return err(format!("{} registers, at most {MAX_REGS}", self.n_regs));
        }
        if self.dparam.len() != self.n_params as usize {
            return err(format!("{} parameter-derivative blocks for {} parameters", self.dparam.len(), self.n_params));
        }
        if self.first_temp() > u64::from(self.n_regs) {
            return err(format!("{} registers, but inputs and constants need {}", self.n_regs, self.first_temp()));
        }
        for (k, t) in self.tables.iter().enumerate() {
            let min = if t.linear { 2 } else { 1 };
            if t.xs.len() != t.ys.len() || t.xs.len() < min {
                return err(format!("table {k} has {} breakpoints and {} values", t.xs.len(), t.ys.len()));
            }
        }
        let n = self.n_coords as usize;
        for (name, block, reads) in self.blocks() {
            let (n_bufs, buf_len) = match reads {
                Reads::NoVelocity => (1, n * n),
                Reads::All => (1, n),
                Reads::ParamsOnly => (3, n * n),
                Reads::Prologue => (1, self.n_cached as usize),
            };
            let input_end = match reads {
                Reads::ParamsOnly | Reads::Prologue => u64::from(self.n_params),
                _ => self.time_reg() + 1,
            };
            let first_cached = self.cached_reg(0);
            let mut written = vec![false; self.n_regs as usize];
            for (k, ins) in block.instrs.iter().enumerate() {
                for r in ins.reads().into_iter().flatten() {
                    let r = u64::from(r);
                    let ok = if r < self.time_reg() + 1 {
                        r < input_end && !(reads == Reads::NoVelocity && r >= self.qd_reg(0) && r < self.time_reg())
                    } else if r < first_cached {
                        true
                    } else if r < self.first_temp() {
                        match reads {
                            Reads::NoVelocity | Reads::All => true,
                            Reads::Prologue => written[r as usize],
                            Reads::ParamsOnly => false,
                        }
                    } else {
                        r < u64::from(self.n_regs) && written[r as usize]
                    };
                    if !ok {
                        return err(format!("{name} block, instruction {k}: reads register {r} it may not read"));
                    }
                }
                if let Some(d) = ins.dst() {
                    if u64::from(d) < self.first_temp() || d as u32 >= self.n_regs {
                        return err(format!("{name} block, instruction {k}: writes register {d}, not a temporary"));
                    }
                    written[d as usize] = true;
                }
                if let Instr::Table(_, _, t) = *ins
                    && usize::from(t) >= self.tables.len()
                {
                    return err(format!("{name} block, instruction {k}: no table {t}"));
                }
                if let Instr::Store { buf, idx, .. } = *ins {
                    if buf as usize >= n_bufs || usize::from(idx) >= buf_len {
                        return err(format!("{name} block, instruction {k}: stores outside the output ({buf}, {idx})"));
                    }
                    if reads == Reads::Prologue {
                        written[(first_cached + u64::from(idx)) as usize] = true;
                    }
                }
            }
            if reads == Reads::Prologue
                && let Some(k) = (0..self.n_cached as usize).find(|&k| !written[self.cached_reg(k) as usize])
            {
                return err(format!("the prologue does not store prologue value {k}"));
            }
        }
        Ok(())
    }

    /// What the mass block guarantees: constant if it reads no coordinate, velocity or time
    /// register (parameters, constants and prologue values only), diagonal if it stores only
    /// entries (i, i).
    pub fn mass_structure(&self) -> MassStructure {
        let state = self.q_reg(0)..=self.time_reg();
        let constant =
            self.mass.instrs.iter().all(|i| i.reads().into_iter().flatten().all(|r| !state.contains(&u64::from(r))));
        let n1 = u64::from(self.n_coords) + 1;
        let diagonal =
            self.mass.instrs.iter().all(|i| !matches!(*i, Instr::Store { idx, .. } if u64::from(idx) % n1 != 0));
        MassStructure::new(constant, diagonal)
    }

    /// A register file for this tape, with the constants in place (for a checked tape; one
    /// whose constants would not fit gets none).
    pub fn scratch(&self) -> Registers {
        let mut regs: Registers = vec![0.0; MAX_REGS].into_boxed_slice().try_into().unwrap_or_else(|_| {
            unreachable!("a boxed slice of MAX_REGS values converts to the array of MAX_REGS values")
        });
        let c0 = self.const_reg(0) as usize;
        if let Some(dst) = regs.get_mut(c0..c0 + self.consts.len()) {
            dst.copy_from_slice(&self.consts);
        }
        regs
    }

    fn load(&self, regs: &mut [f64; MAX_REGS], params: &[f64], q: &[f64], qd: Option<&[f64]>, t: f64) {
        regs[..self.n_params as usize].copy_from_slice(params);
        self.load_state(regs, q, qd, t);
    }

    /// Loads the state only: the parameters are in place already ([`TapeModel`] keeps them so).
    fn load_state(&self, regs: &mut [f64; MAX_REGS], q: &[f64], qd: Option<&[f64]>, t: f64) {
        let np = self.n_params as usize;
        let n = self.n_coords as usize;
        regs[np..np + n].copy_from_slice(q);
        if let Some(qd) = qd {
            regs[np + n..np + 2 * n].copy_from_slice(qd);
        }
        regs[np + 2 * n] = t;
    }

    /// Runs one block into zeroed output buffers.
    fn run(&self, block: &Block, regs: &mut [f64; MAX_REGS], bufs: &mut [&mut [f64]]) {
        self.run_into(block, regs, bufs, true);
    }

    /// Runs one block; the output buffers are zeroed first if `zero` (needed unless the block
    /// stores every entry, [`stores_every_entry`]).
    fn run_into(&self, block: &Block, regs: &mut [f64; MAX_REGS], bufs: &mut [&mut [f64]], zero: bool) {
        if zero {
            for b in bufs.iter_mut() {
                b.fill(0.0);
            }
        }
        exec(&block.instrs, &self.tables, regs, |_, buf, idx, x| bufs[usize::from(buf)][usize::from(idx)] = x);
    }

    /// Loads the parameters and runs the prologue, which fills the prologue registers that the
    /// mass and forcing blocks read. Needed once per register file and parameter change.
    pub fn run_prologue(&self, regs: &mut [f64; MAX_REGS], params: &[f64]) {
        let np = self.n_params as usize;
        regs[..np].copy_from_slice(params);
        let c0 = self.cached_reg(0) as usize;
        // The prologue's stores go to the cached registers, not to an output buffer.
        exec(&self.prologue.instrs, &self.tables, regs, |regs, _, idx, x| regs[c0 + usize::from(idx)] = x);
    }

    /// M(q, t) into `m` (n × n row-major). `regs` from [`Tape::scratch`], prepared by
    /// [`Tape::run_prologue`] for the same `params`.
    pub fn mass_into(&self, regs: &mut [f64; MAX_REGS], params: &[f64], t: f64, q: &[f64], m: &mut [f64]) {
        self.load(regs, params, q, None, t);
        self.run(&self.mass, regs, &mut [m]);
    }
    /// h(q, q̇, t) into `h`; `regs` as for [`Tape::mass_into`].
    pub fn forcing_into(
        &self,
        regs: &mut [f64; MAX_REGS],
        params: &[f64],
        t: f64,
        q: &[f64],
        qd: &[f64],
        h: &mut [f64],
    ) {
        self.load(regs, params, q, Some(qd), t);
        self.run(&self.forcing, regs, &mut [h]);
    }
    /// M, B, C about the undisturbed motion.
    pub fn linear_into(&self, regs: &mut [f64; MAX_REGS], params: &[f64], m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
        let np = self.n_params as usize;
        regs[..np].copy_from_slice(params);
        self.run(&self.linear, regs, &mut [m, b, c]);
    }
    /// ∂M/∂p, ∂B/∂p, ∂C/∂p.
    pub fn linear_param_derivative_into(
        &self,
        regs: &mut [f64; MAX_REGS],
        params: &[f64],
        p: usize,
        dm: &mut [f64],
        db: &mut [f64],
        dc: &mut [f64],
    ) {
        let np = self.n_params as usize;
        regs[..np].copy_from_slice(params);
        self.run(&self.dparam[p], regs, &mut [dm, db, dc]);
    }
}

/// The interpreter: one `match` per run of instructions of one kind. Each arm does the first
/// instruction, then every following instruction of its kind in a loop of its own, so a run
/// costs one indirect jump and one mispredicted loop exit rather than one indirect jump per
/// instruction (the tape compiler orders a block for long runs, `rail_codegen::tape_schedule`).
/// `store(regs, buf, idx, value)` carries out a `Store`. No allocation; every register index is
/// in bounds by its type.
#[inline(always)]
fn exec(
    instrs: &[Instr],
    tables: &[TapeTable],
    regs: &mut [f64; MAX_REGS],
    mut store: impl FnMut(&mut [f64; MAX_REGS], u8, u16, f64),
) {
    let r = usize::from;
    let mut rest = instrs;
    macro_rules! runs {
        ($ins:expr; $($v:ident ( $($f:ident),* ) => $body:expr,)*) => {
            match $ins {
                $(Instr::$v($($f),*) => {
                    $body;
                    while let &[Instr::$v($($f),*), ref tail @ ..] = rest {
                        $body;
                        rest = tail;
                    }
                })*
                Instr::Store { buf, idx, src } => {
                    store(regs, buf, idx, regs[r(src)]);
                    while let &[Instr::Store { buf, idx, src }, ref tail @ ..] = rest {
                        store(regs, buf, idx, regs[r(src)]);
                        rest = tail;
                    }
                }
            }
        };
    }
    while let &[ins, ref tail @ ..] = rest {
        rest = tail;
        runs!(ins;
            Add(d, a, b) => regs[r(d)] = regs[r(a)] + regs[r(b)],
            Sub(d, a, b) => regs[r(d)] = regs[r(a)] - regs[r(b)],
            Mul(d, a, b) => regs[r(d)] = regs[r(a)] * regs[r(b)],
            Mul3(d, a, b, c) => regs[r(d)] = regs[r(a)] * regs[r(b)] * regs[r(c)],
            MulAdd(d, a, b, c) => regs[r(d)] = regs[r(a)] * regs[r(b)] + regs[r(c)],
            MulSub(d, a, b, c) => regs[r(d)] = regs[r(a)] * regs[r(b)] - regs[r(c)],
            SubMul(d, a, b, c) => regs[r(d)] = regs[r(c)] - regs[r(a)] * regs[r(b)],
            NegMul(d, a, b) => regs[r(d)] = -(regs[r(a)] * regs[r(b)]),
            MulMulAdd(d, a, b, c, e) => regs[r(d)] = regs[r(a)] * regs[r(b)] + regs[r(c)] * regs[r(e)],
            MulMulSub(d, a, b, c, e) => regs[r(d)] = regs[r(a)] * regs[r(b)] - regs[r(c)] * regs[r(e)],
            AddAdd(d, a, b, c) => regs[r(d)] = regs[r(a)] + regs[r(b)] + regs[r(c)],
            AddSub(d, a, b, c) => regs[r(d)] = regs[r(a)] + regs[r(b)] - regs[r(c)],
            SubAdd(d, a, b, c) => regs[r(d)] = regs[r(a)] - regs[r(b)] + regs[r(c)],
            SubSub(d, a, b, c) => regs[r(d)] = regs[r(a)] - regs[r(b)] - regs[r(c)],
            Neg(d, a) => regs[r(d)] = -regs[r(a)],
            Div(d, a, b) => regs[r(d)] = regs[r(a)] / regs[r(b)],
            Powi(d, a, k) => regs[r(d)] = regs[r(a)].powi(i32::from(k)),
            Powf(d, a, b) => regs[r(d)] = regs[r(a)].powf(regs[r(b)]),
            Sqrt(d, a) => regs[r(d)] = regs[r(a)].sqrt(),
            Sin(d, a) => regs[r(d)] = regs[r(a)].sin(),
            Cos(d, a) => regs[r(d)] = regs[r(a)].cos(),
            Tan(d, a) => regs[r(d)] = regs[r(a)].tan(),
            Exp(d, a) => regs[r(d)] = regs[r(a)].exp(),
            Ln(d, a) => regs[r(d)] = regs[r(a)].ln(),
            Abs(d, a) => regs[r(d)] = regs[r(a)].abs(),
            Sign(d, a) => regs[r(d)] = elementary::sign(regs[r(a)]),
            Tanh(d, a) => regs[r(d)] = regs[r(a)].tanh(),
            Atan(d, a) => regs[r(d)] = regs[r(a)].atan(),
            Relu(d, a) => regs[r(d)] = elementary::relu(regs[r(a)]),
            Heaviside(d, a) => regs[r(d)] = elementary::heaviside(regs[r(a)]),
            Table(d, a, t) => regs[r(d)] = tables[usize::from(t)].eval(regs[r(a)]),
        );
    }
}

/// A tabulated function (see [`elementary::table_linear`], [`elementary::table_step`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TapeTable {
    /// Piecewise linear (true) or piecewise constant (false).
    pub linear: bool,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
}

impl TapeTable {
    pub fn eval(&self, x: f64) -> f64 {
        if self.linear {
            elementary::table_linear(&self.xs, &self.ys, x)
        } else {
            elementary::table_step(&self.xs, &self.ys, x)
        }
    }
}

/// Names and units of a model's coordinates and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    pub name: String,
    pub title: String,
    pub coords: Vec<CoordInfo>,
    pub params: Vec<ParamInfo>,
    /// Index of the forward-speed parameter.
    pub speed: Option<usize>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoordInfo {
    pub name: String,
    /// `m` or `rad`.
    pub unit: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamInfo {
    pub name: String,
    /// SI unit, e.g. `kg/s^2`.
    pub unit: String,
    /// Default value from the model file, SI.
    pub default: f64,
    /// Optimisation bounds, SI.
    pub bounds: Option<(f64, f64)>,
}

/// A model evaluated through a [`Tape`]: the interpreted counterpart of a generated model.
///
/// The register file sits behind a `Mutex` so the model is `Sync` (the lock is uncontended
/// in normal use; give each thread its own clone for parallel sweeps).
#[derive(Debug)]
pub struct TapeModel {
    info: ModelInfo,
    tape: Tape,
    params: Vec<f64>,
    /// The register file, its prologue values for `params` (kept so by every change).
    regs: Mutex<Registers>,
    mass_structure: MassStructure,
    /// Whether the mass and the forcing block store every entry of their output, so that
    /// the buffer needs no zeroing before (the forcing nearly always: every hᵢ is nonzero).
    dense: [bool; 2],
}

/// Whether `block`, writing one output buffer of length `len`, stores every entry of it.
fn stores_every_entry(block: &Block, len: usize) -> bool {
    let mut stored = vec![false; len];
    for ins in &block.instrs {
        if let Instr::Store { idx, .. } = *ins
            && let Some(s) = stored.get_mut(usize::from(idx))
        {
            *s = true;
        }
    }
    stored.iter().all(|&s| s)
}

impl Clone for TapeModel {
    fn clone(&self) -> TapeModel {
        let mut regs = self.tape.scratch();
        self.tape.run_prologue(&mut regs, &self.params);
        TapeModel {
            info: self.info.clone(),
            tape: self.tape.clone(),
            params: self.params.clone(),
            regs: Mutex::new(regs),
            mass_structure: self.mass_structure,
            dense: self.dense,
        }
    }
}

impl TapeModel {
    /// A model at its default parameter values; checks the tape against the names.
    pub fn new(info: ModelInfo, tape: Tape) -> Result<TapeModel, TapeError> {
        tape.check()?;
        if info.params.len() != tape.n_params as usize || info.coords.len() != tape.n_coords as usize {
            return Err(TapeError(format!(
                "the names give {} parameters and {} coordinates, the tape {} and {}",
                info.params.len(),
                info.coords.len(),
                tape.n_params,
                tape.n_coords
            )));
        }
        if info.speed.is_some_and(|s| s >= info.params.len()) {
            return Err(TapeError("the speed index is not a parameter".to_string()));
        }
        let params: Vec<f64> = info.params.iter().map(|p| p.default).collect();
        let mut regs = tape.scratch();
        tape.run_prologue(&mut regs, &params);
        let mass_structure = tape.mass_structure();
        let n = tape.n_coords as usize;
        let dense = [stores_every_entry(&tape.mass, n * n), stores_every_entry(&tape.forcing, n)];
        Ok(TapeModel { info, tape, params, regs: Mutex::new(regs), mass_structure, dense })
    }
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }
    pub fn tape(&self) -> &Tape {
        &self.tape
    }
    /// Current parameter values, SI, in declaration order.
    pub fn params(&self) -> &[f64] {
        &self.params
    }
    fn regs(&self) -> std::sync::MutexGuard<'_, Registers> {
        // A panic while the lock was held cannot leave the registers inconsistent: every
        // evaluation reloads its inputs.
        self.regs.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Model for TapeModel {
    fn name(&self) -> &str {
        &self.info.name
    }
    fn n_coords(&self) -> usize {
        self.info.coords.len()
    }
    fn coord_name(&self, i: usize) -> &str {
        &self.info.coords[i].name
    }
    fn coord_unit(&self, i: usize) -> &str {
        &self.info.coords[i].unit
    }
    fn n_params(&self) -> usize {
        self.info.params.len()
    }
    fn param_name(&self, i: usize) -> &str {
        &self.info.params[i].name
    }
    fn param_unit(&self, i: usize) -> &str {
        &self.info.params[i].unit
    }
    fn param(&self, i: usize) -> f64 {
        self.params[i]
    }
    fn set_param(&mut self, i: usize, value: f64) {
        self.params[i] = value;
        let regs = self.regs.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        self.tape.run_prologue(regs, &self.params);
    }
    fn speed_index(&self) -> Option<usize> {
        self.info.speed
    }
    fn param_bounds(&self, i: usize) -> Option<(f64, f64)> {
        self.info.params[i].bounds
    }
}

impl SecondOrder for TapeModel {
    // The register file holds `self.params` already (every change runs the prologue, which
    // loads them; nothing else writes parameter registers): only the state is loaded.
    fn mass_into(&self, t: f64, q: &[f64], m: &mut [f64]) {
        let mut guard = self.regs();
        let regs = &mut **guard;
        self.tape.load_state(regs, q, None, t);
        self.tape.run_into(&self.tape.mass, regs, &mut [m], !self.dense[0]);
    }
    fn forcing_into(&self, t: f64, q: &[f64], qd: &[f64], h: &mut [f64]) {
        let mut guard = self.regs();
        let regs = &mut **guard;
        self.tape.load_state(regs, q, Some(qd), t);
        self.tape.run_into(&self.tape.forcing, regs, &mut [h], !self.dense[1]);
    }
    fn mass_structure(&self) -> MassStructure {
        self.mass_structure
    }
}

impl Linear for TapeModel {
    fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
        self.tape.linear_into(&mut self.regs(), &self.params, m, b, c);
    }
    fn linear_param_derivative_into(&self, p: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
        self.tape.linear_param_derivative_into(&mut self.regs(), &self.params, p, dm, db, dc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-coordinate oscillator with an amplitude-dependent mass, by hand:
    /// params (k, c), M = 1 + q², h = −k q − c q̇ + sin t; linear M = 1, B = c, C = k;
    /// ∂/∂k: C = 1, ∂/∂c: B = 1.
    fn oscillator() -> Tape {
        // regs: 0 k, 1 c, 2 q, 3 qd, 4 t, 5 const 1.0, temps from 6.
        use Instr::*;
        Tape {
            format: TAPE_FORMAT,
            n_params: 2,
            n_coords: 1,
            consts: vec![1.0],
            n_cached: 0,
            prologue: Block::default(),
            n_regs: 10,
            tables: Vec::new(),
            mass: Block { instrs: vec![Powi(6, 2, 2), Add(7, 5, 6), Store { buf: 0, idx: 0, src: 7 }] },
            forcing: Block {
                instrs: vec![
                    Mul(6, 0, 2),
                    Neg(6, 6),
                    Mul(7, 1, 3),
                    Sub(6, 6, 7),
                    Sin(8, 4),
                    Add(6, 6, 8),
                    Store { buf: 0, idx: 0, src: 6 },
                ],
            },
            linear: Block {
                instrs: vec![
                    Store { buf: 0, idx: 0, src: 5 },
                    Store { buf: 1, idx: 0, src: 1 },
                    Store { buf: 2, idx: 0, src: 0 },
                ],
            },
            dparam: vec![
                Block { instrs: vec![Store { buf: 2, idx: 0, src: 5 }] },
                Block { instrs: vec![Store { buf: 1, idx: 0, src: 5 }] },
            ],
        }
    }

    fn info() -> ModelInfo {
        let p =
            |name: &str, unit: &str, default| ParamInfo { name: name.into(), unit: unit.into(), default, bounds: None };
        ModelInfo {
            name: "osc".into(),
            title: String::new(),
            coords: vec![CoordInfo { name: "x".into(), unit: "m".into() }],
            params: vec![p("k", "kg/s^2", 4.0), p("c", "kg/s", 0.5)],
            speed: None,
        }
    }

    #[test]
    fn evaluates_the_hand_written_oscillator() {
        let mut model = TapeModel::new(info(), oscillator()).unwrap();
        model.set_param_by_name("k", 3.0).unwrap();
        let (mut m, mut h) = ([0.0], [0.0]);
        model.mass_into(0.0, &[2.0], &mut m);
        // M = 1 + 2² = 5, exact in floating point.
        assert_eq!(m[0], 5.0);
        model.forcing_into(0.5, &[2.0], &[-1.0], &mut h);
        // h = −3·2 − 0.5·(−1) + sin 0.5, the same operations in the same order: bitwise.
        assert_eq!(h[0], -6.0 + 0.5 + 0.5f64.sin());
        let lin = crate::LinearExt::linear(&model);
        assert_eq!((lin.m[(0, 0)], lin.b[(0, 0)], lin.c[(0, 0)]), (1.0, 0.5, 3.0));
        let dk = crate::LinearExt::linear_param_derivative(&model, 0);
        assert_eq!((dk.m[(0, 0)], dk.b[(0, 0)], dk.c[(0, 0)]), (0.0, 0.0, 1.0));
    }

    /// The oscillator with M = 1 and h = k² q, k² a prologue value: registers 0 k, 1 c, 2 q,
    /// 3 q̇, 4 t, 5 the constant 1, 6 the prologue value, temporaries from 7.
    fn with_prologue() -> Tape {
        use Instr::*;
        Tape {
            consts: vec![1.0],
            n_cached: 1,
            prologue: Block { instrs: vec![Mul(7, 0, 0), Store { buf: 0, idx: 0, src: 7 }] },
            n_regs: 9,
            mass: Block { instrs: vec![Store { buf: 0, idx: 0, src: 5 }] },
            forcing: Block { instrs: vec![Mul(7, 6, 2), Store { buf: 0, idx: 0, src: 7 }] },
            ..oscillator()
        }
    }

    #[test]
    fn prologue_values_follow_every_parameter_change() {
        let mut model = TapeModel::new(info(), with_prologue()).unwrap();
        let mut h = [0.0];
        // Default k = 4: h = 16 q, exact.
        model.forcing_into(0.0, &[0.5], &[0.0], &mut h);
        assert_eq!(h[0], 8.0);
        model.set_param_by_name("k", 3.0).unwrap();
        model.forcing_into(0.0, &[0.5], &[0.0], &mut h);
        assert_eq!(h[0], 4.5);
        // A clone has its own register file, prepared for its parameters.
        let copy = model.clone();
        copy.forcing_into(0.0, &[2.0], &[0.0], &mut h);
        assert_eq!(h[0], 18.0);
        // M = 1 reads no state: constant; it stores (0, 0) only: diagonal.
        assert_eq!(model.mass_structure(), MassStructure::ConstantDiagonal);
        assert_eq!(TapeModel::new(info(), oscillator()).unwrap().mass_structure(), MassStructure::Diagonal);
    }

    #[test]
    fn check_rejects_prologue_values_read_out_of_place() {
        // A prologue that does not store its value.
        let mut t = with_prologue();
        t.prologue.instrs.pop();
        assert!(t.check().unwrap_err().0.contains("does not store prologue value 0"));
        // The linear block may not read prologue values (register 6).
        let mut t = with_prologue();
        t.linear.instrs.push(Instr::Store { buf: 0, idx: 0, src: 6 });
        assert!(t.check().unwrap_err().0.contains("linear block"));
        // The prologue reads its value only after storing it.
        let mut t = with_prologue();
        t.prologue.instrs.insert(0, Instr::Neg(8, 6));
        assert!(t.check().unwrap_err().0.contains("prologue block, instruction 0"));
        // Inputs other than parameters are not the prologue's (q is register 2).
        let mut t = with_prologue();
        t.prologue.instrs.insert(0, Instr::Neg(8, 2));
        assert!(t.check().is_err());
        assert!(with_prologue().check().is_ok());
    }

    /// The fused instructions against the separate operations they stand for, bitwise (the
    /// same roundings in the same order), on values whose products round: registers 0 k, 1 c,
    /// 2 q, 3 q̇, 4 t, 5 the constant 1, temporaries from 6.
    #[test]
    fn fused_instructions_round_like_the_separate_operations() {
        use Instr::*;
        let fused = |ins: Instr| Tape {
            n_regs: 8,
            forcing: Block { instrs: vec![ins, Store { buf: 0, idx: 0, src: 6 }] },
            ..oscillator()
        };
        let (k, c, q, qd) = (0.1, 0.7, 1.0 / 3.0, -2.0 / 7.0);
        let cases: [(Instr, f64); 11] = [
            (AddAdd(6, 0, 1, 2), k + c + q),
            (AddSub(6, 0, 1, 2), k + c - q),
            (SubAdd(6, 0, 1, 2), k - c + q),
            (SubSub(6, 0, 1, 2), k - c - q),
            (Mul3(6, 0, 1, 2), k * c * q),
            (MulAdd(6, 0, 1, 3), k * c + qd),
            (MulSub(6, 0, 1, 3), k * c - qd),
            (SubMul(6, 0, 1, 3), qd - k * c),
            (NegMul(6, 0, 2), -(k * q)),
            (MulMulAdd(6, 0, 1, 2, 3), k * c + q * qd),
            (MulMulSub(6, 0, 1, 2, 3), k * c - q * qd),
        ];
        for (ins, want) in cases {
            let mut info = info();
            info.params[0].default = k;
            info.params[1].default = c;
            let model = TapeModel::new(info, fused(ins)).unwrap();
            let mut h = [0.0];
            model.forcing_into(0.0, &[q], &[qd], &mut h);
            assert_eq!(h[0].to_bits(), want.to_bits(), "{ins:?}");
        }
        // The third operand is checked like the others: register 7 is not written.
        assert!(fused(MulAdd(6, 0, 1, 7)).check().unwrap_err().0.contains("forcing block, instruction 0"));
    }

    /// A run of one kind is one loop in the interpreter: each instruction of the run must see
    /// the values the ones before it wrote, and the run must end where the kind changes, also
    /// at the end of the block and into a run of stores.
    #[test]
    fn runs_of_one_kind_see_each_others_values() {
        use Instr::*;
        let tape = Tape {
            n_regs: 9,
            forcing: Block {
                instrs: vec![
                    Mul(6, 0, 2), // k q
                    Mul(7, 6, 6), // (k q)²
                    Mul(8, 7, 1), // (k q)² c
                    Neg(6, 8),
                    Neg(6, 6), // (k q)² c again
                    Add(7, 6, 3),
                    Store { buf: 0, idx: 0, src: 7 },
                ],
            },
            ..oscillator()
        };
        let model = TapeModel::new(info(), tape).unwrap();
        let mut h = [0.0];
        model.forcing_into(0.0, &[0.75], &[-0.125], &mut h);
        // k = 4, c = 0.5: (3)² · 0.5 − 0.125 = 4.375, exact.
        assert_eq!(h[0], 4.375);
    }

    /// Output entries a block does not store are zero, also when the buffer held something
    /// before; a block that stores every entry overwrites it without the zeroing.
    #[test]
    fn entries_not_stored_are_zero() {
        let sparse = Tape { forcing: Block::default(), ..oscillator() };
        let model = TapeModel::new(info(), sparse).unwrap();
        assert_eq!(model.dense, [true, false]);
        let mut h = [f64::NAN];
        model.forcing_into(0.0, &[1.0], &[1.0], &mut h);
        assert_eq!(h[0].to_bits(), 0.0f64.to_bits());
        let dense = TapeModel::new(info(), oscillator()).unwrap();
        assert_eq!(dense.dense, [true, true]);
        dense.forcing_into(0.0, &[2.0], &[-1.0], &mut h);
        assert_eq!(h[0], -8.0 + 0.5);
    }

    #[test]
    fn check_rejects_other_formats_and_oversized_register_files() {
        let mut t = oscillator();
        t.format = 1;
        assert!(t.check().unwrap_err().0.contains("tape format 1"));
        let mut t = oscillator();
        t.n_regs = MAX_REGS as u32 + 1;
        assert!(t.check().is_err());
        // A tape written before format 2 has no `format` field: read as 0 and refused.
        let mut json: serde_json::Value = serde_json::to_value(oscillator()).unwrap();
        json.as_object_mut().unwrap().remove("format");
        let old: Tape = serde_json::from_value(json).unwrap();
        assert!(old.check().unwrap_err().0.contains("tape format 0"));
    }

    #[test]
    fn json_round_trip_keeps_the_tape() {
        let tape = oscillator();
        let text = serde_json::to_string(&tape).unwrap();
        let back: Tape = serde_json::from_str(&text).unwrap();
        assert_eq!(back, tape);
    }

    #[test]
    fn check_rejects_bad_registers_and_stores() {
        let mut t = oscillator();
        // The mass may not read q̇ (register 3).
        t.mass.instrs.insert(0, Instr::Neg(9, 3));
        assert!(t.check().unwrap_err().0.contains("mass block, instruction 0"));

        let mut t = oscillator();
        // A read of a temporary that nothing in the block has written.
        t.linear.instrs.push(Instr::Store { buf: 0, idx: 0, src: 9 });
        assert!(t.check().is_err());

        let mut t = oscillator();
        t.forcing.instrs.push(Instr::Store { buf: 0, idx: 1, src: 6 });
        assert!(t.check().unwrap_err().0.contains("stores outside"));

        let mut t = oscillator();
        t.forcing.instrs.push(Instr::Neg(2, 6));
        assert!(t.check().unwrap_err().0.contains("not a temporary"));
        assert!(TapeModel::new(info(), t).is_err());
    }
}
