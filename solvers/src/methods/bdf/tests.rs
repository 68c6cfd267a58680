//! Unit tests of the BDF stepper (validation against references is in
//! `validation/tests/bdf.rs`).

use super::{Bdf, BdfOptions, MAX_ORDER};
use crate::test_problems::{max_diff, Riccati};
use crate::{integrate_to, DenseMatrix, MassMatrix, OdeProblem, Options, SolverError, Stepper};
use std::cell::Cell;

/// A stiff linear system with known solution: y1' = -y1 + y2, y2' = -1000 (y2 - cos t) - sin t.
/// y2 = cos t exactly from y2(0) = 1; y1 then solves y1' = -y1 + cos t.
/// With y1(0) = 1/2: y1 = (cos t + sin t)/2. Counts its right-hand-side calls.
struct StiffLinear {
    calls: Cell<usize>,
    analytic: bool,
}
impl OdeProblem for StiffLinear {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.calls.set(self.calls.get() + 1);
        dy[0] = -y[0] + y[1];
        dy[1] = -1000.0 * (y[1] - t.cos()) - t.sin();
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
        if !self.analytic {
            return false;
        }
        jac[(0, 0)] = -1.0;
        jac[(0, 1)] = 1.0;
        jac[(1, 1)] = -1000.0;
        true
    }
}

fn stiff_exact(t: f64) -> [f64; 2] {
    [0.5 * (t.cos() + t.sin()), t.cos()]
}

/// The same system with y2 algebraic: 0 = cos t - y2 (mass diag(1, 0)).
struct StiffDae;
const DAE_MASS: [f64; 2] = [1.0, 0.0];
impl OdeProblem for StiffDae {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] + y[1];
        dy[1] = t.cos() - y[1];
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Diagonal(&DAE_MASS)
    }
}

/// y' = A y with a dense, non-diagonal, non-singular mass matrix: M y' = M A y.
struct DenseMass {
    m: DenseMatrix,
}
impl OdeProblem for DenseMass {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        // A = [[-1, 2], [-2, -1]]: y = e^{-t} (cos 2t, -sin 2t) from (1, 0).
        let ay = [-y[0] + 2.0 * y[1], -2.0 * y[0] - y[1]];
        self.m.mul_vec(&ay, dy);
    }
    fn is_autonomous(&self) -> bool {
        true
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Dense(&self.m)
    }
}

#[test]
fn adaptive_run_meets_the_tolerance() {
    for rtol in [1e-4, 1e-7, 1e-10] {
        let mut s = Bdf::new(Riccati, 0.0, &[1.0], Options::new(rtol, rtol)).unwrap();
        integrate_to(&mut s, 10.0).unwrap();
        let err = (s.y()[0] - 1.0 / 11.0).abs();
        assert!(err < 20.0 * rtol, "rtol {rtol:e}: error {err:e}");
        assert_eq!(s.t(), 10.0);
        let st = s.stats();
        assert!(st.steps > 5 && st.jac_evals >= 1 && st.lu_decomps >= st.jac_evals, "{st:?}");
    }
}

#[test]
fn stiff_problem_with_finite_differences_counts_every_rhs_call() {
    for analytic in [true, false] {
        let p = StiffLinear { calls: Cell::new(0), analytic };
        let mut s = Bdf::new(p, 0.0, &[0.5, 1.0], Options::new(1e-8, 1e-10)).unwrap();
        integrate_to(&mut s, 5.0).unwrap();
        let err = max_diff(s.y(), &stiff_exact(5.0));
        assert!(err < 1e-6, "analytic {analytic}: error {err:e}");
        let st = *s.stats();
        assert_eq!(st.rhs_evals, s.problem().calls.get(), "analytic {analytic}: {st:?}");
        // Stiff (λ = -1000 over 5 time units) yet few steps: the method is implicit.
        assert!(st.steps < 1000, "{st:?}");
        // Every Newton iteration is one solve; and at least one RHS call each.
        assert_eq!(st.newton_iters, st.linear_solves);
        assert!(st.rhs_evals >= st.newton_iters);
        // Jacobian reuse: a constant Jacobian is evaluated far less than once per step.
        assert!(st.jac_evals * 10 <= st.steps, "{st:?}");
    }
}

#[test]
fn index_one_dae_with_diagonal_mass() {
    let mut s = Bdf::new(StiffDae, 0.0, &[0.5, 1.0], Options::new(1e-8, 1e-10)).unwrap();
    integrate_to(&mut s, 5.0).unwrap();
    let err = max_diff(s.y(), &stiff_exact(5.0));
    assert!(err < 1e-6, "error {err:e}, y = {:?}", s.y());
}

#[test]
fn inconsistent_algebraic_start_is_projected() {
    // y2 should be cos 0 = 1; start it at 3. The restart projects it onto the constraint.
    let s = Bdf::new(StiffDae, 0.0, &[0.5, 3.0], Options::new(1e-8, 1e-10)).unwrap();
    assert!((s.y()[1] - 1.0).abs() < 1e-12, "{:?}", s.y());
    assert_eq!(s.y()[0], 0.5);
    let mut s = s;
    integrate_to(&mut s, 1.0).unwrap();
    assert!(max_diff(s.y(), &stiff_exact(1.0)) < 1e-6);
}

#[test]
fn dense_nonsingular_mass_matrix() {
    let m = DenseMatrix::from_rows(&[&[2.0, 1.0], &[0.5, 3.0]]);
    let mut s = Bdf::new(DenseMass { m }, 0.0, &[1.0, 0.0], Options::new(1e-9, 1e-11)).unwrap();
    integrate_to(&mut s, 2.0).unwrap();
    let e = (-2.0f64).exp();
    let exact = [e * 4f64.cos(), -e * 4f64.sin()];
    assert!(max_diff(s.y(), &exact) < 1e-7, "{:?} vs {exact:?}", s.y());
}

/// Fixed order k from exact past values, fixed steps: the error falls like h^k.
#[test]
fn fixed_order_from_exact_history_converges_with_order_k() {
    let exact = |t: f64| 1.0 / (1.0 + t);
    for k in 1..=MAX_ORDER {
        let errs: Vec<f64> = [32usize, 64, 128]
            .iter()
            .map(|&steps| {
                let h = 1.0 / steps as f64;
                let opts = Options::new(1.0, 1.0).with_fixed_step(h);
                let mut s = Bdf::with_options(Riccati, 0.0, &[1.0], opts, BdfOptions::fixed(k)).unwrap();
                let past: Vec<f64> = (1..=k).map(|i| exact(-(i as f64) * h)).collect();
                s.set_history(h, &past).unwrap();
                integrate_to(&mut s, 1.0).unwrap();
                assert_eq!(s.stats().steps, steps);
                assert_eq!(s.current_order(), k);
                (s.y()[0] - 0.5).abs()
            })
            .collect();
        let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("k = {k}: errors {errs:?}, orders {orders:?}");
        for p in &orders {
            assert!((p - k as f64).abs() < 0.3, "k = {k}: errors {errs:?}, orders {orders:?}");
        }
    }
}

/// The NDF variant at fixed order k from exact history and fixed steps, against the
/// published coefficients (Shampine & Reichelt 1997, eq. 2.4 and Table 1:
/// κ = -0.1850, -1/9, -0.0823, -0.0415; γ_k = Σ_{j<=k} 1/j). Its residual constant is
/// `κ_k γ_k + 1/(k+1)` against the BDF's `1/(k+1)`, so by hand:
/// - the global error (LMM theory: error constant over σ(1) = 1 for both) is
///   `1 + (k+1) κ_k γ_k` = 0.6300, 0.5000, 0.3965, 0.5677 times the BDF's;
/// - the error of one step from exact past values (the residual over the coefficient
///   of `y_n`, `(1 - κ_k) γ_k` against `γ_k`) is that divided by `1 - κ_k`:
///   0.5316, 0.4500, 0.3663, 0.5451 times the BDF's, the factor the error estimate
///   is scaled with.
///
/// Both ratios hold to leading order in h (the next term is ~1% at these h). Had
/// the corrector kept the BDF's leading coefficient, both would be 1.
#[test]
fn ndf_has_order_k_and_the_published_error_constants() {
    let exact = |t: f64| 1.0 / (1.0 + t);
    let global = [0.6300, 0.5000, 0.3965, 0.5677];
    let local = [0.5316, 0.4500, 0.3663, 0.5451];
    let error = |k: usize, steps: usize, t_end: f64, ndf: bool| {
        let h = 1.0 / steps as f64;
        let opts = Options::new(1.0, 1.0).with_fixed_step(h);
        let bdf = BdfOptions { ndf, ..BdfOptions::fixed(k) };
        let mut s = Bdf::with_options(Riccati, 0.0, &[1.0], opts, bdf).unwrap();
        let past: Vec<f64> = (1..=k).map(|i| exact(-(i as f64) * h)).collect();
        s.set_history(h, &past).unwrap();
        integrate_to(&mut s, t_end).unwrap();
        s.y()[0] - exact(t_end)
    };
    for k in 1..=4 {
        let (e1, e2) = (error(k, 128, 1.0, true), error(k, 256, 1.0, true));
        let order = (e1 / e2).log2();
        let ratio = e2 / error(k, 256, 1.0, false);
        let h = 1.0 / 512.0;
        let one_step = error(k, 512, h, true) / error(k, 512, h, false);
        println!("k = {k}: NDF order {order:.3}, global ratio {ratio:.4}, one-step ratio {one_step:.4}");
        assert!((order - k as f64).abs() < 0.1, "k = {k}: order {order}");
        assert!((ratio / global[k - 1] - 1.0).abs() < 0.03, "k = {k}: global ratio {ratio}");
        assert!((one_step / local[k - 1] - 1.0).abs() < 0.03, "k = {k}: one-step ratio {one_step}");
    }
}

/// Adaptive NDF runs meet the tolerance like the BDF ones (the error estimate is
/// scaled with the NDF's error constant, not left at the BDF's).
#[test]
fn adaptive_ndf_run_meets_the_tolerance() {
    for rtol in [1e-4, 1e-7, 1e-10] {
        let mut opts = Options::new(rtol, rtol);
        opts.bdf.ndf = true;
        let p = StiffLinear { calls: Cell::new(0), analytic: true };
        let mut s = Bdf::new(p, 0.0, &[0.5, 1.0], opts).unwrap();
        integrate_to(&mut s, 10.0).unwrap();
        let err = max_diff(s.y(), &stiff_exact(10.0));
        println!("rtol {rtol:e}: error {err:e}, steps {}", s.stats().steps);
        assert!(err < 100.0 * rtol, "rtol {rtol:e}: error {err:e}");
    }
}

/// `bdf.newton_coef` reaches the corrector: a tighter coefficient iterates more
/// per step (more Newton iterations per attempted step on the nonlinear Riccati
/// test problem), and either setting meets the tolerance against its closed form
/// `y(10) = 1/11`.
#[test]
fn newton_coefficient_tightens_the_corrector() {
    let run = |coef: f64| {
        let mut opts = Options::new(1e-8, 1e-8);
        opts.bdf.newton_coef = coef;
        let mut s = Bdf::new(Riccati, 0.0, &[1.0], opts).unwrap();
        integrate_to(&mut s, 10.0).unwrap();
        assert!((s.y()[0] - 1.0 / 11.0).abs() < 20.0 * 1e-8, "coef {coef}: {}", s.y()[0]);
        let st = *s.stats();
        st.newton_iters as f64 / (st.steps + st.rejected) as f64
    };
    let (loose, tight) = (run(0.1), run(1e-3));
    assert!(tight > loose, "iterations per attempt: {tight} at 1e-3 against {loose} at 0.1");
}

#[test]
fn dense_output_matches_the_step_ends_and_is_accurate_inside() {
    let mut s = Bdf::new(Riccati, 0.0, &[1.0], Options::new(1e-9, 1e-9)).unwrap();
    s.set_stop_time(Some(5.0));
    let mut out = [0.0];
    let mut worst: f64 = 0.0;
    while s.t() < 5.0 {
        let y_prev = s.y()[0];
        let t_prev = s.t();
        s.step().unwrap();
        assert_eq!(s.t_prev(), t_prev);
        s.interpolate(t_prev, &mut out).unwrap();
        assert!((out[0] - y_prev).abs() <= 1e-12 * y_prev.abs().max(1.0), "start of step");
        s.interpolate(s.t(), &mut out).unwrap();
        assert_eq!(out[0], s.y()[0]);
        let tm = 0.5 * (s.t_prev() + s.t());
        s.interpolate(tm, &mut out).unwrap();
        worst = worst.max((out[0] - 1.0 / (1.0 + tm)).abs());
    }
    assert!(worst < 1e-7, "dense output error {worst:e}");
    assert!(matches!(s.interpolate(6.0, &mut out), Err(SolverError::OutsideStep { .. })));
}

#[test]
fn order_rises_and_reinit_restarts_at_order_one() {
    let mut s = Bdf::new(Riccati, 0.0, &[1.0], Options::new(1e-10, 1e-10)).unwrap();
    s.set_stop_time(Some(100.0));
    let mut highest = 1;
    for _ in 0..200 {
        s.step().unwrap();
        highest = highest.max(s.current_order());
    }
    assert!(highest >= 4, "order never rose above {highest}");
    let (t, y) = (s.t(), s.y()[0]);
    s.reinit(t, &[y]).unwrap();
    assert_eq!((s.current_order(), s.t(), s.t_prev()), (1, t, t));
    s.step().unwrap();
    assert_eq!(s.dense_order(), 1);
}

/// y' = y², y(0) = 1 blows up at t = 1: a typed error with the time reached.
struct BlowUp;
impl OdeProblem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * y[0];
    }
}

#[test]
fn failures_are_typed_errors_with_the_time_reached() {
    let mut s = Bdf::new(BlowUp, 0.0, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
    let err = integrate_to(&mut s, 2.0).unwrap_err();
    let t = err.time_reached().unwrap_or_else(|| panic!("no time in {err}"));
    assert!(t > 0.9 && t < 1.0, "{err}");

    // 0 = 0·y: M = 0 and J = 0, so M - γJ is singular whatever the step.
    struct Degenerate;
    const ZERO: [f64; 1] = [0.0];
    impl OdeProblem for Degenerate {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = 0.0;
        }
        fn mass(&self) -> MassMatrix<'_> {
            MassMatrix::Diagonal(&ZERO)
        }
    }
    let mut s = Bdf::new(Degenerate, 0.0, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
    assert_eq!(s.step().unwrap_err(), SolverError::SingularMatrix { t: 0.0 });
    assert!(s.stats().newton_failures >= 1 && s.stats().rejected == s.stats().newton_failures);
}

/// `y' = -1` from `y(0) = 1` declared non-negative: the solution reaches zero at
/// `t = 1` and the declaration cannot be kept beyond; the run must stop there with
/// a typed error, not go on negative. (Past `t = 1` a step either overshoots,
/// which is refused, or is so small that its violation is at the Newton level and
/// projected to zero: the run creeps on at `y = 0` until a step limit.)
/// Undeclared, the same problem integrates to `y(2) = -1` (exact for BDF: the
/// solution is linear).
#[test]
fn a_declared_non_negative_component_is_not_let_go_negative() {
    struct Drain {
        declared: bool,
    }
    impl OdeProblem for Drain {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = -1.0;
        }
        fn nonnegative_components(&self) -> Vec<bool> {
            vec![self.declared]
        }
    }
    let opts = Options::new(1e-6, 1e-8).with_max_steps(10_000);
    let mut s = Bdf::new(Drain { declared: true }, 0.0, &[1.0], opts).unwrap();
    let err = integrate_to(&mut s, 2.0).unwrap_err();
    assert!(matches!(err, SolverError::ConstraintFailures { .. } | SolverError::TooManySteps { .. }), "{err}");
    let t = err.time_reached().unwrap();
    assert!((1.0 - 1e-6..1.001).contains(&t) && s.y()[0] >= 0.0, "{err}: y = {}", s.y()[0]);
    assert!(s.stats().rejected > s.stats().error_test_failures + s.stats().newton_failures);
    let mut s = Bdf::new(Drain { declared: false }, 0.0, &[1.0], Options::new(1e-6, 1e-8)).unwrap();
    integrate_to(&mut s, 2.0).unwrap();
    assert!((s.y()[0] + 1.0).abs() < 1e-9, "{}", s.y()[0]);
}

#[test]
fn invalid_input_is_refused() {
    let opts = Options::new(1e-6, 1e-8);
    for bad in [0, 6] {
        let b = BdfOptions { max_order: bad, ..BdfOptions::default() };
        assert!(matches!(Bdf::with_options(Riccati, 0.0, &[1.0], opts.clone(), b), Err(SolverError::InvalidOption(_))));
    }
    assert!(Bdf::new(Riccati, 0.0, &[1.0, 2.0], opts.clone()).is_err());
    assert!(Bdf::new(Riccati, 0.0, &[f64::NAN], opts.clone()).is_err());
    let mut s = Bdf::with_options(Riccati, 0.0, &[1.0], opts, BdfOptions::fixed(3)).unwrap();
    assert!(s.set_history(0.1, &[1.0; 4]).is_err(), "more past values than the order allows");
    assert!(s.set_history(-0.1, &[1.0; 2]).is_err());
    assert!(s.set_history(0.1, &[1.0, f64::INFINITY]).is_err());
    assert!(s.set_history(0.1, &[1.1, 1.2]).is_ok());
    assert!(s.reinit(0.0, &[1.0, 2.0]).is_err());
}

#[test]
fn respects_h_max_and_max_steps() {
    let mut s = Bdf::new(Riccati, 0.0, &[1.0], Options::new(1e-4, 1e-4).with_h_max(0.05)).unwrap();
    s.set_stop_time(Some(1.0));
    while s.t() < 1.0 {
        s.step().unwrap();
        assert!(s.t() - s.t_prev() <= 0.05 * (1.0 + 1e-12));
    }
    let mut s = Bdf::new(Riccati, 0.0, &[1.0], Options::new(1e-10, 1e-10).with_max_steps(10)).unwrap();
    assert!(matches!(integrate_to(&mut s, 10.0), Err(SolverError::TooManySteps { max_steps: 10, .. })));
}

#[test]
fn registered_by_name() {
    let info = crate::registry::method_info("bdf").unwrap();
    assert_eq!((info.family, info.order, info.dense_order, info.dae), ("bdf", 5, 5, true));
    let mut s = crate::registry::build("bdf", Riccati, 0.0, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
    integrate_to(&mut s, 1.0).unwrap();
    assert!((s.y()[0] - 0.5).abs() < 1e-6, "{}", s.y()[0]);
}

/// `corrector_iteration` (the benchmark hook for one Newton iteration) does one
/// RHS call and one solve, is refused before there is an iteration matrix, and
/// leaves the run unchanged: the steps after it are bit for bit those of a run
/// that never called it.
#[test]
fn corrector_iteration_counts_its_work_and_changes_nothing() {
    let opts = Options::new(1e-6, 1e-9);
    let mk = || Bdf::new(StiffLinear { calls: Cell::new(0), analytic: true }, 0.0, &[0.5, 1.0], opts.clone()).unwrap();
    let (mut a, mut b) = (mk(), mk());
    assert!(matches!(a.corrector_iteration(), Err(SolverError::SingularMatrix { .. })));
    for _ in 0..30 {
        a.step().unwrap();
        b.step().unwrap();
    }
    let before = *a.stats();
    let del = a.corrector_iteration().unwrap();
    assert!(del.is_finite());
    let after = a.stats();
    assert_eq!(after.rhs_evals, before.rhs_evals + 1);
    assert_eq!(after.linear_solves, before.linear_solves + 1);
    assert_eq!(after.newton_iters, before.newton_iters + 1);
    assert_eq!(after.lu_decomps, before.lu_decomps);
    for _ in 0..30 {
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(a.t().to_bits(), b.t().to_bits());
        assert_eq!(a.y(), b.y());
    }
}
