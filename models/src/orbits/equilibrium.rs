//! Steady sliding as an equilibrium of the sliding vector field, its eigenvalues,
//! and the Hopf point where a complex pair crosses the imaginary axis.
//!
//! In the frame `r = y − t d` steady sliding solves `f(t0, r) − d = 0` in the
//! sliding mode (forward sliding at the drift speed). Newton's method solves it
//! with the model's own Jacobian, which is also the linearisation whose
//! eigenvalues decide stability. The Hopf point in a parameter is the root of the
//! largest real part, bracketed on a grid and bisected to rounding; it is a Hopf
//! point if the crossing eigenvalues are a complex pair.

use super::{eigenvalues, ModelSpec, OrbitError, Prepared, Result};
use stickslip_solvers::linalg::Lu;
use stickslip_solvers::{DenseMatrix, HybridSystem, OdeProblem};

/// Steady sliding of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// The state at the model's initial time (positions in the frame `y − t d`).
    pub state: Vec<f64>,
    /// Eigenvalues of the linearisation, `[re, im]`, largest real part first.
    pub eigenvalues: Vec<[f64; 2]>,
    /// `max_i |f_i − d_i| / scale_i` at the solution.
    pub residual: f64,
    /// The linearisation there.
    pub jacobian: DenseMatrix,
}

impl Equilibrium {
    /// The largest real part of the eigenvalues (negative: stable).
    #[must_use]
    pub fn leading_real_part(&self) -> f64 {
        self.eigenvalues.first().map_or(f64::NEG_INFINITY, |e| e[0])
    }
}

/// Newton's method on `f(t0, r) − d = 0` in the sliding mode.
///
/// # Errors
/// A model this layer does not handle, a singular linearisation, or no convergence.
pub fn steady_sliding(spec: &ModelSpec) -> Result<Equilibrium> {
    let Prepared { mut inst, frame: prep } = Prepared::new(spec)?;
    let n = inst.y0.len();
    let t0 = inst.t0;
    let mut r = inst.y0.clone();
    r[prep.body.velocity] = prep.steady_velocity();
    inst.problem.initialize(t0, &mut r)?;
    let problem = &inst.problem;
    let (mut f, mut jac, mut lu) = (vec![0.0; n], DenseMatrix::zeros(n, n), Lu::new(n));
    let mut residuals = Vec::new();
    for _ in 0..50 {
        problem.rhs(t0, &r, &mut f);
        for (fi, di) in f.iter_mut().zip(&prep.drift) {
            *fi -= di;
        }
        residuals.push(prep.scale.iter().zip(&f).map(|(s, v)| (v / s).abs()).fold(0.0, f64::max));
        jacobian(&**problem, t0, &r, &mut jac);
        lu.matrix_mut().as_mut_slice().copy_from_slice(jac.as_slice());
        lu.factor().map_err(|_| OrbitError::Unsupported("steady sliding: singular linearisation".into()))?;
        lu.solve_in_place(&mut f);
        for (ri, di) in r.iter_mut().zip(&f) {
            *ri -= di;
        }
        if prep.scaled_norm(&f, &r) <= 1e-14 {
            problem.rhs(t0, &r, &mut f);
            let residual = prep.scale.iter().zip(f.iter().zip(&prep.drift)).map(|(s, (v, d))| ((v - d) / s).abs());
            let residual = residual.fold(0.0, f64::max);
            jacobian(&**problem, t0, &r, &mut jac);
            let v = r[prep.body.velocity];
            if v.is_nan() || v * prep.steady_velocity() < 0.0 {
                return Err(OrbitError::Unsupported(format!("steady sliding not found (sliding velocity {v:e})")));
            }
            return Ok(Equilibrium { state: r, eigenvalues: eigenvalues(&jac)?, residual, jacobian: jac });
        }
    }
    Err(OrbitError::NoConvergence { iterations: residuals.len(), residuals })
}

/// The model's Jacobian at `(t, y)`, or forward differences if it has none.
fn jacobian(problem: &dyn OdeProblem, t: f64, y: &[f64], jac: &mut DenseMatrix) {
    jac.fill_zero();
    if problem.jacobian(t, y, jac) {
        return;
    }
    let n = y.len();
    let (mut yw, mut fw) = (y.to_vec(), vec![0.0; n]);
    let mut base = vec![0.0; n];
    problem.rhs(t, y, &mut base);
    for j in 0..n {
        let h = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
        yw[j] = y[j] + h;
        problem.rhs(t, &yw, &mut fw);
        for i in 0..n {
            jac[(i, j)] = (fw[i] - base[i]) / (yw[j] - y[j]);
        }
        yw[j] = y[j];
    }
}

/// A located change of stability of steady sliding.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityChange {
    /// The parameter.
    pub key: String,
    /// Its value at the crossing.
    pub value: f64,
    /// Imaginary part of the crossing eigenvalue (rad/s); zero for a real crossing.
    pub frequency: f64,
    /// Largest real part at the located value (zero to rounding).
    pub leading_real_part: f64,
    /// `true` for a complex pair (a Hopf point), `false` for a real eigenvalue.
    pub hopf: bool,
}

/// Locates where steady sliding changes stability as `key` goes from `from` to
/// `to`: the first sign change of the largest real part on `samples` equal
/// intervals, bisected until the bracket is a few ulps wide. `None` if the sign
/// does not change.
///
/// # Errors
/// Bad arguments, or an equilibrium that cannot be computed at some value.
pub fn locate_stability_change(
    spec: &ModelSpec,
    key: &str,
    from: f64,
    to: f64,
    samples: usize,
) -> Result<Option<StabilityChange>> {
    if !(from.is_finite() && to.is_finite() && from != to) || samples == 0 {
        return Err(OrbitError::InvalidInput(format!(
            "need finite, distinct bounds and samples > 0 (got {from}, {to})"
        )));
    }
    spec.number(key)?;
    let lead = |p: f64| steady_sliding(&spec.with(key, p)).map(|e| e.leading_real_part());
    let mut a = from;
    let mut la = lead(a)?;
    for k in 1..=samples {
        let b = from + (to - from) * k as f64 / samples as f64;
        let lb = lead(b)?;
        if la == 0.0 || la.signum() != lb.signum() {
            let (mut lo, mut hi, mut l_lo) = (a, b, la);
            while (hi - lo).abs() > 4.0 * f64::EPSILON * hi.abs().max(lo.abs()) {
                let mid = 0.5 * (lo + hi);
                let lm = lead(mid)?;
                if lm.signum() == l_lo.signum() && lm != 0.0 {
                    (lo, l_lo) = (mid, lm);
                } else {
                    hi = mid;
                }
            }
            let value = if l_lo.abs() < lead(hi)?.abs() { lo } else { hi };
            let eq = steady_sliding(&spec.with(key, value))?;
            let e = eq.eigenvalues[0];
            return Ok(Some(StabilityChange {
                key: key.to_string(),
                value,
                frequency: e[1].abs(),
                leading_real_part: e[0],
                hopf: e[1] != 0.0,
            }));
        }
        (a, la) = (b, lb);
    }
    Ok(None)
}

/// The displacement from steady sliding, on the section (the sliding velocity
/// `velocity` at its steady value and falling), of the small orbit born where the
/// leading complex pair `α ± iω` crosses: with `w` its eigenvector for `+iω`, the
/// linear motion `Re(w e^{iθ})` is on the section at `e^{iθ} = i conj(w_v)/|w_v|`.
/// Scaled per unit amplitude of the sliding velocity (divided by `|w_v|`). `None`
/// without a complex leading pair.
///
/// # Errors
/// The eigenvalue solver failing.
pub fn hopf_direction(eq: &Equilibrium, velocity: usize) -> Result<Option<Vec<f64>>> {
    let Some(w) = leading_eigenvector(eq)? else {
        return Ok(None);
    };
    let wv = w[velocity];
    let r2 = wv[0] * wv[0] + wv[1] * wv[1];
    if r2 == 0.0 {
        return Ok(None);
    }
    let (cr, ci) = (wv[0] / r2, -wv[1] / r2);
    // d_j = Re(i w_j c) / |w_v| = -Im(w_j c) / |w_v|.
    Ok(Some(w.iter().map(|wj| -(wj[0] * ci + wj[1] * cr)).collect()))
}

/// The eigenvector `[re, im]` per component of the leading complex eigenvalue
/// (largest real part among those with positive imaginary part); `None` without one.
fn leading_eigenvector(eq: &Equilibrium) -> Result<Option<Vec<[f64; 2]>>> {
    let a = &eq.jacobian;
    let n = a.nrows();
    let m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let e = m.eigen().map_err(|e| OrbitError::Unsupported(format!("eigen decomposition failed: {e:?}")))?;
    let s = e.S();
    let Some(k) = (0..n).filter(|&k| s[k].im > 0.0).max_by(|&a, &b| s[a].re.total_cmp(&s[b].re)) else {
        return Ok(None);
    };
    let u = e.U();
    Ok(Some((0..n).map(|i| [u[(i, k)].re, u[(i, k)].im]).collect()))
}

/// Natural sizes of the state components for an oscillation of the sliding
/// velocity of amplitude `v_scale` about steady sliding: `v_scale |w_i| / |w_v|`
/// for the eigenvector `w` of the leading complex pair (a position's size is the
/// velocity's over the frequency), floored at 1e-3 of the largest. `None` without
/// a complex pair.
///
/// # Errors
/// The eigenvalue solver failing.
pub fn natural_scales(eq: &Equilibrium, velocity: usize, v_scale: f64) -> Result<Option<Vec<f64>>> {
    let Some(w) = leading_eigenvector(eq)? else {
        return Ok(None);
    };
    let modulus: Vec<f64> = w.iter().map(|c| c[0].hypot(c[1])).collect();
    let wv = modulus[velocity];
    if wv.is_nan() || wv <= 0.0 {
        return Ok(None);
    }
    let raw: Vec<f64> = modulus.iter().map(|m| v_scale * m / wv).collect();
    let top = raw.iter().copied().fold(0.0, f64::max);
    Ok(Some(raw.iter().map(|r| r.max(1e-3 * top)).collect()))
}
