//! Native diffsol: the test-set problems solved with diffsol's own `OdeBuilder` closure
//! API, as diffsol's README and examples do it, on its nalgebra backend (its default)
//! and on faer. The closures evaluate our models' functions: the right-hand side, and
//! the Jacobian-vector product `J v` from the model's analytic Jacobian (what a user
//! with a hand-written Jacobian passes to `rhs_implicit`). Nothing of our solvers is
//! involved: diffsol builds its Jacobian from those products, chooses its own first step
//! and controls the error as it does.
//!
//! The one departure from diffsol's defaults is its two limits, which a user meets on
//! these problems and then raises: the step limit (5000 by default; OREGO and VDPOL need
//! more at tight tolerances) is lifted, and the absolute minimum step (machine epsilon,
//! which ROBER's first steps of about 1e-19 s fall below) is lowered to the smallest
//! positive double, as in our adapters (`solvers/src/methods/diffsol`).

use std::cell::{Cell, RefCell};

use diffsol::{OdeBuilder, OdeSolverMethod, OdeSolverStopReason, VectorRef};
use diffsol_la::MatrixRef;
use stickslip_models::ModelInstance;
use stickslip_solvers::methods::diffsol::{Backend, Faer, Nalgebra};
use stickslip_solvers::options::DiffsolBackend;
use stickslip_solvers::DenseMatrix;

/// What a native run did.
#[derive(Debug, Clone, PartialEq)]
pub struct NativeRun {
    /// Final state at the model's `t_end`.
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
}

/// Solves `inst` (an ODE with an identity mass matrix and an analytic Jacobian: the
/// test-set problems HIRES, ROBER, OREGO, VDPOL) from its `t0` to its `t_end` with
/// diffsol's BDF on `backend`, at `rtol` and the per-component `atol`.
///
/// # Errors
/// diffsol's error, as text; a model without an analytic Jacobian.
pub fn solve_bdf(inst: &ModelInstance, backend: DiffsolBackend, rtol: f64, atol: &[f64]) -> Result<NativeRun, String> {
    match backend {
        DiffsolBackend::Nalgebra => solve::<Nalgebra>(inst, rtol, atol),
        DiffsolBackend::Faer => solve::<Faer>(inst, rtol, atol),
    }
}

fn solve<B: Backend>(inst: &ModelInstance, rtol: f64, atol: &[f64]) -> Result<NativeRun, String>
where
    for<'b> &'b B::V: VectorRef<B::V>,
    for<'b> &'b B::M: MatrixRef<B::M>,
{
    let model = &inst.problem;
    let n = inst.y0.len();
    let y0 = inst.y0.clone();
    let jac = RefCell::new(DenseMatrix::zeros(n, n));
    let (rhs_evals, jac_products) = (Cell::new(0), Cell::new(0));
    let mut problem = OdeBuilder::<B::M>::new()
        .t0(inst.t0)
        .rtol(rtol)
        .atol(atol.iter().copied())
        .rhs_implicit(
            |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
                rhs_evals.set(rhs_evals.get() + 1);
                model.rhs(t, x, y);
            },
            |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                jac_products.set(jac_products.get() + 1);
                let mut j = jac.borrow_mut();
                j.fill_zero();
                let analytic = model.jacobian(t, x, &mut j);
                assert!(analytic, "the native diffsol driver needs an analytic Jacobian");
                j.mul_vec(v, y);
            },
        )
        .init(move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0), n)
        .build()
        .map_err(|e| e.to_string())?;
    problem.ode_options.max_number_timesteps = usize::MAX;
    problem.ode_options.min_timestep = f64::MIN_POSITIVE;
    let mut solver = problem.bdf::<B::Lu>().map_err(|e| e.to_string())?;
    let h0 = solver.state().h;
    solver.set_stop_time(inst.t_end).map_err(|e| e.to_string())?;
    loop {
        match solver.step().map_err(|e| e.to_string())? {
            OdeSolverStopReason::TstopReached => break,
            OdeSolverStopReason::InternalTimestep | OdeSolverStopReason::RootFound(..) => {}
        }
    }
    let st = solver.get_statistics().clone();
    let y = B::slice(solver.state().y).to_vec();
    Ok(NativeRun {
        y,
        h0,
        steps: st.number_of_steps,
        error_test_failures: st.number_of_error_test_failures,
        newton_iters: st.number_of_nonlinear_solver_iterations,
        lu_setups: st.number_of_linear_solver_setups,
        rhs_evals: rhs_evals.get(),
        jac_products: jac_products.get(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use stickslip_solvers::{integrate_to, registry, Stepper};

    /// The adapter (`diffsol-bdf`) reproduces native diffsol step for step when it starts
    /// from the same first step (the adapter's own default is our HINIT, diffsol's is its
    /// own heuristic; everything after the first step is diffsol's in both): same accepted
    /// steps, error-test failures and Newton iterations, and the same final state to
    /// rounding, on HIRES at rtol 1e-6 with the model's default atol, on both backends.
    #[test]
    fn the_adapter_reproduces_native_diffsol_step_for_step() {
        for backend in [DiffsolBackend::Nalgebra, DiffsolBackend::Faer] {
            let inst = crate::model("hires");
            let rtol = 1e-6;
            let opts = inst.default_options(rtol);
            let atol = opts.atol_vector(inst.y0.len());
            let native = solve_bdf(&inst, backend, rtol, &atol).unwrap();
            let mut opts = opts.with_h0(native.h0);
            opts.diffsol.backend = backend;
            let inst = crate::model("hires");
            let mut s = registry::build("diffsol-bdf", inst.problem, inst.t0, &inst.y0, opts).unwrap();
            integrate_to(&mut s, inst.t_end).unwrap();
            let st = *s.stats();
            println!("{backend:?}: native {native:?}\n  adapter {st:?}");
            assert_eq!(
                (st.steps, st.error_test_failures, st.newton_iters),
                (native.steps, native.error_test_failures, native.newton_iters),
                "{backend:?}"
            );
            for (a, b) in s.y().iter().zip(&native.y) {
                assert!((a - b).abs() <= 1e-10 * b.abs().max(1e-10), "{backend:?}: {:?} vs {:?}", s.y(), native.y);
            }
        }
    }
}
