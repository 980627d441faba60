//! Energy minimisation of the models: the engine's FIRE -> Newton schedule
//! ([`rigidity_core::relax::schedule`]) for a model of fixed topology, and the vertex model's
//! T1 transitions as a [`Topology`] of the engine's schedule for a changing one
//! ([`rigidity_core::relax::topology`]).

use std::collections::HashMap;
use std::ops::ControlFlow;

use rigidity_core::relax::topology::{minimize_topology, Offer, Start, Topology};
use rigidity_core::System;

pub use rigidity_core::relax::schedule::{
    handover_for, minimize, minimize_observed, tell, MinimizeOptions, MinimizeReport, Observer,
    Progress, CRAWL_ENERGY, EARLY_HANDOVER, LARGE_SYSTEM_DOFS, NEWTON_WINDOW, ROUNDS,
    ROUND_REDUCTION,
};

use crate::error::ModelError;
use crate::format::config::Configuration;
use crate::model::t1::{edge_lengths, t1};
use crate::model::vertex::{first_bad_cell, validate, vertex_system};

/// A fingerprint of a tiling: every cell's corners and their image shifts, in order.
fn tiling_hash(cfg: &Configuration) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for cell in &cfg.cells {
        cell.len().hash(&mut h);
        for c in cell {
            (c.v, c.shift).hash(&mut h);
        }
    }
    h.finish()
}

/// T1 settings of the vertex-model minimisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct T1Options {
    /// An edge shorter than this undergoes a T1 transition (paper: 0.01).
    pub threshold: f64,
    /// Length of the new edge.
    pub new_length: f64,
    /// FIRE steps between edge checks.
    pub check_every: usize,
    /// At most this many transitions (a guard against flip-flopping).
    pub max_transitions: usize,
}

impl Default for T1Options {
    fn default() -> Self {
        Self { threshold: 0.01, new_length: 0.015, check_every: 1, max_transitions: 100_000 }
    }
}

/// What a vertex-model minimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexReport {
    /// The last minimisation's report (FIRE and Newton steps summed over restarts).
    pub minimize: MinimizeReport,
    /// T1 transitions performed.
    pub transitions: usize,
    /// T1 transitions refused because they raised the energy.
    pub refused: usize,
    /// Restarts at a tiling met before (each refuses the T1s taken from that tiling last time).
    pub revisits: usize,
}

/// Minimise a vertex model with T1 transitions: the engine's schedule for a changing topology
/// ([`minimize_topology`]) with the tiling's transitions of [`T1Tiling`]. The configuration is
/// updated in place.
pub fn minimize_vertex(
    cfg: &mut Configuration,
    opts: &MinimizeOptions,
    t1o: &T1Options,
) -> Result<VertexReport, ModelError> {
    minimize_vertex_observed(cfg, opts, t1o, &mut |_| ControlFlow::Continue(()))
}

/// [`minimize_vertex`], reporting FIRE's progress at every T1 check and each Newton run's end to
/// `observe`; on a break `cfg` holds the last configuration FIRE or Newton reached.
pub fn minimize_vertex_observed(
    cfg: &mut Configuration,
    opts: &MinimizeOptions,
    t1o: &T1Options,
    observe: Observer<'_>,
) -> Result<VertexReport, ModelError> {
    let mut tiling = T1Tiling::new(cfg, *t1o);
    let minimize = minimize_topology(&mut tiling, opts, observe)?;
    let (transitions, refused, revisits) = (tiling.transitions, tiling.refused, tiling.revisits);
    Ok(VertexReport { minimize, transitions, refused, revisits })
}

/// A vertex model's tiling as the minimiser's [`Topology`]: a cell folded over itself is
/// unfolded by a T1 of one of its edges (the shortest first) that leaves the tiling valid; an
/// edge shorter than the threshold is flipped when the flip lowers the energy, or whatever the
/// energy when it has shrunk below a tenth of the threshold (so that no zero-length edge is ever
/// left; after Newton, only then). A tiling met again refuses the voluntary T1s taken from it
/// before, so that a tissue cannot cycle between tilings (a flip, a cell folding, the unfolding
/// flip leading back).
pub struct T1Tiling<'c> {
    cfg: &'c mut Configuration,
    t1o: T1Options,
    /// T1 transitions performed.
    pub transitions: usize,
    /// T1 transitions refused because they raised the energy.
    pub refused: usize,
    /// Runs begun at a tiling met before (other than a return to the last valid state).
    pub revisits: usize,
    /// The fingerprint of the current tiling.
    tiling: u64,
    /// Every tiling a run began from, with the voluntary T1s (those that lowered E) taken from it.
    visited: HashMap<u64, Vec<(usize, usize)>>,
    /// The edges (cell, corner) not to flip voluntarily in this run: refused, or taken from this
    /// tiling before. A refused edge is looked at again once it is short enough to be forced.
    skip: Vec<(usize, usize)>,
    /// The system of a T1 just taken, built to compare its energy, for the next run.
    built: Option<System>,
}

impl<'c> T1Tiling<'c> {
    /// The tiling of `cfg`, which the minimisation updates in place.
    pub fn new(cfg: &'c mut Configuration, t1o: T1Options) -> Self {
        Self {
            cfg,
            t1o,
            transitions: 0,
            refused: 0,
            revisits: 0,
            tiling: 0,
            visited: HashMap::new(),
            skip: Vec::new(),
            built: None,
        }
    }

    /// The length of edge `k` of cell `ci`.
    fn edge_length(&self, ci: usize, k: usize) -> f64 {
        let cfg = &*self.cfg;
        let m = cfg.cells[ci].len();
        let b = cfg.periodic_box.expect("vertex models have a box");
        let (p, q) = (cfg.cells[ci][k], cfg.cells[ci][(k + 1) % m]);
        let (sp, sq) = (b.shift(p.shift[0], p.shift[1]), b.shift(q.shift[0], q.shift[1]));
        let dx = cfg.positions[2 * q.v] + sq[0] - cfg.positions[2 * p.v] - sp[0];
        let dy = cfg.positions[2 * q.v + 1] + sq[1] - cfg.positions[2 * p.v + 1] - sp[1];
        (dx * dx + dy * dy).sqrt()
    }

    /// A T1 of edge `k` of cell `a` that leaves the tiling valid, within the transitions'
    /// limit; the configuration unchanged if there is none.
    fn valid_t1(&mut self, a: usize, k: usize) -> Result<bool, ModelError> {
        let saved = self.cfg.clone();
        if self.transitions < self.t1o.max_transitions
            && t1(self.cfg, a, k, self.t1o.new_length)?
            && validate(self.cfg).is_ok()
        {
            self.transitions += 1;
            return Ok(true);
        }
        *self.cfg = saved;
        Ok(false)
    }

    /// The shortest edge below the threshold that may be flipped now, voluntarily or forced.
    fn short_edge(&self) -> Option<(usize, usize, f64)> {
        let threshold = self.t1o.threshold;
        edge_lengths(self.cfg)
            .into_iter()
            .filter(|e| {
                e.2 < threshold && (e.2 < 0.1 * threshold || !self.skip.contains(&(e.0, e.1)))
            })
            .min_by(|x, y| x.2.total_cmp(&y.2))
    }

    /// Flip the short edge (a, k) of length `len` if that lowers E below `energy`, or if it is
    /// forced; otherwise refuse it for the rest of this run.
    fn flip(&mut self, a: usize, k: usize, len: f64, energy: f64) -> Result<bool, ModelError> {
        if self.transitions >= self.t1o.max_transitions {
            return Err(ModelError::Invalid(format!(
                "more than {} T1 transitions: the minimisation flip-flops",
                self.t1o.max_transitions
            )));
        }
        let saved = self.cfg.clone();
        if t1(self.cfg, a, k, self.t1o.new_length)? {
            // A flip that leaves the tiling invalid (a cell not simple) is refused too.
            let after = vertex_system(self.cfg).ok();
            let forced = len < 0.1 * self.t1o.threshold;
            if let Some((system, after)) = after.and_then(|s| s.energy().ok().map(|e| (s, e))) {
                if after < energy || forced {
                    self.transitions += 1;
                    if !forced {
                        self.visited.entry(self.tiling).or_default().push((a, k));
                    }
                    self.built = Some(system);
                    return Ok(true);
                }
            }
            self.refused += 1;
        }
        *self.cfg = saved;
        self.skip.push((a, k));
        Ok(false)
    }
}

impl Topology for T1Tiling<'_> {
    type Error = ModelError;

    fn system(&mut self, start: Start) -> Result<System, ModelError> {
        let system = match self.built.take() {
            Some(s) => s,
            None => vertex_system(self.cfg)?,
        };
        self.tiling = tiling_hash(self.cfg);
        self.skip = match self.visited.get(&self.tiling) {
            Some(taken) => {
                // (A return to the last valid state is at the tiling it left: not a revisit.)
                if start != Start::Restored {
                    self.revisits += 1;
                }
                taken.clone()
            }
            None => Vec::new(),
        };
        self.visited.entry(self.tiling).or_default();
        Ok(system)
    }

    fn coordinates(&self) -> &[f64] {
        &self.cfg.positions
    }

    fn set_coordinates(&mut self, x: &[f64]) {
        self.cfg.positions.copy_from_slice(x);
    }

    /// The cells simple and counterclockwise (the combinatorics stay valid: every T1 taken is
    /// checked in full).
    fn validate(&self) -> Result<(), String> {
        first_bad_cell(self.cfg).map_or(Ok(()), |(_, why)| Err(why))
    }

    /// A T1 of the folded cell's edges, the shortest first, that leaves a valid tiling.
    fn mend(&mut self) -> Result<bool, ModelError> {
        let Some((ci, _)) = first_bad_cell(self.cfg) else { return Ok(false) };
        let mut order: Vec<usize> = (0..self.cfg.cells[ci].len()).collect();
        order.sort_by(|&x, &y| self.edge_length(ci, x).total_cmp(&self.edge_length(ci, y)));
        for k in order {
            if self.valid_t1(ci, k)? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    fn change(&mut self, offer: Offer) -> Result<bool, ModelError> {
        match offer {
            Offer::Fire { energy } => match self.short_edge() {
                Some((a, k, len)) => self.flip(a, k, len, energy),
                None => Ok(false),
            },
            // Newton moved an edge below a tenth of the threshold: flip it. (A minimum with an
            // edge between a tenth of the threshold and the threshold is kept: flipping it and
            // minimising again can bring it back, the flip-flop a floppy tissue, where edge
            // lengths cost nothing, falls into.)
            Offer::Newton => {
                let shortest =
                    edge_lengths(self.cfg).into_iter().min_by(|x, y| x.2.total_cmp(&y.2));
                match shortest.filter(|e| e.2 < 0.1 * self.t1o.threshold) {
                    Some((a, k, _)) => self.valid_t1(a, k),
                    None => Ok(false),
                }
            }
        }
    }

    fn check_every(&self) -> usize {
        self.t1o.check_every
    }
}
