//! Block on a moving belt: `m x'' + c x' + k x = F(v_belt - x')`, the classic
//! stick–slip oscillator with closed-form answers (derived in `docs/model.md`).
//!
//! A hybrid system with modes `slip+` (belt faster than block, friction pushes the
//! block forward), `slip-` and `stick` (the block moves with the belt: `x' = vdr`
//! exactly, `v = vdr` frozen). Stick holds while the holding force `c vdr + k x`
//! stays within the static limit `fs`; slip ends when the relative velocity reaches
//! zero, and the block sticks if the holding force is within the limit there.

use crate::catalog::ModelInstance;
use crate::contact::ContactMode;
use crate::error::ModelError;
use crate::params::{check, ParamSet, ParamSpec, ParamValue};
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
    /// [`ModelError::InvalidValue`] for non-finite values, non-positive mass or
    /// stiffness, negative damping or friction, or `fk > fs`.
    pub fn new(m: f64, k: f64, c: f64, vdr: f64, friction: BeltFriction) -> Result<Self, ModelError> {
        let bad = |key: &str, reason: &str| Err(ModelError::InvalidValue { key: key.into(), reason: reason.into() });
        for (key, v) in [("m", m), ("k", k), ("c", c), ("vdr", vdr)] {
            if !v.is_finite() {
                return bad(key, "must be finite");
            }
        }
        if m <= 0.0 {
            return bad("m", "must be > 0");
        }
        if k <= 0.0 {
            return bad("k", "must be > 0");
        }
        if c < 0.0 {
            return bad("c", "must be >= 0");
        }
        match friction {
            BeltFriction::Coulomb { fs, fk } => {
                if !(fs.is_finite() && fk.is_finite()) || fs < 0.0 || fk < 0.0 {
                    return bad("fs", "friction forces must be finite and >= 0");
                }
                if fk > fs {
                    return bad("fk", "kinetic friction must not exceed the static limit fs");
                }
            }
            BeltFriction::Falling { fs, delta } => {
                if !(fs.is_finite() && delta.is_finite()) || fs < 0.0 || delta < 0.0 {
                    return bad("delta", "fs and delta must be finite and >= 0");
                }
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

    /// Energy account rates at `(x, v)`: (power put in by the belt's friction force,
    /// power dissipated by the damper). Stored energy is `m v²/2 + k x²/2`, so
    /// `d/dt stored = input - damper` in every mode.
    #[must_use]
    pub fn power(&self, y: &[f64]) -> (f64, f64) {
        self.power_in(self.mode, y)
    }

    /// Stored energy `m v²/2 + k x²/2` \[J\] at `(x, v)`.
    #[must_use]
    pub fn energy(&self, y: &[f64]) -> f64 {
        0.5 * (self.m * y[1] * y[1] + self.k * y[0] * y[0])
    }

    /// [`Belt::power`] as it is in `mode` (for states sampled in an earlier mode).
    #[must_use]
    pub fn power_in(&self, mode: ContactMode, y: &[f64]) -> (f64, f64) {
        let b = Self { mode, ..self.clone() };
        b.power_current(y)
    }

    fn power_current(&self, y: &[f64]) -> (f64, f64) {
        let (x, v) = (y[0], y[1]);
        let f = match self.mode {
            ContactMode::Stick => self.holding_force(x),
            _ => self.friction_force(self.vdr - v).0,
        };
        (f * v, self.c * v * v)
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

fn num(key: &'static str, default: f64, unit: &'static str, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default: ParamValue::Number(default), unit, doc }
}

/// The `--set` keys of the belt model (SI units).
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec {
            key: "friction",
            default: ParamValue::Text("coulomb".into()),
            unit: "",
            doc: "coulomb (static fs, kinetic fk) or falling (fs / (1 + delta |v_rel|))",
        },
        num("m", 1.0, "kg", "block mass"),
        num("k", 100.0, "N/m", "spring stiffness"),
        num("c", 0.0, "N s/m", "damping"),
        num("fs", 2.0, "N", "static friction limit"),
        num("fk", 1.0, "N", "kinetic friction (coulomb)"),
        num("delta", 3.0, "s/m", "decay rate of the falling law"),
        num("vdr", 0.05, "m/s", "belt speed"),
        num("t_end", 4.0, "s", "end time"),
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
    let friction = set.choice("friction", &["coulomb", "falling"])?;
    let m = set.number("m", check::positive)?;
    let k = set.number("k", check::positive)?;
    let c = set.number("c", check::non_negative)?;
    let fs = set.number("fs", check::non_negative)?;
    let law = if friction == "coulomb" {
        BeltFriction::Coulomb { fs, fk: set.number("fk", check::non_negative)? }
    } else {
        BeltFriction::Falling { fs, delta: set.number("delta", check::non_negative)? }
    };
    let vdr = set.number("vdr", check::any)?;
    let t_end = set.number("t_end", check::positive)?;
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
