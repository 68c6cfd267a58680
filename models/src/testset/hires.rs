//! HIRES: the "High Irradiance RESponse" of plant photomorphogenesis (Schäfer 1975),
//! eight stiff kinetic equations, as in the Test Set for IVP Solvers (Bari, release 2.3):
//!
//! ```text
//! y1' = -1.71 y1 + 0.43 y2 + 8.32 y3 + 0.0007
//! y2' =  1.71 y1 - 8.75 y2
//! y3' = -10.03 y3 + 0.43 y4 + 0.035 y5
//! y4' =  8.32 y2 + 1.71 y3 - 1.12 y4
//! y5' = -1.745 y5 + 0.43 y6 + 0.43 y7
//! y6' = -280 y6 y8 + 0.69 y4 + 1.71 y5 - 0.43 y6 + 0.69 y7
//! y7' =  280 y6 y8 - 1.81 y7
//! y8' = -280 y6 y8 + 1.81 y7
//! ```
//! `y(0) = (1, 0, 0, 0, 0, 0, 0, 0.0057)`, `t_end = 321.8122`.

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec};
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str = "HIRES plant photomorphogenesis kinetics (8 species, stiff ODE), t_end = 321.8122";

/// Published end time.
pub const T_END: f64 = 321.8122;
/// Initial state.
pub const Y0: [f64; 8] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057];
/// Published reference `y(321.8122)` (Test Set for IVP Solvers, release 2.3).
pub const REFERENCE: [f64; 8] = [
    0.7371312573325668e-3,
    0.1442485726316185e-3,
    0.5888729740967575e-4,
    0.1175651343283149e-2,
    0.2386356198831331e-2,
    0.6238968252742796e-2,
    0.2849998395185769e-2,
    0.2850001604814231e-2,
];
const SOURCE: &str =
    "Test Set for IVP Solvers (Mazzia, Magherini, Iavernaro; Bari), release 2.3: HIRES at t = 321.8122";

/// The HIRES ODE (no parameters: the rate constants are those of the test set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Hires;

impl OdeProblem for Hires {
    fn dim(&self) -> usize {
        8
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let r = 280.0 * y[5] * y[7];
        dy[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
        dy[1] = 1.71 * y[0] - 8.75 * y[1];
        dy[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
        dy[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
        dy[4] = -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6];
        dy[5] = -r + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
        dy[6] = r - 1.81 * y[6];
        dy[7] = -r + 1.81 * y[6];
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        // Only the non-zero entries; the caller zeroes `jac`.
        jac[(0, 0)] = -1.71;
        jac[(0, 1)] = 0.43;
        jac[(0, 2)] = 8.32;
        jac[(1, 0)] = 1.71;
        jac[(1, 1)] = -8.75;
        jac[(2, 2)] = -10.03;
        jac[(2, 3)] = 0.43;
        jac[(2, 4)] = 0.035;
        jac[(3, 1)] = 8.32;
        jac[(3, 2)] = 1.71;
        jac[(3, 3)] = -1.12;
        jac[(4, 4)] = -1.745;
        jac[(4, 5)] = 0.43;
        jac[(4, 6)] = 0.43;
        jac[(5, 3)] = 0.69;
        jac[(5, 4)] = 1.71;
        jac[(5, 5)] = -0.43 - 280.0 * y[7];
        jac[(5, 6)] = 0.69;
        jac[(5, 7)] = -280.0 * y[5];
        jac[(6, 5)] = 280.0 * y[7];
        jac[(6, 6)] = -1.81;
        jac[(6, 7)] = 280.0 * y[5];
        jac[(7, 5)] = -280.0 * y[7];
        jac[(7, 6)] = 1.81;
        jac[(7, 7)] = -280.0 * y[5];
        true
    }

    /// Concentrations: non-negative.
    fn nonnegative_components(&self) -> Vec<bool> {
        vec![true; self.dim()]
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// The published problem: initial state, end time and reference.
const PUBLISHED: super::Published =
    super::Published { name: "hires", y0: &Y0, t_end: T_END, reference: &REFERENCE, source: SOURCE };

/// Parameters: only `t_end`.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    PUBLISHED.specs("end time (published: 321.8122; the reference applies only there)")
}

/// Builds HIRES; the published reference is attached only at the published `t_end`.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite or non-positive `t_end`.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    PUBLISHED.build(set, Hires, (1..=8).map(|i| format!("y{i}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;
    use crate::params::ParamValue;
    use crate::testset::rober::test_support::{assert_jacobian_matches_fd, settings};

    #[test]
    fn rhs_at_initial_state() {
        // Hand-computed at y0: y1' = -1.71 + 0.0007 = -1.7093, y2' = 1.71, all
        // others vanish (y3..y7 = 0, and y6 y8 = 0).
        let mut dy = [f64::NAN; 8];
        Hires.rhs(0.0, &Y0, &mut dy);
        approx::assert_relative_eq!(dy[0], -1.7093, max_relative = 1e-15);
        assert_eq!(dy[1], 1.71);
        assert_eq!(&dy[2..], &[0.0; 6]);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        assert_jacobian_matches_fd(&Hires, 0.0, &[0.5, 0.1, 0.02, 0.3, 0.04, 0.2, 0.003, 0.004]);
        assert_jacobian_matches_fd(&Hires, 0.0, &REFERENCE);
        assert_jacobian_matches_fd(&Hires, 0.0, &Y0);
    }

    #[test]
    fn catalog_builds_with_published_reference() {
        let inst = build_model("hires", &[]).unwrap();
        assert_eq!(inst.name, "hires");
        assert_eq!(inst.problem.dim(), 8);
        assert!(inst.problem.is_autonomous());
        assert_eq!((inst.t0, inst.t_end), (0.0, 321.8122));
        assert_eq!(inst.y0, Y0.to_vec());
        assert_eq!(inst.state_names.len(), 8);
        assert_eq!(inst.state_names[7], "y8");
        assert_eq!(inst.parameters, vec![("t_end".to_string(), ParamValue::Number(321.8122))]);
        assert_eq!(inst.reference.unwrap().y, REFERENCE.to_vec());
        // The conservation y7 + y8 = 0.0057 holds for the reference.
        assert!((REFERENCE[6] + REFERENCE[7] - 0.0057).abs() < 1e-17);
    }

    #[test]
    fn changed_t_end_drops_reference() {
        let inst = build_model("hires", &settings(&[("t_end", "5")])).unwrap();
        assert_eq!(inst.t_end, 5.0);
        assert!(inst.reference.is_none());
    }

    #[test]
    fn refuses_bad_values() {
        for v in ["0", "-1", "nan", "inf", "late"] {
            let err = build_model("hires", &settings(&[("t_end", v)])).unwrap_err();
            assert!(matches!(err, ModelError::InvalidValue { .. }), "t_end={v}: {err}");
        }
    }
}
