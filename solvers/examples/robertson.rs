//! Robertson's chemical kinetics (the stiff test problem ROBER) from closures, as an
//! ODE and as an index-1 DAE with a singular mass matrix, solved to the test set's
//! end time t = 1e11 and compared with its published reference.
//!
//! Run with `cargo run --release --example robertson`.

use stickslip_solvers::{DenseMatrix, Ivp, OdeBuilder, OdeProblem, Options, SolveOptions};

/// Reference at t = 1e11 (Test Set for IVP Solvers, Bari, release 2.3: ROBER).
const REFERENCE: [f64; 3] = [0.2083340149701255e-7, 0.8333360770334713e-13, 0.9999999791665050];
const T_END: f64 = 1e11;

/// The first two rate equations, shared by both forms.
fn kinetics(y: &[f64], dy: &mut [f64]) {
    dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
    dy[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1];
}

/// Their Jacobian rows.
fn kinetics_jacobian(y: &[f64], j: &mut DenseMatrix) {
    j[(0, 0)] = -0.04;
    j[(0, 1)] = 1e4 * y[2];
    j[(0, 2)] = 1e4 * y[1];
    j[(1, 0)] = 0.04;
    j[(1, 1)] = -1e4 * y[2] - 6e7 * y[1];
    j[(1, 2)] = -1e4 * y[1];
}

/// `y3' = 3e7 y2²`.
fn ode() -> Ivp<impl OdeProblem + Clone + 'static> {
    OdeBuilder::new()
        .init(0.0, [1.0, 0.0, 0.0])
        .rhs(|_t, y, dy| {
            kinetics(y, dy);
            dy[2] = 3e7 * y[1] * y[1];
        })
        .jacobian(|_t, y, j| {
            kinetics_jacobian(y, j);
            j[(2, 1)] = 6e7 * y[1];
        })
        .autonomous()
        .build()
        .expect("a consistent problem")
}

/// `0 = y1 + y2 + y3 - 1` instead: the third row of the mass matrix is zero.
fn dae() -> Ivp<impl OdeProblem + Clone + 'static> {
    OdeBuilder::new()
        .init(0.0, [1.0, 0.0, 0.0])
        .rhs(|_t, y, dy| {
            kinetics(y, dy);
            dy[2] = y[0] + y[1] + y[2] - 1.0;
        })
        .jacobian(|_t, y, j| {
            kinetics_jacobian(y, j);
            j[(2, 0)] = 1.0;
            j[(2, 1)] = 1.0;
            j[(2, 2)] = 1.0;
        })
        .mass_diagonal([1.0, 1.0, 0.0])
        .autonomous()
        .build()
        .expect("a consistent problem")
}

/// Largest relative error against the reference.
fn max_relative_error(y: &[f64]) -> f64 {
    y.iter().zip(REFERENCE).map(|(a, r)| ((a - r) / r).abs()).fold(0.0, f64::max)
}

/// Solves one form with three stiff methods, prints a row each; returns the worst
/// relative error.
fn report<P: OdeProblem + Clone + 'static>(form: &str, ivp: &Ivp<P>, opts: &Options) -> f64 {
    let mut worst: f64 = 0.0;
    for method in ["rodas5p", "radau5", "bdf"] {
        let sol = ivp.solve(method, T_END, &SolveOptions::from_options(opts.clone())).expect("solved");
        let y = sol.y_final();
        let err = max_relative_error(y);
        worst = worst.max(err);
        println!(
            "{form:<5} {method:<8} {:>14.6e} {:>14.6e} {:>14.10} {err:>8.1e} {:>7}",
            y[0], y[1], y[2], sol.stats.steps
        );
    }
    worst
}

/// Solves both forms; returns the worst relative error.
fn run() -> f64 {
    let rtol = 1e-8;
    // y2 is about 1e-13 at the end: each component gets its own absolute tolerance.
    let opts = Options::new(rtol, 0.0).with_atol_vector(vec![rtol * 1e-10, rtol * 1e-20, rtol * 1e-4]);
    println!("{:<5} {:<8} {:>14} {:>14} {:>14} {:>8} {:>7}", "form", "method", "y1", "y2", "y3", "rel.err", "steps");
    report("ode", &ode(), &opts).max(report("dae", &dae(), &opts))
}

fn main() {
    let worst = run();
    println!("worst relative error against the published reference: {worst:.1e}");
}

#[test]
fn robertson_reaches_the_reference() {
    // At rtol 1e-8 every method is within 1e-4 relative of the published values.
    assert!(run() < 1e-4);
}
