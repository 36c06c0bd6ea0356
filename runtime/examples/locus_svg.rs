//! Writes the root locus of the equal-frequency suspended wheelset (seed 2 eq. 3) over
//! 1..150 m/s as SVG and CSV: `cargo run -p rail-runtime --example locus_svg -- OUT_PREFIX`.

use rail_runtime::locus::{LocusOptions, root_locus};
use rail_runtime::reference::HandModel;

fn main() {
    let prefix = std::env::args().nth(1).unwrap_or_else(|| "locus".into());
    // kx b²/J = ky/m: V_cr = sqrt(τ d r0/γ) ≈ 94.87 m/s.
    let mut w = HandModel::suspended_wheelset().with("kx", 1.0e6 * 800.0 / 1500.0);
    let locus = root_locus(&mut w, &LocusOptions { range: Some((5.0, 150.0)), points: 300 }).expect("locus");
    std::fs::write(format!("{prefix}.svg"), locus.to_svg().expect("svg")).expect("write svg");
    std::fs::write(format!("{prefix}.csv"), locus.to_csv()).expect("write csv");
    println!("{locus}");
}
