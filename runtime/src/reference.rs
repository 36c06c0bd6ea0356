//! Hand-assembled linear models from the seeds: the oracles the analyses are tested against
//! (and the systems the benchmarks run on) until generated models exist.
//!
//! Each model implements [`Linear`] exactly as a generated model will: M, B, C at the current
//! parameter values, and ∂M/∂p, ∂B/∂p, ∂C/∂p. The matrices are written once, generic over a
//! [`Scalar`]; the derivatives come from evaluating the same assembly on dual numbers, so they
//! are exact (no finite differences) and cannot drift from the matrices.
//!
//! The systems (seed wheelset-lyapunov-stability = "seed 2"):
//! - [`HandModel::suspended_wheelset`]: seed 2 eq. 3, linear creep, axle-box springs;
//! - [`HandModel::free_wheelset`]: the same with `ky = kx = 0` (kinematic oscillation);
//! - [`HandModel::gyroscopic_example`]: seed 2 §5 example 1, `ẍ1 − g ẋ2 − k x1 = 0`,
//!   `ẍ2 + g ẋ1 − k x2 = 0`;
//! - [`HandModel::circulatory_example`]: seed 2 §5 example 2 (eq. 16) with optional damping;
//! - [`HandModel::inverted_top`]: `A ẍ + G ẋ − m g l x = 0`, `G = [[0, Cω], [−Cω, 0]]`;
//! - [`HandModel::wheelset_chain`]: N identical suspended wheelsets coupled to their
//!   neighbours by lateral and yaw springs and lateral dampers (open chain or ring).

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::model::{Linear, Model};

/// The arithmetic the assemblies need; implemented for `f64` and for [`Dual`].
pub trait Scalar:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    fn constant(x: f64) -> Self;
}

impl Scalar for f64 {
    fn constant(x: f64) -> Self {
        x
    }
}

/// A forward-mode dual number `v + d ε`, `ε² = 0`: evaluating an expression on it gives the
/// value and the exact derivative along the seeded direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    pub v: f64,
    pub d: f64,
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual { v: self.v + o.v, d: self.d + o.d }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual { v: self.v - o.v, d: self.d - o.d }
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual { v: self.v / o.v, d: (self.d * o.v - self.v * o.d) / (o.v * o.v) }
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual { v: -self.v, d: -self.d }
    }
}
impl Scalar for Dual {
    fn constant(x: f64) -> Self {
        Dual { v: x, d: 0.0 }
    }
}

/// Which system a [`HandModel`] assembles.
#[derive(Clone, Copy, Debug, PartialEq)]
enum System {
    Wheelset,
    Gyroscopic,
    Circulatory,
    InvertedTop,
    WheelsetChain { wheelsets: usize, ring: bool },
    ChainBlock { mu: f64 },
}

/// A hand-assembled linear model (see the module docs for the systems).
#[derive(Clone, Debug)]
pub struct HandModel {
    name: String,
    system: System,
    coords: Vec<(String, &'static str)>,
    params: Vec<(&'static str, &'static str)>,
    values: Vec<f64>,
    speed: Option<usize>,
}

/// Parameters of the suspended wheelset, in the order of the model's parameter list.
const WHEELSET_PARAMS: [(&str, &str); 10] = [
    ("m", "kg"),
    ("J", "kg*m^2"),
    ("r0", "m"),
    ("d", "m"),
    ("gamma", "1"),
    ("f", "N"),
    ("ky", "N/m"),
    ("kx", "N/m"),
    ("b", "m"),
    ("V", "m/s"),
];

/// DESIGN.md's wheelset values: m, J, r0, d, γ, f, ky, kx, b, V.
const WHEELSET_DEFAULTS: [f64; 10] = [1500.0, 800.0, 0.45, 0.75, 0.05, 6.0e6, 1.0e6, 1.0e6, 1.0, 30.0];

impl HandModel {
    /// Seed 2 eq. 3 with DESIGN.md's values (m = 1500 kg, J = 800 kg m², r0 = 0.45 m,
    /// d = 0.75 m, γ = 0.05, f = 6 MN, ky = kx = 1 MN/m, b = 1 m, V = 30 m/s):
    /// `m ÿ + 2f (ẏ/V − ψ) + 2 ky y = 0`, `J ψ̈ + 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ = 0`.
    pub fn suspended_wheelset() -> Self {
        HandModel {
            name: "wheelset_suspended".into(),
            system: System::Wheelset,
            coords: vec![("y".into(), "m"), ("psi".into(), "rad")],
            params: WHEELSET_PARAMS.to_vec(),
            values: WHEELSET_DEFAULTS.to_vec(),
            speed: Some(9),
        }
    }

    /// The suspended wheelset with `ky = kx = 0`.
    pub fn free_wheelset() -> Self {
        let mut w = Self::suspended_wheelset();
        w.name = "wheelset_free".into();
        w.values[6] = 0.0;
        w.values[7] = 0.0;
        w
    }

    /// Seed 2 §5 example 1; parameters `g` (the "speed" the analyses scan) and `k`.
    pub fn gyroscopic_example(g: f64, k: f64) -> Self {
        HandModel {
            name: "gyroscopic_example".into(),
            system: System::Gyroscopic,
            coords: vec![("x1".into(), "m"), ("x2".into(), "m")],
            params: vec![("g", "1/s"), ("k", "1/s^2")],
            values: vec![g, k],
            speed: Some(0),
        }
    }

    /// Seed 2 §5 example 2 (eq. 16) with a damping `c` added on both coordinates:
    /// `ẍ1 + c ẋ1 + k1 x1 − e x2 = 0`, `ẍ2 + c ẋ2 + e x1 + k2 x2 = 0`. No speed parameter.
    pub fn circulatory_example(k1: f64, k2: f64, e: f64, c: f64) -> Self {
        HandModel {
            name: "circulatory_example".into(),
            system: System::Circulatory,
            coords: vec![("x1".into(), "m"), ("x2".into(), "m")],
            params: vec![("k1", "1/s^2"), ("k2", "1/s^2"), ("e", "1/s^2"), ("c", "1/s")],
            values: vec![k1, k2, e, c],
            speed: None,
        }
    }

    /// A heavy top near the upright position: `A ẍ + G ẋ − m g l x = 0` with
    /// `G = [[0, Cω], [−Cω, 0]]`; the spin rate ω is the "speed" parameter.
    pub fn inverted_top(a: f64, c: f64, omega: f64, m: f64, g: f64, l: f64) -> Self {
        HandModel {
            name: "top_inverted".into(),
            system: System::InvertedTop,
            coords: vec![("alpha".into(), "rad"), ("beta".into(), "rad")],
            params: vec![("A", "kg*m^2"), ("C", "kg*m^2"), ("omega", "rad/s"), ("m", "kg"), ("g", "m/s^2"), ("l", "m")],
            values: vec![a, c, omega, m, g, l],
            speed: Some(2),
        }
    }

    /// `wheelsets` identical suspended wheelsets (DESIGN.md's values), coordinates
    /// `y1, psi1, y2, psi2, …`, neighbours joined by a lateral spring `kc`, a yaw spring
    /// `kc_psi` and a lateral damper `cc`; `ring` also joins the last to the first.
    pub fn wheelset_chain(wheelsets: usize, ring: bool) -> Self {
        let mut coords = Vec::with_capacity(2 * wheelsets);
        for i in 1..=wheelsets {
            coords.push((format!("y{i}"), "m"));
            coords.push((format!("psi{i}"), "rad"));
        }
        let mut params = WHEELSET_PARAMS.to_vec();
        params.extend([("kc", "N/m"), ("kc_psi", "N*m/rad"), ("cc", "N*s/m")]);
        let mut values = WHEELSET_DEFAULTS.to_vec();
        values.extend([4.0e5, 2.0e5, 2.0e4]);
        HandModel {
            name: format!("wheelset_chain_{wheelsets}{}", if ring { "_ring" } else { "" }),
            system: System::WheelsetChain { wheelsets, ring },
            coords,
            params,
            values,
            speed: Some(9),
        }
    }

    /// One block of the wheelset chain's exact decomposition: the chain's matrices are
    /// `I⊗M0`, `I⊗B0 + L⊗B1`, `I⊗C0 + L⊗C1` (L the graph Laplacian of the chain,
    /// `B1 = diag(cc, 0)`, `C1 = diag(kc, kc_psi)`), so each eigenvalue μ of L (with an
    /// orthogonal eigenvector) splits off the two-coordinate system
    /// `(M0, B0 + μ B1, C0 + μ C1)`. Same parameters as [`HandModel::wheelset_chain`].
    pub fn chain_block(mu: f64) -> Self {
        let chain = Self::wheelset_chain(1, false);
        HandModel {
            name: format!("wheelset_chain_block_{mu}"),
            system: System::ChainBlock { mu },
            coords: vec![("y".into(), "m"), ("psi".into(), "rad")],
            ..chain
        }
    }

    /// Sets a parameter by name; panics on an unknown name (test and bench set-up only).
    pub fn with(mut self, name: &str, value: f64) -> Self {
        let i = self.param_index(name).unwrap_or_else(|| panic!("{} has no parameter {name}", self.name));
        self.values[i] = value;
        self
    }

    /// Writes M, B, C (row-major, zeroed by the caller) at the parameter values `p`.
    fn assemble<S: Scalar>(&self, p: &[S], m: &mut [S], b: &mut [S], c: &mut [S]) {
        let n = self.coords.len();
        match self.system {
            System::Wheelset => wheelset_block(p, n, 0, m, b, c),
            System::Gyroscopic => {
                // ẍ1 − g ẋ2 − k x1 = 0, ẍ2 + g ẋ1 − k x2 = 0.
                let (g, k) = (p[0], p[1]);
                m[0] = S::constant(1.0);
                m[3] = S::constant(1.0);
                b[1] = -g;
                b[2] = g;
                c[0] = -k;
                c[3] = -k;
            }
            System::Circulatory => {
                // ẍ1 + c ẋ1 + k1 x1 − e x2 = 0, ẍ2 + c ẋ2 + e x1 + k2 x2 = 0.
                let (k1, k2, e, damping) = (p[0], p[1], p[2], p[3]);
                m[0] = S::constant(1.0);
                m[3] = S::constant(1.0);
                b[0] = damping;
                b[3] = damping;
                c[0] = k1;
                c[1] = -e;
                c[2] = e;
                c[3] = k2;
            }
            System::InvertedTop => {
                let (a, cp, omega, mass, g, l) = (p[0], p[1], p[2], p[3], p[4], p[5]);
                m[0] = a;
                m[3] = a;
                b[1] = cp * omega;
                b[2] = -(cp * omega);
                c[0] = -(mass * g * l);
                c[3] = -(mass * g * l);
            }
            System::ChainBlock { mu } => {
                wheelset_block(p, n, 0, m, b, c);
                let mu = S::constant(mu);
                let (kc, kc_psi, cc) = (p[10], p[11], p[12]);
                b[0] = b[0] + mu * cc;
                c[0] = c[0] + mu * kc;
                c[3] = c[3] + mu * kc_psi;
            }
            System::WheelsetChain { wheelsets, ring } => {
                for w in 0..wheelsets {
                    wheelset_block(p, n, 2 * w, m, b, c);
                }
                let (kc, kc_psi, cc) = (p[10], p[11], p[12]);
                let mut edges: Vec<(usize, usize)> = (1..wheelsets).map(|w| (w - 1, w)).collect();
                if ring && wheelsets > 2 {
                    edges.push((wheelsets - 1, 0));
                }
                for (i, j) in edges {
                    couple(c, n, 2 * i, 2 * j, kc);
                    couple(c, n, 2 * i + 1, 2 * j + 1, kc_psi);
                    couple(b, n, 2 * i, 2 * j, cc);
                }
            }
        }
    }
}

/// A coupling element of coefficient `k` between coordinates `a` and `z`: adds
/// `k (q_a − q_z)` to row a and `k (q_z − q_a)` to row z.
fn couple<S: Scalar>(mat: &mut [S], n: usize, a: usize, z: usize, k: S) {
    mat[a * n + a] = mat[a * n + a] + k;
    mat[z * n + z] = mat[z * n + z] + k;
    mat[a * n + z] = mat[a * n + z] - k;
    mat[z * n + a] = mat[z * n + a] - k;
}

/// Seed 2 eq. 3 written into rows/columns `at`, `at + 1` of n × n row-major M, B, C:
/// `m ÿ + 2f (ẏ/V − ψ) + 2 ky y = 0`, `J ψ̈ + 2 f d (d ψ̇/V + γ y/r0) + 2 kx b² ψ = 0`.
fn wheelset_block<S: Scalar>(p: &[S], n: usize, at: usize, m: &mut [S], b: &mut [S], c: &mut [S]) {
    let (mass, j, r0, d, gamma, f, ky, kx, bb, v) = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9]);
    let two = S::constant(2.0);
    let (y, psi) = (at, at + 1);
    m[y * n + y] = mass;
    m[psi * n + psi] = j;
    b[y * n + y] = two * f / v;
    b[psi * n + psi] = two * f * d * d / v;
    c[y * n + y] = two * ky;
    c[y * n + psi] = -(two * f);
    c[psi * n + y] = two * f * d * gamma / r0;
    c[psi * n + psi] = two * kx * bb * bb;
}

impl Model for HandModel {
    fn name(&self) -> &str {
        &self.name
    }
    fn n_coords(&self) -> usize {
        self.coords.len()
    }
    fn coord_name(&self, i: usize) -> &str {
        &self.coords[i].0
    }
    fn coord_unit(&self, i: usize) -> &str {
        self.coords[i].1
    }
    fn n_params(&self) -> usize {
        self.params.len()
    }
    fn param_name(&self, i: usize) -> &str {
        self.params[i].0
    }
    fn param_unit(&self, i: usize) -> &str {
        self.params[i].1
    }
    fn param(&self, i: usize) -> f64 {
        self.values[i]
    }
    fn set_param(&mut self, i: usize, value: f64) {
        self.values[i] = value;
    }
    fn speed_index(&self) -> Option<usize> {
        self.speed
    }
}

impl Linear for HandModel {
    fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
        for buf in [&mut *m, &mut *b, &mut *c] {
            buf.fill(0.0);
        }
        self.assemble(&self.values, m, b, c);
    }

    fn linear_param_derivative_into(&self, p: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
        let n = self.coords.len();
        let seeded: Vec<Dual> =
            self.values.iter().enumerate().map(|(i, &v)| Dual { v, d: if i == p { 1.0 } else { 0.0 } }).collect();
        let zero = Dual::constant(0.0);
        let (mut m, mut b, mut c) = (vec![zero; n * n], vec![zero; n * n], vec![zero; n * n]);
        self.assemble(&seeded, &mut m, &mut b, &mut c);
        for (out, src) in [(dm, &m), (db, &b), (dc, &c)] {
            for (o, s) in out.iter_mut().zip(src.iter()) {
                *o = s.d;
            }
        }
    }
}
