//! Models of the user's own (kind `model`, docs/FORMAT.md): the configuration's constraint source
//! compiled at run time ([`rigidity_core::constraint::tape`]), one constraint set per family,
//! E = sum_a f_a^2 / 2.
//!
//! A stencil has one entry per input of its function, in order: a point index `i` (or, in a
//! periodic box, `[i, sx, sy]`, the image x_i + sx a1 + sy a2, and `[i, sx, sy, sz]` in a 3D box)
//! for a `Point` or `Point3`; the name of a global parameter for an `f64`; an array of such point
//! entries, counterclockwise, for a `Polygon` or `Polygon3`. In a box the function is compiled
//! periodic: every point is read as its image, scaled by (1 + eps), with the shear gamma and the
//! dilation eps appended to each stencil, so the analysis differentiates the energy in both (G
//! and p) exactly as for the built-in models.

use std::collections::HashMap;

use rigidity_core::constraint::periodic::LeesEdwards;
use rigidity_core::constraint::tape::{InputKind, Kernel, Options, ParamKind, TapeSet};
use rigidity_core::system::motions::{euclidean_motions, translations};
use rigidity_core::System;
use serde_json::Value;

use crate::error::ModelError;
use crate::format::config::{array, bad, index, number, shift, type_name, Configuration};
use crate::format::model::{Family, Trivial};

/// The system of a `model` configuration, with its trivial motions.
pub fn user_system(cfg: &Configuration) -> Result<System, ModelError> {
    Ok(user_system_with_sites(cfg)?.0)
}

/// The points one constraint reads, as its stencil names them (for drawing it).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintSites {
    /// Each point input and polygon corner in input order: the point and its image shift (sz
    /// is 0 outside a 3D box).
    pub points: Vec<(usize, [i32; 3])>,
    /// The constraint reads a polygon (its corners are `points`, counterclockwise).
    pub polygon: bool,
}

/// [`user_system`], and the points every constraint reads, in the system's constraint order.
pub fn user_system_with_sites(
    cfg: &Configuration,
) -> Result<(System, Vec<ConstraintSites>), ModelError> {
    let mut sites = Vec::new();
    let spec = cfg.model.as_ref().ok_or_else(|| bad("source", "missing required key"))?;
    let periodic = cfg.periodic_box.is_some();
    let kernels = Kernel::compile_with(&spec.source, Options { periodic })
        .map_err(|e| bad("source", e.to_string()))?;
    let mut b = System::builder(cfg.positions.clone(), cfg.dim);
    for &p in &cfg.pinned {
        b = b.pin_point(p)?;
    }
    let lattice = cfg.periodic_box.map(|bx| b.periodic_box(bx));
    let globals: HashMap<&str, usize> =
        spec.parameters.iter().map(|(n, v)| (n.as_str(), b.add_parameter(n.clone(), *v))).collect();
    for (f, fam) in spec.families.iter().enumerate() {
        let key = format!("constraints[{f}]");
        let kernel = kernels.iter().find(|k| k.name() == fam.function).ok_or_else(|| {
            let names: Vec<&str> = kernels.iter().map(|k| k.name()).collect();
            bad(
                format!("{key}.function"),
                format!(
                    "the source has no constraint `{}` (it defines {})",
                    fam.function,
                    names.join(", ")
                ),
            )
        })?;
        let reader = Reader { cfg, lattice, globals: &globals };
        b = b.constraints(reader.family(fam, kernel, &key, &mut sites)?);
    }
    // Without a choice, the builder infers them from the boundary (docs/FORMAT.md's default).
    if let Some(t) = spec.trivial {
        b = b.trivial_motions(trivial_motions(cfg, t)?);
    }
    Ok((b.build()?, sites))
}

/// The trivial motions chosen by the configuration's `trivial`.
fn trivial_motions(cfg: &Configuration, t: Trivial) -> Result<Vec<Vec<f64>>, ModelError> {
    let dim = cfg.dim;
    let mut pinned = vec![false; cfg.positions.len()];
    for &p in &cfg.pinned {
        pinned[dim * p..dim * (p + 1)].fill(true);
    }
    match t {
        Trivial::None => Ok(Vec::new()),
        Trivial::Euclidean if cfg.periodic_box.is_some() => Err(bad(
            "trivial",
            "a periodic box has no rotations; its trivial motions are \"translations\"",
        )),
        Trivial::Euclidean => Ok(euclidean_motions(&cfg.positions, dim, &pinned)?),
        Trivial::Translations if !cfg.pinned.is_empty() => Ok(Vec::new()),
        Trivial::Translations => {
            let n = cfg.n_points();
            let dof: Vec<Option<usize>> = (0..dim * n).map(Some).collect();
            Ok(translations(n, dim, &dof, dim * n))
        }
    }
}

/// What a stencil entry is read against.
struct Reader<'a> {
    cfg: &'a Configuration,
    lattice: Option<LeesEdwards>,
    globals: &'a HashMap<&'a str, usize>,
}

/// One constraint's stencil as read: its variable slots, the image shift of every point and
/// corner in input order (the periodic kernel's implicit parameters), its polygons' corner
/// counts in order.
struct Stencil {
    slots: Vec<usize>,
    shifts: Vec<i32>,
    corners: Vec<usize>,
    points: Vec<(usize, [i32; 3])>,
}

/// A point as a stencil names it: the point and its image shift.
#[derive(Debug, Clone, Copy)]
struct Site {
    point: usize,
    shift: [i32; 3],
}

impl Reader<'_> {
    /// The constraint set of one family.
    fn family(
        &self,
        fam: &Family,
        kernel: &Kernel,
        key: &str,
        sites: &mut Vec<ConstraintSites>,
    ) -> Result<TapeSet, ModelError> {
        let tape = kernel.tape();
        let inputs: Vec<(String, InputKind)> =
            tape.inputs.iter().filter(|(n, _)| !n.starts_with("__")).cloned().collect();
        let params: Vec<(String, ParamKind)> =
            tape.params.iter().filter(|(n, _)| !n.starts_with("__")).cloned().collect();
        // The place among the polygons of the one each parameter follows (per-corner ones).
        let polygons = tape.polygons();
        let follows: Vec<Option<usize>> = tape
            .param_polygon
            .iter()
            .map(|p| p.and_then(|i| polygons.iter().position(|&q| q == i)))
            .collect();
        for name in fam.params.keys() {
            if !params.iter().any(|(n, _)| n == name) {
                return Err(bad(
                    format!("{key}.params.{name}"),
                    format!(
                        "the function `{}` has no parameter `{name}` ({})",
                        fam.function,
                        listing(&params)
                    ),
                ));
            }
        }
        let mut set = TapeSet::named(kernel.clone(), fam.name.clone());
        let count = fam.stencils.len();
        for (a, sv) in fam.stencils.iter().enumerate() {
            let sk = format!("{key}.stencils[{a}]");
            let entries = array(sv, &sk)?;
            if entries.len() != inputs.len() {
                return Err(bad(
                    &sk,
                    format!(
                        "expected {} entries, one per input of `{}` ({}), found {}",
                        inputs.len(),
                        fam.function,
                        listing(&inputs),
                        entries.len()
                    ),
                ));
            }
            let Stencil { slots: mut stencil, shifts, corners, points } =
                self.stencil(&inputs, entries, &sk)?;
            sites.push(ConstraintSites { points, polygon: !corners.is_empty() });
            let mut values = Vec::new();
            for ((name, kind), follows) in params.iter().zip(&follows) {
                let pk = format!("{key}.params.{name}");
                let v = fam.params.get(name).ok_or_else(|| {
                    bad(
                        &pk,
                        format!(
                            "missing: the function `{}` reads {}",
                            fam.function,
                            listing(&params)
                        ),
                    )
                })?;
                let nc = follows.map_or(0, |p| corners[p]);
                param_values(v, &pk, *kind, a, count, nc, &mut values)?;
            }
            if let (Some(l), Some(p)) = (self.lattice, tape.periodic.as_ref()) {
                stencil.extend([l.gamma_var, l.dilation_var]);
                values.extend(shifts.iter().map(|&s| s as f64));
                values.extend([l.lx, l.ly]);
                if p.lz.is_some() {
                    values.extend(l.lz);
                }
            }
            set.push_with_corners(&stencil, &corners, &values)
                .map_err(|e| bad(&sk, e.to_string()))?;
        }
        Ok(set)
    }

    /// One constraint's stencil entries (one per input, checked against its kind).
    fn stencil(
        &self,
        inputs: &[(String, InputKind)],
        entries: &[Value],
        key: &str,
    ) -> Result<Stencil, ModelError> {
        let mut st = Stencil {
            slots: Vec::new(),
            shifts: Vec::new(),
            corners: Vec::new(),
            points: Vec::new(),
        };
        for (((name, kind), e), i) in inputs.iter().zip(entries).zip(0..) {
            let ek = format!("{key}[{i}]");
            match kind {
                InputKind::Scalar => st.slots.push(self.global(e, &ek, name)?),
                InputKind::Point | InputKind::Point3 => {
                    let site = self.site(e, &ek, name, kind.fixed_slots())?;
                    self.push_site(site, &mut st);
                }
                InputKind::Polygon | InputKind::Polygon3 => {
                    let cs = array(e, &ek)?;
                    if cs.len() < 3 {
                        return Err(bad(
                            &ek,
                            format!(
                                "the polygon `{name}` needs at least 3 corners, found {}",
                                cs.len()
                            ),
                        ));
                    }
                    st.corners.push(cs.len());
                    for (k, c) in cs.iter().enumerate() {
                        let dim = kind.corner_dim().unwrap_or(2);
                        let site = self.site(c, &format!("{ek}[{k}]"), name, dim)?;
                        self.push_site(site, &mut st);
                    }
                }
            }
        }
        Ok(st)
    }

    /// The variable of a global parameter named by a stencil entry.
    fn global(&self, e: &Value, key: &str, input: &str) -> Result<usize, ModelError> {
        let Some(name) = e.as_str() else {
            return Err(bad(key, format!("the input `{input}` is an f64: expected the name of a global parameter, found {}", type_name(e))));
        };
        self.globals.get(name).copied().ok_or_else(|| {
            let mut known: Vec<&str> = self.globals.keys().copied().collect();
            known.sort();
            bad(
                key,
                format!(
                    "no global parameter `{name}` (the configuration's `parameters` has {})",
                    if known.is_empty() { "none".into() } else { known.join(", ") }
                ),
            )
        })
    }

    /// A point entry: `i`, or `[i, sx, sy]` in a periodic box (`[i, sx, sy, sz]` in a 3D box).
    fn site(&self, e: &Value, key: &str, input: &str, dim: usize) -> Result<Site, ModelError> {
        if self.cfg.dim != dim {
            return Err(bad(
                key,
                format!(
                    "the input `{input}` is a {dim}D point, and the positions have {} components",
                    self.cfg.dim
                ),
            ));
        }
        let n = self.cfg.n_points();
        let box_dim = self.lattice.map(|l| l.dim());
        let form = if box_dim == Some(3) { "[i, sx, sy, sz]" } else { "[i, sx, sy]" };
        match e {
            Value::Array(xs) if box_dim.is_some() && xs.len().checked_sub(1) == box_dim => {
                let point = index(&xs[0], &format!("{key}[0]"), n, "position")?;
                let mut s = [0; 3];
                for c in 1..xs.len() {
                    s[c - 1] = shift(&xs[c], &format!("{key}[{c}]"))?;
                }
                Ok(Site { point, shift: s })
            }
            Value::Array(xs) if box_dim.is_none() && (xs.len() == 3 || xs.len() == 4) => {
                Err(bad(key, "image shifts need a periodic box"))
            }
            Value::Array(_) => {
                Err(bad(key, format!("expected a point index or {form} for the input `{input}`")))
            }
            _ => Ok(Site { point: index(e, key, n, "position")?, shift: [0; 3] }),
        }
    }

    fn push_site(&self, s: Site, st: &mut Stencil) {
        let d = self.cfg.dim;
        st.slots.extend(d * s.point..d * (s.point + 1));
        let box_dim = self.lattice.map_or(0, |l| l.dim());
        st.shifts.extend(&s.shift[..box_dim]);
        st.points.push((s.point, s.shift));
    }
}

/// "l0: f64, shift: Point".
fn listing<K: std::fmt::Debug>(items: &[(String, K)]) -> String {
    if items.is_empty() {
        return "nothing".into();
    }
    items.iter().map(|(n, k)| format!("{n}: {k:?}")).collect::<Vec<_>>().join(", ")
}

/// The values of one parameter for constraint `a` of `count`: one value for all, or an array of
/// one per constraint; a per-corner parameter is one array of `corners` 2-vectors (3-vectors for
/// a `Polygon3`) per constraint.
fn param_values(
    v: &Value,
    key: &str,
    kind: ParamKind,
    a: usize,
    count: usize,
    corners: usize,
    out: &mut Vec<f64>,
) -> Result<(), ModelError> {
    let per_constraint = |v: &Value| -> Result<(Value, String), ModelError> {
        let xs = array(v, key)?;
        if xs.len() != count {
            return Err(bad(key, format!("expected one value for every constraint, or an array of one per constraint ({count}), found {}", xs.len())));
        }
        Ok((xs[a].clone(), format!("{key}[{a}]")))
    };
    let vector = |v: &Value, k: &str, d: usize, out: &mut Vec<f64>| -> Result<(), ModelError> {
        let xs = array(v, k)?;
        if xs.len() != d {
            return Err(bad(k, format!("expected a {d}-vector, found {} entries", xs.len())));
        }
        for (c, x) in xs.iter().enumerate() {
            out.push(number(x, &format!("{k}[{c}]"))?);
        }
        Ok(())
    };
    match kind {
        ParamKind::Scalar => match v {
            Value::Array(_) => {
                let (x, k) = per_constraint(v)?;
                out.push(number(&x, &k)?);
            }
            _ => out.push(number(v, key)?),
        },
        ParamKind::Vector | ParamKind::Vector3 => {
            let d = kind.len(0);
            let broadcast = v.as_array().and_then(|xs| xs.first()).is_some_and(Value::is_number);
            if broadcast {
                vector(v, key, d, out)?;
            } else {
                let (x, k) = per_constraint(v)?;
                vector(&x, &k, d, out)?;
            }
        }
        ParamKind::Corners | ParamKind::Corners3 => {
            let d = kind.len(1);
            let (x, k) = per_constraint(v)?;
            let cs = array(&x, &k)?;
            if cs.len() != corners {
                return Err(bad(
                    &k,
                    format!("expected one {d}-vector per corner ({corners}), found {}", cs.len()),
                ));
            }
            for (c, p) in cs.iter().enumerate() {
                vector(p, &format!("{k}[{c}]"), d, out)?;
            }
        }
    }
    Ok(())
}
