//! The discrete modes shared by every model, and what a stick–slip run reports.
//!
//! Every model of the catalog is a [`HybridSystem`] with [`ContactMode`] modes; a
//! smooth problem is one with a single mode and no guards ([`Smooth`]), so one driver
//! (`stickslip_solvers::run_hybrid`) runs them all.

use stickslip_solvers::{
    DenseMatrix, EventSet, HybridSystem, MassMatrix, ModeSwitch, OdeProblem, Result as SolverResult, Transition,
};

/// Mode of a frictional contact (or `Smooth` for models without one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ContactMode {
    /// No discrete state: a smooth model.
    Smooth,
    /// Sliding with positive velocity, friction on its sliding curve.
    SlipPlus,
    /// Sliding with negative velocity, friction on its sliding curve.
    SlipMinus,
    /// Sliding with positive velocity, friction held at its value at the last
    /// velocity maximum (the paper's eq. 4 while decelerating).
    SlipPlusHeld,
    /// Mirror image of [`ContactMode::SlipPlusHeld`].
    SlipMinusHeld,
    /// Sliding with positive velocity on the zero-acceleration plateau where the held
    /// branch meets the curve (Filippov sliding mode of the memory law).
    PlateauPlus,
    /// Mirror image of [`ContactMode::PlateauPlus`].
    PlateauMinus,
    /// Stuck: sliding velocity exactly zero.
    Stick,
}

impl ContactMode {
    /// The name used in outputs (`"stick"`, `"slip+"`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ContactMode::Smooth => "smooth",
            ContactMode::SlipPlus => "slip+",
            ContactMode::SlipMinus => "slip-",
            ContactMode::SlipPlusHeld => "slip+held",
            ContactMode::SlipMinusHeld => "slip-held",
            ContactMode::PlateauPlus => "slip+plateau",
            ContactMode::PlateauMinus => "slip-plateau",
            ContactMode::Stick => "stick",
        }
    }

    /// The kind of a switch for outputs: `"stick"` when sticking starts, `"slip"` when
    /// it ends, `"mode"` for switches between sliding modes (or restarts in one mode).
    #[must_use]
    pub fn switch_kind(from: ContactMode, to: ContactMode) -> &'static str {
        match (from == ContactMode::Stick, to == ContactMode::Stick) {
            (false, true) => "stick",
            (true, false) => "slip",
            _ => "mode",
        }
    }
}

/// A smooth problem seen as a one-mode hybrid system without guards.
#[derive(Debug, Clone)]
pub struct Smooth<P>(pub P);

impl<P: OdeProblem> OdeProblem for Smooth<P> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.0.rhs(t, y, dy);
    }
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.0.jacobian(t, y, jac)
    }
    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        self.0.time_derivative(t, y, out)
    }
    fn is_autonomous(&self) -> bool {
        self.0.is_autonomous()
    }
    fn mass(&self) -> MassMatrix<'_> {
        self.0.mass()
    }
    fn algebraic_components(&self) -> Vec<bool> {
        self.0.algebraic_components()
    }
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        self.0.suppressed_algebraic_components()
    }
}

impl<P> EventSet for Smooth<P> {
    fn event_count(&self) -> usize {
        0
    }
    fn eval_events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
}

impl<P: OdeProblem> HybridSystem for Smooth<P> {
    type Mode = ContactMode;
    fn mode(&self) -> ContactMode {
        ContactMode::Smooth
    }
    fn initialize(&mut self, _t: f64, _y: &mut [f64]) -> SolverResult<()> {
        Ok(())
    }
    fn transition(&mut self, _t: f64, _y: &mut [f64], _fired: &[usize]) -> SolverResult<Transition<ContactMode>> {
        Ok(Transition::Continue)
    }
}

/// The boxed hybrid system every catalog model is.
pub type DynModel = Box<dyn HybridSystem<Mode = ContactMode> + Send + Sync>;

/// Boxes a smooth problem as a [`DynModel`].
pub fn smooth<P: OdeProblem + Send + Sync + 'static>(p: P) -> DynModel {
    Box::new(Smooth(p))
}

/// Stick–slip summary over the last complete cycle (slip start to slip start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSummary {
    /// Cycle length (s).
    pub period: f64,
    /// Time stuck within the cycle (s).
    pub stick_time: f64,
    /// Largest sampled sliding velocity within the cycle (m/s).
    pub v_max: f64,
}

/// The summary of a run whose switches are `switches`, with `(t, v)` samples of the
/// sliding velocity, ending at `t_end`. `None` unless the motion is periodic at the
/// end: at least two complete cycles, the last two periods equal to 1%, and the last
/// cycle start within two periods of `t_end` (so a stick–slip that died out, as in
/// phase II, reports no cycle).
#[must_use]
pub fn cycle_summary(switches: &[ModeSwitch<ContactMode>], t: &[f64], v: &[f64], t_end: f64) -> Option<CycleSummary> {
    let starts: Vec<f64> =
        switches.iter().filter(|s| ContactMode::switch_kind(s.from, s.to) == "slip").map(|s| s.t).collect();
    if starts.len() < 3 {
        return None;
    }
    let (a, b, c) = (starts[starts.len() - 3], starts[starts.len() - 2], starts[starts.len() - 1]);
    let (p_prev, period) = (b - a, c - b);
    if (period - p_prev).abs() > 0.01 * period || t_end - c > 2.0 * period {
        return None;
    }
    let stick_time = switches
        .iter()
        .filter(|s| s.t >= b && s.t < c && ContactMode::switch_kind(s.from, s.to) == "stick")
        .map(|s| c - s.t)
        .next()
        .unwrap_or(0.0);
    let v_max = t.iter().zip(v).filter(|(ti, _)| **ti >= b && **ti <= c).map(|(_, vi)| *vi).fold(f64::NAN, f64::max);
    Some(CycleSummary { period, stick_time, v_max })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sw(t: f64, from: ContactMode, to: ContactMode) -> ModeSwitch<ContactMode> {
        ModeSwitch { t, from, to }
    }

    #[test]
    fn summary_of_a_regular_cycle_and_of_a_dying_one() {
        use ContactMode::{SlipPlus, Stick};
        // Slip starts at 1, 2, 3; sticking starts at 1.6, 2.6: period 1, stick 0.4.
        let s = [
            sw(1.0, Stick, SlipPlus),
            sw(1.6, SlipPlus, Stick),
            sw(2.0, Stick, SlipPlus),
            sw(2.6, SlipPlus, Stick),
            sw(3.0, Stick, SlipPlus),
        ];
        let t = [2.0, 2.2, 2.4, 2.7, 3.1];
        let v = [0.0, 5.0, 3.0, 0.0, 9.0];
        let sum = cycle_summary(&s, &t, &v, 3.5).unwrap();
        assert!((sum.period - 1.0).abs() < 1e-15 && (sum.stick_time - 0.4).abs() < 1e-15);
        assert_eq!(sum.v_max, 5.0);
        // Long after the last cycle (stick-slip died out): no summary.
        assert!(cycle_summary(&s, &t, &v, 10.0).is_none());
        // Too few cycles.
        assert!(cycle_summary(&s[..3], &t, &v, 3.5).is_none());
        assert_eq!(ContactMode::switch_kind(SlipPlus, Stick), "stick");
        assert_eq!(ContactMode::switch_kind(Stick, SlipPlus), "slip");
        assert_eq!(ContactMode::switch_kind(SlipPlus, ContactMode::SlipPlusHeld), "mode");
    }
}
