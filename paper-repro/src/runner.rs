//! One run of a catalog model with a registered method through the hybrid driver
//! (`stickslip_solvers::run_hybrid`), shared by `figures`, `critical-velocity`
//! and `work-precision`.

use crate::exit::{bad, CliError};
use crate::output::fmt_num;
use crate::settings::{check_options_for, MAX_SAMPLES};
use std::time::Instant;
use stickslip_models::{build_model, ContactMode, ParamValue};
use stickslip_solvers::{registry, run_hybrid, HybridOptions, ModeSwitch, Options, Stats, Trajectory};

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunOut {
    /// Every parameter value used.
    pub parameters: Vec<(String, ParamValue)>,
    /// State names.
    pub state_names: Vec<String>,
    /// Initial time.
    pub t0: f64,
    /// End time.
    pub t_end: f64,
    /// Samples from the dense output (and at switches if asked for).
    pub samples: Trajectory,
    /// Mode at each sample.
    pub modes: Vec<ContactMode>,
    /// Every mode switch.
    pub switches: Vec<ModeSwitch<ContactMode>>,
    /// The state at the end.
    pub final_state: Vec<f64>,
    /// Work counters.
    pub stats: Stats,
    /// Wall time of building the stepper and integrating (s).
    pub wall_s: f64,
    /// Index of the sliding velocity for stick–slip models.
    pub sliding_velocity: Option<usize>,
}

impl RunOut {
    /// Component `i` of every sample.
    #[must_use]
    pub fn component(&self, i: usize) -> Vec<f64> {
        (0..self.samples.len()).map(|k| self.samples.state(k)[i]).collect()
    }

    /// Index of the state called `name`.
    #[must_use]
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.state_names.iter().position(|n| n == name)
    }

    /// A number parameter by key.
    #[must_use]
    pub fn number(&self, key: &str) -> Option<f64> {
        self.parameters.iter().find(|(k, _)| k == key).and_then(|(_, v)| match v {
            ParamValue::Number(x) => Some(*x),
            ParamValue::Text(_) => None,
        })
    }

    /// Number of switches into stick (`"stick"`) or out of it (`"slip"`).
    #[must_use]
    pub fn count_kind(&self, kind: &str) -> usize {
        self.switches.iter().filter(|s| ContactMode::switch_kind(s.from, s.to) == kind).count()
    }
}

/// The sample grid of a run on `[t0, t_end]`.
#[derive(Debug, Clone, Copy)]
pub enum Grid {
    /// `n` equally spaced points, both ends included.
    Count(usize),
    /// Spacing `dt` from `t0` (the last point exactly `t_end`).
    Spacing(f64),
    /// `n` equally spaced points from `from` to `t_end` (a window at the end of
    /// the run: memory independent of the run's length).
    Window {
        /// First sample time.
        from: f64,
        /// Number of samples.
        n: usize,
    },
}

impl Grid {
    /// The number of samples on `[t0, t_end]`.
    ///
    /// # Errors
    /// Bad input: more than [`MAX_SAMPLES`] (a run length set by the user with a
    /// fixed spacing could ask for billions).
    pub fn count(self, t0: f64, t_end: f64) -> Result<usize, CliError> {
        let n = match self {
            Grid::Count(n) | Grid::Window { n, .. } => n.max(2),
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
        let from = match self {
            Grid::Window { from, .. } => from.clamp(t0, t_end),
            _ => t0,
        };
        Ok(stickslip_solvers::integrate::sample_times(from, t_end, n))
    }
}

/// Checks that `method` exists and can solve a model whose instance has
/// algebraic components `dae` (explicit methods cannot).
///
/// # Errors
/// Bad input: unknown method, or an explicit method on a DAE.
pub fn check_method_for(method: &str, model: &str, is_dae: bool) -> Result<&'static registry::MethodInfo, CliError> {
    let info = registry::method_info(method).map_err(CliError::Setup)?;
    if is_dae && !info.dae {
        return Err(bad(format!(
            "method '{}' cannot solve '{model}': it is a DAE (singular mass matrix) and the method is not DAE capable",
            info.name
        )));
    }
    Ok(info)
}

/// Builds `model` with `settings` and runs `method` on it to the model's end time,
/// sampling on `grid`.
///
/// # Errors
/// Bad input (unknown model, key, method; explicit method on a DAE) or a solver
/// failure ([`CliError::Solver`]).
pub fn run(
    model: &str,
    settings: &[(String, String)],
    method: &str,
    opts: Options,
    grid: Grid,
    sample_switches: bool,
) -> Result<RunOut, CliError> {
    let inst = build_model(model, settings)?;
    let is_dae = inst.problem.algebraic_components().iter().any(|&a| a);
    let info = check_method_for(method, inst.name, is_dae)?;
    let (t0, t_end) = (inst.t0, inst.t_end);
    let times = grid.times(t0, t_end)?;
    check_options_for(&opts, inst.name, &inst.y0)?;
    let start = Instant::now();
    let mut stepper = registry::build(info.name, inst.problem, t0, &inst.y0, opts).map_err(CliError::Setup)?;
    let hopts = HybridOptions { sample_switches, ..HybridOptions::default() };
    let res = run_hybrid(&mut stepper, t_end, &times, &hopts);
    let wall_s = start.elapsed().as_secs_f64();
    let hr = res.map_err(|e| CliError::Solver {
        model: inst.name.to_string(),
        method: info.name.to_string(),
        source: Box::new(e),
        t_reached: stepper.t(),
    })?;
    Ok(RunOut {
        parameters: inst.parameters,
        state_names: inst.state_names,
        t0,
        t_end,
        samples: hr.samples,
        modes: hr.sample_modes,
        switches: hr.switches,
        final_state: stepper.y().to_vec(),
        stats: *stepper.stats(),
        wall_s,
        sliding_velocity: inst.sliding_velocity,
    })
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
