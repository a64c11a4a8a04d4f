//! The studies on a small turn: the properties their tables must have.

mod common;

use towcable::scene::*;
use towcable::shard::Shard;
use towcable::sim;
use towcable::study::accuracy::{run_accuracy, AccuracySettings};
use towcable::study::reduced::{run_reduced, Tolerance};
use towcable::study::{build, sweep};

/// A 400 m tow turning at 1 deg/s for 200 s, on 16 segments at a 1 s step.
fn small_turn() -> Scene {
    let mut s = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
    s.cable.sections[0].length_m = 300.0;
    s.cable.sections[1].length_m = 100.0;
    s.discretisation.segments = Some(16);
    s.discretisation.time_step_s = 1.0;
    s.discretisation.duration_s = 200.0;
    if let LegSpec::Turn(t) = &mut s.tow_point.legs[1] {
        t.rate_deg_s = Some(1.0);
    }
    s
}

fn settings(effects: &[&str]) -> AccuracySettings {
    AccuracySettings {
        segments: vec![8, 16, 32],
        time_steps_s: vec![2.0, 1.0, 0.5],
        effect_sets: effects.iter().map(|e| e.to_string()).collect(),
        ..Default::default()
    }
}

#[test]
fn accuracy_errors_fall_with_refinement_and_the_reference_has_none() {
    let scene = small_turn();
    let report = run_accuracy(&scene, &settings(&["reduced", "all"]), &|_, _, _| {}).unwrap();
    assert_eq!(report.rows.len(), 2 * 3 * 3, "every configuration is a row");
    assert_eq!(report.reference, (32, 0.5, "all".to_string()));
    let reference: Vec<_> = report.rows.iter().filter(|r| r.reference).collect();
    assert_eq!(reference.len(), 1);
    let r = reference[0];
    assert_eq!((r.tail_depth_max_m, r.tow_tension_max_n, r.shape_end_m), (0.0, 0.0, 0.0));
    let err = |set: &str, n: usize, dt: f64| {
        let row = report.rows.iter().find(|r| r.effects == set && r.segments == n && r.time_step_s == dt).unwrap();
        assert_eq!(row.status, "completed");
        row
    };
    // With every effect, refining the grid at the reference's step closes in on the reference.
    let (e8, e16, e32) = (err("all", 8, 0.5), err("all", 16, 0.5), err("all", 32, 0.5));
    assert!(e8.tail_depth_max_m > 2.0 * e16.tail_depth_max_m, "{} {}", e8.tail_depth_max_m, e16.tail_depth_max_m);
    assert!(e16.tail_depth_max_m > e32.tail_depth_max_m);
    assert!(e8.shape_end_m > e16.shape_end_m && e16.shape_end_m > e32.shape_end_m);
    assert!(e8.tow_tension_rms_n > e16.tow_tension_rms_n);
    // And in time at the reference's grid.
    assert!(err("all", 32, 2.0).tail_depth_max_m > err("all", 32, 1.0).tail_depth_max_m);
    // The reduced model keeps an error of its own that refinement does not remove.
    assert!(err("reduced", 32, 0.5).tail_depth_max_m > 10.0 * err("all", 32, 1.0).tail_depth_max_m);
    // The front: no row on it is beaten in both time and error by another.
    for a in report.rows.iter().filter(|r| r.pareto) {
        assert!(!report.rows.iter().any(|b| b.wall_time_s < a.wall_time_s && b.tail_depth_max_m < a.tail_depth_max_m));
    }
    assert!(report.rows.iter().any(|r| r.pareto));
    let csv = report.csv();
    assert_eq!(csv.lines().count(), 1 + report.rows.len());
    assert!(report.markdown().contains("| all | 32 | 0.5 |"));
    assert!(report.svg().starts_with("<svg"));
}

#[test]
fn accuracy_settings_name_their_bad_fields() {
    let scene = small_turn();
    let mut s = settings(&["reduced", "bending+twist"]);
    let e = run_accuracy(&scene, &s, &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("effect_sets") && e.contains("twist"), "{e}");
    s = settings(&["reduced"]);
    s.time_steps_s = vec![1.0, -0.5];
    let e = run_accuracy(&scene, &s, &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("time_steps_s"), "{e}");
    s = settings(&["torsion"]);
    let e = run_accuracy(&scene, &s, &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("torsion") && e.contains("bending"), "{e}");
}

/// The largest node depth difference between two plain runs of the scene.
fn depth_difference(scene: &Scene, a: &[towcable::model::Effect], b: &[towcable::model::Effect]) -> f64 {
    let mut hist = Vec::new();
    for effects in [a, b] {
        let mut h = towcable::study::NodeHistory::default();
        let setup = build(scene, effects, Default::default()).unwrap();
        let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut [&mut h]);
        assert_eq!(r.status, sim::Status::Completed);
        hist.push(h);
    }
    hist[0]
        .depth
        .iter()
        .zip(&hist[1].depth)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn the_reduced_study_is_the_plain_runs_and_its_verdict_follows_the_tolerance() {
    let scene = small_turn();
    let report = run_reduced(&scene, Tolerance::default()).unwrap();
    let all = towcable::model::Effect::OPTIONAL;
    // Exactly the difference between a plain reduced run and a plain complete run.
    let plain = depth_difference(&scene, &[], &all);
    assert_eq!(report.reduced_vs_full.depth.value, plain);
    assert!(plain > 0.0, "the effects change something");
    assert_eq!(report.effects.len(), 5);
    let ext = report.effects.iter().find(|c| c.label == "+extension vs reduced").unwrap();
    assert_eq!(ext.depth.value, depth_difference(&scene, &[towcable::model::Effect::Extension], &[]));
    // Loose enough: good enough, nothing matters. Tight: not good enough, and the effect with
    // the largest depth change alone is among those that matter.
    assert!(report.reduced_good_enough && report.effects_that_matter.is_empty(), "{report:?}");
    let tight = run_reduced(&scene, Tolerance { depth_m: 1e-3, tension_pct: 100.0 }).unwrap();
    assert!(!tight.reduced_good_enough);
    let biggest = tight.effects.iter().max_by(|a, b| a.depth.value.total_cmp(&b.depth.value)).unwrap();
    assert!(
        tight.effects_that_matter.contains(&biggest.label.replace(" vs reduced", "")),
        "{:?}",
        tight.effects_that_matter
    );
    let d = report.reduced_vs_full.depth;
    assert!(d.node <= 16 && d.time_s <= 200.0);
    assert!(Tolerance { depth_m: 0.0, tension_pct: 2.0 }.validate().is_err());
}

#[test]
fn sweep_shards_merge_into_the_whole_sweep() {
    let scene = small_turn();
    let tol = Tolerance::default();
    let (speeds, rates) = ([2.0, 3.0], [0.5, 1.0, 2.0]);
    let whole = sweep::run_sweep(&scene, &speeds, &rates, tol, Shard::WHOLE, &|_, _| {}).unwrap();
    assert_eq!(whole.len(), 6);
    let scratch = common::Scratch::new("sweep");
    let dir = scratch.path().to_path_buf();
    let shard = |i: usize| Shard { index: i, count: 4 };
    // Each shard into a directory of its own, as the tasks of a job array write.
    let shard_dir = |i: usize| dir.join(format!("shard-{i}"));
    for i in 1..=4 {
        let part = sweep::run_sweep(&scene, &speeds, &rates, tol, shard(i), &|_, _| {}).unwrap();
        std::fs::create_dir_all(shard_dir(i)).unwrap();
        std::fs::write(shard_dir(i).join(sweep::shard_file(shard(i))), sweep::csv(&part)).unwrap();
    }
    let dirs: Vec<_> = (1..=4).map(shard_dir).collect();
    let merged = sweep::merge(&dirs).unwrap();
    assert_eq!(merged.len(), whole.len());
    for (a, b) in merged.iter().zip(&whole) {
        assert_eq!(
            (a.index, a.speed_m_s, a.turn_rate_deg_s, a.exceeds),
            (b.index, b.speed_m_s, b.turn_rate_deg_s, b.exceeds)
        );
        assert!((a.depth_m - b.depth_m).abs() <= 1e-6 * b.depth_m.abs().max(1e-12), "{} {}", a.depth_m, b.depth_m);
    }
    // A sharper turn moves the reduced model further from the complete one.
    let at = |v: f64, r: f64| whole.iter().find(|p| p.speed_m_s == v && p.turn_rate_deg_s == r).unwrap().depth_m;
    assert!(at(2.0, 2.0) > at(2.0, 0.5), "{} {}", at(2.0, 2.0), at(2.0, 0.5));
    // The layout before a directory per shard, every shard's file in one directory, still merges.
    let one = dir.join("one");
    std::fs::create_dir_all(&one).unwrap();
    for i in 1..=4 {
        std::fs::copy(shard_dir(i).join(sweep::shard_file(shard(i))), one.join(sweep::shard_file(shard(i)))).unwrap();
    }
    assert_eq!(sweep::merge(std::slice::from_ref(&one)).unwrap().len(), whole.len());
    // A shard renamed into another's place, and a shard of another grid, are refused.
    let one = vec![one];
    let file = |i: usize| one[0].join(sweep::shard_file(shard(i)));
    let shard2 = std::fs::read_to_string(file(2)).unwrap();
    let shard3 = std::fs::read_to_string(file(3)).unwrap();
    std::fs::write(file(3), &shard2).unwrap();
    let err = sweep::merge(&one).unwrap_err().to_string();
    assert!(err.contains("renamed or misplaced"), "{err}");
    let other = sweep::run_sweep(&scene, &speeds, &[0.5, 1.0, 3.0], tol, shard(3), &|_, _| {}).unwrap();
    std::fs::write(file(3), sweep::csv(&other)).unwrap();
    let err = sweep::merge(&one).unwrap_err().to_string();
    assert!(err.contains("different grids"), "{err}");
    std::fs::write(file(3), &shard3).unwrap();
    assert!(sweep::merge(&one).is_ok());
    // A shard file of the days the sweep counted from 0 is refused, naming the new form.
    std::fs::write(one[0].join("sweep-0-of-4.csv"), &shard2).unwrap();
    let err = sweep::merge(&one).unwrap_err().to_string();
    assert!(err.contains("count from 1") && err.contains("--shard 1/4"), "{err}");
    std::fs::remove_file(one[0].join("sweep-0-of-4.csv")).unwrap();
    std::fs::remove_file(file(4)).unwrap();
    assert!(sweep::merge(&one).unwrap_err().to_string().contains("missing shards [4]"));
    assert!(sweep::svg(&whole, 1.0).starts_with("<svg"));
}

#[test]
fn adaptive_rows_stay_on_the_studys_grids() {
    // The scene's own 16 segments are left out of the study: its adaptive rows run on the
    // study's finest grid, not on the scene's.
    let scene = small_turn();
    assert_eq!(scene.discretisation.segments, Some(16));
    let s = AccuracySettings {
        segments: vec![8, 12],
        time_steps_s: vec![1.0],
        effect_sets: vec!["reduced".into()],
        position_tols_m: vec![0.1],
        ..Default::default()
    };
    let report = run_accuracy(&scene, &s, &|_, _, _| {}).unwrap();
    let adaptive: Vec<_> = report.rows.iter().filter(|r| r.position_tol_m.is_some()).collect();
    assert_eq!(adaptive.len(), 1);
    assert_eq!(adaptive[0].segments, 12);
    assert!(report.rows.iter().all(|r| [8, 12].contains(&r.segments)), "every row on the study's grids");
    assert_eq!(adaptive[0].grid_label(), "12, adaptive to 0.1 m");
    let fixed = report.rows.iter().find(|r| r.position_tol_m.is_none()).unwrap();
    assert_eq!(fixed.grid_label(), format!("{}x1 s", fixed.segments));
}

#[test]
fn the_accuracy_study_has_adaptive_rows_beside_the_fixed_steps() {
    let scene = small_turn();
    let mut s = settings(&["reduced"]);
    s.position_tols_m = vec![0.1, 0.01];
    let report = run_accuracy(&scene, &s, &|_, _, _| {}).unwrap();
    let adaptive: Vec<_> = report.rows.iter().filter(|r| r.position_tol_m.is_some()).collect();
    assert_eq!(adaptive.len(), 2, "one row per tolerance and effect set");
    // The fixed grid, the adaptive rows and the reference (every effect, outside the grid).
    assert_eq!(report.rows.len(), 3 * 3 + 2 + 1);
    for r in &adaptive {
        assert_eq!(r.status, "completed");
        assert_eq!(r.segments, scene.discretisation.segments.unwrap());
        assert!(r.steps > 0 && r.tail_depth_max_m.is_finite());
    }
    // The tighter tolerance takes more steps.
    assert!(adaptive[1].steps > adaptive[0].steps, "{} {}", adaptive[0].steps, adaptive[1].steps);
    assert!(report.csv().lines().next().unwrap().ends_with("position_tol_m,steps"));
    assert!(report.markdown().contains("adaptive to 0.01 m"));
    let mut bad = s.clone();
    bad.position_tols_m = vec![-1.0];
    let err = run_accuracy(&scene, &bad, &|_, _, _| {}).unwrap_err().to_string();
    assert!(err.contains("position_tols_m"), "{err}");
}

/// The studies fly the scene's winch: their runs are the plain runs of the scene with its drum
/// paying out, and the accuracy grid runs through on it.
#[test]
fn the_studies_fly_the_winch() {
    let mut scene = small_turn();
    scene.tow_point.winch = Some(WinchSpec {
        scope_m: [250.0, 400.0],
        legs: vec![
            WinchLegSpec::Hold(HoldSpec { duration_s: 20.0 }),
            WinchLegSpec::Pay(PaySpec { to_m: 350.0, rate_m_s: 1.0, accel_m_s2: 0.1 }),
        ],
        series: None,
    });
    let setup = build(&scene, &[], Default::default()).unwrap();
    let reel = setup.motion.reel(200.0).expect("the study's run has the winch");
    assert!((reel.scope - 350.0).abs() < 1e-9 && reel.rate == 0.0);
    let report = run_reduced(&scene, Tolerance::default()).unwrap();
    let all = towcable::model::Effect::OPTIONAL;
    assert_eq!(report.reduced_vs_full.depth.value, depth_difference(&scene, &[], &all));
    let mut held = scene.clone();
    held.tow_point.winch = None;
    let paid = run_reduced(&held, Tolerance::default()).unwrap();
    assert_ne!(paid.reduced_vs_full.depth.value, report.reduced_vs_full.depth.value);
    let acc = run_accuracy(&scene, &settings(&["reduced"]), &|_, _, _| {}).unwrap();
    assert!(
        acc.rows.iter().all(|r| r.status.starts_with("completed")),
        "{:?}",
        acc.rows.iter().map(|r| &r.status).collect::<Vec<_>>()
    );
}
