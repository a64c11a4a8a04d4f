//! The box step's Jacobians (the planner's linearisation) against finite differences, for the
//! reduced and the complete model.

mod common;

use nalgebra::Vector3;
use towcable::disc::{AnyDisc, Boundary, Grid};
use towcable::sim::{self, Stepper};

fn check(effects: &[&str]) {
    let mut scene = common::reference_tow(3.0, 12, effects);
    scene.discretisation.time_step_s = 2.0;
    let setup = scene.build().unwrap();
    let model = &setup.model;
    let disc = AnyDisc::new(model, Grid::new(model, setup.segments));
    let mut st = Stepper::new(model, disc.clone(), 1.0, 1e-10, 30);
    let vel = Vector3::new(0.0, 3.0, 0.0);
    let y0 = sim::steady(&mut st, vel).unwrap();
    // A second state: one step of the simulator after a change of course.
    let bc = Boundary {
        velocity: Vector3::new(0.4, 2.9, 0.0),
        z: 0.0,
        frame_ref: disc.top_frame(&y0),
        clamp: None,
        tail_torque: 0.0,
        time: 2.0,
        reel: None,
    };
    let mut y1 = vec![0.0; y0.len()];
    let mut ydot = vec![0.0; y0.len()];
    st.step(&y0, &vec![0.0; y0.len()], 2.0, bc, &mut y1, &mut ydot).unwrap();
    let dt = 2.0;
    let lin = disc.box_step(model, &y0, &y1, dt, bc);
    // The boundary follows the old state's tow-point frame, as the simulator and the planner set it.
    let res = |a: &[f64], b: &[f64], dt: f64| {
        disc.box_step(model, a, b, dt, Boundary { frame_ref: disc.top_frame(a), ..bc }).residual
    };
    let n = y0.len();
    let scale = |k: usize| y0[k].abs().max(1.0);
    let mut worst = 0.0f64;
    for c in 0..n {
        let h = 1e-6 * scale(c);
        for (which, jac) in [(0usize, &lin.d_old), (1, &lin.d_new)] {
            let (mut ap, mut am) = (y0.clone(), y0.clone());
            let (mut bp, mut bm) = (y1.clone(), y1.clone());
            if which == 0 {
                ap[c] += h;
                am[c] -= h;
            } else {
                bp[c] += h;
                bm[c] -= h;
            }
            let (rp, rm) = (res(&ap, &bp, dt), res(&am, &bm, dt));
            for r in 0..n {
                let fd = (rp[r] - rm[r]) / (2.0 * h);
                let ex = jac.get(r, c);
                let err = (fd - ex).abs() / (1.0 + ex.abs());
                worst = worst.max(err);
                assert!(
                    err < 1e-5,
                    "{effects:?}: d{}[{r},{c}] exact {ex} fd {fd}",
                    if which == 0 { "old" } else { "new" }
                );
            }
        }
    }
    let (rp, rm) = (res(&y0, &y1, dt + 1e-6), res(&y0, &y1, dt - 1e-6));
    for r in 0..n {
        let fd = (rp[r] - rm[r]) / 2e-6;
        assert!(
            (fd - lin.d_dt[r]).abs() < 1e-5 * (1.0 + fd.abs()),
            "{effects:?}: dR/ddt[{r}] exact {} fd {fd}",
            lin.d_dt[r]
        );
    }
    assert!(worst < 1e-5);
}

#[test]
fn box_step_jacobians_match_differences_reduced() {
    check(&["added_mass", "extension"]);
}

#[test]
fn box_step_jacobians_match_differences_complete() {
    check(&["added_mass", "extension", "bending", "torsion", "rotary_inertia"]);
}

/// The planner's other gradients, the cell chords (positions) and the steady quantities
/// (tangent, velocity, tension), against central differences of their values.
fn check_gradients(effects: &[&str]) {
    let scene = common::reference_tow(3.0, 12, effects);
    let setup = scene.build().unwrap();
    let model = &setup.model;
    let disc = AnyDisc::new(model, Grid::new(model, setup.segments));
    let mut st = Stepper::new(model, disc.clone(), 1.0, 1e-10, 30);
    let y = sim::steady(&mut st, Vector3::new(0.5, 2.9, 0.0)).unwrap();
    let h = |k: usize| 1e-6 * y[k].abs().max(1.0);
    let moved = |k: usize, by: f64| {
        let mut z = y.clone();
        z[k] += by;
        z
    };
    for i in 0..disc.grid().cells() {
        let (_, grad) = disc.chord(model, &y, i);
        assert!(grad.len() >= 8, "{effects:?}: chord {i} has {} gradient entries", grad.len());
        for (k, g) in grad {
            let (p, m) = (disc.chord(model, &moved(k, h(k)), i).0, disc.chord(model, &moved(k, -h(k)), i).0);
            let fd = (p - m) / (2.0 * h(k));
            assert!(
                (fd - g).norm() < 1e-6 * (1.0 + g.norm()),
                "{effects:?}: chord {i} d/dy[{k}]: fd {fd:?} exact {g:?}"
            );
        }
    }
    let quantities = disc.steady_quantities(&y);
    assert!(quantities.len() >= 7 * disc.grid().nodes(), "{effects:?}: {} quantities", quantities.len());
    for (n, q) in quantities.iter().enumerate() {
        for &(k, g) in &q.grad {
            let at = |by: f64| disc.steady_quantities(&moved(k, by))[n].value;
            let fd = (at(h(k)) - at(-h(k))) / (2.0 * h(k));
            assert!((fd - g).abs() < 1e-6 * (1.0 + g.abs()), "{effects:?}: quantity {n} d/dy[{k}]: fd {fd} exact {g}");
        }
    }
}

#[test]
fn chords_and_steady_quantities_match_differences_reduced() {
    check_gradients(&["added_mass", "extension"]);
}

#[test]
fn chords_and_steady_quantities_match_differences_complete() {
    check_gradients(&["added_mass", "extension", "bending", "torsion", "rotary_inertia"]);
}
