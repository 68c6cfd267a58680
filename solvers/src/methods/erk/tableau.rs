//! Explicit Runge–Kutta tableaus as data: Butcher coefficients, the error row and
//! a polynomial continuous extension `y(t0 + θh) = y0 + h Σ_i b_i(θ) k_i` with
//! `b_i(θ) = Σ_r B_ri θ^(r+1)`.

/// One explicit Runge–Kutta method with embedded error estimate and dense output.
#[derive(Debug)]
pub struct ErkTableau {
    /// Registered name.
    pub name: &'static str,
    /// Where the coefficients come from.
    pub reference: &'static str,
    /// Classical order.
    pub order: usize,
    /// Order of the embedded method.
    pub embedded_order: usize,
    /// Order of the dense output.
    pub dense_order: usize,
    /// Strictly lower Butcher matrix, row `i` holding `j < i`.
    pub a: &'static [&'static [f64]],
    /// Weights `b`.
    pub b: &'static [f64],
    /// Error weights `e = b - b̂`.
    pub e: &'static [f64],
    /// Nodes `c`.
    pub c: &'static [f64],
    /// First same as last: the last stage is `f(t1, y1)` and is reused as the next first stage.
    pub fsal: bool,
    /// Dense-output polynomial rows `B_r` (coefficient of `θ^(r+1)`).
    pub dense: &'static [&'static [f64]],
    /// Length of the stability interval on the negative real axis: `|R(x)| ≤ 1` for
    /// `x ∈ [-stability_boundary, 0]`, with `R` the stability polynomial (checked
    /// against `R` in the tests).
    pub stability_boundary: f64,
    /// Stiffness test threshold: a step whose estimated `h|λ|` exceeds it counts as
    /// held at the stability boundary. Just inside [`Self::stability_boundary`], as
    /// Hairer's 3.25 for DOPRI5 (boundary 3.3066), so that steps hovering at the
    /// boundary register.
    pub stiffness_threshold: f64,
}

impl ErkTableau {
    /// Number of stages.
    #[must_use]
    pub fn stages(&self) -> usize {
        self.b.len()
    }

    /// The stage before the last when both are evaluated at `t + h` and the last one
    /// at `y1` (FSAL with a repeated node 1, as DOPRI5 and Tsit5): the pair whose
    /// difference estimates `h|λ|` for the stiffness test at no extra RHS call.
    #[must_use]
    pub fn stiffness_stage(&self) -> Option<usize> {
        let s = self.stages();
        (self.fsal && s >= 2 && self.c[s - 2] == 1.0 && self.c[s - 1] == 1.0).then_some(s - 2)
    }

    /// `b_i(θ)` for every stage.
    pub fn dense_weights(&self, theta: f64, out: &mut [f64]) {
        for i in 0..self.stages() {
            let mut p = 0.0;
            for row in self.dense.iter().rev() {
                p = (p + row[i]) * theta;
            }
            out[i] = p;
        }
    }
}

impl ErkTableau {
    /// The method as a Rosenbrock method with `Γ = 0`, whose B-series conditions are
    /// then exactly the Runge–Kutta order conditions (used by the order-condition tests).
    #[must_use]
    pub fn as_classical(&self) -> crate::methods::rosenbrock::tableau::ClassicalRosenbrock {
        let s = self.stages();
        let alpha = (0..s).map(|i| (0..s).map(|j| if j < i { self.a[i][j] } else { 0.0 }).collect()).collect();
        let b_hat = self.b.iter().zip(self.e).map(|(b, e)| b - e).collect();
        crate::methods::rosenbrock::tableau::ClassicalRosenbrock {
            alpha,
            gamma: vec![vec![0.0; s]; s],
            b: self.b.to_vec(),
            b_hat,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dopri5::DOPRI5;
    use super::*;
    use crate::methods::rosenbrock::order_conditions::{max_order_satisfied, residuals};

    /// Every registered explicit tableau (the family's table).
    fn all() -> impl Iterator<Item = &'static ErkTableau> {
        super::super::TABLEAUS.iter().map(|&(tab, _)| tab)
    }

    #[test]
    fn classical_and_embedded_orders_are_exact() {
        // Rooted-tree conditions up to order 6: the published orders must hold to
        // rounding and the next order must fail.
        for tab in all() {
            let c = tab.as_classical();
            assert_eq!(max_order_satisfied(&c.b, &c, 1e-12), tab.order, "{}", tab.name);
            assert_eq!(max_order_satisfied(&c.b_hat, &c, 1e-12), tab.embedded_order, "{} embedded", tab.name);
        }
    }

    #[test]
    fn dense_output_has_its_order_and_interpolates() {
        for tab in all() {
            let c = tab.as_classical();
            let mut w = vec![0.0; tab.stages()];
            for theta in [0.2, 0.5, 0.7] {
                tab.dense_weights(theta, &mut w);
                let res = residuals(&w, &c, tab.dense_order, theta);
                let worst = res.iter().map(|r| r.residual.abs()).fold(0.0, f64::max);
                assert!(worst < 1e-12, "{} at θ = {theta}: defect {worst:e}", tab.name);
            }
            tab.dense_weights(1.0, &mut w);
            for (wi, bi) in w.iter().zip(tab.b) {
                assert!((wi - bi).abs() < 1e-12, "{}: b(1) != b", tab.name);
            }
            tab.dense_weights(0.0, &mut w);
            assert!(w.iter().all(|&v| v == 0.0));
        }
    }

    /// Coefficients `r_k = bᵀ A^(k-1) 1` of the stability polynomial `R(z) = Σ r_k z^k`.
    fn stability_polynomial(tab: &ErkTableau) -> Vec<f64> {
        let s = tab.stages();
        let mut v = vec![1.0; s];
        let mut coeffs = vec![1.0];
        for _ in 0..s {
            coeffs.push(tab.b.iter().zip(&v).map(|(b, x)| b * x).sum());
            v = (0..s).map(|i| tab.a[i].iter().zip(&v).map(|(a, x)| a * x).sum()).collect();
        }
        coeffs
    }

    #[test]
    fn stability_boundary_is_the_end_of_the_real_stability_interval() {
        // The boundary is where |R(x)| first exceeds 1 on the negative real axis,
        // R from the tableau (computed independently with mpmath at 30 digits:
        // DOPRI5 3.306567892634946, Tsit5 3.506846993804948; Hairer, Norsett &
        // Wanner I, IV.2 quote 3.3 for DOPRI5).
        for tab in all() {
            let r = stability_polynomial(tab);
            let rz = |x: f64| r.iter().rev().fold(0.0, |acc, c| acc * x + c);
            let b = tab.stability_boundary;
            let inside = (0..=1000).all(|i| rz(-b * f64::from(i) / 1000.0).abs() <= 1.0 + 1e-12);
            assert!(inside, "{}: |R| > 1 inside [-{b}, 0]", tab.name);
            assert!((rz(-b).abs() - 1.0).abs() < 1e-12, "{}: |R(-b)| = {}", tab.name, rz(-b).abs());
            assert!(rz(-b * (1.0 + 1e-6)).abs() > 1.0, "{}: stable beyond the boundary", tab.name);
            // The threshold sits just inside, as Hairer's 3.25 for DOPRI5 does (98.3 %).
            let ratio = tab.stiffness_threshold / b;
            assert!((0.97..1.0).contains(&ratio), "{}: threshold at {ratio} of the boundary", tab.name);
            assert!(tab.stiffness_stage().is_some(), "{}: no stage pair for the stiffness test", tab.name);
        }
        assert_eq!(DOPRI5.stiffness_threshold, 3.25, "Hairer's DOPRI5 value");
    }

    #[test]
    fn nodes_are_row_sums_and_fsal_rows_equal_the_weights() {
        for tab in all() {
            for i in 0..tab.stages() {
                let sum: f64 = tab.a[i].iter().sum();
                assert!((sum - tab.c[i]).abs() < 1e-14, "{} row {i}", tab.name);
            }
            if tab.fsal {
                let last = tab.a[tab.stages() - 1];
                assert!(last.iter().zip(tab.b).all(|(a, b)| (a - b).abs() < 1e-15), "{}", tab.name);
                assert_eq!(tab.b[tab.stages() - 1], 0.0);
                assert_eq!(tab.c[tab.stages() - 1], 1.0);
            }
        }
    }
}
