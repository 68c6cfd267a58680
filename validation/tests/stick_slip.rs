//! Exact stick–slip switching on the block-on-belt oscillator, against the closed
//! form of the undamped Coulomb case (derived in docs/model.md, "Block on a belt").

use stickslip_models::belt::{coulomb_cycle, Belt};
use stickslip_models::contact::{cycle_summary, FrictionLaw};
use stickslip_models::observe::{self, RunObserver};
use stickslip_models::ContactMode as BeltMode;
use stickslip_solvers::{registry, run_hybrid, HybridOptions, ModeSwitch, Options};

const M: f64 = 1.0;
const K: f64 = 100.0;
const VDR: f64 = 0.1;
const FS: f64 = 2.0;
const FK: f64 = 1.0;

fn run(
    method: &str,
    rtol: f64,
    t_end: f64,
    samples: &[f64],
) -> (Vec<ModeSwitch<BeltMode>>, stickslip_solvers::HybridRun<BeltMode>) {
    let belt = Belt::new(M, K, 0.0, VDR, FrictionLaw::coulomb(FS, FK)).unwrap();
    // Start stuck at rest relative to the belt, at the spring's rest position.
    let mut s = registry::build(method, belt, 0.0, &[0.0, VDR], Options::new(rtol, rtol * 1e-3)).unwrap();
    let out = run_hybrid(&mut s, t_end, samples, &HybridOptions::default()).unwrap();
    (out.switches.clone(), out)
}

/// The registered methods of this toolkit that have dense output (every family but
/// the diffsol adapters, which have their own suite).
fn own_dense_methods() -> Vec<&'static str> {
    stickslip_solvers::registry::methods()
        .filter(|m| m.family != "diffsol" && m.dense_order > 0)
        .map(|m| m.name)
        .collect()
}

#[test]
fn coulomb_belt_event_times_match_the_closed_form() {
    let cycle = coulomb_cycle(M, K, VDR, FS, FK);
    // First stick: from x = 0 to x = fs/k at speed vdr.
    let first_stick = FS / K / VDR;
    // Every own method with dense output (the registry's list, so none is left out).
    // ros3p among them: the belt's modes are linear with constant coefficients, where
    // its published error estimate vanished (2 switches instead of 10, x(4) off by 100 %).
    for method in own_dense_methods() {
        let (sw, _) = run(method, 1e-10, 4.0, &[]);
        assert!(sw.len() >= 10, "{method}: {sw:?}");
        assert_eq!(sw[0].from, BeltMode::Stick);
        // The block falls behind the belt: sliding backwards relative to it (slip-).
        assert_eq!(sw[0].to, BeltMode::SlipMinus);
        assert!((sw[0].t - first_stick).abs() <= 1e-12 * first_stick, "{method}: first slip at {}", sw[0].t);
        for pair in sw.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let expected = if a.to == BeltMode::SlipMinus { cycle.slip } else { cycle.stick };
            assert_eq!(a.to, b.from);
            let rel = ((b.t - a.t) - expected).abs() / expected;
            assert!(rel < 1e-8, "{method}: {:?} lasted {} vs closed form {expected} (rel {rel:e})", a.to, b.t - a.t);
        }
        assert!(sw.iter().all(|s| s.to != BeltMode::SlipPlus), "Coulomb belt never overtakes the belt");
    }
}

#[test]
fn stick_velocity_is_exactly_the_belt_speed_and_amplitude_matches() {
    let cycle = coulomb_cycle(M, K, VDR, FS, FK);
    let times: Vec<f64> = (0..=4000).map(|i| i as f64 * 5e-4).collect();
    for method in ["dopri5", "rodas5p"] {
        let (_, out) = run(method, 1e-10, 2.0, &times);
        let mut x_max = f64::NEG_INFINITY;
        let mut x_min = f64::INFINITY;
        for i in 0..out.samples.len() {
            let y = out.samples.state(i);
            if out.sample_modes[i] == BeltMode::Stick {
                assert_eq!(y[1], VDR, "{method}: velocity in stick must be exactly vdr");
            }
            if out.samples.t[i] > 0.5 {
                x_max = x_max.max(y[0]);
                x_min = x_min.min(y[0]);
            }
        }
        // Sampled extremes approach the exact ones to within the sampling resolution.
        let centre = FK / K;
        assert!((x_max - centre - cycle.amplitude).abs() < 1e-5, "{method}: x_max {x_max}");
        assert!((centre - x_min - cycle.amplitude).abs() < 1e-5, "{method}: x_min {x_min}");
    }
}

#[test]
fn inconsistent_friction_and_non_finite_belt_speed_are_refused() {
    assert!(Belt::new(M, K, 0.0, VDR, FrictionLaw::coulomb(1.0, 2.0)).is_err());
    assert!(Belt::new(M, K, 0.0, VDR, FrictionLaw::coulomb(-1.0, 0.0)).is_err());
    assert!(Belt::new(M, K, 0.0, f64::NAN, FrictionLaw::coulomb(2.0, 1.0)).is_err());
    assert!(Belt::new(M, -K, 0.0, VDR, FrictionLaw::coulomb(2.0, 1.0)).is_err());
}

/// Falling-friction belt (`fs / (1 + delta |v_rel|)`, no closed form): the period
/// and stick time of its stick–slip cycle converge as rtol falls (tolerance
/// proportionality: each value within 10 rtol of the rtol = 1e-12 run, and the
/// differences between successive tolerances shrink), and rodas4 and dopri5 agree
/// with rodas5p to their tolerance.
#[test]
fn falling_belt_period_and_stick_time_converge() {
    let measure = |method: &str, rtol: f64| {
        let belt = Belt::new(M, K, 0.0, VDR, FrictionLaw::falling(FS, 3.0)).unwrap();
        let mut s = registry::build(method, belt, 0.0, &[0.0, VDR], Options::new(rtol, rtol * 1e-3)).unwrap();
        let sw = run_hybrid(&mut s, 3.0, &[], &HybridOptions::default()).unwrap().switches;
        let slips: Vec<usize> = (0..sw.len()).filter(|&i| sw[i].from == BeltMode::Stick).collect();
        assert!(slips.len() >= 4, "{method}: {sw:?}");
        let (a, b) = (slips[slips.len() - 2], slips[slips.len() - 1]);
        let stick_start = (a..b).find(|&i| sw[i].to == BeltMode::Stick).unwrap();
        (sw[b].t - sw[a].t, sw[b].t - sw[stick_start].t)
    };
    let (p_ref, s_ref) = measure("rodas5p", 1e-12);
    let rtols = [1e-4, 1e-6, 1e-8, 1e-10];
    let vals: Vec<(f64, f64)> = rtols.iter().map(|&r| measure("rodas5p", r)).collect();
    for (k, (&rtol, &(per, st))) in rtols.iter().zip(&vals).enumerate() {
        assert!((per - p_ref).abs() < 10.0 * rtol * p_ref, "rtol {rtol:e}: period {per} vs {p_ref}");
        assert!((st - s_ref).abs() < 10.0 * rtol * p_ref, "rtol {rtol:e}: stick {st} vs {s_ref}");
        if k >= 2 {
            assert!((per - vals[k - 1].0).abs() < (vals[k - 1].0 - vals[k - 2].0).abs(), "period at {rtol:e}");
            assert!((st - vals[k - 1].1).abs() < (vals[k - 1].1 - vals[k - 2].1).abs(), "stick at {rtol:e}");
        }
    }
    for method in ["rodas4", "dopri5"] {
        let (per, st) = measure(method, 1e-8);
        assert!((per - p_ref).abs() < 1e-7 * p_ref && (st - s_ref).abs() < 1e-7 * p_ref, "{method}: {per} {st}");
    }
    eprintln!("falling belt: period {p_ref:.12} s, stick {s_ref:.12} s");
}

/// The located cycle summary of the undamped Coulomb belt against the closed form
/// of docs/model.md ("Block on a belt"): the period is slip + stick and the stick
/// time the stick duration; the block rides the belt while stuck, so `v_max = vdr`
/// exactly (the projected stick states); the slip is a harmonic swing about `fk/k`
/// of amplitude `A` at `ω = sqrt(k/m)`, so `v_min = -A ω` (a located extremum);
/// the block is back at `x = fs/k` at every slip start, so the mean velocity is 0.
/// To 1e-8 relative at rtol 1e-10 (as the event times above), with two methods.
#[test]
fn coulomb_belt_summary_matches_the_closed_form() {
    let cycle = coulomb_cycle(M, K, VDR, FS, FK);
    let v_min = -cycle.amplitude * (K / M).sqrt();
    for method in ["rodas5p", "dopri5"] {
        let belt = Belt::new(M, K, 0.0, VDR, FrictionLaw::coulomb(FS, FK)).unwrap();
        let observer = RunObserver::new(&belt, &[], &[]).unwrap();
        let mut s = registry::build(method, belt, 0.0, &[0.0, VDR], Options::new(1e-10, 1e-13)).unwrap();
        let (_, obs) = observe::run(&mut s, 4.0, &[], &HybridOptions::default(), observer).unwrap();
        let sum = cycle_summary(&obs).unwrap_or_else(|| panic!("{method}: no cycle in {:?}", obs.switches));
        let period = cycle.slip + cycle.stick;
        assert!((sum.period - period).abs() < 1e-8 * period, "{method}: period {} vs {period}", sum.period);
        assert!((sum.stick_time - cycle.stick).abs() < 1e-8 * period, "{method}: stick {}", sum.stick_time);
        assert_eq!(sum.v_max, VDR, "{method}");
        assert!((sum.v_min - v_min).abs() < 1e-8 * v_min.abs(), "{method}: v_min {} vs {v_min}", sum.v_min);
        assert!(sum.v_mean.abs() < 1e-8 * VDR, "{method}: mean {}", sum.v_mean);
        assert!((sum.amplitude - 0.5 * (VDR - v_min)).abs() < 1e-8 * VDR, "{method}: amplitude {}", sum.amplitude);
        // Every minimum located in slip is the closed-form one.
        for k in 0..obs.minima.len() {
            let v = obs.minima.state(k)[1];
            assert!((v - v_min).abs() < 1e-8 * v_min.abs(), "{method}: minimum {v} at {}", obs.minima.t[k]);
        }
    }
}

/// diffsol driven natively (its BDF through its own closure API, its root finding on
/// the belt's guards, a restart at every switch: `methods::diffsol::native`, the
/// baseline of docs/performance.md) switches the Coulomb belt at the closed-form times
/// too: the first slip at `fs / (k vdr)` and every stick and slip phase as long as
/// `coulomb_cycle` says, on both of diffsol's backends.
#[test]
fn native_diffsol_hybrid_switches_at_the_closed_form_times() {
    use stickslip_solvers::methods::diffsol::native::solve_bdf_hybrid;
    use stickslip_solvers::options::DiffsolBackend;
    let cycle = coulomb_cycle(M, K, VDR, FS, FK);
    let first_stick = FS / K / VDR;
    for backend in [DiffsolBackend::Nalgebra, DiffsolBackend::Faer] {
        let mut belt = Belt::new(M, K, 0.0, VDR, FrictionLaw::coulomb(FS, FK)).unwrap();
        let rtol = 1e-10;
        let r = solve_bdf_hybrid(&mut belt, 0.0, &[0.0, VDR], 4.0, backend, rtol, &[rtol * 1e-3; 2]).unwrap();
        let sw = &r.switch_times;
        assert!(sw.len() >= 10, "{backend:?}: {sw:?}");
        assert!((sw[0] - first_stick).abs() <= 1e-8 * first_stick, "{backend:?}: first slip at {}", sw[0]);
        // Phases alternate slip, stick, slip, ... from the first switch on.
        for (k, pair) in sw.windows(2).enumerate() {
            let expected = if k % 2 == 0 { cycle.slip } else { cycle.stick };
            let rel = ((pair[1] - pair[0]) - expected).abs() / expected;
            assert!(
                rel < 1e-6,
                "{backend:?}: phase {k} lasted {} vs closed form {expected} (rel {rel:e})",
                pair[1] - pair[0]
            );
        }
        assert!(r.run.steps > 0 && r.run.lu_setups > 0);
    }
}
