//! `radau5`: the 3-stage Radau IIA collocation method of order 5 for `M y' = f(t, y)`
//! with a constant, possibly singular mass matrix (index-1 DAEs), following the
//! description of Hairer's RADAU5 in Hairer & Wanner, Solving ODEs II, Section IV.8.
//!
//! # The stage equations and their transformation
//! With `z_i = Y_i - y0` the stage equations are `(I ⊗ M) Z = h (A ⊗ I) F(Z)`,
//! `F(Z)_i = f(t0 + c_i h, y0 + z_i)`, and `y1 = y0 + z3` (stiffly accurate). Simplified
//! Newton with one Jacobian `J ≈ ∂f/∂y(t0, y0)` iterates
//! `(h⁻¹A⁻¹ ⊗ M - I ⊗ J) ΔZ = -h⁻¹(A⁻¹ ⊗ M) Z + F(Z)`. In the variables
//! `W = (T⁻¹ ⊗ I) Z`, where `T⁻¹ A⁻¹ T = Λ = diag(γ, [[α, -β], [β, α]])`
//! ([`coefficients`]), this splits into one real and one complex `n × n` system:
//!
//! ```text
//! (γ/h M - J) ΔW1              = (T⁻¹F)_1 - γ/h M W1
//! ((α+iβ)/h M - J)(ΔW2 + iΔW3) = (T⁻¹F)_2 - (α M W2 - β M W3)/h
//!                                + i[(T⁻¹F)_3 - (β M W2 + α M W3)/h]
//! ```
//!
//! The real matrix is factorised with [`crate::linalg::Lu`], the complex one with
//! `ComplexLu` (faer's partial-pivoting LU for `c64`).
//!
//! # Newton iteration
//! - Starting values: on the first step after construction or `reinit`, `Z = 0`;
//!   afterwards the previous step's collocation polynomial extrapolated to the new
//!   stage times, `z_i = u(t + c_i h) - y`.
//! - Norm: the WRMS norm of `ΔW` over all `3n` components with the weights
//!   `1/(atol + rtol|y0|)` of the step's start.
//! - Convergence rate `Θ_k = ‖ΔW_k‖/‖ΔW_{k-1}‖` (from the third iteration on the
//!   geometric mean of the last two quotients), `η = Θ/(1 - Θ)`; the first iteration of
//!   a step uses `η = max(η_prev, u)^0.8` from the previous step. Stop when
//!   `η ‖ΔW_k‖ ≤ κ · min(1, err_prev)`, never below `10 u / rtol`, with
//!   `κ = max(10 u / rtol, min(0.03, rtol^½))` (RADAU5's FNEWT) and `err_prev` the last
//!   accepted error estimate (1 after a restart). RADAU5 holds the iteration error at
//!   `κ` times the *tolerance*; where the estimate lies far below the tolerance (steps
//!   limited by Newton convergence, not accuracy) that lets the iteration error, which
//!   no estimate sees, dominate the step. On ROBER at rtol 1e-3, atol 1e-6 it was 5-10
//!   times the estimated error in y1 (~2e-8, below atol), pushed y1 negative, and the
//!   negative branch of ROBER blows up: y1 = -3.8e6 at t = 1e11 with every step
//!   "accepted". Held at `κ` times the estimate, the iteration error stays a small part
//!   of what the estimate measures, at about 5 % more right-hand sides on the test set.
//! - Failure: `Θ ≥ 0.99` (divergence) or 7 iterations without convergence halve `h`;
//!   when the rate predicts that the remaining iterations cannot converge
//!   (`η ‖ΔW_k‖ Θ^(7-1-k)/κ ≥ 1`), `h` is multiplied by `0.8 q^(-1/(4+7-1-k))`,
//!   `q = min(20, that quantity)`. Either counts a `newton_failures` and a `rejected`
//!   step; 20 consecutive failures within one `step()` give
//!   [`SolverError::NewtonDivergence`]. A non-finite stage value counts as divergence.
//! - A singular iteration matrix halves `h`; 5 consecutive singular factorisations give
//!   [`SolverError::SingularMatrix`].
//!
//! # Growing modes beyond the pole
//! The stability function has a real pole at `hλ = γ ≈ 3.64`; for a real eigenvalue
//! `λ > γ/h` of `J` (a mode growing faster than the step can follow) the step returns
//! a bounded, even sign-reversed value (`R(11) ≈ -1.2` against `e^11`), and the
//! embedded estimate, built to vanish as `|hλ| → ∞`, does not see it (0.84 for the
//! grinder's breakaway at `F0 = 1e5 N`, `hλ ≈ 11`, where `v1` came out negative).
//! `det(γ/h M - J) = det M · Π(γ/h - λ_i)` changes sign exactly when an odd number of
//! real eigenvalues lie beyond `γ/h` (complex pairs contribute `|γ/h - λ|² > 0`), and
//! its sign comes free with the LU. For `M = I` or an invertible diagonal `M`, a sign
//! unlike that of `det M` rejects the step before Newton (`rejected`, neither an
//! error-test nor a Newton failure) and halves `h`. Not covered: an even number of
//! such eigenvalues, growing complex pairs beyond the complex poles, and DAEs (the
//! reference sign would need `det J_aa`).
//!
//! # Reuse of the Jacobian and of the factorisations (RADAU5's rules)
//! - After an accepted step the Jacobian is *kept* when the last Newton iteration
//!   converged fast, `Θ ≤ 0.001` (a step converging in one iteration counts as
//!   `Θ = 0.001`); otherwise a new one is formed at the new point.
//! - When the Jacobian is kept and the proposed step ratio `h_new/h` lies in
//!   `[1, 1.2]`, the step size is left unchanged and both LU factorisations are reused.
//! - After a rejection (error test or Newton failure) a Jacobian computed at the
//!   current point is kept and only the matrices are refactorised for the new `h`;
//!   a Jacobian inherited from an earlier point is recomputed first.
//!
//! # Error estimate
//! Hairer's embedded estimate (IV.8, (8.19)–(8.20)), filtered through the real matrix:
//! `err = (γ/h M - J)⁻¹ [f(t0, y0) + M Σ DD_j z_j / h]`. On the first step and after a
//! rejection, when `‖err‖ ≥ 1`, it is filtered once more,
//! `err = (γ/h M - J)⁻¹ [f(t0, y0 + err) + M Σ DD_j z_j / h]`, which removes the
//! spurious growth of the estimate for very stiff components. The norm is the WRMS norm
//! with weights from `max(|y0|, |y1|)` ([`ErrorWeights`]); for index-1 DAEs the algebraic
//! components are included (RADAU5's treatment of index 1; index-2/3 scaling is not
//! implemented).
//!
//! # The rounding floor of algebraic components
//! An algebraic component is fixed by an equation evaluated in floating point, whose
//! rounding, `u Σ_j |J_ij y_j|` in that row, reaches `y_i` divided by `|J_ii|`. A
//! tolerance below that cannot be met by any `h` (ROBER-DAE's `y3` from
//! `0 = y1 + y2 + y3 - 1`: rounding 1.1e-16 against atol 1e-17 gave an estimate of 6.3
//! at every `h` and Newton stalled at `Θ = 0.5`). So both the error and the Newton
//! weights of an algebraic component are capped at `1/(10 u Σ_j |J_ij y_j| / |J_ii|)`,
//! from each new Jacobian (Hairer's 10u/rtol bound on κ, for the rounding a component
//! inherits from the others); components with `J_ii = 0` get no floor.
//!
//! # Tolerances
//! `rtol` and `atol` are used as given, as by every other method of the crate: the
//! `O(h⁴)` estimate (and so the dense output, whose interior error is also `O(h⁴)`) is
//! held at the tolerance, and the order-5 step-end values come out more accurate than
//! that (about 1-3 digits at rtol 1e-6..1e-10 on the test set). Hairer's RADAU5 instead maps
//! the tolerances to `rtol' = 0.1 rtol^(2/3)`, `atol' = atol · rtol'/rtol` before use, so
//! that its end-point error comes out near `rtol`; that mapping is deliberately not
//! applied (it would loosen the dense output, which events and mode switches restart
//! from, and multiply `atol` by up to ~200). Passing `rtol'`, `atol'` reproduces
//! RADAU5's calibration exactly; the work-precision curve is the same either way.
//!
//! # Step-size control
//! `h_new = h / quot`, `quot = clamp(err^(1/4)/fac, 1/8, 5)` with
//! `fac = min(0.9, 0.9 (1 + 2·7)/(k + 2·7))`, `k` the Newton iterations of the step
//! (more iterations, more caution); after the second accepted step Gustafsson's
//! predictive controller `quot = max(quot, clamp((h_acc/h)(err²/err_acc)^(1/4)/0.9, 1/8, 5))`.
//! A rejected first step is retried with `h/10`; no growth right after a rejection.
//!
//! # Dense output
//! The collocation polynomial of the last step, `u(t0 + θh) = y0 + Σ ℓ_i(θ) z_i`
//! (degree 3: order 3 at interior points, exact at the nodes).
//!
//! # Fixed steps
//! With `Options::with_fixed_step(h)` every step has size `h`, the error estimate is not
//! computed, and Newton iterates to rounding level (`κ = 10u/rtol`, up to 40
//! iterations); a Newton failure with a reused Jacobian is retried with a fresh one at
//! the same `h`, and a second failure is an error.
//!
//! # Counters
//! `rhs_evals`: 3 per Newton iteration, 1 per accepted step (`f` at the new point, for
//! the next estimate and Jacobian), 1 per extra filtering, the finite-difference
//! Jacobian's `n`, and at a (re)start 1 for `f(t0, y0)` plus 1 for the automatic initial
//! step (none with `h0` or a fixed step).
//! `lu_decomps`: one per factorisation of the *pair* (real `n × n` + complex `n × n`),
//! as Hairer's NDEC; in flops a pair costs about five real LUs. `linear_solves`: one
//! per system and right-hand side, i.e. 2 per Newton iteration (real + complex) and 1
//! per error estimate (2 with the extra filtering). `newton_iters`, `newton_failures`
//! as described above.

pub mod coefficients;

use coefficients::{ALPHA, BETA, C, DD, GAMMA, T, TI};

use crate::crossing::CrossingRetry;
use crate::error::{Result, SolverError};
use crate::fd;
use crate::initial_step::initial_step;
use crate::linalg::{DenseMatrix, Lu};
use crate::linalg_complex::{c64, ComplexLu};
use crate::methods::info::MethodInfo;
use crate::norm::ErrorWeights;
use crate::options::Options;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stats::Stats;
use crate::stepper::{all_finite, check_dense_request, check_state, field_accessors, next_step, span_to_stop, Stepper};

/// The registry entry of `radau5`.
pub const RADAU5_INFO: MethodInfo = MethodInfo {
    name: "radau5",
    family: "radau",
    order: 5,
    dense_order: 3,
    dae: true,
    summary: "Radau IIA 5 (RADAU5 scheme of Hairer-Wanner), 3-stage collocation, L-stable, index-1 DAE",
};

/// Newton iterations allowed per step (RADAU5's NIT).
const NIT: usize = 7;
/// Newton iterations allowed per step in fixed-step mode.
const NIT_FIXED: usize = 40;
/// Jacobian reuse threshold on the convergence rate (RADAU5's THET).
const THET: f64 = 0.001;
/// Keep `h` (and the LU) when `h_new/h` lies in `[QUOT1, QUOT2]`.
const QUOT1: f64 = 1.0;
/// See [`QUOT1`].
const QUOT2: f64 = 1.2;
/// Safety factor.
const SAFE: f64 = 0.9;
/// Bounds of `quot = h/h_new`: `h_new ∈ [h/FACL, h/FACR]`.
const FACL: f64 = 5.0;
/// See [`FACL`].
const FACR: f64 = 0.125;
/// Consecutive Newton failures in one `step()` before giving up.
const MAX_NEWTON_FAILURES: usize = 20;
/// Consecutive singular factorisations before giving up.
const MAX_SINGULAR: usize = 5;

/// The outcome of forming and factorising the iteration matrices.
#[derive(PartialEq)]
enum Factor {
    /// Both factorised.
    Ok,
    /// A zero or non-finite pivot.
    Singular,
    /// Factorised, but `J` has a real eigenvalue `λ > γ/h`: a growing mode the step
    /// cannot follow (see the pole test in the module documentation).
    BeyondPole,
}

/// The outcome of one Newton solve.
enum Newton {
    /// Converged after this many iterations.
    Converged(usize),
    /// Failed; retry with `h` times this factor. `non_finite`: a stage value was NaN/inf.
    Failed { factor: f64, non_finite: bool },
}

/// The Radau IIA (order 5) integrator for problem `P`.
#[derive(Debug)]
pub struct Radau5<P> {
    problem: P,
    opts: Options,
    n: usize,
    t: f64,
    t_prev: f64,
    /// Step to try next.
    h: f64,
    /// Size of the last accepted step (0 before the first).
    h_last: f64,
    t_stop: Option<f64>,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_new: Vec<f64>,
    /// Stage increments `Z` of the current attempt, stage `i` at `[i n, (i+1) n)`.
    z: Vec<f64>,
    /// Transformed increments `W = (T⁻¹ ⊗ I) Z`.
    w: Vec<f64>,
    /// `Z` of the last accepted step (dense output, starting values).
    z_acc: Vec<f64>,
    /// Stage right-hand sides.
    f: Vec<f64>,
    /// `M W` (scratch).
    mw: Vec<f64>,
    /// `f(t, y)` at the current point.
    f0: Vec<f64>,
    /// Real right-hand side / solution.
    r1: Vec<f64>,
    /// Complex right-hand side / solution.
    rc: Vec<c64>,
    err: Vec<f64>,
    mz: Vec<f64>,
    ytmp: Vec<f64>,
    ftmp: Vec<f64>,
    jac: DenseMatrix,
    lu: Lu,
    clu: ComplexLu,
    /// Error weights `1/(atol + rtol·|y|)`.
    weights: ErrorWeights,
    /// Newton weights (from `y` at the step's start).
    newton_w: Vec<f64>,
    /// Relative tolerance.
    rtol: f64,
    /// Newton stopping constant κ.
    fnewt: f64,
    /// `η` carried from step to step.
    faccon: f64,
    /// Last convergence rate.
    theta: f64,
    /// A Jacobian is held (possibly from an earlier point).
    jac_valid: bool,
    /// The held Jacobian was evaluated at the current `(t, y)`.
    jac_fresh: bool,
    /// The step size the held factorisations belong to (NaN: none).
    lu_h: f64,
    /// `z_acc` holds a step (starting values can be extrapolated).
    have_history: bool,
    /// No step accepted since the (re)start.
    first: bool,
    /// The last attempt was rejected.
    last_rejected: bool,
    /// Retries that end just past a crossed guard.
    crossing: CrossingRetry,
    /// Predictive controller: accepted steps since the restart, last accepted `h`, `err`.
    accepted_run: usize,
    h_acc: f64,
    err_acc: f64,
    /// The last accepted error estimate (1 after a restart): scales κ.
    err_last: f64,
    /// Rounding floor of each algebraic component's scale (0: none), from the Jacobian.
    alg_floor: Vec<f64>,
    /// Components with a zero row of `M`.
    algebraic: Vec<bool>,
    /// `sign det(γ/h M - J)` for `h → 0` when known without a factorisation
    /// (`M = I` or an invertible diagonal `M`), for the pole test.
    det_ref: Option<f64>,
    stats: Stats,
    steps_this_run: usize,
}

impl<P: OdeProblem> Radau5<P> {
    /// A stepper at `(t0, y0)`.
    ///
    /// # Errors
    /// Invalid options, a state of the wrong size or not finite, a mass matrix of the
    /// wrong size, or a non-finite `f(t0, y0)`.
    pub fn new(problem: P, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let n = problem.dim();
        let storage = crate::linalg::Storage::for_own_method(&problem, opts.linear_solver)?;
        opts.validate(n)?;
        check_state(n, t0, y0)?;
        match problem.mass() {
            MassMatrix::Identity => {}
            MassMatrix::Diagonal(d) if d.len() == n => {}
            MassMatrix::Dense(m) if m.nrows() == n && m.ncols() == n => {}
            _ => return Err(SolverError::InvalidProblem(format!("mass matrix does not match dimension {n}"))),
        }
        let rtol = opts.rtol;
        let uround = f64::EPSILON;
        let fnewt = (10.0 * uround / rtol).max(0.03_f64.min(rtol.sqrt()));
        let weights = ErrorWeights::new(rtol, opts.atol_vector(n));
        let algebraic = problem.mass().algebraic_components(n);
        let det_ref = match problem.mass() {
            MassMatrix::Identity => Some(1.0),
            MassMatrix::Diagonal(d) if d.iter().all(|&v| v != 0.0) => {
                Some(if d.iter().filter(|&&v| v < 0.0).count() % 2 == 1 { -1.0 } else { 1.0 })
            }
            _ => None,
        };
        let mut me = Self {
            problem,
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
            z: vec![0.0; 3 * n],
            w: vec![0.0; 3 * n],
            z_acc: vec![0.0; 3 * n],
            f: vec![0.0; 3 * n],
            mw: vec![0.0; 3 * n],
            f0: vec![0.0; n],
            r1: vec![0.0; n],
            rc: vec![c64::new(0.0, 0.0); n],
            err: vec![0.0; n],
            mz: vec![0.0; n],
            ytmp: vec![0.0; n],
            ftmp: vec![0.0; n],
            jac: DenseMatrix::with_storage(n, &storage),
            lu: Lu::with_storage(n, &storage),
            clu: ComplexLu::with_storage(n, &storage),
            weights,
            newton_w: vec![0.0; n],
            rtol,
            fnewt,
            faccon: 1.0,
            theta: THET,
            jac_valid: false,
            jac_fresh: false,
            lu_h: f64::NAN,
            have_history: false,
            first: true,
            last_rejected: false,
            crossing: CrossingRetry::default(),
            accepted_run: 0,
            h_acc: 0.0,
            err_acc: 1e-2,
            err_last: 1.0,
            alg_floor: vec![0.0; n],
            algebraic,
            det_ref,
            stats: Stats::default(),
            steps_this_run: 0,
        };
        me.restart(t0)?;
        Ok(me)
    }

    fn restart(&mut self, t0: f64) -> Result<()> {
        self.t = t0;
        self.t_prev = t0;
        self.h_last = 0.0;
        self.y_prev.copy_from_slice(&self.y);
        self.have_history = false;
        self.first = true;
        self.last_rejected = false;
        self.crossing.reset();
        self.jac_valid = false;
        self.jac_fresh = false;
        self.lu_h = f64::NAN;
        self.faccon = 1.0;
        self.theta = THET;
        self.accepted_run = 0;
        self.h_acc = 0.0;
        self.err_acc = 1e-2;
        self.err_last = 1.0;
        self.steps_this_run = 0;
        self.problem.rhs(t0, &self.y, &mut self.f0);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f0) {
            return Err(SolverError::NonFinite { t: t0 });
        }
        self.weights.update(&self.y, &self.y);
        self.h = match self.opts.fixed_step.or(self.opts.h0) {
            Some(h0) => h0.min(self.opts.h_max),
            None => {
                let span = span_to_stop(t0, self.t_stop);
                // The estimate is O(h⁴): HINIT's exponent 1/(p+1) with p = 3.
                let h = initial_step(
                    &self.problem,
                    t0,
                    &self.y,
                    &self.f0,
                    self.weights.weights(),
                    3,
                    self.opts.h_max,
                    span,
                    &mut self.ytmp,
                    &mut self.ftmp,
                    &mut self.stats,
                );
                if h.is_finite() && h > 0.0 {
                    h
                } else {
                    1e-6
                }
            }
        };
        Ok(())
    }

    fn fixed(&self) -> bool {
        self.opts.fixed_step.is_some()
    }

    /// Jacobian at the current point (analytic or finite differences).
    ///
    /// # Errors
    /// A Jacobian outside its declared structure ([`fd::check_fits`]).
    fn compute_jacobian(&mut self) -> Result<()> {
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
        self.jac_valid = true;
        self.jac_fresh = true;
        self.lu_h = f64::NAN;
        crate::norm::rounding_floor(&self.jac, &self.y, &self.algebraic, &mut self.alg_floor);
        Ok(())
    }

    /// Forms and factorises `γ/h M - J` and `(α + iβ)/h M - J`. Counts one decomposition.
    fn factor(&mut self, h: f64) -> Factor {
        let n = self.n;
        self.stats.lu_decomps += 1;
        self.lu_h = f64::NAN;
        let mass = self.problem.mass();
        let m = self.lu.matrix_mut();
        for (dst, &src) in m.as_mut_slice().iter_mut().zip(self.jac.as_slice()) {
            *dst = -src;
        }
        mass.add_scaled(GAMMA / h, m);
        let (ar, ai) = (ALPHA / h, BETA / h);
        let cm = self.clu.matrix_mut();
        for (dst, &src) in cm.iter_mut().zip(self.jac.as_slice()) {
            *dst = c64::new(-src, 0.0);
        }
        let at = |i: usize, j: usize| self.jac.offset(i, j);
        match mass {
            MassMatrix::Identity => {
                for i in 0..n {
                    cm[at(i, i).unwrap_or(0)] += c64::new(ar, ai);
                }
            }
            MassMatrix::Diagonal(d) => {
                for i in 0..n {
                    cm[at(i, i).unwrap_or(0)] += c64::new(ar * d[i], ai * d[i]);
                }
            }
            MassMatrix::Dense(mm) => {
                for j in 0..n {
                    for i in 0..n {
                        let v = mm[(i, j)];
                        // Outside a band M is zero (checked when the method is built).
                        if let (true, Some(k)) = (v != 0.0, at(i, j)) {
                            cm[k] += c64::new(ar * v, ai * v);
                        }
                    }
                }
            }
        }
        if self.lu.factor().is_err() || self.clu.factor().is_err() {
            return Factor::Singular;
        }
        self.lu_h = h;
        // det(γ/h M - J) = det M · Π (γ/h - λ_i): complex pairs and λ < γ/h keep its
        // sign, so a sign unlike that of det M means a real eigenvalue λ > γ/h.
        if self.det_ref.is_some_and(|s| self.lu.det_sign() != s) {
            return Factor::BeyondPole;
        }
        Factor::Ok
    }

    /// Starting values `Z`, `W` for a step of size `h` from the current point.
    fn starting_values(&mut self, h: f64) {
        let n = self.n;
        if !self.have_history || self.h_last == 0.0 {
            self.z.fill(0.0);
            self.w.fill(0.0);
            return;
        }
        let r = h / self.h_last;
        let [a1, a2, a3] = thirds(&self.z_acc, n);
        for (i, zi) in self.z.chunks_exact_mut(n).enumerate() {
            let l = coefficients::lagrange(1.0 + C[i] * r);
            for (k, zk) in zi.iter_mut().enumerate() {
                *zk = l[0] * a1[k] + l[1] * a2[k] + (l[2] - 1.0) * a3[k];
            }
        }
        let [z1, z2, z3] = thirds(&self.z, n);
        let [w1, w2, w3] = thirds_mut(&mut self.w, n);
        for k in 0..n {
            let (a, b, c) = (z1[k], z2[k], z3[k]);
            w1[k] = TI[0][0] * a + TI[0][1] * b + TI[0][2] * c;
            w2[k] = TI[1][0] * a + TI[1][1] * b + TI[1][2] * c;
            w3[k] = TI[2][0] * a + TI[2][1] * b + TI[2][2] * c;
        }
    }

    /// The simplified Newton iteration for a step of size `h` from the current point.
    fn newton(&mut self, h: f64) -> Newton {
        let n = self.n;
        let fixed = self.fixed();
        let nit = if fixed { NIT_FIXED } else { NIT };
        let uround = f64::EPSILON;
        // κ times the last accepted estimate when that lies below the tolerance: the
        // iteration error stays a small part of the error the estimate measures
        // (module documentation, "Newton iteration"); never below rounding, 10u/rtol.
        let fnewt = if fixed {
            10.0 * uround / self.rtol
        } else {
            (self.fnewt * self.err_last.min(1.0)).max(10.0 * uround / self.rtol)
        };
        // A correction this small is at rounding level (fixed-step mode only).
        let floor = 10.0 * fnewt;
        let (fac1, alphn, betan) = (GAMMA / h, ALPHA / h, BETA / h);
        self.faccon = self.faccon.max(uround).powf(0.8);
        self.theta = THET;
        let mut dyno_old = 0.0;
        let mut thq_old = 0.0;
        let mut k = 0usize;
        let nf = |factor: f64| Newton::Failed { factor, non_finite: false };
        loop {
            if k >= nit {
                return nf(0.5);
            }
            // Stage right-hand sides.
            for (i, (zi, fi)) in self.z.chunks_exact(n).zip(self.f.chunks_exact_mut(n)).enumerate() {
                for ((t, &y), &z) in self.ytmp.iter_mut().zip(&self.y).zip(zi) {
                    *t = y + z;
                }
                self.problem.rhs(self.t + C[i] * h, &self.ytmp, fi);
                self.stats.rhs_evals += 1;
            }
            if !all_finite(&self.f) {
                return Newton::Failed { factor: 0.5, non_finite: true };
            }
            // M W (W itself for the identity).
            let mass = self.problem.mass();
            let mw = if mass.is_identity() {
                &self.w
            } else {
                for i in 0..3 {
                    mass.apply(&self.w[i * n..(i + 1) * n], &mut self.mw[i * n..(i + 1) * n]);
                }
                &self.mw
            };
            // Right-hand sides of the real and complex systems.
            let ([f1, f2, f3], [m1, m2, m3]) = (thirds(&self.f, n), thirds(mw, n));
            let (r1, rc) = (&mut self.r1[..n], &mut self.rc[..n]);
            for j in 0..n {
                let (f1, f2, f3) = (f1[j], f2[j], f3[j]);
                let g1 = TI[0][0] * f1 + TI[0][1] * f2 + TI[0][2] * f3;
                let g2 = TI[1][0] * f1 + TI[1][1] * f2 + TI[1][2] * f3;
                let g3 = TI[2][0] * f1 + TI[2][1] * f2 + TI[2][2] * f3;
                let (m1, m2, m3) = (m1[j], m2[j], m3[j]);
                r1[j] = g1 - fac1 * m1;
                rc[j] = c64::new(g2 - alphn * m2 + betan * m3, g3 - betan * m2 - alphn * m3);
            }
            self.lu.solve_in_place(&mut self.r1);
            self.clu.solve_in_place(&mut self.rc);
            self.stats.linear_solves += 2;
            self.stats.newton_iters += 1;
            k += 1;
            let mut s = 0.0;
            for ((&wj, &r), &c) in self.newton_w.iter().zip(&self.r1).zip(&self.rc) {
                let (a, b, c) = (r * wj, c.re * wj, c.im * wj);
                s += a * a + b * b + c * c;
            }
            let dyno = (s / (3 * n) as f64).sqrt();
            if !dyno.is_finite() {
                return Newton::Failed { factor: 0.5, non_finite: true };
            }
            let at_floor = fixed && dyno <= floor;
            if k > 1 && k < nit {
                let thq = dyno / dyno_old;
                self.theta = if k == 2 { thq } else { (thq * thq_old).sqrt() };
                thq_old = thq;
                if self.theta < 0.99 {
                    self.faccon = self.theta / (1.0 - self.theta);
                    if !fixed {
                        let left = nit - 1 - k;
                        let dyth = self.faccon * dyno * self.theta.powi(left as i32) / fnewt;
                        if dyth >= 1.0 {
                            let qnewt = dyth.clamp(1e-4, 20.0);
                            return nf(0.8 * qnewt.powf(-1.0 / (4.0 + left as f64)));
                        }
                    }
                } else if !at_floor {
                    return nf(0.5);
                }
            }
            dyno_old = dyno.max(uround);
            // W += ΔW, Z = (T ⊗ I) W.
            let [w1, w2, w3] = thirds_mut(&mut self.w, n);
            let [z1, z2, z3] = thirds_mut(&mut self.z, n);
            let (r1, rc) = (&self.r1[..n], &self.rc[..n]);
            for j in 0..n {
                w1[j] += r1[j];
                w2[j] += rc[j].re;
                w3[j] += rc[j].im;
                let (a, b, c) = (w1[j], w2[j], w3[j]);
                z1[j] = T[0][0] * a + T[0][1] * b + T[0][2] * c;
                z2[j] = T[1][0] * a + T[1][1] * b + T[1][2] * c;
                z3[j] = T[2][0] * a + T[2][1] * b + T[2][2] * c;
            }
            if self.faccon * dyno <= fnewt || at_floor {
                return Newton::Converged(k);
            }
        }
    }

    /// Hairer's error estimate for the converged stages of a step of size `h`
    /// (the new state must be in `y_new`).
    fn error_estimate(&mut self, h: f64) -> f64 {
        let n = self.n;
        let (d1, d2, d3) = (DD[0] / h, DD[1] / h, DD[2] / h);
        let [z1, z2, z3] = thirds(&self.z, n);
        for (j, t) in self.ftmp.iter_mut().enumerate() {
            *t = d1 * z1[j] + d2 * z2[j] + d3 * z3[j];
        }
        self.problem.mass().apply(&self.ftmp, &mut self.mz);
        for j in 0..n {
            self.err[j] = self.f0[j] + self.mz[j];
        }
        self.lu.solve_in_place(&mut self.err);
        self.stats.linear_solves += 1;
        self.weights.update(&self.y, &self.y_new);
        self.weights.apply_floor(&self.alg_floor);
        let mut e = self.weights.wrms(&self.err).max(1e-10);
        if e >= 1.0 && (self.first || self.last_rejected) {
            for j in 0..n {
                self.ytmp[j] = self.y[j] + self.err[j];
            }
            self.problem.rhs(self.t, &self.ytmp, &mut self.ftmp);
            self.stats.rhs_evals += 1;
            for j in 0..n {
                self.err[j] = self.ftmp[j] + self.mz[j];
            }
            self.lu.solve_in_place(&mut self.err);
            self.stats.linear_solves += 1;
            e = self.weights.wrms(&self.err).max(1e-10);
        }
        if e.is_finite() {
            e
        } else {
            f64::INFINITY
        }
    }

    /// Newton weights at the current point.
    fn update_newton_weights(&mut self) {
        self.weights.update(&self.y, &self.y);
        self.weights.apply_floor(&self.alg_floor);
        self.newton_w.copy_from_slice(self.weights.weights());
    }
}

/// The three stage blocks `[0, n)`, `[n, 2n)`, `[2n, 3n)` of `v`, each of
/// length exactly `n` (so indexed loops over them carry no bounds checks).
fn thirds(v: &[f64], n: usize) -> [&[f64]; 3] {
    let (a, rest) = v[..3 * n].split_at(n);
    let (b, c) = rest.split_at(n);
    [a, b, c]
}

/// Mutable [`thirds`].
fn thirds_mut(v: &mut [f64], n: usize) -> [&mut [f64]; 3] {
    let (a, rest) = v[..3 * n].split_at_mut(n);
    let (b, c) = rest.split_at_mut(n);
    [a, b, c]
}

impl<P: OdeProblem> Stepper for Radau5<P> {
    type Problem = P;

    field_accessors!(h_next = h);

    fn method_name(&self) -> &'static str {
        RADAU5_INFO.name
    }

    fn order(&self) -> usize {
        RADAU5_INFO.order
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn dense_order(&self) -> usize {
        RADAU5_INFO.dense_order
    }

    fn step(&mut self) -> Result<()> {
        let n = self.n;
        let fixed = self.fixed();
        let mut newton_failures = 0usize;
        let mut singular = 0usize;
        self.update_newton_weights();
        loop {
            let (h, hits_stop) = next_step(
                self.t,
                self.h,
                self.opts.h_max,
                self.t_stop,
                self.steps_this_run,
                self.opts.max_steps,
                fixed,
            )?;
            self.steps_this_run += 1;
            if !self.jac_valid {
                self.compute_jacobian()?;
            }
            let factored = if self.lu_h == h { Factor::Ok } else { self.factor(h) };
            if factored == Factor::BeyondPole && !fixed {
                self.stats.rejected += 1;
                self.last_rejected = true;
                if !self.jac_fresh {
                    self.jac_valid = false;
                }
                self.h = 0.5 * h;
                continue;
            }
            if factored == Factor::Singular {
                singular += 1;
                self.stats.rejected += 1;
                self.last_rejected = true;
                if singular >= MAX_SINGULAR || (fixed && self.jac_fresh) {
                    return Err(SolverError::SingularMatrix { t: self.t });
                }
                if !self.jac_fresh {
                    self.jac_valid = false;
                }
                if !fixed {
                    self.h = 0.5 * h;
                }
                continue;
            }
            singular = 0;
            self.starting_values(h);
            let iters = match self.newton(h) {
                Newton::Converged(k) => k,
                Newton::Failed { factor, non_finite } => {
                    newton_failures += 1;
                    self.stats.newton_failures += 1;
                    self.stats.rejected += 1;
                    self.last_rejected = true;
                    let t = self.t;
                    if fixed {
                        if self.jac_fresh {
                            return Err(if non_finite {
                                SolverError::NonFinite { t }
                            } else {
                                SolverError::NewtonDivergence { t }
                            });
                        }
                        self.jac_valid = false;
                        continue;
                    }
                    if newton_failures >= MAX_NEWTON_FAILURES {
                        return Err(if non_finite {
                            SolverError::NonFinite { t }
                        } else {
                            SolverError::NewtonDivergence { t }
                        });
                    }
                    self.h = h * factor;
                    if !self.jac_fresh {
                        self.jac_valid = false;
                    }
                    continue;
                }
            };
            for j in 0..n {
                self.y_new[j] = self.y[j] + self.z[2 * n + j];
            }
            let err = if fixed { 0.0 } else { self.error_estimate(h) };
            // Step-size proposal (RADAU5): caution grows with the Newton iterations.
            let fac = SAFE.min(SAFE * (1.0 + 2.0 * NIT as f64) / (iters as f64 + 2.0 * NIT as f64));
            // Fourth roots as two square roots: one instruction each, where
            // `powf` is a library call costing several percent of a small step.
            let mut quot = (err.sqrt().sqrt() / fac).clamp(FACR, FACL);
            if !err.is_finite() {
                quot = FACL;
            }
            if !fixed && err >= 1.0 {
                self.stats.rejected += 1;
                self.stats.error_test_failures += 1;
                let h_controller = if self.first { 0.1 * h } else { h / quot };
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
                self.last_rejected = true;
                if !self.jac_fresh {
                    self.jac_valid = false;
                }
                continue;
            }
            // Accept.
            if self.accepted_run >= 1 {
                let facgus = ((self.h_acc / h) * (err * err / self.err_acc).sqrt().sqrt() / SAFE).clamp(FACR, FACL);
                quot = quot.max(facgus);
            }
            self.h_acc = h;
            self.err_acc = err.max(1e-2);
            self.err_last = err;
            self.accepted_run += 1;
            let mut h_new = (h / quot).min(self.opts.h_max);
            if self.last_rejected {
                h_new = h_new.min(h);
            }
            self.stats.steps += 1;
            self.t_prev = self.t;
            self.h_last = h;
            std::mem::swap(&mut self.y_prev, &mut self.y);
            std::mem::swap(&mut self.y, &mut self.y_new);
            std::mem::swap(&mut self.z, &mut self.z_acc);
            self.have_history = true;
            self.t = if hits_stop { self.t_stop.unwrap_or(self.t + h) } else { self.t + h };
            self.first = false;
            self.last_rejected = false;
            self.crossing.reset();
            self.jac_fresh = false;
            self.problem.rhs(self.t, &self.y, &mut self.f0);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.f0) {
                return Err(SolverError::NonFinite { t: self.t });
            }
            // Reuse rules: keep J after fast convergence; keep h and the LU when the
            // proposed change is small.
            if self.theta <= THET {
                let qt = h_new / h;
                if (QUOT1..=QUOT2).contains(&qt) {
                    h_new = h;
                }
            } else {
                self.jac_valid = false;
                self.lu_h = f64::NAN;
            }
            self.h = match self.opts.fixed_step {
                Some(hf) => hf,
                None => h_new,
            };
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
        let l = coefficients::lagrange(theta);
        let za = &self.z_acc;
        for j in 0..n {
            out[j] = self.y_prev[j] + l[0] * za[j] + l[1] * za[n + j] + l[2] * za[2 * n + j];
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
mod tests;
