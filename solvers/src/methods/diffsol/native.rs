//! diffsol run natively, as its own users run it: the baseline of the speed comparisons
//! (issue 12). Not a [`crate::Stepper`] and not registered: a problem is handed to diffsol's
//! own `OdeBuilder` closure API, as diffsol's README and examples do it, on its nalgebra
//! backend (its default), on faer, or on faer's sparse matrices (where diffsol detects the
//! Jacobian's pattern from the `J v` closure), and diffsol's BDF integrates it from `t0` to `t_end`
//! with its own first step, error control and Jacobian (built from `J v` products).
//!
//! The closures evaluate the problem's functions: the right-hand side, and the
//! Jacobian-vector product `J v` from the problem's analytic Jacobian (what a user with a
//! hand-written Jacobian passes to `rhs_implicit`). Nothing of our solvers is involved.
//!
//! The one departure from diffsol's defaults is its two limits, which a user meets on
//! the test-set problems and then raises: the step limit (5000 by default; OREGO and VDPOL
//! need more at tight tolerances) is lifted, and the absolute minimum step (machine
//! epsilon, which ROBER's first steps of about 1e-19 s fall below) is lowered to the
//! smallest positive double, as in the adapters.

use std::cell::{Cell, RefCell};
use std::time::Instant;

use diffsol::{OdeBuilder, OdeSolverMethod, OdeSolverStopReason, VectorRef};
use diffsol_la::MatrixRef;

use super::backend::{Backend, Faer, FaerSparse, Nalgebra};
use crate::events::crosses;
use crate::hybrid::{HybridSystem, Transition};
use crate::linalg::DenseMatrix;
use crate::options::DiffsolBackend;
use crate::problem::OdeProblem;

/// diffsol's `OdeBuilder` for the problem behind `calls` (a [`Calls`]), before the
/// optional root functions and `build`: written once for the runs with and without
/// guards, whose builder types differ (a plain run adds no root function, as a diffsol
/// user without events adds none).
macro_rules! builder {
    ($m:ty, $t0:expr, $rtol:expr, $atol:expr, $calls:expr, $y0:expr, $n:expr) => {
        OdeBuilder::<$m>::new()
            .t0($t0)
            .rtol($rtol)
            .atol($atol.iter().copied())
            .rhs_implicit(
                |x: &[f64], _: &[f64], t, y: &mut [f64]| $calls.rhs(t, x, y),
                |x: &[f64], _: &[f64], t, v: &[f64], y: &mut [f64]| $calls.jac_vec(t, x, v, y),
            )
            .init(|_: &[f64], _: f64, y: &mut [f64]| y.copy_from_slice($y0), $n)
    };
}

/// What a native run did.
#[derive(Debug, Clone, PartialEq)]
pub struct NativeRun {
    /// Final state at `t_end`.
    pub y: Vec<f64>,
    /// The first step diffsol chose (its own heuristic).
    pub h0: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Error-test failures.
    pub error_test_failures: usize,
    /// Newton iterations.
    pub newton_iters: usize,
    /// Jacobian/LU setups (diffsol's `number_of_linear_solver_setups`).
    pub lu_setups: usize,
    /// Right-hand-side calls made by diffsol (the closures count them).
    pub rhs_evals: usize,
    /// Jacobian-vector products made by diffsol.
    pub jac_products: usize,
    /// Wall time of building diffsol's problem and solver and integrating (s): what a
    /// user's call costs, the closures' set-up included.
    pub wall_s: f64,
}

impl NativeRun {
    /// Adds the counters of `other` (a later piece of the same run) to these.
    fn add_counts(&mut self, other: &NativeRun) {
        for (a, b) in [
            (&mut self.steps, other.steps),
            (&mut self.error_test_failures, other.error_test_failures),
            (&mut self.newton_iters, other.newton_iters),
            (&mut self.lu_setups, other.lu_setups),
            (&mut self.rhs_evals, other.rhs_evals),
            (&mut self.jac_products, other.jac_products),
        ] {
            *a += b;
        }
    }
}

/// Why a native run cannot be made or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NativeError {
    /// The driver passes an analytic `J v`; the problem has no analytic Jacobian.
    #[error("native diffsol needs an analytic Jacobian")]
    NoAnalyticJacobian,
    /// The driver solves explicit ODEs `y' = f(t, y)` only.
    #[error("native diffsol is driven here for ODEs with an identity mass matrix")]
    NotAnOde,
    /// diffsol reported an error (its message).
    #[error("diffsol: {0}")]
    Diffsol(String),
}

/// Solves `problem` (an ODE with an identity mass matrix and an analytic Jacobian) from
/// `(t0, y0)` to `t_end` with diffsol's BDF on `backend`, at `rtol` and the per-component
/// `atol`.
///
/// # Errors
/// [`NativeError`]: a problem this driver does not take, or diffsol's error.
pub fn solve_bdf<P: OdeProblem + ?Sized>(
    problem: &P,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    backend: DiffsolBackend,
    rtol: f64,
    atol: &[f64],
) -> Result<NativeRun, NativeError> {
    supports(problem, t0, y0, backend)?;
    match backend {
        DiffsolBackend::Nalgebra => solve::<Nalgebra, P>(problem, t0, y0, t_end, rtol, atol),
        DiffsolBackend::Faer => solve::<Faer, P>(problem, t0, y0, t_end, rtol, atol),
        DiffsolBackend::FaerSparse => solve::<FaerSparse, P>(problem, t0, y0, t_end, rtol, atol),
    }
}

fn solve<B: Backend, P: OdeProblem + ?Sized>(
    problem: &P,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    rtol: f64,
    atol: &[f64],
) -> Result<NativeRun, NativeError>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    let start = Instant::now();
    let n = y0.len();
    let err = |e: diffsol::error::DiffsolError| NativeError::Diffsol(e.to_string());
    let calls = Calls::new(problem, n);
    let mut ode = builder!(B::M, t0, rtol, atol, calls, y0, n).build().map_err(err)?;
    lift_limits(&mut ode);
    let mut solver = ode.bdf::<B::Lu>().map_err(err)?;
    let h0 = solver.state().h;
    solver.set_stop_time(t_end).map_err(err)?;
    loop {
        match solver.step().map_err(err)? {
            OdeSolverStopReason::TstopReached => break,
            OdeSolverStopReason::InternalTimestep | OdeSolverStopReason::RootFound(..) => {}
        }
    }
    let mut run = calls.run(solver.get_statistics(), B::slice(solver.state().y).to_vec(), h0);
    run.wall_s = start.elapsed().as_secs_f64();
    Ok(run)
}

/// Whether this driver takes `problem`: an ODE (identity mass) with an analytic
/// Jacobian at `(t0, y0)`; the error says which requirement fails.
///
/// # Errors
/// [`NativeError::NotAnOde`], [`NativeError::NoAnalyticJacobian`].
pub fn supports<P: OdeProblem + ?Sized>(
    problem: &P,
    t0: f64,
    y0: &[f64],
    backend: DiffsolBackend,
) -> Result<(), NativeError> {
    let n = y0.len();
    if !problem.mass().is_identity() {
        return Err(NativeError::NotAnOde);
    }
    // diffsol's dense matrices are n x n; its sparse backend finds the Jacobian's
    // pattern from the closures by probing every column at once (`n` lanes of `n`
    // entries, two such vectors), which costs as much memory as two dense matrices.
    let who = match backend {
        DiffsolBackend::FaerSparse => "native diffsol's sparsity detection",
        DiffsolBackend::Nalgebra | DiffsolBackend::Faer => "native diffsol",
    };
    let remedy = "the diffsol-* methods on diffsol.backend=faer-sparse take a declared structure";
    crate::linalg::check_dense_size(n, who, remedy).map_err(|e| NativeError::Diffsol(e.to_string()))?;
    if !problem.jacobian(t0, y0, &mut DenseMatrix::with_structure(n, &problem.jacobian_structure())) {
        return Err(NativeError::NoAnalyticJacobian);
    }
    Ok(())
}

/// The problem's functions as the bodies of diffsol's closures, with the counters diffsol
/// does not keep (right-hand-side calls, `J v` products), and the run's summary.
struct Calls<'a, P: ?Sized> {
    problem: &'a P,
    jac: RefCell<DenseMatrix>,
    rhs_evals: Cell<usize>,
    jac_products: Cell<usize>,
}

impl<'a, P: OdeProblem + ?Sized> Calls<'a, P> {
    fn new(problem: &'a P, n: usize) -> Self {
        Self {
            problem,
            // Stored as the problem declares, so that `J v` costs what the Jacobian's
            // nonzeros do (as a user's hand-written product would).
            jac: RefCell::new(DenseMatrix::with_structure(n, &problem.jacobian_structure())),
            rhs_evals: Cell::new(0),
            jac_products: Cell::new(0),
        }
    }

    fn rhs(&self, t: f64, x: &[f64], y: &mut [f64]) {
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        self.problem.rhs(t, x, y);
    }

    /// `y = J(t, x) v` from the problem's analytic Jacobian.
    fn jac_vec(&self, t: f64, x: &[f64], v: &[f64], y: &mut [f64]) {
        self.jac_products.set(self.jac_products.get() + 1);
        let mut j = self.jac.borrow_mut();
        j.fill_zero();
        self.problem.jacobian(t, x, &mut j);
        j.mul_vec(v, y);
    }

    /// The summary of a finished diffsol solve: its statistics and our counters.
    fn run(&self, st: &diffsol::ode_solver::OdeSolverStatistics, y: Vec<f64>, h0: f64) -> NativeRun {
        NativeRun {
            y,
            h0,
            steps: st.number_of_steps,
            error_test_failures: st.number_of_error_test_failures,
            newton_iters: st.number_of_nonlinear_solver_iterations,
            lu_setups: st.number_of_linear_solver_setups,
            rhs_evals: self.rhs_evals.get(),
            jac_products: self.jac_products.get(),
            wall_s: 0.0,
        }
    }
}

/// Lifts diffsol's two limits that the test-set problems run into (module documentation).
fn lift_limits<M: diffsol::Matrix<T = f64>, Eqn>(ode: &mut diffsol::OdeSolverProblem<Eqn>)
where
    Eqn: diffsol::OdeEquations<T = f64, M = M>,
{
    ode.ode_options.max_number_timesteps = usize::MAX;
    ode.ode_options.min_timestep = f64::MIN_POSITIVE;
}

/// What a native hybrid run did: the final state, the switch times, and the work summed
/// over the restarts.
#[derive(Debug, Clone, PartialEq)]
pub struct NativeHybridRun {
    /// The summed counters and the final state (`h0` is the first start's).
    pub run: NativeRun,
    /// Times of the events at which some contact's mode changed, in order.
    pub switch_times: Vec<f64>,
}

/// Solves the hybrid system `sys` from `(t0, y0)` to `t_end` as a diffsol user does it
/// (a smooth model, whose one mode has no guards, is exactly [`solve_bdf`]):
/// in each mode, diffsol's BDF through its `OdeBuilder` closure API with the mode's
/// guards as diffsol's root functions (`root`); at a root found in the guard's
/// direction, the system's [`HybridSystem::transition`] picks the next mode and projects
/// the state, and a new diffsol problem and solver start there (order one, diffsol's
/// own first step). A root crossed against its guard's direction restarts in the same
/// mode. Counters are summed over the restarts; the wall time covers all of them.
///
/// # Errors
/// As [`solve_bdf`]; a failed initialisation or transition is [`NativeError::Diffsol`]
/// with the system's message.
pub fn solve_bdf_hybrid<S: HybridSystem + ?Sized>(
    sys: &mut S,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    backend: DiffsolBackend,
    rtol: f64,
    atol: &[f64],
) -> Result<NativeHybridRun, NativeError> {
    supports(sys, t0, y0, backend)?;
    let start = Instant::now();
    let mut y = y0.to_vec();
    sys.initialize(t0, &mut y).map_err(|e| NativeError::Diffsol(e.to_string()))?;
    let mut t = t0;
    let mut total: Option<NativeRun> = None;
    let mut switch_times = Vec::new();
    while t < t_end {
        let (piece, root) = match backend {
            DiffsolBackend::Nalgebra => solve_mode::<Nalgebra, S>(sys, t, &y, t_end, rtol, atol)?,
            DiffsolBackend::Faer => solve_mode::<Faer, S>(sys, t, &y, t_end, rtol, atol)?,
            DiffsolBackend::FaerSparse => solve_mode::<FaerSparse, S>(sys, t, &y, t_end, rtol, atol)?,
        };
        y.clone_from(&piece.y);
        match &mut total {
            None => total = Some(piece),
            Some(acc) => acc.add_counts(&piece),
        }
        let Some((t_root, fired)) = root else { break };
        t = t_root;
        if fired.is_empty() {
            continue;
        }
        let modes = |sys: &S| (0..sys.contact_count()).map(|k| sys.contact_mode(k)).collect::<Vec<_>>();
        let before = modes(sys);
        match sys.transition(t, &mut y, &fired).map_err(|e| NativeError::Diffsol(e.to_string()))? {
            Transition::Switch(_) => {
                if modes(sys) != before {
                    switch_times.push(t);
                }
            }
            Transition::Continue => {}
            Transition::Stop => break,
        }
    }
    let mut run = total.ok_or_else(|| NativeError::Diffsol("empty interval".into()))?;
    run.y = y;
    run.wall_s = start.elapsed().as_secs_f64();
    Ok(NativeHybridRun { run, switch_times })
}

/// One mode of [`solve_bdf_hybrid`]: integrates from `(t0, y0)` until `t_end` or a root
/// of the mode's guards; returns the run (state at the stop) and, at a root, its time and
/// the guards that crossed in their direction there. A mode without guards (a smooth
/// model's only one) can never be left, so it is the plain run of [`solve_bdf`], with
/// no root function, to `t_end`.
#[allow(clippy::type_complexity)]
fn solve_mode<B: Backend, S: HybridSystem + ?Sized>(
    sys: &S,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    rtol: f64,
    atol: &[f64],
) -> Result<(NativeRun, Option<(f64, Vec<usize>)>), NativeError>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    let m = sys.event_count();
    if m == 0 {
        return Ok((solve::<B, S>(sys, t0, y0, t_end, rtol, atol)?, None));
    }
    let n = y0.len();
    let err = |e: diffsol::error::DiffsolError| NativeError::Diffsol(e.to_string());
    let calls = Calls::new(sys, n);
    let mut ode = builder!(B::M, t0, rtol, atol, calls, y0, n)
        .root(|x: &[f64], _: &[f64], t: f64, g: &mut [f64]| sys.eval_events(t, x, g), m)
        .build()
        .map_err(err)?;
    lift_limits(&mut ode);
    let mut solver = ode.bdf::<B::Lu>().map_err(err)?;
    let h0 = solver.state().h;
    solver.set_stop_time(t_end).map_err(err)?;
    let (mut g_lo, mut g_hi) = (vec![0.0; m], vec![0.0; m]);
    sys.eval_events(t0, y0, &mut g_lo);
    let (y, root) = loop {
        match solver.step().map_err(err)? {
            OdeSolverStopReason::TstopReached => break (B::slice(solver.state().y).to_vec(), None),
            OdeSolverStopReason::InternalTimestep => {
                let st = solver.state();
                sys.eval_events(st.t, B::slice(st.y), &mut g_lo);
            }
            OdeSolverStopReason::RootFound(t_root, _) => {
                let y_root = solver.interpolate(t_root).map_err(err)?;
                sys.eval_events(t_root, B::slice(&y_root), &mut g_hi);
                let fired: Vec<usize> = (0..m).filter(|&i| crosses(sys.direction(i), g_lo[i], g_hi[i])).collect();
                break (B::slice(&y_root).to_vec(), Some((t_root, fired)));
            }
        }
    };
    let run = calls.run(solver.get_statistics(), y, h0);
    Ok((run, root))
}
