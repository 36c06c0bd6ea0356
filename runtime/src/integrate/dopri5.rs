//! Dormand–Prince 5(4) (Dormand & Prince 1980; Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! §II.5 table 5.2 and the code DOPRI5): seven stages, the last one evaluated at the new point
//! and reused as the first of the next step (FSAL), so an accepted step costs six evaluations;
//! local extrapolation (the 5th-order solution is propagated); PI step-size control; the
//! 4th-order continuous extension of Shampine (1986) as Hairer's `CONTD5` for dense output.

use super::events::Tracker;
use super::{
    Event, IntegrateError, Options, Output, Problem, Solution, check_start, error_norm, eval, h_floor, initial_step,
};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// The 5th-order weights b = row 7 of A (b2 = b7 = 0).
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// b − b̂ (5th minus embedded 4th order).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's DOPRI5, `CONTD5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// PI controller (Hairer's DOPRI5 defaults): `h_new = h · err^(−α) · err_old^β` with
/// α = 0.2 − 0.75 β, β = 0.04, safety 0.9, growth ≤ 10, shrink ≥ 1/5.
const BETA: f64 = 0.04;
const ALPHA: f64 = 0.2 - 0.75 * BETA;
const SAFETY: f64 = 0.9;
const GROW: f64 = 10.0;
const SHRINK: f64 = 0.2;

/// The explicit Dormand–Prince 5(4) method with its stage buffers.
#[derive(Clone, Debug)]
pub struct Dopri5 {
    pub options: Options,
    k: [Vec<f64>; 7],
    y: Vec<f64>,
    y_new: Vec<f64>,
    err: Vec<f64>,
}

impl Dopri5 {
    pub fn new(options: Options) -> Dopri5 {
        Dopri5 { options, k: Default::default(), y: vec![], y_new: vec![], err: vec![] }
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
        for k in &mut self.k {
            k.resize(n, 0.0);
        }
        self.y = x0.to_vec();
        self.y_new.resize(n, 0.0);
        self.err.resize(n, 0.0);
        let mut tracker = Tracker::new(output, events, t0, x0)?;
        let mut stats = Default::default();
        eval(p, t0, x0, &mut self.k[0], &mut stats)?;
        let h_max = opts.h_max.unwrap_or(t_end - t0).min(t_end - t0);
        let mut h = match opts.h0 {
            Some(h) => h.min(h_max),
            None => initial_step(p, t0, x0, &self.k[0], 5, h_max, &opts, &mut stats)?,
        };
        let (mut t, mut err_old, mut rejected_last) = (t0, 1e-4_f64, false);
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
            self.stages(p, t, h, &mut stats)?;
            let (err, worst) = error_norm(&self.err, &self.y, &self.y_new, &opts);
            if opts.fixed || err <= 1.0 {
                // Accept: build the continuous extension before k[0] is overwritten.
                let t_new = if last { t_end } else { t + h };
                let dense = self.dense_coefficients(h);
                let (y_old_t, hh) = (t, h);
                let eval_dense = |s: f64, out: &mut [f64]| {
                    let th = (s - y_old_t) / hh;
                    let th1 = 1.0 - th;
                    for i in 0..out.len() {
                        out[i] = dense[0][i]
                            + th * (dense[1][i] + th1 * (dense[2][i] + th * (dense[3][i] + th1 * dense[4][i])));
                    }
                };
                if let Some(i) = super::first_non_finite(&self.y_new) {
                    return Err(IntegrateError::NonFinite { t: t_new, coord: p.state_name(i) });
                }
                stats.steps += 1;
                let stop = tracker.step(t, t_new, &self.y_new, &eval_dense);
                std::mem::swap(&mut self.y, &mut self.y_new);
                self.k.swap(0, 6);
                t = t_new;
                if stop || last {
                    break;
                }
                if !opts.fixed {
                    let mut fac = err.max(1e-16).powf(ALPHA) / err_old.powf(BETA) / SAFETY;
                    fac = fac.clamp(1.0 / GROW, 1.0 / SHRINK);
                    let mut h_new = (h / fac).min(h_max);
                    if rejected_last {
                        h_new = h_new.min(h);
                    }
                    err_old = err.max(1e-4);
                    h = h_new;
                }
                rejected_last = false;
            } else {
                stats.rejected += 1;
                rejected_last = true;
                let fac = (err.powf(ALPHA) / SAFETY).min(1.0 / SHRINK);
                // A NaN error (overflow inside the stages) shrinks by the largest factor.
                h /= if fac.is_finite() { fac } else { 1.0 / SHRINK };
                if h < h_floor(t) {
                    return Err(IntegrateError::StepSizeUnderflow { t, h, coord: p.state_name(worst) });
                }
            }
        }
        let mut sol = tracker.sol;
        sol.stats = stats;
        Ok(sol)
    }

    /// Stages 2..7 from `k[0] = f(t, y)`; writes the 5th-order `y_new` and the error `err`.
    fn stages<P: Problem + ?Sized>(
        &mut self,
        p: &mut P,
        t: f64,
        h: f64,
        stats: &mut super::Stats,
    ) -> Result<(), IntegrateError> {
        let n = self.y.len();
        let (y, w) = (&self.y, &mut self.y_new);
        let k = &mut self.k;
        for i in 0..n {
            w[i] = y[i] + h * A21 * k[0][i];
        }
        let (k0, rest) = k.split_at_mut(1);
        eval(p, t + C2 * h, w, &mut rest[0], stats)?;
        for i in 0..n {
            w[i] = y[i] + h * (A31 * k0[0][i] + A32 * rest[0][i]);
        }
        eval(p, t + C3 * h, w, &mut rest[1], stats)?;
        for i in 0..n {
            w[i] = y[i] + h * (A41 * k0[0][i] + A42 * rest[0][i] + A43 * rest[1][i]);
        }
        eval(p, t + C4 * h, w, &mut rest[2], stats)?;
        for i in 0..n {
            w[i] = y[i] + h * (A51 * k0[0][i] + A52 * rest[0][i] + A53 * rest[1][i] + A54 * rest[2][i]);
        }
        eval(p, t + C5 * h, w, &mut rest[3], stats)?;
        for i in 0..n {
            w[i] =
                y[i] + h * (A61 * k0[0][i] + A62 * rest[0][i] + A63 * rest[1][i] + A64 * rest[2][i] + A65 * rest[3][i]);
        }
        eval(p, t + h, w, &mut rest[4], stats)?;
        for i in 0..n {
            w[i] =
                y[i] + h * (A71 * k0[0][i] + A73 * rest[1][i] + A74 * rest[2][i] + A75 * rest[3][i] + A76 * rest[4][i]);
        }
        eval(p, t + h, w, &mut rest[5], stats)?;
        for i in 0..n {
            self.err[i] = h
                * (E1 * k0[0][i]
                    + E3 * rest[1][i]
                    + E4 * rest[2][i]
                    + E5 * rest[3][i]
                    + E6 * rest[4][i]
                    + E7 * rest[5][i]);
        }
        Ok(())
    }

    /// Hairer's `CONTD5` coefficients r1..r5 of the step just computed:
    /// `x(t + θh) = r1 + θ (r2 + (1−θ)(r3 + θ (r4 + (1−θ) r5)))`.
    fn dense_coefficients(&self, h: f64) -> [Vec<f64>; 5] {
        let n = self.y.len();
        let k = &self.k;
        let mut r: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; n]);
        for i in 0..n {
            let dy = self.y_new[i] - self.y[i];
            let bspl = h * k[0][i] - dy;
            r[0][i] = self.y[i];
            r[1][i] = dy;
            r[2][i] = bspl;
            r[3][i] = dy - h * k[6][i] - bspl;
            r[4][i] = h * (D1 * k[0][i] + D3 * k[2][i] + D4 * k[3][i] + D5 * k[4][i] + D6 * k[5][i] + D7 * k[6][i]);
        }
        r
    }
}
