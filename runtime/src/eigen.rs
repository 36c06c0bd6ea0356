//! Eigen-analysis of the linear equations `M q̈ + B q̇ + C q = 0` (seed
//! stability-of-locomotives-and-cars: Lyapunov's first method).
//!
//! After this stage: the first-order matrix `A = [[0, I], [−M⁻¹C, −M⁻¹B]]` (state
//! `x = (q, q̇)`, formed by LU solves with M, or divisions when M is diagonal, never an explicit
//! inverse) has been balanced (Parlett–Reinsch), reduced to Hessenberg form and to real Schur
//! form by the Francis double-shift QR, and its eigenvalues, right vectors (`A v = λ v`) and left
//! vectors (`uᴴ A = λ uᴴ`) have been checked: every eigenvalue finite, every residual
//! `‖A v − λ v‖ / (‖A‖ ‖v‖)` below [`RESIDUAL_LIMIT`], the copies of a repeated root spanning its
//! eigenspace. Up to [`SMALL_ORDER`] the QR and the back-substitution are our own ([`hqr`],
//! LAPACK's dlahqr/dtrevc: iteration cap `30·max(10, n)` sweeps per deflation, reported as
//! [`AnalysisError::NoConvergence`]); above it faer's `evd_real` (`Par::Seq`, DESIGN.md
//! "Measured choices"), which stops after its cap without saying so: an unconverged eigenvalue
//! is left as the NaN we fill in beforehand and surfaces here as the same error.
//!
//! Each root is reported with its frequency `|Im λ|/2π` (Hz), damping ratio `−Re λ/|λ|`, the
//! position part of its right vector normalised so the largest component is `1 + 0i`, labelled
//! with coordinate names, and its dominant coordinates.

use std::fmt;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors, EvdParams};
use faer::{MatMut, MatRef, Par, Spec};
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

use crate::model::{Linear, LinearExt, LinearMatrices};

pub mod hqr;

/// A complex number, `f64` parts.
pub type C64 = Complex<f64>;

/// Largest accepted relative eigen-residual. A backward-stable QR gives about n·ε ≈ 1e-14 for
/// the orders rail meets; anything near 1e-8 means the iteration did not converge.
pub const RESIDUAL_LIMIT: f64 = 1e-8;

/// Largest accepted 1-norm condition estimate of the mass matrix M before it counts as
/// singular: beyond it, `M⁻¹C` has lost all but ≈ 3 significant digits.
pub const MASS_CONDITION_LIMIT: f64 = 1e13;

/// A component of a mode shape counts as dominant when its magnitude is at least this
/// fraction of the largest one.
pub const DOMINANT_FRACTION: f64 = 0.3;

/// Why an analysis failed; every variant carries the numbers that locate the failure.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// M cannot be solved with (zero pivot or condition estimate beyond
    /// [`MASS_CONDITION_LIMIT`]).
    SingularMass { condition_estimate: f64, speed: Option<f64> },
    /// The QR iteration did not converge, or its result failed the residual check.
    NoConvergence { order: usize, residual: f64, speed: Option<f64> },
    /// A matrix entry is NaN or infinite.
    NotFinite { matrix: &'static str, row: usize, col: usize, speed: Option<f64> },
    /// Matrices of inconsistent sizes.
    Dimension { what: &'static str, expected: usize, found: usize },
    /// The analysis scans the forward speed, and the model has none.
    NoSpeedParameter { model: String },
    /// A scan range that is empty, reversed or not finite.
    BadRange { lo: f64, hi: f64, reason: &'static str },
    /// Any other bad argument, said in words.
    BadInput(String),
    /// Brent's method did not reach the tolerance.
    NoBracketConvergence { lo: f64, hi: f64, iterations: usize },
    /// The mirror split was asked for, but the matrices are not mirror-symmetric.
    NotSymmetric { matrix: &'static str, coupling: f64, scale: f64 },
    /// The Lyapunov equation has no unique solution: `λ_i + λ_j ≈ 0` for two eigenvalues.
    SingularLyapunov { min_pair_sum: f64 },
}

impl AnalysisError {
    /// Fills in the speed where the failure happened, for errors that can carry one.
    pub fn at_speed(mut self, v: f64) -> Self {
        match &mut self {
            AnalysisError::SingularMass { speed, .. }
            | AnalysisError::NoConvergence { speed, .. }
            | AnalysisError::NotFinite { speed, .. }
                if speed.is_none() =>
            {
                *speed = Some(v);
            }
            _ => {}
        }
        self
    }
}

fn at(speed: &Option<f64>) -> String {
    speed.map_or(String::new(), |v| format!(" at speed {v} m/s"))
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::SingularMass { condition_estimate, speed } => write!(
                f,
                "the mass matrix M is singular{} (condition estimate {condition_estimate:.3e}, limit {MASS_CONDITION_LIMIT:.0e})",
                at(speed)
            ),
            AnalysisError::NoConvergence { order, residual, speed } => write!(
                f,
                "the eigenvalue iteration did not converge for the {order}th-order system{} (relative residual {residual:.3e}, limit {RESIDUAL_LIMIT:.0e})",
                at(speed)
            ),
            AnalysisError::NotFinite { matrix, row, col, speed } => {
                write!(f, "{matrix}[{row}][{col}] is not finite{}", at(speed))
            }
            AnalysisError::Dimension { what, expected, found } => {
                write!(f, "{what}: expected size {expected}, found {found}")
            }
            AnalysisError::NoSpeedParameter { model } => {
                write!(f, "model `{model}` has no speed parameter to scan")
            }
            AnalysisError::BadRange { lo, hi, reason } => write!(f, "bad range {lo}..{hi}: {reason}"),
            AnalysisError::BadInput(s) => f.write_str(s),
            AnalysisError::NoBracketConvergence { lo, hi, iterations } => {
                write!(f, "Brent's method did not converge in {iterations} iterations on [{lo}, {hi}]")
            }
            AnalysisError::NotSymmetric { matrix, coupling, scale } => write!(
                f,
                "{matrix} couples the symmetric and antisymmetric parts ({coupling:.3e} against entries of size {scale:.3e}): the model is not mirror-symmetric at these parameter values"
            ),
            AnalysisError::SingularLyapunov { min_pair_sum } => write!(
                f,
                "the Lyapunov equation is singular: two eigenvalues sum to {min_pair_sum:.3e} (a root on or mirrored across the imaginary axis)"
            ),
        }
    }
}

impl std::error::Error for AnalysisError {}

/// Checks that M, B, C are square, of one size and finite.
pub fn check_matrices(lin: &LinearMatrices) -> Result<usize, AnalysisError> {
    let n = lin.m.nrows();
    for (name, mat) in [("M", &lin.m), ("B", &lin.b), ("C", &lin.c)] {
        if mat.nrows() != n || mat.ncols() != n {
            return Err(AnalysisError::Dimension { what: name, expected: n, found: mat.ncols().max(mat.nrows()) });
        }
        check_finite(name, mat)?;
    }
    Ok(n)
}

fn check_finite(name: &'static str, mat: &DMatrix<f64>) -> Result<(), AnalysisError> {
    for j in 0..mat.ncols() {
        for i in 0..mat.nrows() {
            if !mat[(i, j)].is_finite() {
                return Err(AnalysisError::NotFinite { matrix: name, row: i, col: j, speed: None });
            }
        }
    }
    Ok(())
}

/// The LU factors of M with a 1-norm condition estimate, refusing a singular M.
pub(crate) fn mass_lu(m: &DMatrix<f64>) -> Result<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>, AnalysisError> {
    let lu = m.clone().lu();
    // κ₁(M) = ‖M‖₁ ‖M⁻¹‖₁; the inverse is only formed for this estimate (n ≤ ~50, cheap next
    // to the eigen-problem of order 2n), A itself comes from solves.
    let inv = lu.try_inverse().ok_or(AnalysisError::SingularMass { condition_estimate: f64::INFINITY, speed: None })?;
    let cond = norm1(m) * norm1(&inv);
    if !cond.is_finite() || cond > MASS_CONDITION_LIMIT {
        return Err(AnalysisError::SingularMass { condition_estimate: cond, speed: None });
    }
    Ok(lu)
}

/// The diagonal of `m` when every off-diagonal entry is exactly zero.
fn diagonal(m: &DMatrix<f64>) -> Option<Vec<f64>> {
    let n = m.nrows();
    let off_zero = (0..n).all(|j| (0..n).all(|i| i == j || m[(i, j)] == 0.0));
    off_zero.then(|| (0..n).map(|i| m[(i, i)]).collect())
}

fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// The first-order form `A = [[0, I], [−M⁻¹C, −M⁻¹B]]` of `M q̈ + B q̇ + C q = 0`, state
/// `x = (q, q̇)`, from one LU factorisation of M and solves.
pub fn first_order(lin: &LinearMatrices) -> Result<DMatrix<f64>, AnalysisError> {
    let n = check_matrices(lin)?;
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    if let Some(d) = diagonal(&lin.m) {
        // Diagonal M (every model in models/ about its undisturbed motion): κ₁ = max|mᵢᵢ| /
        // min|mᵢᵢ| exactly, and the solve is a division per row, as the LU would do it.
        let (lo, hi) = d.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), x| (lo.min(x.abs()), hi.max(x.abs())));
        let cond = if lo > 0.0 { hi / lo } else { f64::INFINITY };
        if !cond.is_finite() || cond > MASS_CONDITION_LIMIT {
            return Err(AnalysisError::SingularMass { condition_estimate: cond, speed: None });
        }
        for j in 0..n {
            for (i, &mi) in d.iter().enumerate() {
                a[(n + i, j)] = -(lin.c[(i, j)] / mi);
                a[(n + i, n + j)] = -(lin.b[(i, j)] / mi);
            }
        }
        return Ok(a);
    }
    let lu = mass_lu(&lin.m)?;
    let mut rhs = DMatrix::zeros(n, 2 * n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&lin.c);
    rhs.view_mut((0, n), (n, n)).copy_from(&lin.b);
    if !lu.solve_mut(&mut rhs) {
        return Err(AnalysisError::SingularMass { condition_estimate: f64::INFINITY, speed: None });
    }
    a.view_mut((n, 0), (n, 2 * n)).copy_from(&(-rhs));
    Ok(a)
}

/// Which eigenvectors [`eig`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vectors {
    None,
    Right,
    LeftAndRight,
}

/// Eigenvalues of a real matrix with (optionally) unit-norm right vectors `A v = λ v` and
/// unit-norm left vectors `uᴴ A = λ uᴴ`, as columns, in faer's order (complex pairs adjacent,
/// positive imaginary part first).
#[derive(Clone, Debug)]
pub struct Eigen {
    pub values: Vec<C64>,
    pub right: Option<DMatrix<C64>>,
    pub left: Option<DMatrix<C64>>,
    /// Largest relative residual of the computed vectors (0 when none were computed).
    pub residual: f64,
}

impl Eigen {
    /// `max Re λ` (−∞ for an empty matrix).
    pub fn h_max(&self) -> f64 {
        self.values.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Orders up to which [`eig`] uses our own double-shift QR and back-substitution ([`hqr`])
/// rather than faer's: above it faer's blocked multishift QR wins.
pub const SMALL_ORDER: usize = 150;

/// Eigen-decomposition of a real square matrix: Parlett–Reinsch balancing, Hessenberg
/// reduction and shifted QR, back-transformation, residual check (see the module docs). Up to
/// [`SMALL_ORDER`] the QR is our own [`hqr`]; above it faer's.
pub fn eig(a: &DMatrix<f64>, vectors: Vectors) -> Result<Eigen, AnalysisError> {
    if a.nrows() == a.ncols() && a.nrows() <= SMALL_ORDER {
        return eig_small(a, vectors);
    }
    eig_faer(a, vectors)
}

/// Σ λ = tr A, the check on eigenvalues computed without vectors.
fn check_trace(values: &[C64], trace: f64, norm_a: f64) -> Result<(), AnalysisError> {
    let sum: f64 = values.iter().map(|z| z.re).sum();
    let scale = values.iter().map(|z| z.re.abs()).sum::<f64>().max(norm_a);
    let r = (sum - trace).abs() / scale;
    if r > RESIDUAL_LIMIT {
        return Err(AnalysisError::NoConvergence { order: values.len(), residual: r, speed: None });
    }
    Ok(())
}

/// [`eig`] through faer's `evd_real` for every order and with or without vectors (what [`eig`]
/// uses with vectors; public for the benchmarks that compare it with [`hqr`]).
pub fn eig_faer(a: &DMatrix<f64>, vectors: Vectors) -> Result<Eigen, AnalysisError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(AnalysisError::Dimension { what: "A (square)", expected: n, found: a.ncols() });
    }
    // Balancing loops forever on an infinite entry, so this check comes first.
    check_finite("A", a)?;
    if n == 0 {
        return Ok(Eigen { values: vec![], right: None, left: None, residual: 0.0 });
    }
    // ab = D⁻¹ A D with D = diag(d), a power-of-two scaling: exact in floating point.
    let mut ab = a.clone();
    let d = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut ab);

    let want_right = vectors != Vectors::None;
    let want_left = vectors == Vectors::LeftAndRight;
    let mut s_re = vec![f64::NAN; n];
    let mut s_im = vec![f64::NAN; n];
    let mut ur = DMatrix::<f64>::zeros(if want_right { n } else { 0 }, if want_right { n } else { 0 });
    let mut ul = DMatrix::<f64>::zeros(if want_left { n } else { 0 }, if want_left { n } else { 0 });
    let yes_no = |b: bool| if b { ComputeEigenvectors::Yes } else { ComputeEigenvectors::No };
    let params: Spec<EvdParams, f64> = Spec::default();
    let mut buffer =
        MemBuffer::new(evd::evd_scratch::<f64>(n, yes_no(want_left), yes_no(want_right), Par::Seq, params));
    let a_ref = MatRef::from_column_major_slice(ab.as_slice(), n, n);
    let result = evd::evd_real(
        a_ref,
        faer::diag::DiagMut::from_slice_mut(&mut s_re),
        faer::diag::DiagMut::from_slice_mut(&mut s_im),
        want_left.then(|| MatMut::from_column_major_slice_mut(ul.as_mut_slice(), n, n)),
        want_right.then(|| MatMut::from_column_major_slice_mut(ur.as_mut_slice(), n, n)),
        Par::Seq,
        MemStack::new(&mut buffer),
        params,
    );
    let not_converged = |residual: f64| AnalysisError::NoConvergence { order: n, residual, speed: None };
    if result.is_err() || s_re.iter().chain(s_im.iter()).any(|x| !x.is_finite()) {
        return Err(not_converged(f64::INFINITY));
    }
    let values: Vec<C64> = s_re.iter().zip(&s_im).map(|(&re, &im)| C64::new(re, im)).collect();
    let right = want_right.then(|| (complex_vectors(&ur, &s_im), real_pair_residual(&ab, &ur, &s_re, &s_im, false)));
    let left = want_left.then(|| (complex_vectors(&ul, &s_im), real_pair_residual(&ab, &ul, &s_re, &s_im, true)));
    finish(&ab, &d, values, right, left)
}

/// Our own QR ([`hqr`]), for orders up to [`SMALL_ORDER`]: eigenvalues only by
/// [`hqr::eigenvalues`] (active window, no Schur form), or the Schur form ([`hqr::schur`]) and
/// back-substitution ([`hqr::right_vectors`], [`hqr::left_vectors`]); checked by [`finish`] as
/// faer's results are.
fn eig_small(a: &DMatrix<f64>, vectors: Vectors) -> Result<Eigen, AnalysisError> {
    let n = a.nrows();
    check_finite("A", a)?;
    let mut ab = a.clone();
    let d = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut ab);
    let mut t = ab.clone();
    let not_converged = || AnalysisError::NoConvergence { order: n, residual: f64::INFINITY, speed: None };
    let (values, z) = if vectors == Vectors::None {
        (hqr::eigenvalues(t.as_mut_slice(), n).map_err(|_| not_converged())?, Vec::new())
    } else {
        hqr::schur(t.as_mut_slice(), n).map_err(|_| not_converged())?
    };
    if values.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(not_converged());
    }
    let as_matrix = |columns: Vec<Vec<C64>>| DMatrix::from_fn(n, n, |i, j| columns[j][i]);
    let with_residual = |v: DMatrix<C64>, left: bool| {
        let r = complex_residual(&ab, &values, &v, left);
        (v, r)
    };
    let right = (vectors != Vectors::None)
        .then(|| with_residual(as_matrix(hqr::right_vectors(t.as_slice(), &z, n, &values)), false));
    let left = (vectors == Vectors::LeftAndRight)
        .then(|| with_residual(as_matrix(hqr::left_vectors(t.as_slice(), &z, n, &values)), true));
    finish(&ab, &d, values, right, left)
}

/// The common end of [`eig_faer`] and [`eig_small`]: the vectors of the balanced matrix `ab`
/// (with their unnormalised residuals) are refined where poor, transformed back to A
/// (`v = D w`, `u = D⁻¹ u_b`), normalised, and the whole checked.
fn finish(
    ab: &DMatrix<f64>,
    d: &DVector<f64>,
    values: Vec<C64>,
    right: Option<(DMatrix<C64>, f64)>,
    left: Option<(DMatrix<C64>, f64)>,
) -> Result<Eigen, AnalysisError> {
    let n = ab.nrows();
    let not_converged = |residual: f64| AnalysisError::NoConvergence { order: n, residual, speed: None };
    let norm_a = ab.norm().max(f64::MIN_POSITIVE);
    let mut residual: f64 = 0.0;
    let want_right = right.is_some();
    // Refined where poor or not spanning a repeated root's eigenspace, then back to A:
    // right v = D w (A = D Ab D⁻¹); left u = D⁻¹ u_b, since u_bᴴ Ab = λ u_bᴴ ⇒ (u_bᴴ D⁻¹) A = λ (u_bᴴ D⁻¹).
    let mut finish_side = |(mut v, r): (DMatrix<C64>, f64), left: bool| {
        let mut r = r / norm_a;
        let parallel = parallel_copies(&values, &v, norm_a);
        if r > REFINE_LIMIT || parallel.iter().any(|&p| p) {
            refine_vectors(ab, &values, &mut v, left, &parallel);
            r = complex_residual(ab, &values, &v, left) / norm_a;
        }
        residual = residual.max(r);
        for (i, di) in d.iter().enumerate() {
            v.row_mut(i).scale_mut(if left { 1.0 / *di } else { *di });
        }
        normalise_columns(&mut v);
        v
    };
    let right = right.map(|side| finish_side(side, false));
    let left = left.map(|side| finish_side(side, true));
    if residual.is_nan() || residual > RESIDUAL_LIMIT {
        return Err(not_converged(residual));
    }
    if !want_right {
        // Without vectors, check the eigenvalues against the trace: Σ λ = tr A.
        check_trace(&values, ab.trace(), norm_a)?;
    }
    Ok(Eigen { values, right, left, residual })
}

/// Relative-free residual `max_j ‖A w_j − λ_j w_j‖ / ‖w_j‖` in faer's real layout (a complex
/// pair at j, j+1 stored as real part and imaginary part); for left vectors the residual of
/// `Aᵀ ū = λ̄ ū`, i.e. `uᴴ A = λ uᴴ`.
fn real_pair_residual(a: &DMatrix<f64>, w: &DMatrix<f64>, s_re: &[f64], s_im: &[f64], left: bool) -> f64 {
    let n = a.nrows();
    let aw = if left { a.tr_mul(w) } else { a * w };
    let mut worst: f64 = 0.0;
    let mut j = 0;
    while j < n {
        if s_im[j] == 0.0 {
            let r = (aw.column(j) - w.column(j) * s_re[j]).norm();
            worst = worst.max(r / w.column(j).norm().max(f64::MIN_POSITIVE));
            j += 1;
        } else {
            // A (x + i y) = (a + i b)(x + i y) → A x = a x − b y, A y = b x + a y. For the left
            // vector u = x + i y with uᴴA = λuᴴ: Aᵀ u = λ̄ u → Aᵀ x = a x + b y, Aᵀ y = −b x + a y.
            let (re, im) = (s_re[j], if left { -s_im[j] } else { s_im[j] });
            let (x, y) = (w.column(j), w.column(j + 1));
            let r1 = aw.column(j) - x * re + y * im;
            let r2 = aw.column(j + 1) - x * im - y * re;
            let r = (r1.norm_squared() + r2.norm_squared()).sqrt();
            let size = (x.norm_squared() + y.norm_squared()).sqrt().max(f64::MIN_POSITIVE);
            worst = worst.max(r / size);
            j += 2;
        }
    }
    worst
}

/// Vectors whose relative residual exceeds this are recomputed by inverse iteration.
const REFINE_LIMIT: f64 = 1e-12;

/// Per-column relative-free residual `max_j ‖A v_j − λ_j v_j‖ / ‖v_j‖` of complex vectors (for
/// left vectors, of `Aᵀ u = λ̄ u`, i.e. `uᴴA = λuᴴ`).
fn complex_residual(a: &DMatrix<f64>, values: &[C64], v: &DMatrix<C64>, left: bool) -> f64 {
    // A V (or Aᵀ V) as two real matrix products, then column by column ‖(A V)_j − λ_j v_j‖.
    let (vr, vi) = (v.map(|z| z.re), v.map(|z| z.im));
    let (pr, pi) = if left { (a.tr_mul(&vr), a.tr_mul(&vi)) } else { (a * &vr, a * &vi) };
    let mut worst: f64 = 0.0;
    for (j, &lambda) in values.iter().enumerate() {
        let lam = if left { lambda.conj() } else { lambda };
        let (mut r2, mut x2) = (0.0, 0.0);
        for i in 0..v.nrows() {
            let x = v[(i, j)];
            let r = C64::new(pr[(i, j)], pi[(i, j)]) - lam * x;
            r2 += r.norm_sqr();
            x2 += x.norm_sqr();
        }
        worst = worst.max(r2.sqrt() / x2.sqrt().max(f64::MIN_POSITIVE));
    }
    worst
}

fn column_residual(a: &DMatrix<f64>, lambda: C64, v: &DMatrix<C64>, j: usize, left: bool) -> f64 {
    let n = a.nrows();
    let lam = if left { lambda.conj() } else { lambda };
    let x = v.column(j);
    let mut r2 = 0.0;
    for i in 0..n {
        let mut acc = -lam * x[i];
        for k in 0..n {
            let aik = if left { a[(k, i)] } else { a[(i, k)] };
            acc += x[k] * aik;
        }
        r2 += acc.norm_sqr();
    }
    r2.sqrt() / x.norm().max(f64::MIN_POSITIVE)
}

/// Columns whose vector lies mostly in the span of the vectors of earlier copies of the same
/// eigenvalue: back-substitution from the Schur form with perturbed pivots (LAPACK's dtrevc and
/// ours) gives the copies of a repeated root vectors with good residuals that need not span the
/// eigenspace (nearly parallel, or badly conditioned). A column whose part orthogonal to the
/// earlier copies (Gram–Schmidt) is below half its length is marked, and [`refine_vectors`]
/// recomputes it orthogonal to them. Equal eigenvalues as in [`refine_vectors`].
fn parallel_copies(values: &[C64], v: &DMatrix<C64>, norm: f64) -> Vec<bool> {
    let n = values.len();
    let mut parallel = vec![false; n];
    for j in 0..n {
        let tol = 1e-6 * (values[j].norm() + 1e-12 * norm);
        // Earlier unmarked copies; componentwise first, the cheap test rejects almost every pair.
        let copies: Vec<usize> = (0..j)
            .filter(|&k| {
                let d = values[k] - values[j];
                !parallel[k] && d.re.abs() <= tol && d.im.abs() <= tol && d.norm() <= tol
            })
            .collect();
        if copies.is_empty() {
            continue;
        }
        // Orthonormal basis of the copies' span, then the part of v_j outside it.
        let mut basis: Vec<DVector<C64>> = Vec::with_capacity(copies.len());
        for &k in &copies {
            let mut q = v.column(k).into_owned();
            for b in &basis {
                let p = b.dotc(&q);
                q -= b * p;
            }
            let len = q.norm();
            if len > 1e-8 {
                basis.push(q.unscale(len));
            }
        }
        let x = v.column(j).into_owned();
        let mut rest = x.clone();
        for b in &basis {
            let p = b.dotc(&rest);
            rest -= b * p;
        }
        if rest.norm() < 0.5 * x.norm() {
            parallel[j] = true;
        }
    }
    parallel
}

/// Recomputes the vectors with a poor residual (or marked by [`parallel_copies`]) by inverse iteration on `A − σI`,
/// `σ = λ + 1e-10‖A‖(1 + i)`, orthogonalised against the vectors of (numerically) equal
/// eigenvalues already accepted so that a repeated, non-defective root gets a basis of its
/// eigenspace. faer 0.24's back-substitution from the Schur form divides by differences of
/// eigenvalues without LAPACK's safeguard and returns inaccurate vectors for repeated roots,
/// which rings of identical wheelsets produce; the eigenvalues themselves are unaffected.
/// A defective root (one eigenvector only) keeps the plain inverse-iteration vector.
fn refine_vectors(a: &DMatrix<f64>, values: &[C64], v: &mut DMatrix<C64>, left: bool, parallel: &[bool]) {
    let n = a.nrows();
    let norm = a.norm();
    let op = if left { a.transpose() } else { a.clone() };
    let mut good: Vec<bool> =
        (0..n).map(|j| !parallel[j] && column_residual(a, values[j], v, j, left) / norm <= REFINE_LIMIT).collect();
    let mut cached: Option<(C64, nalgebra::LU<C64, nalgebra::Dyn, nalgebra::Dyn>)> = None;
    for j in 0..n {
        if good[j] {
            continue;
        }
        // The second of a conjugate pair is the conjugate of the first.
        if j > 0 && values[j].im < 0.0 && values[j - 1] == values[j].conj() && good[j - 1] {
            for i in 0..n {
                v[(i, j)] = v[(i, j - 1)].conj();
            }
            good[j] = true;
            continue;
        }
        let lam = if left { values[j].conj() } else { values[j] };
        let sigma = lam + C64::new(1.0, 1.0) * (1e-10 * norm.max(f64::MIN_POSITIVE));
        // The copies of a repeated root share one factorisation.
        let reuse = cached.as_ref().is_some_and(|(s, _)| (s - sigma).norm() <= 1e-6 * (lam.norm() + 1e-12 * norm));
        if !reuse {
            let shifted = DMatrix::from_fn(n, n, |r, c| {
                C64::new(op[(r, c)], 0.0) - if r == c { sigma } else { C64::new(0.0, 0.0) }
            });
            cached = Some((sigma, shifted.lu()));
        }
        let lu = &cached.as_ref().expect("factorised above").1;
        let cluster: Vec<usize> = (0..n)
            .filter(|&k| {
                k != j && good[k] && (values[k] - values[j]).norm() <= 1e-6 * (values[j].norm() + 1e-12 * norm)
            })
            .collect();
        let orthogonalise = |x: &mut nalgebra::DVector<C64>, v: &DMatrix<C64>| {
            for &k in &cluster {
                let q = v.column(k);
                let proj = q.dotc(x) / q.dotc(&q);
                *x -= q * proj;
            }
        };
        let iterate = |orthogonal: bool, v: &DMatrix<C64>| {
            // A fixed, generic start vector (deterministic output).
            let mut x = nalgebra::DVector::from_fn(n, |i, _| {
                C64::new(1.0 + ((7 * i + 3 * j) % 17) as f64 / 17.0, ((5 * i + j) % 11) as f64 / 11.0)
            });
            for _ in 0..3 {
                if orthogonal {
                    orthogonalise(&mut x, v);
                }
                if let Some(y) = lu.solve(&x) {
                    x = y.unscale(y.norm().max(f64::MIN_POSITIVE));
                }
            }
            if orthogonal {
                orthogonalise(&mut x, v);
            }
            let norm_x = x.norm().max(f64::MIN_POSITIVE);
            x.unscale(norm_x)
        };
        let x = iterate(true, v);
        v.set_column(j, &x);
        if column_residual(a, values[j], v, j, left) / norm > REFINE_LIMIT {
            let plain = iterate(false, v);
            v.set_column(j, &plain);
        }
        good[j] = true;
    }
}

/// The unit right eigenvector of `a` for one computed eigenvalue `lambda`, by inverse
/// iteration on `A − σI`, `σ = λ + 1e-10‖A‖(1 + i)` (the offset keeps the LU away from an exact
/// zero pivot; each step multiplies the other eigen-components by `|σ − λ| / |λ_k − σ|`, so
/// three steps leave them at rounding level unless another root lies within ~1e-6‖A‖), with
/// the residual check of [`eig`]. For analyses that need one mode (the critical one) and not
/// the whole eigenvector matrix: one complex LU of order 2n instead of the back-substitution of
/// every vector from the Schur form.
pub fn right_vector(a: &DMatrix<f64>, lambda: C64) -> Result<DVector<C64>, AnalysisError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(AnalysisError::Dimension { what: "A (square)", expected: n, found: a.ncols() });
    }
    check_finite("A", a)?;
    let norm = a.norm().max(f64::MIN_POSITIVE);
    let not_converged = |residual: f64| AnalysisError::NoConvergence { order: n, residual, speed: None };
    if !(lambda.re.is_finite() && lambda.im.is_finite()) {
        return Err(not_converged(f64::INFINITY));
    }
    let sigma = lambda + C64::new(1.0, 1.0) * (1e-10 * norm);
    let shifted =
        DMatrix::from_fn(n, n, |r, c| C64::new(a[(r, c)], 0.0) - if r == c { sigma } else { C64::new(0.0, 0.0) });
    let lu = shifted.lu();
    // The fixed generic start vector of `refine_vectors` (deterministic output).
    let mut x = DVector::from_fn(n, |i, _| C64::new(1.0 + ((7 * i) % 17) as f64 / 17.0, ((5 * i) % 11) as f64 / 11.0));
    for _ in 0..3 {
        let y = lu.solve(&x).ok_or_else(|| not_converged(f64::INFINITY))?;
        x = y.unscale(y.norm().max(f64::MIN_POSITIVE));
    }
    let v = DMatrix::from_column_slice(n, 1, x.as_slice());
    let residual = column_residual(a, lambda, &v, 0, false) / norm;
    if residual.is_nan() || residual > RESIDUAL_LIMIT {
        return Err(not_converged(residual));
    }
    Ok(x)
}

/// Complex vectors from faer's real layout: a pair at j, j+1 is `x ± i y`.
fn complex_vectors(w: &DMatrix<f64>, s_im: &[f64]) -> DMatrix<C64> {
    let n = w.nrows();
    let mut v = DMatrix::from_element(n, n, C64::new(0.0, 0.0));
    let mut j = 0;
    while j < n {
        if s_im[j] == 0.0 {
            for i in 0..n {
                v[(i, j)] = C64::new(w[(i, j)], 0.0);
            }
            j += 1;
        } else {
            for i in 0..n {
                v[(i, j)] = C64::new(w[(i, j)], w[(i, j + 1)]);
                v[(i, j + 1)] = C64::new(w[(i, j)], -w[(i, j + 1)]);
            }
            j += 2;
        }
    }
    v
}

fn normalise_columns(v: &mut DMatrix<C64>) {
    for mut col in v.column_iter_mut() {
        let norm = col.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if norm > 0.0 {
            col.scale_mut(1.0 / norm);
        }
    }
}

/// Eigenvalues (and vectors) of the first-order form of `lin`.
pub fn eig_linear(lin: &LinearMatrices, vectors: Vectors) -> Result<Eigen, AnalysisError> {
    eig(&first_order(lin)?, vectors)
}

/// One component of a mode shape.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModeComponent {
    pub coord: String,
    pub re: f64,
    pub im: f64,
    /// |component| relative to the largest (which is 1).
    pub magnitude: f64,
    /// Phase relative to the largest component, degrees in (−180, 180].
    pub phase_deg: f64,
}

/// The position part of a right eigenvector, normalised so that its largest component is
/// `1 + 0i` (magnitudes compare SI values of mixed units, m and rad).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mode {
    pub components: Vec<ModeComponent>,
    /// Coordinates whose magnitude is at least [`DOMINANT_FRACTION`], largest first.
    pub dominant: Vec<String>,
}

impl Mode {
    /// From the position part `q` of a right vector (length = number of coordinates).
    pub fn from_vector(q: &[C64], coords: &[String]) -> Mode {
        let peak = q.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(C64::new(1.0, 0.0));
        let scale = if peak.norm() > 0.0 { peak } else { C64::new(1.0, 0.0) };
        let components: Vec<ModeComponent> = q
            .iter()
            .zip(coords)
            .map(|(z, name)| {
                let w = z / scale;
                ModeComponent {
                    coord: name.clone(),
                    re: w.re,
                    im: w.im,
                    magnitude: w.norm(),
                    phase_deg: if w.norm() > 0.0 { w.arg().to_degrees() } else { 0.0 },
                }
            })
            .collect();
        let mut order: Vec<&ModeComponent> = components.iter().filter(|c| c.magnitude >= DOMINANT_FRACTION).collect();
        order.sort_by(|a, b| b.magnitude.total_cmp(&a.magnitude).then_with(|| a.coord.cmp(&b.coord)));
        let dominant = order.into_iter().map(|c| c.coord.clone()).collect();
        Mode { components, dominant }
    }
}

/// A root of the characteristic equation with its mode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Root {
    pub re: f64,
    pub im: f64,
    /// `|Im λ| / 2π`.
    pub freq_hz: f64,
    /// `−Re λ / |λ|` (0 for λ = 0).
    pub damping_ratio: f64,
    pub mode: Mode,
}

impl Root {
    pub fn new(lambda: C64, mode: Mode) -> Root {
        let abs = lambda.norm();
        Root {
            re: lambda.re,
            im: lambda.im,
            freq_hz: lambda.im.abs() / (2.0 * std::f64::consts::PI),
            damping_ratio: if abs > 0.0 { -lambda.re / abs } else { 0.0 },
            mode,
        }
    }
    pub fn lambda(&self) -> C64 {
        C64::new(self.re, self.im)
    }
}

/// The eigen-analysis of a model at one set of parameter values (`rail eig --json`:
/// `{"eigenvalues": [{"re", "im", "freq_hz", "damping_ratio", "mode"}], "h_max"}`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EigenReport {
    /// Forward speed, m/s (0 when the model has none).
    pub speed: f64,
    pub coords: Vec<String>,
    /// All 2n roots, largest real part first (then larger imaginary part first).
    pub eigenvalues: Vec<Root>,
    /// Stability margin `max Re λ`, 1/s: negative means asymptotically stable.
    pub h_max: f64,
}

/// Orders roots by decreasing real part, then decreasing imaginary part.
pub(crate) fn root_order(a: &C64, b: &C64) -> std::cmp::Ordering {
    b.re.total_cmp(&a.re).then_with(|| b.im.total_cmp(&a.im))
}

/// The eigen-analysis of `lin` (coordinate names label the modes).
pub fn eigen_report(lin: &LinearMatrices, coords: &[String], speed: f64) -> Result<EigenReport, AnalysisError> {
    let n = check_matrices(lin)?;
    if coords.len() != n {
        return Err(AnalysisError::Dimension { what: "coordinate names", expected: n, found: coords.len() });
    }
    let e = eig_linear(lin, Vectors::Right).map_err(|e| e.at_speed(speed))?;
    let right = e.right.as_ref().expect("right vectors were asked for");
    let mut idx: Vec<usize> = (0..e.values.len()).collect();
    idx.sort_by(|&i, &j| root_order(&e.values[i], &e.values[j]));
    let eigenvalues = idx
        .into_iter()
        .map(|j| {
            let q: Vec<C64> = (0..n).map(|i| right[(i, j)]).collect();
            Root::new(e.values[j], Mode::from_vector(&q, coords))
        })
        .collect();
    Ok(EigenReport { speed, coords: coords.to_vec(), eigenvalues, h_max: e.h_max() })
}

/// The eigen-analysis of a model at its current parameter values.
pub fn eigen_analysis<T: Linear + ?Sized>(model: &T) -> Result<EigenReport, AnalysisError> {
    eigen_report(&model.linear(), &model.coord_names(), model.speed())
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = self
            .components
            .iter()
            .filter(|c| c.magnitude >= DOMINANT_FRACTION)
            .map(|c| format!("{} {:.3}∠{:.0}°", c.coord, c.magnitude, c.phase_deg))
            .collect();
        f.write_str(&parts.join(", "))
    }
}

impl fmt::Display for EigenReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "eigenvalues at V = {} m/s ({} roots)", self.speed, self.eigenvalues.len())?;
        writeln!(f, "{:>14} {:>14} {:>10} {:>9}  mode (dominant)", "Re 1/s", "Im rad/s", "f Hz", "zeta")?;
        for r in &self.eigenvalues {
            writeln!(f, "{:>14.6} {:>14.6} {:>10.4} {:>9.4}  {}", r.re, r.im, r.freq_hz, r.damping_ratio, r.mode)?;
        }
        let verdict = if self.h_max < 0.0 { "asymptotically stable" } else { "not asymptotically stable" };
        write!(f, "stability margin h_max = {:.6e} 1/s: {verdict}", self.h_max)
    }
}

/// Eigenvalues as a plain vector, sorted by [`root_order`] (for tests and comparisons).
pub fn sorted_values(values: &[C64]) -> Vec<C64> {
    let mut v = values.to_vec();
    v.sort_by(root_order);
    v
}

/// Largest distance from each of `expected` to a distinct nearest of `found` (greedy), relative
/// to `scale`; `None` when the counts differ. For comparing spectra computed two ways.
pub fn spectrum_distance(expected: &[C64], found: &[C64], scale: f64) -> Option<f64> {
    if expected.len() != found.len() {
        return None;
    }
    let mut used = vec![false; found.len()];
    let mut worst: f64 = 0.0;
    for e in expected {
        let (k, d) = found
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, f)| (k, (f - e).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        used[k] = true;
        worst = worst.max(d / scale);
    }
    Some(worst)
}

/// The largest eigenvalue magnitude, a scale for comparing spectra.
pub fn spectral_radius(values: &[C64]) -> f64 {
    values.iter().map(|z| z.norm()).fold(0.0, f64::max)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::Model;
    use crate::reference::HandModel;

    /// Block μ of a chain (see [`HandModel::chain_block`]) at the chain's parameter values.
    fn chain_block(chain: &HandModel, mu: f64) -> LinearMatrices {
        let mut block = HandModel::chain_block(mu);
        for i in 0..chain.n_params() {
            block.set_param(i, chain.param(i));
        }
        block.linear()
    }

    /// Laplacian eigenvalues: open chain `2 − 2 cos(kπ/N)`, ring `2 − 2 cos(2πk/N)`.
    pub(crate) fn laplacian_eigenvalues(n: usize, ring: bool) -> Vec<f64> {
        let pi = std::f64::consts::PI;
        (0..n)
            .map(|k| {
                if ring {
                    2.0 - 2.0 * (2.0 * pi * k as f64 / n as f64).cos()
                } else {
                    2.0 - 2.0 * (pi * k as f64 / n as f64).cos()
                }
            })
            .collect()
    }

    #[test]
    fn chains_of_identical_wheelsets_converge_and_match_the_block_spectrum() {
        // The structured case where nalgebra's Schur iteration hung (DESIGN.md): identical
        // subsystems give repeated or clustered eigenvalues. Uncoupled chains are the extreme
        // (every root N-fold); rings give double roots.
        for (wheelsets, ring, coupled) in [(6, false, true), (8, false, true), (10, true, true), (8, true, false)] {
            for speed in [10.0, 60.0, 140.0] {
                let mut chain = HandModel::wheelset_chain(wheelsets, ring).with("V", speed);
                if !coupled {
                    chain = chain.with("kc", 0.0).with("kc_psi", 0.0).with("cc", 0.0);
                }
                let e = eig_linear(&chain.linear(), Vectors::LeftAndRight).expect("the chain converges");
                // Eigenvalues only: our double-shift QR (hqr), not faer's.
                let values_only = eig_linear(&chain.linear(), Vectors::None).expect("hqr converges");
                let mut expected = Vec::new();
                for mu in laplacian_eigenvalues(wheelsets, ring) {
                    expected.extend(eig_linear(&chain_block(&chain, mu), Vectors::None).unwrap().values);
                }
                let scale = spectral_radius(&expected);
                // Simple roots agree to ~n ε κ; the N-fold roots of the uncoupled chain are
                // not defective (each block is diagonalisable), so they too stay near ε‖A‖,
                // but the cluster is perturbed by up to ~1e-10 of the spectral radius.
                for (solver, values) in [("faer", &e.values), ("hqr", &values_only.values)] {
                    let d = spectrum_distance(&expected, values, scale).unwrap();
                    assert!(d < 1e-9, "{solver}: N = {wheelsets}, ring {ring}, V = {speed}: distance {d:e}");
                }
                assert!(e.residual < 1e-12, "residual {:e}", e.residual);
            }
        }
    }

    #[test]
    fn left_and_right_vectors_satisfy_their_equations_on_the_unbalanced_matrix() {
        // The balancing is undone: check A v = λ v and uᴴ A = λ uᴴ directly on A, for an open
        // chain (simple roots) and a ring (double roots, vectors by inverse iteration).
        for (wheelsets, ring) in [(7, false), (10, true)] {
            let chain = HandModel::wheelset_chain(wheelsets, ring).with("V", 80.0);
            let a = first_order(&chain.linear()).unwrap();
            let e = eig(&a, Vectors::LeftAndRight).unwrap();
            let ac = a.map(|x| C64::new(x, 0.0));
            let (v, u) = (e.right.as_ref().unwrap(), e.left.as_ref().unwrap());
            let norm = a.norm();
            for (j, lambda) in e.values.iter().enumerate() {
                let rv = (&ac * v.column(j) - v.column(j) * *lambda).norm() / norm;
                let ru = (u.column(j).adjoint() * &ac - u.column(j).adjoint() * *lambda).norm() / norm;
                // Backward-stable QR: residuals of order n ε ≈ 1e-14 relative to ‖A‖.
                assert!(rv < 1e-12 && ru < 1e-12, "root {j}: {rv:e} {ru:e}");
            }
            // The vectors of a double root span its eigenspace: V is far from singular.
            let smallest = v.clone().svd(false, false).singular_values.min();
            assert!(smallest > 1e-8, "N = {wheelsets}: eigenvector matrix nearly singular ({smallest:e})");
        }
    }

    #[test]
    fn one_right_vector_by_inverse_iteration_matches_the_full_solver() {
        // For each root of the open chain (simple roots): A v = λ v to rounding, and the
        // vector is the solver's up to a unit factor (|v_solverᴴ v| = 1 for unit vectors).
        let chain = HandModel::wheelset_chain(5, false).with("V", 110.0);
        let a = first_order(&chain.linear()).unwrap();
        let e = eig(&a, Vectors::Right).unwrap();
        let full = e.right.as_ref().unwrap();
        let ac = a.map(|x| C64::new(x, 0.0));
        for (j, &lambda) in e.values.iter().enumerate() {
            let v = right_vector(&a, lambda).unwrap();
            // Backward-stable residual, n ε ≈ 1e-14 of ‖A‖; 1e-12 leaves room.
            assert!((&ac * &v - &v * lambda).norm() / a.norm() < 1e-12, "root {j}");
            let overlap = full.column(j).dotc(&v).norm();
            // Both unit vectors of a simple root (the open chain's blocks are distinct), so
            // they agree to rounding over the root's separation; 1e-9 is generous.
            assert!((overlap - 1.0).abs() < 1e-9, "root {j}: overlap {overlap}");
        }
        assert!(right_vector(&a, C64::new(f64::NAN, 0.0)).is_err());
    }

    #[test]
    fn first_order_form_of_a_hand_case() {
        // M = diag(2, 4), B = [[1, 0], [0, 2]], C = [[6, 2], [0, 8]]:
        // −M⁻¹C = [[−3, −1], [0, −2]], −M⁻¹B = [[−0.5, 0], [0, −0.5]].
        let lin = LinearMatrices {
            m: DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 4.0]),
            b: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]),
            c: DMatrix::from_row_slice(2, 2, &[6.0, 2.0, 0.0, 8.0]),
        };
        let a = first_order(&lin).unwrap();
        #[rustfmt::skip]
        let expected = DMatrix::from_row_slice(4, 4, &[
            0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 1.0,
            -3.0, -1.0, -0.5, 0.0,
            0.0, -2.0, 0.0, -0.5,
        ]);
        // Exact in binary floating point (divisions by 2 and 4).
        assert_eq!(a, expected);
    }

    #[test]
    fn repeated_roots_get_a_basis_of_their_eigenspace() {
        // diag(B, B, B): every root of B is a triple, non-defective root. Back-substitution gives
        // the three copies (nearly) one vector; `parallel_copies` sends them to the orthogonalised
        // inverse iteration. Independent: the smallest singular value of each cluster's three
        // unit vectors is far from 0 (0.5: exactly orthogonal copies give 1).
        let b = DMatrix::from_row_slice(3, 3, &[0.5, -2.0, 0.3, 1.5, 0.1, -0.7, 0.2, 0.4, -1.0]);
        let mut d = DMatrix::zeros(9, 9);
        for k in 0..3 {
            d.view_mut((3 * k, 3 * k), (3, 3)).copy_from(&b);
        }
        // Rotated by an orthogonal Q (QR of a fixed matrix), so that the Schur form couples the
        // copies: block-diagonal T alone would keep them apart.
        let q =
            DMatrix::from_fn(9, 9, |i, j| ((3 * i + 5 * j) % 7) as f64 - 3.0 + if i == j { 9.0 } else { 0.0 }).qr().q();
        let a = &q * d * q.transpose();
        let e = eig(&a, Vectors::LeftAndRight).unwrap();
        assert!(e.residual < 1e-12, "residual {:e}", e.residual);
        for vectors in [e.right.as_ref().unwrap(), e.left.as_ref().unwrap()] {
            for j in 0..9 {
                let cluster: Vec<usize> = (0..9).filter(|&k| (e.values[k] - e.values[j]).norm() < 1e-8).collect();
                assert_eq!(cluster.len(), 3, "root {} is triple", e.values[j]);
                let m = DMatrix::from_fn(9, 3, |i, c| vectors[(i, cluster[c])]);
                let smallest = m.svd(false, false).singular_values.min();
                assert!(smallest > 0.5, "root {}: vectors nearly dependent (σ_min {smallest:e})", e.values[j]);
            }
        }
    }

    #[test]
    fn first_order_form_with_a_coupled_mass_and_an_ill_conditioned_diagonal_one() {
        // Non-diagonal M = [[2, 1], [1, 3]] goes through the LU: with C = M K, K = [[1, 2],
        // [3, 4]], and B = M, −M⁻¹C = −K and −M⁻¹B = −I. Tolerance 1e-14: two solves with a
        // condition number of 2.6 on O(10) entries.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 3.0]);
        let k = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        let lin = LinearMatrices { c: &m * &k, b: m.clone(), m };
        let a = first_order(&lin).unwrap();
        for i in 0..2 {
            for j in 0..2 {
                assert!((a[(2 + i, j)] + k[(i, j)]).abs() < 1e-14, "−M⁻¹C[{i}][{j}] = {}", a[(2 + i, j)]);
                let eye = if i == j { -1.0 } else { 0.0 };
                assert!((a[(2 + i, 2 + j)] - eye).abs() < 1e-14, "−M⁻¹B[{i}][{j}] = {}", a[(2 + i, 2 + j)]);
            }
        }
        // Diagonal M = diag(1, 1e-14): κ₁ = 1e14 exactly, beyond MASS_CONDITION_LIMIT.
        let lin = LinearMatrices {
            m: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-14]),
            b: DMatrix::zeros(2, 2),
            c: DMatrix::identity(2, 2),
        };
        match first_order(&lin) {
            Err(AnalysisError::SingularMass { condition_estimate, .. }) => {
                assert!((condition_estimate / 1e14 - 1.0).abs() < 1e-12, "κ = {condition_estimate:e}")
            }
            other => panic!("expected SingularMass, got {other:?}"),
        }
    }

    #[test]
    fn singular_mass_and_nan_are_errors_with_numbers() {
        let mut lin = HandModel::suspended_wheelset().linear();
        lin.m[(1, 1)] = 0.0;
        match eigen_report(&lin, &["y".into(), "psi".into()], 30.0) {
            Err(AnalysisError::SingularMass { speed: Some(v), .. }) => assert_eq!(v, 30.0),
            other => panic!("expected SingularMass, got {other:?}"),
        }
        let mut lin = HandModel::suspended_wheelset().linear();
        lin.c[(0, 1)] = f64::NAN;
        let err = eig_linear(&lin, Vectors::None).unwrap_err();
        assert_eq!(err, AnalysisError::NotFinite { matrix: "C", row: 0, col: 1, speed: None });
        assert!(err.to_string().contains("C[0][1]"));
    }

    #[test]
    fn roots_carry_frequency_damping_and_labelled_modes() {
        // One undamped oscillator y'' + ω² y = 0 (ω = 2π · 3 Hz) next to a damped one
        // ψ'' + 2ζω₂ ψ' + ω₂² ψ = 0 (ζ = 0.1, ω₂ = 10): roots ±iω and −ζω₂ ± iω₂√(1−ζ²).
        let w = 2.0 * std::f64::consts::PI * 3.0;
        let lin = LinearMatrices {
            m: DMatrix::identity(2, 2),
            b: DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 2.0]),
            c: DMatrix::from_row_slice(2, 2, &[w * w, 0.0, 0.0, 100.0]),
        };
        let r = eigen_report(&lin, &["y".into(), "psi".into()], 0.0).unwrap();
        assert_eq!(r.eigenvalues.len(), 4);
        let first = &r.eigenvalues[0];
        // Tolerance: eigenvalues of a 4×4 to ~1e-15 relative; 1e-12 leaves room.
        assert!((first.freq_hz - 3.0).abs() < 1e-12 && first.damping_ratio.abs() < 1e-12);
        assert_eq!(first.mode.dominant, vec!["y".to_string()]);
        assert!((first.mode.components[0].magnitude - 1.0).abs() < 1e-15);
        assert!(first.mode.components[1].magnitude < 1e-12);
        let damped = r.eigenvalues.iter().find(|x| x.mode.dominant == ["psi"] && x.im > 0.0).unwrap();
        assert!((damped.damping_ratio - 0.1).abs() < 1e-12);
        assert!((damped.freq_hz - 10.0 * (0.99f64).sqrt() / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
        assert!(r.h_max.abs() < 1e-12);
        let json = serde_json::to_value(&r).unwrap();
        for key in ["re", "im", "freq_hz", "damping_ratio", "mode"] {
            assert!(json["eigenvalues"][0].get(key).is_some(), "missing {key}");
        }
        assert!(json["h_max"].is_number());
    }
}
