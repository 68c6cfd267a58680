//! The classic stiff test problems (Hairer & Wanner; the Bari test set).

/// Default absolute tolerance of the test-set problems as a multiple of rtol:
/// `atol = rtol * 1e-4`, the test set's usual choice for scd tables (Mazzia et al.,
/// "Test Set for IVP Solvers"; HIRES, VDPOL and OREGO), and for Prothero–Robinson,
/// whose solution `sin t` is of size one.
pub const ATOL_SCALE: f64 = 1e-4;

pub mod bruss;
pub mod hires;
pub mod orego;
pub mod pollution;
pub mod prothero_robinson;
pub mod rober;
pub mod vdpol;

use crate::catalog::{ModelInstance, Reference};
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec};
use stickslip_solvers::OdeProblem;

/// A parameterless test-set problem with a published reference at its published end
/// time: what `build` needs besides the problem itself.
pub(crate) struct Published {
    /// Catalog name.
    pub name: &'static str,
    /// Initial state.
    pub y0: &'static [f64],
    /// The end time the reference belongs to.
    pub t_end: f64,
    /// The reference state there.
    pub reference: &'static [f64],
    /// Where the reference comes from.
    pub source: &'static str,
}

impl Published {
    /// The only parameter, `t_end` (default: the published one).
    pub(crate) fn specs(&self, doc: &'static str) -> Vec<ParamSpec> {
        vec![ParamSpec::number("t_end", self.t_end, "", END_TIME, doc)]
    }

    /// Builds the instance at the chosen `t_end`; the reference is attached only at
    /// the published end time.
    pub(crate) fn build<P: OdeProblem + Send + Sync + 'static>(
        &self,
        set: &mut ParamSet,
        problem: P,
        state_names: Vec<String>,
    ) -> Result<ModelInstance, ModelError> {
        let t_end = set.number("t_end")?;
        Ok(ModelInstance {
            name: self.name,
            problem: crate::contact::smooth(problem),
            t0: 0.0,
            y0: self.y0.to_vec(),
            t_end,
            state_names,
            parameters: Vec::new(),
            reference: (t_end == self.t_end).then(|| Reference { y: self.reference.to_vec(), source: self.source }),
            sliding_velocity: None,
            atol_scale: vec![ATOL_SCALE; self.y0.len()],
        })
    }
}

/// Admissible end times of the test-set problems (dimensionless, as the test
/// set's): any positive time up to 1e20, which covers the published intervals
/// (up to ROBER's 1e11) with room, and keeps `t_end - t0` and the sample grid finite.
pub const END_TIME: crate::params::Range = crate::params::Range::above(0.0, 1e20);
