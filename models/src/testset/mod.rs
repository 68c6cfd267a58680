//! The classic stiff test problems (Hairer & Wanner; the Bari test set).

/// Default absolute tolerance of the test-set problems as a multiple of rtol:
/// `atol = rtol * 1e-4`, the test set's usual choice for scd tables (Mazzia et al.,
/// "Test Set for IVP Solvers"; HIRES, VDPOL and OREGO), and for Prothero–Robinson,
/// whose solution `sin t` is of size one.
pub const ATOL_SCALE: f64 = 1e-4;

pub mod hires;
pub mod orego;
pub mod pollution;
pub mod prothero_robinson;
pub mod rober;
pub mod vdpol;

/// Admissible end times of the test-set problems (dimensionless, as the test
/// set's): any positive time up to 1e20, which covers the published intervals
/// (up to ROBER's 1e11) with room, and keeps `t_end - t0` and the sample grid finite.
pub const END_TIME: crate::params::Range = crate::params::Range::above(0.0, 1e20);
