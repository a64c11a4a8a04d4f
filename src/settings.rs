//! Settings shared by the scene layer (which reads them from files) and the simulator (which
//! runs with them): time stepping, Newton and the default damping. Neither layer imports the
//! other for them.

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
    /// Keep every step's record and every shape in the result (the library's default); `false`
    /// keeps only the first and last, so memory does not grow with the run: observers see
    /// every step and shape as it is computed (what the CLI streams to disk).
    pub keep_history: bool,
    /// Adaptive time stepping (`time_step` is then the first step); `None`: fixed steps.
    pub adaptive: Option<AdaptiveSettings>,
}

/// Adaptive time stepping: the tolerances on a step's local error and the step's bounds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdaptiveSettings {
    /// Tolerance on node positions, m.
    pub position_tol: f64,
    /// Tolerance on node tensions, N (infinite: not controlled).
    pub tension_tol: f64,
    /// Least step, s.
    pub min_step: f64,
    /// Largest step, s.
    pub max_step: f64,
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
            keep_history: true,
            adaptive: None,
        }
    }
}
