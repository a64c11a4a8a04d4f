//! Re-planning part-way through a maneuver (the closed loop's step): from the plan's own state
//! the remainder is the rest of the plan; after the current changes it is re-planned to meet
//! every constraint in the changed world, taking over continuously from the last plan; bad
//! requests are refused naming what is wrong.

use towcable::model::CurrentProfile;
use towcable::motion::{KnotPath, TowMotion};
use towcable::plan::*;

fn problem() -> PlanProblem {
    towcable::reference::small_line_turn(8, 12)
}

/// The knot (before the last few) where the plan turns fastest.
fn turning_knot(plan: &Plan) -> usize {
    let last = plan.t.len() - 1 - replan::MIN_REMAINDER_STEPS;
    (1..=last).max_by(|a, b| plan.turn_rate[*a].abs().total_cmp(&plan.turn_rate[*b].abs())).unwrap()
}

/// The plan's own state at its knot `k`, as a measurement.
fn at_knot(plan: &Plan, k: usize) -> Measured {
    let vessel = KnotPath::new(plan.knots()).state(plan.t[k]);
    Measured { elapsed_s: plan.t[k], vessel, cable: plan.states[k].clone(), winch: None }
}

/// `p` with a steady current of `east` m/s more to starboard of the first line.
fn with_more_current(p: &PlanProblem, east: f64) -> PlanProblem {
    let mut world = p.clone();
    world.model.current = CurrentProfile::new(vec![(0.0, [east, 0.0])]).into();
    world
}

/// Halfway between the turning knot ([`turning_knot`]) and the one before: where the re-plans start.
fn mid_turn(plan: &Plan) -> f64 {
    let k = turning_knot(plan);
    0.5 * (plan.t[k - 1] + plan.t[k])
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn from_the_plans_own_state_the_remainder_is_the_rest_of_the_plan() {
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let k = turning_knot(&plan);
    // Measured a knot before: the remainder takes over at k, predicted by the plan's own step.
    let remainder = Remainder::new(&p, &plan, at_knot(&plan, k - 1)).unwrap();
    assert_eq!(remainder.start_s(), plan.t[k]);
    assert_eq!(remainder.problem.steps, plan.t.len() - 1 - k);
    assert!(remainder.problem.start.turn_rate_deg_s.abs() > 0.05, "not turning at the takeover knot");
    // The warm start, rolled out, is the plan from k on: the same knots, states and bands.
    let warm = Planner::warm(&remainder.problem, &remainder.warm).unwrap().into_plan();
    assert_eq!(warm.t.len(), plan.t.len() - k);
    for (j, kk) in (k..plan.t.len()).enumerate() {
        assert!(close(warm.t[j], plan.t[kk], 1e-12), "time at knot {kk}");
        for c in 0..4 {
            assert!(close(warm.vessel[j][c], plan.vessel[kk][c], 1e-9), "vessel {c} at knot {kk}");
        }
        assert!(close(warm.turn_rate[j], plan.turn_rate[kk], 1e-9), "turn rate at knot {kk}");
        assert!(close(warm.tow_tension[j], plan.tow_tension[kk], 1e-9), "tow tension at knot {kk}");
        assert!(close(warm.depth_range[j].deepest, plan.depth_range[kk].deepest, 1e-9), "depth at knot {kk}");
    }
    assert_eq!(warm.lines, plan.lines);
    // Every soft row of the rest is what it was in the plan: as feasible.
    assert!(warm.violation <= plan.violation + 1e-9, "{} against {}", warm.violation, plan.violation);
    // Re-planned, it stays within the plan's smoothing cap and meets every constraint.
    let replanned = remainder.plan(&mut []).unwrap();
    assert!(replanned.feasible(&p.scp), "{:?}, violation {}", replanned.status, replanned.violation);
    let cap = plan.least_time_s.unwrap() * (1.0 + p.smoothing_budget);
    assert!(replanned.duration() <= cap + 1e-6, "{} beyond the cap {cap}", replanned.duration());
    assert_eq!(replanned.t[0], plan.t[k]);
}

#[test]
fn after_the_current_changes_the_replan_holds_the_bands_and_takes_over_continuously() {
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let world = with_more_current(&p, 0.05);
    let k = turning_knot(&plan);
    let now = fly_to(&world, &plan, mid_turn(&plan)).unwrap();
    // In the changed world the rest of the plan misses what the plan met.
    let remainder = Remainder::new(&world, &plan, now).unwrap();
    let warm = Planner::warm(&remainder.problem, &remainder.warm).unwrap().into_plan();
    assert!(warm.violation > 10.0 * p.scp.violation_tol, "the change made no difference: {}", warm.violation);
    let replanned = remainder.plan(&mut []).unwrap();
    assert!(replanned.feasible(&p.scp), "{:?}, violation {}", replanned.status, replanned.violation);
    // It takes over at the plan's knot, at the plan's turn rate and speed, on the plan's lines.
    assert_eq!(replanned.t[0], plan.t[k]);
    assert!(close(replanned.turn_rate[0], plan.turn_rate[k], 1e-12));
    assert!(close(replanned.vessel[0][3], plan.vessel[k][3], 1e-12));
    assert_eq!(replanned.lines, plan.lines);
    // What it predicts in the changed world holds every band.
    let b = &p.bands;
    for (j, d) in replanned.depth_range.iter().enumerate() {
        assert!(
            d.deepest <= b.depth_m.deep + 0.01 && d.shallowest >= b.depth_m.shallow - 0.01,
            "depth at knot {j}: {d:?}"
        );
    }
    assert!(replanned.tow_tension.iter().all(|t| *t <= b.max_tow_tension_n + 10.0));
}

#[test]
fn a_replan_that_cannot_be_made_is_refused_naming_what_is_wrong() {
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let good = at_knot(&plan, 2);
    let refused = |now: Measured, problem: &PlanProblem| match Remainder::new(problem, &plan, now) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted"),
    };
    let end = plan.duration();
    for (now, says) in [
        (Measured { elapsed_s: f64::NAN, ..good.clone() }, "elapsed_s"),
        (Measured { elapsed_s: end + 1.0, ..good.clone() }, "elapsed_s"),
        (at_knot(&plan, plan.t.len() - 3), "fly the rest of the plan"),
        (Measured { cable: vec![f64::NAN; good.cable.len()], ..good.clone() }, "cable"),
    ] {
        let e = refused(now, &p);
        assert!(e.contains(says), "{e}");
    }
    let short = Measured { cable: good.cable[1..].to_vec(), ..good.clone() };
    let e = Remainder::new(&p, &plan, short).map(|r| r.plan(&mut [])).err().map(|e| e.to_string());
    let e = e.expect("a cable of the wrong size was accepted");
    assert!(e.contains("unknowns"), "{e}");
    let remainder = Remainder::new(&p, &plan, good.clone()).unwrap();
    let e = refused(good, &remainder.problem);
    assert!(e.contains("already a remainder"), "{e}");
}

/// With the winch: measured part-way through a plan that pays out and hauls in, the remainder
/// starts with the drum where the plan has it (part-way out, running), its warm start is the
/// rest of the plan (scope included), and re-planned it meets every constraint, ending at rest
/// on the goal's scope. A measurement without the drum's state is refused.
#[test]
fn with_the_winch_the_remainder_takes_the_drum_over_running() {
    let mut p = problem();
    let first = p.start_scope_m();
    p.winch = Some(PlanWinch {
        scope_m: [0.6 * first, 1.3 * first],
        rate_m_s: 1.0,
        accel_m_s2: 0.05,
        goal_scope_m: Some(first),
    });
    p.goal.steady_depth_m = None;
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    assert!(plan.feasible(&p.scp), "{:?}", plan.status);
    // Where the drum runs fastest, before the last few knots.
    let last = plan.t.len() - 1 - replan::MIN_REMAINDER_STEPS;
    let k = (1..=last).max_by(|a, b| plan.scope[*a][1].abs().total_cmp(&plan.scope[*b][1].abs())).unwrap();
    assert!(plan.scope[k][1].abs() > 0.05, "the drum barely runs: {:?}", plan.scope[k]);
    let mut now = at_knot(&plan, k - 1);
    now.winch = Some(towcable::disc::Reel { scope: plan.scope[k - 1][0], rate: plan.scope[k - 1][1] });
    let remainder = Remainder::new(&p, &plan, now.clone()).unwrap();
    let restart = remainder.problem.restart.as_ref().unwrap().winch.unwrap();
    assert!(close(restart.scope, plan.scope[k][0], 1e-9) && close(restart.rate, plan.scope[k][1], 1e-9), "{restart:?}");
    let warm = Planner::warm(&remainder.problem, &remainder.warm).unwrap().into_plan();
    for (j, kk) in (k..plan.t.len()).enumerate() {
        assert!(close(warm.scope[j][0], plan.scope[kk][0], 1e-9), "scope at knot {kk}");
        assert!(close(warm.tow_tension[j], plan.tow_tension[kk], 1e-6), "tow tension at knot {kk}");
    }
    let replanned = remainder.plan(&mut []).unwrap();
    assert!(replanned.feasible(&p.scp), "{:?}, violation {}", replanned.status, replanned.violation);
    let end = replanned.scope.last().unwrap();
    assert!(close(end[0], first, 1e-6) && end[1].abs() < 1e-9, "{end:?}");
    // Without the drum's state, or with a drum the problem does not have: refused by name.
    let err = Remainder::new(&p, &plan, Measured { winch: None, ..now.clone() }).unwrap_err();
    assert!(err.to_string().contains("winch"), "{err}");
    let err = Remainder::new(&problem(), &plan, now).unwrap_err();
    assert!(err.to_string().contains("winch"), "{err}");

    // The cable predictor flown knot by knot along the plan with its drum is the plan's own
    // rollout, its depths on the scope out (the first section stretched to it).
    let [a, b] = p.bands.depth_nodes;
    let grid = towcable::disc::Grid::new(&p.model, p.segments);
    let arcs: Vec<f64> = grid.s[a..=b].to_vec();
    let motion = plan.motion();
    let s0 = motion.state(0.0);
    let mut cable = CablePredictor::steady(&p, s0.heading_deg, s0.speed).unwrap();
    let mut moved = 0.0f64;
    for kk in 1..plan.t.len() {
        let (t0, t1) = (plan.t[kk - 1], plan.t[kk]);
        let reel = towcable::disc::ReelStep { start: motion.reel(t0).unwrap(), end: motion.reel(t1).unwrap() };
        cable.step_reeled(&motion.state(t1), t1 - t0, Some(reel)).unwrap();
        let depths = cable.depths(&arcs);
        let deep = depths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!((deep - plan.depth_range[kk].deepest).abs() < 1e-6, "knot {kk}: {deep} m");
        moved = moved.max((plan.scope[kk][0] - first).abs());
    }
    assert!(moved > 5.0, "the drum moved only {moved} m");
}

#[test]
fn a_total_budget_bounds_both_phases_together() {
    let p = problem();
    let free = Planner::new(&p).unwrap().solve(&mut []);
    let least_time = free.iterations.iter().filter(|r| r.phase == Phase::Objective).count();
    let smoothing = free.iterations.len() - least_time;
    assert!(least_time >= 2 && smoothing >= 2, "{least_time} and {smoothing} iterations: both phases needed");
    // One iteration into the smoothing: the least time found as before, then the budget ends.
    let mut capped = p.clone();
    capped.scp.total_iterations = Some(least_time + 1);
    let plan = Planner::new(&capped).unwrap().solve(&mut []);
    assert_eq!(plan.iterations.len(), least_time + 1);
    for (a, b) in plan.iterations.iter().zip(&free.iterations).take(least_time) {
        assert_eq!((a.phase, a.time_s, a.accepted), (b.phase, b.time_s, b.accepted));
    }
    assert_eq!(plan.iterations[least_time].phase, Phase::Smoothing);
    // A remainder keeps the budget: its re-plan takes no more than it.
    let k = turning_knot(&free);
    capped.scp.total_iterations = Some(2);
    let remainder = Remainder::new(&capped, &free, at_knot(&free, k - 1)).unwrap();
    assert!(remainder.plan(&mut []).unwrap().iterations.len() <= 2);
    // The rest of the last plan as a plan of the remainder is its warm start, not iterated.
    let rest = remainder.warm_plan().unwrap();
    assert!(rest.iterations.is_empty());
    assert!(close(rest.duration(), free.duration(), 1e-9), "{} against {}", rest.duration(), free.duration());
}

#[test]
fn a_replan_out_of_budget_returns_where_its_smoothing_got() {
    // The real-time iteration's step: a re-plan of one iteration after the current changed
    // is not converged, but it is nearer the changed world's constraints than the rest of the
    // last plan, and keeps the last plan's least time for the next re-plan to smooth from.
    let p = problem();
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let mut world = with_more_current(&p, 0.1);
    world.scp.total_iterations = Some(1);
    let now = fly_to(&world, &plan, mid_turn(&plan)).unwrap();
    let remainder = Remainder::new(&world, &plan, now).unwrap();
    let rest = remainder.warm_plan().unwrap();
    let replanned = remainder.plan(&mut []).unwrap();
    assert_eq!(replanned.iterations.len(), 1);
    assert!(replanned.iterations.iter().all(|r| r.phase == Phase::Smoothing));
    assert_eq!(replanned.status, PlanStatus::IterationLimit);
    assert!(
        replanned.violation < 0.9 * rest.violation,
        "violation {} against the rest's {}",
        replanned.violation,
        rest.violation
    );
    assert_ne!(replanned.turn_rate, rest.turn_rate, "it moved off its warm start");
    assert_eq!(replanned.least_time_s, plan.least_time_s);
}
