//! Prothero–Robinson: the standard probe of order reduction in stiff solvers,
//!
//! ```text
//! y' = lambda (y - phi(t)) + phi'(t),   phi(t) = sin t,
//! ```
//! with `y(0) = phi(0) = 0`, so the exact solution is `y(t) = sin t` for every
//! `lambda`. Choices made here: `phi = sin t`, `lambda = -1e4` (stiff), and
//! `t_end = 10` (a bit over one and a half periods, so errors are measured past
//! turning points of `phi`). The reference `sin(t_end)` is exact for any
//! `lambda` and `t_end`, so it is always attached. `lambda > 0` is refused: the
//! solution `phi` is then exponentially unstable and no integrator can follow it.

use crate::catalog::{ModelInstance, Reference};
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, Range};
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str =
    "Prothero-Robinson y' = lambda (y - sin t) + cos t, lambda = -1e4, exact solution sin t (order-reduction probe)";

/// Default `lambda`.
pub const LAMBDA: f64 = -1e4;
/// Default end time.
pub const T_END: f64 = 10.0;
const SOURCE: &str = "closed form: y(t) = phi(t) = sin t, since y(0) = phi(0)";

/// `y' = lambda (y - sin t) + cos t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtheroRobinson {
    /// Stiffness `lambda <= 0`.
    pub lambda: f64,
}

impl Default for ProtheroRobinson {
    fn default() -> Self {
        Self { lambda: LAMBDA }
    }
}

impl ProtheroRobinson {
    /// The exact solution `phi(t) = sin t`.
    #[must_use]
    pub fn exact(t: f64) -> f64 {
        t.sin()
    }
}

impl OdeProblem for ProtheroRobinson {
    fn dim(&self) -> usize {
        1
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let (s, c) = t.sin_cos();
        dy[0] = self.lambda * (y[0] - s) + c;
    }

    fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DenseMatrix) -> bool {
        jac[(0, 0)] = self.lambda;
        true
    }

    fn time_derivative(&self, t: f64, _y: &[f64], out: &mut [f64]) -> bool {
        // d/dt [lambda (y - sin t) + cos t] = -lambda cos t - sin t.
        let (s, c) = t.sin_cos();
        out[0] = -self.lambda * c - s;
        true
    }
}

/// Parameters: `lambda` and `t_end`.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    vec![
        // lambda <= 0: for lambda > 0 the solution sin t is unstable. |lambda| up to
        // 1e15, a stiffness ratio against the unit time scale of sin t just below
        // 1/epsilon of double precision (4.5e15).
        ParamSpec::number(
            "lambda",
            LAMBDA,
            "",
            Range::closed(-1e15, 0.0),
            "stiffness lambda <= 0 (stiff for lambda << 0)",
        ),
        ParamSpec::number(
            "t_end",
            T_END,
            "",
            super::END_TIME,
            "end time (the exact reference sin(t_end) applies for any value)",
        ),
    ]
}

/// Builds Prothero–Robinson with the exact reference `sin(t_end)`.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite value, `lambda > 0` or `t_end <= 0`.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let lambda = set.number("lambda")?;
    let t_end = set.number("t_end")?;
    Ok(ModelInstance {
        name: "prothero-robinson",
        problem: crate::contact::smooth(ProtheroRobinson { lambda }),
        t0: 0.0,
        y0: vec![ProtheroRobinson::exact(0.0)],
        t_end,
        state_names: vec!["y1".to_string()],
        parameters: Vec::new(),
        reference: Some(Reference { y: vec![ProtheroRobinson::exact(t_end)], source: SOURCE }),
        sliding_velocity: None,
        atol_scale: vec![super::ATOL_SCALE; 1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;
    use crate::params::ParamValue;
    use crate::testset::rober::test_support::{assert_jacobian_matches_fd, settings};

    #[test]
    fn exact_solution_satisfies_the_equation() {
        let p = ProtheroRobinson::default();
        let mut dy = [f64::NAN];
        for t in [0.0, 0.3, 1.0, 2.5, 10.0] {
            p.rhs(t, &[t.sin()], &mut dy);
            approx::assert_abs_diff_eq!(dy[0], t.cos(), epsilon = 1e-11);
        }
        // Off the solution, hand-computed: at t = 0, y = 1: -1e4 (1 - 0) + 1.
        p.rhs(0.0, &[1.0], &mut dy);
        assert_eq!(dy[0], -9999.0);
    }

    #[test]
    fn jacobian_and_time_derivative_match_finite_differences() {
        let p = ProtheroRobinson { lambda: -50.0 };
        assert_jacobian_matches_fd(&p, 0.7, &[0.2]);
        assert_jacobian_matches_fd(&ProtheroRobinson::default(), 3.0, &[-1.5]);
        for (t, y) in [(0.7, 0.2), (2.0, 1.0), (5.5, -0.4)] {
            let mut dt = [0.0];
            assert!(p.time_derivative(t, &[y], &mut dt));
            let (mut fp, mut fm) = ([0.0], [0.0]);
            let h = 1e-5;
            p.rhs(t + h, &[y], &mut fp);
            p.rhs(t - h, &[y], &mut fm);
            let fd = (fp[0] - fm[0]) / (2.0 * h);
            approx::assert_relative_eq!(dt[0], fd, max_relative = 1e-6);
        }
        assert!(!p.is_autonomous());
    }

    #[test]
    fn catalog_builds_with_exact_reference() {
        let inst = build_model("prothero-robinson", &[]).unwrap();
        assert_eq!(inst.name, "prothero-robinson");
        assert_eq!(inst.problem.dim(), 1);
        assert_eq!((inst.t0, inst.t_end), (0.0, 10.0));
        assert_eq!(inst.y0, vec![0.0]);
        assert_eq!(inst.reference.unwrap().y, vec![10f64.sin()]);
        assert_eq!(
            inst.parameters,
            vec![("lambda".to_string(), ParamValue::Number(-1e4)), ("t_end".to_string(), ParamValue::Number(10.0))]
        );
        // The reference is exact for any lambda and t_end, so it follows t_end.
        let inst = build_model("prothero-robinson", &settings(&[("lambda", "-1e6"), ("t_end", "2")])).unwrap();
        assert_eq!(inst.reference.unwrap().y, vec![2f64.sin()]);
        let mut j = DenseMatrix::zeros(1, 1);
        inst.problem.jacobian(0.0, &[0.0], &mut j);
        assert_eq!(j[(0, 0)], -1e6);
    }

    #[test]
    fn refuses_bad_values() {
        for (k, v) in [("lambda", "1"), ("lambda", "nan"), ("lambda", "-inf"), ("t_end", "0"), ("t_end", "inf")] {
            let err = build_model("prothero-robinson", &settings(&[(k, v)])).unwrap_err();
            assert!(matches!(err, ModelError::InvalidValue { ref key, .. } if key == k), "{k}={v}: {err}");
        }
        assert!(build_model("prothero-robinson", &settings(&[("lambda", "0")])).is_ok());
    }
}
