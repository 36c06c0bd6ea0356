//! `rail limit-cycle FILE --speed V [--method integrate|shooting|chebyshev] [--init NAME=VALUE]...
//! [--section COORD] [--t-transient T] [--t-max T] [--json]`: the limit cycle (hunting) at one
//! speed. `integrate` integrates past the transient and watches cycles between upward
//! crossings of the section coordinate until amplitude and period settle; `shooting` starts
//! from that and solves the periodic boundary-value problem by Newton's method, adding the
//! Floquet multipliers and the stability verdict; `chebyshev` is the algebraic amplitude of the
//! equivalent linear system (`cmd::chebyshev`). JSON: `{"method", "model", "speed",
//! "amplitude": {coord: value}, "period_s", "frequency_hz", ...}` (amplitudes max |q| over a
//! period, SI).

use std::collections::BTreeMap;

use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::floquet::Multiplier;
use rail_runtime::periodic::{DetectOptions, LimitCycle, ShootingOptions, detect, shoot};
use rail_runtime::tape::TapeModel;

use crate::analysis::{self, ModelArgs};
use crate::common::{self, Failure};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Integrate past the transient; period from Poincaré crossings.
    Integrate,
    /// Newton shooting from the integrated cycle, with Floquet multipliers.
    Shooting,
    /// Chebyshev linearisation: the algebraic amplitude (seed 1).
    Chebyshev,
}

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::Integrate => "integrate",
            Method::Shooting => "shooting",
            Method::Chebyshev => "chebyshev",
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s.
    #[arg(long)]
    pub speed: f64,
    #[arg(long, value_enum, default_value = "integrate")]
    pub method: Method,
    #[command(flatten)]
    pub start: StartArgs,
}

/// Where the integration starts and how it watches cycles (shared with `rail bifurcation`).
#[derive(Debug, clap::Args)]
pub struct StartArgs {
    /// Initial displacement of a coordinate, SI (repeatable); default: the section coordinate
    /// at 1e-3, the others 0, all at rest.
    #[arg(long = "init", value_name = "NAME=VALUE", value_parser = common::parse_set)]
    pub init: Vec<(String, f64)>,
    /// Coordinate whose upward zero crossings define the period (default: the first); with
    /// `--method chebyshev` the coordinate whose amplitude is searched.
    #[arg(long)]
    pub section: Option<String>,
    /// Integrate this long before watching cycles, s.
    #[arg(long = "t-transient", default_value_t = 5.0)]
    pub t_transient: f64,
    /// Give up at this time, s.
    #[arg(long = "t-max", default_value_t = 100.0)]
    pub t_max: f64,
    /// Relative change of amplitude and period between two cycles that counts as settled.
    #[arg(long, default_value_t = 1e-6)]
    pub tol: f64,
}

/// The cycle found by integration, with the options that found it.
pub struct Start {
    pub cycle: LimitCycle,
    pub section: usize,
}

impl StartArgs {
    /// The section coordinate and the initial state `(q, q̇)`.
    pub fn state(&self, model: &TapeModel) -> Result<(usize, Vec<f64>), Failure> {
        let n = model.n_coords();
        let unknown = |name: &str, flag: &str| {
            Failure::BadInput(format!(
                "error: `{flag} {name}`: model `{}` has no coordinate `{name}`\n  help: its coordinates are {}\n",
                model.name(),
                model.coord_names().join(", ")
            ))
        };
        let section = match &self.section {
            Some(name) => model.coord_index(name).ok_or_else(|| unknown(name, "--section"))?,
            None => 0,
        };
        if n == 0 {
            return Err(Failure::BadInput(format!("error: model `{}` has no coordinates\n", model.name())));
        }
        let mut x0 = vec![0.0; 2 * n];
        if self.init.is_empty() {
            x0[section] = 1e-3;
        }
        for (name, value) in &self.init {
            let i = model.coord_index(name).ok_or_else(|| unknown(name, "--init"))?;
            x0[i] = *value;
        }
        Ok((section, x0))
    }

    fn check(&self) -> Result<(), Failure> {
        if !(self.t_transient >= 0.0 && self.t_max.is_finite() && self.t_max > self.t_transient) {
            return Err(Failure::BadInput(format!(
                "error: need 0 ≤ --t-transient < --t-max, got {} and {}\n",
                self.t_transient, self.t_max
            )));
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return Err(Failure::BadInput(format!("error: `--tol {}`: need 0 < tol < 1\n", self.tol)));
        }
        Ok(())
    }

    /// Integrates the model at its current speed to a settled cycle.
    pub fn detect(&self, p: &mut FirstOrder<TapeModel>) -> Result<Start, Failure> {
        self.check()?;
        let (section, x0) = self.state(p.model())?;
        let opts = DetectOptions {
            section,
            t_transient: self.t_transient,
            t_max: self.t_max,
            tol: self.tol,
            ..DetectOptions::default()
        };
        let cycle = detect(p, &x0, &opts).map_err(|e| Failure::Analysis(e.to_string()))?;
        Ok(Start { cycle, section })
    }
}

#[derive(serde::Serialize)]
struct Report {
    method: &'static str,
    model: String,
    speed: f64,
    /// max |q| over a period per coordinate, SI.
    amplitude: BTreeMap<String, f64>,
    period_s: f64,
    frequency_hz: f64,
    section: String,
    /// Cycles watched until settled (integration).
    cycles: usize,
    /// The last relative change between two cycles (integration).
    relative_change: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    newton_iterations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    multipliers: Option<Vec<Multiplier>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_nontrivial_modulus: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stable: Option<bool>,
}

pub fn run(args: Args) -> Result<(), Failure> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        return Err(Failure::BadInput(format!("error: `--speed {}`: need a finite speed > 0 m/s\n", args.speed)));
    }
    let loaded = analysis::load(&args.model, Some(args.speed))?;
    if loaded.ir.speed.is_none() {
        return Err(Failure::BadInput(format!(
            "error: model `{}` declares no forward speed (`speed V = ...`)\n",
            loaded.ir.name
        )));
    }
    if args.method == Method::Chebyshev {
        let report = crate::cmd::chebyshev::limit_cycle(&loaded, args.start.section.as_deref(), None)?;
        return analysis::print(&report, args.model.json);
    }
    let model_name = loaded.model.name().to_string();
    let coords = loaded.model.coord_names();
    let mut p = FirstOrder::new(loaded.model);
    let start = args.start.detect(&mut p)?;
    let c = &start.cycle;
    let mut report = Report {
        method: args.method.name(),
        model: model_name,
        speed: args.speed,
        amplitude: coords.iter().cloned().zip(c.amplitude.iter().copied()).collect(),
        period_s: c.period,
        frequency_hz: 1.0 / c.period,
        section: coords[start.section].clone(),
        cycles: c.cycles,
        relative_change: c.relative_change,
        newton_iterations: None,
        multipliers: None,
        max_nontrivial_modulus: None,
        stable: None,
    };
    if args.method == Method::Shooting {
        let opts = ShootingOptions { section: start.section, ..ShootingOptions::default() };
        let o = shoot(&mut p, &c.x_section, c.period, &opts).map_err(|e| Failure::Analysis(e.to_string()))?;
        report.amplitude = coords.iter().cloned().zip(o.amplitude.iter().copied()).collect();
        report.period_s = o.period;
        report.frequency_hz = 1.0 / o.period;
        report.newton_iterations = Some(o.iterations);
        report.max_nontrivial_modulus = Some(o.max_nontrivial_modulus);
        report.stable = Some(o.stable);
        report.multipliers = Some(o.multipliers);
    }
    if args.model.json {
        return analysis::print_json(&report);
    }
    analysis::write_stdout(&text(&report, p.model()))
}

fn text(r: &Report, model: &TapeModel) -> String {
    let mut s = format!(
        "{} at V = {} m/s ({}): limit cycle, period {:.6} s ({:.4} Hz), section {}\n",
        r.model, r.speed, r.method, r.period_s, r.frequency_hz, r.section
    );
    for i in 0..model.n_coords() {
        let name = model.coord_name(i);
        s.push_str(&format!("  max |{name}| = {:.6e} {}\n", r.amplitude[name], model.coord_unit(i)));
    }
    if let (Some(m), Some(stable)) = (&r.multipliers, r.stable) {
        s.push_str("  Floquet multipliers:");
        for x in m {
            s.push_str(&format!(" {:.6}{:+.6}i", x.re, x.im));
        }
        s.push_str(&format!("\n  {}\n", if stable { "stable" } else { "unstable" }));
    }
    s
}
