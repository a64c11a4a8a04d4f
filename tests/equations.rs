//! Every term against the seed's scalar equations, every Jacobian against finite differences.
//!
//! The seed-equation tests exercise the code the solver runs: `point_residual` is composed of the
//! same `model::reduced` terms (momentum, compatibility, load, inertia, stretched-tangent rate)
//! the discretisation's cells are built from, and
//! `solver_cell_is_the_point_residual_at_the_box_centre` checks the assembled cell rows against
//! it. Negative control: `cargo test --release --features negative-control --test equations`
//! flips the sign of the Morison drag the solver runs; run on 2026-12-14, it fails
//! `reduced_residual_equals_seed_eqs_66_to_71` and
//! `extensible_residual_equals_seed_eqs_50_to_52_and_60_to_62`; the other 10 pass (the
//! Jacobian tests and the cell test compare the solver with itself).

mod common;

use std::sync::Arc;

use common::Lcg;
use nalgebra::Vector3;
use towcable::disc::{Boundary, Discretisation, EvalPoint, Grid, Levels, Reel, ReelStep};
use towcable::model::reduced::{point_residual, PointJet};
use towcable::model::*;
use towcable::scene::{CurrentPoint, DrogueSpec, TailSpec};

fn test_model(compliance: Option<f64>, added: Option<AddedMass>) -> (CableModel, SectionModel) {
    let hydro = HydroSection { density: 1025.0, diameter: 0.04, cn: 1.4, ct: 0.02, ca: 1.0 };
    let sec = SectionModel {
        name: "s".into(),
        length: 100.0,
        mass: 2.5,
        weight: 11.0,
        compliance,
        added_mass: added,
        hydro,
        bending: None,
        torsion: None,
        rotary_inertia: None,
    };
    let model = CableModel {
        sections: vec![sec.clone()],
        drag: Arc::new(Morison),
        current: CurrentProfile::default().into(),
        tail: TailModel::Free,
        tow_depth: 0.0,
        density: 1025.0,
        effects: vec![Effect::Drag],
        twist_measure: TwistMeasure::Geometric,
        tow_end: TowEnd::Pinned,
    };
    (model, sec)
}

/// The seed's eqs (50)-(52) at V1 = V2 = 0 (= (66)-(68) when e = 1) and (60)-(62), written out
/// in Euler angles exactly as transcribed in field-equations.md.
#[allow(clippy::too_many_arguments)]
fn seed_residual(
    phi: f64,
    th: f64,
    phi_s: f64,
    th_s: f64,
    phi_t: f64,
    th_t: f64,
    t: f64,
    t_s: f64,
    e: f64,
    e_t: f64,
    uvw: [f64; 3],
    uvw_s: [f64; 3],
    uvw_t: [f64; 3],
    mu: f64,
    w0: f64,
    dn: f64,
    dt: f64,
    u_sin_alpha: f64,
) -> [f64; 6] {
    let (sp, cp, st, ct) = (phi.sin(), phi.cos(), th.sin(), th.cos());
    let [uu, vv, ww] = uvw;
    let k = if u_sin_alpha > 0.0 { e * dn / u_sin_alpha } else { 0.0 };
    let x = t_s * sp * st
        + t * (phi_s * cp * st + th_s * sp * ct)
        + k * (-uu * cp * cp * st * st - uu * ct * ct - vv * cp * sp * st * st + ww * sp * ct * st)
        + e * dt * sp * st
        - mu * uvw_t[0];
    let y = -t_s * cp * st
        + t * (phi_s * sp * st - th_s * cp * ct)
        + k * (-uu * cp * sp * st * st - vv * sp * sp * st * st - vv * ct * ct - ww * cp * ct * st)
        - e * dt * cp * st
        - mu * uvw_t[1];
    let z = t_s * ct - t * th_s * st + k * (uu * sp * ct * st - vv * cp * ct * st - ww * st * st) + e * dt * ct
        - w0
        - mu * uvw_t[2];
    // (60)-(62): u' = d/dt(e sin(phi) sin(theta)), v' = -d/dt(e cos(phi) sin(theta)), w' = d/dt(e cos(theta)).
    let c1 = uvw_s[0] - (e_t * sp * st + e * (cp * st * phi_t + sp * ct * th_t));
    let c2 = uvw_s[1] + (e_t * cp * st + e * (-sp * st * phi_t + cp * ct * th_t));
    let c3 = uvw_s[2] - (e_t * ct - e * st * th_t);
    [x, y, z, c1, c2, c3]
}

fn check_against_seed(compliance: Option<f64>, seed: u64) {
    let mu_a = 1025.0 * std::f64::consts::PI * 0.04f64.powi(2) / 4.0;
    let (model, sec) = test_model(compliance, Some(AddedMass { normal: mu_a, tangential: mu_a }));
    let mut rng = Lcg(seed);
    for _ in 0..200 {
        let phi = rng.uniform(0.0, std::f64::consts::TAU);
        let th = rng.uniform(0.2, 2.9);
        let (phi_s, th_s, phi_t, th_t) =
            (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
        let t = rng.uniform(10.0, 5e4);
        let t_s = rng.uniform(-20.0, 20.0);
        let t_t = rng.uniform(-100.0, 100.0);
        let uvw = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 1.0)];
        let uvw_s = [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)];
        let uvw_t = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)];
        let (sp, cp, st, ct) = (phi.sin(), phi.cos(), th.sin(), th.cos());
        let q = Vector3::new(sp * st, -cp * st, ct);
        let dq_dphi = Vector3::new(cp * st, sp * st, 0.0);
        let dq_dth = Vector3::new(sp * ct, -cp * ct, -st);
        let jet = PointJet {
            q,
            q_s: dq_dphi * phi_s + dq_dth * th_s,
            q_t: dq_dphi * phi_t + dq_dth * th_t,
            u: Vector3::from(uvw),
            u_s: Vector3::from(uvw_s),
            u_t: Vector3::from(uvw_t),
            tension: t,
            tension_s: t_s,
            tension_t: t_t,
            z: -10.0,
            t: 0.0,
        };
        let ours = point_residual(&model, &sec, &jet);
        // Morison magnitudes for the seed's generic D_n, D_t.
        let u = Vector3::from(uvw);
        let a = u.dot(&q);
        let un = (u - q * a).norm();
        let kn = 0.5 * 1025.0 * sec.hydro.cn * sec.hydro.diameter;
        let kt = 0.5 * 1025.0 * sec.hydro.ct * std::f64::consts::PI * sec.hydro.diameter;
        let (e, e_t) = match compliance {
            Some(c) => (1.0 + c * t, c * t_t),
            None => (1.0, 0.0),
        };
        let theirs = seed_residual(
            phi,
            th,
            phi_s,
            th_s,
            phi_t,
            th_t,
            t,
            t_s,
            e,
            e_t,
            uvw,
            uvw_s,
            uvw_t,
            sec.mass + mu_a,
            sec.weight,
            kn * un * un,
            -kt * a.abs() * a,
            un,
        );
        for k in 0..6 {
            let scale = if k < 3 { 1.0 + t * 0.1 + t_s.abs() } else { 1.0 };
            assert!((ours[k] - theirs[k]).abs() < 1e-11 * scale, "eq {k}: ours {} seed {}", ours[k], theirs[k]);
        }
    }
}

#[test]
fn reduced_residual_equals_seed_eqs_66_to_71() {
    check_against_seed(None, 1);
}

#[test]
fn extensible_residual_equals_seed_eqs_50_to_52_and_60_to_62() {
    check_against_seed(Some(1.0 / 3e5), 2);
}

#[test]
fn morison_added_mass_acts_on_the_normal_acceleration_only() {
    let m_n = 1.3;
    let (model, sec) = test_model(None, Some(AddedMass { normal: m_n, tangential: 0.0 }));
    let q = Vector3::new(0.6, 0.0, -0.8);
    let acc = Vector3::new(0.3, -0.2, 0.5);
    let zero = Vector3::zeros();
    let jet = PointJet {
        q,
        q_s: zero,
        q_t: zero,
        u: zero,
        u_s: zero,
        u_t: acc,
        tension: 0.0,
        tension_s: 0.0,
        tension_t: 0.0,
        z: 0.0,
        t: 0.0,
    };
    let r = point_residual(&model, &sec, &jet);
    let expect = -(acc * sec.mass + (acc - q * acc.dot(&q)) * m_n) - Vector3::new(0.0, 0.0, sec.weight);
    for k in 0..3 {
        assert!((r[k] - expect[k]).abs() < 1e-12);
    }
}

#[test]
fn vertical_tangent_is_an_ordinary_state() {
    let (model, sec) = test_model(Some(1e-6), None);
    let zero = Vector3::zeros();
    let jet = PointJet {
        q: Vector3::new(0.0, 0.0, -1.0),
        q_s: zero,
        q_t: zero,
        u: zero,
        u_s: zero,
        u_t: zero,
        tension: 1000.0,
        tension_s: -11.0,
        tension_t: 0.0,
        z: -5.0,
        t: 0.0,
    };
    let r = point_residual(&model, &sec, &jet);
    // Hanging at rest: T' q - w0 z^ = 0 when T' = w0 along a downward tangent.
    assert!(r.iter().all(|v| v.abs() < 1e-12), "{r:?}");
}

/// Compares the assembled Jacobian with central differences of the residual, entry by entry,
/// over the whole matrix (so the fixed band pattern is also checked for completeness).
fn check_jacobian(scene: &towcable::Scene, seed: u64) {
    check_jacobian_reeled(scene, seed, None);
}

/// [`check_jacobian`] with the winch at `reel` (scope, rate): its convective terms and the tow
/// point's moving material.
fn check_jacobian_reeled(scene: &towcable::Scene, seed: u64, reel: Option<(f64, f64)>) {
    let setup = scene.build().unwrap();
    let model = &setup.model;
    let disc = Discretisation::new(model, Grid::new(model, setup.segments));
    let n = disc.n();
    let nv = disc.nv;
    let mut rng = Lcg(seed);
    let mut y = vec![0.0; n];
    let mut yn = vec![0.0; n];
    let mut yd = vec![0.0; n];
    for j in 0..disc.grid.nodes() {
        let q = Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, -0.2)).normalize()
            * rng.uniform(0.95, 1.05);
        for k in 0..nv {
            let v = match k {
                0..=2 => q[k],
                3..=5 => rng.uniform(-3.0, 3.0),
                6 => rng.uniform(100.0, 5000.0),
                _ => rng.uniform(-300.0, -1.0),
            };
            y[j * nv + k] = v;
            yn[j * nv + k] = v * rng.uniform(0.9, 1.1);
            yd[j * nv + k] = rng.uniform(-0.1, 0.1) * v.abs().max(1.0);
        }
    }
    let lv = Levels { cy: 0.57, cd: 2.9 };
    let (mid, step) = reel_levels(model, reel);
    let vel = Boundary::new(Vector3::new(0.3, 2.9, 0.0), -3.0).with_reel(step);
    let eval = |y: &[f64], res: &mut [f64], jac: Option<&mut towcable::linalg::BandMatrix>| {
        let ym: Vec<f64> = (0..n).map(|j| yn[j] + lv.cy * (y[j] - yn[j])).collect();
        let ydm: Vec<f64> = (0..n).map(|j| yd[j] + lv.cd * (y[j] - yn[j])).collect();
        disc.assemble(
            model,
            &EvalPoint { y_new: y, y_mid: &ym, ydot_mid: &ydm, top: vel, levels: lv, time: 0.0, reel: mid },
            res,
            jac,
        );
    };
    let mut jac = disc.new_jacobian();
    let mut r0 = vec![0.0; n];
    eval(&y, &mut r0, Some(&mut jac));
    let mut rp = vec![0.0; n];
    let mut rm = vec![0.0; n];
    let mut worst = 0.0f64;
    for c in 0..n {
        let h = 1e-6 * y[c].abs().max(1.0);
        let mut yp = y.clone();
        yp[c] += h;
        eval(&yp, &mut rp, None);
        yp[c] -= 2.0 * h;
        eval(&yp, &mut rm, None);
        for r in 0..n {
            let fd = (rp[r] - rm[r]) / (2.0 * h);
            let ex = jac.get(r, c);
            let err = (fd - ex).abs() / (1.0 + ex.abs());
            worst = worst.max(err);
            assert!(err < 1e-5, "row {r} col {c} (node {}, var {}): exact {ex} fd {fd}", c / nv, c % nv);
        }
    }
    assert!(worst.is_finite());
}

/// A winch at `(scope as a share of the first section, rate)`: the mid level's and the step's.
fn reel_levels(model: &CableModel, reel: Option<(f64, f64)>) -> (Option<Reel>, Option<ReelStep>) {
    let Some((share, rate)) = reel else { return (None, None) };
    let l0 = model.sections[0].length;
    let start = Reel { scope: share * l0, rate: 0.6 * rate };
    let end = Reel { scope: (share + 0.01) * l0, rate };
    (Some(Reel { scope: (share + 0.005) * l0, rate: 0.8 * rate }), Some(ReelStep { start, end }))
}

#[test]
fn jacobian_matches_finite_differences_drogue_all_effects_sheared_current() {
    let mut s = common::reference_tow(3.0, 12, &["added_mass", "extension"]);
    s.water.current = vec![
        CurrentPoint { depth_m: 0.0, velocity_m_s: [0.0, 0.0] },
        CurrentPoint { depth_m: 200.0, velocity_m_s: [1.5, 0.2] },
    ];
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.3, weight_in_water_n: 40.0, mass_kg: 25.0 });
    check_jacobian(&s, 11);
    // Paying out and hauling in.
    check_jacobian_reeled(&s, 14, Some((0.9, 1.3)));
    check_jacobian_reeled(&s, 15, Some((1.2, -0.8)));
}

#[test]
fn jacobian_matches_finite_differences_free_end_reduced() {
    let mut s = common::reference_tow(3.0, 9, &[]);
    s.tail = TailSpec::Free;
    check_jacobian(&s, 12);
    check_jacobian_reeled(&s, 16, Some((1.05, 0.9)));
}

#[test]
fn jacobian_matches_finite_differences_uniform_current_extension_only() {
    let mut s = common::reference_tow(3.0, 10, &["extension"]);
    s.water.current = vec![CurrentPoint { depth_m: 0.0, velocity_m_s: [0.4, -0.3] }];
    check_jacobian(&s, 13);
}

#[test]
fn a_scene_without_a_sheared_current_carries_no_depth_unknown() {
    let s = common::reference_tow(3.0, 10, &[]);
    let setup = s.build().unwrap();
    let disc = Discretisation::new(&setup.model, Grid::new(&setup.model, 10));
    assert_eq!(disc.nv, 7);
    assert!(setup.model.sections.iter().all(|s| s.compliance.is_none() && s.added_mass.is_none()));
}

/// The complete model's Jacobian against central differences, every entry.
fn check_full_jacobian(scene: &towcable::Scene, seed: u64) {
    check_full_jacobian_reeled(scene, seed, None);
}

/// [`check_full_jacobian`] with the winch at `reel` (see [`reel_levels`]).
fn check_full_jacobian_reeled(scene: &towcable::Scene, seed: u64, reel: Option<(f64, f64)>) {
    use towcable::disc::full::FullDiscretisation;
    let setup = scene.build().unwrap();
    let model = &setup.model;
    let disc = FullDiscretisation::new(model, Grid::new(model, setup.segments));
    let n = disc.n();
    let mut rng = Lcg(seed);
    let mut y = vec![0.0; n];
    let mut yn = vec![0.0; n];
    let mut yd = vec![0.0; n];
    use towcable::disc::VarKind;
    for k in 0..n {
        let v = match disc.var_kind_at(k) {
            VarKind::Unit => rng.uniform(-1.0, 1.0),
            VarKind::Speed => rng.uniform(-3.0, 3.0),
            VarKind::Force => rng.uniform(-300.0, 5000.0),
            VarKind::Moment => rng.uniform(-50.0, 50.0),
            VarKind::Length => rng.uniform(-300.0, -1.0),
            VarKind::Rate => rng.uniform(-0.3, 0.3),
            VarKind::Strain => rng.uniform(-1e-3, 1e-3),
        };
        y[k] = v;
        yn[k] = v * rng.uniform(0.9, 1.1);
        yd[k] = rng.uniform(-0.1, 0.1) * v.abs().max(1.0);
    }
    let lv = Levels { cy: 0.57, cd: 2.9 };
    let top = Boundary {
        velocity: Vector3::new(0.3, 2.9, 0.0),
        z: -3.0,
        frame_ref: [0.9, 0.1, -0.2, 0.3],
        clamp: Some(Vector3::new(0.0, -0.8, -0.6)),
        tail_torque: 1.5,
        time: 0.0,
        reel: None,
    };
    let (mid, step) = reel_levels(model, reel);
    let top = top.with_reel(step);
    let eval = |y: &[f64], res: &mut [f64], jac: Option<&mut towcable::linalg::BandMatrix>| {
        let ym: Vec<f64> = (0..n).map(|j| yn[j] + lv.cy * (y[j] - yn[j])).collect();
        let ydm: Vec<f64> = (0..n).map(|j| yd[j] + lv.cd * (y[j] - yn[j])).collect();
        disc.assemble(
            model,
            &EvalPoint { y_new: y, y_mid: &ym, ydot_mid: &ydm, top, levels: lv, time: 0.0, reel: mid },
            res,
            jac,
        );
    };
    let mut jac = disc.new_jacobian();
    let mut r0 = vec![0.0; n];
    eval(&y, &mut r0, Some(&mut jac));
    let mut plain = vec![0.0; n];
    eval(&y, &mut plain, None);
    for r in 0..n {
        assert!((plain[r] - r0[r]).abs() <= 1e-12 * (1.0 + r0[r].abs()), "row {r}: f64 and dual residuals differ");
    }
    let mut rp = vec![0.0; n];
    let mut rm = vec![0.0; n];
    for c in 0..n {
        let h = 1e-6 * y[c].abs().max(1.0);
        let mut yp = y.clone();
        yp[c] += h;
        eval(&yp, &mut rp, None);
        yp[c] -= 2.0 * h;
        eval(&yp, &mut rm, None);
        for r in 0..n {
            let fd = (rp[r] - rm[r]) / (2.0 * h);
            let ex = jac.get(r, c);
            let err = (fd - ex).abs() / (1.0 + ex.abs());
            assert!(
                err < 1e-5,
                "row {r} (node {}) col {c} ({:?}): exact {ex} fd {fd}",
                disc.row_node(r),
                disc.var_kind_at(c)
            );
        }
    }
}

#[test]
fn full_jacobian_bending_only_free_tail() {
    let mut s = common::reference_tow(3.0, 8, &["bending"]);
    s.tail = TailSpec::Free;
    check_full_jacobian(&s, 21);
    check_full_jacobian_reeled(&s, 25, Some((0.9, 1.1)));
}

#[test]
fn full_jacobian_every_effect_drogue_sheared_current_report_twist() {
    let mut s = common::reference_tow(3.0, 8, &["bending", "torsion", "rotary_inertia", "added_mass", "extension"]);
    s.cable.sections[0].a2_n_m = 300.0;
    s.cable.sections[0].a3_n_m = 250.0;
    s.water.current = vec![
        CurrentPoint { depth_m: 0.0, velocity_m_s: [0.0, 0.0] },
        CurrentPoint { depth_m: 200.0, velocity_m_s: [1.5, 0.2] },
    ];
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.3, weight_in_water_n: 40.0, mass_kg: 25.0 });
    check_full_jacobian(&s, 22);
    check_full_jacobian_reeled(&s, 26, Some((1.1, -0.7)));
    s.twist_measure = Some(TwistMeasure::Report);
    check_full_jacobian(&s, 23);
    check_full_jacobian_reeled(&s, 27, Some((0.95, 1.4)));
}

#[test]
fn full_jacobian_clamped_torsion_without_rotary_inertia() {
    let mut s = common::reference_tow(3.0, 7, &["bending", "torsion", "extension"]);
    s.tow_point.end = towcable::scene::EndSpec::Clamped(towcable::scene::ClampedSpec { pitch_deg: 30.0 });
    check_full_jacobian(&s, 24);
    check_full_jacobian_reeled(&s, 28, Some((0.9, 0.8)));
}

/// The solver's assembled cell rows are the model's point residual at the box centre: the
/// momentum rows exactly (the differenced flux `(q_b T_b - q_a T_a)/h` is
/// `q_m (T_b - T_a)/h + (q_b - q_a)/h T_m`), the compatibility rows to the box rule's
/// `O(h^2)` (the stretched tangent's rate is averaged over the nodes, not taken at the centre).
#[test]
fn solver_cell_is_the_point_residual_at_the_box_centre() {
    let (mut model, sec) = test_model(Some(2e-6), Some(AddedMass { normal: 1.3, tangential: 0.2 }));
    // A current that changes in time: the cell must see it at the evaluation's time.
    let m2 = TidalConstituent {
        omega_rad_s: 28.984_104_2_f64.to_radians() / 3600.0,
        major_m_s: 0.6,
        minor_m_s: -0.2,
        direction_rad: 0.7,
        phase_rad: 1.1,
    };
    let table = vec![
        (0.0, CurrentProfile::new(vec![(0.0, [0.1, 0.2])])),
        (7200.0, CurrentProfile::new(vec![(0.0, [-0.3, 0.0])])),
    ];
    model.current = Current::in_time(table).with_tide(vec![m2], 1234.0);
    let when = 3000.0;
    let disc = Discretisation::new(&model, Grid::new(&model, 10));
    let (n, nv) = (disc.n(), disc.nv);
    let mut rng = Lcg(7);
    let mut y = vec![0.0; n];
    let mut yd = vec![0.0; n];
    for j in 0..disc.grid.nodes() {
        let q = Vector3::new(rng.uniform(-0.3, 0.3), rng.uniform(-1.0, -0.5), rng.uniform(-0.6, -0.2)).normalize();
        for k in 0..3 {
            y[j * nv + k] = q[k];
            y[j * nv + 3 + k] = rng.uniform(-3.0, 3.0);
            yd[j * nv + k] = rng.uniform(-0.01, 0.01);
            yd[j * nv + 3 + k] = rng.uniform(-0.2, 0.2);
        }
        y[j * nv + 6] = rng.uniform(500.0, 3000.0);
        yd[j * nv + 6] = rng.uniform(-10.0, 10.0);
    }
    let at = EvalPoint {
        y_new: &y,
        y_mid: &y,
        ydot_mid: &yd,
        top: Boundary::new(Vector3::new(0.0, 3.0, 0.0), 0.0),
        levels: Levels { cy: 0.5, cd: 0.1 },
        time: when,
        reel: None,
    };
    let mut res = vec![0.0; n];
    disc.assemble(&model, &at, &mut res, None);
    for i in 0..disc.grid.cells() {
        let (a, b) = (i, i + 1);
        let h = disc.grid.s[b] - disc.grid.s[a];
        let (qa, qb, ua, ub) = (disc.q(&y, a), disc.q(&y, b), disc.u(&y, a), disc.u(&y, b));
        let (ta, tb) = (disc.tension(&y, a), disc.tension(&y, b));
        let jet = PointJet {
            q: (qa + qb) * 0.5,
            q_s: (qb - qa) / h,
            q_t: (disc.q(&yd, a) + disc.q(&yd, b)) * 0.5,
            u: (ua + ub) * 0.5,
            u_s: (ub - ua) / h,
            u_t: (disc.u(&yd, a) + disc.u(&yd, b)) * 0.5,
            tension: 0.5 * (ta + tb),
            tension_s: (tb - ta) / h,
            tension_t: 0.5 * (disc.tension(&yd, a) + disc.tension(&yd, b)),
            z: 0.0,
            t: when,
        };
        let point = point_residual(&model, &sec, &jet);
        let row = disc.ntop + i * (1 + disc.nc) + 1;
        for k in 0..3 {
            let scale = 1.0 + ta.abs() / h;
            assert!(
                (res[row + k] - point[k]).abs() < 1e-12 * scale,
                "cell {i} momentum {k}: {} vs {}",
                res[row + k],
                point[k]
            );
        }
        // The box rule averages e q_t + q de T_t over the nodes: the difference is
        // (c/4) (T_b - T_a)(q_t,b - q_t,a) + ... , second order in the cell's differences.
        let c = 2e-6;
        let bound = c * (tb - ta).abs() * (disc.q(&yd, b) - disc.q(&yd, a)).norm()
            + c * (qb - qa).norm() * (disc.tension(&yd, b) - disc.tension(&yd, a)).abs()
            + 1e-14;
        for k in 0..3 {
            assert!(
                (res[row + 3 + k] - point[3 + k]).abs() <= bound,
                "cell {i} compatibility {k}: {} vs {}",
                res[row + 3 + k],
                point[3 + k]
            );
        }
    }
}
