//! Random changes to a JSON document, for the property tests over input files: values of
//! every kind at any leaf, fields removed, unknown fields added.

use proptest::prelude::*;

/// Every path to a leaf or a node of the document.
pub fn paths(v: &serde_json::Value, at: Vec<serde_json::Value>, out: &mut Vec<Vec<serde_json::Value>>) {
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

pub fn at<'a>(v: &'a mut serde_json::Value, p: &[serde_json::Value]) -> &'a mut serde_json::Value {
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

pub fn any_value() -> impl Strategy<Value = serde_json::Value> {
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
pub fn names_a_real_place(v: &serde_json::Value, path: &str) -> bool {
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

/// Applies `picks` to `v`: each a place (an index into the document's paths as they are
/// then), a value, and how (0: remove the field, 1: add an unknown field beside it, 2: replace
/// the value).
pub fn mutate(v: &mut serde_json::Value, picks: &[(prop::sample::Index, serde_json::Value, u8)]) {
    for (pick, value, how) in picks {
        // Paths of the document as it is now (an earlier change may have removed some).
        let mut all = Vec::new();
        paths(v, vec![], &mut all);
        let p = pick.get(&all).clone();
        match (how, p.split_last()) {
            (0, Some((serde_json::Value::String(k), parent))) => {
                if let Some(m) = at(v, parent).as_object_mut() {
                    m.remove(k);
                }
            }
            (1, Some((_, parent))) => {
                if let Some(m) = at(v, parent).as_object_mut() {
                    m.insert("no_such_field".into(), value.clone());
                }
            }
            _ => *at(v, &p) = value.clone(),
        }
    }
}
