//! Dense and banded matrices and a reusable LU factorisation.
//!
//! The matrix type is a plain column-major buffer so that problem code does not
//! depend on a linear-algebra crate. It is stored dense or, for a problem that
//! declares a banded Jacobian ([`crate::problem::JacobianStructure`]), in LAPACK's
//! band layout ([`crate::band`]); problems write entries by index either way, so
//! the same Jacobian code fills both. A write outside the band is not lost silently:
//! it is recorded ([`DenseMatrix::outside_band`]) and the method stops with a typed
//! error. The factorisation is a partial-pivoting LU
//! on buffers allocated once, so that refactorising in the step loop allocates
//! nothing: faer's above [`SMALL_SOLVE`] unknowns, a direct one in the same
//! layout (`small_lu`) below, where faer's set-up costs more than the arithmetic.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{MatMut, MatRef, Par};
use std::ops::{Index, IndexMut};

use crate::band::{self, Band};
use crate::problem::JacobianStructure;
use crate::small_lu;

/// The largest dimension of a dense iteration matrix a method will allocate (134 MB
/// per matrix): beyond it a problem must declare a banded structure.
pub const MAX_DENSE_DIM: usize = 4096;

/// Refuses dense `n × n` matrices beyond [`MAX_DENSE_DIM`] before they are allocated
/// (an allocation failure would abort the process).
///
/// # Errors
/// [`crate::SolverError::InvalidProblem`] saying what it would cost.
pub fn check_dense_size(n: usize, who: &str) -> crate::Result<()> {
    if n > MAX_DENSE_DIM {
        return Err(crate::SolverError::InvalidProblem(format!(
            "{who} would hold dense {n} x {n} matrices ({:.0} MB each); the limit is {MAX_DENSE_DIM} unknowns \
             (declare a banded Jacobian structure for larger problems)",
            (n as f64).powi(2) * 8.0 / 1e6
        )));
    }
    Ok(())
}

/// A matrix stored column by column, dense or (square only) banded.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseMatrix {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
    band: Option<Band>,
    /// Target of writes outside the band (their value is dropped).
    spill: f64,
    /// The first entry written outside the band since the last check.
    outside: Option<(usize, usize)>,
}

impl DenseMatrix {
    /// An `nrows × ncols` matrix of zeros.
    #[must_use]
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, data: vec![0.0; nrows * ncols], band: None, spill: 0.0, outside: None }
    }

    /// An `n × n` band matrix of zeros with `band.lower` sub- and `band.upper`
    /// super-diagonals (and room for an LU's fill-in).
    #[must_use]
    pub fn banded(n: usize, band: Band) -> Self {
        Self { nrows: n, ncols: n, data: vec![0.0; n * band.column_len()], band: Some(band), spill: 0.0, outside: None }
    }

    /// An `n × n` matrix of zeros stored as `structure` says.
    #[must_use]
    pub fn with_structure(n: usize, structure: JacobianStructure) -> Self {
        match structure.band(n) {
            Some(b) => Self::banded(n, b),
            None => Self::zeros(n, n),
        }
    }

    /// The band, for banded storage.
    #[must_use]
    pub fn band(&self) -> Option<Band> {
        self.band
    }

    /// The first entry written outside the band since the last call (and forgets it):
    /// a Jacobian that does not fit the structure its problem declared.
    pub fn outside_band(&mut self) -> Option<(usize, usize)> {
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
    /// storage the band's layout, [`crate::band`]).
    #[must_use]
    pub fn col(&self, j: usize) -> &[f64] {
        let len = self.band.map_or(self.nrows, Band::column_len);
        &self.data[j * len..(j + 1) * len]
    }

    /// The stored entries of column `j`, mutably (see [`DenseMatrix::col`]; zeroing
    /// them zeroes the column in either storage).
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        let len = self.band.map_or(self.nrows, Band::column_len);
        &mut self.data[j * len..(j + 1) * len]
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
            match self.band {
                None => {
                    for (o, &a) in out.iter_mut().zip(self.col(j)) {
                        *o += a * xj;
                    }
                }
                Some(b) => {
                    for i in b.rows(j, self.nrows) {
                        out[i] += self.data[b.offset(i, j).unwrap_or(0)] * xj;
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
        match self.band {
            None => &self.data[j * self.nrows + i],
            Some(b) => b.offset(i, j).map_or(&0.0, |k| &self.data[k]),
        }
    }
}

impl IndexMut<(usize, usize)> for DenseMatrix {
    /// An entry outside the band of a banded matrix is recorded
    /// ([`DenseMatrix::outside_band`]) and what is written to it is dropped.
    #[inline]
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        assert!(i < self.nrows && j < self.ncols, "index ({i}, {j}) outside a {} x {} matrix", self.nrows, self.ncols);
        match self.band {
            None => &mut self.data[j * self.nrows + i],
            Some(b) => match b.offset(i, j) {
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
    factored: bool,
}

pub use crate::small_lu::SMALL_SOLVE;

impl std::fmt::Debug for Lu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lu").field("dim", &self.dim()).field("factored", &self.factored).finish()
    }
}

impl Lu {
    /// Work space for `n × n` factorisations of matrices stored as `structure` says.
    #[must_use]
    pub fn with_structure(n: usize, structure: JacobianStructure) -> Self {
        let mut lu = Self::new(if structure.band(n).is_some() { 0 } else { n });
        if let Some(b) = structure.band(n) {
            lu.lu = DenseMatrix::banded(n, b);
            lu.perm = vec![0; n];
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
        let stack = MemStack::new(&mut self.stack);
        let (mat, perm, perm_inv) = (&mut self.lu, &mut self.perm, &mut self.perm_inv);
        let n = mat.nrows;
        if let Some(b) = mat.band {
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
        let n = self.lu.nrows;
        if self.lu.band.is_some() {
            let negative = (0..n).filter(|&i| self.lu[(i, i)] < 0.0).count() % 2 == 1;
            return if negative != band::odd_permutation(&self.perm) { -1.0 } else { 1.0 };
        }
        // Parity = (n - cycles) mod 2; a cycle is counted at its smallest index.
        let mut odd = false;
        let mut cycles = 0usize;
        for i in 0..n {
            if self.lu[(i, i)] < 0.0 {
                odd = !odd;
            }
            let mut j = self.perm[i];
            while j > i {
                j = self.perm[j];
            }
            if j == i {
                cycles += 1;
            }
        }
        if (n - cycles) % 2 == 1 {
            odd = !odd;
        }
        if odd {
            -1.0
        } else {
            1.0
        }
    }

    /// Solves `A x = b` in place (`b` becomes `x`) with the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        debug_assert!(self.factored, "solve before factor");
        let n = self.lu.nrows;
        if let Some(shape) = self.lu.band {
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
