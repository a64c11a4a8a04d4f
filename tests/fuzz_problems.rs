//! Property-based: random changes to a valid problem file (its inline scene, goal, limits,
//! bands, planning, verification and uncertainty; values of every kind at any leaf, fields
//! removed, unknown fields added) never panic; every refusal names its full path in the file;
//! every problem that builds is planned (on a small grid, a few iterations: bounded in
//! iterations and steps, never by a clock) and its files hold no NaN.

mod common;

use common::mutate::{any_value, mutate, names_a_real_place};
use common::Scratch;
use proptest::prelude::*;
use towcable::plan::{plan_with_rounds, Quiet};
use towcable::scene::ProblemSpec;
use towcable::SceneError;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// line-turn.json with its scene inline, on a small grid, with an uncertainty and an origin.
fn reference() -> serde_json::Value {
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(format!("{ROOT}/problems/{f}")).unwrap()).unwrap()
    };
    let mut p = read("line-turn.json");
    let mut scene = read("steady-tow.json");
    scene.as_object_mut().unwrap().remove("$schema");
    scene["cable"]["sections"][0]["length_m"] = 400.0.into();
    scene["cable"]["sections"][1]["length_m"] = 100.0.into();
    p.as_object_mut().unwrap().remove("$schema");
    p["scene"] = scene;
    p["goal"]["offset_m"] = 800.0.into();
    p["planning"] = serde_json::json!({"segments": 6, "steps": 10, "starts": 1});
    p["verification"] = serde_json::json!({"segments": 12, "rounds": 1, "margin_m": 1.0});
    p["scp"] = serde_json::json!({"max_iterations": 3});
    p["uncertainty"] = read("line-turn-robust.json")["uncertainty"].clone();
    p
}

/// What is planned of a problem that builds: at most this small, so every case takes a
/// fraction of a second.
fn small(spec: &mut ProblemSpec) {
    spec.planning.segments = spec.planning.segments.min(8);
    spec.planning.steps = spec.planning.steps.min(12);
    spec.planning.starts = Some(1);
    spec.planning.effects = None;
    spec.planning.scenarios = Default::default();
    spec.verification.segments = Some(spec.verification.segments.unwrap_or(12).min(16));
    spec.verification.time_step_s = None;
    spec.verification.effects = None;
    spec.verification.rounds = 1;
    spec.scp.max_iterations = Some(spec.scp.max_iterations.unwrap_or(3).min(3));
}

/// A JSON array of numbers with a null in it: serde_json writes a NaN or an infinity as null.
fn null_among_numbers(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Array(a) => {
            (a.iter().any(|x| x.is_null()) && a.iter().any(|x| x.is_number())) || a.iter().any(null_among_numbers)
        }
        serde_json::Value::Object(m) => m.values().any(null_among_numbers),
        _ => false,
    }
}

/// Every number a file holds is finite: no `NaN` or `inf` token in any text written, no null
/// among a JSON file's numbers.
fn no_nan(dir: &std::path::Path) -> Result<(), String> {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let (path, text) = (entry.path(), std::fs::read_to_string(entry.path()).unwrap());
        let split = |c: char| !(c.is_alphanumeric() || c == '.' || c == '-' || c == '+');
        if let Some(t) = text.split(split).find(|t| matches!(*t, "NaN" | "inf" | "-inf" | "+inf")) {
            return Err(format!("{} holds {t}", path.display()));
        }
        if path.extension().is_some_and(|e| e == "json" || e == "geojson") {
            let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            if null_among_numbers(&v) {
                return Err(format!("{} holds a null among numbers (a NaN)", path.display()));
            }
        }
    }
    Ok(())
}

#[test]
fn the_reference_plans_and_writes_clean_files() {
    let text = reference().to_string();
    let (mut spec, scene) = ProblemSpec::from_json(&text, std::path::Path::new(ROOT)).unwrap();
    small(&mut spec);
    let setup = spec.build(&scene).unwrap();
    let outcome = plan_with_rounds(&setup, &mut Quiet).unwrap();
    let dir = Scratch::new("fuzz-problem-reference");
    towcable::output::write_plan(&dir, &outcome, &setup, &spec, &scene, 0.0).unwrap();
    for f in towcable::output::PLAN_FILES.iter().chain(&towcable::output::ORIGIN_FILES) {
        assert!(dir.join(f).exists(), "{f} written");
    }
    no_nan(&dir).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_problems_are_refused_by_name_or_plan_clean(
        picks in prop::collection::vec((any::<prop::sample::Index>(), any_value(), 0u8..3), 1..4),
    ) {
        let mut v = reference();
        mutate(&mut v, &picks);
        let text = v.to_string();
        let built = ProblemSpec::from_json(&text, std::path::Path::new(ROOT))
            .and_then(|(spec, scene)| spec.build(&scene).map(|_| (spec, scene)));
        match built {
            Err(SceneError::Schema { path, message }) | Err(SceneError::Invalid { path, reason: message }) => {
                prop_assert!(names_a_real_place(&v, &path), "`{path}` is not in the document: {message}");
                prop_assert!(!message.is_empty());
            }
            Err(other) => prop_assert!(false, "valid JSON refused as {other}"),
            Ok((mut spec, scene)) => {
                small(&mut spec);
                let setup = spec.build(&scene).expect("a smaller grid of a problem that builds builds");
                if let Ok(outcome) = plan_with_rounds(&setup, &mut Quiet) {
                    let dir = Scratch::new("fuzz-problem");
                    towcable::output::write_plan(&dir, &outcome, &setup, &spec, &scene, 0.0).unwrap();
                    if let Err(e) = no_nan(&dir) {
                        prop_assert!(false, "{e}");
                    }
                }
            }
        }
    }
}
