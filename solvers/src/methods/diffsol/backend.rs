//! The dense linear-algebra backends of diffsol that the adapters run on, as one trait
//! over diffsol's matrix type, so that the adapters are written once.
//!
//! | backend | matrix | vector | LU |
//! |---|---|---|---|
//! | [`Nalgebra`] (default, as diffsol's README and examples) | `NalgebraMat<f64>` | `NalgebraVec<f64>` | `NalgebraLU<f64>` (partial pivoting) |
//! | [`Faer`] | `FaerMat<f64>` | `FaerVec<f64>` | `FaerLU<f64>` (full pivoting) |
//!
//! Both store a vector as an `n x 1` column-major matrix (one batch lane), so the
//! adapters read and write plain slices through [`Backend::slice`] and
//! [`Backend::column_mut`] and never copy element by element.

use diffsol::{
    Context, DefaultDenseMatrix, DenseMatrix, FaerContext, FaerLU, FaerMat, FaerVec, Matrix, MatrixCommon,
    NalgebraContext, NalgebraLU, NalgebraMat, NalgebraVec, Vector, VectorCommon,
};

use super::cell::{FaerCell, NalgebraCell, SolverCell};
use crate::options::DiffsolBackend;

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Nalgebra {}
    impl Sealed for super::Faer {}
}

/// A diffsol backend: its matrix, vector, context and dense LU types (sealed: the two
/// dense backends diffsol ships are the only implementations).
pub trait Backend: sealed::Sealed + Sized + 'static {
    /// Which backend this is.
    const KIND: DiffsolBackend;
    /// diffsol's context type.
    type C: Context;
    /// diffsol's vector type.
    type V: Vector<T = f64, C = Self::C> + DefaultDenseMatrix<M = Self::M>;
    /// diffsol's dense matrix type.
    type M: DenseMatrix<T = f64, V = Self::V, C = Self::C>;
    /// diffsol's dense LU for this matrix type.
    type Lu: diffsol_la::LinearSolver<Self::M>;
    /// diffsol's problem and the solver borrowing it, in one self-referential cell.
    #[doc(hidden)]
    type Cell: SolverCell<Self>;

    /// The entries of a vector with one batch lane.
    fn slice(v: &Self::V) -> &[f64];
    /// The entries of a vector with one batch lane, mutably.
    fn slice_mut(v: &mut Self::V) -> &mut [f64];
    /// Column `j` of a dense matrix, mutably.
    fn column_mut(m: &mut Self::M, j: usize) -> &mut [f64];
}

/// diffsol's nalgebra backend (`NalgebraMat<f64>`, `NalgebraLU<f64>`).
#[derive(Debug, Clone, Copy)]
pub struct Nalgebra;

/// diffsol's faer backend (`FaerMat<f64>`, `FaerLU<f64>`).
#[derive(Debug, Clone, Copy)]
pub struct Faer;

impl Backend for Nalgebra {
    const KIND: DiffsolBackend = DiffsolBackend::Nalgebra;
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
    fn column_mut(m: &mut Self::M, j: usize) -> &mut [f64] {
        let n = m.nrows();
        &mut m.inner_mut().as_mut_slice()[j * n..(j + 1) * n]
    }
}

impl Backend for Faer {
    const KIND: DiffsolBackend = DiffsolBackend::Faer;
    type C = FaerContext;
    type V = FaerVec<f64>;
    type M = FaerMat<f64>;
    type Lu = FaerLU<f64>;
    type Cell = FaerCell;

    fn slice(v: &Self::V) -> &[f64] {
        v.inner().col_as_slice(0)
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        v.inner_mut().col_as_slice_mut(0)
    }
    fn column_mut(m: &mut Self::M, j: usize) -> &mut [f64] {
        m.inner_mut().col_as_slice_mut(j)
    }
}
