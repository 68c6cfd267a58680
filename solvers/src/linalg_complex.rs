//! A reusable partial-pivoting LU factorisation of a complex `n × n` matrix.
//!
//! The complex counterpart of [`crate::linalg::Lu`]: faer's in-place partial-pivoting
//! LU for [`c64`] above [`SMALL_SOLVE`] unknowns and the direct one of
//! `small_lu` below, with the matrix, the permutations and faer's scratch
//! memory allocated once at construction, so that refactorising and solving in a step loop
//! allocate nothing. Used by Radau IIA, whose simplified Newton iteration decouples
//! into one real and one complex linear system per iteration.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{MatMut, MatRef, Par};

pub use faer::c64;

use crate::band;
use crate::linalg::{Singular, Storage};
use crate::small_lu::{self, SMALL_SOLVE};
use crate::sparse::SparseLu;

/// A partial-pivoting LU factorisation of a complex `n × n` matrix stored column by
/// column, with all work space allocated at construction.
pub struct ComplexLu {
    n: usize,
    /// Dense, banded ([`crate::band`]) or sparse ([`crate::sparse`]).
    storage: Storage,
    /// The factors of a sparse matrix (they are not stored in place).
    sparse: Option<SparseLu<c64>>,
    lu: Vec<c64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: MemBuffer,
    /// Solve scratch for `n <= SMALL_SOLVE`.
    work: Vec<c64>,
    /// Reciprocal pivots of the small-matrix factorisation.
    dinv: Vec<c64>,
    factored: bool,
}

impl std::fmt::Debug for ComplexLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ComplexLu").field("dim", &self.n).field("factored", &self.factored).finish()
    }
}

impl ComplexLu {
    /// Work space for `n × n` factorisations.
    #[must_use]
    pub fn new(n: usize) -> Self {
        let req = factor::lu_in_place_scratch::<usize, c64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, c64>(n, 1, Par::Seq));
        Self {
            n,
            storage: Storage::Dense,
            sparse: None,
            lu: vec![c64::new(0.0, 0.0); n * n],
            perm: vec![0; n],
            perm_inv: vec![0; n],
            stack: MemBuffer::new(req),
            work: vec![c64::new(0.0, 0.0); n],
            dinv: vec![c64::new(0.0, 0.0); n],
            factored: false,
        }
    }

    /// Work space for `n × n` factorisations of matrices stored as `storage` says
    /// (the layout of [`crate::linalg::DenseMatrix::with_storage`]).
    #[must_use]
    pub fn with_storage(n: usize, storage: &Storage) -> Self {
        if *storage == Storage::Dense {
            return Self::new(n);
        }
        let mut lu = Self::new(0);
        lu.n = n;
        lu.lu = vec![c64::new(0.0, 0.0); storage.len(n)];
        lu.perm = vec![0; n];
        if let Storage::Sparse(p) = storage {
            lu.sparse = Some(SparseLu::new(p.clone()));
        }
        lu.storage = storage.clone();
        lu
    }

    /// Where entry `(i, j)` is stored in [`ComplexLu::matrix_mut`] (`None`: outside
    /// the structure).
    #[must_use]
    pub fn offset(&self, i: usize, j: usize) -> Option<usize> {
        self.storage.offset(self.n, i, j)
    }

    /// Mutable access to the storage of the matrix to be factorised next (entry
    /// `(i, j)` at [`ComplexLu::offset`]; column-major `j * n + i` when dense): fill
    /// it, then call [`ComplexLu::factor`].
    pub fn matrix_mut(&mut self) -> &mut [c64] {
        self.factored = false;
        &mut self.lu
    }

    /// Factorises the matrix previously written through [`ComplexLu::matrix_mut`].
    ///
    /// # Errors
    /// [`Singular`] when a pivot is zero or the matrix holds NaN/infinity.
    pub fn factor(&mut self) -> Result<(), Singular> {
        if self.lu.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return Err(Singular);
        }
        if let Some(sparse) = &mut self.sparse {
            sparse.factor(&self.lu)?;
            self.factored = true;
            return Ok(());
        }
        let n = self.n;
        let small = n <= SMALL_SOLVE;
        if let Storage::Band(b) = self.storage {
            band::factor(b, n, &mut self.lu, &mut self.perm);
        } else if small {
            small_lu::factor(n, &mut self.lu, &mut self.perm, &mut self.perm_inv, &mut self.dinv);
        } else {
            let stack = MemStack::new(&mut self.stack);
            let mat = MatMut::from_column_major_slice_mut(&mut self.lu, n, n);
            let _ = factor::lu_in_place(mat, &mut self.perm, &mut self.perm_inv, Par::Seq, stack, Default::default());
        }
        for i in 0..n {
            let d = self.lu[self.offset(i, i).unwrap_or(0)];
            if (d.re == 0.0 && d.im == 0.0) || !(d.re.is_finite() && d.im.is_finite()) {
                return Err(Singular);
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place (`b` becomes `x`) with the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut [c64]) {
        debug_assert!(self.factored, "solve before factor");
        debug_assert_eq!(b.len(), self.n);
        let n = self.n;
        if let Some(sparse) = &mut self.sparse {
            sparse.solve_in_place(b);
            return;
        }
        if let Storage::Band(shape) = self.storage {
            band::solve(shape, n, &self.lu, &self.perm, b);
            return;
        }
        if n <= SMALL_SOLVE {
            small_lu::solve(n, &self.lu, &self.perm, &self.dinv, &mut self.work, b);
            return;
        }
        let lu = MatRef::from_column_major_slice(&self.lu, n, n);
        let perm = faer::perm::PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let stack = MemStack::new(&mut self.stack);
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        solve::solve_in_place(lu, lu, perm, rhs, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul(a: &[c64], n: usize, x: &[c64]) -> Vec<c64> {
        let mut y = vec![c64::new(0.0, 0.0); n];
        for j in 0..n {
            for i in 0..n {
                y[i] += a[j * n + i] * x[j];
            }
        }
        y
    }

    #[test]
    fn solves_a_complex_system_with_pivoting() {
        // Zero (0,0) entry forces a row swap; genuinely complex entries.
        let n = 3;
        let rows = [
            [c64::new(0.0, 0.0), c64::new(2.0, 1.0), c64::new(1.0, -1.0)],
            [c64::new(1.0, 0.5), c64::new(1.0, 0.0), c64::new(0.0, 2.0)],
            [c64::new(3.0, -2.0), c64::new(0.0, 1.0), c64::new(1.0, 0.0)],
        ];
        let mut a = vec![c64::new(0.0, 0.0); n * n];
        for i in 0..n {
            for j in 0..n {
                a[j * n + i] = rows[i][j];
            }
        }
        let x_true = [c64::new(1.0, -1.0), c64::new(-2.0, 0.5), c64::new(0.5, 3.0)];
        let mut b = mul(&a, n, &x_true);
        let mut lu = ComplexLu::new(n);
        lu.matrix_mut().copy_from_slice(&a);
        lu.factor().unwrap();
        lu.solve_in_place(&mut b);
        for (x, t) in b.iter().zip(x_true) {
            assert!((x - t).norm() < 1e-14, "{x} vs {t}");
        }
    }

    /// Writes `re + i im` (both column-major) as the matrix to factorise.
    fn set_from_parts(lu: &mut ComplexLu, re: &[f64], im: &[f64]) {
        for ((z, &r), &i) in lu.matrix_mut().iter_mut().zip(re).zip(im) {
            *z = c64::new(r, i);
        }
    }

    #[test]
    fn from_parts_and_singular() {
        // [[1+i, 2+2i], [1, 2]] has proportional columns: singular.
        let mut lu = ComplexLu::new(2);
        set_from_parts(&mut lu, &[1.0, 1.0, 2.0, 2.0], &[1.0, 0.0, 2.0, 0.0]);
        assert_eq!(lu.factor(), Err(Singular));
        set_from_parts(&mut lu, &[f64::NAN, 0.0, 0.0, 1.0], &[0.0; 4]);
        assert_eq!(lu.factor(), Err(Singular));
        // diag(1+i, 2i): x = b / diag.
        set_from_parts(&mut lu, &[1.0, 0.0, 0.0, 0.0], &[1.0, 0.0, 0.0, 2.0]);
        lu.factor().unwrap();
        let mut b = [c64::new(2.0, 0.0), c64::new(0.0, 4.0)];
        lu.solve_in_place(&mut b);
        assert!((b[0] - c64::new(1.0, -1.0)).norm() < 1e-15 && (b[1] - c64::new(2.0, 0.0)).norm() < 1e-15);
    }

    /// The direct small-matrix path (n <= SMALL_SOLVE; constant-size code for
    /// n <= 20) and faer's path (above) both solve random complex systems to a small residual, and the direct
    /// path agrees with faer's factorisation of the same matrix.
    #[test]
    fn small_path_matches_faer_and_both_solve() {
        let mut rand = crate::test_problems::uniform(0x853c_49e6_748f_ea9bu64);
        for n in (1..=21).chain([24, SMALL_SOLVE, SMALL_SOLVE + 1]) {
            let a: Vec<c64> = (0..n * n).map(|_| c64::new(rand(), rand())).collect();
            let b: Vec<c64> = (0..n).map(|_| c64::new(rand(), rand())).collect();
            let mut lu = ComplexLu::new(n);
            lu.matrix_mut().copy_from_slice(&a);
            lu.factor().unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&mut x);
            let scale = x.iter().fold(1.0f64, |m, v| m.max(v.norm()));
            for (r, bi) in mul(&a, n, &x).iter().zip(&b) {
                assert!((r - bi).norm() <= 1e-10 * scale, "n = {n}: residual {}", (r - bi).norm());
            }
            // faer on the same matrix.
            let mut f = a.clone();
            let (mut p, mut pi) = (vec![0usize; n], vec![0usize; n]);
            let mat = MatMut::from_column_major_slice_mut(&mut f, n, n);
            let _ =
                factor::lu_in_place(mat, &mut p, &mut pi, Par::Seq, MemStack::new(&mut lu.stack), Default::default());
            let mut y = b.clone();
            let fr = MatRef::from_column_major_slice(&f, n, n);
            let perm = faer::perm::PermRef::new_checked(&p, &pi, n);
            let rhs = MatMut::from_column_major_slice_mut(&mut y, n, 1);
            solve::solve_in_place(fr, fr, perm, rhs, Par::Seq, MemStack::new(&mut lu.stack));
            for (u, v) in x.iter().zip(&y) {
                assert!((u - v).norm() <= 1e-10 * scale, "n = {n}: {u} vs {v}");
            }
        }
    }
}
