//! # stickslip-benches
//!
//! Criterion benchmarks of the stickslip solvers (`cargo bench`).
//! `benches/work_precision.rs` times full integrations of every problem of the
//! comparison (ROBER, HIRES, VDPOL, OREGO, the grinder in phase I with exact
//! stick–slip and in phase II as a DAE, the belt) with every registered method at
//! four tolerances, and prints the accuracy reached (significant correct digits
//! against the published reference, or against a tight-tolerance run for the grinder
//! and the belt) beside each configuration, so that speed is never read without
//! accuracy. `benches/kernels.rs` times the pieces: one Rosenbrock step, the LU of
//! the grinder's iteration matrix, one event location.
//!
//! This library holds the small helpers the benchmarks share.

pub mod peers;

use stickslip_models::{build_model, run_model, ModelInstance, RunError};
use stickslip_solvers::{registry, Stats};

pub use stickslip_models::accuracy::scd;

/// Names of the registered methods of `family` (e.g. `"rosenbrock"`), in registry order.
#[must_use]
pub fn methods_of_family(family: &str) -> Vec<&'static str> {
    registry::methods().filter(|m| m.family == family).map(|m| m.name).collect()
}

/// A benchmark problem: a catalog model with settings, and a short label.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Label in benchmark ids.
    pub label: &'static str,
    /// Catalog model name.
    pub model: &'static str,
    /// `key=value` settings.
    pub settings: &'static [(&'static str, &'static str)],
    /// Whether explicit methods are worth timing on it (non-stiff only).
    pub explicit_ok: bool,
}

/// The problems of the comparison.
pub const CASES: &[Case] = &[
    Case { label: "rober", model: "rober", settings: &[], explicit_ok: false },
    Case { label: "hires", model: "hires", settings: &[], explicit_ok: false },
    Case { label: "vdpol", model: "vdpol", settings: &[], explicit_ok: false },
    Case { label: "orego", model: "orego", settings: &[], explicit_ok: false },
    Case { label: "pollution", model: "pollution", settings: &[], explicit_ok: false },
    Case { label: "grinder-phase1", model: "grinder", settings: &[("phase", "1")], explicit_ok: false },
    Case {
        label: "grinder-phase2-dae",
        model: "grinder",
        settings: &[("phase", "2"), ("formulation", "dae")],
        explicit_ok: false,
    },
    Case { label: "belt", model: "belt", settings: &[("friction", "falling")], explicit_ok: true },
];

/// Builds `model` with `settings`.
///
/// # Panics
/// If the model is not in the catalog or a setting is refused (benchmarks name only
/// valid catalog configurations).
#[must_use]
pub fn model_with(name: &str, settings: &[(&str, &str)]) -> ModelInstance {
    let owned: Vec<(String, String)> = settings.iter().map(|(k, v)| ((*k).to_string(), (*v).to_string())).collect();
    build_model(name, &owned).unwrap_or_else(|e| panic!("model '{name}': {e}"))
}

/// Builds `model` with its default parameters.
///
/// # Panics
/// As [`model_with`].
#[must_use]
pub fn model(name: &str) -> ModelInstance {
    model_with(name, &[])
}

/// Integrates a freshly built model with `method` from its `t0` to its default
/// `t_end` at `rtol` with the model's own atol rule, through the one run path of
/// the CLI and the validation suite ([`run_model`]); returns the final state and
/// the work counters.
///
/// # Errors
/// The run's error.
pub fn run(inst: ModelInstance, method: &str, rtol: f64) -> Result<(Vec<f64>, Stats), RunError> {
    let opts = inst.default_options(rtol);
    let r = run_model(inst, method, opts, &[], false)?;
    Ok((r.final_state, r.stats))
}

/// The reference final state of a case: the published one where the model has it,
/// otherwise a `rodas5p` run at rtol 1e-12 (documented as such in the output).
///
/// # Errors
/// The reference run's failure.
pub fn reference(case: &Case) -> Result<(Vec<f64>, &'static str), RunError> {
    let inst = model_with(case.model, case.settings);
    if let Some(r) = &inst.reference {
        return Ok((r.y.clone(), "published"));
    }
    run(inst, "rodas5p", 1e-12).map(|(y, _)| (y, "rodas5p at rtol 1e-12"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock_methods_are_registered() {
        assert!(methods_of_family("rosenbrock").contains(&"ros3p"));
    }

    #[test]
    fn every_case_builds() {
        for case in CASES {
            let inst = model_with(case.model, case.settings);
            assert!(inst.t_end > inst.t0, "{}", case.label);
        }
    }
}
