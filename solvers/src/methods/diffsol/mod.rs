//! Adapters that run the solvers of the [diffsol](https://crates.io/crates/diffsol) crate
//! through our [`Stepper`] trait, so that they are peers of our own methods in every
//! driver, in event location and in the hybrid driver:
//!
//! | name | diffsol solver |
//! |---|---|
//! | `diffsol-bdf` | `Bdf`: variable-order (1–5) BDF in NDF form, Newton with reused Jacobian and LU |
//! | `diffsol-esdirk34` | `Sdirk` with `Tableau::esdirk34` (Jørgensen et al. 2018), order 3 |
//! | `diffsol-trbdf2` | `Sdirk` with `Tableau::tr_bdf2`, order 2 |
//!
//! Each runs on either of diffsol's dense backends ([`Backend`]): [`Nalgebra`]
//! (`NalgebraMat<f64>`, `NalgebraLU`: diffsol's default, what its README and examples use,
//! and the default here) or [`Faer`] (`FaerMat<f64>`, `FaerLU`: dense LU with full
//! pivoting), chosen with the solver option `diffsol.backend` ([`build`]). The adapter is
//! written once, generic over the backend. The problem is wrapped as diffsol equations in
//! `equations`: its right-hand side, its Jacobian (analytic, or our finite differences
//! when it has none) and its mass matrix (identity, diagonal or a semi-explicit general
//! matrix; a singular one makes an index-1 DAE, which diffsol's BDF and SDIRK solvers
//! take, making the initial state consistent).
//!
//! How the [`Stepper`] operations map:
//! - `step` is one `OdeSolverMethod::step` of diffsol (which retries internally after
//!   rejections), after arming diffsol's stop time (`set_stop_time`) with ours;
//! - `interpolate` is diffsol's `interpolate_inplace` on the last step (BDF: its
//!   interpolating polynomial; ESDIRK34: cubic Hermite; TR-BDF2: its dense-output
//!   weights);
//! - `reinit(t, y)` builds a new diffsol solver at `(t, y)` (order one for BDF, a fresh
//!   Jacobian and LU, our initial step heuristic over the differential components or
//!   `h0`, algebraic components of a DAE made consistent by diffsol, or kept as given
//!   where its Newton iteration does not converge), on the same diffsol problem;
//! - `max_steps` (attempted steps since the last (re)start) is enforced here; `h_max`
//!   too, by moving diffsol's stop time to `t + h_max` whenever its next step would be
//!   longer; diffsol's own step limit is switched off. There is no fixed-step mode.
//!
//! Tolerances: diffsol runs at exactly the rtol and atol it is given, as its users run it
//! (its error control is per step, so the global error is not proportional to rtol).
//!
//! Failures carry the time reached: diffsol's error-test-failure limit is
//! [`SolverError::ErrorTestFailures`], its other errors map to our variants, and what has
//! no counterpart (and a panic caught inside diffsol) is [`SolverError::External`].
//!
//! [`Stats`] come from diffsol's `OdeSolverStatistics` where it counts (accepted steps;
//! error-test failures; Newton iterations and failures; rejected = the two failures),
//! and from counters in the wrapper where it does not: right-hand-side calls (including
//! the columns of finite-difference Jacobians), Jacobian evaluations, and LU
//! factorisations and solves (the backend's LU wrapped in a counting linear solver, so
//! the factorisations of the consistent-initialisation Newton are counted too).
//!
//! diffsol allocates on the heap in every step (faer's LU allocates its work space in
//! every factorisation and solve, and some vector operations allocate), so these
//! adapters are outside the allocation-free rule of the design.
//!
//! Ownership: diffsol's solvers borrow diffsol's problem (`OdeSolverProblem`), which owns
//! the equations; the stepper keeps both in a self-referential cell (`self_cell`) and
//! owns our problem separately, lending it to the equations for the duration of each call
//! into diffsol. `problem_mut` can therefore hand out the problem between steps without
//! disturbing diffsol's state.

pub mod backend;
#[macro_use]
mod cell;
pub(crate) mod equations;
pub mod native;

use std::cell::RefCell;
use std::marker::PhantomData;
use std::panic::{catch_unwind, AssertUnwindSafe};

use diffsol::error::{DiffsolError, OdeSolverError};
use diffsol::{
    BacktrackingLineSearch, BdfState, NewtonNonlinearSolver, NoLineSearch, OdeBuilder, OdeSolverMethod, OdeSolverState,
    OdeSolverStopReason, RkState, Vector, VectorRef,
};
use diffsol_la::MatrixRef;

pub use self::backend::{Backend, Faer, FaerSparse, Nalgebra};
use self::cell::{Problem, Solver, SolverCell};
use self::equations::{lu_counts, BoxedProblem, CountingLu, Equations, OwnedMass};
use crate::error::{Result, SolverError};
use crate::linalg::{DenseMatrix, Lu, Storage};
use crate::options::{Atol, DiffsolBackend, LinearSolver, Options};
use crate::problem::OdeProblem;
use crate::stats::Stats;
use crate::stepper::{check_state, span_to_stop, Stepper};

/// Which diffsol solver an adapter runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffsolMethod {
    /// `diffsol::Bdf`: variable-order BDF (orders 1–5).
    Bdf,
    /// `diffsol::Sdirk` with the ESDIRK34 tableau (order 3).
    Esdirk34,
    /// `diffsol::Sdirk` with the TR-BDF2 tableau (order 2).
    TrBdf2,
}

impl DiffsolMethod {
    /// The registered name.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Bdf => "diffsol-bdf",
            Self::Esdirk34 => "diffsol-esdirk34",
            Self::TrBdf2 => "diffsol-trbdf2",
        }
    }

    /// Classical order (the highest order for BDF).
    #[must_use]
    pub const fn order(self) -> usize {
        match self {
            Self::Bdf => 5,
            Self::Esdirk34 => 3,
            Self::TrBdf2 => 2,
        }
    }

    /// Order of the dense output (for BDF the highest; the current one is the order in use).
    #[must_use]
    pub const fn dense_order(self) -> usize {
        match self {
            Self::Bdf => 5,
            Self::Esdirk34 => 3,
            Self::TrBdf2 => 2,
        }
    }

    /// The order diffsol's initial step heuristic is told about.
    const fn start_order(self) -> usize {
        match self {
            Self::Bdf => 1,
            Self::Esdirk34 => 3,
            Self::TrBdf2 => 2,
        }
    }
}

/// A diffsol stepper for `problem` at `(t0, y0)` on the backend `opts.diffsol.backend`
/// (the solver option `diffsol.backend`; default nalgebra), as the registry builds it.
///
/// # Errors
/// As [`Diffsol::new`].
pub fn build<P: OdeProblem + 'static>(
    problem: P,
    method: DiffsolMethod,
    t0: f64,
    y0: &[f64],
    opts: Options,
) -> Result<Box<dyn Stepper<Problem = P>>> {
    Ok(match opts.diffsol.backend {
        DiffsolBackend::Nalgebra => Box::new(Diffsol::<P, Nalgebra>::new(problem, method, t0, y0, opts)?),
        DiffsolBackend::Faer => Box::new(Diffsol::<P, Faer>::new(problem, method, t0, y0, opts)?),
        DiffsolBackend::FaerSparse => Box::new(Diffsol::<P, FaerSparse>::new(problem, method, t0, y0, opts)?),
    })
}

/// A diffsol solver run through the [`Stepper`] trait on backend `B`. See the module
/// documentation.
pub struct Diffsol<P, B: Backend = Nalgebra> {
    method: DiffsolMethod,
    cell: B::Cell,
    /// Our problem, except while it is lent to diffsol (inside [`Diffsol::call`]).
    problem: Option<BoxedProblem>,
    opts: Options,
    n: usize,
    t: f64,
    t_prev: f64,
    h_next: f64,
    y: Vec<f64>,
    t_stop: Option<f64>,
    /// The stop time diffsol currently holds (`None`: none, or infinity).
    armed: Option<f64>,
    /// A step has been taken since the last (re)start, with a dense output to interpolate.
    dense: bool,
    /// Counters of diffsol solvers replaced by `reinit`.
    retired: Stats,
    stats: Stats,
    interp: RefCell<B::V>,
    /// Set when diffsol panicked; the stepper then refuses to step until `reinit`.
    broken: Option<SolverError>,
    _problem: PhantomData<fn() -> P>,
}

impl<P, B: Backend> std::fmt::Debug for Diffsol<P, B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Diffsol")
            .field("method", &self.method.name())
            .field("backend", &B::KIND.name())
            .field("t", &self.t)
            .field("h_next", &self.h_next)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl<P: OdeProblem + 'static, B: Backend> Diffsol<P, B>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    /// A diffsol stepper for `problem` at `(t0, y0)` on backend `B` (whatever
    /// `opts.diffsol.backend` says; [`build`] follows it).
    ///
    /// # Errors
    /// Invalid options (including a fixed step, which diffsol cannot take), a state of the
    /// wrong size or not finite, a mass matrix diffsol cannot take, a non-finite
    /// right-hand side at the start, or diffsol refusing to start.
    pub fn new(problem: P, method: DiffsolMethod, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let n = problem.dim();
        if n == 0 {
            return Err(SolverError::InvalidProblem("the problem has no components".into()));
        }
        opts.validate(n)?;
        if opts.fixed_step.is_some() {
            return Err(SolverError::InvalidOption(format!("{} has no fixed-step mode", method.name())));
        }
        // Dense matrices on the dense backends, the declared pattern (a band as a
        // pattern) on the sparse one; checked as for our methods (size, pattern).
        let solver = if B::SPARSE { LinearSolver::Sparse } else { LinearSolver::Dense };
        // The backend decides the storage here; a `linear_solver` asking for
        // another one is refused, not ignored.
        if opts.linear_solver != LinearSolver::Auto && opts.linear_solver != solver {
            return Err(SolverError::InvalidOption(format!(
                "{}: linear_solver={} does not apply: diffsol's storage is chosen by diffsol.backend ({} here, {}; \
                 diffsol has no band LU, faer-sparse takes a band as a sparsity pattern)",
                method.name(),
                opts.linear_solver.name(),
                B::KIND.name(),
                if B::SPARSE { "sparse LU" } else { "dense LU" },
            )));
        }
        let storage = Storage::for_problem(&problem, solver, method.name(), "diffsol.backend=faer-sparse")?;
        check_state(n, t0, y0)?;
        let mass = OwnedMass::from_problem(problem.mass(), n).map_err(SolverError::InvalidProblem)?;
        let eqn = Equations::<B>::new(Box::new(problem), mass, y0, storage);
        // diffsol divides by atol + rtol |y|: keep the weights positive where atol = 0.
        let atol: Vec<f64> = match &opts.atol {
            Atol::Scalar(a) => vec![a.max(f64::MIN_POSITIVE)],
            Atol::Vector(v) => v.iter().map(|a| a.max(f64::MIN_POSITIVE)).collect(),
        };
        let mut dproblem = OdeBuilder::<B::M>::new()
            .t0(t0)
            .h0(opts.h0.unwrap_or(1.0))
            .rtol(opts.rtol)
            .atol(atol)
            .build_from_eqn(eqn)
            .map_err(|e| SolverError::InvalidProblem(format!("diffsol refused the problem: {e}")))?;
        // Our own limits are enforced in `step`: attempts per (re)start, and a step size
        // relative to t (diffsol's absolute minimum step, machine epsilon, would stop ROBER
        // in its first steps of ~1e-19).
        dproblem.ode_options.max_number_timesteps = usize::MAX;
        dproblem.ode_options.min_timestep = f64::MIN_POSITIVE;
        let (h0, h_max) = (opts.h0, opts.h_max);
        let (lu0, ls0) = lu_counts();
        let built = catch_unwind(AssertUnwindSafe(|| {
            B::Cell::try_new(dproblem, |owner| build_solver(owner, method, t0, y0, h0, h_max, f64::INFINITY))
        }));
        let (lu1, ls1) = lu_counts();
        let cell = match built {
            Ok(Ok(cell)) => cell,
            Ok(Err(e)) => return Err(start_error(e, method, t0)),
            Err(panic) => return Err(panic_error(&*panic, method, t0)),
        };
        let problem = cell.owner().eqn.slot.borrow_mut().take();
        let mut me = Self {
            method,
            cell,
            problem,
            opts,
            n,
            t: t0,
            t_prev: t0,
            h_next: 0.0,
            y: y0.to_vec(),
            t_stop: None,
            armed: None,
            dense: false,
            retired: Stats::default(),
            stats: Stats { lu_decomps: lu1 - lu0, linear_solves: ls1 - ls0, ..Stats::default() },
            interp: RefCell::new(B::V::zeros(n, B::C::default())),
            broken: None,
            _problem: PhantomData,
        };
        me.sync_state();
        me.refresh_stats();
        Ok(me)
    }

    /// The diffsol solver this stepper runs.
    #[must_use]
    pub fn method(&self) -> DiffsolMethod {
        self.method
    }

    /// Runs `f` on diffsol's problem and solver with our problem lent to the equations,
    /// counting LU work and turning a panic inside diffsol into an error (the stepper is
    /// then unusable until `reinit`).
    fn call<R>(&mut self, f: impl for<'q> FnOnce(&'q Problem<B>, &mut Solver<'q, B>) -> R) -> Result<R> {
        let problem = &mut self.problem;
        let (lu0, ls0) = lu_counts();
        let out = self.cell.with_mut(|owner, solver| {
            *owner.eqn.slot.borrow_mut() = problem.take();
            owner.eqn.nonfinite.set(false);
            let r = catch_unwind(AssertUnwindSafe(|| f(owner, solver)));
            *problem = owner.eqn.slot.borrow_mut().take();
            r
        });
        let (lu1, ls1) = lu_counts();
        self.stats.lu_decomps += lu1 - lu0;
        self.stats.linear_solves += ls1 - ls0;
        self.refresh_stats();
        out.map_err(|panic| {
            let e = panic_error(&*panic, self.method, self.t);
            self.broken = Some(e.clone());
            e
        })
    }

    /// Whether the right-hand side returned a non-finite value during the last call.
    fn saw_nonfinite(&self) -> bool {
        self.cell.owner().eqn.nonfinite.get()
    }

    /// Copies diffsol's current time, state and next step size.
    fn sync_state(&mut self) {
        let (t, h) = self.cell.with(|_, solver| {
            let state = dispatch!(solver, s => s.state());
            self.y.copy_from_slice(B::slice(state.y));
            (state.t, state.h)
        });
        self.t = t;
        self.h_next = h;
    }

    /// Our counters from diffsol's statistics and the equations' counters.
    fn refresh_stats(&mut self) {
        let owner = self.cell.owner();
        self.stats.rhs_evals = owner.eqn.rhs_evals();
        self.stats.jac_evals = owner.eqn.jac_evals();
        let cur = self.current_diffsol_stats();
        self.stats.steps = self.retired.steps + cur.steps;
        self.stats.rejected = self.retired.rejected + cur.rejected;
        self.stats.newton_iters = self.retired.newton_iters + cur.newton_iters;
        self.stats.newton_failures = self.retired.newton_failures + cur.newton_failures;
        self.stats.error_test_failures = self.retired.error_test_failures + cur.error_test_failures;
    }

    /// The current diffsol solver's own counters (it starts from zero at every reinit).
    fn current_diffsol_stats(&self) -> Stats {
        self.cell.with(|_, solver| {
            let s = dispatch!(solver, s => s.get_statistics());
            Stats {
                steps: s.number_of_steps,
                rejected: s.number_of_error_test_failures + s.number_of_nonlinear_solver_fails,
                error_test_failures: s.number_of_error_test_failures,
                newton_iters: s.number_of_nonlinear_solver_iterations,
                newton_failures: s.number_of_nonlinear_solver_fails,
                ..Stats::default()
            }
        })
    }

    /// Sets diffsol's stop time to `target` (`None`: infinity) unless it already holds it.
    fn arm(&mut self, target: Option<f64>) -> Result<()> {
        if self.armed == target {
            return Ok(());
        }
        let ts = target.unwrap_or(f64::INFINITY);
        let res = self.call(|_, solver| dispatch!(solver, s => s.set_stop_time(ts)))?;
        match res {
            Ok(()) => {
                self.armed = target;
                Ok(())
            }
            Err(e) => {
                // diffsol unsets its stop time when it refuses one.
                self.armed = None;
                let etf = self.current_diffsol_stats().error_test_failures;
                Err(self.step_error(e, etf))
            }
        }
    }

    /// Our error for a diffsol failure in a step attempted from `self.t` (diffsol
    /// leaves its state at the start of a failed step). `etf_before` is diffsol's count
    /// of error-test failures before the call, so that the failures of this step can be
    /// told apart (diffsol's BDF reports its cumulative count).
    fn step_error(&self, e: DiffsolError, etf_before: usize) -> SolverError {
        let t = self.t;
        // The last step size tried: BDF keeps it in its state; SDIRK only on success.
        let h = self.cell.with(|_, solver| dispatch!(solver, s => s.state().h));
        let nonfinite = self.saw_nonfinite();
        match e {
            _ if nonfinite => SolverError::NonFinite { t },
            DiffsolError::OdeSolverError(OdeSolverError::StepSizeTooSmall { .. }) => {
                SolverError::StepSizeUnderflow { t, h }
            }
            DiffsolError::OdeSolverError(OdeSolverError::TooManyErrorTestFailures { .. }) => {
                let failures = self.current_diffsol_stats().error_test_failures - etf_before;
                SolverError::ErrorTestFailures { t, h, failures }
            }
            DiffsolError::OdeSolverError(OdeSolverError::TooManyNonlinearSolverFailures { .. })
            | DiffsolError::NonLinearSolverError(_) => SolverError::NewtonDivergence { t },
            DiffsolError::OdeSolverError(OdeSolverError::TooManyTimesteps { .. }) => {
                SolverError::TooManySteps { t, max_steps: self.opts.max_steps }
            }
            DiffsolError::LaError(_) => SolverError::SingularMatrix { t },
            other => SolverError::External { t, solver: self.method.name(), message: other.to_string() },
        }
    }
}

/// Why a diffsol solver could not be built at a point.
#[derive(Debug)]
enum StartError {
    /// The right-hand side is not finite there.
    NonFinite,
    /// The differential block of a general mass matrix is singular.
    SingularMass,
    /// diffsol refused (consistent initialisation of a DAE, mostly).
    Diffsol(DiffsolError),
}

impl From<DiffsolError> for StartError {
    fn from(e: DiffsolError) -> Self {
        Self::Diffsol(e)
    }
}

/// Our error for a failure while (re)starting at `t`.
fn start_error(e: StartError, method: DiffsolMethod, t: f64) -> SolverError {
    match e {
        StartError::NonFinite => SolverError::NonFinite { t },
        StartError::SingularMass => {
            SolverError::InvalidProblem("the differential block of the mass matrix is singular".into())
        }
        StartError::Diffsol(e) => {
            SolverError::External { t, solver: method.name(), message: format!("could not start: {e}") }
        }
    }
}

/// A panic inside diffsol (or inside the problem, called from diffsol) at `t`, as an
/// error that keeps the time reached.
fn panic_error(panic: &(dyn std::any::Any + Send), method: DiffsolMethod, t: f64) -> SolverError {
    let msg = panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    SolverError::External { t, solver: method.name(), message: format!("panicked: {msg}") }
}

/// A diffsol solver at `(t, y)` on `problem`: `dy` from the right-hand side (through the
/// mass matrix), algebraic components made consistent by diffsol (Newton with line
/// search), the first step from `h0` or diffsol's heuristic, capped at `h_max`.
fn build_solver<'a, B: Backend>(
    problem: &'a Problem<B>,
    method: DiffsolMethod,
    t: f64,
    y: &[f64],
    h0: Option<f64>,
    h_max: f64,
    span: f64,
) -> Result<Solver<'a, B>, StartError>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    let eqn = &problem.eqn;
    let n = y.len();
    let ctx = B::C::default();
    eqn.y0.borrow_mut().copy_from_slice(y);
    let mut f = vec![0.0; n];
    eqn.eval_rhs(t, y, &mut f);
    if f.iter().any(|v| !v.is_finite()) {
        return Err(StartError::NonFinite);
    }
    let has_algebraic = {
        let mass = eqn.mass.borrow();
        let algebraic: Vec<bool> = (0..n).map(|i| mass.is_algebraic(i)).collect();
        match &*mass {
            OwnedMass::Identity => {}
            OwnedMass::Diagonal(d) => {
                for i in 0..n {
                    f[i] = if algebraic[i] { 0.0 } else { f[i] / d[i] };
                }
            }
            OwnedMass::Dense(m) => {
                // Differential block M_u du = f_u (the algebraic rows and columns are zero).
                let idx: Vec<usize> = (0..n).filter(|&i| !algebraic[i]).collect();
                let mut mu = DenseMatrix::zeros(idx.len(), idx.len());
                for (a, &i) in idx.iter().enumerate() {
                    for (b, &j) in idx.iter().enumerate() {
                        mu[(a, b)] = m[(i, j)];
                    }
                }
                let mut lu = Lu::new(idx.len());
                if lu.factor_from(&mu).is_err() {
                    return Err(StartError::SingularMass);
                }
                let mut fu: Vec<f64> = idx.iter().map(|&i| f[i]).collect();
                lu.solve_in_place(&mut fu);
                f.fill(0.0);
                for (a, &i) in idx.iter().enumerate() {
                    f[i] = fu[a];
                }
            }
        }
        algebraic.iter().any(|&a| a)
    };
    let empty = || B::V::zeros(0, ctx.clone());
    let common = diffsol::ode_solver::state::StateCommon {
        y: B::V::from_slice(y, ctx.clone()),
        dy: B::V::from_vec(f, ctx.clone()),
        g: empty(),
        dg: empty(),
        s: empty(),
        ds: empty(),
        sg: empty(),
        dsg: empty(),
        t,
        h: h0.unwrap_or(1.0),
    };
    match method {
        DiffsolMethod::Bdf => {
            let mut state = BdfState::<B::V>::new_from_common(common);
            prepare_state(problem, &mut state, has_algebraic, method, h0, h_max, span)?;
            Ok(Solver::Bdf(Box::new(problem.bdf_solver::<CountingLu<B>>(state)?)))
        }
        DiffsolMethod::Esdirk34 | DiffsolMethod::TrBdf2 => {
            let mut state = RkState::<B::V>::new_from_common(common);
            prepare_state(problem, &mut state, has_algebraic, method, h0, h_max, span)?;
            let solver = if method == DiffsolMethod::Esdirk34 {
                problem.esdirk34_solver::<CountingLu<B>>(state)?
            } else {
                problem.tr_bdf2_solver::<CountingLu<B>>(state)?
            };
            Ok(Solver::Sdirk(Box::new(solver)))
        }
    }
}

/// Consistent algebraic components (as diffsol's `new_and_consistent` does) and the
/// first step size.
fn prepare_state<B: Backend, S: OdeSolverState<B::V>>(
    problem: &Problem<B>,
    state: &mut S,
    has_algebraic: bool,
    method: DiffsolMethod,
    h0: Option<f64>,
    h_max: f64,
    span: f64,
) -> Result<(), DiffsolError> {
    if has_algebraic {
        let ic = &problem.ic_options;
        let consistent = if ic.use_linesearch {
            let mut ls = BacktrackingLineSearch::default();
            ls.c = ic.armijo_constant;
            ls.max_iter = ic.max_linesearch_iterations;
            ls.tau = ic.step_reduction_factor;
            let mut newton = NewtonNonlinearSolver::new(CountingLu::<B>::default(), ls);
            state.as_mut().set_consistent(problem, &mut newton)
        } else {
            let mut newton = NewtonNonlinearSolver::new(CountingLu::<B>::default(), NoLineSearch);
            state.as_mut().set_consistent(problem, &mut newton)
        };
        match consistent {
            Ok(()) => {}
            // diffsol's Newton can fail where the algebraic equations are not smooth (the
            // grinder's cutting law has an infinite slope at zero relative speed) although
            // the state handed in is consistent (the hybrid driver projects it onto the new
            // mode). It leaves the state untouched then: start from it, as our own methods
            // do (algebraic components of `dy` zero, differential ones `M⁻¹ f`). The same
            // for a singular Newton matrix there (the algebraic equations not depending on
            // an algebraic component, as at the grinder's cutting onset): nalgebra's LU
            // reports it as a failed solve, faer's full-pivoting LU as a Newton failure.
            Err(DiffsolError::NonLinearSolverError(_) | DiffsolError::LaError(_)) => {}
            Err(e) => return Err(e),
        }
    }
    let proposal = match h0 {
        Some(h) => Some(h),
        None => {
            let s = state.as_ref();
            let (t, y) = (s.t, B::slice(s.y));
            let atol = B::slice(&problem.atol);
            problem.eqn.initial_step(t, y, atol, problem.rtol, method.start_order(), h_max, span)
        }
    };
    match proposal {
        Some(h) => *state.as_mut().h = h,
        None => state.set_step_size(1.0, &problem.atol, problem.rtol, &problem.eqn, method.start_order()),
    }
    let h = state.as_mut().h;
    if !(h.is_finite() && *h > 0.0) {
        *h = 1e-6;
    }
    *h = h.min(h_max);
    Ok(())
}

impl<P: OdeProblem + 'static, B: Backend> Stepper for Diffsol<P, B>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    type Problem = P;

    fn method_name(&self) -> &'static str {
        self.method.name()
    }

    fn order(&self) -> usize {
        self.method.order()
    }

    fn problem(&self) -> &P {
        self.problem
            .as_deref()
            .and_then(|p| p.as_any().downcast_ref::<P>())
            .expect("diffsol adapter: the problem is held by the stepper between calls")
    }

    fn problem_mut(&mut self) -> &mut P {
        self.problem
            .as_deref_mut()
            .and_then(|p| p.as_any_mut().downcast_mut::<P>())
            .expect("diffsol adapter: the problem is held by the stepper between calls")
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn h_next(&self) -> f64 {
        self.h_next
    }

    fn step(&mut self) -> Result<()> {
        if let Some(e) = &self.broken {
            return Err(e.clone());
        }
        let t = self.t;
        if let Some(ts) = self.t_stop {
            if t >= ts {
                return Err(SolverError::InvalidOption(format!("already at the stop time t = {t}")));
            }
            // Closer than diffsol can resolve: it would refuse the stop time as reached
            // (and would land on it exactly, as here).
            if ts - t <= 100.0 * f64::EPSILON * (t.abs() + self.h_next.abs()) {
                self.t_prev = t;
                self.t = ts;
                self.dense = false;
                return Ok(());
            }
        }
        let before = self.current_diffsol_stats();
        let attempts = before.steps + before.rejected;
        if attempts >= self.opts.max_steps {
            return Err(SolverError::TooManySteps { t, max_steps: self.opts.max_steps });
        }
        let h_min = 16.0 * f64::EPSILON * t.abs().max(1e-300);
        if self.h_next.is_nan() || self.h_next <= h_min {
            return Err(SolverError::StepSizeUnderflow { t, h: self.h_next });
        }
        let cap = (self.h_next > self.opts.h_max).then_some(t + self.opts.h_max);
        let target = match (self.t_stop, cap) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        self.arm(target)?;
        let res = self.call(|_, solver| dispatch!(solver, s => s.step()))?;
        match res {
            Ok(OdeSolverStopReason::TstopReached) => self.armed = None,
            Ok(_) => {}
            Err(e) => return Err(self.step_error(e, before.error_test_failures)),
        }
        self.t_prev = t;
        self.sync_state();
        self.dense = true;
        if self.y.iter().any(|v| !v.is_finite()) {
            self.broken = Some(SolverError::NonFinite { t: self.t_prev });
            return Err(SolverError::NonFinite { t: self.t_prev });
        }
        Ok(())
    }

    fn set_stop_time(&mut self, t_stop: Option<f64>) {
        self.t_stop = t_stop;
    }

    fn dense_order(&self) -> usize {
        match self.method {
            DiffsolMethod::Bdf => self.cell.with(|_, solver| dispatch!(solver, s => s.order())),
            m => m.dense_order(),
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()> {
        let (lo, hi) = (self.t_prev, self.t);
        let slack = 8.0 * f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300);
        if t < lo - slack || t > hi + slack || out.len() != self.n {
            return Err(SolverError::OutsideStep { t, t_lo: lo, t_hi: hi });
        }
        if !self.dense || t >= hi {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let t = t.max(lo);
        let mut buf = self.interp.borrow_mut();
        let res = self.cell.with(|_, solver| dispatch!(solver, s => s.interpolate_inplace(t, &mut buf)));
        res.map_err(|e| SolverError::External {
            t: self.t,
            solver: self.method.name(),
            message: format!("could not interpolate at t = {t:e}: {e}"),
        })?;
        out.copy_from_slice(B::slice(&buf));
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()> {
        check_state(self.n, t, y)?;
        let mass = OwnedMass::from_problem(self.problem().mass(), self.n).map_err(SolverError::InvalidProblem)?;
        *self.cell.owner().eqn.mass.borrow_mut() = mass;
        let old = self.current_diffsol_stats();
        let (method, h0, h_max) = (self.method, self.opts.h0, self.opts.h_max);
        let span = span_to_stop(t, self.t_stop);
        let y0 = y.to_vec();
        let res = self.call(|owner, solver| {
            let new = build_solver(owner, method, t, &y0, h0, h_max, span)?;
            *solver = new;
            Ok::<(), StartError>(())
        });
        // A panic leaves the old solver in place (and `broken` set): keep it so.
        res?.map_err(|e| start_error(e, method, t))?;
        self.retired.accumulate(&old);
        self.broken = None;
        self.armed = None;
        self.dense = false;
        self.t_prev = t;
        self.sync_state();
        self.refresh_stats();
        Ok(())
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::{build, DiffsolMethod};
    use crate::options::DiffsolBackend;
    use crate::{
        integrate_at_times, integrate_to, DenseMatrix, MassMatrix, OdeProblem, Options, Result, SolverError, Stepper,
    };

    const METHODS: [DiffsolMethod; 3] = [DiffsolMethod::Bdf, DiffsolMethod::Esdirk34, DiffsolMethod::TrBdf2];
    const BACKENDS: [DiffsolBackend; 3] = [DiffsolBackend::Nalgebra, DiffsolBackend::Faer, DiffsolBackend::FaerSparse];

    /// Every method on every backend.
    fn cases() -> impl Iterator<Item = (DiffsolMethod, DiffsolBackend)> {
        METHODS.into_iter().flat_map(|m| BACKENDS.into_iter().map(move |b| (m, b)))
    }

    /// A stepper for `problem` at `(0, y0)` running `method` on `backend`.
    fn make<P: OdeProblem + 'static>(
        problem: P,
        method: DiffsolMethod,
        backend: DiffsolBackend,
        y0: &[f64],
        mut opts: Options,
    ) -> Result<Box<dyn Stepper<Problem = P>>> {
        opts.diffsol.backend = backend;
        build(problem, method, 0.0, y0, opts)
    }

    /// y' = -y², y(0) = 1: y = 1/(1+t).
    struct Riccati {
        analytic: bool,
    }
    impl OdeProblem for Riccati {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0] * y[0];
        }
        fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
            if self.analytic {
                jac[(0, 0)] = -2.0 * y[0];
            }
            self.analytic
        }
    }

    /// Stiff linear pair with a slow forcing: y1' = -1000 (y1 - cos t), y2' = y1, a
    /// diagonal mass diag(2, 1) scaling the first equation (2 y1' = ...).
    struct Scaled;
    impl OdeProblem for Scaled {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -2000.0 * (y[0] - t.cos());
            dy[1] = y[0];
        }
        fn mass(&self) -> MassMatrix<'_> {
            MassMatrix::Diagonal(&[2.0, 1.0])
        }
    }

    /// Index-1 DAE: y' = -y + z, 0 = z - 2y (so y' = y, z = 2y), from (1, 2): y = e^t.
    struct Dae;
    impl OdeProblem for Dae {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0] + y[1];
            dy[1] = y[1] - 2.0 * y[0];
        }
        fn mass(&self) -> MassMatrix<'_> {
            MassMatrix::Diagonal(&[1.0, 0.0])
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn riccati_to_tolerance_with_both_jacobians() {
        for (m, b) in cases() {
            for analytic in [true, false] {
                let mut s = make(Riccati { analytic }, m, b, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
                integrate_to(&mut s, 2.0).unwrap();
                assert_eq!(s.t(), 2.0);
                let err = rel(s.y()[0], 1.0 / 3.0);
                assert!(err < 1e-5, "{} analytic={analytic}: error {err:e}", m.name());
                let st = *s.stats();
                assert!(st.steps > 5 && st.rhs_evals > st.steps && st.jac_evals >= 1 && st.lu_decomps >= 1, "{st:?}");
                assert!(st.linear_solves >= st.newton_iters, "{st:?}");
            }
        }
    }

    #[test]
    fn dense_output_between_steps() {
        for (m, b) in cases() {
            let mut s = make(Riccati { analytic: true }, m, b, &[1.0], Options::new(1e-9, 1e-11)).unwrap();
            let times: Vec<f64> = (1..40).map(|k| 0.05 * f64::from(k)).collect();
            let traj = integrate_at_times(&mut s, &times).unwrap();
            for (i, &t) in times.iter().enumerate() {
                let err = rel(traj.state(i)[0], 1.0 / (1.0 + t));
                assert!(err < 1e-5, "{} at t = {t}: error {err:e}", m.name());
            }
            assert!(matches!(s.interpolate(s.t() + 1.0, &mut [0.0]), Err(SolverError::OutsideStep { .. })));
        }
    }

    #[test]
    fn diagonal_mass_and_index_one_dae() {
        for (m, b) in cases() {
            let mut s = make(Scaled, m, b, &[1.0, 0.0], Options::new(1e-7, 1e-9)).unwrap();
            integrate_to(&mut s, 1.0).unwrap();
            // y1 follows cos t up to O(1e-3); y2 = ∫ y1 ≈ sin t.
            assert!((s.y()[0] - 1.0f64.cos()).abs() < 2e-3, "{}: {:?}", m.name(), s.y());
            assert!((s.y()[1] - 1.0f64.sin()).abs() < 2e-3, "{}: {:?}", m.name(), s.y());
            // Inconsistent z0 = 0: diffsol makes it consistent (z = 2y).
            let mut s = make(Dae, m, b, &[1.0, 0.0], Options::new(1e-8, 1e-10)).unwrap();
            assert!((s.y()[1] - 2.0).abs() < 1e-8, "{}: initial {:?}", m.name(), s.y());
            integrate_to(&mut s, 1.0).unwrap();
            let e = 1.0f64.exp();
            assert!(rel(s.y()[0], e) < 1e-5 && rel(s.y()[1], 2.0 * e) < 1e-5, "{}: {:?}", m.name(), s.y());
        }
    }

    #[test]
    fn reinit_restarts_and_keeps_counting() {
        for (m, b) in cases() {
            let mut s = make(Riccati { analytic: true }, m, b, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
            integrate_to(&mut s, 1.0).unwrap();
            let before = *s.stats();
            // Restart at t = 1 from y = 1: y = 1/(1 + (t - 1)).
            s.reinit(1.0, &[1.0]).unwrap();
            assert_eq!((s.t(), s.t_prev(), s.y()[0]), (1.0, 1.0, 1.0));
            let mut out = [0.0];
            s.interpolate(1.0, &mut out).unwrap();
            assert_eq!(out[0], 1.0);
            integrate_to(&mut s, 2.0).unwrap();
            assert!(rel(s.y()[0], 0.5) < 1e-5, "{}: {}", m.name(), s.y()[0]);
            let after = *s.stats();
            assert!(after.steps > before.steps && after.lu_decomps > before.lu_decomps, "{before:?} {after:?}");
            assert!(s.reinit(2.0, &[f64::NAN]).is_err());
            assert!(s.reinit(2.0, &[1.0, 2.0]).is_err());
        }
    }

    #[test]
    fn limits_and_bad_input_are_typed_errors() {
        for (m, b) in cases() {
            let opts = Options::new(1e-10, 1e-12).with_max_steps(5);
            let mut s = make(Riccati { analytic: true }, m, b, &[1.0], opts).unwrap();
            match integrate_to(&mut s, 100.0) {
                Err(SolverError::TooManySteps { t, max_steps: 5 }) => assert!(t > 0.0 && t < 100.0),
                other => panic!("{}: {other:?}", m.name()),
            }
            let opts = Options::new(1e-6, 1e-8).with_h_max(0.01);
            let mut s = make(Riccati { analytic: true }, m, b, &[1.0], opts).unwrap();
            let mut last = 0.0;
            while s.t() < 1.0 {
                s.set_stop_time(Some(1.0));
                s.step().unwrap();
                assert!(s.t() - last <= 0.01 * (1.0 + 1e-12), "{}: step {}", m.name(), s.t() - last);
                last = s.t();
            }
            assert_eq!(s.t(), 1.0);
            assert!(s.step().is_err(), "stepping at the stop time must fail");
            let fixed = Options::new(1e-6, 1e-8).with_fixed_step(0.1);
            assert!(matches!(
                make(Riccati { analytic: true }, m, b, &[1.0], fixed),
                Err(SolverError::InvalidOption(_))
            ));
            assert!(make(Riccati { analytic: true }, m, b, &[1.0, 1.0], Options::default()).is_err());
        }
    }

    /// `y' = -y` in `n` uncoupled components, declared diagonal (a band of width 0).
    struct Diagonal(usize);
    impl OdeProblem for Diagonal {
        fn dim(&self) -> usize {
            self.0
        }
        fn rhs(&self, _: f64, y: &[f64], dy: &mut [f64]) {
            for (d, y) in dy.iter_mut().zip(y) {
                *d = -y;
            }
        }
        fn jacobian_structure(&self) -> crate::JacobianStructure {
            crate::JacobianStructure::Banded { lower: 0, upper: 0 }
        }
    }

    #[test]
    fn a_large_banded_problem_is_refused_dense_and_solved_sparse() {
        // 5000 unknowns: dense 5000 x 5000 matrices are beyond linalg::MAX_DENSE_DIM.
        let n = 5000;
        for b in [DiffsolBackend::Nalgebra, DiffsolBackend::Faer] {
            match make(Diagonal(n), DiffsolMethod::Bdf, b, &vec![1.0; n], Options::default()) {
                Err(SolverError::InvalidProblem(m)) => assert!(m.contains("diffsol.backend=faer-sparse"), "{m}"),
                other => panic!("{b:?}: {:?}", other.map(|_| ())),
            }
        }
        // On the sparse backend the band is passed as the pattern: y(1) = e^-1 (closed form).
        let opts = Options::new(1e-8, 1e-10);
        let mut s = make(Diagonal(n), DiffsolMethod::Bdf, DiffsolBackend::FaerSparse, &vec![1.0; n], opts).unwrap();
        integrate_to(&mut s, 1.0).unwrap();
        let exact = (-1.0f64).exp();
        assert!(s.y().iter().all(|&y| (y - exact).abs() < 1e-6), "{}", s.y()[0]);
    }

    /// `linear_solver` reaches the adapter: a storage the backend does not use is
    /// refused (it was ignored), the backend's own one and `auto` are taken.
    #[test]
    fn a_linear_solver_other_than_the_backends_is_refused() {
        use crate::options::LinearSolver;
        let n = 4;
        for (b, own) in [
            (DiffsolBackend::Nalgebra, LinearSolver::Dense),
            (DiffsolBackend::Faer, LinearSolver::Dense),
            (DiffsolBackend::FaerSparse, LinearSolver::Sparse),
        ] {
            for ls in LinearSolver::ALL {
                let opts = Options::new(1e-8, 1e-10).with_linear_solver(ls);
                let made = make(Diagonal(n), DiffsolMethod::Bdf, b, &vec![1.0; n], opts);
                if ls == LinearSolver::Auto || ls == own {
                    assert!(made.is_ok(), "{b:?} {ls:?}");
                } else {
                    match made {
                        Err(SolverError::InvalidOption(m)) => {
                            assert!(m.contains("diffsol.backend") && m.contains(ls.name()), "{m}");
                        }
                        other => panic!("{b:?} {ls:?}: {:?}", other.map(|_| ())),
                    }
                }
            }
        }
    }

    /// A right-hand side that becomes NaN for t > 0.5.
    struct Blowup;
    impl OdeProblem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = if t > 0.5 { f64::NAN } else { -y[0] };
        }
    }

    #[test]
    fn non_finite_right_hand_side_is_an_error_with_the_time_reached() {
        for (m, b) in cases() {
            let mut s = make(Blowup, m, b, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
            let err = integrate_to(&mut s, 2.0).unwrap_err();
            let t = err.time_reached().unwrap_or_else(|| panic!("{}: {err}", m.name()));
            assert!(t <= 0.5 + 1e-12, "{}: {err}", m.name());
        }
    }

    /// `y' = -y`, `0 = t (z - 1)`: at t = 0 every z is consistent (the algebraic
    /// equation does not depend on z there, so the given z = 0 is kept), for t > 0 the
    /// solution has z = 1.
    /// Every step from t = 0 therefore carries a correction of 1 in z whatever its size
    /// (the grinder's cutting onset at t1 in miniature, where the ramp multiplying the
    /// cutting law starts from zero).
    struct Degenerate;
    impl OdeProblem for Degenerate {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0];
            dy[1] = t * (y[1] - 1.0);
        }
        fn mass(&self) -> MassMatrix<'_> {
            MassMatrix::Diagonal(&[1.0, 0.0])
        }
    }

    /// The degenerate start fails at t = 0 with a typed error and consistent counters.
    /// Measured: every method's Newton iteration fails more than 10 times (the Jacobian,
    /// evaluated at t = 0, has a zero row for z) before its error test gets to see the
    /// jump; diffsol's limit of 40 consecutive error-test failures (`ErrorTestFailures`)
    /// is met on the grinder at t1, in validation/tests/diffsol.rs.
    #[test]
    fn a_degenerate_algebraic_start_fails_typed_at_t0_with_consistent_counters() {
        for (m, b) in cases() {
            let mut s = make(Degenerate, m, b, &[1.0, 0.0], Options::new(1e-6, 1e-8)).unwrap();
            let err = integrate_to(&mut s, 1.0).unwrap_err();
            let st = *s.stats();
            match err {
                SolverError::NewtonDivergence { t } => {
                    assert_eq!(t, 0.0, "{}: {err}", m.name());
                    assert!(st.newton_failures > 10, "{}: {st:?}", m.name());
                }
                SolverError::ErrorTestFailures { t, failures, .. } => {
                    assert_eq!(t, 0.0, "{}: {err}", m.name());
                    assert!(failures >= 40 && st.error_test_failures >= 40, "{}: {st:?}", m.name());
                }
                other => panic!("{}: {other:?}", m.name()),
            }
            assert_eq!(st.steps, 0, "{}: {st:?}", m.name());
            assert_eq!(st.rejected, st.error_test_failures + st.newton_failures, "{}: {st:?}", m.name());
        }
    }

    /// A right-hand side that panics for t > 0.5 (a bug in a user's problem, met inside
    /// diffsol's step).
    struct Panics;
    impl OdeProblem for Panics {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            assert!(t <= 0.5, "rhs called past 0.5");
            dy[0] = -y[0];
        }
    }

    #[test]
    fn a_panic_inside_diffsol_is_an_error_with_the_time_reached() {
        for (m, b) in cases() {
            let mut s = make(Panics, m, b, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
            let err = integrate_to(&mut s, 2.0).unwrap_err();
            let SolverError::External { t, solver, ref message } = err else { panic!("{}: {err:?}", m.name()) };
            assert!(t > 0.0 && t <= 0.5 && t == s.t(), "{}: {err}", m.name());
            assert_eq!(solver, m.name());
            assert!(message.contains("rhs called past 0.5"), "{}: {err}", m.name());
            assert_eq!(err.time_reached(), Some(t));
            // The stepper refuses to go on, with the same error, until it is restarted.
            assert_eq!(s.step().unwrap_err(), err);
            s.set_stop_time(Some(0.5));
            s.reinit(0.0, &[1.0]).unwrap();
            integrate_to(&mut s, 0.5).unwrap();
        }
    }

    #[test]
    fn registered_by_name() {
        for (m, b) in cases() {
            let info = crate::registry::method_info(m.name()).unwrap();
            assert_eq!((info.family, info.order, info.dae), ("diffsol", m.order(), true));
            let mut opts = Options::new(1e-8, 1e-10);
            opts.set("diffsol.backend", b.name()).unwrap();
            assert_eq!(opts.diffsol.backend, b);
            let mut s = crate::registry::build(m.name(), Riccati { analytic: false }, 0.0, &[1.0], opts).unwrap();
            integrate_to(&mut s, 1.0).unwrap();
            assert!(rel(s.y()[0], 0.5) < 1e-5, "{}: {}", m.name(), s.y()[0]);
            assert_eq!(s.method_name(), m.name());
        }
        assert_eq!(Options::default().diffsol.backend, DiffsolBackend::Nalgebra, "diffsol's own default");
        assert!(Options::default().set("diffsol.backend", "cuda").is_err());
    }

    /// The backends differ only in their linear algebra (nalgebra's LU pivots by rows,
    /// faer's dense one fully, faer's sparse one by rows after a column ordering), so on
    /// a well-conditioned problem they take the same steps and agree to rounding: the
    /// Scaled pair (stiff, diagonal mass) and the index-1 DAE, where any difference in
    /// how a backend's matrix or vector is read or written by the adapter (a transposed
    /// Jacobian, a wrong column, an entry missing from a sparse pattern) would change the
    /// steps or the answer.
    #[test]
    fn all_backends_take_the_same_steps() {
        for m in METHODS {
            let run = |b| {
                let mut s = make(Scaled, m, b, &[1.0, 0.0], Options::new(1e-7, 1e-9)).unwrap();
                integrate_to(&mut s, 1.0).unwrap();
                let mut d = make(Dae, m, b, &[1.0, 0.0], Options::new(1e-8, 1e-10)).unwrap();
                integrate_to(&mut d, 1.0).unwrap();
                (s.y().to_vec(), s.stats().steps, d.y().to_vec(), d.stats().steps)
            };
            let na = run(DiffsolBackend::Nalgebra);
            for b in [DiffsolBackend::Faer, DiffsolBackend::FaerSparse] {
                let fa = run(b);
                assert_eq!((na.1, na.3), (fa.1, fa.3), "{} {}: steps differ", m.name(), b.name());
                for (x, y) in na.0.iter().chain(&na.2).zip(fa.0.iter().chain(&fa.2)) {
                    assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{} {}: {na:?} vs {fa:?}", m.name(), b.name());
                }
            }
        }
    }
}
