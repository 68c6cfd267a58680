//! # stickslip-models
//!
//! The problems of stickslip, each implementing [`stickslip_solvers::OdeProblem`]:
//! the stiff test set ([`testset`]), the block-on-belt oscillator ([`belt`]) and the
//! surface-grinder table of the paper ([`grinder`]). [`catalog`] builds any of them
//! by its command-line name from `key=value` settings, and [`run`] is the one way to
//! integrate one with a registered method (the CLI, the benches and the validation
//! suite all use it).
//!
//! The block on a belt with Coulomb friction, run with exact stick/slip switching,
//! against its closed-form period:
//!
//! ```
//! use stickslip_models::{build_model, run_model, ContactMode};
//!
//! // Defaults: m = 1 kg, k = 100 N/m, no damping, fs = 2 N, fk = 1 N, belt at 0.05 m/s.
//! let belt = build_model("belt", &[("t_end".into(), "4".into())]).unwrap();
//! let opts = belt.default_options(1e-9); // the model's own atol rule
//! let run = run_model(belt, "rodas5p", opts, &[], false).unwrap();
//! let sticks: Vec<f64> = run.switches.iter().filter(|s| s.to == ContactMode::Stick).map(|s| s.t).collect();
//!
//! // Closed form of the stick-slip cycle: stick for 2A/vdr, slip for (2 pi - 2 phi)/omega,
//! // with A = (fs - fk)/k, omega = sqrt(k/m), phi = atan2(A omega, vdr) (docs/model.md).
//! let (a, omega, vdr) = ((2.0 - 1.0) / 100.0, 10.0_f64, 0.05);
//! let period = 2.0 * a / vdr + (2.0 * std::f64::consts::PI - 2.0 * (a * omega).atan2(vdr)) / omega;
//! assert!((sticks[2] - sticks[1] - period).abs() < 1e-7);
//! ```

pub mod accuracy;
pub mod belt;
pub mod catalog;
pub mod chain;
pub mod contact;
pub mod energy;
pub mod error;
pub mod grinder;
pub mod motion;
pub mod observe;
pub mod orbits;
pub mod params;
pub mod run;
pub mod testset;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctest;

pub use catalog::{build_model, model_names, model_params, ModelInstance};
pub use contact::{ContactMode, DynModel, Model, SlidingBody};
pub use error::ModelError;
pub use params::{ParamSet, ParamSpec, ParamValue};
pub use run::{run_model, run_model_observed, ModelRun, RunError};
