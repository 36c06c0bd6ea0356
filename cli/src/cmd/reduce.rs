//! `rail reduce FILE --keep N [--speed V] [--basis linear|chebyshev] [--set NAME=VALUE]...
//! [--json]`: order reduction by elimination of the fast-damping solutions (seed
//! stability-of-locomotives-and-cars): the modal transformation of the linear equations at
//! speed V keeps the N real dimensions of the roots nearest the imaginary axis (complex pairs
//! whole) and drops the rest; printed are the kept roots with their dominant coordinates and how
//! fast the slowest dropped solution decays. The reduced nonlinear model `ż = Wᵀ f(V z)` is
//! `rail_runtime::reduce::Reduced`.
//!
//! `--basis chebyshev` takes the modes of the Chebyshev-equivalent system instead (the seed's
//! order: linearise by Chebyshev, then reduce): every nonlinear spring replaced by its best
//! uniform slope over its range at the algebraic limit cycle (`rail limit-cycle --method
//! chebyshev`). On the car with flanges at 90 m/s the reduced order-4 model then keeps the
//! cycle amplitude to 0.11 % instead of 6 % (tests/tests/order_reduction.rs). It needs a model
//! with nonlinear springs and a speed with a limit cycle, and costs an amplitude scan, so the
//! default stays `linear`.
//!
//! JSON: `{"speed", "full_order", "reduced_order", "kept": [{"re", "im", "freq_hz",
//! "damping_ratio", "mode"}], "dropped_max_re", "dropped_damping_ratio",
//! "dropped_min_damping_ratio", "basis"}`, and with `--basis chebyshev` the cycle the basis was
//! taken at, `"chebyshev"` (the fields of `rail limit-cycle --method chebyshev --json`).

use rail_codegen::mechanics::nonlinear::scalar_nonlinearities;
use rail_runtime::chebyshev::equivalent_system;
use rail_runtime::reduce::{ReductionReport, modal_basis, reduction_report};
use rail_runtime::{LinearExt, Model};

use crate::analysis::{self, ModelArgs};
use crate::cmd::chebyshev::{self, ChebyshevReport};
use crate::common::Failure;

/// Whose modes span the reduced model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Basis {
    /// The linear equations at the speed (Taylor linearisation of every nonlinearity).
    Linear,
    /// The Chebyshev-equivalent system at the algebraic limit cycle (needs nonlinear springs).
    Chebyshev,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Order of the reduced system (real dimensions; a complex pair counts 2).
    #[arg(long)]
    pub keep: usize,
    /// Forward speed, m/s (default: the model's `speed` value).
    #[arg(long)]
    pub speed: Option<f64>,
    /// The linear system whose modes are kept.
    #[arg(long, value_enum, default_value_t = Basis::Linear)]
    pub basis: Basis,
}

#[derive(serde::Serialize)]
struct Report {
    #[serde(flatten)]
    reduction: ReductionReport,
    basis: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    chebyshev: Option<ChebyshevReport>,
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.reduction)?;
        match &self.chebyshev {
            None => write!(f, "\nbasis: modes of the linear equations"),
            Some(c) => write!(
                f,
                "\nbasis: modes of the Chebyshev-equivalent system at the {} limit cycle, amplitude of {} = {:.6e}, {:.4} Hz",
                if c.stable { "stable" } else { "unstable" },
                c.coord,
                c.amplitude[&c.coord],
                c.frequency_hz
            ),
        }
    }
}

pub fn run(args: Args) -> Result<(), Failure> {
    let loaded = analysis::load(&args.model, args.speed)?;
    let model = &loaded.model;
    let order = 2 * model.n_coords();
    if args.keep == 0 || args.keep > order {
        return Err(Failure::BadInput(format!(
            "error: `--keep {}`: model `{}` has order {order} (2 × {} coordinates); keep 1..={order}\n",
            args.keep,
            model.name(),
            model.n_coords()
        )));
    }
    let linear = model.linear();
    let (system, cycle) = match args.basis {
        Basis::Linear => (linear, None),
        Basis::Chebyshev => {
            let cycle = chebyshev::limit_cycle(&loaded, None, None)?;
            let params: Vec<f64> = (0..model.n_params()).map(|i| model.param(i)).collect();
            let nls = scalar_nonlinearities(&loaded.ir).at(&params);
            // Element names are unique, so the report's slopes map back to the nonlinearities.
            let slopes: Vec<f64> = nls.iter().map(|n| cycle.equivalent_slopes[&n.name]).collect();
            (equivalent_system(&linear, &nls, &slopes), Some(cycle))
        }
    };
    let basis = modal_basis(&system, args.keep).map_err(|e| match e {
        rail_runtime::eigen::AnalysisError::BadInput(msg) => Failure::BadInput(format!("error: {msg}\n")),
        e => analysis::analysis_failure(e.at_speed(model.speed())),
    })?;
    let report = Report {
        reduction: reduction_report(&basis, &model.coord_names(), model.speed()),
        basis: match args.basis {
            Basis::Linear => "linear",
            Basis::Chebyshev => "chebyshev",
        },
        chebyshev: cycle,
    };
    analysis::print(&report, args.model.json)
}
