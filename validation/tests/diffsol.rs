//! The diffsol adapters (`diffsol-bdf`, `diffsol-esdirk34`, `diffsol-trbdf2`, family
//! "diffsol") as peers of our own methods (DESIGN.md section 5, "cross-checks with
//! diffsol's BDF"): test-set accuracy on HIRES and ROBER (ODE and DAE form) against the
//! published references, agreement with rodas5p on the smooth grinder, zero crossings
//! and restarts through the hybrid driver, and plausible work counters.
//!
//! Tolerances as in testset.rs: atol = rtol · 1e-4 for HIRES, and for ROBER the vector
//! rtol · (1e-10, 1e-20, 1e-4), which makes the error test relative in every component.
//!
//! Run with `--nocapture` to see the measured tables (scd, steps, RHS, Jacobians, LUs).

use stickslip_models::build_model;
use stickslip_solvers::registry::{self, MethodInfo};
use stickslip_solvers::{integrate_to, run_hybrid, HybridOptions, OdeProblem, Options, SolverError, Stats, Stepper};
use stickslip_validation::scd;

fn diffsol_methods() -> Vec<&'static MethodInfo> {
    let ms: Vec<_> = registry::methods().filter(|m| m.family == "diffsol").collect();
    assert_eq!(
        ms.iter().map(|m| m.name).collect::<Vec<_>>(),
        ["diffsol-bdf", "diffsol-esdirk34", "diffsol-trbdf2"],
        "the diffsol adapters are not all registered"
    );
    ms
}

fn atol(model: &str, rtol: f64, n: usize) -> Vec<f64> {
    match model {
        "rober" | "rober-dae" => vec![rtol * 1e-10, rtol * 1e-20, rtol * 1e-4],
        _ => vec![rtol * 1e-4; n],
    }
}

/// Final state, reference and stats of `method` on test-set problem `name` at `rtol`.
fn run(name: &str, method: &str, rtol: f64) -> (Vec<f64>, Vec<f64>, Stats) {
    let inst = build_model(name, &[]).unwrap_or_else(|e| panic!("model {name}: {e}"));
    let reference = inst.reference.as_ref().unwrap_or_else(|| panic!("{name} has no reference")).y.clone();
    let opts = Options::new(rtol, 0.0).with_atol_vector(atol(name, rtol, inst.y0.len()));
    let mut s = registry::build(method, inst.problem, inst.t0, &inst.y0, opts).unwrap();
    integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("{name} with {method} at rtol {rtol:e}: {e}"));
    (s.y().to_vec(), reference, *s.stats())
}

/// Tolerances per method and the largest shortfall of scd below `-log10(rtol)` allowed.
///
/// Measured (scd at the rtols listed; HIRES / ROBER / ROBER-DAE; VDPOL and OREGO are
/// printed by the test and quoted below):
/// - diffsol-bdf, rtol 1e-6, 1e-8, 1e-10: 5.32 6.86 8.57 / 5.42 7.10 8.74 / 5.53 7.14 8.75,
///   shortfall at most 1.43 (HIRES at 1e-10); allowed 2.0.
/// - diffsol-esdirk34, same rtols: 4.14 5.69 8.29 / 5.18 6.68 8.19 / 5.18 6.68 8.19,
///   shortfall at most 2.31 (HIRES at 1e-8); allowed 3.0.
/// - diffsol-trbdf2 (second order: far more steps, and its global error falls short of
///   the tolerance more as rtol falls), rtol 1e-4, 1e-6, 1e-8: 2.09 3.40 4.83 / 3.13 4.52
///   5.82 / the same, shortfall at most 3.17 (HIRES at 1e-8); allowed 4.0.
fn accuracy_plan(method: &str) -> (&'static [f64], f64) {
    match method {
        "diffsol-bdf" => (&[1e-6, 1e-8, 1e-10], 2.0),
        "diffsol-esdirk34" => (&[1e-6, 1e-8, 1e-10], 3.0),
        "diffsol-trbdf2" => (&[1e-4, 1e-6, 1e-8], 4.0),
        other => panic!("no accuracy plan for {other}"),
    }
}

#[test]
fn test_set_to_published_accuracy() {
    let mut failures = Vec::new();
    for m in diffsol_methods() {
        let (rtols, shortfall) = accuracy_plan(m.name);
        for name in ["hires", "rober", "rober-dae", "vdpol", "orego"] {
            let mut digits = Vec::new();
            for &rtol in rtols {
                let (y, reference, st) = run(name, m.name, rtol);
                let d = scd(&y, &reference);
                println!(
                    "{name:>9} {:>16} rtol {rtol:.0e}: scd {d:5.2} ({} steps, {} rejected, {} rhs, {} jac, {} LU, {} Newton)",
                    m.name, st.steps, st.rejected, st.rhs_evals, st.jac_evals, st.lu_decomps, st.newton_iters
                );
                // OREGO's relaxation oscillation amplifies local errors more than the
                // other problems do (our bdf, too, reaches 7.36 there at 1e-10): half a
                // digit more is allowed on it (measured diffsol-bdf 4.37 / 6.20 / 7.80,
                // esdirk34 3.79 / 5.45 / 6.87, trbdf2 1.83 / 3.11 / 4.54).
                let min = -rtol.log10() - shortfall - if name == "orego" { 0.5 } else { 0.0 };
                if d.is_nan() || d < min {
                    failures.push(format!("{name} {} rtol {rtol:e}: scd {d:.2} < {min:.2}", m.name));
                }
                digits.push(d);
            }
            // Tolerance proportionality: more digits at every tighter tolerance.
            if digits.windows(2).any(|w| w[1].is_nan() || w[1] <= w[0]) {
                failures.push(format!("{name} {}: scd does not grow as rtol falls: {digits:?}", m.name));
            }
        }
    }
    // The published yardstick (reference/test-set.md): a good stiff solver reaches about
    // 8-9 scd at rtol 1e-10. diffsol's BDF does (measured 8.57 HIRES, 8.74 ROBER).
    for name in ["hires", "rober", "vdpol"] {
        let (y, reference, _) = run(name, "diffsol-bdf", 1e-10);
        let d = scd(&y, &reference);
        if d < 8.0 {
            failures.push(format!("{name} diffsol-bdf rtol 1e-10: scd {d:.2} < 8 (published range 8-9)"));
        }
    }
    assert!(failures.is_empty(), "test-set accuracy:\n{}", failures.join("\n"));
}

/// Phase-1 grinder with the smooth (tanh-regularised) slideway contact over its first
/// 0.05 s, by which time the table slides at about 0.48 mm/s. Reference: rodas5p at
/// rtol 1e-12, atol 1e-20. Every run uses atol = rtol · 1e-6 (the states are of size
/// 1e-7 m and 1e-4 m/s) and is measured by `max_i |y_i - ref_i| / (atol + rtol |ref_i|)`,
/// its global error in units of the local tolerance.
///
/// Measured at rtol 1e-6 / 1e-8: rodas5p 0.11 / 0.17, diffsol-bdf 1.0 / 1.35,
/// diffsol-esdirk34 2.05 / 6.3, diffsol-trbdf2 14.9 / 81 (a second-order method
/// accumulating a thousand steps of error). Allowed: 10 for rodas5p and diffsol-bdf, 30 for
/// diffsol-esdirk34, 300 for diffsol-trbdf2 — at least three times the measured value,
/// and far below the 1/rtol an unrelated solution would give.
#[test]
fn grinder_phase1_agrees_with_rodas5p() {
    let settings: Vec<(String, String)> = [("phase", "1"), ("contact", "smooth"), ("t_end", "0.05")]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let integrate = |method: &str, rtol: f64, atol: f64| -> (Vec<f64>, Stats) {
        let inst = build_model("grinder", &settings).unwrap();
        let mut s = registry::build(method, inst.problem, inst.t0, &inst.y0, Options::new(rtol, atol)).unwrap();
        integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("grinder with {method} at rtol {rtol:e}: {e}"));
        (s.y().to_vec(), *s.stats())
    };
    let (reference, _) = integrate("rodas5p", 1e-12, 1e-20);
    assert!(reference[1] > 1e-4, "the table should be sliding by t = 0.05 s: {reference:?}");
    let mut failures = Vec::new();
    for (method, allowed) in
        [("rodas5p", 10.0), ("diffsol-bdf", 10.0), ("diffsol-esdirk34", 30.0), ("diffsol-trbdf2", 300.0)]
    {
        for rtol in [1e-6, 1e-8] {
            let atol = rtol * 1e-6;
            let (y, st) = integrate(method, rtol, atol);
            let err =
                y.iter().zip(&reference).map(|(a, b)| (a - b).abs() / (atol + rtol * b.abs())).fold(0.0, f64::max);
            println!(
                "grinder {method:>16} rtol {rtol:.0e}: error {err:.2e} tolerances ({} steps, {} rhs, {} LU)",
                st.steps, st.rhs_evals, st.lu_decomps
            );
            if err.is_nan() || err > allowed {
                failures.push(format!("{method} rtol {rtol:e}: error {err:.2e} tolerances > {allowed}"));
            }
        }
    }
    assert!(failures.is_empty(), "grinder phase 1 against rodas5p:\n{}", failures.join("\n"));
}

// Zero crossings through the hybrid driver, with and without a restart at every root,
// are checked for every registered method (the adapters included) in
// solvers/tests/events.rs.

/// The counters are those of an implicit method with Jacobian reuse: every accepted step
/// costs at least one RHS call and one Newton iteration, every Newton iteration one
/// linear solve; the Jacobian is evaluated far less often than once per step; without an
/// analytic Jacobian every Jacobian costs `n` RHS calls more (our finite differences).
#[test]
fn stats_are_plausible() {
    for m in diffsol_methods() {
        let (_, _, st) = run("hires", m.name, 1e-8);
        println!("hires {:>16} rtol 1e-8: {st:?}", m.name);
        assert!(st.steps > 100, "{}: {st:?}", m.name);
        assert!(st.rejected < st.steps / 2, "{}: {st:?}", m.name);
        assert!(st.rhs_evals >= st.steps && st.newton_iters >= st.steps, "{}: {st:?}", m.name);
        assert!(st.linear_solves >= st.newton_iters, "{}: {st:?}", m.name);
        assert!(st.jac_evals >= 1 && 10 * st.jac_evals < st.steps, "{}: Jacobians not reused: {st:?}", m.name);
        assert!(st.lu_decomps >= st.jac_evals && st.lu_decomps <= st.steps + st.rejected + 1, "{}: {st:?}", m.name);
        assert!(st.newton_failures <= st.rejected, "{}: {st:?}", m.name);

        // HIRES has an analytic Jacobian; the same run through a wrapper without one
        // pays for finite differences in RHS calls.
        struct NoJac<P>(P);
        impl<P: OdeProblem> OdeProblem for NoJac<P> {
            fn dim(&self) -> usize {
                self.0.dim()
            }
            fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
                self.0.rhs(t, y, dy);
            }
        }
        let inst = build_model("hires", &[]).unwrap();
        let n = inst.y0.len();
        let opts = Options::new(1e-8, 0.0).with_atol_vector(atol("hires", 1e-8, n));
        let mut s = registry::build(m.name, NoJac(inst.problem), inst.t0, &inst.y0, opts).unwrap();
        integrate_to(&mut s, inst.t_end).unwrap();
        let fd = *s.stats();
        assert!(fd.rhs_evals >= fd.steps + (n + 1) * fd.jac_evals, "{}: {fd:?}", m.name);
        let steps_ratio = fd.steps as f64 / st.steps as f64;
        assert!((0.8..1.25).contains(&steps_ratio), "{}: FD {fd:?} vs analytic {st:?}", m.name);
    }
}

/// Phase-2 grinder in its main formulation (the `dae` work point, a semi-explicit
/// index-1 DAE) with exact stick–slip modes, through `run_hybrid` over 0.25 s: the table
/// starts stuck, breaks loose, enters the held branch of the friction law, and at
/// t1 = 0.2 s the cutting force starts, where the DAE is restarted from the state the
/// model projects (diffsol's own consistent initialisation does not converge there: the
/// cutting law has an infinite slope at zero relative speed, and the adapter then starts
/// from the projected state, as our own methods do). rtol 1e-6, atol 1e-10.
///
/// Measured against rodas5p: the slip and held-branch switches at 0.0475 s and
/// 0.055469 s agree to 8e-8 (BDF), 6e-7 (ESDIRK34), 3.8e-6 (TR-BDF2) relative (the later
/// plateau entry is tangential, ill-conditioned, and is not compared); final positions
/// and velocities to 5e-7, 9e-7, 5e-7. Allowed: 1e-4 for both (over 25 times the largest).
#[test]
fn grinder_phase2_dae_through_the_hybrid_driver() {
    let settings: Vec<(String, String)> =
        // The memory law (one slip, then sliding): the bounds below were measured with it;
        // the default falling law's repeated stick-slip is compared in grinder.rs.
        [("phase", "2"), ("t_end", "0.25"), ("friction", "paper")].iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let run = |method: &str| {
        let inst = build_model("grinder", &settings).unwrap();
        assert!(inst.problem.algebraic_components().iter().any(|&a| a), "phase 2 should be the DAE formulation");
        let mut s = registry::build(method, inst.problem, inst.t0, &inst.y0, Options::new(1e-6, 1e-10)).unwrap();
        let run = run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default())
            .unwrap_or_else(|e| panic!("grinder phase 2 with {method}: {e}"));
        (run.switches.iter().map(|w| w.t).collect::<Vec<f64>>(), s.y().to_vec(), *s.stats())
    };
    let (ref_switches, ref_y, _) = run("rodas5p");
    assert!(ref_switches.len() >= 3 && ref_switches.contains(&0.2), "{ref_switches:?}");
    for m in diffsol_methods() {
        let (switches, y, st) = run(m.name);
        println!(
            "grinder phase 2 {:>16}: switches {switches:?}, {} steps, {} rhs, {} LU",
            m.name, st.steps, st.rhs_evals, st.lu_decomps
        );
        assert!(switches.contains(&0.2), "{}: no restart at t1: {switches:?}", m.name);
        let switch_err = (0..2).map(|k| (switches[k] - ref_switches[k]).abs() / ref_switches[k]).fold(0.0, f64::max);
        let state_err = (0..4).map(|i| (y[i] - ref_y[i]).abs() / ref_y[i].abs()).fold(0.0, f64::max);
        println!("  relative to rodas5p: switches {switch_err:.1e}, final x1 v1 x2 v2 {state_err:.1e}");
        assert!(switch_err < 1e-4, "{}: switches {switches:?} vs {ref_switches:?}", m.name);
        assert!(state_err < 1e-4, "{}: final state {y:?} vs {ref_y:?}", m.name);
    }
}

/// Grinder phase II (falling law, `dae`) with a tight atol: at the cutting onset t1 =
/// 0.2 s the work-point balance `0 = r(t) F_st(vrel) - k3 (x3 - x4)` does not depend on
/// `z` (the ramp `r` is zero there), so diffsol's consistent initialisation meets a
/// singular Jacobian and the restart keeps the projected `z = 0`, about 1.5e-13 off the
/// solution just after t1 (`rho(t1) (v2 - vrel)`, `F_st(vrel) = (pi/2) k3 (v2 - vrel)`);
/// once atol is below that, every step from t1 fails diffsol's error test on `z`.
/// This is the problem's degeneracy met by an error test that diffsol cannot be told to
/// leave the algebraic components out of (it has no `IDASetSuppressAlg`): the run must
/// stop at t1 with a typed error, never a panic or an untyped one. Measured: ESDIRK34 and
/// TR-BDF2 40 consecutive error-test failures (diffsol's limit), BDF step-size underflow
/// (it accepts steps of ~1e-17 s, below the resolution of t = 0.2).
#[test]
fn grinder_phase2_tight_atol_stops_at_t1_with_a_typed_error() {
    let settings: Vec<(String, String)> = vec![("phase".into(), "2".into())];
    for m in diffsol_methods() {
        let inst = build_model("grinder", &settings).unwrap();
        let mut s = registry::build(m.name, inst.problem, inst.t0, &inst.y0, Options::new(1e-6, 1e-14)).unwrap();
        let err = run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default()).unwrap_err();
        assert_eq!(err.time_reached(), Some(0.2), "{}: {err}", m.name);
        match (m.name, &err) {
            ("diffsol-bdf", SolverError::StepSizeUnderflow { h, .. }) => assert!(*h < 1e-16, "{err}"),
            (_, SolverError::ErrorTestFailures { failures, .. }) => assert!(*failures >= 40, "{err}"),
            _ => panic!("{}: {err:?}", m.name),
        }
        let st = *s.stats();
        assert_eq!(st.rejected, st.error_test_failures + st.newton_failures, "{}: {st:?}", m.name);
    }
}

/// Grinder phase II (falling law, `dae`, the CLI's `simulate --model grinder --set
/// phase=2`) at rtol 1e-12 with the model's default atol (rtol · 1e-3 = 1e-15 in every
/// component, `ModelInstance::default_atol`), over 0.25 s (the cutting onset t1 = 0.2 s
/// is where every diffsol method stops on the full run; measured with the CLI, rtol 1e-12:
/// BDF step-size underflow with h = 9e-18, ESDIRK34 and TR-BDF2 40 error-test failures,
/// all at t = 0.2; at rtol 1e-10 (atol 1e-13) BDF and ESDIRK34 succeed and TR-BDF2 stops
/// the same way).
///
/// The diagnosis this test checks: the cause is the algebraic `z` in diffsol's error
/// test. At t1 the work-point balance does not depend on `z` (the cutting ramp is zero),
/// diffsol's consistent initialisation cannot move it, and the projected `z` is off by
/// about 1e-13, far above atol 1e-15, in every step from t1. The model declares `z` as
/// needing no error control (`suppressed_algebraic_components`, IDA's
/// `IDASetSuppressAlg`); diffsol has no such switch. So: with the default atol the run
/// stops at exactly t1 with a typed error, and the same run with only `z`'s atol raised
/// to 1e-8 (every other component still at 1e-15) succeeds past t1 and agrees with rodas5p
/// at the same tolerances. Measured, largest over the differential components: BDF 7.8e-10
/// relative (484 times atol + rtol |ref|), ESDIRK34 1.3e-8 (2.4e3), TR-BDF2 2.3e-7 (4.1e4):
/// diffsol's per-step error control gives a global error that is not proportional to the
/// tolerance (docs/methods.md, diffsol section), so agreement is asserted relative, at 1e-6
/// (over 4 times the largest; a wrong stick/slip sequence is off by order one).
#[test]
fn grinder_phase2_rtol_1e12_fails_at_t1_because_of_z_in_the_error_test() {
    let settings: Vec<(String, String)> = vec![("phase".into(), "2".into()), ("t_end".into(), "0.25".into())];
    let rtol = 1e-12;
    let inst = build_model("grinder", &settings).unwrap();
    let n = inst.y0.len();
    let z = inst.state_names.iter().position(|s| s == "z").expect("phase 2 has z");
    assert!(inst.problem.suppressed_algebraic_components()[z], "z should be declared suppressed");
    let default = inst.default_atol(rtol);
    let mut loose_z = vec![rtol * 1e-3; n];
    assert_eq!(default, stickslip_solvers::Atol::Scalar(rtol * 1e-3), "the model's default atol changed");
    loose_z[z] = 1e-8;
    let run = |method: &str, opts: Options| {
        let inst = build_model("grinder", &settings).unwrap();
        let mut s = registry::build(method, inst.problem, inst.t0, &inst.y0, opts).unwrap();
        let r = run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default());
        (r.map(|_| ()), s.y().to_vec())
    };
    let (ok, reference) = run("rodas5p", Options::new(rtol, 0.0).with_atol_vector(loose_z.clone()));
    ok.unwrap();
    for m in diffsol_methods() {
        let mut opts = Options::new(rtol, 0.0);
        opts.atol = default.clone();
        let (res, _) = run(m.name, opts);
        let err = res.expect_err(m.name);
        assert_eq!(err.time_reached(), Some(0.2), "{}: {err}", m.name);
        assert!(
            matches!(err, SolverError::ErrorTestFailures { .. } | SolverError::StepSizeUnderflow { .. }),
            "{}: {err:?}",
            m.name
        );
        let (res, y) = run(m.name, Options::new(rtol, 0.0).with_atol_vector(loose_z.clone()));
        res.unwrap_or_else(|e| panic!("{} with z's atol raised: {e}", m.name));
        let worst = (0..n)
            .filter(|&i| i != z)
            .map(|i| (y[i] - reference[i]).abs() / (loose_z[i] + rtol * reference[i].abs()))
            .fold(0.0, f64::max);
        let rel = (0..n)
            .filter(|&i| i != z)
            .map(|i| (y[i] - reference[i]).abs() / reference[i].abs().max(1e-12))
            .fold(0.0, f64::max);
        println!("{:>16}: {err}; with z's atol 1e-8: {worst:.2e} tolerances, {rel:.2e} relative from rodas5p", m.name);
        assert!(rel < 1e-6, "{}: {rel:e} relative off rodas5p", m.name);
    }
}
