//! Typed errors. Every failure of a solver carries the time it had reached, so a
//! caller can report where an integration stopped (as CVODE's return flags do).

use thiserror::Error;

/// Why a problem, an option set or an integration was refused or stopped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SolverError {
    /// An option or argument is out of range (rtol <= 0, t_end before t0, ...).
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The problem is not usable with this method (wrong dimension, a mass matrix the method cannot take, ...).
    #[error("invalid problem: {0}")]
    InvalidProblem(String),
    /// The method name is not registered.
    #[error("unknown method '{name}' (known: {known})")]
    UnknownMethod {
        /// The name that was asked for.
        name: String,
        /// Comma-separated list of registered names.
        known: String,
    },
    /// The step size fell below what floating point can resolve at `t`.
    #[error("step size underflow at t = {t:e} (h = {h:e})")]
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The local error test kept failing in one step (CVODE's `CV_ERR_FAILURE`): the
    /// step was cut `failures` times, down to `h`, without meeting the tolerance
    /// (bdf when the cuts reach underflow; the diffsol adapters at diffsol's
    /// `max_error_test_failures`).
    #[error("error test failed {failures} times in one step at t = {t:e} (h = {h:e})")]
    ErrorTestFailures {
        /// Time reached.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// Error-test failures in the step.
        failures: usize,
    },
    /// Steps kept leaving a component the problem declares non-negative
    /// ([`crate::OdeProblem::nonnegative_components`]) negative beyond its
    /// tolerance, and were cut down to `h` (CVODE's `CV_CONSTR_FAIL`).
    #[error("a non-negative component went negative in {failures} tries of one step at t = {t:e} (h = {h:e})")]
    ConstraintFailures {
        /// Time reached.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// Constraint failures in the step.
        failures: usize,
    },
    /// `max_steps` accepted-or-rejected steps were taken before reaching the end.
    #[error("too many steps ({max_steps}) at t = {t:e}")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit that was hit.
        max_steps: usize,
    },
    /// The iteration matrix could not be factorised (zero or non-finite pivot) and
    /// shrinking the step did not help.
    #[error("singular iteration matrix at t = {t:e}")]
    SingularMatrix {
        /// Time reached.
        t: f64,
    },
    /// Newton's iteration failed to converge repeatedly.
    #[error("Newton iteration diverged at t = {t:e}")]
    NewtonDivergence {
        /// Time reached.
        t: f64,
    },
    /// An external solver (the diffsol adapters) failed for a reason with no typed
    /// counterpart here: an unexpected error of its own, or a panic caught at the
    /// adapter's boundary (the stepper then refuses to step until it is restarted).
    #[error("{solver} failed at t = {t:e}: {message}")]
    External {
        /// Time reached.
        t: f64,
        /// Which solver.
        solver: &'static str,
        /// Its message.
        message: String,
    },
    /// The right-hand side or the state became NaN or infinite.
    #[error("non-finite state or right-hand side at t = {t:e}")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
    /// An explicit method found the problem stiff: its step was held at the stability
    /// boundary on the negative real axis by the estimated `h|λ|` on 15 tests in a
    /// row (Hairer's DOPRI5 test); a stiff method should be used instead.
    #[error("problem is stiff for an explicit method at t = {t:e} (h = {h:e}, h|lambda| ~ {h_lambda:.3} against its stability boundary {boundary:.3}); use a stiff method such as rodas5p, radau5 or bdf")]
    Stiff {
        /// Time reached.
        t: f64,
        /// The step size at the last positive test.
        h: f64,
        /// The estimated `h|λ|` of the last positive test.
        h_lambda: f64,
        /// The method's stability boundary on the negative real axis.
        boundary: f64,
    },
    /// An interpolation was asked for outside the last step.
    #[error("interpolation at t = {t:e} outside the last step [{t_lo:e}, {t_hi:e}]")]
    OutsideStep {
        /// Requested time.
        t: f64,
        /// Start of the last step.
        t_lo: f64,
        /// End of the last step.
        t_hi: f64,
    },
    /// The method has no dense output, but the caller needs one (events, hybrid switching).
    #[error("method '{0}' has no dense output")]
    NoDenseOutput(&'static str),
    /// Too many events in too short a time (Zeno behaviour).
    #[error("Zeno guard: {count} events within {window:e} s at t = {t:e}")]
    Zeno {
        /// Time reached.
        t: f64,
        /// Events counted in the window.
        count: usize,
        /// Length of the window.
        window: f64,
    },
    /// A switch was met tangentially (the guard's rate of change along the flow
    /// vanished), so the switching time does not depend smoothly on the initial
    /// state and no saltation matrix exists: a grazing contact.
    #[error("switch at t = {t:e} is tangential (guard rate {rate:e}): the flow is not differentiable there (grazing)")]
    Tangential {
        /// Time of the switch.
        t: f64,
        /// The guard's rate of change along the flow, relative to its gradient.
        rate: f64,
    },
    /// The systems shifted in the parameter of a sensitivity took another mode
    /// than the system itself at a switch or at the start: the parameter sits on a
    /// mode boundary there, where the flow is not differentiable in it.
    #[error("at t = {t:e} the parameter-shifted systems take another mode: the flow is not differentiable in the parameter there")]
    ParameterAtModeBoundary {
        /// Time of the switch (or the start).
        t: f64,
    },
    /// A flow to a Poincaré section did not reach it before the time limit.
    #[error("the section was not reached by t = {t:e}")]
    SectionNotReached {
        /// Time reached.
        t: f64,
    },
}

impl SolverError {
    /// The time the integration had reached when it failed, if the error came from stepping.
    #[must_use]
    pub fn time_reached(&self) -> Option<f64> {
        match *self {
            Self::StepSizeUnderflow { t, .. }
            | Self::ErrorTestFailures { t, .. }
            | Self::ConstraintFailures { t, .. }
            | Self::TooManySteps { t, .. }
            | Self::SingularMatrix { t }
            | Self::NewtonDivergence { t }
            | Self::External { t, .. }
            | Self::NonFinite { t }
            | Self::Zeno { t, .. }
            | Self::Tangential { t, .. }
            | Self::ParameterAtModeBoundary { t }
            | Self::SectionNotReached { t }
            | Self::Stiff { t, .. } => Some(t),
            _ => None,
        }
    }
}

/// Result alias used throughout the crate.
pub type Result<T, E = SolverError> = std::result::Result<T, E>;
