//! Order reduction by elimination of the fast-damping solutions (seed
//! stability-of-locomotives-and-cars: "the main coordinates corresponding to fast-damping
//! solutions are assumed to be equal to zero ... the obtained expressions are substituted into
//! the initial nonlinear system"; 32nd → 4th order for a car with double suspension).
//!
//! After [`modal_basis`]: the first-order matrix `A` of the linear equations (the model's, or a
//! Chebyshev-equivalent system's) has been decomposed, `A v = λ v`, `uᴴ A = λ uᴴ`; the `keep`
//! roots nearest the imaginary axis (largest real part first; a complex pair kept whole) span
//! the kept subspace with the real basis `V` (2n × N: `Re v, Im v` for a pair, `v` for a real
//! root) and the left basis `W` built from the left vectors scaled to `uᴴ v = 1`, so that
//! `Wᵀ V = I` and `Wᵀ v_d = 0` for every dropped root (checked to [`BIORTHOGONALITY_LIMIT`]).
//! The fast modal coordinates are set to zero, so the whole state is `x = V z`; the reduced
//! nonlinear model is the Petrov–Galerkin projection `ż = Wᵀ f(t, V z)` ([`Reduced`]), which
//! integrates like any [`Problem`]; its linearisation `Wᵀ A V` has exactly the kept roots.

use nalgebra::DMatrix;
use serde::Serialize;

use crate::eigen::{AnalysisError, C64, Mode, Root, Vectors, eig, first_order, root_order};
use crate::integrate::{IntegrateError, Problem};
use crate::model::LinearMatrices;

/// Largest accepted `max |Wᵀ V − I|` and `max |Wᵀ V_dropped|`: left and right vectors of
/// distinct roots are orthogonal to rounding (~1e-13 here); a defective or nearly repeated root
/// shows up as a loss of biorthogonality far above it.
pub const BIORTHOGONALITY_LIMIT: f64 = 1e-6;

/// The kept modal subspace of a linear system.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalBasis {
    /// Number of position coordinates n (the state has 2n components).
    pub n: usize,
    /// Kept roots, nearest the imaginary axis first (a pair as `λ`, `λ̄`).
    pub kept: Vec<C64>,
    /// Dropped roots in the same order.
    pub dropped: Vec<C64>,
    /// Right basis, 2n × N.
    pub v: DMatrix<f64>,
    /// Left basis, 2n × N: `z = Wᵀ x`.
    pub w: DMatrix<f64>,
    /// Position parts of the kept right vectors (one per kept root, pairs once), for labels.
    pub modes: Vec<Vec<C64>>,
}

impl ModalBasis {
    /// Order of the reduced system N.
    pub fn order(&self) -> usize {
        self.v.ncols()
    }
    /// The modal coordinates `z = Wᵀ x` of a full state.
    pub fn project(&self, x: &[f64]) -> Vec<f64> {
        (0..self.order()).map(|k| self.w.column(k).iter().zip(x).map(|(a, b)| a * b).sum()).collect()
    }
    /// The full state `x = V z` (dependent coordinates expressed through the kept ones).
    pub fn expand_into(&self, z: &[f64], x: &mut [f64]) {
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = (0..z.len()).map(|k| self.v[(i, k)] * z[k]).sum();
        }
    }
    /// The reduced linear matrix `Wᵀ A V`.
    pub fn reduced_matrix(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        self.w.transpose() * a * &self.v
    }
}

/// The modal basis keeping `keep` real dimensions of the first-order system of `lin`.
/// `keep` must not split a complex pair and must lie in `1..=2n`.
pub fn modal_basis(lin: &LinearMatrices, keep: usize) -> Result<ModalBasis, AnalysisError> {
    let a = first_order(lin)?;
    let dim = a.nrows();
    let n = dim / 2;
    if keep == 0 || keep > dim {
        return Err(AnalysisError::BadInput(format!("--keep {keep}: the system has order {dim}; keep 1..={dim}")));
    }
    let e = eig(&a, Vectors::LeftAndRight)?;
    let right = e.right.as_ref().expect("right vectors were asked for");
    let left = e.left.as_ref().expect("left vectors were asked for");
    // One entry per real root or conjugate pair (the member with Im > 0), nearest the axis first.
    let mut order: Vec<usize> = (0..dim).filter(|&j| e.values[j].im >= 0.0).collect();
    order.sort_by(|&i, &j| root_order(&e.values[i], &e.values[j]));
    let (mut kept, mut dropped) = (Vec::new(), Vec::new());
    let (mut v_cols, mut w_cols, mut modes) = (Vec::new(), Vec::new(), Vec::new());
    let mut count = 0;
    for &j in &order {
        let lam = e.values[j];
        let width = if lam.im > 0.0 { 2 } else { 1 };
        if count >= keep {
            dropped.push(lam);
            if width == 2 {
                dropped.push(lam.conj());
            }
            continue;
        }
        if count + width > keep {
            return Err(AnalysisError::BadInput(format!(
                "--keep {keep} would split the complex pair {:.6} ± {:.6}i; keep {} or {}",
                lam.re,
                lam.im,
                count,
                count + 2
            )));
        }
        count += width;
        let v = right.column(j).into_owned();
        let u = left.column(j).into_owned();
        // Scale u so that uᴴ v = 1.
        let uv: C64 = u.iter().zip(v.iter()).map(|(a, b)| a.conj() * b).sum();
        if uv.norm() < 1e-12 {
            return Err(AnalysisError::BadInput(format!(
                "the root {:.6} ± {:.6}i is defective (uᴴv = {:.3e}): no modal coordinate for it",
                lam.re,
                lam.im,
                uv.norm()
            )));
        }
        let u: Vec<C64> = u.iter().map(|x| x / uv.conj()).collect();
        modes.push(v.iter().take(n).copied().collect());
        if width == 2 {
            // x = v η + v̄ η̄ = Re v · a + Im v · b with η = (a − i b)/2 = uᴴ x:
            // a = 2 Re(u)ᵀ x, b = 2 Im(u)ᵀ x.
            kept.push(lam);
            kept.push(lam.conj());
            v_cols.push(v.iter().map(|z| z.re).collect::<Vec<f64>>());
            v_cols.push(v.iter().map(|z| z.im).collect());
            w_cols.push(u.iter().map(|z| 2.0 * z.re).collect::<Vec<f64>>());
            w_cols.push(u.iter().map(|z| 2.0 * z.im).collect());
        } else {
            // A real root has real v and u (up to a common phase, removed by uᴴ v = 1).
            let phase = v.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(C64::new(1.0, 0.0));
            let unit = phase / phase.norm();
            kept.push(lam);
            v_cols.push(v.iter().map(|z| (z / unit).re).collect());
            w_cols.push(u.iter().map(|z| (z / unit).re).collect());
        }
    }
    let v = DMatrix::from_fn(dim, keep, |i, k| v_cols[k][i]);
    let w = DMatrix::from_fn(dim, keep, |i, k| w_cols[k][i]);
    // Wᵀ V = I, and W annihilates the dropped right vectors.
    let wtv = w.transpose() * &v;
    let mut worst: f64 = (&wtv - DMatrix::identity(keep, keep)).abs().max();
    for j in 0..dim {
        if kept.iter().any(|k| (k - e.values[j]).norm() == 0.0) {
            continue;
        }
        for k in 0..keep {
            let p: C64 = (0..dim).map(|i| right[(i, j)] * w[(i, k)]).sum();
            worst = worst.max(p.norm());
        }
    }
    if worst > BIORTHOGONALITY_LIMIT {
        return Err(AnalysisError::BadInput(format!(
            "the kept and dropped modes are not separable: biorthogonality defect {worst:.3e} (limit {BIORTHOGONALITY_LIMIT:.0e}); a repeated or defective root"
        )));
    }
    Ok(ModalBasis { n, kept, dropped, v, w, modes })
}

/// The reduced nonlinear model `ż = Wᵀ f(t, V z)` of a full first-order problem.
#[derive(Debug)]
pub struct Reduced<P> {
    pub full: P,
    pub basis: ModalBasis,
    x: Vec<f64>,
    xdot: Vec<f64>,
}

impl<P: Problem> Reduced<P> {
    pub fn new(full: P, basis: ModalBasis) -> Result<Reduced<P>, IntegrateError> {
        let dim = full.dim();
        if basis.v.nrows() != dim {
            return Err(IntegrateError::BadInput(format!(
                "the modal basis is for order {}, the problem has order {dim}",
                basis.v.nrows()
            )));
        }
        Ok(Reduced { full, basis, x: vec![0.0; dim], xdot: vec![0.0; dim] })
    }
}

impl<P: Problem> Problem for Reduced<P> {
    fn dim(&self) -> usize {
        self.basis.order()
    }
    fn rhs_into(&mut self, t: f64, z: &[f64], zdot: &mut [f64]) -> Result<(), IntegrateError> {
        self.basis.expand_into(z, &mut self.x);
        self.full.rhs_into(t, &self.x, &mut self.xdot)?;
        for (k, zk) in zdot.iter_mut().enumerate() {
            *zk = self.basis.w.column(k).iter().zip(&self.xdot).map(|(a, b)| a * b).sum();
        }
        Ok(())
    }
    fn state_name(&self, i: usize) -> String {
        format!("z[{i}]")
    }
}

/// What `rail reduce` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReductionReport {
    pub speed: f64,
    pub full_order: usize,
    pub reduced_order: usize,
    /// Kept roots (pairs once, Im > 0) with their modes and dominant coordinates.
    pub kept: Vec<Root>,
    /// The largest real part among the dropped roots, 1/s (how fast the slowest dropped
    /// solution decays), and its damping ratio.
    pub dropped_max_re: Option<f64>,
    pub dropped_damping_ratio: Option<f64>,
    /// The smallest damping ratio among the dropped roots.
    pub dropped_min_damping_ratio: Option<f64>,
}

/// The report of a reduction for display.
pub fn reduction_report(basis: &ModalBasis, coords: &[String], speed: f64) -> ReductionReport {
    let mut kept = Vec::new();
    let mut m = 0;
    for lam in &basis.kept {
        if lam.im < 0.0 {
            continue;
        }
        kept.push(Root::new(*lam, Mode::from_vector(&basis.modes[m], coords)));
        m += 1;
    }
    let damping = |l: &C64| if l.norm() > 0.0 { -l.re / l.norm() } else { 0.0 };
    let slowest = basis.dropped.first();
    ReductionReport {
        speed,
        full_order: 2 * basis.n,
        reduced_order: basis.order(),
        kept,
        dropped_max_re: slowest.map(|l| l.re),
        dropped_damping_ratio: slowest.map(damping),
        dropped_min_damping_ratio: basis.dropped.iter().map(damping).reduce(f64::min),
    }
}

impl std::fmt::Display for ReductionReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "order {} -> {} at V = {} m/s; kept roots:", self.full_order, self.reduced_order, self.speed)?;
        for r in &self.kept {
            writeln!(
                f,
                "  {:>12.6} {:+12.6}i  {:8.4} Hz  ζ = {:8.5}  dominant: {}",
                r.re,
                r.im,
                r.freq_hz,
                r.damping_ratio,
                r.mode.dominant.join(", ")
            )?;
        }
        match (self.dropped_max_re, self.dropped_damping_ratio, self.dropped_min_damping_ratio) {
            (Some(re), Some(z), Some(zmin)) => {
                write!(f, "dropped: slowest Re λ = {re:.6} 1/s (ζ = {z:.5}); least damping ratio among them {zmin:.5}")
            }
            _ => write!(f, "dropped: none"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::FnProblem;

    /// Two decoupled oscillators, slow ẍ + 0.02 ẋ + x = 0 and fast ÿ + 20 ẏ + 400 y = 0, and a
    /// third coordinate with real roots (λ² + 50λ + 100: −2.09, −47.9): by Re λ the order is the
    /// slow pair −0.01 ± i sqrt(0.9999), −2.09, the pair −10 ± 17.32i, −47.9.
    fn lin() -> LinearMatrices {
        LinearMatrices {
            m: DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 1.0, 1.0])),
            b: DMatrix::from_row_slice(3, 3, &[0.02, 0.0, 0.0, 0.0, 20.0, 1.0, 0.0, 0.0, 50.0]),
            c: DMatrix::from_row_slice(3, 3, &[1.0, 0.5, 0.0, 0.0, 400.0, 0.0, 0.0, 3.0, 100.0]),
        }
    }

    #[test]
    fn reduced_roots_are_the_kept_roots() {
        let l = lin();
        let a = first_order(&l).unwrap();
        let full = eig(&a, Vectors::None).unwrap();
        for keep in [2, 3, 5, 6] {
            let basis = modal_basis(&l, keep).unwrap();
            let r = eig(&basis.reduced_matrix(&a), Vectors::None).unwrap();
            let (mut got, mut want) = (r.values.clone(), basis.kept.clone());
            got.sort_by(root_order);
            want.sort_by(root_order);
            for (g, w) in got.iter().zip(&want) {
                // 1e-9 relative to |A| ~ 400: rounding of the 6×6 decomposition.
                assert!((g - w).norm() < 1e-9 * 400.0, "keep {keep}: {g} vs {w}");
                assert!(full.values.iter().any(|v| (v - w).norm() < 1e-12 * 400.0));
            }
        }
        // The slow pair is the closed form −ζω ± iω sqrt(1 − ζ²), ω = 1, ζ = 0.01.
        let basis = modal_basis(&l, 2).unwrap();
        assert!((basis.kept[0] - C64::new(-0.01, (1.0_f64 - 1e-4).sqrt())).norm() < 1e-12);
    }

    #[test]
    fn splitting_a_pair_or_keeping_nothing_is_an_error() {
        assert!(matches!(modal_basis(&lin(), 1), Err(AnalysisError::BadInput(m)) if m.contains("split")));
        assert!(modal_basis(&lin(), 0).is_err() && modal_basis(&lin(), 7).is_err());
    }

    #[test]
    fn projected_linear_rhs_integrates_the_slow_mode() {
        // For a linear f, ż = Wᵀ A V z exactly: integrate from x0 = V z0 and compare with the
        // closed form of the slow oscillator x(t) = e^{−0.01 t} cos(ω_d t) (x(0) = 1 and
        // ẋ(0) = −0.01 chosen so the sine term vanishes: ẋ(0) = −ζω x(0)).
        let l = lin();
        let a = first_order(&l).unwrap();
        let basis = modal_basis(&l, 2).unwrap();
        let full = FnProblem::new(&["x", "y", "w", "xd", "yd", "wd"], move |_t, x: &[f64], xd: &mut [f64]| {
            let r = &a * nalgebra::DVector::from_column_slice(x);
            xd.copy_from_slice(r.as_slice());
        });
        let mut red = Reduced::new(full, basis.clone()).unwrap();
        // The rows of y and w do not involve x, so the slow mode is (1, 0, 0, λ, 0, 0) and x0
        // lies in its real span {(1, 0, 0, −0.01, 0, 0), (0, 0, 0, ω_d, 0, 0)}.
        let x0 = [1.0, 0.0, 0.0, -0.01, 0.0, 0.0];
        let z0 = basis.project(&x0);
        let mut back = [0.0; 6];
        basis.expand_into(&z0, &mut back);
        for (b, x) in back.iter().zip(&x0) {
            assert!((b - x).abs() < 1e-12, "x0 lies in the slow subspace: {back:?}");
        }
        let opts = crate::integrate::Options { rtol: 1e-10, atol: 1e-12, ..Default::default() };
        let sol = crate::integrate::Dopri5::new(opts)
            .solve(&mut red, 0.0, &z0, 10.0, crate::integrate::Output::Times(vec![10.0]), &mut [])
            .unwrap();
        basis.expand_into(&sol.x_final, &mut back);
        let wd = (1.0_f64 - 1e-4).sqrt();
        let exact = (-0.1_f64).exp() * (wd * 10.0).cos();
        // 1e-8: rtol 1e-10 accumulated over ~1.6 periods.
        assert!((back[0] - exact).abs() < 1e-8, "{} vs {exact}", back[0]);
    }
}
