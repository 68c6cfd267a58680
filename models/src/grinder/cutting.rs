//! The tangential cutting force of creep-feed grinding (eq. 3 of the paper) and
//! the ramp (eq. 5) that switches it on.
//!
//! Eq. 3, `F_st = 0.3 b_s K C^gamma (a v / (1000 v_s))^(2 eps - 1) (a D)^(1 - eps)`,
//! is evaluated in the paper's units (mm, mm/s, m/s for `v_s`), see
//! [`CuttingConstants`]. With the paper's constants it is `K_c v^p` with
//! `p = 2 eps - 1 = 0.6` and `K_c = 1146.7 N / (mm/s)^0.6`: about 1146 N at 1 mm/s.
//!
//! **Treatment of `v -> 0` and of negative relative speed.** The power law has an
//! infinite slope at `v = 0` (it is not Lipschitz) and is undefined for `v < 0`.
//! [`CuttingLaw`] therefore
//! - extends the law as an odd function, `F(-v) = -F(v)`: the cutting element
//!   resists motion of the workpiece relative to the wheel in either direction
//!   (DESIGN 4.1: the force "opposes motion relative to the wheel"), and the law
//!   stays strictly increasing, which keeps the DAE of phase II index 1;
//! - replaces the power law for `|v| < v_eps` by the odd quintic
//!   `F_eps (a s + b s^3 + c s^5)`, `s = v / v_eps`, `F_eps = F(v_eps)`, whose value,
//!   slope and curvature match the power law at `v_eps` (so the law is C²) with
//!   `c = (p-1)(p-3)/8`, `b = (p-1)(5-p)/4`, `a = 1 - b - c` (for p = 0.6:
//!   1.32, -0.44, 0.12). Its slope is decreasing on `[0, v_eps]`, from
//!   `a F_eps / v_eps` at rest to `p F_eps / v_eps`, so the law is strictly
//!   increasing with a finite slope everywhere. The default `v_eps = 1e-6 m/s`
//!   (0.1 % of the feed) changes the force only below 18 N.
//!
//! The inverse of the (unregularised) power law, `v = (F / K_c)^(1/p)` (exponent
//! 5/3), is smooth (C¹ with zero slope at `F = 0`), which is what an inverse-law
//! formulation of the work point would use; [`CuttingLaw::inverse`] provides it.
//!
//! The ramp `2 atan(t - t1) / pi` (t in seconds) multiplies the force for `t >= t1`
//! only; before `t1` the factor is zero (DESIGN 4.1 correction). With `ramp=hold`
//! the factor is a constant level from `t1` on instead: the grinding then has a
//! steady state and periodic orbits, which the growing ramp of eq. 5 does not
//! allow (`docs/results.md` §2 uses this for the phase-II critical velocity).

use crate::grinder::params::CuttingConstants;

/// Eq. 3 of the paper literally: the force \[N\] at in-feed speed `v_mm` \[mm/s\],
/// `v_mm >= 0`, with the constants in the paper's units.
#[must_use]
pub fn paper_force_mm(v_mm: f64, c: &CuttingConstants) -> f64 {
    0.3 * c.bs
        * c.k
        * c.c.powf(c.gamma)
        * (c.a * v_mm / (1000.0 * c.vs)).powf(2.0 * c.eps - 1.0)
        * (c.a * c.d).powf(1.0 - c.eps)
}

/// The cutting law `F(v)` in SI (v in m/s, F in N), odd and regularised near zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuttingLaw {
    /// `K_c` \[N / (mm/s)^p\]: the force at 1 mm/s.
    pub kc: f64,
    /// Exponent `p = 2 eps - 1`.
    pub p: f64,
    /// Regularisation speed \[m/s\].
    pub v_eps: f64,
    /// `F(v_eps)` \[N\].
    f_eps: f64,
    /// Quintic coefficients (a, b, c) of the branch below `v_eps`.
    quintic: [f64; 3],
}

impl CuttingLaw {
    /// The law of eq. 3 with constants `c` (paper units) and regularisation speed `c.v_eps`.
    #[must_use]
    pub fn new(c: &CuttingConstants) -> Self {
        let p = 2.0 * c.eps - 1.0;
        let kc = paper_force_mm(1.0, c);
        let qc = (p - 1.0) * (p - 3.0) / 8.0;
        let qb = (p - 1.0) * (5.0 - p) / 4.0;
        let qa = 1.0 - qb - qc;
        let f_eps = kc * (c.v_eps * 1e3).powf(p);
        Self { kc, p, v_eps: c.v_eps, f_eps, quintic: [qa, qb, qc] }
    }

    /// `(F(v), dF/dv)` \[N, N s/m\] at relative speed `v` \[m/s\].
    #[must_use]
    pub fn force_and_dv(&self, v: f64) -> (f64, f64) {
        let av = v.abs();
        if av >= self.v_eps {
            let f = self.kc * (av * 1e3).powf(self.p);
            (f.copysign(v), self.p * f / av)
        } else {
            let [a, b, c] = self.quintic;
            let s = v / self.v_eps;
            let s2 = s * s;
            let q = s * (a + s2 * (b + s2 * c));
            let dq = a + s2 * (3.0 * b + s2 * 5.0 * c);
            (self.f_eps * q, self.f_eps / self.v_eps * dq)
        }
    }

    /// `F(v)` \[N\].
    #[must_use]
    pub fn force(&self, v: f64) -> f64 {
        self.force_and_dv(v).0
    }

    /// `dF/dv` \[N s/m\].
    #[must_use]
    pub fn force_dv(&self, v: f64) -> f64 {
        self.force_and_dv(v).1
    }

    /// The relative speed \[m/s\] at which the unregularised power law gives the force
    /// `f` \[N\]: `sign(f) (|f| / K_c)^(1/p)` mm/s. Smooth (exponent 5/3 for p = 0.6).
    #[must_use]
    pub fn inverse(&self, f: f64) -> f64 {
        ((f.abs() / self.kc).powf(1.0 / self.p) * 1e-3).copysign(f)
    }

    /// `d inverse / d f` \[m/(N s)\]; zero at `f = 0`.
    #[must_use]
    pub fn inverse_df(&self, f: f64) -> f64 {
        (f.abs() / self.kc).powf(1.0 / self.p - 1.0) / (self.p * self.kc) * 1e-3
    }
}

/// The ramp of eq. 5 that switches the cutting force on at `t1`, or a level held
/// from `t1` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// Start of cutting \[s\].
    pub t1: f64,
    /// `Some(r)`: the factor is `r` from `t1` on (`ramp=hold`); `None`: eq. 5.
    pub hold: Option<f64>,
}

impl Ramp {
    /// The ramp of `p` (`ramp` and `ramp_level`).
    #[must_use]
    pub fn of(p: &crate::grinder::params::GrinderParams) -> Self {
        use crate::grinder::params::RampShape;
        let hold = match p.ramp {
            RampShape::Atan => None,
            RampShape::Hold => Some(p.ramp_level),
        };
        Self { t1: p.t1, hold }
    }

    /// `2 atan(t - t1) / pi` (or the held level) for `t >= t1`, zero before.
    #[must_use]
    pub fn value(&self, t: f64) -> f64 {
        if t < self.t1 {
            0.0
        } else {
            self.hold.unwrap_or_else(|| std::f64::consts::FRAC_2_PI * (t - self.t1).atan())
        }
    }

    /// `d/dt` of [`value`](Ramp::value) (the right derivative at `t1`).
    #[must_use]
    pub fn dt(&self, t: f64) -> f64 {
        if t < self.t1 || self.hold.is_some() {
            0.0
        } else {
            let s = t - self.t1;
            std::f64::consts::FRAC_2_PI / (1.0 + s * s)
        }
    }

    /// Whether cutting acts at `t` (`t >= t1`).
    #[must_use]
    pub fn active(&self, t: f64) -> bool {
        t >= self.t1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> CuttingLaw {
        CuttingLaw::new(&CuttingConstants::default())
    }

    #[test]
    fn force_at_one_mm_per_second_from_the_formula() {
        let c = CuttingConstants::default();
        // 0.3 * 20 * 7 * 8000 * (0.5 / 30000)^0.6 * 100^0.2
        let by_hand = 336_000.0 * (0.5f64 / 30_000.0).powf(0.6) * 100f64.powf(0.2);
        let f = paper_force_mm(1.0, &c);
        assert!((f - by_hand).abs() < 1e-9 * by_hand);
        assert!((f - 1146.0).abs() < 1.0, "{f}");
        assert!((law().force(1e-3) - f).abs() < 1e-9 * f);
    }

    #[test]
    fn grows_as_v_to_the_0_6() {
        let l = law();
        let r = l.force(4e-3) / l.force(1e-3);
        assert!((r - 4f64.powf(0.6)).abs() < 1e-12);
        // slope at 1 mm/s: 0.6 * 1146 N per mm/s ~ 6.9e5 N s/m
        assert!((l.force_dv(1e-3) - 0.6 * l.force(1e-3) / 1e-3).abs() < 1e-6);
    }

    #[test]
    fn odd_monotone_and_c2_at_v_eps() {
        let l = law();
        let ve = l.v_eps;
        assert_eq!(l.force(0.0), 0.0);
        for &v in &[1e-8, 5e-7, 1e-6, 2e-6, 1e-3] {
            assert_eq!(l.force(-v), -l.force(v));
            assert_eq!(l.force_dv(-v), l.force_dv(v));
        }
        let mut prev = l.force(-3.0 * ve);
        for i in -2999..3000 {
            let f = l.force(i as f64 * 1e-3 * ve);
            assert!(f > prev);
            prev = f;
        }
        // value, slope and curvature continuous at v_eps
        let (below, above) = (ve * (1.0 - 1e-12), ve * (1.0 + 1e-12));
        assert!((l.force(below) - l.force(above)).abs() < 1e-9);
        assert!((l.force_dv(below) - l.force_dv(above)).abs() < 1e-6 * l.force_dv(ve));
        let h = 1e-4 * ve;
        let curv = |v: f64| (l.force_dv(v + h) - l.force_dv(v - h)) / (2.0 * h);
        let (cb, ca) = (curv(ve - 2.0 * h), curv(ve + 2.0 * h));
        assert!((cb - ca).abs() < 1e-2 * ca.abs(), "{cb} {ca}");
        // finite slope at rest
        assert!((l.force_dv(0.0) - 1.32 * l.force(ve) / ve).abs() < 1e-6 * l.force_dv(0.0));
    }

    #[test]
    fn derivative_matches_finite_differences() {
        let l = law();
        for &v in &[-2e-3f64, -1e-6, -3e-7, 0.0, 4e-7, 9e-7, 1.5e-6, 1e-4, 1e-3, 1e-2] {
            let h = 1e-7 * (v.abs() + 1e-6);
            let fd = (l.force(v + h) - l.force(v - h)) / (2.0 * h);
            assert!((fd - l.force_dv(v)).abs() < 1e-6 * l.force_dv(v), "{v}");
        }
    }

    #[test]
    fn inverse_inverts_the_power_law() {
        let l = law();
        for &v in &[-3e-3, -1e-5, 1e-5, 1e-3, 2e-3] {
            let f = l.force(v);
            assert!((l.inverse(f) - v).abs() < 1e-12 * v.abs());
            let h = 1e-6 * f.abs();
            let fd = (l.inverse(f + h) - l.inverse(f - h)) / (2.0 * h);
            assert!((fd - l.inverse_df(f)).abs() < 1e-6 * l.inverse_df(f));
        }
        assert_eq!(l.inverse(0.0), 0.0);
        assert_eq!(l.inverse_df(0.0), 0.0);
    }

    #[test]
    fn ramp_is_zero_before_t1() {
        let r = Ramp { t1: 0.2, hold: None };
        assert_eq!(r.value(0.0), 0.0);
        assert_eq!(r.value(0.199_999), 0.0);
        assert_eq!(r.dt(0.1), 0.0);
        assert!(!r.active(0.1));
        assert_eq!(r.value(0.2), 0.0);
        assert!(r.active(0.2));
        assert!((r.dt(0.2) - 2.0 / std::f64::consts::PI).abs() < 1e-15);
        assert!((r.value(1.2) - 0.5).abs() < 1e-15);
        let h = 1e-6;
        assert!(((r.value(0.7 + h) - r.value(0.7 - h)) / (2.0 * h) - r.dt(0.7)).abs() < 1e-8);
        assert!(r.value(1e6) < 1.0);
    }

    #[test]
    fn held_ramp_is_constant_from_t1() {
        let r = Ramp { t1: 0.2, hold: Some(0.063) };
        assert_eq!(r.value(0.1), 0.0);
        assert_eq!(r.value(0.2), 0.063);
        assert_eq!(r.value(7.0), 0.063);
        assert_eq!(r.dt(0.3), 0.0);
        assert!(r.active(0.2) && !r.active(0.19));
    }
}
