//! Periodic orbits, equilibria and their bifurcations for the stick–slip models
//! (issue 13): steady sliding and its eigenvalues ([`equilibrium`]), periodic
//! orbits by Newton shooting on a Poincaré section with Floquet multipliers
//! ([`shooting`]), all on the exact stick/slip driver through the variational
//! layer of `stickslip_solvers::variational` (sensitivities with saltation
//! matrices at every switch).
//!
//! A model takes part if it has a sliding body, a drift (the symmetry
//! `y(t + s) = y(t) + s d`: phase I of the grinder, the belt), is an ODE, and its
//! switches store no state (not the memory law). In the frame `r = y − t d` the
//! motion is autonomous: steady sliding is an equilibrium of `f − d`, a
//! stick–slip cycle a closed orbit. The section is the sliding velocity crossing
//! its steady value downwards, which every orbit around steady sliding crosses
//! once per cycle, with or without sticking.

pub mod continuation;
pub mod equilibrium;
pub mod shooting;

use crate::catalog::{build_model, ModelInstance};
use crate::contact::SlidingBody;
use crate::error::ModelError;
use stickslip_solvers::{Direction, SolverError};
use thiserror::Error;

/// Why an orbit or equilibrium computation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OrbitError {
    /// The model could not be built (unknown model, bad `--set` value).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model or request is outside what this layer computes.
    #[error("{0}")]
    Unsupported(String),
    /// An argument is out of range.
    #[error("{0}")]
    InvalidInput(String),
    /// An integration failed (with the time it reached).
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// What Newton converged to is not a periodic orbit: the motion collapsed onto
    /// steady sliding, or the monodromy does not fix the flow direction.
    #[error("{0}")]
    NotAnOrbit(String),
    /// Newton's iteration did not converge.
    #[error("Newton's iteration did not converge in {iterations} iterations (scaled residuals {residuals:?})")]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// The scaled residual norm of each iterate.
        residuals: Vec<f64>,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, OrbitError>;

impl From<crate::run::RunError> for OrbitError {
    /// A plain run of the orbit layer failed: the solver's error (with its time).
    fn from(e: crate::run::RunError) -> Self {
        match e {
            crate::run::RunError::Setup(s) | crate::run::RunError::Solver { source: s, .. } => Self::Solver(s),
        }
    }
}

/// A catalog model and its `--set` values: rebuilt for every flow (each flow owns
/// its system) and at every parameter value of a continuation.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// Catalog name.
    pub name: String,
    /// `key=value` settings.
    pub settings: Vec<(String, String)>,
}

impl ModelSpec {
    /// The model `name` with `settings`.
    #[must_use]
    pub fn new(name: &str, settings: &[(String, String)]) -> Self {
        Self { name: name.to_string(), settings: settings.to_vec() }
    }

    /// Builds it.
    ///
    /// # Errors
    /// As [`build_model`].
    pub fn build(&self) -> Result<ModelInstance> {
        Ok(build_model(&self.name, &self.settings)?)
    }

    /// The same model with `key` set to `value` (formatted so it reads back exactly).
    #[must_use]
    pub fn with(&self, key: &str, value: f64) -> Self {
        let mut settings: Vec<_> = self.settings.iter().filter(|(k, _)| k != key).cloned().collect();
        settings.push((key.to_string(), format!("{value:e}")));
        Self { name: self.name.clone(), settings }
    }

    /// The value of the number parameter `key` as the model read it.
    ///
    /// # Errors
    /// A model that cannot be built, or has no number parameter `key`.
    pub fn number(&self, key: &str) -> Result<f64> {
        let inst = self.build()?;
        inst.parameters
            .iter()
            .find_map(|(k, v)| match v {
                crate::params::ParamValue::Number(x) if k == key => Some(*x),
                _ => None,
            })
            .ok_or_else(|| OrbitError::InvalidInput(format!("model '{}' has no number parameter '{key}'", self.name)))
    }
}

/// A built model with what the orbit layer needs from it.
pub(crate) struct Prepared {
    pub inst: ModelInstance,
    pub frame: Frame,
}

/// The moving frame of a model: where `y − t d` is autonomous.
pub(crate) struct Frame {
    pub t0: f64,
    pub body: SlidingBody,
    pub drift: Vec<f64>,
    /// Typical magnitude of each component (the model's absolute-tolerance scale).
    pub scale: Vec<f64>,
}

impl Prepared {
    /// Builds `spec` and checks that it is a model this layer handles.
    pub fn new(spec: &ModelSpec) -> Result<Self> {
        let inst = spec.build()?;
        let name = inst.name;
        let body = inst.problem.sliding_body().ok_or_else(|| {
            OrbitError::Unsupported(format!(
                "model '{name}' has no single sliding body (periodic orbits are computed for models of one frictional contact)"
            ))
        })?;
        let drift = inst.problem.drift().ok_or_else(|| {
            OrbitError::Unsupported(format!(
                "model '{name}' with these settings depends on time itself (phase 2's cutting ramp): \
                 it has no steady sliding and no periodic orbit; hold the cutting factor from the start \
                 with --set ramp=hold --set ramp_level=R --set t1=0"
            ))
        })?;
        if inst.problem.switches_store_state() {
            return Err(OrbitError::Unsupported(format!(
                "model '{name}': the memory law (friction=paper) stores the held force at a switch, which the \
                 sensitivities do not differentiate; use friction=falling, stribeck or coulomb"
            )));
        }
        if !inst.problem.mass().is_identity() {
            return Err(OrbitError::Unsupported(format!(
                "model '{name}' is a DAE here; orbits need an ODE formulation (the grinder: \
                 --set formulation=rigid or regularized)"
            )));
        }
        let scale = inst.atol_scale.iter().map(|&s| if s > 0.0 && s.is_finite() { s } else { 1.0 }).collect();
        let frame = Frame { t0: inst.t0, body, drift, scale };
        Ok(Self { inst, frame })
    }

    /// The model's problem and its frame, apart (a flow takes the problem).
    pub fn split(self) -> (crate::contact::DynModel, Frame) {
        (self.inst.problem, self.frame)
    }
}

impl Frame {
    /// The steady sliding velocity: the drift of the sliding body's position.
    pub fn steady_velocity(&self) -> f64 {
        self.drift[self.body.position]
    }

    /// The Poincaré section: the sliding velocity falling through its steady value,
    /// counted from `min_time` on.
    pub fn section(&self, min_time: f64) -> stickslip_solvers::Section {
        stickslip_solvers::Section {
            component: self.body.velocity,
            level: self.steady_velocity(),
            direction: Direction::Falling,
            min_time,
        }
    }

    /// The flows' solver options: `rtol`, the given `atol` or the model's
    /// absolute-tolerance rule (`atol_i = rtol scale_i`), then the solver settings.
    pub fn options(&self, opts: &shooting::ShootingOptions) -> Result<stickslip_solvers::Options> {
        use stickslip_solvers::Atol;
        let rtol = opts.rtol;
        let mut o = stickslip_solvers::Options {
            rtol,
            atol: opts.atol.map_or_else(|| Atol::Vector(self.scale.iter().map(|s| rtol * s).collect()), Atol::Scalar),
            ..stickslip_solvers::Options::default()
        };
        for (k, v) in &opts.solver {
            o.set(k, v).map_err(|e| OrbitError::InvalidInput(format!("solver option {k}={v}: {e}")))?;
        }
        o.validate(self.drift.len()).map_err(|e| OrbitError::InvalidInput(e.to_string()))?;
        if let Some(a) = opts.atol.filter(|&a| a <= 0.0) {
            // An orbit's components pass through zero, where rtol alone weighs nothing.
            return Err(OrbitError::InvalidInput(format!("atol must be > 0 for orbits, got {a}")));
        }
        Ok(o)
    }

    /// `max_i |r_i| / (|z_i| + scale_i)`: a residual in units of each component's size.
    pub fn scaled_norm(&self, r: &[f64], z: &[f64]) -> f64 {
        r.iter().zip(z).zip(&self.scale).map(|((r, z), s)| (r / (z.abs() + s)).abs()).fold(0.0, f64::max)
    }
}

/// Eigenvalues of the square matrix `a` as `[re, im]`, largest real part first.
///
/// # Errors
/// [`OrbitError::Unsupported`] when faer's eigenvalue solver fails.
pub fn eigenvalues(a: &stickslip_solvers::DenseMatrix) -> Result<Vec<[f64; 2]>> {
    let n = a.nrows();
    let m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let ev = m.eigenvalues().map_err(|e| OrbitError::Unsupported(format!("eigenvalue solver failed: {e:?}")))?;
    let mut out: Vec<[f64; 2]> = ev.iter().map(|c| [c.re, c.im]).collect();
    out.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
    Ok(out)
}
