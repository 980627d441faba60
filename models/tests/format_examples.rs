//! Every `json` example of docs/FORMAT.md is a complete configuration that `rigidity analyze`
//! reads and analyses, with the counts and verdict the page states for it.

use std::process::Command;

/// The fenced `json` blocks of a Markdown text, in order.
fn json_blocks(markdown: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in markdown.lines() {
        match (&mut current, line.trim_end()) {
            (None, "```json") => current = Some(String::new()),
            (Some(b), "```") => {
                blocks.push(std::mem::take(b));
                current = None;
            }
            (Some(b), l) => {
                b.push_str(l);
                b.push('\n');
            }
            (None, _) => {}
        }
    }
    blocks
}

#[test]
fn every_example_of_the_format_page_is_analysed() {
    let page = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/FORMAT.md");
    let text = std::fs::read_to_string(page).unwrap();
    let blocks = json_blocks(&text);
    // (kind, N0, N_s, trivial, verdict) as the page describes each example.
    let expected = [
        ("framework", 3, 1, 3, "first-order-rigid"),
        ("framework", 6, 0, 6, "first-order-rigid"),
        ("framework", 0, 0, 0, "first-order-rigid"),
        ("spring", 2, 6, 2, "first-order-rigid"),
        ("vertex", 9, 1, 2, "not-second-order-rigid"),
        ("disks", 2, 1, 2, "first-order-rigid"),
        ("model", 2, 6, 2, "first-order-rigid"),
    ];
    let mut reports = Vec::new();
    assert_eq!(blocks.len(), expected.len(), "docs/FORMAT.md has {} json examples", blocks.len());
    let dir = std::env::temp_dir().join(format!("rigidity-format-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (i, (block, want)) in blocks.iter().zip(expected).enumerate() {
        let path = dir.join(format!("example{i}.json"));
        std::fs::write(&path, block).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_rigidity"))
            .arg("analyze")
            .arg(&path)
            .arg("--json")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "example {i}: {stderr}");
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let z = &r["zero_modes"];
        let got = (
            r["kind"].as_str().unwrap(),
            z["rigidity"].as_u64().unwrap(),
            z["self_stresses"].as_u64().unwrap(),
            z["trivial"].as_u64().unwrap(),
            r["second_order"]["verdict"].as_str().unwrap(),
        );
        assert_eq!(got, want, "example {i}");
        assert_eq!(r["format"], "rigidity-report/1");
        assert_eq!(r["method"], "dense", "example {i}");
        reports.push(r);
    }
    // The pinned square's bar between its two held points is inactive, not a self stress.
    assert_eq!(reports[2]["inactive_constraints"], serde_json::json!([0]));
    // The periodic model is the spring network written in the constraint language: the same
    // energy, shear modulus and pressure, through the images of its points.
    let (spring, model) = (&reports[3], &reports[6]);
    for key in ["energy", "shear_modulus", "pressure"] {
        let (a, b) = (spring[key].as_f64().unwrap(), model[key].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-12), "{key}: spring {a}, model {b}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_configuration_is_a_serde_type_with_the_format_s_checks_and_messages() {
    use rigidity_models::format::config::Configuration;
    // Every example of the page: serde gives what the reader gives, and what serde writes reads
    // back to the same configuration.
    let page = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/FORMAT.md");
    let text = std::fs::read_to_string(page).unwrap();
    let mut read = 0;
    for block in json_blocks(&text) {
        let Ok(cfg) = Configuration::parse(&block) else { continue };
        let by_serde: Configuration = serde_json::from_str(&block).unwrap();
        assert_eq!(by_serde, cfg);
        let written = serde_json::to_string(&cfg).unwrap();
        assert_eq!(serde_json::from_str::<Configuration>(&written).unwrap(), cfg);
        read += 1;
    }
    assert!(read >= 3, "only {read} configurations on the page");
    // Bad input: serde's error carries the reader's message, naming the key.
    let bad = [
        r#"{"format": "rigidity/1", "kind": "spring", "positions": [[0, 0]], "params": {"k_l": 1, "l0": 1}, "edges": []}"#,
        r#"{"format": "rigidity/1", "kind": "spring", "box": {"lx": -1, "ly": 1}, "positions": [[0, 0]], "params": {"k_l": 1, "l0": 1}, "edges": []}"#,
        r#"{"format": "rigidity/1", "kind": "crystal"}"#,
    ];
    for doc in bad {
        let message = Configuration::parse(doc).unwrap_err().to_string();
        let by_serde = serde_json::from_str::<Configuration>(doc).unwrap_err().to_string();
        assert!(by_serde.contains(&message), "serde: {by_serde}; reader: {message}");
        assert!(message.contains("box") || message.contains("kind"), "{message}");
    }
}
