//! Command-line definitions (DESIGN section 6). Parsing only: every value is
//! checked for range where it is used, so that all bad input ends in one
//! `error:` line and exit status 2 (see [`crate::exit`]). Numbers and names go
//! through the value parsers of [`crate::settings`], which ignore surrounding
//! whitespace as `--set` does; paths are taken as given.

use crate::settings::{integer, name, number};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Default relative tolerance of `simulate`.
pub const DEFAULT_RTOL: &str = "1e-6";
/// Default number of dense-output samples written by `simulate --csv`.
pub const DEFAULT_SAMPLES: i64 = 1001;

/// Stick–slip of a surface-grinder table and stiff test problems: simulate,
/// compare methods, reproduce the paper's figures.
#[derive(Debug, Parser)]
#[command(name = "paper-repro", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List models (with their parameters, defaults and units) and methods.
    List(ListArgs),
    /// Integrate one model with one method and report the final state and the work done.
    Simulate(SimulateArgs),
    /// Write the paper's figures 5-8 (png, svg, csv) and a manifest into a directory.
    Figures(FiguresArgs),
    /// Work-precision study: error against cost for several methods and tolerances.
    WorkPrecision(WorkPrecisionArgs),
    /// Sweep the feed velocity v0 and classify steady sliding against stick-slip.
    CriticalVelocity(CriticalVelocityArgs),
    /// Compute a periodic orbit by Newton shooting, with its Floquet multipliers and
    /// the steady sliding it surrounds.
    PeriodicOrbit(PeriodicOrbitArgs),
    /// Continue the branch of periodic orbits in one parameter; locate Hopf,
    /// grazing and fold; write branch.csv, summary.json and a diagram.
    Bifurcation(BifurcationArgs),
    /// Map the Hopf and fold values of one parameter over a second one (one
    /// continuation per value, in parallel; `--shard K/N` for a cluster job array).
    OrbitMap(OrbitMapArgs),
    /// Merge the shards of an `orbit-map` into one map.
    Merge(MergeArgs),
    /// Run the Burridge-Knopoff chain (`bk-chain`) and write its slip events, a
    /// space-time plot of slip, the event-size distribution and a manifest.
    Chain(ChainArgs),
}

/// `paper-repro chain`.
#[derive(Debug, Args)]
pub struct ChainArgs {
    /// Number of blocks (1 to 100000).
    #[arg(long, value_name = "N", default_value_t = 100, allow_hyphen_values = true, value_parser = integer)]
    pub n: i64,
    /// End time (dimensionless; default: the model's, 200).
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = number)]
    pub t_end: Option<f64>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Chain parameter `key=value` (see `paper-repro list`); may be repeated.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Method name (default: rodas5p).
    #[arg(long, value_name = "NAME", value_parser = name)]
    pub method: Option<String>,
    /// Relative tolerance (1e-15 to 0.1).
    #[arg(long, value_name = "R", default_value = DEFAULT_RTOL, allow_hyphen_values = true, value_parser = number)]
    pub rtol: f64,
    /// Absolute tolerance (>= 0; default: the model's rule).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub atol: Option<f64>,
    /// Solver options.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Leave the wall time out of manifest.json (null), for byte-reproducible output.
    #[arg(long)]
    pub no_timing: bool,
}

/// `paper-repro list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `paper-repro simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Model name (see `paper-repro list`).
    #[arg(long, value_name = "M", value_parser = name)]
    pub model: String,
    /// Method name (see `paper-repro list`).
    #[arg(long, value_name = "NAME", value_parser = name)]
    pub method: String,
    /// Model parameter `key=value` (SI units); may be repeated, the last setting of a key wins.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Relative tolerance (1e-15 to 0.1).
    #[arg(long, value_name = "R", default_value = DEFAULT_RTOL, allow_hyphen_values = true, value_parser = number)]
    pub rtol: f64,
    /// Absolute tolerance (>= 0; default: the model's rule, atol = rtol times a
    /// per-component scale listed by `paper-repro list`).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub atol: Option<f64>,
    /// End time in s (default: the model's own end time).
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = number)]
    pub t_end: Option<f64>,
    /// Print one JSON object on stdout instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Write equally spaced dense-output samples (header `t,<state names>`) to FILE
    /// (written to a temporary file beside it and renamed, so a failed run leaves
    /// an existing FILE as it was).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Number of samples for `--csv`, from t0 to t_end inclusive (2 to 1000000).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SAMPLES, allow_hyphen_values = true, value_parser = integer)]
    pub samples: i64,
    /// Limit on attempted steps (extra to the contract; exceeding it is a solver failure, exit 1).
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = integer)]
    pub max_steps: Option<i64>,
    /// Initial state `v1,v2,...` in the order of the model's state names (default:
    /// the model's own), e.g. a point of an orbit from `periodic-orbit`.
    #[arg(long, value_name = "V1,V2,...", allow_hyphen_values = true)]
    pub y0: Option<String>,
    /// Solver options.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// Solver options shared by every command that integrates (extra to the contract).
#[derive(Debug, Clone, Default, Args)]
pub struct SolverArgs {
    /// Largest step in s (default: unlimited).
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = number)]
    pub h_max: Option<f64>,
    /// Solver option `key=value` (see `paper-repro list` for the keys: h0, h_max,
    /// max_steps, bdf.max_order, ...); may be repeated, applied in order.
    #[arg(long = "solver", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub solver: Vec<String>,
}

/// `paper-repro figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Grinder parameter `key=value`; may be repeated.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Method name (default: rodas5p).
    #[arg(long, value_name = "NAME", value_parser = name)]
    pub method: Option<String>,
    /// Relative tolerance (1e-15 to 0.1; extra to the contract).
    #[arg(long, value_name = "R", default_value = "1e-8", allow_hyphen_values = true, value_parser = number)]
    pub rtol: f64,
    /// Absolute tolerance (>= 0, SI; default: the grinder's rule, rtol * 1e-3; extra
    /// to the contract).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub atol: Option<f64>,
    /// Solver options.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Leave wall times out of manifest.json (null), so that every output file is
    /// byte-for-byte reproducible (extra to the contract).
    #[arg(long)]
    pub no_timing: bool,
}

/// `paper-repro work-precision`.
#[derive(Debug, Args)]
pub struct WorkPrecisionArgs {
    /// Model name.
    #[arg(long, value_name = "M", value_parser = name)]
    pub model: String,
    /// Comma-separated method names (default: every registered method).
    #[arg(long, value_name = "a,b,...", value_delimiter = ',', value_parser = name)]
    pub methods: Vec<String>,
    /// Comma-separated relative tolerances (default 1e-2,1e-3,...,1e-10); atol = rtol
    /// times a per-model scale (see docs/results.md).
    #[arg(long, value_name = "R1,R2,...", value_delimiter = ',', allow_hyphen_values = true, value_parser = number)]
    pub rtols: Vec<f64>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Model parameter `key=value`; may be repeated (extra to the contract).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Timed measurements per point, whose median is reported (3 to 100; extra to the contract).
    #[arg(long, value_name = "N", default_value_t = 3, allow_hyphen_values = true, value_parser = integer)]
    pub repeats: i64,
    /// Solver options (applied to every method of the study and to its reference run).
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// `paper-repro critical-velocity`.
#[derive(Debug, Args)]
pub struct CriticalVelocityArgs {
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Grinder parameter `key=value`; may be repeated.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Feed velocities to sweep, `FROM:TO:N` in m/s (N equally spaced values;
    /// default 1e-4:4e-3:40, i.e. 0.1 to 4 mm/s in steps of 0.1 mm/s).
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub v0: Option<String>,
    /// Method name (default: rodas5p; extra to the contract).
    #[arg(long, value_name = "NAME", value_parser = name)]
    pub method: Option<String>,
    /// Relative tolerance (1e-15 to 0.1; extra to the contract).
    #[arg(long, value_name = "R", default_value = "1e-7", allow_hyphen_values = true, value_parser = number)]
    pub rtol: f64,
    /// Absolute tolerance (>= 0, SI; default: the grinder's rule, rtol * 1e-3; extra
    /// to the contract).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub atol: Option<f64>,
    /// Solver options.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Leave wall times out of manifest.json (null), for byte-reproducible output
    /// (extra to the contract).
    #[arg(long)]
    pub no_timing: bool,
}

/// `paper-repro periodic-orbit`.
#[derive(Debug, Args)]
pub struct PeriodicOrbitArgs {
    /// Model name (a stick-slip model with steady sliding: grinder phase 1, belt).
    #[arg(long, value_name = "M", value_parser = name)]
    pub model: String,
    /// Model settings, method and tolerances of the flows.
    #[command(flatten)]
    pub flow: FlowArgs,
    /// Initial guess `v1,v2,...` on or near the section (default: settle onto the
    /// orbit from the model's initial state).
    #[arg(long, value_name = "V1,V2,...", allow_hyphen_values = true)]
    pub guess: Option<String>,
    /// Newton iterations allowed (1 to 100).
    #[arg(long, value_name = "N", default_value_t = 20, allow_hyphen_values = true, value_parser = integer)]
    pub max_iterations: i64,
    /// Print one JSON object on stdout instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// The flows of the orbit commands (`periodic-orbit`, `bifurcation`, `orbit-map`).
#[derive(Debug, Args)]
pub struct FlowArgs {
    /// Model parameter `key=value` (SI units); may be repeated.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Method of the flows (default: rodas5p).
    #[arg(long, value_name = "NAME", default_value = "rodas5p", value_parser = name)]
    pub method: String,
    /// Relative tolerance of the flows (1e-14 to 1e-4).
    #[arg(long, value_name = "R", default_value = "1e-10", allow_hyphen_values = true, value_parser = number)]
    pub rtol: f64,
    /// Absolute tolerance of every component (> 0, SI; default: the model's rule).
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub atol: Option<f64>,
    /// Solver options.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// `paper-repro bifurcation`.
#[derive(Debug, Args)]
pub struct BifurcationArgs {
    /// The continuation parameter (a number key of the model, e.g. v0 or f0).
    #[arg(long, value_name = "KEY", value_parser = name)]
    pub param: String,
    /// Start of the interval: the branch starts from the orbit the motion settles onto here.
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub from: f64,
    /// Other end of the interval.
    #[arg(long, value_name = "B", allow_hyphen_values = true, value_parser = number)]
    pub to: f64,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Model name (default: grinder).
    #[arg(long, value_name = "M", default_value = "grinder", value_parser = name)]
    pub model: String,
    /// Model settings, method and tolerances of the flows.
    #[command(flatten)]
    pub flow: FlowArgs,
    /// Limit on branch points (2 to 10000).
    #[arg(long, value_name = "N", default_value_t = 400, allow_hyphen_values = true, value_parser = integer)]
    pub max_points: i64,
    /// Leave wall times out of summary.json (null), for byte-reproducible output.
    #[arg(long)]
    pub no_timing: bool,
}

/// `paper-repro orbit-map`.
#[derive(Debug, Args)]
pub struct OrbitMapArgs {
    /// The continuation parameter (as for `bifurcation`).
    #[arg(long, value_name = "KEY", value_parser = name)]
    pub param: String,
    /// Start of the continuation interval.
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number)]
    pub from: f64,
    /// Other end of the continuation interval.
    #[arg(long, value_name = "B", allow_hyphen_values = true, value_parser = number)]
    pub to: f64,
    /// The mapped parameter (a number key of the model, e.g. f0).
    #[arg(long, value_name = "KEY", value_parser = name)]
    pub over: String,
    /// Its values, `FROM:TO:N` (N equally spaced values).
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub values: String,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// This job's share `K/N` (1 <= K <= N): the values with index i = K-1 mod N.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Model name (default: grinder).
    #[arg(long, value_name = "M", default_value = "grinder", value_parser = name)]
    pub model: String,
    /// Model settings, method and tolerances of the flows.
    #[command(flatten)]
    pub flow: FlowArgs,
    /// Limit on points per branch (2 to 10000).
    #[arg(long, value_name = "N", default_value_t = 400, allow_hyphen_values = true, value_parser = integer)]
    pub max_points: i64,
    /// Leave wall times out of manifest.json (null).
    #[arg(long)]
    pub no_timing: bool,
}

/// `paper-repro merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Output directory of the merged map.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The shards' output directories.
    #[arg(value_name = "SHARD_DIR", required = true)]
    pub shards: Vec<PathBuf>,
}
