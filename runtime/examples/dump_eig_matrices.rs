//! Writes first-order matrices A of hand-assembled rail-like systems, with rail's eigenvalues
//! and its time per eigen-decomposition (left + right vectors), as JSON for
//! `bench/compare/eig_scipy.py`.
//!
//! `cargo run --release -p rail-runtime --example dump_eig_matrices > bench/compare/eig_matrices.json`

use std::time::Instant;

use rail_runtime::LinearExt;
use rail_runtime::eigen::{Vectors, eig, first_order};
use rail_runtime::model::Model;
use rail_runtime::reference::HandModel;

fn main() {
    let mut cases = Vec::new();
    for (wheelsets, ring, speed) in
        [(8, false, 80.0), (9, false, 80.0), (9, true, 120.0), (15, false, 80.0), (30, false, 80.0)]
    {
        let mut chain = HandModel::wheelset_chain(wheelsets, ring);
        chain.set_speed(speed);
        let a = first_order(&chain.linear()).expect("M is regular");
        let e = eig(&a, Vectors::LeftAndRight).expect("converges");
        // Time: repeat for at least 0.3 s, report the mean per call.
        let start = Instant::now();
        let mut reps = 0u32;
        while start.elapsed().as_secs_f64() < 0.3 {
            std::hint::black_box(eig(&a, Vectors::LeftAndRight).expect("converges"));
            reps += 1;
        }
        let micros = start.elapsed().as_secs_f64() * 1e6 / reps as f64;
        let rows: Vec<Vec<f64>> = a.row_iter().map(|r| r.iter().copied().collect()).collect();
        let values: Vec<[f64; 2]> = e.values.iter().map(|z| [z.re, z.im]).collect();
        cases.push(serde_json::json!({
            "name": chain.name(),
            "order": a.nrows(),
            "speed": speed,
            "a": rows,
            "rail_eigenvalues": values,
            "rail_us_left_right": micros,
        }));
    }
    println!("{}", serde_json::to_string(&cases).expect("serialisable"));
}
