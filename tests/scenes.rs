//! Bad scene files: each kind gives its named error with the JSON path, and none panics.

mod common;

use towcable::{Scene, SceneError};

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn build(v: &serde_json::Value) -> Result<towcable::Setup, SceneError> {
    Scene::from_json(&v.to_string())?.build()
}

/// A refusal at `path` mentioning `words`, whether by the parser (a typed field) or validation.
fn expect_named(v: serde_json::Value, path: &str, words: &str) {
    match build(&v) {
        Err(SceneError::Invalid { path: p, reason: m }) | Err(SceneError::Schema { path: p, message: m }) => {
            assert_eq!(p, path, "message: {m}");
            assert!(m.contains(words), "`{m}` should mention `{words}`");
        }
        other => panic!("expected a refusal at {path}, got {other:?}"),
    }
}

fn expect_invalid(v: serde_json::Value, path: &str, words: &str) {
    match build(&v) {
        Err(SceneError::Invalid { path: p, reason }) => {
            assert_eq!(p, path, "reason: {reason}");
            assert!(reason.contains(words), "`{reason}` should mention `{words}`");
        }
        other => panic!("expected Invalid at {path}, got {other:?}"),
    }
}

#[test]
fn shipped_problems_build() {
    for name in ["steady-tow", "u-turn", "speed-change", "stop", "critical-angle"] {
        let path = format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        scene.build().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn negative_length_names_the_section_field() {
    let mut v = reference();
    v["cable"]["sections"][1]["length_m"] = (-5.0).into();
    expect_invalid(v, "cable.sections[1].length_m", "greater than zero");
}

#[test]
fn non_positive_ea_is_rejected() {
    let mut v = reference();
    v["cable"]["sections"][0]["ea_n"] = 0.0.into();
    expect_invalid(v, "cable.sections[0].ea_n", "greater than zero");
}

#[test]
fn empty_cable_is_rejected() {
    let mut v = reference();
    v["cable"]["sections"] = serde_json::json!([]);
    expect_invalid(v, "cable.sections", "at least one section");
}

#[test]
fn a_turn_needs_a_rate_or_radius() {
    let mut v = reference();
    v["tow_point"]["legs"][1] = serde_json::json!({"turn": {"by_deg": 90}});
    expect_invalid(v, "tow_point.legs[1].turn", "rate_deg_s");
}

#[test]
fn a_turn_with_zero_rate_is_rejected() {
    let mut v = reference();
    v["tow_point"]["legs"][1]["turn"]["rate_deg_s"] = 0.0.into();
    expect_invalid(v, "tow_point.legs[1].turn.rate_deg_s", "greater than zero");
}

#[test]
fn unknown_direction_is_rejected() {
    let mut v = reference();
    v["tow_point"]["legs"][1]["turn"]["direction"] = "left".into();
    expect_named(v, "tow_point.legs[1].turn.direction", "starboard");
}

#[test]
fn negative_time_step_and_bad_damping_are_rejected() {
    let mut v = reference();
    v["discretisation"]["time_step_s"] = (-1.0).into();
    expect_invalid(v, "discretisation.time_step_s", "greater than zero");
    let mut v = reference();
    v["discretisation"]["rho_infinity"] = 1.5.into();
    expect_invalid(v, "discretisation.rho_infinity", "[0, 1]");
}

#[test]
fn grid_needs_exactly_one_size() {
    let mut v = reference();
    v["discretisation"]["nodes"] = 50.into();
    expect_invalid(v, "discretisation", "only one");
    let mut v = reference();
    v["discretisation"]["segments"] = 1.into();
    expect_invalid(v, "discretisation.segments", "at least 2");
}

#[test]
fn current_depths_must_increase() {
    let mut v = reference();
    v["water"]["current"] =
        serde_json::json!([{"depth_m": 10, "velocity_m_s": [0, 0]}, {"depth_m": 5, "velocity_m_s": [1, 0]}]);
    expect_invalid(v, "water.current[1].depth_m", "increase");
}

#[test]
fn unknown_and_future_effects_are_named() {
    let mut v = reference();
    v["effects"] = serde_json::json!(["added_mass", "magic"]);
    expect_named(v, "effects[1]", "unknown effect");
    let mut v = reference();
    v["effects"] = serde_json::json!(["shear"]);
    expect_named(v, "effects[0]", "come with `bending`");
    let mut v = reference();
    v["effects"] = serde_json::json!(["torsion"]);
    expect_invalid(v, "effects[0]", "need `bending`");
    let mut v = reference();
    v["effects"] = serde_json::json!(["bending"]);
    v["cable"]["sections"][1]["ei_n_m2"] = 0.0.into();
    expect_invalid(v, "cable.sections[1].ei_n_m2", "bending stiffness");
}

#[test]
fn series_must_cover_the_run_and_increase() {
    let mut v = reference();
    v["tow_point"] = serde_json::json!({"series": [{"t_s": 0, "x_m": 0, "y_m": 0}, {"t_s": 0, "x_m": 0, "y_m": 3}]});
    expect_invalid(v, "tow_point.series[1].t_s", "increase");
    let mut v = reference();
    v["tow_point"] = serde_json::json!({"series": [{"t_s": 0, "x_m": 0, "y_m": 0}, {"t_s": 10, "x_m": 0, "y_m": 30}]});
    expect_invalid(v, "tow_point.series", "before duration_s");
}

#[test]
fn unknown_field_is_a_schema_error_with_its_path() {
    let mut v = reference();
    v["cable"]["sections"][0]["colour"] = "red".into();
    match build(&v) {
        Err(SceneError::Schema { path, message }) => {
            assert_eq!(path, "cable.sections[0].colour");
            assert!(message.contains("colour"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn wrong_type_is_a_schema_error_with_its_path() {
    let mut v = reference();
    v["cable"]["sections"][0]["diameter_m"] = "thin".into();
    match build(&v) {
        Err(SceneError::Schema { path, .. }) => assert_eq!(path, "cable.sections[0].diameter_m"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_field_is_a_schema_error() {
    let mut v = reference();
    v["cable"]["sections"][0].as_object_mut().unwrap().remove("cn");
    match build(&v) {
        Err(SceneError::Schema { message, .. }) => assert!(message.contains("cn"), "{message}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_json_is_a_syntax_error_with_line() {
    match Scene::from_json("{\n \"cable\": {,}\n}") {
        Err(SceneError::Syntax { line, .. }) => assert_eq!(line, 2),
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_file_is_an_io_error() {
    assert!(matches!(Scene::from_file("/nonexistent/scene.json"), Err(SceneError::Io { .. })));
}

#[test]
fn no_mutation_of_a_valid_scene_panics() {
    // Replace each numeric leaf by awkward values; every outcome must be Ok or a named error.
    fn leaves(v: &serde_json::Value, path: Vec<serde_json::Value>, out: &mut Vec<Vec<serde_json::Value>>) {
        match v {
            serde_json::Value::Object(m) => {
                m.iter().for_each(|(k, x)| leaves(x, [path.clone(), vec![k.clone().into()]].concat(), out))
            }
            serde_json::Value::Array(a) => {
                a.iter().enumerate().for_each(|(i, x)| leaves(x, [path.clone(), vec![i.into()]].concat(), out))
            }
            serde_json::Value::Number(_) => out.push(path),
            _ => {}
        }
    }
    let base = reference();
    let mut paths = Vec::new();
    leaves(&base, vec![], &mut paths);
    assert!(paths.len() > 20);
    for p in &paths {
        for bad in [
            serde_json::json!(-1.0),
            serde_json::json!(0),
            serde_json::json!(1e308),
            serde_json::json!("x"),
            serde_json::json!(null),
        ] {
            let mut v = base.clone();
            let mut node = &mut v;
            for k in p {
                node = match k {
                    serde_json::Value::String(s) => &mut node[s.as_str()],
                    serde_json::Value::Number(i) => &mut node[i.as_u64().unwrap() as usize],
                    _ => unreachable!(),
                };
            }
            *node = bad.clone();
            // Ok, or an error that names a field (the mutated one, or the one it made
            // inconsistent) with a reason: never a syntax or read error for valid JSON.
            let leaf: Vec<String> = p.iter().map(|k| k.to_string().trim_matches('"').to_string()).collect();
            match build(&v) {
                Ok(_) => {}
                Err(SceneError::Schema { path, message }) => {
                    assert!(
                        !path.is_empty() && path != "." && !message.is_empty(),
                        "{leaf:?} = {bad}: `{path}` {message}"
                    );
                    let last = leaf.last().unwrap();
                    assert!(path.contains(last.as_str()), "{leaf:?} = {bad}: the schema error names `{path}`");
                }
                Err(SceneError::Invalid { path, reason }) => {
                    assert!(!path.is_empty() && !reason.is_empty(), "{leaf:?} = {bad}: `{path}` {reason}");
                }
                Err(other) => panic!("{leaf:?} = {bad}: {other}"),
            }
        }
    }
}

#[test]
fn settings_that_do_nothing_or_contradict_are_named() {
    // A twist measure without torsion, a clamped pitch past the vertical, an effect listed twice.
    let mut v = reference();
    v["twist_measure"] = "report".into();
    expect_invalid(v, "twist_measure", "torsion");
    let mut v = reference();
    v["effects"] = serde_json::json!(["bending"]);
    v["tow_point"]["end"] = serde_json::json!({"clamped": {"pitch_deg": 95.0}});
    expect_invalid(v, "tow_point.end.clamped.pitch_deg", "90");
    let mut v = reference();
    v["effects"] = serde_json::json!(["extension", "added_mass", "extension"]);
    expect_invalid(v, "effects[2]", "twice");
    // A missing top-level field names the document, not `.`.
    match Scene::from_json("{}") {
        Err(SceneError::Schema { path, .. }) => assert_eq!(path, "(the document)"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn objects_are_not_taken_as_positional_arrays() {
    // serde's structs would take `[density, gravity]`: the density would silently be 1.
    let mut v = reference();
    v["water"] = serde_json::json!([1, 9.81]);
    match build(&v) {
        Err(SceneError::Schema { path, message }) => {
            assert_eq!(path, "water");
            assert!(message.contains("named fields"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // Arrays that are arrays stay so.
    assert!(build(&reference()).is_ok());
}

#[test]
fn an_error_inside_an_inline_scene_keeps_its_path() {
    let mut p: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json")).unwrap(),
    )
    .unwrap();
    let mut scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json")).unwrap(),
    )
    .unwrap();
    scene["cable"]["sections"][0]["diameter_m"] = "x".into();
    p["scene"] = scene;
    let dir = common::Scratch::new("inline");
    let path = dir.join("inline.json");
    std::fs::write(&path, p.to_string()).unwrap();
    match towcable::scene::ProblemSpec::from_file(&path) {
        Err(SceneError::Schema { path, .. }) => assert_eq!(path, "scene.cable.sections[0].diameter_m"),
        other => panic!("{other:?}"),
    }
}

/// A change to a scene document.
type Mutation = Box<dyn Fn(&mut serde_json::Value)>;

/// Valid JSON of the wrong shape is a field error with its path, never "not valid JSON".
#[test]
fn valid_json_of_the_wrong_shape_names_the_field() {
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|v| v["tail"] = serde_json::Value::Null), "tail"),
        (Box::new(|v| v["tail"] = 1.into()), "tail"),
        (Box::new(|v| v["tail"] = serde_json::json!([])), "tail"),
        (Box::new(|v| v["tail"] = serde_json::json!({})), "tail"),
        (
            Box::new(|v| {
                v["tow_point"]["legs"] = serde_json::json!([{"hold": {"duration_s": 5}, "turn": {"by_deg": 90}}])
            }),
            "tow_point.legs[0]",
        ),
        (Box::new(|v| v["tow_point"]["legs"] = serde_json::json!([null])), "tow_point.legs[0]"),
        (
            Box::new(|v| v["water"]["current"] = serde_json::json!([{"depth_m": 0, "velocity_m_s": [0, 0, 0]}])),
            "water.current[0].velocity_m_s",
        ),
    ];
    for (mutate, field) in cases {
        let mut v = reference();
        mutate(&mut v);
        match build(&v) {
            Err(SceneError::Schema { path, message }) => {
                assert_eq!(path, field, "{message}");
                assert!(!message.contains("line"), "{message}");
            }
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn a_grid_too_large_is_named_by_the_field_it_came_from() {
    let mut v = reference();
    v["discretisation"]["segments"] = serde_json::Value::Null;
    v["discretisation"]["nodes"] = 300_001.into();
    expect_invalid(v, "discretisation.nodes", "200000");
    let mut v = reference();
    v["discretisation"]["segments"] = serde_json::Value::Null;
    v["discretisation"]["segment_length_m"] = 1e-6.into();
    expect_invalid(v, "discretisation.segment_length_m", "200000");
}

#[test]
fn adaptive_steps_name_their_bad_fields() {
    let with = |a: serde_json::Value| {
        let mut v = reference();
        v["discretisation"]["adaptive"] = a;
        v
    };
    expect_named(with(serde_json::json!([0.05])), "discretisation.adaptive", "sequence");
    expect_named(with(serde_json::json!({})), "discretisation.adaptive", "position_tol_m");
    expect_invalid(
        with(serde_json::json!({ "position_tol_m": -1 })),
        "discretisation.adaptive.position_tol_m",
        "greater than zero",
    );
    expect_invalid(
        with(serde_json::json!({ "position_tol_m": 0.1, "tension_tol_n": 0 })),
        "discretisation.adaptive.tension_tol_n",
        "greater than zero",
    );
    expect_invalid(
        with(serde_json::json!({ "position_tol_m": 0.1, "min_step_s": 5, "max_step_s": 1 })),
        "discretisation.adaptive.max_step_s",
        "at least min_step_s",
    );
    expect_invalid(
        with(serde_json::json!({ "position_tol_m": 0.1, "min_step_s": 1e-9 })),
        "discretisation.adaptive.min_step_s",
        "steps over duration_s",
    );
    assert!(build(&with(serde_json::json!({ "position_tol_m": 0.1 }))).unwrap().settings.adaptive.is_some());
}
