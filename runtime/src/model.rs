//! The traits every rail model implements, generated (compiled Rust) or interpreted (tape).
//!
//! Matrices cross these traits as row-major `n × n` slices so that generated code and the
//! tape need no matrix type; the allocating conveniences in [`LinearExt`] return nalgebra
//! matrices. The `*_into` methods are required and must not allocate.

use nalgebra::DMatrix;

/// Names, units and parameters of a model.
pub trait Model {
    /// The model's name (from `model NAME` in the source).
    fn name(&self) -> &str;
    /// Number of position coordinates n (cyclic coordinates eliminated).
    fn n_coords(&self) -> usize;
    fn coord_name(&self, i: usize) -> &str;
    /// `m` or `rad`.
    fn coord_unit(&self, i: usize) -> &str;
    fn n_params(&self) -> usize;
    fn param_name(&self, i: usize) -> &str;
    /// SI unit of the parameter, e.g. `kg/s^2`.
    fn param_unit(&self, i: usize) -> &str;
    /// Current value of parameter `i`, SI.
    fn param(&self, i: usize) -> f64;
    fn set_param(&mut self, i: usize, value: f64);
    /// Index of the forward-speed parameter, if the model has one.
    fn speed_index(&self) -> Option<usize>;
    /// Optimisation bounds `(lo, hi)` of parameter `i`, SI (`param NAME = .. in LO .. HI`).
    fn param_bounds(&self, i: usize) -> Option<(f64, f64)> {
        let _ = i;
        None
    }

    fn param_index(&self, name: &str) -> Option<usize> {
        (0..self.n_params()).find(|&i| self.param_name(i) == name)
    }
    fn coord_index(&self, name: &str) -> Option<usize> {
        (0..self.n_coords()).find(|&i| self.coord_name(i) == name)
    }
    /// Sets a parameter by name; `Err` names the unknown parameter.
    fn set_param_by_name(&mut self, name: &str, value: f64) -> Result<(), UnknownParam> {
        let i = self.param_index(name).ok_or_else(|| UnknownParam(name.to_string()))?;
        self.set_param(i, value);
        Ok(())
    }
    /// Current forward speed, m/s (0 when the model has none).
    fn speed(&self) -> f64 {
        self.speed_index().map_or(0.0, |i| self.param(i))
    }
    fn set_speed(&mut self, v: f64) {
        if let Some(i) = self.speed_index() {
            self.set_param(i, v);
        }
    }
    fn coord_names(&self) -> Vec<String> {
        (0..self.n_coords()).map(|i| self.coord_name(i).to_string()).collect()
    }
    fn param_names(&self) -> Vec<String> {
        (0..self.n_params()).map(|i| self.param_name(i).to_string()).collect()
    }
}

/// A parameter name that the model does not have.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownParam(pub String);

impl std::fmt::Display for UnknownParam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the model has no parameter `{}`", self.0)
    }
}
impl std::error::Error for UnknownParam {}

/// What is known about the mass matrix M(q, t) from the structure of its expressions (not from
/// its values), so that [`crate::first_order::FirstOrder`] can solve `M q̈ = h` more cheaply.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MassStructure {
    /// Nothing known: factor M at every evaluation.
    #[default]
    General,
    /// Only diagonal entries can be nonzero (they may depend on q and t): divide.
    Diagonal,
    /// M depends on the parameters only (not on q or t); parameters change only through
    /// `&mut self`, so a factorisation stays valid until then.
    Constant,
    /// Both: one division per coordinate by entries that change only with the parameters.
    ConstantDiagonal,
}

impl MassStructure {
    /// From the two structural facts.
    pub fn new(constant: bool, diagonal: bool) -> MassStructure {
        match (constant, diagonal) {
            (false, false) => MassStructure::General,
            (false, true) => MassStructure::Diagonal,
            (true, false) => MassStructure::Constant,
            (true, true) => MassStructure::ConstantDiagonal,
        }
    }
    pub fn is_diagonal(self) -> bool {
        matches!(self, MassStructure::Diagonal | MassStructure::ConstantDiagonal)
    }
    pub fn is_constant(self) -> bool {
        matches!(self, MassStructure::Constant | MassStructure::ConstantDiagonal)
    }
}

/// The nonlinear equations of motion in mass-matrix form, `M(q, t) q̈ = h(q, q̇, t)`.
pub trait SecondOrder: Model {
    /// Writes M(q, t), row-major n × n, into `m`.
    fn mass_into(&self, t: f64, q: &[f64], m: &mut [f64]);
    /// Writes h(q, q̇, t) into `h` (length n).
    fn forcing_into(&self, t: f64, q: &[f64], qd: &[f64], h: &mut [f64]);
    /// The structure of M. A wrong claim gives wrong accelerations, so the default claims
    /// nothing; generated models and the tape report what their mass expressions guarantee.
    fn mass_structure(&self) -> MassStructure {
        MassStructure::General
    }
    /// For a model whose M is constant and diagonal ([`MassStructure::ConstantDiagonal`]):
    /// writes the accelerations q̈ᵢ = hᵢ / mᵢᵢ into `qdd` in one pass and returns true — the
    /// same divisions of the same values as `forcing_into` followed by dividing by
    /// `mass_into`'s diagonal, bit for bit, without h stored and read back in between. The
    /// default returns false (not provided; `qdd` untouched); generated models with such an M
    /// provide it. The caller must have checked M's diagonal for zeros
    /// ([`crate::first_order::FirstOrder`] does, once per parameter change).
    fn accelerations_into(&self, _t: f64, _q: &[f64], _qd: &[f64], _qdd: &mut [f64]) -> bool {
        false
    }
}

/// Every output of a model at one point, for comparing backends (generated code, the tape,
/// direct evaluation): sets the parameters `p` by index, then returns
/// `[M, h, linear M, B, C, then ∂M/∂p_i, ∂B/∂p_i, ∂C/∂p_i for every parameter]`. The buffers
/// start as NaN, so an entry a backend forgets to write shows.
pub fn outputs_at<M: SecondOrder + Linear + ?Sized>(
    model: &mut M,
    p: &[f64],
    q: &[f64],
    qd: &[f64],
    t: f64,
) -> Vec<Vec<f64>> {
    for (i, &v) in p.iter().enumerate() {
        model.set_param(i, v);
    }
    let n = model.n_coords();
    let buf = |len| vec![f64::NAN; len];
    let (mut m, mut h) = (buf(n * n), buf(n));
    model.mass_into(t, q, &mut m);
    model.forcing_into(t, q, qd, &mut h);
    let (mut lm, mut lb, mut lc) = (buf(n * n), buf(n * n), buf(n * n));
    model.linear_into(&mut lm, &mut lb, &mut lc);
    let mut out = vec![m, h, lm, lb, lc];
    for i in 0..p.len() {
        let (mut dm, mut db, mut dc) = (buf(n * n), buf(n * n), buf(n * n));
        model.linear_param_derivative_into(i, &mut dm, &mut db, &mut dc);
        out.extend([dm, db, dc]);
    }
    out
}

/// The linear equations about the undisturbed motion, `M q̈ + B q̇ + C q = 0`, at the current
/// parameter values (the forward speed among them), and their parameter derivatives.
pub trait Linear: Model {
    /// Writes M, B, C (row-major n × n each).
    fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]);
    /// Writes ∂M/∂p, ∂B/∂p, ∂C/∂p for parameter `p`.
    fn linear_param_derivative_into(&self, p: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]);
}

/// The linear matrices and their force structure (seed wheelset-lyapunov-stability §5):
/// `B = D + G` (dissipative: symmetric, gyroscopic: skew), `C = K + N` (potential: symmetric,
/// circulatory: skew).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearMatrices {
    pub m: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
}

impl LinearMatrices {
    pub fn n(&self) -> usize {
        self.m.nrows()
    }
    /// Dissipative part, (B + Bᵀ)/2.
    pub fn d(&self) -> DMatrix<f64> {
        (&self.b + self.b.transpose()) * 0.5
    }
    /// Gyroscopic part, (B − Bᵀ)/2.
    pub fn g(&self) -> DMatrix<f64> {
        (&self.b - self.b.transpose()) * 0.5
    }
    /// Potential part, (C + Cᵀ)/2.
    pub fn k(&self) -> DMatrix<f64> {
        (&self.c + self.c.transpose()) * 0.5
    }
    /// Circulatory part, (C − Cᵀ)/2.
    pub fn n_circ(&self) -> DMatrix<f64> {
        (&self.c - self.c.transpose()) * 0.5
    }
}

/// Allocating conveniences over [`Linear`].
pub trait LinearExt: Linear {
    fn linear(&self) -> LinearMatrices {
        let n = self.n_coords();
        let (mut m, mut b, mut c) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
        self.linear_into(&mut m, &mut b, &mut c);
        LinearMatrices {
            m: DMatrix::from_row_slice(n, n, &m),
            b: DMatrix::from_row_slice(n, n, &b),
            c: DMatrix::from_row_slice(n, n, &c),
        }
    }
    fn linear_param_derivative(&self, p: usize) -> LinearMatrices {
        let n = self.n_coords();
        let (mut m, mut b, mut c) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
        self.linear_param_derivative_into(p, &mut m, &mut b, &mut c);
        LinearMatrices {
            m: DMatrix::from_row_slice(n, n, &m),
            b: DMatrix::from_row_slice(n, n, &b),
            c: DMatrix::from_row_slice(n, n, &c),
        }
    }
}
impl<T: Linear + ?Sized> LinearExt for T {}
