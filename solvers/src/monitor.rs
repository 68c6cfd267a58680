//! Monitors: functions observed during a run without changing it.
//!
//! A [`Monitor`] offers two kinds of function of `(t, y)`, both evaluated on the
//! dense output of every accepted step (the piece of it up to an event, and in the
//! mode that holds there):
//! - *root functions* `g_i`, whose sign changes are bracketed and refined exactly as
//!   the event locator refines guards (Illinois, to a few ulps of `t`) and then only
//!   recorded — time, which function, state — never restarting the integrator. An
//!   extremum of a state component is the root of its derivative ([`Extrema`]), as
//!   a switch is the root of its guard, so extrema are located to the run's
//!   tolerance and independent of any output grid.
//! - *integrands* `q_j`, integrated over the run by Gauss–Legendre quadrature on
//!   each step piece ([`GAUSS_NODES`]): an energy account, a time average.
//!
//! The monitor is the caller's (it may keep scratch buffers: `&mut self`); the
//! locator's buffers are sized once at the start, so observing a step allocates
//! nothing except to append a located root to the [`MonitorLog`].

use crate::error::{Result, SolverError};
use crate::events::{crosses, Bracket, Direction, EventOptions};
use crate::integrate::Trajectory;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stepper::Stepper;

/// Functions of `(t, y)` observed during a run on problems of type `P` (the
/// problem is passed in, so that a function may use its RHS or its current mode).
/// Every method has a default: a monitor implements only what it observes. `()`
/// observes nothing.
pub trait Monitor<P: ?Sized> {
    /// Number of root functions.
    fn root_count(&self) -> usize {
        0
    }
    /// `g[i] = g_i(t, y)` for every root function.
    fn eval_roots(&mut self, problem: &P, t: f64, y: &[f64], g: &mut [f64]) {
        let _ = (problem, t, y, g);
    }
    /// Which sign changes of root function `i` count.
    fn root_direction(&self, i: usize) -> Direction {
        let _ = i;
        Direction::Both
    }
    /// Number of integrands.
    fn integrand_count(&self) -> usize {
        0
    }
    /// `q[j] = q_j(t, y)` for every integrand.
    fn eval_integrands(&mut self, problem: &P, t: f64, y: &[f64], q: &mut [f64]) {
        let _ = (problem, t, y, q);
    }
    /// Called once at the initial point of a run, after the problem chose its
    /// initial mode and projected the state onto it.
    fn begin(&mut self, problem: &P, t: f64, y: &[f64]) {
        let _ = (problem, t, y);
    }
}

impl<P: ?Sized> Monitor<P> for () {}

/// What the monitors recorded over a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MonitorLog {
    /// Time and state at every located root, in time order.
    pub roots: Trajectory,
    /// The root function of each entry of `roots`.
    pub which: Vec<usize>,
    /// `∫ q_j dt` over the run, one per integrand.
    pub integrals: Vec<f64>,
    /// Evaluations of the root functions (each evaluates all of them).
    pub root_evals: usize,
    /// Evaluations of the integrands (each evaluates all of them).
    pub integrand_evals: usize,
}

impl MonitorLog {
    /// Times and states of the roots of function `i`.
    pub fn roots_of(&self, i: usize) -> impl Iterator<Item = (f64, &[f64])> + '_ {
        (0..self.which.len()).filter(move |&k| self.which[k] == i).map(|k| (self.roots.t[k], self.roots.state(k)))
    }
}

/// Nodes (on `[-1, 1]`) and weights of the 5-point Gauss–Legendre rule, exact for
/// polynomials of degree 9: the product of two dense outputs of degree 4 (rodas5p,
/// dopri5), so a quadratic energy term is integrated exactly on such a step; a
/// smooth non-polynomial integrand (friction laws) with an error of order `h^10`,
/// far below the solver's local error. Abramowitz & Stegun, table 25.4.
pub const GAUSS_NODES: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Observes the steps of a run for one [`Monitor`]: the root functions' signs at the
/// last observed point, scratch buffers and the log.
#[derive(Debug, Clone)]
pub struct MonitorLocator {
    samples_per_step: usize,
    max_iterations: usize,
    t_lo: f64,
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    g_tmp: Vec<f64>,
    q: Vec<f64>,
    y_tmp: Vec<f64>,
    found: Vec<(f64, usize)>,
    log: MonitorLog,
}

impl MonitorLocator {
    /// A locator for a monitor with `m` root functions and `k` integrands on states
    /// of dimension `dim`; roots are bracketed on `events.samples_per_step` points per
    /// step and refined with at most `events.max_iterations` evaluations, as events are.
    ///
    /// # Errors
    /// Invalid event options.
    pub fn new(m: usize, k: usize, dim: usize, events: &EventOptions) -> Result<Self> {
        if events.samples_per_step == 0 || events.max_iterations == 0 {
            return Err(SolverError::InvalidOption("monitors: samples_per_step and max_iterations >= 1".into()));
        }
        Ok(Self {
            samples_per_step: events.samples_per_step,
            max_iterations: events.max_iterations,
            t_lo: f64::NAN,
            g_lo: vec![0.0; m],
            g_hi: vec![0.0; m],
            g_tmp: vec![0.0; m],
            q: vec![0.0; k],
            y_tmp: vec![0.0; dim],
            found: Vec::with_capacity(m),
            log: MonitorLog { roots: Trajectory::new(dim), integrals: vec![0.0; k], ..MonitorLog::default() },
        })
    }

    /// Starts observing at `(t, y)` (the run's start, or a restart after a switch,
    /// in the new mode). A root function exactly zero here has no sign and cannot
    /// report a root until it has taken one.
    pub fn start<P: ?Sized, M: Monitor<P> + ?Sized>(&mut self, monitor: &mut M, problem: &P, t: f64, y: &[f64]) {
        self.t_lo = t;
        if !self.g_lo.is_empty() {
            monitor.eval_roots(problem, t, y, &mut self.g_lo);
            self.log.root_evals += 1;
        }
    }

    /// Observes the last accepted step of `stepper` from the last observed point up
    /// to `t_hi` (the step's end, or an event inside it): integrates the integrands
    /// and records the roots there.
    ///
    /// # Errors
    /// Interpolation errors (a method without dense output, `t_hi` outside the step).
    pub fn observe<S, M>(&mut self, stepper: &S, monitor: &mut M, t_hi: f64) -> Result<()>
    where
        S: Stepper + ?Sized,
        M: Monitor<S::Problem> + ?Sized,
    {
        let t0 = self.t_lo.max(stepper.t_prev());
        self.t_lo = t_hi;
        if t_hi <= t0 {
            return Ok(());
        }
        self.integrate(stepper, monitor, t0, t_hi)?;
        if self.g_lo.is_empty() {
            return Ok(());
        }
        let pieces = self.samples_per_step;
        let mut ta = t0;
        for p in 1..=pieces {
            let tb = if p == pieces { t_hi } else { t0 + (t_hi - t0) * p as f64 / pieces as f64 };
            if tb <= ta {
                continue;
            }
            eval_roots_at(stepper, monitor, tb, &mut self.y_tmp, &mut self.g_hi)?;
            self.log.root_evals += 1;
            self.record_roots(stepper, monitor, ta, tb)?;
            std::mem::swap(&mut self.g_lo, &mut self.g_hi);
            ta = tb;
        }
        Ok(())
    }

    /// Gauss–Legendre quadrature of the integrands on `[a, b]` into the log.
    fn integrate<S, M>(&mut self, stepper: &S, monitor: &mut M, a: f64, b: f64) -> Result<()>
    where
        S: Stepper + ?Sized,
        M: Monitor<S::Problem> + ?Sized,
    {
        if self.q.is_empty() {
            return Ok(());
        }
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        for (x, w) in GAUSS_NODES {
            let t = mid + half * x;
            stepper.interpolate(t, &mut self.y_tmp)?;
            monitor.eval_integrands(stepper.problem(), t, &self.y_tmp, &mut self.q);
            self.log.integrand_evals += 1;
            for (acc, &qj) in self.log.integrals.iter_mut().zip(&self.q) {
                *acc += w * half * qj;
            }
        }
        Ok(())
    }

    /// Locates every root function's sign change between `ta` (`g_lo`) and `tb`
    /// (`g_hi`) and appends them to the log in time order.
    fn record_roots<S, M>(&mut self, stepper: &S, monitor: &mut M, ta: f64, tb: f64) -> Result<()>
    where
        S: Stepper + ?Sized,
        M: Monitor<S::Problem> + ?Sized,
    {
        self.found.clear();
        for i in 0..self.g_lo.len() {
            let dir = monitor.root_direction(i);
            if !crosses(dir, self.g_lo[i], self.g_hi[i]) {
                continue;
            }
            let bracket = Bracket { dir, a: ta, b: tb, ga: self.g_lo[i], gb: self.g_hi[i] };
            let (y_tmp, g_tmp) = (&mut self.y_tmp, &mut self.g_tmp);
            let mut evals = 0;
            let r = bracket.refine(self.max_iterations, |t| {
                evals += 1;
                eval_roots_at(stepper, monitor, t, y_tmp, g_tmp)?;
                Ok(g_tmp[i])
            })?;
            self.log.root_evals += evals;
            self.found.push((r, i));
        }
        self.found.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(r, i) in &self.found {
            state_at(stepper, r, &mut self.y_tmp)?;
            self.log.roots.push(r, &self.y_tmp);
            self.log.which.push(i);
        }
        Ok(())
    }

    /// The log so far.
    #[must_use]
    pub fn log(&self) -> &MonitorLog {
        &self.log
    }

    /// The log, ending the observation.
    #[must_use]
    pub fn into_log(self) -> MonitorLog {
        self.log
    }
}

/// The state at `t` in the last step: the step's end state exactly, else the dense output.
fn state_at<S: Stepper + ?Sized>(stepper: &S, t: f64, y: &mut [f64]) -> Result<()> {
    if t == stepper.t() {
        y.copy_from_slice(stepper.y());
        Ok(())
    } else {
        stepper.interpolate(t, y)
    }
}

fn eval_roots_at<S, M>(stepper: &S, monitor: &mut M, t: f64, y: &mut [f64], g: &mut [f64]) -> Result<()>
where
    S: Stepper + ?Sized,
    M: Monitor<S::Problem> + ?Sized,
{
    state_at(stepper, t, y)?;
    monitor.eval_roots(stepper.problem(), t, y, g);
    Ok(())
}

/// Extrema of chosen state components, as roots of their derivatives taken from the
/// right-hand side: root function `2k` is the derivative of `components[k]` falling
/// through zero (a maximum), `2k + 1` rising (a minimum). Where a component's row
/// of the mass matrix is `d e_i` (identity or diagonal, `d > 0`), its derivative is
/// `f_i / d`; other rows are refused.
#[derive(Debug, Clone)]
pub struct Extrema {
    components: Vec<usize>,
    scale: Vec<f64>,
    dy: Vec<f64>,
}

impl Extrema {
    /// Extrema of `components` of the solutions of `problem`.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] for a component out of range or whose
    /// derivative the RHS does not give (an algebraic or coupled mass row).
    pub fn new<P: OdeProblem + ?Sized>(problem: &P, components: &[usize]) -> Result<Self> {
        let n = problem.dim();
        let mass = problem.mass();
        let mut scale = Vec::with_capacity(components.len());
        for &i in components {
            let d = if i >= n {
                0.0
            } else {
                match mass {
                    MassMatrix::Identity => 1.0,
                    MassMatrix::Diagonal(d) => d[i],
                    MassMatrix::Dense(m) => {
                        if (0..n).all(|j| j == i || m[(i, j)] == 0.0) {
                            m[(i, i)]
                        } else {
                            0.0
                        }
                    }
                }
            };
            if !(d > 0.0 && d.is_finite()) {
                return Err(SolverError::InvalidOption(format!(
                    "extrema of component {i}: its derivative is not given by the right-hand side \
                     (out of range, algebraic, or a coupled mass-matrix row)"
                )));
            }
            scale.push(1.0 / d);
        }
        Ok(Self { components: components.to_vec(), scale, dy: vec![0.0; n] })
    }

    /// Number of observed components.
    #[must_use]
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// Whether no component is observed.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }
}

impl<P: OdeProblem + ?Sized> Monitor<P> for Extrema {
    fn root_count(&self) -> usize {
        2 * self.components.len()
    }
    fn eval_roots(&mut self, problem: &P, t: f64, y: &[f64], g: &mut [f64]) {
        problem.rhs(t, y, &mut self.dy);
        for (k, (&i, &s)) in self.components.iter().zip(&self.scale).enumerate() {
            let d = s * self.dy[i];
            g[2 * k] = d;
            g[2 * k + 1] = d;
        }
    }
    fn root_direction(&self, i: usize) -> Direction {
        if i % 2 == 0 {
            Direction::Falling
        } else {
            Direction::Rising
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{registry, run_hybrid_observed, EventSet, HybridOptions, HybridSystem, Options, Transition};
    use std::f64::consts::PI;

    /// `x' = v, v' = -x` from `(1, 0)`: `x = cos t`, `v = -sin t`; one mode, no guards.
    #[derive(Clone)]
    struct Oscillator;
    impl OdeProblem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
    }
    impl EventSet for Oscillator {
        fn event_count(&self) -> usize {
            0
        }
        fn eval_events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
    }
    impl HybridSystem for Oscillator {
        type Mode = ();
        fn mode(&self) {}
        fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> Result<()> {
            Ok(())
        }
        fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> Result<Transition<()>> {
            Ok(Transition::Continue)
        }
    }

    /// Extrema of `x` and `v` plus the integrand `v²`.
    struct Watch(Extrema);
    impl Monitor<Oscillator> for Watch {
        fn root_count(&self) -> usize {
            Monitor::<Oscillator>::root_count(&self.0)
        }
        fn eval_roots(&mut self, p: &Oscillator, t: f64, y: &[f64], g: &mut [f64]) {
            self.0.eval_roots(p, t, y, g);
        }
        fn root_direction(&self, i: usize) -> Direction {
            Monitor::<Oscillator>::root_direction(&self.0, i)
        }
        fn integrand_count(&self) -> usize {
            1
        }
        fn eval_integrands(&mut self, _p: &Oscillator, _t: f64, y: &[f64], q: &mut [f64]) {
            q[0] = y[1] * y[1];
        }
    }

    /// The extrema of `cos t` and `-sin t` on `[0, 10]` are at multiples of `π/2`
    /// (closed form: `x` has its minima at π and 3π and its maximum at 2π, `v` its
    /// minima at π/2 and 5π/2 and its maximum at 3π/2), located to ~1e-12 with two methods of
    /// different families; `∫ v² dt = T/2 - sin(2T)/4` to the same accuracy; and
    /// the run is the same as without the monitor (same steps, same end state).
    #[test]
    fn oscillator_extrema_at_the_closed_form_times() {
        let t_end = 10.0;
        for method in ["rodas5p", "dopri5"] {
            let opts = Options::new(1e-13, 1e-13);
            let mut s = registry::build(method, Oscillator, 0.0, &[1.0, 0.0], opts.clone()).unwrap();
            let mut watch = Watch(Extrema::new(&Oscillator, &[0, 1]).unwrap());
            let (_, log) = run_hybrid_observed(&mut s, t_end, &[], &HybridOptions::default(), &mut watch).unwrap();
            // (function, expected time): 0 = max x, 1 = min x, 2 = max v, 3 = min v.
            let expected = [(3, 0.5 * PI), (1, PI), (2, 1.5 * PI), (0, 2.0 * PI), (3, 2.5 * PI), (1, 3.0 * PI)];
            assert_eq!(log.which, expected.iter().map(|e| e.0).collect::<Vec<_>>(), "{method}: {log:?}");
            for (k, &(_, te)) in expected.iter().enumerate() {
                let (t, y) = (log.roots.t[k], log.roots.state(k));
                assert!((t - te).abs() < 1e-12, "{method}: root {k} at {t}, closed form {te} ({:e})", t - te);
                assert!((y[0] - te.cos()).abs() < 1e-12 && (y[1] + te.sin()).abs() < 1e-12, "{method}: {y:?}");
            }
            let exact = 0.5 * t_end - (2.0 * t_end).sin() / 4.0;
            assert!((log.integrals[0] - exact).abs() < 1e-11, "{method}: {} vs {exact}", log.integrals[0]);
            assert!(log.root_evals > 0 && log.integrand_evals == 5 * s.stats().steps);
            // Observation does not change the run.
            let mut plain = registry::build(method, Oscillator, 0.0, &[1.0, 0.0], opts).unwrap();
            crate::run_hybrid(&mut plain, t_end, &[], &HybridOptions::default()).unwrap();
            assert_eq!((plain.y(), plain.stats().steps), (s.y(), s.stats().steps));
        }
    }

    /// A component whose derivative the RHS does not give is refused, as is one out
    /// of range.
    #[test]
    fn extrema_of_an_algebraic_component_are_refused() {
        struct Dae;
        impl OdeProblem for Dae {
            fn dim(&self) -> usize {
                2
            }
            fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
                dy[0] = -y[0];
                dy[1] = y[0] - y[1];
            }
            fn mass(&self) -> MassMatrix<'_> {
                MassMatrix::Diagonal(&[1.0, 0.0])
            }
        }
        assert!(Extrema::new(&Dae, &[0]).is_ok());
        assert!(Extrema::new(&Dae, &[1]).is_err());
        assert!(Extrema::new(&Dae, &[2]).is_err());
    }
}
