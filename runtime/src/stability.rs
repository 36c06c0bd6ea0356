//! Stability margin `h_max = max Re λ` and critical speed (seed stability-of-locomotives-and-
//! cars: the undisturbed motion is asymptotically stable while every root has a negative real
//! part; `h_max` is the reserve of stability).
//!
//! After [`critical_speed`] ran: `h_max` has been sampled (eigenvalues only) on a uniform
//! grid over the range, and wherever the trend of the neighbouring samples predicts a crossing
//! between two samples of equal stability the interval has been bisected (at most
//! [`MAX_BISECTIONS`] times; the test is exact for an `h_max` concave or convex over four
//! neighbouring samples, see `trend_predicts_crossing`); every change of stability between
//! neighbouring samples has been bracketed and refined by Brent's method to the relative
//! tolerance asked for, and each crossing carries its critical root (the root of largest real
//! part there, from the eigenvalues of Brent's last evaluation), its frequency, its wavelength
//! `V / f` and its mode (one inverse iteration for that root, not the whole eigenvector
//! matrix). `h_max` is a maximum over all roots, so the result does not depend on the order in
//! which the eigen-solver returns them. "Unstable" means `h_max > neutral_tol`: marginally
//! stable systems (undamped gyroscopic ones, rigid-body zero roots) count as stable and do not
//! produce spurious crossings from rounding noise.

use std::fmt;

use serde::Serialize;

use crate::eigen::{
    AnalysisError, C64, Mode, Root, Vectors, eig_linear, eigen_report, first_order, right_vector, root_order,
};
use crate::model::{Linear, LinearExt, LinearMatrices};

/// Scan range of the forward speed when none is given, m/s: from walking pace to beyond
/// high-speed service (150 m/s = 540 km/h).
pub const DEFAULT_SPEED_RANGE: (f64, f64) = (1.0, 150.0);

/// How [`critical_speed`] scans and refines.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalOptions {
    /// Scan range (lo, hi); `None`: [`DEFAULT_SPEED_RANGE`] for the speed.
    pub range: Option<(f64, f64)>,
    /// Number of points of the uniform grid, both ends included (at least 2; default 16, a
    /// step of 10 m/s over the default range). Intervals where the trend of `h_max` from
    /// the neighbouring intervals predicts a crossing are bisected up to [`MAX_BISECTIONS`]
    /// times (see the module docs). An unstable window narrower than a grid step that the
    /// trend does not announce (its root is not the rightmost at the neighbouring samples)
    /// can still be missed: raise this for models with narrow unstable windows.
    pub samples: usize,
    /// Relative tolerance of each crossing (Brent's method stops when the bracket is narrower
    /// than `rel_tol · |V|`; default 1e-6, the issue's bar).
    pub rel_tol: f64,
    /// `h_max` at or below this (1/s) counts as stable.
    pub neutral_tol: f64,
}

impl Default for CriticalOptions {
    fn default() -> Self {
        CriticalOptions { range: None, samples: 16, rel_tol: 1e-6, neutral_tol: 1e-9 }
    }
}

/// The stability margin `max Re λ` of the linear equations (eigenvalues only).
pub fn stability_margin(lin: &LinearMatrices) -> Result<f64, AnalysisError> {
    Ok(eig_linear(lin, Vectors::None)?.h_max())
}

/// The stability margin of a model at its current parameter values.
pub fn stability_margin_of<T: Linear + ?Sized>(model: &T) -> Result<f64, AnalysisError> {
    stability_margin(&model.linear()).map_err(|e| e.at_speed(model.speed()))
}

/// Whether stability is lost or regained as the scanned parameter increases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossingKind {
    Loss,
    Regain,
}

/// One crossing of `h_max` through zero.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Crossing {
    /// Value of the scanned parameter (the speed, m/s, unless another was scanned).
    pub speed: f64,
    pub kind: CrossingKind,
    /// The critical root there.
    pub re: f64,
    pub im: f64,
    pub frequency_hz: f64,
    /// `V / f`, m: the wavelength of the motion along the track (`None` for a real root or a
    /// model without forward speed).
    pub wavelength_m: Option<f64>,
    pub mode: Mode,
}

/// The result of a critical-speed scan (`rail critical --json`: `{"critical_speed": <m/s or
/// null>, "frequency_hz", "crossings", "mode"}`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Critical {
    /// Name of the scanned parameter (the speed parameter unless another was scanned).
    pub parameter: String,
    pub unit: String,
    pub range: [f64; 2],
    pub samples: usize,
    /// The motion is already unstable at the low end of the range.
    pub unstable_at_start: bool,
    /// Lowest value at which stability is lost: the first loss crossing, or the low end of the
    /// range when already unstable there (see `unstable_at_start`); `None`: stable over the
    /// whole range.
    pub critical_speed: Option<f64>,
    pub frequency_hz: Option<f64>,
    pub wavelength_m: Option<f64>,
    pub mode: Option<Mode>,
    /// Every loss and regain of stability, in increasing order.
    pub crossings: Vec<Crossing>,
}

/// Scans the model's forward speed (see [`CriticalOptions`]); the model's parameters are
/// restored afterwards.
pub fn critical_speed<T: Linear + ?Sized>(model: &mut T, opts: &CriticalOptions) -> Result<Critical, AnalysisError> {
    let p = model.speed_index().ok_or_else(|| AnalysisError::NoSpeedParameter { model: model.name().to_string() })?;
    critical_value(model, p, opts)
}

/// Scans parameter `p` like [`critical_speed`] does the speed (`opts.range` is required
/// unless `p` is the speed); the model's parameters are restored afterwards.
pub fn critical_value<T: Linear + ?Sized>(
    model: &mut T,
    p: usize,
    opts: &CriticalOptions,
) -> Result<Critical, AnalysisError> {
    if p >= model.n_params() {
        return Err(AnalysisError::BadInput(format!(
            "parameter index {p} out of range (the model has {})",
            model.n_params()
        )));
    }
    let (lo, hi) = match opts.range {
        Some(r) => r,
        None if Some(p) == model.speed_index() => DEFAULT_SPEED_RANGE,
        None => {
            return Err(AnalysisError::BadInput(format!(
                "scanning `{}` needs a range (only the speed has a default)",
                model.param_name(p)
            )));
        }
    };
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(AnalysisError::BadRange { lo, hi, reason: "not finite" });
    }
    if lo >= hi {
        return Err(AnalysisError::BadRange { lo, hi, reason: "the low end must be below the high end" });
    }
    if opts.samples < 2 {
        return Err(AnalysisError::BadInput(format!("at least 2 samples are needed, got {}", opts.samples)));
    }
    if !(opts.rel_tol > 0.0 && opts.rel_tol < 0.1) {
        return Err(AnalysisError::BadInput(format!("rel_tol must be in (0, 0.1), got {}", opts.rel_tol)));
    }
    let original = model.param(p);
    let result = scan(model, p, lo, hi, opts);
    model.set_param(p, original);
    result
}

/// One evaluated value of the scanned parameter: `h_max − neutral_tol` and the eigenvalues.
struct Sample {
    v: f64,
    excess: f64,
    values: Vec<C64>,
}

impl Sample {
    fn unstable(&self) -> bool {
        self.excess > 0.0
    }
}

/// A coarse-grid interval is bisected at most this many times where the trend predicts a
/// crossing inside it (to 1/8 of the grid step).
pub const MAX_BISECTIONS: i32 = 3;

/// Eigenvalues (no vectors) at each of `speeds`: the model is evaluated in order (it is
/// `&mut`, not `Sync`); the eigenvalue problems, the expensive part, run on all cores.
fn evaluate<T: Linear + ?Sized>(
    model: &mut T,
    p: usize,
    speeds: &[f64],
    neutral_tol: f64,
) -> Result<Vec<Sample>, AnalysisError> {
    let matrices: Vec<LinearMatrices> = speeds
        .iter()
        .map(|&v| {
            model.set_param(p, v);
            model.linear()
        })
        .collect();
    let spectra = parallel_map(&matrices, |lin| eig_linear(lin, Vectors::None));
    speeds
        .iter()
        .zip(spectra)
        .map(|(&v, e)| {
            let e = e.map_err(|err| err.at_speed(v))?;
            Ok(Sample { v, excess: e.h_max() - neutral_tol, values: e.values })
        })
        .collect()
}

/// Whether the trend of the neighbouring intervals predicts a crossing inside interval k
/// (samples k, k+1 of equal stability). L continues the line through samples k−1, k and R
/// the line through k+1, k+2 into the interval. Where h is concave over the four samples
/// (a root's real part rising to a peak and falling again) the chords' continuations lie
/// above it, h ≤ min(L, R); where it is convex (a kink of the maximum, two roots exchanging
/// the lead) they lie below, h ≥ max(L, R). So between two stable samples a bump through zero
/// is possible only if min(L, R) > 0 somewhere in the interval, and between two unstable ones
/// a dip only if max(L, R) ≤ 0; both envelopes are piecewise linear, so testing the ends and
/// the intersection of L and R suffices. At the ends of the range one line is all there is.
fn trend_predicts_crossing(s: &[Sample], k: usize) -> bool {
    let (a, b) = (&s[k], &s[k + 1]);
    let slope = |i: usize| (s[i + 1].excess - s[i].excess) / (s[i + 1].v - s[i].v);
    let left = (k >= 1).then(|| slope(k - 1));
    let right = (k + 2 < s.len()).then(|| slope(k + 1));
    let stable = !a.unstable();
    let envelope = |v: f64| {
        let l = left.map(|m| a.excess + m * (v - a.v));
        let r = right.map(|m| b.excess + m * (v - b.v));
        match (l, r) {
            (Some(x), Some(y)) => Some(if stable { x.min(y) } else { x.max(y) }),
            (x, None) | (None, x) => x,
        }
    };
    let mut probes = vec![a.v, b.v];
    if let (Some(ml), Some(mr)) = (left, right)
        && ml != mr
    {
        let cross = (b.excess - a.excess + ml * a.v - mr * b.v) / (ml - mr);
        if cross > a.v && cross < b.v {
            probes.push(cross);
        }
    }
    probes.into_iter().filter_map(envelope).any(|e| if stable { e > 0.0 } else { e <= 0.0 })
}

fn scan<T: Linear + ?Sized>(
    model: &mut T,
    p: usize,
    lo: f64,
    hi: f64,
    opts: &CriticalOptions,
) -> Result<Critical, AnalysisError> {
    let n = opts.samples;
    let grid: Vec<f64> = (0..n).map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64).collect();
    let mut samples = evaluate(model, p, &grid, opts.neutral_tol)?;
    // Bisect the intervals the trend flags, a round at a time (each round's eigenvalue
    // problems in parallel), until none is flagged or they reach 1/8 of the grid step.
    let min_width = (hi - lo) / (n - 1) as f64 / 2f64.powi(MAX_BISECTIONS) * (1.0 + 1e-9);
    loop {
        let midpoints: Vec<f64> = (0..samples.len() - 1)
            .filter(|&k| {
                samples[k].unstable() == samples[k + 1].unstable()
                    && samples[k + 1].v - samples[k].v > min_width
                    && trend_predicts_crossing(&samples, k)
            })
            .map(|k| 0.5 * (samples[k].v + samples[k + 1].v))
            .collect();
        if midpoints.is_empty() {
            break;
        }
        samples.extend(evaluate(model, p, &midpoints, opts.neutral_tol)?);
        samples.sort_by(|a, b| a.v.total_cmp(&b.v));
    }

    let mut crossings = Vec::new();
    for k in 1..samples.len() {
        let (a, b) = (&samples[k - 1], &samples[k]);
        if a.unstable() == b.unstable() {
            continue;
        }
        let kind = if b.unstable() { CrossingKind::Loss } else { CrossingKind::Regain };
        // Brent's last evaluation is usually the point it returns: keep its eigenvalues.
        let mut last: Option<(f64, Vec<C64>)> = None;
        let mut excess = |v: f64| -> Result<f64, AnalysisError> {
            model.set_param(p, v);
            let e = eig_linear(&model.linear(), Vectors::None).map_err(|e| e.at_speed(v))?;
            let h = e.h_max() - opts.neutral_tol;
            last = Some((v, e.values));
            Ok(h)
        };
        let v = brent(&mut excess, a.v, b.v, a.excess, b.excess, opts.rel_tol)?;
        let values = match last {
            Some((at, values)) if at == v => values,
            _ if v == a.v => a.values.clone(),
            _ if v == b.v => b.values.clone(),
            _ => {
                model.set_param(p, v);
                eig_linear(&model.linear(), Vectors::None).map_err(|e| e.at_speed(v))?.values
            }
        };
        model.set_param(p, v);
        let root = critical_root(model, &values)?;
        let wavelength_m = (model.speed_index().is_some() && root.freq_hz > 0.0).then(|| model.speed() / root.freq_hz);
        crossings.push(Crossing {
            speed: v,
            kind,
            re: root.re,
            im: root.im,
            frequency_hz: root.freq_hz,
            wavelength_m,
            mode: root.mode,
        });
    }
    let unstable_at_start = samples[0].unstable();
    let (critical_speed, frequency_hz, wavelength_m, mode) = if unstable_at_start {
        model.set_param(p, lo);
        let root = critical_root(model, &samples[0].values)?;
        let wl = (model.speed_index().is_some() && root.freq_hz > 0.0).then(|| model.speed() / root.freq_hz);
        (Some(lo), Some(root.freq_hz), wl, Some(root.mode))
    } else if let Some(c) = crossings.iter().find(|c| c.kind == CrossingKind::Loss) {
        (Some(c.speed), Some(c.frequency_hz), c.wavelength_m, Some(c.mode.clone()))
    } else {
        (None, None, None, None)
    };
    Ok(Critical {
        parameter: model.param_name(p).to_string(),
        unit: model.param_unit(p).to_string(),
        range: [lo, hi],
        samples: n,
        unstable_at_start,
        critical_speed,
        frequency_hz,
        wavelength_m,
        mode,
        crossings,
    })
}

/// The critical root among `values` (the model's eigenvalues at its current parameters): the
/// first in root order (largest real part, then larger imaginary part), with its mode from one
/// inverse iteration ([`right_vector`]); should that fail its residual check (a nearly
/// defective root), from the full eigen-analysis.
fn critical_root<T: Linear + ?Sized>(model: &T, values: &[C64]) -> Result<Root, AnalysisError> {
    let speed = model.speed();
    let lin = model.linear();
    let lambda = *values.iter().min_by(|a, b| root_order(a, b)).expect("a model with coordinates has roots");
    let coords = model.coord_names();
    let n = coords.len();
    match first_order(&lin).and_then(|a| right_vector(&a, lambda)) {
        Ok(x) => Ok(Root::new(lambda, Mode::from_vector(&x.as_slice()[..n], &coords))),
        Err(_) => {
            let report = eigen_report(&lin, &coords, speed)?;
            Ok(report.eigenvalues.into_iter().next().expect("a model with coordinates has roots"))
        }
    }
}

/// `f` over `items` on up to `available_parallelism()` scoped threads, in order.
pub(crate) fn parallel_map<I: Sync, O: Send>(items: &[I], f: impl Fn(&I) -> O + Sync) -> Vec<O> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(items.len()).max(1);
    if threads == 1 {
        return items.iter().map(f).collect();
    }
    let chunk = items.len().div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> =
            items.chunks(chunk).map(|part| scope.spawn(move || part.iter().map(f).collect::<Vec<O>>())).collect();
        handles.into_iter().flat_map(|h| h.join().expect("an analysis thread panicked")).collect()
    })
}

/// Iteration cap of [`brent`]; Brent's method needs at most about (log₂(bracket/tol))² steps,
/// far fewer in practice.
const BRENT_MAX_ITER: usize = 200;

/// Brent's method (Brent 1973, "Algorithms for minimization without derivatives", ch. 4) for a
/// zero of `f` in `[a, b]` with `f(a) f(b) < 0`, to an interval of width `rel_tol · |x|`.
pub fn brent<F>(f: &mut F, a: f64, b: f64, fa: f64, fb: f64, rel_tol: f64) -> Result<f64, AnalysisError>
where
    F: FnMut(f64) -> Result<f64, AnalysisError>,
{
    let (lo, hi) = (a, b);
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return Ok(a);
    }
    if fb == 0.0 {
        return Ok(b);
    }
    if fa.signum() == fb.signum() {
        return Err(AnalysisError::BadInput(format!("no sign change on [{a}, {b}]: f = {fa}, {fb}")));
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..BRENT_MAX_ITER {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * rel_tol * b.abs().max(f64::MIN_POSITIVE);
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Inverse quadratic interpolation (secant when only two points differ).
            let s = fb / fa;
            let (mut pp, mut q);
            if a == c {
                pp = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                pp = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if pp > 0.0 {
                q = -q;
            } else {
                pp = -pp;
            }
            if 2.0 * pp < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = pp / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b)?;
    }
    Err(AnalysisError::NoBracketConvergence { lo, hi, iterations: BRENT_MAX_ITER })
}

impl fmt::Display for Critical {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (p, u) = (&self.parameter, &self.unit);
        writeln!(f, "scan of {p} over {}..{} {u} ({} samples)", self.range[0], self.range[1], self.samples)?;
        match (self.critical_speed, self.unstable_at_start) {
            (None, _) => writeln!(f, "stable over the whole range: no critical {p}")?,
            (Some(v), true) => {
                writeln!(f, "unstable already at {p} = {v} {u}: the critical value lies below the range")?
            }
            (Some(v), false) => writeln!(f, "critical {p} = {v:.6} {u}")?,
        }
        if let (Some(fr), Some(_)) = (self.frequency_hz, self.critical_speed) {
            let wl = self.wavelength_m.map_or(String::new(), |w| format!(", wavelength {w:.4} m"));
            writeln!(
                f,
                "critical mode: {fr:.4} Hz{wl}; {}",
                self.mode.as_ref().map_or(String::new(), |m| m.to_string())
            )?;
        }
        if self.crossings.is_empty() {
            write!(f, "no crossings")
        } else {
            write!(f, "crossings:")?;
            for c in &self.crossings {
                let what = match c.kind {
                    CrossingKind::Loss => "loss of stability",
                    CrossingKind::Regain => "regain of stability",
                };
                write!(
                    f,
                    "\n  {p} = {:.6} {u}: {what}, root {:.6} {:+.6}i, {:.4} Hz",
                    c.speed, c.re, c.im, c.frequency_hz
                )?;
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::eigen_analysis;
    use crate::model::Model;
    use crate::reference::HandModel;
    use std::f64::consts::PI;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// The default scan refined to 1e-9 relative: the default 1e-6 bracket would put the
    /// located value anywhere within 1e-6 of the root, at the very bar these tests check.
    fn tight() -> CriticalOptions {
        CriticalOptions { rel_tol: 1e-9, ..CriticalOptions::default() }
    }

    #[test]
    fn suspended_wheelset_with_equal_partial_frequencies_critical_speed_independent_of_creep() {
        // Seed 2 eq. 5-6: with ky/m = kx b²/J the Lyapunov function
        // ½[p² + r0/(γd) q² + (τ − V²γ/(d r0)) (y² + d r0/γ ψ²)], τ = 2ky/m, has a derivative
        // −(2f/(mV)) p² − (2 f d r0/(γ J V)) q² ≤ 0 and loses definiteness at
        // V_cr = sqrt(τ d r0/γ), whatever f is. At V_cr the roots ±iV sqrt(γ/(d r0)) of the
        // kinematic (Klingel) motion sit on the axis, so the wavelength there is 2π sqrt(d r0/γ).
        let base = HandModel::suspended_wheelset();
        let (m, j, r0, d, gamma, ky, b): (f64, f64, f64, f64, f64, f64, f64) =
            (1500.0, 800.0, 0.45, 0.75, 0.05, 1.0e6, 1.0);
        let kx = ky * j / (m * b * b);
        let tau = 2.0 * ky / m;
        let v_cr = (tau * d * r0 / gamma).sqrt();
        for f in [6.0e5, 2.0e6, 6.0e6] {
            let mut w = base.clone().with("kx", kx).with("f", f);
            let c = critical_speed(&mut w, &tight()).unwrap();
            let found = c.critical_speed.expect("unstable within 1..150 m/s");
            // Refined to 1e-9 relative (`tight`); the 1e-6 of the issue is the acceptance bar.
            assert!(rel(found, v_cr) < 1e-6, "f = {f}: {found} vs {v_cr}");
            assert!(!c.unstable_at_start);
            assert_eq!(c.crossings.len(), 1);
            assert_eq!(c.crossings[0].kind, CrossingKind::Loss);
            let klingel = 2.0 * PI * (d * r0 / gamma).sqrt();
            assert!(rel(c.wavelength_m.unwrap(), klingel) < 1e-6, "wavelength {:?}", c.wavelength_m);
            assert!(rel(c.frequency_hz.unwrap(), v_cr / klingel) < 1e-6);
            // The speed is restored after the scan.
            assert_eq!(w.speed(), 30.0);
        }
    }

    #[test]
    fn free_wheelset_oscillates_with_the_klingel_wavelength_at_large_creep() {
        // Seed 2 eq. 1: without slip ẏ = Vψ, ψ̇ = −Vγ y/(d r0): ω = V sqrt(γ/(d r0)),
        // L = 2πV/ω = 2π sqrt(d r0/γ) = 16.324 m. Finite creep f adds a correction that
        // falls as 1/f: the relative error must shrink about tenfold per decade of f.
        let (r0, d, gamma, v): (f64, f64, f64, f64) = (0.45, 0.75, 0.05, 30.0);
        let klingel = 2.0 * PI * (d * r0 / gamma).sqrt();
        let mut errors = Vec::new();
        for f in [6.0e7, 6.0e8, 6.0e9] {
            let w = HandModel::free_wheelset().with("f", f).with("V", v);
            let r = eigen_analysis(&w).unwrap();
            // The kinematic root: the complex root nearest ω = V sqrt(γ/(d r0)).
            let omega = v * (gamma / (d * r0)).sqrt();
            let root = r
                .eigenvalues
                .iter()
                .filter(|x| x.im > 0.0)
                .min_by(|a, b| (a.im - omega).abs().total_cmp(&(b.im - omega).abs()))
                .unwrap();
            errors.push(rel(v / root.freq_hz, klingel));
        }
        assert!(errors[2] < 1e-4, "errors {errors:?}");
        assert!(errors[1] / errors[2] > 5.0 && errors[0] / errors[1] > 5.0, "not O(1/f): {errors:?}");
    }

    #[test]
    fn gyroscopic_stabilisation_needs_g_squared_above_4k() {
        // Seed 2 §5 example 1: ẍ1 − g ẋ2 − k x1 = 0, ẍ2 + g ẋ1 − k x2 = 0. With z = x1 + i x2:
        // z̈ + i g ż − k z = 0, λ = (−ig ± sqrt(4k − g²))/2: purely imaginary iff g² > 4k.
        let k: f64 = 2.25;
        let mut sys = HandModel::gyroscopic_example(1.0, k);
        let opts = CriticalOptions { range: Some((0.5, 6.0)), ..tight() };
        let c = critical_speed(&mut sys, &opts).unwrap();
        assert!(c.unstable_at_start);
        assert_eq!(c.crossings.len(), 1);
        assert_eq!(c.crossings[0].kind, CrossingKind::Regain);
        // At the boundary the roots collide (double root), so h_max ∝ sqrt(g_c − g) on the
        // unstable side: the neutral tolerance 1e-9 shifts the located boundary by ~1e-18.
        assert!(rel(c.crossings[0].speed, 2.0 * k.sqrt()) < 1e-6, "{:?}", c.crossings[0].speed);
    }

    #[test]
    fn circulatory_forces_destabilise() {
        // Seed 2 §5 example 2: ẍ1 + k1 x1 − e x2 = 0, ẍ2 + e x1 + k2 x2 = 0 (no damping):
        // λ² = μ with (k1 + μ)(k2 + μ) + e² = 0, μ = −(k1+k2)/2 ± sqrt((k1−k2)²/4 − e²):
        // flutter (Re λ > 0) as soon as e > |k1 − k2|/2.
        let mut sys = HandModel::circulatory_example(1.0, 2.0, 0.0, 0.0);
        let p = sys.param_index("e").unwrap();
        let opts = CriticalOptions { range: Some((0.0, 2.0)), ..tight() };
        let c = critical_value(&mut sys, p, &opts).unwrap();
        assert!(!c.unstable_at_start);
        assert!(rel(c.critical_speed.unwrap(), 0.5) < 1e-6, "{:?}", c.critical_speed);
        // With damping c on both coordinates and k1 = k2 = k: λ² + cλ + k ± ie = 0 has a root
        // λ = iω on the boundary when k = ω², cω = ∓e: e_c = c sqrt(k).
        let (k, damping): (f64, f64) = (4.0, 0.1);
        let mut sys = HandModel::circulatory_example(k, k, 0.0, damping);
        let c = critical_value(&mut sys, p, &opts).unwrap();
        assert!(rel(c.critical_speed.unwrap(), damping * k.sqrt()) < 1e-6, "{:?}", c.critical_speed);
        assert!(c.wavelength_m.is_none(), "no forward speed, no wavelength");
    }

    #[test]
    fn inverted_top_is_stabilised_above_c2w2_equal_4amgl() {
        // A ẍ + G ẋ − m g l x = 0, G = [[0, Cω], [−Cω, 0]]: with z = x1 + i x2,
        // A λ² − i Cω λ − mgl = 0, purely imaginary roots iff C²ω² > 4 A m g l.
        let (a, cp, m, g, l): (f64, f64, f64, f64, f64) = (0.01, 0.02, 1.0, 9.81, 0.05);
        let omega_c = 2.0 * (a * m * g * l).sqrt() / cp;
        let mut top = HandModel::inverted_top(a, cp, 1.0, m, g, l);
        let opts = CriticalOptions { range: Some((1.0, 50.0)), ..tight() };
        let c = critical_speed(&mut top, &opts).unwrap();
        assert!(c.unstable_at_start);
        assert_eq!(c.crossings.len(), 1);
        assert!(rel(c.crossings[0].speed, omega_c) < 1e-6, "{} vs {omega_c}", c.crossings[0].speed);
    }

    #[test]
    fn stable_range_reports_null_and_bad_ranges_are_errors() {
        let mut w = HandModel::suspended_wheelset();
        let opts = CriticalOptions { range: Some((1.0, 20.0)), samples: 10, ..CriticalOptions::default() };
        let c = critical_speed(&mut w, &opts).unwrap();
        assert_eq!(c.critical_speed, None);
        let json = serde_json::to_value(&c).unwrap();
        assert!(json["critical_speed"].is_null() && json["crossings"].as_array().unwrap().is_empty());
        let bad = CriticalOptions { range: Some((50.0, 10.0)), ..CriticalOptions::default() };
        assert!(matches!(critical_speed(&mut w, &bad), Err(AnalysisError::BadRange { lo: 50.0, hi: 10.0, .. })));
        let mut sys = HandModel::circulatory_example(1.0, 2.0, 0.0, 0.0);
        assert!(matches!(
            critical_speed(&mut sys, &CriticalOptions::default()),
            Err(AnalysisError::NoSpeedParameter { .. })
        ));
    }

    #[test]
    fn chain_critical_speed_is_the_lowest_of_its_blocks() {
        // The open chain of 6 wheelsets splits exactly into blocks (M0, B0 + μB1, C0 + μC1),
        // μ = 2 − 2cos(kπ/6) (HandModel::chain_block): the chain loses stability at the lowest
        // critical speed of its blocks, and regains it never. Scanned independently (the
        // 24th-order chain against six 4th-order blocks), both refined to 1e-9.
        let mut chain = HandModel::wheelset_chain(6, false);
        let opts = tight();
        let whole = critical_speed(&mut chain, &opts).unwrap();
        let mut lowest = f64::INFINITY;
        for mu in crate::eigen::tests::laplacian_eigenvalues(6, false) {
            let mut block = HandModel::chain_block(mu);
            if let Some(v) = critical_speed(&mut block, &opts).unwrap().critical_speed {
                lowest = lowest.min(v);
            }
        }
        let found = whole.critical_speed.expect("the chain is unstable below 150 m/s");
        assert!(rel(found, lowest) < 1e-6, "chain {found} vs blocks {lowest}");
    }

    /// `q̈ + c(V) q̇ + ω² q = 0` with `c(V) = sign · (k (V − V0)² − ε)`: while `c² < 4ω²` the
    /// roots are `−c/2 ± i sqrt(ω² − c²/4)`, so `h_max = −c/2`, a parabola in V through zero at
    /// `V0 ± sqrt(ε/k)`. sign = +1: an unstable window (a concave bump of h_max), −1: a stable
    /// one (a convex dip).
    #[derive(Clone, Debug)]
    struct Window {
        v: f64,
        sign: f64,
    }
    const WINDOW_K: f64 = 0.01;
    const WINDOW_EPS: f64 = 0.09;
    const WINDOW_V0: f64 = 76.0;
    impl Model for Window {
        fn name(&self) -> &str {
            "window"
        }
        fn n_coords(&self) -> usize {
            1
        }
        fn coord_name(&self, _: usize) -> &str {
            "q"
        }
        fn coord_unit(&self, _: usize) -> &str {
            "m"
        }
        fn n_params(&self) -> usize {
            1
        }
        fn param_name(&self, _: usize) -> &str {
            "V"
        }
        fn param_unit(&self, _: usize) -> &str {
            "m/s"
        }
        fn param(&self, _: usize) -> f64 {
            self.v
        }
        fn set_param(&mut self, _: usize, v: f64) {
            self.v = v;
        }
        fn speed_index(&self) -> Option<usize> {
            Some(0)
        }
    }
    impl Linear for Window {
        fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
            let x = self.v - WINDOW_V0;
            m[0] = 1.0;
            b[0] = self.sign * (WINDOW_K * x * x - WINDOW_EPS);
            c[0] = 100.0;
        }
        fn linear_param_derivative_into(&self, _: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
            dm[0] = 0.0;
            db[0] = self.sign * 2.0 * WINDOW_K * (self.v - WINDOW_V0);
            dc[0] = 0.0;
        }
    }

    #[test]
    fn a_window_narrower_than_the_grid_step_is_found_from_the_trend() {
        // Grid 1..151 in 16 points, step 10: samples at 71 and 81, the window is
        // V0 ± sqrt(ε/k) = 76 ± 3 = 73..79, so no sample lies inside it. At x = V − V0 = ±5,
        // ±15: h = −c/2 = ∓(25k − ε)/2, ∓(225k − ε)/2, the same sign on both sides of the
        // window; the chords through x = −15, −5 and 5, 15 have slopes ±10k and meet at x = 0
        // at ±(ε/2 + 37.5k): the trend test flags the interval, its midpoint x = 0 lies inside
        // the window (h = ±ε/2), and Brent locates both ends. |c| ≤ k·75² + ε ≈ 56 over the
        // range keeps c² < 4ω² = 400 only near V0, but outside the roots are real and negative
        // (sign +1) or both positive (sign −1), so h has no other zero.
        let half = (WINDOW_EPS / WINDOW_K).sqrt();
        let opts = CriticalOptions { range: Some((1.0, 151.0)), ..tight() };
        let mut bump = Window { v: 30.0, sign: 1.0 };
        let c = critical_speed(&mut bump, &opts).unwrap();
        let kinds: Vec<CrossingKind> = c.crossings.iter().map(|x| x.kind).collect();
        assert_eq!(kinds, [CrossingKind::Loss, CrossingKind::Regain], "{c}");
        // Refined to 1e-9; the neutral tolerance 1e-9 on a slope k·3 = 0.03 1/s per m/s
        // shifts each end by 3e-8 m/s, 4e-10 relative.
        assert!(rel(c.crossings[0].speed, WINDOW_V0 - half) < 1e-8, "{c}");
        assert!(rel(c.crossings[1].speed, WINDOW_V0 + half) < 1e-8, "{c}");
        assert!(!c.unstable_at_start && rel(c.critical_speed.unwrap(), WINDOW_V0 - half) < 1e-8);
        // At each end the root is ±iω: 10 rad/s, 1.5915 Hz; the mode is q alone.
        assert!(rel(c.crossings[0].frequency_hz, 10.0 / (2.0 * PI)) < 1e-9);
        assert_eq!(c.crossings[0].mode.dominant, ["q"]);
        assert_eq!(bump.v, 30.0, "speed restored");

        let mut dip = Window { v: 30.0, sign: -1.0 };
        let c = critical_speed(&mut dip, &opts).unwrap();
        let kinds: Vec<CrossingKind> = c.crossings.iter().map(|x| x.kind).collect();
        assert!(c.unstable_at_start);
        assert_eq!(kinds, [CrossingKind::Regain, CrossingKind::Loss], "{c}");
        assert!(rel(c.crossings[0].speed, WINDOW_V0 - half) < 1e-8, "{c}");
        assert!(rel(c.crossings[1].speed, WINDOW_V0 + half) < 1e-8, "{c}");
    }

    #[test]
    fn default_tolerance_meets_the_issue_bar_with_few_evaluations() {
        // The default rel_tol 1e-6 bounds the bracket, and so the error, by 1e-6·V_cr
        // (suspended wheelset, V_cr = sqrt(τ d r0/γ) as in the first test).
        let kx = 1.0e6 * 800.0 / 1500.0;
        let v_cr = (2.0 * 1.0e6 / 1500.0 * 0.75 * 0.45 / 0.05f64).sqrt();
        let mut w = HandModel::suspended_wheelset().with("kx", kx);
        let c = critical_speed(&mut w, &CriticalOptions::default()).unwrap();
        assert!(rel(c.critical_speed.unwrap(), v_cr) <= 1e-6, "{c}");
        assert_eq!(c.samples, 16);
    }

    #[test]
    fn brent_finds_a_cubic_root() {
        // x³ − 2x − 5 = 0 (Wallis's example), root 2.0945514815423265.
        let mut f = |x: f64| Ok(x * x * x - 2.0 * x - 5.0);
        let r = brent(&mut f, 2.0, 3.0, -1.0, 16.0, 1e-12).unwrap();
        assert!((r - 2.094_551_481_542_326_5).abs() < 1e-11);
    }
}
