//! Phase II of the paper (eq. 2, with the corrections of DESIGN 4.1): the table
//! while grinding. The cutting element (eq. 3, [`CuttingLaw`]) joins the workpiece
//! `m2` to the massless work point `x3`; the contact spring `k3` joins the work
//! point to the wheel `m4`, which sits on the spindle (`k4`, `c4`). The cutting
//! force `r(t) F_st(vrel)` acts on the speed `vrel = v2 - x3'` of the workpiece
//! relative to the work point, against the workpiece and, through `k3`, on the
//! wheel:
//! ```text
//! m2 v2' = -c2 (v2 - v1) - k2 (x2 - x1) - r(t) F_st(vrel)
//! 0      =  r(t) F_st(vrel) - k3 (x3 - x4)             (work-point balance)
//! m4 v4' =  k3 (x3 - x4) - c4 v4 - k4 x4               (corrected signs)
//! ```
//! with the table equation of phase I ([`Table`]) and the ramp `r(t)` of eq. 5.
//!
//! Three contact formulations ([`Formulation`]); indices 0..4 are always
//! `(x1, v1, x2, v2)`:
//! - `dae`: `y = (x1, v1, x2, v2, x3, x4, v4, z)`, mass `diag(1,1,1,1,1,1,1,0)`,
//!   with the algebraic variable `z = rho(t) (x3' - x4')`, a ramp-scaled rate at
//!   which the contact spring is compressed, `rho = r + RHO_FLOOR`
//!   ([`RHO_FLOOR`] = 1e-6). Then `x3' = v4 + z / rho`, `vrel = v2 - v4 - z / rho`,
//!   and the algebraic equation is the work-point balance
//!   `0 = r F_st(vrel) - k3 (x3 - x4)`; the spring force `k3 (x3 - x4)`, equal to
//!   the cutting force on the solution, is what acts on `m2` and `m4`. The
//!   derivative of the balance in `z` is `-(r / rho) F_st'(vrel)`, which is about
//!   `-F_st'` (finite and nonzero: the regularised law is strictly increasing
//!   with a bounded slope) as soon as the ramp exceeds `RHO_FLOOR`, i.e. from
//!   1.6 µs after `t1` on, so the DAE is index 1 and well conditioned wherever
//!   the cutting force acts. (The obvious choice, `vrel` itself as the algebraic
//!   variable, has the derivative `r F_st'`, which vanishes as the ramp starts:
//!   the DAE is then index-2-like for a long time after `t1`, and Rosenbrock
//!   steps there fail with step-size underflow at tight tolerances; scaling by
//!   `r` alone would put an infinite `1/r` into the Jacobian at `t1`.) The
//!   stiffness of the work point, `k3 / (r F_st')`, appears through the `1/rho`
//!   in `x3'`, in the differential part, where an L-stable method damps it; `rho`
//!   only scales the variable, the equations are the same for any `rho > 0`.
//!   Before `t1` the ramp is zero and the balance would not determine the work
//!   point's speed; there the algebraic equation is `0 = -z`: `x3' = x4'`, the
//!   work point is held on the wheel (`x3 = x4`, no force). At `t1` both
//!   equations hold on the held state (the ramp and the spring force are zero),
//!   so the solution passes `t1` continuously; drivers should still stop at `t1`
//!   (the right-hand side switches form there).
//! - `regularized`: `y = (x1, v1, x2, v2, x3, v3, x4, v4)`: the work point has the
//!   small mass `m3`, `m3 v3' = r F_st(v2 - v3) - k3 (x3 - x4)`. A very stiff ODE
//!   (rates `F_st'/m3`, `k3/F_st'`); it tends to `dae` as `m3 -> 0`. Before `t1` no
//!   special case is needed: wheel and work point are unforced and stay at rest.
//! - `rigid`: `y = (x1, v1, x2, v2, x4, v4)`: `k3 -> infinity`, `x3 = x4`, the cutting
//!   force `r F_st(v2 - v4)` acts directly between workpiece and wheel.

use crate::error::ModelError;
use crate::grinder::cutting::{CuttingLaw, Ramp};
use crate::grinder::params::{Formulation, GrinderParams};
use crate::grinder::phase1::{PowerBalance, Table};
use stickslip_solvers::{DenseMatrix, MassMatrix, OdeProblem};

/// Floor of the scale `rho = r + RHO_FLOOR` of the algebraic variable `z` of the
/// `dae` formulation (see the module documentation): keeps `1/rho` finite at `t1`
/// while `r / rho` is close to one once the ramp exceeds about 1e-5.
pub const RHO_FLOOR: f64 = 1e-6;

/// Phase II as an [`OdeProblem`] (an index-1 DAE for `formulation = dae`).
#[derive(Debug, Clone, PartialEq)]
pub struct Phase2 {
    /// Table and workpiece (public: the hybrid layer sets `table.friction`).
    pub table: Table,
    /// The cutting law.
    pub cut: CuttingLaw,
    /// The ramp switching the cutting force on at `t1`.
    pub ramp: Ramp,
    /// Work-point mass (regularized only) \[kg\].
    pub m3: f64,
    /// Wheel mass \[kg\].
    pub m4: f64,
    /// Bearing damping \[N s/m\].
    pub c4: f64,
    /// Contact stiffness \[N/m\].
    pub k3: f64,
    /// Spindle stiffness \[N/m\].
    pub k4: f64,
    formulation: Formulation,
    mass: [f64; 8],
}

const DAE_NAMES: [&str; 8] = ["x1", "v1", "x2", "v2", "x3", "x4", "v4", "z"];
const REG_NAMES: [&str; 8] = ["x1", "v1", "x2", "v2", "x3", "v3", "x4", "v4"];
const RIGID_NAMES: [&str; 6] = ["x1", "v1", "x2", "v2", "x4", "v4"];

impl Phase2 {
    /// Builds phase II with `p.formulation` from validated parameters.
    ///
    /// # Errors
    /// Whatever [`GrinderParams::validate`] refuses.
    pub fn new(p: &GrinderParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self {
            table: Table::from_params(p),
            cut: CuttingLaw::new(&p.cutting),
            ramp: Ramp::of(p),
            m3: p.m3,
            m4: p.m4,
            c4: p.c4,
            k3: p.k3,
            k4: p.k4,
            formulation: p.formulation,
            mass: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
        })
    }

    /// The contact formulation.
    #[must_use]
    pub fn formulation(&self) -> Formulation {
        self.formulation
    }

    /// State names in order, for this formulation.
    #[must_use]
    pub fn state_names(&self) -> &'static [&'static str] {
        match self.formulation {
            Formulation::Dae => &DAE_NAMES,
            Formulation::Regularized => &REG_NAMES,
            Formulation::Rigid => &RIGID_NAMES,
        }
    }

    /// The scale `rho = r + RHO_FLOOR` of the `dae` variable `z` at `t`, or `None`
    /// before `t1` (work point held on the wheel).
    #[must_use]
    pub fn z_scale(&self, t: f64) -> Option<f64> {
        self.ramp.active(t).then(|| self.ramp.value(t) + RHO_FLOOR)
    }

    /// The relative speed the cutting law acts on \[m/s\] (for `dae`, `v2 - v4` while
    /// the work point is held on the wheel).
    #[must_use]
    pub fn relative_speed(&self, t: f64, y: &[f64]) -> f64 {
        match self.formulation {
            Formulation::Dae => match self.z_scale(t) {
                None => y[3] - y[6],
                Some(rho) => y[3] - y[6] - y[7] / rho,
            },
            Formulation::Regularized | Formulation::Rigid => y[3] - y[5],
        }
    }

    /// The cutting force on the workpiece \[N\] (positive: against the feed). For
    /// `dae` this is the contact-spring force `k3 (x3 - x4)`, which equals
    /// `r F_st(vrel)` on consistent states.
    #[must_use]
    pub fn cutting_force(&self, t: f64, y: &[f64]) -> f64 {
        match self.formulation {
            Formulation::Dae => self.k3 * (y[4] - y[5]),
            _ => self.ramp.value(t) * self.cut.force(self.relative_speed(t, y)),
        }
    }

    /// Work-point position `x3` \[m\] (`x4` for the rigid contact).
    #[must_use]
    pub fn work_point(&self, y: &[f64]) -> f64 {
        y[4]
    }

    /// Wheel position and velocity `(x4, v4)`.
    #[must_use]
    pub fn wheel(&self, y: &[f64]) -> (f64, f64) {
        match self.formulation {
            Formulation::Dae => (y[5], y[6]),
            Formulation::Regularized => (y[6], y[7]),
            Formulation::Rigid => (y[4], y[5]),
        }
    }

    /// For `dae`: sets the algebraic `z = y[7]` consistent with the differential
    /// states at `t`: zero while the ramp is zero, otherwise `rho (v2 - v4 - vrel)`
    /// with `vrel` the root of `r F_st(vrel) = k3 (x3 - x4)`, found by safeguarded
    /// Newton on the strictly increasing law. Does nothing for the other formulations.
    pub fn make_consistent(&self, t: f64, y: &mut [f64]) {
        if self.formulation != Formulation::Dae {
            return;
        }
        let r = self.ramp.value(t);
        let Some(rho) = self.z_scale(t).filter(|_| r > 0.0) else {
            y[7] = 0.0;
            return;
        };
        let target = self.k3 * (y[4] - y[5]) / r;
        if !target.is_finite() {
            // A diverged state: no root to find; the stepper reports the NaN.
            y[7] = f64::NAN;
            return;
        }
        // Bracket the root around the power-law inverse, then Newton with bisection.
        let guess = Some(self.cut.inverse(target)).filter(|g| g.is_finite()).unwrap_or(0.0);
        let width = guess.abs().max(self.cut.v_eps) * 2.0;
        let (mut lo, mut hi) = (guess - width, guess + width);
        while self.cut.force(lo) > target {
            lo -= 2.0 * (hi - lo);
        }
        while self.cut.force(hi) < target {
            hi += 2.0 * (hi - lo);
        }
        let mut w = guess.clamp(lo, hi);
        for _ in 0..200 {
            let (f, df) = self.cut.force_and_dv(w);
            let g = f - target;
            if g == 0.0 {
                break;
            }
            if g > 0.0 {
                hi = w;
            } else {
                lo = w;
            }
            let newton = w - g / df;
            w = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
            if (hi - lo) <= 4.0 * f64::EPSILON * w.abs() || (g / df).abs() <= 1e-15 * w.abs().max(self.cut.v_eps) {
                break;
            }
        }
        y[7] = rho * (y[3] - y[6] - w);
    }

    /// Total mechanical energy \[J\]: kinetic energy of every mass and the energy in
    /// every spring (drive, chuck, contact, spindle).
    #[must_use]
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        let (x4, v4) = self.wheel(y);
        let mut e = self.table.energy(t, y) + 0.5 * (self.m4 * v4 * v4 + self.k4 * x4 * x4);
        match self.formulation {
            Formulation::Dae => e += 0.5 * self.k3 * (y[4] - x4).powi(2),
            Formulation::Regularized => e += 0.5 * (self.k3 * (y[4] - x4).powi(2) + self.m3 * y[5] * y[5]),
            Formulation::Rigid => {}
        }
        e
    }

    /// Terms of the energy balance \[W\]; `dE/dt` along the flow equals `net()`.
    #[must_use]
    pub fn power(&self, t: f64, y: &[f64]) -> PowerBalance {
        self.power_with_friction(t, y, self.table.friction_force(t, y).0)
    }

    /// Terms of the energy balance \[W\] when the slideway friction force is `ff` \[N\].
    #[must_use]
    pub fn power_with_friction(&self, t: f64, y: &[f64], ff: f64) -> PowerBalance {
        let mut p = self.table.power_with_friction(t, y, ff);
        let (_, v4) = self.wheel(y);
        p.damper_c4 = self.c4 * v4 * v4;
        p.cutting = self.cutting_force(t, y) * self.relative_speed(t, y);
        p
    }
}

impl OdeProblem for Phase2 {
    fn dim(&self) -> usize {
        match self.formulation {
            Formulation::Dae | Formulation::Regularized => 8,
            Formulation::Rigid => 6,
        }
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let r = self.ramp.value(t);
        let v2 = y[3];
        match self.formulation {
            Formulation::Dae => {
                let (x3, x4, v4, z) = (y[4], y[5], y[6], y[7]);
                let fk = self.k3 * (x3 - x4);
                self.table.rhs(t, y, fk, dy);
                if let Some(rho) = self.z_scale(t) {
                    let zr = z / rho;
                    dy[4] = v4 + zr;
                    dy[7] = r * self.cut.force(v2 - v4 - zr) - fk;
                } else {
                    dy[4] = v4;
                    dy[7] = -z;
                }
                dy[5] = v4;
                dy[6] = (fk - self.c4 * v4 - self.k4 * x4) / self.m4;
            }
            Formulation::Regularized => {
                let (x3, v3, x4, v4) = (y[4], y[5], y[6], y[7]);
                let fc = r * self.cut.force(v2 - v3);
                self.table.rhs(t, y, fc, dy);
                let fk = self.k3 * (x3 - x4);
                dy[4] = v3;
                dy[5] = (fc - fk) / self.m3;
                dy[6] = v4;
                dy[7] = (fk - self.c4 * v4 - self.k4 * x4) / self.m4;
            }
            Formulation::Rigid => {
                let (x4, v4) = (y[4], y[5]);
                let fc = r * self.cut.force(v2 - v4);
                self.table.rhs(t, y, fc, dy);
                dy[4] = v4;
                dy[5] = (fc - self.c4 * v4 - self.k4 * x4) / self.m4;
            }
        }
    }

    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.table.jacobian(t, y, jac);
        let r = self.ramp.value(t);
        let df = self.cut.force_dv(self.relative_speed(t, y)); // F_st'(vrel)
        let (m2, m3, m4, k3, k4, c4) = (self.table.m2, self.m3, self.m4, self.k3, self.k4, self.c4);
        match self.formulation {
            Formulation::Dae => {
                jac[(3, 4)] = -k3 / m2;
                jac[(3, 5)] = k3 / m2;
                jac[(4, 6)] = 1.0;
                if let Some(rho) = self.z_scale(t) {
                    jac[(4, 7)] = 1.0 / rho;
                    jac[(7, 3)] = r * df;
                    jac[(7, 6)] = -r * df;
                    jac[(7, 7)] = -r * df / rho;
                    jac[(7, 4)] = -k3;
                    jac[(7, 5)] = k3;
                } else {
                    jac[(7, 7)] = -1.0;
                }
                jac[(5, 6)] = 1.0;
                jac[(6, 4)] = k3 / m4;
                jac[(6, 5)] = -(k3 + k4) / m4;
                jac[(6, 6)] = -c4 / m4;
            }
            Formulation::Regularized => {
                let dfc = r * df;
                jac[(3, 3)] -= dfc / m2;
                jac[(3, 5)] = dfc / m2;
                jac[(4, 5)] = 1.0;
                jac[(5, 3)] = dfc / m3;
                jac[(5, 5)] = -dfc / m3;
                jac[(5, 4)] = -k3 / m3;
                jac[(5, 6)] = k3 / m3;
                jac[(6, 7)] = 1.0;
                jac[(7, 4)] = k3 / m4;
                jac[(7, 6)] = -(k3 + k4) / m4;
                jac[(7, 7)] = -c4 / m4;
            }
            Formulation::Rigid => {
                let dfc = r * df;
                jac[(3, 3)] -= dfc / m2;
                jac[(3, 5)] = dfc / m2;
                jac[(4, 5)] = 1.0;
                jac[(5, 3)] = dfc / m4;
                jac[(5, 5)] = -(dfc + c4) / m4;
                jac[(5, 4)] = -k4 / m4;
            }
        }
        true
    }

    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        out.fill(0.0);
        self.table.time_derivative(t, y, out);
        let r = self.ramp.value(t);
        let dr = self.ramp.dt(t);
        let vrel = self.relative_speed(t, y);
        match self.formulation {
            Formulation::Dae => {
                if let Some(rho) = self.z_scale(t) {
                    // rho' = r'
                    let zr2 = y[7] / (rho * rho);
                    let (f, df) = self.cut.force_and_dv(vrel);
                    out[4] = -zr2 * dr;
                    out[7] = dr * f + r * df * zr2 * dr;
                }
            }
            Formulation::Regularized => {
                let dfc_dt = dr * self.cut.force(vrel);
                out[3] -= dfc_dt / self.table.m2;
                out[5] = dfc_dt / self.m3;
            }
            Formulation::Rigid => {
                let dfc_dt = dr * self.cut.force(vrel);
                out[3] -= dfc_dt / self.table.m2;
                out[5] = dfc_dt / self.m4;
            }
        }
        true
    }

    fn mass(&self) -> MassMatrix<'_> {
        match self.formulation {
            Formulation::Dae => MassMatrix::Diagonal(&self.mass),
            Formulation::Regularized | Formulation::Rigid => MassMatrix::Identity,
        }
    }

    /// `dae`: the scaled compression rate `z` needs no error control. It is an
    /// auxiliary variable (every output is a differential state or the spring force
    /// `k3 (x3 - x4)`), fixed by the work-point balance, and it changes almost
    /// discontinuously when `vrel` crosses the cutting law's regularisation width,
    /// where a BDF error test on it fails step after step (down to step-size
    /// underflow in the matrix of issue 11; docs/results.md). The other
    /// formulations have no algebraic component.
    fn suppressed_algebraic_components(&self) -> Vec<bool> {
        let mut s = vec![false; self.dim()];
        if self.formulation == Formulation::Dae {
            s[7] = true;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grinder::phase1::tests::check_jacobian;
    use crate::grinder::phase1::TableFriction;
    use stickslip_solvers::{registry, Options, Stepper};

    fn params(formulation: Formulation) -> GrinderParams {
        GrinderParams { phase: crate::grinder::params::Phase::Two, formulation, ..GrinderParams::default() }
    }

    fn problem(formulation: Formulation) -> Phase2 {
        Phase2::new(&params(formulation)).unwrap()
    }

    /// A non-trivial state at `t` and the scale of each component: table and
    /// workpiece near the feed speed, wheel pushed by up to a few hundred N (for
    /// `dae` consistent with the ramp at `t`, then moved off the constraint).
    fn state(p: &Phase2, t: f64) -> (Vec<f64>, Vec<f64>) {
        let (x1, v1, x2, v2) = (2.1e-4, 8.7e-4, 2.099e-4, 9.3e-4);
        match p.formulation() {
            Formulation::Dae => {
                // On the manifold (the contact spring carries the cutting force at
                // vrel = 0.9 mm/s; held work point while the ramp is zero), then
                // moved off it.
                let (x4, v4, vrel) = (3.5e-8, 2.0e-5, 9.0e-4);
                let r = p.ramp.value(t);
                let x3 = x4 + r * p.cut.force(vrel) / p.k3;
                let mut y = vec![x1, v1, x2, v2, x3, x4, v4, 0.0];
                p.make_consistent(t, &mut y);
                let want = if r > 0.0 { vrel } else { v2 - v4 };
                assert!((p.relative_speed(t, &y) - want).abs() < 1e-12);
                let rho = p.z_scale(t).unwrap_or(1.0);
                y[4] += 1e-3 * (x3 - x4) + 1e-12;
                y[7] = 1.03 * y[7] + 1e-3 * rho * 1e-5;
                (y, vec![1e-4, 1e-3, 1e-4, 1e-3, 1e-7, 1e-7, 1e-5, rho * 1e-5])
            }
            Formulation::Regularized => (
                vec![x1, v1, x2, v2, 1.1e-7, 2.4e-5, 3.5e-8, 2.0e-5],
                vec![1e-4, 1e-3, 1e-4, 1e-3, 1e-7, 1e-5, 1e-7, 1e-5],
            ),
            Formulation::Rigid => (vec![x1, v1, x2, v2, 3.5e-8, 2.0e-5], vec![1e-4, 1e-3, 1e-4, 1e-3, 1e-7, 1e-5]),
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        for f in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
            let mut p = problem(f);
            for &t in &[0.1, 0.2, 0.2 + 1e-4, 0.201, 0.45, 3.0] {
                // (at t1 itself the form of f switches: no time difference there)
                let ts = (t - p.ramp.t1).abs().min(1.0);
                let (y, scale) = state(&p, t);
                check_jacobian(&p, t, &y, &scale, ts, 1e-5);
                // relative speed inside the regularisation of the cutting law
                let mut y2 = y.clone();
                match f {
                    Formulation::Dae => y2[7] = p.z_scale(t).unwrap_or(0.0) * (y2[3] - y2[6] - 4e-7),
                    _ => y2[3] = y2[5] + 4e-7,
                }
                check_jacobian(&p, t, &y2, &scale, ts, 1e-5);
            }
            p.table.friction = TableFriction::Stuck;
            let (y, scale) = state(&p, 0.45);
            check_jacobian(&p, 0.45, &y, &scale, 0.25, 1e-5);
        }
    }

    #[test]
    fn dae_initial_state_is_consistent() {
        for t1 in [0.0, 0.2] {
            let p = Phase2::new(&GrinderParams { t1, ..params(Formulation::Dae) }).unwrap();
            let y0 = [0.0; 8];
            let mut dy = [1.0; 8];
            p.rhs(0.0, &y0, &mut dy);
            assert_eq!(dy[7], 0.0, "t1 = {t1}");
            let mut y = y0;
            p.make_consistent(0.0, &mut y);
            assert_eq!(y, y0);
        }
        assert_eq!(
            problem(Formulation::Dae).algebraic_components(),
            [false, false, false, false, false, false, false, true]
        );
        assert!(problem(Formulation::Regularized).algebraic_components().iter().all(|a| !a));
        // Only z is exempt from error control, and only where it exists.
        assert_eq!(
            problem(Formulation::Dae).suppressed_algebraic_components(),
            [false, false, false, false, false, false, false, true]
        );
        for f in [Formulation::Regularized, Formulation::Rigid] {
            assert!(problem(f).suppressed_algebraic_components().iter().all(|a| !a));
        }
    }

    #[test]
    fn make_consistent_solves_the_balance() {
        let p = problem(Formulation::Dae);
        let t = 0.45;
        let (mut y, _) = state(&p, t);
        p.make_consistent(t, &mut y);
        let mut dy = [0.0; 8];
        p.rhs(t, &y, &mut dy);
        assert!(dy[7].abs() < 1e-9 * p.k3 * (y[4] - y[5]).abs(), "{}", dy[7]);
        // small force: root inside the regularised branch
        y[4] = y[5] + 1e-12;
        p.make_consistent(t, &mut y);
        p.rhs(t, &y, &mut dy);
        assert!(p.relative_speed(t, &y).abs() < p.cut.v_eps && dy[7].abs() < 1e-12);
    }

    #[test]
    fn energy_balance_holds_pointwise() {
        for f in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
            let p = problem(f);
            let t = 0.45;
            let (mut y, _) = state(&p, t);
            p.make_consistent(t, &mut y);
            let n = p.dim();
            let mut dy = vec![0.0; n];
            p.rhs(t, &y, &mut dy);
            let h = 1e-9;
            let yp: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a + h * b).collect();
            let ym: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a - h * b).collect();
            let de = (p.energy(t + h, &yp) - p.energy(t - h, &ym)) / (2.0 * h);
            let pb = p.power(t, &y);
            assert!((de - pb.net()).abs() < 1e-5 * pb.input.abs(), "{f:?}: {de} vs {}", pb.net());
        }
    }

    /// Integrates from rest to `t_end` and returns the final state and the
    /// range of v1 over the last `window` seconds.
    fn run(p: Phase2, t_end: f64, window: f64) -> (Vec<f64>, f64, f64) {
        let n = p.dim();
        let mut s = registry::build("ros3p", p, 0.0, &vec![0.0; n], Options::new(1e-6, 1e-9)).unwrap();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = vec![0.0; n];
        s.set_stop_time(Some(t_end));
        while s.t() < t_end {
            s.step().unwrap();
            if s.t() > t_end - window {
                for k in 0..=4 {
                    let tk = s.t_prev() + (s.t() - s.t_prev()) * k as f64 / 4.0;
                    s.interpolate(tk, &mut y).unwrap();
                    lo = lo.min(y[1]);
                    hi = hi.max(y[1]);
                }
            }
        }
        (s.y().to_vec(), lo, hi)
    }

    #[test]
    fn formulations_agree_and_cutting_damps_stick_slip() {
        let t_end = 0.5;
        let mut out = Vec::new();
        for f in [Formulation::Dae, Formulation::Regularized, Formulation::Rigid] {
            let p = Phase2::new(&GrinderParams { t1: 0.1, ..params(f) }).unwrap();
            let (y, lo, hi) = run(p, t_end, 0.05);
            eprintln!(
                "{f:?}: x1 = {:.6e}, v1 = {:.6e}, v1 range over the last 0.05 s [{lo:.4e}, {hi:.4e}]",
                y[0], y[1]
            );
            out.push((y, lo, hi));
        }
        // Steady sliding at the feed speed once the cutting force has built up.
        // (v1 stays a little below v0 while the ramp still grows: the drive spring
        // stretches at r'(t) F_st / k1, about 3e-5 m/s at t = 0.5 s.)
        for (_, lo, hi) in &out {
            assert!(hi - lo < 1e-5 && (lo - 1e-3).abs() < 5e-5, "[{lo}, {hi}]");
        }
        // dae and regularized (m3 = 1e-6 kg) agree closely; rigid is close too.
        let (yd, yr, yg) = (&out[0].0, &out[1].0, &out[2].0);
        assert!((yd[0] - yr[0]).abs() < 1e-6 * yd[0].abs(), "{} vs {}", yd[0], yr[0]);
        assert!((yd[0] - yg[0]).abs() < 1e-3 * yd[0].abs(), "{} vs {}", yd[0], yg[0]);
    }
}
