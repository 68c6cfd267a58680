//! ROBER: Robertson's chemical kinetics problem, as an ODE and as an index-1 DAE.
//!
//! ```text
//! y1' = -k1 y1 + k3 y2 y3
//! y2' =  k1 y1 - k3 y2 y3 - k2 y2^2
//! y3' =  k2 y2^2
//! ```
//! with `k1 = 0.04`, `k2 = 3e7`, `k3 = 1e4`, `y(0) = (1, 0, 0)`, `t_end = 1e11`
//! (Test Set for IVP Solvers, Bari, release 2.3). The DAE form replaces the third
//! equation by the conservation law `0 = y1 + y2 + y3 - 1` (mass matrix
//! `diag(1, 1, 0)`); it has the same solution, so it carries the same reference.

use crate::catalog::{ModelInstance, Reference};
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, Range};
use stickslip_solvers::{DenseMatrix, MassMatrix, OdeProblem};

/// One-line summary of the ODE form.
pub const SUMMARY: &str = "Robertson chemical kinetics (3 species, stiff ODE), t_end = 1e11";
/// One-line summary of the DAE form.
pub const DAE_SUMMARY: &str = "Robertson kinetics as an index-1 DAE: y3 from y1 + y2 + y3 = 1, mass diag(1, 1, 0)";

/// Published rate constant `k1`.
pub const K1: f64 = 0.04;
/// Published rate constant `k2`.
pub const K2: f64 = 3e7;
/// Published rate constant `k3`.
pub const K3: f64 = 1e4;
/// Published end time.
pub const T_END: f64 = 1e11;
/// Initial state.
pub const Y0: [f64; 3] = [1.0, 0.0, 0.0];
/// Default absolute tolerances per component as multiples of rtol. The scd of the
/// test set asks for relative accuracy in every component, and ROBER's are of very
/// different sizes at the end (y1 ~ 2e-8, y2 ~ 8e-14, y3 ~ 1), so each gets an
/// absolute tolerance well below its own size: y1 and y2 are then controlled
/// relatively, y3 (of size one) keeps the usual `1e-4 rtol`.
pub const ATOL_SCALE: [f64; 3] = [1e-10, 1e-20, 1e-4];
/// Published reference `y(1e11)` (Test Set for IVP Solvers, release 2.3).
pub const REFERENCE: [f64; 3] = [0.2083340149701255e-7, 0.8333360770334713e-13, 0.9999999791665050];
const SOURCE: &str = "Test Set for IVP Solvers (Mazzia, Magherini, Iavernaro; Bari), release 2.3: ROBER at t = 1e11";
const SOURCE_DAE: &str =
    "Test Set for IVP Solvers (Mazzia, Magherini, Iavernaro; Bari), release 2.3: ROBER (ODE form) at t = 1e11; \
     the DAE form has the same solution";

/// Mass matrix of the DAE form: the third component is algebraic.
const DAE_MASS: [f64; 3] = [1.0, 1.0, 0.0];

/// The ROBER ODE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rober {
    /// Rate of `y1 -> y2`.
    pub k1: f64,
    /// Rate of `2 y2 -> y2 + y3`.
    pub k2: f64,
    /// Rate of `y2 + y3 -> y1 + y3`.
    pub k3: f64,
}

impl Default for Rober {
    fn default() -> Self {
        Self { k1: K1, k2: K2, k3: K3 }
    }
}

impl Rober {
    /// The first two right-hand sides (shared with the DAE form).
    #[inline]
    fn rhs12(&self, y: &[f64]) -> (f64, f64) {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        let r1 = self.k1 * y1;
        let r3 = self.k3 * y2 * y3;
        (-r1 + r3, r1 - r3 - self.k2 * y2 * y2)
    }

    /// The first two rows of the Jacobian (shared with the DAE form).
    #[inline]
    fn jac12(&self, y: &[f64], jac: &mut DenseMatrix) {
        let (y2, y3) = (y[1], y[2]);
        jac[(0, 0)] = -self.k1;
        jac[(0, 1)] = self.k3 * y3;
        jac[(0, 2)] = self.k3 * y2;
        jac[(1, 0)] = self.k1;
        jac[(1, 1)] = -self.k3 * y3 - 2.0 * self.k2 * y2;
        jac[(1, 2)] = -self.k3 * y2;
    }
}

impl OdeProblem for Rober {
    fn dim(&self) -> usize {
        3
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (f1, f2) = self.rhs12(y);
        dy[0] = f1;
        dy[1] = f2;
        dy[2] = self.k2 * y[1] * y[1];
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.jac12(y, jac);
        jac[(2, 0)] = 0.0;
        jac[(2, 1)] = 2.0 * self.k2 * y[1];
        jac[(2, 2)] = 0.0;
        true
    }

    /// Concentrations: non-negative (ROBER is the classic case where a loose atol lets them cross zero and the flow then diverges).
    fn nonnegative_components(&self) -> Vec<bool> {
        vec![true; self.dim()]
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// ROBER as a semi-explicit index-1 DAE: `y1' = f1`, `y2' = f2`,
/// `0 = y1 + y2 + y3 - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoberDae {
    /// The kinetics (only `k1`..`k3` of the first two equations are used).
    pub kinetics: Rober,
}

impl OdeProblem for RoberDae {
    fn dim(&self) -> usize {
        3
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (f1, f2) = self.kinetics.rhs12(y);
        dy[0] = f1;
        dy[1] = f2;
        dy[2] = y[0] + y[1] + y[2] - 1.0;
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.kinetics.jac12(y, jac);
        jac[(2, 0)] = 1.0;
        jac[(2, 1)] = 1.0;
        jac[(2, 2)] = 1.0;
        true
    }

    /// `y1` and `y2`, as in the ODE. Not `y3`: it comes from the conservation law,
    /// which at the start (`y3 = 0`) leaves it at `-1e-16` by rounding; that is no
    /// negativity the kinetics can produce, a smaller step does not remove it, and
    /// projecting it would break the constraint.
    fn nonnegative_components(&self) -> Vec<bool> {
        vec![true, true, false]
    }
    fn is_autonomous(&self) -> bool {
        true
    }

    fn mass(&self) -> MassMatrix<'_> {
        MassMatrix::Diagonal(&DAE_MASS)
    }
}

/// Parameters (shared by `rober` and `rober-dae`).
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    // Rate constants up to 1e13: transition-state theory bounds a first-order rate
    // by kT/h = 6e12 1/s at 300 K, and bimolecular rates stay below the diffusion
    // limit (~1e10 1/(M s)); the bound also keeps k y^2 and the Jacobian's entries
    // (<= 2k for concentrations <= 1) finite (k2 = 1e300 overflowed at t = 0).
    let rate = Range::closed(0.0, 1e13);
    vec![
        ParamSpec::number(
            "t_end",
            T_END,
            "",
            super::END_TIME,
            "end time (published: 1e11; the reference applies only there)",
        ),
        ParamSpec::number("k1", K1, "", rate, "rate constant k1 (published: 0.04)"),
        ParamSpec::number("k2", K2, "", rate, "rate constant k2 (published: 3e7)"),
        ParamSpec::number("k3", K3, "", rate, "rate constant k3 (published: 1e4)"),
    ]
}

/// Reads the parameters; returns the kinetics, `t_end` and whether all values are the published ones.
fn read(set: &mut ParamSet) -> Result<(Rober, f64, bool), ModelError> {
    let t_end = set.number("t_end")?;
    let k1 = set.number("k1")?;
    let k2 = set.number("k2")?;
    let k3 = set.number("k3")?;
    let published = t_end == T_END && k1 == K1 && k2 == K2 && k3 == K3;
    Ok((Rober { k1, k2, k3 }, t_end, published))
}

fn names() -> Vec<String> {
    (1..=3).map(|i| format!("y{i}")).collect()
}

/// Builds the ROBER ODE. The published reference is attached only when `t_end`
/// and the rate constants have their published values.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite value, `t_end <= 0` or a negative rate.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let (problem, t_end, published) = read(set)?;
    Ok(ModelInstance {
        name: "rober",
        problem: crate::contact::smooth(problem),
        t0: 0.0,
        y0: Y0.to_vec(),
        t_end,
        state_names: names(),
        parameters: Vec::new(),
        reference: published.then(|| Reference { y: REFERENCE.to_vec(), source: SOURCE }),
        sliding_velocity: None,
        atol_scale: ATOL_SCALE.to_vec(),
    })
}

/// Builds the ROBER DAE (`y1 + y2 + y3 = 1` replaces the third equation). The
/// initial state `(1, 0, 0)` is consistent. Same reference rule as [`build`].
///
/// # Errors
/// As [`build`].
pub fn build_dae(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let (kinetics, t_end, published) = read(set)?;
    Ok(ModelInstance {
        name: "rober-dae",
        problem: crate::contact::smooth(RoberDae { kinetics }),
        t0: 0.0,
        y0: Y0.to_vec(),
        t_end,
        state_names: names(),
        parameters: Vec::new(),
        reference: published.then(|| Reference { y: REFERENCE.to_vec(), source: SOURCE_DAE }),
        sliding_velocity: None,
        atol_scale: ATOL_SCALE.to_vec(),
    })
}

/// Test helpers shared by the test-set modules.
#[cfg(test)]
pub(crate) mod test_support {
    use stickslip_solvers::{DenseMatrix, OdeProblem};

    /// Checks the analytic Jacobian of `p` at `(t, y)` against a central finite
    /// difference, entry by entry, to relative `1e-6` (entries far below the
    /// largest one of their row are compared against `1e-6` of that row's size).
    /// The increment is `1e-5` of the largest state component: the test-set
    /// right-hand sides are at most cubic in `y`, so a central difference has no
    /// truncation error worth the name and a large increment keeps rounding small.
    pub(crate) fn assert_jacobian_matches_fd(p: &dyn OdeProblem, t: f64, y: &[f64]) {
        let n = p.dim();
        let mut jac = DenseMatrix::zeros(n, n);
        assert!(p.jacobian(t, y, &mut jac), "no analytic Jacobian");
        let mut fd = DenseMatrix::zeros(n, n);
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        let size = y.iter().fold(0.0, |m: f64, v| m.max(v.abs())).max(1e-12);
        for j in 0..n {
            let h = 1e-5 * y[j].abs().max(size);
            yp[j] = y[j] + h;
            ym[j] = y[j] - h;
            p.rhs(t, &yp, &mut fp);
            p.rhs(t, &ym, &mut fm);
            for i in 0..n {
                fd[(i, j)] = (fp[i] - fm[i]) / ((y[j] + h) - (y[j] - h));
            }
            yp[j] = y[j];
            ym[j] = y[j];
        }
        for i in 0..n {
            let row = (0..n).map(|j| jac[(i, j)].abs()).fold(0.0, f64::max);
            for j in 0..n {
                let (a, b) = (jac[(i, j)], fd[(i, j)]);
                let scale = a.abs().max(1e-6 * row).max(f64::MIN_POSITIVE);
                assert!(
                    (a - b).abs() <= 1e-6 * scale,
                    "J[{i},{j}] at y = {y:?}: analytic {a:e}, finite difference {b:e}"
                );
            }
        }
    }

    /// `key=value` settings from string pairs.
    pub(crate) fn settings(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs.iter().map(|(k, v)| ((*k).to_string(), (*v).to_string())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::{assert_jacobian_matches_fd, settings};
    use super::*;
    use crate::catalog::build_model;
    use crate::params::ParamValue;

    #[test]
    fn rhs_at_initial_state() {
        // Hand-computed at y = (1, 0, 0): y1' = -0.04, y2' = 0.04, y3' = 0.
        let mut dy = [f64::NAN; 3];
        Rober::default().rhs(0.0, &Y0, &mut dy);
        assert_eq!(dy, [-0.04, 0.04, 0.0]);
        // A second hand-computed point: y = (0.5, 1e-5, 0.5):
        // k1 y1 = 0.02, k3 y2 y3 = 0.05, k2 y2^2 = 3e-3.
        Rober::default().rhs(0.0, &[0.5, 1e-5, 0.5], &mut dy);
        approx::assert_relative_eq!(dy[0], 0.03, max_relative = 1e-14);
        approx::assert_relative_eq!(dy[1], -0.033, max_relative = 1e-14);
        approx::assert_relative_eq!(dy[2], 3e-3, max_relative = 1e-14);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for y in [[0.9, 3.6e-5, 0.1], [0.2, 1e-6, 0.8], [2.08e-8, 8.3e-14, 1.0]] {
            assert_jacobian_matches_fd(&Rober::default(), 0.0, &y);
            assert_jacobian_matches_fd(&RoberDae::default(), 0.0, &y);
        }
        let other = Rober { k1: 0.3, k2: 2e5, k3: 70.0 };
        assert_jacobian_matches_fd(&other, 0.0, &[0.7, 2e-3, 0.3]);
    }

    #[test]
    fn dae_initial_state_is_consistent() {
        let inst = build_model("rober-dae", &[]).unwrap();
        assert_eq!(inst.y0, vec![1.0, 0.0, 0.0]);
        let mut dy = [f64::NAN; 3];
        inst.problem.rhs(inst.t0, &inst.y0, &mut dy);
        // The algebraic equation holds exactly, and the differential part agrees with the ODE.
        assert_eq!(dy[2], 0.0);
        assert_eq!(&dy[..2], &[-0.04, 0.04]);
        assert_eq!(inst.problem.algebraic_components(), vec![false, false, true]);
        assert!(matches!(inst.problem.mass(), MassMatrix::Diagonal(d) if d == [1.0, 1.0, 0.0]));
        // The published reference satisfies the conservation law as far as its
        // digits go (its components sum to 1 - 1.0e-14).
        let r = inst.reference.expect("reference");
        assert!((r.y.iter().sum::<f64>() - 1.0).abs() < 2e-14);
    }

    #[test]
    fn catalog_builds_with_published_reference() {
        for name in ["rober", "rober-dae"] {
            let inst = build_model(name, &[]).unwrap();
            assert_eq!(inst.name, name);
            assert_eq!(inst.problem.dim(), 3);
            assert!(inst.problem.is_autonomous());
            assert_eq!(inst.t_end, 1e11);
            assert_eq!(inst.state_names, vec!["y1", "y2", "y3"]);
            assert_eq!(inst.reference.as_ref().unwrap().y, REFERENCE.to_vec());
            let keys: Vec<_> = inst.parameters.iter().map(|(k, _)| k.as_str()).collect();
            assert_eq!(keys, ["t_end", "k1", "k2", "k3"]);
            assert_eq!(inst.parameters[1].1, ParamValue::Number(0.04));
        }
        // The published values written differently still count as published.
        let inst = build_model("rober", &settings(&[("k1", "4e-2"), ("k2", "30000000"), ("t_end", "1e11")])).unwrap();
        assert!(inst.reference.is_some());
    }

    #[test]
    fn changed_parameter_drops_reference() {
        for name in ["rober", "rober-dae"] {
            for (k, v) in [("k1", "0.05"), ("k2", "3.1e7"), ("k3", "1e3"), ("t_end", "40")] {
                let inst = build_model(name, &settings(&[(k, v)])).unwrap();
                assert!(inst.reference.is_none(), "{name} {k}={v}");
            }
        }
        let inst = build_model("rober", &settings(&[("t_end", "40")])).unwrap();
        assert_eq!(inst.t_end, 40.0);
    }

    #[test]
    fn refuses_bad_values() {
        for (k, v) in [("k1", "-1"), ("k2", "nan"), ("k3", "inf"), ("t_end", "0"), ("t_end", "-3"), ("k1", "fast")] {
            for name in ["rober", "rober-dae"] {
                let err = build_model(name, &settings(&[(k, v)])).unwrap_err();
                assert!(matches!(err, ModelError::InvalidValue { ref key, .. } if key == k), "{name} {k}={v}: {err}");
            }
        }
        assert!(matches!(build_model("rober", &settings(&[("eps", "1")])), Err(ModelError::UnknownKey { .. })));
    }
}
