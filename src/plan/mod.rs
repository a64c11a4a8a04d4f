//! Maneuver planning by sequential convex programming, every plan checked by the simulator.
//!
//! The transcription: on a planning grid, the simulator's box step (generalized-alpha at
//! `rho_infinity = 1`, see [`crate::disc::linear`]) links the cable states `y_k` and `y_{k+1}`
//! of consecutive time steps, with the tow point's velocity from the vessel state
//! `s = (x, y, heading, speed, turn rate)` as boundary value. The vessel's turn rate and speed
//! are continuous, linear in time over each step (the controls are the turn acceleration and
//! the acceleration per step, carried as the knot values `rho_(k+1) = r_(k+1) dt` and the speed
//! changes `dv_k`, see the module `track`); heading and position are their exact integrals, and the
//! check flies the same motion ([`crate::motion::KnotPath`]). The vessel ends straight; it
//! starts straight, or for a re-plan ([`Remainder`]) at its turn rate then (`rho_0 =
//! r_0 sigma / K`). The total time `sigma` is a variable (time dilation, `dt = sigma / K`).
//!
//! Every reference is a *rollout*: the controls `c = (rho, dv)` and `sigma` are integrated
//! through the vessel kinematics and the box step (Newton at each step), so the reference
//! meets the dynamics exactly and the plan's prediction is the planning grid's simulation.
//! The linearised box step, `dR/dy1 dy(k+1) + dR/dy0 dy(k) + dR/d(dt) dsigma / K +
//! dR/ds ds(k+1) = 0`, with `dR/dy1` the simulator's (banded, invertible) Newton matrix, makes
//! every state deviation a linear map of the decision deviations, `dy(k) = S_k d` with
//! `d = (dsigma, dc_0, ..., dc_(K-1))` (the `condense` module propagates `S_k`, one banded
//! solve with `1 + 2k` right-hand sides per step). Each SCP iteration then solves, in scaled
//! deviations, the condensed convex subproblem in `1 + 2K` unknowns and the slacks `v`:
//!
//! ```text
//!   minimise   J(c, sigma) + w_pen sum(v) + w_tr |d / scale|^2
//!   subject to speed and turn rate at every knot, acceleration and turn
//!              acceleration over every step (the first and last included),
//!              horizon, final heading, speed and straight end    (hard, linear in d)
//!              g_i + (grad g_i S) d <= unit_i v_i,  v_i >= 0     (soft: depth and tension
//!                  bands at every step, final offset, steady and on-the-line end;
//!                  equalities on both sides)
//! ```
//!
//! with Clarabel (QDLDL, presolve off). `J` is `sigma` (least time) or the control effort
//! `sum dt ((r/r_max)^2 + (a/a_max)^2)` over a fixed horizon, optionally plus an L1
//! regularisation `w integral |turn acceleration| dt / r_max` ([`TURN_ACCEL_WEIGHT`], off by
//! default). A converged least-time plan is then smoothed: a second run of the loop with
//! `J = 12 integral |turn acceleration| dt / r_max + 60 integral |turn rate| dt +
//! w_v integral |dv/dt| dt` (`w_v`: the problem's `speed_variation_weight`, 0 by default) and
//! the time held by a row within [`SMOOTHING_BUDGET`] of the least time (an epsilon-constraint),
//! so the turn rate (and, asked, the speed) does not chatter on the coarse planning grid and the
//! price is stated. Only the bands and the goal can
//! make a subproblem infeasible, and their slacks (an exact L1 penalty) keep every subproblem
//! feasible. Soft rows more than a tenth of a unit inside their bounds are left out and added
//! back (and the subproblem solved again) if the solution would break them, so the answer is
//! the full subproblem's. The merit is `J + w_pen * sum(violation)` on the rollout, in the same
//! units. A full step that falls short of its prediction gets a second-order correction (the
//! subproblem re-solved with the soft values seen at the trial point); otherwise the step is
//! halved. The trust-region weight `w_tr` follows the ratio of achieved to predicted merit
//! reduction (a penalised trust region, as in PTR).

mod condense;
mod constraints;
mod decision;
pub use decision::{StepControls, CONTROLS};
pub mod export;
pub mod guess;
mod objective;
mod outcome;
pub mod replan;
mod rollout;
pub mod rounds;
mod scp;
mod settings;
mod setup;
mod subproblem;
mod track;
mod trust;
mod types;
pub mod verify;

pub use constraints::SoftKind;
pub use guess::{naive_time, Naive};
pub use outcome::{
    Infeasibility, IterRecord, Phase, Plan, PlanError, PlanObserver, PlanStatus, ScenarioPrediction, Schedule, Slack,
    Smoothness,
};
pub use replan::{fly_to, CablePredictor, Measured, Remainder};
pub use rounds::{plan_with_rounds, CornerChoice, ModelChoice, Outcome, Quiet, RoundObserver};
pub use scp::{goal_lines, Planner};
pub use settings::{
    Objective, ScpSettings, TrustRegionSettings, FEASIBILITY_TOL, SMOOTHING_BUDGET, SMOOTHING_HEADING_WEIGHT,
    SMOOTHING_WEIGHT, TURN_ACCEL_WEIGHT,
};
pub use setup::{CornerWorld, PlanSetup};
pub use subproblem::SubproblemStatus;
pub use types::{
    Bands, DepthBand, DepthRange, Goal, GoalLines, LineFrame, PlanProblem, PlanWinch, Restart, Scenario, VesselLimits,
};
pub use verify::{fastest_semicircle, semicircle, verify, verify_with, Check, Semicircle, Verification};
