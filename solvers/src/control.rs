//! Step-size control: a PI controller (Gustafsson 1991; Hairer, Nørsett & Wanner I,
//! II.4 and Söderlind 2002) with a target error level, bounded growth and shrinkage.

/// PI step-size controller acting on WRMS error norms.
///
/// For an error norm `err` of a method whose error estimate is `O(h^k)`, the
/// accepted-step factor is `(τ/err)^(beta1/k) · (err_prev/τ)^(beta2/k)`, clamped to
/// `[fac_min, fac_max]`, with the target `τ = safety^k` — the error level at which the
/// elementary controller `safety · err^(-1/k)` keeps `h` constant. Writing the PI law
/// around the target (Söderlind's form) rather than multiplying it by `safety` matters:
/// `safety · err^(-beta1/k) · err^(beta2/k) = 1` would settle at `safety^(k/(beta1-beta2))`,
/// about 0.25 for `k = 4`, and waste a quarter of the steps. After a rejection the next
/// step may not grow.
#[derive(Debug, Clone)]
pub struct PiController {
    /// Safety factor (< 1).
    pub safety: f64,
    /// Smallest factor per step.
    pub fac_min: f64,
    /// Largest factor per step.
    pub fac_max: f64,
    /// Integral gain (times k).
    pub beta1: f64,
    /// Proportional gain (times k).
    pub beta2: f64,
    err_prev: f64,
    rejected_last: bool,
    /// `(safety, k, safety^k)` of the last call: the target is the same for
    /// every step of a method, so its `powf` (a library call of ~150
    /// instructions) is made once, not per step.
    target_cache: (f64, f64, f64),
}

impl Default for PiController {
    fn default() -> Self {
        Self {
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 6.0,
            beta1: 0.7,
            beta2: 0.4,
            err_prev: 1.0,
            rejected_last: false,
            target_cache: (f64::NAN, f64::NAN, f64::NAN),
        }
    }
}

impl PiController {
    /// Factor for the next step after accepting one with error norm `err`;
    /// `k` is the exponent of the error estimate (embedded order + 1).
    pub fn accept(&mut self, err: f64, k: f64) -> f64 {
        let err = err.max(1e-10);
        let target = self.target(k);
        let mut fac = (target / err).powf(self.beta1 / k) * (self.err_prev / target).powf(self.beta2 / k);
        fac = fac.clamp(self.fac_min, self.fac_max);
        if self.rejected_last {
            fac = fac.min(1.0);
        }
        self.err_prev = err.max(1e-4);
        self.rejected_last = false;
        fac
    }

    /// Factor for retrying a rejected step with error norm `err` (NaN or inf
    /// gives the smallest factor).
    pub fn reject(&mut self, err: f64, k: f64) -> f64 {
        self.rejected_last = true;
        if !err.is_finite() {
            return self.fac_min;
        }
        (self.safety * err.powf(-1.0 / k)).clamp(self.fac_min, 1.0)
    }

    /// The target error level `safety^k`.
    fn target(&mut self, k: f64) -> f64 {
        let (safety, kc, target) = self.target_cache;
        if safety == self.safety && kc == k {
            return target;
        }
        let target = self.safety.powf(k);
        self.target_cache = (self.safety, k, target);
        target
    }

    /// Forgets the history (after a discontinuity).
    pub fn reset(&mut self) {
        self.err_prev = 1.0;
        self.rejected_last = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_are_bounded_and_monotone_in_error() {
        let mut c = PiController::default();
        let small = c.accept(1e-12, 5.0);
        c.reset();
        let mid = c.accept(0.1, 5.0);
        c.reset();
        assert!(small <= c.fac_max && small >= mid && mid > 1.0);
        let r = c.reject(100.0, 5.0);
        assert!(r >= c.fac_min && r < 1.0);
        // After a rejection the step may not grow.
        assert!(c.accept(1e-6, 5.0) <= 1.0);
        assert_eq!(c.reject(f64::NAN, 5.0), c.fac_min);
    }

    #[test]
    fn constant_error_at_the_target_keeps_the_step() {
        // Fixed point of the PI law: err = err_prev = safety^k gives factor 1.
        let mut c = PiController::default();
        let target = c.safety.powf(4.0);
        c.accept(target, 4.0);
        assert!((c.accept(target, 4.0) - 1.0).abs() < 1e-12);
    }
}
