//! `paper-repro`: the stickslip command line (DESIGN section 6).
//!
//! Exit status: 0 on success (and for `--help`/`--version`), 2 for bad input,
//! 1 for a failed run; every error is one `error:` line on stderr. A standard
//! output closed by its reader ends the command quietly with status 0.

mod bifurcation;
mod chain;
mod cli;
mod critical;
mod exit;
mod figures;
mod list;
mod orbit;
mod orbit_map;
mod output;
mod plot;
mod runner;
mod settings;
mod simulate;
mod staging;
mod studies;
mod work_precision;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            return match output::out(&e.render().to_string()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => e.report(),
            };
        }
        Err(e) => return exit::from_clap(&e).report(),
    };
    let result = match &cli.command {
        cli::Command::List(a) => list::run(a),
        cli::Command::Simulate(a) => simulate::run(a),
        cli::Command::Figures(a) => studies::figures(a),
        cli::Command::WorkPrecision(a) => studies::work_precision(a),
        cli::Command::CriticalVelocity(a) => studies::critical_velocity(a),
        cli::Command::PeriodicOrbit(a) => orbit::run(a),
        cli::Command::Bifurcation(a) => bifurcation::run(a),
        cli::Command::OrbitMap(a) => orbit_map::run(a),
        cli::Command::Merge(a) => orbit_map::merge(a),
        cli::Command::Chain(a) => chain::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => e.report(),
    }
}
