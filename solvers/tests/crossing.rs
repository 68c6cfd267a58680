//! A rejected step that crosses a guard is retried to end just past it
//! (`OdeProblem::crossing_in_step`, `events::secant_crossing`): checked on a problem
//! whose vector field has a kink on its guard, with a closed-form switch time.

use stickslip_solvers::events::{secant_crossing, GuardScratch};
use stickslip_solvers::{
    registry, run_hybrid, Direction, EventSet, HybridOptions, HybridSystem, OdeProblem, Options, Stats, Transition,
};

/// A decelerating slide with a kink at rest: `v' = -1 - k v` for `v >= 0`, continued
/// as `v' = -1` below zero (the continuation of a friction law past rest, as the
/// stick–slip models do it). Guard `v = 0` falling, which ends the run. From `v0` it
/// stops at `ln(1 + k v0) / k` exactly (`v(t) = (v0 + 1/k) e^(-k t) - 1/k`). With
/// `hook = false` the problem does not declare its crossings.
struct Slide {
    k: f64,
    hook: bool,
    stop: Option<f64>,
}

impl OdeProblem for Slide {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -1.0 - self.k * y[0].max(0.0);
    }
    fn is_autonomous(&self) -> bool {
        true
    }
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut stickslip_solvers::events::GuardScratch,
    ) -> Option<f64> {
        if self.hook {
            secant_crossing(self, t0, y0, t1, y1, scratch)
        } else {
            None
        }
    }
}

impl EventSet for Slide {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn direction(&self, _: usize) -> Direction {
        Direction::Falling
    }
}

impl HybridSystem for Slide {
    type Mode = ();
    fn mode(&self) {}
    fn initialize(&mut self, _: f64, _: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, t: f64, _: &mut [f64], _: &[usize]) -> stickslip_solvers::Result<Transition<()>> {
        self.stop = Some(t);
        Ok(Transition::Stop)
    }
}

const K: f64 = 50.0;

/// The stop time and the work of `method` on the slide from `v0`.
fn slide(method: &str, v0: f64, hook: bool) -> (f64, Stats) {
    let p = Slide { k: K, hook, stop: None };
    let mut s = registry::build(method, p, 0.0, &[v0], Options::new(1e-8, 1e-10)).unwrap();
    run_hybrid(&mut s, 1.0, &[], &HybridOptions::default()).unwrap_or_else(|e| panic!("{method}: {e}"));
    (s.problem().stop.expect("the slide stops before t = 1"), *s.stats())
}

#[test]
fn secant_crossing_finds_the_first_crossing_in_its_direction() {
    // Three guards along y0 going from 0.5 to 2.5 on [1, 3]: g0 = y0 - 1 (rising,
    // crosses at a quarter of the step), g1 = 2.5 - y0 (falling, at three quarters),
    // g2 = y0 - 0.5 (zero at the start: the switch just made, ignored).
    struct Three;
    impl EventSet for Three {
        fn event_count(&self) -> usize {
            3
        }
        fn eval_events(&self, _: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] - 1.0;
            g[1] = 2.5 - y[0];
            g[2] = y[0] - 0.5;
        }
        fn direction(&self, i: usize) -> Direction {
            [Direction::Rising, Direction::Falling, Direction::Both][i]
        }
    }
    let mut scratch = GuardScratch::default();
    let t = secant_crossing(&Three, 1.0, &[0.5], 3.0, &[2.5], &mut scratch).unwrap();
    assert!((t - 1.5).abs() < 1e-15, "{t}");
    // Backwards along the same path nothing crosses in its direction.
    assert_eq!(secant_crossing(&Three, 1.0, &[2.5], 3.0, &[0.5], &mut scratch), None);
    // Each call evaluated the set at both ends, and says so.
    assert_eq!(scratch.evaluations(), 4);
}

/// The stop times are the closed form's with and without the declaration, and the
/// declaration costs no step attempts. The gain is small here: on so sharp a kink
/// (`k = 50`, where `v` is held to `atol = 1e-10`) the secant estimate of the crossing
/// is itself off by more than the part past the kink that a retry can afford, so the
/// first retry is rejected too (rodas5p saves nothing). The chain, where the retry
/// saves a fifth of the attempts per switch, is in `validation/tests/chain.rs`.
#[test]
fn a_declared_crossing_keeps_stop_times_and_costs_no_attempts() {
    for info in registry::methods().filter(|m| ["rosenbrock", "radau", "bdf", "erk"].contains(&m.family)) {
        let (mut with, mut without) = (0, 0);
        for i in 0..16 {
            let v0 = 0.5 + 0.1 * f64::from(i);
            let exact = (1.0 + K * v0).ln() / K; // the closed form above
            let (t_with, w) = slide(info.name, v0, true);
            let (t_without, wo) = slide(info.name, v0, false);
            for t in [t_with, t_without] {
                assert!((t - exact).abs() < 1e-7 * exact, "{} v0 = {v0}: stop at {t}, exact {exact}", info.name);
            }
            with += w.steps + w.rejected;
            without += wo.steps + wo.rejected;
        }
        eprintln!("{}: {with} step attempts with the crossing declared, {without} without", info.name);
        assert!(with <= without, "{}: {with} attempts with the hook, {without} without", info.name);
    }
}
