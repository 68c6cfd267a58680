//! Retrying a rejected step so that it ends just past the switch it crosses
//! ([`OdeProblem::crossing_in_step`]): the switch then falls inside an accepted step,
//! where the event locator finds it, instead of being approached by rejections whose
//! error falls only like `h²`.

use crate::events::GuardScratch;
use crate::problem::OdeProblem;
use crate::stats::Stats;

/// How far past the estimated crossing the retry ends, as a fraction of the way to
/// it: the part of the step beyond a kink costs an error of order `(that part)²`,
/// and a retry that ends short of the kink is accepted and leaves it at the start of
/// the next step, where it costs one more cut.
const PAST: f64 = 1.0 / 64.0;

/// The shortest retry, as a fraction of the rejected step (a crossing just after the
/// start: the kink's share of the error is then `FLOOR²` of what it was).
const FLOOR: f64 = 1.0 / 256.0;

/// The longest retry, as a fraction of the rejected step (a retry must be shorter).
const CEILING: f64 = 0.9;

/// The retry rule of one integrator, with the scratch the guards are evaluated into.
#[derive(Debug, Default, Clone)]
pub(crate) struct CrossingRetry {
    scratch: GuardScratch,
    /// The last retry was cut at a crossing: a second rejection in a row is then not
    /// explained by the crossing alone, and the controller's step is taken if it is
    /// shorter.
    cut: bool,
}

impl CrossingRetry {
    /// The step to retry after rejecting the step `h` from `(t, y)` that ended at
    /// `y_try` with error norm `err`, for which the controller proposes
    /// `h_controller`; the guard evaluations it takes are counted in `stats`. A
    /// non-finite `err` says nothing about where a guard is: the controller's step.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn retry<P: OdeProblem + ?Sized>(
        &mut self,
        problem: &P,
        t: f64,
        y: &[f64],
        h: f64,
        y_try: &[f64],
        err: f64,
        h_controller: f64,
        stats: &mut Stats,
    ) -> f64 {
        if !err.is_finite() {
            return h_controller;
        }
        let before = self.scratch.evaluations();
        let crossing = problem.crossing_in_step(t, y, t + h, y_try, &mut self.scratch);
        stats.guard_evals += self.scratch.evaluations() - before;
        let Some(tc) = crossing else {
            self.cut = false;
            return h_controller;
        };
        let to = ((tc - t) * (1.0 + PAST)).clamp(FLOOR * h, CEILING * h);
        if std::mem::replace(&mut self.cut, true) {
            h_controller.min(to)
        } else {
            to
        }
    }

    /// Forgets the last retry (after an accepted step or a restart).
    pub(crate) fn reset(&mut self) {
        self.cut = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = 0` with one declared crossing at `tc` (or none), whatever the step.
    struct Crossing(Option<f64>);
    impl OdeProblem for Crossing {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _: f64, _: &[f64], dy: &mut [f64]) {
            dy[0] = 0.0;
        }
        fn crossing_in_step(
            &self,
            t0: f64,
            _: &[f64],
            t1: f64,
            _: &[f64],
            _: &mut crate::events::GuardScratch,
        ) -> Option<f64> {
            self.0.filter(|&t| t > t0 && t < t1)
        }
    }

    #[test]
    fn a_rejected_step_is_retried_just_past_its_crossing() {
        let mut r = CrossingRetry::default();
        let y = [0.0];
        // No crossing: the controller's step.
        assert_eq!(r.retry(&Crossing(None), 0.0, &y, 1.0, &y, 2.0, 0.3, &mut Stats::default()), 0.3);
        // A crossing at 0.5: just past it (1/64 of the way beyond), longer than the
        // controller's 0.3 ...
        assert_eq!(
            r.retry(&Crossing(Some(0.5)), 0.0, &y, 1.0, &y, 2.0, 0.3, &mut Stats::default()),
            0.5 * (1.0 + PAST)
        );
        // ... but a second rejection in a row takes the controller's step if shorter.
        assert_eq!(
            r.retry(&Crossing(Some(0.5)), 0.0, &y, 0.5 * (1.0 + PAST), &y, 2.0, 0.2, &mut Stats::default()),
            0.2
        );
        r.reset();
        // Bounded: at least FLOOR and at most CEILING of the rejected step.
        assert_eq!(r.retry(&Crossing(Some(1e-9)), 0.0, &y, 1.0, &y, 2.0, 0.3, &mut Stats::default()), FLOOR);
        r.reset();
        assert_eq!(r.retry(&Crossing(Some(0.999)), 0.0, &y, 1.0, &y, 2.0, 0.3, &mut Stats::default()), CEILING);
        // A non-finite error norm: the controller's step, the crossing not asked.
        r.reset();
        assert_eq!(r.retry(&Crossing(Some(0.5)), 0.0, &y, 1.0, &y, f64::NAN, 0.3, &mut Stats::default()), 0.3);
    }
}
