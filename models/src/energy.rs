//! The energy account of a run: work put in, energy dissipated, change of the
//! stored energy, and the residual of the balance between them.
//!
//! A model with an account ([`EnergyAccount`]) gives its stored energy and, in its
//! current mode, the power put in and the power dissipated, such that
//! `dE/dt = input - dissipated` holds pointwise along every solution (tested per
//! model and mode). Over a run the two powers are integrated by the run observer
//! (`crate::observe`) with 5-point Gauss–Legendre quadrature on every step, from
//! the dense output of the mode in force (`stickslip_solvers::monitor`).
//!
//! Why quadrature of the dense output and not augmented states (`W' = input`,
//! `D' = dissipated` appended to the system): augmented states would enter the
//! error test and the Newton iterations, so the run would no longer be the run
//! without the account (other steps, other switch times), the Jacobian of every
//! model would grow, and two components that grow without bound would distort the
//! WRMS norm. Quadrature leaves the run untouched; on a step the integrand is as
//! smooth as the solution (modes are constant between switches, which cut steps),
//! and the rule is exact for the quadratic terms of a degree-4 dense output, so the
//! error of the account is that of the dense output: the run's tolerance. The
//! residual measures it (`validation/tests/energy.rs` records it at several rtol).

use serde::Serialize;

/// Power terms at one point \[W\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Power {
    /// Power put into the system from outside (a drive).
    pub input: f64,
    /// Power dissipated (dampers, friction, cutting), `>= 0` for passive elements.
    pub dissipated: f64,
}

/// What a model with an energy account provides.
pub trait EnergyAccount {
    /// Stored energy \[J\]: kinetic energy of every mass and the energy of every spring.
    fn stored(&self, t: f64, y: &[f64]) -> f64;
    /// Power put in and dissipated in the current mode at `(t, y)`, such that
    /// `d/dt stored = input - dissipated` along solutions.
    fn power(&self, t: f64, y: &[f64]) -> Power;
}

/// The energy account of a run \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Energy {
    /// Work put in, `∫ input dt`.
    pub work_in: f64,
    /// Energy dissipated, `∫ dissipated dt`.
    pub dissipated: f64,
    /// `E(t_end) - E(t0)`.
    pub stored_change: f64,
    /// `stored_change - (work_in - dissipated)`: zero for an exact solution; for a
    /// numerical one of the order of the tolerance times the energy turned over.
    pub residual: f64,
}

impl Energy {
    /// The account from the integrated powers and the stored energy at both ends.
    #[must_use]
    pub fn new(work_in: f64, dissipated: f64, stored_start: f64, stored_end: f64) -> Self {
        let stored_change = stored_end - stored_start;
        Self { work_in, dissipated, stored_change, residual: stored_change - (work_in - dissipated) }
    }

    /// Energy turned over, `|work_in| + |dissipated|`: the scale of the residual.
    #[must_use]
    pub fn turnover(&self) -> f64 {
        self.work_in.abs() + self.dissipated.abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residual_is_the_imbalance() {
        // 10 J in, 7 J dissipated: the stored energy must rise by 3 J.
        let e = Energy::new(10.0, 7.0, 1.0, 4.0);
        assert_eq!((e.stored_change, e.residual, e.turnover()), (3.0, 0.0, 17.0));
        assert_eq!(Energy::new(10.0, 7.0, 1.0, 4.5).residual, 0.5);
    }
}
