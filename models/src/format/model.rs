//! The `model` kind of `rigidity/1` (docs/FORMAT.md, "A model of your own"): constraints written
//! in the constraint language inside the configuration, with their stencils and parameters.
//!
//! Read here: the source (a string, or an array of lines), the constraint families (the function
//! each calls, its stencils, its parameters), the global scalar parameters and the choice of
//! trivial motions. A stencil's entries and a parameter's values are interpreted against the
//! compiled function's signature when the system is built ([`crate::model::user`]), where a point
//! and an image-shifted point `[i, sx, sy]` are told apart from a polygon's corner list.

use serde_json::{json, Map, Value};

use crate::error::ModelError;
use crate::format::config::{array, bad, number, type_name};

/// Which rigid motions the analysis removes from the zero modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trivial {
    /// Translations and rotations that move no pinned point (a free boundary).
    Euclidean,
    /// Translations only (the default in a periodic box; pinned points leave none).
    Translations,
    /// None (an external potential fixes the body).
    None,
}

impl Trivial {
    fn as_str(self) -> &'static str {
        match self {
            Trivial::Euclidean => "euclidean",
            Trivial::Translations => "translations",
            Trivial::None => "none",
        }
    }
}

/// One family of constraints: one function of the source, many stencils.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// The function called.
    pub function: String,
    /// The name in messages and reports (default: the function's).
    pub name: String,
    /// One stencil per constraint, each an array with one entry per input of the function.
    pub stencils: Vec<Value>,
    /// Parameter values by name: one value for every constraint, or an array of one per
    /// constraint.
    pub params: Map<String, Value>,
}

/// The model-specific content of a `model` configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// The constraint source.
    pub source: String,
    /// The source as written (a string or an array of lines), written back unchanged.
    source_value: Value,
    /// The constraint families.
    pub families: Vec<Family>,
    /// Global scalar parameters the constraints' `f64` inputs may read, by name.
    pub parameters: Vec<(String, f64)>,
    /// The trivial motions (default: Euclidean without a box, translations in one).
    pub trivial: Option<Trivial>,
}

/// Names the periodic box gives its parameters.
pub const BOX_PARAMETERS: [&str; 2] = ["gamma", "dilation"];

impl ModelSpec {
    /// The keys of the document this kind reads.
    pub const KEYS: [&'static str; 4] = ["source", "constraints", "parameters", "trivial"];

    /// Read the model keys of a configuration object.
    pub fn from_object(obj: &Map<String, Value>) -> Result<Self, ModelError> {
        let source_value = obj.get("source").ok_or_else(|| bad("source", "missing required key: the constraint functions, as a string or an array of lines"))?.clone();
        let source = match &source_value {
            Value::String(s) => s.clone(),
            Value::Array(lines) => {
                let mut text = Vec::with_capacity(lines.len());
                for (i, l) in lines.iter().enumerate() {
                    let l = l.as_str().ok_or_else(|| {
                        bad(
                            format!("source[{i}]"),
                            format!("expected a line of text, found {}", type_name(l)),
                        )
                    })?;
                    text.push(l);
                }
                text.join("\n")
            }
            other => {
                return Err(bad(
                    "source",
                    format!("expected a string or an array of lines, found {}", type_name(other)),
                ))
            }
        };
        let fams = array(
            obj.get("constraints").ok_or_else(|| {
                bad("constraints", "missing required key: the constraint families")
            })?,
            "constraints",
        )?;
        if fams.is_empty() {
            return Err(bad("constraints", "a model needs at least one constraint family"));
        }
        let families = fams
            .iter()
            .enumerate()
            .map(|(f, v)| family(v, &format!("constraints[{f}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let mut parameters = Vec::new();
        match obj.get("parameters") {
            None | Some(Value::Null) => {}
            Some(Value::Object(m)) => {
                for (k, v) in m {
                    let key = format!("parameters.{k}");
                    if BOX_PARAMETERS.contains(&k.as_str()) {
                        return Err(bad(
                            key,
                            "is the name of a periodic box's parameter; choose another",
                        ));
                    }
                    parameters.push((k.clone(), number(v, &key)?));
                }
            }
            Some(v) => {
                return Err(bad(
                    "parameters",
                    format!("expected an object of numbers, found {}", type_name(v)),
                ))
            }
        }
        let trivial = match obj.get("trivial") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) => Some(match s.as_str() {
                "euclidean" => Trivial::Euclidean,
                "translations" => Trivial::Translations,
                "none" => Trivial::None,
                other => {
                    return Err(bad(
                        "trivial",
                        format!("unknown choice \"{other}\" (euclidean, translations or none)"),
                    ))
                }
            }),
            Some(v) => {
                return Err(bad(
                    "trivial",
                    format!(
                        "expected \"euclidean\", \"translations\" or \"none\", found {}",
                        type_name(v)
                    ),
                ))
            }
        };
        Ok(Self { source, source_value, families, parameters, trivial })
    }

    /// Write the model keys into a configuration object.
    pub fn write(&self, obj: &mut Map<String, Value>) {
        obj.insert("source".into(), self.source_value.clone());
        let fams = self
            .families
            .iter()
            .map(|f| {
                json!({"function": f.function, "name": f.name, "stencils": f.stencils, "params": f.params})
            })
            .collect();
        obj.insert("constraints".into(), Value::Array(fams));
        if !self.parameters.is_empty() {
            let m: Map<String, Value> =
                self.parameters.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
            obj.insert("parameters".into(), Value::Object(m));
        }
        if let Some(t) = self.trivial {
            obj.insert("trivial".into(), json!(t.as_str()));
        }
    }
}

fn family(v: &Value, key: &str) -> Result<Family, ModelError> {
    let o = v.as_object().ok_or_else(|| {
        bad(
            key,
            format!(
                "expected an object {{\"function\", \"stencils\", \"params\"}}, found {}",
                type_name(v)
            ),
        )
    })?;
    for k in o.keys() {
        if !["function", "name", "stencils", "params"].contains(&k.as_str()) {
            return Err(bad(
                format!("{key}.{k}"),
                "unknown key (a family has function, name, stencils and params)",
            ));
        }
    }
    let function = match o.get("function") {
        Some(Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(bad(
                format!("{key}.function"),
                format!("expected the name of a function of the source, found {}", type_name(v)),
            ))
        }
        None => return Err(bad(format!("{key}.function"), "missing required key")),
    };
    let name = match o.get("name") {
        None | Some(Value::Null) => function.clone(),
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        Some(v) => {
            return Err(bad(
                format!("{key}.name"),
                format!("expected a non-empty string, found {v}"),
            ))
        }
    };
    let sk = format!("{key}.stencils");
    let stencils = array(o.get("stencils").ok_or_else(|| bad(&sk, "missing required key"))?, &sk)?;
    if stencils.is_empty() {
        return Err(bad(&sk, "a family needs at least one constraint"));
    }
    for (a, s) in stencils.iter().enumerate() {
        array(s, &format!("{sk}[{a}]"))?;
    }
    let params = match o.get("params") {
        None | Some(Value::Null) => Map::new(),
        Some(Value::Object(m)) => m.clone(),
        Some(v) => {
            return Err(bad(
                format!("{key}.params"),
                format!("expected an object, found {}", type_name(v)),
            ))
        }
    };
    Ok(Family { function, name, stencils: stencils.clone(), params })
}
