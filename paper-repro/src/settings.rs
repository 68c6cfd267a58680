//! Parsing and checking of command-line values: `--set key=value`, tolerances,
//! end time, sizes and `FROM:TO:N` ranges. Models check their own parameter
//! values and `Options` its tolerance rules; this module checks the syntax and
//! the sizes, and gives every value the same treatment: surrounding whitespace is
//! ignored in numbers, names and `key=value` settings alike (paths are taken as
//! given, since a file name may begin or end with a space).

use crate::cli::SolverArgs;
use crate::exit::{bad, CliError};
use crate::output::fmt_num;
use stickslip_models::ModelInstance;
use stickslip_solvers::{Atol, Options, SolverError};

/// Largest `--samples`: a million samples of the largest model (9 columns) are
/// 72 MB in memory and some 200 MB of CSV; more is no plot or table anyone reads,
/// and `--samples 1e9` aborted on allocation.
pub const MAX_SAMPLES: usize = 1_000_000;
/// Largest number of runs in a `FROM:TO:N` sweep (per phase).
pub const MAX_SWEEP: usize = 10_000;
/// Largest `--repeats`: the median of 100 measurements is as stable as timing on
/// a shared machine gets, and each costs at least 0.05 s per point.
pub const MAX_REPEATS: usize = 100;
/// Smallest `--repeats` (a median of fewer says nothing about spread).
pub const MIN_REPEATS: usize = 3;

/// A number option (clap value parser): surrounding whitespace ignored.
///
/// # Errors
/// The reason, for clap to report.
pub fn number(s: &str) -> Result<f64, String> {
    s.trim().parse().map_err(|_| format!("'{s}' is not a number"))
}

/// A whole-number option (clap value parser): surrounding whitespace ignored.
///
/// # Errors
/// The reason, for clap to report.
pub fn integer(s: &str) -> Result<i64, String> {
    s.trim().parse().map_err(|_| format!("'{s}' is not a whole number in the range of a 64-bit integer"))
}

/// A name option (model, method; clap value parser): surrounding whitespace ignored.
///
/// # Errors
/// Never; the signature is clap's.
pub fn name(s: &str) -> Result<String, String> {
    Ok(s.trim().to_string())
}

/// Splits each `key=value` at its first `=`; keys are trimmed and must not be empty.
///
/// # Errors
/// [`CliError::BadValue`] for a setting without `=` or with an empty key.
pub fn parse_settings(raw: &[String]) -> Result<Vec<(String, String)>, CliError> {
    parse_key_values("--set", raw)
}

/// `key=value` pairs of the option `flag`, split at the first `=`, both sides trimmed.
fn parse_key_values(flag: &str, raw: &[String]) -> Result<Vec<(String, String)>, CliError> {
    raw.iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .ok_or_else(|| bad(format!("malformed {flag} '{s}': expected key=value (for example f0=1200)")))?;
            let k = k.trim();
            if k.is_empty() {
                return Err(bad(format!("malformed {flag} '{s}': the key before '=' is empty")));
            }
            Ok((k.to_string(), v.trim().to_string()))
        })
        .collect()
}

fn option_message(e: SolverError) -> String {
    match e {
        SolverError::InvalidOption(m) => m,
        other => other.to_string(),
    }
}

/// The solver options of a run of `inst`: `rtol`, the given scalar `atol` or else
/// the model's own rule ([`ModelInstance::default_atol`]), then `--h-max` and every
/// `--solver key=value` in order (parsed by [`Options::set`], the library's one
/// parser), checked for the model's initial state by
/// [`Options::validate_for_state`] (the one place tolerances are checked).
///
/// # Errors
/// [`CliError::BadValue`] for a malformed setting, an unknown key or an invalid value.
pub fn solver_options(
    rtol: f64,
    atol: Option<f64>,
    solver: &SolverArgs,
    inst: &ModelInstance,
) -> Result<Options, CliError> {
    let mut opts = inst.default_options(rtol);
    if let Some(a) = atol {
        opts.atol = Atol::Scalar(a);
    }
    if let Some(h) = solver.h_max {
        opts.h_max = h;
    }
    for (k, v) in parse_key_values("--solver", &solver.solver)? {
        opts.set(&k, &v).map_err(|e| bad(format!("--solver {k}={v}: {}", option_message(e))))?;
    }
    opts.validate_for_state(&inst.y0).map_err(|e| bad(format!("{}: {}", inst.name, option_message(e))))?;
    Ok(opts)
}

/// The solver settings of the command line as `key=value` pairs in the order
/// they apply ([`Options::set`]): `--h-max`, then every `--solver`.
///
/// # Errors
/// A malformed `--solver`.
pub fn solver_settings(solver: &SolverArgs) -> Result<Vec<(String, String)>, CliError> {
    let mut kv: Vec<(String, String)> =
        solver.h_max.map(|h| ("h_max".to_string(), h.to_string())).into_iter().collect();
    kv.extend(parse_key_values("--solver", &solver.solver)?);
    Ok(kv)
}

/// End time: finite, > 0 and after the model's initial time `t0`.
///
/// # Errors
/// [`CliError::BadValue`].
pub fn check_t_end(t_end: f64, t0: f64) -> Result<f64, CliError> {
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(bad(format!("--t-end must be finite and > 0, got {}", fmt_num(t_end))));
    }
    if t_end <= t0 {
        return Err(bad(format!("--t-end = {} must be after the initial time t0 = {}", fmt_num(t_end), fmt_num(t0))));
    }
    Ok(t_end)
}

/// Number of samples: 2 to [`MAX_SAMPLES`].
///
/// # Errors
/// [`CliError::BadValue`].
pub fn check_samples(samples: i64) -> Result<usize, CliError> {
    match usize::try_from(samples) {
        Ok(n) if (2..=MAX_SAMPLES).contains(&n) => Ok(n),
        _ => Err(bad(format!("--samples must be between 2 and {MAX_SAMPLES}, got {samples}"))),
    }
}

/// Step limit: at least 1.
///
/// # Errors
/// [`CliError::BadValue`].
pub fn check_max_steps(n: i64) -> Result<usize, CliError> {
    match usize::try_from(n) {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(bad(format!("--max-steps must be at least 1, got {n}"))),
    }
}

/// Timed measurements per point: [`MIN_REPEATS`] to [`MAX_REPEATS`].
///
/// # Errors
/// [`CliError::BadValue`].
pub fn check_repeats(n: i64) -> Result<usize, CliError> {
    match usize::try_from(n) {
        Ok(n) if (MIN_REPEATS..=MAX_REPEATS).contains(&n) => Ok(n),
        _ => Err(bad(format!("--repeats must be between {MIN_REPEATS} and {MAX_REPEATS}, got {n}"))),
    }
}

/// A sweep `FROM:TO:N`: `N` equally spaced values from `FROM` to `TO` inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (>= 2).
    pub n: usize,
}

/// Parses `FROM:TO:N` with `0 < FROM < TO` finite and `2 <= N <= MAX_SWEEP`.
///
/// # Errors
/// [`CliError::BadValue`].
pub fn parse_sweep(what: &str, s: &str) -> Result<Sweep, CliError> {
    let err = |why: &str| bad(format!("malformed {what} '{s}': {why} (expected FROM:TO:N, e.g. 1e-4:2e-3:20)"));
    let parts: Vec<&str> = s.split(':').map(str::trim).collect();
    let [from, to, n] = parts.as_slice() else {
        return Err(err("need three fields separated by ':'"));
    };
    let from: f64 = from.parse().map_err(|_| err("FROM is not a number"))?;
    let to: f64 = to.parse().map_err(|_| err("TO is not a number"))?;
    let n: usize = n.parse().map_err(|_| err("N is not a whole number"))?;
    if !(from.is_finite() && to.is_finite() && from > 0.0 && to > from) {
        return Err(err("need 0 < FROM < TO"));
    }
    if !(2..=MAX_SWEEP).contains(&n) {
        return Err(err(&format!("N must be between 2 and {MAX_SWEEP}")));
    }
    Ok(Sweep { from, to, n })
}

/// A state `v1,v2,...` given with `flag` for a model with the components `names`:
/// as many finite numbers as there are names.
///
/// # Errors
/// [`CliError::BadValue`] naming the flag.
pub fn parse_state(flag: &str, raw: &str, names: &[String]) -> Result<Vec<f64>, CliError> {
    let values: Vec<f64> =
        raw.split(',').map(|v| number(v).map_err(|e| bad(format!("{flag}: {e}")))).collect::<Result<_, _>>()?;
    if values.len() != names.len() {
        return Err(bad(format!(
            "{flag} has {} values; the model's state has {} ({})",
            values.len(),
            names.len(),
            names.join(",")
        )));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!("{flag}: {} = {} is not finite", names[k], values[k])));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| (*x).to_string()).collect()
    }

    #[test]
    fn settings_split_at_first_equals() {
        let got = parse_settings(&s(&["f0=1200", " friction = paper ", "expr=a=b"])).unwrap();
        assert_eq!(got[0], ("f0".into(), "1200".into()));
        assert_eq!(got[1], ("friction".into(), "paper".into()));
        assert_eq!(got[2], ("expr".into(), "a=b".into()));
        assert!(parse_settings(&s(&["f0"])).is_err());
        assert!(parse_settings(&s(&["=3"])).is_err());
    }

    #[test]
    fn ranges() {
        assert!(check_t_end(0.0, 0.0).is_err());
        assert!(check_t_end(-5.0, -10.0).is_err());
        assert!(check_t_end(1.0, 2.0).is_err());
        assert!(check_t_end(f64::INFINITY, 0.0).is_err());
        assert_eq!(check_t_end(3.0, 0.0).unwrap(), 3.0);
        assert!(check_samples(1).is_err());
        assert!(check_samples(-3).is_err());
        assert_eq!(check_samples(2).unwrap(), 2);
        // `--samples 1000000000` and `i64::MAX` aborted on allocation.
        assert_eq!(check_samples(MAX_SAMPLES as i64).unwrap(), MAX_SAMPLES);
        assert!(check_samples(MAX_SAMPLES as i64 + 1).is_err());
        assert!(check_samples(i64::MAX).is_err());
        // `--repeats i64::MAX` panicked on a capacity overflow.
        assert!(check_repeats(i64::MAX).is_err());
        assert!(check_repeats(2).is_err());
        assert_eq!(check_repeats(3).unwrap(), 3);
        // The tolerance rules are those of `Options` (rtol <= 0.1), applied to the model.
        let inst = stickslip_models::build_model("hires", &[]).unwrap();
        let none = SolverArgs::default();
        assert!(solver_options(5.0, None, &none, &inst).is_err());
        assert!(solver_options(0.1, None, &none, &inst).is_ok());
        assert!(solver_options(1e-6, Some(-1.0), &none, &inst).is_err());
    }

    #[test]
    fn values_are_trimmed_alike() {
        assert_eq!(number(" 1e-6 ").unwrap(), 1e-6);
        assert_eq!(integer("\t11 ").unwrap(), 11);
        assert_eq!(name(" rober ").unwrap(), "rober");
        assert!(number("1e-6x").is_err());
        assert!(integer("9223372036854775808").is_err());
        assert_eq!(parse_settings(&s(&[" f0 = 1200 "])).unwrap()[0], ("f0".into(), "1200".into()));
        assert_eq!(parse_sweep("--v0", " 1e-4 : 2e-3 : 3 ").unwrap().n, 3);
    }

    #[test]
    fn sweeps() {
        assert_eq!(parse_sweep("--v0", "1e-4:2e-3:20").unwrap(), Sweep { from: 1e-4, to: 2e-3, n: 20 });
        for bad in
            ["1:2", "a:2:3", "2:1:3", "0:1:3", "1:2:1", "1:2:x", "1:2:3:4", "1:2:10001", "1:2:99999999999999999999"]
        {
            assert!(parse_sweep("--v0", bad).is_err(), "{bad}");
        }
    }
}
