//! What the sample files of a reproduction say: each sample's phase (rigid, floppy, or neither),
//! and each seed's critical point.

use serde_json::Value;

/// What a sample says, read off its result file.
#[derive(Debug, Clone)]
pub(super) struct Obs<'a> {
    pub v: &'a Value,
    pub value: f64,
    pub seed: u64,
    pub g: f64,
    pub stressed: bool,
    pub converged: bool,
}

impl Obs<'_> {
    pub(super) fn rigid(&self) -> bool {
        self.converged && self.stressed && self.g > 1e-8
    }
    pub(super) fn floppy(&self) -> bool {
        self.converged && !self.stressed
    }
    pub(super) fn count(&self, key: &str) -> i64 {
        self.v["report"]["zero_modes"][key].as_i64().unwrap_or(-1)
    }
    pub(super) fn case(&self) -> &str {
        self.v["report"]["energetic_case"].as_str().unwrap_or("?")
    }
    pub(super) fn verdict(&self) -> &str {
        self.v["report"]["second_order"]["verdict"].as_str().unwrap_or("?")
    }
    pub(super) fn spectrum(&self, key: &str) -> Vec<f64> {
        self.v["spectra"][key]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    }
}

pub(super) fn observe(v: &Value) -> Obs<'_> {
    Obs {
        v,
        value: v["value"].as_f64().unwrap_or(f64::NAN),
        seed: v["seed"].as_u64().unwrap_or(0),
        g: v["report"]["shear_modulus"].as_f64().unwrap_or(f64::NAN),
        stressed: v["report"]["energetic_case"].as_str().is_some_and(|c| c != "1"),
        converged: v["minimization"]["converged"].as_bool() == Some(true),
    }
}

pub(super) fn size_of(vs: &[Value], n: usize) -> Vec<&Value> {
    vs.iter().filter(|v| v["size"].as_u64() == Some(n as u64)).collect()
}

pub(super) fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 {
        x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// Per seed, from sample results (rigidity-sample/1): the midpoint between the last value at
/// which the seed is rigid and the next converged value (the rules of this module's header).
pub fn critical_points_of(results: &[Value]) -> Vec<f64> {
    critical_points(&results.iter().map(observe).collect::<Vec<_>>())
}

/// Per seed: the midpoint between the last value at which the seed is rigid and the next value.
pub(super) fn critical_points(obs: &[Obs<'_>]) -> Vec<f64> {
    let mut seeds: Vec<u64> = obs.iter().map(|o| o.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut out = Vec::new();
    for s in seeds {
        // Unconverged samples are in no phase: left out.
        let mut mine: Vec<&Obs<'_>> = obs.iter().filter(|o| o.seed == s && o.converged).collect();
        mine.sort_by(|a, b| a.value.total_cmp(&b.value));
        if let Some(k) = mine.iter().position(|o| !o.rigid()) {
            if k > 0 {
                out.push(0.5 * (mine[k - 1].value + mine[k].value));
            }
        }
    }
    out
}
