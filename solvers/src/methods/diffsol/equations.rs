//! Our [`OdeProblem`] seen as diffsol equations (`diffsol::OdeEquations`), on any of
//! diffsol's backends ([`Backend`]: nalgebra, faer, sparse faer), plus a counting wrapper
//! around the backend's LU. On the sparse backend the Jacobian's pattern is the one the
//! problem declares (a band as a pattern), handed to diffsol as the Jacobian's sparsity,
//! so that diffsol needs no sparsity detection of its own.
//!
//! The equations do not own the problem. The stepper owns it and lends it to the
//! equations (through [`Equations::slot`]) for the duration of every call into diffsol,
//! so that `Stepper::problem_mut` can hand out `&mut P` between steps while diffsol's
//! solver, which borrows the equations, stays alive. The problem is type-erased
//! ([`ErasedProblem`]) so that the equations, diffsol's problem and its solvers are
//! concrete types (instantiated once, and nameable in a self-referential cell).
//!
//! Every right-hand-side call made through these equations is counted here, including
//! the columns of finite-difference Jacobians; Jacobian evaluations are counted too.

use std::any::Any;
use std::cell::{Cell, RefCell};

use diffsol::{
    ConstantOp, LaLinearOp, LinearOp, NonLinearOp, NonLinearOpJacobian, OdeEquations, OdeEquationsRef, Op,
    UnitCallable, Vector,
};

use super::backend::Backend;

use crate::fd;
use crate::linalg::{DenseMatrix, Storage};
use crate::problem::{MassMatrix, OdeProblem};
use crate::sparse::SparsityPattern;
use crate::stats::Stats;

/// An [`OdeProblem`] that can be recovered as its concrete type.
pub(crate) trait ErasedProblem: OdeProblem + Any {
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: OdeProblem + Any> ErasedProblem for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The boxed problem as the stepper holds it.
pub(crate) type BoxedProblem = Box<dyn ErasedProblem>;

/// An owned copy of the problem's mass matrix (the problem's own borrows from it).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum OwnedMass {
    Identity,
    Diagonal(Vec<f64>),
    Dense(DenseMatrix),
}

impl OwnedMass {
    /// Copies `mass` for a problem of dimension `n`, refusing what diffsol cannot take:
    /// wrong sizes, non-finite entries, and a general matrix that is not semi-explicit
    /// (diffsol takes the components with a zero diagonal entry as the algebraic ones and
    /// assumes their rows and columns of `M` are zero).
    pub(crate) fn from_problem(mass: MassMatrix<'_>, n: usize) -> Result<Self, String> {
        match mass {
            MassMatrix::Identity => Ok(Self::Identity),
            MassMatrix::Diagonal(d) => {
                if d.len() != n {
                    return Err(format!("diagonal mass matrix has {} entries, the problem has {n}", d.len()));
                }
                if d.iter().any(|v| !v.is_finite()) {
                    return Err("mass matrix is not finite".into());
                }
                Ok(Self::Diagonal(d.to_vec()))
            }
            MassMatrix::Dense(m) => {
                if m.nrows() != n || m.ncols() != n {
                    return Err(format!("mass matrix is {}x{}, the problem has {n} components", m.nrows(), m.ncols()));
                }
                if m.as_slice().iter().any(|v| !v.is_finite()) {
                    return Err("mass matrix is not finite".into());
                }
                for i in (0..n).filter(|&i| m[(i, i)] == 0.0) {
                    if (0..n).any(|j| m[(i, j)] != 0.0 || m[(j, i)] != 0.0) {
                        return Err(format!(
                            "mass matrix has a zero diagonal entry in row {i} but a non-zero entry in its row or \
                             column; diffsol needs a semi-explicit DAE (algebraic rows and columns of M zero)"
                        ));
                    }
                }
                Ok(Self::Dense(m.clone()))
            }
        }
    }

    pub(crate) fn is_identity(&self) -> bool {
        matches!(self, Self::Identity)
    }

    /// The matrix, stored dense or (`sparse`) as the pattern of its nonzeros and
    /// diagonal.
    fn to_matrix(&self, n: usize, sparse: bool) -> DenseMatrix {
        let entries = |m: &DenseMatrix| {
            (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).filter(|&(i, j)| m[(i, j)] != 0.0).collect::<Vec<_>>()
        };
        let storage = match (sparse, self) {
            (false, _) => Storage::Dense,
            (true, Self::Dense(m)) => {
                Storage::Sparse(std::sync::Arc::new(SparsityPattern::new(n, entries(m)).expect("entries inside M")))
            }
            (true, _) => Storage::Sparse(std::sync::Arc::new(SparsityPattern::new(n, []).expect("the diagonal"))),
        };
        let mut out = DenseMatrix::with_storage(n, &storage);
        match self {
            Self::Identity => (0..n).for_each(|i| out[(i, i)] = 1.0),
            Self::Diagonal(d) => (0..n).for_each(|i| out[(i, i)] = d[i]),
            Self::Dense(m) => entries(m).into_iter().for_each(|(i, j)| out[(i, j)] = m[(i, j)]),
        }
        out
    }

    /// Whether component `i` is algebraic (zero diagonal entry).
    pub(crate) fn is_algebraic(&self, i: usize) -> bool {
        match self {
            Self::Identity => false,
            Self::Diagonal(d) => d[i] == 0.0,
            Self::Dense(m) => m[(i, i)] == 0.0,
        }
    }

    /// `y = M x + beta y`.
    fn gemv(&self, x: &[f64], beta: f64, y: &mut [f64]) {
        match self {
            Self::Identity => {
                for (yi, &xi) in y.iter_mut().zip(x) {
                    *yi = xi + beta * *yi;
                }
            }
            Self::Diagonal(d) => {
                for ((yi, &xi), &di) in y.iter_mut().zip(x).zip(d) {
                    *yi = di * xi + beta * *yi;
                }
            }
            Self::Dense(m) => {
                for yi in y.iter_mut() {
                    *yi *= beta;
                }
                for (j, &xj) in x.iter().enumerate() {
                    if xj != 0.0 {
                        for (yi, &a) in y.iter_mut().zip(m.col(j)) {
                            *yi += a * xj;
                        }
                    }
                }
            }
        }
    }
}

/// Scratch space for Jacobians and Jacobian-vector products (allocated once).
struct Work {
    jac: DenseMatrix,
    f0: Vec<f64>,
    f1: Vec<f64>,
    yw: Vec<f64>,
    /// Error weights of the initial-step heuristic.
    w: Vec<f64>,
}

/// The problem as diffsol equations on backend `B`. See the module documentation.
pub struct Equations<B: Backend> {
    n: usize,
    /// How `work.jac` is stored: dense, or on the sparse backend the problem's pattern.
    jac_storage: Storage,
    ctx: B::C,
    /// The problem while diffsol runs (`None` otherwise: then the stepper holds it).
    pub(crate) slot: RefCell<Option<BoxedProblem>>,
    /// The mass matrix, refreshed from the problem at every (re)initialisation.
    pub(crate) mass: RefCell<OwnedMass>,
    /// The initial state handed to diffsol's `init` operator (the current restart point).
    pub(crate) y0: RefCell<Vec<f64>>,
    rhs_evals: Cell<usize>,
    jac_evals: Cell<usize>,
    /// Set when the right-hand side returned a non-finite value; cleared by the stepper.
    pub(crate) nonfinite: Cell<bool>,
    work: RefCell<Work>,
    p: B::V,
}

impl<B: Backend> Equations<B> {
    /// Equations for `problem` with its Jacobian stored as `jac_storage` (dense for the
    /// dense backends, a pattern for the sparse one).
    pub(crate) fn new(problem: BoxedProblem, mass: OwnedMass, y0: &[f64], jac_storage: Storage) -> Self {
        debug_assert_eq!(B::SPARSE, matches!(jac_storage, Storage::Sparse(_)));
        let n = problem.dim();
        let ctx = B::C::default();
        let jac = DenseMatrix::with_storage(n, &jac_storage);
        Self {
            n,
            jac_storage,
            ctx: ctx.clone(),
            slot: RefCell::new(Some(problem)),
            mass: RefCell::new(mass),
            y0: RefCell::new(y0.to_vec()),
            rhs_evals: Cell::new(0),
            jac_evals: Cell::new(0),
            nonfinite: Cell::new(false),
            work: RefCell::new(Work { jac, f0: vec![0.0; n], f1: vec![0.0; n], yw: vec![0.0; n], w: vec![0.0; n] }),
            p: B::V::zeros(0, ctx),
        }
    }

    /// Right-hand-side evaluations so far (including finite-difference columns).
    pub(crate) fn rhs_evals(&self) -> usize {
        self.rhs_evals.get()
    }

    /// Jacobian evaluations so far (analytic or finite-difference).
    pub(crate) fn jac_evals(&self) -> usize {
        self.jac_evals.get()
    }

    /// Runs `f` on the lent problem.
    ///
    /// # Panics
    /// If diffsol evaluates the equations while the problem is not lent to them: the
    /// stepper lends it around every call into diffsol, so this is a bug in the adapter.
    fn with_problem<R>(&self, f: impl FnOnce(&dyn ErasedProblem) -> R) -> R {
        let slot = self.slot.borrow();
        let p = slot.as_deref().expect("diffsol adapter: the problem is not lent to diffsol during this call");
        f(p)
    }

    /// `dy = f(t, y)`, counted, with a non-finite result at a finite state recorded
    /// (one at a non-finite state comes from diffsol's own iteration, e.g. a solve with a
    /// nearly singular matrix, and diffsol's error says more about that).
    pub(crate) fn eval_rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.with_problem(|p| p.rhs(t, y, dy));
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        if dy.iter().any(|v| !v.is_finite()) && y.iter().all(|v| v.is_finite()) {
            self.nonfinite.set(true);
        }
    }

    /// Our first-step heuristic ([`crate::initial_step`], Hairer's HINIT) at `(t, y)` for
    /// a method of order `order`, with diffsol's tolerances: used instead of diffsol's
    /// own version of the same heuristic, which takes the residuals of the algebraic
    /// equations for derivatives (at the grinder's cutting onset its proposal is 1e-17
    /// s); ours leaves algebraic components out. `None` for a general mass matrix, which
    /// ours does not take. Two counted RHS calls.
    pub(crate) fn initial_step(
        &self,
        t: f64,
        y: &[f64],
        atol: &[f64],
        rtol: f64,
        order: usize,
        h_max: f64,
        span: f64,
    ) -> Option<f64> {
        if matches!(*self.mass.borrow(), OwnedMass::Dense(_)) {
            return None;
        }
        let mut work = self.work.borrow_mut();
        let Work { f0, f1, yw, w, .. } = &mut *work;
        self.eval_rhs(t, y, f0);
        for (i, (wi, &yi)) in w.iter_mut().zip(y).enumerate() {
            *wi = 1.0 / (atol[i.min(atol.len() - 1)] + rtol * yi.abs());
        }
        let mut stats = Stats::default();
        let h = self.with_problem(|p| {
            crate::initial_step::initial_step(p, t, y, f0, w, order, h_max, span, yw, f1, &mut stats)
        });
        self.rhs_evals.set(self.rhs_evals.get() + stats.rhs_evals);
        if f1.iter().any(|v| !v.is_finite()) {
            self.nonfinite.set(true);
        }
        Some(h)
    }

    /// Fills `work.jac` with `∂f/∂y` at `(t, y)`: analytic if the problem has it,
    /// otherwise our forward differences (`crate::fd`). Counted.
    fn eval_jacobian(&self, t: f64, y: &[f64], work: &mut Work) {
        let mut stats = Stats::default();
        self.with_problem(|p| {
            work.jac.fill_zero();
            if p.jacobian(t, y, &mut work.jac) {
                stats.jac_evals += 1;
            } else {
                p.rhs(t, y, &mut work.f0);
                stats.rhs_evals += 1;
                let Work { jac, f0, f1, yw, .. } = work;
                fd::jacobian(p, t, y, f0, jac, yw, f1, &mut stats);
            }
        });
        self.rhs_evals.set(self.rhs_evals.get() + stats.rhs_evals);
        self.jac_evals.set(self.jac_evals.get() + stats.jac_evals);
    }

    /// `out = ∂f/∂y (t, y) v`: with the analytic Jacobian if there is one (one counted
    /// Jacobian evaluation), otherwise a directional forward difference (two counted RHS
    /// calls).
    fn jac_mul(&self, t: f64, y: &[f64], v: &[f64], out: &mut [f64]) {
        let mut work = self.work.borrow_mut();
        let analytic = self.with_problem(|p| {
            work.jac.fill_zero();
            p.jacobian(t, y, &mut work.jac)
        });
        if analytic {
            self.jac_evals.set(self.jac_evals.get() + 1);
            work.jac.mul_vec(v, out);
            return;
        }
        let vmax = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if vmax == 0.0 {
            out.fill(0.0);
            return;
        }
        let ymax = y.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let delta = f64::EPSILON.sqrt() * (1.0 + ymax) / vmax;
        let Work { f0, f1, yw, .. } = &mut *work;
        for ((w, &yi), &vi) in yw.iter_mut().zip(y).zip(v) {
            *w = yi + delta * vi;
        }
        self.eval_rhs(t, y, f0);
        self.eval_rhs(t, yw, f1);
        for ((o, &a), &b) in out.iter_mut().zip(f1.iter()).zip(f0.iter()) {
            *o = (a - b) / delta;
        }
    }
}

macro_rules! op_for {
    ($t:ident) => {
        impl<B: Backend> Op for $t<'_, B> {
            type T = f64;
            type V = B::V;
            type M = B::M;
            type C = B::C;
            fn context(&self) -> &B::C {
                &self.0.ctx
            }
            fn nstates(&self) -> usize {
                self.0.n
            }
            fn nout(&self) -> usize {
                self.0.n
            }
            fn nparams(&self) -> usize {
                0
            }
        }
    };
}

/// The right-hand side `f(t, y)` with its Jacobian.
pub struct Rhs<'a, B: Backend>(&'a Equations<B>);
/// The mass matrix as a linear operator.
pub struct Mass<'a, B: Backend>(&'a Equations<B>);
/// The initial state.
pub struct Init<'a, B: Backend>(&'a Equations<B>);

op_for!(Rhs);
op_for!(Mass);
op_for!(Init);

impl<B: Backend> NonLinearOp for Rhs<'_, B> {
    fn call_inplace(&self, x: &B::V, t: f64, y: &mut B::V) {
        self.0.eval_rhs(t, B::slice(x), B::slice_mut(y));
    }
}

impl<B: Backend> NonLinearOpJacobian for Rhs<'_, B> {
    fn jac_mul_inplace(&self, x: &B::V, t: f64, v: &B::V, y: &mut B::V) {
        self.0.jac_mul(t, B::slice(x), B::slice(v), B::slice_mut(y));
    }

    fn jacobian_inplace(&self, x: &B::V, t: f64, y: &mut B::M) {
        let mut work = self.0.work.borrow_mut();
        self.0.eval_jacobian(t, B::slice(x), &mut work);
        B::copy_matrix(&work.jac, y);
    }

    fn jacobian_sparsity(&self) -> Option<<B::M as diffsol::Matrix>::Sparsity> {
        B::sparsity(&self.0.jac_storage)
    }
}

impl<B: Backend> LinearOp for Mass<'_, B> {
    fn gemv_inplace(&self, x: &B::V, _t: f64, beta: f64, y: &mut B::V) {
        self.0.mass.borrow().gemv(B::slice(x), beta, B::slice_mut(y));
    }

    fn matrix_inplace(&self, _t: f64, y: &mut B::M) {
        B::copy_matrix(&self.0.mass.borrow().to_matrix(self.0.n, B::SPARSE), y);
    }

    fn sparsity(&self) -> Option<<B::M as diffsol::Matrix>::Sparsity> {
        B::sparsity(self.0.mass.borrow().to_matrix(self.0.n, B::SPARSE).storage())
    }
}

impl<B: Backend> ConstantOp for Init<'_, B> {
    fn call_inplace(&self, _t: f64, y: &mut B::V) {
        B::slice_mut(y).copy_from_slice(&self.0.y0.borrow());
    }
}

impl<B: Backend> Op for Equations<B> {
    type T = f64;
    type V = B::V;
    type M = B::M;
    type C = B::C;
    fn context(&self) -> &B::C {
        &self.ctx
    }
    fn nstates(&self) -> usize {
        self.n
    }
    fn nout(&self) -> usize {
        self.n
    }
    fn nparams(&self) -> usize {
        0
    }
}

impl<'a, B: Backend> OdeEquationsRef<'a> for Equations<B> {
    type Mass = Mass<'a, B>;
    type Rhs = Rhs<'a, B>;
    type Root = UnitCallable<B::M>;
    type Init = Init<'a, B>;
    type Out = UnitCallable<B::M>;
    type Reset = UnitCallable<B::M>;
}

impl<B: Backend> OdeEquations for Equations<B> {
    fn rhs(&self) -> Rhs<'_, B> {
        Rhs(self)
    }

    fn mass(&self) -> Option<Mass<'_, B>> {
        if self.mass.borrow().is_identity() {
            None
        } else {
            Some(Mass(self))
        }
    }

    fn init(&self) -> Init<'_, B> {
        Init(self)
    }

    fn set_params(&mut self, p: &B::V) {
        debug_assert_eq!(p.len(), 0, "the adapted problems have no diffsol parameters");
        self.p = p.clone();
    }

    fn get_params(&self, p: &mut B::V) {
        p.copy_from(&self.p);
    }
}

thread_local! {
    /// LU factorisations made by [`CountingLu`] on this thread.
    static LU_FACTORS: Cell<usize> = const { Cell::new(0) };
    /// Solves with a factorisation made by [`CountingLu`] on this thread.
    static LU_SOLVES: Cell<usize> = const { Cell::new(0) };
}

/// `(factorisations, solves)` made by [`CountingLu`] on this thread so far. The stepper
/// takes the difference around each call into diffsol (diffsol builds its linear solvers
/// with `Default`, so there is no handle to pass a counter through).
pub(crate) fn lu_counts() -> (usize, usize) {
    (LU_FACTORS.with(Cell::get), LU_SOLVES.with(Cell::get))
}

/// The backend's dense LU (`NalgebraLU`, partial pivoting, or `FaerLU`, full pivoting),
/// counting factorisations and solves.
pub struct CountingLu<B: Backend>(B::Lu);

impl<B: Backend> Default for CountingLu<B> {
    fn default() -> Self {
        Self(B::Lu::default())
    }
}

impl<B: Backend> diffsol_la::LinearSolver<B::M> for CountingLu<B> {
    fn set_linearisation<C: LaLinearOp<V = B::V, T = f64, M = B::M, C = B::C>>(&mut self, op: &C) {
        LU_FACTORS.with(|c| c.set(c.get() + 1));
        self.0.set_linearisation(op);
    }

    fn set_sparsity<C: LaLinearOp<V = B::V, T = f64, M = B::M, C = B::C>>(&mut self, op: &C) {
        self.0.set_sparsity(op);
    }

    fn solve_in_place(&self, b: &mut B::V) -> Result<(), diffsol::LaError> {
        LU_SOLVES.with(|c| c.set(c.get() + 1));
        self.0.solve_in_place(b)
    }

    fn solve_transpose_in_place(&self, b: &mut B::V) -> Result<(), diffsol::LaError> {
        LU_SOLVES.with(|c| c.set(c.get() + 1));
        self.0.solve_transpose_in_place(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::diffsol::backend::{Faer, FaerSparse, Nalgebra};
    use diffsol::Matrix as _;

    /// The Jacobian storage the adapter gives backend `B` for `p`.
    fn storage<B: Backend>(p: &dyn OdeProblem) -> Storage {
        let solver = if B::SPARSE { crate::LinearSolver::Sparse } else { crate::LinearSolver::Dense };
        Storage::resolve(&p.jacobian_structure(), solver, p.dim())
    }

    /// Entry `(i, j)` of a diffsol matrix of any backend (zero outside its pattern).
    fn entry<M: diffsol::Matrix<T = f64>>(m: &M, i: usize, j: usize) -> f64 {
        let (idx, vals) = m.triplet_iter();
        idx.zip(vals).find(|&((r, c), _)| (r, c) == (i, j)).map_or(0.0, |(_, v)| v)
    }

    /// f(y) = (y0 y1, -y1^2): J = [[y1, y0], [0, -2 y1]]. No analytic Jacobian, so the
    /// adapter's finite differences are exercised.
    struct Quad;
    impl OdeProblem for Quad {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[0] * y[1];
            dy[1] = -y[1] * y[1];
        }
    }

    #[test]
    fn rhs_jacobian_and_products_are_counted_and_correct() {
        rhs_jacobian_and_products::<Nalgebra>();
        rhs_jacobian_and_products::<Faer>();
        rhs_jacobian_and_products::<FaerSparse>();
    }

    fn rhs_jacobian_and_products<B: Backend>() {
        let sl = B::slice;
        let eqn = Equations::<B>::new(Box::new(Quad), OwnedMass::Identity, &[1.0, 2.0], storage::<B>(&Quad));
        let ctx = B::C::default();
        let x = B::V::from_vec(vec![1.5, -0.5], ctx.clone());
        let mut y = B::V::zeros(2, ctx.clone());
        eqn.rhs().call_inplace(&x, 0.0, &mut y);
        assert_eq!(sl(&y), &[-0.75, -0.25]);
        let mut jac = B::M::new_from_sparsity(2, 2, eqn.rhs().jacobian_sparsity(), ctx.clone());
        eqn.rhs().jacobian_inplace(&x, 0.0, &mut jac);
        let exact = [[-0.5, 1.5], [0.0, 1.0]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((entry(&jac, i, j) - exact[i][j]).abs() < 1e-6, "({i},{j})");
            }
        }
        // 1 + (1 for f0 + 2 columns) RHS calls, one Jacobian.
        assert_eq!((eqn.rhs_evals(), eqn.jac_evals()), (4, 1));
        let v = B::V::from_vec(vec![1.0, 1.0], ctx);
        eqn.rhs().jac_mul_inplace(&x, 0.0, &v, &mut y);
        assert!((sl(&y)[0] - 1.0).abs() < 1e-6 && (sl(&y)[1] - 1.0).abs() < 1e-6, "{:?}", sl(&y));
        assert_eq!(eqn.rhs_evals(), 6);
        assert!(eqn.mass().is_none());
    }

    #[test]
    fn mass_matrix_is_copied_and_checked() {
        mass_matrix::<Nalgebra>();
        mass_matrix::<Faer>();
        mass_matrix::<FaerSparse>();
    }

    fn mass_matrix<B: Backend>() {
        let d = [1.0, 0.0];
        let m = OwnedMass::from_problem(MassMatrix::Diagonal(&d), 2).unwrap();
        assert!(m.is_algebraic(1) && !m.is_algebraic(0));
        let eqn = Equations::<B>::new(Box::new(Quad), m, &[1.0, 2.0], storage::<B>(&Quad));
        let ctx = B::C::default();
        let mut out = B::V::from_vec(vec![1.0, 1.0], ctx.clone());
        eqn.mass().unwrap().gemv_inplace(&B::V::from_vec(vec![3.0, 4.0], ctx), 0.0, 2.0, &mut out);
        assert_eq!(B::slice(&out), &[5.0, 2.0]);
        let mass = eqn.mass().unwrap();
        let mut full = B::M::new_from_sparsity(2, 2, mass.sparsity(), B::C::default());
        mass.matrix_inplace(0.0, &mut full);
        assert_eq!([entry(&full, 0, 0), entry(&full, 1, 1), entry(&full, 0, 1)], [1.0, 0.0, 0.0]);
        // A general matrix whose zero-diagonal row is coupled is not semi-explicit.
        let dense = DenseMatrix::from_rows(&[&[1.0, 1.0], &[1.0, 0.0]]);
        assert!(OwnedMass::from_problem(MassMatrix::Dense(&dense), 2).is_err());
        assert!(OwnedMass::from_problem(MassMatrix::Diagonal(&[1.0]), 2).is_err());
    }
}
