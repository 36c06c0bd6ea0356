//! Spanned AST (includes already spliced in) -> [`ir::Model`].
//!
//! After this stage holds everything [`crate::ir`] promises: names resolved to typed ids
//! (`let`s substituted), values in SI, every expression dimension-checked, masses positive,
//! inertias positive definite at the default parameters, every cyclic coordinate has a rate
//! of parameters only, elements and wheelsets attach to existing bodies and frames. All
//! errors found are returned together (sorted by position); unused parameters are warnings.
//! The conditions on parameter *values* live in [`values`], which re-checks them at other
//! values ([`check_param_values`], for `--set`).
//!
//! The only door to the outside is the `tables` callback, which reads the CSV files named by
//! `profile table(...)` and `samples(...)`; the caller ([`crate::load`]) owns the file system.

use std::collections::BTreeMap;

use crate::ast::{self, BinOp, ExprKind};
use crate::diag::{Diagnostic, Span};
use crate::ir::{self, Dim, Expr};
use crate::units::{self, describe};

pub mod values;
pub use values::{BrokenCondition, check_param_values};

/// Reads a two-column CSV named in the model; `span` is where it was named (its file decides
/// the directory). Returns the rows or a message saying why not.
pub type TableReader<'a> = dyn FnMut(Span, &str) -> Result<Vec<(f64, f64)>, String> + 'a;

/// Levenshtein distance (for "did you mean" hints).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate closest to `name`, if close enough to be a plausible typo (distance at most
/// one third of the length, at least 1; ties go to the first candidate).
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(&name.to_lowercase(), &c.to_lowercase());
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Dimension of a checked expression; `None` is a bare `0`, which fits any dimension.
type Dm = Option<Dim>;

/// Where an expression appears, deciding which names it may use.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scope {
    /// A parameter value or bound: numbers and parameters/lets declared before `before`.
    Constant { before: usize },
    /// A `let` value: anything declared before `before`.
    Let { before: usize },
    /// Anywhere else: any declared value.
    Any,
}

#[derive(Clone, Copy, Debug)]
enum Value {
    Param(ir::ParamId),
    Let(usize),
    Coord(ir::CoordId),
    Cyclic(ir::CyclicId),
}

#[derive(Clone, Copy, Debug)]
struct Decl {
    value: Value,
    span: Span,
    order: usize,
}

struct LetInfo {
    expr: Option<(Expr, Dm)>,
    used: bool,
    span: Span,
}

struct Validator<'a, 'r> {
    diags: Vec<Diagnostic>,
    values: BTreeMap<String, Decl>,
    params: Vec<ir::Param>,
    param_used: Vec<bool>,
    param_spans: Vec<Span>,
    param_name_spans: Vec<Span>,
    lets: Vec<LetInfo>,
    coords: Vec<ir::Coord>,
    cyclics: Vec<ir::Cyclic>,
    bodies: Vec<ir::Body>,
    body_index: BTreeMap<String, (ir::BodyId, Span)>,
    tables: &'a mut TableReader<'r>,
}

const FUNCTIONS: [&str; 7] = ["sin", "cos", "tan", "sqrt", "exp", "ln", "abs"];
/// The input kinds (`input NAME = KIND SIGNAL`).
const INPUT_KINDS: [&str; 2] = ["lateral", "load"];

const CREEP_LAWS: [&str; 7] =
    ["linear", "kalker", "dry_friction", "saturating", "polach", "shen_hedrick_elkins", "vermeulen_johnson"];

/// Validates a model: `header` is the main file's `model` block, `items` all items in order
/// with includes spliced in.
pub fn validate(
    header: &ast::ModelHeader,
    items: &[ast::Item],
    sources: Vec<ir::SourceFile>,
    tables: &mut TableReader<'_>,
) -> (Option<ir::Model>, Vec<Diagnostic>) {
    let mut v = Validator {
        diags: Vec::new(),
        values: BTreeMap::new(),
        params: Vec::new(),
        param_used: Vec::new(),
        param_spans: Vec::new(),
        param_name_spans: Vec::new(),
        lets: Vec::new(),
        coords: Vec::new(),
        cyclics: Vec::new(),
        bodies: Vec::new(),
        body_index: BTreeMap::new(),
        tables,
    };
    let model = v.model(header, items, sources);
    let mut diags = v.diags;
    diags.sort_by_key(|d| (d.severity, d.span));
    if diags.iter().any(Diagnostic::is_error) { (None, diags) } else { (model, diags) }
}

fn contains_coords(e: &Expr) -> bool {
    match e {
        Expr::Coord(_) | Expr::Cyclic(_) | Expr::Time => true,
        Expr::Num(_) | Expr::Const(_) | Expr::Param(_) => false,
        Expr::Neg(a) | Expr::Call(_, a) => contains_coords(a),
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
            contains_coords(a) || contains_coords(b)
        }
    }
}

fn contains_params(e: &Expr) -> bool {
    match e {
        Expr::Param(_) => true,
        Expr::Num(_) | Expr::Const(_) | Expr::Coord(_) | Expr::Cyclic(_) | Expr::Time => false,
        Expr::Neg(a) | Expr::Call(_, a) => contains_params(a),
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
            contains_params(a) || contains_params(b)
        }
    }
}

/// Formats an SI value with its dimension for messages.
fn show(value: f64, d: Dim) -> String {
    if d.is_none() { format!("{value}") } else { format!("{value} {d}") }
}

impl Validator<'_, '_> {
    fn error(&mut self, span: Span, msg: impl Into<String>) -> &mut Diagnostic {
        self.diags.push(Diagnostic::error(span, msg));
        let last = self.diags.len() - 1;
        &mut self.diags[last]
    }

    /// Reports a broken value condition of [`values`].
    fn complain(&mut self, span: Span, (message, help): values::Complaint) {
        self.error(span, message).help = help;
    }

    fn duplicate(&mut self, what: &str, name: &ast::Ident, first: Span) {
        let d = Diagnostic::error(name.span, format!("{what} `{}` is declared twice", name.name))
            .with_label(first, "first declared here");
        self.diags.push(d);
    }

    fn model(
        &mut self,
        header: &ast::ModelHeader,
        items: &[ast::Item],
        sources: Vec<ir::SourceFile>,
    ) -> Option<ir::Model> {
        // Pass 1: declare every value name, so later references can say "declared later".
        for (order, item) in items.iter().enumerate() {
            let (name, value) = match item {
                ast::Item::Param(p) => (&p.name, Value::Param(ir::ParamId(u32::MAX))),
                ast::Item::Let(l) => (&l.name, Value::Let(usize::MAX)),
                ast::Item::Coord(c) => (&c.name, Value::Coord(ir::CoordId(u32::MAX))),
                ast::Item::Cyclic(c) => (&c.name, Value::Cyclic(ir::CyclicId(u32::MAX))),
                _ => continue,
            };
            if name.name == "pi" || name.name == "g" {
                let d = Diagnostic::error(
                    name.span,
                    format!("`{}` is a built-in constant and cannot be declared", name.name),
                );
                self.diags.push(d);
                continue;
            }
            if let Some(first) = self.values.get(&name.name) {
                let first = first.span;
                self.duplicate("name", name, first);
                continue;
            }
            self.values.insert(name.name.clone(), Decl { value, span: name.span, order });
        }

        // Pass 2: declarations in order (params may use earlier params).
        let mut speed: Option<(ir::ParamId, Span)> = None;
        for (order, item) in items.iter().enumerate() {
            match item {
                ast::Item::Param(p) => {
                    if let Some(id) = self.param(p, order)
                        && p.is_speed
                    {
                        match speed {
                            Some((_, first)) => {
                                let d = Diagnostic::error(p.name.span, "a model has at most one `speed`")
                                    .with_label(first, "first declared here");
                                self.diags.push(d);
                            }
                            None => speed = Some((id, p.name.span)),
                        }
                    }
                }
                ast::Item::Let(l) => self.let_item(l, order),
                ast::Item::Coord(c) => self.coord(c, order),
                ast::Item::Cyclic(c) => self.cyclic(c, order),
                _ => {}
            }
        }
        self.choose_forward(items);

        // Bodies first (elements and wheelsets refer to them), then the rest.
        let mut body_spans = Vec::new();
        for item in items {
            if let ast::Item::Body(b) = item {
                if let Some(first) = self.body_index.get(&b.name.name) {
                    let first = first.1;
                    self.duplicate("body", &b.name, first);
                    continue;
                }
                if let Some(body) = self.body(b) {
                    let id = ir::BodyId(self.bodies.len() as u32);
                    self.body_index.insert(b.name.name.clone(), (id, b.name.span));
                    self.bodies.push(body);
                    body_spans.push(b.span);
                } else {
                    // Keep the name known so elements on it do not also report "unknown body".
                    self.body_index.insert(b.name.name.clone(), (ir::BodyId(u32::MAX), b.name.span));
                }
            }
        }

        let mut elements = Vec::new();
        let mut element_spans = Vec::new();
        let mut element_names: BTreeMap<String, Span> = BTreeMap::new();
        let mut wheelsets = Vec::new();
        let mut wheelset_spans = Vec::new();
        let mut wheelset_bodies: BTreeMap<u32, Span> = BTreeMap::new();
        let mut inputs = Vec::new();
        let mut input_spans = Vec::new();
        let mut input_names: BTreeMap<String, Span> = BTreeMap::new();
        let mut gravity: Option<(Expr, Span)> = None;
        let mut mirror = Vec::new();
        for item in items {
            match item {
                ast::Item::Element(e) => {
                    if let Some(&first) = element_names.get(&e.name.name) {
                        self.duplicate("element", &e.name, first);
                        continue;
                    }
                    element_names.insert(e.name.name.clone(), e.name.span);
                    if let Some(el) = self.element(e) {
                        elements.push(el);
                        element_spans.push(e.span);
                    }
                }
                ast::Item::Wheelset(w) => {
                    if let Some(ws) = self.wheelset(w) {
                        if let Some(&first) = wheelset_bodies.get(&ws.body.0) {
                            let d = Diagnostic::error(
                                w.body.span,
                                format!("body `{}` already has a wheelset", w.body.name),
                            )
                            .with_label(first, "first declared here");
                            self.diags.push(d);
                            continue;
                        }
                        wheelset_bodies.insert(ws.body.0, w.body.span);
                        wheelsets.push(ws);
                        wheelset_spans.push(w.span);
                    }
                }
                ast::Item::Input(i) => {
                    if let Some(&first) = input_names.get(&i.name.name) {
                        self.duplicate("input", &i.name, first);
                        continue;
                    }
                    input_names.insert(i.name.name.clone(), i.name.span);
                    if let Some(inp) = self.input(i) {
                        inputs.push(inp);
                        input_spans.push(i.span);
                    }
                }
                ast::Item::Gravity(value, span) => {
                    if let Some((_, first)) = &gravity {
                        let d = Diagnostic::error(*span, "`gravity` is declared twice")
                            .with_label(*first, "first declared here");
                        self.diags.push(d);
                        continue;
                    }
                    let g = match value {
                        Some(e) => self.expect_const(e, Dim::new(0, 1, -2), "gravity"),
                        None => Some(Expr::Const(ir::Constant::Gravity)),
                    };
                    if let Some(g) = g {
                        gravity = Some((g, *span));
                    }
                }
                ast::Item::Mirror(pairs, _) => {
                    for p in pairs {
                        if let (Some(a), Some(b)) = (self.mirror_coord(&p.a), self.mirror_coord(&p.b)) {
                            // `a <-> -a` is allowed: a coordinate that changes sign under the mirror.

                            mirror.push(ir::MirrorPair { a, b, sign: if p.negated { -1 } else { 1 } });
                        }
                    }
                }
                _ => {}
            }
        }

        // A load input modulates every wheelset's `load`, so each one needs it.
        if let Some(k) = inputs.iter().position(|i: &ir::Input| i.kind == ir::InputKind::Load) {
            let name = inputs[k].name.clone();
            if wheelsets.is_empty() {
                self.error(input_spans[k], format!("load input `{name}` has no wheelset to act on")).help =
                    Some("a load input varies the `load` of the model's wheelsets".into());
            }
            for (ws, &span) in wheelsets.iter().zip(&wheelset_spans) {
                if ws.normal_load.is_none() {
                    self.error(span, format!("this wheelset has no `load` for the load input `{name}` to vary")).help =
                        Some("add `load 60 kN` (the vertical load per wheel) to the wheelset".into());
                }
            }
        }

        if self.bodies.is_empty() && !items.iter().any(|i| matches!(i, ast::Item::Body(_))) {
            self.error(header.name.span, format!("model `{}` is empty: it declares no bodies", header.name.name))
                .help = Some("add a `body NAME { mass .. inertia (..) position (..) }`".into());
        } else if self.coords.is_empty() && !items.iter().any(|i| matches!(i, ast::Item::Coord(_))) {
            self.error(
                header.name.span,
                format!("model `{}` has no coordinates: nothing can move", header.name.name),
            )
            .help = Some("declare the unknowns with `coord NAME : m` or `coord NAME : rad`".into());
        }

        for (i, used) in self.param_used.iter().enumerate() {
            if !used && !self.params[i].is_speed {
                let name = self.params[i].name.clone();
                let span = self.param_name_spans[i];
                self.diags.push(
                    Diagnostic::warning(span, format!("parameter `{name}` is never used"))
                        .with_help("remove it, or use it in an expression"),
                );
            }
        }
        for l in &self.lets {
            if !l.used && l.expr.is_some() {
                self.diags.push(Diagnostic::warning(l.span, "this `let` is never used"));
            }
        }

        if self.diags.iter().any(Diagnostic::is_error) {
            return None;
        }
        let params = std::mem::take(&mut self.params);
        let spans = ir::Spans {
            model: header.span,
            params: std::mem::take(&mut self.param_spans),
            coords: self.coord_spans(items),
            cyclics: items
                .iter()
                .filter_map(|i| if let ast::Item::Cyclic(c) = i { Some(c.span) } else { None })
                .collect(),
            bodies: body_spans,
            elements: element_spans,
            wheelsets: wheelset_spans,
            inputs: input_spans,
            gravity: gravity.as_ref().map(|g| g.1),
        };
        Some(ir::Model {
            name: header.name.name.clone(),
            title: header.title.as_ref().map_or(String::new(), |t| t.value.clone()),
            params,
            speed: speed.map(|s| s.0),
            coords: std::mem::take(&mut self.coords),
            cyclics: std::mem::take(&mut self.cyclics),
            bodies: std::mem::take(&mut self.bodies),
            elements,
            wheelsets,
            inputs,
            gravity: gravity.map(|g| g.0),
            mirror,
            spans,
            sources,
        })
    }

    fn coord_spans(&self, items: &[ast::Item]) -> Vec<Span> {
        items.iter().filter_map(|i| if let ast::Item::Coord(c) = i { Some(c.span) } else { None }).collect()
    }

    // ---- declarations ------------------------------------------------------------------------

    /// The declaration of `name`, if it is the one this item made (not a rejected duplicate).
    fn owns(&self, name: &ast::Ident) -> bool {
        self.values.get(&name.name).is_some_and(|d| d.span == name.span)
    }

    fn param(&mut self, p: &ast::ParamDecl, order: usize) -> Option<ir::ParamId> {
        let scope = Scope::Constant { before: order };
        let value = self.expr(&p.value, scope);
        let bounds = match &p.bounds {
            Some((lo, hi)) => {
                let lo = self.expr(lo, scope);
                let hi = self.expr(hi, scope);
                Some((lo, hi))
            }
            None => None,
        };
        let (value_expr, dim) = value?;
        let what = if p.is_speed { "speed" } else { "parameter" };
        let mut dim = dim.unwrap_or(Dim::NONE);
        if p.is_speed && dim != Dim::VELOCITY {
            self.error(p.value.span, format!("the speed must be a velocity (m/s), found {}", describe(dim)));
            dim = Dim::VELOCITY;
        }
        let values = self.param_values();
        let v = value_expr.eval_params(&values);
        if !v.is_finite() {
            self.error(p.value.span, format!("the value of {what} `{}` is not a finite number", p.name.name));
            return None;
        }
        let mut ir_bounds = None;
        if let (Some((lo, hi)), Some((lo_ast, hi_ast))) = (bounds, &p.bounds)
            && let (Some((lo, lo_d)), Some((hi, hi_d))) = (lo, hi)
        {
            let mut ok = true;
            for (d, e) in [(lo_d, lo_ast), (hi_d, hi_ast)] {
                if let Some(d) = d
                    && d != dim
                {
                    self.error(
                        e.span,
                        format!("bound of `{}` must be {}, found {}", p.name.name, describe(dim), describe(d)),
                    );
                    ok = false;
                }
            }
            let (lo, hi) = (lo.eval_params(&values), hi.eval_params(&values));
            if ok && !(lo.is_finite() && hi.is_finite() && lo < hi) {
                self.error(
                    lo_ast.span.to(hi_ast.span),
                    format!(
                        "bounds of `{}` must satisfy LO < HI, found {} .. {}",
                        p.name.name,
                        show(lo, dim),
                        show(hi, dim)
                    ),
                );
                ok = false;
            }
            if ok && !(lo <= v && v <= hi) {
                self.error(
                    p.value.span,
                    format!(
                        "the default of `{}` ({}) lies outside its bounds {} .. {}",
                        p.name.name,
                        show(v, dim),
                        show(lo, dim),
                        show(hi, dim)
                    ),
                );
                ok = false;
            }
            if ok {
                ir_bounds = Some((lo, hi));
            }
        }
        if !self.owns(&p.name) {
            return None;
        }
        let id = ir::ParamId(self.params.len() as u32);
        self.params.push(ir::Param {
            name: p.name.name.clone(),
            value: v,
            dim,
            unit: unit_text(&p.value),
            bounds: ir_bounds,
            doc: p.doc.clone(),
            is_speed: p.is_speed,
            // Kept so that a `--set` of an earlier parameter re-evaluates this default.
            default: contains_params(&value_expr).then_some(value_expr),
        });
        self.param_used.push(false);
        self.param_spans.push(p.span);
        self.param_name_spans.push(p.name.span);
        if let Some(d) = self.values.get_mut(&p.name.name) {
            d.value = Value::Param(id);
        }
        Some(id)
    }

    fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }

    fn let_item(&mut self, l: &ast::LetDecl, order: usize) {
        let e = self.expr(&l.value, Scope::Let { before: order });
        if !self.owns(&l.name) {
            return;
        }
        let idx = self.lets.len();
        self.lets.push(LetInfo { expr: e, used: false, span: l.name.span });
        if let Some(d) = self.values.get_mut(&l.name.name) {
            d.value = Value::Let(idx);
        }
    }

    fn coord_unit(&mut self, u: &ast::Unit, what: &str) -> Option<Dim> {
        let (factor, dim) = match units::resolve(u) {
            Ok(x) => x,
            Err(d) => {
                self.diags.push(d);
                return None;
            }
        };
        if factor != 1.0 || !(dim == Dim::LENGTH || dim == Dim::NONE) {
            self.error(u.span, format!("the unit of a {what} must be `m` or `rad`, found `{}`", u.text())).help =
                Some("coordinates are kept in SI: lengths in m, angles in rad".into());
            return None;
        }
        Some(dim)
    }

    fn coord(&mut self, c: &ast::CoordDecl, _order: usize) {
        let Some(dim) = self.coord_unit(&c.unit, "coordinate") else {
            return;
        };
        if !self.owns(&c.name) {
            return;
        }
        let id = ir::CoordId(self.coords.len() as u32);
        self.coords.push(ir::Coord { name: c.name.name.clone(), dim, unit: c.unit.text(), doc: c.doc.clone() });
        if let Some(d) = self.values.get_mut(&c.name.name) {
            d.value = Value::Coord(id);
        }
    }

    fn cyclic(&mut self, c: &ast::CyclicDecl, _order: usize) {
        let unit_dim = match &c.unit {
            Some(u) => match self.coord_unit(u, "cyclic coordinate") {
                Some(d) => Some(d),
                None => return,
            },
            None => None,
        };
        let Some(rate_ast) = &c.rate else {
            self.error(c.name.span, format!("cyclic coordinate `{}` has no rate", c.name.name)).help =
                Some(format!("give its steady velocity: `cyclic {} : m rate V`", c.name.name));
            return;
        };
        let Some((rate, rate_dim)) = self.expr(rate_ast, Scope::Any) else {
            return;
        };
        if contains_coords(&rate) {
            self.error(rate_ast.span, "the rate of a cyclic coordinate must be made of parameters only");
            return;
        }
        let dim = match (unit_dim, rate_dim) {
            (Some(u), Some(r)) => {
                let want = u.div(Dim::TIME);
                if r != want {
                    self.error(
                        rate_ast.span,
                        format!("the rate of `{}` must be {}, found {}", c.name.name, describe(want), describe(r)),
                    );
                    return;
                }
                u
            }
            (Some(u), None) => u,
            (None, Some(r)) => {
                let d = r.mul(Dim::TIME);
                if !(d == Dim::LENGTH || d == Dim::NONE) {
                    self.error(
                        rate_ast.span,
                        format!("the rate of `{}` must be m/s or rad/s, found {}", c.name.name, describe(r)),
                    );
                    return;
                }
                d
            }
            (None, None) => Dim::NONE,
        };
        if !self.owns(&c.name) {
            return;
        }
        let id = ir::CyclicId(self.cyclics.len() as u32);
        let unit = c.unit.as_ref().map_or_else(
            || {
                if dim == Dim::LENGTH { "m".to_string() } else { "rad".to_string() }
            },
            |u| u.text(),
        );
        self.cyclics.push(ir::Cyclic {
            name: c.name.name.clone(),
            dim,
            unit,
            rate,
            forward: c.forward.is_some(),
            doc: c.doc.clone(),
        });
        if let Some(d) = self.values.get_mut(&c.name.name) {
            d.value = Value::Cyclic(id);
        }
    }

    /// At most one `forward`; without one, the only cyclic coordinate of unit m is forward.
    fn choose_forward(&mut self, items: &[ast::Item]) {
        let marked: Vec<Span> =
            items.iter().filter_map(|i| if let ast::Item::Cyclic(c) = i { c.forward } else { None }).collect();
        if marked.len() > 1 {
            let d = Diagnostic::error(marked[1], "only one cyclic coordinate can be `forward`")
                .with_label(marked[0], "first marked here");
            self.diags.push(d);
            return;
        }
        if marked.is_empty() {
            let lengths: Vec<usize> =
                self.cyclics.iter().enumerate().filter(|(_, c)| c.dim == Dim::LENGTH).map(|(i, _)| i).collect();
            if lengths.len() == 1 {
                self.cyclics[lengths[0]].forward = true;
            }
        }
    }

    // ---- expressions -------------------------------------------------------------------------

    fn lookup(&mut self, id: &ast::Ident, scope: Scope) -> Option<(Expr, Dm)> {
        match id.name.as_str() {
            "pi" => return Some((Expr::Const(ir::Constant::Pi), Some(Dim::NONE))),
            "g" => return Some((Expr::Const(ir::Constant::Gravity), Some(Dim::new(0, 1, -2)))),
            _ => {}
        }
        let Some(decl) = self.values.get(&id.name).copied() else {
            let mut d = Diagnostic::error(id.span, format!("unknown name `{}`", id.name));
            let mut names: Vec<&str> = self.values.keys().map(String::as_str).collect();
            names.extend(["pi", "g"]);
            if let Some(s) = closest(&id.name, names) {
                d = d.with_help(format!("did you mean `{s}`?"));
            } else if self.body_index.contains_key(&id.name) {
                d = d.with_help(format!("`{}` is a body, not a value", id.name));
            } else if let Some(u) = closest(&id.name, units::UNITS.iter().map(|u| u.0)) {
                d = d.with_help(format!("did you mean the unit `{u}`? (a unit follows a number directly: `2 {u}`)"));
            } else if units::unit(&id.name).is_some() {
                d = d.with_help(format!(
                    "`{}` is a unit: write it directly after a number, e.g. `2 {}`",
                    id.name, id.name
                ));
            }
            self.diags.push(d);
            return None;
        };
        let too_late = match scope {
            Scope::Constant { before } | Scope::Let { before } => decl.order >= before,
            Scope::Any => false,
        };
        if too_late {
            let d = Diagnostic::error(id.span, format!("`{}` is used before its declaration", id.name))
                .with_label(decl.span, "declared here");
            self.diags.push(d.with_help("parameter and `let` values may use only names declared above them"));
            return None;
        }
        match decl.value {
            Value::Param(p) if p.0 == u32::MAX => None, // its own declaration failed, already reported
            Value::Param(p) => {
                self.param_used[p.index()] = true;
                Some((Expr::Param(p), Some(self.params[p.index()].dim)))
            }
            Value::Let(i) if i == usize::MAX => None,
            Value::Let(i) => {
                self.lets[i].used = true;
                let e = self.lets[i].expr.clone()?;
                if matches!(scope, Scope::Constant { .. }) && contains_coords(&e.0) {
                    self.error(id.span, format!("`{}` depends on coordinates; a parameter must be constant", id.name));
                    return None;
                }
                Some(e)
            }
            Value::Coord(_) | Value::Cyclic(_) if matches!(scope, Scope::Constant { .. }) => {
                self.error(id.span, format!("`{}` is a coordinate; a parameter value must be constant", id.name));
                None
            }
            Value::Coord(c) if c.0 == u32::MAX => None,
            Value::Coord(c) => Some((Expr::Coord(c), Some(self.coords[c.index()].dim))),
            Value::Cyclic(c) if c.0 == u32::MAX => None,
            Value::Cyclic(c) => Some((Expr::Cyclic(c), Some(self.cyclics[c.index()].dim))),
        }
    }

    /// Resolves and dimension-checks an expression. Returns `None` after reporting an error;
    /// both operands of a binary operator are checked before giving up, so one run reports
    /// every error.
    fn expr(&mut self, e: &ast::Expr, scope: Scope) -> Option<(Expr, Dm)> {
        match &e.kind {
            ExprKind::Number { value, unit } => match unit {
                None if *value == 0.0 => Some((Expr::Num(0.0), None)),
                None => Some((Expr::Num(*value), Some(Dim::NONE))),
                Some(u) => match units::resolve(u) {
                    Ok((f, d)) if (value * f).is_finite() => Some((Expr::Num(value * f), Some(d))),
                    Ok(_) => {
                        self.error(e.span, "number out of range once converted to SI");
                        None
                    }
                    Err(d) => {
                        self.diags.push(d);
                        None
                    }
                },
            },
            ExprKind::Name(id) => self.lookup(id, scope),
            ExprKind::Neg(a) => {
                let (a, d) = self.expr(a, scope)?;
                Some((Expr::Neg(Box::new(a)), d))
            }
            ExprKind::Call(f, a) => {
                let arg = self.expr(a, scope);
                let func = match f.name.as_str() {
                    "sin" => ir::Func::Sin,
                    "cos" => ir::Func::Cos,
                    "tan" => ir::Func::Tan,
                    "sqrt" => ir::Func::Sqrt,
                    "exp" => ir::Func::Exp,
                    "ln" => ir::Func::Ln,
                    "abs" => ir::Func::Abs,
                    _ => {
                        let mut d = Diagnostic::error(f.span, format!("unknown function `{}`", f.name));
                        d = match closest(&f.name, FUNCTIONS) {
                            Some(s) => d.with_help(format!("did you mean `{s}`?")),
                            None => d.with_help(format!("the functions are {}", FUNCTIONS.join(", "))),
                        };
                        self.diags.push(d);
                        return None;
                    }
                };
                let (arg, d) = arg?;
                let out = match func {
                    ir::Func::Abs => d,
                    ir::Func::Sqrt => match d {
                        None => None,
                        Some(d) if d.mass % 2 == 0 && d.length % 2 == 0 && d.time % 2 == 0 => {
                            Some(Dim::new(d.mass / 2, d.length / 2, d.time / 2))
                        }
                        Some(d) => {
                            self.error(a.span, format!("`sqrt` needs even dimension exponents, found {}", describe(d)));
                            return None;
                        }
                    },
                    _ => {
                        if let Some(d) = d
                            && !d.is_none()
                        {
                            self.error(
                                a.span,
                                format!("the argument of `{}` must be dimensionless, found {}", f.name, describe(d)),
                            );
                            return None;
                        }
                        Some(Dim::NONE)
                    }
                };
                Some((Expr::Call(func, Box::new(arg)), out))
            }
            ExprKind::Binary(op, a, b) => {
                let l = self.expr(a, scope);
                let r = self.expr(b, scope);
                let ((l, ld), (r, rd)) = (l?, r?);
                let (bl, br) = (Box::new(l), Box::new(r));
                match op {
                    BinOp::Add | BinOp::Sub => {
                        let d = match (ld, rd) {
                            (Some(x), Some(y)) if x != y => {
                                let verb = if *op == BinOp::Add { "add" } else { "subtract" };
                                let msg =
                                    format!("dimension mismatch: cannot {verb} {} and {}", describe(x), describe(y));
                                let diag = Diagnostic::error(e.span, msg)
                                    .with_label(a.span, describe(x))
                                    .with_label(b.span, describe(y));
                                self.diags.push(diag);
                                return None;
                            }
                            (Some(x), _) => Some(x),
                            (None, y) => y,
                        };
                        let ex = if *op == BinOp::Add { Expr::Add(bl, br) } else { Expr::Sub(bl, br) };
                        Some((ex, d))
                    }
                    BinOp::Mul | BinOp::Div => {
                        let divide = *op == BinOp::Div;
                        let d = match (ld, rd) {
                            (Some(x), Some(y)) => match units::dim_combine(x, y, divide) {
                                Some(d) => Some(d),
                                None => {
                                    self.error(e.span, "dimension exponent out of range");
                                    return None;
                                }
                            },
                            _ => None,
                        };
                        let ex = if divide { Expr::Div(bl, br) } else { Expr::Mul(bl, br) };
                        Some((ex, d))
                    }
                    BinOp::Pow => {
                        if contains_params(&br) || contains_coords(&br) {
                            self.error(b.span, "an exponent must be a constant number");
                            return None;
                        }
                        if let Some(rd) = rd
                            && !rd.is_none()
                        {
                            self.error(b.span, format!("an exponent must be dimensionless, found {}", describe(rd)));
                            return None;
                        }
                        let k = br.eval_params(&[]);
                        let d = match ld {
                            Some(d) if !d.is_none() => {
                                let ki = k.round();
                                if (k - ki).abs() > 1e-12 || ki.abs() > 12.0 {
                                    self.error(b.span, format!("the base has dimension {}, so the exponent must be a small integer, found {k}", describe(d)));
                                    return None;
                                }
                                match units::dim_pow(d, ki as i32) {
                                    Some(d) => Some(d),
                                    None => {
                                        self.error(e.span, "dimension exponent out of range");
                                        return None;
                                    }
                                }
                            }
                            other => other,
                        };
                        Some((Expr::Pow(bl, br), d))
                    }
                }
            }
        }
    }

    /// An expression of dimension `want` (a bare 0 fits), anything in scope.
    fn expect(&mut self, e: &ast::Expr, want: Dim, what: &str) -> Option<Expr> {
        let (x, d) = self.expr(e, Scope::Any)?;
        if let Some(d) = d
            && d != want
        {
            self.error(e.span, format!("{what} must be {}, found {}", describe(want), describe(d)));
            return None;
        }
        Some(x)
    }

    /// Like [`Self::expect`], and the expression must not depend on coordinates.
    fn expect_const(&mut self, e: &ast::Expr, want: Dim, what: &str) -> Option<Expr> {
        let x = self.expect(e, want, what)?;
        if contains_coords(&x) {
            self.error(e.span, format!("{what} must be made of parameters only, not coordinates"));
            return None;
        }
        Some(x)
    }

    fn vector(&mut self, v: &[ast::Expr; 3], what: &str) -> Option<[Expr; 3]> {
        let x = self.expect(&v[0], Dim::LENGTH, what);
        let y = self.expect(&v[1], Dim::LENGTH, what);
        let z = self.expect(&v[2], Dim::LENGTH, what);
        Some([x?, y?, z?])
    }

    /// Named arguments against a list of (name, dimension, required); unknown, duplicate,
    /// positional and missing arguments are errors. The result is in list order.
    fn named_args(
        &mut self,
        args: &[ast::Arg],
        spec: &[(&str, Dim, bool)],
        what: &str,
        at: Span,
    ) -> Option<Vec<Option<Expr>>> {
        let mut out: Vec<Option<Expr>> = vec![None; spec.len()];
        let mut seen: Vec<Option<Span>> = vec![None; spec.len()];
        let mut ok = true;
        for a in args {
            let Some(name) = &a.name else {
                self.error(a.span, format!("arguments of {what} are named: write `NAME = value`")).help =
                    Some(format!(
                        "the names are {}",
                        spec.iter().map(|s| format!("`{}`", s.0)).collect::<Vec<_>>().join(", ")
                    ));
                ok = false;
                continue;
            };
            let Some(i) = spec.iter().position(|s| s.0 == name.name) else {
                let mut d = Diagnostic::error(name.span, format!("unknown argument `{}` of {what}", name.name));
                d = match closest(&name.name, spec.iter().map(|s| s.0)) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!(
                        "the arguments are {}",
                        spec.iter().map(|s| format!("`{}`", s.0)).collect::<Vec<_>>().join(", ")
                    )),
                };
                self.diags.push(d);
                ok = false;
                continue;
            };
            if let Some(first) = seen[i] {
                let d = Diagnostic::error(name.span, format!("argument `{}` is given twice", name.name))
                    .with_label(first, "first given here");
                self.diags.push(d);
                ok = false;
                continue;
            }
            seen[i] = Some(name.span);
            match self.expect_const(&a.value, spec[i].1, &format!("`{}`", name.name)) {
                Some(x) => out[i] = Some(x),
                None => ok = false,
            }
        }
        for (i, s) in spec.iter().enumerate() {
            if s.2 && seen[i].is_none() {
                self.error(at, format!("{what} needs the argument `{}`", s.0));
                ok = false;
            }
        }
        ok.then_some(out)
    }

    // ---- bodies ------------------------------------------------------------------------------

    fn body(&mut self, b: &ast::BodyDecl) -> Option<ir::Body> {
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let (mut mass, mut inertia, mut position, mut rotations, mut frames) =
            (None, None, None, Vec::new(), Vec::new());
        let mut ok = true;
        for entry in &b.entries {
            let key = match entry {
                ast::BodyEntry::Mass(..) => "mass",
                ast::BodyEntry::Inertia(..) => "inertia",
                ast::BodyEntry::Position(..) => "position",
                ast::BodyEntry::Rotation(..) => "rotation",
            };
            if let Some(&first) = seen.get(key) {
                let d = Diagnostic::error(entry.span(), format!("`{key}` is given twice in body `{}`", b.name.name))
                    .with_label(first, "first given here");
                self.diags.push(d);
                ok = false;
                continue;
            }
            seen.insert(key, entry.span());
            match entry {
                ast::BodyEntry::Mass(e, _) => match self.expect_const(e, Dim::MASS, "the mass") {
                    Some(m) => {
                        let v = m.eval_params(&self.param_values());
                        match values::mass(&b.name.name, v) {
                            None => mass = Some(m),
                            Some(complaint) => {
                                self.complain(e.span, complaint);
                                ok = false;
                            }
                        }
                    }
                    None => ok = false,
                },
                ast::BodyEntry::Inertia(args, span) => match self.inertia(args, *span, &b.name.name) {
                    Some(i) => inertia = Some(i),
                    None => ok = false,
                },
                ast::BodyEntry::Position(v, _) => match self.vector(v, "a position") {
                    Some(p) => position = Some(p),
                    None => ok = false,
                },
                ast::BodyEntry::Rotation(rots, _) => {
                    let mut frame_names: BTreeMap<&str, Span> = BTreeMap::new();
                    for (i, r) in rots.iter().enumerate() {
                        let axis = match r.axis.name.as_str() {
                            "rotx" | "roll" => ir::Axis::X,
                            "roty" | "pitch" | "spin" => ir::Axis::Y,
                            _ => ir::Axis::Z,
                        };
                        match self.expect(&r.angle, Dim::NONE, "a rotation angle") {
                            Some(angle) => rotations.push(ir::Rotation { axis, angle }),
                            None => ok = false,
                        }
                        if let Some(f) = &r.frame {
                            if let Some(&first) = frame_names.get(f.name.as_str()) {
                                let d = Diagnostic::error(f.span, format!("frame `{}` is named twice", f.name))
                                    .with_label(first, "first named here");
                                self.diags.push(d);
                                ok = false;
                            } else {
                                frame_names.insert(&f.name, f.span);
                                frames.push(ir::SubFrame { name: f.name.clone(), after: i + 1 });
                            }
                        }
                    }
                }
            }
        }
        for key in ["mass", "inertia", "position"] {
            if !seen.contains_key(key) {
                self.error(b.name.span, format!("body `{}` has no `{key}`", b.name.name));
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        Some(ir::Body {
            name: b.name.name.clone(),
            mass: mass?,
            inertia: inertia?,
            position: position?,
            rotations,
            frames,
        })
    }

    fn inertia(&mut self, args: &[ast::Arg], span: Span, body: &str) -> Option<[[Expr; 3]; 3]> {
        const I: Dim = Dim::INERTIA;
        // Principal names Jx, Jy, Jz are the diagonal Ixx, Iyy, Izz.
        let spec: [(&str, Dim, bool); 9] = [
            ("Jx", I, false),
            ("Jy", I, false),
            ("Jz", I, false),
            ("Ixx", I, false),
            ("Iyy", I, false),
            ("Izz", I, false),
            ("Ixy", I, false),
            ("Ixz", I, false),
            ("Iyz", I, false),
        ];
        let got = self.named_args(args, &spec, "`inertia`", span)?;
        let mut ok = true;
        for k in 0..3 {
            if got[k].is_some() && got[k + 3].is_some() {
                self.error(span, format!("`{}` and `{}` are the same component", spec[k].0, spec[k + 3].0));
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        let take = |i: usize| got[i].clone().unwrap_or(Expr::Num(0.0));
        let diag = |k: usize| {
            if got[k].is_some() { take(k) } else { take(k + 3) }
        };
        let (xx, yy, zz, xy, xz, yz) = (diag(0), diag(1), diag(2), take(6), take(7), take(8));
        let m = [[xx, xy.clone(), xz.clone()], [xy, yy, yz.clone()], [xz, yz, zz]];
        let vals = self.param_values();
        let n = m.each_ref().map(|r| r.each_ref().map(|e| e.eval_params(&vals)));
        if let Some(complaint) = values::inertia(body, &n, "at the default parameters") {
            self.complain(span, complaint);
            return None;
        }
        Some(m)
    }

    // ---- elements ----------------------------------------------------------------------------

    fn point(&mut self, p: &ast::Point) -> Option<ir::Point> {
        let frame = match &p.frame {
            ast::FrameRef::Track(_) => Some(ir::FrameRef::Track),
            ast::FrameRef::Body { body, frame } => self.body_frame(body, frame.as_ref()),
        };
        let offset = match &p.offset {
            Some(v) => self.vector(v, "a point's coordinate"),
            None => Some([Expr::Num(0.0), Expr::Num(0.0), Expr::Num(0.0)]),
        };
        Some(ir::Point { frame: frame?, offset: offset? })
    }

    fn find_body(&mut self, body: &ast::Ident) -> Option<ir::BodyId> {
        match self.body_index.get(&body.name) {
            Some((id, _)) if id.0 == u32::MAX => None, // the body itself was rejected
            Some((id, _)) => Some(*id),
            None => {
                let mut d = Diagnostic::error(body.span, format!("unknown body `{}`", body.name));
                let names: Vec<&str> = self.body_index.keys().map(String::as_str).collect();
                if let Some(s) = closest(&body.name, names) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                } else if self.values.contains_key(&body.name) {
                    d = d.with_help(format!("`{}` is a value, not a body", body.name));
                }
                self.diags.push(d);
                None
            }
        }
    }

    fn body_frame(&mut self, body: &ast::Ident, frame: Option<&ast::Ident>) -> Option<ir::FrameRef> {
        let id = self.find_body(body)?;
        let b = &self.bodies[id.index()];
        let after = match frame {
            None => b.rotations.len(),
            Some(f) => match b.frames.iter().find(|sf| sf.name == f.name) {
                Some(sf) => sf.after,
                None => {
                    let mut d = Diagnostic::error(f.span, format!("body `{}` has no frame `{}`", body.name, f.name));
                    let names: Vec<&str> = b.frames.iter().map(|sf| sf.name.as_str()).collect();
                    d = match closest(&f.name, names.iter().copied()) {
                        Some(s) => d.with_help(format!("did you mean `{s}`?")),
                        None => d.with_help(
                            "name a frame with `as NAME` after a rotation: `rotation yaw(psi) as box spin(beta)`",
                        ),
                    };
                    self.diags.push(d);
                    return None;
                }
            },
        };
        Some(ir::FrameRef::Body { body: id, after })
    }

    fn element(&mut self, e: &ast::ElementDecl) -> Option<ir::Element> {
        let a = self.point(&e.a);
        let b = self.point(&e.b);
        let (kind, word, coef_dim, comps) = match e.kind {
            ast::ElementKind::Spring => (ir::ElementKind::Spring, "stiffness", Dim::STIFFNESS, ["kx", "ky", "kz"]),
            ast::ElementKind::Damper => (ir::ElementKind::Damper, "coefficient", Dim::DAMPING, ["cx", "cy", "cz"]),
        };
        let kind_name = if kind == ir::ElementKind::Spring { "a spring" } else { "a damper" };
        let axis = e.along.as_ref().map(|a| match a.name.as_str() {
            "x" => ir::Axis::X,
            "y" => ir::Axis::Y,
            _ => ir::Axis::Z,
        });
        let direction = match (&e.law, axis) {
            (ast::Law::Scalar { keyword, .. } | ast::Law::Components { keyword, .. }, _) if keyword.name != word => {
                self.error(keyword.span, format!("{kind_name} takes `{word}`, not `{}`", keyword.name));
                None
            }
            (ast::Law::Scalar { value, .. }, Some(axis)) => {
                let c = self.expect_const(value, coef_dim, &format!("the {word}"));
                c.map(|c| ir::Direction::Axis(axis, ir::Characteristic::Linear(c)))
            }
            (ast::Law::Scalar { value, .. }, None) => {
                self.error(value.span, format!("{kind_name} needs an axis (`along x`) or three components (`{word} ({} = .., {} = .., {} = ..)`)", comps[0], comps[1], comps[2]));
                None
            }
            (ast::Law::Components { args, span, .. }, None) => {
                let spec = [(comps[0], coef_dim, false), (comps[1], coef_dim, false), (comps[2], coef_dim, false)];
                let got = self.named_args(args, &spec, &format!("a 3-D {word}"), *span)?;
                if got.iter().all(Option::is_none) {
                    self.error(*span, format!("a 3-D {word} needs at least one component"));
                    return None;
                }
                let c = |i: usize| got[i].clone().unwrap_or(Expr::Num(0.0));
                Some(ir::Direction::Diagonal([c(0), c(1), c(2)]))
            }
            (ast::Law::Components { span, .. }, Some(_)) => {
                self.error(*span, format!("a 3-D {word} takes no axis: drop `along`, or give one {word}"));
                None
            }
            (ast::Law::DeadBand { span, .. } | ast::Law::Table { span, .. }, _) if kind == ir::ElementKind::Damper => {
                self.error(*span, "a damper takes a linear `coefficient` only");
                None
            }
            (ast::Law::DeadBand { span, .. } | ast::Law::Table { span, .. }, None) => {
                self.error(*span, "a nonlinear characteristic needs an axis (`along x`)");
                None
            }
            (ast::Law::DeadBand { args, span }, Some(axis)) => {
                let spec = [
                    ("clearance", Dim::LENGTH, true),
                    ("stiffness", Dim::STIFFNESS, true),
                    ("smoothing", Dim::LENGTH, false),
                ];
                let got = self.named_args(args, &spec, "`deadband`", *span)?;
                let (clearance, stiffness, smoothing) = (got[0].clone()?, got[1].clone()?, got[2].clone());
                if let Some(complaint) = values::clearance(clearance.eval_params(&self.param_values())) {
                    self.complain(*span, complaint);
                    return None;
                }
                if let Some(complaint) =
                    smoothing.as_ref().and_then(|e| values::smoothing(e.eval_params(&self.param_values())))
                {
                    self.complain(*span, complaint);
                    return None;
                }
                Some(ir::Direction::Axis(axis, ir::Characteristic::DeadBand { clearance, stiffness, smoothing }))
            }
            (ast::Law::Table { rows, span }, Some(axis)) => {
                self.table(rows, *span).map(|t| ir::Direction::Axis(axis, ir::Characteristic::Table(t)))
            }
        };
        let (a, b) = (a?, b?);
        if a.frame == b.frame
            && a.frame != ir::FrameRef::Track
            && let (ir::FrameRef::Body { body, .. }, ir::FrameRef::Body { .. }) = (&a.frame, &b.frame)
        {
            let name = self.bodies[body.index()].name.clone();
            self.error(e.b.span, format!("`{}` connects body `{name}` to itself", e.name.name));
            return None;
        }
        if a.frame == ir::FrameRef::Track && b.frame == ir::FrameRef::Track {
            self.error(e.b.span, format!("`{}` connects the track to itself", e.name.name));
            return None;
        }
        Some(ir::Element { name: e.name.name.clone(), kind, a, b, direction: direction? })
    }

    fn table(&mut self, rows: &[(ast::Expr, ast::Expr)], span: Span) -> Option<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        let mut ok = true;
        for (u, f) in rows {
            let uu = self.expect(u, Dim::LENGTH, "a table displacement");
            let ff = self.expect(f, Dim::FORCE, "a table force");
            let (Some(uu), Some(ff)) = (uu, ff) else {
                ok = false;
                continue;
            };
            if contains_params(&uu) || contains_params(&ff) || contains_coords(&uu) || contains_coords(&ff) {
                self.error(u.span.to(f.span), "table entries must be numbers (with units), not parameters");
                ok = false;
                continue;
            }
            out.push((uu.eval_params(&[]), ff.eval_params(&[])));
        }
        if !ok {
            return None;
        }
        if out.len() < 2 {
            self.error(span, "a force table needs at least two rows");
            return None;
        }
        for (i, w) in out.windows(2).enumerate() {
            if w[1].0 <= w[0].0 {
                self.error(rows[i + 1].0.span, "table displacements must increase strictly");
                return None;
            }
        }
        Some(out)
    }

    // ---- wheelsets ---------------------------------------------------------------------------

    fn wheelset(&mut self, w: &ast::WheelsetDecl) -> Option<ir::Wheelset> {
        let body = self.find_body(&w.body);
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut ok = true;
        let (mut half_gauge, mut radius, mut profile, mut load, mut creep) = (None, None, None, None, None);
        let (mut spin_creep, mut grav) = (false, false);
        let mut creep_entry = None;
        for entry in &w.entries {
            let key = entry.keyword();
            if let Some(&first) = seen.get(key) {
                let d = Diagnostic::error(entry.span(), format!("`{key}` is given twice in this wheelset"))
                    .with_label(first, "first given here");
                self.diags.push(d);
                ok = false;
                continue;
            }
            seen.insert(key, entry.span());
            match entry {
                ast::WheelsetEntry::HalfGauge(e, _) => half_gauge = self.positive_length(e, "the half gauge"),
                ast::WheelsetEntry::Radius(e, _) => radius = self.positive_length(e, "the rolling radius"),
                ast::WheelsetEntry::ProfileCone(e, _) => {
                    profile = self.expect_const(e, Dim::NONE, "the conicity").map(ir::Profile::Cone)
                }
                ast::WheelsetEntry::ProfileTable(path, _) => {
                    profile =
                        self.read_table(path).map(|samples| ir::Profile::Table { path: path.value.clone(), samples });
                }
                ast::WheelsetEntry::Load(e, _) => load = self.expect_const(e, Dim::FORCE, "the normal load"),
                ast::WheelsetEntry::Creep { law, args, span } => {
                    creep_entry = Some((law, *span));
                    creep = self.creep(law, args, *span);
                }
                ast::WheelsetEntry::SpinCreep(on, _) => spin_creep = *on,
                ast::WheelsetEntry::GravitationalStiffness(on, _) => grav = *on,
            }
            let failed = match entry {
                ast::WheelsetEntry::HalfGauge(..) => half_gauge.is_none(),
                ast::WheelsetEntry::Radius(..) => radius.is_none(),
                ast::WheelsetEntry::ProfileCone(..) | ast::WheelsetEntry::ProfileTable(..) => profile.is_none(),
                ast::WheelsetEntry::Load(..) => load.is_none(),
                ast::WheelsetEntry::Creep { .. } => creep.is_none(),
                _ => false,
            };
            ok &= !failed;
        }
        for key in ["half_gauge", "radius", "profile", "creep"] {
            if !seen.contains_key(key) {
                self.error(w.body.span, format!("the wheelset on `{}` has no `{key}`", w.body.name));
                ok = false;
            }
        }
        if let (Some((law, span)), None) = (creep_entry, &load)
            && law.name != "linear"
            && law.name != "dry_friction"
            && CREEP_LAWS.contains(&law.name.as_str())
            && !seen.contains_key("load")
        {
            self.error(span, format!("creep law `{}` needs the normal load: add `load 60 kN` (per wheel)", law.name));
            ok = false;
        }
        if grav && !seen.contains_key("load") {
            let at = seen.get("gravitational_stiffness").copied().unwrap_or(w.body.span);
            self.error(at, "`gravitational_stiffness on` needs the normal load of a wheel").help =
                Some("add `load 60 kN` (the vertical load per wheel) to this wheelset".into());
            ok = false;
        }
        if !ok {
            return None;
        }
        Some(ir::Wheelset {
            body: body?,
            half_gauge: half_gauge?,
            radius: radius?,
            profile: profile?,
            normal_load: load,
            creep: creep?,
            spin_creep,
            gravitational_stiffness: grav,
        })
    }

    fn positive_length(&mut self, e: &ast::Expr, what: &str) -> Option<Expr> {
        let x = self.expect_const(e, Dim::LENGTH, what)?;
        match values::positive_length(what, x.eval_params(&self.param_values())) {
            None => Some(x),
            Some(complaint) => {
                self.complain(e.span, complaint);
                None
            }
        }
    }

    fn read_table(&mut self, path: &ast::StrLit) -> Option<Vec<(f64, f64)>> {
        match (self.tables)(path.span, &path.value) {
            Ok(rows) if rows.len() >= 2 => Some(rows),
            Ok(_) => {
                self.error(path.span, format!("`{}` needs at least two rows", path.value));
                None
            }
            Err(msg) => {
                self.error(path.span, msg);
                None
            }
        }
    }

    fn creep(&mut self, law: &ast::Ident, args: &[ast::Arg], span: Span) -> Option<ir::CreepLaw> {
        const N: Dim = Dim::FORCE;
        const NM: Dim = Dim::new(1, 2, -2);
        const NM2: Dim = Dim::new(1, 3, -2);
        const PA: Dim = Dim::new(1, -1, -2);
        const L: Dim = Dim::LENGTH;
        const ONE: Dim = Dim::NONE;
        let what = format!("creep law `{}`", law.name);
        match law.name.as_str() {
            "linear" if args.iter().all(|a| a.name.is_none()) => {
                // linear(f) or linear(f11, f22, f23[, f33]).
                let dims: &[Dim] = match args.len() {
                    1 => &[N],
                    3 => &[N, N, NM],
                    4 => &[N, N, NM, NM2],
                    _ => {
                        self.error(span, "`linear` takes one coefficient `linear(f)` or three or four: `linear(f11, f22, f23[, f33])`");
                        return None;
                    }
                };
                let names = ["f11", "f22", "f23", "f33"];
                let mut got = Vec::new();
                for (i, (a, d)) in args.iter().zip(dims).enumerate() {
                    got.push(self.expect_const(
                        &a.value,
                        *d,
                        &format!("`{}`", if args.len() == 1 { "f" } else { names[i] }),
                    ));
                }
                let got: Option<Vec<Expr>> = got.into_iter().collect();
                let got = got?;
                let zero = Expr::Num(0.0);
                Some(match got.len() {
                    1 => {
                        ir::CreepLaw::Linear { f11: got[0].clone(), f22: got[0].clone(), f23: zero.clone(), f33: zero }
                    }
                    3 => ir::CreepLaw::Linear {
                        f11: got[0].clone(),
                        f22: got[1].clone(),
                        f23: got[2].clone(),
                        f33: zero,
                    },
                    _ => ir::CreepLaw::Linear {
                        f11: got[0].clone(),
                        f22: got[1].clone(),
                        f23: got[2].clone(),
                        f33: got[3].clone(),
                    },
                })
            }
            "linear" => {
                let spec =
                    [("f", N, false), ("f11", N, false), ("f22", N, false), ("f23", NM, false), ("f33", NM2, false)];
                let got = self.named_args(args, &spec, &what, span)?;
                let zero = || Expr::Num(0.0);
                match (&got[0], &got[1], &got[2]) {
                    (Some(f), None, None) => Some(ir::CreepLaw::Linear {
                        f11: f.clone(),
                        f22: f.clone(),
                        f23: got[3].clone().unwrap_or_else(zero),
                        f33: got[4].clone().unwrap_or_else(zero),
                    }),
                    (None, Some(f11), Some(f22)) => Some(ir::CreepLaw::Linear {
                        f11: f11.clone(),
                        f22: f22.clone(),
                        f23: got[3].clone().unwrap_or_else(zero),
                        f33: got[4].clone().unwrap_or_else(zero),
                    }),
                    _ => {
                        self.error(span, "`linear` needs either `f` or both `f11` and `f22`");
                        None
                    }
                }
            }
            "kalker" => {
                let spec = [("E", PA, true), ("nu", ONE, true), ("wheel_radius", L, true), ("rail_radius", L, true)];
                let got = self.named_args(args, &spec, &what, span)?;
                Some(ir::CreepLaw::Kalker {
                    young: got[0].clone()?,
                    poisson: got[1].clone()?,
                    wheel_radius_transverse: got[2].clone()?,
                    rail_radius: got[3].clone()?,
                })
            }
            "dry_friction" | "saturating" | "polach" | "shen_hedrick_elkins" | "vermeulen_johnson" => {
                let spec: &[(&str, Dim, bool)] = match law.name.as_str() {
                    // Seed stability-of-locomotives: X = -f ξx - f1 ξx², Y = -f ξy - f1 ψ ξx².
                    "dry_friction" => &[("f", N, true), ("f1", N, true)],
                    "polach" => &[("f", N, true), ("mu", ONE, true), ("k_a", ONE, false), ("k_s", ONE, false)],
                    _ => &[("f", N, true), ("mu", ONE, true)],
                };
                let got = self.named_args(args, spec, &what, span)?;
                let args = spec.iter().zip(got).filter_map(|(s, g)| g.map(|g| (s.0.to_string(), g))).collect();
                Some(ir::CreepLaw::Nonlinear { law: law.name.clone(), args })
            }
            _ => {
                let mut d = Diagnostic::error(law.span, format!("unknown creep law `{}`", law.name));
                d = match closest(&law.name, CREEP_LAWS) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("the creep laws are {}", CREEP_LAWS.join(", "))),
                };
                self.diags.push(d);
                None
            }
        }
    }

    // ---- inputs, mirror ----------------------------------------------------------------------

    fn input(&mut self, i: &ast::InputDecl) -> Option<ir::Input> {
        // The value's dimension: the lateral offset is a length, the load variation relative.
        let (kind, value_dim) = match i.kind.name.as_str() {
            "lateral" => (ir::InputKind::Lateral, Dim::LENGTH),
            "load" => (ir::InputKind::Load, Dim::NONE),
            _ => {
                let mut d = Diagnostic::error(i.kind.span, format!("unknown input kind `{}`", i.kind.name));
                d = match closest(&i.kind.name, INPUT_KINDS) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("the input kinds are: {}", INPUT_KINDS.join(", "))),
                };
                self.diags.push(d);
                return None;
            }
        };
        let signal = match &i.signal {
            ast::Signal::Sine(args, span) => {
                let spec = [("amplitude", value_dim, true), ("wavelength", Dim::LENGTH, true)];
                let got = self.named_args(args, &spec, "`sine`", *span)?;
                let (amplitude, wavelength) = (got[0].clone()?, got[1].clone()?);
                let values = self.param_values();
                if let Some(complaint) = values::wavelength(wavelength.eval_params(&values)) {
                    self.complain(*span, complaint);
                    return None;
                }
                if kind == ir::InputKind::Load
                    && let Some(complaint) = values::load_amplitude(amplitude.eval_params(&values))
                {
                    let at = args.iter().find(|x| x.name.as_ref().is_some_and(|n| n.name == "amplitude"));
                    self.complain(at.map_or(*span, |x| x.value.span), complaint);
                    return None;
                }
                ir::Signal::Sine { amplitude, wavelength }
            }
            ast::Signal::Samples(path, _) => {
                let samples = self.read_table(path)?;
                if samples.windows(2).any(|w| w[1].0 <= w[0].0) {
                    self.error(path.span, format!("the distances in `{}` must increase strictly", path.value));
                    return None;
                }
                if kind == ir::InputKind::Load
                    && let Some(&(x, v)) = samples.iter().find(|s| s.1.is_nan() || s.1 <= -1.0)
                {
                    self.error(
                        path.span,
                        format!(
                            "the relative load variation in `{}` is {v} at x = {x} m; it must be above -1",
                            path.value
                        ),
                    )
                    .help = Some("the samples are relative: N(t) = N0 (1 + value(x)) must stay positive".into());
                    return None;
                }
                ir::Signal::Samples { path: path.value.clone(), samples }
            }
        };
        Some(ir::Input { name: i.name.name.clone(), kind, signal })
    }

    fn mirror_coord(&mut self, id: &ast::Ident) -> Option<ir::CoordId> {
        match self.values.get(&id.name).map(|d| d.value) {
            Some(Value::Coord(c)) if c.0 != u32::MAX => Some(c),
            Some(Value::Coord(_)) => None,
            _ => {
                let mut d = Diagnostic::error(id.span, format!("`{}` is not a position coordinate", id.name));
                let names: Vec<&str> = self.coords.iter().map(|c| c.name.as_str()).collect();
                if let Some(s) = closest(&id.name, names) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.diags.push(d);
                None
            }
        }
    }
}

/// The unit of a parameter's value as written (`kN/mm`), or empty when it has none or the
/// value is an expression of several quantities.
fn unit_text(e: &ast::Expr) -> String {
    match &e.kind {
        ExprKind::Number { unit: Some(u), .. } => u.text(),
        ExprKind::Neg(a) => unit_text(a),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_single_edits() {
        assert_eq!(edit_distance("gamma", "gama"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(closest("gama", ["m", "gamma", "J"]), Some("gamma"));
        assert_eq!(closest("zzz", ["m", "gamma"]), None);
    }

    /// A default over earlier parameters keeps its expression (the `let` substituted), so that
    /// a caller can re-evaluate it; a default of numbers and constants keeps `None`.
    #[test]
    fn a_derived_default_keeps_its_expression_and_follows_given_values() {
        let src = "model derived {
  param a = 2 m
  let twice = 2 * a
  param b = twice + 1 m
  param c = 3 mm * pi
  coord y : m
  body x { mass 1 kg  inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2)  position (a + b + c, y, 0) }
}
";
        let model = crate::load_source("derived.rail", src).unwrap_or_else(|r| panic!("{}", r.render())).model;
        let [a, b, c] = [&model.params[0], &model.params[1], &model.params[2]];
        assert_eq!((a.name.as_str(), b.name.as_str(), c.name.as_str()), ("a", "b", "c"));
        assert_eq!(a.default, None, "a plain number");
        assert_eq!(c.default, None, "numbers and pi only: no parameter to follow");
        // b = 2 a + 1 m, the let `twice` substituted.
        let want = Expr::Add(
            Box::new(Expr::Mul(Box::new(Expr::Num(2.0)), Box::new(Expr::Param(ir::ParamId(0))))),
            Box::new(Expr::Num(1.0)),
        );
        assert_eq!(b.default.as_ref(), Some(&want));
        // At the defaults b = 2·2 + 1 = 5 m (small integers: exact in f64); c = 3 mm · π
        // whatever a is (to round-off of the unit factor, 1e-18 m ≈ 1e-16 relative).
        assert_eq!(b.value, 5.0);
        let c_si = c.value;
        assert!((c_si - 3e-3 * std::f64::consts::PI).abs() < 1e-18, "{c_si}");
        assert_eq!(model.param_values_from(&[None, None, None]), model.param_values());
        assert_eq!(model.param_values_from(&[Some(5.0), None, None]), vec![5.0, 11.0, c_si]);
        // A given b wins over its default.
        assert_eq!(model.param_values_from(&[Some(5.0), Some(4.0), None]), vec![5.0, 4.0, c_si]);
    }
}
