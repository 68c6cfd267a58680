//! The linear-algebra backends of diffsol that the adapters and the native driver run
//! on, as one trait over diffsol's matrix type, so that both are written once.
//!
//! | backend | matrix | vector | LU |
//! |---|---|---|---|
//! | [`Nalgebra`] (default, as diffsol's README and examples) | `NalgebraMat<f64>` | `NalgebraVec<f64>` | `NalgebraLU<f64>` (partial pivoting) |
//! | [`Faer`] | `FaerMat<f64>` | `FaerVec<f64>` | `FaerLU<f64>` (full pivoting) |
//! | [`FaerSparse`] (what diffsol's users take for large sparse problems) | `FaerSparseMat<f64>` | `FaerVec<f64>` | `FaerSparseLU<f64>` (faer's sparse LU) |
//!
//! Every backend stores a vector as an `n x 1` column-major matrix (one batch lane), so
//! the adapters read and write plain slices through [`Backend::slice`]. Our copy of a
//! matrix is stored as [`Backend::SPARSE`] says (dense for the dense backends, the
//! problem's pattern for the sparse one) and copied into diffsol's by
//! [`Backend::copy_matrix`], column by column or value by value, never through
//! diffsol's element-wise setters.

use diffsol::{
    Context, DefaultDenseMatrix, FaerContext, FaerLU, FaerMat, FaerSparseLU, FaerSparseMat, FaerVec, Matrix,
    NalgebraContext, NalgebraLU, NalgebraMat, NalgebraVec, Vector, VectorCommon,
};
use diffsol_la::MatrixSparsity;

use super::cell::{FaerCell, FaerSparseCell, NalgebraCell, SolverCell};
use crate::linalg::{DenseMatrix, Storage};
use crate::options::DiffsolBackend;

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Nalgebra {}
    impl Sealed for super::Faer {}
    impl Sealed for super::FaerSparse {}
}

/// A diffsol backend: its matrix, vector, context and LU types (sealed: the backends
/// diffsol ships are the only implementations).
pub trait Backend: sealed::Sealed + Sized + 'static {
    /// Which backend this is.
    const KIND: DiffsolBackend;
    /// Whether diffsol's matrices are sparse (then they hold a pattern we give them).
    const SPARSE: bool;
    /// diffsol's context type.
    type C: Context;
    /// diffsol's vector type.
    type V: Vector<T = f64, C = Self::C> + DefaultDenseMatrix;
    /// diffsol's matrix type.
    type M: Matrix<T = f64, V = Self::V, C = Self::C>;
    /// diffsol's LU for this matrix type.
    type Lu: diffsol_la::LinearSolver<Self::M>;
    /// diffsol's problem and the solver borrowing it, in one self-referential cell.
    #[doc(hidden)]
    type Cell: SolverCell<Self>;

    /// The entries of a vector with one batch lane.
    fn slice(v: &Self::V) -> &[f64];
    /// The entries of a vector with one batch lane, mutably.
    fn slice_mut(v: &mut Self::V) -> &mut [f64];
    /// diffsol's sparsity for matrices stored as `storage` (`None` for the dense
    /// backends, whose matrices hold every entry).
    fn sparsity(storage: &Storage) -> Option<<Self::M as Matrix>::Sparsity>;
    /// Copies `src` into diffsol's `dst`, which has the same shape (dense) or was made
    /// from [`Backend::sparsity`] of `src`'s storage (sparse).
    fn copy_matrix(src: &DenseMatrix, dst: &mut Self::M);
}

/// diffsol's nalgebra backend (`NalgebraMat<f64>`, `NalgebraLU<f64>`).
#[derive(Debug, Clone, Copy)]
pub struct Nalgebra;

/// diffsol's faer backend (`FaerMat<f64>`, `FaerLU<f64>`).
#[derive(Debug, Clone, Copy)]
pub struct Faer;

/// diffsol's sparse faer backend (`FaerSparseMat<f64>`, `FaerSparseLU<f64>`).
#[derive(Debug, Clone, Copy)]
pub struct FaerSparse;

impl Backend for Nalgebra {
    const KIND: DiffsolBackend = DiffsolBackend::Nalgebra;
    const SPARSE: bool = false;
    type C = NalgebraContext;
    type V = NalgebraVec<f64>;
    type M = NalgebraMat<f64>;
    type Lu = NalgebraLU<f64>;
    type Cell = NalgebraCell;

    fn slice(v: &Self::V) -> &[f64] {
        v.inner().as_slice()
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        v.inner_mut().as_mut_slice()
    }
    fn sparsity(_: &Storage) -> Option<<Self::M as Matrix>::Sparsity> {
        None
    }
    fn copy_matrix(src: &DenseMatrix, dst: &mut Self::M) {
        debug_assert!(src.is_dense());
        dst.inner_mut().as_mut_slice().copy_from_slice(src.as_slice());
    }
}

/// The entries of a faer vector (one column), shared by the dense and sparse faer backends.
fn faer_slice(v: &FaerVec<f64>) -> &[f64] {
    v.inner().col_as_slice(0)
}

/// The entries of a faer vector, mutable.
fn faer_slice_mut(v: &mut FaerVec<f64>) -> &mut [f64] {
    v.inner_mut().col_as_slice_mut(0)
}

impl Backend for Faer {
    const KIND: DiffsolBackend = DiffsolBackend::Faer;
    const SPARSE: bool = false;
    type C = FaerContext;
    type V = FaerVec<f64>;
    type M = FaerMat<f64>;
    type Lu = FaerLU<f64>;
    type Cell = FaerCell;

    fn slice(v: &Self::V) -> &[f64] {
        faer_slice(v)
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        faer_slice_mut(v)
    }
    fn sparsity(_: &Storage) -> Option<<Self::M as Matrix>::Sparsity> {
        None
    }
    fn copy_matrix(src: &DenseMatrix, dst: &mut Self::M) {
        debug_assert!(src.is_dense());
        let m = dst.inner_mut();
        for j in 0..src.ncols() {
            m.col_as_slice_mut(j).copy_from_slice(src.col(j));
        }
    }
}

impl Backend for FaerSparse {
    const KIND: DiffsolBackend = DiffsolBackend::FaerSparse;
    const SPARSE: bool = true;
    type C = FaerContext;
    type V = FaerVec<f64>;
    type M = FaerSparseMat<f64>;
    type Lu = FaerSparseLU<f64>;
    type Cell = FaerSparseCell;

    fn slice(v: &Self::V) -> &[f64] {
        faer_slice(v)
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        faer_slice_mut(v)
    }
    fn sparsity(storage: &Storage) -> Option<<Self::M as Matrix>::Sparsity> {
        let Storage::Sparse(p) = storage else { return None };
        let entries = (0..p.dim()).flat_map(|j| p.rows(j).iter().map(move |&i| (i, j))).collect();
        Some(
            <<Self::M as Matrix>::Sparsity as MatrixSparsity<Self::M>>::try_from_indices(p.dim(), p.dim(), entries)
                .expect("a sparsity pattern's entries are valid indices"),
        )
    }
    fn copy_matrix(src: &DenseMatrix, dst: &mut Self::M) {
        // diffsol's matrix has the pattern of `src` (made from it by `sparsity`), but
        // entries are matched by index, not by position, so no ordering is assumed.
        let m = &mut dst.inner_mut()[0];
        let (symbolic, values) = m.parts_mut();
        for j in 0..symbolic.ncols() {
            for pos in symbolic.col_range(j) {
                values[pos] = src[(symbolic.row_idx()[pos], j)];
            }
        }
    }
}
