//! The energy account closes over many stick–slip cycles: the library's account
//! (`stickslip_models::energy`, integrated by the run observer with Gauss–Legendre
//! quadrature of the dense output on every step) has `E(t_end) - E(0) = work_in -
//! dissipated` up to the solver's error, on the hybrid runs, in every mode.
//!
//! Expected value and tolerance: the pointwise identity `dE/dt = input -
//! dissipated` holds exactly for the models (tests in models/src/grinder/hybrid.rs
//! and models/src/belt.rs), so the residual measures only how far the numerical
//! trajectory's dense output is from a solution (the quadrature error is of higher
//! order, see models/src/energy.rs). It is required to be below `10 rtol` times the
//! energy turned over (`|work_in| + |dissipated|`) and to shrink by at least ten
//! from rtol 1e-6 to 1e-9 (tolerance proportionality).

use stickslip_models::belt::Belt;
use stickslip_models::contact::FrictionLaw;
use stickslip_models::grinder::hybrid::GrinderHybrid;
use stickslip_models::grinder::params::{Formulation, FrictionKind, GrinderParams, Phase};
use stickslip_models::observe::{self, RunObserver};
use stickslip_models::Model;
use stickslip_solvers::{registry, run_hybrid, HybridOptions, OdeProblem, Options};

/// The account of a rodas5p run of `sys` from `y0` to `t_end` at `rtol`, with the
/// number of switches; also checks that observing does not change the run.
fn account<P: Model + Clone + 'static>(sys: &P, y0: &[f64], rtol: f64, atol: f64, t_end: f64) -> (f64, f64, usize) {
    let opts = Options::new(rtol, atol).with_max_steps(1_000_000);
    let hopts = HybridOptions { sample_switches: false, ..HybridOptions::default() };
    let mut s = registry::build("rodas5p", sys.clone(), 0.0, y0, opts.clone()).unwrap();
    let observer = RunObserver::new(sys, &[], &[]).unwrap();
    let (run, obs) = observe::run(&mut s, t_end, &[], &hopts, observer).unwrap();
    let mut plain = registry::build("rodas5p", sys.clone(), 0.0, y0, opts).unwrap();
    let plain_run = run_hybrid(&mut plain, t_end, &[], &hopts).unwrap();
    assert_eq!(plain_run.switches, run.switches, "observing must not change the run");
    let e = obs.energy.expect("the model has an energy account");
    assert!(e.dissipated > 0.0 && e.work_in.is_finite());
    (e.residual, e.turnover(), run.switches.len())
}

fn check<P: Model + Clone + 'static>(
    what: &str,
    sys: &P,
    y0: &[f64],
    t_end: f64,
    atol_scale: f64,
    min_switches: usize,
) {
    let mut rel = Vec::new();
    for rtol in [1e-6, 1e-9] {
        let (residual, turnover, switches) = account(sys, y0, rtol, rtol * atol_scale, t_end);
        let r = residual.abs() / turnover;
        eprintln!("{what}, rtol {rtol:e}: {switches} switches, residual {residual:.3e} J of {turnover:.3e} J turned over ({r:.2e})");
        assert!(switches >= min_switches, "{what}: only {switches} switches");
        assert!(
            residual.abs() <= 10.0 * rtol * turnover,
            "{what}, rtol {rtol:e}: residual {residual} J, turnover {turnover} J"
        );
        rel.push(r);
    }
    assert!(rel[1] < 0.1 * rel[0], "{what}: the residual does not shrink with rtol: {rel:?}");
}

/// Phase I, falling law: about 18 stick–slip cycles (stick and slip+ modes).
#[test]
fn grinder_phase_1_balance_closes() {
    let p = GrinderParams { friction: FrictionKind::Falling, ..GrinderParams::default() };
    let sys = GrinderHybrid::new(&p).unwrap();
    check("grinder phase 1 falling", &sys, &[0.0; 4], 0.5, 1e-6, 30);
}

/// Phase I, the paper's memory law with c1 = 5e4: stick, slip+ and slip+held modes,
/// the held force set at every velocity maximum.
#[test]
fn grinder_memory_law_balance_closes() {
    let p = GrinderParams { c1: 5e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    let sys = GrinderHybrid::new(&p).unwrap();
    check("grinder phase 1 paper c1=5e4", &sys, &[0.0; 4], 0.5, 1e-6, 20);
    // Plateau cycles (c1 = 7e4): slip+, slip+held and slip+plateau.
    let p = GrinderParams { c1: 7e4, friction: FrictionKind::Paper, ..GrinderParams::default() };
    let sys = GrinderHybrid::new(&p).unwrap();
    check("grinder phase 1 paper c1=7e4", &sys, &[0.0; 4], 0.5, 1e-6, 15);
}

/// Phase II (cutting from t1 = 0.2 s, the restart there included), falling law:
/// the stick–slip before and after t1 and the steady sliding after it, for the
/// three formulations (the cutting element dissipates `F_cut vrel`).
#[test]
fn grinder_phase_2_balance_closes() {
    for formulation in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
        let p = GrinderParams {
            phase: Phase::Two,
            formulation,
            friction: FrictionKind::Falling,
            ..GrinderParams::default()
        };
        let sys = GrinderHybrid::new(&p).unwrap();
        let n = sys.dim();
        check(&format!("grinder phase 2 {formulation:?}"), &sys, &vec![0.0; n], 0.4, 1e-6, 15);
    }
}

/// The block on a belt (damped, so that something is dissipated), Coulomb and
/// falling friction, started at rest: slip and stick modes over about 15 cycles.
#[test]
fn belt_balance_closes() {
    for friction in [FrictionLaw::coulomb(2.0, 1.0), FrictionLaw::falling(2.0, 3.0)] {
        let belt = Belt::new(1.0, 100.0, 0.1, 0.05, friction).unwrap();
        check(&format!("belt {friction:?}"), &belt, &[0.0, 0.0], 10.0, 1e-3, 20);
    }
}

/// The Burridge–Knopoff chain (8 blocks, exact stick per block, Carlson–Langer
/// defaults): every block sticks and slips many times, several of them together.
#[test]
fn chain_balance_closes() {
    use stickslip_models::chain::{uniform, Chain, ChainParams};
    let n = 8;
    let p = ChainParams { n, l2: 100.0, nu: 0.01, alpha: 2.5, sigma: 0.01, exact: true, v_reg: 1e-4 };
    let chain = Chain::new(p).unwrap();
    let y0: Vec<f64> = (0..2 * n).map(|i| if i % 2 == 0 { -0.01 * uniform(1, (i / 2) as u64) } else { 0.0 }).collect();
    check("bk-chain n = 8", &chain, &y0, 300.0, 1e-3, 20);
}
