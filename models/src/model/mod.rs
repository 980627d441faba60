//! From a configuration to the system the engine analyses.

pub mod baseline;
pub mod constraints;
pub mod disks;
pub mod framework;
pub mod jamming;
pub mod minimize;
pub mod spring;
pub mod t1;
pub mod user;
pub mod vertex;
pub mod voronoi;

use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};

/// A built model: the system, and what the analysis should know beside it.
#[derive(Debug)]
pub struct Model {
    /// The system.
    pub system: System,
    /// The kind.
    pub kind: Kind,
    /// Disks left out of the analysed system (kind `disks`: fewer than three contacts).
    pub rattlers: Vec<usize>,
    /// What the analysis should say about the input (a vertex model's cell that is not simple).
    pub warnings: Vec<String>,
}

/// Build the system of any supported kind.
pub fn build_system(cfg: &Configuration) -> Result<Model, ModelError> {
    let system = match cfg.kind {
        Kind::Framework => crate::model::framework::framework_system(cfg)?,
        Kind::Spring => crate::model::spring::spring_system(cfg)?,
        Kind::Model => crate::model::user::user_system(cfg)?,
        Kind::Voronoi => crate::model::voronoi::voronoi_system(cfg)?,
        Kind::Vertex => {
            let (system, warnings) = crate::model::vertex::vertex_system_with_warnings(cfg)?;
            return Ok(Model { system, kind: cfg.kind, rattlers: Vec::new(), warnings });
        }
        Kind::Disks => {
            let (system, rattlers) = crate::model::disks::disk_system(cfg)?;
            return Ok(Model { system, kind: cfg.kind, rattlers, warnings: Vec::new() });
        }
    };
    Ok(Model { system, kind: cfg.kind, rattlers: Vec::new(), warnings: Vec::new() })
}

impl Model {
    /// Write the system's coordinates back into `cfg`'s positions. The rattlers of a disk
    /// packing are not in the system: their positions stay as they were, and every other disk's
    /// coordinates go back to its own index.
    pub fn write_positions(&self, cfg: &mut Configuration) {
        let coords = self.system.coordinates();
        if self.rattlers.is_empty() {
            cfg.positions = coords.to_vec();
            return;
        }
        let d = cfg.dim;
        let n = cfg.positions.len() / d;
        let mut rattler = vec![false; n];
        self.rattlers.iter().for_each(|&i| rattler[i] = true);
        for (k, i) in (0..n).filter(|&i| !rattler[i]).enumerate() {
            cfg.positions[d * i..d * (i + 1)].copy_from_slice(&coords[d * k..d * (k + 1)]);
        }
    }
}
