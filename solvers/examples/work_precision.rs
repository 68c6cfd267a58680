//! A work-precision loop over the registry: every method on the Prothero–Robinson
//! problem `y' = lambda (y - sin t) + cos t`, `y(0) = 0`, whose exact solution is
//! `y = sin t` for any `lambda` (stiff for `lambda = -1e4`), at tolerances 1e-3 to
//! 1e-10. Prints significant correct digits at t = 10 against the work done.
//!
//! Run with `cargo run --release --example work_precision`.

use stickslip_solvers::{registry, Ivp, OdeBuilder, OdeProblem, SolveOptions};

const LAMBDA: f64 = -1e4;
const T_END: f64 = 10.0;

fn prothero_robinson() -> Ivp<impl OdeProblem + Clone + 'static> {
    OdeBuilder::new()
        .init(0.0, [0.0])
        .rhs(|t, y, dy| dy[0] = LAMBDA * (y[0] - t.sin()) + t.cos())
        .jacobian(|_t, _y, j| j[(0, 0)] = LAMBDA)
        .time_derivative(|t, _y, d| d[0] = -LAMBDA * t.cos() - t.sin())
        .build()
        .expect("a consistent problem")
}

/// `(method, rtol, scd, rhs evaluations, LU decompositions)`; failures are printed
/// and left out.
fn run() -> Vec<(&'static str, f64, f64, usize, usize)> {
    let ivp = prothero_robinson();
    let exact = T_END.sin();
    let mut rows = Vec::new();
    println!("{:<17} {:>7} {:>6} {:>7} {:>7} {:>6}", "method", "rtol", "scd", "steps", "rhs", "lu");
    for info in registry::methods() {
        for k in 3..=10 {
            let rtol = 10f64.powi(-k);
            match ivp.solve(info.name, T_END, &SolveOptions::new(rtol, rtol * 1e-2)) {
                Ok(sol) => {
                    let scd = -((sol.y_final()[0] - exact) / exact).abs().log10();
                    let s = sol.stats;
                    println!(
                        "{:<17} {rtol:>7.0e} {scd:>6.2} {:>7} {:>7} {:>6}",
                        info.name, s.steps, s.rhs_evals, s.lu_decomps
                    );
                    rows.push((info.name, rtol, scd, s.rhs_evals, s.lu_decomps));
                }
                Err(e) => println!("{:<17} {rtol:>7.0e} failed: {e}", info.name),
            }
        }
    }
    rows
}

fn main() {
    run();
}

#[test]
fn own_stiff_methods_stay_within_the_tolerance_bound() {
    // The exact solution is the reference: every own stiff method's error at t = 10
    // is within 100 (atol + rtol |y|) at every tolerance (the reliability bound of
    // validation/tests/reliability.rs), and the tightest tolerance is more accurate
    // than the loosest. (diffsol's esdirk34 and trbdf2 are not held to it: on this
    // problem they miss it at rtol 1e-3 and 1e-4, by up to 4.6x; see docs/library.md.)
    let rows = run();
    let exact = T_END.sin().abs();
    for info in registry::methods().filter(|m| matches!(m.family, "rosenbrock" | "radau" | "bdf")) {
        let mine: Vec<_> = rows.iter().filter(|r| r.0 == info.name).collect();
        assert_eq!(mine.len(), 8, "{}: every tolerance solved", info.name);
        for r in &mine {
            let err = exact * 10f64.powf(-r.2);
            let bound = 100.0 * (r.1 * 1e-2 + r.1 * exact);
            assert!(err <= bound, "{} at rtol {:e}: error {err:.1e} above {bound:.1e}", info.name, r.1);
        }
        assert!(mine[7].2 > mine[0].2, "{}: no gain from 1e-3 to 1e-10", info.name);
    }
}
