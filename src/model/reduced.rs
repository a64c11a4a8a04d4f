//! The reduced (tension and drag) model at a point: the terms of eqs (66)-(71) in vector form,
//! each with its exact derivatives, for the discretisation to average over a box.

use nalgebra::{Matrix3, Vector3};

use super::{CableModel, SectionModel};

/// Stretch `e(T)` and `de/dT`: `1 + T/EA` with extension, `1` without.
#[inline]
pub fn stretch(sec: &SectionModel, tension: f64) -> (f64, f64) {
    match sec.compliance {
        Some(c) => (1.0 + c * tension, c),
        None => (1.0, 0.0),
    }
}

/// The distributed load `S = -w0 z^ + e D(u - u_c(z), q/|q|)` and its derivatives.
#[derive(Clone, Copy, Debug)]
pub struct LoadEval {
    /// Load per unit unstretched length, N/m.
    pub force: Vector3<f64>,
    /// `dS/dq` (q need not be exactly unit: the box average of two unit vectors is not).
    pub d_q: Matrix3<f64>,
    /// `dS/du`.
    pub d_u: Matrix3<f64>,
    /// `dS/dT` through the stretch (`dS/de` from [`load_with_stretch`]).
    pub d_t: Vector3<f64>,
    /// `dS/dz` (through a sheared current).
    pub d_z: Vector3<f64>,
}

/// The distributed load for a given stretch `e`, with `dS/de` in place of `dS/dT`; the weight is
/// scaled by `weight_scale` (1, or less during a load continuation).
// The load's arguments are the point's state, time and height: no struct would say more.
#[allow(clippy::too_many_arguments)]
pub fn load_with_stretch(
    model: &CableModel,
    sec: &SectionModel,
    q: &Vector3<f64>,
    u: &Vector3<f64>,
    e: f64,
    time: f64,
    z: f64,
    weight_scale: f64,
) -> LoadEval {
    let qn = q.norm();
    let t = q / qn;
    let (uc, duc) = model.current.at(time, z);
    let rel = u - uc;
    let drag = model.drag.eval(&sec.hydro, &rel, &t);
    let dt_dq = (Matrix3::identity() - t * t.transpose()) / qn;
    LoadEval {
        force: drag.force * e - Vector3::new(0.0, 0.0, sec.weight * weight_scale),
        d_q: drag.d_tangent * dt_dq * e,
        d_u: drag.d_rel_velocity * e,
        d_t: drag.force,
        d_z: -(drag.d_rel_velocity * duc) * e,
    }
}

/// Distributed load on a section at state `(q, u, T, z)` at time `time` (the current's clock).
pub fn distributed_load(
    model: &CableModel,
    sec: &SectionModel,
    q: &Vector3<f64>,
    u: &Vector3<f64>,
    tension: f64,
    time: f64,
    z: f64,
) -> LoadEval {
    let (e, de) = stretch(sec, tension);
    let mut l = load_with_stretch(model, sec, q, u, e, time, z, 1.0);
    l.d_t *= de;
    l
}

/// Inertia force `M(q) a` with `M = (mu0 + m_n) I + (m_t - m_n) t t^T`, `t = q/|q|`.
#[derive(Clone, Copy, Debug)]
pub struct InertiaEval {
    /// `M a`, N/m.
    pub force: Vector3<f64>,
    /// `dM a / da = M`.
    pub d_a: Matrix3<f64>,
    /// `dM a / dq`.
    pub d_q: Matrix3<f64>,
}

/// Inertia of a section with its added mass, if bound.
pub fn inertia(sec: &SectionModel, q: &Vector3<f64>, a: &Vector3<f64>) -> InertiaEval {
    match sec.added_mass {
        None => InertiaEval { force: a * sec.mass, d_a: Matrix3::identity() * sec.mass, d_q: Matrix3::zeros() },
        Some(am) => {
            let qn = q.norm();
            let t = q / qn;
            let k = am.tangential - am.normal;
            let at = a.dot(&t);
            let dt_dq = (Matrix3::identity() - t * t.transpose()) / qn;
            InertiaEval {
                force: a * (sec.mass + am.normal) + t * (k * at),
                d_a: Matrix3::identity() * (sec.mass + am.normal) + t * t.transpose() * k,
                d_q: (t * a.transpose() + Matrix3::identity() * at) * dt_dq * k,
            }
        }
    }
}

/// A point state with its derivatives along the cable and in time, for the continuous residual.
#[derive(Clone, Copy, Debug)]
pub struct PointJet {
    /// Unit tangent and its `s0`- and `t`-derivatives.
    pub q: Vector3<f64>,
    /// `dq/ds0`.
    pub q_s: Vector3<f64>,
    /// `dq/dt`.
    pub q_t: Vector3<f64>,
    /// Velocity.
    pub u: Vector3<f64>,
    /// `du/ds0`.
    pub u_s: Vector3<f64>,
    /// `du/dt`.
    pub u_t: Vector3<f64>,
    /// Tension.
    pub tension: f64,
    /// `dT/ds0`.
    pub tension_s: f64,
    /// `dT/dt`.
    pub tension_t: f64,
    /// Height (z up).
    pub z: f64,
    /// Time, s (the current's clock).
    pub t: f64,
}

/// Momentum balance, eqs (66)-(68): `(T q)_s + S - M a`, from the tension flux's derivative
/// along the cable, the distributed load and the inertia force. The discretisation differences
/// the flux across a cell and passes its load and inertia at the cell centre.
#[inline]
pub fn momentum(flux_s: &Vector3<f64>, load: &LoadEval, inert: &InertiaEval) -> Vector3<f64> {
    flux_s + load.force - inert.force
}

/// The rate of the stretched tangent, `d(e q)/dt = e q_t + q de/dT T_t`.
#[inline]
pub fn stretched_tangent_rate(
    sec: &SectionModel,
    q: &Vector3<f64>,
    q_t: &Vector3<f64>,
    tension: f64,
    tension_t: f64,
) -> Vector3<f64> {
    let (e, de) = stretch(sec, tension);
    q_t * e + q * (de * tension_t)
}

/// Compatibility, eqs (69)-(71): `u_s - d(e q)/dt` (the velocity's change along the cable is
/// the stretched tangent's rate).
#[inline]
pub fn compatibility(u_s: &Vector3<f64>, stretched_rate: &Vector3<f64>) -> Vector3<f64> {
    u_s - stretched_rate
}

/// The continuous reduced-model residual at a point: `[momentum (3), compatibility (3)]`.
/// Zero for an exact solution; the discretisation is its box average, built from the same
/// [`momentum`], [`compatibility`], [`distributed_load`], [`inertia`] and
/// [`stretched_tangent_rate`].
pub fn point_residual(model: &CableModel, sec: &SectionModel, p: &PointJet) -> [f64; 6] {
    let load = distributed_load(model, sec, &p.q, &p.u, p.tension, p.t, p.z);
    let inert = inertia(sec, &p.q, &p.u_t);
    let mom = momentum(&(p.q * p.tension_s + p.q_s * p.tension), &load, &inert);
    let comp = compatibility(&p.u_s, &stretched_tangent_rate(sec, &p.q, &p.q_t, p.tension, p.tension_t));
    [mom.x, mom.y, mom.z, comp.x, comp.y, comp.z]
}

/// Drag of the tail drogue, `-k |U| U`, and its derivative with respect to `U`.
pub(crate) fn drogue_drag(k: f64, rel: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    // |U| regularised as sqrt(|U|^2 + u0^2): the drag keeps a derivative at zero flow (a
    // drogue that starts from rest pulls as soon as it moves) and changes by at most
    // k u0^2 / 2 (1.3 mN for the reference drogue).
    let n = (rel.norm_squared() + DROGUE_LINEAR_BELOW_M_S * DROGUE_LINEAR_BELOW_M_S).sqrt();
    let jac = (Matrix3::identity() * n + rel * rel.transpose() / n) * (-k);
    (-rel * (k * n), jac)
}

/// Below about this relative speed, m/s, the drogue's drag turns from quadratic to linear.
pub(crate) const DROGUE_LINEAR_BELOW_M_S: f64 = 0.01;
