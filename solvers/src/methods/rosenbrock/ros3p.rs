//! ROS3P: Lang & Verwer, "ROS3P — an accurate third-order Rosenbrock solver designed
//! for parabolic problems", BIT 41 (2001) 731–738. Three stages, order 3, A-stable with
//! R(∞) = 1 - √3 ≈ -0.73 (γ = 1/2 + √3/6; not L-stable, although it is sometimes listed
//! so), order 3 also for index-1 DAEs. The solution `y1` is the published one; the error
//! estimate is not (below).
//!
//! # Why the published embedded formula is blind on linear problems
//! In classical form (`k_i = h f(y0 + Σ α_ij k_j) + h J Σ γ_ij k_j`, `B = α + Γ`) the
//! three stages have `B e = (γ, γ, 1/2 - √3/3)` and `(B^k e)_1 = (B^k e)_2 = γ^k` for all
//! `k` (`β_21 = α_21 + γ_21 = 0`: on `f = J y` the second stage repeats the first), so
//! `e, Be, B²e` span only a plane. Every formula `b̂` of order 2 (`b̂ᵀe = 1`,
//! `b̂ᵀBe = 1/2`) then has `b̂ᵀB^k e = bᵀB^k e` for every `k`, and its stability function
//! `R̂(z) = 1 + z b̂ᵀ(I - zB)⁻¹e` equals the main one's: no order-2 combination of these
//! three stages can see the error on a linear problem (not only Lang & Verwer's
//! `b̂ = (1/3, 1/3, 1/3)`). The estimate needs a fourth stage.
//!
//! # The fourth stage and the estimate
//! Stage 4 is evaluated at `(t + h, y1)` (`α_4j = b_j`, transformed `a_4j = m_j`), with
//! `Γ` row `(γ_41, γ_42, γ_43, γ)`, and does not enter `y1` (`m_4 = 0`); it reuses the
//! step's LU, costing one RHS call and one solve. The estimate is
//! `err = Σ_{j≤3} e_j u_j + e_4 u_4`, the published `e = m - m̂` plus a multiple of `u_4`.
//! With `d = b - b̂ = eᵀΓ` (classical):
//! - order 2 of `b̂` needs `dᵀe = 0` and `dᵀBe = 0`. The published part satisfies both,
//!   so `u_4`'s row must: `γ_41 + γ_42 + γ_43 + γ = 0` (so `γ_4 = Σ_j γ_4j = 0`: no
//!   `∂f/∂t` term, and `(Be)_4 = 1`), and `Σ_{j≤3} γ_4j (Be)_j + γ = 0`. Subtracting γ
//!   times the first from the second, `γ_43 = γ(γ - 1)/((Be)_3 - γ) = √3/9`; only
//!   `γ_41 + γ_42 = -γ - √3/9` is fixed. On linear problems `k_1 = k_2`, so the split
//!   does not change `R̂`; it enters the bushy order-3 tree `[••]`, whose defect of `d`
//!   is `-(1/3 + e_4 γ_41)`. `γ_41 = 0` keeps the published value `-1/3` (an estimate
//!   that also sees quadrature-like problems, where only that tree is nonzero), so
//!   `γ_42 = -1/2 - 5√3/18`.
//! - the linear error function `E(z) = R(z) - R̂(z)` is then (exact arithmetic, sympy)
//!   `E(z) = -e_4 (1/6 + √3/9) z³ + O(z⁴)`, nonzero: the tall tree `[[•]]` defect of `d`
//!   is `-e_4 (3 + 2√3)/18`, and `E(∞) = (√3 - 1) e_4`.
//! - `e_4 = -1` gives `R̂(∞) = R(∞) - E(∞) = 0`: the embedded formula is L-stable, and on
//!   a stiff component the estimate is `R(∞) = -0.73` times its size, which is the main
//!   method's actual error there (the exact solution has damped it). So stiff
//!   transients that ROS3P damps slowly are error-controlled instead of ignored. The
//!   estimate `E(z) ≈ 0.359 z³` on non-stiff linear modes. `R̂` is A-stable (checked
//!   on the imaginary axis in the tests) and positive on the negative real axis.
//!
//! In transformed form: `a_4 = m`, `C_4 = (-2√3/3, -2√3/3, -2 + 4√3/3)` (from
//! `C = diag(1/γ) - Γ⁻¹`), `α_4 = 1`, `γ_4 = 0`, `e = (-3 + 5√3/3, -1 + √3/3, 0, -1)`.
//! The order-condition tests check main order 3 and embedded order 2 exactly.
//!
//! # Dense output
//! The paper gives no continuous extension. The dense output here is of order 2:
//! `b(θ) = θ b + θ(1-θ) w` in the classical form, with `w` the minimum-norm solution of
//! `Σ w_i = 0`, `Σ w_i β_i = -1/2` over the first three stages (so that `Σ b_i(θ) = θ`
//! and `Σ b_i(θ) β_i = θ²/2`, with `β_i = Σ_{j≤i} (α_ij + γ_ij)`), transformed by `Γ⁻¹`;
//! stage 4 does not enter. The dense-order tests check these conditions.

use super::tableau::RosenbrockTableau;

/// The ROS3P tableau, with the fourth (error-estimate) stage derived above.
pub static ROS3P: RosenbrockTableau = RosenbrockTableau {
    name: "ros3p",
    reference: "Lang & Verwer, BIT 41 (2001) 731-738; error-estimate stage derived in ros3p.rs",
    order: 3,
    embedded_order: 2,
    dense_order: 2,
    gamma: 7.886751345948129e-01,
    a: &[&[], &[1.267949192431123], &[1.267949192431123, 0.0], &[2.0, 5.773502691896258e-01, 4.226497308103742e-01]],
    c: &[
        &[],
        &[-1.607695154586736],
        &[-3.464101615137755, -1.732050807568877],
        &[-1.1547005383792515, -1.1547005383792515, 3.0940107675850306e-01],
    ],
    alpha: &[0.0, 1.0, 1.0, 1.0],
    gamma_sum: &[7.886751345948129e-01, -2.113248654051871e-01, -1.077350269189626, 0.0],
    m: &[2.0, 5.773502691896258e-01, 4.226497308103742e-01, 0.0],
    // m - m̂: the published m̂ = (2.113248654051871, 1, 0.4226497308103742) on the first
    // three stages, and -u_4 (e_4 = -1).
    e: &[-1.132486540518712e-01, -4.226497308103742e-01, 0.0, -1.0],
    // H = wᵀ Γ⁻¹ with w = (-1/(2√3), -1/(2√3), 1/√3); computed in 40-digit arithmetic
    // from the exact coefficients (γ = 1/2 + √3/6): H_2 = (3 - √3)/2, H_3 = √3 - 1.
    dense: &[&[1.1698729810778068, 0.6339745962155614, 0.7320508075688773, 0.0]],
    stiffly_accurate: false,
    l_stable: false,
};

#[cfg(test)]
mod tests {
    use super::ROS3P;
    use faer::c64;

    /// One step of the transformed scheme on `y' = λ y`, `y0 = 1`, `z = hλ` (exact
    /// Jacobian): `(1/γ - z) u_i = z (1 + Σ a_ij u_j) + Σ C_ij u_j`. Returns
    /// `(R(z), Σ e_i u_i)` for the error weights `e`.
    fn linear_step(z: c64, e: &[f64]) -> (c64, c64) {
        let tab = &ROS3P;
        let mut u = [c64::new(0.0, 0.0); 4];
        for i in 0..tab.stages() {
            let mut arg = c64::new(1.0, 0.0);
            let mut corr = c64::new(0.0, 0.0);
            for j in 0..i {
                arg += u[j] * tab.a[i][j];
                corr += u[j] * tab.c[i][j];
            }
            u[i] = (z * arg + corr) / (c64::new(1.0 / tab.gamma, 0.0) - z);
        }
        let r = (0..4).fold(c64::new(1.0, 0.0), |acc, i| acc + u[i] * tab.m[i]);
        let est = (0..4).fold(c64::new(0.0, 0.0), |acc, i| acc + u[i] * e[i]);
        (r, est)
    }

    #[test]
    fn estimate_no_longer_vanishes_on_linear_problems() {
        let sqrt3 = 3f64.sqrt();
        // The published part of the estimate (e_4 = 0) is identically zero on y' = λy
        // (the blind spot derived in the module doc) ...
        let published = [ROS3P.e[0], ROS3P.e[1], ROS3P.e[2], 0.0];
        for x in [-1e3, -10.0, -1.0, -0.1, 0.5] {
            let (_, est) = linear_step(c64::new(x, 0.0), &published);
            assert!(est.norm() < 1e-13, "published estimate {est} at z = {x}");
        }
        // ... the full one is E(z) = (1/6 + √3/9) z³ + O(z⁴) (series of the exact
        // E(z) = R(z) - R̂(z), sympy) for small z ...
        let c3 = 1.0 / 6.0 + sqrt3 / 9.0;
        for x in [1e-2, -1e-2, 1e-3] {
            let (_, est) = linear_step(c64::new(x, 0.0), ROS3P.e);
            let ratio = est.re / (c3 * x * x * x);
            assert!((ratio - 1.0).abs() < 20.0 * x.abs(), "E({x})/(c3 z³) = {ratio}");
        }
        // ... and tends to E(∞) = R(∞) = 1 - √3, so R̂(∞) = 0.
        let (r, est) = linear_step(c64::new(-1e9, 0.0), ROS3P.e);
        assert!((est.re - (1.0 - sqrt3)).abs() < 1e-7 && (r.re - (1.0 - sqrt3)).abs() < 1e-7, "{r} {est}");
    }

    #[test]
    fn embedded_formula_is_a_stable_and_l_stable() {
        // R̂ = R - E on the imaginary axis (|R̂(iy)| ≤ 1, y from 1e-3 to 1e6: with poles
        // at 1/γ > 0 only, the maximum principle extends this to the left half-plane)
        // and on the negative real axis (0 ≤ R̂ ≤ 1, no sign flip of damped modes).
        for k in -30..=60 {
            let y = 10f64.powf(f64::from(k) / 10.0);
            let (r, est) = linear_step(c64::new(0.0, y), ROS3P.e);
            assert!((r - est).norm() <= 1.0 + 1e-12, "|R̂(i {y})| = {}", (r - est).norm());
            assert!(r.norm() <= 1.0 + 1e-12, "|R(i {y})| = {}", r.norm());
            let (r, est) = linear_step(c64::new(-y, 0.0), ROS3P.e);
            let rh = r.re - est.re;
            assert!((0.0..=1.0).contains(&rh), "R̂({}) = {rh}", -y);
        }
    }
}
