//! Writers: the `simulate --json` object (DESIGN section 6) and CSV samples.
//! Numbers are written as the shortest decimal that reads back to the same
//! `f64`, so output is exact and deterministic.

use crate::exit::CliError;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use std::path::Path;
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
    /// Stick–slip summary over the last complete cycle (null until computed).
    pub summary: Option<SummaryOut>,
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
}

/// Stick–slip summary over the last complete cycle.
#[derive(Debug, Clone, Copy, Serialize)]
#[allow(dead_code)] // constructed once the stick-slip summary is computed
pub struct SummaryOut {
    /// Period in s (null when the motion is not periodic).
    pub period: Option<f64>,
    /// Time spent sticking per cycle in s.
    pub stick_time: Option<f64>,
    /// Largest table velocity in m/s.
    pub v_max: Option<f64>,
}

/// Prints `report` as one JSON line on stdout.
///
/// # Errors
/// Serialisation failure (not expected).
pub fn print_json<T: Serialize>(report: &T) -> Result<(), CliError> {
    let s = serde_json::to_string(report)?;
    println!("{s}");
    Ok(())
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

/// Writes `traj` to `path` as CSV with header `t,<names>`.
///
/// # Errors
/// [`CliError::Io`] if the file cannot be created or written.
pub fn write_csv(path: &Path, names: &[String], traj: &Trajectory) -> Result<(), CliError> {
    let io = |source: std::io::Error| CliError::Io { path: path.to_path_buf(), source };
    let csv_err = |e: csv::Error| io(std::io::Error::other(e.to_string()));
    let mut w = csv::Writer::from_path(path).map_err(csv_err)?;
    let mut header = Vec::with_capacity(names.len() + 1);
    header.push("t");
    header.extend(names.iter().map(String::as_str));
    w.write_record(&header).map_err(csv_err)?;
    let mut row: Vec<String> = Vec::with_capacity(names.len() + 1);
    for i in 0..traj.len() {
        row.clear();
        row.push(fmt_num(traj.t[i]));
        row.extend(traj.state(i).iter().map(|&v| fmt_num(v)));
        w.write_record(&row).map_err(csv_err)?;
    }
    w.flush().map_err(io)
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
