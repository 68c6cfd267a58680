//! OREGO: the Oregonator, Field and Noyes' model of the Belousov–Zhabotinsky
//! reaction, as in the Test Set for IVP Solvers (Bari, release 2.3) and Hairer &
//! Wanner, *Solving ODEs II*:
//!
//! ```text
//! y1' = 77.27 (y2 + y1 (1 - 8.375e-6 y1 - y2))
//! y2' = (y3 - (1 + y1) y2) / 77.27
//! y3' = 0.161 (y1 - y3)
//! ```
//! `y(0) = (1, 2, 3)`, `t_end = 360`: a stiff relaxation oscillation.
//!
//! The reference `y(360)` was computed for this project by
//! `validation/reference/orego_reference.py`, independently of stickslip's solvers:
//! a Radau IIA collocation method written from its definition, run in 40-digit
//! decimal arithmetic with 5 and 7 stages (orders 9 and 13) at local tolerances
//! 1e-20 to 1e-28. The runs agree to 19–24 significant digits (the two tightest
//! to 23), so the values below, the nearest doubles, are correct to rounding.
//! scipy's Radau (rtol 1e-13), LSODA and BDF agree with them to 13.8, 10.2 and
//! 9.2 digits. The value published with the Bari test set,
//! `(0.1000814870318523e1, 0.1228178521549917e4, 0.1320554942846706e3)`
//! (reproduced e.g. in deTestSet's `examples/orego.R`), agrees to 12.8 digits:
//! it was computed in double precision and is not used here.

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec};
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str = "Oregonator (Belousov-Zhabotinsky reaction, stiff relaxation oscillation), t_end = 360";

/// Published end time.
pub const T_END: f64 = 360.0;
/// Initial state.
pub const Y0: [f64; 3] = [1.0, 2.0, 3.0];
/// Reference `y(360)`, to 25 significant digits (trusted to about 22):
/// `1.000814870318522716281642`, `1228.178521549887983718017`,
/// `132.0554942846508287742233`; stored as the nearest doubles.
pub const REFERENCE: [f64; 3] = [1.0008148703185227, 1228.178521549888, 132.05549428465082];
const SOURCE: &str = "computed for stickslip by validation/reference/orego_reference.py: Radau IIA with 5 and 7 \
     stages (orders 9, 13) in 40-digit decimal arithmetic, local tolerances 1e-20..1e-28; the runs agree to \
     about 22 significant digits (scipy Radau at rtol 1e-13 agrees to 13.8, the Bari test-set value to 12.8)";

const S: f64 = 77.27;
const Q: f64 = 8.375e-6;
const W: f64 = 0.161;

/// The Oregonator ODE (no parameters: the constants are those of the test set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Orego;

impl OdeProblem for Orego {
    fn dim(&self) -> usize {
        3
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        dy[0] = S * (y2 + y1 * (1.0 - Q * y1 - y2));
        dy[1] = (y3 - (1.0 + y1) * y2) / S;
        dy[2] = W * (y1 - y3);
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        let (y1, y2) = (y[0], y[1]);
        jac[(0, 0)] = S * (1.0 - 2.0 * Q * y1 - y2);
        jac[(0, 1)] = S * (1.0 - y1);
        jac[(0, 2)] = 0.0;
        jac[(1, 0)] = -y2 / S;
        jac[(1, 1)] = -(1.0 + y1) / S;
        jac[(1, 2)] = 1.0 / S;
        jac[(2, 0)] = W;
        jac[(2, 1)] = 0.0;
        jac[(2, 2)] = -W;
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
    super::Published { name: "orego", y0: &Y0, t_end: T_END, reference: &REFERENCE, source: SOURCE };

/// Parameters: only `t_end`.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    PUBLISHED.specs("end time (published: 360; the reference applies only there)")
}

/// Builds OREGO; the published reference is attached only at the published `t_end`.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite or non-positive `t_end`.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    PUBLISHED.build(set, Orego, (1..=3).map(|i| format!("y{i}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;
    use crate::params::ParamValue;
    use crate::testset::rober::test_support::{assert_jacobian_matches_fd, settings};

    #[test]
    fn rhs_at_initial_state() {
        // Hand-computed at (1, 2, 3):
        // y1' = 77.27 (2 + (1 - 8.375e-6 - 2)) = 77.27 (1 - 8.375e-6) = 77.26935286375,
        // y2' = (3 - 2 * 2) / 77.27 = -1 / 77.27,  y3' = 0.161 (1 - 3) = -0.322.
        let mut dy = [f64::NAN; 3];
        Orego.rhs(0.0, &Y0, &mut dy);
        approx::assert_relative_eq!(dy[0], 77.26935286375, max_relative = 1e-14);
        approx::assert_relative_eq!(dy[1], -1.0 / 77.27, max_relative = 1e-15);
        approx::assert_relative_eq!(dy[2], -0.322, max_relative = 1e-15);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        assert_jacobian_matches_fd(&Orego, 0.0, &Y0);
        assert_jacobian_matches_fd(&Orego, 0.0, &REFERENCE);
        assert_jacobian_matches_fd(&Orego, 0.0, &[9.0e4, 1.5e-3, 2.0e4]);
    }

    #[test]
    fn catalog_builds_with_computed_reference() {
        let inst = build_model("orego", &[]).unwrap();
        assert_eq!(inst.name, "orego");
        assert_eq!(inst.problem.dim(), 3);
        assert!(inst.problem.is_autonomous());
        assert_eq!((inst.t0, inst.t_end), (0.0, 360.0));
        assert_eq!(inst.y0, vec![1.0, 2.0, 3.0]);
        assert_eq!(inst.parameters, vec![("t_end".to_string(), ParamValue::Number(360.0))]);
        let r = inst.reference.unwrap();
        assert!(r.source.contains("orego_reference.py"));
        // The expected values are the 25-digit results of the 40-digit Radau IIA
        // runs of validation/reference/orego_reference.py (7 stages, local
        // tolerance 1e-28), rounded to double; they must also lie within 1e-12
        // (relative) of the independently published Bari test-set value, which
        // agrees to 12.8 digits.
        let expected = [1.000814870318522716281642, 1228.178521549887983718017, 132.0554942846508287742233];
        let published = [0.1000814870318523e1, 0.1228178521549917e4, 0.1320554942846706e3];
        for i in 0..3 {
            assert_eq!(r.y[i], expected[i]);
            approx::assert_relative_eq!(r.y[i], published[i], max_relative = 1e-12);
        }
    }

    #[test]
    fn changed_t_end_drops_reference() {
        let inst = build_model("orego", &settings(&[("t_end", "30")])).unwrap();
        assert_eq!(inst.t_end, 30.0);
        assert!(inst.reference.is_none());
    }

    #[test]
    fn refuses_bad_values() {
        for v in ["0", "-360", "nan", "inf", ""] {
            let err = build_model("orego", &settings(&[("t_end", v)])).unwrap_err();
            assert!(matches!(err, ModelError::InvalidValue { .. }), "t_end={v}: {err}");
        }
    }
}
