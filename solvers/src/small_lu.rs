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
    const ONE: Self;
    /// Size used to choose the pivot: `|x|` for reals, `|re| + |im|` for complex
    /// numbers (LAPACK's `cabs1`, as in `izamax`).
    fn pivot_size(self) -> f64;
}

impl LuScalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn pivot_size(self) -> f64 {
        self.abs()
    }
}

impl LuScalar for c64 {
    const ZERO: Self = c64 { re: 0.0, im: 0.0 };
    const ONE: Self = c64 { re: 1.0, im: 0.0 };
    fn pivot_size(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// Calls `$f(n, args…)` with `n` a literal for every dimension up to 20, so that
/// each arm is the `#[inline(always)]` body compiled for a constant size: its loops
/// have known trip counts and are unrolled, with no bounds checks left (what
/// StaticArrays gives Julia's solvers on these problem sizes). Larger `n` takes the
/// same body with a run-time size.
macro_rules! for_fixed_sizes {
    ($f:ident, $n:expr, $($arg:expr),*) => {
        match $n {
            1 => $f(1, $($arg),*),
            2 => $f(2, $($arg),*),
            3 => $f(3, $($arg),*),
            4 => $f(4, $($arg),*),
            5 => $f(5, $($arg),*),
            6 => $f(6, $($arg),*),
            7 => $f(7, $($arg),*),
            8 => $f(8, $($arg),*),
            9 => $f(9, $($arg),*),
            10 => $f(10, $($arg),*),
            11 => $f(11, $($arg),*),
            12 => $f(12, $($arg),*),
            13 => $f(13, $($arg),*),
            14 => $f(14, $($arg),*),
            15 => $f(15, $($arg),*),
            16 => $f(16, $($arg),*),
            17 => $f(17, $($arg),*),
            18 => $f(18, $($arg),*),
            19 => $f(19, $($arg),*),
            20 => $f(20, $($arg),*),
            n => $f(n, $($arg),*),
        }
    };
}

/// In-place LU with partial pivoting (largest [`LuScalar::pivot_size`] in the
/// column, first on ties) of the column-major `n × n` matrix `a`, in faer's
/// layout and conventions: `P A = L U`, unit lower `L` below the diagonal, `U`
/// on and above it; row `i` of `P A` is row `perm[i]` of `A` and `perm_inv` is
/// its inverse. `dinv[k]` receives `1 / U[k][k]`: the column is scaled by it, and
/// the substitution multiplies by it, as LAPACK's `dgetf2` scales by the reciprocal
/// pivot (a division costs ten times a multiplication and, in the back
/// substitution, sits on the critical path: it was 40 % of the solve's time for
/// n = 8). Right-looking, one column update (an axpy) per column. A zero pivot
/// leaves its column unscaled: the caller checks the diagonal and reports the
/// matrix as singular.
pub(crate) fn factor<T: LuScalar>(n: usize, a: &mut [T], perm: &mut [usize], perm_inv: &mut [usize], dinv: &mut [T]) {
    for_fixed_sizes!(factor_sized, n, a, perm, perm_inv, dinv);
}

#[inline(always)]
fn factor_sized<T: LuScalar>(n: usize, a: &mut [T], perm: &mut [usize], perm_inv: &mut [usize], dinv: &mut [T]) {
    let (a, perm, perm_inv, dinv) = (&mut a[..n * n], &mut perm[..n], &mut perm_inv[..n], &mut dinv[..n]);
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
            dinv[k] = T::ZERO;
            continue;
        }
        let r = T::ONE / d;
        dinv[k] = r;
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lk = &mut left[k * n + k + 1..];
        for l in lk.iter_mut() {
            *l = *l * r;
        }
        for cj in right.chunks_exact_mut(n) {
            let akj = cj[k];
            // A zero in the pivot row leaves its column as it is (Hairer's DEC in
            // RADAU5 skips it too): the update of sparse Jacobians (POLLU, the
            // grinder) shrinks to their nonzeros, and a dense one pays one branch.
            if akj == T::ZERO {
                continue;
            }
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
pub(crate) fn solve<T: LuScalar>(n: usize, a: &[T], perm: &[usize], dinv: &[T], w: &mut [T], b: &mut [T]) {
    for_fixed_sizes!(solve_sized, n, a, perm, dinv, w, b);
}

#[inline(always)]
fn solve_sized<T: LuScalar>(n: usize, a: &[T], perm: &[usize], dinv: &[T], w: &mut [T], b: &mut [T]) {
    let (a, perm, dinv, w, b) = (&a[..n * n], &perm[..n], &dinv[..n], &mut w[..n], &mut b[..n]);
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
        w[j] = w[j] * dinv[j];
        let xj = w[j];
        for (wi, &u) in w[..j].iter_mut().zip(&col[..j]) {
            *wi -= u * xj;
        }
    }
    b.copy_from_slice(w);
}
