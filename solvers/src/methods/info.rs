//! What a registered method is, for listings and for choosing a driver: its own
//! module, so that the method modules (which describe themselves with it) and the
//! registry (which lists them) do not depend on each other.

/// What a registered method is.
#[derive(Debug, Clone, Copy)]
pub struct MethodInfo {
    /// Registered name.
    pub name: &'static str,
    /// Family ("rosenbrock", "erk", "bdf", ...).
    pub family: &'static str,
    /// Classical order.
    pub order: usize,
    /// Dense output order (0 = none).
    pub dense_order: usize,
    /// Accepts a singular mass matrix (index-1 DAE).
    pub dae: bool,
    /// One line on what it is.
    pub summary: &'static str,
}
