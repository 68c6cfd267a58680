//! Native diffsol on a catalog model: [`stickslip_solvers::methods::diffsol::native`]
//! (diffsol's BDF through its own `OdeBuilder` closure API, as its README and examples do
//! it, on nalgebra, faer or sparse faer) from the model's `t0` and `y0` to its `t_end`.

use stickslip_models::ModelInstance;
use stickslip_solvers::methods::diffsol::native;
pub use stickslip_solvers::methods::diffsol::native::{NativeError, NativeRun};
use stickslip_solvers::options::DiffsolBackend;

/// Solves `inst` (an ODE with an identity mass matrix and an analytic Jacobian: the
/// test-set problems HIRES, ROBER, OREGO, VDPOL, POLLU, and the stick–slip grinder and
/// belt, restarted at every switch) from its `t0` to its `t_end` with diffsol's BDF on
/// `backend`, at `rtol` and the per-component `atol`; returns the run and its switch
/// times (none for a smooth model).
///
/// # Errors
/// As [`stickslip_solvers::methods::diffsol::native::solve_bdf_hybrid`].
pub fn solve_bdf(
    inst: &mut ModelInstance,
    backend: DiffsolBackend,
    rtol: f64,
    atol: &[f64],
) -> Result<(NativeRun, Vec<f64>), NativeError> {
    let (t0, t_end) = (inst.t0, inst.t_end);
    let h = native::solve_bdf_hybrid(&mut *inst.problem, t0, &inst.y0, t_end, backend, rtol, atol)?;
    Ok((h.run, h.switch_times))
}

#[cfg(test)]
mod tests {
    use super::*;
    use stickslip_solvers::{integrate_to, registry, Stepper};

    /// The adapter (`diffsol-bdf`) reproduces native diffsol step for step when it starts
    /// from the same first step (the adapter's own default is our HINIT, diffsol's is its
    /// own heuristic; everything after the first step is diffsol's in both): same accepted
    /// steps, error-test failures and Newton iterations, and the same final state to
    /// rounding, on HIRES at rtol 1e-6 with the model's default atol, on every backend
    /// (on the sparse one the adapter hands diffsol the declared pattern, native diffsol
    /// finds it by probing the closures).
    #[test]
    fn the_adapter_reproduces_native_diffsol_step_for_step() {
        for backend in [DiffsolBackend::Nalgebra, DiffsolBackend::Faer, DiffsolBackend::FaerSparse] {
            let inst = crate::model("hires");
            let rtol = 1e-6;
            let opts = inst.default_options(rtol);
            let atol = opts.atol_vector(inst.y0.len());
            let (native, _) = solve_bdf(&mut crate::model("hires"), backend, rtol, &atol).unwrap();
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
