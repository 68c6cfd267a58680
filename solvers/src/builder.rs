//! A problem from closures, for users who have an RHS and not a model struct.
//!
//! [`OdeBuilder`] collects the right-hand side, an optional Jacobian and `∂f/∂t`, a
//! mass matrix, the algebraic components that need no error control and the initial
//! point, checks them against each other once, and builds an [`Ivp`] whose problem
//! ([`FnProblem`]) every method accepts. The closures are stored as their own types
//! (no boxing), so a closure problem costs what a hand-written [`OdeProblem`] impl
//! costs, and gives bit-identical results.
//!
//! Everything that can be wrong is found by [`OdeBuilder::build`], not inside a step:
//! a missing RHS, an empty or non-finite `y0`, a mass matrix or suppression list of
//! the wrong size, and closures that write outside the `n`-vector or `n × n` matrix
//! they are given (each is evaluated once at `(t0, y0)`, and a panic there becomes a
//! [`BuildError`]).
//!
//! ```
//! use stickslip_solvers::{DenseMatrix, OdeBuilder, SolveOptions};
//! // Robertson's chemical kinetics, with its analytic Jacobian.
//! let ivp = OdeBuilder::new()
//!     .init(0.0, [1.0, 0.0, 0.0])
//!     .rhs(|_t, y, dy| {
//!         dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
//!         dy[2] = 3e7 * y[1] * y[1];
//!         dy[1] = -dy[0] - dy[2];
//!     })
//!     .jacobian(|_t, y, j: &mut DenseMatrix| {
//!         j[(0, 0)] = -0.04;
//!         j[(0, 1)] = 1e4 * y[2];
//!         j[(0, 2)] = 1e4 * y[1];
//!         j[(2, 1)] = 6e7 * y[1];
//!         for c in 0..3 {
//!             j[(1, c)] = -j[(0, c)] - j[(2, c)];
//!         }
//!     })
//!     .autonomous()
//!     .build()
//!     .unwrap();
//! let sol = ivp.solve("rodas5p", 40.0, &SolveOptions::new(1e-6, 1e-10)).unwrap();
//! // Hairer & Wanner's reference value y1(40) = 0.7158...
//! assert!((sol.y_final()[0] - 0.7158).abs() < 1e-3);
//! ```

use std::panic::{catch_unwind, AssertUnwindSafe};

use thiserror::Error;

use crate::linalg::DenseMatrix;
use crate::problem::{MassMatrix, OdeProblem};

/// The type of a right-hand side `dy = f(t, y)` given as a plain function; the
/// default type of a builder's RHS slot before [`OdeBuilder::rhs`] fills it.
pub type RhsFn = fn(f64, &[f64], &mut [f64]);
/// The type of a Jacobian `jac = ∂f/∂y (t, y)` given as a plain function.
pub type JacobianFn = fn(f64, &[f64], &mut DenseMatrix);
/// The type of `out = ∂f/∂t (t, y)` given as a plain function.
pub type TimeDerivativeFn = fn(f64, &[f64], &mut [f64]);

/// A mass matrix owned by a problem (the borrowed view is [`MassMatrix`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Mass {
    /// `M = I`: an explicit ODE.
    #[default]
    Identity,
    /// `M = diag(d)`; zero entries mark algebraic components.
    Diagonal(Vec<f64>),
    /// A general constant `n × n` matrix.
    Dense(DenseMatrix),
}

impl Mass {
    /// The borrowed view methods work with.
    #[must_use]
    pub fn view(&self) -> MassMatrix<'_> {
        match self {
            Mass::Identity => MassMatrix::Identity,
            Mass::Diagonal(d) => MassMatrix::Diagonal(d),
            Mass::Dense(m) => MassMatrix::Dense(m),
        }
    }
}

/// What [`OdeBuilder::build`] or [`Ivp::new`] refused.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum BuildError {
    /// No right-hand side was given.
    #[error("no right-hand side: call .rhs(|t, y, dy| ...) before .build()")]
    MissingRhs,
    /// No initial point was given.
    #[error("no initial state: call .init(t0, y0) before .build()")]
    MissingInitialState,
    /// The initial state has no components.
    #[error("the initial state is empty")]
    EmptyState,
    /// `t0` or a component of `y0` is NaN or infinite.
    #[error("the initial point is not finite (t0 = {t0}, first bad component {index})")]
    NonFiniteInitialState {
        /// The initial time.
        t0: f64,
        /// Index of the first non-finite component (`usize::MAX` when `t0` itself is bad).
        index: usize,
    },
    /// A mass matrix (or its diagonal) does not match the state dimension, or has a
    /// non-finite entry.
    #[error("mass matrix: {0}")]
    Mass(String),
    /// The components declared free of error control are wrong (out of range, or
    /// not algebraic).
    #[error("suppressed algebraic components: {0}")]
    Suppressed(String),
    /// A component declared non-negative is out of range, or negative at `t0`.
    #[error("non-negative components: {0}")]
    Nonnegative(String),
    /// A closure panicked when evaluated once at `(t0, y0)`, typically by writing
    /// outside the vector or matrix it was given.
    #[error("the {which} closure panicked at (t0, y0) (does it index beyond dimension {dim}?): {message}")]
    ClosurePanicked {
        /// "rhs", "jacobian" or "time derivative".
        which: &'static str,
        /// The state dimension.
        dim: usize,
        /// The panic message.
        message: String,
    },
    /// The right-hand side is NaN or infinite at the initial point.
    #[error("the right-hand side is not finite at (t0, y0) (component {index})")]
    NonFiniteRhs {
        /// Index of the first non-finite component.
        index: usize,
    },
}

/// A problem `M y' = f(t, y)` made of closures; built by [`OdeBuilder`].
#[derive(Clone)]
pub struct FnProblem<F = RhsFn, J = JacobianFn, T = TimeDerivativeFn> {
    dim: usize,
    rhs: F,
    jacobian: Option<J>,
    time_derivative: Option<T>,
    mass: Mass,
    autonomous: bool,
    suppressed: Vec<bool>,
    nonnegative: Vec<bool>,
}

impl<F, J, T> std::fmt::Debug for FnProblem<F, J, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnProblem")
            .field("dim", &self.dim)
            .field("jacobian", &self.jacobian.is_some())
            .field("time_derivative", &self.time_derivative.is_some())
            .field("mass", &self.mass)
            .field("autonomous", &self.autonomous)
            .field("suppressed", &self.suppressed)
            .field("nonnegative", &self.nonnegative)
            .finish_non_exhaustive()
    }
}

impl<F, J, T> std::fmt::Debug for OdeBuilder<F, J, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OdeBuilder")
            .field("t0", &self.t0)
            .field("y0", &self.y0)
            .field("rhs", &self.rhs.is_some())
            .field("jacobian", &self.jacobian.is_some())
            .field("mass", &self.mass)
            .finish_non_exhaustive()
    }
}

impl<F, J, T> OdeProblem for FnProblem<F, J, T>
where
    F: Fn(f64, &[f64], &mut [f64]),
    J: Fn(f64, &[f64], &mut DenseMatrix),
    T: Fn(f64, &[f64], &mut [f64]),
{
    fn dim(&self) -> usize {
        self.dim
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        (self.rhs)(t, y, dy);
    }
    #[inline]
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        match &self.jacobian {
            Some(j) => {
                j(t, y, jac);
                true
            }
            None => false,
        }
    }
    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        match &self.time_derivative {
            Some(d) => {
                d(t, y, out);
                true
            }
            None => false,
        }
    }
    fn is_autonomous(&self) -> bool {
        self.autonomous
    }
    fn mass(&self) -> MassMatrix<'_> {
        self.mass.view()
    }
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        self.suppressed.clone()
    }
    fn nonnegative_components(&self) -> Vec<bool> {
        self.nonnegative.clone()
    }
}

/// Builds an [`Ivp`] from closures (see the [module docs](self) for an example).
///
/// The type parameters are the closure types; before a closure is given they are
/// plain function-pointer types, so every builder state is a nameable type.
#[derive(Clone)]
#[must_use = "a builder does nothing until .build() is called"]
pub struct OdeBuilder<F = RhsFn, J = JacobianFn, T = TimeDerivativeFn> {
    t0: f64,
    y0: Option<Vec<f64>>,
    rhs: Option<F>,
    jacobian: Option<J>,
    time_derivative: Option<T>,
    mass: Mass,
    autonomous: bool,
    suppressed: Vec<usize>,
    nonnegative: Vec<usize>,
}

impl Default for OdeBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl OdeBuilder {
    /// An empty builder: identity mass matrix, no Jacobian (finite differences are
    /// used), `f` treated as time-dependent.
    pub fn new() -> Self {
        Self {
            t0: 0.0,
            y0: None,
            rhs: None,
            jacobian: None,
            time_derivative: None,
            mass: Mass::Identity,
            autonomous: false,
            suppressed: Vec::new(),
            nonnegative: Vec::new(),
        }
    }
}

impl<F, J, T> OdeBuilder<F, J, T> {
    /// The initial point `(t0, y0)`; its length is the problem's dimension.
    pub fn init(mut self, t0: f64, y0: impl AsRef<[f64]>) -> Self {
        self.t0 = t0;
        self.y0 = Some(y0.as_ref().to_vec());
        self
    }

    /// The right-hand side `dy = f(t, y)`; it must write every component of `dy`
    /// and must not allocate (it is the inner loop).
    pub fn rhs<G: Fn(f64, &[f64], &mut [f64])>(self, rhs: G) -> OdeBuilder<G, J, T> {
        OdeBuilder {
            t0: self.t0,
            y0: self.y0,
            rhs: Some(rhs),
            jacobian: self.jacobian,
            time_derivative: self.time_derivative,
            mass: self.mass,
            autonomous: self.autonomous,
            suppressed: self.suppressed,
            nonnegative: self.nonnegative,
        }
    }

    /// The Jacobian `∂f/∂y`, written into a matrix zeroed by the caller (only the
    /// non-zero entries need writing). Without it methods use finite differences.
    pub fn jacobian<G: Fn(f64, &[f64], &mut DenseMatrix)>(self, jacobian: G) -> OdeBuilder<F, G, T> {
        OdeBuilder {
            t0: self.t0,
            y0: self.y0,
            rhs: self.rhs,
            jacobian: Some(jacobian),
            time_derivative: self.time_derivative,
            mass: self.mass,
            autonomous: self.autonomous,
            suppressed: self.suppressed,
            nonnegative: self.nonnegative,
        }
    }

    /// `∂f/∂t`, used by Rosenbrock methods on non-autonomous problems (otherwise
    /// a finite difference in `t`).
    pub fn time_derivative<G: Fn(f64, &[f64], &mut [f64])>(self, time_derivative: G) -> OdeBuilder<F, J, G> {
        OdeBuilder {
            t0: self.t0,
            y0: self.y0,
            rhs: self.rhs,
            jacobian: self.jacobian,
            time_derivative: Some(time_derivative),
            mass: self.mass,
            autonomous: self.autonomous,
            suppressed: self.suppressed,
            nonnegative: self.nonnegative,
        }
    }

    /// Declares that `f` does not depend on `t` (lets methods skip `∂f/∂t`).
    pub fn autonomous(mut self) -> Self {
        self.autonomous = true;
        self
    }

    /// A diagonal mass matrix `diag(d)`; zero entries make those components
    /// algebraic (a semi-explicit index-1 DAE).
    pub fn mass_diagonal(mut self, d: impl AsRef<[f64]>) -> Self {
        self.mass = Mass::Diagonal(d.as_ref().to_vec());
        self
    }

    /// A general constant mass matrix.
    pub fn mass_dense(mut self, m: DenseMatrix) -> Self {
        self.mass = Mass::Dense(m);
        self
    }

    /// Algebraic components that need no local-error control (IDA's
    /// `IDASetSuppressAlg`; see [`OdeProblem::suppressed_algebraic_components`]).
    pub fn suppress_algebraic(mut self, components: impl AsRef<[usize]>) -> Self {
        self.suppressed = components.as_ref().to_vec();
        self
    }

    /// Components that must stay non-negative (CVODE's constraints `≥ 0`; see
    /// [`OdeProblem::nonnegative_components`]).
    pub fn nonnegative(mut self, components: impl AsRef<[usize]>) -> Self {
        self.nonnegative = components.as_ref().to_vec();
        self
    }
}

impl<F, J, T> OdeBuilder<F, J, T>
where
    F: Fn(f64, &[f64], &mut [f64]),
    J: Fn(f64, &[f64], &mut DenseMatrix),
    T: Fn(f64, &[f64], &mut [f64]),
{
    /// Checks everything against everything and builds the initial value problem.
    ///
    /// # Errors
    /// A [`BuildError`] naming what is missing or inconsistent.
    pub fn build(self) -> Result<Ivp<FnProblem<F, J, T>>, BuildError> {
        let rhs = self.rhs.ok_or(BuildError::MissingRhs)?;
        let y0 = self.y0.ok_or(BuildError::MissingInitialState)?;
        let n = y0.len();
        check_mass(self.mass.view(), n)?;
        let algebraic = self.mass.view().algebraic_components(n);
        let suppressed = component_mask(&self.suppressed, n, BuildError::Suppressed, |i| {
            (!algebraic[i]).then(|| {
                format!("component {i} is differential (its row of the mass matrix is not zero); only algebraic components may go without error control")
            })
        })?;
        let nonnegative = component_mask(&self.nonnegative, n, BuildError::Nonnegative, |i| {
            (y0[i] < 0.0).then(|| format!("component {i} is {} at t0", y0[i]))
        })?;
        let problem = FnProblem {
            dim: n,
            rhs,
            jacobian: self.jacobian,
            time_derivative: self.time_derivative,
            mass: self.mass,
            autonomous: self.autonomous,
            suppressed,
            nonnegative,
        };
        Ivp::new(problem, self.t0, y0)
    }
}

/// The mask of dimension `n` with the listed components set; an index out of
/// range, or one `reject` has a reason against, is the error `kind(reason)`.
fn component_mask(
    indices: &[usize],
    n: usize,
    kind: fn(String) -> BuildError,
    reject: impl Fn(usize) -> Option<String>,
) -> Result<Vec<bool>, BuildError> {
    let mut mask = vec![false; n];
    for &i in indices {
        if i >= n {
            return Err(kind(format!("component {i} is out of range (dimension {n})")));
        }
        if let Some(reason) = reject(i) {
            return Err(kind(reason));
        }
        mask[i] = true;
    }
    Ok(mask)
}

fn check_mass(mass: MassMatrix<'_>, n: usize) -> Result<(), BuildError> {
    match mass {
        MassMatrix::Identity => Ok(()),
        MassMatrix::Diagonal(d) if d.len() != n => {
            Err(BuildError::Mass(format!("diagonal of length {} for a state of dimension {n}", d.len())))
        }
        MassMatrix::Dense(m) if m.nrows() != n || m.ncols() != n => {
            Err(BuildError::Mass(format!("{} x {} matrix for a state of dimension {n}", m.nrows(), m.ncols())))
        }
        MassMatrix::Diagonal(d) if d.iter().any(|v| !v.is_finite()) => Err(BuildError::Mass("non-finite entry".into())),
        MassMatrix::Dense(m) if m.as_slice().iter().any(|v| !v.is_finite()) => {
            Err(BuildError::Mass("non-finite entry".into()))
        }
        _ => Ok(()),
    }
}

/// An initial value problem: a problem with its initial point, checked against
/// each other. Built by [`OdeBuilder::build`], or by [`Ivp::new`] around a
/// hand-written [`OdeProblem`]; solved by [`Ivp::solve`](crate::solve).
#[derive(Debug, Clone)]
pub struct Ivp<P> {
    problem: P,
    t0: f64,
    y0: Vec<f64>,
}

impl<P: OdeProblem> Ivp<P> {
    /// Pairs `problem` with `(t0, y0)` after checking them: a non-empty finite `y0`
    /// of the problem's dimension, a mass matrix of that size, and the RHS, the
    /// Jacobian and `∂f/∂t` evaluated once at `(t0, y0)` without panicking (the RHS
    /// also finite there).
    ///
    /// # Errors
    /// A [`BuildError`].
    pub fn new(problem: P, t0: f64, y0: impl Into<Vec<f64>>) -> Result<Self, BuildError> {
        let y0 = y0.into();
        let n = y0.len();
        if n == 0 {
            return Err(BuildError::EmptyState);
        }
        if !t0.is_finite() {
            return Err(BuildError::NonFiniteInitialState { t0, index: usize::MAX });
        }
        if let Some(index) = y0.iter().position(|v| !v.is_finite()) {
            return Err(BuildError::NonFiniteInitialState { t0, index });
        }
        if problem.dim() != n {
            return Err(BuildError::Mass(format!(
                "the problem has dimension {} but y0 has {n} components",
                problem.dim()
            )));
        }
        check_mass(problem.mass(), n)?;
        probe(&problem, t0, &y0)?;
        Ok(Self { problem, t0, y0 })
    }

    /// The problem.
    #[must_use]
    pub fn problem(&self) -> &P {
        &self.problem
    }

    /// The initial time.
    #[must_use]
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// The initial state.
    #[must_use]
    pub fn y0(&self) -> &[f64] {
        &self.y0
    }

    /// The problem, giving up the initial point.
    #[must_use]
    pub fn into_problem(self) -> P {
        self.problem
    }
}

/// Evaluates the closures once at `(t0, y0)`, turning a panic into a typed error.
fn probe<P: OdeProblem>(problem: &P, t0: f64, y0: &[f64]) -> Result<(), BuildError> {
    let n = y0.len();
    let panicked = |which: &'static str, payload: Box<dyn std::any::Any + Send>| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        BuildError::ClosurePanicked { which, dim: n, message }
    };
    let mut dy = vec![0.0; n];
    catch_unwind(AssertUnwindSafe(|| problem.rhs(t0, y0, &mut dy))).map_err(|p| panicked("rhs", p))?;
    if let Some(index) = dy.iter().position(|v| !v.is_finite()) {
        return Err(BuildError::NonFiniteRhs { index });
    }
    let mut jac = DenseMatrix::zeros(n, n);
    catch_unwind(AssertUnwindSafe(|| problem.jacobian(t0, y0, &mut jac))).map_err(|p| panicked("jacobian", p))?;
    catch_unwind(AssertUnwindSafe(|| problem.time_derivative(t0, y0, &mut dy)))
        .map_err(|p| panicked("time derivative", p))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decay(_t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
        dy[1] = -2.0 * y[1];
    }

    #[test]
    fn bad_use_is_a_typed_error_at_build_time() {
        assert_eq!(OdeBuilder::new().init(0.0, [1.0]).build().unwrap_err(), BuildError::MissingRhs);
        assert_eq!(OdeBuilder::new().rhs(decay).build().unwrap_err(), BuildError::MissingInitialState);
        let empty: [f64; 0] = [];
        assert_eq!(OdeBuilder::new().init(0.0, empty).rhs(decay).build().unwrap_err(), BuildError::EmptyState);
        assert!(matches!(
            OdeBuilder::new().init(0.0, [1.0, f64::NAN]).rhs(decay).build(),
            Err(BuildError::NonFiniteInitialState { index: 1, .. })
        ));
        assert!(matches!(
            OdeBuilder::new().init(f64::INFINITY, [1.0, 1.0]).rhs(decay).build(),
            Err(BuildError::NonFiniteInitialState { .. })
        ));
        // Mass matrices of the wrong size.
        assert!(matches!(
            OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(decay).mass_diagonal([1.0]).build(),
            Err(BuildError::Mass(_))
        ));
        assert!(matches!(
            OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(decay).mass_dense(DenseMatrix::identity(3)).build(),
            Err(BuildError::Mass(_))
        ));
        // Suppressing a differential component, or one out of range.
        assert!(matches!(
            OdeBuilder::new()
                .init(0.0, [1.0, 1.0])
                .rhs(decay)
                .mass_diagonal([1.0, 0.0])
                .suppress_algebraic([0])
                .build(),
            Err(BuildError::Suppressed(_))
        ));
        assert!(matches!(
            OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(decay).suppress_algebraic([5]).build(),
            Err(BuildError::Suppressed(_))
        ));
        let ok = OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(decay).mass_diagonal([1.0, 0.0]).suppress_algebraic([1]);
        assert_eq!(ok.build().unwrap().problem().suppressed_algebraic_components(), vec![false, true]);
        // Non-negative components out of range, or negative at t0.
        for (y0, comps) in [([1.0, 1.0], vec![2]), ([1.0, -1e-3], vec![1])] {
            assert!(matches!(
                OdeBuilder::new().init(0.0, y0).rhs(decay).nonnegative(comps).build(),
                Err(BuildError::Nonnegative(_))
            ));
        }
        let ok = OdeBuilder::new().init(0.0, [1.0, 0.0]).rhs(decay).nonnegative([1]);
        assert_eq!(ok.build().unwrap().problem().nonnegative_components(), vec![false, true]);
    }

    #[test]
    fn closures_of_the_wrong_dimension_are_caught_at_build_time() {
        // y0 of dimension 2 but an RHS that writes a third component.
        let wide = OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(|_t, _y, dy| dy[2] = 0.0).build();
        assert!(matches!(wide, Err(BuildError::ClosurePanicked { which: "rhs", dim: 2, .. })));
        // A Jacobian for a 3-dimensional problem: row 2 of a 2 x 2 matrix would land
        // in the next column if indices were not checked.
        let jac = OdeBuilder::new()
            .init(0.0, [1.0, 1.0])
            .rhs(decay)
            .jacobian(|_t, _y, j: &mut DenseMatrix| j[(2, 0)] = 1.0)
            .build();
        assert!(matches!(jac, Err(BuildError::ClosurePanicked { which: "jacobian", .. })));
        let nan = OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(|_t, _y, dy| dy.fill(f64::NAN)).build();
        assert_eq!(nan.unwrap_err(), BuildError::NonFiniteRhs { index: 0 });
    }

    #[test]
    fn a_hand_written_problem_is_checked_the_same_way() {
        let p = OdeBuilder::new().init(0.0, [1.0, 1.0]).rhs(decay).build().unwrap().into_problem();
        assert!(matches!(Ivp::new(p.clone(), 0.0, vec![1.0]), Err(BuildError::Mass(_))));
        assert!(Ivp::new(p, 0.0, vec![1.0, 2.0]).is_ok());
    }
}
