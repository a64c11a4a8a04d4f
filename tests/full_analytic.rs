//! The complete model against analytic solutions: cantilever bending, static twist, torsional
//! and flexural waves, energy over many periods, and the reduced model as the limit EI, GJ -> 0.

mod common;

use nalgebra::Vector3;
use towcable::ad::Quat;
use towcable::disc::full::FullDiscretisation;
use towcable::disc::{AnyDisc, Boundary, Grid};
use towcable::model::{Effect, TwistMeasure};
use towcable::scene::*;
use towcable::sim::{self, steady_with_tail_torque, Stepper};

/// A single uniform rod hanging from (or held at) a stopped tow point.
fn rod(length: f64, mass: f64, weight: f64, ei: f64, gj: f64, segments: usize, effects: &[&str]) -> Scene {
    let mut s = common::reference_tow(0.0, segments, effects);
    s.cable.sections =
        vec![SectionSpec { ei_n_m2: ei, gj_n_m2: gj, ..common::section(length, 0.03, mass, weight, 1e8, 0.0, 0.0) }];
    s.tail = TailSpec::Free;
    s
}

fn full_stepper(setup: &towcable::Setup, rho: f64) -> Stepper<'_> {
    let disc = FullDiscretisation::new(&setup.model, Grid::new(&setup.model, setup.segments));
    Stepper::new(&setup.model, disc, rho, 1e-10, 20)
}

fn full(st: &Stepper<'_>) -> FullDiscretisation {
    match &st.disc {
        AnyDisc::Full(d) => d.clone(),
        _ => panic!("complete model expected"),
    }
}

#[test]
fn cantilever_tip_deflection_is_w_l4_over_8_ei() {
    let (l, w, ei) = (10.0, 1.0, 1e4);
    let mut s = rod(l, 0.5, w, ei, 0.0, 40, &["bending"]);
    s.tow_point.end = EndSpec::Clamped(ClampedSpec { pitch_deg: 0.0 });
    let setup = s.build().unwrap();
    let mut st = full_stepper(&setup, 0.8);
    let y = sim::steady(&mut st, Vector3::zeros()).unwrap();
    let d = full(&st);
    let r = d.positions(&setup.model, &y, Vector3::zeros());
    let tip = r[r.len() - 1];
    let exact = w * l.powi(4) / (8.0 * ei);
    eprintln!("cantilever tip deflection {:.6} m, w L^4 / 8 EI = {exact:.6} m", -tip.z);
    assert!((-tip.z / exact - 1.0).abs() < 0.01, "tip deflection {} vs {exact}", -tip.z);
    assert!((tip.y + l).abs() < 0.01 && tip.x.abs() < 1e-9, "held aft: {tip:?}");
    // The clamp's reaction moment (the tow-point unknowns ahead of node 0) balances the weight.
    let root = (y[0].powi(2) + y[1].powi(2)).sqrt();
    assert!((root / (w * l * l / 2.0) - 1.0).abs() < 0.01, "root moment {root}");
}

/// Rotation angle of the tail frame relative to the tow point's, about the tangent.
fn twist_angle(d: &FullDiscretisation, y: &[f64]) -> f64 {
    let p0 = Quat(d.quaternion(y, 0));
    let pn = Quat(d.quaternion(y, d.grid.nodes() - 1));
    let rel = p0.conj().mul(pn);
    2.0 * rel.0[3].atan2(rel.0[0])
}

#[test]
fn static_twist_under_an_end_torque_is_mt_l_over_gj() {
    let (l, gj, torque) = (50.0, 100.0, 2.0);
    let mut s = rod(l, 2.0, 0.0, 50.0, gj, 40, &["bending", "torsion", "extension"]);
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.0, weight_in_water_n: 1000.0, mass_kg: 100.0 });
    let setup = s.build().unwrap();
    let mut st = full_stepper(&setup, 0.8);
    let y = steady_with_tail_torque(&mut st, Vector3::zeros(), torque).unwrap();
    let d = full(&st);
    let angle = twist_angle(&d, &y);
    let exact = torque * l / gj;
    eprintln!("static twist {angle:.6} rad, Mt L / GJ = {exact:.6} rad");
    assert!((angle / exact - 1.0).abs() < 0.01, "twist {angle} vs {exact}");
}

/// Drives the stepper by hand with a boundary that may vary in time; returns the samples `f(t, y)`.
fn run_manual(
    setup: &towcable::Setup,
    st: &mut Stepper<'_>,
    mut y: Vec<f64>,
    mut ydot: Vec<f64>,
    (dt, steps): (f64, usize),
    torque: impl Fn(f64) -> f64,
    mut sample: impl FnMut(f64, &[f64]),
) {
    let d = full(st);
    let n = y.len();
    let (mut yn, mut ydn) = (vec![0.0; n], vec![0.0; n]);
    for k in 1..=steps {
        let t = k as f64 * dt;
        let bc = Boundary {
            velocity: Vector3::zeros(),
            z: -setup.model.tow_depth,
            frame_ref: d.quaternion(&y, 0),
            clamp: None,
            tail_torque: torque(t),
            time: t,
            reel: None,
        };
        st.step(&y, &ydot, dt, bc, &mut yn, &mut ydn).unwrap_or_else(|e| panic!("step {k} failed: {e:?}"));
        std::mem::swap(&mut y, &mut yn);
        std::mem::swap(&mut ydot, &mut ydn);
        sample(t, &y);
    }
}

fn peak_time(samples: &[(f64, f64)]) -> f64 {
    let i = (1..samples.len() - 1).max_by(|&a, &b| samples[a].1.abs().total_cmp(&samples[b].1.abs())).unwrap();
    let (y0, y1, y2) = (samples[i - 1].1.abs(), samples[i].1.abs(), samples[i + 1].1.abs());
    let h = samples[i].0 - samples[i - 1].0;
    samples[i].0 + 0.5 * h * (y0 - y2) / (y0 - 2.0 * y1 + y2)
}

#[test]
fn torsional_wave_speed_is_sqrt_gj_over_polar_inertia() {
    let (l, gj, mass) = (100.0, 100.0, 2.0);
    let mut s = rod(l, mass, 0.0, 50.0, gj, 400, &["bending", "torsion", "rotary_inertia"]);
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.0, weight_in_water_n: 1000.0, mass_kg: 1e5 });
    let setup = s.build().unwrap();
    let mut st = full_stepper(&setup, 0.9);
    let y = sim::steady(&mut st, Vector3::zeros()).unwrap();
    let d = full(&st);
    let w3 = d.lay.w.unwrap() + 2;
    let width = 0.02;
    let pulse =
        move |t: f64| if t < width { 0.5 * (1.0 - (2.0 * std::f64::consts::PI * t / width).cos()) } else { 0.0 };
    let (na, nb) = (300, 100); // s = 75 m and 25 m: the pulse runs up from the tail
    let (mut sa, mut sb) = (Vec::new(), Vec::new());
    let ydot = vec![0.0; y.len()];
    run_manual(&setup, &mut st, y, ydot, (2e-4, 700), pulse, |t, y| {
        sa.push((t, y[d.node_offset(na) + w3]));
        sb.push((t, y[d.node_offset(nb) + w3]));
    });
    let i0 = setup.model.sections[0].rotary_inertia.unwrap();
    let c_exact = (gj / (2.0 * i0)).sqrt();
    let c = 50.0 / (peak_time(&sb) - peak_time(&sa));
    eprintln!("torsional wave speed {c:.2} m/s, sqrt(GJ / 2 I0) = {c_exact:.2} m/s");
    assert!((c / c_exact - 1.0).abs() < 0.02, "torsional speed {c} vs {c_exact}");
}

/// A taut cable between a pinned top and a very heavy tail (a string with bending stiffness),
/// started in mode `n` with velocity amplitude `v`; returns the lateral velocity at an antinode.
///
/// With `extension`, the cable's stretch takes up the second-order length change of the swing, so
/// the heavy tail stays put and the tension stays `T`; an inextensible cable must lift the tail
/// instead, and the tail's inertia then modulates the tension (a real nonlinear effect).
#[allow(clippy::too_many_arguments)]
/// Initial velocity amplitude of the mode, m/s.
const AMPLITUDE: f64 = 1e-3;

fn mode_run(
    n: usize,
    segments: usize,
    dt: f64,
    periods: f64,
    rho: f64,
    extension: bool,
    mut sample: impl FnMut(f64, &[f64], &FullDiscretisation, &towcable::Setup),
) -> (f64, f64) {
    let (l, t, ei, mass) = (100.0, 1000.0, 3e4, 2.0);
    let effects: &[&str] = if extension { &["bending", "added_mass", "extension"] } else { &["bending", "added_mass"] };
    let mut s = rod(l, mass, 0.0, ei, 0.0, segments, effects);
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.0, weight_in_water_n: t, mass_kg: 1e5 });
    let setup = s.build().unwrap();
    let mut st = full_stepper(&setup, rho);
    let mut y = sim::steady(&mut st, Vector3::zeros()).unwrap();
    let d = full(&st);
    let k = n as f64 * std::f64::consts::PI / l;
    let m = mass + setup.model.sections[0].added_mass.unwrap().normal;
    let omega = ((t * k * k + ei * k.powi(4)) / m).sqrt();
    for j in 0..d.grid.nodes() {
        y[d.node_offset(j) + 4] = AMPLITUDE * (k * d.grid.s[j]).sin();
    }
    let steps = (periods * 2.0 * std::f64::consts::PI / omega / dt).ceil() as usize;
    let ydot = vec![0.0; y.len()];
    let setup2 = setup.clone();
    run_manual(&setup, &mut st, y, ydot, (dt, steps), |_| 0.0, |t, y| sample(t, y, &d, &setup2));
    (omega, k)
}

#[test]
fn flexural_waves_follow_the_beam_string_dispersion() {
    for n in [2usize, 6] {
        let mut crossings = Vec::new();
        let mut last = (0.0, 0.0);
        let antinode = 400 / (2 * n);
        let (omega, k) = mode_run(n, 400, 0.01, 4.0, 0.9, true, |t, y, d, _| {
            let v = y[d.node_offset(antinode) + 4];
            if last.1 > 0.0 && v <= 0.0 || last.1 < 0.0 && v >= 0.0 {
                crossings.push(last.0 + (t - last.0) * last.1 / (last.1 - v));
            }
            last = (t, v);
        });
        assert!(crossings.len() >= 6, "mode {n}: {} crossings", crossings.len());
        let period = 2.0 * (crossings[crossings.len() - 1] - crossings[1]) / (crossings.len() - 2) as f64;
        let measured = 2.0 * std::f64::consts::PI / period;
        eprintln!("flexural mode {n} (k = {k:.4} 1/m): omega {measured:.4} rad/s, (T k^2 + EI k^4)/m gives {omega:.4}");
        assert!((measured / omega - 1.0).abs() < 0.02, "mode {n}: {measured} vs {omega}");
    }
}

#[test]
fn energy_of_an_undamped_swinging_cable_stays_bounded_over_100_periods() {
    // Undamped scheme (rho_infinity = 1, the trapezoidal box scheme), no drag: the discrete energy
    // of the linearised problem is conserved exactly, so the total may only wander at round-off
    // and second-order (amplitude^2) levels, with no drift, while kinetic and potential trade.
    let mut samples = Vec::new();
    mode_run(2, 50, 0.05, 100.0, 1.0, false, |t, y, d, setup| {
        let model = &setup.model;
        let sec = &model.sections[0];
        let ei = sec.bending.unwrap();
        let ma = sec.added_mass.unwrap().normal;
        let (mut kinetic, mut elastic) = (0.0, 0.0);
        for i in 0..d.grid.cells() {
            let h = d.grid.s[i + 1] - d.grid.s[i];
            for j in [i, i + 1] {
                let u = d.u(y, j);
                let q = d.tangent(y, j);
                let un = u - q * u.dot(&q);
                kinetic += 0.5 * h * (0.5 * sec.mass * u.norm_squared() + 0.5 * ma * un.norm_squared());
            }
            let m = d.cell_moment(y, i);
            elastic += h * 0.5 * (m[0] * m[0] + m[1] * m[1]) / ei;
        }
        let nn = d.grid.nodes() - 1;
        let r = d.positions(model, y, Vector3::zeros());
        let TailModelParts { weight, mass } = tail(model);
        kinetic += 0.5 * mass * d.u(y, nn).norm_squared();
        let potential = weight * (r[nn].z + 100.0) + elastic;
        samples.push((t, kinetic + potential, kinetic));
    });
    let ke_max = samples.iter().map(|s| s.2).fold(0.0, f64::max);
    let ke_min = samples.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
    let total: Vec<f64> = samples.iter().map(|s| s.1).collect();
    let spread =
        total.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - total.iter().cloned().fold(f64::INFINITY, f64::min);
    let tenth = total.len() / 10;
    let first = total[..tenth].iter().sum::<f64>() / tenth as f64;
    let last = total[total.len() - tenth..].iter().sum::<f64>() / tenth as f64;
    eprintln!(
        "energy over {:.0} s: kinetic {ke_min:.3e}..{ke_max:.3e} J, total spread {spread:.3e} J, drift {:.3e} J",
        samples.last().unwrap().0,
        last - first
    );
    assert!(ke_min < 0.1 * ke_max, "the cable swings: kinetic energy trades with potential");
    assert!((last - first).abs() < 1e-3 * ke_max, "energy drift {}", last - first);
    assert!(spread < 1e-2 * ke_max, "energy spread {spread}");
}

struct TailModelParts {
    weight: f64,
    mass: f64,
}

fn tail(model: &towcable::model::CableModel) -> TailModelParts {
    match model.tail {
        towcable::model::TailModel::Drogue { weight, mass, .. } => TailModelParts { weight, mass },
        _ => TailModelParts { weight: 0.0, mass: 0.0 },
    }
}

#[test]
fn complete_model_tends_to_the_reduced_as_ei_vanishes() {
    // On the staggered grid the complete model's discretisation tends to the reduced one's as
    // EI -> 0, so the two must agree to solver tolerance, on every grid, with or without a
    // torque-balanced torsion (A2 = A3 = 0: twist does not move the cable). GJ is kept: as GJ -> 0
    // the roll is no longer determined and that limit is ill-posed (see docs/scenes.md).
    let base = |segments: usize| {
        let mut s = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
        s.discretisation.segments = Some(segments);
        s.discretisation.time_step_s = 1.0;
        s.discretisation.duration_s = 500.0;
        s
    };
    let run = |s: &Scene| {
        let setup = s.build().unwrap();
        let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
        assert_eq!(r.status, sim::Status::Completed, "{:?}", r.failure);
        r.records
    };
    for extra in [&["bending"][..], &["bending", "torsion"][..]] {
        let mut table = Vec::new();
        for n in [26usize, 52, 104] {
            let reduced = run(&base(n));
            for scale in [1.0, 1e-2, 1e-4] {
                let mut s = base(n);
                s.effects.extend(extra.iter().map(|e| Effect::from_name(e).expect("a known effect")));
                for sec in &mut s.cable.sections {
                    sec.ei_n_m2 *= scale;
                }
                let full = run(&s);
                let (depth, tension) = full.iter().zip(reduced.iter()).fold((0.0f64, 0.0f64), |m, (a, b)| {
                    (
                        m.0.max((a.tail_depth - b.tail_depth).abs()),
                        m.1.max((a.tow_tension - b.tow_tension).abs() / b.tow_tension),
                    )
                });
                eprintln!("{extra:?}, {n} segments, EI x {scale:e}: largest tail-depth difference {depth:.5} m, tow tension {:.5} %", 100.0 * tension);
                table.push((n, scale, depth, tension));
            }
        }
        for n in [26usize, 52, 104] {
            let at = |scale: f64| table.iter().find(|r| r.0 == n && r.1 == scale).map(|r| (r.2, r.3)).unwrap();
            assert!(at(1e-2).0 < at(1.0).0, "{extra:?}, {n} segments: less bending, closer to the reduced model");
            assert!(at(1e-4).0 < 1e-3 && at(1e-4).1 < 1e-5, "{extra:?}, {n} segments: {:?}", at(1e-4));
        }
    }
}

#[test]
fn a_clamped_rod_bends_the_same_along_every_axis() {
    // Tangent held along -y, -x, +y, +x (headings 0, 90, 180, 270), then straight down and, for
    // a buoyant rod, straight up: the quaternion frame has no preferred axis.
    let (l, w, ei): (f64, f64, f64) = (10.0, 1.0, 1e4);
    let exact = w * l.powi(4) / (8.0 * ei);
    for heading in [0.0, 90.0, 180.0, 270.0] {
        let mut s = rod(l, 0.5, w, ei, 0.0, 20, &["bending"]);
        s.tow_point.end = EndSpec::Clamped(ClampedSpec { pitch_deg: 0.0 });
        s.tow_point.start.as_mut().unwrap().heading_deg = heading;
        let setup = s.build().unwrap();
        let mut st = full_stepper(&setup, 0.8);
        let y = sim::steady(&mut st, Vector3::zeros()).unwrap();
        let d = full(&st);
        let tip = d.positions(&setup.model, &y, Vector3::zeros())[d.grid.nodes() - 1];
        assert!((-tip.z / exact - 1.0).abs() < 0.01, "heading {heading}: deflection {}", -tip.z);
        assert!(((tip.x * tip.x + tip.y * tip.y).sqrt() - l).abs() < 0.01, "heading {heading}: {tip:?}");
    }
    for (pitch, weight) in [(90.0, 1.0), (-90.0, -1.0)] {
        let mut s = rod(l, 0.5, weight, ei, 0.0, 20, &["bending", "extension"]);
        s.tow_point.end = EndSpec::Clamped(ClampedSpec { pitch_deg: pitch });
        let setup = s.build().unwrap();
        let mut st = full_stepper(&setup, 0.8);
        let y = sim::steady(&mut st, Vector3::zeros()).unwrap();
        let d = full(&st);
        let tip = d.positions(&setup.model, &y, Vector3::zeros())[d.grid.nodes() - 1];
        let sign = if pitch > 0.0 { -1.0 } else { 1.0 };
        assert!((tip.z * sign - l).abs() < 0.01 && tip.x.abs() < 1e-6 && tip.y.abs() < 1e-6, "pitch {pitch}: {tip:?}");
    }
}

#[test]
fn the_two_twist_measures_agree_in_a_vertical_plane_and_differ_in_a_turn() {
    // phi' cos(theta) = 0 when the cable stays in a vertical plane, so psi' = kappa3 there.
    let run = |measure: &str, turn: bool| {
        let mut s = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
        s.effects.extend([Effect::Bending, Effect::Torsion]);
        s.twist_measure = Some(if measure == "report" { TwistMeasure::Report } else { TwistMeasure::Geometric });
        s.discretisation.segments = Some(52);
        s.discretisation.time_step_s = 1.0;
        s.discretisation.duration_s = if turn { 300.0 } else { 60.0 };
        let setup = s.build().unwrap();
        let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
        assert_eq!(r.status, sim::Status::Completed, "{measure}: {:?}", r.failure);
        r.records
    };
    let (g, p) = (run("geometric", false), run("report", false));
    let straight = g.iter().zip(&p).map(|(a, b)| (a.max_twist - b.max_twist).abs()).fold(0.0, f64::max);
    let (g, p) = (run("geometric", true), run("report", true));
    let turning = g.iter().zip(&p).map(|(a, b)| (a.max_twist - b.max_twist).abs()).fold(0.0, f64::max);
    let twist = g.iter().map(|a| a.max_twist).fold(0.0, f64::max);
    eprintln!("twist measures: largest difference {straight:.2e} rad/m straight, {turning:.2e} rad/m in the turn (twist up to {twist:.2e})");
    assert!(straight < 1e-9, "straight tow: {straight}");
    assert!(turning > 1e-3 * twist.max(1e-12), "in a turn the report's psi' law twists differently");
}
