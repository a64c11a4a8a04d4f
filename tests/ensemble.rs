//! The Monte Carlo ensemble: a portable, seeded generator (the same runs with any thread count
//! and in any shard), the declared uncertainty validated field by field, the sampled worlds
//! applied as declared, and a world without uncertainty judged as the plan's own check.

use towcable::ensemble::*;
use towcable::plan::{plan_with_rounds, verify_with, Planner, Quiet};
use towcable::scene::ProblemSpec;
use towcable::{Scene, SceneError};

/// The on-line turn's starting guess as a plan (no SCP iterations: fast) and its check.
fn plan_and_check() -> (towcable::plan::PlanSetup, ProblemSpec, CheckRun, towcable::plan::Plan) {
    let path = format!("{}/problems/line-turn-on-line.json", env!("CARGO_MANIFEST_DIR"));
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    let setup = spec.build(&scene).unwrap();
    let plan = Planner::new(&setup.problem).unwrap().into_plan();
    let dt = plan.duration() / setup.problem.steps as f64 / 4.0;
    let check = CheckRun::of_plan(&setup, &plan, dt);
    (setup, spec, check, plan)
}

/// The check a plan writes as check-scene.json, read back, is the check it flies: the same
/// model, grid and steps, and the track to the round trip of its angles through degrees.
#[test]
fn the_written_check_scene_reads_back_as_the_plans_check() {
    let path = format!("{}/problems/line-turn-on-line.json", env!("CARGO_MANIFEST_DIR"));
    let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
    let (setup, _, check, plan) = plan_and_check();
    let written = serde_json::to_string(&spec.replay_scene(&scene, &plan, check.time_step)).unwrap();
    let read = CheckRun::from_scene(&Scene::from_json(&written).unwrap()).unwrap();
    assert_eq!(read.model.sections, setup.check_model.sections);
    assert_eq!(read.model.current, setup.check_model.current);
    assert_eq!((read.segments, read.time_step, read.duration), (check.segments, check.time_step, check.duration));
    assert_eq!(read.rho_infinity, check.rho_infinity);
    assert_eq!(read.track.knots().len(), check.track.knots().len());
    for (a, b) in read.track.knots().iter().zip(check.track.knots()) {
        assert_eq!((a.t, a.x, a.y, a.v), (b.t, b.x, b.y, b.v));
        assert!((a.psi - b.psi).abs() <= 1e-15 * b.psi.abs().max(1.0) && (a.r - b.r).abs() <= 1e-15, "{a:?} {b:?}");
    }
    // A scene that flies no planned track is refused, naming what it lacks.
    let e = CheckRun::from_scene(&Scene::reference_tow()).unwrap_err().to_string();
    assert!(e.contains("tow_point.knots"), "{e}");
}

fn spread(range: [f64; 2]) -> Option<SpreadSpec> {
    Some(SpreadSpec { range: Some(range), ..Default::default() })
}

fn normal(mean: f64, std: f64) -> Option<SpreadSpec> {
    Some(SpreadSpec { mean: Some(mean), std: Some(std), ..Default::default() })
}

#[test]
fn the_wilson_interval_matches_its_formula_and_its_known_values() {
    // 2 of 8 and 50 of 100, against published 95 % Wilson intervals.
    let [lo, hi] = wilson_95(2, 8);
    assert!((lo - 0.0715).abs() < 5e-4 && (hi - 0.5907).abs() < 5e-4, "{lo} {hi}");
    let [lo, hi] = wilson_95(50, 100);
    assert!((lo - 0.4038).abs() < 5e-4 && (hi - 0.5962).abs() < 5e-4, "{lo} {hi}");
    // All passed: the upper end is 1 and the lower end below it.
    let [lo, hi] = wilson_95(20, 20);
    assert!(hi == 1.0 && lo > 0.8 && lo < 0.85, "{lo} {hi}");
}

#[test]
fn samples_are_portable_per_run_and_shards_partition_the_runs() {
    let u = UncertaintySpec {
        current_speed_m_s: spread([0.0, 0.5]),
        speed_error: normal(0.0, 0.03),
        drag_scale: spread([0.8, 1.2]),
        ..Default::default()
    }
    .validate("uncertainty")
    .unwrap();
    let a = u.sample(42, 7);
    assert_eq!(a, u.sample(42, 7), "the same seed and run give the same world");
    assert_ne!(a, u.sample(42, 8));
    assert_ne!(a, u.sample(43, 7));
    // Exact quantities stay exact; the others stay within their spreads.
    for run in 0..200 {
        let s = u.sample(1, run);
        assert_eq!((s.heading_error_deg, s.cross_track_m, s.weight_scale), (0.0, 0.0, 1.0));
        assert!((0.0..=0.5).contains(&s.current_speed_m_s) && (0.8..=1.2).contains(&s.drag_scale));
        assert!(s.speed_error.abs() <= 0.09 + 1e-12, "truncated at 3 std: {}", s.speed_error);
    }
    // Pinned values: the generator is ChaCha8 from the seed, stream = run, 53-bit uniforms.
    // (Values of this release's first run: a change of generator or draw order shows here.)
    let s = u.sample(42, 0);
    assert_eq!(
        [s.current_speed_m_s, s.speed_error, s.drag_scale],
        [0.3409480961533357, -0.008604934262584714, 1.0509442084789362],
        "{s:?}"
    );
    let mut shards: Vec<usize> = (1..=3).flat_map(|i| Shard { index: i, count: 3 }.runs(10)).collect();
    shards.sort();
    assert_eq!(shards, (0..10).collect::<Vec<_>>());
    assert!(Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err() && Shard::parse("x").is_err());
    assert_eq!(Shard::parse("2/5").unwrap(), Shard { index: 2, count: 5 });
}

#[test]
fn uncertainty_errors_name_the_field() {
    let bad = |u: UncertaintySpec, field: &str| match u.validate("uncertainty") {
        Err(SceneError::Invalid { path, reason }) => assert_eq!(path, field, "{reason}"),
        other => panic!("expected an error on {field}: {other:?}"),
    };
    bad(UncertaintySpec { drag_scale: spread([1.2, 0.8]), ..Default::default() }, "uncertainty.drag_scale");
    bad(UncertaintySpec { drag_scale: spread([-1.0, 1.0]), ..Default::default() }, "uncertainty.drag_scale");
    bad(UncertaintySpec { speed_error: normal(0.0, -1.0), ..Default::default() }, "uncertainty.speed_error");
    let both = SpreadSpec { range: Some([0.0, 1.0]), mean: Some(0.5), std: Some(0.1) };
    bad(UncertaintySpec { cross_track_m: Some(both), ..Default::default() }, "uncertainty.cross_track_m");
    let half = SpreadSpec { mean: Some(0.5), ..Default::default() };
    bad(UncertaintySpec { heading_error_deg: Some(half), ..Default::default() }, "uncertainty.heading_error_deg");
}

/// `planning.scenarios: "auto"`'s candidates: every combination of the corner values, the
/// speed error standing in as an error of the forecast, the nominal world left out.
#[test]
fn the_corners_of_an_uncertainty_are_every_combination_of_its_corner_values() {
    let u = UncertaintySpec {
        current_error_m_s: spread([0.0, 0.04]),
        current_error_direction_deg: spread([0.0, 360.0]),
        speed_error: spread([-0.01, 0.01]),
        drag_scale: normal(1.0, 0.05),
        cross_track_m: normal(0.0, 3.0),
        ..Default::default()
    }
    .validate("uncertainty")
    .unwrap();
    let c = u.corners(3.0).unwrap();
    // Eight directions of the forecast's error at 0.04 + 0.01 x 3 m/s, each with drag at
    // 1 -+ 2 std; the cross-track error gives none.
    assert_eq!(c.len(), 16);
    for (i, sc) in c.iter().enumerate() {
        assert!((sc.current_error_m_s - 0.07).abs() < 1e-12, "{sc:?}");
        assert_eq!(sc.current_error_direction_deg, 45.0 * (i / 2) as f64);
        assert_eq!(sc.drag_scale, Some(if i % 2 == 0 { 0.9 } else { 1.1 }));
        assert!(sc.name.as_deref().unwrap().contains("drag x"), "{sc:?}");
    }
    // A narrower direction range: five directions from end to end; a uniform current whose
    // range starts at 0 keeps the scene's current as one of its corners.
    let u = UncertaintySpec {
        current_speed_m_s: spread([0.0, 0.3]),
        current_direction_deg: spread([80.0, 100.0]),
        weight_scale: spread([0.9, 1.1]),
        ..Default::default()
    }
    .validate("uncertainty")
    .unwrap();
    let c = u.corners(3.0).unwrap();
    // (the scene's current, or 0.3 m/s in five directions) x (weight 0.9, 1.1).
    assert_eq!(c.len(), 12, "{c:?}");
    let dirs: Vec<f64> = c.iter().filter(|s| s.current_speed_m_s > 0.0).map(|s| s.current_direction_deg).collect();
    assert_eq!(dirs, vec![80.0, 80.0, 85.0, 85.0, 90.0, 90.0, 95.0, 95.0, 100.0, 100.0]);
    assert_eq!(c.iter().filter(|s| s.current_speed_m_s == 0.0).count(), 2);
    // Nothing a scenario can hold: no corners.
    let u = UncertaintySpec { cross_track_m: normal(0.0, 3.0), ..Default::default() }.validate("u").unwrap();
    assert!(u.corners(3.0).unwrap().is_empty());
}

#[test]
fn auto_scenarios_need_an_uncertainty_and_a_bad_value_is_named() {
    let path = format!("{}/problems/line-turn.json", env!("CARGO_MANIFEST_DIR"));
    let (mut spec, scene) = ProblemSpec::from_file(&path).unwrap();
    spec.planning.scenarios = towcable::scene::PlanningScenarios::Auto;
    match spec.build(&scene) {
        Err(SceneError::Invalid { path, reason }) => {
            assert_eq!(path, "planning.scenarios");
            assert!(reason.contains("uncertainty"), "{reason}");
        }
        other => panic!("expected an error: {:?}", other.map(|_| ())),
    }
    let text =
        std::fs::read_to_string(&path).unwrap().replace("\"starts\": 2", "\"starts\": 2, \"scenarios\": \"all\"");
    match ProblemSpec::from_json(&text, std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems"))) {
        Err(e) => assert!(e.to_string().contains("planning.scenarios") && e.to_string().contains("auto"), "{e}"),
        Ok(_) => panic!("\"all\" is no value of planning.scenarios"),
    }
}

#[test]
fn a_sampled_world_is_applied_as_declared() {
    let (_, _, check, _) = plan_and_check();
    let sample = Sample {
        current_speed_m_s: 0.2,
        current_direction_deg: 90.0,
        current_scale: 1.0,
        speed_error: 0.1,
        cross_track_m: 5.0,
        heading_error_deg: 90.0,
        drag_scale: 1.5,
        added_mass_scale: 0.5,
        weight_scale: 2.0,
        current_error_m_s: 0.0,
        current_error_direction_deg: 0.0,
    };
    let w = sample.world(&check.model);
    let (s0, s1) = (&check.model.sections[0], &w.sections[0]);
    assert_eq!(
        (s1.hydro.cn, s1.hydro.ct, s1.hydro.ca, s1.weight),
        (1.5 * s0.hydro.cn, 1.5 * s0.hydro.ct, 0.5 * s0.hydro.ca, 2.0 * s0.weight)
    );
    let c = w.current.as_steady().unwrap().points()[0].1;
    assert!((c[0] - 0.2).abs() < 1e-12 && c[1].abs() < 1e-12, "east: {c:?}");
    let (k0, k1) = (check.track.knots(), sample.fly(&check.track));
    let k1 = k1.knots();
    assert!((sample.flown_duration(check.duration) - check.duration / 1.1).abs() < 1e-9);
    // A quarter turn to starboard about the start, then 5 m to starboard of the start heading.
    let (a, b) = (&k0[k0.len() / 2], &k1[k1.len() / 2]);
    let (dx, dy) = (a.x - k0[0].x, a.y - k0[0].y);
    let psi0 = k0[0].psi;
    let want = [k0[0].x + dy + 5.0 * psi0.cos(), k0[0].y - dx - 5.0 * psi0.sin()];
    assert!((b.x - want[0]).abs() < 1e-9 && (b.y - want[1]).abs() < 1e-9, "{b:?} against {want:?}");
    assert!((b.psi - a.psi - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((b.t - a.t / 1.1).abs() < 1e-9 && (b.v - 1.1 * a.v).abs() < 1e-12 && (b.r - 1.1 * a.r).abs() < 1e-15);
    // A scene's own current profile, scaled (no uniform current drawn).
    let mut with_profile = check.model.clone();
    with_profile.current = towcable::model::CurrentProfile::new(vec![(0.0, [0.1, 0.2]), (300.0, [0.0, 0.05])]).into();
    let scaled = Sample { current_speed_m_s: 0.0, current_scale: 2.0, ..sample.clone() }.world(&with_profile);
    let v: Vec<[f64; 2]> = scaled.current.as_steady().unwrap().points().iter().map(|p| p.1).collect();
    assert_eq!(v, vec![[0.2, 0.4], [0.0, 0.1]]);
    // The forecast's error, 0.1 m/s toward the south, added at every depth of the forecast.
    let erred = Sample { current_speed_m_s: 0.0, current_error_m_s: 0.1, current_error_direction_deg: 180.0, ..sample }
        .world(&with_profile);
    let v: Vec<[f64; 2]> = erred.current.as_steady().unwrap().points().iter().map(|p| p.1).collect();
    assert!((v[0][0] - 0.1).abs() < 1e-12 && (v[0][1] - 0.1).abs() < 1e-12, "{v:?}");
    assert!(v[1][0].abs() < 1e-12 && (v[1][1] + 0.05).abs() < 1e-12, "{v:?}");
}

#[test]
fn an_exact_world_is_the_plans_check_and_threads_do_not_change_the_runs() {
    let (setup, _, check, plan) = plan_and_check();
    let exact = UncertaintySpec::default().validate("uncertainty").unwrap();
    let lines = towcable::plan::goal_lines(&setup.problem).unwrap();
    let one = run_one(&setup, &check, &lines, &exact, 1, 0);
    let dt = check.time_step;
    let own =
        verify_with(&plan, &setup.problem, &setup.check_model, setup.check_segments, dt, setup.check_rho_infinity);
    eprintln!("exact world: {one:?}; check deepest {} shallowest {}", own.deepest_m, own.shallowest_m);
    assert_eq!(
        (one.deepest_m, one.shallowest_m, one.min_tension_n),
        (own.deepest_m, own.shallowest_m, own.min_tension_n)
    );
    // Judged by the bands; the end conditions are reported as the check measured them.
    let bands = ["depth_deep", "depth_shallow", "tow_tension", "least_tension"];
    let judged = own.checks.iter().filter(|c| bands.contains(&c.name.as_str())).all(|c| c.passed);
    assert_eq!(one.passed, judged && own.simulation.completed());
    assert_eq!(one.array_off_line_m, own.array_off_line_m);
    assert_eq!(one.tail_settle_m.to_bits(), own.steady_tail_depth_error_m.to_bits());
    // The plan's own world keeps its bands on its straight tows.
    assert!(one.straight_holds, "{:?} by {}", one.straight_failed, one.straight_miss);
    // A spread ensemble, with one thread and with two, whole and in two shards: the same runs.
    let u = UncertaintySpec {
        current_speed_m_s: spread([0.0, 0.3]),
        drag_scale: spread([0.85, 1.15]),
        ..Default::default()
    }
    .validate("uncertainty")
    .unwrap();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let whole1 = pool(1).install(|| run_ensemble(&setup, &check, &lines, &u, 9, 6, Shard::WHOLE, &|| true));
    let whole2 = pool(2).install(|| run_ensemble(&setup, &check, &lines, &u, 9, 6, Shard::WHOLE, &|| true));
    let key = |o: &RunOutcome| (o.run, o.sample.values(), o.deepest_m, o.shallowest_m, o.max_tow_tension_n, o.passed);
    // A stop (Ctrl-C) after the second run: the runs not started are left out, those made are
    // the whole ensemble's own, in run order.
    let done = std::sync::atomic::AtomicUsize::new(0);
    let go_on = || done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 < 2;
    let part = pool(2).install(|| run_ensemble(&setup, &check, &lines, &u, 9, 6, Shard::WHOLE, &go_on));
    assert!(part.len() >= 2 && part.len() < 6, "{} runs", part.len());
    assert!(part.windows(2).all(|w| w[0].run < w[1].run));
    for r in &part {
        assert_eq!(key(r), key(&whole1[r.run]));
    }
    assert_eq!(whole1.iter().map(key).collect::<Vec<_>>(), whole2.iter().map(key).collect::<Vec<_>>());
    let mut sharded: Vec<RunOutcome> = (1..=2)
        .flat_map(|i| run_ensemble(&setup, &check, &lines, &u, 9, 6, Shard { index: i, count: 2 }, &|| true))
        .collect();
    sharded.sort_by_key(|o| o.run);
    assert_eq!(sharded.iter().map(key).collect::<Vec<_>>(), whole1.iter().map(key).collect::<Vec<_>>());
    let summary = EnsembleSummary::of(&whole1);
    assert_eq!(summary.runs, 6);
    assert_eq!(summary.passed, whole1.iter().filter(|o| o.passed).count());
    // A world whose own straight tow already breaks the band is counted apart: the cable 30 %
    // heavier in water sinks the array below the band before any turn.
    let heavy = UncertaintySpec { weight_scale: spread([1.3, 1.3]), ..Default::default() }.validate("u").unwrap();
    let sunk = run_one(&setup, &check, &lines, &heavy, 1, 0);
    eprintln!("heavy world: deepest {} m, {:?} by {}", sunk.deepest_m, sunk.straight_failed, sunk.straight_miss);
    assert!(!sunk.passed && !sunk.straight_holds);
    use towcable::ensemble::{StraightEnd, StraightMiss};
    use towcable::plan::verify::CheckKind;
    assert_eq!(sunk.straight_failed, Some(StraightMiss::Band(StraightEnd::Start, CheckKind::DepthDeep)));
    assert_eq!(sunk.straight_failed.unwrap().to_string(), "start:depth_deep");
    assert!(sunk.straight_miss > 0.0 && sunk.straight_miss <= sunk.deepest_m - setup.problem.bands.depth_m.deep + 1e-9);
    let counted = EnsembleSummary::of(&[one.clone(), sunk]);
    assert_eq!(counted.straight_breaks, 1);
    assert_eq!(counted.passed_where_straight_holds, one.passed as usize);
}

#[test]
fn the_envelope_is_the_least_and_greatest_over_the_runs_that_reach_each_time() {
    let outcome = |run: usize, t: Vec<f64>, deep: Vec<f64>| RunOutcome {
        run,
        sample: UncertaintySpec::default().validate("u").unwrap().sample(1, run),
        deepest_m: 0.0,
        shallowest_m: 0.0,
        max_tow_tension_n: 0.0,
        min_tension_n: 0.0,
        array_off_line_m: 0.0,
        tail_settle_m: 0.0,
        closed_loop: None,
        passed: true,
        failed: None,
        miss: 0.0,
        simulation: towcable::sim::RunEnd::Completed,
        straight_holds: true,
        straight_failed: None,
        straight_miss: 0.0,
        series: towcable::plan::verify::CheckSeries {
            tow_tension_n: deep.clone(),
            shallowest_m: deep.clone(),
            deepest_m: deep,
            t,
        },
    };
    // One run over 0..10 s rising 100 -> 110 m, a shorter one over 0..5 s at 120 m.
    let runs = [outcome(0, vec![0.0, 10.0], vec![100.0, 110.0]), outcome(1, vec![0.0, 5.0], vec![120.0, 120.0])];
    let e = envelope(&runs, |s| &s.deepest_m, 3);
    assert_eq!(e, vec![(0.0, 100.0, 120.0), (5.0, 105.0, 120.0), (10.0, 110.0, 110.0)]);
}

/// The shipped case: line-turn.json in the forecast tidal current, planned for the forecast
/// alone (line-turn-tidal.json) and robust to its uncertainty's corners (line-turn-robust.json),
/// each planned as `towcable plan` plans it and flown in the same 200 worlds sampled from the
/// declared uncertainty (docs/problems.md).
#[test]
fn the_shipped_robust_plan_holds_its_bands_in_95_percent_of_200_worlds_and_the_nominal_does_not() {
    let fly = |name: &str| {
        let path = format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let (spec, scene) = ProblemSpec::from_file(&path).unwrap();
        let setup = spec.build(&scene).unwrap();
        let outcome = plan_with_rounds(&setup, &mut Quiet).unwrap();
        let plan = &outcome.plan;
        assert!(outcome.verified(&setup), "{name}: {:?} {}", plan.status, plan.violation);
        for s in &plan.scenarios {
            assert!(s.band_violation <= towcable::plan::FEASIBILITY_TOL, "{name}: {} {}", s.name, s.band_violation);
        }
        let dt = plan.duration() / setup.problem.steps as f64 / 4.0;
        let check = CheckRun::of_plan(&setup, plan, dt);
        let lines = towcable::plan::goal_lines(&setup.problem).unwrap();
        let runs = run_ensemble(&setup, &check, &lines, &setup.uncertainty, 1, 200, Shard::WHOLE, &|| true);
        let s = EnsembleSummary::of(&runs);
        eprintln!(
            "{name}: {:.1} s, {} scenario(s); {} of 200 passed ({:?}), {} straight breaks",
            plan.duration(),
            plan.scenarios.len(),
            s.passed,
            s.pass_fraction_95,
            s.straight_breaks
        );
        (plan.duration(), s, outcome.corners.clone())
    };
    let (t_nominal, nominal, none) = fly("line-turn-tidal");
    let (t_robust, robust, corners) = fly("line-turn-robust");
    assert!(none.is_none());
    // "auto": every corner of the uncertainty flown, the binding ones kept, none left breaking.
    let corners = corners.expect("line-turn-robust.json plans against the corners");
    eprintln!("{corners:?}");
    assert_eq!(corners.candidates, 16);
    assert!(!corners.chosen.is_empty() && corners.chosen.len() <= 4, "{corners:?}");
    assert!(corners.unholdable.is_empty() && corners.worst_left <= towcable::plan::FEASIBILITY_TOL, "{corners:?}");
    // The uncertainty is sized to the band's room: every world's straight tows keep it.
    assert_eq!((nominal.straight_breaks, robust.straight_breaks), (0, 0));
    assert!(robust.passed >= 190, "robust: {} of 200", robust.passed);
    assert!(nominal.passed + 20 <= robust.passed, "nominal {} against robust {}", nominal.passed, robust.passed);
    // Robustness costs time, a little.
    assert!(t_robust > t_nominal && t_robust < 1.05 * t_nominal, "{t_robust} against {t_nominal}");
}
