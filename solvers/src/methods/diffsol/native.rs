//! diffsol run natively, as its own users run it: the baseline of the speed comparisons
//! (issue 12). Not a [`crate::Stepper`] and not registered: a problem is handed to diffsol's
//! own `OdeBuilder` closure API, as diffsol's README and examples do it, on its nalgebra
//! backend (its default) or on faer, and diffsol's BDF integrates it from `t0` to `t_end`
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

use super::backend::{Backend, Faer, Nalgebra};
use crate::events::crosses;
use crate::hybrid::{HybridSystem, Transition};
use crate::linalg::DenseMatrix;
use crate::options::DiffsolBackend;
use crate::problem::OdeProblem;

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
    let n = y0.len();
    if !problem.mass().is_identity() {
        return Err(NativeError::NotAnOde);
    }
    if !problem.jacobian(t0, y0, &mut DenseMatrix::zeros(n, n)) {
        return Err(NativeError::NoAnalyticJacobian);
    }
    match backend {
        DiffsolBackend::Nalgebra => solve::<Nalgebra, P>(problem, t0, y0, t_end, rtol, atol),
        DiffsolBackend::Faer => solve::<Faer, P>(problem, t0, y0, t_end, rtol, atol),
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
    let jac = RefCell::new(DenseMatrix::zeros(n, n));
    let (rhs_evals, jac_products) = (Cell::new(0), Cell::new(0));
    let mut ode = OdeBuilder::<B::M>::new()
        .t0(t0)
        .rtol(rtol)
        .atol(atol.iter().copied())
        .rhs_implicit(
            |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
                rhs_evals.set(rhs_evals.get() + 1);
                problem.rhs(t, x, y);
            },
            |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                jac_products.set(jac_products.get() + 1);
                let mut j = jac.borrow_mut();
                j.fill_zero();
                problem.jacobian(t, x, &mut j);
                j.mul_vec(v, y);
            },
        )
        .init(|_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(y0), n)
        .build()
        .map_err(err)?;
    ode.ode_options.max_number_timesteps = usize::MAX;
    ode.ode_options.min_timestep = f64::MIN_POSITIVE;
    let mut solver = ode.bdf::<B::Lu>().map_err(err)?;
    let h0 = solver.state().h;
    solver.set_stop_time(t_end).map_err(err)?;
    loop {
        match solver.step().map_err(err)? {
            OdeSolverStopReason::TstopReached => break,
            OdeSolverStopReason::InternalTimestep | OdeSolverStopReason::RootFound(..) => {}
        }
    }
    let st = solver.get_statistics().clone();
    let y = B::slice(solver.state().y).to_vec();
    let wall_s = start.elapsed().as_secs_f64();
    Ok(NativeRun {
        y,
        h0,
        steps: st.number_of_steps,
        error_test_failures: st.number_of_error_test_failures,
        newton_iters: st.number_of_nonlinear_solver_iterations,
        lu_setups: st.number_of_linear_solver_setups,
        rhs_evals: rhs_evals.get(),
        jac_products: jac_products.get(),
        wall_s,
    })
}

/// What a native hybrid run did: the final state, the switch times, and the work summed
/// over the restarts.
#[derive(Debug, Clone, PartialEq)]
pub struct NativeHybridRun {
    /// The summed counters and the final state (`h0` is the first start's).
    pub run: NativeRun,
    /// Times of the mode switches, in order.
    pub switch_times: Vec<f64>,
}

/// Solves the hybrid system `sys` from `(t0, y0)` to `t_end` as a diffsol user does it:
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
    let n = y0.len();
    if !sys.mass().is_identity() {
        return Err(NativeError::NotAnOde);
    }
    if !sys.jacobian(t0, y0, &mut DenseMatrix::zeros(n, n)) {
        return Err(NativeError::NoAnalyticJacobian);
    }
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
        };
        y.clone_from(&piece.y);
        match &mut total {
            None => total = Some(piece),
            Some(acc) => {
                acc.steps += piece.steps;
                acc.error_test_failures += piece.error_test_failures;
                acc.newton_iters += piece.newton_iters;
                acc.lu_setups += piece.lu_setups;
                acc.rhs_evals += piece.rhs_evals;
                acc.jac_products += piece.jac_products;
            }
        }
        let Some((t_root, fired)) = root else { break };
        t = t_root;
        if fired.is_empty() {
            continue;
        }
        let before = sys.mode();
        match sys.transition(t, &mut y, &fired).map_err(|e| NativeError::Diffsol(e.to_string()))? {
            Transition::Switch(m) => {
                if m != before {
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
/// the guards that crossed in their direction there.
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
    let n = y0.len();
    let m = sys.event_count();
    let err = |e: diffsol::error::DiffsolError| NativeError::Diffsol(e.to_string());
    let jac = RefCell::new(DenseMatrix::zeros(n, n));
    let (rhs_evals, jac_products) = (Cell::new(0), Cell::new(0));
    let mut ode = OdeBuilder::<B::M>::new()
        .t0(t0)
        .rtol(rtol)
        .atol(atol.iter().copied())
        .rhs_implicit(
            |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
                rhs_evals.set(rhs_evals.get() + 1);
                sys.rhs(t, x, y);
            },
            |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                jac_products.set(jac_products.get() + 1);
                let mut j = jac.borrow_mut();
                j.fill_zero();
                sys.jacobian(t, x, &mut j);
                j.mul_vec(v, y);
            },
        )
        .init(|_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(y0), n)
        // A mode without guards gets one constant root function (diffsol needs at
        // least one, and a zero would count as a root at every step).
        .root(
            |x: &[f64], _p: &[f64], t: f64, g: &mut [f64]| {
                if m == 0 {
                    g[0] = 1.0;
                } else {
                    sys.eval_events(t, x, g);
                }
            },
            m.max(1),
        )
        .build()
        .map_err(err)?;
    ode.ode_options.max_number_timesteps = usize::MAX;
    ode.ode_options.min_timestep = f64::MIN_POSITIVE;
    let mut solver = ode.bdf::<B::Lu>().map_err(err)?;
    let h0 = solver.state().h;
    solver.set_stop_time(t_end).map_err(err)?;
    let (mut g_lo, mut g_hi) = (vec![0.0; m], vec![0.0; m]);
    sys.eval_events(t0, y0, &mut g_lo);
    let root = loop {
        match solver.step().map_err(err)? {
            OdeSolverStopReason::TstopReached => break None,
            OdeSolverStopReason::InternalTimestep => {
                let st = solver.state();
                sys.eval_events(st.t, B::slice(st.y), &mut g_lo);
            }
            OdeSolverStopReason::RootFound(t_root, _) => {
                let y_root = solver.interpolate(t_root).map_err(err)?;
                sys.eval_events(t_root, B::slice(&y_root), &mut g_hi);
                let fired: Vec<usize> = (0..m).filter(|&i| crosses(sys.direction(i), g_lo[i], g_hi[i])).collect();
                break Some((t_root, fired, B::slice(&y_root).to_vec()));
            }
        }
    };
    let st = solver.get_statistics().clone();
    let (y, root) = match root {
        None => (B::slice(solver.state().y).to_vec(), None),
        Some((t_root, fired, y_root)) => (y_root, Some((t_root, fired))),
    };
    let run = NativeRun {
        y,
        h0,
        steps: st.number_of_steps,
        error_test_failures: st.number_of_error_test_failures,
        newton_iters: st.number_of_nonlinear_solver_iterations,
        lu_setups: st.number_of_linear_solver_setups,
        rhs_evals: rhs_evals.get(),
        jac_products: jac_products.get(),
        wall_s: 0.0,
    };
    Ok((run, root))
}
