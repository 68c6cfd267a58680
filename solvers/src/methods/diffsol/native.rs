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
