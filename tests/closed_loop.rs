//! The closed loop at sea: the controller sees only its measurements, its filter finds the
//! world it flies in, and it holds the bands flying a plan it re-plans as it goes. Each run
//! flies problems/line-turn-sea.json's maneuver (about 1700 s of truth) in a few seconds.

use towcable::control::{fly, FlyOutcome, FlyWorld};
use towcable::plan::{plan_with_rounds, Bands, Plan, PlanSetup, Quiet};
use towcable::scene::ProblemSpec;
use towcable::uncertainty::Sample;

fn sea() -> PlanSetup {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn-sea.json");
    let (spec, scene) = ProblemSpec::from_file(path).unwrap();
    spec.build(&scene).unwrap()
}

/// The problem's plan (its first start, as `towcable plan` plans it) and the bands it was
/// planned to.
fn planned(setup: &PlanSetup) -> (Plan, Bands) {
    let setup = PlanSetup { starts: 1, ..setup.clone() };
    let outcome = plan_with_rounds(&setup, &mut Quiet).unwrap();
    assert!(outcome.verified(&setup), "the sea problem's plan verifies");
    (outcome.plan, outcome.planned_bands)
}

fn world(sample: Sample) -> FlyWorld {
    FlyWorld { sample, seed: 7, run: 0 }
}

fn flown(setup: &PlanSetup, plan: &(Plan, Bands), sample: Sample) -> FlyOutcome {
    fly(setup, &plan.0, &plan.1, &world(sample), &|_| false).unwrap()
}

#[test]
fn two_worlds_that_give_the_same_measurements_give_the_same_orders() {
    // Without depth sensors and load cell the controller sees only the vessel, whose motion
    // does not depend on the cable: worlds of different drag then measure alike.
    let mut setup = sea();
    let control = setup.control.as_mut().unwrap();
    control.sensors.depth = None;
    control.sensors.tension = None;
    let plan = planned(&setup);
    let a = flown(&setup, &plan, Sample::nominal());
    let b = flown(&setup, &plan, Sample { drag_scale: 1.15, ..Sample::nominal() });
    assert_eq!(a.series.len(), b.series.len());
    for (x, y) in a.series.iter().zip(&b.series) {
        assert_eq!(x.ordered, y.ordered, "the orders at {} s", x.t);
    }
    // The worlds differ: the array does not fly alike.
    let deepest = |o: &FlyOutcome| o.series.iter().map(|s| s.deepest_m).fold(f64::NEG_INFINITY, f64::max);
    assert!((deepest(&a) - deepest(&b)).abs() > 1.0, "{} against {}", deepest(&a), deepest(&b));
    assert_eq!(a.replans.len(), b.replans.len());
}

#[test]
fn a_drag_ten_percent_high_is_found_through_noise_and_a_gnss_gap() {
    let setup = sea();
    let control = setup.control.as_ref().unwrap();
    let gap = control.dropouts.iter().find(|d| d.sensor == towcable::control::SensorKind::Gnss).unwrap();
    assert_eq!((gap.from_s, gap.until_s), (300.0, 330.0), "the problem's 30 s GNSS gap");
    let plan = planned(&setup);
    let o = flown(&setup, &plan, Sample { drag_scale: 1.1, ..Sample::nominal() });
    assert!(o.simulation.completed(), "{}", o.simulation);
    assert!(o.filter_failure.is_none(), "{:?}", o.filter_failure);
    // The estimate ends within 3 % of the world's drag.
    assert!((o.final_drag_scale / 1.1 - 1.0).abs() < 0.03, "drag estimate {}", o.final_drag_scale);
    // Noise in, no NaN out: every estimate and order is a number once the filter started.
    for s in &o.series {
        for v in [s.est_x, s.est_y, s.est_heading_deg, s.est_speed_m_s, s.est_drag_scale, s.ordered.speed_m_s] {
            assert!(v.is_finite(), "at {} s", s.t);
        }
    }
    // Through the gap the position is dead-reckoned: the estimate stays within 10 m.
    for s in o.series.iter().filter(|s| s.t >= 300.0 && s.t < 330.0) {
        assert!((s.est_x - s.x).hypot(s.est_y - s.y) < 10.0, "at {} s", s.t);
    }
    assert!(o.replans.iter().any(|r| r.status == towcable::control::ReplanStatus::Taken));
}

#[test]
fn still_water_without_noise_flies_the_plan_and_finds_the_world() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json");
    let (mut spec, scene) = ProblemSpec::from_file(path).unwrap();
    let control = serde_json::json!({
        "replan_interval_s": 60,
        "sensors": {
            "gnss": {"position_std_m": 0, "velocity_std_m_s": 0},
            "log": {"std_m_s": 0},
            "heading": {"std_deg": 0},
            "depth": {"spacing_m": 50, "std_m": 0},
            "tension": {"std_fraction": 0}
        }
    });
    spec.control = Some(serde_json::from_value(control).unwrap());
    let setup = spec.build(&scene).unwrap();
    // The plan as `towcable plan` makes it (both starts), and its own check.
    let outcome = plan_with_rounds(&setup, &mut Quiet).unwrap();
    assert!(outcome.verified(&setup));
    let check = outcome.check.clone();
    let plan = (outcome.plan, outcome.planned_bands);
    let o = flown(&setup, &plan, Sample::nominal());
    assert!(o.passed, "{:?}", o.checks);
    // The closed loop flies the plan: the depth margins within 0.5 m of the plan's own check
    // (which flies the check's grid open loop).
    let (b, deep, shallow) = (&setup.problem.bands.depth_m, check.depth_margin_deep_m, check.depth_margin_shallow_m);
    assert!(
        ((b.deep - o.deepest_m) - deep).abs() <= 0.5,
        "deep margin {} against the check's {deep}",
        b.deep - o.deepest_m
    );
    assert!(
        ((o.shallowest_m - b.shallow) - shallow).abs() <= 0.5,
        "shallow margin {} against the check's {shallow}",
        o.shallowest_m - b.shallow
    );
    // Nothing to mend: the rest of the plan holds at every re-plan, and the maneuver ends
    // when the plan does.
    assert!(
        (o.maneuver_time_s - plan.0.duration()).abs() < 1e-6,
        "{} against {}",
        o.maneuver_time_s,
        plan.0.duration()
    );
    use towcable::control::ReplanStatus::{Kept, Refused};
    for r in &o.replans {
        assert!(matches!(r.status, Kept | Refused), "re-plan at {} s: {:?}, {}", r.t_s, r.status, r.reason);
    }
    assert!((o.final_drag_scale - 1.0).abs() < 0.005, "drag estimate {}", o.final_drag_scale);
    assert!(o.largest_current_error_m_s < 1e-6, "{}", o.largest_current_error_m_s);
    // Every re-plan within its budget, its phases and its check's rounds together.
    let budget = setup.control.as_ref().unwrap().replan_max_iterations;
    for r in &o.replans {
        assert!(r.iterations <= budget, "re-plan at {} s: {} iterations", r.t_s, r.iterations);
        // Its iterations' Clarabel solves are counted with it.
        assert!(r.iterations == 0 || r.qp_solves > 0, "re-plan at {} s: {} iterations, no solve", r.t_s, r.iterations);
    }
}

/// problems/slow-down-turn-shallow-winch-sea.json, its check (the truth) on the reduced model
/// with added mass and stretch so that the run takes seconds.
fn winch_sea() -> PlanSetup {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/slow-down-turn-shallow-winch-sea.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["verification"]["effects"] = serde_json::json!(["added_mass", "extension"]);
    let base = std::path::Path::new(path).parent().unwrap();
    let (spec, scene) = ProblemSpec::from_json(&v.to_string(), base).unwrap();
    spec.build(&scene).unwrap()
}

#[test]
fn the_closed_loop_commands_the_winch_within_its_limits() {
    let setup = winch_sea();
    let w = setup.problem.winch.clone().expect("the problem has a winch");
    let plan = planned(&setup);
    let planned_scope = plan.0.winch_path().expect("the plan commands the winch");
    let o = flown(&setup, &plan, Sample::nominal());
    assert!(o.simulation.completed(), "{}", o.simulation);
    assert!(o.passed, "{:?} by {}", o.failed, o.miss);
    assert!(o.filter_failure.is_none(), "{:?}", o.filter_failure);
    let dt = setup.control.as_ref().unwrap().time_step_s;
    let mut last = 0.0;
    for s in &o.series {
        let (scope, rate) = (s.scope_m.expect("the truth's scope"), s.ordered.winch_m_s.expect("a winch order"));
        // The drum's limits, its rate and the rate's change per tick.
        assert!(scope >= w.scope_m[0] - 1e-6 && scope <= w.scope_m[1] + 1e-6, "scope {scope} m at {} s", s.t);
        assert!(rate.abs() <= w.rate_m_s + 1e-9, "rate {rate} m/s at {} s", s.t);
        assert!((rate - last).abs() <= w.accel_m_s2 * dt + 1e-9, "rate step {} at {} s", rate - last, s.t);
        last = rate;
        // At rest on the first line; until the first re-plan takes over, the plan's scope.
        if s.t < 0.0 {
            assert_eq!((scope, rate), (plan.0.scope[0][0], 0.0), "at {} s", s.t);
        } else if s.t < 25.0 {
            assert!(
                (scope - planned_scope.at(s.t).scope).abs() < 1.0,
                "scope {scope} m at {} s, planned {:?}",
                s.t,
                planned_scope.at(s.t)
            );
        }
    }
    // The drum paid out and hauled in as the plan does, and ends at rest on the goal's scope.
    let (lo, hi) =
        o.series.iter().filter_map(|s| s.scope_m).fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let (plo, phi) = planned_scope.range();
    assert!((lo - plo).abs() < 30.0 && (hi - phi).abs() < 30.0, "flown {lo}..{hi} m, planned {plo}..{phi} m");
    let end = o.series.last().unwrap();
    assert!((end.scope_m.unwrap() - 1000.0).abs() < 1.0 && end.ordered.winch_m_s == Some(0.0), "{:?}", end.scope_m);
    // In the nominal world the filter keeps the drag it started with while the drum moves:
    // its predictors fly the drum's scope (a predictor that did not drove it to its bound).
    for s in &o.series {
        assert!((s.est_drag_scale - 1.0).abs() < 0.08, "drag estimate {} at {} s", s.est_drag_scale, s.t);
    }
    // Re-plans took the drum over part-way (not only at the start), and where none was needed
    // the rest of the plan was kept.
    use towcable::control::ReplanStatus::{Kept, Taken};
    let count = |s: towcable::control::ReplanStatus| o.replans.iter().filter(|r| r.status == s).count();
    let later = o.replans.iter().filter(|r| r.status == Taken && r.t_s > 0.0).count();
    assert!(
        later >= 1 && count(Taken) + count(Kept) >= 5,
        "{} taken ({later} after the start), {} kept",
        count(Taken),
        count(Kept)
    );
}
