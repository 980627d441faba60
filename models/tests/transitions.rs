//! The rigidity transitions at N_cell = 100 (paper: l0* ~ 0.63 for springs, p0* ~ 3.84 for the
//! vertex model with k_a = 1): the mean over seeds of each seed's critical point, from the onset of
//! stress with G > 0, lies within 0.03 of the paper's value.

use rigidity_models::study::reproduce::critical_points_of;
use rigidity_models::study::sweep::{collect, run_sweep, ParamRange, Sweep, SweepKind};

fn mean_critical(kind: SweepKind, range: &str, seeds: usize) -> (f64, usize) {
    let dir = std::env::temp_dir().join(format!(
        "rigidity-transition-{}-{}",
        kind.as_str(),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let sweep = Sweep::new(kind, Some(ParamRange::parse(range).unwrap()), seeds, 100).unwrap();
    let s = run_sweep(&sweep, &dir, None, false).unwrap();
    assert_eq!(s.failed, 0);
    let xs = critical_points_of(&collect(std::slice::from_ref(&dir)).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
    (xs.iter().sum::<f64>() / xs.len() as f64, xs.len())
}

#[test]
fn spring_network_transition_at_l0_063() {
    let (m, n) = mean_critical(SweepKind::Spring, "l0=0.59:0.68:0.005", 6);
    assert_eq!(n, 6, "every seed has its transition in the range");
    assert!((m - 0.63).abs() <= 0.03, "l0* = {m}");
}

#[test]
fn vertex_model_transition_at_p0_384() {
    let (m, n) = mean_critical(SweepKind::Vertex, "p0=3.78:3.93:0.01", 6);
    assert!(n >= 5, "seeds with a transition in the range: {n}");
    assert!((m - 3.84).abs() <= 0.03, "p0* = {m}");
}
