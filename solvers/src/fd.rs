//! Finite-difference Jacobian and time derivative, used when a problem supplies
//! no analytic ones. Increments follow Hairer's RADAU5: `sqrt(u * max(1e-5, |y_j|))`.

use crate::error::{Result, SolverError};
use crate::linalg::{DenseMatrix, Storage};
use crate::problem::OdeProblem;
use crate::stats::Stats;

/// Fills `jac` with `∂f/∂y` at `(t, y)`: the analytic Jacobian if the problem has one,
/// otherwise forward differences using `f0 = f(t, y)` (one RHS call per column,
/// counted in `stats`). `work` and `ywork` are scratch vectors of length `n`.
pub fn jacobian<P: OdeProblem + ?Sized>(
    problem: &P,
    t: f64,
    y: &[f64],
    f0: &[f64],
    jac: &mut DenseMatrix,
    ywork: &mut [f64],
    work: &mut [f64],
    stats: &mut Stats,
) {
    stats.jac_evals += 1;
    jac.fill_zero();
    if problem.jacobian(t, y, jac) {
        return;
    }
    ywork.copy_from_slice(y);
    let n = y.len();
    let delta = |j: usize| (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
    // Columns that share no row are perturbed together, one RHS call per group
    // instead of per column (Curtis, Powell and Reid 1974): for a band, columns
    // `lower + upper + 1` apart; for a pattern, its colouring.
    match jac.storage().clone() {
        Storage::Dense => {
            for j in 0..n {
                ywork[j] = y[j] + delta(j);
                problem.rhs(t, ywork, work);
                stats.rhs_evals += 1;
                let inv = 1.0 / (ywork[j] - y[j]);
                for (i, c) in jac.col_mut(j).iter_mut().enumerate() {
                    *c = (work[i] - f0[i]) * inv;
                }
                ywork[j] = y[j];
            }
        }
        Storage::Band(band) => {
            let width = band.lower + band.upper + 1;
            for group in 0..width.min(n) {
                for j in (group..n).step_by(width) {
                    ywork[j] = y[j] + delta(j);
                }
                problem.rhs(t, ywork, work);
                stats.rhs_evals += 1;
                for j in (group..n).step_by(width) {
                    let inv = 1.0 / (ywork[j] - y[j]);
                    for i in band.rows(j, n) {
                        jac[(i, j)] = (work[i] - f0[i]) * inv;
                    }
                    ywork[j] = y[j];
                }
            }
        }
        Storage::Sparse(pattern) => {
            for group in pattern.column_groups() {
                for &j in group {
                    ywork[j] = y[j] + delta(j);
                }
                problem.rhs(t, ywork, work);
                stats.rhs_evals += 1;
                for &j in group {
                    let inv = 1.0 / (ywork[j] - y[j]);
                    for (c, &i) in jac.col_mut(j).iter_mut().zip(pattern.rows(j)) {
                        *c = (work[i] - f0[i]) * inv;
                    }
                    ywork[j] = y[j];
                }
            }
        }
    }
}

/// The typed error for a Jacobian that wrote outside the structure its problem
/// declares ([`DenseMatrix::outside_structure`]), `Ok` if it fitted.
///
/// # Errors
/// [`SolverError::InvalidProblem`] naming the entry and the time ([`structure_error`]).
pub fn check_fits(jac: &mut DenseMatrix, t: f64) -> Result<()> {
    match jac.outside_structure() {
        Some(entry) => Err(structure_error(entry, jac.storage(), t)),
        None => Ok(()),
    }
}

/// The error for a Jacobian entry `(i, j)` outside its declared `storage` at `t`.
#[must_use]
pub fn structure_error((i, j): (usize, usize), storage: &Storage, t: f64) -> SolverError {
    SolverError::InvalidProblem(format!(
        "the Jacobian at t = {t:e} has a nonzero at ({i}, {j}), outside the {} it declares",
        storage.describe()
    ))
}

/// Fills `dfdt` with `∂f/∂t` at `(t, y)`: analytic if available, otherwise a forward
/// difference (one counted RHS call). Autonomous problems give zeros.
pub fn time_derivative<P: OdeProblem + ?Sized>(
    problem: &P,
    t: f64,
    y: &[f64],
    f0: &[f64],
    dfdt: &mut [f64],
    stats: &mut Stats,
) {
    if problem.is_autonomous() {
        dfdt.fill(0.0);
        return;
    }
    if problem.time_derivative(t, y, dfdt) {
        return;
    }
    let delta = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
    let t1 = t + delta;
    problem.rhs(t1, y, dfdt);
    stats.rhs_evals += 1;
    let inv = 1.0 / (t1 - t);
    for (d, &f) in dfdt.iter_mut().zip(f0) {
        *d = (*d - f) * inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(y) = (y0^2 y1, sin y1): exact Jacobian [[2 y0 y1, y0^2], [0, cos y1]].
    struct Nonlinear;
    impl OdeProblem for Nonlinear {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[0] * y[0] * y[1] + t * t;
            dy[1] = y[1].sin();
        }
    }

    #[test]
    fn finite_differences_match_the_exact_jacobian() {
        let (t, y) = (0.5, [1.5, 0.7]);
        let mut f0 = [0.0; 2];
        Nonlinear.rhs(t, &y, &mut f0);
        let mut jac = DenseMatrix::zeros(2, 2);
        let mut stats = Stats::default();
        jacobian(&Nonlinear, t, &y, &f0, &mut jac, &mut [0.0; 2], &mut [0.0; 2], &mut stats);
        let exact = [[2.0 * y[0] * y[1], y[0] * y[0]], [0.0, y[1].cos()]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((jac[(i, j)] - exact[i][j]).abs() < 1e-6, "({i},{j})");
            }
        }
        assert_eq!((stats.rhs_evals, stats.jac_evals), (2, 1));
        let mut dfdt = [0.0; 2];
        time_derivative(&Nonlinear, t, &y, &f0, &mut dfdt, &mut stats);
        assert!((dfdt[0] - 2.0 * t).abs() < 1e-6 && dfdt[1] == 0.0);
        assert_eq!(stats.rhs_evals, 3);
    }

    /// A nonlinear problem with lower bandwidth 2 and upper 1:
    /// `f_i = y_i^2 + y_{i-2} y_{i-1}/(1 + i) + sin(y_{i+1})` (missing terms left out).
    struct Banded(usize);
    impl OdeProblem for Banded {
        fn dim(&self) -> usize {
            self.0
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            let n = self.0;
            for i in 0..n {
                let mut v = y[i] * y[i];
                if i >= 2 {
                    v += y[i - 2] * y[i - 1] / (1.0 + i as f64);
                }
                if i + 1 < n {
                    v += y[i + 1].sin();
                }
                dy[i] = v;
            }
        }
        fn jacobian_structure(&self) -> crate::problem::JacobianStructure {
            crate::problem::JacobianStructure::Banded { lower: 2, upper: 1 }
        }
    }

    /// The finite-difference Jacobian of `p` at `y_i = 0.3 + 0.1 i`, in the storage
    /// `p` declares, with the work it took.
    fn differenced<P: OdeProblem>(p: &P) -> (Vec<f64>, DenseMatrix, Stats) {
        let n = p.dim();
        let y: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
        let mut f0 = vec![0.0; n];
        p.rhs(0.0, &y, &mut f0);
        let mut jac = DenseMatrix::with_structure(n, &p.jacobian_structure());
        let mut stats = Stats::default();
        jacobian(p, 0.0, &y, &f0, &mut jac, &mut vec![0.0; n], &mut vec![0.0; n], &mut stats);
        (y, jac, stats)
    }

    /// Grouped (coloured) differences on band storage agree with the exact Jacobian
    /// (differentiated by hand) in every band entry, with one RHS call per group of
    /// `lower + upper + 1 = 4` columns instead of one per column.
    #[test]
    fn coloured_differences_match_the_exact_band_jacobian() {
        let n = 11;
        let (y, mut jac, stats) = differenced(&Banded(n));
        assert_eq!(stats.rhs_evals, 4);
        for i in 0..n {
            for j in 0..n {
                let exact = if j == i {
                    2.0 * y[i]
                } else if i >= 2 && j == i - 2 {
                    y[i - 1] / (1.0 + i as f64)
                } else if i >= 2 && j == i - 1 {
                    y[i - 2] / (1.0 + i as f64)
                } else if j == i + 1 {
                    y[i + 1].cos()
                } else {
                    0.0
                };
                assert!((jac[(i, j)] - exact).abs() < 1e-6, "({i},{j}): {} vs {exact}", jac[(i, j)]);
            }
        }
        assert!(check_fits(&mut jac, 0.0).is_ok());
        jac[(0, 5)] = 1.0;
        assert!(matches!(check_fits(&mut jac, 0.0), Err(SolverError::InvalidProblem(_))));
        assert!(check_fits(&mut jac, 0.0).is_ok(), "reported once");
    }

    /// A ring no narrow band holds: `f_i = y_i^2 + y_{i-1} y_i + sin(y_{i+1})`,
    /// indices mod `n`.
    struct Ring(std::sync::Arc<crate::sparse::SparsityPattern>);
    impl OdeProblem for Ring {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            let n = y.len();
            for i in 0..n {
                dy[i] = y[i] * y[i] + y[(i + n - 1) % n] * y[i] + y[(i + 1) % n].sin();
            }
        }
        fn jacobian_structure(&self) -> crate::problem::JacobianStructure {
            crate::problem::JacobianStructure::Sparse(self.0.clone())
        }
    }

    /// Grouped differences on sparse storage agree with the exact Jacobian
    /// (differentiated by hand) in every entry, with one RHS call per colour of the
    /// pattern: 3 for a ring of 12 (columns within distance 2 share a row), against
    /// 12 column by column and the full 12 for a band holding the ring's corners.
    #[test]
    fn coloured_differences_match_the_exact_sparse_jacobian() {
        let n = 12;
        let entries = (0..n).flat_map(|i| [(i, (i + n - 1) % n), (i, (i + 1) % n)]);
        let (y, mut jac, stats) =
            differenced(&Ring(std::sync::Arc::new(crate::sparse::SparsityPattern::new(n, entries).unwrap())));
        assert_eq!(stats.rhs_evals, 3);
        for i in 0..n {
            for j in 0..n {
                let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
                let exact = if j == i {
                    2.0 * y[i] + y[prev]
                } else if j == prev {
                    y[i]
                } else if j == next {
                    y[next].cos()
                } else {
                    0.0
                };
                assert!((jac[(i, j)] - exact).abs() < 1e-6, "({i},{j}): {} vs {exact}", jac[(i, j)]);
            }
        }
        assert!(check_fits(&mut jac, 0.0).is_ok());
        jac[(0, 6)] = 1.0;
        assert!(matches!(check_fits(&mut jac, 0.0), Err(SolverError::InvalidProblem(m)) if m.contains("pattern")));
    }
}
