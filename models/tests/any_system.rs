//! A user's own `System`, built in Rust from num-dual closures, gets what the built-in kinds get:
//! the rigidity-report/1 JSON, the summary and the NPY arrays.

use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::num_dual::{Dual2SVec64, DualNum};
use rigidity_core::System;
use rigidity_models::format::npy::write_analysis;
use rigidity_models::format::report::{summary, Report};

/// A braced unit square of bars written as a closure: N0 = 3 (trivial), N_s = 1.
fn braced_square() -> System {
    let coords = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let pairs = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)];
    let points: Vec<[usize; 2]> = pairs.iter().map(|&(i, j)| [i, j]).collect();
    let lengths: Vec<f64> =
        pairs.iter().map(|&(i, j)| if (i + j) % 2 == 0 { 2f64.sqrt() } else { 1.0 }).collect();
    let bar = move |a: usize, [xi, yi, xj, yj]: [Dual2SVec64<4>; 4]| {
        let (dx, dy) = (xj - xi, yj - yi);
        (dx * dx + dy * dy).sqrt() - lengths[a]
    };
    let bars = FnSet::over_points("bar", 2, points, bar).unwrap();
    System::builder(coords, 2).constraints(bars).build().unwrap()
}

#[test]
fn a_rust_system_has_a_report_a_summary_and_npy_arrays() {
    let mut system = braced_square();
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let a = analyze(&mut system, &opts).unwrap();
    let report = Report::new("braced square", &a, &opts, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(v["format"], "rigidity-report/1");
    assert_eq!(v["kind"], "braced square");
    assert_eq!((v["n_dof"].as_u64(), v["n_constraints"].as_u64()), (Some(8), Some(6)));
    assert_eq!(v["zero_modes"]["rigidity"], 3);
    assert_eq!(v["zero_modes"]["self_stresses"], 1);
    assert_eq!(v["second_order"]["verdict"], "first-order-rigid");
    // The report reads back as the CLI's reports do.
    let back: Report = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(back, report);
    let text = summary("braced square", &a, &[]);
    assert!(text.starts_with("braced square with 8 dofs and 6 constraints (dense analysis)"));
    assert!(text.contains("first-order-rigid"), "{text}");

    let dir = std::env::temp_dir().join(format!("rigidity-any-system-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prefix = dir.join("square");
    let written = write_analysis(prefix.to_str().unwrap(), &a).unwrap();
    let names: Vec<String> =
        written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        ["hessian", "gram", "prestress", "zero_modes", "self_stresses"]
            .map(|s| format!("square_{s}.npy"))
    );
    // The self stresses' array is M x N_s = 6 x 1: its header says so.
    let bytes = std::fs::read(&written[4]).unwrap();
    let header = String::from_utf8_lossy(&bytes[10..80]);
    assert!(header.contains("'shape': (6, 1)"), "{header}");
    std::fs::remove_dir_all(&dir).unwrap();

    // A sparse analysis keeps no bases: the arrays are refused, naming the method.
    let sparse = AnalysisOptions { method: Method::Sparse, ..Default::default() };
    let s = analyze(&mut system, &sparse).unwrap();
    let e = write_analysis(prefix.to_str().unwrap(), &s).unwrap_err().to_string();
    assert!(e.contains("--method dense"), "{e}");
}
