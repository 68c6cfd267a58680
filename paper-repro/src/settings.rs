//! Parsing and checking of command-line values: `--set key=value`, tolerances,
//! end time, sample counts and `FROM:TO:N` ranges. Models check their own
//! parameter values; this module checks the syntax and the solver settings.

use crate::cli::SolverArgs;
use crate::exit::{bad, CliError};
use crate::output::fmt_num;
use stickslip_models::ModelInstance;
use stickslip_solvers::{Atol, Options};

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

/// The solver options of a run of `inst`: `rtol`, the given scalar `atol` or else
/// the model's own rule ([`ModelInstance::default_atol`]), then `--h-max` and every
/// `--solver key=value` in order (parsed by [`Options::set`], the library's one
/// parser), checked by [`Options::validate`] (the one place tolerances are checked).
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
        opts.set(&k, &v).map_err(|e| bad(format!("--solver {k}={v}: {e}")))?;
    }
    opts.validate(inst.y0.len()).map_err(|e| bad(e.to_string()))?;
    Ok(opts)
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

/// Number of samples: at least 2.
///
/// # Errors
/// [`CliError::BadValue`].
pub fn check_samples(samples: i64) -> Result<usize, CliError> {
    match usize::try_from(samples) {
        Ok(n) if n >= 2 => Ok(n),
        _ => Err(bad(format!("--samples must be at least 2, got {samples}"))),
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

/// Parses `FROM:TO:N` with `0 < FROM < TO` finite and `N >= 2`.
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
    if n < 2 {
        return Err(err("N must be at least 2"));
    }
    Ok(Sweep { from, to, n })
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
    }

    #[test]
    fn sweeps() {
        assert_eq!(parse_sweep("--v0", "1e-4:2e-3:20").unwrap(), Sweep { from: 1e-4, to: 2e-3, n: 20 });
        for bad in ["1:2", "a:2:3", "2:1:3", "0:1:3", "1:2:1", "1:2:x", "1:2:3:4"] {
            assert!(parse_sweep("--v0", bad).is_err(), "{bad}");
        }
    }
}
