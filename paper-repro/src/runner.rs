//! The CLI side of running a catalog model: sample grids, the conversion of the
//! library's run errors into exit codes, and the command line for manifests. The
//! run itself is [`stickslip_models::run_model`], the one path shared with the
//! benches and the validation suite.

use crate::exit::CliError;
use stickslip_models::{run_model, ModelInstance, ModelRun, RunError};
use stickslip_solvers::Options;

/// The sample grid of a run on `[t0, t_end]`.
#[derive(Debug, Clone, Copy)]
pub enum Grid {
    /// `n` equally spaced points, both ends included.
    Count(usize),
    /// Spacing `dt` from `t0` (the last point exactly `t_end`).
    Spacing(f64),
}

impl Grid {
    /// The times.
    #[must_use]
    pub fn times(self, t0: f64, t_end: f64) -> Vec<f64> {
        let n = match self {
            Grid::Count(n) => n.max(2),
            Grid::Spacing(dt) => (((t_end - t0) / dt).round() as usize + 1).max(2),
        };
        stickslip_solvers::integrate::sample_times(t0, t_end, n)
    }
}

impl From<RunError> for CliError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Setup(e) => CliError::Setup(e),
            RunError::Solver { model, method, source, t_reached } => CliError::Solver {
                model: model.to_string(),
                method: method.to_string(),
                source: Box::new(source),
                t_reached,
            },
        }
    }
}

/// Runs `method` on `inst` to its end time with `opts`, sampling on `grid`.
///
/// # Errors
/// Bad input (unknown method, explicit method on a DAE, invalid options: exit 2)
/// or a solver failure ([`CliError::Solver`], exit 1).
pub fn run(
    inst: ModelInstance,
    method: &str,
    opts: Options,
    grid: Grid,
    sample_switches: bool,
) -> Result<ModelRun, CliError> {
    let times = grid.times(inst.t0, inst.t_end);
    Ok(run_model(inst, method, opts, &times, sample_switches)?)
}

/// The command line, for manifests (arguments joined by spaces, quoted where needed).
#[must_use]
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || c == '"' || c == '\'') {
                format!("{a:?}")
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}
