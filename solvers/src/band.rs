//! Banded storage and a banded LU with partial pivoting, for Jacobians whose
//! nonzeros lie within `lower` sub- and `upper` super-diagonals (a chain of blocks,
//! a 1-D discretisation). The layout is LAPACK's for `dgbtrf`: column `j` holds
//! rows `j - upper ..= j + lower` at offsets `lower + upper + i - j` of a column of
//! `2 lower + upper + 1` entries, the first `lower` of which take the fill-in of the
//! row interchanges. Factorisation costs `O(n lower (lower + upper))` and storage
//! `O(n (2 lower + upper))`, instead of `O(n³)` and `O(n²)`.
//!
//! The algorithm is the unblocked one of LAPACK's `dgbtf2` and `dgbtrs` (Anderson et
//! al., LAPACK Users' Guide, 3rd ed., SIAM 1999, section 4.3.2), written out here
//! because faer has no banded factorisation.

/// The arithmetic the band factorisation needs: real for the Rosenbrock, BDF and
/// radau5 real systems, complex for radau5's complex one.
pub trait BandScalar:
    Copy
    + PartialEq
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::SubAssign
    + std::ops::MulAssign
{
    /// Zero.
    const ZERO: Self;
    /// One.
    const ONE: Self;
    /// The size used to choose pivots (`|re| + |im|` for complex, as LAPACK's
    /// `cabs1`).
    fn magnitude(self) -> f64;
}

impl BandScalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn magnitude(self) -> f64 {
        self.abs()
    }
}

impl BandScalar for faer::c64 {
    const ZERO: Self = faer::c64::new(0.0, 0.0);
    const ONE: Self = faer::c64::new(1.0, 0.0);
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// The band of a matrix: how many sub- and super-diagonals may be nonzero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Band {
    /// Sub-diagonals.
    pub lower: usize,
    /// Super-diagonals.
    pub upper: usize,
}

impl Band {
    /// Entries stored per column (the band plus `lower` rows of fill-in).
    #[must_use]
    pub fn column_len(self) -> usize {
        2 * self.lower + self.upper + 1
    }

    /// Where entry `(i, j)` is stored, or `None` outside the band.
    #[inline]
    #[must_use]
    pub fn offset(self, i: usize, j: usize) -> Option<usize> {
        (i + self.upper >= j && i <= j + self.lower).then(|| j * self.column_len() + self.lower + self.upper + i - j)
    }

    /// The rows of column `j` inside the band of an `n`-row matrix.
    #[must_use]
    pub fn rows(self, j: usize, n: usize) -> std::ops::Range<usize> {
        j.saturating_sub(self.upper)..(j + self.lower + 1).min(n)
    }
}

/// Factorises the `n × n` band matrix `ab` in place; `ipiv[j]` is the row swapped
/// with row `j`. A zero pivot leaves that column as it is (the caller checks the
/// pivots and reports the matrix singular).
pub fn factor<T: BandScalar>(band: Band, n: usize, ab: &mut [T], ipiv: &mut [usize]) {
    let (kl, ku, ld) = (band.lower, band.upper, band.column_len());
    let kv = kl + ku;
    let mut ju = 0usize;
    for j in 0..n {
        let km = kl.min(n - 1 - j);
        let col = j * ld + kv;
        let mut jp = 0;
        let mut best = ab[col].magnitude();
        for r in 1..=km {
            let v = ab[col + r].magnitude();
            if v > best {
                best = v;
                jp = r;
            }
        }
        ipiv[j] = j + jp;
        if ab[col + jp] == T::ZERO {
            continue;
        }
        ju = ju.max((j + ku + jp).min(n - 1));
        if jp != 0 {
            for c in j..=ju {
                let base = c * ld + kv - c;
                ab.swap(base + j, base + j + jp);
            }
        }
        if km > 0 {
            let inv = T::ONE / ab[col];
            for r in 1..=km {
                ab[col + r] *= inv;
            }
            for c in j + 1..=ju {
                let base = c * ld + kv - c;
                let a = ab[base + j];
                if a != T::ZERO {
                    for r in 1..=km {
                        let l = ab[col + r];
                        ab[base + j + r] -= l * a;
                    }
                }
            }
        }
    }
}

/// Solves `A x = b` in place with the factorisation of [`factor`].
pub fn solve<T: BandScalar>(band: Band, n: usize, ab: &[T], ipiv: &[usize], b: &mut [T]) {
    let (kl, ld) = (band.lower, band.column_len());
    let kv = kl + band.upper;
    if kl > 0 {
        for j in 0..n.saturating_sub(1) {
            let l = ipiv[j];
            if l != j {
                b.swap(l, j);
            }
            let bj = b[j];
            if bj != T::ZERO {
                let col = j * ld + kv;
                for r in 1..=kl.min(n - 1 - j) {
                    b[j + r] -= ab[col + r] * bj;
                }
            }
        }
    }
    for j in (0..n).rev() {
        let col = j * ld + kv;
        b[j] = b[j] / ab[col];
        let bj = b[j];
        if bj != T::ZERO {
            for i in j.saturating_sub(kv)..j {
                b[i] -= ab[col + i - j] * bj;
            }
        }
    }
}

/// The parity of the row interchanges: `true` for an odd number.
#[must_use]
pub fn odd_permutation(ipiv: &[usize]) -> bool {
    ipiv.iter().enumerate().filter(|&(j, &p)| p != j).count() % 2 == 1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random band matrix (diagonal not dominant, so that pivoting is
    /// exercised), its product with a known `x`, and the solve recovering `x`: the
    /// residual is at rounding level for several shapes, including the extremes
    /// `lower = 0` (upper triangular) and bands as wide as the matrix.
    #[test]
    fn solves_band_systems_with_pivoting() {
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (n, kl, ku) in [(1, 0, 0), (6, 1, 1), (9, 3, 1), (12, 2, 4), (7, 0, 2), (5, 4, 4), (40, 3, 1)] {
            let band = Band { lower: kl, upper: ku };
            let mut ab = vec![0.0; n * band.column_len()];
            let mut dense = vec![vec![0.0; n]; n];
            for j in 0..n {
                for i in band.rows(j, n) {
                    let v = rnd() + if i == j { 0.01 } else { 0.0 };
                    ab[band.offset(i, j).unwrap()] = v;
                    dense[i][j] = v;
                }
            }
            let x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.25).collect();
            let mut b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum()).collect();
            let mut ipiv = vec![0; n];
            factor(band, n, &mut ab, &mut ipiv);
            solve(band, n, &ab, &ipiv, &mut b);
            let err = b.iter().zip(&x).map(|(a, e)| (a - e).abs()).fold(0.0, f64::max);
            assert!(err < 1e-9, "n {n} kl {kl} ku {ku}: error {err:e}");
            assert!(band.offset(0, ku + 1).is_none() && (kl + 1 >= n || band.offset(kl + 1, 0).is_none()));
        }
        // Complex: (A + i B) x = b with a known complex x.
        use faer::c64;
        let (n, band) = (11, Band { lower: 2, upper: 1 });
        let mut ab = vec![c64::new(0.0, 0.0); n * band.column_len()];
        let mut dense = vec![vec![c64::new(0.0, 0.0); n]; n];
        for j in 0..n {
            for i in band.rows(j, n) {
                let v = c64::new(rnd(), rnd());
                ab[band.offset(i, j).unwrap()] = v;
                dense[i][j] = v;
            }
        }
        let x: Vec<c64> = (0..n).map(|i| c64::new(1.0, 0.5 * i as f64)).collect();
        let mut b: Vec<c64> =
            (0..n).map(|i| (0..n).fold(c64::new(0.0, 0.0), |acc, j| acc + dense[i][j] * x[j])).collect();
        let mut ipiv = vec![0; n];
        factor(band, n, &mut ab, &mut ipiv);
        solve(band, n, &ab, &ipiv, &mut b);
        let err = b.iter().zip(&x).map(|(a, e)| (*a - *e).norm()).fold(0.0, f64::max);
        assert!(err < 1e-9, "complex: error {err:e}");
    }
}
