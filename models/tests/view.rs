//! The scene of `rigidity view` against the configuration and its analysis: every constraint row
//! is on exactly one element of its family, the fields are the analysis's residuals and stresses,
//! the modes are the analysis's vectors moved to the configuration's points (pinned points and
//! rattlers still), and the page's data block cannot end its script early. (The pages in a
//! browser are tested by python/tests/test_view.py.)

use std::ops::ControlFlow;

use rigidity_core::analysis::AnalysisOptions;
use rigidity_core::Method;
use rigidity_models::generate::{spring_network, vertex_model, voronoi_model, Preparation};
use rigidity_models::model::jamming::{jam, JammingOptions};
use rigidity_models::view::{page, scene, scene::Scene, Limits, Source};
use rigidity_models::work::{analyze_configuration, minimize_configuration, MinimizeSettings};
use rigidity_models::Configuration;

fn decode(b64: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let mut out = Vec::new();
    for chunk in b64.as_bytes().chunks(4) {
        let pad = chunk.iter().filter(|&&c| c == b'=').count();
        let n = chunk.iter().take(4 - pad).fold(0u32, |n, &c| (n << 6) | u32::from(value(c)));
        let n = n << (6 * pad);
        out.extend([(n >> 16) as u8, (n >> 8) as u8, n as u8].iter().take(3 - pad));
    }
    out
}

fn f32s(b64: &str) -> Vec<f32> {
    decode(b64).chunks(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

fn i32s(b64: &str) -> Vec<i32> {
    decode(b64).chunks(4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

fn minimized(mut cfg: Configuration) -> Configuration {
    minimize_configuration(&mut cfg, &MinimizeSettings::default(), &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    cfg
}

fn analysed_scene(cfg: &Configuration, method: Method) -> (Scene, Vec<f64>, usize) {
    let opts = AnalysisOptions {
        method,
        keep_hessian_vectors: true,
        keep_self_stresses: true,
        ..Default::default()
    };
    let done = analyze_configuration(cfg, &opts, None, &mut |_| {}).unwrap();
    let s = scene(cfg, Source::Analysis(&done), Limits::default()).unwrap();
    (s, done.analysis.residuals.clone(), done.model.system.n_constraints())
}

/// The structural checks every scene must pass.
fn check(s: &Scene, residuals: &[f64], m: usize, still: &[usize]) {
    // Rows: the families cover 0..M in order, one element each, within range.
    let n_bars = i32s(&s.bars).len() / 4;
    let n_polys = i32s(&s.polygon_offsets).len() - 1;
    let mut next = 0;
    for f in &s.families {
        assert_eq!(f.first, next, "family {} starts at row {}", f.name, f.first);
        let t = i32s(&f.targets);
        assert_eq!(t.len(), f.count);
        let limit = if f.elements == "bars" { n_bars } else { n_polys };
        assert!(t.iter().all(|&e| e >= 0 && (e as usize) < limit), "family {}", f.name);
        next += f.count;
    }
    assert_eq!(next, m, "the families cover every row");
    // The residual field is the analysis's f_a, in f32.
    let f = f32s(&s.fields[0].values);
    assert_eq!(s.fields[0].name, "residual f");
    assert_eq!(f.len(), m);
    for (a, b) in f.iter().zip(residuals) {
        assert_eq!(*a, *b as f32);
    }
    for field in &s.fields {
        assert_eq!(f32s(&field.values).len(), m, "field {}", field.name);
    }
    // Modes: one dim-vector per point, largest 1, zero at the points that do not move.
    assert!(!s.modes.is_empty());
    for mode in &s.modes {
        let u = f32s(&mode.u);
        assert_eq!(u.len(), s.n_points * s.dim, "mode {}", mode.name);
        let norms: Vec<f32> =
            u.chunks(s.dim).map(|c| c.iter().map(|x| x * x).sum::<f32>().sqrt()).collect();
        let largest = norms.iter().copied().fold(0.0f32, f32::max);
        assert!((largest - 1.0).abs() < 1e-6, "mode {}: largest {largest}", mode.name);
        for &p in still {
            assert_eq!(norms[p], 0.0, "mode {} moves point {p}", mode.name);
        }
    }
    // The page: the data and the code in their two script elements.
    let html = page(s, "a </script> title");
    assert_eq!(html.matches("</script>").count(), 2);
    assert!(html.contains("<title>a &lt;/script&gt; title</title>"));
}

#[test]
fn a_pinned_framework() {
    let cfg = Configuration::parse(
        r#"{"format": "rigidity/1", "kind": "framework", "pinned": [0],
            "positions": [[0, 0], [1, 0], [1, 1], [0, 1]],
            "edges": [[0, 1], [1, 2], [2, 3], [3, 0]]}"#,
    )
    .unwrap();
    let (s, f, m) = analysed_scene(&cfg, Method::Dense);
    check(&s, &f, m, &[0]);
    assert_eq!(i32s(&s.bars), vec![0, 1, 0, 0, 1, 2, 0, 0, 2, 3, 0, 0, 3, 0, 0, 0]);
    // A square with one point pinned has one nontrivial flex, shown first.
    assert_eq!(s.modes[0].name, "zero mode 1");
}

#[test]
fn a_spring_network_by_both_methods() {
    let cfg = minimized(
        spring_network(&Preparation { cells: 32, seed: 3, lloyd: 5, spv: None }, 2.0, 0.5).unwrap(),
    );
    for method in [Method::Dense, Method::Sparse] {
        let (s, f, m) = analysed_scene(&cfg, method);
        check(&s, &f, m, &[]);
        let bars = i32s(&s.bars);
        for (e, b) in cfg.edges.iter().zip(bars.chunks(4)) {
            assert_eq!(b, [e.i as i32, e.j as i32, e.shift[0], e.shift[1]]);
        }
        assert!(s.modes.iter().any(|m| m.name.starts_with("Hessian")), "{method:?}");
        // Rigid with one self stress: the stress is a field, shown with its sum positive.
        let stress = s.fields.iter().find(|f| f.name == "self stress 1").expect("self stress");
        assert!(f32s(&stress.values).iter().sum::<f32>() > 0.0);
    }
}

#[test]
fn a_vertex_model_paints_area_and_perimeter() {
    let prep = Preparation { cells: 16, seed: 2, lloyd: 5, spv: None };
    let cfg = minimized(vertex_model(&prep, 1.0, 1.0, 1.0, 3.7).unwrap());
    let (s, f, m) = analysed_scene(&cfg, Method::Dense);
    check(&s, &f, m, &[]);
    let names: Vec<&str> = s.families.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["area", "perimeter"]);
    let offsets = i32s(&s.polygon_offsets);
    let corners = i32s(&s.polygon_corners);
    for (c, cell) in cfg.cells.iter().enumerate() {
        let got = &corners[3 * offsets[c] as usize..3 * offsets[c + 1] as usize];
        let want: Vec<i32> =
            cell.iter().flat_map(|k| [k.v as i32, k.shift[0], k.shift[1]]).collect();
        assert_eq!(got, want.as_slice(), "cell {c}");
    }
}

#[test]
fn a_voronoi_model_draws_its_cells_and_moves_their_corners_with_the_centres() {
    let prep = Preparation { cells: 20, seed: 4, lloyd: 3, spv: None };
    let cfg = minimized(voronoi_model(&prep, 1.0, 1.0, 1.0, 3.7).unwrap());
    let (s, f, m) = analysed_scene(&cfg, Method::Dense);
    check(&s, &f, m, &[]);
    // The centres first, drawn as dots, then each cell's corners, the points of its polygon.
    assert_eq!(s.dots, 20);
    let points = f32s(&s.points);
    let offsets = i32s(&s.polygon_offsets);
    let corners = i32s(&s.polygon_corners);
    assert_eq!(offsets.len(), 21);
    assert_eq!(s.n_points, 20 + *offsets.last().unwrap() as usize);
    let mut area = 0.0f64;
    for c in 0..20 {
        let ks: Vec<usize> = (offsets[c] as usize..offsets[c + 1] as usize)
            .map(|k| corners[3 * k] as usize)
            .collect();
        assert!(ks.iter().all(|&p| p >= 20), "cell {c} is drawn on corners, not centres");
        let xy = |p: usize| (points[2 * p] as f64, points[2 * p + 1] as f64);
        let n = ks.len();
        area += (0..n)
            .map(|k| {
                let (a, b) = (xy(ks[k]), xy(ks[(k + 1) % n]));
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f64>()
            / 2.0;
    }
    // The drawn cells tile the box.
    let b = cfg.periodic_box.unwrap();
    assert!((area - b.lx * b.ly).abs() < 1e-4 * b.lx * b.ly, "{area}");
}

#[test]
fn disks_keep_their_rattlers_still() {
    let opts = JammingOptions { n: 32, seed: 1, ..Default::default() };
    let cfg = jam(&opts, |_| {}).unwrap().config;
    let (s, f, m) = analysed_scene(&cfg, Method::Dense);
    assert!(!s.rattlers.is_empty(), "this packing has rattlers");
    check(&s, &f, m, &s.rattlers.clone());
    assert_eq!(f32s(s.radii.as_deref().unwrap()).len(), cfg.radii.len());
}

#[test]
fn a_user_model_in_3d() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/models/tensegrity_prism.json");
    let cfg = Configuration::read(std::path::Path::new(path)).unwrap();
    let (s, f, m) = analysed_scene(&cfg, Method::Dense);
    check(&s, &f, m, &[]);
    assert_eq!(s.dim, 3);
    let names: Vec<&str> = s.families.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["struts", "cables"]);
}
