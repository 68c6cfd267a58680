//! The grinder table of the paper as an exact stick–slip hybrid system
//! (`models/src/grinder/hybrid.rs`; `docs/model.md` "Exact stick and slip" and
//! "The memory law as modes").
//!
//! Where the expected values come from is said in each test. Two facts shape the
//! choice of cases (both derived in docs/model.md):
//! - With the paper's memory law (`friction=paper`) and the paper's drive damping
//!   `c1 = 1.5e5 N s/m`, the table slips once and then slides steadily: on the held
//!   branch the friction is constant and the drive (`m1`, `k1`, `c1`) is overdamped
//!   (damping ratio 1.16), so the velocity falls back to `v0` without ever reaching
//!   zero. Sustained idle stick–slip at `F0 = 1200 N` needs the memoryless falling
//!   law (`friction=falling`, the paper's curve without the held branch) or a less
//!   damped drive (`c1 = 5e4`: stick cycles, `c1 = 7e4`: plateau cycles).
//! - The time tolerance of an event is that of the dense output it is located on.

use stickslip_models::contact::{cycle_summary, ContactMode};
use stickslip_models::grinder::hybrid::GrinderHybrid;
use stickslip_models::grinder::params::{ContactKind, Formulation, FrictionKind, GrinderParams, Phase};
use stickslip_models::motion::{self, Class};
use stickslip_models::observe::{self, Observed, RunObserver};
use stickslip_models::{build_model, ModelError};
use stickslip_solvers::{
    registry, run_hybrid, HybridOptions, HybridRun, ModeSwitch, OdeProblem, Options, Result as SolverResult,
    SolverError, Stats, Stepper,
};

use stickslip_solvers::methods::erk::{dopri5::DOPRI5, tsit5::TSIT5, Erk, ErkOptions};

use ContactMode::{PlateauPlus, SlipPlus, SlipPlusHeld, Stick};

/// The falling-friction grinder (F0 = 1200 N, every other value the paper's).
fn falling() -> GrinderParams {
    GrinderParams { friction: FrictionKind::Falling, ..GrinderParams::default() }
}

struct Run {
    out: HybridRun<ContactMode>,
    steps: usize,
    sys: GrinderHybrid,
    y_end: Vec<f64>,
}

/// Runs `method` on the hybrid grinder. The explicit methods run with their stiffness
/// detection switched off: the grinder is stiff (the chuck, c2/m2 = 5e6 1/s), and by
/// default they refuse it (`explicit_methods_refuse_the_stiff_grinder`); here they serve
/// as an independent family at tolerances tight enough to hold the fast mode.
fn run(p: &GrinderParams, method: &str, rtol: f64, atol: f64, t_end: f64, samples: &[f64]) -> Run {
    let sys = GrinderHybrid::new(p).unwrap();
    let n = sys.dim();
    let opts = Options::new(rtol, atol).with_max_steps(2_000_000);
    let y0 = vec![0.0; n];
    let mut s: Box<dyn Stepper<Problem = GrinderHybrid>> = match method {
        "dopri5" | "tsit5" => {
            let tab = if method == "dopri5" { &DOPRI5 } else { &TSIT5 };
            let off = ErkOptions { detect_stiffness: false };
            Box::new(Erk::with_options(sys, tab, 0.0, &y0, opts, off).unwrap())
        }
        _ => registry::build(method, sys, 0.0, &y0, opts).unwrap(),
    };
    let out = run_hybrid(&mut s, t_end, samples, &HybridOptions::default())
        .unwrap_or_else(|e| panic!("{method} rtol {rtol:e}: {e}"));
    Run { out, steps: s.stats().steps, sys: s.problem().clone(), y_end: s.y().to_vec() }
}

fn grid(t0: f64, t1: f64, dt: f64) -> Vec<f64> {
    let n = ((t1 - t0) / dt).round() as usize;
    (0..=n).map(|i| t0 + dt * i as f64).collect()
}

/// A cycle between two consecutive switches that satisfy the cycle marker.
#[derive(Debug, Clone)]
struct Cycle {
    start: f64,
    period: f64,
    /// Time stuck in the cycle.
    stick: f64,
    /// The switches of the cycle, starting with the marker.
    modes: Vec<(ContactMode, ContactMode)>,
}

fn cycles(sw: &[ModeSwitch<ContactMode>], marker: impl Fn(&ModeSwitch<ContactMode>) -> bool) -> Vec<Cycle> {
    let starts: Vec<usize> = (0..sw.len()).filter(|&i| marker(&sw[i])).collect();
    starts
        .windows(2)
        .map(|w| {
            let (a, b) = (sw[w[0]].t, sw[w[1]].t);
            let stick = (w[0]..w[1]).find(|&i| sw[i].to == Stick).map_or(0.0, |i| b - sw[i].t);
            Cycle { start: a, period: b - a, stick, modes: sw[w[0]..w[1]].iter().map(|s| (s.from, s.to)).collect() }
        })
        .collect()
}

fn stick_cycles(sw: &[ModeSwitch<ContactMode>]) -> Vec<Cycle> {
    cycles(sw, |s| s.from == Stick && s.to != Stick)
}

/// The held force in force at `t` (from the system's log).
fn held_at(sys: &GrinderHybrid, t: f64) -> f64 {
    sys.held_log().iter().rev().find(|(tl, _)| *tl <= t).map_or(f64::NAN, |(_, f)| *f)
}

/// Largest sampled v1 in `[a, b]`.
fn v_max(out: &HybridRun<ContactMode>, a: f64, b: f64) -> f64 {
    (0..out.samples.len())
        .filter(|&i| out.samples.t[i] >= a && out.samples.t[i] <= b)
        .map(|i| out.samples.state(i)[1])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Phase I, falling law: the exact switching gives a stick–slip limit cycle, the
/// same in every cycle (two switches each). Expected values: the stick time must
/// match the holding force at the stick entry, which has to grow to F0 at the rate
/// `k1 v0` of the carriage (the chuck force, at most a few N, bounds the
/// difference); period and v_max are close to the smooth model's 0.02415 s and
/// 2.817 mm/s (docs/model.md 1.10), which creeps at about 1 µm/s instead of sticking.
#[test]
fn phase_1_falling_law_keeps_a_periodic_stick_slip() {
    let p = falling();
    let r = run(&p, "rodas5p", 1e-8, 1e-14, 0.5, &grid(0.0, 0.5, 2e-5));
    let c = stick_cycles(&r.out.switches);
    assert!(c.len() >= 15, "{} cycles", c.len());
    let last = c.last().unwrap();
    for cy in &c {
        assert_eq!(cy.modes, [(Stick, SlipPlus), (SlipPlus, Stick)], "at {}", cy.start);
        // The same cycle every time, to the solver tolerance (rtol 1e-8).
        assert!((cy.period - last.period).abs() < 1e-7 * last.period, "{} vs {}", cy.period, last.period);
        assert!((cy.stick - last.stick).abs() < 1e-7 * last.period, "{} vs {}", cy.stick, last.stick);
    }
    assert!((last.period - 0.02415).abs() < 2e-3 * last.period, "period {}", last.period);
    // Stick time from the state at the stick entry (its switch sample): the holding
    // force H_e there must grow to F0 at the carriage's rate k1 v0; the chuck adds a
    // force of at most |F_c| + m2 |a1| (its force at the entry plus the jump of the
    // table's acceleration a1 = (H_e - F0)/m1 passed on to the workpiece), which
    // then relaxes at k2/c2 = 100 1/s: that bounds the difference.
    let t_e = r.out.switches.iter().rev().find(|s| s.to == Stick).unwrap().t;
    let i = (0..r.out.samples.len()).rfind(|&i| r.out.samples.t[i] == t_e && r.out.sample_modes[i] == Stick).unwrap();
    let y_e = r.out.samples.state(i);
    let tab = r.sys.body().table();
    let h_e = r.sys.holding_force(t_e, y_e);
    let chuck = -tab.c2 * (y_e[1] - y_e[3]) - tab.k2 * (y_e[0] - y_e[2]);
    let a1 = (h_e - p.f0) / tab.m1;
    let predicted = (p.f0 - h_e) / (tab.k1 * tab.v0);
    let bound = (chuck.abs() + tab.m2 * a1.abs()) / (tab.k1 * tab.v0);
    assert!(bound < 0.02 * last.stick, "chuck force {chuck} N, a1 {a1}");
    assert!((last.stick - predicted).abs() <= bound, "{} vs {predicted} +- {bound}", last.stick);
    let vmax = v_max(&r.out, last.start, last.start + last.period);
    // The smooth model reaches 2.817 mm/s (docs/model.md 1.10).
    assert!((vmax - 2.817e-3).abs() < 5e-3 * vmax, "v_max {vmax}");
    eprintln!(
        "phase 1 falling, F0 = 1200 N: period {:.9} s, stick {:.9} s, v_max {vmax:.6e} m/s, {} switches/cycle, {} steps",
        last.period,
        last.stick,
        last.modes.len(),
        r.steps
    );
}

/// Tolerance proportionality: period and stick time of the phase-I cycle converge
/// as rtol falls; the differences between successive tolerances shrink
/// monotonically, and every value is within 10 rtol (relative) of the tightest run.
/// (Expected value: the run at rtol 1e-11 itself.)
#[test]
fn period_and_stick_time_converge_as_rtol_falls() {
    let p = falling();
    let measure = |rtol: f64| {
        let r = run(&p, "rodas5p", rtol, rtol * 1e-6, 0.2, &[]);
        let c = stick_cycles(&r.out.switches);
        let l = c.last().unwrap().clone();
        (l.period, l.stick)
    };
    let rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let vals: Vec<(f64, f64)> = rtols.iter().map(|&r| measure(r)).collect();
    let (p_ref, s_ref) = measure(1e-11);
    for (k, (&rtol, &(per, st))) in rtols.iter().zip(&vals).enumerate() {
        eprintln!("rtol {rtol:e}: period {per:.15} stick {st:.15}");
        assert!((per - p_ref).abs() < 10.0 * rtol * p_ref, "rtol {rtol:e}: period {per} vs {p_ref}");
        assert!((st - s_ref).abs() < 10.0 * rtol * p_ref, "rtol {rtol:e}: stick {st} vs {s_ref}");
        if k >= 2 {
            let (d_prev, d) = ((vals[k - 1].0 - vals[k - 2].0).abs(), (per - vals[k - 1].0).abs());
            assert!(d < d_prev, "period differences do not shrink at rtol {rtol:e}: {d} vs {d_prev}");
            let (d_prev, d) = ((vals[k - 1].1 - vals[k - 2].1).abs(), (st - vals[k - 1].1).abs());
            assert!(d < d_prev, "stick differences do not shrink at rtol {rtol:e}: {d} vs {d_prev}");
        }
    }
}

/// Different methods — the Rosenbrock family, the explicit pair, radau5, bdf and
/// diffsol's BDF — agree on the first two cycles to what their tolerance promises
/// (10 rtol times the period against rodas5p at rtol 1e-11; measured at rtol 1e-8:
/// radau5 1e-13 s, rodas4/dopri5/tsit5 ~1e-11 s, bdf and diffsol-bdf ~1.3e-9 s of the
/// allowed 2.4e-9 s, their global error being a larger multiple of rtol). The explicit
/// methods run the stiff chuck (c2/m2 = 5e6 1/s) at their stability limit (about
/// 8e4 steps for 0.1 s, some 50 ms): affordable on this short span.
/// ros3p is held to the level its uncontrolled error allows instead (measured 3e-6
/// to 6e-6 s whatever rtol, from 1e-6 to 1e-10; bound 2e-5 s, under 1e-3 of the
/// period): its embedded error estimate vanishes identically on linear
/// constant-coefficient problems (solvers/src/methods/rosenbrock/ros3p.rs), and the
/// stick mode is one (the chuck relaxing with the table frozen), so its steps
/// there are not error controlled; v2 then carries an oscillating error of
/// 1e-9..1e-8 m/s (R(inf) = -0.73 hardly damps the chuck's fast mode) and the
/// breakaway time, set by the chuck force at the 0.01 N level, is off by a few
/// 1e-6 s. Being uncontrolled, that error follows rounding: it doubled (3.0e-6 to
/// 6.4e-6 s) when the LU of small matrices changed from faer's to the direct one,
/// so the bound is set well above it rather than at the measured value.
#[test]
fn methods_agree_to_their_tolerance() {
    let p = falling();
    let reference = stick_cycles(&run(&p, "rodas5p", 1e-11, 1e-17, 0.1, &[]).out.switches);
    assert_eq!(reference.len(), 2);
    for method in ["rodas5p", "rodas4", "ros3p", "dopri5", "tsit5", "radau5", "bdf", "diffsol-bdf"] {
        let rtol = 1e-8;
        let r = run(&p, method, rtol, 1e-14, 0.1, &[]);
        let c = stick_cycles(&r.out.switches);
        assert_eq!(c.len(), 2, "{method}");
        let tol = if method == "ros3p" { 2e-5 } else { 10.0 * rtol * reference[0].period };
        eprintln!(
            "{method}: slip start {:.3e}, period {:.3e}, stick {:.3e} (differences to rodas5p at 1e-11, s)",
            c.iter().zip(&reference).map(|(a, b)| (a.start - b.start).abs()).fold(0.0, f64::max),
            c.iter().zip(&reference).map(|(a, b)| (a.period - b.period).abs()).fold(0.0, f64::max),
            c.iter().zip(&reference).map(|(a, b)| (a.stick - b.stick).abs()).fold(0.0, f64::max)
        );
        for (a, b) in c.iter().zip(&reference) {
            assert!((a.start - b.start).abs() < tol, "{method}: slip start {} vs {}", a.start, b.start);
            assert!((a.period - b.period).abs() < tol, "{method}: period {} vs {}", a.period, b.period);
            assert!((a.stick - b.stick).abs() < tol, "{method}: stick {} vs {}", a.stick, b.stick);
        }
        eprintln!("{method}: {} steps, period error {:.2e} s", r.steps, c[1].period - reference[1].period);
    }
}

/// With their default options the explicit methods refuse the grinder: Hairer's
/// stiffness test (solvers/src/methods/erk) finds every step held at the stability
/// boundary by the chuck's fast mode. Before it they took ~6.9e5 stability-bound steps
/// at any rtol and chattered (`simulate --model grinder --method dopri5 --rtol 1e-3
/// --atol 1e-7`: 2376 switches instead of 38; tsit5 4405, and tsit5 still chattered at
/// rtol 1e-8). The failure must be the typed `Stiff`, early: measured (release CLI) at
/// t = 0.04751 s for both methods and rtol 1e-3..1e-10, within 0.1 ms of the first
/// slip at t = 0.0475 s, with h|λ| at 3.26..4.87 (boundaries 3.31, 3.51). The bound
/// asserted: before the end of that first slip (0.0628 s), t < 0.06 s, and fewer than 5000 steps.
/// A strongly falling law at breakaway: with F0 = 1e5 N the curve's negative damping
/// `F0 A B / m1` is 1.1e5/s, so any error that puts the table on the wrong side of
/// `v1 = 0` just after a breakaway grows by e in 9 us. Until the slip modes held the
/// force at `F0` below zero (`FrictionLaw::branch`), rodas5p and rodas4 at rtol 1e-6
/// slipped backwards from the second breakaway to the end of the run, with exit 0
/// (x1(20) = -0.0569 instead of 0.0181). Expected values: radau5 at rtol 1e-11, which
/// agrees with bdf at rtol 1e-11 (x1(20) = 0.018077, period 4.519297 s: measured).
#[test]
fn strong_breakaway_slips_forwards_at_loose_tolerances() {
    let p = GrinderParams { f0: 1e5, ..falling() };
    let t_end = 20.0;
    let reference = run(&p, "radau5", 1e-11, 1e-14, t_end, &[]);
    let ref_cycles = stick_cycles(&reference.out.switches);
    assert!(ref_cycles.len() >= 3, "reference: {:?}", reference.out.switches);
    for method in ["rodas5p", "rodas4", "ros3p", "radau5", "bdf"] {
        for rtol in [1e-4, 1e-6] {
            let r = run(&p, method, rtol, rtol * 1e-3, t_end, &[]);
            let cycles = stick_cycles(&r.out.switches);
            assert_eq!(cycles.len(), ref_cycles.len(), "{method} rtol {rtol:e}: {:?}", r.out.switches);
            // The table never moves backwards, and ends stuck where the reference does.
            assert!(r.y_end[1] >= 0.0, "{method} rtol {rtol:e}: v1(20) = {}", r.y_end[1]);
            let rel = (r.y_end[0] - reference.y_end[0]).abs() / reference.y_end[0];
            assert!(rel < 1e-3, "{method} rtol {rtol:e}: x1(20) = {} vs {}", r.y_end[0], reference.y_end[0]);
            for (c, rc) in cycles.iter().zip(&ref_cycles) {
                assert!((c.period - rc.period).abs() < 1e-3 * rc.period, "{method} rtol {rtol:e}: {c:?} vs {rc:?}");
            }
        }
    }
}

#[test]
fn explicit_methods_refuse_the_stiff_grinder() {
    let p = GrinderParams::default();
    for method in ["dopri5", "tsit5"] {
        for (rtol, atol) in [(1e-3, 1e-7), (1e-6, 1e-8), (1e-10, 1e-14)] {
            let sys = GrinderHybrid::new(&p).unwrap();
            let n = sys.dim();
            let mut s = registry::build(method, sys, 0.0, &vec![0.0; n], Options::new(rtol, atol)).unwrap();
            let err = run_hybrid(&mut s, 1.0, &[], &HybridOptions::default()).unwrap_err();
            let SolverError::Stiff { t, h, h_lambda, boundary } = err else { panic!("{method} rtol {rtol:e}: {err}") };
            eprintln!(
                "{method} rtol {rtol:e}: stiff at t = {t:.6} s, h = {h:.2e}, h|λ| = {h_lambda:.3}, {} steps",
                s.stats().steps
            );
            assert!(h_lambda > 0.95 * boundary && h_lambda < 2.0 * boundary, "{method}: h|λ| {h_lambda}");
            assert!(t < 0.06, "{method} rtol {rtol:e}: declared stiff only at t = {t}");
            assert!(s.stats().steps < 5_000, "{method} rtol {rtol:e}: {} steps", s.stats().steps);
        }
    }
}

/// In stick the sampled v1 is exactly 0.0 and x1 exactly the value it had at the
/// stick entry, for every method (the stick mode has zero rows and columns in the
/// Jacobian; see hybrid.rs), in phase I and in phase II for every formulation;
/// on the flat part of a plateau v1 is exactly constant.
#[test]
fn stick_freezes_the_table_exactly() {
    let check = |r: &Run, what: &str, mode: ContactMode, comp: usize| {
        let (mut frozen, mut n) = (None, 0);
        for i in 0..r.out.samples.len() {
            let y = r.out.samples.state(i);
            if r.out.sample_modes[i] != mode {
                frozen = None;
                continue;
            }
            let t = r.out.samples.t[i];
            if mode == PlateauPlus && r.sys.holding_force(t, y) < held_at(&r.sys, t) {
                continue; // below the held force the plateau decelerates (held branch)
            }
            if mode == Stick {
                assert_eq!(y[1], 0.0, "{what}: v1 at t = {t}");
            }
            match frozen {
                None => frozen = Some(y[comp]),
                Some(v) => {
                    assert_eq!(y[comp], v, "{what}: component {comp} moved at t = {t}");
                    n += 1;
                }
            }
        }
        assert!(n > 50, "{what}: only {n} samples checked");
    };
    let p = falling();
    for method in ["rodas5p", "rodas4", "ros3p", "dopri5", "tsit5"] {
        let r = run(&p, method, 1e-7, 1e-13, 0.1, &grid(0.0, 0.1, 1e-4));
        check(&r, method, Stick, 0);
    }
    for formulation in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
        let p = GrinderParams { phase: Phase::Two, formulation, ..falling() };
        let r = run(&p, "rodas5p", 1e-7, 1e-13, 0.3, &grid(0.0, 0.3, 1e-4));
        assert!(r.out.switches.iter().any(|s| s.to == Stick && s.t > p.t1), "{formulation:?}: no stick after t1");
        check(&r, &format!("phase 2 {formulation:?}"), Stick, 0);
    }
    // The paper's law with c1 = 7e4: plateau cycles. (Not ros3p: the held branch is
    // linear with constant coefficients, where its error estimate vanishes, and its
    // uncontrolled steps land on a different cycle.)
    let p = GrinderParams { c1: 7e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    for method in ["rodas5p", "rodas4", "dopri5"] {
        let t_end = if method == "dopri5" { 0.15 } else { 0.4 };
        let r = run(&p, method, 1e-7, 1e-13, t_end, &grid(0.0, t_end, 1e-4));
        check(&r, &format!("{method} plateau"), PlateauPlus, 1);
    }
}

/// The memory law's mode machine on full runs: no chattering. Each cycle has the
/// same switches, every cycle, with a bounded count (3); the Zeno guard (default:
/// 32 events within 1e-7 s) never fires. Cases (see the module documentation):
/// c1 = 5e4 gives stick cycles stick -> slip+ -> slip+held -> stick; c1 = 7e4 gives
/// plateau cycles slip+ -> slip+held -> slip+plateau -> slip+ without sticking; the
/// paper's c1 = 1.5e5 gives one slip and then steady sliding at v0 on the held
/// branch (the overdamped drive; at most one further, noise-level, switch into the
/// plateau that the steady state lies on the border of).
#[test]
fn memory_law_runs_without_chattering() {
    let t_end = 1.0;
    // Stick cycles.
    let p = GrinderParams { c1: 5e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    let r = run(&p, "rodas5p", 1e-8, 1e-14, t_end, &[]);
    let c = stick_cycles(&r.out.switches);
    assert!(c.len() >= 12, "{}", c.len());
    let last = c.last().unwrap();
    for cy in &c {
        assert_eq!(cy.modes, [(Stick, SlipPlus), (SlipPlus, SlipPlusHeld), (SlipPlusHeld, Stick)], "at {}", cy.start);
        assert!((cy.period - last.period).abs() < 1e-8 * last.period);
    }
    eprintln!("paper law, c1 = 5e4: period {:.9} s, stick {:.9} s, {} steps", last.period, last.stick, r.steps);
    // Plateau cycles: the same three switches every cycle; the period converges
    // geometrically (the deviation roughly halves each cycle) to the limit cycle.
    let p = GrinderParams { c1: 7e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    let r = run(&p, "rodas5p", 1e-8, 1e-14, 1.5, &[]);
    assert!(r.out.switches.iter().skip(1).all(|s| s.to != Stick), "no stick after the first slip");
    let c = cycles(&r.out.switches, |s| s.from == PlateauPlus);
    assert!(c.len() >= 15, "{}", c.len());
    let last = c.last().unwrap();
    for (k, cy) in c.iter().enumerate() {
        assert_eq!(cy.modes, [(PlateauPlus, SlipPlus), (SlipPlus, SlipPlusHeld), (SlipPlusHeld, PlateauPlus)]);
        if (2..12).contains(&k) {
            let (d, d_prev) = ((cy.period - c[k - 1].period).abs(), (c[k - 1].period - c[k - 2].period).abs());
            assert!(d < 0.7 * d_prev, "cycle {k}: {d} vs {d_prev}");
        }
    }
    assert!((last.period - c[c.len() - 2].period).abs() < 1e-6 * last.period);
    eprintln!("paper law, c1 = 7e4: plateau cycle {:.9} s, {} steps", last.period, r.steps);
    // The paper's values: one slip, then steady sliding.
    let paper = GrinderParams { friction: FrictionKind::Paper, ..GrinderParams::default() };
    for rtol in [1e-6, 1e-8, 1e-10] {
        let r = run(&paper, "rodas5p", rtol, rtol * 1e-4, t_end, &[]);
        let sw = &r.out.switches;
        assert!(sw.len() <= 3, "rtol {rtol:e}: {sw:?}");
        assert_eq!((sw[0].from, sw[0].to, sw[1].to), (Stick, SlipPlus, SlipPlusHeld));
        assert!((r.y_end[1] - 1e-3).abs() < 100.0 * rtol * 1e-3, "rtol {rtol:e}: v1 = {}", r.y_end[1]);
    }
}

/// Phase II reproduces the paper's qualitative result: with the cutting force
/// engaged (t1 = 0.2 s) the stick–slip dies out and the table slides at nearly v0
/// (a little below while the ramp still grows, docs/model.md 1.10), while phase I
/// with the same parameters keeps sticking to the end. Falling law, F0 = 1200 N,
/// all three formulations (they agree on when the last stick starts); and the
/// paper's law with c1 = 5e4 (its sticking ends at t1 as well).
#[test]
fn cutting_kills_the_stick_slip() {
    let t_end = 0.6;
    let r1 = run(&falling(), "rodas5p", 1e-8, 1e-14, t_end, &[]);
    let last_slip = r1.out.switches.iter().rev().find(|s| s.from == Stick).unwrap().t;
    assert!(t_end - last_slip < 0.025, "phase 1 still sticking at the end: last slip at {last_slip}");
    let mut last_sticks = Vec::new();
    for formulation in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
        let p = GrinderParams { phase: Phase::Two, formulation, ..falling() };
        let r = run(&p, "rodas5p", 1e-8, 1e-14, t_end, &grid(0.5, t_end, 1e-3));
        let sw = &r.out.switches;
        // The restart at t1: a switch to the same mode.
        let restart = sw.iter().find(|s| s.from == s.to).unwrap();
        assert!((restart.t - p.t1).abs() <= 1e-15, "{formulation:?}: restart at {}", restart.t);
        assert!(sw.iter().any(|s| s.to == Stick && s.t > p.t1), "{formulation:?}: sticks after t1 too");
        let last_stick = sw.iter().rev().find(|s| s.to == Stick).unwrap().t;
        assert!(last_stick < 0.35, "{formulation:?}: still sticking at {last_stick}");
        for i in (0..r.out.samples.len()).filter(|&i| r.out.samples.t[i] >= 0.5) {
            let v1 = r.out.samples.state(i)[1];
            assert!(v1 > 0.95e-3 && v1 < 1e-3, "{formulation:?}: v1 = {v1} at t = {}", r.out.samples.t[i]);
        }
        eprintln!("phase 2 {formulation:?}: last stick at {last_stick:.6} s, v1(t_end) = {:.6e}", r.y_end[1]);
        last_sticks.push(last_stick);
    }
    assert!((last_sticks[0] - last_sticks[1]).abs() < 1e-8, "{last_sticks:?}");
    assert!((last_sticks[0] - last_sticks[2]).abs() < 1e-4, "{last_sticks:?}");
    let p = GrinderParams { phase: Phase::Two, c1: 5e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    let r = run(&p, "rodas5p", 1e-8, 1e-14, t_end, &[]);
    let sticks: Vec<f64> = r.out.switches.iter().filter(|s| s.to == Stick && s.from != Stick).map(|s| s.t).collect();
    assert!(sticks.len() >= 3 && sticks.iter().all(|&t| t < p.t1), "{sticks:?}");
}

/// The smooth variant (`contact=smooth`) stays available: one mode, no contact
/// switches; phase II restarts at t1 all the same.
#[test]
fn smooth_contact_variant() {
    let p = GrinderParams { contact: ContactKind::Smooth, ..falling() };
    let r = run(&p, "rodas5p", 1e-6, 1e-12, 0.1, &[]);
    assert!(r.out.switches.is_empty());
    let p = GrinderParams { phase: Phase::Two, ..p };
    let r = run(&p, "rodas5p", 1e-6, 1e-12, 0.3, &[]);
    assert_eq!(r.out.switches.len(), 1);
    assert_eq!((r.out.switches[0].from, r.out.switches[0].to), (ContactMode::Smooth, ContactMode::Smooth));
}

/// Inconsistent or non-physical friction parameters are refused with the key named.
#[test]
fn bad_friction_parameters_are_refused() {
    let build = |kv: &[(&str, &str)]| {
        let s: Vec<(String, String)> = kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        build_model("grinder", &s)
    };
    let key = |e: ModelError| match e {
        ModelError::InvalidValue { key, reason } => format!("{key}: {reason}"),
        other => format!("{other}"),
    };
    let e = key(build(&[("friction", "coulomb"), ("mu_s", "0.4"), ("mu_k", "0.5")]).unwrap_err());
    assert!(e.starts_with("mu_k") && e.contains("mu_s"), "{e}");
    let e = key(build(&[("friction", "stribeck"), ("fc", "1300")]).unwrap_err());
    assert!(e.starts_with("fc") && e.contains("fs"), "{e}");
    for (k, v) in [("f0", "-5"), ("mu_s", "-0.1"), ("fs", "-1"), ("fc", "-1"), ("f0", "0")] {
        let e = key(build(&[(k, v)]).unwrap_err());
        assert!(e.starts_with(k), "{k}={v}: {e}");
    }
    assert!(build(&[("contact", "sticky")]).is_err());
    assert!(build(&[("contact", "smooth")]).is_ok());
}

/// `run_hybrid` refuses a method without dense output before doing anything. All
/// registered methods have one, so a stub wrapper that hides it stands in.
#[test]
fn hybrid_runs_need_dense_output() {
    struct NoDense<S>(S);
    impl<S: Stepper> Stepper for NoDense<S> {
        type Problem = S::Problem;
        fn method_name(&self) -> &'static str {
            "no-dense-stub"
        }
        fn order(&self) -> usize {
            self.0.order()
        }
        fn problem(&self) -> &Self::Problem {
            self.0.problem()
        }
        fn problem_mut(&mut self) -> &mut Self::Problem {
            self.0.problem_mut()
        }
        fn t(&self) -> f64 {
            self.0.t()
        }
        fn y(&self) -> &[f64] {
            self.0.y()
        }
        fn t_prev(&self) -> f64 {
            self.0.t_prev()
        }
        fn h_next(&self) -> f64 {
            self.0.h_next()
        }
        fn step(&mut self) -> SolverResult<()> {
            self.0.step()
        }
        fn set_stop_time(&mut self, t_stop: Option<f64>) {
            self.0.set_stop_time(t_stop);
        }
        fn has_dense_output(&self) -> bool {
            false
        }
        fn dense_order(&self) -> usize {
            0
        }
        fn interpolate(&self, _t: f64, _out: &mut [f64]) -> SolverResult<()> {
            Err(SolverError::NoDenseOutput("no-dense-stub"))
        }
        fn reinit(&mut self, t: f64, y: &[f64]) -> SolverResult<()> {
            self.0.reinit(t, y)
        }
        fn stats(&self) -> &Stats {
            self.0.stats()
        }
    }
    let sys = GrinderHybrid::new(&falling()).unwrap();
    let mut s = NoDense(registry::build("rodas5p", sys, 0.0, &[0.0; 4], Options::new(1e-6, 1e-12)).unwrap());
    let e = run_hybrid(&mut s, 0.1, &[], &HybridOptions::default()).unwrap_err();
    assert_eq!(e, SolverError::NoDenseOutput("no-dense-stub"));
    assert_eq!(s.stats().steps, 0, "refused before the first step");
}

/// A located run of the grinder with `p`: the driver's run and the observed record.
fn observed(p: &GrinderParams, rtol: f64, atol: f64, samples: &[f64]) -> (HybridRun<ContactMode>, Observed) {
    let sys = GrinderHybrid::new(p).unwrap();
    let n = sys.dim();
    let observer = RunObserver::new(&sys, &[], &[]).unwrap();
    let opts = Options::new(rtol, atol).with_max_steps(2_000_000);
    let mut s = registry::build("rodas5p", sys, 0.0, &vec![0.0; n], opts).unwrap();
    let hopts = HybridOptions { sample_switches: false, ..HybridOptions::default() };
    observe::run(&mut s, p.t_end, samples, &hopts, observer).unwrap()
}

/// The summary is located, not sampled: runs with no samples, 1001 and 100001
/// samples (the CLI's default and a fine grid) give the same record and the same
/// summary bit for bit (the steps do not depend on the sample times, and every
/// figure is read from located switches and extrema). The located `v_max` bounds
/// every sample of the fine grid in the cycle (up to the dense output's error,
/// rtol-sized) and the finest grid's maximum approaches it (to the grid's
/// resolution: `|a| dt^2 / 8` at a maximum, with `|a| <= 1 m/s^2` here).
#[test]
fn summary_is_independent_of_the_samples() {
    let p = GrinderParams { t_end: 0.5, ..falling() };
    let (_, none) = observed(&p, 1e-6, 1e-8, &[]);
    let sum = cycle_summary(&none).unwrap();
    for n in [1001, 100_001] {
        let times = stickslip_solvers::integrate::sample_times(0.0, p.t_end, n);
        let (run, obs) = observed(&p, 1e-6, 1e-8, &times);
        assert_eq!(obs, none, "{n} samples");
        assert_eq!(cycle_summary(&obs), Some(sum));
        let (b, c) = (obs.t_end - 3.0 * sum.period, obs.t_end);
        let sampled = v_max(&run, b, c);
        let dt = p.t_end / (n - 1) as f64;
        assert!(sampled <= sum.v_max + 1e-6 * sum.v_max, "{n}: sample {sampled} above the located {}", sum.v_max);
        if n == 100_001 {
            assert!(sum.v_max - sampled <= 1.0 * dt * dt / 8.0 + 1e-6 * sum.v_max, "{} vs {sampled}", sum.v_max);
        }
    }
    // The smooth model reaches 2.817 mm/s (docs/model.md 1.10); the period and the
    // mean velocity: the table advances as the carriage does, v_mean = v0.
    assert!((sum.v_max - 2.817e-3).abs() < 5e-3 * sum.v_max, "v_max {}", sum.v_max);
    assert!((sum.v_mean - p.v0).abs() < 1e-6 * p.v0, "v_mean {} vs v0 {}", sum.v_mean, p.v0);
    assert_eq!(sum.v_min, 0.0, "the table sticks: v1 = 0.0 exactly");
}

/// Tolerance proportionality of the located v_max: within 10 rtol of the rtol
/// 1e-11 run (expected value: that run), and the differences between successive
/// tolerances shrink.
#[test]
fn located_v_max_converges_as_rtol_falls() {
    let p = GrinderParams { t_end: 0.2, ..falling() };
    let measure = |rtol: f64| cycle_summary(&observed(&p, rtol, rtol * 1e-6, &[]).1).unwrap().v_max;
    let reference = measure(1e-11);
    let rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    let vals: Vec<f64> = rtols.iter().map(|&r| measure(r)).collect();
    for (k, (&rtol, &v)) in rtols.iter().zip(&vals).enumerate() {
        eprintln!("rtol {rtol:e}: v_max {v:.15e} (error {:.2e})", v - reference);
        assert!((v - reference).abs() < 10.0 * rtol * reference, "rtol {rtol:e}: {v} vs {reference}");
        if k >= 1 {
            assert!((v - reference).abs() < (vals[k - 1] - reference).abs(), "no convergence at rtol {rtol:e}");
        }
    }
}

/// The two cases the sampled summary got wrong: at v0 = 10 µm/s a slip lasts
/// about 18 ms while the CLI's 1001 samples over 50 s are 50 ms apart, so no
/// sample fell in a slip (v_max read 0.0); over 250 s no sample fell in the last
/// cycle at all (null). Located, both have their cycle: v_max about 0.875 mm/s
/// at 10 µm/s (the value a fine grid finds, checked here against 20 µs samples of
/// the last cycle), and at 250 s the same cycle as over 0.5 s.
#[test]
fn summary_of_slow_and_long_runs() {
    let p = GrinderParams { v0: 1e-5, t_end: 50.0, ..falling() };
    let (_, obs) = observed(&p, 1e-6, 1e-8, &[0.0, p.t_end]);
    let sum = cycle_summary(&obs).expect("a cycle at 10 um/s");
    let c = obs.switches.iter().rev().find(|s| ContactMode::switch_kind(s.1, s.2) == "slip").unwrap().0;
    let (run, _) = observed(&p, 1e-6, 1e-8, &grid(c - sum.period, c, 2e-5));
    let sampled = v_max(&run, c - sum.period, c);
    assert!(sum.v_max >= sampled && sum.v_max - sampled < 1e-3 * sum.v_max, "{} vs {sampled}", sum.v_max);
    assert!((sum.v_max - 0.875e-3).abs() < 0.01e-3, "v_max {}", sum.v_max);
    assert!((sum.v_mean - p.v0).abs() < 1e-6 * p.v0);

    let short = cycle_summary(&observed(&GrinderParams { t_end: 0.5, ..falling() }, 1e-6, 1e-8, &[]).1).unwrap();
    let long = cycle_summary(&observed(&GrinderParams { t_end: 250.0, ..falling() }, 1e-6, 1e-8, &[]).1).unwrap();
    assert!((long.period - short.period).abs() < 1e-6 * short.period, "{long:?} vs {short:?}");
    assert!((long.v_max - short.v_max).abs() < 1e-5 * short.v_max, "{long:?} vs {short:?}");
}

/// The classification of `critical-velocity` on located quantities, phase I with
/// the falling law (closed-form threshold 1.594 mm/s, docs/results.md): stick–slip
/// at 1 mm/s (stick fraction from the switches: that of the cycle, stick/period,
/// to the window's partial cycles), steady sliding at 3 mm/s with the mean
/// velocity v0 (the table follows the carriage) and an amplitude below 1% of v0.
#[test]
fn classification_of_stick_slip_and_steady_sliding() {
    for (v0, expected) in [(1e-3, Class::StickSlip), (3e-3, Class::Steady)] {
        let p = GrinderParams { v0, t_end: 0.6, ..falling() };
        let window = 0.6 * p.t_end;
        let sys = GrinderHybrid::new(&p).unwrap();
        let observer = motion::observer(&sys, v0, window, p.t_end).unwrap();
        let mut s = registry::build("rodas5p", sys, 0.0, &[0.0; 4], Options::new(1e-7, 1e-13)).unwrap();
        let (_, obs) = observe::run(&mut s, p.t_end, &[], &HybridOptions::default(), observer).unwrap();
        let c = motion::classify(&obs, v0, window).unwrap();
        eprintln!("v0 {v0:e}: {c:?}");
        assert_eq!(c.class, expected, "{c:?}");
        assert!(c.exact_stick);
        if expected == Class::StickSlip {
            let sum = cycle_summary(&obs).unwrap();
            let cycles = (p.t_end - window) / sum.period;
            let fraction = sum.stick_time / sum.period;
            assert!((c.stick_fraction - fraction).abs() <= fraction / cycles.floor(), "{c:?} vs {fraction}");
            // The window's cycles repeat the last one to the tolerance (rtol 1e-7).
            assert_eq!(c.v_min, 0.0);
            assert!((c.v_max - sum.v_max).abs() < 1e-6 * sum.v_max, "{} vs {}", c.v_max, sum.v_max);
        } else {
            assert!((c.v_mean - v0).abs() < 1e-3 * v0 && c.amplitude < 0.01 * v0, "{c:?}");
            assert_eq!(c.stick_fraction, 0.0);
        }
    }
}
