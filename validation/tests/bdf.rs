//! Validation of `bdf` (solvers/src/methods/bdf): observed order at fixed order and
//! step, test-set accuracy (scd) against the published references, tolerance
//! proportionality, ROBER as a DAE, event location through the hybrid driver, and
//! Jacobian/LU reuse with exactly predictable counters.
//!
//! Run with `--nocapture` to see the measured tables.

use stickslip_models::{build_model, ModelInstance};
use stickslip_solvers::methods::bdf::{Bdf, BdfOptions};
use stickslip_solvers::{
    integrate_to, registry, run_hybrid, Direction, EventSet, HybridOptions, HybridSystem, OdeProblem, Options, Stats,
    Stepper, Transition,
};
use stickslip_validation::order::OrderStudy;
use stickslip_validation::problems::{
    Counting, DecayingRotation, LinearSystem, NonlinearIndex1Dae, ProtheroRobinson, Stripped,
};
use stickslip_validation::{max_relative_error, scd};

// ---------------------------------------------------------------------------------
// (1) Observed order at fixed order k and fixed step h.
// ---------------------------------------------------------------------------------

/// Fixed-order, fixed-step run of order `k` with `steps` steps over `[0, t_end]`.
///
/// Starting values: a `k`-step formula needs `y(-h), …, y(-k h)` besides `y(0)`; they
/// are taken from the exact solution (every problem used here has a closed form valid
/// for negative `t` too) and handed to [`Bdf::set_history`], which builds the Nordsieck
/// array from them. So the run is the pure order-`k` formula from its first step, and
/// the starting error is the interpolation error `O(h^(k+1))`, below the `O(h^k)`
/// global error being measured. Newton is iterated to rounding level in fixed-step
/// mode (module doc of `bdf`), so it does not pollute the slope either.
fn fixed_order_error<P: OdeProblem + 'static>(
    problem: P,
    exact: &dyn Fn(f64) -> Vec<f64>,
    k: usize,
    t_end: f64,
    steps: usize,
) -> f64 {
    let h = t_end / steps as f64;
    let y0 = exact(0.0);
    let opts = Options::new(1.0, 1.0).with_fixed_step(h);
    let mut s = Bdf::with_options(problem, 0.0, &y0, opts, BdfOptions::fixed(k)).unwrap();
    let past: Vec<f64> = (1..=k).flat_map(|i| exact(-(i as f64) * h)).collect();
    s.set_history(h, &past).unwrap();
    integrate_to(&mut s, t_end).unwrap();
    assert_eq!(s.stats().steps, steps, "order {k}: {steps} fixed steps asked");
    assert_eq!(s.stats().rejected, 0);
    assert_eq!(s.current_order(), k);
    let y_exact = exact(t_end);
    s.y().iter().zip(&y_exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

/// Step counts for order `k`: doubling from a start chosen so that the errors stay
/// between about 1e-2 and 1e-11 (asymptotic, yet above rounding).
fn step_counts(k: usize) -> Vec<usize> {
    let first = match k {
        1 => 64,
        2 => 32,
        3 => 32,
        4 => 32,
        _ => 32,
    };
    (0..4).map(|j| first << j).collect()
}

fn order_study<P: OdeProblem + 'static>(what: &str, make: impl Fn() -> P, exact: &dyn Fn(f64) -> Vec<f64>, t_end: f64) {
    for k in 1..=5 {
        let counts = step_counts(k);
        let hs: Vec<f64> = counts.iter().map(|&n| t_end / n as f64).collect();
        let errs: Vec<f64> = counts.iter().map(|&n| fixed_order_error(make(), exact, k, t_end, n)).collect();
        let s = OrderStudy::new(hs, errs);
        println!("bdf order {k} on {what}: {s}");
        assert!((s.slope - k as f64).abs() <= 0.3, "bdf order {k} on {what}: slope {:.3}\n{s}", s.slope);
    }
}

#[test]
fn observed_order_on_a_nonlinear_ode() {
    // problems::DecayingRotation: r = r0 e^{-t}, θ = ω r0² (1 - e^{-2t})/2, valid for all t.
    let p = DecayingRotation { omega: 1.0 };
    let y0 = p.y0();
    order_study("nonlinear rotation", move || p, &|t| p.exact(t, &y0), 1.0);
}

#[test]
fn observed_order_on_a_linear_system() {
    // problems::LinearSystem: y = S exp(Bt) S⁻¹ y0, valid for all t.
    let sys = LinearSystem::non_stiff();
    let y0 = sys.y0();
    order_study("linear system", LinearSystem::non_stiff, &|t| sys.exact(t, &y0), 2.0);
}

#[test]
fn observed_order_on_stiff_prothero_robinson() {
    // λ = -1e4, φ = sin: BDF is a multistep method, so no stage-order reduction;
    // the order k holds in the stiff regime |hλ| >> 1 as well.
    let p = ProtheroRobinson::new(-1e4);
    order_study("Prothero-Robinson lambda=-1e4", move || p, &|t| p.exact(t), 2.0);
}

#[test]
fn observed_order_on_an_index_one_dae() {
    // problems::NonlinearIndex1Dae: y1 = e^{sin t}, y2 = cos t, z = sin t (all t).
    // BDF on semi-explicit index-1 DAEs has order k in every component (Brenan,
    // Campbell & Petzold, Thm 3.1.1); the error is the max over all components.
    let d = NonlinearIndex1Dae;
    order_study("nonlinear index-1 DAE", || NonlinearIndex1Dae, &|t| d.exact(t), 1.0);
}

// ---------------------------------------------------------------------------------
// (2) Test-set accuracy and tolerance proportionality.
// ---------------------------------------------------------------------------------

fn model(name: &str) -> ModelInstance {
    build_model(name, &[]).unwrap_or_else(|e| panic!("model {name}: {e}"))
}

/// Tolerances as in testset.rs: atol = rtol · 1e-4, ROBER per component
/// `rtol · (1e-10, 1e-20, 1e-4)` (relative control on every component).
fn atol(model: &str, rtol: f64, n: usize) -> Vec<f64> {
    match model {
        "rober" | "rober-dae" => vec![rtol * 1e-10, rtol * 1e-20, rtol * 1e-4],
        _ => vec![rtol * 1e-4; n],
    }
}

/// `bdf` on model `name` over its published interval at `rtol`.
fn run(name: &str, rtol: f64) -> (Vec<f64>, Vec<f64>, Stats) {
    let inst = model(name);
    let reference = inst.reference.as_ref().unwrap_or_else(|| panic!("{name} has no reference")).y.clone();
    let opts = Options::new(rtol, 0.0).with_atol_vector(atol(name, rtol, inst.y0.len()));
    let mut s = registry::build("bdf", inst.problem, inst.t0, &inst.y0, opts).unwrap();
    integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("{name} with bdf at rtol {rtol:e}: {e}"));
    (s.y().to_vec(), reference, *s.stats())
}

/// Minimum scd required of `bdf` at rtol 1e-6, 1e-8, 1e-10.
///
/// Measured at exactly these tolerances: ROBER 5.38, 6.98, 8.62; HIRES 4.76, 6.77, 8.42;
/// VDPOL 4.75, 6.63, 8.03; OREGO 3.93, 6.11, 7.51 (with CVODE's Newton test, before the
/// `ρ/(1-ρ)` one: 5.16, 7.00, 8.63; 4.74, 6.41, 8.21; 4.70, 6.50, 8.37; 3.96, 6.99, 7.36).
/// A single tolerance is one sample of a noisy quantity: with CVODE's Newton test, over
/// rtol = (0.7, 0.8, …, 1.6) × each value the scd ranged over
/// ROBER 4.96-5.86, 6.95-7.03, 8.59-8.69; HIRES 4.40-4.80, 6.26-6.92, 8.14-8.48;
/// VDPOL 4.61-5.73, 6.33-6.64, 8.17-8.48; OREGO 3.74-5.17, 5.81-7.11, 7.25-8.37 (OREGO's
/// error is a phase error of its relaxation spikes). The bounds are 0.3 below the
/// lowest value of each band.
///
/// For comparison, established BDF codes run with the same tolerances (scipy 1.17 `BDF`
/// and `LSODA`, measured once for this table, not part of the tests) reach at rtol 1e-10:
/// ROBER 8.60 / 8.56, HIRES 8.55 / 9.05, VDPOL (BDF fails) / 8.71, OREGO 7.55 / 7.66,
/// with 1.1-3x the RHS calls of `bdf`; test-set.md: a good stiff solver reaches about
/// 8-9 scd at 1e-10. BDF codes are less accurate per tolerance than the one-step
/// methods (global errors of 10-600 rtol here against a few rtol for radau5/rodas5p):
/// the error is controlled per step, over thousands of steps.
fn min_scd(name: &str, rtol: f64) -> f64 {
    let table: [(&str, [f64; 3]); 4] = [
        ("rober", [4.6, 6.6, 8.3]),
        ("hires", [4.1, 5.9, 7.8]),
        ("vdpol", [4.3, 6.0, 7.8]),
        ("orego", [3.4, 5.5, 7.0]),
    ];
    let col = [1e-6, 1e-8, 1e-10].iter().position(|&r| r == rtol).expect("rtol is one of the table's");
    table.iter().find(|(n, _)| *n == name).map_or(f64::INFINITY, |(_, b)| b[col])
}

#[test]
fn scd_against_the_published_references() {
    // References: ROBER, HIRES, VDPOL from reference/test-set.md (Bari test set 2.3),
    // OREGO from the independent 40-digit reference of models/src/testset/orego.rs.
    for name in ["rober", "hires", "vdpol", "orego"] {
        for rtol in [1e-6, 1e-8, 1e-10] {
            let (y, r, st) = run(name, rtol);
            let d = scd(&y, &r);
            println!(
                "{name:>6} bdf rtol {rtol:.0e}: scd {d:5.2}  steps {:6} rejected {:4} rhs {:7} jac {:5} lu {:5} newton {:7} nfail {:3}",
                st.steps, st.rejected, st.rhs_evals, st.jac_evals, st.lu_decomps, st.newton_iters, st.newton_failures
            );
            let need = min_scd(name, rtol);
            assert!(d >= need, "{name} at rtol {rtol:e}: scd {d:.2} < {need:.2}; y = {y:?}");
        }
    }
}

/// Tolerance proportionality for one problem, from runs at rtol = 1e-4, 1e-5, …, 1e-10.
///
/// Proportionality is an upper bound, `error ≲ C rtol`: a run may be luckier than its
/// tolerance (an error that changes sign as rtol varies passes through zero), but never
/// much worse. So the test uses the envelope `E(rtol) = max` of the errors at `rtol` and
/// at every tighter tolerance of the sweep, and requires (i) `E` to fall strictly from
/// 1e-4 to 1e-6 to 1e-8 to 1e-10 and by at least 4 orders overall (as testset.rs asks of
/// the Rosenbrock methods), and (ii) `error <= 1500 rtol` for every rtol <= 1e-6.
///
/// Measured: HIRES and VDPOL fall like rtol (62 and 43 rtol at 1e-10), OREGO like about
/// rtol^0.9 but noisily (the phase error of its spikes: 10 to 600 rtol between 1e-8 and
/// 1e-10, see `min_scd`), ROBER like rtol^0.85 from 1e-7 on (7 to 24 rtol) with errors
/// of alternating sign above (the pointwise error need not fall monotonically there; an
/// earlier version of the code had 1.6e-4 at 1e-4, -2.7e-5 at 1e-5, 3.6e-10 at 1e-6 and
/// 6.9e-7 at 1e-7). The bound 1500 rtol is 2.5x the largest value of the noise bands.
fn tolerance_proportionality(name: &str) {
    let rtols: Vec<f64> = (4..=10).map(|k| 10f64.powi(-k)).collect();
    let errors: Vec<f64> = rtols
        .iter()
        .map(|&rtol| {
            let (y, r, _) = run(name, rtol);
            max_relative_error(&y, &r)
        })
        .collect();
    let envelope: Vec<f64> = (0..errors.len()).map(|k| errors[k..].iter().fold(0.0, |m: f64, &e| m.max(e))).collect();
    let digits: Vec<String> = errors.iter().map(|e| format!("{:.2}", -e.log10())).collect();
    let ratios: Vec<String> = errors.iter().zip(&rtols).map(|(e, r)| format!("{:.0}", e / r)).collect();
    println!("{name:>9} bdf: scd at rtol 1e-4..1e-10: {}; error/rtol: {}", digits.join(", "), ratios.join(", "));
    for k in [0, 2, 4] {
        assert!(
            envelope[k + 2] < envelope[k],
            "{name}: error envelope did not fall from rtol {:e} to {:e}: {errors:?}",
            rtols[k],
            rtols[k + 2]
        );
    }
    let gain = (envelope[0] / envelope[6]).log10();
    assert!(gain >= 4.0, "{name}: error fell by only {gain:.2} orders over rtol 1e-4..1e-10: {errors:?}");
    for (e, r) in errors.iter().zip(&rtols).skip(2) {
        assert!(*e <= 1500.0 * r, "{name} at rtol {r:e}: error {e:e} is more than 1500 rtol");
    }
}

#[test]
fn tolerance_proportionality_on_the_test_set() {
    for name in ["rober", "rober-dae", "hires", "vdpol", "orego"] {
        tolerance_proportionality(name);
    }
}

/// ROBER with a scalar atol far above `y1` and `y2` (their final values are 2e-8
/// and 8e-14): the tolerance lets them wander across zero, and below zero ROBER's
/// own flow diverges. Before the non-negativity declaration (CVODE's constraints)
/// bdf ended several of these runs at `y1 = -4.6e7` with success, others with
/// error-test underflow; CVODE 6.4.1 without constraints and `diffsol-bdf` still
/// do. Now every run of the matrix must finish with every component non-negative
/// and each within 3 times its local tolerance `rtol |y_ref| + atol` of the
/// published reference (reference/test-set.md); measured: at most 0.87 (rtol 1e-6,
/// atol 1e-3), most below 0.1. A blow-up misses the bound by 10 orders, the mass
/// drift of projecting every violation at once (tried: `y3` = 1.144 at rtol 1e-4,
/// atol 1e-3) by 40 times.
#[test]
fn rober_stays_non_negative_at_loose_absolute_tolerances() {
    let matrix = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6].into_iter().flat_map(|r| [1e-3, 1e-4, 1e-5, 1e-6].map(|a| (r, a)));
    for (rtol, atol) in matrix {
        let inst = model("rober");
        let reference = inst.reference.as_ref().unwrap().y.clone();
        let mut s = registry::build("bdf", inst.problem, inst.t0, &inst.y0, Options::new(rtol, atol)).unwrap();
        integrate_to(&mut s, inst.t_end).unwrap_or_else(|e| panic!("rtol {rtol:e} atol {atol:e}: {e}"));
        for (i, (&y, &r)) in s.y().iter().zip(&reference).enumerate() {
            let tol = rtol * r.abs() + atol;
            assert!(
                y >= 0.0 && (y - r).abs() <= 3.0 * tol,
                "rtol {rtol:e} atol {atol:e}: y{} = {y:e}, reference {r:e}",
                i + 1
            );
        }
    }
    // The declaration is what makes the difference: ignored (`bdf.nonnegative=false`,
    // as CVODE without constraints), the cell rtol 1e-4, atol 1e-6 blows up again.
    let inst = model("rober");
    let mut opts = Options::new(1e-4, 1e-6);
    opts.set("bdf.nonnegative", "false").unwrap();
    let mut s = registry::build("bdf", inst.problem, inst.t0, &inst.y0, opts).unwrap();
    integrate_to(&mut s, inst.t_end).unwrap();
    assert!(s.y()[0] < -1e6, "{:?}", s.y());
}

// ---------------------------------------------------------------------------------
// (3) ROBER as a DAE.
// ---------------------------------------------------------------------------------

/// The DAE form (y3 from y1 + y2 + y3 = 1) has the same solution as the ODE form, so
/// the two runs differ by the sum of their errors. Measured over rtol = (0.7..1.6) x
/// 1e-6: up to 15 rtol (each run's error is up to 11 rtol, of varying sign); around
/// 1e-8 and 1e-10: at most 1 rtol. Bounds: 30 rtol at 1e-6, 5 rtol below.
#[test]
fn rober_dae_agrees_with_rober() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let (ode, r, _) = run("rober", rtol);
        let (dae, _, st) = run("rober-dae", rtol);
        let diff = max_relative_error(&dae, &ode);
        println!(
            "rober-dae vs rober, rtol {rtol:.0e}: max rel difference {diff:.2e} ({:.1} rtol); DAE scd {:.2}, steps {}",
            diff / rtol,
            scd(&dae, &r),
            st.steps
        );
        let bound = if rtol >= 1e-6 { 30.0 } else { 5.0 };
        assert!(diff <= bound * rtol, "rtol {rtol:e}: DAE {dae:?} vs ODE {ode:?}");
    }
}

// ---------------------------------------------------------------------------------
// (4) Events through the hybrid driver.
// ---------------------------------------------------------------------------------

// The oscillator zero-crossing check runs for every registered method (bdf included)
// in solvers/tests/events.rs.

/// A switched system that reinitialises the stepper at every event: `y' = -y + u`
/// with `u` toggling between 0 and 2 whenever y crosses 1/2 or 3/2 (a relay with
/// hysteresis). Between switches the solution is `u + (y_s - u) e^{-(t - t_s)}`, so
/// the switching times are exact: from y(0) = 1/2 rising to 3/2 with u = 2 takes
/// ln 3, and falling back to 1/2 with u = 0 takes ln 3 too.
struct Relay {
    u: f64,
    switches: Vec<f64>,
}
impl OdeProblem for Relay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] + self.u;
    }
}
impl EventSet for Relay {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = if self.u > 0.0 { y[0] - 1.5 } else { 0.5 - y[0] };
    }
    fn direction(&self, _i: usize) -> Direction {
        Direction::Rising
    }
}
impl HybridSystem for Relay {
    type Mode = bool;
    fn mode(&self) -> bool {
        self.u > 0.0
    }
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<bool>> {
        self.switches.push(t);
        self.u = 2.0 - self.u;
        Ok(Transition::Switch(self.u > 0.0))
    }
}

#[test]
fn mode_switches_restart_bdf_at_order_one_and_stay_accurate() {
    let period = 3f64.ln();
    for rtol in [1e-8, 1e-10, 1e-12] {
        let p = Relay { u: 2.0, switches: Vec::new() };
        let mut s = registry::build("bdf", p, 0.0, &[0.5], Options::new(rtol, 1e-2 * rtol)).unwrap();
        let run = run_hybrid(&mut s, 20.0, &[], &HybridOptions::default()).unwrap();
        let sw = &s.problem().switches;
        assert_eq!(sw.len(), (20.0 / period) as usize, "{sw:?}");
        assert_eq!(run.switches.len(), sw.len());
        let errs: Vec<f64> = sw.iter().enumerate().map(|(i, &t)| t - (i + 1) as f64 * period).collect();
        let worst = errs.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
        println!(
            "bdf relay rtol {rtol:.0e}: {} switches, first error {:.2e} ({:.1} rtol), worst {worst:.2e} ({:.1} rtol), {} steps",
            sw.len(),
            errs[0],
            errs[0] / rtol,
            worst / rtol,
            s.stats().steps
        );
        // Measured: first switch 14-56 rtol, worst (after 18 restarts, each from the
        // located state, so the errors add up) 105-494 rtol. Bounds: 200 and 1000 rtol.
        assert!(errs[0].abs() <= 200.0 * rtol, "rtol {rtol:e}: first switch off by {:e}", errs[0]);
        assert!(worst <= 1000.0 * rtol, "rtol {rtol:e}: switch times {sw:?}");
    }
}

// ---------------------------------------------------------------------------------
// (5) Jacobian and LU reuse, exactly predictable counters.
// ---------------------------------------------------------------------------------

/// On `y' = A y` (constant Jacobian) the Jacobian is needed once: the reuse rules
/// (module doc) re-evaluate it only when it is 50 steps old at an LU rebuild, or when
/// Newton fails with it. So `jac_evals <= 1 + steps/50 + newton_failures`, far below
/// one per step.
///
/// Exact identity for the RHS count: each Newton run evaluates `f` at the predicted
/// point and after every non-final iteration, i.e. as many calls as iterations; the
/// start adds `f(t0, y0)` and one call of the initial-step estimate; a finite-difference
/// Jacobian adds `n` calls. With no Newton failures (none occur on this linear
/// problem, asserted), `rhs_evals = 2 + newton_iters + n · jac_evals(fd)`, and
/// `linear_solves = newton_iters`. All are checked against the calls the problem saw.
#[test]
fn jacobian_and_lu_are_reused_on_a_linear_problem() {
    for analytic in [true, false] {
        let sys = Stripped { inner: LinearSystem::new(0.5, 2.0, 1e4), jacobian: analytic, time_derivative: true };
        let y0 = [1.0, -0.5, 2.0];
        let mut s = Bdf::new(Counting::new(sys), 0.0, &y0, Options::new(1e-8, 1e-10)).unwrap();
        integrate_to(&mut s, 10.0).unwrap();
        let st = *s.stats();
        println!("bdf linear stiff (analytic J: {analytic}): {st:?}");
        let exact = LinearSystem::new(0.5, 2.0, 1e4).exact(10.0, &y0);
        let err = s.y().iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-6, "error {err:e}");
        assert_eq!(st.newton_failures, 0);
        assert!(st.jac_evals <= 1 + st.steps / 50, "{st:?}");
        assert!(st.jac_evals * 20 <= st.steps, "{st:?}");
        assert!(st.lu_decomps * 3 <= st.steps, "{st:?}");
        let fd_calls = if analytic { 0 } else { 3 * st.jac_evals };
        assert_eq!(st.rhs_evals, 2 + st.newton_iters + fd_calls, "{st:?}");
        assert_eq!(st.linear_solves, st.newton_iters);
        assert_eq!(s.problem().rhs_calls(), st.rhs_evals);
        if analytic {
            assert_eq!(s.problem().jac_calls(), st.jac_evals);
        }
    }
}

// ---------------------------------------------------------------------------------
// (6) No silent wrong answer at loose tolerances; the paper's model at its defaults
//     (issue 11).
// ---------------------------------------------------------------------------------

/// `bdf` through `registry::build` and `run_hybrid`, exactly as `paper-repro simulate`
/// runs a catalog model (scalar atol, the model's default end time).
fn simulate(name: &str, settings: &[(&str, &str)], rtol: f64, atol: f64) -> stickslip_solvers::Result<Vec<f64>> {
    let settings: Vec<(String, String)> = settings.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let inst = build_model(name, &settings).unwrap();
    let mut s = registry::build("bdf", inst.problem, inst.t0, &inst.y0, Options::new(rtol, atol)).unwrap();
    run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default())?;
    Ok(s.y().to_vec())
}

/// Largest `|y_i - ref_i| / (atol + rtol |ref_i|)`: the matrix criterion of issue 11
/// asks for at most 100.
fn tolerance_units(y: &[f64], reference: &[f64], rtol: f64, atol: f64) -> f64 {
    y.iter().zip(reference).map(|(a, r)| (a - r).abs() / (atol + rtol * r.abs())).fold(0.0, f64::max)
}

/// ROBER to t = 1e11 with a scalar atol (the CLI's default 1e-8 and 1e-6), where
/// `y1 ≈ 2e-8` at the end is controlled by atol alone. On the code before this test
/// (main at f001dfd) every case returned `y1` of -2e6 to -5e7 with success: the
/// corrector accepted iterates of a slowly converging Newton iteration (rates
/// 0.7-0.8 with a stale Jacobian) whose remaining error was about the error
/// tolerance; `y1` crossed zero near t = 5e10, and from negative `y1` the ODE's own
/// flow blows up (`y1' ≈ -4.8e-4 y1²` on the slow manifold). Expected values: the
/// published reference (models' ROBER reference, test-set.md); bound 100 tolerance
/// units per component, the matrix criterion.
#[test]
fn rober_at_loose_tolerances_stays_on_the_reference() {
    let cases = [
        ("rober", 1e-3, 1e-8),
        ("rober", 1e-8, 1e-8),
        ("rober-dae", 1e-3, 1e-8),
        ("rober-dae", 1e-7, 1e-8),
        ("rober-dae", 1e-9, 1e-8),
    ];
    for (name, rtol, atol) in cases {
        let reference = model(name).reference.unwrap().y;
        let y = simulate(name, &[], rtol, atol).unwrap_or_else(|e| panic!("{name} rtol {rtol:e} atol {atol:e}: {e}"));
        let units = tolerance_units(&y, &reference, rtol, atol);
        println!("bdf {name} rtol {rtol:.0e} atol {atol:.0e}: y = {y:?}, {units:.2} tolerance units");
        assert!(units <= 100.0, "{name} rtol {rtol:e} atol {atol:e}: y = {y:?}, {units:.3e} tolerance units");
    }
}

/// The grinder's phase II (cutting from t1 = 0.2 s) at the CLI's defaults and at the
/// tolerances where it failed before: the model declares its algebraic `z` exempt
/// from error control (`Phase2::suppressed_algebraic_components`) and bdf honours
/// that by default. Before (main at f001dfd): step-size underflow at t ≈ 0.2175 s
/// (falling law, rtol 1e-3 and 1e-6), Newton divergence (1e-4). (The Stribeck law at
/// rtol 1e-6 still fails, now reported as Newton divergence: repeated Newton failures
/// on `z` just after t = 0.2489 s cut the step to underflow.) Expected values: rodas5p at rtol 1e-11 (atol 1e-14) on the
/// same model, an independent one-step method that keeps `z` in its error test; bound
/// 100 tolerance units per component (the matrix criterion).
#[test]
fn grinder_phase2_at_the_cli_defaults() {
    let reference = |sets: &[(&str, &str)]| {
        let settings: Vec<(String, String)> = sets.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        let inst = build_model("grinder", &settings).unwrap();
        let mut s = registry::build("rodas5p", inst.problem, inst.t0, &inst.y0, Options::new(1e-11, 1e-14)).unwrap();
        run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default()).unwrap();
        s.y().to_vec()
    };
    let falling = [("phase", "2")];
    let stribeck = [("phase", "2"), ("friction", "stribeck")];
    let ref_falling = reference(&falling);
    let ref_stribeck = reference(&stribeck);
    type Settings<'a> = &'a [(&'a str, &'a str)];
    let cases: [(Settings, &[f64], f64); 5] = [
        (&falling, &ref_falling, 1e-6),
        (&falling, &ref_falling, 1e-3),
        (&falling, &ref_falling, 1e-4),
        (&falling, &ref_falling, 1e-10),
        (&stribeck, &ref_stribeck, 1e-5),
    ];
    for (sets, reference, rtol) in cases {
        let y = simulate("grinder", sets, rtol, 1e-8).unwrap_or_else(|e| panic!("grinder {sets:?} rtol {rtol:e}: {e}"));
        // z (index 7) is exempt from error control: compare the differential states.
        let units = tolerance_units(&y[..7], &reference[..7], rtol, 1e-8);
        println!("bdf grinder {sets:?} rtol {rtol:.0e}: {units:.2} tolerance units");
        assert!(units <= 100.0, "grinder {sets:?} rtol {rtol:e}: y = {y:?} vs {reference:?}");
    }
}

/// The one phase-II case of the matrix that bdf still fails (Stribeck law, `dae`,
/// rtol 1e-6, atol 1e-8): repeated Newton failures on `z` just after t = 0.2489 s cut
/// the step to underflow. Before (main at f001dfd) that was reported as a bare
/// "step size underflow"; the matrix criterion of issue 11 allows a failure only with
/// a typed error that names the cause. So: either the run is right (100 tolerance
/// units against rodas5p at 1e-11, as above) or it fails with the corrector's or the
/// error test's error and the time reached, never with `StepSizeUnderflow`.
#[test]
fn a_step_cut_to_underflow_names_its_cause() {
    let sets = [("phase", "2"), ("friction", "stribeck")];
    match simulate("grinder", &sets, 1e-6, 1e-8) {
        Ok(y) => {
            let settings: Vec<(String, String)> = sets.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            let inst = build_model("grinder", &settings).unwrap();
            let mut s =
                registry::build("rodas5p", inst.problem, inst.t0, &inst.y0, Options::new(1e-11, 1e-14)).unwrap();
            run_hybrid(&mut s, inst.t_end, &[], &HybridOptions::default()).unwrap();
            let units = tolerance_units(&y[..7], &s.y()[..7], 1e-6, 1e-8);
            assert!(units <= 100.0, "{units:.3e} tolerance units");
        }
        Err(e) => {
            println!("bdf grinder stribeck rtol 1e-6: {e}");
            assert!(
                matches!(
                    e,
                    stickslip_solvers::SolverError::NewtonDivergence { .. }
                        | stickslip_solvers::SolverError::ErrorTestFailures { .. }
                ),
                "{e:?}"
            );
            let t = e.time_reached().unwrap();
            assert!(t > 0.2 && t < 0.5, "t = {t}");
        }
    }
}
