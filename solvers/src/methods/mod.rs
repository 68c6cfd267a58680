//! The integration methods. [`registry`] is the one place that lists them by name.

pub mod bdf;
#[cfg(feature = "diffsol")]
pub mod diffsol;
pub mod erk;
pub mod info;
pub mod radau5;
pub mod registry;
pub mod rosenbrock;
