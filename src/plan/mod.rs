//! Maneuver planning by sequential convex programming (work in progress: the core loop).
//!
//! The transcription: on a planning grid, the simulator's box step (generalized-alpha at
//! `rho_infinity = 1`, see [`crate::disc::linear`]) links the cable states `y_k` and `y_{k+1}`
//! of consecutive time steps, with the tow point's velocity from the vessel state
//! `s = (x, y, heading, speed)` as boundary value. The vessel moves by trapezoidal kinematics
//! under a turn rate `r` and an acceleration `a`. The total time `sigma` is a variable (time
//! dilation, `dt = sigma / K`).
//!
//! Each SCP iteration solves, in deviations `d` from the reference, the convex subproblem
//!
//! ```text
//!   minimise   sigma + w_nu sum(nu+ + nu-) + w_tr sum((d / scale)^2)
//!   subject to R_k + dR/dy1 d_y(k+1) + dR/dy0 d_y(k) + dR/d(dt) d_sigma / K + dR/ds d_s(k+1)
//!                  + nu+_k - nu-_k = 0                       (cable dynamics, virtual control)
//!              linearised vessel kinematics and goal        (equalities)
//!              speed, turn rate, acceleration, turn-rate change, depth band and tension
//!              bands linearised, nu >= 0                     (inequalities)
//! ```
//!
//! with Clarabel (QDLDL, presolve off). The trust region is penalised (PTR): a step is kept
//! when the merit `sigma + w_nu * defect` falls, and the penalty `w_tr` adapts.

pub mod problem;
pub mod scp;

pub use problem::*;
pub use scp::*;
