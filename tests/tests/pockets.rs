//! Spring networks below l0* that are rigid (G > 0, one self stress) and yet not second-order
//! rigid: an unstressed pocket, a few vertices whose springs all sit at their rest length inside
//! the stressed network. The self stress (at a minimum, f itself) vanishes there, so P does, and a
//! first-order flex of the pocket is a zero mode of H that no stress detects. These pockets grow
//! in number with N (docs/reproduction.md); here one at 2 x 10^4 vertices, found and then cut out
//! into local coordinates, where the positions are stored a thousand times more finely, polished
//! to 1e-15, and still a mechanism: a property of the network, not a floor of double precision.

use std::collections::{HashMap, VecDeque};

use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_models::generate::{spring_network, Preparation};
use rigidity_models::model::minimize::{minimize, MinimizeOptions};
use rigidity_models::{build_system, Configuration};

/// The network of 10^4 cells, seed 8, l0 = 0.61, minimised (a pocket of three vertices).
fn network() -> Configuration {
    let mut cfg =
        spring_network(&Preparation { cells: 10_000, seed: 8, lloyd: 5, spv: None }, 2.0, 0.61)
            .unwrap();
    let mut model = build_system(&cfg).unwrap();
    let r = minimize(&mut model.system, &MinimizeOptions::default()).unwrap();
    assert!(r.max_force < 1e-12, "{r:?}");
    model.write_positions(&mut cfg);
    cfg
}

/// Spring e's vector from its first end to its second, through its image shift.
fn bond(cfg: &Configuration, e: usize) -> [f64; 2] {
    let (ed, b) = (&cfg.edges[e], cfg.periodic_box.unwrap());
    let s = b.shift(ed.shift[0], ed.shift[1]);
    let x = &cfg.positions;
    [x[2 * ed.j] - x[2 * ed.i] + s[0], x[2 * ed.j + 1] - x[2 * ed.i + 1] + s[1]]
}

/// The vertices within `rings` springs of `core`, unwrapped from core[0] and moved to the origin,
/// as a framework with bars at rest length l0 and its outermost ring pinned.
fn pocket(cfg: &Configuration, core: &[usize], rings: usize) -> Configuration {
    let mut adj: HashMap<usize, Vec<(usize, [f64; 2])>> = HashMap::new();
    for (e, ed) in cfg.edges.iter().enumerate() {
        let d = bond(cfg, e);
        adj.entry(ed.i).or_default().push((ed.j, d));
        adj.entry(ed.j).or_default().push((ed.i, [-d[0], -d[1]]));
    }
    let mut depth: HashMap<usize, usize> = core.iter().map(|&v| (v, 0)).collect();
    let mut queue: VecDeque<usize> = core.iter().copied().collect();
    while let Some(v) = queue.pop_front() {
        if depth[&v] < rings {
            for &(w, _) in &adj[&v] {
                if !depth.contains_key(&w) {
                    depth.insert(w, depth[&v] + 1);
                    queue.push_back(w);
                }
            }
        }
    }
    let mut at: HashMap<usize, [f64; 2]> = HashMap::from([(core[0], [0.0, 0.0])]);
    let mut queue = VecDeque::from([core[0]]);
    let mut order = vec![core[0]];
    while let Some(v) = queue.pop_front() {
        for &(w, d) in &adj[&v] {
            if depth.contains_key(&w) && !at.contains_key(&w) {
                at.insert(w, [at[&v][0] + d[0], at[&v][1] + d[1]]);
                queue.push_back(w);
                order.push(w);
            }
        }
    }
    let index: HashMap<usize, usize> = order.iter().enumerate().map(|(k, &v)| (v, k)).collect();
    let bars: Vec<[usize; 2]> = cfg
        .edges
        .iter()
        .filter(|e| index.contains_key(&e.i) && index.contains_key(&e.j))
        .map(|e| [index[&e.i], index[&e.j]])
        .collect();
    let doc = serde_json::json!({
        "format": "rigidity/1",
        "kind": "framework",
        "positions": order.iter().map(|v| at[v]).collect::<Vec<_>>(),
        "edges": bars,
        "pinned": order.iter().filter(|v| depth[v] == rings).map(|v| index[v]).collect::<Vec<_>>(),
        "params": { "lengths": vec![0.61; bars.len()] },
    });
    Configuration::from_value(&doc).unwrap()
}

#[test]
fn an_unstressed_pocket_is_a_mechanism_of_a_rigid_network_not_a_precision_floor() {
    let cfg = network();
    let mut model = build_system(&cfg).unwrap();
    let opts = AnalysisOptions { method: Method::Sparse, lowest: 12, ..Default::default() };
    let a = analyze(&mut model.system, &opts).unwrap();
    // Rigid: one self stress, G > 0; but two Hessian zeros beyond the translations, and the
    // second-order test finds a flex the stress does not detect.
    assert_eq!(a.counts.self_stress.count, 1);
    assert!(a.shear.unwrap().g > 0.05, "{:?}", a.shear);
    let zeros = a.hessian.values.iter().filter(|l| l.abs() < 1e-10).count();
    assert_eq!(zeros, 4, "{:?}", &a.hessian.values[..6]);
    assert_eq!(a.hessian.values.iter().filter(|l| l.abs() >= 1e-10 && **l < 1e-4).count(), 0);
    assert!(a.hessian.counts_known() && a.hessian.zeros.count == 4 && !a.hessian.zeros.bracketed);
    // Fewer eigenpairs than zeros: the count comes whole from H's inertia, the same.
    let few = AnalysisOptions { lowest: 3, ..opts.clone() };
    let c = analyze(&mut model.system, &few).unwrap();
    assert!(c.hessian.values.iter().all(|l| l.abs() < 1e-10), "{:?}", c.hessian.values);
    assert!(c.hessian.counts_known() && c.hessian.zeros.bracketed, "{:?}", c.hessian.zeros);
    assert_eq!(c.hessian.zeros.count, 4);
    assert_eq!(a.second_order.verdict, Verdict::NotSecondOrderRigid);
    let (w, _) = a.second_order.witness.clone().expect("a witness");
    let loc = a.second_order.witness_localisation.unwrap();
    assert!(loc.points_holding_half <= 4 && loc.participation_ratio < 1e-3, "{loc:?}");
    // The pocket: the vertices holding 99% of the witness, and their springs at rest length to
    // the precision of the coordinates, inside a network stressed at ~1e-2.
    let weight: Vec<f64> = w.chunks(2).map(|u| u[0] * u[0] + u[1] * u[1]).collect();
    let mut by: Vec<usize> = (0..weight.len()).collect();
    by.sort_by(|&p, &q| weight[q].total_cmp(&weight[p]));
    let total: f64 = weight.iter().sum();
    let mut held = 0.0;
    let core: Vec<usize> = by
        .iter()
        .copied()
        .take_while(|&p| {
            let before = held;
            held += weight[p];
            before < 0.99 * total
        })
        .collect();
    assert!(core.len() <= 16, "{} vertices", core.len());
    let tension = |e: usize| {
        let d = bond(&cfg, e);
        d[0].hypot(d[1]) - 0.61
    };
    let mut all: Vec<f64> = (0..cfg.edges.len()).map(|e| tension(e).abs()).collect();
    all.sort_by(f64::total_cmp);
    assert!(all[all.len() / 2] > 1e-3, "median |L - l0| {}", all[all.len() / 2]);
    let heaviest = by[0];
    let at_heaviest: Vec<f64> = (0..cfg.edges.len())
        .filter(|&e| cfg.edges[e].i == heaviest || cfg.edges[e].j == heaviest)
        .map(tension)
        .collect();
    assert!(at_heaviest.iter().all(|t| t.abs() < 1e-12), "{at_heaviest:?}");
    // Cut out into local coordinates (size ~1 instead of ~140), polished a hundredfold further:
    // the pocket's flex is still there, still undetected by its stress.
    let p = pocket(&cfg, &core, 3);
    let mut pm = build_system(&p).unwrap();
    let r = minimize(&mut pm.system, &MinimizeOptions::default()).unwrap();
    assert!(r.max_force < 1e-14, "{r:?}");
    let b = analyze(&mut pm.system, &AnalysisOptions::default()).unwrap();
    assert!(b.hessian.values.iter().filter(|l| l.abs() < 1e-12).count() >= 1);
    assert_eq!(b.second_order.verdict, Verdict::NotSecondOrderRigid);
    assert!(b.second_order.witness.is_some());
}
