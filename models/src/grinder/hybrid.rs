//! The grinder as an exact stick–slip hybrid system (DESIGN 3 "Hybrid driver" and
//! 4.2; derivation and the mode table in `docs/model.md`, "Exact stick and slip"
//! and "The memory law as modes").
//!
//! [`GrinderHybrid`] wraps phase I or phase II ([`Body`]) and owns the discrete
//! state: the [`ContactMode`] and, for the paper's memory law, the held friction
//! force (the curve's value at the last velocity maximum). Each mode selects how
//! the table's friction force is obtained ([`TableFriction`]) and which guards are
//! watched:
//!
//! | mode | friction | table | guards (`H` = holding force, `s` = sign of the mode) |
//! |---|---|---|---|
//! | `stick` | `H` | `x1' = v1' = 0`, `v1 = 0` exactly | `H - Fs` rising → `slip+`; `H + Fs` falling → `slip-` |
//! | `slip±` | `s S(s v1)` (curve) | sliding | `v1 = 0` → rest rules; memory law only: `H - s S(s v1)` (`m1 a1`) through 0 towards `-s` → `held` |
//! | `slip±held` | `s Fh` | sliding | `v1 = 0` → rest rules; `H - s Fh` through 0 towards `s` → `plateau` |
//! | `slip±plateau` | `s max(s H, Fh)` | `v1' = 0` (`v1` exactly constant) while `s H >= Fh`, held branch below | `H - s S(s v1)` through 0 towards `s` → `slip±`; `v1 = 0` → rest rules |
//!
//! The plateau has no guard back to `held`: below `Fh` its force stays at `Fh`,
//! which is the held branch itself (the two join continuously); steady sliding
//! lies exactly on that border, and a guard there would fire at noise level again
//! and again.
//!
//! Rest rules (at `v1 = 0`, after projecting `v1 = 0` exactly): `|H| <= Fs` →
//! `stick`, `H > Fs` → `slip+`, `H < -Fs` → `slip-`. Memoryless laws (`falling`,
//! `coulomb`, `stribeck`) use `stick`, `slip+` and `slip-` only.
//!
//! Phase II adds the guard `t - t1` rising while cutting is still ahead: until it
//! fires the phase-II equations are evaluated in their pre-cutting form for every
//! `t` (the ramp is held at zero), so the step that straddles `t1` integrates a
//! smooth right-hand side and the event is located on a smooth dense output; the
//! transition switches the ramp on, makes the `dae` state consistent and returns
//! `Transition::Switch(current mode)`, so the driver restarts the integrator at
//! `t1` (reported as a `"mode"` event with `from == to`).
//!
//! In `stick` (and for `v1` on the plateau) the frozen components have zero rows
//! of the right-hand side, of `∂f/∂t` and of the Jacobian, and the Jacobian's
//! columns for them are dropped too. That changes nothing mathematically (the
//! stage increments of frozen components are zero, so those columns multiply
//! zeros), but it keeps the rows and columns of the iteration matrix `M/(hγ) - J`
//! trivial, so a pivoting LU cannot mix them with other rows: every method then
//! keeps `v1 = 0.0` and `x1` bit-for-bit constant while stuck (and `v1` constant
//! on the plateau, whose `v1` column is dropped where the Jacobian is evaluated on
//! its flat part).

pub use crate::contact::stick_slip::mode_sign;
use crate::contact::stick_slip::{oriented, StickSlip};
use crate::contact::{ContactMode, Model, SlidingBody};
use crate::energy::{EnergyAccount, Power};
use crate::error::ModelError;
use crate::grinder::params::{ContactKind, FrictionKind, GrinderParams, Phase};
use crate::grinder::phase1::{Phase1, PowerBalance, Table, TableFriction};
use crate::grinder::phase2::Phase2;
use stickslip_solvers::{
    DenseMatrix, Direction, EventSet, HybridSystem, MassMatrix, OdeProblem, Result as SolverResult, SolverError,
    Transition,
};

/// The continuous part of the grinder: phase I (eq. 1) or phase II (eq. 2).
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// The idle table.
    One(Phase1),
    /// The table while grinding.
    Two(Phase2),
}

impl Body {
    /// The table and workpiece part.
    #[must_use]
    pub fn table(&self) -> &Table {
        match self {
            Body::One(p) => &p.table,
            Body::Two(p) => &p.table,
        }
    }

    fn table_mut(&mut self) -> &mut Table {
        match self {
            Body::One(p) => &mut p.table,
            Body::Two(p) => &mut p.table,
        }
    }

    /// Stored energy \[J\]: kinetic energy of every mass plus every spring's energy.
    #[must_use]
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        match self {
            Body::One(p) => p.energy(t, y),
            Body::Two(p) => p.energy(t, y),
        }
    }

    /// Terms of the energy balance \[W\] when the slideway friction force is `ff`.
    #[must_use]
    pub fn power_with_friction(&self, t: f64, y: &[f64], ff: f64) -> PowerBalance {
        match self {
            Body::One(p) => p.table.power_with_friction(t, y, ff),
            Body::Two(p) => p.power_with_friction(t, y, ff),
        }
    }

    /// For the `dae` formulation: the algebraic state consistent with the others.
    pub fn make_consistent(&self, t: f64, y: &mut [f64]) {
        if let Body::Two(p) = self {
            p.make_consistent(t, y);
        }
    }

    fn problem(&self) -> &dyn OdeProblem {
        match self {
            Body::One(p) => p,
            Body::Two(p) => p,
        }
    }
}

/// A guard (event function) of a mode; see the module table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Guard {
    /// `v1`: slip ends at zero velocity (falling in `+` modes, rising in `-`).
    VelocityZero,
    /// `H - s S(s v1) = m1 a1` on the curve: the velocity maximum of the memory law.
    VelocityMax,
    /// `H - s Fh`: the held branch would accelerate; enter the plateau.
    HeldToPlateau,
    /// `H - s S(s v1)`: the required force reaches the curve; leave the plateau onto it.
    PlateauToCurve,
    /// `H - Fs` rising: breakaway forwards.
    BreakawayPlus,
    /// `H + Fs` falling: breakaway backwards.
    BreakawayMinus,
    /// `t - t1` rising: the cutting force starts (phase II).
    CuttingStarts,
}

const MAX_GUARDS: usize = 3;

fn curve_mode(s: f64) -> ContactMode {
    if s > 0.0 {
        ContactMode::SlipPlus
    } else {
        ContactMode::SlipMinus
    }
}

fn held_mode(s: f64) -> ContactMode {
    if s > 0.0 {
        ContactMode::SlipPlusHeld
    } else {
        ContactMode::SlipMinusHeld
    }
}

fn plateau_mode(s: f64) -> ContactMode {
    if s > 0.0 {
        ContactMode::PlateauPlus
    } else {
        ContactMode::PlateauMinus
    }
}

/// The grinder (phase I or II, any formulation and friction law) as a
/// [`HybridSystem`] with [`ContactMode`] modes: exact stick/slip, and for the paper's
/// law the held and plateau modes of eq. 4 (`contact=exact`), or the smooth
/// always-sliding law in the single mode `smooth` (`contact=smooth`).
#[derive(Debug, Clone, PartialEq)]
pub struct GrinderHybrid {
    body: Body,
    contact: StickSlip,
    memory: bool,
    exact: bool,
    mode: ContactMode,
    held: f64,
    /// Nominal start of cutting (phase II).
    t1: Option<f64>,
    /// Whether the cutting-start guard is still armed.
    cut_pending: bool,
    guards: [(Guard, Direction); MAX_GUARDS + 1],
    n_guards: usize,
    held_log: Vec<(f64, f64)>,
}

impl GrinderHybrid {
    /// The hybrid grinder for validated parameters `p` (phase, formulation, friction
    /// law and `contact` from `p`), prepared for a start at `t = 0` from rest
    /// (`stick`, cutting ahead); [`HybridSystem::initialize`] sets the mode for the
    /// actual initial point.
    ///
    /// # Errors
    /// Whatever [`GrinderParams::validate`] refuses.
    pub fn new(p: &GrinderParams) -> Result<Self, ModelError> {
        let body = match p.phase {
            Phase::One => Body::One(Phase1::new(p)?),
            Phase::Two => Body::Two(Phase2::new(p)?),
        };
        let exact = p.contact == ContactKind::Exact;
        let mut me = Self {
            contact: StickSlip::new(body.table().law),
            body,
            memory: p.friction == FrictionKind::Paper,
            exact,
            mode: if exact { ContactMode::Stick } else { ContactMode::Smooth },
            held: 0.0,
            t1: (p.phase == Phase::Two).then_some(p.t1),
            cut_pending: false,
            guards: [(Guard::VelocityZero, Direction::Both); MAX_GUARDS + 1],
            n_guards: 0,
            held_log: Vec::new(),
        };
        me.set_cutting(0.0);
        me.apply_mode();
        Ok(me)
    }

    /// The continuous part.
    #[must_use]
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The slideway friction law.
    #[must_use]
    pub fn law(&self) -> crate::contact::FrictionLaw {
        self.contact.law
    }

    /// Whether the law has memory (the paper's eq. 4: held and plateau modes).
    #[must_use]
    pub fn has_memory(&self) -> bool {
        self.memory
    }

    /// The magnitude of the held friction force `Fh` \[N\] (the curve's value at the
    /// last velocity maximum; meaningful in the held and plateau modes).
    #[must_use]
    pub fn held_force(&self) -> f64 {
        self.held
    }

    /// Every time the held force was set, with its value: `(t, Fh)`, in order (since
    /// the last [`initialize`](HybridSystem::initialize)). The held force at time `t`
    /// in a held or plateau mode is that of the last entry with time `<= t`.
    #[must_use]
    pub fn held_log(&self) -> &[(f64, f64)] {
        &self.held_log
    }

    /// The guards of the current mode, in event-index order.
    #[must_use]
    pub fn guards(&self) -> &[(Guard, Direction)] {
        &self.guards[..self.n_guards]
    }

    /// Sets the mode and the held force directly (tests, or resuming from a saved
    /// state). The caller must restart the integrator (`Stepper::reinit`) and make
    /// the state fit the mode (`v1 = 0` for stick).
    pub fn set_mode(&mut self, mode: ContactMode, held: f64) {
        self.mode = mode;
        self.held = held;
        self.apply_mode();
    }

    /// Static friction limit `Fs` \[N\].
    #[must_use]
    pub fn static_limit(&self) -> f64 {
        self.contact.static_limit()
    }

    /// The force the contact must hold while stuck (every force on the table but
    /// friction) \[N\].
    #[must_use]
    pub fn holding_force(&self, t: f64, y: &[f64]) -> f64 {
        self.body.table().holding_force(t, y)
    }

    /// Slideway friction force on the table \[N\] in `mode` with held force `held`.
    #[must_use]
    pub fn friction_force_in(&self, mode: ContactMode, held: f64, t: f64, y: &[f64]) -> f64 {
        self.body.table().friction_force_for(table_friction(mode, held), t, y).0
    }

    /// Stored energy \[J\]: kinetic energy of every mass plus the energy of every
    /// spring (the drive spring stretched by `x0 + v0 t - x1`).
    #[must_use]
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        self.body.energy(t, y)
    }

    /// The energy account in the current mode \[W\]: input at the carriage, each
    /// damper, friction and cutting; `d/dt energy = power.net()` along solutions.
    #[must_use]
    pub fn power(&self, t: f64, y: &[f64]) -> PowerBalance {
        self.power_in(self.mode, self.held, t, y)
    }

    /// The energy account in `mode` with held force `held` \[W\] (for states sampled
    /// in an earlier mode of a run).
    #[must_use]
    pub fn power_in(&self, mode: ContactMode, held: f64, t: f64, y: &[f64]) -> PowerBalance {
        self.body.power_with_friction(t, y, self.friction_force_in(mode, held, t, y))
    }

    /// Arms or disarms the cutting-start guard for a (re)start at `t`, holding the
    /// ramp at zero while it is armed.
    fn set_cutting(&mut self, t: f64) {
        let Some(t1) = self.t1 else { return };
        self.cut_pending = t < t1;
        if let Body::Two(p) = &mut self.body {
            p.ramp.t1 = if self.cut_pending { f64::INFINITY } else { t1 };
        }
    }

    /// Table friction and guards for the current mode.
    fn apply_mode(&mut self) {
        let s = mode_sign(self.mode);
        self.body.table_mut().friction = table_friction(self.mode, self.held);
        let mut n = 0;
        let mut push = |g: Guard, d: Direction| {
            self.guards[n] = (g, d);
            n += 1;
        };
        use Direction::{Falling, Rising};
        match self.mode {
            ContactMode::Smooth => {}
            ContactMode::Stick => {
                push(Guard::BreakawayPlus, StickSlip::direction(ContactMode::Stick, 0));
                push(Guard::BreakawayMinus, StickSlip::direction(ContactMode::Stick, 1));
            }
            ContactMode::SlipPlus | ContactMode::SlipMinus => {
                push(Guard::VelocityZero, StickSlip::direction(self.mode, 0));
                if self.memory {
                    push(Guard::VelocityMax, oriented(Falling, s));
                }
            }
            ContactMode::SlipPlusHeld | ContactMode::SlipMinusHeld => {
                push(Guard::VelocityZero, oriented(Falling, s));
                push(Guard::HeldToPlateau, oriented(Rising, s));
            }
            ContactMode::PlateauPlus | ContactMode::PlateauMinus => {
                push(Guard::VelocityZero, oriented(Falling, s));
                push(Guard::PlateauToCurve, oriented(Rising, s));
            }
        }
        if self.cut_pending {
            push(Guard::CuttingStarts, Rising);
        }
        self.n_guards = n;
    }

    fn guard_value(&self, g: Guard, t: f64, y: &[f64]) -> f64 {
        let s = mode_sign(self.mode);
        match g {
            Guard::VelocityZero => y[1],
            Guard::VelocityMax | Guard::PlateauToCurve => self.holding_force(t, y) - self.contact.slip_force(s, y[1]).0,
            Guard::HeldToPlateau => self.holding_force(t, y) - s * self.held,
            Guard::BreakawayPlus => self.contact.guards(ContactMode::Stick, 0.0, self.holding_force(t, y))[0],
            Guard::BreakawayMinus => self.contact.guards(ContactMode::Stick, 0.0, self.holding_force(t, y))[1],
            Guard::CuttingStarts => t - self.t1.unwrap_or(f64::NEG_INFINITY),
        }
    }

    /// The mode at rest (`v1 = 0`) from the holding force.
    fn at_rest(&self, t: f64, y: &[f64]) -> ContactMode {
        self.contact.at_rest(self.holding_force(t, y))
    }

    fn set_held(&mut self, t: f64, v1: f64) {
        self.held = self.contact.law.branch(v1.abs()).0;
        self.held_log.push((t, self.held));
    }

    /// The mode after contact guard `g` fired at `(t, y)`; may project `y`.
    fn next_mode(&mut self, g: Guard, t: f64, y: &mut [f64]) -> ContactMode {
        let s = mode_sign(self.mode);
        match g {
            Guard::VelocityZero => {
                y[1] = 0.0;
                self.at_rest(t, y)
            }
            Guard::VelocityMax => {
                self.set_held(t, y[1]);
                held_mode(s)
            }
            Guard::HeldToPlateau => plateau_mode(s),
            Guard::PlateauToCurve => curve_mode(s),
            Guard::BreakawayPlus => ContactMode::SlipPlus,
            Guard::BreakawayMinus => ContactMode::SlipMinus,
            Guard::CuttingStarts => self.mode,
        }
    }
}

/// How the table's friction force is obtained in `mode` with held force `held`.
fn table_friction(mode: ContactMode, held: f64) -> TableFriction {
    let s = mode_sign(mode);
    match mode {
        ContactMode::Smooth => TableFriction::Smooth,
        ContactMode::Stick => TableFriction::Stuck,
        ContactMode::SlipPlus | ContactMode::SlipMinus => TableFriction::Slip(s),
        ContactMode::SlipPlusHeld | ContactMode::SlipMinusHeld => TableFriction::Fixed(s * held),
        ContactMode::PlateauPlus | ContactMode::PlateauMinus => TableFriction::Plateau { sign: s, floor: held },
    }
}

impl OdeProblem for GrinderHybrid {
    /// The first guard the step crosses: a rejected step retries to end just past it.
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut stickslip_solvers::events::GuardScratch,
    ) -> Option<f64> {
        stickslip_solvers::events::secant_crossing(self, t0, y0, t1, y1, scratch)
    }

    fn dim(&self) -> usize {
        self.body.problem().dim()
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.body.problem().rhs(t, y, dy);
    }

    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.body.problem().jacobian(t, y, jac);
        // Frozen components: drop their columns too (see the module documentation).
        let frozen: &[usize] = match self.mode {
            ContactMode::Stick => &[0, 1],
            _ if self.body.table().on_plateau(t, y) => &[1],
            _ => &[],
        };
        for &j in frozen {
            jac.col_mut(j).fill(0.0);
        }
        true
    }

    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        self.body.problem().time_derivative(t, y, out)
    }

    fn is_autonomous(&self) -> bool {
        false
    }

    fn mass(&self) -> MassMatrix<'_> {
        self.body.problem().mass()
    }

    fn algebraic_components(&self) -> Vec<bool> {
        self.body.problem().algebraic_components()
    }

    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        self.body.problem().suppressed_algebraic_components()
    }
}

impl EventSet for GrinderHybrid {
    fn event_count(&self) -> usize {
        self.n_guards
    }

    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        for (gi, &(guard, _)) in g.iter_mut().zip(self.guards()) {
            *gi = self.guard_value(guard, t, y);
        }
    }

    fn direction(&self, i: usize) -> Direction {
        self.guards[i].1
    }
}

/// The grinder's account ([`GrinderHybrid::energy`], [`GrinderHybrid::power`]):
/// the carriage puts in work through the drive spring and damper; the dampers,
/// the slideway friction and the cutting element dissipate (the cutting force is
/// odd in the relative speed, so it never puts energy in; the spindle drive that
/// keeps the wheel at `v_s` is outside the model).
impl EnergyAccount for GrinderHybrid {
    fn stored(&self, t: f64, y: &[f64]) -> f64 {
        self.energy(t, y)
    }

    fn power(&self, t: f64, y: &[f64]) -> Power {
        let p = GrinderHybrid::power(self, t, y);
        Power { input: p.input, dissipated: p.dissipation() }
    }
}

impl Model for GrinderHybrid {
    fn sliding_body(&self) -> Option<SlidingBody> {
        Some(SlidingBody { position: 0, velocity: 1, surface_speed: 0.0 })
    }
    fn energy_account(&self) -> Option<&dyn EnergyAccount> {
        Some(self)
    }
    /// The carriage speed `v0` on the table's and the workpiece's positions (the
    /// equations see only `x0 + v0 t - x1` and `x1 - x2`); the wheel and the work
    /// point do not drift. Phase II has a drift only with the cutting factor held
    /// from the start (`ramp=hold`, `t1 = 0`): eq. 5's ramp, or a cut that starts
    /// later, depends on `t` itself.
    fn drift(&self) -> Option<Vec<f64>> {
        let mut d = vec![0.0; self.dim()];
        let v0 = match &self.body {
            Body::One(p) => p.table.v0,
            Body::Two(p) if p.ramp.hold.is_some() && self.t1 == Some(0.0) => p.table.v0,
            Body::Two(_) => return None,
        };
        d[0] = v0;
        d[2] = v0;
        Some(d)
    }
    fn switches_store_state(&self) -> bool {
        self.memory
    }
}

impl HybridSystem for GrinderHybrid {
    type Mode = ContactMode;

    fn mode(&self) -> ContactMode {
        self.mode
    }

    fn initialize(&mut self, t: f64, y: &mut [f64]) -> SolverResult<()> {
        if y.len() != self.dim() || !t.is_finite() || !y.iter().all(|v| v.is_finite()) {
            return Err(SolverError::InvalidProblem("grinder: initial time or state not finite".into()));
        }
        self.held_log.clear();
        self.set_cutting(t);
        self.mode = if !self.exact {
            ContactMode::Smooth
        } else if y[1] == 0.0 {
            self.at_rest(t, y)
        } else {
            let s = y[1].signum();
            let accel = self.holding_force(t, y) - self.contact.slip_force(s, y[1]).0;
            if self.memory && s * accel < 0.0 {
                // Decelerating at the start: treat the start as the last velocity maximum.
                self.set_held(t, y[1]);
                held_mode(s)
            } else {
                curve_mode(s)
            }
        };
        self.body.make_consistent(t, y);
        self.apply_mode();
        Ok(())
    }

    /// The body's Jacobian in the current branch, with the columns of frozen
    /// components kept (the workpiece still feels the stuck table's position).
    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.body.problem().jacobian(t, y, jac)
    }

    fn transition(&mut self, t: f64, y: &mut [f64], fired: &[usize]) -> SolverResult<Transition<ContactMode>> {
        let mut cut = false;
        let mut contact: Option<Guard> = None;
        for &i in fired {
            let Some(&(g, _)) = self.guards().get(i) else {
                return Err(SolverError::InvalidProblem(format!("grinder: no guard {i} in mode {:?}", self.mode)));
            };
            match g {
                Guard::CuttingStarts => cut = true,
                // Zero velocity takes precedence over a simultaneous acceleration guard.
                _ if contact == Some(Guard::VelocityZero) => {}
                _ => contact = Some(g),
            }
        }
        if cut {
            self.set_cutting(t.max(self.t1.unwrap_or(t)));
        }
        let next = match contact {
            Some(g) => self.next_mode(g, t, y),
            None => self.mode,
        };
        self.body.make_consistent(t, y);
        self.mode = next;
        self.apply_mode();
        Ok(Transition::Switch(next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grinder::params::Formulation;
    use crate::grinder::phase1::tests::check_jacobian;
    use ContactMode::{PlateauMinus, PlateauPlus, SlipMinus, SlipMinusHeld, SlipPlus, SlipPlusHeld, Stick};

    fn system(friction: FrictionKind) -> GrinderHybrid {
        GrinderHybrid::new(&GrinderParams { friction, ..GrinderParams::default() }).unwrap()
    }

    /// Index of guard `g` in the current mode.
    fn index(sys: &GrinderHybrid, g: Guard) -> usize {
        sys.guards().iter().position(|(x, _)| *x == g).unwrap_or_else(|| panic!("{g:?} not armed in {:?}", sys.mode))
    }

    /// A phase-I state with holding force `h` at `t = 0`, table velocity `v1`
    /// (workpiece at rest relative to the table, so `H = k1 (x0 - x1) + c1 (v0 - v1)`).
    fn state_with_holding_force(sys: &GrinderHybrid, h: f64, v1: f64) -> [f64; 4] {
        let tab = sys.body().table();
        let x1 = tab.x0 - (h - tab.c1 * (tab.v0 - v1)) / tab.k1;
        let y = [x1, v1, x1, v1];
        assert!((sys.holding_force(0.0, &y) - h).abs() < 1e-6 * h.abs().max(1.0));
        y
    }

    /// Forces every transition of the memory law's mode machine (both signs) and
    /// checks the guard values' signs on either side, the new mode, the held value
    /// and the projection.
    #[test]
    fn every_transition_of_the_memory_law() {
        let mut sys = system(FrictionKind::Paper);
        let law = sys.law();
        let f0 = sys.static_limit();
        assert_eq!(f0, 1200.0);
        for s in [1.0, -1.0] {
            // stick -> slip(s) at breakaway
            sys.set_mode(Stick, 0.0);
            let mut y = state_with_holding_force(&sys, s * (f0 + 1e-9), 0.0);
            let g = if s > 0.0 { Guard::BreakawayPlus } else { Guard::BreakawayMinus };
            assert!(s * sys.guard_value(g, 0.0, &y) > 0.0);
            let i = index(&sys, g);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(curve_mode(s)));
            assert_eq!(sys.body().table().friction, TableFriction::Slip(s));

            // slip(s) -> held at the velocity maximum: Fh = S(|v1|)
            let v = s * 2.5e-3;
            let mut y = state_with_holding_force(&sys, s * law.sliding(2.5e-3), v);
            let i = index(&sys, Guard::VelocityMax);
            assert!(sys.guard_value(Guard::VelocityMax, 0.0, &y).abs() < 1e-6);
            assert_eq!(sys.transition(0.1, &mut y, &[i]).unwrap(), Transition::Switch(held_mode(s)));
            assert_eq!(sys.held_force(), law.sliding(2.5e-3));
            assert_eq!(*sys.held_log().last().unwrap(), (0.1, law.sliding(2.5e-3)));
            assert_eq!(sys.body().table().friction, TableFriction::Fixed(s * law.sliding(2.5e-3)));
            assert_eq!(y[1], v, "no projection at a velocity maximum");

            // held -> plateau when H reaches s Fh (v1 lower than at the maximum)
            let fh = sys.held_force();
            let mut y = state_with_holding_force(&sys, s * (fh + 1e-3), s * 1.5e-3);
            let i = index(&sys, Guard::HeldToPlateau);
            assert_eq!(sys.direction(i), oriented(Direction::Rising, s));
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(plateau_mode(s)));
            // On the plateau the required force lies between Fh and the curve.
            assert!(s * sys.guard_value(Guard::PlateauToCurve, 0.0, &y) < 0.0);
            let mut dy = [0.0; 4];
            sys.rhs(0.0, &y, &mut dy);
            assert_eq!((dy[0], dy[1]), (y[1], 0.0));

            // plateau -> curve when H reaches s S(v1) ...
            let mut y = state_with_holding_force(&sys, s * law.sliding(1.5e-3), s * 1.5e-3);
            let i = index(&sys, Guard::PlateauToCurve);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(curve_mode(s)));
            // Below the held value the plateau follows the held branch without a switch:
            // friction s Fh, the same deceleration as in `held`.
            sys.set_mode(plateau_mode(s), fh);
            let y = state_with_holding_force(&sys, s * (fh - 100.0), s * 1.5e-3);
            assert_eq!(sys.friction_force_in(plateau_mode(s), fh, 0.0, &y), s * fh);
            let (mut dp, mut dh) = ([0.0; 4], [0.0; 4]);
            sys.rhs(0.0, &y, &mut dp);
            sys.set_mode(held_mode(s), fh);
            sys.rhs(0.0, &y, &mut dh);
            assert_eq!(dp, dh);
            assert!(s * dp[1] < 0.0);
            // plateau -> stick when the table stops there
            sys.set_mode(plateau_mode(s), fh);
            let mut y = state_with_holding_force(&sys, s * 300.0, s * 1e-17);
            let i = index(&sys, Guard::VelocityZero);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(Stick));

            // held -> stick at v1 = 0 with |H| inside the limit (v1 projected to 0.0)
            sys.set_mode(held_mode(s), fh);
            let mut y = state_with_holding_force(&sys, s * 300.0, s * 1e-17);
            let i = index(&sys, Guard::VelocityZero);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(Stick));
            assert_eq!(y[1], 0.0);
            // held -> slip of the other sign when H is beyond the opposite limit
            sys.set_mode(held_mode(s), fh);
            let mut y = state_with_holding_force(&sys, -s * (f0 + 50.0), -s * 1e-17);
            let i = index(&sys, Guard::VelocityZero);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(curve_mode(-s)));
            assert_eq!(y[1], 0.0);
            // slip -> stick on the curve branch too
            sys.set_mode(curve_mode(s), 0.0);
            let mut y = state_with_holding_force(&sys, 0.0, 0.0);
            let i = index(&sys, Guard::VelocityZero);
            assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(Stick));
        }
        // Zero velocity wins over a simultaneous velocity maximum.
        sys.set_mode(SlipPlus, 0.0);
        let mut y = state_with_holding_force(&sys, 100.0, 0.0);
        assert_eq!(sys.transition(0.0, &mut y, &[0, 1]).unwrap(), Transition::Switch(Stick));
        assert!(sys.transition(0.0, &mut y, &[7]).is_err());
    }

    #[test]
    fn memoryless_laws_use_stick_and_slip_only() {
        for f in [FrictionKind::Falling, FrictionKind::Coulomb, FrictionKind::Stribeck] {
            let mut sys = system(f);
            sys.set_mode(SlipPlus, 0.0);
            assert_eq!(sys.guards(), [(Guard::VelocityZero, Direction::Falling)]);
            sys.set_mode(SlipMinus, 0.0);
            assert_eq!(sys.guards(), [(Guard::VelocityZero, Direction::Rising)]);
            let mut y = [0.0; 4];
            sys.initialize(0.0, &mut y).unwrap();
            assert_eq!(sys.mode(), Stick);
            let mut y = [0.0, -1e-3, 0.0, -1e-3];
            sys.initialize(0.0, &mut y).unwrap();
            assert_eq!(sys.mode(), SlipMinus);
        }
        // The memory law starts held when it starts decelerating.
        let mut sys = system(FrictionKind::Paper);
        let mut y = state_with_holding_force(&sys, 100.0, 1e-3);
        sys.initialize(0.0, &mut y).unwrap();
        assert_eq!((sys.mode(), sys.held_force()), (SlipPlusHeld, sys.law().sliding(1e-3)));
        let mut y = state_with_holding_force(&sys, 1150.0, 1e-3);
        sys.initialize(0.0, &mut y).unwrap();
        assert_eq!(sys.mode(), SlipPlus);
    }

    #[test]
    fn stick_and_plateau_freeze_the_table_rows_and_columns() {
        for phase in [Phase::One, Phase::Two] {
            let p = GrinderParams { phase, ..GrinderParams::default() };
            let mut sys = GrinderHybrid::new(&p).unwrap();
            let n = sys.dim();
            let mut y = vec![1e-5; n];
            y[1] = 0.0;
            sys.set_mode(Stick, 0.0);
            let (mut dy, mut dt) = (vec![1.0; n], vec![1.0; n]);
            let mut jac = DenseMatrix::zeros(n, n);
            sys.rhs(0.3, &y, &mut dy);
            sys.time_derivative(0.3, &y, &mut dt);
            assert!(sys.jacobian(0.3, &y, &mut jac));
            assert_eq!((dy[0], dy[1], dt[0], dt[1]), (0.0, 0.0, 0.0, 0.0));
            for k in 0..n {
                for j in [0, 1] {
                    assert_eq!((jac[(j, k)], jac[(k, j)]), (0.0, 0.0));
                }
            }
            sys.set_mode(PlateauPlus, 900.0);
            y[1] = 1e-3;
            y[3] = 1e-3;
            let mut jac = DenseMatrix::zeros(n, n);
            sys.rhs(0.3, &y, &mut dy);
            sys.jacobian(0.3, &y, &mut jac);
            sys.time_derivative(0.3, &y, &mut dt);
            assert_eq!((dy[0], dy[1], dt[1]), (1e-3, 0.0, 0.0));
            for k in 0..n {
                assert_eq!((jac[(1, k)], jac[(k, 1)]), (0.0, 0.0));
            }
        }
    }

    /// The analytic Jacobian against finite differences in the sliding modes (in
    /// stick and on the plateau the frozen columns are dropped on purpose).
    #[test]
    fn jacobian_matches_finite_differences_in_sliding_modes() {
        let y = [1.3e-5, 8.0e-4, 1.29e-5, 7.7e-4];
        let scale = [1e-5, 1e-3, 1e-5, 1e-3];
        for f in [FrictionKind::Paper, FrictionKind::Falling, FrictionKind::Coulomb, FrictionKind::Stribeck] {
            let mut sys = system(f);
            for mode in [SlipPlus, SlipPlusHeld] {
                sys.set_mode(mode, 1000.0);
                check_jacobian(&sys, 0.037, &y, &scale, 1.0, 1e-5);
            }
            for mode in [SlipMinus, SlipMinusHeld] {
                sys.set_mode(mode, 1000.0);
                check_jacobian(&sys, 0.037, &[y[0], -y[1], y[2], -y[3]], &scale, 1.0, 1e-5);
            }
        }
    }

    /// `dE/dt = power.net()` pointwise in every mode, phases I and II, every
    /// formulation (central differences along the flow).
    #[test]
    fn energy_balance_holds_in_every_mode() {
        let cases = [
            (Phase::One, Formulation::Dae),
            (Phase::Two, Formulation::Dae),
            (Phase::Two, Formulation::Regularized),
            (Phase::Two, Formulation::Rigid),
        ];
        for (phase, formulation) in cases {
            let p = GrinderParams { phase, formulation, ..GrinderParams::default() };
            let mut sys = GrinderHybrid::new(&p).unwrap();
            let n = sys.dim();
            let t = 0.45;
            let mut y0 = vec![0.0; n];
            sys.initialize(t, &mut y0).unwrap(); // cutting on
            let modes = [Stick, SlipPlus, SlipPlusHeld, PlateauPlus, SlipMinus, SlipMinusHeld, PlateauMinus];
            // held force below and above the drive force (both parts of the plateau)
            for (mode, held) in modes.iter().flat_map(|&m| [(m, 1000.0), (m, 1e4)]) {
                sys.set_mode(mode, held);
                let s = mode_sign(mode);
                let mut y = vec![0.0; n];
                y[..4].copy_from_slice(&[2.1e-4, s * 8.7e-4, 2.099e-4, s * 9.3e-4]);
                if n > 4 {
                    y[4] = 1e-8;
                    y[5] = 2e-5;
                }
                sys.body().make_consistent(t, &mut y);
                let mut dy = vec![0.0; n];
                sys.rhs(t, &y, &mut dy);
                let h = 1e-9;
                let yp: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a + h * b).collect();
                let ym: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a - h * b).collect();
                let de = (sys.energy(t + h, &yp) - sys.energy(t - h, &ym)) / (2.0 * h);
                let pb = sys.power(t, &y);
                let scale = pb.input.abs() + pb.dissipation().abs();
                assert!(
                    (de - pb.net()).abs() < 1e-5 * scale,
                    "{phase:?} {formulation:?} {mode:?}: {de} vs {}",
                    pb.net()
                );
                if mode == Stick {
                    assert_eq!(pb.friction, 0.0);
                }
            }
        }
    }

    #[test]
    fn cutting_start_is_a_restart_in_the_same_mode() {
        let p = GrinderParams { phase: Phase::Two, friction: FrictionKind::Paper, ..GrinderParams::default() };
        let mut sys = GrinderHybrid::new(&p).unwrap();
        let mut y = vec![0.0; 8];
        sys.initialize(0.0, &mut y).unwrap();
        assert_eq!(sys.mode(), Stick);
        let i = index(&sys, Guard::CuttingStarts);
        assert_eq!(sys.direction(i), Direction::Rising);
        let mut g = vec![0.0; sys.event_count()];
        sys.eval_events(0.1, &y, &mut g);
        assert!(g[i] < 0.0);
        // Before the switch the ramp is held at zero even past t1.
        let Body::Two(b) = sys.body() else { unreachable!() };
        assert_eq!(b.ramp.value(0.3), 0.0);
        assert_eq!(sys.transition(0.0, &mut y, &[i]).unwrap(), Transition::Switch(Stick));
        let Body::Two(b) = sys.body() else { unreachable!() };
        assert!(b.ramp.value(0.3) > 0.0);
        assert!(sys.guards().iter().all(|(g, _)| *g != Guard::CuttingStarts));
        // Phase I and a start after t1 have no such guard.
        let mut sys = system(FrictionKind::Paper);
        sys.initialize(0.0, &mut [0.0; 4]).unwrap();
        assert_eq!(sys.event_count(), 2);
        let mut sys = GrinderHybrid::new(&p).unwrap();
        sys.initialize(0.25, &mut y).unwrap();
        assert_eq!(sys.event_count(), 2);
        // The smooth variant has one mode and only the cutting guard.
        let mut sys = GrinderHybrid::new(&GrinderParams { contact: ContactKind::Smooth, ..p }).unwrap();
        sys.initialize(0.0, &mut y).unwrap();
        assert_eq!(sys.mode(), ContactMode::Smooth);
        assert_eq!(sys.guards(), [(Guard::CuttingStarts, Direction::Rising)]);
    }
}
