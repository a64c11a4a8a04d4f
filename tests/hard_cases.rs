//! Hard cases: each must complete with finite values, and meet a physical expectation (a limit
//! the physics gives, or agreement with a finer or a simpler run).

mod common;

use towcable::model::Effect;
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

/// The largest difference of the tail depth between two runs at the times both recorded
/// (every 10 s), m.
fn tail_depth_gap(a: &SimResult, b: &SimResult) -> f64 {
    let at = |r: &SimResult, t: f64| r.records.iter().find(|x| (x.t - t).abs() < 1e-6).map(|x| x.tail_depth);
    let end = a.records.last().unwrap().t.min(b.records.last().unwrap().t);
    (0..=(end / 10.0) as usize)
        .filter_map(|k| Some((at(a, 10.0 * k as f64)? - at(b, 10.0 * k as f64)?).abs()))
        .fold(0.0, f64::max)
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
    reduced.effects = vec![Effect::AddedMass, Effect::Extension];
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
    // A 180 degree turn on a 115 m radius, far inside the 1300 m cable: the vessel doubles back
    // over its own cable, which slackens and sinks (the array deepens well past its steady
    // depth), then streams out behind the new course (south): at the end the tail is north of
    // the tow point, and still drawing out (310 s after the turn the vessel has run about one
    // cable length, so the layback is short of its steady value).
    let start = &r.records[0];
    let last = r.records.last().unwrap();
    let deepest = r.records.iter().map(|x| x.tail_depth).fold(f64::NEG_INFINITY, f64::max);
    let layback = start.tow[1] - start.tail[1];
    eprintln!(
        "sharp turn: tail depth {:.1} m at the start, deepest {deepest:.1} m; layback {layback:.1} m, at the end {:.1} m behind",
        start.tail_depth,
        last.tail[1] - last.tow[1]
    );
    assert!(deepest > start.tail_depth + 50.0, "the array sinks in the turn: {deepest} from {}", start.tail_depth);
    let behind = |x: &towcable::sim::StepRecord| x.tail[1] - x.tow[1];
    let earlier = r.records.iter().find(|x| (x.t - 300.0).abs() < 1e-6).unwrap();
    assert!(behind(last) > 0.3 * layback && behind(last) > behind(earlier) + 50.0, "streams out behind the new course");
    // And a finer grid in time agrees: the run is resolved, not just finite.
    let mut fine = s.clone();
    fine.discretisation.time_step_s = 0.25;
    let gap = tail_depth_gap(&r, &run(&fine));
    eprintln!("sharp turn: tail depth within {gap:.3} m of the run at half the step");
    // Measured 0.005 m (2026-12-14); second order in time, so a tenth of this grid's 0.05 m.
    assert!(gap < 0.05, "{gap}");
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
    // At these tensions (about 10 kN) the shipped stiffness already stretches the cable by
    // only about 0.03 %: twenty times stiffer, the tail's depth history is the same to well
    // under a metre, and the 1 s step resolves it as the 0.5 s step does.
    let mut shipped = reference(FULL);
    shipped.tow_point.legs = s.tow_point.legs.clone();
    shipped.discretisation.duration_s = 400.0;
    let base = run(&shipped);
    let (gap_stiff, gap_dt) = (tail_depth_gap(&r, &base), {
        let mut half = s.clone();
        half.discretisation.time_step_s = 0.5;
        tail_depth_gap(&r, &run(&half))
    });
    eprintln!("stiff cable: {gap_stiff:.3} m from the shipped stiffness, {gap_dt:.3} m from the 0.5 s step");
    // Measured 0.016 m and 0.001 m (2026-12-14).
    assert!(gap_stiff < 0.1 && gap_dt < 0.01, "{gap_stiff} {gap_dt}");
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
    // The classical limit: without bending stiffness the complete model is the tension-and-drag
    // model (same added mass and extension), node for node.
    let mut reduced = s.clone();
    reduced.effects = vec![Effect::AddedMass, Effect::Extension];
    let red = run(&reduced);
    assert_eq!(red.status, Status::Completed, "{:?}", red.failure);
    let gap = tail_depth_gap(&r, &red);
    let tension_gap =
        r.records.iter().zip(&red.records).map(|(a, b)| (a.tow_tension - b.tow_tension).abs()).fold(0.0, f64::max);
    eprintln!(
        "limp cable: tail depth within {gap:.3} m and tow tension within {tension_gap:.1} N of the reduced model"
    );
    // Measured under 0.5 mm and 1.7 N of about 10 kN (2026-12-14).
    assert!(gap < 0.01 && tension_gap < 5.0, "{gap} {tension_gap}");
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
    // Second order in space: 100 segments are already within centimetres of 1000 on the
    // tail's depth (the steady tow's discretisation error is about 0.2 m at 25 segments and
    // falls as h^2), so the fine grid must agree with the coarse one to that order.
    let mut coarse = s.clone();
    coarse.discretisation.segments = Some(100);
    let gap = tail_depth_gap(&r, &run(&coarse));
    eprintln!("1000 segments: tail depth within {gap:.4} m of 100 segments");
    // Measured 0.013 m (2026-12-14).
    assert!(gap < 0.05, "{gap}");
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

/// From rest with a weightless drogue the cable hangs: the drogue pulls nothing (a free end),
/// the tow point carries the whole weight in water, and the tail hangs one (stretched) cable
/// length down.
#[test]
fn a_weightless_drogue_at_rest_hangs_as_a_free_end() {
    let mut s = reference(&["added_mass", "extension"]);
    s.tow_point.start.as_mut().unwrap().speed_m_s = 0.0;
    s.tow_point.legs = Vec::new();
    let setup = s.build().unwrap();
    let r = sim::steady_tow(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments);
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    let rec = &r.records[0];
    let weight: f64 = s.cable.sections.iter().map(|x| x.length_m * x.weight_in_water_n_m).sum();
    let length: f64 = s.cable.sections.iter().map(|x| x.length_m).sum();
    eprintln!(
        "hanging from rest: tail {:.2} m deep, tow tension {:.1} N (weight {weight:.1} N)",
        rec.tail_depth, rec.tow_tension
    );
    assert!((rec.tow_tension - weight).abs() < 1e-6 * weight, "{} against {weight}", rec.tow_tension);
    // Stretched by at most the top tension over the stiffer section's EA times the length.
    assert!(rec.tail_depth > length && rec.tail_depth < length + 1.0, "{}", rec.tail_depth);
    assert!(rec.tail[0].abs() < 1e-6 && rec.tail[1].abs() < 1e-6, "straight down: {:?}", rec.tail);
}

/// From rest with a weightless drogue the cable hangs and the drogue pulls nothing; when the
/// vessel gets under way the drogue must start pulling (its drag once had no derivative at zero
/// flow, and the first step failed with a singular Newton matrix). Accelerated to 2 m/s and
/// held, the tow settles onto the steady tow at 2 m/s; the tension never goes negative, and
/// the tail rises all the way (the cable hangs its 1300 m deep at the start).
#[test]
fn a_weightless_drogue_gets_under_way_from_rest() {
    let mut s = common::reference_tow(0.0, 25, &[]);
    s.tow_point.legs = vec![LegSpec::speed(2.0, 0.05), LegSpec::hold(1500.0)];
    s.discretisation.time_step_s = 2.0;
    s.discretisation.duration_s = 1540.0;
    let r = run(&s);
    sane(&r, &s);
    let first = &r.records[0];
    let last = r.records.last().unwrap();
    assert!(first.tail_depth > 1299.9, "hanging at the start: {}", first.tail_depth);
    let least = r.records.iter().map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
    assert!(least >= -1e-6, "least tension {least}");
    let mut steady = common::reference_tow(2.0, 25, &[]);
    steady.discretisation = s.discretisation.clone();
    let setup = steady.build().unwrap();
    let st = sim::steady_tow(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments);
    let want = st.records[0].tail_depth;
    eprintln!(
        "from rest: tail {:.2} m after {} s, steady {want:.2} m; least tension {least:.3} N",
        last.tail_depth, last.t
    );
    assert!((last.tail_depth - want).abs() < 2.0, "{} against steady {want}", last.tail_depth);
    assert!((last.tow_tension - st.records[0].tow_tension).abs() < 0.01 * st.records[0].tow_tension);
}

/// The crash stop with rotary inertia, on the two grids where it used to fail about a second
/// into the stop (100 segments at 1 s, 200 at 0.25 s: Newton's line search stalled in
/// compression near the junction of the tow cable and the array). A step retried after a
/// failure now runs a careful Newton (a fresh Jacobian at every iterate, every update made to
/// lower the residual, three times the iterations), and both run through; the two grids then
/// agree on the sunk array to within a metre.
#[test]
fn the_crash_stop_with_rotary_inertia_runs_through_on_coarse_steps_and_fine_grids() {
    let mut ends = Vec::new();
    for (segments, dt) in [(100, 1.0), (200, 0.25)] {
        let mut s =
            common::reference_tow(3.0, segments, &["added_mass", "extension", "bending", "torsion", "rotary_inertia"]);
        s.tow_point.legs = vec![LegSpec::hold(60.0), LegSpec::speed(0.0, 1.0)];
        s.discretisation.time_step_s = dt;
        s.discretisation.duration_s = 120.0;
        let r = run(&s);
        sane(&r, &s);
        let least = r.records.iter().map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
        let end = r.records.last().unwrap().tail_depth;
        eprintln!("{segments} segments at {dt} s: least tension {least:.1} N, tail {end:.2} m, {} cuts", r.step_cuts);
        assert!(least < 0.0, "the stop puts the cable in compression: {least}");
        ends.push(end);
    }
    assert!((ends[0] - ends[1]).abs() < 1.0, "{ends:?}");
}

/// The 2 m/s^2 stop with bending that failed on 100 segments at 0.05 to 0.2 s and on 200 at
/// 0.1 s (Newton stalled in compression a second into the stop): the strain rate is now the
/// time scheme's own, so a step through the slack law's transition has a solution. Every grid
/// runs through, and the tail's depth converges as the grid is refined.
#[test]
fn the_hard_stop_with_bending_runs_through_on_every_grid() {
    let mut ends = Vec::new();
    for segments in [50, 100, 200] {
        let mut s = common::reference_tow(3.0, segments, FULL);
        s.tow_point.legs = vec![LegSpec::hold(60.0), LegSpec::speed(0.0, 2.0)];
        s.discretisation.time_step_s = 0.1;
        s.discretisation.duration_s = 150.0;
        let r = run(&s);
        sane(&r, &s);
        let least = r.records.iter().map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
        let end = r.records.last().unwrap().tail_depth;
        eprintln!("2 m/s^2 stop, {segments} segments at 0.1 s: least tension {least:.1} N, tail {end:.3} m");
        assert!(least < 0.0, "the stop puts the cable in compression: {least}");
        assert!(end > r.records[0].tail_depth + 5.0, "stopped, the array sinks: {end}");
        ends.push(end);
    }
    let (coarse, fine) = ((ends[1] - ends[0]).abs(), (ends[2] - ends[1]).abs());
    assert!(fine < coarse && fine < 0.5, "the tail depth converges with the grid: {ends:?}");
}
