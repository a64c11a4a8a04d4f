//! The error and step figures of adaptive against fixed steps in docs/performance.md: each run
//! against a run of the same grid with a far finer fixed step, as the largest distance of any
//! node at the output times both saved; and error x steps^2, the figure of merit of a second
//! order scheme (constant for constant steps).
//!
//! `cargo run --release --example adaptive_figures` (about 25 s on two cores).

use towcable::plan::{plan_with_rounds, Quiet};
use towcable::scene::ProblemSpec;
use towcable::scene::{AdaptiveSpec, Overrides, Setup, Stepping};
use towcable::study::run;
use towcable::Scene;

fn root(p: &str) -> String {
    format!("{}/{p}", env!("CARGO_MANIFEST_DIR"))
}

/// The scene built with a fixed step `dt`, or adaptive steps from it.
fn with_steps(scene: &Scene, dt: f64, adaptive: Option<AdaptiveSpec>) -> Setup {
    let stepping = adaptive.map_or(Stepping::Fixed, Stepping::Adaptive);
    scene.build_with(&Overrides { time_step_s: Some(dt), stepping, ..Default::default() }).expect("a valid scene")
}

/// Runs each case against the reference and prints its steps, error and error x steps^2.
fn table(title: &str, reference: &Setup, cases: &[(String, Setup)]) -> Result<(), Box<dyn std::error::Error>> {
    let r = run(reference, None);
    println!("\n{title} (reference: {} fixed steps)\n", r.steps);
    println!("| case | steps | true error (m) | error x steps^2 |");
    println!("|---|---|---|---|");
    for (name, setup) in cases {
        let x = run(setup, None);
        let e = x.position_gap(&r);
        let status = if x.failure.is_some() { " (failed)" } else { "" };
        println!("| {name}{status} | {} | {e:.4} | {:.0} |", x.steps, e * (x.steps as f64).powi(2));
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The u-turn on 50 segments, outputs every 30 s.
    let u = Scene::from_file(root("problems/u-turn-adaptive.json"))?;
    let mut cases: Vec<(String, Setup)> =
        [3.0, 10.0 / 3.0, 3.75, 5.0].iter().map(|&dt| (format!("fixed {dt:.3} s"), with_steps(&u, dt, None))).collect();
    for tol in [0.1, 0.05, 0.01, 0.001] {
        cases.push((format!("adaptive to {tol} m"), with_steps(&u, 1.0, Some(AdaptiveSpec::positions(tol)))));
    }
    table("u-turn, 50 segments", &with_steps(&u, 0.05, None), &cases)?;

    // The largest fixed step within 0.05 m, which lands on outputs every four steps.
    let dt = 900.0 / 284.0;
    let mut u4 = u.clone();
    u4.discretisation.output_interval_s = Some(4.0 * dt);
    table(
        "u-turn, 50 segments, outputs every 4 steps",
        &with_steps(&u4, dt / 64.0, None),
        &[(format!("fixed {dt:.3} s"), with_steps(&u4, dt, None))],
    )?;

    // The line turn's check scene: the planned maneuver replayed at fixed and adaptive steps.
    let (spec, lt_scene) = ProblemSpec::from_file(root("problems/line-turn.json"))?;
    let outcome = plan_with_rounds(&spec.build(&lt_scene)?, &mut Quiet)?;
    let dt0 = outcome.check.time_step_s;
    let mut lt = spec.replay_scene(&lt_scene, &outcome.plan, dt0);
    lt.discretisation.output_interval_s = lt.discretisation.output_interval_s.map(|o| o / 4.0);
    let mut cases: Vec<(String, Setup)> =
        [1.0, 2.0, 4.0].iter().map(|k| (format!("fixed {:.3} s", dt0 / k), with_steps(&lt, dt0 / k, None))).collect();
    for tol in [0.1, 0.07, 0.05, 0.03, 0.01] {
        cases.push((format!("adaptive to {tol} m"), with_steps(&lt, dt0 / 8.0, Some(AdaptiveSpec::positions(tol)))));
    }
    table("line turn's check scene", &with_steps(&lt, dt0 / 64.0, None), &cases)?;

    // The complete crash stop.
    let sf = Scene::from_file(root("problems/stop-full.json"))?;
    let mut cases: Vec<(String, Setup)> =
        [0.5, 1.0, 2.0].iter().map(|&dt| (format!("fixed {dt} s"), with_steps(&sf, dt, None))).collect();
    let tol = AdaptiveSpec { tension_tol_n: Some(100.0), ..AdaptiveSpec::positions(0.05) };
    cases.push(("adaptive to 0.05 m and 100 N".into(), with_steps(&sf, 0.5, Some(tol))));
    table("stop-full", &with_steps(&sf, 0.05, None), &cases)?;

    // The crash stop with every effect.
    let mut all = Scene::from_file(root("problems/stop.json"))?;
    all.effects = ["added_mass", "extension", "bending", "torsion", "rotary_inertia"]
        .iter()
        .map(|e| towcable::model::Effect::from_name(e).expect("a known effect"))
        .collect();
    all.discretisation.segments = Some(100);
    let cases = [("adaptive to 0.01 m".to_string(), with_steps(&all, 0.5, Some(AdaptiveSpec::positions(0.01))))];
    table("stop.json with every effect, 100 segments", &with_steps(&all, 0.05, None), &cases)?;
    Ok(())
}
