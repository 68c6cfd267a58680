//! The weighted root-mean-square norm used for every error test.

use crate::linalg::DenseMatrix;

/// Per-component weights `1 / (atol_i + rtol * max(|y_i|, |z_i|))`, as in Hairer's
/// codes (the larger of the old and new state, so that a component passing
/// through zero is not over-weighted).
#[derive(Debug, Clone)]
pub struct ErrorWeights {
    rtol: f64,
    atol: Vec<f64>,
    w: Vec<f64>,
}

impl ErrorWeights {
    /// Weights for tolerances `rtol` and per-component `atol`.
    #[must_use]
    pub fn new(rtol: f64, atol: Vec<f64>) -> Self {
        let n = atol.len();
        Self { rtol, atol, w: vec![0.0; n] }
    }

    /// Recomputes the weights from two states.
    pub fn update(&mut self, y: &[f64], z: &[f64]) {
        debug_assert!(y.len() == self.w.len() && z.len() == self.w.len());
        let rtol = self.rtol;
        for (((w, &a), &yi), &zi) in self.w.iter_mut().zip(&self.atol).zip(y).zip(z) {
            *w = 1.0 / (a + rtol * yi.abs().max(zi.abs()));
        }
    }

    /// `sqrt(mean((e_i w_i)^2))`.
    #[must_use]
    pub fn wrms(&self, e: &[f64]) -> f64 {
        wrms(e, &self.w)
    }

    /// Caps each weight at `1 / floor_i` where `floor_i > 0`: the least scale a
    /// component's error may be measured against ([`rounding_floor`]).
    pub fn apply_floor(&mut self, floor: &[f64]) {
        for (w, &fl) in self.w.iter_mut().zip(floor) {
            if fl > 0.0 {
                *w = w.min(1.0 / fl);
            }
        }
    }

    /// The weights themselves.
    #[must_use]
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// The relative tolerance.
    #[must_use]
    pub fn rtol(&self) -> f64 {
        self.rtol
    }
}

/// The rounding floor of each algebraic component (0 for the others and where
/// `J_ii = 0`). An algebraic component is fixed by an equation whose terms are of
/// size `Σ_j |J_ij y_j|`; evaluated in floating point it carries a rounding error of
/// about `u` times that, i.e. `u Σ_j |J_ij y_j| / |J_ii|` in `y_i`. Ten times that is
/// the least scale an error or Newton test may demand (Hairer's `10u/rtol` bound on
/// `κ`, for the rounding a component inherits from the others): ROBER-DAE's `y3` from
/// `0 = y1 + y2 + y3 - 1` at rtol 1e-12 has a tolerance of 2.6e-18 against a rounding
/// of 1.1e-16, which no step size can meet.
pub fn rounding_floor(jac: &DenseMatrix, y: &[f64], algebraic: &[bool], floor: &mut [f64]) {
    let n = y.len();
    for (i, fl) in floor.iter_mut().enumerate() {
        let jii = if algebraic[i] { jac[(i, i)].abs() } else { 0.0 };
        *fl = if jii > 0.0 {
            let s: f64 = (0..n).map(|j| (jac[(i, j)] * y[j]).abs()).sum();
            10.0 * f64::EPSILON * s / jii
        } else {
            0.0
        };
    }
}

/// `sqrt(mean((e_i w_i)^2))`; zero for an empty vector.
#[must_use]
pub fn wrms(e: &[f64], w: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    let s: f64 = e.iter().zip(w).map(|(e, w)| (e * w) * (e * w)).sum();
    (s / e.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrms_of_constant_ratio_is_that_ratio() {
        // e_i w_i = 0.5 for all i, so the RMS is exactly 0.5.
        let mut w = ErrorWeights::new(1e-3, vec![1e-6; 3]);
        let y = [1.0, -2.0, 4.0];
        w.update(&y, &y);
        let e: Vec<f64> = y.iter().map(|v| 0.5 * (1e-6 + 1e-3 * v.abs())).collect();
        assert!((w.wrms(&e) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn an_algebraic_weight_is_capped_at_the_rounding_of_its_equation() {
        // ROBER-DAE's rows at a point of the run: two differential rows and the
        // conservation law 0 = y1 + y2 + y3 - 1, whose terms sum to |y1| + |y2| + |y3|.
        let y = [0.999_977, 2.0e-5, 2.5e-6];
        let mut jac = DenseMatrix::zeros(3, 3);
        jac[(0, 0)] = -0.04;
        jac[(1, 1)] = -1e4;
        for j in 0..3 {
            jac[(2, j)] = 1.0;
        }
        let mut floor = [0.0; 3];
        rounding_floor(&jac, &y, &[false, false, true], &mut floor);
        let expected = 10.0 * f64::EPSILON * (y[0] + y[1] + y[2]);
        assert_eq!(floor[..2], [0.0, 0.0]);
        assert!((floor[2] - expected).abs() <= 1e-15 * expected);
        // At rtol 1e-12, atol 1e-16 the scale of y3 (2.6e-18) is below the floor
        // (2.2e-15): its weight is capped there, the others are untouched.
        let mut w = ErrorWeights::new(1e-12, vec![1e-22, 1e-32, 1e-16]);
        w.update(&y, &y);
        let before = w.weights().to_vec();
        w.apply_floor(&floor);
        assert_eq!(w.weights()[..2], before[..2]);
        assert_eq!(w.weights()[2], 1.0 / floor[2]);
        assert!(before[2] > w.weights()[2]);
        // An algebraic row with J_ii = 0 gets no floor.
        jac[(2, 2)] = 0.0;
        rounding_floor(&jac, &y, &[false, false, true], &mut floor);
        assert_eq!(floor[2], 0.0);
    }
}
