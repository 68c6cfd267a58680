//! A stick–slip model written outside the toolkit's model crate: a block of mass `m`
//! on a spring `k`, dragged by a belt moving at `vdr`, with a friction law of the
//! user's own. It implements [`HybridSystem`] (modes slip+, slip-, stick) and runs
//! with exact switching on any method with dense output: in stick the block moves
//! with the belt and its velocity is exactly `vdr`, not approximately.
//!
//! Run with `cargo run --release --example stick_slip`.

use stickslip_solvers::{
    registry, run_hybrid, Direction, EventSet, HybridOptions, HybridRun, HybridSystem, OdeProblem, Options, Result,
    Stepper, Transition,
};

/// A friction law: the static limit and the kinetic force at relative speed `s > 0`.
trait FrictionLaw {
    fn static_limit(&self) -> f64;
    fn kinetic(&self, s: f64) -> f64;
}

/// Coulomb friction: static limit `fs`, constant kinetic force `fk`.
struct Coulomb {
    fs: f64,
    fk: f64,
}

impl FrictionLaw for Coulomb {
    fn static_limit(&self) -> f64 {
        self.fs
    }
    fn kinetic(&self, _s: f64) -> f64 {
        self.fk
    }
}

/// Exponential velocity weakening from `fs` down to `fk` over the speed scale `v0`.
struct ExponentialWeakening {
    fs: f64,
    fk: f64,
    v0: f64,
}

impl FrictionLaw for ExponentialWeakening {
    fn static_limit(&self) -> f64 {
        self.fs
    }
    fn kinetic(&self, s: f64) -> f64 {
        self.fk + (self.fs - self.fk) * (-s / self.v0).exp()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Belt faster than the block: friction drags it forward.
    SlipPlus,
    /// Block faster than the belt.
    SlipMinus,
    /// Block moving with the belt.
    Stick,
}

/// The block on the belt; state `(x, v)`.
struct Block<F> {
    m: f64,
    k: f64,
    vdr: f64,
    friction: F,
    mode: Mode,
}

impl<F: FrictionLaw> Block<F> {
    /// The mode at zero relative speed: stick while the spring force is within the
    /// static limit, otherwise slip the way the spring pulls.
    fn mode_at_rest(&self, x: f64) -> Mode {
        let spring = self.k * x;
        if spring.abs() <= self.friction.static_limit() {
            Mode::Stick
        } else if spring > 0.0 {
            Mode::SlipPlus
        } else {
            Mode::SlipMinus
        }
    }
}

impl<F: FrictionLaw> OdeProblem for Block<F> {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (x, v) = (y[0], y[1]);
        match self.mode {
            Mode::Stick => {
                dy[0] = self.vdr;
                dy[1] = 0.0;
            }
            Mode::SlipPlus | Mode::SlipMinus => {
                let s = self.vdr - v;
                let sign = if self.mode == Mode::SlipPlus { 1.0 } else { -1.0 };
                dy[0] = v;
                dy[1] = (sign * self.friction.kinetic(s.abs()) - self.k * x) / self.m;
            }
        }
    }
    fn is_autonomous(&self) -> bool {
        true
    }
    // A slip mode's friction, continued past zero relative speed, has a kink there:
    // a rejected step across a guard is retried to end just past it.
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut stickslip_solvers::events::GuardScratch,
    ) -> Option<f64> {
        stickslip_solvers::events::secant_crossing(self, t0, y0, t1, y1, scratch)
    }
}

impl<F: FrictionLaw> EventSet for Block<F> {
    fn event_count(&self) -> usize {
        match self.mode {
            Mode::Stick => 2,
            _ => 1,
        }
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        match self.mode {
            // The spring overcomes the static limit pulling back (0) or forward (1).
            Mode::Stick => {
                g[0] = self.k * y[0] - self.friction.static_limit();
                g[1] = -self.k * y[0] - self.friction.static_limit();
            }
            // The relative speed reaches zero.
            _ => g[0] = self.vdr - y[1],
        }
    }
    fn direction(&self, _i: usize) -> Direction {
        match self.mode {
            Mode::Stick => Direction::Rising,
            Mode::SlipPlus => Direction::Falling,
            Mode::SlipMinus => Direction::Rising,
        }
    }
}

impl<F: FrictionLaw> HybridSystem for Block<F> {
    type Mode = Mode;
    fn mode(&self) -> Mode {
        self.mode
    }
    fn initialize(&mut self, _t: f64, y: &mut [f64]) -> Result<()> {
        let s = self.vdr - y[1];
        self.mode = if s > 0.0 {
            Mode::SlipPlus
        } else if s < 0.0 {
            Mode::SlipMinus
        } else {
            self.mode_at_rest(y[0])
        };
        Ok(())
    }
    fn transition(&mut self, _t: f64, y: &mut [f64], fired: &[usize]) -> Result<Transition<Mode>> {
        self.mode = match self.mode {
            Mode::Stick if fired.contains(&0) => Mode::SlipPlus,
            Mode::Stick => Mode::SlipMinus,
            _ => {
                // Project onto zero relative speed exactly, then decide.
                y[1] = self.vdr;
                self.mode_at_rest(y[0])
            }
        };
        Ok(Transition::Switch(self.mode))
    }
}

/// Runs the block from `x = 0` on the belt (`v = vdr`) for 30 s with `method`.
fn run<F: FrictionLaw + 'static>(friction: F, method: &str) -> HybridRun<Mode> {
    let block = Block { m: 1.0, k: 1.0, vdr: 0.2, friction, mode: Mode::Stick };
    let times: Vec<f64> = (0..=300).map(|i| 0.1 * i as f64).collect();
    let mut stepper = registry::build(method, block, 0.0, &[0.0, 0.2], Options::new(1e-9, 1e-12)).expect("built");
    let run = run_hybrid(&mut stepper, 30.0, &times, &HybridOptions::default()).expect("solved");
    println!("{method}: {} switches, {} steps", run.switches.len(), stepper.stats().steps);
    for s in run.switches.iter().take(4) {
        println!("  t = {:>10.6}  {:?} -> {:?}", s.t, s.from, s.to);
    }
    run
}

fn main() {
    for method in ["rodas5p", "dopri5"] {
        run(Coulomb { fs: 1.0, fk: 0.5 }, method);
        run(ExponentialWeakening { fs: 1.0, fk: 0.5, v0: 0.05 }, method);
    }
}

#[test]
fn coulomb_switch_times_match_the_closed_form() {
    // m = k = 1 (omega = 1), fs = 1, fk = 0.5, vdr = 0.2, from x = 0 in stick:
    // stick ends when k x = fs, at t1 = fs / (k vdr); the slip arc around x_k = fk / k
    // with amplitude A = (fs - fk) / k ends when v = vdr again, after
    // (2 pi - 2 phi) / omega with phi = atan2(A omega, vdr), at x = x_k - A; the block
    // then sticks for 2 A / vdr. (Solution of m x'' + k x = fk with x(0) = x_k + A,
    // x'(0) = vdr.)
    let (fs, fk, vdr) = (1.0_f64, 0.5_f64, 0.2_f64);
    let a = fs - fk;
    let t1 = fs / vdr;
    let t2 = t1 + 2.0 * std::f64::consts::PI - 2.0 * a.atan2(vdr);
    let t3 = t2 + 2.0 * a / vdr;
    for method in ["rodas5p", "radau5", "dopri5", "bdf"] {
        let run = run(Coulomb { fs, fk }, method);
        let times: Vec<f64> = run.switches.iter().map(|s| s.t).collect();
        for (got, want) in times.iter().zip([t1, t2, t3]) {
            assert!((got - want).abs() < 1e-6, "{method}: switch at {got}, closed form {want}");
        }
        // In stick the velocity is the belt's exactly.
        for (i, mode) in run.sample_modes.iter().enumerate() {
            if *mode == Mode::Stick {
                assert_eq!(run.samples.state(i)[1], vdr, "{method} at t = {}", run.samples.t[i]);
            }
        }
    }
    // The weakening law runs too, and sticks and slips.
    let run = run(ExponentialWeakening { fs, fk, v0: 0.05 }, "rodas5p");
    assert!(run.switches.iter().any(|s| s.to == Mode::Stick) && run.switches.len() >= 3);
}
