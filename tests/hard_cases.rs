//! Hard cases: each must complete with finite values and physically sane results.

mod common;

use towcable::scene::*;
use towcable::sim::{self, SimResult, Status};

const FULL: &[&str] = &["added_mass", "extension", "bending"];

fn reference(effects: &[&str]) -> Scene {
    let mut s = common::reference_tow(3.0, 100, effects);
    s.discretisation.time_step_s = 0.5;
    s
}

fn run(scene: &Scene) -> SimResult {
    let setup = scene.build().unwrap();
    sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut [])
}

/// Completed, every number finite, the array above the cable's length and below the surface.
fn sane(r: &SimResult, scene: &Scene) {
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    let length: f64 = scene.cable.sections.iter().map(|s| s.length_m).sum();
    for rec in &r.records {
        for v in [rec.tail_depth, rec.tow_tension, rec.min_tension, rec.max_tension, rec.tail[0], rec.tail[1]] {
            assert!(v.is_finite(), "non-finite value at t = {}", rec.t);
        }
        assert!(
            rec.tail_depth > -1.0 && rec.tail_depth < 1.05 * length,
            "tail depth {} at t = {}",
            rec.tail_depth,
            rec.t
        );
        assert!(rec.max_tension < 1e6, "tension {} at t = {}", rec.max_tension, rec.t);
    }
    assert!(r.records.last().unwrap().t >= scene.discretisation.duration_s - 1e-9);
}

/// Straight for `hold` seconds, then a starboard turn through `by_deg` at `rate` deg/s.
fn hold_then_turn(hold: f64, by_deg: f64, rate: f64) -> Vec<LegSpec> {
    vec![
        LegSpec::Hold(HoldSpec { duration_s: hold }),
        LegSpec::Turn(TurnSpec {
            by_deg: Some(by_deg),
            to_heading_deg: None,
            direction: None,
            rate_deg_s: Some(rate),
            radius_m: None,
        }),
    ]
}

fn stop_legs(decel: f64) -> Vec<LegSpec> {
    vec![LegSpec::Hold(HoldSpec { duration_s: 30.0 }), LegSpec::Speed(SpeedSpec { to_m_s: 0.0, accel_m_s2: decel })]
}

#[test]
fn hard_stop_goes_slack_and_bending_runs_through() {
    let mut s = reference(FULL);
    s.tow_point.legs = stop_legs(1.0);
    s.discretisation.duration_s = 240.0;
    // The reduced model must stop with a slack report ...
    let mut reduced = s.clone();
    reduced.effects = vec!["added_mass".into(), "extension".into()];
    let r = run(&reduced);
    assert_eq!(r.status, Status::Failed);
    assert!(r.failure.as_ref().unwrap().reason.contains("slack"));
    // ... tension and drag alone too: Newton, damped hard at the stop's first step, is let
    // finish while it still contracts, so the run gets to the slack instead of stopping there.
    reduced.effects = Vec::new();
    let r = run(&reduced);
    assert!(r.failure.as_ref().unwrap().reason.contains("slack"), "{:?}", r.failure);
    // ... the complete model runs through the slack phase.
    let r = run(&s);
    sane(&r, &s);
    let least = r.records.iter().map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
    eprintln!("hard stop: least tension {least:.1} N; final tail depth {:.1} m", r.records.last().unwrap().tail_depth);
    assert!(least < 0.0, "the cable went slack (compression {least} N)");
    // Stopped, the cable sinks: the array ends deeper than in the tow.
    assert!(r.records.last().unwrap().tail_depth > r.records[0].tail_depth + 10.0);
}

#[test]
fn vertical_hang_then_tow_away() {
    let mut s = reference(FULL);
    s.tow_point.start.as_mut().unwrap().speed_m_s = 0.0;
    s.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.05, weight_in_water_n: 100.0, mass_kg: 10.0 });
    s.tow_point.legs =
        vec![LegSpec::Hold(HoldSpec { duration_s: 10.0 }), LegSpec::Speed(SpeedSpec { to_m_s: 2.0, accel_m_s2: 0.05 })];
    s.discretisation.duration_s = 400.0;
    s.discretisation.time_step_s = 1.0;
    let r = run(&s);
    sane(&r, &s);
    assert!((r.records[0].tail_depth - 1300.0).abs() < 5.0, "starts hanging: {}", r.records[0].tail_depth);
    let last = r.records.last().unwrap();
    eprintln!(
        "hang then tow: tail depth {:.1} m -> {:.1} m, tail {:.0} m behind",
        r.records[0].tail_depth,
        last.tail_depth,
        last.tow[1] - last.tail[1]
    );
    assert!(
        last.tail_depth < 0.9 * r.records[0].tail_depth && last.tow[1] - last.tail[1] > 200.0,
        "the cable streams out behind"
    );
}

#[test]
fn sharp_fast_turn() {
    let mut s = reference(FULL);
    s.tow_point.start.as_mut().unwrap().speed_m_s = 4.0;
    s.tow_point.legs = hold_then_turn(20.0, 180.0, 2.0);
    s.discretisation.duration_s = 400.0;
    let r = run(&s);
    sane(&r, &s);
}

#[test]
fn very_stiff_cable_at_one_second_steps() {
    let mut s = reference(FULL);
    for sec in &mut s.cable.sections {
        sec.ea_n = 1e9;
    }
    s.tow_point.legs = hold_then_turn(30.0, 90.0, 0.5);
    s.discretisation.time_step_s = 1.0;
    s.discretisation.duration_s = 400.0;
    let r = run(&s);
    sane(&r, &s);
}

#[test]
fn very_limp_cable_with_the_complete_model() {
    let mut s = reference(&["added_mass", "extension", "bending", "torsion", "rotary_inertia"]);
    for sec in &mut s.cable.sections {
        sec.ei_n_m2 = 1e-3;
    }
    s.tow_point.legs = hold_then_turn(30.0, 90.0, 0.5);
    s.discretisation.duration_s = 300.0;
    let r = run(&s);
    sane(&r, &s);
}

#[test]
fn a_thousand_segments() {
    let mut s = reference(FULL);
    s.discretisation.segments = Some(1000);
    s.tow_point.legs = hold_then_turn(20.0, 30.0, 0.5);
    s.discretisation.duration_s = 100.0;
    let r = run(&s);
    sane(&r, &s);
    assert_eq!(r.nodes, 1001);
}

#[test]
fn strongly_sheared_cross_current() {
    let mut s = reference(FULL);
    // 0 at the surface to 1.5 m/s at 200 m, across the tow (the vessel heads north).
    s.water.current = vec![
        CurrentPoint { depth_m: 0.0, velocity_m_s: [0.0, 0.0] },
        CurrentPoint { depth_m: 200.0, velocity_m_s: [1.5, 0.0] },
    ];
    s.tow_point.legs = vec![LegSpec::Hold(HoldSpec { duration_s: 30.0 })];
    s.discretisation.duration_s = 200.0;
    let r = run(&s);
    sane(&r, &s);
    // The array is swept east of the track by the deep current.
    let tail = r.records.last().unwrap().tail;
    assert!(tail[0] > 50.0, "tail east offset {}", tail[0]);
}

#[test]
fn snap_loading_after_a_stop() {
    let mut s = reference(FULL);
    s.tow_point.legs = vec![
        LegSpec::Hold(HoldSpec { duration_s: 20.0 }),
        LegSpec::Speed(SpeedSpec { to_m_s: 0.0, accel_m_s2: 1.0 }),
        LegSpec::Hold(HoldSpec { duration_s: 60.0 }),
        LegSpec::Speed(SpeedSpec { to_m_s: 3.0, accel_m_s2: 1.0 }),
    ];
    s.discretisation.duration_s = 200.0;
    let r = run(&s);
    sane(&r, &s);
    let slack =
        r.records.iter().filter(|x| x.t > 23.0 && x.t < 83.0).map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
    let snap = r.records.iter().filter(|x| x.t > 83.0).map(|x| x.max_tension).fold(0.0, f64::max);
    eprintln!(
        "snap loading: least tension while stopped {slack:.1} N, peak after the restart {snap:.1} N (steady {:.1} N)",
        r.records[0].tow_tension
    );
    assert!(slack < 100.0 && snap > r.records[0].tow_tension, "slack {slack}, snap {snap}");
}

/// A long run at a step that is not a binary fraction: the sum of steps drifts by round-off,
/// and the run must still take exactly one step per interval (a sliver step left over by the
/// drift once wrecked the rates and stopped a run after about 200 steps).
#[test]
fn a_long_run_takes_exactly_one_step_per_interval() {
    let mut scene = common::reference_tow(3.0, 10, &[]);
    scene.discretisation.time_step_s = 0.3;
    scene.discretisation.duration_s = 600.0;
    let r = run(&scene);
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    assert_eq!(r.step_cuts, 0);
    assert_eq!(r.steps, 2000, "steps taken for 600 s at 0.3 s");
}
