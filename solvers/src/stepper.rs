//! The one trait every method implements. Drivers, events and the hybrid layer
//! are written against it once, so they work with every method.

use crate::error::Result;
use crate::problem::OdeProblem;
use crate::stats::Stats;

/// A one-step-at-a-time integrator for `M y' = f(t, y)`, integrating forwards in time.
///
/// After construction at `(t0, y0)`, each [`step`](Stepper::step) takes one
/// accepted step (retrying internally after rejections). [`interpolate`](Stepper::interpolate)
/// evaluates the dense output of the last accepted step. After a discontinuity
/// (an event, a mode switch, a change made through [`problem_mut`](Stepper::problem_mut)),
/// [`reinit`](Stepper::reinit) restarts the method at a new point; methods with
/// history (BDF) restart at order one.
pub trait Stepper {
    /// The problem type integrated.
    type Problem: OdeProblem;

    /// The registered name of the method (`"rodas5p"`, ...).
    fn method_name(&self) -> &'static str;

    /// Classical order of the method.
    fn order(&self) -> usize;

    /// The problem.
    fn problem(&self) -> &Self::Problem;

    /// The problem, mutably (for hybrid systems that switch modes). Call
    /// [`reinit`](Stepper::reinit) after changing it.
    fn problem_mut(&mut self) -> &mut Self::Problem;

    /// Current time (end of the last accepted step).
    fn t(&self) -> f64;

    /// Current state.
    fn y(&self) -> &[f64];

    /// Start of the last accepted step (equals `t()` before the first step).
    fn t_prev(&self) -> f64;

    /// Step size the next step will try.
    fn h_next(&self) -> f64;

    /// Takes one accepted step.
    ///
    /// # Errors
    /// A [`SolverError`](crate::SolverError) carrying the time reached.
    fn step(&mut self) -> Result<()>;

    /// Steps will not pass `t_stop`, and the step that reaches it ends on it exactly.
    /// `None` removes the limit.
    fn set_stop_time(&mut self, t_stop: Option<f64>);

    /// Whether [`interpolate`](Stepper::interpolate) is available.
    fn has_dense_output(&self) -> bool {
        true
    }

    /// Order of the dense output (0 when there is none).
    fn dense_order(&self) -> usize;

    /// The dense output of the last accepted step at `t ∈ [t_prev, t]`.
    ///
    /// # Errors
    /// [`SolverError::OutsideStep`](crate::SolverError::OutsideStep) for `t`
    /// outside the last step; [`SolverError::NoDenseOutput`](crate::SolverError::NoDenseOutput)
    /// for methods without one.
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()>;

    /// Restarts at `(t, y)`, forgetting the history and the last step.
    ///
    /// # Errors
    /// [`SolverError::InvalidProblem`](crate::SolverError::InvalidProblem) when `y` has
    /// the wrong length or is not finite.
    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()>;

    /// Work counters since construction (not reset by `reinit`).
    fn stats(&self) -> &Stats;
}

impl<S: Stepper + ?Sized> Stepper for Box<S> {
    type Problem = S::Problem;
    fn method_name(&self) -> &'static str {
        (**self).method_name()
    }
    fn order(&self) -> usize {
        (**self).order()
    }
    fn problem(&self) -> &Self::Problem {
        (**self).problem()
    }
    fn problem_mut(&mut self) -> &mut Self::Problem {
        (**self).problem_mut()
    }
    fn t(&self) -> f64 {
        (**self).t()
    }
    fn y(&self) -> &[f64] {
        (**self).y()
    }
    fn t_prev(&self) -> f64 {
        (**self).t_prev()
    }
    fn h_next(&self) -> f64 {
        (**self).h_next()
    }
    fn step(&mut self) -> Result<()> {
        (**self).step()
    }
    fn set_stop_time(&mut self, t_stop: Option<f64>) {
        (**self).set_stop_time(t_stop);
    }
    fn has_dense_output(&self) -> bool {
        (**self).has_dense_output()
    }
    fn dense_order(&self) -> usize {
        (**self).dense_order()
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()> {
        (**self).interpolate(t, out)
    }
    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<()> {
        (**self).reinit(t, y)
    }
    fn stats(&self) -> &Stats {
        (**self).stats()
    }
}

/// Checks a state handed to a constructor or to `reinit`.
pub(crate) fn check_state(n: usize, t: f64, y: &[f64]) -> Result<()> {
    use crate::SolverError;
    if y.len() != n {
        return Err(SolverError::InvalidProblem(format!("state has {} components, the problem has {n}", y.len())));
    }
    if !t.is_finite() || !all_finite(y) {
        return Err(SolverError::InvalidProblem(format!("initial time or state is not finite at t = {t}")));
    }
    Ok(())
}

/// Checks a dense-output request: `t` within the last step `[lo, hi]` up to a few
/// rounding errors, and an output buffer of `n` components.
pub(crate) fn check_dense_request(t: f64, lo: f64, hi: f64, out_len: usize, n: usize) -> crate::Result<()> {
    let slack = 8.0 * f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300);
    if t < lo - slack || t > hi + slack || out_len != n {
        return Err(crate::SolverError::OutsideStep { t, t_lo: lo, t_hi: hi });
    }
    Ok(())
}

/// The interval length the automatic initial step may use: up to the stop time if
/// one is set ahead of `t0`, otherwise unbounded.
pub(crate) fn span_to_stop(t0: f64, t_stop: Option<f64>) -> f64 {
    match t_stop {
        Some(ts) if ts > t0 => ts - t0,
        _ => f64::INFINITY,
    }
}

/// The step to attempt next from `t`: the proposal capped by `h_max` and clamped to
/// the stop time (`true` when it lands on it), after checking the attempt limit and
/// that the step is still resolvable in floating point.
pub(crate) fn next_step(
    t: f64,
    h_proposed: f64,
    h_max: f64,
    t_stop: Option<f64>,
    attempts: usize,
    max_steps: usize,
    fixed: bool,
) -> crate::Result<(f64, bool)> {
    use crate::SolverError;
    if attempts >= max_steps {
        return Err(SolverError::TooManySteps { t, max_steps });
    }
    let (h, hits_stop) = clamp_to_stop(t, h_proposed.min(h_max), t_stop, fixed);
    if h.is_nan() || h <= 16.0 * f64::EPSILON * t.abs().max(1e-300) {
        if h <= 0.0 && t_stop.is_some_and(|ts| t >= ts) {
            return Err(SolverError::InvalidOption(format!("already at the stop time t = {t}")));
        }
        return Err(SolverError::StepSizeUnderflow { t, h });
    }
    Ok((h, hits_stop))
}

/// The step to try from `t` with proposed `h` so as not to pass `t_stop`: when the
/// remaining distance is at most `h` up to rounding, step exactly to `t_stop`
/// (returns `true` then). Adaptive runs also avoid leaving a sliver shorter than a
/// tenth of a step by halving the remainder; fixed-step runs never do.
fn clamp_to_stop(t: f64, h: f64, t_stop: Option<f64>, fixed: bool) -> (f64, bool) {
    match t_stop {
        Some(ts) if ts - t <= h + 16.0 * f64::EPSILON * ts.abs().max(1.0) => (ts - t, true),
        Some(ts) if !fixed && t + 1.1 * h > ts => (0.5 * (ts - t), false),
        _ => (h, false),
    }
}

/// The [`Stepper`] methods that only read or set a field, for steppers that keep
/// their problem, times, stop time and statistics in fields named `problem`,
/// `t`, `t_prev`, `t_stop` and `stats`; `h_next = field` names the field of the
/// proposed next step.
macro_rules! field_accessors {
    (h_next = $h:ident) => {
        fn problem(&self) -> &Self::Problem {
            &self.problem
        }

        fn problem_mut(&mut self) -> &mut Self::Problem {
            &mut self.problem
        }

        fn t(&self) -> f64 {
            self.t
        }

        fn t_prev(&self) -> f64 {
            self.t_prev
        }

        fn h_next(&self) -> f64 {
            self.$h
        }

        fn set_stop_time(&mut self, t_stop: Option<f64>) {
            self.t_stop = t_stop;
        }

        fn stats(&self) -> &$crate::stats::Stats {
            &self.stats
        }
    };
}
pub(crate) use field_accessors;

/// Whether every entry is finite. Without an early exit, as one AND-reduction
/// of the per-entry tests: branch-free and free of a floating-point dependency
/// chain, so it costs less than `any(!is_finite)` on the short vectors checked
/// after every stage.
#[must_use]
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::all_finite;

    /// Agrees with the definition (`all(is_finite)`) on the edge cases: the
    /// largest and smallest doubles do not count as non-finite, any NaN or
    /// infinity anywhere does, and the empty vector is finite.
    #[test]
    fn all_finite_matches_its_definition() {
        let cases: [&[f64]; 8] = [
            &[],
            &[0.0, -0.0, 1.0],
            &[f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 5e-324],
            &[1.0, f64::NAN],
            &[f64::INFINITY, 1.0],
            &[-1.0, f64::NEG_INFINITY],
            &[f64::INFINITY, f64::NEG_INFINITY],
            &[f64::MAX, f64::MAX, f64::MAX],
        ];
        for v in cases {
            assert_eq!(all_finite(v), v.iter().all(|x| x.is_finite()), "{v:?}");
        }
    }
}
