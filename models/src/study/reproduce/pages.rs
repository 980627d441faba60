//! The reproduction's pages (`rigidity view`): for each model, the seed-1 sample at each end of
//! its sweep (rigid at the low end, floppy at the high end; the disks' one packing), drawn with
//! its modes and stresses beside the figures.

use std::path::Path;

use rigidity_core::analysis::AnalysisOptions;

use crate::error::ModelError;
use crate::format::config::Configuration;
use crate::study::reproduce::observe::Obs;
use crate::view::Limits;

/// Write `view_<model>_<phase>.html` into `figs`; returns the pages written.
pub(super) fn pages(figs: &Path, study: &super::Study<'_>) -> Result<Vec<String>, ModelError> {
    let mut written = Vec::new();
    for (obs, stem) in [
        (&study.spring, "spring"),
        (&study.vertex, "vertex"),
        (&study.ka0, "vertex_ka0"),
        (&study.disks, "disks"),
    ] {
        for (phase, o) in ends(obs, stem == "disks") {
            let Ok(cfg) = Configuration::parse(&o.v["configuration"].to_string()) else {
                continue;
            };
            let name = format!("view_{stem}_{phase}.html");
            let title = format!("{stem}, {phase} ({} = {})", parameter(o), o.value);
            let opts = AnalysisOptions {
                memory: rigidity_core::analysis::method::machine_memory(),
                ..Default::default()
            };
            let page = crate::view::view_page(&cfg, &opts, &title, Limits::default(), &mut |_| {})?;
            crate::format::io::write_atomic(&figs.join(&name), page.as_bytes())?;
            written.push(name);
        }
    }
    Ok(written)
}

fn parameter<'a>(o: &'a Obs<'_>) -> &'a str {
    o.v["parameter"].as_str().unwrap_or("x")
}

/// The seed-1 samples at the sweep's lowest and highest parameter ("rigid", "floppy"), or the
/// first seed-1 sample alone ("jammed").
fn ends<'a, 'b>(obs: &'b [Obs<'a>], single: bool) -> Vec<(&'static str, &'b Obs<'a>)> {
    let seed1: Vec<&Obs<'_>> = obs.iter().filter(|o| o.seed == 1).collect();
    if single {
        return seed1.first().map(|o| vec![("jammed", *o)]).unwrap_or_default();
    }
    let lo = seed1.iter().min_by(|a, b| a.value.total_cmp(&b.value));
    let hi = seed1.iter().max_by(|a, b| a.value.total_cmp(&b.value));
    match (lo, hi) {
        (Some(lo), Some(hi)) => vec![("rigid", *lo), ("floppy", *hi)],
        _ => Vec::new(),
    }
}
