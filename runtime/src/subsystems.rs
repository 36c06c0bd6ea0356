//! Subsystem decomposition (seed stability-of-locomotives-and-cars): split
//! `M q̈ + B q̇ + C q = 0` into independent subsystems by a change of variables `q = S y`.
//!
//! Two sources of S:
//! - the coupling pattern: coordinates i and j are coupled when `M`, `B` or `C` has a nonzero
//!   (i, j) or (j, i) entry; the connected components of that graph are independent blocks,
//!   and S is the permutation that groups them;
//! - a mirror symmetry, given as [`MirrorPair`]s (the reflection maps `q_a` to `sign · q_b`):
//!   S is orthogonal, its columns `(e_a + sign·e_b)/√2` span the symmetric part and
//!   `(e_a − sign·e_b)/√2` the antisymmetric part (a coordinate paired with itself is
//!   symmetric for sign +1 and antisymmetric for −1; unlisted coordinates are symmetric).
//!   The transformed matrices `SᵀMS, SᵀBS, SᵀCS` must not couple the two parts; if they do,
//!   the model is not symmetric at these parameter values and the split is refused with the
//!   size of the coupling.
//!
//! After [`decompose`]: each subsystem has its basis (columns of S), its matrices and its
//! eigenvalues, and the multiset union of the subsystems' eigenvalues is the whole system's
//! (S is nonsingular and the transformed matrices are block diagonal).

use std::fmt;

use nalgebra::DMatrix;
use serde::Serialize;

use crate::eigen::{AnalysisError, Vectors, check_matrices, eig_linear, sorted_values};
use crate::model::{Linear, LinearExt, LinearMatrices};

/// An entry counts as coupling when larger than this fraction of its matrix's largest entry.
pub const COUPLING_TOL: f64 = 1e-12;

/// The mirror symmetry's coupling between its parts may be this fraction of the largest entry
/// (rounding of `SᵀMS` is ~1e-16 of it).
pub const SYMMETRY_TOL: f64 = 1e-10;

/// The reflection maps coordinate `a` to `sign · q_b` (and `b` to `sign · q_a`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MirrorPair {
    pub a: usize,
    pub b: usize,
    pub sign: f64,
}

/// Which part of a mirror split a subsystem belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    Whole,
    Symmetric,
    Antisymmetric,
}

/// A root (plain, for JSON).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Eigenvalue {
    pub re: f64,
    pub im: f64,
}

/// One independent subsystem.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Subsystem {
    pub part: Part,
    /// Labels of the subsystem's coordinates: a coordinate name, or `a+b` / `a-b` for the
    /// normalised sum and difference of a mirror pair.
    pub coords: Vec<String>,
    /// `q = S y`: the columns of S for this subsystem (n × k).
    #[serde(skip)]
    pub basis: DMatrix<f64>,
    #[serde(skip)]
    pub matrices: LinearMatrices,
    pub eigenvalues: Vec<Eigenvalue>,
}

/// A decomposition into independent subsystems (`rail subsystems --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decomposition {
    pub speed: f64,
    pub subsystems: Vec<Subsystem>,
}

/// Connected components of the coupling pattern of `M, B, C`, each sorted, ordered by their
/// first coordinate.
pub fn independent_blocks(lin: &LinearMatrices) -> Result<Vec<Vec<usize>>, AnalysisError> {
    let n = check_matrices(lin)?;
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for mat in [&lin.m, &lin.b, &lin.c] {
        let tol = COUPLING_TOL * mat.amax();
        for i in 0..n {
            for j in 0..n {
                if i != j && mat[(i, j)].abs() > tol {
                    let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                    if ri != rj {
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
            }
        }
    }
    let mut blocks: Vec<Vec<usize>> = Vec::new();
    let mut index_of_root = vec![usize::MAX; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        if index_of_root[r] == usize::MAX {
            index_of_root[r] = blocks.len();
            blocks.push(Vec::new());
        }
        blocks[index_of_root[r]].push(i);
    }
    Ok(blocks)
}

/// The orthogonal mirror basis: (symmetric columns, their labels), (antisymmetric, labels).
/// Columns of S as sparse entries (row, value), with the label of the new coordinate.
type BasisColumns = Vec<(Vec<(usize, f64)>, String)>;

/// The basis of one part of a mirror split: columns of S and their labels.
type PartBasis = (DMatrix<f64>, Vec<String>);

fn mirror_basis(n: usize, pairs: &[MirrorPair], coords: &[String]) -> Result<(PartBasis, PartBasis), AnalysisError> {
    let mut seen = vec![false; n];
    let (mut sym, mut anti): (BasisColumns, BasisColumns) = (vec![], vec![]);
    let r = std::f64::consts::FRAC_1_SQRT_2;
    for p in pairs {
        if p.a >= n || p.b >= n {
            return Err(AnalysisError::BadInput(format!(
                "mirror pair ({}, {}) names a coordinate beyond the {n} of the model",
                p.a, p.b
            )));
        }
        if p.sign != 1.0 && p.sign != -1.0 {
            return Err(AnalysisError::BadInput(format!("mirror pair sign must be +1 or −1, got {}", p.sign)));
        }
        for i in [p.a, p.b] {
            if seen[i] {
                return Err(AnalysisError::BadInput(format!("coordinate `{}` is in two mirror pairs", coords[i])));
            }
            seen[i] = true;
        }
        let (a, b) = (&coords[p.a], &coords[p.b]);
        if p.a == p.b {
            let col = vec![(p.a, 1.0)];
            if p.sign > 0.0 { sym.push((col, a.clone())) } else { anti.push((col, a.clone())) }
        } else {
            let (plus, minus) = (format!("{a}+{b}"), format!("{a}-{b}"));
            let (s_label, a_label) = if p.sign > 0.0 { (plus, minus) } else { (minus, plus) };
            sym.push((vec![(p.a, r), (p.b, p.sign * r)], s_label));
            anti.push((vec![(p.a, r), (p.b, -p.sign * r)], a_label));
        }
    }
    for (i, name) in coords.iter().enumerate() {
        if !seen[i] {
            sym.push((vec![(i, 1.0)], name.clone()));
        }
    }
    let to_matrix = |cols: &BasisColumns| {
        let mut s = DMatrix::zeros(n, cols.len());
        for (j, (entries, _)) in cols.iter().enumerate() {
            for &(i, x) in entries {
                s[(i, j)] = x;
            }
        }
        s
    };
    let sym_part = (to_matrix(&sym), sym.into_iter().map(|c| c.1).collect());
    let anti_part = (to_matrix(&anti), anti.into_iter().map(|c| c.1).collect());
    Ok((sym_part, anti_part))
}

fn project(lin: &LinearMatrices, s: &DMatrix<f64>) -> LinearMatrices {
    LinearMatrices { m: s.transpose() * &lin.m * s, b: s.transpose() * &lin.b * s, c: s.transpose() * &lin.c * s }
}

/// Splits `lin` into independent subsystems: by the mirror symmetry first (when given), then
/// by the coupling pattern within each part.
pub fn decompose(
    lin: &LinearMatrices,
    coords: &[String],
    mirror: Option<&[MirrorPair]>,
    speed: f64,
) -> Result<Decomposition, AnalysisError> {
    let n = check_matrices(lin)?;
    if coords.len() != n {
        return Err(AnalysisError::Dimension { what: "coordinate names", expected: n, found: coords.len() });
    }
    let parts: Vec<(Part, DMatrix<f64>, Vec<String>)> = match mirror {
        None => vec![(Part::Whole, DMatrix::identity(n, n), coords.to_vec())],
        Some(pairs) => {
            let ((s_sym, l_sym), (s_anti, l_anti)) = mirror_basis(n, pairs, coords)?;
            for (name, mat) in [("M", &lin.m), ("B", &lin.b), ("C", &lin.c)] {
                let coupling =
                    (s_sym.transpose() * mat * &s_anti).amax().max((s_anti.transpose() * mat * &s_sym).amax());
                let scale = mat.amax();
                if coupling > SYMMETRY_TOL * scale {
                    return Err(AnalysisError::NotSymmetric { matrix: name, coupling, scale });
                }
            }
            vec![(Part::Symmetric, s_sym, l_sym), (Part::Antisymmetric, s_anti, l_anti)]
        }
    };
    let mut subsystems = Vec::new();
    for (part, s, labels) in parts {
        if s.ncols() == 0 {
            continue;
        }
        let projected = project(lin, &s);
        for block in independent_blocks(&projected)? {
            let basis = DMatrix::from_fn(n, block.len(), |i, j| s[(i, block[j])]);
            let matrices = project(lin, &basis);
            let values = eig_linear(&matrices, Vectors::None).map_err(|e| e.at_speed(speed))?.values;
            subsystems.push(Subsystem {
                part,
                coords: block.iter().map(|&j| labels[j].clone()).collect(),
                basis,
                matrices,
                eigenvalues: sorted_values(&values).into_iter().map(|z| Eigenvalue { re: z.re, im: z.im }).collect(),
            });
        }
    }
    Ok(Decomposition { speed, subsystems })
}

/// [`decompose`] for a model at its current parameter values.
pub fn subsystems<T: Linear + ?Sized>(
    model: &T,
    mirror: Option<&[MirrorPair]>,
) -> Result<Decomposition, AnalysisError> {
    decompose(&model.linear(), &model.coord_names(), mirror, model.speed())
}

impl fmt::Display for Decomposition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} independent subsystems at V = {} m/s", self.subsystems.len(), self.speed)?;
        for (k, s) in self.subsystems.iter().enumerate() {
            let part = match s.part {
                Part::Whole => "",
                Part::Symmetric => " (symmetric)",
                Part::Antisymmetric => " (antisymmetric)",
            };
            write!(f, "\n{}. order {}{part}: {}", k + 1, 2 * s.coords.len(), s.coords.join(", "))?;
            let h = s.eigenvalues.first().map_or(f64::NEG_INFINITY, |e| e.re);
            write!(f, "; h_max = {h:.6e} 1/s")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::{C64, spectral_radius, spectrum_distance};
    use crate::model::Model;
    use crate::reference::HandModel;

    fn all_values(d: &Decomposition) -> Vec<C64> {
        d.subsystems.iter().flat_map(|s| s.eigenvalues.iter().map(|e| C64::new(e.re, e.im))).collect()
    }

    #[test]
    fn uncoupled_chain_splits_into_its_wheelsets() {
        let chain = HandModel::wheelset_chain(4, false).with("kc", 0.0).with("kc_psi", 0.0).with("cc", 0.0);
        let d = subsystems(&chain, None).unwrap();
        let coords: Vec<Vec<String>> = d.subsystems.iter().map(|s| s.coords.clone()).collect();
        assert_eq!(coords, [["y1", "psi1"], ["y2", "psi2"], ["y3", "psi3"], ["y4", "psi4"]]);
        let whole = eig_linear(&chain.linear(), Vectors::None).unwrap().values;
        // Four identical blocks: every root fourfold; the parts reproduce them to ~ε‖A‖.
        let dist = spectrum_distance(&whole, &all_values(&d), spectral_radius(&whole)).unwrap();
        assert!(dist < 1e-10, "{dist:e}");
    }

    #[test]
    fn fore_aft_mirror_splits_a_chain_and_keeps_its_spectrum() {
        // Reversing the open chain (wheelset i ↔ N+1−i) leaves I⊗M0, I⊗B0 + L⊗B1, I⊗C0 + L⊗C1
        // unchanged (the path Laplacian is reversal-invariant), so the split is exact.
        let mut chain = HandModel::wheelset_chain(5, false);
        chain.set_speed(90.0);
        let pairs = [
            MirrorPair { a: 0, b: 8, sign: 1.0 },
            MirrorPair { a: 1, b: 9, sign: 1.0 },
            MirrorPair { a: 2, b: 6, sign: 1.0 },
            MirrorPair { a: 3, b: 7, sign: 1.0 },
        ];
        let d = subsystems(&chain, Some(&pairs)).unwrap();
        let orders: Vec<(Part, usize)> = d.subsystems.iter().map(|s| (s.part, s.coords.len())).collect();
        // Symmetric: y1+y5, psi1+psi5, y2+y4, psi2+psi4, y3, psi3 (6); antisymmetric: 4.
        assert_eq!(orders, [(Part::Symmetric, 6), (Part::Antisymmetric, 4)]);
        assert_eq!(d.subsystems[1].coords, ["y1-y5", "psi1-psi5", "y2-y4", "psi2-psi4"]);
        let whole = eig_linear(&chain.linear(), Vectors::None).unwrap().values;
        let dist = spectrum_distance(&whole, &all_values(&d), spectral_radius(&whole)).unwrap();
        assert!(dist < 1e-10, "{dist:e}");
    }

    #[test]
    fn broken_symmetry_is_refused_with_its_size() {
        let chain = HandModel::wheelset_chain(2, false);
        let mut lin = chain.linear();
        lin.c[(0, 0)] += 1.0e5; // stiffer lateral spring on wheelset 1 only
        let pairs = [MirrorPair { a: 0, b: 2, sign: 1.0 }, MirrorPair { a: 1, b: 3, sign: 1.0 }];
        match decompose(&lin, &chain.coord_names(), Some(&pairs), 30.0) {
            // (e_y1+e_y2)ᵀ ΔC (e_y1−e_y2)/2 = 1e5/2.
            Err(AnalysisError::NotSymmetric { matrix: "C", coupling, .. }) => assert!((coupling - 5.0e4).abs() < 1e-6),
            other => panic!("expected NotSymmetric, got {other:?}"),
        }
        let bad = [MirrorPair { a: 0, b: 7, sign: 1.0 }];
        assert!(matches!(decompose(&lin, &chain.coord_names(), Some(&bad), 30.0), Err(AnalysisError::BadInput(_))));
    }
}
