//! Partial-pivoting LU and substitution for small dense systems, real or complex.
//!
//! Below [`SMALL_SOLVE`] unknowns faer's general routines cost more in set-up
//! than the arithmetic (~5600 instructions to factorise and ~2000 to solve an
//! 8 × 8 real system, against a few hundred flops; docs/performance.md), so
//! [`crate::linalg::Lu`] and [`crate::linalg_complex::ComplexLu`] call these
//! instead. The layout is faer's (column-major, in place), so both paths share
//! the same buffers and conventions.

use faer::c64;
use std::ops::{Div, Mul, SubAssign};

/// Up to this dimension the LU types use this module instead of faer.
pub const SMALL_SOLVE: usize = 64;

/// The scalar arithmetic the factorisation needs.
pub(crate) trait LuScalar: Copy + PartialEq + Mul<Output = Self> + Div<Output = Self> + SubAssign {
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

/// In-place LU with partial pivoting (largest [`LuScalar::pivot_size`] in the
/// column, first on ties) of the column-major `n × n` matrix `a`, in faer's
/// layout and conventions: `P A = L U`, unit lower `L` below the diagonal, `U`
/// on and above it; row `i` of `P A` is row `perm[i]` of `A` and `perm_inv` is
/// its inverse. Right-looking, one column update (an axpy) per column. A zero
/// pivot leaves its column unscaled: the caller checks the diagonal and reports
/// the matrix as singular.
pub(crate) fn factor<T: LuScalar>(n: usize, a: &mut [T], perm: &mut [usize], perm_inv: &mut [usize]) {
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        let col = &a[k * n..(k + 1) * n];
        let mut p = k;
        let mut best = col[k].pivot_size();
        for (i, v) in col.iter().enumerate().skip(k + 1) {
            if v.pivot_size() > best {
                best = v.pivot_size();
                p = i;
            }
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
            perm.swap(k, p);
        }
        let d = a[k * n + k];
        if d == T::ZERO {
            continue;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lk = &mut left[k * n + k + 1..];
        for l in lk.iter_mut() {
            *l = *l / d;
        }
        for cj in right.chunks_exact_mut(n) {
            let akj = cj[k];
            for (c, &l) in cj[k + 1..].iter_mut().zip(lk.iter()) {
                *c -= l * akj;
            }
        }
    }
    for (i, &p) in perm.iter().enumerate() {
        perm_inv[p] = i;
    }
}

/// Solves `A x = b` in place from the factors of [`factor`]: `x = U⁻¹ L⁻¹ P b`
/// by column-oriented substitution. Each column update is independent work (an
/// axpy), which runs faster than the dot-product form at these sizes: its
/// chains of dependent additions cost more time than its fewer instructions
/// save (measured: 40 against 68 ns for n = 8).
pub(crate) fn solve<T: LuScalar>(n: usize, a: &[T], perm: &[usize], w: &mut [T], b: &mut [T]) {
    for (wi, &p) in w.iter_mut().zip(perm) {
        *wi = b[p];
    }
    for (j, col) in a.chunks_exact(n).enumerate() {
        let xj = w[j];
        for (wi, &l) in w[j + 1..].iter_mut().zip(&col[j + 1..]) {
            *wi -= l * xj;
        }
    }
    for (j, col) in a.chunks_exact(n).enumerate().rev() {
        w[j] = w[j] / col[j];
        let xj = w[j];
        for (wi, &u) in w[..j].iter_mut().zip(&col[..j]) {
            *wi -= u * xj;
        }
    }
    b.copy_from_slice(w);
}
