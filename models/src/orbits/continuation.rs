//! Pseudo-arclength continuation of a branch of periodic orbits in one
//! parameter, with its special points located.
//!
//! The unknowns are the section state and the parameter, `u = (z, p)`, scaled by
//! each component's size; the equations are the fixed-point residual
//! `P(z; p) − z = 0` and Keller's arclength condition `τ·(u − u_pred) = 0`,
//! where `τ` is the branch's unit tangent (the null vector of `[DP − I | ∂P/∂p]`,
//! oriented by the previous one). `DP` and `∂P/∂p` come from one flow of the
//! variational layer with a parameter column (`∂f/∂p` and `∂g/∂p` differenced at
//! the same state, not two whole flows, whose tolerance-sized errors divided by
//! the parameter step made `∂P/∂p`, and so the fold's test function, the least
//! accurate column). The branch passes folds
//! (where `p` turns back) without trouble, which is why it is arclength and not
//! the parameter that steps.
//!
//! Along the branch three test functions are watched; where one changes sign
//! between two points the zero is located by bisection in arclength (each trial
//! point corrected onto the branch):
//! - fold: the parameter component of the tangent;
//! - grazing: [`PeriodicOrbit::grazing_margin`] (minus the stick time, or the
//!   least distance of the sliding velocity from sticking);
//! - period doubling: `Π (1 + μ)` over the non-trivial multipliers (a real
//!   multiplier through −1).
//!
//! The Hopf point is not found on the branch (where the orbit shrinks to
//! steady sliding, shooting on a velocity section loses its conditioning) but
//! from the equilibrium's eigenvalues ([`super::equilibrium`]), exactly; the branch
//! stops when the orbit has shrunk to a small amplitude, and the Hopf point
//! closes it.

use super::equilibrium::{hopf_direction, locate_stability_change, natural_scales, steady_sliding};
use super::shooting::{
    at_noise_floor, finish, periodic_orbit, residual, section_flow_in_parameter, PeriodicOrbit, ShootingOptions,
};
use super::{ModelSpec, OrbitError, Prepared, Result};
use stickslip_solvers::linalg::Lu;
use stickslip_solvers::DenseMatrix;

/// A special point of a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointType {
    /// The branch meets steady sliding (amplitude zero).
    Hopf,
    /// The orbit first touches sticking.
    Grazing,
    /// The parameter turns back: a multiplier through +1.
    Fold,
    /// A real multiplier through −1.
    PeriodDoubling,
}

impl PointType {
    /// The name in `branch.csv`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Hopf => "hopf",
            Self::Grazing => "grazing",
            Self::Fold => "fold",
            Self::PeriodDoubling => "period_doubling",
        }
    }
}

/// One point of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    /// The parameter value.
    pub param: f64,
    /// The orbit (`None` for the Hopf point, where it has shrunk to steady sliding).
    pub orbit: Option<PeriodicOrbit>,
    /// Period at the Hopf point (`2π/ω`); the orbit's otherwise.
    pub period: f64,
    /// A special point, if this is one.
    pub point_type: Option<PointType>,
    /// For a located special point: half the parameter width of the final
    /// bisection bracket (zero for the other points).
    pub uncertainty: f64,
}

impl BranchPoint {
    fn of(param: f64, orbit: PeriodicOrbit, point_type: Option<PointType>) -> Self {
        Self { param, period: orbit.period, orbit: Some(orbit), point_type, uncertainty: 0.0 }
    }
}

/// Why a branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum BranchEnd {
    /// The parameter left the requested interval.
    LeftInterval,
    /// The orbit shrank onto steady sliding (the Hopf point, if located, closes it).
    ShrankToSteadySliding,
    /// The point limit was reached.
    MaxPoints,
    /// The corrector failed at the smallest step: the branch is partial.
    Stalled(String),
}

impl BranchEnd {
    /// Whether the branch is complete (not cut short by a failure or the point limit).
    #[must_use]
    pub fn complete(&self) -> bool {
        matches!(self, Self::LeftInterval | Self::ShrankToSteadySliding)
    }
}

/// A computed branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The parameter.
    pub key: String,
    /// Points in arclength order, special points among them.
    pub points: Vec<BranchPoint>,
    /// The Hopf point of steady sliding in the interval (from its eigenvalues).
    pub hopf: Option<f64>,
    /// The first located grazing.
    pub grazing: Option<f64>,
    /// The first located fold.
    pub fold: Option<f64>,
    /// The first located period doubling.
    pub period_doubling: Option<f64>,
    /// Why it ended.
    pub end: BranchEnd,
}

/// Step control of a continuation.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuationOptions {
    /// The shooting's method and tolerance.
    pub shooting: ShootingOptions,
    /// First arclength step (scaled units).
    pub ds: f64,
    /// Largest step.
    pub ds_max: f64,
    /// Smallest step before the branch is given up as stalled.
    pub ds_min: f64,
    /// Limit on computed points.
    pub max_points: usize,
    /// The branch ends when the orbit's amplitude falls below this fraction of
    /// the steady sliding velocity (near the Hopf point).
    pub min_amplitude: f64,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        Self {
            shooting: ShootingOptions::default(),
            ds: 0.05,
            ds_max: 0.25,
            ds_min: 1e-7,
            max_points: 400,
            min_amplitude: 0.02,
        }
    }
}

/// The problem's fixed scaling: component sizes and the parameter's.
struct Scaled<'a> {
    spec: &'a ModelSpec,
    key: &'a str,
    sigma: Vec<f64>,
    opts: &'a ContinuationOptions,
}

/// The branch at one corrected point.
#[derive(Clone)]
struct Point {
    u: Vec<f64>,
    tangent: Vec<f64>,
    orbit: PeriodicOrbit,
}

/// One evaluation: residual `F̂` and Jacobian `[Ĵ | F̂_p]` in scaled units.
struct Eval {
    f: Vec<f64>,
    jac: DenseMatrix,
    res: f64,
    describe: Box<dyn FnOnce() -> Result<PeriodicOrbit>>,
}

impl Scaled<'_> {
    fn n(&self) -> usize {
        self.sigma.len() - 1
    }

    fn param(&self, u: &[f64]) -> f64 {
        u[self.n()] * self.sigma[self.n()]
    }

    fn state(&self, u: &[f64]) -> Vec<f64> {
        u[..self.n()].iter().zip(&self.sigma).map(|(a, s)| a * s).collect()
    }

    fn eval(&self, u: &[f64], period: f64) -> Result<Eval> {
        let n = self.n();
        let (p, z) = (self.param(u), self.state(u));
        let spec_p = self.spec.with(self.key, p);
        let sh = &self.opts.shooting;
        let sp = self.sigma[n];
        let (frame, fl, r_p, _) =
            section_flow_in_parameter(&spec_p, self.key, 1e-6 * sp, &z, 0.25 * period, 10.0 * period, sh)?;
        let r = residual(&frame, &fl, &z);
        let res = frame.scaled_norm(&r, &z);
        let dp = fl.return_map_jacobian(&frame.drift);
        let mut jac = DenseMatrix::zeros(n, n + 1);
        for i in 0..n {
            for j in 0..n {
                let a = dp[(i, j)] - if i == j { 1.0 } else { 0.0 };
                jac[(i, j)] = a * self.sigma[j] / self.sigma[i];
            }
            jac[(i, n)] = r_p[i] * sp / self.sigma[i];
        }
        let f = r.iter().zip(&self.sigma).map(|(a, s)| a / s).collect();
        let spec_owned = spec_p.clone();
        let opts = sh.clone();
        let describe = Box::new(move || finish(&spec_owned, &frame, fl, z, dp, Vec::new(), &opts));
        Ok(Eval { f, jac, res, describe })
    }

    /// Solves `[jac; row] x = rhs` (`jac` is `n × (n+1)`).
    fn solve(jac: &DenseMatrix, row: &[f64], rhs: &mut [f64]) -> Result<()> {
        let m = row.len();
        let mut lu = Lu::new(m);
        let a = lu.matrix_mut();
        for j in 0..m {
            for i in 0..m - 1 {
                a[(i, j)] = jac[(i, j)];
            }
            a[(m - 1, j)] = row[j];
        }
        lu.factor().map_err(|_| OrbitError::Unsupported("continuation: singular extended Jacobian".into()))?;
        lu.solve_in_place(rhs);
        Ok(())
    }

    /// The unit tangent at an evaluation, oriented along `previous`.
    fn tangent(jac: &DenseMatrix, previous: &[f64]) -> Result<Vec<f64>> {
        let m = previous.len();
        let mut t = vec![0.0; m];
        t[m - 1] = 1.0;
        Self::solve(jac, previous, &mut t)?;
        let norm = t.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(t.iter().map(|v| v / norm).collect())
    }

    /// Newton's corrector from `u_pred` on the plane normal to `tangent` through it.
    fn correct(&self, u_pred: &[f64], tangent: &[f64], period: f64) -> Result<(Point, usize)> {
        let mut u = u_pred.to_vec();
        let mut residuals = Vec::new();
        for it in 0..10 {
            let ev = self.eval(&u, period)?;
            residuals.push(ev.res);
            let plane: f64 = tangent.iter().zip(u.iter().zip(u_pred)).map(|(t, (a, b))| t * (a - b)).sum();
            let tol = 10.0 * self.opts.shooting.rtol;
            // Converged, or stalled at the flows' noise floor.
            let floor = at_noise_floor(&residuals, self.opts.shooting.rtol);
            if (ev.res <= tol || floor) && plane.abs() <= 1e3 * tol {
                let t = Self::tangent(&ev.jac, tangent)?;
                let mut orbit = (ev.describe)()?;
                orbit.newton = residuals;
                return Ok((Point { u, tangent: t, orbit }, it));
            }
            let mut rhs: Vec<f64> = ev.f.iter().map(|v| -v).collect();
            rhs.push(-plane);
            Self::solve(&ev.jac, tangent, &mut rhs)?;
            for (a, d) in u.iter_mut().zip(&rhs) {
                *a += d;
            }
        }
        Err(OrbitError::NoConvergence { iterations: residuals.len(), residuals })
    }
}

/// The three test functions at a point: fold, grazing, period doubling.
fn tests(sc: &Scaled<'_>, pt: &Point) -> [f64; 3] {
    let o = &pt.orbit;
    let pd = o
        .multipliers
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != o.trivial)
        .fold((1.0, 0.0), |(re, im), (_, m)| {
            let (a, b) = (1.0 + m[0], m[1]);
            (re * a - im * b, re * b + im * a)
        })
        .0;
    [pt.tangent[sc.n()], o.grazing_margin, pd]
}

const TYPES: [PointType; 3] = [PointType::Fold, PointType::Grazing, PointType::PeriodDoubling];

/// Continues the branch of periodic orbits from the one the motion settles onto
/// at `key = from`, towards `to` and on through folds, until the parameter leaves
/// the interval, the orbit shrinks onto steady sliding, or `opts.max_points`.
/// `progress` sees every point as it is added.
///
/// # Errors
/// Bad arguments, a model this layer does not handle, or no orbit at `from`. A
/// failure later on ends the branch as [`BranchEnd::Stalled`], keeping the points.
pub fn continue_branch(
    spec: &ModelSpec,
    key: &str,
    from: f64,
    to: f64,
    opts: &ContinuationOptions,
    progress: &mut dyn FnMut(&BranchPoint),
) -> Result<Branch> {
    let (sc, v_scale) = setup(spec, key, from, to, from, opts)?;
    let n = sc.n();
    let start_spec = spec.with(key, from);
    let orbit0 = periodic_orbit(&start_spec, None, None, &opts.shooting)?;
    let mut u0: Vec<f64> = orbit0.state.iter().zip(&sc.sigma).map(|(z, s)| z / s).collect();
    u0.push(from / sc.sigma[n]);
    let mut dir = vec![0.0; n + 1];
    dir[n] = (to - from).signum();
    let ev0 = sc.eval(&u0, orbit0.period)?;
    let t0 = Scaled::tangent(&ev0.jac, &dir)?;
    let mut branch = Branch::new(key);
    let first = BranchPoint::of(from, orbit0.clone(), None);
    progress(&first);
    branch.points.push(first);
    trace(
        &sc,
        Point { u: u0, tangent: t0, orbit: orbit0 },
        (from.min(to), from.max(to)),
        v_scale,
        &mut branch,
        progress,
    )?;
    let (lo, hi) = (from.min(to), from.max(to));
    if let Some(h) = locate_stability_change(spec, key, lo, hi, 40)?.filter(|h| h.hopf) {
        branch.hopf = Some(h.value);
        if branch.end == BranchEnd::ShrankToSteadySliding {
            let pt = BranchPoint {
                param: h.value,
                orbit: None,
                period: 2.0 * std::f64::consts::PI / h.frequency,
                point_type: Some(PointType::Hopf),
                uncertainty: 0.0,
            };
            progress(&pt);
            branch.points.push(pt);
        }
    }
    Ok(branch)
}

/// Continues the branch born at the Hopf point of steady sliding in `[from, to]`
/// (located from the eigenvalues), starting from a small orbit along the critical
/// eigenvector: the first point fixes the orbit's displacement on the section and
/// leaves the parameter free (the arclength condition with the eigen-direction
/// as tangent), and the branch then grows in amplitude. `Ok(None)` without a Hopf
/// point in the interval.
///
/// # Errors
/// As [`continue_branch`], and a first orbit that cannot be corrected.
pub fn continue_from_hopf(
    spec: &ModelSpec,
    key: &str,
    from: f64,
    to: f64,
    opts: &ContinuationOptions,
    progress: &mut dyn FnMut(&BranchPoint),
) -> Result<Option<Branch>> {
    let (lo, hi) = (from.min(to), from.max(to));
    let Some(h) = locate_stability_change(spec, key, lo, hi, 40)?.filter(|h| h.hopf) else {
        return Ok(None);
    };
    let (sc, v_scale) = setup(spec, key, from, to, from, opts)?;
    let n = sc.n();
    let eq = steady_sliding(&spec.with(key, h.value))?;
    let body = Prepared::new(&spec.with(key, h.value))?.frame.body;
    let Some(d) = hopf_direction(&eq, body.velocity)? else {
        return Ok(None);
    };
    // Steady sliding is a (spurious, zero-amplitude) fixed point of the return map
    // too, on the line `u_eq(p)`; the direction is made orthogonal to that line, so
    // that the arclength plane holds no equilibrium.
    let h_p = 1e-6 * sc.sigma[n];
    let (ep, em) = (steady_sliding(&spec.with(key, h.value + h_p))?, steady_sliding(&spec.with(key, h.value - h_p))?);
    let mut line: Vec<f64> = ep
        .state
        .iter()
        .zip(&em.state)
        .zip(&sc.sigma)
        .map(|((a, b), s)| (a - b) / (2.0 * h_p) * sc.sigma[n] / s)
        .collect();
    line.push(1.0);
    let unit = |v: &mut Vec<f64>| {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
    };
    unit(&mut line);
    // The eigen-direction per unit of velocity amplitude.
    let mut eig: Vec<f64> = d.iter().zip(&sc.sigma).map(|(v, s)| v / s).collect();
    eig.push(0.0);
    let mut u_eq: Vec<f64> = eq.state.iter().zip(&sc.sigma).map(|(z, s)| z / s).collect();
    u_eq.push(h.value / sc.sigma[n]);
    let mut dir = eig.clone();
    let along: f64 = dir.iter().zip(&line).map(|(a, b)| a * b).sum();
    dir.iter_mut().zip(&line).for_each(|(a, b)| *a -= along * b);
    unit(&mut dir);
    let period = 2.0 * std::f64::consts::PI / h.frequency;
    let mut branch = Branch::new(key);
    branch.hopf = Some(h.value);
    let hopf = BranchPoint { param: h.value, orbit: None, period, point_type: Some(PointType::Hopf), uncertainty: 0.0 };
    progress(&hopf);
    branch.points.push(hopf);
    let (first, _) = first_orbit(&sc, &u_eq, &eig, &dir, opts.min_amplitude * v_scale, period)?;
    let p = sc.param(&first.u);
    let pt = BranchPoint::of(p, first.orbit.clone(), None);
    progress(&pt);
    branch.points.push(pt);
    trace(&sc, first, (lo, hi), v_scale, &mut branch, progress)?;
    Ok(Some(branch))
}

/// Amplitudes of the first orbit off the Hopf point, in units of the smallest
/// the branch keeps: a few times that, and larger where the monodromy of so small
/// an orbit is too inaccurate to be described (its flow direction is a
/// difference of nearly equal states; seen on the held-ramp grinder for some
/// intervals at rtol 1e-10).
const FIRST_AMPLITUDES: [f64; 3] = [4.0, 16.0, 64.0];

/// The first orbit of the branch from the Hopf point: predicted at `u_eq +
/// a eig` for the amplitudes [`FIRST_AMPLITUDES`] times `unit`, corrected in the
/// plane normal to `dir`.
fn first_orbit(
    sc: &Scaled<'_>,
    u_eq: &[f64],
    eig: &[f64],
    dir: &[f64],
    unit: f64,
    period: f64,
) -> Result<(Point, usize)> {
    let mut last = None;
    for a in FIRST_AMPLITUDES {
        let pred: Vec<f64> = u_eq.iter().zip(eig).map(|(u, e)| u + a * unit * e).collect();
        match sc.correct(&pred, dir, period) {
            Err(e @ OrbitError::NotAnOrbit(_)) => last = Some(e),
            other => return other,
        }
    }
    Err(last.expect("FIRST_AMPLITUDES is not empty"))
}

impl Branch {
    fn new(key: &str) -> Self {
        Self {
            key: key.to_string(),
            points: Vec::new(),
            hopf: None,
            grazing: None,
            fold: None,
            period_doubling: None,
            end: BranchEnd::MaxPoints,
        }
    }
}

/// Checks the arguments and fixes the scaling at the parameter value `at` (where
/// the branch starts): component sizes, and the interval's length for the
/// parameter. Also returns the velocity scale.
fn setup<'a>(
    spec: &'a ModelSpec,
    key: &'a str,
    from: f64,
    to: f64,
    at: f64,
    opts: &'a ContinuationOptions,
) -> Result<(Scaled<'a>, f64)> {
    if !(from.is_finite() && to.is_finite() && from != to) {
        return Err(OrbitError::InvalidInput(format!(
            "--from and --to must be finite and distinct (got {from}, {to})"
        )));
    }
    if !(opts.ds > 0.0 && opts.ds_min > 0.0 && opts.ds_max >= opts.ds && opts.max_points >= 2) {
        return Err(OrbitError::InvalidInput("continuation step sizes must be positive and ordered".into()));
    }
    spec.number(key)?;
    let frame = Prepared::new(&spec.with(key, at))?.frame;
    let v_scale = frame.steady_velocity().abs().max(frame.scale[frame.body.velocity]);
    // Each component in units of its size in an oscillation of the sliding
    // velocity by v_scale (the tolerance scales would let positions, which move
    // by micrometres, count for nothing, and a corrector jump between branches).
    let natural = steady_sliding(&spec.with(key, at))
        .ok()
        .and_then(|eq| natural_scales(&eq, frame.body.velocity, v_scale).ok().flatten());
    let mut sigma = natural.unwrap_or_else(|| frame.scale.clone());
    sigma.push((to - from).abs());
    Ok((Scaled { spec, key, sigma, opts }, v_scale))
}

/// Steps along the branch from `cur`, adding points (and located special points)
/// to `branch` until it ends; sets `branch.end`.
fn trace(
    sc: &Scaled<'_>,
    mut cur: Point,
    (lo, hi): (f64, f64),
    v_scale: f64,
    branch: &mut Branch,
    progress: &mut dyn FnMut(&BranchPoint),
) -> Result<()> {
    let opts = sc.opts;
    let mut ds = opts.ds;
    branch.end = BranchEnd::MaxPoints;
    while branch.points.len() < opts.max_points {
        let pred: Vec<f64> = cur.u.iter().zip(&cur.tangent).map(|(u, t)| u + ds * t).collect();
        // A corrected point far from its prediction has jumped to another branch.
        let corrected = sc.correct(&pred, &cur.tangent, cur.orbit.period).and_then(|(pt, it)| {
            let dist = pt.u.iter().zip(&pred).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            if dist > ds.max(10.0 * opts.ds_min) {
                Err(OrbitError::NoConvergence { iterations: it, residuals: vec![dist] })
            } else {
                Ok((pt, it))
            }
        });
        let (next, iterations) = match corrected {
            Ok(r) => r,
            Err(e) => {
                ds *= 0.5;
                if ds < opts.ds_min {
                    branch.end = BranchEnd::Stalled(e.to_string());
                    break;
                }
                continue;
            }
        };
        let p = sc.param(&next.u);
        // Special points between `cur` and `next`.
        let (ta, tb) = (tests(sc, &cur), tests(sc, &next));
        for k in 0..3 {
            // A test exactly zero at the new point (an orbit that touches
            // sticking within the run's resolution without sticking) is the
            // special point itself, with the step as its uncertainty.
            let on_point = (tb[k] == 0.0 && ta[k] != 0.0).then(|| {
                let mut bp = BranchPoint::of(p, next.orbit.clone(), Some(TYPES[k]));
                bp.uncertainty = (p - sc.param(&cur.u)).abs();
                bp
            });
            let located = if ta[k] * tb[k] < 0.0 { locate(sc, &cur, &next, ds, k, ta[k])? } else { on_point };
            if let Some(pt) = located {
                let slot = match TYPES[k] {
                    PointType::Fold => &mut branch.fold,
                    PointType::Grazing => &mut branch.grazing,
                    _ => &mut branch.period_doubling,
                };
                slot.get_or_insert(pt.param);
                progress(&pt);
                branch.points.push(pt);
            }
        }
        if p < lo || p > hi {
            branch.end = BranchEnd::LeftInterval;
            break;
        }
        let shrunk = next.orbit.amplitude() < opts.min_amplitude * v_scale;
        let point = BranchPoint::of(p, next.orbit.clone(), None);
        progress(&point);
        branch.points.push(point);
        if shrunk {
            branch.end = BranchEnd::ShrankToSteadySliding;
            break;
        }
        cur = next;
        ds = if iterations <= 3 {
            (1.5 * ds).min(opts.ds_max)
        } else if iterations >= 6 {
            0.5 * ds
        } else {
            ds
        };
    }
    Ok(())
}

/// Bisection in arclength from `cur` (step `ds`) for the zero of test `k`, whose
/// value at `cur` is `at_cur`; every trial point is corrected onto the branch.
/// A trial that cannot be corrected ends the bisection; the bracket reached is
/// then the answer if it is narrower than a thousandth of the step or than
/// `1e-6` of the parameter (six significant digits, what the study reports),
/// else `None`.
fn locate(sc: &Scaled<'_>, cur: &Point, next: &Point, ds: f64, k: usize, at_cur: f64) -> Result<Option<BranchPoint>> {
    let (mut a, mut b) = (0.0, ds);
    let (mut p_a, mut p_b) = (sc.param(&cur.u), sc.param(&next.u));
    let mut best: Option<(f64, Point)> = None;
    for _ in 0..48 {
        let s = 0.5 * (a + b);
        let pred: Vec<f64> = cur.u.iter().zip(&cur.tangent).map(|(u, t)| u + s * t).collect();
        // A trial that cannot be corrected (Newton cycling at a non-smooth point)
        // ends the bisection: the bracket so far is the answer's precision.
        let Ok((pt, _)) = sc.correct(&pred, &cur.tangent, cur.orbit.period) else {
            break;
        };
        let v = tests(sc, &pt)[k];
        if v * at_cur > 0.0 {
            (a, p_a) = (s, sc.param(&pt.u));
        } else {
            (b, p_b) = (s, sc.param(&pt.u));
        }
        let better = best.as_ref().is_none_or(|(bv, _)| v.abs() < bv.abs());
        if better {
            best = Some((v, pt));
        }
        if b - a <= 1e-12 * ds.max(1.0) || v == 0.0 {
            break;
        }
    }
    // A bisection cut short before it narrowed the bracket (a trial that could
    // not be corrected: Newton cycles on the kink of the return map at a
    // grazing) located nothing. Where the bracket is already narrow, the end
    // point nearer the zero is the answer, to the bracket's width.
    let width = (sc.param(&next.u) - sc.param(&cur.u)).abs();
    let narrowed = (p_b - p_a).abs() <= 1e-3 * width
        || (b - a) <= 1e-3 * ds
        || (p_b - p_a).abs() <= 1e-6 * p_a.abs().max(p_b.abs());
    if !narrowed {
        return Ok(None);
    }
    let at_next = tests(sc, next)[k];
    let (end_value, end) = if at_cur.abs() <= at_next.abs() { (at_cur, cur) } else { (at_next, next) };
    let pt = match best {
        Some((v, pt)) if v.abs() <= end_value.abs() => pt,
        _ => end.clone(),
    };
    let mut bp = BranchPoint::of(sc.param(&pt.u), pt.orbit, Some(TYPES[k]));
    bp.uncertainty = 0.5 * (p_b - p_a).abs();
    Ok(Some(bp))
}

/// The end of the stick–slip orbits from a located smooth fold and a located
/// grazing: `"smooth"` where the parameter turns on the branch away from any
/// grazing; `"grazing"` where it turns at the grazing (within 1e-4 relative: the
/// corner of a non-smooth fold) or where, with no turn located, the branch grazes
/// and ends there (the unstable orbits from the Hopf point meet the stable
/// stick–slip orbit, as for the grinder). `None` with neither.
#[must_use]
pub fn classify_fold(smooth: Option<f64>, grazing: Option<f64>) -> Option<(f64, &'static str)> {
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs();
    match (smooth, grazing) {
        (Some(f), Some(g)) if near(f, g) => Some((f, "grazing")),
        (Some(f), _) => Some((f, "smooth")),
        (None, Some(g)) => Some((g, "grazing")),
        (None, None) => None,
    }
}
