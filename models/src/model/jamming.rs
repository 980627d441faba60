//! Jammed disk packings at one state of self stress (Appendix C).
//!
//! N disks with radii drawn uniformly with standard deviation `polydispersity` times the mean,
//! placed at random in a periodic unit square (L = 1, as the paper), radii scaled to a packing
//! fraction well above jamming and the energy minimised. Then the packing is deflated and
//! re-minimised, bisecting the packing fraction between the lowest jammed state found and the
//! highest unjammed one, until the jammed packing, with its rattlers removed, has exactly one
//! state of self stress: N_c = 2 (N' - 1) + 1 contacts among its N' non-rattlers.
//!
//! Each minimisation is FIRE (unit masses, time steps scaled by the mean diameter) until the
//! force is a small fraction of the contact-force scale, then Newton with the exact Hessian of the
//! one-sided contact energy, over a neighbour list with a skin; the list is rebuilt until every
//! overlapping pair of the result is in it, so the result is a minimum of the true energy.
//! A packing is jammed when its minimum has E > 0; every count comes from the exact contact
//! network (h > 0).

use std::ops::ControlFlow;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::analysis::shear::pressure;
use rigidity_core::relax::fire::{Fire, FireOptions};
use rigidity_core::relax::newton::{Newton, NewtonOptions, NewtonStatus};
use rigidity_core::System;
use serde_json::{json, Map};

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind, PeriodicBox};
use crate::model::disks::{analysed_contacts, pair_system, Disks};
use crate::model::minimize::{tell, Observer, Progress};

/// Settings of the protocol.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JammingOptions {
    /// Number of disks.
    pub n: usize,
    /// Seed of positions and radii.
    pub seed: u64,
    /// Standard deviation of the radii over their mean (uniform distribution).
    pub polydispersity: f64,
    /// Packing fraction of the first minimisation (well above phi_J ~ 0.84).
    pub phi_start: f64,
    /// Deflation step in packing fraction until an unjammed state brackets jamming.
    pub deflation: f64,
    /// Contact stiffness k.
    pub k: f64,
    /// Neighbour-list skin, relative to the pair's contact distance.
    pub skin: f64,
    /// Deflation continues until the packing at one self stress has at most this pressure.
    pub target_pressure: f64,
    /// Most minimisations before giving up.
    pub max_stages: usize,
    /// Most FIRE steps per minimisation.
    pub fire_steps: usize,
}

impl Default for JammingOptions {
    fn default() -> Self {
        Self {
            n: 128,
            seed: 0,
            polydispersity: 0.2,
            phi_start: 0.9,
            deflation: 0.02,
            target_pressure: 5e-7,
            k: 1.0,
            skin: 0.25,
            max_stages: 120,
            fire_steps: 1_000_000,
        }
    }
}

/// One minimised state of the protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// Packing fraction.
    pub phi: f64,
    /// Energy at the minimum.
    pub energy: f64,
    /// max |dE/dx| at the minimum.
    pub max_force: f64,
    /// Pressure -dE/dV.
    pub pressure: f64,
    /// Whether E > 0 at the minimum.
    pub jammed: bool,
    /// Contacts (h > 0) among non-rattlers.
    pub contacts: usize,
    /// Rattlers.
    pub rattlers: Vec<usize>,
    /// N_c - 2 (N' - 1): the self stresses of a generic packing of N' non-rattlers.
    pub self_stresses: i64,
    /// FIRE and Newton steps of this minimisation.
    pub steps: (usize, usize),
    /// Whether the force reached 1e-9 of the contact-force scale (or, at the floor of the
    /// arithmetic where Newton stalls, 1e-3 of it).
    pub converged: bool,
}

impl Stage {
    /// Contacts of an isostatic packing of the non-rattlers, 2 (N' - 1).
    pub fn isostatic(&self, n: usize) -> usize {
        2 * (n - self.rattlers.len()).saturating_sub(1)
    }
}

/// The jammed packing and the stages that led to it.
#[derive(Debug, Clone)]
pub struct Jammed {
    /// The packing (kind `disks`), its protocol in `metadata`.
    pub config: Configuration,
    /// Every minimisation, in order.
    pub stages: Vec<Stage>,
    /// The stage written: the lowest-pressure jammed state with one self stress.
    pub chosen: usize,
}

impl Jammed {
    /// The state written.
    pub fn last(&self) -> &Stage {
        &self.stages[self.chosen]
    }
}

/// Random radii: uniform on mean (1 -+ sqrt(3) polydispersity), scaled to packing fraction phi in
/// the unit box; and uniform random positions.
fn initial(opts: &JammingOptions) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
    if opts.n < 4 {
        return Err(ModelError::Invalid(format!("--n must be at least 4, got {}", opts.n)));
    }
    use crate::memory::{check_memory, PIPELINE_BYTES_PER_CELL};
    check_memory(opts.n, PIPELINE_BYTES_PER_CELL, "jam (one minimisation after another)")?;
    let half_width = 3f64.sqrt() * opts.polydispersity;
    if !(0.0..1.0).contains(&half_width) {
        return Err(ModelError::Invalid(format!(
            "--polydispersity must lie in [0, {:.4}) for positive radii from a uniform distribution, got {}",
            1.0 / 3f64.sqrt(),
            opts.polydispersity
        )));
    }
    if !(opts.phi_start > 0.0 && opts.phi_start < 1.2) {
        return Err(ModelError::Invalid(format!(
            "the starting packing fraction must lie in (0, 1.2), got {}",
            opts.phi_start
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let positions: Vec<f64> = (0..2 * opts.n).map(|_| rng.random::<f64>()).collect();
    let mut radii: Vec<f64> =
        (0..opts.n).map(|_| 1.0 + half_width * (2.0 * rng.random::<f64>() - 1.0)).collect();
    let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let s = (opts.phi_start / area).sqrt();
    radii.iter_mut().for_each(|r| *r *= s);
    Ok((positions, radii))
}

/// What one minimisation at fixed radii reached.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Relaxed {
    energy: f64,
    max_force: f64,
    fire_steps: usize,
    newton_steps: usize,
    pressure: f64,
    converged: bool,
}

/// The lengths one minimisation at fixed radii works in.
struct Scales {
    n: usize,
    /// The mean diameter.
    mean_d: f64,
    /// The smallest diameter.
    dmin: f64,
    /// The neighbour list's skin, relative to a pair's contact distance.
    skin: f64,
}

impl Scales {
    fn new(radii: &[f64], bx: PeriodicBox, opts: &JammingOptions) -> Self {
        let n = radii.len();
        let rmax = radii.iter().fold(0.0f64, |a, &r| a.max(r));
        Self {
            n,
            mean_d: 2.0 * radii.iter().sum::<f64>() / n as f64,
            dmin: 2.0 * radii.iter().fold(f64::INFINITY, |a, &r| a.min(r)),
            // The list must stay within half the box: cutoff 2 rmax (1 + skin) < L / 2.
            skin: opts.skin.min(0.24 * bx.lx.min(bx.ly) / rmax - 1.0).max(0.0),
        }
    }

    /// The contact-force scale sqrt(k) h_rms / d, with h_rms from E = sum f^2 / 2 over the
    /// contacts.
    fn force(&self, sys: &System, energy: f64) -> Result<f64, ModelError> {
        let contacts = sys.residuals()?.iter().filter(|&&f| f > 0.0).count().max(1);
        Ok((2.0 * energy / contacts as f64).sqrt() / self.mean_d)
    }

    /// Whether the energy vanishes to rounding: no disks overlap.
    fn no_overlap(&self, energy: f64) -> bool {
        energy <= 1e-30 * self.n as f64
    }

    /// Whether a disk of `x` has moved from `start` by half the skin: the list must be rebuilt.
    fn moved_too_far(&self, x: &[f64], start: &[f64]) -> bool {
        x.chunks(2)
            .zip(start.chunks(2))
            .any(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) > 0.5 * self.skin * self.dmin)
    }
}

/// The counts and targets of one minimisation at fixed radii, across its rounds.
struct Rounds {
    fire_total: usize,
    newton_total: usize,
    /// FIRE hands over to Newton at this fraction of the contact-force scale.
    fire_fraction: f64,
    /// Rounds that ended unconverged (rebuilds of the list do not count).
    unconverged: usize,
    /// The force FIRE hands over at, last computed (for the observer).
    target: f64,
}

/// Minimise at fixed radii; positions updated in place.
///
/// Rounds of FIRE (down to a fraction of the contact-force scale, tighter each round) and Newton,
/// until Newton brings the force to `1e-9` of that scale (or to the arithmetic's floor); the
/// neighbour list is rebuilt whenever a disk has moved by half its skin.
fn relax(
    positions: &mut [f64],
    radii: &[f64],
    bx: PeriodicBox,
    opts: &JammingOptions,
    observe: Observer<'_>,
) -> Result<Relaxed, ModelError> {
    let scales = Scales::new(radii, bx, opts);
    let mut rounds =
        Rounds { fire_total: 0, newton_total: 0, fire_fraction: 1e-3, unconverged: 0, target: 0.0 };
    // All FIRE steps of this minimisation, rebuilds included, are bounded by 2 fire_steps.
    let fire_cap = 2 * opts.fire_steps;
    for _round in 0..10_000 {
        let disks = Disks { positions, radii, bx };
        let pairs = disks.pairs_within(scales.skin);
        let mut sys = pair_system(&disks, &pairs, opts.k)?;
        let start = positions.to_vec();
        // FIRE crawls near jamming (from either side); Newton gets its turn after a budget that
        // doubles with every round.
        let budget = (20_000usize << rounds.unconverged.min(20))
            .min(opts.fire_steps)
            .min(fire_cap.saturating_sub(rounds.fire_total));
        if fire_to_handover(&mut sys, positions, &scales, budget, &start, &mut rounds, observe)? {
            continue;
        }
        let mut newton =
            Newton::new(&sys, NewtonOptions { force_tol: 1e-16, ..Default::default() })?;
        newton.run(&mut sys, 30)?;
        rounds.newton_total += newton.iterations;
        positions.copy_from_slice(sys.coordinates());
        let (max_force, energy, damping) = (newton.max_force, newton.energy, newton.damping);
        let steps = rounds.newton_total;
        tell(observe, Progress::Newton { steps, max_force, energy, damping })?;
        if scales.moved_too_far(positions, &start) {
            continue;
        }
        // Converged: the force at 1e-9 of the contact-force scale, or Newton at the arithmetic's
        // floor (it stalls: no step lowers energy or force) with the force below 1e-3 of it. At
        // p ~ 1e-8 in the unit box the floor, ~4e-14 in force, is 1e-5 of the scale: the limit
        // of double precision, which the default target p <= 5e-7 stays well above.
        let scale = scales.force(&sys, newton.energy)?;
        let converged = newton.max_force <= 1e-9 * scale
            || (newton.status != NewtonStatus::Running && newton.max_force <= 1e-3 * scale)
            || scales.no_overlap(newton.energy);
        if !converged && rounds.unconverged < 4 && rounds.fire_total < fire_cap {
            rounds.unconverged += 1;
            rounds.fire_fraction = (rounds.fire_fraction * 0.1).max(1e-8);
            continue;
        }
        // A minimum of the true energy only if every overlapping pair is in the list.
        let disks = Disks { positions, radii, bx };
        let listed: std::collections::HashSet<(usize, usize, [i32; 2])> =
            pairs.iter().map(|p| (p.i, p.j, p.shift)).collect();
        if disks.contacts().iter().all(|p| listed.contains(&(p.i, p.j, p.shift))) {
            let asm = sys.assemble()?;
            let d = sys.dilation_parameter().expect("the contact system has a box");
            return Ok(Relaxed {
                energy: newton.energy,
                max_force: newton.max_force,
                fire_steps: rounds.fire_total,
                newton_steps: rounds.newton_total,
                pressure: pressure(&asm, d, bx.volume(), 2),
                converged,
            });
        }
    }
    Err(ModelError::Invalid(
        "the neighbour list kept missing contacts: the minimisation does not settle".into(),
    ))
}

/// One FIRE run of [`relax`] from rest, within `budget` steps, until the force falls to the
/// handover fraction of the contact-force scale (checked every 200 steps), the overlaps vanish,
/// or a disk has moved by half the skin from `start`; `positions` updated to its end. Whether
/// the neighbour list must be rebuilt.
fn fire_to_handover(
    sys: &mut System,
    positions: &mut [f64],
    scales: &Scales,
    budget: usize,
    start: &[f64],
    rounds: &mut Rounds,
    observe: Observer<'_>,
) -> Result<bool, ModelError> {
    let fire_opts = FireOptions {
        dt: 1e-3 * scales.mean_d,
        dt_max: 0.1 * scales.mean_d,
        force_tol: 0.0,
        ..Default::default()
    };
    let mut fire = Fire::new(sys, fire_opts)?;
    let mut rebuild = false;
    loop {
        let until = (fire.iterations + 10).min(budget);
        fire.run(sys, until)?;
        let steps = rounds.fire_total + fire.iterations;
        let (max_force, target) = (fire.max_force, rounds.target);
        if let Err(e) = tell(observe, Progress::Fire { steps, max_force, target }) {
            positions.copy_from_slice(sys.coordinates());
            return Err(e.into());
        }
        if scales.moved_too_far(sys.coordinates(), start) {
            rebuild = true;
            break;
        }
        if fire.iterations % 200 != 0 && !scales.no_overlap(fire.energy) {
            continue;
        }
        let scale = scales.force(sys, fire.energy)?;
        rounds.target = rounds.fire_fraction * scale;
        if scales.no_overlap(fire.energy)
            || fire.max_force <= rounds.fire_fraction * scale
            || fire.max_force < 1e-15
            || fire.iterations >= budget
        {
            break;
        }
    }
    rounds.fire_total += fire.iterations;
    positions.copy_from_slice(sys.coordinates());
    Ok(rebuild)
}

/// What [`minimize_disks`] reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiskMinimization {
    /// E at the end.
    pub energy: f64,
    /// Largest |dE/dx| at the end.
    pub max_force: f64,
    /// FIRE steps, over every rebuild of the neighbour list.
    pub fire_steps: usize,
    /// Newton steps.
    pub newton_steps: usize,
    /// Whether the force reached 1e-9 of the contact-force scale (or the arithmetic's floor).
    pub converged: bool,
}

/// Minimise a `disks` configuration at its radii, in place, as the jamming protocol does: the
/// neighbour list is rebuilt whenever a disk has moved by half its skin, and the result is a
/// minimum of the true energy, every overlapping pair in the list. (A system built from the
/// starting contacts alone would miss the contacts that form on the way.) `observe` sees each
/// stretch of ten FIRE steps and each Newton run; its break ends the minimisation with
/// [`ModelError::Interrupted`], `cfg` at the state reached.
pub fn minimize_disks(
    cfg: &mut Configuration,
    fire_steps: usize,
    observe: Observer<'_>,
) -> Result<DiskMinimization, ModelError> {
    let k = crate::model::disks::stiffness(cfg)?;
    let bx = crate::model::disks::disks_of(cfg)?.bx;
    let opts = JammingOptions { k, fire_steps, ..Default::default() };
    let radii = cfg.radii.clone();
    let r = relax(&mut cfg.positions, &radii, bx, &opts, observe)?;
    Ok(DiskMinimization {
        energy: r.energy,
        max_force: r.max_force,
        fire_steps: r.fire_steps,
        newton_steps: r.newton_steps,
        converged: r.converged,
    })
}

fn stage(positions: &[f64], radii: &[f64], bx: PeriodicBox, r: Relaxed) -> Stage {
    let disks = Disks { positions, radii, bx };
    let (kept, rattler) = analysed_contacts(&disks);
    let non_rattlers = rattler.iter().filter(|r| !**r).count();
    let jammed = r.energy > 1e-26 * radii.len() as f64 && non_rattlers > 0;
    Stage {
        phi: disks.packing_fraction(),
        energy: r.energy,
        max_force: r.max_force,
        pressure: r.pressure,
        jammed,
        contacts: kept.len(),
        rattlers: (0..radii.len()).filter(|&i| rattler[i]).collect(),
        self_stresses: if non_rattlers > 0 {
            kept.len() as i64 - 2 * (non_rattlers as i64 - 1)
        } else {
            0
        },
        steps: (r.fire_steps, r.newton_steps),
        converged: r.converged,
    }
}

/// Run the protocol. `progress` sees every stage as it finishes.
pub fn jam(opts: &JammingOptions, mut progress: impl FnMut(&Stage)) -> Result<Jammed, ModelError> {
    let (mut positions, mut radii) = initial(opts)?;
    let bx = PeriodicBox { lx: 1.0, ly: 1.0, gamma: 0.0, lz: None };
    Disks { positions: &positions, radii: &radii, bx }.validate()?;
    let r = relax(&mut positions, &radii, bx, opts, &mut |_| ControlFlow::Continue(()))?;
    let first = stage(&positions, &radii, bx, r);
    progress(&first);
    if !first.jammed {
        return Err(ModelError::Invalid(format!(
            "the start at phi = {} did not jam; raise the starting packing fraction",
            opts.phi_start
        )));
    }
    let mut stages = vec![first];
    let (mut hi_pos, mut hi_radii, mut hi_phi) = (positions.clone(), radii.clone(), stages[0].phi);
    let mut lo_phi: Option<f64> = None;
    let (mut best_pos, mut best_radii) = (positions.clone(), radii.clone());
    let mut hi = 0usize;
    // The lowest-pressure jammed state with one self stress so far.
    let mut one: Option<usize> = (stages[0].self_stresses == 1 && stages[0].converged).then_some(0);
    let done = |one: Option<usize>, stages: &[Stage]| {
        one.is_some_and(|i| stages[i].pressure <= opts.target_pressure)
    };
    // When a jammed basin ends above the target pressure (the smallest deflation unjams it), the
    // search goes on from the unjammed side: the unjammed packing is compressed, by a step that
    // doubles until it jams, into a new basin, and the bisection resumes there.
    let (mut lo_pos, mut lo_radii) = (positions.clone(), radii.clone());
    let mut reinflate: Option<f64> = None;
    let mut restarts = 0;
    while !done(one, &stages) {
        // (Relative 1e-13, not a few ulps: phi is recomputed from the rescaled radii, and its rounding
        // must not keep a closed bracket open.)
        let exhausted = lo_phi.is_some_and(|lo| hi_phi - lo <= 1e-13 * hi_phi);
        if exhausted && reinflate.is_none() && restarts < 3 {
            restarts += 1;
            reinflate = Some(1e-6);
        }
        if (exhausted && reinflate.is_none()) || stages.len() >= opts.max_stages {
            if one.is_some() {
                break;
            }
            return Err(ModelError::Invalid(format!(
                "no packing with one state of self stress after {} minimisations (lowest jammed: N_s = {} at phi = {:.15}, pressure {:.3e})",
                stages.len(),
                stages[hi].self_stresses,
                stages[hi].phi,
                stages[hi].pressure
            )));
        }
        let (phi, base_pos, base_radii, base_phi) = match (reinflate, lo_phi) {
            (Some(step), Some(lo)) => (lo + step, &lo_pos, &lo_radii, lo),
            (_, None) => (hi_phi - opts.deflation, &hi_pos, &hi_radii, hi_phi),
            (None, Some(lo)) => (0.5 * (hi_phi + lo), &hi_pos, &hi_radii, hi_phi),
        };
        positions.copy_from_slice(base_pos);
        let s = (phi / base_phi).sqrt();
        radii.iter_mut().zip(base_radii).for_each(|(r, h)| *r = h * s);
        let r = relax(&mut positions, &radii, bx, opts, &mut |_| ControlFlow::Continue(()))?;
        let st = stage(&positions, &radii, bx, r);
        progress(&st);
        if st.jammed {
            reinflate = None;
            hi_pos.copy_from_slice(&positions);
            hi_radii.copy_from_slice(&radii);
            hi_phi = st.phi;
            hi = stages.len();
            if st.self_stresses == 1
                && st.converged
                && one.is_none_or(|i| st.pressure < stages[i].pressure)
            {
                one = Some(hi);
                best_pos.copy_from_slice(&positions);
                best_radii.copy_from_slice(&radii);
            }
        } else {
            reinflate = reinflate.map(|step| 2.0 * step);
            lo_phi = Some(st.phi);
            lo_pos.copy_from_slice(&positions);
            lo_radii.copy_from_slice(&radii);
        }
        stages.push(st);
    }
    let best = one.expect("the loop ends with a packing at one self stress");
    let config = packing(opts, &stages, best, &best_pos, best_radii, bx);
    Ok(Jammed { config, stages, chosen: best })
}

/// The configuration of the chosen packing (positions wrapped into the box), with the protocol
/// and the packing's numbers as metadata.
fn packing(
    opts: &JammingOptions,
    stages: &[Stage],
    best: usize,
    positions: &[f64],
    radii: Vec<f64>,
    bx: PeriodicBox,
) -> Configuration {
    let last = &stages[best];
    let wrapped: Vec<f64> = positions.iter().map(|x| x - x.floor()).collect();
    let mut params = Map::new();
    params.insert("k".into(), json!(opts.k));
    let mut metadata = Map::new();
    metadata.insert(
        "preparation".into(),
        json!({
            "generator": "jamming by deflation (bisection in packing fraction to one state of self stress)",
            "n": opts.n, "seed": opts.seed, "polydispersity": opts.polydispersity,
            "radius_distribution": "uniform", "phi_start": opts.phi_start,
        }),
    );
    metadata.insert(
        "jamming".into(),
        json!({
            "phi": last.phi, "pressure": last.pressure, "energy": last.energy, "max_force": last.max_force,
            "contacts": last.contacts, "isostatic": last.isostatic(opts.n),
            "excess_contacts": last.contacts as i64 - last.isostatic(opts.n) as i64,
            "rattlers": last.rattlers, "minimisations": stages.len(),
        }),
    );
    Configuration {
        kind: Kind::Disks,
        periodic_box: Some(bx),
        dim: 2,
        positions: wrapped,
        params,
        edges: Vec::new(),
        cells: Vec::new(),
        radii,
        pinned: Vec::new(),
        model: None,
        metadata,
    }
}
