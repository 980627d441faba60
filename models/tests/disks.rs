//! Jammed disk packings (paper Sec. III.C): the protocol, the contact list and the analysis.

use proptest::prelude::*;
use rigidity_core::analysis::classify::EnergeticCase;
use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_models::format::config::PeriodicBox;
use rigidity_models::model::disks::{Disks, Pair};
use rigidity_models::model::jamming::{jam, JammingOptions};
use rigidity_models::{build_system, Configuration};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every claim the paper makes of its packings, at N = `n`.
fn check_packing(n: usize, seed: u64) {
    let j = jam(&JammingOptions { n, seed, ..Default::default() }, |_| {}).unwrap();
    let st = j.last().clone();
    let cfg = &j.config;
    // The written file reads back to the same packing.
    let path =
        std::env::temp_dir().join(format!("rigidity-disks-{}-{n}-{seed}.json", std::process::id()));
    cfg.write(&path).unwrap();
    let back = Configuration::read(&path).unwrap();
    assert_eq!(back.positions, cfg.positions);
    assert_eq!(back.radii, cfg.radii);

    let mut model = build_system(&back).unwrap();
    assert_eq!(
        model.rattlers, st.rattlers,
        "seed {seed}: rattlers of the analysis and of the protocol"
    );
    let n_live = n - model.rattlers.len();
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let a = analyze(&mut model.system, &opts).unwrap();
    let m = &a.counts;
    // The sparse path agrees: N_s, N0, the lowest Hessian eigenvalues, G, and the verdict.
    let sparse = AnalysisOptions { method: Method::Sparse, lowest: 10, ..Default::default() };
    let s = analyze(&mut model.system, &sparse).unwrap();
    assert_eq!(s.counts.numbers(), m.numbers(), "seed {seed}: sparse counts");
    assert!(s.counts.self_stress.clear && s.counts.rigidity.clear, "seed {seed}: sparse gaps");
    let h_scale = a.hessian.values.last().unwrap().abs();
    for (j, v) in s.hessian.values.iter().enumerate() {
        assert!(
            (v - a.hessian.values[j]).abs() < 1e-9 * h_scale,
            "seed {seed}: Hessian eigenvalue {j}"
        );
    }
    let (gs, gd) = (s.shear.unwrap().g, a.shear.unwrap().g);
    assert!(((gs - gd) / gd).abs() < 1e-6, "seed {seed}: sparse G {gs}, dense G {gd}");
    assert_eq!(
        s.second_order.verdict, a.second_order.verdict,
        "seed {seed}: {}",
        s.second_order.note
    );
    // One state of self stress; contacts one above isostatic, 2 (N' - 1) + 1.
    assert_eq!(m.self_stress.count, 1, "seed {seed}: N_s");
    assert!(m.self_stress.clear, "seed {seed}: N_s gap {:?}", m.self_stress.gap);
    assert_eq!(m.n_constraints, 2 * (n_live - 1) + 1, "seed {seed}: contacts");
    assert!(m.maxwell_calladine());
    // Exactly two zero modes in H and Gram (translations); P's two, counted against its own scale
    // since P vanishes with the pressure.
    assert_eq!(
        a.hessian.zeros.count, 2,
        "seed {seed}: Hessian zeros, gap {:?}",
        a.hessian.zeros.gap
    );
    assert_eq!(a.gram.as_ref().unwrap().zeros.count, 2, "seed {seed}: Gram zeros");
    let pz = a.prestress.zeros_relative(1e-10, 1e3).unwrap();
    assert_eq!(pz.count, 2, "seed {seed}: prestress zeros relative to its scale, gap {:?}", pz.gap);
    // Compressive prestress: case 2C, first-order rigid, the self stress of one sign.
    assert_eq!(a.case, EnergeticCase::TwoC, "seed {seed}");
    assert_eq!(a.second_order.verdict, Verdict::FirstOrderRigid);
    assert_eq!(a.self_stress_positive, Some(true));
    // The pressure of the protocol, as the analysis measures it.
    let p = a.pressure.unwrap();
    assert!(p > 0.0 && p <= 1e-6, "seed {seed}: pressure {p}");
    // (Wrapping the positions into the box and dropping rattler contacts move h ~ 1e-9 by
    // rounding, ~1e-16: a relative 1e-7 in the pressure.)
    assert!(((p - st.pressure) / p).abs() < 1e-5, "seed {seed}: {p} vs {}", st.pressure);
    assert!((0.80..0.88).contains(&st.phi), "seed {seed}: phi_J {}", st.phi);
    // The Hessian's spectrum is the Gram's: P's eigenvalues are orders of magnitude smaller.
    let nz = |v: &[f64]| v.iter().map(|x| x.abs()).filter(|x| *x > 1e-10).collect::<Vec<_>>();
    let ratio = median(a.prestress.values.iter().map(|x| x.abs()).collect())
        / median(nz(&a.gram.as_ref().unwrap().values));
    assert!(ratio < 1e-4, "seed {seed}: median |P| / median Gram = {ratio}");
}

#[test]
fn packings_of_128_disks_have_one_self_stress_and_two_zero_modes() {
    for seed in 1..=3 {
        check_packing(128, seed);
    }
}

/// The paper's size. Minutes per packing: run with `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn packings_of_1000_disks_have_one_self_stress_and_two_zero_modes() {
    for seed in 1..=2 {
        check_packing(1000, seed);
    }
}

/// All pairs closer than `cut` (relative), by brute force over images.
fn brute(d: &Disks<'_>, skin: f64) -> Vec<Pair> {
    let PeriodicBox { lx, ly, gamma, .. } = d.bx;
    let mut out = Vec::new();
    for i in 0..d.len() {
        for j in i + 1..d.len() {
            for sy in -4..=4 {
                for sx in -4..=4 {
                    let dx = d.positions[2 * j] - d.positions[2 * i]
                        + sx as f64 * lx
                        + sy as f64 * gamma * ly;
                    let dy = d.positions[2 * j + 1] - d.positions[2 * i + 1] + sy as f64 * ly;
                    if dx.hypot(dy) < (d.radii[i] + d.radii[j]) * (1.0 + skin) {
                        out.push(Pair { i, j, shift: [sx, sy] });
                    }
                }
            }
        }
    }
    out.sort_unstable_by_key(|p| (p.i, p.j));
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// The cell list finds exactly the pairs brute force over images finds, sheared box included.
    #[test]
    fn cell_list_equals_brute_force(seed in 0u64..1000, n in 20usize..200, gamma in -0.4f64..0.4, skin in 0.0f64..0.3) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (lx, ly) = (1.0 + rng.random::<f64>(), 1.0 + rng.random::<f64>());
        // Positions anywhere, also outside the box.
        let positions: Vec<f64> = (0..2 * n).map(|_| 3.0 * rng.random::<f64>() - 1.0).collect();
        let rmean = 0.45 * (lx * ly / n as f64).sqrt();
        let radii: Vec<f64> = (0..n).map(|_| rmean * (0.7 + 0.6 * rng.random::<f64>())).collect();
        let d = Disks { positions: &positions, radii: &radii, bx: PeriodicBox { lx, ly, gamma, lz: None } };
        prop_assume!(d.validate().is_ok());
        prop_assert_eq!(d.pairs_within(skin), brute(&d, skin));
    }
}

fn disks_cfg(positions: &str, radii: &str, lx: f64) -> Result<Configuration, String> {
    let text = format!(
        r#"{{"format":"rigidity/1","kind":"disks","box":{{"lx":{lx},"ly":{lx},"gamma":0}},"positions":{positions},"radii":{radii},"params":{{"k":1}}}}"#
    );
    Configuration::parse(&text).map_err(|e| e.to_string())
}

#[test]
fn bad_packings_are_refused_with_the_reason() {
    let err = |r: Result<Configuration, String>| match r {
        Err(e) => e,
        Ok(c) => build_system(&c).map(|_| ()).unwrap_err().to_string(),
    };
    let e = err(disks_cfg("[[0.1,0.1],[0.1,0.1],[0.5,0.5],[0.7,0.2]]", "[0.1,0.1,0.1,0.1]", 2.0));
    assert!(e.contains("disks 0 and 1") && e.contains("same position"), "{e}");
    let e = err(disks_cfg("[[0.1,0.1],[0.3,0.1]]", "[0.1,0.0]", 2.0));
    assert!(e.contains("radii[1]"), "{e}");
    let e = err(disks_cfg("[[0.1,0.1],[0.3,0.1]]", "[0.1,-0.2]", 2.0));
    assert!(e.contains("radii[1]"), "{e}");
    let e = err(disks_cfg("[[0.1,0.1],[0.3,0.1]]", "[0.1,0.6]", 2.0));
    assert!(e.contains("two largest diameters"), "{e}");
}
