//! # stickslip-models
//!
//! The problems of stickslip, each implementing [`stickslip_solvers::OdeProblem`]:
//! the stiff test set ([`testset`]) and the surface-grinder table of the paper
//! ([`grinder`]). [`catalog`] builds any of them by its command-line name from
//! `key=value` settings, and [`run`] is the one way to integrate one with a
//! registered method (the CLI, the benches and the validation suite all use it).

pub mod accuracy;
pub mod belt;
pub mod catalog;
pub mod contact;
pub mod error;
pub mod grinder;
pub mod params;
pub mod run;
pub mod testset;

pub use catalog::{build_model, model_names, model_params, ModelInstance};
pub use contact::{ContactMode, DynModel};
pub use error::ModelError;
pub use params::{ParamSet, ParamSpec, ParamValue};
pub use run::{run_model, ModelRun, RunError};
