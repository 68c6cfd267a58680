//! `bdf`: variable-order (1–5), variable-step backward differentiation formulas for
//! `M y' = f(t, y)`, including singular mass matrices (semi-explicit index-1 DAEs).
//!
//! # Form
//! **Fixed-leading-coefficient BDF in Nordsieck form**, as in VODE and CVODE (Jackson &
//! Sacks-Davis 1980; Brown, Byrne & Hindmarsh 1989; Hindmarsh et al. 2005). The history
//! is the Nordsieck array `z_j = h^j y^(j)/j!`, `j = 0..=q` ([`nordsieck`]): predicting
//! is a Pascal-matrix product, changing the step is a diagonal rescaling (no
//! interpolation of past values, unlike the quasi-constant-step form of ode15s/scipy),
//! and the dense output of the last step is the history polynomial itself. The
//! leading coefficient of the variable-step formula is held at its constant-step
//! value, so the iteration matrix `M - γ J` with `γ = h / l_1` changes only with `h` and
//! `q`, which is what makes Jacobian and LU reuse across steps effective. Divided
//! differences (DASSL's variable-coefficient form) are more accurate under frequent
//! step changes, but change the matrix every step; for stiff problems on which the
//! factorisation dominates the cost, the fixed-leading-coefficient form wins.
//!
//! # Corrector and Newton iteration (`newton.rs`)
//! With `y_n = z_0(pred) + Δ` the step solves
//! `G(Δ) = M (z_1(pred)/l_1 + Δ) - γ f(t_n, z_0(pred) + Δ) = 0` by simplified Newton
//! with the matrix `M - γ_p J` (LU from [`crate::linalg::Lu`]), where `γ_p` is the `γ`
//! of the last factorisation; when `γ ≠ γ_p` the correction is scaled by
//! `2/(1 + γ/γ_p)` (CVODE). At most 3 iterations; the rate `ρ = max(0.3 ρ_old,
//! ‖δ_m‖/‖δ_{m-1}‖)` is carried from step to step, and the iteration has converged
//! when `‖δ‖ min(1, ρ) ≤ 0.1/tq_2`, i.e. a tenth of the error-test tolerance;
//! `‖δ_m‖ > 2 ‖δ_{m-1}‖` is divergence. Norms are the WRMS norm with weights from the
//! state at the start of the step.
//!
//! **Reuse rules** (CVODE's, with RADAU5's rule after a Newton failure):
//! - the LU is rebuilt at the first step after a (re)start, after any failed attempt,
//!   when `|γ/γ_p - 1| > 0.3`, and when it is 20 steps old if `γ ≠ γ_p` or a Jacobian is
//!   due (renewing an unchanged matrix would be wasted work);
//! - the Jacobian is re-evaluated (at the predicted point) at the first step, when it
//!   is 50 steps old, and when the Newton iteration fails with a Jacobian that was not
//!   evaluated for the current attempt (then the same attempt is retried at once);
//! - a Newton failure with a Jacobian evaluated for the attempt rejects the step and
//!   retries with `h/4` (the same Jacobian, a new LU); ten such failures in one step
//!   give [`SolverError::NewtonDivergence`] (or [`SolverError::SingularMatrix`] if the
//!   last failure was a singular matrix, [`SolverError::NonFinite`] if it was a NaN).
//!
//! # Error test, order and step selection
//! The local error estimate is `tq_2 ‖Δ‖` with `Δ = y_n - y_n(pred)` (CVODE's constant:
//! at constant steps `tq_2` is the BDF error constant `β_q/(q+1)`); the step is accepted
//! when it is at most 1. After `q + 1` steps at one order (and then every other step)
//! the errors at orders `q - 1` (from `z_q`), `q` and `q + 1` (from the difference of
//! two successive corrections) give step ratios `η = 1/((b·err)^(1/(k+1)) + 10⁻⁶)`
//! (`b` = 6, 6, 10) and the order with the largest `η` is taken. The step is only
//! changed when `η ≥ 1.5` (it never shrinks after an accepted step), `η ≤ 10` (10⁴ on
//! the very first step), and `h ≤ h_max`. An error-test failure retries with
//! `η ∈ [0.1, 1]` from the estimate (at most 0.2 after two failures); after three, the
//! order is lowered; at order one the derivative is re-evaluated.
//!
//! # NDF variant
//! With [`BdfOptions::ndf`] (`--solver bdf.ndf=true`) the formulas are the numerical
//! differentiation formulas of Klopfenstein and Shampine, as in ode15s (Shampine &
//! Reichelt 1997), diffsol and Julia's FBDF: order `k` adds `-κ_k γ_k (y_n -
//! y_n(pred))` to the BDF, which in Nordsieck form only scales the corrector's `l_1`
//! by `1 - κ_k` (the history update is unchanged) and the error-test constants by the
//! ratio of the error constants (`ndf_error_factor`). Measured here it takes 3–15 %
//! fewer steps than the BDF at equal accuracy on HIRES, ROBER, OREGO and VDPOL, not
//! consistently, so it is not the default (docs/methods.md).
//!
//! # Algebraic components
//! For index-1 DAEs the algebraic components converge with the order of the formula
//! (Brenan, Campbell & Petzold, ch. 3), so the predictor–corrector estimate is valid for
//! them and, as in DASSL and IDA by default, **they stay in the error test and in the
//! order selection** with the same weights as the differential ones, unless the problem
//! declares them exempt ([`OdeProblem::suppressed_algebraic_components`], IDA's
//! `IDASetSuppressAlg`, DASSL's `info(16)`): a declared component is left out of the
//! error test and the order selection but stays in the Newton convergence test.
//! [`BdfOptions::suppress_algebraic`] overrides the declaration either way.
//! At a (re)start the derivative `y'_0` is made consistent: differential rows from
//! `M y' = f`, algebraic rows (zero rows of `M`) from the differentiated constraint
//! `J_i y' + ∂f_i/∂t = 0` (one Jacobian, one LU, one solve). For a diagonal mass matrix
//! the algebraic components are first projected onto the constraint by a few Newton
//! steps on `f_alg(t_0, y_d, y_a) = 0` when they violate it by more than a thousandth of
//! the tolerance (events and mode switches may leave them inconsistent), so
//! [`Stepper::y`] after [`Stepper::reinit`] can differ from the state passed in there.
//! For a dense singular `M` whose matrix of rows is singular, `y'_0 = 0` is used and
//! the small initial step takes care of it.
//!
//! # Start, fixed order, fixed step
//! Each (re)start is at order 1 with the step from `initial_step`
//! (Hairer–Wanner's HINIT for order 1). [`BdfOptions::fixed_order`] runs at one order:
//! the order rises by one per step up to `max_order` and stays there; with
//! [`Bdf::set_history`] the run starts at that order from given past values (exact
//! ones for order studies). With [`Options::fixed_step`] every step has exactly that
//! size and is accepted whatever the error estimate; the Jacobian and LU are then
//! renewed every step and Newton is iterated to rounding level (at most 20
//! iterations; a failure is an error, since the step may not shrink).
//!
//! # Counters
//! `steps` accepted steps; `rejected` error-test failures plus Newton failures;
//! `rhs_evals` one per Newton iteration, one at each predicted point, plus the
//! finite-difference columns, the initial-step estimate and start-up derivatives;
//! `jac_evals` Jacobian evaluations; `lu_decomps` factorisations (of `M - γJ`, and of
//! the start-up matrix for DAEs); `linear_solves` one per Newton iteration (plus
//! start-up solves); `newton_iters` Newton iterations; `newton_failures` Newton
//! failures that rejected a step (a failure cured at once by a fresh Jacobian shows up
//! as an extra `jac_evals`, not here).
//!
//! Not implemented: CVODE's stability-limit detection (BDF orders 3–5 are not
//! A-stable; on problems with eigenvalues near the imaginary axis, cap `max_order`).

mod newton;
pub mod nordsieck;

pub use nordsieck::MAX_ORDER;

use crate::error::{Result, SolverError};
use crate::initial_step::initial_step;
use crate::linalg::{DenseMatrix, Lu};
use crate::methods::info::MethodInfo;
use crate::norm::{wrms, ErrorWeights};
use crate::options::Options;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stats::Stats;
use crate::stepper::{all_finite, check_dense_request, check_state, field_accessors, next_step, span_to_stop, Stepper};
use newton::Failure;
use nordsieck::LEN;

/// The registry entry: dense output order is the current order, at most 5.
pub const BDF_INFO: MethodInfo = MethodInfo {
    name: "bdf",
    family: "bdf",
    order: MAX_ORDER,
    dense_order: MAX_ORDER,
    dae: true,
    summary: "variable-order BDF 1-5, fixed-leading-coefficient Nordsieck form (CVODE-style), index-1 DAE",
};

/// Options specific to [`Bdf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BdfOptions {
    /// Highest order used (1..=5).
    pub max_order: usize,
    /// Run at `max_order` without order selection (reached by raising the order one
    /// per step from the start, or at once from [`Bdf::set_history`]).
    pub fixed_order: bool,
    /// Which algebraic components are left out of the error test and order
    /// selection: `None` (the default) follows the problem's declaration
    /// ([`OdeProblem::suppressed_algebraic_components`]), `Some(true)` leaves out
    /// every algebraic component (IDA's `IDASetSuppressAlg` with the full `id`
    /// vector), `Some(false)` keeps all of them in.
    pub suppress_algebraic: Option<bool>,
    /// Use the numerical differentiation formulas (NDF, Klopfenstein–Shampine) instead
    /// of the BDF: each order `k` adds `-κ_k γ_k (y_n - y_n(pred))` to the formula
    /// (Shampine & Reichelt 1997), see `ndf_error_factor`.
    pub ndf: bool,
    /// Keep the components the problem declares non-negative
    /// ([`OdeProblem::nonnegative_components`]) from going negative (the default),
    /// or ignore the declaration (`false`: as CVODE without constraints, for
    /// comparisons with codes that have none).
    pub nonnegative: bool,
    /// After an accepted step the step size is kept when the proposed ratio
    /// `h_new / h` is below this bound (CVODE's `eta_max_fx` of
    /// `CVodeSetEtaFixedStepBounds`, default 1.5 there and here; at least 1): a
    /// Nordsieck step change costs a rescaling and possibly a new LU, so CVODE only
    /// changes when it gains 50 %. Shrinking before a failure is never proactive.
    pub eta_max_fx: f64,
    /// The corrector's convergence coefficient: Newton stops when its distance
    /// to the corrector's solution is below this fraction of the error-test
    /// tolerance (CVODE's `nlscoef` of `CVodeSetNonlinConvCoef`, default 0.1 there
    /// and here; in `[1e-6, 1]`). Smaller values converge each step further: fewer
    /// error-test failures and fewer steps at equal accuracy on the test set, but a
    /// less accurate run at equal tolerance (docs/performance.md §4). Below 1e-6
    /// the corrector is asked to converge past rounding at tight tolerances (HIRES
    /// at rtol 1e-12 runs out of steps at 1e-8).
    pub newton_coef: f64,
}

impl Default for BdfOptions {
    fn default() -> Self {
        Self {
            max_order: MAX_ORDER,
            fixed_order: false,
            suppress_algebraic: None,
            ndf: false,
            nonnegative: true,
            eta_max_fx: ETA_MAX_FX,
            newton_coef: newton::NEWTON_COEF,
        }
    }
}

impl BdfOptions {
    /// Fixed order `order`, for order studies.
    #[must_use]
    pub fn fixed(order: usize) -> Self {
        Self { max_order: order, fixed_order: true, ..Self::default() }
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] for an order outside 1..=5.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_ORDER).contains(&self.max_order) {
            return Err(SolverError::InvalidOption(format!("BDF order must be 1..=5, got {}", self.max_order)));
        }
        if !(self.eta_max_fx.is_finite() && self.eta_max_fx >= 1.0) {
            return Err(SolverError::InvalidOption(format!(
                "bdf.eta_max_fx must be a finite number >= 1, got {}",
                self.eta_max_fx
            )));
        }
        if !(self.newton_coef.is_finite() && (1e-6..=1.0).contains(&self.newton_coef)) {
            return Err(SolverError::InvalidOption(format!(
                "bdf.newton_coef must lie in [1e-6, 1], got {:e}",
                self.newton_coef
            )));
        }
        Ok(())
    }
}

// Constants of the step and order selection (CVODE's names in brackets).
/// Default of [`BdfOptions::eta_max_fx`] [THRESH, ETA_MAX_FX_DEFAULT].
const ETA_MAX_FX: f64 = 1.5;
/// Largest step ratio on the first step after a start [ETAMX1].
const ETA_MAX_FIRST: f64 = 1e4;
/// Largest step ratio otherwise [ETAMX2, ETAMX3].
const ETA_MAX: f64 = 10.0;
/// Smallest ratio after an error-test failure [ETAMIN].
const ETA_MIN_FAIL: f64 = 0.1;
/// Largest ratio after two or more error-test failures in one step [ETAMXF].
const ETA_MAX_REPEATED_FAIL: f64 = 0.2;
/// Ratio after a Newton failure [ETACF].
const ETA_NEWTON_FAIL: f64 = 0.25;
/// Error-test failures before the order is lowered [MXNEF1].
const ERR_FAILS_BEFORE_ORDER_DROP: usize = 3;
/// Newton failures in one step before giving up [MXNCF].
const MAX_NEWTON_FAILS: usize = 10;
/// Constraint failures in one step before giving up (CVODE's `MXNCF` for
/// constraint failures).
const MAX_CONSTRAINT_FAILS: usize = 10;
/// Constraint failures in one step before a violation at the Newton level is
/// projected to zero instead of cut.
const PROJECT_AFTER: usize = 2;
/// Safety factors on the error estimates at orders q-1, q, q+1 [BIAS1..3].
const BIAS_LOWER: f64 = 6.0;
const BIAS_SAME: f64 = 6.0;
const BIAS_HIGHER: f64 = 10.0;
/// Keeps the step ratio finite for a zero error [ADDON].
const ADDON: f64 = 1e-6;
/// Steps to wait before an order change after a restart at order one [LONG_WAIT].
const LONG_WAIT: usize = 10;

/// The NDF coefficients `κ_k`, `k = 0..=5` (index 0 unused), of Shampine & Reichelt,
/// "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18 (1997), Table 1; `κ_5 = 0` (the
/// order-5 NDF is the BDF).
const KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// `l_1` of the corrector of order `k` (`1 - κ_k` times the BDF's `γ_k = Σ_{j<=k} 1/j`).
///
/// The NDF of order `k` is `Σ_{j<=k} ∇^j y_n / j - κ_k γ_k (y_n - y_n(pred)) = h f_n`.
/// With `y_n = y_n(pred) + Δ` and the Nordsieck history interpolating the past
/// values (so that `Σ_j ∇^j y_n(pred) / j = z_1(pred)`), this is
/// `z_1(pred) + (1 - κ_k) γ_k Δ = h f_n`: the BDF's corrector with `l_1` scaled by
/// `1 - κ_k`, while the history update `z += l Δ` stays the BDF's (it only makes the
/// polynomial interpolate `y_n`).
fn ndf_l1_factor(k: usize) -> f64 {
    1.0 - KAPPA.get(k).copied().unwrap_or(0.0)
}

/// The ratio of the NDF's local error constant to the BDF's at order `k`.
///
/// Residual of the NDF: `-(κ_k γ_k + 1/(k+1)) h^(k+1) y^(k+1)` (Shampine & Reichelt
/// 1997, eq. 2.4), against `-(1/(k+1)) h^(k+1) y^(k+1)` for the BDF; the error in
/// `y_n` is the residual divided by the coefficient of `y_n`, `(1 - κ_k) γ_k` against
/// `γ_k`. So the error estimate `tq_2 ‖Δ‖` of the BDF is scaled by
/// `(1 + (k+1) κ_k γ_k) / (1 - κ_k)` (0.53, 0.45, 0.37, 0.55, 1 for `k` = 1..5).
fn ndf_error_factor(k: usize) -> f64 {
    let kappa = KAPPA.get(k).copied().unwrap_or(0.0);
    let gamma: f64 = (1..=k).map(|j| 1.0 / j as f64).sum();
    (1.0 + (k as f64 + 1.0) * kappa * gamma) / (1.0 - kappa)
}

/// The variable-order BDF integrator (registered as `bdf`).
#[derive(Debug)]
pub struct Bdf<P> {
    problem: P,
    opts: Options,
    bdf: BdfOptions,
    n: usize,
    t: f64,
    t_prev: f64,
    t_stop: Option<f64>,
    /// Nordsieck array, `max_order + 1` columns; column `max_order` also stores the last
    /// correction for the order-raise estimate while `q < max_order`.
    z: Vec<f64>,
    /// The array at the start of the current attempt (restored after a failure).
    z_saved: Vec<f64>,
    /// Current order (the order of the last accepted step between steps).
    q: usize,
    /// Step the array is scaled to (the last accepted step between steps).
    h: f64,
    /// Size of the last accepted step (0 before the first).
    h_used: f64,
    /// Order and step chosen for the next step, applied when it starts.
    q_next: usize,
    h_next: f64,
    /// `tau[i]`: the `i`-th most recent accepted step size.
    tau: [f64; LEN],
    l: [f64; LEN],
    /// Leading coefficient of the corrector equation: `l[1]`, times `1 - κ_q` for the NDF.
    l1_corr: f64,
    tq: [f64; 6],
    /// `(q, h, tau)` the coefficients in `l` and `tq` were computed for: at a
    /// constant step and order they repeat, and are not recomputed.
    coefficients_for: Option<(usize, f64, [f64; LEN])>,
    /// Accepted steps until an order change is considered.
    qwait: usize,
    eta_max: f64,
    /// `tq[5]` of the step whose correction is stored in column `max_order`.
    saved_tq5: f64,
    gamma: f64,
    /// `γ` of the factorised matrix.
    gamma_p: f64,
    /// Newton convergence-rate estimate, carried across steps.
    conv_rate: f64,
    /// Accumulated correction `Δ`.
    acor: Vec<f64>,
    /// Newton iterate and `f` there.
    ycur: Vec<f64>,
    fcur: Vec<f64>,
    /// `f` at the predicted point (also the base of finite differences).
    fpred: Vec<f64>,
    delta: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    jac: DenseMatrix,
    lu: Lu,
    jac_valid: bool,
    lu_valid: bool,
    /// Accepted steps (since the start) at the last Jacobian and LU.
    steps_at_jac: usize,
    steps_at_lu: usize,
    weights: ErrorWeights,
    /// Weights with the suppressed components zeroed (used when `suppress` is set).
    masked_weights: Vec<f64>,
    /// Components left out of the error test (refreshed at each start).
    suppressed: Vec<bool>,
    /// Whether any component is suppressed.
    suppress: bool,
    /// Components declared non-negative (refreshed at each start).
    nonnegative: Vec<bool>,
    /// Whether any component is.
    constrained: bool,
    /// Zero rows of the mass matrix (refreshed at each start).
    zero_rows: Vec<bool>,
    /// Whether there is any.
    has_zero_rows: bool,
    /// Rounding floor of each algebraic component's scale, from the last Jacobian
    /// ([`crate::norm::rounding_floor`]; all zero for an ODE).
    alg_floor: Vec<f64>,
    /// Accepted steps since the last (re)start.
    nst: usize,
    /// Attempted steps since the last (re)start (for `max_steps`).
    attempts: usize,
    stats: Stats,
}

impl<P: OdeProblem> Bdf<P> {
    /// A variable-order BDF stepper at `(t0, y0)` with the [`BdfOptions`] carried
    /// by `opts` ([`Options::bdf`], the path the registry and the CLI use).
    ///
    /// # Errors
    /// Invalid options, a state of the wrong size or not finite, a non-finite `f(t0, y0)`.
    pub fn new(problem: P, t0: f64, y0: &[f64], opts: Options) -> Result<Self> {
        let bdf = opts.bdf;
        Self::with_options(problem, t0, y0, opts, bdf)
    }

    /// A stepper with explicit [`BdfOptions`] (maximum or fixed order).
    ///
    /// # Errors
    /// As [`Bdf::new`], and an order outside 1..=5.
    pub fn with_options(problem: P, t0: f64, y0: &[f64], opts: Options, bdf: BdfOptions) -> Result<Self> {
        let n = problem.dim();
        let storage = crate::linalg::Storage::for_own_method(&problem, opts.linear_solver)?;
        opts.validate(n)?;
        bdf.validate()?;
        check_state(n, t0, y0)?;
        let cols = bdf.max_order + 1;
        let mut z = vec![0.0; cols * n];
        z[..n].copy_from_slice(y0);
        let weights = ErrorWeights::new(opts.rtol, opts.atol_vector(n));
        let mut me = Self {
            problem,
            opts,
            bdf,
            n,
            t: t0,
            t_prev: t0,
            t_stop: None,
            z_saved: z.clone(),
            z,
            q: 1,
            h: 0.0,
            h_used: 0.0,
            q_next: 1,
            h_next: 0.0,
            tau: [0.0; LEN],
            l: [0.0; LEN],
            l1_corr: 1.0,
            tq: [0.0; 6],
            coefficients_for: None,
            qwait: 2,
            eta_max: ETA_MAX_FIRST,
            saved_tq5: 0.0,
            gamma: 0.0,
            gamma_p: 0.0,
            conv_rate: 1.0,
            acor: vec![0.0; n],
            ycur: vec![0.0; n],
            fcur: vec![0.0; n],
            fpred: vec![0.0; n],
            delta: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            jac: DenseMatrix::with_storage(n, &storage),
            lu: Lu::with_storage(n, &storage),
            jac_valid: false,
            lu_valid: false,
            steps_at_jac: 0,
            steps_at_lu: 0,
            weights,
            masked_weights: vec![0.0; n],
            suppressed: vec![false; n],
            suppress: false,
            nonnegative: vec![false; n],
            constrained: false,
            zero_rows: vec![false; n],
            has_zero_rows: false,
            alg_floor: vec![0.0; n],
            nst: 0,
            attempts: 0,
            stats: Stats::default(),
        };
        me.restart(t0)?;
        Ok(me)
    }

    /// The BDF-specific options.
    #[must_use]
    pub fn bdf_options(&self) -> BdfOptions {
        self.bdf
    }

    /// The order the next step will use.
    #[must_use]
    pub fn current_order(&self) -> usize {
        self.q_next
    }

    /// Starts at order `k = past.len() / n` with step `h` from known past values:
    /// `past[(i-1)*n..i*n] = y(t - i h)` for `i = 1..=k`, together with the current
    /// state `y(t)`. The history array is the polynomial through these `k + 1` values,
    /// so with exact values the start error is `O(h^(k+1))` and a fixed-order,
    /// fixed-step run shows the order `k` of the formula from its first step.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] when `k` is not in `1..=max_order`, `h` is not
    /// finite and positive, or a value is not finite.
    pub fn set_history(&mut self, h: f64, past: &[f64]) -> Result<()> {
        let n = self.n;
        let k = past.len().checked_div(n).unwrap_or(0);
        if n == 0 || past.len() != k * n || !(1..=self.bdf.max_order).contains(&k) {
            return Err(SolverError::InvalidOption(format!(
                "history must hold k = 1..={} past states of {n} components, got {} values",
                self.bdf.max_order,
                past.len()
            )));
        }
        if !(h.is_finite() && h > 0.0 && all_finite(past)) {
            return Err(SolverError::InvalidOption(format!("history step must be > 0 and values finite (h = {h})")));
        }
        let mut values = vec![0.0; (k + 1) * n];
        values[..n].copy_from_slice(&self.z[..n]);
        values[n..].copy_from_slice(past);
        self.z.fill(0.0);
        nordsieck::from_equally_spaced(&values, n, k, &mut self.z);
        self.q = k;
        self.q_next = k;
        self.h = h;
        self.h_next = h;
        self.h_used = 0.0;
        self.t_prev = self.t;
        self.tau = [h; LEN];
        self.qwait = k + 1;
        self.saved_tq5 = 0.0;
        self.eta_max = ETA_MAX;
        self.lu_valid = false;
        self.jac_valid = false;
        Ok(())
    }

    /// Restart at `(t0, z[0])`: order one, fresh Jacobian, consistent `y'_0`, new `h_0`.
    fn restart(&mut self, t0: f64) -> Result<()> {
        let n = self.n;
        self.t = t0;
        self.t_prev = t0;
        self.q = 1;
        self.q_next = 1;
        self.qwait = 2;
        self.eta_max = ETA_MAX_FIRST;
        self.saved_tq5 = 0.0;
        self.tau = [0.0; LEN];
        self.h_used = 0.0;
        self.nst = 0;
        self.attempts = 0;
        self.conv_rate = 1.0;
        self.jac_valid = false;
        self.lu_valid = false;
        self.refresh_structure();
        let (y0, rest) = self.z.split_at_mut(n);
        rest.fill(0.0);
        self.problem.rhs(t0, y0, &mut self.fpred);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.fpred) {
            return Err(SolverError::NonFinite { t: t0 });
        }
        self.weights.update(&self.z[..n], &self.z[..n]);
        // y'_0 into acor (and possibly a projected y_0).
        self.initial_derivative(t0)?;
        let h0 = match self.opts.fixed_step.or(self.opts.h0) {
            Some(h) => h.min(self.opts.h_max),
            None => {
                let span = span_to_stop(t0, self.t_stop);
                let h = initial_step(
                    &self.problem,
                    t0,
                    &self.z[..n],
                    &self.fpred,
                    self.weights.weights(),
                    1,
                    self.opts.h_max,
                    span,
                    &mut self.tmp,
                    &mut self.tmp2,
                    &mut self.stats,
                );
                if h.is_finite() && h > 0.0 {
                    h
                } else {
                    1e-6_f64.min(self.opts.h_max)
                }
            }
        };
        self.h = h0;
        self.h_next = h0;
        for (z1, &d) in self.z[n..2 * n].iter_mut().zip(&self.acor) {
            *z1 = h0 * d;
        }
        Ok(())
    }

    /// Zero rows of the mass matrix and the components left out of the error test
    /// (only at (re)starts, after which the problem may have changed).
    fn refresh_structure(&mut self) {
        let n = self.n;
        match self.problem.mass() {
            MassMatrix::Identity => self.zero_rows.fill(false),
            MassMatrix::Diagonal(d) => {
                for (z, &di) in self.zero_rows.iter_mut().zip(d) {
                    *z = di == 0.0;
                }
            }
            MassMatrix::Dense(m) => {
                for i in 0..n {
                    self.zero_rows[i] = (0..n).all(|j| m[(i, j)] == 0.0);
                }
            }
        }
        self.has_zero_rows = self.zero_rows.iter().any(|&z| z);
        self.alg_floor.fill(0.0);
        self.suppressed = match self.bdf.suppress_algebraic {
            Some(false) => vec![false; n],
            Some(true) => self.problem.algebraic_components(),
            None => {
                // Only algebraic components may be exempted: a differential one
                // left out would be integrated without any error control.
                let alg = self.problem.algebraic_components();
                let mut declared = self.problem.suppressed_algebraic_components();
                declared.resize(n, false);
                declared.iter().zip(&alg).map(|(&d, &a)| d && a).collect()
            }
        };
        self.suppress = self.suppressed.iter().any(|&s| s);
        self.nonnegative = if self.bdf.nonnegative { self.problem.nonnegative_components() } else { Vec::new() };
        self.nonnegative.resize(n, false);
        self.constrained = self.nonnegative.iter().any(|&c| c);
    }

    /// The constraint check on the iterate `ycur = z₀ + Δ` of a step that passed its
    /// error test, after `failures` constraint failures of this step: a declared
    /// non-negative component below zero returns the step ratio to retry with, 0.9
    /// of the one at which the first violator would reach zero by linear
    /// interpolation from the step's start, in `[0.1, 0.9]`. From the
    /// [`PROJECT_AFTER`]-th failure on, violations within the Newton tolerance (WRMS
    /// `≤ tq₄`) are projected to zero instead (in `Δ`, so the history takes them):
    /// the corrector's iterate has them whatever the step. CVODE projects those at
    /// once; each projection adds mass, and on ROBER at loose atol that drifted
    /// `y3` by 131 local tolerances (docs/methods.md).
    fn check_nonnegative(&mut self, failures: usize) -> std::result::Result<(), f64> {
        if !self.constrained {
            return Ok(());
        }
        let mut violated = false;
        for ((v, &y), &c) in self.tmp.iter_mut().zip(&self.ycur).zip(&self.nonnegative) {
            *v = if c && y < 0.0 { y } else { 0.0 };
            violated |= *v < 0.0;
        }
        if !violated {
            return Ok(());
        }
        if failures >= PROJECT_AFTER && self.weights.wrms(&self.tmp) <= self.tq[4] {
            for ((a, y), &v) in self.acor.iter_mut().zip(self.ycur.iter_mut()).zip(&self.tmp) {
                *a -= v;
                *y -= v;
            }
            return Ok(());
        }
        let mut ratio = 1.0_f64;
        for ((&v, &y_new), &y_old) in self.tmp.iter().zip(&self.ycur).zip(&self.z_saved[..self.n]) {
            if v < 0.0 {
                ratio = ratio.min(if y_old > 0.0 { y_old / (y_old - y_new) } else { 0.0 });
            }
        }
        Err((0.9 * ratio).clamp(ETA_MIN_FAIL, 0.9))
    }

    /// Refreshes the weights from the state at the start of the step, capped at the
    /// algebraic components' rounding floor (and the masked copy when algebraic
    /// components are suppressed).
    fn update_weights(&mut self) {
        let n = self.n;
        self.weights.update(&self.z_saved[..n], &self.z_saved[..n]);
        if self.has_zero_rows {
            self.weights.apply_floor(&self.alg_floor);
        }
        if self.suppress {
            for ((m, &w), &off) in self.masked_weights.iter_mut().zip(self.weights.weights()).zip(&self.suppressed) {
                *m = if off { 0.0 } else { w };
            }
        }
    }

    /// WRMS norm used by the error test and order selection (suppressed components
    /// masked out).
    fn err_norm(&self, v: &[f64]) -> f64 {
        if self.suppress {
            wrms(v, &self.masked_weights)
        } else {
            self.weights.wrms(v)
        }
    }

    fn rescale(&mut self, eta: f64) {
        nordsieck::rescale(&mut self.z, self.n, self.q, eta);
        self.h *= eta;
    }

    /// Rescales the history to the step `h` exactly (no rounding drift in `self.h`).
    fn rescale_to(&mut self, h: f64) {
        nordsieck::rescale(&mut self.z, self.n, self.q, h / self.h);
        self.h = h;
    }

    /// One order lower within a step that failed (the history of the current step).
    fn lower_order(&mut self) {
        nordsieck::decrease_order(&mut self.z, self.n, self.q, self.h, &self.tau);
        self.q -= 1;
        self.qwait = self.q + 1;
    }

    /// Applies the order and step chosen after the last accepted step.
    fn apply_pending(&mut self) {
        if self.q_next != self.q {
            if self.q_next > self.q {
                nordsieck::increase_order(&mut self.z, self.n, self.q, self.h, &self.tau, self.bdf.max_order);
            } else {
                nordsieck::decrease_order(&mut self.z, self.n, self.q, self.h, &self.tau);
            }
            self.q = self.q_next;
            self.qwait = self.q + 1;
        }
        if self.h_next != self.h {
            self.rescale_to(self.h_next);
        }
    }

    /// Corrector coefficients for the current `q`, `h` and step history.
    fn set_coefficients(&mut self) {
        let key = Some((self.q, self.h, self.tau));
        if self.coefficients_for == key {
            return;
        }
        self.coefficients_for = key;
        let c = nordsieck::coefficients(self.q, self.h, &self.tau);
        self.l = c.l;
        self.tq = c.tq;
        self.l1_corr = self.l[1];
        if self.bdf.ndf {
            let q = self.q;
            self.l1_corr *= ndf_l1_factor(q);
            self.tq[1] *= ndf_error_factor(q - 1);
            self.tq[2] *= ndf_error_factor(q);
            self.tq[3] *= ndf_error_factor(q + 1);
        }
        self.tq[4] = self.bdf.newton_coef / self.tq[2];
        self.gamma = self.h / self.l1_corr;
    }

    /// Bookkeeping of an accepted step of size `h` ending at `t_new`.
    fn complete_step(&mut self, t_new: f64, h: f64) {
        let (n, q) = (self.n, self.q);
        self.nst += 1;
        self.stats.steps += 1;
        for i in (2..=q).rev() {
            self.tau[i] = self.tau[i - 1];
        }
        if q == 1 && self.nst > 1 {
            self.tau[2] = self.tau[1];
        }
        self.tau[1] = h;
        for j in 0..=q {
            let lj = self.l[j];
            for (zj, &a) in self.z[j * n..(j + 1) * n].iter_mut().zip(&self.acor) {
                *zj += lj * a;
            }
        }
        self.qwait = self.qwait.saturating_sub(1);
        if self.qwait == 1 && q != self.bdf.max_order {
            self.store_correction();
            self.saved_tq5 = self.tq[5];
        }
        self.t_prev = self.t;
        self.t = t_new;
        self.h_used = h;
    }

    /// Copies the current correction into the spare column `max_order`.
    fn store_correction(&mut self) {
        let (n, c) = (self.n, self.bdf.max_order);
        self.z[c * n..(c + 1) * n].copy_from_slice(&self.acor);
    }

    /// Chooses the order and step of the next step after an accepted one with error `dsm`.
    fn prepare_next(&mut self, dsm: f64) {
        let (n, q, qmax) = (self.n, self.q, self.bdf.max_order);
        let fixed_step = self.opts.fixed_step;
        if self.bdf.fixed_order {
            if q < qmax {
                self.store_correction();
                self.q_next = q + 1;
            }
            let eta = if fixed_step.is_some() { 1.0 } else { self.eta_from(BIAS_SAME, dsm, q + 1) };
            self.set_next_step(eta);
            return;
        }
        if self.eta_max == 1.0 {
            // Just after a failure: no change this time.
            self.qwait = self.qwait.max(2);
            self.q_next = q;
            self.h_next = self.h;
            return;
        }
        let eta_q = self.eta_from(BIAS_SAME, dsm, q + 1);
        if self.qwait != 0 {
            self.q_next = q;
            self.set_next_step(eta_q);
            return;
        }
        self.qwait = 2;
        let eta_lower = if q > 1 {
            let ddn = self.err_norm(&self.z[q * n..(q + 1) * n]) * self.tq[1];
            self.eta_from(BIAS_LOWER, ddn, q)
        } else {
            0.0
        };
        let eta_higher = if q < qmax && self.saved_tq5 != 0.0 {
            let cquot = (self.tq[5] / self.saved_tq5) * (self.h / self.tau[2]).powi(q as i32 + 1);
            let saved = &self.z[qmax * n..(qmax + 1) * n];
            for ((t, &a), &s) in self.tmp.iter_mut().zip(&self.acor).zip(saved) {
                *t = a - cquot * s;
            }
            let dup = self.err_norm(&self.tmp) * self.tq[3];
            self.eta_from(BIAS_HIGHER, dup, q + 2)
        } else {
            0.0
        };
        let best = eta_q.max(eta_lower).max(eta_higher);
        if best < self.bdf.eta_max_fx {
            self.q_next = q;
            self.set_next_step(1.0);
        } else if best == eta_q {
            self.q_next = q;
            self.set_next_step(eta_q);
        } else if best == eta_lower {
            self.q_next = q - 1;
            self.set_next_step(eta_lower);
        } else {
            self.q_next = q + 1;
            self.store_correction();
            self.set_next_step(eta_higher);
        }
    }

    /// `1 / ((bias · err)^(1/k) + ADDON)`.
    fn eta_from(&self, bias: f64, err: f64, k: usize) -> f64 {
        1.0 / ((bias * err).powf(1.0 / k as f64) + ADDON)
    }

    /// Sets `h_next` from a proposed ratio, with the threshold, `eta_max` and `h_max`.
    fn set_next_step(&mut self, eta: f64) {
        if let Some(hf) = self.opts.fixed_step {
            self.h_next = hf.min(self.opts.h_max);
            return;
        }
        let eta = if eta < self.bdf.eta_max_fx { 1.0 } else { eta.min(self.eta_max) };
        let eta = eta / (self.h * eta / self.opts.h_max).max(1.0);
        self.h_next = self.h * eta;
    }

    /// After three error-test failures at order one: re-evaluate `y'` (differential
    /// components of an ODE or a non-singular diagonal `M`; a DAE keeps its history).
    fn reload_derivative(&mut self) {
        let n = self.n;
        let inv = match self.problem.mass() {
            MassMatrix::Identity => None,
            MassMatrix::Diagonal(d) if d.iter().all(|&v| v != 0.0) => Some(d),
            _ => return,
        };
        self.problem.rhs(self.t, &self.z[..n], &mut self.tmp);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.tmp) {
            return;
        }
        let h = self.h;
        for i in 0..n {
            let d = inv.map_or(1.0, |d| d[i]);
            self.z[n + i] = h * self.tmp[i] / d;
        }
    }
}

/// Why an attempt of a step was rejected.
#[derive(Debug, Clone, Copy)]
enum StepFailure {
    ErrorTest,
    /// A declared non-negative component went negative beyond its tolerance.
    Constraint,
    Newton(Failure),
}

/// The typed error of a corrector failure at `t` (`storage`: the Jacobian's, for
/// an entry outside it).
fn newton_error(failure: Failure, t: f64, storage: &crate::linalg::Storage) -> SolverError {
    match failure {
        Failure::Singular => SolverError::SingularMatrix { t },
        Failure::NonFinite => SolverError::NonFinite { t },
        Failure::Diverged => SolverError::NewtonDivergence { t },
        Failure::OutsideStructure(entry) => crate::fd::structure_error(entry, storage, t),
    }
}

impl<P: OdeProblem> Stepper for Bdf<P> {
    type Problem = P;

    field_accessors!(h_next = h_next);

    fn method_name(&self) -> &'static str {
        BDF_INFO.name
    }

    fn order(&self) -> usize {
        self.bdf.max_order
    }

    fn y(&self) -> &[f64] {
        &self.z[..self.n]
    }

    fn dense_order(&self) -> usize {
        self.q
    }

    fn step(&mut self) -> Result<()> {
        let n = self.n;
        let fixed = self.opts.fixed_step.is_some();
        self.apply_pending();
        let mut newton_fails = 0usize;
        let mut err_fails = 0usize;
        let mut constraint_fails = 0usize;
        let mut after_failure = false;
        // The last failure of this step, if any: a step cut to underflow reports
        // that cause, not just "underflow".
        let mut last_failure: Option<StepFailure> = None;
        loop {
            let (h, hits_stop) = match next_step(
                self.t,
                self.h,
                self.opts.h_max,
                self.t_stop,
                self.attempts,
                self.opts.max_steps,
                fixed,
            ) {
                Err(SolverError::StepSizeUnderflow { t, h }) => {
                    return Err(match last_failure {
                        Some(StepFailure::ErrorTest) => SolverError::ErrorTestFailures { t, h, failures: err_fails },
                        Some(StepFailure::Constraint) => {
                            SolverError::ConstraintFailures { t, h, failures: constraint_fails }
                        }
                        Some(StepFailure::Newton(f)) => newton_error(f, t, self.jac.storage()),
                        None => SolverError::StepSizeUnderflow { t, h },
                    });
                }
                r => r?,
            };
            self.attempts += 1;
            if h != self.h {
                self.rescale_to(h);
            }
            let t_new = match (hits_stop, self.t_stop) {
                (true, Some(ts)) => ts,
                _ => self.t + h,
            };
            self.z_saved.copy_from_slice(&self.z);
            nordsieck::predict(&mut self.z, n, self.q);
            self.set_coefficients();
            self.update_weights();
            match self.correct(t_new, after_failure) {
                Ok(acnrm) => {
                    let dsm = if self.suppress { self.err_norm(&self.acor) } else { acnrm } * self.tq[2];
                    let constraint = if fixed || dsm > 1.0 { Ok(()) } else { self.check_nonnegative(constraint_fails) };
                    if let Err(eta) = constraint {
                        self.stats.rejected += 1;
                        constraint_fails += 1;
                        self.z.copy_from_slice(&self.z_saved);
                        if constraint_fails >= MAX_CONSTRAINT_FAILS {
                            return Err(SolverError::ConstraintFailures { t: self.t, h, failures: constraint_fails });
                        }
                        after_failure = true;
                        last_failure = Some(StepFailure::Constraint);
                        self.eta_max = 1.0;
                        self.rescale(eta);
                        self.q_next = self.q;
                        self.h_next = self.h;
                        continue;
                    }
                    if fixed || dsm <= 1.0 {
                        self.complete_step(t_new, h);
                        self.prepare_next(dsm);
                        self.eta_max = ETA_MAX;
                        return Ok(());
                    }
                    // Error-test failure.
                    self.stats.rejected += 1;
                    self.stats.error_test_failures += 1;
                    err_fails += 1;
                    after_failure = true;
                    last_failure = Some(StepFailure::ErrorTest);
                    self.z.copy_from_slice(&self.z_saved);
                    self.eta_max = 1.0;
                    if err_fails <= ERR_FAILS_BEFORE_ORDER_DROP {
                        let mut eta = self.eta_from(BIAS_SAME, dsm, self.q + 1).clamp(ETA_MIN_FAIL, 1.0);
                        if err_fails >= 2 {
                            eta = eta.min(ETA_MAX_REPEATED_FAIL);
                        }
                        self.rescale(eta);
                    } else if self.q > 1 {
                        self.lower_order();
                        self.rescale(ETA_MIN_FAIL);
                    } else {
                        self.rescale(ETA_MIN_FAIL);
                        self.reload_derivative();
                        self.qwait = LONG_WAIT;
                    }
                    self.q_next = self.q;
                    self.h_next = self.h;
                }
                Err(failure @ Failure::OutsideStructure(_)) => {
                    return Err(newton_error(failure, t_new, self.jac.storage()))
                }
                Err(failure) => {
                    self.z.copy_from_slice(&self.z_saved);
                    self.stats.rejected += 1;
                    self.stats.newton_failures += 1;
                    newton_fails += 1;
                    after_failure = true;
                    last_failure = Some(StepFailure::Newton(failure));
                    if fixed || newton_fails >= MAX_NEWTON_FAILS {
                        return Err(newton_error(failure, self.t, self.jac.storage()));
                    }
                    self.eta_max = 1.0;
                    // A corrector that does not converge from the predicted point, with a
                    // fresh Jacobian on the retries, says the history's polynomial is not
                    // to be trusted: one order less per failure (CVODE keeps the order;
                    // on the grinder's phase II with Stribeck friction it then shrank h
                    // from 1e-11 to 1e-16 at order 5 while a suppressed algebraic
                    // component kept alternating from step to step).
                    if self.q > 1 {
                        self.lower_order();
                    }
                    self.rescale(ETA_NEWTON_FAIL);
                    self.q_next = self.q;
                    self.h_next = self.h;
                }
            }
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()> {
        let (lo, hi) = (self.t_prev, self.t);
        check_dense_request(t, lo, hi, out.len(), self.n)?;
        if self.h_used == 0.0 || t == hi {
            out.copy_from_slice(&self.z[..self.n]);
            return Ok(());
        }
        // Between steps the history is still scaled to the last accepted step.
        let s = ((t - hi) / self.h).clamp(-1.0, 0.0);
        nordsieck::evaluate(&self.z, self.n, self.q, s, out);
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()> {
        check_state(self.n, t, y)?;
        self.z[..self.n].copy_from_slice(y);
        self.restart(t)
    }
}

#[cfg(test)]
mod tests;
