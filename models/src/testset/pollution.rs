//! POLLU: the chemical part of the RIVM air-pollution model (Verwer 1994, "Gauss–Seidel
//! iteration for stiff ODEs from chemical kinetics", SIAM J. Sci. Comput. 15), 20
//! species and 25 reactions with rate constants from 1.3e-4 to 4.4e11, as in the Test
//! Set for IVP Solvers (Bari, release 2.3): `t` in minutes on `[0, 60]`, concentrations
//! in ppm.
//!
//! The mechanism is data ([`REACTIONS`]): each reaction has a rate constant, one or two
//! reactants and its products. The right-hand side sums `±stoichiometry × rate` and the
//! Jacobian is derived from the same table (mass-action rates are products of
//! concentrations), so the two cannot disagree; a test checks both against the test
//! set's reaction list and finite differences.

use crate::catalog::ModelInstance;
use crate::error::ModelError;
use crate::params::{ParamSet, ParamSpec};
use stickslip_solvers::{DenseMatrix, OdeProblem};

/// One-line summary.
pub const SUMMARY: &str = "POLLU air-pollution chemistry (20 species, 25 reactions, stiff ODE), t_end = 60";

/// Number of species.
pub const N: usize = 20;
/// Published end time.
pub const T_END: f64 = 60.0;

/// The species, in state order.
pub const SPECIES: [&str; N] = [
    "NO2", "NO", "O3P", "O3", "HO2", "OH", "HCHO", "CO", "ALD", "MEO2", "C2O3", "CO2", "PAN", "CH3O", "HNO3", "O1D",
    "SO2", "SO4", "NO3", "N2O5",
];

// Species indices.
const NO2: usize = 0;
const NO: usize = 1;
const O3P: usize = 2;
const O3: usize = 3;
const HO2: usize = 4;
const OH: usize = 5;
const HCHO: usize = 6;
const CO: usize = 7;
const ALD: usize = 8;
const MEO2: usize = 9;
const C2O3: usize = 10;
const CO2: usize = 11;
const PAN: usize = 12;
const CH3O: usize = 13;
const HNO3: usize = 14;
const O1D: usize = 15;
const SO2: usize = 16;
const SO4: usize = 17;
const NO3: usize = 18;
const N2O5: usize = 19;

/// A mass-action reaction: rate `k · y[a]` or `k · y[a] · y[b]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reaction {
    /// Rate constant (per minute, per ppm for bimolecular reactions).
    pub k: f64,
    /// The reactants (one or two species).
    pub reactants: &'static [usize],
    /// The products with their stoichiometric coefficients.
    pub products: &'static [(usize, f64)],
}

const fn r(k: f64, reactants: &'static [usize], products: &'static [(usize, f64)]) -> Reaction {
    Reaction { k, reactants, products }
}

/// The 25 reactions of the test set, in its order (r1 ... r25).
pub const REACTIONS: [Reaction; 25] = [
    r(0.35, &[NO2], &[(NO, 1.0), (O3P, 1.0)]),
    r(26.6, &[NO, O3], &[(NO2, 1.0)]),
    r(1.23e4, &[HO2, NO], &[(NO2, 1.0), (OH, 1.0)]),
    r(8.6e-4, &[HCHO], &[(HO2, 2.0), (CO, 1.0)]),
    r(8.2e-4, &[HCHO], &[(CO, 1.0)]),
    r(1.5e4, &[HCHO, OH], &[(HO2, 1.0), (CO, 1.0)]),
    r(1.3e-4, &[ALD], &[(MEO2, 1.0), (HO2, 1.0), (CO, 1.0)]),
    r(2.4e4, &[ALD, OH], &[(C2O3, 1.0)]),
    r(1.65e4, &[C2O3, NO], &[(NO2, 1.0), (MEO2, 1.0), (CO2, 1.0)]),
    r(9.0e3, &[C2O3, NO2], &[(PAN, 1.0)]),
    r(2.2e-2, &[PAN], &[(C2O3, 1.0), (NO2, 1.0)]),
    r(1.2e4, &[MEO2, NO], &[(CH3O, 1.0), (NO2, 1.0)]),
    r(1.88, &[CH3O], &[(HCHO, 1.0), (HO2, 1.0)]),
    r(1.63e4, &[NO2, OH], &[(HNO3, 1.0)]),
    r(4.8e6, &[O3P], &[(O3, 1.0)]),
    r(3.5e-4, &[O3], &[(O1D, 1.0)]),
    r(1.75e-2, &[O3], &[(O3P, 1.0)]),
    r(1.0e8, &[O1D], &[(OH, 2.0)]),
    r(4.44e11, &[O1D], &[(O3P, 1.0)]),
    r(1.24e3, &[SO2, OH], &[(SO4, 1.0), (HO2, 1.0)]),
    r(2.1, &[NO3], &[(NO, 1.0)]),
    r(5.78, &[NO3], &[(NO2, 1.0), (O3P, 1.0)]),
    r(4.74e-2, &[NO2, O3], &[(NO3, 1.0)]),
    r(1.78e3, &[NO3, NO2], &[(N2O5, 1.0)]),
    r(3.12, &[N2O5], &[(NO3, 1.0), (NO2, 1.0)]),
];

/// Initial state: NO 0.2, O3 0.04, HCHO 0.1, CO 0.3, ALD 0.01, SO2 0.007 ppm.
pub const Y0: [f64; N] =
    [0.0, 0.2, 0.0, 0.04, 0.0, 0.0, 0.1, 0.3, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.007, 0.0, 0.0, 0.0];

/// Published reference `y(60)` (Test Set for IVP Solvers, release 2.3, `pollu.f`;
/// RADAU5 in quadruple-like precision on a Cray C90, rtol = atol = 1.1e-18).
pub const REFERENCE: [f64; N] = [
    0.5646255480022769e-1,
    0.1342484130422339,
    0.4139734331099427e-8,
    0.5523140207484359e-2,
    0.2018977262302196e-6,
    0.1464541863493966e-6,
    0.7784249118997964e-1,
    0.3245075353396018,
    0.7494013383880406e-2,
    0.1622293157301561e-7,
    0.1135863833257075e-7,
    0.2230505975721359e-2,
    0.2087162882798630e-3,
    0.1396921016840158e-4,
    0.8964884856898295e-2,
    0.4352846369330103e-17,
    0.6899219696263405e-2,
    0.1007803037365946e-3,
    0.1772146513969984e-5,
    0.5682943292316392e-4,
];
const SOURCE: &str =
    "Test Set for IVP Solvers (Mazzia, Magherini, Iavernaro; Bari), release 2.3: POLLU (Verwer 1994) at t = 60";

/// The POLLU ODE (no parameters: the rate constants are the test set's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pollution;

impl Reaction {
    /// The reaction rate at `y`.
    #[inline]
    fn rate(&self, y: &[f64]) -> f64 {
        self.reactants.iter().fold(self.k, |r, &s| r * y[s])
    }

    /// `∂rate/∂y[reactants[i]]`.
    #[inline]
    fn rate_derivative(&self, y: &[f64], i: usize) -> f64 {
        self.reactants.iter().enumerate().filter(|&(j, _)| j != i).fold(self.k, |r, (_, &s)| r * y[s])
    }
}

impl OdeProblem for Pollution {
    fn dim(&self) -> usize {
        N
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy.fill(0.0);
        for reaction in &REACTIONS {
            let rate = reaction.rate(y);
            for &s in reaction.reactants {
                dy[s] -= rate;
            }
            for &(s, nu) in reaction.products {
                dy[s] += nu * rate;
            }
        }
    }

    fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        for reaction in &REACTIONS {
            for (i, &col) in reaction.reactants.iter().enumerate() {
                let d = reaction.rate_derivative(y, i);
                for &s in reaction.reactants {
                    jac[(s, col)] -= d;
                }
                for &(s, nu) in reaction.products {
                    jac[(s, col)] += nu * d;
                }
            }
        }
        true
    }

    /// Concentrations: non-negative.
    fn nonnegative_components(&self) -> Vec<bool> {
        vec![true; self.dim()]
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// The published problem: initial state, end time and reference.
const PUBLISHED: super::Published =
    super::Published { name: "pollution", y0: &Y0, t_end: T_END, reference: &REFERENCE, source: SOURCE };

/// Parameters: only `t_end`.
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    PUBLISHED.specs("end time in minutes (published: 60; the reference applies only there)")
}

/// Builds POLLUTION; the published reference is attached only at the published `t_end`.
///
/// # Errors
/// [`ModelError::InvalidValue`] for a non-finite or non-positive `t_end`.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    PUBLISHED.build(set, Pollution, SPECIES.iter().map(|s| (*s).to_string()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::build_model;
    use crate::testset::rober::test_support::assert_jacobian_matches_fd;

    /// The right-hand side written out as in the test set's problem description
    /// (`f(i)` as sums of the rates `r(j)`, 1-based there), independently of the
    /// reaction table.
    fn rhs_as_published(y: &[f64]) -> [f64; N] {
        let rate = |j: usize| REACTIONS[j - 1].rate(y);
        let r: Vec<f64> = (0..=25).map(|j| if j == 0 { 0.0 } else { rate(j) }).collect();
        [
            -r[1] - r[10] - r[14] - r[23] - r[24] + r[2] + r[3] + r[9] + r[11] + r[12] + r[22] + r[25],
            -r[2] - r[3] - r[9] - r[12] + r[1] + r[21],
            -r[15] + r[1] + r[17] + r[19] + r[22],
            -r[2] - r[16] - r[17] - r[23] + r[15],
            -r[3] + 2.0 * r[4] + r[6] + r[7] + r[13] + r[20],
            -r[6] - r[8] - r[14] - r[20] + r[3] + 2.0 * r[18],
            -r[4] - r[5] - r[6] + r[13],
            r[4] + r[5] + r[6] + r[7],
            -r[7] - r[8],
            -r[12] + r[7] + r[9],
            -r[9] - r[10] + r[8] + r[11],
            r[9],
            -r[11] + r[10],
            -r[13] + r[12],
            r[14],
            -r[18] - r[19] + r[16],
            -r[20],
            r[20],
            -r[21] - r[22] - r[24] + r[23] + r[25],
            -r[25] + r[24],
        ]
    }

    #[test]
    fn reaction_table_reproduces_the_published_equations() {
        // Where every rate is non-zero, so that every term is checked.
        let y: Vec<f64> = (0..N).map(|i| 0.01 * (1.0 + i as f64)).collect();
        let mut dy = [0.0; N];
        Pollution.rhs(0.0, &y, &mut dy);
        for (i, (a, b)) in dy.iter().zip(rhs_as_published(&y)).enumerate() {
            approx::assert_relative_eq!(*a, b, max_relative = 1e-13);
            assert!(a.is_finite(), "component {i}");
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        // At concentrations of the sizes the solution has (a state with O1D at 0.1 ppm
        // would make its 4.4e11 rate swamp every finite difference of its row).
        let y: Vec<f64> = REFERENCE.iter().enumerate().map(|(i, r)| r * (1.0 + 0.1 * i as f64)).collect();
        assert_jacobian_matches_fd(&Pollution, 0.0, &y);
        assert_jacobian_matches_fd(&Pollution, 0.0, &REFERENCE);
    }

    #[test]
    fn catalog_builds_with_published_reference() {
        let inst = build_model("pollution", &[]).unwrap();
        assert_eq!(inst.problem.dim(), N);
        assert_eq!(inst.reference.as_ref().unwrap().y, REFERENCE.to_vec());
        assert!(build_model("pollution", &[("t_end".into(), "30".into())]).unwrap().reference.is_none());
    }
}
