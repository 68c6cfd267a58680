//! The problem interface: `M y' = f(t, y)` with an optional analytic Jacobian and
//! an identity, diagonal or general mass matrix. A singular `M` makes the problem a
//! semi-explicit index-1 DAE; the components whose row of `M` is zero are algebraic.

use crate::linalg::DenseMatrix;

/// Where the Jacobian `∂f/∂y` (and the mass matrix) may have nonzeros: methods
/// store and factorise the iteration matrix `αM - J` accordingly
/// ([`crate::linalg::Storage`], which a caller may override with
/// [`crate::Options::linear_solver`]), and group the finite-difference columns that
/// share no row (Curtis, Powell and Reid 1974).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum JacobianStructure {
    /// Any entry.
    #[default]
    Dense,
    /// Only `lower` sub- and `upper` super-diagonals.
    Banded {
        /// Sub-diagonals.
        lower: usize,
        /// Super-diagonals.
        upper: usize,
    },
    /// Only the entries of a pattern (shared: a problem hands out the same one on
    /// every call).
    Sparse(std::sync::Arc<crate::sparse::SparsityPattern>),
}

/// The mass matrix `M` of `M y' = f(t, y)`.
#[derive(Debug, Clone, Copy)]
pub enum MassMatrix<'a> {
    /// `M = I`: an explicit ODE.
    Identity,
    /// `M = diag(d)`; zero entries mark algebraic components.
    Diagonal(&'a [f64]),
    /// A general constant matrix.
    Dense(&'a DenseMatrix),
}

impl MassMatrix<'_> {
    /// Whether this is the identity (lets methods skip mass-matrix products).
    #[must_use]
    pub fn is_identity(&self) -> bool {
        matches!(self, MassMatrix::Identity)
    }

    /// `out = M x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        match self {
            MassMatrix::Identity => out.copy_from_slice(x),
            MassMatrix::Diagonal(d) => {
                for ((o, &xi), &di) in out.iter_mut().zip(x).zip(d.iter()) {
                    *o = di * xi;
                }
            }
            MassMatrix::Dense(m) => m.mul_vec(x, out),
        }
    }

    /// `out += alpha * M x`.
    pub fn apply_add(&self, alpha: f64, x: &[f64], out: &mut [f64]) {
        match self {
            MassMatrix::Identity => {
                for (o, &xi) in out.iter_mut().zip(x) {
                    *o += alpha * xi;
                }
            }
            MassMatrix::Diagonal(d) => {
                for ((o, &xi), &di) in out.iter_mut().zip(x).zip(d.iter()) {
                    *o += alpha * di * xi;
                }
            }
            MassMatrix::Dense(m) => {
                for (j, &xj) in x.iter().enumerate() {
                    if xj != 0.0 {
                        for (o, &a) in out.iter_mut().zip(m.col(j)) {
                            *o += alpha * a * xj;
                        }
                    }
                }
            }
        }
    }

    /// Writes `alpha * M` into `out` (which must be `n × n`), overwriting it.
    pub fn write_scaled(&self, alpha: f64, out: &mut DenseMatrix) {
        out.fill_zero();
        self.add_scaled(alpha, out);
    }

    /// `out += alpha * M`.
    pub fn add_scaled(&self, alpha: f64, out: &mut DenseMatrix) {
        let n = out.nrows();
        match self {
            MassMatrix::Identity => {
                for i in 0..n {
                    out[(i, i)] += alpha;
                }
            }
            MassMatrix::Diagonal(d) => {
                for i in 0..n {
                    out[(i, i)] += alpha * d[i];
                }
            }
            MassMatrix::Dense(m) => {
                for j in 0..n {
                    for i in 0..n {
                        // Only the nonzeros: a banded `out` records writes outside its band.
                        let v = m[(i, j)];
                        if v != 0.0 {
                            out[(i, j)] += alpha * v;
                        }
                    }
                }
            }
        }
    }

    /// Components whose whole row of `M` is zero: the algebraic variables of a
    /// semi-explicit DAE.
    #[must_use]
    pub fn algebraic_components(&self, n: usize) -> Vec<bool> {
        match self {
            MassMatrix::Identity => vec![false; n],
            MassMatrix::Diagonal(d) => d.iter().map(|&v| v == 0.0).collect(),
            MassMatrix::Dense(m) => (0..n).map(|i| (0..n).all(|j| m[(i, j)] == 0.0)).collect(),
        }
    }
}

/// An initial value problem `M y' = f(t, y)`.
///
/// Implementations must not allocate in [`rhs`](OdeProblem::rhs) or
/// [`jacobian`](OdeProblem::jacobian): they are called in the inner loop.
///
/// ```
/// use stickslip_solvers::{DenseMatrix, OdeProblem};
/// /// y' = -2 y
/// struct Decay;
/// impl OdeProblem for Decay {
///     fn dim(&self) -> usize { 1 }
///     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -2.0 * y[0]; }
///     fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
///         jac[(0, 0)] = -2.0;
///         true
///     }
///     fn is_autonomous(&self) -> bool { true }
/// }
/// let mut dy = [0.0];
/// Decay.rhs(0.0, &[1.0], &mut dy);
/// assert_eq!(dy[0], -2.0);
/// ```
pub trait OdeProblem {
    /// Number of state components.
    fn dim(&self) -> usize;

    /// `dy = f(t, y)`.
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);

    /// Where the Jacobian may have nonzeros (default: anywhere). A banded
    /// structure makes the implicit methods store and factorise band matrices; an
    /// entry written outside the band is a typed error of the run, not a silent drop.
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure::Dense
    }

    /// Writes the Jacobian `∂f/∂y` into `jac` (zeroed by the caller) and returns
    /// `true`; the default returns `false`, and the solver forms a
    /// finite-difference Jacobian instead. Write entries by index: `jac` is stored as
    /// [`jacobian_structure`](OdeProblem::jacobian_structure) says.
    fn jacobian(&self, _t: f64, _y: &[f64], _jac: &mut DenseMatrix) -> bool {
        false
    }

    /// Writes `∂f/∂t` into `out` and returns `true`; the default returns `false`
    /// and Rosenbrock methods then use a finite difference in `t`.
    fn time_derivative(&self, _t: f64, _y: &[f64], _out: &mut [f64]) -> bool {
        false
    }

    /// `true` if `f` does not depend on `t` (lets methods skip `∂f/∂t`).
    fn is_autonomous(&self) -> bool {
        false
    }

    /// The mass matrix; identity by default.
    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Identity
    }

    /// Which components are algebraic (left out of error estimates where the
    /// method requires it). Defaults to the zero rows of the mass matrix.
    fn algebraic_components(&self) -> Vec<bool> {
        self.mass().algebraic_components(self.dim())
    }

    /// Algebraic components the problem declares to need no local-error control
    /// (IDA's `IDASetSuppressAlg` with its `id` vector, DASSL's `info(16)`): `true`
    /// marks a component that methods honouring the declaration leave out of their
    /// error test and order selection, while it stays in the Newton convergence test
    /// and is still determined by its constraint. The default excludes nothing.
    ///
    /// It belongs to the problem, not to the method options, because only the model
    /// knows that a component is an auxiliary quantity whose own accuracy does not
    /// matter and which may vary almost discontinuously with the differential state
    /// (the grinder's scaled contact rate `z`); controlling it then forces the step
    /// down to underflow without improving the differential components. Only
    /// algebraic components (see [`OdeProblem::algebraic_components`]) may be
    /// declared: suppressing a differential one would leave it uncontrolled.
    ///
    /// Honoured by `bdf` by default (its `BdfOptions::suppress_algebraic` can
    /// override it). The one-step methods (Rosenbrock, `radau5`) keep every
    /// component in their error test, as Hairer's RODAS and RADAU5 do: their
    /// stiffly accurate schemes give index-1 algebraic components the full order,
    /// and their estimate is not built from a history polynomial that `z`'s kink
    /// invalidates (rodas4 and rodas5p solve the grinder's phase II at every matrix
    /// tolerance with `z` controlled). Leaving it out there would only remove a
    /// check that works.
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        vec![false; self.dim()]
    }

    /// Components the problem declares non-negative (CVODE's `CVodeSetConstraints`
    /// and IDA's `IDASetConstraints` with the constraint `≥ 0`): concentrations,
    /// populations. A method that honours the declaration does not accept a step
    /// that leaves one of them negative: it retries smaller, and projects to zero
    /// a violation within its Newton tolerance that a smaller step does not
    /// remove. The default declares none.
    ///
    /// It belongs to the problem because only the model knows it, and it matters
    /// where the tolerance allows a component to wander across zero: ROBER's `y1`
    /// with atol 50 times its final value crosses zero near `t = 6e8` under `bdf`,
    /// and below zero the ODE's own flow diverges (to `y1 = -4.6e7` with exit 0
    /// before the check; CVODE 6.4.1 without constraints ends the same way).
    /// Honoured by `bdf`; the one-step methods (Rosenbrock, `radau5`) keep ROBER
    /// positive at every tolerance of the test matrix without it.
    fn nonnegative_components(&self) -> Vec<bool> {
        vec![false; self.dim()]
    }

    /// The earliest time in `(t0, t1)` at which an attempted step from `(t0, y0)` to
    /// `(t1, y1)` crosses a surface where the vector field is not smooth (a hybrid
    /// system's guard, where it will switch), estimated by the secant; `None` if it
    /// crosses none or the problem does not say (the default).
    ///
    /// A one-step method (Rosenbrock, explicit RK, radau5) whose step was rejected
    /// asks it and retries to end just past that time, so that the switch falls inside the accepted step, where the event
    /// locator finds it. Without it, the error of a step that contains a kink of `f`
    /// falls only like `h²` as the step shrinks, while a controller shrinks it by
    /// `err^(-1/(p+1))`: several rejections per switch (1.7 per switch on the
    /// Burridge–Knopoff chain, docs/performance.md). Hybrid systems implement it with
    /// [`crate::events::secant_crossing`] over their guards; `scratch` is the caller's
    /// buffer, reused so that a long run does not allocate.
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut crate::events::GuardScratch,
    ) -> Option<f64> {
        let _ = (t0, y0, t1, y1, scratch);
        None
    }
}

impl<P: OdeProblem + ?Sized> OdeProblem for Box<P> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        (**self).rhs(t, y, dy);
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        (**self).jacobian_structure()
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        (**self).jacobian(t, y, jac)
    }
    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        (**self).time_derivative(t, y, out)
    }
    fn is_autonomous(&self) -> bool {
        (**self).is_autonomous()
    }
    fn mass(&self) -> MassMatrix<'_> {
        (**self).mass()
    }
    fn algebraic_components(&self) -> Vec<bool> {
        (**self).algebraic_components()
    }
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        (**self).suppressed_algebraic_components()
    }
    fn nonnegative_components(&self) -> Vec<bool> {
        (**self).nonnegative_components()
    }
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut crate::events::GuardScratch,
    ) -> Option<f64> {
        (**self).crossing_in_step(t0, y0, t1, y1, scratch)
    }
}

impl<P: OdeProblem + ?Sized> OdeProblem for &P {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        (**self).rhs(t, y, dy);
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        (**self).jacobian_structure()
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        (**self).jacobian(t, y, jac)
    }
    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        (**self).time_derivative(t, y, out)
    }
    fn is_autonomous(&self) -> bool {
        (**self).is_autonomous()
    }
    fn mass(&self) -> MassMatrix<'_> {
        (**self).mass()
    }
    fn algebraic_components(&self) -> Vec<bool> {
        (**self).algebraic_components()
    }
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        (**self).suppressed_algebraic_components()
    }
    fn nonnegative_components(&self) -> Vec<bool> {
        (**self).nonnegative_components()
    }
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut crate::events::GuardScratch,
    ) -> Option<f64> {
        (**self).crossing_in_step(t0, y0, t1, y1, scratch)
    }
}
