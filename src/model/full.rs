//! The complete field equations (seed eqs 50-62) in a singularity-free form: the body frame is a
//! unit quaternion `p`, forces and moments are carried in body components
//! `F_b = (V1, V2, T)`, `M_b = (M1, M2, Mt)`, and the Darboux vector is `kappa = 2 vec(p* p')`.
//!
//! ```text
//!   (R F_b)' - w0 z^ + e D - M(e3) du/dt = 0                       (50)-(52)
//!   M_b' + kappa x M_b + e z^ x F_b - tau_rot = 0                   (53)-(55), body components
//!   e M1 = EI kappa1,  e M2 = EI kappa2                             (58)-(59)
//!   Mt = A4 tau + A3 (e-1),  T = A1 (e-1) + A2 tau                  (56)-(57)
//!   u' = d(e e3)/dt,  omega = 2 vec(p* dp/dt)                       (60)-(62), (33)
//! ```
//!
//! `tau` is the geometric twist `kappa3` (default) or the report's `psi'`. Without `torsion` the
//! frame is the twist-free (Bishop) frame, `kappa3 = 0` and `Mt = 0`; then only the two bending
//! components of the moment balance are imposed, and the rotary inertia is that of a non-spinning
//! section, `I0 e3 x d^2 e3/dt^2`.

use nalgebra::Vector3;

use crate::ad::{Quat, Real, V3};

use super::reduced::load_with_stretch;
use super::{CableModel, SectionModel, TwistMeasure};

/// Under compression a cable buckles instead of pushing: below zero tension its axial compliance
/// rises smoothly from `1/EA` to `SLACK_SOFTENING / EA` over a few [`SLACK_TRANSITION_N`].
pub(crate) const SLACK_SOFTENING: f64 = 100.0;
/// Tension scale of the slack law's transition, N.
pub(crate) const SLACK_TRANSITION_N: f64 = 10.0;

/// The slack law: `eps(T) = c T + (c_s - c) T0 softminus(T/T0)`, `softminus(x) = -ln(1 + e^-x)`.
/// Smooth and monotone; it equals `c T` to within `(c_s - c) T0 e^(-T/T0)` in tension, and leaves
/// a strain of `-(c_s - c) T0 ln 2` at zero tension. Returns the strain and `d eps / dT`.
fn slack_law<S: Real>(t: S, c: f64) -> (S, S) {
    let cs = c * SLACK_SOFTENING;
    let t0 = SLACK_TRANSITION_N;
    let x = t.scale(1.0 / t0);
    let one = S::cst(1.0);
    let (soft, sig) = if x.val() > 30.0 {
        let e = (-x).exp();
        (-e, e)
    } else if x.val() < -30.0 {
        (x, one)
    } else {
        let e = (-x).exp();
        (-(one + e).ln(), e / (one + e))
    };
    (t.scale(c) + soft.scale((cs - c) * t0), S::cst(c) + sig.scale(cs - c))
}

/// Axial strain `e - 1` and twist measure `tau` from tension and twisting moment, by inverting
/// the linear laws (56)-(57) and applying the slack law to the strain. Without extension the
/// strain is zero; without torsion so is `tau`.
pub fn strain<S: Real>(sec: &SectionModel, tension: S, mt: S) -> (S, S) {
    strain_and_rates(sec, tension, mt).0
}

/// [`strain`] and the derivatives `(d eps/dT, d eps/dMt)`.
pub fn strain_and_rates<S: Real>(sec: &SectionModel, tension: S, mt: S) -> ((S, S), (S, S)) {
    let zero = S::cst(0.0);
    match (sec.compliance, sec.torsion) {
        (Some(c), Some(t)) => {
            let a1 = 1.0 / c;
            let det = a1 * t.a4 - t.a2 * t.a3;
            let lin = (tension.scale(t.a4) - mt.scale(t.a2)).scale(1.0 / det);
            let tau = (mt.scale(a1) - tension.scale(t.a3)).scale(1.0 / det);
            let (eps, slope) = slack_law(lin.scale(a1), c);
            let k = slope.scale(a1);
            ((eps, tau), (k.scale(t.a4 / det), k.scale(-t.a2 / det)))
        }
        (Some(c), None) => {
            let (eps, slope) = slack_law(tension, c);
            ((eps, zero), (slope, zero))
        }
        (None, Some(t)) => ((zero, mt.scale(1.0 / t.a4)), (zero, zero)),
        (None, None) => ((zero, zero), (zero, zero)),
    }
}

/// Derivative of the tangent `e3(p)` along `dp` (any scaling of `p`).
pub(crate) fn d_tangent<S: Real>(p: Quat<S>, dp: Quat<S>) -> V3<S> {
    S::quat_tangent_rate(p.0, dp.0)
}

/// Body angular rate of a frame moving as `dp`: `2 vec(p* dp) / |p|^2` (as for `kappa` along s).
pub(crate) fn body_rate<S: Real>(p: Quat<S>, dp: Quat<S>) -> V3<S> {
    let r = p.conj().mul(dp).vec();
    r.mul(S::cst(2.0) / p.norm2())
}

/// Curvature-twist vector the constitutive laws give: `(e M1/EI, e M2/EI, kappa3)`, where
/// `kappa3 = tau` (geometric), `tau + phi' cos(theta)` (report's law, `azimuth_twist` supplies
/// `phi' cos(theta)`), or 0 without torsion.
pub(crate) fn law_curvature<S: Real>(
    sec: &SectionModel,
    e: S,
    m1: S,
    m2: S,
    tau: S,
    azimuth_twist: S,
    twist: TwistMeasure,
) -> V3<S> {
    let ei = sec.bending.expect("bending is on in the complete model");
    let k3 = match (sec.torsion, twist) {
        (None, _) => S::cst(0.0),
        (Some(_), TwistMeasure::Geometric) => tau,
        (Some(_), TwistMeasure::Report) => tau + azimuth_twist,
    };
    V3([(e * m1).scale(1.0 / ei), (e * m2).scale(1.0 / ei), k3])
}

/// `phi' cos(theta)` from the tangent and its derivative: `e3_z (e3 x e3')_z / (1 - e3_z^2)`.
/// Singular at a vertical tangent, as the report's twist law is.
pub(crate) fn azimuth_twist<S: Real>(e3: V3<S>, e3_s: V3<S>) -> S {
    let c = e3.cross(e3_s).at(2);
    let ez = e3.at(2);
    ez * c / (S::cst(1.0) - ez * ez)
}

/// Rotary-inertia torque in body components: Euler's equations with `I = diag(I0, I0, 2 I0)`
/// for a material (twisting) frame; for the twist-free frame, the non-spinning section's
/// `I0 e3 x d^2 e3/dt^2`, whose body components are `I0 (w1' - w3 w2, w2' + w3 w1, 0)`.
pub(crate) fn rotary_torque<S: Real>(i0: f64, w: V3<S>, wdot: V3<S>, material_frame: bool) -> V3<S> {
    let [w1, w2, w3] = w.0;
    let [a1, a2, a3] = wdot.0;
    if material_frame {
        V3([(a1 + w2 * w3).scale(i0), (a2 - w3 * w1).scale(i0), a3.scale(2.0 * i0)])
    } else {
        V3([(a1 - w3 * w2).scale(i0), (a2 + w3 * w1).scale(i0), S::cst(0.0)])
    }
}

/// A point state of the complete model with its derivatives along the cable (`_s`) and in time
/// (`_t`), all in `f64`, for the continuous residual.
#[derive(Clone, Copy, Debug)]
pub struct FullJet {
    /// Frame quaternion and its derivatives.
    pub p: [f64; 4],
    /// `dp/ds0`.
    pub p_s: [f64; 4],
    /// `dp/dt`.
    pub p_t: [f64; 4],
    /// Velocity.
    pub u: [f64; 3],
    /// `du/ds0`.
    pub u_s: [f64; 3],
    /// `du/dt`.
    pub u_t: [f64; 3],
    /// Body force `(V1, V2, T)`.
    pub f: [f64; 3],
    /// `d(V1, V2, T)/ds0`.
    pub f_s: [f64; 3],
    /// `d(V1, V2, T)/dt`.
    pub f_t: [f64; 3],
    /// Body moment `(M1, M2, Mt)`.
    pub m: [f64; 3],
    /// `d(M1, M2, Mt)/ds0`.
    pub m_s: [f64; 3],
    /// `dMt/dt` and the others.
    pub m_t: [f64; 3],
    /// Body angular velocity.
    pub w: [f64; 3],
    /// Its time derivative.
    pub w_t: [f64; 3],
    /// Height.
    pub z: f64,
    /// Time, s (the current's clock).
    pub t: f64,
}

/// The distributed load `e D(u - u_c(t, z), q/|q|) - w0 z^` (weight scaled by `weight_scale`) for
/// any scalar: its value and first derivatives from [`load_with_stretch`]'s exact Jacobian, so a
/// dual number carries `dS/d(q, u, e, z)` (the drag law itself is written for `f64`).
// Always inlined: with dual numbers each vector is a kilobyte, and a call copies them.
#[inline(always)]
// The load's arguments are the point's state, time and height: no struct would say more.
#[allow(clippy::too_many_arguments)]
pub fn load<S: Real>(
    model: &CableModel,
    sec: &SectionModel,
    q: V3<S>,
    u: V3<S>,
    e: S,
    time: f64,
    z: S,
    weight_scale: f64,
) -> V3<S> {
    let qv = Vector3::from(q.val());
    let uv = Vector3::from(u.val());
    let ev = e.val();
    let l = load_with_stretch(model, sec, &qv, &uv, ev, time, z.val(), weight_scale);
    let dq = q.sub(V3::cst(q.val()));
    let du = u.sub(V3::cst(u.val()));
    let de = e - S::cst(ev);
    let dz = z - S::cst(z.val());
    let mut out = [S::cst(0.0); 3];
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = S::cst(l.force[i]) + de.scale(l.d_t[i]) + dz.scale(l.d_z[i]);
        for m in 0..3 {
            acc += dq.at(m).scale(l.d_q[(i, m)]) + du.at(m).scale(l.d_u[(i, m)]);
        }
        *o = acc;
    }
    V3(out)
}

/// The inertia force `M(e3) a`: the section's mass and, when bound, its added mass normal and
/// along the tangent `q / |q|`.
// Always inlined: with dual numbers each vector is a kilobyte, and a call copies them.
#[inline(always)]
pub fn inertia<S: Real>(sec: &SectionModel, q: V3<S>, acc: V3<S>) -> V3<S> {
    match sec.added_mass {
        None => acc.scale(sec.mass),
        Some(am) => {
            let t = q.mul(S::cst(1.0) / q.norm());
            acc.scale(sec.mass + am.normal).add(t.mul(acc.dot(t).scale(am.tangential - am.normal)))
        }
    }
}

/// Momentum balance (50)-(52): `(R F_b)' + S - M a` from the internal force's flux.
// Always inlined: with dual numbers each vector is a kilobyte, and a call copies them.
#[inline(always)]
pub fn momentum<S: Real>(flux_s: V3<S>, load: V3<S>, inertia: V3<S>) -> V3<S> {
    flux_s.add(load).sub(inertia)
}

/// Compatibility (60)-(62): `u' - d(e e3)/dt`, with `d(e e3)/dt = e3 de/dt + e de3/dt`.
// Always inlined: with dual numbers each vector is a kilobyte, and a call copies them.
#[inline(always)]
pub fn compatibility<S: Real>(u_s: V3<S>, e3: V3<S>, e_t: S, e3_t: V3<S>, e: S) -> V3<S> {
    u_s.sub(e3.mul(e_t).add(e3_t.mul(e)))
}

/// The continuous residual of the complete model at a point:
/// `[momentum (3, inertial), compatibility (3, inertial), moment balance (3, body),
///   constitutive curvature (3, body), angular velocity (3, body)]`.
pub fn point_residual(model: &super::CableModel, sec: &SectionModel, j: &FullJet) -> [f64; 15] {
    let p = Quat(j.p);
    let [e1, e2, e3] = p.axes();
    let kappa = body_rate(p, Quat(j.p_s));
    let f = V3(j.f);
    let ((eps, tau), (de_dt, de_dmt)) = strain_and_rates(sec, j.f[2], j.m[2]);
    let e = 1.0 + eps;
    // Momentum: (R F_b)' = R (F_b' + kappa x F_b).
    let fs = V3(j.f_s).add(kappa.cross(f));
    let flux = e1.mul(fs.at(0)).add(e2.mul(fs.at(1))).add(e3.mul(fs.at(2)));
    let mom = momentum(flux, load(model, sec, e3, V3(j.u), e, j.t, j.z, 1.0), inertia(sec, e3, V3(j.u_t))).0;
    // Compatibility: u' = d(e e3)/dt.
    let edot = de_dt * j.f_t[2] + de_dmt * j.m_t[2];
    let e3dot = d_tangent(p, Quat(j.p_t));
    let comp = compatibility(V3(j.u_s), e3, edot, e3dot, e);
    // Moment balance in body components.
    let z = V3([0.0, 0.0, 1.0]);
    let mut g = V3(j.m_s).add(kappa.cross(V3(j.m))).add(z.cross(f).mul(e));
    if let Some(i0) = sec.rotary_inertia {
        g = g.sub(rotary_torque(i0, V3(j.w), V3(j.w_t), sec.torsion.is_some()));
    }
    // Constitutive laws as curvature.
    let e3_s = d_tangent(p, Quat(j.p_s));
    let law = law_curvature(sec, e, j.m[0], j.m[1], tau, azimuth_twist(e3, e3_s), model.twist_measure);
    let kres = kappa.sub(law);
    let wres = body_rate(p, Quat(j.p_t)).sub(V3(j.w));
    let mut out = [0.0; 15];
    out[..3].copy_from_slice(&mom);
    out[3..6].copy_from_slice(&comp.0);
    out[6..9].copy_from_slice(&g.0);
    out[9..12].copy_from_slice(&kres.0);
    out[12..15].copy_from_slice(&wres.0);
    out
}
