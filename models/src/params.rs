//! `key=value` parameter handling shared by every model: the list of known keys
//! with defaults, units and admissible values, parsing with range checks, and the
//! record of the values actually used (for JSON output and figure manifests).
//!
//! The spec of a key is the one place its admissible values are written down:
//! [`ParamSet::new`] checks *every* given value against it (also one that a later
//! setting of the same key overrides, and one of a key the model does not read in
//! its current configuration), so a typo never passes silently.

use crate::error::ModelError;
use serde::Serialize;

/// A parameter value as used by a model.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A number (SI units unless the spec says otherwise).
    Number(f64),
    /// A choice such as `friction=paper`.
    Text(String),
}

/// The admissible values of a number parameter: `min <= v <= max`, or
/// `min < v <= max` when `min_open`. Bounds are the physically meaningful range
/// of the quantity, chosen wide (they exclude only values no machine or
/// experiment has, and the magnitudes at which the model's products overflow).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Range {
    /// Lower bound.
    pub min: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Upper bound (included).
    pub max: f64,
}

impl Range {
    /// `[min, max]`.
    #[must_use]
    pub const fn closed(min: f64, max: f64) -> Self {
        Self { min, min_open: false, max }
    }

    /// `(min, max]`.
    #[must_use]
    pub const fn above(min: f64, max: f64) -> Self {
        Self { min, min_open: true, max }
    }

    /// Whether `v` lies in the range (never for NaN).
    #[must_use]
    pub fn contains(&self, v: f64) -> bool {
        let lower = if self.min_open { v > self.min } else { v >= self.min };
        lower && v <= self.max
    }

    /// The range as written in messages and listings, e.g. `(0, 1e6]`.
    #[must_use]
    pub fn describe(&self) -> String {
        format!("{}{}, {}]", if self.min_open { "(" } else { "[" }, short(self.min), short(self.max))
    }
}

/// `1e6` rather than `1000000` (and `1e300` rather than 301 digits) in messages.
fn short(x: f64) -> String {
    if x != 0.0 && !(1e-3..1e4).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A documented parameter of a model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// The `--set` key.
    pub key: &'static str,
    /// Default value.
    pub default: ParamValue,
    /// Unit ("kg", "N/m", "" for choices and dimensionless numbers).
    pub unit: &'static str,
    /// One line of documentation (for choices: the allowed values).
    pub doc: &'static str,
    /// Admissible values of a number (`None` for a choice).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<Range>,
    /// Allowed values of a choice (empty for a number).
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub choices: &'static [&'static str],
}

impl ParamSpec {
    /// A number with its default, unit, admissible range and documentation.
    #[must_use]
    pub fn number(key: &'static str, default: f64, unit: &'static str, range: Range, doc: &'static str) -> Self {
        Self { key, default: ParamValue::Number(default), unit, doc, range: Some(range), choices: &[] }
    }

    /// A choice among `choices`, with its default and documentation.
    #[must_use]
    pub fn choice(key: &'static str, default: &str, choices: &'static [&'static str], doc: &'static str) -> Self {
        Self { key, default: ParamValue::Text(default.to_string()), unit: "", doc, range: None, choices }
    }

    /// Parses and checks one value given for this key (surrounding whitespace
    /// ignored, as for every command-line value).
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`]: not a number, not finite, out of range, or
    /// not one of the choices.
    pub fn parse(&self, raw: &str) -> Result<ParamValue, ModelError> {
        let s = raw.trim();
        let invalid = |reason: String| ModelError::InvalidValue { key: self.key.to_string(), reason };
        if self.range.is_some() {
            let v: f64 = s.parse().map_err(|_| invalid(format!("'{s}' is not a number")))?;
            self.check(v)?;
            Ok(ParamValue::Number(v))
        } else if self.choices.contains(&s) {
            Ok(ParamValue::Text(s.to_string()))
        } else {
            Err(invalid(format!("'{s}' is not one of {}", self.choices.join(", "))))
        }
    }

    /// Checks a number against this key's range.
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`]: not finite or out of range.
    pub fn check(&self, v: f64) -> Result<(), ModelError> {
        let invalid = |reason: String| ModelError::InvalidValue { key: self.key.to_string(), reason };
        if !v.is_finite() {
            return Err(invalid(format!("{v} is not finite")));
        }
        match self.range {
            Some(r) if !r.contains(v) => {
                let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
                Err(invalid(format!("{}: must lie in {}{unit}", short(v), r.describe())))
            }
            _ => Ok(()),
        }
    }
}

/// The `key=value` settings given for one model, checked against its specs.
/// Every value read is recorded, so `used()` lists all values that made a run.
#[derive(Debug, Clone)]
pub struct ParamSet {
    model: String,
    /// The given values, parsed, in the order given.
    given: Vec<(String, ParamValue)>,
    specs: Vec<ParamSpec>,
    used: Vec<(String, ParamValue)>,
}

impl ParamSet {
    /// Checks every one of `given` against `specs`: unknown keys are refused, and
    /// every value must parse and lie in its key's range (also one that a later
    /// setting of the same key overrides).
    ///
    /// # Errors
    /// [`ModelError::UnknownKey`] or [`ModelError::InvalidValue`], for the first
    /// offending setting.
    pub fn new(model: &str, specs: Vec<ParamSpec>, given: &[(String, String)]) -> Result<Self, ModelError> {
        let mut parsed = Vec::with_capacity(given.len());
        for (k, v) in given {
            let Some(spec) = specs.iter().find(|s| s.key == k.trim()) else {
                return Err(ModelError::UnknownKey {
                    model: model.to_string(),
                    key: k.clone(),
                    known: specs.iter().map(|s| s.key).collect::<Vec<_>>().join(", "),
                });
            };
            parsed.push((spec.key.to_string(), spec.parse(v)?));
        }
        Ok(Self { model: model.to_string(), given: parsed, specs, used: Vec::new() })
    }

    /// Model name.
    #[must_use]
    pub fn model(&self) -> &str {
        &self.model
    }

    /// The value of `key`: the last setting given (the last one wins, as on most
    /// command lines), else the spec's default.
    fn value(&self, key: &str) -> Result<&ParamValue, ModelError> {
        if let Some((_, v)) = self.given.iter().rev().find(|(k, _)| k == key) {
            return Ok(v);
        }
        self.specs.iter().find(|s| s.key == key).map(|s| &s.default).ok_or_else(|| ModelError::InvalidValue {
            key: key.to_string(),
            reason: format!("model '{}' reads a key it does not declare (a bug)", self.model),
        })
    }

    /// A number, given or default (already checked against its range).
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] if the key is not a declared number.
    pub fn number(&mut self, key: &str) -> Result<f64, ModelError> {
        match self.value(key)? {
            ParamValue::Number(v) => {
                let v = *v;
                self.used.push((key.to_string(), ParamValue::Number(v)));
                Ok(v)
            }
            ParamValue::Text(_) => Err(ModelError::InvalidValue {
                key: key.to_string(),
                reason: format!("model '{}' reads a choice as a number (a bug)", self.model),
            }),
        }
    }

    /// A whole number (a count or a seed), given or default, in its range.
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] if the value has a fractional part, or as
    /// [`ParamSet::number`].
    pub fn integer(&mut self, key: &str) -> Result<u64, ModelError> {
        let v = self.number(key)?;
        if v.fract() != 0.0 || v < 0.0 {
            return Err(ModelError::InvalidValue { key: key.into(), reason: format!("{v}: must be an integer") });
        }
        Ok(v as u64)
    }

    /// A choice, given or default (already checked against the allowed values).
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] if the key is not a declared choice.
    pub fn choice(&mut self, key: &str) -> Result<String, ModelError> {
        match self.value(key)? {
            ParamValue::Text(t) => {
                let t = t.clone();
                self.used.push((key.to_string(), ParamValue::Text(t.clone())));
                Ok(t)
            }
            ParamValue::Number(_) => Err(ModelError::InvalidValue {
                key: key.to_string(),
                reason: format!("model '{}' reads a number as a choice (a bug)", self.model),
            }),
        }
    }

    /// Every value read so far, in reading order.
    #[must_use]
    pub fn used(&self) -> &[(String, ParamValue)] {
        &self.used
    }
}

/// Checks `value` of `key` against the spec of that key in `specs` (for
/// parameters built in code rather than parsed, as `GrinderParams::validate`).
///
/// # Errors
/// [`ModelError::InvalidValue`]: not finite, out of range, or an undeclared key.
pub fn check_in(specs: &[ParamSpec], key: &str, value: f64) -> Result<(), ModelError> {
    specs.iter().find(|s| s.key == key).map_or_else(
        || Err(ModelError::InvalidValue { key: key.to_string(), reason: "not a declared parameter (a bug)".into() }),
        |s| s.check(value),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<ParamSpec> {
        vec![
            ParamSpec::number("f0", 1200.0, "N", Range::above(0.0, 1e8), "force"),
            ParamSpec::number("x0", 0.0, "m", Range::closed(-1.0, 1.0), "offset"),
            ParamSpec::choice("law", "a", &["a", "b"], "a or b"),
        ]
    }

    fn given(kv: &[(&str, &str)]) -> Vec<(String, String)> {
        kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }

    fn reason(e: ModelError) -> String {
        match e {
            ModelError::InvalidValue { reason, .. } => reason,
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn ranges_include_and_exclude_their_bounds() {
        let r = Range::above(0.0, 1e6);
        assert!(!r.contains(0.0) && r.contains(1e-300) && r.contains(1e6) && !r.contains(1.000_001e6));
        assert!(!r.contains(f64::NAN));
        let c = Range::closed(-1.0, 1.0);
        assert!(c.contains(-1.0) && c.contains(1.0) && !c.contains(-1.000_000_1));
        assert_eq!(r.describe(), "(0, 1e6]");
        assert_eq!(c.describe(), "[-1, 1]");
    }

    #[test]
    fn an_overridden_invalid_value_is_still_refused() {
        // The bug this guards against: `--set f0=abc --set f0=1300` ran with 1300.
        let e = ParamSet::new("m", specs(), &given(&[("f0", "abc"), ("f0", "1300")])).unwrap_err();
        assert!(reason(e).contains("'abc' is not a number"));
        let e = ParamSet::new("m", specs(), &given(&[("f0", "-1"), ("f0", "1300")])).unwrap_err();
        assert!(reason(e).contains("(0, 1e8] N"));
        let e = ParamSet::new("m", specs(), &given(&[("law", "c"), ("law", "a")])).unwrap_err();
        assert!(reason(e).contains("not one of a, b"));
    }

    #[test]
    fn the_last_valid_value_wins_and_is_recorded() {
        let mut set = ParamSet::new("m", specs(), &given(&[("f0", "1100"), ("f0", " 1300 "), ("law", " b")])).unwrap();
        assert_eq!(set.number("f0").unwrap(), 1300.0);
        assert_eq!(set.number("x0").unwrap(), 0.0);
        assert_eq!(set.choice("law").unwrap(), "b");
        assert_eq!(set.used()[0], ("f0".to_string(), ParamValue::Number(1300.0)));
    }

    #[test]
    fn non_finite_and_unknown_are_refused() {
        for bad in ["nan", "inf", "-inf", "1e400", "", " "] {
            assert!(ParamSet::new("m", specs(), &given(&[("f0", bad)])).is_err(), "{bad:?}");
        }
        let e = ParamSet::new("m", specs(), &given(&[("nosuch", "1")])).unwrap_err();
        assert!(matches!(e, ModelError::UnknownKey { .. }));
        let mut set = ParamSet::new("m", specs(), &[]).unwrap();
        assert!(set.number("law").is_err());
        assert!(set.choice("f0").is_err());
        assert!(set.number("undeclared").is_err());
        assert!(check_in(&specs(), "x0", 2.0).is_err());
        assert!(check_in(&specs(), "x0", 0.5).is_ok());
    }
}
