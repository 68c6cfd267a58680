//! Peer codes driven the way their own users drive them, as baselines for the speed
//! comparisons (issue 12): not through our `OdeProblem`/`Stepper` machinery.

pub mod diffsol_native;
