//! The banded linear-algebra path (`JacobianStructure::Banded`) against the dense one,
//! on BRUSS (`stickslip_models::testset::bruss`, 50 grid points, 100 unknowns, two
//! sub- and two super-diagonals): the same problem declared banded and dense takes
//! the same steps and ends at the same state to rounding in every implicit method
//! that takes the structure (rodas5p, ros3p, bdf, radau5); a Jacobian that writes
//! outside its declared band stops the run with a typed error instead of losing the
//! entry. Expected values: the dense run of the same code (what the band path must
//! reproduce), and the error variant.

use stickslip_models::testset::bruss::Bruss;
use stickslip_solvers::{registry, DenseMatrix, JacobianStructure, OdeProblem, Options, SolverError, Stepper};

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
        self.structure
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

#[test]
fn banded_and_dense_give_the_same_solution() {
    let p = Bruss { n: 50 };
    for method in ["rodas5p", "ros3p", "bdf", "radau5"] {
        let run = |structure: JacobianStructure| {
            let d = Declared { p, structure, stray: false };
            let mut s = registry::build(method, d, 0.0, &p.initial_state(), Options::new(1e-8, 1e-10)).unwrap();
            stickslip_solvers::integrate_to(&mut s, 10.0).unwrap();
            (s.y().to_vec(), s.stats().steps)
        };
        let (yd, steps_d) = run(JacobianStructure::Dense);
        let (yb, steps_b) = run(p.jacobian_structure());
        let rel = yd.iter().zip(&yb).map(|(a, b)| (a - b).abs() / a.abs()).fold(0.0, f64::max);
        eprintln!("{method}: {steps_d} / {steps_b} steps, largest relative difference {rel:.2e}");
        assert_eq!(steps_d, steps_b, "{method}");
        assert!(rel <= 1e-12, "{method}: {rel:e}");
    }
}

#[test]
fn a_jacobian_outside_its_band_is_a_typed_error() {
    let p = Bruss { n: 10 };
    for method in ["rodas5p", "bdf", "radau5"] {
        let d = Declared { p, structure: p.jacobian_structure(), stray: true };
        let result = registry::build(method, d, 0.0, &p.initial_state(), Options::new(1e-6, 1e-8))
            .and_then(|mut s| stickslip_solvers::integrate_to(&mut s, 1.0).map(|_| ()));
        match result {
            Err(SolverError::InvalidProblem(msg)) => assert!(msg.contains("band"), "{method}: {msg}"),
            other => panic!("{method}: {other:?}"),
        }
    }
}
