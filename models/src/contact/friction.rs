//! Friction laws as values (DESIGN 4.2; issue 14): plain force functions of the
//! sliding velocity, independent of any machine's parameters, shared by the grinder's
//! slideway, the block on the belt and every block of the Burridge–Knopoff chain.
//! Each law gives its force with its derivative `dF/dv` (for analytic Jacobians) and
//! its static limit; units are the model's (SI for the machines, dimensionless for
//! the chain), except that the `A B` of the paper's laws acts on mm/s.
//!
//! Every law is given by its *sliding curve* `S(v)`, the force magnitude for
//! `v >= 0`; the kinetic force for either direction is the odd extension
//! `sign(v) S(|v|)`, which jumps at `v = 0`. Exact stick/slip (the force inside the
//! static limit while stuck) is the contact's mode logic
//! ([`crate::contact::stick_slip`]), where a slip mode of sign `s` uses the curve
//! continued past zero, [`FrictionLaw::branch`]; a smooth variant (`contact=smooth`)
//! uses [`FrictionLaw::smooth`], a Lipschitz regularisation
//! `tanh(v / v_reg) S(sqrt(v^2 + v_reg^2))` that equals the law to rounding for
//! `|v| >> v_reg` and behaves like a very stiff viscous contact (slope
//! `S(v_reg)/v_reg`) near rest.
//!
//! The paper's law (eq. 4) has memory: while the table accelerates the force
//! follows `F0 / (1 + A B v)` (v in mm/s), while it decelerates it is held at its
//! value at the last velocity maximum. The held branch is mode logic, in
//! [`crate::grinder::hybrid`]; here [`FrictionLaw::Paper`] provides the curve and
//! the static limit `F0` only (and therefore coincides with `Falling` as a smooth
//! law). The hybrid layer imposes the held value through
//! [`TableFriction::Fixed`](crate::grinder::phase1::TableFriction::Fixed).

/// Converts m/s to mm/s (the unit the paper's `A B` coefficients act on).
const MM_PER_M: f64 = 1e3;

/// The falling law `F0 / (1 + A B v)` of eq. 4 for `v >= 0` \[m/s\]; `A B` acts on
/// `v` in mm/s. Returns the force \[N\].
#[must_use]
pub fn falling_ab(v: f64, f0: f64, a: f64, b: f64) -> f64 {
    f0 / (1.0 + a * b * v * MM_PER_M)
}

/// `d/dv` of [`falling_ab`] \[N s/m\].
#[must_use]
pub fn falling_ab_dv(v: f64, f0: f64, a: f64, b: f64) -> f64 {
    let ab = a * b * MM_PER_M;
    let q = 1.0 + ab * v;
    -f0 * ab / (q * q)
}

/// The Stribeck curve `Fc + (Fs - Fc) exp(-(v/vs)^2) + sigma2 v` \[N\] for `v >= 0`.
#[must_use]
pub fn stribeck(v: f64, fc: f64, fs: f64, vs: f64, sigma2: f64) -> f64 {
    let u = v / vs;
    fc + (fs - fc) * (-u * u).exp() + sigma2 * v
}

/// `d/dv` of [`stribeck`] \[N s/m\].
#[must_use]
pub fn stribeck_dv(v: f64, fc: f64, fs: f64, vs: f64, sigma2: f64) -> f64 {
    let u = v / vs;
    -(fs - fc) * 2.0 * u / vs * (-u * u).exp() + sigma2
}

/// A friction law with its constants (SI, except `A B` on mm/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrictionLaw {
    /// Eq. 4 of the paper: curve `F0 / (1 + A B v)`, static limit `F0`; the held
    /// branch is a mode of the hybrid system.
    Paper {
        /// Static force `F0` \[N\].
        f0: f64,
        /// `A` \[-\].
        a: f64,
        /// `B` \[s/mm\].
        b: f64,
    },
    /// Memoryless `F0 / (1 + A B |v|)`, static limit `F0`.
    Falling {
        /// Static force `F0` \[N\].
        f0: f64,
        /// `A` \[-\].
        a: f64,
        /// `B` \[s/mm\].
        b: f64,
    },
    /// Coulomb: static limit `mu_s Fn`, kinetic `mu_k Fn`.
    Coulomb {
        /// Static coefficient.
        mu_s: f64,
        /// Kinetic coefficient.
        mu_k: f64,
        /// Normal force \[N\].
        fn_: f64,
    },
    /// Stribeck: `Fc + (Fs - Fc) exp(-(v/vs)^2) + sigma2 v`, static limit `Fs`.
    Stribeck {
        /// Coulomb level \[N\].
        fc: f64,
        /// Static level \[N\].
        fs: f64,
        /// Stribeck velocity \[m/s\].
        vs: f64,
        /// Viscous coefficient \[N s/m\].
        sigma2: f64,
    },
    /// The velocity-weakening law of Carlson, Langer, Shaw and Tang (Phys. Rev. A 44,
    /// 884, 1991) used with the Burridge–Knopoff chain: static limit `f0`, a drop to
    /// `f0 (1 - sigma)` as soon as the contact slides, then
    /// `S(v) = f0 (1 - sigma) / (1 + 2 alpha v / (1 - sigma))`.
    CarlsonLanger {
        /// Static limit (the unit force of the dimensionless chain).
        f0: f64,
        /// Drop from the static to the kinetic force at rest, `0 <= sigma < 1`.
        sigma: f64,
        /// Velocity-weakening rate `alpha` (the law's argument is `2 alpha v`).
        alpha: f64,
    },
}

impl FrictionLaw {
    /// Coulomb friction given by its forces: static limit `fs`, kinetic force `fk`.
    #[must_use]
    pub fn coulomb(fs: f64, fk: f64) -> Self {
        FrictionLaw::Coulomb { mu_s: fs, mu_k: fk, fn_: 1.0 }
    }

    /// The memoryless falling law `fs / (1 + delta v)` with `delta` per unit velocity
    /// (s/m in SI), written in the paper's form (`A = delta`, `B = 1e-3` s/mm).
    #[must_use]
    pub fn falling(fs: f64, delta: f64) -> Self {
        FrictionLaw::Falling { f0: fs, a: delta, b: 1.0 / MM_PER_M }
    }

    /// The sliding curve `S(v)` \[N\] for `v >= 0` (the force magnitude while sliding).
    #[must_use]
    pub fn sliding(&self, v: f64) -> f64 {
        match *self {
            FrictionLaw::Paper { f0, a, b } | FrictionLaw::Falling { f0, a, b } => falling_ab(v, f0, a, b),
            FrictionLaw::Coulomb { mu_k, fn_, .. } => mu_k * fn_,
            FrictionLaw::Stribeck { fc, fs, vs, sigma2 } => stribeck(v, fc, fs, vs, sigma2),
            FrictionLaw::CarlsonLanger { f0, sigma, alpha } => {
                let k = 1.0 - sigma;
                f0 * k / (1.0 + 2.0 * alpha * v / k)
            }
        }
    }

    /// `dS/dv` \[N s/m\] for `v >= 0`.
    #[must_use]
    pub fn sliding_dv(&self, v: f64) -> f64 {
        match *self {
            FrictionLaw::Paper { f0, a, b } | FrictionLaw::Falling { f0, a, b } => falling_ab_dv(v, f0, a, b),
            FrictionLaw::Coulomb { .. } => 0.0,
            FrictionLaw::Stribeck { fc, fs, vs, sigma2 } => stribeck_dv(v, fc, fs, vs, sigma2),
            FrictionLaw::CarlsonLanger { f0, sigma, alpha } => {
                let q = 1.0 + 2.0 * alpha * v / (1.0 - sigma);
                -2.0 * alpha * f0 / (q * q)
            }
        }
    }

    /// The sliding curve continued to every argument `u`, with its derivative: for
    /// `u >= 0` it is `(S(u), S'(u))`. A slip mode of sign `s` uses `S(s v1)`;
    /// arguments `u < 0` are outside the mode's domain. They occur inside the step in
    /// which the mode ends (its stages and dense output run a little past `v1 = 0`
    /// before the event is located and the state projected onto `v1 = 0`) and, at a
    /// breakaway, when the first steps drift to the wrong side of `v1 = 0`. The
    /// continuation must not create dynamics there. Coulomb is constant and Stribeck
    /// is continued as written (its viscous term makes the slope at 0 positive).
    ///
    /// The `A B` laws and Carlson–Langer are held at their value at rest, `S(0)`
    /// (slope 0). Their own
    /// continuation `F0 / (1 + A B u)` has the slope of the curve at 0, `-F0 A B`: a
    /// negative damping that, at a breakaway (where `v1' = (H - F0)/m1` starts at
    /// 0), amplifies any wrong-side error at the rate `F0 A B / m1 - c1 / m1`. That
    /// is 650/s at the defaults and 1.1e5/s at `F0 = 1e5`, where rodas5p at rtol 1e-6
    /// slipped backwards for the rest of the run with exit 0 (the guard `v1 = 0`
    /// starts at exactly 0 and cannot fire). Held at `F0`, the wrong side has
    /// `v1' = (H - F0 - c1 v1)/m1 > 0` and returns to the physical one. The price is
    /// a kink at `v1 = 0` inside the step that ends a slip; it is located there.
    #[must_use]
    pub fn branch(&self, u: f64) -> (f64, f64) {
        if u >= 0.0 {
            return (self.sliding(u), self.sliding_dv(u));
        }
        match *self {
            FrictionLaw::Paper { f0, .. } | FrictionLaw::Falling { f0, .. } => (f0, 0.0),
            FrictionLaw::Coulomb { mu_k, fn_, .. } => (mu_k * fn_, 0.0),
            FrictionLaw::Stribeck { fc, fs, vs, sigma2 } => {
                (stribeck(u, fc, fs, vs, sigma2), stribeck_dv(u, fc, fs, vs, sigma2))
            }
            FrictionLaw::CarlsonLanger { f0, sigma, .. } => (f0 * (1.0 - sigma), 0.0),
        }
    }

    /// The largest force the contact can hold at rest \[N\] (rest time zero).
    #[must_use]
    pub fn static_limit(&self) -> f64 {
        match *self {
            FrictionLaw::Paper { f0, .. } | FrictionLaw::Falling { f0, .. } => f0,
            FrictionLaw::Coulomb { mu_s, fn_, .. } => mu_s * fn_,
            FrictionLaw::Stribeck { fs, .. } => fs,
            FrictionLaw::CarlsonLanger { f0, .. } => f0,
        }
    }

    /// The kinetic force `sign(v) S(|v|)` \[N\] and its derivative (discontinuous at
    /// `v = 0`, where it returns `(0, 0)`: at rest the force is set by the stick mode).
    #[must_use]
    pub fn kinetic(&self, v: f64) -> (f64, f64) {
        if v == 0.0 {
            return (0.0, 0.0);
        }
        let s = v.signum();
        (s * self.sliding(v.abs()), self.sliding_dv(v.abs()))
    }

    /// The smooth (Lipschitz, C-infinity) regularisation of `contact=smooth`, where
    /// the table always slides: `F(v) = tanh(v / v_reg) S(rho)`, `rho = sqrt(v^2 + v_reg^2)`.
    /// Returns `(F, dF/dv)`. For `|v| >= 20 v_reg` it agrees with the kinetic force to
    /// within `|S'| v_reg^2 / (2|v|)` (rounding level for the defaults); near zero it
    /// is a stiff viscous branch of slope `S(v_reg) / v_reg`, and its maximum is just
    /// below the static limit `S(0)` of the decreasing laws, so the breakaway of the
    /// regularised table happens close to the static limit.
    #[must_use]
    pub fn smooth(&self, v: f64, v_reg: f64) -> (f64, f64) {
        let z = v / v_reg;
        let th = z.tanh();
        let sech2 = 1.0 - th * th;
        let rho = v.hypot(v_reg);
        let s = self.sliding(rho);
        let ds = self.sliding_dv(rho);
        (th * s, sech2 / v_reg * s + th * ds * v / rho)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn laws() -> [FrictionLaw; 5] {
        [
            FrictionLaw::CarlsonLanger { f0: 1000.0, sigma: 0.01, alpha: 2.5e3 },
            FrictionLaw::Paper { f0: 1200.0, a: 0.23, b: 1.033 },
            FrictionLaw::Falling { f0: 1000.0, a: 0.3, b: 2.0 },
            FrictionLaw::Coulomb { mu_s: 0.6, mu_k: 0.4, fn_: 2040.5 },
            FrictionLaw::Stribeck { fc: 800.0, fs: 1200.0, vs: 1.5e-3, sigma2: 1e4 },
        ]
    }

    /// The constructors by force give the laws they name: Coulomb exactly `fs`/`fk`;
    /// falling `fs / (1 + delta v)` (to rounding: it is evaluated in the paper's
    /// mm/s form). Carlson–Langer: `S(0) = f0 (1 - sigma)` and, at `2 alpha v = 1 -
    /// sigma`, half of it (its definition in Carlson et al. 1991).
    #[test]
    fn laws_by_force_and_the_carlson_langer_curve() {
        let c = FrictionLaw::coulomb(2.0, 1.0);
        assert_eq!((c.static_limit(), c.sliding(0.3), c.sliding_dv(0.3)), (2.0, 1.0, 0.0));
        let f = FrictionLaw::falling(2.0, 3.0);
        assert_eq!(f.static_limit(), 2.0);
        assert!((f.sliding(0.05) - 2.0 / 1.15).abs() < 1e-15);
        let cl = FrictionLaw::CarlsonLanger { f0: 1.0, sigma: 0.01, alpha: 2.5 };
        assert_eq!((cl.static_limit(), cl.sliding(0.0), cl.branch(-0.1).0), (1.0, 0.99, 0.99));
        assert!((cl.sliding(0.99 / 5.0) - 0.495).abs() < 1e-15);
    }

    #[test]
    fn paper_curve_values() {
        let law = FrictionLaw::Paper { f0: 1200.0, a: 0.23, b: 1.033 };
        assert_eq!(law.sliding(0.0), 1200.0);
        assert_eq!(law.static_limit(), 1200.0);
        // at 1 mm/s: 1200 / 1.23759
        assert!((law.sliding(1e-3) - 969.62).abs() < 0.01);
        // slope at 1 mm/s: -F0 A B / (1 + A B)^2 = -186.15 N per mm/s
        assert!((law.sliding_dv(1e-3) * 1e-3 + 186.15).abs() < 0.01);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let v_reg = 1e-6;
        for law in laws() {
            for &v in &[0.0f64, 3e-7, 1e-6, -2e-6, 1e-5, 4e-4, 1e-3, -1.3e-3, 5e-3] {
                let h = 1e-5 * (v_reg + v.abs());
                let (_, d) = law.smooth(v, v_reg);
                let fd = (law.smooth(v + h, v_reg).0 - law.smooth(v - h, v_reg).0) / (2.0 * h);
                let scale = d.abs().max(law.static_limit() / 1e-3);
                assert!((d - fd).abs() <= 1e-6 * scale, "{law:?} v={v}: {d} vs {fd}");
                if v >= 0.0 {
                    let h = 1e-6 * (1e-4 + v);
                    let fd = if v == 0.0 {
                        // second-order one-sided difference at the end of the domain
                        (-3.0 * law.sliding(0.0) + 4.0 * law.sliding(h) - law.sliding(2.0 * h)) / (2.0 * h)
                    } else {
                        (law.sliding(v + h) - law.sliding(v - h)) / (2.0 * h)
                    };
                    let d = law.sliding_dv(v);
                    assert!((d - fd).abs() <= 1e-5 * d.abs().max(1e3), "{law:?} v={v}: {d} vs {fd}");
                }
            }
        }
    }

    #[test]
    fn branch_continues_the_curve_past_zero_without_negative_damping() {
        for law in laws() {
            for &u in &[0.0, 1e-4, 2e-3] {
                assert_eq!(law.branch(u), (law.sliding(u), law.sliding_dv(u)));
            }
            // ... continuous at 0 ...
            let (f0, d0) = law.branch(0.0);
            let (fm, _) = law.branch(-1e-9);
            assert!((fm - f0).abs() <= 1e-9 * d0.abs() + 1e-12 * f0.abs(), "{law:?}: {fm} vs {f0}");
            for &u in &[-1e-9, -1e-4, -2e-3, -5e-3, -0.1] {
                let (f, d) = law.branch(u);
                assert!(f.is_finite() && d.is_finite(), "{law:?} u={u}");
                // No slope below 0 that would push a slip mode further to the wrong
                // side (d < 0 is negative damping) ...
                assert!(d >= 0.0, "{law:?} u={u}: slope {d}");
                // The derivative matches the value (finite differences).
                let k = 1e-10;
                let fd = (law.branch(u + k).0 - law.branch(u - k).0) / (2.0 * k);
                assert!((fd - d).abs() <= 1e-5 * d.abs().max(1e3), "{law:?} u={u}: {d} vs {fd}");
            }
        }
    }

    #[test]
    fn smooth_law_is_odd_and_matches_kinetic_away_from_zero() {
        for law in laws() {
            for &v in &[1e-4, 1e-3, 3e-3] {
                let (f, _) = law.smooth(v, 1e-6);
                let (fk, dk) = law.kinetic(v);
                // the documented bound |S'| v_reg^2 / (2 |v|), plus rounding
                let bound = 1.01 * dk.abs() * 1e-12 / (2.0 * v) + 1e-14 * fk.abs();
                assert!((f - fk).abs() <= bound, "{law:?}: {f} vs {fk}");
                assert_eq!(law.smooth(-v, 1e-6).0, -f);
            }
            assert_eq!(law.smooth(0.0, 1e-6).0, 0.0);
            if matches!(law, FrictionLaw::Stribeck { .. }) {
                continue; // its viscous term makes S rise above Fs right after rest
            }
            // Bounded by the static limit for the other laws.
            let max = (0..2000).map(|i| law.smooth(i as f64 * 1e-8, 1e-6).0).fold(0.0, f64::max);
            assert!(max <= law.static_limit() * (1.0 + 1e-12), "{law:?}: {max}");
        }
    }
}
