//! The banded and sparse linear-algebra paths (`JacobianStructure::Banded`,
//! `JacobianStructure::Sparse`, and the `linear_solver` option that converts one
//! into the other) against the dense one, on BRUSS
//! (`stickslip_models::testset::bruss`, 50 grid points, 100 unknowns, two sub- and
//! two super-diagonals): the same problem solved with dense, banded and sparse
//! iteration matrices takes the same steps and ends at the same state to rounding in
//! every implicit method that takes the structure (rodas5p, ros3p, bdf, radau5); a
//! Jacobian that writes outside its declared band or pattern stops the run with a
//! typed error instead of losing the entry. Expected values: the dense run of the
//! same code (what the other paths must reproduce), and the error variant.

use std::sync::Arc;

use stickslip_models::testset::bruss::Bruss;
use stickslip_solvers::{
    registry, DenseMatrix, JacobianStructure, LinearSolver, OdeProblem, Options, SolverError, SparsityPattern,
};

/// BRUSS with its structure replaced by `structure`, and optionally one stray
/// Jacobian entry far outside the band (a wrong declaration).
struct Declared {
    p: Bruss,
    structure: JacobianStructure,
    stray: bool,
}

impl OdeProblem for Declared {
    fn dim(&self) -> usize {
        self.p.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.p.rhs(t, y, dy);
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.structure.clone()
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.p.jacobian(t, y, jac);
        if self.stray {
            jac[(0, self.p.dim() - 1)] = 1e-3;
        }
        true
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// BRUSS's exact pattern: the entries its analytic Jacobian writes at a state with
/// no zero component (fewer than the band: `u_i` and `v_{i±1}` do not couple).
fn exact_pattern(p: Bruss) -> SparsityPattern {
    let n = p.dim();
    let mut jac = DenseMatrix::zeros(n, n);
    let y: Vec<f64> = (0..n).map(|i| 1.0 + 0.01 * i as f64).collect();
    p.jacobian(0.0, &y, &mut jac);
    let entries = (0..n).flat_map(|j| (0..n).map(move |i| (i, j)));
    SparsityPattern::new(n, entries.filter(|&(i, j)| jac[(i, j)] != 0.0).collect::<Vec<_>>()).unwrap()
}

#[test]
fn banded_sparse_and_dense_give_the_same_solution() {
    let p = Bruss { n: 50 };
    let pattern = exact_pattern(p);
    let band = p.jacobian_structure();
    assert!(pattern.nnz() < 100 * 5, "the pattern is sparser than the band: {}", pattern.nnz());
    for method in ["rodas5p", "ros3p", "bdf", "radau5"] {
        let run = |structure: JacobianStructure, solver: LinearSolver| {
            let d = Declared { p, structure, stray: false };
            let opts = Options::new(1e-8, 1e-10).with_linear_solver(solver);
            let mut s = registry::build(method, d, 0.0, &p.initial_state(), opts).unwrap();
            stickslip_solvers::integrate_to(&mut s, 10.0).unwrap();
            (s.y().to_vec(), s.stats().steps)
        };
        let (yd, steps_d) = run(band.clone(), LinearSolver::Dense);
        let cases = [
            ("banded", band.clone(), LinearSolver::Auto),
            ("band as sparse", band.clone(), LinearSolver::Sparse),
            ("sparse", JacobianStructure::Sparse(Arc::new(pattern.clone())), LinearSolver::Auto),
            ("sparse as banded", JacobianStructure::Sparse(Arc::new(pattern.clone())), LinearSolver::Banded),
        ];
        for (name, structure, solver) in cases {
            let (y, steps) = run(structure, solver);
            let rel = yd.iter().zip(&y).map(|(a, b)| (a - b).abs() / a.abs()).fold(0.0, f64::max);
            eprintln!("{method} {name}: {steps_d} / {steps} steps, largest relative difference {rel:.2e}");
            assert_eq!(steps_d, steps, "{method} {name}");
            assert!(rel <= 1e-12, "{method} {name}: {rel:e}");
        }
    }
}

#[test]
fn a_jacobian_outside_its_structure_is_a_typed_error() {
    let p = Bruss { n: 10 };
    let sparse = JacobianStructure::Sparse(Arc::new(exact_pattern(p)));
    for (structure, word) in [(p.jacobian_structure(), "band"), (sparse, "sparsity pattern")] {
        for method in ["rodas5p", "bdf", "radau5"] {
            let d = Declared { p, structure: structure.clone(), stray: true };
            let result = registry::build(method, d, 0.0, &p.initial_state(), Options::new(1e-6, 1e-8))
                .and_then(|mut s| stickslip_solvers::integrate_to(&mut s, 1.0).map(|_| ()));
            match result {
                Err(SolverError::InvalidProblem(msg)) => assert!(msg.contains(word), "{method}: {msg}"),
                other => panic!("{method}: {other:?}"),
            }
        }
    }
}

/// A declared pattern of the wrong dimension is refused when the method is built.
#[test]
fn a_pattern_of_the_wrong_size_is_refused() {
    let p = Bruss { n: 10 };
    let wrong = JacobianStructure::Sparse(Arc::new(SparsityPattern::new(5, []).unwrap()));
    let d = Declared { p, structure: wrong, stray: false };
    match registry::build("rodas5p", d, 0.0, &p.initial_state(), Options::default()) {
        Err(SolverError::InvalidProblem(msg)) => assert!(msg.contains("5 x 5"), "{msg}"),
        other => panic!("{:?}", other.map(|_| ())),
    }
}
