//! Work counters, one set for every method so that work-precision tables line up
//! (the counter names follow CVODE's).

/// What a solver did. Finite-difference Jacobians count their right-hand-side
/// calls in `rhs_evals` as well as one `jac_evals`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts, for any reason: error-test failures, Newton
    /// failures, singular or non-finite iteration results.
    pub rejected: usize,
    /// Error-test failures (CVODE's `netf`): attempts whose local error estimate
    /// exceeded the tolerance.
    pub error_test_failures: usize,
    /// Right-hand-side evaluations, including those of finite differences.
    pub rhs_evals: usize,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jac_evals: usize,
    /// LU decompositions of an iteration matrix.
    pub lu_decomps: usize,
    /// Linear solves with a factorised matrix (one per right-hand side).
    pub linear_solves: usize,
    /// Newton iterations (implicit methods only).
    pub newton_iters: usize,
    /// Newton convergence failures (implicit methods only; CVODE's `ncfn`).
    pub newton_failures: usize,
    /// Evaluations of the guard set made by the method itself: a rejected step that
    /// asks the problem for a crossing (`OdeProblem::crossing_in_step`) evaluates
    /// the guards at both its ends. The event locator's own evaluations are counted
    /// by the drivers, which add these (`HybridRun::event_evals`).
    pub guard_evals: usize,
}

impl Stats {
    /// Adds another set of counters to this one (used when a hybrid driver
    /// restarts integrators across modes).
    pub fn accumulate(&mut self, other: &Stats) {
        self.steps += other.steps;
        self.rejected += other.rejected;
        self.rhs_evals += other.rhs_evals;
        self.jac_evals += other.jac_evals;
        self.lu_decomps += other.lu_decomps;
        self.linear_solves += other.linear_solves;
        self.newton_iters += other.newton_iters;
        self.newton_failures += other.newton_failures;
        self.error_test_failures += other.error_test_failures;
        self.guard_evals += other.guard_evals;
    }
}
