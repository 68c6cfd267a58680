//! Block on a moving belt: `m x'' + c x' + k x = F(v_belt - x')`, the classic
//! stick–slip oscillator with closed-form answers (derived in `docs/model.md`).
//!
//! A hybrid system with modes `slip+` (belt faster than block, friction pushes the
//! block forward), `slip-` and `stick` (the block moves with the belt: `x' = vdr`
//! exactly, `v = vdr` frozen). Stick holds while the holding force `c vdr + k x`
//! stays within the static limit `fs`; slip ends when the relative velocity reaches
//! zero, and the block sticks if the holding force is within the limit there.

use crate::catalog::ModelInstance;
use crate::contact::{ContactMode, Model, SlidingBody};
use crate::energy::{EnergyAccount, Power};
use crate::error::ModelError;
use crate::params::{check_in, ParamSet, ParamSpec, Range};
use stickslip_solvers::DenseMatrix;
use stickslip_solvers::{
    Direction, EventSet, HybridSystem, OdeProblem, Result as SolverResult, SolverError, Transition,
};

/// The friction law between belt and block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BeltFriction {
    /// Static limit `fs`, constant kinetic force `fk <= fs`.
    Coulomb {
        /// Static limit (N).
        fs: f64,
        /// Kinetic force (N).
        fk: f64,
    },
    /// `fs / (1 + delta |v_rel|)`, static limit `fs`.
    Falling {
        /// Static limit (N).
        fs: f64,
        /// Decay rate (s/m).
        delta: f64,
    },
}

impl BeltFriction {
    fn static_limit(&self) -> f64 {
        match *self {
            BeltFriction::Coulomb { fs, .. } | BeltFriction::Falling { fs, .. } => fs,
        }
    }

    /// Kinetic force magnitude at relative speed `s >= 0` and its derivative in `s`.
    fn kinetic(&self, s: f64) -> (f64, f64) {
        match *self {
            BeltFriction::Coulomb { fk, .. } => (fk, 0.0),
            BeltFriction::Falling { fs, delta } => {
                let d = 1.0 + delta * s;
                (fs / d, -fs * delta / (d * d))
            }
        }
    }
}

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
    /// Friction law.
    pub friction: BeltFriction,
    mode: ContactMode,
}

impl Belt {
    /// A belt oscillator starting in slip+.
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] for a value outside its range in [`specs`]
    /// (the one place the ranges are written), or `fk > fs`.
    pub fn new(m: f64, k: f64, c: f64, vdr: f64, friction: BeltFriction) -> Result<Self, ModelError> {
        let specs = specs();
        for (key, v) in [("m", m), ("k", k), ("c", c), ("vdr", vdr)] {
            check_in(&specs, key, v)?;
        }
        match friction {
            BeltFriction::Coulomb { fs, fk } => {
                check_in(&specs, "fs", fs)?;
                check_in(&specs, "fk", fk)?;
                if fk > fs {
                    return Err(ModelError::InvalidValue {
                        key: "fk".into(),
                        reason: format!("{fk}: kinetic friction must not exceed the static limit fs = {fs}"),
                    });
                }
            }
            BeltFriction::Falling { fs, delta } => {
                check_in(&specs, "fs", fs)?;
                check_in(&specs, "delta", delta)?;
            }
        }
        Ok(Self { m, k, c, vdr, friction, mode: ContactMode::SlipPlus })
    }

    /// Force the friction must supply to keep the block on the belt at position `x`.
    #[must_use]
    pub fn holding_force(&self, x: f64) -> f64 {
        self.c * self.vdr + self.k * x
    }

    /// Friction force on the block in the current mode at relative velocity `vr`,
    /// and its derivative with respect to the block velocity.
    fn friction_force(&self, vr: f64) -> (f64, f64) {
        match self.mode {
            ContactMode::SlipPlus => {
                let (f, df) = self.friction.kinetic(vr.max(0.0));
                (f, -df)
            }
            ContactMode::SlipMinus => {
                let (f, df) = self.friction.kinetic((-vr).max(0.0));
                (-f, -df)
            }
            _ => (0.0, 0.0),
        }
    }

    /// The mode entered at relative velocity zero, from the holding force there.
    fn mode_at_zero_speed(&self, x: f64) -> ContactMode {
        let f = self.holding_force(x);
        let fs = self.static_limit_force();
        if f > fs {
            ContactMode::SlipPlus
        } else if f < -fs {
            ContactMode::SlipMinus
        } else {
            ContactMode::Stick
        }
    }

    fn static_limit_force(&self) -> f64 {
        self.friction.static_limit()
    }
}

/// The belt's account: stored `m v²/2 + k x²/2`; the belt drives the block through
/// the friction force `f` (in stick the holding force), putting in `f vdr`; the
/// damper dissipates `c v²` and the contact `f (vdr - v)` (zero while stuck), so
/// that `dE/dt = f v - c v² = input - dissipated` in every mode.
impl EnergyAccount for Belt {
    fn stored(&self, _t: f64, y: &[f64]) -> f64 {
        0.5 * (self.m * y[1] * y[1] + self.k * y[0] * y[0])
    }

    fn power(&self, _t: f64, y: &[f64]) -> Power {
        let (x, v) = (y[0], y[1]);
        let f = match self.mode {
            ContactMode::Stick => self.holding_force(x),
            _ => self.friction_force(self.vdr - v).0,
        };
        Power { input: f * self.vdr, dissipated: self.c * v * v + f * (self.vdr - v) }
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
        let (f, _) = self.friction_force(self.vdr - v);
        dy[0] = v;
        dy[1] = (f - self.c * v - self.k * x) / self.m;
    }
    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        if self.mode == ContactMode::Stick {
            return true;
        }
        let (_, dfdv) = self.friction_force(self.vdr - y[1]);
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = -self.k / self.m;
        jac[(1, 1)] = (dfdv - self.c) / self.m;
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
        match self.mode {
            // Slip ends when the relative velocity vdr - v reaches zero.
            ContactMode::SlipPlus => g[0] = self.vdr - y[1],
            // The belt uses only slip+, slip- and stick.
            ContactMode::SlipMinus | ContactMode::SlipMinusHeld | ContactMode::PlateauMinus => g[0] = y[1] - self.vdr,
            ContactMode::SlipPlusHeld | ContactMode::PlateauPlus | ContactMode::Smooth => g[0] = self.vdr - y[1],
            // Stick ends when the holding force reaches either static limit.
            ContactMode::Stick => {
                let f = self.holding_force(y[0]);
                let fs = self.static_limit_force();
                g[0] = f - fs;
                g[1] = -f - fs;
            }
        }
    }
    fn direction(&self, _i: usize) -> Direction {
        match self.mode {
            ContactMode::Stick => Direction::Rising,
            _ => Direction::Falling,
        }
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
        let vr = self.vdr - y[1];
        self.mode = if vr > 0.0 {
            ContactMode::SlipPlus
        } else if vr < 0.0 {
            ContactMode::SlipMinus
        } else {
            let m = self.mode_at_zero_speed(y[0]);
            if m == ContactMode::Stick {
                y[1] = self.vdr;
            }
            m
        };
        Ok(())
    }

    /// The integrator Jacobian is exact in every column (stick's field is constant).
    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.jacobian(t, y, jac)
    }

    fn transition(&mut self, _t: f64, y: &mut [f64], fired: &[usize]) -> SolverResult<Transition<ContactMode>> {
        let next = match self.mode {
            ContactMode::Stick => {
                if fired.contains(&0) {
                    ContactMode::SlipPlus
                } else {
                    ContactMode::SlipMinus
                }
            }
            _ => {
                // Relative velocity zero: project onto it exactly, then decide.
                y[1] = self.vdr;
                self.mode_at_zero_speed(y[0])
            }
        };
        self.mode = next;
        Ok(Transition::Switch(next))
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
    let law =
        if friction == "coulomb" { BeltFriction::Coulomb { fs, fk } } else { BeltFriction::Falling { fs, delta } };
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
        for friction in [BeltFriction::Coulomb { fs: 2.0, fk: 1.0 }, BeltFriction::Falling { fs: 2.0, delta: 3.0 }] {
            let mut belt = Belt::new(1.0, 100.0, 0.3, 0.05, friction).unwrap();
            for (mode, v) in [(ContactMode::SlipPlus, 0.02), (ContactMode::SlipMinus, 0.09), (ContactMode::Stick, 0.05)]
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
