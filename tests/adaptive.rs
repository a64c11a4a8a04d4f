//! Adaptive time steps: the error against a converged run stays near the tolerance asked for,
//! the work grows as the tolerance to the power -1/2, the step falls through a snap and grows
//! back, refused steps leave no trace, and output times are hit exactly.

use towcable::sim::{self, SimResult, Status};
use towcable::Scene;

fn shipped(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> Scene {
    let path = format!("{}/problems/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("$schema");
    edit(&mut v);
    Scene::from_json(&v.to_string()).unwrap()
}

fn run(scene: &Scene) -> SimResult {
    let setup = scene.build().unwrap();
    let mut settings = setup.settings.clone();
    settings.keep_history = true;
    sim::simulate(&setup.model, setup.motion.as_ref(), &settings, setup.segments, &mut [])
}

fn u_turn(edit: impl FnOnce(&mut serde_json::Value)) -> Scene {
    shipped("u-turn.json", |v| {
        v["discretisation"]["segments"] = 50.into();
        edit(v)
    })
}

#[test]
fn the_u_turn_meets_its_position_tolerance_and_the_work_grows_as_its_square_root() {
    let reference = run(&u_turn(|v| v["discretisation"]["time_step_s"] = 0.05.into()));
    assert_eq!(reference.status, Status::Completed);
    let mut steps = Vec::new();
    for tol in [0.1, 0.01, 0.001] {
        let r = run(&u_turn(|v| {
            v["discretisation"]["time_step_s"] = 1.0.into();
            v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": tol });
        }));
        assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
        let gap = r.position_gap(&reference);
        eprintln!("tolerance {tol} m: true error {gap:.4} m in {} steps ({} refused)", r.steps, r.rejected_steps);
        assert!(gap <= 3.0 * tol, "tolerance {tol}: error {gap}");
        assert!(gap >= tol / 10.0, "tolerance {tol}: error {gap}, the steps far shorter than needed");
        steps.push(r.steps as f64);
    }
    // Second order: a tenth of the tolerance costs about sqrt(10) = 3.2 times the steps.
    let slope = (steps[2] / steps[0]).ln() / 100f64.ln();
    assert!((0.35..=0.75).contains(&slope), "work grows as tol^-{slope:.2}");
}

#[test]
fn the_step_falls_through_the_snap_of_the_crash_stop_and_grows_back() {
    let edit = |v: &mut serde_json::Value| {
        v["discretisation"]["duration_s"] = 240.into();
    };
    let fixed = run(&shipped("stop-full.json", |v| {
        edit(v);
        v["discretisation"]["time_step_s"] = 0.1.into();
    }));
    let tol = (0.05, 100.0);
    let r = run(&shipped("stop-full.json", |v| {
        edit(v);
        v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": tol.0, "tension_tol_n": tol.1 });
    }));
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    let steps = |from: f64, to: f64| r.records.iter().filter(move |x| x.t > from && x.t <= to).map(|x| x.time_step_s);
    let before = steps(40.0, 60.0).fold(f64::INFINITY, f64::min);
    let snap = steps(60.0, 80.0).fold(f64::INFINITY, f64::min);
    let after = steps(200.0, 240.0).fold(f64::INFINITY, f64::min);
    eprintln!(
        "steps: {before:.3} s before the stop, {snap:.3} s in the snap, {after:.3} s after; {} refused",
        r.rejected_steps
    );
    assert!(snap <= before / 10.0 && snap <= after / 10.0, "{before} {snap} {after}");
    let (a, b) = (&r.extremes, &fixed.extremes);
    for k in 0..2 {
        assert!(
            (a.tail_depth_m[k] - b.tail_depth_m[k]).abs() <= tol.0,
            "tail depth {:?} {:?}",
            a.tail_depth_m,
            b.tail_depth_m
        );
        assert!(
            (a.tow_tension_n[k] - b.tow_tension_n[k]).abs() <= tol.1,
            "tow tension {:?} {:?}",
            a.tow_tension_n,
            b.tow_tension_n
        );
    }
}

#[test]
fn refused_steps_leave_no_trace_and_outputs_land_on_their_times() {
    let r = run(&u_turn(|v| {
        v["discretisation"]["time_step_s"] = 1.0.into();
        v["discretisation"]["output_interval_s"] = 7.0.into();
        v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": 0.001 });
    }));
    assert_eq!(r.status, Status::Completed);
    assert!(r.rejected_steps > 0, "the case must refuse steps to test them");
    // Each accepted step starts where the last one ended: a refused attempt moved nothing.
    for w in r.records.windows(2) {
        assert!(w[1].t > w[0].t);
        assert!((w[1].t - w[0].t - w[1].time_step_s).abs() <= 1e-9 * w[1].t, "{} -> {}", w[0].t, w[1].t);
    }
    let (least, largest) =
        r.records[1..].iter().fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x.time_step_s), b.max(x.time_step_s)));
    assert_eq!((r.least_step_s, r.largest_step_s), (least, largest));
    // Outputs at exact multiples of the interval, and the run's end.
    for (k, s) in r.shapes.iter().enumerate() {
        let expected = if k + 1 == r.shapes.len() { 900.0 } else { 7.0 * k as f64 };
        assert_eq!(s.t, expected, "shape {k}");
    }
    // The same run again gives the same steps: nothing carried over from a refused attempt
    // depends on anything but the run.
    let again = run(&u_turn(|v| {
        v["discretisation"]["time_step_s"] = 1.0.into();
        v["discretisation"]["output_interval_s"] = 7.0.into();
        v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": 0.001 });
    }));
    assert_eq!(again.steps, r.steps);
    assert_eq!(again.final_state, r.final_state);
}

/// Every accepted state, with its rates, as the run handed them to its observers.
#[derive(Default)]
struct Keep(Vec<(f64, Vec<f64>, Vec<f64>)>);

impl sim::Observer for Keep {
    fn on_step(&mut self, rec: &sim::StepRecord, s: &sim::StateView<'_>) {
        self.0.push((rec.t, s.y.to_vec(), s.ydot.to_vec()));
    }
}

#[test]
fn each_accepted_step_is_one_step_from_the_state_before_it() {
    use nalgebra::Vector3;
    use towcable::disc::Boundary;
    let scene = u_turn(|v| {
        v["discretisation"]["time_step_s"] = 1.0.into();
        v["discretisation"]["duration_s"] = 720.into();
        v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": 0.001 });
    });
    let setup = scene.build().unwrap();
    let (model, motion, settings) = (&setup.model, setup.motion.as_ref(), &setup.settings);
    let mut keep = Keep::default();
    let r = sim::simulate(model, motion, settings, setup.segments, &mut [&mut keep]);
    assert_eq!(r.status, Status::Completed);
    assert!(r.rejected_steps > 0, "the case must refuse steps to test them");
    // Replay each accepted step from the state before it with a fresh stepper: a refused
    // attempt that had touched the state (or its rates) would show here.
    let y0 = &keep.0[0].1;
    let speed = (motion.state(0.0).vx.hypot(motion.state(0.0).vy)).max(motion.state(720.0).speed).max(1.0);
    let mut stepper = fresh_stepper(&setup, y0, speed);
    let n = y0.len();
    let (mut y, mut ydot) = (vec![0.0; n], vec![0.0; n]);
    let mut worst = 0.0f64;
    // A changed step starts from the rates shifted to its length, as the run does: the last
    // step's length and the rates it started from.
    let mut last: Option<(f64, Vec<f64>)> = None;
    let mut shifted = vec![0.0; n];
    let mut changed = 0;
    for w in keep.0.windows(2) {
        let ((t0, y0, yd0), (t1, y1, _)) = (&w[0], &w[1]);
        let s = motion.state(*t1);
        let top = Boundary::new(Vector3::new(s.vx, s.vy, s.vz), s.heave - model.tow_depth);
        let h = t1 - t0;
        let last_step = last.as_ref().map(|(h, r): &(f64, Vec<f64>)| (*h, r.as_slice()));
        let rates = stepper.ga.start_rates(yd0, last_step, h, &mut shifted);
        // Shifted rates are in `shifted`, not the state's own.
        changed += !std::ptr::eq(rates, yd0.as_slice()) as usize;
        stepper.step(y0, rates, h, top, &mut y, &mut ydot).unwrap();
        last = Some((h, rates.to_vec()));
        for k in 0..n {
            worst = worst.max((y[k] - y1[k]).abs() / (1.0 + y1[k].abs()));
        }
    }
    eprintln!("{} steps replayed ({changed} changed), largest relative difference {worst:.2e}", keep.0.len() - 1);
    assert!(changed > 10, "the case must change its step to test the shift");
    assert!(worst < 1e-6, "{worst}");
}

/// A stepper for the scene's grid, scaled as the run scales it from its steady start `y0`.
fn fresh_stepper<'a>(setup: &'a towcable::Setup, y0: &[f64], speed: f64) -> sim::Stepper<'a> {
    use towcable::disc::{AnyDisc, Grid};
    let (model, settings) = (&setup.model, &setup.settings);
    let mut stepper = sim::Stepper::new(
        model,
        AnyDisc::new(model, Grid::new(model, setup.segments)),
        settings.rho_infinity,
        settings.newton_tolerance,
        settings.max_newton_iterations,
    );
    let t_ref = (0..stepper.disc.grid().nodes()).map(|j| stepper.disc.tension(y0, j)).fold(1.0f64, f64::max);
    let m_ref = stepper.disc.moment_scale(y0);
    stepper.set_scales(speed, t_ref, m_ref);
    stepper
}

/// Steps the u-turn (50 segments) from its steady start through `steps`, with the rates
/// shifted at every change of step or not; the node positions relative to the tow point at
/// every 30 s.
fn step_through(steps: &[f64], shift: bool) -> Vec<Vec<nalgebra::Vector3<f64>>> {
    use nalgebra::Vector3;
    use towcable::disc::Boundary;
    let scene = u_turn(|v| {
        v["discretisation"]["time_step_s"] = 1.0.into();
        v["discretisation"]["duration_s"] = 1.into();
    });
    let setup = scene.build().unwrap();
    let (model, motion, settings) = (&setup.model, setup.motion.as_ref(), &setup.settings);
    let mut keep = Keep::default();
    sim::simulate(model, motion, settings, setup.segments, &mut [&mut keep]);
    let (mut y, mut ydot) = (keep.0[0].1.clone(), keep.0[0].2.clone());
    let mut stepper = fresh_stepper(&setup, &y, 3.0);
    let n = y.len();
    let (mut y_new, mut ydot_new, mut shifted) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut last: Option<(f64, Vec<f64>)> = None;
    let mut t = 0.0;
    let mut out = Vec::new();
    for &h in steps {
        t += h;
        let s = motion.state(t);
        let top = Boundary::new(Vector3::new(s.vx, s.vy, s.vz), s.heave - model.tow_depth);
        let last_step = last.as_ref().filter(|_| shift).map(|(h, r): &(f64, Vec<f64>)| (*h, r.as_slice()));
        let rates = stepper.ga.start_rates(&ydot, last_step, h, &mut shifted);
        stepper.step(&y, rates, h, top, &mut y_new, &mut ydot_new).unwrap();
        last = Some((h, rates.to_vec()));
        std::mem::swap(&mut y, &mut y_new);
        std::mem::swap(&mut ydot, &mut ydot_new);
        if ((t / 30.0).round() * 30.0 - t).abs() < 1e-9 {
            out.push(stepper.disc.positions(model, &y, Vector3::zeros()));
        }
    }
    out
}

fn largest_gap(a: &[Vec<nalgebra::Vector3<f64>>], b: &[Vec<nalgebra::Vector3<f64>>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().flatten().zip(b.iter().flatten()).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
}

#[test]
fn steps_that_change_keep_the_second_order_when_the_rates_are_shifted() {
    // The u-turn (900 s, the turn from 60 to 660 s) in pairs of steps of 2/3 and 4/3 of dt,
    // against steps of 0.1 s, at every 30 s.
    let alternating = |dt: f64| -> Vec<f64> {
        (0..(900.0 / dt).round() as usize).map(|k| if k % 2 == 0 { dt * 2.0 / 3.0 } else { dt * 4.0 / 3.0 }).collect()
    };
    let reference = step_through(&vec![0.1; 9000], true);
    let errors = |shift: bool| [3.0, 1.5].map(|dt| largest_gap(&step_through(&alternating(dt), shift), &reference));
    let (shifted, unshifted) = (errors(true), errors(false));
    eprintln!("steps alternating 2/3 and 4/3 dt, dt 3 and 1.5 s: shifted {shifted:.4?} m, unshifted {unshifted:.4?} m");
    // Second order with the shift: half the step, a quarter of the error.
    let order = |e: [f64; 2]| (e[0] / e[1]).log2();
    assert!(order(shifted) > 1.85, "shifted: order {:.2}", order(shifted));
    // Without it every change of step costs a first-order error.
    assert!(order(unshifted) < 1.7, "unshifted: order {:.2}", order(unshifted));
    assert!(shifted[1] < 0.7 * unshifted[1], "{shifted:?} against {unshifted:?}");
    // Shifted, the steps add their local errors as constant steps do: the sum of h^3 of the
    // pairs is 4/3 of constant steps of dt, and so is the error.
    let uniform = largest_gap(&step_through(&vec![1.5; 600], true), &reference);
    let ratio = shifted[1] / uniform;
    eprintln!("constant 1.5 s: {uniform:.4} m; alternating shifted / constant {ratio:.3} (4/3 expected)");
    assert!((1.2..1.47).contains(&ratio), "{ratio}");
}

#[test]
fn error_carried_out_of_a_snap_does_not_hold_the_step_at_its_least() {
    // The complete crash stop, every effect, 0.01 m: the snap leaves most of the tolerance
    // carried, which decays only over the cable's settling time. It once held the step at its
    // least (time_step_s / 8 = 0.0625 s) from 80 to 260 s, 3409 steps in all.
    let r = run(&shipped("stop.json", |v| {
        v["effects"] = serde_json::json!(["added_mass", "extension", "bending", "torsion", "rotary_inertia"]);
        v["discretisation"]["segments"] = 100.into();
        v["discretisation"]["adaptive"] = serde_json::json!({ "position_tol_m": 0.01 });
    }));
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    let least_after = r.records.iter().filter(|x| x.t > 100.0).map(|x| x.time_step_s).fold(f64::INFINITY, f64::min);
    eprintln!("{} steps, the least after 100 s {least_after:.3} s", r.steps);
    assert!(least_after >= 3.0 * 0.0625, "{least_after}");
    assert!(r.steps < 1500, "{}", r.steps);
}
