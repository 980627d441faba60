//! Models of the user's own (kind `model`): every file of examples/models analysed by the
//! command line, with the counts and verdicts their physics fixes, checked against finite
//! differences, and the errors a user meets writing one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::Order;
use rigidity_models::{build_system, Configuration};
use serde_json::Value;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/models").join(format!("{name}.json"))
}

fn rigidity(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigidity")).args(args).output().unwrap()
}

fn report(path: &Path) -> Value {
    let out = rigidity(&["analyze", path.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// (N0, N_s, trivial, verdict) of a report.
fn counts(r: &Value) -> (u64, u64, u64, String) {
    let z = &r["zero_modes"];
    (
        z["rigidity"].as_u64().unwrap(),
        z["self_stresses"].as_u64().unwrap(),
        z["trivial"].as_u64().unwrap(),
        r["second_order"]["verdict"].as_str().unwrap().to_string(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigidity-user-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn every_example_model_has_the_counts_and_verdict_of_its_physics() {
    let v = |s: &str| s.to_string();
    let cases = [
        // A triangulated convex polyhedron is first-order rigid (Dehn): 3 * 12 - 6 = 30 bars,
        // isostatic, no self stress.
        ("icosahedron", (6, 0, 6, v("first-order-rigid"))),
        // A cube of bars: 24 - 6 - 12 = 6 flexes, each extending to a motion.
        ("cube", (12, 0, 6, v("not-second-order-rigid"))),
        // The diagonal fibre braces the grid's one shear mechanism: 24 dofs, 40 constraints of
        // rank 24, so 16 self stresses.
        ("fibre_network", (0, 16, 0, v("first-order-rigid"))),
        // Snelson's prism: one flex and one self stress (Maxwell-Calladine 18 - 12 = 6 = 7 - 1),
        // the flex stiffened by the cables' tension (Connelly's prestress stability).
        ("tensegrity_prism", (7, 1, 6, v("prestress-stable"))),
        // Voronoi areas of a triangular lattice: R(q) = 2 i alpha sum_j e_j sin(q . e_j) vanishes
        // at q = 0 (the areas tile the box) and at the three M points of the Brillouin zone, so
        // N_s = 4 and N0 = 32 - (16 - 4) = 20.
        ("voronoi_cells", (20, 4, 2, v("not-second-order-rigid"))),
        // A simple cubic lattice braced by its face diagonals in a 3D box: rigid, the three
        // translations trivial, 72 springs on 24 - 3 = 21 independent motions (N_s = 51).
        ("cubic_box", (3, 51, 3, v("first-order-rigid"))),
    ];
    for (name, want) in cases {
        let r = report(&example(name));
        assert_eq!(r["kind"], "model", "{name}");
        assert_eq!(counts(&r), want, "{name}");
        let out = rigidity(&["check", example(name).to_str().unwrap()]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: {text}{}", String::from_utf8_lossy(&out.stderr));
        assert!(text.contains("every derivative agrees with finite differences"), "{name}: {text}");
    }
    let r = report(&example("tensegrity_prism"));
    assert_eq!(r["energetic_rigidity"]["order"], "quadratic", "{r}");
    let stress = r["second_order"]["certificate"]["stress"].as_array().unwrap();
    let signs: Vec<bool> = stress.iter().map(|s| s.as_f64().unwrap() > 0.0).collect();
    assert!(
        signs[..3].iter().all(|&s| s == signs[0]) && signs[3..].iter().all(|&s| s != signs[0]),
        "struts and cables carry opposite signs: {stress:?}"
    );
    // The cables are `pos(..)`, one-sided: the certificate's stress is >= 0 on every one of them.
    assert_eq!(r["second_order"]["improper_rows"], serde_json::json!([]), "{}", r["second_order"]);
}

#[test]
fn a_stress_that_asks_a_cable_to_push_is_named() {
    // The prism's struts written as cables, made taut (rest lengths 0.95 of the struts', below
    // their lengths, so active): the geometry and its one self stress are the same, and the
    // stress compresses the struts, which a cable cannot carry. The three strut rows are named.
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example("tensegrity_prism")).unwrap())
            .unwrap();
    let struts = &mut doc["constraints"][0];
    struts["function"] = Value::from("cable");
    for l in struts["params"]["l0"].as_array_mut().unwrap() {
        *l = Value::from(l.as_f64().unwrap() * 0.95);
    }
    let path = scratch("prism_cables_for_struts.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let r = report(&path);
    assert_eq!(r["inactive_constraints"], serde_json::json!([]), "{r}");
    assert_eq!(r["second_order"]["verdict"], "prestress-stable");
    assert_eq!(
        r["second_order"]["improper_rows"],
        serde_json::json!([0, 1, 2]),
        "{}",
        r["second_order"]
    );
    let out = rigidity(&["analyze", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("its stress is negative on 3 one-sided constraints (rows 0, 1, 2)"),
        "{text}"
    );
}

/// A collinear K_{3,3} (abscissae `xs`, parts {0, 1, 2} and {3, 4, 5}) as a model: bars, and
/// the edges in `cables` as taut cables (rest lengths 0.999 of their lengths).
fn collinear_k33_tensegrity(xs: &[f64; 6], cables: &[(usize, usize)]) -> Value {
    let edges: Vec<(usize, usize)> = (0..3).flat_map(|i| (3..6).map(move |j| (i, j))).collect();
    let length = |&(i, j): &(usize, usize)| (xs[j] - xs[i]).abs();
    let (cab, bars): (Vec<_>, Vec<_>) = edges.into_iter().partition(|e| cables.contains(e));
    let set = |function: &str, es: &[(usize, usize)], stretch: f64| {
        serde_json::json!({
            "function": function,
            "name": function,
            "stencils": es.iter().map(|&(i, j)| vec![i, j]).collect::<Vec<_>>(),
            "params": {"l0": es.iter().map(|e| stretch * length(e)).collect::<Vec<_>>()},
        })
    };
    serde_json::json!({
        "format": "rigidity/1",
        "kind": "model",
        "source": [
            "fn bar(a: Point, b: Point, #[param] l0: f64) -> f64 { norm(b - a) - l0 }",
            "fn cable(a: Point, b: Point, #[param] l0: f64) -> f64 { pos(norm(b - a) - l0) }"
        ],
        "positions": xs.iter().map(|x| vec![*x, 0.0]).collect::<Vec<_>>(),
        "constraints": [set("bar", &bars, 1.0), set("cable", &cab, 0.999)],
    })
}

#[test]
fn a_tensegrity_with_several_stresses_gets_a_proper_certificate_where_one_exists() {
    // A collinear K_{3,3} whose parts interlace so that, as a bar framework, some combination of
    // its 4 self stresses is positive definite on its 4 flexes, with the best one compressing
    // the edges (0, 3), (0, 4) and (1, 4). With (0, 3) a cable that combination is improper, and
    // the search over the proper ones (>= 0 on the cable) finds another, positive definite:
    // prestress stable as a tensegrity. With (0, 4) a cable as well, no proper combination is
    // positive definite, and the bound proves it; the two cables' rows are named.
    let xs = [-2.275, -1.004, 1.329, 1.267, 2.619, -0.467];
    let one = scratch("k33_one_cable.json");
    std::fs::write(&one, collinear_k33_tensegrity(&xs, &[(0, 3)]).to_string()).unwrap();
    let r = report(&one);
    let so = &r["second_order"];
    assert_eq!((so["self_stresses"].as_u64(), so["zero_modes"].as_u64()), (Some(4), Some(4)));
    assert_eq!(so["verdict"], "prestress-stable", "{so}");
    assert_eq!(so["improper_rows"], serde_json::json!([]), "{so}");
    assert!(so["proper_bound"].as_f64().unwrap() > 0.0, "{so}");
    let stress = so["certificate"]["stress"].as_array().unwrap();
    assert!(stress.last().unwrap().as_f64().unwrap() >= 0.0, "the cable pulls: {stress:?}");
    assert!(so["certificate"]["min_eigenvalue"].as_f64().unwrap() > 0.0);
    let two = scratch("k33_two_cables.json");
    std::fs::write(&two, collinear_k33_tensegrity(&xs, &[(0, 3), (0, 4)]).to_string()).unwrap();
    let r = report(&two);
    let so = &r["second_order"];
    assert_eq!(so["improper_rows"], serde_json::json!([7, 8]), "{so}");
    assert!(so["proper_bound"].as_f64().unwrap() <= 1e-9, "{so}");
    assert!(so["note"].as_str().unwrap().contains("not shown as a tensegrity"), "{so}");
}

/// The fibre network with families removed, written next to the example.
fn fibre_network_with(families: usize) -> PathBuf {
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example("fibre_network")).unwrap()).unwrap();
    doc["constraints"].as_array_mut().unwrap().truncate(families);
    let path = scratch(&format!("fibres{families}.json"));
    std::fs::write(&path, doc.to_string()).unwrap();
    path
}

#[test]
fn bending_stiffens_the_rows_but_not_the_shear_of_a_square_fibre_grid() {
    // Bars only: each of the 3 free rows of squares shears on its own.
    assert_eq!(counts(&report(&fibre_network_with(1))).0, 3);
    // With bending along the fibres: the rows must shear together, the fibres straight, one
    // mechanism (the global shear) that bending cannot resist.
    let r = report(&fibre_network_with(2));
    assert_eq!(counts(&r).0, 1);
    assert_eq!(r["second_order"]["verdict"], "not-second-order-rigid");
}

#[test]
fn voronoi_areas_tile_the_box_for_any_small_displacement_of_the_centres() {
    let cfg = Configuration::read(&example("voronoi_cells")).unwrap();
    let b = cfg.periodic_box.unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let mut c = cfg.clone();
        c.positions.iter_mut().for_each(|x| *x += rng.random_range(-0.05..0.05));
        let model = build_system(&c).unwrap();
        let areas = model.system.evaluate(Order::Value).unwrap().values().to_vec();
        let total: f64 = areas.iter().map(|f| f + 1.0).sum();
        assert!((total - b.lx * b.ly).abs() < 1e-12, "sum of areas {total} vs box {}", b.lx * b.ly);
        assert!(areas.iter().any(|f| f.abs() > 1e-4), "the displacement changes the areas");
    }
    let model = build_system(&cfg).unwrap();
    for f in model.system.evaluate(Order::Value).unwrap().values() {
        assert!(f.abs() < 1e-14, "a regular hexagon of the lattice has area 1: f = {f}");
    }
}

/// Differences of neighbouring Voronoi areas around a cycle of the 16 cells, each one
/// constraint over two polygons (the two cells' neighbours). The areas sum to the box's, so
/// the differences vanish exactly where the areas do: R_diff = D R_area with D the cycle's
/// difference operator, whose row space (the vectors summing to 0) meets the areas' self
/// stresses in the three M-point stresses, so rank R_diff = 15 - 3 = 12, the areas' rank:
/// the same N0 = 20, and N_s = 16 - 12 = 4.
#[test]
fn area_differences_over_two_polygons_have_the_null_space_of_the_areas() {
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example("voronoi_cells")).unwrap()).unwrap();
    let mut source: Vec<Value> = doc["source"].as_array().unwrap()[..6].to_vec();
    source.extend(
        [
            "fn area(c: Point, a: Point, b: Point, d: Point) -> f64 {",
            "    0.5 * cross(circumcentre(c, a, b), circumcentre(c, b, d))",
            "}",
            "fn area_difference(ci: Point, nbi: Polygon, cj: Point, nbj: Polygon) -> f64 {",
            "    sum(k, area(ci, nbi[k], nbi[k + 1], nbi[k + 2])) - sum(k, area(cj, nbj[k], nbj[k + 1], nbj[k + 2]))",
            "}",
        ]
        .map(Value::from),
    );
    doc["source"] = Value::from(source);
    let cells = doc["constraints"][0]["stencils"].as_array().unwrap().clone();
    let pairs: Vec<Value> = (0..cells.len())
        .map(|i| {
            let (a, b) = (&cells[i], &cells[(i + 1) % cells.len()]);
            Value::from(vec![a[0].clone(), a[1].clone(), b[0].clone(), b[1].clone()])
        })
        .collect();
    doc["constraints"] = serde_json::json!([
        {"function": "area_difference", "stencils": pairs, "params": {}}
    ]);
    let path = scratch("voronoi_area_differences.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let (n0, ns, trivial, verdict) = counts(&report(&path));
    assert_eq!((n0, ns, trivial), (20, 4, 2));
    // The same variety (all areas equal is all areas 1), so the same second-order verdict.
    assert_eq!(verdict, counts(&report(&example("voronoi_cells"))).3);
    let out = rigidity(&["check", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("every derivative agrees with finite differences"), "{text}");
}

#[test]
fn a_perturbed_tensegrity_relaxes_back_to_a_prestress_stable_state() {
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example("tensegrity_prism")).unwrap())
            .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for p in doc["positions"].as_array_mut().unwrap() {
        for x in p.as_array_mut().unwrap() {
            *x = Value::from(x.as_f64().unwrap() + rng.random_range(-0.02..0.02));
        }
    }
    let (start, end) = (scratch("prism_start.json"), scratch("prism_end.json"));
    std::fs::write(&start, doc.to_string()).unwrap();
    let out = rigidity(&["minimize", start.to_str().unwrap(), "-o", end.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = report(&end);
    assert!(r["max_force"].as_f64().unwrap() < 1e-9, "{}", r["max_force"]);
    assert_eq!(counts(&r), (7, 1, 6, "prestress-stable".to_string()));
}

/// The error `rigidity analyze` gives for the example `name` with `edit` applied.
#[test]
fn a_cubic_lattice_in_a_3d_box_has_the_elastic_constants_of_its_springs() {
    // Shear x += gamma y of a Bravais lattice is affine: only the xy face diagonals, (1, +-1, 0),
    // stretch, by gamma / 2 each at rest length sqrt 2, so G = C44 = k_diagonal / a = 0.5.
    let r = report(&example("cubic_box"));
    let g = r["shear_modulus"].as_f64().unwrap();
    assert!((g - 0.5).abs() < 1e-12, "G = {g}");
    assert!(r["pressure"].as_f64().unwrap().abs() < 1e-15, "{}", r["pressure"]);
    // Nearest neighbours stretched (l0 = 0.9 against 1), still at force balance by symmetry:
    // p = -(dE/deps) / (3 V) = -(sum k (L - l0) L) / (3 V) = -(3 x 0.1 per site) / 3 = -0.1.
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example("cubic_box")).unwrap()).unwrap();
    doc["constraints"][0]["params"]["l0"] = Value::from(0.9);
    let path = scratch("cubic_box_stretched.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let r = report(&path);
    let p = r["pressure"].as_f64().unwrap();
    assert!((p + 0.1).abs() < 1e-14, "p = {p}");
    assert!(r["max_force"].as_f64().unwrap() < 1e-14, "{}", r["max_force"]);
}

fn error_of(name: &str, edit: impl FnOnce(&mut Value)) -> String {
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(example(name)).unwrap()).unwrap();
    edit(&mut doc);
    let path = scratch(&format!("bad-{name}.json"));
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = rigidity(&["analyze", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{doc}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_model_that_cannot_be_built_gets_an_error_naming_the_key_and_the_place() {
    let src = |s: &str| {
        let s = s.to_string();
        move |d: &mut Value| d["source"] = Value::from(s)
    };
    let cases: Vec<(&str, Box<dyn FnOnce(&mut Value)>, &str)> = vec![
        ("cube", Box::new(src("fn bar(a: Point3, b: Point3, #[param] l0: f64) -> f64 {\n  norm(b - a) - l0 + foo\n}")),
         "key `source`: the constraint source does not compile: line 2, column 22: cannot find `foo`"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["function"] = "beam".into()),
         "key `constraints[0].function`: the source has no constraint `beam` (it defines bar)"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][3] = serde_json::json!([1])),
         "key `constraints[0].stencils[3]`: expected 2 entries, one per input of `bar` (a: Point3, b: Point3), found 1"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][2][1] = 8.into()),
         "key `constraints[0].stencils[2][1]`: position index 8 is out of range"),
        ("cube", Box::new(|d: &mut Value| { d["constraints"][0]["params"].as_object_mut().unwrap().remove("l0"); }),
         "key `constraints[0].params.l0`: missing: the function `bar` reads l0: Scalar"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["params"]["l1"] = 1.0.into()),
         "key `constraints[0].params.l1`: the function `bar` has no parameter `l1`"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["params"]["l0"] = serde_json::json!([1.0, 2.0])),
         "key `constraints[0].params.l0`: expected one value for every constraint, or an array of one per constraint (12), found 2"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][0] = serde_json::json!([[0, 1, 0], 1])),
         "key `constraints[0].stencils[0][0]`: image shifts need a periodic box"),
        ("cube", Box::new(|d: &mut Value| d["trivial"] = "all".into()),
         "key `trivial`: unknown choice \"all\""),
        ("fibre_network", Box::new(src("fn bar(a: Point3, b: Point3, #[param] l0: f64) -> f64 { norm(b - a) - l0 }\nfn bend(a: Point, b: Point, c: Point, #[param] kappa: f64) -> f64 { kappa }")),
         "key `constraints[0].stencils[0][0]`: the input `a` is a 3D point, and the positions have 2 components"),
        ("voronoi_cells", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][0][1] = serde_json::json!([1, 2])),
         "key `constraints[0].stencils[0][1]`: the polygon `nb` needs at least 3 corners, found 2"),
        ("voronoi_cells", Box::new(|d: &mut Value| d["trivial"] = "euclidean".into()),
         "key `trivial`: a periodic box has no rotations"),
        ("cube", Box::new(|d: &mut Value| { d.as_object_mut().unwrap().remove("source"); }),
         "key `source`: missing required key"),
        ("cube", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][0][0] = serde_json::json!([])),
         "key `constraints[0].stencils[0][0]`: expected a point index or [i, sx, sy] for the input `a`"),
        ("cubic_box", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][0][1] = serde_json::json!([1, 0, 0])),
         "key `constraints[0].stencils[0][1]`: expected a point index or [i, sx, sy, sz] for the input `b`"),
        ("cubic_box", Box::new(|d: &mut Value| d["positions"][2] = serde_json::json!([0.0, 1.0])),
         "key `positions[2]`: expected [x, y, z] in a 3D box, found 2 components"),
        ("cubic_box", Box::new(|d: &mut Value| { d["box"].as_object_mut().unwrap().remove("lz"); }),
         "key `positions[0]`: has 3 components, and the box is 2D: a 3D box gives its side `lz`"),
        ("cubic_box", Box::new(|d: &mut Value| d["box"]["lz"] = (-1.0).into()),
         "key `box.lz`: box side must be positive, found -1"),
        ("voronoi_cells", Box::new(|d: &mut Value| d["constraints"][0]["stencils"][0][0] = serde_json::json!([0, 0, 0, 0])),
         "expected a point index or [i, sx, sy] for the input"),
    ];
    for (name, edit, want) in cases {
        let e = error_of(name, edit);
        assert!(e.contains(want), "{name}:\n  gives: {e}\n  wanted: {want}");
    }
}
