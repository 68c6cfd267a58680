//! `paper-repro simulate`: one model, one method, to one end time.

use crate::cli::SimulateArgs;
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, print_json, AtolOut, CsvOut, EventOut, Parameters, SimulateReport, StatsOut, SummaryOut};
use crate::runner::{self, Grid};
use crate::settings::{check_max_steps, check_samples, check_t_end, parse_settings, parse_state, solver_options};
use std::path::Path;
use stickslip_models::contact::cycle_summary;
use stickslip_models::{build_model, model_params, ContactMode, ParamValue};
use stickslip_solvers::registry;

/// The model parameter that `--t-end` sets (every catalog model has it).
const T_END_KEY: &str = "t_end";

/// Runs `simulate`.
///
/// # Errors
/// Bad input (exit 2) or a failed integration or output (exit 1).
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let mut settings = parse_settings(&args.set)?;
    let samples = check_samples(args.samples)?;
    if let Some(t) = args.t_end {
        check_t_end(t, f64::NEG_INFINITY)?;
        // `--t-end` is the model's `t_end` parameter, so the recorded parameters
        // and the reference (valid only at the published end time) stay
        // consistent with the run.
        if !model_params(&args.model)?.iter().any(|p| p.key == T_END_KEY) {
            return Err(bad(format!("model '{}' has no end time to set", args.model)));
        }
        settings.push((T_END_KEY.to_string(), fmt_num(t)));
    }
    let mut inst = build_model(&args.model, &settings)?;
    check_t_end(inst.t_end, inst.t0)?;
    if let Some(raw) = &args.y0 {
        inst.y0 = parse_state("--y0", raw, &inst.state_names)?;
        // A reference holds for the model's own initial state only.
        inst.reference = None;
        check_consistent(&mut inst)?;
    }
    let mut opts = solver_options(args.rtol, args.atol, &args.solver, &inst)?;
    if let Some(n) = args.max_steps {
        opts.max_steps = check_max_steps(n)?;
    }
    let csv = args.csv.as_deref().map(CsvOut::prepare).transpose()?;
    let run = runner::run(inst, &args.method, opts, Grid::Count(samples), false)?;

    if let Some(csv) = csv {
        csv.write(&run.state_names, &run.samples)?;
    }
    let accuracy = run.accuracy();
    let report = SimulateReport {
        model: run.model,
        method: run.method.name,
        rtol: run.options.rtol,
        atol: AtolOut::from(&run.options.atol),
        t0: run.t0,
        t_end: run.t_end,
        parameters: Parameters(&run.parameters),
        state_names: &run.state_names,
        final_state: &run.final_state,
        stats: StatsOut::new(&run.stats, run.event_evals),
        events: run
            .switches
            .iter()
            .map(|sw| EventOut {
                t: sw.t,
                kind: ContactMode::switch_kind(sw.from, sw.to).to_string(),
                from: sw.from.name().to_string(),
                to: sw.to.name().to_string(),
                contact: sw.contact,
            })
            .collect(),
        // Located on the dense output, whatever the samples.
        summary: run.observed.body.map(|_| {
            let sum = cycle_summary(&run.observed);
            SummaryOut {
                period: sum.map(|c| c.period),
                stick_time: sum.map(|c| c.stick_time),
                v_max: sum.map(|c| c.v_max),
                v_min: sum.map(|c| c.v_min),
                v_mean: sum.map(|c| c.v_mean),
            }
        }),
        energy: run.observed.energy,
        reference_scd: accuracy.map(|(_, s)| s).filter(|s| s.is_finite()),
        reference_max_rel_error: accuracy.map(|(e, _)| e),
        reference_source: run.reference.as_ref().map(|r| r.source),
        wall_s: run.wall_s,
    };
    if args.json {
        print_json(&report)
    } else {
        print_human(&report, run.method, args.csv.as_deref().map(|p| (p, run.samples.len())))
    }
}

/// Refuses an initial state that violates a DAE's algebraic equations (after the
/// model's own initialisation, which makes the grinder's `dae` state consistent):
/// an integrator would jump off it silently. Residual `g_i` against the size of
/// its terms, `sum_j |dg_i/dy_j| |y_j|`, at 1e-8.
fn check_consistent(inst: &mut stickslip_models::ModelInstance) -> Result<(), CliError> {
    let alg = inst.problem.algebraic_components();
    if !alg.iter().any(|&a| a) {
        return Ok(());
    }
    let n = inst.y0.len();
    let mut y = inst.y0.clone();
    inst.problem.initialize(inst.t0, &mut y).map_err(CliError::Setup)?;
    let mut g = vec![0.0; n];
    inst.problem.rhs(inst.t0, &y, &mut g);
    let mut jac = stickslip_solvers::DenseMatrix::zeros(n, n);
    let analytic = inst.problem.jacobian(inst.t0, &y, &mut jac);
    for i in (0..n).filter(|&i| alg[i]) {
        let size: f64 = if analytic { (0..n).map(|j| (jac[(i, j)] * y[j]).abs()).sum() } else { 1.0 };
        if g[i].is_nan() || g[i].abs() > 1e-8 * size.max(f64::MIN_POSITIVE) {
            return Err(bad(format!(
                "--y0 is not consistent with the algebraic equation of {} (residual {:e}); a DAE needs a consistent initial state",
                inst.state_names[i], g[i]
            )));
        }
    }
    Ok(())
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
        r.atol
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
