//! The corrector of the BDF step: simplified Newton on
//! `G(Δ) = M (z_1/l_1 + Δ) - γ f(t_n, z_0 + Δ) = 0` with the matrix `M - γ_p J`, the
//! Jacobian and LU reuse rules described in the parent module, and the start-up
//! solves that make `y'_0` (and, for diagonal `M`, the algebraic components)
//! consistent.

use super::Bdf;
use crate::fd;
use crate::problem::{MassMatrix, OdeProblem};
use crate::stepper::all_finite;

/// Default of [`super::BdfOptions::newton_coef`]: the Newton test asks for the
/// distance to the corrector's solution `≤ newton_coef / tq_2` (CVODE's `nlscoef`).
pub(super) const NEWTON_COEF: f64 = 0.1;
/// Iterations per attempt.
const MAX_ITERS: usize = 3;
/// Rate memory: `ρ = max(RATE_DECAY ρ_old, ‖δ_m‖/‖δ_{m-1}‖)` [CRDOWN].
const RATE_DECAY: f64 = 0.3;
/// `‖δ_m‖ > DIVERGENCE ‖δ_{m-1}‖` is divergence [RDIV].
const DIVERGENCE: f64 = 2.0;
/// The LU is rebuilt when `|γ/γ_p - 1|` exceeds this [DGMAX].
const MAX_GAMMA_CHANGE: f64 = 0.3;
/// Steps between LU rebuilds [MSBP] and between Jacobians [MSBJ].
const LU_MAX_AGE: usize = 20;
const JAC_MAX_AGE: usize = 50;
/// Fixed-step runs: iteration limit and rounding-level test on `max |δ_i|/(1 + |y_i|)`.
const FIXED_MAX_ITERS: usize = 20;
const FIXED_TOL: f64 = 1e-14;
/// Start-up projection onto the constraint: iterations and target (WRMS norm).
const PROJECTION_ITERS: usize = 4;
const PROJECTION_TOL: f64 = 1e-3;

/// The factor that turns the norm of the last update `δ_m` into an estimate of the
/// distance from the iterate to the corrector's solution: `ρ/(1-ρ)` for a linearly
/// converging iteration of rate `ρ` (the sum of the updates still to come), as in
/// DASSL/IDA (Brenan, Campbell & Petzold 1996, §5.2.2) and RADAU5 (Hairer & Wanner
/// II, IV.8). `measured`: `ρ` comes from this attempt's own updates; otherwise it is
/// the rate carried from earlier steps, and `ρ ≥ 1` there means "not known" (a fresh
/// factorisation), for which CVODE's factor 1 is taken.
///
/// CVODE's `min(1, ρ)` instead underestimates that distance by `1/(1-ρ)`: with a
/// Jacobian gone stale, rates of 0.7–0.8 then pass the test with an iterate whose
/// remaining error is several times the update and about the size of the whole
/// error-test tolerance, which the error test (on the same unconverged correction)
/// cannot see. On ROBER at rtol 1e-3 (atol 1e-8) that drove `y1` below zero at
/// `t ≈ 5e10`, after which the true flow of the ODE blows up (`validation/tests/bdf.rs`).
fn distance_factor(rate: f64, measured: bool) -> f64 {
    if rate < 1.0 {
        rate / (1.0 - rate)
    } else if measured {
        f64::INFINITY
    } else {
        1.0
    }
}

/// Why the corrector failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Failure {
    /// Slow convergence or divergence.
    Diverged,
    /// `M - γ J` could not be factorised.
    Singular,
    /// `f` or the iterate became NaN or infinite.
    NonFinite,
    /// The Jacobian has a nonzero at this entry, outside the structure its problem
    /// declares: not a convergence failure, the run ends.
    OutsideStructure((usize, usize)),
}

impl<P: OdeProblem> Bdf<P> {
    /// Solves the corrector for the predicted array in `z`; on success `acor` holds
    /// `Δ` and the WRMS norm of `Δ` is returned. `after_failure`: an earlier attempt
    /// of this step failed, so the LU is rebuilt (with the current Jacobian).
    pub(super) fn correct(&mut self, t_new: f64, after_failure: bool) -> Result<f64, Failure> {
        let n = self.n;
        let fixed = self.opts.fixed_step.is_some();
        self.problem.rhs(t_new, &self.z[..n], &mut self.fpred);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.fpred) {
            return Err(Failure::NonFinite);
        }
        let gamma_ratio = if self.lu_valid { self.gamma / self.gamma_p } else { f64::INFINITY };
        let mut need_jac = !self.jac_valid || self.nst >= self.steps_at_jac + JAC_MAX_AGE || fixed;
        // An old LU is renewed only if it would change (new γ or a Jacobian due):
        // refactorising the same matrix would be wasted work.
        let lu_old = self.nst >= self.steps_at_lu + LU_MAX_AGE && (gamma_ratio != 1.0 || need_jac);
        let mut setup = after_failure
            || self.nst == 0
            || lu_old
            || (gamma_ratio - 1.0).abs() > MAX_GAMMA_CHANGE
            || (fixed && gamma_ratio != 1.0);
        let mut jac_fresh = false;
        loop {
            if setup {
                if need_jac {
                    fd::jacobian(
                        &self.problem,
                        t_new,
                        &self.z[..n],
                        &self.fpred,
                        &mut self.jac,
                        &mut self.tmp,
                        &mut self.tmp2,
                        &mut self.stats,
                    );
                    if let Some(entry) = self.jac.outside_structure() {
                        return Err(Failure::OutsideStructure(entry));
                    }
                    self.jac_valid = true;
                    self.steps_at_jac = self.nst;
                    jac_fresh = true;
                    self.refresh_rounding_floor();
                }
                if !self.factor_iteration_matrix() {
                    if jac_fresh {
                        return Err(Failure::Singular);
                    }
                    need_jac = true;
                    continue;
                }
            }
            match self.iterate(t_new, fixed) {
                Ok(acnrm) => return Ok(acnrm),
                Err(f) if jac_fresh => return Err(f),
                Err(_) => {
                    // A stale Jacobian: re-evaluate it at the predicted point and retry.
                    setup = true;
                    need_jac = true;
                }
            }
        }
    }

    /// Forms and factorises `M - γ J`; false if singular.
    fn factor_iteration_matrix(&mut self) -> bool {
        let m = self.lu.matrix_mut();
        let g = self.gamma;
        for (dst, &src) in m.as_mut_slice().iter_mut().zip(self.jac.as_slice()) {
            *dst = -g * src;
        }
        self.problem.mass().add_scaled(1.0, m);
        self.stats.lu_decomps += 1;
        self.lu_valid = self.lu.factor().is_ok();
        if self.lu_valid {
            self.gamma_p = self.gamma;
            self.steps_at_lu = self.nst;
            self.conv_rate = 1.0;
        }
        self.lu_valid
    }

    /// The Newton iteration itself, from `Δ = 0`, with the current factorisation.
    fn iterate(&mut self, t_new: f64, fixed: bool) -> Result<f64, Failure> {
        self.acor.fill(0.0);
        self.fcur.copy_from_slice(&self.fpred);
        let ratio = self.gamma / self.gamma_p;
        let scale = if ratio == 1.0 { 1.0 } else { 2.0 / (1.0 + ratio) };
        let max_iters = if fixed { FIXED_MAX_ITERS } else { MAX_ITERS };
        let mut del_prev = 0.0;
        let mut m = 0;
        loop {
            let del = self.newton_update(scale, fixed);
            if !del.is_finite() {
                return Err(Failure::NonFinite);
            }
            if m > 0 {
                self.conv_rate = (RATE_DECAY * self.conv_rate).max(del / del_prev);
            }
            let converged = if fixed {
                del <= FIXED_TOL
                    || (m > 0 && del * self.conv_rate.min(1.0) <= 0.1 * FIXED_TOL)
                    || (m >= 2 && del <= 1e-11 && del >= 0.5 * del_prev)
            } else {
                del * distance_factor(self.conv_rate, m > 0) <= self.tq[4]
            };
            if converged {
                // After one iteration Δ = δ, whose norm is known.
                return Ok(if m == 0 && !fixed { del } else { self.weights.wrms(&self.acor) });
            }
            m += 1;
            if m == max_iters || (m >= 2 && del > DIVERGENCE * del_prev) {
                return Err(Failure::Diverged);
            }
            del_prev = del;
            self.problem.rhs(t_new, &self.ycur, &mut self.fcur);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.fcur) {
                return Err(Failure::NonFinite);
            }
        }
    }

    /// One corrector update with `f` at the current iterate in `fcur`:
    /// `δ = scale (M - γ_p J)⁻¹ (γ f - M (z_1/l_1 + Δ))`, `Δ += δ`, `y = z_0 + Δ`;
    /// returns the norm of `δ` (WRMS, or the rounding-level measure in fixed-step
    /// mode).
    fn newton_update(&mut self, scale: f64, fixed: bool) -> f64 {
        let n = self.n;
        let (z0, rest) = self.z.split_at(n);
        let z1 = &rest[..n];
        let (gamma, rl1) = (self.gamma, 1.0 / self.l1_corr);
        let mass = self.problem.mass();
        if mass.is_identity() {
            for (((d, &f), &a), &b) in self.delta.iter_mut().zip(&self.fcur).zip(z1).zip(&self.acor) {
                *d = gamma * f - (rl1 * a + b);
            }
        } else {
            for ((t, &a), &b) in self.tmp.iter_mut().zip(z1).zip(&self.acor) {
                *t = rl1 * a + b;
            }
            mass.apply(&self.tmp, &mut self.delta);
            for (d, &f) in self.delta.iter_mut().zip(&self.fcur) {
                *d = gamma * f - *d;
            }
        }
        self.lu.solve_in_place(&mut self.delta);
        self.stats.linear_solves += 1;
        self.stats.newton_iters += 1;
        if scale != 1.0 {
            for d in &mut self.delta {
                *d *= scale;
            }
        }
        for (((a, y), &d), &p) in self.acor.iter_mut().zip(&mut self.ycur).zip(&self.delta).zip(z0) {
            *a += d;
            *y = p + *a;
        }
        if fixed {
            self.delta.iter().zip(&self.ycur).fold(0.0_f64, |m, (d, y)| m.max(d.abs() / (1.0 + y.abs())))
        } else {
            self.weights.wrms(&self.delta)
        }
    }

    /// One corrector iteration at the current point with the current iteration
    /// matrix (one RHS call, the residual, one solve, the update and its norm),
    /// exactly the work each Newton iteration of a step does. For benchmarks and
    /// diagnostics: it leaves the accepted solution, its history and the step
    /// size untouched (the counters in [`crate::Stepper::stats`] do count it). Returns
    /// the WRMS norm of the update.
    ///
    /// # Errors
    /// [`crate::SolverError::SingularMatrix`] before the first step, when there is
    /// no iteration matrix yet.
    pub fn corrector_iteration(&mut self) -> crate::Result<f64> {
        if !self.lu_valid {
            return Err(crate::SolverError::SingularMatrix { t: self.t });
        }
        let n = self.n;
        self.problem.rhs(self.t, &self.z[..n], &mut self.fcur);
        self.stats.rhs_evals += 1;
        self.acor.fill(0.0);
        Ok(self.newton_update(1.0, false))
    }

    /// Writes `y'_0` into `acor` at a (re)start, `fpred` holding `f(t_0, y_0)` and the
    /// weights set from `y_0`. ODEs and non-singular diagonal `M`: `M⁻¹ f`. Otherwise
    /// the rows of `M` that are zero are replaced by the rows of `J`, giving the
    /// matrix `A` of `M y' = f` (differential rows) and `J y' = -∂f/∂t` (algebraic
    /// rows); for diagonal `M` the same `A` first projects the algebraic components
    /// onto `f_alg = 0` (`A Δ = (0, -f_alg)` leaves the differential ones fixed).
    pub(super) fn initial_derivative(&mut self, t0: f64) -> crate::Result<()> {
        let n = self.n;
        let diagonal = match self.problem.mass() {
            MassMatrix::Identity => {
                self.acor.copy_from_slice(&self.fpred);
                return Ok(());
            }
            MassMatrix::Diagonal(d) => {
                if !self.zero_rows.iter().any(|&z| z) {
                    for ((a, &f), &di) in self.acor.iter_mut().zip(&self.fpred).zip(d) {
                        *a = f / di;
                    }
                    return Ok(());
                }
                true
            }
            MassMatrix::Dense(_) => false,
        };
        self.start_jacobian(t0);
        fd::check_fits(&mut self.jac, t0)?;
        let mut factored = self.factor_start_matrix();
        if diagonal && factored {
            let mut moved = false;
            for _ in 0..PROJECTION_ITERS {
                for (i, d) in self.delta.iter_mut().enumerate() {
                    *d = if self.zero_rows[i] { -self.fpred[i] } else { 0.0 };
                }
                self.lu.solve_in_place(&mut self.delta);
                self.stats.linear_solves += 1;
                for (d, &alg) in self.delta.iter_mut().zip(&self.zero_rows) {
                    if !alg {
                        *d = 0.0;
                    }
                }
                let size = self.weights.wrms(&self.delta);
                if !size.is_finite() || size <= PROJECTION_TOL {
                    break;
                }
                for (y, &d) in self.z[..n].iter_mut().zip(&self.delta) {
                    *y += d;
                }
                moved = true;
                self.problem.rhs(t0, &self.z[..n], &mut self.fpred);
                self.stats.rhs_evals += 1;
                if !all_finite(&self.fpred) {
                    return Err(crate::SolverError::NonFinite { t: t0 });
                }
            }
            if moved {
                self.weights.update(&self.z[..n], &self.z[..n]);
                self.start_jacobian(t0);
                fd::check_fits(&mut self.jac, t0)?;
                factored = self.factor_start_matrix();
            }
        }
        // Right-hand side (f_diff, -∂f_alg/∂t) into acor, then solve.
        fd::time_derivative(&self.problem, t0, &self.z[..n], &self.fpred, &mut self.tmp, &mut self.stats);
        for i in 0..n {
            self.acor[i] = if self.zero_rows[i] { -self.tmp[i] } else { self.fpred[i] };
        }
        if factored {
            self.lu.solve_in_place(&mut self.acor);
            self.stats.linear_solves += 1;
        }
        if !factored || !all_finite(&self.acor) {
            // No consistent derivative available: M⁻¹ f on the differential components
            // of a diagonal M, zero otherwise; the small first step absorbs the error.
            match self.problem.mass() {
                MassMatrix::Diagonal(d) => {
                    for i in 0..n {
                        self.acor[i] = if d[i] != 0.0 { self.fpred[i] / d[i] } else { 0.0 };
                    }
                }
                _ => self.acor.fill(0.0),
            }
        }
        Ok(())
    }

    /// Jacobian at `(t_0, y_0)` for the start-up solves (and the first step).
    fn start_jacobian(&mut self, t0: f64) {
        let n = self.n;
        fd::jacobian(
            &self.problem,
            t0,
            &self.z[..n],
            &self.fpred,
            &mut self.jac,
            &mut self.tmp,
            &mut self.tmp2,
            &mut self.stats,
        );
        self.jac_valid = true;
        self.steps_at_jac = 0;
        self.refresh_rounding_floor();
    }

    /// The algebraic components' rounding floor from the new Jacobian (taken into the
    /// weights at the next step's [`Self::update_weights`]).
    fn refresh_rounding_floor(&mut self) {
        if self.has_zero_rows {
            crate::norm::rounding_floor(&self.jac, &self.z[..self.n], &self.zero_rows, &mut self.alg_floor);
        }
    }

    /// Factorises `A`: the rows of `M`, with the zero ones replaced by rows of `J`.
    /// The LU then no longer holds an iteration matrix.
    fn factor_start_matrix(&mut self) -> bool {
        let n = self.n;
        let m = self.lu.matrix_mut();
        self.problem.mass().write_scaled(1.0, m);
        for i in 0..n {
            if self.zero_rows[i] {
                for j in 0..n {
                    // Every entry of a dense matrix; a band or sparse one its structure.
                    let v = self.jac[(i, j)];
                    if v != 0.0 || m.is_dense() {
                        m[(i, j)] = v;
                    }
                }
            }
        }
        self.stats.lu_decomps += 1;
        self.lu_valid = false;
        self.lu.factor().is_ok()
    }
}
