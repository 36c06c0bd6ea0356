//! The validated model IR: what every later stage (derivation, code generation, the CLI) reads.
//!
//! After validation holds:
//! - every name is resolved to a typed index (`ParamId`, `CoordId`, `CyclicId`, `BodyId`, ...);
//!   `let` definitions are substituted away, so expressions mention only parameters,
//!   coordinates, cyclic coordinates, constants and time;
//! - every numeric value is in SI units (angles in radians) and every expression has been
//!   dimension-checked (the dimension of each parameter and coordinate is recorded);
//! - masses are positive and inertia tensors are symmetric positive definite at the default
//!   parameter values; every cyclic coordinate has a steady rate;
//! - spans of every item live in the side table [`Spans`], so a later stage can still point a
//!   diagnostic at the source line (see [`crate::diag`]).
//!
//! Conventions: the inertial frame has x forward along the track, y lateral to the left,
//! z up; gravity (when declared) acts along −z. Rotation sequences are intrinsic: the body
//! frame is `R = R1 · R2 · … · Rn`, each `Ri` an elementary rotation about the current axis.

use serde::{Deserialize, Serialize};

use crate::diag::Span;

macro_rules! id_type {
    ($($(#[$doc:meta])* $name:ident;)*) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub u32);
        impl $name {
            /// The index into the owning vector of [`Model`].
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    )*};
}

id_type! {
    /// Index into [`Model::params`].
    ParamId;
    /// Index into [`Model::coords`] (position coordinates, the unknowns of the equations).
    CoordId;
    /// Index into [`Model::cyclics`].
    CyclicId;
    /// Index into [`Model::bodies`].
    BodyId;
    /// Index into [`Model::elements`].
    ElementId;
    /// Index into [`Model::wheelsets`].
    WheelsetId;
    /// Index into [`Model::inputs`].
    InputId;
}

/// Physical dimension as integer exponents of mass, length and time (angles are dimensionless).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Dim {
    pub mass: i8,
    pub length: i8,
    pub time: i8,
}

// `mul`/`div` combine dimensions by value; `std::ops` traits would suggest numeric products.
#[allow(clippy::should_implement_trait)]
impl Dim {
    pub const NONE: Dim = Dim::new(0, 0, 0);
    pub const MASS: Dim = Dim::new(1, 0, 0);
    pub const LENGTH: Dim = Dim::new(0, 1, 0);
    pub const TIME: Dim = Dim::new(0, 0, 1);
    pub const VELOCITY: Dim = Dim::new(0, 1, -1);
    pub const FORCE: Dim = Dim::new(1, 1, -2);
    pub const INERTIA: Dim = Dim::new(1, 2, 0);
    pub const STIFFNESS: Dim = Dim::new(1, 0, -2);
    pub const DAMPING: Dim = Dim::new(1, 0, -1);

    pub const fn new(mass: i8, length: i8, time: i8) -> Dim {
        Dim { mass, length, time }
    }
    pub fn mul(self, o: Dim) -> Dim {
        Dim::new(self.mass + o.mass, self.length + o.length, self.time + o.time)
    }
    pub fn div(self, o: Dim) -> Dim {
        Dim::new(self.mass - o.mass, self.length - o.length, self.time - o.time)
    }
    pub fn powi(self, k: i8) -> Dim {
        Dim::new(self.mass * k, self.length * k, self.time * k)
    }
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
}

impl std::fmt::Display for Dim {
    /// Prints the dimension in base SI units, e.g. `kg*m/s^2`, or `1` when dimensionless.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (sym, e) in [("kg", self.mass), ("m", self.length), ("s", self.time)] {
            let part = |e: i8| {
                if e == 1 { sym.to_string() } else { format!("{sym}^{e}") }
            };
            match e.cmp(&0) {
                std::cmp::Ordering::Greater => num.push(part(e)),
                std::cmp::Ordering::Less => den.push(part(-e)),
                std::cmp::Ordering::Equal => {}
            }
        }
        let num = if num.is_empty() { "1".to_string() } else { num.join("*") };
        match den.len() {
            0 => write!(f, "{num}"),
            1 => write!(f, "{num}/{}", den[0]),
            _ => write!(f, "{num}/({})", den.join("*")),
        }
    }
}

/// Elementary functions allowed in expressions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Sqrt,
    Exp,
    Ln,
    Abs,
}

/// Named constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Constant {
    /// π.
    Pi,
    /// Standard gravity, 9.80665 m/s².
    Gravity,
}

impl Constant {
    pub fn value(self) -> f64 {
        match self {
            Constant::Pi => std::f64::consts::PI,
            Constant::Gravity => 9.80665,
        }
    }
}

/// A resolved expression; numbers are in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expr {
    Num(f64),
    Const(Constant),
    Param(ParamId),
    Coord(CoordId),
    Cyclic(CyclicId),
    /// Time t, in seconds.
    Time,
    Neg(Box<Expr>),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, Box<Expr>),
    Pow(Box<Expr>, Box<Expr>),
    Call(Func, Box<Expr>),
}

impl Expr {
    /// The parameters the expression mentions, sorted, without repeats.
    pub fn params(&self) -> Vec<ParamId> {
        fn walk(e: &Expr, out: &mut Vec<ParamId>) {
            match e {
                Expr::Param(p) => out.push(*p),
                Expr::Num(_) | Expr::Const(_) | Expr::Coord(_) | Expr::Cyclic(_) | Expr::Time => {}
                Expr::Neg(a) | Expr::Call(_, a) => walk(a, out),
                Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
                    walk(a, out);
                    walk(b, out);
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out.sort();
        out.dedup();
        out
    }

    /// Evaluates with parameter values `params`, all coordinates and time at zero.
    /// Used for defaults, bounds and the positivity checks of validation.
    pub fn eval_params(&self, params: &[f64]) -> f64 {
        self.eval(&|_| 0.0, params)
    }

    /// Evaluates with the given parameter values; `coord` gives coordinates (position and
    /// cyclic) and time, none of which appear in parameter-only expressions.
    pub fn eval(&self, leaf: &dyn Fn(&Expr) -> f64, params: &[f64]) -> f64 {
        use Expr::*;
        match self {
            Num(v) => *v,
            Const(c) => c.value(),
            Param(p) => params[p.index()],
            Coord(_) | Cyclic(_) | Time => leaf(self),
            Neg(a) => -a.eval(leaf, params),
            Add(a, b) => a.eval(leaf, params) + b.eval(leaf, params),
            Sub(a, b) => a.eval(leaf, params) - b.eval(leaf, params),
            Mul(a, b) => a.eval(leaf, params) * b.eval(leaf, params),
            Div(a, b) => a.eval(leaf, params) / b.eval(leaf, params),
            Pow(a, b) => a.eval(leaf, params).powf(b.eval(leaf, params)),
            Call(f, a) => {
                let x = a.eval(leaf, params);
                match f {
                    Func::Sin => x.sin(),
                    Func::Cos => x.cos(),
                    Func::Tan => x.tan(),
                    Func::Sqrt => x.sqrt(),
                    Func::Exp => x.exp(),
                    Func::Ln => x.ln(),
                    Func::Abs => x.abs(),
                }
            }
        }
    }
}

/// A parameter: a named constant of the model that stays symbolic in generated code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: String,
    /// Default value in SI units.
    pub value: f64,
    pub dim: Dim,
    /// The unit the author wrote (for display), e.g. `kN/mm`; SI values are in `value`.
    pub unit: String,
    /// Optimisation bounds in SI units, from `in LO..HI`.
    pub bounds: Option<(f64, f64)>,
    /// Doc comment (`///` lines before the declaration), trimmed.
    pub doc: Option<String>,
    /// True for the one parameter declared with `speed`: the forward speed.
    pub is_speed: bool,
    /// The default as written, over earlier parameters (`let`s substituted), when it uses any
    /// (`param b = 2*a`): a caller that changes `a` re-evaluates `b` from it
    /// ([`Model::param_values_from`]). `None` when the default is made of numbers and constants
    /// only; `value` is always the default evaluated at the defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub default: Option<Expr>,
}

/// A position coordinate: one unknown of the equations of motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coord {
    pub name: String,
    /// `m` for lengths, `rad` for angles.
    pub dim: Dim,
    pub unit: String,
    pub doc: Option<String>,
}

/// A cyclic coordinate, eliminated by Routh's method; `rate` is its velocity in the
/// undisturbed motion (an expression of parameters only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cyclic {
    pub name: String,
    pub dim: Dim,
    pub unit: String,
    pub rate: Expr,
    /// True for the forward coordinate (the one the `track` frame follows).
    pub forward: bool,
    pub doc: Option<String>,
}

/// Axis of an elementary rotation or of an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// One elementary rotation of a body's rotation sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rotation {
    pub axis: Axis,
    pub angle: Expr,
}

/// A named sub-frame of a body: the body frame after the first `after` rotations of its
/// sequence (e.g. the axle boxes of a wheelset: yawed and rolled, not spun).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubFrame {
    pub name: String,
    pub after: usize,
}

/// A rigid body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    pub name: String,
    pub mass: Expr,
    /// Inertia tensor about the centre of mass in the body frame, row-major 3×3, symmetric.
    pub inertia: [[Expr; 3]; 3],
    /// Centre of mass in the inertial frame.
    pub position: [Expr; 3],
    pub rotations: Vec<Rotation>,
    pub frames: Vec<SubFrame>,
}

/// The frame an attachment point is given in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameRef {
    /// The track frame: inertial axes, origin at the forward coordinate's position `(s, 0, 0)`
    /// (or at the inertial origin when the model has no forward coordinate).
    Track,
    /// A body frame; `after` is how many rotations of the body's sequence apply
    /// (`rotations.len()` for the full body frame, less for a sub-frame).
    Body { body: BodyId, after: usize },
}

/// A point fixed in a frame, coordinates in that frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub frame: FrameRef,
    pub offset: [Expr; 3],
}

/// A force characteristic of a spring (force against extension along the axis).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Characteristic {
    /// F = k·u.
    Linear(Expr),
    /// No force for |u| ≤ clearance, k·(|u| − clearance)·sign(u) beyond (the flange). With a
    /// smoothing length ε the corners are rounded (see dsl/LANGUAGE.md "Elements"): |x| becomes
    /// sqrt(x² + ε²) in the dead-band potential, so the force is smooth and tends to the sharp
    /// dead band as ε → 0.
    DeadBand {
        clearance: Expr,
        stiffness: Expr,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        smoothing: Option<Expr>,
    },
    /// Piecewise-linear F(u) through the points (u_i, F_i), SI, u strictly increasing;
    /// extrapolated linearly with the end slopes.
    Table(Vec<(f64, f64)>),
}

/// What an element acts along.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// One axis of the second point's frame, with one characteristic.
    Axis(Axis, Characteristic),
    /// A 3-D element: independent linear coefficients along x, y, z of the second point's frame.
    Diagonal([Expr; 3]),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementKind {
    /// Potential Π = ∫F du (½ k u² when linear); u the relative displacement of `a` from `b`.
    Spring,
    /// Dissipation Φ = ½ c u̇²; `Characteristic::Linear(c)` or `Direction::Diagonal`.
    Damper,
}

/// A spring or damper between two points. The relative displacement is
/// `u = (r_a − r_b) · e`, with `e` an axis of `b`'s frame, measured from the undisturbed place
/// (so the stiffness acts on deviations only; preload is not modelled).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Element {
    pub name: String,
    pub kind: ElementKind,
    pub a: Point,
    pub b: Point,
    pub direction: Direction,
}

/// Wheel profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// Conical: rolling radius r = r0 + γ·y on the left wheel (r0 − γ·y on the right).
    Cone(Expr),
    /// Tabulated rolling-radius difference Δr(y) of the left wheel (SI), right wheel mirrored;
    /// from a CSV of `y, dr` pairs.
    Table { path: String, samples: Vec<(f64, f64)> },
}

/// Creep law: forces from creepages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CreepLaw {
    /// Carter/Kalker linear: X = −f11 ξx, Y = −f22 ξy − f23 φ, Mz = f23 ξy − f33 φ.
    /// `linear(f)` gives f11 = f22 = f, f23 = f33 = 0.
    Linear { f11: Expr, f22: Expr, f23: Expr, f33: Expr },
    /// Kalker's linear theory from the Hertz ellipse: Young's modulus, Poisson's ratio,
    /// wheel transverse radius of curvature and rail head radius (SI).
    Kalker { young: Expr, poisson: Expr, wheel_radius_transverse: Expr, rail_radius: Expr },
    /// A nonlinear law by name with its arguments (e.g. `dry_friction(f, f1)`,
    /// `saturating(f, mu)`, `polach(...)`), interpreted by the derivation.
    Nonlinear { law: String, args: Vec<(String, Expr)> },
}

/// A wheel-rail contact pair (a wheelset) on a body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wheelset {
    pub body: BodyId,
    /// Half distance between the contact points, d.
    pub half_gauge: Expr,
    /// Nominal rolling radius, r0.
    pub radius: Expr,
    pub profile: Profile,
    /// Normal load per wheel, N: the vertical wheel load (needed by Kalker and the nonlinear
    /// laws, by `gravitational_stiffness on` and by `load` inputs; validation guarantees it is
    /// there in those cases).
    pub normal_load: Option<Expr>,
    pub creep: CreepLaw,
    /// Include spin creepage (the f23/f33 terms). Default false.
    pub spin_creep: bool,
    /// Include the normal forces of the contacts (their lateral and longitudinal components
    /// give the gravitational stiffness). Default false.
    pub gravitational_stiffness: bool,
}

/// A signal along the track entering the model, a function of the distance travelled x.
/// Its value has the dimension its [`InputKind`] gives (m for `Lateral`, 1 for `Load`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// a·sin(2π x / L), x the distance travelled.
    Sine { amplitude: Expr, wavelength: Expr },
    /// Samples (x, value) from a CSV file, interpolated linearly in x.
    Samples { path: String, samples: Vec<(f64, f64)> },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    /// Lateral track irregularity: the rails' lateral offset at distance x (m).
    Lateral,
    /// Relative variation of the normal load (dimensionless): every wheelset's wheel load is
    /// `N(t) = N0 (1 + Σ signal(x))`, N0 its `load`, x the distance travelled at the wheelset.
    /// Validation guarantees every wheelset has a `load` when the model has a load input, and a
    /// sine's amplitude has |a| < 1 (samples > −1), so N(t) stays positive.
    Load,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Input {
    pub name: String,
    pub kind: InputKind,
    pub signal: Signal,
}

/// A mirror pair for subsystem splitting: `a ↔ sign·b`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MirrorPair {
    pub a: CoordId,
    pub b: CoordId,
    /// +1 or −1.
    pub sign: i8,
}

/// Spans of every item, by id (`Spans::params[i]` is the span of `Model::params[i]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Spans {
    pub model: Span,
    pub params: Vec<Span>,
    pub coords: Vec<Span>,
    pub cyclics: Vec<Span>,
    pub bodies: Vec<Span>,
    pub elements: Vec<Span>,
    pub wheelsets: Vec<Span>,
    pub inputs: Vec<Span>,
    pub gravity: Option<Span>,
}

/// One source file taking part in the model (the main file first, then includes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SourceFile {
    pub path: String,
    pub text: String,
}

/// A validated model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub name: String,
    pub title: String,
    pub params: Vec<Param>,
    /// The forward speed parameter (declared with `speed`), if any.
    pub speed: Option<ParamId>,
    pub coords: Vec<Coord>,
    pub cyclics: Vec<Cyclic>,
    pub bodies: Vec<Body>,
    pub elements: Vec<Element>,
    pub wheelsets: Vec<Wheelset>,
    pub inputs: Vec<Input>,
    /// Gravitational acceleration along −z, when declared.
    pub gravity: Option<Expr>,
    pub mirror: Vec<MirrorPair>,
    pub spans: Spans,
    pub sources: Vec<SourceFile>,
}

impl Model {
    pub fn param_id(&self, name: &str) -> Option<ParamId> {
        self.params.iter().position(|p| p.name == name).map(|i| ParamId(i as u32))
    }
    pub fn coord_id(&self, name: &str) -> Option<CoordId> {
        self.coords.iter().position(|c| c.name == name).map(|i| CoordId(i as u32))
    }
    /// Default parameter values, SI, in declaration order.
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }
    /// Parameter values (SI, declaration order) with `given[i]` for every parameter that has
    /// one and, for the others, the default re-evaluated in declaration order from the values
    /// above it: `param b = 2*a` follows a given `a` unless `b` is given itself. With nothing
    /// given this is [`Model::param_values`].
    ///
    /// # Panics
    /// If `given.len()` differs from `self.params.len()` (a caller's bug).
    pub fn param_values_from(&self, given: &[Option<f64>]) -> Vec<f64> {
        assert_eq!(given.len(), self.params.len(), "one entry per parameter");
        let mut values = Vec::with_capacity(self.params.len());
        for (p, g) in self.params.iter().zip(given) {
            // A default uses only parameters declared above it, all already in `values`.
            let v = g.unwrap_or_else(|| p.default.as_ref().map_or(p.value, |e| e.eval_params(&values)));
            values.push(v);
        }
        values
    }
    /// The forward cyclic coordinate, if any.
    pub fn forward(&self) -> Option<CyclicId> {
        self.cyclics.iter().position(|c| c.forward).map(|i| CyclicId(i as u32))
    }
}
