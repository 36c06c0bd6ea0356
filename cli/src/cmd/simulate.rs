//! `rail simulate FILE --speed V --t-end T [--init NAME=VALUE]... [--method dopri5|radau]
//! [--rtol R] [--atol A] [--dt DT] [--csv F] [--svg F] [--json]`: integrates the nonlinear
//! equations `M(q, t) q̈ = h(q, q̇, t)` from rest with the given initial displacements (SI), and
//! reports the samples (every `DT`, default T/1000) as CSV (`t, q..., dq/dt...`), JSON
//! (`{"t", "coords", "q", "qd", "steps", "rejected", "evaluations"}`, `q[k]` and `qd[k]` the
//! coordinates at `t[k]`), an SVG of q against t, or a text summary.
//!
//! The model's inputs are applied: the derived equations carry time, and the run passes the
//! forward speed and t from 0, so a lateral irregularity or a load variation of wavelength L
//! passes at ω = 2πV/L (x = V t + the wheelset's offset). A progress bar on stderr appears when
//! stderr is a terminal and the run has taken over half a second (`--progress`: from the start;
//! `--no-progress`: never); never in pipes or tests.

use rail_runtime::Model;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::integrate::{Dopri5, IntegrateError, Options, Output, Problem, Radau5, Solution};

use crate::analysis::{self, ModelArgs};
use crate::common::{self, Failure};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Explicit Dormand–Prince 5(4): non-stiff runs (the usual speeds).
    Dopri5,
    /// Implicit Radau IIA order 5: stiff runs (low speeds, creep damping ∝ 1/V).
    Radau,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s.
    #[arg(long)]
    pub speed: f64,
    /// End time, s (the run starts at t = 0).
    #[arg(long = "t-end")]
    pub t_end: f64,
    /// Initial displacement of a coordinate, SI (repeatable); the others start at 0, all at rest.
    #[arg(long = "init", value_name = "NAME=VALUE", value_parser = common::parse_set)]
    pub init: Vec<(String, f64)>,
    #[arg(long, value_enum, default_value = "dopri5")]
    pub method: Method,
    /// Relative tolerance.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Absolute tolerance (SI units of each state component).
    #[arg(long, default_value_t = 1e-9)]
    pub atol: f64,
    /// Output interval, s (default T/1000).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Write the samples as CSV to this file.
    #[arg(long)]
    pub csv: Option<std::path::PathBuf>,
    /// Write an SVG of the coordinates against time to this file.
    #[arg(long)]
    pub svg: Option<std::path::PathBuf>,
    /// Show the progress bar from the start (it appears anyway after 0.5 s; only on a terminal).
    #[arg(long, conflicts_with = "no_progress")]
    pub progress: bool,
    /// Never show the progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    t: &'a [f64],
    coords: Vec<String>,
    q: Vec<&'a [f64]>,
    qd: Vec<&'a [f64]>,
    steps: usize,
    rejected: usize,
    evaluations: usize,
}

pub fn run(args: Args) -> Result<(), Failure> {
    if !(args.t_end.is_finite() && args.t_end > 0.0) {
        return Err(Failure::BadInput(format!("error: `--t-end {}`: need a finite end time > 0 s\n", args.t_end)));
    }
    let dt = args.dt.unwrap_or(args.t_end / 1000.0);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Failure::BadInput(format!("error: `--dt {dt}`: need a finite interval > 0 s\n")));
    }
    let loaded = analysis::load_any(&args.model, Some(args.speed))?;
    let model = loaded.model;
    let n = model.n_coords();
    let coords = model.coord_names();
    let mut x0 = vec![0.0; 2 * n];
    for (name, value) in &args.init {
        match model.coord_index(name) {
            Some(i) => x0[i] = *value,
            None => {
                return Err(Failure::BadInput(format!(
                    "error: `--init {name}=...`: model `{}` has no coordinate `{name}`\n  help: its coordinates are {}\n",
                    model.name(),
                    coords.join(", ")
                )));
            }
        }
    }
    let samples = (args.t_end / dt).round().max(1.0) as usize;
    let times: Vec<f64> = (0..=samples).map(|k| (k as f64 * dt).min(args.t_end)).collect();
    let opts = Options { rtol: args.rtol, atol: args.atol, ..Options::default() };
    use std::io::IsTerminal;
    let show = !args.no_progress && std::io::stderr().is_terminal();
    let mut problem = Progress::new(FirstOrder::new(model), args.t_end, show, args.progress);
    let output = Output::Times(times);
    let result = match args.method {
        Method::Dopri5 => Dopri5::new(opts).solve(&mut problem, 0.0, &x0, args.t_end, output, &mut []),
        Method::Radau => Radau5::new(opts).solve(&mut problem, 0.0, &x0, args.t_end, output, &mut []),
    };
    let problem = problem.finish();
    let sol = result.map_err(|e| Failure::Analysis(format!("simulating at V = {} m/s: {e}", args.speed)))?;

    if let Some(path) = &args.csv {
        write_file(path, &to_csv(&sol, &coords))?;
    }
    if let Some(path) = &args.svg {
        let which: Vec<usize> = (0..n).collect();
        let title = format!("{} at V = {} m/s", problem.model().name(), args.speed);
        let svg = sol.to_svg(&which, &coords, &title).map_err(|e| Failure::Analysis(e.to_string()))?;
        write_file(path, &svg)?;
    }
    if args.model.json {
        let report = Report {
            t: &sol.t,
            coords: coords.clone(),
            q: sol.x.iter().map(|x| &x[..n]).collect(),
            qd: sol.x.iter().map(|x| &x[n..]).collect(),
            steps: sol.stats.steps,
            rejected: sol.stats.rejected,
            evaluations: sol.stats.evaluations,
        };
        return analysis::print_json(&report);
    }
    analysis::write_stdout(&summary(&sol, &coords, problem.model(), args.speed))
}

/// The problem with a progress bar driven by the time of its evaluations (per mille of
/// `t_end`, so the bar is touched at most 1000 times).
struct Progress<P> {
    inner: P,
    t_end: f64,
    /// A terminal is there to draw on.
    allowed: bool,
    /// Draw from the start instead of after [`PROGRESS_DELAY`].
    eager: bool,
    start: std::time::Instant,
    permille: u64,
    bar: Option<indicatif::ProgressBar>,
}

/// Runs shorter than this show no bar.
const PROGRESS_DELAY: std::time::Duration = std::time::Duration::from_millis(500);

impl<P> Progress<P> {
    fn new(inner: P, t_end: f64, allowed: bool, eager: bool) -> Progress<P> {
        Progress { inner, t_end, allowed, eager, start: std::time::Instant::now(), permille: 0, bar: None }
    }
    /// Clears the bar and returns the problem.
    fn finish(self) -> P {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        self.inner
    }
    fn update(&mut self, t: f64) {
        let permille = ((t / self.t_end).clamp(0.0, 1.0) * 1000.0) as u64;
        if !self.allowed || permille <= self.permille {
            return;
        }
        self.permille = permille;
        if self.bar.is_none() && (self.eager || self.start.elapsed() >= PROGRESS_DELAY) {
            let bar = indicatif::ProgressBar::new(1000);
            if let Ok(style) =
                indicatif::ProgressStyle::with_template("simulating {bar:40} {percent:>3}% [{elapsed} / ~{duration}]")
            {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position(permille);
        }
    }
}

impl<P: Problem> Problem for Progress<P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn rhs_into(&mut self, t: f64, x: &[f64], xdot: &mut [f64]) -> Result<(), IntegrateError> {
        self.update(t);
        self.inner.rhs_into(t, x, xdot)
    }
    fn state_name(&self, i: usize) -> String {
        self.inner.state_name(i)
    }
}

fn to_csv(sol: &Solution, coords: &[String]) -> String {
    let mut s = String::from("t");
    for c in coords {
        s.push_str(&format!(",{c}"));
    }
    for c in coords {
        s.push_str(&format!(",d{c}/dt"));
    }
    s.push('\n');
    for (t, x) in sol.t.iter().zip(&sol.x) {
        s.push_str(&t.to_string());
        for v in x {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

fn summary(sol: &Solution, coords: &[String], model: &impl Model, speed: f64) -> String {
    let n = coords.len();
    let st = sol.stats;
    let mut s = format!(
        "{} at V = {speed} m/s, t = 0 .. {} s: {} steps ({} rejected), {} evaluations\n",
        model.name(),
        sol.t_final,
        st.steps,
        st.rejected,
        st.evaluations
    );
    s.push_str(&format!("{:<16} {:>14} {:>14} {:>14}\n", "coordinate", "final q", "final dq/dt", "max |q|"));
    for i in 0..n {
        let peak = sol.x.iter().map(|x| x[i].abs()).fold(0.0, f64::max);
        s.push_str(&format!(
            "{:<16} {:>14.6e} {:>14.6e} {:>14.6e}  {}\n",
            coords[i],
            sol.x_final[i],
            sol.x_final[n + i],
            peak,
            model.coord_unit(i)
        ));
    }
    s
}

fn write_file(path: &std::path::Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| Failure::BadInput(format!("error: cannot write {}: {e}\n", path.display())))
}
