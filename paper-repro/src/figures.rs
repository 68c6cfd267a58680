//! `paper-repro figures`: the paper's Figs. 5–8 from two grinder runs (phase 1
//! and phase 2), each figure as PNG, SVG and the CSV of exactly the plotted
//! samples, plus `manifest.json` with everything needed to reproduce them.
//!
//! The samples come from the dense output on a uniform grid (`SAMPLE_DT`) and at
//! every mode switch (`run_hybrid` with `sample_switches`), so stick intervals
//! appear with the velocity the stick mode holds (exactly zero) and the corners of
//! the stick–slip cycle are drawn where they are.

use crate::cli::FiguresArgs;
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, AtolOut, Parameters, StatsOut};
use crate::plot::{colors, Chart, Legend, Panel, Series, Style, VLine};
use crate::runner::{self, command_line, Grid};
use crate::settings::{parse_settings, solver_options};
use crate::staging::Staging;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;
use stickslip_models::contact::cycle_summary;
use stickslip_models::energy::Energy;
use stickslip_models::run::method_for;
use stickslip_models::ContactMode;
use stickslip_models::ModelRun;
use stickslip_solvers::registry;

/// Method used unless `--method` says otherwise.
pub const DEFAULT_METHOD: &str = "rodas5p";
/// Spacing of the dense-output samples (s): about 240 per idle stick–slip period.
pub const SAMPLE_DT: f64 = 1e-4;
/// Phase-1 time span (s): the first slip at 0.05 s and about ten cycles.
pub const PHASE1_T_END: &str = "0.3";
/// Phase-2 time span (s): idle stick–slip up to `t1`, then the ramp of the
/// cutting force until the table slides steadily.
pub const PHASE2_T_END: &str = "0.6";
/// Figure size for the two-panel time histories (px).
const SIZE_TIME: (u32, u32) = (900, 720);
/// Figure size for the phase portraits (px).
const SIZE_PHASE: (u32, u32) = (900, 560);

/// A rendered figure: PNG bytes, SVG text, CSV bytes.
type Rendered = (Vec<u8>, String, Vec<u8>);

/// One figure's data, as written to its CSV.
struct FigData {
    name: &'static str,
    header: &'static [&'static str],
    rows: Vec<Vec<String>>,
}

#[derive(Serialize)]
struct EventsOut {
    stick: usize,
    slip: usize,
    total: usize,
}

/// The located summary of the last cycle (`cycle_summary`).
#[derive(Serialize)]
struct CycleOut {
    period_s: f64,
    stick_time_s: f64,
    v_max_m_s: f64,
    v_min_m_s: f64,
    v_mean_m_s: f64,
}

#[derive(Serialize)]
struct RunManifest<'a> {
    phase: u8,
    figures: [&'static str; 2],
    t0: f64,
    t_end: f64,
    samples: usize,
    parameters: Parameters<'a>,
    state_names: &'a [String],
    stats: StatsOut,
    events: EventsOut,
    first_slip_s: Option<f64>,
    last_cycle: Option<CycleOut>,
    /// The energy account of the run (J).
    energy: Option<Energy>,
    v1_final_m_s: f64,
    wall_s: Option<f64>,
}

#[derive(Serialize)]
struct Timing {
    total_s: f64,
    integration_s: f64,
    plotting_s: f64,
    writing_s: f64,
}

#[derive(Serialize)]
struct FileOut {
    name: String,
    bytes: usize,
}

#[derive(Serialize)]
struct Manifest<'a> {
    command: String,
    crate_name: &'static str,
    crate_version: &'static str,
    model: &'static str,
    method: &'static str,
    method_family: &'static str,
    method_order: usize,
    rtol: f64,
    atol: AtolOut,
    sample_dt_s: f64,
    sample_switches: bool,
    f0: Option<f64>,
    v0: Option<f64>,
    t1: Option<f64>,
    runs: Vec<RunManifest<'a>>,
    files: Vec<FileOut>,
    timing: Option<Timing>,
    notes: &'static str,
}

const NOTES: &str = "Samples: dense output of the method on a uniform grid of sample_dt_s, plus the state \
just after every mode switch (two rows at a switch time: before and after). Units in the CSV files: s, mm, mm/s. \
Timing fields are the only non-deterministic content (null with --no-timing).";

fn mm(x: f64) -> f64 {
    x * 1e3
}

/// The rows `t, x1, v1, mode` of a run (mm, mm/s).
fn samples_mm(run: &ModelRun) -> Result<Vec<(f64, f64, f64, ContactMode)>, CliError> {
    let ix = run.index_of("x1").ok_or_else(|| bad("grinder model has no state x1"))?;
    let iv = run.index_of("v1").ok_or_else(|| bad("grinder model has no state v1"))?;
    Ok((0..run.samples.len())
        .map(|k| {
            let y = run.samples.state(k);
            (run.samples.t[k], mm(y[ix]), mm(y[iv]), run.sample_modes[k])
        })
        .collect())
}

fn time_rows(s: &[(f64, f64, f64, ContactMode)]) -> Vec<Vec<String>> {
    s.iter().map(|&(t, x, v, m)| vec![fmt_num(t), fmt_num(x), fmt_num(v), m.name().to_string()]).collect()
}

fn phase_rows(s: &[(f64, f64, f64, ContactMode)]) -> Vec<Vec<String>> {
    s.iter().map(|&(t, x, v, m)| vec![fmt_num(x), fmt_num(v), fmt_num(t), m.name().to_string()]).collect()
}

fn csv_bytes(f: &FigData) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| bad(format!("cannot format {}.csv: {e}", f.name));
    w.write_record(f.header).map_err(e)?;
    for r in &f.rows {
        w.write_record(r).map_err(e)?;
    }
    w.into_inner().map_err(|e| bad(format!("cannot format {}.csv: {e}", f.name)))
}

/// `1e-8` rather than `0.00000001` in captions.
fn short(x: f64) -> String {
    let a = x.abs();
    if x != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{}", (x * 1e6).round() / 1e6)
    }
}

struct Captions {
    common: String,
}

impl Captions {
    fn new(run: &ModelRun, method: &str, rtol: f64) -> Self {
        let f0 = run.number("f0").unwrap_or(f64::NAN);
        let v0 = run.number("v0").unwrap_or(f64::NAN);
        let fr = run
            .parameters
            .iter()
            .find(|(k, _)| k == "friction")
            .map(|(_, v)| match v {
                stickslip_models::ParamValue::Text(t) => t.clone(),
                stickslip_models::ParamValue::Number(x) => x.to_string(),
            })
            .unwrap_or_default();
        Self {
            common: format!(
                "F0 = {} N, v0 = {} mm/s, friction {fr}, method {method}, rtol {}",
                short(f0),
                short(mm(v0)),
                short(rtol)
            ),
        }
    }
}

/// An ordinate range with room for the legend above the data.
fn headroom(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo - 0.05 * span, hi + 0.3 * span)
}

fn time_chart(title: &str, caption: String, s: &[(f64, f64, f64, ContactMode)], v0_mm: f64, t1: Option<f64>) -> Chart {
    let mut px = Panel::new("t [s]", "x1 [mm]");
    px.series.push(Series {
        label: "x1, table displacement".into(),
        points: s.iter().map(|r| (r.0, r.1)).collect(),
        color: colors::BLUE,
        style: Style::Line,
    });
    let mut pv = Panel::new("t [s]", "v1 [mm/s]");
    pv.series.push(Series {
        label: "v1, table velocity".into(),
        points: s.iter().map(|r| (r.0, r.2)).collect(),
        color: colors::RED,
        style: Style::Line,
    });
    let (ta, tb) = (s.first().map_or(0.0, |r| r.0), s.last().map_or(1.0, |r| r.0));
    pv.series.push(Series {
        label: format!("v0 = {} mm/s, carriage", short(v0_mm)),
        points: vec![(ta, v0_mm), (tb, v0_mm)],
        color: colors::GREY,
        style: Style::Dashed,
    });
    if let Some(t1) = t1 {
        for p in [&mut px, &mut pv] {
            p.vlines.push(VLine {
                x: t1,
                label: format!("t1 = {} s, cutting starts", short(t1)),
                color: colors::GREEN,
                dashed: true,
            });
        }
    }
    px.legend = Legend::UpperLeft;
    pv.legend = Legend::UpperRight;
    pv.y_range = Some(headroom(s.iter().map(|r| r.2).chain([v0_mm])));
    Chart { title: title.into(), caption, panels: vec![px, pv], size: SIZE_TIME }
}

fn phase_chart(title: &str, caption: String, s: &[(f64, f64, f64, ContactMode)], t1: Option<f64>) -> Chart {
    let mut p = Panel::new("x1 [mm]", "v1 [mm/s]");
    match t1 {
        None => p.series.push(Series {
            label: "v1 against x1".into(),
            points: s.iter().map(|r| (r.1, r.2)).collect(),
            color: colors::BLUE,
            style: Style::Thin,
        }),
        Some(t1) => {
            let split = s.partition_point(|r| r.0 < t1);
            let before: Vec<(f64, f64)> = s[..(split + 1).min(s.len())].iter().map(|r| (r.1, r.2)).collect();
            let after: Vec<(f64, f64)> = s[split..].iter().map(|r| (r.1, r.2)).collect();
            p.series.push(Series {
                label: format!("idle, t < t1 = {} s", short(t1)),
                points: before,
                color: colors::BLUE,
                style: Style::Thin,
            });
            p.series.push(Series {
                label: "grinding, t >= t1".into(),
                points: after,
                color: colors::RED,
                style: Style::Thin,
            });
        }
    }
    p.legend = Legend::UpperRight;
    p.y_range = Some(headroom(s.iter().map(|r| r.2)));
    Chart { title: title.into(), caption, panels: vec![p], size: SIZE_PHASE }
}

/// Runs `figures`.
///
/// # Errors
/// Bad input (exit 2) before anything is written; a solver failure or an I/O
/// error (exit 1) leaves no partial output behind.
pub fn run(args: &FiguresArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let user = parse_settings(&args.set)?;
    if user.iter().any(|(k, _)| k == "phase") {
        return Err(bad("--set phase=...: figures runs both phases itself (phase 1 for Figs. 5/7, 2 for 6/8)"));
    }
    let method = args.method.as_deref().unwrap_or(DEFAULT_METHOD);
    let info = registry::method_info(method).map_err(CliError::Setup)?;
    // Build both instances first so that bad keys, values, methods, tolerances and
    // run lengths (samples every SAMPLE_DT) are refused before the output
    // directory is touched.
    let settings = |phase: &str, t_end: &str| -> Vec<(String, String)> {
        let mut s = vec![("phase".to_string(), phase.to_string()), ("t_end".to_string(), t_end.to_string())];
        s.extend(user.iter().cloned());
        s
    };
    let s1 = settings("1", PHASE1_T_END);
    let s2 = settings("2", PHASE2_T_END);
    let mut runs = Vec::with_capacity(2);
    for s in [&s1, &s2] {
        let inst = stickslip_models::build_model("grinder", s)?;
        let is_dae = inst.problem.algebraic_components().iter().any(|&a| a);
        method_for(info.name, "grinder (phase 2, formulation=dae)", is_dae)?;
        let opts = solver_options(args.rtol, args.atol, &args.solver, &inst)?;
        Grid::Spacing(SAMPLE_DT).count(inst.t0, inst.t_end)?;
        runs.push((inst, opts));
    }
    let (rtol, atol) = (runs[0].1.rtol, AtolOut::from(&runs[0].1.atol));
    let mut staging = Staging::new(&args.out)?;

    let t_int = Instant::now();
    let mut done = Vec::with_capacity(2);
    for (inst, opts) in runs {
        done.push(runner::run(inst, info.name, opts, Grid::Spacing(SAMPLE_DT), true)?);
    }
    let (r1, r2) = (&done[0], &done[1]);
    let integration_s = t_int.elapsed().as_secs_f64();

    let d1 = samples_mm(r1)?;
    let d2 = samples_mm(r2)?;
    let t1 = r2.number("t1");
    let cap1 = Captions::new(r1, info.name, rtol).common;
    let cap2 = format!("{}, t1 = {} s", Captions::new(r2, info.name, rtol).common, short(t1.unwrap_or(f64::NAN)));
    let v0_1 = mm(r1.number("v0").unwrap_or(f64::NAN));
    let v0_2 = mm(r2.number("v0").unwrap_or(f64::NAN));
    let figs: Vec<(FigData, Chart)> = vec![
        (
            FigData { name: "fig5", header: &["t_s", "x1_mm", "v1_mm_s", "mode"], rows: time_rows(&d1) },
            time_chart(
                "Fig. 5: displacement x1 and velocity v1 of the table, phase I (no cutting)",
                cap1.clone(),
                &d1,
                v0_1,
                None,
            ),
        ),
        (
            FigData { name: "fig6", header: &["t_s", "x1_mm", "v1_mm_s", "mode"], rows: time_rows(&d2) },
            time_chart(
                "Fig. 6: displacement x1 and velocity v1 of the table, phase II (cutting from t1)",
                cap2.clone(),
                &d2,
                v0_2,
                t1,
            ),
        ),
        (
            FigData { name: "fig7", header: &["x1_mm", "v1_mm_s", "t_s", "mode"], rows: phase_rows(&d1) },
            phase_chart("Fig. 7: phase trajectory v1 against x1, phase I (no cutting)", cap1, &d1, None),
        ),
        (
            FigData { name: "fig8", header: &["x1_mm", "v1_mm_s", "t_s", "mode"], rows: phase_rows(&d2) },
            phase_chart("Fig. 8: phase trajectory v1 against x1, phase II (cutting from t1)", cap2, &d2, t1),
        ),
    ];

    // Rendering (rasterising and deflating the PNGs) costs more than the two
    // integrations: the four figures are rendered in parallel.
    let tp = Instant::now();
    let rendered: Vec<Result<Rendered, CliError>> = figs
        .par_iter()
        .map(|(data, chart)| {
            let png = crate::plot::png(chart).map_err(|e| bad(format!("cannot draw {}.png: {e}", data.name)))?;
            let svg = crate::plot::svg(chart).map_err(|e| bad(format!("cannot draw {}.svg: {e}", data.name)))?;
            Ok((png, svg, csv_bytes(data)?))
        })
        .collect();
    let plotting_s = tp.elapsed().as_secs_f64();
    let tw = Instant::now();
    for ((data, _), r) in figs.iter().zip(rendered) {
        let (png, svg, csv) = r?;
        staging.write(&format!("{}.png", data.name), &png)?;
        staging.write(&format!("{}.svg", data.name), svg.as_bytes())?;
        staging.write(&format!("{}.csv", data.name), &csv)?;
    }
    let writing_s = tw.elapsed().as_secs_f64();

    let files: Vec<FileOut> =
        staging.files().iter().map(|n| FileOut { name: n.clone(), bytes: staging.size(n) }).collect();
    let timing = !args.no_timing;
    let manifest = Manifest {
        command: command_line(),
        crate_name: env!("CARGO_PKG_NAME"),
        crate_version: env!("CARGO_PKG_VERSION"),
        model: "grinder",
        method: info.name,
        method_family: info.family,
        method_order: info.order,
        rtol,
        atol,
        sample_dt_s: SAMPLE_DT,
        sample_switches: true,
        f0: r1.number("f0"),
        v0: r1.number("v0"),
        t1,
        runs: vec![make_run(1, ["fig5", "fig7"], r1, timing), make_run(2, ["fig6", "fig8"], r2, timing)],
        files,
        timing: timing.then(|| Timing { total_s: start.elapsed().as_secs_f64(), integration_s, plotting_s, writing_s }),
        notes: NOTES,
    };
    let mut json = serde_json::to_string_pretty(&manifest)?;
    json.push('\n');
    staging.write("manifest.json", json.as_bytes())?;
    staging.commit(Some("manifest.json"))?;
    crate::outln!(
        "figures: wrote fig5..fig8 (.png, .svg, .csv) and manifest.json to {} (method {}, rtol {}, {} + {} samples)",
        args.out.display(),
        info.name,
        fmt_num(rtol),
        r1.samples.len(),
        r2.samples.len()
    )
}

fn make_run<'a>(phase: u8, figures: [&'static str; 2], r: &'a ModelRun, timing: bool) -> RunManifest<'a> {
    let iv = r.sliding_velocity.unwrap_or(1);
    let cyc = cycle_summary(&r.observed);
    RunManifest {
        phase,
        figures,
        t0: r.t0,
        t_end: r.t_end,
        samples: r.samples.len(),
        parameters: Parameters(&r.parameters),
        state_names: &r.state_names,
        stats: StatsOut::new(&r.stats, r.event_evals),
        events: EventsOut { stick: r.count_kind("stick"), slip: r.count_kind("slip"), total: r.switches.len() },
        first_slip_s: r.switches.iter().find(|s| ContactMode::switch_kind(s.from, s.to) == "slip").map(|s| s.t),
        last_cycle: cyc.map(|c| CycleOut {
            period_s: c.period,
            stick_time_s: c.stick_time,
            v_max_m_s: c.v_max,
            v_min_m_s: c.v_min,
            v_mean_m_s: c.v_mean,
        }),
        energy: r.observed.energy,
        v1_final_m_s: r.final_state.get(iv).copied().unwrap_or(f64::NAN),
        wall_s: timing.then_some(r.wall_s),
    }
}
