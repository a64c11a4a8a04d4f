//! The complete model's terms against the seed's scalar equations (50)-(62) at random states
//! away from the Euler-angle singularity: the quaternion form must give the same numbers.

mod common;

use std::sync::Arc;

use common::Lcg;
use towcable::model::full::{point_residual, FullJet};
use towcable::model::*;

fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [a1, b1, c1, d1] = a;
    let [a2, b2, c2, d2] = b;
    [
        a1 * a2 - b1 * b2 - c1 * c2 - d1 * d2,
        a1 * b2 + b1 * a2 + c1 * d2 - d1 * c2,
        a1 * c2 - b1 * d2 + c1 * a2 + d1 * b2,
        a1 * d2 + b1 * c2 - c1 * b2 + d1 * a2,
    ]
}
fn qz(a: f64) -> [f64; 4] {
    [(a / 2.0).cos(), 0.0, 0.0, (a / 2.0).sin()]
}
fn qx(a: f64) -> [f64; 4] {
    [(a / 2.0).cos(), (a / 2.0).sin(), 0.0, 0.0]
}
fn dqz(a: f64) -> [f64; 4] {
    [-0.5 * (a / 2.0).sin(), 0.0, 0.0, 0.5 * (a / 2.0).cos()]
}
fn dqx(a: f64) -> [f64; 4] {
    [-0.5 * (a / 2.0).sin(), 0.5 * (a / 2.0).cos(), 0.0, 0.0]
}
fn comb(terms: &[([f64; 4], f64)]) -> [f64; 4] {
    let mut o = [0.0; 4];
    for (q, k) in terms {
        for i in 0..4 {
            o[i] += q[i] * k;
        }
    }
    o
}

/// `p = qz(phi) qx(theta) qz(psi)` (the seed's z-x-z sequence) and its derivative along
/// angle rates `(dphi, dtheta, dpsi)`.
fn euler_quat(phi: f64, th: f64, psi: f64, d: [f64; 3]) -> ([f64; 4], [f64; 4]) {
    let p = qmul(qmul(qz(phi), qx(th)), qz(psi));
    let dp = comb(&[
        (qmul(qmul(dqz(phi), qx(th)), qz(psi)), d[0]),
        (qmul(qmul(qz(phi), dqx(th)), qz(psi)), d[1]),
        (qmul(qmul(qz(phi), qx(th)), dqz(psi)), d[2]),
    ]);
    (p, dp)
}

fn model(twist: TwistMeasure) -> (CableModel, SectionModel) {
    let hydro = HydroSection { density: 1025.0, diameter: 0.04, cn: 1.4, ct: 0.02, ca: 1.0 };
    let mu_a = 1025.0 * std::f64::consts::PI * 0.04f64.powi(2) / 4.0;
    let sec = SectionModel {
        name: "s".into(),
        length: 100.0,
        mass: 2.5,
        weight: 11.0,
        compliance: Some(1.0 / 4e5),
        added_mass: Some(AddedMass { normal: mu_a, tangential: mu_a }),
        hydro,
        bending: Some(700.0),
        torsion: Some(TorsionModel { a4: 300.0, a2: 40.0, a3: 25.0 }),
        rotary_inertia: Some(0.7),
    };
    let m = CableModel {
        sections: vec![sec.clone()],
        drag: Arc::new(Morison),
        current: CurrentProfile::default().into(),
        tail: TailModel::Free,
        tow_depth: 0.0,
        density: 1025.0,
        effects: vec![
            Effect::Drag,
            Effect::AddedMass,
            Effect::Extension,
            Effect::Bending,
            Effect::Torsion,
            Effect::RotaryInertia,
        ],
        twist_measure: twist,
        tow_end: TowEnd::Pinned,
    };
    (m, sec)
}

fn check(twist: TwistMeasure, seed: u64) {
    let (model, sec) = model(twist);
    let mut rng = Lcg(seed);
    let ei = sec.bending.unwrap();
    let tor = sec.torsion.unwrap();
    let i0 = sec.rotary_inertia.unwrap();
    let a1 = 1.0 / sec.compliance.unwrap();
    for _ in 0..300 {
        let mut r = |a: f64| rng.uniform(-a, a);
        let (phi, th, psi) = (r(3.1), 1.57 + r(1.3), r(3.1));
        let (ps, ts, qs) = (r(0.1), r(0.1), r(0.1)); // phi', theta', psi'
        let (pt, tt, qt) = (r(0.3), r(0.3), r(0.3)); // time rates
        let (ptt, ttt, qtt) = (r(0.2), r(0.2), r(0.2)); // second time derivatives
        let f = [r(500.0), r(500.0), 1500.0 + r(900.0)];
        let f_s = [r(20.0), r(20.0), r(20.0)];
        let f_t = [r(5.0), r(5.0), r(50.0)];
        let m = [r(40.0), r(40.0), r(30.0)];
        let m_s = [r(3.0), r(3.0), r(3.0)];
        let m_t = [r(1.0), r(1.0), r(2.0)];
        let u = [r(3.0), r(3.0), r(1.0)];
        let u_s = [r(0.1), r(0.1), r(0.1)];
        let u_t = [r(0.5), r(0.5), r(0.5)];
        let (sp, cp, st, ct, sq, cq) = (phi.sin(), phi.cos(), th.sin(), th.cos(), psi.sin(), psi.cos());
        // (33) and its time derivative.
        let w = [pt * st * sq + tt * cq, pt * st * cq - tt * sq, pt * ct + qt];
        let w_t = [
            ptt * st * sq + pt * tt * ct * sq + pt * qt * st * cq + ttt * cq - tt * qt * sq,
            ptt * st * cq + pt * tt * ct * cq - pt * qt * st * sq - ttt * sq - tt * qt * cq,
            ptt * ct - pt * tt * st + qtt,
        ];
        let (p, p_s) = euler_quat(phi, th, psi, [ps, ts, qs]);
        let (_, p_t) = euler_quat(phi, th, psi, [pt, tt, qt]);
        let jet = FullJet { p, p_s, p_t, u, u_s, u_t, f, f_s, f_t, m, m_s, m_t, w, w_t, z: -5.0, t: 0.0 };
        let ours = point_residual(&model, &sec, &jet);

        // The seed. Stretch from the coupled laws as the model inverts them.
        let ((eps, tau_law), (de_dt, de_dmt)) = towcable::model::full::strain_and_rates(&sec, f[2], m[2]);
        let e = 1.0 + eps;
        let e_t = de_dt * f_t[2] + de_dmt * m_t[2];
        let [v1, v2, t] = f;
        let [v1s, v2s, tsd] = f_s;
        let [uu, vv, ww] = u;
        let e3 = nalgebra::Vector3::new(sp * st, -cp * st, ct);
        let uvec = nalgebra::Vector3::from(u);
        let a = uvec.dot(&e3);
        let un = (uvec - e3 * a).norm();
        let kn = 0.5 * 1025.0 * sec.hydro.cn * sec.hydro.diameter;
        let kt = 0.5 * 1025.0 * sec.hydro.ct * std::f64::consts::PI * sec.hydro.diameter;
        let (dn, dt) = (kn * un * un, -kt * a.abs() * a);
        let k = e * dn / un;
        let mu = sec.mass + sec.added_mass.unwrap().normal;
        let x50 = tsd * (sp * st)
            + t * (ps * cp * st + ts * sp * ct)
            + v1s * (cp * cq - sp * ct * sq)
            + v1 * (-ps * sp * cq - qs * cp * sq - ps * cp * ct * sq + ts * sp * st * sq - qs * sp * ct * cq)
            + v2s * (-cp * sq - sp * ct * cq)
            + v2 * (ps * sp * sq - qs * cp * cq - ps * cp * ct * cq + ts * sp * st * cq + qs * sp * ct * sq)
            + k * (-uu * cp * cp * st * st - uu * ct * ct - vv * cp * sp * st * st + ww * sp * ct * st)
            + e * dt * (sp * st)
            - mu * u_t[0];
        let y51 = tsd * (-cp * st)
            + t * (ps * sp * st - ts * cp * ct)
            + v1s * (sp * cq + cp * ct * sq)
            + v1 * (ps * cp * cq - qs * sp * sq - ps * sp * ct * sq - ts * cp * st * sq + qs * cp * ct * cq)
            + v2s * (-sp * sq + cp * ct * cq)
            + v2 * (-ps * cp * sq - qs * sp * cq - ps * sp * ct * cq - ts * cp * st * cq - qs * cp * ct * sq)
            + k * (-uu * cp * sp * st * st - vv * sp * sp * st * st - vv * ct * ct - ww * cp * ct * st)
            + e * dt * (-cp * st)
            - mu * u_t[1];
        let z52 = tsd * ct
            + t * (-ts * st)
            + v1s * (st * sq)
            + v1 * (ts * ct * sq + qs * st * cq)
            + v2s * (st * cq)
            + v2 * (ts * ct * cq - qs * st * sq)
            + k * (uu * sp * ct * st - vv * cp * ct * st - ww * st * st)
            + e * dt * ct
            - sec.weight
            - mu * u_t[2];
        let [m1, m2, mt] = m;
        let [m1s, m2s, mts] = m_s;
        let r53 = m1s + m2 * (-ps * ct - qs) + mt * (ps * st * cq - ts * sq)
            - e * v2
            - i0 * (ptt * st * sq + ttt * cq + pt * pt * ct * st * cq + 2.0 * pt * qt * st * cq - 2.0 * tt * qt * sq);
        let r54 = m1 * (ps * ct + qs) + m2s + mt * (-ps * st * sq - ts * cq) + e * v1
            - i0 * (ptt * st * cq - ttt * sq - pt * pt * ct * st * sq - 2.0 * pt * qt * st * sq - 2.0 * tt * qt * cq);
        let r55 = m1 * (-ps * st * cq + ts * sq) + m2 * (ps * st * sq + ts * cq) + mts
            - 2.0 * i0 * (ptt * ct - pt * tt * st + qtt);
        let r58 = e * m1 - ei * (ps * st * sq + ts * cq);
        let r59 = e * m2 - ei * (ps * st * cq - ts * sq);
        let tau_seed = match twist {
            TwistMeasure::Geometric => ps * ct + qs,
            TwistMeasure::Report => qs,
        };
        let r56 = mt - tor.a4 * tau_seed - tor.a3 * (e - 1.0);
        let r57 = t - a1 * (e - 1.0) - tor.a2 * tau_seed;
        let c60 = u_s[0] - (e_t * sp * st + e * (cp * st * pt + sp * ct * tt));
        let c61 = u_s[1] + (e_t * cp * st + e * (-sp * st * pt + cp * ct * tt));
        let c62 = u_s[2] - (e_t * ct - e * st * tt);
        let seed_eqs = [x50, y51, z52, c60, c61, c62, r53, r54, r55, -r58 / ei, -r59 / ei, -r56 / tor.a4];
        for (i, (o, s)) in ours.iter().zip(seed_eqs.iter()).enumerate() {
            let scale = if i < 3 { 1e3 } else { 1.0 };
            assert!((o - s).abs() < 1e-9 * scale, "equation {i}: ours {o}, seed {s} (twist {twist:?})");
        }
        assert!((r57 - tor.a2 / tor.a4 * r56).abs() < 1e-9 * a1 * 1e-3, "(57) consistent with (56)");
        for (i, v) in ours[12..15].iter().enumerate() {
            assert!(v.abs() < 1e-12, "angular velocity {i}: {v}");
        }
        let _ = tau_law;
    }
}

#[test]
fn complete_model_equals_seed_eqs_50_to_62_geometric_twist() {
    check(TwistMeasure::Geometric, 5);
}

#[test]
fn complete_model_equals_seed_eqs_50_to_62_with_the_reports_twist_law() {
    check(TwistMeasure::Report, 6);
}
