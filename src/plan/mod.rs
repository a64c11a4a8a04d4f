//! Maneuver planning by sequential convex programming, every plan checked by the simulator.
//!
//! The transcription: on a planning grid, the simulator's box step (generalized-alpha at
//! `rho_infinity = 1`, see [`crate::disc::linear`]) links the cable states `y_k` and `y_{k+1}`
//! of consecutive time steps, with the tow point's velocity from the vessel state
//! `s = (x, y, heading, speed)` as boundary value. The vessel moves by trapezoidal kinematics
//! under a turn rate `r` and an acceleration `a` per step. The total time `sigma` is a variable
//! (time dilation, `dt = sigma / K`).
//!
//! Every reference is a *rollout*: the controls `c = (r, a)` and `sigma` are integrated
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
//!   subject to speed, turn rate, acceleration, turn-rate change, horizon,
//!              final heading and speed                           (hard, linear in d)
//!              g_i + (grad g_i S) d <= unit_i v_i,  v_i >= 0     (soft: depth and tension
//!                  bands at every step, final offset, steady and on-the-line end;
//!                  equalities on both sides)
//! ```
//!
//! with Clarabel (QDLDL, presolve off). `J` is `sigma` (least time) or the control effort
//! `sum dt ((r/r_max)^2 + (a/a_max)^2)` over a fixed horizon. Only the bands and the goal can
//! make a subproblem infeasible, and their slacks (an exact L1 penalty) keep every subproblem
//! feasible. Soft rows more than a tenth of a unit inside their bounds are left out and added
//! back (and the subproblem solved again) if the solution would break them, so the answer is
//! the full subproblem's. The merit is `J + w_pen * sum(violation)` on the rollout, in the same
//! units. A full step that falls short of its prediction gets a second-order correction (the
//! subproblem re-solved with the soft values seen at the trial point); otherwise the step is
//! halved. The trust-region weight `w_tr` follows the ratio of achieved to predicted merit
//! reduction (a penalised trust region, as in PTR).

mod condense;
pub mod guess;
pub mod problem;
pub mod reference;
pub mod rounds;
pub mod scp;
pub mod types;
pub mod verify;

pub use guess::{naive_time, Naive};
pub use problem::*;
pub use rounds::*;
pub use scp::*;
pub use types::*;
pub use verify::*;
