//! Partial-pivoting LU and substitution for small dense systems, real or complex.
//!
//! Below [`SMALL_SOLVE`] unknowns faer's general routines cost more in set-up
//! than the arithmetic (~5600 instructions to factorise and ~2000 to solve an
//! 8 × 8 real system, against a few hundred flops; docs/performance.md), so
//! [`crate::linalg::Lu`] and [`crate::linalg_complex::ComplexLu`] call these
//! instead. The factors are stored row-major: row swaps, eliminations and both
//! substitutions then run over contiguous memory.

use faer::c64;
use std::ops::{Add, Div, Mul, Sub, SubAssign};

/// Up to this dimension the LU types use this module instead of faer.
pub const SMALL_SOLVE: usize = 64;

/// The scalar arithmetic the factorisation needs.
pub(crate) trait LuScalar:
    Copy + PartialEq + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + SubAssign
{
    const ZERO: Self;
    /// Size used to choose the pivot: `|x|` for reals, `|re| + |im|` for complex
    /// numbers (LAPACK's `cabs1`, as in `izamax`).
    fn pivot_size(self) -> f64;
}

impl LuScalar for f64 {
    const ZERO: Self = 0.0;
    fn pivot_size(self) -> f64 {
        self.abs()
    }
}

impl LuScalar for c64 {
    const ZERO: Self = c64 { re: 0.0, im: 0.0 };
    fn pivot_size(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// LU with partial pivoting (largest [`LuScalar::pivot_size`] in the column,
/// first on ties) of the column-major `n × n` matrix `a`, written row-major into
/// `rows`: `P A = L U`, unit lower `L` below the diagonal, `U` on and above it;
/// row `i` of `P A` is row `perm[i]` of `A` and `perm_inv` is its inverse
/// (faer's conventions). A zero pivot leaves its column unscaled: the caller
/// checks the diagonal and reports the matrix as singular.
pub(crate) fn factor<T: LuScalar>(n: usize, a: &[T], rows: &mut [T], perm: &mut [usize], perm_inv: &mut [usize]) {
    for (i, row) in rows.chunks_exact_mut(n).enumerate() {
        for (r, col) in row.iter_mut().zip(a.chunks_exact(n)) {
            *r = col[i];
        }
    }
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        let mut p = k;
        let mut best = rows[k * n + k].pivot_size();
        for i in k + 1..n {
            let v = rows[i * n + k].pivot_size();
            if v > best {
                best = v;
                p = i;
            }
        }
        if p != k {
            let (top, bottom) = rows.split_at_mut(p * n);
            top[k * n..(k + 1) * n].swap_with_slice(&mut bottom[..n]);
            perm.swap(k, p);
        }
        let (top, below) = rows.split_at_mut((k + 1) * n);
        let pivot_row = &top[k * n + k..];
        let d = pivot_row[0];
        if d == T::ZERO {
            continue;
        }
        for row in below.chunks_exact_mut(n) {
            let l = row[k] / d;
            row[k] = l;
            for (r, &u) in row[k + 1..].iter_mut().zip(&pivot_row[1..]) {
                *r -= l * u;
            }
        }
    }
    for (i, &p) in perm.iter().enumerate() {
        perm_inv[p] = i;
    }
}

/// Solves `A x = b` in place from the factors of [`factor`]: `x = U⁻¹ L⁻¹ P b`
/// by row-oriented substitution (contiguous dot products, no stores in the
/// inner loop). `w` is scratch of length `n`.
pub(crate) fn solve<T: LuScalar>(n: usize, rows: &[T], perm: &[usize], w: &mut [T], b: &mut [T]) {
    for (wi, &p) in w.iter_mut().zip(perm) {
        *wi = b[p];
    }
    for (i, row) in rows.chunks_exact(n).enumerate() {
        let (done, rest) = w.split_at_mut(i);
        rest[0] -= dot(&row[..i], done);
    }
    for (i, row) in rows.chunks_exact(n).enumerate().rev() {
        let (head, done) = w.split_at_mut(i + 1);
        head[i] = (head[i] - dot(&row[i + 1..], done)) / row[i];
    }
    b.copy_from_slice(w);
}

#[inline]
fn dot<T: LuScalar>(a: &[T], b: &[T]) -> T {
    a.iter().zip(b).fold(T::ZERO, |s, (&x, &y)| s + x * y)
}
