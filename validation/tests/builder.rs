//! The closure builder against hand-written problems, and the one-call solve
//! against closed forms.
//!
//! - A problem built from closures that evaluate the same formulas as the models'
//!   hand-written `OdeProblem` impls (ROBER, HIRES, ROBER as an index-1 DAE) must give
//!   bit-identical states and identical work counters with every stiff method: the
//!   builder adds no arithmetic and no calls (what `docs/library.md` claims).
//! - `Ivp::solve` is checked against closed-form solutions: exponential decay for the
//!   output modes and the dense output, a ball in free flight for events with a
//!   direction and a terminal event (root times `2 v0 / g`, apex `v0 / g`).

use stickslip_models::testset::{hires::Hires, rober::Rober, rober::RoberDae};
use stickslip_solvers::{
    integrate_to, registry, DenseMatrix, Direction, Event, Ivp, OdeBuilder, OdeProblem, Options, Output, SolveOptions,
    Stepper,
};

/// The closure twin of a hand-written problem: every callback forwards to it.
fn twin<P: OdeProblem + Clone + 'static>(p: P, t0: f64, y0: &[f64]) -> Ivp<impl OdeProblem + Clone + 'static> {
    let (a, b) = (p.clone(), p.clone());
    let builder = OdeBuilder::new()
        .init(t0, y0)
        .rhs(move |t, y, dy| a.rhs(t, y, dy))
        .jacobian(move |t, y, j: &mut DenseMatrix| {
            assert!(b.jacobian(t, y, j));
        })
        .autonomous();
    match p.mass() {
        stickslip_solvers::MassMatrix::Diagonal(d) => builder.mass_diagonal(d).build(),
        _ => builder.build(),
    }
    .expect("a valid problem")
}

fn assert_same<P: OdeProblem + Clone + 'static>(label: &str, p: P, y0: &[f64], t_end: f64, rtol: f64, atol: f64) {
    let ivp = twin(p.clone(), 0.0, y0);
    for method in ["rodas4", "rodas5p", "radau5", "bdf", "ros3p"] {
        let opts = Options::new(rtol, atol);
        let mut hand = registry::build(method, p.clone(), 0.0, y0, opts.clone()).unwrap();
        integrate_to(&mut hand, t_end).unwrap();
        let sol = ivp.solve(method, t_end, &SolveOptions::from_options(opts)).unwrap();
        assert_eq!(sol.y_final(), hand.y(), "{label} {method}: states differ");
        assert_eq!(&sol.stats, hand.stats(), "{label} {method}: work counts differ");
        assert_eq!(sol.t_final, t_end);
    }
}

#[test]
fn closures_match_hand_written_problems_bit_for_bit() {
    assert_same("rober", Rober::default(), &[1.0, 0.0, 0.0], 1e5, 1e-6, 1e-10);
    let hires0 = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057];
    assert_same("hires", Hires, &hires0, 321.8122, 1e-7, 1e-11);
    assert_same("rober-dae", RoberDae::default(), &[1.0, 0.0, 0.0], 1e5, 1e-6, 1e-10);
}

/// `y' = -y`, `y(0) = 1`: `y(t) = exp(-t)`.
fn decay() -> Ivp<impl OdeProblem + Clone + 'static> {
    OdeBuilder::new().init(0.0, [1.0]).rhs(|_t, y, dy| dy[0] = -y[0]).autonomous().build().unwrap()
}

#[test]
fn output_modes_follow_the_closed_form() {
    let ivp = decay();
    let tol = 1e-9;
    let times = vec![0.0, 0.25, 1.0, 2.5, 3.0];
    for method in registry::methods().map(|m| m.name) {
        let opts = SolveOptions::new(tol, tol * 1e-2).output(Output::Times(times.clone()));
        let sol = ivp.solve(method, 3.0, &opts).unwrap();
        assert_eq!(sol.output.t, times, "{method}");
        for (i, &t) in times.iter().enumerate() {
            let err = (sol.output.state(i)[0] - (-t).exp()).abs();
            assert!(err < 1e-6, "{method}: y({t}) off by {err:e}");
        }
        let uniform = ivp.solve(method, 3.0, &SolveOptions::new(tol, 1e-11).output(Output::Uniform(7))).unwrap();
        assert_eq!(uniform.output.len(), 7);
        assert_eq!(uniform.output.t[6], 3.0);
        let steps = ivp.solve(method, 3.0, &SolveOptions::new(tol, 1e-11).output(Output::Steps)).unwrap();
        // The initial point and one point per accepted step, ending at t_end.
        assert_eq!(steps.output.len(), steps.stats.steps + 1, "{method}");
        assert_eq!(*steps.output.t.last().unwrap(), 3.0);
    }
}

#[test]
fn dense_output_reproduces_each_methods_interpolant() {
    let ivp = decay();
    for method in registry::methods().map(|m| m.name) {
        let opts = SolveOptions::new(1e-8, 1e-10).output(Output::Dense);
        let sol = ivp.solve(method, 2.0, &opts).unwrap();
        let dense = sol.dense.as_ref().unwrap();
        assert_eq!(dense.span(), (0.0, 2.0));
        let mut y = [0.0];
        // Against the closed form everywhere (the methods' dense outputs are accurate
        // to about the tolerance; 1e-5 leaves room for the low-order ones).
        for k in 0..=200 {
            let t = 2.0 * k as f64 / 200.0;
            dense.eval(t, &mut y).unwrap();
            assert!((y[0] - (-t).exp()).abs() < 1e-5, "{method}: dense y({t}) = {}", y[0]);
        }
        // And against the method's own interpolant in the last step, to rounding.
        let mut stepper = registry::build(method, ivp.problem().clone(), 0.0, &[1.0], opts.options.clone()).unwrap();
        integrate_to(&mut stepper, 2.0).unwrap();
        let t = 0.5 * (stepper.t_prev() + stepper.t());
        let mut own = [0.0];
        stepper.interpolate(t, &mut own).unwrap();
        dense.eval(t, &mut y).unwrap();
        assert!((y[0] - own[0]).abs() <= 1e-13, "{method}: {} vs its interpolant {}", y[0], own[0]);
        assert!(dense.eval(2.5, &mut y).is_err(), "{method}: beyond the span");
    }
}

#[test]
fn events_with_direction_and_a_terminal_event() {
    let (v0, g) = (10.0, 9.81);
    let ivp = OdeBuilder::new()
        .init(0.0, [0.0, v0])
        .rhs(move |_t, y, dy| {
            dy[0] = y[1];
            dy[1] = -g;
        })
        .autonomous()
        .build()
        .unwrap();
    for method in ["dopri5", "tsit5", "rodas5p", "radau5", "bdf"] {
        let opts = SolveOptions::new(1e-9, 1e-11)
            // Event 0: the apex (velocity falls through zero), not terminal.
            .event(Event::new(|_t, y| y[1]).direction(Direction::Falling))
            // Event 1: rising through zero velocity never happens.
            .event(Event::new(|_t, y| y[1]).direction(Direction::Rising))
            // Event 2: landing (height falls through zero) ends the run.
            .event(Event::new(|_t, y| y[0]).direction(Direction::Falling).terminal());
        let sol = ivp.solve(method, 100.0, &opts).unwrap();
        assert!(sol.terminated, "{method}");
        assert_eq!(sol.events.len(), 2, "{method}: {:?}", sol.events);
        assert_eq!(sol.events[0].fired, vec![0]);
        assert_eq!(sol.events[1].fired, vec![2]);
        assert!((sol.events[0].t - v0 / g).abs() < 1e-8, "{method}: apex at {}", sol.events[0].t);
        assert!((sol.t_final - 2.0 * v0 / g).abs() < 1e-8, "{method}: lands at {}", sol.t_final);
        assert!((sol.y_final()[1] + v0).abs() < 1e-7, "{method}");
        assert!(sol.event_evals > 0);
    }
}

#[test]
fn solve_refuses_what_it_cannot_do() {
    let ivp = decay();
    let o = SolveOptions::new(1e-6, 1e-9);
    assert!(ivp.solve("no-such-method", 1.0, &o).is_err());
    assert!(ivp.solve("rodas5p", -1.0, &o).is_err(), "t_end before t0");
    assert!(ivp.solve("rodas5p", 1.0, &SolveOptions::new(0.0, 1e-9)).is_err(), "rtol = 0");
    let bad_times = SolveOptions::new(1e-6, 1e-9).output(Output::Times(vec![0.5, 0.2]));
    assert!(ivp.solve("rodas5p", 1.0, &bad_times).is_err(), "decreasing output times");
    let late = SolveOptions::new(1e-6, 1e-9).output(Output::Times(vec![2.0]));
    assert!(ivp.solve("rodas5p", 1.0, &late).is_err(), "output time after t_end");
    // An explicit method cannot take a DAE.
    let dae = OdeBuilder::new()
        .init(0.0, [1.0, 1.0])
        .rhs(|_t, y, dy| {
            dy[0] = -y[0];
            dy[1] = y[1] - y[0];
        })
        .mass_diagonal([1.0, 0.0])
        .build()
        .unwrap();
    assert!(dae.solve("dopri5", 1.0, &o).is_err());
    assert!(dae.solve("radau5", 1.0, &o).is_ok());
}
