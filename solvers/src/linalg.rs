//! Dense matrices and a reusable LU factorisation.
//!
//! The matrix type is a plain column-major buffer so that problem code does not
//! depend on a linear-algebra crate. The factorisation is a partial-pivoting LU
//! on buffers allocated once, so that refactorising in the step loop allocates
//! nothing: faer's above [`SMALL_SOLVE`] unknowns, a direct one in the same
//! layout (`small_lu`) below, where faer's set-up costs more than the arithmetic.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{MatMut, MatRef, Par};
use std::ops::{Index, IndexMut};

use crate::small_lu;

/// A square or rectangular dense matrix stored column by column.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseMatrix {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
}

impl DenseMatrix {
    /// An `nrows × ncols` matrix of zeros.
    #[must_use]
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, data: vec![0.0; nrows * ncols] }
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

    /// Column `j` as a slice.
    #[must_use]
    pub fn col(&self, j: usize) -> &[f64] {
        &self.data[j * self.nrows..(j + 1) * self.nrows]
    }

    /// Column `j` as a mutable slice.
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        &mut self.data[j * self.nrows..(j + 1) * self.nrows]
    }

    /// The column-major storage.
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
            if xj != 0.0 {
                for (o, &a) in out.iter_mut().zip(self.col(j)) {
                    *o += a * xj;
                }
            }
        }
    }

    /// The column-major storage, mutably.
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
        &self.data[j * self.nrows + i]
    }
}

impl IndexMut<(usize, usize)> for DenseMatrix {
    #[inline]
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        assert!(i < self.nrows && j < self.ncols, "index ({i}, {j}) outside a {} x {} matrix", self.nrows, self.ncols);
        &mut self.data[j * self.nrows + i]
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
    /// Work space for `n × n` factorisations.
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
        if n <= SMALL_SOLVE {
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
