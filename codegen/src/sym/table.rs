//! Tabulated functions: piecewise-linear characteristics (a spring's force against its
//! deflection, a profile's rolling radius against the lateral shift) and their piecewise-constant
//! slopes.
//!
//! A table is stored once in the [`Arena`] (equal tables share one [`TableId`], so equal
//! applications share one node) and applied to an argument by [`Arena::apply_table`], giving
//! a [`Node::Table`]. The derivative of a [`Interp::Linear`] table is the [`Interp::Step`] table
//! of its segment slopes ([`Arena::slope_table`]); a step table's derivative is 0.
//!
//! # The evaluation rule (every backend must follow it bit for bit)
//!
//! For a table with breakpoints `xs[0] < xs[1] < ... < xs[n-1]` and values `ys`:
//!
//! - `x` NaN: the result is NaN.
//! - [`Interp::Linear`] (`n >= 2`): the segment is `i` = the number of breakpoints among
//!   `xs[1..=n-2]` that are `<= x` (so `i` is in `0..=n-2`: below `xs[0]` the first segment is
//!   used, above `xs[n-1]` the last: linear extrapolation). The value is
//!   `ys[i] + s * (x - xs[i])` with `s = (ys[i+1] - ys[i]) / (xs[i+1] - xs[i])`, computed in that
//!   order in `f64`.
//! - [`Interp::Step`] (`n >= 1`): `i` = the number of breakpoints among `xs[1..=n-1]` that are
//!   `<= x` (in `0..=n-1`); the value is `ys[i]`. So the value on `[xs[i], xs[i+1])` is `ys[i]`,
//!   `ys[0]` also below `xs[0]`, and `ys[n-1]` from `xs[n-1]` on.
//!
//! The slope table of a linear table has `xs[0..n-1]` and the slopes `s_i`: its segment index
//! equals the linear table's for every `x`, so at a breakpoint the derivative is the slope of
//! the segment to the right (and of the end segments outside the range).

use rail_runtime::elementary;

use super::{Arena, ExprId, Node, SymError};

/// A table: an index into [`Arena::tables`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TableId(pub u32);

impl TableId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// How a table interpolates between its breakpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Interp {
    /// Piecewise linear, extrapolated linearly with the end segments.
    Linear,
    /// Piecewise constant, continuous from the right.
    Step,
}

/// A tabulated function of one argument. Invariants (checked by [`Arena::add_table`]):
/// `xs.len() == ys.len()`, at least 2 points for `Linear` and 1 for `Step`, all values finite,
/// `xs` strictly increasing, and (for `Linear`) every segment slope finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Name used in printing (`name(x)`); not an identifier the emitters rely on.
    pub name: String,
    pub interp: Interp,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
}

impl Table {
    /// The index of the segment (linear) or step that `x` falls in; see the module doc.
    /// Meaningless for NaN `x` (returns 0).
    pub fn segment(&self, x: f64) -> usize {
        let n = self.xs.len();
        let inner = match self.interp {
            Interp::Linear => &self.xs[1..n - 1],
            Interp::Step => &self.xs[1..n],
        };
        inner.partition_point(|&b| b <= x)
    }

    /// The table's value at `x`, by the rule in the module doc.
    /// Delegates to `rail_runtime::elementary`, which generated code and the tape call too.
    pub fn eval(&self, x: f64) -> f64 {
        match self.interp {
            Interp::Linear => elementary::table_linear(&self.xs, &self.ys, x),
            Interp::Step => elementary::table_step(&self.xs, &self.ys, x),
        }
    }
}

/// Hash key of a table: equal tables (bit for bit) are one table.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(super) struct TableKey {
    name: String,
    interp: Interp,
    xs: Vec<u64>,
    ys: Vec<u64>,
}

fn bits(v: &[f64]) -> Vec<u64> {
    // −0 and +0 are one breakpoint value.
    v.iter().map(|&x| if x == 0.0 { 0.0f64.to_bits() } else { x.to_bits() }).collect()
}

impl Arena {
    /// Stores a table (or finds the equal one already stored) after checking its invariants.
    pub fn add_table(&mut self, name: &str, interp: Interp, xs: Vec<f64>, ys: Vec<f64>) -> Result<TableId, SymError> {
        let err = |reason: String| SymError::Table { name: name.to_string(), reason };
        if xs.len() != ys.len() {
            return Err(err(format!("{} breakpoints but {} values", xs.len(), ys.len())));
        }
        let min = match interp {
            Interp::Linear => 2,
            Interp::Step => 1,
        };
        if xs.len() < min {
            return Err(err(format!("{interp:?} interpolation needs at least {min} points, got {}", xs.len())));
        }
        if let Some(i) = xs.iter().chain(&ys).position(|v| !v.is_finite()) {
            let (what, k) = if i < xs.len() { ("breakpoint", i) } else { ("value", i - xs.len()) };
            return Err(err(format!("{what} {k} is not finite")));
        }
        if let Some(i) = xs.windows(2).position(|w| w[0] >= w[1]) {
            return Err(err(format!(
                "breakpoints must increase strictly, but x[{i}] = {} and x[{}] = {}",
                xs[i],
                i + 1,
                xs[i + 1]
            )));
        }
        if interp == Interp::Linear
            && let Some(i) = (0..xs.len() - 1).position(|i| !((ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])).is_finite())
        {
            return Err(err(format!("the slope of segment {i} overflows")));
        }
        let key = TableKey { name: name.to_string(), interp, xs: bits(&xs), ys: bits(&ys) };
        if let Some(&t) = self.table_memo.get(&key) {
            return Ok(t);
        }
        let t = TableId(self.tables.len() as u32);
        self.tables.push(Table { name: name.to_string(), interp, xs, ys });
        self.table_memo.insert(key, t);
        Ok(t)
    }

    /// The table `t`.
    pub fn table(&self, t: TableId) -> &Table {
        &self.tables[t.index()]
    }
    /// All tables, indexed by [`TableId`].
    pub fn tables(&self) -> &[Table] {
        &self.tables
    }

    /// The table `t` applied to `x` (folded when `x` is a number).
    pub fn apply_table(&mut self, t: TableId, x: ExprId) -> ExprId {
        if let Some(v) = self.as_num(x) {
            let y = self.tables[t.index()].eval(v);
            if y.is_finite() {
                return self.num(y);
            }
        }
        self.intern(Node::Table(t, x))
    }

    /// The step table of the segment slopes of the linear table `t` (its derivative), named
    /// `<name>_slope`; `None` for a step table, whose derivative is 0.
    pub fn slope_table(&mut self, t: TableId) -> Option<TableId> {
        if let Some(&s) = self.slope_memo.get(&t) {
            return Some(s);
        }
        let table = &self.tables[t.index()];
        if table.interp == Interp::Step {
            return None;
        }
        let n = table.xs.len();
        let xs = table.xs[..n - 1].to_vec();
        let ys: Vec<f64> =
            (0..n - 1).map(|i| (table.ys[i + 1] - table.ys[i]) / (table.xs[i + 1] - table.xs[i])).collect();
        let name = format!("{}_slope", table.name);
        // Cannot fail: add_table checked that every slope of a linear table is finite.
        let s = self.add_table(&name, Interp::Step, xs, ys).ok()?;
        self.slope_memo.insert(t, s);
        Some(s)
    }
}
