//! The steady straight tow: a march from the tail gives a close guess, Newton on the steady
//! residual (the time stepper's residual with zero rates) makes it exact. It is the tow in the
//! current of the model's time 0; a steady tow at another time is solved in the model with its
//! current frozen there ([`crate::model::Current::frozen_at`]).

use nalgebra::{Matrix3, Vector3};

use super::stepper::{NewtonError, Stepper};
use crate::ad::Quat;
use crate::disc::full::{self, FullDiscretisation};
use crate::disc::{var, AnyDisc, Boundary, Discretisation, Grid};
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
pub(crate) fn march_from_tail(model: &CableModel, disc: &Discretisation, tow_velocity: Vector3<f64>) -> Vec<f64> {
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
        TailModel::Drogue { drag_area, weight, .. } => {
            let drag_factor = model.drogue_drag_factor(drag_area);
            let (uc, _) = model.current.at(0.0, z[nn]);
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
            let (uc, _) = model.current.at(0.0, z[nn]);
            let rel = u - uc;
            let back = if rel.norm() > 0.0 { -rel / rel.norm() } else { Vector3::zeros() };
            let q_at = |b: f64| (back * b.cos() + down * b.sin()).normalize();
            let normal_load = |b: f64| {
                let q = q_at(b);
                let n = back * (-b.sin()) + down * b.cos();
                distributed_load(model, sec, &q, &u, 0.0, 0.0, z[nn]).force.dot(&n)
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
        let mut f_a = f_b + distributed_load(model, sec, &q_b, &u, t_b, 0.0, zm).force * h;
        if tail_cell && f_a.norm() == 0.0 {
            f_a = q_b * 1e-9;
        }
        for _ in 0..50 {
            let t_a = f_a.norm();
            let q_a = if t_a > 0.0 { f_a / t_a } else { q_b };
            let (qm, wq) = if tail_cell { (q_a, 1.0) } else { ((q_a + q_b) * 0.5, 0.5) };
            let load = distributed_load(model, sec, &qm, &u, 0.5 * (t_a + t_b), 0.0, zm);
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

/// The shortest rotation taking unit vector `a` to unit vector `b` (they must not be opposite).
fn arc(a: &Vector3<f64>, b: &Vector3<f64>) -> Quat<f64> {
    let c = a.cross(b);
    let q = [1.0 + a.dot(b), c.x, c.y, c.z];
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    Quat([q[0] / n, q[1] / n, q[2] / n, q[3] / n])
}

/// Frames along the cable from tangents, by parallel transport from a frame whose third axis is
/// the first tangent (so the frames carry no twist).
pub(crate) fn frames_from_tangents(tangents: &[Vector3<f64>]) -> Vec<[f64; 4]> {
    let z = Vector3::new(0.0, 0.0, 1.0);
    let q0 = tangents[0];
    let mut p = if q0.dot(&z) > -0.5 { arc(&z, &q0) } else { arc(&-z, &q0).mul(Quat([0.0, 1.0, 0.0, 0.0])) };
    let mut out = Vec::with_capacity(tangents.len());
    out.push(p.0);
    for w in tangents.windows(2) {
        p = arc(&w[0], &w[1]).mul(p);
        out.push(p.0);
    }
    out
}

/// The steady state of a straight tow at `tow_velocity` (horizontal, m/s).
pub fn steady(stepper: &mut Stepper<'_>, tow_velocity: Vector3<f64>) -> Result<Vec<f64>, SteadyError> {
    steady_with_tail_torque(stepper, tow_velocity, 0.0)
}

/// The steady state with a twisting moment `tail_torque` (N m) held at the tail (torsion only).
pub fn steady_with_tail_torque(
    stepper: &mut Stepper<'_>,
    tow_velocity: Vector3<f64>,
    tail_torque: f64,
) -> Result<Vec<f64>, SteadyError> {
    if let AnyDisc::Full(d) = &stepper.disc {
        let d = d.clone();
        return steady_full(stepper, &d, tow_velocity, tail_torque);
    }
    let AnyDisc::Reduced(disc) = &stepper.disc else { unreachable!() };
    let top = Boundary::new(tow_velocity, -stepper.model.tow_depth);
    let mut y = march_from_tail(stepper.model, disc, tow_velocity);
    let t_ref = (0..disc.grid.nodes()).map(|j| disc.tension(&y, j)).fold(1.0f64, f64::max);
    let grid = disc.grid.clone();
    stepper.set_scales(tow_velocity.norm(), t_ref, 1.0);
    let model = stepper.model;
    match solve_exactly(stepper, &mut y, top) {
        Ok(_) => Ok(y),
        // A weightless drogue in still water pulls nothing: its end hangs as a free end would
        // (no tension, the tangent continued), and the drogue's balance alone leaves that
        // tangent undetermined. Solve the hanging cable with a free end instead.
        Err(NewtonError::Singular { .. }) if idle_drogue(model, tow_velocity) => {
            let mut free = model.clone();
            free.tail = TailModel::Free;
            let free_disc = Discretisation::new(&free, grid);
            let mut y = march_from_tail(&free, &free_disc, tow_velocity);
            let mut st = Stepper::new(&free, free_disc, 1.0, stepper.tol, stepper.max_iter);
            st.set_scales(tow_velocity.norm(), t_ref, 1.0);
            solve_exactly(&mut st, &mut y, top)?;
            Ok(y)
        }
        Err(e) => Err(e.into()),
    }
}

/// A drogue with no weight in water and no flow past it at the tow velocity: it pulls nothing.
fn idle_drogue(model: &CableModel, tow_velocity: Vector3<f64>) -> bool {
    match model.tail {
        TailModel::Drogue { weight, .. } => {
            let deepest = -model.tow_depth - model.length();
            let (uc, _) = model.current.at(0.0, deepest);
            let (uc0, _) = model.current.at(0.0, -model.tow_depth);
            weight == 0.0 && (tow_velocity - uc).norm() == 0.0 && (tow_velocity - uc0).norm() == 0.0
        }
        TailModel::Free => false,
    }
}

fn solve_exactly(stepper: &mut Stepper<'_>, y: &mut [f64], top: Boundary) -> Result<usize, NewtonError> {
    let (max_iter, tol) = (stepper.max_iter, stepper.tol);
    stepper.max_iter = max_iter.max(40);
    stepper.tol = tol.min(1e-10);
    let out = stepper.solve_steady(y, top);
    stepper.max_iter = max_iter;
    stepper.tol = tol;
    out
}

/// The complete model's steady tow: the reduced march's shape as a guess (frames by parallel
/// transport, moments zero), then Newton; if that fails, load continuation from a straight cable.
fn steady_full(
    stepper: &mut Stepper<'_>,
    disc: &FullDiscretisation,
    vel: Vector3<f64>,
    tail_torque: f64,
) -> Result<Vec<f64>, SteadyError> {
    let model = stepper.model;
    let reduced = Discretisation::new(model, disc.grid.clone());
    let yr = march_from_tail(model, &reduced, vel);
    let nn = disc.grid.nodes();
    let heading = vel.x.atan2(vel.y).to_degrees();
    let clamp = Boundary::clamped_tangent(model, if vel.norm() > 0.0 { heading } else { 0.0 });
    let build = |tangents: &[Vector3<f64>], tensions: &[f64], depths: &[f64]| {
        let frames = frames_from_tangents(tangents);
        let mut y = vec![0.0; disc.n()];
        for j in 0..nn {
            let b = disc.node_offset(j);
            y[b..b + 4].copy_from_slice(&frames[j]);
            for k in 0..3 {
                y[b + full::U + k] = vel[k];
            }
            y[b + full::F + 2] = tensions[j];
            if let Some(o) = disc.lay.z {
                y[b + o] = depths[j];
            }
        }
        y
    };
    let tangents: Vec<_> = (0..nn).map(|j| reduced.q(&yr, j)).collect();
    let tensions: Vec<_> = (0..nn).map(|j| reduced.tension(&yr, j)).collect();
    let r = reduced.positions(model, &yr, Vector3::new(0.0, 0.0, -model.tow_depth));
    let depths: Vec<_> = r.iter().map(|p| p.z).collect();
    let t_ref = tensions.iter().cloned().fold(1.0f64, f64::max);
    let m_ref = model.sections.iter().filter_map(|s| s.bending).fold(1.0f64, f64::max) * 1e-3;
    stepper.set_scales(vel.norm(), t_ref, m_ref);
    let mut y = build(&tangents, &tensions, &depths);
    let top_for = |y: &[f64]| Boundary {
        velocity: vel,
        z: -model.tow_depth,
        frame_ref: disc.quaternion(y, 0),
        clamp,
        tail_torque,
        time: 0.0,
        reel: None,
    };
    let top = top_for(&y);
    let first = solve_exactly(stepper, &mut y, top);
    if first.is_ok() {
        return Ok(y);
    }
    // Load continuation from a straight cable along the held (or first) tangent.
    let dir = clamp.unwrap_or(tangents[0]);
    let straight = vec![dir; nn];
    let mut y =
        build(&straight, &vec![0.0; nn], &disc.grid.s.iter().map(|s| -model.tow_depth + dir.z * s).collect::<Vec<_>>());
    let mut last = first.err();
    for lambda in [0.0, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0] {
        if let AnyDisc::Full(d) = &mut stepper.disc {
            d.gravity_scale = lambda;
        }
        let top = top_for(&y);
        match solve_exactly(stepper, &mut y, top) {
            Ok(_) => last = None,
            Err(e) => {
                last = Some(e);
                break;
            }
        }
    }
    if let AnyDisc::Full(d) = &mut stepper.disc {
        d.gravity_scale = 1.0;
    }
    match last {
        None => Ok(y),
        Some(e) => Err(e.into()),
    }
}
