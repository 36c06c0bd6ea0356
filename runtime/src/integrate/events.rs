//! Event location and sampling on the dense output, shared by the methods.
//!
//! After each accepted step `[t0, t1]` every event function `g(t, x)` is evaluated at t1; a sign
//! change (in the requested direction) is located on the step's continuous extension by the
//! Illinois variant of regula falsi (Dahlquist & Björck, *Numerical Methods*, §6.2.2), which
//! keeps a bracket and converges superlinearly. Terminal events end the run at the earliest one.

use super::{IntegrateError, Output, Solution, Stats};

/// Which sign changes of g count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// g goes from negative to positive.
    Rising,
    /// g goes from positive to negative.
    Falling,
    Either,
}

/// An event function `g(t, x)`.
pub type EventFn<'a> = Box<dyn FnMut(f64, &[f64]) -> f64 + 'a>;

/// A scalar event function `g(t, x)` whose zeros are located.
pub struct Event<'a> {
    pub g: EventFn<'a>,
    pub direction: Direction,
    /// Stop the integration at the first such zero.
    pub terminal: bool,
}

impl std::fmt::Debug for Event<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Event")
            .field("direction", &self.direction)
            .field("terminal", &self.terminal)
            .finish_non_exhaustive()
    }
}

impl<'a> Event<'a> {
    pub fn new(g: impl FnMut(f64, &[f64]) -> f64 + 'a, direction: Direction, terminal: bool) -> Event<'a> {
        Event { g: Box::new(g), direction, terminal }
    }
}

/// A located zero of event `index`.
#[derive(Clone, Debug, PartialEq)]
pub struct EventHit {
    pub index: usize,
    pub t: f64,
    pub x: Vec<f64>,
}

/// What the methods report after each accepted step: stores samples and finds events.
pub(super) struct Tracker<'e, 'a> {
    output: Output,
    next_out: usize,
    events: &'e mut [Event<'a>],
    g_old: Vec<f64>,
    pub sol: Solution,
}

impl<'e, 'a> Tracker<'e, 'a> {
    pub fn new(output: Output, events: &'e mut [Event<'a>], t0: f64, x0: &[f64]) -> Result<Self, IntegrateError> {
        if let Output::Times(ts) = &output
            && (ts.iter().any(|t| !t.is_finite()) || ts.windows(2).any(|w| w[0] > w[1]))
        {
            return Err(IntegrateError::BadInput("output times must be finite and ascending".into()));
        }
        let g_old = events.iter_mut().map(|e| (e.g)(t0, x0)).collect();
        let mut sol = Solution {
            t: vec![],
            x: vec![],
            events: vec![],
            t_final: t0,
            x_final: x0.to_vec(),
            stats: Stats::default(),
        };
        let mut next_out = 0;
        match &output {
            Output::Steps => {
                sol.t.push(t0);
                sol.x.push(x0.to_vec());
            }
            Output::Times(ts) => {
                while next_out < ts.len() && ts[next_out] <= t0 {
                    if ts[next_out] == t0 {
                        sol.t.push(t0);
                        sol.x.push(x0.to_vec());
                    }
                    next_out += 1;
                }
            }
        }
        Ok(Tracker { output, next_out, events, g_old, sol })
    }

    /// Handles the accepted step `[t0, t1]` with continuous extension `dense(t, out)`.
    /// Returns `true` when a terminal event ended the run (then `sol.t_final`/`x_final` hold it).
    pub fn step(&mut self, t0: f64, t1: f64, x1: &[f64], dense: &dyn Fn(f64, &mut [f64])) -> bool {
        let n = x1.len();
        let mut hits: Vec<EventHit> = vec![];
        let mut stop: Option<f64> = None;
        let mut buf = vec![0.0; n];
        for (k, ev) in self.events.iter_mut().enumerate() {
            let (ga, gb) = (self.g_old[k], (ev.g)(t1, x1));
            self.g_old[k] = gb;
            let crossed = match ev.direction {
                Direction::Rising => ga < 0.0 && gb >= 0.0,
                Direction::Falling => ga > 0.0 && gb <= 0.0,
                Direction::Either => (ga < 0.0 && gb >= 0.0) || (ga > 0.0 && gb <= 0.0),
            };
            if !crossed {
                continue;
            }
            let mut g = |t: f64| {
                dense(t, &mut buf);
                (ev.g)(t, &buf)
            };
            let t = illinois(&mut g, t0, ga, t1, gb);
            dense(t, &mut buf);
            if ev.terminal {
                stop = Some(stop.map_or(t, |s: f64| s.min(t)));
            }
            hits.push(EventHit { index: k, t, x: buf.clone() });
        }
        let t_end = stop.unwrap_or(t1);
        hits.retain(|h| h.t <= t_end);
        hits.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.index.cmp(&b.index)));
        match &self.output {
            Output::Steps => {
                if stop.is_none() {
                    self.sol.t.push(t1);
                    self.sol.x.push(x1.to_vec());
                }
            }
            Output::Times(ts) => {
                while self.next_out < ts.len() && ts[self.next_out] <= t_end {
                    let t = ts[self.next_out];
                    let mut x = vec![0.0; n];
                    if t == t1 {
                        x.copy_from_slice(x1)
                    } else {
                        dense(t, &mut x)
                    }
                    self.sol.t.push(t);
                    self.sol.x.push(x);
                    self.next_out += 1;
                }
            }
        }
        self.sol.events.extend(hits);
        self.sol.t_final = t_end;
        if let Some(t) = stop {
            dense(t, &mut self.sol.x_final);
            if let Output::Steps = self.output {
                self.sol.t.push(t);
                self.sol.x.push(self.sol.x_final.clone());
            }
            true
        } else {
            self.sol.x_final.copy_from_slice(x1);
            false
        }
    }
}

/// A zero of g in `[a, b]` with `g(a) = ga`, `g(b) = gb` of opposite signs (or gb = 0), by the
/// Illinois method: regula falsi that halves the retained end's value when one end stays
/// twice, which restores superlinear convergence. Stops when the bracket is a few ulps wide.
fn illinois(g: &mut dyn FnMut(f64) -> f64, mut a: f64, mut ga: f64, mut b: f64, mut gb: f64) -> f64 {
    if gb == 0.0 {
        return b;
    }
    let mut side = 0;
    for _ in 0..200 {
        let tol = 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0);
        if (b - a).abs() <= tol {
            break;
        }
        let mut c = (a * gb - b * ga) / (gb - ga);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let gc = g(c);
        if gc == 0.0 {
            return c;
        }
        if (gc > 0.0) == (gb > 0.0) {
            (b, gb) = (c, gc);
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            (a, ga) = (c, gc);
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    // The end nearer the zero by value.
    if ga.abs() < gb.abs() { a } else { b }
}
