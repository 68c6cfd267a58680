//! One generic explicit Runge–Kutta stepper for every [`ErkTableau`]: embedded
//! error estimate, PI step control, first-same-as-last reuse, polynomial dense output.
//!
//! Explicit methods take `M y' = f` only with a non-singular diagonal mass matrix
//! (applied as `M⁻¹ f`); a singular or general mass matrix is refused at construction.

pub mod dopri5;
pub mod tableau;
pub mod tsit5;

pub use tableau::ErkTableau;

use crate::control::PiController;
use crate::error::{Result, SolverError};
use crate::initial_step::initial_step;
use crate::norm::ErrorWeights;
use crate::options::Options;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stats::Stats;
use crate::stepper::{all_finite, check_dense_request, check_state, field_accessors, next_step, span_to_stop, Stepper};

/// Largest number of stages of any registered explicit tableau.
pub const MAX_STAGES: usize = 16;

/// An explicit Runge–Kutta integrator for problem `P` running one tableau.
#[derive(Debug)]
pub struct Erk<P> {
    problem: P,
    tab: &'static ErkTableau,
    opts: Options,
    n: usize,
    inv_mass: Option<Vec<f64>>,
    t: f64,
    t_prev: f64,
    h: f64,
    h_last: f64,
    t_stop: Option<f64>,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_new: Vec<f64>,
    /// Stage derivatives, stage `i` at `k[i*n..(i+1)*n]`.
    k: Vec<f64>,
    k0_prev: Vec<f64>,
    ytmp: Vec<f64>,
    err: Vec<f64>,
    weights: ErrorWeights,
    controller: PiController,
    stats: Stats,
    steps_this_run: usize,
}

impl<P: OdeProblem> Erk<P> {
    /// A stepper at `(t0, y0)`.
    ///
    /// # Errors
    /// Invalid options or state, or a mass matrix an explicit method cannot take.
    pub fn new(problem: P, tab: &'static ErkTableau, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let n = problem.dim();
        opts.validate(n)?;
        check_state(n, t0, y0)?;
        let inv_mass = match problem.mass() {
            MassMatrix::Identity => None,
            MassMatrix::Diagonal(d) if d.iter().all(|&v| v != 0.0 && v.is_finite()) => {
                Some(d.iter().map(|v| 1.0 / v).collect())
            }
            _ => {
                return Err(SolverError::InvalidProblem(format!(
                    "{} is explicit: it needs an identity or non-singular diagonal mass matrix (use a Rosenbrock, BDF or Radau method for DAEs)",
                    tab.name
                )))
            }
        };
        let s = tab.stages();
        let mut me = Self {
            problem,
            tab,
            weights: ErrorWeights::new(opts.rtol, opts.atol_vector(n)),
            opts,
            n,
            inv_mass,
            t: t0,
            t_prev: t0,
            h: 0.0,
            h_last: 0.0,
            t_stop: None,
            y: y0.to_vec(),
            y_prev: y0.to_vec(),
            y_new: vec![0.0; n],
            k: vec![0.0; s * n],
            k0_prev: vec![0.0; n],
            ytmp: vec![0.0; n],
            err: vec![0.0; n],
            controller: PiController::default(),
            stats: Stats::default(),
            steps_this_run: 0,
        };
        me.restart(t0)?;
        Ok(me)
    }

    fn eval(&mut self, t: f64, stage: usize, from_ytmp: bool) {
        let n = self.n;
        let out = &mut self.k[stage * n..(stage + 1) * n];
        let y = if from_ytmp { &self.ytmp } else { &self.y };
        self.problem.rhs(t, y, out);
        self.stats.rhs_evals += 1;
        if let Some(im) = &self.inv_mass {
            for (o, m) in out.iter_mut().zip(im) {
                *o *= m;
            }
        }
    }

    fn restart(&mut self, t0: f64) -> Result<()> {
        self.t = t0;
        self.t_prev = t0;
        self.h_last = 0.0;
        self.y_prev.copy_from_slice(&self.y);
        self.controller.reset();
        self.steps_this_run = 0;
        self.eval(t0, 0, false);
        if !all_finite(&self.k[..self.n]) {
            return Err(SolverError::NonFinite { t: t0 });
        }
        self.h = match self.opts.fixed_step.or(self.opts.h0) {
            Some(h0) => h0.min(self.opts.h_max),
            None => {
                self.weights.update(&self.y, &self.y);
                let span = span_to_stop(t0, self.t_stop);
                let (f0, rest) = self.k.split_at_mut(self.n);
                let h = initial_step(
                    &self.problem,
                    t0,
                    &self.y,
                    f0,
                    self.weights.weights(),
                    self.tab.order,
                    self.opts.h_max,
                    span,
                    &mut self.ytmp,
                    &mut rest[..self.n],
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
}

impl<P: OdeProblem> Stepper for Erk<P> {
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
        let s = tab.stages();
        let k_exp = tab.embedded_order as f64 + 1.0;
        let mut nonfinite = 0usize;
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
            for i in 1..s {
                self.ytmp.copy_from_slice(&self.y);
                for (j, &aij) in tab.a[i].iter().enumerate() {
                    if aij != 0.0 {
                        let kj = &self.k[j * n..(j + 1) * n];
                        for (yt, &kv) in self.ytmp.iter_mut().zip(kj) {
                            *yt += h * aij * kv;
                        }
                    }
                }
                self.eval(self.t + tab.c[i] * h, i, true);
            }
            // For FSAL tableaus the last stage argument is y1 itself.
            if tab.fsal {
                self.y_new.copy_from_slice(&self.ytmp);
            } else {
                self.y_new.copy_from_slice(&self.y);
                for i in 0..s {
                    let ki = &self.k[i * n..(i + 1) * n];
                    for (yn, &kv) in self.y_new.iter_mut().zip(ki) {
                        *yn += h * tab.b[i] * kv;
                    }
                }
            }
            self.err.fill(0.0);
            for i in 0..s {
                if tab.e[i] != 0.0 {
                    let ki = &self.k[i * n..(i + 1) * n];
                    for (e, &kv) in self.err.iter_mut().zip(ki) {
                        *e += h * tab.e[i] * kv;
                    }
                }
            }
            self.weights.update(&self.y, &self.y_new);
            let err = self.weights.wrms(&self.err);
            let fixed = self.opts.fixed_step.is_some();
            if !err.is_finite() || (err > 1.0 && !fixed) {
                self.stats.rejected += 1;
                if err.is_finite() {
                    self.stats.error_test_failures += 1;
                } else {
                    nonfinite += 1;
                    if nonfinite >= 10 {
                        return Err(SolverError::NonFinite { t: self.t });
                    }
                }
                self.h = h * self.controller.reject(err, k_exp);
                continue;
            }
            self.stats.steps += 1;
            self.t_prev = self.t;
            self.h_last = h;
            std::mem::swap(&mut self.y_prev, &mut self.y);
            std::mem::swap(&mut self.y, &mut self.y_new);
            self.t = if hits_stop { self.t_stop.unwrap_or(self.t + h) } else { self.t + h };
            self.h = match self.opts.fixed_step {
                Some(hf) => hf,
                None => h * self.controller.accept(err, k_exp),
            };
            // Stage 0 of the next step: f(t1, y1).
            // The dense output of this step still needs its own stage 0: keep a copy.
            self.k0_prev.copy_from_slice(&self.k[..n]);
            if tab.fsal {
                let (first, rest) = self.k.split_at_mut(n);
                first.copy_from_slice(&rest[(s - 2) * n..(s - 1) * n]);
            } else {
                self.eval(self.t, 0, false);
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
        let n = self.n;
        let theta = ((t - lo) / self.h_last).clamp(0.0, 1.0);
        let mut w = [0.0; MAX_STAGES];
        self.tab.dense_weights(theta, &mut w);
        out.copy_from_slice(&self.y_prev);
        for i in 0..self.tab.stages() {
            // Stage 0 of the last step was overwritten by f(t1, y1); its copy is in k0_prev.
            let ki = if i == 0 { &self.k0_prev[..] } else { &self.k[i * n..(i + 1) * n] };
            let c = self.h_last * w[i];
            if c != 0.0 {
                for (o, &kv) in out.iter_mut().zip(ki) {
                    *o += c * kv;
                }
            }
        }
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()> {
        check_state(self.n, t, y)?;
        self.y.copy_from_slice(y);
        self.restart(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate_to;

    /// `y1' = y2, y2' = -y1` plus the Riccati `y3' = -y3²`: exact solution
    /// `(cos t, -sin t, 1/(1+t))` from `(1, 0, 1)`.
    struct Mixed;
    impl OdeProblem for Mixed {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0];
            dy[2] = -y[2] * y[2];
        }
    }

    fn exact(t: f64) -> [f64; 3] {
        [t.cos(), -t.sin(), 1.0 / (1.0 + t)]
    }

    fn max_err(y: &[f64], t: f64) -> f64 {
        y.iter().zip(exact(t)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn dopri5_converges_with_order_five_and_dense_order_four() {
        // Global error of fixed steps: ratio 2^5 per halving; the dense output's
        // local error is O(h^5), so its worst error over a step at the midpoint of
        // the first step falls by 2^5 too (order 4 interpolant, local error h^5).
        let mut errs = Vec::new();
        let mut dense_errs = Vec::new();
        for k in 0..4 {
            let h = 0.1 / f64::from(1 << k);
            let opts = Options::new(1.0, 1.0).with_fixed_step(h);
            let mut s = Erk::new(Mixed, &dopri5::DOPRI5, 0.0, &[1.0, 0.0, 1.0], opts).unwrap();
            s.step().unwrap();
            let mut out = [0.0; 3];
            let tm = 0.37 * h;
            s.interpolate(tm, &mut out).unwrap();
            dense_errs.push(max_err(&out, tm));
            integrate_to(&mut s, 2.0).unwrap();
            errs.push(max_err(s.y(), 2.0));
        }
        for w in errs.windows(2) {
            let p = (w[0] / w[1]).log2();
            assert!((p - 5.0).abs() < 0.3, "observed order {p}, errors {errs:?}");
        }
        for w in dense_errs.windows(2) {
            let p = (w[0] / w[1]).log2();
            assert!(p > 4.7, "dense local order {p} (expected 5 = dense order + 1), errors {dense_errs:?}");
        }
    }

    #[test]
    fn adaptive_dopri5_meets_tolerance_and_counts_fsal_work() {
        let opts = Options::new(1e-9, 1e-12);
        let mut s = Erk::new(Mixed, &dopri5::DOPRI5, 0.0, &[1.0, 0.0, 1.0], opts).unwrap();
        integrate_to(&mut s, 5.0).unwrap();
        assert!(max_err(s.y(), 5.0) < 1e-7);
        let st = *s.stats();
        // FSAL: 6 new RHS calls per attempted step, plus 1 at start and 1 for the initial-step guess.
        assert_eq!(st.rhs_evals, 2 + 6 * (st.steps + st.rejected));
        assert_eq!((st.jac_evals, st.lu_decomps), (0, 0));
    }

    #[test]
    fn singular_mass_matrix_is_refused() {
        #[derive(Debug)]
        struct Dae;
        impl OdeProblem for Dae {
            fn dim(&self) -> usize {
                2
            }
            fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
                dy[0] = -y[0];
                dy[1] = y[1] - y[0];
            }
            fn mass(&self) -> MassMatrix<'_> {
                MassMatrix::Diagonal(&[1.0, 0.0])
            }
        }
        let err = Erk::new(Dae, &dopri5::DOPRI5, 0.0, &[1.0, 1.0], Options::default()).unwrap_err();
        assert!(matches!(err, SolverError::InvalidProblem(_)));
    }
}
