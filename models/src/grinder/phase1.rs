//! Phase I of the paper (eq. 1): the idle table, no cutting force.
//!
//! State `y = (x1, v1, x2, v2)`: table position and velocity, workpiece position
//! and velocity \[m, m/s\]. With the carriage at `x0 + v0 t` and the friction force
//! `F_d(v1)` of the slideway,
//! ```text
//! m1 v1' = c1 (v0 - v1) + k1 (x0 + v0 t - x1) - c2 (v1 - v2) - k2 (x1 - x2) - F_d(v1)
//! m2 v2' = -c2 (v2 - v1) - k2 (x2 - x1)
//! ```
//! [`Table`] holds this part of the model; phase II ([`crate::grinder::phase2`])
//! reuses it and adds the cutting force on `m2`.
//!
//! How the friction force is obtained is the public field [`Table::friction`]:
//! the smooth regularised law of [`FrictionLaw::smooth`] (always sliding, the
//! `contact=smooth` variant), or one branch per mode of the exact hybrid system
//! ([`crate::grinder::hybrid`]): [`TableFriction::Slip`] (the sliding curve of one
//! sign), [`TableFriction::Fixed`] (the held branch of eq. 4),
//! [`TableFriction::Plateau`] (zero acceleration, the friction force equal to the
//! holding force, but never below the held value) and [`TableFriction::Stuck`] (`x1' = v1' = 0`, the sliding
//! velocity held at exactly zero); [`Table::holding_force`] is the force the
//! contact must hold while stuck or on the plateau.

use crate::contact::friction::FrictionLaw;
use crate::contact::StickSlip;
use crate::error::ModelError;
use crate::grinder::params::GrinderParams;
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// How the slideway friction force on the table is obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TableFriction {
    /// The smooth regularised law `F(v1)` ([`FrictionLaw::smooth`]): always sliding.
    Smooth,
    /// A force set from outside \[N\], independent of the state (acts like the other
    /// friction forces: it is subtracted in the `m1` equation).
    Fixed(f64),
    /// The table is stuck: `x1' = 0`, `v1' = 0` (the friction force equals
    /// [`Table::holding_force`] as long as that lies inside the static limit).
    Stuck,
    /// Sliding with the sign `s` (`+1.0` or `-1.0`) on the sliding curve:
    /// `F = s S(s v1)` with `S` continued smoothly to small negative arguments
    /// ([`FrictionLaw::branch`]), so that the force stays on the mode's branch in
    /// the step in which `v1` crosses zero (before the event is located).
    Slip(f64),
    /// The zero-acceleration sliding mode of the memory law, sliding with the sign
    /// `sign`: while `sign H >= floor` (`H` the holding force) the friction force is
    /// `H`, `x1' = v1` and `v1' = 0` (the velocity frozen exactly); below, the force
    /// stays at `sign floor` (the held value) and the table decelerates as on the
    /// held branch (the two branches join continuously there).
    Plateau {
        /// Sliding direction, `+1.0` or `-1.0`.
        sign: f64,
        /// The held force magnitude `Fh` \[N\], the least friction force on the plateau.
        floor: f64,
    },
}

/// The table and workpiece part of the model, shared by both phases.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Table mass \[kg\].
    pub m1: f64,
    /// Feed-drive damping \[N s/m\].
    pub c1: f64,
    /// Feed-drive stiffness \[N/m\].
    pub k1: f64,
    /// Workpiece mass \[kg\].
    pub m2: f64,
    /// Chuck damping \[N s/m\].
    pub c2: f64,
    /// Chuck stiffness \[N/m\].
    pub k2: f64,
    /// Carriage velocity \[m/s\].
    pub v0: f64,
    /// Initial strain of the carriage spring \[m\].
    pub x0: f64,
    /// The friction law of the slideway.
    pub law: FrictionLaw,
    /// Regularisation velocity of the smooth law \[m/s\].
    pub v_reg: f64,
    /// How the friction force is obtained (public for the hybrid layer).
    pub friction: TableFriction,
}

/// The terms of the energy balance `dE/dt = input - dissipated` \[W\].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PowerBalance {
    /// Power the carriage puts in through the drive spring and damper:
    /// `(k1 (x0 + v0 t - x1) + c1 (v0 - v1)) v0`.
    pub input: f64,
    /// Dissipated by the drive damper, `c1 (v0 - v1)^2`.
    pub damper_c1: f64,
    /// Dissipated by the chuck damper, `c2 (v1 - v2)^2`.
    pub damper_c2: f64,
    /// Dissipated by the wheel bearing damper, `c4 v4^2` (phase II only).
    pub damper_c4: f64,
    /// Dissipated by slideway friction, `F_d v1` (zero while stuck).
    pub friction: f64,
    /// Dissipated by the cutting element, `F_st * (relative speed)`.
    pub cutting: f64,
}

impl PowerBalance {
    /// Dissipated by all viscous dampers.
    #[must_use]
    pub fn dampers(&self) -> f64 {
        self.damper_c1 + self.damper_c2 + self.damper_c4
    }

    /// Everything dissipated: dampers, friction and cutting.
    #[must_use]
    pub fn dissipation(&self) -> f64 {
        self.dampers() + self.friction + self.cutting
    }

    /// `input - dissipation`: equals `dE/dt`.
    #[must_use]
    pub fn net(&self) -> f64 {
        self.input - self.dissipation()
    }
}

impl Table {
    /// The table part of `p` (not validated; see [`GrinderParams::validate`]).
    #[must_use]
    pub fn from_params(p: &GrinderParams) -> Self {
        Self {
            m1: p.m1,
            c1: p.c1,
            k1: p.k1,
            m2: p.m2,
            c2: p.c2,
            k2: p.k2,
            v0: p.v0,
            x0: p.x0,
            law: p.friction_law(),
            v_reg: p.v_reg,
            friction: TableFriction::Smooth,
        }
    }

    /// Carriage position `x0 + v0 t` \[m\].
    #[must_use]
    pub fn carriage(&self, t: f64) -> f64 {
        self.x0 + self.v0 * t
    }

    /// Every force on the table except slideway friction \[N\]: drive spring and
    /// damper, chuck spring and damper. While stuck, the friction force must equal
    /// this (the hybrid layer compares it with the static limit).
    #[must_use]
    pub fn holding_force(&self, t: f64, y: &[f64]) -> f64 {
        let (x1, v1, x2, v2) = (y[0], y[1], y[2], y[3]);
        self.c1 * (self.v0 - v1) + self.k1 * (self.carriage(t) - x1) - self.c2 * (v1 - v2) - self.k2 * (x1 - x2)
    }

    /// Slideway friction force on the table and its derivative in `v1`.
    #[must_use]
    pub fn friction_force(&self, t: f64, y: &[f64]) -> (f64, f64) {
        self.friction_force_for(self.friction, t, y)
    }

    /// The slideway friction force and its derivative in `v1` if it were obtained as
    /// `friction` (the energy account of a state sampled in an earlier mode).
    #[must_use]
    pub fn friction_force_for(&self, friction: TableFriction, t: f64, y: &[f64]) -> (f64, f64) {
        match friction {
            TableFriction::Smooth => self.law.smooth(y[1], self.v_reg),
            TableFriction::Fixed(f) => (f, 0.0),
            TableFriction::Stuck => (self.holding_force(t, y), 0.0),
            TableFriction::Plateau { sign, floor } => {
                let h = self.holding_force(t, y);
                (if sign * h >= floor { h } else { sign * floor }, 0.0)
            }
            TableFriction::Slip(s) => StickSlip::new(self.law).slip_force(s, y[1]),
        }
    }

    /// Fills `dy[0..4]` with the cutting force `f_cut` \[N\] acting against the
    /// workpiece.
    pub fn rhs(&self, t: f64, y: &[f64], f_cut: f64, dy: &mut [f64]) {
        let (x1, v1, x2, v2) = (y[0], y[1], y[2], y[3]);
        if self.friction == TableFriction::Stuck {
            dy[0] = 0.0;
            dy[1] = 0.0;
        } else if self.on_plateau(t, y) {
            dy[0] = v1;
            dy[1] = 0.0;
        } else {
            let (ff, _) = self.friction_force(t, y);
            dy[0] = v1;
            dy[1] = (self.holding_force(t, y) - ff) / self.m1;
        }
        dy[2] = v2;
        dy[3] = (-self.c2 * (v2 - v1) - self.k2 * (x2 - x1) - f_cut) / self.m2;
    }

    /// Writes the Jacobian of `dy[0..4]` with respect to `y[0..4]` (without the
    /// cutting force) into the top-left block of `jac`.
    pub fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) {
        if self.on_plateau(t, y) {
            jac[(0, 1)] = 1.0;
        } else if self.friction != TableFriction::Stuck {
            let (_, dff) = self.friction_force(t, y);
            jac[(0, 1)] = 1.0;
            jac[(1, 0)] = -(self.k1 + self.k2) / self.m1;
            jac[(1, 1)] = -(self.c1 + self.c2 + dff) / self.m1;
            jac[(1, 2)] = self.k2 / self.m1;
            jac[(1, 3)] = self.c2 / self.m1;
        }
        jac[(2, 3)] = 1.0;
        jac[(3, 0)] = self.k2 / self.m2;
        jac[(3, 1)] = self.c2 / self.m2;
        jac[(3, 2)] = -self.k2 / self.m2;
        jac[(3, 3)] = -self.c2 / self.m2;
    }

    /// Whether the table is on the flat part of a plateau at `(t, y)` (friction
    /// force equal to the holding force, `v1' = 0`).
    #[must_use]
    pub fn on_plateau(&self, t: f64, y: &[f64]) -> bool {
        match self.friction {
            TableFriction::Plateau { sign, floor } => sign * self.holding_force(t, y) >= floor,
            _ => false,
        }
    }

    /// `∂/∂t` of `dy[0..4]` (without the cutting force): the carriage moves.
    pub fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
        out[1] = if self.friction == TableFriction::Stuck || self.on_plateau(t, y) {
            0.0
        } else {
            self.k1 * self.v0 / self.m1
        };
        out[2] = 0.0;
        out[3] = 0.0;
    }

    /// Kinetic energy of table and workpiece plus the energy in springs k1, k2 \[J\].
    #[must_use]
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        let (x1, v1, x2, v2) = (y[0], y[1], y[2], y[3]);
        let s = self.carriage(t) - x1;
        0.5 * (self.m1 * v1 * v1 + self.m2 * v2 * v2 + self.k1 * s * s + self.k2 * (x1 - x2).powi(2))
    }

    /// Input and dissipated power of the table part (no cutting), with the friction
    /// force of [`Table::friction`].
    #[must_use]
    pub fn power(&self, t: f64, y: &[f64]) -> PowerBalance {
        self.power_with_friction(t, y, self.friction_force(t, y).0)
    }

    /// Input and dissipated power of the table part (no cutting) when the slideway
    /// friction force is `ff` \[N\].
    #[must_use]
    pub fn power_with_friction(&self, t: f64, y: &[f64], ff: f64) -> PowerBalance {
        let (x1, v1, v2) = (y[0], y[1], y[3]);
        let dv0 = self.v0 - v1;
        PowerBalance {
            input: (self.k1 * (self.carriage(t) - x1) + self.c1 * dv0) * self.v0,
            damper_c1: self.c1 * dv0 * dv0,
            damper_c2: self.c2 * (v1 - v2).powi(2),
            damper_c4: 0.0,
            friction: ff * v1,
            cutting: 0.0,
        }
    }
}

/// Phase I as an [`OdeProblem`]: `y = (x1, v1, x2, v2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase1 {
    /// Table and workpiece (public: the hybrid layer sets `table.friction`).
    pub table: Table,
}

impl Phase1 {
    /// State names in order.
    pub const STATE_NAMES: [&'static str; 4] = ["x1", "v1", "x2", "v2"];

    /// Builds phase I from validated parameters.
    ///
    /// # Errors
    /// Whatever [`GrinderParams::validate`] refuses.
    pub fn new(p: &GrinderParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self { table: Table::from_params(p) })
    }

    /// Energy of the system \[J\].
    #[must_use]
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        self.table.energy(t, y)
    }

    /// Terms of the energy balance \[W\].
    #[must_use]
    pub fn power(&self, t: f64, y: &[f64]) -> PowerBalance {
        self.table.power(t, y)
    }
}

impl OdeProblem for Phase1 {
    fn dim(&self) -> usize {
        4
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.table.rhs(t, y, 0.0, dy);
    }

    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.table.jacobian(t, y, jac);
        true
    }

    fn time_derivative(&self, t: f64, y: &[f64], out: &mut [f64]) -> bool {
        self.table.time_derivative(t, y, out);
        true
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grinder::params::FrictionKind;
    use stickslip_solvers::{integrate_to, registry, Options, Stepper};

    /// Central finite-difference check of an analytic Jacobian and time derivative,
    /// column by column with increments scaled to each component (`scale`), errors
    /// relative to the largest entry of each row; `∂f/∂t` with a step `1e-7 t_scale`,
    /// `t_scale` being the time over which `f` changes its character (0: skip).
    pub(crate) fn check_jacobian<P: OdeProblem>(p: &P, t: f64, y: &[f64], scale: &[f64], t_scale: f64, rel: f64) {
        let n = p.dim();
        let mut jac = DenseMatrix::zeros(n, n);
        assert!(p.jacobian(t, y, &mut jac));
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        let mut fd = DenseMatrix::zeros(n, n);
        for j in 0..n {
            let h = 1e-6 * scale[j];
            yp.copy_from_slice(y);
            ym.copy_from_slice(y);
            yp[j] += h;
            ym[j] -= h;
            p.rhs(t, &yp, &mut fp);
            p.rhs(t, &ym, &mut fm);
            for i in 0..n {
                fd[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        for i in 0..n {
            // Row scale: the largest |J_ij| * scale_j, so that entries are compared
            // by their effect on f_i.
            let row = (0..n).map(|j| (jac[(i, j)] * scale[j]).abs()).fold(0.0, f64::max);
            for j in 0..n {
                let err = ((jac[(i, j)] - fd[(i, j)]) * scale[j]).abs();
                assert!(
                    err <= rel * row.max(1e-300),
                    "J[{i},{j}] = {} vs fd {} (row scale {row})",
                    jac[(i, j)],
                    fd[(i, j)]
                );
            }
        }
        let mut dt = vec![0.0; n];
        if t_scale > 0.0 && p.time_derivative(t, y, &mut dt) {
            let ht = 1e-7 * t_scale;
            p.rhs(t + ht, y, &mut fp);
            p.rhs(t - ht, y, &mut fm);
            for i in 0..n {
                let fdt = (fp[i] - fm[i]) / (2.0 * ht);
                let row = (0..n).map(|j| (jac[(i, j)] * scale[j]).abs()).fold(dt[i].abs(), f64::max);
                assert!((fdt - dt[i]).abs() <= rel * row.max(1e-300), "df/dt[{i}] = {} vs fd {fdt}", dt[i]);
            }
        }
    }

    fn problem(friction: FrictionKind) -> Phase1 {
        Phase1::new(&GrinderParams { friction, ..GrinderParams::default() }).unwrap()
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let y = [1.3e-5, 8.0e-4, 1.29e-5, 7.7e-4];
        let scale = [1e-5, 1e-3, 1e-5, 1e-3];
        for f in [FrictionKind::Paper, FrictionKind::Falling, FrictionKind::Coulomb, FrictionKind::Stribeck] {
            let mut p = problem(f);
            check_jacobian(&p, 0.037, &y, &scale, 1.0, 1e-5);
            // near rest, inside the regularisation
            check_jacobian(&p, 0.01, &[2e-7, 4e-7, 1.9e-7, -3e-7], &[1e-7, 1e-6, 1e-7, 1e-6], 1.0, 1e-5);
            p.table.friction = TableFriction::Fixed(1000.0);
            check_jacobian(&p, 0.037, &y, &scale, 1.0, 1e-5);
            p.table.friction = TableFriction::Stuck;
            check_jacobian(&p, 0.037, &y, &scale, 1.0, 1e-5);
            // on the flat part and below it (the drive force at y is about 1e3 N)
            for floor in [500.0, 5000.0] {
                p.table.friction = TableFriction::Plateau { sign: 1.0, floor };
                check_jacobian(&p, 0.037, &y, &scale, 1.0, 1e-5);
            }
            for s in [1.0, -1.0] {
                p.table.friction = TableFriction::Slip(s);
                check_jacobian(&p, 0.037, &[y[0], s * y[1], y[2], s * y[3]], &scale, 1.0, 1e-5);
                // just past the zero crossing, on the continued branch
                check_jacobian(&p, 0.037, &[y[0], -s * 2e-5, y[2], 0.0], &scale, 1.0, 1e-5);
            }
        }
    }

    #[test]
    fn energy_balance_holds_pointwise() {
        let p = problem(FrictionKind::Paper);
        let (t, y) = (0.037, [1.3e-5, 8.0e-4, 1.29e-5, 7.7e-4]);
        let mut dy = [0.0; 4];
        p.rhs(t, &y, &mut dy);
        // dE/dt = grad E . f + dE/dt|_y, by central differences along the flow
        let h = 1e-9;
        let yp: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a + h * b).collect();
        let ym: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a - h * b).collect();
        let de = (p.energy(t + h, &yp) - p.energy(t - h, &ym)) / (2.0 * h);
        let pb = p.power(t, &y);
        assert!((de - pb.net()).abs() < 1e-6 * pb.input.abs(), "{de} vs {}", pb.net());
    }

    /// Linearisation about steady sliding at v0 (x1 - x2 = 0, the drive spring
    /// carrying the friction force): the oscillatory mode of the table changes
    /// stability at the F0 of `stability_threshold_f0`. Checked with the Hurwitz
    /// conditions on the characteristic polynomial of the 4x4 Jacobian.
    #[test]
    fn linear_stability_threshold() {
        let base = GrinderParams::default();
        let f_crit = base.stability_threshold_f0();
        assert!((f_crit - 967.0).abs() < 1.0, "{f_crit}");
        let stable = |f0: f64| {
            let p = Phase1::new(&GrinderParams { f0, ..base.clone() }).unwrap();
            let y = [0.0, base.v0, 0.0, base.v0];
            let mut j = DenseMatrix::zeros(4, 4);
            p.jacobian(0.0, &y, &mut j);
            let c = char_poly4(&j);
            // s^4 + a1 s^3 + a2 s^2 + a3 s + a4: Hurwitz for degree 4
            let [a1, a2, a3, a4] = c;
            a1 > 0.0 && a3 > 0.0 && a4 > 0.0 && a1 * a2 * a3 > a3 * a3 + a1 * a1 * a4
        };
        assert!(stable(0.99 * f_crit));
        assert!(!stable(1.01 * f_crit));
        // The chuck (m2, k2, c2) shifts the threshold by well under 1 %; bisect it.
        let (mut lo, mut hi) = (0.9 * f_crit, 1.1 * f_crit);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((lo - f_crit).abs() < 2e-3 * f_crit, "4-dof threshold {lo} vs formula {f_crit}");
        eprintln!("linear threshold: formula {f_crit} N, 4-dof Hurwitz {lo} N");
    }

    /// Characteristic polynomial coefficients of a 4x4 matrix (Faddeev–LeVerrier).
    fn char_poly4(a: &DenseMatrix) -> [f64; 4] {
        let n = 4;
        let mut m = DenseMatrix::identity(n);
        let mut c = [0.0; 4];
        for k in 1..=n {
            // am = A M
            let mut am = DenseMatrix::zeros(n, n);
            for i in 0..n {
                for j in 0..n {
                    am[(i, j)] = (0..n).map(|l| a[(i, l)] * m[(l, j)]).sum();
                }
            }
            let tr: f64 = (0..n).map(|i| am[(i, i)]).sum();
            let ck = -tr / k as f64;
            c[k - 1] = ck;
            m = am;
            for i in 0..n {
                m[(i, i)] += ck;
            }
        }
        c
    }

    /// Upward crossings of `level` by v1 on a dense sampling of the run.
    pub(crate) fn up_crossings<P: OdeProblem + 'static>(
        p: P,
        y0: &[f64],
        t_end: f64,
        level: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut s = registry::build("ros3p", p, 0.0, y0, Options::new(1e-6, 1e-9)).unwrap();
        let (mut times, mut vmax) = (Vec::new(), Vec::new());
        let mut y = vec![0.0; y0.len()];
        let mut prev = (0.0, y0[1]);
        let mut peak = f64::NEG_INFINITY;
        s.set_stop_time(Some(t_end));
        while s.t() < t_end {
            s.step().unwrap();
            let (a, b) = (s.t_prev(), s.t());
            for k in 1..=8 {
                let t = a + (b - a) * k as f64 / 8.0;
                s.interpolate(t, &mut y).unwrap();
                peak = peak.max(y[1]);
                if prev.1 < level && y[1] >= level {
                    let tc = prev.0 + (t - prev.0) * (level - prev.1) / (y[1] - prev.1);
                    times.push(tc);
                    vmax.push(peak);
                    peak = f64::NEG_INFINITY;
                }
                prev = (t, y[1]);
            }
        }
        (times, vmax)
    }

    #[test]
    fn stick_slip_appears_above_the_threshold_and_not_below() {
        // F0 = 1200 N (default, above 967 N): a stick–slip limit cycle with a stable
        // period. Crossings of v1 = 2 v0 upwards mark the slips.
        let p = problem(FrictionKind::Paper);
        let (times, _) = up_crossings(p, &[0.0; 4], 1.0, 2e-3);
        assert!(times.len() >= 10, "{times:?}");
        let periods: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let last = periods[periods.len() - 1];
        let prev = periods[periods.len() - 2];
        assert!((last - prev).abs() < 1e-3 * last, "{periods:?}");
        eprintln!("phase I period at F0 = 1200 N: {last} s; first slip at {} s", times[0]);
        // F0 = 900 N (below the threshold): the table settles to steady sliding,
        // v1 stays within a small band around v0 at the end.
        let p = Phase1::new(&GrinderParams { f0: 900.0, ..GrinderParams::default() }).unwrap();
        let mut s = registry::build("ros3p", p, 0.0, &[0.0; 4], Options::new(1e-6, 1e-9)).unwrap();
        integrate_to(&mut *s, 1.0).unwrap();
        assert!((s.y()[1] - 1e-3).abs() < 1e-5, "v1 = {}", s.y()[1]);
    }
}
