//! One call for the common case: a method, an end time, tolerances → a [`Solution`]
//! with the final state, the requested output (every step, given times, uniform
//! samples or a continuous dense output), the located events and the work counters.
//!
//! [`Ivp::solve`] takes the method by its registered name; [`solve_stepper`] runs
//! any already-built [`Stepper`] (a method chosen by type, with its own options).
//! Both are written once over the [`Stepper`] trait and the event locator, so every
//! method gets the same output and events.
//!
//! ```
//! use stickslip_solvers::{Direction, Event, OdeBuilder, Output, SolveOptions};
//! // A ball thrown up at 10 m/s: y = (height, velocity); stop when it lands.
//! let ivp = OdeBuilder::new()
//!     .init(0.0, [0.0, 10.0])
//!     .rhs(|_t, y, dy| {
//!         dy[0] = y[1];
//!         dy[1] = -9.81;
//!     })
//!     .autonomous()
//!     .build()
//!     .unwrap();
//! let opts = SolveOptions::new(1e-8, 1e-10)
//!     .output(Output::Dense)
//!     .event(Event::new(|_t, y| y[0]).direction(Direction::Falling).terminal());
//! let sol = ivp.solve("dopri5", 10.0, &opts).unwrap();
//! // Lands at t = 2 v0 / g; the apex is at t = v0 / g, height v0² / (2 g).
//! assert!(sol.terminated);
//! assert!((sol.t_final - 20.0 / 9.81).abs() < 1e-9);
//! let mut y = [0.0; 2];
//! sol.dense.as_ref().unwrap().eval(10.0 / 9.81, &mut y).unwrap();
//! assert!((y[0] - 100.0 / (2.0 * 9.81)).abs() < 1e-8);
//! ```

use crate::builder::Ivp;
use crate::error::{Result, SolverError};
use crate::events::{Direction, EventLocator, EventOptions, EventSet, Root};
use crate::integrate::{sample_times, Trajectory};
use crate::methods::registry;
use crate::options::{validate_interval, Options};
use crate::problem::OdeProblem;
use crate::stats::Stats;
use crate::stepper::Stepper;

/// Which states a [`Solution`] keeps besides the final one.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Output {
    /// Only the final state.
    #[default]
    Final,
    /// The initial state and the end of every accepted step.
    Steps,
    /// The states at these non-decreasing times (those after a terminal event are
    /// not reached and not reported).
    Times(Vec<f64>),
    /// This many equally spaced states from `t0` to `t_end` inclusive (at least 2).
    Uniform(usize),
    /// A continuous solution on `[t0, t_final]` ([`DenseOutput`]), built from the
    /// method's own dense output.
    Dense,
}

/// A boxed event function `g(t, y)`.
type EventFn = Box<dyn Fn(f64, &[f64]) -> f64>;

/// An event function `g(t, y)` whose sign changes are located on the dense output.
pub struct Event {
    g: EventFn,
    direction: Direction,
    terminal: bool,
}

impl std::fmt::Debug for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Event").field("direction", &self.direction).field("terminal", &self.terminal).finish()
    }
}

impl Event {
    /// An event at the zeros of `g`, in either direction, that does not stop the run.
    #[must_use]
    pub fn new(g: impl Fn(f64, &[f64]) -> f64 + 'static) -> Self {
        Self { g: Box::new(g), direction: Direction::Both, terminal: false }
    }

    /// Only sign changes in `direction` count.
    #[must_use]
    pub fn direction(mut self, direction: Direction) -> Self {
        self.direction = direction;
        self
    }

    /// The run ends at this event.
    #[must_use]
    pub fn terminal(mut self) -> Self {
        self.terminal = true;
        self
    }
}

/// The events of a solve as an [`EventSet`].
struct Events<'a>(&'a [Event]);

impl EventSet for Events<'_> {
    fn event_count(&self) -> usize {
        self.0.len()
    }
    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        for (gi, e) in g.iter_mut().zip(self.0) {
            *gi = (e.g)(t, y);
        }
    }
    fn direction(&self, i: usize) -> Direction {
        self.0[i].direction
    }
}

/// Tolerances, limits, output and events of a solve.
#[derive(Debug)]
#[must_use]
pub struct SolveOptions {
    /// Tolerances and limits, passed to the method.
    pub options: Options,
    /// What to keep besides the final state.
    pub output: Output,
    /// Event functions, located on the dense output.
    pub events: Vec<Event>,
    /// Event-location settings.
    pub event_options: EventOptions,
}

impl SolveOptions {
    /// Scalar tolerances, default limits, final state only, no events.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self::from_options(Options::new(rtol, atol))
    }

    /// Full method options (per-component atol, step limits, method keys).
    pub fn from_options(options: Options) -> Self {
        Self { options, output: Output::Final, events: Vec::new(), event_options: EventOptions::default() }
    }

    /// Sets the output.
    pub fn output(mut self, output: Output) -> Self {
        self.output = output;
        self
    }

    /// Adds an event.
    pub fn event(mut self, event: Event) -> Self {
        self.events.push(event);
        self
    }
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The method's registered name.
    pub method: &'static str,
    /// The states asked for by [`Output`] (empty for [`Output::Final`] and [`Output::Dense`]).
    pub output: Trajectory,
    /// The continuous solution, for [`Output::Dense`].
    pub dense: Option<DenseOutput>,
    /// Time reached: `t_end`, or the time of a terminal event.
    pub t_final: f64,
    /// State at `t_final`.
    pub y_final: Vec<f64>,
    /// Every located event in time order; `fired` indexes the events as they were added.
    pub events: Vec<Root>,
    /// Whether a terminal event ended the run.
    pub terminated: bool,
    /// Work counters of the method.
    pub stats: Stats,
    /// Evaluations of the event functions (each evaluates all of them).
    pub event_evals: usize,
}

impl Solution {
    /// State at `t_final`.
    #[must_use]
    pub fn y_final(&self) -> &[f64] {
        &self.y_final
    }
}

/// A continuous solution: on each accepted step the method's dense output is sampled
/// at Chebyshev points, as many as its polynomial degree plus one, and evaluated by
/// barycentric interpolation. The methods' continuous extensions are polynomials
/// of at most that degree in `t` on each step, so this reproduces them to rounding,
/// for every method alike, without keeping a method's internal state per step.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseOutput {
    dim: usize,
    /// Interpolation points per step.
    nodes: usize,
    /// Step boundaries, increasing: step `k` is `[breaks[k], breaks[k+1]]`.
    breaks: Vec<f64>,
    /// For step `k`, node `j`, component `i`: `values[(k * nodes + j) * dim + i]`.
    values: Vec<f64>,
}

impl DenseOutput {
    fn new(dim: usize, degree: usize, t0: f64) -> Self {
        Self { dim, nodes: degree + 1, breaks: vec![t0], values: Vec::new() }
    }

    /// Position of node `j` on `[0, 1]` (Chebyshev points of the second kind, from 0).
    fn node(&self, j: usize) -> f64 {
        let m = (self.nodes - 1) as f64;
        0.5 * (1.0 - (std::f64::consts::PI * j as f64 / m).cos())
    }

    /// Samples the stepper's last step on `[breaks.last(), t_hi]`.
    fn push_step<S: Stepper + ?Sized>(&mut self, stepper: &S, t_hi: f64) -> Result<()> {
        let t_lo = *self.breaks.last().expect("breaks start with t0");
        if t_hi <= t_lo {
            return Ok(());
        }
        let start = self.values.len();
        self.values.resize(start + self.nodes * self.dim, 0.0);
        for j in 0..self.nodes {
            let t = if j + 1 == self.nodes { t_hi } else { t_lo + (t_hi - t_lo) * self.node(j) };
            let out = &mut self.values[start + j * self.dim..start + (j + 1) * self.dim];
            if t == stepper.t() {
                out.copy_from_slice(stepper.y());
            } else {
                stepper.interpolate(t, out)?;
            }
        }
        self.breaks.push(t_hi);
        Ok(())
    }

    /// The interval covered.
    #[must_use]
    pub fn span(&self) -> (f64, f64) {
        (self.breaks[0], *self.breaks.last().expect("breaks start with t0"))
    }

    /// The solution at `t`.
    ///
    /// # Errors
    /// [`SolverError::OutsideStep`] for `t` outside [`span`](Self::span), or an
    /// output of the wrong length ([`SolverError::InvalidOption`]).
    pub fn eval(&self, t: f64, out: &mut [f64]) -> Result<()> {
        let (t_lo, t_hi) = self.span();
        if !(t >= t_lo && t <= t_hi) {
            return Err(SolverError::OutsideStep { t, t_lo, t_hi });
        }
        if out.len() != self.dim {
            return Err(SolverError::InvalidOption(format!(
                "dense output of dimension {} written into {} values",
                self.dim,
                out.len()
            )));
        }
        if self.breaks.len() == 1 {
            return Err(SolverError::OutsideStep { t, t_lo, t_hi });
        }
        let k = (self.breaks.partition_point(|&b| b <= t) - 1).min(self.breaks.len() - 2);
        let (a, b) = (self.breaks[k], self.breaks[k + 1]);
        let x = (t - a) / (b - a);
        let values = |j: usize| {
            let s = (k * self.nodes + j) * self.dim;
            &self.values[s..s + self.dim]
        };
        // Barycentric formula of the second kind; weights (-1)^j, halved at the ends.
        let m = self.nodes - 1;
        if let Some(j) = (0..=m).find(|&j| x == self.node(j)) {
            out.copy_from_slice(values(j));
            return Ok(());
        }
        out.fill(0.0);
        let mut denominator = 0.0;
        for j in 0..=m {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            let w = if j == 0 || j == m { 0.5 * sign } else { sign } / (x - self.node(j));
            denominator += w;
            for (o, &v) in out.iter_mut().zip(values(j)) {
                *o += w * v;
            }
        }
        for o in out.iter_mut() {
            *o /= denominator;
        }
        Ok(())
    }
}

impl<P: OdeProblem + Clone + 'static> Ivp<P> {
    /// Solves with the registered method `method` from `t0` to `t_end`.
    ///
    /// # Errors
    /// An unknown method, invalid options or interval, a method that cannot take
    /// the problem (a DAE for an explicit method), or the method's failure with the
    /// time it reached.
    pub fn solve(&self, method: &str, t_end: f64, opts: &SolveOptions) -> Result<Solution> {
        validate_interval(self.t0(), t_end)?;
        opts.options.validate_for_state(self.y0())?;
        let info = registry::method_info(method)?;
        if !info.dae && self.problem().algebraic_components().iter().any(|&a| a) {
            return Err(SolverError::InvalidProblem(format!(
                "method '{method}' cannot take a singular mass matrix (an index-1 DAE); use a stiff method such as rodas5p, radau5 or bdf"
            )));
        }
        let mut stepper = registry::build(method, self.problem().clone(), self.t0(), self.y0(), opts.options.clone())?;
        solve_stepper(&mut stepper, t_end, opts)
    }
}

/// Runs an already-built stepper from its current point to `t_end` with the output
/// and events of `opts` (its `options` were given to the stepper when it was built
/// and are not used here).
///
/// A method chosen by type rather than by name, on a problem borrowed rather than
/// cloned:
///
/// ```
/// use stickslip_solvers::methods::rosenbrock::{rodas5p::RODAS5P, Rosenbrock};
/// use stickslip_solvers::{solve_stepper, OdeBuilder, Options, Output, SolveOptions};
/// let ivp = OdeBuilder::new().init(0.0, [1.0]).rhs(|_t, y, dy| dy[0] = -y[0]).build().unwrap();
/// let opts = Options::new(1e-10, 1e-12);
/// let mut stepper = Rosenbrock::new(ivp.problem(), &RODAS5P, ivp.t0(), ivp.y0(), opts).unwrap();
/// let sol = solve_stepper(&mut stepper, 1.0, &SolveOptions::new(1e-10, 1e-12).output(Output::Steps)).unwrap();
/// assert!((sol.y_final()[0] - (-1.0f64).exp()).abs() < 1e-9);
/// assert_eq!(sol.output.len(), sol.stats.steps + 1);
/// ```
///
/// # Errors
/// An invalid interval or output times, events or [`Output::Dense`] with a method
/// that has no dense output, or the method's failure with the time it reached.
pub fn solve_stepper<S: Stepper + ?Sized>(stepper: &mut S, t_end: f64, opts: &SolveOptions) -> Result<Solution> {
    let t0 = stepper.t();
    validate_interval(t0, t_end)?;
    let dense_needed = !opts.events.is_empty() || opts.output == Output::Dense;
    if dense_needed && !stepper.has_dense_output() {
        return Err(SolverError::NoDenseOutput(stepper.method_name()));
    }
    let n = stepper.y().len();
    let times = match &opts.output {
        Output::Times(times) => {
            check_times(times, t0, t_end)?;
            times.clone()
        }
        Output::Uniform(samples) if *samples < 2 => {
            return Err(SolverError::InvalidOption(format!("need at least 2 uniform samples, got {samples}")));
        }
        Output::Uniform(samples) => sample_times(t0, t_end, *samples),
        _ => Vec::new(),
    };
    let mut output = Trajectory::new(n);
    let mut dense =
        (opts.output == Output::Dense).then(|| DenseOutput::new(n, stepper.order().max(stepper.dense_order()), t0));
    if opts.output == Output::Steps {
        output.push(t0, stepper.y());
    }
    let events = Events(&opts.events);
    let mut locator = EventLocator::new(opts.events.len(), n, opts.event_options.clone())?;
    locator.start(&events, t0, stepper.y());
    let mut roots = Vec::new();
    let mut next = 0;
    // Output times at t0 need no step.
    while next < times.len() && times[next] == t0 {
        output.push(t0, stepper.y());
        next += 1;
    }
    let interpolates = stepper.has_dense_output();
    let mut buf = vec![0.0; n];
    let mut end: Option<Root> = None;
    stepper.set_stop_time(Some(t_end));
    while end.is_none() && stepper.t() < t_end {
        if !interpolates {
            stepper.set_stop_time(Some(times.get(next).copied().unwrap_or(t_end)));
        }
        stepper.step()?;
        loop {
            let root = locator.check(&*stepper, &events)?;
            let t_hi = root.as_ref().map_or(stepper.t(), |r| r.t);
            while next < times.len() && times[next] <= t_hi {
                let t = times[next];
                if t == stepper.t() {
                    buf.copy_from_slice(stepper.y());
                } else {
                    stepper.interpolate(t, &mut buf)?;
                }
                output.push(t, &buf);
                next += 1;
            }
            let Some(root) = root else { break };
            let terminal = root.fired.iter().any(|&i| opts.events[i].terminal);
            roots.push(root.clone());
            if terminal {
                end = Some(root);
                break;
            }
        }
        let t_hi = end.as_ref().map_or(stepper.t(), |r| r.t);
        if let Some(d) = dense.as_mut() {
            d.push_step(&*stepper, t_hi)?;
        }
        if opts.output == Output::Steps {
            match &end {
                Some(r) => output.push(r.t, &r.y),
                None => output.push(stepper.t(), stepper.y()),
            }
        }
    }
    let (t_final, y_final) = match &end {
        Some(r) => (r.t, r.y.clone()),
        None => (stepper.t(), stepper.y().to_vec()),
    };
    Ok(Solution {
        method: stepper.method_name(),
        output,
        dense,
        t_final,
        y_final,
        events: roots,
        terminated: end.is_some(),
        stats: *stepper.stats(),
        event_evals: locator.evaluations() + stepper.stats().guard_evals,
    })
}

fn check_times(times: &[f64], t0: f64, t_end: f64) -> Result<()> {
    let mut prev = t0;
    for &t in times {
        if !t.is_finite() || t < prev || t > t_end {
            return Err(SolverError::InvalidOption(format!(
                "output times must be finite, non-decreasing and within [t0, t_end] = [{t0}, {t_end}] (got {t} after {prev})"
            )));
        }
        prev = t;
    }
    Ok(())
}
