//! Soft disks (kind `disks`): harmonic contacts h = 1 - rho / (r_i + r_j), E = (k/2) sum h^2 Theta(h),
//! in a periodic box with Lees-Edwards shear.
//!
//! Contacts are found by a cell list in the box's fractional coordinates (O(N)); the contact
//! constraint is the DSL's [`disk_overlap`](crate::model::constraints::DiskOverlap), f = sqrt(k) h, made
//! one-sided by [`OneSided`]. Rattlers (disks with fewer than three contacts, removed
//! iteratively) are not degrees of freedom of the analysed system.

use rigidity_core::constraint::dsl::KernelSet;
use rigidity_core::constraint::one_sided::OneSided;
use rigidity_core::system::motions::translations;
use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::{Configuration, PeriodicBox};
use crate::model::constraints::{DiskOverlap, DiskOverlapParams};

/// A pair of disks through one periodic image: disk `j` is seen from disk `i` shifted by
/// `shift[0] a1 + shift[1] a2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    /// First disk.
    pub i: usize,
    /// Second disk.
    pub j: usize,
    /// Image of `j`.
    pub shift: [i32; 2],
}

/// Geometry of disks in a sheared periodic box: positions (x, y flat), radii, box.
#[derive(Debug, Clone, Copy)]
pub struct Disks<'a> {
    /// Positions, `2 * n` numbers.
    pub positions: &'a [f64],
    /// Radii, `n` numbers.
    pub radii: &'a [f64],
    /// The box.
    pub bx: PeriodicBox,
}

impl Disks<'_> {
    /// Number of disks.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// Minimum-image separation from `i` to `j` in the sheared box: (shift, d) with
    /// d = x_j - x_i + shift . (a1, a2). Exact for pairs closer than half the box widths.
    pub fn separation(&self, i: usize, j: usize) -> ([i32; 2], [f64; 2]) {
        let PeriodicBox { lx, ly, gamma, .. } = self.bx;
        let p = self.positions;
        let (dx, dy) = (p[2 * j] - p[2 * i], p[2 * j + 1] - p[2 * i + 1]);
        let sy = -(dy / ly).round();
        let dx = dx + sy * gamma * ly;
        let sx = -(dx / lx).round();
        ([sx as i32, sy as i32], [dx + sx * lx, dy + sy * ly])
    }

    /// Overlap h = 1 - rho / (r_i + r_j) of a pair by minimum image.
    pub fn overlap(&self, i: usize, j: usize) -> f64 {
        let (_, d) = self.separation(i, j);
        1.0 - d[0].hypot(d[1]) / (self.radii[i] + self.radii[j])
    }

    /// The widths of the box across its two pairs of sides.
    pub fn widths(&self) -> [f64; 2] {
        [self.bx.lx / (1.0 + self.bx.gamma * self.bx.gamma).sqrt(), self.bx.ly]
    }

    /// Every pair with centre distance below `(r_i + r_j) (1 + skin)`, by a cell list over the
    /// fractional coordinates; each pair once, `i < j`, sorted.
    pub fn pairs_within(&self, skin: f64) -> Vec<Pair> {
        let n = self.len();
        let rmax = self.radii.iter().fold(0.0f64, |a, &r| a.max(r));
        let cutoff = 2.0 * rmax * (1.0 + skin);
        let PeriodicBox { lx, ly, gamma, .. } = self.bx;
        // Fractional coordinates u = (x - gamma y) / lx, v = y / ly: a pair within the cutoff
        // differs by at most cutoff (1 + |gamma|) / lx in u and cutoff / ly in v.
        let ncx = ((lx / (cutoff * (1.0 + gamma.abs()))).floor() as usize).min(1 << 12);
        let ncy = ((ly / cutoff).floor() as usize).min(1 << 12);
        let mut out = Vec::new();
        let consider = |i: usize, j: usize, out: &mut Vec<Pair>| {
            let (shift, d) = self.separation(i, j);
            if d[0].hypot(d[1]) < (self.radii[i] + self.radii[j]) * (1.0 + skin) {
                let (a, b, s) = if i < j { (i, j, shift) } else { (j, i, [-shift[0], -shift[1]]) };
                out.push(Pair { i: a, j: b, shift: s });
            }
        };
        if ncx < 3 || ncy < 3 {
            for i in 0..n {
                for j in i + 1..n {
                    consider(i, j, &mut out);
                }
            }
        } else {
            let cell_of = |i: usize| {
                let (x, y) = (self.positions[2 * i], self.positions[2 * i + 1]);
                let (u, v) = ((x - gamma * y) / lx, y / ly);
                let cu = ((u - u.floor()) * ncx as f64) as usize % ncx;
                let cv = ((v - v.floor()) * ncy as f64) as usize % ncy;
                (cu, cv)
            };
            let mut head = vec![usize::MAX; ncx * ncy];
            let mut next = vec![usize::MAX; n];
            let cells: Vec<(usize, usize)> = (0..n).map(cell_of).collect();
            for i in (0..n).rev() {
                let c = cells[i].1 * ncx + cells[i].0;
                next[i] = head[c];
                head[c] = i;
            }
            for i in 0..n {
                let (cu, cv) = cells[i];
                for dv in [ncy - 1, 0, 1] {
                    for du in [ncx - 1, 0, 1] {
                        let c = ((cv + dv) % ncy) * ncx + (cu + du) % ncx;
                        let mut j = head[c];
                        while j != usize::MAX {
                            if j > i {
                                consider(i, j, &mut out);
                            }
                            j = next[j];
                        }
                    }
                }
            }
        }
        out.sort_unstable_by_key(|p| (p.i, p.j));
        out
    }

    /// The contacts: pairs with h > 0.
    pub fn contacts(&self) -> Vec<Pair> {
        self.pairs_within(0.0)
    }

    /// Packing fraction sum(pi r^2) / V.
    pub fn packing_fraction(&self) -> f64 {
        self.radii.iter().map(|r| std::f64::consts::PI * r * r).sum::<f64>() / self.bx.volume()
    }

    /// Check what the contact model needs: positive radii, a box at least two largest diameters
    /// wide, no two disks at the same point.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.positions.len() != 2 * self.radii.len() {
            return Err(ModelError::Key {
                key: "radii".into(),
                message: format!(
                    "expected one radius per position ({}), found {}",
                    self.positions.len() / 2,
                    self.radii.len()
                ),
            });
        }
        if let Some((i, r)) =
            self.radii.iter().enumerate().find(|(_, r)| !(**r > 0.0) || !r.is_finite())
        {
            return Err(ModelError::Key {
                key: format!("radii[{i}]"),
                message: format!("radius must be positive and finite, found {r}"),
            });
        }
        let dmax = 2.0 * self.radii.iter().fold(0.0f64, |a, &r| a.max(r));
        let w = self.widths();
        if w[0] < 2.0 * dmax || w[1] < 2.0 * dmax {
            return Err(ModelError::Key {
                key: "box".into(),
                message: format!(
                    "the box (widths {:.6} x {:.6}) must be at least two largest diameters ({:.6}) across, or a disk would touch its own image",
                    w[0],
                    w[1],
                    2.0 * dmax
                ),
            });
        }
        for p in self.pairs_within(0.0) {
            let (_, d) = self.separation(p.i, p.j);
            if d[0].hypot(d[1]) <= 1e-12 * (self.radii[p.i] + self.radii[p.j]) {
                return Err(ModelError::Invalid(format!(
                    "disks {} and {} are at the same position: their contact has no direction",
                    p.i, p.j
                )));
            }
        }
        Ok(())
    }
}

/// Disks with fewer than `d + 1 = 3` contacts, removed iteratively (removing one can make its
/// neighbours rattlers). Returns a flag per disk.
pub fn rattlers(n: usize, contacts: &[Pair]) -> Vec<bool> {
    let mut rattler = vec![false; n];
    loop {
        let mut z = vec![0usize; n];
        for c in contacts.iter().filter(|c| !rattler[c.i] && !rattler[c.j]) {
            z[c.i] += 1;
            z[c.j] += 1;
        }
        let mut changed = false;
        for i in 0..n {
            if !rattler[i] && z[i] < 3 {
                rattler[i] = true;
                changed = true;
            }
        }
        if !changed {
            return rattler;
        }
    }
}

/// The contact system over `pairs` (one-sided overlaps, f = sqrt(k) max(h, 0)) on all disks of
/// `disks`: parameters `gamma` and `dilation`, two translations.
pub fn pair_system(disks: &Disks<'_>, pairs: &[Pair], k: f64) -> Result<System, ModelError> {
    let PeriodicBox { lx, ly, .. } = disks.bx;
    let n = disks.len();
    let mut b = System::builder(disks.positions.to_vec(), 2);
    let lattice = b.periodic_box(disks.bx);
    let (gv, ev) = (lattice.gamma_var, lattice.dilation_var);
    let mut set = KernelSet::<DiskOverlap>::named("contact");
    let c = k.sqrt();
    for p in pairs {
        let sigma = disks.radii[p.i] + disks.radii[p.j];
        set.push(
            &[2 * p.i, 2 * p.i + 1, 2 * p.j, 2 * p.j + 1, gv, ev],
            DiskOverlapParams { shift: [p.shift[0] as f64, p.shift[1] as f64], lx, ly, sigma, c },
        )?;
    }
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    Ok(b.constraints(OneSided::new(set))
        .trivial_motions(translations(n, 2, &dof, 2 * n))
        .build()?)
}

/// The disks of a configuration, validated.
pub fn disks_of(cfg: &Configuration) -> Result<Disks<'_>, ModelError> {
    let bx =
        cfg.periodic_box.ok_or_else(|| ModelError::Invalid("disks need a periodic box".into()))?;
    let d = Disks { positions: &cfg.positions, radii: &cfg.radii, bx };
    d.validate()?;
    Ok(d)
}

/// The stiffness `params.k`, non-negative.
pub fn stiffness(cfg: &Configuration) -> Result<f64, ModelError> {
    let k = cfg.param("k")?;
    if !(k >= 0.0) {
        return Err(ModelError::Key {
            key: "params.k".into(),
            message: format!("stiffness must be non-negative, found {k}"),
        });
    }
    Ok(k)
}

/// The contacts the analysis keeps: pairs with h > 0 between disks that are not rattlers, in
/// the configuration's disk indices and the order of the analysed system's constraints; and a
/// rattler flag per disk.
pub fn analysed_contacts(disks: &Disks<'_>) -> (Vec<Pair>, Vec<bool>) {
    let contacts = disks.contacts();
    let rattler = rattlers(disks.len(), &contacts);
    let kept = contacts.into_iter().filter(|p| !rattler[p.i] && !rattler[p.j]).collect();
    (kept, rattler)
}

/// The analysed system of a `disks` configuration: the contacts (h > 0) among the disks that
/// are not rattlers, the rattlers' coordinates dropped. Returns the system and the rattlers.
pub fn disk_system(cfg: &Configuration) -> Result<(System, Vec<usize>), ModelError> {
    let disks = disks_of(cfg)?;
    let k = stiffness(cfg)?;
    let (contacts, rattler) = analysed_contacts(&disks);
    let keep: Vec<usize> = (0..disks.len()).filter(|&i| !rattler[i]).collect();
    if keep.is_empty() {
        return Err(ModelError::Invalid(
            "every disk is a rattler: the packing is not jammed (no disk has three contacts)"
                .into(),
        ));
    }
    let mut index = vec![usize::MAX; disks.len()];
    for (new, &old) in keep.iter().enumerate() {
        index[old] = new;
    }
    let positions: Vec<f64> =
        keep.iter().flat_map(|&i| [cfg.positions[2 * i], cfg.positions[2 * i + 1]]).collect();
    let radii: Vec<f64> = keep.iter().map(|&i| cfg.radii[i]).collect();
    let pairs: Vec<Pair> =
        contacts.iter().map(|p| Pair { i: index[p.i], j: index[p.j], shift: p.shift }).collect();
    let sub = Disks { positions: &positions, radii: &radii, bx: disks.bx };
    let system = pair_system(&sub, &pairs, k)?;
    Ok((system, (0..disks.len()).filter(|&i| rattler[i]).collect()))
}
