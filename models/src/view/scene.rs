//! What a page draws, as data: the configuration's points and elements, one colouring field per
//! constraint (the residuals f_a, each self stress, the certificate stress) and the modes u over
//! the points, which the page animates as x + A sin(wt) u.
//!
//! Every constraint is drawn on an element: a bar (two points and the image shift of the second)
//! or a polygon (corners with their image shifts; open for a stencil of three or more points
//! that reads no polygon). A family of constraints paints its elements' stroke or fill, so a
//! vertex model's cell shows its area residual as the fill and its perimeter residual as the
//! outline.

use serde::Serialize;

use rigidity_core::analysis::modes::ModeBases;
use rigidity_core::analysis::Analysis;
use rigidity_core::faer::Mat;
use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};
use crate::model::disks::{analysed_contacts, disks_of, Pair};
use crate::model::user::user_system_with_sites;
use crate::view::encode::{f32_base64, i32_base64};

/// How a family of constraints colours its elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Paint {
    /// The element's line (a bar, a polygon's outline).
    Stroke,
    /// The polygon's inside.
    Fill,
}

/// A family of constraints, the rows `first..first + count`, each on one element.
#[derive(Debug, Clone, Serialize)]
pub struct Family {
    /// Its name ("springs", "area", ...).
    pub name: String,
    /// `"bars"` or `"polygons"`.
    pub elements: &'static str,
    /// First row.
    pub first: usize,
    /// Rows.
    pub count: usize,
    /// Element of each row, base64 i32.
    pub targets: String,
    /// What the family colours.
    pub paint: Paint,
    /// What the hover reports of an element: `"length"`, `"area"`, `"overlap"`.
    pub measure: &'static str,
    /// +1 where f > 0 is tension (a stretched bar), -1 where it is compression (a contact's
    /// overlap): the page colours tension red and compression blue.
    pub tension_sign: i8,
    /// What the sign of f means, for the legend.
    pub meaning: &'static str,
}

/// The elements a configuration is drawn with, before encoding.
#[derive(Debug, Default)]
pub(crate) struct Elements {
    /// `[i, j, sx, sy]` per bar.
    pub bars: Vec<[i32; 4]>,
    /// Corners `(point, shift)` per polygon, and whether it is closed.
    pub polygons: Vec<(Vec<(usize, [i32; 2])>, bool)>,
    /// The families, with their rows' targets.
    pub families: Vec<FamilyRows>,
}

/// A family before encoding.
#[derive(Debug)]
pub(crate) struct FamilyRows {
    pub name: String,
    pub elements: &'static str,
    pub targets: Vec<usize>,
    pub paint: Paint,
    pub measure: &'static str,
    pub tension_sign: i8,
    pub meaning: &'static str,
}

impl FamilyRows {
    fn new(name: &str, elements: &'static str, targets: Vec<usize>, paint: Paint) -> Self {
        let measure = if elements == "bars" { "length" } else { "area" };
        let meaning = "f > 0 red, f < 0 blue";
        Self { name: name.into(), elements, targets, paint, measure, tension_sign: 1, meaning }
    }
}

/// A colouring: one number per constraint row.
#[derive(Debug, Clone, Serialize)]
pub struct Field {
    /// Its name ("residual f", "self stress 1", ...).
    pub name: String,
    /// Values, base64 f32, one per row.
    pub values: String,
}

/// A displacement to animate: one `dim`-vector per point, largest point displacement 1.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Its name ("zero mode 1", "Hessian 3", "second-order witness").
    pub name: String,
    /// Its eigenvalue, where it has one.
    pub eigenvalue: Option<f64>,
    /// Components, base64 f32, `dim` per point.
    pub u: String,
}

/// The box, for drawing: a1 = (lx, 0), a2 = (gamma ly, ly).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BoxView {
    /// Side along x.
    pub lx: f64,
    /// Side along y.
    pub ly: f64,
    /// Shear.
    pub gamma: f64,
}

/// Everything a page draws.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    /// `"rigidity-view/1"`.
    pub format: &'static str,
    /// The configuration's kind.
    pub kind: &'static str,
    /// Components per point.
    pub dim: usize,
    /// Points.
    pub n_points: usize,
    /// The first points, drawn as dots where the kind draws points (a Voronoi model's centres,
    /// before its cells' corners).
    pub dots: usize,
    /// Positions, base64 f32, `dim` per point.
    pub points: String,
    /// The box, or none.
    #[serde(rename = "box")]
    pub periodic_box: Option<BoxView>,
    /// Pinned points.
    pub pinned: Vec<usize>,
    /// Disk radii, base64 f32 (disks only).
    pub radii: Option<String>,
    /// Disks left out of the analysis.
    pub rattlers: Vec<usize>,
    /// Bars, base64 i32 `[i, j, sx, sy]` each.
    pub bars: String,
    /// Polygons: corner offsets (n + 1, base64 i32), corners (base64 i32 `[v, sx, sy]` each),
    /// closed flags.
    pub polygon_offsets: String,
    /// See `polygon_offsets`.
    pub polygon_corners: String,
    /// See `polygon_offsets`.
    pub polygon_closed: Vec<bool>,
    /// The constraint families.
    pub families: Vec<Family>,
    /// Colourings.
    pub fields: Vec<Field>,
    /// Modes.
    pub modes: Vec<Mode>,
    /// The report (rigidity-report/1) with its long vectors dropped.
    pub report: serde_json::Value,
    /// The analysis's summary, where it ran here.
    pub summary: Option<String>,
}

/// The elements of `cfg`'s constraints, in the order of its system's rows.
pub(crate) fn elements(cfg: &Configuration) -> Result<Elements, ModelError> {
    let mut el = Elements::default();
    let all = |n: usize| (0..n).collect::<Vec<_>>();
    match cfg.kind {
        Kind::Spring | Kind::Framework => {
            el.bars = cfg.edges.iter().map(|e| bar(e.i, e.j, e.shift)).collect();
            let name = if cfg.kind == Kind::Spring { "springs" } else { "bars" };
            let mut f = FamilyRows::new(name, "bars", all(el.bars.len()), Paint::Stroke);
            f.meaning = "f ~ L - l0: stretched (tension) red, compressed blue";
            el.families.push(f);
        }
        Kind::Vertex => {
            el.polygons = cfg
                .cells
                .iter()
                .map(|c| (c.iter().map(|k| (k.v, k.shift)).collect(), true))
                .collect();
            let n = el.polygons.len();
            if cfg.param("k_a")? > 0.0 {
                let mut f = FamilyRows::new("area", "polygons", all(n), Paint::Fill);
                f.meaning = "f ~ A - a0: above a0 red, below blue";
                el.families.push(f);
            }
            let mut f = FamilyRows::new("perimeter", "polygons", all(n), Paint::Stroke);
            f.meaning = "f ~ P - p0: above p0 (tension) red, below blue";
            el.families.push(f);
        }
        Kind::Disks => {
            let (pairs, _) = analysed_contacts(&disks_of(cfg)?);
            el.bars = pairs.iter().map(|p: &Pair| bar(p.i, p.j, p.shift)).collect();
            let mut f = FamilyRows::new("contacts", "bars", all(pairs.len()), Paint::Stroke);
            f.measure = "overlap";
            f.tension_sign = -1;
            f.meaning = "f = overlap h > 0: compression blue";
            el.families.push(f);
        }
        Kind::Model => user_elements(cfg, &mut el)?,
        Kind::Voronoi => voronoi_elements(cfg, &mut el)?,
    }
    Ok(el)
}

/// A Voronoi model's cells as the polygons of their corners, which the page holds as points after
/// the centres (see [`VoronoiCorners`]); the area and perimeter rows on them.
fn voronoi_elements(cfg: &Configuration, el: &mut Elements) -> Result<(), ModelError> {
    let corners = VoronoiCorners::of(cfg)?;
    let mut next = cfg.n_points();
    for ring in &corners.rings {
        el.polygons.push(((next..next + ring.len()).map(|p| (p, [0, 0])).collect(), true));
        next += ring.len();
    }
    let all: Vec<usize> = (0..corners.rings.len()).collect();
    if cfg.param("k_a")? > 0.0 {
        let mut f = FamilyRows::new("area", "polygons", all.clone(), Paint::Fill);
        f.meaning = "f ~ A - a0 of the Voronoi cell: above a0 red, below blue";
        el.families.push(f);
    }
    let mut f = FamilyRows::new("perimeter", "polygons", all, Paint::Stroke);
    f.meaning = "f ~ P - p0 of the Voronoi cell: above p0 red, below blue";
    el.families.push(f);
    Ok(())
}

/// The corners of a Voronoi model's cells, drawn as points after the centres: each cell's own
/// copy of its corners, unwrapped next to its centre. A mode u of the centres moves them by the
/// derivative of the circumcentres along u, taken by a central difference on the fixed rings
/// (step 1e-5 of the mean spacing; the error, O(step^2), is far below what a picture shows).
#[derive(Debug, Clone)]
pub(crate) struct VoronoiCorners {
    positions: Vec<f64>,
    periodic_box: crate::format::config::PeriodicBox,
    rings: Vec<Vec<crate::format::config::Corner>>,
}

impl VoronoiCorners {
    pub fn of(cfg: &Configuration) -> Result<Self, ModelError> {
        let b = cfg.periodic_box.ok_or_else(|| ModelError::Invalid("no box".into()))?;
        let rings = crate::model::voronoi::neighbour_rings(&cfg.positions, &b)?;
        Ok(Self { positions: cfg.positions.clone(), periodic_box: b, rings })
    }

    /// The corners at the centres `x`, flat.
    fn at(&self, x: &[f64]) -> Vec<f64> {
        crate::model::voronoi::cell_polygons(x, &self.periodic_box, &self.rings)
            .into_iter()
            .flatten()
            .flatten()
            .collect()
    }

    /// The corners, flat, at the configuration's centres.
    pub fn points(&self) -> Vec<f64> {
        self.at(&self.positions)
    }

    /// The corners' displacement along the centres' displacement `u` (flat).
    fn along(&self, u: &[f64]) -> Vec<f64> {
        let spacing = (self.periodic_box.volume() / self.rings.len() as f64).sqrt();
        let h = 1e-5 * spacing;
        let shifted = |sign: f64| {
            let x: Vec<f64> = self.positions.iter().zip(u).map(|(x, u)| x + sign * h * u).collect();
            self.at(&x)
        };
        let (plus, minus) = (shifted(1.0), shifted(-1.0));
        plus.iter().zip(&minus).map(|(p, m)| (p - m) / (2.0 * h)).collect()
    }
}

fn bar(i: usize, j: usize, s: [i32; 2]) -> [i32; 4] {
    [i as i32, j as i32, s[0], s[1]]
}

/// A user model's constraints: two points a bar, a polygon input a closed polygon, any other
/// stencil of points an open one (one family per configuration family).
fn user_elements(cfg: &Configuration, el: &mut Elements) -> Result<(), ModelError> {
    if cfg.periodic_box.is_some_and(|b| b.dim() == 3) {
        return Err(ModelError::Invalid(
            "the viewer draws 3D models with a free boundary and 2D ones in a box; a 3D periodic box is not drawn".into(),
        ));
    }
    let (_, sites) = user_system_with_sites(cfg)?;
    let spec = cfg.model.as_ref().ok_or_else(|| ModelError::Invalid("no model".into()))?;
    let mut row = 0;
    for fam in &spec.families {
        let rows = &sites[row..row + fam.stencils.len()];
        row += rows.len();
        let as_bar = rows.iter().all(|s| s.points.len() == 2 && !s.polygon);
        let targets: Vec<usize> = if as_bar {
            let first = el.bars.len();
            el.bars.extend(rows.iter().map(|s| {
                let ((i, s0), (j, sj)) = (s.points[0], s.points[1]);
                // The bar from the first point's image to the second's, shifted to start at x_i.
                bar(i, j, [sj[0] - s0[0], sj[1] - s0[1]])
            }));
            (first..el.bars.len()).collect()
        } else {
            let first = el.polygons.len();
            el.polygons.extend(rows.iter().map(|s| {
                (s.points.iter().map(|&(p, sh)| (p, [sh[0], sh[1]])).collect(), s.polygon)
            }));
            (first..el.polygons.len()).collect()
        };
        let closed = rows.iter().any(|s| s.polygon);
        let mut f = match (as_bar, closed) {
            (true, _) => FamilyRows::new(&fam.name, "bars", targets, Paint::Stroke),
            (false, true) => FamilyRows::new(&fam.name, "polygons", targets, Paint::Fill),
            (false, false) => FamilyRows::new(&fam.name, "polygons", targets, Paint::Stroke),
        };
        if !as_bar && !closed {
            f.measure = "length";
        }
        el.families.push(f);
    }
    Ok(())
}

/// The analysed system's dof `d` as (point of the configuration, component).
pub(crate) struct DofMap {
    points: Vec<(usize, usize)>,
    n_points: usize,
    dim: usize,
    /// A Voronoi model's corners, drawn after the centres.
    corners: Option<VoronoiCorners>,
}

impl DofMap {
    /// `keep`: the configuration's point of each of the system's points (disks drop the
    /// rattlers), or `None` for the identity.
    pub fn new(system: &System, cfg: &Configuration, keep: Option<&[usize]>) -> Self {
        let dim = cfg.dim;
        let points = (0..system.n_dof())
            .map(|d| {
                let v = system.var_of_dof(d);
                let p = v / dim;
                (keep.map_or(p, |k| k[p]), v % dim)
            })
            .collect();
        Self { points, n_points: cfg.n_points(), dim, corners: None }
    }

    /// With a Voronoi model's corners moving with the centres.
    pub fn with_corners(mut self, corners: VoronoiCorners) -> Self {
        self.corners = Some(corners);
        self
    }

    /// A vector over the dofs as one displacement per point, scaled to a largest point
    /// displacement of 1; `None` for a vector that moves no point.
    pub fn displacement(&self, x: &[f64]) -> Option<Vec<f32>> {
        let mut u = vec![0.0f64; self.n_points * self.dim];
        for (&(p, c), &v) in self.points.iter().zip(x) {
            u[self.dim * p + c] = v;
        }
        if let Some(corners) = &self.corners {
            let du = corners.along(&u);
            u.extend(du);
        }
        let largest = u
            .chunks(self.dim)
            .map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        if !(largest > 0.0 && largest.is_finite()) {
            return None;
        }
        Some(u.iter().map(|v| (v / largest) as f32).collect())
    }
}

/// How many modes and stresses a page carries at most, of each kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Nontrivial zero modes, and lowest Hessian modes, each.
    pub modes: usize,
    /// Self stresses.
    pub stresses: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self { modes: 8, stresses: 4 }
    }
}

/// The modes of an analysis: the nontrivial zero modes (dense), the lowest Hessian modes with the
/// trivial motions projected out, and the second-order witness.
pub(crate) fn analysis_modes(
    a: &Analysis,
    system: &System,
    map: &DofMap,
    limits: Limits,
) -> Vec<Mode> {
    let mut out = Vec::new();
    let mut push = |name: String, eigenvalue: Option<f64>, x: &[f64]| {
        if let Some(u) = map.displacement(x) {
            out.push(Mode { name, eigenvalue, u: f32_base64(&u) });
        }
    };
    if let Some(ModeBases { nontrivial, .. }) = &a.bases {
        for k in 0..nontrivial.ncols().min(limits.modes) {
            push(format!("zero mode {}", k + 1), Some(0.0), &column(nontrivial, k));
        }
    }
    if let Some(h) = &a.hessian_vectors {
        let trivial = orthonormal(system.trivial_motions());
        let mut taken = 0;
        for (k, &lambda) in a.hessian.values.iter().enumerate() {
            if taken == limits.modes {
                break;
            }
            let mut x = column(h, k);
            let norm = project_out(&mut x, &trivial);
            // A column that is mostly a trivial motion (a translation) shows nothing.
            if norm > 0.5 {
                taken += 1;
                push(format!("Hessian {}", k + 1), Some(lambda), &x);
            }
        }
    }
    if let Some((w, _)) = &a.second_order.witness {
        push("second-order witness".into(), None, w);
    }
    out
}

/// The colourings of an analysis: the residuals, the self stresses, the certificate's stress.
pub(crate) fn analysis_fields(a: &Analysis, limits: Limits) -> Vec<Field> {
    let mut out = vec![field("residual f", &a.residuals)];
    let mut stresses: Vec<Vec<f64>> = Vec::new();
    if let Some(b) = &a.bases {
        stresses = (0..b.self_stresses.ncols()).map(|k| column(&b.self_stresses, k)).collect();
    } else if let Some(s) = &a.self_stress {
        stresses.push(s.clone());
    }
    for (k, s) in stresses.iter().take(limits.stresses).enumerate() {
        out.push(field(&format!("self stress {}", k + 1), &signed_by_sum(s)));
    }
    if let Some((s, _)) = &a.second_order.certificate {
        out.push(field("certificate stress", s));
    }
    out
}

pub(crate) fn field(name: &str, v: &[f64]) -> Field {
    let f: Vec<f32> = v.iter().map(|&x| x as f32).collect();
    Field { name: name.into(), values: f32_base64(&f) }
}

/// A self stress is defined up to sign: shown with its sum positive (tension mostly positive).
fn signed_by_sum(s: &[f64]) -> Vec<f64> {
    let sign = if s.iter().sum::<f64>() < 0.0 { -1.0 } else { 1.0 };
    s.iter().map(|x| sign * x).collect()
}

fn column(m: &Mat<f64>, k: usize) -> Vec<f64> {
    (0..m.nrows()).map(|i| m[(i, k)]).collect()
}

/// Gram-Schmidt on the trivial motions.
fn orthonormal(vs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for v in vs {
        let mut v = v.clone();
        let n = project_out(&mut v, &basis);
        if n > 1e-12 {
            v.iter_mut().for_each(|x| *x /= n);
            basis.push(v);
        }
    }
    basis
}

/// Remove `x`'s components along the orthonormal `basis`; returns the norm left.
fn project_out(x: &mut [f64], basis: &[Vec<f64>]) -> f64 {
    for b in basis {
        let c: f64 = b.iter().zip(x.iter()).map(|(p, q)| p * q).sum();
        x.iter_mut().zip(b).for_each(|(p, q)| *p -= c * q);
    }
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

impl Elements {
    /// The encoded families.
    pub fn families(&self, first_rows: &[usize]) -> Vec<Family> {
        self.families
            .iter()
            .zip(first_rows)
            .map(|(f, &first)| {
                let t: Vec<i32> = f.targets.iter().map(|&k| k as i32).collect();
                Family {
                    name: f.name.clone(),
                    elements: f.elements,
                    first,
                    count: f.targets.len(),
                    targets: i32_base64(&t),
                    paint: f.paint,
                    measure: f.measure,
                    tension_sign: f.tension_sign,
                    meaning: f.meaning,
                }
            })
            .collect()
    }

    /// Bars, polygon offsets and polygon corners, encoded.
    pub fn encoded(&self) -> (String, String, String, Vec<bool>) {
        let bars: Vec<i32> = self.bars.iter().flatten().copied().collect();
        let mut offsets = vec![0i32];
        let mut corners = Vec::new();
        for (cs, _) in &self.polygons {
            for &(v, s) in cs {
                corners.extend([v as i32, s[0], s[1]]);
            }
            offsets.push((corners.len() / 3) as i32);
        }
        let closed = self.polygons.iter().map(|p| p.1).collect();
        (i32_base64(&bars), i32_base64(&offsets), i32_base64(&corners), closed)
    }
}
