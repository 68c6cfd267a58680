//! One generic Rosenbrock (linearly implicit Runge–Kutta) stepper for every
//! [`RosenbrockTableau`].
//!
//! Per step: one Jacobian (analytic or finite-difference) and one `∂f/∂t` at the
//! step's start, one LU of `M/(hγ) - J`, then one RHS call and one linear solve per
//! stage. After a rejected step the Jacobian, `f(t, y)` and `∂f/∂t` are still valid and
//! are reused; only the matrix is refactorised for the new `h` (as in Hairer's RODAS).
//! A singular matrix or a non-finite stage shrinks the step; after ten consecutive
//! failures of that kind the step returns a typed error.
//!
//! The error estimate is the WRMS norm of `Σ e_i u_i` over all components (for index-1
//! DAEs the embedded Rodas-type estimates are valid on the algebraic components too).

pub mod order_conditions;
pub mod rodas4;
pub mod rodas5p;
pub mod ros3p;
pub mod tableau;

pub use tableau::RosenbrockTableau;

/// Every Rosenbrock tableau with its one-line summary: the registry, the
/// order-condition tests and the validation suite all iterate this table, so a new
/// method is its tableau file plus one line here.
pub static TABLEAUS: &[(&RosenbrockTableau, &str)] = &[
    (&ros3p::ROS3P, "ROS3P, A-stable Rosenbrock 3(2) (Lang & Verwer)"),
    (&rodas4::RODAS4, "RODAS4 (Hairer-Wanner), stiffly accurate, L-stable Rosenbrock 4(3)"),
    (&rodas5p::RODAS5P, "Rodas5P (Steinebach 2023), stiffly accurate, L-stable Rosenbrock 5(4)"),
];

use crate::control::PiController;
use crate::crossing::CrossingRetry;
use crate::error::{Result, SolverError};
use crate::fd;
use crate::initial_step::initial_step;
use crate::linalg::{DenseMatrix, Lu};
use crate::norm::ErrorWeights;
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::stats::Stats;
use crate::stepper::{all_finite, check_dense_request, check_state, field_accessors, next_step, span_to_stop, Stepper};

/// A Rosenbrock integrator for problem `P` running one tableau.
#[derive(Debug)]
pub struct Rosenbrock<P> {
    problem: P,
    tab: &'static RosenbrockTableau,
    opts: Options,
    n: usize,
    t: f64,
    t_prev: f64,
    h: f64,
    h_last: f64,
    t_stop: Option<f64>,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_new: Vec<f64>,
    /// Stage increments, stage `i` at `u[i*n..(i+1)*n]`.
    u: Vec<f64>,
    f0: Vec<f64>,
    dfdt: Vec<f64>,
    ytmp: Vec<f64>,
    ftmp: Vec<f64>,
    cu: Vec<f64>,
    err: Vec<f64>,
    jac: DenseMatrix,
    lu: Lu,
    weights: ErrorWeights,
    controller: PiController,
    crossing: CrossingRetry,
    /// `f0`, `dfdt` and `jac` belong to the current `(t, y)`.
    derivatives_current: bool,
    stats: Stats,
    steps_this_run: usize,
}

impl<P: OdeProblem> Rosenbrock<P> {
    /// A stepper at `(t0, y0)`.
    ///
    /// # Errors
    /// Invalid options, a state of the wrong size or not finite.
    pub fn new(problem: P, tab: &'static RosenbrockTableau, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let n = problem.dim();
        let storage = crate::linalg::Storage::for_own_method(&problem, opts.linear_solver)?;
        opts.validate(n)?;
        check_state(n, t0, y0)?;
        let s = tab.stages();
        let weights = ErrorWeights::new(opts.rtol, opts.atol_vector(n));
        let mut me = Self {
            problem,
            tab,
            opts,
            n,
            t: t0,
            t_prev: t0,
            h: 0.0,
            h_last: 0.0,
            t_stop: None,
            y: y0.to_vec(),
            y_prev: y0.to_vec(),
            y_new: vec![0.0; n],
            u: vec![0.0; s * n],
            f0: vec![0.0; n],
            dfdt: vec![0.0; n],
            ytmp: vec![0.0; n],
            ftmp: vec![0.0; n],
            cu: vec![0.0; n],
            err: vec![0.0; n],
            jac: DenseMatrix::with_storage(n, &storage),
            lu: Lu::with_storage(n, &storage),
            weights,
            controller: PiController::default(),
            crossing: CrossingRetry::default(),
            derivatives_current: false,
            stats: Stats::default(),
            steps_this_run: 0,
        };
        me.restart(t0)?;
        Ok(me)
    }

    /// The tableau this stepper runs.
    #[must_use]
    pub fn tableau(&self) -> &'static RosenbrockTableau {
        self.tab
    }

    fn restart(&mut self, t0: f64) -> Result<()> {
        self.t = t0;
        self.t_prev = t0;
        self.h_last = 0.0;
        self.y_prev.copy_from_slice(&self.y);
        self.controller.reset();
        self.crossing.reset();
        self.derivatives_current = false;
        self.steps_this_run = 0;
        self.problem.rhs(t0, &self.y, &mut self.f0);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f0) {
            return Err(SolverError::NonFinite { t: t0 });
        }
        self.h = match self.opts.fixed_step.or(self.opts.h0) {
            Some(h0) => h0.min(self.opts.h_max),
            None => {
                self.weights.update(&self.y, &self.y);
                let span = span_to_stop(t0, self.t_stop);
                let h = initial_step(
                    &self.problem,
                    t0,
                    &self.y,
                    &self.f0,
                    self.weights.weights(),
                    self.tab.order,
                    self.opts.h_max,
                    span,
                    &mut self.ytmp,
                    &mut self.ftmp,
                    &mut self.stats,
                );
                if h.is_finite() {
                    h
                } else {
                    1e-6
                }
            }
        };
        Ok(())
    }

    /// Jacobian, `f(t, y)` and `∂f/∂t` at the current point (if not already there).
    ///
    /// # Errors
    /// A Jacobian outside its declared structure ([`fd::check_fits`]).
    fn update_derivatives(&mut self) -> Result<()> {
        if self.derivatives_current {
            return Ok(());
        }
        // f0 is kept current by restart() and by accepted steps (below).
        fd::jacobian(
            &self.problem,
            self.t,
            &self.y,
            &self.f0,
            &mut self.jac,
            &mut self.ytmp,
            &mut self.ftmp,
            &mut self.stats,
        );
        fd::check_fits(&mut self.jac, self.t)?;
        fd::time_derivative(&self.problem, self.t, &self.y, &self.f0, &mut self.dfdt, &mut self.stats);
        self.derivatives_current = true;
        Ok(())
    }

    /// Forms and factorises `M/(hγ) - J`.
    fn factor(&mut self, h: f64) -> bool {
        let m = self.lu.matrix_mut();
        for (dst, &src) in m.as_mut_slice().iter_mut().zip(self.jac.as_slice()) {
            *dst = -src;
        }
        self.problem.mass().add_scaled(1.0 / (h * self.tab.gamma), m);
        self.stats.lu_decomps += 1;
        self.lu.factor().is_ok()
    }

    /// Computes all stages for step `h`; returns false if a stage went non-finite.
    fn stages(&mut self, h: f64) -> bool {
        let (n, tab) = (self.n, self.tab);
        let autonomous = self.problem.is_autonomous();
        for i in 0..tab.stages() {
            let (done, rest) = self.u.split_at_mut(i * n);
            let ui = &mut rest[..n];
            if i == 0 {
                ui.copy_from_slice(&self.f0);
            } else {
                // Both combinations of the earlier stages in one pass over them.
                combine2(done, n, &self.y, tab.a[i], &mut self.ytmp, tab.c[i], 1.0 / h, &mut self.cu);
                self.problem.rhs(self.t + tab.alpha[i] * h, &self.ytmp, ui);
                self.stats.rhs_evals += 1;
                self.problem.mass().apply_add(1.0, &self.cu, ui);
            }
            if !autonomous {
                axpy(h * tab.gamma_sum[i], &self.dfdt, ui);
            }
            self.lu.solve_in_place(ui);
            self.stats.linear_solves += 1;
            if !all_finite(ui) {
                return false;
            }
        }
        true
    }
}

#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, &xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `ya = base + Σ_j a_j u_j` and `yc = s Σ_j c_j u_j` over the (at least one)
/// stages `u_j` stored back to back in `u` (length `n` each), reading each stage
/// once. The first stage initialises both outputs, so they need no clearing
/// pass; later pairs of zero coefficients are skipped.
#[inline]
#[allow(clippy::too_many_arguments)]
fn combine2(u: &[f64], n: usize, base: &[f64], a: &[f64], ya: &mut [f64], c: &[f64], s: f64, yc: &mut [f64]) {
    let mut stages = u.chunks_exact(n).zip(a).zip(c);
    if let Some(((u0, &a0), &c0)) = stages.next() {
        let c0 = c0 * s;
        for (((p, q), &x), &b) in ya.iter_mut().zip(yc.iter_mut()).zip(u0).zip(base) {
            *p = b + a0 * x;
            *q = c0 * x;
        }
    }
    for ((uj, &aj), &cj) in stages {
        let cj = cj * s;
        if aj == 0.0 && cj == 0.0 {
            continue;
        }
        for ((p, q), &x) in ya.iter_mut().zip(yc.iter_mut()).zip(uj) {
            *p += aj * x;
            *q += cj * x;
        }
    }
}

impl<P: OdeProblem> Stepper for Rosenbrock<P> {
    type Problem = P;

    field_accessors!(h_next = h);

    fn method_name(&self) -> &'static str {
        self.tab.name
    }

    fn order(&self) -> usize {
        self.tab.order
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn dense_order(&self) -> usize {
        self.tab.dense_order
    }

    fn step(&mut self) -> Result<()> {
        let (n, tab) = (self.n, self.tab);
        let k = tab.embedded_order as f64 + 1.0;
        let mut failures = 0usize;
        loop {
            let (h, hits_stop) = next_step(
                self.t,
                self.h,
                self.opts.h_max,
                self.t_stop,
                self.steps_this_run,
                self.opts.max_steps,
                self.opts.fixed_step.is_some(),
            )?;
            self.steps_this_run += 1;
            self.update_derivatives()?;
            let factored = self.factor(h);
            if !(factored && self.stages(h)) {
                failures += 1;
                self.stats.rejected += 1;
                if failures >= 10 {
                    let t = self.t;
                    return Err(if factored {
                        SolverError::NonFinite { t }
                    } else {
                        SolverError::SingularMatrix { t }
                    });
                }
                self.h = 0.25 * h;
                self.controller.reject(f64::INFINITY, k);
                continue;
            }
            // New solution and error estimate.
            combine2(&self.u, n, &self.y, tab.m, &mut self.y_new, tab.e, 1.0, &mut self.err);
            self.weights.update(&self.y, &self.y_new);
            let err = self.weights.wrms(&self.err);
            let fixed = self.opts.fixed_step.is_some();
            if !err.is_finite() || (err > 1.0 && !fixed) {
                self.stats.rejected += 1;
                if err.is_finite() {
                    self.stats.error_test_failures += 1;
                } else {
                    failures += 1;
                    if failures >= 10 {
                        return Err(SolverError::NonFinite { t: self.t });
                    }
                }
                let h_controller = h * self.controller.reject(err, k);
                self.h = self.crossing.retry(
                    &self.problem,
                    self.t,
                    &self.y,
                    h,
                    &self.y_new,
                    err,
                    h_controller,
                    &mut self.stats,
                );
                continue;
            }
            // Accept.
            self.crossing.reset();
            self.stats.steps += 1;
            self.t_prev = self.t;
            self.h_last = h;
            std::mem::swap(&mut self.y_prev, &mut self.y);
            std::mem::swap(&mut self.y, &mut self.y_new);
            self.t = if hits_stop { self.t_stop.unwrap_or(self.t + h) } else { self.t + h };
            self.h = match self.opts.fixed_step {
                Some(hf) => hf,
                None => h * self.controller.accept(err, k),
            };
            self.derivatives_current = false;
            self.problem.rhs(self.t, &self.y, &mut self.f0);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.f0) {
                return Err(SolverError::NonFinite { t: self.t });
            }
            return Ok(());
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()> {
        let (lo, hi) = (self.t_prev, self.t);
        check_dense_request(t, lo, hi, out.len(), self.n)?;
        if self.h_last == 0.0 || t == hi {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let theta = ((t - lo) / self.h_last).clamp(0.0, 1.0);
        out.copy_from_slice(&self.y_prev);
        let mut w = [0.0; MAX_STAGES];
        self.tab.dense_weights(theta, &mut w);
        for (i, &wi) in w[..self.tab.stages()].iter().enumerate() {
            axpy(wi, &self.u[i * self.n..(i + 1) * self.n], out);
        }
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()> {
        check_state(self.n, t, y)?;
        self.y.copy_from_slice(y);
        self.restart(t)
    }
}

/// Largest number of stages of any registered Rosenbrock tableau.
pub const MAX_STAGES: usize = 8;

#[cfg(test)]
mod tests {
    use super::{rodas4::RODAS4, rodas5p::RODAS5P, ros3p::ROS3P, Rosenbrock, RosenbrockTableau, MAX_STAGES};
    use crate::test_problems::{max_diff, riccati_exact, rotation_exact, Riccati, Rotation};
    use crate::{integrate_at_times, integrate_to, OdeProblem, Options, Stepper};

    /// Max-norm error at `t_end` of a fixed-step run with step `h`.
    fn error_at_end<P: OdeProblem>(p: P, tab: &'static RosenbrockTableau, y0: &[f64], h: f64, exact: &[f64]) -> f64 {
        let opts = Options::new(1.0, 1.0).with_fixed_step(h);
        let mut s = Rosenbrock::new(p, tab, 0.0, y0, opts).unwrap();
        integrate_to(&mut s, 1.0).unwrap();
        assert_eq!(s.t(), 1.0);
        assert_eq!(s.stats().steps, (1.0 / h).round() as usize);
        max_diff(s.y(), exact)
    }

    /// Max-norm error of the dense output of a fixed-step run with step `h`, sampled at
    /// the midpoint of every step (the same `θ` for every `h`, so that the error
    /// constant does not change with `h`).
    fn dense_error<P: OdeProblem>(
        p: P,
        tab: &'static RosenbrockTableau,
        y0: &[f64],
        h: f64,
        exact: impl Fn(f64) -> Vec<f64>,
    ) -> f64 {
        let opts = Options::new(1.0, 1.0).with_fixed_step(h);
        let mut s = Rosenbrock::new(p, tab, 0.0, y0, opts).unwrap();
        let steps = (1.0 / h).round() as usize;
        let times: Vec<f64> = (0..steps).map(|k| (k as f64 + 0.5) * h).collect();
        let traj = integrate_at_times(&mut s, &times).unwrap();
        times.iter().enumerate().map(|(i, &t)| max_diff(traj.state(i), &exact(t))).fold(0.0, f64::max)
    }

    /// `log2(err(h)/err(h/2))` for `h = h0, h0/2, h0/4, h0/8` must all be within 0.3 of
    /// `expected`; `errs(h)` gives the error of a run with step `h`.
    fn assert_observed_order(what: &str, h0: f64, expected: usize, errs: impl Fn(f64) -> f64) {
        let e: Vec<f64> = (0..5).map(|k| errs(h0 / f64::from(1 << k))).collect();
        let orders: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        let ok = orders.iter().all(|&p| (p - expected as f64).abs() <= 0.3);
        assert!(ok, "{what}: errors {e:?}, observed orders {orders:?}, expected {expected}");
    }

    /// Fixed-step convergence: (tableau, h0 for the Riccati problem, h0 for the rotation).
    /// The h0 are chosen so that the four halvings stay in the asymptotic regime and
    /// above round-off.
    const CASES: [(&RosenbrockTableau, f64, f64); 3] =
        [(&ROS3P, 1.0 / 8.0, 1.0 / 64.0), (&RODAS4, 1.0 / 8.0, 1.0 / 32.0), (&RODAS5P, 1.0 / 8.0, 1.0 / 8.0)];

    #[test]
    fn observed_order_matches_the_tableau() {
        for (tab, h_ric, h_rot) in CASES {
            assert_observed_order(&format!("{} riccati", tab.name), h_ric, tab.order, |h| {
                error_at_end(Riccati, tab, &[1.0], h, &riccati_exact(1.0))
            });
            assert_observed_order(&format!("{} rotation", tab.name), h_rot, tab.order, |h| {
                error_at_end(Rotation, tab, &[1.0, 0.0], h, &rotation_exact(1.0))
            });
        }
    }

    /// The dense output has local error O(h^(q+1)) with q = dense order = order - 1 for
    /// all three methods, so its global error converges with the method's order (it
    /// reaches the asymptotic regime a little later: start from half the step).
    #[test]
    fn dense_output_converges() {
        for (tab, h_ric, h_rot) in CASES {
            let (h_ric, h_rot) = (0.5 * h_ric, 0.5 * h_rot);
            let expected = tab.order.min(tab.dense_order + 1);
            assert_observed_order(&format!("{} dense riccati", tab.name), h_ric, expected, |h| {
                dense_error(Riccati, tab, &[1.0], h, riccati_exact)
            });
            assert_observed_order(&format!("{} dense rotation", tab.name), h_rot, expected, |h| {
                dense_error(Rotation, tab, &[1.0, 0.0], h, rotation_exact)
            });
        }
    }

    #[test]
    fn stages_fit_the_work_arrays() {
        for (tab, _, _) in CASES {
            assert!(tab.stages() <= MAX_STAGES, "{}", tab.name);
        }
    }

    #[test]
    fn registered_by_name() {
        for (tab, _, _) in CASES {
            let info = crate::registry::method_info(tab.name).unwrap();
            assert_eq!((info.order, info.dense_order, info.family), (tab.order, tab.dense_order, "rosenbrock"));
            let mut s = crate::registry::build(tab.name, Riccati, 0.0, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
            integrate_to(&mut s, 1.0).unwrap();
            assert!((s.y()[0] - 0.5).abs() < 1e-6, "{}: {}", tab.name, s.y()[0]);
        }
    }
}
