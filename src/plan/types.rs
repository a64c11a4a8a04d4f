//! The planner's problem, settings, statuses and results.

use serde::Serialize;

use crate::model::CableModel;
use crate::motion::VesselState;

/// Limits of the tow vessel.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// `[min, max]` speed, m/s.
    pub speed_m_s: [f64; 2],
    /// Largest turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// Largest acceleration, m/s^2.
    pub accel_m_s2: f64,
    /// Largest rate of change of the turn rate, deg/s^2.
    pub turn_accel_deg_s2: f64,
}

/// Where the maneuver must end.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// Final compass heading, degrees.
    pub heading_deg: f64,
    /// Final cross-track offset of the vessel, to starboard of the initial course, m.
    pub offset_m: f64,
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// Steady at the end: every cable unknown changes over the last step by at most this
    /// fraction of its reference size.
    pub steady_tol: f64,
    /// The array on the new line at the end: every constrained node within this distance of
    /// it, m (`None`: not asked).
    pub array_on_line_m: Option<f64>,
    /// The array settled at the end: every constrained node within this distance of its depth
    /// in the steady tow at the final speed, m (`None`: not asked).
    pub steady_depth_m: Option<f64>,
}

/// Depth and tension bands.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bands {
    /// `[min, max]` depth of the constrained nodes, m.
    pub depth_m: [f64; 2],
    /// First and last node (inclusive) under the depth band, on the planning grid.
    pub depth_nodes: [usize; 2],
    /// Largest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N.
    pub min_tension_n: f64,
}

/// A plan counts as meeting its constraints when their summed violation on the planning grid
/// is below this, in penalty units (0.1 m of depth, 10 N of tension).
pub const FEASIBILITY_TOL: f64 = 1e-2;

/// What the plan minimises.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The total time.
    MinTime,
    /// `sum dt ((r / r_max)^2 + (a / a_max)^2)` over a fixed horizon: the gentlest maneuver.
    LeastEffort,
}

/// SCP settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScpSettings {
    /// Iteration limit (default 100).
    pub max_iterations: usize,
    /// Converged only when the bands and goal are missed by less than this, summed over the
    /// constraints in their units (10 m of depth, 1 kN of tension, ...; default 1e-4).
    pub violation_tol: f64,
    /// ... and the cost changed by less than this fraction (default 1e-3).
    pub step_tol: f64,
    /// Weight of the constraint violations (exact L1 penalty; default 1e4).
    pub penalty: f64,
    /// Initial weight of the trust-region penalty (default 1).
    pub trust_weight: f64,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self { max_iterations: 100, violation_tol: 1e-4, step_tol: 1e-3, penalty: 1e4, trust_weight: 1.0 }
    }
}

impl ScpSettings {
    /// Checks every setting; the error names the field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.max_iterations == 0 {
            return Err(("max_iterations", "needs at least one iteration".into()));
        }
        for (name, v) in [
            ("violation_tol", self.violation_tol),
            ("step_tol", self.step_tol),
            ("penalty", self.penalty),
            ("trust_weight", self.trust_weight),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((name, format!("must be a finite number greater than zero, not {v}")));
            }
        }
        Ok(())
    }
}

/// A planning problem on its grid.
#[derive(Clone, Debug)]
pub struct PlanProblem {
    /// The cable model (reduced: tension and drag, optional added mass and extension).
    pub model: CableModel,
    /// Planning grid segments.
    pub segments: usize,
    /// Planning time steps `K`.
    pub steps: usize,
    /// `[min, max]` total time, s (equal for a fixed horizon).
    pub time_s: [f64; 2],
    /// Initial vessel state.
    pub start: VesselState,
    /// The goal.
    pub goal: Goal,
    /// Vessel limits.
    pub limits: Limits,
    /// Bands.
    pub bands: Bands,
    /// What to minimise.
    pub objective: Objective,
    /// SCP settings.
    pub scp: ScpSettings,
}

/// How a plan ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Every constraint met, and the cost and step below tolerance.
    Converged,
    /// The subproblem stopped making progress while the constraints were met.
    Stalled,
    /// The iteration limit was reached.
    IterationLimit,
    /// The SCP settled (a stationary point of the penalty) with a constraint still missed, or
    /// reached its iteration limit missing one by more than a penalty unit.
    Infeasible {
        /// The constraint missed by most, in its penalty units.
        constraint: String,
        /// By how much, in its own units (m, N, degrees, m/s or a fraction for "steady").
        by: f64,
    },
}

/// One SCP iteration, for progress and `iterations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterRecord {
    /// Iteration, from 1.
    pub iteration: usize,
    /// Total time of the candidate, s.
    pub time_s: f64,
    /// Cost of the candidate (time, or effort), before the penalty.
    pub cost: f64,
    /// Constraint violation of the candidate, summed in penalty units (the nonlinear truth).
    pub violation: f64,
    /// Reduction of the merit the subproblem predicted.
    pub predicted: f64,
    /// Reduction of the merit achieved.
    pub actual: f64,
    /// Trust-region weight used.
    pub trust_weight: f64,
    /// Fraction of the subproblem's step taken (0: refused).
    pub step: f64,
    /// Clarabel's status.
    pub subproblem: String,
    /// Subproblem size: variables.
    pub variables: usize,
    /// Subproblem solve time, s.
    pub solve_time_s: f64,
    /// Whether the candidate became the reference.
    pub accepted: bool,
}

impl std::fmt::Display for IterRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "iter {:2}  time {:8.1} s  cost {:9.2}  violation {:8.2e}  ratio {:6.2}  step {:5.3}  trust {:8.2e}  {} ({:.2} s){}",
            self.iteration,
            self.time_s,
            self.cost,
            self.violation,
            if self.predicted.abs() > 0.0 { self.actual / self.predicted } else { f64::NAN },
            self.step,
            self.trust_weight,
            self.subproblem,
            self.solve_time_s,
            if self.accepted { "" } else { "  rejected" }
        )
    }
}

/// Hooks into the SCP loop (the driver owns the loop; observers watch it).
pub trait PlanObserver {
    /// After each iteration.
    fn on_iter(&mut self, _record: &IterRecord) {}
}

/// A plan: the vessel trajectory and the predicted cable states at the planning steps.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// How it ended.
    pub status: PlanStatus,
    /// Times, s.
    pub t: Vec<f64>,
    /// Vessel `(x, y, heading_deg, speed)` at each time.
    pub vessel: Vec<[f64; 4]>,
    /// `(turn rate deg/s, acceleration m/s^2)` over each step.
    pub controls: Vec<[f64; 2]>,
    /// Predicted depth of the deepest and shallowest constrained node, m, at each time.
    pub depth_range: Vec<[f64; 2]>,
    /// Predicted tension at the tow point, N, at each time.
    pub tow_tension: Vec<f64>,
    /// Predicted least tension on the constrained nodes, N, at each time.
    pub min_tension: Vec<f64>,
    /// The iterations.
    pub iterations: Vec<IterRecord>,
    /// Constraint violation of the plan on the planning grid, in penalty units.
    pub violation: f64,
    /// Cable states at each time (planning grid).
    #[serde(skip)]
    pub states: Vec<Vec<f64>>,
}

impl Plan {
    /// The plan meets every constraint on the planning grid (it may still be improvable if
    /// the SCP stopped at its iteration limit).
    pub fn feasible(&self, scp: &ScpSettings) -> bool {
        !matches!(self.status, PlanStatus::Infeasible { .. })
            && self.violation <= FEASIBILITY_TOL.max(scp.violation_tol)
    }

    /// Total time of the maneuver, s.
    pub fn duration(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }

    /// The vessel's control history `(rates deg/s, accelerations m/s^2)` and total time: what
    /// a later round starts from.
    pub fn controls_and_time(&self) -> (Vec<[f64; 2]>, f64) {
        (self.controls.clone(), self.duration())
    }
}
