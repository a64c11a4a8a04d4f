//! Property-based: random changes to a valid scene (values of every kind at any leaf, fields
//! removed, unknown fields added) never panic; every refusal names a field of the scene format;
//! every scene that builds runs (on a small grid, briefly) without writing a NaN.

mod common;

use common::mutate::{any_value, mutate, names_a_real_place};
use proptest::prelude::*;
use towcable::{Scene, SceneError};

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_are_refused_by_name_or_run_clean(
        picks in prop::collection::vec((any::<prop::sample::Index>(), any_value(), 0u8..3), 1..4),
    ) {
        let mut v = reference();
        mutate(&mut v, &picks);
        let text = v.to_string();
        match Scene::from_json(&text).and_then(|s| s.build().map(|b| (s, b))) {
            Err(SceneError::Schema { path, message }) | Err(SceneError::Invalid { path, reason: message }) => {
                prop_assert!(names_a_real_place(&v, &path), "`{path}` is not in the document: {message}");
                prop_assert!(!message.is_empty());
            }
            Err(other) => prop_assert!(false, "valid JSON refused as {other}"),
            Ok((scene, _)) => {
                // Run what built, briefly and on a small grid: no NaN may come out of a
                // completed run.
                let mut small = scene.clone();
                small.discretisation.segments = Some(12);
                small.discretisation.nodes = None;
                small.discretisation.segment_length_m = None;
                small.discretisation.duration_s = small.discretisation.duration_s.min(20.0);
                small.discretisation.time_step_s = small.discretisation.time_step_s.max(0.5);
                small.discretisation.output_interval_s = None;
                if let Ok(setup) = small.build() {
                    let r = towcable::sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
                    if r.status == towcable::sim::Status::Completed {
                        for rec in &r.records {
                            for x in [rec.tail_depth, rec.tow_tension, rec.min_tension, rec.max_tension] {
                                prop_assert!(x.is_finite(), "NaN at t = {}", rec.t);
                            }
                        }
                    }
                }
            }
        }
    }
}
