//! Property-based: random changes to a valid scene (values of every kind at any leaf, fields
//! removed, unknown fields added) never panic; every refusal names a field of the scene format;
//! every scene that builds runs (on a small grid, briefly) without writing a NaN.

use proptest::prelude::*;
use towcable::{Scene, SceneError};

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Every path to a leaf or a node of the document.
fn paths(v: &serde_json::Value, at: Vec<serde_json::Value>, out: &mut Vec<Vec<serde_json::Value>>) {
    out.push(at.clone());
    match v {
        serde_json::Value::Object(m) => {
            m.iter().for_each(|(k, x)| paths(x, [at.clone(), vec![k.clone().into()]].concat(), out))
        }
        serde_json::Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, x)| paths(x, [at.clone(), vec![i.into()]].concat(), out))
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut serde_json::Value, p: &[serde_json::Value]) -> &'a mut serde_json::Value {
    let mut node = v;
    for k in p {
        node = match k {
            serde_json::Value::String(s) => node.get_mut(s.as_str()).expect("a path of this document"),
            serde_json::Value::Number(i) => {
                node.get_mut(i.as_u64().unwrap() as usize).expect("a path of this document")
            }
            _ => unreachable!(),
        };
    }
    node
}

fn any_value() -> impl Strategy<Value = serde_json::Value> {
    prop_oneof![
        Just(serde_json::Value::Null),
        any::<bool>().prop_map(serde_json::Value::from),
        prop_oneof![Just(0.0), Just(-1.0), Just(1e300), Just(-1e-300), Just(0.5), Just(3.0), Just(1e6)]
            .prop_map(serde_json::Value::from),
        (-5i64..2000).prop_map(serde_json::Value::from),
        "[a-z_]{0,8}".prop_map(serde_json::Value::from),
        Just(serde_json::json!([])),
        Just(serde_json::json!([1, 2])),
        Just(serde_json::json!({})),
        Just(serde_json::json!({"drogue": {"drag_area_m2": 0.1}})),
    ]
}

/// Whether an error's JSON path (`a.b[0].c`) names a place in the document: every step but the
/// last must exist (the last may be a field that is missing or unknown).
fn names_a_real_place(v: &serde_json::Value, path: &str) -> bool {
    if path == "(the document)" {
        return true;
    }
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').map(|(k, r)| (k, Some(r))).unwrap_or((part, None));
        if !key.is_empty() {
            steps.push(serde_json::Value::from(key));
        }
        if let Some(r) = rest {
            for idx in r.split('[') {
                match idx.trim_end_matches(']').parse::<u64>() {
                    Ok(i) => steps.push(i.into()),
                    Err(_) => return false,
                }
            }
        }
    }
    let Some((_, parents)) = steps.split_last() else { return false };
    let mut node = v;
    for k in parents {
        node = match (k, node) {
            (serde_json::Value::String(s), serde_json::Value::Object(m)) => match m.get(s) {
                Some(x) => x,
                None => return false,
            },
            (serde_json::Value::Number(i), serde_json::Value::Array(a)) => match a.get(i.as_u64().unwrap() as usize) {
                Some(x) => x,
                None => return false,
            },
            _ => return false,
        };
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_are_refused_by_name_or_run_clean(
        picks in prop::collection::vec((any::<prop::sample::Index>(), any_value(), 0u8..3), 1..4),
    ) {
        let mut v = reference();
        for (pick, value, how) in &picks {
            // Paths of the document as it is now (an earlier change may have removed some).
            let mut all = Vec::new();
            paths(&v, vec![], &mut all);
            let p = pick.get(&all).clone();
            match (how, p.split_last()) {
                // Remove a field.
                (0, Some((serde_json::Value::String(k), parent))) => {
                    if let Some(m) = at(&mut v, parent).as_object_mut() {
                        m.remove(k);
                    }
                }
                // Add an unknown field beside it.
                (1, Some((_, parent))) => {
                    if let Some(m) = at(&mut v, parent).as_object_mut() {
                        m.insert("no_such_field".into(), value.clone());
                    }
                }
                // Replace the value.
                _ => *at(&mut v, &p) = value.clone(),
            }
        }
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
