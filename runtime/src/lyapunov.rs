//! Force structure and quadratic Lyapunov functions (seed wheelset-lyapunov-stability §5).
//!
//! After [`lyapunov_analysis`]:
//! - the force structure `B = D + G`, `C = K + N` has been classified (definiteness of D and
//!   K, the Poincaré degree of instability = number of negative eigenvalues of K, presence of
//!   G and N) and turned into the Kelvin–Tait–Chetaev statements it supports;
//! - the Lyapunov equation `AᵀP + PA = −Q` has been solved by Bartels–Stewart: balance A,
//!   reduce it to real Schur form `A = U T Uᵀ` ([`crate::eigen::hqr::schur`], whose QR has an
//!   iteration cap and reports non-convergence; nalgebra's hung on rail-like matrices), solve
//!   `TᵀX + XT = −UᵀQU` block by block (1×1 and 2×2 diagonal blocks), `P = U X Uᵀ`; the
//!   relative residual is reported;
//! - Verbitskii's sufficient condition (seed 2 §5 theorem, refs. [22]) has been checked: with
//!   `V = ½ q̇ᵀMq̇ + ε q̇ᵀMq + ½ qᵀ(K + εD)q` (seed eq. 9, ε = 1/h), differentiating along
//!   `Mq̈ + (D + G)q̇ + (K + N)q = 0` gives
//!   `V̇ = −[q̇ᵀ(D − εM)q̇ + q̇ᵀ(N − εG)q + ε qᵀKq]`, so the zero solution is asymptotically
//!   stable when for some ε > 0 both block matrices
//!   `[[M, εM], [εM, K + εD]]` (V > 0) and `[[D − εM, ½(N − εG)], [½(N − εG)ᵀ, εK]]` (V̇ < 0)
//!   are positive definite. Both are affine in ε, so their smallest eigenvalues are concave in
//!   ε and a golden-section search on `0 < ε < λ_min(D, M)` finds the best ε;
//! - when P is positive definite, the domain of attraction that keeps a coordinate within
//!   `|q_i| ≤ δ` (the flange clearance) is the level set `xᵀPx ≤ c`, `c = δ² / (P⁻¹)_ii`
//!   (the largest of `|x_i|` on the ellipsoid `xᵀPx = c` is `sqrt(c (P⁻¹)_ii)`).

use std::fmt;

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

use crate::eigen::{AnalysisError, check_matrices, first_order};
use crate::model::{Linear, LinearExt, LinearMatrices};

/// Eigenvalues of a symmetric matrix within this fraction of the largest count as zero.
pub const DEFINITENESS_TOL: f64 = 1e-12;

/// Iteration cap of nalgebra's symmetric QR, per matrix order.
const QR_ITER_PER_ORDER: usize = 100;

/// The sign structure of a symmetric matrix's eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Definiteness {
    Zero,
    PositiveDefinite,
    PositiveSemidefinite,
    NegativeDefinite,
    NegativeSemidefinite,
    Indefinite,
}

/// Eigenvalues of a symmetric matrix (capped symmetric QR).
pub fn symmetric_eigenvalues(s: &DMatrix<f64>) -> Result<Vec<f64>, AnalysisError> {
    let n = s.nrows();
    let sym = (s + s.transpose()) * 0.5;
    let e = SymmetricEigen::try_new(sym, f64::EPSILON, QR_ITER_PER_ORDER * n.max(1))
        .ok_or(AnalysisError::NoConvergence { order: n, residual: f64::INFINITY, speed: None })?;
    let mut v: Vec<f64> = e.eigenvalues.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    Ok(v)
}

/// Definiteness and number of negative eigenvalues of a symmetric matrix, relative to `scale`
/// (eigenvalues within `DEFINITENESS_TOL · scale` of zero count as zero).
pub fn definiteness(s: &DMatrix<f64>, scale: f64) -> Result<(Definiteness, usize), AnalysisError> {
    let ev = symmetric_eigenvalues(s)?;
    let tol = DEFINITENESS_TOL * scale.max(ev.iter().map(|x| x.abs()).fold(0.0, f64::max));
    let neg = ev.iter().filter(|&&x| x < -tol).count();
    let pos = ev.iter().filter(|&&x| x > tol).count();
    let n = ev.len();
    let d = match (neg, pos) {
        (0, 0) => Definiteness::Zero,
        (0, p) if p == n => Definiteness::PositiveDefinite,
        (0, _) => Definiteness::PositiveSemidefinite,
        (q, 0) if q == n => Definiteness::NegativeDefinite,
        (_, 0) => Definiteness::NegativeSemidefinite,
        _ => Definiteness::Indefinite,
    };
    Ok((d, neg))
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The force structure and what the Kelvin–Tait–Chetaev theorems say about it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForceStructure {
    pub d: Vec<Vec<f64>>,
    pub g: Vec<Vec<f64>>,
    pub k: Vec<Vec<f64>>,
    pub n: Vec<Vec<f64>>,
    pub mass: Definiteness,
    pub dissipation: Definiteness,
    pub potential: Definiteness,
    /// Number of negative eigenvalues of K (Poincaré's degree of instability).
    pub instability_degree: usize,
    pub gyroscopic: bool,
    pub circulatory: bool,
    pub statements: Vec<String>,
}

/// Classifies `B = D + G`, `C = K + N` (a skew part counts as present when larger than
/// `DEFINITENESS_TOL` of its matrix).
pub fn force_structure(lin: &LinearMatrices) -> Result<ForceStructure, AnalysisError> {
    check_matrices(lin)?;
    let (d, g, k, n) = (lin.d(), lin.g(), lin.k(), lin.n_circ());
    let (mass, _) = definiteness(&lin.m, lin.m.amax())?;
    let (dissipation, _) = definiteness(&d, lin.b.amax())?;
    let (potential, instability_degree) = definiteness(&k, lin.c.amax())?;
    let gyroscopic = g.amax() > DEFINITENESS_TOL * lin.b.amax();
    let circulatory = n.amax() > DEFINITENESS_TOL * lin.c.amax();
    let m_symmetric = (&lin.m - lin.m.transpose()).amax() <= DEFINITENESS_TOL * lin.m.amax();
    let mut s = Vec::new();
    if !(m_symmetric && mass == Definiteness::PositiveDefinite) {
        s.push("M is not symmetric positive definite: the Kelvin–Tait–Chetaev theorems do not apply.".to_string());
    } else if circulatory {
        s.push(
            "Circulatory (non-conservative positional) forces N ≠ 0 are present: the Kelvin–Tait–Chetaev theorems do not apply, and N can destabilise an otherwise stable system (seed 2 §5, example 2); see Verbitskii's sufficient condition."
                .to_string(),
        );
    } else {
        match potential {
            Definiteness::PositiveDefinite => {
                s.push("K > 0: the potential system is stable (Lagrange–Dirichlet); gyroscopic forces and dissipation D ≥ 0 preserve stability (Kelvin–Tait–Chetaev 1).".into());
                if dissipation == Definiteness::PositiveDefinite {
                    s.push("D > 0 (complete dissipation): asymptotically stable for any gyroscopic forces (Kelvin–Tait–Chetaev 2).".into());
                }
            }
            _ if instability_degree % 2 == 1 => {
                s.push(format!(
                    "K has {instability_degree} negative eigenvalue(s), an odd degree of instability: unstable, and no gyroscopic forces can stabilise it (Kelvin–Tait–Chetaev 3)."
                ));
            }
            _ if instability_degree > 0 => {
                s.push(format!(
                    "K has {instability_degree} negative eigenvalues, an even degree of instability: gyroscopic stabilisation is possible (Kelvin–Tait–Chetaev 4)."
                ));
                if dissipation == Definiteness::PositiveDefinite {
                    s.push("D > 0 (complete dissipation) destroys gyroscopic stabilisation: unstable (Kelvin–Tait–Chetaev 5).".into());
                } else if gyroscopic {
                    s.push("Gyroscopic forces G ≠ 0 are present; whether they stabilise is decided by the eigenvalues (marginal stability at best without dissipation).".into());
                } else {
                    s.push("No gyroscopic forces: unstable.".into());
                }
            }
            _ => s.push("K is singular (a zero eigenvalue): a critical case, decided by higher-order terms.".into()),
        }
    }
    Ok(ForceStructure {
        d: rows(&d),
        g: rows(&g),
        k: rows(&k),
        n: rows(&n),
        mass,
        dissipation,
        potential,
        instability_degree,
        gyroscopic,
        circulatory,
        statements: s,
    })
}

/// The smallest `|λ_i + λ_j|` below which the Lyapunov operator counts as singular, relative
/// to ‖A‖.
const LYAPUNOV_SINGULAR_TOL: f64 = 1e-13;

/// Solves `AᵀP + PA = −Q` by Bartels–Stewart (see the module docs). Q must be square of A's
/// size; P is symmetric when Q is.
pub fn solve_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
    let n = a.nrows();
    if a.ncols() != n || q.nrows() != n || q.ncols() != n {
        return Err(AnalysisError::Dimension {
            what: "Lyapunov equation (A and Q square, same size)",
            expected: n,
            found: q.nrows(),
        });
    }
    for (name, m) in [("A", a), ("Q", q)] {
        if let Some(k) = m.iter().position(|x| !x.is_finite()) {
            return Err(AnalysisError::NotFinite { matrix: name, row: k % n, col: k / n, speed: None });
        }
    }
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    // Balanced Ab = D⁻¹AD: Abᵀ(DPD) + (DPD)Ab = −DQD, so P = D⁻¹ Pb D⁻¹.
    let mut ab = a.clone();
    let dscale = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut ab);
    let qb = DMatrix::from_fn(n, n, |i, j| dscale[i] * q[(i, j)] * dscale[j]);
    let mut t = ab.clone();
    let (_, z) = crate::eigen::hqr::schur(t.as_mut_slice(), n).map_err(|_| AnalysisError::NoConvergence {
        order: n,
        residual: f64::INFINITY,
        speed: None,
    })?;
    let u = DMatrix::from_vec(n, n, z);
    let f = u.transpose() * &qb * &u;
    let x = solve_quasi_triangular(&t, &(-f), ab.norm())?;
    let pb = &u * x * u.transpose();
    let mut p = DMatrix::from_fn(n, n, |i, j| pb[(i, j)] / (dscale[i] * dscale[j]));
    p = (&p + p.transpose()) * 0.5;
    Ok(p)
}

/// Solves `TᵀX + XT = R` for quasi-upper-triangular T: block (i, j) satisfies
/// `T_iiᵀ X_ij + X_ij T_jj = R_ij − Σ_{k<i} T_kiᵀ X_kj − Σ_{l<j} X_il T_lj`, solved in order of
/// increasing i, then j, as a Kronecker system of order ≤ 4.
fn solve_quasi_triangular(t: &DMatrix<f64>, r: &DMatrix<f64>, norm_a: f64) -> Result<DMatrix<f64>, AnalysisError> {
    let n = t.nrows();
    let blocks = crate::eigen::hqr::diagonal_blocks(t.as_slice(), n);
    let mut x = DMatrix::<f64>::zeros(n, n);
    for &(i0, p) in &blocks {
        for &(j0, q) in &blocks {
            // Right side: R_ij − Σ_{k<i} T_kiᵀ X_kj − Σ_{l<j} X_il T_lj (X rows above i0 and
            // columns left of j0 are final).
            let mut rhs = r.view((i0, j0), (p, q)).clone_owned();
            if i0 > 0 {
                rhs -= t.view((0, i0), (i0, p)).transpose() * x.view((0, j0), (i0, q));
            }
            if j0 > 0 {
                rhs -= x.view((i0, 0), (p, j0)) * t.view((0, j0), (j0, q));
            }
            let tii = t.view((i0, i0), (p, p));
            let tjj = t.view((j0, j0), (q, q));
            // vec(T_iiᵀ Y + Y T_jj) = (I_q ⊗ T_iiᵀ + T_jjᵀ ⊗ I_p) vec(Y), column-major vec.
            let size = p * q;
            let mut kron = DMatrix::<f64>::zeros(size, size);
            for c in 0..q {
                for a in 0..p {
                    let row = c * p + a;
                    for b in 0..p {
                        kron[(row, c * p + b)] += tii[(b, a)];
                    }
                    for d in 0..q {
                        kron[(row, d * p + a)] += tjj[(d, c)];
                    }
                }
            }
            let vec_rhs = nalgebra::DVector::from_iterator(size, rhs.iter().copied());
            let lu = kron.clone().lu();
            // The pivots are ~|λ_i + λ_j|: near zero means a root pair symmetric about the axis.
            let min_pivot = lu.u().diagonal().iter().map(|x| x.abs()).fold(f64::INFINITY, f64::min);
            if min_pivot.is_nan() || min_pivot <= LYAPUNOV_SINGULAR_TOL * norm_a {
                return Err(AnalysisError::SingularLyapunov { min_pair_sum: min_pivot });
            }
            let y = lu.solve(&vec_rhs).ok_or(AnalysisError::SingularLyapunov { min_pair_sum: 0.0 })?;
            for c in 0..q {
                for a in 0..p {
                    x[(i0 + a, j0 + c)] = y[c * p + a];
                }
            }
        }
    }
    Ok(x)
}

/// `‖AᵀP + PA + Q‖_F / (2‖A‖_F‖P‖_F + ‖Q‖_F)`.
pub fn lyapunov_residual(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    let r = a.transpose() * p + p * a + q;
    r.norm() / (2.0 * a.norm() * p.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

/// The largest level set `xᵀPx ≤ level` inside `|x_i| ≤ δ`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DomainOfAttraction {
    pub coord: String,
    pub delta: f64,
    pub level: f64,
    /// Largest amplitude of each state component (coordinates, then their rates) inside the
    /// level set.
    pub max_amplitudes: Vec<(String, f64)>,
}

/// The domain of attraction bounded by `|x_i| ≤ δ` for positive definite P; `labels` name
/// the state components.
pub fn domain_of_attraction(
    p: &DMatrix<f64>,
    i: usize,
    delta: f64,
    labels: &[String],
) -> Result<DomainOfAttraction, AnalysisError> {
    let n = p.nrows();
    if i >= n || labels.len() != n {
        return Err(AnalysisError::BadInput(format!("state component {i} out of range 0..{n}")));
    }
    if !(delta > 0.0 && delta.is_finite()) {
        return Err(AnalysisError::BadInput(format!("the clearance δ must be positive, got {delta}")));
    }
    let chol = p.clone().cholesky().ok_or_else(|| {
        AnalysisError::BadInput("P is not positive definite: the level sets of xᵀPx are not bounded".into())
    })?;
    let pinv = chol.inverse();
    let level = delta * delta / pinv[(i, i)];
    let max_amplitudes = (0..n).map(|j| (labels[j].clone(), (level * pinv[(j, j)]).sqrt())).collect();
    Ok(DomainOfAttraction { coord: labels[i].clone(), delta, level, max_amplitudes })
}

/// Result of Verbitskii's sufficient condition (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerbitskiiCheck {
    pub holds: bool,
    /// The best ε found (= 1/h in the seed's notation), if D − εM can be positive definite.
    pub epsilon: Option<f64>,
    /// `min(λ_min(V block), λ_min(V̇ block))` at that ε: positive when the condition holds.
    pub margin: f64,
    pub reason: String,
}

/// Golden-section iterations: the bracket shrinks by 0.618 each, 1e-16 of ε_max after 80.
const GOLDEN_ITER: usize = 80;

/// Checks Verbitskii's sufficient condition for asymptotic stability.
pub fn verbitskii(lin: &LinearMatrices) -> Result<VerbitskiiCheck, AnalysisError> {
    let n = check_matrices(lin)?;
    let chol = match lin.m.clone().cholesky() {
        Some(c) => c,
        None => {
            return Ok(VerbitskiiCheck {
                holds: false,
                epsilon: None,
                margin: f64::NEG_INFINITY,
                reason: "M is not positive definite".into(),
            });
        }
    };
    // Mass-normalised coordinates q = L⁻ᵀ z (M = L Lᵀ): M → I; definiteness is unchanged
    // by this congruence, and the blocks become comparable.
    let l_inv =
        chol.l().try_inverse().ok_or(AnalysisError::SingularMass { condition_estimate: f64::INFINITY, speed: None })?;
    let tr = |x: &DMatrix<f64>| &l_inv * x * l_inv.transpose();
    let (d, g, k, nc) = (tr(&lin.d()), tr(&lin.g()), tr(&lin.k()), tr(&lin.n_circ()));
    let eps_max = symmetric_eigenvalues(&d)?.first().copied().unwrap_or(0.0);
    if eps_max.is_nan() || eps_max <= 0.0 {
        return Ok(VerbitskiiCheck {
            holds: false,
            epsilon: None,
            margin: f64::NEG_INFINITY,
            reason: "D is not positive definite, so D − εM > 0 fails for every ε > 0".into(),
        });
    }
    let eye = DMatrix::<f64>::identity(n, n);
    let phi = |eps: f64| -> Result<f64, AnalysisError> {
        let mut v = DMatrix::zeros(2 * n, 2 * n);
        v.view_mut((0, 0), (n, n)).copy_from(&eye);
        v.view_mut((0, n), (n, n)).copy_from(&(&eye * eps));
        v.view_mut((n, 0), (n, n)).copy_from(&(&eye * eps));
        v.view_mut((n, n), (n, n)).copy_from(&(&k + &d * eps));
        let mut w = DMatrix::zeros(2 * n, 2 * n);
        let off = (&nc - &g * eps) * 0.5;
        w.view_mut((0, 0), (n, n)).copy_from(&(&d - &eye * eps));
        w.view_mut((0, n), (n, n)).copy_from(&off);
        w.view_mut((n, 0), (n, n)).copy_from(&off.transpose());
        w.view_mut((n, n), (n, n)).copy_from(&(&k * eps));
        let lv = symmetric_eigenvalues(&v)?[0];
        let lw = symmetric_eigenvalues(&w)?[0];
        Ok(lv.min(lw))
    };
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (0.0, eps_max);
    let (mut x1, mut x2) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut f1, mut f2) = (phi(x1)?, phi(x2)?);
    for _ in 0..GOLDEN_ITER {
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + ratio * (b - a);
            f2 = phi(x2)?;
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - ratio * (b - a);
            f1 = phi(x1)?;
        }
    }
    let (eps, margin) = if f1 > f2 { (x1, f1) } else { (x2, f2) };
    let scale = d.amax().max(k.amax()).max(1.0);
    let holds = margin > DEFINITENESS_TOL * scale;
    let reason = if holds {
        format!("both block matrices are positive definite at ε = {eps:.6e} (h = {:.6e})", 1.0 / eps)
    } else {
        format!(
            "no ε in (0, {eps_max:.6e}) makes both block matrices positive definite (best margin {margin:.3e} at ε = {eps:.6e}); the condition is only sufficient"
        )
    };
    Ok(VerbitskiiCheck { holds, epsilon: Some(eps), margin, reason })
}

/// What [`lyapunov_analysis`] computes besides the force structure.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LyapunovOptions {
    /// Right side Q of `AᵀP + PA = −Q` (2n × 2n); `None`: the identity.
    pub q: Option<DMatrix<f64>>,
    /// (coordinate index, clearance δ) for the domain-of-attraction estimate.
    pub clearance: Option<(usize, f64)>,
}

/// The force structure, the Lyapunov matrix P and what follows (`rail lyapunov --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LyapunovReport {
    pub speed: f64,
    pub force_structure: ForceStructure,
    /// Solution of `AᵀP + PA = −Q`, state `x = (q, q̇)`, row-major.
    pub p: Vec<Vec<f64>>,
    pub residual: f64,
    pub p_positive_definite: bool,
    pub verbitskii: VerbitskiiCheck,
    pub domain_of_attraction: Option<DomainOfAttraction>,
}

/// Force structure, Lyapunov matrix, Verbitskii's condition and (optionally) the domain of
/// attraction of a model at its current parameter values.
pub fn lyapunov_analysis<T: Linear + ?Sized>(
    model: &T,
    opts: &LyapunovOptions,
) -> Result<LyapunovReport, AnalysisError> {
    let speed = model.speed();
    let lin = model.linear();
    let n = lin.n();
    let force_structure = force_structure(&lin)?;
    let a = first_order(&lin).map_err(|e| e.at_speed(speed))?;
    let q = opts.q.clone().unwrap_or_else(|| DMatrix::identity(2 * n, 2 * n));
    let p = solve_lyapunov(&a, &q).map_err(|e| e.at_speed(speed))?;
    let residual = lyapunov_residual(&a, &p, &q);
    let p_positive_definite = p.clone().cholesky().is_some();
    let verbitskii = verbitskii(&lin)?;
    let mut labels = model.coord_names();
    labels.extend(model.coord_names().into_iter().map(|c| format!("d{c}/dt")));
    let domain_of_attraction = match opts.clearance {
        Some((i, delta)) if p_positive_definite => Some(domain_of_attraction(&p, i, delta, &labels)?),
        _ => None,
    };
    Ok(LyapunovReport {
        speed,
        force_structure,
        p: rows(&p),
        residual,
        p_positive_definite,
        verbitskii,
        domain_of_attraction,
    })
}

impl fmt::Display for LyapunovReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fs = &self.force_structure;
        writeln!(f, "force structure at V = {} m/s", self.speed)?;
        writeln!(
            f,
            "  M {:?}, D {:?}, K {:?} ({} negative)",
            fs.mass, fs.dissipation, fs.potential, fs.instability_degree
        )?;
        writeln!(
            f,
            "  gyroscopic G: {}, circulatory N: {}",
            if fs.gyroscopic { "present" } else { "none" },
            if fs.circulatory { "present" } else { "none" }
        )?;
        for s in &fs.statements {
            writeln!(f, "  - {s}")?;
        }
        writeln!(
            f,
            "Lyapunov equation AᵀP + PA = −Q: residual {:.3e}, P {}",
            self.residual,
            if self.p_positive_definite {
                "positive definite (asymptotically stable)"
            } else {
                "not positive definite (not asymptotically stable)"
            }
        )?;
        write!(
            f,
            "Verbitskii's sufficient condition: {} ({})",
            if self.verbitskii.holds { "holds" } else { "not met" },
            self.verbitskii.reason
        )?;
        if let Some(d) = &self.domain_of_attraction {
            write!(f, "\ndomain of attraction inside |{}| ≤ {}: xᵀPx ≤ {:.6e}", d.coord, d.delta, d.level)?;
            for (name, amp) in &d.max_amplitudes {
                write!(f, "\n  |{name}| ≤ {amp:.6e}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::reference::HandModel;

    const M: f64 = 1500.0;
    const J: f64 = 800.0;
    const R0: f64 = 0.45;
    const D: f64 = 0.75;
    const GAMMA: f64 = 0.05;
    const F: f64 = 6.0e6;
    const KY: f64 = 1.0e6;

    fn equal_frequency_wheelset(v: f64) -> HandModel {
        // kx b²/J = ky/m with b = 1.
        HandModel::suspended_wheelset().with("kx", KY * J / M).with("V", v)
    }

    /// Seed 2 eq. 5 as matrices in the state x = (y, ψ, ẏ, ψ̇): with the slips
    /// p = ẏ − Vψ and q = dψ̇ + Vγy/r0,
    /// L = ½[p² + r0/(γd) q² + c (y² + d r0/γ ψ²)], c = τ − V²γ/(d r0), τ = 2ky/m, and along
    /// eq. 3 (derivation: cancel the pq, py, yψ, qψ cross terms of p ṗ + a q q̇ + c y ẏ +
    /// c e ψ ψ̇, which fixes a = r0/(γd) and e = d r0/γ)
    /// L̇ = −(2f/(mV)) p² − r0/(γd) (2 f d²/(JV)) q².
    /// Returns (P, Q) with L = xᵀPx and L̇ = −xᵀQx.
    fn eq5(v: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let tau = 2.0 * KY / M;
        let c = tau - v * v * GAMMA / (D * R0);
        let a = R0 / (GAMMA * D);
        let p_row = nalgebra::DVector::from_vec(vec![0.0, -v, 1.0, 0.0]);
        let q_row = nalgebra::DVector::from_vec(vec![v * GAMMA / R0, 0.0, 0.0, D]);
        let mut p = (&p_row * p_row.transpose() + &q_row * q_row.transpose() * a) * 0.5;
        p[(0, 0)] += 0.5 * c;
        p[(1, 1)] += 0.5 * c * D * R0 / GAMMA;
        let q = &p_row * p_row.transpose() * (2.0 * F / (M * v))
            + &q_row * q_row.transpose() * (a * 2.0 * F * D * D / (J * v));
        (p, q)
    }

    #[test]
    fn bartels_stewart_reproduces_the_seed_lyapunov_function() {
        // The Lyapunov equation with eq. 5's Q has the unique solution eq. 5's P (no two roots
        // sum to zero away from V_cr), on either side of V_cr = sqrt(τ d r0/γ) ≈ 94.87 m/s:
        // positive definite below, indefinite above — the critical speed from the quadratic
        // Lyapunov function. Tolerance: P has entries up to ~1e3 and the Schur route loses
        // ~κ(A)ε ≈ 1e-11 relative; 1e-9 relative of ‖P‖.
        let v_cr = (2.0 * KY / M * D * R0 / GAMMA).sqrt();
        for (v, definite) in [(0.8 * v_cr, true), (1.2 * v_cr, false)] {
            let w = equal_frequency_wheelset(v);
            let a = first_order(&w.linear()).unwrap();
            let (p5, q5) = eq5(v);
            let p = solve_lyapunov(&a, &q5).unwrap();
            let err = (&p - &p5).norm() / p5.norm();
            assert!(err < 1e-9, "V = {v}: ‖P − P5‖/‖P5‖ = {err:e}");
            assert!(lyapunov_residual(&a, &p, &q5) < 1e-12);
            assert_eq!(p.clone().cholesky().is_some(), definite, "V = {v}");
        }
    }

    #[test]
    fn domain_of_attraction_inside_the_flange_clearance() {
        // In the variables (p, q, y, ψ) eq. 5's L is diagonal, so on L ≤ ℓ the largest |y| is
        // sqrt(2ℓ/c): the level set touching |y| = δ is ℓ = c δ²/2.
        let v = 60.0;
        let (p5, _) = eq5(v);
        let c = 2.0 * KY / M - v * v * GAMMA / (D * R0);
        let delta = 0.008; // 8 mm flange clearance
        let labels: Vec<String> = ["y", "psi", "dy/dt", "dpsi/dt"].iter().map(|s| s.to_string()).collect();
        let dom = domain_of_attraction(&p5, 0, delta, &labels).unwrap();
        assert!(
            (dom.level - c * delta * delta / 2.0).abs() < 1e-12 * dom.level,
            "{} vs {}",
            dom.level,
            c * delta * delta / 2.0
        );
        assert!((dom.max_amplitudes[0].1 - delta).abs() < 1e-15);
        // ψ is diagonal too: |ψ| ≤ sqrt(2ℓ/(c d r0/γ)) = δ sqrt(γ/(d r0)).
        assert!((dom.max_amplitudes[1].1 - delta * (GAMMA / (D * R0)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn lyapunov_residual_on_a_chain_is_tiny() {
        // A 32nd-order chain of wheelsets, Q = I: relative residual at rounding level.
        let chain = HandModel::wheelset_chain(8, false).with("V", 50.0);
        let r = lyapunov_analysis(&chain, &LyapunovOptions::default()).unwrap();
        assert!(r.residual < 1e-9, "residual {:e}", r.residual);
        assert!(r.p_positive_definite, "stable at 50 m/s, so P > 0");
        let unstable = HandModel::wheelset_chain(8, false).with("V", 140.0);
        let r = lyapunov_analysis(&unstable, &LyapunovOptions::default()).unwrap();
        assert!(r.residual < 1e-9);
        assert!(!r.p_positive_definite, "unstable at 140 m/s, so P is indefinite");
        // A ring of identical wheelsets (double roots): nalgebra's Schur must converge within
        // its cap (DESIGN.md: its uncapped variant hung on such chains).
        let ring = HandModel::wheelset_chain(6, true).with("V", 50.0);
        let r = lyapunov_analysis(&ring, &LyapunovOptions::default()).unwrap();
        assert!(r.residual < 1e-9 && r.p_positive_definite, "ring residual {:e}", r.residual);
    }

    #[test]
    fn force_structure_statements() {
        // Seed 2 example 1: K = −kI (degree of instability 2, even), G ≠ 0, D = 0, N = 0.
        let fs = force_structure(&HandModel::gyroscopic_example(3.0, 1.0).linear()).unwrap();
        assert_eq!(
            (fs.potential, fs.instability_degree, fs.gyroscopic, fs.circulatory),
            (Definiteness::NegativeDefinite, 2, true, false)
        );
        assert!(fs.statements.iter().any(|s| s.contains("gyroscopic stabilisation is possible")));
        // Top with one axis only unstable: odd degree is not reachable with this model, so use
        // hand matrices: K = diag(−1, 1).
        let lin = LinearMatrices {
            m: DMatrix::identity(2, 2),
            b: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]),
            c: DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, 1.0]),
        };
        let fs = force_structure(&lin).unwrap();
        assert_eq!(fs.instability_degree, 1);
        assert!(fs.statements[0].contains("odd degree"));
        // The suspended wheelset: D > 0, creep gives circulatory forces.
        let fs = force_structure(&HandModel::suspended_wheelset().linear()).unwrap();
        assert_eq!(fs.dissipation, Definiteness::PositiveDefinite);
        assert!(fs.circulatory && !fs.gyroscopic);
        // N = (C − Cᵀ)/2: C01 = −2f, C10 = 2fdγ/r0 → N01 = (−2f − 2fdγ/r0)/2.
        let n01 = (-2.0 * F - 2.0 * F * D * GAMMA / R0) / 2.0;
        assert!((fs.n[0][1] - n01).abs() < 1e-9 * n01.abs());
    }

    #[test]
    fn verbitskii_condition_is_exact_for_the_damped_circulatory_pair() {
        // ẍ + c ẋ + k x + N x = 0, N = [[0, −e], [e, 0]], M = I: the V̇ block is
        // [[(c−ε)I, ½N], [½Nᵀ, εkI]] > 0 ⇔ (c − ε) ε k > e²/4, best at ε = c/2: e² < c² k,
        // which is also the exact stability boundary (λ² + cλ + k ± ie = 0 has λ = iω when
        // k = ω², cω = ∓e). The V block [[I, εI], [εI, (k + εc)I]] > 0 holds at ε = c/2.
        let (k, c): (f64, f64) = (4.0, 0.5);
        let e_c = c * k.sqrt();
        // Just inside the boundary only ε within ~±14 % of c/2 works ((c − ε)εk > 0.98 c²k/4),
        // so this also tests that the search finds the narrow window.
        let below = verbitskii(&HandModel::circulatory_example(k, k, 0.99 * e_c, c).linear()).unwrap();
        assert!(below.holds, "{}", below.reason);
        let eps = below.epsilon.unwrap();
        assert!((c - eps) * eps * k > (0.99 * e_c).powi(2) / 4.0, "ε = {eps} outside the window");
        let above = verbitskii(&HandModel::circulatory_example(k, k, 1.01 * e_c, c).linear()).unwrap();
        assert!(!above.holds, "{}", above.reason);
        // No damping at all: the condition cannot hold (seed 2 example 2 is unstable).
        let undamped = verbitskii(&HandModel::circulatory_example(1.0, 2.0, 0.1, 0.0).linear()).unwrap();
        assert!(!undamped.holds && undamped.epsilon.is_none());
    }

    #[test]
    fn report_json_and_text() {
        let w = equal_frequency_wheelset(60.0);
        let r = lyapunov_analysis(&w, &LyapunovOptions { q: None, clearance: Some((0, 0.008)) }).unwrap();
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["force_structure"]["statements"].is_array());
        assert!(json["domain_of_attraction"]["level"].is_number());
        assert!(r.to_string().contains("Verbitskii"));
        assert_eq!(w.speed(), 60.0);
    }
}
