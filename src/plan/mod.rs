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
//! About it, each SCP iteration solves, in scaled deviations `d = (x - x_ref) / scale`, the
//! convex subproblem
//!
//! ```text
//!   minimise   J(c, sigma) + w_pen sum(v) + w_tr |d|^2
//!   subject to dR/dy1 d_y(k+1) + dR/dy0 d_y(k) + dR/d(dt) d_sigma / K + dR/ds d_s(k+1) = 0
//!              linearised vessel kinematics                       (equalities)
//!              speed, turn rate, acceleration, turn-rate change, horizon   (hard, linear)
//!              g_i + grad g_i . d <= unit_i v_i,  v_i >= 0        (soft: depth and tension
//!                  bands at every step, final heading, speed and offset, steady and
//!                  on-the-line end; equalities on both sides)
//! ```
//!
//! with Clarabel (QDLDL, presolve off). `J` is `sigma` (least time) or the control effort
//! `sum dt ((r/r_max)^2 + (a/a_max)^2)` over a fixed horizon. The box step's Jacobian in
//! `y_{k+1}` is the simulator's Newton matrix, so the linearised dynamics can always be met:
//! only the bands and the goal can make a subproblem infeasible, and their slacks `v` (an
//! exact L1 penalty) keep every subproblem feasible. The merit is `J + w_pen * sum(violation)`
//! on the rollout, with the same units; the trust-region weight `w_tr` follows the ratio of
//! achieved to predicted merit reduction (a penalised trust region, as in PTR).

mod condense;
pub mod guess;
pub mod problem;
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
