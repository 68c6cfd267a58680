//! Event location on dense output, for every method that has one.
//!
//! After each accepted step the sign of every event function `g_i(t, y)` is compared
//! at the step's end and, for long steps, at interior points of the dense output.
//! A sign change in the requested direction is bracketed and refined with the
//! Illinois variant of regula falsi until the bracket is a few ulps of `t` wide; the
//! reported time is the bracket's far end, so the state there lies on the new side
//! of the surface (or on it). Of several roots in one step the earliest is taken,
//! and roots within the time tolerance of it fire together.
//!
//! No re-firing: at a (re)start, an event function that is exactly zero has no sign
//! and cannot fire until it has taken one; a crossing located within the time
//! tolerance of the restart point is taken as the event that caused the restart
//! and is not reported again. A Zeno guard stops runs whose events pile up.

use crate::error::{Result, SolverError};
use crate::stepper::Stepper;

/// Which sign changes of an event function count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From negative to non-negative.
    Rising,
    /// From positive to non-positive.
    Falling,
    /// Either.
    Both,
}

/// A set of event functions `g_i(t, y)`, `i < len()`.
pub trait EventSet {
    /// Number of event functions.
    fn event_count(&self) -> usize;
    /// `g[i] = g_i(t, y)`.
    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]);
    /// Direction of event `i`.
    fn direction(&self, i: usize) -> Direction {
        let _ = i;
        Direction::Both
    }
    /// The contact event `i` belongs to (`HybridSystem::contact_count`): the Zeno
    /// guard counts each contact's events apart, so that many contacts switching in
    /// quick succession (an avalanche through a chain) is not mistaken for one
    /// contact chattering.
    fn event_contact(&self, i: usize) -> usize {
        let _ = i;
        0
    }
}

/// Tuning of the event locator.
#[derive(Debug, Clone, PartialEq)]
pub struct EventOptions {
    /// Points per step at which signs are compared (1 = step ends only); more points
    /// find pairs of roots inside one long step.
    pub samples_per_step: usize,
    /// Iteration limit of the root refinement.
    pub max_iterations: usize,
    /// Zeno guard: this many events of one contact ...
    pub zeno_count: usize,
    /// ... within this relative time window (times `max(1, |t|)`) end the run.
    pub zeno_window: f64,
}

impl Default for EventOptions {
    fn default() -> Self {
        Self { samples_per_step: 4, max_iterations: 200, zeno_count: 32, zeno_window: 1e-7 }
    }
}

/// A located event.
#[derive(Debug, Clone, PartialEq)]
pub struct Root {
    /// Event time.
    pub t: f64,
    /// Indices of the event functions that fired together, ascending.
    pub fired: Vec<usize>,
    /// The state at `t` (from the dense output).
    pub y: Vec<f64>,
}

/// Bookkeeping between steps: signs at the last checked point and recent event times.
#[derive(Debug, Clone)]
pub struct EventLocator {
    opts: EventOptions,
    t_lo: f64,
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    g_tmp: Vec<f64>,
    y_tmp: Vec<f64>,
    restart_t: f64,
    /// Recent event times per contact (`(contact, times)`, few contacts switch often).
    recent: Vec<(usize, Vec<f64>)>,
    evaluations: usize,
}

/// The buffer a method lends to [`OdeProblem::crossing_in_step`](crate::OdeProblem::crossing_in_step),
/// reused over a run, with the number of guard-set evaluations made into it (added to
/// the run's `event_evals`, so that the count stays honest).
#[derive(Debug, Default, Clone)]
pub struct GuardScratch {
    values: Vec<f64>,
    evaluations: usize,
}

impl GuardScratch {
    /// Evaluations of a guard set made into this buffer so far.
    #[must_use]
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }
}

/// The earliest secant estimate in `(t0, t1)` of a crossing of one of `set`'s
/// functions (in its direction) between `(t0, y0)` and `(t1, y1)`: the body of
/// [`OdeProblem::crossing_in_step`](crate::OdeProblem::crossing_in_step) for a hybrid
/// system. A function that is zero at `t0` (the switch just made) does not count.
/// Evaluates the set twice into `scratch`.
pub fn secant_crossing<E: EventSet + ?Sized>(
    set: &E,
    t0: f64,
    y0: &[f64],
    t1: f64,
    y1: &[f64],
    scratch: &mut GuardScratch,
) -> Option<f64> {
    let m = set.event_count();
    if m == 0 {
        return None;
    }
    scratch.evaluations += 2;
    scratch.values.resize(2 * m, 0.0);
    let (g0, g1) = scratch.values.split_at_mut(m);
    set.eval_events(t0, y0, g0);
    set.eval_events(t1, y1, g1);
    let mut first: Option<f64> = None;
    for i in 0..m {
        let (a, b) = (g0[i], g1[i]);
        if a != 0.0 && a.is_finite() && b.is_finite() && crosses(set.direction(i), a, b) {
            let t = t0 + (t1 - t0) * (a / (a - b));
            first = Some(first.map_or(t, |f| f.min(t)));
        }
    }
    first.filter(|&t| t > t0 && t < t1)
}

/// Time tolerance at `t`: a few units in the last place.
fn time_tol(t: f64) -> f64 {
    4.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE)
}

/// Whether the values `a` then `b` of a function are a sign change in direction `dir`.
pub(crate) fn crosses(dir: Direction, a: f64, b: f64) -> bool {
    match dir {
        Direction::Rising => a < 0.0 && b >= 0.0,
        Direction::Falling => a > 0.0 && b <= 0.0,
        Direction::Both => (a < 0.0 && b >= 0.0) || (a > 0.0 && b <= 0.0),
    }
}

impl EventLocator {
    /// A locator for `event_count` functions on states of dimension `dim`.
    ///
    /// # Errors
    /// Invalid options.
    pub fn new(event_count: usize, dim: usize, opts: EventOptions) -> Result<Self> {
        if opts.samples_per_step == 0 || opts.max_iterations == 0 || opts.zeno_count < 2 {
            return Err(SolverError::InvalidOption(
                "event options: samples_per_step, max_iterations >= 1 and zeno_count >= 2".into(),
            ));
        }
        if !(opts.zeno_window.is_finite() && opts.zeno_window >= 0.0) {
            return Err(SolverError::InvalidOption(format!("zeno_window must be >= 0, got {}", opts.zeno_window)));
        }
        Ok(Self {
            opts,
            t_lo: 0.0,
            g_lo: vec![0.0; event_count],
            g_hi: vec![0.0; event_count],
            g_tmp: vec![0.0; event_count],
            y_tmp: vec![0.0; dim],
            restart_t: f64::NAN,
            recent: Vec::new(),
            evaluations: 0,
        })
    }

    /// Evaluations of the event functions so far (each evaluates the whole set;
    /// CVODE's `nge`).
    #[must_use]
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Records the signs at a (re)start point `(t, y)`.
    pub fn start<E: EventSet + ?Sized>(&mut self, events: &E, t: f64, y: &[f64]) {
        self.resize(events.event_count());
        events.eval_events(t, y, &mut self.g_lo);
        self.evaluations += 1;
        self.t_lo = t;
        self.restart_t = t;
    }

    fn resize(&mut self, m: usize) {
        self.g_lo.resize(m, 0.0);
        self.g_hi.resize(m, 0.0);
        self.g_tmp.resize(m, 0.0);
    }

    /// Checks the last accepted step of `stepper`; returns the earliest event in it,
    /// if any. Afterwards the locator's reference point is the step's end (or the event).
    ///
    /// # Errors
    /// [`SolverError::NoDenseOutput`] for methods without dense output (when a root
    /// needs locating), interpolation errors, or [`SolverError::Zeno`].
    pub fn check<S: Stepper + ?Sized, E: EventSet + ?Sized>(
        &mut self,
        stepper: &S,
        events: &E,
    ) -> Result<Option<Root>> {
        let m = events.event_count();
        if m == 0 {
            return Ok(None);
        }
        let (t0, t1) = (self.t_lo.max(stepper.t_prev()), stepper.t());
        let pieces = self.opts.samples_per_step;
        let mut ta = t0;
        for p in 1..=pieces {
            let tb = if p == pieces { t1 } else { t0 + (t1 - t0) * p as f64 / pieces as f64 };
            if tb <= ta {
                continue;
            }
            self.eval_at(stepper, events, tb, true)?;
            if let Some(root) = self.first_root(stepper, events, ta, tb)? {
                for k in 0..root.fired.len() {
                    let contact = events.event_contact(root.fired[k]);
                    if root.fired[..k].iter().all(|&i| events.event_contact(i) != contact) {
                        self.note_event(contact, root.t)?;
                    }
                }
                return Ok(Some(root));
            }
            // Values that were zero (no sign) take the sign seen now.
            std::mem::swap(&mut self.g_lo, &mut self.g_hi);
            ta = tb;
        }
        self.t_lo = t1;
        Ok(None)
    }

    /// Writes `g` at `t` into `g_hi` (`into_hi`) or `g_tmp`.
    fn eval_at<S: Stepper + ?Sized, E: EventSet + ?Sized>(
        &mut self,
        stepper: &S,
        events: &E,
        t: f64,
        into_hi: bool,
    ) -> Result<()> {
        let g = if into_hi { &mut self.g_hi } else { &mut self.g_tmp };
        self.evaluations += 1;
        if t == stepper.t() {
            events.eval_events(t, stepper.y(), g);
        } else {
            if !stepper.has_dense_output() {
                return Err(SolverError::NoDenseOutput(stepper.method_name()));
            }
            stepper.interpolate(t, &mut self.y_tmp)?;
            events.eval_events(t, &self.y_tmp, g);
        }
        Ok(())
    }

    /// The earliest root in `(ta, tb]` given `g_lo` at `ta` and `g_hi` at `tb`.
    fn first_root<S: Stepper + ?Sized, E: EventSet + ?Sized>(
        &mut self,
        stepper: &S,
        events: &E,
        ta: f64,
        tb: f64,
    ) -> Result<Option<Root>> {
        let m = self.g_lo.len();
        let mut best: Option<f64> = None;
        let mut found = Vec::new();
        for i in 0..m {
            if !crosses(events.direction(i), self.g_lo[i], self.g_hi[i]) {
                continue;
            }
            let r = self.refine(stepper, events, i, ta, tb)?;
            if self.restart_t.is_finite() && r - self.restart_t <= time_tol(self.restart_t) * 4.0 {
                // The crossing is the one that caused the restart: already handled.
                continue;
            }
            found.push((i, r));
            best = Some(best.map_or(r, |b: f64| b.min(r)));
        }
        let Some(t_ev) = best else {
            return Ok(None);
        };
        let tol = time_tol(t_ev) * 4.0;
        let fired: Vec<usize> = found.iter().filter(|(_, r)| *r - t_ev <= tol).map(|(i, _)| *i).collect();
        let mut y = vec![0.0; stepper.y().len()];
        if t_ev == stepper.t() {
            y.copy_from_slice(stepper.y());
        } else {
            stepper.interpolate(t_ev, &mut y)?;
        }
        // A later check of the same step (non-terminal events) resumes from the event.
        self.t_lo = t_ev;
        events.eval_events(t_ev, &y, &mut self.g_lo);
        self.evaluations += 1;
        Ok(Some(Root { t: t_ev, fired, y }))
    }

    /// Illinois refinement of event `i` on `[ta, tb]`; returns the far end of the final bracket.
    fn refine<S: Stepper + ?Sized, E: EventSet + ?Sized>(
        &mut self,
        stepper: &S,
        events: &E,
        i: usize,
        ta: f64,
        tb: f64,
    ) -> Result<f64> {
        let bracket = Bracket { dir: events.direction(i), a: ta, b: tb, ga: self.g_lo[i], gb: self.g_hi[i] };
        bracket.refine(self.opts.max_iterations, |t| {
            self.eval_at(stepper, events, t, false)?;
            Ok(self.g_tmp[i])
        })
    }

    fn note_event(&mut self, contact: usize, t: f64) -> Result<()> {
        let k = match self.recent.iter().position(|(c, _)| *c == contact) {
            Some(k) => k,
            None => {
                self.recent.push((contact, Vec::new()));
                self.recent.len() - 1
            }
        };
        let recent = &mut self.recent[k].1;
        recent.push(t);
        let n = self.opts.zeno_count;
        if recent.len() > n {
            recent.remove(0);
        }
        if recent.len() == n {
            let window = recent[n - 1] - recent[0];
            if window <= self.opts.zeno_window * t.abs().max(1.0) {
                return Err(SolverError::Zeno { t, count: n, window });
            }
        }
        Ok(())
    }
}

/// A sign change of a function in direction `dir` between `a` (value `ga`) and `b`
/// (value `gb`), shared by the event locator and the monitors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bracket {
    pub dir: Direction,
    pub a: f64,
    pub b: f64,
    pub ga: f64,
    pub gb: f64,
}

impl Bracket {
    /// Illinois regula falsi (bisection when an iterate would leave the bracket) with
    /// at most `max_iterations` evaluations of `g`, until the bracket is a few ulps of
    /// `t` wide. Returns its far end, where `g` is on the new side of zero (or on it).
    pub fn refine(self, max_iterations: usize, mut g: impl FnMut(f64) -> Result<f64>) -> Result<f64> {
        let Bracket { dir, mut a, mut b, mut ga, mut gb } = self;
        let mut side = 0i8;
        for _ in 0..max_iterations {
            if b - a <= time_tol(b) {
                break;
            }
            let mut t = b - gb * (b - a) / (gb - ga);
            // Keep the iterate strictly inside; fall back to bisection.
            if !(t > a && t < b) {
                t = 0.5 * (a + b);
            }
            let gt = g(t)?;
            if crosses(dir, ga, gt) || (gt == 0.0 && ga != 0.0) {
                b = t;
                gb = gt;
                if side == -1 {
                    ga *= 0.5;
                }
                side = -1;
            } else {
                a = t;
                ga = gt;
                if side == 1 {
                    gb *= 0.5;
                }
                side = 1;
            }
        }
        Ok(b)
    }
}

impl<E: EventSet + ?Sized> EventSet for Box<E> {
    fn event_count(&self) -> usize {
        (**self).event_count()
    }
    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        (**self).eval_events(t, y, g);
    }
    fn direction(&self, i: usize) -> Direction {
        (**self).direction(i)
    }
    fn event_contact(&self, i: usize) -> usize {
        (**self).event_contact(i)
    }
}
