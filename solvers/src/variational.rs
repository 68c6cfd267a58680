//! Derivatives of a hybrid flow with respect to its initial state, through every
//! mode switch: what shooting for periodic orbits and Floquet multipliers need.
//!
//! [`Variational`] wraps a [`HybridSystem`] of dimension `n` into one of dimension
//! `n + n²`: the state `y` followed by the sensitivity matrix `S = ∂y(t)/∂y0`
//! (column-major, column `j` is the derivative with respect to `y0[j]`), which
//! obeys the variational equation `S' = J(t, y) S` inside a mode. Any registered
//! method with dense output integrates the pair with error control on both, so
//! `S` is as accurate as the tolerance asks (internal differentiation of one
//! method would tie the layer to that method). At a switch located at `τ` on the
//! guard `g(t, y) = 0` the sensitivities jump by the saltation matrix
//! (Aizerman and Gantmacher 1958; Leine and Nijmeijer, *Dynamics and Bifurcations
//! of Non-Smooth Mechanical Systems*, Springer 2004, ch. 2):
//!
//! ```text
//! S⁺ = (I + (f⁺ − f⁻) ∇gᵀ / (∇g·f⁻ + ∂g/∂t)) S⁻
//! ```
//!
//! with `f⁻` and `f⁺` the vector fields of the old and the new mode at the switch.
//! A projection the transition makes (stick sets the sliding velocity exactly to
//! zero) moves the state along the guard's normal only, where the saltation has
//! already put the varied switching point, so it needs no term of its own; the
//! dimension drop in stick comes out of the formula (with `g = v`, the velocity
//! row of `S⁺` is zero).
//!
//! The Jacobian in the variational equation is the system's
//! [`HybridSystem::flow_jacobian`] (exact in every column; the Jacobian given to
//! integrators may drop columns of frozen components), or central differences of
//! its right-hand side; guard gradients are central differences of its own guard
//! functions (linear in the state for the catalog models, where they are exact to
//! rounding). So the layer needs nothing from a model beyond being a
//! [`HybridSystem`].
//!
//! One parameter `p` can be carried as well ([`ParameterShift`],
//! [`flow_parameter_derivative`]): the column `s_p = ∂y(t)/∂p` obeys
//! `s_p' = J s_p + ∂f/∂p` inside a mode and jumps at a switch by
//!
//! ```text
//! s_p⁺ = s_p⁻ + (f⁺ − f⁻) (∇g·s_p⁻ + ∂g/∂p) / (∇g·f⁻ + ∂g/∂t)
//! ```
//!
//! (the switching time moves with `p` through the state and through the guard
//! itself). `∂f/∂p` and `∂g/∂p` are central differences of the system built at
//! `p ± δ`, evaluated at the same state: the difference-quotient sensitivity
//! right-hand side of CVODES (`CVodeSetSensDQMethod`; Hindmarsh et al., *ACM TOMS*
//! 31, 2005), which differences one evaluation of `f` with rounding `ε |f|`
//! rather than two whole flows with their tolerance-sized errors. The shifted
//! systems follow the system's switches; if one of them takes another mode, the
//! parameter sits on a mode boundary there and the flow is refused
//! ([`SolverError::ParameterAtModeBoundary`]). A projection a transition makes is
//! the identity on its guard, so it adds no term here either.
//!
//! Limits, refused or documented rather than approximated: the wrapped system
//! must be an ODE (identity mass matrix); a transition that stores a value
//! computed from the state in the new mode (the memory law's held force) is not
//! differentiated, so callers refuse such systems (see
//! `stickslip_models::Model::switches_store_state`); several guards firing at
//! one instant are treated as the first of them.

use crate::error::{Result, SolverError};
use crate::events::{Direction, EventSet};
use crate::hybrid::{run_hybrid, HybridOptions, HybridSystem, ModeSwitch, Transition};
use crate::linalg::DenseMatrix;
use crate::options::{validate_interval, Atol, Options};
use crate::problem::{MassMatrix, OdeProblem};
use crate::registry;
use crate::stats::Stats;
use std::cell::RefCell;

/// A Poincaré section `y[component] = level`, crossed in `direction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// The state component that defines the section.
    pub component: usize,
    /// Its value on the section.
    pub level: f64,
    /// The crossing direction that counts.
    pub direction: Direction,
    /// Crossings before this time are not counted (a start on the section, whose
    /// departure a locator may report as a crossing).
    pub min_time: f64,
}

/// Where a flow met its section.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionHit {
    /// The hitting time.
    pub t: f64,
    /// The state there.
    pub y: Vec<f64>,
    /// The vector field there (in the mode in force).
    pub f: Vec<f64>,
    /// `∂τ/∂y0`: how the hitting time moves with the initial state.
    pub time_gradient: Vec<f64>,
    /// The rate at which the section's component crosses its level, `f_c`.
    pub rate: f64,
    /// `∂τ/∂p` at a fixed section level, when a parameter is carried
    /// ([`FlowDerivative::return_map_parameter_derivative`] adds a moving level).
    pub parameter_time_derivative: Option<f64>,
}

/// The system built at a parameter shifted both ways, `p + delta` and
/// `p − delta`, for the parameter column of the sensitivities (module docs).
#[derive(Debug)]
pub struct ParameterShift<H> {
    /// The system at `p + delta`.
    pub plus: H,
    /// The system at `p − delta`.
    pub minus: H,
    /// Half the difference of the two parameter values.
    pub delta: f64,
    /// Typical magnitude of the parameter: entry `s_p[i]` gets the absolute
    /// tolerance `atol_i / scale`.
    pub scale: f64,
}

/// A hybrid system together with its variational equation (module docs).
#[derive(Debug)]
pub struct Variational<H> {
    base: H,
    n: usize,
    /// Sensitivity columns carried: `∂y/∂y0_j` for `j < cols` (`n`: the full
    /// `S`; 0: the plain flow, with the same switches and section).
    cols: usize,
    section: Option<Section>,
    /// Typical magnitude of each component (difference increments of the guards).
    scale: Vec<f64>,
    /// The parameter column's shifted systems, carried after the `cols` columns.
    param: Option<ParameterShift<H>>,
    scratch: RefCell<Scratch>,
    pscratch: RefCell<ParamScratch>,
    /// The section hit and the sensitivities there.
    hit: Option<(SectionHit, Vec<f64>)>,
}

#[derive(Debug)]
struct Scratch {
    jac: DenseMatrix,
    jp: DenseMatrix,
    jm: DenseMatrix,
    yk: Vec<f64>,
    work: Vec<f64>,
    /// `∂f/∂p` (`n`).
    fp: Vec<f64>,
}

/// Buffers of the parameter differences (apart from [`Scratch`], which the
/// callers hold borrowed).
#[derive(Debug)]
struct ParamScratch {
    /// The shifted right-hand sides and the system's own (`3 n`).
    f: Vec<f64>,
    /// The current mode's guards in the system and the shifted ones (`3 m`).
    guards: Vec<f64>,
}

/// Which values a difference in the parameter takes (see
/// [`Variational::shift_side`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    /// Central, from both shifted systems.
    Both,
    /// Forward, from the system at `p + δ` and the system itself.
    Plus,
    /// Backward, from the system itself and the system at `p − δ`.
    Minus,
}

/// Relative increment of the central differences (`ε^(1/3)`, balancing truncation
/// against rounding).
const DIFF_STEP: f64 = 6.055_454_452_393_343e-6;

impl<H: HybridSystem> Variational<H> {
    /// Wraps `base`; `scale[i]` is the typical magnitude of component `i` (used for
    /// the difference increments of the guard gradients).
    ///
    /// # Errors
    /// A system with a mass matrix other than the identity, a section component out
    /// of range, or a `scale` of the wrong length or with non-positive entries.
    pub fn new(base: H, section: Option<Section>, scale: Vec<f64>) -> Result<Self> {
        let n = base.dim();
        Self::with_columns(base, section, scale, n)
    }

    /// [`new`](Variational::new) carrying only the sensitivities to the first
    /// `cols` initial components (`cols = 0`: the flow alone, at the cost of the
    /// state, for the flows whose derivative is not needed).
    ///
    /// # Errors
    /// As [`new`](Variational::new), and `cols > n`.
    pub fn with_columns(base: H, section: Option<Section>, scale: Vec<f64>, cols: usize) -> Result<Self> {
        let n = base.dim();
        if cols > n {
            return Err(SolverError::InvalidProblem(format!(
                "{cols} sensitivity columns of a system of dimension {n}"
            )));
        }
        if !base.mass().is_identity() {
            return Err(SolverError::InvalidProblem(
                "sensitivities through switches need an explicit ODE (identity mass matrix)".into(),
            ));
        }
        if let Some(s) = section {
            if s.component >= n || !s.level.is_finite() {
                return Err(SolverError::InvalidProblem(format!(
                    "section on component {} at level {} of a system of dimension {n}",
                    s.component, s.level
                )));
            }
        }
        if scale.len() != n || !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(SolverError::InvalidOption(format!("{} positive scales needed", n)));
        }
        let scratch = Scratch {
            jac: DenseMatrix::zeros(n, n),
            jp: DenseMatrix::zeros(n, n),
            jm: DenseMatrix::zeros(n, n),
            yk: vec![0.0; n],
            work: vec![0.0; 3 * n],
            fp: vec![0.0; n],
        };
        let pscratch = ParamScratch { f: vec![0.0; 3 * n], guards: Vec::new() };
        Ok(Self {
            base,
            n,
            cols,
            section,
            scale,
            param: None,
            scratch: RefCell::new(scratch),
            pscratch: RefCell::new(pscratch),
            hit: None,
        })
    }

    /// Carries the sensitivity to the parameter that `shift` varies as well, as the
    /// last column (module docs).
    ///
    /// # Errors
    /// A `delta` or `scale` that is not positive and finite, or shifted systems of
    /// another dimension or with a mass matrix.
    pub fn with_parameter(mut self, shift: ParameterShift<H>) -> Result<Self> {
        let n = self.n;
        if !(shift.delta.is_finite() && shift.delta > 0.0 && shift.scale.is_finite() && shift.scale > 0.0) {
            return Err(SolverError::InvalidOption(format!(
                "parameter shift {:e} and scale {:e} must be positive and finite",
                shift.delta, shift.scale
            )));
        }
        for s in [&shift.plus, &shift.minus] {
            if s.dim() != n || !s.mass().is_identity() {
                return Err(SolverError::InvalidProblem(format!(
                    "a parameter-shifted system of dimension {} (the system: {n}), or with a mass matrix",
                    s.dim()
                )));
            }
        }
        self.param = Some(shift);
        Ok(self)
    }

    /// Sensitivity columns carried: the initial-state ones and the parameter's.
    fn width(&self) -> usize {
        self.cols + usize::from(self.param.is_some())
    }

    /// The difference in the parameter to take at `(t, y)`. A mode's vector field
    /// may have a kink on the mode's own guard (the friction laws are held at
    /// their static value past `v = 0`, where a slip ends), and at a fixed state
    /// the shifted systems sit on either side of it while `|w| < δ`, as right
    /// after every breakaway: a central difference there averages the two
    /// slopes (it put the falling-law belt's `∂P/∂vdr` 2e-4 off). So where one
    /// shifted system is past a guard of the current mode (`g < 0` of a guard
    /// that ends the mode falling, `g > 0` of a rising one) and the other is not,
    /// the difference is one-sided, from the one that is not.
    fn shift_side(&self, sh: &ParameterShift<H>, t: f64, y: &[f64], guards: &mut Vec<f64>) -> Side {
        let m = self.base.event_count();
        if m == 0 {
            return Side::Both;
        }
        guards.resize(3 * m, 0.0);
        let (g0, rest) = guards.split_at_mut(m);
        let (gp, gm) = rest.split_at_mut(m);
        self.base.eval_events(t, y, g0);
        sh.plus.eval_events(t, y, gp);
        sh.minus.eval_events(t, y, gm);
        let (mut plus_out, mut minus_out) = (false, false);
        for i in 0..m {
            let past = |g: f64| match self.base.direction(i) {
                Direction::Falling => g < 0.0,
                Direction::Rising => g > 0.0,
                Direction::Both => false,
            };
            if !past(g0[i]) {
                plus_out |= past(gp[i]);
                minus_out |= past(gm[i]);
            }
        }
        match (plus_out, minus_out) {
            (true, false) => Side::Minus,
            (false, true) => Side::Plus,
            _ => Side::Both,
        }
    }

    /// The difference of the right-hand side in the parameter at `(t, y)` into
    /// `out` ([`shift_side`](Self::shift_side)); `f0` is the system's own
    /// right-hand side there, if the caller has it. False without a parameter.
    fn parameter_rhs(&self, t: f64, y: &[f64], f0: Option<&[f64]>, out: &mut [f64]) -> bool {
        let Some(sh) = &self.param else { return false };
        let n = self.n;
        let mut ps = self.pscratch.borrow_mut();
        let ParamScratch { f, guards } = &mut *ps;
        let side = self.shift_side(sh, t, y, guards);
        let (fp, rest) = f.split_at_mut(n);
        let (fm, own) = rest.split_at_mut(n);
        let own: &[f64] = match f0 {
            Some(f0) => f0,
            None if side != Side::Both => {
                self.base.rhs(t, y, own);
                own
            }
            None => own,
        };
        let (a, b, inv): (&[f64], &[f64], f64) = match side {
            Side::Both => {
                sh.plus.rhs(t, y, fp);
                sh.minus.rhs(t, y, fm);
                (fp, fm, 0.5 / sh.delta)
            }
            Side::Plus => {
                sh.plus.rhs(t, y, fp);
                (fp, own, 1.0 / sh.delta)
            }
            Side::Minus => {
                sh.minus.rhs(t, y, fm);
                (own, fm, 1.0 / sh.delta)
            }
        };
        for ((o, p), m) in out.iter_mut().zip(a).zip(b) {
            *o = (p - m) * inv;
        }
        true
    }

    /// Whether the shifted systems are in the system's modes, contact by contact.
    fn shifted_modes_agree(&self) -> bool {
        self.param.as_ref().is_none_or(|sh| {
            [&sh.plus, &sh.minus].iter().all(|s| {
                s.mode() == self.base.mode()
                    && s.contact_count() == self.base.contact_count()
                    && (0..self.base.contact_count()).all(|k| s.contact_mode(k) == self.base.contact_mode(k))
            })
        })
    }

    /// The wrapped system.
    #[must_use]
    pub fn base(&self) -> &H {
        &self.base
    }

    /// The augmented initial state `(y0, I)` (the first `cols` columns of `I`, and
    /// a zero parameter column; [`HybridSystem::initialize`] gives that column the
    /// parameter derivative of the start's projection).
    #[must_use]
    pub fn initial_state(&self, y0: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut ya = vec![0.0; n + n * self.width()];
        ya[..n].copy_from_slice(y0);
        for j in 0..self.cols {
            ya[n + j * n + j] = 1.0;
        }
        ya
    }

    /// `opts` for the augmented state: the state keeps its tolerances; entry
    /// `S[i][j]` gets `atol_i / scale_j`, the absolute tolerance of `y_i` per unit of
    /// `y0_j`.
    #[must_use]
    pub fn options(&self, opts: &Options) -> Options {
        let n = self.n;
        let atol = opts.atol_vector(n);
        let mut v = atol.clone();
        for j in 0..self.cols {
            v.extend(atol.iter().map(|a| a / self.scale[j]));
        }
        if let Some(sh) = &self.param {
            v.extend(atol.iter().map(|a| a / sh.scale));
        }
        Options { atol: Atol::Vector(v), ..opts.clone() }
    }

    /// `J = ∂f/∂y` of the system at `(t, y)` ([`mode_jacobian`]).
    fn mode_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix, work: &mut [f64]) {
        mode_jacobian(&self.base, &self.scale, t, y, jac, work);
    }

    /// Central-difference gradient of guard `i` in `y` and its `t` derivative.
    fn guard_gradient(&self, i: usize, t: f64, y: &[f64]) -> (Vec<f64>, f64) {
        let mut g = vec![0.0; self.base.event_count()];
        let mut guard_at = |t: f64, y: &[f64]| {
            self.base.eval_events(t, y, &mut g);
            g[i]
        };
        let mut yw = y.to_vec();
        let mut grad = vec![0.0; self.n];
        for j in 0..self.n {
            let h = DIFF_STEP * y[j].abs().max(self.scale[j]);
            let (yp, ym) = (y[j] + h, y[j] - h);
            yw[j] = yp;
            let gp = guard_at(t, &yw);
            yw[j] = ym;
            grad[j] = (gp - guard_at(t, &yw)) / (yp - ym);
            yw[j] = y[j];
        }
        let ht = DIFF_STEP * t.abs().max(1.0);
        let g_t = (guard_at(t + ht, y) - guard_at(t - ht, y)) / (2.0 * ht);
        (grad, g_t)
    }
}

/// `J = ∂f/∂y` of `system` at `(t, y)`: its [`HybridSystem::flow_jacobian`] if it
/// has one, else central differences of its right-hand side (not its integrator
/// Jacobian, which may drop columns a sensitivity needs), with increments from
/// `scale`. `work` holds `3 n` values.
fn mode_jacobian<H: HybridSystem>(
    system: &H,
    scale: &[f64],
    t: f64,
    y: &[f64],
    jac: &mut DenseMatrix,
    work: &mut [f64],
) {
    jac.fill_zero();
    if system.flow_jacobian(t, y, jac) {
        return;
    }
    let n = y.len();
    let (yw, rest) = work.split_at_mut(n);
    let (fp, fm) = rest.split_at_mut(n);
    yw.copy_from_slice(y);
    for j in 0..n {
        let h = DIFF_STEP * y[j].abs().max(scale[j]);
        yw[j] = y[j] + h;
        system.rhs(t, yw, fp);
        yw[j] = y[j] - h;
        system.rhs(t, yw, fm);
        yw[j] = y[j];
        let inv = 1.0 / (2.0 * h);
        for ((c, p), m) in jac.col_mut(j).iter_mut().zip(fp.iter()).zip(fm.iter()) {
            *c = (p - m) * inv;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `|rate|` below this fraction of the size of its terms, `Σ_j |∂g/∂y_j f_j| +
/// |∂g/∂t|`, is a tangential switch.
const TANGENTIAL: f64 = 1e-10;

/// Whether a switch with guard rate `rate` (against the scale `norm`) is
/// tangential, or not finite.
fn tangential(rate: f64, norm: f64) -> bool {
    rate.is_nan() || rate.abs() <= TANGENTIAL * norm
}

impl<H: HybridSystem> OdeProblem for Variational<H> {
    /// The base system's first guard crossing, from the state part.
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut crate::events::GuardScratch,
    ) -> Option<f64> {
        self.base.crossing_in_step(t0, &y0[..self.n], t1, &y1[..self.n], scratch)
    }

    fn dim(&self) -> usize {
        self.n + self.n * self.width()
    }

    fn rhs(&self, t: f64, ya: &[f64], da: &mut [f64]) {
        let n = self.n;
        let (y, s) = ya.split_at(n);
        let (dy, ds) = da.split_at_mut(n);
        self.base.rhs(t, y, dy);
        if self.width() == 0 {
            return;
        }
        let mut sc = self.scratch.borrow_mut();
        let Scratch { jac, work, fp, .. } = &mut *sc;
        self.mode_jacobian(t, y, jac, work);
        for (sj, dsj) in s.chunks_exact(n).zip(ds.chunks_exact_mut(n)) {
            jac.mul_vec(sj, dsj);
        }
        if self.parameter_rhs(t, y, Some(dy), fp) {
            for (d, f) in ds[self.cols * n..].iter_mut().zip(fp.iter()) {
                *d += f;
            }
        }
    }

    /// `[[J, 0], [∂(J S)/∂y, I ⊗ J]]`, with the second derivatives in the lower-left
    /// block by central differences of the central-difference `J` (relative error
    /// about `ε^(1/3)`): an integrator's own forward differences of this right-hand
    /// side would difference the rounding of `J` and make that block noise. The
    /// parameter column's rows add `∂²f/∂y∂p`, the difference of the shifted
    /// systems' `J`.
    fn jacobian(&self, t: f64, ya: &[f64], out: &mut DenseMatrix) -> bool {
        let n = self.n;
        let (y, s) = ya.split_at(n);
        let mut sc = self.scratch.borrow_mut();
        let Scratch { jac, jp, jm, yk, work, .. } = &mut *sc;
        self.mode_jacobian(t, y, jac, work);
        for k in 0..n {
            for i in 0..n {
                out[(i, k)] = jac[(i, k)];
            }
            for j in 0..self.width() {
                for i in 0..n {
                    out[(n + j * n + i, n + j * n + k)] = jac[(i, k)];
                }
            }
        }
        if self.width() == 0 {
            return true;
        }
        yk.copy_from_slice(y);
        for k in 0..n {
            let h = DIFF_STEP * y[k].abs().max(self.scale[k]);
            yk[k] = y[k] + h;
            self.mode_jacobian(t, yk, jp, work);
            yk[k] = y[k] - h;
            self.mode_jacobian(t, yk, jm, work);
            yk[k] = y[k];
            let inv = 1.0 / (2.0 * h);
            for (j, sj) in s.chunks_exact(n).enumerate() {
                for i in 0..n {
                    let d: f64 = (0..n).map(|l| (jp[(i, l)] - jm[(i, l)]) * sj[l]).sum();
                    out[(n + j * n + i, k)] = d * inv;
                }
            }
        }
        if let Some(sh) = &self.param {
            let side = self.shift_side(sh, t, y, &mut self.pscratch.borrow_mut().guards);
            let inv = if side == Side::Both { 0.5 / sh.delta } else { 1.0 / sh.delta };
            if side == Side::Minus {
                std::mem::swap(jp, jac);
            } else {
                mode_jacobian(&sh.plus, &self.scale, t, y, jp, work);
            }
            if side == Side::Plus {
                std::mem::swap(jm, jac);
            } else {
                mode_jacobian(&sh.minus, &self.scale, t, y, jm, work);
            }
            let row0 = n + self.cols * n;
            for k in 0..n {
                for i in 0..n {
                    out[(row0 + i, k)] += (jp[(i, k)] - jm[(i, k)]) * inv;
                }
            }
        }
        true
    }

    /// `∂f/∂t` of both parts: the system's own for the state if it has one, else
    /// (and always for the sensitivities, `∂J/∂t S`) the second-order one-sided
    /// difference `(−3 g(t) + 4 g(t + h) − g(t + 2h)) / 2h`, forward in time.
    /// One-sided because integration runs forward and a flow starts at its `t0`,
    /// often a breakpoint of the vector field (the cutting onset `t1 = 0` of the
    /// held ramp): a step from `t` samples only times at or after `t`, and central
    /// differences there straddle the jump (they made Rodas5P take 3504 steps
    /// instead of 207 over one period of the held-ramp grinder).
    fn time_derivative(&self, t: f64, ya: &[f64], out: &mut [f64]) -> bool {
        let n = self.n;
        let (y, s) = ya.split_at(n);
        let mut sc = self.scratch.borrow_mut();
        let Scratch { jac, jp, jm, work, fp, .. } = &mut *sc;
        let h = DIFF_STEP * t.abs().max(1.0);
        let (t1, t2) = (t + h, t + 2.0 * h);
        // `t1 - t` rounded, so the weights match the times actually used.
        let inv = 1.0 / (2.0 * (t1 - t));
        let (dy, ds) = out.split_at_mut(n);
        if self.width() > 0 {
            self.mode_jacobian(t, y, jac, work);
            self.mode_jacobian(t1, y, jp, work);
            self.mode_jacobian(t2, y, jm, work);
            for (sj, dsj) in s.chunks_exact(n).zip(ds.chunks_exact_mut(n)) {
                for (i, d) in dsj.iter_mut().enumerate() {
                    let row: f64 = (0..n).map(|l| (4.0 * jp[(i, l)] - 3.0 * jac[(i, l)] - jm[(i, l)]) * sj[l]).sum();
                    *d = row * inv;
                }
            }
        }
        // The parameter column's `∂²f/∂t∂p`, by the same one-sided difference.
        let ds_p = &mut ds[self.cols * n..];
        for (time, weight) in [(t, -3.0), (t1, 4.0), (t2, -1.0)] {
            if !self.parameter_rhs(time, y, None, fp) {
                break;
            }
            for (d, f) in ds_p.iter_mut().zip(fp.iter()) {
                *d += weight * f * inv;
            }
        }
        if !self.base.time_derivative(t, y, dy) {
            let (f0, rest) = work.split_at_mut(n);
            let (f1, f2) = rest.split_at_mut(n);
            self.base.rhs(t, y, f0);
            self.base.rhs(t1, y, f1);
            self.base.rhs(t2, y, f2);
            for i in 0..n {
                dy[i] = (4.0 * f1[i] - 3.0 * f0[i] - f2[i]) * inv;
            }
        }
        true
    }

    fn is_autonomous(&self) -> bool {
        self.base.is_autonomous()
    }

    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Identity
    }
}

impl<H: HybridSystem> EventSet for Variational<H> {
    fn event_count(&self) -> usize {
        self.base.event_count() + usize::from(self.section.is_some())
    }

    fn eval_events(&self, t: f64, ya: &[f64], g: &mut [f64]) {
        let m = self.base.event_count();
        self.base.eval_events(t, &ya[..self.n], &mut g[..m]);
        if let Some(s) = self.section {
            g[m] = ya[s.component] - s.level;
        }
    }

    fn direction(&self, i: usize) -> Direction {
        match self.section {
            Some(s) if i == self.base.event_count() => s.direction,
            _ => self.base.direction(i),
        }
    }

    /// The section counts as a contact of its own for the Zeno guard.
    fn event_contact(&self, i: usize) -> usize {
        if i < self.base.event_count() {
            self.base.event_contact(i)
        } else {
            usize::MAX
        }
    }
}

impl<H: HybridSystem> HybridSystem for Variational<H> {
    type Mode = H::Mode;

    fn mode(&self) -> H::Mode {
        self.base.mode()
    }

    fn contact_count(&self) -> usize {
        self.base.contact_count()
    }

    fn contact_mode(&self, k: usize) -> H::Mode {
        self.base.contact_mode(k)
    }

    /// Initializes the system and, with a parameter, the shifted systems at the
    /// same state: the difference of their projections is the parameter column's
    /// start (a start in stick is projected onto the parameter's belt speed).
    fn initialize(&mut self, t: f64, ya: &mut [f64]) -> Result<()> {
        self.hit = None;
        let n = self.n;
        let start = ya[..n].to_vec();
        self.base.initialize(t, &mut ya[..n])?;
        if let Some(sh) = &mut self.param {
            let (mut yp, mut ym) = (start.clone(), start);
            sh.plus.initialize(t, &mut yp)?;
            sh.minus.initialize(t, &mut ym)?;
            let inv = 0.5 / sh.delta;
            for ((c, p), m) in ya[n + self.cols * n..].iter_mut().zip(&yp).zip(&ym) {
                *c = (p - m) * inv;
            }
        }
        if self.shifted_modes_agree() {
            Ok(())
        } else {
            Err(SolverError::ParameterAtModeBoundary { t })
        }
    }

    fn transition(&mut self, t: f64, ya: &mut [f64], fired: &[usize]) -> Result<Transition<H::Mode>> {
        let n = self.n;
        let m = self.base.event_count();
        if let Some(sec) = self.section.filter(|_| fired.contains(&m)) {
            if t < sec.min_time {
                return Ok(Transition::Continue);
            }
            let (y, s) = ya.split_at(n);
            let mut f = vec![0.0; n];
            self.base.rhs(t, y, &mut f);
            let c = sec.component;
            let rate = f[c];
            // A crossing the locator found has a rate of one sign; only a zero
            // (or non-finite) rate leaves the hitting time undifferentiable.
            if !rate.is_finite() || rate == 0.0 {
                return Err(SolverError::Tangential { t, rate });
            }
            let time_gradient = (0..self.cols).map(|j| -s[j * n + c] / rate).collect();
            let parameter_time_derivative = self.param.as_ref().map(|_| -s[self.cols * n + c] / rate);
            let hit = SectionHit { t, y: y.to_vec(), f, time_gradient, rate, parameter_time_derivative };
            self.hit = Some((hit, s.to_vec()));
            return Ok(Transition::Stop);
        }
        let (y, s) = ya.split_at_mut(n);
        let mut f_minus = vec![0.0; n];
        self.base.rhs(t, y, &mut f_minus);
        let (grad, g_t) = fired.first().map_or((vec![0.0; n], 0.0), |&i| self.guard_gradient(i, t, y));
        // The guard's own parameter dependence, in the modes before the switch;
        // then the shifted systems take the same transition from the same state.
        let mut g_p = 0.0;
        if let Some(sh) = &mut self.param {
            if let Some(&i) = fired.first() {
                let mut g = vec![0.0; self.base.event_count()];
                sh.plus.eval_events(t, y, &mut g);
                let at_plus = g[i];
                sh.minus.eval_events(t, y, &mut g);
                g_p = (at_plus - g[i]) * 0.5 / sh.delta;
            }
            sh.plus.transition(t, &mut y.to_vec(), fired)?;
            sh.minus.transition(t, &mut y.to_vec(), fired)?;
        }
        let transition = self.base.transition(t, y, fired)?;
        if !self.shifted_modes_agree() {
            return Err(SolverError::ParameterAtModeBoundary { t });
        }
        if let Transition::Switch(_) = transition {
            let rate = dot(&grad, &f_minus) + g_t;
            // Tangential when the terms of the rate cancel (relative to their sizes).
            let norm = grad.iter().zip(&f_minus).map(|(g, f)| (g * f).abs()).sum::<f64>() + g_t.abs();
            if tangential(rate, norm) {
                return Err(SolverError::Tangential { t, rate: rate / norm.max(f64::MIN_POSITIVE) });
            }
            let mut f_plus = vec![0.0; n];
            self.base.rhs(t, y, &mut f_plus);
            for (j, col) in s.chunks_exact_mut(n).enumerate() {
                let moving_guard = if j == self.cols { g_p } else { 0.0 };
                let w = (dot(&grad, col) + moving_guard) / rate;
                for ((c, fp), fm) in col.iter_mut().zip(&f_plus).zip(&f_minus) {
                    *c += (fp - fm) * w;
                }
            }
        }
        Ok(transition)
    }
}

/// The flow of a hybrid system and its derivative with respect to the initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowDerivative<M> {
    /// Time reached: the end time, or the section's hitting time.
    pub t: f64,
    /// The state there.
    pub y: Vec<f64>,
    /// `∂y(t)/∂y0` at fixed `t` (for a section run: at the hitting time, holding it
    /// fixed; [`FlowDerivative::return_map_jacobian`] adds how the time moves);
    /// `n × 0` from [`flow`], which carries no sensitivities.
    pub jacobian: DenseMatrix,
    /// `∂y(t)/∂p` at fixed `t`, from [`flow_parameter_derivative`] (empty otherwise).
    pub parameter: Vec<f64>,
    /// The section hit, when a section was given.
    pub hit: Option<SectionHit>,
    /// Every mode switch on the way.
    pub switches: Vec<ModeSwitch<M>>,
    /// The mode at the end.
    pub mode: M,
    /// The method's work (on the augmented system of dimension `n + n²`, or `n`
    /// from [`flow`]).
    pub stats: Stats,
}

impl<M> FlowDerivative<M> {
    /// The Jacobian of the map `y0 ↦ y(τ(y0)) − τ(y0) d` of a section run, where `d`
    /// is the system's drift (`y(t + s) = y(t) + s d` maps solutions to solutions;
    /// zero for an autonomous system): `S + (f − d) ∇τᵀ`. Without a hit, `S`.
    #[must_use]
    pub fn return_map_jacobian(&self, drift: &[f64]) -> DenseMatrix {
        let mut a = self.jacobian.clone();
        if let Some(hit) = &self.hit {
            for (j, g) in hit.time_gradient.iter().enumerate() {
                for (i, c) in a.col_mut(j).iter_mut().enumerate() {
                    *c += (hit.f[i] - drift[i]) * g;
                }
            }
        }
        a
    }

    /// `∂τ/∂p` of a section run's hitting time, for a section level that moves
    /// with the parameter at `level_derivative`; `None` without a hit or without
    /// a parameter.
    #[must_use]
    pub fn hitting_time_parameter_derivative(&self, level_derivative: f64) -> Option<f64> {
        let hit = self.hit.as_ref()?;
        Some(hit.parameter_time_derivative? + level_derivative / hit.rate)
    }

    /// The derivative in the parameter of a section run's map `y(τ) − (τ − t0) d`
    /// from [`flow_parameter_derivative`], where the drift `d` and the section's
    /// level may depend on the parameter too (`drift_derivative`,
    /// `level_derivative`): `s_p + (f − d) τ_p − (τ − t0) ∂d/∂p` with `τ_p =
    /// ∂τ/∂p|level + (∂level/∂p) / f_c`. `None` for a run without a hit or without
    /// a parameter.
    #[must_use]
    pub fn return_map_parameter_derivative(
        &self,
        t0: f64,
        drift: &[f64],
        drift_derivative: &[f64],
        level_derivative: f64,
    ) -> Option<Vec<f64>> {
        let tau_p = self.hitting_time_parameter_derivative(level_derivative)?;
        let hit = self.hit.as_ref()?;
        let elapsed = hit.t - t0;
        Some(
            self.parameter
                .iter()
                .zip(&hit.f)
                .zip(drift.iter().zip(drift_derivative))
                .map(|((s, f), (d, dd))| s + (f - d) * tau_p - elapsed * dd)
                .collect(),
        )
    }
}

/// A flow to compute: the method, the interval, an optional Poincaré section,
/// the components' typical magnitudes and the options. Built with
/// [`FlowRequest::new`] and the `with_*` setters.
#[derive(Debug, Clone)]
#[must_use]
pub struct FlowRequest<'a> {
    /// Registered method name (one with dense output).
    pub method: &'a str,
    /// Initial time.
    pub t0: f64,
    /// Initial state.
    pub y0: &'a [f64],
    /// End time; with a section, the time by which it must be reached.
    pub t_max: f64,
    /// Stop at the first crossing of this section instead of at `t_max`.
    pub section: Option<Section>,
    /// Typical magnitude of each component (as in [`Variational::new`]; default 1).
    pub scale: Vec<f64>,
    /// Tolerances and step options of the state (the sensitivities' follow from them).
    pub opts: &'a Options,
    /// Options of the hybrid driver (switches are never sampled).
    pub hybrid: HybridOptions,
}

impl<'a> FlowRequest<'a> {
    /// The flow of `method` from `(t0, y0)` to `t_max` with `opts`: no section, unit
    /// scales, default hybrid options.
    pub fn new(method: &'a str, t0: f64, y0: &'a [f64], t_max: f64, opts: &'a Options) -> Self {
        Self {
            method,
            t0,
            y0,
            t_max,
            section: None,
            scale: vec![1.0; y0.len()],
            opts,
            hybrid: HybridOptions::default(),
        }
    }

    /// Stops at the first crossing of `section` (reaching `t_max` first is an error).
    pub fn with_section(mut self, section: Section) -> Self {
        self.section = Some(section);
        self
    }

    /// Typical magnitudes of the components.
    pub fn with_scale(mut self, scale: Vec<f64>) -> Self {
        self.scale = scale;
        self
    }

    /// Options of the hybrid driver.
    pub fn with_hybrid(mut self, hybrid: HybridOptions) -> Self {
        self.hybrid = hybrid;
        self
    }
}

/// Integrates `system` and its variational equation as `request` says, to its end
/// time or to the first crossing of its section, through every switch.
///
/// # Errors
/// Invalid options, interval or method; a method without dense output; solver
/// failures with the time reached; [`SolverError::Tangential`] at a grazing switch
/// or section; [`SolverError::SectionNotReached`].
///
/// # Example
/// ```
/// use stickslip_solvers::{flow_derivative, EventSet, FlowRequest, HybridSystem, OdeProblem, Options, Transition};
/// /// `x' = v, v' = -x`: one mode, no guards.
/// struct Oscillator;
/// impl OdeProblem for Oscillator {
///     fn dim(&self) -> usize { 2 }
///     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = y[1]; dy[1] = -y[0]; }
/// }
/// impl EventSet for Oscillator {
///     fn event_count(&self) -> usize { 0 }
///     fn eval_events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
/// }
/// impl HybridSystem for Oscillator {
///     type Mode = ();
///     fn mode(&self) {}
///     fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> { Ok(()) }
///     fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<()>> {
///         Ok(Transition::Continue)
///     }
/// }
/// let opts = Options::new(1e-10, 1e-12);
/// let t = std::f64::consts::PI / 2.0;
/// let fl = flow_derivative(Oscillator, &FlowRequest::new("rodas5p", 0.0, &[1.0, 0.0], t, &opts))?;
/// // The monodromy over a quarter period is the rotation [[0, 1], [-1, 0]].
/// assert!((fl.jacobian[(0, 1)] - 1.0).abs() < 1e-7 && (fl.jacobian[(1, 0)] + 1.0).abs() < 1e-7);
/// # Ok::<(), stickslip_solvers::SolverError>(())
/// ```
pub fn flow_derivative<H: HybridSystem + 'static>(
    system: H,
    request: &FlowRequest<'_>,
) -> Result<FlowDerivative<H::Mode>> {
    let n = system.dim();
    flow_with_columns(system, None, request, n)
}

/// [`flow_derivative`] with the derivative in one parameter as well
/// ([`FlowDerivative::parameter`]); `shift` holds the system built at the
/// parameter shifted both ways (module docs).
///
/// # Errors
/// As [`flow_derivative`]; an invalid shift ([`Variational::with_parameter`]);
/// [`SolverError::ParameterAtModeBoundary`] where the shifted systems switch
/// otherwise than the system.
///
/// # Example
/// ```
/// use stickslip_solvers::{
///     flow_parameter_derivative, EventSet, FlowRequest, HybridSystem, OdeProblem, Options, ParameterShift,
///     Transition,
/// };
/// /// `x' = v, v' = -k x`: one mode, no guards; the parameter is `k`.
/// struct Spring(f64);
/// impl OdeProblem for Spring {
///     fn dim(&self) -> usize { 2 }
///     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = y[1]; dy[1] = -self.0 * y[0]; }
/// }
/// impl EventSet for Spring {
///     fn event_count(&self) -> usize { 0 }
///     fn eval_events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
/// }
/// impl HybridSystem for Spring {
///     type Mode = ();
///     fn mode(&self) {}
///     fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> { Ok(()) }
///     fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<()>> {
///         Ok(Transition::Continue)
///     }
/// }
/// let (k, d) = (1.0, 1e-6);
/// let shift = ParameterShift { plus: Spring(k + d), minus: Spring(k - d), delta: d, scale: 1.0 };
/// let opts = Options::new(1e-10, 1e-12);
/// let t = std::f64::consts::FRAC_PI_2;
/// let fl = flow_parameter_derivative(Spring(k), shift, &FlowRequest::new("rodas5p", 0.0, &[1.0, 0.0], t, &opts))?;
/// // x = cos(√k t), so ∂x/∂k = −t sin(√k t) / (2√k) = −π/4 at k = 1, t = π/2.
/// assert!((fl.parameter[0] + std::f64::consts::FRAC_PI_4).abs() < 1e-7);
/// # Ok::<(), stickslip_solvers::SolverError>(())
/// ```
pub fn flow_parameter_derivative<H: HybridSystem + 'static>(
    system: H,
    shift: ParameterShift<H>,
    request: &FlowRequest<'_>,
) -> Result<FlowDerivative<H::Mode>> {
    let n = system.dim();
    flow_with_columns(system, Some(shift), request, n)
}

/// [`flow_derivative`] without the sensitivities: the same flow, switches and
/// section hit at the cost of the state alone (`jacobian` is `n × 0`, the hit's
/// `time_gradient` empty), for flows whose derivative is not needed.
///
/// # Errors
/// As [`flow_derivative`].
pub fn flow<H: HybridSystem + 'static>(system: H, request: &FlowRequest<'_>) -> Result<FlowDerivative<H::Mode>> {
    flow_with_columns(system, None, request, 0)
}

fn flow_with_columns<H: HybridSystem + 'static>(
    system: H,
    shift: Option<ParameterShift<H>>,
    request: &FlowRequest<'_>,
    cols: usize,
) -> Result<FlowDerivative<H::Mode>> {
    let FlowRequest { method, t0, y0, t_max, section, ref scale, opts, ref hybrid } = *request;
    opts.validate_for_state(y0)?;
    validate_interval(t0, t_max)?;
    if y0.len() != system.dim() {
        return Err(SolverError::InvalidProblem(format!(
            "y0 has {} components, the system {}",
            y0.len(),
            system.dim()
        )));
    }
    let n = y0.len();
    let mut var = Variational::with_columns(system, section, scale.clone(), cols)?;
    if let Some(sh) = shift {
        var = var.with_parameter(sh)?;
    }
    let ya0 = var.initial_state(y0);
    let aug = var.options(opts);
    let mut stepper = registry::build(method, var, t0, &ya0, aug)?;
    let hopts = HybridOptions { sample_switches: false, ..hybrid.clone() };
    let run = run_hybrid(&mut *stepper, t_max, &[], &hopts)?;
    let stats = *stepper.stats();
    let mode = stepper.problem().mode();
    let mut jacobian = DenseMatrix::zeros(n, cols);
    let (t, y, hit, sens) = match (stepper.problem_mut().hit.take(), section) {
        (Some((hit, s)), _) => (hit.t, hit.y.clone(), Some(hit), s),
        (None, Some(_)) => return Err(SolverError::SectionNotReached { t: run.t_final }),
        (None, None) => (run.t_final, stepper.y()[..n].to_vec(), None, stepper.y()[n..].to_vec()),
    };
    let (state_part, parameter) = sens.split_at(n * cols);
    jacobian.as_mut_slice().copy_from_slice(state_part);
    Ok(FlowDerivative { t, y, jacobian, parameter: parameter.to_vec(), hit, switches: run.switches, mode, stats })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x' = v, v' = -x`, one mode, no guards; `section`: none.
    #[derive(Debug)]
    struct Oscillator;
    impl OdeProblem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
        fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
            jac[(0, 1)] = 1.0;
            jac[(1, 0)] = -1.0;
            true
        }
    }
    impl EventSet for Oscillator {
        fn event_count(&self) -> usize {
            0
        }
        fn eval_events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
    }
    impl HybridSystem for Oscillator {
        type Mode = u8;
        fn mode(&self) -> u8 {
            0
        }
        fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> Result<()> {
            Ok(())
        }
        fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> Result<Transition<u8>> {
            Ok(Transition::Continue)
        }
    }

    /// Mode A: `x' = a, w' = x` until `x = c`; mode B: `x' = 2, w' = 0`. The
    /// parameters enter the vector field (`a`) and the guard (`c`); `a = c = 1`
    /// is the fixed two-mode system of the saltation test.
    #[derive(Debug)]
    struct Ramp {
        a: f64,
        c: f64,
        b: bool,
    }
    impl OdeProblem for Ramp {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            if self.b {
                dy[0] = 2.0;
                dy[1] = 0.0;
            } else {
                dy[0] = self.a;
                dy[1] = y[0];
            }
        }
    }
    impl EventSet for Ramp {
        fn event_count(&self) -> usize {
            usize::from(!self.b)
        }
        fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            if !self.b {
                g[0] = y[0] - self.c;
            }
        }
        fn direction(&self, _i: usize) -> Direction {
            Direction::Rising
        }
    }
    impl HybridSystem for Ramp {
        type Mode = bool;
        fn mode(&self) -> bool {
            self.b
        }
        fn initialize(&mut self, _t: f64, y: &mut [f64]) -> Result<()> {
            self.b = y[0] >= self.c;
            Ok(())
        }
        fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> Result<Transition<bool>> {
            self.b = true;
            Ok(Transition::Switch(true))
        }
    }

    /// `Ramp` shifted by `±d` in `a` (`which = 0`) or in `c` (`which = 1`).
    fn ramp_shift(a: f64, c: f64, which: usize, d: f64) -> ParameterShift<Ramp> {
        let at = |s: f64| {
            let (mut aa, mut cc) = (a, c);
            if which == 0 {
                aa += s;
            } else {
                cc += s;
            }
            Ramp { a: aa, c: cc, b: false }
        };
        ParameterShift { plus: at(d), minus: at(-d), delta: d, scale: 1.0 }
    }

    /// Through one switch whose time `τ = (c − x0)/a` moves with both parameters:
    /// `x(T) = c + 2 (T − τ)` and `w(T) = w0 + x0 τ + a τ²/2` give `∂(x, w)/∂a =
    /// (2τ/a, −x0 τ/a − τ²/2)` (through `∂f/∂p`) and `∂(x, w)/∂c = (1 − 2/a, c/a)`
    /// (through `∂g/∂p` alone); the state columns are `[[2/a, 0], [−x0/a, 1]]`.
    #[test]
    fn parameter_column_through_a_moving_switch_matches_the_closed_form() {
        let (a, c, x0, w0, t_end) = (1.5, 1.2, 0.25, 0.5, 2.0);
        let tau = (c - x0) / a;
        let exact = [[2.0 * tau / a, -x0 * tau / a - 0.5 * tau * tau], [1.0 - 2.0 / a, c / a]];
        for m in METHODS {
            for (which, want) in exact.iter().enumerate() {
                let opts = Options::new(1e-10, 1e-12);
                let y0 = [x0, w0];
                let request = FlowRequest::new(m, 0.0, &y0, t_end, &opts);
                let sys = Ramp { a, c, b: false };
                let fl = flow_parameter_derivative(sys, ramp_shift(a, c, which, 1e-6), &request).unwrap();
                assert_eq!(fl.switches.len(), 1, "{m}");
                let err = (fl.parameter[0] - want[0]).abs().max((fl.parameter[1] - want[1]).abs());
                assert!(err < 1e-8, "{m}, parameter {which}: {:?} vs {want:?}", fl.parameter);
                assert!(max_diff(&fl.jacobian, &[[2.0 / a, 0.0], [-x0 / a, 1.0]]) < 1e-8, "{m}");
            }
        }
    }

    /// A start on the guard, where the shifted systems begin in other modes, is
    /// refused with the time; a bad shift is refused before any step.
    #[test]
    fn parameter_on_a_mode_boundary_is_refused() {
        let opts = Options::new(1e-8, 1e-10);
        let request = FlowRequest::new("rodas5p", 0.0, &[1.2, 0.0], 1.0, &opts);
        let err = flow_parameter_derivative(Ramp { a: 1.5, c: 1.2, b: false }, ramp_shift(1.5, 1.2, 1, 1e-6), &request)
            .unwrap_err();
        assert_eq!(err, SolverError::ParameterAtModeBoundary { t: 0.0 });
        let mut bad = ramp_shift(1.5, 1.2, 0, 1e-6);
        bad.delta = f64::NAN;
        let err = flow_parameter_derivative(Ramp { a: 1.5, c: 1.2, b: false }, bad, &request).unwrap_err();
        assert!(matches!(err, SolverError::InvalidOption(_)), "{err:?}");
    }

    const METHODS: [&str; 6] = ["rodas5p", "rodas4", "ros3p", "radau5", "bdf", "dopri5"];

    fn max_diff(a: &DenseMatrix, b: &[[f64; 2]; 2]) -> f64 {
        (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (a[(i, j)] - b[i][j]).abs()).fold(0.0, f64::max)
    }

    /// The monodromy of the harmonic oscillator over `t` is the rotation
    /// `[[cos t, sin t], [-sin t, cos t]]` (exact solution of `S' = J S`).
    #[test]
    fn linear_oscillator_monodromy_is_the_rotation() {
        let t = 2.0 * std::f64::consts::PI;
        for m in METHODS {
            let opts = Options::new(1e-10, 1e-12);
            let fl = flow_derivative(Oscillator, &FlowRequest::new(m, 0.0, &[0.3, -0.4], t, &opts)).unwrap();
            let exact = [[t.cos(), t.sin()], [-t.sin(), t.cos()]];
            assert!(max_diff(&fl.jacobian, &exact) < 1e-7, "{m}: {:?}", fl.jacobian);
        }
    }

    /// Through one switch: with `τ = 1 − x0`, `x(T) = 1 + 2 (T − τ)` and
    /// `w(T) = w0 + x0 τ + τ²/2`, so `∂(x, w)(T)/∂(x0, w0) = [[2, 0], [−x0, 1]]`;
    /// the saltation `I + (f⁺ − f⁻) ∇gᵀ / (∇g·f⁻)` produces it.
    #[test]
    fn saltation_through_a_switch_matches_the_closed_form() {
        let x0 = 0.25;
        for m in METHODS {
            let opts = Options::new(1e-10, 1e-12);
            let sys = Ramp { a: 1.0, c: 1.0, b: false };
            let fl = flow_derivative(sys, &FlowRequest::new(m, 0.0, &[x0, 0.5], 2.0, &opts)).unwrap();
            assert_eq!(fl.switches.len(), 1, "{m}");
            assert!(max_diff(&fl.jacobian, &[[2.0, 0.0], [-x0, 1.0]]) < 1e-8, "{m}: {:?}", fl.jacobian);
        }
    }

    /// The oscillator's section `v = 0` crossed downwards is met at `x = r =
    /// hypot(x0, v0)`, so the return map is `(x0, v0) ↦ (r, 0)` with Jacobian
    /// `[[x0/r, v0/r], [0, 0]]` (the zero row: the section fixes `v`).
    #[test]
    fn section_map_jacobian_matches_the_closed_form() {
        let (x0, v0) = (0.6, 0.8);
        let y0 = [x0, v0];
        let section = Section { component: 1, level: 0.0, direction: Direction::Falling, min_time: 0.0 };
        for m in METHODS {
            let opts = Options::new(1e-10, 1e-12);
            let request = FlowRequest::new(m, 0.0, &y0, 10.0, &opts).with_section(section);
            let fl = flow_derivative(Oscillator, &request).unwrap();
            let hit = fl.hit.as_ref().unwrap();
            assert!((hit.t - (0.8f64).atan2(0.6)).abs() < 1e-8, "{m}: {}", hit.t);
            let dp = fl.return_map_jacobian(&[0.0, 0.0]);
            assert!(max_diff(&dp, &[[0.6, 0.8], [0.0, 0.0]]) < 1e-7, "{m}: {dp:?}");
        }
        // Not reached within the time limit: a typed error with the time reached.
        let opts = Options::new(1e-8, 1e-10);
        let request = FlowRequest::new("rodas5p", 0.0, &y0, 0.5, &opts).with_section(section);
        let err = flow_derivative(Oscillator, &request).unwrap_err();
        assert_eq!(err, SolverError::SectionNotReached { t: 0.5 });
    }
}
