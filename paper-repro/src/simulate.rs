//! `paper-repro simulate`: one model, one method, to one end time.

use crate::cli::SimulateArgs;
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, print_json, CsvOut, EventOut, Parameters, SimulateReport, StatsOut, SummaryOut};
use crate::settings::{
    check_atol, check_max_steps, check_options_for, check_rtol, check_samples, check_t_end, parse_settings,
};
use std::path::Path;
use std::time::Instant;
use stickslip_models::contact::cycle_summary;
use stickslip_models::{build_model, model_params, ContactMode, ParamValue};
use stickslip_solvers::integrate::sample_times;
use stickslip_solvers::{registry, run_hybrid, HybridOptions, Options, SolverError, Stepper, Trajectory};

/// The model parameter that `--t-end` sets, where a model has it.
const T_END_KEY: &str = "t_end";

/// Significant correct digits against a reference (shared with the studies).
pub use stickslip_models::accuracy::scd;

/// Runs `simulate`.
///
/// # Errors
/// Bad input (exit 2) or a failed integration or output (exit 1).
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let mut settings = parse_settings(&args.set)?;
    let rtol = check_rtol(args.rtol)?;
    let atol = check_atol(args.atol)?;
    let samples = check_samples(args.samples)?;
    let mut opts = Options::new(rtol, atol);
    if let Some(n) = args.max_steps {
        opts = opts.with_max_steps(check_max_steps(n)?);
    }
    if let Some(t) = args.t_end {
        check_t_end(t, f64::NEG_INFINITY)?;
        // Models with a `t_end` parameter get `--t-end` as that parameter, so the
        // recorded parameters and the reference (valid only at the published end
        // time) stay consistent with the run.
        if model_params(&args.model)?.iter().any(|p| p.key == T_END_KEY) {
            settings.push((T_END_KEY.to_string(), fmt_num(t)));
        }
    }
    let inst = build_model(&args.model, &settings)?;
    let info = registry::method_info(&args.method).map_err(CliError::Setup)?;
    let t_end = check_t_end(args.t_end.unwrap_or(inst.t_end), inst.t0)?;
    if !info.dae && inst.problem.algebraic_components().iter().any(|&a| a) {
        return Err(bad(format!(
            "method '{}' cannot solve '{}': it is a DAE (singular mass matrix) and the method is not DAE capable",
            info.name, inst.name
        )));
    }
    check_options_for(&opts, inst.name, &inst.y0)?;
    let csv = args.csv.as_deref().map(CsvOut::prepare).transpose()?;

    let model_name = inst.name;
    let (t0, y0) = (inst.t0, inst.y0);
    let state_names = inst.state_names;
    let sliding_velocity = inst.sliding_velocity;
    let parameters = inst.parameters;
    // A reference holds for the model's default end time only.
    let reference = inst.reference.filter(|_| t_end == inst.t_end);

    let start = Instant::now();
    let mut stepper = registry::build(info.name, inst.problem, t0, &y0, opts).map_err(CliError::Setup)?;
    let fail = |e: SolverError, t_reached: f64| CliError::Solver {
        model: model_name.to_string(),
        method: info.name.to_string(),
        source: Box::new(e),
        t_reached,
    };
    // Every model is a hybrid system (smooth ones have no guards), so one driver runs
    // them all; samples on the output grid come from the dense output.
    let grid = sample_times(t0, t_end, samples);
    let hopts = HybridOptions { sample_switches: false, ..HybridOptions::default() };
    let run = run_hybrid(&mut stepper, t_end, &grid, &hopts).map_err(|e| fail(e, stepper.t()))?;
    let traj: Option<Trajectory> = args.csv.is_some().then(|| run.samples.clone());
    let wall_s = start.elapsed().as_secs_f64();

    if let (Some(csv), Some(traj)) = (csv, &traj) {
        csv.write(&state_names, traj)?;
    }
    let final_state = stepper.y();
    let accuracy = reference.as_ref().and_then(|r| scd(final_state, &r.y));
    let report = SimulateReport {
        model: model_name,
        method: info.name,
        rtol,
        atol,
        t0,
        t_end,
        parameters: Parameters(&parameters),
        state_names: &state_names,
        final_state,
        stats: StatsOut::from(stepper.stats()),
        events: run
            .switches
            .iter()
            .map(|sw| EventOut {
                t: sw.t,
                kind: ContactMode::switch_kind(sw.from, sw.to).to_string(),
                from: sw.from.name().to_string(),
                to: sw.to.name().to_string(),
            })
            .collect(),
        summary: sliding_velocity.map(|iv| {
            let v: Vec<f64> = (0..run.samples.len()).map(|i| run.samples.state(i)[iv]).collect();
            let sum = cycle_summary(&run.switches, &run.samples.t, &v, t_end);
            SummaryOut {
                period: sum.map(|c| c.period),
                stick_time: sum.map(|c| c.stick_time),
                v_max: sum.map(|c| c.v_max),
            }
        }),
        reference_scd: accuracy.map(|(_, s)| s).filter(|s| s.is_finite()),
        reference_max_rel_error: accuracy.map(|(e, _)| e),
        reference_source: reference.as_ref().map(|r| r.source),
        wall_s,
    };
    if args.json {
        print_json(&report)
    } else {
        print_human(&report, info, args.csv.as_deref().zip(traj.as_ref().map(Trajectory::len)))
    }
}

fn print_human(
    r: &SimulateReport<'_>,
    info: &registry::MethodInfo,
    csv: Option<(&Path, usize)>,
) -> Result<(), CliError> {
    crate::outln!("model      {} on [{}, {}] s", r.model, fmt_num(r.t0), fmt_num(r.t_end))?;
    crate::outln!(
        "method     {} ({}, order {}, dense order {}), rtol {}, atol {}",
        r.method,
        info.family,
        info.order,
        info.dense_order,
        fmt_num(r.rtol),
        fmt_num(r.atol)
    )?;
    let params: Vec<String> = r
        .parameters
        .0
        .iter()
        .map(|(k, v)| match v {
            ParamValue::Number(x) => format!("{k}={}", fmt_num(*x)),
            ParamValue::Text(t) => format!("{k}={t}"),
        })
        .collect();
    crate::outln!("parameters {}", if params.is_empty() { "(none)".to_string() } else { params.join(" ") })?;
    crate::outln!("final state at t = {}:", fmt_num(r.t_end))?;
    let w = r.state_names.iter().map(String::len).max().unwrap_or(1);
    for (name, v) in r.state_names.iter().zip(r.final_state) {
        crate::outln!("  {name:<w$} = {}", fmt_num(*v))?;
    }
    let s = &r.stats;
    crate::outln!(
        "work       {} steps ({} rejected), {} rhs, {} jac, {} lu, {} solves",
        s.steps,
        s.rejected,
        s.rhs_evals,
        s.jac_evals,
        s.lu_decomps,
        s.linear_solves
    )?;
    match (r.reference_max_rel_error, r.reference_source) {
        (Some(e), Some(src)) => {
            let scd = r.reference_scd.map_or_else(|| "exact".to_string(), |d| format!("{d:.2}"));
            crate::outln!("accuracy   scd {scd} (max rel error {e:.3e}) against {src}")?;
        }
        _ => crate::outln!("accuracy   no reference for this model and end time")?,
    }
    if let Some((path, n)) = csv {
        crate::outln!("csv        {n} samples written to {}", path.display())?;
    }
    crate::outln!("wall time  {:.4} s", r.wall_s)
}
