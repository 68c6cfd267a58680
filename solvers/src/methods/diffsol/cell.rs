//! diffsol's problem and the solver that borrows it, kept together in a self-referential
//! cell (`self_cell`, no `unsafe` here). `self_cell` takes no type parameters, so there
//! is one cell per backend, behind the [`SolverCell`] trait that the generic adapter uses.

use diffsol::{Bdf, OdeSolverProblem, Sdirk};

use super::backend::{Backend, Faer, FaerSparse, Nalgebra};
use super::equations::{CountingLu, Equations};

/// diffsol's problem on backend `B`.
pub type Problem<B> = OdeSolverProblem<Equations<B>>;

/// A diffsol solver borrowing diffsol's problem.
pub enum Solver<'a, B: Backend> {
    /// `diffsol::Bdf`.
    Bdf(Box<Bdf<'a, Equations<B>, CountingLu<B>>>),
    /// `diffsol::Sdirk` (ESDIRK34 or TR-BDF2).
    Sdirk(Box<Sdirk<'a, Equations<B>, CountingLu<B>>>),
}

/// Runs `$e` with `$x` bound to the solver inside a [`Solver`], whichever it is.
macro_rules! dispatch {
    ($s:expr, $x:ident => $e:expr) => {
        match $s {
            $crate::methods::diffsol::cell::Solver::Bdf($x) => $e,
            $crate::methods::diffsol::cell::Solver::Sdirk($x) => $e,
        }
    };
}

/// The operations of a `self_cell` holding [`Problem`] and [`Solver`].
pub trait SolverCell<B: Backend>: Sized {
    /// Builds the cell, the solver borrowing the problem.
    fn try_new<E>(
        owner: Problem<B>,
        build: impl for<'q> FnOnce(&'q Problem<B>) -> Result<Solver<'q, B>, E>,
    ) -> Result<Self, E>;
    /// The problem.
    fn owner(&self) -> &Problem<B>;
    /// Runs `f` on the problem and the solver.
    fn with<'o, R>(&'o self, f: impl for<'q> FnOnce(&'q Problem<B>, &'o Solver<'q, B>) -> R) -> R;
    /// Runs `f` on the problem and the solver, mutably.
    fn with_mut<'o, R>(&'o mut self, f: impl for<'q> FnOnce(&'q Problem<B>, &'o mut Solver<'q, B>) -> R) -> R;
}

macro_rules! solver_cell {
    ($cell:ident, $solver:ident, $backend:ty) => {
        /// A solver on this backend (named, as `self_cell` wants its dependent).
        pub type $solver<'a> = Solver<'a, $backend>;

        self_cell::self_cell!(
            /// diffsol's problem and the solver that borrows it.
            pub struct $cell {
                owner: Problem<$backend>,

                #[not_covariant]
                dependent: $solver,
            }
        );

        impl SolverCell<$backend> for $cell {
            fn try_new<E>(
                owner: Problem<$backend>,
                build: impl for<'q> FnOnce(&'q Problem<$backend>) -> Result<Solver<'q, $backend>, E>,
            ) -> Result<Self, E> {
                $cell::try_new(owner, build)
            }
            fn owner(&self) -> &Problem<$backend> {
                self.borrow_owner()
            }
            fn with<'o, R>(
                &'o self,
                f: impl for<'q> FnOnce(&'q Problem<$backend>, &'o Solver<'q, $backend>) -> R,
            ) -> R {
                self.with_dependent(f)
            }
            fn with_mut<'o, R>(
                &'o mut self,
                f: impl for<'q> FnOnce(&'q Problem<$backend>, &'o mut Solver<'q, $backend>) -> R,
            ) -> R {
                self.with_dependent_mut(f)
            }
        }
    };
}

solver_cell!(NalgebraCell, NalgebraSolver, Nalgebra);
solver_cell!(FaerCell, FaerSolver, Faer);
solver_cell!(FaerSparseCell, FaerSparseSolver, FaerSparse);
