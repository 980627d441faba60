//! Trivial motions inferred from the boundary: a system built without declaring them gets the
//! rigid motions its boundary allows, each checked against R; a declared or inferred motion R
//! does not annihilate is an error naming it, and a rigid motion R does not resist but the
//! declared ones leave out is counted for the report's warning.

use num_dual::{Dual2SVec64, DualNum};
use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions};
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::system::PeriodicBox;
use rigidity_core::{Method, System};

/// Bars of rest length `l` in `D` dimensions between the points of `pairs`.
fn bars<const D: usize, const S: usize>(
    pairs: &[(usize, usize)],
    l: f64,
) -> FnSet<impl Fn(usize, [Dual2SVec64<S>; S]) -> Dual2SVec64<S> + Send + Sync, S> {
    let stencils: Vec<[usize; S]> = pairs
        .iter()
        .map(|&(i, j)| std::array::from_fn(|k| if k < D { D * i + k } else { D * j + k - D }))
        .collect();
    FnSet::new("bar", stencils, move |_, q: [Dual2SVec64<S>; S]| {
        let mut s = q[0] * 0.0;
        for k in 0..D {
            let d = q[D + k] - q[k];
            s += d * d;
        }
        s.sqrt() - l
    })
}

fn both(system: &mut System) -> [Analysis; 2] {
    [Method::Dense, Method::Sparse]
        .map(|method| analyze(system, &AnalysisOptions { method, ..Default::default() }).unwrap())
}

#[test]
fn an_octahedron_built_without_declaring_its_motions_is_first_order_rigid() {
    let x = [
        1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0,
    ];
    let pairs: Vec<(usize, usize)> = (0..6)
        .flat_map(|i| (i + 1..6).map(move |j| (i, j)))
        .filter(|&(i, j)| !(i % 2 == 0 && j == i + 1))
        .collect();
    assert_eq!(pairs.len(), 12);
    let mut system = System::builder(x.to_vec(), 3)
        .constraints(bars::<3, 6>(&pairs, 2f64.sqrt()))
        .build()
        .unwrap();
    assert!(!system.trivial_motions_declared());
    for a in both(&mut system) {
        assert_eq!(a.counts.trivial, 6);
        assert_eq!((a.counts.rigidity.count, a.counts.nontrivial), (6, 0));
        assert_eq!(a.second_order.verdict, Verdict::FirstOrderRigid);
    }
}

#[test]
fn a_bar_on_a_line_in_3d_has_five_rigid_motions() {
    let x = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let mut system =
        System::builder(x, 3).constraints(bars::<3, 6>(&[(0, 1)], 1.0)).build().unwrap();
    assert_eq!(system.trivial_motions().len(), 5);
    let a = analyze(&mut system, &AnalysisOptions::default()).unwrap();
    assert_eq!((a.counts.trivial, a.counts.nontrivial), (5, 0));
}

#[test]
fn a_pinned_point_leaves_the_rotations_about_it() {
    // A square of bars with point 0 pinned: the rotation about it, and the square's shear.
    let x = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let ring = [(0, 1), (1, 2), (2, 3), (3, 0)];
    let mut system = System::builder(x, 2)
        .pin_point(0)
        .unwrap()
        .constraints(bars::<2, 4>(&ring, 1.0))
        .build()
        .unwrap();
    assert_eq!(system.trivial_motions().len(), 1);
    for a in both(&mut system) {
        assert_eq!((a.counts.rigidity.count, a.counts.trivial, a.counts.nontrivial), (2, 1, 1));
    }
}

#[test]
fn a_periodic_box_allows_the_translations_and_none_with_a_point_pinned() {
    let x = vec![0.1, 0.2, 0.5, 0.6, 0.9, 0.3];
    let bx = PeriodicBox { lx: 1.0, ly: 1.0, gamma: 0.0, lz: None };
    let mut b = System::builder(x.clone(), 2);
    b.periodic_box(bx);
    let system = b.build().unwrap();
    assert_eq!(system.trivial_motions().len(), 2);
    let mut b = System::builder(x, 2).pin_point(1).unwrap();
    b.periodic_box(bx);
    assert!(b.build().unwrap().trivial_motions().is_empty());
}

/// A point held near x = 1 by a wall, f = x_0 - 1, and a bar to a second point: the wall is
/// not translation invariant along x.
fn walled(declare: Option<Vec<Vec<f64>>>) -> System {
    let x = vec![1.0, 0.0, 2.0, 0.0];
    let wall = FnSet::new("wall", vec![[0]], |_, [x0]: [Dual2SVec64<1>; 1]| x0 - 1.0);
    let b = System::builder(x, 2).constraints(wall).constraints(bars::<2, 4>(&[(0, 1)], 1.0));
    match declare {
        Some(t) => b.trivial_motions(t),
        None => b,
    }
    .build()
    .unwrap()
}

#[test]
fn a_motion_r_does_not_annihilate_is_an_error_naming_it() {
    for method in [Method::Dense, Method::Sparse] {
        let opts = AnalysisOptions { method, ..Default::default() };
        let e = analyze(&mut walled(None), &opts).unwrap_err().to_string();
        assert!(e.contains("trivial motion 0 of 3 is not a zero mode of R"), "{e}");
        assert!(e.contains("inferred from the boundary"), "{e}");
        let x_translation = vec![vec![1.0, 0.0, 1.0, 0.0]];
        let e = analyze(&mut walled(Some(x_translation)), &opts).unwrap_err().to_string();
        assert!(e.contains("trivial motion 0 of 1") && e.contains("declared"), "{e}");
        // With the y translation declared, the wall's system is analysed; the rotation about
        // the bar's midpoint moves point 0 along the wall, which R does not resist either: it
        // is counted as an undeclared rigid motion.
        let y_translation = vec![vec![0.0, 1.0, 0.0, 1.0]];
        let a = analyze(&mut walled(Some(y_translation)), &opts).unwrap();
        assert_eq!((a.counts.trivial, a.counts.nontrivial, a.counts.undeclared_rigid), (1, 1, 1));
    }
}

#[test]
fn a_rigid_motion_left_out_of_the_declared_ones_is_counted() {
    // A triangle declared with its translations only: the rotation, which R does not resist,
    // is then a nontrivial zero mode, and counted as undeclared.
    let x = vec![0.0, 0.0, 1.0, 0.0, 0.5, 0.75f64.sqrt()];
    let t = vec![vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0], vec![0.0, 1.0, 0.0, 1.0, 0.0, 1.0]];
    let mut system = System::builder(x, 2)
        .constraints(bars::<2, 4>(&[(0, 1), (1, 2), (2, 0)], 1.0))
        .trivial_motions(t)
        .build()
        .unwrap();
    for a in both(&mut system) {
        assert_eq!((a.counts.trivial, a.counts.nontrivial, a.counts.undeclared_rigid), (2, 1, 1));
    }
}

#[test]
fn a_zero_mode_maps_back_to_the_points_with_the_pinned_ones_at_rest() {
    // A square with its bottom side held (points 0 and 1 pinned) and no diagonal: one
    // nontrivial zero mode, the top side sliding sideways (points 2 and 3 move along x alike).
    let x = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let sides = bars::<2, 4>(&[(0, 1), (1, 2), (2, 3), (3, 0)], 1.0);
    let b = System::builder(x, 2).pin_point(0).unwrap().pin_point(1).unwrap();
    let mut system = b.constraints(sides).build().unwrap();
    assert_eq!((system.n_points(), system.n_dof()), (4, 4));
    let a = analyze(&mut system, &AnalysisOptions::default()).unwrap();
    assert_eq!((a.counts.trivial, a.counts.nontrivial), (0, 1));
    let z = &a.bases.as_ref().unwrap().nontrivial;
    let mode: Vec<f64> = (0..z.nrows()).map(|i| z[(i, 0)]).collect();
    let p = system.per_point(&mode).unwrap();
    assert_eq!(p[0], [0.0, 0.0]);
    assert_eq!(p[1], [0.0, 0.0]);
    assert!((p[2][0] - p[3][0]).abs() < 1e-12 && p[2][0].abs() > 0.5, "{p:?}");
    assert!(p[2][1].abs() < 1e-12 && p[3][1].abs() < 1e-12, "{p:?}");
    let e = system.per_point(&mode[..3]).unwrap_err().to_string();
    assert!(e.contains("needs 4 entries (one per dof), got 3"), "{e}");
}
