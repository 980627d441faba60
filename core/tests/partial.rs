//! Lowest eigenpairs by shift-invert block Lanczos and subspace iteration, against spectra known
//! in closed form: every test runs each method.

use faer::sparse::{SparseColMat, Triplet};
use rigidity_core::analysis::modes::count_zeros_by_inertia;
use rigidity_core::linalg::eigen::{
    sparse_times_dense, sparse_times_vec, symmetric_times_dense, symmetric_times_vec,
};
use rigidity_core::linalg::partial::{
    count_lowest_zeros, lowest_eigenpairs, null_space, NullSpectrum, PartialMethod, PartialOptions,
};
use rigidity_core::linalg::sparse::sparse_outer_gram;

const METHODS: [PartialMethod; 3] =
    [PartialMethod::Auto, PartialMethod::Lanczos, PartialMethod::SubspaceIteration];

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
    let mut v: Vec<f64> =
        (0..n).map(|j| 2.0 - 2.0 * (std::f64::consts::TAU * j as f64 / n as f64).cos()).collect();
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
            assert!(
                s.converged,
                "{method:?}: {} iterations, residuals {:?}",
                s.iterations, s.residuals
            );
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
                    assert!(
                        (g[(i, j)] - want).abs() < 1e-10,
                        "{method:?}: V^T V ({i}, {j}) = {}",
                        g[(i, j)]
                    );
                }
                assert!(
                    s.residuals[i] <= 1e-10 * s.scale,
                    "{method:?}: residual {} of pair {i}",
                    s.residuals[i]
                );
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
    let mut exact: Vec<f64> =
        (0..n).map(|j| 2.0 * (std::f64::consts::TAU * j as f64 / n as f64).cos() - 1.0).collect();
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
        assert!(
            (spec.values[r] - first).abs() < 1e-11,
            "{method:?}: first nonzero {} vs {first}",
            spec.values[r]
        );
    }
}

#[test]
fn zeros_counted_by_inertia_agree_with_the_eigenpairs_and_bound_the_gap() {
    // 300 rings of 20: 300 exact zeros, the first nonzero eigenvalue 2 - 2 cos(2 pi / 20).
    let (r, n) = (300, 20);
    let a = rings(r, n);
    let first = 2.0 - 2.0 * (std::f64::consts::TAU / n as f64).cos();
    let z = count_zeros_by_inertia(&a, 1e-10, 1e3).unwrap().unwrap();
    assert_eq!((z.count, z.bracketed, z.clear), (r, true, true), "{z:?}");
    // The bracket is a true one: the zeros (rounding, ~1e-15) below it, the first nonzero above.
    let (lo, hi) = (z.largest_zero.unwrap(), z.smallest_nonzero.unwrap());
    assert!((1e-14..=1e-10).contains(&lo) && (1e-10..=first).contains(&hi), "{z:?}");
    assert!((z.gap.unwrap() - hi / lo).abs() <= 1e-9 * hi / lo);
    // The same count as the eigenpairs give, on a smaller instance.
    let b = rings(40, 100);
    let (eig, _) = count_lowest_zeros(&b, 4, 1e-10, 1e3, &PartialOptions::default()).unwrap();
    let by_inertia = count_zeros_by_inertia(&b, 1e-10, 1e3).unwrap().unwrap();
    assert_eq!((eig.count, eig.clear), (by_inertia.count, by_inertia.clear));
}

#[test]
fn an_eigenvalue_near_the_tolerance_narrows_the_inertia_bracket() {
    // Eigenvalues 0, 0, 2e-11 (below the tolerance 1e-10), 1e-8, 1, 2: c = 3, every zero below
    // 1e-10 (the count drops a decade lower), the rest at or above the bracket's top, which can
    // be no higher than 1e-8. Its ratio, at most 1e2, is below the clear ratio 1e3.
    let d = [0.0, 0.0, 2e-11, 1e-8, 1.0, 2.0];
    let t: Vec<Triplet<usize, usize, f64>> =
        d.iter().enumerate().map(|(i, &v)| Triplet::new(i, i, v)).collect();
    let a = SparseColMat::try_new_from_triplets(d.len(), d.len(), &t).unwrap();
    let z = count_zeros_by_inertia(&a, 1e-10, 1e3).unwrap().unwrap();
    assert_eq!(z.count, 3, "{z:?}");
    assert!(!z.clear, "{z:?}");
    let (lo, hi) = (z.largest_zero.unwrap(), z.smallest_nonzero.unwrap());
    assert!((2e-11..=1.25e-10).contains(&lo) && (1e-10..=1e-8).contains(&hi), "{z:?}");
}

#[test]
fn outer_gram_matches_the_dense_product() {
    let mut t = Vec::new();
    let mut s = 1u64;
    for i in 0..40 {
        for _ in 0..3 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            t.push(Triplet::new(
                i,
                (s >> 33) as usize % 60,
                ((s >> 11) % 1000) as f64 / 500.0 - 1.0,
            ));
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

#[test]
fn a_few_negative_eigenvalues_below_a_large_null_space() {
    // A prestress matrix's shape: 5 negative eigenvalues (a 6-ring Laplacian minus 3.5: -3.5,
    // -2.5 twice, -0.5 twice; its sixth is +0.5), 301 exact zeros (300 empty rows and the big
    // ring's constant), and a dense positive spectrum starting just above zero (a ring of 4000
    // points: 2 - 2 cos(2 pi j / 4000) ~ 2.5e-6 j^2). The 20 lowest are the 5 negatives and 15
    // zeros. Seen from a shift below -3.5, every zero and the whole bottom of the ring map to
    // nearly one value of T; the second shift, just below zero, separates them. Rows interleaved
    // by a fixed permutation.
    let (big, empty) = (4000, 300);
    let n = 6 + empty + big;
    let perm: Vec<usize> = (0..n).map(|i| (i * 2749) % n).collect();
    assert_eq!(
        {
            let mut p = perm.clone();
            p.sort();
            p.dedup();
            p.len()
        },
        n
    );
    let mut t = Vec::new();
    let mut edge = |p: usize, q: usize| {
        t.push(Triplet::new(perm[p], perm[p], 1.0));
        t.push(Triplet::new(perm[q], perm[q], 1.0));
        t.push(Triplet::new(perm[p], perm[q], -1.0));
        t.push(Triplet::new(perm[q], perm[p], -1.0));
    };
    for i in 0..6 {
        edge(i, (i + 1) % 6);
    }
    let base = 6 + empty;
    for i in 0..big {
        edge(base + i, base + (i + 1) % big);
    }
    for i in 0..6 {
        t.push(Triplet::new(perm[i], perm[i], -3.5));
    }
    let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
    let mut exact: Vec<f64> =
        (0..6).map(|j| 2.0 - 2.0 * (std::f64::consts::TAU * j as f64 / 6.0).cos() - 3.5).collect();
    exact.extend(std::iter::repeat_n(0.0, empty));
    exact.extend(ring_spectrum(big));
    exact.sort_by(f64::total_cmp);
    for method in METHODS {
        let s = lowest_eigenpairs(&a, 20, &with(method)).unwrap();
        assert!(s.converged, "{method:?}: {} solves, {:?}", s.solves, s.values);
        let inertia = s
            .inertia
            .expect("an indefinite matrix with fewer than k eigenvalues below the first shift");
        assert_eq!(inertia.below, 5, "{method:?}: eigenvalues below {}", inertia.shift);
        for (j, (got, want)) in s.values.iter().zip(&exact).enumerate() {
            assert!((got - want).abs() < 1e-10, "{method:?}, eigenvalue {j}: {got} vs {want}");
        }
        let g = s.vectors.transpose() * &s.vectors;
        for i in 0..20 {
            for j in 0..20 {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (g[(i, j)] - want).abs() < 1e-9,
                    "{method:?}: V^T V ({i}, {j}) = {}",
                    g[(i, j)]
                );
            }
            assert!(
                s.residuals[i] <= 1e-10 * s.scale,
                "{method:?}: residual {} of pair {i}",
                s.residuals[i]
            );
        }
    }
}

/// The Dirichlet Laplacian of an s x s grid: eigenvalues (2 - 2 cos(pi a / (s + 1))) + (2 - 2
/// cos(pi b / (s + 1))), a, b = 1..s.
fn grid(s: usize) -> (SparseColMat<usize, f64>, Vec<f64>) {
    let idx = |i: usize, j: usize| i * s + j;
    let mut t = Vec::new();
    for i in 0..s {
        for j in 0..s {
            t.push(Triplet::new(idx(i, j), idx(i, j), 4.0));
            if i + 1 < s {
                t.push(Triplet::new(idx(i, j), idx(i + 1, j), -1.0));
                t.push(Triplet::new(idx(i + 1, j), idx(i, j), -1.0));
            }
            if j + 1 < s {
                t.push(Triplet::new(idx(i, j), idx(i, j + 1), -1.0));
                t.push(Triplet::new(idx(i, j + 1), idx(i, j), -1.0));
            }
        }
    }
    let w = |a: usize| 2.0 - 2.0 * (std::f64::consts::PI * a as f64 / (s + 1) as f64).cos();
    let mut exact: Vec<f64> = (1..=s).flat_map(|a| (1..=s).map(move |b| w(a) + w(b))).collect();
    exact.sort_by(f64::total_cmp);
    (SparseColMat::try_new_from_triplets(s * s, s * s, &t).unwrap(), exact)
}

#[test]
fn ldlt_inertia_counts_the_eigenvalues_below_the_shift_and_solves() {
    use rigidity_core::linalg::ldlt::ShiftedLdlt;
    // A 1D ring (a simplicial factor) and a 200 x 200 grid (supernodal), at shifts between
    // eigenvalues across the spectrum.
    let mut cases = vec![(ring(500), ring_spectrum(500)), grid(200)];
    for (a, exact) in cases.drain(..) {
        let n = a.nrows();
        let mut ldlt = ShiftedLdlt::new(&a, 8.0).unwrap();
        for q in [0.003, 0.1, 0.37, 0.5, 0.81] {
            // Midway between two neighbouring distinct eigenvalues near the q-th quantile.
            let mut i = (q * n as f64) as usize;
            while exact[i + 1] - exact[i] < 1e-6 {
                i += 1;
            }
            let sigma = 0.5 * (exact[i] + exact[i + 1]);
            let f = ldlt
                .factor(sigma)
                .unwrap_or_else(|| panic!("n = {n}: no factorisation at {sigma}"));
            assert_eq!(f.below, i + 1, "n = {n}, sigma = {sigma}");
            // (A - sigma I) x = b.
            let b = faer::Mat::from_fn(n, 2, |r, c| ((r * 7 + c * 3) % 11) as f64 - 5.0);
            let x = f.solve(&b);
            let ax = &a * &x - sigma * &x;
            let err = (&ax - &b).norm_l2() / b.norm_l2();
            let gap = (exact[i + 1] - exact[i]).min(1.0);
            assert!(err < 1e-9 / gap, "n = {n}, sigma = {sigma}: relative residual {err:e}");
        }
    }
}

/// Disjoint rings of the given sizes (the Laplacian of each).
fn rings_of(sizes: &[usize]) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    let mut base = 0;
    for &n in sizes {
        for i in 0..n {
            let (p, q) = (base + i, base + (i + 1) % n);
            t.push(Triplet::new(p, p, 2.0));
            t.push(Triplet::new(p, q, -1.0));
            t.push(Triplet::new(q, p, -1.0));
        }
        base += n;
    }
    SparseColMat::try_new_from_triplets(base, base, &t).unwrap()
}

#[test]
fn a_zero_cluster_larger_than_the_block_and_smaller_than_k() {
    // 12 rings of 200 to 310 points: 12 exact zeros (three times the Lanczos block, fewer than
    // the 20 wanted), then each ring's lowest phonon 2 - 2 cos(2 pi / n) twice, largest ring
    // first. The Hessian of a large network looks like this: a few zero modes below a dense
    // positive spectrum. Every method must return the 12 zeros and the 4 lowest phonon pairs.
    let sizes: Vec<usize> = (0..12).map(|r| 200 + 10 * r).collect();
    let a = rings_of(&sizes);
    let mut exact = vec![0.0; 12];
    let mut phonons: Vec<f64> = sizes
        .iter()
        .flat_map(|&n| [2.0 - 2.0 * (std::f64::consts::TAU / n as f64).cos(); 2])
        .collect();
    phonons.sort_by(f64::total_cmp);
    exact.extend(&phonons[..8]);
    for method in METHODS {
        let s = lowest_eigenpairs(&a, 20, &with(method)).unwrap();
        assert!(s.converged, "{method:?}");
        for (j, (got, want)) in s.values.iter().zip(&exact).enumerate() {
            assert!((got - want).abs() < 1e-11, "{method:?}, eigenvalue {j}: {got} vs {want}");
        }
    }
}

#[test]
fn a_null_space_larger_than_k_just_below_soft_modes() {
    // 25 rings of 40 points and one of 2500: 26 exact zeros, then the large ring's phonon pair
    // at 2 - 2 cos(2 pi / 2500) = 6.3e-6 (3.2e-6 of the scale 2), then 0.025. A floppy network's
    // Hessian at 10^6 vertices looks like this: more zero modes than the 20 wanted, soft modes
    // just above them. The lowest 20 are all zeros, and a shift close to zero separates them
    // from the soft pair within a few blocks.
    let mut sizes = vec![40; 25];
    sizes.push(2500);
    let a = rings_of(&sizes);
    for method in METHODS {
        let s = lowest_eigenpairs(&a, 20, &with(method)).unwrap();
        assert!(s.converged, "{method:?}: {} solves, {:?}", s.solves, s.values);
        assert!(s.values.iter().all(|v| v.abs() < 1e-12), "{method:?}: {:?}", s.values);
        // From -1e-6 of the scale the zeros separate from the soft pair in the ratio 0.24 a
        // block, against 0.003 from the first shift.
        let far = lowest_eigenpairs(&a, 20, &PartialOptions { shift: Some(-2e-6), ..with(method) })
            .unwrap();
        assert!(
            far.converged && far.values.iter().all(|v| v.abs() < 1e-12),
            "{method:?} from -2e-6: {:?}",
            far.values
        );
        assert!(
            s.solves < far.solves,
            "{method:?}: {} solves from the first shift, {} from -2e-6",
            s.solves,
            far.solves
        );
    }
}

#[test]
fn symmetric_products_are_the_general_products_bit_for_bit() {
    // An exactly symmetric matrix with irregular columns, over more rows than one parallel task
    // takes, times blocks of the widths the eigensolvers use (and others): the row gathers sum in
    // the order of the general product, so the bits agree.
    let n = 20_011;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut t = Vec::new();
    for i in 0..n {
        t.push(Triplet::new(i, i, 1.0 + (next() % 1000) as f64 / 7.0));
        for _ in 0..(next() % 6) {
            let j = (next() % n as u64) as usize;
            let v = (next() % 2001) as f64 / 1000.0 - 1.0;
            if j != i {
                t.push(Triplet::new(i, j, v));
                t.push(Triplet::new(j, i, v));
            }
        }
    }
    let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
    for p in [1, 3, 4, 8, 11, 16, 17, 28] {
        let b = faer::Mat::from_fn(n, p, |_, _| (next() % 100_003) as f64 / 100_003.0 - 0.5);
        let (fast, plain) =
            (symmetric_times_dense(&a, b.as_ref()), sparse_times_dense(&a, b.as_ref()));
        // The same B read through a view whose columns are strided (a transposed row-major copy).
        let row_major = faer::Mat::from_fn(p, n, |c, i| b[(i, c)]);
        let strided = symmetric_times_dense(&a, row_major.transpose());
        for c in 0..p {
            for i in 0..n {
                assert_eq!(
                    fast[(i, c)].to_bits(),
                    plain[(i, c)].to_bits(),
                    "row {i}, column {c} of {p}"
                );
                assert_eq!(
                    strided[(i, c)].to_bits(),
                    plain[(i, c)].to_bits(),
                    "row {i}, column {c} of {p}, strided"
                );
            }
        }
    }
    let x: Vec<f64> = (0..n).map(|_| (next() % 1000) as f64 - 500.0).collect();
    let (fast, plain) = (symmetric_times_vec(&a, &x), sparse_times_vec(&a, &x));
    assert!(fast.iter().zip(&plain).all(|(u, v)| u.to_bits() == v.to_bits()));
}

#[test]
fn the_lowest_eigenvalue_alone_of_an_indefinite_matrix() {
    // k = 1 (the prestress matrix's lowest eigenvalue in a large analysis): the shift goes just
    // below a converged Lanczos estimate, and the factorisation there proves that nothing lies
    // lower. Rings Laplacians on 6 points minus 3.5 (eigenvalues -3.5 once, the lowest, then
    // -2.5 twice, -0.5 twice, 0.5), once or twice (an exact double lowest eigenvalue), beside a
    // ring on 3000 points minus 2.25 (from -2.25 up, in pairs 4.4e-6 apart at the bottom) and 200
    // empty rows.
    for copies in [1, 2] {
        let (big, empty) = (3000, 200);
        let n = 6 * copies + empty + big;
        let perm: Vec<usize> = (0..n).map(|i| (i * 1553) % n).collect();
        assert_eq!(
            {
                let mut p = perm.clone();
                p.sort();
                p.dedup();
                p.len()
            },
            n
        );
        let mut t = Vec::new();
        let edge = |t: &mut Vec<Triplet<usize, usize, f64>>, p: usize, q: usize| {
            t.push(Triplet::new(perm[p], perm[p], 1.0));
            t.push(Triplet::new(perm[q], perm[q], 1.0));
            t.push(Triplet::new(perm[p], perm[q], -1.0));
            t.push(Triplet::new(perm[q], perm[p], -1.0));
        };
        for c in 0..copies {
            for i in 0..6 {
                edge(&mut t, 6 * c + i, 6 * c + (i + 1) % 6);
                t.push(Triplet::new(perm[6 * c + i], perm[6 * c + i], -3.5));
            }
        }
        let base = 6 * copies + empty;
        for i in 0..big {
            edge(&mut t, base + i, base + (i + 1) % big);
            t.push(Triplet::new(perm[base + i], perm[base + i], -2.25));
        }
        let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
        let want = -3.5;
        for method in METHODS {
            let s = lowest_eigenpairs(&a, 1, &with(method)).unwrap();
            assert!(
                s.converged,
                "{method:?} ({copies} copies): {} solves, {:?}",
                s.solves, s.values
            );
            assert!(
                (s.values[0] - want).abs() < 1e-10,
                "{method:?} ({copies} copies): {} vs {want}",
                s.values[0]
            );
            assert!(
                s.residuals[0] <= 1e-10 * s.scale,
                "{method:?} ({copies} copies): residual {}",
                s.residuals[0]
            );
            let ax = sparse_times_dense(&a, s.vectors.as_ref());
            let r =
                (0..n).map(|i| (ax[(i, 0)] - want * s.vectors[(i, 0)]).powi(2)).sum::<f64>().sqrt();
            assert!(r < 1e-8, "{method:?} ({copies} copies): |A x - lambda x| = {r}");
        }
    }
}

/// The null space of `rings_of(sizes)`: the normalised indicator of each ring.
fn ring_indicators(sizes: &[usize]) -> faer::Mat<f64> {
    let n: usize = sizes.iter().sum();
    let mut out = faer::Mat::zeros(n, sizes.len());
    let mut base = 0;
    for (k, &s) in sizes.iter().enumerate() {
        for i in 0..s {
            out[(base + i, k)] = 1.0 / (s as f64).sqrt();
        }
        base += s;
    }
    out
}

fn null_spectrum_of_rings(sizes: &[usize], dim: usize) -> NullSpectrum {
    let smallest = sizes.iter().map(|&n| ring_spectrum(n)[2]).fold(f64::INFINITY, f64::min);
    NullSpectrum {
        dim,
        tolerance: 1e-10,
        largest_zero: 1e-15,
        smallest_nonzero: smallest,
        largest: 4.0,
    }
}

#[test]
fn the_null_space_of_disjoint_rings_is_their_indicators() {
    // Seven rings: a seven-dimensional null space spanned by the rings' indicators, below each
    // ring's phonons 2 - 2 cos(2 pi / n). The first indicator is given as known: the basis
    // returned is the other six, orthogonal to it, and with it spans the indicators exactly.
    let sizes = [40, 57, 63, 80, 95, 101, 120];
    let a = rings_of(&sizes);
    let exact = ring_indicators(&sizes);
    let known = exact.subcols(0, 1);
    let spec = null_spectrum_of_rings(&sizes, sizes.len());
    let q = null_space(&a, &spec, known, 7).expect("a clear gap converges");
    assert_eq!(q.ncols(), sizes.len() - 1);
    let gram = q.transpose() * &q;
    let along_known = known.transpose() * &q;
    for i in 0..q.ncols() {
        assert!(along_known[(0, i)].abs() < 1e-13);
        for j in 0..q.ncols() {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((gram[(i, j)] - want).abs() < 1e-13, "Q^T Q ({i}, {j}) = {}", gram[(i, j)]);
        }
    }
    // The projector onto [known | Q] is the projector onto the indicators.
    let both = faer::Mat::from_fn(a.nrows(), sizes.len(), |i, j| {
        if j == 0 {
            known[(i, 0)]
        } else {
            q[(i, j - 1)]
        }
    });
    let diff = &both * both.transpose() - &exact * exact.transpose();
    let err = diff.norm_max();
    assert!(err < 1e-12, "projectors differ by {err:e}");
}

#[test]
fn a_null_space_is_refused_where_the_spectrum_does_not_bear_it_out() {
    let sizes = [30, 50];
    let a = rings_of(&sizes);
    let none = faer::Mat::<f64>::zeros(a.nrows(), 0);
    // A third zero that is not there: the basis has a direction with |A q| of order the phonons.
    let claimed = null_spectrum_of_rings(&sizes, 3);
    assert!(null_space(&a, &claimed, none.as_ref(), 1).is_none());
    // A gap too narrow to converge in the steps allowed.
    let blurred = NullSpectrum { largest_zero: 1e-3, smallest_nonzero: 2e-3, ..claimed };
    assert!(null_space(&a, &blurred, none.as_ref(), 1).is_none());
    // The two zeros that are there.
    let right = null_spectrum_of_rings(&sizes, 2);
    assert_eq!(null_space(&a, &right, none.as_ref(), 1).unwrap().ncols(), 2);
}
