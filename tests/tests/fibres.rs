//! A diluted bond-bending network, written as a user would from the README: the triangular
//! lattice in a periodic box, each bond kept with probability p, bars along the bonds and a
//! bending term at every node where a fibre runs straight through (both bonds along one lattice
//! line present), in the constraint language (a `model` configuration) and again as num-dual
//! closures. The counts and verdicts of both agree, and obey what holds exactly for any sample:
//! Maxwell-Calladine, Maxwell's count below p = 2/3 without bending, bending never freeing a
//! mode, and the counts independent of the bending stiffness.

use num_dual::DualNum;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions};
use rigidity_core::constraint::dual::DynFnSet;
use rigidity_core::system::motions::translations;
use rigidity_core::System;
use rigidity_models::{build_system, Configuration};
use serde_json::{json, Value};

/// A point and the image shift it is read at, relative to the constraint's first point's cell.
type Site = (usize, [i32; 2]);

/// The diluted lattice: L x L points, the bonds kept and the bending triples.
struct Network {
    l: usize,
    positions: Vec<[f64; 2]>,
    bonds: Vec<[Site; 2]>,
    bends: Vec<[Site; 3]>,
}

const H: f64 = 0.866_025_403_784_438_6; // sqrt(3) / 2

impl Network {
    /// Point (i, j) at ((i + j / 2) mod L, j sqrt(3) / 2); L even, so rows close over the box.
    fn new(l: usize, p: f64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let li = l as i64;
        let (lx, ly) = (l as f64, l as f64 * H);
        let idx = |i: i64, j: i64| (i.rem_euclid(li) + li * j.rem_euclid(li)) as usize;
        let at = |i: i64, j: i64| {
            [(i as f64 + 0.5 * j as f64).rem_euclid(lx), (j as f64 * H).rem_euclid(ly)]
        };
        let positions: Vec<[f64; 2]> = (0..li * li).map(|k| at(k % li, k / li)).collect();
        // Lattice point (i, j) as the image that sits at `want` (a lattice vector away from a
        // point read at its own position).
        let site = |i: i64, j: i64, want: [f64; 2]| -> Site {
            let p = at(i, j);
            let s =
                [((want[0] - p[0]) / lx).round() as i32, ((want[1] - p[1]) / ly).round() as i32];
            (idx(i, j), s)
        };
        let dirs: [(i64, i64); 3] = [(1, 0), (0, 1), (-1, 1)];
        let step = |(di, dj): (i64, i64)| [di as f64 + 0.5 * dj as f64, dj as f64 * H];
        let mut kept = std::collections::HashSet::new();
        let mut bonds = Vec::new();
        for k in 0..li * li {
            let (i, j) = (k % li, k / li);
            let x = at(i, j);
            for (d, &(di, dj)) in dirs.iter().enumerate() {
                if rng.random::<f64>() < p {
                    kept.insert((idx(i, j), d));
                    let e = step((di, dj));
                    bonds.push([
                        (idx(i, j), [0, 0]),
                        site(i + di, j + dj, [x[0] + e[0], x[1] + e[1]]),
                    ]);
                }
            }
        }
        let mut bends = Vec::new();
        for k in 0..li * li {
            let (i, j) = (k % li, k / li);
            let x = at(i, j);
            for (d, &(di, dj)) in dirs.iter().enumerate() {
                if kept.contains(&(idx(i - di, j - dj), d)) && kept.contains(&(idx(i, j), d)) {
                    let e = step((di, dj));
                    bends.push([
                        site(i - di, j - dj, [x[0] - e[0], x[1] - e[1]]),
                        (idx(i, j), [0, 0]),
                        site(i + di, j + dj, [x[0] + e[0], x[1] + e[1]]),
                    ]);
                }
            }
        }
        Self { l, positions, bonds, bends }
    }

    /// The image of a site: its position plus its shift in box lengths.
    fn image(&self, s: Site) -> [f64; 2] {
        let p = self.positions[s.0];
        [p[0] + s.1[0] as f64 * self.l as f64, p[1] + s.1[1] as f64 * self.l as f64 * H]
    }

    /// The network as a `model` configuration: bars, and bending with stiffness `kappa` (none
    /// when `kappa` is 0).
    fn configuration(&self, kappa: f64) -> Value {
        let entry = |s: Site| json!([s.0, s.1[0], s.1[1]]);
        let mut families = vec![json!({
            "function": "bar", "name": "bonds",
            "stencils": self.bonds.iter().map(|b| json!([entry(b[0]), entry(b[1])])).collect::<Vec<_>>(),
            "params": {"l0": 1.0},
        })];
        if kappa > 0.0 && !self.bends.is_empty() {
            families.push(json!({
                "function": "bend", "name": "bending",
                "stencils": self.bends.iter().map(|b| json!([entry(b[0]), entry(b[1]), entry(b[2])])).collect::<Vec<_>>(),
                "params": {"kappa": kappa},
            }));
        }
        json!({
            "format": "rigidity/1", "kind": "model",
            "source": [
                "fn bar(a: Point, b: Point, #[param] l0: f64) -> f64 { norm(b - a) - l0 }",
                "fn bend(a: Point, b: Point, c: Point, #[param] kappa: f64) -> f64 { sqrt(kappa) * angle(b - a, c - b) }"
            ],
            "box": {"lx": self.l as f64, "ly": self.l as f64 * H, "gamma": 0.0},
            "positions": self.positions,
            "constraints": families,
        })
    }

    /// The same network as num-dual closures over the points' coordinates, the image shifts
    /// applied by hand; the two translations declared as its trivial motions.
    fn closures(&self, kappa: f64) -> System {
        let n = self.positions.len();
        let coords: Vec<f64> = self.positions.iter().flatten().copied().collect();
        let offset = |s: Site| {
            let (p, q) = (self.positions[s.0], self.image(s));
            [q[0] - p[0], q[1] - p[1]]
        };
        let stencil = |ss: &[Site]| ss.iter().flat_map(|s| [2 * s.0, 2 * s.0 + 1]).collect();
        let shift: Vec<Vec<[f64; 2]>> =
            self.bonds.iter().map(|b| b.iter().map(|&s| offset(s)).collect()).collect();
        let bars =
            DynFnSet::new("bonds", self.bonds.iter().map(|b| stencil(b)).collect(), move |a, q| {
                let x = |k: usize, d: usize| q[2 * k + d].clone() + shift[a][k][d];
                let (dx, dy) = (x(1, 0) - x(0, 0), x(1, 1) - x(0, 1));
                (dx.clone() * dx + dy.clone() * dy).sqrt() - 1.0
            });
        let mut b = System::builder(coords, 2).constraints(bars);
        if kappa > 0.0 && !self.bends.is_empty() {
            let shift: Vec<Vec<[f64; 2]>> =
                self.bends.iter().map(|t| t.iter().map(|&s| offset(s)).collect()).collect();
            let c = kappa.sqrt();
            let stencils = self.bends.iter().map(|t| stencil(t)).collect();
            b = b.constraints(DynFnSet::new("bending", stencils, move |a, q| {
                let x = |k: usize, d: usize| q[2 * k + d].clone() + shift[a][k][d];
                let (ux, uy) = (x(1, 0) - x(0, 0), x(1, 1) - x(0, 1));
                let (vx, vy) = (x(2, 0) - x(1, 0), x(2, 1) - x(1, 1));
                let cross = ux.clone() * vy.clone() - uy.clone() * vx.clone();
                let dot = ux.clone() * vx.clone() + uy.clone() * vy.clone();
                let norms = ((ux.clone() * ux + uy.clone() * uy)
                    * (vx.clone() * vx + vy.clone() * vy))
                    .sqrt();
                // The signed angle in the half-angle form 2 atan(c / (|u| |v| + d)), well
                // conditioned away from antiparallel.
                (cross / (norms + dot)).atan() * (2.0 * c)
            }));
        }
        let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
        b.trivial_motions(translations(n, 2, &dof, 2 * n)).build().unwrap()
    }
}

fn analysed(mut system: System) -> Analysis {
    let a = analyze(&mut system, &AnalysisOptions::default()).unwrap();
    assert!(a.counts.maxwell_calladine(), "Maxwell-Calladine fails");
    a
}

fn from_file(doc: &Value) -> Analysis {
    let cfg = Configuration::from_value(doc).unwrap();
    analysed(build_system(&cfg).unwrap().system)
}

/// (N0, N_s, nontrivial zero modes, first-order rigid).
fn counts(a: &Analysis) -> (usize, usize, usize, bool) {
    let c = &a.counts;
    (
        c.rigidity.count,
        c.self_stress.count,
        c.nontrivial,
        a.second_order.verdict == Verdict::FirstOrderRigid,
    )
}

#[test]
fn a_diluted_bond_bending_network_is_analysed_alike_from_its_file_and_from_closures() {
    let l = 6;
    for (p, seed) in [(1.0, 0), (0.9, 1), (0.75, 2), (0.6, 3), (0.5, 4), (0.5, 5)] {
        let net = Network::new(l, p, seed);
        let (n_dof, m) = (2 * l * l, net.bonds.len());
        let bars = from_file(&net.configuration(0.0));
        let bent = from_file(&net.configuration(1.0));
        let soft = from_file(&net.configuration(0.01));
        let what = format!("p = {p}, seed {seed}: {} bonds, {} bends", m, net.bends.len());
        // The language and the closures: the same counts and verdicts, with and without bending.
        assert_eq!(counts(&bars), counts(&analysed(net.closures(0.0))), "{what}, bars");
        assert_eq!(counts(&bent), counts(&analysed(net.closures(1.0))), "{what}, bending");
        // Maxwell's count: with fewer bars than dofs less the two translations, a nontrivial
        // zero mode must exist.
        if m + 2 < n_dof {
            assert!(bars.counts.nontrivial >= n_dof - 2 - m, "{what}");
            assert_ne!(bars.second_order.verdict, Verdict::FirstOrderRigid, "{what}");
        }
        // Bending adds constraints: it can only remove zero modes; its stiffness does not count.
        assert!(bent.counts.rigidity.count <= bars.counts.rigidity.count, "{what}");
        assert_eq!(counts(&soft), counts(&bent), "{what}, kappa 0.01 against 1");
        // Nontrivial N0 = 0 is first-order rigidity, in either network.
        for a in [&bars, &bent] {
            assert_eq!(a.counts.nontrivial == 0, counts(a).3, "{what}");
        }
    }
    // The full triangular lattice is rigid on bars alone (3 bonds per point against 2 dofs).
    let full = from_file(&Network::new(l, 1.0, 0).configuration(0.0));
    assert_eq!(counts(&full), (2, l * l + 2, 0, true));
}
