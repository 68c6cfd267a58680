//! Validation of `radau5` (Radau IIA, 3 stages, order 5; solvers/src/methods/radau5):
//! observed orders against theory, accuracy on the stiff test set against published
//! references, tolerance proportionality, ROBER's DAE form against its ODE form, and
//! event location through the hybrid driver.
//!
//! Run with `--nocapture` to see every measured table.

use stickslip_models::{build_model, ModelInstance};
use stickslip_solvers::{integrate_to, registry, OdeProblem, Options, Stats, Stepper};
use stickslip_validation::order::{convergence_runs, OrderStudy};
use stickslip_validation::problems::{NonlinearIndex1Dae, ProtheroRobinson};
use stickslip_validation::{max_relative_error, scd};

const METHOD: &str = "radau5";
/// The tolerance on a fitted slope (DESIGN.md section 5).
const SLOPE_TOL: f64 = 0.3;

fn doubling(first: usize, count: u32) -> Vec<usize> {
    (0..count).map(|k| first << k).collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

type ErrorMeasure<'a> = dyn Fn(&[f64]) -> f64 + 'a;

/// Fixed-step runs with each step count on `[0, t_end]`, one study per error measure,
/// after checking that each run took exactly `N` steps and rejected none.
fn study<P: OdeProblem + 'static>(
    make: impl Fn() -> P,
    y0: &[f64],
    t_end: f64,
    step_counts: &[usize],
    errors: &[&ErrorMeasure<'_>],
) -> Vec<OrderStudy> {
    let runs = convergence_runs(METHOD, make, 0.0, y0, t_end, step_counts).unwrap();
    for r in &runs {
        assert_eq!(r.stats.steps, r.steps_asked, "N = {} fixed steps asked, {} taken", r.steps_asked, r.stats.steps);
        assert_eq!(r.stats.rejected, 0, "a fixed-step run rejected a step: {:?}", r.stats);
    }
    let hs: Vec<f64> = runs.iter().map(|r| r.h).collect();
    errors.iter().map(|e| OrderStudy::new(hs.clone(), runs.iter().map(|r| e(&r.y_end)).collect())).collect()
}

fn assert_slope(what: &str, s: &OrderStudy, expected: f64) {
    println!("radau5 {what}: expected {expected}, {s}");
    assert!(
        (s.slope - expected).abs() <= SLOPE_TOL,
        "radau5 on {what}: fitted slope {:.3}, expected {expected} ± {SLOPE_TOL}\n{s}",
        s.slope
    );
}

#[test]
fn order_5_on_non_stiff_prothero_robinson() {
    // λ = -1, |hλ| <= 1/2: the classical order 2s - 1 = 5 of Radau IIA (B(5), C(3), D(2)).
    // Measured: slope 4.99 (local slopes 4.97 .. 5.00), errors 4.7e-6 .. 4.7e-12.
    let exact = 2f64.sin();
    let err = |y: &[f64]| (y[0] - exact).abs();
    let s = study(|| ProtheroRobinson::new(-1.0), &[0.0], 2.0, &doubling(4, 5), &[&err]);
    assert_slope("Prothero-Robinson lambda=-1", &s[0], 5.0);
}

/// The leading error constant of Radau IIA on stiff Prothero–Robinson:
/// `K = Σ_j (A⁻¹)_{3j} Δ_j` with the stage defects `Δ_j = c_j⁴/24 - Σ_k a_jk c_k³/6`
/// (the `h⁴ φ⁽⁴⁾` term of `φ(t + c_j h) - φ(t) - h Σ_k a_jk φ'(t + c_k h)`), computed
/// from the closed-form coefficients. (It evaluates to -1/80.)
fn stiff_pr_constant() -> f64 {
    let s = 6f64.sqrt();
    let c = [(4.0 - s) / 10.0, (4.0 + s) / 10.0, 1.0];
    let a = [
        [(88.0 - 7.0 * s) / 360.0, (296.0 - 169.0 * s) / 1800.0, (-2.0 + 3.0 * s) / 225.0],
        [(296.0 + 169.0 * s) / 1800.0, (88.0 + 7.0 * s) / 360.0, (-2.0 - 3.0 * s) / 225.0],
        [(16.0 - s) / 36.0, (16.0 + s) / 36.0, 1.0 / 9.0],
    ];
    let a_inv_3 = inverse_last_row(&a);
    let delta: Vec<f64> =
        (0..3).map(|j| c[j].powi(4) / 24.0 - (0..3).map(|k| a[j][k] * c[k].powi(3)).sum::<f64>() / 6.0).collect();
    (0..3).map(|j| a_inv_3[j] * delta[j]).sum()
}

/// The last row of `a⁻¹` (cofactors / determinant).
fn inverse_last_row(a: &[[f64; 3]; 3]) -> [f64; 3] {
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    [
        (a[1][0] * a[2][1] - a[1][1] * a[2][0]) / det,
        -(a[0][0] * a[2][1] - a[0][1] * a[2][0]) / det,
        (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det,
    ]
}

#[test]
fn stiff_prothero_robinson_shows_stage_order_3() {
    // λ = -1e4 with h from 1/2 to 1/32: h|λ| from 5000 down to 312, all ≫ 1.
    //
    // Theory (Hairer & Wanner II, IV.15, B-convergence and the Prothero–Robinson
    // analysis): writing the stages as Y_j = φ(t + c_j h) + E_j, the stage equations are
    // E = (I - zA)⁻¹(e_n 1 - Δ), z = hλ, where Δ_j = φ(t + c_j h) - φ(t) - h Σ a_jk φ'(t + c_k h)
    // is O(h^{q+1}) with stage order q = 3 (C(3) holds, C(4) does not). Radau IIA is stiffly
    // accurate, so e_{n+1} = E_3, and for |z| → ∞, (I - zA)⁻¹ = -A⁻¹/z + O(z⁻²):
    // e_{n+1} = R(z) e_n + (1/z) e_3ᵀA⁻¹Δ + O(h⁴/z²). R(∞) = 0 (L-stable), so errors do
    // not accumulate: the global error is the last local error,
    //   e_N ≈ (h³/λ) · K · φ⁽⁴⁾(t_N),  K = Σ_j (A⁻¹)_{3j}(c_j⁴/24 - Σ_k a_jk c_k³/6)
    // (Δ_3 has no h⁴ term because of B(4); Δ_1, Δ_2 do). So the predicted order is
    // q = 3 (a reduction from 5), with an error proportional to 1/|λ|.
    //
    // Measured: slope 3.03 (local slopes 3.04 .. 3.02), K = -1/80, and the errors are
    // 0.96-0.98 times the prediction at every h (asserted within 10 %: the rest is the
    // O(1/z) and h⁵ φ⁽⁵⁾ terms); ten times stiffer gives 9.8-10.0 times smaller errors.
    let exact = 2f64.sin();
    let err = |y: &[f64]| (y[0] - exact).abs();
    let counts = doubling(4, 5);
    let k = stiff_pr_constant();
    println!("radau5: stiff PR constant K = {k:.6e}");
    assert!((k + 1.0 / 80.0).abs() < 1e-15, "K = {k}");
    let stiff = study(|| ProtheroRobinson::new(-1e4), &[0.0], 2.0, &counts, &[&err]);
    assert_slope("Prothero-Robinson lambda=-1e4", &stiff[0], 3.0);
    for (h, e) in stiff[0].hs.iter().zip(&stiff[0].errors) {
        // φ⁽⁴⁾ = sin, at the start of the last step (the defect is taken from there).
        let predicted = (k * h.powi(3) / 1e4 * (2.0 - h).sin()).abs();
        println!(
            "radau5: h = {h:.4}: error {e:.4e}, predicted h³|K φ⁽⁴⁾/λ| = {predicted:.4e}, ratio {:.3}",
            e / predicted
        );
        assert!((0.9..=1.1).contains(&(e / predicted)), "h = {h}: error {e:e} vs predicted {predicted:e}");
    }
    let stiffer = study(|| ProtheroRobinson::new(-1e5), &[0.0], 2.0, &counts, &[&err]);
    for ((h, e4), e5) in stiff[0].hs.iter().zip(&stiff[0].errors).zip(&stiffer[0].errors) {
        let ratio = e4 / e5;
        println!("radau5: h = {h:.4}: error(lambda=-1e4) / error(lambda=-1e5) = {ratio:.2}");
        assert!((5.0..=20.0).contains(&ratio), "h = {h}: error ratio {ratio} is not ~10");
    }
}

#[test]
fn order_5_in_both_components_of_an_index1_dae() {
    // Hairer & Wanner II, VI.1 (ε-embedding of RK methods) and VI.3: a Runge–Kutta method
    // of order p with invertible A and |R(∞)| < 1 gives y-errors O(h^p) on a
    // semi-explicit index-1 DAE; the z-error is O(h^min(p, q+1)) in general, but for a
    // stiffly accurate method (Radau IIA: b = last row of A) y_{n+1} and z_{n+1} are the
    // last stage, which satisfies the constraint 0 = g(y_{n+1}, z_{n+1}) exactly, so z is
    // a smooth function of y and inherits its O(h^p). Radau IIA with s = 3: p = 5 in
    // both y (components 0, 1) and z (component 2).
    //
    // Measured (h = 1/4 .. 1/64): slopes 4.99 (y) and 5.00 (z), local slopes 5.03 .. 4.91,
    // errors from 1.6e-6 down to 1.6e-12.
    let dae = NonlinearIndex1Dae;
    let y0 = dae.y0();
    let exact = dae.exact(2.0);
    let err_y = |y: &[f64]| max_abs_diff(&y[..2], &exact[..2]);
    let err_z = |y: &[f64]| (y[2] - exact[2]).abs();
    let s = study(|| dae, &y0, 2.0, &doubling(8, 5), &[&err_y, &err_z]);
    assert_slope("index-1 DAE, differential y", &s[0], 5.0);
    assert_slope("index-1 DAE, algebraic z", &s[1], 5.0);
}

fn model(name: &str) -> ModelInstance {
    build_model(name, &[]).unwrap_or_else(|e| panic!("model {name}: {e}"))
}

/// As in testset.rs: atol = rtol · 1e-4, ROBER per component.
fn atol(model: &str, rtol: f64, n: usize) -> Vec<f64> {
    match model {
        "rober" | "rober-dae" => vec![rtol * 1e-10, rtol * 1e-20, rtol * 1e-4],
        _ => vec![rtol * 1e-4; n],
    }
}

fn run(name: &str, rtol: f64) -> (Vec<f64>, Vec<f64>, Stats) {
    let inst = model(name);
    let reference = inst.reference.as_ref().unwrap_or_else(|| panic!("{name} has no reference")).y.clone();
    let opts = Options::new(rtol, 0.0).with_atol_vector(atol(name, rtol, inst.y0.len()));
    let mut s = registry::build(METHOD, inst.problem, inst.t0, &inst.y0, opts).unwrap();
    integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("{name} at rtol {rtol:e}: {e}"));
    (s.y().to_vec(), reference, *s.stats())
}

#[test]
fn scd_on_the_test_set() {
    // Required: at least 8 scd at rtol 1e-10 on every problem. Measured (rtol 1e-6, 1e-8,
    // 1e-10): ROBER 9.03, 11.55, 13.24; HIRES 7.13, 9.29, 11.71; VDPOL 8.41, 10.90, 13.02;
    // OREGO 7.25, 9.72, 12.24. The tolerances are used as given (RADAU5's internal mapping
    // rtol' = 0.1 rtol^(2/3) is not applied, see methods/radau5/mod.rs), so the O(h⁴)
    // estimate is held at rtol and the order-5 end values are 1-3 digits better. The bound
    // is set at 10, which keeps 1.7 digits of margin on the tightest case (HIRES) and
    // still fails long before the required 8 would.
    const MIN_SCD_AT_1E_10: f64 = 10.0;
    let mut low = Vec::new();
    for name in ["rober", "hires", "vdpol", "orego"] {
        for rtol in [1e-6, 1e-8, 1e-10] {
            let (y, reference, st) = run(name, rtol);
            let d = scd(&y, &reference);
            println!(
                "{name:>6} rtol {rtol:.0e}: scd {d:5.2}  steps {:5} rejected {:3} rhs {:6} jac {:5} lu {:5} \
                 solves {:6} newton {:6} (failures {})",
                st.steps,
                st.rejected,
                st.rhs_evals,
                st.jac_evals,
                st.lu_decomps,
                st.linear_solves,
                st.newton_iters,
                st.newton_failures
            );
            if rtol == 1e-10 && (d.is_nan() || d < MIN_SCD_AT_1E_10) {
                low.push(format!("{name}: scd {d:.2}"));
            }
        }
    }
    assert!(low.is_empty(), "below {MIN_SCD_AT_1E_10} scd at rtol 1e-10: {low:?}");
}

/// The error against the reference must fall at each step of rtol = 1e-4 .. 1e-10 and
/// by at least 4 orders overall (6 in theory, see testset.rs). Measured scd at rtol 1e-4,
/// 1e-6, 1e-8, 1e-10: ROBER 6.30, 9.03, 11.55, 13.24 (ROBER-DAE the same to 0.02), HIRES
/// 5.33, 7.13, 9.29, 11.71, VDPOL 5.85, 8.41, 10.90, 13.02, OREGO 4.86, 7.25, 9.72, 12.24:
/// gains of 6.4-7.4 orders (slightly more than proportional: the step-end error of the
/// order-5 method falls faster than the O(h⁴) estimate it is controlled by). Bound: 6.
#[test]
fn tolerance_proportionality() {
    let rtols = [1e-4, 1e-6, 1e-8, 1e-10];
    for name in ["rober", "rober-dae", "hires", "vdpol", "orego"] {
        let errors: Vec<f64> = rtols
            .iter()
            .map(|&rtol| {
                let (y, r, _) = run(name, rtol);
                max_relative_error(&y, &r)
            })
            .collect();
        let digits: Vec<String> = errors.iter().map(|e| format!("{:.2}", -e.log10())).collect();
        println!("{name:>9} radau5: scd at rtol 1e-4, 1e-6, 1e-8, 1e-10: {}", digits.join(", "));
        for (k, w) in errors.windows(2).enumerate() {
            assert!(
                w[1] < w[0],
                "{name}: error did not fall from rtol {:e} to {:e}: {errors:?}",
                rtols[k],
                rtols[k + 1]
            );
        }
        let gain = (errors[0] / errors[3]).log10();
        assert!(gain >= 6.0, "{name}: error fell by only {gain:.2} orders over rtol 1e-4..1e-10");
    }
}

/// Both forms must agree to 10 rtol (as for the Rosenbrock methods in testset.rs).
/// Measured: to 2e-15 .. 5e-15 relative, far closer than the tolerance: Radau IIA
/// preserves the linear invariant y1 + y2 + y3 of the ODE form exactly, and because
/// ROBER's Jacobian has zero column sums the simplified Newton iterates of the two forms
/// coincide too, so they compute the same discrete solution up to rounding.
#[test]
fn rober_dae_agrees_with_rober() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let (ode, ..) = run("rober", rtol);
        let (dae, ..) = run("rober-dae", rtol);
        let diff = max_relative_error(&dae, &ode);
        println!("radau5 rtol {rtol:.0e}: max relative difference DAE vs ODE {diff:.2e} ({:.1e} rtol)", diff / rtol);
        assert!(diff <= 10.0 * rtol, "rtol {rtol:e}: DAE {dae:?} vs ODE {ode:?}");
    }
}

// The oscillator zero-crossing check runs for every registered method (radau5 included)
// in solvers/tests/events.rs.

/// The accuracy bar of the stiff-method matrix: every component within
/// `100 (atol + rtol |ref|)` of the reference.
fn within_matrix_bar(y: &[f64], reference: &[f64], rtol: f64, atol: f64) -> f64 {
    y.iter().zip(reference).map(|(y, r)| (y - r).abs() / (atol + rtol * r.abs())).fold(0.0, f64::max)
}

#[test]
fn rober_at_loose_tolerances_stays_on_the_solution() {
    // Reference: the Test Set's y(1e11) (models/src/testset/rober.rs). At these tolerances
    // atol exceeds y1 (~1e-8) and y2 (~1e-13) at late times; with κ = 0.03 against the
    // tolerance the Newton error (~κ atol) exceeded the step's estimated error by 5-10x,
    // pushed y1 negative, and the negative branch of ROBER blows up (y1 = -3.8e6 at
    // rtol 1e-3, atol 1e-6 before the fix, exit 0). Measured after: at most 3.5e-7 of
    // the bar at (1e-2, 1e-5), (1e-3, 1e-6), (1e-4, 1e-4).
    let inst = model("rober");
    let reference = inst.reference.as_ref().unwrap().y.clone();
    for (rtol, atol) in [(1e-2, 1e-5), (1e-3, 1e-6), (1e-4, 1e-4)] {
        let inst = model("rober");
        let mut s = registry::build(METHOD, inst.problem, inst.t0, &inst.y0, Options::new(rtol, atol)).unwrap();
        integrate_to(&mut s, inst.t_end).unwrap();
        let w = within_matrix_bar(s.y(), &reference, rtol, atol);
        println!("radau5 ROBER rtol {rtol:.0e} atol {atol:.0e}: {:?}, {w:.2e} of the bar", s.y());
        assert!(w <= 1.0, "rtol {rtol:e} atol {atol:e}: {:?} vs {reference:?}", s.y());
    }
}

#[test]
fn rober_dae_with_atol_below_the_rounding_of_its_constraint() {
    // y3 comes from 0 = y1 + y2 + y3 - 1, whose rounding (~1.1e-16 with y1 ~ 1) is far
    // above atol = 1e-17 while y3 is small; before the rounding floor the error
    // estimate of y3 stayed at 6.3 for every h and Newton stalled at Θ = 0.5
    // (NewtonDivergence at t = 4.4e-5). Reference: the Test Set's y(1e11), the same
    // solution as the ODE form; the matrix bar with the atol asked for.
    let reference = model("rober-dae").reference.unwrap().y;
    for (rtol, atol) in [(1e-10, 1e-17), (1e-12, 1e-18), (1e-10, 1e-20)] {
        let inst = model("rober-dae");
        let mut s = registry::build(METHOD, inst.problem, inst.t0, &inst.y0, Options::new(rtol, atol)).unwrap();
        integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("rtol {rtol:e} atol {atol:e}: {e}"));
        let w = within_matrix_bar(s.y(), &reference, rtol, atol);
        println!("radau5 ROBER-DAE rtol {rtol:.0e} atol {atol:.0e}: {:?}, {w:.2e} of the bar", s.y());
        assert!(w <= 1.0, "rtol {rtol:e} atol {atol:e}: {:?} vs {reference:?}", s.y());
    }
}

#[test]
fn breakaway_against_a_strongly_falling_friction_law() {
    // F0 = 1e5 N with the falling law: at breakaway dF/dv = -F0 A B = -2.4e7 N s/m, a
    // growing mode λ ≈ +1.1e5 /s. The first step after the restart (h = 1e-4, hλ ≈ 11,
    // beyond the pole γ = 3.64 of the stability function) returned v1 < 0 with an
    // estimate of 0.84 (the embedded estimate vanishes for |hλ| → ∞ in every
    // direction), and the run died of step-size underflow at t = 4.989. The
    // expected switch times come from bdf, an independent method, at rtol 1e-8.
    let p = stickslip_models::grinder::params::GrinderParams {
        friction: stickslip_models::grinder::params::FrictionKind::Falling,
        f0: 1e5,
        ..Default::default()
    };
    let switches = |method: &str, rtol: f64| {
        let sys = stickslip_models::grinder::hybrid::GrinderHybrid::new(&p).unwrap();
        let n = sys.dim();
        let mut s = registry::build(method, sys, 0.0, &vec![0.0; n], Options::new(rtol, 1e-8 * rtol / 1e-6)).unwrap();
        let out = stickslip_solvers::run_hybrid(&mut s, 20.0, &[], &stickslip_solvers::HybridOptions::default())
            .unwrap_or_else(|e| panic!("{method}: {e}"));
        out.switches.iter().map(|w| w.t).collect::<Vec<f64>>()
    };
    let reference = switches("bdf", 1e-8);
    let got = switches(METHOD, 1e-6);
    println!("radau5 switches {got:?}\n   bdf switches {reference:?}");
    assert_eq!(got.len(), reference.len());
    assert!(got.len() >= 4, "{got:?}");
    for (a, b) in got.iter().zip(&reference) {
        assert!((a - b).abs() <= 1e-4, "switch at {a} vs bdf {b}");
    }
}

#[test]
fn rejections_are_error_test_or_newton_failures() {
    // Every rejection on these problems is an error-test failure or a Newton failure
    // (no singular matrix, no growing mode beyond the pole), so the two counters must
    // add up to `rejected`; VDPOL's jumps give error-test failures at every rtol.
    for name in ["vdpol", "hires", "orego"] {
        for rtol in [1e-4, 1e-8] {
            let (.., st) = run(name, rtol);
            println!("radau5 {name} rtol {rtol:.0e}: {st:?}");
            assert_eq!(st.rejected, st.error_test_failures + st.newton_failures, "{name} rtol {rtol:e}: {st:?}");
            if name == "vdpol" {
                assert!(st.error_test_failures > 0, "{st:?}");
            }
        }
    }
}
