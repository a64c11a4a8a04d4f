//! The JSON Schemas: generated from the Rust types, shipped in docs/schema/, and what an editor
//! checks a file against: the shipped files validate, a misspelt field does not.

use std::path::Path;

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_shipped_schemas_are_the_generated_ones() {
    for (name, generated) in [
        ("scene", towcable::scene::scene_schema()),
        ("problem", towcable::scene::problem_schema()),
        ("survey", towcable::scene::survey_schema()),
    ] {
        let shipped = read(&root().join(format!("docs/schema/{name}.schema.json")));
        assert!(
            shipped == generated,
            "docs/schema/{name}.schema.json is out of date: `cargo run --release -- schema {name} > docs/schema/{name}.schema.json`"
        );
        assert_eq!(generated["$schema"], "https://json-schema.org/draft/2020-12/schema");
    }
}

#[test]
fn shipped_files_validate_and_a_misspelt_field_does_not() {
    let scene = jsonschema::validator_for(&towcable::scene::scene_schema()).unwrap();
    let problem = jsonschema::validator_for(&towcable::scene::problem_schema()).unwrap();
    let survey = jsonschema::validator_for(&towcable::scene::survey_schema()).unwrap();
    let mut checked = 0;
    for entry in std::fs::read_dir(root().join("problems")).unwrap() {
        let path = entry.unwrap().path();
        // problems/logs/ holds navigation logs, not JSON.
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let v = read(&path);
        let (validator, kind) = if v.get("lines").is_some() {
            (&survey, "survey")
        } else if v.get("goal").is_some() {
            (&problem, "problem")
        } else {
            (&scene, "scene")
        };
        let errors: Vec<String> = validator.iter_errors(&v).map(|e| format!("{} at {}", e, e.instance_path)).collect();
        assert!(errors.is_empty(), "{} against the {kind} schema: {errors:?}", path.display());
        assert!(
            v["$schema"].as_str().is_some_and(|s| s.ends_with(&format!("docs/schema/{kind}.schema.json"))),
            "{} points its editor at the {kind} schema",
            path.display()
        );
        // A misspelt field is an error to the editor, as it is to towcable.
        let mut bad = v.clone();
        bad["discretisaton"] = serde_json::json!({});
        assert!(!validator.is_valid(&bad), "{}: a misspelt field validates", path.display());
        checked += 1;
    }
    assert!(checked >= 14);
    // Units and meanings show on hover: the descriptions are the documented ones.
    let s = towcable::scene::scene_schema();
    let d = s["$defs"]["SectionSpec"]["properties"]["diameter_m"]["description"].as_str().unwrap().to_string();
    assert!(d.contains('m') && d.len() > 5, "{d}");
}
