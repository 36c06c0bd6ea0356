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
//!   The transformed matrices `SᵀMS, SᵀBS, SᵀCS` must not couple the two parts. If they do,
//!   the declared mirror is not a symmetry at these parameter values: that is a result, not a
//!   failure ([`MirrorCheck`] with `holds: false`, the matrix and size of the coupling), and
//!   the split is made by the coupling pattern alone.
//!
//! Which mirror a rail vehicle has (the decision behind the models' `mirror` lines): on
//! straight track the true symmetry is the left/right one, which decouples the lateral motion
//! (y, ψ, φ) from the vertical and longitudinal (z, θ, x). The models in `models/` keep only
//! lateral coordinates, so that mirror maps every coordinate to its negative: the antisymmetric
//! part is the whole system and the split is trivial. The fore-aft mirror (front and rear
//! bogies and wheelsets swap, yaw angles change sign) is a symmetry of the inertia, the
//! suspension and the creep damping, but the direction of travel breaks it: the creep's y–ψ
//! coupling (`−2 f22 ψ` in the lateral equation, `2 f11 d γ y/r0` in the yaw one) changes sign
//! under it, at every speed (it does not depend on V). So `bogie_two_axle` and `car_passenger`
//! keep their declared fore-aft mirror and `rail subsystems` reports it as broken, with the
//! creep coupling as its size (for two wheelsets: `2 f22` in C, see the tests); the split that
//! is performed is the coupling-pattern one, and its parts reproduce the whole spectrum.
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

/// Whether a declared mirror is a symmetry of the matrices at the analysed parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MirrorCheck {
    /// `SᵀMS, SᵀBS, SᵀCS` are block diagonal to [`SYMMETRY_TOL`]: the split was made.
    pub holds: bool,
    /// The matrix with the largest coupling relative to its largest entry, `M`, `B` or `C`.
    pub matrix: String,
    /// Largest entry coupling the symmetric and antisymmetric parts in that matrix.
    pub coupling: f64,
    /// Largest entry of that matrix.
    pub scale: f64,
    /// `coupling / scale`.
    pub relative: f64,
}

/// A decomposition into independent subsystems (`rail subsystems --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decomposition {
    pub speed: f64,
    /// The declared mirror's check (`None` when none was declared).
    pub mirror: Option<MirrorCheck>,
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
        // A self-pair (`A <-> -A`) names its coordinate once.
        for i in if p.a == p.b { vec![p.a] } else { vec![p.a, p.b] } {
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
    let mut check = None;
    let mut parts: Vec<(Part, DMatrix<f64>, Vec<String>)> =
        vec![(Part::Whole, DMatrix::identity(n, n), coords.to_vec())];
    if let Some(pairs) = mirror {
        let ((s_sym, l_sym), (s_anti, l_anti)) = mirror_basis(n, pairs, coords)?;
        let mut worst: Option<MirrorCheck> = None;
        for (name, mat) in [("M", &lin.m), ("B", &lin.b), ("C", &lin.c)] {
            let coupling = (s_sym.transpose() * mat * &s_anti).amax().max((s_anti.transpose() * mat * &s_sym).amax());
            let scale = mat.amax();
            let relative = if scale > 0.0 { coupling / scale } else { 0.0 };
            if worst.as_ref().is_none_or(|w| relative > w.relative) {
                worst = Some(MirrorCheck { holds: true, matrix: name.to_string(), coupling, scale, relative });
            }
        }
        let mut worst = worst.expect("three matrices were checked");
        worst.holds = worst.relative <= SYMMETRY_TOL;
        if worst.holds {
            parts = vec![(Part::Symmetric, s_sym, l_sym), (Part::Antisymmetric, s_anti, l_anti)];
        }
        check = Some(worst);
    }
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
    Ok(Decomposition { speed, mirror: check, subsystems })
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
        match &self.mirror {
            Some(m) if m.holds => {
                write!(f, "\nthe declared mirror holds: split into symmetric and antisymmetric parts")?
            }
            Some(m) => write!(
                f,
                "\nthe declared mirror is not a symmetry at this speed: {} couples its symmetric and antisymmetric parts by {:.3e} ({:.3e} of its largest entry {:.3e}); split by the coupling pattern only",
                m.matrix, m.coupling, m.relative, m.scale
            )?,
            None => {}
        }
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
        let check = d.mirror.as_ref().unwrap();
        // An exact symmetry: the coupling is rounding of the 1/√2 products.
        assert!(check.holds && check.relative < 1e-14, "{check:?}");
        let orders: Vec<(Part, usize)> = d.subsystems.iter().map(|s| (s.part, s.coords.len())).collect();
        // Symmetric: y1+y5, psi1+psi5, y2+y4, psi2+psi4, y3, psi3 (6); antisymmetric: 4.
        assert_eq!(orders, [(Part::Symmetric, 6), (Part::Antisymmetric, 4)]);
        assert_eq!(d.subsystems[1].coords, ["y1-y5", "psi1-psi5", "y2-y4", "psi2-psi4"]);
        let whole = eig_linear(&chain.linear(), Vectors::None).unwrap().values;
        let dist = spectrum_distance(&whole, &all_values(&d), spectral_radius(&whole)).unwrap();
        assert!(dist < 1e-10, "{dist:e}");
        // A self-pair `y3 <-> y3` (the models write `psic <-> -psic`) says what leaving y3
        // out says: the same split.
        let mut with_self = pairs.to_vec();
        with_self.push(MirrorPair { a: 4, b: 4, sign: 1.0 });
        let again = subsystems(&chain, Some(&with_self)).unwrap();
        assert_eq!(again.subsystems.iter().map(|s| s.coords.len()).collect::<Vec<_>>(), [6, 4]);
    }

    #[test]
    fn broken_symmetry_is_reported_with_its_size() {
        let chain = HandModel::wheelset_chain(2, false);
        let mut lin = chain.linear();
        lin.c[(0, 0)] += 1.0e5; // stiffer lateral spring on wheelset 1 only
        // Reversal without the yaw sign (ψ1 ↔ ψ2) is a symmetry of the hand chain (identical
        // wheelsets without lever arms, so the creep terms map to themselves); the extra
        // spring alone breaks it: (e_y1+e_y2)ᵀ ΔC (e_y1−e_y2)/2 = 1e5/2.
        let pairs = [MirrorPair { a: 0, b: 2, sign: 1.0 }, MirrorPair { a: 1, b: 3, sign: 1.0 }];
        let d = decompose(&lin, &chain.coord_names(), Some(&pairs), 30.0).unwrap();
        let m = d.mirror.as_ref().unwrap();
        assert!(!m.holds && m.matrix == "C", "{m:?}");
        assert!((m.coupling - 5.0e4).abs() < 1e-6, "{m:?}");
        assert_eq!(d.subsystems.len(), 1);
        assert_eq!(d.subsystems[0].part, Part::Whole);
        assert!(d.to_string().contains("not a symmetry"), "{d}");
        let bad = [MirrorPair { a: 0, b: 7, sign: 1.0 }];
        assert!(matches!(decompose(&lin, &chain.coord_names(), Some(&bad), 30.0), Err(AnalysisError::BadInput(_))));
    }

    #[test]
    fn fore_aft_mirror_of_two_wheelsets_is_broken_by_the_creep_coupling() {
        // The models' fore-aft mirror y1 ↔ y2, ψ1 ↔ −ψ2 (yaw changes sign under x → −x).
        // Symmetric basis s_y = (e_y1+e_y2)/√2, s_ψ = (e_ψ1−e_ψ2)/√2, antisymmetric
        // a_y = (e_y1−e_y2)/√2, a_ψ = (e_ψ1+e_ψ2)/√2. Seed 2 eq. 3 per wheelset:
        // C[y,ψ] = −2f, C[ψ,y] = 2fdγ/r0; the inter-wheelset springs kc, kc_psi and damper cc
        // couple y1–y2 and ψ1–ψ2 only and are reversal-invariant, M and B are diagonal per
        // wheelset. So s_yᵀ C a_ψ = ½(C[y1,ψ1] + C[y2,ψ2]) = −2f and
        // s_ψᵀ C a_y = ½(C[ψ1,y1] + C[ψ2,y2]) = 2fdγ/r0; with dγ/r0 = 0.75·0.05/0.45 < 1 the
        // coupling is 2f, whatever V (M and B do not couple the parts).
        let pairs = [MirrorPair { a: 0, b: 2, sign: 1.0 }, MirrorPair { a: 1, b: 3, sign: -1.0 }];
        for v in [20.0, 120.0] {
            let mut chain = HandModel::wheelset_chain(2, false);
            chain.set_speed(v);
            let f = chain.param(chain.param_index("f").unwrap());
            let d = subsystems(&chain, Some(&pairs)).unwrap();
            let m = d.mirror.clone().unwrap();
            assert!(!m.holds && m.matrix == "C", "{m:?}");
            // Rounding of the 1/√2 products: ~1e-16 relative; 1e-12 leaves room.
            assert!((m.coupling - 2.0 * f).abs() < 1e-12 * f, "V = {v}: {} vs 2f = {}", m.coupling, 2.0 * f);
            // The split performed (coupling pattern: one block) reproduces the spectrum.
            let whole = eig_linear(&chain.linear(), Vectors::None).unwrap().values;
            let dist = spectrum_distance(&whole, &all_values(&d), spectral_radius(&whole)).unwrap();
            assert!(dist < 1e-12, "{dist:e}");
            let json = serde_json::to_value(&d).unwrap();
            assert_eq!(json["mirror"]["holds"], false);
        }
    }
}
