//! The contact layer: the discrete modes shared by every model, friction laws as
//! values ([`friction`]), the one stick/slip component every frictional contact is
//! an instance of ([`stick_slip`]), and what a stick–slip run reports.
//!
//! Every model of the catalog is a [`Model`]: a [`HybridSystem`] with
//! [`ContactMode`] modes that may name a sliding body and offer an energy account;
//! a smooth problem is one with a single mode and no guards ([`Smooth`]), so one
//! driver (`stickslip_solvers::run_hybrid`) runs them all.

pub mod friction;
pub mod stick_slip;

pub use friction::FrictionLaw;
pub use stick_slip::StickSlip;

use crate::energy::EnergyAccount;
use crate::observe::Observed;
use stickslip_solvers::{
    DenseMatrix, EventSet, HybridSystem, MassMatrix, OdeProblem, Result as SolverResult, Transition,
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
    fn jacobian_structure(&self) -> stickslip_solvers::JacobianStructure {
        self.0.jacobian_structure()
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
    fn nonnegative_components(&self) -> Vec<bool> {
        self.0.nonnegative_components()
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

/// The state components of a model's sliding body (the grinder's table, the
/// block on the belt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingBody {
    /// Index of its position.
    pub position: usize,
    /// Index of its velocity.
    pub velocity: usize,
    /// Speed of the surface it slides on: it sticks when its velocity equals this
    /// (zero for the grinder's fixed slideway, the belt speed for the belt).
    pub surface_speed: f64,
}

/// A model of the catalog: a hybrid system with contact modes that says what it
/// has beyond the equations (both default to nothing).
pub trait Model: HybridSystem<Mode = ContactMode> + Send + Sync {
    /// The sliding body whose motion the stick–slip summary describes.
    fn sliding_body(&self) -> Option<SlidingBody> {
        None
    }
    /// The model's energy account, evaluated in its current mode.
    fn energy_account(&self) -> Option<&dyn EnergyAccount> {
        None
    }
    /// The drift `d` of the model's symmetry, if it has one: `y(t + s) = y(t) + s d`
    /// maps solutions to solutions (zero for an autonomous model; the carriage
    /// speed on every position of a belt-driven machine). With it a periodic
    /// orbit is a closed curve of `y - t d`, and steady sliding an equilibrium of
    /// `f - d`. `None`: no such symmetry (a time-dependent load), so neither exists.
    fn drift(&self) -> Option<Vec<f64>> {
        self.is_autonomous().then(|| vec![0.0; self.dim()])
    }
    /// Whether a switch stores a value computed from the state in the new mode
    /// (the memory law's held force). The variational layer
    /// (`stickslip_solvers::variational`) does not differentiate such values, so
    /// sensitivities, periodic orbits and continuation refuse these models.
    fn switches_store_state(&self) -> bool {
        false
    }
}

impl<M: Model + ?Sized> Model for Box<M> {
    fn sliding_body(&self) -> Option<SlidingBody> {
        (**self).sliding_body()
    }
    fn energy_account(&self) -> Option<&dyn EnergyAccount> {
        (**self).energy_account()
    }
    fn drift(&self) -> Option<Vec<f64>> {
        (**self).drift()
    }
    fn switches_store_state(&self) -> bool {
        (**self).switches_store_state()
    }
}

impl<P: OdeProblem + Send + Sync> Model for Smooth<P> {}

/// The boxed model every catalog entry is.
pub type DynModel = Box<dyn Model>;

/// Boxes a smooth problem as a [`DynModel`].
pub fn smooth<P: OdeProblem + Send + Sync + 'static>(p: P) -> DynModel {
    Box::new(Smooth(p))
}

/// Stick–slip summary over the last complete cycle (slip start to slip start), every
/// figure located on the dense output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSummary {
    /// Cycle length (s), between the located slip starts.
    pub period: f64,
    /// Time stuck within the cycle (s), from the located switches.
    pub stick_time: f64,
    /// Largest sliding velocity within the cycle (m/s): located maxima and switch states.
    pub v_max: f64,
    /// Smallest sliding velocity within the cycle (m/s).
    pub v_min: f64,
    /// Mean sliding velocity (m/s): the displacement between the states at the two
    /// slip starts over the period.
    pub v_mean: f64,
    /// Half the peak-to-peak range of the sliding velocity, `(v_max - v_min) / 2`.
    pub amplitude: f64,
}

/// The summary of the observed run `obs`. `None` without a sliding body or unless
/// the motion is periodic at the end: at least two complete cycles, the last two
/// periods equal to 1%, and the last cycle start within two periods of the end (so
/// a stick–slip that died out, as in phase II, reports no cycle).
#[must_use]
pub fn cycle_summary(obs: &Observed) -> Option<CycleSummary> {
    let body = obs.body?;
    let starts: Vec<usize> = (0..obs.switches.len())
        .filter(|&k| ContactMode::switch_kind(obs.switches[k].1, obs.switches[k].2) == "slip")
        .collect();
    if starts.len() < 3 {
        return None;
    }
    let t = |k: usize| obs.switches[k].0;
    let (a, kb, kc) = (starts[starts.len() - 3], starts[starts.len() - 2], starts[starts.len() - 1]);
    let (b, c) = (t(kb), t(kc));
    let (p_prev, period) = (b - t(a), c - b);
    if (period - p_prev).abs() > 0.01 * period || obs.t_end - c > 2.0 * period {
        return None;
    }
    let stick_time = (kb..kc)
        .find(|&k| ContactMode::switch_kind(obs.switches[k].1, obs.switches[k].2) == "stick")
        .map_or(0.0, |k| c - t(k));
    let (v_min, v_max) = obs.velocity_range(b, c)?;
    let x = |k: usize| obs.switch_states.state(k)[body.position];
    let v_mean = (x(kc) - x(kb)) / period;
    Some(CycleSummary { period, stick_time, v_max, v_min, v_mean, amplitude: 0.5 * (v_max - v_min) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use stickslip_solvers::Trajectory;

    /// A hand-made record: slip starts at 1, 2, 3, sticking from 1.6 and 2.6; the
    /// position advances by 0.5 per cycle; velocity maxima 5 (t = 1.3), 4 (t = 2.3).
    fn record(t_end: f64) -> Observed {
        use ContactMode::{SlipPlus, Stick};
        let sw = [(1.0, Stick, SlipPlus), (1.6, SlipPlus, Stick), (2.0, Stick, SlipPlus), (2.6, SlipPlus, Stick)];
        let mut switches: Vec<_> = sw.to_vec();
        switches.push((3.0, Stick, SlipPlus));
        let mut switch_states = Trajectory::new(2);
        for (k, s) in switches.iter().enumerate() {
            switch_states.push(s.0, &[0.25 * k as f64, 0.0]);
        }
        let mut maxima = Trajectory::new(2);
        maxima.push(1.3, &[0.1, 5.0]);
        maxima.push(2.3, &[0.6, 4.0]);
        Observed {
            body: Some(SlidingBody { position: 0, velocity: 1, surface_speed: 0.0 }),
            t0: 0.0,
            y0: vec![0.0, 0.0],
            mode0: Stick,
            t_end,
            y_end: vec![1.0, 0.0],
            switches,
            switch_states,
            maxima,
            minima: Trajectory::new(2),
            levels: Vec::new(),
            crossings: Trajectory::new(2),
            level_of: Vec::new(),
            marks: Trajectory::new(2),
            energy: None,
        }
    }

    #[test]
    fn summary_of_a_regular_cycle_and_of_a_dying_one() {
        use ContactMode::{SlipPlus, Stick};
        let obs = record(3.5);
        let sum = cycle_summary(&obs).unwrap();
        // Period 1, stick 0.4 (2.6 to 3), v_max the maximum inside [2, 3], not the
        // larger one of the cycle before; displacement 0.5 over the period.
        assert!((sum.period - 1.0).abs() < 1e-15 && (sum.stick_time - 0.4).abs() < 1e-15);
        assert_eq!((sum.v_max, sum.v_min, sum.amplitude), (4.0, 0.0, 2.0));
        assert!((sum.v_mean - 0.5).abs() < 1e-15);
        // Long after the last cycle (stick-slip died out): no summary.
        assert!(cycle_summary(&record(10.0)).is_none());
        // Too few cycles.
        let mut short = record(3.5);
        short.switches.truncate(3);
        assert!(cycle_summary(&short).is_none());
        // No sliding body.
        assert!(cycle_summary(&Observed { body: None, ..record(3.5) }).is_none());
        assert_eq!(ContactMode::switch_kind(SlipPlus, Stick), "stick");
        assert_eq!(ContactMode::switch_kind(Stick, SlipPlus), "slip");
        assert_eq!(ContactMode::switch_kind(SlipPlus, ContactMode::SlipPlusHeld), "mode");
    }
}
