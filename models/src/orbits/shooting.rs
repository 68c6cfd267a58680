//! Periodic orbits by Newton shooting on the Poincaré section, and their Floquet
//! multipliers.
//!
//! With `P` the return map to the section in the frame `y − t d` (module docs of
//! [`super`]), a periodic orbit is a fixed point `P(z) = z`. Each Newton step
//! takes one flow with its sensitivities (`stickslip_solvers::flow_derivative`),
//! which gives `P(z)` and `DP = S + (f − d) ∇τᵀ`, and solves `(DP − I) δ = z − P(z)`.
//! `DP − I` is regular at an isolated orbit: `DP` maps the flow direction to zero
//! and has the non-trivial multipliers as its other eigenvalues. The monodromy
//! matrix `S(T)` (saltations included) has the multipliers themselves: the
//! trivial one, 1, with the flow direction as eigenvector, a zero for every
//! stick phase (the velocity row that sticking wipes out), and the rest.

use super::{eigenvalues, Frame, ModelSpec, OrbitError, Prepared, Result};
use crate::contact::ContactMode;
use crate::run::run_model;
use stickslip_solvers::linalg::Lu;
use stickslip_solvers::{
    flow, flow_derivative, flow_parameter_derivative, DenseMatrix, FlowDerivative, FlowRequest, OdeProblem,
    ParameterShift, SolverError,
};

/// How to compute a periodic orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct ShootingOptions {
    /// Registered method for the flows.
    pub method: String,
    /// Relative tolerance of the flows.
    pub rtol: f64,
    /// Absolute tolerance of every component; `None`: the model's rule.
    pub atol: Option<f64>,
    /// Solver options `key = value` ([`stickslip_solvers::Options::set`]: `h_max`,
    /// `bdf.max_order`, ...), applied in order after the tolerances.
    pub solver: Vec<(String, String)>,
    /// Newton iterations allowed.
    pub max_iterations: usize,
    /// Return-map iterations before Newton when starting from the model's initial
    /// state (a stable orbit attracts; they are skipped with a given guess).
    pub settle: usize,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        Self { method: "rodas5p".into(), rtol: 1e-10, atol: None, solver: Vec::new(), max_iterations: 20, settle: 3 }
    }
}

/// A periodic orbit and its stability.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicOrbit {
    /// Period (s).
    pub period: f64,
    /// The state on the section at the model's initial time.
    pub state: Vec<f64>,
    /// Time stuck per period (s), from the located switches.
    pub stick_time: f64,
    /// Least sliding velocity over the orbit (located on the dense output).
    pub v_min: f64,
    /// Largest sliding velocity over the orbit.
    pub v_max: f64,
    /// Test function of grazing: minus the stick time for an orbit that sticks,
    /// else the least distance of the sliding velocity from the surface speed; it
    /// passes through zero where the orbit first touches sticking.
    pub grazing_margin: f64,
    /// Floquet multipliers `[re, im]`, largest modulus first.
    pub multipliers: Vec<[f64; 2]>,
    /// Index in `multipliers` of the trivial multiplier (the one nearest 1).
    pub trivial: usize,
    /// `|S w − w| / |w|` for the flow direction `w`: how exactly 1 is a multiplier.
    pub trivial_residual: f64,
    /// Multipliers of modulus below 1e-8: one per stick phase of the cycle.
    pub zero_multipliers: usize,
    /// Largest modulus of the non-trivial multipliers (below 1: stable).
    pub multiplier_max: f64,
    /// Scaled residual `max |P(z) − z| / (|z| + scale)` of each Newton iterate, the last at the result.
    pub newton: Vec<f64>,
    /// The monodromy matrix `S(T)`.
    pub monodromy: DenseMatrix,
    /// The return map's Jacobian `DP` at the orbit.
    pub return_jacobian: DenseMatrix,
}

impl PeriodicOrbit {
    /// Whether every non-trivial multiplier lies inside the unit circle.
    #[must_use]
    pub fn stable(&self) -> bool {
        self.multiplier_max < 1.0
    }

    /// Half the peak-to-peak range of the sliding velocity.
    #[must_use]
    pub fn amplitude(&self) -> f64 {
        0.5 * (self.v_max - self.v_min)
    }
}

/// One flow from `z` (at the model's initial time) to the section, with its
/// sensitivities if `sensitivities` (else the state alone, `n` times cheaper);
/// the model's frame (drift, scales) with it.
pub(crate) fn section_flow(
    spec: &ModelSpec,
    z: &[f64],
    min_time: f64,
    t_max: f64,
    opts: &ShootingOptions,
    sensitivities: bool,
) -> Result<(Frame, FlowDerivative<ContactMode>)> {
    let (problem, frame) = Prepared::new(spec)?.split();
    let integrate = if sensitivities { flow_derivative } else { flow };
    let flow_opts = frame.options(opts)?;
    let fl = integrate(problem, &section_request(&frame, &opts.method, z, &flow_opts, min_time, t_max))?;
    Ok((frame, fl))
}

/// The flow from `z` at the frame's initial time to its section (counted from
/// `min_time` after the start, reached by `t_max` after it), with the frame's
/// component scales.
fn section_request<'a>(
    frame: &Frame,
    method: &'a str,
    z: &'a [f64],
    flow_opts: &'a stickslip_solvers::Options,
    min_time: f64,
    t_max: f64,
) -> FlowRequest<'a> {
    let t0 = frame.t0;
    FlowRequest::new(method, t0, z, t0 + t_max, flow_opts)
        .with_section(frame.section(t0 + min_time))
        .with_scale(frame.scale.clone())
}

/// [`section_flow`] with the sensitivities to `z` and to the number parameter
/// `key` of `spec`, and the residual's derivative in it, `∂(P(z) − z)/∂p`: the
/// parameter column of the variational equation (`∂f/∂p` and the guards' `∂g/∂p`
/// by central differences of the model built at `p ± delta`, at the same state),
/// plus the movement of the section's level and of the frame's drift with `p`.
pub(crate) fn section_flow_in_parameter(
    spec: &ModelSpec,
    key: &str,
    delta: f64,
    z: &[f64],
    min_time: f64,
    t_max: f64,
    opts: &ShootingOptions,
) -> Result<(Frame, FlowDerivative<ContactMode>, Vec<f64>, f64)> {
    let p = spec.number(key)?;
    let (p_plus, p_minus) = (p + delta, p - delta);
    let shifted = |q: f64| {
        let refused = |m: String| {
            OrbitError::InvalidInput(format!(
                "the derivative in '{key}' at {p:e} takes the model at {key} = {p:e} ± {delta:e} (a central \
                 difference), which is refused ({m}): keep the parameter that far inside its range"
            ))
        };
        Prepared::new(&spec.with(key, q)).map(Prepared::split).map_err(|e| match e {
            OrbitError::InvalidInput(m) => refused(m),
            OrbitError::Model(m) => refused(m.to_string()),
            e => e,
        })
    };
    let (plus, frame_plus) = shifted(p_plus)?;
    let (minus, frame_minus) = shifted(p_minus)?;
    let (problem, frame) = Prepared::new(spec)?.split();
    let t0 = frame.t0;
    let flow_opts = frame.options(opts)?;
    let request = section_request(&frame, &opts.method, z, &flow_opts, min_time, t_max);
    let half = 0.5 * (p_plus - p_minus);
    let shift = ParameterShift { plus, minus, delta: half, scale: delta.max(p.abs()) };
    let fl = flow_parameter_derivative(problem, shift, &request)?;
    let inv = 0.5 / half;
    let drift_p: Vec<f64> = frame_plus.drift.iter().zip(&frame_minus.drift).map(|(a, b)| (a - b) * inv).collect();
    let level_p = (frame_plus.steady_velocity() - frame_minus.steady_velocity()) * inv;
    let missing = || OrbitError::Unsupported("the section flow carried no parameter sensitivity".into());
    let r_p = fl.return_map_parameter_derivative(t0, &frame.drift, &drift_p, level_p).ok_or_else(missing)?;
    let tau_p = fl.hitting_time_parameter_derivative(level_p).ok_or_else(missing)?;
    Ok((frame, fl, r_p, tau_p))
}

/// The return map to the section at one point `(z, p)`, with its derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionMap {
    /// `P(z) − z` in the frame `y − t d`.
    pub residual: Vec<f64>,
    /// `DP = ∂P/∂z`.
    pub state_jacobian: DenseMatrix,
    /// `∂P/∂p`.
    pub parameter_derivative: Vec<f64>,
    /// The return time `τ` (from the model's initial time).
    pub return_time: f64,
    /// `∂τ/∂z`.
    pub time_gradient: Vec<f64>,
    /// `∂τ/∂p`.
    pub time_parameter_derivative: f64,
}

/// The return map from `z` to the section (the sliding velocity falling through
/// its steady value, counted after `0.25 period_hint`) of the model `spec`, and
/// its derivatives in `z` and in its number parameter `key`, from one flow of
/// the variational equation with a parameter column (differences of the model
/// at `key ± delta` at the same states, `delta = 1e-6 max(|p|, param_scale)`).
/// Along a branch of orbits `P(z; p) = z` these give `dz/dp = −(DP − I)⁻¹ ∂P/∂p`
/// and the period's `dT/dp = ∂τ/∂z · dz/dp + ∂τ/∂p`.
///
/// # Errors
/// As [`periodic_orbit`]'s flows; an unknown parameter; a shifted model outside
/// its parameter ranges; [`SolverError::ParameterAtModeBoundary`].
pub fn section_map(
    spec: &ModelSpec,
    key: &str,
    param_scale: f64,
    z: &[f64],
    period_hint: f64,
    opts: &ShootingOptions,
) -> Result<SectionMap> {
    let p = spec.number(key)?;
    if !(period_hint.is_finite() && period_hint > 0.0 && param_scale.is_finite() && param_scale > 0.0) {
        return Err(OrbitError::InvalidInput(format!(
            "period hint {period_hint:e} and parameter scale {param_scale:e} must be positive and finite"
        )));
    }
    let delta = 1e-6 * p.abs().max(param_scale);
    let (frame, fl, r_p, tau_p) =
        section_flow_in_parameter(spec, key, delta, z, 0.25 * period_hint, 10.0 * period_hint, opts)?;
    let residual = residual(&frame, &fl, z);
    let state_jacobian = fl.return_map_jacobian(&frame.drift);
    let hit = fl.hit.as_ref().ok_or(OrbitError::Solver(SolverError::SectionNotReached { t: fl.t }))?;
    Ok(SectionMap {
        residual,
        state_jacobian,
        parameter_derivative: r_p,
        return_time: fl.t - frame.t0,
        time_gradient: hit.time_gradient.clone(),
        time_parameter_derivative: tau_p,
    })
}

/// `P(z) − z` (the first `n`) of a section flow, in the frame `y − t d`.
pub(crate) fn residual(frame: &Frame, fl: &FlowDerivative<ContactMode>, z: &[f64]) -> Vec<f64> {
    let tau = fl.t - frame.t0;
    fl.y.iter().zip(z).zip(&frame.drift).map(|((y, z), d)| y - tau * d - z).collect()
}

/// Computes the periodic orbit near `guess` (a state on or near the section at
/// the model's initial time), or, without a guess, the orbit the motion from the
/// model's initial state settles onto after `opts.settle` returns. `period_hint`
/// bounds each flow's search for the section (ten times it; without a hint the
/// model's end time).
///
/// # Errors
/// A model this layer does not handle, a flow that fails or does not reach the
/// section, a singular Newton matrix (a multiplier at 1: a fold), or no
/// convergence within `opts.max_iterations`.
pub fn periodic_orbit(
    spec: &ModelSpec,
    guess: Option<&[f64]>,
    period_hint: Option<f64>,
    opts: &ShootingOptions,
) -> Result<PeriodicOrbit> {
    let prep0 = Prepared::new(spec)?;
    let n = prep0.inst.y0.len();
    let mut t_max = period_hint.map_or(prep0.inst.t_end - prep0.inst.t0, |p| 10.0 * p);
    if !(t_max.is_finite() && t_max > 0.0) {
        return Err(OrbitError::InvalidInput(format!("period hint must be positive and finite (got {t_max:e})")));
    }
    let mut min_time = period_hint.map_or(0.0, |p| 0.25 * p);
    let mut z = match guess {
        Some(g) if g.len() == n && g.iter().all(|v| v.is_finite()) => g.to_vec(),
        Some(g) => {
            return Err(OrbitError::InvalidInput(format!(
                "guess has {} components (finite) where the model has {n}",
                g.len()
            )))
        }
        None => {
            let mut z = prep0.inst.y0.clone();
            for k in 0..=opts.settle {
                let (frame, fl) = section_flow(spec, &z, min_time, t_max, opts, false).map_err(|e| match e {
                    OrbitError::Solver(SolverError::SectionNotReached { t }) if k == 0 => {
                        OrbitError::NotAnOrbit(format!(
                        "the motion from the model's initial state did not reach the section (the sliding velocity \
                         falling through its steady value) by t = {t:e} s: raise the model's t_end or give a guess"
                    ))
                    }
                    e => e,
                })?;
                let tau = fl.t - frame.t0;
                z = fl.y.iter().zip(&frame.drift).map(|(y, d)| y - tau * d).collect();
                (t_max, min_time) = (10.0 * tau, 0.25 * tau);
            }
            z
        }
    };
    let mut newton = Vec::new();
    let mut lu = Lu::new(n);
    for _ in 0..=opts.max_iterations {
        let (frame, fl) = section_flow(spec, &z, min_time, t_max, opts, true)?;
        let r = residual(&frame, &fl, &z);
        let res = frame.scaled_norm(&r, &z);
        newton.push(res);
        let dp = fl.return_map_jacobian(&frame.drift);
        let period = fl.t - frame.t0;
        (t_max, min_time) = (10.0 * period, 0.25 * period);
        if res <= 10.0 * opts.rtol || at_noise_floor(&newton, opts.rtol) {
            return finish(spec, &frame, fl, z, dp, newton, opts);
        }
        let a = lu.matrix_mut();
        a.as_mut_slice().copy_from_slice(dp.as_slice());
        for i in 0..n {
            a[(i, i)] -= 1.0;
        }
        lu.factor().map_err(|_| {
            OrbitError::Unsupported(
                "Newton matrix DP - I is singular (a multiplier at 1: the orbit is at a fold)".into(),
            )
        })?;
        let mut delta = r;
        lu.solve_in_place(&mut delta);
        for (zi, di) in z.iter_mut().zip(&delta) {
            *zi -= di;
        }
    }
    Err(OrbitError::NoConvergence { iterations: opts.max_iterations, residuals: newton })
}

/// Whether Newton's scaled residuals have stalled at the flows' noise floor:
/// the last one no lower than half the one two iterations back (a 2-cycle
/// counts) and at most `1e2 rtol`. The one rule of shooting and of the
/// continuation's corrector. A looser floor (shooting had `1e3 rtol`) let the
/// continuation accept spurious orbits past the grazing (docs/results.md 2.1);
/// near a grazing the return map is not smooth, Newton cycles above the floor,
/// and the point is refused: a residual cycle is not a solution.
pub(crate) fn at_noise_floor(residuals: &[f64], rtol: f64) -> bool {
    let k = residuals.len();
    k >= 3 && residuals[k - 1] >= 0.5 * residuals[k - 3] && residuals[k - 1] <= 1e2 * rtol
}

/// Multipliers, stick time and velocity range of the converged orbit through `z`.
pub(crate) fn finish(
    spec: &ModelSpec,
    frame: &Frame,
    fl: FlowDerivative<ContactMode>,
    z: Vec<f64>,
    return_jacobian: DenseMatrix,
    newton: Vec<f64>,
    opts: &ShootingOptions,
) -> Result<PeriodicOrbit> {
    let n = z.len();
    let t0 = frame.t0;
    let period = fl.t - t0;
    let monodromy = fl.jacobian;
    let multipliers = {
        let mut m = eigenvalues(&monodromy)?;
        m.sort_by(|a, b| b[0].hypot(b[1]).total_cmp(&a[0].hypot(a[1])));
        m
    };
    let trivial = (0..n)
        .min_by(|&a, &b| {
            let d = |k: usize| (multipliers[k][0] - 1.0).hypot(multipliers[k][1]);
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(0);
    // The flow direction in the moving frame, f(t0, z) - d, should be fixed by S(T)
    // (the model is the one the plain run below takes; it initialises it again).
    let mut inst = spec.build()?;
    let mut zz = z.clone();
    inst.problem.initialize(t0, &mut zz)?;
    let mut w = vec![0.0; n];
    inst.problem.rhs(t0, &zz, &mut w);
    for (wi, d) in w.iter_mut().zip(&frame.drift) {
        *wi -= d;
    }
    let mut sw = vec![0.0; n];
    monodromy.mul_vec(&w, &mut sw);
    let wn = frame.scaled_norm(&w, &vec![0.0; n]);
    let diff: Vec<f64> = sw.iter().zip(&w).map(|(a, b)| a - b).collect();
    let trivial_residual = frame.scaled_norm(&diff, &vec![0.0; n]) / wn;
    let modulus = |m: &[f64; 2]| m[0].hypot(m[1]);
    let zero_multipliers = multipliers.iter().filter(|m| modulus(m) < 1e-8).count();
    let multiplier_max =
        multipliers.iter().enumerate().filter(|(k, _)| *k != trivial).map(|(_, m)| modulus(m)).fold(0.0, f64::max);
    // The orbit's figures, located on the dense output of a plain run over one period.
    let opts_run = inst.default_options(opts.rtol);
    inst.y0.clone_from(&z);
    inst.t_end = t0 + period;
    let run = run_model(inst, &opts.method, opts_run, &[], false)?;
    let (v_min, v_max) = run
        .observed
        .velocity_range(t0, t0 + period)
        .ok_or_else(|| OrbitError::Unsupported("no sliding velocity recorded".into()))?;
    let stick_time = run.observed.time_in(ContactMode::Stick, t0, t0 + period);
    // A cycle of zero amplitude is steady sliding seen through the section (its
    // velocity stays on the level, crossing it at noise level): no orbit.
    let v_scale = frame.steady_velocity().abs().max(frame.scale[frame.body.velocity]);
    if v_max - v_min <= 1e3 * opts.rtol * v_scale {
        return Err(OrbitError::NotAnOrbit(format!(
            "the motion settled onto steady sliding (velocity range {:e} m/s): no periodic orbit from this start",
            v_max - v_min
        )));
    }
    if trivial_residual > 1e-4 {
        return Err(OrbitError::NotAnOrbit(format!(
            "the monodromy does not fix the flow direction (residual {trivial_residual:e}): the flows are too \
             inaccurate at rtol {:e}",
            opts.rtol
        )));
    }
    let surface = frame.body.surface_speed;
    let grazing_margin = if stick_time > 0.0 {
        -stick_time
    } else if (v_min - surface) * (v_max - surface) > 0.0 {
        (v_min - surface).abs().min((v_max - surface).abs())
    } else {
        0.0
    };
    Ok(PeriodicOrbit {
        period,
        state: z,
        stick_time,
        v_min,
        v_max,
        grazing_margin,
        multipliers,
        trivial,
        trivial_residual,
        zero_multipliers,
        multiplier_max,
        newton,
        monodromy,
        return_jacobian,
    })
}

/// A forward run started on an orbit's section state: does the oscillation persist?
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardCheck {
    /// The parameter value of the run.
    pub param: f64,
    /// Length of the run (s).
    pub duration: f64,
    /// Fraction of the last 40 % of the run spent stuck.
    pub stick_fraction: f64,
    /// Half the peak-to-peak range of the sliding velocity over that window.
    pub amplitude: f64,
    /// The same over the first 10 % of the run (near the orbit it started on).
    pub amplitude_start: f64,
    /// Whether the oscillation is still there in the last window: the body still
    /// sticks, or the amplitude kept at least half its start
    /// ([`PERSISTENT_AMPLITUDE`]). The second case is the stable pure-slip
    /// oscillation below a smooth fold (grinder phase II with the ramp held),
    /// which never sticks; above a fold the run decays onto steady sliding.
    pub persists: bool,
}

/// Fraction of its starting amplitude an oscillation that never sticks must keep
/// to count as persisting ([`ForwardCheck::persists`]).
pub const PERSISTENT_AMPLITUDE: f64 = 0.5;

/// Runs the model with `key = value` from the section state `z` for `periods`
/// times `period` with the shooting's method and tolerance, and reports whether
/// the oscillation persists over the last 40 % of the run (the hysteresis test
/// of a fold: started on the orbit, it persists just below the fold and dies out
/// just above it).
///
/// # Errors
/// A model that cannot be built at `value`, bad arguments, or a failed run.
pub fn forward_check(
    spec: &ModelSpec,
    key: &str,
    value: f64,
    z: &[f64],
    period: f64,
    periods: f64,
    opts: &ShootingOptions,
) -> Result<ForwardCheck> {
    let duration = periods * period;
    if !(duration.is_finite() && duration > 0.0) {
        return Err(OrbitError::InvalidInput(format!("forward run of {periods} periods of {period} s")));
    }
    let mut inst = spec.with(key, value).build()?;
    if z.len() != inst.y0.len() {
        return Err(OrbitError::InvalidInput(format!(
            "state of {} components for a model of {}",
            z.len(),
            inst.y0.len()
        )));
    }
    let t0 = inst.t0;
    inst.y0 = z.to_vec();
    inst.t_end = t0 + duration;
    let run_opts = inst.default_options(opts.rtol);
    let run = run_model(inst, &opts.method, run_opts, &[], false)?;
    let (a, b) = (t0 + 0.6 * duration, t0 + duration);
    let stuck = run.observed.time_in(ContactMode::Stick, a, b);
    let amplitude = run.observed.velocity_amplitude(a, b);
    let amplitude_start = run.observed.velocity_amplitude(t0, t0 + 0.1 * duration);
    Ok(ForwardCheck {
        param: value,
        duration,
        stick_fraction: stuck / (b - a),
        amplitude,
        amplitude_start,
        persists: stuck > 0.0 || amplitude >= PERSISTENT_AMPLITUDE * amplitude_start,
    })
}
