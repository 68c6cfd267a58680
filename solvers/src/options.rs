//! Tolerances and limits, validated once when a solver is built.

use crate::error::{Result, SolverError};
use crate::methods::bdf::BdfOptions;

/// Absolute tolerance: one value for all components or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Atol {
    /// The same absolute tolerance for every component.
    Scalar(f64),
    /// One absolute tolerance per component.
    Vector(Vec<f64>),
}

/// Options shared by every method.
///
/// ```
/// use stickslip_solvers::Options;
/// let opts = Options::new(1e-8, 1e-10).with_max_steps(10_000);
/// assert!(opts.validate(3).is_ok());
/// assert!(Options::new(0.0, 1e-10).validate(3).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (>= 0, with rtol and atol not both zero for any component).
    pub atol: Atol,
    /// Initial step; `None` selects it automatically (Hairer–Wanner's HINIT).
    pub h0: Option<f64>,
    /// Largest step allowed.
    pub h_max: f64,
    /// Limit on attempted steps (accepted plus rejected) per integration.
    pub max_steps: usize,
    /// Take every step with this size and never reject on the error estimate
    /// (for convergence-order studies). The last step is shortened to hit a stop time.
    pub fixed_step: Option<f64>,
    /// Options of the `bdf` method (ignored by the others). Method options travel
    /// inside `Options` so that one value configures any method built by
    /// [`crate::registry::build`], from the library, the CLI and the benches alike.
    pub bdf: BdfOptions,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Atol::Scalar(1e-8),
            h0: None,
            h_max: f64::INFINITY,
            max_steps: 500_000,
            fixed_step: None,
            bdf: BdfOptions::default(),
        }
    }
}

impl Options {
    /// Options with scalar tolerances and default limits.
    #[must_use]
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self { rtol, atol: Atol::Scalar(atol), ..Self::default() }
    }

    /// Per-component absolute tolerances.
    #[must_use]
    pub fn with_atol_vector(mut self, atol: Vec<f64>) -> Self {
        self.atol = Atol::Vector(atol);
        self
    }

    /// Fixed initial step.
    #[must_use]
    pub fn with_h0(mut self, h0: f64) -> Self {
        self.h0 = Some(h0);
        self
    }

    /// Largest step.
    #[must_use]
    pub fn with_h_max(mut self, h_max: f64) -> Self {
        self.h_max = h_max;
        self
    }

    /// Limit on attempted steps.
    #[must_use]
    pub fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = max_steps;
        self
    }

    /// Fixed steps of size `h` with no error control (for order studies).
    #[must_use]
    pub fn with_fixed_step(mut self, h: f64) -> Self {
        self.fixed_step = Some(h);
        self
    }

    /// Options of the `bdf` method.
    #[must_use]
    pub fn with_bdf(mut self, bdf: BdfOptions) -> Self {
        self.bdf = bdf;
        self
    }

    /// Sets one option from its text form `key = value`, the one parser behind the
    /// CLI's `--solver KEY=VALUE` (see [`SOLVER_KEYS`] for the keys). Values are
    /// trimmed; the result is checked by [`Options::validate`] when a solver is built.
    ///
    /// ```
    /// use stickslip_solvers::Options;
    /// let mut o = Options::default();
    /// o.set("h_max", "1e-3").unwrap();
    /// o.set("bdf.max_order", "3").unwrap();
    /// assert_eq!((o.h_max, o.bdf.max_order), (1e-3, 3));
    /// assert!(o.set("h_mx", "1").is_err());
    /// assert!(o.set("max_steps", "-1").is_err());
    /// ```
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] for an unknown key or a value that does not parse.
    pub fn set(&mut self, key: &str, value: &str) -> Result<()> {
        let (key, value) = (key.trim(), value.trim());
        let number = || -> Result<f64> {
            value.parse::<f64>().map_err(|_| SolverError::InvalidOption(format!("{key}: '{value}' is not a number")))
        };
        let count = || -> Result<usize> {
            value
                .parse::<usize>()
                .map_err(|_| SolverError::InvalidOption(format!("{key}: '{value}' is not a whole number >= 0")))
        };
        let flag = || -> Result<bool> {
            match value {
                "true" | "on" | "yes" | "1" => Ok(true),
                "false" | "off" | "no" | "0" => Ok(false),
                _ => Err(SolverError::InvalidOption(format!("{key}: '{value}' is not one of true, false"))),
            }
        };
        match key {
            "h0" => self.h0 = Some(number()?),
            "h_max" => self.h_max = number()?,
            "max_steps" => self.max_steps = count()?,
            "bdf.max_order" => self.bdf.max_order = count()?,
            "bdf.suppress_algebraic" => self.bdf.suppress_algebraic = flag()?,
            _ => {
                let known: Vec<&str> = SOLVER_KEYS.iter().map(|(k, _)| *k).collect();
                return Err(SolverError::InvalidOption(format!(
                    "unknown solver option '{key}' (known: {})",
                    known.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// Checks every value for a problem of dimension `n`.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] naming the offending option.
    pub fn validate(&self, n: usize) -> Result<()> {
        let bad = |msg: String| Err(SolverError::InvalidOption(msg));
        if !(self.rtol.is_finite() && self.rtol > 0.0) {
            return bad(format!("rtol must be finite and > 0, got {}", self.rtol));
        }
        if self.rtol < 1e-15 {
            return bad(format!("rtol = {} is below what double precision can deliver (>= 1e-15)", self.rtol));
        }
        let atols: &[f64] = match &self.atol {
            Atol::Scalar(a) => std::slice::from_ref(a),
            Atol::Vector(v) => {
                if v.len() != n {
                    return bad(format!("atol has {} components, the problem has {n}", v.len()));
                }
                v
            }
        };
        if let Some(a) = atols.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return bad(format!("atol must be finite and >= 0, got {a}"));
        }
        if let Some(h0) = self.h0 {
            if !(h0.is_finite() && h0 > 0.0) {
                return bad(format!("initial step must be finite and > 0, got {h0}"));
            }
        }
        if let Some(h) = self.fixed_step {
            if !(h.is_finite() && h > 0.0) {
                return bad(format!("fixed step must be finite and > 0, got {h}"));
            }
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return bad(format!("h_max must be > 0, got {}", self.h_max));
        }
        if self.max_steps == 0 {
            return bad("max_steps must be at least 1".into());
        }
        self.bdf.validate()
    }

    /// The absolute tolerance of every component.
    #[must_use]
    pub fn atol_vector(&self, n: usize) -> Vec<f64> {
        match &self.atol {
            Atol::Scalar(a) => vec![*a; n],
            Atol::Vector(v) => v.clone(),
        }
    }
}

/// The keys of [`Options::set`], each with one line on what it sets.
pub const SOLVER_KEYS: &[(&str, &str)] = &[
    ("h0", "initial step (s); default: automatic (Hairer-Wanner's HINIT)"),
    ("h_max", "largest step (s); default: unlimited"),
    ("max_steps", "limit on attempted steps per integration; default 500000"),
    ("bdf.max_order", "bdf: highest order, 1..5; default 5"),
    ("bdf.suppress_algebraic", "bdf: leave algebraic components out of the error test (true/false)"),
];

/// Checks an integration interval: finite, and `t_end` strictly after `t0`.
///
/// # Errors
/// [`SolverError::InvalidOption`].
pub fn validate_interval(t0: f64, t_end: f64) -> Result<()> {
    if !(t0.is_finite() && t_end.is_finite()) {
        return Err(SolverError::InvalidOption(format!("times must be finite (t0 = {t0}, t_end = {t_end})")));
    }
    if t_end <= t0 {
        return Err(SolverError::InvalidOption(format!("t_end = {t_end} must be after t0 = {t0}")));
    }
    Ok(())
}
