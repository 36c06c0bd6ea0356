//! The Chebyshev method of `rail limit-cycle FILE --speed V --method chebyshev`: the algebraic
//! limit-cycle amplitude (seed stability-of-locomotives-and-cars). Each nonlinear spring
//! (`deadband`, `table`) is replaced by its best uniform linear approximation over the range of
//! its argument, and the amplitude at which `h_max` of that equivalent linear system is zero is
//! searched for (`rail_runtime::chebyshev::limit_cycles`). The report has the fields of every
//! `limit-cycle` method — `method`, `amplitude` (every coordinate, SI, from the critical mode
//! shape), `period_s`, `frequency_hz` — and the Chebyshev details (`stable`, the equivalent
//! slopes, `h_max` of the linear system).

use std::collections::BTreeMap;
use std::fmt;

use rail_codegen::mechanics::nonlinear::scalar_nonlinearities;
use rail_runtime::chebyshev::{LimitCycleOptions, limit_cycles};
use rail_runtime::{LinearExt, Model};

use crate::analysis::Loaded;
use crate::common::Failure;

/// A limit cycle found by Chebyshev linearisation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChebyshevReport {
    /// Always `"chebyshev"`.
    pub method: &'static str,
    pub model: String,
    pub speed: f64,
    /// The coordinate the amplitude was searched on.
    pub coord: String,
    /// Amplitude of every coordinate, SI (m or rad).
    pub amplitude: BTreeMap<String, f64>,
    pub period_s: f64,
    pub frequency_hz: f64,
    /// Stable: small oscillations grow to it, larger ones decay to it.
    pub stable: bool,
    /// The equivalent (Chebyshev) slope of each nonlinear spring at the cycle, N/m.
    pub equivalent_slopes: BTreeMap<String, f64>,
    /// Amplitude of each nonlinear spring's argument at the cycle, m.
    pub argument_amplitudes: BTreeMap<String, f64>,
}

impl fmt::Display for ChebyshevReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} limit cycle (Chebyshev linearisation) at V = {} m/s: amplitude of {} = {:.6e}, {:.4} Hz (period {:.5} s)",
            if self.stable { "stable" } else { "unstable" },
            self.speed,
            self.coord,
            self.amplitude[&self.coord],
            self.frequency_hz,
            self.period_s
        )?;
        for (c, a) in &self.amplitude {
            writeln!(f, "  {c:<12} {a:.6e}")?;
        }
        for (name, k) in &self.equivalent_slopes {
            writeln!(
                f,
                "  {name}: argument amplitude {:.6e}, equivalent slope {k:.6e}",
                self.argument_amplitudes[name]
            )?;
        }
        Ok(())
    }
}

/// The Chebyshev limit cycle of `loaded` at its current parameters (speed set by the caller).
/// `coord` names the coordinate the amplitude is searched on (default: the one that moves the
/// first nonlinear spring most), `range` the scanned amplitudes of it (default 1e-5 .. 1).
/// The first stable cycle is reported (an unstable one when there is no stable one).
pub fn limit_cycle(
    loaded: &Loaded,
    coord: Option<&str>,
    range: Option<(f64, f64)>,
) -> Result<ChebyshevReport, Failure> {
    let model = &loaded.model;
    let params: Vec<f64> = (0..model.n_params()).map(|i| model.param(i)).collect();
    let nls = scalar_nonlinearities(&loaded.ir).at(&params);
    if nls.is_empty() {
        return Err(Failure::BadInput(format!(
            "error: model `{}` has no nonlinear spring (deadband or table): Chebyshev linearisation has nothing to linearise\n",
            model.name()
        )));
    }
    let c = match coord {
        Some(name) => model.coord_index(name).ok_or_else(|| {
            Failure::BadInput(format!(
                "error: model `{}` has no coordinate `{name}`\n  help: its coordinates are {}\n",
                model.name(),
                model.coord_names().join(", ")
            ))
        })?,
        None => (0..model.n_coords()).max_by(|&i, &j| nls[0].g[i].abs().total_cmp(&nls[0].g[j].abs())).unwrap_or(0),
    };
    let opts = LimitCycleOptions { coord: c, range: range.unwrap_or((1e-5, 1.0)), points: 60, ..Default::default() };
    let cycles = limit_cycles(&model.linear(), &nls, &opts)
        .map_err(|e| Failure::Analysis(format!("Chebyshev limit cycle at V = {} m/s: {e}", model.speed())))?;
    let cycle = cycles.iter().find(|c| c.stable).or(cycles.first()).ok_or_else(|| {
        Failure::Analysis(format!(
            "no limit cycle at V = {} m/s: h_max of the Chebyshev-equivalent system does not change sign for amplitudes of `{}` in {:e} .. {:e}",
            model.speed(),
            model.coord_name(c),
            opts.range.0,
            opts.range.1
        ))
    })?;
    let names = model.coord_names();
    Ok(ChebyshevReport {
        method: "chebyshev",
        model: model.name().to_string(),
        speed: model.speed(),
        coord: names[c].clone(),
        amplitude: names.iter().cloned().zip(cycle.state.coord_amplitudes.iter().copied()).collect(),
        period_s: cycle.period_s,
        frequency_hz: cycle.frequency_hz,
        stable: cycle.stable,
        equivalent_slopes: nls.iter().map(|n| n.name.clone()).zip(cycle.state.slopes.iter().copied()).collect(),
        argument_amplitudes: nls
            .iter()
            .map(|n| n.name.clone())
            .zip(cycle.state.argument_amplitudes.iter().copied())
            .collect(),
    })
}
