//! Block on a moving belt: `m x'' + c x' + k x = F(v_belt - x')`, the classic
//! stick–slip oscillator with closed-form answers (derived in `docs/model.md`).
//!
//! A hybrid system with the modes of one stick/slip contact
//! ([`crate::contact::stick_slip`]), whose sliding velocity is the block's velocity
//! relative to the belt, `w = v - vdr`: `slip-` (the belt is faster than the block,
//! friction pulls the block forward), `slip+` and `stick` (the block moves with the
//! belt: `x' = vdr` exactly, `v = vdr` frozen). Stick holds while the holding force
//! `-(c vdr + k x)` stays within the static limit `fs`; slip ends when the relative
//! velocity reaches zero, and the block sticks if the holding force is within the
//! limit there.

use crate::catalog::ModelInstance;
use crate::contact::{ContactMode, FrictionLaw, Model, SlidingBody, StickSlip};
use crate::energy::{EnergyAccount, Power};
use crate::error::ModelError;
use crate::params::{check_in, ParamSet, ParamSpec, Range};
use stickslip_solvers::DenseMatrix;
use stickslip_solvers::{
    Direction, EventSet, HybridSystem, OdeProblem, Result as SolverResult, SolverError, Transition,
};

/// The block-on-belt oscillator; state `(x, v)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Belt {
    /// Mass (kg).
    pub m: f64,
    /// Spring stiffness (N/m).
    pub k: f64,
    /// Damping (N s/m).
    pub c: f64,
    /// Belt speed (m/s).
    pub vdr: f64,
    /// The contact between belt and block (its friction law).
    pub contact: StickSlip,
    mode: ContactMode,
}

impl Belt {
    /// A belt oscillator starting in slip- (the block behind the belt).
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] for a value outside its range in [`specs`]
    /// (the one place the ranges are written): the static limit as `fs`, a Coulomb
    /// law's kinetic force as `fk`, a falling law's rate as `delta`; or a kinetic force
    /// at rest above the static limit.
    pub fn new(m: f64, k: f64, c: f64, vdr: f64, friction: FrictionLaw) -> Result<Self, ModelError> {
        let specs = specs();
        for (key, v) in [("m", m), ("k", k), ("c", c), ("vdr", vdr)] {
            check_in(&specs, key, v)?;
        }
        let fs = friction.static_limit();
        check_in(&specs, "fs", fs)?;
        match friction {
            FrictionLaw::Coulomb { .. } => check_in(&specs, "fk", friction.sliding(0.0))?,
            FrictionLaw::Falling { a, b, .. } => check_in(&specs, "delta", a * b * 1e3)?,
            _ => {}
        }
        let fk = friction.sliding(0.0);
        if fk.is_nan() || fk > fs {
            return Err(ModelError::InvalidValue {
                key: "fk".into(),
                reason: format!("{fk}: kinetic friction must not exceed the static limit fs = {fs}"),
            });
        }
        Ok(Self { m, k, c, vdr, contact: StickSlip::new(friction), mode: ContactMode::SlipMinus })
    }

    /// Every force on the block but friction while it moves with the belt, at
    /// position `x`: the force the contact must hold in stick.
    #[must_use]
    pub fn holding_force(&self, x: f64) -> f64 {
        -(self.c * self.vdr + self.k * x)
    }

    /// The friction force resisting the block's sliding in the current mode at
    /// relative velocity `w` (the contact's `F`; `m v' = -c v - k x - F`), and its
    /// derivative in `v`.
    fn friction_force(&self, x: f64, w: f64) -> (f64, f64) {
        self.contact.force(self.mode, w, self.holding_force(x))
    }
}

/// The belt's account: stored `m v²/2 + k x²/2`; the belt drives the block through
/// the friction force `-F` on it (in stick minus the holding force), putting in
/// `-F vdr`; the damper dissipates `c v²` and the contact `F w` (zero while stuck),
/// so that `dE/dt = -F v - c v² = input - dissipated` in every mode.
impl EnergyAccount for Belt {
    fn stored(&self, _t: f64, y: &[f64]) -> f64 {
        0.5 * (self.m * y[1] * y[1] + self.k * y[0] * y[0])
    }

    fn power(&self, _t: f64, y: &[f64]) -> Power {
        let (x, v) = (y[0], y[1]);
        let w = v - self.vdr;
        let f = self.friction_force(x, w).0;
        Power { input: -f * self.vdr, dissipated: self.c * v * v + f * w }
    }
}

impl Model for Belt {
    fn sliding_body(&self) -> Option<SlidingBody> {
        Some(SlidingBody { position: 0, velocity: 1, surface_speed: self.vdr })
    }
    fn energy_account(&self) -> Option<&dyn EnergyAccount> {
        Some(self)
    }
}

impl OdeProblem for Belt {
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
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        if self.mode == ContactMode::Stick {
            dy[0] = self.vdr;
            dy[1] = 0.0;
            return;
        }
        let (x, v) = (y[0], y[1]);
        let (f, _) = self.friction_force(x, v - self.vdr);
        dy[0] = v;
        dy[1] = (-self.c * v - self.k * x - f) / self.m;
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        if self.mode == ContactMode::Stick {
            return true;
        }
        let (_, dfdv) = self.friction_force(y[0], y[1] - self.vdr);
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = -self.k / self.m;
        jac[(1, 1)] = -(dfdv + self.c) / self.m;
        true
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

impl EventSet for Belt {
    fn event_count(&self) -> usize {
        match self.mode {
            ContactMode::Stick => 2,
            _ => 1,
        }
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        let m = self.event_count();
        g.copy_from_slice(&self.contact.guards(self.mode, y[1] - self.vdr, self.holding_force(y[0]))[..m]);
    }
    fn direction(&self, i: usize) -> Direction {
        StickSlip::direction(self.mode, i)
    }
}

impl HybridSystem for Belt {
    type Mode = ContactMode;

    fn mode(&self) -> ContactMode {
        self.mode
    }

    fn initialize(&mut self, _t: f64, y: &mut [f64]) -> SolverResult<()> {
        if !y.iter().all(|v| v.is_finite()) {
            return Err(SolverError::InvalidProblem("belt: initial state not finite".into()));
        }
        self.mode = self.contact.initial_mode(y[1] - self.vdr, self.holding_force(y[0]));
        if self.mode == ContactMode::Stick {
            y[1] = self.vdr;
        }
        Ok(())
    }

    /// The integrator Jacobian is exact in every column (stick's field is constant).
    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.jacobian(t, y, jac)
    }

    fn transition(&mut self, _t: f64, y: &mut [f64], fired: &[usize]) -> SolverResult<Transition<ContactMode>> {
        let k = fired.first().copied().unwrap_or(0);
        if self.mode != ContactMode::Stick {
            // Relative velocity zero: project onto it exactly, then decide.
            y[1] = self.vdr;
        }
        self.mode = self.contact.after(self.mode, k, self.holding_force(y[0]));
        Ok(Transition::Switch(self.mode))
    }
}

/// Closed-form stick–slip cycle of the undamped Coulomb belt (`c = 0`), derived in
/// `docs/model.md`: durations of slip and stick and the amplitude of `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoulombCycle {
    /// Slip duration `(2π - 2φ)/ω`, `φ = atan(ω (fs - fk) / (k vdr))`.
    pub slip: f64,
    /// Stick duration `2 (fs - fk) / (k vdr)`.
    pub stick: f64,
    /// Amplitude of `x` about `fk/k`: `sqrt(((fs - fk)/k)² + (vdr/ω)²)`.
    pub amplitude: f64,
}

/// The closed-form cycle of the undamped Coulomb belt.
#[must_use]
pub fn coulomb_cycle(m: f64, k: f64, vdr: f64, fs: f64, fk: f64) -> CoulombCycle {
    let w = (k / m).sqrt();
    let a = (fs - fk) / k;
    let b = vdr / w;
    let phi = (a / b).atan();
    CoulombCycle { slip: (2.0 * std::f64::consts::PI - 2.0 * phi) / w, stick: 2.0 * a / vdr, amplitude: a.hypot(b) }
}

/// One line for `paper-repro list`.
pub const SUMMARY: &str = "block on a moving belt (m x'' + c x' + k x = F(vdr - x')), exact stick-slip; \
    Coulomb (closed form for c = 0) or falling friction";

/// The `--set` keys of the belt model (SI units) with their ranges: wide physical
/// bounds (a milligram to a thousand tonnes, belt speeds up to 1 km/s, forces and
/// stiffnesses up to 1e9) that keep the spring, damper and friction forces and the
/// energy far from overflow.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    let force = Range::closed(0.0, 1e9);
    vec![
        ParamSpec::choice(
            "friction",
            "coulomb",
            &["coulomb", "falling"],
            "coulomb (static fs, kinetic fk) or falling (fs / (1 + delta |v_rel|))",
        ),
        ParamSpec::number("m", 1.0, "kg", Range::closed(1e-6, 1e6), "block mass"),
        ParamSpec::number("k", 100.0, "N/m", Range::closed(1e-6, 1e9), "spring stiffness"),
        ParamSpec::number("c", 0.0, "N s/m", Range::closed(0.0, 1e9), "damping"),
        ParamSpec::number("fs", 2.0, "N", force, "static friction limit"),
        ParamSpec::number("fk", 1.0, "N", force, "kinetic friction (coulomb)"),
        ParamSpec::number("delta", 3.0, "s/m", Range::closed(0.0, 1e6), "decay rate of the falling law"),
        ParamSpec::number("vdr", 0.05, "m/s", Range::closed(-1e3, 1e3), "belt speed"),
        ParamSpec::number("t_end", 4.0, "s", Range::above(0.0, 1e7), "end time"),
    ]
}

/// Default absolute tolerance of the belt as a multiple of rtol: displacements of
/// order 1e-2 m and velocities of order 5e-2 m/s at the defaults.
pub const BELT_ATOL_SCALE: f64 = 1e-2;

/// Builds the belt from `--set` settings; the block starts at rest at the spring's
/// rest position (so it slips first).
///
/// # Errors
/// A bad value, with its key.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let friction = set.choice("friction")?;
    let (m, k, c, fs) = (set.number("m")?, set.number("k")?, set.number("c")?, set.number("fs")?);
    // Both laws' keys are read (and so recorded), whichever law is chosen.
    let (fk, delta) = (set.number("fk")?, set.number("delta")?);
    let law = if friction == "coulomb" { FrictionLaw::coulomb(fs, fk) } else { FrictionLaw::falling(fs, delta) };
    let vdr = set.number("vdr")?;
    let t_end = set.number("t_end")?;
    let belt = Belt::new(m, k, c, vdr, law)?;
    Ok(ModelInstance {
        name: "belt",
        problem: Box::new(belt),
        t0: 0.0,
        y0: vec![0.0, 0.0],
        t_end,
        state_names: vec!["x".into(), "v".into()],
        parameters: Vec::new(),
        reference: None,
        sliding_velocity: Some(1),
        atol_scale: vec![BELT_ATOL_SCALE; 2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `dE/dt = input - dissipated` pointwise in every mode and for both laws
    /// (central differences along the flow: the identity derived in the
    /// `EnergyAccount` impl), and the contact dissipates nothing while stuck.
    #[test]
    fn energy_balance_holds_in_every_mode() {
        for friction in [FrictionLaw::coulomb(2.0, 1.0), FrictionLaw::falling(2.0, 3.0)] {
            let mut belt = Belt::new(1.0, 100.0, 0.3, 0.05, friction).unwrap();
            for (mode, v) in [(ContactMode::SlipMinus, 0.02), (ContactMode::SlipPlus, 0.09), (ContactMode::Stick, 0.05)]
            {
                belt.mode = mode;
                let y = [0.013, v];
                let mut dy = [0.0; 2];
                belt.rhs(0.0, &y, &mut dy);
                let h = 1e-7;
                let e = |s: f64| belt.stored(0.0, &[y[0] + s * dy[0], y[1] + s * dy[1]]);
                let de = (e(h) - e(-h)) / (2.0 * h);
                let p = belt.power(0.0, &y);
                assert!((de - (p.input - p.dissipated)).abs() < 1e-9, "{friction:?} {mode:?}: {de} vs {p:?}");
                assert!(p.dissipated >= 0.0);
                if mode == ContactMode::Stick {
                    assert_eq!(p.dissipated, 0.3 * v * v);
                }
            }
        }
    }
}
