//! The one way to run a catalog model: build the registered method on the
//! model's problem, run the hybrid driver (every catalog model is a hybrid
//! system; smooth ones have no guards) to the model's end time, sample the dense
//! output, and report what happened. The CLI (`simulate`, `figures`,
//! `work-precision`, `critical-velocity`), the benches and the validation suite
//! all run models through [`run_model`], so a comparison between any two of
//! them is a comparison of the same computation.

use crate::catalog::{ModelInstance, Reference};
use crate::contact::ContactMode;
use crate::observe::{self, Observed, RunObserver};
use crate::params::ParamValue;
use std::time::Instant;
use stickslip_solvers::registry::{self, MethodInfo};
use stickslip_solvers::{HybridOptions, ModeSwitch, Options, SolverError, Stats, Stepper, Trajectory};
use thiserror::Error;

/// Why a run did not complete.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RunError {
    /// Refused before the first step: unknown method, a method that cannot take
    /// the model (an explicit method on a DAE), invalid options or initial state.
    #[error(transparent)]
    Setup(SolverError),
    /// The integration stopped at `t_reached`.
    #[error("{method} failed on {model}: {source}")]
    Solver {
        /// Model name.
        model: &'static str,
        /// Method name.
        method: &'static str,
        /// What went wrong (carries its own time where the error has one).
        source: SolverError,
        /// The time the stepper had reached.
        t_reached: f64,
    },
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct ModelRun {
    /// Model name.
    pub model: &'static str,
    /// The registered method that ran.
    pub method: &'static MethodInfo,
    /// The options it ran with (tolerances as used).
    pub options: Options,
    /// Every parameter value of the model.
    pub parameters: Vec<(String, ParamValue)>,
    /// One name per state component.
    pub state_names: Vec<String>,
    /// Initial time.
    pub t0: f64,
    /// End time.
    pub t_end: f64,
    /// The model's reference for its final state, when it has one at this end time.
    pub reference: Option<Reference>,
    /// The state component of the sliding velocity (stick–slip models).
    pub sliding_velocity: Option<usize>,
    /// Samples of the dense output at the requested times (and just after every
    /// switch when asked for).
    pub samples: Trajectory,
    /// The mode in force at each sample.
    pub sample_modes: Vec<ContactMode>,
    /// Every mode switch, in time order.
    pub switches: Vec<ModeSwitch<ContactMode>>,
    /// Evaluations of the guard functions.
    pub event_evals: usize,
    /// What was located on the dense output, independent of the samples: the
    /// sliding velocity's extrema, the states after switches, the energy account
    /// (the cycle summary and the classification of the motion read it).
    pub observed: Observed,
    /// The state at `t_end`.
    pub final_state: Vec<f64>,
    /// The method's work counters.
    pub stats: Stats,
    /// Wall time of building the stepper and integrating (s); the model build and
    /// any output formatting are not included.
    pub wall_s: f64,
}

impl ModelRun {
    /// Component `i` of every sample.
    #[must_use]
    pub fn component(&self, i: usize) -> Vec<f64> {
        (0..self.samples.len()).map(|k| self.samples.state(k)[i]).collect()
    }

    /// Index of the state called `name`.
    #[must_use]
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.state_names.iter().position(|n| n == name)
    }

    /// A number parameter by key.
    #[must_use]
    pub fn number(&self, key: &str) -> Option<f64> {
        self.parameters.iter().find(|(k, _)| k == key).and_then(|(_, v)| match v {
            ParamValue::Number(x) => Some(*x),
            ParamValue::Text(_) => None,
        })
    }

    /// Number of switches into stick (`"stick"`) or out of it (`"slip"`).
    #[must_use]
    pub fn count_kind(&self, kind: &str) -> usize {
        self.switches.iter().filter(|s| ContactMode::switch_kind(s.from, s.to) == kind).count()
    }

    /// Accuracy of the final state against the model's reference, if it has one:
    /// `(max relative error, scd)` ([`crate::accuracy`]).
    #[must_use]
    pub fn accuracy(&self) -> Option<(f64, f64)> {
        self.reference.as_ref().map(|r| {
            let e = crate::accuracy::max_relative_error(&self.final_state, &r.y);
            (e, -e.log10())
        })
    }
}

/// The registered method `name`, checked against a model that is a DAE (`is_dae`):
/// explicit methods cannot take a singular mass matrix.
///
/// # Errors
/// [`RunError::Setup`]: an unknown name, or an explicit method on a DAE.
pub fn method_for(name: &str, model: &str, is_dae: bool) -> Result<&'static MethodInfo, RunError> {
    let info = registry::method_info(name).map_err(RunError::Setup)?;
    if is_dae && !info.dae {
        return Err(RunError::Setup(SolverError::InvalidProblem(format!(
            "method '{}' cannot solve '{model}': it is a DAE (singular mass matrix) and the method is not DAE capable",
            info.name
        ))));
    }
    Ok(info)
}

/// Runs `method` on the model instance `inst` from its `t0` to its `t_end` with
/// `opts`, sampling the dense output at `sample_times` (those outside the interval
/// are skipped) and, if `sample_switches`, just after every switch. A model of
/// several contacts keeps neither samples at switches nor the states after them
/// (`ModelRun::switch_states` is empty): it records the switches' times, contacts
/// and modes only, so that memory stays linear in its size.
///
/// # Errors
/// [`RunError::Setup`] before the first step (unknown method, explicit method on a
/// DAE, invalid options or initial state), [`RunError::Solver`] with the time
/// reached when the integration stops.
pub fn run_model(
    inst: ModelInstance,
    method: &str,
    opts: Options,
    sample_times: &[f64],
    sample_switches: bool,
) -> Result<ModelRun, RunError> {
    let observer = RunObserver::new(&*inst.problem, &[], &[]).map_err(RunError::Setup)?;
    run_model_observed(inst, method, opts, sample_times, sample_switches, observer)
}

/// [`run_model`] with the run observer `observer` (made for `inst.problem`; e.g.
/// `crate::motion::observer` for a classification window).
///
/// # Errors
/// As [`run_model`].
pub fn run_model_observed(
    inst: ModelInstance,
    method: &str,
    opts: Options,
    sample_times: &[f64],
    sample_switches: bool,
    observer: RunObserver,
) -> Result<ModelRun, RunError> {
    let is_dae = inst.problem.algebraic_components().iter().any(|&a| a);
    let info = method_for(method, inst.name, is_dae)?;
    let one_contact = inst.problem.contact_count() == 1;
    opts.validate_for_state(&inst.y0).map_err(RunError::Setup)?;
    let (t0, t_end) = (inst.t0, inst.t_end);
    let start = Instant::now();
    let mut stepper = registry::build(info.name, inst.problem, t0, &inst.y0, opts.clone()).map_err(RunError::Setup)?;
    // A model of many contacts (the chain) switches thousands of times: a whole state
    // per switch, in the samples or the switch records, would make memory grow with
    // size times events, so such runs keep only the switch times and modes.
    let hopts = HybridOptions {
        sample_switches: sample_switches && one_contact,
        switch_states: one_contact,
        ..HybridOptions::default()
    };
    let res = observe::run(&mut stepper, t_end, sample_times, &hopts, observer);
    let wall_s = start.elapsed().as_secs_f64();
    let (hr, observed) =
        res.map_err(|source| RunError::Solver { model: inst.name, method: info.name, source, t_reached: stepper.t() })?;
    Ok(ModelRun {
        model: inst.name,
        method: info,
        options: opts,
        parameters: inst.parameters,
        state_names: inst.state_names,
        t0,
        t_end,
        reference: inst.reference,
        sliding_velocity: inst.sliding_velocity,
        samples: hr.samples,
        sample_modes: hr.sample_modes,
        switches: hr.switches,
        event_evals: hr.event_evals,
        observed,
        final_state: stepper.y().to_vec(),
        stats: *stepper.stats(),
        wall_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;

    /// HIRES through the one run path at its default tolerance rule: the final
    /// state is the stepper's, the accuracy is measured against the published
    /// reference (Bari test set), and the recorded options are the ones used.
    #[test]
    fn hires_runs_through_the_one_path() {
        let inst = build_model("hires", &[]).unwrap();
        let opts = inst.default_options(1e-8);
        let run = run_model(inst, "rodas5p", opts.clone(), &[], false).unwrap();
        assert_eq!(run.options, opts);
        let (_, scd) = run.accuracy().unwrap();
        // rodas5p at rtol 1e-8 gets about 8 digits on HIRES (docs/methods.md).
        assert!(scd > 7.0, "scd {scd}");
        assert!(run.stats.steps > 0 && run.switches.is_empty());
    }

    /// A silent observer (the timed runs of `work-precision`) changes nothing of the
    /// integration: the grinder in phase I takes the same steps and switches at the same
    /// times as with the summary observer, and records no extrema and no energy.
    #[test]
    fn a_silent_observer_leaves_the_run_as_it_is() {
        let inst = build_model("grinder", &[]).unwrap();
        let opts = inst.default_options(1e-6);
        let observed = run_model(inst, "rodas5p", opts.clone(), &[], false).unwrap();
        let inst = build_model("grinder", &[]).unwrap();
        let silent = run_model_observed(inst, "rodas5p", opts, &[], false, RunObserver::silent()).unwrap();
        assert_eq!(silent.stats, observed.stats);
        assert_eq!(silent.switches, observed.switches);
        assert_eq!(silent.final_state, observed.final_state);
        assert!(!observed.observed.maxima.t.is_empty() && observed.observed.energy.is_some());
        assert!(silent.observed.maxima.t.is_empty() && silent.observed.energy.is_none());
    }

    /// Bad input is refused before any step, as a setup error.
    #[test]
    fn setup_errors() {
        let inst = build_model("rober-dae", &[]).unwrap();
        let opts = inst.default_options(1e-6);
        assert!(matches!(run_model(inst, "dopri5", opts, &[], false), Err(RunError::Setup(_))));
        let inst = build_model("hires", &[]).unwrap();
        assert!(matches!(run_model(inst, "no-such-method", Options::default(), &[], false), Err(RunError::Setup(_))));
        let inst = build_model("hires", &[]).unwrap();
        let bad = Options::new(-1.0, 1e-8);
        assert!(matches!(run_model(inst, "rodas4", bad, &[], false), Err(RunError::Setup(_))));
    }
}
