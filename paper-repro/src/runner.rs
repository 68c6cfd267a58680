//! The CLI side of running a catalog model: sample grids, the conversion of the
//! library's run errors into exit codes, and the command line for manifests. The
//! run itself is [`stickslip_models::run_model`], the one path shared with the
//! benches and the validation suite.

use crate::exit::{bad, CliError};
use crate::output::fmt_num;
use crate::settings::MAX_SAMPLES;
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
    /// The number of samples on `[t0, t_end]`.
    ///
    /// # Errors
    /// Bad input: more than [`MAX_SAMPLES`] (a run length set by the user with a
    /// fixed spacing could ask for billions).
    pub fn count(self, t0: f64, t_end: f64) -> Result<usize, CliError> {
        let n = match self {
            Grid::Count(n) => n.max(2),
            Grid::Spacing(dt) => {
                let n = ((t_end - t0) / dt).round() + 1.0;
                if n.is_nan() || n > MAX_SAMPLES as f64 {
                    return Err(bad(format!(
                        "a run from {} to {} s sampled every {} s needs {n:e} samples, more than {MAX_SAMPLES}",
                        fmt_num(t0),
                        fmt_num(t_end),
                        fmt_num(dt)
                    )));
                }
                (n as usize).max(2)
            }
        };
        if n > MAX_SAMPLES {
            return Err(bad(format!("{n} samples requested, more than {MAX_SAMPLES}")));
        }
        Ok(n)
    }

    /// The times.
    ///
    /// # Errors
    /// As [`count`](Grid::count).
    pub fn times(self, t0: f64, t_end: f64) -> Result<Vec<f64>, CliError> {
        let n = self.count(t0, t_end)?;
        Ok(stickslip_solvers::integrate::sample_times(t0, t_end, n))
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

/// The most sampled values a run may keep (samples times state size: 2 GB): a large
/// model sampled densely would otherwise run out of memory part way.
pub const MAX_SAMPLE_VALUES: usize = 1 << 28;

/// Runs `method` on `inst` to its end time with `opts`, sampling on `grid`.
///
/// # Errors
/// Bad input (unknown method, explicit method on a DAE, invalid options, more than
/// [`MAX_SAMPLE_VALUES`] sampled values: exit 2) or a solver failure
/// ([`CliError::Solver`], exit 1).
pub fn run(
    inst: ModelInstance,
    method: &str,
    opts: Options,
    grid: Grid,
    sample_switches: bool,
) -> Result<ModelRun, CliError> {
    let times = grid.times(inst.t0, inst.t_end)?;
    let dim = inst.y0.len();
    if times.len().saturating_mul(dim) > MAX_SAMPLE_VALUES {
        return Err(bad(format!(
            "{} samples of {dim} components would keep {:.1e} values, more than {MAX_SAMPLE_VALUES:.1e}; ask for fewer samples",
            times.len(),
            times.len() as f64 * dim as f64,
            MAX_SAMPLE_VALUES = MAX_SAMPLE_VALUES as f64
        )));
    }
    Ok(run_model(inst, method, opts, &times, sample_switches)?)
}

/// The command line, for manifests: arguments joined by spaces, quoted where
/// needed; an argument that is not UTF-8 (a path, say) is written in the shell's
/// `$'...'` quoting with its bytes as `\xNN` escapes, so that the line still
/// reproduces the run.
#[must_use]
pub fn command_line() -> String {
    std::env::args_os().map(|a| shell_word(&a)).collect::<Vec<_>>().join(" ")
}

fn shell_word(a: &std::ffi::OsStr) -> String {
    match a.to_str() {
        Some(s) if s.is_empty() || s.contains(|c: char| c.is_whitespace() || c == '"' || c == '\'') => format!("{s:?}"),
        Some(s) => s.to_string(),
        None => {
            let mut w = String::from("$'");
            for chunk in a.as_encoded_bytes().utf8_chunks() {
                for c in chunk.valid().chars() {
                    match c {
                        '\'' | '\\' => {
                            w.push('\\');
                            w.push(c);
                        }
                        c if c.is_control() => {
                            for b in c.encode_utf8(&mut [0; 4]).bytes() {
                                w.push_str(&format!("\\x{b:02x}"));
                            }
                        }
                        c => w.push(c),
                    }
                }
                for b in chunk.invalid() {
                    w.push_str(&format!("\\x{b:02x}"));
                }
            }
            w.push('\'');
            w
        }
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::ffi::OsStrExt;

    #[test]
    fn words_are_quoted_for_the_shell() {
        assert_eq!(shell_word(std::ffi::OsStr::new("--out")), "--out");
        assert_eq!(shell_word(std::ffi::OsStr::new("a b")), "\"a b\"");
        // `figures --out $'/tmp/\xff\xfe'` panicked in `std::env::args`.
        let raw = std::ffi::OsStr::from_bytes(b"/tmp/\xff\xfe'x");
        assert_eq!(shell_word(raw), "$'/tmp/\\xff\\xfe\\'x'");
    }
}
