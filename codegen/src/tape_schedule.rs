//! Instruction scheduling for the tape: reorders a block so that instructions of one kind
//! follow each other, then allocates its temporaries again.
//!
//! The interpreter pays one dispatch per run of like instructions (`rail_runtime::tape`), so
//! the order matters more than the count. Each instruction gets a level, one more than the
//! latest of the values it reads (as soon as possible); the block is emitted level by level,
//! and within a level grouped by kind: the kind the previous level ended with first, and last
//! the kind the next level has most of, so that runs continue across levels. Instructions of
//! one level never read each other, so any order within a level is valid. On the bogie's
//! forcing this gives 83 runs for 351 instructions (249 in the flattener's order, 96 without
//! the last-kind rule, which made the bogie's tape 5–7 % faster).
//!
//! The order changes, the operations do not: every instruction reads the same values as
//! before (the renaming goes through single assignment), so the results are bitwise those of
//! the flattener's order.

use rail_runtime::tape::{Instr, Reg};

/// Reorders `instrs`, a block whose temporaries start at `first_temp` and whose other
/// registers (inputs, constants, prologue values) it only reads, and allocates its
/// temporaries again from `first_temp`, a register freed after its last read. Returns the
/// instructions and the number of temporaries used.
pub fn schedule(instrs: &[Instr], first_temp: Reg) -> (Vec<Instr>, u32) {
    let n = instrs.len();
    let producers = producers(instrs, first_temp);
    let mut level = vec![0usize; n];
    for i in 0..n {
        level[i] = producers[i].iter().flatten().map(|&p| level[p] + 1).max().unwrap_or(0);
    }
    let mut by_level: Vec<Vec<usize>> = vec![Vec::new(); level.iter().max().map_or(0, |l| l + 1)];
    for i in 0..n {
        by_level[level[i]].push(i);
    }
    let mut order = Vec::with_capacity(n);
    let mut carry = None;
    for l in 0..by_level.len() {
        // The kind to end the level with: one the next level has too (its most common), so
        // that the run continues there.
        let mut bridge = None;
        if let Some(next) = by_level.get(l + 1) {
            let here: Vec<u8> = by_level[l].iter().map(|&i| instrs[i].kind()).collect();
            let mut counts = [0usize; 256];
            for &i in next {
                counts[usize::from(instrs[i].kind())] += 1;
            }
            bridge = (0..=u8::MAX)
                .filter(|&k| counts[usize::from(k)] > 0 && here.contains(&k) && Some(k) != carry)
                .max_by_key(|&k| (counts[usize::from(k)], std::cmp::Reverse(k)));
        }
        // The previous level's last kind first, the bridge last, the others between.
        let rank = |k: u8| {
            if Some(k) == carry {
                0
            } else if Some(k) == bridge {
                2
            } else {
                1
            }
        };
        let group = &mut by_level[l];
        group.sort_by_key(|&i| (rank(instrs[i].kind()), instrs[i].kind(), i));
        carry = group.last().map(|&i| instrs[i].kind());
        order.extend(group.iter().copied());
    }
    allocate(instrs, &producers, &order, first_temp)
}

/// For each instruction and each register it reads (in [`Instr::reads`] order), the
/// instruction that wrote the value read, if it is a temporary.
fn producers(instrs: &[Instr], first_temp: Reg) -> Vec<[Option<usize>; 4]> {
    // The latest writer of each temporary register, as the block runs.
    let mut writer: Vec<Option<usize>> = Vec::new();
    let mut producers = Vec::with_capacity(instrs.len());
    for (i, ins) in instrs.iter().enumerate() {
        let mut p = [None; 4];
        for (slot, r) in ins.reads().into_iter().enumerate() {
            if let Some(t) = r.and_then(|r| r.checked_sub(first_temp)) {
                p[slot] = writer.get(usize::from(t)).copied().flatten();
            }
        }
        producers.push(p);
        if let Some(t) = ins.dst().and_then(|d| d.checked_sub(first_temp)) {
            let t = usize::from(t);
            if writer.len() <= t {
                writer.resize(t + 1, None);
            }
            writer[t] = Some(i);
        }
    }
    producers
}

/// Emits `instrs` in `order` with the temporaries allocated from a free list (last freed,
/// first reused): a value's register is freed after its last read in the new order, before
/// the instruction of that read writes (the interpreter reads all operands first).
fn allocate(instrs: &[Instr], producers: &[[Option<usize>; 4]], order: &[usize], first_temp: Reg) -> (Vec<Instr>, u32) {
    let n = instrs.len();
    let mut position = vec![0; n];
    for (pos, &i) in order.iter().enumerate() {
        position[i] = pos;
    }
    let mut last_read: Vec<Option<usize>> = vec![None; n];
    for (i, p) in producers.iter().enumerate() {
        for &p in p.iter().flatten() {
            last_read[p] = last_read[p].max(Some(position[i]));
        }
    }
    let mut reg_of = vec![0 as Reg; n];
    let mut free: Vec<Reg> = Vec::new();
    let mut used = 0u32;
    let mut out = Vec::with_capacity(n);
    for (pos, &i) in order.iter().enumerate() {
        let p = producers[i];
        // The registers read (slots in `Instr::reads` order, the empty ones last), renamed: a
        // temporary's to where its value now is.
        let mut renamed = [0 as Reg; 4];
        for (slot, r) in instrs[i].reads().into_iter().enumerate() {
            if let Some(r) = r {
                renamed[slot] = p[slot].map_or(r, |q| reg_of[q]);
            }
        }
        let mut reads = renamed.into_iter();
        let mut freed: [Option<usize>; 4] = [None; 4];
        for (slot, &q) in p.iter().enumerate() {
            // Freed once, also when read twice by this instruction.
            if let Some(q) = q
                && last_read[q] == Some(pos)
                && !freed[..slot].contains(&Some(q))
            {
                free.push(reg_of[q]);
                freed[slot] = Some(q);
            }
        }
        let mut write = 0;
        if instrs[i].dst().is_some() {
            write = free.pop().unwrap_or_else(|| {
                used += 1;
                // Past the last register: the tape compiler refuses the tape by its count.
                first_temp.saturating_add(Reg::try_from(used - 1).unwrap_or(Reg::MAX))
            });
            reg_of[i] = write;
            if last_read[i].is_none() {
                free.push(write);
            }
        }
        out.push(instrs[i].rename(|_| write, |_| reads.next().unwrap_or(0)));
    }
    (out, used)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Registers 0–3 inputs, temporaries from 4.
    const T: Reg = 4;

    /// Evaluates a block on the inputs (0.3, −1.7, 2.9, 0.011): the bits of each stored value,
    /// by output index.
    fn run(instrs: &[Instr]) -> Vec<u64> {
        let mut regs = [0.0f64; 64];
        regs[..4].copy_from_slice(&[0.3, -1.7, 2.9, 0.011]);
        let mut out = vec![0u64; 8];
        for ins in instrs {
            let g = |r: Reg| regs[usize::from(r)];
            let v = match *ins {
                Instr::Mul(_, a, b) => g(a) * g(b),
                Instr::Add(_, a, b) => g(a) + g(b),
                Instr::MulAdd(_, a, b, c) => g(a) * g(b) + g(c),
                Instr::Mul3(_, a, b, c) => g(a) * g(b) * g(c),
                Instr::SubAdd(_, a, b, c) => g(a) - g(b) + g(c),
                Instr::MulSub(_, a, b, c) => g(a) * g(b) - g(c),
                Instr::Sin(_, a) => g(a).sin(),
                Instr::Store { idx, src, .. } => {
                    out[usize::from(idx)] = g(src).to_bits();
                    continue;
                }
                other => unreachable!("not in these tests: {other:?}"),
            };
            if let Some(d) = ins.dst() {
                regs[usize::from(d)] = v;
            }
        }
        out
    }

    /// Two chains of the flattener's shape (a register reused as soon as it is free), the
    /// second reading the first's middle value.
    fn two_chains() -> Vec<Instr> {
        use Instr::*;
        vec![
            Mul(T, 0, 1),         // t0 = x0·x1
            Sin(T + 1, 2),        // t1 = sin x2
            Add(T, T + 1, T),     // t0 = t1 + t0: register 4 read, then written
            Mul3(T + 1, T, 3, 0), // t1 = t0·x3·x0
            Store { buf: 0, idx: 0, src: T + 1 },
            Sin(T + 1, 3),              // t1 = sin x3
            SubAdd(T + 2, T + 1, 1, 2), // t2 = (t1 − x1) + x2
            MulSub(T + 1, T + 2, T, 1), // t1 = t2·t0 − x1
            Store { buf: 0, idx: 1, src: T + 1 },
            Store { buf: 0, idx: 2, src: T },
        ]
    }

    #[test]
    fn reordering_keeps_every_value_bitwise() {
        let before = two_chains();
        let (after, used) = schedule(&before, T);
        assert_eq!(run(&after), run(&before));
        assert_eq!(after.len(), before.len());
        // Level 0 holds the product and the two sines, which read inputs only: the sines,
        // four instructions apart in the flattener's order, are now one run.
        let sin = Instr::Sin(0, 0).kind();
        assert_eq!([after[0].kind(), after[1].kind(), after[2].kind()], [Instr::Mul(0, 0, 0).kind(), sin, sin]);
        // Three values live at once at level 0 (the product, the sines), no more than in the
        // flattener's order: registers 4, 5, 6.
        assert_eq!(used, 3, "{after:?}");
    }

    #[test]
    fn like_instructions_of_a_level_are_grouped() {
        use Instr::*;
        // Four independent values, kinds alternating: two runs, then the stores.
        let before = vec![
            Mul(T, 0, 1),
            Store { buf: 0, idx: 0, src: T },
            Sin(T, 0),
            Store { buf: 0, idx: 1, src: T },
            Mul(T, 2, 3),
            Store { buf: 0, idx: 2, src: T },
            Sin(T, 1),
            Store { buf: 0, idx: 3, src: T },
        ];
        let (after, used) = schedule(&before, T);
        let kinds: Vec<u8> = after.iter().map(Instr::kind).collect();
        let runs = 1 + kinds.windows(2).filter(|w| w[0] != w[1]).count();
        assert_eq!(runs, 3, "{after:?}");
        // All four values live at level 0, where the flattener needed one register.
        assert_eq!(used, 4);
        assert_eq!(run(&after), run(&before));
    }

    #[test]
    fn a_level_ends_with_the_kind_the_next_begins_with() {
        use Instr::*;
        // Level 0: a sum and a product; level 1: a sum of the product, and the first store.
        let before = vec![
            Add(T, 0, 1),
            Mul(T + 1, 2, 3),
            Add(T + 2, T + 1, 0),
            Store { buf: 0, idx: 0, src: T },
            Store { buf: 0, idx: 1, src: T + 2 },
        ];
        let (after, _) = schedule(&before, T);
        let kinds: Vec<_> = after.iter().map(Instr::kind).collect();
        // Product, sum | sum, store | store: three runs (in kind order four).
        let (mul, add, store) =
            (Instr::Mul(0, 0, 0).kind(), Instr::Add(0, 0, 0).kind(), Instr::Store { buf: 0, idx: 0, src: 0 }.kind());
        assert_eq!(kinds, [mul, add, add, store, store], "{after:?}");
        assert_eq!(run(&after), run(&before));
    }
}
