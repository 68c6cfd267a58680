//! VDPOL: the Van der Pol oscillator in the scaled form of the Test Set for IVP
//! Solvers (Bari, release 2.3), with time in units of `mu` and `eps = 1 / mu^2`:
//!
//! ```text
//! y1' = y2
//! y2' = ((1 - y1^2) y2 - y1) / eps
//! ```
//! `eps = 1e-6`, `y(0) = (2, 0)`, `t_end = 2`. Very stiff on the slow branches,
//! with fast jumps between them.

use crate::catalog::{ModelInstance, Reference};
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, Range};
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str = "Van der Pol oscillator, scaled form, eps = 1e-6 (stiff relaxation oscillation), t_end = 2";

/// Published stiffness parameter.
pub const EPS: f64 = 1e-6;
/// Published end time.
pub const T_END: f64 = 2.0;
/// Initial state.
pub const Y0: [f64; 2] = [2.0, 0.0];
/// Published reference `y(2)` for `eps = 1e-6` (Test Set for IVP Solvers, release 2.3).
pub const REFERENCE: [f64; 2] = [0.1706167732170483e1, -0.8928097010247975];
const SOURCE: &str =
    "Test Set for IVP Solvers (Mazzia, Magherini, Iavernaro; Bari), release 2.3: VDPOL, eps = 1e-6, at t = 2";

/// The scaled Van der Pol ODE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vdpol {
    /// `eps = 1 / mu^2 > 0`.
    pub eps: f64,
}

impl Default for Vdpol {
    fn default() -> Self {
        Self { eps: EPS }
    }
}

impl OdeProblem for Vdpol {
    fn dim(&self) -> usize {
        2
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (y1, y2) = (y[0], y[1]);
        dy[0] = y2;
        dy[1] = ((1.0 - y1 * y1) * y2 - y1) / self.eps;
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        let (y1, y2) = (y[0], y[1]);
        jac[(0, 0)] = 0.0;
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = (-2.0 * y1 * y2 - 1.0) / self.eps;
        jac[(1, 1)] = (1.0 - y1 * y1) / self.eps;
        true
    }

    fn is_autonomous(&self) -> bool {
        true
    }
}

/// Parameters: `eps` and `t_end`.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    vec![
        // eps = 1/mu^2 down to 1e-12 (mu = 1e6, a thousand times the published
        // mu = 1e3): a stiffness ratio 1/eps against the O(1) slow time scale
        // three decades below 1/epsilon of double precision (4.5e15).
        ParamSpec::number(
            "eps",
            EPS,
            "",
            Range::closed(1e-12, 1e6),
            "stiffness parameter eps = 1/mu^2 (published: 1e-6; the reference applies only there)",
        ),
        ParamSpec::number(
            "t_end",
            T_END,
            "",
            super::END_TIME,
            "end time (published: 2; the reference applies only there)",
        ),
    ]
}

/// Builds VDPOL; the published reference is attached only for `eps = 1e-6` and `t_end = 2`.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite value, `eps <= 0` or `t_end <= 0`.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let eps = set.number("eps")?;
    let t_end = set.number("t_end")?;
    Ok(ModelInstance {
        name: "vdpol",
        problem: crate::contact::smooth(Vdpol { eps }),
        t0: 0.0,
        y0: Y0.to_vec(),
        t_end,
        state_names: vec!["y1".to_string(), "y2".to_string()],
        parameters: Vec::new(),
        reference: (eps == EPS && t_end == T_END).then(|| Reference { y: REFERENCE.to_vec(), source: SOURCE }),
        sliding_velocity: None,
        atol_scale: vec![super::ATOL_SCALE; 2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;
    use crate::params::ParamValue;
    use crate::testset::rober::test_support::{assert_jacobian_matches_fd, settings};

    #[test]
    fn rhs_at_initial_state() {
        // Hand-computed at (2, 0): y1' = 0, y2' = ((1 - 4) 0 - 2) / 1e-6 = -2e6.
        let mut dy = [f64::NAN; 2];
        Vdpol::default().rhs(0.0, &Y0, &mut dy);
        assert_eq!(dy[0], 0.0);
        approx::assert_relative_eq!(dy[1], -2e6, max_relative = 1e-15);
        // At (0.5, -1) with eps = 0.1: ((1 - 0.25)(-1) - 0.5) / 0.1 = -12.5.
        Vdpol { eps: 0.1 }.rhs(0.0, &[0.5, -1.0], &mut dy);
        assert_eq!(dy[0], -1.0);
        approx::assert_relative_eq!(dy[1], -12.5, max_relative = 1e-15);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        assert_jacobian_matches_fd(&Vdpol::default(), 0.0, &[1.7, -0.9]);
        assert_jacobian_matches_fd(&Vdpol::default(), 0.0, &[-0.3, 2.5]);
        assert_jacobian_matches_fd(&Vdpol { eps: 0.1 }, 0.0, &[2.0, 0.3]);
    }

    #[test]
    fn catalog_builds_with_published_reference() {
        let inst = build_model("vdpol", &[]).unwrap();
        assert_eq!(inst.name, "vdpol");
        assert_eq!(inst.problem.dim(), 2);
        assert_eq!((inst.t0, inst.t_end), (0.0, 2.0));
        assert_eq!(inst.y0, vec![2.0, 0.0]);
        assert_eq!(inst.state_names, vec!["y1", "y2"]);
        assert_eq!(
            inst.parameters,
            vec![("eps".to_string(), ParamValue::Number(1e-6)), ("t_end".to_string(), ParamValue::Number(2.0))]
        );
        assert_eq!(inst.reference.unwrap().y, REFERENCE.to_vec());
        // eps given in another spelling is still the published value.
        assert!(build_model("vdpol", &settings(&[("eps", "0.000001")])).unwrap().reference.is_some());
    }

    #[test]
    fn changed_parameter_drops_reference() {
        for (k, v) in [("eps", "1e-3"), ("t_end", "1.5")] {
            let inst = build_model("vdpol", &settings(&[(k, v)])).unwrap();
            assert!(inst.reference.is_none(), "{k}={v}");
        }
        let mut dy = [0.0; 2];
        let inst = build_model("vdpol", &settings(&[("eps", "0.5")])).unwrap();
        inst.problem.rhs(0.0, &[2.0, 0.0], &mut dy);
        assert_eq!(dy[1], -4.0);
    }

    #[test]
    fn refuses_bad_values() {
        for (k, v) in [("eps", "0"), ("eps", "-1e-6"), ("eps", "nan"), ("eps", "inf"), ("t_end", "0"), ("t_end", "x")] {
            let err = build_model("vdpol", &settings(&[(k, v)])).unwrap_err();
            assert!(matches!(err, ModelError::InvalidValue { ref key, .. } if key == k), "{k}={v}: {err}");
        }
    }
}
