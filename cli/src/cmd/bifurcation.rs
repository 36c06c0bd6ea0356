//! `rail bifurcation FILE --range LO..HI [--start V] [--ramp] [--svg F] [--json]`: the branch of
//! limit cycles against the forward speed. The cycle is found by integration at the start
//! speed (default HI), refined by shooting, and continued towards lower speeds by
//! pseudo-arclength continuation (folds are passed) until it leaves the range or shrinks into a
//! Hopf point. Reports every orbit (amplitude per coordinate, period, stability from the Floquet
//! multipliers), the folds, the nonlinear critical speed (lowest speed with a stable limit
//! cycle) beside the linear one, and with `--ramp` the speed-ramp cross-check (the speed where
//! the oscillation dies while V decreases at `--ramp-rate`). The SVG plots the amplitude of
//! `--coord` (default: the section coordinate) against V: stable solid, unstable dashed, the
//! linear critical speed as a vertical line.

use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::periodic::{
    BifurcationDiagram, ContinuationOptions, Family, RampOptions, RampResult, ShootingOptions, continuation, ramp,
    shoot,
};
use rail_runtime::stability::{CriticalOptions, critical_speed};

use crate::analysis::{self, ModelArgs};
use crate::cmd::limit_cycle::StartArgs;
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Speed range LO..HI, m/s.
    #[arg(long, value_parser = analysis::parse_range)]
    pub range: (f64, f64),
    /// Speed of the first cycle, m/s (default HI).
    #[arg(long)]
    pub start_speed: Option<f64>,
    /// Most orbits on the branch.
    #[arg(long = "max-points", default_value_t = 100)]
    pub max_points: usize,
    /// Also run the speed-ramp cross-check from the start speed down to LO.
    #[arg(long)]
    pub ramp: bool,
    /// Deceleration of the ramp, m/s².
    #[arg(long = "ramp-rate", default_value_t = 1.0)]
    pub ramp_rate: f64,
    /// Coordinate plotted in the SVG (default: the section coordinate).
    #[arg(long)]
    pub coord: Option<String>,
    /// Write the diagram as SVG to this file.
    #[arg(long)]
    pub svg: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub start: StartArgs,
}

#[derive(serde::Serialize)]
struct Report {
    model: String,
    range: [f64; 2],
    linear_critical_speed: Option<f64>,
    nonlinear_critical_speed: Option<f64>,
    diagram: BifurcationDiagram,
    #[serde(skip_serializing_if = "Option::is_none")]
    ramp: Option<RampResult>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    let (lo, hi) = args.range;
    let v0 = args.start_speed.unwrap_or(hi);
    if !(lo..=hi).contains(&v0) || v0 <= 0.0 {
        return Err(Failure::BadInput(format!(
            "error: the start speed {v0} m/s must lie in --range {lo}..{hi}, above 0\n"
        )));
    }
    let mut loaded = analysis::load(&args.model, Some(v0))?;
    if loaded.ir.speed.is_none() {
        return Err(Failure::BadInput(format!(
            "error: model `{}` declares no forward speed (`speed V = ...`)\n",
            loaded.ir.name
        )));
    }
    let model_name = loaded.model.name().to_string();
    let linear =
        critical_speed(&mut loaded.model, &CriticalOptions { range: Some((lo, hi)), ..CriticalOptions::default() })
            .map_err(analysis::analysis_failure)?
            .critical_speed;
    loaded.model.set_speed(v0);
    let mut p = FirstOrder::new(loaded.model);
    let start = args.start.detect(&mut p).map_err(|e| match e {
        Failure::Analysis(m) => {
            // `m` says the speed ("at V = 120 m/s: ...").
            Failure::Analysis(format!("no limit cycle to continue from the start speed: {m}"))
        }
        e => e,
    })?;
    let shooting = ShootingOptions { section: start.section, ..ShootingOptions::default() };
    let orbit = shoot(&mut p, &start.cycle.x_section, start.cycle.period, &shooting)
        .map_err(|e| Failure::Analysis(e.to_string()))?;
    let opts = ContinuationOptions {
        range: (lo, hi),
        max_points: args.max_points.max(2),
        shooting,
        linear_critical: linear,
        ..ContinuationOptions::default()
    };
    let diagram = continuation(&mut p, &orbit, &opts).map_err(|e| Failure::Analysis(e.to_string()))?;
    let which = match &args.coord {
        Some(name) => p.model().coord_index(name).ok_or_else(|| {
            Failure::BadInput(format!(
                "error: `--coord {name}`: model `{model_name}` has no coordinate `{name}`\n  help: its coordinates are {}\n",
                p.model().coord_names().join(", ")
            ))
        })?,
        None => start.section,
    };
    let ramp_result = if args.ramp {
        let ropts =
            RampOptions { from: v0, to: lo, rate: args.ramp_rate, component: start.section, ..RampOptions::default() };
        Some(ramp(&mut p, &start.cycle.x_section, &ropts).map_err(|e| Failure::Analysis(e.to_string()))?)
    } else {
        None
    };
    if let Some(path) = &args.svg {
        let svg = diagram
            .to_svg(which, p.model().coord_unit(which), &p.parameter_unit())
            .map_err(|e| Failure::Analysis(e.to_string()))?;
        std::fs::write(path, svg)
            .map_err(|e| Failure::BadInput(format!("error: cannot write {}: {e}\n", path.display())))?;
    }
    let report = Report {
        model: model_name,
        range: [lo, hi],
        linear_critical_speed: linear,
        nonlinear_critical_speed: diagram.nonlinear_critical,
        diagram,
        ramp: ramp_result,
    };
    if args.model.json {
        return analysis::print_json(&report);
    }
    analysis::write_stdout(&text(&report, which))
}

fn text(r: &Report, which: usize) -> String {
    let d = &r.diagram;
    let speed = |v: Option<f64>| v.map_or("none in range".to_string(), |v| format!("{v:.4} m/s"));
    let mut s = format!(
        "{}: limit cycles over V = {}..{} m/s, {} orbits ({})\n  linear critical speed {}\n  nonlinear critical speed {}\n",
        r.model,
        r.range[0],
        r.range[1],
        d.points.len(),
        d.end,
        speed(r.linear_critical_speed),
        speed(r.nonlinear_critical_speed)
    );
    for f in &d.folds {
        s.push_str(&format!("  fold at {f:.4} m/s\n"));
    }
    if let Some(ramp) = &r.ramp {
        s.push_str(&format!("  speed ramp: the oscillation dies at {}\n", speed(ramp.died_at)));
    }
    s.push_str(&format!(
        "  {:>12} {:>14} {:>12} {:>10}\n",
        "V, m/s",
        format!("max |{}|", d.names[which]),
        "period, s",
        "stable"
    ));
    for p in &d.points {
        s.push_str(&format!(
            "  {:>12.5} {:>14.6e} {:>12.6} {:>10}\n",
            p.parameter, p.amplitude[which], p.period, p.stable
        ));
    }
    s
}
