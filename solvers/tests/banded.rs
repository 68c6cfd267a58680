//! The banded linear-algebra path (`JacobianStructure::Banded`) against the dense one:
//! the same problem declared banded and dense gives the same steps and the same
//! solution to rounding in every implicit method that takes it (rodas5p, ros3p, bdf,
//! radau5); a Jacobian that writes outside its declared band stops the run with a
//! typed error instead of losing the entry.

use stickslip_solvers::{registry, DenseMatrix, JacobianStructure, OdeProblem, Options, SolverError, Stepper};

/// A stiff nonlinear reaction–diffusion chain (Brusselator-like, 2 species on `m`
/// points, interleaved): `u' = 1 + u² v - 4 u + a Δu`, `v' = 3 u - u² v + a Δv`, with
/// `a = (m+1)² / 50`; interleaving makes the Jacobian banded with two sub- and two
/// super-diagonals. The structure to declare is a parameter.
struct Brusselator {
    m: usize,
    structure: JacobianStructure,
    /// Write one entry outside the band (a wrong declaration).
    stray: bool,
}

impl OdeProblem for Brusselator {
    fn dim(&self) -> usize {
        2 * self.m
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let m = self.m;
        let a = ((m + 1) * (m + 1)) as f64 / 50.0;
        for i in 0..m {
            let (u, v) = (y[2 * i], y[2 * i + 1]);
            let (ul, vl) = if i > 0 { (y[2 * i - 2], y[2 * i - 1]) } else { (1.0, 3.0) };
            let (ur, vr) = if i + 1 < m { (y[2 * i + 2], y[2 * i + 3]) } else { (1.0, 3.0) };
            dy[2 * i] = 1.0 + u * u * v - 4.0 * u + a * (ul - 2.0 * u + ur);
            dy[2 * i + 1] = 3.0 * u - u * u * v + a * (vl - 2.0 * v + vr);
        }
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.structure
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        let m = self.m;
        let a = ((m + 1) * (m + 1)) as f64 / 50.0;
        for i in 0..m {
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
            if i + 1 < m {
                jac[(iu, iu + 2)] = a;
                jac[(iv, iv + 2)] = a;
            }
        }
        if self.stray {
            jac[(0, 2 * m - 1)] = 1e-3;
        }
        true
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

fn y0(m: usize) -> Vec<f64> {
    (0..m).flat_map(|i| [1.0 + (std::f64::consts::PI * (i + 1) as f64 / (m + 1) as f64).sin(), 3.0]).collect()
}

#[test]
fn banded_and_dense_give_the_same_solution() {
    let m = 50;
    for method in ["rodas5p", "ros3p", "bdf", "radau5"] {
        let run = |structure: JacobianStructure| {
            let p = Brusselator { m, structure, stray: false };
            let mut s = registry::build(method, p, 0.0, &y0(m), Options::new(1e-8, 1e-10)).unwrap();
            stickslip_solvers::integrate_to(&mut s, 10.0).unwrap();
            (s.y().to_vec(), s.stats().steps, s.stats().rhs_evals)
        };
        let (yd, steps_d, _) = run(JacobianStructure::Dense);
        let (yb, steps_b, _) = run(JacobianStructure::Banded { lower: 2, upper: 2 });
        let rel = yd.iter().zip(&yb).map(|(a, b)| (a - b).abs() / a.abs()).fold(0.0, f64::max);
        eprintln!("{method}: {steps_d} / {steps_b} steps, largest relative difference {rel:.2e}");
        assert_eq!(steps_d, steps_b, "{method}");
        assert!(rel <= 1e-12, "{method}: {rel:e}");
    }
}

#[test]
fn a_jacobian_outside_its_band_is_a_typed_error() {
    let m = 10;
    for method in ["rodas5p", "bdf", "radau5"] {
        let p = Brusselator { m, structure: JacobianStructure::Banded { lower: 2, upper: 2 }, stray: true };
        let result = registry::build(method, p, 0.0, &y0(m), Options::new(1e-6, 1e-8))
            .and_then(|mut s| stickslip_solvers::integrate_to(&mut s, 1.0).map(|_| ()));
        match result {
            Err(SolverError::InvalidProblem(msg)) => assert!(msg.contains("band"), "{method}: {msg}"),
            other => panic!("{method}: {other:?}"),
        }
    }
}
