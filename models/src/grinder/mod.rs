//! The surface-grinder table of the paper (the three-mass model of the 3G71
//! surface grinder: table, workpiece, wheel; paper sections 2–5, DESIGN 4.1/4.2)
//! as an exact stick–slip hybrid system (default, `contact=exact`) or with a
//! smooth regularised friction law (`contact=smooth`, always sliding).
//!
//! - [`params`]: every constant of the paper in SI units, the modelling choices,
//!   validation;
//! - the slideway's friction laws (paper, falling, Coulomb, Stribeck) are values of
//!   [`crate::contact::friction`], chosen by [`GrinderParams::friction_law`];
//! - [`cutting`]: the cutting force of eq. 3 (regularised near zero speed, odd),
//!   its inverse, and the ramp of eq. 5;
//! - [`phase1`]: eq. 1, the idle table, state `(x1, v1, x2, v2)`;
//! - [`phase2`]: eq. 2 with the corrections of DESIGN 4.1, in the `dae`,
//!   `regularized` and `rigid` contact formulations;
//! - [`hybrid`]: either phase as a hybrid system with stick, slip, and (for the
//!   paper's memory law) held and plateau modes, and the restart at `t1`.
//!
//! [`build`] makes either phase from `--set key=value` settings ([`specs`] lists
//! the keys). The derivation, units, errata and assumptions are in `docs/model.md`.

pub mod cutting;
pub mod hybrid;
pub mod params;
pub mod phase1;
pub mod phase2;

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec, Range};
pub use hybrid::GrinderHybrid;
use params::{ContactKind, Formulation, FrictionKind, GrinderParams, Phase, RampShape};
pub use phase1::{Phase1, PowerBalance, Table, TableFriction};
pub use phase2::Phase2;
use stickslip_solvers::OdeProblem;

/// One line for `paper-repro list`.
pub const SUMMARY: &str = "surface-grinder table of the paper: phase 1 idle stick-slip (eq. 1), \
    phase 2 with creep-feed cutting from t1 (eq. 2; dae|regularized|rigid contact); \
    exact stick/slip with the memory law's held and plateau modes (or contact=smooth)";

/// Admissible ranges of the grinder's numbers: wide physical bounds (a gram to a
/// thousand tonnes, stiffnesses up to 1e15 N/m, about five decades beyond the
/// paper's 5e9; dampings up to 1e12 N s/m; forces up to 1e8 N, some 5e4 times the
/// paper's normal force), which also keep every product of the model (spring and
/// damper forces, energies) far from overflow. Bounds that come from the laws
/// themselves are stated where they are used.
mod range {
    use crate::params::Range;
    pub const MASS: Range = Range::closed(1e-3, 1e6);
    /// The work-point mass of `regularized` is small by design.
    pub const SMALL_MASS: Range = Range::closed(1e-12, 1e3);
    pub const DAMPING: Range = Range::closed(0.0, 1e12);
    pub const STIFFNESS: Range = Range::closed(1.0, 1e15);
    pub const FORCE: Range = Range::above(0.0, 1e8);
    pub const FORCE_OR_ZERO: Range = Range::closed(0.0, 1e8);
    /// Carriage feed: up to 1 m/s (table feeds of surface grinders stay below 0.5 m/s).
    pub const FEED: Range = Range::closed(0.0, 1.0);
    /// Pre-strain of the drive spring: at most a metre either way (paper: 5 um).
    pub const STRAIN: Range = Range::closed(-1.0, 1.0);
    /// Times: up to 1e7 s (four months), far beyond any run of the model.
    pub const TIME: Range = Range::closed(0.0, 1e7);
    pub const END_TIME: Range = Range::above(0.0, 1e7);
    /// Coefficients A, B of eq. 4 (paper 0.23 and 1.033 s/mm).
    pub const FALLING: Range = Range::closed(0.0, 1e3);
    /// Friction coefficients: no pair of materials exceeds 10.
    pub const MU: Range = Range::closed(0.0, 10.0);
    /// Velocity scales of the friction laws: 1 nm/s to 1 m/s.
    pub const VELOCITY_SCALE: Range = Range::closed(1e-9, 1.0);
    pub const V_REG: Range = Range::closed(1e-12, 0.1);
    /// Eq. 3's constants, paper units: wheel width up to 1 m, K up to 1e6 N, static
    /// point density up to 1e9 mm^-3, cutting layer up to 100 mm, wheel speed up to
    /// 500 m/s (high-speed grinding runs at 200-300), wheel diameter up to 5 m.
    pub const CUT_BS: Range = Range::above(0.0, 1e3);
    pub const CUT_K: Range = Range::above(0.0, 1e6);
    pub const CUT_C: Range = Range::above(0.0, 1e9);
    /// The exponent of the static point density (Werner's model; paper 1).
    pub const CUT_GAMMA: Range = Range::closed(0.0, 3.0);
    pub const CUT_A: Range = Range::above(0.0, 100.0);
    pub const CUT_VS: Range = Range::above(0.0, 500.0);
    pub const CUT_D: Range = Range::above(0.0, 5e3);
    /// `eps` in [0.55, 1]: the force grows as v^(2 eps - 1) (eq. 3 needs eps > 1/2),
    /// and the inverse law's exponent 1/(2 eps - 1) stays <= 10, so that
    /// `(F / K_c)^(1/p)` does not overflow at the forces of a run.
    pub const CUT_EPS: Range = Range::closed(0.55, 1.0);
    /// Regularisation speed of the cutting law: 1 pm/s to 1 mm/s.
    pub const CUT_V_EPS: Range = Range::closed(1e-12, 1e-3);
    /// A held cutting factor, at most eq. 5's limit 1 and at least 1e-3: the work
    /// point of the `dae` formulation is determined through `r F_st'`, which
    /// vanishes with the factor (phase 1 is the model without cutting).
    pub const RAMP_LEVEL: Range = Range::closed(1e-3, 1.0);
}

fn num(key: &'static str, default: f64, unit: &'static str, range: Range, doc: &'static str) -> ParamSpec {
    ParamSpec::number(key, default, unit, range, doc)
}

fn text(key: &'static str, default: &str, choices: &'static [&'static str], doc: &'static str) -> ParamSpec {
    ParamSpec::choice(key, default, choices, doc)
}

/// Every `--set` key of the grinder, with its default, unit (SI, except the
/// friction coefficient `B`, which acts on mm/s, and the constants of the
/// empirical cutting law, which are in the paper's units) and admissible range.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    use range::*;
    let d = GrinderParams::default();
    let c = d.cutting;
    vec![
        text("phase", d.phase.as_str(), &["1", "2"], "1 (idle table, eq. 1) or 2 (grinding from t1, eq. 2)"),
        text("friction", d.friction.as_str(), &FrictionKind::NAMES, "paper, falling, coulomb or stribeck"),
        text("formulation", d.formulation.as_str(), &Formulation::NAMES, "phase-2 contact: dae, regularized or rigid"),
        text(
            "contact",
            d.contact.as_str(),
            &ContactKind::NAMES,
            "slideway contact: exact (stick/slip modes, held/plateau for friction=paper) or smooth (tanh-regularised, always sliding)",
        ),
        text("ramp", d.ramp.as_str(), &RampShape::NAMES, "cutting factor from t1: atan (eq. 5) or hold (ramp_level)"),
        num(
            "f0",
            d.f0,
            "N",
            FORCE,
            "static friction force F0 (not printed in the paper; steady sliding is unstable for F0 > ~967 N)",
        ),
        num("v0", d.v0, "m/s", FEED, "carriage velocity"),
        num("x0", d.x0, "m", STRAIN, "initial strain of the carriage spring"),
        num("t1", d.t1, "s", TIME, "start of cutting (ramp 2 atan(t - t1)/pi from t1)"),
        num("ramp_level", d.ramp_level, "", RAMP_LEVEL, "ramp=hold: the constant cutting factor"),
        num("t_end", d.t_end, "s", END_TIME, "end time"),
        num("m1", d.m1, "kg", MASS, "table mass"),
        num("m2", d.m2, "kg", MASS, "workpiece mass"),
        num("m3", d.m3, "kg", SMALL_MASS, "work-point mass (formulation=regularized)"),
        num("m4", d.m4, "kg", MASS, "wheel mass"),
        num("c1", d.c1, "N s/m", DAMPING, "feed-drive damping"),
        num("c2", d.c2, "N s/m", DAMPING, "chuck damping"),
        num("c4", d.c4, "N s/m", DAMPING, "wheel bearing damping"),
        num("k1", d.k1, "N/m", STIFFNESS, "feed-drive stiffness"),
        num("k2", d.k2, "N/m", STIFFNESS, "chuck stiffness"),
        num("k3", d.k3, "N/m", STIFFNESS, "wheel-workpiece contact stiffness"),
        num("k4", d.k4, "N/m", STIFFNESS, "spindle stiffness"),
        num("fn", d.fn_, "N", FORCE, "normal force on the slideway (coulomb: mu Fn)"),
        num("fric_a", d.fric_a, "", FALLING, "friction coefficient A of eq. 4"),
        num("fric_b", d.fric_b, "s/mm", FALLING, "friction coefficient B of eq. 4 (A B v with v in mm/s)"),
        num("mu_s", d.mu_s, "", MU, "coulomb: static coefficient"),
        num("mu_k", d.mu_k, "", MU, "coulomb: kinetic coefficient (<= mu_s)"),
        num("fc", d.fc, "N", FORCE_OR_ZERO, "stribeck: Coulomb level Fc"),
        num("fs", d.fs, "N", FORCE_OR_ZERO, "stribeck: static level Fs (>= fc)"),
        num("vs", d.vs, "m/s", VELOCITY_SCALE, "stribeck: Stribeck velocity"),
        num("sigma2", d.sigma2, "N s/m", DAMPING, "stribeck: viscous coefficient"),
        num("v_reg", d.v_reg, "m/s", V_REG, "velocity scale of the smooth friction regularisation tanh(v/v_reg)"),
        num("cut_bs", c.bs, "mm", CUT_BS, "eq. 3: wheel width b_s (paper units)"),
        num("cut_k", c.k, "N", CUT_K, "eq. 3: constant K"),
        num("cut_c", c.c, "mm^-3", CUT_C, "eq. 3: density of static points C_st1 (paper units)"),
        num("cut_gamma", c.gamma, "", CUT_GAMMA, "eq. 3: exponent gamma"),
        num("cut_a", c.a, "mm", CUT_A, "eq. 3: thickness of the cutting layer a (paper units)"),
        num("cut_vs", c.vs, "m/s", CUT_VS, "eq. 3: wheel peripheral speed v_s"),
        num("cut_d", c.d, "mm", CUT_D, "eq. 3: wheel diameter D (paper units)"),
        num("cut_eps", c.eps, "", CUT_EPS, "eq. 3: exponent epsilon"),
        num("cut_v_eps", c.v_eps, "m/s", CUT_V_EPS, "cutting law regularised below this relative speed"),
    ]
}

/// Reads every grinder key from `set` (so that the catalog records every value
/// used) and validates the result.
///
/// # Errors
/// A value that does not parse or is out of range, with its key.
pub fn params_from_set(set: &mut ParamSet) -> Result<GrinderParams, ModelError> {
    let phase = if set.choice("phase")? == "1" { Phase::One } else { Phase::Two };
    let friction = set.choice("friction")?;
    let formulation = set.choice("formulation")?;
    let contact = set.choice("contact")?;
    let ramp = set.choice("ramp")?;
    let invalid = |key: &str, v: &str| ModelError::InvalidValue {
        key: key.to_string(),
        reason: format!("'{v}' is not a known value"),
    };
    let friction = FrictionKind::parse(&friction).ok_or_else(|| invalid("friction", &friction))?;
    let formulation = Formulation::parse(&formulation).ok_or_else(|| invalid("formulation", &formulation))?;
    let contact = ContactKind::parse(&contact).ok_or_else(|| invalid("contact", &contact))?;
    let ramp = RampShape::parse(&ramp).ok_or_else(|| invalid("ramp", &ramp))?;
    let mut n = |key: &str| set.number(key);
    let (f0, v0, x0, t1) = (n("f0")?, n("v0")?, n("x0")?, n("t1")?);
    let (ramp_level, t_end) = (n("ramp_level")?, n("t_end")?);
    let (m1, m2, m3, m4) = (n("m1")?, n("m2")?, n("m3")?, n("m4")?);
    let (c1, c2, c4) = (n("c1")?, n("c2")?, n("c4")?);
    let (k1, k2, k3, k4) = (n("k1")?, n("k2")?, n("k3")?, n("k4")?);
    let (fn_, fric_a, fric_b) = (n("fn")?, n("fric_a")?, n("fric_b")?);
    let (mu_s, mu_k, fc, fs, vs, sigma2, v_reg) =
        (n("mu_s")?, n("mu_k")?, n("fc")?, n("fs")?, n("vs")?, n("sigma2")?, n("v_reg")?);
    let cutting = params::CuttingConstants {
        bs: n("cut_bs")?,
        k: n("cut_k")?,
        c: n("cut_c")?,
        gamma: n("cut_gamma")?,
        a: n("cut_a")?,
        vs: n("cut_vs")?,
        d: n("cut_d")?,
        eps: n("cut_eps")?,
        v_eps: n("cut_v_eps")?,
    };
    let p = GrinderParams {
        phase,
        friction,
        formulation,
        contact,
        m1,
        m2,
        m3,
        m4,
        c1,
        c2,
        c4,
        k1,
        k2,
        k3,
        k4,
        v0,
        x0,
        fn_,
        f0,
        fric_a,
        fric_b,
        mu_s,
        mu_k,
        fc,
        fs,
        vs,
        sigma2,
        v_reg,
        cutting,
        t1,
        ramp,
        ramp_level,
        t_end,
    };
    p.validate()?;
    Ok(p)
}

/// The problem for `p` (phase 1 or 2, exact or smooth contact) as a hybrid
/// system, with its state names.
///
/// # Errors
/// Whatever [`GrinderParams::validate`] refuses.
pub fn problem(p: &GrinderParams) -> Result<(crate::contact::DynModel, Vec<String>), ModelError> {
    let sys = GrinderHybrid::new(p)?;
    let names = match sys.body() {
        hybrid::Body::One(_) => Phase1::STATE_NAMES.iter().map(|s| s.to_string()).collect(),
        hybrid::Body::Two(b) => b.state_names().iter().map(|s| s.to_string()).collect(),
    };
    Ok((Box::new(sys), names))
}

/// Default absolute tolerance of the grinder as a multiple of rtol: the states are
/// positions of order 1e-6…1e-4 m (the carriage strain x0 = 5e-6 m), velocities of
/// order 1e-3 m/s and the scaled contact rate `z` of the same order, so
/// `atol = rtol * 1e-3` asks for about rtol relative accuracy in the velocities and
/// keeps the positions controlled to a fraction of a micrometre at loose rtol.
pub const GRINDER_ATOL_SCALE: f64 = 1e-3;

/// Builds the grinder from `--set` settings: phase 1 or 2, `t0 = 0`, all states
/// zero (the table starts stuck; consistent for the DAE: before `t1` its
/// algebraic equation is `z = 0`, and at `t1 = 0` the balance
/// `r F_st(vrel) = k3 (x3 - x4)` holds with zero force), `t_end` from the settings.
///
/// # Errors
/// A bad value, with its key.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let p = params_from_set(set)?;
    let (problem, state_names) = problem(&p)?;
    let n = problem.dim();
    Ok(ModelInstance {
        name: "grinder",
        problem,
        t0: 0.0,
        y0: vec![0.0; n],
        t_end: p.t_end,
        state_names,
        parameters: Vec::new(),
        reference: None,
        sliding_velocity: Some(1),
        atol_scale: vec![GRINDER_ATOL_SCALE; n],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamValue;

    fn settings(kv: &[(&str, &str)]) -> Vec<(String, String)> {
        kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }

    fn build_with(kv: &[(&str, &str)]) -> Result<ModelInstance, ModelError> {
        let mut set = ParamSet::new("grinder", specs(), &settings(kv))?;
        build(&mut set)
    }

    #[test]
    fn every_key_is_read_and_recorded() {
        let mut set = ParamSet::new("grinder", specs(), &[]).unwrap();
        let inst = build(&mut set).unwrap();
        let used: Vec<&str> = set.used().iter().map(|(k, _)| k.as_str()).collect();
        let keys: Vec<&str> = specs().iter().map(|s| s.key).collect();
        assert_eq!(used, keys);
        assert_eq!(inst.state_names, ["x1", "v1", "x2", "v2"]);
        assert_eq!(inst.y0, vec![0.0; 4]);
        assert_eq!(inst.t_end, params::DEFAULT_T_END);
    }

    #[test]
    fn phase_two_layouts() {
        let inst = build_with(&[("phase", "2")]).unwrap();
        assert_eq!(inst.state_names, ["x1", "v1", "x2", "v2", "x3", "x4", "v4", "z"]);
        assert!(!inst.problem.mass().is_identity());
        let inst = build_with(&[("phase", "2"), ("formulation", "regularized")]).unwrap();
        assert_eq!(inst.state_names, ["x1", "v1", "x2", "v2", "x3", "v3", "x4", "v4"]);
        let inst = build_with(&[("phase", "2"), ("formulation", "rigid")]).unwrap();
        assert_eq!(inst.state_names, ["x1", "v1", "x2", "v2", "x4", "v4"]);
        assert_eq!(inst.y0.len(), 6);
    }

    #[test]
    fn bad_values_are_errors() {
        assert!(build_with(&[("f0", "nan")]).is_err());
        assert!(build_with(&[("m1", "-1")]).is_err());
        assert!(build_with(&[("friction", "coulomb"), ("mu_s", "0.3"), ("mu_k", "0.4")]).is_err());
        assert!(build_with(&[("phase", "3")]).is_err());
        assert!(build_with(&[("formulation", "stiff")]).is_err());
        assert!(build_with(&[("bogus", "1")]).is_err());
        assert!(build_with(&[("friction", "stribeck"), ("f0", "900"), ("t1", "0")]).is_ok());
    }

    #[test]
    fn registered_in_the_catalog() {
        let inst = crate::catalog::build_model("grinder", &settings(&[("phase", "2"), ("f0", "1100")])).unwrap();
        assert_eq!(inst.name, "grinder");
        assert!(inst.parameters.contains(&("f0".to_string(), ParamValue::Number(1100.0))));
        assert!(inst.parameters.contains(&("phase".to_string(), ParamValue::Text("2".to_string()))));
        assert!(crate::catalog::model_names().iter().any(|(n, _)| *n == "grinder"));
    }

    #[test]
    fn specs_defaults_match_params_defaults() {
        let p = params_from_set(&mut ParamSet::new("grinder", specs(), &[]).unwrap()).unwrap();
        assert_eq!(p, GrinderParams::default());
    }
}
