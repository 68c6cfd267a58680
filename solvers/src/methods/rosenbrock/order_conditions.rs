//! Order conditions of Rosenbrock methods from rooted trees (B-series), for tests.
//!
//! For the classical form `k_i = h f(y0 + Σ_j α_ij k_j) + h J Σ_j γ_ij k_j`,
//! `y1 = y0 + Σ b_i k_i` (Hairer & Wanner, Solving ODEs II, IV.7), the elementary
//! weight of stage `i` for a tree `t` is
//!
//! ```text
//! Φ_i(•) = 1,
//! Φ_i([t1]) = Σ_{j≤i} (α_ij + γ_ij) Φ_j(t1)                 (root with one child),
//! Φ_i([t1, ..., tm]) = Π_l Σ_{j<i} α_ij Φ_j(t_l)            (m ≥ 2 children),
//! ```
//!
//! and the method has order `p` when `Σ b_i Φ_i(t) = 1/γ(t)` (`γ` the tree factorial)
//! for every tree with at most `p` vertices. A dense output with classical weights
//! `b(θ)` has order `q` when `Σ b_i(θ) Φ_i(t) = θ^|t| / γ(t)` for `|t| ≤ q`.
//!
//! [`RosenbrockTableau::classical`] supplies `(α, Γ, b, b̂)`; the dense weights in `u`
//! ([`RosenbrockTableau::dense_weights`]) become classical ones by `b(θ)ᵀ = w(θ)ᵀ Γ`.

use super::tableau::{ClassicalRosenbrock, RosenbrockTableau};
use super::MAX_STAGES;

/// Largest tree order enumerated by the checkers of this module.
pub const MAX_TREE_ORDER: usize = 6;

/// One rooted tree of a [`Forest`]: its children are earlier trees of that forest.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Number of vertices `|t|`.
    pub order: usize,
    /// Indices (into the forest) of the subtrees hanging from the root, non-increasing.
    pub children: Vec<usize>,
    /// Tree factorial `γ(t) = |t| Π γ(children)`.
    pub factorial: f64,
}

/// All rooted trees up to a given order, sorted by order; every child index points
/// to an earlier tree, so per-tree quantities can be computed in one forward pass.
#[derive(Debug, Clone)]
pub struct Forest {
    trees: Vec<Tree>,
}

impl Forest {
    /// Every rooted tree with `1..=max_order` vertices (1, 1, 2, 4, 9, 20, ... of each).
    #[must_use]
    pub fn up_to(max_order: usize) -> Self {
        let mut trees: Vec<Tree> = Vec::new();
        if max_order >= 1 {
            trees.push(Tree { order: 1, children: Vec::new(), factorial: 1.0 });
        }
        for n in 2..=max_order {
            // Children: non-increasing sequences of indices of existing trees (all of
            // order < n) whose orders add up to n - 1; each multiset appears once.
            let mut found = Vec::new();
            let mut current = Vec::new();
            collect_children(&trees, n - 1, trees.len() - 1, &mut current, &mut found);
            for children in found {
                let factorial = n as f64 * children.iter().map(|&c| trees[c].factorial).product::<f64>();
                trees.push(Tree { order: n, children, factorial });
            }
        }
        Self { trees }
    }

    /// The trees, sorted by order.
    #[must_use]
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// Number of trees.
    #[must_use]
    pub fn len(&self) -> usize {
        self.trees.len()
    }

    /// Whether the forest is empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.trees.is_empty()
    }

    /// Bracket notation of tree `idx`: `•`, `[•]`, `[••]`, `[[•]]`, ...
    #[must_use]
    pub fn describe(&self, idx: usize) -> String {
        let t = &self.trees[idx];
        if t.children.is_empty() {
            return "•".to_string();
        }
        let inner: String = t.children.iter().map(|&c| self.describe(c)).collect();
        format!("[{inner}]")
    }

    /// Elementary weights `Φ_i(t)` of every stage `i`, one vector per tree.
    #[must_use]
    pub fn stage_weights(&self, tab: &ClassicalRosenbrock) -> Vec<Vec<f64>> {
        let s = tab.b.len();
        let mut phi: Vec<Vec<f64>> = Vec::with_capacity(self.trees.len());
        for t in &self.trees {
            let w = match t.children.as_slice() {
                [] => vec![1.0; s],
                [only] => {
                    let p = &phi[*only];
                    (0..s).map(|i| (0..=i).map(|j| (tab.alpha[i][j] + tab.gamma[i][j]) * p[j]).sum()).collect()
                }
                many => (0..s)
                    .map(|i| many.iter().map(|&c| (0..i).map(|j| tab.alpha[i][j] * phi[c][j]).sum::<f64>()).product())
                    .collect(),
            };
            phi.push(w);
        }
        phi
    }
}

fn collect_children(
    trees: &[Tree],
    remaining: usize,
    max_idx: usize,
    current: &mut Vec<usize>,
    out: &mut Vec<Vec<usize>>,
) {
    if remaining == 0 {
        out.push(current.clone());
        return;
    }
    for idx in (0..=max_idx).rev() {
        if trees[idx].order <= remaining {
            current.push(idx);
            collect_children(trees, remaining - trees[idx].order, idx, current, out);
            current.pop();
        }
    }
}

/// The defect of one order condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    /// Index of the tree in `Forest::up_to(MAX_TREE_ORDER)`.
    pub tree: usize,
    /// Order of the tree.
    pub order: usize,
    /// Bracket notation of the tree.
    pub name: String,
    /// `Σ b_i Φ_i(t) - θ^|t| / γ(t)`.
    pub residual: f64,
}

/// Defects `Σ w_i Φ_i(t) - θ^|t|/γ(t)` of all trees with at most `max_order` vertices
/// (the number of trees grows quickly with the order). `θ = 1` gives the conditions of
/// the step itself.
///
/// # Panics
/// If `weights` does not have one entry per stage.
#[must_use]
pub fn residuals(weights: &[f64], tab: &ClassicalRosenbrock, max_order: usize, theta: f64) -> Vec<Residual> {
    assert_eq!(weights.len(), tab.b.len(), "one weight per stage");
    let forest = Forest::up_to(max_order);
    let phi = forest.stage_weights(tab);
    forest
        .trees()
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let sum: f64 = weights.iter().zip(&phi[k]).map(|(w, p)| w * p).sum();
            Residual {
                tree: k,
                order: t.order,
                name: forest.describe(k),
                residual: sum - theta.powi(t.order as i32) / t.factorial,
            }
        })
        .collect()
}

fn max_order_with(weights: &[f64], tab: &ClassicalRosenbrock, tol: f64, theta: f64) -> usize {
    let res = residuals(weights, tab, MAX_TREE_ORDER, theta);
    res.iter().find(|r| r.residual.is_nan() || r.residual.abs() > tol).map_or(MAX_TREE_ORDER, |r| r.order - 1)
}

/// Largest `p ≤ MAX_TREE_ORDER` such that every condition of order `≤ p` holds to
/// `tol` for the weights `weights` (`tab.b` for the method, `tab.b_hat` for the
/// embedded one). [`MAX_TREE_ORDER`] means "at least that".
#[must_use]
pub fn max_order_satisfied(weights: &[f64], tab: &ClassicalRosenbrock, tol: f64) -> usize {
    max_order_with(weights, tab, tol, 1.0)
}

/// Classical dense-output weights `b(θ)ᵀ = w(θ)ᵀ Γ`, with `w(θ)` from
/// [`RosenbrockTableau::dense_weights`].
#[must_use]
pub fn dense_classical_weights(tab: &RosenbrockTableau, classical: &ClassicalRosenbrock, theta: f64) -> Vec<f64> {
    let s = tab.stages();
    let mut w = vec![0.0; s];
    tab.dense_weights(theta, &mut w);
    (0..s).map(|j| (0..s).map(|i| w[i] * classical.gamma[i][j]).sum()).collect()
}

/// Largest `q ≤ MAX_TREE_ORDER` such that the dense output at `θ` satisfies
/// `Σ b_i(θ) Φ_i(t) = θ^|t|/γ(t)` to `tol` for all trees with `|t| ≤ q`.
#[must_use]
pub fn dense_order_satisfied(tab: &RosenbrockTableau, theta: f64, tol: f64) -> usize {
    let classical = tab.classical();
    let b = dense_classical_weights(tab, &classical, theta);
    max_order_with(&b, &classical, tol, theta)
}

/// Whether `y1` is the last stage's argument plus its increment: `m_j = a_sj` for
/// `j < s` and `m_s = 1` (equivalently, in classical form, `b_j = α_sj + γ_sj`).
#[must_use]
pub fn is_stiffly_accurate(tab: &RosenbrockTableau) -> bool {
    let s = tab.stages();
    if s == 0 || tab.a.len() != s || tab.a[s - 1].len() != s - 1 {
        return false;
    }
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-14 * x.abs().max(y.abs()).max(1.0);
    tab.a[s - 1].iter().zip(tab.m).all(|(&a, &m)| close(a, m)) && close(tab.m[s - 1], 1.0)
}

/// Largest deviations `(max_i |α_i - Σ_j α_ij|, max_i |γ_i - Σ_j γ_ij|)` of the stored
/// nodes `alpha` and `gamma_sum` from the row sums of the classical `α` and `Γ`.
#[must_use]
pub fn row_sum_defects(tab: &RosenbrockTableau) -> (f64, f64) {
    let cl = tab.classical();
    let s = tab.stages();
    let mut da: f64 = 0.0;
    let mut dg: f64 = 0.0;
    for i in 0..s {
        da = da.max((tab.alpha[i] - cl.alpha[i].iter().sum::<f64>()).abs());
        dg = dg.max((tab.gamma_sum[i] - cl.gamma[i].iter().sum::<f64>()).abs());
    }
    (da, dg)
}

/// Checks the array shapes of a tableau (row `i` of `a` and `c` holds `i` entries,
/// every vector and dense row has one entry per stage, at most [`MAX_STAGES`] stages).
///
/// # Errors
/// A description of the first inconsistency.
pub fn check_shape(tab: &RosenbrockTableau) -> Result<(), String> {
    let s = tab.stages();
    let name = tab.name;
    if s == 0 || s > MAX_STAGES {
        return Err(format!("{name}: {s} stages (allowed 1..={MAX_STAGES})"));
    }
    for (what, rows) in [("a", tab.a), ("c", tab.c)] {
        if rows.len() != s {
            return Err(format!("{name}: {what} has {} rows, expected {s}", rows.len()));
        }
        if let Some((i, r)) = rows.iter().enumerate().find(|(i, r)| r.len() != *i) {
            return Err(format!("{name}: row {i} of {what} has {} entries, expected {i}", r.len()));
        }
    }
    for (what, v) in [("alpha", tab.alpha), ("gamma_sum", tab.gamma_sum), ("e", tab.e)] {
        if v.len() != s {
            return Err(format!("{name}: {what} has {} entries, expected {s}", v.len()));
        }
    }
    if let Some((r, row)) = tab.dense.iter().enumerate().find(|(_, row)| row.len() != s) {
        return Err(format!("{name}: dense row {r} has {} entries, expected {s}", row.len()));
    }
    if tab.gamma.is_nan() || tab.gamma <= 0.0 {
        return Err(format!("{name}: gamma = {} must be positive", tab.gamma));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    /// `R(∞) = 1 - bᵀ B⁻¹ 1` with `B = α + Γ` (lower triangular, forward substitution):
    /// the stability function at infinity, zero for an L-stable method.
    fn stability_at_infinity(tab: &RosenbrockTableau) -> f64 {
        let c = tab.classical();
        let s = tab.stages();
        let mut x = vec![0.0; s];
        for i in 0..s {
            let mut v = 1.0;
            for j in 0..i {
                v -= (c.alpha[i][j] + c.gamma[i][j]) * x[j];
            }
            x[i] = v / c.gamma[i][i];
        }
        1.0 - c.b.iter().zip(&x).map(|(b, x)| b * x).sum::<f64>()
    }

    #[test]
    fn l_stability_flags_match_the_stability_function_at_infinity() {
        // ROS3P: R(∞) = 1 - √3 (A-stable only); RODAS4, Rodas5P: R(∞) = 0 (stiffly accurate).
        assert!((stability_at_infinity(&ROS3P) - (1.0 - 3f64.sqrt())).abs() < 1e-12);
        for &(tab, _) in super::super::TABLEAUS {
            assert_eq!(stability_at_infinity(tab).abs() < 1e-12, tab.l_stable, "{}", tab.name);
        }
    }

    use super::super::ros3p::ROS3P;
    use super::*;

    /// Every registered Rosenbrock tableau (the family's table, so none is left out).
    fn all() -> impl Iterator<Item = &'static RosenbrockTableau> {
        super::super::TABLEAUS.iter().map(|&(tab, _)| tab)
    }
    /// Conditions that hold are met to about this (coefficients have ~16 digits).
    const TOL: f64 = 1e-12;
    /// A condition that fails must fail by more than this (not a rounding artefact).
    const FAIL: f64 = 1e-6;

    #[test]
    fn tree_counts_and_factorials() {
        let f = Forest::up_to(MAX_TREE_ORDER);
        let counts: Vec<usize> =
            (1..=MAX_TREE_ORDER).map(|n| f.trees().iter().filter(|t| t.order == n).count()).collect();
        assert_eq!(counts, [1, 1, 2, 4, 9, 20]);
        let name = |k: usize| f.describe(k);
        assert_eq!(name(0), "•");
        assert_eq!(name(1), "[•]");
        // Order 3: the bushy tree [••] (γ = 3) and the tall tree [[•]] (γ = 6).
        let fact3: Vec<(String, f64)> =
            f.trees().iter().enumerate().filter(|(_, t)| t.order == 3).map(|(k, t)| (name(k), t.factorial)).collect();
        assert!(fact3.contains(&("[••]".to_string(), 3.0)));
        assert!(fact3.contains(&("[[•]]".to_string(), 6.0)));
        // Children always point backwards; no tree appears twice.
        for (k, t) in f.trees().iter().enumerate() {
            assert!(t.children.iter().all(|&c| c < k));
            assert!(f.trees()[..k].iter().all(|u| u.children != t.children || u.order != t.order));
        }
        // The tall tree of order n ([[...[•]...]]) has γ = n!.
        let (mut tall, mut n_fact) = (0usize, 1.0);
        for n in 2..=MAX_TREE_ORDER {
            tall = f.trees().iter().position(|t| t.children == [tall]).unwrap();
            n_fact *= n as f64;
            assert_eq!((f.trees()[tall].order, f.trees()[tall].factorial), (n, n_fact));
        }
    }

    /// One-stage Rosenbrock (linearly implicit Euler) with Γ = (γ): order 2 for
    /// γ = 1/2, order 1 otherwise; checks the checker itself.
    #[test]
    fn checker_on_one_stage_methods() {
        for (g, expected) in [(0.5, 2), (1.0, 1), (0.3, 1)] {
            let cl =
                ClassicalRosenbrock { alpha: vec![vec![0.0]], gamma: vec![vec![g]], b: vec![1.0], b_hat: vec![1.0] };
            assert_eq!(max_order_satisfied(&cl.b, &cl, TOL), expected, "gamma = {g}");
        }
    }

    #[test]
    fn shapes() {
        for tab in all() {
            check_shape(tab).unwrap();
        }
    }

    #[test]
    fn classical_order_is_exact() {
        for tab in all() {
            let cl = tab.classical();
            let p = max_order_satisfied(&cl.b, &cl, TOL);
            assert_eq!(p, tab.order, "{}: conditions hold to order {p}", tab.name);
            // Some condition of order p + 1 fails clearly.
            let worst = residuals(&cl.b, &cl, tab.order + 1, 1.0)
                .into_iter()
                .filter(|r| r.order == tab.order + 1)
                .map(|r| r.residual.abs())
                .fold(0.0, f64::max);
            assert!(worst > FAIL, "{}: order {} defects at most {worst:e}", tab.name, tab.order + 1);
        }
    }

    #[test]
    fn embedded_order_is_exact() {
        for tab in all() {
            let cl = tab.classical();
            assert_eq!(max_order_satisfied(&cl.b_hat, &cl, TOL), tab.embedded_order, "{}", tab.name);
            assert_eq!(max_order_satisfied(&cl.b_hat, &cl, FAIL), tab.embedded_order, "{}", tab.name);
        }
    }

    #[test]
    fn dense_order_at_interior_points() {
        for tab in all() {
            for theta in [0.2, 0.5, 0.7] {
                let q = dense_order_satisfied(tab, theta, TOL);
                assert!(q >= tab.dense_order, "{} at theta = {theta}: dense order {q} < {}", tab.name, tab.dense_order);
            }
        }
    }

    #[test]
    fn dense_output_interpolates_the_step() {
        for tab in all() {
            let s = tab.stages();
            let mut w = vec![f64::NAN; s];
            tab.dense_weights(1.0, &mut w);
            for i in 0..s {
                assert!((w[i] - tab.m[i]).abs() <= 1e-15 * tab.m[i].abs().max(1.0), "{} stage {i}", tab.name);
            }
            tab.dense_weights(0.0, &mut w);
            assert!(w.iter().all(|&x| x == 0.0), "{}", tab.name);
        }
    }

    #[test]
    fn nodes_and_gamma_sums_match_the_classical_form() {
        for tab in all() {
            let (da, dg) = row_sum_defects(tab);
            assert!(da < 1e-13 && dg < 1e-13, "{}: alpha defect {da:e}, gamma_sum defect {dg:e}", tab.name);
        }
    }

    #[test]
    fn stiff_accuracy_flags() {
        for tab in all() {
            assert_eq!(is_stiffly_accurate(tab), tab.stiffly_accurate, "{}", tab.name);
            // Classical form: b_j = α_sj + γ_sj.
            let cl = tab.classical();
            let s = tab.stages();
            let classical_sa = (0..s).all(|j| (cl.b[j] - cl.alpha[s - 1][j] - cl.gamma[s - 1][j]).abs() < 1e-12);
            assert_eq!(classical_sa, tab.stiffly_accurate, "{} (classical)", tab.name);
        }
    }
}
