//! Significant correct digits: the one definition lives in
//! [`stickslip_models::accuracy`] (used by the CLI, the studies and the benches as
//! well); re-exported here for the validation suite.

pub use stickslip_models::accuracy::{max_relative_error, scd};
