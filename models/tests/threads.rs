//! `analyze --json` gives the same bytes for any number of threads: the assembly sums every
//! entry in one fixed order, and faer's dense kernels are cut into a fixed number of parts
//! (rigidity_core::linalg::parallelism), so neither the round-off nor a basis chosen inside a
//! degenerate eigenspace (a witness, a self stress) depends on RAYON_NUM_THREADS.

use std::path::{Path, PathBuf};
use std::process::Command;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigidity-threads-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str], threads: usize) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_rigidity"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out.stdout
}

/// Minimise `start` and compare the dense reports of the minimum on 1 and 2 threads.
fn same_report_on_one_and_two_threads(start: &Path, label: &str) {
    let min = start.with_extension("min.json");
    let (s, m) = (start.to_str().unwrap(), min.to_str().unwrap());
    run(&["minimize", s, "-o", m], 2);
    let one = run(&["analyze", m, "--json", "--method", "dense"], 1);
    let two = run(&["analyze", m, "--json", "--method", "dense"], 2);
    assert!(one == two, "{label}: the reports differ between 1 and 2 threads");
    let report: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert_eq!(report["method"], "dense", "{label}");
}

#[test]
fn a_spring_network_of_2000_dofs() {
    let p = dir().join("spring.json");
    let p_str = p.to_str().unwrap();
    run(&["generate", "spring", "--cells", "500", "--seed", "2", "--l0", "0.6", "-o", p_str], 2);
    same_report_on_one_and_two_threads(&p, "spring");
}

#[test]
fn a_vertex_model_of_600_dofs() {
    let p = dir().join("vertex.json");
    let p_str = p.to_str().unwrap();
    run(&["generate", "vertex", "--cells", "150", "--seed", "3", "--p0", "3.7", "-o", p_str], 2);
    same_report_on_one_and_two_threads(&p, "vertex");
}

#[test]
fn a_packing_of_256_disks() {
    // 256 bidisperse disks at packing fraction 0.88, placed by a fixed LCG: over-compressed, so
    // the minimum is a stressed contact network.
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 256;
    let radii: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 0.7 }).collect();
    let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let side = (area / 0.88).sqrt();
    let positions: Vec<String> =
        (0..n).map(|_| format!("[{},{}]", next() * side, next() * side)).collect();
    let radii: Vec<String> = radii.iter().map(|r| r.to_string()).collect();
    let text = format!(
        r#"{{"format":"rigidity/1","kind":"disks","box":{{"lx":{side},"ly":{side},"gamma":0}},"positions":[{}],"params":{{"k":1}},"radii":[{}]}}"#,
        positions.join(","),
        radii.join(",")
    );
    let p = dir().join("disks.json");
    std::fs::write(&p, text).unwrap();
    same_report_on_one_and_two_threads(&p, "disks");
}
