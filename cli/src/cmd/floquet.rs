//! `rail floquet FILE (--speed V | --critical [--range LO..HI] [--samples N]) [--set NAME=VALUE]...
//! [--json]`: Floquet analysis of the undisturbed motion `x = 0` of a model whose periodic inputs
//! vary its coefficients (`input NAME = load sine(...)`): the monodromy matrix over one period
//! T = Λ/V (Λ the common wavelength of the periodic inputs), its multipliers ρ, the exponents
//! ln(ρ)/T and the verdict (stable when max |ρ| < 1, see rail_runtime::floquet); with
//! `--critical`, the speed where max |ρ| crosses 1, next to the critical speed of the linear
//! matrices (frozen at the nominal coefficients, inputs zero).
//!
//! JSON: `{"speed", "wavelength_m", "period_s", "multipliers": [{"re", "im", "modulus",
//! "exponent_re", "exponent_im"}], "max_modulus", "max_exponent", "stable"}` for `--speed`;
//! `{"wavelength_m", "critical_speed", "unstable_at_start", "crossings", "range", "samples",
//! "frozen_critical_speed"}` for `--critical`.
//!
//! A model without a periodic input, or with a lateral input (which forces the motion, so that
//! x = 0 is no solution), is bad input (exit 2).

use rail_dsl::ir;
use rail_runtime::first_order::FirstOrder;
use rail_runtime::floquet::{self, FloquetOptions, FloquetReport, PeriodicCritical, PeriodicCriticalOptions};
use rail_runtime::stability::{CriticalOptions, critical_speed};
use rail_runtime::{Model, SecondOrder};

use crate::analysis::{self, ModelArgs};
use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed, m/s: the Floquet analysis at this speed.
    #[arg(long, required_unless_present = "critical", conflicts_with = "critical")]
    pub speed: Option<f64>,
    /// Find the critical speed of the periodic system instead.
    #[arg(long)]
    pub critical: bool,
    /// Speed range LO..HI of `--critical`, m/s (default: the speed parameter's bounds, else 1..150).
    #[arg(long, value_parser = analysis::parse_range, requires = "critical")]
    pub range: Option<(f64, f64)>,
    /// Grid points of the `--critical` scan before refinement (one monodromy matrix each).
    #[arg(long, default_value_t = 30, requires = "critical")]
    pub samples: usize,
}

#[derive(serde::Serialize)]
struct AtSpeed<'a> {
    speed: f64,
    wavelength_m: f64,
    #[serde(flatten)]
    report: &'a FloquetReport,
}

impl std::fmt::Display for AtSpeed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "Floquet analysis at V = {} m/s, input wavelength {} m", self.speed, self.wavelength_m)?;
        write!(f, "{}", self.report)
    }
}

#[derive(serde::Serialize)]
struct CriticalReport<'a> {
    wavelength_m: f64,
    #[serde(flatten)]
    periodic: &'a PeriodicCritical,
    /// The critical speed of the linear matrices (nominal coefficients, inputs zero).
    frozen_critical_speed: Option<f64>,
}

impl std::fmt::Display for CriticalReport<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = self.periodic;
        writeln!(
            f,
            "Floquet scan over {}..{} m/s ({} samples), input wavelength {} m",
            p.range[0], p.range[1], p.samples, self.wavelength_m
        )?;
        match (p.critical_speed, p.unstable_at_start) {
            (None, _) => writeln!(f, "stable over the whole range: no critical speed")?,
            (Some(v), true) => writeln!(f, "unstable already at {v} m/s: the critical speed lies below the range")?,
            (Some(v), false) => writeln!(f, "critical speed of the periodic system = {v:.6} m/s")?,
        }
        for c in &p.crossings {
            writeln!(
                f,
                "  {:?} at {:.6} m/s: multiplier {:.6} {:+.6}i, period {:.6} s",
                c.kind, c.speed, c.multiplier_re, c.multiplier_im, c.period_s
            )?;
        }
        match self.frozen_critical_speed {
            Some(v) => write!(f, "critical speed of the linear matrices (nominal load) = {v:.6} m/s"),
            None => write!(f, "the linear matrices (nominal load) are stable over the range"),
        }
    }
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load(&args.model, args.speed)?;
    if loaded.ir.speed.is_none() {
        return Err(Failure::BadInput(format!(
            "error: model `{}` declares no forward speed (`speed V = ...`): periodic inputs pass at ω = 2πV/L",
            loaded.ir.name
        )));
    }
    let params: Vec<f64> = (0..loaded.model.n_params()).map(|i| loaded.model.param(i)).collect();
    let wavelength = common_wavelength(&loaded.ir, &params)?;
    let opts = FloquetOptions::default();
    let mut system = FirstOrder::new(loaded.model.clone());
    if let Some(speed) = args.speed {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(Failure::BadInput(format!("error: `--speed {speed}`: need a finite speed > 0 m/s")));
        }
        check_zero_solution(&mut system, speed, wavelength)?;
        let report = floquet::model_floquet(&mut system, speed, wavelength, &opts)
            .map_err(|e| Failure::Analysis(format!("at V = {speed} m/s: {e}")))?;
        return analysis::print(&AtSpeed { speed, wavelength_m: wavelength, report: &report }, args.model.json);
    }
    let range = analysis::speed_range(&loaded.ir, args.range).unwrap_or(rail_runtime::stability::DEFAULT_SPEED_RANGE);
    if range.0 <= 0.0 {
        return Err(Failure::BadInput(format!("error: the speed range {}..{} must lie above 0 m/s", range.0, range.1)));
    }
    check_zero_solution(&mut system, range.0, wavelength)?;
    let popts = PeriodicCriticalOptions { range, samples: args.samples.max(2), rel_tol: 1e-6, floquet: opts };
    let periodic =
        floquet::critical_speed(&mut system, wavelength, &popts).map_err(|e| Failure::Analysis(e.to_string()))?;
    let mut frozen = loaded.model;
    let copts = CriticalOptions { range: Some(range), samples: 60, ..CriticalOptions::default() };
    let frozen_critical = critical_speed(&mut frozen, &copts).map_err(analysis::analysis_failure)?.critical_speed;
    let report =
        CriticalReport { wavelength_m: wavelength, periodic: &periodic, frozen_critical_speed: frozen_critical };
    analysis::print(&report, args.model.json)
}

/// The common wavelength Λ of the model's periodic inputs (every coefficient then has period
/// Λ/V): the smallest `k · L_max`, k = 1..=64, that is an integer multiple of every wavelength
/// (to 1e-9 relative). Lateral inputs and sampled (non-periodic) inputs are bad input.
fn common_wavelength(model: &ir::Model, params: &[f64]) -> Result<f64, Failure> {
    let mut lengths = Vec::new();
    for input in &model.inputs {
        if input.kind == ir::InputKind::Lateral {
            return Err(Failure::BadInput(format!(
                "error: input `{}` is a lateral track irregularity: it forces the motion, so x = 0 is no solution and has no Floquet multipliers\n  help: `rail floquet` analyses periodic coefficients (`load sine(...)` inputs); use `rail simulate` for the forced response",
                input.name
            )));
        }
        match &input.signal {
            ir::Signal::Sine { wavelength, .. } => {
                let l = wavelength.eval_params(params);
                if !(l.is_finite() && l > 0.0) {
                    return Err(Failure::BadInput(format!(
                        "error: input `{}`: the wavelength is {l} m, need a finite length > 0",
                        input.name
                    )));
                }
                lengths.push(l);
            }
            ir::Signal::Samples { path, .. } => {
                return Err(Failure::BadInput(format!(
                    "error: input `{}` reads samples from `{path}`: not periodic, so there is no period for the monodromy matrix",
                    input.name
                )));
            }
        }
    }
    let Some(l_max) = lengths.iter().copied().reduce(f64::max) else {
        return Err(Failure::BadInput(format!(
            "error: model `{}` has no periodic input: nothing for Floquet analysis\n  help: add `input NAME = load sine(amplitude = .., wavelength = ..)`; for constant coefficients use `rail eig` / `rail critical`",
            model.name
        )));
    };
    let integer = |r: f64| (r - r.round()).abs() <= 1e-9 * r.max(1.0);
    (1..=64).map(|k| k as f64 * l_max).find(|&big| lengths.iter().all(|&l| integer(big / l))).ok_or_else(|| {
        Failure::BadInput(format!(
            "error: the input wavelengths {lengths:?} m have no common multiple up to 64 × {l_max} m: the coefficients are not periodic with a usable period"
        ))
    })
}

/// `x = 0` must stay a solution: the right-hand side at x = 0 vanishes over a period (checked at
/// 32 times), as it does when the inputs vary only coefficients.
fn check_zero_solution<M: SecondOrder>(system: &mut FirstOrder<M>, speed: f64, wavelength: f64) -> Result<(), Failure> {
    system.model_mut().set_speed(speed);
    let n = system.dim();
    let (x, mut xdot) = (vec![0.0; n], vec![0.0; n]);
    let period = wavelength / speed;
    for k in 0..32 {
        let t = period * k as f64 / 32.0;
        system.rhs_into(t, &x, &mut xdot).map_err(|e| Failure::Analysis(e.to_string()))?;
        // Exactly zero in exact arithmetic; 1e-12 (SI accelerations) only admits rounding.
        if let Some(i) = xdot.iter().position(|v| v.abs() > 1e-12) {
            let name = rail_runtime::integrate::Problem::state_name(system, i);
            return Err(Failure::BadInput(format!(
                "error: x = 0 is not a solution at V = {speed} m/s: d/dt of `{name}` is {:e} at t = {t} s (an input forces the motion)",
                xdot[i]
            )));
        }
    }
    Ok(())
}
