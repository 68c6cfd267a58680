//! Test-set accuracy (DESIGN.md section 5): significant correct digits (scd) on
//! ROBER, HIRES, VDPOL, OREGO and POLLU against published or independently computed
//! references, ROBER's DAE form against its ODE form, and tolerance proportionality.
//!
//! Tolerances: each model's own default rule (`ModelInstance::default_atol`, the
//! one rule the CLI, the studies and the benches use): atol = rtol · 1e-4 for HIRES,
//! VDPOL and OREGO (the usual choice for scd tables, reference/test-set.md). ROBER
//! ends with y1 ≈ 2e-8 and y2 ≈ 8e-14, and scd asks for relative accuracy in every
//! component, so its atol is the vector `rtol · (1e-10, 1e-20, 1e-4)`: each entry is
//! rtol times a scale far below that component's final size, so the error test is
//! relative in every component.
//!
//! Run with `--nocapture` to see the measured tables.

use stickslip_models::{build_model, run_model, ModelInstance};
use stickslip_solvers::registry::{self, MethodInfo};
use stickslip_solvers::{integrate_to, Options, Stats, Stepper};
use stickslip_validation::problems::LinearSystem;
use stickslip_validation::{max_relative_error, scd};

fn rosenbrock_methods() -> Vec<&'static MethodInfo> {
    let ms: Vec<_> = registry::methods().filter(|m| m.family == "rosenbrock").collect();
    assert!(!ms.is_empty(), "no Rosenbrock method registered");
    ms
}

fn model(name: &str) -> ModelInstance {
    build_model(name, &[]).unwrap_or_else(|e| panic!("model {name}: {e}"))
}

/// Integrates model `name` (default parameters) over its published interval with
/// `method` at `rtol` and the model's default atol, through the one run path;
/// returns the final state, the reference and the stats.
fn run(name: &str, method: &str, rtol: f64) -> (Vec<f64>, Vec<f64>, Stats) {
    let inst = model(name);
    let reference = inst.reference.as_ref().unwrap_or_else(|| panic!("{name} has no reference")).y.clone();
    let opts = inst.default_options(rtol);
    let r = run_model(inst, method, opts, &[], false)
        .unwrap_or_else(|e| panic!("{name} with {method} at rtol {rtol:e}: {e}"));
    (r.final_state, reference, r.stats)
}

#[test]
fn references_are_the_numbers_printed_in_test_set_md() {
    // Re-typed by hand from /work/shared/reference/test-set.md (Test Set for IVP
    // Solvers, Bari, release 2.3), together with the set-up printed there, so that a
    // typo in the models crate cannot pass unnoticed.
    let rober = [0.2083340149701255e-7, 0.8333360770334713e-13, 0.9999999791665050];
    let hires = [
        0.7371312573325668e-3,
        0.1442485726316185e-3,
        0.5888729740967575e-4,
        0.1175651343283149e-2,
        0.2386356198831331e-2,
        0.6238968252742796e-2,
        0.2849998395185769e-2,
        0.2850001604814231e-2,
    ];
    let vdpol = [0.1706167732170483e1, -0.8928097010247975];
    let cases: [(&str, &[f64], &[f64], f64); 4] = [
        ("rober", &rober, &[1.0, 0.0, 0.0], 1e11),
        ("rober-dae", &rober, &[1.0, 0.0, 0.0], 1e11),
        ("hires", &hires, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057], 321.8122),
        ("vdpol", &vdpol, &[2.0, 0.0], 2.0),
    ];
    for (name, reference, y0, t_end) in cases {
        let inst = model(name);
        assert_eq!(inst.reference.as_ref().unwrap().y, reference, "{name}: reference");
        assert_eq!(inst.y0, y0, "{name}: y0");
        assert_eq!((inst.t0, inst.t_end), (0.0, t_end), "{name}: interval");
    }
}

#[test]
fn scd_on_rober_hires_vdpol_at_rtol_1e_10() {
    // Required: at least 6.5 scd with rodas5p and rodas4 at rtol 1e-10. The bound is
    // set higher, at 9: test-set.md says a good stiff solver reaches "about 8-9 scd"
    // there, and we measured 10.6-12.4 (rodas4: ROBER 11.7, HIRES 12.4, VDPOL 11.0;
    // rodas5p: ROBER 11.1, HIRES 11.6, VDPOL 10.7), so 9 leaves 1.6 digits of margin
    // and still catches a loss of accuracy long before 6.5 would.
    const MIN_SCD: f64 = 9.0;
    for name in ["rober", "hires", "vdpol"] {
        for method in ["rodas5p", "rodas4"] {
            let (y, reference, stats) = run(name, method, 1e-10);
            let d = scd(&y, &reference);
            println!(
                "{name:>6} {method:>8} rtol 1e-10: scd {d:.2} ({} steps, {} rejected)",
                stats.steps, stats.rejected
            );
            assert!(d >= MIN_SCD, "{name} with {method}: scd {d:.2} < {MIN_SCD}; y = {y:?}");
        }
    }
}

/// POLLU (20 species) against the test set's published reference at t = 60, with
/// every own stiff method from loose to tight tolerances: each component within
/// 100 (atol + rtol |ref|) (the reliability bound; with the default atol = rtol·1e-4
/// O1D, at 4e-18, is an absolute-error component, as in the test set's own
/// mixed-error tables), and the error falling as rtol falls.
#[test]
fn pollution_against_its_published_reference() {
    for method in registry::methods().filter(|m| matches!(m.family, "rosenbrock" | "radau" | "bdf")) {
        let mut worst_prev = f64::INFINITY;
        for rtol in [1e-4, 1e-7, 1e-10] {
            let (y, reference, stats) = run("pollution", method.name, rtol);
            let atol = rtol * 1e-4;
            let worst =
                y.iter().zip(&reference).map(|(a, r)| (a - r).abs() / (atol + rtol * r.abs())).fold(0.0, f64::max);
            let digits = scd(&y[..15], &reference[..15]).min(scd(&y[16..], &reference[16..]));
            println!(
                "pollution {:>8} rtol {rtol:e}: worst {worst:.2} bounds, scd (without O1D) {digits:.2}, {} steps, {} LUs",
                method.name, stats.steps, stats.lu_decomps
            );
            assert!(worst <= 100.0, "{} at rtol {rtol:e}: {worst:.1} x (atol + rtol |ref|)", method.name);
            assert!(worst * rtol < worst_prev, "{}: no gain at rtol {rtol:e}", method.name);
            worst_prev = worst * rtol;
        }
    }
}

#[test]
fn orego_against_its_independent_reference() {
    // OREGO has no table in test-set.md. Its reference was computed for this project
    // with an independent code (models/src/testset/orego.rs documents it: Radau IIA
    // in 40-digit arithmetic, validation/reference/orego_reference.py); the instance
    // says so in its source string. Required: at least 6 scd with rodas5p at rtol
    // 1e-10. Measured: rodas5p 11.2, rodas4 10.4; the bound is set at 9 for both, as
    // for the other problems (same margin argument).
    let inst = model("orego");
    let reference = inst.reference.as_ref().expect("orego carries a reference at t_end = 360");
    assert_eq!((inst.t0, inst.t_end, inst.y0.as_slice()), (0.0, 360.0, &[1.0, 2.0, 3.0][..]));
    assert!(reference.source.contains("orego_reference.py"), "provenance: {}", reference.source);
    // The value distributed with the Bari test set (quoted in orego.rs and in Hairer's
    // test data; computed there in double precision) must agree with the independent
    // reference to well over the digits asked of the solvers below: orego.rs reports
    // 12.8 digits, we require 12.
    let bari = [0.1000814870318523e1, 0.1228178521549917e4, 0.1320554942846706e3];
    let agreement = scd(&bari, &reference.y);
    assert!(agreement >= 12.0, "independent OREGO reference and the Bari value agree to only {agreement:.2} digits");
    for method in ["rodas5p", "rodas4"] {
        let (y, r, stats) = run("orego", method, 1e-10);
        let d = scd(&y, &r);
        println!(" orego {method:>8} rtol 1e-10: scd {d:.2} ({} steps, {} rejected)", stats.steps, stats.rejected);
        assert!(d >= 9.0, "orego with {method}: scd {d:.2} < 9; y = {y:?}");
    }
}

#[test]
fn rober_dae_agrees_with_rober() {
    // The DAE form (y3 from y1 + y2 + y3 = 1) has the same solution as the ODE form.
    // With tolerance-proportional control each run's relative error in every component
    // is C · rtol with C of order one (measured: scd >= -log10(rtol) - 0.3 for both
    // forms at rtol 1e-6..1e-10), so the two final states must agree to about
    // 2 C rtol; we require 10 rtol, component by component (relative).
    for m in rosenbrock_methods() {
        let rtols: &[f64] = if m.order >= 4 { &[1e-6, 1e-8, 1e-10] } else { &[1e-6, 1e-8] };
        for &rtol in rtols {
            let (ode, ..) = run("rober", m.name, rtol);
            let (dae, ..) = run("rober-dae", m.name, rtol);
            let diff = max_relative_error(&dae, &ode);
            println!(
                "{:>8} rtol {rtol:.0e}: max relative difference DAE vs ODE {diff:.2e} ({:.1e} rtol)",
                m.name,
                diff / rtol
            );
            assert!(diff <= 10.0 * rtol, "{} rtol {rtol:e}: DAE {dae:?} vs ODE {ode:?}", m.name);
        }
    }
}

/// Tolerance proportionality for one problem: for every Rosenbrock method the
/// error against the reference must fall at each step of rtol = 1e-4, 1e-6, 1e-8,
/// 1e-10 and by at least 4 orders of magnitude overall.
///
/// Theory: with local error control the global error is, to leading order,
/// proportional to rtol (Hairer, Nørsett & Wanner I, II.4 and its tolerance
/// proportionality discussion), i.e. 6 orders over this range. At rtol 1e-4 the
/// runs are not yet in that regime (the controller's safety factors and rejections
/// dominate, and some components have barely one digit), so the full 6 is not
/// reached everywhere. Measured minimum over problems and methods: 4.4 orders (HIRES
/// with ros3p: scd 5.2 -> 9.6); the others gained 4.7-7.5. The bound is 4.
fn tolerance_proportionality(name: &str) {
    let rtols = [1e-4, 1e-6, 1e-8, 1e-10];
    for m in rosenbrock_methods() {
        let errors: Vec<f64> = rtols
            .iter()
            .map(|&rtol| {
                let (y, r, _) = run(name, m.name, rtol);
                max_relative_error(&y, &r)
            })
            .collect();
        let digits: Vec<String> = errors.iter().map(|e| format!("{:.2}", -e.log10())).collect();
        println!("{name:>9} {:>8}: scd at rtol 1e-4, 1e-6, 1e-8, 1e-10: {}", m.name, digits.join(", "));
        for (k, w) in errors.windows(2).enumerate() {
            assert!(
                w[1] < w[0],
                "{name} with {}: error did not fall from rtol {:e} to {:e}: {errors:?}",
                m.name,
                rtols[k],
                rtols[k + 1]
            );
        }
        let gain = (errors[0] / errors[3]).log10();
        assert!(gain >= 4.0, "{name} with {}: error fell by only {gain:.2} orders over rtol 1e-4..1e-10", m.name);
    }
}

#[test]
fn tolerance_proportionality_rober() {
    tolerance_proportionality("rober");
}

#[test]
fn tolerance_proportionality_rober_dae() {
    tolerance_proportionality("rober-dae");
}

#[test]
fn tolerance_proportionality_hires() {
    tolerance_proportionality("hires");
}

#[test]
fn tolerance_proportionality_vdpol() {
    tolerance_proportionality("vdpol");
}

#[test]
fn tolerance_proportionality_orego() {
    tolerance_proportionality("orego");
}

#[test]
fn error_control_works_on_a_linear_autonomous_system() {
    // problems::LinearSystem over [0, 10] with atol = 1e-3 rtol (the solution is of
    // size one), exact solution S exp(Bt) S⁻¹ y0. An error-controlled run must deliver
    // an error of the order of the tolerance: we require <= 10 rtol (measured: rodas4
    // 3.9e-3 rtol, rodas5p 9e-5..1e-3 rtol).
    //
    // ros3p included: its published embedded pair shares the main formula's stability
    // function, so its estimate was identically zero here (a handful of maximal-growth
    // steps whatever rtol); the estimate now uses a fourth stage
    // (solvers/src/methods/rosenbrock/ros3p.rs) and must control the error like the others.
    let sys = LinearSystem::non_stiff();
    let y0 = sys.y0();
    let exact = sys.exact(10.0, &y0);
    let mut wrong = Vec::new();
    for m in rosenbrock_methods() {
        for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
            let mut s =
                registry::build(m.name, LinearSystem::non_stiff(), 0.0, &y0, Options::new(rtol, 1e-3 * rtol)).unwrap();
            integrate_to(&mut s, 10.0).unwrap();
            let err = s.y().iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            println!(
                "{:>8} rtol {rtol:.0e}: error {err:.2e} ({:.2e} rtol), {} steps",
                m.name,
                err / rtol,
                s.stats().steps
            );
            if err > 10.0 * rtol {
                wrong.push(format!("{} rtol {rtol:e}: error {err:.3e} in {} steps", m.name, s.stats().steps));
            }
        }
    }
    assert!(wrong.is_empty(), "error not controlled on a linear autonomous system:\n{}", wrong.join("\n"));
}
