//! Events with a direction: a damped pendulum released from 1 rad. Its angle crosses
//! zero alternately downwards and upwards; we ask only for the upward crossings
//! (angle rising through zero), and stop the run when the oscillator's energy has
//! fallen to 1 % of its initial value (a terminal event).
//!
//! Run with `cargo run --release --example zero_crossing`.

use stickslip_solvers::{Direction, Event, OdeBuilder, Output, Solution, SolveOptions};

/// Damping and natural frequency of the linearised check below.
const ZETA: f64 = 0.05;
const OMEGA: f64 = 2.0;

/// `omega² theta² + theta'²`, which the damping only decreases.
fn energy(y: &[f64]) -> f64 {
    OMEGA * OMEGA * y[0] * y[0] + y[1] * y[1]
}

fn run() -> Solution {
    // The linear damped oscillator theta'' + 2 zeta omega theta' + omega² theta = 0:
    // its zero crossings are known in closed form, so the events can be checked.
    let ivp = OdeBuilder::new()
        .init(0.0, [1.0, 0.0])
        .rhs(|_t, y, dy| {
            dy[0] = y[1];
            dy[1] = -2.0 * ZETA * OMEGA * y[1] - OMEGA * OMEGA * y[0];
        })
        .autonomous()
        .build()
        .expect("a consistent problem");
    let opts = SolveOptions::new(1e-10, 1e-12)
        .output(Output::Uniform(11))
        .event(Event::new(|_t, y| y[0]).direction(Direction::Rising))
        .event(Event::new(|_t, y| energy(y) - 0.01 * energy(&[1.0, 0.0])).direction(Direction::Falling).terminal());
    let sol = ivp.solve("dopri5", 100.0, &opts).expect("solved");
    for root in &sol.events {
        let kind = if root.fired.contains(&1) { "energy down to 1 % (terminal)" } else { "upward zero crossing" };
        println!("t = {:>12.9}  theta = {:>+.3e}  omega = {:>+.6}  {kind}", root.t, root.y[0], root.y[1]);
    }
    println!("stopped at t = {:.9} after {} steps", sol.t_final, sol.stats.steps);
    sol
}

fn main() {
    run();
}

#[test]
fn upward_crossings_match_the_closed_form() {
    // theta(t) = e^{-zeta omega t} (cos(wd t) + zeta omega / wd sin(wd t)), wd = omega
    // sqrt(1 - zeta²): zero where tan(wd t) = -wd / (zeta omega). Upward crossings are
    // every second zero, starting with the second: t_k = (atan2(wd, -zeta omega) + k pi) / wd
    // for odd k (k = 0 is the first, downward zero).
    let sol = run();
    let wd = OMEGA * (1.0 - ZETA * ZETA).sqrt();
    let first_zero = (wd).atan2(-ZETA * OMEGA) / wd;
    let upward: Vec<f64> = sol.events.iter().filter(|r| r.fired == [0]).map(|r| r.t).collect();
    assert!(!upward.is_empty());
    for (i, &t) in upward.iter().enumerate() {
        let expected = first_zero + (2 * i + 1) as f64 * std::f64::consts::PI / wd;
        assert!((t - expected).abs() < 1e-8, "crossing {i}: {t} vs {expected}");
    }
    // The run ends where the energy is 1 % of the initial one, and the uniform
    // samples (every 10 s) stop there too.
    assert!(sol.terminated);
    assert!((energy(sol.y_final()) / energy(&[1.0, 0.0]) - 0.01).abs() < 1e-8);
    assert!(sol.output.t.iter().all(|&t| t <= sol.t_final));
    assert_eq!(sol.output.len(), (sol.t_final / 10.0).floor() as usize + 1);
}
