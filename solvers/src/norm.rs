//! The weighted root-mean-square norm used for every error test.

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
}
