//! Root loci over speed with mode tracking.
//!
//! After [`root_locus`]: the roots at every speed of a uniform grid, arranged in branches so that
//! a branch follows one mode. The eigenvalues of every speed are computed without vectors (on
//! one worker thread per core, while the calling thread matches them as they arrive). A branch's next root is predicted by linear extrapolation from its previous two
//! (`2λ_{k−1} − λ_{k−2}`), and where the prediction is unambiguous ([`match_by_prediction`]:
//! every branch's nearest root is at most [`SEPARATION`] of the distance to any root of a
//! different value, and each repeated root is claimed by as many branches as its multiplicity)
//! the roots are assigned that way. Where it is ambiguous (roots meeting on the real axis,
//! close approaches, the first step without a slope) the step is matched by eigenvector
//! similarity, not by sorting: the right vectors at both speeds are computed and the score of a
//! pair is `|v_prevᴴ v_new|` (unit state vectors) minus the relative distance
//! `|λ_new − λ_prev| / (|λ_prev| + |λ_new|)`, which separates a root from its conjugate (same
//! vector up to conjugation, distant eigenvalue); pairs are assigned greedily by decreasing
//! score ([`match_roots`]). Copies of a repeated root (equal to [`COINCIDENT`] of the spectral
//! radius) are interchangeable: which branch takes which does not change any value. Each branch
//! is labelled by the dominant coordinates of its mode at the first speed. CSV
//! ([`Locus::to_csv`]) and SVG ([`Locus::to_svg`]: the root locus coloured by speed beside
//! h_max against speed) are built from the result.

use std::fmt;

use nalgebra::DMatrix;
use plotters::prelude::*;
use serde::Serialize;

use crate::eigen::{AnalysisError, C64, Mode, Vectors, eig_linear, root_order};
use crate::model::{Linear, LinearExt, LinearMatrices};
use crate::stability::DEFAULT_SPEED_RANGE;

/// How [`root_locus`] samples.
#[derive(Clone, Debug, PartialEq)]
pub struct LocusOptions {
    /// Speed range; `None`: [`DEFAULT_SPEED_RANGE`].
    pub range: Option<(f64, f64)>,
    /// Number of speeds including both ends (at least 2).
    pub points: usize,
}

impl Default for LocusOptions {
    fn default() -> Self {
        LocusOptions { range: None, points: 200 }
    }
}

/// One tracked root over the speeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Branch {
    /// Dominant coordinates at the first speed, e.g. `y1+psi1`, with a `#k` index.
    pub label: String,
    pub re: Vec<f64>,
    pub im: Vec<f64>,
}

/// A root locus (`rail locus --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Locus {
    pub parameter: String,
    pub unit: String,
    pub speeds: Vec<f64>,
    pub h_max: Vec<f64>,
    pub branches: Vec<Branch>,
}

/// Matches `new` roots to `prev` ones: `result[i]` is the index in `new` of the continuation
/// of branch i (see the module docs for the score).
pub fn match_roots(
    prev_values: &[C64],
    prev_vectors: &DMatrix<C64>,
    values: &[C64],
    vectors: &DMatrix<C64>,
) -> Vec<usize> {
    let n = values.len();
    // |PᴴV| from real products (nalgebra multiplies real matrices with a blocked kernel):
    // Re(PᴴV) = PrᵀVr + PiᵀVi, Im(PᴴV) = PrᵀVi − PiᵀVr.
    let (pr, pi) = (prev_vectors.map(|z| z.re), prev_vectors.map(|z| z.im));
    let (vr, vi) = (vectors.map(|z| z.re), vectors.map(|z| z.im));
    let re = pr.tr_mul(&vr) + pi.tr_mul(&vi);
    let im = pr.tr_mul(&vi) - pi.tr_mul(&vr);
    let similarity = re.zip_map(&im, C64::new);
    let score = |i: usize, j: usize| {
        let dist = (values[j] - prev_values[i]).norm() / (prev_values[i].norm() + values[j].norm() + f64::MIN_POSITIVE);
        similarity[(i, j)].norm() - dist
    };
    let scores = DMatrix::from_fn(n, n, score);
    // Fast path: when every branch's best continuation is a different root, the greedy
    // assignment below picks exactly those (each pick is some row's maximum).
    let best: Vec<usize> = (0..n)
        .map(|i| (0..n).max_by(|&a, &b| scores[(i, a)].total_cmp(&scores[(i, b)]).then_with(|| b.cmp(&a))).unwrap_or(0))
        .collect();
    let mut seen = vec![false; n];
    if best.iter().all(|&j| !std::mem::replace(&mut seen[j], true)) {
        return best;
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            pairs.push((scores[(i, j)], i, j));
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)).then_with(|| a.2.cmp(&b.2)));
    let (mut taken_i, mut taken_j) = (vec![false; n], vec![false; n]);
    let mut result = vec![usize::MAX; n];
    let mut left = n;
    for (_, i, j) in pairs {
        if left == 0 {
            break;
        }
        if !taken_i[i] && !taken_j[j] {
            taken_i[i] = true;
            taken_j[j] = true;
            result[i] = j;
            left -= 1;
        }
    }
    result
}

/// The root locus of a model over its speed (parameters restored afterwards).
pub fn root_locus<T: Linear + ?Sized>(model: &mut T, opts: &LocusOptions) -> Result<Locus, AnalysisError> {
    Ok(root_locus_counted(model, opts)?.0)
}

/// [`root_locus`] and the number of steps that needed eigenvectors (ambiguous prediction).
fn root_locus_counted<T: Linear + ?Sized>(model: &mut T, opts: &LocusOptions) -> Result<(Locus, usize), AnalysisError> {
    let p = model.speed_index().ok_or_else(|| AnalysisError::NoSpeedParameter { model: model.name().to_string() })?;
    let (lo, hi) = opts.range.unwrap_or(DEFAULT_SPEED_RANGE);
    if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
        return Err(AnalysisError::BadRange { lo, hi, reason: "need finite lo < hi" });
    }
    if opts.points < 2 {
        return Err(AnalysisError::BadInput(format!("a locus needs at least 2 points, got {}", opts.points)));
    }
    let original = model.param(p);
    let result = trace(model, p, lo, hi, opts.points);
    model.set_param(p, original);
    result
}

/// Eigenvalues closer than this fraction of the spectral radius count as one (repeated) root:
/// which branch takes which copy does not change any branch's values.
const COINCIDENT: f64 = 1e-8;

/// Prediction matching is accepted when every branch's nearest root is at most this fraction
/// of the distance to the nearest root of a different value.
const SEPARATION: f64 = 0.25;

/// Matches `values` to branches by their predicted eigenvalues, or `None` when that is
/// ambiguous. `previous` are the branches' roots at the previous speed, `predicted` their
/// extrapolations; `result[i]` is the index in `values` of branch i's continuation.
///
/// Unambiguous means: every branch's nearest root is at most [`SEPARATION`] of the distance to
/// the nearest root of a different value, and each (repeated) root is claimed by as many
/// branches as its multiplicity; copies of a repeated root go to their branches in index order.
/// One exception for roots on the real axis, where creep-dominated roots (`∝ f/V`) of
/// identical wheelsets move fast in tight clusters that no extrapolation separates: if only
/// real branches are ambiguous, there are as many real roots as real branches, and the
/// extrapolation keeps the real branches' order along the axis (no predicted crossing), the
/// real roots are assigned in that order, provided each lands within one predicted step of
/// its prediction. Two real roots of a real matrix cannot pass each other without meeting in
/// a double root; a predicted crossing (uncoupled subsystems) goes to the eigenvectors.
pub fn match_by_prediction(
    previous: &[C64],
    predicted: &[C64],
    last_error: &[f64],
    values: &[C64],
) -> Option<Vec<usize>> {
    let n = values.len();
    if predicted.len() != n || previous.len() != n || last_error.len() != n {
        return None;
    }
    // Distances compared squared: this runs for every step of a locus over n² pairs, and the
    // square roots (libm's hypot behind `norm`) were a seventh of a 1000-point locus.
    let scale = values.iter().map(|z| z.norm_sqr()).fold(0.0, f64::max).sqrt();
    let tau = COINCIDENT * scale;
    let tau2 = tau * tau;
    // cluster[j]: the smallest index of a root coinciding with root j.
    let cluster: Vec<usize> =
        (0..n).map(|j| (0..n).find(|&k| (values[k] - values[j]).norm_sqr() <= tau2).unwrap_or(j)).collect();
    let mut nearest = vec![0; n];
    let mut clear = vec![false; n];
    let mut d2 = vec![0.0; n];
    for (i, p) in predicted.iter().enumerate() {
        for (d, v) in d2.iter_mut().zip(values) {
            *d = (v - p).norm_sqr();
        }
        nearest[i] = (0..n).min_by(|&a, &b| d2[a].total_cmp(&d2[b]))?;
        let runner_up2 =
            (0..n).filter(|&j| cluster[j] != cluster[nearest[i]]).map(|j| d2[j]).fold(f64::INFINITY, f64::min);
        // A nearest root that lies close by coincidence (the whole cluster shifted by more
        // than its spacing) is caught by the predictor's error at the previous step.
        clear[i] = d2[nearest[i]].sqrt().max(last_error[i]) <= SEPARATION * runner_up2.sqrt();
    }
    let real = |z: &C64| z.im == 0.0;
    let mut result = vec![usize::MAX; n];
    let mut claims: Vec<Vec<usize>> = vec![Vec::new(); n];
    if clear.iter().all(|&c| c) {
        for i in 0..n {
            claims[cluster[nearest[i]]].push(i);
        }
    } else {
        let is_real_branch = |i: usize| real(&previous[i]) && real(&predicted[i]);
        if (0..n).any(|i| !clear[i] && !is_real_branch(i)) {
            return None;
        }
        let mut branches: Vec<usize> = (0..n).filter(|&i| is_real_branch(i)).collect();
        let mut roots: Vec<usize> = (0..n).filter(|&j| real(&values[j])).collect();
        if branches.len() != roots.len() {
            return None;
        }
        branches.sort_by(|&a, &b| previous[a].re.total_cmp(&previous[b].re).then(a.cmp(&b)));
        roots.sort_by(|&a, &b| values[a].re.total_cmp(&values[b].re).then(a.cmp(&b)));
        for w in branches.windows(2) {
            let (a, b) = (w[0], w[1]);
            let crossing = predicted[b].re < predicted[a].re
                || (previous[b].re > previous[a].re && predicted[b].re <= predicted[a].re);
            if crossing {
                return None;
            }
        }
        for (&i, &j) in branches.iter().zip(&roots) {
            let step = (predicted[i] - previous[i]).norm();
            if (values[j] - predicted[i]).norm() > step.max(tau) {
                return None;
            }
            result[i] = j;
        }
        for i in (0..n).filter(|&i| !is_real_branch(i)) {
            claims[cluster[nearest[i]]].push(i);
        }
    }
    let mut assigned = vec![false; n];
    for &j in result.iter().filter(|&&j| j != usize::MAX) {
        assigned[j] = true;
    }
    for (key, branches) in claims.iter().enumerate() {
        if branches.is_empty() {
            continue;
        }
        let members: Vec<usize> = (0..n).filter(|&j| cluster[j] == key && !assigned[j]).collect();
        if !branches.is_empty() && members.len() != branches.len() {
            return None;
        }
        for (&i, &j) in branches.iter().zip(&members) {
            result[i] = j;
        }
    }
    // Every root taken exactly once.
    let mut seen = vec![false; n];
    for &j in &result {
        if j == usize::MAX || std::mem::replace(&mut seen[j], true) {
            return None;
        }
    }
    Some(result)
}

/// Reorders the columns of `vectors` (solver order, eigenvalues `values`) to follow
/// `branch_values` (the same roots in branch order): nearest value, each column once.
fn vectors_in_branch_order(branch_values: &[C64], values: &[C64], vectors: &DMatrix<C64>) -> DMatrix<C64> {
    let n = values.len();
    let mut used = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for b in branch_values {
        let j = (0..n)
            .filter(|&j| !used[j])
            .min_by(|&x, &y| (values[x] - b).norm().total_cmp(&(values[y] - b).norm()))
            .expect("as many roots as branches");
        used[j] = true;
        order.push(j);
    }
    DMatrix::from_fn(vectors.nrows(), n, |i, k| vectors[(i, order[k])])
}

fn trace<T: Linear + ?Sized>(
    model: &mut T,
    p: usize,
    lo: f64,
    hi: f64,
    points: usize,
) -> Result<(Locus, usize), AnalysisError> {
    let speeds: Vec<f64> = (0..points).map(|k| lo + (hi - lo) * k as f64 / (points - 1) as f64).collect();
    let coords = model.coord_names();
    // Model evaluations in order; then the eigenvalue problems (no vectors) on worker threads,
    // one per core, while this thread matches the spectra as they arrive: the matching and
    // the ambiguous steps' eigenvectors overlap the workers' solves.
    let matrices: Vec<LinearMatrices> = speeds
        .iter()
        .map(|&v| {
            model.set_param(p, v);
            model.linear()
        })
        .collect();
    let with_vectors = |k: usize| eig_linear(&matrices[k], Vectors::Right).map_err(|e| e.at_speed(speeds[k]));
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, (points - 1).max(1));
    std::thread::scope(|scope| {
        let mut receivers = Vec::with_capacity(workers);
        for w in 0..workers {
            let (tx, rx) = std::sync::mpsc::channel();
            receivers.push(rx);
            let matrices = &matrices;
            scope.spawn(move || {
                for k in (1 + w..points).step_by(workers) {
                    // A closed channel means the matching stopped on an error: stop too.
                    if tx.send(eig_linear(&matrices[k], Vectors::None)).is_err() {
                        return;
                    }
                }
            });
        }
        let first = with_vectors(0)?;
        match_spectra(&first, &receivers, &speeds, &coords, &with_vectors)
    })
    .map(|(spectra, track, branches, vector_steps)| {
        let locus = assemble(model, p, speeds, spectra, track, branches);
        (locus, vector_steps)
    })
}

/// Spectra, roots in branch order per speed, branches and the number of vector steps.
type Matched = (Vec<Vec<C64>>, Vec<Vec<C64>>, Vec<Branch>, usize);

/// The matching of [`trace`]: branches from the first speed's modes, then speed by speed by
/// prediction or, where ambiguous, by eigenvectors. `receivers[w]` yields the eigenvalues of
/// speeds `1 + w, 1 + w + T, …` in order.
fn match_spectra(
    first: &crate::eigen::Eigen,
    receivers: &[std::sync::mpsc::Receiver<Result<crate::eigen::Eigen, AnalysisError>>],
    speeds: &[f64],
    coords: &[String],
    with_vectors: &dyn Fn(usize) -> Result<crate::eigen::Eigen, AnalysisError>,
) -> Result<Matched, AnalysisError> {
    let points = speeds.len();
    let mut spectra: Vec<Vec<C64>> = Vec::with_capacity(points);
    spectra.push(first.values.clone());
    // First speed: branches in root order, labelled by their modes.
    let vectors = first.right.as_ref().expect("right vectors were asked for");
    let mut idx: Vec<usize> = (0..first.values.len()).collect();
    idx.sort_by(|&a, &b| root_order(&first.values[a], &first.values[b]));
    let n = coords.len();
    let mut branches: Vec<Branch> = Vec::with_capacity(idx.len());
    for (k, &j) in idx.iter().enumerate() {
        let q: Vec<C64> = (0..n).map(|i| vectors[(i, j)]).collect();
        let mode = Mode::from_vector(&q, coords);
        branches.push(Branch {
            label: format!("{}#{}", mode.dominant.join("+"), k + 1),
            re: Vec::with_capacity(points),
            im: Vec::with_capacity(points),
        });
    }
    // track[k]: the roots at speed k in branch order.
    let mut track: Vec<Vec<C64>> = Vec::with_capacity(points);
    track.push(idx.iter().map(|&j| first.values[j]).collect());
    let mut vector_steps = 0;
    // Each branch's prediction error at the previous step (none before the first).
    let mut last_error = vec![0.0; track[0].len()];
    let mut cached: Option<(usize, crate::eigen::Eigen)> = None;
    for k in 1..points {
        // The workers' results arrive in speed order, worker (k − 1) mod T holding speed k.
        let values = match receivers[(k - 1) % receivers.len()].recv() {
            Ok(r) => r.map_err(|err| err.at_speed(speeds[k]))?.values,
            Err(_) => return Err(AnalysisError::BadInput("a locus worker thread stopped".into())),
        };
        spectra.push(values);
        // Linear extrapolation from the previous two speeds (constant from the first); a
        // quadratic one from three was measured to need more vector steps (it amplifies the
        // kinks where real roots meet and leave the axis).
        let predicted: Vec<C64> = match k {
            1 => track[0].clone(),
            _ => track[k - 1].iter().zip(&track[k - 2]).map(|(a, b)| 2.0 * a - b).collect(),
        };
        let next: Vec<C64> = match match_by_prediction(&track[k - 1], &predicted, &last_error, &spectra[k]) {
            Some(m) => m.iter().map(|&j| spectra[k][j]).collect(),
            None => {
                // Ambiguous: match by eigenvector similarity between speeds k−1 and k.
                vector_steps += 1;
                // Consecutive ambiguous steps share the decomposition at the speed between.
                let before = match cached.take() {
                    Some((at, e)) if at == k - 1 => e,
                    _ => with_vectors(k - 1)?,
                };
                let after = with_vectors(k)?;
                let prev_vectors = vectors_in_branch_order(
                    &track[k - 1],
                    &before.values,
                    before.right.as_ref().expect("right vectors were asked for"),
                );
                let new_vectors = after.right.as_ref().expect("right vectors were asked for");
                let m = match_roots(&track[k - 1], &prev_vectors, &after.values, new_vectors);
                spectra[k] = after.values.clone();
                let next = m.iter().map(|&j| after.values[j]).collect();
                cached = Some((k, after));
                next
            }
        };
        for ((e, z), p) in last_error.iter_mut().zip(&next).zip(&predicted) {
            *e = (z - p).norm();
        }
        track.push(next);
    }
    Ok((spectra, track, branches, vector_steps))
}

/// The [`Locus`] from the matched branches.
fn assemble<T: Linear + ?Sized>(
    model: &T,
    p: usize,
    speeds: Vec<f64>,
    spectra: Vec<Vec<C64>>,
    track: Vec<Vec<C64>>,
    mut branches: Vec<Branch>,
) -> Locus {
    for roots in &track {
        for (b, z) in branches.iter_mut().zip(roots) {
            b.re.push(z.re);
            b.im.push(z.im);
        }
    }
    let h_max = spectra.iter().map(|s| s.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)).collect();
    Locus { parameter: model.param_name(p).to_string(), unit: model.param_unit(p).to_string(), speeds, h_max, branches }
}

/// Speed colour: blue (low) to red (high).
fn speed_colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    RGBColor((40.0 + 215.0 * t) as u8, (60.0 + 60.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8, (255.0 * (1.0 - t)) as u8)
}

/// Number of colour bands along a branch in the SVG.
const COLOUR_BANDS: usize = 16;

impl Locus {
    /// Long-format CSV: `branch,label,speed,re,im,freq_hz,damping_ratio`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("branch,label,speed,re,im,freq_hz,damping_ratio\n");
        for (k, b) in self.branches.iter().enumerate() {
            for (i, v) in self.speeds.iter().enumerate() {
                let z = C64::new(b.re[i], b.im[i]);
                let zeta = if z.norm() > 0.0 { -z.re / z.norm() } else { 0.0 };
                let fr = z.im.abs() / (2.0 * std::f64::consts::PI);
                s.push_str(&format!("{},{},{v},{},{},{fr},{zeta}\n", k + 1, b.label, z.re, z.im));
            }
        }
        s
    }

    /// SVG: left, the oscillatory branches (those with Im λ > 0 somewhere; real roots are left
    /// out so fast decaying ones do not squash the picture) in the upper half-plane, coloured
    /// from blue (lowest speed) to red (highest); right, h_max against speed.
    pub fn to_svg(&self) -> Result<String, AnalysisError> {
        let mut out = String::new();
        self.draw(&mut out).map_err(|e| AnalysisError::BadInput(format!("drawing the locus failed: {e}")))?;
        Ok(out)
    }

    fn draw(&self, out: &mut String) -> Result<(), Box<dyn std::error::Error + '_>> {
        let root = SVGBackend::with_string(out, (1200, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(640);
        let shown: Vec<&Branch> = self.branches.iter().filter(|b| b.im.iter().any(|&x| x > 0.0)).collect();
        let pts = shown.iter().flat_map(|b| b.re.iter().zip(&b.im)).filter(|(_, im)| **im >= 0.0);
        let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for (re, im) in pts {
            x0 = x0.min(*re);
            x1 = x1.max(*re);
            y1 = y1.max(*im);
        }
        if !x0.is_finite() {
            (x0, x1, y1) = (-1.0, 1.0, 1.0);
        }
        let pad = 0.05 * (x1 - x0).max(1e-9);
        let (lo, hi) = (self.speeds[0], *self.speeds.last().unwrap_or(&1.0));
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!("root locus, {} {}..{} {} (blue → red)", self.parameter, lo, hi, self.unit),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d((x0 - pad).min(-pad)..(x1 + pad).max(pad), 0.0..y1 * 1.05 + 1e-9)?;
        chart.configure_mesh().x_desc("Re λ, 1/s").y_desc("Im λ, rad/s").draw()?;
        let n = self.speeds.len();
        for b in &shown {
            for band in 0..COLOUR_BANDS {
                let (s, e) = (band * (n - 1) / COLOUR_BANDS, ((band + 1) * (n - 1) / COLOUR_BANDS).min(n - 1));
                if e <= s {
                    continue;
                }
                let colour = speed_colour((band as f64 + 0.5) / COLOUR_BANDS as f64);
                let seg: Vec<(f64, f64)> = (s..=e).filter(|&i| b.im[i] >= 0.0).map(|i| (b.re[i], b.im[i])).collect();
                chart.draw_series(LineSeries::new(seg, colour.stroke_width(2)))?;
            }
        }
        let (h0, h1) = self.h_max.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
        let hpad = 0.05 * (h1 - h0).max(1e-9);
        let mut hchart = ChartBuilder::on(&right)
            .caption("stability margin h_max", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, (h0 - hpad).min(-hpad)..(h1 + hpad).max(hpad))?;
        hchart.configure_mesh().x_desc(format!("{}, {}", self.parameter, self.unit)).y_desc("h_max, 1/s").draw()?;
        hchart.draw_series(LineSeries::new(
            self.speeds.iter().copied().zip(self.h_max.iter().copied()),
            BLACK.stroke_width(2),
        ))?;
        hchart.draw_series(LineSeries::new([(lo, 0.0), (hi, 0.0)], RED.stroke_width(1)))?;
        root.present()?;
        Ok(())
    }
}

impl fmt::Display for Locus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo, hi) = (self.speeds[0], self.speeds[self.speeds.len() - 1]);
        writeln!(
            f,
            "root locus over {} {lo}..{hi} {} ({} points, {} branches)",
            self.parameter,
            self.unit,
            self.speeds.len(),
            self.branches.len()
        )?;
        write!(f, "{:<24} {:>22} {:>22}", "branch", format!("λ at {lo}"), format!("λ at {hi}"))?;
        for b in &self.branches {
            let last = b.re.len() - 1;
            if b.im[0] < 0.0 {
                continue; // one line per conjugate pair
            }
            write!(
                f,
                "\n{:<24} {:>10.4} {:+10.4}i {:>10.4} {:+10.4}i",
                b.label, b.re[0], b.im[0], b.re[last], b.im[last]
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eigen::eig_linear;
    use crate::model::Model;
    use crate::reference::HandModel;

    #[test]
    fn branches_follow_modes_across_a_crossing_of_imaginary_parts() {
        // Two uncoupled oscillators whose frequencies cross as the speed grows:
        // y: ω_y² = 100 fixed, ψ: ω_ψ² = V²·(100/50²) (equal at V = 50), light damping.
        // Sorting by Im λ would swap the branches at V = 50; vector matching must not: the y
        // branch keeps a mode in y and Im λ ≈ 10 rad/s over the whole range.
        #[derive(Clone, Debug)]
        struct Crossing(f64);
        impl crate::model::Model for Crossing {
            fn name(&self) -> &str {
                "crossing"
            }
            fn n_coords(&self) -> usize {
                2
            }
            fn coord_name(&self, i: usize) -> &str {
                ["y", "psi"][i]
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
                self.0
            }
            fn set_param(&mut self, _: usize, v: f64) {
                self.0 = v;
            }
            fn speed_index(&self) -> Option<usize> {
                Some(0)
            }
        }
        impl Linear for Crossing {
            fn linear_into(&self, m: &mut [f64], b: &mut [f64], c: &mut [f64]) {
                m.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
                b.copy_from_slice(&[0.2, 0.0, 0.0, 0.2]);
                c.copy_from_slice(&[100.0, 0.0, 0.0, self.0 * self.0 * 100.0 / 2500.0]);
            }
            fn linear_param_derivative_into(&self, _: usize, dm: &mut [f64], db: &mut [f64], dc: &mut [f64]) {
                dm.fill(0.0);
                db.fill(0.0);
                dc.copy_from_slice(&[0.0, 0.0, 0.0, 2.0 * self.0 * 100.0 / 2500.0]);
            }
        }
        let mut sys = Crossing(1.0);
        let locus = root_locus(&mut sys, &LocusOptions { range: Some((20.0, 80.0)), points: 61 }).unwrap();
        let y_branch = locus.branches.iter().find(|b| b.label.starts_with("y#") && b.im[0] > 0.0).unwrap();
        // λ = −0.1 ± i sqrt(100 − 0.01) for the y oscillator at every speed.
        let expected = (100.0f64 - 0.01).sqrt();
        for im in &y_branch.im {
            assert!((im - expected).abs() < 1e-9, "the y branch jumped: {im}");
        }
        assert_eq!(locus.branches.len(), 4);
        let csv = locus.to_csv();
        assert_eq!(csv.lines().count(), 1 + 4 * 61);
        assert!(csv.starts_with("branch,label,speed,re,im,freq_hz,damping_ratio\n"));
    }

    /// The branches of tracking by eigenvector similarity at every step (the reference).
    fn tracked_by_vectors(model: &mut HandModel, speeds: &[f64]) -> Vec<Vec<C64>> {
        let mut rows: Vec<Vec<C64>> = Vec::new();
        let mut prev: Option<(Vec<C64>, DMatrix<C64>)> = None;
        for &v in speeds {
            model.set_speed(v);
            let e = eig_linear(&model.linear(), Vectors::Right).unwrap();
            let vectors = e.right.unwrap();
            let order: Vec<usize> = match &prev {
                None => {
                    let mut idx: Vec<usize> = (0..e.values.len()).collect();
                    idx.sort_by(|&a, &b| root_order(&e.values[a], &e.values[b]));
                    idx
                }
                Some((pv, pvec)) => match_roots(pv, pvec, &e.values, &vectors),
            };
            let values: Vec<C64> = order.iter().map(|&j| e.values[j]).collect();
            let vecs = DMatrix::from_fn(vectors.nrows(), order.len(), |i, k| vectors[(i, order[k])]);
            rows.push(values.clone());
            prev = Some((values, vecs));
        }
        rows
    }

    #[test]
    fn prediction_tracking_agrees_with_vector_tracking_on_a_chain() {
        // 6 coupled wheelsets (24 roots: complex pairs, real roots meeting on the axis at low
        // speed), 150 speeds over the default range. The fast path must give the same branches
        // as eigenvector matching at every step, and handle most steps without vectors (at this
        // coarse step of 1 m/s about a quarter need them, mostly below 25 m/s where the creep
        // roots ∝ 1/V move fast; at the bench's 1000 points about 5 %).
        let mut chain = HandModel::wheelset_chain(6, false);
        let opts = LocusOptions { range: None, points: 150 };
        let (locus, vector_steps) = root_locus_counted(&mut chain, &opts).unwrap();
        let reference = tracked_by_vectors(&mut chain, &locus.speeds);
        let scale = reference.iter().flatten().map(|z| z.norm()).fold(0.0, f64::max);
        for (k, row) in reference.iter().enumerate() {
            for (b, z) in locus.branches.iter().zip(row) {
                // Eigenvalues with and without vectors differ by rounding (~1e-14 of the
                // spectral radius); a wrong assignment would differ by a root spacing.
                let d = (C64::new(b.re[k], b.im[k]) - z).norm() / scale;
                assert!(d < 1e-10, "speed {}: branch {} differs by {d:e}", locus.speeds[k], b.label);
            }
        }
        assert!(2 * vector_steps < 149, "{vector_steps} of 149 steps needed vectors");
    }

    #[test]
    fn repeated_roots_of_identical_uncoupled_wheelsets_follow_the_single_wheelset() {
        // Three uncoupled identical wheelsets: every root threefold at every speed. Each branch
        // must be, at every speed, a branch of the single wheelset's locus, and each single
        // branch must be followed by exactly three.
        let mut triple = HandModel::wheelset_chain(3, false).with("kc", 0.0).with("kc_psi", 0.0).with("cc", 0.0);
        let mut single = HandModel::wheelset_chain(1, false);
        let opts = LocusOptions { range: Some((5.0, 140.0)), points: 120 };
        let (many, _) = root_locus_counted(&mut triple, &opts).unwrap();
        let (one, _) = root_locus_counted(&mut single, &opts).unwrap();
        let scale =
            one.branches.iter().flat_map(|b| b.re.iter().zip(&b.im)).map(|(r, i)| r.hypot(*i)).fold(0.0, f64::max);
        let mut followers = vec![0; one.branches.len()];
        for b in &many.branches {
            // The single branch it starts on (distinct roots of one wheelset), then all along.
            let at = |s: &Branch, k: usize| C64::new(s.re[k], s.im[k]);
            let (j, _) = one
                .branches
                .iter()
                .enumerate()
                .map(|(j, s)| (j, (at(s, 0) - at(b, 0)).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            followers[j] += 1;
            for k in 0..opts.points {
                // Copies of a root agree to rounding of the 12th-order problem (~1e-13);
                // the branches of one wheelset are separated by far more than 1e-8.
                let d = (at(&one.branches[j], k) - at(b, k)).norm() / scale;
                assert!(d < 1e-8, "speed {}: {} left its root ({d:e})", many.speeds[k], b.label);
            }
        }
        assert_eq!(followers, vec![3; one.branches.len()]);
    }

    #[test]
    fn wheelset_locus_svg_and_h_max_agree_with_the_critical_speed() {
        // h_max changes sign between the grid speeds around V_cr = sqrt(τ d r0/γ) ≈ 94.87 m/s
        // (equal partial frequencies), and the SVG is a well-formed document.
        let kx = 1.0e6 * 800.0 / 1500.0;
        let mut w = HandModel::suspended_wheelset().with("kx", kx);
        let locus = root_locus(&mut w, &LocusOptions { range: Some((80.0, 110.0)), points: 31 }).unwrap();
        for (v, h) in locus.speeds.iter().zip(&locus.h_max) {
            if *v < 94.8 {
                assert!(*h < 0.0, "stable below V_cr: h({v}) = {h}");
            }
            if *v > 94.9 {
                assert!(*h > 0.0, "unstable above V_cr: h({v}) = {h}");
            }
        }
        let svg = locus.to_svg().unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("root locus") && svg.contains("polyline"));
        assert_eq!(w.speed(), 30.0, "speed restored");
    }
}
