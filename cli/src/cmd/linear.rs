//! `rail linear FILE [--speed V] [--set NAME=VALUE]... [--json]`: the linear matrices about the
//! undisturbed motion, `M q̈ + B q̇ + C q = 0`, and their force structure `B = D + G`,
//! `C = K + N` (symmetric and skew parts), row-major, SI units, coordinates in declaration
//! order (DESIGN.md "CLI contract"). Evaluated like every analysis command: through the tape
//! (or the compiled `--builtin`) and `LinearMatrices::{d, g, k, n_circ}`.

use nalgebra::DMatrix;
use rail_codegen::mechanics::{self, DeriveOptions};
use rail_runtime::{LinearExt, Model};

use crate::analysis::{self, ModelArgs};
use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
}

/// Derives the model's equations; derivation errors are bad input, rendered against its sources.
pub fn derive(model: &rail_dsl::ir::Model) -> Result<mechanics::Derivation, Failure> {
    mechanics::derive_detailed(model, &DeriveOptions::default()).map_err(|diags| {
        let sources: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
        Failure::BadInput(rail_dsl::diag::render(&diags, &sources, common::stderr_color()))
    })
}

fn rows(a: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..a.nrows()).map(|i| (0..a.ncols()).map(|j| a[(i, j)]).collect()).collect()
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load_any(&args.model, args.speed)?;
    let model = &loaded.model;
    let lin = model.linear();
    let n = lin.n();
    let (m, b, c) = (&lin.m, &lin.b, &lin.c);
    if let Some(bad) = m.iter().chain(b.iter()).chain(c.iter()).find(|x| !x.is_finite()) {
        return Err(Failure::Analysis(format!(
            "the linear matrices are not finite ({bad}) at these parameter values (a zero speed or radius?)"
        )));
    }
    let (dm, g, k, nm) = (lin.d(), lin.g(), lin.k(), lin.n_circ());
    let coords = model.coord_names();
    let speed = model.speed_index().map(|i| model.param(i));
    if args.model.json {
        let out = serde_json::json!({
            "coords": coords,
            "speed": speed,
            "M": rows(m), "B": rows(b), "C": rows(c),
            "D": rows(&dm), "G": rows(&g), "K": rows(&k), "N": rows(&nm),
        });
        return analysis::write_stdout(&format!("{out}\n"));
    }
    let mut text = match speed {
        Some(v) => format!("{}: M q'' + B q' + C q = 0 at V = {v} m/s\n", model.name()),
        None => format!("{}: M q'' + B q' + C q = 0\n", model.name()),
    };
    text += &format!("q = ({})\n", coords.join(", "));
    for (name, what, a) in [
        ("M", "mass", m),
        ("B", "velocity", b),
        ("C", "stiffness", c),
        ("D", "dissipative, symmetric part of B", &dm),
        ("G", "gyroscopic, skew part of B", &g),
        ("K", "potential, symmetric part of C", &k),
        ("N", "circulatory, skew part of C", &nm),
    ] {
        text += &format!("\n{name} ({what}):\n");
        let w = coords.iter().map(|c| c.len()).max().unwrap_or(1);
        for i in 0..n {
            let row: Vec<String> = (0..n).map(|j| format!("{:>13.6e}", a[(i, j)])).collect();
            text += &format!("  {:>w$}  {}\n", coords[i], row.join(" "));
        }
    }
    analysis::write_stdout(&text)
}
