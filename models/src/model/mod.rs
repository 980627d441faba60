//! From a configuration to the system the engine analyses.

pub mod baseline;
pub mod constraints;
pub mod disks;
pub mod framework;
pub mod jamming;
pub mod minimize;
pub mod spring;
pub mod t1;
pub mod vertex;

use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};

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
        Kind::Framework => crate::model::framework::framework_system(cfg)?,
        Kind::Spring => crate::model::spring::spring_system(cfg)?,
        Kind::Vertex => crate::model::vertex::vertex_system(cfg)?,
        Kind::Disks => {
            let (system, rattlers) = crate::model::disks::disk_system(cfg)?;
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
