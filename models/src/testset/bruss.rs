//! BRUSS: the one-dimensional Brusselator with diffusion, the large stiff test problem
//! of Hairer and Wanner (Solving Ordinary Differential Equations II, 2nd ed., Springer
//! 1996, the BRUSS problem of section IV.10), on `N` interior grid points
//! `x_i = i/(N + 1)`:
//!
//! ```text
//! u_i' = 1 + u_i² v_i - 4 u_i + α (N+1)² (u_{i-1} - 2 u_i + u_{i+1})
//! v_i' = 3 u_i - u_i² v_i     + α (N+1)² (v_{i-1} - 2 v_i + v_{i+1})
//! ```
//!
//! with `α = 1/50`, boundary values `u = 1`, `v = 3`, `u_i(0) = 1 + sin(2π x_i)`,
//! `v_i(0) = 3`, on `[0, 10]`. The state is interleaved, `(u_1, v_1, u_2, v_2, ...)`, so
//! the Jacobian is banded with two sub- and two super-diagonals, which the problem
//! declares: the implicit methods factorise band matrices. The diffusion term makes
//! it stiff (eigenvalues down to about `-4 α (N+1)²`). No published reference is
//! attached; `validation/tests/bruss.rs` checks the methods against a reference that
//! two families (Rosenbrock and Radau) agree on.

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, Range};
use stickslip_solvers::{DenseMatrix, JacobianStructure, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str =
    "BRUSS, the 1-D Brusselator with diffusion (Hairer-Wanner II), 2N unknowns, banded Jacobian, t_end = 10";

/// The diffusion coefficient `α`.
pub const ALPHA: f64 = 1.0 / 50.0;

/// The Brusselator on `n` interior points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bruss {
    /// Interior grid points `N`.
    pub n: usize,
}

impl Bruss {
    fn diffusion(&self) -> f64 {
        let m = (self.n + 1) as f64;
        ALPHA * m * m
    }

    /// The initial state `u = 1 + sin(2π x)`, `v = 3`, interleaved.
    #[must_use]
    pub fn initial_state(&self) -> Vec<f64> {
        let m = (self.n + 1) as f64;
        (1..=self.n).flat_map(|i| [1.0 + (2.0 * std::f64::consts::PI * i as f64 / m).sin(), 3.0]).collect()
    }
}

impl OdeProblem for Bruss {
    fn dim(&self) -> usize {
        2 * self.n
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (n, a) = (self.n, self.diffusion());
        for i in 0..n {
            let (u, v) = (y[2 * i], y[2 * i + 1]);
            let (ul, vl) = if i > 0 { (y[2 * i - 2], y[2 * i - 1]) } else { (1.0, 3.0) };
            let (ur, vr) = if i + 1 < n { (y[2 * i + 2], y[2 * i + 3]) } else { (1.0, 3.0) };
            let uuv = u * u * v;
            dy[2 * i] = 1.0 + uuv - 4.0 * u + a * (ul - 2.0 * u + ur);
            dy[2 * i + 1] = 3.0 * u - uuv + a * (vl - 2.0 * v + vr);
        }
    }

    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure::Banded { lower: 2, upper: 2 }
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        let (n, a) = (self.n, self.diffusion());
        for i in 0..n {
            let (u, v) = (y[2 * i], y[2 * i + 1]);
            let (iu, iv) = (2 * i, 2 * i + 1);
            jac[(iu, iu)] = 2.0 * u * v - 4.0 - 2.0 * a;
            jac[(iu, iv)] = u * u;
            jac[(iv, iu)] = 3.0 - 2.0 * u * v;
            jac[(iv, iv)] = -u * u - 2.0 * a;
            if i > 0 {
                jac[(iu, iu - 2)] = a;
                jac[(iv, iv - 2)] = a;
            }
            if i + 1 < n {
                jac[(iu, iu + 2)] = a;
                jac[(iv, iv + 2)] = a;
            }
        }
        true
    }

    fn is_autonomous(&self) -> bool {
        true
    }
}

/// The `--set` keys: the grid size and the end time.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::number(
            "n",
            200.0,
            "",
            Range::closed(1.0, 50_000.0),
            "interior grid points N (2N unknowns; an integer)",
        ),
        ParamSpec::number("t_end", 10.0, "", super::END_TIME, "end time (Hairer-Wanner: 10)"),
    ]
}

/// Builds BRUSS (no reference attached).
///
/// # Errors
/// [`ModelError::InvalidValue`] for a grid size that is not an integer in range or a
/// bad end time.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let n = set.integer("n")? as usize;
    let t_end = set.number("t_end")?;
    let p = Bruss { n };
    let y0 = p.initial_state();
    let state_names = (1..=p.n).flat_map(|i| [format!("u{i}"), format!("v{i}")]).collect();
    Ok(ModelInstance {
        name: "bruss",
        problem: crate::contact::smooth(p),
        t0: 0.0,
        y0,
        t_end,
        state_names,
        parameters: Vec::new(),
        reference: None,
        sliding_velocity: None,
        // u and v are of order 1 to 4 throughout.
        atol_scale: vec![1.0; 2 * p.n],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testset::rober::test_support::assert_jacobian_matches_fd;

    /// At the uniform state `u = 1, v = 3` the reaction terms vanish (`1 + 3 - 4`,
    /// `3 - 3`) and so does the diffusion (boundary values equal): a steady state.
    #[test]
    fn uniform_state_is_steady_and_jacobian_matches() {
        let p = Bruss { n: 7 };
        let y: Vec<f64> = (0..7).flat_map(|_| [1.0, 3.0]).collect();
        let mut dy = vec![f64::NAN; 14];
        p.rhs(0.0, &y, &mut dy);
        assert!(dy.iter().all(|&d| d.abs() < 1e-12), "{dy:?}");
        assert_jacobian_matches_fd(&p, 0.0, &p.initial_state());
        let mut banded = DenseMatrix::with_structure(14, &p.jacobian_structure());
        assert!(p.jacobian(0.0, &p.initial_state(), &mut banded) && banded.outside_structure().is_none());
    }
}
