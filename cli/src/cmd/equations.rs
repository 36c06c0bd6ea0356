//! `rail equations FILE [--latex]`: the derived equations of motion, one per coordinate, each
//! split by force kind (inertia, centrifugal and gyroscopic, potential, dissipative, contact),
//! `E_i = Σ parts = 0`; then the Routh function's parts R2, R1, R0.

use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file.
    pub file: std::path::PathBuf,
    /// Print LaTeX instead of readable text.
    #[arg(long)]
    pub latex: bool,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = common::load_model(&args.file)?;
    let model = &loaded.model;
    let d = super::linear::derive(model)?;
    let a = &d.eom.arena;
    let show = |e| if args.latex { a.latex_default(e) } else { a.display(e) };
    let kinds = [
        "inertia",
        "centrifugal, gyroscopic (Routh function)",
        "potential (springs, gravity)",
        "dissipative (dampers)",
        "wheel-rail contact",
    ];
    if args.latex {
        println!("% {}: equations of motion, E_i = 0, by force kind", model.name);
        println!("\\begin{{aligned}}");
    } else {
        println!("{}: equations of motion, each E = 0, by force kind", model.name);
    }
    for (i, coord) in model.coords.iter().enumerate() {
        let t = &d.terms[i];
        let parts = [t.inertia, t.kinetic, t.potential, t.dissipative, t.contact];
        if args.latex {
            let sym = rail_codegen::sym::print::latex_symbol(&coord.name);
            println!("&\\text{{equation of }} {sym}: \\\\");
        } else {
            println!("\nequation of {}:", coord.name);
        }
        for (label, &e) in kinds.iter().zip(&parts) {
            if a.is_zero(e) {
                continue;
            }
            if args.latex {
                println!("&\\quad + \\left[{}\\right] && \\text{{{label}}} \\\\", show(e));
            } else {
                println!("  {label}:\n    {}", show(e));
            }
        }
        if args.latex {
            println!("&\\quad = 0 \\\\");
        }
    }
    let en = &d.eom.energies;
    for (name, e) in [("R2", en.r2), ("R1", en.r1), ("R0", en.r0)] {
        if args.latex {
            println!("&{name} = {} \\\\", show(e));
        } else {
            println!("\n{name} = {}", show(e));
        }
    }
    if args.latex {
        println!("\\end{{aligned}}");
    }
    Ok(())
}
