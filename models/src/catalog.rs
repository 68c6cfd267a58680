//! Models by command-line name: the one place that lists them.

use crate::contact::DynModel;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, ParamValue};
use crate::testset;
use stickslip_solvers::{Atol, Options};

/// A model ready to integrate: the problem, its initial value and interval, and
/// the record of every parameter value used.
pub struct ModelInstance {
    /// Command-line name.
    pub name: &'static str,
    /// The problem, as a hybrid system (smooth models have one mode and no guards).
    pub problem: DynModel,
    /// Initial time.
    pub t0: f64,
    /// Initial state (consistent for DAEs).
    pub y0: Vec<f64>,
    /// Default end time (the published one for test-set problems).
    pub t_end: f64,
    /// One name per state component (`x1`, `v1`, ...).
    pub state_names: Vec<String>,
    /// Every parameter value used, in reading order; filled by [`build_model`] from
    /// the parameter set (model builders leave it empty).
    pub parameters: Vec<(String, ParamValue)>,
    /// A published or closed-form reference for the state at the default `t_end`.
    pub reference: Option<Reference>,
    /// For stick–slip models, the state component of the sliding body's velocity
    /// (summarised per cycle); `None` for models without friction contact.
    pub sliding_velocity: Option<usize>,
    /// The model's default absolute tolerance per component, as a multiple of
    /// rtol: `atol_i = rtol * atol_scale[i]` ([`ModelInstance::default_atol`]).
    /// The one rule every consumer uses (the CLI when `--atol` is not given, the
    /// studies, the benches and the validation suite).
    pub atol_scale: Vec<f64>,
}

impl ModelInstance {
    /// The model's default absolute tolerance at `rtol`: a scalar when every
    /// component has the same scale, one value per component otherwise.
    #[must_use]
    pub fn default_atol(&self, rtol: f64) -> Atol {
        match self.atol_scale.split_first() {
            Some((&first, rest)) if rest.iter().all(|&s| s == first) => Atol::Scalar(rtol * first),
            _ => Atol::Vector(self.atol_scale.iter().map(|s| rtol * s).collect()),
        }
    }

    /// Options at `rtol` with the model's default absolute tolerance.
    #[must_use]
    pub fn default_options(&self, rtol: f64) -> Options {
        Options { rtol, atol: self.default_atol(rtol), ..Options::default() }
    }
}

/// A reference solution value and where it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The state at `t_end`.
    pub y: Vec<f64>,
    /// Its source (paper, test set, closed form).
    pub source: &'static str,
}

impl std::fmt::Debug for ModelInstance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelInstance").field("name", &self.name).field("t_end", &self.t_end).finish_non_exhaustive()
    }
}

/// What each model module provides.
struct Entry {
    name: &'static str,
    summary: &'static str,
    specs: fn() -> Vec<ParamSpec>,
    build: fn(&mut ParamSet) -> Result<ModelInstance, ModelError>,
}

const MODELS: &[Entry] = &[
    Entry { name: "belt", summary: crate::belt::SUMMARY, specs: crate::belt::specs, build: crate::belt::build },
    Entry { name: "bk-chain", summary: crate::chain::SUMMARY, specs: crate::chain::specs, build: crate::chain::build },
    Entry {
        name: "grinder",
        summary: crate::grinder::SUMMARY,
        specs: crate::grinder::specs,
        build: crate::grinder::build,
    },
    Entry {
        name: "rober",
        summary: testset::rober::SUMMARY,
        specs: testset::rober::specs,
        build: testset::rober::build,
    },
    Entry {
        name: "rober-dae",
        summary: testset::rober::DAE_SUMMARY,
        specs: testset::rober::specs,
        build: testset::rober::build_dae,
    },
    Entry {
        name: "hires",
        summary: testset::hires::SUMMARY,
        specs: testset::hires::specs,
        build: testset::hires::build,
    },
    Entry {
        name: "vdpol",
        summary: testset::vdpol::SUMMARY,
        specs: testset::vdpol::specs,
        build: testset::vdpol::build,
    },
    Entry {
        name: "orego",
        summary: testset::orego::SUMMARY,
        specs: testset::orego::specs,
        build: testset::orego::build,
    },
    Entry {
        name: "pollution",
        summary: testset::pollution::SUMMARY,
        specs: testset::pollution::specs,
        build: testset::pollution::build,
    },
    Entry {
        name: "bruss",
        summary: testset::bruss::SUMMARY,
        specs: testset::bruss::specs,
        build: testset::bruss::build,
    },
    Entry {
        name: "prothero-robinson",
        summary: testset::prothero_robinson::SUMMARY,
        specs: testset::prothero_robinson::specs,
        build: testset::prothero_robinson::build,
    },
];

/// Names and one-line summaries of every model.
#[must_use]
pub fn model_names() -> Vec<(&'static str, &'static str)> {
    MODELS.iter().map(|e| (e.name, e.summary)).collect()
}

fn find(name: &str) -> Result<&'static Entry, ModelError> {
    MODELS.iter().find(|e| e.name == name).ok_or_else(|| ModelError::UnknownModel {
        name: name.to_string(),
        known: MODELS.iter().map(|e| e.name).collect::<Vec<_>>().join(", "),
    })
}

/// The parameters of model `name`, with defaults and units.
///
/// # Errors
/// [`ModelError::UnknownModel`].
pub fn model_params(name: &str) -> Result<Vec<ParamSpec>, ModelError> {
    Ok((find(name)?.specs)())
}

/// Builds model `name` with `key=value` settings (unknown keys and bad values are errors).
///
/// # Errors
/// Unknown model or key, or an invalid value.
pub fn build_model(name: &str, settings: &[(String, String)]) -> Result<ModelInstance, ModelError> {
    let entry = find(name)?;
    let mut set = ParamSet::new(entry.name, (entry.specs)(), settings)?;
    let mut inst = (entry.build)(&mut set)?;
    inst.parameters = set.used().to_vec();
    Ok(inst)
}
