//! The wheelset with an inertial balancer (seed wheelset-lyapunov-stability, section 4),
//! derived from models/wheelset_balancer.rail, against the seed's linear system, in
//! q = (y, ψ, yb, ψb):
//!   m  ÿ  + 2 ky (y − yb) + 2 f (ẏ/V − ψ) = 0
//!   J  ψ̈  + 2 kx b² (ψ − ψb) + 2 f d (d ψ̇/V + γ y/r0) = 0
//!   mb ÿb + 2 ky (yb − y) = 0
//!   Jb ψ̈b + 2 kx b² (ψb − ψ) = 0

use std::path::PathBuf;

use rail_codegen::mechanics::{self, DeriveOptions};

#[test]
fn wheelset_balancer_equals_the_seed_system() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/wheelset_balancer.rail");
    let model = rail_dsl::load(&path).map_err(|r| r.diagnostics).unwrap().model;
    let eom = mechanics::derive(&model, &DeriveOptions::default()).unwrap();
    let names: Vec<&str> = model.coords.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["y", "psi", "yb", "psib"]);
    let mut values = model.param_values();
    for speed in [5.0, 30.0, 90.0] {
        values[model.speed.unwrap().index()] = speed;
        let p = |n: &str| values[model.param_id(n).unwrap().index()];
        let (m, j, mb, jb, f, v) = (p("m"), p("J"), p("mb"), p("Jb"), p("f"), p("V"));
        let (ky, kx, b, d, g, r0) = (p("ky"), p("kx"), p("b"), p("d"), p("gamma"), p("r0"));
        let kb = 2.0 * kx * b * b;
        #[rustfmt::skip]
        let want = [
            vec![m, 0.0, 0.0, 0.0,  0.0, j, 0.0, 0.0,  0.0, 0.0, mb, 0.0,  0.0, 0.0, 0.0, jb],
            vec![2.0 * f / v, 0.0, 0.0, 0.0,  0.0, 2.0 * f * d * d / v, 0.0, 0.0,
                 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0],
            vec![2.0 * ky, -2.0 * f, -2.0 * ky, 0.0,  2.0 * f * d * g / r0, kb, 0.0, -kb,
                 -2.0 * ky, 0.0, 2.0 * ky, 0.0,  0.0, -kb, 0.0, kb],
        ];
        let got = eom.linear_at(&values);
        for k in 0..3 {
            let scale = want[k].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            for i in 0..16 {
                // A few products of the parameters each: 1e-12 of the matrix scale.
                assert!(
                    (got[k][i] - want[k][i]).abs() <= 1e-12 * scale,
                    "V = {speed}: {}[{}, {}] = {}, seed {}",
                    ["M", "B", "C"][k],
                    names[i / 4],
                    names[i % 4],
                    got[k][i],
                    want[k][i]
                );
            }
        }
    }
}
