//! Simulation: the steady tow (Newton on the steady residual) and implicit time stepping
//! (generalized-alpha in time on the box scheme, Newton with the exact banded Jacobian).
//!
//! The stepper does one step; the [`driver`] owns the loop, the step cutting, the stop reason and
//! the observers, so the CLI attaches a progress bar and the tests a recorder.

pub mod driver;
pub mod steady;
pub mod stepper;

pub use driver::{simulate, steady_tow, Observer, Shape, SimResult, StateView, Status, StepRecord};
pub use steady::{steady, steady_with_tail_torque, SteadyError};
pub use stepper::{GenAlpha, Stepper};

use serde::Serialize;

/// Time stepping and Newton settings (documented defaults live in the scene types).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimSettings {
    /// Nominal time step, s.
    pub time_step: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Interval between saved shapes, s.
    pub output_interval: f64,
    /// High-frequency spectral radius of generalized-alpha, in [0, 1].
    pub rho_infinity: f64,
    /// Scaled Newton update tolerance.
    pub newton_tolerance: f64,
    /// Newton iterations before a step is cut.
    pub max_newton_iterations: usize,
    /// Halvings of a failed step before the run stops.
    pub max_step_cuts: usize,
    /// Tension at or below which the cable counts as slack, N.
    pub slack_tension: f64,
}

/// generalized-alpha's default high-frequency damping for a scene: 0.3 with bending (its fast
/// bending waves need it), 0.8 without.
pub fn default_rho_infinity(bending: bool) -> f64 {
    if bending {
        0.3
    } else {
        0.8
    }
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            time_step: 0.5,
            duration: 100.0,
            output_interval: 10.0,
            rho_infinity: 0.8,
            newton_tolerance: 1e-8,
            max_newton_iterations: 12,
            max_step_cuts: 6,
            slack_tension: 0.0,
        }
    }
}

/// Where and why a solve failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    /// Simulated time of the step that failed, s.
    pub time_s: f64,
    /// Node nearest the trouble (0 = tow point).
    pub node: usize,
    /// Largest scaled residual at the last attempt (NaN if none was computed).
    pub residual: f64,
    /// What happened, in words.
    pub reason: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at t = {:.3} s, node {}: {} (residual {:.3e})", self.time_s, self.node, self.reason, self.residual)
    }
}
