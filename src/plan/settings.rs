//! The planner's settings and defaults: the SCP loop, the trust region, the objective's
//! weights and the smoothing budget.

use serde::Serialize;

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

/// Default weight of the turn-acceleration regularisation in the least-time search, s: the
/// cost gains `w * integral |turn acceleration| dt / r_max`, the turn rate's total variation
/// over its limit (so a clean turn to the limit and out again costs `2 w`). An exact (L1)
/// penalty. Off by default: its price depends on the problem (a weight of 12 cost 1.3 % on
/// line-turn.json and 3.4 % on line-turn-tight.json), so the smoothing is done after the
/// least time is found, at the price [`SMOOTHING_BUDGET`] states.
pub const TURN_ACCEL_WEIGHT: f64 = 0.0;

/// Default smoothing budget: once the least-time plan has converged, a second SCP phase
/// minimises the turn rate's total variation (the L1 norm of the turn acceleration, over its
/// limit) and the heading turned, with the time held within this share of the least time:
/// an epsilon-constraint, so the smoothness is bought at a stated price, at most this,
/// instead of at a weight whose price depends on the problem. The phase is kept only if it
/// still meets every constraint.
pub const SMOOTHING_BUDGET: f64 = 0.004;

/// Weight of the total variation in the smoothing phase, s: it only sets the objective's
/// size against the penalty and the trust region (the time is held by a row there).
pub const SMOOTHING_WEIGHT: f64 = 12.0;

/// Weight of the heading turned in total in the smoothing phase, s per radian: a hold that
/// turns slightly the wrong way, bought for a fraction of a second, costs a sign change
/// of the turn rate and goes.
pub const SMOOTHING_HEADING_WEIGHT: f64 = 60.0;

/// The smoothing phase stops when a subproblem predicts less than this share of its cost.
pub(super) const SMOOTHING_STEP_TOL: f64 = 1e-2;

/// SCP settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScpSettings {
    /// Iteration limit (default 100).
    pub max_iterations: usize,
    /// Iteration limit over every phase of one solve, least time and smoothing together
    /// (default none: each phase has its own `max_iterations`): a re-plan's budget.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_iterations: Option<usize>,
    /// Converged only when the bands and goal are missed by less than this, summed over the
    /// constraints in their units (10 m of depth, 1 kN of tension, ...; default 1e-4).
    pub violation_tol: f64,
    /// ... and the subproblem, at no more than the initial trust weight, predicts a merit gain
    /// below this fraction of the merit (default 1e-3).
    pub step_tol: f64,
    /// Weight of the constraint violations (exact L1 penalty; default 1e4).
    pub penalty: f64,
    /// Initial weight of the trust-region penalty (default 1).
    pub trust_weight: f64,
    /// How the trust region follows the steps.
    pub trust_region: TrustRegionSettings,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            total_iterations: None,
            violation_tol: 1e-4,
            step_tol: 1e-3,
            penalty: 1e4,
            trust_weight: 1.0,
            trust_region: TrustRegionSettings::default(),
        }
    }
}

/// Step acceptance and the trust-region weight's rules (a penalised trust region, as in PTR).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrustRegionSettings {
    /// Fractions of the subproblem's step tried in turn (default 1, 1/2, 1/4, 1/8).
    pub step_fractions: Vec<f64>,
    /// A step is accepted when the merit falls by at least this share of the predicted
    /// fall, scaled by the fraction taken (default 0.1).
    pub accept_share: f64,
    /// A full step achieving less than this share of its prediction gets a second-order
    /// correction (default 0.75).
    pub correct_below: f64,
    /// Achieved / predicted below this (or a shortened step) tightens the region (default 0.1).
    pub poor_ratio: f64,
    /// Achieved / predicted above this loosens it (default 0.4).
    pub good_ratio: f64,
    /// Factor the weight is multiplied by when tightened (default 2).
    pub tighten: f64,
    /// Factor it is divided by when loosened (default 2).
    pub loosen: f64,
    /// Factor after a refused step or a failed subproblem (default 4).
    pub refuse: f64,
    /// Least weight (default 1e-3).
    pub min_weight: f64,
    /// Factor a stationary step's weight is divided by to look again, looser (default 8).
    pub look_looser: f64,
    /// Refused steps in a row after which the SCP stops (default 6).
    pub max_refusals: usize,
}

impl Default for TrustRegionSettings {
    fn default() -> Self {
        Self {
            step_fractions: vec![1.0, 0.5, 0.25, 0.125],
            accept_share: 0.1,
            correct_below: 0.75,
            poor_ratio: 0.1,
            good_ratio: 0.4,
            tighten: 2.0,
            loosen: 2.0,
            refuse: 4.0,
            min_weight: 1e-3,
            look_looser: 8.0,
            max_refusals: 6,
        }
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
