//! Writers: standard output and error, the `simulate --json` object (DESIGN
//! section 6) and CSV samples. Numbers are written as the shortest decimal that
//! reads back to the same `f64`, so output is exact and deterministic.
//!
//! Everything on stdout goes through [`out`], which reports a failed write as
//! [`CliError::Stdout`] instead of panicking as `println!` does.

use crate::exit::{bad, CliError};
use crate::staging::Staging;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use std::ffi::OsString;
use std::io::Write;
use std::path::{Path, PathBuf};
use stickslip_models::energy::Energy;
use stickslip_models::ParamValue;
use stickslip_solvers::{Atol, Stats, Trajectory};

/// The `simulate --json` object. Field order is the contract's, with extras
/// (`t0`, `reference_*`, `method_info`) beside them.
#[derive(Debug, Serialize)]
pub struct SimulateReport<'a> {
    /// Model name.
    pub model: &'a str,
    /// Method name.
    pub method: &'a str,
    /// Relative tolerance used.
    pub rtol: f64,
    /// Absolute tolerance used: a number, or one per component where the model's
    /// default rule gives different values (ROBER).
    pub atol: AtolOut,
    /// Initial time (extra).
    pub t0: f64,
    /// End time integrated to.
    pub t_end: f64,
    /// Every parameter value used, as an object in the model's order.
    pub parameters: Parameters<'a>,
    /// One name per state component.
    pub state_names: &'a [String],
    /// The state at `t_end`.
    pub final_state: &'a [f64],
    /// Work counters.
    pub stats: StatsOut,
    /// Events and mode transitions (empty until the hybrid driver reports them).
    pub events: Vec<EventOut>,
    /// Stick–slip summary over the last complete cycle (null for models without
    /// a sliding body).
    pub summary: Option<SummaryOut>,
    /// The energy account in J (null for models without one).
    pub energy: Option<Energy>,
    /// Significant correct digits against the model's reference at `t_end`
    /// (null when there is none for this `t_end`, or the error is exactly zero).
    pub reference_scd: Option<f64>,
    /// Largest relative error against the reference (extra; null without one).
    pub reference_max_rel_error: Option<f64>,
    /// Where the reference comes from (extra; null without one).
    pub reference_source: Option<&'a str>,
    /// Wall-clock time of building the stepper and integrating, in s.
    pub wall_s: f64,
}

/// Parameter values serialised as a JSON object that keeps the model's order
/// (the first value recorded for a key is the one used).
#[derive(Debug, Clone, Copy)]
pub struct Parameters<'a>(pub &'a [(String, ParamValue)]);

impl Serialize for Parameters<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut seen: Vec<&str> = Vec::with_capacity(self.0.len());
        let mut map = serializer.serialize_map(None)?;
        for (k, v) in self.0 {
            if !seen.contains(&k.as_str()) {
                seen.push(k);
                map.serialize_entry(k, v)?;
            }
        }
        map.end()
    }
}

/// An absolute tolerance as written in outputs: a number, or a list with one
/// value per component.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum AtolOut {
    /// The same value for every component.
    Scalar(f64),
    /// One value per component.
    Vector(Vec<f64>),
}

impl From<&Atol> for AtolOut {
    fn from(a: &Atol) -> Self {
        match a {
            Atol::Scalar(x) => Self::Scalar(*x),
            Atol::Vector(v) => Self::Vector(v.clone()),
        }
    }
}

impl std::fmt::Display for AtolOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Scalar(x) => f.write_str(&fmt_num(*x)),
            Self::Vector(v) => write!(f, "({})", v.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", ")),
        }
    }
}

/// The counters of [`Stats`], contract fields first.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StatsOut {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// RHS evaluations (including finite differences).
    pub rhs_evals: usize,
    /// Jacobian evaluations.
    pub jac_evals: usize,
    /// LU decompositions.
    pub lu_decomps: usize,
    /// Linear solves (extra).
    pub linear_solves: usize,
    /// Newton iterations (extra).
    pub newton_iters: usize,
    /// Newton failures (extra; CVODE's ncfn).
    pub newton_failures: usize,
    /// Error-test failures (extra; CVODE's netf).
    pub error_test_failures: usize,
    /// Evaluations of the event (guard) functions (extra; CVODE's nge).
    pub event_evals: usize,
}

impl StatsOut {
    /// The method's counters and the driver's count of event-function evaluations.
    #[must_use]
    pub fn new(s: &Stats, event_evals: usize) -> Self {
        Self {
            steps: s.steps,
            rejected: s.rejected,
            rhs_evals: s.rhs_evals,
            jac_evals: s.jac_evals,
            lu_decomps: s.lu_decomps,
            linear_solves: s.linear_solves,
            newton_iters: s.newton_iters,
            newton_failures: s.newton_failures,
            error_test_failures: s.error_test_failures,
            event_evals,
        }
    }
}

/// One event: for stick–slip `kind` is `"stick"` when sticking starts and
/// `"slip"` when it ends.
#[derive(Debug, Clone, Serialize)]
#[allow(dead_code)] // constructed once the hybrid stick-slip driver reports events
pub struct EventOut {
    /// Time of the event.
    pub t: f64,
    /// `"stick"` or `"slip"` (or another event kind).
    pub kind: String,
    /// Mode before.
    pub from: String,
    /// Mode after.
    pub to: String,
    /// The contact that switched (0 for a model of one contact; the block of the
    /// `bk-chain`).
    pub contact: usize,
}

/// Stick–slip summary over the last complete cycle, located on the dense output
/// (`stickslip_models::contact::cycle_summary`); every field null when the motion
/// is not periodic at the end.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SummaryOut {
    /// Period in s.
    pub period: Option<f64>,
    /// Time spent sticking per cycle in s.
    pub stick_time: Option<f64>,
    /// Largest sliding velocity in the cycle in m/s.
    pub v_max: Option<f64>,
    /// Smallest sliding velocity in the cycle in m/s (extra).
    pub v_min: Option<f64>,
    /// Mean sliding velocity over the cycle (displacement over period) in m/s (extra).
    pub v_mean: Option<f64>,
}

/// Writes `text` to stdout and flushes it.
///
/// # Errors
/// [`CliError::Stdout`] (a closed pipe among them, which ends the command quietly).
pub fn out(text: &str) -> Result<(), CliError> {
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes()).and_then(|()| o.flush()).map_err(CliError::Stdout)
}

/// `println!` through [`out`]: evaluates to `Result<(), CliError>`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::output::out(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// Writes one line to stderr; a failure is ignored (there is nowhere left to
/// report it, and a diagnostic must not turn into a panic).
pub fn note(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// Prints `report` as one JSON line on stdout.
///
/// # Errors
/// A failed write to stdout; serialisation failure (not expected).
pub fn print_json<T: Serialize>(report: &T) -> Result<(), CliError> {
    let mut s = serde_json::to_string(report)?;
    s.push('\n');
    out(&s)
}

/// Shortest round-trip decimal of `x`: plain notation for moderate magnitudes,
/// scientific otherwise (`1e-300`, not three hundred zeros).
#[must_use]
pub fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Where `simulate --csv FILE` writes, prepared before the run so that a path
/// that cannot be written is refused (exit 2) before any work.
#[derive(Debug)]
pub enum CsvOut {
    /// A regular file (existing or not): written into a staging directory beside
    /// it and renamed over it, so a failure leaves an existing file as it was. A
    /// symbolic link is followed, and the file it points to is replaced.
    Staged {
        /// The staging directory, in the file's directory.
        staging: Staging,
        /// The file's name in that directory.
        name: String,
        /// The path as given (for messages).
        shown: PathBuf,
    },
    /// A device, FIFO or socket (`/dev/stdout`, a named pipe): written in place;
    /// there is no file to protect, and renaming over it would replace it.
    InPlace(PathBuf),
}

impl CsvOut {
    /// Checks `path` and prepares the write.
    ///
    /// # Errors
    /// Bad input: an empty path, a directory, a missing directory, a dangling
    /// symbolic link, a name that is not UTF-8 or that the directory cannot take.
    pub fn prepare(path: &Path) -> Result<Self, CliError> {
        let refuse = |why: &str| bad(format!("--csv {}: {why}", path.display()));
        if path.as_os_str().is_empty() {
            return Err(bad("--csv: the file name must not be empty"));
        }
        let (dir, name) = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => return Err(refuse("is a directory")),
            Ok(m) if m.is_file() => {
                let real = std::fs::canonicalize(path).map_err(|e| refuse(&e.to_string()))?;
                let dir = real.parent().map(Path::to_path_buf).ok_or_else(|| refuse("has no directory"))?;
                (dir, real.file_name().map(OsString::from))
            }
            Ok(_) => return Ok(Self::InPlace(path.to_path_buf())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if std::fs::symlink_metadata(path).is_ok() {
                    return Err(refuse("is a symbolic link to nothing"));
                }
                if ends_with_separator(path) {
                    return Err(refuse("names a directory"));
                }
                let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
                if !dir.is_dir() {
                    return Err(refuse(&format!("directory {} does not exist", dir.display())));
                }
                (dir.to_path_buf(), path.file_name().map(OsString::from))
            }
            Err(e) => return Err(refuse(&e.to_string())),
        };
        let name = name.ok_or_else(|| refuse("does not name a file"))?;
        let name = name.into_string().map_err(|_| refuse("the file name is not valid UTF-8"))?;
        Ok(Self::Staged { staging: Staging::beside(&dir)?, name, shown: path.to_path_buf() })
    }

    /// Writes `traj` as CSV with header `t,<names>` and puts it in place.
    ///
    /// # Errors
    /// [`CliError::Io`] if the file cannot be written; nothing is left behind.
    pub fn write(self, names: &[String], traj: &Trajectory) -> Result<(), CliError> {
        match self {
            Self::Staged { mut staging, name, shown } => {
                let mut f = staging.create(&name)?;
                write_rows(&mut f, names, traj).map_err(|source| CliError::Io { path: shown.clone(), source })?;
                f.finish().map_err(|e| match e {
                    CliError::Io { source, .. } => CliError::Io { path: shown.clone(), source },
                    other => other,
                })?;
                staging.commit(None)
            }
            Self::InPlace(path) => {
                let io = |source: std::io::Error| CliError::Io { path: path.clone(), source };
                let mut w = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io)?);
                write_rows(&mut w, names, traj).and_then(|()| w.flush()).map_err(io)
            }
        }
    }
}

#[cfg(unix)]
fn ends_with_separator(path: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    path.as_os_str().as_bytes().ends_with(b"/")
}

#[cfg(not(unix))]
fn ends_with_separator(path: &Path) -> bool {
    path.to_string_lossy().ends_with(['/', '\\'])
}

/// The CSV text of `traj`, header `t,<names>`, to `w`.
fn write_rows(w: &mut impl Write, names: &[String], traj: &Trajectory) -> std::io::Result<()> {
    let mut csv = csv::Writer::from_writer(w);
    let err = |e: csv::Error| match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => std::io::Error::other(format!("{other:?}")),
    };
    let mut header = Vec::with_capacity(names.len() + 1);
    header.push("t");
    header.extend(names.iter().map(String::as_str));
    csv.write_record(&header).map_err(err)?;
    let mut row: Vec<String> = Vec::with_capacity(names.len() + 1);
    for i in 0..traj.len() {
        row.clear();
        row.push(fmt_num(traj.t[i]));
        row.extend(traj.state(i).iter().map(|&v| fmt_num(v)));
        csv.write_record(&row).map_err(err)?;
    }
    csv.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for x in [0.0, -0.0, 1.0, 0.1, 1.0 / 3.0, 1e-300, -2.5e-7, 6.02e23, 321.8122, 1e15, 12345.678] {
            let s = fmt_num(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x} -> {s}");
            assert!(s.len() < 30, "{s}");
        }
    }

    #[test]
    fn parameters_keep_order_and_first_value() {
        let p = vec![
            ("b".to_string(), ParamValue::Number(2.0)),
            ("a".to_string(), ParamValue::Text("x".into())),
            ("b".to_string(), ParamValue::Number(3.0)),
        ];
        assert_eq!(serde_json::to_string(&Parameters(&p)).unwrap(), r#"{"b":2.0,"a":"x"}"#);
    }
}
