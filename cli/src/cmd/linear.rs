//! `rail linear FILE [--speed V] [--set NAME=VALUE]... [--json]`: the linear matrices about the
//! undisturbed motion, `M q̈ + B q̇ + C q = 0`, and their force structure `B = D + G`,
//! `C = K + N` (symmetric and skew parts), row-major, SI units, coordinates in declaration
//! order (DESIGN.md "CLI contract").

use rail_codegen::mechanics::{self, DeriveOptions};

use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file.
    pub file: std::path::PathBuf,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Override a parameter, SI units (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = common::parse_set)]
    pub set: Vec<(String, f64)>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Derives the model's equations; derivation errors are bad input, rendered against its sources.
pub fn derive(model: &rail_dsl::ir::Model) -> Result<mechanics::Derivation, Failure> {
    mechanics::derive_detailed(model, &DeriveOptions::default()).map_err(|diags| {
        let sources: Vec<(String, String)> = model.sources.iter().map(|s| (s.path.clone(), s.text.clone())).collect();
        Failure::BadInput(rail_dsl::diag::render(&diags, &sources, common::stderr_color()))
    })
}

fn rows(a: &[f64], n: usize) -> Vec<Vec<f64>> {
    (0..n).map(|i| a[i * n..(i + 1) * n].to_vec()).collect()
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = common::load_model(&args.file)?;
    let model = &loaded.model;
    let values = common::parameter_values(model, &args.set, args.speed)?;
    let d = derive(model)?;
    let n = d.eom.n();
    let [m, b, c] = d.eom.linear_at(&values);
    if let Some(bad) = m.iter().chain(&b).chain(&c).find(|x| !x.is_finite()) {
        return Err(Failure::Analysis(format!(
            "the linear matrices are not finite ({bad}) at these parameter values (a zero speed or radius?)"
        )));
    }
    let (dm, g) = mechanics::force_structure(&b, n);
    let (k, nm) = mechanics::force_structure(&c, n);
    let coords: Vec<&str> = model.coords.iter().map(|c| c.name.as_str()).collect();
    let speed = model.speed.map(|p| values[p.index()]);
    if args.json {
        let out = serde_json::json!({
            "coords": coords,
            "speed": speed,
            "M": rows(&m, n), "B": rows(&b, n), "C": rows(&c, n),
            "D": rows(&dm, n), "G": rows(&g, n), "K": rows(&k, n), "N": rows(&nm, n),
        });
        return crate::analysis::write_stdout(&format!("{out}\n"));
    }
    let mut text = match speed {
        Some(v) => format!("{}: M q'' + B q' + C q = 0 at V = {v} m/s\n", model.name),
        None => format!("{}: M q'' + B q' + C q = 0\n", model.name),
    };
    text += &format!("q = ({})\n", coords.join(", "));
    for (name, what, a) in [
        ("M", "mass", &m),
        ("B", "velocity", &b),
        ("C", "stiffness", &c),
        ("D", "dissipative, symmetric part of B", &dm),
        ("G", "gyroscopic, skew part of B", &g),
        ("K", "potential, symmetric part of C", &k),
        ("N", "circulatory, skew part of C", &nm),
    ] {
        text += &format!("\n{name} ({what}):\n");
        let w = coords.iter().map(|c| c.len()).max().unwrap_or(1);
        for i in 0..n {
            let row: Vec<String> = (0..n).map(|j| format!("{:>13.6e}", a[i * n + j])).collect();
            text += &format!("  {:>w$}  {}\n", coords[i], row.join(" "));
        }
    }
    crate::analysis::write_stdout(&text)
}
