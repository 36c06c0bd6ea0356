//! Helpers shared by the mechanics tests: loading the bundled models and fixtures, and the
//! roots of characteristic polynomials.
#![allow(dead_code)]

use std::path::PathBuf;

pub fn load_path(path: PathBuf) -> rail_dsl::ir::Model {
    match rail_dsl::load(&path) {
        Ok(l) => l.model,
        Err(r) => panic!("{}: {:?}", path.display(), r.diagnostics),
    }
}

/// A model of `models/`.
pub fn load_model(name: &str) -> rail_dsl::ir::Model {
    load_path(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models").join(name))
}

/// A model of `tests/fixtures/models/`.
pub fn load_fixture(name: &str) -> rail_dsl::ir::Model {
    load_path(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/models").join(name))
}

pub fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/models").join(name)
}

pub fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// A polynomial with real coefficients, lowest degree first.
#[derive(Clone, Debug, PartialEq)]
pub struct Poly(pub Vec<f64>);

impl Poly {
    pub fn mul(&self, o: &Poly) -> Poly {
        let mut c = vec![0.0; self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly(c)
    }
    pub fn sub(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        Poly((0..n).map(|i| self.0.get(i).unwrap_or(&0.0) - o.0.get(i).unwrap_or(&0.0)).collect())
    }

    /// det(λ² M + λ B + C) for 2 × 2 row-major matrices.
    pub fn char_2x2(m: &[f64], b: &[f64], c: &[f64]) -> Poly {
        let e = |i: usize| Poly(vec![c[i], b[i], m[i]]);
        e(0).mul(&e(3)).sub(&e(1).mul(&e(2)))
    }

    /// All complex roots (re, im), by the Aberth–Ehrlich iteration on the monic polynomial,
    /// polished until the corrections stop shrinking.
    pub fn roots(&self) -> Vec<(f64, f64)> {
        let mut c = self.0.clone();
        while c.len() > 1 && *c.last().unwrap() == 0.0 {
            c.pop();
        }
        let n = c.len() - 1;
        let lead = c[n];
        let c: Vec<f64> = c.iter().map(|x| x / lead).collect();
        // Start on a circle of the Cauchy bound radius.
        let r = 1.0 + c[..n].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let mut z: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.25) / n as f64 + 0.4;
                (r * t.cos(), r * t.sin())
            })
            .collect();
        let cmul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let cdiv = |a: (f64, f64), b: (f64, f64)| {
            let d = b.0 * b.0 + b.1 * b.1;
            ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
        };
        for _ in 0..500 {
            let mut moved = 0.0f64;
            for i in 0..n {
                // p(z) and p'(z) by Horner.
                let (mut p, mut dp) = ((1.0, 0.0), (0.0, 0.0));
                for k in (0..n).rev() {
                    dp = cmul(dp, z[i]);
                    dp = (dp.0 + p.0, dp.1 + p.1);
                    p = cmul(p, z[i]);
                    p = (p.0 + c[k], p.1);
                }
                if p == (0.0, 0.0) {
                    continue;
                }
                let ratio = cdiv(p, dp);
                let mut s = (0.0, 0.0);
                for j in 0..n {
                    if j != i {
                        let d = (z[i].0 - z[j].0, z[i].1 - z[j].1);
                        let inv = cdiv((1.0, 0.0), d);
                        s = (s.0 + inv.0, s.1 + inv.1);
                    }
                }
                let denom = (1.0 - cmul(ratio, s).0, -cmul(ratio, s).1);
                let w = cdiv(ratio, denom);
                z[i] = (z[i].0 - w.0, z[i].1 - w.1);
                let size = (z[i].0.hypot(z[i].1)).max(1e-300);
                moved = moved.max(w.0.hypot(w.1) / size);
            }
            if moved < 1e-15 {
                break;
            }
        }
        z
    }
}
