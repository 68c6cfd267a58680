//! Work counters that are exactly predictable, typed errors for bad input, and a
//! typed failure (not a panic) when the solution blows up.
//!
//! The predictions come from the algorithm as documented in
//! `solvers/src/methods/rosenbrock/mod.rs`: per step one Jacobian (analytic or
//! finite-difference) and one `∂f/∂t` at the step's start, one LU of `M/(hγ) - J`, and
//! one RHS call and one linear solve per stage, except that stage 1 reuses `f(t, y)`,
//! which is evaluated once at the start and once at the end of every accepted step.
//! So for `N` fixed steps of an `s`-stage method on a problem of dimension `n`:
//!
//! ```text
//! steps = N, rejected = 0, jac_evals = N, lu_decomps = N, linear_solves = N s,
//! rhs_evals = 1 + N s  (+ N n with a finite-difference Jacobian)
//!                      (+ N   for a non-autonomous problem without analytic ∂f/∂t)
//! ```
//!
//! Every count is also checked against the calls the problem itself saw
//! (`problems::Counting`), so the counters are honest as well as predictable.

use stickslip_solvers::registry::{self, MethodInfo};
use stickslip_solvers::{integrate_to, OdeProblem, Options, SolverError, Stats, Stepper};
use stickslip_validation::problems::{BlowUp, Counting, DecayingRotation, LinearSystem, ProtheroRobinson, Stripped};

fn rosenbrock_methods() -> Vec<&'static MethodInfo> {
    let ms: Vec<_> = registry::methods().filter(|m| m.family == "rosenbrock").collect();
    assert!(!ms.is_empty(), "no Rosenbrock method registered");
    ms
}

/// Stage counts of the methods (ROS3P: Lang & Verwer 2001, 3 stages, plus the fourth,
/// error-estimate stage of solvers/src/methods/rosenbrock/ros3p.rs;
/// RODAS4: Hairer & Wanner, 6 stages; Rodas5P: Steinebach 2023, 8 stages). For a
/// method not listed the count is read off one step's linear solves, and the other
/// counters are still checked against it.
fn published_stages(name: &str) -> Option<usize> {
    match name {
        "ros3p" => Some(4),
        "rodas4" => Some(6),
        "rodas5p" => Some(8),
        _ => None,
    }
}

/// Runs `N` fixed steps of `h` from 0 and returns the stats and the problem's own
/// count of RHS and Jacobian calls.
fn fixed_run<P: OdeProblem + 'static>(
    method: &str,
    problem: P,
    y0: &[f64],
    h: f64,
    n: usize,
) -> (Stats, usize, usize, f64) {
    let opts = Options::new(1e-6, 1e-8).with_fixed_step(h);
    let mut s = registry::build(method, Counting::new(problem), 0.0, y0, opts).unwrap();
    integrate_to(&mut s, h * n as f64).unwrap();
    let last_step = s.t() - s.t_prev();
    (*s.stats(), s.problem().rhs_calls(), s.problem().jac_calls(), last_step)
}

fn stages(m: &MethodInfo) -> usize {
    let (one, ..) = fixed_run(m.name, LinearSystem::non_stiff(), &[1.0, 0.0, 0.0], 0.125, 1);
    let s = one.linear_solves;
    if let Some(published) = published_stages(m.name) {
        assert_eq!(s, published, "{}: one step made {s} linear solves, the method has {published} stages", m.name);
    }
    s
}

/// The counters predicted for `n_steps` fixed steps (see the module doc).
fn predicted(n_steps: usize, s: usize, extra_rhs_per_step: usize) -> Stats {
    Stats {
        steps: n_steps,
        rejected: 0,
        rhs_evals: 1 + n_steps * (s + extra_rhs_per_step),
        jac_evals: n_steps,
        lu_decomps: n_steps,
        linear_solves: n_steps * s,
        newton_iters: 0,
        newton_failures: 0,
        error_test_failures: 0,
        guard_evals: 0,
    }
}

#[test]
fn linear_autonomous_with_analytic_jacobian() {
    // 16 steps of h = 1/8 (dyadic, so the times are exact and the last step lands
    // on t_end): extra RHS calls per step = 0.
    let n = 16;
    for m in rosenbrock_methods() {
        let s = stages(m);
        let (stats, rhs_calls, jac_calls, _) =
            fixed_run(m.name, LinearSystem::non_stiff(), &[1.0, -0.5, 2.0], 0.125, n);
        assert_eq!(stats, predicted(n, s, 0), "{}", m.name);
        assert_eq!(rhs_calls, stats.rhs_evals, "{}: RHS calls seen by the problem", m.name);
        assert_eq!(jac_calls, stats.jac_evals, "{}: Jacobian calls seen by the problem", m.name);
    }
}

#[test]
fn finite_difference_jacobian_adds_n_rhs_calls_per_step() {
    // The same run with the analytic Jacobian hidden: forward differences cost one
    // RHS call per column, n = 3 per step, counted in rhs_evals (DESIGN.md section 3:
    // "a finite-difference Jacobian's RHS calls are counted as RHS calls").
    let n = 16;
    for m in rosenbrock_methods() {
        let s = stages(m);
        let p = Stripped { inner: LinearSystem::non_stiff(), jacobian: false, time_derivative: true };
        let (stats, rhs_calls, jac_calls, _) = fixed_run(m.name, p, &[1.0, -0.5, 2.0], 0.125, n);
        assert_eq!(stats, predicted(n, s, 3), "{}", m.name);
        assert_eq!(rhs_calls, stats.rhs_evals, "{}: RHS calls seen by the problem", m.name);
        assert_eq!(jac_calls, stats.jac_evals, "{}: Jacobian calls seen by the problem", m.name);
    }
}

#[test]
fn non_autonomous_without_time_derivative_adds_one_rhs_call_per_step() {
    // Prothero–Robinson (n = 1, non-autonomous). With analytic ∂f/∂y and ∂f/∂t:
    // no extra calls; without ∂f/∂t: one forward difference in t per step; without
    // both: 1 + 1 per step.
    let n = 16;
    let pr = ProtheroRobinson::new(-50.0);
    for m in rosenbrock_methods() {
        let s = stages(m);
        for (jacobian, time_derivative, extra) in
            [(true, true, 0), (true, false, 1), (false, false, 2), (false, true, 1)]
        {
            let p = Stripped { inner: pr, jacobian, time_derivative };
            let (stats, rhs_calls, _, _) = fixed_run(m.name, p, &[0.0], 0.125, n);
            assert_eq!(
                stats,
                predicted(n, s, extra),
                "{}: jacobian {jacobian}, time derivative {time_derivative}",
                m.name
            );
            assert_eq!(rhs_calls, stats.rhs_evals, "{}: RHS calls seen by the problem", m.name);
        }
    }
}

#[test]
fn rejected_steps_reuse_the_jacobian_and_refactorise() {
    // Adaptive run with a fixed, far too large initial step (so no RHS calls go into
    // initial step selection) on the nonlinear problems::DecayingRotation at rtol
    // 1e-10: the first attempts are rejected. (Not the linear system: on a linear
    // autonomous problem ROS3P's error estimate is identically zero and it never
    // rejects, see testset.rs.) The module doc of rosenbrock/mod.rs says that after a rejection
    // f(t, y), J and ∂f/∂t are reused and only the matrix is refactorised, so with
    // A = accepted and R = rejected steps:
    //   jac_evals = A, lu_decomps = A + R, linear_solves = s (A + R),
    //   rhs_evals = 1 + (s - 1)(A + R) + A.
    for m in rosenbrock_methods() {
        let s = stages(m);
        let opts = Options::new(1e-10, 1e-12).with_h0(1.0);
        let p = Counting::new(DecayingRotation::default());
        let mut st = registry::build(m.name, p, 0.0, &[1.5, 0.0], opts).unwrap();
        integrate_to(&mut st, 2.0).unwrap();
        let c = *st.stats();
        let (a, r) = (c.steps, c.rejected);
        assert!(r > 0, "{}: the test needs rejections (h0 = 1 at rtol 1e-10)", m.name);
        assert_eq!(c.jac_evals, a, "{}: {c:?}", m.name);
        assert_eq!(c.lu_decomps, a + r, "{}: {c:?}", m.name);
        assert_eq!(c.linear_solves, s * (a + r), "{}: {c:?}", m.name);
        assert_eq!(c.rhs_evals, 1 + (s - 1) * (a + r) + a, "{}: {c:?}", m.name);
        assert_eq!(st.problem().rhs_calls(), c.rhs_evals, "{}", m.name);
    }
}

#[test]
fn fixed_step_runs_take_exactly_n_steps_of_size_h() {
    // Options::fixed_step promises "every step has size h; the last step is shortened
    // to hit a stop time". With t_end = N h there is nothing to shorten: N steps, the
    // last of size h (up to rounding). Non-dyadic h accumulates rounding in t, which
    // must not change the step count (expected values: N steps of size h, by the
    // definition of a fixed-step run).
    //
    // At the time of writing this fails for h = 0.025 (N = 80) and h = 0.0125
    // (N = 160): after N - 1 steps t is a few ulps short of t_end - h, so
    // stepper::clamp_to_stop (which treats only a remainder within 4 eps |t_end| as
    // "hitting" the stop) sees t + h < t_end - 4 eps t_end and t + 1.1 h > t_end, and
    // splits the last step into two halves: N + 1 steps, the last of size h/2. That is
    // extra work and, in the stiff regime where the global error is the last step's
    // local error, a different error (orders.rs uses dyadic h so as not to measure it).
    let mut wrong = Vec::new();
    for m in rosenbrock_methods() {
        for (h, n) in [(0.1, 10), (0.01, 100), (0.025, 80), (0.0125, 160), (0.02, 100), (1.0 / 3.0, 9), (0.001, 1000)] {
            let (stats, _, _, last) = fixed_run(m.name, LinearSystem::non_stiff(), &[1.0, -0.5, 2.0], h, n);
            if stats.steps != n || (last - h).abs() > 1e-9 * h {
                wrong.push(format!("{}: h = {h}, N = {n}: {} steps, last of size {last:.6e}", m.name, stats.steps));
            }
        }
    }
    assert!(wrong.is_empty(), "fixed-step runs that did not take N steps of size h:\n{}", wrong.join("\n"));
}

#[test]
fn bad_options_are_typed_invalid_option_errors() {
    // SolverError::InvalidOption for rtol <= 0 or NaN (Options::validate), and for an
    // end time not after the current time (options::validate_interval).
    for m in rosenbrock_methods() {
        for rtol in [0.0, -1e-6, f64::NAN] {
            let r = registry::build(m.name, LinearSystem::non_stiff(), 0.0, &[1.0, 0.0, 0.0], Options::new(rtol, 1e-8));
            assert!(matches!(r, Err(SolverError::InvalidOption(_))), "{}: rtol = {rtol}: {:?}", m.name, r.err());
        }
        let opts = Options::new(1e-6, 1e-8);
        let mut s = registry::build(m.name, LinearSystem::non_stiff(), 1.0, &[1.0, 0.0, 0.0], opts).unwrap();
        for t_end in [0.5, 1.0, f64::NAN] {
            let r = integrate_to(&mut s, t_end);
            assert!(matches!(r, Err(SolverError::InvalidOption(_))), "{}: t_end = {t_end}: {r:?}", m.name);
        }
        // The refused calls did no work.
        assert_eq!(s.stats().steps, 0);
    }
}

#[test]
fn bad_initial_values_are_typed_invalid_problem_errors() {
    // SolverError::InvalidProblem for a non-finite or wrong-sized y0 (stepper::check_state).
    for m in rosenbrock_methods() {
        for y0 in [vec![f64::NAN, 0.0, 0.0], vec![0.0, f64::INFINITY, 0.0], vec![1.0, 0.0]] {
            let r = registry::build(m.name, LinearSystem::non_stiff(), 0.0, &y0, Options::new(1e-6, 1e-8));
            assert!(matches!(r, Err(SolverError::InvalidProblem(_))), "{}: y0 = {y0:?}: {:?}", m.name, r.err());
        }
        // reinit checks the same way.
        let mut s = registry::build(m.name, LinearSystem::non_stiff(), 0.0, &[1.0, 0.0, 0.0], Options::new(1e-6, 1e-8))
            .unwrap();
        assert!(matches!(s.reinit(0.0, &[f64::NAN, 0.0, 0.0]), Err(SolverError::InvalidProblem(_))));
    }
}

#[test]
fn blow_up_is_a_typed_error_at_the_time_reached() {
    // y' = y², y(0) = 1 has the exact solution 1/(1 - t), infinite at t = 1, so an
    // integration to t = 2 cannot succeed. It must end in an error that carries the
    // time reached. The numerical solution behaves like 1/(t* - t) with a blow-up time
    // t* that differs from 1 by the accumulated relative error, O(rtol) = O(1e-6), so
    // the time reached may pass 1 by that much but no more: we allow 10 rtol = 1e-5.
    // (Observed: step-size underflow at 1 + 6.2e-7 for ros3p, 1 + 2.2e-8 for rodas4,
    // 1 + 3.6e-7 for rodas5p, with y ~ 1e12..1e13.) It should also not give up early:
    // t > 0.999.
    for m in rosenbrock_methods() {
        let mut s = registry::build(m.name, BlowUp, 0.0, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
        let r = integrate_to(&mut s, 2.0);
        let err = r.expect_err("integrating y' = y² past t = 1 must fail");
        let t = err.time_reached().unwrap_or_else(|| panic!("{}: error without a time: {err:?}", m.name));
        println!("{:>8}: {err} (t = {t}, steps {}, y = {:e})", m.name, s.stats().steps, s.y()[0]);
        assert!(t < 1.0 + 1e-5, "{}: reached t = {t}, past the singularity at 1", m.name);
        assert!(t > 0.999, "{}: gave up at t = {t}, well before the singularity", m.name);
        assert_eq!(s.t(), t, "{}: the stepper's time and the error's time differ", m.name);
    }
}
