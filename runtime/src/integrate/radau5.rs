//! Radau IIA of order 5 (three stages; Hairer & Wanner, *Solving ODEs II*, §IV.5 and §IV.8):
//! collocation at `c = ((4 − √6)/10, (4 + √6)/10, 1)`, A-stable and L-stable, stiffly accurate
//! (`x₁ = x₀ + z₃`), so creep damping ∝ 1/V at low speed does not limit the step.
//!
//! The stage equations `z = h (A ⊗ I) F(x₀ + z)` are solved by simplified Newton with the full
//! `3n × 3n` matrix `I − h A ⊗ J` and LU (plain rather than the real/complex split: simpler,
//! and at rail's sizes the factorisation is not the cost). J is a forward-difference Jacobian,
//! kept while Newton converges fast. Error estimate of Hairer's RADAU5 (`ESTRAD`):
//! `err = (γ₀/h − J)⁻¹ (f(x₀) + (e₁z₁ + e₂z₂ + e₃z₃)/h)`, with γ₀ the real eigenvalue of A⁻¹ and
//! `e = (−(13 + 7√6), −13 + 7√6, −1)/3`; refined once by one more solve on the first and
//! after a rejected step. Dense output: the collocation polynomial through `(0, 0)`, `(cᵢ, zᵢ)`.

use super::events::Tracker;
use super::{
    Event, IntegrateError, Options, Output, Problem, Solution, Stats, check_start, error_norm, eval, h_floor,
    initial_step,
};
use crate::first_order::{lu_factor, lu_solve};

const SQ6: f64 = 2.449_489_742_783_178;
const C: [f64; 3] = [(4.0 - SQ6) / 10.0, (4.0 + SQ6) / 10.0, 1.0];
/// Newton iterations before the step is retried smaller.
const MAX_NEWTON: usize = 7;
const SAFETY: f64 = 0.9;

fn coefficients() -> [[f64; 3]; 3] {
    [
        [(88.0 - 7.0 * SQ6) / 360.0, (296.0 - 169.0 * SQ6) / 1800.0, (-2.0 + 3.0 * SQ6) / 225.0],
        [(296.0 + 169.0 * SQ6) / 1800.0, (88.0 + 7.0 * SQ6) / 360.0, (-2.0 - 3.0 * SQ6) / 225.0],
        [(16.0 - SQ6) / 36.0, (16.0 + SQ6) / 36.0, 1.0 / 9.0],
    ]
}

/// γ₀, the real eigenvalue of A⁻¹: `1/γ₀ = (6 + 81^(1/3) − 9^(1/3))/30` (Hairer's `U1`).
fn gamma0() -> f64 {
    30.0 / (6.0 + 81f64.cbrt() - 9f64.cbrt())
}

/// The implicit Radau IIA order-5 method with its Newton buffers.
#[derive(Clone, Debug)]
pub struct Radau5 {
    pub options: Options,
}

impl Radau5 {
    pub fn new(options: Options) -> Radau5 {
        Radau5 { options }
    }

    /// Integrates from `(t0, x0)` to `t_end`, storing `output`, locating `events`.
    pub fn solve<P: Problem + ?Sized>(
        &mut self,
        p: &mut P,
        t0: f64,
        x0: &[f64],
        t_end: f64,
        output: Output,
        events: &mut [Event<'_>],
    ) -> Result<Solution, IntegrateError> {
        let opts = self.options.clone();
        check_start(p, t0, x0, t_end, &opts)?;
        let n = x0.len();
        let a = coefficients();
        let g0 = gamma0();
        let e = [-(13.0 + 7.0 * SQ6) / 3.0, (-13.0 + 7.0 * SQ6) / 3.0, -1.0 / 3.0];
        let fnewt = (10.0 * f64::EPSILON / opts.rtol).max(0.03f64.min(opts.rtol.sqrt()));

        let mut tracker = Tracker::new(output, events, t0, x0)?;
        let mut stats = Stats::default();
        let mut y = x0.to_vec();
        let mut f0 = vec![0.0; n];
        eval(p, t0, &y, &mut f0, &mut stats)?;
        let h_max = opts.h_max.unwrap_or(t_end - t0).min(t_end - t0);
        let mut h = match opts.h0 {
            Some(h) => h.min(h_max),
            None => initial_step(p, t0, x0, &f0, 5, h_max, &opts, &mut stats)?,
        };

        let mut jac = vec![0.0; n * n];
        let mut big = vec![0.0; 9 * n * n];
        let mut big_perm = vec![0; 3 * n];
        let mut e1 = vec![0.0; n * n];
        let mut e1_perm = vec![0; n];
        let (mut z, mut fz, mut dz) = (vec![0.0; 3 * n], vec![0.0; 3 * n], vec![0.0; 3 * n]);
        let (mut xs, mut tmp, mut cont, mut err_v) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut y_new = vec![0.0; n];

        let (mut t, mut jac_fresh, mut need_jac, mut first, mut rejected_last) = (t0, false, true, true, false);
        let mut tries = 0;
        loop {
            if t_end - t <= h_floor(t) {
                break;
            }
            tries += 1;
            if tries > opts.max_steps {
                return Err(IntegrateError::TooManySteps { t, steps: tries - 1 });
            }
            let last = t + 1.01 * h >= t_end;
            if last {
                h = t_end - t;
            }
            if need_jac {
                // Forward differences, δⱼ = √(ε max(1e-5, |yⱼ|)) (Hairer's RADAU5).
                xs.copy_from_slice(&y);
                for j in 0..n {
                    let d = (f64::EPSILON * 1e-5f64.max(y[j].abs())).sqrt();
                    xs[j] = y[j] + d;
                    eval(p, t, &xs, &mut tmp, &mut stats)?;
                    for i in 0..n {
                        jac[i * n + j] = (tmp[i] - f0[i]) / d;
                    }
                    xs[j] = y[j];
                }
                stats.jacobians += 1;
                (need_jac, jac_fresh) = (false, true);
            }
            // I − h A ⊗ J and γ₀/h − J.
            let m = 3 * n;
            for bi in 0..3 {
                for bj in 0..3 {
                    for i in 0..n {
                        for j in 0..n {
                            let id = if bi == bj && i == j { 1.0 } else { 0.0 };
                            big[(bi * n + i) * m + bj * n + j] = id - h * a[bi][bj] * jac[i * n + j];
                        }
                    }
                }
            }
            for i in 0..n {
                for j in 0..n {
                    e1[i * n + j] = if i == j { g0 / h } else { 0.0 } - jac[i * n + j];
                }
            }
            stats.factorizations += 1;
            if lu_factor(&mut big, m, &mut big_perm).is_err() || lu_factor(&mut e1, n, &mut e1_perm).is_err() {
                stats.rejected += 1;
                h *= 0.5;
                if h < h_floor(t) {
                    return Err(IntegrateError::StepSizeUnderflow { t, h, coord: p.state_name(0) });
                }
                continue;
            }

            // Simplified Newton on the stage increments, started from z = 0.
            z.fill(0.0);
            let (mut converged, mut theta, mut dyn_old, mut faccon) = (false, 0.0_f64, 0.0_f64, 1.0_f64);
            let mut newt = 0;
            let (mut worst, mut diverged) = (0, false);
            while newt < MAX_NEWTON {
                for s in 0..3 {
                    for i in 0..n {
                        xs[i] = y[i] + z[s * n + i];
                    }
                    // A Newton iterate may leave the domain of f (overflow, NaN): that is a
                    // failed iteration, retried with a smaller step, not the solution's fault.
                    match eval(p, t + C[s] * h, &xs, &mut fz[s * n..(s + 1) * n], &mut stats) {
                        Ok(()) => {}
                        Err(IntegrateError::NonFinite { .. }) => {
                            diverged = true;
                            worst = fz[s * n..(s + 1) * n].iter().position(|v| !v.is_finite()).unwrap_or(0);
                        }
                        Err(e) => return Err(e),
                    }
                }
                if diverged {
                    break;
                }
                for s in 0..3 {
                    for i in 0..n {
                        let hf = h * (a[s][0] * fz[i] + a[s][1] * fz[n + i] + a[s][2] * fz[2 * n + i]);
                        dz[s * n + i] = hf - z[s * n + i];
                    }
                }
                lu_solve(&big, m, &big_perm, &mut dz);
                let mut sum = 0.0;
                let mut big_w = -1.0;
                for s in 0..3 {
                    for i in 0..n {
                        let w = dz[s * n + i] / (opts.atol + opts.rtol * y[i].abs());
                        sum += w * w;
                        if w.is_nan() || w * w > big_w {
                            (big_w, worst) = (w * w, i);
                        }
                    }
                }
                let dyno = (sum / m as f64).sqrt();
                newt += 1;
                for (zi, d) in z.iter_mut().zip(&dz) {
                    *zi += d;
                }
                if newt > 1 {
                    theta = dyno / dyn_old;
                    if theta.is_nan() || theta >= 0.99 {
                        break;
                    }
                    faccon = theta / (1.0 - theta);
                }
                dyn_old = dyno.max(f64::EPSILON);
                if !dyno.is_finite() {
                    break;
                }
                if faccon * dyno <= fnewt {
                    converged = true;
                    break;
                }
            }
            if !converged {
                stats.rejected += 1;
                rejected_last = true;
                h *= 0.5;
                need_jac = !jac_fresh;
                if h < h_floor(t) {
                    return Err(IntegrateError::StepSizeUnderflow { t, h, coord: p.state_name(worst) });
                }
                continue;
            }

            // Error estimate (Hairer's ESTRAD).
            for i in 0..n {
                tmp[i] = (e[0] * z[i] + e[1] * z[n + i] + e[2] * z[2 * n + i]) / h;
                err_v[i] = f0[i] + tmp[i];
                y_new[i] = y[i] + z[2 * n + i];
            }
            lu_solve(&e1, n, &e1_perm, &mut err_v);
            let (mut err, mut worst) = error_norm(&err_v, &y, &y_new, &opts);
            if err >= 1.0 && (first || rejected_last) {
                for i in 0..n {
                    xs[i] = y[i] + err_v[i];
                }
                eval(p, t, &xs, &mut cont, &mut stats)?;
                for i in 0..n {
                    err_v[i] = cont[i] + tmp[i];
                }
                lu_solve(&e1, n, &e1_perm, &mut err_v);
                (err, worst) = error_norm(&err_v, &y, &y_new, &opts);
            }
            // Hairer's controller: fac = min(safety, safety (2 nit + 1)/(newt + 2 nit)),
            // h_new = h · fac · err^(−1/4), growth ≤ 8, shrink ≥ 1/5.
            let fac = SAFETY.min(SAFETY * (2 * MAX_NEWTON + 1) as f64 / (newt + 2 * MAX_NEWTON) as f64);
            let quot = (err.max(1e-10).powf(0.25) / fac).clamp(1.0 / 8.0, 5.0);
            let h_new = (h / quot).min(h_max);
            if err <= 1.0 {
                let t_new = if last { t_end } else { t + h };
                if let Some(i) = super::first_non_finite(&y_new) {
                    return Err(IntegrateError::NonFinite { t: t_new, coord: p.state_name(i) });
                }
                stats.steps += 1;
                let (t_old, h_old) = (t, h);
                let (zr, yr) = (&z, &y);
                let dense = |s: f64, out: &mut [f64]| {
                    let s = (s - t_old) / h_old;
                    let l = lagrange(s);
                    for i in 0..out.len() {
                        out[i] = yr[i] + l[0] * zr[i] + l[1] * zr[n + i] + l[2] * zr[2 * n + i];
                    }
                };
                let stop = tracker.step(t_old, t_new, &y_new, &dense);
                std::mem::swap(&mut y, &mut y_new);
                t = t_new;
                if stop || last {
                    break;
                }
                eval(p, t, &y, &mut f0, &mut stats)?;
                // No growth right after a rejection.
                h = if rejected_last { h_new.min(h) } else { h_new };
                (first, rejected_last) = (false, false);
                // Keep J while Newton contracts fast (Hairer's `THET` = 0.001).
                need_jac = newt > 1 && theta > 1e-3;
                jac_fresh = false;
            } else {
                stats.rejected += 1;
                h = if first { 0.1 * h } else { h_new };
                rejected_last = true;
                need_jac = !jac_fresh;
                if h < h_floor(t) {
                    return Err(IntegrateError::StepSizeUnderflow { t, h, coord: p.state_name(worst) });
                }
            }
        }
        let mut sol = tracker.sol;
        sol.stats = stats;
        Ok(sol)
    }
}

/// The collocation basis on the nodes (0, c₁, c₂, c₃) for the values (0, z₁, z₂, z₃):
/// `ℓᵢ(s) = (s/cᵢ) ∏_{j≠i} (s − cⱼ)/(cᵢ − cⱼ)`.
fn lagrange(s: f64) -> [f64; 3] {
    let mut l = [0.0; 3];
    for (i, li) in l.iter_mut().enumerate() {
        let mut v = s / C[i];
        for (j, cj) in C.iter().enumerate() {
            if j != i {
                v *= (s - cj) / (C[i] - cj);
            }
        }
        *li = v;
    }
    l
}
