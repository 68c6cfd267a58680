//! # stickslip-solvers
//!
//! Integrators for stiff and non-smooth ODEs and index-1 DAEs `M y' = f(t, y)`.
//!
//! A short tour:
//! - [`OdeProblem`] is what a model implements: RHS, optional Jacobian, mass matrix.
//! - [`Options`] holds tolerances and limits; errors are measured in the WRMS norm ([`norm`]).
//! - [`Stepper`] is the trait every method implements (`step`, `interpolate`, `reinit`);
//!   the drivers in [`integrate`] are written once on top of it.
//! - [`methods`] holds the methods; [`registry`] builds one by its name.
//! - [`events`] locates zero crossings on dense output; [`hybrid`] runs multi-mode
//!   systems (stick–slip) over any method with dense output; [`monitor`] observes
//!   extra functions during a run (extrema, integrals) without changing it.
//! - [`Stats`] counts the work honestly; [`SolverError`] says why and where a run failed.

pub mod builder;
pub mod control;
pub mod error;
pub mod events;
pub mod fd;
pub mod hybrid;
pub mod initial_step;
pub mod integrate;
pub mod linalg;
pub mod linalg_complex;
pub mod methods;
pub mod monitor;
pub mod norm;
pub mod options;
pub mod problem;
mod small_lu;
pub mod solve;
pub mod stats;
pub mod stepper;
#[cfg(test)]
mod test_problems;

pub use builder::{BuildError, FnProblem, Ivp, Mass, OdeBuilder};
pub use error::{Result, SolverError};
pub use events::{Direction, EventLocator, EventOptions, EventSet, Root};
pub use hybrid::{run_hybrid, run_hybrid_observed, HybridOptions, HybridRun, HybridSystem, ModeSwitch, Transition};
pub use integrate::{integrate_at_times, integrate_dense, integrate_to, Trajectory};
pub use linalg::DenseMatrix;
pub use methods::registry;
pub use monitor::{Extrema, Monitor, MonitorLocator, MonitorLog};
pub use options::{Atol, Options};
pub use problem::{MassMatrix, OdeProblem};
pub use solve::{solve_stepper, DenseOutput, Event, Output, Solution, SolveOptions};
pub use stats::Stats;
pub use stepper::Stepper;
