//! # stickslip-validation
//!
//! The measuring instruments of the validation suite (its tests live in `tests/`):
//!
//! - [`scd`](mod@scd): significant correct digits against a reference, the accuracy measure
//!   of the Bari test set, so that our numbers compare with published tables.
//! - [`order`]: fixed-step runs of a registered method and the least-squares slope of
//!   log(error) against log(h), the observed convergence order.
//! - [`problems`]: problems whose exact solution is known in closed form, so that an
//!   error can be measured against the truth rather than against another run.
//!
//! Everything here uses only the public API of `stickslip-solvers` (methods are
//! built by name through the registry), so a new method is validated by the same
//! code as the old ones.

pub mod order;
pub mod problems;
pub mod scd;

pub use order::{fitted_slope, fixed_step_run, observed_order, ConvergenceRun};
pub use scd::{max_relative_error, scd};
