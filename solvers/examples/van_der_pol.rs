//! The stiff Van der Pol oscillator of the test set (eps = 1e-6, t in [0, 2]) solved
//! by every registered method that can take it, with a comparison table: accuracy
//! against the published reference, and the work each method did.
//!
//! Run with `cargo run --release --example van_der_pol`.

use stickslip_solvers::{registry, DenseMatrix, Ivp, OdeBuilder, OdeProblem, SolveOptions, SolverError};

const EPS: f64 = 1e-6;
/// Reference at t = 2 (Test Set for IVP Solvers, Bari, release 2.3: VDPOL).
const REFERENCE: [f64; 2] = [0.1706167732170483e1, -0.8928097010247975];

fn van_der_pol() -> Ivp<impl OdeProblem + Clone + 'static> {
    OdeBuilder::new()
        .init(0.0, [2.0, 0.0])
        .rhs(|_t, y, dy| {
            dy[0] = y[1];
            dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / EPS;
        })
        .jacobian(|_t, y, j: &mut DenseMatrix| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = (-2.0 * y[0] * y[1] - 1.0) / EPS;
            j[(1, 1)] = (1.0 - y[0] * y[0]) / EPS;
        })
        .autonomous()
        .build()
        .expect("a consistent problem")
}

/// One row per method: (name, significant correct digits or the failure).
fn run(rtol: f64) -> Vec<(&'static str, Result<f64, SolverError>)> {
    let ivp = van_der_pol();
    let opts = SolveOptions::new(rtol, rtol * 1e-4);
    println!("rtol = {rtol:e}, atol = {:e}", rtol * 1e-4);
    println!("{:<17} {:>6} {:>7} {:>6} {:>7} {:>6} {:>6}", "method", "scd", "steps", "rej", "rhs", "jac", "lu");
    let mut rows = Vec::new();
    for info in registry::methods() {
        let result = ivp.solve(info.name, 2.0, &opts);
        match &result {
            Ok(sol) => {
                let err = sol.y_final().iter().zip(REFERENCE).map(|(y, r)| ((y - r) / r).abs()).fold(0.0, f64::max);
                let s = &sol.stats;
                println!(
                    "{:<17} {:>6.2} {:>7} {:>6} {:>7} {:>6} {:>6}",
                    info.name,
                    -err.log10(),
                    s.steps,
                    s.rejected,
                    s.rhs_evals,
                    s.jac_evals,
                    s.lu_decomps
                );
            }
            // Explicit methods detect the stiffness and say so instead of crawling.
            Err(e) => println!("{:<17} failed: {e}", info.name),
        }
        rows.push((
            info.name,
            result.map(|sol| {
                let err = sol.y_final().iter().zip(REFERENCE).map(|(y, r)| ((y - r) / r).abs()).fold(0.0, f64::max);
                -err.log10()
            }),
        ));
    }
    rows
}

fn main() {
    run(1e-6);
}

#[test]
fn every_stiff_method_gets_digits_and_explicit_ones_refuse() {
    for (name, result) in run(1e-6) {
        let family = registry::method_info(name).unwrap().family;
        match (family, result) {
            // Explicit methods: the typed "problem is stiff" error, not a wrong answer.
            ("erk", r) => assert!(matches!(r, Err(SolverError::Stiff { .. })), "{name}: {r:?}"),
            // Stiff methods at rtol 1e-6: at least 3 correct digits of the reference.
            (_, Ok(scd)) => assert!(scd > 3.0, "{name}: {scd:.2} scd"),
            (_, Err(e)) => panic!("{name} failed: {e}"),
        }
    }
}
