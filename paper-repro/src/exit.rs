//! The CLI's error type and its exit codes: 2 for bad input (usage, unknown
//! names, bad values), 1 for a failed run (solver failure, output that could not
//! be written). Every error prints as one line. A closed standard output (the
//! reader of a pipe went away, as `paper-repro list | head -c1`) is no error
//! worth reporting: the command ends quietly with status 0, as ripgrep does.

use std::path::PathBuf;
use std::process::ExitCode;
use stickslip_models::ModelError;
use stickslip_solvers::SolverError;
use thiserror::Error;

/// Exit status for bad input.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for a run that failed.
pub const EXIT_FAILURE: u8 = 1;

/// Why a command did not succeed.
#[derive(Debug, Error)]
pub enum CliError {
    /// The command line itself is malformed (clap's message, flattened to one line).
    #[error("{0}")]
    Usage(String),
    /// A value that parses but is out of range, or does not parse.
    #[error("{0}")]
    BadValue(String),
    /// Unknown model or key, or an invalid parameter value.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Refused before any step: unknown method, invalid options or initial state.
    #[error(transparent)]
    Setup(SolverError),
    /// The integration stopped.
    #[error("{method} failed on {model}: {source}{}", reached_suffix(.source, *.t_reached))]
    Solver {
        /// Model name.
        model: String,
        /// Method name.
        method: String,
        /// What went wrong.
        source: Box<SolverError>,
        /// Time the stepper had reached (used when the error does not say it).
        t_reached: f64,
    },
    /// A computation on top of the integrations failed (a Newton iteration that
    /// does not converge, a continuation that cannot go on).
    #[error("{0}")]
    Analysis(String),
    /// Output could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Standard output could not be written (a full disk, a closed pipe).
    #[error("cannot write to standard output: {0}")]
    Stdout(std::io::Error),
    /// Output could not be serialised.
    #[error("cannot serialise output: {0}")]
    Json(#[from] serde_json::Error),
}

fn reached_suffix(err: &SolverError, t: f64) -> String {
    if err.time_reached().is_some() {
        String::new()
    } else {
        format!(" (reached t = {t:e})")
    }
}

impl CliError {
    /// The process exit status for this error.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Usage(_) | Self::BadValue(_) | Self::Model(_) | Self::Setup(_) => EXIT_BAD_INPUT,
            Self::Solver { .. } | Self::Analysis(_) | Self::Io { .. } | Self::Stdout(_) | Self::Json(_) => EXIT_FAILURE,
        }
    }

    /// The one line printed on stderr: `error: ...`, never containing a newline.
    #[must_use]
    pub fn line(&self) -> String {
        let msg = self.to_string();
        let msg = msg.split_whitespace().collect::<Vec<_>>().join(" ");
        let msg = msg.strip_prefix("error: ").unwrap_or(&msg);
        format!("error: {msg}")
    }

    /// Whether this is a write to a standard output whose reader has gone.
    #[must_use]
    pub fn is_closed_stdout(&self) -> bool {
        matches!(self, Self::Stdout(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }

    /// Prints the line (if stderr can take it: a failure to report is not
    /// reported again) and returns the exit code; a closed stdout ends quietly
    /// with status 0.
    #[must_use]
    pub fn report(&self) -> ExitCode {
        if self.is_closed_stdout() {
            return ExitCode::SUCCESS;
        }
        crate::output::note(&self.line());
        ExitCode::from(self.exit_code())
    }
}

/// Shorthand for a [`CliError::BadValue`].
pub fn bad(msg: impl Into<String>) -> CliError {
    CliError::BadValue(msg.into())
}

/// Flattens a clap error to [`CliError::Usage`]: its lines up to the usage
/// block, joined into one.
#[must_use]
pub fn from_clap(err: &clap::Error) -> CliError {
    if err.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        return CliError::Usage(
            "a subcommand is required: list, simulate, figures, work-precision or critical-velocity \
             (see 'paper-repro --help')"
                .into(),
        );
    }
    let text = err.render().to_string();
    let lines: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim_start().starts_with("Usage:") && !l.trim_start().starts_with("For more information"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let mut msg = lines.join(" ");
    if msg.is_empty() {
        msg = format!("invalid command line ({:?})", err.kind());
    }
    CliError::Usage(format!("{msg} (see 'paper-repro --help')"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_single_and_prefixed() {
        let e = bad("one\ntwo");
        assert_eq!(e.line(), "error: one two");
        assert_eq!(e.exit_code(), 2);
        let e = CliError::Usage("error: x".into());
        assert_eq!(e.line(), "error: x");
    }

    #[test]
    fn solver_errors_exit_one_and_say_where() {
        let e = CliError::Solver {
            model: "m".into(),
            method: "ros3p".into(),
            source: Box::new(SolverError::NewtonDivergence { t: 2.5 }),
            t_reached: 2.5,
        };
        assert_eq!(e.exit_code(), 1);
        assert!(e.line().contains("2.5e0"), "{}", e.line());
        let e = CliError::Solver {
            model: "m".into(),
            method: "ros3p".into(),
            source: Box::new(SolverError::NoDenseOutput("x")),
            t_reached: 3.0,
        };
        assert!(e.line().contains("reached t = 3e0"), "{}", e.line());
    }

    #[test]
    fn stdout_errors_exit_one_except_a_closed_pipe() {
        let full = CliError::Stdout(std::io::Error::from_raw_os_error(28));
        assert_eq!(full.exit_code(), 1);
        assert!(full.line().starts_with("error: cannot write to standard output"), "{}", full.line());
        assert!(!full.is_closed_stdout());
        assert!(CliError::Stdout(std::io::ErrorKind::BrokenPipe.into()).is_closed_stdout());
    }
}
