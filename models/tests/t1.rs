//! T1 transitions keep the tiling valid.

use rigidity_models::generate::{vertex_model, Preparation};
use rigidity_models::model::t1::{edge_lengths, t1};
use rigidity_models::model::vertex::validate;

#[test]
fn t1_on_every_edge_keeps_the_tiling_valid() {
    for seed in 0..3 {
        let base =
            vertex_model(&Preparation { cells: 36, seed, lloyd: 2, spv: None }, 1.0, 1.0, 1.0, 3.8)
                .unwrap();
        validate(&base).unwrap();
        let mut done = 0;
        for (a, k, _) in edge_lengths(&base) {
            let mut cfg = base.clone();
            if t1(&mut cfg, a, k, 0.02).unwrap() {
                done += 1;
                if let Err(e) = validate(&cfg) {
                    panic!("seed {seed}, T1 on cell {a} corner {k}: {e}");
                }
                assert_eq!(
                    cfg.cells.iter().map(|c| c.len()).sum::<usize>(),
                    base.cells.iter().map(|c| c.len()).sum::<usize>()
                );
            }
        }
        assert!(done > 50, "only {done} transitions possible");
    }
}
