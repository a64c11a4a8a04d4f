//! The SCP planner's core on a small line turn: it converges, meets the goal and the limits,
//! beats its naive start, is deterministic, and the forward simulator confirms its prediction.

mod common;

use towcable::plan::*;
use towcable::scene::ProblemSpec;
use towcable::SceneError;

fn problem() -> PlanProblem {
    towcable::reference::small_line_turn(10, 30)
}

#[test]
fn plans_a_line_turn_that_meets_goal_and_limits_and_the_simulator_confirms_it() {
    let mut p = problem();
    // Converged to half a percent of the merit: this small problem creeps at the default 0.1 %.
    p.scp.step_tol = 5e-3;
    // The smoothed plan (the default) meets every constraint, is no less smooth and takes no
    // more than its budget over the least time; the convergence to a stationary point is
    // checked without it, whose L1 kinks can leave the smoothing stalled a hair short of
    // the tolerance.
    let smooth = Planner::new(&p).unwrap().solve(&mut []);
    assert!(smooth.feasible(&p.scp), "{:?}", smooth.status);
    assert_every_limit_holds_from_the_first_second(&p, &smooth);
    p.smoothing_budget = 0.0;
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    assert_eq!(plan.least_time_s, None);
    eprintln!("smoothness smoothed {:?}, not {:?}", smooth.smoothness, plan.smoothness);
    assert!(smooth.smoothness.turn_rate_variation_over_peak <= plan.smoothness.turn_rate_variation_over_peak + 1e-9);
    // The budget is measured from the least time the same solve found, which is this one's.
    let least = smooth.least_time_s.expect("the default plan is smoothed");
    assert!((least - plan.duration()).abs() < 1e-6 * least, "{least} against {}", plan.duration());
    assert!(smooth.duration() <= least * (1.0 + SMOOTHING_BUDGET) + 1e-6, "{} over {least}", smooth.duration());
    assert_eq!(plan.status, PlanStatus::Converged, "{:?}", plan.iterations.last());
    assert!(plan.feasible(&p.scp) && plan.violation <= p.scp.violation_tol, "{}", plan.violation);
    let end = plan.vessel.last().unwrap();
    let cross = end[0];
    // Heading and speed are hard constraints; the offset is soft, within the tolerance.
    assert!((end[2] - 180.0).abs() < 1e-6 && (end[3] - 3.0).abs() < 1e-6, "{end:?}");
    assert!((cross - 800.0).abs() < 10.0 * p.scp.violation_tol, "offset {cross}");
    assert_every_limit_holds_from_the_first_second(&p, &plan);
    let naive = naive_time(&p);
    eprintln!("plan: {:.1} s after {} iterations (naive start {naive:.1} s)", plan.duration(), plan.iterations.len());
    assert!(plan.duration() < naive - 1.0, "the plan {} is faster than its naive start {naive}", plan.duration());
    // The same problem gives the same plan.
    let again = Planner::new(&p).unwrap().solve(&mut []);
    assert_eq!(again.t, plan.t);
    assert_eq!(again.vessel, plan.vessel);
    // The forward simulator on a finer grid and step agrees with the plan's prediction.
    let deepest = plan.depth_range.iter().map(|d| d.deepest).fold(f64::NEG_INFINITY, f64::max);
    let shallowest = plan.depth_range.iter().map(|d| d.shallowest).fold(f64::INFINITY, f64::min);
    let check = verify(&plan, &p, &p.model, 40, plan.duration() / 240.0);
    eprintln!(
        "predicted depth {shallowest:.2}..{deepest:.2} m; simulated {:.2}..{:.2} m; {check:?}",
        check.shallowest_m, check.deepest_m
    );
    assert!(check.simulation.completed(), "{}", check.simulation);
    assert!(check.heading_error_deg < 1e-6 && check.offset_error_m < 0.01, "{check:?}");
    assert!(check.array_off_line_m < 10.0 + 1.0, "the array ends on the line: {}", check.array_off_line_m);
    assert!((check.deepest_m - deepest).abs() < 5.0 && (check.shallowest_m - shallowest).abs() < 5.0);
}

/// Speed and turn rate at every knot, acceleration and turn acceleration over every step, the
/// first (from the straight start) and the last (to the straight end) included.
fn assert_every_limit_holds_from_the_first_second(p: &PlanProblem, plan: &Plan) {
    let l = &p.limits;
    let dt = plan.duration() / p.steps as f64;
    let r = &plan.turn_rate;
    assert_eq!(r.len(), p.steps + 1);
    assert!(r[0] == 0.0 && r[p.steps].abs() < 1e-9, "starts and ends straight: {} .. {}", r[0], r[p.steps]);
    for (k, v) in plan.vessel.iter().enumerate() {
        assert!(v[3] >= l.speed_m_s[0] - 1e-6 && v[3] <= l.speed_m_s[1] + 1e-6, "speed {} at knot {k}", v[3]);
        assert!(r[k].abs() <= l.turn_rate_deg_s * (1.0 + 1e-6), "turn rate {} at knot {k}", r[k]);
    }
    for (k, c) in plan.controls.iter().enumerate() {
        let jump = (r[k + 1] - r[k]) / dt;
        assert!((jump - c[0]).abs() < 1e-9 * (1.0 + jump.abs()), "the control is the turn acceleration");
        assert!(c[0].abs() <= l.turn_accel_deg_s2 * (1.0 + 1e-6), "turn acceleration {} at step {k}", c[0]);
        assert!(c[1].abs() <= l.accel_m_s2 * (1.0 + 1e-6), "acceleration {} at step {k}", c[1]);
    }
    // The first and last steps are where the old piecewise-constant rate broke the limit.
    let first = (r[1] - r[0]) / dt;
    let last = (r[p.steps] - r[p.steps - 1]) / dt;
    assert!(first.abs() <= l.turn_accel_deg_s2 * (1.0 + 1e-6) && last.abs() <= l.turn_accel_deg_s2 * (1.0 + 1e-6));
}

#[test]
fn an_impossible_band_is_reported_infeasible_naming_the_band() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/impossible.json");
    let (spec, scene) = ProblemSpec::from_file(path).unwrap();
    let setup = spec.build(&scene).unwrap();
    let plan = Planner::new(&setup.problem).unwrap().solve(&mut []);
    assert_eq!(plan.status, PlanStatus::Infeasible);
    let miss = plan.infeasible.as_ref().expect("an infeasible plan names its constraint");
    eprintln!("infeasible: {miss}");
    assert!(matches!(miss.constraint, SoftKind::DepthDeep | SoftKind::DepthShallow), "{miss:?}");
    assert!(miss.by > 30.0, "the band misses the steady array depth by tens of metres: {}", miss.by);
}

#[test]
fn problem_files_name_their_bad_fields() {
    let mut v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json")).unwrap(),
    )
    .unwrap();
    v["limits"]["turn_rate_deg_s"] = (-1.0).into();
    v["scene"] = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json").into();
    let dir = common::Scratch::new("plan-bad");
    let path = dir.join("bad.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    match spec.build(&scene) {
        Err(SceneError::Invalid { path, .. }) => assert_eq!(path, "limits.turn_rate_deg_s"),
        other => panic!("{other:?}"),
    }
    v["constraints"]["section"] = "no such section".into();
    v["limits"]["turn_rate_deg_s"] = 1.0.into();
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    assert!(matches!(spec.build(&scene), Err(SceneError::Invalid { path, .. }) if path == "constraints.section"));
    // A node range past the planning grid's last node, and a range with a section.
    v["constraints"]["section"] = serde_json::Value::Null;
    v["constraints"]["nodes"] = serde_json::json!([10, 14]);
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    match spec.build(&scene) {
        Err(SceneError::Invalid { path, reason }) => {
            assert!(path == "constraints.nodes" && reason.contains("13"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    v["constraints"]["nodes"] = serde_json::json!([10, 13]);
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    assert_eq!(spec.build(&scene).unwrap().problem.bands.depth_nodes, [10, 13]);
    v["constraints"]["nodes"] = serde_json::Value::Null;
    v["constraints"]["section"] = "array".into();
    v["objective"] = serde_json::json!({"kind": "min_time", "speed_variation_weight": -1.0});
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    assert!(
        matches!(spec.build(&scene), Err(SceneError::Invalid { path, .. }) if path == "objective.speed_variation_weight")
    );
    v["objective"] = "min_time".into();
    // A horizon too short for the turn at the vessel's limits (180 deg at 1 deg/s, the rate
    // ramping at 0.02 deg/s^2: at least 230 s).
    v["horizon"] = serde_json::json!({"min_s": 100.0, "max_s": 200.0});
    std::fs::write(&path, v.to_string()).unwrap();
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    match spec.build(&scene) {
        Err(SceneError::Invalid { path, reason }) => {
            assert_eq!(path, "horizon.max_s");
            assert!(reason.contains("230 s"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

fn setup(name: &str, max_iterations: usize) -> PlanSetup {
    let path = format!("{}/problems/{name}", env!("CARGO_MANIFEST_DIR"));
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    let mut setup = spec.build(&scene).unwrap();
    setup.problem.scp.max_iterations = max_iterations;
    setup
}

/// Records each starting guess's outcome.
#[derive(Default)]
struct Starts(Vec<(f64, f64, bool)>);
impl PlanObserver for Starts {}
impl RoundObserver for Starts {
    fn on_start_end(&mut self, settle: f64, o: &Outcome, verified: bool) {
        self.0.push((settle, o.plan.duration(), verified));
    }
}

#[test]
fn the_line_turn_plan_beats_the_fastest_semicircle_that_keeps_the_bands() {
    let setup = setup("line-turn.json", 15);
    assert_eq!(setup.starts, 2);
    let mut starts = Starts::default();
    let out = plan_with_rounds(&setup, &mut starts).unwrap();
    eprintln!("plan {:.1} s, {:?}, check {:?}; starts {:?}", out.plan.duration(), out.plan.status, out.check, starts.0);
    assert!(out.verified(&setup), "{:?}", out.check);
    // Every start was planned, and the kept plan is the fastest verified one.
    assert_eq!(starts.0.len(), 2);
    let fastest = starts.0.iter().filter(|s| s.2).map(|s| s.1).fold(f64::INFINITY, f64::min);
    assert_eq!(out.plan.duration(), fastest);
    assert!(starts.0.iter().any(|s| s.0 == out.settle_lengths && s.1 == fastest));
    let tol = setup.problem.goal.array_on_line_m.unwrap();
    let dt = out.check.time_step_s;
    let best = fastest_semicircle(&setup.problem, &setup.check_model, setup.check_segments, dt, tol).unwrap();
    eprintln!("fastest semicircle that keeps the bands: {best:?}");
    assert!(best.passed);
    let on_line = best.on_line_s.expect("the semicircle's array gets back on the line");
    assert!(out.plan.duration() < on_line - 100.0, "plan {} against semicircle {on_line}", out.plan.duration());
    assert!(out.check.array_off_line_m <= tol + 1.0, "{}", out.check.array_off_line_m);
}

/// The targets of a flyable plan on the shipped line turn, planned as shipped: at most 3 sign
/// changes of the turn rate, a total variation at most 7 times its peak, at most 1310 s, the
/// smoothing's price within its budget, and verified.
#[test]
fn the_shipped_line_turn_is_smooth_within_its_budget() {
    let setup = setup("line-turn.json", 100);
    let out = plan_with_rounds(&setup, &mut Quiet).unwrap();
    let (plan, s) = (&out.plan, &out.plan.smoothness);
    eprintln!("plan {:.1} s (least {:?}), {s:?}", plan.duration(), plan.least_time_s);
    assert!(out.verified(&setup), "{:?}", out.check);
    assert!(s.turn_rate_sign_changes <= 3, "{s:?}");
    assert!(s.turn_rate_variation_over_peak <= 7.0, "{s:?}");
    assert!(plan.duration() <= 1310.0, "{}", plan.duration());
    let least = plan.least_time_s.expect("smoothed");
    assert!(plan.duration() <= least * (1.0 + setup.problem.smoothing_budget) + 1e-6);
}

#[test]
fn on_the_tight_turn_the_plain_semicircle_breaks_the_band_and_the_plan_does_not() {
    let setup = setup("line-turn-tight.json", 20);
    let tol = setup.problem.goal.array_on_line_m.unwrap();
    let plain = semicircle(&setup.problem, &setup.check_model, setup.check_segments, 5.0, 3.0, tol);
    eprintln!("plain 3 m/s semicircle: {plain:?}");
    assert!(!plain.passed && plain.depth_violation_m > 30.0, "{plain:?}");
    let out = plan_with_rounds(&setup, &mut Quiet).unwrap();
    eprintln!("plan {:.1} s, {:?}, check {:?}", out.plan.duration(), out.plan.status, out.check);
    assert!(out.verified(&setup), "{:?}", out.check);
}

#[test]
fn a_warm_start_from_a_plan_reproduces_it() {
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let again = Planner::warm(&p, &plan.schedule()).unwrap();
    let replay = again.solve(&mut []);
    assert!((replay.duration() - plan.duration()).abs() <= p.scp.step_tol * plan.duration() * 2.0);
    // The warm start's rollout is the plan's: its prediction at every knot, the first
    // iteration's reference before any step.
    let warm = Planner::warm(&p, &plan.schedule()).unwrap();
    let (r0, r1) = (warm.into_plan(), &plan);
    for (k, (a, b)) in r0.depth_range.iter().zip(&r1.depth_range).enumerate() {
        assert!(
            (a.deepest - b.deepest).abs() < 1e-6 && (a.shallowest - b.shallowest).abs() < 1e-6,
            "knot {k}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn least_effort_over_a_fixed_horizon_is_gentler_than_its_start() {
    let mut p = problem();
    let naive = towcable::plan::guess::turn_onto_line(&p, 0.0, towcable::plan::guess::SETTLE_LENGTHS);
    p.time_s = [naive.duration * 1.2; 2];
    p.objective = Objective::LeastEffort;
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    assert!(plan.feasible(&p.scp), "{:?}", plan.status);
    assert!((plan.duration() - p.time_s[0]).abs() < 1e-9);
    let effort = |c: &[[f64; 2]]| -> f64 {
        let dt = p.time_s[0] / p.steps as f64;
        c.iter().map(|c| dt * ((c[0] / 1.0).powi(2) + (c[1] / 0.05).powi(2))).sum()
    };
    let rates = |pl: &Plan| -> Vec<[f64; 2]> {
        let dt = pl.duration() / p.steps as f64;
        (0..p.steps).map(|k| [pl.turn_rate[k + 1], (pl.vessel[k + 1][3] - pl.vessel[k][3]) / dt]).collect()
    };
    let start = Planner::new(&p).unwrap().into_plan();
    let (before, after) = (effort(&rates(&start)), effort(&rates(&plan)));
    eprintln!("effort {after:.3} (naive start {before:.3})");
    assert!(plan.iterations.last().unwrap().cost <= plan.iterations[0].cost + 1e-9);
    assert!(after < before, "the plan is gentler than its start: {after} against {before}");
}

/// A problem and its mirror image (the offset's sign flipped) are the same problem: the same
/// maneuver time within 1 % and mirrored tracks, for each shipped turn.
#[test]
fn a_turn_and_its_mirror_image_plan_alike() {
    for name in ["line-turn-on-line.json", "line-turn-tight-on-line.json"] {
        let mut a = setup(name, 100);
        a.starts = 1;
        let mut b = a.clone();
        b.problem.goal.offset_m = -a.problem.goal.offset_m;
        let (pa, pb) =
            (Planner::new(&a.problem).unwrap().solve(&mut []), Planner::new(&b.problem).unwrap().solve(&mut []));
        eprintln!("{name}: starboard {:.1} s, port {:.1} s", pa.duration(), pb.duration());
        assert!(pa.feasible(&a.problem.scp) && pb.feasible(&b.problem.scp));
        assert!(
            (pa.duration() - pb.duration()).abs() <= 0.01 * pa.duration(),
            "{} against {}",
            pa.duration(),
            pb.duration()
        );
        // Mirrored: x flips about the start course (north), headings reflect, rates change sign.
        let size = a.problem.goal.offset_m.abs();
        for (k, (va, vb)) in pa.vessel.iter().zip(&pb.vessel).enumerate() {
            assert!(
                (va[0] + vb[0]).abs() < 0.01 * size && (va[1] - vb[1]).abs() < 0.01 * size,
                "knot {k}: {va:?} against {vb:?}"
            );
            assert!((pa.turn_rate[k] + pb.turn_rate[k]).abs() < 0.05, "rate at knot {k}");
        }
    }
}

/// A round whose check breaks the tow-tension limit tightens that row (and only the rows
/// that failed) for the next round, by the miss plus the margin.
#[test]
fn a_round_tightens_the_tow_tension_row_that_failed() {
    use towcable::plan::verify::CheckKind;
    let setup = setup("line-turn.json", 100);
    // The straight tow pulls about 9.7 kN at the tow point: an 8 kN limit is broken.
    let mut target = setup.problem.clone();
    target.bands.max_tow_tension_n = 8_000.0;
    let straight = Schedule {
        turn_rate_deg_s: vec![0.0; target.steps + 1],
        speed_m_s: vec![3.0; target.steps + 1],
        winch_m_s: Vec::new(),
        time_s: 1300.0,
    };
    let plan = Planner::warm(&target, &straight).unwrap().into_plan();
    let check = verify_with(&plan, &target, &setup.check_model, setup.check_segments, 8.0, setup.check_rho_infinity);
    let tow = check.checks.iter().find(|c| c.name == CheckKind::TowTension).unwrap().clone();
    assert!(!tow.passed && tow.margin < -1000.0, "{tow:?}");
    let mut p = target.clone();
    towcable::plan::rounds::tighten(&mut p, &target, &check, 1.0);
    assert!((p.bands.max_tow_tension_n - (8_000.0 + tow.margin - 10.0)).abs() < 1e-9, "{}", p.bands.max_tow_tension_n);
    // The rows whose checks passed did not move.
    let failed: Vec<CheckKind> = check.failed().map(|c| c.name).collect();
    eprintln!("failed: {failed:?}");
    for (kind, now, was) in [
        (CheckKind::DepthDeep, p.bands.depth_m.deep, target.bands.depth_m.deep),
        (CheckKind::DepthShallow, p.bands.depth_m.shallow, target.bands.depth_m.shallow),
        (CheckKind::LeastTension, p.bands.min_tension_n, target.bands.min_tension_n),
    ] {
        assert_eq!(failed.contains(&kind), now != was, "{kind:?}: {was} -> {now}");
    }
}

/// `passed` is false when an end condition misses, even with every band held.
#[test]
fn verification_fails_when_an_end_condition_misses() {
    use towcable::plan::verify::CheckKind;
    let setup = setup("line-turn.json", 100);
    let mut p = setup.problem.clone();
    // Straight on for 1300 s: the bands hold, but the vessel never reaches the new line.
    let plan = Planner::warm(
        &p,
        &Schedule {
            turn_rate_deg_s: vec![0.0; p.steps + 1],
            speed_m_s: vec![3.0; p.steps + 1],
            winch_m_s: Vec::new(),
            time_s: 1300.0,
        },
    )
    .unwrap()
    .into_plan();
    p.goal.heading_deg = 0.0;
    let check = verify_with(&plan, &p, &setup.check_model, setup.check_segments, 8.0, setup.check_rho_infinity);
    let band_ok = check
        .checks
        .iter()
        .filter(|c| matches!(c.name, CheckKind::DepthDeep | CheckKind::DepthShallow))
        .all(|c| c.passed);
    let line = check.checks.iter().find(|c| c.name == CheckKind::ArrayOnLine).unwrap();
    eprintln!("{:?}", check.checks);
    assert!(band_ok, "the straight tow keeps the depth band");
    assert!(!line.passed && line.value > 1000.0, "the array is 2000 m off the line: {line:?}");
    assert!(!check.passed);
}

/// Robust planning: the small turn with a cable 40 % lighter in water as a second world (its
/// array rides higher). The nominal plan breaks that world's band; the robust plan holds both
/// worlds' bands on the planning grid.
#[test]
fn a_robust_plan_holds_every_scenario_band_where_the_nominal_plan_does_not() {
    let nominal = problem();
    let mut light = nominal.model.clone();
    for s in &mut light.sections {
        s.weight *= 0.6;
    }
    let mut robust = nominal.clone();
    robust.scenarios = vec![Scenario { name: "weight -40 %".into(), model: light }];
    let plan = Planner::new(&nominal).unwrap().solve(&mut []);
    assert!(plan.feasible(&nominal.scp), "{:?}", plan.status);
    // The nominal plan flown in the lighter world.
    let flown = Planner::warm(&robust, &plan.schedule()).unwrap().into_plan();
    let missed = flown.scenarios[0].band_violation;
    let deepest = |r: &[towcable::plan::DepthRange]| r.iter().fold(0.0f64, |m, d| m.max(d.deepest));
    let shallowest = |r: &[towcable::plan::DepthRange]| r.iter().fold(f64::INFINITY, |m, d| m.min(d.shallowest));
    eprintln!(
        "nominal {:.1}..{:.1} m, scenario {:.1}..{:.1} m",
        shallowest(&plan.depth_range),
        deepest(&plan.depth_range),
        shallowest(&flown.scenarios[0].depth_range),
        deepest(&flown.scenarios[0].depth_range)
    );
    let r = Planner::new(&robust).unwrap().solve(&mut []);
    eprintln!(
        "nominal {:.1} s, its light world's band violation {missed:.3}; robust {:.1} s, {:?}, violation {:.2e}, light world {:.2e}",
        plan.duration(),
        r.duration(),
        r.status,
        r.violation,
        r.scenarios[0].band_violation
    );
    assert!(missed > 0.1, "the lighter world does not bind: violation {missed}");
    assert!(r.feasible(&robust.scp), "{:?} {}", r.status, r.violation);
    assert!(r.scenarios[0].band_violation <= FEASIBILITY_TOL, "{}", r.scenarios[0].band_violation);
    for (k, d) in r.scenarios[0].depth_range.iter().enumerate().skip(1) {
        assert!(
            d.deepest <= robust.bands.depth_m.deep + 0.2 && d.shallowest >= robust.bands.depth_m.shallow - 0.2,
            "step {k}: {d:?}"
        );
    }
}

/// In a cross current the array trails downstream of the vessel's track (its feather), by a
/// different amount on each heading. The goal's offset is the array's line spacing: the plan
/// puts the array on its new line and the vessel on the line that holds it there, and the
/// check confirms the array ends on it. Asked on the vessel's line instead, the steady array
/// could not be on it.
#[test]
fn in_a_cross_current_the_array_ends_on_its_line_and_the_vessel_flies_the_feathered_line() {
    let mut p = problem();
    // 0.3 m/s setting 045: across and along both tracks.
    p.model.current = towcable::model::CurrentProfile::new(vec![(0.0, [0.2121, 0.2121])]).into();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let l = plan.lines;
    eprintln!("{:?}, {:.1} s, {:?}", l, plan.duration(), plan.status);
    assert!(plan.feasible(&p.scp), "{:?} {}", plan.status, plan.violation);
    // Downstream (east, to starboard of the first heading) on both headings, more when the
    // current is from astern (the cable streams at a wider angle to the slower flow).
    // More than the array's tolerance: on the vessel's line the steady array could not be.
    assert!(l.feather_m[0] > 20.0 && l.feather_m[1] > 20.0, "{l:?}");
    assert!(l.feather_m[0] - l.feather_m[1] > 1.0, "{l:?}");
    assert_eq!(l.array_offset_m, 800.0 + l.feather_m[0]);
    let end = plan.vessel.last().unwrap();
    assert!((end[0] - l.vessel_offset_m).abs() < 0.1, "the vessel ends on its line: {end:?} {l:?}");
    let check = verify(&plan, &p, &p.model, 40, plan.duration() / 240.0);
    eprintln!("{check:?}");
    assert!(check.simulation.completed(), "{}", check.simulation);
    assert!(check.offset_error_m < 0.1, "{}", check.offset_error_m);
    assert!(check.array_off_line_m < 10.0 + 1.0, "the array ends on its line: {}", check.array_off_line_m);
}

/// Each input that used to slip through is refused, naming its full path in the file: a zero
/// or negative check step (zero hung the planner), a negative margin, a bad value inside an
/// inline scene, a planning grid of no segments, a mass whose products overflow.
#[test]
fn the_inputs_that_slipped_through_are_refused_by_their_full_path() {
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(format!("{}/problems/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap())
            .unwrap()
    };
    let mut base = read("line-turn.json");
    let mut scene = read("steady-tow.json");
    scene.as_object_mut().unwrap().remove("$schema");
    base["scene"] = scene;
    let refused = |change: &dyn Fn(&mut serde_json::Value)| -> String {
        let mut v = base.clone();
        change(&mut v);
        let built = ProblemSpec::from_json(&v.to_string(), std::path::Path::new("."))
            .and_then(|(spec, scene)| spec.build(&scene).map(|_| ()));
        match built {
            Err(SceneError::Invalid { path, .. }) | Err(SceneError::Schema { path, .. }) => path,
            other => panic!("not refused: {other:?}"),
        }
    };
    assert_eq!(refused(&|v| v["verification"]["time_step_s"] = 0.0.into()), "verification.time_step_s");
    assert_eq!(refused(&|v| v["verification"]["time_step_s"] = (-1.0).into()), "verification.time_step_s");
    assert_eq!(refused(&|v| v["verification"]["margin_m"] = (-1.0).into()), "verification.margin_m");
    assert_eq!(refused(&|v| v["verification"]["rounds"] = 0.into()), "verification.rounds");
    assert_eq!(refused(&|v| v["verification"]["segments"] = 0.into()), "verification.segments");
    assert_eq!(
        refused(&|v| v["scene"]["cable"]["sections"][0]["length_m"] = (-5.0).into()),
        "scene.cable.sections[0].length_m"
    );
    assert_eq!(refused(&|v| v["planning"]["segments"] = 0.into()), "planning.segments");
    assert_eq!(refused(&|v| v["planning"]["steps"] = 100_000.into()), "planning.steps");
    assert_eq!(
        refused(&|v| v["scene"]["cable"]["sections"][0]["mass_kg_m"] = 1e300.into()),
        "scene.cable.sections[0].mass_kg_m"
    );
    assert_eq!(refused(&|v| v["horizon"]["max_s"] = 1e9.into()), "horizon.max_s");
}

/// A run built with overrides is the run of the scene patched with them: the planning and
/// check models come from the scene as it is.
#[test]
fn a_scene_built_with_overrides_is_the_scene_patched_with_them() {
    use towcable::model::Effect;
    use towcable::scene::{Overrides, Scene};
    let scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json")).unwrap();
    let effects = vec![Effect::AddedMass, Effect::Bending];
    let built = scene
        .build_with(&Overrides { segments: Some(26), effects: Some(effects.clone()), ..Default::default() })
        .unwrap();
    let mut patched = scene.clone();
    patched.discretisation.segments = Some(26);
    patched.discretisation.nodes = None;
    patched.discretisation.segment_length_m = None;
    patched.effects = effects;
    let expected = patched.build().unwrap();
    assert_eq!((built.segments, &built.model.effects), (expected.segments, &expected.model.effects));
    assert_eq!(built.model.sections, expected.model.sections);
    assert_eq!(built.settings.rho_infinity, expected.settings.rho_infinity);
    // An override's error names the scene field it stands for.
    let e = scene.build_with(&Overrides { segments: Some(1), ..Default::default() }).unwrap_err();
    assert_eq!(e.path(), "discretisation.segments");
    // A study's time step and adaptive steps, and a fixed-step run of an adaptive scene.
    use towcable::scene::{AdaptiveSpec, Stepping};
    let adaptive = Stepping::Adaptive(AdaptiveSpec::positions(0.05));
    let built = scene.build_with(&Overrides { time_step_s: Some(0.7), stepping: adaptive, ..Default::default() });
    let mut patched = scene.clone();
    patched.discretisation.time_step_s = 0.7;
    patched.discretisation.adaptive = Some(AdaptiveSpec::positions(0.05));
    assert_eq!(built.unwrap().settings, patched.build().unwrap().settings);
    let fixed = patched.build_with(&Overrides { stepping: Stepping::Fixed, ..Default::default() }).unwrap();
    assert_eq!(fixed.settings.adaptive, None);
    assert_eq!(fixed.settings.time_step, 0.7);
    // A maneuver flown for its own duration, shapes every twentieth of it.
    use std::sync::Arc;
    use towcable::motion::{Leg, LegPath};
    let start = scene.build().unwrap().motion.state(0.0);
    let path = LegPath::new(start, &[Leg::Turn { rate_deg_s: 0.5, duration: 360.0 }]);
    let maneuver = towcable::scene::Maneuver { motion: Arc::new(path), duration_s: 500.0 };
    let flown = scene.build_with(&Overrides { maneuver: Some(maneuver), ..Default::default() }).unwrap();
    assert_eq!((flown.settings.duration, flown.settings.output_interval), (500.0, 25.0));
    assert!((flown.motion.state(360.0).heading_deg - start.heading_deg - 180.0).abs() < 1e-9);
    // Its length bounded as the scene's own: a year at the scene's step is refused.
    let long = towcable::scene::Maneuver { motion: flown.motion.clone(), duration_s: 3.2e7 };
    let e = scene.build_with(&Overrides { maneuver: Some(long), ..Default::default() }).unwrap_err();
    assert_eq!(e.path(), "discretisation.time_step_s");
}

/// The smoothing phase's speed term: asked for, it takes the speed's total variation down (every
/// reversal of its change is an engine order) within the same time budget, and the plan still
/// meets every constraint.
#[test]
fn a_speed_variation_weight_smooths_the_speed_within_the_budget() {
    let mut p = problem();
    p.scp.step_tol = 5e-3;
    let plain = Planner::new(&p).unwrap().solve(&mut []);
    p.speed_variation_weight = 100.0;
    let smooth = Planner::new(&p).unwrap().solve(&mut []);
    eprintln!("speed smoothed {:?}, not {:?}", smooth.smoothness, plain.smoothness);
    assert!(smooth.feasible(&p.scp), "{:?}", smooth.status);
    assert_every_limit_holds_from_the_first_second(&p, &smooth);
    let least = smooth.least_time_s.expect("smoothed");
    assert!(smooth.duration() <= least * (1.0 + p.smoothing_budget) + 1e-6, "{} over {least}", smooth.duration());
    let (a, b) = (&smooth.smoothness, &plain.smoothness);
    assert!(a.speed_variation_m_s < 0.9 * b.speed_variation_m_s, "{a:?} against {b:?}");
    assert!(a.speed_reversals < b.speed_reversals, "{a:?} against {b:?}");
}
