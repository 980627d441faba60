//! The dense analysis's zero modes and self stresses (inverse iteration at the gap the Gram
//! spectrum shows) against the null spaces of dense eigendecompositions of R^T R and R R^T.

use crate::common;

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use rigidity_core::analysis::modes::modes;
use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_core::constraint::spring::HandSpringSet;
use rigidity_core::linalg::eigen::eigh;
use rigidity_core::linalg::sparse::sparse_outer_gram;
use rigidity_core::random::SplitMix64;
use rigidity_core::system::motions::translations;
use rigidity_core::system::PeriodicBox;
use rigidity_core::System;

/// A periodic triangulated lattice of n x n points keeping each spring with probability `keep`:
/// below about 2/3 floppy (many zero modes), above it overconstrained (many self stresses),
/// and in between both.
fn diluted(n: usize, keep: f64, seed: u64) -> System {
    let l = common::lattice(n, 0.2, 1.0, seed);
    let mut rng = SplitMix64::new(seed ^ 0xd11);
    let springs: Vec<_> = l.springs.iter().filter(|_| rng.uniform() < keep).cloned().collect();
    let points = l.coords.len() / 2;
    let dof: Vec<Option<usize>> = (0..2 * points).map(Some).collect();
    let mut b = System::builder(l.coords.clone(), 2);
    let le = b.periodic_box(PeriodicBox { lx: l.lx, ly: l.ly, gamma: 0.0, lz: None });
    b.constraints(HandSpringSet::new(springs, le, 1.0))
        .trivial_motions(translations(points, 2, &dof, 2 * points))
        .build()
        .unwrap()
}

/// The eigenvectors of the dense `a` with |lambda| below `tol`.
fn dense_null_space(a: Mat<f64>, tol: f64) -> Mat<f64> {
    let e = eigh(a.as_ref(), true, "a Gram matrix").unwrap();
    let v = e.vectors.unwrap();
    let keep: Vec<usize> = (0..e.values.len()).filter(|&k| e.values[k].abs() < tol).collect();
    Mat::from_fn(v.nrows(), keep.len(), |i, j| v[(i, keep[j])])
}

/// max |P_a - P_b| for the orthogonal projectors onto the columns of `a` and of `b`.
fn projector_distance(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a * a.transpose() - b * b.transpose()).norm_max()
}

#[test]
fn zero_modes_and_self_stresses_span_the_dense_null_spaces() {
    // Floppy (N_dof > M), both floppy and stressed, and overconstrained (M > N_dof): each side's
    // null space from inverse iteration against a dense eigendecomposition's.
    for (keep, seed, floppy, stressed) in
        [(0.5, 3, true, false), (0.7, 8, true, true), (0.9, 5, false, true)]
    {
        let mut sys = diluted(9, keep, seed);
        let opts = AnalysisOptions {
            method: Method::Dense,
            keep_self_stresses: true,
            ..Default::default()
        };
        let a = analyze(&mut sys, &opts).unwrap();
        let bases = a.bases.as_ref().unwrap();
        let asm = sys.assemble().unwrap();
        let (n0, ns) = (a.counts.rigidity.count, a.counts.self_stress.count);
        assert!(a.counts.maxwell_calladine());
        assert!(a.counts.rigidity.clear && a.counts.self_stress.clear);

        let zero_modes = dense_null_space(asm.gram.to_dense(), 1e-10);
        assert_eq!(zero_modes.ncols(), n0);
        let t = &bases.trivial_basis;
        assert_eq!(bases.nontrivial.ncols() + t.ncols(), n0);
        assert!((t.transpose() * &bases.nontrivial).norm_max() < 1e-12);
        let all = Mat::from_fn(sys.n_dof(), n0, |i, j| {
            if j < t.ncols() {
                t[(i, j)]
            } else {
                bases.nontrivial[(i, j - t.ncols())]
            }
        });
        let d = projector_distance(&all, &zero_modes);
        assert!(d < 1e-10, "keep {keep}: zero-mode projectors differ by {d:e}");

        let r = &asm.rigidity;
        let stresses = dense_null_space(sparse_outer_gram(r).unwrap().to_dense(), 1e-10);
        assert_eq!(stresses.ncols(), ns);
        assert_eq!(bases.self_stresses.ncols(), ns);
        let d = projector_distance(&bases.self_stresses, &stresses);
        assert!(d < 1e-10, "keep {keep}: self-stress projectors differ by {d:e}");
        assert_eq!((n0 > t.ncols(), ns > 0), (floppy, stressed), "keep {keep}: N0 {n0}, N_s {ns}");
    }
}

/// R of two disjoint bars along x between free points in the plane, with |row|^2 = `weights`
/// (the eigenvalues of R R^T), and R^T R.
fn two_bars(weights: [f64; 2]) -> (SparseColMat<usize, f64>, SparseColMat<usize, f64>) {
    let mut t = Vec::new();
    for (k, w) in weights.iter().enumerate() {
        let c = (w / 2.0).sqrt();
        t.push(Triplet::new(k, 4 * k, -c));
        t.push(Triplet::new(k, 4 * k + 2, c));
    }
    let r = SparseColMat::try_new_from_triplets(2, 8, &t).unwrap();
    let rt = r.as_ref().transpose().to_col_major().unwrap();
    let gram = faer::sparse::linalg::matmul::sparse_sparse_matmul(
        rt.as_ref(),
        r.as_ref(),
        1.0,
        faer::Par::Seq,
    )
    .unwrap();
    (r, gram)
}

#[test]
fn a_gap_too_narrow_for_inverse_iteration_takes_the_eigenvectors() {
    // One bar's weight 5e-11 is a zero at the tolerance 1e-10, the other's 2e-10 is not: N_s =
    // 1, N0 = 8 - 2 + 1 = 7. At a gap of 4 the iteration would need far too many steps; and 7 of
    // 8 directions are more than the iteration takes on (it would hold more than the dense
    // route), so the zero modes come from the eigenvectors at either gap (1e-16 against 2e-10
    // too). Either way the bases are the dense null spaces.
    for weights in [[5e-11, 2e-10], [1e-16, 2e-10]] {
        let (r, gram) = two_bars(weights);
        let (counts, bases, _) = modes(&r, &gram, &[], 1e-10, 1.0, |_, _| true).unwrap();
        assert_eq!((counts.rigidity.count, counts.self_stress.count), (7, 1));
        let zero_modes = dense_null_space(gram.to_dense(), 1e-10);
        let d = projector_distance(&bases.nontrivial, &zero_modes);
        assert!(d < 1e-12, "{weights:?}: zero-mode projectors differ by {d:e}");
        let stresses = dense_null_space(sparse_outer_gram(&r).unwrap().to_dense(), 1e-10);
        let d = projector_distance(&bases.self_stresses, &stresses);
        assert!(d < 1e-12, "{weights:?}: self-stress projectors differ by {d:e}");
    }
}
