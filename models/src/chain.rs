//! The Burridge–Knopoff chain (`bk-chain`): `N` blocks in a row, each joined to its
//! neighbours by a coupling spring and by a leaf spring to a plate that moves at a
//! constant speed, each rubbing on a fixed surface with velocity-weakening friction,
//! in the dimensionless form of Carlson and Langer (Phys. Rev. A 40, 6470, 1989) with
//! the friction law of Carlson, Langer, Shaw and Tang (Phys. Rev. A 44, 884, 1991):
//!
//! ```text
//! X_j'' = l² (X_{j+1} - 2 X_j + X_{j-1}) + (ν t - X_j) - F_j
//! ```
//!
//! with free ends (the missing neighbour's term is left out), `X_j` the position of
//! block `j` and `W_j = X_j'` its velocity, both relative to the fixed surface, time in
//! units of the leaf spring's period over 2π, forces in units of the static limit.
//! Every block is a [`StickSlip`] contact with sliding velocity `W_j` and holding force
//! `g_j = l² (ΔX)_j + ν t - X_j`: `F_j` is `g_j` while the block is stuck (`W_j` exactly
//! zero) and the [`FrictionLaw::CarlsonLanger`] curve `(1 - σ)/(1 + 2α W/(1 - σ))`
//! while it slides. `contact=smooth` replaces the modes with the law's
//! regularisation ([`FrictionLaw::smooth`]) in one mode without guards.
//!
//! The state is ordered block by block, `(X_1, W_1, X_2, W_2, ...)`, so the Jacobian is
//! banded (three sub-diagonals, one super-diagonal). The equations see `X_j` only
//! through differences and `ν t - X_j`, so `y(t + s) = y(t) + s d` with `d = ν` on
//! every position: the chain has the drift symmetry of [`Model::drift`].
//!
//! The chain declares its band ([`OdeProblem::jacobian_structure`]), so the
//! implicit methods store and factorise band matrices: memory and the cost of a
//! factorisation grow linearly with `n` (the diffsol adapters, which hold dense
//! matrices, refuse chains beyond a few thousand blocks).

use crate::catalog::ModelInstance;
use crate::contact::{ContactMode, FrictionLaw, Model, StickSlip};
use crate::energy::{EnergyAccount, Power};
use crate::error::ModelError;
use crate::params::{check_in, ParamSet, ParamSpec, Range};
use stickslip_solvers::{
    DenseMatrix, Direction, EventSet, HybridSystem, JacobianStructure, OdeProblem, Result as SolverResult, SolverError,
    Transition,
};

/// The largest chain accepted (its state, band matrices and event records all grow
/// linearly: about 200 MB of band storage for radau5 at this size).
pub const MAX_BLOCKS: usize = 100_000;

/// The chain's parameters (dimensionless, as in Carlson and Langer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainParams {
    /// Number of blocks `N`.
    pub n: usize,
    /// Coupling stiffness relative to the leaf springs, `l²`.
    pub l2: f64,
    /// Plate speed `ν`.
    pub nu: f64,
    /// Velocity-weakening rate `α` of the friction law.
    pub alpha: f64,
    /// Drop `σ` from the static to the kinetic force.
    pub sigma: f64,
    /// Exact stick/slip per block (`true`) or the smooth regularised law.
    pub exact: bool,
    /// Velocity scale of the smooth law.
    pub v_reg: f64,
}

/// The Burridge–Knopoff chain as a hybrid system with one [`StickSlip`] contact per
/// block.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    p: ChainParams,
    contact: StickSlip,
    modes: Vec<ContactMode>,
}

impl Chain {
    /// A chain with parameters `p`, every block stuck until [`HybridSystem::initialize`]
    /// sets the modes for the initial point.
    ///
    /// # Errors
    /// A value outside its range in [`specs`].
    pub fn new(p: ChainParams) -> Result<Self, ModelError> {
        let specs = specs();
        check_in(&specs, "n", p.n as f64)?;
        for (key, v) in [("l2", p.l2), ("nu", p.nu), ("alpha", p.alpha), ("sigma", p.sigma), ("v_reg", p.v_reg)] {
            check_in(&specs, key, v)?;
        }
        let law = FrictionLaw::CarlsonLanger { f0: 1.0, sigma: p.sigma, alpha: p.alpha };
        let mode = if p.exact { ContactMode::Stick } else { ContactMode::Smooth };
        Ok(Self { p, contact: StickSlip::new(law), modes: vec![mode; p.n] })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &ChainParams {
        &self.p
    }

    /// The modes of the blocks.
    #[must_use]
    pub fn modes(&self) -> &[ContactMode] {
        &self.modes
    }

    /// The coupling force on block `j`, `l² (ΔX)_j` with free ends.
    fn coupling(&self, y: &[f64], j: usize) -> f64 {
        let x = y[2 * j];
        let left = if j > 0 { y[2 * j - 2] - x } else { 0.0 };
        let right = if j + 1 < self.p.n { y[2 * j + 2] - x } else { 0.0 };
        self.p.l2 * (left + right)
    }

    /// The holding force on block `j`: every force but friction.
    #[must_use]
    pub fn holding_force(&self, t: f64, y: &[f64], j: usize) -> f64 {
        self.coupling(y, j) + (self.p.nu * t - y[2 * j])
    }

    /// The friction force on block `j` in its mode at holding force `g` (the callers
    /// have it already), and its derivative in `W_j`.
    fn friction(&self, y: &[f64], j: usize, g: f64) -> (f64, f64) {
        let w = y[2 * j + 1];
        match self.modes[j] {
            ContactMode::Smooth => self.contact.law.smooth(w, self.p.v_reg),
            mode => self.contact.force(mode, w, g),
        }
    }

    fn stuck(&self, j: usize) -> bool {
        self.modes[j] == ContactMode::Stick
    }

    /// Sets every block's mode (tests, or resuming from a saved state); the caller
    /// restarts the integrator and makes the state fit (`W_j = 0` where stuck).
    ///
    /// # Errors
    /// A mode vector of the wrong length.
    pub fn set_modes(&mut self, modes: &[ContactMode]) -> Result<(), ModelError> {
        if modes.len() != self.p.n {
            return Err(ModelError::InvalidValue {
                key: "modes".into(),
                reason: format!("{} modes for {} blocks", modes.len(), self.p.n),
            });
        }
        self.modes.copy_from_slice(modes);
        Ok(())
    }
}

impl OdeProblem for Chain {
    /// The first guard the step crosses: a rejected step retries to end just past it.
    fn crossing_in_step(
        &self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        scratch: &mut stickslip_solvers::events::GuardScratch,
    ) -> Option<f64> {
        stickslip_solvers::events::secant_crossing(self, t0, y0, t1, y1, scratch)
    }

    fn dim(&self) -> usize {
        2 * self.p.n
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        for j in 0..self.p.n {
            if self.stuck(j) {
                dy[2 * j] = 0.0;
                dy[2 * j + 1] = 0.0;
            } else {
                dy[2 * j] = y[2 * j + 1];
                let g = self.holding_force(t, y, j);
                dy[2 * j + 1] = g - self.friction(y, j, g).0;
            }
        }
    }

    /// A stuck block's rows are zero, and so are its columns: its increments are
    /// exactly zero in every stage, and trivial rows and columns keep a pivoting LU
    /// from mixing them with the others, so `W_j` stays exactly zero (as the grinder's
    /// table in stick, `grinder::hybrid`).
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.flow_jacobian_rows(t, y, jac, true);
        true
    }

    fn time_derivative(&self, _t: f64, _y: &[f64], out: &mut [f64]) -> bool {
        for j in 0..self.p.n {
            out[2 * j] = 0.0;
            out[2 * j + 1] = if self.stuck(j) { 0.0 } else { self.p.nu };
        }
        true
    }

    fn is_autonomous(&self) -> bool {
        false
    }

    /// Block `j`'s velocity row reaches its neighbours' positions, `2 (j ± 1)`.
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure::Banded { lower: 3, upper: 1 }
    }
}

impl Chain {
    /// The Jacobian of the current modes' field; with `drop_stuck` the columns of
    /// stuck blocks are left out (the integrator's Jacobian, see
    /// [`OdeProblem::jacobian`]).
    fn flow_jacobian_rows(&self, t: f64, y: &[f64], jac: &mut DenseMatrix, drop_stuck: bool) {
        let n = self.p.n;
        let keep = |k: usize| !(drop_stuck && self.stuck(k));
        for j in 0..n {
            if self.stuck(j) {
                continue;
            }
            let (x, w) = (2 * j, 2 * j + 1);
            jac[(x, w)] = 1.0;
            let neighbours = usize::from(j > 0) + usize::from(j + 1 < n);
            if keep(j) {
                jac[(w, x)] = -self.p.l2 * neighbours as f64 - 1.0;
                jac[(w, w)] = -self.friction(y, j, self.holding_force(t, y, j)).1;
            }
            for k in [j.wrapping_sub(1), j + 1] {
                if k < n && keep(k) {
                    jac[(w, 2 * k)] = self.p.l2;
                }
            }
        }
    }
}

impl EventSet for Chain {
    fn event_count(&self) -> usize {
        if self.p.exact {
            StickSlip::GUARDS * self.p.n
        } else {
            0
        }
    }

    fn eval_events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        if !self.p.exact {
            return;
        }
        for j in 0..self.p.n {
            let v = self.contact.guards(self.modes[j], y[2 * j + 1], self.holding_force(t, y, j));
            g[StickSlip::GUARDS * j..StickSlip::GUARDS * (j + 1)].copy_from_slice(&v);
        }
    }

    fn direction(&self, i: usize) -> Direction {
        StickSlip::direction(self.modes[i / StickSlip::GUARDS], i % StickSlip::GUARDS)
    }

    fn event_contact(&self, i: usize) -> usize {
        i / StickSlip::GUARDS
    }
}

impl HybridSystem for Chain {
    type Mode = ContactMode;

    fn mode(&self) -> ContactMode {
        self.modes[0]
    }

    fn contact_count(&self) -> usize {
        if self.p.exact {
            self.p.n
        } else {
            1
        }
    }

    fn contact_mode(&self, k: usize) -> ContactMode {
        self.modes[k]
    }

    fn initialize(&mut self, t: f64, y: &mut [f64]) -> SolverResult<()> {
        if y.len() != self.dim() || !t.is_finite() || !y.iter().all(|v| v.is_finite()) {
            return Err(SolverError::InvalidProblem("bk-chain: initial time or state not finite".into()));
        }
        if !self.p.exact {
            return Ok(());
        }
        for j in 0..self.p.n {
            self.modes[j] = self.contact.initial_mode(y[2 * j + 1], self.holding_force(t, y, j));
        }
        Ok(())
    }

    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut DenseMatrix) -> bool {
        self.flow_jacobian_rows(t, y, jac, false);
        true
    }

    /// Every block whose guard fired switches in this one transition: a sliding block
    /// is projected onto `W_j = 0` and takes the rest rules; a stuck block breaks away.
    /// Projections change only velocities, and the holding forces depend only on
    /// positions, so the order of the blocks does not matter.
    fn transition(&mut self, t: f64, y: &mut [f64], fired: &[usize]) -> SolverResult<Transition<ContactMode>> {
        let mut last = usize::MAX;
        for &i in fired {
            let (j, k) = (i / StickSlip::GUARDS, i % StickSlip::GUARDS);
            if j >= self.p.n {
                return Err(SolverError::InvalidProblem(format!("bk-chain: no guard {i}")));
            }
            if j == last {
                continue;
            }
            last = j;
            if !self.stuck(j) {
                y[2 * j + 1] = 0.0;
            }
            self.modes[j] = self.contact.after(self.modes[j], k, self.holding_force(t, y, j));
        }
        Ok(Transition::Switch(self.modes[0]))
    }
}

/// Stored energy: kinetic `W²/2`, leaf springs `(ν t - X)²/2`, coupling springs
/// `l² (X_{j+1} - X_j)²/2`. The plate puts in `ν Σ (ν t - X_j)` (its speed times the
/// leaf springs' pull), friction dissipates `Σ F_j W_j` (zero while stuck), so that
/// `dE/dt = input - dissipated` in every mode.
impl EnergyAccount for Chain {
    fn stored(&self, t: f64, y: &[f64]) -> f64 {
        let mut e = 0.0;
        for j in 0..self.p.n {
            let (x, w) = (y[2 * j], y[2 * j + 1]);
            let leaf = self.p.nu * t - x;
            e += 0.5 * (w * w + leaf * leaf);
            if j + 1 < self.p.n {
                let d = y[2 * j + 2] - x;
                e += 0.5 * self.p.l2 * d * d;
            }
        }
        e
    }

    fn power(&self, t: f64, y: &[f64]) -> Power {
        let (mut input, mut dissipated) = (0.0, 0.0);
        for j in 0..self.p.n {
            input += self.p.nu * (self.p.nu * t - y[2 * j]);
            if !self.stuck(j) {
                dissipated += self.friction(y, j, self.holding_force(t, y, j)).0 * y[2 * j + 1];
            }
        }
        Power { input, dissipated }
    }
}

impl Model for Chain {
    fn energy_account(&self) -> Option<&dyn EnergyAccount> {
        Some(self)
    }

    fn drift(&self) -> Option<Vec<f64>> {
        Some((0..self.dim()).map(|i| if i % 2 == 0 { self.p.nu } else { 0.0 }).collect())
    }
}

/// One line for `paper-repro list`.
pub const SUMMARY: &str = "Burridge-Knopoff chain of n blocks (Carlson-Langer dimensionless form), \
    velocity-weakening friction with exact stick per block or a smooth regularisation";

/// The `--set` keys of the chain with their ranges (defaults: Carlson and Langer's
/// `l = 10`, `α = 2.5`, `ν = 0.01`, and `σ = 0.01` of Carlson et al. 1991).
#[must_use]
pub fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::number("n", 10.0, "", Range::closed(1.0, MAX_BLOCKS as f64), "number of blocks (an integer)"),
        ParamSpec::choice(
            "contact",
            "exact",
            &["exact", "smooth"],
            "exact (stick/slip modes per block) or smooth (tanh-regularised friction, always sliding)",
        ),
        ParamSpec::number("l2", 100.0, "", Range::closed(0.0, 1e8), "coupling stiffness over leaf stiffness, l^2"),
        ParamSpec::number("nu", 0.01, "", Range::closed(1e-8, 1e2), "plate speed"),
        ParamSpec::number("alpha", 2.5, "", Range::closed(0.0, 1e6), "velocity-weakening rate of the friction law"),
        ParamSpec::number("sigma", 0.01, "", Range::closed(0.0, 0.99), "drop from static to kinetic friction"),
        ParamSpec::number("v_reg", 1e-4, "", Range::closed(1e-12, 1.0), "velocity scale of the smooth law"),
        ParamSpec::number(
            "u0",
            0.01,
            "",
            Range::closed(0.0, 10.0),
            "amplitude of the initial displacements behind the plate (pseudo-random, from seed)",
        ),
        ParamSpec::number("seed", 1.0, "", Range::closed(0.0, 1e15), "seed of the initial displacements (an integer)"),
        ParamSpec::number("t_end", 200.0, "", Range::above(0.0, 1e9), "end time"),
    ]
}

/// A reproducible number in `[0, 1)` for block `j` from `seed` (SplitMix64, Steele,
/// Lea and Flood 2014): the same on every machine.
#[must_use]
pub fn uniform(seed: u64, j: u64) -> f64 {
    let mut z =
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(j.wrapping_add(1).wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Builds the chain from `--set` settings. Every block starts at rest behind the
/// plate, `X_j = -u0 r_j` with `r_j` in `[0, 1)` from `seed`, so the first events
/// start where the initial strain is largest.
///
/// # Errors
/// A bad value, with its key.
pub fn build(set: &mut ParamSet) -> Result<ModelInstance, ModelError> {
    let n = set.integer("n")? as usize;
    let exact = set.choice("contact")? == "exact";
    let p = ChainParams {
        n,
        exact,
        l2: set.number("l2")?,
        nu: set.number("nu")?,
        alpha: set.number("alpha")?,
        sigma: set.number("sigma")?,
        v_reg: set.number("v_reg")?,
    };
    let u0 = set.number("u0")?;
    let seed = set.integer("seed")?;
    let t_end = set.number("t_end")?;
    let chain = Chain::new(p)?;
    let mut y0 = vec![0.0; 2 * n];
    for j in 0..n {
        y0[2 * j] = -u0 * uniform(seed, j as u64);
    }
    let state_names = (1..=n).flat_map(|j| [format!("x{j}"), format!("w{j}")]).collect();
    Ok(ModelInstance {
        name: "bk-chain",
        problem: Box::new(chain),
        t0: 0.0,
        y0,
        t_end,
        state_names,
        parameters: Vec::new(),
        reference: None,
        sliding_velocity: None,
        // Displacements of order 1 (the static limit over the leaf stiffness),
        // velocities up to about 1 in a slip.
        atol_scale: vec![1e-3; 2 * n],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(n: usize, exact: bool) -> Chain {
        Chain::new(ChainParams { n, l2: 100.0, nu: 0.01, alpha: 2.5, sigma: 0.01, exact, v_reg: 1e-4 }).unwrap()
    }

    fn state(n: usize) -> Vec<f64> {
        (0..2 * n)
            .map(|i| if i % 2 == 0 { -0.01 * uniform(3, i as u64) } else { 0.3 * uniform(4, i as u64) - 0.1 })
            .collect()
    }

    /// The Jacobian against central differences of the right-hand side (the exact
    /// derivative), in a mix of modes; the integrator's Jacobian drops exactly the
    /// stuck blocks' columns.
    #[test]
    fn jacobian_matches_finite_differences() {
        let n = 5;
        for exact in [true, false] {
            let mut c = chain(n, exact);
            if exact {
                use ContactMode::{SlipMinus, SlipPlus, Stick};
                c.set_modes(&[SlipPlus, Stick, SlipPlus, SlipMinus, Stick]).unwrap();
            }
            let (t, y) = (3.0, state(n));
            let mut flow = DenseMatrix::zeros(2 * n, 2 * n);
            let mut integ = DenseMatrix::zeros(2 * n, 2 * n);
            assert!(c.flow_jacobian(t, &y, &mut flow) && c.jacobian(t, &y, &mut integ));
            // The Jacobian fits the band the chain declares.
            let mut banded = DenseMatrix::with_structure(2 * n, &c.jacobian_structure());
            assert!(banded.band().is_some() && c.jacobian(t, &y, &mut banded) && banded.outside_structure().is_none());
            for col in 0..2 * n {
                let h = 1e-7;
                let (mut yp, mut ym) = (y.clone(), y.clone());
                yp[col] += h;
                ym[col] -= h;
                let (mut fp, mut fm) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
                c.rhs(t, &yp, &mut fp);
                c.rhs(t, &ym, &mut fm);
                let stuck_col = exact && c.modes()[col / 2] == ContactMode::Stick;
                for row in 0..2 * n {
                    let fd = (fp[row] - fm[row]) / (2.0 * h);
                    assert!(
                        (flow[(row, col)] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                        "({row},{col}): {} vs {fd}",
                        flow[(row, col)]
                    );
                    let expected = if stuck_col { 0.0 } else { flow[(row, col)] };
                    assert_eq!(integ[(row, col)], expected, "({row},{col})");
                }
            }
        }
    }

    /// `dE/dt = input - dissipated` along the field (central differences in time
    /// along the flow, the identity derived in the `EnergyAccount` impl), in a mix of
    /// modes and for the smooth law; friction never puts energy in.
    #[test]
    fn energy_balance_holds_in_every_mode() {
        let n = 4;
        for exact in [true, false] {
            let mut c = chain(n, exact);
            let mut y = state(n);
            if exact {
                use ContactMode::{SlipMinus, SlipPlus, Stick};
                c.set_modes(&[Stick, SlipPlus, SlipMinus, Stick]).unwrap();
                y[1] = 0.0;
                y[7] = 0.0;
                y[3] = y[3].abs();
                y[5] = -y[5].abs();
            }
            let t = 2.0;
            let mut dy = vec![0.0; 2 * n];
            c.rhs(t, &y, &mut dy);
            let h = 1e-6;
            let e = |s: f64| {
                let z: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a + s * b).collect();
                c.stored(t + s, &z)
            };
            let de = (e(h) - e(-h)) / (2.0 * h);
            let p = c.power(t, &y);
            assert!((de - (p.input - p.dissipated)).abs() < 1e-8, "{exact}: {de} vs {p:?}");
            assert!(p.dissipated >= 0.0);
        }
    }

    /// The rest rules per block at the start; bad sizes and values are refused.
    #[test]
    fn initial_modes_and_bad_input() {
        let mut c = chain(3, true);
        // Block 0 at rest with its holding force within the limit, block 1 at rest
        // pulled beyond it (l² (X_0 + X_2 - 2 X_1) = 100 * 0.02 = 2 > 1), block 2 moving.
        let mut y = vec![0.0, 0.0, -0.01, 0.0, 0.0, 0.2];
        c.initialize(0.0, &mut y).unwrap();
        assert_eq!(c.modes(), [ContactMode::Stick, ContactMode::SlipPlus, ContactMode::SlipPlus]);
        assert!(c.initialize(0.0, &mut [0.0; 5]).is_err());
        // The smooth chain has no guards (and evaluating none is not an error).
        let smooth = chain(3, false);
        assert_eq!((smooth.event_count(), smooth.contact_count()), (0, 1));
        smooth.eval_events(0.0, &y, &mut []);
        assert!(c.set_modes(&[ContactMode::Stick]).is_err());
        let bad = |f: fn(&mut ChainParams)| {
            let mut p = *chain(3, true).params();
            f(&mut p);
            Chain::new(p).is_err()
        };
        assert!(
            bad(|p| p.n = 0) && bad(|p| p.n = MAX_BLOCKS + 1) && bad(|p| p.nu = f64::NAN) && bad(|p| p.sigma = 1.0)
        );
    }
}
