//! Significant correct digits (scd), the accuracy measure of the Bari "Test Set for
//! IVP Solvers" (Mazzia et al.): `scd = -log10(max_i |y_i - ref_i| / |ref_i|)`.
//! The one definition used by `simulate`, the studies, the benches and the
//! validation suite (`stickslip_validation` re-exports it).
//!
//! Why a maximum of relative errors: test-set components differ by many orders of
//! magnitude (ROBER's y2 is ~1e-13 at the end while y3 is ~1), and a norm of absolute
//! errors would only ever see the largest component. The relative error of each
//! component asks for digits in every component.
//!
//! A component whose reference is exactly zero has no relative error. Such a
//! component is measured by its absolute error `|y_i|` instead (as if its scale were
//! 1), so a non-zero value where zero is expected lowers scd by its own size and
//! never hides an error.

/// The largest component-wise error of `y` against `reference`: relative
/// (`|y_i - ref_i| / |ref_i|`) where `ref_i != 0`, absolute (`|y_i|`) where `ref_i == 0`.
///
/// A NaN anywhere, an empty state or states of different lengths give NaN (never
/// a spuriously good value).
#[must_use]
pub fn max_relative_error(y: &[f64], reference: &[f64]) -> f64 {
    if y.len() != reference.len() || y.is_empty() {
        return f64::NAN;
    }
    let mut worst = 0.0_f64;
    for (&yi, &ri) in y.iter().zip(reference) {
        let e = if ri == 0.0 { yi.abs() } else { (yi - ri).abs() / ri.abs() };
        if e.is_nan() {
            return f64::NAN;
        }
        worst = worst.max(e);
    }
    worst
}

/// Significant correct digits of `y` against `reference`: `-log10` of
/// [`max_relative_error`]. An exact match gives `+inf`; a NaN state gives NaN,
/// which fails every `>=` comparison a test makes.
///
/// ```
/// use stickslip_models::accuracy::scd;
/// let digits = scd(&[1.0001, 2.0], &[1.0, 2.0]);
/// assert!((digits - 4.0).abs() < 1e-6);
/// ```
#[must_use]
pub fn scd(y: &[f64], reference: &[f64]) -> f64 {
    -max_relative_error(y, reference).log10()
}

/// The error of a run's stick/slip switch times `t` against the reference's `r`, over a
/// run of length `span`: `max_i |t_i - r_i| / span`, so that `-log10` of it counts the
/// correct digits of the switch times on the run's time scale (`work-precision`'s
/// `switch_scd`, the `peers` bench); infinite when the runs do not switch the same
/// number of times (a missed or extra stick phase is no digit right), and 0 when
/// neither switches.
#[must_use]
pub fn switch_time_error(t: &[f64], r: &[f64], span: f64) -> f64 {
    if t.len() != r.len() {
        return f64::INFINITY;
    }
    t.iter().zip(r).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / span
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The switch-time error: the largest shift of a switch over the run's length;
    /// a different number of switches is infinitely wrong; no switches, no error.
    #[test]
    fn switch_time_error_over_the_span() {
        assert!((switch_time_error(&[0.1, 0.2500], &[0.1, 0.2502], 2.0) - 1e-4).abs() < 1e-15);
        assert_eq!(switch_time_error(&[0.1], &[0.1, 0.2], 2.0), f64::INFINITY);
        assert_eq!(switch_time_error(&[], &[], 2.0), 0.0);
    }

    #[test]
    fn relative_and_absolute_components() {
        // 1e-3 relative on the first component, 1e-6 absolute on the zero one: the
        // worst is 1e-3, so 3 digits.
        let d = scd(&[2.002, 1e-6], &[2.0, 0.0]);
        assert!((d - 3.0).abs() < 1e-9, "{d}");
        // An absolute error on a zero component can be the worst.
        let d = scd(&[2.0, 1e-2], &[2.0, 0.0]);
        assert!((d - 2.0).abs() < 1e-9, "{d}");
    }

    #[test]
    fn exact_nan_and_mismatch() {
        assert_eq!(scd(&[1.0, 0.0], &[1.0, 0.0]), f64::INFINITY);
        assert!(scd(&[f64::NAN, 1.0], &[1.0, 1.0]).is_nan());
        assert!(scd(&[1.0], &[1.0, 2.0]).is_nan());
        assert!(scd(&[], &[]).is_nan());
    }
}
