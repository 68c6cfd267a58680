//! `paper-repro critical-velocity`: sweep the feed velocity `v0`, run the grinder
//! in phase 1 (idle) and phase 2 (grinding) from rest, classify the motion over
//! the last part of each run (steady sliding, stick–slip, or a self-excited
//! oscillation without sticking) and report the critical velocities: the lowest
//! `v0` of the sweep from which on every run slides steadily. The runs are
//! independent and go in parallel (rayon); a progress bar goes to stderr when it
//! is a terminal.
//!
//! Protocol (also in `docs/results.md`): every run starts from rest with the
//! drive spring pre-strained by `x0`. The idle part lasts `T = max(TRAVEL / v0,
//! T_MIN)` (the carriage travels `TRAVEL`, so every `v0` sees about the same
//! number of stick–slip cycles; `--set t_end=T` overrides it). Phase 1 ends at
//! `T` and is classified over its last `WINDOW` fraction. Phase 2 runs the same
//! idle part, cuts from `t1 = T` (`--set t1=...` overrides) for `CUT_SPAN` and is
//! classified over the second half of the cutting, `[t1 + CUT_SPAN/2, t1 +
//! CUT_SPAN]`: the same ramp values (0.063 to 0.126) for every `v0`, so the two
//! phases differ only by the cutting force. (With a longer cut the ramp grows
//! past the value, about 0.09, beyond which linear theory finds steady sliding
//! stable at every `v0`; see docs/results.md.)

use crate::cli::CriticalVelocityArgs;
use crate::cli::SolverArgs;
use crate::exit::{bad, CliError};
use crate::output::AtolOut;
use crate::output::{fmt_num, Parameters};
use crate::plot::{colors, Chart, Legend, Panel, Series, Style, VLine};
use crate::runner::command_line;
use crate::settings::{parse_settings, parse_sweep, solver_options, Sweep};
use crate::staging::Staging;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::time::Instant;
use stickslip_models::grinder::cutting::{CuttingLaw, Ramp};
use stickslip_models::grinder::params::GrinderParams;
use stickslip_models::motion::{self, Class, Classification, AMP_TOL, DECAY_RATIO, NEAR_REST};
use stickslip_models::run::method_for;
use stickslip_models::{run_model_observed, ModelRun, ParamSet};

/// Default sweep (m/s): 0.1 to 4 mm/s in steps of 0.1 mm/s.
pub const DEFAULT_SWEEP: &str = "1e-4:4e-3:40";
/// Carriage travel per run (m).
pub const TRAVEL: f64 = 0.6e-3;
/// Shortest run (s).
pub const T_MIN: f64 = 0.3;
/// Length of the cutting part of a phase-2 run (s).
pub const CUT_SPAN: f64 = 0.2;
/// Fraction of the run, at its end, over which the motion is classified.
pub const WINDOW: f64 = 0.4;
/// Default method.
pub const DEFAULT_METHOD: &str = "rodas5p";

/// Net linear damping of steady sliding at `v0` (N s/m), with the cutting ramp at `r`:
/// `c1 + k S'(v0) + r F_st'(v0)`, `k = 1` for the friction curve and `k = 1/2` for the
/// memory law of eq. 4 (the force is held while decelerating, which halves the
/// in-phase part of the friction force in a small oscillation).
fn net_damping(p: &GrinderParams, v0: f64, r: f64, friction_weight: f64) -> f64 {
    let s = p.friction_law().sliding_dv(v0);
    let cut = CuttingLaw::new(&p.cutting).force_dv(v0);
    p.c1 + friction_weight * s + r * cut
}

#[derive(Debug, Clone, Serialize)]
struct Point {
    phase: u8,
    v0: f64,
    t1: Option<f64>,
    t_end: f64,
    window_start: f64,
    ramp_at_window: f64,
    c_net_curve: f64,
    c_net_memory: f64,
    result: Result<(Classification, usize, usize), String>,
}

struct Job {
    phase: u8,
    v0: f64,
    settings: Vec<(String, String)>,
    params: GrinderParams,
    window_start: f64,
}

fn params_of(settings: &[(String, String)]) -> Result<GrinderParams, CliError> {
    let mut set = ParamSet::new("grinder", stickslip_models::grinder::specs(), settings)?;
    Ok(stickslip_models::grinder::params_from_set(&mut set)?)
}

fn run_job(job: &Job, method: &str, rtol: f64, atol: Option<f64>, solver: &SolverArgs) -> Point {
    let p = &job.params;
    let window_start = job.window_start;
    let r = if job.phase == 2 { Ramp::of(p).value(window_start) } else { 0.0 };
    // Classified from located quantities only: the run needs no samples, and its
    // memory does not grow with its length.
    let res = stickslip_models::build_model("grinder", &job.settings).map_err(CliError::from).and_then(|inst| {
        let opts = solver_options(rtol, atol, solver, &inst)?;
        let observer = motion::observer(&*inst.problem, p.v0, window_start, inst.t_end).map_err(CliError::Setup)?;
        Ok(run_model_observed(inst, method, opts, &[], false, observer)?)
    });
    let result = res.map_err(|e| e.line()).and_then(|run: ModelRun| {
        let c = motion::classify(&run.observed, p.v0, window_start)
            .ok_or_else(|| "the run did not reach its classification window".to_string())?;
        Ok((c, run.stats.steps, run.stats.rejected))
    });
    Point {
        phase: job.phase,
        v0: job.v0,
        t1: (job.phase == 2).then_some(p.t1),
        t_end: p.t_end,
        window_start,
        ramp_at_window: r,
        c_net_curve: net_damping(p, p.v0, r, 1.0),
        c_net_memory: net_damping(p, p.v0, r, 0.5),
        result,
    }
}

/// The critical velocity of one phase: the lowest swept `v0` from which on every
/// run is steady, with the highest non-steady `v0` below it.
#[derive(Debug, Clone, Copy, Serialize)]
struct Critical {
    phase: u8,
    /// Lowest `v0` with only steady runs from it on (None: the top of the sweep is not steady).
    v_crit: Option<f64>,
    /// Highest `v0` whose run is not steady (None: all steady).
    last_unsteady: Option<f64>,
    /// `v_crit` is the bottom of the sweep (steady everywhere).
    below_range: bool,
    /// Linear prediction (friction curve): where the net damping of the swept runs turns positive.
    linear_curve: Option<f64>,
    /// Linear prediction with the memory law's halved friction slope.
    linear_memory: Option<f64>,
}

/// Where `f` (sampled at increasing `v`) last turns from negative to positive, by
/// linear interpolation; `Some(v[0])` if it is positive everywhere is not reported
/// (None), nor is a crossing when it is negative at the top.
fn last_crossing(v: &[f64], f: &[f64]) -> Option<f64> {
    if f.last().is_none_or(|&x| x <= 0.0) {
        return None;
    }
    let k = f.iter().rposition(|&x| x <= 0.0)?;
    let (va, vb, fa, fb) = (v[k], v[k + 1], f[k], f[k + 1]);
    Some(va + (vb - va) * (-fa) / (fb - fa))
}

fn critical(phase: u8, all: &[&Point]) -> Critical {
    // Failed runs say nothing about the motion: left out (and listed in the manifest).
    let pts: Vec<&Point> = all.iter().copied().filter(|p| p.result.is_ok()).collect();
    let steady = |p: &Point| matches!(&p.result, Ok((c, ..)) if c.class == Class::Steady);
    let last_unsteady = pts.iter().rev().find(|p| !steady(p)).map(|p| p.v0);
    let v_crit = match last_unsteady {
        None => pts.first().map(|p| p.v0),
        Some(vu) => pts.iter().find(|p| p.v0 > vu).map(|p| p.v0),
    };
    let v: Vec<f64> = pts.iter().map(|p| p.v0).collect();
    let curve: Vec<f64> = pts.iter().map(|p| p.c_net_curve).collect();
    let memory: Vec<f64> = pts.iter().map(|p| p.c_net_memory).collect();
    Critical {
        phase,
        v_crit,
        last_unsteady,
        below_range: last_unsteady.is_none(),
        linear_curve: last_crossing(&v, &curve),
        linear_memory: last_crossing(&v, &memory),
    }
}

/// Phase-1 closed form for the `paper`/`falling` laws: steady sliding is unstable
/// below `((F0 A B / c1)^(1/2) - 1) / (A B)` (v in mm/s, `c1` in N per mm/s);
/// `weight` 1/2 for the memory law.
fn closed_form_threshold(p: &GrinderParams, weight: f64) -> Option<f64> {
    use stickslip_models::grinder::params::FrictionKind;
    if !matches!(p.friction, FrictionKind::Paper | FrictionKind::Falling) {
        return None;
    }
    let ab = p.fric_a * p.fric_b; // s/mm
    let c1 = p.c1 * 1e-3; // N per mm/s
    let q = weight * p.f0 * ab / c1;
    (q > 1.0).then(|| (q.sqrt() - 1.0) / ab * 1e-3)
}

#[derive(Serialize)]
struct Manifest<'a> {
    command: String,
    crate_name: &'static str,
    crate_version: &'static str,
    method: &'static str,
    rtol: f64,
    atol: AtolOut,
    sweep_m_s: [f64; 2],
    sweep_n: usize,
    protocol: Protocol,
    parameters_phase1: Parameters<'a>,
    parameters_phase2: Parameters<'a>,
    critical: Vec<Critical>,
    closed_form_phase1_curve_m_s: Option<f64>,
    closed_form_phase1_memory_m_s: Option<f64>,
    failures: Vec<String>,
    exact_stick_modes: bool,
    wall_s: Option<f64>,
}

#[derive(Serialize)]
struct Protocol {
    travel_m: f64,
    t_min_s: f64,
    cut_span_s: f64,
    window_fraction: f64,
    amp_tol: f64,
    decay_ratio: f64,
    near_rest: f64,
    description: &'static str,
}

const PROTOCOL: &str = "Each run starts from rest (drive spring pre-strained by x0). Idle part: T = max(travel_m / v0, \
t_min_s), or t_end if set. Phase 1 ends at T and is classified over its last window_fraction. Phase 2 cuts from t1 = T (or \
t1 if set) until t1 + cut_span_s and is classified over [t1 + cut_span_s/2, t1 + cut_span_s]. Classes: stick-slip if the \
table sticks in the window (exact stick mode, or |v1| <= near_rest v0 for a smooth friction law), steady if the half \
peak-to-peak amplitude of v1 is below amp_tol v0 or the amplitude in the second half of the window is below decay_ratio \
times that in the first half, else oscillating. Every figure is located on the dense output, independent of any sampling: \
v1's extrema as roots of its acceleration, stick time from the located switches (or near_rest crossings), the mean as the \
displacement over the window (stickslip_models::motion). The critical velocity of a phase is the lowest swept v0 from which on \
every (successful) run is steady. Linear predictions: v0 where the net damping c1 + S'(v0) + r F_st'(v0) (r the ramp at \
the window start) of the swept runs last turns positive; 'memory' halves S' (eq. 4 holds the force while decelerating).";

fn csv_bytes(points: &[Point]) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| bad(format!("cannot format critical_velocity.csv: {e}"));
    w.write_record([
        "phase",
        "v0_m_s",
        "t1_s",
        "t_end_s",
        "window_start_s",
        "class",
        "amplitude_v1_m_s",
        "v1_min_m_s",
        "v1_max_m_s",
        "v1_mean_m_s",
        "stick_fraction",
        "stick_events_in_window",
        "decay_ratio",
        "ramp_at_window",
        "c_net_curve_N_s_m",
        "c_net_memory_N_s_m",
        "linear_curve",
        "steps",
        "rejected",
        "error",
    ])
    .map_err(e)?;
    for p in points {
        let lin = if p.c_net_curve < 0.0 { "unstable" } else { "stable" };
        let common = [
            p.phase.to_string(),
            fmt_num(p.v0),
            p.t1.map(fmt_num).unwrap_or_default(),
            fmt_num(p.t_end),
            fmt_num(p.window_start),
        ];
        let tail = [fmt_num(p.ramp_at_window), fmt_num(p.c_net_curve), fmt_num(p.c_net_memory), lin.to_string()];
        let mut row: Vec<String> = common.to_vec();
        match &p.result {
            Ok((c, steps, rejected)) => {
                row.extend([
                    c.class.name().to_string(),
                    fmt_num(c.amplitude),
                    fmt_num(c.v_min),
                    fmt_num(c.v_max),
                    fmt_num(c.v_mean),
                    fmt_num(c.stick_fraction),
                    c.stick_events.to_string(),
                    fmt_num(c.decay_ratio),
                ]);
                row.extend(tail);
                row.extend([steps.to_string(), rejected.to_string(), String::new()]);
            }
            Err(msg) => {
                row.push("failed".into());
                row.extend(std::iter::repeat_n(String::new(), 7));
                row.extend(tail);
                row.extend([String::new(), String::new(), msg.clone()]);
            }
        }
        w.write_record(&row).map_err(e)?;
    }
    w.into_inner().map_err(|e| bad(format!("cannot format critical_velocity.csv: {e}")))
}

fn chart(points: &[Point], crit: &[Critical], caption: String) -> Chart {
    let mut amp = Panel::new("v0 [mm/s]", "amplitude of v1 [mm/s] (half peak to peak)");
    let mut stick = Panel::new("v0 [mm/s]", "stick fraction of the window");
    stick.y_range = Some((-0.03, 1.0));
    for (phase, color, name) in [(1u8, colors::BLUE, "phase I (idle)"), (2, colors::RED, "phase II (grinding)")] {
        let mine: Vec<&Point> = points.iter().filter(|p| p.phase == phase).collect();
        let ok: Vec<(f64, &Classification)> =
            mine.iter().filter_map(|p| p.result.as_ref().ok().map(|(c, ..)| (p.v0 * 1e3, c))).collect();
        let pick = |steady: bool| -> Vec<(f64, f64)> {
            ok.iter()
                .filter(|(_, c)| (c.class == Class::Steady) == steady)
                .map(|(v, c)| (*v, c.amplitude * 1e3))
                .collect()
        };
        amp.series.push(Series {
            label: String::new(),
            points: ok.iter().map(|(v, c)| (*v, c.amplitude * 1e3)).collect(),
            color,
            style: Style::Thin,
        });
        amp.series.push(Series {
            label: format!("{name}: stick-slip / oscillating"),
            points: pick(false),
            color,
            style: Style::Markers,
        });
        amp.series.push(Series {
            label: format!("{name}: steady"),
            points: pick(true),
            color,
            style: Style::HollowMarkers,
        });
        stick.series.push(Series {
            label: name.to_string(),
            points: ok.iter().map(|(v, c)| (*v, c.stick_fraction)).collect(),
            color,
            style: Style::LineMarkers,
        });
        if let Some(c) = crit.iter().find(|c| c.phase == phase) {
            if let Some(v) = c.v_crit.filter(|_| !c.below_range) {
                amp.vlines.push(VLine {
                    x: v * 1e3,
                    label: format!("{name}: critical v0 = {} mm/s", short(v * 1e3)),
                    color,
                    dashed: false,
                });
            }
            if let Some(v) = c.linear_curve {
                amp.vlines.push(VLine {
                    x: v * 1e3,
                    label: format!("{name}: linear theory {} mm/s", short(v * 1e3)),
                    color,
                    dashed: true,
                });
            }
        }
    }
    amp.legend = Legend::UpperRight;
    stick.legend = Legend::UpperRight;
    Chart {
        title: "Critical feed velocity: stick-slip against steady sliding, with and without grinding".into(),
        caption,
        panels: vec![amp, stick],
        size: (900, 760),
    }
}

fn short(x: f64) -> String {
    format!("{}", (x * 1000.0).round() / 1000.0)
}

fn progress(n: usize) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(n as u64);
    if let Ok(style) = ProgressStyle::with_template("critical-velocity {bar:40} {pos}/{len} runs {elapsed_precise}") {
        pb.set_style(style);
    }
    pb
}

/// Runs `critical-velocity`.
///
/// # Errors
/// Bad input (exit 2) before anything is written; unwritable output (exit 1).
pub fn run(args: &CriticalVelocityArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let user = parse_settings(&args.set)?;
    for key in ["phase", "v0"] {
        if user.iter().any(|(k, _)| k == key) {
            return Err(bad(format!(
                "--set {key}=...: critical-velocity sets {key} itself (use --v0 FROM:TO:N for the sweep)"
            )));
        }
    }
    let sweep: Sweep = parse_sweep("--v0", args.v0.as_deref().unwrap_or(DEFAULT_SWEEP))?;
    let method = args.method.as_deref().unwrap_or(DEFAULT_METHOD);
    let info = stickslip_solvers::registry::method_info(method).map_err(CliError::Setup)?;
    let number = |key: &str| -> Result<Option<f64>, CliError> {
        user.iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.parse::<f64>().map_err(|_| bad(format!("--set {key}={v}: not a number"))))
            .transpose()
    };
    let (user_t_end, user_t1) = (number("t_end")?, number("t1")?);
    let rest: Vec<(String, String)> = user.iter().filter(|(k, _)| k != "t_end" && k != "t1").cloned().collect();
    let v0s: Vec<f64> =
        (0..sweep.n).map(|i| sweep.from + (sweep.to - sweep.from) * i as f64 / (sweep.n - 1) as f64).collect();
    let mut jobs = Vec::with_capacity(2 * v0s.len());
    for phase in [1u8, 2] {
        for &v0 in &v0s {
            let idle = user_t_end.unwrap_or_else(|| (TRAVEL / v0).max(T_MIN));
            let mut s = vec![("phase".to_string(), phase.to_string()), ("v0".to_string(), fmt_num(v0))];
            s.extend(rest.iter().cloned());
            let window_start = if phase == 1 {
                s.push(("t_end".into(), fmt_num(idle)));
                idle * (1.0 - WINDOW)
            } else {
                let t1 = user_t1.unwrap_or(idle);
                s.push(("t1".into(), fmt_num(t1)));
                s.push(("t_end".into(), fmt_num(t1 + CUT_SPAN)));
                t1 + 0.5 * CUT_SPAN
            };
            let params = params_of(&s).map_err(|e| {
                bad(format!(
                    "the phase-{phase} run at v0 = {} m/s: {}",
                    fmt_num(v0),
                    e.line().trim_start_matches("error: ")
                ))
            })?;
            jobs.push(Job { phase, v0, settings: s, params, window_start });
        }
    }
    // Bad keys, values and methods are refused before the output directory is touched.
    let mut first_opts = None;
    for j in [&jobs[0], &jobs[jobs.len() - 1]] {
        let inst = stickslip_models::build_model("grinder", &j.settings)?;
        let is_dae = inst.problem.algebraic_components().iter().any(|&a| a);
        method_for(info.name, "grinder", is_dae)?;
        first_opts.get_or_insert(solver_options(args.rtol, args.atol, &args.solver, &inst)?);
    }
    let first_opts = first_opts.expect("the sweep has at least two jobs");
    let (rtol, atol) = (first_opts.rtol, AtolOut::from(&first_opts.atol));
    let mut staging = Staging::new(&args.out)?;
    let pb = progress(jobs.len());
    let points: Vec<Point> = jobs
        .par_iter()
        .map(|j| {
            let p = run_job(j, info.name, args.rtol, args.atol, &args.solver);
            pb.inc(1);
            p
        })
        .collect();
    pb.finish_and_clear();

    let crit: Vec<Critical> =
        [1u8, 2].iter().map(|&ph| critical(ph, &points.iter().filter(|p| p.phase == ph).collect::<Vec<_>>())).collect();
    let failures: Vec<String> = points
        .iter()
        .filter_map(|p| p.result.as_ref().err().map(|e| format!("phase {} v0 {}: {e}", p.phase, fmt_num(p.v0))))
        .collect();
    let exact_stick = points.iter().any(|p| matches!(&p.result, Ok((c, ..)) if c.exact_stick));
    let p1 = &jobs[0].params;
    let caption = format!(
        "F0 = {} N, friction {}, {}, rtol {}; phase I: last {}% of the run; phase II: {}-{} s after t1",
        fmt_num(p1.f0),
        p1.friction.as_str(),
        info.name,
        fmt_num(rtol),
        (WINDOW * 100.0).round(),
        fmt_num(0.5 * CUT_SPAN),
        fmt_num(CUT_SPAN)
    );
    let ch = chart(&points, &crit, caption);
    let png = crate::plot::png(&ch).map_err(|e| bad(format!("cannot draw critical_velocity.png: {e}")))?;
    let svg = crate::plot::svg(&ch).map_err(|e| bad(format!("cannot draw critical_velocity.svg: {e}")))?;
    staging.write("critical_velocity.csv", &csv_bytes(&points)?)?;
    staging.write("critical_velocity.png", &png)?;
    staging.write("critical_velocity.svg", svg.as_bytes())?;
    let inst1 = stickslip_models::build_model("grinder", &jobs[0].settings)?;
    let inst2 = stickslip_models::build_model("grinder", &jobs[jobs.len() - 1].settings)?;
    let manifest = Manifest {
        command: command_line(),
        crate_name: env!("CARGO_PKG_NAME"),
        crate_version: env!("CARGO_PKG_VERSION"),
        method: info.name,
        rtol,
        atol,
        sweep_m_s: [sweep.from, sweep.to],
        sweep_n: sweep.n,
        protocol: Protocol {
            travel_m: TRAVEL,
            t_min_s: T_MIN,
            cut_span_s: CUT_SPAN,
            window_fraction: WINDOW,
            amp_tol: AMP_TOL,
            decay_ratio: DECAY_RATIO,
            near_rest: NEAR_REST,
            description: PROTOCOL,
        },
        parameters_phase1: Parameters(&inst1.parameters),
        parameters_phase2: Parameters(&inst2.parameters),
        critical: crit.clone(),
        closed_form_phase1_curve_m_s: closed_form_threshold(p1, 1.0),
        closed_form_phase1_memory_m_s: closed_form_threshold(p1, 0.5),
        failures: failures.clone(),
        exact_stick_modes: exact_stick,
        wall_s: (!args.no_timing).then(|| start.elapsed().as_secs_f64()),
    };
    let mut json = serde_json::to_string_pretty(&manifest)?;
    json.push('\n');
    staging.write("manifest.json", json.as_bytes())?;
    staging.commit(Some("manifest.json"))?;

    let mm = |v: Option<f64>| v.map_or_else(|| "none in the sweep".to_string(), |x| format!("{} mm/s", short(x * 1e3)));
    for c in &crit {
        let measured = match (c.v_crit, c.below_range) {
            (Some(v), false) => format!("{} (last unsteady run at {})", mm(Some(v)), mm(c.last_unsteady)),
            (Some(v), true) => format!("at or below {} (every run steady)", mm(Some(v))),
            (None, _) => "above the sweep (the fastest run is not steady)".to_string(),
        };
        crate::outln!(
            "phase {}: critical velocity {measured}; linear theory {} (friction curve), {} (memory law)",
            c.phase,
            mm(c.linear_curve),
            mm(c.linear_memory)
        )?;
    }
    if !failures.is_empty() {
        crate::output::note(&format!(
            "warning: {} of {} runs failed (see critical_velocity.csv)",
            failures.len(),
            points.len()
        ));
    }
    crate::outln!(
        "critical-velocity: wrote critical_velocity.csv, .png, .svg and manifest.json to {}",
        args.out.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_and_closed_form() {
        assert_eq!(last_crossing(&[1.0, 2.0, 3.0], &[-1.0, -1.0, 1.0]), Some(2.5));
        assert_eq!(last_crossing(&[1.0, 2.0], &[1.0, 1.0]), None);
        assert_eq!(last_crossing(&[1.0, 2.0], &[-1.0, -1.0]), None);
        let p = GrinderParams::default();
        let v = closed_form_threshold(&p, 1.0).unwrap();
        assert!((v - 1.5938e-3).abs() < 1e-6, "{v}");
        // The net damping at the closed-form threshold vanishes.
        assert!(net_damping(&GrinderParams { v0: v, ..p.clone() }, v, 0.0, 1.0).abs() < 1e-6);
    }
}
