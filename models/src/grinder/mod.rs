//! The surface-grinder table of the paper (the three-mass model of the 3G71
//! surface grinder: table, workpiece, wheel; paper sections 2–5, DESIGN 4.1/4.2)
//! as an exact stick–slip hybrid system (default, `contact=exact`) or with a
//! smooth regularised friction law (`contact=smooth`, always sliding).
//!
//! - [`params`]: every constant of the paper in SI units, the modelling choices,
//!   validation;
//! - [`friction`]: the slideway friction laws (paper, falling, Coulomb, Stribeck)
//!   with their derivatives and static limits, and the smooth regularisation used
//!   until the hybrid stick/slip driver takes over;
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
pub mod friction;
pub mod hybrid;
pub mod params;
pub mod phase1;
pub mod phase2;

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{check, ParamSet, ParamSpec, ParamValue};
pub use hybrid::GrinderHybrid;
use params::{ContactKind, Formulation, FrictionKind, GrinderParams, Phase};
pub use phase1::{Phase1, PowerBalance, Table, TableFriction};
pub use phase2::Phase2;
use stickslip_solvers::OdeProblem;

/// One line for `paper-repro list`.
pub const SUMMARY: &str = "surface-grinder table of the paper: phase 1 idle stick-slip (eq. 1), \
    phase 2 with creep-feed cutting from t1 (eq. 2; dae|regularized|rigid contact); \
    exact stick/slip with the memory law's held and plateau modes (or contact=smooth)";

fn num(key: &'static str, default: f64, unit: &'static str, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default: ParamValue::Number(default), unit, doc }
}

fn text(key: &'static str, default: &str, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default: ParamValue::Text(default.to_string()), unit: "", doc }
}

/// Every `--set` key of the grinder, with its default and unit (SI, except the
/// friction coefficient `B`, which acts on mm/s, and the constants of the
/// empirical cutting law, which are in the paper's units).
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    let d = GrinderParams::default();
    let c = d.cutting;
    vec![
        text("phase", d.phase.as_str(), "1 (idle table, eq. 1) or 2 (grinding from t1, eq. 2)"),
        text("friction", d.friction.as_str(), "paper, falling, coulomb or stribeck"),
        text("formulation", d.formulation.as_str(), "phase-2 contact: dae, regularized or rigid"),
        text(
            "contact",
            d.contact.as_str(),
            "slideway contact: exact (stick/slip modes, held/plateau for friction=paper) or smooth (tanh-regularised, always sliding)",
        ),
        num(
            "f0",
            d.f0,
            "N",
            "static friction force F0 (not printed in the paper; steady sliding is unstable for F0 > ~967 N)",
        ),
        num("v0", d.v0, "m/s", "carriage velocity"),
        num("x0", d.x0, "m", "initial strain of the carriage spring"),
        num("t1", d.t1, "s", "start of cutting (ramp 2 atan(t - t1)/pi from t1)"),
        num("t_end", d.t_end, "s", "end time"),
        num("m1", d.m1, "kg", "table mass"),
        num("m2", d.m2, "kg", "workpiece mass"),
        num("m3", d.m3, "kg", "work-point mass (formulation=regularized)"),
        num("m4", d.m4, "kg", "wheel mass"),
        num("c1", d.c1, "N s/m", "feed-drive damping"),
        num("c2", d.c2, "N s/m", "chuck damping"),
        num("c4", d.c4, "N s/m", "wheel bearing damping"),
        num("k1", d.k1, "N/m", "feed-drive stiffness"),
        num("k2", d.k2, "N/m", "chuck stiffness"),
        num("k3", d.k3, "N/m", "wheel-workpiece contact stiffness"),
        num("k4", d.k4, "N/m", "spindle stiffness"),
        num("fn", d.fn_, "N", "normal force on the slideway (coulomb: mu Fn)"),
        num("fric_a", d.fric_a, "", "friction coefficient A of eq. 4"),
        num("fric_b", d.fric_b, "s/mm", "friction coefficient B of eq. 4 (A B v with v in mm/s)"),
        num("mu_s", d.mu_s, "", "coulomb: static coefficient"),
        num("mu_k", d.mu_k, "", "coulomb: kinetic coefficient (<= mu_s)"),
        num("fc", d.fc, "N", "stribeck: Coulomb level Fc"),
        num("fs", d.fs, "N", "stribeck: static level Fs (>= fc)"),
        num("vs", d.vs, "m/s", "stribeck: Stribeck velocity"),
        num("sigma2", d.sigma2, "N s/m", "stribeck: viscous coefficient"),
        num("v_reg", d.v_reg, "m/s", "velocity scale of the smooth friction regularisation tanh(v/v_reg)"),
        num("cut_bs", c.bs, "mm", "eq. 3: wheel width b_s (paper units)"),
        num("cut_k", c.k, "N", "eq. 3: constant K"),
        num("cut_c", c.c, "mm^-3", "eq. 3: density of static points C_st1 (paper units)"),
        num("cut_gamma", c.gamma, "", "eq. 3: exponent gamma"),
        num("cut_a", c.a, "mm", "eq. 3: thickness of the cutting layer a (paper units)"),
        num("cut_vs", c.vs, "m/s", "eq. 3: wheel peripheral speed v_s"),
        num("cut_d", c.d, "mm", "eq. 3: wheel diameter D (paper units)"),
        num("cut_eps", c.eps, "", "eq. 3: exponent epsilon, in (0.5, 1]"),
        num("cut_v_eps", c.v_eps, "m/s", "cutting law regularised below this relative speed"),
    ]
}

/// Reads every grinder key from `set` (so that the catalog records every value
/// used) and validates the result.
///
/// # Errors
/// A value that does not parse or is out of range, with its key.
pub fn params_from_set(set: &mut ParamSet) -> Result<GrinderParams, ModelError> {
    let phase = match set.choice("phase", &["1", "2"])?.as_str() {
        "1" => Phase::One,
        _ => Phase::Two,
    };
    let friction = FrictionKind::parse(&set.choice("friction", &FrictionKind::NAMES)?).expect("checked choice");
    let formulation = Formulation::parse(&set.choice("formulation", &Formulation::NAMES)?).expect("checked choice");
    let contact = ContactKind::parse(&set.choice("contact", &ContactKind::NAMES)?).expect("checked choice");
    let pos = check::positive;
    let nonneg = check::non_negative;
    let any = check::any;
    let f0 = set.number("f0", pos)?;
    let v0 = set.number("v0", nonneg)?;
    let x0 = set.number("x0", any)?;
    let t1 = set.number("t1", nonneg)?;
    let t_end = set.number("t_end", pos)?;
    let m1 = set.number("m1", pos)?;
    let m2 = set.number("m2", pos)?;
    let m3 = set.number("m3", pos)?;
    let m4 = set.number("m4", pos)?;
    let c1 = set.number("c1", nonneg)?;
    let c2 = set.number("c2", nonneg)?;
    let c4 = set.number("c4", nonneg)?;
    let k1 = set.number("k1", pos)?;
    let k2 = set.number("k2", pos)?;
    let k3 = set.number("k3", pos)?;
    let k4 = set.number("k4", pos)?;
    let fn_ = set.number("fn", pos)?;
    let fric_a = set.number("fric_a", nonneg)?;
    let fric_b = set.number("fric_b", nonneg)?;
    let mu_s = set.number("mu_s", nonneg)?;
    let mu_k = set.number("mu_k", nonneg)?;
    let fc = set.number("fc", nonneg)?;
    let fs = set.number("fs", nonneg)?;
    let vs = set.number("vs", pos)?;
    let sigma2 = set.number("sigma2", nonneg)?;
    let v_reg = set.number("v_reg", pos)?;
    let cutting = params::CuttingConstants {
        bs: set.number("cut_bs", pos)?,
        k: set.number("cut_k", pos)?,
        c: set.number("cut_c", pos)?,
        gamma: set.number("cut_gamma", any)?,
        a: set.number("cut_a", pos)?,
        vs: set.number("cut_vs", pos)?,
        d: set.number("cut_d", pos)?,
        eps: set.number("cut_eps", pos)?,
        v_eps: set.number("cut_v_eps", pos)?,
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
