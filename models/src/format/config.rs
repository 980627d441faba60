//! Configurations in the `rigidity/1` interchange format (docs/FORMAT.md): reading with errors that
//! name the offending key, and atomic writing.
//!
//! [`Configuration`] is a serde type: it deserialises through the JSON document and the checks
//! of [`Configuration::from_value`] (`#[serde(try_from = "Value")]`), so that every format serde
//! reads it from reports the offending key as the command line does, and serialises through
//! [`Configuration::to_value`].
//!
//! Periodic images: lattice vectors a1 = (lx, 0), a2 = (gamma ly, ly); an edge `[i, j, sx, sy]` is
//! the bond x_j + sx a1 + sy a2 - x_i; a cell corner `[v, sx, sy]` is x_v + sx a1 + sy a2.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use crate::error::ModelError;
use crate::format::model::ModelSpec;

/// The model a configuration describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Spring network, E = k_l sum (L - l0)^2.
    Spring,
    /// Vertex model, E = sum k_a (A - a0)^2 + k_p (P - p0)^2.
    Vertex,
    /// Soft disks, E = (k/2) sum h^2.
    Disks,
    /// Bar framework, E = sum (L - L0)^2 / 2.
    Framework,
    /// Constraints of the user's own, in the constraint language, E = sum f^2 / 2.
    Model,
    /// Voronoi (SPV) model: the positions are cell centres, the cells their Voronoi cells,
    /// E = sum k_a (A - a0)^2 + k_p (P - p0)^2.
    Voronoi,
}

impl Kind {
    /// The name in the format.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Spring => "spring",
            Kind::Vertex => "vertex",
            Kind::Disks => "disks",
            Kind::Framework => "framework",
            Kind::Model => "model",
            Kind::Voronoi => "voronoi",
        }
    }
}

pub use rigidity_core::system::PeriodicBox;

/// An edge `[i, j, sx, sy]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    /// First point.
    pub i: usize,
    /// Second point.
    pub j: usize,
    /// Image shift of j.
    pub shift: [i32; 2],
}

/// A cell corner `[v, sx, sy]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Corner {
    /// The vertex.
    pub v: usize,
    /// Its image shift.
    pub shift: [i32; 2],
}

/// A configuration of any kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Value", into = "Value")]
pub struct Configuration {
    /// The model.
    pub kind: Kind,
    /// The periodic box, or `None` for a free boundary (frameworks only).
    pub periodic_box: Option<PeriodicBox>,
    /// Components per position (2, or 3 for a free framework).
    pub dim: usize,
    /// Positions, flat: point p at `positions[dim p..dim (p + 1)]`.
    pub positions: Vec<f64>,
    /// Kind-specific parameters, as given.
    pub params: Map<String, Value>,
    /// Bonds (spring, framework).
    pub edges: Vec<Edge>,
    /// Cells (vertex).
    pub cells: Vec<Vec<Corner>>,
    /// Radii (disks).
    pub radii: Vec<f64>,
    /// Pinned points (framework).
    pub pinned: Vec<usize>,
    /// The constraints of a `model` configuration.
    pub model: Option<ModelSpec>,
    /// Keys this program adds for provenance (seed, preparation), written back as extra keys.
    pub metadata: Map<String, Value>,
}

/// Where in the document we are, for messages: `edges[3][2]`, `params.l0`.
pub(crate) fn at(path: &str, key: impl std::fmt::Display) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

pub(crate) fn bad(key: impl Into<String>, msg: impl Into<String>) -> ModelError {
    ModelError::Key { key: key.into(), message: msg.into() }
}

/// Largest magnitude of an input number. The energies are polynomials of low degree in the
/// inputs (a cell area squared is of degree 4), so every intermediate of a number up to 1e50
/// stays far from overflow; no physical configuration comes near it.
const MAX_MAGNITUDE: f64 = 1e50;

pub(crate) fn number(v: &Value, key: &str) -> Result<f64, ModelError> {
    let x =
        v.as_f64().ok_or_else(|| bad(key, format!("expected a number, found {}", type_name(v))))?;
    if !x.is_finite() {
        return Err(bad(key, "not a finite number"));
    }
    if x.abs() > MAX_MAGNITUDE {
        return Err(bad(key, format!("{x:e} is beyond the supported magnitude {MAX_MAGNITUDE:e}")));
    }
    Ok(x)
}

pub(crate) fn integer(v: &Value, key: &str) -> Result<i64, ModelError> {
    if let Some(i) = v.as_i64() {
        return Ok(i);
    }
    match v.as_f64() {
        Some(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => Ok(x as i64),
        Some(x) => Err(bad(key, format!("expected an integer, found {x}"))),
        None => Err(bad(key, format!("expected an integer, found {}", type_name(v)))),
    }
}

pub(crate) fn index(v: &Value, key: &str, n: usize, what: &str) -> Result<usize, ModelError> {
    let i = integer(v, key)?;
    if i < 0 || i as usize >= n {
        return Err(bad(key, format!("{what} index {i} is out of range (there are {n} {what}s)")));
    }
    Ok(i as usize)
}

pub(crate) fn shift(v: &Value, key: &str) -> Result<i32, ModelError> {
    let s = integer(v, key)
        .map_err(|_| bad(key, format!("image shift must be an integer, found {v}")))?;
    i32::try_from(s).map_err(|_| bad(key, format!("image shift {s} is too large")))
}

pub(crate) fn array<'a>(v: &'a Value, key: &str) -> Result<&'a Vec<Value>, ModelError> {
    v.as_array().ok_or_else(|| bad(key, format!("expected an array, found {}", type_name(v))))
}

/// A string from the input as a message quotes it: at most 40 characters, the rest elided.
fn shortened(s: &str) -> String {
    match s.char_indices().nth(40) {
        Some((cut, _)) => format!("{}... ({} bytes)", &s[..cut], s.len()),
        None => s.to_string(),
    }
}

pub(crate) fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

impl Configuration {
    /// Read and validate a configuration file.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text)
    }

    /// Parse and validate a configuration from JSON text (a UTF-8 byte-order mark before it is
    /// skipped, as editors on some systems write one).
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let doc: Value = serde_json::from_str(text).map_err(|e| ModelError::Json {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        Self::from_value(&doc)
    }

    /// Validate a parsed document.
    pub fn from_value(doc: &Value) -> Result<Self, ModelError> {
        let obj = doc.as_object().ok_or_else(|| {
            bad("(top level)", format!("expected an object, found {}", type_name(doc)))
        })?;
        let get = |k: &str| obj.get(k).ok_or_else(|| bad(k, "missing required key"));
        match get("format")?.as_str() {
            Some("rigidity/1") => {}
            Some(other) => {
                let other = shortened(other);
                return Err(bad("format", format!("expected \"rigidity/1\", found \"{other}\"")));
            }
            None => return Err(bad("format", "expected the string \"rigidity/1\"")),
        }
        let kind = read_kind(obj)?;
        let periodic_box = read_box(obj, kind)?;
        let (dim, positions) = read_positions(obj, kind, periodic_box)?;
        let n = positions.len() / dim;
        let params = match obj.get("params") {
            None | Some(Value::Null) => Map::new(),
            Some(Value::Object(m)) => m.clone(),
            Some(v) => {
                return Err(bad("params", format!("expected an object, found {}", type_name(v))))
            }
        };
        let edges = read_edges(obj, n, periodic_box.is_some())?;
        let cells = read_cells(obj, n)?;
        let radii = read_radii(obj)?;
        let pinned = read_pinned(obj, n)?;
        let metadata = read_metadata(obj, kind);
        let model = if kind == Kind::Model { Some(ModelSpec::from_object(obj)?) } else { None };
        let cfg = Configuration {
            model,
            kind,
            periodic_box,
            dim,
            positions,
            params,
            edges,
            cells,
            radii,
            pinned,
            metadata,
        };
        cfg.check_kind()?;
        Ok(cfg)
    }

    /// Kind-specific required content.
    fn check_kind(&self) -> Result<(), ModelError> {
        match self.kind {
            Kind::Spring | Kind::Framework => {
                if self.edges.is_empty() && self.kind == Kind::Spring {
                    return Err(bad("edges", "a spring network needs at least one edge"));
                }
                for (e, ed) in self.edges.iter().enumerate() {
                    if ed.i == ed.j && ed.shift == [0, 0] {
                        return Err(bad(
                            format!("edges[{e}]"),
                            format!("joins position {} to itself", ed.i),
                        ));
                    }
                }
                if self.kind == Kind::Spring {
                    self.non_negative_param("k_l", "a stiffness")?;
                    if self.params.get("rest_lengths").is_none() {
                        self.non_negative_param("l0", "a rest length")?;
                    }
                }
                for key in ["rest_lengths", "lengths"] {
                    if let Some(v) = self.params.get(key) {
                        let k = format!("params.{key}");
                        let xs = array(v, &k)?;
                        if xs.len() != self.edges.len() {
                            return Err(bad(
                                &k,
                                format!(
                                    "expected one per edge ({}), found {}",
                                    self.edges.len(),
                                    xs.len()
                                ),
                            ));
                        }
                        for (i, x) in xs.iter().enumerate() {
                            let key = format!("{k}[{i}]");
                            if number(x, &key)? < 0.0 {
                                return Err(bad(
                                    key,
                                    format!("a length cannot be negative, found {x}"),
                                ));
                            }
                        }
                    }
                }
            }
            Kind::Vertex | Kind::Voronoi => {
                if self.kind == Kind::Vertex && self.cells.is_empty() {
                    return Err(bad("cells", "a vertex model needs at least one cell"));
                }
                if self.kind == Kind::Voronoi {
                    self.check_voronoi()?;
                }
                for (k, what) in [
                    ("k_a", "a stiffness"),
                    ("k_p", "a stiffness"),
                    ("a0", "an area"),
                    ("p0", "a perimeter"),
                ] {
                    self.non_negative_param(k, what)?;
                }
            }
            Kind::Disks => {
                if self.radii.len() != self.n_points() {
                    return Err(bad(
                        "radii",
                        format!(
                            "expected one radius per position ({}), found {}",
                            self.n_points(),
                            self.radii.len()
                        ),
                    ));
                }
                self.non_negative_param("k", "a stiffness")?;
            }
            Kind::Model => {}
        }
        if self.n_points() == 0 {
            return Err(bad("positions", "no points: there is nothing to analyse"));
        }
        if !self.pinned.is_empty() && !matches!(self.kind, Kind::Framework | Kind::Model) {
            return Err(bad("pinned", "pinned positions are only for frameworks and models"));
        }
        Ok(())
    }

    /// A Voronoi model's content: centres only (the cells follow from them), at least four.
    fn check_voronoi(&self) -> Result<(), ModelError> {
        for (key, n) in [("edges", self.edges.len()), ("cells", self.cells.len())] {
            if n > 0 {
                return Err(bad(
                    key,
                    "a Voronoi model has no edges or cells in the file: they follow from the centres",
                ));
            }
        }
        if self.n_points() < 4 {
            return Err(bad(
                "positions",
                format!("a Voronoi model needs at least 4 cell centres, found {}", self.n_points()),
            ));
        }
        Ok(())
    }

    /// Number of points.
    pub fn n_points(&self) -> usize {
        self.positions.len() / self.dim
    }

    /// A required numeric parameter `params.<key>` that cannot be negative (`what` it is).
    fn non_negative_param(&self, key: &str, what: &str) -> Result<f64, ModelError> {
        let x = self.param(key)?;
        if x < 0.0 {
            return Err(bad(
                format!("params.{key}"),
                format!("{what} cannot be negative, found {x}"),
            ));
        }
        Ok(x)
    }

    /// A required numeric parameter `params.<key>`.
    pub fn param(&self, key: &str) -> Result<f64, ModelError> {
        let k = format!("params.{key}");
        number(self.params.get(key).ok_or_else(|| bad(&k, "missing required key"))?, &k)
    }

    /// An optional per-edge parameter array `params.<key>`.
    pub fn param_array(&self, key: &str) -> Result<Option<Vec<f64>>, ModelError> {
        let Some(v) = self.params.get(key) else { return Ok(None) };
        let k = format!("params.{key}");
        array(v, &k)?
            .iter()
            .enumerate()
            .map(|(i, x)| number(x, &format!("{k}[{i}]")))
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// The document as JSON.
    pub fn to_value(&self) -> Value {
        let mut obj = Map::new();
        obj.insert("format".into(), json!("rigidity/1"));
        obj.insert("kind".into(), json!(self.kind.as_str()));
        obj.insert(
            "box".into(),
            match self.periodic_box {
                Some(b) => match b.lz {
                    Some(lz) => json!({ "lx": b.lx, "ly": b.ly, "lz": lz, "gamma": b.gamma }),
                    None => json!({ "lx": b.lx, "ly": b.ly, "gamma": b.gamma }),
                },
                None => Value::Null,
            },
        );
        obj.insert(
            "positions".into(),
            Value::Array(self.positions.chunks(self.dim).map(|p| json!(p)).collect()),
        );
        obj.insert("params".into(), Value::Object(self.params.clone()));
        if !self.edges.is_empty() || matches!(self.kind, Kind::Spring | Kind::Framework) {
            obj.insert(
                "edges".into(),
                Value::Array(
                    self.edges.iter().map(|e| json!([e.i, e.j, e.shift[0], e.shift[1]])).collect(),
                ),
            );
        }
        if !self.cells.is_empty() {
            obj.insert(
                "cells".into(),
                Value::Array(
                    self.cells
                        .iter()
                        .map(|c| {
                            Value::Array(
                                c.iter().map(|k| json!([k.v, k.shift[0], k.shift[1]])).collect(),
                            )
                        })
                        .collect(),
                ),
            );
        }
        if !self.radii.is_empty() {
            obj.insert("radii".into(), json!(self.radii));
        }
        if !self.pinned.is_empty() {
            obj.insert("pinned".into(), json!(self.pinned));
        }
        if let Some(m) = &self.model {
            m.write(&mut obj);
        }
        for (k, v) in &self.metadata {
            obj.insert(k.clone(), v.clone());
        }
        Value::Object(obj)
    }

    /// Write the configuration atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), ModelError> {
        let text =
            serde_json::to_string_pretty(&self.to_value()).expect("a JSON value always serialises");
        crate::format::io::write_atomic(path, text.as_bytes())
    }
}

impl TryFrom<Value> for Configuration {
    type Error = ModelError;
    fn try_from(doc: Value) -> Result<Self, ModelError> {
        Self::from_value(&doc)
    }
}

impl From<Configuration> for Value {
    fn from(cfg: Configuration) -> Value {
        cfg.to_value()
    }
}

/// The key `kind`.
fn read_kind(obj: &Map<String, Value>) -> Result<Kind, ModelError> {
    let get = |k: &str| obj.get(k).ok_or_else(|| bad(k, "missing required key"));
    Ok(match get("kind")?.as_str() {
        Some("spring") => Kind::Spring,
        Some("vertex") => Kind::Vertex,
        Some("disks") => Kind::Disks,
        Some("framework") => Kind::Framework,
        Some("model") => Kind::Model,
        Some("voronoi") => Kind::Voronoi,
        Some(other) => {
            let other = shortened(other);
            return Err(bad(
                "kind",
                format!(
                    "unknown kind \"{other}\" (spring, vertex, voronoi, disks, framework or model)"
                ),
            ));
        }
        None => return Err(bad("kind", "expected a string")),
    })
}

/// The key `box`: a 2D box, or a 3D one (with `lz`) for kind `model`.
fn read_box(obj: &Map<String, Value>, kind: Kind) -> Result<Option<PeriodicBox>, ModelError> {
    let periodic_box = match obj.get("box") {
        None | Some(Value::Null) => None,
        Some(b) => {
            let bo = b
                .as_object()
                .ok_or_else(|| bad("box", format!("expected an object, found {}", type_name(b))))?;
            let f = |k: &str| -> Result<f64, ModelError> {
                let key = at("box", k);
                number(bo.get(k).ok_or_else(|| bad(&key, "missing required key"))?, &key)
            };
            let (lx, ly) = (f("lx")?, f("ly")?);
            let gamma = match bo.get("gamma") {
                None => 0.0,
                Some(g) => number(g, "box.gamma")?,
            };
            let lz = match bo.get("lz") {
                None | Some(Value::Null) => None,
                Some(_) if kind != Kind::Model => {
                    return Err(bad(
                        "box.lz",
                        format!(
                        "a 3D box is for kind \"model\"; kind \"{}\" is two-dimensional in a box",
                        kind.as_str()
                    ),
                    ))
                }
                Some(z) => Some(number(z, "box.lz")?),
            };
            let sides = [("box.lx", lx), ("box.ly", ly), ("box.lz", lz.unwrap_or(1.0))];
            for (k, v) in sides {
                if v <= 0.0 {
                    return Err(bad(k, format!("box side must be positive, found {v}")));
                }
                if v < 1.0 / MAX_MAGNITUDE {
                    return Err(bad(k, format!("box side {v:e} is below the supported 1e-50")));
                }
            }
            Some(PeriodicBox { lx, ly, gamma, lz })
        }
    };
    if periodic_box.is_none() && !matches!(kind, Kind::Framework | Kind::Model) {
        return Err(bad(
            "box",
            format!("a periodic box is required for kind \"{}\"", kind.as_str()),
        ));
    }
    Ok(periodic_box)
}

/// The key `positions`: their dimension (2 or 3, as the kind and the box allow) and the
/// coordinates, flat.
fn read_positions(
    obj: &Map<String, Value>,
    kind: Kind,
    periodic_box: Option<PeriodicBox>,
) -> Result<(usize, Vec<f64>), ModelError> {
    let get = |k: &str| obj.get(k).ok_or_else(|| bad(k, "missing required key"));
    let pos = array(get("positions")?, "positions")?;
    let mut dim = 0;
    let mut positions = Vec::with_capacity(2 * pos.len());
    for (p, v) in pos.iter().enumerate() {
        let key = format!("positions[{p}]");
        let xs = array(v, &key)?;
        let box3 = periodic_box.is_some_and(|b| b.dim() == 3);
        if box3 && xs.len() != 3 {
            return Err(bad(
                &key,
                format!("expected [x, y, z] in a 3D box, found {} components", xs.len()),
            ));
        }
        let allowed3 = match kind {
            Kind::Framework => periodic_box.is_none(),
            Kind::Model => periodic_box.is_none() || box3,
            _ => false,
        };
        if xs.len() == 3 && kind == Kind::Model && !allowed3 {
            return Err(bad(
                &key,
                "has 3 components, and the box is 2D: a 3D box gives its side `lz`",
            ));
        }
        if !(xs.len() == 2 || (xs.len() == 3 && allowed3)) {
            return Err(bad(
                &key,
                format!(
                    "expected [x, y]{}, found {} components",
                    if allowed3 { " or [x, y, z]" } else { "" },
                    xs.len()
                ),
            ));
        }
        if dim == 0 {
            dim = xs.len();
        } else if xs.len() != dim {
            return Err(bad(
                &key,
                format!("has {} components, earlier positions have {dim}", xs.len()),
            ));
        }
        for (c, x) in xs.iter().enumerate() {
            positions.push(number(x, &format!("{key}[{c}]"))?);
        }
    }
    if dim == 0 {
        dim = 2;
    }
    Ok((dim, positions))
}

/// The key `edges`, over `n` points.
fn read_edges(obj: &Map<String, Value>, n: usize, periodic: bool) -> Result<Vec<Edge>, ModelError> {
    let mut edges = Vec::new();
    if let Some(ev) = obj.get("edges") {
        for (e, v) in array(ev, "edges")?.iter().enumerate() {
            let key = format!("edges[{e}]");
            let xs = array(v, &key)?;
            if xs.len() != 2 && xs.len() != 4 {
                return Err(bad(
                    &key,
                    format!("expected [i, j] or [i, j, sx, sy], found {} entries", xs.len()),
                ));
            }
            let i = index(&xs[0], &format!("{key}[0]"), n, "position")?;
            let j = index(&xs[1], &format!("{key}[1]"), n, "position")?;
            let s = if xs.len() == 4 {
                [shift(&xs[2], &format!("{key}[2]"))?, shift(&xs[3], &format!("{key}[3]"))?]
            } else {
                [0, 0]
            };
            if !periodic && s != [0, 0] {
                return Err(bad(&key, "image shifts need a periodic box"));
            }
            edges.push(Edge { i, j, shift: s });
        }
    }
    Ok(edges)
}

/// The key `cells`, over `n` points.
fn read_cells(obj: &Map<String, Value>, n: usize) -> Result<Vec<Vec<Corner>>, ModelError> {
    let mut cells = Vec::new();
    if let Some(cv) = obj.get("cells") {
        for (c, v) in array(cv, "cells")?.iter().enumerate() {
            let key = format!("cells[{c}]");
            let corners = array(v, &key)?;
            if corners.len() < 3 {
                return Err(bad(
                    &key,
                    format!("a cell needs at least 3 corners, found {}", corners.len()),
                ));
            }
            let mut cell = Vec::with_capacity(corners.len());
            for (k, cv) in corners.iter().enumerate() {
                let ck = format!("{key}[{k}]");
                let xs = array(cv, &ck)?;
                if xs.len() != 3 {
                    return Err(bad(
                        &ck,
                        format!("expected [v, sx, sy], found {} entries", xs.len()),
                    ));
                }
                let vtx = index(&xs[0], &format!("{ck}[0]"), n, "position")?;
                let corner = Corner {
                    v: vtx,
                    shift: [
                        shift(&xs[1], &format!("{ck}[1]"))?,
                        shift(&xs[2], &format!("{ck}[2]"))?,
                    ],
                };
                if let Some(j) = cell.iter().position(|c: &Corner| *c == corner) {
                    return Err(bad(
                        &ck,
                        format!(
                            "repeats corner {j} of the cell (vertex {vtx}, shift {:?})",
                            corner.shift
                        ),
                    ));
                }
                cell.push(corner);
            }
            cells.push(cell);
        }
    }
    Ok(cells)
}

/// The key `radii`.
fn read_radii(obj: &Map<String, Value>) -> Result<Vec<f64>, ModelError> {
    let mut radii = Vec::new();
    if let Some(rv) = obj.get("radii") {
        for (i, v) in array(rv, "radii")?.iter().enumerate() {
            let key = format!("radii[{i}]");
            let r = number(v, &key)?;
            if r <= 0.0 {
                return Err(bad(&key, format!("radius must be positive, found {r}")));
            }
            radii.push(r);
        }
    }
    Ok(radii)
}

/// The key `pinned`, over `n` points.
fn read_pinned(obj: &Map<String, Value>, n: usize) -> Result<Vec<usize>, ModelError> {
    let mut pinned = Vec::new();
    if let Some(pv) = obj.get("pinned") {
        for (k, v) in array(pv, "pinned")?.iter().enumerate() {
            pinned.push(index(v, &format!("pinned[{k}]"), n, "position")?);
        }
    }
    Ok(pinned)
}

/// The top-level keys the format does not read, kept as they are.
fn read_metadata(obj: &Map<String, Value>, kind: Kind) -> Map<String, Value> {
    obj.iter()
        .filter(|(k, _)| {
            let k = k.as_str();
            let common = [
                "format",
                "kind",
                "box",
                "positions",
                "params",
                "edges",
                "cells",
                "radii",
                "pinned",
            ];
            let read = common.contains(&k) || (kind == Kind::Model && ModelSpec::KEYS.contains(&k));
            !read
        })
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}
