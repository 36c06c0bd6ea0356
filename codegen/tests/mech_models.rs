//! Every bundled model in `models/` derives, under both cyclic treatments, to equations whose
//! undisturbed motion is an equilibrium and whose mass matrix is symmetric positive definite.

mod support;

use std::path::PathBuf;

use rail_codegen::mechanics::{self, CyclicTreatment, DeriveOptions};

fn bundled() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rail"))
        .collect();
    paths.sort();
    paths
}

/// Cholesky factorisation succeeds: symmetric positive definite.
fn positive_definite(a: &[f64], n: usize) -> bool {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
            if i == j {
                let d = a[i * n + i] - s;
                if d <= 0.0 {
                    return false;
                }
                l[i * n + i] = d.sqrt();
            } else {
                l[i * n + j] = (a[i * n + j] - s) / l[j * n + j];
            }
        }
    }
    true
}

#[test]
fn every_bundled_model_derives() {
    let paths = bundled();
    assert!(paths.len() >= 6, "models/ has {} models", paths.len());
    for path in paths {
        let model = support::load_path(path.clone());
        for cyclic in [CyclicTreatment::Routh, CyclicTreatment::Prescribed] {
            let d = mechanics::derive_detailed(&model, &DeriveOptions { cyclic })
                .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
            assert!(d.warnings.is_empty(), "{}: {:?}", path.display(), d.warnings);
            let n = d.eom.n();
            let [m, b, c] = d.eom.linear_at(&model.param_values());
            assert!(m.iter().chain(&b).chain(&c).all(|x| x.is_finite()));
            for i in 0..n {
                for j in 0..n {
                    // M = ∂²R2/∂q̇∂q̇ is symmetric by construction up to the order of summation.
                    let tol = 1e-12 * (m[i * n + i].abs() + m[j * n + j].abs());
                    assert!((m[i * n + j] - m[j * n + i]).abs() <= tol, "{}: M not symmetric", path.display());
                }
            }
            assert!(positive_definite(&m, n), "{}: M not positive definite: {m:?}", path.display());
        }
    }
}
