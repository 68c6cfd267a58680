//! Dense, banded and sparse matrices and a reusable LU factorisation.
//!
//! The matrix type is a plain column-major buffer so that problem code does not
//! depend on a linear-algebra crate. It is stored dense or, for a problem that
//! declares a structure ([`crate::problem::JacobianStructure`]), in LAPACK's band
//! layout ([`crate::band`]) or as the values of a sparsity pattern
//! ([`crate::sparse`]); problems write entries by index either way, so the same
//! Jacobian code fills all three. A write outside the structure is not lost
//! silently: it is recorded ([`DenseMatrix::outside_structure`]) and the method
//! stops with a typed error. The factorisation is a partial-pivoting LU on buffers
//! allocated once, so that refactorising in the step loop allocates nothing: faer's
//! dense LU above [`SMALL_SOLVE`] unknowns, a direct one in the same layout
//! (`small_lu`) below, where faer's set-up costs more than the arithmetic; the band
//! LU of [`crate::band`]; faer's sparse LU ([`crate::sparse`]).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{MatMut, MatRef, Par};
use std::ops::{Index, IndexMut};

use crate::band::{self, Band};
use crate::options::LinearSolver;
use crate::problem::{JacobianStructure, MassMatrix, OdeProblem};
use crate::small_lu;
use crate::sparse::{SparseLu, SparsityPattern};

/// The largest dimension of a dense iteration matrix a method will allocate (134 MB
/// per matrix): beyond it a problem must declare a banded or sparse structure.
pub const MAX_DENSE_DIM: usize = 4096;

/// Refuses dense `n × n` matrices beyond [`MAX_DENSE_DIM`] before they are allocated
/// (an allocation failure would abort the process).
///
/// `remedy` says what would let the caller run the problem (the message ends with it).
///
/// # Errors
/// [`crate::SolverError::InvalidProblem`] saying what it would cost.
pub fn check_dense_size(n: usize, who: &str, remedy: &str) -> crate::Result<()> {
    if n > MAX_DENSE_DIM {
        return Err(crate::SolverError::InvalidProblem(format!(
            "{who} would hold dense {n} x {n} matrices ({:.0} MB each); the limit is {MAX_DENSE_DIM} unknowns \
             ({remedy})",
            (n as f64).powi(2) * 8.0 / 1e6
        )));
    }
    Ok(())
}

/// How an `n × n` matrix is stored: every entry, a band, or a sparsity pattern.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Storage {
    /// Column-major, every entry.
    #[default]
    Dense,
    /// LAPACK's band layout ([`crate::band`]).
    Band(Band),
    /// The values of a pattern, column by column ([`crate::sparse`]).
    Sparse(Arc<SparsityPattern>),
}

impl Storage {
    /// The storage a method uses for a problem of dimension `n` declaring
    /// `structure`, when the caller asks for `solver`: the declared structure
    /// (`Auto`), or converted (a band as a pattern, a pattern's bandwidth as a band,
    /// anything as dense). A band so wide that it would hold more than the dense
    /// matrix is stored dense.
    #[must_use]
    pub fn resolve(structure: &JacobianStructure, solver: LinearSolver, n: usize) -> Self {
        let band = |b: Band| if 2 * b.lower + b.upper < n { Self::Band(b) } else { Self::Dense };
        match (solver, structure) {
            (LinearSolver::Dense, _) | (LinearSolver::Auto | LinearSolver::Banded, JacobianStructure::Dense) => {
                Self::Dense
            }
            (LinearSolver::Auto | LinearSolver::Banded, &JacobianStructure::Banded { lower, upper }) => {
                band(Band { lower, upper })
            }
            (LinearSolver::Banded, JacobianStructure::Sparse(p)) => band(p.bandwidth()),
            (LinearSolver::Auto | LinearSolver::Sparse, JacobianStructure::Sparse(p)) => Self::Sparse(p.clone()),
            (LinearSolver::Sparse, &JacobianStructure::Banded { lower, upper }) => {
                Self::Sparse(Arc::new(SparsityPattern::from_band(n, Band { lower, upper })))
            }
            (LinearSolver::Sparse, JacobianStructure::Dense) => {
                Self::Sparse(Arc::new(SparsityPattern::from_band(n, Band { lower: n, upper: n })))
            }
        }
    }

    /// The storage for `problem` with `solver`, checked: a declared pattern of the
    /// problem's dimension, a dense matrix within [`MAX_DENSE_DIM`], a dense mass
    /// matrix inside the structure (the iteration matrix `αM - J` is stored in it).
    /// `uses_structure` names the caller's setting that would use a declared
    /// structure, for the refusal of a problem that declares one and is too large
    /// for the dense storage `solver` asks for.
    ///
    /// # Errors
    /// [`crate::SolverError::InvalidProblem`] naming what does not fit.
    pub fn for_problem<P: OdeProblem + ?Sized>(
        problem: &P,
        solver: LinearSolver,
        who: &str,
        uses_structure: &str,
    ) -> crate::Result<Self> {
        let n = problem.dim();
        let structure = problem.jacobian_structure();
        if let JacobianStructure::Sparse(p) = &structure {
            if p.dim() != n {
                return Err(crate::SolverError::InvalidProblem(format!(
                    "the declared sparsity pattern is {0} x {0} for a problem of dimension {n}",
                    p.dim()
                )));
            }
        }
        let storage = Self::resolve(&structure, solver, n);
        // A dense declaration stored sparse is a full pattern: as large as dense.
        if storage == Self::Dense || structure == JacobianStructure::Dense {
            let remedy = match (&structure, solver) {
                (JacobianStructure::Dense, _) => {
                    format!(
                        "declare a banded or sparse Jacobian structure for larger problems; {uses_structure} uses it"
                    )
                }
                (_, LinearSolver::Dense) => format!("the problem declares a structure: {uses_structure} takes it"),
                // Only a declared band as wide as the matrix resolves to dense here.
                _ => "the declared band is as wide as the matrix; linear_solver=sparse stores it as a pattern".into(),
            };
            check_dense_size(n, who, &remedy)?;
        }
        // (A dense mass matrix of the wrong size is the method's own error to report.)
        if let (false, MassMatrix::Dense(m)) = (storage == Self::Dense, problem.mass()) {
            if m.nrows() != n || m.ncols() != n {
                return Ok(storage);
            }
            for j in 0..n {
                for i in 0..n {
                    if m[(i, j)] != 0.0 && storage.offset(n, i, j).is_none() {
                        return Err(crate::SolverError::InvalidProblem(format!(
                            "the mass matrix has a nonzero at ({i}, {j}), outside the Jacobian's declared {}",
                            storage.describe()
                        )));
                    }
                }
            }
        }
        Ok(storage)
    }

    /// [`Self::for_problem`] for the crate's own methods, whose `linear_solver=auto`
    /// uses a declared structure.
    ///
    /// # Errors
    /// As [`Self::for_problem`].
    pub fn for_own_method<P: OdeProblem + ?Sized>(problem: &P, solver: LinearSolver) -> crate::Result<Self> {
        Self::for_problem(problem, solver, "this method", "linear_solver=auto")
    }

    /// The number of values stored for an `n × n` matrix.
    #[must_use]
    pub fn len(&self, n: usize) -> usize {
        match self {
            Self::Dense => n * n,
            Self::Band(b) => n * b.column_len(),
            Self::Sparse(p) => p.nnz(),
        }
    }

    /// Where entry `(i, j)` of an `n × n` matrix is stored, `None` outside the
    /// structure.
    #[inline]
    #[must_use]
    pub fn offset(&self, n: usize, i: usize, j: usize) -> Option<usize> {
        match self {
            Self::Dense => Some(j * n + i),
            Self::Band(b) => b.offset(i, j),
            Self::Sparse(p) => p.offset(i, j),
        }
    }

    /// The structure in words, for error messages.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Self::Dense => "dense storage".to_string(),
            Self::Band(b) => format!("band ({} below, {} above the diagonal)", b.lower, b.upper),
            Self::Sparse(p) => format!("sparsity pattern ({} entries)", p.nnz()),
        }
    }
}

/// A matrix stored column by column: dense, or (square only) banded or sparse.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseMatrix {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
    storage: Storage,
    /// Target of writes outside the structure (their value is dropped).
    spill: f64,
    /// The first entry written outside the structure since the last check.
    outside: Option<(usize, usize)>,
}

impl DenseMatrix {
    /// An `nrows × ncols` matrix of zeros.
    #[must_use]
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, data: vec![0.0; nrows * ncols], storage: Storage::Dense, spill: 0.0, outside: None }
    }

    /// An `n × n` band matrix of zeros with `band.lower` sub- and `band.upper`
    /// super-diagonals (and room for an LU's fill-in).
    #[must_use]
    pub fn banded(n: usize, band: Band) -> Self {
        Self::with_storage(n, &Storage::Band(band))
    }

    /// An `n × n` matrix of zeros stored as `storage` says.
    #[must_use]
    pub fn with_storage(n: usize, storage: &Storage) -> Self {
        Self {
            nrows: n,
            ncols: n,
            data: vec![0.0; storage.len(n)],
            storage: storage.clone(),
            spill: 0.0,
            outside: None,
        }
    }

    /// An `n × n` matrix of zeros stored as `structure` declares.
    #[must_use]
    pub fn with_structure(n: usize, structure: &JacobianStructure) -> Self {
        Self::with_storage(n, &Storage::resolve(structure, LinearSolver::Auto, n))
    }

    /// How the matrix is stored.
    #[must_use]
    pub fn storage(&self) -> &Storage {
        &self.storage
    }

    /// The band, for banded storage.
    #[must_use]
    pub fn band(&self) -> Option<Band> {
        match self.storage {
            Storage::Band(b) => Some(b),
            _ => None,
        }
    }

    /// Whether every entry is stored.
    #[must_use]
    pub fn is_dense(&self) -> bool {
        self.storage == Storage::Dense
    }

    /// Where entry `(i, j)` is stored in [`DenseMatrix::as_slice`], `None` outside
    /// the structure.
    #[inline]
    #[must_use]
    pub fn offset(&self, i: usize, j: usize) -> Option<usize> {
        self.storage.offset(self.nrows, i, j)
    }

    /// The first entry written outside the structure since the last call (and
    /// forgets it): a Jacobian that does not fit the structure its problem declared.
    pub fn outside_structure(&mut self) -> Option<(usize, usize)> {
        self.outside.take()
    }

    /// The `n × n` identity.
    #[must_use]
    pub fn identity(n: usize) -> Self {
        let mut m = Self::zeros(n, n);
        for i in 0..n {
            m[(i, i)] = 1.0;
        }
        m
    }

    /// Builds a matrix from rows (convenient for tests and small constant matrices).
    ///
    /// # Panics
    /// If the rows have different lengths.
    #[must_use]
    pub fn from_rows(rows: &[&[f64]]) -> Self {
        let nrows = rows.len();
        let ncols = rows.first().map_or(0, |r| r.len());
        let mut m = Self::zeros(nrows, ncols);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), ncols, "ragged rows");
            for (j, &v) in r.iter().enumerate() {
                m[(i, j)] = v;
            }
        }
        m
    }

    /// Number of rows.
    #[must_use]
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    #[must_use]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Sets every entry to zero.
    pub fn fill_zero(&mut self) {
        self.data.fill(0.0);
    }

    /// The stored entries of column `j` (every row for dense storage; for banded
    /// storage the band's layout, [`crate::band`]; the pattern's rows of the column
    /// for sparse storage, [`SparsityPattern::rows`]).
    #[must_use]
    pub fn col(&self, j: usize) -> &[f64] {
        &self.data[self.col_range(j)]
    }

    /// The stored entries of column `j`, mutably (see [`DenseMatrix::col`]; zeroing
    /// them zeroes the column in any storage).
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        let r = self.col_range(j);
        &mut self.data[r]
    }

    fn col_range(&self, j: usize) -> std::ops::Range<usize> {
        match &self.storage {
            Storage::Dense => j * self.nrows..(j + 1) * self.nrows,
            Storage::Band(b) => j * b.column_len()..(j + 1) * b.column_len(),
            Storage::Sparse(p) => p.col_start(j)..p.col_start(j + 1),
        }
    }

    /// The storage, column by column (its layout depends on the storage).
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// `out = self * x`.
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.ncols);
        debug_assert_eq!(out.len(), self.nrows);
        out.fill(0.0);
        for (j, &xj) in x.iter().enumerate() {
            if xj == 0.0 {
                continue;
            }
            match &self.storage {
                Storage::Dense => {
                    for (o, &a) in out.iter_mut().zip(self.col(j)) {
                        *o += a * xj;
                    }
                }
                Storage::Band(b) => {
                    for i in b.rows(j, self.nrows) {
                        out[i] += self.data[b.offset(i, j).unwrap_or(0)] * xj;
                    }
                }
                Storage::Sparse(p) => {
                    for (&i, &a) in p.rows(j).iter().zip(self.col(j)) {
                        out[i] += a * xj;
                    }
                }
            }
        }
    }

    /// The storage, mutably (its layout depends on the storage).
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// The largest absolute entry (0 for an empty matrix).
    #[must_use]
    pub fn max_abs(&self) -> f64 {
        self.data.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    }

    fn as_faer(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data, self.nrows, self.ncols)
    }

    fn as_faer_mut(&mut self) -> MatMut<'_, f64> {
        MatMut::from_column_major_slice_mut(&mut self.data, self.nrows, self.ncols)
    }
}

impl Index<(usize, usize)> for DenseMatrix {
    type Output = f64;
    /// # Panics
    /// On an index outside the matrix (always checked: a row index past `nrows`
    /// would otherwise land silently in the next column).
    #[inline]
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        assert!(i < self.nrows && j < self.ncols, "index ({i}, {j}) outside a {} x {} matrix", self.nrows, self.ncols);
        match self.storage {
            Storage::Dense => &self.data[j * self.nrows + i],
            _ => self.offset(i, j).map_or(&0.0, |k| &self.data[k]),
        }
    }
}

impl IndexMut<(usize, usize)> for DenseMatrix {
    /// An entry outside the structure of a banded or sparse matrix is recorded
    /// ([`DenseMatrix::outside_structure`]) and what is written to it is dropped.
    #[inline]
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        assert!(i < self.nrows && j < self.ncols, "index ({i}, {j}) outside a {} x {} matrix", self.nrows, self.ncols);
        match self.storage {
            Storage::Dense => &mut self.data[j * self.nrows + i],
            _ => match self.offset(i, j) {
                Some(k) => &mut self.data[k],
                None => {
                    self.outside.get_or_insert((i, j));
                    self.spill = 0.0;
                    &mut self.spill
                }
            },
        }
    }
}

/// Whether the permutation `p` (`p[k]` is the image of `k`) is odd: `n` minus its
/// number of cycles, each counted at its smallest index.
pub(crate) fn odd_parity(p: &[usize]) -> bool {
    let mut cycles = 0usize;
    for i in 0..p.len() {
        let mut j = p[i];
        while j > i {
            j = p[j];
        }
        if j == i {
            cycles += 1;
        }
    }
    (p.len() - cycles) % 2 == 1
}

/// The factorisation failed: a pivot was zero or not finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singular;

/// A partial-pivoting LU factorisation of an `n × n` matrix, with all work space
/// allocated at construction so that `factor` and `solve` never allocate.
pub struct Lu {
    lu: DenseMatrix,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: MemBuffer,
    /// Scratch of length `n` for the small-matrix solve.
    work: Vec<f64>,
    /// Reciprocal pivots of the small-matrix factorisation.
    dinv: Vec<f64>,
    /// The factors of a sparse matrix (they are not stored in place).
    sparse: Option<SparseLu<f64>>,
    factored: bool,
}

pub use crate::small_lu::SMALL_SOLVE;

impl std::fmt::Debug for Lu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lu").field("dim", &self.dim()).field("factored", &self.factored).finish()
    }
}

impl Lu {
    /// Work space for `n × n` factorisations of matrices stored as `storage` says.
    #[must_use]
    pub fn with_storage(n: usize, storage: &Storage) -> Self {
        if *storage == Storage::Dense {
            return Self::new(n);
        }
        let mut lu = Self::new(0);
        lu.lu = DenseMatrix::with_storage(n, storage);
        lu.perm = vec![0; n];
        if let Storage::Sparse(p) = storage {
            lu.sparse = Some(SparseLu::new(p.clone()));
        }
        lu
    }

    /// Work space for `n × n` dense factorisations.
    #[must_use]
    pub fn new(n: usize) -> Self {
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        Self {
            lu: DenseMatrix::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            stack: MemBuffer::new(req),
            work: vec![0.0; n],
            dinv: vec![0.0; n],
            sparse: None,
            factored: false,
        }
    }

    /// Dimension.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.lu.nrows
    }

    /// Mutable access to the matrix to be factorised next: fill it, then call
    /// [`Lu::factor`]. Saves a copy compared with passing a matrix in.
    pub fn matrix_mut(&mut self) -> &mut DenseMatrix {
        self.factored = false;
        &mut self.lu
    }

    /// Factorises the matrix previously written through [`Lu::matrix_mut`].
    ///
    /// # Errors
    /// [`Singular`] when a pivot is zero or the matrix holds NaN/infinity.
    pub fn factor(&mut self) -> Result<(), Singular> {
        if !crate::stepper::all_finite(&self.lu.data) {
            return Err(Singular);
        }
        if let Some(sparse) = &mut self.sparse {
            sparse.factor(&self.lu.data)?;
            self.factored = true;
            return Ok(());
        }
        let stack = MemStack::new(&mut self.stack);
        let (mat, perm, perm_inv) = (&mut self.lu, &mut self.perm, &mut self.perm_inv);
        let n = mat.nrows;
        if let Some(b) = mat.band() {
            band::factor(b, n, &mut mat.data, perm);
        } else if n <= SMALL_SOLVE {
            small_lu::factor(n, &mut mat.data, perm, perm_inv, &mut self.dinv);
        } else {
            let _ = factor::lu_in_place(mat.as_faer_mut(), perm, perm_inv, Par::Seq, stack, Default::default());
        }
        for i in 0..n {
            let d = self.lu[(i, i)];
            if d == 0.0 || !d.is_finite() {
                return Err(Singular);
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Copies `a` in and factorises it.
    ///
    /// # Errors
    /// [`Singular`] as for [`Lu::factor`].
    pub fn factor_from(&mut self, a: &DenseMatrix) -> Result<(), Singular> {
        debug_assert_eq!(a.nrows, self.lu.nrows);
        self.lu.data.copy_from_slice(&a.data);
        self.factor()
    }

    /// The sign (`1.0` or `-1.0`) of the determinant of the last factorised matrix:
    /// the signs of `U`'s pivots times the parity of the row permutation (radau5's
    /// test for a real eigenvalue beyond its pole, `radau5/mod.rs`).
    #[must_use]
    pub fn det_sign(&self) -> f64 {
        debug_assert!(self.factored, "det_sign before factor");
        if let Some(sparse) = &self.sparse {
            return sparse.det_sign();
        }
        let n = self.lu.nrows;
        let negative = (0..n).filter(|&i| self.lu[(i, i)] < 0.0).count() % 2 == 1;
        // The band LU records row interchanges, the dense one a permutation.
        let odd = if self.lu.band().is_some() { band::odd_permutation(&self.perm) } else { odd_parity(&self.perm) };
        if negative == odd {
            1.0
        } else {
            -1.0
        }
    }

    /// Solves `A x = b` in place (`b` becomes `x`) with the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        debug_assert!(self.factored, "solve before factor");
        let n = self.lu.nrows;
        if let Some(sparse) = &mut self.sparse {
            sparse.solve_in_place(b);
            return;
        }
        if let Some(shape) = self.lu.band() {
            band::solve(shape, n, &self.lu.data, &self.perm, b);
            return;
        }
        if n <= SMALL_SOLVE {
            small_lu::solve(n, &self.lu.data, &self.perm, &self.dinv, &mut self.work, b);
            return;
        }
        let lu = self.lu.as_faer();
        let perm = faer::perm::PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let stack = MemStack::new(&mut self.stack);
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        solve::solve_in_place(lu, lu, perm, rhs, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A problem of dimension `n` that declares `structure` (only the declaration is used).
    struct Declared(usize, JacobianStructure);
    impl OdeProblem for Declared {
        fn dim(&self) -> usize {
            self.0
        }
        fn rhs(&self, _: f64, _: &[f64], dy: &mut [f64]) {
            dy.fill(0.0);
        }
        fn jacobian_structure(&self) -> JacobianStructure {
            self.1.clone()
        }
    }

    fn refusal(n: usize, structure: JacobianStructure, solver: LinearSolver) -> String {
        match Storage::for_problem(&Declared(n, structure), solver, "m", "setting=s") {
            Err(crate::SolverError::InvalidProblem(m)) => m,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_refusal_of_dense_storage_names_what_would_take_the_problem() {
        let n = MAX_DENSE_DIM + 1;
        let diagonal = JacobianStructure::Banded { lower: 0, upper: 0 };
        // Declared but forced dense: the caller's setting takes it, nothing to declare.
        let m = refusal(n, diagonal.clone(), LinearSolver::Dense);
        assert!(m.contains("declares a structure: setting=s takes it") && !m.contains("declare a"), "{m}");
        assert_eq!(
            Storage::for_problem(&Declared(n, diagonal), LinearSolver::Auto, "m", "s"),
            Ok(Storage::Band(Band { lower: 0, upper: 0 }))
        );
        // Nothing declared: declare a structure.
        let m = refusal(n, JacobianStructure::Dense, LinearSolver::Auto);
        assert!(m.contains("declare a banded or sparse Jacobian structure"), "{m}");
        // A band as wide as the matrix resolves to dense: the pattern is the way out.
        let wide = JacobianStructure::Banded { lower: n, upper: n };
        assert!(refusal(n, wide, LinearSolver::Auto).contains("linear_solver=sparse"));
        // Within the limit every one of them is stored.
        assert_eq!(
            Storage::for_problem(&Declared(8, JacobianStructure::Dense), LinearSolver::Auto, "m", "s"),
            Ok(Storage::Dense)
        );
    }

    #[test]
    fn determinant_sign_counts_pivots_and_row_swaps() {
        // det [[0, 1], [1, 0]] = -1 (one row swap, positive pivots); det [[2, 0], [0, -3]] = -6;
        // det [[0, 2, 0], [0, 0, 3], [1, 0, 0]] = 6 (a 3-cycle: an even permutation).
        let cases: [(&[&[f64]], f64); 3] = [
            (&[&[0.0, 1.0], &[1.0, 0.0]], -1.0),
            (&[&[2.0, 0.0], &[0.0, -3.0]], -1.0),
            (&[&[0.0, 2.0, 0.0], &[0.0, 0.0, 3.0], &[1.0, 0.0, 0.0]], 1.0),
        ];
        for (rows, sign) in cases {
            let a = DenseMatrix::from_rows(rows);
            let mut lu = Lu::new(a.nrows());
            lu.factor_from(&a).unwrap();
            assert_eq!(lu.det_sign(), sign, "{rows:?}");
        }
    }

    #[test]
    fn solves_a_small_system_with_pivoting() {
        // Needs a row swap: zero in the (0,0) position.
        let a = DenseMatrix::from_rows(&[&[0.0, 2.0, 1.0], &[1.0, 1.0, 0.0], &[3.0, 0.0, 1.0]]);
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        a.mul_vec(&x_true, &mut b);
        let mut lu = Lu::new(3);
        lu.factor_from(&a).unwrap();
        lu.solve_in_place(&mut b);
        for (x, t) in b.iter().zip(x_true) {
            assert!((x - t).abs() < 1e-14, "{x} vs {t}");
        }
    }

    /// The direct small-matrix solve agrees with faer's on random, pivoting
    /// systems: every size with its own constant-size code (1 to 20), the first
    /// run-time size (21), the largest small one and the first of faer's.
    #[test]
    fn small_solve_matches_faer() {
        let mut rand = crate::test_problems::uniform(0x2545_f491_4f6c_dd1du64);
        for n in (1..=21).chain([SMALL_SOLVE, SMALL_SOLVE + 1]) {
            let mut a = DenseMatrix::zeros(n, n);
            for v in a.as_mut_slice() {
                *v = rand();
            }
            let b: Vec<f64> = (0..n).map(|_| rand()).collect();
            let mut lu = Lu::new(n);
            lu.factor_from(&a).unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&mut x);
            // faer's own factorisation and solve of the same system.
            let mut y = b.clone();
            let mut f = a.clone();
            let (mut fp, mut fpi) = (vec![0usize; n], vec![0usize; n]);
            let _ = factor::lu_in_place(
                f.as_faer_mut(),
                &mut fp,
                &mut fpi,
                Par::Seq,
                MemStack::new(&mut lu.stack),
                Default::default(),
            );
            let perm = faer::perm::PermRef::new_checked(&fp, &fpi, n);
            let stack = MemStack::new(&mut lu.stack);
            let f = f.as_faer();
            solve::solve_in_place(f, f, perm, MatMut::from_column_major_slice_mut(&mut y, n, 1), Par::Seq, stack);
            let scale = y.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (p, q) in x.iter().zip(&y) {
                assert!((p - q).abs() <= 1e-12 * scale, "n = {n}: {p} vs {q}");
            }
            let mut r = vec![0.0; n];
            a.mul_vec(&x, &mut r);
            for (ri, bi) in r.iter().zip(&b) {
                assert!((ri - bi).abs() <= 1e-10 * scale, "n = {n}: residual {}", ri - bi);
            }
        }
    }

    /// The direct small-matrix factorisation agrees with faer's (same pivots on
    /// random matrices, factors to rounding).
    #[test]
    fn small_factor_matches_faer() {
        let mut rand = crate::test_problems::uniform(0x9e37_79b9_7f4a_7c15u64);
        for n in (1..=21).chain([SMALL_SOLVE]) {
            let mut a = DenseMatrix::zeros(n, n);
            for v in a.as_mut_slice() {
                *v = rand();
            }
            let mut lu = Lu::new(n);
            lu.factor_from(&a).unwrap();
            let mut f = a.clone();
            let (mut perm, mut perm_inv) = (vec![0; n], vec![0; n]);
            let stack = MemStack::new(&mut lu.stack);
            let _ = factor::lu_in_place(f.as_faer_mut(), &mut perm, &mut perm_inv, Par::Seq, stack, Default::default());
            assert_eq!(lu.perm, perm, "n = {n}");
            assert_eq!(lu.perm_inv, perm_inv, "n = {n}");
            let scale = f.as_slice().iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (p, q) in lu.lu.as_slice().iter().zip(f.as_slice()) {
                assert!((p - q).abs() <= 1e-11 * scale, "n = {n}: {p} vs {q}");
            }
        }
    }

    #[test]
    fn reports_singular_matrix() {
        let a = DenseMatrix::from_rows(&[&[1.0, 2.0], &[2.0, 4.0]]);
        let mut lu = Lu::new(2);
        assert_eq!(lu.factor_from(&a), Err(Singular));
        let nan = DenseMatrix::from_rows(&[&[f64::NAN, 0.0], &[0.0, 1.0]]);
        assert_eq!(lu.factor_from(&nan), Err(Singular));
    }
}
