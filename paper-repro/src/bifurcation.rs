//! `paper-repro bifurcation`: the branch of periodic orbits in one parameter
//! (`stickslip_models::orbits::continuation`), its special points, a hysteresis
//! check at the end of the stable branch, and, for the grinder's `v0`, the
//! forward sweep of `critical-velocity` (runs from rest, same protocol) overlaid.
//!
//! Writes `branch.csv` (`param, period, amplitude, v_min, v_max, stick_time,
//! stable, multiplier_max, point_type`, then the extra `newton_residual`),
//! `summary.json` (the located points, the run's settings, the checks) and
//! `bifurcation.png/.svg`.

use crate::cli::BifurcationArgs;
use crate::critical::{TRAVEL, T_MIN, WINDOW};
use crate::exit::{bad, CliError};
use crate::orbit::shooting_options;
use crate::output::{fmt_num, Parameters};
use crate::plot::{colors, Chart, Legend, Panel, Series, Style, VLine};
use crate::runner::command_line;
use crate::settings::parse_settings;
use crate::staging::Staging;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::time::Instant;
use stickslip_models::motion::{self, Class};
use stickslip_models::orbits::continuation::{
    classify_fold, continue_branch, continue_from_hopf, Branch, BranchEnd, BranchPoint, ContinuationOptions,
};
use stickslip_models::orbits::shooting::{forward_check, ForwardCheck, ShootingOptions};
use stickslip_models::orbits::ModelSpec;
use stickslip_models::run_model_observed;

/// Relative offset of the hysteresis runs from the end of the stable branch.
const HYSTERESIS_OFFSET: f64 = 1e-3;
/// Length of each hysteresis run, in periods of the orbit.
const HYSTERESIS_PERIODS: f64 = 400.0;
/// Runs of the forward-sweep overlay.
const SWEEP_RUNS: usize = 24;

/// One run of the forward sweep from rest.
#[derive(Debug, Clone, Copy, Serialize)]
struct SweepPoint {
    param: f64,
    class: &'static str,
    amplitude: f64,
}

/// The hysteresis runs around the end of the stable branch.
#[derive(Debug, Clone, Copy, Serialize)]
struct Hysteresis {
    /// Where the runs are centred: the fold, or (without one) the last stable orbit.
    stable_end: f64,
    below: ForwardOut,
    above: ForwardOut,
    /// The oscillation persists below and dies out above: the end is bracketed.
    brackets: bool,
}

#[derive(Debug, Clone, Copy, Serialize)]
struct ForwardOut {
    param: f64,
    duration_s: f64,
    stick_fraction: f64,
    amplitude: f64,
    amplitude_start: f64,
    persists: bool,
}

impl From<ForwardCheck> for ForwardOut {
    fn from(c: ForwardCheck) -> Self {
        Self {
            param: c.param,
            duration_s: c.duration,
            stick_fraction: c.stick_fraction,
            amplitude: c.amplitude,
            amplitude_start: c.amplitude_start,
            persists: c.persists,
        }
    }
}

/// `summary.json`.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    hopf: Option<f64>,
    grazing: Option<f64>,
    fold: Option<f64>,
    period_doubling: Option<f64>,
    /// `"smooth"` (the parameter turns on the branch) or `"grazing"` (the
    /// unstable orbit from the Hopf point grazes where the stable stick–slip
    /// branch ends, and the two merge: a non-smooth fold).
    fold_kind: Option<&'static str>,
    /// Half the bisection bracket of the located grazing.
    grazing_uncertainty: Option<f64>,
    /// Whether every branch ended normally (left the interval, or shrank onto
    /// steady sliding); `false`: partial, see `branches`.
    complete: bool,
    branches: Vec<BranchOut>,
    /// Why the branch from the Hopf point could not be started (null: it was, or there is no Hopf point).
    hopf_branch_error: Option<String>,
    hysteresis: Option<Hysteresis>,
    forward_sweep: Vec<SweepPoint>,
    /// Lowest swept value from which on every forward run is steady.
    forward_critical: Option<f64>,
    command: String,
    model: &'a str,
    param: &'a str,
    from: f64,
    to: f64,
    method: &'a str,
    rtol: f64,
    /// `--atol` (null: the model's rule).
    atol: Option<f64>,
    /// `--h-max` and `--solver` settings, in order.
    solver: &'a [(String, String)],
    parameters: Parameters<'a>,
    wall_s: Option<f64>,
}

/// One branch in `summary.json`.
#[derive(Debug, Serialize)]
struct BranchOut {
    /// `"from"`: from the orbit the motion settles onto at `--from`; `"hopf"`: born at the Hopf point.
    start: &'static str,
    points: usize,
    complete: bool,
    end: String,
    /// The extent of the branch in the parameter.
    param_range: [f64; 2],
}

fn branch_out(start: &'static str, b: &Branch) -> BranchOut {
    let (lo, hi) =
        b.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.param), h.max(p.param)));
    BranchOut {
        start,
        points: b.points.len(),
        complete: b.end.complete(),
        end: end_text(&b.end),
        param_range: [lo, hi],
    }
}

fn end_text(end: &BranchEnd) -> String {
    match end {
        BranchEnd::LeftInterval => "left the interval".into(),
        BranchEnd::ShrankToSteadySliding => "shrank onto steady sliding".into(),
        BranchEnd::MaxPoints => "point limit reached (partial branch)".into(),
        BranchEnd::Stalled(why) => format!("stalled (partial branch): {why}"),
    }
}

/// The CSV row of a branch point.
fn csv_row(p: &BranchPoint, steady_velocity: f64, stable_near: bool) -> Vec<String> {
    let ty = p.point_type.map_or("", |t| t.name()).to_string();
    match &p.orbit {
        Some(o) => vec![
            fmt_num(p.param),
            fmt_num(o.period),
            fmt_num(o.amplitude()),
            fmt_num(o.v_min),
            fmt_num(o.v_max),
            fmt_num(o.stick_time),
            o.stable().to_string(),
            fmt_num(o.multiplier_max),
            ty,
            o.newton.last().map_or_else(String::new, |r| fmt_num(*r)),
        ],
        None => vec![
            fmt_num(p.param),
            fmt_num(p.period),
            "0".into(),
            fmt_num(steady_velocity),
            fmt_num(steady_velocity),
            "0".into(),
            stable_near.to_string(),
            "1".into(),
            ty,
            String::new(),
        ],
    }
}

fn csv_bytes(branches: &[&Branch], steady_velocity: f64) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| bad(format!("cannot write branch.csv: {e}"));
    w.write_record([
        "param",
        "period",
        "amplitude",
        "v_min",
        "v_max",
        "stick_time",
        "stable",
        "multiplier_max",
        "point_type",
        "newton_residual",
        "branch",
        "uncertainty",
    ])
    .map_err(io)?;
    for (k, branch) in branches.iter().enumerate() {
        let mut stable_near = branch.points.iter().find_map(|p| p.orbit.as_ref().map(|o| o.stable())).unwrap_or(false);
        for p in &branch.points {
            if let Some(o) = &p.orbit {
                stable_near = o.stable();
            }
            let mut row = csv_row(p, steady_velocity, stable_near);
            row.push(k.to_string());
            row.push(fmt_num(p.uncertainty));
            w.write_record(row).map_err(io)?;
        }
    }
    w.into_inner().map_err(|e| bad(format!("cannot write branch.csv: {e}")))
}

/// The last stable orbit before the branch first loses stability (or ends).
fn stable_end(branch: &Branch) -> Option<&BranchPoint> {
    let mut last = None;
    for p in &branch.points {
        match &p.orbit {
            Some(o) if o.stable() => last = Some(p),
            Some(_) if last.is_some() => break,
            _ => {}
        }
    }
    last
}

/// The forward sweep from rest (`critical-velocity`'s protocol, phase I).
fn forward_sweep(spec: &ModelSpec, lo: f64, hi: f64, opts: &ShootingOptions) -> Vec<SweepPoint> {
    (0..SWEEP_RUNS)
        .into_par_iter()
        .filter_map(|i| {
            let v0 = lo + (hi - lo) * i as f64 / (SWEEP_RUNS - 1) as f64;
            let t_end = (TRAVEL / v0).max(T_MIN);
            let s = spec.with("v0", v0).with("t_end", t_end);
            let inst = s.build().ok()?;
            let window_start = t_end * (1.0 - WINDOW);
            let observer = motion::observer(&*inst.problem, v0, window_start, inst.t_end).ok()?;
            let run_opts = inst.default_options(opts.rtol.max(1e-9));
            let run = run_model_observed(inst, &opts.method, run_opts, &[], false, observer).ok()?;
            let c = motion::classify(&run.observed, v0, window_start)?;
            Some(SweepPoint { param: v0, class: c.class.name(), amplitude: c.amplitude })
        })
        .collect()
}

fn forward_critical(sweep: &[SweepPoint]) -> Option<f64> {
    let steady = Class::Steady.name();
    let k = sweep.iter().rposition(|p| p.class != steady).map_or(0, |k| k + 1);
    sweep.get(k).map(|p| p.param)
}

/// Points of interest marked on the diagram.
struct Marks {
    hopf: Option<f64>,
    grazing: Option<f64>,
    fold: Option<f64>,
    period_doubling: Option<f64>,
}

fn chart(
    branches: &[&Branch],
    marks: &Marks,
    sweep: &[SweepPoint],
    fwd: Option<f64>,
    scale: f64,
    label: &str,
    caption: String,
) -> Chart {
    let y_label = "amplitude of the sliding velocity [mm/s] (half peak to peak)";
    let mut panel = Panel::new(label, y_label);
    add_branches(&mut panel, branches, scale, None);
    add_marks(&mut panel, marks, scale);
    let pick = |steady: bool| -> Vec<(f64, f64)> {
        sweep
            .iter()
            .filter(|p| (p.class == Class::Steady.name()) == steady)
            .map(|p| (p.param * scale, p.amplitude * 1e3))
            .collect()
    };
    if !sweep.is_empty() {
        panel.series.push(Series {
            label: "forward run from rest: not steady".into(),
            points: pick(false),
            color: colors::GREY,
            style: Style::Markers,
        });
        panel.series.push(Series {
            label: "forward run from rest: steady".into(),
            points: pick(true),
            color: colors::GREY,
            style: Style::HollowMarkers,
        });
    }
    if let Some(v) = fwd {
        panel.vlines.push(VLine {
            x: v * scale,
            label: format!("forward sweep: steady from {}", sig(v * scale)),
            color: colors::GREY,
            dashed: false,
        });
    }
    panel.legend = Legend::UpperRight;
    let mut panels = vec![panel];
    if let Some(window) = zoom_window(branches, marks) {
        let mut zoom = Panel::new(&format!("{label} (zoom on the special points)"), y_label);
        add_branches(&mut zoom, branches, scale, Some(window));
        add_marks(&mut zoom, marks, scale);
        zoom.legend = Legend::UpperRight;
        panels.push(zoom);
    }
    let size = (900, if panels.len() > 1 { 1000 } else { 600 });
    Chart {
        title: "Periodic orbits of the stick-slip system: branch, stability, special points".into(),
        caption,
        panels,
        size,
    }
}

/// The branches as stable (solid) and unstable (dashed) runs, in arclength order
/// (a branch through a fold comes back over the same parameters); with a
/// `window`, only the points inside it.
fn add_branches(panel: &mut Panel, branches: &[&Branch], scale: f64, window: Option<(f64, f64)>) {
    let flush = |run: &mut Vec<(f64, f64)>, stable: Option<bool>, panel: &mut Panel| {
        if let Some(st) = stable.filter(|_| run.len() > 1) {
            let label = if st { "stable orbits" } else { "unstable orbits" };
            let first = !panel.series.iter().any(|s| s.label == label);
            panel.series.push(Series {
                label: if first { label.to_string() } else { String::new() },
                points: run.clone(),
                color: colors::BLUE,
                style: if st { Style::Line } else { Style::Dashed },
            });
        }
        run.clear();
    };
    let inside = |p: f64| window.is_none_or(|(a, b)| (a..=b).contains(&p));
    for branch in branches {
        let mut run: Vec<(f64, f64)> = Vec::new();
        let mut run_stable = None;
        for p in &branch.points {
            if !inside(p.param) {
                flush(&mut run, run_stable, panel);
                continue;
            }
            let amp = p.orbit.as_ref().map_or(0.0, |o| o.amplitude()) * 1e3;
            let st = p.orbit.as_ref().map(|o| o.stable());
            let xy = (p.param * scale, amp);
            if st.is_some() && run_stable.is_some() && st != run_stable {
                let last = run.last().copied();
                flush(&mut run, run_stable, panel);
                run.extend(last);
            }
            if st.is_some() {
                run_stable = st;
            }
            run.push(xy);
        }
        flush(&mut run, run_stable, panel);
    }
}

fn add_marks(panel: &mut Panel, marks: &Marks, scale: f64) {
    for (value, name, color) in [
        (marks.hopf, "Hopf", colors::RED),
        (marks.grazing, "grazing", colors::GREEN),
        (marks.fold, "fold", colors::ORANGE),
        (marks.period_doubling, "period doubling", colors::PURPLE),
    ] {
        if let Some(v) = value {
            panel.vlines.push(VLine { x: v * scale, label: format!("{name} {}", sig(v * scale)), color, dashed: true });
        }
    }
}

/// A parameter window around the special points when they crowd into less than
/// a tenth of the branches' range (the held-ramp grinder's Hopf point and fold
/// lie 0.6 % apart): their span, widened by itself on each side.
fn zoom_window(branches: &[&Branch], marks: &Marks) -> Option<(f64, f64)> {
    let special: Vec<f64> =
        [marks.hopf, marks.grazing, marks.fold, marks.period_doubling].into_iter().flatten().collect();
    let params = || branches.iter().flat_map(|b| b.points.iter().map(|p| p.param));
    let range = params().fold(f64::NEG_INFINITY, f64::max) - params().fold(f64::INFINITY, f64::min);
    let lo = special.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = special.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(1e-3 * lo.abs());
    (special.len() >= 2 && range.is_finite() && span < 0.1 * range).then_some((lo - span, hi + span))
}

/// Seven significant digits, for labels.
fn sig(x: f64) -> String {
    format!("{}", format!("{x:.6e}").parse::<f64>().unwrap_or(x))
}

fn spinner() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    if let Ok(style) = ProgressStyle::with_template("bifurcation {spinner} {pos} points {elapsed_precise} {msg}") {
        pb.set_style(style);
    }
    pb
}

/// Runs `bifurcation`.
///
/// # Errors
/// Bad input or a model without periodic orbits (exit 2) before anything is
/// written; no orbit at `--from` or unwritable output (exit 1). A branch cut short
/// later is written and marked partial.
pub fn run(args: &BifurcationArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let settings = parse_settings(&args.flow.set)?;
    if settings.iter().any(|(k, _)| *k == args.param) {
        return Err(bad(format!(
            "--set {}=...: bifurcation sets {} itself (use --from and --to)",
            args.param, args.param
        )));
    }
    if !(args.from.is_finite() && args.to.is_finite() && args.from != args.to) {
        return Err(bad(format!(
            "--from and --to must be finite and distinct, got {} and {}",
            fmt_num(args.from),
            fmt_num(args.to)
        )));
    }
    let spec = ModelSpec::new(&args.model, &settings);
    let inst = spec.build()?;
    spec.number(&args.param)?;
    // Both ends must be admissible values of the parameter.
    spec.with(&args.param, args.from).build()?;
    spec.with(&args.param, args.to).build()?;
    let shooting = shooting_options(&args.flow, &inst)?;
    let max_points = usize::try_from(args.max_points)
        .ok()
        .filter(|n| (2..=10_000).contains(n))
        .ok_or_else(|| bad(format!("--max-points must be between 2 and 10000, got {}", args.max_points)))?;
    let opts = ContinuationOptions { shooting: shooting.clone(), max_points, ..ContinuationOptions::default() };
    let out_parent_ok = Staging::new(&args.out)?;
    let pb = spinner();
    let branch = continue_branch(&spec, &args.param, args.from, args.to, &opts, &mut |_| pb.inc(1))?;
    // The branch born at the Hopf point (the unstable orbits of a subcritical
    // instability); a failure to start it leaves the first branch standing.
    let from_hopf = continue_from_hopf(&spec, &args.param, args.from, args.to, &opts, &mut |_| pb.inc(1));
    pb.finish_and_clear();
    let (from_hopf, hopf_error) = match from_hopf {
        Ok(b) => (b, None),
        Err(e) => (None, Some(e.to_string())),
    };
    let steady_velocity = stickslip_models::orbits::equilibrium::steady_sliding(&spec.with(&args.param, args.from))
        .map_or(0.0, |e| e.state[inst.problem.sliding_body().map_or(0, |b| b.velocity)]);

    let all: Vec<&Branch> = std::iter::once(&branch).chain(from_hopf.as_ref()).collect();
    let first_of = |f: fn(&Branch) -> Option<f64>| all.iter().find_map(|b| f(b));
    let grazing_point = all
        .iter()
        .flat_map(|b| &b.points)
        .find(|p| p.point_type == Some(stickslip_models::orbits::continuation::PointType::Grazing));
    let grazing = grazing_point.map(|p| p.param);
    // A fold where the parameter turns on a branch; else the non-smooth fold where
    // the stable stick-slip branch ends at a grazing of the branch from the Hopf
    // point (the two meet there: within 1e-4 relative).
    let smooth_fold = first_of(|b| b.fold);
    // A turn of the parameter on either branch; else a non-smooth fold where the
    // unstable orbits from the Hopf point reach the located grazing (within 1e-4
    // relative) and the two branches meet (classify_fold).
    let dir = (args.to - args.from).signum();
    let hopf_top = from_hopf.as_ref().and_then(|b| {
        b.points
            .iter()
            .filter(|p| p.orbit.as_ref().is_some_and(|o| !o.stable()))
            .map(|p| p.param)
            .max_by(|a, b| (dir * a).total_cmp(&(dir * b)))
    });
    let meets = matches!((grazing, hopf_top), (Some(g), Some(t)) if (g - t).abs() <= 1e-4 * g.abs());
    let (fold, fold_kind) = classify_fold(smooth_fold, grazing.filter(|_| smooth_fold.is_some() || meets))
        .map_or((None, None), |(f, k)| (Some(f), Some(k)));
    // Where the branches stall at the grazing, stable stick-slip orbits may have
    // been computed a little past it: the fold is at least the farthest of them
    // (the hysteresis run above bounds it from the other side).
    let farthest_stable = branch
        .points
        .iter()
        .filter(|p| p.orbit.as_ref().is_some_and(|o| o.stable()))
        .map(|p| p.param)
        .max_by(|a, b| (dir * a).total_cmp(&(dir * b)));
    let fold = match (fold, fold_kind, farthest_stable) {
        (Some(f), Some("grazing"), Some(s)) if smooth_fold.is_none() && dir * (s - f) > 0.0 => Some(s),
        _ => fold,
    };
    let marks = Marks { hopf: first_of(|b| b.hopf), grazing, fold, period_doubling: first_of(|b| b.period_doubling) };
    // Hysteresis runs from the last stable orbit, either side of the fold (or of
    // that orbit, without a located fold).
    let hysteresis = stable_end(&branch).and_then(|p| {
        let o = p.orbit.as_ref().expect("stable points have orbits");
        let anchor = fold.unwrap_or(p.param);
        let dp = HYSTERESIS_OFFSET * anchor.abs();
        let toward_end = (args.to - args.from).signum();
        let check = |value: f64| {
            forward_check(&spec, &args.param, value, &o.state, o.period, HYSTERESIS_PERIODS, &shooting)
                .map(ForwardOut::from)
        };
        match (check(anchor - toward_end * dp), check(anchor + toward_end * dp)) {
            (Ok(below), Ok(above)) => {
                Some(Hysteresis { stable_end: anchor, below, above, brackets: below.persists && !above.persists })
            }
            _ => None,
        }
    });
    let (lo, hi) = (args.from.min(args.to), args.from.max(args.to));
    let sweep = if args.model == "grinder" && args.param == "v0" {
        let mut s = forward_sweep(&spec, lo, hi, &shooting);
        s.sort_by(|a, b| a.param.total_cmp(&b.param));
        s
    } else {
        Vec::new()
    };
    let fwd = forward_critical(&sweep).filter(|_| !sweep.is_empty());
    let (scale, label) = if args.param == "v0" { (1e3, "v0 [mm/s]".to_string()) } else { (1.0, args.param.clone()) };
    // The first branch that did not end as it should, for the caption and stdout:
    // a stalled diagram must not read as a complete one.
    let partial = all.iter().find(|b| !b.end.complete());
    let caption = format!(
        "{}{}, {} at rtol {}; branches from {} = {} and from the Hopf point{}",
        args.model,
        settings.iter().map(|(k, v)| format!(" {k}={v}")).collect::<String>(),
        shooting.method,
        fmt_num(shooting.rtol),
        args.param,
        fmt_num(args.from),
        if partial.is_none() { "" } else { " (partial: see summary.json)" }
    );
    let ch = chart(&all, &marks, &sweep, fwd, scale, &label, caption);
    let png = crate::plot::png(&ch).map_err(|e| bad(format!("cannot draw bifurcation.png: {e}")))?;
    let svg = crate::plot::svg(&ch).map_err(|e| bad(format!("cannot draw bifurcation.svg: {e}")))?;
    let mut branches_out = vec![branch_out("from", &branch)];
    branches_out.extend(from_hopf.as_ref().map(|b| branch_out("hopf", b)));
    let summary = Summary {
        hopf: marks.hopf,
        grazing,
        fold,
        period_doubling: marks.period_doubling,
        fold_kind,
        grazing_uncertainty: grazing_point.map(|p| p.uncertainty),
        complete: all.iter().all(|b| b.end.complete()) && hopf_error.is_none(),
        branches: branches_out,
        hopf_branch_error: hopf_error,
        hysteresis,
        forward_sweep: sweep.clone(),
        forward_critical: fwd,
        command: command_line(),
        model: inst.name,
        param: &args.param,
        from: args.from,
        to: args.to,
        method: &shooting.method,
        rtol: shooting.rtol,
        atol: shooting.atol,
        solver: &shooting.solver,
        parameters: Parameters(&inst.parameters),
        wall_s: (!args.no_timing).then(|| start.elapsed().as_secs_f64()),
    };
    let mut staging = out_parent_ok;
    staging.write("branch.csv", &csv_bytes(&all, steady_velocity)?)?;
    staging.write("bifurcation.png", &png)?;
    staging.write("bifurcation.svg", svg.as_bytes())?;
    let mut json = serde_json::to_string_pretty(&summary)?;
    json.push('\n');
    staging.write("summary.json", json.as_bytes())?;
    staging.commit(Some("summary.json"))?;
    let show = |v: Option<f64>| v.map_or_else(|| "none".to_string(), fmt_num);
    crate::outln!(
        "bifurcation: {} points on {} branches; hopf {}, grazing {}, fold {}{}, stable branch ends at {}",
        all.iter().map(|b| b.points.len()).sum::<usize>(),
        all.len(),
        show(marks.hopf),
        show(grazing),
        show(fold),
        fold_kind.map_or(String::new(), |k| format!(" ({k})")),
        show(hysteresis.map(|h| h.stable_end))
    )?;
    if let Some(b) = partial {
        crate::outln!("bifurcation: partial: a branch {}", end_text(&b.end))?;
    }
    crate::outln!("bifurcation: wrote branch.csv, bifurcation.png, .svg and summary.json to {}", args.out.display())
}
