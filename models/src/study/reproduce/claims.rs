//! The claims table: each claim of the paper against what the samples measured, with the
//! evidence where they differ.

use serde_json::{json, Value};

use super::observe::{critical_points, mean_std, Obs};
use super::{Preset, Study, Transition};

/// One row of the claims table.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// The claim.
    pub claim: String,
    /// The paper's value.
    pub paper: String,
    /// The measured value.
    pub measured: String,
    /// Spread (standard deviation over samples, or the range).
    pub spread: String,
    /// Whether they agree.
    pub agree: bool,
    /// Evidence, especially where they differ.
    pub note: String,
}

impl Claim {
    pub(super) fn to_value(&self) -> Value {
        json!({ "claim": self.claim, "paper": self.paper, "measured": self.measured, "spread": self.spread, "agree": self.agree, "note": self.note })
    }
}

/// A transition's critical point: the mean over seeds against the paper's, with `moves` (how it
/// moves with the preparation) in the note where measured. Returns the measured mean too.
pub(super) fn critical_point(
    t: &Transition,
    obs: &[Obs<'_>],
    cells: usize,
    moves: Option<&str>,
) -> (Claim, f64) {
    let Transition { name, param, paper, tol, .. } = *t;
    let xs = critical_points(obs);
    let (m, sd) = mean_std(&xs);
    let agree = xs.len() >= 2 && (m - paper).abs() <= tol;
    let note = match moves {
        Some(moves) => format!(
            "N_cell = {cells}, {} seeds, {} Lloyd steps of the Voronoi start (the paper: N_cell = 500). The critical point moves with the preparation: {moves}",
            xs.len(),
            crate::generate::DEFAULT_LLOYD,
        ),
        None => format!("N_cell = {cells}; {} seeds with a transition in the swept range; per seed the midpoint between the last rigid value and the next", xs.len()),
    };
    let claim = Claim {
        claim: format!("{name}: critical {param}*"),
        paper: format!("{paper}"),
        measured: format!("{m:.4}"),
        spread: format!("{sd:.4}"),
        agree,
        note: if agree {
            note
        } else {
            format!("differs by {:.3} (tolerance {tol}); {note}", m - paper)
        },
    };
    (claim, m)
}

/// The zero counts, cases and verdicts the paper states on each side of each transition.
pub(super) fn phase_counts(study: &Study<'_>, preset: &Preset) -> Vec<Claim> {
    let mut claims = network_counts(study, preset);
    claims.extend(disk_counts(study));
    claims
}

/// One claim over the samples of one phase: how many of `pool` satisfy `ok`, the first four
/// exceptions named by their `what` (the swept parameter) and seed.
fn count_claim(
    claim: String,
    paper: String,
    pool: Vec<&Obs<'_>>,
    ok: &dyn Fn(&Obs<'_>) -> bool,
    what: &str,
) -> Claim {
    let good = pool.iter().filter(|o| ok(o)).count();
    let agree = !pool.is_empty() && good == pool.len();
    let bad: Vec<String> = pool
        .iter()
        .filter(|o| !ok(o))
        .take(4)
        .map(|o| {
            let r = &o.v["report"];
            let sign = match r["self_stress_positive"].as_bool() {
                Some(true) => ", self stress of one sign",
                Some(false) => ", self stress of both signs",
                None => "",
            };
            format!(
                "{what}={} seed {} (N0 = {}, N_s = {}, Hessian zeros {}, case {}, {}{sign}, max force {:.1e}, minimisation {})",
                o.value,
                o.seed,
                o.count("rigidity"),
                o.count("self_stresses"),
                o.count("hessian"),
                o.case(),
                o.verdict(),
                r["max_force"].as_f64().unwrap_or(f64::NAN),
                if o.v["minimization"]["converged"].as_bool() == Some(true) { "converged" } else { "not converged" }
            )
        })
        .collect();
    Claim {
        claim,
        paper,
        measured: format!("{good}/{} samples", pool.len()),
        spread: String::new(),
        agree,
        note: if pool.is_empty() {
            "no sample in this phase in the swept range".into()
        } else if agree {
            String::new()
        } else {
            format!("exceptions: {}", bad.join(", "))
        },
    }
}

/// The spring networks' and both vertex models' counts, cases and G in each phase.
fn network_counts(study: &Study<'_>, preset: &Preset) -> Vec<Claim> {
    let (spring, vertex, ka0) = (&study.spring, &study.vertex, &study.ka0);
    let mut claims = Vec::new();
    let (cs, cv) = (preset.cells_spring as i64, preset.cells_vertex as i64);
    claims.push(count_claim(
        "spring rigid: N0 = N/2 + 1, N_s = 1".into(),
        format!("N0 = {}, N_s = 1", cs + 1),
        spring.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("rigidity") == cs + 1 && o.count("self_stresses") == 1,
        "l0",
    ));
    claims.push(count_claim(
        "spring floppy: N0 = N/2, N_s = 0".into(),
        format!("N0 = {cs}, N_s = 0"),
        spring.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == cs && o.count("self_stresses") == 0,
        "l0",
    ));
    claims.push(count_claim(
        "vertex k_a = 1 rigid: N0 = 2 N_cell + 2, N_s = 2".into(),
        format!("N0 = {}, N_s = 2", 2 * cv + 2),
        vertex.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("rigidity") == 2 * cv + 2 && o.count("self_stresses") == 2,
        "p0",
    ));
    claims.push(count_claim(
        "vertex k_a = 1 floppy: N0 = 2 N_cell + 1, N_s = 1".into(),
        format!("N0 = {}, N_s = 1", 2 * cv + 1),
        vertex.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == 2 * cv + 1 && o.count("self_stresses") == 1,
        "p0",
    ));
    claims.push(count_claim(
        "vertex k_a = 0 rigid: N_s = 1".into(),
        "N_s = 1".into(),
        ka0.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("self_stresses") == 1 && o.count("rigidity") == 3 * cv + 1,
        "p0",
    ));
    claims.push(count_claim(
        "vertex k_a = 0 floppy: N0 = 3 N_cell".into(),
        format!("N0 = {}", 3 * cv),
        ka0.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == 3 * cv && o.count("self_stresses") == 0,
        "p0",
    ));
    let rigid_all: Vec<&Obs<'_>> =
        spring.iter().chain(vertex).chain(ka0).filter(|o| o.rigid()).collect();
    claims.push(count_claim(
        "two Hessian zero modes in every rigid phase (springs, both vertex models)".into(),
        "2".into(),
        rigid_all,
        &|o| o.count("hessian") == 2,
        "value",
    ));
    claims.push(count_claim(
        "spring rigid: energetic case 2B, prestress stable".into(),
        "2B".into(),
        spring.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2B" && o.verdict() == "prestress-stable",
        "l0",
    ));
    claims.push(count_claim(
        "vertex k_a = 1 rigid: case 2C, second-order rigid".into(),
        "2C".into(),
        vertex.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2C" && matches!(o.verdict(), "second-order-rigid" | "prestress-stable"),
        "p0",
    ));
    claims.push(count_claim(
        "vertex k_a = 0 rigid: case 2B (P positive semi-definite)".into(),
        "2B".into(),
        ka0.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2B",
        "p0",
    ));
    claims.push(count_claim(
        "G = 0 in every floppy phase (|G| < 1e-10)".into(),
        "0".into(),
        spring.iter().chain(vertex).chain(ka0).filter(|o| o.floppy()).collect(),
        &|o| o.g.abs() < 1e-10,
        "value",
    ));
    claims
}

/// The jammed packings' counts and case.
fn disk_counts(study: &Study<'_>) -> Vec<Claim> {
    let disks = &study.disks;
    vec![
        count_claim(
            "disks: N_s = 1 after rattler removal".into(),
            "1".into(),
            disks.iter().collect(),
            &|o| o.count("self_stresses") == 1,
            "seed",
        ),
        count_claim(
            "disks: two zero modes each in H and Gram".into(),
            "2, 2".into(),
            disks.iter().collect(),
            &|o| o.count("hessian") == 2 && o.count("gram") == 2,
            "seed",
        ),
        count_claim(
            "disks: two zero modes in P (counted against P's own scale, P ~ pressure)".into(),
            "2".into(),
            disks.iter().collect(),
            &|o| o.count("prestress_relative") == 2,
            "seed",
        ),
        count_claim(
            "disks: energetic case 2C (compressive prestress)".into(),
            "2C".into(),
            disks.iter().collect(),
            &|o| o.case() == "2C",
            "seed",
        ),
    ]
}

/// Samples that did not converge, and stressed samples with G ~ 0 (in neither phase), named in
/// the claims they bear on.
pub(super) fn exceptions(study: &Study<'_>, claims: &mut Vec<Claim>) {
    let (spring, vertex, ka0, disks) = (&study.spring, &study.vertex, &study.ka0, &study.disks);
    let unconverged: Vec<String> = spring
        .iter()
        .chain(vertex)
        .chain(ka0)
        .chain(disks)
        .filter(|o| !o.converged)
        .map(|o| {
            format!(
                "{} {}={} seed {} (max force {:.1e})",
                o.v["sweep"].as_str().unwrap_or(""),
                o.v["parameter"].as_str().unwrap_or(""),
                o.value,
                o.seed,
                o.v["minimization"]["max_force"].as_f64().unwrap_or(f64::NAN)
            )
        })
        .collect();
    let n_all = spring.len() + vertex.len() + ka0.len() + disks.len();
    claims.push(Claim {
        claim: "samples minimised to the force tolerance (the others are in no phase)".into(),
        paper: "FIRE to 1e-12".into(),
        measured: format!("{}/{n_all} samples", n_all - unconverged.len()),
        spread: String::new(),
        agree: unconverged.is_empty(),
        note: if unconverged.is_empty() {
            String::new()
        } else {
            format!(
                "not converged (FIRE budget or Newton stalled near the transition): {}",
                unconverged.iter().take(8).cloned().collect::<Vec<_>>().join("; ")
            )
        },
    });
    let stressed_floppy: Vec<String> = spring
        .iter()
        .chain(vertex)
        .chain(ka0)
        .filter(|o| o.converged && o.stressed && !o.rigid())
        .map(|o| {
            format!(
                "{} {}={} seed {}",
                o.v["sweep"].as_str().unwrap_or(""),
                o.v["parameter"].as_str().unwrap_or(""),
                o.value,
                o.seed
            )
        })
        .collect();
    if let Some(c) = claims.iter_mut().find(|c| c.claim.starts_with("G = 0")) {
        if !stressed_floppy.is_empty() {
            let shown: Vec<&str> = stressed_floppy.iter().take(6).map(String::as_str).collect();
            c.note = format!(
                "{} stressed samples with G ~ 0 (locally stressed floppy states: a cell that cannot reach its perimeter) are in neither phase, e.g. {}",
                stressed_floppy.len(),
                shown.join("; ")
            );
        }
    }
    // A k_a = 1 cell with four sides cannot reach P = p0 < 4 at A = 1 (the unit square's perimeter,
    // 4, is the quadrilaterals' bound), so it stays stressed and adds a state of self stress of its
    // own: past the transition N_s = 1 + (four-sided cells).
    let quads = |o: &Obs<'_>| {
        o.v["configuration"]["cells"].as_array().map_or(0, |cs| {
            cs.iter().filter(|c| c.as_array().is_some_and(|c| c.len() == 4)).count()
        }) as i64
    };
    let vertex_stressed: Vec<&Obs<'_>> =
        vertex.iter().filter(|o| o.converged && o.stressed && !o.rigid()).collect();
    if !vertex_stressed.is_empty() {
        if let Some(c) = claims.iter_mut().find(|c| c.claim.starts_with("vertex k_a = 1 floppy")) {
            let explained = vertex_stressed
                .iter()
                .filter(|o| quads(o) > 0 && o.count("self_stresses") == 1 + quads(o))
                .count();
            let extra = format!(
                "{} samples are stressed with G ~ 0 instead (in neither phase); in {explained} of them N_s = 1 + the number of four-sided cells, which cannot reach P = p0 < 4 at A = 1 (a unit square's perimeter is 4)",
                vertex_stressed.len()
            );
            c.note = if c.note.is_empty() { extra } else { format!("{}; {extra}", c.note) };
        }
    }
}

/// The disks' packing fraction, pressure, and prestress against Gram eigenvalues.
pub(super) fn disks(study: &Study<'_>, preset: &Preset) -> Vec<Claim> {
    let disks = &study.disks;
    let mut claims = Vec::new();
    let phis: Vec<f64> = disks.iter().filter_map(|o| o.v["minimization"]["phi"].as_f64()).collect();
    let (pm, psd) = mean_std(&phis);
    claims.push(Claim {
        claim: "disks: packing fraction at jamming phi_J".into(),
        paper: "~0.84".into(),
        measured: format!("{pm:.4}"),
        spread: format!("{psd:.4}"),
        agree: (pm - 0.84).abs() < 0.02,
        note: format!("N = {}, 20% polydispersity (uniform radii)", preset.disks),
    });
    let ps: Vec<f64> = disks.iter().filter_map(|o| o.v["report"]["pressure"].as_f64()).collect();
    let pmax = ps.iter().fold(0.0f64, |a, &b| a.max(b));
    let pmin = ps.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    claims.push(Claim {
        claim: "disks: pressure at one self stress".into(),
        paper: "~1e-8 (quad precision)".into(),
        measured: format!("{pmin:.2e} to {pmax:.2e}"),
        spread: String::new(),
        agree: !ps.is_empty() && pmax <= 1e-6,
        note: format!(
            "double precision, contact network exact, target p <= 5e-7; per packing: {}",
            disks
                .iter()
                .map(|o| format!(
                    "seed {} p = {:.2e} ({} minimisations)",
                    o.seed,
                    o.v["report"]["pressure"].as_f64().unwrap_or(f64::NAN),
                    o.v["minimization"]["minimisations"]
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    });
    let ratios: Vec<f64> = disks
        .iter()
        .map(|o| {
            let med = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
            };
            med(o.spectrum("prestress").iter().map(|x| x.abs()).collect())
                / med(o.spectrum("gram").into_iter().filter(|x| *x > 1e-10).collect())
        })
        .collect();
    let (rm, _) = mean_std(&ratios);
    claims.push(Claim {
        claim: "disks: prestress eigenvalues orders of magnitude below the Gram's (median |P| / median Gram)".into(),
        paper: "several orders of magnitude".into(),
        measured: format!("{rm:.2e}"),
        spread: String::new(),
        agree: rm < 1e-3,
        note: String::new(),
    });
    claims
}

/// The Voronoi model against Sussman and Merkel (Soft Matter 2018): energy-minimised
/// configurations have no unjamming transition. Samples whose minimisation ended on a flip (the
/// minimum on a Voronoi edge of length zero, where E is not differentiable) or short of the force
/// cutoff are in no phase and counted in the note, with the zero counts and G by p0.
pub(super) fn voronoi(obs: &[Obs<'_>], cells: usize) -> Claim {
    let smooth: Vec<&Obs<'_>> = obs.iter().filter(|o| o.converged).collect();
    let rigid = smooth.iter().filter(|o| o.rigid()).count();
    let floppy = smooth.iter().filter(|o| o.floppy()).count();
    let on_flip =
        obs.iter().filter(|o| o.v["minimization"]["on_a_flip"].as_bool() == Some(true)).count();
    let mut values: Vec<f64> = obs.iter().map(|o| o.value).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let by_p0: Vec<String> = values
        .iter()
        .map(|&x| {
            let at: Vec<&&Obs<'_>> = smooth.iter().filter(|o| o.value == x).collect();
            let all = obs.iter().filter(|o| o.value == x).count();
            let (g, _) = mean_std(&at.iter().map(|o| o.g).collect::<Vec<_>>());
            let r = at.iter().filter(|o| o.rigid()).count();
            format!("{x:.2}: {}/{all} minima, {r} rigid, G {g:.2e}", at.len())
        })
        .collect();
    let mut counts: Vec<(i64, i64)> =
        smooth.iter().map(|o| (o.count("rigidity"), o.count("self_stresses"))).collect();
    counts.sort_unstable();
    counts.dedup();
    let gs: Vec<f64> = smooth.iter().filter(|o| o.rigid()).map(|o| o.g).collect();
    let (lo, hi) = gs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &g| (a.min(g), b.max(g)));
    Claim {
        claim: "Voronoi model: energy minima rigid at every p0, no unjamming transition".into(),
        paper: "no unjamming transition (Sussman & Merkel 2018)".into(),
        measured: format!("{rigid} of {} minima rigid, {floppy} floppy", smooth.len()),
        spread: if gs.is_empty() { "-".into() } else { format!("G {lo:.1e} .. {hi:.1e}") },
        agree: floppy == 0 && rigid > 0,
        note: format!(
            "N_cell = {cells}, {} samples; {on_flip} minimisations end on a flip and {} more short of the force cutoff (in no phase); (N0, N_s) of the minima: {counts:?}; by p0: {}",
            obs.len(),
            obs.len() - smooth.len() - on_flip,
            by_p0.join("; ")
        ),
    }
}
