//! One generic explicit Runge–Kutta stepper for every [`ErkTableau`]: embedded
//! error estimate, PI step control, first-same-as-last reuse, polynomial dense output.
//!
//! Explicit methods take `M y' = f` only with a non-singular diagonal mass matrix
//! (applied as `M⁻¹ f`); a singular or general mass matrix is refused at construction.
//!
//! **Stiffness detection** (on by default, [`ErkOptions::detect_stiffness`]): on a stiff
//! problem an explicit method's step is held at its stability boundary, where the error
//! estimate no longer controls the fast modes well; in a hybrid run the resulting noise
//! fires spurious switches. After every accepted step the test of Hairer's DOPRI5
//! (Hairer, Nørsett & Wanner I, IV.2 and the code's header) estimates
//! `h|λ| ≈ h ‖k_s - k_{s-1}‖ / ‖y1 - Y_{s-1}‖` from the last two stages, both taken at
//! `t + h` (`Y_{s-1}` the argument of the stage before last, the last one at `y1`): a
//! difference quotient of `f` along the dominant direction, so no extra RHS call. A value
//! above the tableau's [`ErkTableau::stiffness_threshold`] (just inside its stability
//! boundary on the negative real axis) is a positive test; six negative tests in a row
//! clear the count, and the fifteenth positive one stops the integration with
//! [`SolverError::Stiff`] at the start of that step. Hairer runs the test only every
//! `NSTIFF` = 1000 steps until it first fires; here it runs on every accepted step
//! (two norms and one copy of the state, no RHS call), so that a stiff run fails after
//! some tens of steps rather than a thousand.

pub mod dopri5;
pub mod tableau;
pub mod tsit5;

pub use tableau::ErkTableau;

/// Every explicit Runge–Kutta tableau with its one-line summary (iterated by the
/// registry and the order-condition tests: a new method is its tableau file plus one
/// line here).
pub static TABLEAUS: &[(&ErkTableau, &str)] =
    &[(&dopri5::DOPRI5, "Dormand-Prince 5(4), FSAL, non-stiff reference"), (&tsit5::TSIT5, "Tsitouras 5(4), FSAL")];

use crate::control::PiController;
use crate::crossing::CrossingRetry;
use crate::error::{Result, SolverError};
use crate::initial_step::initial_step;
use crate::norm::ErrorWeights;
use crate::options::Options;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stats::Stats;
use crate::stepper::{all_finite, check_dense_request, check_state, field_accessors, next_step, span_to_stop, Stepper};

/// Largest number of stages of any registered explicit tableau.
pub const MAX_STAGES: usize = 16;

/// Positive stiffness tests (counted since the last clearing) that declare the problem stiff (Hairer's 15).
const STIFF_TESTS: usize = 15;
/// Consecutive negative tests that clear the count (Hairer's 6).
const NONSTIFF_TESTS: usize = 6;

/// Options of the explicit Runge–Kutta stepper beyond [`Options`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ErkOptions {
    /// Stop with [`SolverError::Stiff`] when the problem is found stiff (see the module
    /// documentation). On by default; `false` lets the method grind on at its stability
    /// limit, which is correct only at tolerances tight enough for its error estimate to
    /// hold the fast modes, and slow.
    pub detect_stiffness: bool,
}

impl Default for ErkOptions {
    fn default() -> Self {
        Self { detect_stiffness: true }
    }
}

/// Hairer's stiffness test state: positive tests since the last clearing, negative ones in a row.
#[derive(Debug, Clone, Copy, Default)]
struct StiffnessCount {
    positive: usize,
    negative: usize,
}

/// An explicit Runge–Kutta integrator for problem `P` running one tableau.
#[derive(Debug)]
pub struct Erk<P> {
    problem: P,
    tab: &'static ErkTableau,
    opts: Options,
    erk_opts: ErkOptions,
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
    /// Argument of the stage before last (for the stiffness test).
    y_stiff: Vec<f64>,
    stiffness: StiffnessCount,
    weights: ErrorWeights,
    controller: PiController,
    crossing: CrossingRetry,
    stats: Stats,
    steps_this_run: usize,
}

impl<P: OdeProblem> Erk<P> {
    /// A stepper at `(t0, y0)` with the [`ErkOptions`] carried by `opts`
    /// ([`Options::erk`], the path the registry and the CLI use; stiffness detection
    /// on by default).
    ///
    /// # Errors
    /// Invalid options or state, or a mass matrix an explicit method cannot take.
    pub fn new(problem: P, tab: &'static ErkTableau, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let erk = opts.erk;
        Self::with_options(problem, tab, t0, y0, opts, erk)
    }

    /// A stepper at `(t0, y0)` with explicit-method options.
    ///
    /// # Errors
    /// Invalid options or state, a mass matrix an explicit method cannot take, or
    /// stiffness detection asked of a tableau without a stage pair for it.
    pub fn with_options(
        problem: P,
        tab: &'static ErkTableau,
        t0: f64,
        y0: &[f64],
        opts: Options,
        erk_opts: ErkOptions,
    ) -> Result<Self> {
        if erk_opts.detect_stiffness && tab.stiffness_stage().is_none() {
            return Err(SolverError::InvalidOption(format!(
                "{} has no stage pair for stiffness detection; switch it off",
                tab.name
            )));
        }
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
            erk_opts,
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
            y_stiff: vec![0.0; if erk_opts.detect_stiffness { n } else { 0 }],
            stiffness: StiffnessCount::default(),
            controller: PiController::default(),
            crossing: CrossingRetry::default(),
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

    /// Hairer's stiffness test on a step of size `h` that passed the error test (see
    /// the module documentation). Stiffness is a property of the problem, so the
    /// count survives restarts (a hybrid run restarts at every switch).
    ///
    /// # Errors
    /// [`SolverError::Stiff`] at the fifteenth positive test; the step is not taken.
    fn stiffness_test(&mut self, h: f64) -> Result<()> {
        let n = self.n;
        let Some(j) = self.tab.stiffness_stage() else { return Ok(()) };
        let (k_prev, k_last) = (&self.k[j * n..(j + 1) * n], &self.k[(j + 1) * n..(j + 2) * n]);
        let (mut num, mut den) = (0.0, 0.0);
        for (((a, b), y1), ys) in k_last.iter().zip(k_prev).zip(&self.y_new).zip(&self.y_stiff) {
            num += (a - b) * (a - b);
            den += (y1 - ys) * (y1 - ys);
        }
        // den = 0: the two stages coincide (for instance f constant), no information.
        if den == 0.0 {
            return Ok(());
        }
        let h_lambda = h * (num / den).sqrt();
        let count = &mut self.stiffness;
        if h_lambda > self.tab.stiffness_threshold {
            count.negative = 0;
            count.positive += 1;
            if count.positive >= STIFF_TESTS {
                return Err(SolverError::Stiff { t: self.t, h, h_lambda, boundary: self.tab.stability_boundary });
            }
        } else {
            count.negative += 1;
            if count.negative >= NONSTIFF_TESTS {
                count.positive = 0;
            }
        }
        Ok(())
    }

    fn restart(&mut self, t0: f64) -> Result<()> {
        self.t = t0;
        self.t_prev = t0;
        self.h_last = 0.0;
        self.y_prev.copy_from_slice(&self.y);
        self.controller.reset();
        self.crossing.reset();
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
                if i + 2 == s && self.erk_opts.detect_stiffness {
                    self.y_stiff.copy_from_slice(&self.ytmp);
                }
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
                let h_controller = h * self.controller.reject(err, k_exp);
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
            self.crossing.reset();
            if self.erk_opts.detect_stiffness {
                self.stiffness_test(h)?;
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

    /// Prothero–Robinson `y' = λ (y - sin t) + cos t`, exact solution `sin t` from `y(0) = 0`.
    struct ProtheroRobinson(f64);
    impl OdeProblem for ProtheroRobinson {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = self.0 * (y[0] - t.sin()) + t.cos();
        }
    }

    const ERKS: [&ErkTableau; 2] = [&dopri5::DOPRI5, &tsit5::TSIT5];

    #[test]
    fn stiff_problem_is_refused_early_with_the_exact_h_lambda() {
        // λ = -1e4 over [0, 10]: a stiff problem (an explicit method needs ~3e4 steps,
        // set by stability alone). For a scalar linear f the test's difference quotient
        // is exactly λ, so the reported h|λ| must be h·1e4 to rounding, and above the
        // threshold; the fifteenth positive test comes after at least 15 accepted steps
        // and, the step being stability-bound from the start, within a few hundred.
        for tab in ERKS {
            for rtol in [1e-3, 1e-6, 1e-9] {
                let mut s = Erk::new(ProtheroRobinson(-1e4), tab, 0.0, &[0.0], Options::new(rtol, rtol)).unwrap();
                let err = integrate_to(&mut s, 10.0).unwrap_err();
                let SolverError::Stiff { t, h, h_lambda, boundary } = err else {
                    panic!("{} rtol {rtol:e}: {err}", tab.name)
                };
                assert_eq!(err.time_reached(), Some(t));
                assert_eq!((s.t(), boundary), (t, tab.stability_boundary));
                assert!((h_lambda / (h * 1e4) - 1.0).abs() < 1e-6, "{}: h|λ| {h_lambda} for h {h}", tab.name);
                assert!(h_lambda > tab.stiffness_threshold);
                let steps = s.stats().steps;
                assert!((15..500).contains(&steps), "{} rtol {rtol:e}: stiff after {steps} steps", tab.name);
                assert!(s.y()[0].is_finite() && (s.y()[0] - t.sin()).abs() < 1e3 * rtol, "{}", tab.name);
            }
        }
    }

    #[test]
    fn stiffness_detection_can_be_switched_off() {
        // The same stiff problem with detection off runs to the end at the stability
        // limit: about 10 s · 1e4 / 3.3 = 3e4 steps, and is accurate (the solution is smooth).
        for tab in ERKS {
            let opts = Options::new(1e-6, 1e-6);
            let off = ErkOptions { detect_stiffness: false };
            let mut s = Erk::with_options(ProtheroRobinson(-1e4), tab, 0.0, &[0.0], opts, off).unwrap();
            integrate_to(&mut s, 10.0).unwrap();
            assert!((s.y()[0] - 10f64.sin()).abs() < 1e-5, "{}: {}", tab.name, s.y()[0]);
            let steps = s.stats().steps;
            assert!(steps > 25_000, "{}: {steps} steps, expected the stability limit", tab.name);
        }
    }

    #[test]
    fn stiffness_detection_never_fires_on_non_stiff_problems() {
        // Harmonic oscillator plus Riccati (λ = ±i, -2y) over 50 time units and
        // non-stiff Prothero–Robinson (λ = -1) over 20: the step is set by accuracy,
        // h|λ| stays well below the boundary at every tolerance (the exact solutions
        // say the answers are right too).
        for tab in ERKS {
            for rtol in [1e-2, 1e-3, 1e-5, 1e-7, 1e-9, 1e-11] {
                let mut s = Erk::new(Mixed, tab, 0.0, &[1.0, 0.0, 1.0], Options::new(rtol, rtol)).unwrap();
                integrate_to(&mut s, 50.0).unwrap_or_else(|e| panic!("{} rtol {rtol:e}: {e}", tab.name));
                assert!(max_err(s.y(), 50.0) < 1e4 * rtol, "{} rtol {rtol:e}", tab.name);
                let mut s = Erk::new(ProtheroRobinson(-1.0), tab, 0.0, &[0.0], Options::new(rtol, rtol)).unwrap();
                integrate_to(&mut s, 20.0).unwrap_or_else(|e| panic!("{} PR rtol {rtol:e}: {e}", tab.name));
                assert!((s.y()[0] - 20f64.sin()).abs() < 1e3 * rtol, "{} PR rtol {rtol:e}", tab.name);
            }
        }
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
