//! The typed, spanned syntax tree of one `.rail` file, as written.
//!
//! After parsing holds: the text matched the grammar; every node carries the [`Span`] of its
//! source text; numbers are parsed to `f64` (units are kept as written, not yet converted);
//! expression trees are at most [`crate::parse::MAX_EXPR_DEPTH`] deep. Nothing is resolved:
//! names are strings, units are words, includes are not yet read.

use serde::Serialize;

use crate::diag::Span;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A string literal (without the quotes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrLit {
    pub value: String,
    pub span: Span,
}

/// One parsed file: either a `model` block, or bare items (an included file).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct File {
    pub model: Option<ModelHeader>,
    pub items: Vec<Item>,
    pub span: Span,
}

/// `model NAME "title" { ... }`: the header; the items are in [`File::items`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelHeader {
    pub name: Ident,
    pub title: Option<StrLit>,
    pub doc: Option<String>,
    pub span: Span,
}

// Items differ in size; the AST is short-lived and small, boxing would only add noise.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Item {
    Include(StrLit, Span),
    /// `param` or `speed`.
    Param(ParamDecl),
    Let(LetDecl),
    Coord(CoordDecl),
    Cyclic(CyclicDecl),
    Gravity(Option<Expr>, Span),
    Body(BodyDecl),
    Element(ElementDecl),
    Wheelset(WheelsetDecl),
    Input(InputDecl),
    Mirror(Vec<MirrorPair>, Span),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Include(_, s) | Item::Gravity(_, s) | Item::Mirror(_, s) => *s,
            Item::Param(p) => p.span,
            Item::Let(l) => l.span,
            Item::Coord(c) => c.span,
            Item::Cyclic(c) => c.span,
            Item::Body(b) => b.span,
            Item::Element(e) => e.span,
            Item::Wheelset(w) => w.span,
            Item::Input(i) => i.span,
        }
    }
}

/// `param NAME = EXPR [in LO .. HI]`, or `speed ...` when `is_speed`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamDecl {
    pub is_speed: bool,
    pub name: Ident,
    pub value: Expr,
    pub bounds: Option<(Expr, Expr)>,
    pub doc: Option<String>,
    pub span: Span,
}

/// `let NAME = EXPR`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LetDecl {
    pub name: Ident,
    pub value: Expr,
    pub doc: Option<String>,
    pub span: Span,
}

/// `coord NAME : UNIT`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoordDecl {
    pub name: Ident,
    pub unit: Unit,
    pub doc: Option<String>,
    pub span: Span,
}

/// `cyclic NAME [: UNIT] [rate EXPR] [forward]` (a missing rate is a validation error).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CyclicDecl {
    pub name: Ident,
    pub unit: Option<Unit>,
    pub rate: Option<Expr>,
    pub forward: Option<Span>,
    pub doc: Option<String>,
    pub span: Span,
}

/// `body NAME { entries }`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodyDecl {
    pub name: Ident,
    pub entries: Vec<BodyEntry>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum BodyEntry {
    Mass(Expr, Span),
    /// `inertia (Jx = .., ...)`: the named components.
    Inertia(Vec<Arg>, Span),
    Position([Expr; 3], Span),
    Rotation(Vec<Rot>, Span),
}

impl BodyEntry {
    pub fn span(&self) -> Span {
        match self {
            BodyEntry::Mass(_, s)
            | BodyEntry::Inertia(_, s)
            | BodyEntry::Position(_, s)
            | BodyEntry::Rotation(_, s) => *s,
        }
    }
}

/// One elementary rotation `yaw(psi) [as NAME]`; `axis` is the word as written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rot {
    pub axis: Ident,
    pub angle: Expr,
    pub frame: Option<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ElementKind {
    Spring,
    Damper,
}

/// `spring|damper NAME P1 -- P2 [along AXIS] LAW`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ElementDecl {
    pub kind: ElementKind,
    pub name: Ident,
    pub a: Point,
    pub b: Point,
    /// The axis word (`x`, `y`, `z`) after `along`.
    pub along: Option<Ident>,
    pub law: Law,
    pub span: Span,
}

/// What the element's coefficient is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Law {
    /// `stiffness EXPR` / `coefficient EXPR` (keyword as written in `keyword`).
    Scalar { keyword: Ident, value: Expr },
    /// `stiffness (kx = .., ky = .., kz = ..)` / `coefficient (cx = .., ...)`.
    Components { keyword: Ident, args: Vec<Arg>, span: Span },
    /// `force deadband(clearance = .., stiffness = ..)`.
    DeadBand { args: Vec<Arg>, span: Span },
    /// `force table(u : F, ...)`.
    Table { rows: Vec<(Expr, Expr)>, span: Span },
}

/// A point: `BODY[.FRAME][(x, y, z)]` or `track[(x, y, z)]`; a missing offset is the origin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    pub frame: FrameRef,
    pub offset: Option<[Expr; 3]>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum FrameRef {
    Track(Span),
    Body { body: Ident, frame: Option<Ident> },
}

/// `wheelset BODY { entries }`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WheelsetDecl {
    pub body: Ident,
    pub entries: Vec<WheelsetEntry>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum WheelsetEntry {
    HalfGauge(Expr, Span),
    Radius(Expr, Span),
    ProfileCone(Expr, Span),
    ProfileTable(StrLit, Span),
    Load(Expr, Span),
    /// `creep LAW(args)`.
    Creep {
        law: Ident,
        args: Vec<Arg>,
        span: Span,
    },
    SpinCreep(bool, Span),
    GravitationalStiffness(bool, Span),
}

impl WheelsetEntry {
    /// The entry's keyword, for "given twice" messages.
    pub fn keyword(&self) -> &'static str {
        match self {
            WheelsetEntry::HalfGauge(..) => "half_gauge",
            WheelsetEntry::Radius(..) => "radius",
            WheelsetEntry::ProfileCone(..) | WheelsetEntry::ProfileTable(..) => "profile",
            WheelsetEntry::Load(..) => "load",
            WheelsetEntry::Creep { .. } => "creep",
            WheelsetEntry::SpinCreep(..) => "spin_creep",
            WheelsetEntry::GravitationalStiffness(..) => "gravitational_stiffness",
        }
    }
    pub fn span(&self) -> Span {
        match self {
            WheelsetEntry::HalfGauge(_, s)
            | WheelsetEntry::Radius(_, s)
            | WheelsetEntry::ProfileCone(_, s)
            | WheelsetEntry::ProfileTable(_, s)
            | WheelsetEntry::Load(_, s)
            | WheelsetEntry::SpinCreep(_, s)
            | WheelsetEntry::GravitationalStiffness(_, s) => *s,
            WheelsetEntry::Creep { span, .. } => *span,
        }
    }
}

/// `input NAME = KIND SIGNAL`; `kind` is the word as written (`lateral`, `load`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InputDecl {
    pub name: Ident,
    pub kind: Ident,
    pub signal: Signal,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Signal {
    /// `sine(amplitude = .., wavelength = ..)`.
    Sine(Vec<Arg>, Span),
    /// `samples("file.csv")`.
    Samples(StrLit, Span),
}

/// `A <-> B` or `A <-> -B`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MirrorPair {
    pub a: Ident,
    pub b: Ident,
    pub negated: bool,
    pub span: Span,
}

/// An argument `[NAME =] EXPR` of a call-like construct.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

/// A unit as written: `kg*m^2` is `[(Mul, kg, 1), (Mul, m, 2)]`; the first factor's op is `Mul`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unit {
    pub factors: Vec<UnitFactor>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitFactor {
    pub divide: bool,
    pub name: Ident,
    pub exponent: i32,
    pub span: Span,
}

impl Unit {
    /// The unit as written, normalised to `a*b^2/c` spacing.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for (i, f) in self.factors.iter().enumerate() {
            if i > 0 {
                s.push(if f.divide { '/' } else { '*' });
            }
            s.push_str(&f.name.name);
            if f.exponent != 1 {
                s.push_str(&format!("^{}", f.exponent));
            }
        }
        s
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

/// An expression with its span.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ExprKind {
    /// A number, possibly with a unit: `1500 kg`, `0.05`.
    Number {
        value: f64,
        unit: Option<Unit>,
    },
    Name(Ident),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `f(x)`; the function name is resolved in validation.
    Call(Ident, Box<Expr>),
}
