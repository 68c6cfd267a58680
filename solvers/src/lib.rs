//! # stickslip-solvers
//!
//! Integrators for stiff and non-smooth ODEs and index-1 DAEs `M y' = f(t, y)`:
//! Rosenbrock methods (ROS3P, RODAS4, Rodas5P), a variable-order BDF, Radau IIA 5,
//! explicit Runge–Kutta with dense output (DOPRI5, Tsit5), event location on dense
//! output and a hybrid driver that switches modes (stick ↔ slip) exactly.
//!
//! A problem from closures, solved by a method chosen by name (this is
//! `examples/quickstart.rs`, also the README's example):
//!
//! ```
#![doc = include_str!("../examples/quickstart.rs")]
//! ```
//!
//! A short tour:
//! - [`OdeBuilder`] makes a problem from closures (RHS, Jacobian, `∂f/∂t`, mass
//!   matrix) and checks it at build time; [`Ivp::solve`] runs any registered method
//!   on it and returns a [`Solution`] (final state, output at times, a continuous
//!   [`DenseOutput`], located [`Event`]s, the work counters).
//! - [`OdeProblem`] is the trait behind it, for models that carry state: RHS,
//!   optional Jacobian, mass matrix.
//! - [`Options`] holds tolerances and limits; errors are measured in the WRMS norm ([`norm`]).
//! - [`Stepper`] is the trait every method implements (`step`, `interpolate`, `reinit`);
//!   the drivers in [`integrate`] and [`solve_stepper`] are written once on top of it.
//! - [`methods`] holds the methods; [`registry`] builds one by its name.
//! - [`events`] locates zero crossings on dense output; [`hybrid`] runs multi-mode
//!   systems (stick–slip) over any method with dense output; [`monitor`] observes
//!   extra functions during a run (extrema, integrals) without changing it.
//! - [`Stats`] counts the work honestly; [`SolverError`] says why and where a run
//!   failed, [`BuildError`] what a problem definition got wrong.
//!
//! The `examples/` folder shows Robertson as an ODE and a DAE, a Van der Pol method
//! comparison, events with a direction, a user-defined stick–slip model with exact
//! switching, and a work-precision loop over the registry
//! (`cargo run --release --example NAME`).

pub mod band;
pub mod builder;
mod control;
mod crossing;
pub mod error;
pub mod events;
mod fd;
pub mod hybrid;
mod initial_step;
pub mod integrate;
pub mod linalg;
mod linalg_complex;
pub mod methods;
pub mod monitor;
pub mod norm;
pub mod options;
pub mod problem;
mod small_lu;
pub mod solve;
pub mod sparse;
pub mod stats;
pub mod stepper;
#[cfg(test)]
mod test_problems;
pub mod variational;

pub use builder::{BuildError, FnProblem, Ivp, Mass, OdeBuilder};
pub use error::{Result, SolverError};
pub use events::{Direction, EventLocator, EventOptions, EventSet, Root};
pub use hybrid::{run_hybrid, run_hybrid_observed, HybridOptions, HybridRun, HybridSystem, ModeSwitch, Transition};
pub use integrate::{integrate_at_times, integrate_dense, integrate_to, Trajectory};
pub use linalg::{DenseMatrix, Storage};
pub use methods::registry;
pub use monitor::{Extrema, Monitor, MonitorLocator, MonitorLog};
pub use options::{Atol, LinearSolver, Options};
pub use problem::{JacobianStructure, MassMatrix, OdeProblem};
pub use solve::{solve_stepper, DenseOutput, Event, Output, Solution, SolveOptions};
pub use sparse::SparsityPattern;
pub use stats::Stats;
pub use stepper::Stepper;
pub use variational::{
    flow, flow_derivative, flow_parameter_derivative, FlowDerivative, FlowRequest, ParameterShift, Section, SectionHit,
    Variational,
};
