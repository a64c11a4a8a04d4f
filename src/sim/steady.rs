//! The steady straight tow: a march from the tail gives a close guess, Newton on the steady
//! residual (the time stepper's residual with zero rates) makes it exact.

use nalgebra::{Matrix3, Vector3};

use super::stepper::{NewtonError, Stepper};
use crate::disc::{var, Discretisation, Grid, TopBc};
use crate::model::reduced::{distributed_load, drogue_drag};
use crate::model::{CableModel, TailModel};

/// Why the steady problem could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("steady solve failed at node {node}: {reason}")]
pub struct SteadyError {
    /// Node nearest the trouble.
    pub node: usize,
    /// What happened.
    pub reason: String,
    /// Largest residual entry of the last iteration (NaN if none).
    pub residual: f64,
}

impl From<NewtonError> for SteadyError {
    fn from(e: NewtonError) -> Self {
        match e {
            NewtonError::NoConvergence { node, update, residual } => SteadyError {
                node,
                residual,
                reason: format!("Newton did not converge (last scaled update {update:.2e})"),
            },
            NewtonError::Singular { node } => {
                SteadyError { node, residual: f64::NAN, reason: "singular Newton matrix".into() }
            }
            NewtonError::NonFinite { node } => {
                SteadyError { node, residual: f64::NAN, reason: "non-finite value".into() }
            }
        }
    }
}

/// An approximate steady state by marching the discrete force balance from the tail up.
pub fn march_from_tail(model: &CableModel, disc: &Discretisation, tow_velocity: Vector3<f64>) -> Vec<f64> {
    let nv = disc.nv;
    let n_nodes = disc.grid.nodes();
    let mut y = vec![0.0; disc.n()];
    for j in 0..n_nodes {
        for k in 0..3 {
            y[j * nv + var::U + k] = tow_velocity[k];
        }
    }
    let mut z: Vec<f64> = vec![-model.tow_depth; n_nodes];
    let sweeps = if disc.with_depth { 6 } else { 1 };
    for _ in 0..sweeps {
        march_once(model, &disc.grid, tow_velocity, &z, nv, &mut y);
        let r = disc.positions(model, &y, Vector3::new(0.0, 0.0, -model.tow_depth));
        for j in 0..n_nodes {
            z[j] = r[j].z;
        }
    }
    if disc.with_depth {
        for j in 0..n_nodes {
            y[j * nv + var::Z] = z[j];
        }
    }
    y
}

fn march_once(model: &CableModel, grid: &Grid, u: Vector3<f64>, z: &[f64], nv: usize, y: &mut [f64]) {
    let nn = grid.cells();
    let set = |y: &mut [f64], j: usize, q: Vector3<f64>, t: f64| {
        for k in 0..3 {
            y[j * nv + var::Q + k] = q[k];
        }
        y[j * nv + var::T] = t;
    };
    let down = Vector3::new(0.0, 0.0, -1.0);
    let (mut q_b, mut t_b, free) = match model.tail {
        TailModel::Drogue { drag_factor, weight, .. } => {
            let (uc, _) = model.current.at_height(z[nn]);
            let (drag, _) = drogue_drag(drag_factor, &(u - uc));
            let f = drag - Vector3::new(0.0, 0.0, weight);
            if f.norm() > 0.0 {
                (f / f.norm(), f.norm(), false)
            } else {
                (down, 0.0, false)
            }
        }
        TailModel::Free => {
            // Tail direction: where the load on the last element is parallel to it (the discrete
            // free-end condition), found by bisection in the plane of the flow and the vertical.
            let sec = &model.sections[grid.cell_section[nn - 1]];
            let (uc, _) = model.current.at_height(z[nn]);
            let rel = u - uc;
            let back = if rel.norm() > 0.0 { -rel / rel.norm() } else { Vector3::zeros() };
            let q_at = |b: f64| (back * b.cos() + down * b.sin()).normalize();
            let normal_load = |b: f64| {
                let q = q_at(b);
                let n = back * (-b.sin()) + down * b.cos();
                distributed_load(model, sec, &q, &u, 0.0, z[nn]).force.dot(&n)
            };
            let q = if rel.norm() == 0.0 {
                down
            } else {
                let (mut lo, mut hi) = (1e-9, std::f64::consts::FRAC_PI_2);
                let f_lo = normal_load(lo);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if (normal_load(mid) > 0.0) == (f_lo > 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                q_at(0.5 * (lo + hi))
            };
            (q, 0.0, true)
        }
    };
    set(y, nn, q_b, t_b);
    for i in (0..nn).rev() {
        let sec = &model.sections[grid.cell_section[i]];
        let h = grid.s[i + 1] - grid.s[i];
        let f_b = q_b * t_b;
        let tail_cell = free && i == nn - 1;
        let zm = 0.5 * (z[i] + z[i + 1]);
        // Newton on G(F_a) = F_a - F_b - h S(q_bar, T_bar), F_a = T_a q_a: the load is stiff
        // relative to a small tension near the tail, so a fixed point would not converge.
        let mut f_a = f_b + distributed_load(model, sec, &q_b, &u, t_b, zm).force * h;
        if tail_cell && f_a.norm() == 0.0 {
            f_a = q_b * 1e-9;
        }
        for _ in 0..50 {
            let t_a = f_a.norm();
            let q_a = if t_a > 0.0 { f_a / t_a } else { q_b };
            let (qm, wq) = if tail_cell { (q_a, 1.0) } else { ((q_a + q_b) * 0.5, 0.5) };
            let load = distributed_load(model, sec, &qm, &u, 0.5 * (t_a + t_b), zm);
            let g = f_a - f_b - load.force * h;
            let dq_df = if t_a > 0.0 { (Matrix3::identity() - q_a * q_a.transpose()) / t_a } else { Matrix3::zeros() };
            let dg = Matrix3::identity() - (load.d_q * dq_df * wq + load.d_t * q_a.transpose() * 0.5) * h;
            let Some(step) = dg.lu().solve(&(-g)) else { break };
            // Keep the tension from flipping sign in one step.
            let mut lambda = 1.0;
            while lambda > 1e-3 && (f_a + step * lambda).dot(&f_a) <= 0.0 {
                lambda *= 0.5;
            }
            f_a += step * lambda;
            if step.norm() * lambda <= 1e-13 * (1.0 + f_a.norm()) {
                break;
            }
        }
        let t_a = f_a.norm();
        let q_a = if t_a > 0.0 { f_a / t_a } else { q_b };
        if free && i == nn - 1 {
            set(y, nn, q_a, 0.0);
        }
        set(y, i, q_a, t_a);
        q_b = q_a;
        t_b = t_a;
    }
}

/// The steady state of a straight tow at `tow_velocity` (horizontal, m/s).
pub fn steady(stepper: &mut Stepper<'_>, tow_velocity: Vector3<f64>) -> Result<Vec<f64>, SteadyError> {
    let top = TopBc { velocity: tow_velocity, z: -stepper.model.tow_depth };
    let mut y = march_from_tail(stepper.model, &stepper.disc, tow_velocity);
    let t_ref = (0..stepper.disc.grid.nodes()).map(|j| stepper.disc.tension(&y, j)).fold(1.0f64, f64::max);
    stepper.set_scales(tow_velocity.norm(), t_ref);
    let max_iter = stepper.max_iter;
    let tol = stepper.tol;
    stepper.max_iter = max_iter.max(30);
    stepper.tol = tol.min(1e-10);
    let out = stepper.solve_steady(&mut y, top);
    stepper.max_iter = max_iter;
    stepper.tol = tol;
    out?;
    Ok(y)
}
