//! The Burridge–Knopoff chain (`stickslip_models::chain`) against what is known
//! without running it: one block is the block on a belt (the same equations in the
//! frame of the plate, `x = X - ν t`, `v = W - ν`, belt speed `-ν`), whose first
//! breakaway from rest at the plate's position is at `t = 1/ν` exactly (the holding
//! force is `ν t`); a mirror-symmetric chain stays mirror-symmetric (the equations
//! with free ends are invariant under `j -> N - 1 - j`); and a stuck block's velocity
//! is exactly zero.

use stickslip_models::belt::Belt;
use stickslip_models::chain::{uniform, Chain, ChainParams};
use stickslip_models::contact::FrictionLaw;
use stickslip_models::ContactMode;
use stickslip_solvers::{registry, run_hybrid, HybridOptions, HybridRun, HybridSystem, LinearSolver, Options};

const NU: f64 = 0.01;

fn params(n: usize, sigma: f64) -> ChainParams {
    ChainParams { n, l2: 100.0, nu: NU, alpha: 2.5, sigma, exact: true, v_reg: 1e-4 }
}

fn solve<S: HybridSystem<Mode = ContactMode> + Clone + 'static>(
    method: &str,
    sys: &S,
    y0: &[f64],
    rtol: f64,
    t_end: f64,
    samples: &[f64],
) -> HybridRun<ContactMode> {
    solve_with(method, sys, y0, rtol, LinearSolver::Auto, t_end, samples)
}

fn solve_with<S: HybridSystem<Mode = ContactMode> + Clone + 'static>(
    method: &str,
    sys: &S,
    y0: &[f64],
    rtol: f64,
    linear_solver: LinearSolver,
    t_end: f64,
    samples: &[f64],
) -> HybridRun<ContactMode> {
    let opts = Options::new(rtol, rtol * 1e-3).with_max_steps(1_000_000).with_linear_solver(linear_solver);
    let mut s = registry::build(method, sys.clone(), 0.0, y0, opts).unwrap();
    run_hybrid(&mut s, t_end, samples, &HybridOptions { sample_switches: false, ..HybridOptions::default() }).unwrap()
}

/// One block: the same switch times as the belt with the same law, `m = k = 1`,
/// `c = 0`, belt speed `-ν` (to 1e-10 relative: two integrations of one solution in
/// different coordinates at rtol 1e-12), and the first breakaway at `1/ν`.
#[test]
fn one_block_is_the_belt() {
    let law = FrictionLaw::CarlsonLanger { f0: 1.0, sigma: 0.01, alpha: 2.5 };
    let belt = Belt::new(1.0, 1.0, 0.0, -NU, law).unwrap();
    let chain = Chain::new(params(1, 0.01)).unwrap();
    for method in ["rodas5p", "radau5"] {
        let b = solve(method, &belt, &[0.0, -NU], 1e-12, 800.0, &[]);
        let c = solve(method, &chain, &[0.0, 0.0], 1e-12, 800.0, &[]);
        assert!(c.switches.len() >= 6, "{method}: {:?}", c.switches);
        assert_eq!(b.switches.len(), c.switches.len(), "{method}");
        assert!((c.switches[0].t - 1.0 / NU).abs() <= 1e-12 / NU, "{method}: first slip at {}", c.switches[0].t);
        for (sb, sc) in b.switches.iter().zip(&c.switches) {
            assert_eq!((sb.from, sb.to), (sc.from, sc.to), "{method}");
            assert!((sb.t - sc.t).abs() <= 1e-10 * sc.t, "{method}: {} vs {}", sb.t, sc.t);
        }
    }
}

/// A mirror-symmetric start (`X_j = X_{N-1-j}`, 7 blocks) stays symmetric through
/// many events, mirror blocks switching at the same instants; stuck blocks sampled
/// have `W = 0.0` exactly.
#[test]
fn symmetric_chain_stays_symmetric() {
    let n = 7;
    let chain = Chain::new(params(n, 0.01)).unwrap();
    let mut y0 = vec![0.0; 2 * n];
    for j in 0..n {
        y0[2 * j] = -0.01 * uniform(5, j.min(n - 1 - j) as u64);
    }
    let times: Vec<f64> = (1..=60).map(|k| 5.0 * k as f64).collect();
    for method in ["rodas5p", "bdf"] {
        let run = solve(method, &chain, &y0, 1e-10, 300.0, &times);
        let blocks = |k: usize| run.switches.iter().filter(|s| s.contact == k).count();
        assert!(blocks(0) >= 4 && blocks(n / 2) >= 4, "{method}: {:?}", run.switches.len());
        for j in 0..n {
            assert_eq!(blocks(j), blocks(n - 1 - j), "{method}: block {j}");
        }
        for k in 0..run.samples.len() {
            let y = run.samples.state(k);
            for j in 0..n / 2 {
                let m = n - 1 - j;
                let scale = 1.0 + y[2 * j].abs();
                assert!((y[2 * j] - y[2 * m]).abs() <= 1e-7 * scale, "{method} t = {}: x{j}", run.samples.t[k]);
                assert!((y[2 * j + 1] - y[2 * m + 1]).abs() <= 1e-7, "{method} t = {}: w{j}", run.samples.t[k]);
            }
        }
    }
}

/// Every block sticks exactly: in the samples taken while a block is stuck (its last
/// switch before the sample went into stick) its velocity is 0.0, not a small number.
#[test]
fn stuck_blocks_have_zero_velocity_exactly() {
    let n = 6;
    let chain = Chain::new(params(n, 0.01)).unwrap();
    // Small enough that every block starts stuck (|l² ΔX| <= 100 * 2 * 0.002 < 1).
    let y0: Vec<f64> = (0..2 * n).map(|i| if i % 2 == 0 { -0.002 * uniform(2, (i / 2) as u64) } else { 0.0 }).collect();
    let times: Vec<f64> = (1..=400).map(|k| 0.5 * k as f64).collect();
    for method in ["rodas4", "radau5", "bdf"] {
        let run = solve(method, &chain, &y0, 1e-8, 200.0, &times);
        let mut checked = 0;
        for k in 0..run.samples.len() {
            let t = run.samples.t[k];
            for j in 0..n {
                let last = run.switches.iter().rev().find(|s| s.contact == j && s.t <= t);
                let stuck = last.is_none_or(|s| s.to == ContactMode::Stick);
                if stuck {
                    assert_eq!(run.samples.state(k)[2 * j + 1], 0.0, "{method}: block {j} at t = {t}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{method}: {checked}");
    }
}

/// Banded, sparse and dense linear algebra give the same exact stick–slip trajectory
/// on 50 blocks through the first avalanche (to t = 150; about 400 switches after the
/// first breakaways near t = 100): the same switch sequence (contact, from, to), and
/// switch times and final state within 1e-10 relative. Expected value: the dense run
/// of the same method. Why not 1e-12: the three factorisations pivot in different
/// orders (the sparse one after a COLAMD column ordering), so they differ at rounding
/// level, and a velocity-weakening slip amplifies a perturbation (negative damping
/// while it slides) through hundreds of switches. Measured (banded / sparse against
/// dense): rodas5p 2.3e-11 in the switch times, bdf 6.9e-12 in the final state,
/// radau5 1.8e-13. A wrong band or sparse path would change the switch sequence or
/// differ at the solver's tolerance (1e-8).
#[test]
fn banded_sparse_and_dense_give_the_same_chain_trajectory() {
    let n = 50;
    let chain = Chain::new(params(n, 0.01)).unwrap();
    let y0: Vec<f64> = (0..2 * n).map(|i| if i % 2 == 0 { -0.002 * uniform(9, (i / 2) as u64) } else { 0.0 }).collect();
    for method in ["rodas5p", "bdf", "radau5"] {
        let dense = solve_with(method, &chain, &y0, 1e-8, LinearSolver::Dense, 150.0, &[150.0]);
        assert!(dense.switches.len() >= 10, "{method}: {} switches", dense.switches.len());
        for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
            let run = solve_with(method, &chain, &y0, 1e-8, solver, 150.0, &[150.0]);
            let name = solver.name();
            assert_eq!(run.switches.len(), dense.switches.len(), "{method} {name}");
            let mut worst_t = 0.0_f64;
            for (a, b) in run.switches.iter().zip(&dense.switches) {
                assert_eq!((a.contact, a.from, a.to), (b.contact, b.from, b.to), "{method} {name}");
                worst_t = worst_t.max((a.t - b.t).abs() / a.t);
            }
            let (y, yd) = (run.samples.state(0), dense.samples.state(0));
            let scale = yd.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let gap = y.iter().zip(yd).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            eprintln!(
                "{method} {name}: {} switches, switch times differ by up to {worst_t:.2e} relative, \
                 final states by {gap:.2e} (scale {scale:.2})",
                run.switches.len()
            );
            assert!(worst_t <= 1e-10, "{method} {name}: switch times differ by {worst_t:e}");
            assert!(gap <= 1e-10 * scale, "{method} {name}: final states differ by {gap:e}");
        }
    }
}

/// The chain without its declared guard crossings (`OdeProblem::crossing_in_step`
/// left at its default), to measure what the declaration saves.
#[derive(Clone)]
struct Undeclared(Chain);

impl stickslip_solvers::OdeProblem for Undeclared {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.0.rhs(t, y, dy);
    }
    fn jacobian_structure(&self) -> stickslip_solvers::JacobianStructure {
        self.0.jacobian_structure()
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut stickslip_solvers::DenseMatrix) -> bool {
        self.0.jacobian(t, y, jac)
    }
    fn is_autonomous(&self) -> bool {
        self.0.is_autonomous()
    }
}

impl stickslip_solvers::EventSet for Undeclared {
    fn event_count(&self) -> usize {
        self.0.event_count()
    }
    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        self.0.eval_events(t, y, g);
    }
    fn direction(&self, i: usize) -> stickslip_solvers::Direction {
        self.0.direction(i)
    }
    fn event_contact(&self, i: usize) -> usize {
        self.0.event_contact(i)
    }
}

impl HybridSystem for Undeclared {
    type Mode = ContactMode;
    fn mode(&self) -> ContactMode {
        self.0.mode()
    }
    fn contact_count(&self) -> usize {
        self.0.contact_count()
    }
    fn contact_mode(&self, k: usize) -> ContactMode {
        self.0.contact_mode(k)
    }
    fn initialize(&mut self, t: f64, y: &mut [f64]) -> stickslip_solvers::Result<()> {
        self.0.initialize(t, y)
    }
    fn transition(
        &mut self,
        t: f64,
        y: &mut [f64],
        fired: &[usize],
    ) -> stickslip_solvers::Result<stickslip_solvers::Transition<ContactMode>> {
        self.0.transition(t, y, fired)
    }
}

/// The end of a slip is a kink of the vector field (the friction law continued past
/// rest at its value there, `FrictionLaw::branch`), on the guard `v = 0`. A step
/// across it is retried to end just past the guard's secant crossing, where the
/// switch is located, instead of shrinking by the controller's `err^(-1/(p+1))`
/// while its error falls only like `h²` (docs/performance.md §6). Measured on 50
/// blocks to t = 100 at rtol 1e-6 (the runs are different trajectories of a chaotic
/// system, so only the work per switch compares): step attempts per switch, without
/// → with the declaration, rodas5p 4.95 → 3.82, radau5 6.27 → 5.35. The test asks
/// for a tenth fewer; without the retry rule the two runs would take the same steps.
#[test]
fn declared_crossings_save_step_attempts_at_slip_ends() {
    let n = 50;
    let chain = Chain::new(params(n, 0.01)).unwrap();
    let y0: Vec<f64> = (0..2 * n).map(|i| if i % 2 == 0 { -0.002 * uniform(9, (i / 2) as u64) } else { 0.0 }).collect();
    for method in ["rodas5p", "radau5"] {
        let per_switch = |hook: bool| {
            let opts = Options::new(1e-6, 1e-9).with_max_steps(1_000_000);
            let hybrid = HybridOptions { sample_switches: false, ..HybridOptions::default() };
            let (switches, stats) = if hook {
                let mut s = registry::build(method, chain.clone(), 0.0, &y0, opts).unwrap();
                let run = run_hybrid(&mut s, 100.0, &[], &hybrid).unwrap();
                (run.switches.len(), *s.stats())
            } else {
                let mut s = registry::build(method, Undeclared(chain.clone()), 0.0, &y0, opts).unwrap();
                let run = run_hybrid(&mut s, 100.0, &[], &hybrid).unwrap();
                (run.switches.len(), *s.stats())
            };
            assert!(switches >= 200, "{method}: {switches} switches");
            // The retries' guard evaluations are counted, and only where they happen.
            assert_eq!(stats.guard_evals > 0, hook, "{method}: {} guard evaluations", stats.guard_evals);
            (stats.steps + stats.rejected) as f64 / switches as f64
        };
        let (with, without) = (per_switch(true), per_switch(false));
        eprintln!("{method}: {with:.2} step attempts per switch with the crossings declared, {without:.2} without");
        assert!(with < 0.9 * without, "{method}: {with:.2} attempts per switch, {without:.2} without");
    }
}
