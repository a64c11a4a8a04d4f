//! What planning gives: the plan with its status, prediction and smoothness, the iterations'
//! records and their observer, and why a planner could not run.

use serde::Serialize;

use super::{DepthRange, GoalLines, ScpSettings, StepControls, FEASIBILITY_TOL};

/// A scenario's predicted bands through a plan, on the planning grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioPrediction {
    /// The scenario's name.
    pub name: String,
    /// Deepest and shallowest constrained node, m, at each time.
    pub depth_range: Vec<DepthRange>,
    /// Tow tension, N, at each time.
    pub tow_tension: Vec<f64>,
    /// Least tension on the constrained nodes, N, at each time.
    pub min_tension: Vec<f64>,
    /// Its bands' violation, in penalty units.
    pub band_violation: f64,
}

/// How a plan ended; written as a plain string (`"converged"`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Every constraint met, and the cost and step below tolerance.
    Converged,
    /// The subproblem stopped making progress while the constraints were met.
    Stalled,
    /// The iteration limit was reached.
    IterationLimit,
    /// The SCP settled (a stationary point of the penalty) with a constraint still missed, or
    /// reached its iteration limit missing one by more than a penalty unit; the plan's
    /// [`Plan::infeasible`] says which and by how much.
    Infeasible,
}

impl PlanStatus {
    /// The status as written in plan.json.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::Stalled => "stalled",
            Self::IterationLimit => "iteration_limit",
            Self::Infeasible => "infeasible",
        }
    }
}

impl std::fmt::Display for PlanStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Converged => "converged",
            Self::Stalled => "stalled",
            Self::IterationLimit => "stopped at the iteration limit",
            Self::Infeasible => "infeasible",
        })
    }
}

/// The constraint an infeasible plan misses by most.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Infeasibility {
    /// Which constraint.
    pub constraint: super::SoftKind,
    /// By how much, in its own units (m, N, or a fraction of its size for "steady at the end").
    pub by: f64,
}

impl std::fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} missed by {:.3} {}", self.constraint, self.by, self.constraint.unit_name())
    }
}

/// Why a planner could not be set up or a rollout failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The steady tow at the start or at the goal's speed did not solve.
    #[error("the steady tow {which} did not solve: {reason}")]
    SteadyTow {
        /// "at the start" or "at the goal's speed".
        which: &'static str,
        /// The solver's message.
        reason: String,
    },
    /// No starting guess could be rolled out.
    #[error("no naive maneuver could be rolled out on the planning grid")]
    NoStart,
    /// A warm start had the wrong number of knots.
    #[error("warm start: {given} knots for {steps} steps (needs steps + 1)")]
    WarmStartLength {
        /// Knots given.
        given: usize,
        /// Planning steps.
        steps: usize,
    },
    /// The reduced model went slack: no rollout of the maneuver keeps the cable in tension.
    #[error("the reduced model went slack at t = {:.0} s, node {} ({:.0} m from the tow point; tension {:.1} N): the tension-and-drag model is ill-posed without tension; plan with bending (planning.effects: \"auto\", or a list with \"bending\")", .0.time_s, .0.node, .0.s_m, .0.tension_n)]
    Slack(Slack),
    /// A re-plan's cable state does not fit the planning grid.
    #[error("restart: the cable state has {given} unknowns; the planning grid has {unknowns}")]
    RestartCable {
        /// Unknowns given.
        given: usize,
        /// Unknowns of the planning grid.
        unknowns: usize,
    },
    /// A re-plan asked of a plan or a moment that cannot give one.
    #[error("re-plan: {field}: {reason}")]
    Replan {
        /// The value at fault.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A rollout's Newton failed.
    #[error("rollout failed at step {step} (residual {residual:.2e})")]
    Rollout {
        /// The planning step, from 1.
        step: usize,
        /// The last residual.
        residual: f64,
    },
}

/// Where a reduced-model rollout went slack.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Slack {
    /// Time into the maneuver, s.
    pub time_s: f64,
    /// Node of the least tension.
    pub node: usize,
    /// Its arc length from the tow point, m.
    pub s_m: f64,
    /// Its tension, N.
    pub tension_n: f64,
}

/// The smoothness of a plan's turn rate and speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Smoothness {
    /// Sign changes of the turn rate, ignoring rates below [`Smoothness::IGNORE_BELOW_DEG_S`].
    pub turn_rate_sign_changes: usize,
    /// Total variation of the turn rate over its peak (a turn and a hold: 2; a clean turn,
    /// hold, turn and counter-turn: about 5.5).
    pub turn_rate_variation_over_peak: f64,
    /// Largest turn rate, deg/s.
    pub peak_turn_rate_deg_s: f64,
    /// Largest turn acceleration, deg/s^2.
    pub peak_turn_accel_deg_s2: f64,
    /// Changes of direction of the speed (from rising to falling or back), each after a
    /// swing of at least [`Smoothness::SPEED_ORDER_M_S`]: the engine orders a bridge gives.
    pub speed_reversals: usize,
    /// Total variation of the speed over the maneuver, m/s.
    pub speed_variation_m_s: f64,
}

impl Smoothness {
    /// Turn rates below this (deg/s) have no sign.
    pub const IGNORE_BELOW_DEG_S: f64 = 0.02;

    /// The least swing of the speed that counts as a change of direction, m/s (0.1 kn).
    pub const SPEED_ORDER_M_S: f64 = 0.05;

    /// Of a turn-rate history at knots `rates` (deg/s) and the speeds there (m/s), linear
    /// between knots `dt` s apart.
    pub fn of(rates: &[f64], speeds: &[f64], dt: f64) -> Self {
        let peak = rates.iter().fold(0.0f64, |m, r| m.max(r.abs()));
        let variation: f64 = rates.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let signs: Vec<f64> =
            rates.iter().filter(|r| r.abs() >= Self::IGNORE_BELOW_DEG_S).map(|r| r.signum()).collect();
        Self {
            turn_rate_sign_changes: signs.windows(2).filter(|w| w[0] != w[1]).count(),
            turn_rate_variation_over_peak: if peak > 0.0 { variation / peak } else { 0.0 },
            peak_turn_rate_deg_s: peak,
            peak_turn_accel_deg_s2: rates.windows(2).fold(0.0f64, |m, w| m.max((w[1] - w[0]).abs() / dt)),
            speed_reversals: reversals(speeds, Self::SPEED_ORDER_M_S),
            speed_variation_m_s: speeds.windows(2).map(|w| (w[1] - w[0]).abs()).sum(),
        }
    }
}

/// Changes of direction of `values`, each counted once the values have swung back by `swing`
/// from their last extreme (a hysteresis: wiggles smaller than `swing` are no change).
fn reversals(values: &[f64], swing: f64) -> usize {
    let Some(&first) = values.first() else {
        return 0;
    };
    let (mut count, mut rising, mut extreme, mut low, mut high) = (0, None, first, first, first);
    for &v in &values[1..] {
        match rising {
            None => {
                (low, high) = (low.min(v), high.max(v));
                if v - low >= swing {
                    (rising, extreme) = (Some(true), v);
                } else if high - v >= swing {
                    (rising, extreme) = (Some(false), v);
                }
            }
            Some(up) => {
                if (up && v > extreme) || (!up && v < extreme) {
                    extreme = v;
                } else if (extreme - v).abs() >= swing {
                    count += 1;
                    (rising, extreme) = (Some(!up), v);
                }
            }
        }
    }
    count
}

/// A vessel schedule at the knots: what a later round (or any warm start) starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// Turn rate at each knot, deg/s (`K + 1`).
    pub turn_rate_deg_s: Vec<f64>,
    /// Speed at each knot, m/s (`K + 1`).
    pub speed_m_s: Vec<f64>,
    /// The winch's rate at each knot, m/s (`K + 1`; empty without a winch).
    pub winch_m_s: Vec<f64>,
    /// Total time, s.
    pub time_s: f64,
}

/// One SCP iteration, for progress and `iterations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterRecord {
    /// Iteration, from 1.
    pub iteration: usize,
    /// The loop's phase: the least time, or the smoothing that follows it.
    pub phase: Phase,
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
    /// The subproblem's outcome, for people (Clarabel's status, its rows, corrections).
    pub subproblem: String,
    /// Whether the subproblem solved (Clarabel's `Solved` or `AlmostSolved`).
    #[serde(skip)]
    pub subproblem_status: super::SubproblemStatus,
    /// Subproblem size: variables.
    pub variables: usize,
    /// Subproblem solve time, s.
    pub solve_time_s: f64,
    /// Whether the candidate became the reference.
    pub accepted: bool,
    /// Clarabel solves in the iteration: every pass of the subproblem and of its second-order
    /// correction (a subproblem or correction Clarabel could not solve counts none).
    pub qp_solves: usize,
    /// Their interior-point iterations, summed (each a factorisation of the KKT system).
    pub interior_point_iterations: usize,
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

/// The SCP loop's phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The objective itself (the least time, or the least effort).
    #[default]
    Objective,
    /// The turn rate's total variation minimised, the time held within the smoothing budget.
    Smoothing,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Phase::Objective => "objective",
            Phase::Smoothing => "smoothing",
        })
    }
}

/// Hooks into the SCP loop (the driver owns the loop; observers watch it).
pub trait PlanObserver {
    /// After each iteration.
    fn on_iter(&mut self, _record: &IterRecord) {}
    /// Before the smoothing phase: it starts from a plan of `from_s` and may take up to
    /// `cap_s` (the least time `least_time_s` and the smoothing budget).
    fn on_smoothing(&mut self, _from_s: f64, _least_time_s: f64, _cap_s: f64) {}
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
    /// Turn rate at each time, deg/s (linear between them).
    pub turn_rate: Vec<f64>,
    /// `(turn acceleration deg/s^2, acceleration m/s^2, winch acceleration m/s^2)` over each
    /// step.
    pub controls: Vec<StepControls>,
    /// The winch's `(scope m, rate m/s)` at each time (empty when the plan does not command
    /// it).
    pub scope: Vec<[f64; 2]>,
    /// The constraint missed by most, when infeasible or stopped at the iteration limit
    /// missing one (where it got).
    pub infeasible: Option<Infeasibility>,
    /// How smooth the turn rate is.
    pub smoothness: Smoothness,
    /// The least time the planner found before smoothing, s (the smoothing budget's base);
    /// `None` when the plan was not smoothed.
    pub least_time_s: Option<f64>,
    /// The last trial step whose rollout went slack (reduced model), refused: where the
    /// reduced model stood in the planner's way.
    pub slack: Option<Slack>,
    /// Predicted depth of the deepest and shallowest constrained node, m, at each time.
    pub depth_range: Vec<DepthRange>,
    /// Predicted tension at the tow point, N, at each time.
    pub tow_tension: Vec<f64>,
    /// Predicted least tension on the constrained nodes, N, at each time.
    pub min_tension: Vec<f64>,
    /// Each robust-planning scenario's prediction on the planning grid.
    pub scenarios: Vec<ScenarioPrediction>,
    /// The new lines the plan ends on (the vessel's and the array's).
    pub lines: GoalLines,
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
        self.status != PlanStatus::Infeasible && self.violation <= FEASIBILITY_TOL.max(scp.violation_tol)
    }

    /// Total time of the maneuver, s (when it ends, for a re-plan: its times are the maneuver's).
    pub fn duration(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }

    /// The vessel's schedule at the knots: what a later round starts from (its time the
    /// plan's own, from its first knot: a re-plan's starts part-way).
    pub fn schedule(&self) -> Schedule {
        Schedule {
            turn_rate_deg_s: self.turn_rate.clone(),
            speed_m_s: self.vessel.iter().map(|v| v[3]).collect(),
            winch_m_s: self.scope.iter().map(|s| s[1]).collect(),
            time_s: self.duration() - self.t.first().copied().unwrap_or(0.0),
        }
    }

    /// A track alone as a plan (no prediction, no iterations): a flown track, for the
    /// helm, GPX and GeoJSON writers.
    pub fn of_track(t: Vec<f64>, vessel: Vec<[f64; 4]>, turn_rate: Vec<f64>, lines: GoalLines) -> Self {
        let speeds: Vec<f64> = vessel.iter().map(|v| v[3]).collect();
        let dt = match (t.first(), t.last()) {
            (Some(a), Some(b)) if t.len() > 1 => (b - a) / (t.len() - 1) as f64,
            _ => 1.0,
        };
        Self {
            status: PlanStatus::Converged,
            smoothness: Smoothness::of(&turn_rate, &speeds, dt),
            controls: Vec::new(),
            scope: Vec::new(),
            t,
            vessel,
            turn_rate,
            infeasible: None,
            least_time_s: None,
            slack: None,
            depth_range: Vec::new(),
            tow_tension: Vec::new(),
            min_tension: Vec::new(),
            scenarios: Vec::new(),
            lines,
            iterations: Vec::new(),
            violation: 0.0,
            states: Vec::new(),
        }
    }

    /// The winch's scope in time when the plan commands it: a cubic Hermite through its scope
    /// and rate at the knots (exact: over a step the rate is linear, the scope quadratic).
    pub fn winch_path(&self) -> Option<crate::winch::WinchPath> {
        (!self.scope.is_empty()).then(|| {
            crate::winch::WinchPath::from_knots(self.t.iter().zip(&self.scope).map(|(t, s)| (*t, s[0], s[1])).collect())
        })
    }

    /// The motion the plan flies: its track, with the winch when it commands one.
    pub fn motion(&self) -> std::sync::Arc<dyn crate::motion::TowMotion> {
        let track = std::sync::Arc::new(crate::motion::KnotPath::new(self.knots()));
        match self.winch_path() {
            Some(winch) => std::sync::Arc::new(crate::winch::Winched { motion: track, winch }),
            None => track,
        }
    }

    /// The track's knots, for [`crate::motion::KnotPath`]: the motion the plan flies.
    pub fn knots(&self) -> Vec<crate::motion::Knot> {
        self.t
            .iter()
            .zip(&self.vessel)
            .zip(&self.turn_rate)
            .map(|((t, v), r)| crate::motion::Knot {
                t: *t,
                x: v[0],
                y: v[1],
                psi: v[2].to_radians(),
                v: v[3],
                r: r.to_radians(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_reversals_count_swings_of_an_engine_order_and_ignore_wiggles() {
        // Up, a 0.03 dip (a wiggle), up, down by 1 (one reversal), a 0.02 rise, down.
        assert_eq!(reversals(&[0.0, 1.0, 0.97, 2.0, 1.0, 1.02, 0.0], 0.05), 1);
        assert_eq!(reversals(&[3.0, 4.0, 3.0, 4.0, 3.0], 0.05), 3);
        assert_eq!(reversals(&[3.0, 3.01, 2.99, 3.0], 0.05), 0);
        assert_eq!(reversals(&[], 0.05), 0);
        let s = Smoothness::of(&[0.0, 0.5, 0.5, 0.0], &[3.0, 3.5, 3.2, 3.2], 10.0);
        assert_eq!(s.speed_reversals, 1);
        assert!((s.speed_variation_m_s - 0.8).abs() < 1e-12);
        assert_eq!(s.turn_rate_sign_changes, 0);
    }
}
