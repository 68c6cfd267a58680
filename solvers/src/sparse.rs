//! Sparse storage (compressed columns) and a sparse LU through faer, for Jacobians
//! with few nonzeros per column that no narrow band holds: a chain whose ends are
//! tied together, a 2-D grid, a network of contacts.
//!
//! The problem declares the pattern once ([`SparsityPattern`], through
//! [`crate::problem::JacobianStructure::Sparse`]); the diagonal is always part of it,
//! because every iteration matrix `αM − J` has one. Matrices store the pattern's
//! values column by column, indexed by `(i, j)` like dense ones. The factorisation
//! is faer's simplicial (Gilbert–Peierls, left-looking) LU with partial pivoting
//! after a COLAMD column ordering computed once per pattern; factorising again
//! reuses the buffers of the last factorisation, so a step loop allocates only
//! when pivoting changes the fill. Finite-difference Jacobians perturb together the
//! columns that share no row (a greedy colouring of the column intersection graph,
//! Curtis, Powell and Reid 1974).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::colamd;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par};

use crate::band::Band;
use crate::error::{Result, SolverError};
use crate::linalg::{odd_parity, Singular};

/// Where the nonzeros of an `n × n` matrix may be: row indices per column, sorted,
/// the diagonal always included; and a grouping of the columns into sets that share
/// no row, for finite differences.
///
/// ```
/// use stickslip_solvers::SparsityPattern;
/// // A ring of 4 unknowns, each coupled to its two neighbours.
/// let ring = SparsityPattern::new(4, (0..4).flat_map(|i| [(i, (i + 1) % 4), ((i + 1) % 4, i)])).unwrap();
/// assert_eq!(ring.nnz(), 12); // 8 couplings and the diagonal
/// assert_eq!(ring.rows(0), &[0, 1, 3]);
/// assert!(SparsityPattern::new(4, [(4, 0)]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsityPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// The columns of each colour, colour after colour (`group_ptr` delimits them).
    group_cols: Vec<usize>,
    group_ptr: Vec<usize>,
}

impl SparsityPattern {
    /// The pattern of an `n × n` matrix with nonzeros at `entries` (`(row, column)`,
    /// in any order, repeats allowed) and on the diagonal.
    ///
    /// # Errors
    /// [`SolverError::InvalidProblem`] for an entry outside the matrix.
    pub fn new(n: usize, entries: impl IntoIterator<Item = (usize, usize)>) -> Result<Self> {
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for (i, j) in entries {
            if i >= n || j >= n {
                return Err(SolverError::InvalidProblem(format!(
                    "sparsity pattern entry ({i}, {j}) is outside a {n} x {n} matrix"
                )));
            }
            cols[j].push(i);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for mut c in cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(&c);
            col_ptr.push(row_idx.len());
        }
        let (group_cols, group_ptr) = colour_columns(n, &col_ptr, &row_idx);
        Ok(Self { n, col_ptr, row_idx, group_cols, group_ptr })
    }

    /// Every entry of the band `band` of an `n × n` matrix.
    #[must_use]
    pub fn from_band(n: usize, band: Band) -> Self {
        let entries = (0..n).flat_map(move |j| band.rows(j, n).map(move |i| (i, j)));
        Self::new(n, entries).expect("band entries lie inside the matrix")
    }

    /// The dimension `n`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The number of entries.
    #[must_use]
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The rows of column `j`, ascending.
    #[must_use]
    pub fn rows(&self, j: usize) -> &[usize] {
        &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]]
    }

    /// Where entry `(i, j)` is stored in the values, or `None` outside the pattern.
    #[inline]
    #[must_use]
    pub fn offset(&self, i: usize, j: usize) -> Option<usize> {
        let start = self.col_ptr[j];
        self.rows(j).binary_search(&i).ok().map(|k| start + k)
    }

    /// The first value of column `j` in the storage.
    #[must_use]
    pub(crate) fn col_start(&self, j: usize) -> usize {
        self.col_ptr[j]
    }

    /// The smallest band holding the pattern.
    #[must_use]
    pub fn bandwidth(&self) -> Band {
        let (mut lower, mut upper) = (0, 0);
        for j in 0..self.n {
            for &i in self.rows(j) {
                lower = lower.max(i.saturating_sub(j));
                upper = upper.max(j.saturating_sub(i));
            }
        }
        Band { lower, upper }
    }

    /// The groups of columns that share no row: a finite-difference Jacobian needs
    /// one RHS call per group.
    pub fn column_groups(&self) -> impl Iterator<Item = &[usize]> {
        self.group_ptr.windows(2).map(|w| &self.group_cols[w[0]..w[1]])
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }
}

/// Greedy colouring of the columns in natural order: each column takes the smallest
/// colour no column sharing a row with it has (Curtis, Powell and Reid's grouping;
/// optimal for a band, `lower + upper + 1` groups).
fn colour_columns(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> (Vec<usize>, Vec<usize>) {
    // The columns of each row (the transpose's pattern).
    let mut row_ptr = vec![0usize; n + 1];
    for &i in row_idx {
        row_ptr[i + 1] += 1;
    }
    for i in 0..n {
        row_ptr[i + 1] += row_ptr[i];
    }
    let mut fill = row_ptr.clone();
    let mut row_cols = vec![0usize; row_idx.len()];
    for j in 0..n {
        for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            row_cols[fill[i]] = j;
            fill[i] += 1;
        }
    }
    let mut colour = vec![usize::MAX; n];
    // `taken[c] == j` marks colour `c` as used by a neighbour of column `j`.
    let mut taken: Vec<usize> = Vec::new();
    for j in 0..n {
        for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            for &k in &row_cols[row_ptr[i]..row_ptr[i + 1]] {
                if colour[k] != usize::MAX {
                    taken[colour[k]] = j;
                }
            }
        }
        let c = (0..taken.len()).find(|&c| taken[c] != j).unwrap_or(taken.len());
        if c == taken.len() {
            taken.push(usize::MAX);
        }
        colour[j] = c;
    }
    let mut group_ptr = vec![0usize; taken.len() + 1];
    for &c in &colour {
        group_ptr[c + 1] += 1;
    }
    for c in 0..taken.len() {
        group_ptr[c + 1] += group_ptr[c];
    }
    let mut fill = group_ptr.clone();
    let mut group_cols = vec![0usize; n];
    for (j, &c) in colour.iter().enumerate() {
        group_cols[fill[c]] = j;
        fill[c] += 1;
    }
    (group_cols, group_ptr)
}

/// A sparse LU of matrices with one pattern: the column ordering computed once, the
/// factors' buffers reused from one factorisation to the next.
pub(crate) struct SparseLu<T> {
    pattern: Arc<SparsityPattern>,
    col_perm: Vec<usize>,
    col_perm_inv: Vec<usize>,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    lu: SimplicialLu<usize, T>,
    stack: MemBuffer,
}

impl<T: ComplexField + Copy + PartialEq> SparseLu<T> {
    /// Work space for factorisations of matrices with `pattern`, and its column
    /// ordering (COLAMD).
    pub(crate) fn new(pattern: Arc<SparsityPattern>) -> Self {
        let n = pattern.n;
        let req = StackReq::any_of(&[
            colamd::order_scratch::<usize>(n, n, pattern.nnz()),
            simplicial::factorize_simplicial_numeric_lu_scratch::<usize, T>(n, n),
            simplicial::solve_in_place_scratch::<usize, T>(n, 1, Par::Seq),
        ]);
        let mut stack = MemBuffer::new(req);
        let (mut col_perm, mut col_perm_inv) = (vec![0; n], vec![0; n]);
        if colamd::order(
            &mut col_perm,
            &mut col_perm_inv,
            pattern.symbolic(),
            colamd::Control::default(),
            MemStack::new(&mut stack),
        )
        .is_err()
        {
            // Out of memory in the ordering: the natural order is still correct.
            for (k, (p, q)) in col_perm.iter_mut().zip(&mut col_perm_inv).enumerate() {
                (*p, *q) = (k, k);
            }
        }
        Self {
            pattern,
            col_perm,
            col_perm_inv,
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            lu: SimplicialLu::new(),
            stack,
        }
    }

    /// Factorises the matrix whose values (in the pattern's order) are `values`.
    pub(crate) fn factor(&mut self, values: &[T]) -> std::result::Result<(), Singular> {
        let a = SparseColMatRef::new(self.pattern.symbolic(), values);
        let col_perm = faer::perm::PermRef::new_checked(&self.col_perm, &self.col_perm_inv, self.pattern.n);
        simplicial::factorize_simplicial_numeric_lu(
            &mut self.row_perm,
            &mut self.row_perm_inv,
            &mut self.lu,
            a,
            col_perm,
            MemStack::new(&mut self.stack),
        )
        .map_err(|_| Singular)?;
        // A structurally present but numerically zero pivot gives no error above.
        let u = self.lu.u_factor_unsorted();
        for j in 0..self.pattern.n {
            let d = *u.val_of_col(j).last().ok_or(Singular)?;
            if d == T::zero_impl() || !T::is_finite_impl(&d) {
                return Err(Singular);
            }
        }
        Ok(())
    }

    /// Solves with the last factorisation, in place.
    pub(crate) fn solve_in_place(&mut self, b: &mut [T]) {
        let n = self.pattern.n;
        let row_perm = faer::perm::PermRef::new_checked(&self.row_perm, &self.row_perm_inv, n);
        let col_perm = faer::perm::PermRef::new_checked(&self.col_perm, &self.col_perm_inv, n);
        self.lu.solve_in_place_with_conj(
            row_perm,
            col_perm,
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
    }
}

impl SparseLu<f64> {
    /// The sign of the determinant of the last factorised matrix: `P A Q = L U` with
    /// a unit `L`, so the sign of `U`'s pivots times the parities of `P` and `Q`.
    pub(crate) fn det_sign(&self) -> f64 {
        let u = self.lu.u_factor_unsorted();
        let negative = (0..self.pattern.n).filter(|&j| u.val_of_col(j).last().is_some_and(|&d| d < 0.0)).count();
        let odd = ((negative % 2 == 1) != odd_parity(&self.row_perm)) != odd_parity(&self.col_perm);
        if odd {
            -1.0
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{DenseMatrix, Lu};

    fn rand_fn(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// A random pattern: the diagonal, a ring, and a few far entries.
    fn pattern(n: usize, rand: &mut impl FnMut() -> f64) -> SparsityPattern {
        let far: Vec<(usize, usize)> = (0..n / 2)
            .map(|_| (((rand() + 0.5) * n as f64) as usize % n, ((rand() + 0.5) * n as f64) as usize % n))
            .collect();
        SparsityPattern::new(n, (0..n).flat_map(|i| [(i, (i + 1) % n), ((i + 1) % n, i)]).chain(far)).unwrap()
    }

    /// No two columns of a group share a row, and every column is in one group; on
    /// a band the greedy colouring reaches the optimum, `lower + upper + 1` groups.
    #[test]
    fn column_groups_share_no_row() {
        let mut rand = rand_fn(11);
        for n in [1, 2, 7, 40] {
            let p = pattern(n, &mut rand);
            let mut seen = vec![0; n];
            for g in p.column_groups() {
                let mut rows = vec![false; n];
                for &j in g {
                    seen[j] += 1;
                    for &i in p.rows(j) {
                        assert!(!rows[i], "n = {n}: row {i} twice in a group");
                        rows[i] = true;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "n = {n}");
        }
        let band = SparsityPattern::from_band(30, Band { lower: 3, upper: 1 });
        assert_eq!(band.column_groups().count(), 5);
        assert_eq!(band.bandwidth(), Band { lower: 3, upper: 1 });
    }

    /// The sparse LU solves random pivoting systems to the accuracy of the dense one
    /// (expected value: the dense partial-pivoting LU of the same matrix) and gives
    /// the same determinant sign.
    #[test]
    fn sparse_lu_matches_dense() {
        let mut rand = rand_fn(5);
        for n in [1, 3, 10, 60] {
            let p = Arc::new(pattern(n, &mut rand));
            let values: Vec<f64> = (0..p.nnz()).map(|_| rand()).collect();
            let mut dense = DenseMatrix::zeros(n, n);
            for j in 0..n {
                for (k, &i) in p.rows(j).iter().enumerate() {
                    dense[(i, j)] = values[p.col_start(j) + k];
                }
            }
            let b: Vec<f64> = (0..n).map(|_| rand()).collect();
            let mut lu = SparseLu::<f64>::new(p.clone());
            lu.factor(&values).unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&mut x);
            let mut dlu = Lu::new(n);
            dlu.factor_from(&dense).unwrap();
            let mut y = b.clone();
            dlu.solve_in_place(&mut y);
            let scale = y.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, c) in x.iter().zip(&y) {
                assert!((a - c).abs() <= 1e-10 * scale, "n = {n}: {a} vs {c}");
            }
            assert_eq!(lu.det_sign(), dlu.det_sign(), "n = {n}");
        }
    }

    #[test]
    fn a_zero_pivot_is_singular() {
        let p = Arc::new(SparsityPattern::new(2, [(0, 1), (1, 0)]).unwrap());
        // [[1, 2], [2, 4]] in column order (0,0), (1,0), (0,1), (1,1).
        let mut lu = SparseLu::<f64>::new(p);
        assert_eq!(lu.factor(&[1.0, 2.0, 2.0, 4.0]), Err(Singular));
        assert_eq!(lu.factor(&[f64::NAN, 0.0, 0.0, 1.0]), Err(Singular));
        assert!(lu.factor(&[0.0, 1.0, 1.0, 0.0]).is_ok());
    }
}
