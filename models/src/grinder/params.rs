//! Parameters of the grinder model (paper, section 4, and DESIGN 4.1/4.2), in SI
//! units except where the paper's empirical laws are defined in other units (the
//! friction coefficients `A`, `B` act on velocity in mm/s; the constants of the
//! cutting law, eq. 3, are in the paper's mm-based units because that law is
//! dimensionally inhomogeneous). See `docs/model.md` for the derivation.

use crate::contact::friction::FrictionLaw;
use crate::error::ModelError;
use crate::grinder::cutting::CuttingLaw;
use crate::params::check_in;
use serde::{Deserialize, Serialize};

/// Which set of equations: the idle table (eq. 1) or the table while grinding (eq. 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Phase I: idle movement, no cutting force (states x1, v1, x2, v2).
    #[serde(rename = "1")]
    One,
    /// Phase II: the cutting force engages at `t1` (adds work point and wheel).
    #[serde(rename = "2")]
    Two,
}

impl Phase {
    /// The command-line spelling (`"1"` or `"2"`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::One => "1",
            Phase::Two => "2",
        }
    }
}

/// The factor on the cutting force from `t1` on: eq. 5's ramp or a held level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RampShape {
    /// `2 atan(t - t1) / pi` (eq. 5).
    Atan,
    /// `ramp_level`, constant: an autonomous grinding model with steady sliding
    /// and periodic orbits.
    Hold,
}

impl RampShape {
    /// Every accepted spelling.
    pub const NAMES: [&'static str; 2] = ["atan", "hold"];

    /// The command-line spelling.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            RampShape::Atan => "atan",
            RampShape::Hold => "hold",
        }
    }

    /// Parses a command-line spelling.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "atan" => Some(RampShape::Atan),
            "hold" => Some(RampShape::Hold),
            _ => None,
        }
    }
}

/// The friction law of the slideway (DESIGN 4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionKind {
    /// The paper's eq. 4: `F0 / (1 + A B v)` (v in mm/s) while accelerating, held at
    /// its value at the last velocity maximum while decelerating (modes of
    /// [`crate::grinder::hybrid`]).
    Paper,
    /// Memoryless falling law `F0 / (1 + A B |v|)`.
    Falling,
    /// Coulomb: static `mu_s Fn`, kinetic `mu_k Fn`.
    Coulomb,
    /// Stribeck: `Fc + (Fs - Fc) exp(-(v/vs)^2) + sigma2 v`.
    Stribeck,
}

impl FrictionKind {
    /// Every accepted spelling.
    pub const NAMES: [&'static str; 4] = ["paper", "falling", "coulomb", "stribeck"];

    /// The command-line spelling.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            FrictionKind::Paper => "paper",
            FrictionKind::Falling => "falling",
            FrictionKind::Coulomb => "coulomb",
            FrictionKind::Stribeck => "stribeck",
        }
    }

    /// Parses a command-line spelling.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "paper" => Some(FrictionKind::Paper),
            "falling" => Some(FrictionKind::Falling),
            "coulomb" => Some(FrictionKind::Coulomb),
            "stribeck" => Some(FrictionKind::Stribeck),
            _ => None,
        }
    }
}

/// How the wheel–workpiece contact is modelled in phase II (DESIGN 4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// Massless work point: semi-explicit index-1 DAE (the paper's model; default).
    Dae,
    /// Work point with a small mass `m3`: a very stiff ODE.
    Regularized,
    /// Rigid contact `k3 -> infinity` (`x3 = x4`).
    Rigid,
}

impl Formulation {
    /// Every accepted spelling.
    pub const NAMES: [&'static str; 3] = ["dae", "regularized", "rigid"];

    /// The command-line spelling.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Formulation::Dae => "dae",
            Formulation::Regularized => "regularized",
            Formulation::Rigid => "rigid",
        }
    }

    /// Parses a command-line spelling.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "dae" => Some(Formulation::Dae),
            "regularized" => Some(Formulation::Regularized),
            "rigid" => Some(Formulation::Rigid),
            _ => None,
        }
    }
}

/// How the slideway contact is modelled (`contact=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactKind {
    /// Exact stick/slip: a hybrid system with stick, slip and (for the paper's law)
    /// held and plateau modes (default).
    Exact,
    /// The smooth regularised law `tanh(v / v_reg) S(...)`: always sliding (for
    /// comparison).
    Smooth,
}

impl ContactKind {
    /// Every accepted spelling.
    pub const NAMES: [&'static str; 2] = ["exact", "smooth"];

    /// The command-line spelling.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            ContactKind::Exact => "exact",
            ContactKind::Smooth => "smooth",
        }
    }

    /// Parses a command-line spelling.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "exact" => Some(ContactKind::Exact),
            "smooth" => Some(ContactKind::Smooth),
            _ => None,
        }
    }
}

/// The constants of the cutting law, eq. 3 of the paper, in the paper's units.
///
/// Eq. 3 is empirical and not dimensionally homogeneous (with the printed
/// exponents its right-hand side has the unit N/mm), so it must be evaluated in
/// the units it was fitted in: lengths in mm, the in-feed speed in mm/s, the
/// wheel speed in m/s; the number that comes out is the force in N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CuttingConstants {
    /// Width of the grinding wheel `b_s` \[mm\].
    pub bs: f64,
    /// Constant `K` \[N\].
    pub k: f64,
    /// Density of static points at depth 1, `C_st1` \[mm^-3\].
    pub c: f64,
    /// Exponent `gamma` \[-\].
    pub gamma: f64,
    /// Thickness of the cutting layer `a` \[mm\].
    pub a: f64,
    /// Peripheral speed of the wheel `v_s` \[m/s\].
    pub vs: f64,
    /// Wheel diameter `D` \[mm\].
    pub d: f64,
    /// Exponent `epsilon` \[-\]; the force grows as `v^(2 eps - 1)`.
    pub eps: f64,
    /// Below this relative speed \[m/s, SI\] the power law is replaced by an odd
    /// quintic with the same value, slope and curvature at `v_eps`, so that the law
    /// has a finite slope at zero (see [`crate::grinder::cutting`]).
    pub v_eps: f64,
}

impl Default for CuttingConstants {
    fn default() -> Self {
        Self { bs: 20.0, k: 7.0, c: 8000.0, gamma: 1.0, a: 0.5, vs: 30.0, d: 200.0, eps: 0.8, v_eps: 1e-6 }
    }
}

/// Every parameter of the grinder model. Values are SI unless stated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrinderParams {
    /// Phase I (idle) or II (grinding).
    pub phase: Phase,
    /// Friction law of the slideway.
    pub friction: FrictionKind,
    /// Contact formulation in phase II.
    pub formulation: Formulation,
    /// Slideway contact: exact stick/slip or smooth friction.
    pub contact: ContactKind,
    /// Table mass \[kg\] (paper: 208).
    pub m1: f64,
    /// Workpiece (with chuck) mass \[kg\] (paper: 2).
    pub m2: f64,
    /// Work-point mass of the `regularized` formulation \[kg\] (not in the paper; small).
    pub m3: f64,
    /// Wheel (with spindle) mass \[kg\] (paper: 4).
    pub m4: f64,
    /// Feed-drive damping \[N s/m\] (paper: 0.15e6).
    pub c1: f64,
    /// Chuck damping \[N s/m\] (paper: 10e6).
    pub c2: f64,
    /// Wheel bearing damping \[N s/m\] (paper: 30e6).
    pub c4: f64,
    /// Feed-drive stiffness \[N/m\] (paper: 20e6).
    pub k1: f64,
    /// Chuck stiffness \[N/m\] (paper: 1000e6).
    pub k2: f64,
    /// Wheel–workpiece contact stiffness \[N/m\] (paper: 5000e6).
    pub k3: f64,
    /// Spindle (bearing unit) stiffness \[N/m\] (paper: 5000e6).
    pub k4: f64,
    /// Carriage velocity \[m/s\] (paper: 1 mm/s).
    pub v0: f64,
    /// Initial strain of the carriage spring \[m\] (paper: 0.005 mm).
    pub x0: f64,
    /// Normal force on the slideway \[N\] (paper: 2040.5).
    pub fn_: f64,
    /// Static friction force `F0` \[N\] (not printed in the paper; default 1200).
    pub f0: f64,
    /// Friction coefficient `A` of eq. 4 \[-\] (paper: 0.23).
    pub fric_a: f64,
    /// Friction coefficient `B` of eq. 4 \[s/mm\]: `A B v` with v in mm/s (paper: 1.033).
    pub fric_b: f64,
    /// Coulomb static coefficient \[-\].
    pub mu_s: f64,
    /// Coulomb kinetic coefficient \[-\] (`<= mu_s`).
    pub mu_k: f64,
    /// Stribeck Coulomb level `Fc` \[N\].
    pub fc: f64,
    /// Stribeck static level `Fs` \[N\] (`>= Fc`).
    pub fs: f64,
    /// Stribeck velocity `vs` \[m/s\].
    pub vs: f64,
    /// Stribeck viscous coefficient `sigma2` \[N s/m\].
    pub sigma2: f64,
    /// Velocity scale of the smooth regularisation `tanh(v/v_reg)` of the friction
    /// law near `v = 0` \[m/s\] (`contact=smooth` only).
    pub v_reg: f64,
    /// Constants of the cutting law (eq. 3), paper units.
    pub cutting: CuttingConstants,
    /// Start of the cutting force (ramp `2 atan(t - t1)/pi` for `t >= t1`) \[s\].
    pub t1: f64,
    /// The factor on the cutting force from `t1` on.
    pub ramp: RampShape,
    /// The held factor for `ramp = hold` \[-\].
    pub ramp_level: f64,
    /// Default end of the simulation \[s\].
    pub t_end: f64,
}

/// Default start of cutting \[s\]: six complete stick–slip cycles of phase I
/// (first slip at 0.053 s, period 0.0241 s at the defaults, measured) run before
/// grinding starts, as in the paper's Fig. 8, where the idle stick–slip is seen
/// first and dies out once the cutting force has built up.
pub const DEFAULT_T1: f64 = 0.2;

/// Default held ramp level: the ramp of eq. 5 at 0.1 s of cutting, where the
/// critical-velocity protocol's phase-II window starts (`docs/results.md` §2).
pub const DEFAULT_RAMP_LEVEL: f64 = 0.063;

/// Default end time \[s\]: in phase I about 18 stick–slip periods after the first
/// slip (exact falling law: period 0.02417 s); in phase II 0.3 s of cutting, enough
/// for the stick–slip to die out (exact falling law: last slip at 0.281 s, ramp
/// 0.05; smooth model: near 0.32 s) and the table to slide steadily at about
/// 0.97 mm/s (a little below v0 while the ramp still grows), so that the phase-II
/// summary is null (no periodic motion at the end) while phase I has a cycle.
pub const DEFAULT_T_END: f64 = 0.5;

impl Default for GrinderParams {
    fn default() -> Self {
        Self {
            phase: Phase::One,
            // Not `Paper`: with the memory branch of eq. 4 and the paper's drive damping
            // there is no sustained stick-slip (docs/model.md 1.4 and 1.12), so the
            // paper's Figs. 5 and 7 could not be reproduced by default.
            friction: FrictionKind::Falling,
            formulation: Formulation::Dae,
            contact: ContactKind::Exact,
            m1: 208.0,
            m2: 2.0,
            m3: 1e-6,
            m4: 4.0,
            c1: 0.15e6,
            c2: 10e6,
            c4: 30e6,
            k1: 20e6,
            k2: 1000e6,
            k3: 5000e6,
            k4: 5000e6,
            v0: 1e-3,
            x0: 5e-6,
            fn_: 2040.5,
            f0: 1200.0,
            fric_a: 0.23,
            fric_b: 1.033,
            mu_s: 0.59,
            mu_k: 0.47,
            fc: 800.0,
            fs: 1200.0,
            vs: 1.5e-3,
            sigma2: 1e4,
            v_reg: 1e-6,
            cutting: CuttingConstants::default(),
            t1: DEFAULT_T1,
            ramp: RampShape::Atan,
            ramp_level: DEFAULT_RAMP_LEVEL,
            t_end: DEFAULT_T_END,
        }
    }
}

/// Smallest admissible force of the cutting law at 1 mm/s \[N\]: below it the
/// cutting force is negligible against any friction force of the model, and the
/// inverse law `(F / K_c)^(1/p)` overflows.
pub const MIN_KC: f64 = 1e-6;
/// Largest admissible cutting force \[N\] (the same bound as every force
/// parameter of the grinder, some 5e4 times the paper's normal force).
pub const MAX_CUTTING_FORCE: f64 = 1e8;
/// The keys that make up the cutting law.
const CUTTING_KEYS: &str = "cut_bs, cut_k, cut_c, cut_gamma, cut_a, cut_vs, cut_d, cut_eps, v0";

fn bad(key: &str, value: f64, reason: &str) -> ModelError {
    ModelError::InvalidValue { key: key.to_string(), reason: format!("{value}: {reason}") }
}

impl GrinderParams {
    /// The slideway's friction law selected by `friction`, with its constants.
    #[must_use]
    pub fn friction_law(&self) -> FrictionLaw {
        match self.friction {
            FrictionKind::Paper => FrictionLaw::Paper { f0: self.f0, a: self.fric_a, b: self.fric_b },
            FrictionKind::Falling => FrictionLaw::Falling { f0: self.f0, a: self.fric_a, b: self.fric_b },
            FrictionKind::Coulomb => FrictionLaw::Coulomb { mu_s: self.mu_s, mu_k: self.mu_k, fn_: self.fn_ },
            FrictionKind::Stribeck => {
                FrictionLaw::Stribeck { fc: self.fc, fs: self.fs, vs: self.vs, sigma2: self.sigma2 }
            }
        }
    }

    /// Checks every value against its range in [`crate::grinder::specs`] (the one
    /// place the ranges are written), then the relations between values:
    /// `mu_k <= mu_s`, `Fc <= Fs`, and the cutting law of eq. 3, a product of eight
    /// constants raised to powers, whose force at 1 mm/s (`K_c`, 1146.7 N at the
    /// paper's values) must lie in `[MIN_KC, MAX_CUTTING_FORCE]` and whose force at
    /// the working point (the feed `v0`) must not exceed `MAX_CUTTING_FORCE`: a
    /// `K_c` that under- or overflows makes the work-point balance of phase II
    /// meaningless (the inverse law divides by `K_c`).
    ///
    /// # Errors
    /// [`ModelError::InvalidValue`] naming the first offending key (as spelt on the
    /// command line) and why, or [`ModelError::Combination`].
    pub fn validate(&self) -> Result<(), ModelError> {
        let specs = crate::grinder::specs();
        let c = &self.cutting;
        let all: [(&str, f64); 36] = [
            ("m1", self.m1),
            ("m2", self.m2),
            ("m3", self.m3),
            ("m4", self.m4),
            ("c1", self.c1),
            ("c2", self.c2),
            ("c4", self.c4),
            ("k1", self.k1),
            ("k2", self.k2),
            ("k3", self.k3),
            ("k4", self.k4),
            ("v0", self.v0),
            ("x0", self.x0),
            ("fn", self.fn_),
            ("f0", self.f0),
            ("fric_a", self.fric_a),
            ("fric_b", self.fric_b),
            ("mu_s", self.mu_s),
            ("mu_k", self.mu_k),
            ("fc", self.fc),
            ("fs", self.fs),
            ("vs", self.vs),
            ("sigma2", self.sigma2),
            ("v_reg", self.v_reg),
            ("cut_bs", c.bs),
            ("cut_k", c.k),
            ("cut_c", c.c),
            ("cut_gamma", c.gamma),
            ("cut_a", c.a),
            ("cut_vs", c.vs),
            ("cut_d", c.d),
            ("cut_eps", c.eps),
            ("cut_v_eps", c.v_eps),
            ("t1", self.t1),
            ("ramp_level", self.ramp_level),
            ("t_end", self.t_end),
        ];
        for (key, v) in all {
            check_in(&specs, key, v)?;
        }
        if self.mu_k > self.mu_s {
            return Err(bad("mu_k", self.mu_k, &format!("must be <= mu_s = {}", self.mu_s)));
        }
        if self.fc > self.fs {
            return Err(bad("fc", self.fc, &format!("must be <= fs = {}", self.fs)));
        }
        let law = CuttingLaw::new(c);
        let combination = |reason: String| ModelError::Combination { keys: CUTTING_KEYS.into(), reason };
        if !(law.kc >= MIN_KC && law.kc <= MAX_CUTTING_FORCE) {
            return Err(combination(format!(
                "the cutting force at 1 mm/s, K_c = {:e} N, must lie in [{MIN_KC:e}, {MAX_CUTTING_FORCE:e}] N",
                law.kc
            )));
        }
        let at_feed = law.force(self.v0);
        if !(at_feed.is_finite() && at_feed <= MAX_CUTTING_FORCE) {
            return Err(combination(format!(
                "the cutting force at the feed v0 = {} m/s is {at_feed:e} N, above {MAX_CUTTING_FORCE:e} N",
                self.v0
            )));
        }
        Ok(())
    }

    /// Linear-stability threshold of steady sliding for the `A B` laws: steady
    /// sliding at `v0` is unstable when the negative friction slope exceeds the drive
    /// damping, `F0 A B / (1 + A B v0)^2 > c1` in mm/s units, i.e. when
    /// `F0 > c1 (1 + A B v0)^2 / (A B)`. Returns that `F0` \[N\] (about 967 N at the
    /// paper's values; derived in `docs/model.md`).
    #[must_use]
    pub fn stability_threshold_f0(&self) -> f64 {
        let ab = self.fric_a * self.fric_b; // s/mm
        let v0_mm = self.v0 * 1e3;
        let c1_mm = self.c1 * 1e-3; // N per mm/s
        c1_mm * (1.0 + ab * v0_mm).powi(2) / ab
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(e: ModelError) -> String {
        match e {
            ModelError::InvalidValue { key, .. } => key,
            other => panic!("unexpected error {other:?}"),
        }
    }

    #[test]
    fn defaults_validate() {
        GrinderParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_nan_f0() {
        let p = GrinderParams { f0: f64::NAN, ..GrinderParams::default() };
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        assert_eq!(key_of(e), "f0");
    }

    #[test]
    fn rejects_negative_mass() {
        let p = GrinderParams { m2: -2.0, ..GrinderParams::default() };
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("must lie in [0.001, 1e6] kg"), "{e}");
        assert_eq!(key_of(e), "m2");
    }

    #[test]
    fn rejects_mu_k_above_mu_s() {
        let p = GrinderParams { mu_s: 0.4, mu_k: 0.5, ..GrinderParams::default() };
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("mu_s"), "{e}");
        assert_eq!(key_of(e), "mu_k");
    }

    #[test]
    fn rejects_other_bad_values() {
        let d = GrinderParams::default;
        assert_eq!(key_of(GrinderParams { c2: -1.0, ..d() }.validate().unwrap_err()), "c2");
        assert_eq!(key_of(GrinderParams { k3: 0.0, ..d() }.validate().unwrap_err()), "k3");
        assert_eq!(key_of(GrinderParams { fc: 2000.0, ..d() }.validate().unwrap_err()), "fc");
        assert_eq!(key_of(GrinderParams { t1: f64::INFINITY, ..d() }.validate().unwrap_err()), "t1");
        let mut p = d();
        p.cutting.eps = 0.5;
        assert_eq!(key_of(p.validate().unwrap_err()), "cut_eps");
    }

    #[test]
    fn cutting_laws_that_under_or_overflow_are_refused() {
        let d = GrinderParams::default;
        // gamma = -100 made C^gamma = 8000^-100 underflow to 0, K_c = 0, and the
        // work-point Newton of phase II panicked on NaN brackets; gamma = 1000
        // overflowed. Both are outside gamma's range [0, 3].
        for gamma in [-100.0, -10.0, 1000.0] {
            let mut p = d();
            p.cutting.gamma = gamma;
            assert_eq!(key_of(p.validate().unwrap_err()), "cut_gamma", "{gamma}");
        }
        // In-range constants whose product is out of range: C^gamma = (1e9)^3 instead
        // of 8000^1 gives K_c = 1146.7 * 1e27 / 8000 = 1.4e26 N > 1e8 N.
        let mut p = d();
        p.cutting.c = 1e9;
        p.cutting.gamma = 3.0;
        let e = p.validate().unwrap_err();
        assert!(matches!(e, ModelError::Combination { .. }), "{e}");
        assert!(e.to_string().contains("K_c"), "{e}");
        // Tiny constants: K_c = 1146.7 * (1e-9 / 7) * (1e-6 / 20) = 8e-15 N < 1e-6 N.
        let mut p = d();
        p.cutting.k = 1e-9;
        p.cutting.bs = 1e-6;
        assert!(matches!(p.validate().unwrap_err(), ModelError::Combination { .. }));
        // The force at the feed: K_c = 1146.7 N at 1 mm/s grows as v^0.6; at the
        // largest feed 1 m/s it is 1146.7 * 1000^0.6 = 7.2e4 N, admissible, while
        // K_c = 5e7 N (cut_k = 7 * 5e7 / 1146.7) gives 3.2e9 N at 1 m/s.
        let mut p = GrinderParams { v0: 1.0, ..d() };
        p.validate().unwrap();
        p.cutting.k = 7.0 * 5e7 / 1146.7;
        assert!(p.validate().unwrap_err().to_string().contains("feed"));
    }

    #[test]
    fn every_default_lies_in_its_range() {
        // The ranges are written once, in the specs; a default outside them would
        // make the default model unbuildable.
        let d = GrinderParams::default();
        d.validate().unwrap();
        for s in crate::grinder::specs() {
            if let crate::params::ParamValue::Number(v) = s.default {
                s.check(v).unwrap();
            }
        }
    }

    #[test]
    fn stability_threshold_is_about_965_newton() {
        let f = GrinderParams::default().stability_threshold_f0();
        // c1 (1 + AB v0)^2 / (AB) = 150 * 1.23759^2 / 0.23759
        assert!((f - 966.98).abs() < 0.05, "{f}");
        assert!((f - 965.0).abs() < 5.0);
    }

    #[test]
    fn serde_spellings() {
        // The derive exists so that manifests can carry the parameters; check the
        // enum spellings match the command-line ones.
        assert_eq!(Phase::Two.as_str(), "2");
        for k in FrictionKind::NAMES {
            assert_eq!(FrictionKind::parse(k).unwrap().as_str(), k);
        }
        for k in Formulation::NAMES {
            assert_eq!(Formulation::parse(k).unwrap().as_str(), k);
        }
        for k in ContactKind::NAMES {
            assert_eq!(ContactKind::parse(k).unwrap().as_str(), k);
        }
    }
}
