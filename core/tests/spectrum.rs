//! Densities of states and zero counts.

use rigidity_core::analysis::modes::count_zeros;
use rigidity_core::analysis::spectrum::{density_of_states, moving_average};

#[test]
fn equiprobable_bins_hold_equal_counts_and_integrate_to_one() {
    let values: Vec<f64> =
        (1..=3000).map(|i| (i as f64 * 0.37).sin().abs() * 10.0 + 1e-3).collect();
    let dos = density_of_states(&values, 150, 1, 1.0);
    assert_eq!(dos.raw.len(), 150);
    let integral: f64 =
        dos.raw.iter().zip(dos.edges.windows(2)).map(|(d, w)| d * (w[1] - w[0])).sum();
    assert!((integral - 1.0).abs() < 1e-12, "{integral}");
    // Equal counts: density times width is 1/150 in every bin.
    for (d, w) in dos.raw.iter().zip(dos.edges.windows(2)) {
        assert!((d * (w[1] - w[0]) - 1.0 / 150.0).abs() < 1e-12);
    }
    // Non-positive values are not binned.
    let with_zeros: Vec<f64> = values.iter().copied().chain([0.0, -1.0]).collect();
    assert_eq!(density_of_states(&with_zeros, 150, 3, 1.0).count, 3000);
}

#[test]
fn moving_average_is_centred() {
    assert_eq!(moving_average(&[3.0, 0.0, 3.0, 6.0], 3), vec![3.0, 2.0, 3.0, 6.0]);
}

#[test]
fn zero_counts_report_the_gap() {
    let z = count_zeros(&[-1e-14, 3e-13, 2e-3, 5.0], 1e-10, 1e3);
    assert_eq!(z.count, 2);
    assert_eq!(z.largest_zero, Some(3e-13));
    assert_eq!(z.smallest_nonzero, Some(2e-3));
    assert!(z.clear);
    let blurry = count_zeros(&[1e-11, 2e-10], 1e-10, 1e3);
    assert_eq!(blurry.count, 1);
    assert!(!blurry.clear);
}
