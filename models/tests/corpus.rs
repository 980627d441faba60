//! A bad-input corpus made from valid configurations of every kind: each leaf value replaced by
//! a value of the wrong type, an index out of range, a negative index, a number beyond the
//! format's range; each required key removed. Every case runs `rigidity analyze` and must exit
//! with 1 and a message naming the key at fault (the key's path, or a path above it); none may
//! panic. A random mutation fuzz of the same documents through the library follows.

use std::process::Command;

use proptest::prelude::*;
use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_models::generate::{spring_network, vertex_model, Preparation};
use rigidity_models::{build_system, Configuration};
use serde_json::{json, Value};

/// The valid documents mutated: one of every kind.
fn documents() -> Vec<(&'static str, Value)> {
    let prep = Preparation { cells: 9, seed: 1, lloyd: 2, spv: None };
    let icosahedron: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/models/icosahedron.json"
        ))
        .unwrap(),
    )
    .unwrap();
    vec![
        (
            "framework",
            json!({"format": "rigidity/1", "kind": "framework",
                   "positions": [[0, 0], [1, 0], [1, 1], [0, 1], [2, 0]],
                   "params": {"lengths": [1, 1, 1, 1, std::f64::consts::SQRT_2, 1]},
                   "edges": [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 4]], "pinned": [4]}),
        ),
        ("spring", spring_network(&prep, 2.0, 0.6).unwrap().to_value()),
        ("vertex", vertex_model(&prep, 1.0, 1.0, 1.0, 3.7).unwrap().to_value()),
        (
            "disks",
            json!({"format": "rigidity/1", "kind": "disks", "box": {"lx": 1.0, "ly": 1.0, "gamma": 0.0},
                   "positions": [[0.1, 0.1], [0.6, 0.1], [0.1, 0.6], [0.6, 0.6]],
                   "radii": [0.3, 0.3, 0.3, 0.3], "params": {"k": 1.0}}),
        ),
        ("model", icosahedron),
    ]
}

/// Keys a reader ignores (free text, records of how the file was made).
const IGNORED: &[&str] = &["description", "preparation", "minimization", "jamming"];

/// Whether the integer at `path` indexes a point: an edge's ends (`edges[e][0]`, `[1]`; the
/// rest are image shifts), a cell's corner (`cells[c][k][0]`, or `cells[c][k]` alone), a pinned
/// point, a stencil's point (`stencils[a][k]`, or `[0]` of an image `[i, sx, sy]`).
fn is_index(path: &str) -> bool {
    let trailing: Vec<&str> = path.rsplit('[').take_while(|s| s.ends_with(']')).collect();
    let last = trailing.first().map(|s| s.trim_end_matches(']'));
    if path.starts_with("edges") {
        return trailing.len() == 2 && matches!(last, Some("0") | Some("1"));
    }
    if path.starts_with("cells") || path.contains("stencils") {
        return trailing.len() == 2 || (trailing.len() == 3 && last == Some("0"));
    }
    path.starts_with("pinned")
}

/// Cases whose message names another key than the one mutated, and that key.
const NAMED_ELSEWHERE: &[(&str, &str)] = &[
    // Without edges, the lengths no longer match them: the lengths are named.
    ("framework: edges removed", "params.lengths"),
];

/// Paths of the leaves of `v`: every object key, and the first, second and last element of
/// every array.
fn leaves(v: &Value, path: String, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if IGNORED.contains(&k.as_str()) {
                    continue;
                }
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                leaves(x, p, out);
            }
        }
        Value::Array(a) => {
            let mut picks: Vec<usize> =
                [0, 1, a.len().saturating_sub(1)].into_iter().filter(|&i| i < a.len()).collect();
            picks.dedup();
            for i in picks {
                leaves(&a[i], format!("{path}[{i}]"), out);
            }
        }
        _ => out.push((path, v.clone())),
    }
}

/// The value at `path` (as `leaves` writes it) in `v`, mutably.
fn at<'a>(v: &'a mut Value, path: &str) -> &'a mut Value {
    let mut cur = v;
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        cur = &mut cur[key];
        for idx in rest.split('[').filter(|s| !s.is_empty()) {
            let i: usize = idx.trim_end_matches(']').parse().unwrap();
            cur = &mut cur[i];
        }
    }
    cur
}

/// The paths above `path`, longest first, down to its top-level key.
fn named_by(path: &str) -> Vec<String> {
    let mut out = vec![path.to_string()];
    let mut p = path.to_string();
    while let Some(cut) = p.rfind(['.', '[']) {
        p.truncate(cut);
        out.push(p.clone());
    }
    out
}

/// Every mutation of every document: (description, text, the path the message must name).
fn corpus() -> Vec<(String, String, String)> {
    let mut cases = Vec::new();
    for (name, doc) in documents() {
        let mut found = Vec::new();
        leaves(&doc, String::new(), &mut found);
        for (path, value) in found {
            let mut replacements = vec![(json!("x"), "a string")];
            if value.is_string() {
                replacements = vec![(json!(7), "a number")];
            }
            if value.is_number() && is_index(&path) {
                replacements.push((json!(-1), "a negative index"));
                replacements.push((json!(1_000_000_000u64), "an index out of range"));
            } else if value.is_number() {
                replacements.push((json!(1e300), "a number beyond the format's range"));
            }
            for (new, what) in replacements {
                let mut d = doc.clone();
                *at(&mut d, &path) = new;
                cases.push((format!("{name}: {path} as {what}"), d.to_string(), path.clone()));
            }
        }
        for key in doc.as_object().unwrap().keys() {
            if IGNORED.contains(&key.as_str())
                || key == "params"
                || key == "pinned"
                || key == "trivial"
                || key == "parameters"
            {
                continue;
            }
            let mut d = doc.clone();
            d.as_object_mut().unwrap().remove(key);
            let what = format!("{name}: {key} removed");
            let named =
                NAMED_ELSEWHERE.iter().find(|(w, _)| *w == what).map_or(key.as_str(), |(_, k)| k);
            cases.push((what, d.to_string(), named.to_string()));
        }
    }
    cases
}

#[test]
fn every_bad_configuration_exits_1_naming_its_key() {
    let cases = corpus();
    assert!(cases.len() >= 150, "{} cases", cases.len());
    let dir = std::env::temp_dir().join(format!("rigidity-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut failures = Vec::new();
    for (k, (what, text, path)) in cases.iter().enumerate() {
        let file = dir.join(format!("case{k}.json"));
        std::fs::write(&file, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_rigidity"))
            .arg("analyze")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let named = named_by(path).iter().any(|p| err.contains(&format!("`{p}`")));
        if out.status.code() != Some(1) || !named || err.contains("panicked") {
            failures.push(format!("{what}: exit {:?}: {}", out.status.code(), err.trim()));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Random replacement values, for the fuzz.
fn any_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(null)),
        Just(json!(-1)),
        Just(json!(0)),
        Just(json!(1e300)),
        Just(json!(-1e-300)),
        Just(json!(3)),
        Just(json!("x")),
        Just(json!([])),
        Just(json!({})),
        Just(json!([0, 0])),
        Just(json!([[0, 1, 0, 0]])),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]
    /// A random leaf of a random document replaced by a random value: reading, building and
    /// analysing it gives a result or an error, never a panic.
    #[test]
    fn random_mutations_never_panic(doc in 0usize..5, leaf in any::<prop::sample::Index>(), value in any_value(), twice in any::<prop::sample::Index>()) {
        let (_, mut d) = documents().swap_remove(doc);
        let mut found = Vec::new();
        leaves(&d, String::new(), &mut found);
        let path = found[leaf.index(found.len())].0.clone();
        *at(&mut d, &path) = value.clone();
        let path2 = found[twice.index(found.len())].0.clone();
        if path2 != path && !path.starts_with(&path2) && !path2.starts_with(&path) {
            *at(&mut d, &path2) = value;
        }
        if let Ok(cfg) = Configuration::from_value(&d) {
            if let Ok(mut m) = build_system(&cfg) {
                let _ = analyze(&mut m.system, &AnalysisOptions::default());
            }
        }
    }
}
