//! Lowest eigenpairs by shift-invert block Lanczos and subspace iteration, against spectra known
//! in closed form: every test runs each method.

use faer::sparse::{SparseColMat, Triplet};
use rigidity_core::partial::{count_lowest_zeros, lowest_eigenpairs, sparse_outer_gram, PartialMethod, PartialOptions};

const METHODS: [PartialMethod; 3] = [PartialMethod::Auto, PartialMethod::Lanczos, PartialMethod::SubspaceIteration];

fn with(method: PartialMethod) -> PartialOptions {
    PartialOptions { method, ..Default::default() }
}

/// `rings` disjoint rings of `n` points each: the Laplacian has exactly `rings` zero eigenvalues,
/// then each ring's 2 - 2 cos(2 pi / n) twice.
fn rings(rings: usize, n: usize) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for r in 0..rings {
        for i in 0..n {
            let (p, q) = (r * n + i, r * n + (i + 1) % n);
            t.push(Triplet::new(p, p, 2.0));
            t.push(Triplet::new(p, q, -1.0));
            t.push(Triplet::new(q, p, -1.0));
        }
    }
    SparseColMat::try_new_from_triplets(rings * n, rings * n, &t).unwrap()
}

/// The Laplacian of a ring of n points: eigenvalues 2 - 2 cos(2 pi j / n), each j != 0, n/2
/// twice (the pair of standing waves).
fn ring(n: usize) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for i in 0..n {
        t.push(Triplet::new(i, i, 2.0));
        t.push(Triplet::new(i, (i + 1) % n, -1.0));
        t.push(Triplet::new((i + 1) % n, i, -1.0));
    }
    SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
}

fn ring_spectrum(n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n).map(|j| 2.0 - 2.0 * (std::f64::consts::TAU * j as f64 / n as f64).cos()).collect();
    v.sort_by(f64::total_cmp);
    v
}

#[test]
fn ring_laplacian_lowest_eigenvalues_with_their_multiplicities() {
    // A dense low spectrum of degenerate pairs (the phonons of a ring).
    let n = 3000;
    let a = ring(n);
    let exact = ring_spectrum(n);
    for method in METHODS {
        for k in [9, 20] {
            let s = lowest_eigenpairs(&a, k, &with(method)).unwrap();
            assert!(s.converged, "{method:?}: {} iterations, residuals {:?}", s.iterations, s.residuals);
            assert_eq!(s.values.len(), k);
            for (j, (got, want)) in s.values.iter().zip(&exact).enumerate() {
                assert!((got - want).abs() < 1e-11, "{method:?}, eigenvalue {j}: {got} vs {want}");
            }
            // The degenerate pairs are both found, with orthonormal vectors that are eigenvectors.
            let v = &s.vectors;
            let g = v.transpose() * v;
            for i in 0..k {
                for j in 0..k {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((g[(i, j)] - want).abs() < 1e-10, "{method:?}: V^T V ({i}, {j}) = {}", g[(i, j)]);
                }
                assert!(s.residuals[i] <= 1e-10 * s.scale, "{method:?}: residual {} of pair {i}", s.residuals[i]);
            }
        }
    }
}

#[test]
fn indefinite_matrix_lowest_eigenvalues() {
    // 1 - ring Laplacian: eigenvalues 2 cos(2 pi j / n) - 1, lowest -3 (j = n/2).
    let n = 400;
    let mut t = Vec::new();
    for i in 0..n {
        t.push(Triplet::new(i, i, -1.0));
        t.push(Triplet::new(i, (i + 1) % n, 1.0));
        t.push(Triplet::new((i + 1) % n, i, 1.0));
    }
    let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
    let mut exact: Vec<f64> = (0..n).map(|j| 2.0 * (std::f64::consts::TAU * j as f64 / n as f64).cos() - 1.0).collect();
    exact.sort_by(f64::total_cmp);
    for method in METHODS {
        let s = lowest_eigenpairs(&a, 5, &with(method)).unwrap();
        assert!(s.converged, "{method:?}");
        assert!(s.shift < exact[0]);
        for (got, want) in s.values.iter().zip(&exact) {
            assert!((got - want).abs() < 1e-11, "{method:?}: {got} vs {want}");
        }
    }
}

#[test]
fn zero_counts_of_a_disconnected_graph() {
    // Four disjoint rings: the Laplacian has exactly four zero eigenvalues.
    let a = rings(4, 500);
    for method in METHODS {
        let (count, spec) = count_lowest_zeros(&a, 2, 1e-10, 1e3, &with(method)).unwrap();
        assert_eq!(count.count, 4, "{method:?}: {:?}", spec.values);
        assert!(count.clear);
    }
}

#[test]
fn a_zero_eigenvalue_of_higher_multiplicity_than_the_lanczos_block() {
    // 40 disjoint rings: 40 exact zeros, ten times the Lanczos block of 4 vectors, which sees at
    // most 4 copies of an eigenvalue per cycle. The 20 lowest are all zeros, and the count finds
    // all 40 with the gap to 2 - 2 cos(2 pi / 100).
    let (r, n) = (40, 100);
    let a = rings(r, n);
    let first = 2.0 - 2.0 * (std::f64::consts::TAU / n as f64).cos();
    for method in METHODS {
        let s = lowest_eigenpairs(&a, 20, &with(method)).unwrap();
        assert!(s.converged, "{method:?}");
        assert!(s.values.iter().all(|v| v.abs() < 1e-12), "{method:?}: {:?}", s.values);
        let (count, spec) = count_lowest_zeros(&a, 4, 1e-10, 1e3, &with(method)).unwrap();
        assert_eq!(count.count, r, "{method:?}: {:?}", spec.values);
        assert!((spec.values[r] - first).abs() < 1e-11, "{method:?}: first nonzero {} vs {first}", spec.values[r]);
    }
}

#[test]
fn outer_gram_matches_the_dense_product() {
    let mut t = Vec::new();
    let mut s = 1u64;
    for i in 0..40 {
        for _ in 0..3 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            t.push(Triplet::new(i, (s >> 33) as usize % 60, ((s >> 11) % 1000) as f64 / 500.0 - 1.0));
        }
    }
    let r = SparseColMat::try_new_from_triplets(40, 60, &t).unwrap();
    let rrt = sparse_outer_gram(&r).unwrap().to_dense();
    let d = r.to_dense();
    let want = &d * d.transpose();
    for i in 0..40 {
        for j in 0..40 {
            assert!((rrt[(i, j)] - want[(i, j)]).abs() < 1e-13);
        }
    }
}
