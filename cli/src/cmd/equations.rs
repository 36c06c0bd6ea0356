//! `rail equations FILE [--latex]`: the derived equations of motion, one per coordinate, each
//! split by force kind (inertia, centrifugal and gyroscopic, potential, dissipative, contact),
//! `E_i = Σ parts = 0`; then the Routh function's parts R2, R1, R0.

use rail_codegen::sym::{VarId, latex_symbol};

use crate::common::{self, Failure};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file.
    pub file: std::path::PathBuf,
    /// Print LaTeX instead of readable text.
    #[arg(long)]
    pub latex: bool,
}

/// `writeln!` into the output text; writing to a `String` cannot fail.
macro_rules! outln {
    ($out:ident, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = common::load_model(&args.file)?;
    let model = &loaded.model;
    let d = super::linear::derive(model)?;
    let a = &d.eom.arena;
    // LaTeX symbols: velocities and accelerations as \dot{q}, \ddot{q} of the coordinate's symbol.
    let sy = &d.eom.symbols;
    let symbol = |v: VarId| {
        let base = |i: usize| latex_symbol(&model.coords[i].name);
        if let Some(i) = sy.qd.iter().position(|&x| x == v) {
            format!("\\dot{{{}}}", base(i))
        } else if let Some(i) = sy.qdd.iter().position(|&x| x == v) {
            format!("\\ddot{{{}}}", base(i))
        } else {
            latex_symbol(a.var_name(v))
        }
    };
    let show = |e| if args.latex { a.latex(e, symbol) } else { a.display(e) };
    let mut out = String::new();
    let kinds = [
        "inertia",
        "centrifugal, gyroscopic (Routh function)",
        "potential (springs, gravity)",
        "dissipative (dampers)",
        "wheel-rail contact",
    ];
    if args.latex {
        outln!(out, "% {}: equations of motion, E_i = 0, by force kind", model.name);
        outln!(out, "\\begin{{aligned}}");
    } else {
        outln!(out, "{}: equations of motion, each E = 0, by force kind", model.name);
    }
    for (i, coord) in model.coords.iter().enumerate() {
        let t = &d.terms[i];
        let parts = [t.inertia, t.kinetic, t.potential, t.dissipative, t.contact];
        if args.latex {
            let sym = latex_symbol(&coord.name);
            outln!(out, "&\\text{{equation of }} {sym}: \\\\");
        } else {
            outln!(out, "\nequation of {}:", coord.name);
        }
        for (label, &e) in kinds.iter().zip(&parts) {
            if a.is_zero(e) {
                continue;
            }
            if args.latex {
                outln!(out, "&\\quad + \\left[{}\\right] && \\text{{{label}}} \\\\", show(e));
            } else {
                outln!(out, "  {label}:\n    {}", show(e));
            }
        }
        if args.latex {
            outln!(out, "&\\quad = 0 \\\\");
        }
    }
    // The linear equations about the undisturbed motion, Σ_j (M_ij q̈_j + B_ij q̇_j + C_ij q_j).
    let mut arena = d.eom.arena.clone();
    let n = d.eom.n();
    let lin = &d.eom.linear;
    let linear: Vec<_> = (0..n)
        .map(|i| {
            let mut terms = Vec::new();
            for j in 0..n {
                for (mat, var) in [(&lin.m, sy.qdd[j]), (&lin.b, sy.qd[j]), (&lin.c, sy.q[j])] {
                    let v = arena.var_expr(var);
                    terms.push(arena.mul2(mat[i * n + j], v));
                }
            }
            arena.add(&terms)
        })
        .collect();
    if args.latex {
        outln!(out, "&\\text{{linear, about the undisturbed motion:}} \\\\");
    } else {
        outln!(out, "\nlinear equations about the undisturbed motion (q = 0):");
    }
    for (coord, &e) in model.coords.iter().zip(&linear) {
        if args.latex {
            outln!(out, "&{} = 0 \\\\", arena.latex(e, symbol));
        } else {
            outln!(out, "  {}: {} = 0", coord.name, arena.display(e));
        }
    }
    let en = &d.eom.energies;
    for (name, e) in [("R2", en.r2), ("R1", en.r1), ("R0", en.r0)] {
        if args.latex {
            outln!(out, "&{name} = {} \\\\", show(e));
        } else {
            outln!(out, "\n{name} = {}", show(e));
        }
    }
    if args.latex {
        outln!(out, "\\end{{aligned}}");
    }
    crate::analysis::write_stdout(&out)
}
