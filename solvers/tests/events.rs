//! Event location and the hybrid driver on problems with known answers.

use stickslip_solvers::{
    registry, run_hybrid, Direction, EventSet, HybridOptions, HybridSystem, OdeProblem, Options, SolverError,
    Transition,
};

/// `x' = v, v' = -x` from (1, 0): x = cos t. Event x = 0 falling, rising, both.
/// Exact roots: pi/2 + k pi (falling at pi/2, rising at 3 pi/2, ...). With `restart`
/// every crossing switches mode (state unchanged), so the hybrid driver re-initialises
/// the integrator at each root.
struct Oscillator {
    dir: Direction,
    restart: bool,
    roots: Vec<f64>,
}
impl OdeProblem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}
impl EventSet for Oscillator {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn direction(&self, _i: usize) -> Direction {
        self.dir
    }
}
impl HybridSystem for Oscillator {
    type Mode = usize;
    fn mode(&self) -> usize {
        if self.restart {
            self.roots.len()
        } else {
            0
        }
    }
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<usize>> {
        self.roots.push(t);
        Ok(if self.restart { Transition::Switch(self.roots.len()) } else { Transition::Continue })
    }
}

#[test]
fn oscillator_zero_crossings_with_direction_and_restarts() {
    use std::f64::consts::PI;
    // Every registered method (ROS3P included since its error estimate no longer
    // vanishes on linear constant-coefficient problems, solvers/src/methods/rosenbrock/ros3p.rs).
    for method in registry::methods().map(|m| m.name) {
        let method: &str = method;
        // Limited by the global error of the solution at rtol 1e-12 over three periods,
        // not by the root finder (|x'| = 1 at the roots): about 1e-11 for the methods of
        // order >= 4 (diffsol-bdf 1.3e-12), up to ~1.4e-9 for second-order TR-BDF2.
        let order = registry::method_info(method).unwrap().order;
        let tol = if order >= 4 { 1e-9 } else { 1e-8 };
        for restart in [false, true] {
            for (dir, first, stride) in [
                (Direction::Falling, 0.5 * PI, 2.0 * PI),
                (Direction::Rising, 1.5 * PI, 2.0 * PI),
                (Direction::Both, 0.5 * PI, PI),
            ] {
                let p = Oscillator { dir, restart, roots: Vec::new() };
                let mut s = registry::build(method, p, 0.0, &[1.0, 0.0], Options::new(1e-12, 1e-14)).unwrap();
                let run = run_hybrid(&mut s, 20.0, &[], &HybridOptions::default())
                    .unwrap_or_else(|e| panic!("{method} {dir:?} restart={restart}: {e}"));
                let roots = &s.problem().roots;
                let expected: Vec<f64> =
                    (0..).map(|k| first + stride * f64::from(k)).take_while(|&t| t < 20.0).collect();
                assert_eq!(roots.len(), expected.len(), "{method} {dir:?} restart={restart}: {roots:?}");
                for (r, e) in roots.iter().zip(&expected) {
                    assert!((r - e).abs() < tol * e, "{method} {dir:?} restart={restart}: root {r} vs {e}");
                }
                assert_eq!(run.switches.len(), if restart { expected.len() } else { 0 });
                assert_eq!(run.t_final, 20.0);
                // x(20) = cos 20 after all the restarts too.
                assert!((s.y()[0] - 20f64.cos()).abs() < 1e3 * tol, "{method}: x(20) = {}", s.y()[0]);
            }
        }
    }
}

/// `y' = 1` from y(0) = 0: the dense output is exact, so the root of g = y - 1/3 at
/// t = 1/3 must be found to machine precision (the root finder's own tolerance).
struct Ramp {
    roots: Vec<f64>,
}
impl OdeProblem for Ramp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = 1.0;
    }
}
impl EventSet for Ramp {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0] - 1.0 / 3.0;
    }
}
impl HybridSystem for Ramp {
    type Mode = ();
    fn mode(&self) {}
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<()>> {
        self.roots.push(t);
        Ok(Transition::Stop)
    }
}

#[test]
fn root_of_exactly_interpolated_function_to_machine_precision() {
    for method in registry::methods().map(|m| m.name) {
        let mut s = registry::build(method, Ramp { roots: vec![] }, 0.0, &[0.0], Options::new(1e-6, 1e-8)).unwrap();
        let run = run_hybrid(&mut s, 1.0, &[], &HybridOptions::default()).unwrap();
        let r = s.problem().roots[0];
        // Left: rounding in the interpolant's large coefficients (tens of ulps at most).
        assert!((r - 1.0 / 3.0).abs() <= 1e-13, "{method}: {r:e}");
        assert_eq!(run.t_final, r);
    }
}

/// g(t) = (t - a)(t - b) - c inside one long step of y' = 0 (dense output exact):
/// with c > 0 two roots a', b' close together; with c < 0 none (near-grazing).
struct Parabola {
    c: f64,
    roots: Vec<f64>,
}
impl OdeProblem for Parabola {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = 0.0;
    }
}
impl EventSet for Parabola {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, t: f64, _y: &[f64], g: &mut [f64]) {
        g[0] = (t - 4.0) * (t - 5.0) + self.c;
    }
}
impl HybridSystem for Parabola {
    type Mode = ();
    fn mode(&self) {}
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, t: f64, _y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<()>> {
        self.roots.push(t);
        Ok(Transition::Continue)
    }
}

#[test]
fn double_roots_in_one_step_are_both_found_and_near_grazing_is_ignored() {
    // c = 0.2: roots 4.5 -+ sqrt(0.25 - 0.2) = 4.5 -+ 0.2236...; y' = 0 lets one step span [0, 10].
    let opts = Options::new(1e-6, 1e-8).with_h0(10.0);
    for method in ["dopri5", "ros3p"] {
        let mut s = registry::build(method, Parabola { c: 0.2, roots: vec![] }, 0.0, &[0.0], opts.clone()).unwrap();
        let hopts = HybridOptions {
            events: stickslip_solvers::EventOptions { samples_per_step: 16, ..Default::default() },
            ..Default::default()
        };
        run_hybrid(&mut s, 10.0, &[], &hopts).unwrap();
        let d = (0.25f64 - 0.2).sqrt();
        let roots = &s.problem().roots;
        assert_eq!(roots.len(), 2, "{method}: {roots:?}");
        assert!((roots[0] - (4.5 - d)).abs() < 1e-13 && (roots[1] - (4.5 + d)).abs() < 1e-13, "{roots:?}");
        let mut s = registry::build(method, Parabola { c: 0.26, roots: vec![] }, 0.0, &[0.0], opts.clone()).unwrap();
        run_hybrid(&mut s, 10.0, &[], &hopts).unwrap();
        assert!(s.problem().roots.is_empty(), "near-grazing fired: {:?}", s.problem().roots);
    }
}

/// Bouncing ball with restitution 0.8: impact times accumulate at a finite time
/// (t* = t1 (1 + e)/(1 - e) from a drop at rest; Zeno), so the guard must stop the run.
struct Ball {
    bounces: usize,
}
impl OdeProblem for Ball {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -9.81;
    }
}
impl EventSet for Ball {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn direction(&self, _i: usize) -> Direction {
        Direction::Falling
    }
}
impl HybridSystem for Ball {
    type Mode = usize;
    fn mode(&self) -> usize {
        self.bounces
    }
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> stickslip_solvers::Result<()> {
        Ok(())
    }
    fn transition(&mut self, _t: f64, y: &mut [f64], _f: &[usize]) -> stickslip_solvers::Result<Transition<usize>> {
        y[0] = 0.0;
        y[1] *= -0.8;
        self.bounces += 1;
        Ok(Transition::Switch(self.bounces))
    }
}

#[test]
fn zeno_guard_stops_the_bouncing_ball() {
    let t1 = (2.0f64 / 9.81).sqrt();
    let t_star = t1 * (1.0 + 0.8) / (1.0 - 0.8);
    for method in ["dopri5", "ros3p"] {
        let mut s = registry::build(method, Ball { bounces: 0 }, 0.0, &[1.0, 0.0], Options::new(1e-10, 1e-12)).unwrap();
        let err = run_hybrid(&mut s, 10.0, &[], &HybridOptions::default()).unwrap_err();
        match err {
            SolverError::Zeno { t, .. } => {
                assert!((t - t_star).abs() < 1e-3, "{method}: Zeno at {t}, expected near {t_star}")
            }
            SolverError::StepSizeUnderflow { t, .. } => {
                panic!(
                    "{method}: step size underflow at {t} before the Zeno guard triggered after {} bounces",
                    s.problem().bounces
                )
            }
            other => panic!("{method}: unexpected {other}"),
        }
        // The first impact is at t1 exactly (free fall from 1 m).
        assert!(s.problem().bounces > 10);
    }
}
