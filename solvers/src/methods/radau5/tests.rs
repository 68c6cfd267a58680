//! Unit tests of the Radau IIA stepper: orders, dense output, mass matrices, reuse
//! rules, honest counters, typed failures, `reinit`.

use super::Radau5;
use crate::test_problems::{max_diff, rotation_exact, Riccati, RotationFd as Rotation};
use crate::{integrate_at_times, integrate_to, DenseMatrix, MassMatrix, OdeProblem, Options, SolverError, Stepper};
use std::cell::Cell;

/// The rotation written as `M y' = M g(t, y)` with a dense, non-diagonal, invertible
/// `M`: same solution, exercises the general mass-matrix paths.
struct DenseMassRotation {
    m: DenseMatrix,
}
impl DenseMassRotation {
    fn new() -> Self {
        Self { m: DenseMatrix::from_rows(&[&[2.0, 1.0], &[-0.5, 1.5]]) }
    }
}
impl OdeProblem for DenseMassRotation {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let mut g = [0.0; 2];
        Rotation.rhs(t, y, &mut g);
        self.m.mul_vec(&g, dy);
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Dense(&self.m)
    }
}

/// A linear index-1 DAE with a diagonal singular mass matrix:
/// `y' = -y + z`, `0 = z - cos t` → z = cos t, y = (cos t + sin t)/2 + e^{-t}/2 from y(0) = 1.
struct LinearDae;
impl OdeProblem for LinearDae {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] + y[1];
        dy[1] = y[1] - t.cos();
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
        jac[(0, 0)] = -1.0;
        jac[(0, 1)] = 1.0;
        jac[(1, 1)] = 1.0;
        true
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Diagonal(&[1.0, 0.0])
    }
}

fn linear_dae_exact(t: f64) -> Vec<f64> {
    vec![0.5 * (t.cos() + t.sin()) + 0.5 * (-t).exp(), t.cos()]
}

/// `y' = A y` with constant `A` (stiff, eigenvalues -1 and -1000).
struct Linear;
impl OdeProblem for Linear {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] + 0.5 * y[1];
        dy[1] = -1000.0 * y[1];
    }
    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
        jac[(0, 0)] = -1.0;
        jac[(0, 1)] = 0.5;
        jac[(1, 1)] = -1000.0;
        true
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// Counts right-hand-side calls independently of the solver.
struct Counted<P> {
    inner: P,
    calls: Cell<usize>,
}
impl<P: OdeProblem> OdeProblem for Counted<P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.calls.set(self.calls.get() + 1);
        self.inner.rhs(t, y, dy);
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.inner.jacobian(t, y, jac)
    }
    fn is_autonomous(&self) -> bool {
        self.inner.is_autonomous()
    }
    fn mass(&self) -> MassMatrix<'_> {
        self.inner.mass()
    }
}

fn fixed(h: f64) -> Options {
    Options::new(1.0, 1.0).with_fixed_step(h)
}

/// Max-norm error at t = 1 of a fixed-step run.
fn error_at_one<P: OdeProblem>(p: P, y0: &[f64], h: f64, exact: &[f64]) -> f64 {
    let mut s = Radau5::new(p, 0.0, y0, fixed(h)).unwrap();
    integrate_to(&mut s, 1.0).unwrap();
    assert_eq!(s.stats().steps, (1.0 / h).round() as usize);
    assert_eq!(s.stats().rejected, 0);
    max_diff(s.y(), exact)
}

/// Max-norm error of the dense output sampled at the same θ = 0.3 in every step.
fn dense_error<P: OdeProblem>(p: P, y0: &[f64], h: f64, exact: impl Fn(f64) -> Vec<f64>) -> f64 {
    let mut s = Radau5::new(p, 0.0, y0, fixed(h)).unwrap();
    let steps = (1.0 / h).round() as usize;
    let times: Vec<f64> = (0..steps).map(|k| (k as f64 + 0.3) * h).collect();
    let traj = integrate_at_times(&mut s, &times).unwrap();
    times.iter().enumerate().map(|(i, &t)| max_diff(traj.state(i), &exact(t))).fold(0.0, f64::max)
}

/// All consecutive observed orders `log2(e(h)/e(h/2))` within 0.3 of `expected`.
fn assert_order(what: &str, h0: f64, expected: f64, errs: impl Fn(f64) -> f64) {
    let e: Vec<f64> = (0..4).map(|k| errs(h0 / f64::from(1 << k))).collect();
    let orders: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    assert!(orders.iter().all(|p| (p - expected).abs() <= 0.3), "{what}: errors {e:?}, orders {orders:?}");
}

#[test]
fn order_five_on_nonlinear_problems() {
    assert_order("rotation", 1.0 / 8.0, 5.0, |h| error_at_one(Rotation, &[1.0, 0.0], h, &rotation_exact(1.0)));
    assert_order("dense-mass rotation", 1.0 / 8.0, 5.0, |h| {
        error_at_one(DenseMassRotation::new(), &[1.0, 0.0], h, &rotation_exact(1.0))
    });
    assert_order("linear DAE", 1.0 / 4.0, 5.0, |h| error_at_one(LinearDae, &[1.0, 1.0], h, &linear_dae_exact(1.0)));
}

#[test]
fn dense_output_has_order_four_globally() {
    // Local interpolation error O(h^(3+1)) (collocation polynomial of degree 3),
    // global step error O(h^5): the dense output converges with order 4.
    assert_order("dense rotation", 1.0 / 16.0, 4.0, |h| dense_error(Rotation, &[1.0, 0.0], h, rotation_exact));
    assert_order("dense riccati", 1.0 / 16.0, 4.0, |h| dense_error(Riccati, &[1.0], h, |t| vec![1.0 / (1.0 + t)]));
}

#[test]
fn dense_and_identity_mass_give_the_same_solution() {
    let opts = Options::new(1e-8, 1e-10);
    let mut a = Radau5::new(Rotation, 0.0, &[1.0, 0.0], opts.clone()).unwrap();
    let mut b = Radau5::new(DenseMassRotation::new(), 0.0, &[1.0, 0.0], opts).unwrap();
    integrate_to(&mut a, 2.0).unwrap();
    integrate_to(&mut b, 2.0).unwrap();
    let exact = rotation_exact(2.0);
    assert!(max_diff(a.y(), &exact) < 1e-7 && max_diff(b.y(), &exact) < 1e-7, "{:?} {:?}", a.y(), b.y());
}

#[test]
fn adaptive_runs_meet_the_tolerance() {
    for rtol in [1e-4, 1e-7, 1e-10] {
        let mut s = Radau5::new(Rotation, 0.0, &[1.0, 0.0], Options::new(rtol, rtol)).unwrap();
        integrate_to(&mut s, 3.0).unwrap();
        let e = max_diff(s.y(), &rotation_exact(3.0));
        assert!(e < 20.0 * rtol, "rtol {rtol:e}: error {e:e}, {:?}", s.stats());
        let mut d = Radau5::new(LinearDae, 0.0, &[1.0, 1.0], Options::new(rtol, rtol)).unwrap();
        integrate_to(&mut d, 3.0).unwrap();
        let e = max_diff(d.y(), &linear_dae_exact(3.0));
        assert!(e < 20.0 * rtol, "DAE rtol {rtol:e}: error {e:e}");
    }
}

#[test]
fn linear_problem_reuses_the_jacobian_and_the_factorisation() {
    // With exact J and linear f, simplified Newton is exact after one iteration, so
    // Θ stays tiny: one Jacobian for the whole run, and LUs only when h changes by
    // more than the [1, 1.2] window. Most steps stop after one iteration; a second one
    // is needed whenever the carried η (raised to the power 0.8 each step) has grown
    // too large for the first correction to pass the test alone.
    let mut s = Radau5::new(Linear, 0.0, &[1.0, 1.0], Options::new(1e-6, 1e-8)).unwrap();
    integrate_to(&mut s, 10.0).unwrap();
    let st = *s.stats();
    assert_eq!(st.jac_evals, 1, "{st:?}");
    assert!(st.lu_decomps < st.steps + st.rejected, "{st:?}");
    assert!(st.newton_iters < 2 * (st.steps + st.rejected), "{st:?}");
    assert_eq!(st.linear_solves, 2 * st.newton_iters + st.steps + st.rejected + extra_filterings(&st), "{st:?}");
}

/// Extra error filterings cannot be counted from outside; on runs without rejection
/// beyond the first step there are at most a few. Returns the difference that makes the
/// identity hold, checked to be small.
fn extra_filterings(st: &crate::Stats) -> usize {
    let base = 2 * st.newton_iters + st.steps + st.rejected;
    let extra = st.linear_solves.saturating_sub(base);
    assert!(extra <= st.rejected + 1, "{st:?}");
    extra
}

#[test]
fn counters_are_honest() {
    // Fixed steps on the rotation with finite-difference Jacobians: every RHS call
    // (3 per Newton iteration, n per Jacobian, 1 per accepted step, 1 at the start)
    // must be counted, and linear solves are exactly 2 per Newton iteration (no error
    // estimate in fixed-step mode).
    let p = Counted { inner: Rotation, calls: Cell::new(0) };
    let mut s = Radau5::new(p, 0.0, &[1.0, 0.0], fixed(1.0 / 16.0)).unwrap();
    integrate_to(&mut s, 1.0).unwrap();
    let st = *s.stats();
    assert_eq!(st.steps, 16);
    assert_eq!(s.problem().calls.get(), st.rhs_evals, "{st:?}");
    assert_eq!(st.rhs_evals, 1 + 3 * st.newton_iters + 2 * st.jac_evals + st.steps, "{st:?}");
    assert_eq!(st.linear_solves, 2 * st.newton_iters, "{st:?}");
    // Adaptive: the same identity plus one solve per estimate and the HINIT call.
    let p = Counted { inner: Rotation, calls: Cell::new(0) };
    let mut s = Radau5::new(p, 0.0, &[1.0, 0.0], Options::new(1e-8, 1e-8)).unwrap();
    integrate_to(&mut s, 2.0).unwrap();
    let st = *s.stats();
    assert_eq!(s.problem().calls.get(), st.rhs_evals);
    let extra = extra_filterings(&st);
    assert_eq!(st.rhs_evals, 2 + 3 * st.newton_iters + 2 * st.jac_evals + st.steps + extra, "{st:?}");
}

#[test]
fn fixed_steps_are_exact() {
    for (h, n) in [(0.1, 10), (0.025, 80), (1.0 / 3.0, 3)] {
        let mut s = Radau5::new(Rotation, 0.0, &[1.0, 0.0], fixed(h)).unwrap();
        integrate_to(&mut s, h * n as f64).unwrap();
        assert_eq!(s.stats().steps, n, "h = {h}");
        assert!((s.t() - s.t_prev() - h).abs() < 1e-12, "h = {h}");
    }
}

#[test]
fn reinit_forgets_the_last_step() {
    let mut s = Radau5::new(Rotation, 0.0, &[1.0, 0.0], Options::new(1e-8, 1e-10)).unwrap();
    integrate_to(&mut s, 0.5).unwrap();
    let y = rotation_exact(0.5);
    s.reinit(0.5, &y).unwrap();
    assert_eq!((s.t(), s.t_prev()), (0.5, 0.5));
    let mut out = [0.0; 2];
    s.interpolate(0.5, &mut out).unwrap();
    assert_eq!(out.as_slice(), y.as_slice());
    assert!(matches!(s.interpolate(0.6, &mut out), Err(SolverError::OutsideStep { .. })));
    integrate_to(&mut s, 1.5).unwrap();
    assert!(max_diff(s.y(), &rotation_exact(1.5)) < 1e-6);
    assert!(matches!(s.reinit(0.0, &[f64::NAN, 0.0]), Err(SolverError::InvalidProblem(_))));
}

/// `y1' = y2`, `0 = y1 · 0` (an algebraic row of J and M both zero): every iteration
/// matrix is singular.
struct SingularDae;
impl OdeProblem for SingularDae {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = 0.0;
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Diagonal(&[1.0, 0.0])
    }
}

/// `y1' = -y1`, `0 = y2² + 1`: the constraint has no real solution, so Newton fails at
/// every step size.
struct Unsolvable;
impl OdeProblem for Unsolvable {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
        dy[1] = y[1] * y[1] + 1.0;
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        jac[(0, 0)] = -1.0;
        jac[(1, 1)] = 2.0 * y[1];
        true
    }
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Diagonal(&[1.0, 0.0])
    }
}

#[test]
fn failures_are_typed_errors_with_the_time_reached() {
    let mut s = Radau5::new(SingularDae, 0.0, &[1.0, 0.0], Options::new(1e-6, 1e-8)).unwrap();
    let e = integrate_to(&mut s, 1.0).unwrap_err();
    assert_eq!(e, SolverError::SingularMatrix { t: 0.0 });
    assert_eq!(s.stats().lu_decomps, 5);

    let mut s = Radau5::new(Unsolvable, 0.0, &[1.0, 1.0], Options::new(1e-6, 1e-8)).unwrap();
    let e = integrate_to(&mut s, 1.0).unwrap_err();
    assert!(matches!(e, SolverError::NewtonDivergence { t } | SolverError::NonFinite { t } if t == 0.0), "{e:?}");
    assert!(s.stats().newton_failures >= 1 && s.stats().rejected >= s.stats().newton_failures);

    // A wrong-sized dense mass matrix is refused at construction.
    struct BadMass(DenseMatrix);
    impl OdeProblem for BadMass {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy.fill(0.0);
        }
        fn mass(&self) -> MassMatrix<'_> {
            MassMatrix::Dense(&self.0)
        }
    }
    let r = Radau5::new(BadMass(DenseMatrix::identity(3)), 0.0, &[0.0, 0.0], Options::default());
    assert!(matches!(r, Err(SolverError::InvalidProblem(_))));
}

#[test]
fn registered_by_name() {
    let info = crate::registry::method_info("radau5").unwrap();
    assert_eq!((info.order, info.dense_order, info.family, info.dae), (5, 3, "radau", true));
    let mut s = crate::registry::build("radau5", Riccati, 0.0, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
    integrate_to(&mut s, 1.0).unwrap();
    assert!((s.y()[0] - 0.5).abs() < 1e-7, "{}", s.y()[0]);
    assert_eq!(s.method_name(), "radau5");
}
