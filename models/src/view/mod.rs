//! `rigidity view`: one self-contained HTML page per configuration, which draws the network (bars,
//! cells, disks; periodic images across the box's edges; 3D frameworks projected, turned by the
//! mouse), colours every constraint by a field (the residuals f_a, a self stress, the
//! certificate's stress) on a diverging scale, animates a mode u as x + A sin(wt) u, and shows
//! the report's numbers beside it.
//!
//! The page needs no server and no network: the scene ([`scene::Scene`], numbers as base64 f32 and
//! i32) and the code (`page.js`, `page.css`) are inlined. It draws on a canvas, so the same code
//! serves a braced square and a network of 10^5 vertices; hovering finds the element under the
//! pointer by a search over the elements in view.

mod encode;
pub mod scene;

use rigidity_core::analysis::{AnalysisOptions, Stage};
use rigidity_core::{Method, Order};

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};
use crate::format::report::Report;
use crate::model::build_system;
use crate::view::encode::f32_base64;
use crate::view::scene::{
    analysis_fields, analysis_modes, elements, field, BoxView, DofMap, Mode, Scene, VoronoiCorners,
};
use crate::work::{analyze_configuration, Analyzed};

pub use scene::Limits;

const STYLE: &str = include_str!("page.css");
const SCRIPT: &str = include_str!("page.js");

/// What the page shows beside the configuration.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// An analysis run here: its modes, stresses, report and summary.
    Analysis(&'a Analyzed),
    /// A report written before (`rigidity analyze --json`): its numbers, its witness and
    /// certificate; the residuals are evaluated afresh.
    Report(&'a Report),
}

/// The page of `cfg`: the analysis run with `opts`, keeping the Hessian's eigenvectors and the
/// eigenvectors and the self stresses, then drawn.
pub fn view_page(
    cfg: &Configuration,
    opts: &AnalysisOptions,
    title: &str,
    limits: Limits,
    observe: &mut dyn FnMut(&Stage),
) -> Result<String, ModelError> {
    let opts =
        AnalysisOptions { keep_hessian_vectors: true, keep_self_stresses: true, ..opts.clone() };
    let lowest = (opts.method == Method::Sparse).then_some(20.max(limits.modes + 4));
    let done = analyze_configuration(cfg, &opts, lowest, observe)?;
    Ok(page(&scene(cfg, Source::Analysis(&done), limits)?, title))
}

/// The page of `cfg` with a report written before: its numbers, witness and certificate.
pub fn report_page(
    cfg: &Configuration,
    report: &Report,
    title: &str,
    limits: Limits,
) -> Result<String, ModelError> {
    Ok(page(&scene(cfg, Source::Report(report), limits)?, title))
}

/// The scene of `cfg` with what `source` found.
pub fn scene(cfg: &Configuration, source: Source<'_>, limits: Limits) -> Result<Scene, ModelError> {
    let el = elements(cfg)?;
    let mut first = 0;
    let firsts: Vec<usize> = el
        .families
        .iter()
        .map(|f| {
            first += f.targets.len();
            first - f.targets.len()
        })
        .collect();
    let (bars, polygon_offsets, polygon_corners, polygon_closed) = el.encoded();
    let (fields, modes, report, summary, rattlers) = match source {
        Source::Analysis(a) => {
            let map = dof_map(cfg, &a.model)?;
            let modes = analysis_modes(&a.analysis, &a.model.system, &map, limits);
            let fields = analysis_fields(&a.analysis, limits);
            (fields, modes, a.report(), Some(a.summary()), a.model.rattlers.clone())
        }
        Source::Report(r) => {
            let (fields, modes, rattlers) = report_parts(cfg, r)?;
            (fields, modes, r.clone(), None, rattlers)
        }
    };
    let mut points: Vec<f32> = cfg.positions.iter().map(|&x| x as f32).collect();
    if cfg.kind == Kind::Voronoi {
        points.extend(VoronoiCorners::of(cfg)?.points().iter().map(|&x| x as f32));
    }
    Ok(Scene {
        format: "rigidity-view/1",
        kind: cfg.kind.as_str(),
        dim: cfg.dim,
        n_points: points.len() / cfg.dim,
        dots: cfg.n_points(),
        points: f32_base64(&points),
        periodic_box: cfg.periodic_box.map(|b| BoxView { lx: b.lx, ly: b.ly, gamma: b.gamma }),
        pinned: cfg.pinned.clone(),
        radii: (cfg.kind == Kind::Disks)
            .then(|| f32_base64(&cfg.radii.iter().map(|&r| r as f32).collect::<Vec<_>>())),
        rattlers,
        bars,
        polygon_offsets,
        polygon_corners,
        polygon_closed,
        families: el.families(&firsts),
        fields,
        modes,
        report: short_report(&report),
        summary,
    })
}

/// The map from the analysed system's dofs to the configuration's points.
fn dof_map(cfg: &Configuration, model: &crate::Model) -> Result<DofMap, ModelError> {
    let keep: Vec<usize> = (0..cfg.n_points()).filter(|p| !model.rattlers.contains(p)).collect();
    let keep = (!model.rattlers.is_empty()).then_some(keep.as_slice());
    let map = DofMap::new(&model.system, cfg, keep);
    Ok(if cfg.kind == Kind::Voronoi { map.with_corners(VoronoiCorners::of(cfg)?) } else { map })
}

/// The fields and modes of a report: the residuals evaluated at `cfg`, the certificate's stress
/// and the witness, each checked against the configuration's system.
fn report_parts(
    cfg: &Configuration,
    r: &Report,
) -> Result<(Vec<scene::Field>, Vec<Mode>, Vec<usize>), ModelError> {
    let model = build_system(cfg)?;
    let system = &model.system;
    let mismatch = |what: String| {
        ModelError::Invalid(format!("the report is not of this configuration: {what}"))
    };
    if r.kind != cfg.kind.as_str() {
        return Err(mismatch(format!(
            "its kind is {}, the configuration's {}",
            r.kind,
            cfg.kind.as_str()
        )));
    }
    if r.n_dof != system.n_dof() {
        return Err(mismatch(format!(
            "it has {} dofs, the configuration {}",
            r.n_dof,
            system.n_dof()
        )));
    }
    let ev = system.evaluate(Order::Value)?;
    let mut fields = vec![field("residual f", ev.values())];
    if let Some(c) = &r.second_order.certificate {
        if c.stress.len() != system.n_constraints() {
            return Err(mismatch(format!(
                "second_order.certificate.stress has {} entries, the configuration {} constraints",
                c.stress.len(),
                system.n_constraints()
            )));
        }
        fields.push(field("certificate stress", &c.stress));
    }
    let mut modes = Vec::new();
    if let Some(w) = &r.second_order.witness {
        if w.mode.len() != system.n_dof() {
            return Err(mismatch(format!(
                "second_order.witness.mode has {} entries, the configuration {} dofs",
                w.mode.len(),
                system.n_dof()
            )));
        }
        if let Some(u) = dof_map(cfg, &model)?.displacement(&w.mode) {
            modes.push(Mode {
                name: "second-order witness".into(),
                eigenvalue: None,
                u: f32_base64(&u),
            });
        }
    }
    Ok((fields, modes, model.rattlers))
}

/// The report as JSON without its vectors (the page has them as modes and fields).
fn short_report(r: &Report) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap_or(serde_json::Value::Null);
    if let Some(so) = v.get_mut("second_order") {
        for (key, long) in [("witness", "mode"), ("certificate", "stress")] {
            if let Some(serde_json::Value::Object(o)) = so.get_mut(key) {
                o.remove(long);
            }
        }
    }
    v
}

/// The page: the scene and the viewer's code in one HTML document.
pub fn page(scene: &Scene, title: &str) -> String {
    // '<' is escaped everywhere (it occurs only inside JSON strings), so no "</script>" can end
    // the data block early.
    let data = serde_json::to_string(scene).unwrap_or_default().replace('<', "\\u003c");
    let title = title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>\n{STYLE}</style></head>\n<body>\n\
         <script type=\"application/json\" id=\"scene\">{data}</script>\n\
         <script>\n{SCRIPT}</script>\n</body></html>\n"
    )
}
