//! Tolerances and limits, validated once when a solver is built.

use crate::error::{Result, SolverError};
use crate::methods::bdf::BdfOptions;
use crate::methods::erk::ErkOptions;

/// Smallest relative tolerance: about 4.5 units of roundoff; tighter requests
/// cannot be met in double precision.
pub const MIN_RTOL: f64 = 1e-15;

/// Largest relative tolerance under error control. A tolerance asks for a number
/// of correct digits, and 0.1 asks for one; a larger rtol asks for none, and lets
/// the error test accept steps whose error is comparable to the solution itself
/// (at rtol >= 1 any sign), which is how `--rtol 5` returned negative ROBER
/// concentrations with exit 0. Even at 0.1 the results are rough (measured on
/// ROBER, HIRES and VDPOL with rodas4, rodas5p, ros3p, radau5 and bdf: 5 of 15
/// runs end with fewer than 0.5 correct digits, 7 of 15 at 0.2), so nothing
/// looser is worth offering. The loosest tolerance the studies use is 1e-2.
pub const MAX_RTOL: f64 = 0.1;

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
    /// Relative tolerance, in `[MIN_RTOL, MAX_RTOL]` under error control.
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
    /// Options of the explicit Runge–Kutta methods (stiffness detection).
    pub erk: ErkOptions,
    /// Options of the diffsol adapters (their linear-algebra backend).
    pub diffsol: DiffsolOptions,
    /// How the implicit methods (Rosenbrock, `bdf`, `radau5`) store and factorise
    /// their iteration matrices; default: as the problem declares.
    pub linear_solver: LinearSolver,
}

/// The storage and LU of the implicit methods' iteration matrices
/// ([`crate::linalg::Storage::resolve`] says how each declaration converts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// As the problem's [`crate::JacobianStructure`] declares.
    #[default]
    Auto,
    /// Dense LU (faer's, or the direct small-matrix one).
    Dense,
    /// Band LU over the declared band, or over a declared pattern's bandwidth.
    Banded,
    /// Sparse LU (faer's) over the declared pattern, or over the declared band.
    Sparse,
}

impl LinearSolver {
    /// Every choice, in the order of their names.
    pub const ALL: [Self; 4] = [Self::Auto, Self::Dense, Self::Banded, Self::Sparse];

    /// The name used by the `linear_solver` option.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Dense => "dense",
            Self::Banded => "banded",
            Self::Sparse => "sparse",
        }
    }
}

/// Which of diffsol's linear-algebra backends the diffsol adapters and the native driver run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DiffsolBackend {
    /// `NalgebraMat`, `NalgebraVec`, `NalgebraLU`: diffsol's default, what its README and
    /// examples use (and 2-3 times faster than faer on our small problems, issue 12).
    #[default]
    Nalgebra,
    /// `FaerMat`, `FaerVec`, `FaerLU` (dense LU with full pivoting).
    Faer,
    /// `FaerSparseMat`, `FaerVec`, `FaerSparseLU`: diffsol's sparse backend, what its
    /// users take for large sparse problems; the matrices hold the problem's declared
    /// pattern (a band as a pattern).
    FaerSparse,
}

impl DiffsolBackend {
    /// The name used by `diffsol.backend`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Nalgebra => "nalgebra",
            Self::Faer => "faer",
            Self::FaerSparse => "faer-sparse",
        }
    }
}

/// Options of the diffsol adapters (ignored by the other methods).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DiffsolOptions {
    /// The linear-algebra backend; default nalgebra.
    pub backend: DiffsolBackend,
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
            erk: ErkOptions::default(),
            diffsol: DiffsolOptions::default(),
            linear_solver: LinearSolver::Auto,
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

    /// The iteration matrices' storage and LU.
    #[must_use]
    pub fn with_linear_solver(mut self, linear_solver: LinearSolver) -> Self {
        self.linear_solver = linear_solver;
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
            "bdf.suppress_algebraic" => self.bdf.suppress_algebraic = Some(flag()?),
            "bdf.ndf" => self.bdf.ndf = flag()?,
            "bdf.nonnegative" => self.bdf.nonnegative = flag()?,
            "bdf.eta_max_fx" => self.bdf.eta_max_fx = number()?,
            "bdf.newton_coef" => self.bdf.newton_coef = number()?,
            "erk.detect_stiffness" => self.erk.detect_stiffness = flag()?,
            "diffsol.backend" => {
                self.diffsol.backend = match value {
                    "nalgebra" => DiffsolBackend::Nalgebra,
                    "faer" => DiffsolBackend::Faer,
                    "faer-sparse" => DiffsolBackend::FaerSparse,
                    _ => {
                        return Err(SolverError::InvalidOption(format!(
                            "{key}: '{value}' is not one of nalgebra, faer, faer-sparse"
                        )))
                    }
                }
            }
            "linear_solver" => {
                self.linear_solver = LinearSolver::ALL.into_iter().find(|s| s.name() == value).ok_or_else(|| {
                    SolverError::InvalidOption(format!("{key}: '{value}' is not one of auto, dense, banded, sparse"))
                })?;
            }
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

    /// Checks every value for a problem of dimension `n`: the tolerance rules of
    /// [`check_rtol`](Options::check_rtol) and [`check_atol`](Options::check_atol)
    /// (the upper bound on `rtol` only with error control: fixed steps make no
    /// error test), and the step limits.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] naming the offending option.
    pub fn validate(&self, n: usize) -> Result<()> {
        let bad = |msg: String| Err(SolverError::InvalidOption(msg));
        if self.fixed_step.is_some() {
            if !(self.rtol.is_finite() && self.rtol > 0.0) {
                return bad(format!("rtol must be finite and > 0, got {}", self.rtol));
            }
        } else {
            Self::check_rtol(self.rtol)?;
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
        for &a in atols {
            Self::check_atol(a)?;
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

    /// [`validate`](Options::validate) for the initial state `y0` (its length is
    /// the dimension), and the rule that every error weight `1 / (atol_i + rtol
    /// |y0_i|)` is finite: a component that starts at zero needs `atol_i > 0`, or
    /// the first error norm divides by zero (CVODE refuses the same at
    /// `CVodeInit`: "some initial ewt component = 0.0 illegal").
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] naming the first such component.
    pub fn validate_for_state(&self, y0: &[f64]) -> Result<()> {
        let n = y0.len();
        self.validate(n)?;
        let atol = |i: usize| match &self.atol {
            Atol::Scalar(a) => *a,
            Atol::Vector(v) => v[i],
        };
        match (0..n).find(|&i| atol(i) + self.rtol * y0[i].abs() <= 0.0) {
            Some(i) => Err(SolverError::InvalidOption(format!(
                "atol = 0 for component {i}, which starts at 0: its error weight 1/(atol + rtol |y|) is infinite; \
                 give atol > 0"
            ))),
            None => Ok(()),
        }
    }

    /// The rule for `rtol` under error control: finite, at least `MIN_RTOL` and at
    /// most `MAX_RTOL`.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`].
    pub fn check_rtol(rtol: f64) -> Result<()> {
        if !(rtol.is_finite() && rtol > 0.0) {
            return Err(SolverError::InvalidOption(format!("rtol must be finite and > 0, got {rtol}")));
        }
        if rtol < MIN_RTOL {
            return Err(SolverError::InvalidOption(format!(
                "rtol = {rtol} is below what double precision can deliver (>= {MIN_RTOL:e})"
            )));
        }
        if rtol > MAX_RTOL {
            return Err(SolverError::InvalidOption(format!(
                "rtol = {rtol} asks for no correct digit; it must be <= {MAX_RTOL}"
            )));
        }
        Ok(())
    }

    /// The rule for one absolute tolerance: finite and >= 0 (zero is allowed for
    /// components that never vanish; see
    /// [`validate_for_state`](Options::validate_for_state)).
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`].
    pub fn check_atol(atol: f64) -> Result<()> {
        if atol.is_finite() && atol >= 0.0 {
            Ok(())
        } else {
            Err(SolverError::InvalidOption(format!("atol must be finite and >= 0, got {atol}")))
        }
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
    (
        "bdf.suppress_algebraic",
        "bdf: leave all algebraic components out of the error test (true) or none (false); default: as the model declares",
    ),
    ("bdf.ndf", "bdf: numerical differentiation formulas (Klopfenstein-Shampine kappa, as ode15s) instead of BDF; default false"),
    (
        "bdf.nonnegative",
        "bdf: keep the components the model declares non-negative (concentrations) from going negative (true) or ignore the declaration (false, as CVODE without constraints); default true",
    ),
    (
        "bdf.eta_max_fx",
        "bdf: keep the step after an accepted step unless it can grow by at least this ratio (>= 1; CVODE's eta_max_fx); default 1.5",
    ),
    (
        "bdf.newton_coef",
        "bdf: stop Newton when its distance to the corrector's solution is below this fraction of the error-test tolerance, in [1e-6, 1] (CVODE's nlscoef); default 0.1",
    ),
    ("erk.detect_stiffness", "dopri5, tsit5: stop with a 'problem is stiff' error when stiffness is detected; default true"),
    ("diffsol.backend", "diffsol-*: diffsol's linear-algebra backend, nalgebra, faer or faer-sparse; default nalgebra (diffsol's own default)"),
    (
        "linear_solver",
        "rosenbrock, bdf, radau5: iteration-matrix storage and LU, auto (as the model declares), dense, banded or sparse; default auto",
    ),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rtol_bounds() {
        // `--rtol 5` and `--rtol 1e3` ran (negative ROBER concentrations, or a
        // solver failure); 1e-2 is the loosest tolerance of the studies.
        for r in [5.0, 1e3, 1.0, 0.100_000_1, 0.0, -1e-6, f64::NAN, f64::INFINITY, 1e-16] {
            assert!(Options::new(r, 1e-8).validate(2).is_err(), "{r}");
        }
        for r in [0.1, 1e-2, 1e-6, 1e-15] {
            assert!(Options::new(r, 1e-8).validate(2).is_ok(), "{r}");
        }
        // Fixed steps make no error test: rtol only needs to be positive there.
        assert!(Options::new(1.0, 1.0).with_fixed_step(0.1).validate(2).is_ok());
        assert!(Options::new(0.0, 1.0).with_fixed_step(0.1).validate(2).is_err());
    }

    #[test]
    fn zero_atol_on_a_zero_start_is_refused_with_its_component() {
        // The grinder starts at rest (every component zero): atol = 0 made the
        // first error norm 0/0, reported as "non-finite state at t = 0".
        let e = Options::new(1e-6, 0.0).validate_for_state(&[1.0, 0.0, 2.0]).unwrap_err();
        assert!(e.to_string().contains("component 1"), "{e}");
        assert!(Options::new(1e-6, 0.0).validate_for_state(&[1.0, -3.0]).is_ok());
        let v = Options::new(1e-6, 1e-8).with_atol_vector(vec![1e-8, 0.0]);
        assert!(v.validate_for_state(&[0.0, 0.0]).is_err());
        assert!(v.validate_for_state(&[0.0, 1.0]).is_ok());
        assert!(v.validate_for_state(&[0.0]).is_err(), "length mismatch");
        assert!(Options::new(1e-6, -1.0).validate_for_state(&[1.0]).is_err());
    }

    /// `bdf.eta_max_fx` reaches the BDF options and is held to CVODE's range (a
    /// ratio below 1 would keep a step that the error estimate says must shrink).
    #[test]
    fn bdf_fixed_step_bound() {
        let mut o = Options::new(1e-6, 1e-8);
        assert_eq!(o.bdf.eta_max_fx, 1.5, "CVODE's default");
        o.set("bdf.eta_max_fx", "1").unwrap();
        assert_eq!(o.bdf.eta_max_fx, 1.0);
        assert!(o.validate(2).is_ok());
        for bad in ["0.99", "NaN", "inf", "-1"] {
            let mut o = Options::new(1e-6, 1e-8);
            o.set("bdf.eta_max_fx", bad).unwrap();
            assert!(o.validate(2).is_err(), "{bad}");
        }
    }

    /// `bdf.newton_coef` reaches the BDF options, CVODE's default 0.1, held to
    /// `[1e-6, 1]` (far below, the corrector would have to converge past rounding;
    /// above 1 it accepts an iterate farther from the corrector's solution than the
    /// error test's whole tolerance).
    #[test]
    fn bdf_newton_coefficient() {
        let mut o = Options::new(1e-6, 1e-8);
        assert_eq!(o.bdf.newton_coef, 0.1, "CVODE's default");
        o.set("bdf.newton_coef", "0.01").unwrap();
        assert_eq!(o.bdf.newton_coef, 0.01);
        assert!(o.validate(2).is_ok());
        for bad in ["0", "1e-7", "1.5", "NaN", "inf", "-0.1"] {
            let mut o = Options::new(1e-6, 1e-8);
            o.set("bdf.newton_coef", bad).unwrap();
            assert!(o.validate(2).is_err(), "{bad}");
        }
    }
}
