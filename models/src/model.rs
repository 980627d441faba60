//! From a configuration to the system the engine analyses.

use rigidity_core::System;

use crate::config::{Configuration, Kind};
use crate::error::ModelError;

/// A built model: the system and what the analysis needs to know about its geometry.
#[derive(Debug)]
pub struct Model {
    /// The system.
    pub system: System,
    /// Box volume V = lx ly, or `None` for a free boundary.
    pub volume: Option<f64>,
    /// Spatial dimension.
    pub dim: usize,
    /// The kind.
    pub kind: Kind,
    /// Disks left out of the analysed system (kind `disks`: fewer than three contacts).
    pub rattlers: Vec<usize>,
}

/// Build the system of any supported kind.
pub fn build_system(cfg: &Configuration) -> Result<Model, ModelError> {
    let system = match cfg.kind {
        Kind::Framework => crate::framework::framework_system(cfg)?,
        Kind::Spring => crate::spring::spring_system(cfg)?,
        Kind::Vertex => crate::vertex::vertex_system(cfg)?,
        Kind::Disks => {
            let (system, rattlers) = crate::disks::disk_system(cfg)?;
            return Ok(Model {
                system,
                volume: cfg.periodic_box.map(|b| b.volume()),
                dim: cfg.dim,
                kind: cfg.kind,
                rattlers,
            });
        }
    };
    Ok(Model {
        system,
        volume: cfg.periodic_box.map(|b| b.volume()),
        dim: cfg.dim,
        kind: cfg.kind,
        rattlers: Vec::new(),
    })
}
