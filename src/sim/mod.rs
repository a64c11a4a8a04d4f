//! Simulation: the steady tow (Newton on the steady residual) and implicit time stepping
//! (generalized-alpha in time on the box scheme, Newton with the exact banded Jacobian).
//!
//! The stepper does one step; the [`driver`] owns the loop, the step cutting, the stop reason and
//! the observers, so the CLI attaches a progress bar and the tests a recorder.

mod adaptive;
pub mod driver;
pub mod frames;
pub mod result;
pub mod steady;
pub mod stepper;

pub use driver::{simulate, steady_tow};
pub use frames::Frames;
pub use result::{Extremes, Observer, RunEnd, Shape, SimResult, StateView, Status, StepRecord};
pub use steady::{steady, steady_with_tail_torque, SteadyError};
pub use stepper::{GenAlpha, Stepper};

use serde::Serialize;

pub use crate::settings::{default_rho_infinity, SimSettings};

/// Where and why a solve failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    /// Simulated time of the step that failed, s.
    pub time_s: f64,
    /// Node nearest the trouble (0 = tow point).
    pub node: usize,
    /// Largest scaled residual at the last attempt (NaN if none was computed, or the step
    /// converged and was refused, as a slack one is; null in JSON).
    pub residual: f64,
    /// What happened, in words.
    pub reason: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at t = {:.3} s, node {}: {}", self.time_s, self.node, self.reason)?;
        // A step that converged and was refused (slack) has no residual to report.
        if self.residual.is_finite() {
            write!(f, " (residual {:.3e})", self.residual)?;
        }
        Ok(())
    }
}
