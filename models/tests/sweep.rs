//! `rigidity sweep` and `rigidity merge`: resumable sweeps, shards, bad input.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rigidity"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigidity-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const ARGS: [&str; 8] =
    ["sweep", "spring", "--param", "l0=0.58:0.66:0.01", "--samples", "3", "--cells", "100"];

/// Sample results by file name, without the wall-clock time.
fn results(dir: &Path) -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            v.as_object_mut().unwrap().remove("seconds");
            (p.file_name().unwrap().to_string_lossy().into_owned(), v)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[test]
fn a_killed_sweep_resumes_to_the_uninterrupted_result() {
    let (a, b) = (scratch("killed"), scratch("whole"));
    // Kill the sweep once a few samples are written.
    let mut child =
        bin().args(ARGS).arg("-o").arg(&a).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t = Instant::now();
    loop {
        let n = std::fs::read_dir(&a)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0);
        if n >= 3 || t.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = results(&a).len();
    assert!((3..27).contains(&before), "the kill should land midway: {before} of 27 samples done");
    // The rerun skips what was done and finishes the rest.
    let out = bin().args(ARGS).arg("-o").arg(&a).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains(&format!("{} already done", before)), "{msg}");
    let out = bin().args(ARGS).arg("-o").arg(&b).output().unwrap();
    assert!(out.status.success());
    let (ra, rb) = (results(&a), results(&b));
    assert_eq!(ra.len(), 27);
    assert_eq!(ra, rb, "a resumed sweep must equal an uninterrupted one, sample for sample");
}

#[test]
fn shards_partition_a_sweep_and_merge_joins_them() {
    let dirs: Vec<PathBuf> = (1..=3).map(|k| scratch(&format!("shard{k}"))).collect();
    let mut total = 0;
    for (k, d) in dirs.iter().enumerate() {
        let out = bin()
            .args([
                "sweep",
                "vertex",
                "--param",
                "p0=3.80:3.90:0.05",
                "--samples",
                "2",
                "--cells",
                "64",
                "--shard",
                &format!("{}/3", k + 1),
                "-o",
            ])
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        total += results(d).len();
    }
    assert_eq!(total, 6, "three shards hold the 6 samples once each");
    let merged = scratch("merged.json");
    let out = bin().arg("merge").args(&dirs).arg("-o").arg(&merged).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 6);
    let keys: std::collections::BTreeSet<(String, u64)> =
        samples.iter().map(|s| (s["value"].to_string(), s["seed"].as_u64().unwrap())).collect();
    assert_eq!(keys.len(), 6, "no sample twice");
}

#[test]
fn bad_sweep_arguments_fail_before_any_work() {
    let file = scratch("a-file");
    std::fs::write(&file, "x").unwrap();
    let dir = scratch("never");
    let cases: [(&[&str], &str); 7] = [
        (&["sweep", "spring", "--param", "l0=0.70:0.55:0.005"], "reversed"),
        (&["sweep", "spring", "--param", "l0=0.55:0.70:0"], "step must be positive"),
        (&["sweep", "spring", "--param", "l0=0.55:0.70"], "three numbers"),
        (&["sweep", "spring", "--param", "l0=0.55:x:0.01"], "not a finite number"),
        (&["sweep", "spring", "--param", "p0=3.7:3.9:0.01"], "varies l0"),
        (&["sweep", "spring", "--param", "l0=0.55:0.70:0.01", "--shard", "3/2"], "1 <= K <= N"),
        (&["sweep", "vertex-ka1", "--param", "p0=3.7:3.9:0.01"], "unknown sweep kind"),
    ];
    for (args, expect) in cases {
        let out = bin().args(args).arg("-o").arg(&dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(expect), "{args:?}: {err}");
    }
    assert!(!dir.exists(), "no work started for bad arguments");
    let out = bin()
        .args(["sweep", "spring", "--param", "l0=0.55:0.70:0.01", "-o"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("is a file"), "{err}");
    let out = bin().args(["reproduce", "-o"]).arg(&file).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("is a file"), "{err}");
}
