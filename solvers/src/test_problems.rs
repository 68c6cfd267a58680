//! Small problems with closed-form solutions, and helpers, shared by the unit
//! tests of the steppers and the linear algebra.

use crate::{DenseMatrix, OdeProblem};

/// `y' = -y²`, `y(0) = 1`: `y = 1/(1+t)`. Autonomous, scalar, analytic Jacobian.
pub struct Riccati;
impl OdeProblem for Riccati {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] * y[0];
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        jac[(0, 0)] = -2.0 * y[0];
        true
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// The exact solution of [`Riccati`].
pub fn riccati_exact(t: f64) -> Vec<f64> {
    vec![1.0 / (1.0 + t)]
}

/// A non-autonomous nonlinear rotation on the unit circle:
/// `y' = ω K y + (1 - |y|²) y`, `ω = (1 + t)|y|²`, `K` the rotation by π/2.
/// From `y(0) = (1, 0)`: `y = (cos φ, sin φ)`, `φ = t + t²/2` ([`rotation_exact`]).
/// With the analytic Jacobian and `∂f/∂t`.
pub struct Rotation;
impl OdeProblem for Rotation {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        RotationFd.rhs(t, y, dy);
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        // J = 2(1+t) (K y) yᵀ + ω K + (1 - |y|²) I - 2 y yᵀ.
        let r2 = y[0] * y[0] + y[1] * y[1];
        let w = (1.0 + t) * r2;
        let ky = [-y[1], y[0]];
        let kmat = [[0.0, -1.0], [1.0, 0.0]];
        for i in 0..2 {
            for j in 0..2 {
                let id = if i == j { 1.0 } else { 0.0 };
                jac[(i, j)] = 2.0 * (1.0 + t) * ky[i] * y[j] + w * kmat[i][j] + (1.0 - r2) * id - 2.0 * y[i] * y[j];
            }
        }
        true
    }
    fn time_derivative(&self, _t: f64, y: &[f64], out: &mut [f64]) -> bool {
        let r2 = y[0] * y[0] + y[1] * y[1];
        out[0] = -r2 * y[1];
        out[1] = r2 * y[0];
        true
    }
}

/// [`Rotation`] without its derivatives: the Jacobian and `∂f/∂t` come from
/// finite differences.
pub struct RotationFd;
impl OdeProblem for RotationFd {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let w = (1.0 + t) * r2;
        dy[0] = -w * y[1] + (1.0 - r2) * y[0];
        dy[1] = w * y[0] + (1.0 - r2) * y[1];
    }
}

/// The exact solution of [`Rotation`] from `(1, 0)`.
pub fn rotation_exact(t: f64) -> Vec<f64> {
    let phi = t + 0.5 * t * t;
    vec![phi.cos(), phi.sin()]
}

/// Largest absolute difference of two vectors.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// A reproducible xorshift64 generator of numbers in `[-0.5, 0.5)`.
pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}
