//! # towcable
//!
//! Plans and checks the maneuvers of a vessel towing a long underwater cable and array.
//!
//! ## The equations
//! The reduced (tension-and-drag) model of Ruffa and Toplosky (NUWC TR 10,231, eqs 66-71), in a
//! singularity-free vector form. With `s0` the unstretched arc length from the tow point, `q`
//! the unit tangent, `u` the velocity, `T` the tension and `e = 1 + T/EA` the stretch:
//!
//! ```text
//!   (T q)' - w0 z^ + e D(u - u_c, q) = mu0 du/dt + m_n (I - q q^T) du/dt + m_t q q^T du/dt
//!   u' = d(e q)/dt,      |q| = 1
//! ```
//!
//! `D` is the drag law ([`model::DragLaw`], Morison by default: `-0.5 rho Cn d |U_n| U_n
//! - 0.5 rho Ct pi d |U_t| U_t`), `m_n = Ca rho pi d^2/4` the normal added mass. In Euler angles
//! `q = (sin phi sin theta, -cos phi sin theta, cos theta)` these are exactly (66)-(71) (tested);
//! the unit vector has no singularity at a vertical tangent, where the angles have one.
//!
//! Boundary conditions: the tow point moves with the vessel (`u(0) = u_vessel`); at the tail
//! either a free end (`T = 0`, tangent continued) or a drogue (`T q = D_drogue - W z^ - m a`).
//!
//! ## The discretisation
//! The box scheme of Ablow and Schechter in space (fluxes differenced across a cell, loads at the
//! cell centre: second order), generalized-alpha in time (second order, A-stable, with the
//! high-frequency damping `rho_infinity` exposed). Each step is solved by Newton with the exact
//! Jacobian, which is banded with a pattern fixed when the grid is built ([`disc`]), and factored
//! by a banded LU ([`linalg`]).
//!
//! ## Layers
//! [`scene`] (serde types and validation) builds a [`model::CableModel`] holding only the effects a
//! scene asks for; [`disc`] lays it on a grid; [`sim`] solves the steady tow and steps in time;
//! [`output`] writes JSON and CSV.
#![deny(missing_docs)]

pub mod ad;
pub mod disc;
pub mod linalg;
pub mod model;
pub mod motion;
pub mod output;
pub mod scene;
pub mod sim;

pub use scene::{Scene, SceneError, Setup};
pub use sim::{simulate, SimResult, SimSettings, Status};
