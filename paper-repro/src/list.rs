//! `paper-repro list`: every model with its parameters, and every method.

use crate::cli::ListArgs;
use crate::exit::CliError;
use crate::output::{fmt_num, out, print_json};
use serde::Serialize;
use stickslip_models::{build_model, model_names, model_params, ParamSpec, ParamValue};
use stickslip_solvers::options::{DiffsolBackend, SOLVER_KEYS};
use stickslip_solvers::registry;

#[derive(Debug, Serialize)]
struct ModelOut {
    name: &'static str,
    summary: &'static str,
    parameters: Vec<ParamSpec>,
    /// Default absolute tolerance per component as a multiple of rtol.
    atol_scale: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct SolverKeyOut {
    key: &'static str,
    doc: &'static str,
}

#[derive(Debug, Serialize)]
struct MethodOut {
    name: &'static str,
    family: &'static str,
    order: usize,
    dense_order: usize,
    dae: bool,
    summary: &'static str,
    /// The linear-algebra backend a diffsol adapter uses by default (`diffsol.backend`);
    /// null for our own methods.
    backend: Option<&'static str>,
}

#[derive(Debug, Serialize)]
struct Listing {
    models: Vec<ModelOut>,
    methods: Vec<MethodOut>,
    solver_options: Vec<SolverKeyOut>,
}

fn listing() -> Result<Listing, CliError> {
    let models = model_names()
        .into_iter()
        .map(|(name, summary)| {
            let atol_scale = build_model(name, &[])?.atol_scale;
            Ok(ModelOut { name, summary, parameters: model_params(name)?, atol_scale })
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    let methods = registry::methods()
        .map(|m| MethodOut {
            name: m.name,
            family: m.family,
            order: m.order,
            dense_order: m.dense_order,
            dae: m.dae,
            summary: m.summary,
            backend: (m.family == "diffsol").then(|| DiffsolBackend::default().name()),
        })
        .collect();
    let solver_options = SOLVER_KEYS.iter().map(|&(key, doc)| SolverKeyOut { key, doc }).collect();
    Ok(Listing { models, methods, solver_options })
}

fn value(v: &ParamValue) -> String {
    match v {
        ParamValue::Number(x) => fmt_num(*x),
        ParamValue::Text(t) => t.clone(),
    }
}

fn admissible(p: &ParamSpec) -> String {
    match &p.range {
        Some(r) => format!("in {}", r.describe()),
        None => String::new(),
    }
}

/// Runs `list`.
///
/// # Errors
/// A failed write to stdout, or an inconsistent catalog (a listed model without
/// parameters).
pub fn run(args: &ListArgs) -> Result<(), CliError> {
    let l = listing()?;
    if args.json {
        return print_json(&l);
    }
    let mut o = String::new();
    o.push_str("models (paper-repro simulate --model NAME [--set key=value]...):\n");
    for m in &l.models {
        o.push_str(&format!("  {:<18} {}\n", m.name, m.summary));
        if m.parameters.is_empty() {
            o.push_str("      (no parameters)\n");
        }
        let kw = m.parameters.iter().map(|p| p.key.len()).max().unwrap_or(0);
        let dw = m.parameters.iter().map(|p| value(&p.default).len()).max().unwrap_or(0);
        let uw = m.parameters.iter().map(|p| p.unit.len()).max().unwrap_or(0);
        let rw = m.parameters.iter().map(|p| admissible(p).len()).max().unwrap_or(0);
        for p in &m.parameters {
            o.push_str(&format!(
                "      {:<kw$}  {:<dw$}  {:<uw$}  {:<rw$}  {}\n",
                p.key,
                value(&p.default),
                p.unit,
                admissible(p),
                p.doc
            ));
        }
    }
    o.push_str("\nmethods (paper-repro simulate --method NAME):\n");
    o.push_str(&format!("  {:<18} {:<12} {:>5} {:>5} {:>4}  summary\n", "name", "family", "order", "dense", "dae"));
    for m in &l.methods {
        o.push_str(&format!(
            "  {:<18} {:<12} {:>5} {:>5} {:>4}  {}\n",
            m.name,
            m.family,
            m.order,
            m.dense_order,
            if m.dae { "yes" } else { "no" },
            m.summary
        ));
    }
    o.push_str("\nsolver options (--solver KEY=VALUE, with simulate, figures, work-precision, critical-velocity):\n");
    let kw = l.solver_options.iter().map(|s| s.key.len()).max().unwrap_or(0);
    for s in &l.solver_options {
        o.push_str(&format!("  {:<kw$}  {}\n", s.key, s.doc));
    }
    o.push_str(
        "default atol: rtol times the model's per-component scale (`list --json`: atol_scale); --atol overrides\n",
    );
    out(&o)
}
