//! Planning with the complete field equations: the same planner on the complete model's
//! discretisation agrees with the reduced one where the models agree, carries on where the
//! reduced model goes slack, and `planning.effects: "auto"` says which model planned.

use towcable::model::Effect;
use towcable::plan::*;
use towcable::scene::{PlanningEffects, ProblemSpec};

fn spec(name: &str) -> (ProblemSpec, towcable::scene::Scene) {
    ProblemSpec::from_file(format!("{}/problems/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// From the same start the two models' plans agree: the SCP is local, and from cold starts
/// each lands on its own turn a per cent or two apart (docs/problems.md), so the complete
/// model plans warm from the reduced plan, as `"auto"` does.
#[test]
fn the_line_turn_planned_with_bending_is_within_half_a_percent_of_the_reduced_plan() {
    let (mut s, scene) = spec("line-turn.json");
    let reduced = s.build(&scene).unwrap();
    s.planning.effects = Some(PlanningEffects::List(vec![Effect::AddedMass, Effect::Extension, Effect::Bending]));
    let bending = s.build(&scene).unwrap();
    assert!(bending.problem.model.is_full() && !reduced.problem.model.is_full());
    let r = plan_with_rounds(&reduced, &mut Quiet).unwrap();
    assert!(r.verified(&reduced), "{:?}", r.check);
    // The bands and end tolerances the reduced plan's rounds tightened to.
    let mut problem = bending.problem.clone();
    (problem.bands, problem.goal) = (r.planned_bands.clone(), r.planned_goal.clone());
    let b = Planner::warm(&problem, &r.plan.schedule()).unwrap().solve(&mut []);
    let (tr, tb) = (r.plan.duration(), b.duration());
    eprintln!("reduced {tr:.1} s, with bending {tb:.1} s ({:?})", b.status);
    assert!(b.feasible(&problem.scp), "{:?} {}", b.status, b.violation);
    assert!((tb - tr).abs() <= 0.005 * tr, "reduced {tr:.1} s, with bending {tb:.1} s");
    // And the check, on the finer grid with the complete model, passes.
    let dt = b.duration() / bending.problem.steps as f64 / 4.0;
    let check = verify_with(&b, &bending.problem, &bending.check_model, bending.check_segments, dt, 1.0);
    assert!(check.passed, "{check:?}");
}

/// A sharp slow turn (1.5 m/s at 0.5 deg/s, the studies' slack case) rolled out on the slow
/// turn's planning grid refined to 26 segments.
fn sharp_slow_turn(effects: Vec<Effect>) -> Result<Planner<'static>, PlanError> {
    let (mut s, scene) = spec("slow-turn.json");
    s.planning.segments = 26;
    s.planning.effects = Some(PlanningEffects::List(effects));
    let setup = Box::leak(Box::new(s.build(&scene).unwrap()));
    let k = setup.problem.steps;
    let dt = 45.0;
    // A 180 deg turn at 0.5 deg/s: 8 steps after one straight one.
    let turn_rate_deg_s = (0..=k).map(|j| if (2..=8).contains(&j) { 0.5 } else { 0.0 }).collect();
    let schedule =
        Schedule { turn_rate_deg_s, speed_m_s: vec![1.5; k + 1], winch_m_s: Vec::new(), time_s: dt * k as f64 };
    Planner::warm(&setup.problem, &schedule)
}

#[test]
fn the_reduced_rollout_stops_slack_with_time_and_node_where_the_complete_one_carries_on() {
    match sharp_slow_turn(vec![Effect::AddedMass, Effect::Extension]) {
        Err(PlanError::Slack(s)) => {
            eprintln!("{}", PlanError::Slack(s));
            assert!(s.tension_n <= 0.0, "{s:?}");
            // At the tow-cable/array junction (1000 m), within a cell of 50 m.
            assert!((s.s_m - 1000.0).abs() <= 60.0, "{s:?}");
            assert!(s.time_s > 45.0 && s.time_s <= 1800.0, "{s:?}");
            let text = PlanError::Slack(s).to_string();
            assert!(text.contains("slack") && text.contains(&format!("node {}", s.node)), "{text}");
        }
        Err(e) => panic!("expected slack, got {e}"),
        Ok(_) => panic!("the reduced rollout of the sharp slow turn did not go slack"),
    }
    let complete = sharp_slow_turn(vec![Effect::AddedMass, Effect::Extension, Effect::Bending]);
    assert!(complete.is_ok(), "{:?}", complete.err());
}

#[test]
fn the_slow_turn_with_auto_verifies_and_says_which_model_planned_and_why() {
    let (s, scene) = spec("slow-turn.json");
    assert_eq!(s.planning.effects, Some(PlanningEffects::Auto));
    let setup = s.build(&scene).unwrap();
    assert!(setup.complete.as_ref().is_some_and(|(m, _)| m.is_full()));
    let out = plan_with_rounds(&setup, &mut Quiet).unwrap();
    eprintln!("{:.1} s: {:?}", out.plan.duration(), out.model);
    assert!(out.verified(&setup), "{:?}", out.check);
    assert!(["reduced", "complete"].contains(&out.model.planned_with));
    assert!(out.model.reason.starts_with("auto: "), "{}", out.model.reason);
    let json = towcable::output::plan_json(&out, &setup, 0.0);
    assert_eq!(json["model"]["planned_with"], out.model.planned_with);
    assert_eq!(json["model"]["reason"], out.model.reason.as_str());
}
