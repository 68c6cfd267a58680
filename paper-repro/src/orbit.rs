//! `paper-repro periodic-orbit`: a periodic orbit by Newton shooting on the
//! Poincaré section (the sliding velocity falling through its steady value), its
//! Floquet multipliers, and the steady sliding it surrounds with its eigenvalues
//! (`stickslip_models::orbits`).

use crate::cli::{FlowArgs, PeriodicOrbitArgs};
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, print_json, Parameters};
use crate::settings::{parse_settings, parse_state, solver_options, solver_settings};
use serde::Serialize;
use std::time::Instant;
use stickslip_models::orbits::equilibrium::steady_sliding;
use stickslip_models::orbits::shooting::{periodic_orbit, PeriodicOrbit, ShootingOptions};
use stickslip_models::orbits::{ModelSpec, OrbitError};
use stickslip_models::ModelInstance;
use stickslip_solvers::{registry, Options};

impl From<OrbitError> for CliError {
    fn from(e: OrbitError) -> Self {
        match e {
            OrbitError::Model(m) => CliError::Model(m),
            OrbitError::Unsupported(s) | OrbitError::InvalidInput(s) => CliError::BadValue(s),
            OrbitError::Solver(s) => CliError::Analysis(format!("a flow of the shooting failed: {s}")),
            e @ (OrbitError::NoConvergence { .. } | OrbitError::NotAnOrbit(_)) => CliError::Analysis(e.to_string()),
        }
    }
}

/// The orbit part of the JSON output.
#[derive(Debug, Serialize)]
struct OrbitOut<'a> {
    period: f64,
    state: &'a [f64],
    stick_time: f64,
    v_min: f64,
    v_max: f64,
    amplitude: f64,
    stable: bool,
}

/// Steady sliding in the JSON output.
#[derive(Debug, Serialize)]
struct EquilibriumOut {
    state: Vec<f64>,
    eigenvalues: Vec<[f64; 2]>,
    stable: bool,
}

/// The `periodic-orbit --json` object.
#[derive(Debug, Serialize)]
struct Report<'a> {
    model: &'a str,
    method: &'a str,
    rtol: f64,
    /// `--atol` (null: the model's rule).
    atol: Option<f64>,
    /// `--h-max` and `--solver` settings, in order.
    solver: &'a [(String, String)],
    parameters: Parameters<'a>,
    state_names: &'a [String],
    orbit: OrbitOut<'a>,
    /// Floquet multipliers `[re, im]`, largest modulus first.
    multipliers: &'a [[f64; 2]],
    /// Index of the trivial multiplier in `multipliers`.
    trivial_multiplier: usize,
    /// `|S w - w| / |w|` for the flow direction `w`.
    trivial_residual: f64,
    /// Multipliers below 1e-8 in modulus (stick phases, very stiff modes).
    zero_multipliers: usize,
    /// Largest modulus of the non-trivial multipliers.
    multiplier_max: f64,
    /// Scaled residual of each Newton iterate.
    newton: &'a [f64],
    /// Steady sliding at the same parameters (null where it cannot be computed).
    equilibrium: Option<EquilibriumOut>,
    wall_s: f64,
}

/// Runs `periodic-orbit`.
///
/// # Errors
/// Bad input or a model without periodic orbits (exit 2); a failed flow or
/// Newton iteration (exit 1).
pub fn run(args: &PeriodicOrbitArgs) -> Result<(), CliError> {
    let settings = parse_settings(&args.flow.set)?;
    let spec = ModelSpec::new(&args.model, &settings);
    let inst = spec.build()?;
    let shooting = shooting_options(&args.flow, &inst)?;
    let max_iterations = usize::try_from(args.max_iterations)
        .ok()
        .filter(|n| (1..=100).contains(n))
        .ok_or_else(|| bad(format!("--max-iterations must be between 1 and 100, got {}", args.max_iterations)))?;
    let guess = args.guess.as_deref().map(|g| parse_state("--guess", g, &inst.state_names)).transpose()?;
    let opts = ShootingOptions { max_iterations, ..shooting };
    let start = Instant::now();
    let orbit = periodic_orbit(&spec, guess.as_deref(), None, &opts)?;
    let equilibrium = steady_sliding(&spec).ok().map(|e| EquilibriumOut {
        stable: e.leading_real_part() < 0.0,
        state: e.state,
        eigenvalues: e.eigenvalues,
    });
    let wall_s = start.elapsed().as_secs_f64();
    let report = Report {
        model: inst.name,
        method: &opts.method,
        rtol: opts.rtol,
        atol: opts.atol,
        solver: &opts.solver,
        parameters: Parameters(&inst.parameters),
        state_names: &inst.state_names,
        orbit: orbit_out(&orbit),
        multipliers: &orbit.multipliers,
        trivial_multiplier: orbit.trivial,
        trivial_residual: orbit.trivial_residual,
        zero_multipliers: orbit.zero_multipliers,
        multiplier_max: orbit.multiplier_max,
        newton: &orbit.newton,
        equilibrium,
        wall_s,
    };
    if args.json {
        print_json(&report)
    } else {
        print_human(&report)
    }
}

fn orbit_out(o: &PeriodicOrbit) -> OrbitOut<'_> {
    OrbitOut {
        period: o.period,
        state: &o.state,
        stick_time: o.stick_time,
        v_min: o.v_min,
        v_max: o.v_max,
        amplitude: o.amplitude(),
        stable: o.stable(),
    }
}

/// The flows' options from the command line: a method with dense output (the
/// switches need it), rtol 1e-14 to 1e-4 (shooting needs accurate flows), and
/// atol and solver settings checked on the model `inst` as `simulate` checks them.
pub(crate) fn shooting_options(flow: &FlowArgs, inst: &ModelInstance) -> Result<ShootingOptions, CliError> {
    let info = registry::method_info(&flow.method).map_err(CliError::Setup)?;
    if info.dense_order == 0 {
        return Err(bad(format!("method '{}' has no dense output, which the switches need", info.name)));
    }
    Options::check_rtol(flow.rtol).map_err(CliError::Setup)?;
    if !(1e-14..=1e-4).contains(&flow.rtol) {
        return Err(bad(format!("--rtol must be between 1e-14 and 1e-4 for shooting, got {}", fmt_num(flow.rtol))));
    }
    solver_options(flow.rtol, flow.atol, &flow.solver, inst)?;
    Ok(ShootingOptions {
        method: info.name.to_string(),
        rtol: flow.rtol,
        atol: flow.atol,
        solver: solver_settings(&flow.solver)?,
        ..ShootingOptions::default()
    })
}

fn print_human(r: &Report<'_>) -> Result<(), CliError> {
    let o = &r.orbit;
    crate::outln!("model        {} ({} at rtol {})", r.model, r.method, fmt_num(r.rtol))?;
    crate::outln!(
        "orbit        period {} s, stick {} s, sliding velocity {} .. {} m/s, {}",
        fmt_num(o.period),
        fmt_num(o.stick_time),
        fmt_num(o.v_min),
        fmt_num(o.v_max),
        if o.stable { "stable" } else { "unstable" }
    )?;
    let state: Vec<String> = r.state_names.iter().zip(o.state).map(|(n, v)| format!("{n}={}", fmt_num(*v))).collect();
    crate::outln!("on section   {}", state.join(" "))?;
    let mults: Vec<String> = r.multipliers.iter().map(|m| format!("{}{:+}i", fmt_num(m[0]), m[1])).collect();
    crate::outln!(
        "multipliers  {} (trivial: #{}, {} zero)",
        mults.join(", "),
        r.trivial_multiplier,
        r.zero_multipliers
    )?;
    let newton: Vec<String> = r.newton.iter().map(|v| format!("{v:.1e}")).collect();
    crate::outln!("newton       {}", newton.join(" "))?;
    if let Some(e) = &r.equilibrium {
        let ev: Vec<String> = e.eigenvalues.iter().map(|m| format!("{}{:+}i", fmt_num(m[0]), m[1])).collect();
        let lead = e.eigenvalues.first().map_or(0.0, |l| l[0]);
        let size = e.eigenvalues.first().map_or(0.0, |l| l[0].hypot(l[1]));
        let verdict = if lead.abs() <= 1e-12 * size {
            "neutral"
        } else if e.stable {
            "stable"
        } else {
            "unstable"
        };
        crate::outln!("steady       {verdict} (eigenvalues {})", ev.join(", "))?;
    }
    crate::outln!("wall time    {:.3} s", r.wall_s)
}
