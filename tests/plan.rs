//! The SCP planner's core on a small line turn: it converges, meets the goal and the limits,
//! beats its naive start, is deterministic, and the forward simulator confirms its prediction.

use towcable::motion::VesselState;
use towcable::plan::*;
use towcable::scene::*;
use towcable::SceneError;

fn problem() -> PlanProblem {
    let mut scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json")).unwrap();
    scene.cable.sections[0].length_m = 400.0;
    scene.cable.sections[1].length_m = 100.0;
    scene.discretisation.segments = Some(10);
    let setup = scene.build().unwrap();
    PlanProblem {
        model: setup.model,
        segments: 10,
        steps: 30,
        time_s: [200.0, 3000.0],
        start: VesselState {
            x: 0.0,
            y: 0.0,
            vx: 0.0,
            vy: 3.0,
            heading_deg: 0.0,
            speed: 3.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        },
        goal: Goal { heading_deg: 180.0, offset_m: 800.0, speed_m_s: 3.0, steady_tol: 0.05 },
        limits: Limits { speed_m_s: [1.5, 4.0], turn_rate_deg_s: 1.0, accel_m_s2: 0.05, turn_accel_deg_s2: 0.02 },
        bands: Bands { depth_m: [60.0, 140.0], depth_nodes: [8, 10], max_tow_tension_n: 15000.0, min_tension_n: 100.0 },
        scp: ScpSettings::default(),
    }
}

#[test]
fn plans_a_line_turn_that_meets_goal_and_limits_and_the_simulator_confirms_it() {
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    assert_eq!(plan.status, PlanStatus::Converged, "{:?}", plan.iterations.last());
    let last = plan.iterations.last().unwrap();
    assert!(last.defect < p.scp.defect_tol && last.virtual_control < 1e-6, "{last:?}");
    let end = plan.vessel.last().unwrap();
    let cross = end[0];
    assert!((end[2] - 180.0).abs() < 1e-6 && (end[3] - 3.0).abs() < 1e-6 && (cross - 800.0).abs() < 1e-6, "{end:?}");
    for (v, c) in plan.vessel.iter().zip(&plan.controls) {
        assert!(v[3] >= 1.5 - 1e-9 && v[3] <= 4.0 + 1e-9, "speed {}", v[3]);
        assert!(c[0].abs() <= 1.0 + 1e-9 && c[1].abs() <= 0.05 + 1e-9, "controls {c:?}");
    }
    let naive = naive_time(&p);
    eprintln!("plan: {:.1} s after {} iterations (naive start {naive:.1} s)", plan.duration(), plan.iterations.len());
    assert!(plan.duration() < naive - 1.0, "the plan {} is faster than its naive start {naive}", plan.duration());
    // The same problem gives the same plan.
    let again = Planner::new(&p).unwrap().solve(&mut []);
    assert_eq!(again.t, plan.t);
    assert_eq!(again.vessel, plan.vessel);
    // The forward simulator on a finer grid and step agrees with the plan's prediction.
    let deepest = plan.depth_range.iter().map(|d| d[0]).fold(f64::NEG_INFINITY, f64::max);
    let shallowest = plan.depth_range.iter().map(|d| d[1]).fold(f64::INFINITY, f64::min);
    let check = verify(&plan, &p, &p.model, 40, plan.duration() / 240.0);
    eprintln!(
        "predicted depth {shallowest:.2}..{deepest:.2} m; simulated {:.2}..{:.2} m; {check:?}",
        check.shallowest_m, check.deepest_m
    );
    assert_eq!(check.simulation, "completed");
    assert!(check.heading_error_deg < 1e-6 && check.offset_error_m < 1e-6);
    assert!((check.deepest_m - deepest).abs() < 5.0 && (check.shallowest_m - shallowest).abs() < 5.0);
}

#[test]
fn an_impossible_band_is_reported_infeasible_naming_the_band() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/impossible.json");
    let (spec, scene) = ProblemSpec::from_file(path).unwrap();
    let setup = spec.build(&scene).unwrap();
    let plan = Planner::new(&setup.problem).unwrap().solve(&mut []);
    match &plan.status {
        PlanStatus::Infeasible { constraint, by } => {
            assert_eq!(constraint, "depth band");
            assert!(*by > 30.0, "the band misses the steady array depth by tens of metres: {by}");
        }
        other => panic!("expected infeasible, got {other:?}"),
    }
}

#[test]
fn problem_files_name_their_bad_fields() {
    let mut v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json")).unwrap(),
    )
    .unwrap();
    v["limits"]["turn_rate_deg_s"] = (-1.0).into();
    v["scene"] = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json").into();
    let dir = std::env::temp_dir().join(format!("towcable-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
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
}
