//! Constraints with no derivative over the dofs (a bar between pinned points, a slack cable) are
//! set apart: the analysis of a framework with them equals the analysis without them, count for
//! count, and lists them as inactive; a taut cable stays active.

use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions};
use rigidity_core::Method;
use rigidity_models::{build_system, Configuration};
use serde_json::{json, Value};

fn analyse(doc: &Value, method: Method) -> Analysis {
    let cfg = Configuration::from_value(doc).unwrap();
    let mut model = build_system(&cfg).unwrap();
    let a = analyze(&mut model.system, &AnalysisOptions { method, ..Default::default() }).unwrap();
    assert!(a.counts.maxwell_calladine(), "Maxwell-Calladine fails on {doc}");
    a
}

fn same_analysis(with: &Analysis, without: &Analysis) {
    assert_eq!(with.counts.numbers(), without.counts.numbers());
    assert_eq!(with.counts.n_constraints, without.counts.n_constraints);
    assert_eq!(with.second_order.verdict, without.second_order.verdict);
}

#[test]
fn a_bar_between_pinned_points_is_no_self_stress() {
    // A braced square, and two pinned points further out (which fix the square's rigid motions
    // as trivial no more: its three motions are flexes in both files).
    let frame = |extra: &[[usize; 2]]| {
        let mut edges = vec![[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]];
        edges.extend_from_slice(extra);
        json!({"format": "rigidity/1", "kind": "framework",
               "positions": [[0, 0], [1, 0], [1, 1], [0, 1], [3, 0], [3, 2]],
               "params": {"lengths": edges.iter().map(|e| if e == &[4, 5] { 1.5 } else if e == &[0, 2] { 2f64.sqrt() } else { 1.0 }).collect::<Vec<_>>()},
               "edges": edges, "pinned": [4, 5]})
    };
    for method in [Method::Dense, Method::Sparse] {
        let with = analyse(&frame(&[[4, 5]]), method);
        let without = analyse(&frame(&[]), method);
        same_analysis(&with, &without);
        assert_eq!(with.inactive, vec![5]);
        assert!(without.inactive.is_empty());
        assert_eq!(with.counts.self_stress.count, 0);
        // The pinned bar is stretched (f = 0.5): its energy counts, its row does not.
        assert!((with.energy - without.energy - 0.125).abs() < 1e-14);
    }
}

/// A braced square with a cable on its other diagonal of rest length `l`.
fn cabled(l: Option<f64>) -> Value {
    let mut constraints = vec![
        json!({"function": "bar", "stencils": [[0, 1], [1, 2], [2, 3], [3, 0]], "params": {"l0": 1.0}}),
        json!({"function": "bar", "stencils": [[0, 2]], "params": {"l0": 2f64.sqrt()}}),
    ];
    if let Some(l) = l {
        constraints.push(json!({"function": "cable", "stencils": [[1, 3]], "params": {"l0": l}}));
    }
    json!({"format": "rigidity/1", "kind": "model",
           "source": ["fn bar(a: Point, b: Point, #[param] l0: f64) -> f64 { norm(b - a) - l0 }",
                      "fn cable(a: Point, b: Point, #[param] l0: f64) -> f64 { pos(norm(b - a) - l0) }"],
           "positions": [[0, 0], [1, 0], [1, 1], [0, 1]], "constraints": constraints})
}

#[test]
fn a_slack_cable_is_set_apart_and_a_taut_one_is_not() {
    for method in [Method::Dense, Method::Sparse] {
        let without = analyse(&cabled(None), method);
        // Slack: longer than the diagonal, and exactly at it (f = pos(0) = 0, derivative 0).
        for l in [1.6, 2f64.sqrt()] {
            let slack = analyse(&cabled(Some(l)), method);
            same_analysis(&slack, &without);
            assert_eq!(slack.inactive, vec![5], "l0 = {l}");
        }
        // Taut: shorter, so it pulls; the row is active and makes a self stress with the frame.
        let taut = analyse(&cabled(Some(1.3)), method);
        assert!(taut.inactive.is_empty());
        assert_eq!(taut.counts.n_constraints, 6);
        assert_eq!(taut.counts.self_stress.count, 1);
    }
}
