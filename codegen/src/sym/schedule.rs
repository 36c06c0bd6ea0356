//! The evaluation schedule of a set of output expressions: what the Rust emitter and the tape
//! compiler both read (STYLE.md: "Emission and interpretation read one schedule").
//!
//! After [`schedule`] holds:
//! - `nodes` lists every node some output needs, once, in ascending id order. Ids are a
//!   topological order of the arena (a child's id is smaller than its parent's), so evaluating
//!   `nodes` front to back always finds the children already computed;
//! - `uses[k]` counts the references to `nodes[k]`: one per occurrence as a child of another
//!   scheduled node, plus one per occurrence in `outputs`;
//! - `shared[k]` marks the shared temporaries: interior nodes (not `Num` or `Var`) with
//!   `uses[k] > 1`. An emitter binds those to a `let`, inlines the other interior nodes into
//!   their single user, and writes numbers and variables in place;
//! - `tables` lists the tables referenced, so an emitter can write their data once.
//!
//! The schedule is deterministic: it depends only on the arena's contents and the outputs.

use super::{Arena, ExprId, Node, TableId};

/// Topologically ordered needed nodes with use counts; see the module doc.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// Needed nodes, ascending id (children before parents), each once.
    pub nodes: Vec<ExprId>,
    /// `uses[k]`: references to `nodes[k]` from scheduled parents and from `outputs`.
    pub uses: Vec<u32>,
    /// `shared[k]`: `nodes[k]` is interior (not `Num`/`Var`) and `uses[k] > 1`.
    pub shared: Vec<bool>,
    /// The outputs as given (they may repeat, and may be numbers or variables).
    pub outputs: Vec<ExprId>,
    /// Tables referenced by scheduled [`Node::Table`] nodes, ascending.
    pub tables: Vec<TableId>,
    /// `slot[id]`: position of node `id` in `nodes`, or `u32::MAX` if not needed.
    slot: Vec<u32>,
}

impl Schedule {
    /// Number of scheduled nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    /// Position of `e` in [`Schedule::nodes`] (a register number for a tape), if scheduled.
    pub fn slot(&self, e: ExprId) -> Option<usize> {
        match self.slot.get(e.index()) {
            Some(&s) if s != u32::MAX => Some(s as usize),
            _ => None,
        }
    }
    /// Use count of `e` (0 if not scheduled).
    pub fn uses_of(&self, e: ExprId) -> u32 {
        self.slot(e).map_or(0, |k| self.uses[k])
    }
    /// Whether `e` is a shared temporary.
    pub fn is_shared(&self, e: ExprId) -> bool {
        self.slot(e).is_some_and(|k| self.shared[k])
    }
    /// The shared temporaries, in evaluation order.
    pub fn temporaries(&self) -> impl Iterator<Item = ExprId> + '_ {
        self.nodes.iter().zip(&self.shared).filter(|&(_, &s)| s).map(|(&e, _)| e)
    }
}

/// The schedule of `outputs` in `arena`.
pub fn schedule(arena: &Arena, outputs: &[ExprId]) -> Schedule {
    let top = outputs.iter().map(|e| e.index() + 1).max().unwrap_or(0);
    let mut needed = vec![false; top];
    let mut stack: Vec<ExprId> = outputs.to_vec();
    while let Some(x) = stack.pop() {
        if std::mem::replace(&mut needed[x.index()], true) {
            continue;
        }
        arena.node(x).for_each_child(|c| stack.push(c));
    }
    let mut slot = vec![u32::MAX; top];
    let mut nodes = Vec::new();
    for (i, _) in needed.iter().enumerate().filter(|&(_, &n)| n) {
        slot[i] = nodes.len() as u32;
        nodes.push(ExprId(i as u32));
    }
    let mut uses = vec![0u32; nodes.len()];
    let mut tables = Vec::new();
    for &e in &nodes {
        let node = arena.node(e);
        node.for_each_child(|c| uses[slot[c.index()] as usize] += 1);
        if let Node::Table(t, _) = node {
            tables.push(*t);
        }
    }
    for &e in outputs {
        uses[slot[e.index()] as usize] += 1;
    }
    tables.sort();
    tables.dedup();
    let shared = nodes
        .iter()
        .zip(&uses)
        .map(|(&e, &u)| u > 1 && !matches!(arena.node(e), Node::Num(_) | Node::Var(_)))
        .collect();
    Schedule { nodes, uses, shared, outputs: outputs.to_vec(), tables, slot }
}
