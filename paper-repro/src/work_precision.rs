//! `paper-repro work-precision`: achieved error against cost for several methods
//! and tolerances on one model, as `work_precision.csv`, a log–log plot (error
//! against median wall time, one line per method) and `manifest.json`.
//!
//! Error measures (also in the manifest):
//! - test-set problems with a published reference at the default end time: the
//!   largest relative error of the final state over the components with a
//!   non-zero reference; `scd = -log10(error)` (significant correct digits);
//! - stick–slip models (grinder, belt), which have no published reference: the
//!   largest error of the sliding body's position and velocity over a uniform
//!   grid of `GRID` samples, each relative to the largest magnitude of that
//!   component in the reference, against a reference computed with `rodas5p` at
//!   `rtol = 1e-12` (`REF_RTOL`) on the same grid;
//! - other models without a reference: the final state, relative per component,
//!   against the same tight-tolerance `rodas5p` reference.
//!
//! Stick–slip models also get the error of their switch times
//! ([`switch_time_error`]: the largest shift of a stick/slip switch against the
//! reference run, over the run's length), with its own matched-accuracy table
//! (`matched_switch_times.csv`).
//!
//! Peers: the diffsol adapters (registered methods, on nalgebra by default) and, on
//! ODEs with an analytic Jacobian and no switches, diffsol run natively through its
//! own closure API on its backends ([`NATIVE_PEERS`]; faer-sparse only where the model
//! declares a band or a pattern), as its users run it. The
//! matched-accuracy speed-ups are against the fastest diffsol configuration of the run.
//!
//! Timing: a first run gives the error and the statistics; then `repeats`
//! measurements (at least 3), each of `k` runs with `k` chosen so that one
//! measurement takes more than `MIN_MEASUREMENT` seconds; `wall_s` is the median
//! over the measurements of their time per run. The measurements go in rounds, one
//! measurement of every configuration per round, so that a slow spell of a shared
//! machine falls on all of them; the timed runs sample no output. Runs go one after
//! another (no parallelism), so the timings are not disturbed.

use crate::cli::WorkPrecisionArgs;
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, AtolOut, Parameters};
use crate::plot::{colors, Chart, Legend, Panel, Series, Style};
use crate::runner::{self, command_line, Grid};
use crate::settings::{check_repeats, parse_settings, solver_options};
use crate::staging::Staging;
use serde::Serialize;
use stickslip_models::accuracy::{max_relative_error, switch_time_error};
use stickslip_models::observe::RunObserver;
use stickslip_models::{build_model, run_model_observed, ModelInstance, ModelRun};
use stickslip_solvers::methods::diffsol::native;
use stickslip_solvers::options::DiffsolBackend;
use stickslip_solvers::{registry, Options, Stats};

/// Default tolerances. They start at 1e-2 so that the 4-scd target of the
/// matched-accuracy table is bracketed for the methods that over-deliver at
/// loose tolerances (on HIRES radau5 reaches 4.5 scd at 1e-3 and rodas4 4.6).
pub const DEFAULT_RTOLS: [f64; 9] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
/// Method and tolerance of the computed references.
pub const REF_METHOD: &str = "rodas5p";
/// Relative tolerance of the computed references.
pub const REF_RTOL: f64 = 1e-12;
/// Samples of the trajectory error of stick–slip models.
pub const GRID: usize = 2001;
/// A timed measurement lasts at least this long (s).
pub const MIN_MEASUREMENT: f64 = 0.05;

#[derive(Debug, Clone, Serialize)]
struct Row {
    model: &'static str,
    method: &'static str,
    rtol: f64,
    atol: AtolOut,
    error: f64,
    scd: f64,
    wall_s: f64,
    steps: usize,
    rejected: usize,
    rhs_evals: usize,
    jac_evals: usize,
    lu_decomps: usize,
    measurements: usize,
    runs_per_measurement: usize,
    /// Largest error of the stick/slip switch times (stick–slip models), see
    /// [`switch_time_error`].
    switch_error: Option<f64>,
    /// `-log10(switch_error)`: correct digits of the switch times.
    switch_scd: Option<f64>,
}

#[derive(Serialize)]
struct Skipped {
    method: String,
    reason: String,
}

#[derive(Serialize)]
struct Manifest<'a> {
    command: String,
    crate_name: &'static str,
    crate_version: &'static str,
    model: &'static str,
    parameters: Parameters<'a>,
    t_end: f64,
    error_measure: String,
    reference: String,
    reference_stats: Option<crate::output::StatsOut>,
    atol_rule: String,
    timing_rule: String,
    methods: Vec<&'static str>,
    rtols: Vec<f64>,
    rows: Vec<Row>,
    skipped: Vec<Skipped>,
    failures: Vec<String>,
    matched_rule: String,
    matched_accuracy: Vec<Matched>,
    /// Stick–slip models: the matched-accuracy table on the switch-time digits.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    matched_switch_times: Vec<Matched>,
}

/// How the error of a run is measured.
enum Measure {
    /// Published final-state reference.
    Published(Vec<f64>, &'static str),
    /// Trajectory of components `idx` against a computed reference on the grid.
    Trajectory { idx: Vec<usize>, reference: ModelRun },
    /// Final state against a computed reference.
    Final(ModelRun),
}

impl Measure {
    fn grid(&self) -> Grid {
        match self {
            Measure::Trajectory { .. } => Grid::Count(GRID),
            _ => Grid::Count(2),
        }
    }

    fn describe(&self, names: &[String]) -> (String, String) {
        match self {
            Measure::Published(_, src) => (
                "max relative error of the final state over components with a non-zero reference; scd = -log10(error)"
                    .into(),
                format!("published: {src}"),
            ),
            Measure::Trajectory { idx, .. } => (
                format!(
                    "max over {GRID} uniform samples of |y_i - ref_i| / max|ref_i| for {}; scd = -log10(error)",
                    idx.iter().map(|&i| names[i].as_str()).collect::<Vec<_>>().join(", ")
                ),
                format!("computed: {REF_METHOD} at rtol {REF_RTOL:e}, atol = rtol * atol_scale, same grid"),
            ),
            Measure::Final(_) => (
                "max relative error of the final state over components with a non-zero reference; scd = -log10(error)"
                    .into(),
                format!("computed: {REF_METHOD} at rtol {REF_RTOL:e}, atol = rtol * atol_scale"),
            ),
        }
    }

    fn error(&self, out: &Outcome) -> f64 {
        match self {
            Measure::Published(y, _) => max_relative_error(&out.final_state, y),
            Measure::Final(r) => max_relative_error(&out.final_state, &r.final_state),
            Measure::Trajectory { idx, reference } => {
                let Some(run) = &out.run else { return f64::NAN };
                if run.samples.t != reference.samples.t {
                    return f64::NAN;
                }
                let mut err: f64 = 0.0;
                for &i in idx {
                    let r = reference.component(i);
                    let y = run.component(i);
                    let scale = r.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    if scale > 0.0 {
                        let e = y.iter().zip(&r).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
                        err = err.max(if e.is_nan() { f64::INFINITY } else { e });
                    }
                }
                err
            }
        }
    }

    /// The switch-time error of `out` against the computed reference, for stick–slip
    /// models ([`Measure::Trajectory`]); `None` for the others.
    fn switch_error(&self, out: &Outcome) -> Option<f64> {
        match self {
            Measure::Trajectory { reference, .. } => {
                let times = |r: &ModelRun| r.switches.iter().map(|s| s.t).collect::<Vec<_>>();
                let t = match (&out.run, &out.switch_times) {
                    (Some(run), _) => times(run),
                    (None, Some(t)) => t.clone(),
                    (None, None) => return None,
                };
                Some(switch_time_error(&t, &times(reference), reference.t_end - reference.t0))
            }
            _ => None,
        }
    }
}

/// diffsol run natively through its own `OdeBuilder` closure API
/// (`stickslip_solvers::methods::diffsol::native`), on each of its backends: the peers
/// as diffsol's users run them, beside the adapters. ODEs with an analytic Jacobian;
/// stick–slip ones restarted at every switch, with the guards as diffsol's root
/// functions. The sparse backend runs by default only on models that declare a banded
/// or sparse Jacobian (where its users would take it).
pub const NATIVE_PEERS: [(&str, DiffsolBackend); 3] = [
    ("diffsol-native-nalgebra", DiffsolBackend::Nalgebra),
    ("diffsol-native-faer", DiffsolBackend::Faer),
    ("diffsol-native-faer-sparse", DiffsolBackend::FaerSparse),
];

/// One configuration of the study: a registered method, or a native diffsol peer.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Config {
    Method(&'static str),
    Native(&'static str, DiffsolBackend),
}

impl Config {
    fn name(self) -> &'static str {
        match self {
            Config::Method(m) | Config::Native(m, _) => m,
        }
    }
}

/// What one run gives the study: the final state, the work, the time of building the
/// solver and integrating, and for registered methods the whole run (samples and
/// switches, for the trajectory and switch-time errors).
struct Outcome {
    final_state: Vec<f64>,
    stats: Stats,
    wall_s: f64,
    atol: AtolOut,
    run: Option<ModelRun>,
    /// Switch times of a native stick–slip run (which has no samples: its trajectory
    /// error is not measured, its switch times are).
    switch_times: Option<Vec<f64>>,
}

impl Outcome {
    fn of_run(run: ModelRun) -> Self {
        Self {
            final_state: run.final_state.clone(),
            stats: run.stats,
            wall_s: run.wall_s,
            atol: AtolOut::from(&run.options.atol),
            run: Some(run),
            switch_times: None,
        }
    }

    /// A native diffsol run (restarted at every switch of a stick–slip model, diffsol's
    /// root finding on the guards; a smooth model is one plain run). Its counts are diffsol's: accepted steps,
    /// error-test failures as rejections, its right-hand-side calls, its Jacobians (each
    /// built from `n` products `J v`, counted as one evaluation) and its LU set-ups.
    fn of_native(
        mut inst: ModelInstance,
        opts: &Options,
        name: &str,
        backend: DiffsolBackend,
    ) -> Result<Self, CliError> {
        let n = inst.y0.len();
        let atol = opts.atol_vector(n);
        let (t0, t_end) = (inst.t0, inst.t_end);
        let native::NativeHybridRun { run: r, switch_times } =
            native::solve_bdf_hybrid(&mut *inst.problem, t0, &inst.y0, t_end, backend, opts.rtol, &atol)
                .map_err(|e| CliError::Analysis(format!("{name} failed on {}: {e}", inst.name)))?;
        let stats = Stats {
            steps: r.steps,
            rejected: r.error_test_failures,
            error_test_failures: r.error_test_failures,
            rhs_evals: r.rhs_evals,
            jac_evals: r.jac_products.div_ceil(n.max(1)),
            lu_decomps: r.lu_setups,
            newton_iters: r.newton_iters,
            ..Stats::default()
        };
        let switch_times = Some(switch_times);
        Ok(Self { final_state: r.y, stats, wall_s: r.wall_s, atol: AtolOut::from(&opts.atol), run: None, switch_times })
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn chart(model: &str, rows: &[Row], methods: &[&'static str], caption: String, y_label: &str) -> Chart {
    let mut p = Panel::new("median wall time per run [s]", y_label);
    p.log_x = true;
    p.log_y = true;
    for (k, m) in methods.iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.method == *m && r.error > 0.0 && r.error.is_finite())
            .map(|r| (r.wall_s, r.error))
            .collect();
        if pts.is_empty() {
            continue;
        }
        p.series.push(Series {
            label: (*m).to_string(),
            points: pts,
            color: colors::PALETTE[k % colors::PALETTE.len()],
            style: Style::LineMarkers,
        });
    }
    p.legend = Legend::UpperRight;
    Chart { title: format!("Work-precision: {model}"), caption, panels: vec![p], size: (900, 640) }
}

/// Target accuracies (scd) of the matched-accuracy table.
pub const TARGET_SCD: [f64; 4] = [4.0, 6.0, 8.0, 10.0];
/// The method the matched-accuracy speed-ups are measured against.
pub const BASELINE: &str = "diffsol-bdf";

/// Where a curve of measured `scd` values (in the order measured, loosest
/// tolerance first) reaches `target`: the first segment `(i, i + 1)` whose end
/// points bracket `target`, and the fraction `s` in `[0, 1]` along it. `None`
/// when no segment does (no extrapolation) or a point is not finite.
#[must_use]
pub fn locate_scd(scd: &[f64], target: f64) -> Option<(usize, f64)> {
    if scd.len() == 1 && scd[0] == target {
        return Some((0, 0.0));
    }
    scd.windows(2).enumerate().find_map(|(i, w)| {
        let (a, b) = (w[0], w[1]);
        if !(a.is_finite() && b.is_finite()) || target < a.min(b) || target > a.max(b) {
            None
        } else if a == b {
            Some((i, 0.0))
        } else {
            Some((i, (target - a) / (b - a)))
        }
    })
}

/// The value at accuracy `target` of a positive quantity measured along a curve
/// of `(scd, value)` points (in the order measured): `ln(value)` interpolated
/// linearly in scd on the segment [`locate_scd`] picks; `None` if the curve does
/// not reach `target` or a value is not positive and finite.
#[must_use]
pub fn value_at_scd(points: &[(f64, f64)], target: f64) -> Option<f64> {
    let scd: Vec<f64> = points.iter().map(|p| p.0).collect();
    let (i, s) = locate_scd(&scd, target)?;
    let at = |k: usize| points.get(k).map(|p| p.1).filter(|v| v.is_finite() && *v > 0.0);
    let a = at(i)?;
    if s == 0.0 {
        return Some(a);
    }
    let b = at(i + 1)?;
    if a == b {
        return Some(a);
    }
    Some((a.ln() + s * (b.ln() - a.ln())).exp())
}

/// One method at one target accuracy.
#[derive(Debug, Clone, Serialize)]
struct Matched {
    model: &'static str,
    method: &'static str,
    target_scd: f64,
    wall_s: Option<f64>,
    speedup_vs_diffsol_bdf: Option<f64>,
    /// Against the fastest diffsol configuration (adapters and native runs, every
    /// backend) that reaches the target in this run, and which one that was.
    speedup_vs_fastest_diffsol: Option<f64>,
    fastest_diffsol: Option<&'static str>,
    /// Work at the target, interpolated like the time (log-linear in scd).
    steps: Option<f64>,
    rhs_evals: Option<f64>,
    jac_evals: Option<f64>,
    lu_decomps: Option<f64>,
}

/// Whether `method` is one of diffsol's configurations (an adapter or a native run).
fn is_diffsol(method: &str) -> bool {
    method.starts_with("diffsol-")
}

/// The matched-accuracy table over the accuracy `scd_of` gives each row (the
/// trajectory or final-state digits, or the switch-time digits).
fn matched_accuracy(rows: &[Row], methods: &[&'static str], scd_of: &dyn Fn(&Row) -> f64) -> Vec<Matched> {
    let curve = |m: &str, f: &dyn Fn(&Row) -> f64| -> Vec<(f64, f64)> {
        rows.iter().filter(|r| r.method == m).map(|r| (scd_of(r), f(r))).collect()
    };
    let at = |m: &str, f: &dyn Fn(&Row) -> f64, t: f64| value_at_scd(&curve(m, f), t);
    let mut out = Vec::new();
    for &m in methods {
        for &t in &TARGET_SCD {
            let wall = at(m, &|r| r.wall_s, t);
            let base = at(BASELINE, &|r| r.wall_s, t);
            let speedup = match (base, wall) {
                (Some(b), Some(w)) if methods.contains(&BASELINE) => Some(b / w),
                _ => None,
            };
            let fastest = methods
                .iter()
                .filter(|d| is_diffsol(d))
                .filter_map(|&d| at(d, &|r| r.wall_s, t).map(|w| (d, w)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            // Work counts of 0 (e.g. no Jacobian) stay 0 rather than absent.
            let work = |f: &dyn Fn(&Row) -> f64| {
                wall.and_then(|_| {
                    let pts = curve(m, f);
                    if pts.iter().all(|p| p.1 == 0.0) {
                        Some(0.0)
                    } else {
                        value_at_scd(&pts, t)
                    }
                })
            };
            out.push(Matched {
                model: rows.iter().find(|r| r.method == m).map_or("", |r| r.model),
                method: m,
                target_scd: t,
                wall_s: wall,
                speedup_vs_diffsol_bdf: speedup,
                speedup_vs_fastest_diffsol: wall.zip(fastest).map(|(w, (_, f))| f / w),
                fastest_diffsol: wall.and(fastest).map(|(d, _)| d),
                steps: work(&|r| r.steps as f64),
                rhs_evals: work(&|r| r.rhs_evals as f64),
                jac_evals: work(&|r| r.jac_evals as f64),
                lu_decomps: work(&|r| r.lu_decomps as f64),
            });
        }
    }
    out
}

fn matched_csv_bytes(file: &str, model: &str, rows: &[Matched]) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| bad(format!("cannot format {file}: {e}"));
    w.write_record([
        "model",
        "method",
        "target_scd",
        "wall_s",
        "speedup_vs_diffsol_bdf",
        "speedup_vs_fastest_diffsol",
        "fastest_diffsol",
        "steps",
        "rhs_evals",
        "jac_evals",
        "lu_decomps",
    ])
    .map_err(e)?;
    let opt = |x: Option<f64>| x.map_or(String::new(), fmt_num);
    for r in rows {
        w.write_record([
            model.to_string(),
            r.method.to_string(),
            fmt_num(r.target_scd),
            opt(r.wall_s),
            opt(r.speedup_vs_diffsol_bdf),
            opt(r.speedup_vs_fastest_diffsol),
            r.fastest_diffsol.unwrap_or("").to_string(),
            opt(r.steps),
            opt(r.rhs_evals),
            opt(r.jac_evals),
            opt(r.lu_decomps),
        ])
        .map_err(e)?;
    }
    w.into_inner().map_err(|e| bad(format!("cannot format {file}: {e}")))
}

/// The matched-accuracy table for stdout: one line per method, per target the
/// time in ms and the speed-up against the fastest diffsol configuration.
fn matched_table(what: &str, rows: &[Matched], methods: &[&'static str]) -> String {
    use std::fmt::Write as _;
    let mut s =
        format!("matched accuracy on {what}: wall time [ms] (speed-up vs the fastest diffsol); - = not reached\n");
    let _ = write!(s, "{:<24}", "method");
    for t in TARGET_SCD {
        let _ = write!(s, "{:>20}", format!("scd {t}"));
    }
    s.push('\n');
    for &m in methods {
        let _ = write!(s, "{m:<24}");
        for t in TARGET_SCD {
            let cell = rows.iter().find(|r| r.method == m && r.target_scd == t).and_then(|r| r.wall_s.map(|w| (w, r)));
            let txt = match cell {
                None => "-".to_string(),
                Some((w, r)) => match r.speedup_vs_fastest_diffsol {
                    Some(x) => format!("{:.3} ({x:.2}x)", 1e3 * w),
                    None => format!("{:.3}", 1e3 * w),
                },
            };
            let _ = write!(s, "{txt:>20}");
        }
        s.push('\n');
    }
    s
}

/// The `atol` column: the number, or the per-component values joined by `;`.
fn atol_field(a: &AtolOut) -> String {
    match a {
        AtolOut::Scalar(x) => fmt_num(*x),
        AtolOut::Vector(v) => v.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(";"),
    }
}

fn csv_bytes(rows: &[Row]) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| bad(format!("cannot format work_precision.csv: {e}"));
    w.write_record([
        "model",
        "method",
        "rtol",
        "atol",
        "error",
        "scd",
        "wall_s",
        "steps",
        "rejected",
        "rhs_evals",
        "jac_evals",
        "lu_decomps",
        "switch_error",
        "switch_scd",
    ])
    .map_err(e)?;
    let opt = |x: Option<f64>| x.map_or(String::new(), fmt_num);
    for r in rows {
        w.write_record([
            r.model.to_string(),
            r.method.to_string(),
            fmt_num(r.rtol),
            atol_field(&r.atol),
            fmt_num(r.error),
            fmt_num(r.scd),
            fmt_num(r.wall_s),
            r.steps.to_string(),
            r.rejected.to_string(),
            r.rhs_evals.to_string(),
            r.jac_evals.to_string(),
            r.lu_decomps.to_string(),
            opt(r.switch_error),
            opt(r.switch_scd),
        ])
        .map_err(e)?;
    }
    w.into_inner().map_err(|e| bad(format!("cannot format work_precision.csv: {e}")))
}

/// The model's default atol rule in words (`atol = rtol * s`, or per component).
fn atol_rule(scale: &[f64]) -> String {
    match scale.split_first() {
        Some((&first, rest)) if rest.iter().all(|&s| s == first) => format!("atol = rtol * {}", fmt_num(first)),
        _ => format!("atol_i = rtol * ({})", scale.iter().map(|s| fmt_num(*s)).collect::<Vec<_>>().join(", ")),
    }
}

/// Runs `work-precision`.
///
/// # Errors
/// Bad input (exit 2) before anything is written; a failed reference run or
/// unwritable output (exit 1).
pub fn run(args: &WorkPrecisionArgs) -> Result<(), CliError> {
    let settings = parse_settings(&args.set)?;
    let inst = build_model(&args.model, &settings)?;
    let repeats = check_repeats(args.repeats)?;
    let mut rtols = if args.rtols.is_empty() { DEFAULT_RTOLS.to_vec() } else { args.rtols.clone() };
    // Every tolerance (and every --solver setting) is checked before any output.
    let options_at = |rtol: f64, inst: &ModelInstance| solver_options(rtol, None, &args.solver, inst);
    for &r in &rtols {
        options_at(r, &inst)?;
    }
    options_at(REF_RTOL, &inst)?;
    rtols.sort_by(|a, b| b.total_cmp(a));
    rtols.dedup();
    let is_dae = inst.problem.algebraic_components().iter().any(|&a| a);
    // Native diffsol takes ODEs with an analytic Jacobian (stick–slip ones through its
    // root finding, restarted at every switch).
    let native_refusal = |backend: DiffsolBackend| {
        native::supports(&*inst.problem, inst.t0, &inst.y0, backend).err().map(|e| format!("{}: {e}", inst.name))
    };
    let structured = inst.problem.jacobian_structure() != stickslip_solvers::JacobianStructure::Dense;
    let mut skipped = Vec::new();
    let mut requested: Vec<Config> = Vec::new();
    if args.methods.is_empty() {
        requested.extend(registry::methods().map(|i| Config::Method(i.name)));
        requested.extend(
            NATIVE_PEERS
                .iter()
                .filter(|&&(_, b)| native_refusal(b).is_none() && (structured || b != DiffsolBackend::FaerSparse))
                .map(|&(m, b)| Config::Native(m, b)),
        );
    } else {
        for m in &args.methods {
            let m = m.trim();
            let config = match NATIVE_PEERS.iter().find(|p| p.0 == m) {
                Some(&(name, b)) => Config::Native(name, b),
                None => match registry::method_info(m) {
                    Ok(info) => Config::Method(info.name),
                    Err(_) => {
                        let known: Vec<&str> =
                            registry::methods().map(|i| i.name).chain(NATIVE_PEERS.iter().map(|p| p.0)).collect();
                        return Err(bad(format!("unknown method '{m}' (known: {})", known.join(", "))));
                    }
                },
            };
            if !requested.contains(&config) {
                requested.push(config);
            }
        }
    }
    let mut configs: Vec<Config> = Vec::new();
    for config in requested {
        let refusal = match config {
            Config::Method(m) => {
                let info = registry::method_info(m).map_err(CliError::Setup)?;
                (is_dae && !info.dae)
                    .then(|| format!("{} is a DAE (singular mass matrix); {} is explicit", inst.name, info.name))
            }
            Config::Native(_, backend) => native_refusal(backend),
        };
        match refusal {
            Some(reason) => skipped.push(Skipped { method: config.name().to_string(), reason }),
            None => configs.push(config),
        }
    }
    if configs.is_empty() {
        let why: Vec<String> = skipped.iter().map(|s| format!("{}: {}", s.method, s.reason)).collect();
        return Err(bad(format!("no method to run on {}: {}", inst.name, why.join("; "))));
    }
    let methods: Vec<&'static str> = configs.iter().map(|c| c.name()).collect();
    let model = inst.name;
    let names = inst.state_names.clone();
    let t_end = inst.t_end;
    let parameters = inst.parameters.clone();
    let atol_rule = atol_rule(&inst.atol_scale);
    let mut staging = Staging::new(&args.out)?;
    for s in &skipped {
        crate::output::note(&format!("note: skipping {}: {}", s.method, s.reason));
    }

    // A published reference holds at the default end time only.
    let published = inst.reference.as_ref().filter(|_| !settings.iter().any(|(k, _)| k == "t_end"));
    let measure = match (published, inst.sliding_velocity) {
        (Some(r), _) => Measure::Published(r.y.clone(), r.source),
        (None, sv) => {
            let grid = if sv.is_some() { Grid::Count(GRID) } else { Grid::Count(2) };
            let rinst = build_model(model, &settings)?;
            let ropts = options_at(REF_RTOL, &rinst)?;
            let reference = runner::run(rinst, REF_METHOD, ropts, grid, false)?;
            match sv {
                Some(iv) => {
                    let idx = if iv > 0 { vec![iv - 1, iv] } else { vec![iv] };
                    Measure::Trajectory { idx, reference }
                }
                None => Measure::Final(reference),
            }
        }
    };
    let reference_stats = match &measure {
        Measure::Trajectory { reference, .. } | Measure::Final(reference) => {
            Some(crate::output::StatsOut::new(&reference.stats, reference.event_evals))
        }
        Measure::Published(..) => None,
    };
    let (error_measure, reference) = measure.describe(&names);

    // One run: the model built afresh (not timed), then the solver built and the
    // integration run (timed). The first run of each configuration samples the grid the
    // error measure needs; the timed ones sample nothing, so output is not timed (the
    // sampling is by interpolation and does not change the steps: checked below).
    // The timed runs also leave out the run's summary (extrema, energy integrals: output
    // too, which native diffsol does not compute): `RunObserver::silent`.
    let once = |config: Config, rtol: f64, grid: Grid, timed: bool| -> Result<Outcome, CliError> {
        let inst = build_model(model, &settings)?;
        let opts = options_at(rtol, &inst)?;
        match config {
            Config::Method(m) if timed => {
                let times = grid.times(inst.t0, inst.t_end)?;
                let run = run_model_observed(inst, m, opts, &times, false, RunObserver::silent())?;
                Ok(Outcome::of_run(run))
            }
            Config::Method(m) => Ok(Outcome::of_run(runner::run(inst, m, opts, grid, false)?)),
            Config::Native(m, b) => Outcome::of_native(inst, &opts, m, b),
        }
    };
    let mut first_runs: Vec<(Config, f64, Outcome, usize)> = Vec::new();
    let mut failures = Vec::new();
    for &config in &configs {
        for &rtol in &rtols {
            match once(config, rtol, measure.grid(), false) {
                Ok(first) => {
                    let k = ((MIN_MEASUREMENT / first.wall_s.max(1e-9)).ceil() as usize).clamp(1, 100_000);
                    first_runs.push((config, rtol, first, k));
                }
                Err(e) => {
                    let m = config.name();
                    let line = e.line();
                    let why = line.trim_start_matches("error: ");
                    crate::output::note(&format!("note: {m} at rtol {}: {why}", fmt_num(rtol)));
                    failures.push(format!("{m} rtol {}: {why}", fmt_num(rtol)));
                }
            }
        }
    }
    // Timed measurements in rounds, each round going once over every configuration,
    // so that a slow spell of a shared machine falls on all of them alike.
    let mut per_run: Vec<Vec<f64>> = vec![Vec::with_capacity(repeats); first_runs.len()];
    for _ in 0..repeats {
        for ((config, rtol, first, k), times) in first_runs.iter().zip(per_run.iter_mut()) {
            let mut total = 0.0;
            for _ in 0..*k {
                let o = once(*config, *rtol, Grid::Count(2), true)?;
                if o.stats != first.stats {
                    return Err(CliError::Analysis(format!(
                        "{} at rtol {}: a timed run did different work from the measured one ({:?} vs {:?})",
                        config.name(),
                        fmt_num(*rtol),
                        o.stats,
                        first.stats
                    )));
                }
                total += o.wall_s;
            }
            times.push(total / *k as f64);
        }
    }
    let mut rows = Vec::new();
    for ((config, rtol, first, k), times) in first_runs.into_iter().zip(per_run) {
        let error = measure.error(&first);
        let switch_error = measure.switch_error(&first);
        let s = first.stats;
        rows.push(Row {
            model,
            method: config.name(),
            rtol,
            atol: first.atol,
            error,
            scd: -error.log10(),
            wall_s: median(times),
            steps: s.steps,
            rejected: s.rejected,
            rhs_evals: s.rhs_evals,
            jac_evals: s.jac_evals,
            lu_decomps: s.lu_decomps,
            measurements: repeats,
            runs_per_measurement: k,
            switch_error,
            switch_scd: switch_error.map(|e| -e.log10()),
        });
    }
    let given = if args.set.is_empty() { String::new() } else { format!("{}; ", args.set.join(", ")) };
    let caption = format!(
        "{given}t_end = {}, {atol_rule}; reference: {}; median of {repeats} timed measurements",
        fmt_num(t_end),
        if matches!(measure, Measure::Published(..)) { "published" } else { "rodas5p at rtol 1e-12" }
    );
    let y_label = match &measure {
        Measure::Trajectory { idx, .. } => format!(
            "max error of {} over the run (relative to their range)",
            idx.iter().map(|&i| names[i].as_str()).collect::<Vec<_>>().join(", ")
        ),
        _ => "max relative error of the final state".to_string(),
    };
    let ch = chart(model, &rows, &methods, caption, &y_label);
    let png = crate::plot::png(&ch).map_err(|e| bad(format!("cannot draw work_precision.png: {e}")))?;
    let svg = crate::plot::svg(&ch).map_err(|e| bad(format!("cannot draw work_precision.svg: {e}")))?;
    let matched = matched_accuracy(&rows, &methods, &|r| r.scd);
    let has_switches = rows.iter().any(|r| r.switch_scd.is_some());
    let matched_switches = if has_switches {
        matched_accuracy(&rows, &methods, &|r| r.switch_scd.unwrap_or(f64::NAN))
    } else {
        Vec::new()
    };
    staging.write("work_precision.csv", &csv_bytes(&rows)?)?;
    staging.write("matched_accuracy.csv", &matched_csv_bytes("matched_accuracy.csv", model, &matched)?)?;
    if has_switches {
        let bytes = matched_csv_bytes("matched_switch_times.csv", model, &matched_switches)?;
        staging.write("matched_switch_times.csv", &bytes)?;
    }
    staging.write("work_precision.png", &png)?;
    staging.write("work_precision.svg", svg.as_bytes())?;
    let manifest = Manifest {
        command: command_line(),
        crate_name: env!("CARGO_PKG_NAME"),
        crate_version: env!("CARGO_PKG_VERSION"),
        model,
        parameters: Parameters(&parameters),
        t_end,
        error_measure,
        reference,
        reference_stats,
        atol_rule,
        timing_rule: format!(
            "wall_s = median over {repeats} measurements of (time of k runs) / k, k chosen so that a measurement \
             takes > {MIN_MEASUREMENT} s; the measurements go in rounds over every configuration (interleaved); a \
             run = building the solver and integrating, without output sampling or the run summary (the model \
             build is not timed; native diffsol: building diffsol's problem and solver and integrating)"
        ),
        methods: methods.clone(),
        rtols: rtols.clone(),
        rows: rows.clone(),
        skipped,
        failures,
        matched_rule: format!(
            "per method, ln(wall_s) (and ln of each work count) interpolated linearly in scd on the first segment, in \
             tolerance order, whose measured end points bracket the target; no extrapolation; \
             speedup_vs_diffsol_bdf = wall_s({BASELINE}) / wall_s(method); speedup_vs_fastest_diffsol = the least \
             wall_s of the diffsol configurations (names diffsol-*) at the target / wall_s(method); \
             matched_switch_times: the same on switch_scd = -log10(max |t_switch - t_switch,ref| / (t_end - t0))"
        ),
        matched_accuracy: matched.clone(),
        matched_switch_times: matched_switches.clone(),
    };
    let mut json = serde_json::to_string_pretty(&manifest)?;
    json.push('\n');
    staging.write("manifest.json", json.as_bytes())?;
    staging.commit(Some("manifest.json"))?;
    crate::output::out(&matched_table(model, &matched, &methods))?;
    if has_switches {
        crate::output::out(&matched_table(&format!("{model} switch times"), &matched_switches, &methods))?;
    }
    crate::outln!(
        "work-precision: {model}, {} methods x {} tolerances, {} rows; wrote work_precision.csv, .png, .svg, \
         matched_accuracy.csv{} and manifest.json to {}",
        methods.len(),
        rtols.len(),
        rows.len(),
        if has_switches { ", matched_switch_times.csv" } else { "" },
        args.out.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_on_a_synthetic_curve() {
        // scd 3, 5, 7, 9 at 1, 10, 100, 1000 ms: ln(time) linear in scd.
        let pts = [(3.0, 1e-3), (5.0, 1e-2), (7.0, 1e-1), (9.0, 1.0)];
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() <= 1e-12 * b);
        assert!(close(value_at_scd(&pts, 4.0), 10f64.powf(-2.5)));
        assert!(close(value_at_scd(&pts, 6.0), 10f64.powf(-1.5)));
        assert!(close(value_at_scd(&pts, 5.0), 1e-2), "a measured point");
        assert!(close(value_at_scd(&pts, 9.0), 1.0), "the last point");
        assert_eq!(value_at_scd(&pts, 10.0), None, "no extrapolation above");
        assert_eq!(value_at_scd(&pts, 2.0), None, "no extrapolation below");
        // A curve that turns back: the first crossing in tolerance order counts.
        let back = [(3.0, 1.0), (6.0, 2.0), (5.0, 4.0)];
        assert_eq!(locate_scd(&[3.0, 6.0, 5.0], 5.5), Some((0, 5.0 / 6.0)));
        assert!(close(value_at_scd(&back, 5.5), 2f64.powf(5.0 / 6.0)));
        // Non-finite points break the curve.
        assert_eq!(value_at_scd(&[(3.0, 1.0), (f64::INFINITY, 2.0)], 4.0), None);
        assert_eq!(value_at_scd(&[], 4.0), None);
    }

    fn row(method: &'static str, scd: f64, wall_s: f64) -> Row {
        Row {
            model: "m",
            method,
            rtol: 1e-6,
            atol: AtolOut::Scalar(1e-6),
            error: 10f64.powf(-scd),
            scd,
            wall_s,
            steps: 100,
            rejected: 0,
            rhs_evals: 1000,
            jac_evals: 0,
            lu_decomps: 100,
            measurements: 3,
            runs_per_measurement: 1,
            switch_error: None,
            switch_scd: None,
        }
    }

    #[test]
    fn speedups_against_the_baseline() {
        let rows = [row("a", 3.0, 1e-3), row("a", 7.0, 1e-3), row(BASELINE, 3.0, 4e-3), row(BASELINE, 5.0, 4e-3)];
        let m = matched_accuracy(&rows, &["a", BASELINE], &|r| r.scd);
        assert_eq!(m.len(), 2 * TARGET_SCD.len());
        let get = |method: &str, t: f64| m.iter().find(|r| r.method == method && r.target_scd == t).unwrap();
        assert_eq!(get("a", 4.0).speedup_vs_diffsol_bdf, Some(4.0));
        assert_eq!(get(BASELINE, 4.0).speedup_vs_diffsol_bdf, Some(1.0));
        assert_eq!(get("a", 4.0).jac_evals, Some(0.0));
        assert_eq!(get("a", 6.0).wall_s, Some(1e-3));
        assert_eq!(get("a", 6.0).speedup_vs_diffsol_bdf, None, "baseline misses 6");
        assert_eq!(get(BASELINE, 6.0).wall_s, None);
        assert_eq!(get("a", 8.0).wall_s, None);
        let table = matched_table("m", &m, &["a", BASELINE]);
        assert!(table.contains("4.00x") && table.contains('-'), "{table}");
    }

    /// The fastest diffsol configuration is chosen per target among the methods named
    /// diffsol-*: here the native run is faster at scd 4 (1 ms against the adapter's
    /// 4 ms) and the only one to reach scd 6, so method "a" (0.5 ms at both) is 2x
    /// against it at both targets, while against the adapter alone it is 8x at 4.
    #[test]
    fn speedups_against_the_fastest_diffsol_configuration() {
        let native = "diffsol-native-nalgebra";
        let rows = [
            row("a", 3.0, 5e-4),
            row("a", 7.0, 5e-4),
            row(BASELINE, 3.0, 4e-3),
            row(BASELINE, 5.0, 4e-3),
            row(native, 3.0, 1e-3),
            row(native, 7.0, 1e-3),
        ];
        let m = matched_accuracy(&rows, &["a", BASELINE, native], &|r| r.scd);
        let get = |method: &str, t: f64| m.iter().find(|r| r.method == method && r.target_scd == t).unwrap();
        assert_eq!(get("a", 4.0).speedup_vs_diffsol_bdf, Some(8.0));
        assert_eq!(get("a", 4.0).speedup_vs_fastest_diffsol, Some(2.0));
        assert_eq!(get("a", 4.0).fastest_diffsol, Some(native));
        assert_eq!(get("a", 6.0).speedup_vs_fastest_diffsol, Some(2.0));
        assert_eq!(get(BASELINE, 4.0).speedup_vs_fastest_diffsol, Some(0.25));
        assert_eq!(get("a", 8.0).fastest_diffsol, None, "a does not reach 8");
    }
}
