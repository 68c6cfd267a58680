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
    scratch: RefCell<Scratch>,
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
        };
        Ok(Self { base, n, cols, section, scale, scratch: RefCell::new(scratch), hit: None })
    }

    /// The wrapped system.
    #[must_use]
    pub fn base(&self) -> &H {
        &self.base
    }

    /// The augmented initial state `(y0, I)` (the first `cols` columns of `I`).
    #[must_use]
    pub fn initial_state(&self, y0: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut ya = vec![0.0; n + n * self.cols];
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
        Options { atol: Atol::Vector(v), ..opts.clone() }
    }

    /// `J = ∂f/∂y` at `(t, y)`: the system's [`HybridSystem::flow_jacobian`] if it
    /// has one, else central differences of its right-hand side (not its
    /// integrator Jacobian, which may drop columns a sensitivity needs).
    /// `work` holds `3 n` values.
    fn mode_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix, work: &mut [f64]) {
        jac.fill_zero();
        if self.base.flow_jacobian(t, y, jac) {
            return;
        }
        let n = self.n;
        let (yw, rest) = work.split_at_mut(n);
        let (fp, fm) = rest.split_at_mut(n);
        yw.copy_from_slice(y);
        for j in 0..n {
            let h = DIFF_STEP * y[j].abs().max(self.scale[j]);
            yw[j] = y[j] + h;
            self.base.rhs(t, yw, fp);
            yw[j] = y[j] - h;
            self.base.rhs(t, yw, fm);
            yw[j] = y[j];
            let inv = 1.0 / (2.0 * h);
            for ((c, p), m) in jac.col_mut(j).iter_mut().zip(fp.iter()).zip(fm.iter()) {
                *c = (p - m) * inv;
            }
        }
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
        self.n + self.n * self.cols
    }

    fn rhs(&self, t: f64, ya: &[f64], da: &mut [f64]) {
        let n = self.n;
        let (y, s) = ya.split_at(n);
        let (dy, ds) = da.split_at_mut(n);
        self.base.rhs(t, y, dy);
        if self.cols == 0 {
            return;
        }
        let mut sc = self.scratch.borrow_mut();
        let Scratch { jac, work, .. } = &mut *sc;
        self.mode_jacobian(t, y, jac, work);
        for (sj, dsj) in s.chunks_exact(n).zip(ds.chunks_exact_mut(n)) {
            jac.mul_vec(sj, dsj);
        }
    }

    /// `[[J, 0], [∂(J S)/∂y, I ⊗ J]]`, with the second derivatives in the lower-left
    /// block by central differences of the central-difference `J` (relative error
    /// about `ε^(1/3)`): an integrator's own forward differences of this right-hand
    /// side would difference the rounding of `J` and make that block noise.
    fn jacobian(&self, t: f64, ya: &[f64], out: &mut DenseMatrix) -> bool {
        let n = self.n;
        let (y, s) = ya.split_at(n);
        let mut sc = self.scratch.borrow_mut();
        let Scratch { jac, jp, jm, yk, work } = &mut *sc;
        self.mode_jacobian(t, y, jac, work);
        for k in 0..n {
            for i in 0..n {
                out[(i, k)] = jac[(i, k)];
            }
            for j in 0..self.cols {
                for i in 0..n {
                    out[(n + j * n + i, n + j * n + k)] = jac[(i, k)];
                }
            }
        }
        if self.cols == 0 {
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
        let Scratch { jac, jp, jm, work, .. } = &mut *sc;
        let h = DIFF_STEP * t.abs().max(1.0);
        let (t1, t2) = (t + h, t + 2.0 * h);
        // `t1 - t` rounded, so the weights match the times actually used.
        let inv = 1.0 / (2.0 * (t1 - t));
        let (dy, ds) = out.split_at_mut(n);
        if self.cols > 0 {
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

    fn initialize(&mut self, t: f64, ya: &mut [f64]) -> Result<()> {
        self.hit = None;
        self.base.initialize(t, &mut ya[..self.n])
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
            self.hit = Some((SectionHit { t, y: y.to_vec(), f, time_gradient }, s.to_vec()));
            return Ok(Transition::Stop);
        }
        let (y, s) = ya.split_at_mut(n);
        let mut f_minus = vec![0.0; n];
        self.base.rhs(t, y, &mut f_minus);
        let (grad, g_t) = fired.first().map_or((vec![0.0; n], 0.0), |&i| self.guard_gradient(i, t, y));
        let transition = self.base.transition(t, y, fired)?;
        if let Transition::Switch(_) = transition {
            let rate = dot(&grad, &f_minus) + g_t;
            // Tangential when the terms of the rate cancel (relative to their sizes).
            let norm = grad.iter().zip(&f_minus).map(|(g, f)| (g * f).abs()).sum::<f64>() + g_t.abs();
            if tangential(rate, norm) {
                return Err(SolverError::Tangential { t, rate: rate / norm.max(f64::MIN_POSITIVE) });
            }
            let mut f_plus = vec![0.0; n];
            self.base.rhs(t, y, &mut f_plus);
            for col in s.chunks_exact_mut(n) {
                let w = dot(&grad, col) / rate;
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
    flow_with_columns(system, request, n)
}

/// [`flow_derivative`] without the sensitivities: the same flow, switches and
/// section hit at the cost of the state alone (`jacobian` is `n × 0`, the hit's
/// `time_gradient` empty), for flows whose derivative is not needed.
///
/// # Errors
/// As [`flow_derivative`].
pub fn flow<H: HybridSystem + 'static>(system: H, request: &FlowRequest<'_>) -> Result<FlowDerivative<H::Mode>> {
    flow_with_columns(system, request, 0)
}

fn flow_with_columns<H: HybridSystem + 'static>(
    system: H,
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
    let var = Variational::with_columns(system, section, scale.clone(), cols)?;
    let ya0 = var.initial_state(y0);
    let aug = var.options(opts);
    let mut stepper = registry::build(method, var, t0, &ya0, aug)?;
    let hopts = HybridOptions { sample_switches: false, ..hybrid.clone() };
    let run = run_hybrid(&mut *stepper, t_max, &[], &hopts)?;
    let stats = *stepper.stats();
    let mode = stepper.problem().mode();
    let mut jacobian = DenseMatrix::zeros(n, cols);
    let (t, y, hit) = match (stepper.problem_mut().hit.take(), section) {
        (Some((hit, s)), _) => {
            jacobian.as_mut_slice().copy_from_slice(&s);
            (hit.t, hit.y.clone(), Some(hit))
        }
        (None, Some(_)) => return Err(SolverError::SectionNotReached { t: run.t_final }),
        (None, None) => {
            jacobian.as_mut_slice().copy_from_slice(&stepper.y()[n..]);
            (run.t_final, stepper.y()[..n].to_vec(), None)
        }
    };
    Ok(FlowDerivative { t, y, jacobian, hit, switches: run.switches, mode, stats })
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

    /// Mode A: `x' = 1, w' = x` until `x = 1`; mode B: `x' = 2, w' = 0`.
    #[derive(Debug)]
    struct TwoModes {
        b: bool,
    }
    impl OdeProblem for TwoModes {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            if self.b {
                dy[0] = 2.0;
                dy[1] = 0.0;
            } else {
                dy[0] = 1.0;
                dy[1] = y[0];
            }
        }
    }
    impl EventSet for TwoModes {
        fn event_count(&self) -> usize {
            usize::from(!self.b)
        }
        fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            if !self.b {
                g[0] = y[0] - 1.0;
            }
        }
        fn direction(&self, _i: usize) -> Direction {
            Direction::Rising
        }
    }
    impl HybridSystem for TwoModes {
        type Mode = bool;
        fn mode(&self) -> bool {
            self.b
        }
        fn initialize(&mut self, _t: f64, y: &mut [f64]) -> Result<()> {
            self.b = y[0] >= 1.0;
            Ok(())
        }
        fn transition(&mut self, _t: f64, _y: &mut [f64], _f: &[usize]) -> Result<Transition<bool>> {
            self.b = true;
            Ok(Transition::Switch(true))
        }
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
            let sys = TwoModes { b: false };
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
